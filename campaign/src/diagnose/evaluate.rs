//! The residual of a campaign under a model: every run replayed with extra effects, through
//! the same sensor and processing path as `compare` (simulated frames →
//! [`Measurement::from_frames`] → [`measurements::process`]), minus the measured run,
//! channel by channel, each divided by that channel's noise RMS estimated from the data.
//!
//! A run's residual is one flat vector, channel-major: the used channels of the run
//! ([`RunData::channels`], those that carry signal above the noise) one after the other,
//! `n` samples each. Summed over the campaign, RSS/N ≈ 1 for a model that reaches the noise
//! ceiling.

use std::path::Path;

use analysis::sysid;
use anyhow::{Context, Result, anyhow, bail};
use measurements::{LoadedCampaign, Measurement, ProcessOptions, Processed, ReadOptions, process};
use plant::effects::Effect;
use rayon::prelude::*;
use scenarios::schema::Scenario;

use crate::compare::{CHANNELS, NOISE_BAND_MIN_HZ, Thresholds, case_label};
use crate::synth::channels_of;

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
    /// Noise RMS of each used channel (m or rad), from the baseline residual ([`Evaluator::load`]).
    pub noise_rms: Vec<f64>,
    /// ‖y − ȳ‖ of each used channel (m or rad), for fit percentages.
    pub deviation_norm: Vec<f64>,
    /// The measured series of each used channel, `n` samples (m or rad).
    pub measured: Vec<Vec<f64>>,
    /// Sample times, s.
    pub t_s: Vec<f64>,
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

/// A processed replay of `s` (the frames through the data's sensor path).
fn replay(s: &Scenario, opts: &ProcessOptions) -> Result<Processed> {
    let sim = rig::simulate::simulate(s)?;
    let m = Measurement::from_frames(&sim.frames, sim.step_ns).map_err(|e| anyhow!("{e}"))?;
    process(&m, &s.sensors.lasers, opts).map_err(|e| anyhow!("{e}"))
}

/// Index of the model sample at data sample 0 (the model starts at step 0), for data
/// starting at `t0_s` sampled every `dt_s`.
fn model_offset(t0_s: f64, dt_s: f64, model: &Processed) -> Result<usize> {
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

impl Evaluator {
    /// Reads and processes every run of the manifest (in parallel) and estimates each
    /// channel's noise RMS: `analysis::sysid::estimate_noise_rms` of the baseline residual
    /// (data − model replay), whose band above `compare::NOISE_BAND_MIN_HZ` holds only the
    /// measurement noise. Errors name the run and the file.
    pub fn load(
        manifest: &Path,
        read: &ReadOptions,
        process_opts: &ProcessOptions,
    ) -> Result<Self> {
        let campaign = LoadedCampaign::load(manifest).map_err(|e| anyhow!("{e}"))?;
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
                let (s, _) = campaign.scenario(r).map_err(|e| anyhow!("{e}"))?;
                let m = campaign.read(r, read).map_err(|e| anyhow!("{e}"))?;
                let p = process(&m, &s.sensors.lasers, process_opts).map_err(|e| anyhow!("{e}"))?;
                let n = p.t_s.len();
                let ys = channels_of(&p);
                // The noise from the baseline residual's band above NOISE_BAND_MIN_HZ: a
                // model error lives below the deck's modes, while content the data and the
                // model share above it (e.g. flap steps) cancels in the residual and would
                // otherwise count as noise.
                let model = replay(&s, process_opts).with_context(|| format!("run `{}`", r.id))?;
                let off = model_offset(p.t_s[0], p.dt_s, &model)?;
                let ym = channels_of(&model);
                if ym[0].len() < off + n {
                    bail!(
                        "run `{}`: the model has {} samples, the data {n} from model sample {off}",
                        r.id,
                        ym[0].len()
                    );
                }
                let (mut channels, mut noise, mut dev, mut meas) = (vec![], vec![], vec![], vec![]);
                for (k, y) in ys.iter().enumerate() {
                    let resid: Vec<f64> = y
                        .iter()
                        .zip(&ym[k][off..off + n])
                        .map(|(a, b)| a - b)
                        .collect();
                    let sigma = sysid::estimate_noise_rms(&resid, p.dt_s, NOISE_BAND_MIN_HZ)
                        .map_err(|e| {
                            anyhow!("run `{}` {}: noise estimate: {e}", r.id, CHANNELS[k])
                        })?;
                    let mean = y.iter().sum::<f64>() / n as f64;
                    let d = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>().sqrt();
                    let std = d / (n as f64).sqrt();
                    if sigma > 0.0 && std > th.min_signal_to_noise * sigma {
                        channels.push(k);
                        noise.push(sigma);
                        dev.push(d);
                        meas.push(y.to_vec());
                    }
                }
                Ok(RunData {
                    id: r.id.clone(),
                    wind_mps: r.wind_mps,
                    control: keys[i].1.clone(),
                    group: group_of[i],
                    scenario: s,
                    n,
                    dt_s: p.dt_s,
                    channels,
                    noise_rms: noise,
                    deviation_norm: dev,
                    measured: meas,
                    t_s: p.t_s.clone(),
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            campaign,
            runs: data,
            groups,
            process: *process_opts,
        })
    }

    /// Total length of the campaign's residual.
    pub fn len(&self) -> usize {
        self.runs.iter().map(RunData::len).sum()
    }

    /// True when no run has a used channel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The run's scenario with `extra` effects appended.
    pub fn scenario_with(&self, run: usize, extra: &[Effect]) -> Scenario {
        let mut s = self.runs[run].scenario.clone();
        s.effects.extend_from_slice(extra);
        s
    }

    /// The model's series of run `i` with `extra` effects, per used channel (m or rad),
    /// aligned to the data.
    pub fn model_series(&self, i: usize, extra: &[Effect]) -> Result<Vec<Vec<f64>>> {
        let r = &self.runs[i];
        let s = self.scenario_with(i, extra);
        let model = replay(&s, &self.process).with_context(|| format!("run `{}`", r.id))?;
        let off = model_offset(r.t_s[0], r.dt_s, &model)?;
        let ym = channels_of(&model);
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

    /// The normalized residual (model − data) / σ of run `i` with `extra` effects.
    pub fn run_residual(&self, i: usize, extra: &[Effect]) -> Result<Vec<f64>> {
        let r = &self.runs[i];
        let ym = self.model_series(i, extra)?;
        let mut out = Vec::with_capacity(r.len());
        for (c, y) in ym.iter().enumerate() {
            let s = r.noise_rms[c];
            out.extend(y.iter().zip(&r.measured[c]).map(|(m, d)| (m - d) / s));
        }
        Ok(out)
    }

    /// [`Self::run_residual`] of the runs `runs` (in that order), in parallel.
    pub fn residuals(&self, runs: &[usize], extra: &[Effect]) -> Result<Vec<Vec<f64>>> {
        runs.par_iter()
            .map(|&i| self.run_residual(i, extra))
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
