//! The held-environment torque kernel (one `sin_cos` per current-loop tick) against the
//! direct formulas of Eq 6.3–6.8, and the actuator's snapshot / restore.

use flap_actuator::{
    ActuatorError, DcMotorActuator, DcMotorConfig, Edge, FlapActuator, FlapEnvironment,
    GravityTorque, HeldTorque, IdealActuator, LiftModel, Limits, SecondOrderLagActuator,
    SecondOrderLagConfig, WindTorque,
};

/// The flaps' gravity load of these tests.
fn gravity() -> GravityTorque {
    GravityTorque {
        mass_kg: 0.35,
        cg_offset_m: 0.05,
        g_m_s2: 9.81,
    }
}

/// Every edge, lift model, wind, pitch and incidence on a grid of flap angles up to the hard
/// stop and beyond ±90° of flow angle: the kernel equals gravity + wind + constant to 1e-13
/// of the torque scale.
#[test]
fn held_torque_equals_direct_formulas() {
    let g = gravity();
    let mut worst = 0.0f64;
    let mut n = 0usize;
    for edge in [Edge::Leading, Edge::Trailing] {
        for lift in [
            LiftModel::StallSine {
                cl_max: 2.9,
                stall_angle_deg: 30.0,
            },
            LiftModel::StallSine {
                cl_max: 2.5,
                stall_angle_deg: 22.0,
            },
            LiftModel::ThinAirfoil,
        ] {
            let w = WindTorque {
                lift,
                ..WindTorque::seed(0.4, 0.134, edge)
            };
            for wind in [0.0, 7.5, 16.0] {
                for pitch in [-0.1, 0.0, 0.03] {
                    for incidence in [-0.05, 0.0, 0.02] {
                        let env = FlapEnvironment {
                            wind_mps: wind,
                            flow_angle_offset_rad: pitch + incidence,
                            deck_pitch_rad: pitch,
                            reaction_torque_nm: 1e-3,
                        };
                        let k = HeldTorque::new(
                            Some(g),
                            Some(w),
                            edge,
                            env.wind_mps,
                            env.flow_angle_offset_rad,
                            env.deck_pitch_rad,
                            env.reaction_torque_nm,
                        );
                        let scale = g.cg_offset_m * g.mass_kg * g.g_m_s2
                            + w.seed_torque_nm(wind.max(1.0), 0.5).abs();
                        for i in -200..=200 {
                            let a = i as f64 * 1.7e-2; // ±3.4 rad: past the ±90° fallback
                            let direct = g.torque_nm(edge, a, env.deck_pitch_rad)
                                + w.torque_nm(env.wind_mps, a + env.flow_angle_offset_rad)
                                + env.reaction_torque_nm;
                            let err = (k.at(a) - direct).abs() / scale;
                            worst = worst.max(err);
                            n += 1;
                        }
                    }
                }
            }
        }
    }
    println!("{n} points, worst |Δτ| / scale = {worst:.2e}");
    assert!(worst < 1e-13, "{worst}");
}

/// Through a reference angle (`around`: the angle-addition formulas with the Taylor series
/// of the small difference, `sin_cos` beyond ±0.02 rad of it) the kernel equals the direct
/// formulas to 1e-14 of the torque scale, near and far from the reference.
#[test]
fn held_torque_around_a_reference_equals_direct_formulas() {
    let g = gravity();
    let mut worst = 0.0f64;
    for edge in [Edge::Leading, Edge::Trailing] {
        let w = WindTorque::seed(0.4, 0.134, edge);
        let (wind, pitch, offset) = (14.0, 0.03, 0.05);
        let scale = g.cg_offset_m * g.mass_kg * g.g_m_s2 + w.seed_torque_nm(wind, 0.5).abs();
        for r in -10..=10 {
            let a0 = r as f64 * 0.1;
            let k = HeldTorque::new(Some(g), Some(w), edge, wind, offset, pitch, 0.0).around(a0);
            for i in -300..=300 {
                let a = a0 + i as f64 * 5e-4; // ±0.15 rad: both sides of the 0.02 rad switch
                let direct = g.torque_nm(edge, a, pitch) + w.torque_nm(wind, a + offset);
                worst = worst.max((k.at(a) - direct).abs() / scale);
            }
        }
    }
    println!("worst |Δτ| / scale = {worst:.2e}");
    assert!(worst < 1e-14, "{worst}");
}

/// Without gravity or wind the kernel is the constant alone.
#[test]
fn held_torque_without_loads_is_the_constant() {
    let k = HeldTorque::new(None, None, Edge::Trailing, 12.0, 0.1, 0.05, -2e-3);
    for a in [-1.0, 0.0, 0.3, 2.0] {
        assert_eq!(k.at(a), -2e-3);
    }
}

fn drive(a: &mut dyn FlapActuator, from: usize, to: usize) -> Vec<[f64; 8]> {
    (from..to)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let env = FlapEnvironment {
                wind_mps: 9.0,
                flow_angle_offset_rad: 0.02 * (7.0 * t).sin(),
                deck_pitch_rad: 0.02 * (7.0 * t).sin(),
                reaction_torque_nm: 1e-3 * (30.0 * t).cos(),
            };
            let sp = 0.3 * (5.0 * t).sin().signum() * (1.0 - t);
            let s = a.advance(1e-3, sp, &env).unwrap();
            [
                s.angle_rad,
                s.rate_rad_s,
                s.accel_rad_s2,
                s.measured_angle_rad,
                s.reference_angle_rad,
                s.current_a,
                s.current_command_a,
                s.voltage_v,
            ]
        })
        .collect()
}

/// 0 → 0.6 s in one go equals 0 → 0.3 s, snapshot, RON text, restore into a fresh actuator,
/// 0.3 → 0.6 s: bit for bit, for all three models. (RON: its float parsing round-trips
/// exactly; serde_json does so only with its `float_roundtrip` feature.)
#[test]
fn snapshot_restore_continues_bit_for_bit() {
    let makers: [fn() -> Box<dyn FlapActuator>; 3] = [
        || Box::new(DcMotorActuator::new(DcMotorConfig::smartbridge_flap(Edge::Leading)).unwrap()),
        || Box::new(SecondOrderLagActuator::new(SecondOrderLagConfig::new(60.0, 0.7)).unwrap()),
        || Box::new(IdealActuator::new(Limits::default())),
    ];
    for make in makers {
        let mut whole = make();
        let reference = drive(whole.as_mut(), 0, 600);
        let mut first = make();
        let mut got = drive(first.as_mut(), 0, 300);
        let text = ron::to_string(&first.snapshot()).unwrap();
        let mut second = make();
        second.restore(&ron::from_str(&text).unwrap()).unwrap();
        got.extend(drive(second.as_mut(), 300, 600));
        assert_eq!(got, reference, "{text}");
        assert_eq!(second.snapshot(), whole.snapshot());
    }
}

/// A snapshot of one model does not restore another.
#[test]
fn restore_rejects_another_model() {
    let ideal = IdealActuator::new(Limits::default()).snapshot();
    let mut dc = DcMotorActuator::new(DcMotorConfig::smartbridge_flap(Edge::Trailing)).unwrap();
    let e = dc.restore(&ideal).unwrap_err();
    assert!(matches!(e, ActuatorError::SnapshotModel { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "cannot restore a DcMotor actuator from a snapshot of model Ideal"
    );
}
