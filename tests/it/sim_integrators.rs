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

/// The `run` override: 2 s, the default SmartBridge rates, the given integrator and the
/// safety switch at 100 mm (so that the wind stays on in the released runs).
fn run_with(integrator: &str) -> String {
    format!(
        "run=(duration_s: 2, safety: (threshold_mm: 100.0), engine: (base_step_s: 0.001, \
         sensor_period_s: 0.005, control_period_s: 0.005, actuator_period_s: 0.001, \
         record_period_s: 0.005, integrator: {integrator}))"
    )
}

#[test]
fn rk4_matches_adaptive_and_step_halving() {
    let at_9 = |integrator: &str| {
        let run = run_with(integrator);
        states_of(
            "smartbridge_ch10.ron",
            &["wind.mean_speed.0.speed_mps=9", &run],
        )
    };
    let r1 = at_9("Rk4(dt_s: 0.001)");
    let r2 = at_9("Rk4(dt_s: 0.0005)");
    let r3 = at_9("Adaptive(method: Bdf, rtol: 1e-9, atol: 1e-12)");
    let halving = run_diff(&r1, &r2);
    let adaptive = run_diff(&r2, &r3);
    eprintln!(
        "RK4 1 ms vs 0.5 ms: {halving:.3e}; RK4 0.5 ms vs BDF (rtol 1e-9): {adaptive:.3e} (relative to the peak)"
    );
    assert!(halving < 1e-7, "step halving {halving}");
    assert!(adaptive < 1e-8, "RK4 vs adaptive {adaptive}");
}

/// Recorded pitch and heave of the bundled scenario `file` with the overrides `set`.
fn states_of(file: &str, set: &[&str]) -> (Vec<f64>, Vec<f64>) {
    let dir = tempfile::tempdir().unwrap();
    let (s, text) = load(file, set);
    let r = run_recorded(&s, &text, dir.path());
    assert!(r.completed, "{file}: {}", r.stop_reason);
    let c = recorder::read_recording(r.recording.unwrap())
        .unwrap()
        .columns();
    (c.alpha_rad, c.h_m)
}

/// Largest of the pitch and heave differences of two runs, relative to the peak.
fn run_diff(a: &(Vec<f64>, Vec<f64>), b: &(Vec<f64>, Vec<f64>)) -> f64 {
    rel_diff(&a.0, &b.0).max(rel_diff(&a.1, &b.1))
}

/// The exact integrator (matrix exponential of the state matrix probed from the same rhs,
/// input held) is an independent method for the same held-input problem. Every bundled
/// scenario (all are linear in the deck state; the Table 14.2 ones run their control law from
/// the first tick) is run 2 s at its own wind with the safety switch at 100 mm, so that the
/// wind stays on, first with ideal actuators and then with its own (eight DC motors in most,
/// whose motion changes the flap input at every 1 ms interval): the exact run must be closer
/// to RK4 at 0.25 ms than RK4 at 1 ms is by 100×, as it is when RK4's 4th-order error
/// (4⁴ = 256× smaller at the quarter step) is all that separates them.
///
/// One exception, kept as a measured property: `ramp.ron` with its DC motors (with ideal
/// actuators it agrees to 1e-11 like the rest). The DC-motor model is only piecewise smooth
/// (stiction, gear direction, current and voltage limits): there its switches turn the
/// integrators' 1e-9-level differences into 1e-5-level ones, so RK4 at 1 ms and at 0.25 ms
/// differ by more than 1e-6 of the peak and neither integrator is a reference for the other.
#[test]
fn exact_integrator_matches_rk4_on_every_bundled_scenario() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.ends_with(".ron").then_some(name)
        })
        .collect();
    names.sort();
    assert!(names.len() >= 18, "{names:?}");
    for name in &names {
        for actuators in ["actuators=Ideal", ""] {
            let states = |integrator: &str| {
                let run = run_with(integrator);
                let mut set = vec![run.as_str()];
                set.extend((!actuators.is_empty()).then_some(actuators));
                states_of(name, &set)
            };
            let fine = states("Rk4(dt_s: 0.00025)");
            let d_exact = run_diff(&states("LinearExact"), &fine);
            let d_coarse = run_diff(&states("Rk4(dt_s: 0.001)"), &fine);
            let which = if actuators.is_empty() {
                "own actuators"
            } else {
                "ideal"
            };
            eprintln!(
                "{name} ({which}): exact {d_exact:.2e}, RK4 1 ms {d_coarse:.2e} \
                 (against RK4 0.25 ms)"
            );
            assert!(
                d_exact < 0.01 * d_coarse,
                "{name} ({which}): exact {d_exact:e}, RK4 1 ms {d_coarse:e}"
            );
        }
    }
}

/// Amplitude damping on the exact integrator: its quadratic drag is held over each actuator
/// step at the rates extrapolated to the step's middle (the deck stays affine in its state).
/// On the Table 10.2 deck at 9 m/s with a drag far above the test set's (C_h = C_α = 20),
/// released from the scenario's pull, the held drag's run is within 1e-5 of the peak of RK4
/// at 0.25 ms (measured 3.0e-6; holding the drag at the step's initial rates gave 1.8e-4),
/// and the hold moves the run by under 0.1 % of what the drag itself does.
#[test]
fn held_amplitude_damping_on_the_exact_integrator_tracks_rk4() {
    let drag = "effects=[AmplitudeDamping(heave_coefficient: 20.0, pitch_coefficient: 20.0)]";
    let at_9 = |integrator: &str, effects: &str| {
        let run = run_with(integrator);
        states_of(
            "smartbridge_ch10.ron",
            &[
                "wind.mean_speed.0.speed_mps=9",
                &run,
                "actuators=Ideal",
                effects,
            ],
        )
    };
    let fine = at_9("Rk4(dt_s: 0.00025)", drag);
    let d_exact = run_diff(&at_9("LinearExact", drag), &fine);
    let d_coarse = run_diff(&at_9("Rk4(dt_s: 0.001)", drag), &fine);
    let d_effect = run_diff(&at_9("Rk4(dt_s: 0.00025)", "effects=[]"), &fine);
    eprintln!(
        "held drag on the exact integrator {d_exact:.2e}, RK4 1 ms {d_coarse:.2e}, \
         the drag itself {d_effect:.2e} (against RK4 0.25 ms, relative to the peak)"
    );
    assert!(d_exact < 1e-5, "held drag {d_exact:e}");
    assert!(
        d_exact < 1e-3 * d_effect,
        "held drag {d_exact:e}, effect {d_effect:e}"
    );
}
