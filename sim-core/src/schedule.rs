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

    /// The due steps of every part from step `k0` on (a run or a resumed run starting there).
    pub fn dues_from(&self, k0: u64) -> Dues {
        let every = [
            self.sample_every,
            self.control_every,
            self.actuate_every,
            self.observe_every,
        ];
        Dues {
            every,
            // the discrete parts are due at `k0` itself when it is a multiple; the observers
            // saw `k0` before the loop (or in the run that took the snapshot)
            next: std::array::from_fn(|i| {
                let first = k0.div_ceil(every[i]).saturating_mul(every[i]);
                if i == OBSERVE && first == k0 {
                    first.saturating_add(every[i])
                } else {
                    first
                }
            }),
        }
    }
}

/// Index of the observers in [`Dues`] (after sample, control, actuate).
pub const OBSERVE: usize = 3;

/// The next step at which each part (sample, control, actuate, observe) is due, kept by
/// adding periods: no division per step (eight `u64` divisions an interval were a few per cent
/// of an interval at the control rate). The engine lands on every due step, so none is passed.
#[derive(Debug, Clone, Copy)]
pub struct Dues {
    every: [u64; 4],
    next: [u64; 4],
}

impl Dues {
    /// Is part `i` due at step `k`? If so, its next due step is set one period on.
    #[inline]
    pub fn take(&mut self, i: usize, k: u64) -> bool {
        debug_assert!(self.next[i] >= k, "a due step was passed");
        let due = self.next[i] == k;
        if due {
            self.next[i] = self.next[i].saturating_add(self.every[i]);
        }
        due
    }

    /// The first step at which any part is due next, capped at `end` (after the parts due
    /// at the current step were taken).
    #[inline]
    pub fn next_event(&self, end: u64) -> u64 {
        self.next.iter().fold(end, |m, &n| m.min(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The due steps kept by adding periods are the multiples of each period, whatever the
    /// periods and the start step (a resumed run starts anywhere).
    #[test]
    fn dues_are_the_multiples_of_each_period() {
        for every in [
            [5, 5, 1, 5],
            [5, 5, 5, 5],
            [3, 6, 4, 7],
            [1, 1, 1, 1],
            [2, 9, 9, 4],
        ] {
            for k0 in [0, 1, 7, 36, 84] {
                let end = k0 + 200;
                let mut dues = Schedule {
                    dt_s: 1e-3,
                    sample_every: every[0],
                    control_every: every[1],
                    actuate_every: every[2],
                    observe_every: every[3],
                }
                .dues_from(k0);
                let mut k = k0;
                while k < end {
                    for (i, e) in every.iter().enumerate().take(OBSERVE) {
                        assert_eq!(
                            dues.take(i, k),
                            k % e == 0,
                            "{every:?} from {k0}, part {i} at {k}"
                        );
                    }
                    // the first step after k at which anything is due, by division
                    let expected = every
                        .iter()
                        .map(|e| (k / e + 1) * e)
                        .min()
                        .unwrap()
                        .min(end);
                    k = dues.next_event(end);
                    assert_eq!(k, expected, "{every:?} from {k0}");
                    assert_eq!(
                        dues.take(OBSERVE, k),
                        k % every[OBSERVE] == 0,
                        "observe at {k}"
                    );
                }
            }
        }
    }
}
