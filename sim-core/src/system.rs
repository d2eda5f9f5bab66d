//! The traits the engine drives: the continuous system, the discrete parts, the observers.

use crate::error::StepError;

/// What is integrated: `dx/dt = f(t, x, u)` with the input `u` held constant over a step
/// (zero-order hold from the discrete parts).
pub trait ContinuousSystem {
    /// The held input (flap angles, wind sample, …). Compared with `PartialEq` by the adaptive
    /// solver to decide whether its history must be restarted at an input change.
    type Input;
    /// Number of continuous states.
    fn n_states(&self) -> usize;
    /// Write `dx/dt` at `(t_s, x)` with input `u` into `dx` (len `n_states()`). Must not
    /// allocate: it is called in the step loop.
    fn rhs(&self, t_s: f64, x: &[f64], u: &Self::Input, dx: &mut [f64]);
    /// Whether `rhs` is affine in `x` and independent of `t` for every held input,
    /// `dx/dt = A(u) x + b(u)`: what the exact integrator
    /// ([`crate::IntegratorConfig::LinearExact`]) needs. Default `false`.
    fn is_affine_in_state(&self) -> bool {
        false
    }
    /// Whether the held inputs `a` and `b` give the same state matrix `A(u)` (only asked when
    /// [`Self::is_affine_in_state`] holds). Default `false`: rebuilt at every interval.
    fn same_state_matrix(&self, _a: &Self::Input, _b: &Self::Input) -> bool {
        false
    }
}

/// What a hook returns: go on, or stop the run with a reason.
#[derive(Debug, Clone, PartialEq)]
pub enum Flow {
    /// Continue the run.
    Continue,
    /// Stop the run at the end of this hook; the string is the reason reported to observers.
    Stop(String),
}

/// The phase of a step in which something happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Sensor sampling.
    Sample,
    /// Controller tick.
    Control,
    /// Actuating discrete subsystems.
    Actuate,
    /// Integration of the continuous states.
    Integrate,
    /// An observer.
    Observe,
}

/// A discrete event emitted by a hook (e.g. "control_triggered", "safety_trip"), delivered
/// to every observer's `on_event` right after the hook returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Step at which it happened.
    pub step: u64,
    /// Time, s (`step × dt`).
    pub t_s: f64,
    /// Phase that emitted it.
    pub phase: Phase,
    /// Name of the event.
    pub name: &'static str,
    /// A value attached to it (e.g. the index of the laser that tripped), free use.
    pub value: f64,
}

/// Context handed to the discrete hooks: the step, its time and an event sink.
#[derive(Debug)]
pub struct Ctx<'a> {
    /// Current step.
    pub step: u64,
    /// Current time, s.
    pub t_s: f64,
    pub(crate) phase: Phase,
    pub(crate) events: &'a mut Vec<Event>,
}

impl Ctx<'_> {
    /// Emit a named event (no allocation unless more than the preallocated 64 events are
    /// emitted in one hook).
    pub fn emit(&mut self, name: &'static str, value: f64) {
        self.events.push(Event {
            step: self.step,
            t_s: self.t_s,
            phase: self.phase,
            name,
            value,
        });
    }
}

/// The discrete parts of a sampled-data simulation: sensors, controller, actuating
/// subsystems. The engine calls them in that order at each step at which they are due; they
/// set the held input of the continuous system.
pub trait DiscreteParts<P: ContinuousSystem> {
    /// Sensor sampling (every `sensor_period_s`): read what the sensors see of `x`.
    fn sample(&mut self, _ctx: &mut Ctx<'_>, _plant: &P, _x: &[f64]) -> Flow {
        Flow::Continue
    }
    /// Controller tick (every `control_period_s`), from the sampled values only.
    fn control(&mut self, _ctx: &mut Ctx<'_>) -> Flow {
        Flow::Continue
    }
    /// Actuating discrete subsystems (every `actuator_period_s`), may read the state (e.g.
    /// encoder positions) and update the held input.
    fn actuate(&mut self, _ctx: &mut Ctx<'_>, _plant: &P, _x: &[f64]) -> Flow {
        Flow::Continue
    }
    /// The input held over the next integration interval.
    fn input(&self) -> &P::Input;
    /// A count that changes exactly when [`Self::input`] does (`!=`): an integrator that
    /// keeps the last input's forcing (the exact one) then neither compares nor copies the
    /// inputs. A new count means a new input: one without a change still gives a correct
    /// step, but not the bits of the compare. `None`, the default: unknown (the inputs are
    /// compared).
    fn input_revision(&self) -> Option<u64> {
        None
    }
}

/// What an observer sees: the step, its time, the continuous state and read access to the
/// plant and the discrete parts.
pub struct View<'a, P, D> {
    /// Step of the state.
    pub step: u64,
    /// Time, s.
    pub t_s: f64,
    /// Continuous state at `step`.
    pub state: &'a [f64],
    /// The continuous system.
    pub plant: &'a P,
    /// The discrete parts (their latest samples and commands, held over the last interval).
    pub parts: &'a D,
}

/// Observer hooks for recorders and viewers. `on_finish` is always called exactly once,
/// whatever the reason the run ended.
pub trait Observer<P, D> {
    /// Called at step 0 and after integration at every step that is a multiple of the
    /// record period. May ask to stop (e.g. a viewer's stop button).
    fn on_tick(&mut self, _view: &View<'_, P, D>) -> Flow {
        Flow::Continue
    }
    /// Called for every event emitted by a hook.
    fn on_event(&mut self, _event: &Event) {}
    /// Called once at the end of the run with its summary.
    fn on_finish(&mut self, _summary: &RunSummary) {}
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// All requested steps were done.
    Completed,
    /// A state became NaN or infinite (numerical blow-up), detected right after the
    /// integration that produced it.
    NonFinite {
        /// Step at which the non-finite state was found.
        step: u64,
        /// Its time, s.
        t_s: f64,
        /// Index of the first non-finite state (or, when the adaptive solver failed on a
        /// finite state, of the first non-finite derivative there).
        index: usize,
    },
    /// A hook (discrete part or observer) asked to stop.
    Requested {
        /// Step of the request.
        step: u64,
        /// Its time, s.
        t_s: f64,
        /// Which phase asked.
        phase: Phase,
        /// The reason given.
        reason: String,
    },
    /// The interrupt flag (Ctrl-C) was set.
    Interrupted {
        /// Step at which it was seen.
        step: u64,
        /// Its time, s.
        t_s: f64,
    },
    /// The adaptive solver failed (with a finite state).
    SolverFailed {
        /// Step from which the failed interval started.
        step: u64,
        /// Its time, s.
        t_s: f64,
        /// The solver's message.
        message: String,
    },
}

/// Result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Why the run ended.
    pub reason: StopReason,
    /// Last step reached (the state in `final_state` is at this step).
    pub steps: u64,
    /// Time of that step, s.
    pub t_end_s: f64,
    /// The continuous state at `steps`.
    pub final_state: Vec<f64>,
    /// Integrator steps taken (RK4 steps, or accepted adaptive steps).
    pub integrator_steps: u64,
}

/// How the continuous states are advanced between two steps, input held.
pub(crate) trait Advance<P: ContinuousSystem> {
    /// Advance `x` from step `k0` to step `k1` (> k0) with input `u` of revision `revision`
    /// ([`DiscreteParts::input_revision`]).
    fn advance(
        &mut self,
        plant: &P,
        u: &P::Input,
        revision: Option<u64>,
        k0: u64,
        k1: u64,
        x: &mut [f64],
    ) -> Result<(), StepError>;
    /// Integrator steps so far.
    fn integrator_steps(&self) -> u64;
}
