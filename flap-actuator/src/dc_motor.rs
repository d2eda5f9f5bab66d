//! The full actuator: DC motor + gearhead + flap loads under the cascaded controller (Eq 6.2).
//!
//! Timing: the current loop runs every `current_period_s` (10 kHz), the position loop and the
//! trajectory generator every `position_period_s` (1 kHz), both counted by one integer tick
//! counter of current-loop steps. Over each current-loop step the voltage, the load torque
//! and the friction torque are held and the linear motor is advanced exactly
//! ([`MotorPlant`]).

mod lanes;
mod position;
mod tick;

pub(crate) use lanes::{LANES, MotorLanes};
use position::{PositionConstants, PositionState, ProfileState};
use tick::TickConstants;

use crate::config::DcMotorConfig;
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
    pos: PositionState,
    pk: PositionConstants,
    accel_flap_rad_s2: f64,
    /// max |armature voltage|, V, and max |flap angle|, rad, since the last reset.
    max_voltage_v: f64,
    max_angle_rad: f64,
    /// The constants of a current-loop tick.
    k: TickConstants,
    /// The last advance's step (its bits) and current-loop ticks: counted again only when
    /// the step changes.
    last_steps: Option<(u64, u64)>,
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
        let mut a = DcMotorActuator {
            pk: PositionConstants::new(&cfg),
            pos: PositionState::default(),
            last_steps: None,
            cfg,
            plant,
            ticks_per_position,
            x: PlantState::default(),
            tick: 0,
            current_integral_v: 0.0,
            voltage_v: 0.0,
            accel_flap_rad_s2: 0.0,
            max_voltage_v: 0.0,
            max_angle_rad: 0.0,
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
        Extremes {
            voltage_v: self.max_voltage_v,
            current_command_a: self.pos.max_command_a,
            angle_rad: self.max_angle_rad,
            reference_rad: self.pos.max_reference_rad,
        }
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
        self.pos = PositionState {
            profile: ProfileState {
                position_rad: angle_rad,
                ..Default::default()
            },
            measured_flap_rad: self.quantize(angle_rad),
            first_update: true,
            ..Default::default()
        };
        self.accel_flap_rad_s2 = 0.0;
        self.max_voltage_v = 0.0;
        self.max_angle_rad = 0.0;
    }

    /// The encoder's reading of flap angle `angle_rad` (nearest step).
    pub fn quantize(&self, angle_rad: f64) -> f64 {
        self.pk.quantize(angle_rad)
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

    fn position_update(&mut self, setpoint_rad: f64) {
        self.pk
            .update(&mut self.pos, setpoint_rad, self.x.angle_rad);
    }

    /// The external torque of `env` as a function of the flap angle, for one advance.
    pub(crate) fn held_torque(&self, env: &FlapEnvironment) -> HeldTorque {
        HeldTorque::new(
            self.cfg.gravity,
            self.cfg.wind,
            self.cfg.edge,
            env.wind_mps,
            env.flow_angle_offset_rad,
            env.deck_pitch_rad,
            env.reaction_torque_nm,
        )
        .around(self.reference_angle_rad())
    }

    /// The flap angle at the start of an advance, rad: the reference of its held torque.
    pub(crate) fn reference_angle_rad(&self) -> f64 {
        self.x.angle_rad * self.k.rn
    }

    /// The current-loop ticks of an advance by `dt_s` (checked against both loop periods).
    fn ticks_of(&mut self, dt_s: f64) -> Result<u64, ActuatorError> {
        Ok(match self.last_steps {
            Some((bits, ticks)) if bits == dt_s.to_bits() => ticks,
            _ => {
                let c = &self.cfg.controller;
                steps_per(dt_s, c.position_period_s, "position loop")?;
                let ticks = steps_per(dt_s, c.current_period_s, "current loop")?;
                self.last_steps = Some((dt_s.to_bits(), ticks));
                ticks
            }
        })
    }

    /// The current-loop ticks of an advance by `dt_s` and the external torque of `env` held
    /// over it: [`FlapActuator::advance`] is this, then [`Self::tick`] that many times
    /// (split so that [`crate::ActuatorBank`] can run several motors' ticks side by side).
    pub(crate) fn begin(
        &mut self,
        dt_s: f64,
        env: &FlapEnvironment,
    ) -> Result<(u64, HeldTorque), ActuatorError> {
        Ok((self.ticks_of(dt_s)?, self.held_torque(env)))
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
            self.pos.current_command_a,
            self.x.current_a,
            self.current_integral_v,
        );
        self.current_integral_v = integral;
        self.voltage_v = v;
        self.max_voltage_v = self.max_voltage_v.max(v.abs());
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
        self.max_angle_rad = self.max_angle_rad.max((th * k.rn).abs());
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
            measured_angle_rad: self.pos.measured_flap_rad,
            reference_angle_rad: self.pos.profile.position_rad,
            current_a: self.x.current_a,
            current_command_a: self.pos.current_command_a,
            voltage_v: self.voltage_v,
        }
    }

    fn reset(&mut self) {
        self.reset_at(0.0);
    }

    fn snapshot(&self) -> ActuatorSnapshot {
        let (x, p, q, e) = (self.x, self.pos.profile, &self.pos, self.extremes());
        ActuatorSnapshot::DcMotor(DcMotorSnapshot {
            plant: [x.current_a, x.speed_rad_s, x.angle_rad],
            tick: self.tick,
            current_integral_v: self.current_integral_v,
            voltage_v: self.voltage_v,
            position_integral_a: q.integral_a,
            derivative_a: q.derivative_a,
            previous_error_rad: q.previous_error_rad,
            first_update: q.first_update,
            current_command_a: q.current_command_a,
            measured_flap_rad: q.measured_flap_rad,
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
        let [position_rad, velocity_rad_s, acceleration_rad_s2] = d.profile;
        let [voltage_v, current_command_a, angle_rad, reference_rad] = d.extremes;
        self.pos = PositionState {
            profile: ProfileState {
                position_rad,
                velocity_rad_s,
                acceleration_rad_s2,
            },
            measured_flap_rad: d.measured_flap_rad,
            first_update: d.first_update,
            previous_error_rad: d.previous_error_rad,
            derivative_a: d.derivative_a,
            integral_a: d.position_integral_a,
            current_command_a: d.current_command_a,
            max_command_a: current_command_a,
            max_reference_rad: reference_rad,
        };
        self.accel_flap_rad_s2 = d.accel_flap_rad_s2;
        self.max_voltage_v = voltage_v;
        self.max_angle_rad = angle_rad;
        Ok(())
    }
}
