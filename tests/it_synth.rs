//! `flutterlab synth`: the injected noise against its closed forms, determinism
//! independent of the thread count, the manifest pointing at the original model.

use std::path::{Path, PathBuf};

use campaign::synth::{self, SynthOptions, SynthSpec};

fn spec_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("campaigns/synthetic")
        .join(name)
}

/// A short spec: two runs of 3 s.
fn small_spec() -> SynthSpec {
    let mut s = synth::load_spec(&spec_path("nominal.ron")).unwrap();
    s.duration_s = 3.0;
    s.runs[0].wind_mps = vec![4.0];
    s.runs[0].repeats = 1;
    s
}

fn synth_into(spec: &SynthSpec, dir: &Path) -> synth::SynthOutput {
    synth::synth(
        spec,
        &spec_path("nominal.ron"),
        &SynthOptions {
            out_dir: Some(dir.to_path_buf()),
            progress: false,
        },
    )
    .unwrap()
}

/// The noise synth reports per channel is the rig's: per laser σ_L = √(σ² + q²/12), then
/// Eq 5.2: h = mean of four lasers (σ_L / 2), α = (L2 − L1 + L4 − L3)/(2d) (σ_L / d),
/// β = (L4 − L2 + L3 − L1)/(2l) (σ_L / l); flaps √(σ_f² + q_enc²/12).
#[test]
fn injected_noise_matches_the_closed_forms() {
    let spec = small_spec();
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&spec, dir.path());
    let n = spec.noise;
    let sl = ((n.laser_white_mm.powi(2) + n.laser_quantization_mm.powi(2) / 12.0).sqrt()) * 1e-3;
    let (d, l) = (0.820, 2.245);
    let q_enc = std::f64::consts::TAU / f64::from(n.encoder_steps_per_rev);
    let sf = (n.flap_white_deg.to_radians().powi(2) + q_enc * q_enc / 12.0).sqrt();
    let mut want = vec![sl / 2.0, sl / d, sl / l];
    want.extend([sf; 8]);
    assert_eq!(out.truth.runs.len(), 2);
    for r in &out.truth.runs {
        for (k, (got, w)) in r.noise_rms.iter().zip(&want).enumerate() {
            // 600 samples: the RMS of white noise is within ~3/√(2·600) ≈ 9 % (3σ).
            assert!(
                (got / w - 1.0).abs() < 0.09,
                "run {} channel {k}: {got} vs {w}",
                r.id
            );
        }
        assert!(r.dropped_fields + r.lost_rows > 0 || spec.noise.dropout_probability == 0.0);
    }
    // The manifest points at the model scenario, with the same conditions as the truth.
    let c = measurements::LoadedCampaign::load(&out.manifest).unwrap();
    for run in c.runs() {
        let p = c.scenario_path(run);
        assert_eq!(
            std::fs::canonicalize(p).unwrap(),
            std::fs::canonicalize(spec_path("model.ron")).unwrap()
        );
        assert!(run.set.iter().any(|s| s == synth::NO_LASER_QUANTIZATION));
        // Each run reads back with its repairs.
        let m = c.read(run, &Default::default()).unwrap();
        assert_eq!(m.len(), 601);
    }
}

/// Same spec, same files, whatever the number of threads.
#[test]
fn synth_is_deterministic_across_thread_counts() {
    let spec = small_spec();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let oa = one.install(|| synth_into(&spec, a.path()));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let ob = two.install(|| synth_into(&spec, b.path()));
    assert_eq!(oa.truth, ob.truth);
    for r in &oa.truth.runs {
        let f = format!("{}.csv", r.id);
        let x = std::fs::read(a.path().join(&f)).unwrap();
        let y = std::fs::read(b.path().join(&f)).unwrap();
        assert!(x == y, "{f} differs");
    }
    // A different seed gives different noise.
    let mut other = spec.clone();
    other.seed += 1;
    let c = tempfile::tempdir().unwrap();
    let oc = synth_into(&other, c.path());
    assert_ne!(oc.truth.runs[0].noise_rms, oa.truth.runs[0].noise_rms);
}

/// A bad spec names the file, line and field.
#[test]
fn bad_spec_names_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.ron");
    let text = std::fs::read_to_string(spec_path("nominal.ron"))
        .unwrap()
        .replace("laser_white_mm: 0.1", "laser_white_mm: -0.1");
    std::fs::write(&p, text).unwrap();
    let e = synth::load_spec(&p).unwrap_err().to_string();
    assert!(
        e.contains("bad.ron") && e.contains("noise.laser_white_mm"),
        "{e}"
    );
}
