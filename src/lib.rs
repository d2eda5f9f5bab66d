//! flutterlab: the command-line program's library — builds the model from a scenario, runs
//! it on the engine with recorders, and drives the frequency-domain solvers.

pub mod bench;
pub mod build;
pub mod compare;
pub mod diagnose;
pub mod effect_plugin;
pub mod flutter_cmd;
pub mod identify;
pub mod plugin_cmd;
pub mod regress;
pub mod report;
pub mod rig;
pub mod run;
pub mod simulate;
pub mod sweep;
pub mod synth;
