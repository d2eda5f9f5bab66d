//! Run classification from the deck's time series: peak amplitudes, growth rate of the
//! oscillation envelope, dominant frequency, damping ratio and a verdict.
//!
//! Per degree of freedom x[k] sampled every dt:
//!
//! 1. Baseline b = median of the second half; y = x − b. A DOF whose |y| never exceeds
//!    `noise_floor` is *quiet*.
//! 2. Half-waves are found with a Schmitt trigger on y (hysteresis ε = max(noise floor,
//!    `hysteresis_fraction` · max|y|)); each complete half-wave contributes its extremum,
//!    refined by a parabola through the three samples around it. The incomplete half-waves
//!    at both ends are dropped.
//! 3. With at least `min_extrema` extrema the DOF oscillates: the peak-to-peak amplitudes
//!    p_k = |x_k − x_{k+1}| of successive extrema (independent of the baseline) grow as
//!    e^{σ t}, so σ is the least-squares slope of ln p_k against the mid-times; the half
//!    period is the least-squares slope of the extremum times against their index, giving
//!    the damped frequency f_d; ζ = −σ / √(σ² + ω_d²) (the seed's Fig 14.5 pitch damping).
//!    Verdict: |ζ| ≤ `neutral_damping_ratio` → Neutral, σ < 0 → Decaying, else Fluttering.
//! 4. Otherwise the motion is monotonic: x = c + a e^{λ t} is fitted by variable projection
//!    (a grid then golden-section search over λ, c and a by linear least squares).
//!    λ > `neutral_rate_1_s` with the departure growing → Diverging, λ < −`neutral_rate_1_s`
//!    → Decaying, else Neutral.
//!
//! The run's verdict is the worst over the non-quiet DOFs (Diverging > Fluttering > Neutral
//! > Decaying); a run with all DOFs quiet is Neutral.

use serde::{Deserialize, Serialize};

use crate::error::{AnalysisError, Result, finite, positive};

/// What the deck does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Oscillation or departure dies out.
    Decaying,
    /// Constant amplitude (within tolerance), or no motion at all.
    Neutral,
    /// Growing oscillation.
    Fluttering,
    /// Growing monotonic (non-oscillatory) departure.
    Diverging,
}

/// Tuning of the classification of one DOF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DofOptions {
    /// Amplitude below which the DOF counts as at rest, in the signal's unit.
    pub noise_floor: f64,
    /// Schmitt-trigger hysteresis as a fraction of the largest excursion.
    pub hysteresis_fraction: f64,
    /// Extrema needed to call the motion oscillatory.
    pub min_extrema: usize,
    /// |ζ| up to which an oscillation counts as neutral.
    pub neutral_damping_ratio: f64,
    /// |λ| up to which a monotonic motion counts as neutral, 1/s.
    pub neutral_rate_1_s: f64,
}

impl DofOptions {
    /// Defaults with the given noise floor (in the signal's unit).
    pub fn with_noise_floor(noise_floor: f64) -> Self {
        Self {
            noise_floor,
            hysteresis_fraction: 0.02,
            min_extrema: 4,
            neutral_damping_ratio: 5e-4,
            neutral_rate_1_s: 1e-3,
        }
    }
}

/// Options of [`classify_run`]: one per DOF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassifyOptions {
    /// Heave (signal in m).
    pub h: DofOptions,
    /// Pitch (signal in rad).
    pub alpha: DofOptions,
    /// Roll (signal in rad).
    pub beta: DofOptions,
}

impl Default for ClassifyOptions {
    /// Noise floors of a quarter of the lasers' 0.1 mm step: 25 µm in heave, and
    /// 25 µm over the laser spans for pitch (d = 0.82 m) and roll (l = 2.245 m).
    fn default() -> Self {
        Self {
            h: DofOptions::with_noise_floor(25e-6),
            alpha: DofOptions::with_noise_floor(25e-6 / 0.82),
            beta: DofOptions::with_noise_floor(25e-6 / 2.245),
        }
    }
}

/// Result for one DOF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DofAnalysis {
    /// Largest |x| in the series (unit of the signal).
    pub peak_abs: f64,
    /// Largest |x − baseline|.
    pub peak_excursion: f64,
    /// Baseline (median of the second half).
    pub baseline: f64,
    /// Whether the DOF stayed within its noise floor.
    pub quiet: bool,
    /// Extrema found (complete half-waves).
    pub extrema: usize,
    /// Whether the motion was classified as oscillatory.
    pub oscillatory: bool,
    /// Envelope growth rate σ (oscillatory) or exponent λ (monotonic), 1/s.
    pub growth_rate_1_s: Option<f64>,
    /// Damped frequency of the oscillation, Hz.
    pub frequency_hz: Option<f64>,
    /// Damping ratio ζ = −σ / √(σ² + ω_d²) of the oscillation.
    pub damping_ratio: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
}

/// Result for a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunClassification {
    /// Heave.
    pub h: DofAnalysis,
    /// Pitch.
    pub alpha: DofAnalysis,
    /// Roll.
    pub beta: DofAnalysis,
    /// Worst verdict over the non-quiet DOFs.
    pub verdict: Verdict,
}

/// Classifies the heave, pitch and roll series of a run (same sampling, every `dt_s`).
pub fn classify_run(
    h_m: &[f64],
    alpha_rad: &[f64],
    beta_rad: &[f64],
    dt_s: f64,
    opts: &ClassifyOptions,
) -> Result<RunClassification> {
    let h = analyze_dof(h_m, dt_s, &opts.h)?;
    let alpha = analyze_dof(alpha_rad, dt_s, &opts.alpha)?;
    let beta = analyze_dof(beta_rad, dt_s, &opts.beta)?;
    let verdict = [&h, &alpha, &beta]
        .iter()
        .filter(|d| !d.quiet)
        .map(|d| d.verdict)
        .max()
        .unwrap_or(Verdict::Neutral);
    Ok(RunClassification {
        h,
        alpha,
        beta,
        verdict,
    })
}

/// Least-squares slope and intercept of y against x.
fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
    }
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

/// Extrema (time s, value of x) of the complete half-waves of `x − baseline`.
pub fn half_wave_extrema(x: &[f64], dt_s: f64, baseline: f64, eps: f64) -> Vec<(f64, f64)> {
    let y: Vec<f64> = x.iter().map(|v| v - baseline).collect();
    let mut out = Vec::new();
    // State: sign of the current half-wave, and the index where it started.
    let mut state = 0i8;
    let mut seg_start = 0usize;
    let mut first = true;
    for (i, &v) in y.iter().enumerate() {
        let s = if v > eps {
            1
        } else if v < -eps {
            -1
        } else {
            0
        };
        if s == 0 || s == state {
            continue;
        }
        if state != 0 {
            // The half-wave [seg_start, i) of sign `state` is complete.
            if !first {
                out.push(refine_extremum(&y, seg_start, i, state, dt_s, baseline));
            }
            first = false;
        }
        state = s;
        seg_start = i;
    }
    out
}

fn refine_extremum(y: &[f64], a: usize, b: usize, sign: i8, dt: f64, baseline: f64) -> (f64, f64) {
    let sgn = f64::from(sign);
    let mut k = a;
    for i in a..b {
        if sgn * y[i] > sgn * y[k] {
            k = i;
        }
    }
    let (mut t, mut v) = (k as f64, y[k]);
    if k > 0 && k + 1 < y.len() {
        let (ym, y0, yp) = (y[k - 1], y[k], y[k + 1]);
        let den = ym - 2.0 * y0 + yp;
        if den != 0.0 {
            let d = 0.5 * (ym - yp) / den;
            if d.abs() <= 1.0 {
                t += d;
                v = y0 - 0.25 * (ym - yp) * d;
            }
        }
    }
    (t * dt, v + baseline)
}

/// Classifies one DOF sampled every `dt_s` (see the module documentation).
pub fn analyze_dof(x: &[f64], dt_s: f64, opts: &DofOptions) -> Result<DofAnalysis> {
    positive("dt_s", dt_s)?;
    if x.len() < 3 {
        return Err(AnalysisError::Empty(
            "a series of fewer than 3 samples".into(),
        ));
    }
    finite("series", x)?;
    if opts.noise_floor.is_nan() || opts.noise_floor < 0.0 {
        return Err(AnalysisError::InvalidParameter {
            name: "noise_floor",
            value: opts.noise_floor,
            why: "must be non-negative",
        });
    }
    let peak_abs = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let baseline = crate::sysid::median(x[x.len() / 2..].to_vec()).unwrap_or(f64::NAN);
    let peak_excursion = x.iter().fold(0.0f64, |m, v| m.max((v - baseline).abs()));
    let mut out = DofAnalysis {
        peak_abs,
        peak_excursion,
        baseline,
        quiet: false,
        extrema: 0,
        oscillatory: false,
        growth_rate_1_s: None,
        frequency_hz: None,
        damping_ratio: None,
        verdict: Verdict::Neutral,
    };
    let departure = x.iter().fold(0.0f64, |m, v| m.max((v - x[0]).abs()));
    if peak_excursion <= opts.noise_floor && departure <= opts.noise_floor {
        out.quiet = true;
        return Ok(out);
    }
    let eps = opts
        .noise_floor
        .max(opts.hysteresis_fraction * peak_excursion);
    let ext = half_wave_extrema(x, dt_s, baseline, eps);
    out.extrema = ext.len();
    if ext.len() >= opts.min_extrema.max(3) {
        let (mut tm, mut lp) = (Vec::new(), Vec::new());
        for w in ext.windows(2) {
            let p = (w[0].1 - w[1].1).abs();
            if p > 0.0 {
                tm.push(0.5 * (w[0].0 + w[1].0));
                lp.push(p.ln());
            }
        }
        let (sigma, _) = line_fit(&tm, &lp);
        let idx: Vec<f64> = (0..ext.len()).map(|k| k as f64).collect();
        let times: Vec<f64> = ext.iter().map(|e| e.0).collect();
        let (half_period, _) = line_fit(&idx, &times);
        let f = 1.0 / (2.0 * half_period);
        let wd = std::f64::consts::TAU * f;
        let zeta = -sigma / (sigma * sigma + wd * wd).sqrt();
        out.oscillatory = true;
        out.growth_rate_1_s = Some(sigma);
        out.frequency_hz = Some(f);
        out.damping_ratio = Some(zeta);
        out.verdict = if zeta.abs() <= opts.neutral_damping_ratio {
            Verdict::Neutral
        } else if sigma < 0.0 {
            Verdict::Decaying
        } else {
            Verdict::Fluttering
        };
        return Ok(out);
    }
    let (lambda, c) = fit_exponential(x, dt_s);
    out.growth_rate_1_s = Some(lambda);
    let growing = (x[x.len() - 1] - c).abs() > (x[0] - c).abs();
    out.verdict = if lambda > opts.neutral_rate_1_s && growing {
        Verdict::Diverging
    } else if lambda < -opts.neutral_rate_1_s {
        Verdict::Decaying
    } else {
        Verdict::Neutral
    };
    Ok(out)
}

/// Residual and offset of the best x ≈ c + a e^{λ t} for a fixed λ (linear least squares).
fn exp_residual(x: &[f64], dt: f64, lambda: f64) -> (f64, f64) {
    // Basis: 1 and e^{λ (t − t_end)} (scaled to stay finite for λ > 0).
    let n = x.len();
    let t_end = (n - 1) as f64 * dt;
    let e: Vec<f64> = (0..n)
        .map(|k| (lambda * (k as f64 * dt - t_end)).exp())
        .collect();
    let (mut s1, mut se, mut see, mut sx, mut sex) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (ek, xk) in e.iter().zip(x) {
        s1 += 1.0;
        se += ek;
        see += ek * ek;
        sx += xk;
        sex += ek * xk;
    }
    let det = s1 * see - se * se;
    if det.abs() < 1e-300 {
        return (f64::INFINITY, sx / s1);
    }
    let c = (see * sx - se * sex) / det;
    let a = (s1 * sex - se * sx) / det;
    let r: f64 = e
        .iter()
        .zip(x)
        .map(|(ek, xk)| {
            let d = xk - c - a * ek;
            d * d
        })
        .sum();
    (r, c)
}

/// Best λ (1/s) and offset c of x ≈ c + a e^{λ t}, by a grid over λ then golden section.
fn fit_exponential(x: &[f64], dt: f64) -> (f64, f64) {
    let duration = (x.len() - 1) as f64 * dt;
    // Rates up to 30 e-foldings over the series either way.
    let lim = 30.0 / duration;
    let grid = 601;
    let lam = |i: usize| -lim + 2.0 * lim * i as f64 / (grid - 1) as f64;
    let mut best = (f64::INFINITY, 0usize);
    for i in 0..grid {
        let (r, _) = exp_residual(x, dt, lam(i));
        if r < best.0 {
            best = (r, i);
        }
    }
    let (mut lo, mut hi) = (
        lam(best.1.saturating_sub(1)),
        lam((best.1 + 1).min(grid - 1)),
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let m1 = hi - g * (hi - lo);
        let m2 = lo + g * (hi - lo);
        if exp_residual(x, dt, m1).0 < exp_residual(x, dt, m2).0 {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let l = 0.5 * (lo + hi);
    (l, exp_residual(x, dt, l).1)
}
