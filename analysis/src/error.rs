//! Errors of the analysis crate.

/// Everything that can go wrong in an analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// The requested window does not fit in the data.
    #[error(
        "window of {len} samples from sample {start} exceeds the {available} samples of {series}"
    )]
    WindowOutOfRange {
        /// First sample of the window.
        start: usize,
        /// Samples in the window.
        len: usize,
        /// Samples available.
        available: usize,
        /// Which series is too short.
        series: String,
    },
    /// A window or series is empty.
    #[error("{0} is empty")]
    Empty(String),
    /// A parameter is out of its range.
    #[error("invalid parameter {name} = {value}: {why}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        why: &'static str,
    },
    /// A sample is NaN or infinite.
    #[error("{series} has a non-finite sample at index {index}")]
    NonFinite {
        /// Which series.
        series: String,
        /// Where.
        index: usize,
    },
    /// Two series (or a series and a matrix) that must agree in length do not.
    #[error("{what}: expected {expected} samples, got {got}")]
    LengthMismatch {
        /// Which series (and what it must match).
        what: String,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A numerical step failed (a singular system, too few samples for the model).
    #[error("{0}")]
    Numerical(String),
}

/// Result alias of the analysis crate.
pub type Result<T, E = AnalysisError> = std::result::Result<T, E>;

pub(crate) fn positive(name: &'static str, value: f64) -> Result<()> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(AnalysisError::InvalidParameter {
            name,
            value,
            why: "must be positive and finite",
        })
    }
}

pub(crate) fn finite(series: &str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(AnalysisError::NonFinite {
            series: series.to_string(),
            index,
        }),
        None => Ok(()),
    }
}

pub(crate) fn same_len(what: &str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(AnalysisError::LengthMismatch {
            what: what.to_string(),
            expected,
            got,
        })
    }
}
