//! The formulas of one current-loop tick, for one motor: the PI current loop
//! ([`TickConstants::pi`]) and the shaft under its loads, friction and hard stop
//! ([`TickConstants::shaft`]). [`DcMotorActuator::current_tick`](super::DcMotorActuator) calls
//! them on its motor and `lanes` calls them lane by lane, so both compute the same bits.
//! They are written without branches (selects only) so that a loop over lanes vectorizes.

use crate::config::{AntiWindup, DcMotorConfig};

/// One motor's constants of a current-loop tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TickConstants {
    /// Current loop: K_p, V/A; K_i, V/(A s); period T, s; voltage limit, V.
    pub kp: f64,
    pub ki: f64,
    pub t: f64,
    pub vlim: f64,
    /// Clamping anti-windup.
    pub clamping: bool,
    /// 1/N, η/N, 1/(η N) and 1/(T N) of the gearhead ratio N and efficiency η (divisions are
    /// the slowest operations of a tick).
    pub rn: f64,
    pub eta_n: f64,
    pub n_eta: f64,
    pub t_n: f64,
    /// Torque constant, N m/A.
    pub kt: f64,
    /// Coulomb friction on, and its torque, N m (motor shaft).
    pub friction: bool,
    pub tf: f64,
    /// Hard stop on, and its angle on the motor shaft, rad.
    pub stop: bool,
    pub stop_rad: f64,
}

impl TickConstants {
    pub(crate) fn new(cfg: &DcMotorConfig) -> Self {
        let (c, gear) = (&cfg.controller, cfg.gear);
        TickConstants {
            kp: c.current_kp_v_per_a,
            ki: c.current_ki_v_per_a_s,
            t: c.current_period_s,
            vlim: c.voltage_limit_v,
            clamping: c.anti_windup == AntiWindup::Clamping,
            rn: 1.0 / gear.ratio,
            eta_n: gear.efficiency / gear.ratio,
            n_eta: 1.0 / (gear.efficiency * gear.ratio),
            t_n: 1.0 / (c.current_period_s * gear.ratio),
            kt: cfg.motor.torque_constant_nm_per_a,
            friction: cfg.motor.coulomb_friction_nm.is_some(),
            tf: cfg.motor.coulomb_friction_nm.unwrap_or(0.0),
            stop: cfg.limits.hard_stop_deg.is_some(),
            stop_rad: cfg
                .limits
                .hard_stop_deg
                .map_or(0.0, |h| h.to_radians() * gear.ratio),
        }
    }

    /// The PI current loop towards `command_a` at current `current_a` with integral
    /// `integral_v`: the armature voltage (within the limit) and the new integral (held by
    /// clamping anti-windup while the voltage saturates in the error's direction).
    #[inline(always)]
    pub(crate) fn pi(&self, command_a: f64, current_a: f64, integral_v: f64) -> (f64, f64) {
        let e = command_a - current_a;
        let v_free = self.kp * e + integral_v;
        let vl = self.vlim;
        let v = if v_free < -vl {
            -vl
        } else if v_free > vl {
            vl
        } else {
            v_free
        };
        let hold = self.clamping && v != v_free && e * v_free > 0.0;
        let next = integral_v + self.ki * e * self.t;
        (v, if hold { integral_v } else { next })
    }

    /// One exact step of the motor from `x` = [i, ω, θ] (motor shaft) with voltage `v` and
    /// external flap torque `tau_ext_nm` held, `row(r, x, v, τ)` being row r of
    /// [`MotorPlant::row`](crate::plant::MotorPlant::row) of the motor's Φ and Γ: the gearhead passes the load with efficiency η in the direction of power
    /// flow; Coulomb friction sticks the shaft while the drive torque is within it and
    /// cannot reverse it within the step; an inelastic hard stop. Returns the new state and
    /// the flap's acceleration over the step, rad/s².
    #[inline(always)]
    pub(crate) fn shaft(
        &self,
        row: impl Fn(usize, [f64; 3], f64, f64) -> f64,
        x: [f64; 3],
        v: f64,
        tau_ext_nm: f64,
    ) -> ([f64; 3], f64) {
        let [i0, w0, th0] = x;
        let flap_rate = w0 * self.rn;
        let tau_load = if tau_ext_nm * flap_rate > 0.0 {
            tau_ext_nm * self.eta_n // the load drives the motor
        } else {
            tau_ext_nm * self.n_eta // the motor drives the load (or holds it)
        };
        let tf = self.tf;
        let drive = self.kt * i0 + tau_load;
        let moving = w0 != 0.0;
        let kinetic_sign = if self.friction && moving {
            w0.signum()
        } else {
            0.0
        };
        let stuck = self.friction && !moving && drive.abs() <= tf;
        let tau_fric = if !self.friction {
            0.0
        } else if moving {
            -tf * kinetic_sign
        } else if drive.abs() <= tf {
            -drive
        } else {
            -tf * drive.signum()
        };
        let tau = tau_load + tau_fric;
        let (i1, mut w1, mut th1) = (row(0, x, v, tau), row(1, x, v, tau), row(2, x, v, tau));
        if stuck {
            w1 = 0.0;
            th1 = th0;
        } else if kinetic_sign != 0.0 && w1 * kinetic_sign < 0.0 {
            // Friction stops the shaft; it cannot reverse it within the step.
            w1 = 0.0;
        }
        // Inelastic hard stop.
        let lim = self.stop_rad;
        let sg = th1.signum();
        let over = self.stop && th1.abs() > lim;
        th1 = if over { sg * lim } else { th1 };
        w1 = if over && w1 * sg > 0.0 { 0.0 } else { w1 };
        ([i1, w1, th1], (w1 - w0) * self.t_n)
    }
}
