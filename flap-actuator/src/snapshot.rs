//! The dynamic state of an actuator, to save a run and continue it bit for bit
//! ([`crate::FlapActuator::snapshot`], [`crate::FlapActuator::restore`]).

use serde::{Deserialize, Serialize};

use crate::plant::PlantState;

/// Everything of a [`crate::DcMotorActuator`] that changes during a run: the motor plant,
/// the tick counter of the current loop, the PI current loop, the PID position loop with its
/// derivative filter, the trajectory generator and the extremes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcMotorSnapshot {
    /// Motor shaft: current, speed, angle.
    pub plant: [f64; 3],
    /// Current-loop ticks since the last reset.
    pub tick: u64,
    /// Integral of the current loop, V.
    pub current_integral_v: f64,
    /// Armature voltage of the last tick, V.
    pub voltage_v: f64,
    /// Integral of the position loop, A.
    pub position_integral_a: f64,
    /// Filtered derivative of the position loop, A.
    pub derivative_a: f64,
    /// Position error of the last update (motor shaft), rad.
    pub previous_error_rad: f64,
    /// No position update yet since the reset.
    pub first_update: bool,
    /// Current command, A.
    pub current_command_a: f64,
    /// Encoder reading of the last position update, rad.
    pub measured_flap_rad: f64,
    /// Trajectory generator: position, velocity, acceleration at the flap.
    pub profile: [f64; 3],
    /// Flap acceleration over the last tick, rad/s².
    pub accel_flap_rad_s2: f64,
    /// Extremes: voltage, current command, angle, reference.
    pub extremes: [f64; 4],
}

impl DcMotorSnapshot {
    pub(crate) fn plant_state(&self) -> PlantState {
        PlantState {
            current_a: self.plant[0],
            speed_rad_s: self.plant[1],
            angle_rad: self.plant[2],
        }
    }
}

/// The dynamic state of any actuator of this crate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ActuatorSnapshot {
    /// [`crate::DcMotorActuator`].
    DcMotor(DcMotorSnapshot),
    /// [`crate::SecondOrderLagActuator`]: angle, rate, reference, acceleration.
    SecondOrderLag([f64; 4]),
    /// [`crate::IdealActuator`]: angle, rate, acceleration.
    Ideal([f64; 3]),
}

impl ActuatorSnapshot {
    /// The model name, for errors.
    pub fn model(&self) -> &'static str {
        match self {
            Self::DcMotor(_) => "DcMotor",
            Self::SecondOrderLag(_) => "SecondOrderLag",
            Self::Ideal(_) => "Ideal",
        }
    }
}
