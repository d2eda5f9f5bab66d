//! The scheduler: owns the ordering of every step and the early-stop logic.
//!
//! At each base step `k` (time `t_k = k · dt`):
//! 1. poll the interrupt flag (Ctrl-C);
//! 2. **sample** — sensors, if `k` is a multiple of `sample_every`;
//! 3. **control** — controller tick, if due;
//! 4. **actuate** — actuating discrete subsystems, if due;
//! 5. **integrate** the continuous states from `t_k` to the next step at which anything is
//!    due, with the input held (zero-order hold);
//! 6. check the state for non-finite values (stop at once if any);
//! 7. **observers** — `on_tick` if the new step is a multiple of `observe_every`.
//!
//! Observers also see step 0 before the loop, and always get `on_finish` with the reason.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::adaptive;
use crate::error::{SimError, SnapshotError, StepError};
use crate::exact::LinearExact;
use crate::rk4::Rk4;
use crate::schedule::{EngineConfig, IntegratorConfig, OBSERVE, Schedule};
use crate::snapshot::{EngineSnapshot, Snapshot};
use crate::system::{
    Advance, ContinuousSystem, Ctx, DiscreteParts, Event, Flow, Observer, Phase, RunSummary,
    StopReason, View,
};

struct Rk4Stepper {
    rk4: Rk4,
    substeps: u64,
    h_s: f64,
    count: u64,
}

impl<P: ContinuousSystem> Advance<P> for Rk4Stepper {
    fn advance(
        &mut self,
        plant: &P,
        u: &P::Input,
        _revision: Option<u64>,
        k0: u64,
        k1: u64,
        x: &mut [f64],
    ) -> Result<(), StepError> {
        for j in (k0 * self.substeps)..(k1 * self.substeps) {
            // time from the integer substep counter, never accumulated
            self.rk4.step(plant, j as f64 * self.h_s, self.h_s, u, x);
        }
        self.count += (k1 - k0) * self.substeps;
        Ok(())
    }
    fn integrator_steps(&self) -> u64 {
        self.count
    }
}

/// The fixed-step, multi-rate, deterministic engine.
#[derive(Debug, Clone)]
pub struct Engine {
    cfg: EngineConfig,
    schedule: Schedule,
    interrupt: Option<Arc<AtomicBool>>,
}

impl Engine {
    /// Validate the configuration (integer rate ratios, tolerances).
    pub fn new(cfg: EngineConfig) -> Result<Self, SimError> {
        let schedule = Schedule::new(&cfg)?;
        Ok(Self {
            cfg,
            schedule,
            interrupt: None,
        })
    }

    /// Poll this flag at every step; when it is `true` the run stops with
    /// [`StopReason::Interrupted`] (connect it to a Ctrl-C handler).
    pub fn with_interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// The validated schedule.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// The configuration.
    pub fn config(&self) -> &EngineConfig {
        &self.cfg
    }

    /// Run for `duration_s` (an integer number of base steps) from `x0` at step 0.
    pub fn run_for<P, D>(
        &self,
        plant: &P,
        parts: &mut D,
        x0: &[f64],
        duration_s: f64,
        observers: &mut [&mut dyn Observer<P, D>],
    ) -> Result<RunSummary, SimError>
    where
        P: ContinuousSystem,
        P::Input: Clone + PartialEq,
        D: DiscreteParts<P>,
    {
        let n = self.schedule.steps_for(duration_s)?;
        self.run(plant, parts, x0, n, observers)
    }

    /// Run `n_steps` base steps from the state `x0` at step 0.
    pub fn run<P, D>(
        &self,
        plant: &P,
        parts: &mut D,
        x0: &[f64],
        n_steps: u64,
        observers: &mut [&mut dyn Observer<P, D>],
    ) -> Result<RunSummary, SimError>
    where
        P: ContinuousSystem,
        P::Input: Clone + PartialEq,
        D: DiscreteParts<P>,
    {
        let n = plant.n_states();
        if x0.len() != n {
            return Err(SimError::StateLength {
                expected: n,
                got: x0.len(),
            });
        }
        match self.cfg.integrator {
            IntegratorConfig::Rk4 { dt_s } => {
                let mut stepper = self.rk4_stepper(n, dt_s, 0)?;
                Ok(self.run_loop(&mut stepper, plant, parts, x0, 0, n_steps, observers))
            }
            IntegratorConfig::LinearExact => {
                let mut stepper = self.exact_stepper(plant)?;
                Ok(self.run_loop(&mut stepper, plant, parts, x0, 0, n_steps, observers))
            }
            IntegratorConfig::Adaptive {
                method,
                rtol,
                atol,
                max_steps,
            } => {
                let u0 = parts.input().clone();
                adaptive::with_stepper(
                    plant,
                    &u0,
                    x0,
                    self.schedule.dt_s,
                    method,
                    rtol,
                    atol,
                    max_steps,
                    |stepper| self.run_loop(stepper, plant, parts, x0, 0, n_steps, observers),
                )
            }
        }
    }

    /// The complete dynamic state at the end of a run (`summary` of a run of `parts`), to be
    /// continued with [`Self::resume`] ([`crate::snapshot`]).
    pub fn snapshot<D: Snapshot>(
        &self,
        summary: &RunSummary,
        parts: &D,
    ) -> EngineSnapshot<D::State> {
        EngineSnapshot {
            step: summary.steps,
            state: summary.final_state.clone(),
            integrator_steps: summary.integrator_steps,
            parts: parts.snapshot(),
        }
    }

    /// Continue a run from `snap` up to step `n_steps` (the same end step count as a run
    /// from 0 would be given): `parts` (built from the same configuration) are restored
    /// from the snapshot first. Observers see the steps after `snap.step` (the snapshot's
    /// own step was seen by the run that took it). RK4 only.
    pub fn resume<P, D>(
        &self,
        plant: &P,
        parts: &mut D,
        snap: &EngineSnapshot<D::State>,
        n_steps: u64,
        observers: &mut [&mut dyn Observer<P, D>],
    ) -> Result<RunSummary, SimError>
    where
        P: ContinuousSystem,
        D: DiscreteParts<P> + Snapshot,
    {
        let n = plant.n_states();
        if snap.state.len() != n {
            return Err(SimError::StateLength {
                expected: n,
                got: snap.state.len(),
            });
        }
        if snap.step > n_steps {
            return Err(SimError::Snapshot(SnapshotError::PastEnd {
                step: snap.step,
                end_step: n_steps,
            }));
        }
        let IntegratorConfig::Rk4 { dt_s } = self.cfg.integrator else {
            return Err(SimError::Snapshot(SnapshotError::NeedsRk4));
        };
        parts
            .restore(&snap.parts)
            .map_err(|e| SimError::Snapshot(SnapshotError::Parts(e)))?;
        let mut stepper = self.rk4_stepper(n, dt_s, snap.integrator_steps)?;
        Ok(self.run_loop(
            &mut stepper,
            plant,
            parts,
            &snap.state,
            snap.step,
            n_steps,
            observers,
        ))
    }

    /// The exact integrator for `plant`; refused for a system that does not declare itself
    /// affine in its state.
    fn exact_stepper<P>(&self, plant: &P) -> Result<LinearExact<P::Input>, SimError>
    where
        P: ContinuousSystem,
    {
        if !plant.is_affine_in_state() {
            return Err(SimError::NotAffine);
        }
        Ok(LinearExact::new(plant.n_states(), self.schedule.dt_s))
    }

    /// RK4 at `dt_s` (dividing the base step) for `n` states, `count` steps already taken.
    fn rk4_stepper(&self, n: usize, dt_s: f64, count: u64) -> Result<Rk4Stepper, SimError> {
        let substeps = crate::schedule::integer_ratio(
            "base_step_s",
            self.schedule.dt_s,
            "integrator.dt_s",
            dt_s,
        )?;
        Ok(Rk4Stepper {
            rk4: Rk4::new(n),
            substeps,
            h_s: self.schedule.dt_s / substeps as f64,
            count,
        })
    }

    #[allow(clippy::too_many_arguments)]
    #[expect(
        clippy::too_many_lines,
        reason = "the stepping loop: every rate's tick in order, in one body"
    )]
    fn run_loop<P, D>(
        &self,
        stepper: &mut dyn Advance<P>,
        plant: &P,
        parts: &mut D,
        x0: &[f64],
        k0: u64,
        n_steps: u64,
        observers: &mut [&mut dyn Observer<P, D>],
    ) -> RunSummary
    where
        P: ContinuousSystem,
        D: DiscreteParts<P>,
    {
        let s = self.schedule;
        let mut x = x0.to_vec();
        let mut events: Vec<Event> = Vec::with_capacity(64);
        let mut k: u64 = k0;
        let mut dues = s.dues_from(k0);

        let reason = 'run: {
            if let Some(index) = first_non_finite(&x) {
                break 'run StopReason::NonFinite {
                    step: k0,
                    t_s: s.time_s(k0),
                    index,
                };
            }
            // A resumed run's first step was observed by the run that took the snapshot.
            if k0 == 0
                && let Some(r) = observe(0, 0.0, &x, plant, parts, observers)
            {
                break 'run r;
            }
            while k < n_steps {
                let t_s = s.time_s(k);
                if let Some(flag) = &self.interrupt
                    && flag.load(Ordering::Relaxed)
                {
                    break 'run StopReason::Interrupted { step: k, t_s };
                }
                for (i, phase) in [Phase::Sample, Phase::Control, Phase::Actuate]
                    .into_iter()
                    .enumerate()
                {
                    if !dues.take(i, k) {
                        continue;
                    }
                    let mut ctx = Ctx {
                        step: k,
                        t_s,
                        phase,
                        events: &mut events,
                    };
                    let flow = match phase {
                        Phase::Sample => parts.sample(&mut ctx, plant, &x),
                        Phase::Control => parts.control(&mut ctx),
                        _ => parts.actuate(&mut ctx, plant, &x),
                    };
                    for ev in events.drain(..) {
                        for o in observers.iter_mut() {
                            o.on_event(&ev);
                        }
                    }
                    if let Flow::Stop(reason) = flow {
                        break 'run StopReason::Requested {
                            step: k,
                            t_s,
                            phase,
                            reason,
                        };
                    }
                }
                let k1 = dues.next_event(n_steps);
                let result =
                    stepper.advance(plant, parts.input(), parts.input_revision(), k, k1, &mut x);
                if let Err(e) = result {
                    // A blow-up seen by the adaptive solver: its last accepted state may still
                    // be finite while the derivative there is not.
                    let index = first_non_finite(&x).or_else(|| {
                        let mut dx = vec![0.0; x.len()];
                        plant.rhs(s.time_s(k), &x, parts.input(), &mut dx);
                        first_non_finite(&dx)
                    });
                    if let Some(index) = index {
                        // reported at the start of the failed interval
                        break 'run StopReason::NonFinite {
                            step: k,
                            t_s,
                            index,
                        };
                    }
                    break 'run StopReason::SolverFailed {
                        step: k,
                        t_s,
                        message: e.to_string(),
                    };
                }
                k = k1;
                let t1 = s.time_s(k);
                if let Some(index) = first_non_finite(&x) {
                    break 'run StopReason::NonFinite {
                        step: k,
                        t_s: t1,
                        index,
                    };
                }
                if dues.take(OBSERVE, k)
                    && let Some(r) = observe(k, t1, &x, plant, parts, observers)
                {
                    break 'run r;
                }
            }
            StopReason::Completed
        };

        let summary = RunSummary {
            reason,
            steps: k,
            t_end_s: s.time_s(k),
            final_state: x,
            integrator_steps: stepper.integrator_steps(),
        };
        for o in observers.iter_mut() {
            o.on_finish(&summary);
        }
        summary
    }
}

/// Call every observer's `on_tick`; all are called even if one asks to stop.
fn observe<P, D>(
    step: u64,
    t_s: f64,
    x: &[f64],
    plant: &P,
    parts: &D,
    observers: &mut [&mut dyn Observer<P, D>],
) -> Option<StopReason> {
    let view = View {
        step,
        t_s,
        state: x,
        plant,
        parts,
    };
    let mut stop = None;
    for o in observers.iter_mut() {
        if let Flow::Stop(reason) = o.on_tick(&view)
            && stop.is_none()
        {
            stop = Some(StopReason::Requested {
                step,
                t_s,
                phase: Phase::Observe,
                reason,
            });
        }
    }
    stop
}

fn first_non_finite(x: &[f64]) -> Option<usize> {
    // one pass without branches (it vectorizes) before the search for the index
    if x.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return None;
    }
    x.iter().position(|v| !v.is_finite())
}
