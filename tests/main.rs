//! flutterlab's integration tests: one test binary, one module per area.

mod it_architecture;
mod it_compare;
mod it_diagnose;
mod it_effects;
mod it_faults;
mod it_flutter_cli;
mod it_identify;
mod it_invariants;
mod it_plugins;
mod it_regress;
mod it_release;
mod it_report;
mod it_scenario_errors;
#[path = "it/sim_common.rs"]
mod it_sim_common;
#[path = "it/sim_flutter.rs"]
mod it_sim_flutter;
#[path = "it/sim_heave_sign.rs"]
mod it_sim_heave_sign;
#[path = "it/sim_integrators.rs"]
mod it_sim_integrators;
#[path = "it/sim_metrics.rs"]
mod it_sim_metrics;
#[path = "it/sim_recording.rs"]
mod it_sim_recording;
#[path = "it/sim_scenarios.rs"]
mod it_sim_scenarios;
mod it_snapshot;
mod it_speed;
mod it_sweep;
mod it_synth;
mod it_testset;
mod it_viewer;
