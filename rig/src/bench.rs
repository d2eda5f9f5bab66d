//! `flutterlab bench`: simulated seconds per wall second of the rig, as a ratio (machines are
//! shared and noisy: the ratio, the median of several repeats, is what to compare).
//!
//! What is timed is the engine's step loop on a built model ([`Prepared`]): the deck (with its
//! RFA fit), the initial state and the engine are built once, the discrete parts (controller,
//! actuators, wind) are rebuilt before every repeat outside the timing, and no observer runs.
//! `docs/performance.md` has the figures and the criterion benches (`benches/speed.rs`).

use std::time::Instant;

use crate::error::{Context, Result, bail};
use scenarios::schema::{ActuatorsConfig, Scenario};
use serde::Serialize;
use sim_core::IntegratorConfig;
use sim_core::system::Observer;
use sim_core::{Engine, RunSummary, StopReason};
use tunnel::wind::TurbulenceConfig;

use crate::build;
use crate::parts::{DeckPlant, RigParts};

/// One benchmark case.
#[derive(Debug, Clone, Serialize)]
pub struct BenchCase {
    /// The case's description (integrator, actuator rate).
    pub name: String,
    /// Simulated time of one repeat, s.
    pub simulated_s: f64,
    /// Median wall time of the repeats, s.
    pub wall_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_ratio: f64,
}

/// A scenario built for timing its step loop.
pub struct Prepared {
    scenario: Scenario,
    plant: DeckPlant,
    x0: Vec<f64>,
    engine: Engine,
    n_steps: u64,
}

impl Prepared {
    /// Build the deck, the initial state and the engine of `s` for `s.run.duration_s`.
    pub fn new(s: &Scenario) -> Result<Self> {
        let (deck, _) = build::deck(s)?;
        let x0 = build::initial_state(s, &deck)?;
        let (engine, n_steps) = build::engine(s)?;
        Ok(Self {
            scenario: s.clone(),
            plant: DeckPlant { deck },
            x0,
            engine,
            n_steps,
        })
    }

    /// Fresh discrete parts (controller, actuators, wind, sensors) at step 0.
    pub fn parts(&self) -> Result<RigParts> {
        build::parts(&self.scenario, &self.plant)
    }

    /// Simulated duration, s.
    pub fn duration_s(&self) -> f64 {
        self.scenario.run.duration_s
    }

    /// Run the step loop with `parts` (from [`Self::parts`]) and no observer; an error if the
    /// run did not complete.
    pub fn run(&self, parts: &mut RigParts) -> Result<RunSummary> {
        self.run_observed(parts, &mut [])
    }

    /// [`Self::run`] with observers.
    pub fn run_observed(
        &self,
        parts: &mut RigParts,
        observers: &mut [&mut dyn Observer<DeckPlant, RigParts>],
    ) -> Result<RunSummary> {
        let summary = self
            .engine
            .run(&self.plant, parts, &self.x0, self.n_steps, observers)
            .with_context(|| format!("simulating {}", self.scenario.name))?;
        if summary.reason != StopReason::Completed {
            bail!("{}: {:?}", self.scenario.name, summary.reason);
        }
        Ok(summary)
    }

    /// Median wall time of `repeats` runs, s (parts rebuilt outside the timing).
    pub fn median_wall_s(&self, repeats: usize) -> Result<f64> {
        let mut walls = Vec::with_capacity(repeats.max(1));
        for _ in 0..repeats.max(1) {
            let mut parts = self.parts()?;
            let t0 = Instant::now();
            self.run(&mut parts)?;
            walls.push(t0.elapsed().as_secs_f64());
        }
        walls.sort_by(f64::total_cmp);
        Ok(walls[walls.len() / 2])
    }
}

/// One way of running a scenario for timing: its actuators, integrator and actuator rate.
#[derive(Debug, Clone)]
pub struct Case {
    /// Name in the report.
    pub name: &'static str,
    /// Short name (criterion's benchmark id).
    pub id: &'static str,
    /// The actuators of every flap.
    pub actuators: ActuatorsConfig,
    /// The exact integrator ([`IntegratorConfig::LinearExact`]) instead of the scenario's.
    pub exact: bool,
    /// Actuators stepped at the controller's rate instead of the scenario's actuator rate
    /// (ideal actuators have no inner loop: their set-point only changes at a control tick).
    pub actuators_at_control_rate: bool,
    /// The tunnel's 1.8 % turbulence (seed 1, the default modes) added to the wind.
    pub turbulence: bool,
}

impl Case {
    /// `s` run this way for `duration_s`.
    pub fn scenario(&self, s: &Scenario, duration_s: f64) -> Scenario {
        let mut sc = s.clone();
        sc.actuators = self.actuators.clone();
        sc.run.duration_s = duration_s;
        if self.exact {
            sc.run.engine.integrator = IntegratorConfig::LinearExact;
        }
        if self.actuators_at_control_rate {
            sc.run.engine.actuator_period_s = sc.run.engine.control_period_s;
        }
        if self.turbulence {
            sc.wind.turbulence = Some(TurbulenceConfig::tunnel(1));
        }
        sc
    }
}

/// The cases: (a) full DC-motor actuators on the scenario's RK4, with the exact deck and
/// with the tunnel's turbulence, and (b) ideal actuators on the scenario's RK4 and rates,
/// then with the exact integrator, at the scenario's actuator rate and at the control rate.
pub fn cases() -> [Case; 6] {
    let ideal = Case {
        name: "ideal actuators",
        id: "ideal",
        actuators: ActuatorsConfig::Ideal,
        exact: false,
        actuators_at_control_rate: false,
        turbulence: false,
    };
    [
        Case {
            name: "full SmartBridge (8 DC-motor actuators)",
            id: "full_dc_motor",
            actuators: ActuatorsConfig::SmartBridgeFull,
            ..ideal.clone()
        },
        Case {
            name: "full SmartBridge, exact deck",
            id: "full_dc_motor_exact",
            actuators: ActuatorsConfig::SmartBridgeFull,
            exact: true,
            ..ideal.clone()
        },
        Case {
            name: "full SmartBridge, 1.8 % turbulence",
            id: "full_dc_motor_turbulent",
            actuators: ActuatorsConfig::SmartBridgeFull,
            turbulence: true,
            ..ideal.clone()
        },
        ideal.clone(),
        Case {
            name: "ideal actuators, exact integrator",
            id: "ideal_exact",
            exact: true,
            ..ideal.clone()
        },
        Case {
            name: "ideal, exact, actuators at control rate",
            id: "ideal_exact_control_rate",
            exact: true,
            actuators_at_control_rate: true,
            ..ideal
        },
    ]
}

/// Run `s` in every [`cases`] way whose id is in `only` (all when `only` is empty), no
/// recording, `repeats` times each; report the median real-time ratio of the step loop.
pub fn bench(
    s: &Scenario,
    duration_s: f64,
    repeats: usize,
    only: &[String],
) -> Result<Vec<BenchCase>> {
    let all = cases();
    for id in only {
        if !all.iter().any(|c| c.id == id) {
            bail!(
                "--case {id}: no such case (the cases: {})",
                all.map(|c| c.id).join(", ")
            );
        }
    }
    let mut out = Vec::new();
    for case in all
        .iter()
        .filter(|c| only.is_empty() || only.iter().any(|o| o == c.id))
    {
        let p = Prepared::new(&case.scenario(s, duration_s))?;
        let wall_s = p.median_wall_s(repeats)?;
        out.push(BenchCase {
            name: case.name.into(),
            simulated_s: duration_s,
            wall_s,
            realtime_ratio: duration_s / wall_s,
        });
    }
    Ok(out)
}
