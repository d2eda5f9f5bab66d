//! Known-answer tests of the exact integrator (`IntegratorConfig::LinearExact`).

use sim_core::{
    ContinuousSystem, Ctx, DiscreteParts, Engine, EngineConfig, Flow, IntegratorConfig, SimError,
    StopReason,
};

/// x'' + 2ζω x' + ω² x = F/m with the force F (N per kg) held: (x, v). The stiffness scale
/// `k_scale` multiplies ω² when the input says so, to exercise a state matrix that changes
/// with the input.
struct Forced {
    omega: f64,
    zeta: f64,
    /// Claims affinity even when it is not (to test the check).
    quadratic: f64,
}

#[derive(Clone, Copy, PartialEq, Debug)]
struct ForceInput {
    force: f64,
    stiffness_scale: f64,
}

impl ContinuousSystem for Forced {
    type Input = ForceInput;
    fn n_states(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &[f64], u: &ForceInput, dx: &mut [f64]) {
        let w2 = self.omega * self.omega * u.stiffness_scale;
        dx[0] = x[1];
        dx[1] = u.force
            - 2.0 * self.zeta * self.omega * x[1]
            - w2 * x[0]
            - self.quadratic * x[1] * x[1].abs();
    }
    fn is_affine_in_state(&self) -> bool {
        true
    }
    fn same_state_matrix(&self, a: &ForceInput, b: &ForceInput) -> bool {
        a.stiffness_scale == b.stiffness_scale
    }
}

impl Forced {
    /// Closed form over `t` from (x0, v0) with force `f` and stiffness ω² s (underdamped).
    fn exact(&self, x0: f64, v0: f64, u: ForceInput, t: f64) -> [f64; 2] {
        let w = self.omega * u.stiffness_scale.sqrt();
        let z = self.zeta * self.omega / w;
        let xs = u.force / (w * w);
        let wd = w * (1.0 - z * z).sqrt();
        let (a, b) = (x0 - xs, (v0 + z * w * (x0 - xs)) / wd);
        let e = (-z * w * t).exp();
        let (s, c) = (wd * t).sin_cos();
        let x = xs + e * (a * c + b * s);
        let v = e * ((-z * w) * (a * c + b * s) + wd * (-a * s + b * c));
        [x, v]
    }
}

/// Holds a force that steps every 7 ms and a stiffness that changes at 0.5 s.
struct Schedule {
    u: ForceInput,
}

fn input_at(step: u64) -> ForceInput {
    ForceInput {
        force: if (step / 7).is_multiple_of(2) {
            3.0
        } else {
            -1.5
        },
        stiffness_scale: if step < 500 { 1.0 } else { 1.7 },
    }
}

impl DiscreteParts<Forced> for Schedule {
    fn actuate(&mut self, c: &mut Ctx<'_>, _p: &Forced, _x: &[f64]) -> Flow {
        self.u = input_at(c.step);
        Flow::Continue
    }
    fn input(&self) -> &ForceInput {
        &self.u
    }
}

fn engine(integrator: IntegratorConfig) -> Engine {
    Engine::new(EngineConfig {
        base_step_s: 1e-3,
        sensor_period_s: 5e-3,
        control_period_s: 5e-3,
        actuator_period_s: 1e-3,
        record_period_s: 5e-3,
        integrator,
    })
    .unwrap()
}

const SYS: Forced = Forced {
    omega: 10.94,
    zeta: 0.02,
    quadratic: 0.0,
};

#[test]
fn exact_steps_match_the_closed_form_through_input_and_matrix_changes() {
    let n = 1000;
    let x0 = [0.02, -0.1];
    let s = engine(IntegratorConfig::LinearExact)
        .run(&SYS, &mut Schedule { u: input_at(0) }, &x0, n, &mut [])
        .unwrap();
    assert_eq!(s.reason, StopReason::Completed);
    // one interval per base step (actuators every step)
    assert_eq!(s.integrator_steps, n);
    // the closed form, interval by interval
    let mut x = x0;
    for k in 0..n {
        x = SYS.exact(x[0], x[1], input_at(k), 1e-3);
    }
    let err = (s.final_state[0] - x[0])
        .abs()
        .max((s.final_state[1] - x[1]).abs() / SYS.omega);
    let scale = x[0].abs().max(x[1].abs() / SYS.omega);
    eprintln!("exact vs closed form after 1 s: {err:e} (scale {scale:e})");
    assert!(err < 1e-12 * scale.max(1e-3), "error {err:e}");

    // RK4 at 1 ms is off by its truncation error, far more than the exact step.
    let r = engine(IntegratorConfig::Rk4 { dt_s: 1e-3 })
        .run(&SYS, &mut Schedule { u: input_at(0) }, &x0, n, &mut [])
        .unwrap();
    let err_rk4 = (r.final_state[0] - x[0]).abs();
    eprintln!("RK4 at 1 ms vs closed form: {err_rk4:e}");
    assert!(
        err_rk4 > 100.0 * err,
        "RK4 {err_rk4:e} against exact {err:e}"
    );
    assert!(err_rk4 < 1e-8, "RK4 {err_rk4:e}");
}

#[test]
fn intervals_longer_than_a_base_step_are_one_exact_step() {
    // Nothing due between the 5 ms ticks: each interval is one step of 5 ms.
    struct Held(ForceInput);
    impl DiscreteParts<Forced> for Held {
        fn input(&self) -> &ForceInput {
            &self.0
        }
    }
    let e = Engine::new(EngineConfig {
        base_step_s: 1e-3,
        sensor_period_s: 5e-3,
        control_period_s: 5e-3,
        actuator_period_s: 5e-3,
        record_period_s: 5e-3,
        integrator: IntegratorConfig::LinearExact,
    })
    .unwrap();
    let u = input_at(0);
    let s = e
        .run(&SYS, &mut Held(u), &[0.0, 0.0], 2000, &mut [])
        .unwrap();
    assert_eq!(s.integrator_steps, 400);
    let ex = SYS.exact(0.0, 0.0, u, 2.0);
    assert!((s.final_state[0] - ex[0]).abs() < 1e-12 * ex[0].abs());
    assert!((s.final_state[1] - ex[1]).abs() < 1e-11 * SYS.omega * ex[0].abs());
}

#[test]
fn a_system_that_is_not_affine_is_refused() {
    // declared not affine: refused before the run
    struct NotDeclared;
    impl ContinuousSystem for NotDeclared {
        type Input = ();
        fn n_states(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], _u: &(), dx: &mut [f64]) {
            dx[0] = -x[0];
        }
    }
    struct NoParts;
    impl DiscreteParts<NotDeclared> for NoParts {
        fn input(&self) -> &() {
            &()
        }
    }
    let err = engine(IntegratorConfig::LinearExact)
        .run(&NotDeclared, &mut NoParts, &[1.0], 10, &mut [])
        .unwrap_err();
    assert!(matches!(err, SimError::NotAffine), "{err:?}");
    assert!(err.to_string().contains("Rk4"), "{err}");

    // declared affine but quadratic in the rate: the probe's check stops the run
    let sys = Forced {
        quadratic: 0.5,
        ..SYS
    };
    let s = engine(IntegratorConfig::LinearExact)
        .run(
            &sys,
            &mut Schedule { u: input_at(0) },
            &[0.0, 0.0],
            10,
            &mut [],
        )
        .unwrap();
    match s.reason {
        StopReason::SolverFailed { step, message, .. } => {
            assert_eq!(step, 0);
            assert!(message.contains("not affine"), "{message}");
        }
        other => panic!("expected a solver failure, got {other:?}"),
    }
}

/// [`Schedule`] with an input revision ([`DiscreteParts::input_revision`]): new when the
/// input changes and, with `spurious`, also every 50th step without a change. With `lie`,
/// the revision stays the same across one change of the input.
struct Revised {
    schedule: Schedule,
    revision: u64,
    spurious: bool,
    lie: bool,
}

impl DiscreteParts<Forced> for Revised {
    fn actuate(&mut self, c: &mut Ctx<'_>, p: &Forced, x: &[f64]) -> Flow {
        let before = self.schedule.u;
        let flow = self.schedule.actuate(c, p, x);
        let changed = self.schedule.u != before && !(self.lie && c.step == 605);
        self.revision += u64::from(changed || (self.spurious && c.step.is_multiple_of(50)));
        flow
    }
    fn input(&self) -> &ForceInput {
        self.schedule.input()
    }
    fn input_revision(&self) -> Option<u64> {
        Some(self.revision)
    }
}

/// The exact integrator with the actuators at the control rate (5 ms).
fn held_engine() -> Engine {
    Engine::new(EngineConfig {
        actuator_period_s: 5e-3,
        ..*engine(IntegratorConfig::LinearExact).config()
    })
    .unwrap()
}

fn revised(spurious: bool, lie: bool) -> Revised {
    Revised {
        schedule: Schedule { u: input_at(0) },
        revision: 0,
        spurious,
        lie,
    }
}

/// With control ticks every 5 steps, the input is held over runs of intervals: the revision
/// skips the compare of the input there and gives the bits of the compare; a new count
/// without a change still gives a correct step, to rounding.
#[test]
fn an_input_revision_gives_the_bits_of_the_compare() {
    let e = held_engine();
    let x0 = [0.02, -0.1];
    let compared = e
        .run(&SYS, &mut Schedule { u: input_at(0) }, &x0, 1000, &mut [])
        .unwrap();
    let with_revision = e
        .run(&SYS, &mut revised(false, false), &x0, 1000, &mut [])
        .unwrap();
    assert_eq!(with_revision.reason, StopReason::Completed);
    assert_eq!(with_revision.final_state, compared.final_state);
    let spurious = e
        .run(&SYS, &mut revised(true, false), &x0, 1000, &mut [])
        .unwrap();
    assert_eq!(spurious.reason, StopReason::Completed);
    for (a, b) in spurious.final_state.iter().zip(&compared.final_state) {
        assert!(
            (a - b).abs() <= 1e-12 * b.abs().max(1e-3),
            "{a} against {b}"
        );
    }
}

/// A revision that stays the same across a change of the input is caught (debug builds).
#[cfg(debug_assertions)]
#[test]
#[should_panic(expected = "the input changed without a new input revision")]
fn a_revision_that_misses_a_change_is_caught() {
    let _ = held_engine().run(
        &SYS,
        &mut revised(false, true),
        &[0.02, -0.1],
        1000,
        &mut [],
    );
}
