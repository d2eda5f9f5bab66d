//! Errors of the sim-core crate.

use thiserror::Error;

/// Configuration and setup errors. Run-time stops (blow-up, requested stop, Ctrl-C, solver
/// failure) are not errors: they are reported as a [`crate::StopReason`].
#[derive(Debug, Error)]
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
    SolverSetup(diffsol::error::DiffsolError),
    /// A snapshot that cannot be resumed (wrong integrator, step past the end, parts that do
    /// not fit).
    #[error("snapshot: {0}")]
    Snapshot(SnapshotError),
    /// The exact integrator was asked for a system that is not affine in its state.
    #[error(
        "integrator LinearExact needs a model that is linear in its state (no amplitude \
         damping, no effect plugin); use Rk4"
    )]
    NotAffine,
}

/// Why a run cannot be continued from a snapshot ([`crate::Engine::resume`]).
#[derive(Debug, Error)]
pub enum SnapshotError {
    /// The snapshot's step is beyond the step the run is asked to end at.
    #[error("snapshot at step {step} is past the end step {end_step}")]
    PastEnd {
        /// The snapshot's step.
        step: u64,
        /// The end step asked for.
        end_step: u64,
    },
    /// The engine does not integrate with RK4.
    #[error(
        "resuming needs the RK4 integrator (the adaptive solver's history is not part of a \
         snapshot, and the exact integrator would re-probe its state matrix at another input, \
         which is not bit-identical)"
    )]
    NeedsRk4,
    /// The discrete parts refused their saved state.
    #[error("parts: {0}")]
    Parts(RestoreError),
}

/// Why a saved state cannot be put back into a component ([`crate::Snapshot::restore`]).
#[derive(Debug, Error)]
pub enum RestoreError {
    /// The saved state does not fit the component (it was taken from one built from another
    /// configuration): what does not fit.
    #[error("{0}")]
    Mismatch(String),
    /// A sub-part of the component refused its saved state.
    #[error("{part}: {cause}")]
    Part {
        /// The sub-part (e.g. `wind`, `actuator l1`).
        part: String,
        /// Why it refused (its text is part of this error's message).
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl RestoreError {
    /// `source` as the refusal of sub-part `part`.
    pub fn part(
        part: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        RestoreError::Part {
            part: part.into(),
            cause: Box::new(source),
        }
    }
}

/// Why an integrator could not advance the state over an interval; the engine reports it as
/// [`crate::StopReason::SolverFailed`] with this text.
#[derive(Debug, Error)]
pub(crate) enum StepError {
    /// The adaptive (diffsol) solver failed.
    #[error(transparent)]
    Adaptive(#[from] diffsol::error::DiffsolError),
    /// The exact integrator's probed state matrix or forcing is not finite.
    #[error("non-finite state matrix (row {row})")]
    NonFiniteMatrix {
        /// The first row found non-finite.
        row: usize,
    },
    /// The exact integrator found the system not affine in its state.
    #[error(
        "the system is not affine in its state (derivative {index}: {derivative} against the \
         affine model's {affine}); the exact integrator needs a linear model, use RK4"
    )]
    NotAffine {
        /// Which derivative.
        index: usize,
        /// Its value at the probe state.
        derivative: f64,
        /// What the affine model predicts there.
        affine: f64,
    },
    /// The matrix exponential of the exact integrator failed.
    #[error("the exponential of the state matrix over {h_s} s failed")]
    Exponential {
        /// The interval, s.
        h_s: f64,
    },
}
