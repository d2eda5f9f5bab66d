//! Serialize–restore of a run: 0 → T in one go equals 0 → T/2, snapshot, RON text, restore
//! into freshly built parts, T/2 → T — bit for bit, with turbulent wind, a safety trip in the
//! second half, a PI controller at 200 Hz and RK4 substeps.

use serde::{Deserialize, Serialize};
use sim_core::{
    ContinuousSystem, Ctx, DiscreteParts, Engine, EngineConfig, EngineSnapshot, Flow,
    IntegratorConfig, Observer, RestoreError, SimError, Snapshot, StopReason, View,
};
use tunnel::safety::{SafetyConfig, SafetySwitch};
use tunnel::wind::{SpanwiseCoherence, TurbulenceConfig, WindConfig, WindField};

/// An oscillator whose damping the wind makes negative (3e-3 U² − 0.05), with a control force
/// and a lag state.
struct Deck;
impl ContinuousSystem for Deck {
    type Input = [f64; 2];
    fn n_states(&self) -> usize {
        3
    }
    fn rhs(&self, _t: f64, x: &[f64], u: &[f64; 2], dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = -120.0 * x[0] + (3e-3 * u[0] * u[0] - 0.05) * x[1] + u[1];
        dx[2] = x[0] - 3.0 * x[2]; // a lag state
    }
}

/// Sensors, a PI controller with a tick counter, the wind and the safety switch.
struct Parts {
    wind: WindField,
    safety: SafetySwitch,
    measured: f64,
    integral: f64,
    ticks: u64,
    u: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PartsState {
    wind: <WindField as Snapshot>::State,
    safety: <SafetySwitch as Snapshot>::State,
    measured: f64,
    integral: f64,
    ticks: u64,
    u: [f64; 2],
}

impl Snapshot for Parts {
    type State = PartsState;
    fn snapshot(&self) -> PartsState {
        PartsState {
            wind: self.wind.snapshot(),
            safety: self.safety.snapshot(),
            measured: self.measured,
            integral: self.integral,
            ticks: self.ticks,
            u: self.u,
        }
    }
    fn restore(&mut self, s: &PartsState) -> Result<(), RestoreError> {
        self.wind.restore(&s.wind)?;
        self.safety.restore(&s.safety)?;
        self.measured = s.measured;
        self.integral = s.integral;
        self.ticks = s.ticks;
        self.u = s.u;
        Ok(())
    }
}

impl DiscreteParts<Deck> for Parts {
    fn sample(&mut self, c: &mut Ctx<'_>, _p: &Deck, x: &[f64]) -> Flow {
        self.measured = x[0];
        let lasers = [x[0]; 4];
        if self.safety.trip().is_none() && self.safety.update(c.step, &lasers) {
            self.wind.switch_off(c.step, c.t_s);
            c.emit("safety_trip", 0.0);
        }
        Flow::Continue
    }
    fn control(&mut self, _c: &mut Ctx<'_>) -> Flow {
        self.ticks += 1;
        self.integral += 0.005 * self.measured;
        self.u[1] = -3.0 * self.measured - 10.0 * self.integral;
        Flow::Continue
    }
    fn actuate(&mut self, c: &mut Ctx<'_>, _p: &Deck, _x: &[f64]) -> Flow {
        self.u[0] = self.wind.sample(c.step, c.t_s).per_section[1].speed_mps;
        Flow::Continue
    }
    fn input(&self) -> &[f64; 2] {
        &self.u
    }
}

fn fresh_parts() -> Parts {
    let wind = WindField::new(WindConfig {
        turbulence: Some(TurbulenceConfig {
            spanwise: SpanwiseCoherence::Independent,
            n_modes: 16,
            ..TurbulenceConfig::tunnel(7)
        }),
        ..WindConfig::uniform(14.0)
    })
    .unwrap();
    Parts {
        wind,
        safety: SafetySwitch::new(&SafetyConfig { threshold_mm: 25.0 }),
        measured: 0.0,
        integral: 0.0,
        ticks: 0,
        u: [0.0; 2],
    }
}

/// Every observed (step, state).
#[derive(Default)]
struct Trace(Vec<(u64, Vec<f64>)>);
impl<P, D> Observer<P, D> for Trace {
    fn on_tick(&mut self, v: &View<'_, P, D>) -> Flow {
        self.0.push((v.step, v.state.to_vec()));
        Flow::Continue
    }
}

fn engine() -> Engine {
    Engine::new(EngineConfig {
        integrator: IntegratorConfig::Rk4 { dt_s: 2.5e-4 },
        ..EngineConfig::smartbridge_default()
    })
    .unwrap()
}

const X0: [f64; 3] = [0.008, 0.0, 0.0];

#[test]
fn run_continued_from_a_snapshot_is_bit_identical() {
    let e = engine();
    let n = 6000; // 6 s
    let mut whole = Trace::default();
    let mut parts = fresh_parts();
    let reference = e.run(&Deck, &mut parts, &X0, n, &mut [&mut whole]).unwrap();
    assert_eq!(reference.reason, StopReason::Completed);
    let trip = parts
        .safety
        .trip()
        .expect("the wind grows the oscillation until the trip");
    assert!(
        trip.step > n / 2,
        "trip in the second half (step {})",
        trip.step
    );

    let mut first = Trace::default();
    let mut p1 = fresh_parts();
    let half = e
        .run(&Deck, &mut p1, &X0, n / 2, &mut [&mut first])
        .unwrap();
    let text = ron::to_string(&e.snapshot(&half, &p1)).unwrap();
    drop(p1);
    let snap: EngineSnapshot<PartsState> = ron::from_str(&text).unwrap();
    let mut p2 = fresh_parts();
    let mut second = Trace::default();
    let rest = e
        .resume(&Deck, &mut p2, &snap, n, &mut [&mut second])
        .unwrap();

    first.0.extend(second.0);
    assert_eq!(first.0.len(), whole.0.len());
    assert_eq!(first.0, whole.0, "observed states differ");
    assert_eq!(rest, reference);
    assert_eq!(p2.snapshot(), parts.snapshot());
    // bit-identical, not merely equal as f64 (−0.0 = 0.0)
    for (a, b) in rest.final_state.iter().zip(&reference.final_state) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
}

#[test]
fn resume_rejects_adaptive_and_bad_snapshots() {
    let e = engine();
    let mut p = fresh_parts();
    let half = e.run(&Deck, &mut p, &X0, 100, &mut []).unwrap();
    let snap = e.snapshot(&half, &p);
    let past = e.resume(&Deck, &mut fresh_parts(), &snap, 50, &mut []);
    assert!(matches!(past, Err(SimError::Snapshot(_))), "{past:?}");
    let short = EngineSnapshot {
        state: vec![0.0; 2],
        ..snap.clone()
    };
    let r = e.resume(&Deck, &mut fresh_parts(), &short, 200, &mut []);
    assert!(matches!(r, Err(SimError::StateLength { .. })), "{r:?}");
    let adaptive = Engine::new(EngineConfig {
        integrator: IntegratorConfig::Adaptive {
            method: Default::default(),
            rtol: 1e-8,
            atol: 1e-10,
            max_steps: 100_000,
        },
        ..EngineConfig::smartbridge_default()
    })
    .unwrap();
    let r = adaptive.resume(&Deck, &mut fresh_parts(), &snap, 200, &mut []);
    let Err(SimError::Snapshot(m)) = r else {
        panic!("{r:?}")
    };
    assert!(m.to_string().contains("RK4"), "{m}");
}
