//! Issue 24: the seed's heave input is positive up (docs/conventions.md, "The seed's heave
//! input"). An independent delay-equation root solver gave the critical-mode damping ratio of
//! the Table 10.2 "+mass" deck (r_e = −1.8 mm, Table 10.4 flap inertia, flat plate, ideal
//! flaps) at 9.7 m/s under the Table 14.3 law (τ_l 30 ms, τ_t 295 ms) for each sign of each
//! edge's gain. flutterlab's eigen solver and its time domain (a free decay identified with
//! ERA) must both reproduce it: ±10 % on each ζ, and the signs exactly.

use analysis::sysid::modal::{EraOptions, era};
use rig::flutter_analysis::modes_at;
use scenarios::schema::Scenario;

use crate::it_sim_common::load;

/// Wind speed of the reference, m/s (Table 14.3 runs: 790 rpm).
const U_MPS: f64 = 9.7;

/// (row, leading gain, trailing gain, reference ζ of the critical mode); gains in rad/m on
/// flutterlab's heave, positive **down**.
const REFERENCE: [(&str, Option<f64>, Option<f64>, f64); 9] = [
    ("uncontrolled", None, None, 0.0095),
    ("+6 leading alone", Some(6.0), None, -0.035),
    ("+6 trailing alone", None, Some(6.0), -0.001),
    ("+6 both", Some(6.0), Some(6.0), -0.036),
    ("-6 leading alone", Some(-6.0), None, 0.028),
    ("-6 trailing alone", None, Some(-6.0), 0.014),
    ("-6 both", Some(-6.0), Some(-6.0), 0.0125),
    ("leading -6, trailing +6", Some(-6.0), Some(6.0), 0.021),
    ("leading +6, trailing -6", Some(6.0), Some(-6.0), -0.025),
];

fn edge(gain: Option<f64>, delay_s: f64) -> String {
    gain.map_or("None".to_string(), |g| {
        format!("Some((gain: RadPerM({g:?}), timing: Delay(delay_s: {delay_s})))")
    })
}

/// `table14_3_all.ron` with ideal flaps and the given gains on flutterlab's heave (sense
/// `Down`), plus `extra` overrides.
fn case(gl: Option<f64>, gt: Option<f64>, extra: &[&str]) -> Scenario {
    let l = format!("controller.leading={}", edge(gl, 0.030));
    let t = format!("controller.trailing={}", edge(gt, 0.295));
    let mut set = vec!["actuators=Ideal", "controller.heave_positive=Down", &l, &t];
    set.extend_from_slice(extra);
    load("table14_3_all.ron", &set).0
}

fn check(what: &str, row: &str, got: f64, want: f64) {
    assert!(
        got.signum() == want.signum() && ((got - want) / want).abs() <= 0.10,
        "{what}, {row}: ζ = {got:.5}, reference {want} (±10 %, same sign)"
    );
}

/// The critical (least damped) of the heave and pitch modes at 9.7 m/s, eigen solver.
fn eigen_zeta(s: &Scenario) -> f64 {
    let m = modes_at(s, U_MPS, &[]).unwrap_or_else(|e| panic!("{}: {e:#}", s.name));
    m.iter()
        .filter(|m| m.mode.starts_with("heave") || m.mode.starts_with("pitch"))
        .map(|m| m.damping_ratio)
        .fold(f64::INFINITY, f64::min)
}

/// The same from a time-domain free decay: release from 5 mm, the board and the flaps at
/// 1 kHz and the lasers unquantized (the reference is the continuous law), ERA on h and α
/// after the first 0.5 s (the 295 ms delay line filled), the least damped mode of 1–3 Hz.
fn time_domain_zeta(gl: Option<f64>, gt: Option<f64>) -> f64 {
    let mut s = case(
        gl,
        gt,
        &[
            "release=Some(Edge(edge: Upwind, height_mm: 5.0))",
            "run.duration_s=6.5",
        ],
    );
    s.run.safety.threshold_mm = 1e9;
    s.run.engine.sensor_period_s = 0.001;
    s.run.engine.control_period_s = 0.001;
    s.sensors.lasers.quantization_m = 0.0;
    let sim = rig::simulate::simulate(&s).expect("run");
    let dt = sim.t_s(1) - sim.t_s(0);
    let skip = (0.5 / dt).round() as usize;
    let h: Vec<f64> = sim.frames[skip..]
        .iter()
        .map(|f| f.deck.h_m / 0.74)
        .collect();
    let a: Vec<f64> = sim.frames[skip..]
        .iter()
        .map(|f| f.deck.alpha_rad)
        .collect();
    let opts = EraOptions {
        min_freq_hz: 1.0,
        max_freq_hz: 3.0,
        ..EraOptions::default()
    };
    let e = era(&[&h, &a], dt, 8, &opts).expect("ERA");
    let big = e.modes.iter().map(|m| m.amplitude).fold(0.0, f64::max);
    e.modes
        .iter()
        .filter(|m| m.amplitude > 0.05 * big)
        .map(|m| m.damping_ratio)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_reference_table_of_the_heave_law_signs_is_reproduced_by_eigen_and_time_domain() {
    eprintln!("| row | reference ζ | eigen ζ | time-domain ζ |");
    for (row, gl, gt, want) in REFERENCE {
        let ze = eigen_zeta(&case(gl, gt, &[]));
        let zt = time_domain_zeta(gl, gt);
        eprintln!("| {row} | {want} | {ze:.5} | {zt:.5} |");
        check("eigen", row, ze, want);
        check("time domain", row, zt, want);
    }
}

/// Issue 24's second half: the eigen solver found "flutter" at 0 m/s (379.6 rad/s,
/// Re λ = +188 1/s) on `table14_3_all.ron` while the time domain decays there: a spurious
/// root of an unbalanced Schur form (flutter::eigen::eigenvalues_of now balances first). On
/// every bundled scenario whose law the eigen method linearizes: no unstable root at 0 m/s,
/// the still-air time-domain free decay (ideal actuators) decays, and where Theodorsen's
/// method finds flutter and the eigen method's first instability is a flutter, they agree
/// within 3 % (scenarios with spanwise non-uniform wind or loads are printed, not checked:
/// the 2-D method sees neither).
#[test]
fn eigen_has_no_spurious_still_air_root_and_agrees_with_theodorsen_and_the_time_domain() {
    use rig::flutter_analysis::{FlutterMethod, analyze, analyze_with};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.ends_with(".ron").then_some(n)
        })
        .collect();
    names.sort();
    let mut checked = 0;
    for name in &names {
        let (s, _) = load(name, &["actuators=Ideal"]);
        let Ok(e) = analyze(&s, FlutterMethod::Eigen, &[]) else {
            eprintln!("{name}: no eigen linearization");
            continue;
        };
        checked += 1;
        let vg = e.vg.as_ref().expect("eigen V-g");
        let still = vg.rows[0].max_real_s;
        let crit = vg.critical.as_ref();
        eprintln!(
            "{name}: max Re λ at 0 m/s {still:.3e}; eigen {:?} at {:?} m/s",
            e.first_instability, e.critical_speed_mps
        );
        assert!(
            still < flutter::eigen::UNSTABLE_TOL_S,
            "{name}: unstable root at 0 m/s ({still} 1/s)"
        );
        assert!(
            crit.is_none_or(|c| !c.unstable_at_start && c.speed_mps > 1.0),
            "{name}: {crit:?}"
        );
        // Still-air free decay in the time domain.
        let (mut s0, t0) = load(
            name,
            &[
                "actuators=Ideal",
                "wind.mean_speed.0.speed_mps=0.0",
                "run.duration_s=4.0",
            ],
        );
        s0.run.safety.threshold_mm = 1e9;
        let r = crate::it_sim_common::run_plain(&s0, &t0);
        let first = r.classification.as_ref().map(|c| c.h.damping_ratio);
        eprintln!(
            "{name}: still-air time domain {:?}, heave ζ {first:?}",
            r.verdict
        );
        assert!(
            !matches!(
                r.verdict,
                analysis::Verdict::Fluttering | analysis::Verdict::Diverging
            ) && first.flatten().is_none_or(|z| z > 0.0),
            "{name}: still air {:?}",
            r.verdict
        );
        // Theodorsen on the same deck (2-D: uniform wind, the span-mean law).
        if let (Ok(t), Some(c)) = (
            analyze_with(&s, FlutterMethod::Theodorsen, &[], false),
            crit,
        ) && let Some(ut) = t.flutter_speed_mps
            && c.kind == flutter::eigen::InstabilityKind::Flutter
        {
            let rel = (c.speed_mps - ut) / ut;
            eprintln!(
                "{name}: eigen flutter {:.3} m/s, Theodorsen {ut:.3} m/s ({:+.2} %)",
                c.speed_mps,
                100.0 * rel
            );
            let two_d = !["funnel.ron", "ramp.ron", "truck.ron", "decentralized.ron"]
                .contains(&name.as_str());
            assert!(
                !two_d || rel.abs() < 0.03,
                "{name}: eigen vs Theodorsen {rel:+.4}"
            );
        }
    }
    assert!(checked >= 15, "{checked} scenarios linearized");
}
