//! sim-core: the generic fixed-step, multi-rate, deterministic simulation engine of
//! flutterlab and its adaptive diffsol reference solver. The wind tunnel is the `tunnel`
//! crate.
//!
//! See `README.md` of this crate for the ordering of a step, the rates and the integrators.

#![warn(missing_docs)]

mod adaptive;
pub mod engine;
pub mod error;
mod exact;
mod expm;
pub mod rk4;
pub mod schedule;
pub mod snapshot;
pub mod system;

pub use engine::Engine;
pub use error::{RestoreError, SimError, SnapshotError};
pub use rk4::Rk4;
pub use schedule::{AdaptiveMethod, EngineConfig, IntegratorConfig, Schedule};
pub use snapshot::{EngineSnapshot, Snapshot};
pub use system::{
    ContinuousSystem, Ctx, DiscreteParts, Event, Flow, Observer, Phase, RunSummary, StopReason,
    View,
};
