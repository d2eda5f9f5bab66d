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
//!    The standard error of σ (from the scatter of ln p_k about the line) gives the
//!    interval σ ± 2 SE and the matching ζ interval; a σ whose interval contains 0 while
//!    |ζ| is beyond the neutral band is *undetermined* (the record cannot tell growth from
//!    decay).
//! 4. Otherwise the motion is monotonic: x = c + a e^{λ t} is fitted by variable projection
//!    (a grid then golden-section search over λ, c and a by linear least squares).
//!    λ > `neutral_rate_1_s` with the departure growing → Diverging, λ < −`neutral_rate_1_s`
//!    → Decaying, else Neutral.
//!
//! 5. A record must hold `min_cycles` cycles of the slowest oscillation it may contain: the
//!    DOF's own damped frequency and, when given, `lowest_mode_hz` (the structure's lowest
//!    natural frequency: a record shorter than a few of its periods cannot tell a slow
//!    oscillation from a departure). A shorter record gets the verdict *undetermined* and
//!    the reason ("record too short (3.8 cycles of the 1.87 Hz mode, needs 6)").
//!
//! The run's verdict is the worst determined growth over the non-quiet DOFs (Diverging >
//! Fluttering); otherwise undetermined if any non-quiet DOF is, else the worst of the rest
//! (Neutral > Decaying); a run with all DOFs quiet is Neutral.

use serde::{Deserialize, Serialize};

use crate::error::{AnalysisError, Result, finite, positive};

/// What the deck does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The record cannot support a verdict (too short for its slowest mode, or a growth
    /// rate not distinguishable from zero); the analysis says why.
    Undetermined,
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
    /// Cycles of the slowest oscillation (the DOF's own, or `lowest_mode_hz`) a record needs
    /// for a verdict.
    #[serde(default = "default_min_cycles")]
    pub min_cycles: f64,
    /// Lowest natural frequency the signal may carry, Hz (e.g. the structure's lowest mode);
    /// `None`: only the DOF's own oscillation sets the needed length.
    #[serde(default)]
    pub lowest_mode_hz: Option<f64>,
}

/// Default [`DofOptions::min_cycles`]: 6 cycles give 11 peak-to-peak amplitudes for the
/// envelope slope, and span more than the initial transient of a release.
pub const DEFAULT_MIN_CYCLES: f64 = 6.0;

fn default_min_cycles() -> f64 {
    DEFAULT_MIN_CYCLES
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
            min_cycles: DEFAULT_MIN_CYCLES,
            lowest_mode_hz: None,
        }
    }

    /// These options with the lowest natural frequency the signal may carry, Hz.
    pub fn with_lowest_mode_hz(mut self, f_hz: Option<f64>) -> Self {
        self.lowest_mode_hz = f_hz.filter(|f| f.is_finite() && *f > 0.0);
        self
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

impl ClassifyOptions {
    /// The defaults with the structure's lowest natural frequency (Hz) on every DOF.
    pub fn with_lowest_mode_hz(f_hz: Option<f64>) -> Self {
        let d = Self::default();
        Self {
            h: d.h.with_lowest_mode_hz(f_hz),
            alpha: d.alpha.with_lowest_mode_hz(f_hz),
            beta: d.beta.with_lowest_mode_hz(f_hz),
        }
    }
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
    /// Standard error of σ from the envelope fit, 1/s (oscillatory DOFs with ≥ 3 amplitudes).
    #[serde(default)]
    pub growth_rate_se_1_s: Option<f64>,
    /// ζ at σ ∓ 2 SE: the interval the record supports, (low, high).
    #[serde(default)]
    pub damping_ratio_interval: Option<(f64, f64)>,
    /// Standard error of the damped frequency, Hz (scatter of the extremum times).
    #[serde(default)]
    pub frequency_se_hz: Option<f64>,
    /// Why the verdict is [`Verdict::Undetermined`].
    #[serde(default)]
    pub undetermined: Option<String>,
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
    /// The run's verdict (module documentation).
    pub verdict: Verdict,
    /// Why the verdict is [`Verdict::Undetermined`] (the first undetermined DOF's reason).
    #[serde(default)]
    pub undetermined: Option<String>,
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
    let moving: Vec<(&str, &DofAnalysis)> = [("heave", &h), ("pitch", &alpha), ("roll", &beta)]
        .into_iter()
        .filter(|(_, d)| !d.quiet)
        .collect();
    let worst = moving.iter().map(|(_, d)| d.verdict).max();
    let open = moving
        .iter()
        .find(|(_, d)| d.verdict == Verdict::Undetermined);
    let (verdict, undetermined) = match (worst, open) {
        (Some(v), _) if v >= Verdict::Fluttering => (v, None),
        (_, Some((name, d))) => {
            let why = d.undetermined.as_deref().unwrap_or("undetermined");
            // The record's length is the run's; a growth rate is one DOF's.
            let why = if why.starts_with("record too short") {
                why.to_string()
            } else {
                format!("{name} {why}")
            };
            (Verdict::Undetermined, Some(why))
        }
        (Some(v), None) => (v, None),
        (None, None) => (Verdict::Neutral, None),
    };
    Ok(RunClassification {
        h,
        alpha,
        beta,
        verdict,
        undetermined,
    })
}

/// Least-squares slope of y against x and its standard error (`None` with fewer than 3
/// points).
fn line_fit_se(x: &[f64], y: &[f64]) -> (f64, Option<f64>) {
    let (slope, icpt) = line_fit(x, y);
    let n = x.len();
    if n < 3 {
        return (slope, None);
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let rss: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| {
            let r = b - (icpt + slope * a);
            r * r
        })
        .sum();
    (slope, Some((rss / (n - 2) as f64 / sxx).sqrt()))
}

/// ζ = −σ / √(σ² + ω_d²).
fn zeta_of(sigma: f64, wd: f64) -> f64 {
    -sigma / (sigma * sigma + wd * wd).sqrt()
}

/// "record too short (…)" when `duration_s` holds fewer than `min_cycles` periods of `f_hz`.
fn too_short(duration_s: f64, f_hz: f64, min_cycles: f64, what: &str) -> Option<String> {
    let cycles = duration_s * f_hz;
    (cycles < min_cycles).then(|| {
        format!(
            "record too short ({cycles:.1} cycles of the {f_hz:.2} Hz {what}, needs {min_cycles:.0})"
        )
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

/// The input checks of [`analyze_dof`]: a positive step, at least 3 finite samples, a
/// non-negative noise floor.
fn check_input(x: &[f64], dt_s: f64, opts: &DofOptions) -> Result<()> {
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
    Ok(())
}

/// An oscillation's growth rate, frequency and damping ratio with their standard errors,
/// from its half-wave extrema `ext` (time s, value), and its verdict over a record of
/// `duration_s`.
fn classify_oscillation(
    out: &mut DofAnalysis,
    ext: &[(f64, f64)],
    duration_s: f64,
    opts: &DofOptions,
) {
    let (mut tm, mut lp) = (Vec::new(), Vec::new());
    for w in ext.windows(2) {
        let p = (w[0].1 - w[1].1).abs();
        if p > 0.0 {
            tm.push(0.5 * (w[0].0 + w[1].0));
            lp.push(p.ln());
        }
    }
    let (sigma, sigma_se) = line_fit_se(&tm, &lp);
    let idx: Vec<f64> = (0..ext.len()).map(|k| k as f64).collect();
    let times: Vec<f64> = ext.iter().map(|e| e.0).collect();
    let (half_period, half_period_se) = line_fit_se(&idx, &times);
    let f = 1.0 / (2.0 * half_period);
    let wd = std::f64::consts::TAU * f;
    let zeta = zeta_of(sigma, wd);
    out.oscillatory = true;
    out.growth_rate_1_s = Some(sigma);
    out.frequency_hz = Some(f);
    out.damping_ratio = Some(zeta);
    out.growth_rate_se_1_s = sigma_se;
    out.frequency_se_hz = half_period_se.map(|se| f * se / half_period);
    out.damping_ratio_interval = sigma_se.map(|se| {
        let (a, b) = (zeta_of(sigma + 2.0 * se, wd), zeta_of(sigma - 2.0 * se, wd));
        (a.min(b), a.max(b))
    });
    let f_slowest = opts.lowest_mode_hz.map_or(f, |l| l.min(f));
    let what = if opts.lowest_mode_hz.is_some_and(|l| l < f) {
        "lowest mode"
    } else {
        "oscillation"
    };
    out.undetermined = too_short(duration_s, f_slowest, opts.min_cycles, what);
    out.verdict = if out.undetermined.is_some() {
        Verdict::Undetermined
    } else if zeta.abs() <= opts.neutral_damping_ratio {
        Verdict::Neutral
    } else if let Some(se) = sigma_se.filter(|se| sigma.abs() <= 2.0 * se) {
        out.undetermined = Some(format!(
            "growth rate {sigma:.3} ± {:.3} 1/s (2 standard errors) does not exclude 0",
            2.0 * se
        ));
        Verdict::Undetermined
    } else if sigma < 0.0 {
        Verdict::Decaying
    } else {
        Verdict::Fluttering
    };
}

/// Classifies one DOF sampled every `dt_s` (see the module documentation).
pub fn analyze_dof(x: &[f64], dt_s: f64, opts: &DofOptions) -> Result<DofAnalysis> {
    check_input(x, dt_s, opts)?;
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
        growth_rate_se_1_s: None,
        damping_ratio_interval: None,
        frequency_se_hz: None,
        undetermined: None,
        verdict: Verdict::Neutral,
    };
    let duration_s = (x.len() - 1) as f64 * dt_s;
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
        classify_oscillation(&mut out, &ext, duration_s, opts);
        return Ok(out);
    }
    // A monotonic motion in a record shorter than one period of the lowest mode may be the
    // start of a slow oscillation; one that stays monotonic over a whole period is not an
    // oscillation of that mode (a static divergence cut by the safety switch).
    if let Some(reason) = opts
        .lowest_mode_hz
        .and_then(|l| too_short(duration_s, l, opts.min_cycles.min(1.0), "lowest mode"))
    {
        out.undetermined = Some(reason);
        out.verdict = Verdict::Undetermined;
        let (lambda, _) = fit_exponential(x, dt_s);
        out.growth_rate_1_s = Some(lambda);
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
