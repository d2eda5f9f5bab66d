//! How a run ended: its class ([`StopKind`], with the exit code of `flutterlab run`) and the
//! errors of a run that could not start or whose recording failed ([`RunError`]).

use std::path::PathBuf;

use serde::Serialize;
use sim_core::{Phase, StopReason};

/// Why a run ended, as a class: each has its own exit code of `flutterlab run`
/// (docs/reliability.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopKind {
    /// All steps were done (exit 0).
    Completed,
    /// The controller (a plugin: error status, caught panic, non-finite or out-of-range
    /// set-point), an effect plugin or an actuator failed during the run (exit 1).
    ComponentFault,
    /// The scenario could not be started: a plugin's `create` failed or panicked (exit 2,
    /// like every other refused input).
    NotStarted,
    /// The state became non-finite (numerical blow-up) or the adaptive solver failed (exit 3).
    Numerical,
    /// The recording could not be written (disk full, I/O error) (exit 4).
    Output,
    /// A plugin call did not return within its budget, `step_budget_s` (exit 5).
    Hang,
    /// Ctrl-C (exit 130, the shell's 128 + SIGINT).
    Interrupted,
}

impl StopKind {
    /// The exit code of `flutterlab run` for a run that ended this way.
    pub fn exit_code(self) -> u8 {
        match self {
            StopKind::Completed => 0,
            StopKind::ComponentFault => 1,
            StopKind::NotStarted => 2,
            StopKind::Numerical => 3,
            StopKind::Output => 4,
            StopKind::Hang => 5,
            StopKind::Interrupted => 130,
        }
    }

    pub(crate) fn of(reason: &StopReason) -> Self {
        match reason {
            StopReason::Completed => StopKind::Completed,
            StopReason::NonFinite { .. } | StopReason::SolverFailed { .. } => StopKind::Numerical,
            StopReason::Interrupted { .. } => StopKind::Interrupted,
            StopReason::Requested { phase, reason, .. } => match phase {
                Phase::Observe => StopKind::Output,
                _ if reason.contains(controllers::plugin::HUNG) => StopKind::Hang,
                _ => StopKind::ComponentFault,
            },
        }
    }
}

/// A run that could not start or whose recording failed; `flutterlab run` exits with
/// [`RunError::exit_code`]. Other errors (a bad scenario) are the other [`crate::RigError`]s
/// (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run could not start (e.g. a plugin's `create` failed); the recording, if one was
    /// asked for, holds the reason.
    #[error("{message}{}", recording_note(.recording))]
    NotStarted {
        /// Why it could not start.
        message: String,
        /// The recording that holds the reason, if one was asked for.
        recording: Option<PathBuf>,
    },
    /// The output folder or the recording could not be created or written.
    #[error("{message}")]
    Output {
        /// What could not be created or written, and why.
        message: String,
        /// The run's own end, if it ran.
        stop_reason: Option<String>,
    },
}

fn recording_note(r: &Option<PathBuf>) -> String {
    r.as_ref()
        .map(|p| format!(" (recording {} says why)", p.display()))
        .unwrap_or_default()
}

impl RunError {
    /// Exit code of `flutterlab run`.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::NotStarted { message, .. } if message.contains(controllers::plugin::HUNG) => {
                StopKind::Hang.exit_code()
            }
            RunError::NotStarted { .. } => StopKind::NotStarted.exit_code(),
            RunError::Output { .. } => StopKind::Output.exit_code(),
        }
    }
}
