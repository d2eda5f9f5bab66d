//! Errors of the rig crate: one enum, [`RigError`], with the cause of every failure kept as
//! its source. Display shows the outermost message; `{:#}` through `anyhow` (as the CLI
//! prints) shows the whole chain, `outer: cause: …`. `run::error_exit_code` finds a run's
//! exit code in any chain.

use crate::outcome::RunError;

/// Everything that can go wrong between a scenario and a finished run or flutter analysis.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// A scenario file that does not read, parse or validate (`file:line:column: field: …`).
    #[error(transparent)]
    Scenario(#[from] scenarios::ScenarioError),
    /// A run that could not start or whose recording failed ([`RunError::exit_code`]).
    #[error(transparent)]
    Run(#[from] RunError),
    /// A step of building or running the rig failed: `what` names the step or the field, the
    /// cause is the source.
    #[error("{what}")]
    Context {
        /// The step or field.
        what: String,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An error of a part the rig assembles (solver, plugin, analysis), unchanged.
    #[error(transparent)]
    Part(Box<dyn std::error::Error + Send + Sync>),
    /// A value or combination the rig cannot use, with the reason.
    #[error("{0}")]
    Invalid(String),
}

impl RigError {
    /// A part's error, unchanged (its message and its sources).
    pub fn part(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        RigError::Part(Box::new(e))
    }
}

/// The whole chain of an error as the CLI prints it: its message, then each source's, joined
/// by ": " (a `RigError`'s own `{}` is the outermost message only).
pub use smartbridge::chain_text;

/// `Result` with [`RigError`].
pub type Result<T, E = RigError> = std::result::Result<T, E>;

/// `.context(…)` for any error: the error becomes the source of a [`RigError::Context`].
pub trait Context<T> {
    /// Name the step that failed.
    fn context(self, what: impl Into<String>) -> Result<T>;
    /// Name the step that failed, built only on failure.
    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.map_err(|e| RigError::Context {
            what: what.into(),
            source: Box::new(e),
        })
    }

    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| RigError::Context {
            what: what().into(),
            source: Box::new(e),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.ok_or_else(|| RigError::Invalid(what.into()))
    }

    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.ok_or_else(|| RigError::Invalid(what().into()))
    }
}

/// Return early with a [`RigError::Invalid`] built like `format!`.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::RigError::Invalid(format!($($arg)*)))
    };
}
pub(crate) use bail;
