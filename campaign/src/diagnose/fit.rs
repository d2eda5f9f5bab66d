//! Output-error fits over a whole campaign: effect parameters and calibration nuisance
//! ([`super::nuisance`]) jointly, by a bounded Levenberg–Marquardt on finite-difference
//! sensitivities of the normalized residual ([`super::evaluate`]), with what a verdict needs:
//! effective sample size, BIC, robust intervals, correlations, the leave-one-group-out
//! prediction.
//!
//! Coordinates ([`Layout`]):
//! - an effect's parameters as the library defines them, except collinear groups, which are
//!   re-parameterized: the four spanwise wind factors become a mean, a spanwise gradient and
//!   a curvature (S_i = 1 + a + b x_i + c q_i with x = (−1, −⅓, ⅓, 1) and q = (1, −1, −1, 1));
//! - integer parameters (the control delay's ticks) are no coordinates: they are searched by
//!   profile ([`profile_ticks`]);
//! - nuisance θ with their Gaussian priors: (θ/w)² is added to the RSS.
//!
//! Why not a generic LM: every Jacobian column is a replay of the whole campaign, so the
//! columns are simulated in parallel (rayon over parameters × runs); the step solve works on
//! the k × k normal equations with an active set for the bounds, and parameters whose column
//! is zero (the saturation angle of a wake shadowing of strength 0) are left out of the step.
//!
//! Intervals ([`parameter_stats`]): the cluster-robust sandwich with the runs as clusters
//! (`analysis::sysid::robust::cluster_sandwich`), which holds when the residual is
//! autocorrelated and its scatter differs between runs, with Student's t for G − 1 degrees
//! of freedom; never narrower than the classical interval inflated by N/n_eff, nor than the
//! delete-a-group jackknife of the held-out fits ([`jackknife_variance`]), which widens it
//! when the estimate moves with the wind speed left out (a model that is not exact). That
//! holds for the nuisance too: a calibrated value that stands in for what the model lacks
//! moves with the group left out, however sharply the sandwich fixes it.

use analysis::sysid::{self, FdStep, LeastSquares, LmOptions, damped_step, free_set};
use nalgebra::{DMatrix, DVector};
use plant::effects::{Effect, N_SECTIONS, ParamSpec};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{Context, Result, invalid};

use super::evaluate::{Evaluator, Model, rss};
use super::nuisance::{Prior, narrows_prior};

/// Spanwise position of each section's centre, scaled to [−1, 1].
const SPAN_X: [f64; N_SECTIONS] = [-1.0, -1.0 / 3.0, 1.0 / 3.0, 1.0];
/// The spanwise curvature shape (x² less its mean, scaled to ±1).
const SPAN_Q: [f64; N_SECTIONS] = [1.0, -1.0, -1.0, 1.0];

/// What a coordinate of a [`Layout`] is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coord {
    /// Parameter `param` of effect `effect` (its [`Effect::parameters`] index).
    Param {
        /// Effect index.
        effect: usize,
        /// Parameter index.
        param: usize,
    },
    /// Spanwise wind mode (0 mean, 1 gradient, 2 curvature) of effect `effect`.
    Spanwise {
        /// Effect index.
        effect: usize,
        /// Mode.
        mode: usize,
    },
    /// Nuisance parameter `k` (index into [`Layout::priors`]).
    Nuisance(usize),
}

/// The free coordinates of a list of effects and the nuisance, flattened.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The effects (their values are the start; integer parameters stay as they are).
    pub effects: Vec<Effect>,
    /// Every coordinate: name, unit, start value, bounds.
    pub specs: Vec<ParamSpec>,
    /// What each coordinate is.
    pub coords: Vec<Coord>,
    /// The nuisance priors (θ order of [`Model::theta`]).
    pub priors: Vec<Prior>,
    /// Nuisance values of the model when they are not coordinates, and the start when they
    /// are.
    pub theta0: Vec<f64>,
}

fn spec(name: &'static str, unit: &'static str, value: f64, lower: f64, upper: f64) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        value,
        lower,
        upper,
    }
}

/// Whether a parameter is a whole number (searched by profile, never stepped).
pub fn is_integer(e: &Effect) -> bool {
    matches!(e, Effect::ControlDelay { .. })
}

const SPAN_NAMES: [&str; 3] = ["mean", "gradient", "curvature"];

impl Layout {
    /// The layout of `effects` (from their own values) with the nuisance `priors` as
    /// coordinates when `fit_nuisance` (from `theta0`), else held at `theta0`.
    pub fn new(effects: &[Effect], priors: &[Prior], theta0: &[f64], fit_nuisance: bool) -> Self {
        let which: Vec<usize> = if fit_nuisance {
            (0..priors.len()).collect()
        } else {
            Vec::new()
        };
        Self::with_nuisance(effects, priors, theta0, &which)
    }

    /// [`Layout::new`] with only the nuisance coordinates `which` (indices into `priors`,
    /// ascending) fitted; the others are held at `theta0`.
    pub fn with_nuisance(
        effects: &[Effect],
        priors: &[Prior],
        theta0: &[f64],
        which: &[usize],
    ) -> Self {
        let mut specs = Vec::new();
        let mut coords = Vec::new();
        for (i, e) in effects.iter().enumerate() {
            match e {
                Effect::SpanwiseWind { factors } => {
                    let d: Vec<f64> = factors.iter().map(|f| f - 1.0).collect();
                    let dot = |w: &[f64]| {
                        d.iter().zip(w).map(|(a, b)| a * b).sum::<f64>()
                            / w.iter().map(|b| b * b).sum::<f64>()
                    };
                    let start = [
                        d.iter().sum::<f64>() / N_SECTIONS as f64,
                        dot(&SPAN_X),
                        dot(&SPAN_Q),
                    ];
                    let bounds = [(-0.5, 0.5), (-0.5, 0.5), (-0.3, 0.3)];
                    for m in 0..3 {
                        specs.push(spec(SPAN_NAMES[m], "–", start[m], bounds[m].0, bounds[m].1));
                        coords.push(Coord::Spanwise { effect: i, mode: m });
                    }
                }
                e if is_integer(e) => {}
                e => {
                    for (j, s) in e.parameters().into_iter().enumerate() {
                        specs.push(s);
                        coords.push(Coord::Param {
                            effect: i,
                            param: j,
                        });
                    }
                }
            }
        }
        let theta0 = if theta0.len() == priors.len() {
            theta0.to_vec()
        } else {
            vec![0.0; priors.len()]
        };
        for &k in which {
            let (lo, hi) = priors[k].kind.bounds();
            specs.push(spec(priors[k].kind.name(), "–", theta0[k], lo, hi));
            coords.push(Coord::Nuisance(k));
        }
        Self {
            effects: effects.to_vec(),
            specs,
            coords,
            priors: priors.to_vec(),
            theta0,
        }
    }

    /// The layout with the effects' coordinates dropped: their parameters are held at the
    /// effects' values and only the nuisance coordinates stay.
    pub fn holding_effects(mut self) -> Self {
        (self.specs, self.coords) = self
            .specs
            .into_iter()
            .zip(self.coords)
            .filter(|(_, c)| matches!(c, Coord::Nuisance(_)))
            .unzip();
        self
    }

    /// Number of coordinates.
    pub fn len(&self) -> usize {
        self.specs.len()
    }

    /// True without coordinates.
    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// Effect coordinates (not nuisance).
    pub fn n_effect_params(&self) -> usize {
        self.coords
            .iter()
            .filter(|c| !matches!(c, Coord::Nuisance(_)))
            .count()
    }

    /// The coordinates of the last effect (the candidate being added).
    pub fn last_effect_coords(&self) -> Vec<usize> {
        let last = self.effects.len().checked_sub(1);
        (0..self.len())
            .filter(|&j| match self.coords[j] {
                Coord::Param { effect, .. } | Coord::Spanwise { effect, .. } => {
                    Some(effect) == last
                }
                Coord::Nuisance(_) => false,
            })
            .collect()
    }

    /// The start values.
    pub fn start(&self) -> Vec<f64> {
        self.specs.iter().map(|s| s.value).collect()
    }

    /// 1/w² of coordinate j when it has a prior (nuisance), else 0.
    pub fn prior_precision(&self, j: usize) -> f64 {
        match self.coords[j] {
            Coord::Nuisance(k) => 1.0 / self.priors[k].width.powi(2),
            _ => 0.0,
        }
    }

    /// Σ (θ/w)² at `p`.
    pub fn prior_cost(&self, p: &[f64]) -> f64 {
        (0..p.len())
            .map(|j| self.prior_precision(j) * p[j] * p[j])
            .sum()
    }

    /// The model at `p` (errors: a value out of its bounds).
    pub fn model(&self, p: &[f64]) -> Result<Model> {
        let mut theta = self.theta0.clone();
        let mut native: Vec<Vec<f64>> = self
            .effects
            .iter()
            .map(|e| e.parameters().iter().map(|s| s.value).collect())
            .collect();
        let mut span: Vec<[f64; 3]> = vec![[0.0; 3]; self.effects.len()];
        for (j, c) in self.coords.iter().enumerate() {
            match *c {
                Coord::Param { effect, param } => native[effect][param] = p[j],
                Coord::Spanwise { effect, mode } => span[effect][mode] = p[j],
                Coord::Nuisance(k) => theta[k] = p[j],
            }
        }
        let effects = self
            .effects
            .iter()
            .enumerate()
            .map(|(i, e)| {
                if let Effect::SpanwiseWind { .. } = e {
                    let [a, b, c] = span[i];
                    native[i] = (0..N_SECTIONS)
                        .map(|s| (1.0 + a + b * SPAN_X[s] + c * SPAN_Q[s]).clamp(0.5, 1.5))
                        .collect();
                }
                e.with_parameters(&native[i]).with_context(|| e.name())
            })
            .collect::<Result<_>>()?;
        Ok(Model { effects, theta })
    }

    /// `p` clamped to the bounds.
    pub fn clamp(&self, p: &[f64]) -> Vec<f64> {
        p.iter()
            .zip(&self.specs)
            .map(|(v, s)| v.clamp(s.lower, s.upper))
            .collect()
    }

    /// Finite-difference step of coordinate j: `fraction` of its bound range, signed so the
    /// perturbed value stays within the bounds.
    pub fn step(&self, j: usize, p: &[f64], fraction: f64) -> f64 {
        let s = &self.specs[j];
        sysid::fd_step((s.lower, s.upper), p[j], fraction)
    }

    /// (lower, upper) of every coordinate.
    pub fn bounds(&self) -> Vec<(f64, f64)> {
        self.specs.iter().map(|s| (s.lower, s.upper)).collect()
    }

    /// Dotted name of coordinate j: `effect.parameter`, `spanwise_wind.gradient`,
    /// `nuisance.pitch_frequency`.
    pub fn name(&self, j: usize) -> String {
        match self.coords[j] {
            Coord::Param { effect, .. } | Coord::Spanwise { effect, .. } => {
                format!("{}.{}", self.effects[effect].name(), self.specs[j].name)
            }
            Coord::Nuisance(_) => format!("nuisance.{}", self.specs[j].name),
        }
    }
}

/// Options of [`levenberg_marquardt`]: the solver's (`analysis::sysid::LmOptions`), with
/// diagnose's defaults: 10 accepted steps, tolerance 3e-4, 10 trials, Broyden updates, and
/// forward differences of 2e-3 of each bound range.
pub fn lm_options(max_iterations: usize) -> LmOptions {
    LmOptions {
        max_iterations,
        tolerance: 3e-4,
        max_trials: 10,
        broyden: true,
        fd: FdStep::OfRange(2e-3),
        ..LmOptions::default()
    }
}

/// A fitted parameter set.
#[derive(Debug, Clone)]
pub struct LmOutcome {
    /// The coordinates.
    pub p: Vec<f64>,
    /// The runs' residuals at `p` (order of the `runs` given).
    pub residual: Vec<Vec<f64>>,
    /// Σ r² of the data at `p` (without the prior).
    pub rss: f64,
    /// The cost minimized: `rss` + the prior's Σ (θ/w)².
    pub cost: f64,
    /// Jacobian columns at `p` (flattened over the runs, as `residual`).
    pub jacobian: Vec<Vec<f64>>,
    /// Accepted steps.
    pub iterations: usize,
    /// The tolerance was met (else the iteration limit).
    pub converged: bool,
}

fn flat(r: &[Vec<f64>]) -> Vec<f64> {
    r.iter().flatten().copied().collect()
}

/// The Jacobian columns of the runs' residual at `p` (`r0` = the residual at `p`), every
/// coordinate in parallel, by forward differences of `fd_step` of each bound range.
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
            let r = flat(&ev.residuals(runs, &layout.model(&q)?)?);
            Ok(r.iter().zip(r0).map(|(a, b)| (a - b) / h).collect())
        })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Normal equations with the nuisance prior: G = JᵀJ + P, g = Jᵀr + P p
/// (`analysis::sysid::normal_equations` with P = diag(1/w²) on the nuisance coordinates).
pub fn normal_equations(
    layout: &Layout,
    p: &[f64],
    jac: &[Vec<f64>],
    r: &[f64],
) -> (DMatrix<f64>, DVector<f64>) {
    sysid::normal_equations(jac, r, p, |j| layout.prior_precision(j))
}

/// The campaign fit as a least-squares problem: the runs `runs` of `ev` replayed at the
/// coordinates of `layout`, the residuals flattened over the runs.
struct CampaignFit<'a> {
    ev: &'a Evaluator,
    runs: &'a [usize],
    layout: &'a Layout,
    bounds: Vec<(f64, f64)>,
}

impl<'a> CampaignFit<'a> {
    fn new(ev: &'a Evaluator, runs: &'a [usize], layout: &'a Layout) -> Self {
        Self {
            ev,
            runs,
            layout,
            bounds: layout.bounds(),
        }
    }
}

impl sysid::LeastSquares for CampaignFit<'_> {
    type Error = crate::Error;

    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn residual(&mut self, p: &[f64]) -> Result<Vec<f64>> {
        Ok(flat(&self.ev.residuals(self.runs, &self.layout.model(p)?)?))
    }

    fn jacobian(&mut self, p: &[f64], r: &[f64], fd: FdStep) -> Result<Vec<Vec<f64>>> {
        let FdStep::OfRange(fraction) = fd else {
            return Err(invalid!(
                "a campaign fit differences by a fraction of each bound range"
            ));
        };
        jacobian(self.ev, self.runs, self.layout, p, r, fraction)
    }

    fn prior_precision(&self, j: usize) -> f64 {
        self.layout.prior_precision(j)
    }
}

/// The workspace's bounded Levenberg–Marquardt (`analysis::sysid::levenberg_marquardt`) on
/// the runs `runs` of `ev`, the coordinates of `layout` from `p0`, the nuisance prior in the
/// cost (module documentation).
pub fn levenberg_marquardt(
    ev: &Evaluator,
    runs: &[usize],
    layout: &Layout,
    p0: &[f64],
    opts: &LmOptions,
) -> Result<LmOutcome> {
    let mut problem = CampaignFit::new(ev, runs, layout);
    let fit = sysid::levenberg_marquardt(&mut problem, p0, opts)?;
    let mut rest = fit.residual.as_slice();
    let residual = runs
        .iter()
        .map(|&i| {
            let (head, tail) = rest.split_at(ev.runs[i].len());
            rest = tail;
            head.to_vec()
        })
        .collect();
    Ok(LmOutcome {
        p: fit.p,
        residual,
        rss: fit.rss,
        cost: fit.cost,
        jacobian: fit.jacobian,
        iterations: fit.iterations,
        converged: fit.converged,
    })
}

/// Start points of a fit from `p0`: `p0` itself and, when some effect coordinates have no
/// first-order effect at `p0` (`zero`, e.g. the saturation angle of a wake shadowing of
/// strength 0) or sit at a bound (e.g. an actuation lag whose τ → 0⁺ limit differs from
/// τ = 0), `p0` with those coordinates at 3 % and 20 % of their bound range.
pub fn starts(layout: &Layout, p0: &[f64], zero: &[bool]) -> Vec<Vec<f64>> {
    let moved: Vec<usize> = (0..layout.len())
        .filter(|&j| !matches!(layout.coords[j], Coord::Nuisance(_)))
        .filter(|&j| {
            let s = &layout.specs[j];
            zero.get(j).copied().unwrap_or(false) || p0[j] <= s.lower || p0[j] >= s.upper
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

/// [`levenberg_marquardt`] from every start of [`starts`] (in parallel); the lowest cost
/// wins. `zero` flags the coordinates without first-order effect at `p0` (from a
/// screening); `None`: found from the Jacobian at `p0`.
pub fn multi_start(
    ev: &Evaluator,
    runs: &[usize],
    layout: &Layout,
    p0: &[f64],
    zero: Option<&[bool]>,
    opts: &LmOptions,
) -> Result<LmOutcome> {
    let p0 = layout.clamp(p0);
    let pts = match zero {
        Some(z) => starts(layout, &p0, z),
        None => {
            let r0 = flat(&ev.residuals(runs, &layout.model(&p0)?)?);
            let jac = CampaignFit::new(ev, runs, layout).jacobian(&p0, &r0, opts.fd)?;
            let norms: Vec<f64> = jac.iter().map(|c| dot(c, c)).collect();
            let max = norms.iter().copied().fold(0.0, f64::max);
            let z: Vec<bool> = norms
                .iter()
                .map(|v| *v <= 1e-12 * max.max(f64::MIN_POSITIVE))
                .collect();
            starts(layout, &p0, &z)
        }
    };
    let fits: Vec<LmOutcome> = pts
        .into_par_iter()
        .map(|q| levenberg_marquardt(ev, runs, layout, &q, opts))
        .collect::<Result<_>>()?;
    fits.into_iter()
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
        .context("no start point")
}

/// Row offsets of each run's block in a flattened residual of `runs`.
fn offsets(residual: &[Vec<f64>]) -> Vec<usize> {
    let mut o = vec![0];
    for r in residual {
        o.push(o.last().copied().unwrap_or(0) + r.len());
    }
    o
}

/// One held-out group's prediction: its runs, their residuals, the point they were
/// predicted at.
type GroupPrediction = (Vec<usize>, Vec<Vec<f64>>, Vec<f64>);

/// Halvings of a held-out step before the full fit's point is kept ([`held_out`]).
const HELD_OUT_HALVINGS: usize = 4;

/// The leave-one-group-out prediction of a fit: for each held-out group, one Gauss–Newton
/// step of the fit to the other groups from the full fit (the full fit's Jacobian and
/// residual restricted to their rows, the prior kept), halved until it lowers their cost
/// (at most [`HELD_OUT_HALVINGS`] tries, then the full fit's point), then the group's runs
/// replayed at that point. With one group, the fit's own residual. Returns the residuals in
/// run order.
///
/// Why one step from the full fit rather than a new fit per group: the full fit is the
/// others' fit plus one group's pull, a small perturbation the linearization carries (the
/// usual approximate cross-validation), and it costs one to four replays of every run per
/// group instead of a multi-start fit per group. The halving matters near flutter: leaving
/// out the top wind speed, an undamped step overshot and its prediction there was up to 3×
/// worse than the fit's.
pub fn held_out(ev: &Evaluator, layout: &Layout, fit: &LmOutcome) -> Result<HeldOut> {
    if ev.groups.len() < 2 || layout.is_empty() {
        return Ok(HeldOut {
            residual: fit.residual.clone(),
            points: Vec::new(),
        });
    }
    let all = ev.all_runs();
    let off = offsets(&fit.residual);
    let k = layout.len();
    let parts: Vec<GroupPrediction> = (0..ev.groups.len())
        .into_par_iter()
        .map(|g| -> Result<_> {
            let (train, test) = ev.split(g);
            if test.is_empty() {
                return Ok((test, Vec::new(), Vec::new()));
            }
            let rows: Vec<(usize, usize)> = train.iter().map(|&i| (off[i], off[i + 1])).collect();
            let sub = |c: &[f64]| -> Vec<f64> {
                rows.iter()
                    .flat_map(|&(a, b)| c[a..b].iter().copied())
                    .collect()
            };
            let jt: Vec<Vec<f64>> = fit.jacobian.iter().map(|c| sub(c)).collect();
            let rt = sub(&flat(&fit.residual));
            let (gm, gv) = normal_equations(layout, &fit.p, &jt, &rt);
            let free = free_set(&layout.bounds(), &fit.p, &gm, &gv);
            let d = damped_step(&gm, &gv, &free, 0.0);
            debug_assert_eq!(d.len(), k);
            // The step is kept, or halved, only while it lowers the other groups' cost: a
            // linearization that overshoots is no fit to them.
            let c0 = dot(&rt, &rt) + layout.prior_cost(&fit.p);
            let mut scale = 1.0;
            for _ in 0..HELD_OUT_HALVINGS {
                let q = layout.clamp(
                    &fit.p
                        .iter()
                        .zip(&d)
                        .map(|(a, b)| a + scale * b)
                        .collect::<Vec<_>>(),
                );
                let r = ev.residuals(&all, &layout.model(&q)?)?;
                let c =
                    train.iter().map(|&i| dot(&r[i], &r[i])).sum::<f64>() + layout.prior_cost(&q);
                if c < c0 {
                    let r = test.iter().map(|&i| r[i].clone()).collect();
                    return Ok((test, r, q));
                }
                scale *= 0.5;
            }
            let r = test.iter().map(|&i| fit.residual[i].clone()).collect();
            Ok((test, r, fit.p.clone()))
        })
        .collect::<Result<_>>()?;
    let mut residual = vec![Vec::new(); ev.runs.len()];
    let mut points = Vec::new();
    for (test, r, q) in parts {
        if !q.is_empty() {
            points.push(q);
        }
        for (i, v) in test.into_iter().zip(r) {
            residual[i] = v;
        }
    }
    Ok(HeldOut { residual, points })
}

/// The leave-one-group-out prediction of a fit ([`held_out`]).
#[derive(Debug, Clone)]
pub struct HeldOut {
    /// Each run's residual predicted without its group (run order).
    pub residual: Vec<Vec<f64>>,
    /// The coordinates each held-out group was predicted at: the fit to the other groups
    /// (one per group with runs; none with fewer than two groups).
    pub points: Vec<Vec<f64>>,
}

/// The delete-a-group jackknife variance of each coordinate, (G − 1)/G · Σ_g (p_g − p̄)², of
/// the fits without one group each (`points`, [`HeldOut::points`]); `None` with fewer than
/// two groups.
///
/// Why beside the sandwich: the sandwich holds the model's form fixed and measures the
/// runs' scatter about it; when the model is not exact, a parameter may stand in for what
/// it lacks differently at each wind speed, and leaving that wind speed out moves it. The
/// jackknife sees that movement; the sandwich does not.
pub fn jackknife_variance(points: &[Vec<f64>]) -> Option<Vec<f64>> {
    let g = points.len();
    if g < 2 {
        return None;
    }
    let k = points[0].len();
    let gf = g as f64;
    Some(
        (0..k)
            .map(|j| {
                let mean = points.iter().map(|p| p[j]).sum::<f64>() / gf;
                (gf - 1.0) / gf * points.iter().map(|p| (p[j] - mean).powi(2)).sum::<f64>()
            })
            .collect(),
    )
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
                .with_context(|| format!("run `{}`", ev.runs[i].id))?;
        }
    }
    Ok(total)
}

/// A fitted parameter with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParam {
    /// `effect.parameter` or `nuisance.kind`.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Fitted value.
    pub value: f64,
    /// Half-width of the 95 % interval: the run-clustered sandwich with Student's t for
    /// runs − 1 degrees of freedom, never below the classical interval inflated by
    /// N/n_eff nor the leave-one-group-out jackknife's (t for groups − 1);
    /// infinite when not identifiable.
    pub ci95: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// The data determine it: a finite interval narrower than its bound range (a nuisance:
    /// narrower than 90 % of its prior's 95 % range), before the jackknife widens it (the
    /// data carry information on it, however much it moves with a group left out; a
    /// calibrated value that moves beyond its prior is told apart in
    /// [`super::nuisance::Calibrated::determined`]).
    pub identifiable: bool,
    /// At a bound after the fit.
    pub at_bound: bool,
    /// A calibration nuisance (not an effect parameter).
    #[serde(default)]
    pub nuisance: bool,
}

impl FittedParam {
    /// The unit as it follows a number in text: ` mm`, or nothing for a dimensionless
    /// parameter (unit `–`).
    pub fn unit_suffix(&self) -> String {
        match self.unit.as_str() {
            "" | "–" => String::new(),
            u => format!(" {u}"),
        }
    }
}

/// Parameter statistics at a fit ([`parameter_stats`]).
#[derive(Debug, Clone)]
pub struct ParamStats {
    /// Values and robust intervals, one per coordinate.
    pub params: Vec<FittedParam>,
    /// Correlation matrix of the coordinates.
    pub correlation: Vec<Vec<f64>>,
    /// The run-clustered sandwich covariance (the classical one with fewer than two runs).
    /// NaN where not identifiable.
    pub covariance: DMatrix<f64>,
    /// The classical covariance, inflated by N/n_eff.
    pub classical: DMatrix<f64>,
    /// Clusters (runs) of the sandwich.
    pub clusters: usize,
}

impl ParamStats {
    /// The Wald test of the coordinates `new` against the values `p0`:
    /// (p − p0)ᵀ C⁻¹ (p − p0) over `new`, the smaller of the sandwich's and the classical
    /// one's (the intervals take the wider of the two), and its p-value
    /// (`sysid::robust::wald_p_value`, F(k, runs − 1)). `None` when neither covariance is
    /// finite and invertible there, or with fewer than two runs.
    pub fn wald(&self, p0: &[f64], new: &[usize]) -> Option<(f64, f64)> {
        let k = new.len();
        if k == 0 {
            return None;
        }
        let d = DVector::from_fn(k, |i, _| self.params[new[i]].value - p0[new[i]]);
        let w_of = |m: &DMatrix<f64>| -> Option<f64> {
            let c = DMatrix::from_fn(k, k, |i, j| m[(new[i], new[j])]);
            if c.iter().any(|v| !v.is_finite()) {
                return None;
            }
            Some((d.transpose() * c.try_inverse()? * &d)[(0, 0)].max(0.0))
        };
        let w = match (w_of(&self.covariance), w_of(&self.classical)) {
            (Some(a), Some(b)) => a.min(b),
            (a, b) => a.or(b)?,
        };
        let pv = sysid::robust::wald_p_value(w, k, self.clusters).ok()?;
        Some((w, pv))
    }
}

/// Parameter statistics at a fit: values, robust intervals, the correlation and covariance
/// matrices. `n` residual samples, `n_eff` effective ones, `heldout` the fit's
/// leave-one-group-out points ([`HeldOut::points`]): no interval is narrower than their
/// jackknife's ([`jackknife_variance`], Student's t for G − 1 degrees of freedom).
pub fn parameter_stats(
    layout: &Layout,
    fit: &LmOutcome,
    n: usize,
    n_eff: f64,
    heldout: &[Vec<f64>],
) -> Result<ParamStats> {
    let k = layout.len();
    let r = flat(&fit.residual);
    let (gm, _) = normal_equations(layout, &fit.p, &fit.jacobian, &r);
    let gmax = (0..k).map(|j| gm[(j, j)]).fold(0.0, f64::max);
    let sens: Vec<usize> = (0..k)
        .filter(|&j| gm[(j, j)] > 1e-12 * gmax.max(f64::MIN_POSITIVE))
        .collect();
    let s2 = fit.rss / (n.saturating_sub(k)).max(1) as f64;
    let inflate = n as f64 / n_eff.max(1.0);
    let classical = classical_covariance(layout, &gm, &sens, s2 * inflate);
    let g = fit.residual.len();
    let sandwich = run_sandwich(layout, fit, &r, &gm);
    let t = if g >= 2 {
        sysid::robust::t_quantile(0.95, (g - 1) as f64)?
    } else {
        1.96
    };
    let cov = sandwich.clone().unwrap_or_else(|| classical.clone());
    let jack = jackknife_variance(heldout).filter(|v| v.len() == k);
    let t_jack = match &jack {
        Some(_) => sysid::robust::t_quantile(0.95, (heldout.len() - 1) as f64)?,
        None => 0.0,
    };
    let params = (0..k)
        .map(|j| {
            let s = &layout.specs[j];
            let vc = classical[(j, j)];
            let vs = sandwich.as_ref().map_or(f64::NAN, |m| m[(j, j)]);
            let half = match (vs.is_finite() && vs >= 0.0, vc.is_finite() && vc >= 0.0) {
                (true, true) => (t * vs.sqrt()).max(1.96 * vc.sqrt()),
                (true, false) => t * vs.sqrt(),
                (false, true) => 1.96 * vc.sqrt(),
                (false, false) => f64::INFINITY,
            };
            let range = s.upper - s.lower;
            let nuisance = matches!(layout.coords[j], Coord::Nuisance(_));
            // Whether the data inform the coordinate is the information's (the sandwich);
            // how far the estimate moves with a group left out only widens its interval.
            let identifiable = half.is_finite()
                && if let Coord::Nuisance(q) = layout.coords[j] {
                    narrows_prior(half, layout.priors[q].width)
                } else {
                    2.0 * half < range
                };
            // The jackknife widens every interval, a nuisance's too: a calibrated value that
            // stands in for what the model lacks moves with the group left out.
            let half = match &jack {
                Some(v) if v[j].is_finite() => half.max(t_jack * v[j].sqrt()),
                _ => half,
            };
            FittedParam {
                name: layout.name(j),
                unit: s.unit.to_string(),
                value: fit.p[j],
                ci95: half,
                lower: s.lower,
                upper: s.upper,
                identifiable,
                at_bound: fit.p[j] <= s.lower || fit.p[j] >= s.upper,
                nuisance,
            }
        })
        .collect();
    let corr = correlation_matrix(&classical, &cov);
    Ok(ParamStats {
        params,
        correlation: corr,
        covariance: cov,
        classical,
        clusters: g,
    })
}

/// The classical covariance of the coordinates `sens` (those the data or the prior inform;
/// NaN elsewhere): the data's information in `gm` (the normal matrix with the prior) scaled
/// by `scale` (the residual variance times N/n_eff), plus the prior's.
fn classical_covariance(
    layout: &Layout,
    gm: &DMatrix<f64>,
    sens: &[usize],
    scale: f64,
) -> DMatrix<f64> {
    let k = layout.len();
    let mut classical = DMatrix::from_element(k, k, f64::NAN);
    if sens.is_empty() {
        return classical;
    }
    let m = sens.len();
    let a = DMatrix::from_fn(m, m, |i, j| {
        let (a, b) = (sens[i], sens[j]);
        let prior = if a == b {
            layout.prior_precision(a)
        } else {
            0.0
        };
        (gm[(a, b)] - prior) / scale + prior
    });
    if let Some(inv) = a.try_inverse() {
        for i in 0..m {
            for j in 0..m {
                classical[(sens[i], sens[j])] = inv[(i, j)];
            }
        }
    }
    classical
}

/// The run-clustered sandwich covariance at `fit` (`r` its flattened residual, `gm` the
/// normal matrix with the prior): scores J_gᵀ r_g per run; `None` with fewer than two runs.
fn run_sandwich(
    layout: &Layout,
    fit: &LmOutcome,
    r: &[f64],
    gm: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let k = layout.len();
    let off = offsets(&fit.residual);
    let g = fit.residual.len();
    if g < 2 {
        return None;
    }
    let scores: Vec<DVector<f64>> = (0..g)
        .map(|run| {
            DVector::from_fn(k, |j, _| {
                dot(
                    &fit.jacobian[j][off[run]..off[run + 1]],
                    &r[off[run]..off[run + 1]],
                )
            })
        })
        .collect();
    let prior = DMatrix::from_fn(k, k, |i, j| {
        if i == j {
            layout.prior_precision(i)
        } else {
            0.0
        }
    });
    sysid::robust::cluster_sandwich(gm, &scores, Some(&prior)).ok()
}

/// The correlation matrix of the classical covariance, the sandwich `cov`'s where the
/// classical one is not finite (1 on the diagonal, 0 where neither is).
fn correlation_matrix(classical: &DMatrix<f64>, cov: &DMatrix<f64>) -> Vec<Vec<f64>> {
    let k = classical.nrows();
    (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    let c = classical[(i, j)] / (classical[(i, i)] * classical[(j, j)]).sqrt();
                    let c = if c.is_finite() {
                        c
                    } else {
                        cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt()
                    };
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
        .collect()
}

/// The score statistic of adding the coordinates `new` (columns `jn` at their absent
/// values) to a fitted model whose coordinates have columns `jo` at its optimum (residual
/// `r`, prior precision `po` per old coordinate): the drop of the RSS predicted with the old
/// coordinates re-optimized (the efficient score g* = g_n − G_no G_oo⁻¹ g_o and information
/// I* = G_nn − G_no G_oo⁻¹ G_on), the step held within the bounds of the coordinates that
/// start on one (`one_sided`: +1 may only grow, −1 only shrink, 0 free). Returns the drop
/// and the predicted step of the new coordinates.
pub fn score_drop(
    jn: &[Vec<f64>],
    one_sided: &[i8],
    jo: &[Vec<f64>],
    po: &[f64],
    go_prior: &[f64],
    r: &[f64],
) -> (f64, Vec<f64>) {
    let (kn, ko) = (jn.len(), jo.len());
    let gnn = DMatrix::from_fn(kn, kn, |i, j| dot(&jn[i], &jn[j]));
    let gno = DMatrix::from_fn(kn, ko, |i, j| dot(&jn[i], &jo[j]));
    let goo = DMatrix::from_fn(ko, ko, |i, j| {
        dot(&jo[i], &jo[j]) + if i == j { po[i] } else { 0.0 }
    });
    let gn = DVector::from_fn(kn, |i, _| dot(&jn[i], r));
    let go = DVector::from_fn(ko, |i, _| dot(&jo[i], r) + go_prior[i]);
    let (info, score) = if ko == 0 {
        (gnn, gn)
    } else {
        match goo
            .clone()
            .pseudo_inverse(1e-12 * goo.norm().max(f64::MIN_POSITIVE))
        {
            Ok(inv) => {
                let a = &gno * &inv;
                (gnn - &a * gno.transpose(), gn - a * go)
            }
            Err(_) => (gnn, gn),
        }
    };
    let dmax = (0..kn).map(|j| info[(j, j)]).fold(0.0, f64::max);
    let mut fixed: Vec<bool> = (0..kn)
        .map(|j| info[(j, j)] <= 1e-12 * dmax.max(f64::MIN_POSITIVE))
        .collect();
    let mut delta = vec![0.0; kn];
    for _ in 0..=kn {
        let free: Vec<usize> = (0..kn).filter(|&j| !fixed[j]).collect();
        delta = damped_step(&info, &score, &free, 0.0);
        let mut violated = false;
        for &j in &free {
            let s = one_sided[j];
            if (s > 0 && delta[j] < 0.0) || (s < 0 && delta[j] > 0.0) {
                fixed[j] = true;
                violated = true;
            }
        }
        if !violated {
            break;
        }
    }
    let dv = DVector::from_vec(delta.clone());
    let change = 2.0 * dv.dot(&score) + (dv.transpose() * &info * &dv)[(0, 0)];
    ((-change).max(0.0), delta)
}

/// BIC difference of a fit with `k` more parameters than the reference:
/// n_eff ln(RSS₁/RSS₀) + k ln n_eff (`analysis::sysid::bic` with the same n_eff).
pub fn delta_bic(rss1: f64, rss0: f64, n_eff: f64, k: usize) -> Result<f64> {
    let b1 = sysid::bic(rss1, n_eff, k)?;
    let b0 = sysid::bic(rss0, n_eff, 0)?;
    Ok(sysid::delta_bic(b1, b0))
}

/// One point of the control delay's profile ([`profile_ticks`]).
#[derive(Debug, Clone)]
pub struct TickPoint {
    /// The delay, control ticks.
    pub ticks: u32,
    /// The runs' residuals at it (order of the campaign's runs).
    pub residual: Vec<Vec<f64>>,
    /// The cost there: Σ r² plus every nuisance prior's Σ (θ/w)².
    pub cost: f64,
    /// The nuisance θ there (the `refit` coordinate fitted, the others held; the effects'
    /// parameters are `profile_ticks`'s own).
    pub theta: Vec<f64>,
}

/// The profile of the integer control delay: the campaign cost of `effects` at nuisance
/// `theta` plus a delay of each number of ticks 0, 1, 2, …, stopped two ticks after the cost
/// last fell or at `max_ticks`. At each tick the nuisance coordinate `refit` (the law's
/// sub-tick timing, which trades against whole ticks) is fitted from 0 by
/// [`levenberg_marquardt`], the other nuisance and the effects' parameters held
/// ([`Layout::holding_effects`]), so that the profile compares each tick at its
/// best timing: held at one timing, a tick that needed the other half of the tick lost to its
/// neighbour. Tick 0 is `base` (the current fit) itself. The diagnosis refits the best of
/// these ticks and its neighbours in full (`docs/effects.md`).
#[allow(clippy::too_many_arguments)]
pub fn profile_ticks(
    ev: &Evaluator,
    effects: &[Effect],
    priors: &[Prior],
    theta: &[f64],
    base: &LmOutcome,
    refit: Option<usize>,
    max_ticks: u32,
    opts: &LmOptions,
) -> Result<Vec<TickPoint>> {
    let all = ev.all_runs();
    let prior_cost = |th: &[f64]| -> f64 {
        priors
            .iter()
            .zip(th)
            .map(|(p, v)| (v / p.width).powi(2))
            .sum()
    };
    let mut out = vec![TickPoint {
        ticks: 0,
        residual: base.residual.clone(),
        cost: base.rss + prior_cost(theta),
        theta: theta.to_vec(),
    }];
    let mut best = (0u32, out[0].cost);
    for t in 1..=max_ticks {
        let mut with: Vec<Effect> = effects.iter().filter(|e| !is_integer(e)).cloned().collect();
        with.push(Effect::ControlDelay { ticks: t });
        let mut th = theta.to_vec();
        let point = match refit.filter(|&k| k < th.len()) {
            Some(k) => {
                th[k] = 0.0;
                let layout = Layout::with_nuisance(&with, priors, &th, &[k]).holding_effects();
                let f = levenberg_marquardt(ev, &all, &layout, &layout.start(), opts)?;
                th[k] = f.p[0];
                TickPoint {
                    ticks: t,
                    cost: f.rss + prior_cost(&th),
                    residual: f.residual,
                    theta: th,
                }
            }
            None => {
                let r = ev.residuals(
                    &all,
                    &Model {
                        effects: with,
                        theta: th.clone(),
                    },
                )?;
                TickPoint {
                    ticks: t,
                    cost: rss(&r) + prior_cost(&th),
                    residual: r,
                    theta: th,
                }
            }
        };
        let v = point.cost;
        out.push(point);
        if v < best.1 {
            best = (t, v);
        } else if t >= best.0 + 2 {
            break;
        }
    }
    Ok(out)
}

/// Index of the lowest-cost point of a delay profile (the first of equals).
pub fn lowest_tick(prof: &[TickPoint]) -> usize {
    (0..prof.len())
        .min_by(|&a, &b| prof[a].cost.total_cmp(&prof[b].cost))
        .unwrap_or(0)
}

/// Refits points of a delay profile in full near its lowest: `full` at the lowest tick and
/// its neighbours (in parallel), then at the neighbours of the new lowest while it has one
/// not yet refitted; each refitted point replaces its tick's in `prof`. Tick 0 (the current
/// model) is never refitted. Returns what `full` gave besides the point, by index of `prof`.
pub fn refine_ticks<T: Send>(
    prof: &mut [TickPoint],
    full: impl Fn(&TickPoint) -> Result<(TickPoint, T)> + Sync,
) -> Result<Vec<Option<T>>> {
    let mut out: Vec<Option<T>> = prof.iter().map(|_| None).collect();
    loop {
        let b = lowest_tick(prof);
        let near: Vec<usize> = [b.wrapping_sub(1), b, b + 1]
            .into_iter()
            .filter(|&i| i < prof.len() && prof[i].ticks > 0 && out[i].is_none())
            .collect();
        if near.is_empty() {
            return Ok(out);
        }
        let done: Vec<(usize, (TickPoint, T))> = near
            .par_iter()
            .map(|&i| Ok((i, full(&prof[i])?)))
            .collect::<Result<_>>()?;
        for (i, (point, extra)) in done {
            prof[i] = point;
            out[i] = Some(extra);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(value: f64) -> FittedParam {
        FittedParam {
            name: "x".into(),
            unit: "-".into(),
            value,
            ci95: 0.0,
            lower: -10.0,
            upper: 10.0,
            identifiable: true,
            at_bound: false,
            nuisance: false,
        }
    }

    /// The refits start at the profile's lowest tick and its neighbours and follow the
    /// lowest while it has a neighbour not yet refitted: a local search, never at tick 0.
    #[test]
    fn the_delay_refits_follow_the_lowest_tick() {
        let point = |ticks: u32, cost: f64| TickPoint {
            ticks,
            residual: Vec::new(),
            cost,
            theta: Vec::new(),
        };
        // Timing-only profile: lowest at 1 tick.
        let mut prof: Vec<TickPoint> = [10.0, 5.0, 7.0, 9.0, 12.0, 13.0]
            .iter()
            .enumerate()
            .map(|(t, &c)| point(t as u32, c))
            .collect();
        // Full refits: lower everywhere, lowest near 3 ticks (and a far one at 5 the local
        // search does not reach).
        let full_cost = [f64::NAN, 4.0, 3.0, 2.5, 3.5, 1.0];
        let got = refine_ticks(&mut prof, |p| {
            let t = p.ticks;
            Ok((point(t, full_cost[t as usize]), t))
        })
        .unwrap();
        let refitted: Vec<u32> = got.iter().flatten().copied().collect();
        assert_eq!(refitted, vec![1, 2, 3, 4]);
        assert_eq!(lowest_tick(&prof), 3);
        assert_eq!(prof[0].cost, 10.0);
        assert_eq!(prof[5].cost, 13.0);
    }

    #[test]
    fn a_layout_holding_its_effects_has_only_the_nuisance_coordinates() {
        let priors = super::super::nuisance::default_priors();
        let effects = [
            Effect::Eccentricity { r_e_mm: -2.0 },
            Effect::ControlDelay { ticks: 2 },
        ];
        let theta = vec![0.1; priors.len()];
        let l = Layout::with_nuisance(&effects, &priors, &theta, &[3]).holding_effects();
        assert_eq!(l.coords, vec![Coord::Nuisance(3)]);
        assert_eq!(l.start(), vec![0.1]);
        // The held effect keeps its value in the model.
        let m = l.model(&[0.2]).unwrap();
        assert_eq!(m.effects[0], Effect::Eccentricity { r_e_mm: -2.0 });
        assert_eq!(m.theta[3], 0.2);
    }

    #[test]
    fn the_jackknife_variance_is_the_delete_a_group_formula() {
        // Three groups: p̄ = 2, Σ (p_g − p̄)² = 2, (G − 1)/G · 2 = 4/3; a coordinate that
        // does not move has none.
        let v = jackknife_variance(&[vec![1.0, 5.0], vec![2.0, 5.0], vec![3.0, 5.0]]).unwrap();
        assert!((v[0] - 4.0 / 3.0).abs() < 1e-15, "{v:?}");
        assert_eq!(v[1], 0.0);
        assert!(jackknife_variance(&[vec![1.0]]).is_none());
    }

    #[test]
    fn the_jackknife_widens_a_nuisance_interval_as_it_does_an_effect_s() {
        // A fit the sandwich fixes to about 1e-5, whose four held-out points move the
        // effect by ±0.1 and the nuisance by ±0.2: both intervals are the jackknife's,
        // t(95 %, 3) · √var with var = 3/4 · Σ δ² = 0.03 and 0.12.
        let priors = super::super::nuisance::default_priors();
        let theta = vec![0.0; priors.len()];
        let layout = Layout::with_nuisance(
            &[Effect::Eccentricity { r_e_mm: -2.0 }],
            &priors,
            &theta,
            &[0],
        );
        assert_eq!(
            layout.coords,
            vec![
                Coord::Param {
                    effect: 0,
                    param: 0
                },
                Coord::Nuisance(0)
            ]
        );
        let (runs, n) = (4, 50);
        let col = |j: usize| -> Vec<f64> {
            (0..runs * n)
                .map(|i| ((i * (7 + 5 * j)) as f64 * 0.37).sin())
                .collect()
        };
        let residual: Vec<Vec<f64>> = (0..runs)
            .map(|r| {
                (0..n)
                    .map(|i| 1e-4 * ((r * n + i) as f64 * 1.3).cos())
                    .collect()
            })
            .collect();
        let rss = residual.iter().flatten().map(|v| v * v).sum::<f64>();
        let p = vec![-2.0, 0.05];
        let fit = LmOutcome {
            p: p.clone(),
            residual,
            rss,
            cost: rss + layout.prior_cost(&p),
            jacobian: vec![col(0), col(1)],
            iterations: 3,
            converged: true,
        };
        let points: Vec<Vec<f64>> = [(0.1, -0.2), (-0.1, 0.2), (0.1, 0.2), (-0.1, -0.2)]
            .iter()
            .map(|(a, b)| vec![p[0] + a, p[1] + b])
            .collect();
        let st = parameter_stats(&layout, &fit, runs * n, (runs * n) as f64, &points).unwrap();
        let t = sysid::robust::t_quantile(0.95, 3.0).unwrap();
        for (prm, var) in st.params.iter().zip([0.03, 0.12]) {
            assert!(
                (prm.ci95 - t * f64::sqrt(var)).abs() < 1e-12,
                "{}: {} against {}",
                prm.name,
                prm.ci95,
                t * f64::sqrt(var)
            );
        }
        assert!(st.params[1].nuisance && !st.params[0].nuisance);
        // Without held-out points the sandwich's and the classical intervals stand: far
        // narrower.
        let alone = parameter_stats(&layout, &fit, runs * n, (runs * n) as f64, &[]).unwrap();
        for (q, var) in alone.params.iter().zip([0.03, 0.12]) {
            assert!(q.ci95 < 0.2 * t * f64::sqrt(var), "{q:?}");
        }
    }

    #[test]
    fn the_wald_test_uses_the_joint_covariance_and_the_smaller_statistic() {
        // Two parameters at (2, 2), each z = 2 alone; positively correlated (0.8) they test
        // jointly at W = dᵀC⁻¹d = 8 / 1.8 = 4.444, not the 8 of independent ones.
        let cov = DMatrix::from_row_slice(3, 3, &[1.0, 0.8, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0, 4.0]);
        let st = ParamStats {
            params: vec![param(2.0), param(2.0), param(5.0)],
            correlation: Vec::new(),
            covariance: cov.clone(),
            classical: cov * 0.25,
            clusters: 40,
        };
        let (w, p) = st.wald(&[0.0, 0.0, 0.0], &[0, 1]).unwrap();
        assert!((w - 8.0 / 1.8).abs() < 1e-12, "{w}");
        let expect = sysid::robust::wald_p_value(8.0 / 1.8, 2, 40).unwrap();
        assert!((p - expect).abs() < 1e-15);
        // One coordinate against a non-zero absent value: (5 − 1)² / 4.
        let (w, _) = st.wald(&[0.0, 0.0, 1.0], &[2]).unwrap();
        assert!((w - 4.0).abs() < 1e-12, "{w}");
        // A non-finite covariance entry leaves the classical one; none at all, no test.
        let mut nan = st.clone();
        nan.covariance[(0, 1)] = f64::NAN;
        let (w, _) = nan.wald(&[0.0; 3], &[0, 1]).unwrap();
        assert!((w - 4.0 * 8.0 / 1.8).abs() < 1e-9, "{w}");
        nan.classical[(0, 1)] = f64::NAN;
        assert!(nan.wald(&[0.0; 3], &[0, 1]).is_none());
        assert!(st.wald(&[0.0; 3], &[]).is_none());
    }
}
