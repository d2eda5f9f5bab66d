//! Tests of the eigenvalue flutter analysis of the time-domain model.

use aero_rfa::derivatives::{DerivativeSet, transfer_matrix};
use aero_rfa::flat_plate::FlatPlate;
use aero_rfa::rfa::{RfaFitOptions, RogerRfa, fit_set};
use flutter::control::{ControlLaw, FlapLaw as FreqLaw, Phase};
use flutter::eigen::{
    ActuatorLag, EigenAnalysis, EigenConfig, FlapLaw, InstabilityKind, Sweep, pade_coefficients,
    pade_delay,
};
use flutter::theodorsen::{StructureModel, TheodorsenMethod};
use num_complex::Complex64;
use plant::structure::IdentifiedStructure;
use plant::{AeroParams, AeroelasticDeck, DofLocks, smartbridge_sections};
use smartbridge::{DelayedLaw, LawInput};

/// Jones' poles of Eq 9.4 in the semi-chord reduced frequency, times 2 for K = Bω/U
/// (`aero_rfa::theodorsen` evaluates C at k = K/2 by default). The RFA test in aero-rfa
/// checks that these make the flat-plate fit exact.
const JONES_POLES_K: [f64; 2] = [2.0 * 0.0455, 2.0 * 0.3];

fn flat_plate_rfa() -> RogerRfa {
    let (rfa, rep) = fit_set(
        &FlatPlate::smartbridge(),
        &JONES_POLES_K,
        &RfaFitOptions::for_u_red(1.0, 200.0, 60),
    )
    .unwrap();
    assert!(rep.worst_max_rel() < 1e-10);
    rfa
}

/// Table 10.2 deck (no eccentricity, roll from the rig geometry), the four SmartBridge
/// sections, flat-plate aerodynamics, ρ = 1.3, B = 0.74.
fn deck(flap_inertia: bool) -> AeroelasticDeck {
    let s = IdentifiedStructure::table_10_2().to_structure().unwrap();
    let fi = flap_inertia.then_some(plant::FlapInertia::TABLE_10_4);
    AeroelasticDeck::new(
        s,
        smartbridge_sections(fi),
        vec![flat_plate_rfa(); 4],
        AeroParams::smartbridge(),
        DofLocks::default(),
    )
    .unwrap()
}

fn theodorsen_speed(control: Option<ControlLaw>) -> (f64, f64) {
    let fp = FlatPlate::smartbridge();
    let mut m = TheodorsenMethod::new(StructureModel::table_10_2(), &fp);
    m.control = control;
    let r = m.solve().unwrap();
    (
        r.flutter_speed_mps.unwrap(),
        r.flutter_frequency_rad_s.unwrap(),
    )
}

#[test]
fn pade_delay_realization() {
    assert_eq!(pade_coefficients(1), vec![1.0, 0.5]);
    let c2 = pade_coefficients(2);
    assert!((c2[1] - 0.5).abs() < 1e-15 && (c2[2] - 1.0 / 12.0).abs() < 1e-15);
    let tau = 0.135;
    for order in [1, 2, 3, 6, 10] {
        let sys = pade_delay(tau, order);
        assert_eq!(sys.a.nrows(), order);
        // Poles in the left half plane.
        for l in sys.a.complex_eigenvalues().iter() {
            assert!(l.re < 0.0, "order {order}: pole {l}");
        }
        let c = pade_coefficients(order);
        for w in [0.5, 5.0, 12.0, 30.0] {
            let s = Complex64::new(0.0, w);
            let g = sys.response(s);
            // All-pass, and equal to P(−sτ)/P(sτ) evaluated directly.
            let p = |x: Complex64| {
                c.iter()
                    .enumerate()
                    .map(|(k, ck)| ck * x.powi(k as i32))
                    .sum::<Complex64>()
            };
            let direct = p(-s * tau) / p(s * tau);
            assert!(
                (g.norm() - 1.0).abs() < 1e-10,
                "order {order} w {w}: |G| {}",
                g.norm()
            );
            assert!(
                (g - direct).norm() < 1e-10,
                "order {order} w {w}: {g} vs {direct}"
            );
        }
    }
    // Order 6 at the flutter frequency (ωτ ≈ 1.6 rad): phase within 1e-6 rad of −ωτ.
    let g = pade_delay(tau, 6).response(Complex64::new(0.0, 11.8));
    let err = (g * Complex64::from_polar(1.0, 11.8 * tau)).arg();
    assert!(err.abs() < 1e-6, "phase error {err}");
    // No delay: identity.
    assert_eq!(pade_delay(0.0, 6).d, 1.0);
}

/// In still air the eigenvalues are the structure's with the flat plate's apparent mass
/// (Theodorsen's non-circulatory terms, elastic axis at mid-chord): heave m + πρb², pitch
/// I + πρb⁴/8 per unit length, roll I_β + πρb² Σ_j L_j y_j²; each mode
/// −ζ'ω' ± iω'√(1−ζ'²) with ω' = ω √(M/(M + M_a)) and ζ' = ζ √(M/(M + M_a)) (the same
/// stiffness and damping coefficient over a larger mass).
#[test]
fn still_air_eigenvalues_are_the_structures() {
    let d = deck(false);
    let an = EigenAnalysis::new(&d, EigenConfig::default()).unwrap();
    let modes = an.structural_modes();
    let id = IdentifiedStructure::table_10_2();
    let roll = id.roll.unwrap();
    let (rho, b, span) = (1.3, 0.37, 1.8);
    let pi = std::f64::consts::PI;
    let sum_y2: f64 = smartbridge_sections(None)
        .iter()
        .map(|s| s.span_m * s.y_m * s.y_m)
        .sum();
    let m_h = id.modal.mass_kg_per_m * span;
    let m_a = id.modal.inertia_kg_m2_per_m * span;
    let with_air = |w: f64, z: f64, m: f64, ma: f64| {
        let r = (m / (m + ma)).sqrt();
        (w * r, z * r)
    };
    let heave = with_air(
        id.modal.omega_h_rad_s,
        id.modal.zeta_h,
        m_h,
        pi * rho * b * b * span,
    );
    let pitch = with_air(
        id.modal.omega_a_rad_s,
        id.modal.zeta_a,
        m_a,
        pi * rho * b.powi(4) / 8.0 * span,
    );
    let rollw = with_air(
        roll.omega_b_rad_s,
        roll.zeta_b,
        roll.inertia_kg_m2,
        pi * rho * b * b * sum_y2,
    );
    let want = [
        ("heave", heave.0, heave.1),
        ("pitch", pitch.0, pitch.1),
        ("roll", rollw.0, rollw.1),
    ];
    assert!(
        (heave.0 - 10.773).abs() < 1e-3,
        "heave in still air {}",
        heave.0
    );
    assert_eq!(modes.len(), 3);
    for (name, w, z) in want {
        let (_, l) = modes
            .iter()
            .find(|m| m.0 == name)
            .unwrap_or_else(|| panic!("no {name} in {modes:?}"));
        assert!(
            (l.norm() - w).abs() < 1e-6 * w,
            "{name}: |λ| {} vs {w}",
            l.norm()
        );
        assert!(
            (-l.re / l.norm() - z).abs() < 1e-6,
            "{name}: ζ {} vs {z}",
            -l.re / l.norm()
        );
    }
    // The full closed loop at U = 0 has exactly these (the lag states are frozen).
    let e = an.eigenvalues(0.0);
    assert_eq!(e.len(), 6);
    let vg = an.vg(&Sweep::new(0.0, 2.0, 3)).unwrap();
    for (i, (name, l)) in modes.iter().enumerate() {
        assert_eq!(&vg.modes[i], name);
        assert!((vg.rows[0].modes[i].omega_rad_s - l.norm()).abs() < 1e-9);
    }
    // With a control law and flap inertia, U = 0 still has the structural modes plus the
    // actuator and Padé roots; with the flaps fixed (no law) flap inertia changes nothing.
    let dfi = deck(true);
    let an2 = EigenAnalysis::new(&dfi, EigenConfig::default()).unwrap();
    for (a, b) in an2.structural_modes().iter().zip(&modes) {
        assert!((a.1 - b.1).norm() < 1e-9);
    }
}

/// Uncontrolled Table 10.2 deck on the flat plate: the eigenvalue critical speed equals
/// Theodorsen's method (≈ 10.06 m/s) within 2 % (measured: well below 0.1 %), as flutter.
#[test]
fn uncontrolled_critical_speed_matches_theodorsen() {
    let d = deck(false);
    let an = EigenAnalysis::new(&d, EigenConfig::default()).unwrap();
    let vg = an.vg(&Sweep::new(0.5, 14.0, 28)).unwrap();
    let c = vg.critical.clone().expect("no instability up to 14 m/s");
    let (ut, wt) = theodorsen_speed(None);
    eprintln!(
        "eigen {:.4} m/s ω {:.4} ({:?}, mode {:?}); Theodorsen {ut:.4} m/s ω {wt:.4}",
        c.speed_mps, c.frequency_rad_s, c.kind, c.mode
    );
    assert_eq!(c.kind, InstabilityKind::Flutter);
    assert!(!c.unstable_at_start);
    assert!(
        (c.speed_mps - ut).abs() < 0.02 * ut,
        "eigen {} vs Theodorsen {ut}",
        c.speed_mps
    );
    assert!(
        (c.speed_mps - ut).abs() < 0.002 * ut,
        "eigen {} vs Theodorsen {ut} (tight)",
        c.speed_mps
    );
    assert!(
        (c.frequency_rad_s - wt).abs() < 0.01 * wt,
        "ω {} vs {wt}",
        c.frequency_rad_s
    );
    assert!(
        (ut - 10.06).abs() < 0.05,
        "Theodorsen reference moved: {ut}"
    );
    // The V–g table: the named mode's damping ratio changes sign across the critical speed.
    let i = vg
        .modes
        .iter()
        .position(|m| Some(m) == c.mode.as_ref())
        .expect("mode named");
    let below = vg.rows.iter().rfind(|r| r.speed_mps < c.speed_mps).unwrap();
    let above = vg.rows.iter().find(|r| r.speed_mps > c.speed_mps).unwrap();
    assert!(below.modes[i].damping_ratio > 0.0 && above.modes[i].damping_ratio < 0.0);
    // Serializable.
    let js = serde_json::to_string(&vg).unwrap();
    assert!(js.contains("\"Flutter\""));
}

/// Pitch-input law with a 135 ms delay (Table 10.7's A = 1.2): the eigenvalue solution with
/// Padé delay and ideal actuator agrees with Theodorsen's method for the same law within 2 %.
#[test]
fn delayed_pitch_law_matches_theodorsen() {
    let d = deck(false);
    for (name, lead, trail) in [("leading", true, false), ("trailing", false, true)] {
        let law = ControlLaw::pitch(
            FreqLaw {
                gain: 1.2,
                phase: Phase::DelayS(0.135),
            },
            lead,
            trail,
        );
        let (ut, wt) = theodorsen_speed(Some(law));
        let cfg = EigenConfig {
            law: Some(FlapLaw::from_control(&law).unwrap()),
            ..EigenConfig::default()
        };
        let an = EigenAnalysis::new(&d, cfg).unwrap();
        let c = an
            .critical_speed(&Sweep::new(0.5, 20.0, 40))
            .unwrap()
            .expect("instability");
        eprintln!(
            "{name}: eigen {:.4} m/s ω {:.3} {:?}; Theodorsen {ut:.4} m/s ω {wt:.3}",
            c.speed_mps, c.frequency_rad_s, c.kind
        );
        assert_eq!(c.kind, InstabilityKind::Flutter);
        assert!(
            (c.speed_mps - ut).abs() < 0.02 * ut,
            "{name}: eigen {} vs Theodorsen {ut}",
            c.speed_mps
        );
    }
}

/// Closed-form static divergence speed of the flat plate with a pitch-input flap law of gain
/// A (no delay), from the transfer matrix at K → 0: K_α = q B² (Q_Mα + A Q_Mαx) per unit span
/// (the heave row decouples statically: Q_Mh(0) = 0).
fn divergence_closed_form(gain: f64, trailing: bool) -> f64 {
    let fp = FlatPlate::smartbridge();
    let k = 1e-7;
    let q = transfer_matrix(&fp.at(k), k);
    let col = if trailing { 2 } else { 3 };
    assert!(q[1][0].norm() < 1e-5);
    let qm = q[1][1].re + gain * q[1][col].re;
    let m = plant::ModalStructure::TABLE_10_2;
    (2.0 * m.inertia_kg_m2_per_m * m.omega_a_rad_s.powi(2) / (1.3 * 0.74f64.powi(2) * qm)).sqrt()
}

/// A pitch-input flap law that makes the deck diverge statically before it flutters (found
/// by a search over gains and both edges): reported as divergence, at the closed-form speed.
#[test]
fn strong_in_phase_flap_law_diverges() {
    let d = deck(false);
    let mut found = None;
    'search: for trailing in [true, false] {
        for gain in [2.0, 5.0, 10.0, 20.0, 40.0] {
            let e = DelayedLaw {
                input: LawInput::Pitch,
                gain,
                delay_s: 0.0,
            };
            let law = FlapLaw {
                leading: (!trailing).then_some(e),
                trailing: trailing.then_some(e),
                section_factors: None,
            };
            let an = EigenAnalysis::new(
                &d,
                EigenConfig {
                    law: Some(law),
                    ..EigenConfig::default()
                },
            )
            .unwrap();
            let c = an
                .critical_speed(&Sweep {
                    track_step_mps: 0.25,
                    ..Sweep::new(0.5, 14.0, 28)
                })
                .unwrap();
            eprintln!(
                "trailing {trailing} gain {gain}: {:?}",
                c.as_ref().map(|c| (c.kind, c.speed_mps))
            );
            if let Some(c) = c
                && c.kind == InstabilityKind::Divergence
            {
                found = Some((trailing, gain, c));
                break 'search;
            }
        }
    }
    let (trailing, gain, c) = found.expect("no divergence-first law found");
    let want = divergence_closed_form(gain, trailing);
    eprintln!(
        "divergence: trailing {trailing} gain {gain}: {:.4} m/s, closed form {want:.4}",
        c.speed_mps
    );
    assert_eq!(c.frequency_rad_s, 0.0);
    assert!(
        (c.speed_mps - want).abs() < 1e-3 * want,
        "{} vs {want}",
        c.speed_mps
    );
    // And the uncontrolled deck's divergence speed is above its flutter speed (13.3 vs 10.1).
    assert!(divergence_closed_form(0.0, true) > theodorsen_speed(None).0);
}

#[test]
fn config_checks_and_serde() {
    let d = deck(false);
    let bad = EigenConfig {
        actuator: ActuatorLag {
            omega_rad_s: 0.0,
            zeta: 0.7,
        },
        ..EigenConfig::default()
    };
    assert!(EigenAnalysis::new(&d, bad).is_err());
    let bad = EigenConfig {
        wind_factors: Some(vec![1.0; 3]),
        ..EigenConfig::default()
    };
    assert!(EigenAnalysis::new(&d, bad).is_err());
    let js = r#"{"law": {"leading": {"input": "Pitch", "gain": 1.2, "delay_s": 0.135}}, "pade_order": 4}"#;
    let cfg: EigenConfig = serde_json::from_str(js).unwrap();
    assert_eq!(cfg.pade_order, 4);
    assert_eq!(cfg.actuator, ActuatorLag::ideal());
    let typo = r#"{"law": {"leading": {"input": "Pitch", "gain": 1.2, "delay": 0.135}}}"#;
    assert!(serde_json::from_str::<EigenConfig>(typo).is_err());
    // A fixed phase has no time-domain realization.
    let law = ControlLaw::pitch(
        FreqLaw {
            gain: 1.2,
            phase: Phase::PhaseDeg(90.0),
        },
        true,
        false,
    );
    assert!(FlapLaw::from_control(&law).is_err());
}

/// The V–g sweep solves its speeds in parallel: the result is the same, bit for bit, on one
/// thread and on four.
#[test]
fn vg_sweep_is_the_same_for_any_thread_count() {
    let d = deck(false);
    let an = EigenAnalysis::new(&d, EigenConfig::default()).unwrap();
    let sweep = Sweep::new(0.5, 14.0, 28);
    let on = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| an.vg(&sweep).unwrap())
    };
    let (one, four) = (on(1), on(4));
    assert!(one.critical.is_some());
    assert_eq!(format!("{one:?}"), format!("{four:?}"));
}
