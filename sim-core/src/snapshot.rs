//! Serialize–restore of a run: the complete dynamic state of the engine and of the discrete
//! parts at a step, to continue a run later (or elsewhere) bit for bit.
//!
//! What an [`EngineSnapshot`] holds: the step counter, the continuous state at that step, the
//! integrator step count, and the discrete parts' own state ([`Snapshot::State`]: controller,
//! actuator and PID internals, wind switch-off, safety trip, …). The wind's turbulence is a
//! deterministic function of the step (its random phases are drawn once from the seed when the
//! field is built), so it needs no RNG state. The RK4 integrator keeps nothing between steps
//! but scratch, and its time is formed from the integer substep counter, so a run continued
//! from a snapshot takes exactly the same floating-point operations as the uninterrupted run.
//! The adaptive (diffsol) solver keeps a history (order, step size, Nordsieck array) that is
//! not part of the snapshot: resuming is supported for RK4 only
//! ([`crate::SnapshotError::NeedsRk4`] otherwise).

use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::error::RestoreError;

/// Discrete parts (or any component) whose dynamic state can be saved and restored.
pub trait Snapshot {
    /// The saved state: plain data that serializes.
    type State: Serialize + DeserializeOwned + Clone + PartialEq + std::fmt::Debug;
    /// The current dynamic state.
    fn snapshot(&self) -> Self::State;
    /// Put the component back into `state` (taken from a component built from the same
    /// configuration). The error says which part of the state does not fit.
    fn restore(&mut self, state: &Self::State) -> Result<(), RestoreError>;
}

/// The complete dynamic state of a run at `step`: continue it with
/// [`crate::Engine::resume`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineSnapshot<S> {
    /// The base step the state is at.
    pub step: u64,
    /// The continuous state at `step`.
    pub state: Vec<f64>,
    /// Integrator steps taken up to `step`.
    pub integrator_steps: u64,
    /// The discrete parts' state.
    pub parts: S,
}
