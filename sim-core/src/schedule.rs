//! Time base and rates: integer step counts × a base step.

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// Relative tolerance when checking that a ratio of two periods is an integer.
const RATIO_TOL: f64 = 1e-9;

/// Which integrator advances the continuous states between discrete events.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum IntegratorConfig {
    /// Classical 4th-order Runge–Kutta with a fixed step `dt_s` (s); `dt_s` must divide the
    /// base step an integer number of times (1 ms base step and `dt_s` 0.5 ms → 2 substeps).
    Rk4 {
        /// RK4 step, s.
        dt_s: f64,
    },
    /// diffsol adaptive implicit solver (reference solution), integrating between the
    /// discrete events with inputs held.
    Adaptive {
        /// The method; BDF by default.
        #[serde(default)]
        method: AdaptiveMethod,
        /// Relative tolerance, –.
        rtol: f64,
        /// Absolute tolerance, in the units of each state.
        atol: f64,
        /// Cap on the number of internal solver steps over the whole run (diffsol's default
        /// is 5000, counted across calls; we default to 10 000 000).
        #[serde(default = "default_max_steps")]
        max_steps: usize,
    },
    /// Exact discretization of a system affine in its state and independent of time
    /// (`dx/dt = A(u) x + b(u)`, [`crate::ContinuousSystem::is_affine_in_state`]): each interval
    /// between discrete events is one step `x ← Φ x + Ψ b(u)` with `Φ = e^{A h}` and
    /// `Ψ = ∫₀ʰ e^{A s} ds`, exact for the held input up to rounding. `A` is probed from the
    /// right-hand side and rebuilt whenever the input changes it
    /// ([`crate::ContinuousSystem::same_state_matrix`], e.g. a new wind speed).
    LinearExact,
}

fn default_max_steps() -> usize {
    10_000_000
}

/// The adaptive method of diffsol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum AdaptiveMethod {
    /// Variable-order BDF (NDF), for stiff systems.
    #[default]
    Bdf,
    /// ESDIRK34 (4th-order singly diagonally implicit Runge–Kutta).
    Esdirk34,
    /// TR-BDF2.
    TrBdf2,
}

/// Engine configuration: base step, the periods of the discrete parts, the integrator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// Base step, s (e.g. 1 ms). Simulation time is `step × base_step_s`.
    pub base_step_s: f64,
    /// Sensor sampling period, s (e.g. 5 ms = 200 Hz, Eq 5.2).
    pub sensor_period_s: f64,
    /// Controller tick period, s (e.g. 5 ms = 200 Hz CAN loop).
    pub control_period_s: f64,
    /// Period of the actuating discrete subsystems (flap position controllers), s.
    pub actuator_period_s: f64,
    /// Observer (recording / viewer) period, s.
    pub record_period_s: f64,
    /// Integrator of the continuous states.
    pub integrator: IntegratorConfig,
}

impl EngineConfig {
    /// The SmartBridge loop: 1 ms base step, sensors and controller at 200 Hz, actuators at
    /// 1 kHz, recording at 200 Hz, RK4 at 1 ms.
    pub fn smartbridge_default() -> Self {
        Self {
            base_step_s: 1e-3,
            sensor_period_s: 5e-3,
            control_period_s: 5e-3,
            actuator_period_s: 1e-3,
            record_period_s: 5e-3,
            integrator: IntegratorConfig::Rk4 { dt_s: 1e-3 },
        }
    }
}

/// Validated schedule: every rate as an integer number of base steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// Base step, s.
    pub dt_s: f64,
    /// Sensor sampling every this many base steps.
    pub sample_every: u64,
    /// Controller tick every this many base steps.
    pub control_every: u64,
    /// Actuators every this many base steps.
    pub actuate_every: u64,
    /// Observers every this many base steps.
    pub observe_every: u64,
}

/// `value / base` as an integer ≥ 1, or an error naming both.
pub fn integer_ratio(
    what: &'static str,
    value_s: f64,
    base_what: &'static str,
    base_s: f64,
) -> Result<u64, SimError> {
    for (w, v) in [(what, value_s), (base_what, base_s)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(SimError::NonPositive { what: w, value: v });
        }
    }
    let ratio = value_s / base_s;
    let n = ratio.round();
    if n < 1.0 || (ratio - n).abs() > RATIO_TOL * n.max(1.0) || n > u64::MAX as f64 {
        return Err(SimError::NonIntegerRatio {
            what,
            value_s,
            base_what,
            base_s,
            ratio,
        });
    }
    Ok(n as u64)
}

impl Schedule {
    /// Validate a configuration: every period must be an integer multiple of the base step.
    pub fn new(cfg: &EngineConfig) -> Result<Self, SimError> {
        let b = cfg.base_step_s;
        let base = "base_step_s";
        let s = Self {
            dt_s: b,
            sample_every: integer_ratio("sensor_period_s", cfg.sensor_period_s, base, b)?,
            control_every: integer_ratio("control_period_s", cfg.control_period_s, base, b)?,
            actuate_every: integer_ratio("actuator_period_s", cfg.actuator_period_s, base, b)?,
            observe_every: integer_ratio("record_period_s", cfg.record_period_s, base, b)?,
        };
        match cfg.integrator {
            IntegratorConfig::Rk4 { dt_s } => {
                integer_ratio("base_step_s", b, "integrator.dt_s", dt_s)?;
            }
            IntegratorConfig::Adaptive { rtol, atol, .. } => {
                if !(rtol.is_finite() && rtol > 0.0 && atol.is_finite() && atol > 0.0) {
                    return Err(SimError::Tolerance { rtol, atol });
                }
            }
            IntegratorConfig::LinearExact => {}
        }
        Ok(s)
    }

    /// Time of a step, s: `step × dt_s` (never accumulated).
    #[inline]
    pub fn time_s(&self, step: u64) -> f64 {
        step as f64 * self.dt_s
    }

    /// Number of base steps in a duration; the duration must be an integer multiple of the
    /// base step.
    pub fn steps_for(&self, duration_s: f64) -> Result<u64, SimError> {
        integer_ratio("duration_s", duration_s, "base_step_s", self.dt_s)
    }

    /// Is any discrete part (sensors, controller, actuators) due at this step?
    #[inline]
    pub fn discrete_due(&self, step: u64) -> bool {
        step.is_multiple_of(self.sample_every)
            || step.is_multiple_of(self.control_every)
            || step.is_multiple_of(self.actuate_every)
    }

    /// The first step after `step` at which a discrete part or an observer is due,
    /// capped at `end`.
    pub fn next_event_after(&self, step: u64, end: u64) -> u64 {
        let next = |every: u64| (step / every + 1) * every;
        next(self.sample_every)
            .min(next(self.control_every))
            .min(next(self.actuate_every))
            .min(next(self.observe_every))
            .min(end)
    }
}
