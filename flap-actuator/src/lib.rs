//! flap-actuator: the SmartBridge flap drives (seed ch. 6) — a DC motor behind a 53:1
//! gearhead, positioned by a cascaded controller (PI current loop ≤ 18 V inside a PID
//! position loop ≤ 3 A with speed and acceleration feed-forward, Eq 6.2), loaded by gravity,
//! wind with stall (Eq 6.3–6.8) and the deck's inertial reaction; plus two reduced models
//! (a second-order lag, calibrated to the full model, and an ideal actuator).
//!
//! Units and signs: `docs/conventions.md`. Flap angles are positive nose-up; a hinge torque
//! is positive when it drives the flap angle positive.
//!
//! The engine calls [`FlapActuator::advance`] once per plant step `dt_s`, which must be an
//! integer multiple of the actuator's internal loop periods.

#![warn(missing_docs)]

pub mod bank;
pub mod calibrate;
pub mod config;
pub mod dc_motor;
pub mod error;
pub mod metrics;
pub mod plant;
pub mod reduced;
pub mod snapshot;
pub mod torque;
pub mod trig;

use serde::{Deserialize, Serialize};

pub use bank::{ActuatorBank, Member, MemberError};
pub use calibrate::{CalibrationOptions, CalibrationSignal, calibrate_second_order_lag};
pub use config::{
    AntiWindup, CascadeConfig, DcMotorConfig, ENCODER_STEPS_PER_FLAP_REV, FlapInertia, Gearhead,
    Limits, MotionProfile, MotorConstants, PositionGains,
};
pub use dc_motor::DcMotorActuator;
pub use error::ActuatorError;
pub use plant::{MotorPlant, PlantState};
pub use reduced::{IdealActuator, SecondOrderLagActuator, SecondOrderLagConfig};
pub use snapshot::{ActuatorSnapshot, DcMotorSnapshot};
pub use torque::{Edge, GravityTorque, HeldTorque, LiftModel, WindTorque};

/// What the flap's surroundings impose on it during one plant step (held over the step).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapEnvironment {
    /// Local wind speed at the flap, m/s.
    pub wind_mps: f64,
    /// Added to the flap angle to get its angle to the flow θ_w: deck pitch plus wind
    /// incidence, rad.
    pub flow_angle_offset_rad: f64,
    /// Deck pitch, rad (the gravity torque depends on the flap's absolute angle).
    pub deck_pitch_rad: f64,
    /// The deck's inertial reaction torque at the hinge (from the deck model), N m, positive
    /// towards positive flap angle.
    pub reaction_torque_nm: f64,
}

/// The observable state of a flap actuator.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FlapState {
    /// Flap angle relative to the deck, rad.
    pub angle_rad: f64,
    /// Flap rate, rad/s.
    pub rate_rad_s: f64,
    /// Flap acceleration, rad/s².
    pub accel_rad_s2: f64,
    /// Angle as the encoder reports it (quantized), rad.
    pub measured_angle_rad: f64,
    /// The controller's reference (setpoint after the software limit and the profile), rad.
    pub reference_angle_rad: f64,
    /// Armature current, A (0 for the reduced models).
    pub current_a: f64,
    /// Current command of the position loop, A (0 for the reduced models).
    pub current_command_a: f64,
    /// Armature voltage, V (0 for the reduced models).
    pub voltage_v: f64,
}

/// A flap actuator as the engine sees it.
pub trait FlapActuator: Send {
    /// Advance by `dt_s` (an integer multiple of the internal loop periods) towards
    /// `setpoint_rad`, with `env` held over the step.
    fn advance(
        &mut self,
        dt_s: f64,
        setpoint_rad: f64,
        env: &FlapEnvironment,
    ) -> Result<FlapState, ActuatorError>;
    /// The current state.
    fn state(&self) -> FlapState;
    /// Whether [`Self::advance`] reads its [`FlapEnvironment`] (the rig skips computing the
    /// deck's reaction on the flaps when no actuator does). Default `true`.
    fn uses_environment(&self) -> bool {
        true
    }
    /// Back to rest at 0 rad with all controller states cleared.
    fn reset(&mut self);
    /// Its complete dynamic state (plant, loops, counters).
    fn snapshot(&self) -> ActuatorSnapshot;
    /// Back into a state from [`Self::snapshot`] of an actuator of the same model and
    /// configuration.
    fn restore(&mut self, s: &ActuatorSnapshot) -> Result<(), ActuatorError>;
}

/// The actuator model of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ActuatorConfig {
    /// The full DC-motor model with its cascade.
    Full(Box<DcMotorConfig>),
    /// A second-order lag (optionally rate limited).
    SecondOrderLag(SecondOrderLagConfig),
    /// Follows the setpoint exactly (within the software limit).
    Ideal,
}

impl ActuatorConfig {
    /// Build the actuator.
    pub fn build(&self) -> Result<Box<dyn FlapActuator>, ActuatorError> {
        Member::build(self).map(Member::into_actuator)
    }

    /// Check every parameter (what [`Self::build`] checks, without building).
    pub fn validate(&self) -> Result<(), ActuatorError> {
        match self {
            Self::Full(c) => c.validate(),
            Self::SecondOrderLag(c) => c.validate(),
            Self::Ideal => Ok(()),
        }
    }
}
