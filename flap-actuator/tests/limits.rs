//! Limits: voltage ≤ 18 V, current command ≤ 3 A, setpoint clamped at ±30°, angle never past
//! the ±45° hard stop; loop-period checks; anti-windup; encoder quantization.

use flap_actuator::{
    ActuatorError, AntiWindup, DcMotorActuator, DcMotorConfig, FlapActuator, FlapEnvironment,
    PositionGains,
};

#[test]
fn voltage_current_and_angle_limits_hold() {
    let cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_auto_tuned());
    let mut act = DcMotorActuator::new(cfg).unwrap();
    let env = FlapEnvironment {
        wind_mps: 16.0,
        ..Default::default()
    };
    // ±60° square wave at 4 Hz for 1 s: far past the software limit.
    let mut max_meas = 0.0f64;
    for k in 0..1000 {
        let sp = if (k / 125) % 2 == 0 { 1.05 } else { -1.05 };
        let s = act.advance(1e-3, sp, &env).unwrap();
        assert!(s.voltage_v.abs() <= 18.0 + 1e-12);
        assert!(s.current_command_a.abs() <= 3.0 + 1e-12);
        max_meas = max_meas.max(s.reference_angle_rad.abs());
    }
    let e = act.extremes();
    println!("extremes: {e:?}");
    assert!(
        e.voltage_v <= 18.0 + 1e-12 && e.voltage_v > 17.9,
        "voltage {}",
        e.voltage_v
    );
    assert!(
        e.current_command_a <= 3.0 + 1e-12 && e.current_command_a > 2.9,
        "current command {}",
        e.current_command_a
    );
    assert!((e.reference_rad - 30f64.to_radians()).abs() < 1e-12);
    assert!(max_meas <= 30f64.to_radians() + 1e-12);
    assert!(e.angle_rad <= 45f64.to_radians() + 1e-12);
}

#[test]
fn hard_stop_is_inelastic() {
    let cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_auto_tuned());
    let mut act = DcMotorActuator::new(cfg).unwrap();
    // A large reaction torque (10 N m, beyond the motor's ≈ 2.8 N m) drives the flap into the stop.
    let env = FlapEnvironment {
        reaction_torque_nm: 10.0,
        ..Default::default()
    };
    let mut s = act.state();
    for _ in 0..500 {
        s = act.advance(1e-3, 0.0, &env).unwrap();
        assert!(s.angle_rad <= 45f64.to_radians() + 1e-12);
    }
    assert!((s.angle_rad - 45f64.to_radians()).abs() < 1e-12);
    assert_eq!(s.rate_rad_s, 0.0);
    assert!(act.extremes().angle_rad <= 45f64.to_radians() + 1e-12);
}

#[test]
fn plant_step_must_be_a_multiple_of_the_loop_periods() {
    let cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_auto_tuned());
    let mut act = DcMotorActuator::new(cfg).unwrap();
    let env = FlapEnvironment::default();
    for dt in [1.5e-4, 5e-4, 1.0005e-3, 0.0, -1e-3] {
        assert!(
            matches!(
                act.advance(dt, 0.1, &env),
                Err(ActuatorError::StepNotMultiple { .. })
            ),
            "dt {dt} accepted"
        );
    }
    for dt in [1e-3, 2e-3, 5e-3] {
        assert!(act.advance(dt, 0.1, &env).is_ok());
    }
    let mut bad = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_auto_tuned());
    bad.controller.position_period_s = 1.05e-3;
    assert!(DcMotorActuator::new(bad).is_err());
}

/// Integrator clamping: with a long saturating move the plain integrator winds up and the
/// flap overshoots far more than with clamping.
#[test]
fn anti_windup_limits_overshoot() {
    let overshoot = |aw: AntiWindup| {
        let mut cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_auto_tuned());
        cfg.profile = None; // a raw step saturates the current for most of the move
        cfg.controller.anti_windup = aw;
        let mut act = DcMotorActuator::new(cfg).unwrap();
        act.reset_at(-30f64.to_radians());
        let env = FlapEnvironment::default();
        let mut peak = f64::NEG_INFINITY;
        for _ in 0..600 {
            peak = peak.max(
                act.advance(1e-3, 30f64.to_radians(), &env)
                    .unwrap()
                    .angle_rad,
            );
        }
        (peak.to_degrees() - 30.0) / 60.0 * 100.0
    };
    let with = overshoot(AntiWindup::Clamping);
    let without = overshoot(AntiWindup::None);
    println!("overshoot with clamping {with:.2} %, without {without:.2} %");
    assert!(without > with + 1.0);
}

#[test]
fn encoder_quantizes_the_measured_angle() {
    let cfg = DcMotorConfig::seed_test_rig(PositionGains::table_6_2_model_based_0());
    let mut act = DcMotorActuator::new(cfg).unwrap();
    let q = std::f64::consts::TAU / 108_544.0;
    let env = FlapEnvironment::default();
    for k in 0..300 {
        let s = act
            .advance(1e-3, 0.2 * (k as f64 * 0.02).sin(), &env)
            .unwrap();
        let c = s.measured_angle_rad / q;
        assert!((c - c.round()).abs() < 1e-6, "not a whole step: {c}");
    }
    // Within half a step of the angle it was read at (read at the last position-loop tick,
    // so compare in a static hold).
    act.reset_at(0.123456);
    let s = act.state();
    assert!((s.measured_angle_rad - 0.123456).abs() <= 0.5 * q + 1e-15);
}

/// Both SmartBridge presets follow a ±10° 2 Hz sine at 16 m/s (a divergent leading flap and a
/// restoring trailing flap) without reaching the stop.
#[test]
fn smartbridge_presets_track_in_wind() {
    use flap_actuator::Edge;
    for edge in [Edge::Leading, Edge::Trailing] {
        let mut act = DcMotorActuator::new(DcMotorConfig::smartbridge_flap(edge)).unwrap();
        let env = FlapEnvironment {
            wind_mps: 16.0,
            ..Default::default()
        };
        let mut worst = 0.0f64;
        for k in 0..2000 {
            let sp = 10f64.to_radians() * (std::f64::consts::TAU * 2.0 * k as f64 * 1e-3).sin();
            let s = act.advance(1e-3, sp, &env).unwrap();
            if k > 200 {
                worst = worst.max((s.angle_rad - sp).abs());
            }
        }
        println!("{edge:?}: worst tracking error {:.3}°", worst.to_degrees());
        assert!(worst < 1f64.to_radians(), "{edge:?}: {worst}");
        assert!(act.extremes().angle_rad < 12f64.to_radians());
    }
}
