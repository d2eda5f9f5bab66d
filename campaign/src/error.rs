//! The error of the campaign workflows, [`Error`], and of work stopped by its interrupt flag,
//! [`Interrupted`].
//!
//! An error's own message (`{}`) is its outermost step; the cause of a step is its source.
//! The whole chain, `outer: cause: …`, is what the CLI prints (`anyhow`'s `{:#}`) and what
//! [`rig::error::chain_text`] returns. No part of a chain prints its cause, so each cause
//! is printed once.

use std::path::{Path, PathBuf};

use crate::sweep::Kept;

/// Work stopped by its interrupt flag (Ctrl-C, or a KeyboardInterrupt in Python): compare,
/// diagnose and fit before their next replay, a sweep before its next point (with what it
/// kept).
#[derive(Debug, Clone, PartialEq)]
pub struct Interrupted {
    /// A sweep's finished rows and where they are; `None` for compare, diagnose and fit.
    pub kept: Option<Kept>,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Some(k) = &self.kept else {
            return f.write_str("interrupted");
        };
        let place = k.partial.as_ref().map_or_else(
            || "memory only (no partial file)".to_string(),
            |p| p.display().to_string(),
        );
        write!(
            f,
            "interrupted: kept {} of {} rows in {place}; run the same command again to resume",
            k.rows, k.total
        )
    }
}

impl std::error::Error for Interrupted {}

/// Everything that can go wrong in a campaign workflow.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The work was stopped by its interrupt flag.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
    /// A campaign manifest, data file or recording that does not read, parse or process; the
    /// message names the file and line, the cause (if any) is its source.
    #[error(transparent)]
    Measurement(measurements::MeasurementError),
    /// A scenario that does not read, parse or validate (`file:line:column: field: …`).
    #[error(transparent)]
    Scenario(scenarios::ScenarioError),
    /// A replay or flutter analysis of the rig failed.
    #[error(transparent)]
    Rig(#[from] rig::RigError),
    /// Aerodynamics that do not build (tabulated derivatives, the RFA fit), unchanged.
    #[error(transparent)]
    Aero(aero_rfa::config::AeroConfigError),
    /// A deck structure the plant model cannot use.
    #[error(transparent)]
    Plant(#[from] plant::PlantError),
    /// An analysis refused its input (too short, non-finite, singular, …).
    #[error(transparent)]
    Analysis(#[from] analysis::AnalysisError),
    /// A channel's residual could not be analysed.
    #[error(transparent)]
    Residual(#[from] crate::residual::ResidualError),
    /// A sweep file, table or shard that does not fit.
    #[error(transparent)]
    Sweep(#[from] crate::sweep::SweepError),
    /// A report could not be drawn or written.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
    /// A Rerun overlay could not be written, unchanged.
    #[cfg(feature = "viewer")]
    #[error(transparent)]
    Viewer(viewer::ViewerError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// A file or folder that could not be read, written or created: `what` is the action
    /// (`writing`, `creating`, …), the I/O error the source.
    #[error("{what} {}", .path.display())]
    Io {
        /// What was being done.
        what: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A JSON text that could not be written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A RON text that could not be written.
    #[error(transparent)]
    Ron(#[from] ron::Error),
    /// A CSV table that could not be written.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// A step that failed: `what` names it (a run, a channel, a field), the cause is the
    /// source.
    #[error("{what}")]
    Context {
        /// The step.
        what: String,
        /// Why it failed.
        #[source]
        source: Box<Error>,
    },
    /// Input the workflow cannot use, or a computation that failed, with the reason.
    #[error("{0}")]
    Invalid(String),
}

impl From<measurements::MeasurementError> for Error {
    fn from(e: measurements::MeasurementError) -> Self {
        Error::Measurement(e)
    }
}

impl From<aero_rfa::config::AeroConfigError> for Error {
    fn from(e: aero_rfa::config::AeroConfigError) -> Self {
        Error::Aero(e)
    }
}

#[cfg(feature = "viewer")]
impl From<viewer::ViewerError> for Error {
    fn from(e: viewer::ViewerError) -> Self {
        Error::Viewer(e)
    }
}

impl From<scenarios::ScenarioError> for Error {
    fn from(e: scenarios::ScenarioError) -> Self {
        Error::Scenario(e)
    }
}

impl Error {
    /// The [`Interrupted`] at the end of this error's chain, if the work was interrupted.
    pub fn interrupted(&self) -> Option<&Interrupted> {
        interrupted_in(self)
    }
}

/// The [`Interrupted`] in the source chain of `e` (however it was wrapped since), if any:
/// how the CLI (exit code 130) and the Python module (KeyboardInterrupt) tell an interrupt
/// from a failure.
pub fn interrupted_in<'a>(e: &'a (dyn std::error::Error + 'static)) -> Option<&'a Interrupted> {
    let mut cur = Some(e);
    while let Some(err) = cur {
        if let Some(i) = err.downcast_ref::<Interrupted>() {
            return Some(i);
        }
        // A context's cause is a `Box<Error>` in the chain.
        let ours = err
            .downcast_ref::<Error>()
            .or_else(|| err.downcast_ref::<Box<Error>>().map(|b| &**b));
        if let Some(Error::Interrupted(i)) = ours {
            return Some(i);
        }
        cur = err.source();
    }
    None
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `.context(…)` for results whose error converts into an [`Error`] (the error becomes the
/// source of an [`Error::Context`]), and for options (`None` becomes [`Error::Invalid`]).
pub trait Context<T> {
    /// Name the step that failed.
    fn context(self, what: impl Into<String>) -> Result<T>;
    /// Name the step that failed, built only on failure.
    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.map_err(|e| Error::Context {
            what: what.into(),
            source: Box::new(e.into()),
        })
    }

    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| Error::Context {
            what: what().into(),
            source: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.ok_or_else(|| Error::Invalid(what.into()))
    }

    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.ok_or_else(|| Error::Invalid(what().into()))
    }
}

/// The [`Error::Io`] of `what` (`"writing"`, `"creating"`, …) on `path`, for `map_err`.
pub(crate) fn io_error(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.to_path_buf();
    move |source| Error::Io { what, path, source }
}

/// Return early with an [`Error::Invalid`] built like `format!`.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::Error::Invalid(format!($($arg)*)))
    };
}
pub(crate) use bail;

/// An [`Error::Invalid`] built like `format!`.
macro_rules! invalid {
    ($($arg:tt)*) => {
        $crate::Error::Invalid(format!($($arg)*))
    };
}
pub(crate) use invalid;
