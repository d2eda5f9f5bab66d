//! diffsol reference solver: the same continuous right-hand side, integrated adaptively
//! between discrete events with the inputs held.
//!
//! Pattern (PRACTICAL.md): set the stop time to the next event, step until diffsol reports
//! the stop time reached, update the inputs, go on. When the held input changes, the rhs is
//! discontinuous: the solver history is restarted (`state_mut`, which makes BDF restart at
//! order 1) and the stored derivative `dy` is recomputed with the new input, since diffsol's
//! restart reuses the stored `dy`.
//!
//! The Jacobian is not needed from the system: J·v is formed by a central finite difference
//! of the rhs along v.

use std::cell::RefCell;

use diffsol::{
    NalgebraLU, NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod, OdeSolverStopReason, Vector,
};

use crate::error::{SimError, StepError};
use crate::schedule::AdaptiveMethod;
use crate::system::{Advance, ContinuousSystem};

struct Held<I> {
    u: I,
}

struct Scratch {
    xp: Vec<f64>,
    fp: Vec<f64>,
    fm: Vec<f64>,
}

/// Build the problem and solver, and hand an [`Advance`] to `body`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn with_stepper<P, R>(
    plant: &P,
    u0: &P::Input,
    x0: &[f64],
    dt_s: f64,
    method: AdaptiveMethod,
    rtol: f64,
    atol: f64,
    max_steps: usize,
    body: impl FnOnce(&mut dyn Advance<P>) -> R,
) -> Result<R, SimError>
where
    P: ContinuousSystem,
    P::Input: Clone + PartialEq,
{
    let n = plant.n_states();
    let held = RefCell::new(Held { u: u0.clone() });
    let scratch = RefCell::new(Scratch {
        xp: vec![0.0; n],
        fp: vec![0.0; n],
        fm: vec![0.0; n],
    });
    let rhs = |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
        plant.rhs(t, x, &held.borrow().u, y);
    };
    let jac = |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
        let h = held.borrow();
        let mut sc = scratch.borrow_mut();
        let Scratch { xp, fp, fm } = &mut *sc;
        let nv = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if nv == 0.0 {
            y.fill(0.0);
            return;
        }
        let nx = x.iter().map(|a| a * a).sum::<f64>().sqrt();
        let eps = f64::EPSILON.cbrt() * (1.0 + nx) / nv;
        for i in 0..x.len() {
            xp[i] = x[i] + eps * v[i];
        }
        plant.rhs(t, xp, &h.u, fp);
        for i in 0..x.len() {
            xp[i] = x[i] - eps * v[i];
        }
        plant.rhs(t, xp, &h.u, fm);
        for i in 0..x.len() {
            y[i] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    };
    let x_init = x0.to_vec();
    let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(0.0)
        .rtol(rtol)
        .atol([atol])
        .rhs_implicit(rhs, jac)
        .init(move |_p, _t, y: &mut [f64]| y.copy_from_slice(&x_init), n)
        .build()
        .map_err(SimError::SolverSetup)?;
    problem.ode_options.max_number_timesteps = max_steps;
    let dy_scratch = vec![0.0; n];
    Ok(match method {
        AdaptiveMethod::Bdf => {
            let solver = problem
                .bdf::<NalgebraLU<f64>>()
                .map_err(SimError::SolverSetup)?;
            body(&mut Stepper {
                solver,
                plant,
                held: &held,
                dt_s,
                dy: dy_scratch,
                _eqn: std::marker::PhantomData,
            })
        }
        AdaptiveMethod::Esdirk34 => {
            let solver = problem
                .esdirk34::<NalgebraLU<f64>>()
                .map_err(SimError::SolverSetup)?;
            body(&mut Stepper {
                solver,
                plant,
                held: &held,
                dt_s,
                dy: dy_scratch,
                _eqn: std::marker::PhantomData,
            })
        }
        AdaptiveMethod::TrBdf2 => {
            let solver = problem
                .tr_bdf2::<NalgebraLU<f64>>()
                .map_err(SimError::SolverSetup)?;
            body(&mut Stepper {
                solver,
                plant,
                held: &held,
                dt_s,
                dy: dy_scratch,
                _eqn: std::marker::PhantomData,
            })
        }
    })
}

struct Stepper<'a, 'c, S, P: ContinuousSystem, Eqn> {
    solver: S,
    plant: &'c P,
    held: &'c RefCell<Held<P::Input>>,
    dt_s: f64,
    dy: Vec<f64>,
    _eqn: std::marker::PhantomData<&'a Eqn>,
}

impl<'a, S, P, Eqn> Advance<P> for Stepper<'a, '_, S, P, Eqn>
where
    P: ContinuousSystem,
    P::Input: Clone + PartialEq,
    Eqn: OdeEquations<T = f64> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
    Eqn::V: std::ops::Index<usize, Output = f64> + std::ops::IndexMut<usize>,
{
    fn advance(
        &mut self,
        _plant: &P,
        u: &P::Input,
        _revision: Option<u64>,
        _k0: u64,
        k1: u64,
        x: &mut [f64],
    ) -> Result<(), StepError> {
        let changed = self.held.borrow().u != *u;
        if changed {
            self.held.borrow_mut().u.clone_from(u);
            let st = self.solver.state_mut();
            let t = *st.t;
            for (i, xi) in x.iter_mut().enumerate() {
                *xi = st.y[i];
            }
            self.plant.rhs(t, x, u, &mut self.dy);
            for (i, d) in self.dy.iter().enumerate() {
                st.dy[i] = *d;
            }
        }
        let t1 = k1 as f64 * self.dt_s;
        let mut result = self.solver.set_stop_time(t1).map_err(StepError::from);
        while result.is_ok() {
            match self.solver.step() {
                Ok(OdeSolverStopReason::TstopReached) => break,
                Ok(_) => {}
                Err(e) => result = Err(e.into()),
            }
        }
        let y = self.solver.state().y;
        debug_assert_eq!(y.len(), x.len());
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = y[i];
        }
        result
    }

    fn integrator_steps(&self) -> u64 {
        self.solver.get_statistics().number_of_steps as u64
    }
}
