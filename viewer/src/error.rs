//! Errors of the viewer crate.

use thiserror::Error;

/// What can go wrong while streaming a run to Rerun or reading an `.rrd` back.
#[derive(Debug, Error)]
pub enum ViewerError {
    /// A geometry or option value is out of range; the text names the field.
    #[error("invalid {field}: {reason}")]
    Invalid {
        /// Field path, e.g. `sections[2].span_m`.
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// The Rerun recording stream could not be created (file, spawn, connection).
    #[error("rerun")]
    Stream(#[from] rerun::RecordingStreamError),
    /// Spawning a viewer failed (e.g. no `rerun` binary on the PATH).
    #[error(
        "spawning the Rerun viewer failed (install a matching viewer: `pip install rerun-sdk=={version}`)"
    )]
    Spawn {
        /// The SDK's error.
        source: rerun::RecordingStreamError,
        /// Version of the Rerun SDK this crate is built with.
        version: String,
    },
    /// Data could not be serialized into Rerun components.
    #[error("rerun serialization")]
    Serialization(#[from] rerun::SerializationError),
    /// The layout's messages could not be built.
    #[error("rerun blueprint: {0}")]
    Blueprint(&'static str),
    /// Flushing the sink failed or timed out.
    #[error("flushing the Rerun sink failed: {0}")]
    Flush(String),
    /// A step counter or time does not fit Rerun's signed 64-bit timeline.
    #[error("step {step} (× {step_ns} ns) does not fit a Rerun timeline")]
    TimeOverflow {
        /// Step counter.
        step: u64,
        /// Nanoseconds per step.
        step_ns: u64,
    },
    /// Reading an `.rrd` file failed.
    #[error("reading {path}: {reason}")]
    Read {
        /// File.
        path: String,
        /// What failed.
        reason: String,
    },
}

/// Result with [`ViewerError`].
pub type Result<T> = std::result::Result<T, ViewerError>;

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ViewerError {
    ViewerError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}
