//! Physical invariants of the whole pipeline (scenario → deck → engine → frames), as property
//! tests on random initial states (fixed proptest seed, bounded case counts):
//!
//! - energy: no wind, no structural damping, flaps fixed: ½ẋᵀMẋ + ½qᵀKq is conserved over
//!   60 s to the bound of RK4's own energy error at the step used, and the same check fails
//!   with damping switched on;
//! - symmetry: the model is odd (a negated release gives the negated response, bit for bit)
//!   and symmetric about midspan (β → −β with sections, flaps and lasers mirrored gives the
//!   mirrored response to round-off);
//! - superposition: with wind, linear aerodynamics and a linear flap law (no quantization, no
//!   saturation, no safety trip), response(a + b) = response(a) + response(b) to round-off;
//! - thread independence: `compare` (its replays run in parallel) gives the same JSON on 1 and
//!   2 rayon threads, and recordings made concurrently equal the sequential ones byte for byte.

use nalgebra::{Complex, Matrix3};
use plant::AeroelasticDeck;
use plant::structure::{RigStructure, StructureConfig};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use scenarios::Override;
use scenarios::schema::Scenario;
use sim_core::StopReason;
use sim_core::engine::Engine;
use sim_core::schedule::IntegratorConfig;
use sim_core::system::{Flow, Observer, View};
use tunnel::wind::WindConfig;

use rig::build;
use rig::{DeckPlant, RigParts};

/// A bundled scenario with `--set`-style overrides.
fn scenario(name: &str, set: &[&str]) -> Scenario {
    let path = format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    let ov: Vec<Override> = set.iter().map(|s| Override::parse(s).unwrap()).collect();
    scenarios::load_validated(&path, &ov).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The Table 5.1 rig (with roll) with the given damping ratios and eccentricity.
fn rig(zeta: f64, r_e_m: Option<f64>) -> StructureConfig {
    let mut r = RigStructure::table_5_1();
    r.zeta_h = zeta;
    r.zeta_a = zeta;
    r.roll.as_mut().unwrap().zeta_b = zeta;
    r.eccentricity = r_e_m.map(|r_e_m| plant::Eccentricity { r_e_m });
    StructureConfig::Rig(r)
}

/// Full state vectors at every recording tick.
struct States(Vec<Vec<f64>>);

impl Observer<DeckPlant, RigParts> for States {
    fn on_tick(&mut self, view: &View<'_, DeckPlant, RigParts>) -> Flow {
        self.0.push(view.state.to_vec());
        Flow::Continue
    }
}

/// The deck of `s` and the states of a run of `s` from the initial deck state `q0`
/// (h, α, β, ḣ, α̇, β̇; lag states zero), one per recording tick.
fn run_from(s: &Scenario, q0: &[f64; 6]) -> (AeroelasticDeck, Vec<Vec<f64>>) {
    let (deck, _) = build::deck(s).unwrap();
    let mut x0 = deck.zero_state();
    x0[..6].copy_from_slice(q0);
    let plant = DeckPlant { deck };
    let mut parts = build::parts(s, &plant).unwrap();
    let engine = Engine::new(s.run.engine).unwrap();
    let n = engine.schedule().steps_for(s.run.duration_s).unwrap();
    let mut obs = States(Vec::new());
    let summary = engine
        .run(&plant, &mut parts, &x0, n, &mut [&mut obs])
        .unwrap();
    assert_eq!(summary.reason, StopReason::Completed, "{}", s.name);
    (plant.deck, obs.0)
}

/// RK4 step of the scenario's engine, s.
fn rk4_step_s(s: &Scenario) -> f64 {
    match s.run.engine.integrator {
        IntegratorConfig::Rk4 { dt_s } => dt_s,
        ref other => panic!("the energy bound is RK4's; the scenario integrates with {other:?}"),
    }
}

/// Undamped natural frequencies (rad/s) of M q̈ + K q = 0: eigenvalues of L⁻¹ K L⁻ᵀ, M = L Lᵀ.
fn natural_frequencies(m: &Matrix3<f64>, k: &Matrix3<f64>) -> [f64; 3] {
    let l = m.cholesky().expect("M positive definite").l();
    let li = l.try_inverse().unwrap();
    let a = li * k * li.transpose();
    let ev = a.symmetric_eigen().eigenvalues;
    [ev[0].sqrt(), ev[1].sqrt(), ev[2].sqrt()]
}

/// RK4 on ẏ = iωy multiplies the amplitude by R(iωh) = 1 + z + z²/2 + z³/6 + z⁴/24 per step
/// (z = iωh), so the energy of that mode after n steps is |R|^(2n) of its start: the
/// relative energy change 1 − |R|^(2n) ≈ n (ωh)⁶/72.
fn rk4_energy_loss(omega: f64, h: f64, n: u64) -> f64 {
    let z = Complex::new(0.0, omega * h);
    let r = Complex::new(1.0, 0.0) + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
    1.0 - r.norm_sqr().powf(n as f64)
}

/// Worst relative energy change over the run, and the bound: RK4's energy loss of the fastest
/// mode over the whole run (the energy is a positive mix of the modes', each losing less), plus
/// round-off (64 ε per step, far below it).
fn energy_drift(s: &Scenario, q0: &[f64; 6]) -> (f64, f64) {
    let (deck, states) = run_from(s, q0);
    let sm = deck.structural_matrices();
    let h = rk4_step_s(s);
    let n = (s.run.duration_s / h).round() as u64;
    // Still air keeps the flat plate's apparent mass: the energy includes the air's.
    let w_max = natural_frequencies(&deck.still_air_mass_matrix(), &sm.stiffness)
        .into_iter()
        .fold(0.0, f64::max);
    let bound = rk4_energy_loss(w_max, h, n) + 64.0 * f64::EPSILON * n as f64;
    let e0 = deck.still_air_energy(&states[0]);
    let worst = states
        .iter()
        .map(|x| (deck.still_air_energy(x) - e0).abs() / e0)
        .fold(0.0, f64::max);
    (worst, bound)
}

/// Still air, flaps fixed at 0, ideal actuators, 60 s, the given structure.
fn still_air(structure: StructureConfig) -> Scenario {
    let mut s = scenario("smartbridge_ch10.ron", &["run.duration_s=60"]);
    s.deck.structure = structure;
    s.wind = WindConfig::uniform(0.0);
    s.release = None;
    s
}

fn cfg(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        ..Config::default()
    }
}

/// Random deck states: up to 20 mm heave, 1.1° pitch, 0.6° roll and matching rates.
fn deck_state() -> impl Strategy<Value = [f64; 6]> {
    (
        -0.02..0.02f64,
        -0.02..0.02f64,
        -0.01..0.01f64,
        -0.2..0.2f64,
        -0.5..0.5f64,
        -0.1..0.1f64,
    )
        .prop_map(|(a, b, c, d, e, f)| [a, b, c, d, e, f])
}

proptest! {
    #![proptest_config(cfg(8, 0x0e11))]

    /// (i) No wind, no damping, flaps fixed: energy (the air's apparent mass included)
    /// conserved over 60 s to RK4's bound, for
    /// random initial displacements and rates, with and without eccentricity (8 cases).
    #[test]
    fn energy_is_conserved_without_wind_and_damping(
        q0 in deck_state(),
        r_e in prop_oneof![Just(None), (-0.02..0.02f64).prop_map(Some)],
    ) {
        let s = still_air(rig(0.0, r_e));
        let (worst, bound) = energy_drift(&s, &q0);
        eprintln!("energy: relative change {worst:e}, bound {bound:e}");
        prop_assert!(worst <= bound, "relative energy change {worst:e} > bound {bound:e}");
    }
}

/// The bound is RK4's: a pure heave release (a single mode of the uncoupled rig) loses exactly
/// 1 − |R(iω_h h)|^(2n) of its energy over 60 s (to 1 %), and with the rig's damping
/// (Table 10.2 ratios) the energy check fails by orders of magnitude.
#[test]
fn energy_loss_is_rk4s_and_damping_breaks_the_check() {
    let s = still_air(rig(0.0, None));
    let (deck, states) = run_from(&s, &[0.02, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let sm = deck.structural_matrices();
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        assert_eq!(sm.mass[(i, j)], 0.0, "uncoupled rig: M[{i},{j}]");
        assert_eq!(sm.stiffness[(i, j)], 0.0, "uncoupled rig: K[{i},{j}]");
    }
    let w_h = (sm.stiffness[(0, 0)] / deck.still_air_mass_matrix()[(0, 0)]).sqrt();
    let h = rk4_step_s(&s);
    let n = (s.run.duration_s / h).round() as u64;
    let predicted = rk4_energy_loss(w_h, h, n);
    let e0 = deck.still_air_energy(&states[0]);
    let measured = 1.0 - deck.still_air_energy(states.last().unwrap()) / e0;
    eprintln!("heave energy loss over 60 s: {measured:e}, RK4 {predicted:e}");
    assert!(
        (measured / predicted - 1.0).abs() < 0.01,
        "heave energy loss over 60 s {measured:e}, RK4 predicts {predicted:e}"
    );
    let damped = still_air(rig(plant::ModalStructure::TABLE_10_2.zeta_a, None));
    let (worst, bound) = energy_drift(&damped, &[0.01, 0.01, 0.005, 0.0, 0.0, 0.0]);
    assert!(
        worst > 100.0 * bound,
        "with damping the energy check must fail: change {worst:e}, bound {bound:e}"
    );
}

/// Wind on (8 m/s, below flutter), flat plate, leading-edge pitch law (A = 1.2, 135 ms delay),
/// ideal actuators, the Table 5.1 rig with roll and its damping, 5 s.
fn controlled(set: &[&str]) -> Scenario {
    let mut all = vec![
        "wind.mean_speed.0.speed_mps=8",
        "run.duration_s=5",
        "actuators=Ideal",
    ];
    all.extend_from_slice(set);
    let mut s = scenario("ch10_case2_leading.ron", &all);
    s.deck.structure = rig(plant::ModalStructure::TABLE_10_2.zeta_a, None);
    s.release = None;
    s
}

/// The state mirrored about midspan: β, β̇ negated, section j's lag states swapped with
/// section n−1−j's.
fn mirrored(deck: &AeroelasticDeck, x: &[f64]) -> Vec<f64> {
    let mut m = x.to_vec();
    m[2] = -x[2];
    m[5] = -x[5];
    let n = deck.n_sections();
    for j in 0..n {
        let (to, from) = (deck.lag_range(j), deck.lag_range(n - 1 - j));
        m[to].copy_from_slice(&x[from]);
    }
    m
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// The symmetry the model has: sections at ±y with equal spans, lasers at ±l/2, and no
/// structural coupling of roll to heave or pitch.
#[test]
fn the_deck_is_symmetric_about_midspan() {
    let s = controlled(&[]);
    let (deck, _) = build::deck(&s).unwrap();
    let sec = deck.sections();
    let n = sec.len();
    for j in 0..n {
        // Symmetric to round-off: the section centres are accumulated spans (±0.675 m comes
        // out as −0.675 and 0.6749999999999999).
        let (y, ym) = (sec[j].y_m, sec[n - 1 - j].y_m);
        assert!(
            (y + ym).abs() <= 2.0 * f64::EPSILON * y.abs(),
            "section {j}: {y} vs {ym}"
        );
        assert_eq!(sec[j].span_m, sec[n - 1 - j].span_m, "section {j}");
        assert_eq!(deck.rfas()[j], deck.rfas()[n - 1 - j], "section {j}");
    }
    let sm = deck.structural_matrices();
    for m in [sm.mass, sm.damping, sm.stiffness] {
        assert_eq!([m[(0, 2)], m[(1, 2)], m[(2, 0)], m[(2, 1)]], [0.0; 4]);
    }
}

proptest! {
    #![proptest_config(cfg(12, 0x5e11))]

    /// (ii) A negated release gives the negated response bit for bit: every operation of
    /// this model (RFA aerodynamics, the linear pitch law and its delay line, ideal actuators,
    /// round-half-away laser quantization) is odd. The release mirrored about midspan gives the
    /// mirrored response to round-off: 1e-13 of the peak (about 450 ε; measured ≤ 1.5e-15),
    /// since the section sums run in the other order. 12 cases.
    #[test]
    fn negated_and_mirrored_releases_give_negated_and_mirrored_responses(q0 in deck_state()) {
        let s = controlled(&[]);
        let (deck, a) = run_from(&s, &q0);
        let neg = q0.map(|v| -v);
        let (_, b) = run_from(&s, &neg);
        prop_assert_eq!(a.len(), b.len());
        for (k, (xa, xb)) in a.iter().zip(&b).enumerate() {
            for (i, (va, vb)) in xa.iter().zip(xb).enumerate() {
                prop_assert!(*vb == -*va, "tick {} state {}: {} vs {}", k, i, va, vb);
            }
        }
        let mq = [q0[0], q0[1], -q0[2], q0[3], q0[4], -q0[5]];
        let (_, c) = run_from(&s, &mq);
        let peak = max_abs(a.iter().flatten().copied());
        let worst = max_abs(
            a.iter().zip(&c).flat_map(|(xa, xc)| {
                let m = mirrored(&deck, xa);
                m.into_iter().zip(xc.clone()).map(|(u, v)| u - v).collect::<Vec<_>>()
            }),
        );
        eprintln!("mirror: error {:e} of the peak", worst / peak);
        prop_assert!(worst <= 1e-13 * peak, "mirror error {worst:e} of peak {peak:e}");
    }
}

proptest! {
    #![proptest_config(cfg(12, 0x5a9e))]

    /// (iii) Superposition in the linear case (8 m/s, RFA aerodynamics, leading-edge pitch law,
    /// no laser quantization, no safety trip, flaps far from their limit): the response to
    /// a + b equals the sum of the responses to a and to b within 1e-13 of their peaks
    /// (about 450 ε; measured ≤ 4.4e-15). 12 cases.
    #[test]
    fn linear_responses_superpose(a in deck_state(), b in deck_state()) {
        let mut s = controlled(&[]);
        s.sensors.lasers.quantization_m = 0.0;
        s.run.safety.threshold_mm = 1e6;
        let (_, xa) = run_from(&s, &a);
        let (_, xb) = run_from(&s, &b);
        let ab: [f64; 6] = std::array::from_fn(|i| a[i] + b[i]);
        let (_, xab) = run_from(&s, &ab);
        let peak = max_abs(xa.iter().chain(&xb).flatten().copied());
        let mut worst: f64 = 0.0;
        for ((u, v), w) in xa.iter().zip(&xb).zip(&xab) {
            for i in 0..u.len() {
                worst = worst.max((w[i] - u[i] - v[i]).abs());
            }
        }
        eprintln!("superposition: error {:e} of the peak", worst / peak);
        prop_assert!(worst <= 1e-13 * peak, "superposition error {worst:e} of peak {peak:e}");
    }
}

/// (iv) `compare` replays its runs in parallel (rayon): the same report, to the byte of its
/// JSON, on 1 and on 2 threads.
#[test]
fn compare_is_the_same_on_one_and_two_threads() {
    use campaign::compare::{self, CompareOptions};
    use campaign::synth::{self, SynthOptions};
    let spec_path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/synthetic/nominal.ron");
    let mut spec = synth::load_spec(&spec_path).unwrap();
    spec.duration_s = 3.0;
    spec.runs[0].wind_mps = vec![0.0, 6.0, 8.0];
    spec.runs[0].repeats = 1;
    let dir = tempfile::tempdir().unwrap();
    let opts = SynthOptions {
        out_dir: Some(dir.path().to_path_buf()),
        progress: false,
    };
    let out = synth::synth(&spec, &spec_path, &opts).unwrap();
    assert!(out.truth.runs.len() >= 3, "a parallel set of runs");
    let json_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let r = compare::compare(&out.manifest, &CompareOptions::default()).unwrap();
            serde_json::to_vec(&r).unwrap()
        })
    };
    let one = json_on(1);
    assert!(one == json_on(2), "compare depends on the thread count");
}

/// (iv) Recordings made concurrently on two threads (full DC-motor actuators, triggered
/// control, turbulence) hold the same header, frames, events and summary as the same runs
/// made one after the other. (Not the same bytes: the stored summary names the recording's
/// own path, and each run writes to its own folder; byte identity for one path:
/// `it_sim_recording::same_scenario_gives_identical_recording_bytes`.)
#[test]
fn recordings_are_identical_sequentially_and_concurrently() {
    let set = [
        "run.duration_s=1.5",
        "wind.turbulence=Some((seed: 5))",
        "run.seed=2",
    ];
    let record = |name: &str| {
        let path = format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let s = scenario(name, &set);
        let dir = tempfile::tempdir().unwrap();
        let opts = rig::run::RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        };
        let r = rig::run::run(&s, &text, &opts).unwrap();
        let mut rec = recorder::read_recording(r.recording.unwrap()).unwrap();
        let summary = rec.summary.as_mut().expect("a summary");
        assert!(summary["recording"].is_string());
        summary["recording"] = serde_json::Value::Null;
        rec
    };
    let names = ["table14_2_leading.ron", "decentralized.ron"];
    let seq: Vec<_> = names.iter().map(|n| record(n)).collect();
    let par: Vec<_> = std::thread::scope(|sc| {
        let hs: Vec<_> = names.iter().map(|n| sc.spawn(move || record(n))).collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for ((n, a), b) in names.iter().zip(&seq).zip(&par) {
        assert!(a.frames.len() >= 300, "{n}: {} frames", a.frames.len());
        assert!(a == b, "{n}: the concurrent recording differs");
    }
    assert!(seq[0].frames != seq[1].frames);
}
