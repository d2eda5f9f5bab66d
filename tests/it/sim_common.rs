//! Helpers shared by the `it_sim_*` proofs: load a bundled scenario with overrides, run it,
//! read its recording back.

use std::path::{Path, PathBuf};

use rig::run::{RunOptions, RunReport, run};
use scenarios::Override;
use scenarios::schema::Scenario;

/// Path of a bundled scenario file.
pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

/// Load a bundled scenario with `--set`-style overrides; returns it and its text.
pub fn load(name: &str, set: &[&str]) -> (Scenario, String) {
    let path = scenario_path(name);
    let text = std::fs::read_to_string(&path).expect("read scenario");
    let ov: Vec<Override> = set
        .iter()
        .map(|s| Override::parse(s).expect("override"))
        .collect();
    let s = scenarios::from_str_validated(&text, &path.display().to_string(), &ov)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    (s, text)
}

/// Run without a recording.
pub fn run_plain(s: &Scenario, text: &str) -> RunReport {
    run(s, text, &RunOptions::default()).unwrap_or_else(|e| panic!("{}: {e:#}", s.name))
}

/// Run with a recording in `dir`.
pub fn run_recorded(s: &Scenario, text: &str, dir: &Path) -> RunReport {
    let opts = RunOptions {
        out_dir: Some(dir.to_path_buf()),
        interrupt: None,
        viewer: None,
        ..Default::default()
    };
    run(s, text, &opts).unwrap_or_else(|e| panic!("{}: {e:#}", s.name))
}

/// Pitch damping ratio of a recorded-free run from its classification (alpha, else heave).
pub fn alpha_damping(r: &RunReport) -> Option<f64> {
    r.classification
        .as_ref()
        .and_then(|c| c.alpha.damping_ratio)
}
