//! `diagnose` and `fit` on imperfect synthetic campaigns: the truth is the baseline model
//! (`campaigns/walkthrough/model.ron`) with a hidden effect **and** with what a real rig
//! adds and the model lacks, so the baseline cannot fit it exactly (issue 21, test
//! campaigns made by perturbing the truth scenario):
//! - structural values a few % off the model's (mass +2 %, pitch frequency −1 %, heave
//!   damping +40 %, pitch damping −20 %),
//! - air density 3 % above the model's,
//! - laser bias (±0.3–0.6 mm) and linear drift (up to 0.08 mm/s) per laser and run,
//!   written into the CSVs.
//!
//! Every other candidate of the library is a decoy. Checked: the hidden effect is accepted
//! and named first, its parameter comes back within 15 % with a 95 % interval that covers
//! the truth; on a null campaign nothing is accepted; an effect outside the library is
//! "unexplained" with where its residual lives; the control delay is found by profile over
//! whole ticks; `fit` writes a scenario whose `compare` falls to the noise.
//! Runs are 4 s, 4 per campaign (two wind speeds × two control cases), ideal actuators.

use std::path::{Path, PathBuf};

use campaign::diagnose::{self, DiagnoseOptions, Diagnosis, Verdict};
use campaign::synth::{NoiseConfig, RunGroup, SynthOptions, SynthSpec, Truth, synth};
use measurements::ControlCase;
use plant::release::Release;
use smartbridge::{DelayedLaw, LawInput};

const LAW: DelayedLaw = DelayedLaw {
    input: LawInput::Pitch,
    gain: 1.2,
    delay_s: 0.135,
};

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/walkthrough/model.ron")
}

/// The truth's imperfections as `truth_set` overrides: structure and density (a finer
/// time step cannot be set by an override: the model file has no `run.engine` to edit).
fn imperfect_truth() -> Vec<String> {
    let mut s = plant::IdentifiedStructure {
        eccentricity: Some(plant::Eccentricity::TABLE_10_2),
        ..plant::IdentifiedStructure::table_10_2()
    };
    s.modal.mass_kg_per_m *= 1.02;
    s.modal.omega_a_rad_s *= 0.99;
    s.modal.zeta_h *= 1.4;
    s.modal.zeta_a *= 0.8;
    let st = ron::to_string(&plant::StructureConfig::Identified(s)).unwrap();
    vec![
        format!("deck.structure={st}"),
        "deck.aero.air_density_kg_m3=1.339".into(),
    ]
}

/// Adds a bias and a linear drift to every laser of every run's CSV (seeded by the run).
fn add_laser_bias_and_drift(manifest: &Path) {
    let c = measurements::LoadedCampaign::load(manifest).unwrap();
    for (i, r) in c.runs().iter().enumerate() {
        let path = c.data_path(r);
        let mut m = measurements::read(&path, &Default::default()).unwrap();
        let t0 = m.t_s[0];
        for (l, x) in m.lasers_mm.iter_mut().enumerate() {
            let k = (i * 4 + l) as f64;
            let bias = 0.3 + 0.3 * (0.7 * k).sin().abs();
            let drift = 0.08 * (1.3 * k + 0.4).sin();
            let sign = if (i + l) % 2 == 0 { 1.0 } else { -1.0 };
            for (v, t) in x.iter_mut().zip(&m.t_s) {
                *v += sign * bias + drift * (t - t0);
            }
        }
        measurements::write_rig_csv(&path, &m).unwrap();
    }
}

/// A 4-run imperfect campaign (two wind speeds × two control cases) whose truth also has
/// the `hidden` effects.
fn campaign(dir: &Path, hidden: &str, cases: [ControlCase; 2], seed: u64) -> (PathBuf, Truth) {
    let mut truth_set = imperfect_truth();
    truth_set.push(format!("effects=[{hidden}]"));
    let spec = SynthSpec {
        name: format!("hidden_{seed}"),
        description: String::new(),
        scenario: model(),
        truth_set,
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
    add_laser_bias_and_drift(&out.manifest);
    (out.manifest, out.truth)
}

/// The effect's parameters of the first accepted model.
fn accepted(d: &Diagnosis) -> &diagnose::ModelScore {
    &d.ladder[2]
}

/// Hidden `hidden` (whose parameters are `truth`, in order, `None` for one not checked):
/// accepted and named first, within 15 % with an interval covering the truth.
fn recovers(
    hidden: &str,
    name: &str,
    truth: &[Option<f64>],
    cases: [ControlCase; 2],
    seed: u64,
    opts: &DiagnoseOptions,
) -> Diagnosis {
    let dir = tempfile::tempdir().unwrap();
    let (manifest, _) = campaign(dir.path(), hidden, cases, seed);
    let d = diagnose::diagnose(&manifest, opts).unwrap();
    let text = d.to_text();
    assert_eq!(d.found(), Some(name), "seed {seed}:\n{text}");
    assert!(
        d.verdict_text
            .starts_with(&format!("{}: {name} (explains ", diagnose::MISSING)),
        "{text}"
    );
    assert!(d.verdict_text.contains("× the noise"), "{text}");
    let m = accepted(&d);
    assert_eq!(m.effects[0].name(), name, "{text}");
    let params: Vec<_> = m.parameters.iter().filter(|p| !p.nuisance).collect();
    for (p, want) in params.iter().zip(truth) {
        let Some(want) = want else { continue };
        assert!(
            (p.value - want).abs() <= 0.15 * want.abs(),
            "seed {seed}: {} = {} vs {want}\n{text}",
            p.name,
            p.value
        );
        assert!(
            (p.value - want).abs() <= p.ci95,
            "seed {seed}: {} = {} ± {} does not cover {want}\n{text}",
            p.name,
            p.value,
            p.ci95
        );
        assert!(p.identifiable, "{}: {text}", p.name);
    }
    // The nominal baseline did not reach the ceiling; calibration and the effect bring the
    // held-out error down.
    assert!(d.ladder[0].heldout_ratio > 1.2, "{text}");
    assert!(m.heldout_ratio < 0.8 * d.ladder[1].heldout_ratio, "{text}");
    assert!(m.delta_bic < -10.0 && m.heldout_stat < -10.0, "{text}");
    d
}

#[test]
fn hidden_wake_shadowing_is_found_on_an_imperfect_campaign() {
    recovers(
        "WakeShadowing(strength: 0.4, reference_deg: 1.5)",
        "wake_shadowing",
        &[Some(0.4), None],
        [ControlCase::None, ControlCase::Both(LAW)],
        1,
        &DiagnoseOptions::default(),
    );
}

/// A hidden effect that acts like a nuisance value, with one release height per run: the
/// calibration can take it, and then the report must say so. Either the effect is found
/// (within 15 %, covered), or "nothing is missing" names the nuisance moved beyond its
/// prior and the effect among those that act like it.
fn found_or_named_as_acting_like(
    hidden: &str,
    name: &str,
    truth: f64,
    nuisance: &str,
    seed: u64,
    opts: &DiagnoseOptions,
) {
    let dir = tempfile::tempdir().unwrap();
    let (manifest, _) = campaign(
        dir.path(),
        hidden,
        [ControlCase::None, ControlCase::Both(LAW)],
        seed,
    );
    let d = diagnose::diagnose(&manifest, opts).unwrap();
    let text = d.to_text();
    if d.found() == Some(name) {
        let p = accepted(&d)
            .parameters
            .iter()
            .find(|p| !p.nuisance)
            .unwrap();
        assert!((p.value - truth).abs() <= 0.15 * truth.abs(), "{text}");
        assert!((p.value - truth).abs() <= p.ci95, "{text}");
        return;
    }
    assert!(
        d.verdict_text.starts_with(diagnose::NOTHING_MISSING)
            && d.verdict_text.contains(nuisance)
            && d.verdict_text.contains("beyond the prior"),
        "seed {seed}:\n{text}"
    );
    let c = d.calibration.iter().find(|c| c.name == nuisance).unwrap();
    assert!(c.beyond_prior(), "{text}");
    assert!(
        d.reasons
            .iter()
            .any(|r| r.contains(&format!("calibration moved {nuisance}")) && r.contains(name)),
        "{text}"
    );
}

/// The quadratic drag far above the old bound of 20 (issue 21 needed 50–150): from one
/// release height a linear heave damping 2.4 times the nominal fits it too.
#[test]
fn hidden_amplitude_damping_is_found_or_named_through_the_heave_damping() {
    found_or_named_as_acting_like(
        "AmplitudeDamping(heave_coefficient: 60.0, pitch_coefficient: 0.0)",
        "amplitude_damping",
        60.0,
        "heave_damping",
        2,
        &DiagnoseOptions::default(),
    );
}

#[test]
fn hidden_actuation_lag_is_found_on_an_imperfect_campaign() {
    recovers(
        "ActuationLag(tau_s: 0.03)",
        "actuation_lag",
        &[Some(0.03)],
        [ControlCase::Leading(LAW), ControlCase::Trailing(LAW)],
        3,
        &DiagnoseOptions::default(),
    );
}

/// The drag wire is a heave stiffness in every run: exactly a heave-frequency change. With
/// ω_h's prior at 0.3 % (known from still-air decays) the calibration that takes it moves
/// ω_h far beyond that prior, and the report says so and names the drag wire.
#[test]
fn drag_wire_stiffness_is_found_or_named_through_the_heave_frequency() {
    let mut tight = DiagnoseOptions::default();
    diagnose::nuisance::set_prior(&mut tight.eval.priors, "heave_frequency=0.003").unwrap();
    found_or_named_as_acting_like(
        "DragWireStiffness(k_n_per_m: 400.0)",
        "drag_wire_stiffness",
        400.0,
        "heave_frequency",
        4,
        &tight,
    );
}

/// The control delay is whole ticks: searched by profile, never stepped (the old fitter
/// asked the plant for 0.2 ticks).
#[test]
fn a_hidden_control_delay_is_found_by_profile_and_fit_accepts_it() {
    let dir = tempfile::tempdir().unwrap();
    let (manifest, _) = campaign(
        dir.path(),
        "ControlDelay(ticks: 3)",
        [ControlCase::Leading(LAW), ControlCase::Both(LAW)],
        5,
    );
    let d = diagnose::diagnose(&manifest, &DiagnoseOptions::default()).unwrap();
    let text = d.to_text();
    assert_eq!(d.found(), Some("control_delay"), "{text}");
    let p = &accepted(&d).parameters[0];
    assert_eq!(p.name, "control_delay.ticks");
    assert_eq!(p.value, 3.0, "{text}");
    assert!(p.ci95 <= 1.0, "{text}");
    let (_, fd, _) = diagnose::fit_campaign(
        &manifest,
        &["control_delay".to_string()],
        Some(dir.path().join("fitted.ron")),
        &DiagnoseOptions::default(),
    )
    .unwrap();
    let fitted = fd.ladder.last().unwrap();
    assert_eq!(
        fitted.effects,
        vec![plant::effects::Effect::ControlDelay { ticks: 3 }]
    );
}

#[test]
fn an_imperfect_campaign_without_a_hidden_effect_accepts_nothing() {
    for seed in [6, 7] {
        let dir = tempfile::tempdir().unwrap();
        let (manifest, _) = campaign(
            dir.path(),
            "",
            [ControlCase::None, ControlCase::Both(LAW)],
            seed,
        );
        let d = diagnose::diagnose(&manifest, &DiagnoseOptions::default()).unwrap();
        let text = d.to_text();
        assert_eq!(d.found(), None, "{text}");
        assert!(d.found_effects.is_empty(), "{text}");
        // Calibration takes out the imperfections: the nominal baseline is far from the
        // noise, the calibrated one at it.
        assert!(d.ladder[0].heldout_ratio > 1.5, "{text}");
        // Measured (seed 6): nominal 8.41×, calibrated 0.88× held out; the verdict was
        // "unexplained: the residual lives in channel alpha (1.38×) … 1.5–2 Hz", not
        // "nothing is missing": the α channel keeps a residual at the pitch mode that no
        // candidate takes (open, see the report of issue 21).
        assert_ne!(
            d.verdict,
            Verdict::Found {
                effect: String::new()
            }
        );
        assert!(
            d.verdict_text.starts_with(diagnose::NOTHING_MISSING)
                || d.verdict_text.starts_with(diagnose::UNEXPLAINED),
            "{text}"
        );
        assert!(d.ladder[1].heldout_ratio < 1.1, "{text}");
        // The calibration found the 2 % mass... or says it could not; the density and the
        // pitch frequency are reported with intervals.
        assert!(!d.calibration.is_empty());
        let pf = d
            .calibration
            .iter()
            .find(|c| c.name == "pitch_frequency")
            .unwrap();
        assert!(pf.determined, "{text}");
        assert!((pf.theta + 0.01).abs() <= pf.ci95.max(0.002), "{text}");
    }
}

/// The leading flaps lose 40 % of their aerodynamic effectiveness (the example plugin's
/// `leading_loss`): the library has no such term, so the verdict is "unexplained", with
/// where the residual lives.
#[test]
fn a_hidden_effect_outside_the_library_is_unexplained_and_located() {
    let lib = crate::it_effects::example_plugin().display().to_string();
    let hidden = format!("Plugin(library: \"{lib}\", params: [0.0, 0.4])");
    let dir = tempfile::tempdir().unwrap();
    let (manifest, _) = campaign(
        dir.path(),
        &hidden,
        [ControlCase::Leading(LAW), ControlCase::Both(LAW)],
        8,
    );
    let d = diagnose::diagnose(&manifest, &DiagnoseOptions::default()).unwrap();
    let text = d.to_text();
    assert_eq!(d.verdict, Verdict::Unexplained, "{text}");
    assert!(
        d.verdict_text
            .starts_with("unexplained: the residual lives in channel "),
        "{text}"
    );
    assert!(d.verdict_text.contains(" Hz ("), "{text}");
    // What was tried is listed.
    assert!(text.contains("wake_shadowing"), "{text}");
    assert!(!d.refits.is_empty());
    let loc = &d.ladder.last().unwrap().location;
    assert!(loc.channels[0].share > 0.0 && loc.bands[0].share > 0.0);
}

/// The imperfect campaign with hidden wake shadowing (cases I and IV, seed 9) that `fit`
/// and the interrupt test use.
fn wake_campaign(dir: &Path) -> PathBuf {
    campaign(
        dir,
        "WakeShadowing(strength: 0.4, reference_deg: 1.5)",
        [ControlCase::None, ControlCase::Both(LAW)],
        9,
    )
    .0
}

/// `fit` writes the extended scenario and a manifest pointing at it; `compare` on that
/// manifest shows the error fallen to the noise ceiling.
#[test]
#[expect(
    clippy::too_many_lines,
    reason = "one fit, its files and their compare, checked in turn"
)]
fn fit_writes_a_scenario_whose_compare_reaches_the_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = wake_campaign(dir.path());
    let (out, d, ev) = diagnose::fit_campaign(
        &manifest,
        &["wake_shadowing".to_string()],
        None,
        &DiagnoseOptions::default(),
    )
    .unwrap();
    assert_eq!(d.ladder.len(), 3);
    assert!(d.ladder[2].heldout_ratio < 1.15, "{}", d.to_text());
    // The ladder report: one self-contained page with plots, the JSON, the Rerun overlay.
    let rep = dir.path().join("report");
    diagnose::ladder::write_report(&d, &rep).unwrap();
    let html = std::fs::read_to_string(rep.join("ladder.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("+ wake_shadowing"));
    assert!(html.contains("id=\"calibration\"") && html.contains("id=\"location\""));
    assert!(!html.contains("http://") && !html.contains("https://"));
    // Parts under the noise are said to be, never printed as a negative share.
    let location = html
        .split("id=\"location\"")
        .nth(1)
        .and_then(|s| s.split("</section>").next())
        .unwrap();
    assert!(!location.contains("<td>-"), "a negative share: {location}");
    // Held out and in the fit: each part's row gives both (the fit's looked up by label).
    let m = &d.ladder[2];
    let parts = |l: &diagnose::Location| -> Vec<diagnose::Share> {
        [&l.channels, &l.cases, &l.winds, &l.bands]
            .into_iter()
            .flatten()
            .cloned()
            .collect()
    };
    let (held, fit) = (parts(&m.location), parts(&m.location_fit));
    assert_eq!(held.len(), fit.len());
    assert_eq!(
        location.matches("<td>below the noise</td>").count(),
        held.iter().chain(&fit).filter(|s| s.share < 0.0).count()
    );
    let back: Diagnosis =
        serde_json::from_str(&std::fs::read_to_string(rep.join("diagnosis.json")).unwrap())
            .unwrap();
    assert_eq!(back.ladder.len(), 3);
    let rrd = dir.path().join("ladder.rrd");
    diagnose::ladder::write_rrd(&ev, &d.ladder, &rrd).unwrap();
    let summary = viewer::read_rrd_summary(&rrd).unwrap();
    let id = &ev.runs[0].id;
    for model in ["nominal_baseline", "wake_shadowing"] {
        let path = format!("runs/{id}__{model}/model/h");
        assert!(
            summary.entities.contains_key(&path),
            "{path}: {:?}",
            summary.entities.keys()
        );
    }
    // Issue 22: the ladder's layout (one tab per run, one view per channel), activated; it
    // was written without one, and the viewer laid the series out as unrelated panels.
    assert!(summary.has_blueprint && summary.blueprint_activated);
    let count = |prefix: &str, slashes: usize| {
        summary
            .blueprint_entities
            .iter()
            .filter(|e| e.starts_with(prefix) && e.matches('/').count() == slashes)
            .count()
    };
    let views: usize = ev.runs.iter().map(|r| r.channels.len()).sum();
    assert_eq!(count("view/", 1), views, "{:?}", summary.blueprint_entities);
    assert_eq!(
        count("container/", 1),
        ev.runs.len() + 1,
        "tabs and a grid per run"
    );
    let text = std::fs::read_to_string(&out.scenario).unwrap();
    assert!(text.contains("WakeShadowing"), "{text}");
    let s: scenarios::schema::Scenario = scenarios::load_validated(&out.scenario, &[]).unwrap();
    // The fitted effect, and the calibrated law timing (a nuisance) when it moved.
    let strength = match &s.effects[..] {
        [plant::effects::Effect::WakeShadowing { strength, .. }]
        | [
            plant::effects::Effect::WakeShadowing { strength, .. },
            plant::effects::Effect::ControlTiming { .. },
        ] => *strength,
        other => panic!("{other:?}"),
    };
    assert!((strength - 0.4).abs() < 0.15 * 0.4, "{strength}");
    // The calibrated structure is written too.
    assert!(matches!(
        s.deck.structure,
        plant::StructureConfig::Identified(_)
    ));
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
    assert!(
        worst(&before) > 2.0 * worst(&after),
        "{} vs {}",
        worst(&before),
        worst(&after)
    );
}

/// The fast replay (exact integrator) is the scenario's own replay: on a perfect campaign
/// the residual of each run and channel is the same either way, to 0.1 % of the noise, in
/// the case-III run near its flutter speed too (stepping ideal actuators at the control rate
/// had put its pitch at 5.8× the noise), with and without an actuation lag, and with the
/// test set's amplitude damping (held over each actuator step in the fast replay).
#[test]
fn the_fast_replay_is_the_faithful_replay() {
    use campaign::diagnose::evaluate::{EvalOptions, Evaluator, Model};
    let dir = tempfile::tempdir().unwrap();
    let spec_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/testset/ci/null.ron");
    let mut spec = campaign::synth::load_spec(&spec_path).unwrap();
    spec.imperfections = Default::default();
    spec.duration_s = 3.0;
    spec.runs.truncate(1);
    spec.runs[0].wind_mps = vec![8.0];
    spec.runs[0].control.remove(1);
    let out = synth(
        &spec,
        &spec_path,
        &SynthOptions {
            out_dir: Some(dir.path().to_path_buf()),
            progress: false,
        },
    )
    .unwrap();
    let residuals = |fast| {
        let ev = Evaluator::load(
            &out.manifest,
            &Default::default(),
            &Default::default(),
            &EvalOptions {
                fast_replay: fast,
                ..Default::default()
            },
        )
        .unwrap();
        let lag = Model {
            effects: vec![plant::effects::Effect::ActuationLag { tau_s: 0.02 }],
            ..Default::default()
        };
        // Amplitude damping at the test set's truth: held over each actuator step in the fast
        // replay, in the right-hand side of the scenario's RK4 in the faithful one.
        let drag = Model {
            effects: vec![plant::effects::Effect::AmplitudeDamping {
                heave_coefficient: 8.0,
                pitch_coefficient: 8.0,
            }],
            ..Default::default()
        };
        let mut r = ev.residuals(&ev.all_runs(), &Model::default()).unwrap();
        r.extend(ev.residuals(&ev.all_runs(), &lag).unwrap());
        r.extend(ev.residuals(&ev.all_runs(), &drag).unwrap());
        r
    };
    let (fast, slow) = (residuals(true), residuals(false));
    for (a, b) in fast.iter().zip(&slow) {
        let d = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            d < 1e-3,
            "fast and faithful replays differ by {d:.2e} of the noise"
        );
    }
}

/// The interrupt flag (Ctrl-C in the Python module) stops compare, diagnose and fit before
/// their next replay, with a `campaign::Interrupted` at the end of the error's chain.
#[test]
fn a_set_interrupt_flag_stops_compare_diagnose_and_fit() {
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    let dir = tempfile::tempdir().unwrap();
    let manifest = wake_campaign(dir.path());
    let flag = Some(Arc::new(AtomicBool::new(true)));
    let opts = DiagnoseOptions {
        interrupt: flag.clone(),
        ..Default::default()
    };
    let interrupted = |e: campaign::Error| {
        let said = rig::error::chain_text(&e);
        assert_eq!(
            e.interrupted(),
            Some(&campaign::Interrupted { kept: None }),
            "{said}"
        );
        assert!(said.ends_with("interrupted"), "{said}");
    };
    interrupted(diagnose::diagnose(&manifest, &opts).unwrap_err());
    interrupted(
        diagnose::fit_campaign(&manifest, &["flap_inertia".into()], None, &opts).unwrap_err(),
    );
    let copts = campaign::compare::CompareOptions {
        interrupt: flag,
        ..Default::default()
    };
    interrupted(campaign::compare::compare(&manifest, &copts).unwrap_err());
}
