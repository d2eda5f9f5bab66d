//! The error of a tunnel part's configuration.

/// An invalid configuration of a tunnel part: which part (`wind`, `safety`), the field (a
/// path inside that part's configuration, e.g. `mean_speed[1].speed_mps`) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{part} configuration: {field}: {message}")]
pub struct ConfigError {
    /// The part: `wind` or `safety`.
    pub part: &'static str,
    /// The field's path inside the part's configuration.
    pub field: String,
    /// What is wrong.
    pub message: String,
}
