//! The test campaign set at CI size (`campaigns/testset/ci/`, issue 21 point 6): thirteen
//! 8-run campaigns that flutterlab's baseline cannot fit exactly (every rig imperfection of
//! `synth` on: release jitter, laser bias and drift, flaps held before the release, 1 kHz
//! control in the truth, the exact Theodorsen function, a finer step, structure a few % off,
//! 1.8 % turbulence), each hiding one effect or none. `diagnose` runs on each with its
//! defaults, and the test checks the figures `campaigns/testset/README.md` reports:
//!
//! - the hidden effect is the best refit of the first ladder step in at least
//!   [`MIN_RANKED_FIRST`] of the 10 library cases;
//! - where it is accepted, its interval covers the truth in at least [`MIN_COVERED`] cases;
//! - nothing is accepted on the null campaign;
//! - the effect outside the library is "unexplained", with where the residual lives.
//!
//! The floors are the figures measured at CI size (8 runs of 4 s, two wind speeds), below
//! the targets for the full-size set (≥ 9 of 10 ranked first, within 15 % with a
//! covering interval): the README gives both sets' figures.

use std::path::{Path, PathBuf};

use campaign::diagnose::{self, DiagnoseOptions, Verdict};
use campaign::synth::{self, SynthOptions};

/// Library cases whose hidden effect must be the best first-step refit.
const MIN_RANKED_FIRST: usize = 8;
/// Accepted true effects whose 95 % intervals must cover every true parameter value.
const MIN_COVERED: usize = 4;

/// (spec, hidden effect, its true parameter values in the diagnosis's parameter order; NaN
/// for one not checked).
const LIBRARY_CASES: [(&str, &str, &[f64]); 10] = [
    ("eccentricity", "eccentricity", &[-2.5]),
    ("flap_inertia", "flap_inertia", &[1.0]),
    ("wake_shadowing", "wake_shadowing", &[0.4, f64::NAN]),
    ("actuation_lag", "actuation_lag", &[0.02]),
    ("control_delay", "control_delay", &[3.0]),
    ("aero_stiffness", "aero_stiffness", &[0.5]),
    ("amplitude_damping", "amplitude_damping", &[8.0, 8.0]),
    ("drag_wire_stiffness", "drag_wire_stiffness", &[150.0]),
    ("damping_coupling", "damping_coupling", &[2.0, 0.5]),
    (
        "spanwise_wind",
        "spanwise_wind",
        &[f64::NAN, f64::NAN, f64::NAN],
    ),
];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Synthesizes the CI-size spec `name` into `dir` (the outside effect's plugin path pointed
/// at the plugin this test binary's cargo built).
fn campaign(name: &str, dir: &Path) -> PathBuf {
    let path = root().join(format!("campaigns/testset/ci/{name}.ron"));
    let mut spec = synth::load_spec(&path).unwrap();
    let plugin = crate::it_effects::example_plugin();
    for s in spec.truth_set.iter_mut() {
        *s = s.replace(
            "target/debug/libflutterlab_effect_example.so",
            &plugin.display().to_string(),
        );
    }
    synth::synth(
        &spec,
        &path,
        &SynthOptions {
            out_dir: Some(dir.join(name)),
            progress: false,
        },
    )
    .unwrap_or_else(|e| panic!("{name}: {e:#}"))
    .manifest
}

#[test]
fn the_ci_test_set_meets_its_measured_figures() {
    let dir = tempfile::tempdir().unwrap();
    let opts = DiagnoseOptions::default();
    let mut ranked_first = Vec::new();
    let mut covered = Vec::new();
    let mut lines = Vec::new();
    for (name, effect, truth) in LIBRARY_CASES {
        let d = diagnose::diagnose(&campaign(name, dir.path()), &opts).unwrap();
        let best = d
            .refits
            .iter()
            .find(|m| m.effects.len() == 1)
            .map(|m| m.effects[0].name().to_string());
        if best.as_deref() == Some(effect) {
            ranked_first.push(name);
        }
        if d.found() == Some(effect) {
            let p: Vec<_> = d.ladder[2]
                .parameters
                .iter()
                .filter(|p| !p.nuisance)
                .collect();
            if p.iter()
                .zip(truth)
                .all(|(p, t)| t.is_nan() || (p.value - t).abs() <= p.ci95)
            {
                covered.push(name);
            }
        }
        lines.push(format!("{name}: best refit {best:?}; {}", d.verdict_text));
    }
    let report = lines.join("\n");
    eprintln!("{report}");
    assert!(
        ranked_first.len() >= MIN_RANKED_FIRST,
        "ranked first in {} of 10 ({ranked_first:?}):\n{report}",
        ranked_first.len()
    );
    assert!(
        covered.len() >= MIN_COVERED,
        "covered in {} ({covered:?}):\n{report}",
        covered.len()
    );

    let null = diagnose::diagnose(&campaign("null", dir.path()), &opts).unwrap();
    assert!(
        null.found_effects.is_empty() && null.found().is_none(),
        "{}",
        null.to_text()
    );

    let outside = diagnose::diagnose(&campaign("outside_leading_loss", dir.path()), &opts).unwrap();
    assert_eq!(
        outside.verdict,
        Verdict::Unexplained,
        "{}",
        outside.to_text()
    );
    assert!(
        outside
            .verdict_text
            .starts_with("unexplained: the residual lives in channel"),
        "{}",
        outside.verdict_text
    );
}
