//! Serialize–restore of the whole SmartBridge rig (issue 8): for bundled scenarios, 0 → T in
//! one go equals 0 → T/2, `Engine::snapshot` of the deck and `RigParts`, RON text, a deck,
//! parts and engine built afresh from the scenario, `resume` T/2 → T. Compared bit for bit:
//! the final state (f64 bits), every recorded frame after T/2 (`run::frame`, compared through
//! `{:?}`, which prints each f64 as its shortest round-trip text, so equal text is equal bits,
//! −0.0 included), the run summary and the parts' state at T.

use controllers::{BoardInputs, ControlError, Controller, FlapSetpoints};
use plant::effects::Effect;
use scenarios::schema::Scenario;
use sim_core::StopReason;
use sim_core::engine::Engine;
use sim_core::snapshot::{EngineSnapshot, Snapshot};
use sim_core::system::{Flow, Observer, View};
use tunnel::wind::TurbulenceConfig;

use rig::build;
use rig::run::frame;
use rig::{DeckPlant, RigParts, RigState};

const T_S: f64 = 4.0;

fn scenario(name: &str) -> Scenario {
    let path = format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut s: Scenario = scenarios::load_validated(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
    s.run.duration_s = T_S;
    s
}

/// Every recorded frame, as text.
#[derive(Default)]
struct Frames(Vec<String>);
impl Observer<DeckPlant, RigParts> for Frames {
    fn on_tick(&mut self, v: &View<'_, DeckPlant, RigParts>) -> Flow {
        self.0.push(format!("{:?}", frame(v)));
        Flow::Continue
    }
}

struct Built {
    plant: DeckPlant,
    parts: RigParts,
    x0: Vec<f64>,
    engine: Engine,
    n: u64,
}

fn build_all(s: &Scenario) -> Built {
    let (deck, _) = build::deck(s).unwrap();
    let x0 = build::initial_state(s, &deck).unwrap();
    let plant = DeckPlant { deck };
    let parts = build::parts(s, &plant).unwrap();
    let engine = Engine::new(s.run.engine).unwrap();
    let n = engine.schedule().steps_for(s.run.duration_s).unwrap();
    Built {
        plant,
        parts,
        x0,
        engine,
        n,
    }
}

/// Runs `s` both ways and compares; returns the parts' state at T of the uninterrupted run.
fn check_continues_identically(s: &Scenario) -> RigState {
    let mut a = build_all(s);
    let mut whole = Frames::default();
    let reference = a
        .engine
        .run(&a.plant, &mut a.parts, &a.x0, a.n, &mut [&mut whole])
        .unwrap();
    assert_eq!(reference.reason, StopReason::Completed, "{}", s.name);

    let mut b = build_all(s);
    let half_n = a.n / 2;
    let mut first = Frames::default();
    let half = b
        .engine
        .run(&b.plant, &mut b.parts, &b.x0, half_n, &mut [&mut first])
        .unwrap();
    let snap = b.engine.snapshot(&half, &b.parts);
    let text = ron::to_string(&snap).unwrap();
    drop(b);
    let snap: EngineSnapshot<RigState> = ron::from_str(&text).unwrap();

    let mut c = build_all(s);
    let mut second = Frames::default();
    let rest = c
        .engine
        .resume(&c.plant, &mut c.parts, &snap, c.n, &mut [&mut second])
        .unwrap();

    assert!(
        second.0.len() > 100,
        "{}: {} frames",
        s.name,
        second.0.len()
    );
    assert_eq!(first.0.len() + second.0.len(), whole.0.len(), "{}", s.name);
    let (before, after) = whole.0.split_at(first.0.len());
    assert_eq!(before, &first.0[..], "{}: first half", s.name);
    for (k, (x, y)) in after.iter().zip(&second.0).enumerate() {
        assert_eq!(x, y, "{}: frame {k} after T/2", s.name);
    }
    assert_eq!(rest, reference, "{}", s.name);
    for (i, (x, y)) in rest
        .final_state
        .iter()
        .zip(&reference.final_state)
        .enumerate()
    {
        assert_eq!(x.to_bits(), y.to_bits(), "{}: state {i}", s.name);
    }
    let end = a.parts.snapshot();
    assert_eq!(
        ron::to_string(&c.parts.snapshot()).unwrap(),
        ron::to_string(&end).unwrap(),
        "{}: parts at T",
        s.name
    );
    end
}

#[test]
fn ch10_ideal_actuators_fixed_flaps() {
    check_continues_identically(&scenario("smartbridge_ch10.ron"));
}

#[test]
fn table14_2_trigger_delay_lines_dc_motors_control_delay_and_lag() {
    let mut s = scenario("table14_2_both.ron");
    s.effects = vec![
        Effect::ControlDelay { ticks: 2 },
        Effect::ActuationLag { tau_s: 0.01 },
    ];
    let end = check_continues_identically(&s);
    // The run exercises what the snapshot holds: the trigger fired, delay lines are full.
    let Some(controllers::interface::ControllerState::Triggered {
        fired_at, inner, ..
    }) = &end.controller
    else {
        panic!("{:?}", end.controller)
    };
    assert!(fired_at.is_some(), "the trigger fired");
    let controllers::interface::ControllerState::AmplitudePhase { delays } = inner.as_ref() else {
        panic!("{inner:?}")
    };
    assert!(
        delays
            .iter()
            .flatten()
            .any(|d| d.buffer.iter().any(|v| *v != 0.0))
    );
    assert_eq!(end.control_delay.buffer.len(), 2);
    assert!(end.lag.is_some());
    assert!(end.trigger_step.is_some());
}

#[test]
fn truck_turbulence_dc_motors_hinge_friction() {
    let mut s = scenario("truck.ron");
    s.wind.turbulence = Some(TurbulenceConfig::tunnel(11));
    s.effects = vec![Effect::HingeFriction { torque_nm: 0.002 }];
    check_continues_identically(&s);
}

/// A controller without a state hook (like a plugin: opaque).
struct Opaque;
impl Controller for Opaque {
    fn step(&mut self, _inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        Ok(FlapSetpoints::ZERO)
    }
    fn reset(&mut self) {}
    fn name(&self) -> &str {
        "opaque_test"
    }
}

#[test]
fn opaque_controller_snapshot_is_refused() {
    let s = scenario("smartbridge_ch10.ron");
    let mut b = build_all(&s);
    b.parts.controller = Box::new(Opaque);
    let half = b
        .engine
        .run(&b.plant, &mut b.parts, &b.x0, 100, &mut [])
        .unwrap();
    let err = b.parts.try_snapshot().unwrap_err().to_string();
    assert!(
        err.contains("opaque_test") && err.contains("opaque"),
        "{err}"
    );
    let snap = b.engine.snapshot(&half, &b.parts);
    let mut c = build_all(&s);
    let r = c.engine.resume(&c.plant, &mut c.parts, &snap, 200, &mut []);
    let Err(sim_core::SimError::Snapshot(m)) = r else {
        panic!("{r:?}")
    };
    let m = m.to_string();
    assert!(m.contains("opaque_test"), "{m}");
    // Restoring a built-in controller's state into another kind of controller is refused.
    let t = build_all(&scenario("table14_2_both.ron"));
    let mut wrong = t.parts.snapshot();
    let ch10 = build_all(&s).parts.snapshot();
    wrong.controller = ch10.controller;
    let mut d = build_all(&scenario("table14_2_both.ron"));
    let e = d.parts.restore(&wrong).unwrap_err().to_string();
    assert!(e.contains("controller") && e.contains("fixed"), "{e}");
}
