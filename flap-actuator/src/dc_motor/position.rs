//! The formulas of one position-loop update, for one motor: the trajectory generator, the
//! encoder and the PID position controller with feed-forward (§6.1, Eq 6.2).
//! [`DcMotorActuator`](super::DcMotorActuator) calls [`PositionConstants::update`] on its
//! motor and `lanes` calls it lane by lane, so both compute the same bits. Written without
//! branches (selects only) so that a loop over lanes vectorizes.

use crate::config::{AntiWindup, DcMotorConfig};

/// The trajectory generator's state, at the flap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct ProfileState {
    pub position_rad: f64,
    pub velocity_rad_s: f64,
    pub acceleration_rad_s2: f64,
}

/// One motor's position-loop state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct PositionState {
    pub profile: ProfileState,
    /// The encoder's flap angle, rad.
    pub measured_flap_rad: f64,
    /// No update has run yet (the derivative then starts from the first error).
    pub first_update: bool,
    /// Error of the last update, motor shaft, rad.
    pub previous_error_rad: f64,
    pub derivative_a: f64,
    pub integral_a: f64,
    /// The current loop's command, A.
    pub current_command_a: f64,
    /// max |current command|, A, and max |reference|, rad, since the last reset.
    pub max_command_a: f64,
    pub max_reference_rad: f64,
}

/// One motor's constants of a position-loop update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PositionConstants {
    /// Period T, s; gear ratio N; software limit, rad (flap).
    pub(super) t: f64,
    pub(super) n: f64,
    pub(super) limit_rad: f64,
    /// The motion profile on, its acceleration a, rad/s², and velocity limit, rad/s.
    pub(super) profile: bool,
    pub(super) max_acc: f64,
    pub(super) max_vel: f64,
    /// The encoder on, and its step, rad (2π / steps per revolution).
    pub(super) encoder: bool,
    pub(super) step_rad: f64,
    pub(super) kp: f64,
    pub(super) ki: f64,
    pub(super) kd: f64,
    pub(super) k_omega: f64,
    pub(super) k_alpha: f64,
    pub(super) current_limit_a: f64,
    pub(super) clamping: bool,
    /// The derivative filter's time constant T_f = K_D / (N K_P), s, and T_f + T.
    pub(super) tf: f64,
    pub(super) tf_t: f64,
}

impl PositionConstants {
    pub(crate) fn new(cfg: &DcMotorConfig) -> Self {
        let c = cfg.controller;
        let g = c.position;
        let tf = if g.kp_a_per_rad > 0.0 {
            g.kd_a_s_per_rad / (c.derivative_filter_n * g.kp_a_per_rad)
        } else {
            0.0
        };
        PositionConstants {
            t: c.position_period_s,
            n: cfg.gear.ratio,
            limit_rad: cfg.limits.software_limit_deg.to_radians(),
            profile: cfg.profile.is_some(),
            max_acc: cfg.profile.map_or(0.0, |p| p.max_acceleration_rad_s2),
            max_vel: cfg.profile.map_or(0.0, |p| p.max_velocity_rad_s),
            encoder: cfg.encoder_steps_per_flap_rev.is_some(),
            step_rad: cfg
                .encoder_steps_per_flap_rev
                .map_or(1.0, |n| std::f64::consts::TAU / n as f64),
            kp: g.kp_a_per_rad,
            ki: g.ki_a_per_rad_s,
            kd: g.kd_a_s_per_rad,
            k_omega: g.k_omega_a_s_per_rad,
            k_alpha: g.k_alpha_a_s2_per_rad,
            current_limit_a: c.current_limit_a,
            clamping: c.anti_windup == AntiWindup::Clamping,
            tf,
            tf_t: tf + c.position_period_s,
        }
    }

    /// The encoder's reading of flap angle `angle_rad` (nearest step).
    #[inline(always)]
    pub(crate) fn quantize(&self, angle_rad: f64) -> f64 {
        let q = self.step_rad;
        let counts = round_half_away(angle_rad / q) * q;
        if self.encoder { counts } else { angle_rad }
    }

    /// One update towards `setpoint_rad` (flap) with the motor shaft at `shaft_angle_rad`:
    /// the profile's next point, the encoder's reading, and the current command.
    #[inline(always)]
    pub(crate) fn update(&self, st: &mut PositionState, setpoint_rad: f64, shaft_angle_rad: f64) {
        let (t, n) = (self.t, self.n);
        let target = clamp_sym(setpoint_rad, self.limit_rad);
        st.profile = if self.profile {
            self.profile_step(st.profile, target)
        } else {
            ProfileState {
                position_rad: target,
                ..Default::default()
            }
        };
        st.measured_flap_rad = self.quantize(shaft_angle_rad / n);
        // Controller on the motor shaft.
        let e = n * (st.profile.position_rad - st.measured_flap_rad);
        let previous = if st.first_update {
            e
        } else {
            st.previous_error_rad
        };
        st.first_update = false;
        // Filtered derivative K_D s/(T_f s + 1), backward Euler.
        st.derivative_a = (self.tf * st.derivative_a + self.kd * (e - previous)) / self.tf_t;
        st.previous_error_rad = e;
        let p = st.profile;
        let ff = self.k_omega * n * p.velocity_rad_s + self.k_alpha * n * p.acceleration_rad_s2;
        let u_free = self.kp * e + st.integral_a + st.derivative_a + ff;
        let u = clamp_sym(u_free, self.current_limit_a);
        let hold = self.clamping && u != u_free && e * u_free > 0.0;
        let integral = st.integral_a + self.ki * e * t;
        st.integral_a = if hold { st.integral_a } else { integral };
        st.current_command_a = u;
        st.max_command_a = st.max_command_a.max(u.abs());
        st.max_reference_rad = st.max_reference_rad.max(p.position_rad.abs());
    }

    /// One step of a time-optimal, velocity- and acceleration-limited approach to `target`:
    /// the new velocity is the largest from which the generator, integrating the position
    /// with the trapezoidal rule, can still stop exactly at the target with the profile
    /// deceleration (v²/(2a) of travel after this step).
    #[inline(always)]
    fn profile_step(&self, p: ProfileState, target: f64) -> ProfileState {
        let (a, t_s) = (self.max_acc, self.t);
        let v = p.velocity_rad_s;
        let d = target - p.position_rad;
        let s = if d >= 0.0 { 1.0 } else { -1.0 };
        let at = a * t_s;
        // Remaining distance after this step: |d| − (v + v_new) T / 2 = v_new² / (2a).
        let rest = (d.abs() - 0.5 * v * s * t_s).max(0.0);
        let v_stop = ((0.25 * at * at + 2.0 * a * rest).sqrt() - 0.5 * at).min(self.max_vel) * s;
        let dv = clamp_sym(v_stop - v, at);
        let v_new = v + dv;
        let p_new = p.position_rad + 0.5 * (v + v_new) * t_s;
        let arrive = (target - p_new).abs() <= 0.5 * at * t_s && v_new.abs() <= at;
        ProfileState {
            acceleration_rad_s2: if arrive { -v / t_s } else { dv / t_s },
            position_rad: if arrive { target } else { p_new },
            velocity_rad_s: if arrive { 0.0 } else { v_new },
        }
    }
}

/// `value` within ±`limit` (`f64::clamp` without its panic, so that it vectorizes).
#[inline(always)]
fn clamp_sym(value: f64, limit: f64) -> f64 {
    if value < -limit {
        -limit
    } else if value > limit {
        limit
    } else {
        value
    }
}

/// [`f64::round`] (half away from zero) through `trunc`, which vectorizes.
#[inline(always)]
pub(crate) fn round_half_away(x: f64) -> f64 {
    let t = x.trunc();
    if (x - t).abs() >= 0.5 {
        t + 1f64.copysign(x)
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::round_half_away;

    #[test]
    fn round_half_away_is_f64_round() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4503599627370495.5,
            4503599627370497.0,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
        ];
        // A deterministic spread of magnitudes and fractions.
        let mut u = 0x9E37_79B9_7F4A_7C15_u64;
        for _ in 0..200_000 {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            let mantissa = (u >> 11) as f64 / (1u64 << 53) as f64;
            let scale = 2f64.powi((u % 60) as i32 - 8);
            xs.push((mantissa - 0.5) * scale);
        }
        for x in xs {
            assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x:e}");
        }
        assert!(round_half_away(f64::NAN).is_nan());
    }
}
