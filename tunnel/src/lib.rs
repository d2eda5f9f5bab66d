//! tunnel: the wind tunnel around the SmartBridge deck (seed ch. 13–14) — the wind field
//! the sections see ([`wind`]: mean-speed schedule, funnel and ramp, seeded turbulence,
//! truck, pitot, switch-off) and the laser safety switch that stops the fan ([`safety`]).
//!
//! These are rig parts that the engine steps, not engine parts: both implement
//! [`sim_core::Snapshot`], so a run resumes bit for bit. See `README.md` for the wind
//! model's assumptions.

#![warn(missing_docs)]

pub mod error;
mod modes;
pub mod safety;
pub mod wind;

pub use error::ConfigError;
pub use safety::{SafetyConfig, SafetySwitch};
pub use wind::{WindConfig, WindField, WindSample};
