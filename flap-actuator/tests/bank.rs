//! The actuator bank (eight DC motors in SIMD lanes, or one actuator after another) gives the
//! bits of each actuator advanced on its own.

use flap_actuator::{
    ActuatorBank, ActuatorConfig, DcMotorConfig, Edge, FlapActuator, FlapEnvironment, FlapState,
    LiftModel, Member,
};

/// The SmartBridge's eight flaps (l1..l4, t1..t4), each altered by `tweak(i, config)`.
fn configs(tweak: impl Fn(usize, &mut DcMotorConfig)) -> Vec<ActuatorConfig> {
    (0..8)
        .map(|i| {
            let edge = if i < 4 { Edge::Leading } else { Edge::Trailing };
            let mut c = DcMotorConfig::smartbridge_flap(edge);
            tweak(i, &mut c);
            ActuatorConfig::Full(Box::new(c))
        })
        .collect()
}

/// Drive `steps` steps of `dt_s` with set-point steps and sweeps (into the voltage and current
/// limits and onto the hard stops), wind up to 18 m/s, a pitching deck and reaction torques:
/// the bank and the single actuators must agree bit for bit at every step, also after an
/// actuator is reset from outside every 500 steps. Returns the bank's lane advances.
fn agree(configs: &[ActuatorConfig], steps: usize, dt_s: f64) -> u64 {
    let mut bank = ActuatorBank::new(configs.iter().map(|c| Member::build(c).unwrap()).collect());
    let mut single: Vec<Box<dyn FlapActuator>> =
        configs.iter().map(|c| c.build().unwrap()).collect();
    let n = configs.len();
    let mut out = vec![FlapState::default(); n];
    for k in 0..steps {
        let t = k as f64 * dt_s;
        let envs: Vec<FlapEnvironment> = (0..n)
            .map(|i| {
                let pitch = 0.05 * (3.0 * t + i as f64).sin();
                FlapEnvironment {
                    wind_mps: 18.0 * (0.5 + 0.5 * (0.7 * t).sin()),
                    flow_angle_offset_rad: pitch + 0.02 * (i as f64 - 3.5) / 3.5,
                    deck_pitch_rad: pitch,
                    reaction_torque_nm: 2e-3 * (40.0 * t + i as f64).cos(),
                }
            })
            .collect();
        let setpoints: Vec<f64> = (0..n)
            .map(|i| {
                let phase = t * (2.0 + i as f64 * 0.3);
                // steps of ±1 rad (beyond the limits) alternating with slow sweeps
                if (phase as u64).is_multiple_of(2) {
                    (phase * 7.0).sin().signum()
                } else {
                    0.4 * (phase * 11.0).sin()
                }
            })
            .collect();
        if k % 500 == 250 {
            // an actuator changed from outside between two advances (the lanes keep their
            // state between advances and must take it up again)
            let i = (k / 500) % n;
            bank.get_mut(i).reset();
            single[i].reset();
        }
        bank.advance(dt_s, &setpoints, &envs, &mut out).unwrap();
        for i in 0..n {
            let s = single[i].advance(dt_s, setpoints[i], &envs[i]).unwrap();
            assert_eq!(out[i], s, "flap {i} at step {k}");
            assert_eq!(
                bank.get(i).snapshot(),
                single[i].snapshot(),
                "flap {i} at step {k}"
            );
        }
    }
    bank.lane_advances()
}

/// The SmartBridge's eight motors run in lanes at every step, with the same bits.
#[test]
fn eight_motors_in_lanes_agree_bit_for_bit() {
    assert_eq!(agree(&configs(|_, _| {}), 3000, 1e-3), 3000);
}

/// Advances of several position-loop periods (5 ms: the controller's rate) also run in
/// lanes, with the same bits.
#[test]
fn longer_advances_in_lanes_agree_bit_for_bit() {
    assert_eq!(agree(&configs(|_, _| {}), 600, 5e-3), 600);
}

/// Thin-airfoil lift, no gravity on some flaps, no Coulomb friction or hard stop on others:
/// still in lanes, still the same bits.
#[test]
fn mixed_loads_in_lanes_agree_bit_for_bit() {
    let lanes = agree(
        &configs(|i, c| {
            if i % 2 == 0 {
                c.wind.as_mut().unwrap().lift = LiftModel::ThinAirfoil;
            }
            if i % 3 == 0 {
                c.gravity = None;
            }
            if i == 1 {
                c.wind = None;
                c.motor.coulomb_friction_nm = None;
                c.limits.hard_stop_deg = None;
            }
        }),
        2000,
        1e-3,
    );
    assert_eq!(lanes, 2000);
}

/// A stall angle the lanes do not handle, a bank of seven, a bank with a reduced model,
/// a bank of ideal actuators only and motors with different loop periods are advanced one
/// by one, with the same bits.
#[test]
fn other_banks_agree_bit_for_bit() {
    let stall = configs(|i, c| {
        if i == 5 {
            c.wind.as_mut().unwrap().lift = LiftModel::StallSine {
                cl_max: 2.5,
                stall_angle_deg: 22.0,
            };
        }
    });
    assert_eq!(agree(&stall, 1000, 1e-3), 0);
    assert_eq!(agree(&configs(|_, _| {})[..7], 1000, 1e-3), 0);
    let mut mixed = configs(|_, _| {});
    mixed[2] = ActuatorConfig::Ideal;
    assert_eq!(agree(&mixed, 1000, 1e-3), 0);
    // a bank of ideal actuators only (kept side by side)
    assert_eq!(agree(&vec![ActuatorConfig::Ideal; 8], 1000, 1e-3), 0);
    let periods = configs(|i, c| {
        if i == 0 {
            c.controller.current_period_s = 2e-4;
        }
    });
    assert_eq!(agree(&periods, 1000, 1e-3), 0);
}
