//! A small bounded Levenberg–Marquardt least-squares solver for output-error fits (a
//! simulation compared with a measurement), with a central finite-difference Jacobian and
//! the parameter covariance at the optimum.
//!
//! Why by hand: the `levenberg-marquardt` crate (0.15) is built on nalgebra 0.34, not the
//! workspace's 0.35, takes no bounds, and wants an analytic Jacobian; output-error fits have
//! none and need box constraints (a damping ratio stays positive). The residual function is
//! called sequentially; callers that want parallelism run several fits (or parallelize the
//! simulation inside their residual function).
//!
//! Method: Marquardt's scaled step (JᵀJ + λ diag JᵀJ) δ = −Jᵀr on the parameters that are
//! free (a parameter at a bound whose gradient pushes it outward is held), the trial point
//! projected onto the box, Nielsen's λ update. A trial whose residuals are not finite (a
//! simulation that blew up) is rejected like a worse one.

use nalgebra::{DMatrix, DVector};

use crate::error::{AnalysisError, Result};

/// Stopping rules and finite-difference step of [`lm`].
#[derive(Debug, Clone, PartialEq)]
pub struct LmOptions {
    /// Most outer iterations (Jacobian evaluations). Default 200.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than ftol × cost. Default 1e-12.
    pub ftol: f64,
    /// Stop when an accepted step moves p by less than xtol (‖p‖ + xtol). Default 1e-10.
    pub xtol: f64,
    /// Stop when the largest free gradient component |Jᵀr|_j, scaled by
    /// √((JᵀJ)_jj) ‖r‖, falls below gtol (the cosine of the residual with each column).
    /// Default 1e-10.
    pub gtol: f64,
    /// Relative finite-difference step: h_j = fd_rel_step · max(|p_j|, fd_abs_floor).
    /// Default 6e-6 ≈ ε^(1/3), right for central differences.
    pub fd_rel_step: f64,
    /// Parameter magnitude below which the step stops shrinking (unit of p). Default 1e-3.
    pub fd_abs_floor: f64,
    /// Initial damping λ relative to diag(JᵀJ). Default 1e-3.
    pub initial_lambda: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            ftol: 1e-12,
            xtol: 1e-10,
            gtol: 1e-10,
            fd_rel_step: 6e-6,
            fd_abs_floor: 1e-3,
            initial_lambda: 1e-3,
        }
    }
}

/// Why [`lm`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The relative cost reduction fell below `ftol`.
    Ftol,
    /// The step fell below `xtol`.
    Xtol,
    /// The scaled gradient fell below `gtol` (or every parameter is held at a bound).
    Gtol,
    /// `max_iterations` reached.
    MaxIterations,
    /// No step lowered the cost even with λ at its ceiling (a rough or noisy cost).
    NoProgress,
}

/// Result of [`lm`].
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    /// Parameters at the optimum (unit of p0).
    pub p: Vec<f64>,
    /// Cost ½ Σ r² at the optimum (unit of r squared).
    pub cost: f64,
    /// Residuals at the optimum.
    pub residuals: Vec<f64>,
    /// Jacobian ∂r_i/∂p_j at the optimum (m × n, central differences).
    pub jacobian: DMatrix<f64>,
    /// Residual variance estimate σ² = Σ r² / (m − n) (unit of r squared).
    pub sigma2: f64,
    /// Covariance σ² (JᵀJ)⁺ of the parameters (pseudo-inverse; n × n, unit of p squared).
    /// Linearized: valid for small residuals and parameters away from their bounds.
    pub covariance: DMatrix<f64>,
    /// Correlation matrix cov_ij / √(cov_ii cov_jj) (unit-free; 0 where a variance is 0).
    pub correlation: DMatrix<f64>,
    /// Whether each parameter ends on a bound.
    pub at_bound: Vec<bool>,
    /// Outer iterations (Jacobians computed, not counting the final one).
    pub iterations: usize,
    /// Residual function evaluations in all.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// `Ftol`, `Xtol` or `Gtol`.
    pub converged: bool,
}

impl LmResult {
    /// Standard errors √diag(covariance), unit of p.
    pub fn std_errors(&self) -> Vec<f64> {
        (0..self.p.len())
            .map(|j| self.covariance[(j, j)].max(0.0).sqrt())
            .collect()
    }
}

struct Problem<'a, F> {
    f: F,
    m: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    opts: &'a LmOptions,
    evaluations: usize,
}

impl<F: FnMut(&[f64], &mut [f64])> Problem<'_, F> {
    fn eval(&mut self, p: &[f64]) -> DVector<f64> {
        let mut r = vec![0.0; self.m];
        (self.f)(p, &mut r);
        self.evaluations += 1;
        DVector::from_vec(r)
    }

    fn jacobian(&mut self, p: &[f64], r0: &DVector<f64>) -> DMatrix<f64> {
        let n = p.len();
        let mut jac = DMatrix::zeros(self.m, n);
        let mut pt = p.to_vec();
        for j in 0..n {
            let h = self.opts.fd_rel_step * p[j].abs().max(self.opts.fd_abs_floor);
            let (a, b) = (p[j] - h, p[j] + h);
            let col = if a >= self.lo[j] && b <= self.hi[j] {
                pt[j] = b;
                let rp = self.eval(&pt);
                pt[j] = a;
                let rm = self.eval(&pt);
                (rp - rm) / (2.0 * h)
            } else if b <= self.hi[j] {
                pt[j] = b;
                (self.eval(&pt) - r0) / h
            } else {
                pt[j] = a;
                (r0 - self.eval(&pt)) / h
            };
            pt[j] = p[j];
            jac.set_column(j, &col);
        }
        jac
    }

    fn clamp(&self, p: &mut [f64]) {
        for (j, v) in p.iter_mut().enumerate() {
            *v = v.clamp(self.lo[j], self.hi[j]);
        }
    }
}

fn cost_of(r: &DVector<f64>) -> f64 {
    let c = 0.5 * r.norm_squared();
    if c.is_finite() { c } else { f64::INFINITY }
}

/// Minimizes ½ Σ r_i(p)² over p within `bounds` (one (lower, upper) pair per parameter, ±∞
/// for none; an empty slice for an unbounded problem), from `p0` (clamped into the box).
/// `residual_fn(p, r)` writes the `n_residuals` residuals for parameters p.
///
/// Errors: bounds of the wrong length or with lower > upper, n_residuals < number of
/// parameters, or non-finite residuals at the start.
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
    let (lo, hi): (Vec<f64>, Vec<f64>) = if bounds.is_empty() {
        (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n])
    } else {
        crate::error::same_len("bounds (one pair per parameter)", n, bounds.len())?;
        bounds.iter().copied().unzip()
    };
    if let Some(j) =
        (0..n).find(|&j| lo[j].is_nan() || hi[j].is_nan() || lo[j] > hi[j] || !p0[j].is_finite())
    {
        return Err(AnalysisError::InvalidParameter {
            name: "bounds",
            value: j as f64,
            why: "parameter index with lower > upper, a NaN bound or a non-finite p0",
        });
    }
    let mut pb = Problem {
        f: residual_fn,
        m: n_residuals,
        lo,
        hi,
        opts,
        evaluations: 0,
    };
    let mut p = p0.to_vec();
    pb.clamp(&mut p);
    let mut r = pb.eval(&p);
    let mut cost = cost_of(&r);
    if !cost.is_finite() {
        return Err(AnalysisError::Numerical(
            "the residuals at the initial parameters are not finite".into(),
        ));
    }
    let mut lambda = opts.initial_lambda;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut jac = pb.jacobian(&p, &r);
    let termination = 'outer: loop {
        if iterations >= opts.max_iterations {
            break Termination::MaxIterations;
        }
        iterations += 1;
        let a = jac.transpose() * &jac;
        let g = jac.transpose() * &r;
        let free: Vec<usize> = (0..n)
            .filter(|&j| !((p[j] <= pb.lo[j] && g[j] > 0.0) || (p[j] >= pb.hi[j] && g[j] < 0.0)))
            .collect();
        let rnorm = r.norm();
        let gmax = free
            .iter()
            .map(|&j| {
                let d = a[(j, j)].sqrt() * rnorm;
                if d > 0.0 { g[j].abs() / d } else { 0.0 }
            })
            .fold(0.0, f64::max);
        if free.is_empty() || gmax <= opts.gtol {
            break Termination::Gtol;
        }
        let nf = free.len();
        let af = DMatrix::from_fn(nf, nf, |i, k| a[(free[i], free[k])]);
        let gf = DVector::from_fn(nf, |i, _| g[free[i]]);
        let dmax = (0..nf).map(|i| af[(i, i)]).fold(0.0, f64::max);
        loop {
            let mut sys = af.clone();
            for i in 0..nf {
                sys[(i, i)] += lambda * af[(i, i)].max(1e-12 * dmax).max(f64::MIN_POSITIVE);
            }
            let Some(chol) = sys.cholesky() else {
                lambda *= nu;
                nu *= 2.0;
                if lambda > 1e16 {
                    break 'outer Termination::NoProgress;
                }
                continue;
            };
            let step = chol.solve(&(-&gf));
            let mut pt = p.clone();
            for (i, &j) in free.iter().enumerate() {
                pt[j] += step[i];
            }
            pb.clamp(&mut pt);
            let rt = pb.eval(&pt);
            let ct = cost_of(&rt);
            let delta = DVector::from_fn(n, |j, _| pt[j] - p[j]);
            let predicted = -(g.dot(&delta) + 0.5 * delta.dot(&(&a * &delta)));
            if ct < cost {
                let rho = if predicted > 0.0 {
                    (cost - ct) / predicted
                } else {
                    1.0
                };
                lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                let small_f = cost - ct <= opts.ftol * cost;
                let pnorm = p.iter().map(|v| v * v).sum::<f64>().sqrt();
                let small_x = delta.norm() <= opts.xtol * (pnorm + opts.xtol);
                p = pt;
                r = rt;
                cost = ct;
                jac = pb.jacobian(&p, &r);
                if small_f {
                    break 'outer Termination::Ftol;
                }
                if small_x {
                    break 'outer Termination::Xtol;
                }
                break;
            }
            if delta.norm() == 0.0 {
                // The projected step does not move: every free direction is blocked.
                break 'outer Termination::Gtol;
            }
            lambda *= nu;
            nu *= 2.0;
            if lambda > 1e16 {
                break 'outer Termination::NoProgress;
            }
        }
    };
    let m = n_residuals;
    let sigma2 = if m > n {
        2.0 * cost / (m - n) as f64
    } else {
        0.0
    };
    let jtj = jac.transpose() * &jac;
    let covariance = match jtj.clone().pseudo_inverse(1e-14 * jtj.norm()) {
        Ok(inv) => inv * sigma2,
        Err(_) => DMatrix::from_element(n, n, f64::NAN),
    };
    let correlation = DMatrix::from_fn(n, n, |i, k| {
        let d = (covariance[(i, i)] * covariance[(k, k)]).sqrt();
        if d > 0.0 { covariance[(i, k)] / d } else { 0.0 }
    });
    let at_bound = (0..n)
        .map(|j| p[j] <= pb.lo[j] || p[j] >= pb.hi[j])
        .collect();
    Ok(LmResult {
        converged: matches!(
            termination,
            Termination::Ftol | Termination::Xtol | Termination::Gtol
        ),
        p,
        cost,
        residuals: r.as_slice().to_vec(),
        jacobian: jac,
        sigma2,
        covariance,
        correlation,
        at_bound,
        iterations,
        evaluations: pb.evaluations,
        termination,
    })
}
