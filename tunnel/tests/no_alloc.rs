//! The step loop (RK4) and wind sampling do not allocate: counted with a global allocator,
//! per thread (the test harness's own threads allocate at any time).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use sim_core::{
    ContinuousSystem, Ctx, DiscreteParts, Engine, EngineConfig, Flow, IntegratorConfig, Observer,
    View,
};
use tunnel::wind::{SpanwiseCoherence, TurbulenceConfig, WindConfig, WindField};

struct Counting;
thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

#[expect(
    unsafe_code,
    reason = "a counting global allocator for this test (GlobalAlloc is an unsafe trait)"
)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Forced oscillator with the wind speed as input.
struct Sys;
impl ContinuousSystem for Sys {
    type Input = f64;
    fn n_states(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &[f64], u: &f64, dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = -100.0 * x[0] - 0.1 * x[1] + 1e-3 * u;
    }
}

struct Parts {
    wind: WindField,
    u: f64,
    seen: f64,
}
impl DiscreteParts<Sys> for Parts {
    fn sample(&mut self, _c: &mut Ctx<'_>, _p: &Sys, x: &[f64]) -> Flow {
        self.seen = x[0];
        Flow::Continue
    }
    fn control(&mut self, c: &mut Ctx<'_>) -> Flow {
        c.emit("tick", self.seen);
        Flow::Continue
    }
    fn actuate(&mut self, c: &mut Ctx<'_>, _p: &Sys, _x: &[f64]) -> Flow {
        self.u = self.wind.sample(c.step, c.t_s).per_section[2].speed_mps;
        Flow::Continue
    }
    fn input(&self) -> &f64 {
        &self.u
    }
}

struct Sum(f64);
impl<P, D> Observer<P, D> for Sum {
    fn on_tick(&mut self, v: &View<'_, P, D>) -> Flow {
        self.0 += v.state[0];
        Flow::Continue
    }
}

fn allocations_of_run(n_steps: u64) -> usize {
    let wind = WindField::new(WindConfig {
        turbulence: Some(TurbulenceConfig {
            spanwise: SpanwiseCoherence::Independent,
            n_modes: 32,
            ..TurbulenceConfig::tunnel(4)
        }),
        ..WindConfig::uniform(10.0)
    })
    .unwrap();
    let e = Engine::new(EngineConfig {
        integrator: IntegratorConfig::Rk4 { dt_s: 5e-4 },
        ..EngineConfig::smartbridge_default()
    })
    .unwrap();
    let mut parts = Parts {
        wind,
        u: 0.0,
        seen: 0.0,
    };
    let mut obs = Sum(0.0);
    let before = allocs();
    let s = e
        .run(&Sys, &mut parts, &[0.01, 0.0], n_steps, &mut [&mut obs])
        .unwrap();
    let after = allocs();
    assert_eq!(s.steps, n_steps);
    assert!(obs.0.is_finite());
    after - before
}

#[test]
fn step_loop_does_not_allocate() {
    // the same fixed set-up allocations for 10 and for 5000 steps
    let short = allocations_of_run(10);
    let long = allocations_of_run(5000);
    assert_eq!(
        short, long,
        "allocations: {short} for 10 steps, {long} for 5000"
    );
    assert!(short < 20, "{short}");
}
