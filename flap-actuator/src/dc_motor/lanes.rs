//! Eight DC motors' current-loop ticks side by side, one motor per SIMD lane.
//!
//! [`MotorLanes::advance`] does what [`DcMotorActuator::tick`] does on each motor, with the
//! same operations in the same order (so the same bits), written without branches over
//! arrays of eight so that the compiler vectorizes it (8 lanes of AVX-512 or 2 × 4 of AVX2,
//! chosen at run time). It covers the usual advance: every motor at the start of a
//! position-loop period and the advance a whole number of position periods long (so the
//! position loop runs first in each period, on each motor, as usual), and a torque the lanes
//! can evaluate ([`TorqueLanes::new`]); a tick where a motor's flap leaves the torque's lane form
//! (flow angle beyond ±90°, far from the reference angle) takes that motor's torque from
//! [`HeldTorque::at`]. Anything else is left to the scalar ticks.

use super::DcMotorActuator;
use crate::config::AntiWindup;
use crate::torque::{HeldTorque, TorqueLanes};

/// Motors per bank of lanes.
pub const LANES: usize = 8;

type L = [f64; LANES];

/// The per-motor constants of the current loop and the motor, one lane each.
#[derive(Debug, Clone)]
pub(crate) struct MotorLanes {
    kp: L,
    ki: L,
    t: L,
    vlim: L,
    clamping: [bool; LANES],
    rn: L,
    eta_n: L,
    n_eta: L,
    t_n: L,
    kt: L,
    has_fric: [bool; LANES],
    tf: L,
    has_stop: [bool; LANES],
    stop: L,
    phi: [[L; 3]; 3],
    gamma: [[L; 2]; 3],
    /// Current-loop ticks per position-loop period (the same for all).
    ticks_per_position: u64,
}

/// The motors' changing state over an advance.
#[derive(Debug, Default)]
struct State {
    i: L,
    w: L,
    th: L,
    integ: L,
    volt: L,
    cmd: L,
    ext_v: L,
    ext_a: L,
    accel: L,
}

impl MotorLanes {
    /// The lanes of `motors`, if their position and current periods agree.
    pub(crate) fn new(motors: [&DcMotorActuator; LANES]) -> Option<Self> {
        let tpp = motors[0].ticks_per_position;
        let cur = motors[0].cfg.controller.current_period_s;
        if motors
            .iter()
            .any(|m| m.ticks_per_position != tpp || m.cfg.controller.current_period_s != cur)
        {
            return None;
        }
        let f =
            |g: &dyn Fn(&DcMotorActuator) -> f64| -> L { std::array::from_fn(|l| g(motors[l])) };
        let phi =
            std::array::from_fn(|r| std::array::from_fn(|c| f(&|m| m.plant.matrices().0[(r, c)])));
        let gamma =
            std::array::from_fn(|r| std::array::from_fn(|c| f(&|m| m.plant.matrices().1[(r, c)])));
        Some(Self {
            kp: f(&|m| m.cfg.controller.current_kp_v_per_a),
            ki: f(&|m| m.cfg.controller.current_ki_v_per_a_s),
            t: f(&|m| m.cfg.controller.current_period_s),
            vlim: f(&|m| m.cfg.controller.voltage_limit_v),
            clamping: motors.map(|m| m.cfg.controller.anti_windup == AntiWindup::Clamping),
            rn: f(&|m| m.recip.n),
            eta_n: f(&|m| m.recip.eta_n),
            n_eta: f(&|m| m.recip.n_eta),
            t_n: f(&|m| m.recip.t_n),
            kt: f(&|m| m.cfg.motor.torque_constant_nm_per_a),
            has_fric: motors.map(|m| m.cfg.motor.coulomb_friction_nm.is_some()),
            tf: f(&|m| m.cfg.motor.coulomb_friction_nm.unwrap_or(0.0)),
            has_stop: motors.map(|m| m.cfg.limits.hard_stop_deg.is_some()),
            stop: f(&|m| {
                m.cfg
                    .limits
                    .hard_stop_deg
                    .map_or(0.0, |h| h.to_radians() * m.cfg.gear.ratio)
            }),
            phi,
            gamma,
            ticks_per_position: tpp,
        })
    }

    /// Advance every motor by `ticks` current-loop ticks towards `setpoints` with `torques`
    /// held, as [`DcMotorActuator::tick`] `ticks` times would; `false` (nothing done) when
    /// this advance is not one the lanes cover (module doc).
    pub(crate) fn advance(
        &self,
        motors: [&mut DcMotorActuator; LANES],
        ticks: u64,
        setpoints: [f64; LANES],
        torques: [&HeldTorque; LANES],
    ) -> bool {
        let tpp = self.ticks_per_position;
        if !ticks.is_multiple_of(tpp) || motors.iter().any(|m| !m.tick.is_multiple_of(tpp)) {
            return false;
        }
        let Some(lane_torques) = TorqueLanes::new(&torques) else {
            return false;
        };
        let mut motors = motors;
        // Each position-loop period: the position loop on each motor, then its current ticks.
        for _ in 0..ticks / tpp {
            for (m, sp) in motors.iter_mut().zip(setpoints) {
                m.position_update(sp);
            }
            let mut s = State::default();
            for (l, m) in motors.iter().enumerate() {
                s.i[l] = m.x.current_a;
                s.w[l] = m.x.speed_rad_s;
                s.th[l] = m.x.angle_rad;
                s.integ[l] = m.current_integral_v;
                s.volt[l] = m.voltage_v;
                s.cmd[l] = m.current_command_a;
                s.ext_v[l] = m.extremes.voltage_v;
                s.ext_a[l] = m.extremes.angle_rad;
                s.accel[l] = m.accel_flap_rad_s2;
            }
            run(self, &mut s, tpp, &lane_torques, &torques);
            for (l, m) in motors.iter_mut().enumerate() {
                m.x.current_a = s.i[l];
                m.x.speed_rad_s = s.w[l];
                m.x.angle_rad = s.th[l];
                m.current_integral_v = s.integ[l];
                m.voltage_v = s.volt[l];
                m.extremes.voltage_v = s.ext_v[l];
                m.extremes.angle_rad = s.ext_a[l];
                m.accel_flap_rad_s2 = s.accel[l];
                m.tick += tpp;
            }
        }
        true
    }
}

/// [`ticks_kernel`] compiled for the widest vectors the CPU has.
fn run(
    p: &MotorLanes,
    s: &mut State,
    ticks: u64,
    lt: &TorqueLanes<LANES>,
    held: &[&HeldTorque; LANES],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            unsafe { ticks_avx512(p, s, ticks, lt, held) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { ticks_avx2(p, s, ticks, lt, held) };
            return;
        }
    }
    ticks_kernel(p, s, ticks, lt, held);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn ticks_avx512(
    p: &MotorLanes,
    s: &mut State,
    ticks: u64,
    lt: &TorqueLanes<LANES>,
    held: &[&HeldTorque; LANES],
) {
    ticks_kernel(p, s, ticks, lt, held);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn ticks_avx2(
    p: &MotorLanes,
    s: &mut State,
    ticks: u64,
    lt: &TorqueLanes<LANES>,
    held: &[&HeldTorque; LANES],
) {
    ticks_kernel(p, s, ticks, lt, held);
}

/// `ticks` current ticks of every lane: `DcMotorActuator::current_tick`, lane by lane.
#[inline(always)]
fn ticks_kernel(
    p: &MotorLanes,
    s: &mut State,
    ticks: u64,
    lt: &TorqueLanes<LANES>,
    held: &[&HeldTorque; LANES],
) {
    for _ in 0..ticks {
        let mut flap = [0.0; LANES];
        let mut tau_ext = [0.0; LANES];
        let mut ok = [true; LANES];
        // PI current loop, and the external torque at the flap angle.
        for l in 0..LANES {
            let e = s.cmd[l] - s.i[l];
            let v_free = p.kp[l] * e + s.integ[l];
            let vl = p.vlim[l];
            let v = if v_free < -vl {
                -vl
            } else if v_free > vl {
                vl
            } else {
                v_free
            };
            let hold = p.clamping[l] && v != v_free && e * v_free > 0.0;
            let integ = s.integ[l] + p.ki[l] * e * p.t[l];
            s.integ[l] = if hold { s.integ[l] } else { integ };
            s.volt[l] = v;
            s.ext_v[l] = s.ext_v[l].max(v.abs());
            flap[l] = s.th[l] * p.rn[l];
            (tau_ext[l], ok[l]) = lt.at(l, flap[l]);
        }
        for l in 0..LANES {
            if !ok[l] {
                tau_ext[l] = held[l].at(flap[l]);
            }
        }
        // Loads on the shaft, friction, the exact motor step, stops.
        for l in 0..LANES {
            let flap_rate = s.w[l] * p.rn[l];
            let te = tau_ext[l];
            let tau_load = if te * flap_rate > 0.0 {
                te * p.eta_n[l]
            } else {
                te * p.n_eta[l]
            };
            let w0 = s.w[l];
            let tf = p.tf[l];
            let drive = p.kt[l] * s.i[l] + tau_load;
            let moving = w0 != 0.0;
            let kinetic_sign = if p.has_fric[l] && moving {
                w0.signum()
            } else {
                0.0
            };
            let stuck = p.has_fric[l] && !moving && drive.abs() <= tf;
            let tau_fric = if !p.has_fric[l] {
                0.0
            } else if moving {
                -tf * kinetic_sign
            } else if drive.abs() <= tf {
                -drive
            } else {
                -tf * drive.signum()
            };
            let x = [s.i[l], w0, s.th[l]];
            let (v, tau) = (s.volt[l], tau_load + tau_fric);
            let row = |r: usize| {
                p.phi[r][0][l] * x[0]
                    + p.phi[r][1][l] * x[1]
                    + p.phi[r][2][l] * x[2]
                    + p.gamma[r][0][l] * v
                    + p.gamma[r][1][l] * tau
            };
            let (i1, mut w1, mut th1) = (row(0), row(1), row(2));
            if stuck {
                w1 = 0.0;
                th1 = x[2];
            } else if kinetic_sign != 0.0 && w1 * kinetic_sign < 0.0 {
                w1 = 0.0;
            }
            let lim = p.stop[l];
            let sg = th1.signum();
            let over = p.has_stop[l] && th1.abs() > lim;
            th1 = if over { sg * lim } else { th1 };
            w1 = if over && w1 * sg > 0.0 { 0.0 } else { w1 };
            s.accel[l] = (w1 - w0) * p.t_n[l];
            s.i[l] = i1;
            s.w[l] = w1;
            s.th[l] = th1;
            s.ext_a[l] = s.ext_a[l].max((th1 * p.rn[l]).abs());
        }
    }
}
