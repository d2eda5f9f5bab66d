//! Speed invariants of the full SmartBridge (docs/performance.md): the engine's step loop does
//! not allocate, and a recorded run's peak heap does not grow with its duration (the MCAP
//! recorder streams its frames to the file).
//!
//! Allocations are counted per thread (a thread-local switch in a counting global allocator),
//! so the other tests of this binary running in parallel do not disturb the counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use recorder::{Recorder, RecorderOptions, RunInfo};
use rig::bench::Prepared;
use rig::{DeckPlant, RigParts};
use scenarios::schema::Scenario;
use sim_core::system::{Flow, Observer, View};

struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
    static LIVE: Cell<i64> = const { Cell::new(0) };
    static PEAK: Cell<i64> = const { Cell::new(0) };
}

fn account(bytes: i64, new_block: bool) {
    let _ = ON.try_with(|on| {
        if on.get() {
            if new_block {
                COUNT.with(|c| c.set(c.get() + 1));
            }
            LIVE.with(|l| {
                let v = l.get() + bytes;
                l.set(v);
                PEAK.with(|p| p.set(p.get().max(v)));
            });
        }
    });
}

#[expect(
    unsafe_code,
    reason = "a counting global allocator for this test (GlobalAlloc is an unsafe trait)"
)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        account(l.size() as i64, true);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        account(-(l.size() as i64), false);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        account(new_size as i64 - l.size() as i64, true);
        unsafe { System.realloc(p, l, new_size) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// (allocations, peak live bytes) of `f` on this thread.
fn measure<T>(f: impl FnOnce() -> T) -> (u64, i64, T) {
    COUNT.with(|c| c.set(0));
    LIVE.with(|l| l.set(0));
    PEAK.with(|p| p.set(0));
    ON.with(|o| o.set(true));
    let out = f();
    ON.with(|o| o.set(false));
    (COUNT.with(Cell::get), PEAK.with(Cell::get), out)
}

/// Table 14.3's full SmartBridge: eight DC-motor actuators under the synchronized heave law,
/// with the tunnel's turbulence, 30 mm release at 9.7 m/s.
fn full_smartbridge(duration_s: f64) -> Scenario {
    table14_3_all(&[
        "wind.turbulence=Some((seed: 3))".to_string(),
        format!("run.duration_s={duration_s}"),
    ])
}

/// `table14_3_all.ron` with the overrides `set`.
fn table14_3_all(set: &[String]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/table14_3_all.ron");
    let ov: Vec<scenarios::Override> = set
        .iter()
        .map(|o| scenarios::Override::parse(o).unwrap())
        .collect();
    let s: Scenario = scenarios::load_validated(&path, &ov).unwrap();
    assert!(matches!(
        s.actuators,
        scenarios::schema::ActuatorsConfig::SmartBridgeFull
    ));
    s
}

/// Allocations of the step loop of `s`.
fn step_loop_allocations(s: &Scenario) -> u64 {
    let p = Prepared::new(s).unwrap();
    let mut parts = p.parts().unwrap();
    let (n, _, summary) = measure(|| p.run(&mut parts).unwrap());
    assert!(summary.steps > 0);
    n
}

#[test]
fn full_smartbridge_step_loop_does_not_allocate() {
    let short = step_loop_allocations(&full_smartbridge(0.05));
    let long = step_loop_allocations(&full_smartbridge(2.0));
    assert_eq!(
        short, long,
        "allocations: {short} for 50 steps, {long} for 2000 steps"
    );
    assert!(short < 20, "{short} set-up allocations");
}

/// The exact integrator allocates its matrices once (the held wind is steady): the same count
/// for 50 and 2000 steps, with the flap input changing at every step.
#[test]
fn exact_integrator_step_loop_does_not_allocate() {
    let exact = |duration_s: f64| {
        table14_3_all(&[format!(
            "run=(duration_s: {duration_s}, engine: (base_step_s: 0.001, sensor_period_s: \
             0.005, control_period_s: 0.005, actuator_period_s: 0.001, record_period_s: 0.005, \
             integrator: LinearExact))"
        )])
    };
    let short = step_loop_allocations(&exact(0.05));
    let long = step_loop_allocations(&exact(2.0));
    assert_eq!(
        short, long,
        "allocations: {short} for 50 steps, {long} for 2000 steps"
    );
    assert!(short < 100, "{short} set-up allocations");
}

/// Writes every frame to an MCAP recording (what `flutterlab run` records).
struct Record(Recorder);
impl Observer<DeckPlant, RigParts> for Record {
    fn on_tick(&mut self, view: &View<'_, DeckPlant, RigParts>) -> Flow {
        self.0.write_frame(&rig::run::frame(view)).unwrap();
        Flow::Continue
    }
}

#[test]
fn recorded_run_peak_heap_is_flat_in_duration() {
    let dir = tempfile::tempdir().unwrap();
    let peak = |duration_s: f64| {
        let s = full_smartbridge(duration_s);
        let p = Prepared::new(&s).unwrap();
        let mut parts = p.parts().unwrap();
        let path = dir.path().join(format!("{duration_s}.mcap"));
        let info = RunInfo {
            scenario_name: s.name.clone(),
            scenario_format: "ron".into(),
            scenario_text: String::new(),
            step_ns: 1_000_000,
        };
        let (_, peak, ()) = measure(|| {
            let mut rec =
                Record(Recorder::create(&path, &info, &RecorderOptions::default()).unwrap());
            let summary = p.run_observed(&mut parts, &mut [&mut rec]).unwrap();
            assert!(summary.steps > 0);
            rec.0.finish().unwrap();
        });
        let bytes = std::fs::metadata(&path).unwrap().len();
        (peak, bytes)
    };
    let (p2, f2) = peak(2.0);
    let (p20, f20) = peak(20.0);
    println!("peak heap: {p2} B for 2 s ({f2} B file), {p20} B for 20 s ({f20} B file)");
    assert!(f20 > 5 * f2, "the recording holds the longer run");
    // ten times the frames, at most 25 % more heap (the MCAP chunk index grows by a few
    // bytes per chunk)
    assert!(
        (p20 as f64) < 1.25 * p2 as f64,
        "peak heap {p2} B for 2 s, {p20} B for 20 s"
    );
}
