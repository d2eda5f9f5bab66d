//! The residual of a campaign under a model: every run replayed with extra effects and
//! calibrated nuisance values ([`Model`]), through the same sensor and processing path as
//! `compare` (simulated frames → [`Measurement::from_frames`] → [`measurements::process`]),
//! minus the measured run, channel by channel, each divided by that channel's noise.
//!
//! A run's residual is one flat vector, channel-major: the used channels of the run
//! ([`RunData::channels`], those that carry signal above the noise) one after the other,
//! `n` samples each. Summed over the campaign, RSS/N ≈ 1 for a model that reaches the noise
//! ceiling.
//!
//! What a residual holds, besides the model error:
//! - **the noise** of each channel: the measurement noise of the nominal replay's residual
//!   (`crate::residual`, the definition `compare` uses), plus, on the flap channels, the
//!   model's own timing resolution: the rig and the model may disagree on where within a
//!   control tick a set-point change lands, an error ẏ·Δt with Δt uniform over a tick T, of
//!   variance T²·mean(ẏ²)/12 ([`EvalOptions::tick_timing_in_noise`]). Without it the
//!   encoders' tiny noise makes the flap channels dominate every fit;
//! - **no laser bias and drift**: on each deck channel (h, α, β are linear in the four
//!   lasers, so a polynomial per laser is a polynomial per channel) a polynomial of degree
//!   [`EvalOptions::drift_degree`] in time is removed from the residual by least squares, the
//!   analytic profile of those per-run nuisance parameters.
//!
//! Replays are fast where the scenario allows ([`EvalOptions::fast_replay`]): an affine deck
//! with ideal actuators is integrated exactly (`LinearExact`) between the engine's own
//! events; other scenarios replay with their own engine. The actuators keep their own period:
//! an ideal actuator's flap rate and acceleration are finite differences over that period,
//! and the aerodynamics' flap-rate terms see them (stepping the actuators at the control rate
//! moved the pitch of a case-III run at 8 m/s by 7e-4 rad, 5.8× its noise).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use analysis::sysid::robust::{polynomial_basis, project_out};
use indicatif::ProgressBar;
use measurements::{
    LoadedCampaign, Measurement, Positions, ProcessOptions, ReadOptions, positions, process,
};
use plant::effects::Effect;
use rayon::prelude::*;
use scenarios::schema::{ActuatorsConfig, Scenario};
use sim_core::IntegratorConfig;

use super::nuisance::{self, Prior};
use crate::channels::{CHANNELS, FIRST_FLAP_CHANNEL, channels_of};
use crate::compare::{Thresholds, case_label};
use crate::residual::{ChannelResidual, channel_residual};
use crate::{Context, Result, bail};

/// How residuals are formed.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// Degree of the polynomial removed from each deck channel's residual per run (laser bias
    /// 0, + linear drift 1, + curvature 2); `None` keeps the residual as it is.
    pub drift_degree: Option<usize>,
    /// Replay with the exact integrator where the scenario allows (module docs).
    pub fast_replay: bool,
    /// Add a control tick of timing to the flap channels' noise (module docs).
    pub tick_timing_in_noise: bool,
    /// Campaign nuisance parameters and their prior widths ([`nuisance`]); those that act on
    /// no run are dropped at load.
    pub priors: Vec<Prior>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            drift_degree: Some(1),
            fast_replay: true,
            tick_timing_in_noise: true,
            priors: nuisance::default_priors(),
        }
    }
}

/// A model of the campaign: added effects and nuisance values θ (one per
/// [`Evaluator::priors`] entry).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Model {
    /// Effects added to every run's scenario.
    pub effects: Vec<Effect>,
    /// Nuisance values (relative changes); empty: all 0.
    pub theta: Vec<f64>,
}

/// One measured run, read and processed once.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Run id in the manifest.
    pub id: String,
    /// Mean wind speed, m/s.
    pub wind_mps: f64,
    /// Control case label (`compare::case_label`).
    pub control: String,
    /// Index into [`Evaluator::groups`] (the held-out group of the run).
    pub group: usize,
    /// The run's model scenario (manifest overrides applied).
    pub scenario: Scenario,
    /// Samples compared per channel.
    pub n: usize,
    /// Sample period, s.
    pub dt_s: f64,
    /// Indices into [`CHANNELS`] of the channels used (signal above the noise).
    pub channels: Vec<usize>,
    /// Noise RMS of each used channel (m or rad): the measurement's and the model's timing
    /// resolution in quadrature (module docs).
    pub noise_rms: Vec<f64>,
    /// The measured series of each used channel, `n` samples (m or rad).
    pub measured: Vec<Vec<f64>>,
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// The nominal model's residual in every channel of [`CHANNELS`], by `compare`'s
    /// definition (`crate::residual`; the scenario's own engine, no nuisance, no drift
    /// profile): what `compare`'s noise-ceiling verdict is made of; its `noise_rms` is the
    /// measurement noise alone, its `signal_std` gives fit percentages.
    pub nominal: Vec<ChannelResidual>,
    /// The data's modes per used deck channel, identified once (`super::modes::run_pairs`).
    pub data_modes: std::sync::OnceLock<Vec<Option<analysis::sysid::Mode>>>,
}

impl RunData {
    /// Length of the run's residual vector.
    pub fn len(&self) -> usize {
        self.n * self.channels.len()
    }

    /// True when the run has no used channel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A campaign ready to be replayed under candidate models.
#[derive(Debug, Clone)]
pub struct Evaluator {
    /// The manifest.
    pub campaign: LoadedCampaign,
    /// Runs in manifest order.
    pub runs: Vec<RunData>,
    /// Held-out groups: the wind speeds when the campaign has more than one, else the
    /// control cases; labels like `9.0 m/s` or `none`.
    pub groups: Vec<String>,
    /// The processing applied to data and model.
    pub process: ProcessOptions,
    /// How residuals are formed.
    pub options: EvalOptions,
    /// The nuisance parameters that act on at least one run (θ order of [`Model::theta`]).
    pub priors: Vec<Prior>,
    /// The polynomial basis removed from the deck channels ([`EvalOptions::drift_degree`]),
    /// per distinct run length.
    drift: Vec<(usize, Vec<Vec<f64>>)>,
    /// Simulations run so far.
    simulations: Arc<AtomicUsize>,
    /// A progress bar ticked by every simulation.
    pub progress: Option<ProgressBar>,
    /// Replays stop with [`crate::Interrupted`] once this is set.
    pub interrupt: Option<Arc<std::sync::atomic::AtomicBool>>,
    /// N / n_eff of the nominal baseline's residual, set once by the calibration
    /// ([`Self::fit_priors`]).
    pub prior_weight: std::sync::OnceLock<f64>,
}

fn group_labels(runs: &[(f64, String)]) -> (Vec<String>, Vec<usize>) {
    let mut winds: Vec<f64> = runs.iter().map(|r| r.0).collect();
    winds.sort_by(f64::total_cmp);
    winds.dedup();
    if winds.len() > 1 {
        let labels = winds.iter().map(|w| format!("{w:.1} m/s")).collect();
        let idx = runs
            .iter()
            .map(|r| winds.iter().position(|w| *w == r.0).unwrap_or(0))
            .collect();
        (labels, idx)
    } else {
        let mut cases: Vec<String> = runs.iter().map(|r| r.1.clone()).collect();
        cases.sort();
        cases.dedup();
        let idx = runs
            .iter()
            .map(|r| cases.iter().position(|c| *c == r.1).unwrap_or(0))
            .collect();
        (cases, idx)
    }
}

/// Whether a fast replay ([`EvalOptions::fast_replay`]) reproduces `s`: ideal actuators,
/// no hinge friction (it acts in the actuator loop), no turbulence (its section winds change
/// at every actuator step, and with them the state matrix) and no effect plugin (opaque). An
/// actuation lag is allowed: it is advanced exactly in the actuator step, and the deck sees
/// its output as a held input like any flap motion. So is amplitude damping: its drag is
/// held over each actuator step from the state at the step's start (`docs/effects.md`).
fn fast_allowed(s: &Scenario) -> bool {
    matches!(s.actuators, ActuatorsConfig::Ideal)
        && s.wind.turbulence.is_none()
        && !s.effects.iter().any(|e| {
            matches!(
                e,
                Effect::HingeFriction { .. } | Effect::Turbulence { .. } | Effect::Plugin { .. }
            )
        })
}

/// The positions and flap angles of a replay of `s` (the frames through the data's sensor
/// path; the residual compares nothing else, so the rates are not derived).
fn replay(s: &Scenario, fast: bool, opts: &ProcessOptions) -> Result<Positions> {
    let sim = if fast && fast_allowed(s) {
        let mut f = s.clone();
        f.run.engine.integrator = IntegratorConfig::LinearExact;
        rig::simulate::simulate(&f)?
    } else {
        rig::simulate::simulate(s)?
    };
    let m = Measurement::from_frames(&sim.frames, sim.step_ns)?;
    Ok(positions(&m, &s.sensors.lasers, opts)?)
}

/// Index of the model sample at data sample 0 (the model starts at step 0), for data
/// starting at `t0_s` sampled every `dt_s`.
fn model_offset(t0_s: f64, dt_s: f64, model: &Positions) -> Result<usize> {
    if (dt_s - model.dt_s).abs() > 1e-6 * dt_s {
        bail!(
            "the data are sampled every {dt_s:.6} s, the model records every {:.6} s: set the scenario's run.engine.record_period_s to the data's period",
            model.dt_s
        );
    }
    let off = ((t0_s - model.t_s[0]) / dt_s).round();
    if off < 0.0 {
        bail!("the data start at {t0_s} s, before the model's first sample");
    }
    Ok(off as usize)
}

/// The variance of a control tick of timing on series `y` sampled every `dt_s`:
/// T² · mean(ẏ²) / 12 (central differences).
fn tick_timing_variance(y: &[f64], dt_s: f64, tick_s: f64) -> f64 {
    if y.len() < 3 {
        return 0.0;
    }
    let m = (1..y.len() - 1)
        .map(|i| ((y[i + 1] - y[i - 1]) / (2.0 * dt_s)).powi(2))
        .sum::<f64>()
        / (y.len() - 2) as f64;
    tick_s * tick_s * m / 12.0
}

/// A run's channels with signal ([`used_channels`]).
struct UsedChannels {
    /// Indices into [`CHANNELS`].
    channels: Vec<usize>,
    /// Noise RMS of each (m or rad).
    noise_rms: Vec<f64>,
    /// The measured series of each (m or rad).
    measured: Vec<Vec<f64>>,
    /// Every channel's nominal residual, in [`CHANNELS`] order.
    nominal: Vec<ChannelResidual>,
}

/// The channels of a run with signal above the noise, their noise RMS (the measurement's and,
/// on the flap channels, a control tick `tick_s` of timing, in quadrature) and measured
/// series, and every channel's nominal residual (`crate::residual::channel_residual`):
/// data `ys` and model `model` per channel of [`CHANNELS`], sampled every `dt_s`.
fn used_channels(
    ys: &[&[f64]],
    model: &[&[f64]],
    dt_s: f64,
    tick_s: f64,
    options: &EvalOptions,
    min_signal_to_noise: f64,
) -> Result<UsedChannels> {
    let (mut channels, mut noise, mut meas, mut nominal) = (vec![], vec![], vec![], vec![]);
    for (k, y) in ys.iter().enumerate() {
        let cr = channel_residual(CHANNELS[k], y, model[k], dt_s, min_signal_to_noise)?;
        nominal.push(cr);
        if cr.has_signal && cr.noise_rms > 0.0 {
            let timing = if options.tick_timing_in_noise && k >= FIRST_FLAP_CHANNEL {
                tick_timing_variance(y, dt_s, tick_s)
            } else {
                0.0
            };
            channels.push(k);
            noise.push((cr.noise_rms * cr.noise_rms + timing).sqrt());
            meas.push(y.to_vec());
        }
    }
    Ok(UsedChannels {
        channels,
        noise_rms: noise,
        measured: meas,
        nominal,
    })
}

/// The drift profile's polynomial basis of `degree` (none without one) for each distinct
/// run length of `data`.
fn drift_bases(
    data: &[RunData],
    degree: Option<usize>,
    manifest: &Path,
) -> Result<Vec<(usize, Vec<Vec<f64>>)>> {
    let mut drift = Vec::new();
    if let Some(d) = degree {
        let mut lens: Vec<usize> = data.iter().map(|r| r.n).collect();
        lens.sort();
        lens.dedup();
        for n in lens {
            let b = polynomial_basis(n, d)
                .with_context(|| format!("{}: a run of {n} samples", manifest.display()))?;
            drift.push((n, b));
        }
    }
    Ok(drift)
}

impl Evaluator {
    /// Reads and processes every run of the manifest (in parallel) and estimates each
    /// channel's noise RMS: `crate::residual::channel_residual` of the nominal replay's
    /// residual (data − model, the scenario's own engine, as `compare`), plus the model's
    /// timing resolution on the flap channels. Errors name the run and the file.
    pub fn load(
        manifest: &Path,
        read: &ReadOptions,
        process_opts: &ProcessOptions,
        options: &EvalOptions,
    ) -> Result<Self> {
        let campaign = LoadedCampaign::load(manifest)?;
        let runs = campaign.runs().to_vec();
        let keys: Vec<(f64, String)> = runs
            .iter()
            .map(|r| (r.wind_mps, case_label(&r.control)))
            .collect();
        let (groups, group_of) = group_labels(&keys);
        let th = Thresholds::default();
        let data: Vec<RunData> = runs
            .par_iter()
            .enumerate()
            .map(|(i, r)| -> Result<RunData> {
                let m = campaign.read(r, read)?;
                // Released runs start where their own lasers read (the manifest's `start`,
                // default `FromLasers`), as in `compare`.
                let (s, _) = campaign.scenario_for_data(r, &m)?;
                let p = process(&m, &s.sensors.lasers, process_opts)?;
                let n = p.positions.t_s.len();
                let ys = channels_of(&p.positions.q, &p.positions.flaps_rad);
                // The nominal replay with the scenario's own engine, as `compare` replays it:
                // its residual gives each channel's noise (`crate::residual`: the white
                // level above NOISE_BAND_MIN_HZ, where content the data and the model share,
                // e.g. flap steps, cancels) and compare's noise-ceiling verdict.
                let model =
                    replay(&s, false, process_opts).with_context(|| format!("run `{}`", r.id))?;
                let off = model_offset(p.positions.t_s[0], p.positions.dt_s, &model)?;
                let ym = channels_of(&model.q, &model.flaps_rad);
                if ym[0].len() < off + n {
                    bail!(
                        "run `{}`: the model has {} samples, the data {n} from model sample {off}",
                        r.id,
                        ym[0].len()
                    );
                }
                let tick = s.run.engine.control_period_s;
                let model: Vec<&[f64]> = ym.iter().map(|y| &y[off..off + n]).collect();
                let used = used_channels(
                    &ys,
                    &model,
                    p.positions.dt_s,
                    tick,
                    options,
                    th.min_signal_to_noise,
                )
                .with_context(|| format!("run `{}`", r.id))?;
                Ok(RunData {
                    id: r.id.clone(),
                    wind_mps: r.wind_mps,
                    control: keys[i].1.clone(),
                    group: group_of[i],
                    scenario: s,
                    n,
                    dt_s: p.positions.dt_s,
                    channels: used.channels,
                    noise_rms: used.noise_rms,
                    measured: used.measured,
                    t_s: p.positions.t_s.clone(),
                    nominal: used.nominal,
                    data_modes: std::sync::OnceLock::new(),
                })
            })
            .collect::<Result<_>>()?;
        let priors: Vec<Prior> = options
            .priors
            .iter()
            .filter(|p| {
                data.iter()
                    .any(|r| nuisance::applicable(&r.scenario, p.kind))
            })
            .copied()
            .collect();
        let drift = drift_bases(&data, options.drift_degree, manifest)?;
        Ok(Self {
            campaign,
            runs: data,
            groups,
            process: *process_opts,
            options: options.clone(),
            priors,
            drift,
            simulations: Arc::new(AtomicUsize::new(0)),
            progress: None,
            interrupt: None,
            prior_weight: std::sync::OnceLock::new(),
        })
    }

    /// `compare`'s verdict on the nominal model: true when every channel with signal of
    /// every run is at the noise ceiling ([`RunData::nominal`]); with the worst channel with
    /// signal (run id, channel, residual over noise).
    pub fn nominal_at_ceiling(&self) -> (bool, Option<(String, &'static str, f64)>) {
        let mut worst: Option<(String, &'static str, f64)> = None;
        let mut all = true;
        for r in &self.runs {
            for (k, c) in r.nominal.iter().enumerate() {
                all &= c.at_ceiling();
                if c.has_signal && worst.as_ref().is_none_or(|w| c.ratio > w.2) {
                    worst = Some((r.id.clone(), CHANNELS[k], c.ratio));
                }
            }
        }
        (all, worst)
    }

    /// The priors as the fits weigh them: each width divided by √(N / n_eff) of the nominal
    /// baseline's residual ([`Self::prior_weight`], 1 before it is set). The residual sum
    /// counts N samples whose autocorrelation leaves n_eff independent ones (Bartlett), so
    /// against a white-noise likelihood a prior of the user's width would count N / n_eff
    /// times too little: parameters the data barely determine (masses against air density)
    /// wandered to their bounds. The user's widths are what the report states.
    pub fn fit_priors(&self) -> Vec<Prior> {
        let k = self.prior_weight.get().copied().unwrap_or(1.0).sqrt();
        self.priors
            .iter()
            .map(|p| Prior {
                kind: p.kind,
                width: p.width / k,
            })
            .collect()
    }

    /// Index of the nuisance `kind` in [`Self::priors`] (θ order, also that of
    /// [`Self::fit_priors`]); `None` when it acts on no run.
    pub fn nuisance_index(&self, kind: nuisance::NuisanceKind) -> Option<usize> {
        self.priors.iter().position(|p| p.kind == kind)
    }

    /// Total length of the campaign's residual.
    pub fn len(&self) -> usize {
        self.runs.iter().map(RunData::len).sum()
    }

    /// True when no run has a used channel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Simulations run since load.
    pub fn simulations(&self) -> usize {
        self.simulations.load(Ordering::Relaxed)
    }

    /// Residual samples lost to the drift profile per run (the polynomial's coefficients).
    pub fn drift_dof(&self, run: usize) -> usize {
        let r = &self.runs[run];
        let per = self.options.drift_degree.map_or(0, |d| d + 1);
        per * r
            .channels
            .iter()
            .filter(|&&k| k < FIRST_FLAP_CHANNEL)
            .count()
    }

    /// The run's scenario under `model`.
    pub fn scenario_with(&self, run: usize, model: &Model) -> Result<Scenario> {
        let mut s = self.runs[run].scenario.clone();
        s.effects.extend_from_slice(&model.effects);
        if !model.theta.is_empty() {
            nuisance::apply(&mut s, &self.priors, &model.theta)
                .with_context(|| format!("run `{}`", self.runs[run].id))?;
        }
        Ok(s)
    }

    /// The model's series of run `i` under `model`, per used channel (m or rad), aligned to
    /// the data.
    pub fn model_series(&self, i: usize, model: &Model) -> Result<Vec<Vec<f64>>> {
        let r = &self.runs[i];
        crate::check_interrupt(&self.interrupt)?;
        let s = self.scenario_with(i, model)?;
        let out = replay(&s, self.options.fast_replay, &self.process)
            .with_context(|| format!("run `{}`", r.id))?;
        self.simulations.fetch_add(1, Ordering::Relaxed);
        if let Some(pb) = &self.progress {
            pb.inc(1);
        }
        let off = model_offset(r.t_s[0], r.dt_s, &out)?;
        let ym = channels_of(&out.q, &out.flaps_rad);
        if ym[0].len() < off + r.n {
            bail!(
                "run `{}`: the model has {} samples, the data {} from model sample {off}",
                r.id,
                ym[0].len(),
                r.n
            );
        }
        Ok(r.channels
            .iter()
            .map(|&k| ym[k][off..off + r.n].to_vec())
            .collect())
    }

    /// The normalized residual (model − data) / σ of run `i` under `model`, with the
    /// deck channels' bias and drift profiled out (module docs).
    pub fn run_residual(&self, i: usize, model: &Model) -> Result<Vec<f64>> {
        let r = &self.runs[i];
        let ym = self.model_series(i, model)?;
        let basis = self
            .drift
            .iter()
            .find(|(n, _)| *n == r.n)
            .map(|(_, b)| b.as_slice());
        let mut out = Vec::with_capacity(r.len());
        for (c, y) in ym.iter().enumerate() {
            let s = r.noise_rms[c];
            let start = out.len();
            out.extend(y.iter().zip(&r.measured[c]).map(|(m, d)| (m - d) / s));
            if r.channels[c] < FIRST_FLAP_CHANNEL
                && let Some(b) = basis
            {
                project_out(&mut out[start..], b);
            }
        }
        Ok(out)
    }

    /// [`Self::run_residual`] of the runs `runs` (in that order), in parallel.
    pub fn residuals(&self, runs: &[usize], model: &Model) -> Result<Vec<Vec<f64>>> {
        runs.par_iter()
            .map(|&i| self.run_residual(i, model))
            .collect()
    }

    /// Every run index.
    pub fn all_runs(&self) -> Vec<usize> {
        (0..self.runs.len()).collect()
    }

    /// The runs of every group but `g`, and those of `g`.
    pub fn split(&self, g: usize) -> (Vec<usize>, Vec<usize>) {
        (0..self.runs.len()).partition(|&i| self.runs[i].group != g)
    }
}

/// Σ r² over a set of run residuals.
pub fn rss(r: &[Vec<f64>]) -> f64 {
    r.iter().flatten().map(|v| v * v).sum()
}
