//! Theodorsen's method against independent constructions: the hand-expanded polynomials of
//! Eq 9.15, a direct 2-D Newton solution of det A' = 0, pitch/heave input equivalence.

mod common;
use aero_rfa::derivatives::DerivativeSet;
use aero_rfa::flat_plate::FlatPlate;
use common::*;
use flutter::{ControlLaw, FlapLaw, LawInput, Phase, TheodorsenConfig, TheodorsenMethod};
use num_complex::Complex64;

#[test]
fn polynomial_matches_hand_expanded_eq_9_15() {
    // Eq 9.15a/b for the uncontrolled eccentric deck, written out by hand. The printed 9.15a
    // has +H1*A2* in the ρ²B⁶/4 bracket; expanding the determinant (and Eq A.8/9.21a) gives
    // −H1*A2*, used here.
    let p = FlatPlate::smartbridge();
    let s = structure(true, false);
    let m_ = TheodorsenMethod::new(s, &p);
    let (m, i) = (s.modal.mass_kg_per_m, s.modal.inertia_kg_m2_per_m);
    let ss = m * R_E_M;
    let (zh, za) = (s.modal.zeta_h, s.modal.zeta_a);
    let g = s.modal.omega_a_rad_s / s.modal.omega_h_rad_s;
    let (rho, b) = (1.3_f64, 0.74_f64);
    for &k in &[0.3, 0.8, 1.5] {
        let fd = p.at(k);
        let (h1, h2, h3, h4) = (fd.h[0], fd.h[1], fd.h[2], fd.h[3]);
        let (a1, a2, a3, a4) = (fd.a[0], fd.a[1], fd.a[2], fd.a[3]);
        let r2 = rho * b.powi(2) / 2.0;
        let r3 = rho * b.powi(3) / 2.0;
        let r4 = rho * b.powi(4) / 2.0;
        let r6 = rho * rho * b.powi(6) / 4.0;
        let re = [
            m * i * g * g,
            0.0,
            -m * i * g * g - 4.0 * m * i * zh * za * g - m * i - m * r4 * a3 - i * g * g * r2 * h4,
            m * zh * 2.0 * r4 * a2 + i * za * g * 2.0 * r2 * h1,
            m * i + m * r4 * a3 + i * r2 * h4 + r6 * (-h1 * a2 + h4 * a3 + h2 * a1 - h3 * a4)
                - ss * ss
                - r3 * ss * (a4 + h3),
        ];
        let im = [
            0.0,
            2.0 * m * i * g * (zh * g + za),
            -i * g * g * r2 * h1 - m * r4 * a2,
            -2.0 * m * i * za * g
                - 2.0 * m * i * zh
                - m * zh * 2.0 * r4 * a3
                - i * za * g * 2.0 * r2 * h4,
            m * r4 * a2 + i * r2 * h1 + r6 * (h1 * a3 + h4 * a2 - h2 * a4 - h3 * a1)
                - r3 * ss * (a1 + h2),
        ];
        let poly = m_.determinant_polynomial(k, 12.0);
        for j in 0..5 {
            let scale = re
                .iter()
                .chain(im.iter())
                .fold(0.0_f64, |a, b| a.max(b.abs()));
            assert!(
                (poly[j].re - re[j]).abs() < 1e-12 * scale,
                "K {k} Re X^{j}: {} vs {}",
                poly[j].re,
                re[j]
            );
            assert!(
                (poly[j].im - im[j]).abs() < 1e-12 * scale,
                "K {k} Im X^{j}: {} vs {}",
                poly[j].im,
                im[j]
            );
        }
    }
}

/// det A'(K, X) evaluated from the matrix, no polynomial.
fn det(m: &TheodorsenMethod, k: f64, x: f64, w: f64) -> Complex64 {
    let a = m.system_matrix(k, x, w);
    a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)]
}

/// 2-D Newton on (Re det, Im det) = 0 in (K, X) with a finite-difference Jacobian.
fn newton(m: &TheodorsenMethod, mut k: f64, mut x: f64, w: f64) -> (f64, f64) {
    for _ in 0..50 {
        let f = det(m, k, x, w);
        let (hk, hx) = (1e-7 * k, 1e-7 * x);
        let fk = (det(m, k + hk, x, w) - f) / hk;
        let fx = (det(m, k, x + hx, w) - f) / hx;
        // [fk.re fx.re; fk.im fx.im] [dk dx]ᵀ = −[f.re f.im]ᵀ
        let dj = fk.re * fx.im - fx.re * fk.im;
        let dk = (-f.re * fx.im + fx.re * f.im) / dj;
        let dx = (-fk.re * f.im + fk.im * f.re) / dj;
        k += dk;
        x += dx;
        if dk.abs() < 1e-14 * k && dx.abs() < 1e-14 * x {
            break;
        }
    }
    (k, x)
}

#[test]
fn flutter_point_is_a_root_of_the_matrix_determinant() {
    let p = FlatPlate::smartbridge();
    let law = FlapLaw {
        gain: 1.2,
        phase: Phase::PhaseDeg(90.0),
    };
    let cases = [
        (structure(false, false), None),
        (structure(true, false), None),
        (
            structure(true, true),
            Some(ControlLaw::pitch(law, true, false)),
        ),
        (
            structure(true, true),
            Some(ControlLaw::pitch(law, false, true)),
        ),
    ];
    for (s, c) in cases {
        let mut m = TheodorsenMethod::new(s, &p);
        m.control = c;
        let r = m.solve().unwrap();
        let (kf, xf) = (
            r.reduced_frequency.unwrap(),
            r.flutter_frequency_rad_s.unwrap() / 10.94,
        );
        let (kn, xn) = newton(&m, kf * 1.04, xf * 0.98, 12.0);
        assert!((kn - kf).abs() < 1e-7 * kf, "K {kn} vs {kf}");
        assert!((xn - xf).abs() < 1e-7 * xf, "X {xn} vs {xf}");
        assert!((r.flutter_speed_mps.unwrap() - 0.74 * 10.94 * xn / kn).abs() < 1e-6);
    }
}

#[test]
fn heave_input_with_the_equivalent_law_gives_the_same_flutter_point() {
    // In the flutter mode h/(Bα) = r, so α_x = g α equals α_x = (g / r) h/B: the heave law
    // with gain |g/r| and phase −arg(g/r) must flutter at the same point (ch. 12: "controlling
    // the deck using the pitch as input is equivalent to using the heave as input").
    let p = FlatPlate::smartbridge();
    let s = structure(true, true);
    let law = FlapLaw {
        gain: 1.2,
        phase: Phase::PhaseDeg(60.0),
    };
    let mut m = TheodorsenMethod::new(s, &p);
    m.control = Some(ControlLaw::pitch(law, false, true));
    let r = m.solve().unwrap();
    let (kf, wf) = (
        r.reduced_frequency.unwrap(),
        r.flutter_frequency_rad_s.unwrap(),
    );
    let ratio = m.mode_shape(kf, wf / 10.94, wf);
    let g = law.factor(wf) / ratio;
    let heave = ControlLaw {
        input: LawInput::Heave,
        leading: None,
        trailing: Some(FlapLaw {
            // mode_shape is h/(B α): the law's gain is per m of heave
            gain: g.norm() / m.config.width_m,
            phase: Phase::PhaseDeg(-g.arg().to_degrees()),
        }),
    };
    let mut mh = TheodorsenMethod::new(s, &p);
    mh.control = Some(heave);
    let rh = mh.solve().unwrap();
    eprintln!(
        "pitch law: U_f {:.4}; equivalent heave law (gain {:.3}, φ {:.1}°): U_f {:.4}",
        r.flutter_speed_mps.unwrap(),
        g.norm(),
        -g.arg().to_degrees(),
        rh.flutter_speed_mps.unwrap()
    );
    assert!(
        (rh.flutter_speed_mps.unwrap() - r.flutter_speed_mps.unwrap()).abs()
            < 1e-6 * r.flutter_speed_mps.unwrap()
    );
}

#[test]
fn zero_gain_and_fixed_flaps_equal_the_uncontrolled_deck() {
    let p = FlatPlate::smartbridge();
    let s = structure(true, true); // flap inertia has no effect while the flaps do not move
    let u0 = speed(&solve(&p, structure(true, false), &[], None));
    let u1 = speed(&solve(&p, s, &[], None));
    let zero = FlapLaw {
        gain: 0.0,
        phase: Phase::DelayS(0.135),
    };
    let u2 = speed(&solve(
        &p,
        s,
        &[],
        Some(ControlLaw::pitch(zero, true, true)),
    ));
    assert!(
        (u0 - u1).abs() < 1e-9 && (u0 - u2).abs() < 1e-9,
        "{u0} {u1} {u2}"
    );
}

#[test]
fn no_flutter_without_air() {
    let p = FlatPlate::smartbridge();
    let mut m = TheodorsenMethod::new(structure(false, false), &p);
    m.config.air_density_kg_m3 = 1e-9;
    let r = m.solve().unwrap();
    assert!(r.flutter_speed_mps.is_none() && r.crossings.is_empty());
}

#[test]
fn config_serde_and_result_json() {
    let cfg: TheodorsenConfig =
        serde_json::from_str(r#"{"air_density_kg_m3": 1.25, "dropped_derivatives": ["H4", "A4"]}"#)
            .unwrap();
    assert_eq!(cfg.air_density_kg_m3, 1.25);
    assert_eq!(cfg.width_m, 0.74);
    assert_eq!(cfg.dropped_derivatives.len(), 2);
    assert!(serde_json::from_str::<TheodorsenConfig>(r#"{"air_density": 1.25}"#).is_err());
    assert!(
        serde_json::from_str::<TheodorsenConfig>(r#"{"dropped_derivatives": ["H9"]}"#).is_err()
    );
    let c: ControlLaw = serde_json::from_str(
        r#"{"input": "Pitch", "trailing": {"gain": 1.2, "phase": {"DelayS": 0.135}}}"#,
    )
    .unwrap();
    assert_eq!(c.trailing.unwrap().phase, Phase::DelayS(0.135));
    assert!(c.leading.is_none());
    let p = FlatPlate::smartbridge();
    let mut m = TheodorsenMethod::new(structure(false, false), &p);
    m.config = cfg;
    m.control = Some(c);
    let r = m.solve().unwrap();
    let js = serde_json::to_value(&r).unwrap();
    assert_eq!(js["method"], "Theodorsen");
    assert!(js["flutter_speed_mps"].as_f64().unwrap() > 0.0);
    assert!(js["phase_trailing_deg"].as_f64().is_some());
    assert!(js["phase_leading_deg"].is_null());
    // invalid grids are rejected
    let mut bad = TheodorsenMethod::new(structure(false, false), &p);
    bad.config.k_min = 2.0;
    bad.config.k_max = 1.0;
    assert!(bad.solve().is_err());
}
