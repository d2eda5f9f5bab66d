//! The full actuator: DC motor + gearhead + flap loads under the cascaded controller (Eq 6.2).
//!
//! Timing: the current loop runs every `current_period_s` (10 kHz), the position loop and the
//! trajectory generator every `position_period_s` (1 kHz), both counted by one integer tick
//! counter of current-loop steps. Over each current-loop step the voltage, the load torque
//! and the friction torque are held and the linear motor is advanced exactly
//! ([`MotorPlant`]).

mod lanes;
mod tick;

pub(crate) use lanes::{LANES, MotorLanes};
use tick::TickConstants;

use crate::config::{AntiWindup, DcMotorConfig, MotionProfile};
use crate::error::{ActuatorError, steps_per};
use crate::plant::{MotorPlant, PlantState};
use crate::snapshot::{ActuatorSnapshot, DcMotorSnapshot};
use crate::torque::HeldTorque;
use crate::{FlapActuator, FlapEnvironment, FlapState};

/// Largest magnitudes seen since the last reset, over every internal tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Extremes {
    /// max |armature voltage|, V.
    pub voltage_v: f64,
    /// max |current command|, A.
    pub current_command_a: f64,
    /// max |flap angle|, rad.
    pub angle_rad: f64,
    /// max |controller reference|, rad.
    pub reference_rad: f64,
}

/// The trajectory generator's state, at the flap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ProfileState {
    position_rad: f64,
    velocity_rad_s: f64,
    acceleration_rad_s2: f64,
}

impl ProfileState {
    /// One step of a time-optimal, velocity- and acceleration-limited approach to `target`:
    /// the new velocity is the largest from which the generator, integrating the position
    /// with the trapezoidal rule, can still stop exactly at the target with the profile
    /// deceleration (v²/(2a) of travel after this step).
    fn step(&mut self, target: f64, prof: &MotionProfile, t_s: f64) {
        let a = prof.max_acceleration_rad_s2;
        let d = target - self.position_rad;
        let s = if d >= 0.0 { 1.0 } else { -1.0 };
        let at = a * t_s;
        // Remaining distance after this step: |d| − (v + v_new) T / 2 = v_new² / (2a).
        let rest = (d.abs() - 0.5 * self.velocity_rad_s * s * t_s).max(0.0);
        let v_stop =
            ((0.25 * at * at + 2.0 * a * rest).sqrt() - 0.5 * at).min(prof.max_velocity_rad_s) * s;
        let dv = (v_stop - self.velocity_rad_s).clamp(-at, at);
        let v_new = self.velocity_rad_s + dv;
        let p_new = self.position_rad + 0.5 * (self.velocity_rad_s + v_new) * t_s;
        if (target - p_new).abs() <= 0.5 * at * t_s && v_new.abs() <= at {
            self.acceleration_rad_s2 = -self.velocity_rad_s / t_s;
            self.position_rad = target;
            self.velocity_rad_s = 0.0;
        } else {
            self.acceleration_rad_s2 = dv / t_s;
            self.position_rad = p_new;
            self.velocity_rad_s = v_new;
        }
    }
}

/// The full DC-motor flap actuator.
#[derive(Debug, Clone)]
pub struct DcMotorActuator {
    cfg: DcMotorConfig,
    plant: MotorPlant,
    ticks_per_position: u64,
    x: PlantState,
    tick: u64,
    // current loop
    current_integral_v: f64,
    voltage_v: f64,
    // position loop
    position_integral_a: f64,
    derivative_a: f64,
    previous_error_rad: f64,
    first_update: bool,
    current_command_a: f64,
    measured_flap_rad: f64,
    profile: ProfileState,
    accel_flap_rad_s2: f64,
    extremes: Extremes,
    /// The constants of a current-loop tick.
    k: TickConstants,
    /// The encoder's step, rad (2π / steps per revolution).
    encoder_step_rad: Option<f64>,
    /// The derivative filter's time constant T_f = K_D / (N K_P), s, and T_f + T.
    derivative_tf_s: f64,
    derivative_den_s: f64,
    /// The last advance's step (its bits) and current-loop ticks, and the last sin ψ, cos ψ
    /// of the held torque (by the bits of ψ): computed again only when they change.
    last_steps: Option<(u64, u64)>,
    last_psi: Option<(u64, f64, f64)>,
}

impl DcMotorActuator {
    /// Build from a validated configuration, at rest at 0 rad.
    pub fn new(cfg: DcMotorConfig) -> Result<Self, ActuatorError> {
        cfg.validate()?;
        let plant = MotorPlant::new(
            &cfg.motor,
            cfg.motor_side_inertia_kg_m2(),
            cfg.controller.current_period_s,
        );
        let ticks_per_position = steps_per(
            cfg.controller.position_period_s,
            cfg.controller.current_period_s,
            "current loop",
        )?;
        let k = TickConstants::new(&cfg);
        let c = cfg.controller;
        let derivative_tf_s = if c.position.kp_a_per_rad > 0.0 {
            c.position.kd_a_s_per_rad / (c.derivative_filter_n * c.position.kp_a_per_rad)
        } else {
            0.0
        };
        let mut a = DcMotorActuator {
            encoder_step_rad: cfg
                .encoder_steps_per_flap_rev
                .map(|n| std::f64::consts::TAU / n as f64),
            derivative_tf_s,
            derivative_den_s: derivative_tf_s + c.position_period_s,
            last_steps: None,
            last_psi: None,
            cfg,
            plant,
            ticks_per_position,
            x: PlantState::default(),
            tick: 0,
            current_integral_v: 0.0,
            voltage_v: 0.0,
            position_integral_a: 0.0,
            derivative_a: 0.0,
            previous_error_rad: 0.0,
            first_update: true,
            current_command_a: 0.0,
            measured_flap_rad: 0.0,
            profile: ProfileState::default(),
            accel_flap_rad_s2: 0.0,
            extremes: Extremes::default(),
            k,
        };
        a.reset_at(0.0);
        Ok(a)
    }

    /// The configuration.
    pub fn config(&self) -> &DcMotorConfig {
        &self.cfg
    }

    /// The motor plant state (motor shaft).
    pub fn plant_state(&self) -> PlantState {
        self.x
    }

    /// Largest magnitudes since the last reset.
    pub fn extremes(&self) -> Extremes {
        self.extremes
    }

    /// Rest at flap angle `angle_rad` with all controller states cleared and the trajectory
    /// generator at that angle.
    pub fn reset_at(&mut self, angle_rad: f64) {
        let n = self.cfg.gear.ratio;
        self.x = PlantState {
            current_a: 0.0,
            speed_rad_s: 0.0,
            angle_rad: angle_rad * n,
        };
        self.tick = 0;
        self.current_integral_v = 0.0;
        self.voltage_v = 0.0;
        self.position_integral_a = 0.0;
        self.derivative_a = 0.0;
        self.previous_error_rad = 0.0;
        self.first_update = true;
        self.current_command_a = 0.0;
        self.measured_flap_rad = self.quantize(angle_rad);
        self.profile = ProfileState {
            position_rad: angle_rad,
            ..Default::default()
        };
        self.accel_flap_rad_s2 = 0.0;
        self.extremes = Extremes::default();
    }

    /// The encoder's reading of flap angle `angle_rad` (nearest step).
    pub fn quantize(&self, angle_rad: f64) -> f64 {
        match self.encoder_step_rad {
            Some(q) => (angle_rad / q).round() * q,
            None => angle_rad,
        }
    }

    /// External hinge torque at the flap (gravity + wind + deck reaction), N m, positive
    /// towards positive flap angle, at flap angle `angle_rad`.
    pub fn external_torque_nm(&self, angle_rad: f64, env: &FlapEnvironment) -> f64 {
        let edge = self.cfg.edge;
        let g = self
            .cfg
            .gravity
            .map_or(0.0, |g| g.torque_nm(edge, angle_rad, env.deck_pitch_rad));
        let w = self.cfg.wind.map_or(0.0, |w| {
            w.torque_nm(env.wind_mps, angle_rad + env.flow_angle_offset_rad)
        });
        g + w + env.reaction_torque_nm
    }

    fn clamp_sym(value: f64, limit: f64) -> f64 {
        value.clamp(-limit, limit)
    }

    fn position_update(&mut self, setpoint_rad: f64) {
        let c = self.cfg.controller;
        let t = c.position_period_s;
        let n = self.cfg.gear.ratio;
        let target = Self::clamp_sym(
            setpoint_rad,
            self.cfg.limits.software_limit_deg.to_radians(),
        );
        match &self.cfg.profile {
            Some(p) => self.profile.step(target, p, t),
            None => {
                self.profile = ProfileState {
                    position_rad: target,
                    ..Default::default()
                }
            }
        }
        self.measured_flap_rad = self.quantize(self.x.angle_rad / n);
        // Controller on the motor shaft.
        let e = n * (self.profile.position_rad - self.measured_flap_rad);
        if self.first_update {
            self.previous_error_rad = e;
            self.first_update = false;
        }
        let g = c.position;
        // Filtered derivative K_D s/(T_f s + 1), backward Euler.
        self.derivative_a = (self.derivative_tf_s * self.derivative_a
            + g.kd_a_s_per_rad * (e - self.previous_error_rad))
            / self.derivative_den_s;
        self.previous_error_rad = e;
        let ff = g.k_omega_a_s_per_rad * n * self.profile.velocity_rad_s
            + g.k_alpha_a_s2_per_rad * n * self.profile.acceleration_rad_s2;
        let u_free = g.kp_a_per_rad * e + self.position_integral_a + self.derivative_a + ff;
        let u = Self::clamp_sym(u_free, c.current_limit_a);
        let hold = c.anti_windup == AntiWindup::Clamping && u != u_free && e * u_free > 0.0;
        if !hold {
            self.position_integral_a += g.ki_a_per_rad_s * e * t;
        }
        self.current_command_a = u;
        self.extremes.current_command_a = self.extremes.current_command_a.max(u.abs());
        self.extremes.reference_rad = self
            .extremes
            .reference_rad
            .max(self.profile.position_rad.abs());
    }

    /// The external torque of `env` as a function of the flap angle, for one advance.
    fn held_torque(&mut self, env: &FlapEnvironment) -> HeldTorque {
        let psi = HeldTorque::psi(env.flow_angle_offset_rad, env.deck_pitch_rad);
        let (sin_psi, cos_psi) = match self.last_psi {
            Some((bits, s, c)) if bits == psi.to_bits() => (s, c),
            _ => {
                let (s, c) = psi.sin_cos();
                self.last_psi = Some((psi.to_bits(), s, c));
                (s, c)
            }
        };
        HeldTorque::with_psi(
            self.cfg.gravity,
            self.cfg.wind,
            self.cfg.edge,
            env.wind_mps,
            env.flow_angle_offset_rad,
            env.deck_pitch_rad,
            env.reaction_torque_nm,
            (sin_psi, cos_psi),
        )
        .around(self.x.angle_rad * self.k.rn)
    }

    /// The current-loop ticks of an advance by `dt_s` and the external torque of `env` held
    /// over it: [`FlapActuator::advance`] is this, then [`Self::tick`] that many times
    /// (split so that [`crate::ActuatorBank`] can run several motors' ticks side by side).
    pub(crate) fn begin(
        &mut self,
        dt_s: f64,
        env: &FlapEnvironment,
    ) -> Result<(u64, HeldTorque), ActuatorError> {
        let ticks = match self.last_steps {
            Some((bits, ticks)) if bits == dt_s.to_bits() => ticks,
            _ => {
                let c = &self.cfg.controller;
                steps_per(dt_s, c.position_period_s, "position loop")?;
                let ticks = steps_per(dt_s, c.current_period_s, "current loop")?;
                self.last_steps = Some((dt_s.to_bits(), ticks));
                ticks
            }
        };
        Ok((ticks, self.held_torque(env)))
    }

    /// One current-loop tick towards `setpoint_rad` (the position loop first when it is due).
    #[inline]
    pub(crate) fn tick(&mut self, setpoint_rad: f64, torque: &HeldTorque) {
        if self.tick.is_multiple_of(self.ticks_per_position) {
            self.position_update(setpoint_rad);
        }
        self.current_tick(torque);
        self.tick += 1;
    }

    fn current_tick(&mut self, torque: &HeldTorque) {
        let k = &self.k;
        let (v, integral) = k.pi(
            self.current_command_a,
            self.x.current_a,
            self.current_integral_v,
        );
        self.current_integral_v = integral;
        self.voltage_v = v;
        self.extremes.voltage_v = self.extremes.voltage_v.max(v.abs());
        let x = [self.x.current_a, self.x.speed_rad_s, self.x.angle_rad];
        let tau_ext = torque.at(x[2] * k.rn);
        let ([i, w, th], accel) =
            k.shaft(|r, x, v, t| self.plant.row_of(r, x, v, t), x, v, tau_ext);
        self.accel_flap_rad_s2 = accel;
        self.x = PlantState {
            current_a: i,
            speed_rad_s: w,
            angle_rad: th,
        };
        self.extremes.angle_rad = self.extremes.angle_rad.max((th * k.rn).abs());
    }
}

impl FlapActuator for DcMotorActuator {
    fn advance(
        &mut self,
        dt_s: f64,
        setpoint_rad: f64,
        env: &FlapEnvironment,
    ) -> Result<FlapState, ActuatorError> {
        let (ticks, torque) = self.begin(dt_s, env)?;
        for _ in 0..ticks {
            self.tick(setpoint_rad, &torque);
        }
        Ok(self.state())
    }

    fn state(&self) -> FlapState {
        let n = self.cfg.gear.ratio;
        FlapState {
            angle_rad: self.x.angle_rad / n,
            rate_rad_s: self.x.speed_rad_s / n,
            accel_rad_s2: self.accel_flap_rad_s2,
            measured_angle_rad: self.measured_flap_rad,
            reference_angle_rad: self.profile.position_rad,
            current_a: self.x.current_a,
            current_command_a: self.current_command_a,
            voltage_v: self.voltage_v,
        }
    }

    fn reset(&mut self) {
        self.reset_at(0.0);
    }

    fn snapshot(&self) -> ActuatorSnapshot {
        let (x, p, e) = (self.x, self.profile, self.extremes);
        ActuatorSnapshot::DcMotor(DcMotorSnapshot {
            plant: [x.current_a, x.speed_rad_s, x.angle_rad],
            tick: self.tick,
            current_integral_v: self.current_integral_v,
            voltage_v: self.voltage_v,
            position_integral_a: self.position_integral_a,
            derivative_a: self.derivative_a,
            previous_error_rad: self.previous_error_rad,
            first_update: self.first_update,
            current_command_a: self.current_command_a,
            measured_flap_rad: self.measured_flap_rad,
            profile: [p.position_rad, p.velocity_rad_s, p.acceleration_rad_s2],
            accel_flap_rad_s2: self.accel_flap_rad_s2,
            extremes: [
                e.voltage_v,
                e.current_command_a,
                e.angle_rad,
                e.reference_rad,
            ],
        })
    }

    fn restore(&mut self, s: &ActuatorSnapshot) -> Result<(), ActuatorError> {
        let ActuatorSnapshot::DcMotor(d) = s else {
            return Err(ActuatorError::SnapshotModel {
                actuator: "DcMotor",
                snapshot: s.model(),
            });
        };
        self.x = d.plant_state();
        self.tick = d.tick;
        self.current_integral_v = d.current_integral_v;
        self.voltage_v = d.voltage_v;
        self.position_integral_a = d.position_integral_a;
        self.derivative_a = d.derivative_a;
        self.previous_error_rad = d.previous_error_rad;
        self.first_update = d.first_update;
        self.current_command_a = d.current_command_a;
        self.measured_flap_rad = d.measured_flap_rad;
        let [position_rad, velocity_rad_s, acceleration_rad_s2] = d.profile;
        self.profile = ProfileState {
            position_rad,
            velocity_rad_s,
            acceleration_rad_s2,
        };
        self.accel_flap_rad_s2 = d.accel_flap_rad_s2;
        let [voltage_v, current_command_a, angle_rad, reference_rad] = d.extremes;
        self.extremes = Extremes {
            voltage_v,
            current_command_a,
            angle_rad,
            reference_rad,
        };
        Ok(())
    }
}
