//! Fig 6.5: static external torque against the flap angle (gravity cos-shaped; wind with
//! stall at ±30°), and the seed's way of measuring it: the holding current of the motor.

use flap_actuator::{
    DcMotorActuator, DcMotorConfig, Edge, FlapActuator, FlapEnvironment, LiftModel, PositionGains,
    WindTorque,
};

fn sweep_deg() -> Vec<f64> {
    (-450..=450).map(|i| i as f64 * 0.1).collect()
}

#[test]
fn wind_torque_peaks_at_stall_and_does_not_grow_past_it() {
    let w = WindTorque::seed(0.4, 0.134, Edge::Leading);
    let tau: Vec<(f64, f64)> = sweep_deg()
        .into_iter()
        .map(|d| (d, w.seed_torque_nm(16.0, d.to_radians())))
        .collect();
    // Odd in the angle.
    for (d, t) in &tau {
        let m = w.seed_torque_nm(16.0, (-d).to_radians());
        assert!((t + m).abs() < 1e-12, "not odd at {d}°");
    }
    let (peak_deg, peak) =
        tau.iter()
            .filter(|(d, _)| *d >= 0.0)
            .fold(
                (0.0, 0.0),
                |acc, &(d, t)| if t > acc.1 { (d, t) } else { acc },
            );
    println!("wind torque peak {peak:.3} N m at {peak_deg:.1}° (16 m/s)");
    assert!((28.0..=34.0).contains(&peak_deg), "peak at {peak_deg}°");
    // Monotonic rise up to the peak, no growth beyond it.
    for pair in tau.windows(2) {
        let ((d0, t0), (_, t1)) = (pair[0], pair[1]);
        if d0 >= 0.0 && d0 < peak_deg - 0.05 {
            assert!(t1 > t0, "not rising at {d0}°");
        }
        if d0 >= peak_deg {
            assert!(t1 <= t0 + 1e-12, "grows past the stall at {d0}°");
        }
    }
    // The peak sits where the seed fitted C_Lθs: τ(30°) = r_W q A (2.9 cos 30° + 2.0 sin² 30°).
    let qa = 0.5 * 1.3 * 16.0 * 16.0 * 0.4 * 0.134;
    let r_w = 0.75 * 0.134 - 0.019;
    let expect = r_w * qa * (2.9 * 30f64.to_radians().cos() + 2.0 * 0.25);
    assert!((w.seed_torque_nm(16.0, 30f64.to_radians()) - expect).abs() < 1e-12);
    // Thin-airfoil theory (Eq 6.6) has no stall: it keeps growing up to the hard stop.
    let thin = WindTorque {
        lift: LiftModel::ThinAirfoil,
        ..w
    };
    let t30 = thin.seed_torque_nm(16.0, 30f64.to_radians());
    let t45 = thin.seed_torque_nm(16.0, 45f64.to_radians());
    assert!(t45 > t30);
    // C_L never turns negative for positive angles (fully separated beyond 2 θ_s).
    for d in 0..=90 {
        assert!(w.lift.cl((d as f64).to_radians()) >= 0.0);
    }
    // Wind torque scales with U².
    let r = w.seed_torque_nm(8.0, 0.3) / w.seed_torque_nm(16.0, 0.3);
    assert!((r - 0.25).abs() < 1e-12);
}

#[test]
fn wind_torque_signs_follow_the_hinge_position() {
    // Trailing flap (hinge upwind of the aerodynamic centre): restoring.
    let t = WindTorque::seed(0.4, 0.139, Edge::Trailing);
    assert!(t.torque_nm(16.0, 0.2) < 0.0 && t.torque_nm(16.0, -0.2) > 0.0);
    // Leading flap (hinge downwind of it): divergent.
    let l = WindTorque::seed(0.4, 0.139, Edge::Leading);
    assert!(l.torque_nm(16.0, 0.2) > 0.0 && l.torque_nm(16.0, -0.2) < 0.0);
}

#[test]
fn gravity_torque_is_cos_shaped() {
    let cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_auto_tuned());
    let g = cfg.gravity.unwrap();
    let t0 = g.torque_nm(Edge::Trailing, 0.0, 0.0);
    assert!((t0 - 0.27 * 0.045 * 9.81).abs() < 1e-12);
    for d in sweep_deg() {
        let a = d.to_radians();
        let t = g.torque_nm(Edge::Trailing, a, 0.0);
        assert!((t / t0 - a.cos()).abs() < 1e-12);
        assert!(t <= t0 + 1e-15, "gravity torque largest at 0°");
        // A leading flap is pulled the other way.
        assert!((g.torque_nm(Edge::Leading, a, 0.0) + t).abs() < 1e-12);
    }
    // Deck pitch adds to the flap's absolute angle.
    let t = g.torque_nm(Edge::Trailing, 0.1, 0.05);
    assert!((t / t0 - 0.15f64.cos()).abs() < 1e-12);
}

/// §6.3.2–6.3.3: holding a static angle, the motor torque K_t I_A N balances the external
/// torque. The full model's holding current reproduces the torque model to within the
/// Coulomb friction τ_F N (which can hold part of the load).
#[test]
fn holding_current_measures_the_static_torque() {
    let cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_model_based_16());
    let kt = cfg.motor.torque_constant_nm_per_a;
    let n = cfg.gear.ratio;
    let tol = cfg.motor.coulomb_friction_nm.unwrap() * n + 1e-3;
    let mut act = DcMotorActuator::new(cfg).unwrap();
    let env = FlapEnvironment {
        wind_mps: 16.0,
        ..Default::default()
    };
    for d in [-30.0f64, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0] {
        let a = d.to_radians();
        act.reset_at(a);
        for _ in 0..1000 {
            act.advance(1e-3, a, &env).unwrap();
        }
        // Mean over 0.5 s (1536 samples per angle in the seed; the encoder makes the loop
        // hunt by a few steps).
        let (mut motor, mut ext, mut s) = (0.0, 0.0, act.state());
        for _ in 0..500 {
            s = act.advance(1e-3, a, &env).unwrap();
            motor += kt * s.current_a * n / 500.0;
            ext += act.external_torque_nm(s.angle_rad, &env) / 500.0;
        }
        println!("{d:6.1}°: motor {motor:8.4} N m, external {ext:8.4} N m");
        assert!(
            (s.angle_rad - a).abs() < 0.05f64.to_radians(),
            "did not hold {d}°"
        );
        assert!(
            (motor + ext).abs() <= tol,
            "at {d}°: motor {motor}, ext {ext}"
        );
    }
}
