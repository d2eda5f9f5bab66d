//! Criterion benchmark of `flutterlab diagnose` on a 40-run, 6 s imperfect campaign (issue
//! 21): the walkthrough's model (`campaigns/walkthrough/model.ron`), cases I–IV × 5 wind
//! speeds (0, 3, 5, 7, 9 m/s) × 2 corner releases (L1 and L4, 25 mm), 6 s at 200 Hz, hidden
//! wake shadowing, and a truth the model cannot fit exactly: structure a few % off (mass
//! +2 %, pitch frequency −1 %, damping ratios +40 % / −20 %), air density +3 %, laser bias and linear drift per laser and run. Synthesized once before timing.
//! One iteration is the whole diagnosis: load and process the 40 runs, calibrate the
//! nuisance, screen every candidate, refit the top 3 with leave-one-wind-speed-out, go on
//! up the ladder.
//!
//! Run: `cargo bench --bench diagnose` (the figure is quoted in docs/walkthrough.md).
//! `DIAGNOSE_BENCH_PRINT=1` prints the diagnosis once before timing.

use std::path::Path;
use std::time::Duration;

use campaign::diagnose::{DiagnoseOptions, diagnose};
use campaign::synth::{NoiseConfig, RunGroup, SynthOptions, SynthSpec, synth};
use criterion::{Criterion, criterion_group, criterion_main};
use measurements::ControlCase;
use plant::release::{Corner, Release};
use smartbridge::{DelayedLaw, LawInput};

fn imperfect_truth() -> Vec<String> {
    let mut s = plant::IdentifiedStructure {
        eccentricity: Some(plant::Eccentricity::TABLE_10_2),
        ..plant::IdentifiedStructure::table_10_2()
    };
    s.modal.mass_kg_per_m *= 1.02;
    s.modal.omega_a_rad_s *= 0.99;
    s.modal.zeta_h *= 1.4;
    s.modal.zeta_a *= 0.8;
    let st = ron::to_string(&plant::StructureConfig::Identified(s)).expect("RON");
    vec![
        format!("deck.structure={st}"),
        "deck.aero.air_density_kg_m3=1.339".into(),
        "effects=[WakeShadowing(strength: 0.4, reference_deg: 1.5)]".into(),
    ]
}

fn add_laser_bias_and_drift(manifest: &Path) {
    let c = measurements::LoadedCampaign::load(manifest).expect("manifest");
    for (i, r) in c.runs().iter().enumerate() {
        let path = c.data_path(r);
        let mut m = measurements::read(&path, &Default::default()).expect("CSV");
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
        measurements::write_rig_csv(&path, &m).expect("CSV");
    }
}

fn campaign(dir: &Path) -> std::path::PathBuf {
    let law = DelayedLaw {
        input: LawInput::Pitch,
        gain: 1.2,
        delay_s: 0.135,
    };
    let group = |corner| RunGroup {
        wind_mps: vec![0.0, 3.0, 5.0, 7.0, 9.0],
        control: vec![
            ControlCase::None,
            ControlCase::Leading(law),
            ControlCase::Trailing(law),
            ControlCase::Both(law),
        ],
        release: Release::Corner {
            corner,
            height_mm: 25.0,
        },
        release_jitter_mm: 2.0,
        repeats: 1,
    };
    let spec = SynthSpec {
        name: "bench40".into(),
        description: String::new(),
        scenario: Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/walkthrough/model.ron"),
        truth_set: imperfect_truth(),
        runs: vec![group(Corner::L1), group(Corner::L4)],
        duration_s: 6.0,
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
    add_laser_bias_and_drift(&out.manifest);
    out.manifest
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let manifest = campaign(dir.path());
    let opts = DiagnoseOptions::default();
    if std::env::var_os("DIAGNOSE_BENCH_PRINT").is_some() {
        let d = diagnose(&manifest, &opts).expect("diagnose");
        println!("{}", d.to_text());
    }
    let mut g = c.benchmark_group("diagnose");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(1));
    g.measurement_time(Duration::from_secs(1));
    g.bench_function("40 runs, 6 s each, imperfect, hidden wake shadowing", |b| {
        b.iter(|| {
            let d = diagnose(&manifest, &opts).expect("diagnose");
            assert_eq!(d.found(), Some("wake_shadowing"), "{}", d.to_text());
            d
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
