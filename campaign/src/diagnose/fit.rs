//! Output-error fits of effect parameters over a whole campaign: finite-difference
//! sensitivities of the normalized residual ([`super::evaluate`]) and a bounded
//! Levenberg–Marquardt on them, with the statistics a verdict needs (effective sample size,
//! BIC, confidence intervals inflated for autocorrelated residuals, correlations).
//!
//! Why not a generic LM with an internal finite-difference Jacobian: every Jacobian column
//! here is a replay of the whole campaign, so the columns are simulated in parallel (rayon
//! over parameters × runs); the step solve works on the k × k normal equations (k ≤ 4) with
//! an active set for the bounds (a parameter at a bound whose gradient pushes outward is held
//! there), and parameters whose column is zero (e.g. the saturation angle of a wake shadowing
//! of strength 0) are left out of the step instead of making the system singular.

use analysis::sysid;
use anyhow::{Result, anyhow};
use nalgebra::{DMatrix, DVector};
use plant::effects::{Effect, ParamSpec};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::evaluate::{Evaluator, rss};

/// The free parameters of a list of effects, flattened in list then parameter order.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The effects (their current parameter values are ignored by [`Layout::effects`]).
    pub effects: Vec<Effect>,
    /// Every parameter, flattened.
    pub specs: Vec<ParamSpec>,
    /// Effect index of each parameter.
    pub owner: Vec<usize>,
}

impl Layout {
    /// The layout of `effects`, starting from their own values ([`Layout::start`]).
    pub fn new(effects: &[Effect]) -> Self {
        let mut specs = Vec::new();
        let mut owner = Vec::new();
        for (i, e) in effects.iter().enumerate() {
            for s in e.parameters() {
                specs.push(s);
                owner.push(i);
            }
        }
        Self {
            effects: effects.to_vec(),
            specs,
            owner,
        }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.specs.len()
    }

    /// True without parameters.
    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// The effects' own parameter values.
    pub fn start(&self) -> Vec<f64> {
        self.specs.iter().map(|s| s.value).collect()
    }

    /// The effects with parameters `p` (errors: a value out of its bounds).
    pub fn effects(&self, p: &[f64]) -> Result<Vec<Effect>> {
        self.effects
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let v: Vec<f64> = (0..p.len())
                    .filter(|&j| self.owner[j] == i)
                    .map(|j| p[j])
                    .collect();
                e.with_parameters(&v)
                    .map_err(|err| anyhow!("{}: {err}", e.name()))
            })
            .collect()
    }

    /// `p` clamped to the bounds.
    pub fn clamp(&self, p: &[f64]) -> Vec<f64> {
        p.iter()
            .zip(&self.specs)
            .map(|(v, s)| v.clamp(s.lower, s.upper))
            .collect()
    }

    /// Finite-difference step of parameter j: `fraction` of its bound range, signed so the
    /// perturbed value stays within the bounds.
    pub fn step(&self, j: usize, p: &[f64], fraction: f64) -> f64 {
        let s = &self.specs[j];
        let h = fraction * (s.upper - s.lower);
        if p[j] + h <= s.upper { h } else { -h }
    }

    /// Dotted name `effect.parameter` of parameter j.
    pub fn name(&self, j: usize) -> String {
        format!(
            "{}.{}",
            self.effects[self.owner[j]].name(),
            self.specs[j].name
        )
    }
}

/// Options of [`levenberg_marquardt`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Maximum accepted steps.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the RSS by less than this fraction.
    pub tolerance: f64,
    /// Finite-difference step as a fraction of each parameter's bound range.
    pub fd_step: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 12,
            tolerance: 1e-4,
            fd_step: 2e-3,
        }
    }
}

/// A fitted parameter set.
#[derive(Debug, Clone)]
pub struct LmOutcome {
    /// The parameters.
    pub p: Vec<f64>,
    /// The runs' residuals at `p` (order of the `runs` given).
    pub residual: Vec<Vec<f64>>,
    /// Σ r² at `p`.
    pub rss: f64,
    /// Jacobian columns at `p` (flattened over the runs, as `residual`).
    pub jacobian: Vec<Vec<f64>>,
    /// Accepted steps.
    pub iterations: usize,
    /// The tolerance was met (else the iteration limit).
    pub converged: bool,
    /// Simulations run.
    pub simulations: usize,
}

fn flat(r: &[Vec<f64>]) -> Vec<f64> {
    r.iter().flatten().copied().collect()
}

/// The Jacobian columns of the runs' residual at `p` (`r0` = the residual at `p`).
pub fn jacobian(
    ev: &Evaluator,
    runs: &[usize],
    layout: &Layout,
    p: &[f64],
    r0: &[f64],
    fd_step: f64,
) -> Result<Vec<Vec<f64>>> {
    (0..layout.len())
        .into_par_iter()
        .map(|j| {
            let h = layout.step(j, p, fd_step);
            let mut q = p.to_vec();
            q[j] += h;
            let r = flat(&ev.residuals(runs, &layout.effects(&q)?)?);
            Ok(r.iter().zip(r0).map(|(a, b)| (a - b) / h).collect())
        })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Normal equations G = JᵀJ, g = Jᵀr.
pub fn normal_equations(jac: &[Vec<f64>], r: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
    let k = jac.len();
    let g = DMatrix::from_fn(k, k, |i, j| dot(&jac[i], &jac[j]));
    let b = DVector::from_fn(k, |i, _| dot(&jac[i], r));
    (g, b)
}

/// Parameters that may move: a non-zero sensitivity, and not held at a bound by a gradient
/// pointing outward (the descent direction is −g).
fn free_set(layout: &Layout, p: &[f64], gm: &DMatrix<f64>, g: &DVector<f64>) -> Vec<usize> {
    let gmax = (0..p.len()).map(|j| gm[(j, j)]).fold(0.0, f64::max);
    (0..p.len())
        .filter(|&j| {
            let s = &layout.specs[j];
            gm[(j, j)] > 1e-12 * gmax.max(f64::MIN_POSITIVE)
                && !(p[j] <= s.lower && g[j] >= 0.0)
                && !(p[j] >= s.upper && g[j] <= 0.0)
        })
        .collect()
}

/// Solve (G + λ diag G) δ = −g on the free set (δ = 0 elsewhere).
fn damped_step(gm: &DMatrix<f64>, g: &DVector<f64>, free: &[usize], lambda: f64) -> Vec<f64> {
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

/// Bounded Levenberg–Marquardt on the runs `runs` of `ev`, the parameters of `layout` from
/// `p0` (module documentation).
pub fn levenberg_marquardt(
    ev: &Evaluator,
    runs: &[usize],
    layout: &Layout,
    p0: &[f64],
    opts: &LmOptions,
) -> Result<LmOutcome> {
    let mut p = layout.clamp(p0);
    let mut res = ev.residuals(runs, &layout.effects(&p)?)?;
    let mut r = flat(&res);
    let mut cost = rss(&res);
    let mut jac = jacobian(ev, runs, layout, &p, &r, opts.fd_step)?;
    let mut sims = runs.len() * (1 + layout.len());
    let mut lambda = 1e-3;
    let (mut iterations, mut converged) = (0, false);
    'outer: while iterations < opts.max_iterations {
        let (gm, g) = normal_equations(&jac, &r);
        let free = free_set(layout, &p, &gm, &g);
        if free.is_empty() {
            converged = true;
            break;
        }
        for _ in 0..12 {
            let d = damped_step(&gm, &g, &free, lambda);
            let q: Vec<f64> =
                layout.clamp(&p.iter().zip(&d).map(|(a, b)| a + b).collect::<Vec<_>>());
            let moved = q
                .iter()
                .zip(&p)
                .zip(&layout.specs)
                .map(|((a, b), s)| (a - b).abs() / (s.upper - s.lower))
                .fold(0.0, f64::max);
            if moved < 1e-7 {
                converged = true;
                break 'outer;
            }
            let rq = ev.residuals(runs, &layout.effects(&q)?)?;
            sims += runs.len();
            let cq = rss(&rq);
            if cq < cost {
                let gain = (cost - cq) / cost;
                p = q;
                res = rq;
                r = flat(&res);
                cost = cq;
                iterations += 1;
                lambda = (lambda / 3.0).max(1e-9);
                jac = jacobian(ev, runs, layout, &p, &r, opts.fd_step)?;
                sims += runs.len() * layout.len();
                if gain < opts.tolerance {
                    converged = true;
                    break 'outer;
                }
                continue 'outer;
            }
            lambda *= 4.0;
        }
        // No step lowered the cost: a (local) minimum at this resolution.
        converged = true;
        break;
    }
    Ok(LmOutcome {
        p,
        residual: res,
        rss: cost,
        jacobian: jac,
        iterations,
        converged,
        simulations: sims,
    })
}

/// Start points of a fit from `p0`: `p0` itself and, when some parameters have no
/// first-order effect at `p0` (a zero Jacobian column, e.g. the saturation angle of a wake
/// shadowing of strength 0) or sit at a bound (where a gradient pointing outward holds them,
/// e.g. an actuation lag whose τ → 0⁺ limit differs from τ = 0), `p0` with those parameters
/// at 3 % and 20 % of their bound range: the fit may otherwise stay at the bound or end on a
/// ridge far from the optimum.
pub fn starts(layout: &Layout, p0: &[f64], jac: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let norms: Vec<f64> = jac.iter().map(|c| dot(c, c)).collect();
    let max = norms.iter().copied().fold(0.0, f64::max);
    let moved: Vec<usize> = (0..norms.len())
        .filter(|&j| {
            let s = &layout.specs[j];
            norms[j] <= 1e-12 * max.max(f64::MIN_POSITIVE) || p0[j] <= s.lower || p0[j] >= s.upper
        })
        .collect();
    let mut out = vec![p0.to_vec()];
    if !moved.is_empty() {
        for frac in [0.03, 0.2] {
            let mut q = p0.to_vec();
            for &j in &moved {
                let s = &layout.specs[j];
                q[j] = if p0[j] >= s.upper {
                    s.upper - frac * (s.upper - s.lower)
                } else {
                    s.lower + frac * (s.upper - s.lower)
                };
            }
            out.push(q);
        }
    }
    out
}

/// [`levenberg_marquardt`] from every start of [`starts`] (in parallel); the lowest RSS
/// wins. Returns the fit and the start it came from.
pub fn multi_start(
    ev: &Evaluator,
    runs: &[usize],
    layout: &Layout,
    p0: &[f64],
    opts: &LmOptions,
) -> Result<(LmOutcome, Vec<f64>)> {
    let p0 = layout.clamp(p0);
    let r0 = flat(&ev.residuals(runs, &layout.effects(&p0)?)?);
    let jac = jacobian(ev, runs, layout, &p0, &r0, opts.fd_step)?;
    let pts = starts(layout, &p0, &jac);
    let base_sims = runs.len() * (1 + layout.len());
    let fits: Vec<(LmOutcome, Vec<f64>)> = pts
        .into_par_iter()
        .map(|q| levenberg_marquardt(ev, runs, layout, &q, opts).map(|f| (f, q)))
        .collect::<Result<_>>()?;
    let sims: usize = fits.iter().map(|f| f.0.simulations).sum::<usize>() + base_sims;
    let (mut best, q) = fits
        .into_iter()
        .min_by(|a, b| a.0.rss.total_cmp(&b.0.rss))
        .ok_or_else(|| anyhow!("no start point"))?;
    best.simulations = sims;
    Ok((best, q))
}

/// Effective number of independent samples of a set of run residuals: the Bartlett
/// estimate (`analysis::sysid::residual::effective_sample_size_bartlett`) of every channel of
/// every run, summed.
pub fn effective_samples(ev: &Evaluator, runs: &[usize], residual: &[Vec<f64>]) -> Result<f64> {
    let mut total = 0.0;
    for (&i, r) in runs.iter().zip(residual) {
        let n = ev.runs[i].n;
        for c in r.chunks(n) {
            let lag = (n / 4).clamp(1, 200);
            total += sysid::residual::effective_sample_size_bartlett(c, lag)
                .map_err(|e| anyhow!("run `{}`: {e}", ev.runs[i].id))?;
        }
    }
    Ok(total)
}

/// A fitted parameter with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParam {
    /// `effect.parameter`.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Fitted value.
    pub value: f64,
    /// Half-width of the 95 % confidence interval (covariance inflated by n / n_eff);
    /// infinite when not identifiable.
    pub ci95: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// The data do not determine it: zero sensitivity, or a confidence interval wider than
    /// its bound range.
    pub identifiable: bool,
    /// At a bound after the fit.
    pub at_bound: bool,
}

/// Parameter statistics at a fit: values, confidence intervals and the correlation matrix.
/// `n` residual samples, `n_eff` effective ones.
pub fn parameter_stats(
    layout: &Layout,
    fit: &LmOutcome,
    n: usize,
    n_eff: f64,
) -> (Vec<FittedParam>, Vec<Vec<f64>>) {
    let k = layout.len();
    let (gm, _) = normal_equations(&fit.jacobian, &flat(&fit.residual));
    let gmax = (0..k).map(|j| gm[(j, j)]).fold(0.0, f64::max);
    let sens: Vec<usize> = (0..k)
        .filter(|&j| gm[(j, j)] > 1e-12 * gmax.max(f64::MIN_POSITIVE))
        .collect();
    let s2 = fit.rss / (n.saturating_sub(k)).max(1) as f64;
    let inflate = n as f64 / n_eff.max(1.0);
    let mut cov = DMatrix::from_element(k, k, f64::NAN);
    if !sens.is_empty() {
        let m = sens.len();
        let a = DMatrix::from_fn(m, m, |i, j| gm[(sens[i], sens[j])]);
        if let Some(inv) = a.try_inverse() {
            for i in 0..m {
                for j in 0..m {
                    cov[(sens[i], sens[j])] = s2 * inflate * inv[(i, j)];
                }
            }
        }
    }
    let params = (0..k)
        .map(|j| {
            let s = &layout.specs[j];
            let var = cov[(j, j)];
            let ci = if var.is_finite() && var >= 0.0 {
                1.96 * var.sqrt()
            } else {
                f64::INFINITY
            };
            let range = s.upper - s.lower;
            FittedParam {
                name: layout.name(j),
                unit: s.unit.to_string(),
                value: fit.p[j],
                ci95: ci,
                lower: s.lower,
                upper: s.upper,
                identifiable: ci.is_finite() && 2.0 * ci < range,
                at_bound: fit.p[j] <= s.lower || fit.p[j] >= s.upper,
            }
        })
        .collect();
    let corr = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    let c = cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt();
                    if c.is_finite() {
                        c
                    } else if i == j {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    (params, corr)
}

/// The Gauss–Newton predicted RSS drop of a linearized residual r + J δ with δ kept within
/// the bounds (active set: a parameter whose step leaves its bounds is fixed at the bound and
/// the rest re-solved): ‖r‖² − min ‖r + J δ‖². Returns (drop, δ).
pub fn predicted_drop(layout: &Layout, p: &[f64], jac: &[Vec<f64>], r: &[f64]) -> (f64, Vec<f64>) {
    let k = jac.len();
    let (gm, g) = normal_equations(jac, r);
    let mut fixed = vec![None::<f64>; k];
    let gmax = (0..k).map(|j| gm[(j, j)]).fold(0.0, f64::max);
    for j in 0..k {
        if gm[(j, j)] <= 1e-12 * gmax.max(f64::MIN_POSITIVE) {
            fixed[j] = Some(0.0);
        }
    }
    let mut delta = vec![0.0; k];
    for _ in 0..=k {
        let free: Vec<usize> = (0..k).filter(|&j| fixed[j].is_none()).collect();
        // g' = g + G δ_fixed on the free rows.
        let gf = DVector::from_fn(k, |i, _| {
            g[i] + (0..k)
                .filter_map(|j| fixed[j].map(|d| gm[(i, j)] * d))
                .sum::<f64>()
        });
        let d = damped_step(&gm, &gf, &free, 0.0);
        for j in 0..k {
            delta[j] = fixed[j].unwrap_or(d[j]);
        }
        let mut violated = false;
        for &j in &free {
            let s = &layout.specs[j];
            let v = p[j] + delta[j];
            if v < s.lower || v > s.upper {
                fixed[j] = Some(v.clamp(s.lower, s.upper) - p[j]);
                violated = true;
            }
        }
        if !violated {
            break;
        }
    }
    for j in 0..k {
        delta[j] = fixed[j].unwrap_or(delta[j]);
    }
    // ‖r + Jδ‖² = ‖r‖² + 2 δᵀg + δᵀGδ.
    let dv = DVector::from_vec(delta.clone());
    let change = 2.0 * dv.dot(&g) + (dv.transpose() * &gm * &dv)[(0, 0)];
    ((-change).max(0.0), delta)
}

/// BIC difference of a fit with `k` parameters against the reference:
/// n_eff ln(RSS₁/RSS₀) + k ln n_eff (`analysis::sysid::bic` with the same n_eff).
pub fn delta_bic(rss1: f64, rss0: f64, n_eff: f64, k: usize) -> Result<f64> {
    let b1 = sysid::bic(rss1, n_eff, k).map_err(|e| anyhow!("{e}"))?;
    let b0 = sysid::bic(rss0, n_eff, 0).map_err(|e| anyhow!("{e}"))?;
    Ok(sysid::delta_bic(b1, b0))
}
