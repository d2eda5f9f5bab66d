//! `flutterlab diagnose` and `flutterlab fit`: which physical effect of the library
//! (`plant::effects`, `docs/effects.md`) is the model missing, if any?
//!
//! The residual is the whole campaign's: every run replayed under the model plus candidate
//! effects, through the same sensor and processing path as `compare`, minus the data, each
//! channel divided by its noise RMS estimated from the data ([`evaluate`]). A model that
//! reaches the noise ceiling leaves RSS/N ≈ 1.
//!
//! 1. **Baseline.** When every run and every channel is within [`DiagnoseOptions::noise_tolerance`]
//!    of its noise RMS, the verdict is "nothing is missing" and no term is added.
//! 2. **Screening** (all candidates): the finite-difference sensitivity J of the residual to
//!    each candidate's parameters at their "absent" values, and the Gauss–Newton predicted
//!    drop of the RSS rᵀJ(JᵀJ)⁻¹Jᵀr with the step kept within the bounds
//!    ([`fit::predicted_drop`]), as a fraction of the excess RSS − N over the noise.
//! 3. **Refit** of the top candidates ([`DiagnoseOptions::top`]): bounded Levenberg–Marquardt
//!    over all runs ([`fit::levenberg_marquardt`]), scored by the held-out error (leave one
//!    wind speed out, or one control case when the campaign has one wind speed: each group is
//!    refitted by the same multi-start procedure without it and then predicted),
//!    ΔBIC = n_eff ln(RSS₁/RSS₀) + k ln n_eff with the effective sample size n_eff of the
//!    post-fit residual (200 Hz
//!    residuals are not independent), the parameters with 95 % intervals (covariance inflated
//!    by N/n_eff) and correlations, flags for parameters the data do not determine and for
//!    candidates that explain the same residual (confounded: |corr| of their fitted model
//!    changes > 0.95).
//! 4. **Verdict.** The best refit by held-out error is accepted when the held-out error falls,
//!    ΔBIC < [`DiagnoseOptions::delta_bic_threshold`] and the held-out residual of every run
//!    and channel comes within the noise tolerance; otherwise "unexplained: no candidate
//!    accounts for the residual", with what was tried.
//!
//! The [`Diagnosis::ladder`] is the picture of the error falling: one [`ModelScore`] per
//! model, baseline first ([`ladder`] writes it as JSON, HTML and a Rerun overlay).

pub mod evaluate;
pub mod fit;
pub mod ladder;
pub mod modes;

use std::path::{Path, PathBuf};
use std::time::Instant;

use analysis::sysid;
use anyhow::{Context, Result, anyhow, bail};
use measurements::{ProcessOptions, ReadOptions};
use plant::effects::Effect;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::compare::CHANNELS;
use evaluate::{Evaluator, rss};
use fit::{FittedParam, Layout, LmOptions, LmOutcome};

/// The verdict text when the baseline reaches the noise ceiling.
pub const NOTHING_MISSING: &str = "nothing is missing";
/// The verdict text when no candidate accounts for the residual.
pub const UNEXPLAINED: &str = "unexplained: no candidate accounts for the residual";

/// Options of [`diagnose`].
#[derive(Debug, Clone)]
pub struct DiagnoseOptions {
    /// Candidate effects at their "absent" values (default: [`default_candidates`]).
    pub candidates: Vec<Effect>,
    /// Candidates refitted after the screening.
    pub top: usize,
    /// Finite-difference step of the screening, fraction of each bound range.
    pub screening_step: f64,
    /// The refits.
    pub lm: LmOptions,
    /// A run or channel is at the noise ceiling when its residual RMS is at most
    /// (1 + this) × its noise RMS (0.10: 10 %).
    pub noise_tolerance: f64,
    /// A candidate must lower the BIC by more than this (ΔBIC below −10: very strong).
    pub delta_bic_threshold: f64,
    /// |correlation| above which two candidates' fits, or two parameters, are confounded.
    pub confounding: f64,
    /// Significance of the Ljung–Box whiteness test.
    pub ljung_box_alpha: f64,
    /// Reader options.
    pub read: ReadOptions,
    /// Processing (the rig's).
    pub process: ProcessOptions,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            candidates: default_candidates(),
            top: 3,
            screening_step: 1e-2,
            lm: LmOptions::default(),
            noise_tolerance: 0.10,
            delta_bic_threshold: -10.0,
            confounding: 0.95,
            ljung_box_alpha: 0.01,
            read: ReadOptions::default(),
            process: ProcessOptions::default(),
        }
    }
}

/// The library's effects a fitter can adjust continuously: every entry of
/// [`plant::effects::library`] except the control delay (whole ticks, no derivative) and the
/// turbulence level (a random input: its replay is not the measured realization).
pub fn default_candidates() -> Vec<Effect> {
    plant::effects::library()
        .into_iter()
        .filter(|e| !matches!(e, Effect::ControlDelay { .. } | Effect::Turbulence { .. }))
        .collect()
}

/// The library effect called `name` (snake_case, [`Effect::name`]) at its absent value.
pub fn library_effect(name: &str) -> Result<Effect> {
    plant::effects::library()
        .into_iter()
        .find(|e| e.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = plant::effects::library().iter().map(|e| e.name()).collect();
            anyhow!(
                "no effect `{name}` in the library (known: {})",
                names.join(", ")
            )
        })
}

/// One channel of one run under a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelScore {
    /// Channel name ([`CHANNELS`]).
    pub name: String,
    /// Noise RMS estimated from the data (m or rad).
    pub noise_rms: f64,
    /// Residual RMS of the fit to all runs (m or rad).
    pub train_rms: f64,
    /// Residual RMS of the held-out prediction (m or rad).
    pub heldout_rms: f64,
    /// Fit % of the fit to all runs.
    pub train_fit_pct: f64,
    /// Fit % of the held-out prediction.
    pub heldout_fit_pct: f64,
    /// The noise ceiling of the fit %.
    pub ceiling_pct: f64,
    /// Ljung–Box keeps whiteness of the train residual.
    pub white: bool,
}

/// One run under a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunScore {
    /// Run id.
    pub id: String,
    /// Index into [`ModelScore::operating_points`].
    pub operating_point: usize,
    /// RMS of the normalized train residual over the run's channels (1: the noise).
    pub train_ratio: f64,
    /// The same of the held-out residual.
    pub heldout_ratio: f64,
    /// Used channels (signal above the noise).
    pub channels: Vec<ChannelScore>,
}

/// One (control case, wind speed) under a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingScore {
    /// `case @ wind m/s`.
    pub label: String,
    /// Control case label.
    pub control: String,
    /// Wind speed, m/s.
    pub wind_mps: f64,
    /// Pooled RMS of the normalized train residual (1: the noise).
    pub train_ratio: f64,
    /// The same, held out.
    pub heldout_ratio: f64,
    /// Mean train fit % of each channel over the point's runs: (channel, %).
    pub train_fit_pct: Vec<(String, f64)>,
    /// Mean held-out fit % of each channel.
    pub heldout_fit_pct: Vec<(String, f64)>,
    /// The deck's modes, data against the model's held-out prediction ([`modes`]).
    pub modes: Vec<modes::ModalError>,
}

/// A model of the ladder: its effects, fitted parameters and scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelScore {
    /// `baseline` or `+ wake_shadowing`, ….
    pub label: String,
    /// The added effects with their fitted values.
    pub effects: Vec<Effect>,
    /// Their parameters.
    pub parameters: Vec<FittedParam>,
    /// Correlation matrix of the parameters.
    pub correlation: Vec<Vec<f64>>,
    /// Pairs of parameters correlated above the confounding threshold: (a, b, corr).
    pub correlated_parameters: Vec<(String, String, f64)>,
    /// Σ r² of the fit to all runs (normalized residual).
    pub rss_train: f64,
    /// Σ r² of the held-out predictions.
    pub rss_heldout: f64,
    /// Residual samples N.
    pub n: usize,
    /// Effective independent samples of the train residual.
    pub n_eff: f64,
    /// ΔBIC against the baseline (0 for the baseline).
    pub delta_bic: f64,
    /// √(RSS/N) of the train residual (1: the noise ceiling).
    pub train_ratio: f64,
    /// √(RSS/N) held out.
    pub heldout_ratio: f64,
    /// Fraction of (run, channel) residuals that pass Ljung–Box.
    pub white_fraction: f64,
    /// Every run and channel within the noise tolerance, held out.
    pub within_noise: bool,
    /// The worst held-out run or channel: (what, ratio to the noise).
    pub worst: (String, f64),
    /// Per run.
    pub runs: Vec<RunScore>,
    /// Per operating point.
    pub operating_points: Vec<OperatingScore>,
    /// Largest |frequency error| of a deck mode over the operating points, % (null: no mode
    /// identified).
    pub max_freq_error_pct: Option<f64>,
    /// Largest |damping-ratio error| of a deck mode over the operating points.
    pub max_damping_error: Option<f64>,
    /// LM iterations (0 for the baseline).
    pub iterations: usize,
}

/// A candidate's screening result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Screening {
    /// Effect name.
    pub effect: String,
    /// Its physical meaning.
    pub meaning: String,
    /// Its parameters.
    pub parameters: Vec<String>,
    /// Gauss–Newton predicted drop of the RSS.
    pub predicted_drop: f64,
    /// The drop as a fraction of the excess over the noise, RSS₀ − N (may exceed 1 for a
    /// linearization far from the optimum).
    pub explained_fraction: f64,
    /// ‖J_j‖ of each parameter at the absent values (0: no first-order effect).
    pub sensitivity: Vec<f64>,
    /// The predicted parameter values.
    pub predicted: Vec<f64>,
}

/// Two candidates explaining the same residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confounding {
    /// First effect.
    pub a: String,
    /// Second effect.
    pub b: String,
    /// Correlation of their fitted model changes.
    pub correlation: f64,
}

/// What was decided.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Verdict {
    /// The baseline reaches the noise ceiling.
    NothingMissing,
    /// This effect accounts for the residual.
    Found {
        /// Effect name.
        effect: String,
    },
    /// No candidate does.
    Unexplained,
}

/// Everything `diagnose` found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// Campaign name.
    pub campaign: String,
    /// Manifest, as given.
    pub manifest: String,
    /// Runs.
    pub n_runs: usize,
    /// Held-out groups (wind speeds or control cases).
    pub groups: Vec<String>,
    /// What a group is: `wind speed` or `control case`; `none` with a single group (held-out
    /// scores are then the train scores).
    pub held_out_by: String,
    /// Every candidate, by predicted drop (largest first).
    pub screening: Vec<Screening>,
    /// The refitted candidates, by held-out RSS (smallest first).
    pub refits: Vec<ModelScore>,
    /// Candidate pairs whose fits explain the same residual.
    pub confounded: Vec<Confounding>,
    /// The decision.
    pub verdict: Verdict,
    /// The decision as a sentence.
    pub verdict_text: String,
    /// Why (the numbers behind the verdict).
    pub reasons: Vec<String>,
    /// Baseline, then the refits in the order of `refits`.
    pub ladder: Vec<ModelScore>,
    /// Simulated runs.
    pub simulations: usize,
    /// Wall time, s.
    pub elapsed_s: f64,
}

/// The held-out residual of every run: each group refitted without the group by the same
/// procedure as the fit to all runs (multi-start from `start`, the absent values), then
/// predicted. With
/// one group, the residual at `p` itself. Returns the residuals in run order and the
/// simulations used.
fn held_out(
    ev: &Evaluator,
    layout: &Layout,
    p: &[f64],
    start: &[f64],
    opts: &LmOptions,
) -> Result<(Vec<Vec<f64>>, usize)> {
    if layout.is_empty() || ev.groups.len() < 2 {
        let all = ev.all_runs();
        return Ok((ev.residuals(&all, &layout.effects(p)?)?, all.len()));
    }
    let parts: Vec<(Vec<usize>, Vec<Vec<f64>>, usize)> = (0..ev.groups.len())
        .into_par_iter()
        .map(|g| -> Result<_> {
            let (train, test) = ev.split(g);
            let (f, _) = fit::multi_start(ev, &train, layout, start, opts)?;
            let r = ev.residuals(&test, &layout.effects(&f.p)?)?;
            Ok((test.clone(), r, f.simulations + test.len()))
        })
        .collect::<Result<_>>()?;
    let mut out = vec![Vec::new(); ev.runs.len()];
    let mut sims = 0;
    for (test, r, s) in parts {
        sims += s;
        for (i, v) in test.into_iter().zip(r) {
            out[i] = v;
        }
    }
    Ok((out, sims))
}

fn mean_sq(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64
}

/// Scores a model from its train and held-out residuals (every run, run order).
#[allow(clippy::too_many_arguments)]
fn score(
    ev: &Evaluator,
    label: String,
    layout: &Layout,
    train: &LmOutcome,
    heldout: &[Vec<f64>],
    rss_base: f64,
    opts: &DiagnoseOptions,
) -> Result<ModelScore> {
    let all = ev.all_runs();
    let n = ev.len();
    let n_eff = fit::effective_samples(ev, &all, &train.residual)?;
    let (parameters, correlation) = fit::parameter_stats(layout, train, n, n_eff);
    let mut correlated_parameters = Vec::new();
    for i in 0..parameters.len() {
        for j in i + 1..parameters.len() {
            if correlation[i][j].abs() > opts.confounding {
                correlated_parameters.push((
                    parameters[i].name.clone(),
                    parameters[j].name.clone(),
                    correlation[i][j],
                ));
            }
        }
    }
    let k = layout.len();
    let delta_bic = if k == 0 {
        0.0
    } else {
        fit::delta_bic(train.rss, rss_base, n_eff, k)?
    };
    // Operating points, sorted as in `compare`: by case label then wind speed.
    let mut keys: Vec<(String, f64)> = ev
        .runs
        .iter()
        .map(|r| (r.control.clone(), r.wind_mps))
        .collect();
    keys.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    keys.dedup();
    let mut runs = Vec::new();
    let mut white = (0usize, 0usize);
    let mut worst = (String::new(), 0.0f64);
    let mut per_channel = vec![(0.0, 0usize); CHANNELS.len()];
    for (i, r) in ev.runs.iter().enumerate() {
        let (tr, ho) = (&train.residual[i], &heldout[i]);
        let mut channels = Vec::new();
        for (c, &k) in r.channels.iter().enumerate() {
            let (a, b) = (&tr[c * r.n..(c + 1) * r.n], &ho[c * r.n..(c + 1) * r.n]);
            let s = r.noise_rms[c];
            let (rt, rh) = (mean_sq(a).sqrt() * s, mean_sq(b).sqrt() * s);
            let dev = r.deviation_norm[c];
            let sq = (r.n as f64).sqrt();
            let lb = sysid::residual::ljung_box(a, sysid::residual::default_lags(r.n), 0)
                .map_err(|e| anyhow!("run `{}` {}: {e}", r.id, CHANNELS[k]))?;
            let is_white = lb.is_white(opts.ljung_box_alpha);
            white.0 += usize::from(is_white);
            white.1 += 1;
            per_channel[k].0 += b.iter().map(|v| v * v).sum::<f64>();
            per_channel[k].1 += r.n;
            channels.push(ChannelScore {
                name: CHANNELS[k].to_string(),
                noise_rms: s,
                train_rms: rt,
                heldout_rms: rh,
                train_fit_pct: 100.0 * (1.0 - rt * sq / dev),
                heldout_fit_pct: 100.0 * (1.0 - rh * sq / dev),
                ceiling_pct: 100.0 * (1.0 - s * sq / dev),
                white: is_white,
            });
        }
        let hr = mean_sq(ho).sqrt();
        if hr > worst.1 {
            worst = (format!("run {}", r.id), hr);
        }
        runs.push(RunScore {
            id: r.id.clone(),
            operating_point: keys
                .iter()
                .position(|k| k.0 == r.control && k.1 == r.wind_mps)
                .unwrap_or(0),
            train_ratio: mean_sq(tr).sqrt(),
            heldout_ratio: hr,
            channels,
        });
    }
    for (k, (s, m)) in per_channel.iter().enumerate() {
        if *m > 0 {
            let v = (s / *m as f64).sqrt();
            if v > worst.1 {
                worst = (format!("channel {}", CHANNELS[k]), v);
            }
        }
    }
    let pairs: Vec<_> = ev
        .runs
        .par_iter()
        .zip(heldout)
        .map(|(r, ho)| modes::run_pairs(r, ho))
        .collect();
    let operating_points: Vec<OperatingScore> = keys
        .iter()
        .enumerate()
        .map(|(o, (control, wind))| {
            let members: Vec<usize> = (0..runs.len())
                .filter(|&i| runs[i].operating_point == o)
                .collect();
            let modes = modes::operating_point(
                &members
                    .iter()
                    .map(|&i| pairs[i].clone())
                    .collect::<Vec<_>>(),
            );
            let pooled = |res: &[Vec<f64>]| {
                let (s, m) = members.iter().fold((0.0, 0usize), |acc, &i| {
                    let v = &res[i];
                    (
                        acc.0 + v.iter().map(|x| x * x).sum::<f64>(),
                        acc.1 + v.len(),
                    )
                });
                (s / m.max(1) as f64).sqrt()
            };
            let fits = |f: &dyn Fn(&ChannelScore) -> f64| {
                CHANNELS
                    .iter()
                    .filter_map(|name| {
                        let v: Vec<f64> = members
                            .iter()
                            .flat_map(|&i| runs[i].channels.iter())
                            .filter(|c| c.name == *name)
                            .map(f)
                            .collect();
                        (!v.is_empty())
                            .then(|| (name.to_string(), v.iter().sum::<f64>() / v.len() as f64))
                    })
                    .collect()
            };
            OperatingScore {
                label: format!("{control} @ {wind:.1} m/s"),
                control: control.clone(),
                wind_mps: *wind,
                train_ratio: pooled(&train.residual),
                heldout_ratio: pooled(heldout),
                train_fit_pct: fits(&|c| c.train_fit_pct),
                heldout_fit_pct: fits(&|c| c.heldout_fit_pct),
                modes,
            }
        })
        .collect();
    let modal_max = |f: &dyn Fn(&modes::ModalError) -> f64| {
        operating_points
            .iter()
            .flat_map(|o| o.modes.iter())
            .map(|m| f(m).abs())
            .filter(|v| v.is_finite())
            .reduce(f64::max)
    };
    let max_freq_error_pct = modal_max(&|m| m.freq_error_pct);
    let max_damping_error = modal_max(&|m| m.damping_error);
    let rss_heldout = rss(heldout);
    Ok(ModelScore {
        label,
        effects: layout.effects(&train.p)?,
        parameters,
        correlation,
        correlated_parameters,
        rss_train: train.rss,
        rss_heldout,
        n,
        n_eff,
        delta_bic,
        train_ratio: (train.rss / n.max(1) as f64).sqrt(),
        heldout_ratio: (rss_heldout / n.max(1) as f64).sqrt(),
        white_fraction: white.0 as f64 / white.1.max(1) as f64,
        within_noise: worst.1 <= 1.0 + opts.noise_tolerance,
        worst,
        runs,
        operating_points,
        max_freq_error_pct,
        max_damping_error,
        iterations: train.iterations,
    })
}

/// The baseline's score (no added effect).
fn baseline(ev: &Evaluator, opts: &DiagnoseOptions) -> Result<(ModelScore, LmOutcome)> {
    let all = ev.all_runs();
    let res = ev.residuals(&all, &[])?;
    let out = LmOutcome {
        p: Vec::new(),
        rss: rss(&res),
        residual: res.clone(),
        jacobian: Vec::new(),
        iterations: 0,
        converged: true,
        simulations: all.len(),
    };
    let layout = Layout::new(&[]);
    let s = score(ev, "baseline".into(), &layout, &out, &res, out.rss, opts)?;
    Ok((s, out))
}

/// Fits `effects` (starting from their own values) on every run and scores the fit with
/// held-out error against the baseline RSS `rss_base`. Returns the score, the fit and the
/// simulations used.
pub fn fit_effects(
    ev: &Evaluator,
    effects: &[Effect],
    rss_base: f64,
    opts: &DiagnoseOptions,
) -> Result<(ModelScore, LmOutcome, usize)> {
    let layout = Layout::new(effects);
    let all = ev.all_runs();
    let (f, _) = fit::multi_start(ev, &all, &layout, &layout.start(), &opts.lm)?;
    let (ho, sims) = held_out(ev, &layout, &f.p, &layout.start(), &opts.lm)?;
    let names: Vec<&str> = effects.iter().map(|e| e.name()).collect();
    let s = score(
        ev,
        format!("+ {}", names.join(" + ")),
        &layout,
        &f,
        &ho,
        rss_base,
        opts,
    )?;
    let total = f.simulations + sims;
    Ok((s, f, total))
}

/// Screens one candidate at its absent values against the baseline residual `r0`.
fn screen(ev: &Evaluator, cand: &Effect, r0: &[f64], excess: f64, step: f64) -> Result<Screening> {
    let layout = Layout::new(std::slice::from_ref(cand));
    let p0 = layout.start();
    let jac = fit::jacobian(ev, &ev.all_runs(), &layout, &p0, r0, step)?;
    let (drop, delta) = fit::predicted_drop(&layout, &p0, &jac, r0);
    Ok(Screening {
        effect: cand.name().to_string(),
        meaning: cand.meaning().to_string(),
        parameters: (0..layout.len()).map(|j| layout.name(j)).collect(),
        predicted_drop: drop,
        explained_fraction: if excess > 0.0 { drop / excess } else { 0.0 },
        sensitivity: jac
            .iter()
            .map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt())
            .collect(),
        predicted: p0.iter().zip(&delta).map(|(a, b)| a + b).collect(),
    })
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (ab, aa, bb) = a.iter().zip(b).fold((0.0, 0.0, 0.0), |s, (x, y)| {
        (s.0 + x * y, s.1 + x * x, s.2 + y * y)
    });
    if aa > 0.0 && bb > 0.0 {
        ab / (aa * bb).sqrt()
    } else {
        0.0
    }
}

/// What a held-out group is: `wind speed`, `control case` or `none`.
fn held_out_by(ev: &Evaluator) -> &'static str {
    if ev.groups.len() < 2 {
        "none"
    } else if ev.runs.iter().any(|r| r.wind_mps != ev.runs[0].wind_mps) {
        "wind speed"
    } else {
        "control case"
    }
}

/// Diagnoses the campaign `manifest` (module documentation).
pub fn diagnose(manifest: &Path, opts: &DiagnoseOptions) -> Result<Diagnosis> {
    let t0 = Instant::now();
    let ev = Evaluator::load(manifest, &opts.read, &opts.process)?;
    diagnose_loaded(&ev, manifest, opts, t0)
}

/// [`diagnose`] on an already loaded campaign.
pub fn diagnose_loaded(
    ev: &Evaluator,
    manifest: &Path,
    opts: &DiagnoseOptions,
    t0: Instant,
) -> Result<Diagnosis> {
    if ev.is_empty() {
        bail!(
            "{}: no run has a channel with signal above its noise",
            manifest.display()
        );
    }
    let (base, base_fit) = baseline(ev, opts)?;
    let mut sims = base_fit.simulations;
    let n = ev.len() as f64;
    let r0: Vec<f64> = base_fit.residual.iter().flatten().copied().collect();
    let excess = (base_fit.rss - n).max(0.0);
    let present: Vec<&str> = ev.runs[0]
        .scenario
        .effects
        .iter()
        .map(|e| e.name())
        .collect();
    let candidates: Vec<&Effect> = opts
        .candidates
        .iter()
        .filter(|c| !present.contains(&c.name()))
        .collect();
    let mut screening: Vec<Screening> = candidates
        .par_iter()
        .map(|c| screen(ev, c, &r0, excess, opts.screening_step))
        .collect::<Result<_>>()?;
    sims += candidates
        .iter()
        .map(|c| c.parameters().len() * ev.runs.len())
        .sum::<usize>();
    screening.sort_by(|a, b| b.predicted_drop.total_cmp(&a.predicted_drop));

    let groups = ev.groups.clone();
    let held_out_by = held_out_by(ev);
    let mut reasons = vec![format!(
        "baseline: residual {:.2}× the noise (held-out {:.2}×), worst {} at {:.2}×, {} residual samples, n_eff {:.0}",
        base.train_ratio, base.heldout_ratio, base.worst.0, base.worst.1, base.n, base.n_eff
    )];
    let mut diag = Diagnosis {
        campaign: ev.campaign.campaign.name.clone(),
        manifest: manifest.display().to_string(),
        n_runs: ev.runs.len(),
        groups,
        held_out_by: held_out_by.into(),
        screening,
        refits: Vec::new(),
        confounded: Vec::new(),
        verdict: Verdict::NothingMissing,
        verdict_text: NOTHING_MISSING.into(),
        reasons: Vec::new(),
        ladder: vec![base.clone()],
        simulations: 0,
        elapsed_s: 0.0,
    };
    if base.within_noise {
        reasons.push(format!(
            "every run and channel is within {:.0} % of its noise RMS: no term is added",
            100.0 * opts.noise_tolerance
        ));
        diag.reasons = reasons;
        diag.simulations = sims;
        diag.elapsed_s = t0.elapsed().as_secs_f64();
        return Ok(diag);
    }

    let top: Vec<Effect> = diag
        .screening
        .iter()
        .filter(|s| s.predicted_drop > 0.0)
        .take(opts.top)
        .filter_map(|s| {
            candidates
                .iter()
                .find(|c| c.name() == s.effect)
                .map(|c| (*c).clone())
        })
        .collect();
    let fits: Vec<(ModelScore, LmOutcome, usize)> = top
        .par_iter()
        .map(|c| fit_effects(ev, std::slice::from_ref(c), base_fit.rss, opts))
        .collect::<Result<_>>()?;
    sims += fits.iter().map(|f| f.2).sum::<usize>();
    // Confounding: candidates whose fitted model changes (r₁ − r₀) are nearly collinear.
    let changes: Vec<Vec<f64>> = fits
        .iter()
        .map(|f| {
            f.1.residual
                .iter()
                .flatten()
                .zip(&r0)
                .map(|(a, b)| a - b)
                .collect()
        })
        .collect();
    for i in 0..fits.len() {
        for j in i + 1..fits.len() {
            let c = correlation(&changes[i], &changes[j]);
            let useful = |f: &ModelScore| f.rss_train < 0.9 * base_fit.rss;
            if c.abs() > opts.confounding && useful(&fits[i].0) && useful(&fits[j].0) {
                diag.confounded.push(Confounding {
                    a: top[i].name().into(),
                    b: top[j].name().into(),
                    correlation: c,
                });
            }
        }
    }
    let mut refits: Vec<ModelScore> = fits.into_iter().map(|f| f.0).collect();
    refits.sort_by(|a, b| a.rss_heldout.total_cmp(&b.rss_heldout));
    for r in &refits {
        let params: Vec<String> = r
            .parameters
            .iter()
            .map(|p| {
                let mut s = format!("{} = {:.4} ± {:.2e} {}", p.name, p.value, p.ci95, p.unit);
                if !p.identifiable {
                    s.push_str(" (not identifiable)");
                }
                s
            })
            .chain(r.correlated_parameters.iter().map(|(a, b, c)| {
                format!("{a} and {b} correlated (corr {c:.3}): the data fix a combination of them")
            }))
            .collect();
        reasons.push(format!(
            "{}: held-out residual {:.2}× the noise (train {:.2}×), ΔBIC {:.0}, worst {} at {:.2}×; {}",
            r.label,
            r.heldout_ratio,
            r.train_ratio,
            r.delta_bic,
            r.worst.0,
            r.worst.1,
            params.join(", ")
        ));
    }
    for c in &diag.confounded {
        reasons.push(format!(
            "{} and {} are confounded: their fits change the residual alike (corr {:.2})",
            c.a, c.b, c.correlation
        ));
    }
    let best = refits.first();
    match best {
        Some(b)
            if b.rss_heldout < base_fit.rss
                && b.delta_bic < opts.delta_bic_threshold
                && b.within_noise =>
        {
            let name = b
                .effects
                .first()
                .map(|e| e.name())
                .unwrap_or("")
                .to_string();
            let confounded_with: Vec<&str> = diag
                .confounded
                .iter()
                .filter_map(|c| {
                    if c.a == name {
                        Some(c.b.as_str())
                    } else if c.b == name {
                        Some(c.a.as_str())
                    } else {
                        None
                    }
                })
                .collect();
            diag.verdict_text = format!(
                "missing: {name} ({}); held-out residual falls from {:.2}× to {:.2}× the noise, ΔBIC {:.0}{}",
                b.effects.first().map(|e| e.meaning()).unwrap_or(""),
                base.heldout_ratio,
                b.heldout_ratio,
                b.delta_bic,
                if confounded_with.is_empty() {
                    String::new()
                } else {
                    format!(" (confounded with {})", confounded_with.join(", "))
                }
            );
            diag.verdict = Verdict::Found { effect: name };
        }
        _ => {
            let tried: Vec<String> = diag
                .screening
                .iter()
                .map(|s| format!("{} ({:.0} %)", s.effect, 100.0 * s.explained_fraction))
                .collect();
            diag.verdict = Verdict::Unexplained;
            diag.verdict_text = format!(
                "{UNEXPLAINED}; tried (predicted share of the excess): {}",
                tried.join(", ")
            );
            if let Some(b) = best {
                reasons.push(format!(
                    "best refit {} leaves {:.2}× the noise ({}), ΔBIC {:.0}: not accepted",
                    b.label, b.worst.1, b.worst.0, b.delta_bic
                ));
            }
        }
    }
    diag.ladder.extend(refits.iter().cloned());
    diag.refits = refits;
    diag.reasons = reasons;
    diag.simulations = sims;
    diag.elapsed_s = t0.elapsed().as_secs_f64();
    Ok(diag)
}

impl Diagnosis {
    /// The effect the verdict names, if any.
    pub fn found(&self) -> Option<&str> {
        match &self.verdict {
            Verdict::Found { effect } => Some(effect),
            _ => None,
        }
    }

    /// Plain text: verdict, screening table, refits and the ladder.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "campaign {} ({} runs), held out by {}",
            self.campaign, self.n_runs, self.held_out_by
        );
        let _ = writeln!(o, "verdict: {}", self.verdict_text);
        for r in &self.reasons {
            let _ = writeln!(o, "  - {r}");
        }
        if !self.screening.is_empty() {
            let _ = writeln!(
                o,
                "screening (Gauss–Newton predicted drop of the RSS at the absent values):"
            );
            let _ = writeln!(
                o,
                "  {:<22} {:>12} {:>9}  parameters",
                "effect", "drop", "excess %"
            );
            for s in &self.screening {
                let _ = writeln!(
                    o,
                    "  {:<22} {:>12.1} {:>9.1}  {}",
                    s.effect,
                    s.predicted_drop,
                    100.0 * s.explained_fraction,
                    s.parameters.join(", ")
                );
            }
        }
        let _ = writeln!(o, "model ladder (residual / noise RMS):");
        let _ = writeln!(
            o,
            "  {:<28} {:>8} {:>9} {:>9} {:>7}  parameters",
            "model", "train", "held-out", "ΔBIC", "white"
        );
        for m in &self.ladder {
            let params: Vec<String> = m
                .parameters
                .iter()
                .map(|p| format!("{} = {:.4} ± {:.2e}", p.name, p.value, p.ci95))
                .collect();
            let _ = writeln!(
                o,
                "  {:<28} {:>8.3} {:>9.3} {:>9.0} {:>6.0}%  {}",
                m.label,
                m.train_ratio,
                m.heldout_ratio,
                m.delta_bic,
                100.0 * m.white_fraction,
                params.join(", ")
            );
        }
        let _ = writeln!(
            o,
            "simulations: {}, {:.1} s",
            self.simulations, self.elapsed_s
        );
        o
    }
}

/// Outputs of the CLI commands.
#[derive(Debug, Clone, Default)]
pub struct CliOutputs {
    /// Write `DIR/diagnosis.json` and `DIR/ladder.html`.
    pub report_dir: Option<PathBuf>,
    /// Write measured and ladder-model traces to a Rerun recording.
    pub rrd: Option<PathBuf>,
    /// Print JSON instead of text.
    pub json: bool,
}

fn write_outputs(d: &Diagnosis, ev: &Evaluator, out: &CliOutputs) -> Result<()> {
    if let Some(dir) = &out.report_dir {
        ladder::write_report(d, dir)?;
    }
    if let Some(path) = &out.rrd {
        ladder::write_rrd(ev, &d.ladder, path)?;
    }
    if out.json {
        println!("{}", serde_json::to_string_pretty(d)?);
    } else {
        print!("{}", d.to_text());
    }
    Ok(())
}

/// `flutterlab diagnose <campaign> [--candidate NAME…] [--json] [--report DIR] [--rrd FILE]`.
pub fn cli_diagnose(manifest: &Path, candidates: &[String], out: &CliOutputs) -> Result<Diagnosis> {
    let mut opts = DiagnoseOptions::default();
    if !candidates.is_empty() {
        opts.candidates = candidates
            .iter()
            .map(|n| library_effect(n))
            .collect::<Result<_>>()?;
    }
    let t0 = Instant::now();
    let ev = Evaluator::load(manifest, &opts.read, &opts.process)?;
    let d = diagnose_loaded(&ev, manifest, &opts, t0)?;
    write_outputs(&d, &ev, out)?;
    Ok(d)
}

/// What `fit` wrote.
#[derive(Debug, Clone)]
pub struct FitOutput {
    /// The extended scenario.
    pub scenario: PathBuf,
    /// A campaign manifest whose runs point at it (beside the original manifest).
    pub manifest: PathBuf,
    /// The ladder: baseline, then each prefix of the effect list.
    pub ladder: Vec<ModelScore>,
}

/// Fits `names` jointly on the campaign, writes the scenario extended with the fitted
/// effects to `out` (default `<manifest dir>/<scenario stem>_fitted.ron`) and a manifest
/// `<manifest stem>_fitted.ron` beside the original whose runs point at it, so
/// `flutterlab compare` on that manifest replays the extended model.
pub fn fit_campaign(
    manifest: &Path,
    names: &[String],
    out: Option<PathBuf>,
    opts: &DiagnoseOptions,
) -> Result<(FitOutput, Diagnosis, Evaluator)> {
    let t0 = Instant::now();
    if names.is_empty() {
        bail!("name at least one effect (--effect NAME)");
    }
    let effects: Vec<Effect> = names
        .iter()
        .map(|n| library_effect(n))
        .collect::<Result<_>>()?;
    let ev = Evaluator::load(manifest, &opts.read, &opts.process)?;
    let mut scen_paths: Vec<PathBuf> = ev
        .campaign
        .runs()
        .iter()
        .map(|r| ev.campaign.scenario_path(r))
        .collect();
    scen_paths.sort();
    scen_paths.dedup();
    if scen_paths.len() != 1 {
        bail!(
            "the runs use {} scenario files; `fit` writes one extended scenario, so they must share one",
            scen_paths.len()
        );
    }
    let (base, base_fit) = baseline(&ev, opts)?;
    let mut sims = base_fit.simulations;
    let mut ladder = vec![base];
    for k in 1..=effects.len() {
        let (s, _, n) = fit_effects(&ev, &effects[..k], base_fit.rss, opts)?;
        sims += n;
        ladder.push(s);
    }
    let fitted = ladder.last().map(|m| m.effects.clone()).unwrap_or_default();
    let src = &scen_paths[0];
    let mut scenario: scenarios::schema::Scenario =
        scenarios::load_validated(src, &[]).map_err(|e| anyhow!("{e}"))?;
    scenario.effects.extend(fitted);
    let stem = src
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario");
    let out = out.unwrap_or_else(|| ev.campaign.dir.join(format!("{stem}_fitted.ron")));
    let body = ron::ser::to_string_pretty(&scenario, ron::ser::PrettyConfig::default())
        .context("serializing the fitted scenario")?;
    let names_s = names.join(", ");
    std::fs::write(
        &out,
        format!(
            "// Written by `flutterlab fit` from {} with the fitted effects {names_s}.\n{body}\n",
            src.display()
        ),
    )
    .with_context(|| format!("writing {}", out.display()))?;
    let mstem = manifest
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("campaign");
    let new_manifest = ev.campaign.dir.join(format!("{mstem}_fitted.ron"));
    let scen_ref = match (
        std::path::absolute(&out).ok(),
        std::path::absolute(&ev.campaign.dir).ok(),
    ) {
        (Some(o), Some(d)) if o.parent() == Some(d.as_path()) => {
            PathBuf::from(o.file_name().unwrap_or_default())
        }
        (Some(o), _) => o,
        _ => out.clone(),
    };
    let mut c = ev.campaign.campaign.clone();
    c.name = format!("{}_fitted", c.name);
    c.description = format!(
        "{} — replayed with the effects fitted by `flutterlab fit` ({names_s})",
        c.description
    );
    c.defaults.scenario = None;
    for r in c.runs.iter_mut() {
        r.scenario = scen_ref.clone();
    }
    measurements::campaign::write(&new_manifest, &c).map_err(|e| anyhow!("{e}"))?;
    let d = Diagnosis {
        campaign: ev.campaign.campaign.name.clone(),
        manifest: manifest.display().to_string(),
        n_runs: ev.runs.len(),
        groups: ev.groups.clone(),
        held_out_by: held_out_by(&ev).into(),
        screening: Vec::new(),
        refits: ladder[1..].to_vec(),
        confounded: Vec::new(),
        verdict: Verdict::Found {
            effect: names_s.clone(),
        },
        verdict_text: format!("fitted {names_s}"),
        reasons: Vec::new(),
        ladder: ladder.clone(),
        simulations: sims,
        elapsed_s: t0.elapsed().as_secs_f64(),
    };
    Ok((
        FitOutput {
            scenario: out,
            manifest: new_manifest,
            ladder,
        },
        d,
        ev,
    ))
}

/// `flutterlab fit <campaign> --effect NAME… [--out scenario.ron] [--json] [--report DIR]`.
pub fn cli_fit(
    manifest: &Path,
    names: &[String],
    scenario_out: Option<PathBuf>,
    out: &CliOutputs,
) -> Result<FitOutput> {
    let (o, d, ev) = fit_campaign(manifest, names, scenario_out, &DiagnoseOptions::default())?;
    write_outputs(&d, &ev, out)?;
    if !out.json {
        println!(
            "wrote {} and {} (compare it: flutterlab compare {})",
            o.scenario.display(),
            o.manifest.display(),
            o.manifest.display()
        );
    }
    Ok(o)
}
