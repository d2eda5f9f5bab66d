//! Proof 6: the fixed-step RK4 against the diffsol adaptive reference, RK4 step halving, and the
//! exact (matrix-exponential) integrator, on 2 s runs of the Table 10.2 deck at 9 m/s.

use crate::it_sim_common::{load, run_recorded};

/// Largest difference relative to the largest value of `a`.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let peak = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / peak
}

/// The `run` override with the default SmartBridge rates and the given integrator.
fn run_with(integrator: &str) -> String {
    format!(
        "run=(duration_s: 2, engine: (base_step_s: 0.001, sensor_period_s: 0.005, \
         control_period_s: 0.005, actuator_period_s: 0.001, record_period_s: 0.005, \
         integrator: {integrator}))"
    )
}

#[test]
fn rk4_matches_adaptive_and_step_halving() {
    let ch10 = "smartbridge_ch10.ron";
    let r1 = states_of(ch10, &[], "Rk4(dt_s: 0.001)");
    let r2 = states_of(ch10, &[], "Rk4(dt_s: 0.0005)");
    let r3 = states_of(ch10, &[], "Adaptive(method: Bdf, rtol: 1e-9, atol: 1e-12)");
    let halving = run_diff(&r1, &r2);
    let adaptive = run_diff(&r2, &r3);
    eprintln!(
        "RK4 1 ms vs 0.5 ms: {halving:.3e}; RK4 0.5 ms vs BDF (rtol 1e-9): {adaptive:.3e} (relative to the peak)"
    );
    assert!(halving < 1e-7, "step halving {halving}");
    assert!(adaptive < 1e-8, "RK4 vs adaptive {adaptive}");
}

/// Largest of the pitch and heave differences of two runs, relative to the peak.
fn run_diff(a: &(Vec<f64>, Vec<f64>), b: &(Vec<f64>, Vec<f64>)) -> f64 {
    rel_diff(&a.0, &b.0).max(rel_diff(&a.1, &b.1))
}

/// Deck states from a recording of `file` at 9 m/s over 2 s with `integrator`.
fn states_of(file: &str, set: &[&str], integrator: &str) -> (Vec<f64>, Vec<f64>) {
    let dir = tempfile::tempdir().unwrap();
    let run = run_with(integrator);
    let mut all = vec!["wind.mean_speed.0.speed_mps=9", run.as_str()];
    all.extend_from_slice(set);
    let (s, text) = load(file, &all);
    let r = run_recorded(&s, &text, dir.path());
    assert!(r.completed, "{file}: {}", r.stop_reason);
    let c = recorder::read_recording(r.recording.unwrap())
        .unwrap()
        .columns();
    (c.alpha_rad, c.h_m)
}

/// The exact integrator (matrix exponential of the probed state matrix, input held) is an
/// independent method for the same held-input problem: it must agree with RK4 to RK4's own
/// truncation error, and be closer to RK4 at a quarter step than RK4 at 1 ms is. Checked on
/// the fixed-flap release (ideal actuators) and on the Table 14.2 closed loop with eight
/// DC-motor actuators (inputs change at every 1 ms interval).
#[test]
fn exact_integrator_matches_rk4_to_its_truncation_error() {
    for (file, set) in [
        ("smartbridge_ch10.ron", vec![]),
        ("table14_2_both.ron", vec![]),
    ] {
        let exact = states_of(file, &set, "LinearExact");
        let coarse = states_of(file, &set, "Rk4(dt_s: 0.001)");
        let fine = states_of(file, &set, "Rk4(dt_s: 0.00025)");
        let d_exact = run_diff(&exact, &fine);
        let d_coarse = run_diff(&coarse, &fine);
        eprintln!(
            "{file}: exact vs RK4 0.25 ms {d_exact:.3e}; RK4 1 ms vs 0.25 ms {d_coarse:.3e} \
             (relative to the peak)"
        );
        assert!(d_exact < 1e-9, "{file}: exact vs fine RK4 {d_exact:e}");
        assert!(
            d_exact < 0.01 * d_coarse,
            "{file}: exact {d_exact:e} not closer to fine RK4 than coarse RK4 {d_coarse:e}"
        );
    }
}
