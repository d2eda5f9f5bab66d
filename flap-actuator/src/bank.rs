//! The rig's flap actuators advanced together.
//!
//! A bank of eight DC motors with the same loop periods runs their current-loop ticks side by
//! side, one motor per SIMD lane (`dc_motor::lanes`): each vector operation does eight
//! motors' arithmetic. Each lane does exactly the arithmetic of [`FlapActuator::advance`], so
//! the results are the same bits. A bank of ideal actuators only keeps them side by side
//! ([`ActuatorBank::ideal_mut`]), so that the rig can step each one in the same pass as its
//! flap's motion. Any other bank, or an advance the lanes do not cover, is advanced actuator
//! by actuator.

use crate::dc_motor::{DcMotorActuator, LANES, MotorLanes};
use crate::torque::HeldTorque;
use crate::{
    ActuatorConfig, ActuatorError, ActuatorSnapshot, FlapActuator, FlapEnvironment, FlapState,
    IdealActuator, Limits, SecondOrderLagActuator,
};

/// One flap's actuator.
#[allow(clippy::large_enum_variant)] // eight members in one Vec; a box would add a pointer chase
pub enum Member {
    /// The full DC-motor model (advanced in lock step with the bank's other DC motors).
    DcMotor(DcMotorActuator),
    /// The ideal actuator (called directly: its advance is a few operations).
    Ideal(IdealActuator),
    /// Any other model, advanced on its own.
    Other(Box<dyn FlapActuator>),
}

impl Member {
    /// Build the actuator of `cfg`.
    pub fn build(cfg: &ActuatorConfig) -> Result<Self, ActuatorError> {
        Ok(match cfg {
            ActuatorConfig::Full(c) => Member::DcMotor(DcMotorActuator::new((**c).clone())?),
            ActuatorConfig::SecondOrderLag(c) => {
                Member::Other(Box::new(SecondOrderLagActuator::new(*c)?))
            }
            ActuatorConfig::Ideal => Member::Ideal(IdealActuator::new(Limits::default())),
        })
    }

    /// As a boxed [`FlapActuator`].
    pub fn into_actuator(self) -> Box<dyn FlapActuator> {
        match self {
            Member::DcMotor(m) => Box::new(m),
            Member::Ideal(m) => Box::new(m),
            Member::Other(a) => a,
        }
    }

    /// As a [`FlapActuator`].
    pub fn actuator(&self) -> &dyn FlapActuator {
        match self {
            Member::DcMotor(m) => m,
            Member::Ideal(m) => m,
            Member::Other(a) => a.as_ref(),
        }
    }

    /// As a mutable [`FlapActuator`].
    pub fn actuator_mut(&mut self) -> &mut dyn FlapActuator {
        match self {
            Member::DcMotor(m) => m,
            Member::Ideal(m) => m,
            Member::Other(a) => a.as_mut(),
        }
    }
}

/// The members of a bank.
enum Members {
    /// Any mix of models.
    Mixed(Vec<Member>),
    /// Ideal actuators only, side by side (no match per member, no DC-motor-sized slots).
    Ideal(Vec<IdealActuator>),
}

/// The flap actuators of a rig, indexed as built.
pub struct ActuatorBank {
    members: Members,
    /// Whether any member is a DC motor.
    any_dc: bool,
    /// Whether any member reads its environment.
    uses_environment: bool,
    /// Scratch of [`Self::advance`]: the ticks and held torque of each DC motor.
    plans: Vec<Option<(u64, HeldTorque)>>,
    /// The lanes of a bank of exactly [`LANES`] DC motors with the same loop periods.
    lanes: Option<MotorLanes>,
    /// Advances done in the lanes.
    lane_advances: u64,
}

/// An actuator's error in [`ActuatorBank::advance`], with its index.
#[derive(Debug)]
pub struct MemberError {
    /// The actuator's index in the bank (flap order l1..l4, t1..t4).
    pub index: usize,
    /// Its error.
    pub error: ActuatorError,
}

impl ActuatorBank {
    /// A bank of these actuators, in flap order.
    pub fn new(members: Vec<Member>) -> Self {
        let lanes = match Self::dc_motors(&members) {
            Some(m) => MotorLanes::new(m),
            None => None,
        };
        Self {
            lanes,
            lane_advances: 0,
            any_dc: members.iter().any(|m| matches!(m, Member::DcMotor(_))),
            uses_environment: members.iter().any(|m| m.actuator().uses_environment()),
            plans: vec![None; members.len()],
            members: if members.iter().all(|m| matches!(m, Member::Ideal(_))) {
                Members::Ideal(
                    members
                        .into_iter()
                        .map(|m| match m {
                            Member::Ideal(a) => a,
                            _ => unreachable!("all ideal"),
                        })
                        .collect(),
                )
            } else {
                Members::Mixed(members)
            },
        }
    }

    /// The members, when they are all ideal actuators ([`IdealActuator::use_step`] then
    /// [`IdealActuator::follow`] on each is the same as [`Self::advance`]).
    pub fn ideal_mut(&mut self) -> Option<&mut [IdealActuator]> {
        match &mut self.members {
            Members::Ideal(m) => Some(m),
            Members::Mixed(_) => None,
        }
    }

    /// The members as [`LANES`] DC motors, if that is what they are.
    fn dc_motors(members: &[Member]) -> Option<[&DcMotorActuator; LANES]> {
        if members.len() != LANES {
            return None;
        }
        let mut out = [None; LANES];
        for (o, m) in out.iter_mut().zip(members) {
            *o = match m {
                Member::DcMotor(a) => Some(a),
                Member::Ideal(_) | Member::Other(_) => return None,
            };
        }
        Some(out.map(|o| o.expect("filled above")))
    }

    /// How many [`Self::advance`] calls stepped the DC motors in SIMD lanes
    /// (`dc_motor::lanes`) rather than one by one.
    pub fn lane_advances(&self) -> u64 {
        self.lane_advances
    }

    /// Number of actuators.
    pub fn len(&self) -> usize {
        match &self.members {
            Members::Mixed(m) => m.len(),
            Members::Ideal(m) => m.len(),
        }
    }

    /// True without actuators.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Actuator `i`.
    pub fn get(&self, i: usize) -> &dyn FlapActuator {
        match &self.members {
            Members::Mixed(m) => m[i].actuator(),
            Members::Ideal(m) => &m[i],
        }
    }

    /// Actuator `i`, mutable.
    pub fn get_mut(&mut self, i: usize) -> &mut dyn FlapActuator {
        match &mut self.members {
            Members::Mixed(m) => m[i].actuator_mut(),
            Members::Ideal(m) => &mut m[i],
        }
    }

    /// Whether any actuator reads its environment ([`FlapActuator::uses_environment`]).
    pub fn uses_environment(&self) -> bool {
        self.uses_environment
    }

    /// Every actuator's snapshot, in order.
    pub fn snapshots(&self) -> Vec<ActuatorSnapshot> {
        (0..self.len()).map(|i| self.get(i).snapshot()).collect()
    }

    /// Advance actuator `i` by `dt_s` towards `setpoints[i]` in `envs[i]`, writing its new
    /// state to `out[i]`, for every `i`: the same as [`FlapActuator::advance`] on each (module
    /// doc). On an error, the first failing actuator's (the bank is then partly advanced: the
    /// run must stop).
    pub fn advance(
        &mut self,
        dt_s: f64,
        setpoints: &[f64],
        envs: &[FlapEnvironment],
        out: &mut [FlapState],
    ) -> Result<(), MemberError> {
        let n = self.len();
        assert!(setpoints.len() == n && envs.len() == n && out.len() == n);
        if let Members::Ideal(members) = &mut self.members {
            for (i, ((a, o), &sp)) in members.iter_mut().zip(out).zip(setpoints).enumerate() {
                a.use_step(dt_s)
                    .map_err(|error| MemberError { index: i, error })?;
                *o = a.follow(sp);
            }
            return Ok(());
        }
        if self.any_dc {
            self.tick_dc_motors(dt_s, setpoints, envs)?;
        }
        let Members::Mixed(members) = &mut self.members else {
            unreachable!("handled above")
        };
        for (i, m) in members.iter_mut().enumerate() {
            out[i] = match m {
                Member::DcMotor(a) => a.state(),
                Member::Ideal(a) => a
                    .advance(dt_s, setpoints[i], &envs[i])
                    .map_err(|error| MemberError { index: i, error })?,
                Member::Other(a) => a
                    .advance(dt_s, setpoints[i], &envs[i])
                    .map_err(|error| MemberError { index: i, error })?,
            };
        }
        Ok(())
    }

    /// The DC motors' part of [`Self::advance`].
    fn tick_dc_motors(
        &mut self,
        dt_s: f64,
        setpoints: &[f64],
        envs: &[FlapEnvironment],
    ) -> Result<(), MemberError> {
        let Members::Mixed(members) = &mut self.members else {
            return Ok(());
        };
        if let Some(lanes) = &mut self.lanes {
            let mut motors = members.iter_mut().map(|m| match m {
                Member::DcMotor(a) => a,
                _ => unreachable!("a bank with lanes has DC motors only"),
            });
            let motors = std::array::from_fn(|_| motors.next().expect("LANES members"));
            match lanes.advance(motors, dt_s, setpoints, envs) {
                Ok(true) => {
                    self.lane_advances += 1;
                    return Ok(());
                }
                Ok(false) => {}
                Err((index, error)) => return Err(MemberError { index, error }),
            }
        }
        for (i, (m, plan)) in members.iter_mut().zip(&mut self.plans).enumerate() {
            *plan = match m {
                Member::DcMotor(a) => Some(
                    a.begin(dt_s, &envs[i])
                        .map_err(|error| MemberError { index: i, error })?,
                ),
                Member::Ideal(_) | Member::Other(_) => None,
            };
        }
        for (i, (m, plan)) in members.iter_mut().zip(&self.plans).enumerate() {
            if let (Member::DcMotor(a), Some((ticks, torque))) = (m, plan) {
                for _ in 0..*ticks {
                    a.tick(setpoints[i], torque);
                }
            }
        }
        Ok(())
    }
}
