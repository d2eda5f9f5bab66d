//! Errors of the flap-actuator crate.

use thiserror::Error;

/// Everything that can go wrong when building or stepping an actuator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ActuatorError {
    /// A configuration value is out of its physical range.
    #[error("invalid actuator parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must be in.
        reason: &'static str,
    },
    /// The plant step is not an integer multiple of a loop period.
    #[error(
        "plant step {dt_s} s is not an integer multiple of the {loop_name} period {period_s} s"
    )]
    StepNotMultiple {
        /// The plant step, s.
        dt_s: f64,
        /// The loop's period, s.
        period_s: f64,
        /// Which loop.
        loop_name: &'static str,
    },
    /// A snapshot of another actuator model was given to `restore`.
    #[error("cannot restore a {actuator} actuator from a snapshot of model {snapshot}")]
    SnapshotModel {
        /// This actuator's model.
        actuator: &'static str,
        /// The snapshot's model.
        snapshot: &'static str,
    },
    /// Calibration of the reduced model failed.
    #[error("calibration failed: {0}")]
    Calibration(String),
}

pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), ActuatorError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<(), ActuatorError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::InvalidParameter {
            name,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// Number of `period_s` in `dt_s`, or an error when it is not an integer (relative 1e-9).
pub(crate) fn steps_per(
    dt_s: f64,
    period_s: f64,
    loop_name: &'static str,
) -> Result<u64, ActuatorError> {
    let err = ActuatorError::StepNotMultiple {
        dt_s,
        period_s,
        loop_name,
    };
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(err);
    }
    let n = (dt_s / period_s).round();
    if n < 1.0 || ((n * period_s - dt_s).abs() > 1e-9 * dt_s) {
        return Err(err);
    }
    Ok(n as u64)
}
