//! `diagnose` and `fit` on synthetic campaigns with hidden effects (`synth` with the truth's
//! `effects` set through `truth_set`, the manifest pointing at the baseline model
//! `campaigns/walkthrough/model.ron`): over several seeds, with every other continuous effect
//! of the library as a decoy, the hidden effect ranks first, its parameters come back within
//! 15 % and the held-out residual RMS is within 10 % of the injected noise RMS (from the
//! synth's `truth.ron`); a campaign without a hidden effect adds nothing; a campaign whose
//! hidden effect is not in the library (the example effect plugin's loss of leading-flap
//! effectiveness) is reported as unexplained. Runs are 4 s, 4 per campaign, ideal actuators.

use std::path::{Path, PathBuf};

use campaign::compare::CHANNELS;
use campaign::diagnose::{self, DiagnoseOptions, Diagnosis, Verdict};
use campaign::synth::{NoiseConfig, RunGroup, SynthOptions, SynthSpec, Truth, synth};
use measurements::{CaseInput, CaseLaw, ControlCase};
use plant::release::Release;

const LAW: CaseLaw = CaseLaw {
    input: CaseInput::Pitch,
    gain: 1.2,
    delay_s: 0.135,
};

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/walkthrough/model.ron")
}

/// A 4-run campaign (two wind speeds × two control cases) whose truth has `hidden` effects.
fn campaign(dir: &Path, hidden: &str, cases: [ControlCase; 2], seed: u64) -> (PathBuf, Truth) {
    let spec = SynthSpec {
        name: format!("hidden_{seed}"),
        description: String::new(),
        scenario: model(),
        truth_set: vec![format!("effects=[{hidden}]")],
        runs: vec![RunGroup {
            wind_mps: vec![6.0, 9.0],
            control: cases.to_vec(),
            release: Release::Edge {
                edge: plant::release::Edge::Upwind,
                height_mm: 25.0,
            },
            release_jitter_mm: 2.0,
            repeats: 1,
        }],
        duration_s: 4.0,
        noise: NoiseConfig::default(),
        imperfections: Default::default(),
        seed,
    };
    let out = synth(
        &spec,
        &dir.join("spec.ron"),
        &SynthOptions {
            out_dir: Some(dir.join("campaign")),
            progress: false,
        },
    )
    .unwrap();
    (out.manifest, out.truth)
}

/// Per used channel, the pooled held-out residual RMS of the diagnosis's best refit against
/// the pooled injected noise RMS: the largest |ratio − 1|.
fn worst_noise_mismatch(d: &Diagnosis, truth: &Truth) -> (String, f64) {
    let best = &d.refits[0];
    let mut worst = (String::new(), 0.0f64);
    for (k, name) in CHANNELS.iter().enumerate() {
        let (mut res, mut noise, mut n) = (0.0, 0.0, 0);
        for (run, t) in best.runs.iter().zip(&truth.runs) {
            assert_eq!(run.id, t.id);
            if let Some(c) = run.channels.iter().find(|c| c.name == *name) {
                res += c.heldout_rms.powi(2);
                noise += t.noise_rms[k].powi(2);
                n += 1;
            }
        }
        if n > 0 {
            let r = (res / noise).sqrt();
            if (r - 1.0).abs() > worst.1.abs() {
                worst = (name.to_string(), r - 1.0);
            }
        }
    }
    worst
}

/// Hidden `hidden` (whose non-zero parameters are `truth`, in `parameters()` order) over
/// seeds 1 and 2: ranks first, verdict names it, parameters within 15 %, held-out residual
/// within 10 % of the injected noise.
fn recovers(hidden: &str, name: &str, truth: &[f64], cases: [ControlCase; 2]) {
    for seed in [1, 2] {
        let dir = tempfile::tempdir().unwrap();
        let (manifest, t) = campaign(dir.path(), hidden, cases, seed);
        let d = diagnose::diagnose(&manifest, &DiagnoseOptions::default()).unwrap();
        let text = d.to_text();
        assert_eq!(d.found(), Some(name), "seed {seed}:\n{text}");
        let best = &d.refits[0];
        assert_eq!(best.effects[0].name(), name, "{text}");
        for (p, want) in best.parameters.iter().zip(truth) {
            assert!(
                (p.value - want).abs() <= 0.15 * want.abs(),
                "seed {seed}: {} = {} vs {want}\n{text}",
                p.name,
                p.value
            );
            assert!(p.identifiable, "{}: {text}", p.name);
        }
        let (ch, m) = worst_noise_mismatch(&d, &t);
        assert!(
            m.abs() <= 0.10,
            "seed {seed}: {ch} held-out residual {:+.1} % off the noise\n{text}",
            100.0 * m
        );
        // The baseline did not reach the ceiling; the ladder shows the fall.
        assert!(
            d.ladder[0].heldout_ratio > 1.1 * best.heldout_ratio,
            "{text}"
        );
        assert!(best.delta_bic < -10.0);
    }
}

#[test]
fn hidden_wake_shadowing_is_found_with_its_strength_and_angle() {
    recovers(
        "WakeShadowing(strength: 0.4, reference_deg: 1.5)",
        "wake_shadowing",
        &[0.4, 1.5],
        [ControlCase::None, ControlCase::Both(LAW)],
    );
}

#[test]
fn hidden_amplitude_dependent_damping_is_found() {
    recovers(
        "AmplitudeDamping(heave_coefficient: 8.0, pitch_coefficient: 8.0)",
        "amplitude_damping",
        &[8.0, 8.0],
        [ControlCase::None, ControlCase::Both(LAW)],
    );
}

#[test]
fn hidden_actuation_lag_is_found() {
    recovers(
        "ActuationLag(tau_s: 0.03)",
        "actuation_lag",
        &[0.03],
        [ControlCase::Leading(LAW), ControlCase::Trailing(LAW)],
    );
}

#[test]
fn hidden_drag_wire_stiffness_is_found() {
    recovers(
        "DragWireStiffness(k_n_per_m: 400.0)",
        "drag_wire_stiffness",
        &[400.0],
        [ControlCase::None, ControlCase::Both(LAW)],
    );
}

#[test]
fn a_campaign_without_a_hidden_effect_adds_nothing() {
    for seed in [3, 4] {
        let dir = tempfile::tempdir().unwrap();
        let (manifest, _) = campaign(
            dir.path(),
            "",
            [ControlCase::None, ControlCase::Both(LAW)],
            seed,
        );
        let d = diagnose::diagnose(&manifest, &DiagnoseOptions::default()).unwrap();
        assert_eq!(d.verdict, Verdict::NothingMissing, "{}", d.to_text());
        assert_eq!(d.verdict_text, diagnose::NOTHING_MISSING);
        assert_eq!(d.ladder.len(), 1);
        assert!(d.refits.is_empty());
        assert!(d.ladder[0].heldout_ratio < 1.05, "{}", d.to_text());
    }
}

/// The leading flaps lose 40 % of their aerodynamic effectiveness (the example plugin's
/// `leading_loss`): the library has no such term (wake shadowing acts on the trailing flaps
/// and only with the leading ones deflected), so the verdict is "unexplained".
#[test]
fn a_hidden_effect_outside_the_library_is_unexplained() {
    let lib = crate::it_effects::example_plugin().display().to_string();
    let hidden = format!("Plugin(library: \"{lib}\", params: [0.0, 0.4])");
    for seed in [5, 6] {
        let dir = tempfile::tempdir().unwrap();
        let (manifest, _) = campaign(
            dir.path(),
            &hidden,
            [ControlCase::Leading(LAW), ControlCase::Both(LAW)],
            seed,
        );
        let d = diagnose::diagnose(&manifest, &DiagnoseOptions::default()).unwrap();
        assert_eq!(d.verdict, Verdict::Unexplained, "{}", d.to_text());
        assert!(d.verdict_text.starts_with(diagnose::UNEXPLAINED));
        // What was tried is listed.
        assert!(
            d.verdict_text.contains("wake_shadowing"),
            "{}",
            d.verdict_text
        );
        assert!(!d.refits.is_empty());
    }
}

/// `fit` writes the extended scenario and a manifest pointing at it; `compare` on that
/// manifest shows the error fallen to the noise ceiling.
#[test]
fn fit_writes_a_scenario_whose_compare_reaches_the_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let (manifest, _) = campaign(
        dir.path(),
        "DragWireStiffness(k_n_per_m: 400.0)",
        [ControlCase::None, ControlCase::Both(LAW)],
        7,
    );
    let (out, d, ev) = diagnose::fit_campaign(
        &manifest,
        &["drag_wire_stiffness".to_string()],
        None,
        &DiagnoseOptions::default(),
    )
    .unwrap();
    assert_eq!(d.ladder.len(), 2);
    // Modal errors: the drag wire stiffens heave, so the baseline's heave mode is too low;
    // the fitted model's is right.
    // Measured: baseline −4.75 / −4.92 % at 6 m/s, fitted +0.03 / −0.35 %.
    let heave_at_6 = |m: &diagnose::ModelScore| -> Vec<f64> {
        m.operating_points
            .iter()
            .filter(|o| o.wind_mps == 6.0)
            .flat_map(|o| o.modes.iter().filter(|e| e.channel == "h"))
            .map(|e| e.freq_error_pct)
            .collect()
    };
    let (base, fitted) = (heave_at_6(&d.ladder[0]), heave_at_6(&d.ladder[1]));
    assert_eq!(base.len(), 2, "heave mode at 6 m/s in both cases");
    assert_eq!(fitted.len(), 2);
    for (b, f) in base.iter().zip(&fitted) {
        assert!(*b < -2.0, "baseline heave frequency error {b:+.2} %");
        assert!(
            f.abs() < 0.3 * b.abs(),
            "fitted {f:+.2} % vs baseline {b:+.2} %"
        );
    }
    assert!(d.ladder[1].max_freq_error_pct.is_some());
    // The ladder report: one self-contained page with plots, the JSON, the Rerun overlay.
    let rep = dir.path().join("report");
    diagnose::ladder::write_report(&d, &rep).unwrap();
    let html = std::fs::read_to_string(rep.join("ladder.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("+ drag_wire_stiffness"));
    assert!(!html.contains("http://") && !html.contains("https://"));
    let back: Diagnosis =
        serde_json::from_str(&std::fs::read_to_string(rep.join("diagnosis.json")).unwrap())
            .unwrap();
    assert_eq!(back.ladder.len(), 2);
    let rrd = dir.path().join("ladder.rrd");
    diagnose::ladder::write_rrd(&ev, &d.ladder, &rrd).unwrap();
    let summary = viewer::read_rrd_summary(&rrd).unwrap();
    let id = &ev.runs[0].id;
    for model in ["baseline", "drag_wire_stiffness"] {
        let path = format!("runs/{id}__{model}/model/h");
        assert!(
            summary.entities.contains_key(&path),
            "{path}: {:?}",
            summary.entities.keys()
        );
    }
    let text = std::fs::read_to_string(&out.scenario).unwrap();
    assert!(text.contains("DragWireStiffness"), "{text}");
    let s: scenarios::schema::Scenario = scenarios::load_validated(&out.scenario, &[]).unwrap();
    let k = match &s.effects[..] {
        [plant::effects::Effect::DragWireStiffness { k_n_per_m }] => *k_n_per_m,
        other => panic!("{other:?}"),
    };
    assert!((k - 400.0).abs() < 0.15 * 400.0, "{k}");
    let opts = campaign::compare::CompareOptions {
        eigen: false,
        ..Default::default()
    };
    let before = campaign::compare::compare(&manifest, &opts).unwrap();
    let after = campaign::compare::compare(&out.manifest, &opts).unwrap();
    let worst = |r: &campaign::compare::CompareReport| {
        r.runs
            .iter()
            .flat_map(|run| run.channels.iter())
            .filter(|c| c.has_signal)
            .map(|c| c.residual_rms / c.noise_rms)
            .fold(0.0, f64::max)
    };
    assert!(!before.at_ceiling_everywhere);
    assert!(worst(&before) > 3.0, "{}", worst(&before));
    assert!(after.at_ceiling_everywhere, "{}", after.to_text());
    assert!(worst(&after) < 1.1, "{}", worst(&after));
}
