//! `flutterlab compare`: a synthetic campaign replayed through its own model reaches the
//! noise ceiling on every channel; a known model error (heave damping) is reported in the
//! heave channel only; damaged data give a located error.

use std::path::{Path, PathBuf};

use campaign::compare::{self, CompareOptions, CompareReport};
use campaign::synth::{self, SynthOptions, SynthSpec};

fn spec_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("campaigns/synthetic")
        .join(name)
}

fn synth_into(spec: &SynthSpec, name: &str, dir: &Path) -> synth::SynthOutput {
    synth::synth(
        spec,
        &spec_path(name),
        &SynthOptions {
            out_dir: Some(dir.to_path_buf()),
            progress: false,
        },
    )
    .unwrap()
}

fn channel<'a>(r: &'a CompareReport, run: usize, name: &str) -> &'a compare::ChannelComparison {
    r.runs[run]
        .channels
        .iter()
        .find(|c| c.name == name)
        .unwrap()
}

/// Synth, then compare with the same model: every channel's residual RMS is within 5 % of
/// the noise synth injected into it (flaps included: the leading-edge law moves the
/// leading flaps, the fixed ones carry the encoder and angle noise only).
#[test]
fn same_model_reaches_the_noise_ceiling() {
    let mut spec = synth::load_spec(&spec_path("nominal.ron")).unwrap();
    spec.duration_s = 4.0;
    spec.runs[0].wind_mps = vec![0.0, 6.0];
    spec.runs[0].repeats = 1;
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&spec, "nominal.ron", dir.path());
    let report = compare::compare(&out.manifest, &CompareOptions::default()).unwrap();
    assert_eq!(report.runs.len(), out.truth.runs.len());
    for (r, t) in report.runs.iter().zip(&out.truth.runs) {
        assert_eq!(r.id, t.id);
        for (c, injected) in r.channels.iter().zip(&t.noise_rms) {
            let ratio = c.residual_rms / injected;
            assert!(
                (ratio - 1.0).abs() < 0.05,
                "run {} {}: residual {} vs injected {}",
                r.id,
                c.name,
                c.residual_rms,
                injected
            );
            assert!(!c.flagged, "run {} {}: {:?}", r.id, c.name, c.reasons);
        }
    }
    assert!(report.at_ceiling_everywhere);
    assert_eq!(report.findings.len(), 1);
    assert!(
        report.findings[0]
            .sentence
            .contains("reaches the noise ceiling on every channel")
    );
    // The report round-trips through JSON (what G renders).
    let json = serde_json::to_string(&report).unwrap();
    let back: CompareReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back.runs.len(), report.runs.len());
}

/// The truth has 5× the model's heave damping: heave is flagged (fit below its ceiling),
/// the first finding names heave; pitch and the flaps are flagged nowhere.
#[test]
fn wrong_heave_damping_is_found_in_heave_only() {
    let mut spec = synth::load_spec(&spec_path("heave_damping.ron")).unwrap();
    spec.duration_s = 4.0;
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&spec, "heave_damping.ron", dir.path());
    let report = compare::compare(&out.manifest, &CompareOptions::default()).unwrap();
    assert!(!report.at_ceiling_everywhere);
    let mut h_flagged = 0;
    for (i, run) in report.runs.iter().enumerate() {
        let h = channel(&report, i, "h");
        if h.flagged {
            h_flagged += 1;
            assert!(
                h.fit_pct < h.ceiling_pct - 1.0,
                "{} vs {}",
                h.fit_pct,
                h.ceiling_pct
            );
        }
        for c in run.channels.iter().filter(|c| c.name != "h") {
            // In still air nothing couples heave into the other channels (no eccentricity):
            // they must be clean. With wind, the aerodynamic coupling carries the heave error
            // into pitch; that is allowed only as a finding attributed to heave (below).
            if run.wind_mps == 0.0 {
                assert!(
                    !c.flagged,
                    "run {} {} flagged: {:?}",
                    run.id, c.name, c.reasons
                );
            }
        }
    }
    assert_eq!(h_flagged, report.runs.len(), "heave flagged in every run");
    let first = &report.findings[0];
    assert_eq!(first.channel.as_deref(), Some("h"));
    assert!(first.sentence.starts_with("heave"), "{}", first.sentence);
    assert!(!first.evidence.is_empty());
    // Issue 22: consequences are grouped under their cause, not findings of their own: the
    // pitch residual the heave error drives peaks at the same frequency, within the
    // resolution of a 4 s record (0.5 Hz), so it is listed as following heave.
    let alpha_flagged = report
        .runs
        .iter()
        .any(|r| r.channels.iter().any(|c| c.name == "alpha" && c.flagged));
    assert_eq!(report.findings.len(), 1, "{:#?}", report.findings);
    assert_eq!(
        first.following.contains(&"alpha".to_string()),
        alpha_flagged
    );
    if alpha_flagged {
        assert!(
            first
                .evidence
                .iter()
                .any(|e| e.contains("carried over from heave")),
            "{:?}",
            first.evidence
        );
    }
    // The residual peak is a frequency with its resolution and the mode it sits at, not the
    // first Welch bin (1.56 Hz).
    assert!(
        first.sentence.contains(" Hz (resolution 0.5") && first.sentence.contains(", at the heave"),
        "{}",
        first.sentence
    );
    assert!(!first.sentence.contains("1.56 Hz"), "{}", first.sentence);
}

/// Issue 22 (item 1): one noise estimate and one residual definition. On the bundled example
/// campaign every channel's fit is at most its ceiling, the ×noise ratio is at least 1, and
/// "at the noise ceiling everywhere" is exactly "every channel with signal within 10 % of
/// its noise" by `campaign::residual`.
#[test]
fn compare_uses_the_shared_residual_definition() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/example/campaign.ron");
    let report = compare::compare(&manifest, &CompareOptions::default()).unwrap();
    let mut all = true;
    for r in &report.runs {
        for c in &r.channels {
            assert!(
                c.fit_pct <= c.ceiling_pct + 1e-9,
                "{} {}: {} > {}",
                r.id,
                c.name,
                c.fit_pct,
                c.ceiling_pct
            );
            assert!(c.residual_rms >= c.noise_rms, "{} {}", r.id, c.name);
            let ratio = c.residual_rms / c.noise_rms;
            let at = !c.has_signal || campaign::residual::at_noise_ceiling(ratio);
            assert_eq!(at, !c.flagged || !c.has_signal, "{} {}", r.id, c.name);
            all &= at;
        }
    }
    assert_eq!(report.at_ceiling_everywhere, all);
}

/// Issue 22 (item 1): compare and diagnose agree on "at the noise ceiling or not" on every
/// bundled and synthetic campaign: both take the nominal model's residual and noise from
/// `campaign::residual`, and where compare finds the nominal model at the ceiling diagnose
/// says "nothing is missing". (Where it is not, diagnose may still reach the noise after
/// calibrating the rig's nuisance values: compare tests the nominal model only.)
#[test]
fn compare_and_diagnose_agree_on_the_noise_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let mut manifests =
        vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/example/campaign.ron")];
    for name in ["nominal.ron", "heave_damping.ron"] {
        let mut spec = synth::load_spec(&spec_path(name)).unwrap();
        spec.duration_s = 4.0;
        let d = dir.path().join(name);
        manifests.push(synth_into(&spec, name, &d).manifest);
    }
    let mut seen = [false; 2];
    for m in manifests {
        let c = compare::compare(&m, &CompareOptions::default()).unwrap();
        let d = campaign::diagnose::diagnose(&m, &Default::default()).unwrap();
        assert_eq!(
            c.at_ceiling_everywhere,
            d.nominal_at_ceiling,
            "{}: compare {} vs diagnose {}",
            m.display(),
            c.at_ceiling_everywhere,
            d.verdict_text
        );
        if c.at_ceiling_everywhere {
            assert!(
                d.verdict_text
                    .starts_with(campaign::diagnose::NOTHING_MISSING),
                "{}: {}",
                m.display(),
                d.verdict_text
            );
        }
        seen[c.at_ceiling_everywhere as usize] = true;
    }
    assert_eq!(seen, [true, true], "both verdicts are exercised");
}

/// A long run of missing values in a data file: an error naming the file and the line, no
/// panic.
#[test]
fn damaged_data_give_a_located_error() {
    let mut spec = synth::load_spec(&spec_path("nominal.ron")).unwrap();
    spec.duration_s = 2.0;
    spec.runs[0].wind_mps = vec![0.0];
    spec.runs[0].control.truncate(1);
    spec.runs[0].repeats = 1;
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&spec, "nominal.ron", dir.path());
    let csv = dir.path().join(format!("{}.csv", out.truth.runs[0].id));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // 30 missing L2 readings from line 50 on: longer than the reader repairs (10).
    for line in lines.iter_mut().skip(49).take(30) {
        let mut f: Vec<String> = line.split(',').map(String::from).collect();
        f[2] = String::new();
        *line = f.join(",");
    }
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let e = compare::compare(&out.manifest, &CompareOptions::default()).unwrap_err();
    let msg = rig::error::chain_text(&e);
    let name = csv.file_name().unwrap().to_string_lossy().to_string();
    assert!(msg.contains(&name) && msg.contains("50"), "{msg}");
    // A missing data file: named too.
    std::fs::remove_file(&csv).unwrap();
    let msg = rig::error::chain_text(
        &compare::compare(&out.manifest, &CompareOptions::default()).unwrap_err(),
    );
    assert!(msg.contains(&name), "{msg}");
}

/// A campaign across the flutter speed, compared with its own model: the modes identified
/// from 4 s records (ERA: too short for the envelope) match the model's eigenvalues, and the
/// flutter speed seen in the data (damping crossing zero between operating points, or a
/// safety trip) is the predicted one within 5 %.
#[test]
fn flutter_seen_in_the_data_matches_the_prediction() {
    let mut spec = synth::load_spec(&spec_path("nominal.ron")).unwrap();
    spec.duration_s = 4.0;
    spec.runs[0].wind_mps = vec![8.0, 9.0, 10.0, 10.5, 11.0];
    spec.runs[0].control = vec![measurements::ControlCase::None];
    spec.runs[0].repeats = 1;
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&spec, "nominal.ron", dir.path());
    let report = compare::compare(&out.manifest, &CompareOptions::default()).unwrap();
    let fl = &report.flutter[0];
    let predicted = fl.predicted_mps.expect("the model flutters below 40 m/s");
    assert!((9.0..11.0).contains(&predicted), "{fl:?}");
    let seen = fl
        .seen_mps
        .unwrap_or_else(|| panic!("flutter not seen: {fl:?}"));
    assert!(
        (seen / predicted - 1.0).abs() < 0.05,
        "seen {seen:.2} m/s ({}) vs predicted {predicted:.2} m/s",
        fl.seen_basis
    );
    for o in report.operating_points.iter().filter(|o| o.wind_mps < 9.5) {
        // The edge release excites heave and pitch; the lightly damped pitch branch is what
        // the channels show over 4 s (heave, ζ > 0.09 here, and roll may be not found).
        for m in &o.modes {
            let Some(d) = m.data else {
                assert_ne!(m.mode, "pitch", "{}: pitch not found", o.label);
                continue;
            };
            assert!(
                (d.freq_hz / m.model.freq_hz - 1.0).abs() < 0.02,
                "{} {}: data {:.3} Hz vs model {:.3} Hz ({})",
                o.label,
                m.mode,
                d.freq_hz,
                m.model.freq_hz,
                m.method
            );
        }
    }
}
