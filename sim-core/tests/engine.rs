//! Known-answer tests of the engine, RK4 and the diffsol reference solver.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use sim_core::{
    AdaptiveMethod, ContinuousSystem, Ctx, DiscreteParts, Engine, EngineConfig, Event, Flow,
    IntegratorConfig, Observer, Phase, RunSummary, SimError, StopReason, View,
};

// ---------------------------------------------------------------------------------------
// Systems

/// x'' + 2ζω x' + ω² x = 0 as (x, v). Table 10.2 heave mode: ω_h = 10.94 rad/s, ζ_h = 0.0031.
struct Oscillator {
    omega: f64,
    zeta: f64,
}

impl ContinuousSystem for Oscillator {
    type Input = ();
    fn n_states(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &[f64], _u: &(), dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = -2.0 * self.zeta * self.omega * x[1] - self.omega * self.omega * x[0];
    }
}

impl Oscillator {
    /// Closed form from x(0) = x0, v(0) = 0 (underdamped).
    fn exact(&self, x0: f64, t: f64) -> [f64; 2] {
        let (w, z) = (self.omega, self.zeta);
        let wd = w * (1.0 - z * z).sqrt();
        let e = (-z * w * t).exp();
        let (s, c) = (wd * t).sin_cos();
        let x = x0 * e * (c + z * w / wd * s);
        let v = -x0 * e * (w * w / wd) * s;
        [x, v]
    }
}

/// A DC motor: L di/dt = V − R i − K ω, J dω/dt = K i − b ω. Electrical time constant
/// L/R = 0.1 ms against a 40 ms mechanical one: stiff.
#[derive(Clone, Copy)]
struct Motor {
    r: f64,
    l: f64,
    k: f64,
    j: f64,
    b: f64,
}

const MOTOR: Motor = Motor {
    r: 1.0,
    l: 1e-4,
    k: 0.05,
    j: 1e-4,
    b: 1e-5,
};

impl ContinuousSystem for Motor {
    type Input = f64; // voltage, V
    fn n_states(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &[f64], v: &f64, dx: &mut [f64]) {
        dx[0] = (v - self.r * x[0] - self.k * x[1]) / self.l;
        dx[1] = (self.k * x[0] - self.b * x[1]) / self.j;
    }
}

/// A 200 Hz proportional speed controller with a square-wave reference (10 rad/s, sign
/// flipping every 0.1 s): samples ω, computes V, holds it.
struct SpeedLoop {
    kp: f64,
    omega_meas: f64,
    voltage: f64,
}

impl DiscreteParts<Motor> for SpeedLoop {
    fn sample(&mut self, _c: &mut Ctx<'_>, _p: &Motor, x: &[f64]) -> Flow {
        self.omega_meas = x[1];
        Flow::Continue
    }
    fn control(&mut self, c: &mut Ctx<'_>) -> Flow {
        let reference = if (c.step / 100).is_multiple_of(2) {
            10.0
        } else {
            -10.0
        };
        self.voltage = self.kp * (reference - self.omega_meas);
        Flow::Continue
    }
    fn input(&self) -> &f64 {
        &self.voltage
    }
}

struct NoParts;
impl<P: ContinuousSystem<Input = ()>> DiscreteParts<P> for NoParts {
    fn input(&self) -> &() {
        &()
    }
}

/// Records the state at every observer tick and the summary.
#[derive(Default)]
struct Recorder {
    ticks: Vec<(u64, f64, Vec<f64>)>,
    events: Vec<Event>,
    finished: Vec<RunSummary>,
}

impl<P, D> Observer<P, D> for Recorder {
    fn on_tick(&mut self, v: &View<'_, P, D>) -> Flow {
        self.ticks.push((v.step, v.t_s, v.state.to_vec()));
        Flow::Continue
    }
    fn on_event(&mut self, e: &Event) {
        self.events.push(*e);
    }
    fn on_finish(&mut self, s: &RunSummary) {
        self.finished.push(s.clone());
    }
}

fn cfg(base: f64, integrator: IntegratorConfig) -> EngineConfig {
    EngineConfig {
        base_step_s: base,
        sensor_period_s: 5e-3,
        control_period_s: 5e-3,
        actuator_period_s: base,
        record_period_s: 5e-3,
        integrator,
    }
}

fn run_oscillator(base: f64, dt: f64, t_end: f64) -> (RunSummary, Oscillator) {
    let osc = Oscillator {
        omega: 10.94,
        zeta: 0.0031,
    };
    let e = Engine::new(EngineConfig {
        record_period_s: base,
        sensor_period_s: base,
        control_period_s: base,
        ..cfg(base, IntegratorConfig::Rk4 { dt_s: dt })
    })
    .unwrap();
    let n = e.schedule().steps_for(t_end).unwrap();
    let s = e
        .run(&osc, &mut NoParts, &[0.025, 0.0], n, &mut [])
        .unwrap();
    (s, osc)
}

// ---------------------------------------------------------------------------------------

#[test]
fn rk4_damped_oscillator_matches_closed_form() {
    // Table 10.2 heave mode, 25 mm release, 10 s at the production step of 1 ms.
    let (s, osc) = run_oscillator(1e-3, 1e-3, 10.0);
    assert_eq!(s.reason, StopReason::Completed);
    assert_eq!(s.steps, 10_000);
    assert_eq!(s.integrator_steps, 10_000);
    let ex = osc.exact(0.025, 10.0);
    let err = (s.final_state[0] - ex[0]).abs();
    let errv = (s.final_state[1] - ex[1]).abs();
    // RK4's phase error on an oscillator is ω t (ω h)^4 / 120 = 1.3e-8 rad after 10 s; times
    // the remaining amplitude 17.8 mm this bounds the error by 2.3e-10 m (measured 1.2e-10 m).
    assert!(err < 3e-10, "x error {err:e}");
    assert!(errv < 3e-9, "v error {errv:e}");
}

#[test]
fn rk4_is_fourth_order_and_step_halving_converges() {
    // coarse steps so that the truncation error is far above round-off
    let t_end = 5.0;
    let (a, osc) = run_oscillator(0.02, 0.02, t_end);
    let (b, _) = run_oscillator(0.02, 0.01, t_end);
    let (c, _) = run_oscillator(0.02, 0.005, t_end);
    let ex = osc.exact(0.025, t_end);
    let e =
        |s: &RunSummary| (s.final_state[0] - ex[0]).hypot((s.final_state[1] - ex[1]) / osc.omega);
    let (ea, eb, ec) = (e(&a), e(&b), e(&c));
    let r1 = ea / eb;
    let r2 = eb / ec;
    eprintln!("RK4 errors {ea:e} {eb:e} {ec:e}, ratios {r1:.3} {r2:.3}");
    // 4th order: each halving divides the error by 2^4 = 16
    assert!((14.0..18.0).contains(&r1), "ratio {r1} ({ea:e} / {eb:e})");
    assert!((14.0..18.0).contains(&r2), "ratio {r2} ({eb:e} / {ec:e})");
    // at the production step, halving changes the result by less than 2e-10 m after 5 s
    // (25 mm release; measured 1.2e-10 m, i.e. 5e-9 relative)
    let (d1, _) = run_oscillator(1e-3, 1e-3, t_end);
    let (d2, _) = run_oscillator(1e-3, 5e-4, t_end);
    let change = (d1.final_state[0] - d2.final_state[0]).abs();
    eprintln!("halving change {change:e}");
    assert!(change < 2e-10, "halving changed x by {change:e}");
}

#[test]
fn adaptive_damped_oscillator_matches_closed_form() {
    let osc = Oscillator {
        omega: 13.89,
        zeta: 0.014,
    };
    for method in [
        AdaptiveMethod::Bdf,
        AdaptiveMethod::Esdirk34,
        AdaptiveMethod::TrBdf2,
    ] {
        let e = Engine::new(cfg(
            5e-3,
            IntegratorConfig::Adaptive {
                method,
                rtol: 1e-9,
                atol: 1e-12,
                max_steps: 1_000_000,
            },
        ))
        .unwrap();
        let mut rec = Recorder::default();
        let s = e
            .run(&osc, &mut NoParts, &[0.025, 0.0], 400, &mut [&mut rec])
            .unwrap();
        assert_eq!(s.reason, StopReason::Completed, "{method:?}");
        let mut worst: f64 = 0.0;
        for (_, t, x) in &rec.ticks {
            worst = worst.max((x[0] - osc.exact(0.025, *t)[0]).abs());
        }
        eprintln!("{method:?}: worst {worst:e}, {} steps", s.integrator_steps);
        // 2 s, 25 mm: within 1e-7 m (4e-6 relative) everywhere
        assert!(worst < 1e-7, "{method:?}: worst {worst:e}");
    }
}

fn run_motor(integrator: IntegratorConfig, base: f64) -> (RunSummary, Recorder) {
    let e = Engine::new(cfg(base, integrator)).unwrap();
    let mut parts = SpeedLoop {
        kp: 0.1,
        omega_meas: 0.0,
        voltage: 0.0,
    };
    let n = e.schedule().steps_for(0.5).unwrap();
    let mut rec = Recorder::default();
    let s = e
        .run(&MOTOR, &mut parts, &[0.0, 0.0], n, &mut [&mut rec])
        .unwrap();
    (s, rec)
}

#[test]
fn rk4_and_bdf_agree_on_stiff_motor_with_200hz_zoh() {
    let (a, ra) = run_motor(IntegratorConfig::Rk4 { dt_s: 2.5e-5 }, 1e-3);
    let (b, rb) = run_motor(
        IntegratorConfig::Adaptive {
            method: AdaptiveMethod::Bdf,
            rtol: 1e-8,
            atol: 1e-10,
            max_steps: 1_000_000,
        },
        1e-3,
    );
    assert_eq!(a.reason, StopReason::Completed);
    assert_eq!(b.reason, StopReason::Completed);
    assert_eq!(ra.ticks.len(), rb.ticks.len());
    assert_eq!(ra.ticks.len(), 101);
    // the response is non-trivial: speed reaches several rad/s
    let peak = ra.ticks.iter().map(|t| t.2[1].abs()).fold(0.0, f64::max);
    assert!(peak > 5.0, "peak {peak}");
    let mut worst = [0.0f64; 2];
    for (x, y) in ra.ticks.iter().zip(&rb.ticks) {
        assert_eq!(x.0, y.0);
        for (i, w) in worst.iter_mut().enumerate() {
            *w = w.max((x.2[i] - y.2[i]).abs());
        }
    }
    eprintln!(
        "RK4 vs BDF worst {worst:?}, BDF steps {}",
        b.integrator_steps
    );
    // current (≈ A) and speed (≈ 10 rad/s) agree to 1e-6 absolute at every 5 ms tick
    assert!(worst[0] < 1e-6 && worst[1] < 1e-6, "worst {worst:?}");
}

/// x' = u with u set at 200 Hz control ticks to the tick index: exact sum under ZOH.
struct Integrator1;
impl ContinuousSystem for Integrator1 {
    type Input = f64;
    fn n_states(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, _x: &[f64], u: &f64, dx: &mut [f64]) {
        dx[0] = *u;
    }
    fn is_affine_in_state(&self) -> bool {
        true
    }
}
struct TickCounter {
    u: f64,
    log: Rc<RefCell<Vec<(u64, &'static str)>>>,
}
impl DiscreteParts<Integrator1> for TickCounter {
    fn sample(&mut self, c: &mut Ctx<'_>, _p: &Integrator1, _x: &[f64]) -> Flow {
        self.log.borrow_mut().push((c.step, "sample"));
        Flow::Continue
    }
    fn control(&mut self, c: &mut Ctx<'_>) -> Flow {
        self.log.borrow_mut().push((c.step, "control"));
        self.u = (c.step / 5) as f64;
        c.emit("tick", self.u);
        Flow::Continue
    }
    fn actuate(&mut self, c: &mut Ctx<'_>, _p: &Integrator1, _x: &[f64]) -> Flow {
        self.log.borrow_mut().push((c.step, "actuate"));
        Flow::Continue
    }
    fn input(&self) -> &f64 {
        &self.u
    }
}
struct LogObserver(Rc<RefCell<Vec<(u64, &'static str)>>>);
impl<P, D> Observer<P, D> for LogObserver {
    fn on_tick(&mut self, v: &View<'_, P, D>) -> Flow {
        self.0.borrow_mut().push((v.step, "observe"));
        Flow::Continue
    }
}

#[test]
fn ordering_rates_and_zero_order_hold() {
    for integrator in [
        IntegratorConfig::Rk4 { dt_s: 1e-3 },
        IntegratorConfig::Adaptive {
            method: AdaptiveMethod::Bdf,
            rtol: 1e-10,
            atol: 1e-12,
            max_steps: 100_000,
        },
    ] {
        let log = Rc::new(RefCell::new(Vec::new()));
        let e = Engine::new(EngineConfig {
            actuator_period_s: 2e-3,
            ..cfg(1e-3, integrator)
        })
        .unwrap();
        let mut parts = TickCounter {
            u: 0.0,
            log: log.clone(),
        };
        let mut obs = LogObserver(log.clone());
        let mut rec = Recorder::default();
        let s = e
            .run(
                &Integrator1,
                &mut parts,
                &[0.0],
                100,
                &mut [&mut obs, &mut rec],
            )
            .unwrap();
        assert_eq!(s.reason, StopReason::Completed);
        // ZOH: x(0.1 s) = Σ_{k=0}^{19} k · 5 ms = 190 · 0.005 = 0.95
        assert!(
            (s.final_state[0] - 0.95).abs() < 1e-9,
            "{}",
            s.final_state[0]
        );
        let log = log.borrow();
        let expect: Vec<(u64, &str)> = vec![
            (0, "observe"),
            (0, "sample"),
            (0, "control"),
            (0, "actuate"),
            (2, "actuate"),
            (4, "actuate"),
            (5, "observe"),
            (5, "sample"),
            (5, "control"),
            (6, "actuate"),
        ];
        assert_eq!(&log[..expect.len()], &expect[..]);
        assert_eq!(log.iter().filter(|e| e.1 == "observe").count(), 21);
        assert_eq!(log.iter().filter(|e| e.1 == "control").count(), 20);
        assert_eq!(log.iter().filter(|e| e.1 == "actuate").count(), 50);
        assert_eq!(rec.events.len(), 20);
        assert_eq!(rec.events[3].step, 15);
        assert_eq!(rec.events[3].phase, Phase::Control);
        assert_eq!(rec.events[3].value, 3.0);
        assert_eq!(rec.finished.len(), 1);
    }
}

#[test]
fn two_runs_are_bit_identical() {
    for integrator in [
        IntegratorConfig::Rk4 { dt_s: 2.5e-5 },
        IntegratorConfig::Adaptive {
            method: AdaptiveMethod::Bdf,
            rtol: 1e-6,
            atol: 1e-9,
            max_steps: 1_000_000,
        },
    ] {
        let (a, ra) = run_motor(integrator, 1e-3);
        let (b, rb) = run_motor(integrator, 1e-3);
        assert_eq!(a.steps, b.steps);
        let bits = |r: &Recorder| -> Vec<u64> {
            r.ticks
                .iter()
                .flat_map(|t| t.2.iter().map(|v| v.to_bits()).chain([t.1.to_bits()]))
                .collect()
        };
        assert_eq!(bits(&ra), bits(&rb));
    }
}

/// Injects a NaN input at step 37.
struct NanAt {
    u: f64,
}
impl DiscreteParts<Integrator1> for NanAt {
    fn actuate(&mut self, c: &mut Ctx<'_>, _p: &Integrator1, _x: &[f64]) -> Flow {
        if c.step == 37 {
            self.u = f64::NAN;
        }
        Flow::Continue
    }
    fn input(&self) -> &f64 {
        &self.u
    }
}

#[test]
fn early_stop_on_nan_is_reported_to_observers() {
    for integrator in [
        IntegratorConfig::Rk4 { dt_s: 1e-3 },
        IntegratorConfig::Adaptive {
            method: AdaptiveMethod::Bdf,
            rtol: 1e-6,
            atol: 1e-9,
            max_steps: 100_000,
        },
        IntegratorConfig::LinearExact,
    ] {
        let e = Engine::new(cfg(1e-3, integrator)).unwrap();
        let mut rec = Recorder::default();
        let s = e
            .run(
                &Integrator1,
                &mut NanAt { u: 1.0 },
                &[0.0],
                1000,
                &mut [&mut rec],
            )
            .unwrap();
        let expect_step = match integrator {
            IntegratorConfig::Rk4 { .. } => 38,
            // both see the non-finite input before stepping: reported at the interval's start
            IntegratorConfig::Adaptive { .. } | IntegratorConfig::LinearExact => 37,
        };
        assert_eq!(
            s.reason,
            StopReason::NonFinite {
                step: expect_step,
                t_s: expect_step as f64 * 1e-3,
                index: 0
            },
            "{integrator:?}"
        );
        assert_eq!(rec.finished.len(), 1);
        assert_eq!(rec.finished[0].reason, s.reason);
        // no tick after the blow-up
        assert!(rec.ticks.iter().all(|t| t.0 <= 35));
    }
}

/// dx/dt = x²: blows up at t = 1/x0.
struct Blowup;
impl ContinuousSystem for Blowup {
    type Input = ();
    fn n_states(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, x: &[f64], _u: &(), dx: &mut [f64]) {
        dx[0] = x[0] * x[0];
    }
}

#[test]
fn blow_up_stops_the_run_near_the_singularity() {
    let e = Engine::new(cfg(1e-3, IntegratorConfig::Rk4 { dt_s: 1e-3 })).unwrap();
    let s = e.run(&Blowup, &mut NoParts, &[1.0], 5000, &mut []).unwrap();
    match s.reason {
        StopReason::NonFinite { step, index, .. } => {
            assert_eq!(index, 0);
            // the exact solution 1/(1 − t) is singular at t = 1 s
            assert!((1000..1100).contains(&step), "step {step}");
        }
        r => panic!("{r:?}"),
    }
}

/// Requests a stop from the controller at step 50 and sets the interrupt flag at 20 if asked.
struct Stopper {
    flag: Option<Arc<AtomicBool>>,
    u: f64,
}
impl DiscreteParts<Integrator1> for Stopper {
    fn control(&mut self, c: &mut Ctx<'_>) -> Flow {
        if c.step == 20
            && let Some(f) = &self.flag
        {
            f.store(true, Ordering::Relaxed);
        }
        if c.step == 50 {
            return Flow::Stop("enough".into());
        }
        Flow::Continue
    }
    fn input(&self) -> &f64 {
        &self.u
    }
}

#[test]
fn requested_stop_and_interrupt() {
    let e = Engine::new(cfg(1e-3, IntegratorConfig::Rk4 { dt_s: 1e-3 })).unwrap();
    let mut rec = Recorder::default();
    let s = e
        .run(
            &Integrator1,
            &mut Stopper { flag: None, u: 1.0 },
            &[0.0],
            1000,
            &mut [&mut rec],
        )
        .unwrap();
    assert_eq!(
        s.reason,
        StopReason::Requested {
            step: 50,
            t_s: 0.05,
            phase: Phase::Control,
            reason: "enough".into()
        }
    );
    assert_eq!(rec.finished.len(), 1);
    assert!((s.final_state[0] - 0.05).abs() < 1e-12);

    let flag = Arc::new(AtomicBool::new(false));
    let e = e.with_interrupt(flag.clone());
    let mut rec = Recorder::default();
    let s = e
        .run(
            &Integrator1,
            &mut Stopper {
                flag: Some(flag),
                u: 1.0,
            },
            &[0.0],
            1000,
            &mut [&mut rec],
        )
        .unwrap();
    // set during step 20's controller tick, seen when step 21 begins
    assert_eq!(
        s.reason,
        StopReason::Interrupted {
            step: 21,
            t_s: 0.021
        }
    );
    assert_eq!(rec.finished[0].reason, s.reason);
}

#[test]
fn configuration_errors() {
    let bad = EngineConfig {
        sensor_period_s: 4.5e-3,
        ..EngineConfig::smartbridge_default()
    };
    let e = Engine::new(bad).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::NonIntegerRatio {
                what: "sensor_period_s",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("integer multiple"));
    let bad = EngineConfig {
        integrator: IntegratorConfig::Rk4 { dt_s: 0.3e-3 },
        ..EngineConfig::smartbridge_default()
    };
    assert!(Engine::new(bad).is_err());
    let e = Engine::new(EngineConfig::smartbridge_default()).unwrap();
    assert_eq!(e.schedule().sample_every, 5);
    assert_eq!(e.schedule().steps_for(6.0).unwrap(), 6000);
    assert!(e.schedule().steps_for(6.0005).is_err());
    let err = e.run(
        &Integrator1,
        &mut NanAt { u: 0.0 },
        &[0.0, 1.0],
        10,
        &mut [],
    );
    let err = err.unwrap_err();
    assert!(
        matches!(
            err,
            SimError::StateLength {
                expected: 1,
                got: 2
            }
        ),
        "{err:?}"
    );
}

#[test]
fn engine_config_from_ron() {
    let text = "(base_step_s: 0.001, sensor_period_s: 0.005, control_period_s: 0.005, \
                actuator_period_s: 0.001, record_period_s: 0.005, \
                integrator: Adaptive(rtol: 1e-6, atol: 1e-9))";
    let c: EngineConfig = ron::from_str(text).unwrap();
    assert_eq!(
        c.integrator,
        IntegratorConfig::Adaptive {
            method: AdaptiveMethod::Bdf,
            rtol: 1e-6,
            atol: 1e-9,
            max_steps: 10_000_000
        }
    );
    let text = "(base_step_s: 0.001, sensor_period_s: 0.005, control_period_s: 0.005, \
                actuator_period_s: 0.001, record_period_s: 0.005, \
                integrator: Rk4(dt_s: 0.001, order: 4))";
    let e = ron::from_str::<EngineConfig>(text).unwrap_err().to_string();
    assert!(e.contains("order"), "{e}");
}
