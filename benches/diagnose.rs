//! Criterion benchmark of `flutterlab diagnose` on a 40-run campaign: the walkthrough's model
//! (`campaigns/walkthrough/model.ron`), cases I–IV × 5 wind speeds (5..9 m/s) × 2 repeats,
//! 4 s free decays at 200 Hz, hidden wake shadowing, synthesized once before timing. One
//! iteration is the whole diagnosis: load and process the 40 runs, screen every continuous
//! effect of the library, refit the top 3 with leave-one-wind-speed-out.
//!
//! Run: `cargo bench --bench diagnose` (the figure is quoted in docs/walkthrough.md).

use std::path::Path;
use std::time::Duration;

use campaign::diagnose::{DiagnoseOptions, diagnose};
use campaign::synth::{NoiseConfig, RunGroup, SynthOptions, SynthSpec, synth};
use criterion::{Criterion, criterion_group, criterion_main};
use measurements::{CaseInput, CaseLaw, ControlCase};
use plant::release::{Edge, Release};

fn campaign(dir: &Path) -> std::path::PathBuf {
    let law = CaseLaw {
        input: CaseInput::Pitch,
        gain: 1.2,
        delay_s: 0.135,
    };
    let spec = SynthSpec {
        name: "bench40".into(),
        description: String::new(),
        scenario: Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/walkthrough/model.ron"),
        truth_set: vec!["effects=[WakeShadowing(strength: 0.4, reference_deg: 1.5)]".into()],
        runs: vec![RunGroup {
            wind_mps: vec![5.0, 6.0, 7.0, 8.0, 9.0],
            control: vec![
                ControlCase::None,
                ControlCase::Leading(law),
                ControlCase::Trailing(law),
                ControlCase::Both(law),
            ],
            release: Release::Edge {
                edge: Edge::Upwind,
                height_mm: 25.0,
            },
            release_jitter_mm: 2.0,
            repeats: 2,
        }],
        duration_s: 4.0,
        noise: NoiseConfig::default(),
        imperfections: Default::default(),
        seed: 40,
    };
    let out = synth(
        &spec,
        &dir.join("spec.ron"),
        &SynthOptions {
            out_dir: Some(dir.join("campaign")),
            progress: false,
        },
    )
    .expect("synthesizing the 40-run campaign");
    assert_eq!(out.truth.runs.len(), 40);
    out.manifest
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let manifest = campaign(dir.path());
    let opts = DiagnoseOptions::default();
    let mut g = c.benchmark_group("diagnose");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(1));
    g.measurement_time(Duration::from_secs(1));
    g.bench_function("40 runs, 4 s each, hidden wake shadowing", |b| {
        b.iter(|| {
            let d = diagnose(&manifest, &opts).expect("diagnose");
            assert_eq!(d.found(), Some("wake_shadowing"));
            d
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
