//! sim-core: the generic fixed-step, multi-rate, deterministic simulation engine of
//! flutterlab, its adaptive diffsol reference solver, and the wind model.
//!
//! See `README.md` of this crate for the ordering of a step, the rates, the integrators and
//! the assumptions of the wind model.

#![warn(missing_docs)]

mod adaptive;
pub mod engine;
pub mod error;
mod exact;
mod expm;
mod modes;
pub mod rk4;
pub mod safety;
pub mod schedule;
pub mod snapshot;
pub mod system;
pub mod wind;

pub use engine::{Engine, RunSummary, StopReason};
pub use error::SimError;
pub use rk4::Rk4;
pub use safety::{SafetyConfig, SafetySwitch};
pub use schedule::{AdaptiveMethod, EngineConfig, IntegratorConfig, Schedule};
pub use snapshot::{EngineSnapshot, Snapshot};
pub use system::{ContinuousSystem, Ctx, DiscreteParts, Event, Flow, Observer, Phase, View};
pub use wind::{WindConfig, WindField, WindSample};
