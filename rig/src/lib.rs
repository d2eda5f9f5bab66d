#![doc = include_str!("../README.md")]
//! rig: the assembled SmartBridge rig. Builds the model from a scenario ([`build`]), runs it on
//! the fixed-step engine with recorders and observers ([`run`], [`simulate`]), and translates a
//! scenario for the frequency-domain flutter solvers ([`flutter_analysis`]).

#![warn(missing_docs)]

pub mod bench;
pub mod build;
pub mod effect_plugin;
pub mod error;
pub mod flutter_analysis;
pub mod outcome;
pub mod parts;
pub mod plugin_check;
pub mod regress;
pub mod run;
pub mod simulate;
pub mod stream;

use error::Result;
pub use error::RigError;
pub use parts::*;

use std::path::Path;

use scenarios::schema::Scenario;

/// A scenario ready to run: the entry point for a user of the library.
///
/// Building the rig checks that the scenario assembles (deck, aerodynamics, effects,
/// controller, actuators); each call then runs it afresh, so one `Rig` gives the same result
/// every time.
#[derive(Debug, Clone)]
pub struct Rig {
    scenario: Scenario,
}

impl Rig {
    /// Loads and validates a scenario file (RON); errors name `file:line:column: field`.
    pub fn load_scenario(path: impl AsRef<Path>) -> Result<Scenario> {
        Ok(scenarios::load_validated(path, &[])?)
    }

    /// The rig of `scenario`, after checking that its deck and parts build.
    pub fn from_scenario(scenario: &Scenario) -> Result<Rig> {
        let (deck, _) = build::deck(scenario)?;
        build::initial_state(scenario, &deck)?;
        build::parts(scenario, &DeckPlant { deck })?;
        Ok(Rig {
            scenario: scenario.clone(),
        })
    }

    /// The scenario this rig runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Runs the scenario in memory for its `run.duration_s` and returns the frames.
    pub fn simulate(&self) -> Result<simulate::Simulated> {
        simulate::simulate(&self.scenario)
    }

    /// Runs the scenario with recorders (`opts.out_dir`), as `flutterlab run` does.
    pub fn run(&self, opts: &run::RunOptions) -> Result<run::RunReport> {
        let text = ron::ser::to_string(&self.scenario).map_err(RigError::part)?;
        run::run(&self.scenario, &text, opts)
    }

    /// The flutter (and divergence) analysis of the scenario's deck by `method`.
    pub fn flutter(
        &self,
        method: flutter_analysis::FlutterMethod,
    ) -> Result<flutter_analysis::FlutterReport> {
        flutter_analysis::analyze(&self.scenario, method, &[])
    }
}
