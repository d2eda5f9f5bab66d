//! The workspace's bounded Levenberg–Marquardt least-squares solver, for output-error fits (a
//! simulation compared with a measurement): identify's modal fits and diagnose's campaign
//! fits both use it.
//!
//! Why by hand: the `levenberg-marquardt` crate (0.15) is built on nalgebra 0.34, not the
//! workspace's 0.35, takes no bounds and no prior, and wants an analytic Jacobian; output-error
//! fits have none, need box constraints (a damping ratio stays positive) and, in diagnose,
//! a Jacobian whose columns are whole campaign replays simulated in parallel.
//!
//! The problem ([`LeastSquares`]) gives the residual r(p), the Jacobian columns (the
//! default: finite differences, [`FdStep`]), the bounds and an optional Gaussian prior of
//! precision P (diagonal). The cost is Σ r² + Σ P_j p_j².
//!
//! Method:
//! - Marquardt's scaled step (G + λ diag G) δ = −g on the normal equations G = JᵀJ + P,
//!   g = Jᵀr + P p ([`normal_equations`]), on the *free* parameters: a sensitivity above
//!   10⁻¹² of the largest, and not held at a bound by a gradient pointing outward. The trial
//!   point is projected onto the box.
//! - λ falls by 3 after an accepted step and rises by 4 after a rejected one; a trial whose
//!   cost is not finite (a simulation that blew up) is rejected like a worse one. After
//!   [`LmOptions::max_trials`] rejections the point is a minimum at this resolution.
//! - Optionally ([`LmOptions::broyden`]) the Jacobian is updated between evaluations by
//!   Broyden's rank-one formula. It is evaluated anew when a step fails, before the fit may
//!   stop on a small gain, and always at the optimum, so the returned Jacobian (intervals,
//!   held-out steps) is never an update.
//! - Stop ([`Termination`]) on an accepted step that lowers the cost by less than
//!   `tolerance` × cost along an evaluated Jacobian *and* whose undamped Gauss–Newton step
//!   promised less than that too (a small gain of a heavily damped step in a long valley is no
//!   minimum); on a step that moves no parameter by more than `xtol` of its scale; on no free
//!   parameter; or after `max_iterations` accepted steps.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::error::{AnalysisError, Result};

/// How the default [`LeastSquares::jacobian`] differences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FdStep {
    /// Central differences with h_j = `rel` · max(|p_j|, `floor`) (one-sided at a bound).
    /// `rel` ≈ ε^(1/3) ≈ 6e-6 suits central differences; `floor` is in the unit of p.
    Central {
        /// Relative step.
        rel: f64,
        /// Magnitude of p below which the step stops shrinking (unit of p).
        floor: f64,
    },
    /// Forward differences with h_j = this fraction of the bound range, signed so the
    /// perturbed value stays within the bounds ([`fd_step`]; the bounds must be finite).
    OfRange(f64),
}

/// Stopping rules of [`levenberg_marquardt`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Most accepted steps.
    pub max_iterations: usize,
    /// Relative cost decrease below which an accepted step ends the fit (module docs).
    pub tolerance: f64,
    /// A step that moves no parameter by more than this fraction of its scale (the bound
    /// range, or 1 + |p_j| for an unbounded parameter) ends the fit.
    pub xtol: f64,
    /// Rejected trials (λ × 4 each) before a point counts as a minimum.
    pub max_trials: usize,
    /// Initial λ, relative to diag G.
    pub initial_lambda: f64,
    /// Update the Jacobian by Broyden's formula between evaluations (module docs).
    pub broyden: bool,
    /// Finite-difference step of the default Jacobian.
    pub fd: FdStep,
}

impl Default for LmOptions {
    /// 200 steps, tolerance 1e-12, xtol 1e-7, 30 trials, λ₀ 1e-3, no Broyden updates,
    /// central differences (6e-6, floor 1e-3).
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tolerance: 1e-12,
            xtol: 1e-7,
            max_trials: 30,
            initial_lambda: 1e-3,
            broyden: false,
            fd: FdStep::Central {
                rel: 6e-6,
                floor: 1e-3,
            },
        }
    }
}

/// Why [`levenberg_marquardt`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// An accepted step gained less than the tolerance, and the Gauss–Newton model promised
    /// little more.
    Tolerance,
    /// The step no longer moves the parameters.
    Xtol,
    /// No parameter is free (every one is held at a bound or has no sensitivity).
    NoFreeParameter,
    /// No trial lowered the cost in `max_trials` (a minimum at this resolution).
    NoDescent,
    /// `max_iterations` accepted steps.
    MaxIterations,
}

/// A least-squares problem for [`levenberg_marquardt`].
pub trait LeastSquares {
    /// The error of a residual evaluation (a failed simulation, say).
    type Error: From<AnalysisError>;

    /// (lower, upper) bound of each parameter, ±∞ for none; its length is the number of
    /// parameters.
    fn bounds(&self) -> &[(f64, f64)];

    /// The residuals at p (the same length at every p).
    fn residual(&mut self, p: &[f64]) -> std::result::Result<Vec<f64>, Self::Error>;

    /// The Jacobian columns ∂r/∂p_j at p, given `r` = the residual at p. The default
    /// differences [`Self::residual`] sequentially with `fd`; a problem whose residual is
    /// expensive computes the columns in parallel with [`fd_step`].
    fn jacobian(
        &mut self,
        p: &[f64],
        r: &[f64],
        fd: FdStep,
    ) -> std::result::Result<Vec<Vec<f64>>, Self::Error> {
        let mut q = p.to_vec();
        let mut cols = Vec::with_capacity(p.len());
        for j in 0..p.len() {
            let (lo, hi) = self.bounds()[j];
            let col = match fd {
                FdStep::Central { rel, floor } => {
                    let h = rel * p[j].abs().max(floor);
                    let (a, b) = (p[j] - h, p[j] + h);
                    if a >= lo && b <= hi {
                        q[j] = b;
                        let rp = self.residual(&q)?;
                        q[j] = a;
                        let rm = self.residual(&q)?;
                        rp.iter()
                            .zip(&rm)
                            .map(|(x, y)| (x - y) / (2.0 * h))
                            .collect()
                    } else {
                        let h = if b <= hi { h } else { -h };
                        q[j] = p[j] + h;
                        let rq = self.residual(&q)?;
                        rq.iter().zip(r).map(|(x, y)| (x - y) / h).collect()
                    }
                }
                FdStep::OfRange(fraction) => {
                    let h = fd_step((lo, hi), p[j], fraction);
                    q[j] = p[j] + h;
                    let rq = self.residual(&q)?;
                    rq.iter().zip(r).map(|(x, y)| (x - y) / h).collect()
                }
            };
            q[j] = p[j];
            cols.push(col);
        }
        Ok(cols)
    }

    /// Prior precision P_j of parameter j (1/w² of a Gaussian prior of width w about 0; 0
    /// for none).
    fn prior_precision(&self, _j: usize) -> f64 {
        0.0
    }
}

/// The forward-difference step of [`FdStep::OfRange`]: `fraction` of the bound range,
/// negative when p + h would leave the box.
pub fn fd_step((lower, upper): (f64, f64), p: f64, fraction: f64) -> f64 {
    let h = fraction * (upper - lower);
    if p + h <= upper { h } else { -h }
}

/// Result of [`levenberg_marquardt`].
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    /// Parameters at the optimum (unit of p0).
    pub p: Vec<f64>,
    /// Residuals at `p`.
    pub residual: Vec<f64>,
    /// Σ r² at `p` (without the prior; unit of r squared).
    pub rss: f64,
    /// The cost minimized: `rss` + Σ P_j p_j².
    pub cost: f64,
    /// Jacobian columns ∂r/∂p_j at `p` (evaluated, never a Broyden update).
    pub jacobian: Vec<Vec<f64>>,
    /// Whether each parameter ends on a bound.
    pub at_bound: Vec<bool>,
    /// Accepted steps.
    pub iterations: usize,
    /// Residual evaluations by the solver (the Jacobians' own not counted).
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// Every termination but `MaxIterations`.
    pub converged: bool,
}

impl LmResult {
    /// Residual variance σ² = rss / (m − n) (unit of r squared; 0 when m ≤ n).
    pub fn sigma2(&self) -> f64 {
        let (m, n) = (self.residual.len(), self.p.len());
        if m > n {
            self.rss / (m - n) as f64
        } else {
            0.0
        }
    }

    /// Covariance σ² (JᵀJ)⁺ of the parameters (pseudo-inverse; n × n, unit of p squared;
    /// the prior is not included). Linearized: valid for small residuals of an exact model
    /// and parameters away from their bounds.
    pub fn covariance(&self) -> DMatrix<f64> {
        let n = self.p.len();
        let jtj = gram(&self.jacobian);
        match jtj.clone().pseudo_inverse(1e-14 * jtj.norm()) {
            Ok(inv) => inv * self.sigma2(),
            Err(_) => DMatrix::from_element(n, n, f64::NAN),
        }
    }

    /// Correlation matrix cov_ij / √(cov_ii cov_jj) (0 where a variance is 0).
    pub fn correlation(&self) -> DMatrix<f64> {
        let c = self.covariance();
        DMatrix::from_fn(c.nrows(), c.ncols(), |i, k| {
            let d = (c[(i, i)] * c[(k, k)]).sqrt();
            if d > 0.0 { c[(i, k)] / d } else { 0.0 }
        })
    }

    /// Standard errors √diag(covariance), unit of p.
    pub fn std_errors(&self) -> Vec<f64> {
        let c = self.covariance();
        (0..self.p.len())
            .map(|j| c[(j, j)].max(0.0).sqrt())
            .collect()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// JᵀJ of Jacobian columns, the upper triangle in parallel (each product in its own order,
/// so the bits do not depend on the thread count), mirrored.
fn gram(jac: &[Vec<f64>]) -> DMatrix<f64> {
    let k = jac.len();
    let pairs: Vec<(usize, usize)> = (0..k).flat_map(|i| (i..k).map(move |j| (i, j))).collect();
    let products: Vec<f64> = pairs
        .par_iter()
        .map(|&(i, j)| dot(&jac[i], &jac[j]))
        .collect();
    let mut g = DMatrix::zeros(k, k);
    for (&(i, j), v) in pairs.iter().zip(products) {
        g[(i, j)] = v;
        g[(j, i)] = v;
    }
    g
}

/// Normal equations with a diagonal prior: G = JᵀJ + P, g = Jᵀr + P p, from the Jacobian
/// columns `jac` and the residual `r` at `p`; `prior(j)` is P_j.
pub fn normal_equations(
    jac: &[Vec<f64>],
    r: &[f64],
    p: &[f64],
    prior: impl Fn(usize) -> f64,
) -> (DMatrix<f64>, DVector<f64>) {
    let mut g = gram(jac);
    let mut b = DVector::from_vec(jac.par_iter().map(|c| dot(c, r)).collect());
    for j in 0..jac.len() {
        let w = prior(j);
        g[(j, j)] += w;
        b[j] += w * p[j];
    }
    (g, b)
}

/// The parameters that may move: a non-zero sensitivity, and not held at a bound by a
/// gradient pointing outward (the descent direction is −g).
pub fn free_set(
    bounds: &[(f64, f64)],
    p: &[f64],
    gm: &DMatrix<f64>,
    g: &DVector<f64>,
) -> Vec<usize> {
    let gmax = (0..p.len()).map(|j| gm[(j, j)]).fold(0.0, f64::max);
    (0..p.len())
        .filter(|&j| {
            let (lo, hi) = bounds[j];
            gm[(j, j)] > 1e-12 * gmax.max(f64::MIN_POSITIVE)
                && !(p[j] <= lo && g[j] >= 0.0)
                && !(p[j] >= hi && g[j] <= 0.0)
        })
        .collect()
}

/// Solves (G + λ diag G) δ = −g on the free set (δ = 0 elsewhere); Cholesky, else an SVD
/// least-squares solve, else δ = 0. λ = 0 gives the Gauss–Newton step.
pub fn damped_step(gm: &DMatrix<f64>, g: &DVector<f64>, free: &[usize], lambda: f64) -> Vec<f64> {
    let m = free.len();
    let mut delta = vec![0.0; g.len()];
    if m == 0 {
        return delta;
    }
    let a = DMatrix::from_fn(m, m, |i, j| {
        let v = gm[(free[i], free[j])];
        if i == j { v * (1.0 + lambda) } else { v }
    });
    let b = DVector::from_fn(m, |i, _| -g[free[i]]);
    let x = a
        .clone()
        .cholesky()
        .map(|c| c.solve(&b))
        .or_else(|| a.svd(true, true).solve(&b, 1e-12).ok());
    if let Some(x) = x {
        for (i, &j) in free.iter().enumerate() {
            delta[j] = x[i];
        }
    }
    delta
}

/// The decrease of the cost that the undamped Gauss–Newton step on the free set promises:
/// gᵀ G⁻¹ g (the quadratic model's minimum below the current cost).
fn gauss_newton_decrease(gm: &DMatrix<f64>, g: &DVector<f64>, free: &[usize]) -> f64 {
    -dot(&damped_step(gm, g, free, 0.0), g.as_slice())
}

/// Broyden's rank-one update of the Jacobian columns `jac` after the step p → q that took
/// the residual from `r` to `rq`: J += (Δr − J δ) δᵀ / δᵀδ.
fn broyden_update(jac: &mut [Vec<f64>], p: &[f64], q: &[f64], r: &[f64], rq: &[f64]) {
    let d: Vec<f64> = q.iter().zip(p).map(|(a, b)| a - b).collect();
    let dd = dot(&d, &d);
    if !(dd > 0.0) {
        return;
    }
    let mut u: Vec<f64> = rq.iter().zip(r).map(|(a, b)| a - b).collect();
    for (col, dj) in jac.iter().zip(&d) {
        if *dj != 0.0 {
            for (ui, cj) in u.iter_mut().zip(col) {
                *ui -= cj * dj;
            }
        }
    }
    jac.par_iter_mut().zip(&d).for_each(|(col, dj)| {
        let s = dj / dd;
        if s != 0.0 {
            for (c, ui) in col.iter_mut().zip(&u) {
                *c += ui * s;
            }
        }
    });
}

fn finite_or_inf(c: f64) -> f64 {
    if c.is_finite() { c } else { f64::INFINITY }
}

/// The bounds (one pair per parameter, lower ≤ upper, no NaN) and a finite `p0`.
fn check_start(bounds: &[(f64, f64)], p0: &[f64]) -> Result<()> {
    let n = p0.len();
    crate::error::same_len("bounds (one pair per parameter)", n, bounds.len())?;
    if let Some(j) = (0..n).find(|&j| {
        let (lo, hi) = bounds[j];
        lo.is_nan() || hi.is_nan() || lo > hi || !p0[j].is_finite()
    }) {
        return Err(AnalysisError::InvalidParameter {
            name: "bounds",
            value: j as f64,
            why: "parameter index with lower > upper, a NaN bound or a non-finite p0",
        });
    }
    Ok(())
}

/// At least as many residuals (`m`) as parameters (`n`).
fn enough_residuals(m: usize, n: usize) -> Result<()> {
    if m < n {
        return Err(AnalysisError::Numerical(format!(
            "{m} residuals cannot determine {n} parameters"
        )));
    }
    Ok(())
}

/// Minimizes Σ r(p)² + Σ P_j p_j² of `problem` within its bounds from `p0` (clamped into
/// the box) (module documentation).
///
/// Errors: bounds of the wrong length, with lower > upper or NaN, a non-finite p0, a
/// residual shorter than the parameter vector, a non-finite cost at the start, and any error
/// of the problem's own evaluations.
#[expect(
    clippy::too_many_lines,
    reason = "one loop whose exits are the algorithm's terminations"
)]
pub fn levenberg_marquardt<P: LeastSquares>(
    problem: &mut P,
    p0: &[f64],
    opts: &LmOptions,
) -> std::result::Result<LmResult, P::Error> {
    let n = p0.len();
    let bounds = problem.bounds().to_vec();
    check_start(&bounds, p0)?;
    let clamp = |p: &[f64]| -> Vec<f64> {
        p.iter()
            .zip(&bounds)
            .map(|(v, &(lo, hi))| v.clamp(lo, hi))
            .collect()
    };
    let prior_cost = |pb: &P, p: &[f64]| -> f64 {
        (0..p.len())
            .map(|j| pb.prior_precision(j) * p[j] * p[j])
            .sum()
    };
    let mut p = clamp(p0);
    let mut r = problem.residual(&p)?;
    let mut evaluations = 1;
    enough_residuals(r.len(), n)?;
    let mut data = dot(&r, &r);
    let mut cost = data + prior_cost(problem, &p);
    if !cost.is_finite() {
        return Err(AnalysisError::Numerical(
            "the residuals at the initial parameters are not finite".into(),
        )
        .into());
    }
    let scale = |j: usize, p: &[f64]| -> f64 {
        let (lo, hi) = bounds[j];
        if (hi - lo).is_finite() {
            hi - lo
        } else {
            1.0 + p[j].abs()
        }
    };
    let mut jac = problem.jacobian(&p, &r, opts.fd)?;
    // Whether `jac` is an evaluated Jacobian at `p` (not a Broyden update).
    let mut exact = true;
    let mut lambda = opts.initial_lambda;
    let mut iterations = 0;
    let termination = 'outer: loop {
        if iterations >= opts.max_iterations {
            break Termination::MaxIterations;
        }
        let (gm, g) = normal_equations(&jac, &r, &p, |j| problem.prior_precision(j));
        let free = free_set(&bounds, &p, &gm, &g);
        if free.is_empty() {
            if !exact {
                jac = problem.jacobian(&p, &r, opts.fd)?;
                exact = true;
                continue 'outer;
            }
            break Termination::NoFreeParameter;
        }
        for _ in 0..opts.max_trials {
            let d = damped_step(&gm, &g, &free, lambda);
            let q = clamp(&p.iter().zip(&d).map(|(a, b)| a + b).collect::<Vec<_>>());
            let moved = (0..n)
                .map(|j| (q[j] - p[j]).abs() / scale(j, &p))
                .fold(0.0, f64::max);
            if moved < opts.xtol {
                if !exact {
                    jac = problem.jacobian(&p, &r, opts.fd)?;
                    exact = true;
                    continue 'outer;
                }
                break 'outer Termination::Xtol;
            }
            let rq = problem.residual(&q)?;
            evaluations += 1;
            let dq = dot(&rq, &rq);
            let cq = finite_or_inf(dq + prior_cost(problem, &q));
            if cq < cost {
                let cost0 = cost;
                let gain = (cost - cq) / cost;
                // Whether this step was taken along an evaluated Jacobian.
                let step_exact = exact;
                if opts.broyden {
                    broyden_update(&mut jac, &p, &q, &r, &rq);
                    exact = false;
                } else {
                    jac = problem.jacobian(&q, &rq, opts.fd)?;
                }
                p = q;
                r = rq;
                cost = cq;
                data = dq;
                iterations += 1;
                lambda = (lambda / 3.0).max(1e-9);
                if gain < opts.tolerance {
                    // A small gain along an updated Jacobian says little: the Broyden
                    // direction may be poor. Only a step along an evaluated one ends the
                    // fit, and only when the Gauss–Newton model at its start promised
                    // little more: a small gain from a heavily damped step (a short
                    // gradient step in a long valley) is not a minimum.
                    if !step_exact {
                        jac = problem.jacobian(&p, &r, opts.fd)?;
                        exact = true;
                        continue 'outer;
                    }
                    if gauss_newton_decrease(&gm, &g, &free) < opts.tolerance * cost0 {
                        break 'outer Termination::Tolerance;
                    }
                }
                continue 'outer;
            }
            lambda *= 4.0;
        }
        // No trial lowered the cost: a (local) minimum at this resolution, unless the
        // Jacobian was only an update.
        if !exact {
            jac = problem.jacobian(&p, &r, opts.fd)?;
            exact = true;
            lambda = opts.initial_lambda;
            continue;
        }
        break Termination::NoDescent;
    };
    if !exact {
        jac = problem.jacobian(&p, &r, opts.fd)?;
    }
    let at_bound = (0..n)
        .map(|j| p[j] <= bounds[j].0 || p[j] >= bounds[j].1)
        .collect();
    Ok(LmResult {
        converged: termination != Termination::MaxIterations,
        p,
        residual: r,
        rss: data,
        cost,
        jacobian: jac,
        at_bound,
        iterations,
        evaluations,
        termination,
    })
}

/// A [`LeastSquares`] problem from a closure `f(p, r)` that writes `m` residuals, with
/// bounds (an empty vector for none) and the default finite-difference Jacobian.
pub struct FnProblem<F> {
    f: F,
    m: usize,
    bounds: Vec<(f64, f64)>,
}

impl<F: FnMut(&[f64], &mut [f64])> LeastSquares for FnProblem<F> {
    type Error = AnalysisError;

    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn residual(&mut self, p: &[f64]) -> Result<Vec<f64>> {
        let mut r = vec![0.0; self.m];
        (self.f)(p, &mut r);
        Ok(r)
    }
}

/// Minimizes Σ r_i(p)² for a closure `residual_fn(p, r)` that writes `n_residuals`
/// residuals, within `bounds` (one (lower, upper) pair per parameter, ±∞ for none; an empty
/// slice for an unbounded problem), from `p0` ([`levenberg_marquardt`] on an [`FnProblem`]).
///
/// Errors: an empty p0, bounds of the wrong length or with lower > upper, fewer residuals
/// than parameters, or non-finite residuals at the start.
pub fn lm<F: FnMut(&[f64], &mut [f64])>(
    residual_fn: F,
    n_residuals: usize,
    p0: &[f64],
    bounds: &[(f64, f64)],
    opts: &LmOptions,
) -> Result<LmResult> {
    let n = p0.len();
    if n == 0 {
        return Err(AnalysisError::Empty("the parameter vector p0".into()));
    }
    if n_residuals < n {
        return Err(AnalysisError::Numerical(format!(
            "{n_residuals} residuals cannot determine {n} parameters"
        )));
    }
    let bounds = if bounds.is_empty() {
        vec![(f64::NEG_INFINITY, f64::INFINITY); n]
    } else {
        bounds.to_vec()
    };
    levenberg_marquardt(
        &mut FnProblem {
            f: residual_fn,
            m: n_residuals,
            bounds,
        },
        p0,
        opts,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gauss_newton_promise_is_the_quadratic_models_decrease() {
        let gm = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 8.0]);
        let g = DVector::from_vec(vec![2.0, 4.0]);
        assert!((gauss_newton_decrease(&gm, &g, &[0, 1]) - 4.0).abs() < 1e-12);
        assert!((gauss_newton_decrease(&gm, &g, &[1]) - 2.0).abs() < 1e-12);
        assert_eq!(gauss_newton_decrease(&gm, &g, &[]), 0.0);
    }

    /// r = (p₀ − 1, p₁ − 2) with a prior of precision 1 on p₁: the minimum of
    /// (p₁ − 2)² + p₁² is p₁ = 1; forward differences of a fraction of the range.
    struct Prior;

    impl LeastSquares for Prior {
        type Error = AnalysisError;
        fn bounds(&self) -> &[(f64, f64)] {
            &[(-10.0, 10.0), (-10.0, 10.0)]
        }
        fn residual(&mut self, p: &[f64]) -> Result<Vec<f64>> {
            Ok(vec![p[0] - 1.0, p[1] - 2.0])
        }
        fn prior_precision(&self, j: usize) -> f64 {
            if j == 1 { 1.0 } else { 0.0 }
        }
    }

    #[test]
    fn a_prior_pulls_its_parameter_towards_zero() {
        for broyden in [false, true] {
            let opts = LmOptions {
                broyden,
                fd: FdStep::OfRange(1e-3),
                ..LmOptions::default()
            };
            let res = levenberg_marquardt(&mut Prior, &[5.0, -5.0], &opts).unwrap();
            assert!(res.converged, "{:?}", res.termination);
            // To the resolution of the stopping rule: xtol (1e-7) of the range 20.
            assert!((res.p[0] - 1.0).abs() < 1e-5, "{:?}", res.p);
            assert!((res.p[1] - 1.0).abs() < 1e-5, "{:?}", res.p);
            assert!((res.rss - 1.0).abs() < 1e-5);
            assert!((res.cost - 2.0).abs() < 1e-9);
            // A linear residual: the returned Jacobian is the identity, also after updates.
            assert!((res.jacobian[0][0] - 1.0).abs() < 1e-9);
            assert!(res.jacobian[0][1].abs() < 1e-9);
        }
    }

    #[test]
    fn the_forward_step_points_into_the_box() {
        assert_eq!(fd_step((0.0, 10.0), 5.0, 0.01), 0.1);
        assert_eq!(fd_step((0.0, 10.0), 9.95, 0.01), -0.1);
    }
}
