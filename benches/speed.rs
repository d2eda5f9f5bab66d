//! Criterion benchmarks of the simulator's speed (figures in docs/performance.md):
//!
//! * `realtime/*`: the step loop of `scenarios/smartbridge_ch10.ron` (the `flutterlab bench`
//!   default) over 2 simulated seconds, (a) with the eight full DC-motor actuators (also with
//!   the tunnel's 1.8 % turbulence) and (b) with ideal actuators, then (b) with the exact
//!   integrator at the scenario's actuator rate and with the actuators at the control rate,
//!   over 20 s (`rig::bench::cases`); one iteration = one run (parts rebuilt outside
//!   the timing). The throughput is in base steps (1 ms): simulated s per wall s = steps/s ÷
//!   1000.
//! * `sweep/*`: a 16-point time-domain sweep (wind 6..9.75 m/s × 2 s, ideal actuators, every
//!   metric) on a rayon pool of 1 and of 2 threads.
//! * `flutter/*`: frequency-domain flutter solves (Theodorsen's method and the V–g eigenvalue
//!   analysis) of the same scenario.
//!
//! Run: `cargo bench --bench speed` (release profile); one group: `cargo bench --bench speed
//! -- realtime`.

use std::path::Path;
use std::time::Duration;

use campaign::sweep::{LoadedSweep, SweepOptions, run_sweep};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use rig::bench::{Prepared, cases};
use rig::flutter_analysis::{FlutterMethod, analyze};
use scenarios::schema::Scenario;

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/smartbridge_ch10.ron");
    scenarios::load_validated(&path, &[]).expect("the bundled scenario")
}

fn realtime(c: &mut Criterion) {
    let s = scenario();
    let mut g = c.benchmark_group("realtime");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(3));
    for case in cases() {
        // The exact cases run 20 s so that their one-off matrix exponential (≈ 0.35 ms) does
        // not dominate the figure.
        let duration_s = if case.exact { 20.0 } else { 2.0 };
        let p = Prepared::new(&case.scenario(&s, duration_s)).expect(case.name);
        g.throughput(Throughput::Elements((duration_s * 1000.0) as u64));
        g.bench_function(case.id, |b| {
            b.iter_batched(
                || p.parts().expect("parts"),
                |mut parts| p.run(&mut parts).expect("run"),
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

fn sweep(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/smartbridge_ch10.ron");
    let file = dir.path().join("bench_sweep.ron");
    std::fs::write(
        &file,
        format!(
            r#"(
    name: "bench_sweep",
    description: "16 wind speeds, 2 s, ideal actuators",
    base: "{}",
    set: ["run.duration_s=2.0", "actuators=Ideal"],
    points: Grid([Range(name: Some("wind_mps"), path: "wind.mean_speed.0.speed_mps",
        from: 6.0, to: 9.75, n: 16)]),
    time_domain: Some((metrics: [])),
)"#,
            base.display()
        ),
    )
    .expect("writing the sweep file");
    let sweep = LoadedSweep::load(&file).expect("the bench sweep");
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(sweep.points.len() as u64));
    let mut tables = Vec::new();
    for threads in [1, 2] {
        let opts = SweepOptions {
            threads: Some(threads),
            ..Default::default()
        };
        g.bench_function(format!("16 points x 2 s, {threads} thread(s)"), |b| {
            b.iter(|| run_sweep(&sweep, &opts).expect("sweep"))
        });
        tables.push(run_sweep(&sweep, &opts).expect("sweep"));
    }
    g.finish();
    assert_eq!(
        tables[0], tables[1],
        "the table depends on the thread count"
    );
}

fn flutter(c: &mut Criterion) {
    let s = scenario();
    let mut g = c.benchmark_group("flutter");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements(1));
    for (name, m) in [
        ("theodorsen", FlutterMethod::Theodorsen),
        ("eigen", FlutterMethod::Eigen),
    ] {
        g.bench_function(name, |b| b.iter(|| analyze(&s, m, &[]).expect("flutter")));
    }
    g.finish();
}

criterion_group!(benches, realtime, sweep, flutter);
criterion_main!(benches);
