//! Eight DC motors' position loops and current-loop ticks side by side, one motor per SIMD
//! lane.
//!
//! [`MotorLanes::advance`] does what [`DcMotorActuator::tick`] does on each motor: it calls the
//! same formulas (`dc_motor::position`, `dc_motor::tick`, [`MotorPlant::row`],
//! `TorqueLanes::at`, so the same bits), lane by lane over arrays of eight, without branches,
//! so that the compiler vectorizes them (8 lanes of AVX-512 or 2 × 4 of AVX2, chosen at run
//! time). It covers the usual advance: every motor at the start of a position-loop period
//! and the advance a whole number of position periods long (so the position loop runs first
//! in each period, as usual), and a torque the lanes can evaluate ([`TorqueLanes::new`]); a
//! tick where a motor's flap leaves the torque's lane form (flow angle beyond ±90°, far from
//! the reference angle) takes that motor's torque from [`HeldTorque::at`]. Anything else is
//! left to the scalar ticks.

use multiversion::multiversion;

use super::DcMotorActuator;
use super::position::{PositionConstants, PositionState, ProfileState};
use super::tick::TickConstants;
use crate::plant::MotorPlant;
use crate::torque::{HeldTorque, TorqueLanes};
use crate::{ActuatorError, FlapEnvironment};

/// Motors per bank of lanes.
pub const LANES: usize = 8;

type L = [f64; LANES];

/// `$soa`: the [`LANES`] lanes' `$aos` field by field (a structure of arrays), so that a loop
/// over the lanes reads each field as one vector (an array of structs would be gathered, field
/// by field, at every tick).
macro_rules! lanes_of {
    ($soa:ident, $aos:ident { $($f:ident: $t:ty),* $(,)? }) => {
        #[derive(Debug, Clone)]
        struct $soa {
            $($f: [$t; LANES],)*
        }

        impl $soa {
            fn new(lanes: &[$aos; LANES]) -> Self {
                Self { $($f: std::array::from_fn(|l| lanes[l].$f),)* }
            }

            #[inline(always)]
            fn lane(&self, l: usize) -> $aos {
                $aos { $($f: self.$f[l],)* }
            }
        }
    };
}

lanes_of!(
    TickLanes,
    TickConstants {
        kp: f64,
        ki: f64,
        t: f64,
        vlim: f64,
        clamping: bool,
        rn: f64,
        eta_n: f64,
        n_eta: f64,
        t_n: f64,
        kt: f64,
        friction: bool,
        tf: f64,
        stop: bool,
        stop_rad: f64,
    }
);

lanes_of!(
    PositionLanes,
    PositionConstants {
        t: f64,
        n: f64,
        limit_rad: f64,
        profile: bool,
        max_acc: f64,
        max_vel: f64,
        encoder: bool,
        step_rad: f64,
        kp: f64,
        ki: f64,
        kd: f64,
        k_omega: f64,
        k_alpha: f64,
        current_limit_a: f64,
        clamping: bool,
        tf: f64,
        tf_t: f64,
    }
);

/// The per-motor constants of the current loop and the motor, one lane each.
#[derive(Debug, Clone)]
pub(crate) struct MotorLanes {
    pk: PositionLanes,
    k: TickLanes,
    phi: [[L; 3]; 3],
    gamma: [[L; 2]; 3],
    /// The held torques of the advance under way.
    torque: TorqueLanes<LANES>,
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
    ext_v: L,
    ext_a: L,
    accel: L,
    // the position loop's state ([`PositionState`]), lane by lane
    prof_pos: L,
    prof_vel: L,
    prof_acc: L,
    measured: L,
    first: [bool; LANES],
    prev_e: L,
    deriv: L,
    pos_integ: L,
    cmd: L,
    max_cmd: L,
    max_ref: L,
}

impl State {
    #[inline(always)]
    fn position(&self, l: usize) -> PositionState {
        PositionState {
            profile: ProfileState {
                position_rad: self.prof_pos[l],
                velocity_rad_s: self.prof_vel[l],
                acceleration_rad_s2: self.prof_acc[l],
            },
            measured_flap_rad: self.measured[l],
            first_update: self.first[l],
            previous_error_rad: self.prev_e[l],
            derivative_a: self.deriv[l],
            integral_a: self.pos_integ[l],
            current_command_a: self.cmd[l],
            max_command_a: self.max_cmd[l],
            max_reference_rad: self.max_ref[l],
        }
    }

    #[inline(always)]
    fn set_position(&mut self, l: usize, p: PositionState) {
        self.prof_pos[l] = p.profile.position_rad;
        self.prof_vel[l] = p.profile.velocity_rad_s;
        self.prof_acc[l] = p.profile.acceleration_rad_s2;
        self.measured[l] = p.measured_flap_rad;
        self.first[l] = p.first_update;
        self.prev_e[l] = p.previous_error_rad;
        self.deriv[l] = p.derivative_a;
        self.pos_integ[l] = p.integral_a;
        self.cmd[l] = p.current_command_a;
        self.max_cmd[l] = p.max_command_a;
        self.max_ref[l] = p.max_reference_rad;
    }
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
        let entry = |m: &DcMotorActuator, r, c, gamma: bool| {
            let (phi_m, gamma_m) = m.plant.matrices();
            if gamma {
                gamma_m[(r, c)]
            } else {
                phi_m[(r, c)]
            }
        };
        let lanes = |r, c, g| std::array::from_fn(|l| entry(motors[l], r, c, g));
        Some(Self {
            pk: PositionLanes::new(&motors.map(|m| m.pk)),
            k: TickLanes::new(&motors.map(|m| m.k)),
            phi: std::array::from_fn(|r| std::array::from_fn(|c| lanes(r, c, false))),
            gamma: std::array::from_fn(|r| std::array::from_fn(|c| lanes(r, c, true))),
            torque: TorqueLanes::new(motors.map(|m| (m.cfg.gravity, m.cfg.wind, m.cfg.edge)))?,
            ticks_per_position: tpp,
        })
    }

    /// Advance every motor by `dt_s` towards `setpoints` in `envs`, as
    /// [`FlapActuator::advance`](crate::FlapActuator::advance) on each would; `Ok(false)`
    /// (nothing done) when this advance is not one the lanes cover (module doc), an error with
    /// the motor's index when `dt_s` is not a whole number of its loop periods.
    pub(crate) fn advance(
        &mut self,
        motors: [&mut DcMotorActuator; LANES],
        dt_s: f64,
        setpoints: &[f64],
        envs: &[FlapEnvironment],
    ) -> Result<bool, (usize, ActuatorError)> {
        let mut motors = motors;
        let mut ticks = 0;
        for (l, m) in motors.iter_mut().enumerate() {
            ticks = m.ticks_of(dt_s).map_err(|e| (l, e))?;
        }
        // The motors share their loop periods, so their tick counts are equal.
        let tpp = self.ticks_per_position;
        if !ticks.is_multiple_of(tpp) || motors.iter().any(|m| !m.tick.is_multiple_of(tpp)) {
            return Ok(false);
        }
        for (l, m) in motors.iter().enumerate() {
            self.torque.set(l, &envs[l], m.reference_angle_rad());
        }
        let mut s = State::default();
        for (l, m) in motors.iter().enumerate() {
            s.i[l] = m.x.current_a;
            s.w[l] = m.x.speed_rad_s;
            s.th[l] = m.x.angle_rad;
            s.integ[l] = m.current_integral_v;
            s.volt[l] = m.voltage_v;
            s.ext_v[l] = m.max_voltage_v;
            s.ext_a[l] = m.max_angle_rad;
            s.accel[l] = m.accel_flap_rad_s2;
            s.set_position(l, m.pos);
        }
        {
            // A lane beyond the torque's lane form: the motor's own held torque, built once.
            let mut held: [Option<HeldTorque>; LANES] = [None; LANES];
            let mut fallback = |l: usize, flap_rad: f64| {
                held[l]
                    .get_or_insert_with(|| motors[l].held_torque(&envs[l]))
                    .at(flap_rad)
            };
            let sp = std::array::from_fn(|l| setpoints[l]);
            run(self, &mut s, &sp, ticks / tpp, &mut fallback);
        }
        for (l, m) in motors.iter_mut().enumerate() {
            m.x.current_a = s.i[l];
            m.x.speed_rad_s = s.w[l];
            m.x.angle_rad = s.th[l];
            m.current_integral_v = s.integ[l];
            m.voltage_v = s.volt[l];
            m.max_voltage_v = s.ext_v[l];
            m.max_angle_rad = s.ext_a[l];
            m.accel_flap_rad_s2 = s.accel[l];
            m.pos = s.position(l);
            m.tick += ticks;
        }
        Ok(true)
    }
}

/// [`ticks_kernel`] compiled for the widest vectors the CPU has (AVX-512, AVX2 or the
/// baseline, chosen at run time).
// Dispatch by `multiversion`: its clones are `#[target_feature]` copies of this one body.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn run(
    p: &mut MotorLanes,
    s: &mut State,
    setpoints: &L,
    periods: u64,
    fallback: &mut dyn FnMut(usize, f64) -> f64,
) {
    ticks_kernel(p, s, setpoints, periods, fallback);
}

/// `periods` position-loop periods of every lane, each the position update
/// ([`PositionConstants::update`]) and the period's current ticks ([`TickConstants::pi`] and
/// [`TickConstants::shaft`]): the formulas of `DcMotorActuator::tick`, lane by lane.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane loops: one index into several arrays
fn ticks_kernel(
    p: &mut MotorLanes,
    s: &mut State,
    setpoints: &L,
    periods: u64,
    fallback: &mut dyn FnMut(usize, f64) -> f64,
) {
    // the reference angles' sin and cos, here to be compiled as wide as the ticks
    p.torque.reference();
    for _ in 0..periods {
        for l in 0..LANES {
            let mut pos = s.position(l);
            p.pk.lane(l).update(&mut pos, setpoints[l], s.th[l]);
            s.set_position(l, pos);
        }
        current_ticks(p, s, fallback);
    }
}

/// The torques of the lanes not `ok` in the torque's lane form, from `fallback` (rare: out of
/// the hot loop).
#[cold]
#[inline(never)]
fn beyond_lane_form(
    ok: &[bool; LANES],
    flap: &L,
    tau_ext: &mut L,
    fallback: &mut dyn FnMut(usize, f64) -> f64,
) {
    for l in 0..LANES {
        if !ok[l] {
            tau_ext[l] = fallback(l, flap[l]);
        }
    }
}

/// One position period's current ticks of every lane.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane loops: one index into several arrays
fn current_ticks(p: &MotorLanes, s: &mut State, fallback: &mut dyn FnMut(usize, f64) -> f64) {
    for _ in 0..p.ticks_per_position {
        let mut flap = [0.0; LANES];
        let mut tau_ext = [0.0; LANES];
        let mut ok = [true; LANES];
        // PI current loop, and the external torque at the flap angle.
        for l in 0..LANES {
            let k = p.k.lane(l);
            let v;
            (v, s.integ[l]) = k.pi(s.cmd[l], s.i[l], s.integ[l]);
            s.volt[l] = v;
            s.ext_v[l] = s.ext_v[l].max(v.abs());
            flap[l] = s.th[l] * k.rn;
            (tau_ext[l], ok[l]) = p.torque.at(l, flap[l]);
        }
        if ok.iter().any(|&o| !o) {
            beyond_lane_form(&ok, &flap, &mut tau_ext, fallback);
        }
        // Loads on the shaft, friction, the exact motor step, stops.
        for l in 0..LANES {
            let k = p.k.lane(l);
            let row = |r: usize, x, v, tau| {
                MotorPlant::row(|c| p.phi[r][c][l], |c| p.gamma[r][c][l], x, v, tau)
            };
            let x = [s.i[l], s.w[l], s.th[l]];
            let ([i1, w1, th1], accel) = k.shaft(row, x, s.volt[l], tau_ext[l]);
            s.accel[l] = accel;
            s.i[l] = i1;
            s.w[l] = w1;
            s.th[l] = th1;
            s.ext_a[l] = s.ext_a[l].max((th1 * k.rn).abs());
        }
    }
}
