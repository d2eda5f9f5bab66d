//! The SmartBridge rig as the engine runs it: the aeroelastic deck as the continuous system,
//! and the sensors, control board, flap actuators and wind as its discrete parts.
//!
//! Ordering at each base step (owned by `sim_core::Engine`): sample (lasers, encoders,
//! pitot, safety switch) → control (the controller, at its tick) → actuate (wind sample,
//! every flap actuator advanced over one actuator period) → integrate the deck with the flap
//! motion and wind held over the interval → observers.
//!
//! Coupling between flaps and deck: the actuators see the deck's inertial reaction computed
//! from the deck accelerations at the start of their step (the flap inertia is small against
//! the deck's, so this one-step explicit coupling is accurate; it is exact when flap inertia
//! is switched off). The deck sees each flap's motion over the interval through its midpoint
//! angle, mean rate and mean acceleration, so the flap angle the deck integrates is second
//! order accurate in the actuator period.
//!
//! Effects of the rig ([`RigParts::with_effects`], `docs/effects.md`): the lasers measure at
//! their true positions and the board derives with the nominal ones (laser geometry); the
//! set-points reach the actuators `n` control ticks late (control delay); the hinge friction
//! adds a Coulomb torque to each actuator's external torque; with an actuation lag the deck
//! sees each flap through a first-order lag of the actuator output (advanced exactly for an
//! output moving linearly over the actuator period), while the encoders read the actuator.

use controllers::interface::{ControllerState, DelayLineState};
use controllers::{BoardInputs, ControlEvent, Controller, DelayLine, FlapSetpoints};
use flap_actuator::{ActuatorBank, ActuatorSnapshot, Edge, FlapEnvironment, FlapState};
use plant::effects::{Effect, FirstOrderLag, coulomb_torque_nm};
use plant::inputs::{FlapInputs, FlapMotion, FlapPair, SectionWinds};
use plant::model::AeroelasticDeck;
use plant::sensors::{Encoder, LaserArray};
use serde::{Deserialize, Serialize};
use sim_core::RestoreError;
use sim_core::snapshot::Snapshot;
use sim_core::system::{ContinuousSystem, Ctx, DiscreteParts, Flow};
use tunnel::safety::SafetySwitch;
use tunnel::wind::{SectionSample, WindField, WindSample};

use crate::error::{Context, Result, RigError};

pub use smartbridge::{N_FLAPS, flap_index};

/// The continuous system: the deck with its lag states.
pub struct DeckPlant {
    /// The 3-DOF deck with its aerodynamic lag states.
    pub deck: AeroelasticDeck,
}

/// What the discrete parts hold over an integration interval.
#[derive(Debug, PartialEq)]
pub struct DeckInput {
    /// Every flap's angle, rate and acceleration, per section.
    pub flaps: FlapInputs,
    /// Every section's wind speed and incidence.
    pub winds: SectionWinds,
    /// Generalized forces held over the step (heave N, pitch N m, roll N m): the quadratic
    /// drag of a deck that holds its amplitude damping
    /// ([`AeroelasticDeck::holding_amplitude_damping`]), `None` for any other deck.
    pub held_forces: Option<[f64; 3]>,
}

// `clone_from` reuses the allocations (the exact integrator keeps the last input).
impl Clone for DeckInput {
    fn clone(&self) -> Self {
        Self {
            flaps: self.flaps.clone(),
            winds: self.winds.clone(),
            held_forces: self.held_forces,
        }
    }
    fn clone_from(&mut self, source: &Self) {
        self.flaps.clone_from(&source.flaps);
        self.winds.clone_from(&source.winds);
        self.held_forces = source.held_forces;
    }
}

impl ContinuousSystem for DeckPlant {
    type Input = DeckInput;
    fn n_states(&self) -> usize {
        self.deck.n_states()
    }
    fn rhs(&self, _t_s: f64, x: &[f64], u: &DeckInput, dx: &mut [f64]) {
        match &u.held_forces {
            Some(h) => self.deck.rhs_with_held(x, &u.flaps, &u.winds, h, dx),
            None => self.deck.rhs(x, &u.flaps, &u.winds, dx),
        }
    }
    fn is_affine_in_state(&self) -> bool {
        self.deck.is_affine_in_state()
    }
    /// The state matrix depends on the section wind speeds only (flap motion and incidence
    /// enter the constant term).
    fn same_state_matrix(&self, a: &DeckInput, b: &DeckInput) -> bool {
        a.winds.speed_mps == b.winds.speed_mps
    }
}

/// The sensors, the control board, the actuators and the wind.
pub struct RigParts {
    /// The four lasers L1..L4 as the board reads them (mounting, noise, quantization).
    pub lasers: LaserArray,
    /// The flap encoders the board reads.
    pub encoder: Encoder,
    /// The control law, stepped at every control tick.
    pub controller: Box<dyn Controller>,
    /// One per flap, l1..l4, t1..t4.
    pub actuators: ActuatorBank,
    /// The tunnel's wind field.
    pub wind: WindField,
    /// The laser safety switch that stops the fan.
    pub safety: SafetySwitch,
    /// Spanwise position of each section, m.
    section_y_m: Vec<f64>,
    actuator_period_s: f64,
    /// What the board saw at the last sensor tick.
    pub board: BoardInputs,
    /// Laser readings at the last sensor tick, m (quantized).
    pub lasers_m: [f64; 4],
    /// Setpoints of the last control tick.
    pub setpoints: FlapSetpoints,
    /// Actuator states at the end of the last actuation.
    pub flap_states: [FlapState; N_FLAPS],
    /// Scratch of an actuation: each flap's environment.
    envs: [FlapEnvironment; N_FLAPS],
    /// Wind of the last actuation.
    pub wind_sample: WindSample,
    input: DeckInput,
    /// Changes exactly when `input` does ([`DiscreteParts::input_revision`]).
    input_revision: u64,
    /// The deck rates (ḣ, α̇, β̇) at the last actuator step, for a held drag.
    drag_rates: Option<[f64; 3]>,
    reactions: Vec<FlapPair<f64>>,
    control_events: Vec<controllers::ControlEvent>,
    /// Step at which the control law was triggered, if it was.
    pub trigger_step: Option<u64>,
    /// Where the lasers really are (differs from `lasers` with a laser geometry effect).
    pub true_lasers: LaserArray,
    /// The set-points' control delay and timing shift.
    control_delay: ControlDelay,
    /// Coulomb hinge friction torque, N m.
    hinge_friction_nm: f64,
    /// Actuation lag of every flap (l1..l4, t1..t4), when τ > 0.
    lag: Option<[FirstOrderLag; N_FLAPS]>,
}

impl RigParts {
    /// The parts of a rig around `deck` at step 0: zero set-points, board inputs and laser
    /// readings, the actuators' own flap states, the deck input at zero flap motion and zero
    /// wind, no effects ([`Self::with_effects`]); the actuators run every
    /// `actuator_period_s` seconds.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        deck: &AeroelasticDeck,
        lasers: LaserArray,
        encoder: Encoder,
        controller: Box<dyn Controller>,
        actuators: ActuatorBank,
        wind: WindField,
        safety: SafetySwitch,
        actuator_period_s: f64,
    ) -> Self {
        let n = deck.n_sections();
        let flap_states = std::array::from_fn(|i| actuators.get(i).state());
        Self {
            lasers,
            encoder,
            controller,
            actuators,
            wind,
            safety,
            section_y_m: deck.sections().iter().map(|s| s.y_m).collect(),
            actuator_period_s,
            board: BoardInputs::default(),
            lasers_m: [0.0; 4],
            setpoints: FlapSetpoints::ZERO,
            flap_states,
            envs: [FlapEnvironment::default(); N_FLAPS],
            wind_sample: WindSample::default(),
            input: DeckInput {
                flaps: FlapInputs::zeros(n),
                winds: SectionWinds::uniform(n, 0.0),
                held_forces: None,
            },
            input_revision: 0,
            drag_rates: None,
            reactions: vec![FlapPair::default(); n],
            control_events: Vec::new(),
            trigger_step: None,
            true_lasers: lasers,
            control_delay: ControlDelay::new(0, 0.0, FlapSetpoints::ZERO),
            hinge_friction_nm: 0.0,
            lag: None,
        }
    }

    /// Apply the rig's effects: laser geometry, control delay, hinge friction, actuation
    /// lag (module docs). Other effects are ignored here.
    pub fn with_effects(mut self, effects: &[Effect]) -> Self {
        let mut delay = 0usize;
        let mut tau = 0.0;
        let mut shift = 0.0;
        for e in effects {
            self.true_lasers = e.true_lasers(&self.true_lasers);
            match e {
                Effect::ControlDelay { ticks } => delay += *ticks as usize,
                Effect::ControlTiming { shift_ticks } => shift += shift_ticks,
                Effect::HingeFriction { torque_nm } => self.hinge_friction_nm += torque_nm,
                Effect::ActuationLag { tau_s } => tau += tau_s,
                _ => {}
            }
        }
        self.control_delay = ControlDelay::new(delay, shift, self.setpoints);
        if tau > 0.0 {
            self.lag = Some(std::array::from_fn(|i| {
                FirstOrderLag::new(tau, self.flap_states[i].angle_rad)
            }));
        }
        self
    }

    /// Laser readings (quantized, m) of the deck at (h, α, β) and the board's derived
    /// (h, α, β): measured at the true laser positions, derived with the nominal ones.
    pub fn read_lasers(&self, q: [f64; 3]) -> ([f64; 4], [f64; 3]) {
        let l = self.true_lasers.measure(q);
        (l, self.lasers.derive(&l))
    }
}

impl RigParts {
    /// Spanwise position of section `j`, m.
    pub fn section_y_m(&self, j: usize) -> f64 {
        self.section_y_m[j]
    }

    /// What the board sees of the deck at state `x` at time `t_s`: lasers, derived (h, α,
    /// β), local heaves, encoders, motor currents, pitot (a sensor tick).
    fn read_board(&mut self, t_s: f64, x: &[f64]) {
        let q = [x[0], x[1], x[2]];
        let (lasers_m, [h, a, b]) = self.read_lasers(q);
        self.lasers_m = lasers_m;
        let b_in = &mut self.board;
        b_in.t_s = t_s;
        for i in 0..4 {
            b_in.lasers_mm[i] = self.lasers_m[i] * 1e3;
        }
        b_in.h_m = h;
        b_in.alpha_rad = a;
        b_in.beta_rad = b;
        for (j, y) in self.section_y_m.iter().enumerate().take(4) {
            b_in.local_heave_m[j] = h + y * b;
        }
        for i in 0..N_FLAPS {
            b_in.flap_angle_rad[i] = self.flap_states[i].measured_angle_rad;
            b_in.motor_current_a[i] = self.flap_states[i].current_a;
        }
        b_in.wind_mps = self.wind_sample.pitot_mps;
    }

    /// `pre_release: Held` (`plant::PreRelease`): the board's law ran while the deck was held
    /// still at `x0` (the release's deflection), so the run starts from that equilibrium.
    /// The board reads the held deck and the wind at t = 0; the controller takes its held
    /// state (`Controller::hold`: delay lines full of u(0)) and set-points A·u(0); the
    /// control delay line holds them; every actuator follows them for [`HOLD_S`] (the deck
    /// held: no reaction but hinge friction), so it rests where it settles (an ideal actuator
    /// exactly at the set-point, a DC motor where its loop holds it against the wind); an
    /// actuation lag starts caught up (y = angle, ẏ = 0); the deck sees the flaps at rest
    /// there. The RFA lag states of a static deck are at equilibrium at zero, as every
    /// release starts them. Call it once, after building, before the run.
    pub fn hold(&mut self, x0: &[f64]) -> Result<()> {
        self.wind.sample_into(0, 0.0, &mut self.wind_sample);
        self.read_board(0.0, x0);
        let sp = self
            .controller
            .hold(&self.board)
            .with_context(|| format!("controller {} (held)", self.controller.name()))?;
        self.controller.drain_events(&mut self.control_events);
        self.control_events.clear();
        self.setpoints = sp;
        self.control_delay.line.fill(sp);
        let dt = self.actuator_period_s;
        let n = self.section_y_m.len();
        let steps = ((HOLD_S / dt).ceil() as usize).max(3);
        for _ in 0..steps {
            for j in 0..n {
                let ws = self.wind_sample.per_section[j];
                for edge in [Edge::Leading, Edge::Trailing] {
                    let i = flap_index(edge, j);
                    self.envs[i] = FlapEnvironment {
                        wind_mps: ws.speed_mps,
                        flow_angle_offset_rad: x0[1] + ws.incidence_rad,
                        deck_pitch_rad: x0[1],
                        reaction_torque_nm: coulomb_torque_nm(
                            self.hinge_friction_nm,
                            self.flap_states[i].rate_rad_s,
                        ),
                    };
                }
            }
            self.actuators
                .advance(dt, &sp.rad, &self.envs, &mut self.flap_states)
                .map_err(|e| RigError::Context {
                    what: format!("actuator {} (held)", flap_name(e.index)),
                    source: Box::new(e.error),
                })?;
        }
        let mut changed = false;
        for j in 0..n {
            for edge in [Edge::Leading, Edge::Trailing] {
                let i = flap_index(edge, j);
                let f = &self.flap_states[i];
                if let Some(lags) = self.lag.as_mut() {
                    lags[i] = FirstOrderLag::new(lags[i].tau_s, f.angle_rad);
                }
                let motion = FlapMotion {
                    angle_rad: f.angle_rad,
                    rate_rad_s: f.rate_rad_s,
                    accel_rad_s2: 0.0,
                };
                let pair = &mut self.input.flaps.sections[j];
                changed |= match edge {
                    Edge::Leading => set(&mut pair.leading, motion),
                    Edge::Trailing => set(&mut pair.trailing, motion),
                };
            }
        }
        self.board.flap_angle_rad = std::array::from_fn(|i| self.flap_states[i].measured_angle_rad);
        self.input_revision += u64::from(changed);
        Ok(())
    }
}

/// How long the actuators follow the held set-points in [`RigParts::hold`], s (the flap
/// position loops settle in well under 0.5 s).
pub const HOLD_S: f64 = 2.0;

impl RigParts {
    /// The quadratic drag of a deck that holds its amplitude damping, for the actuator step
    /// starting at state `x`: at the rates extrapolated to the step's middle from this step's
    /// and the last one's, v + (v − v_prev)/2 (second order in the step, where the rates at
    /// its start alone give first order), at this step's rates on the first.
    fn held_drag(&mut self, plant: &DeckPlant, x: &[f64]) -> Option<[f64; 3]> {
        plant.deck.effects().filter(|e| e.hold_amplitude_damping)?;
        let now = [x[3], x[4], x[5]];
        let mid = self.drag_rates.map_or(now, |prev| {
            std::array::from_fn(|i| now[i] + 0.5 * (now[i] - prev[i]))
        });
        self.drag_rates = Some(now);
        plant.deck.held_drag_forces(mid)
    }
}

/// `*slot = v`, and whether that changed it (`!=`, as the exact integrator's compare of
/// inputs).
#[inline]
fn set<T: PartialEq>(slot: &mut T, v: T) -> bool {
    let changed = *slot != v;
    *slot = v;
    changed
}

/// The flap motion the deck sees over an actuator step from (angle, rate) at its start to
/// its end: the mean angle and rate over the step, and the rate's difference over the step
/// (`per_s` = 1/step).
fn step_motion(start: (f64, f64), end: (f64, f64), per_s: f64) -> FlapMotion {
    FlapMotion {
        angle_rad: 0.5 * (start.0 + end.0),
        rate_rad_s: 0.5 * (start.1 + end.1),
        accel_rad_s2: (end.1 - start.1) * per_s,
    }
}

impl DiscreteParts<DeckPlant> for RigParts {
    fn sample(&mut self, ctx: &mut Ctx<'_>, plant: &DeckPlant, x: &[f64]) -> Flow {
        self.read_board(ctx.t_s, x);
        if self.safety.trip().is_none() && self.safety.update(ctx.step, &self.lasers_m) {
            let laser = self.safety.trip().map_or(0, |t| t.laser);
            self.wind.switch_off(ctx.step, ctx.t_s);
            ctx.emit("safety_trip", laser as f64);
        }
        if let Some(f) = plant.deck.effect_fault() {
            return Flow::Stop(f);
        }
        Flow::Continue
    }

    fn control(&mut self, ctx: &mut Ctx<'_>) -> Flow {
        match self.controller.step(&self.board) {
            Ok(sp) => self.setpoints = self.control_delay.apply(sp),
            Err(e) => return Flow::Stop(format!("controller {}: {e}", self.controller.name())),
        }
        self.controller.drain_events(&mut self.control_events);
        for ev in self.control_events.drain(..) {
            let controllers::ControlEvent::Triggered { laser, .. } = ev;
            self.trigger_step.get_or_insert(ctx.step);
            ctx.emit("control_trigger", laser as f64);
        }
        Flow::Continue
    }

    fn actuate(&mut self, ctx: &mut Ctx<'_>, plant: &DeckPlant, x: &[f64]) -> Flow {
        self.wind
            .sample_into(ctx.step, ctx.t_s, &mut self.wind_sample);
        let n = self.section_y_m.len();
        // whether the deck's input changes (compared as it is written, `input_revision`)
        let mut changed = false;
        if let Some(h) = self.held_drag(plant, x) {
            changed |= set(&mut self.input.held_forces, Some(h));
        }
        for j in 0..n {
            let ws = &self.wind_sample.per_section[j];
            changed |= set(&mut self.input.winds.speed_mps[j], ws.speed_mps);
            changed |= set(&mut self.input.winds.incidence_rad[j], ws.incidence_rad);
        }
        let dt = self.actuator_period_s;
        // Ideal actuators without a lag: one pass per flap from the set-point to the deck's
        // flap motion (the same operations as the general path below; they read no
        // environment, so no reaction is needed).
        if self.lag.is_none()
            && let Some(ideal) = self.actuators.ideal_mut()
        {
            let per_s = 1.0 / dt;
            for j in 0..n {
                let pair = &mut self.input.flaps.sections[j];
                for (edge, motion) in [
                    (Edge::Leading, &mut pair.leading),
                    (Edge::Trailing, &mut pair.trailing),
                ] {
                    let i = flap_index(edge, j);
                    let a = &mut ideal[i];
                    if let Err(e) = a.use_step(dt) {
                        return Flow::Stop(format!("actuator {}: {e}", flap_name(i)));
                    }
                    let (prev, next) = (self.flap_states[i], a.follow(self.setpoints.rad[i]));
                    self.flap_states[i] = next;
                    changed |= set(
                        motion,
                        step_motion(
                            (prev.angle_rad, prev.rate_rad_s),
                            (next.angle_rad, next.rate_rad_s),
                            per_s,
                        ),
                    );
                }
            }
            self.input_revision += u64::from(changed);
            return Flow::Continue;
        }
        // The flaps' reactions and environments are built only when an actuator reads its
        // environment (the ideal ones do not).
        let read = self.actuators.uses_environment();
        // Deck accelerations with the flap motion held so far: the reaction on the flaps (a
        // deck solve, skipped without flap inertia, when every reaction is zero).
        if read && plant.deck.has_flap_inertia() {
            let acc = plant
                .deck
                .accelerations(x, &self.input.flaps, &self.input.winds);
            plant
                .deck
                .flap_reactions_from_accelerations(&acc, &mut self.reactions);
        }
        for j in (0..n).filter(|_| read) {
            let ws = self.wind_sample.per_section[j];
            for edge in [Edge::Leading, Edge::Trailing] {
                let i = flap_index(edge, j);
                self.envs[i] = FlapEnvironment {
                    wind_mps: ws.speed_mps,
                    flow_angle_offset_rad: x[1] + ws.incidence_rad,
                    deck_pitch_rad: x[1],
                    reaction_torque_nm: match edge {
                        Edge::Leading => self.reactions[j].leading,
                        Edge::Trailing => self.reactions[j].trailing,
                    } + coulomb_torque_nm(
                        self.hinge_friction_nm,
                        self.flap_states[i].rate_rad_s,
                    ),
                };
            }
        }
        let prev = self.flap_states.map(|f| (f.angle_rad, f.rate_rad_s));
        let per_s = 1.0 / dt;
        if let Err(e) =
            self.actuators
                .advance(dt, &self.setpoints.rad, &self.envs, &mut self.flap_states)
        {
            return Flow::Stop(format!("actuator {}: {}", flap_name(e.index), e.error));
        }
        for j in 0..n {
            for edge in [Edge::Leading, Edge::Trailing] {
                let i = flap_index(edge, j);
                let ((angle0, rate0), next) = (prev[i], &self.flap_states[i]);
                let mut motion =
                    step_motion((angle0, rate0), (next.angle_rad, next.rate_rad_s), per_s);
                if let Some(lags) = self.lag.as_mut() {
                    let lag = &mut lags[i];
                    let (y0, r0) = (lag.y, lag.rate);
                    lag.advance(dt, angle0, next.angle_rad);
                    motion = step_motion((y0, r0), (lag.y, lag.rate), per_s);
                }
                let pair = &mut self.input.flaps.sections[j];
                changed |= match edge {
                    Edge::Leading => set(&mut pair.leading, motion),
                    Edge::Trailing => set(&mut pair.trailing, motion),
                };
            }
        }
        self.input_revision += u64::from(changed);
        Flow::Continue
    }

    fn input(&self) -> &DeckInput {
        &self.input
    }

    fn input_revision(&self) -> Option<u64> {
        Some(self.input_revision)
    }
}

/// The complete dynamic state of [`RigParts`] between two base steps
/// ([`sim_core::snapshot`]); configuration (geometry, periods, friction, lag τ, delay length)
/// is not in it and comes from the scenario the parts are rebuilt from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigState {
    /// The controller's state; `None` for a controller with opaque state (a plugin): such a
    /// snapshot cannot be restored.
    pub controller: Option<ControllerState>,
    /// The controller's name, for the error when its state is opaque.
    pub controller_name: String,
    /// One per flap, l1..l4, t1..t4.
    pub actuators: Vec<ActuatorSnapshot>,
    /// The wind field's state (its switch-off).
    pub wind: <WindField as Snapshot>::State,
    /// The safety switch's state (its trip).
    pub safety: <SafetySwitch as Snapshot>::State,
    /// What the board saw at the last sensor tick.
    pub board: BoardInputs,
    /// Laser readings at the last sensor tick, m (quantized).
    pub lasers_m: [f64; 4],
    /// Set-points of the last control tick.
    pub setpoints: FlapSetpoints,
    /// Actuator states at the end of the last actuation, l1..l4, t1..t4.
    pub flap_states: [FlapState; N_FLAPS],
    /// The last wind sample's mean speed, m/s.
    pub wind_mean_mps: f64,
    /// The last wind sample's pitot reading, m/s.
    pub wind_pitot_mps: f64,
    /// Whether the wind was switched off at the last sample.
    pub wind_switched_off: bool,
    /// The last wind sample per section: speed (m/s), incidence (rad), lift scale and moment
    /// scale (1).
    pub wind_sections: Vec<[f64; 4]>,
    /// The deck input held over the next interval: every section's flap motion.
    pub input_flaps: Vec<FlapPair<FlapMotion>>,
    /// The deck input held over the next interval: every section's wind speed, m/s.
    pub input_speed_mps: Vec<f64>,
    /// The deck input held over the next interval: every section's incidence, rad.
    pub input_incidence_rad: Vec<f64>,
    /// Hinge moment the deck's motion exerted on every section's flaps at the last actuation,
    /// N m, positive in the flap's positive sense.
    pub reactions: Vec<FlapPair<f64>>,
    /// Control events raised and not yet handed to the observers.
    pub pending_events: Vec<ControlEvent>,
    /// Step at which the control law was triggered, if it was.
    pub trigger_step: Option<u64>,
    /// The set-points' control delay line.
    pub control_delay: DelayLineState<FlapSetpoints>,
    /// Output and rate of each flap's actuation lag, when there is one.
    pub lag: Option<Vec<[f64; 2]>>,
}

impl RigParts {
    /// [`Snapshot::snapshot`], refused with a message when the controller's state is opaque
    /// (a plugin controller).
    pub fn try_snapshot(&self) -> Result<RigState> {
        let s = self.snapshot();
        match s.controller {
            Some(_) => Ok(s),
            None => Err(RigError::Invalid(opaque(&s.controller_name))),
        }
    }
}

fn opaque(name: &str) -> String {
    format!(
        "controller `{name}` has opaque state (a plugin controller or one without \
         `snapshot_state`): a run with it cannot be saved and restored"
    )
}

/// `what` must have `expected` entries in a saved state.
fn check_len(what: &str, got: usize, expected: usize) -> Result<(), RestoreError> {
    if got == expected {
        Ok(())
    } else {
        Err(RestoreError::Mismatch(format!(
            "{what}: {got} saved, the rig has {expected} (a rig built from another scenario?)"
        )))
    }
}

impl Snapshot for RigParts {
    type State = RigState;

    fn snapshot(&self) -> RigState {
        let w = &self.wind_sample;
        RigState {
            controller: self.controller.snapshot_state(),
            controller_name: self.controller.name().to_string(),
            actuators: self.actuators.snapshots(),
            wind: self.wind.snapshot(),
            safety: self.safety.snapshot(),
            board: self.board,
            lasers_m: self.lasers_m,
            setpoints: self.setpoints,
            flap_states: self.flap_states,
            wind_mean_mps: w.mean_mps,
            wind_pitot_mps: w.pitot_mps,
            wind_switched_off: w.switched_off,
            wind_sections: w
                .per_section
                .iter()
                .map(|p| [p.speed_mps, p.incidence_rad, p.lift_scale, p.moment_scale])
                .collect(),
            input_flaps: self.input.flaps.sections.clone(),
            input_speed_mps: self.input.winds.speed_mps.clone(),
            input_incidence_rad: self.input.winds.incidence_rad.clone(),
            reactions: self.reactions.clone(),
            pending_events: self.control_events.clone(),
            trigger_step: self.trigger_step,
            control_delay: self.control_delay.line.state(),
            lag: self
                .lag
                .as_ref()
                .map(|l| l.iter().map(|l| [l.y, l.rate]).collect()),
        }
    }

    fn restore(&mut self, s: &RigState) -> Result<(), RestoreError> {
        let Some(ctl) = &s.controller else {
            return Err(RestoreError::Mismatch(opaque(&s.controller_name)));
        };
        let n = self.section_y_m.len();
        check_len("actuators", s.actuators.len(), self.actuators.len())?;
        check_len(
            "wind sections",
            s.wind_sections.len(),
            self.wind_sample.per_section.len(),
        )?;
        check_len("input flap sections", s.input_flaps.len(), n)?;
        check_len(
            "input wind speeds",
            s.input_speed_mps.len(),
            self.input.winds.speed_mps.len(),
        )?;
        check_len(
            "input wind incidences",
            s.input_incidence_rad.len(),
            self.input.winds.incidence_rad.len(),
        )?;
        check_len("flap reactions", s.reactions.len(), n)?;
        self.control_delay
            .line
            .restore(&s.control_delay)
            .map_err(|e| RestoreError::part("control delay", e))?;
        match (&mut self.lag, &s.lag) {
            (Some(lags), Some(saved)) => {
                check_len("actuation lags", saved.len(), N_FLAPS)?;
                for (l, [y, rate]) in lags.iter_mut().zip(saved) {
                    l.y = *y;
                    l.rate = *rate;
                }
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(RestoreError::Mismatch(
                    "actuation lag: the saved state has none".into(),
                ));
            }
            (None, Some(_)) => {
                return Err(RestoreError::Mismatch(
                    "actuation lag: the rig has none".into(),
                ));
            }
        }
        self.controller
            .restore_state(ctl)
            .map_err(|e| RestoreError::part("controller", e))?;
        for (i, saved) in s.actuators.iter().enumerate() {
            self.actuators
                .get_mut(i)
                .restore(saved)
                .map_err(|e| RestoreError::part(format!("actuator {}", flap_name(i)), e))?;
        }
        self.wind
            .restore(&s.wind)
            .map_err(|e| RestoreError::part("wind", e))?;
        self.safety
            .restore(&s.safety)
            .map_err(|e| RestoreError::part("safety switch", e))?;
        self.board = s.board;
        self.lasers_m = s.lasers_m;
        self.setpoints = s.setpoints;
        self.flap_states = s.flap_states;
        self.wind_sample = WindSample {
            mean_mps: s.wind_mean_mps,
            pitot_mps: s.wind_pitot_mps,
            switched_off: s.wind_switched_off,
            per_section: std::array::from_fn(|j| {
                let [speed_mps, incidence_rad, lift_scale, moment_scale] = s.wind_sections[j];
                SectionSample {
                    speed_mps,
                    incidence_rad,
                    lift_scale,
                    moment_scale,
                }
            }),
        };
        let changed = self.input.flaps.sections != s.input_flaps
            || self.input.winds.speed_mps != s.input_speed_mps
            || self.input.winds.incidence_rad != s.input_incidence_rad;
        self.input_revision += u64::from(changed);
        self.input.flaps.sections.clone_from(&s.input_flaps);
        self.input.winds.speed_mps.clone_from(&s.input_speed_mps);
        self.input
            .winds
            .incidence_rad
            .clone_from(&s.input_incidence_rad);
        self.reactions.clone_from(&s.reactions);
        self.control_events.clone_from(&s.pending_events);
        self.trigger_step = s.trigger_step;
        Ok(())
    }
}

/// The set-points' control delay ([`Effect::ControlDelay`], n control ticks) and sub-tick
/// timing shift ([`Effect::ControlTiming`], s control ticks).
#[derive(Clone, Debug)]
struct ControlDelay {
    /// n ticks, one more with a shift: it then also holds the set-point before the delayed
    /// one, to interpolate.
    line: DelayLine<FlapSetpoints>,
    /// The shift, control ticks (0: none).
    shift: f64,
}

impl ControlDelay {
    /// A delay of `ticks` control ticks and a shift of `shift` control ticks, every slot at
    /// `held`.
    fn new(ticks: usize, shift: f64, held: FlapSetpoints) -> Self {
        let mut line = DelayLine::new(ticks + usize::from(shift != 0.0));
        line.fill(held);
        Self { line, shift }
    }

    /// The controller's set-points `sp` delayed by the control delay and shifted by the
    /// control timing (exact identity without either).
    fn apply(&mut self, sp: FlapSetpoints) -> FlapSetpoints {
        let oldest = self.line.push(sp);
        if self.shift == 0.0 {
            return oldest;
        }
        // With a shift the line is one tick longer than the delay: the delayed set-point is
        // the one it returns next.
        let Some(next) = self.line.peek() else {
            return oldest;
        };
        // u_k − s·(u_k − u_{k−1}), u_k the delayed set-point, u_{k−1} the one before it
        let s = self.shift;
        FlapSetpoints {
            rad: std::array::from_fn(|i| next.rad[i] - s * (next.rad[i] - oldest.rad[i])),
        }
    }
}

/// Name of flap `i` (l1..l4, t1..t4).
pub fn flap_name(i: usize) -> &'static str {
    recorder::FLAP_NAMES[i]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The control delay as a ring of n + 1 set-points (n + 2 with a shift): write, advance,
    /// read the oldest; with a shift interpolate towards the slot after it.
    struct Ring {
        slots: Vec<FlapSetpoints>,
        pos: usize,
        shift: f64,
    }

    impl Ring {
        fn new(ticks: usize, shift: f64, held: FlapSetpoints) -> Self {
            Ring {
                slots: vec![held; ticks + 1 + usize::from(shift != 0.0)],
                pos: 0,
                shift,
            }
        }

        fn apply(&mut self, sp: FlapSetpoints) -> FlapSetpoints {
            let n = self.slots.len();
            self.slots[self.pos] = sp;
            self.pos = (self.pos + 1) % n;
            let oldest = self.slots[self.pos];
            if self.shift == 0.0 {
                return oldest;
            }
            let next = self.slots[(self.pos + 1) % n];
            let s = self.shift;
            FlapSetpoints {
                rad: std::array::from_fn(|i| next.rad[i] - s * (next.rad[i] - oldest.rad[i])),
            }
        }
    }

    #[test]
    fn control_delay_gives_the_ring_s_set_points_bit_for_bit() {
        let held = FlapSetpoints {
            rad: std::array::from_fn(|i| 0.01 * (i as f64 + 1.0)),
        };
        for ticks in 0..=3 {
            for shift in [0.0, 0.3] {
                let mut line = ControlDelay::new(ticks, shift, held);
                let mut ring = Ring::new(ticks, shift, held);
                for k in 0..20 {
                    let sp = FlapSetpoints {
                        rad: std::array::from_fn(|i| ((k * 7 + i * 3) as f64 * 0.37).sin()),
                    };
                    let (got, want) = (line.apply(sp), ring.apply(sp));
                    assert_eq!(
                        got.rad.map(f64::to_bits),
                        want.rad.map(f64::to_bits),
                        "delay {ticks}, shift {shift}, tick {k}"
                    );
                }
            }
        }
    }
}
