//! Errors of the sim-core crate.

use thiserror::Error;

/// Configuration and setup errors. Run-time stops (blow-up, requested stop, Ctrl-C, solver
/// failure) are not errors: they are reported as a [`crate::StopReason`].
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A period or duration is not a positive, finite number.
    #[error("{what} must be positive and finite, got {value} s")]
    NonPositive {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A period is not an integer multiple of the base step (or the RK4 step does not divide
    /// the base step).
    #[error(
        "{what} = {value_s} s is not an integer multiple of {base_what} = {base_s} s \
         (ratio {ratio}); all rates must be integer multiples of the base step"
    )]
    NonIntegerRatio {
        /// Which quantity.
        what: &'static str,
        /// Its value, s.
        value_s: f64,
        /// The quantity it must be a multiple of.
        base_what: &'static str,
        /// That value, s.
        base_s: f64,
        /// The offending ratio.
        ratio: f64,
    },
    /// The initial state does not have the system's number of states.
    #[error("initial state has {got} entries, the system has {expected} states")]
    StateLength {
        /// `n_states()` of the system.
        expected: usize,
        /// Length of the given state.
        got: usize,
    },
    /// Invalid adaptive-solver tolerances.
    #[error("adaptive solver tolerances must be positive and finite (rtol {rtol}, atol {atol})")]
    Tolerance {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// The adaptive solver could not be set up.
    #[error("adaptive solver setup failed: {0}")]
    SolverSetup(String),
    /// A snapshot that cannot be resumed (wrong integrator, step past the end, parts that do
    /// not fit).
    #[error("snapshot: {0}")]
    Snapshot(String),
    /// The exact integrator was asked for a system that is not affine in its state.
    #[error(
        "integrator LinearExact needs a model that is linear in its state (no amplitude \
         damping, no effect plugin); use Rk4"
    )]
    NotAffine,
}
