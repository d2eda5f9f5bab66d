//! Proofs 1 and 2: the time-domain rig against the frequency-domain solvers.
//!
//! 1. Uncontrolled flat-plate deck (Table 10.2), full DC-motor actuators with the flaps
//!    commanded to 0: the wind speed at which the released response turns from decaying to
//!    growing (bisection on the sign of the pitch damping ratio) matches Theodorsen's method.
//! 2. Table 14.2 control on the Table 14.1 configuration: pitch damping ranking at 11.5 m/s,
//!    and the static (torsional) divergence of the controlled flat plate below 16 m/s,
//!    reported by the run as `Diverging` and located within 2 % of the eigen solver.

use analysis::Verdict;
use rig::flutter_analysis::{FlutterMethod, analyze};
use rig::run::RunReport;

use crate::it_sim_common::{alpha_damping, load, run_plain};

fn ch10_full_at(u: f64) -> RunReport {
    let (s, text) = load(
        "smartbridge_ch10.ron",
        &[
            "actuators=SmartBridgeFull",
            &format!("wind.mean_speed.0.speed_mps={u}"),
            "run.duration_s=8",
        ],
    );
    run_plain(&s, &text)
}

fn damping_ch10(u: f64) -> f64 {
    let r = ch10_full_at(u);
    assert!(r.completed, "{u} m/s: {}", r.stop_reason);
    alpha_damping(&r).unwrap_or_else(|| panic!("no pitch damping at {u} m/s"))
}

#[test]
fn time_domain_flutter_onset_with_full_actuators_matches_theodorsen() {
    let (s, _) = load("smartbridge_ch10.ron", &[]);
    let fd = analyze(&s, FlutterMethod::Theodorsen, &[]).unwrap();
    let uf = fd.flutter_speed_mps.expect("Theodorsen flutter speed");
    // Table 10.8: 10.06 m/s (theoretical FDs, 8 FDs).
    assert!((uf - 10.06).abs() < 0.05, "Theodorsen {uf}");

    let (mut lo, mut hi) = (9.0, 11.0);
    assert!(damping_ch10(lo) > 0.0 && damping_ch10(hi) < 0.0);
    for _ in 0..7 {
        let mid = 0.5 * (lo + hi);
        if damping_ch10(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let u_td = 0.5 * (lo + hi);
    let rel = (u_td - uf) / uf;
    eprintln!(
        "flutter onset: time domain {u_td:.4} m/s (bracket {lo:.4}..{hi:.4}), Theodorsen {uf:.4} m/s, {:+.3} %",
        100.0 * rel
    );
    assert!(rel.abs() < 0.02, "time domain {u_td} vs Theodorsen {uf}");

    let below = ch10_full_at(0.97 * uf);
    let above = ch10_full_at(1.03 * uf);
    let (zb, za) = (
        alpha_damping(&below).unwrap(),
        alpha_damping(&above).unwrap(),
    );
    eprintln!(
        "0.97 U_f: zeta {zb:.5} {:?}; 1.03 U_f: zeta {za:.5} {:?}",
        below.verdict, above.verdict
    );
    assert!(
        zb > 0.0 && below.verdict == Verdict::Decaying,
        "{zb} {:?}",
        below.verdict
    );
    assert!(
        za < 0.0 && above.verdict == Verdict::Fluttering,
        "{za} {:?}",
        above.verdict
    );
    assert!(above.fluttered && !above.diverged);
}

/// Pitch damping ratio over the 5 s after the trigger (Fig 14.5's metric): the recorded
/// pitch state over that window through `analysis::analyze_dof` (log decrement of the
/// half-wave extrema) with a noise floor of 1e-7 rad (the state, not the quantized lasers).
fn pitch_damping_5s(file: &str, u: f64) -> (f64, RunReport) {
    let dir = tempfile::tempdir().unwrap();
    let (s, text) = load(
        file,
        &[
            &format!("wind.mean_speed.0.speed_mps={u}"),
            "run.duration_s=6",
        ],
    );
    let r = crate::it_sim_common::run_recorded(&s, &text, dir.path());
    let rec = recorder::read_recording(r.recording.as_ref().unwrap()).unwrap();
    let cols = rec.columns();
    let t0 = r.control_trigger_s.unwrap_or(0.0);
    let dt = 0.005;
    let i0 = (t0 / dt).round() as usize;
    let n = (5.0 / dt) as usize;
    let a = &cols.alpha_rad[i0..i0 + n];
    let d = analysis::analyze_dof(a, dt, &analysis::DofOptions::with_noise_floor(1e-7)).unwrap();
    (d.damping_ratio.expect("pitch damping ratio"), r)
}

#[test]
fn table_14_2_ranks_both_edges_over_one_edge_over_none_at_11_5() {
    let mut z = Vec::new();
    for case in ["none", "leading", "trailing", "both"] {
        let (zeta, r) = pitch_damping_5s(&format!("table14_2_{case}.ron"), 11.5);
        eprintln!(
            "Table 14.2 at 11.5 m/s, {case}: pitch damping {zeta:.4} (trigger {:?} s, verdict {:?})",
            r.control_trigger_s, r.verdict
        );
        z.push(zeta);
    }
    let [none, lead, trail, both] = [z[0], z[1], z[2], z[3]];
    assert!(none < 0.0, "uncontrolled must flutter at 11.5 m/s: {none}");
    assert!(lead > none && trail > none, "{lead} {trail} {none}");
    assert!(both > lead && both > trail, "{both} {lead} {trail}");
}

#[test]
fn table_14_2_control_diverges_statically_below_16_like_the_eigen_solver() {
    let (s, _) = load("table14_2_both.ron", &[]);
    let eig = analyze(&s, FlutterMethod::Eigen, &[]).unwrap();
    let ud = eig
        .divergence_speed_mps
        .expect("eigen: divergence of the Table 14.2 law");
    assert_eq!(eig.first_instability.as_deref(), Some("divergence"));
    assert!(ud < 16.0, "{ud}");

    let verdict_at = |u: f64| {
        let (s, text) = load(
            "table14_2_both.ron",
            &[
                &format!("wind.mean_speed.0.speed_mps={u}"),
                "run.duration_s=12",
            ],
        );
        run_plain(&s, &text)
    };
    // Well above: the run reports divergence, not flutter (the departure is monotonic; the
    // safety switch turns the wind off; the verdict is that of the motion before the trip).
    let r = verdict_at(14.0);
    eprintln!(
        "Table 14.2 both edges at 14 m/s: {:?}, safety trip {:?} s",
        r.verdict, r.safety_trip_s
    );
    assert_eq!(r.verdict, Verdict::Diverging, "{}", r.to_text());
    assert!(r.diverged && !r.fluttered);
    assert!(r.safety_trip_s.is_some());
    // Below: decaying.
    assert_eq!(verdict_at(11.5).verdict, Verdict::Decaying);

    let (mut lo, mut hi) = (11.5, 14.0);
    for _ in 0..6 {
        let mid = 0.5 * (lo + hi);
        if verdict_at(mid).verdict == Verdict::Diverging {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let u_td = 0.5 * (lo + hi);
    let rel = (u_td - ud) / ud;
    eprintln!(
        "divergence onset: time domain {u_td:.4} m/s ({lo:.4}..{hi:.4}), eigen {ud:.4} m/s, {:+.3} %",
        100.0 * rel
    );
    assert!(rel.abs() < 0.02, "time domain {u_td} vs eigen {ud}");
}
