//! Errors of the recorder crate. A wrapper's message is its own context (the file, the
//! channel); the cause is its source, and [`smartbridge::chain_text`] prints them all.

use std::path::PathBuf;

/// Everything that can go wrong while writing, reading or exporting a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// A file could not be created, written, flushed or opened.
    #[error("I/O error on {path}")]
    Io {
        /// The file concerned (or a label for an in-memory target).
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP library reported an error while writing.
    #[error("MCAP error on {path}")]
    Mcap {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// A message could not be encoded or decoded as JSON.
    #[error("JSON error on channel {topic}")]
    Json {
        /// The channel of the message.
        topic: String,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// The CSV export failed.
    #[error("CSV error on {path}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: csv::Error,
    },
    /// A frame or event was given a step counter lower than one already written.
    #[error("step {step} is earlier than the last written step {last_step}")]
    StepWentBackwards {
        /// The offending step.
        step: u64,
        /// The latest step written so far.
        last_step: u64,
    },
    /// `step × step_ns` does not fit in the 64-bit nanosecond time of MCAP.
    #[error("step {step} × {step_ns} ns overflows the 64-bit nanosecond timestamp")]
    TimeOverflow {
        /// The step counter.
        step: u64,
        /// The duration of one step in ns.
        step_ns: u64,
    },
    /// The base step must be a positive whole number of nanoseconds.
    #[error("step_ns must be positive")]
    ZeroStep,
    /// The summary must be a JSON object.
    #[error("the summary must serialize to a JSON object, got {found}")]
    SummaryNotObject {
        /// The JSON type that was given.
        found: &'static str,
    },
    /// A write after an earlier I/O or MCAP error: the recorder writes nothing more (the file
    /// holds what was on disk before the first failure, readable up to its last chunk).
    #[error("{path}: nothing more is written after an earlier error: {first}")]
    AfterFailure {
        /// The file.
        path: PathBuf,
        /// The first error.
        first: String,
    },
    /// A recording does not start with the `/scenario` run header.
    #[error("{path}: the recording has no /scenario run header before its first frame")]
    MissingHeader {
        /// The recording.
        path: PathBuf,
    },
}

/// Result alias of the recorder crate.
pub type Result<T, E = RecorderError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    #[test]
    fn an_io_error_names_the_file_and_the_os_error_once() {
        let path = std::env::temp_dir().join("flutterlab-no-such-dir/missing.mcap");
        let Err(e) = crate::RecordingReader::open(&path) else {
            panic!("{} opened", path.display())
        };
        let os = std::fs::File::open(&path).unwrap_err().to_string();
        let text = smartbridge::chain_text(&e);
        assert_eq!(text, format!("I/O error on {}: {os}", path.display()));
        assert_eq!(text.matches(&os).count(), 1, "{text}");
    }
}
