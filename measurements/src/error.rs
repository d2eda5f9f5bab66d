//! Errors of reading, processing and campaign loading; every message names the file and,
//! where the input is at fault, its line and column (or field).

use std::path::PathBuf;

/// Anything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum MeasurementError {
    /// The file cannot be read (or written).
    #[error("{}: {what}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Bad content at a known place of a data file. `line` is 1-based; `column` is the
    /// column's name when the problem belongs to one column.
    #[error("{}{}{}: {message}", .path.display(), .line.map(|l| format!(":{l}")).unwrap_or_default(), .column.as_ref().map(|c| format!(": column {c}")).unwrap_or_default())]
    Data {
        /// The file.
        path: PathBuf,
        /// 1-based line, when the problem is at one line.
        line: Option<usize>,
        /// The column's name, when the problem belongs to one column.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The file's extension is neither `.csv` nor `.mcap`.
    #[error("{}: unknown measurement format (expected a .csv rig table or a .mcap recording)", .path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// A flutterlab recording could not be read.
    #[error("{}", .path.display())]
    Recording {
        /// The file.
        path: PathBuf,
        /// The recorder's error.
        #[source]
        source: recorder::RecorderError,
    },
    /// Invalid processing options or a record too short to process.
    #[error("{source_name}: cannot process: {message}")]
    Process {
        /// The measurement's source (file name).
        source_name: String,
        /// What is wrong.
        message: String,
    },
    /// A campaign manifest that is not UTF-8, does not parse or is invalid; the diagnostics
    /// name the file, line, column and field.
    #[error(transparent)]
    Manifest(scenarios::ScenarioError),
    /// The scenario a campaign run names (with the run's overrides) does not read or is
    /// invalid; the diagnostics name the file, line, column and field, or the override.
    #[error("run `{run}`")]
    Scenario {
        /// The campaign run.
        run: String,
        /// The located error.
        #[source]
        source: scenarios::ScenarioError,
    },
    /// A campaign-level problem that is not located in a file (e.g. writing it).
    #[error("{}: {message}", .path.display())]
    Campaign {
        /// The manifest.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl MeasurementError {
    /// A located data error.
    pub(crate) fn data(
        path: &std::path::Path,
        line: Option<usize>,
        column: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        MeasurementError::Data {
            path: path.to_path_buf(),
            line,
            column: column.map(str::to_string),
            message: message.into(),
        }
    }
}

/// Result with [`MeasurementError`].
pub type Result<T, E = MeasurementError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    #[test]
    fn an_io_error_names_the_file_and_the_os_error_once() {
        let path = std::env::temp_dir().join("flutterlab-no-such-dir/missing.csv");
        let e = crate::read_rig_csv(&path, &crate::ReadOptions::default()).unwrap_err();
        let os = std::fs::File::open(&path).unwrap_err().to_string();
        let text = smartbridge::chain_text(&e);
        assert_eq!(text, format!("{}: cannot open: {os}", path.display()));
        assert_eq!(text.matches(&os).count(), 1, "{text}");
    }
}
