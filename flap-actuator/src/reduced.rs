//! Reduced actuator models: a second-order lag and the ideal actuator (seed ch. 7: "a
//! simpler second, or even first, order system description (calibrated to the operating wind
//! speed) would be a better option" than the full model inside the deck simulation).

use nalgebra::{Matrix2, Matrix3, Vector2};
use serde::{Deserialize, Serialize};

use crate::config::Limits;
use crate::error::{ActuatorError, check_positive};
use crate::snapshot::ActuatorSnapshot;
use crate::{FlapActuator, FlapEnvironment, FlapState};

/// θ̈ = ω² (r − θ) − 2 ζ ω θ̇, with r the setpoint after the software limit and an optional
/// rate limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondOrderLagConfig {
    /// Natural frequency ω, rad/s.
    pub omega_rad_s: f64,
    /// Damping ratio ζ.
    pub zeta: f64,
    /// Largest rate of the reference r, rad/s; `None` = no rate limit.
    #[serde(default)]
    pub rate_limit_rad_s: Option<f64>,
    /// Setpoint limits (the hard stop is not used: the lag never leaves the software range
    /// by more than its overshoot).
    #[serde(default)]
    pub limits: Limits,
}

impl SecondOrderLagConfig {
    /// ω, ζ with the default limits and no rate limit.
    pub fn new(omega_rad_s: f64, zeta: f64) -> Self {
        SecondOrderLagConfig {
            omega_rad_s,
            zeta,
            rate_limit_rad_s: None,
            limits: Limits::default(),
        }
    }
}

/// The second-order lag, stepped exactly (ZOH in the reference) at each plant step.
#[derive(Debug, Clone)]
pub struct SecondOrderLagActuator {
    cfg: SecondOrderLagConfig,
    x: Vector2<f64>,
    reference_rad: f64,
    accel_rad_s2: f64,
    cache: Option<(f64, Matrix2<f64>, Vector2<f64>)>,
}

impl SecondOrderLagConfig {
    /// Check every parameter.
    pub fn validate(&self) -> Result<(), ActuatorError> {
        check_positive("omega_rad_s", self.omega_rad_s)?;
        check_positive("zeta", self.zeta)?;
        check_positive("limits.software_limit_deg", self.limits.software_limit_deg)?;
        if let Some(r) = self.rate_limit_rad_s {
            check_positive("rate_limit_rad_s", r)?;
        }
        Ok(())
    }
}

impl SecondOrderLagActuator {
    /// Build, at rest at 0 rad.
    pub fn new(cfg: SecondOrderLagConfig) -> Result<Self, ActuatorError> {
        cfg.validate()?;
        Ok(SecondOrderLagActuator {
            cfg,
            x: Vector2::zeros(),
            reference_rad: 0.0,
            accel_rad_s2: 0.0,
            cache: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SecondOrderLagConfig {
        &self.cfg
    }

    /// Rest at `angle_rad`.
    pub fn reset_at(&mut self, angle_rad: f64) {
        self.x = Vector2::new(angle_rad, 0.0);
        self.reference_rad = angle_rad;
        self.accel_rad_s2 = 0.0;
    }

    fn discretization(&mut self, dt_s: f64) -> (Matrix2<f64>, Vector2<f64>) {
        if let Some((dt, phi, gamma)) = self.cache
            && dt == dt_s
        {
            return (phi, gamma);
        }
        let w = self.cfg.omega_rad_s;
        let z = self.cfg.zeta;
        let m = Matrix3::new(0.0, 1.0, 0.0, -w * w, -2.0 * z * w, w * w, 0.0, 0.0, 0.0) * dt_s;
        let e = m.exp();
        let phi = e.fixed_view::<2, 2>(0, 0).into_owned();
        let gamma = e.fixed_view::<2, 1>(0, 2).into_owned();
        self.cache = Some((dt_s, phi, gamma));
        (phi, gamma)
    }
}

impl FlapActuator for SecondOrderLagActuator {
    fn advance(
        &mut self,
        dt_s: f64,
        setpoint_rad: f64,
        _env: &FlapEnvironment,
    ) -> Result<FlapState, ActuatorError> {
        check_positive("dt_s", dt_s)?;
        let lim = self.cfg.limits.software_limit_deg.to_radians();
        let target = setpoint_rad.clamp(-lim, lim);
        self.reference_rad = match self.cfg.rate_limit_rad_s {
            Some(r) => {
                self.reference_rad + (target - self.reference_rad).clamp(-r * dt_s, r * dt_s)
            }
            None => target,
        };
        let (phi, gamma) = self.discretization(dt_s);
        let rate0 = self.x[1];
        self.x = phi * self.x + gamma * self.reference_rad;
        self.accel_rad_s2 = (self.x[1] - rate0) / dt_s;
        Ok(self.state())
    }

    fn state(&self) -> FlapState {
        FlapState {
            angle_rad: self.x[0],
            rate_rad_s: self.x[1],
            accel_rad_s2: self.accel_rad_s2,
            measured_angle_rad: self.x[0],
            reference_angle_rad: self.reference_rad,
            ..Default::default()
        }
    }

    /// Follows its set-point whatever the loads: the environment is not read.
    fn uses_environment(&self) -> bool {
        false
    }

    fn reset(&mut self) {
        self.reset_at(0.0);
    }

    fn snapshot(&self) -> ActuatorSnapshot {
        ActuatorSnapshot::SecondOrderLag([
            self.x[0],
            self.x[1],
            self.reference_rad,
            self.accel_rad_s2,
        ])
    }

    fn restore(&mut self, s: &ActuatorSnapshot) -> Result<(), ActuatorError> {
        let ActuatorSnapshot::SecondOrderLag([angle, rate, reference, accel]) = *s else {
            return Err(ActuatorError::SnapshotModel {
                actuator: "SecondOrderLag",
                snapshot: s.model(),
            });
        };
        self.x = Vector2::new(angle, rate);
        self.reference_rad = reference;
        self.accel_rad_s2 = accel;
        Ok(())
    }
}

/// Follows the (software-limited) setpoint exactly; rate and acceleration are backward
/// differences of the setpoint over the plant step.
#[derive(Debug, Clone)]
pub struct IdealActuator {
    /// The software limit, rad.
    limit_rad: f64,
    angle_rad: f64,
    rate_rad_s: f64,
    accel_rad_s2: f64,
    /// The last step, s, and its reciprocal (one division per step length, not per step).
    dt_s: f64,
    per_s: f64,
}

impl IdealActuator {
    /// At rest at 0 rad.
    pub fn new(limits: Limits) -> Self {
        IdealActuator {
            limit_rad: limits.software_limit_deg.to_radians(),
            angle_rad: 0.0,
            rate_rad_s: 0.0,
            accel_rad_s2: 0.0,
            dt_s: f64::NAN,
            per_s: f64::NAN,
        }
    }

    /// Take `dt_s` as the step of the following [`Self::follow`]s (checked and its
    /// reciprocal taken once per step length, not per step).
    pub fn use_step(&mut self, dt_s: f64) -> Result<(), ActuatorError> {
        if dt_s != self.dt_s {
            check_positive("dt_s", dt_s)?;
            (self.dt_s, self.per_s) = (dt_s, 1.0 / dt_s);
        }
        Ok(())
    }

    /// [`FlapActuator::advance`] over the step of the last [`Self::use_step`].
    #[inline]
    pub fn follow(&mut self, setpoint_rad: f64) -> FlapState {
        let lim = self.limit_rad;
        let a = setpoint_rad.clamp(-lim, lim);
        // one multiplication by the reciprocal, off the chain of the two differences
        let per_s = self.per_s;
        let rate = (a - self.angle_rad) * per_s;
        self.accel_rad_s2 = (rate - self.rate_rad_s) * per_s;
        self.rate_rad_s = rate;
        self.angle_rad = a;
        self.state()
    }

    /// Rest at `angle_rad`.
    pub fn reset_at(&mut self, angle_rad: f64) {
        self.angle_rad = angle_rad;
        self.rate_rad_s = 0.0;
        self.accel_rad_s2 = 0.0;
    }
}

impl FlapActuator for IdealActuator {
    fn advance(
        &mut self,
        dt_s: f64,
        setpoint_rad: f64,
        _env: &FlapEnvironment,
    ) -> Result<FlapState, ActuatorError> {
        self.use_step(dt_s)?;
        Ok(self.follow(setpoint_rad))
    }

    fn state(&self) -> FlapState {
        FlapState {
            angle_rad: self.angle_rad,
            rate_rad_s: self.rate_rad_s,
            accel_rad_s2: self.accel_rad_s2,
            measured_angle_rad: self.angle_rad,
            reference_angle_rad: self.angle_rad,
            ..Default::default()
        }
    }

    /// Follows its set-point whatever the loads: the environment is not read.
    fn uses_environment(&self) -> bool {
        false
    }

    fn reset(&mut self) {
        self.reset_at(0.0);
    }

    fn snapshot(&self) -> ActuatorSnapshot {
        ActuatorSnapshot::Ideal([self.angle_rad, self.rate_rad_s, self.accel_rad_s2])
    }

    fn restore(&mut self, s: &ActuatorSnapshot) -> Result<(), ActuatorError> {
        let ActuatorSnapshot::Ideal([angle, rate, accel]) = *s else {
            return Err(ActuatorError::SnapshotModel {
                actuator: "Ideal",
                snapshot: s.model(),
            });
        };
        self.angle_rad = angle;
        self.rate_rad_s = rate;
        self.accel_rad_s2 = accel;
        Ok(())
    }
}
