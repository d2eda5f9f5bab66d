//! `flutterlab diagnose` and `flutterlab fit`: which physical effect of the library
//! (`plant::effects`, `docs/effects.md`) is the model missing, if any?
//!
//! The residual is the whole campaign's: every run replayed under the model plus candidate
//! effects, through the same sensor and processing path as `compare`, minus the data, each
//! channel divided by its noise (measured noise plus the model's own timing resolution on
//! the flap channels), with each laser channel's bias and slow drift profiled out
//! ([`evaluate`]). A model that reaches the noise ceiling leaves RSS/N ≈ 1.
//!
//! 1. **Calibration.** The nominal baseline is replayed, then the campaign's nuisance
//!    parameters ([`nuisance`]: modal masses, frequencies and damping ratios, roll, air
//!    density, the law's gain) are fitted with their priors: the *calibrated baseline*.
//!    Effects are ranked against it, never against the nominal model.
//! 2. **Nothing to find?** When the calibrated baseline's held-out residual is within
//!    [`DiagnoseOptions::noise_tolerance`] of the noise, pooled and in every channel,
//!    control case and wind speed, the verdict is "nothing is missing".
//! 3. **Screening** (every candidate): the score statistic of adding the candidate to the
//!    current model with the nuisance re-optimized ([`fit::score_drop`]; one-sided where the
//!    absent value is a bound); the control delay's ticks by a short profile.
//! 4. **Refit** of the top candidates ([`DiagnoseOptions::top`]): effect and nuisance
//!    jointly by bounded Levenberg–Marquardt, the held-out residual by leaving one wind
//!    speed (or one control case) out ([`fit::held_out`]), robust intervals
//!    ([`fit::parameter_stats`]), confounding between candidates and with the nuisance.
//!    When the baseline at a first-step refit's nuisance values fits better than the
//!    calibration, the calibration had stopped short: it is fitted again from there and
//!    the ladder starts over, once. The best refit, when it stopped at
//!    its step limit, is fitted on to its tolerance before the step decides.
//! 5. **Acceptance** of the best refit by BIC (of the fit to all runs) when it is a
//!    significant held-out improvement over the current model,
//!    n_eff,ho · ln(RSS_ho,new / RSS_ho,cur) below
//!    −[`DiagnoseOptions::heldout_threshold`] (n_eff the Bartlett effective sample size of
//!    the held-out residual), ΔBIC < [`DiagnoseOptions::delta_bic_threshold`] on the fit to
//!    all runs, it explains at least [`DiagnoseOptions::min_share`] (half) of the current
//!    model's excess over the noise both held out and in the fit to all runs (or at
//!    least [`DiagnoseOptions::consistent_share`] and it lowers the held-out residual of
//!    enough held-out groups for a sign test, [`Consistency`]), and its
//!    parameters differ from their absent values ([`EffectTest`]: a robust Wald test, or the
//!    profile likelihood ratio of a whole-tick delay) at p below
//!    [`DiagnoseOptions::family_alpha`] over the step's candidates. The ladder goes on from
//!    the extended model while a further effect passes.
//! 6. **Verdict**: "missing: X (explains N % of the excess); the model is now at K× the
//!    noise", "nothing is missing", or "unexplained: the residual lives in …", with where
//!    the remaining residual lives ([`Location`]: channel, control case, wind speed,
//!    frequency band).

pub mod evaluate;
pub mod fit;
pub mod ladder;
pub mod modes;
pub mod nuisance;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::{Context, Result, bail, invalid, io_error};
use analysis::sysid;
use indicatif::{ProgressBar, ProgressStyle};
use measurements::{ProcessOptions, ReadOptions};
use plant::effects::Effect;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::channels::CHANNELS;
use analysis::sysid::LmOptions;
use evaluate::{EvalOptions, Evaluator, Model, rss};
use fit::{FittedParam, Layout, LmOutcome};

/// The verdict text when the calibrated baseline reaches the noise ceiling.
pub const NOTHING_MISSING: &str = "nothing is missing";
/// The start of the verdict text when no candidate accounts for the residual.
pub const UNEXPLAINED: &str = "unexplained";
/// The start of the verdict text when an effect is found.
pub const MISSING: &str = "missing";

/// Options of [`diagnose`].
#[derive(Debug, Clone)]
pub struct DiagnoseOptions {
    /// Candidate effects at their "absent" values (default: [`default_candidates`]).
    pub candidates: Vec<Effect>,
    /// Candidates refitted after each screening.
    pub top: usize,
    /// Finite-difference step of the screening, fraction of each bound range.
    pub screening_step: f64,
    /// The refits.
    pub lm: LmOptions,
    /// The calibration of the nuisance from the nominal model (40 steps: it starts far from
    /// its optimum, and every effect is ranked against it; with the refits' 10 it stopped
    /// short, and each refit's gain was mostly the calibration's unfinished descent).
    pub calibration_lm: LmOptions,
    /// How residuals are formed, and the nuisance priors.
    pub eval: EvalOptions,
    /// The model is at the noise floor when its held-out residual RMS is at most
    /// (1 + this) × the noise, pooled and in every channel, case and wind speed (0.10).
    pub noise_tolerance: f64,
    /// A candidate must lower the BIC of the fit to all runs by more than this (−10).
    pub delta_bic_threshold: f64,
    /// A candidate's held-out improvement n_eff,ho · ln(RSS_ho,new / RSS_ho,cur) must be
    /// below −this (10: as strong as the ΔBIC rule, on data the fit did not see).
    pub heldout_threshold: f64,
    /// A candidate must explain at least this share of the current model's excess over the
    /// noise (the calibrated baseline's at the first step, what the accepted effects left
    /// after), both of the fit to all runs and held out (0.5: a term that leaves most of
    /// the excess is not "the missing effect"; at 0.1 an outside effect was "found" as
    /// aero_stiffness explaining 13 %; a term that only mends the calibration's
    /// extrapolation to a held-out wind speed explains little of the fit's own excess).
    pub min_share: f64,
    /// A candidate that explains less than [`Self::min_share`] is still material when it
    /// explains at least this share (0.25), held out and in the fit, and improves the
    /// held-out prediction consistently: the residual of enough held-out groups falls that
    /// a one-sided sign test over the groups gives p < [`Self::consistency_alpha`] (with ten
    /// wind speeds, 9 of 10). On data the model cannot fit exactly (turbulence, the exact
    /// Theodorsen function), a weak real effect explains less than half of an excess that
    /// also holds that unmodellable floor, but it helps at every wind speed, where a stand-in
    /// for the floor helps at some and harms at others.
    pub consistent_share: f64,
    /// Significance of the sign test of [`Self::consistent_share`] (0.05).
    pub consistency_alpha: f64,
    /// Family-wise error rate of the presence test over one step's candidates: the added
    /// effect's parameters must differ from their absent values at p < this / candidates
    /// (Bonferroni; [`ModelScore::effect_test`]) (0.05).
    pub family_alpha: f64,
    /// Most effects the ladder adds.
    pub max_effects: usize,
    /// |correlation| above which two candidates' fits, or two parameters, are confounded.
    pub confounding: f64,
    /// Largest control delay searched, ticks.
    pub max_delay_ticks: u32,
    /// Significance of the Ljung–Box whiteness test.
    pub ljung_box_alpha: f64,
    /// Reader options.
    pub read: ReadOptions,
    /// Processing (the rig's).
    pub process: ProcessOptions,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Stop (with [`crate::Interrupted`]) before the next replay once this is set.
    pub interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            candidates: default_candidates(),
            top: 3,
            screening_step: 1e-2,
            lm: fit::lm_options(10),
            calibration_lm: fit::lm_options(40),
            eval: EvalOptions::default(),
            noise_tolerance: 0.10,
            delta_bic_threshold: -10.0,
            heldout_threshold: 10.0,
            min_share: 0.5,
            consistent_share: 0.25,
            consistency_alpha: 0.05,
            family_alpha: 0.05,
            max_effects: 3,
            confounding: 0.95,
            max_delay_ticks: 12,
            ljung_box_alpha: 0.01,
            read: ReadOptions::default(),
            process: ProcessOptions::default(),
            progress: false,
            interrupt: None,
        }
    }
}

/// The library's effects a fitter can search: every entry of [`plant::effects::library`]
/// except the turbulence level (a random input: its replay is not the measured
/// realization) and the sub-tick control timing (calibrated as the `law_timing` nuisance).
/// The control delay is searched by profile over whole ticks.
pub fn default_candidates() -> Vec<Effect> {
    plant::effects::library()
        .into_iter()
        .filter(|e| !matches!(e, Effect::Turbulence { .. } | Effect::ControlTiming { .. }))
        .collect()
}

/// The library effect called `name` (snake_case, [`Effect::name`]) at its absent value.
pub fn library_effect(name: &str) -> Result<Effect> {
    plant::effects::library()
        .into_iter()
        .find(|e| e.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = plant::effects::library().iter().map(|e| e.name()).collect();
            invalid!(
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
    /// Noise RMS of the channel (m or rad): measured, plus the model's timing resolution
    /// on the flap channels.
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

/// One part of the residual's excess over the noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Share {
    /// `alpha`, `I (none)`, `9.0 m/s`, `1.5–2.5 Hz`.
    pub label: String,
    /// Its share of the excess (Σ r² − its noise share), 0..1; negative: below the noise.
    pub share: f64,
    /// Its RMS over the noise.
    pub ratio: f64,
}

impl Share {
    /// The share as a percentage with `decimals` decimals, or `below the noise` for a part
    /// whose residual is under its expected noise (a negative share: it holds none of the
    /// excess).
    pub fn percent_text(&self, decimals: usize) -> String {
        if self.share < 0.0 {
            "below the noise".into()
        } else {
            format!("{:.decimals$}", 100.0 * self.share)
        }
    }
}

/// Whether the part `held` of a held-out residual holds more than twice the share of the
/// excess that the same part `fit` holds in the fit
/// ([`Location::predicted_worse_than_fitted`]).
fn held_out_only(held: &Share, fit: &Share) -> bool {
    fit.share < 0.5 * held.share
}

/// "12 %", or "below the noise" for a part under its expected noise.
fn percent(s: &Share) -> String {
    if s.share < 0.0 {
        s.percent_text(0)
    } else {
        format!("{} %", s.percent_text(0))
    }
}

/// Where a model's residual (held out, or in the fit) lives: its excess over the noise by
/// channel, control case, wind speed and frequency band, each list largest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Location {
    /// By channel.
    pub channels: Vec<Share>,
    /// By control case.
    pub cases: Vec<Share>,
    /// By wind speed.
    pub winds: Vec<Share>,
    /// By frequency band of the residual (Welch PSD per run and channel).
    pub bands: Vec<Share>,
}

impl Location {
    /// The four kinds of part with the prefix their label takes in a sentence.
    fn kinds(&self) -> [(&'static str, &[Share]); 4] {
        [
            ("channel ", &self.channels),
            ("case ", &self.cases),
            ("", &self.winds),
            ("", &self.bands),
        ]
    }

    /// "channel α (64 % of the excess, 3.10×), case I (none) (40 % …), 9.0 m/s (…), 1.5–2 Hz
    /// (…)": the largest part of each kind.
    pub fn summary(&self) -> String {
        self.kinds()
            .into_iter()
            .filter_map(|(what, v)| {
                v.first().filter(|s| s.share > 0.0).map(|s| {
                    format!(
                        "{what}{} ({:.0} % of the excess, {:.2}×)",
                        s.label,
                        100.0 * s.share,
                        s.ratio
                    )
                })
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// [`Self::summary`] of a held-out residual with each part's share in the fit `fit`:
    /// "9.0 m/s (69 % of the excess held out, 7.60×; 18 % in the fit, 2.49×; the fit's
    /// largest: 8.0 m/s, 24 %, 2.87×)", the fit's largest part of the kind given when the
    /// held-out one holds more than twice its share in the fit. With `fit` the same as
    /// `self` (no held-out split), [`Self::summary`].
    pub fn summary_with_fit(&self, fit: &Location) -> String {
        if fit == self {
            return self.summary();
        }
        self.tops_in(fit)
            .map(|(what, s, same, f)| {
                let mut in_fit = same.map_or_else(
                    || "not in the fit".to_string(),
                    |x| format!("{} in the fit, {:.2}×", percent(x), x.ratio),
                );
                // A part held out far above its share in the fit: the fit's own largest
                // part of that kind is where the model misses.
                if same.is_some_and(|x| held_out_only(s, x))
                    && let Some(t) = f.first().filter(|t| t.label != s.label && t.share > 0.0)
                {
                    in_fit.push_str(&format!(
                        "; the fit's largest: {}, {}, {:.2}×",
                        t.label,
                        percent(t),
                        t.ratio
                    ));
                }
                format!(
                    "{what}{} ({:.0} % of the excess held out, {:.2}×; {in_fit})",
                    s.label,
                    100.0 * s.share,
                    s.ratio
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Sentences on the largest held-out parts that hold less than half as large a share of
    /// the fit's excess (`fit`): the fit to every run matches them, the fits that leave a
    /// group out do not predict them. At the top wind speed, left out and predicted from
    /// slower ones, this is an extrapolation towards flutter, not a term the model lacks
    /// there.
    pub fn predicted_worse_than_fitted(&self, fit: &Location) -> Vec<String> {
        if fit == self {
            return Vec::new();
        }
        self.tops_in(fit)
            .filter_map(|(what, s, same, _)| {
                let x = same.filter(|x| held_out_only(s, x))?;
                Some(format!(
                    "{what}{} holds {:.0} % of the excess held out ({:.2}×) but {} of the \
                     fit's ({:.2}×): the fit to every run matches it, the fits that leave a \
                     group out do not predict it",
                    s.label,
                    100.0 * s.share,
                    s.ratio,
                    percent(x),
                    x.ratio
                ))
            })
            .collect()
    }

    /// For each kind with a part above the noise: its prefix, that largest part of `self`,
    /// the same part in `fit` (by label) and `fit`'s parts of the kind.
    fn tops_in<'a>(
        &'a self,
        fit: &'a Location,
    ) -> impl Iterator<Item = (&'static str, &'a Share, Option<&'a Share>, &'a [Share])> {
        self.kinds()
            .into_iter()
            .zip(fit.kinds())
            .filter_map(|((what, v), (_, f))| {
                let s = v.first().filter(|s| s.share > 0.0)?;
                Some((what, s, f.iter().find(|x| x.label == s.label), f))
            })
    }

    /// The largest ratio of any channel, case or wind speed.
    pub fn worst_ratio(&self) -> f64 {
        self.channels
            .iter()
            .chain(&self.cases)
            .chain(&self.winds)
            .map(|s| s.ratio)
            .fold(0.0, f64::max)
    }
}

/// A model of the ladder: its effects, fitted parameters and scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ModelScore {
    /// `nominal baseline`, `calibrated baseline`, `+ wake_shadowing`, ….
    pub label: String,
    /// The added effects with their fitted values.
    pub effects: Vec<Effect>,
    /// Nuisance values θ (relative), one per [`Diagnosis::nuisance_names`] entry.
    #[serde(default)]
    pub theta: Vec<f64>,
    /// Its parameters: the effects' then the nuisance ([`FittedParam::nuisance`]).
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
    /// Effective independent samples of the held-out residual.
    #[serde(default)]
    pub n_eff_heldout: f64,
    /// ΔBIC against the previous model of the ladder (0 for the baselines).
    pub delta_bic: f64,
    /// n_eff,ho · ln(RSS_ho / RSS_ho of the previous model) (0 for the baselines).
    #[serde(default)]
    pub heldout_stat: f64,
    /// Share of the previous model's held-out excess over the noise this step explains.
    #[serde(default)]
    pub explained_share: f64,
    /// Share of the previous model's excess in the fit to all runs this step explains.
    #[serde(default)]
    pub explained_share_train: f64,
    /// [`Self::explained_share`] held out over every group but the top wind speed, whose
    /// prediction from the slower ones is an extrapolation towards flutter.
    /// Reported only: no rule uses it. `None` unless the groups are three or more wind speeds.
    #[serde(default)]
    pub explained_share_without_top: Option<f64>,
    /// The test that the added effect is present (`None` for the baselines, or when its
    /// covariance is singular).
    #[serde(default)]
    pub effect_test: Option<EffectTest>,
    /// How many held-out groups this step improves (`None` for the baselines).
    #[serde(default)]
    pub consistency: Option<Consistency>,
    /// √(RSS/N) of the train residual (1: the noise ceiling).
    pub train_ratio: f64,
    /// √(RSS/N) held out.
    pub heldout_ratio: f64,
    /// Fraction of (run, channel) residuals that pass Ljung–Box.
    pub white_fraction: f64,
    /// Held-out residual within the noise tolerance, pooled and in every channel, case and
    /// wind speed.
    pub within_noise: bool,
    /// The worst held-out run or channel: (what, ratio to the noise).
    pub worst: (String, f64),
    /// Where the held-out residual lives.
    #[serde(default)]
    pub location: Location,
    /// Where the fit's own residual lives (every run in the fit). Beside [`Self::location`]
    /// it tells a part the model cannot fit from one it fits but does not predict from the
    /// other groups ([`Location::predicted_worse_than_fitted`]).
    #[serde(default)]
    pub location_fit: Location,
    /// Per run.
    pub runs: Vec<RunScore>,
    /// Per operating point.
    pub operating_points: Vec<OperatingScore>,
    /// Largest |frequency error| of a deck mode over the operating points, % (null: no mode
    /// identified).
    pub max_freq_error_pct: Option<f64>,
    /// Largest |damping-ratio error| of a deck mode over the operating points.
    pub max_damping_error: Option<f64>,
    /// LM iterations (0 for the nominal baseline).
    pub iterations: usize,
    /// The fit ended at its tolerance, a bound or a step too small to move, not at its
    /// iteration limit ([`DiagnoseOptions::lm`], [`DiagnoseOptions::calibration_lm`]); the
    /// nominal baseline has no fit and counts as converged. A fit that stopped at its limit
    /// reports the values where it stopped, and its reason says so ([`refit_reason`]).
    #[serde(default = "converged_by_default")]
    pub converged: bool,
}

/// [`ModelScore::converged`] of a diagnosis written before the field existed.
fn converged_by_default() -> bool {
    true
}

/// The test that an added effect is present: its parameters against their absent values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectTest {
    /// `Wald` (the robust covariance, F(k, runs − 1)) or `profile likelihood ratio` (a
    /// whole-tick parameter, χ²₁ on the RSS scaled to effective samples).
    pub kind: String,
    /// The statistic.
    pub statistic: f64,
    /// Parameters tested.
    pub dof: usize,
    /// Its p-value.
    pub p_value: f64,
}

/// How consistently a step improves the held-out prediction: each held-out group (a wind
/// speed or a control case left out of the fit) counts once, whatever its length, so the
/// test's sample size is the number of groups, not of residual samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Consistency {
    /// Held-out groups whose residual the step lowers.
    pub improved: usize,
    /// Held-out groups.
    pub groups: usize,
    /// The one-sided sign test's p-value of `improved` of `groups`
    /// (`analysis::sysid::robust::sign_test_p`).
    pub p_value: f64,
}

/// A candidate's screening result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Screening {
    /// Effect name.
    pub effect: String,
    /// Its physical meaning.
    pub meaning: String,
    /// Its coordinates.
    pub parameters: Vec<String>,
    /// Score-statistic drop of the RSS with the nuisance re-optimized (a profile's drop for
    /// an integer parameter).
    pub predicted_drop: f64,
    /// The drop as a fraction of the current model's excess over the noise.
    pub explained_fraction: f64,
    /// ‖J_j‖ of each coordinate at the absent values (0: no first-order effect).
    pub sensitivity: Vec<f64>,
    /// The predicted coordinate values.
    pub predicted: Vec<f64>,
    /// Ladder step at which it was screened (0: against the calibrated baseline).
    #[serde(default)]
    pub step: usize,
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
    /// The calibrated baseline reaches the noise ceiling.
    NothingMissing,
    /// This effect (the first of the ladder) accounts for the residual.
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
    /// `compare`'s verdict on the nominal model (every channel with signal of every run at
    /// the noise ceiling, `crate::residual`): when true the verdict is "nothing is missing".
    #[serde(default)]
    pub nominal_at_ceiling: bool,
    /// The nuisance parameters calibrated (θ order of [`ModelScore::theta`]).
    #[serde(default)]
    pub nuisance_names: Vec<String>,
    /// The calibrated nuisance values with robust intervals.
    #[serde(default)]
    pub calibration: Vec<nuisance::Calibrated>,
    /// Every candidate of every ladder step, by step then predicted drop.
    pub screening: Vec<Screening>,
    /// The refitted candidates of every step, each step by ΔBIC (smallest first).
    pub refits: Vec<ModelScore>,
    /// Candidate pairs whose fits explain the same residual.
    pub confounded: Vec<Confounding>,
    /// The effects accepted, in ladder order.
    #[serde(default)]
    pub found_effects: Vec<String>,
    /// The decision.
    pub verdict: Verdict,
    /// The decision as a sentence.
    pub verdict_text: String,
    /// Why (the numbers behind the verdict).
    pub reasons: Vec<String>,
    /// Nominal baseline, calibrated baseline, then each accepted model.
    pub ladder: Vec<ModelScore>,
    /// Simulated runs.
    pub simulations: usize,
    /// Wall time, s.
    pub elapsed_s: f64,
}

fn mean_sq(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64
}

/// Frequency bands of [`Location::bands`], Hz (the last one ends at the Nyquist frequency).
const BAND_EDGES_HZ: [f64; 10] = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 10.0];

fn shares(mut v: Vec<(String, f64, f64)>) -> Vec<Share> {
    // (label, Σ r², expected noise Σ)
    let total: f64 = v.iter().map(|(_, s, n)| (s - n).max(0.0)).sum();
    v.sort_by(|a, b| (b.1 - b.2).total_cmp(&(a.1 - a.2)));
    v.into_iter()
        .map(|(label, s, n)| Share {
            label,
            share: if total > 0.0 { (s - n) / total } else { 0.0 },
            ratio: if n > 0.0 { (s / n).sqrt() } else { f64::NAN },
        })
        .collect()
}

/// Where the residual `res` (every run, run order) lives ([`Location`]).
pub fn locate(ev: &Evaluator, res: &[Vec<f64>]) -> Location {
    let mut ch = vec![(0.0, 0.0); CHANNELS.len()];
    let mut cases: Vec<(String, f64, f64)> = Vec::new();
    let mut winds: Vec<(String, f64, f64)> = Vec::new();
    let nb = BAND_EDGES_HZ.len();
    let mut bands = vec![(0.0, 0.0); nb];
    let add = |v: &mut Vec<(String, f64, f64)>, label: String, s: f64, n: f64| {
        if let Some(e) = v.iter_mut().find(|e| e.0 == label) {
            e.1 += s;
            e.2 += n;
        } else {
            v.push((label, s, n));
        }
    };
    for (i, r) in ev.runs.iter().enumerate() {
        let x = &res[i];
        if x.len() != r.len() {
            continue;
        }
        let s: f64 = x.iter().map(|v| v * v).sum();
        let n = (r.len() - ev.drift_dof(i)) as f64;
        add(&mut cases, r.control.clone(), s, n);
        add(&mut winds, format!("{:.1} m/s", r.wind_mps), s, n);
        let nyq = 0.5 / r.dt_s;
        for (c, &k) in r.channels.iter().enumerate() {
            let xc = &x[c * r.n..(c + 1) * r.n];
            let sc: f64 = xc.iter().map(|v| v * v).sum();
            let dof = if k < crate::channels::FIRST_FLAP_CHANNEL {
                ev.options.drift_degree.map_or(0, |d| d + 1)
            } else {
                0
            };
            ch[k].0 += sc;
            ch[k].1 += (r.n - dof.min(r.n)) as f64;
            if let Ok(p) = sysid::welch(xc, r.dt_s, r.n.clamp(8, 2048)) {
                let df = p.df_hz();
                for (f, v) in p.freq_hz.iter().zip(&p.psd) {
                    let b = BAND_EDGES_HZ.iter().rposition(|e| *f >= *e).unwrap_or(0);
                    bands[b].0 += v * df * r.n as f64;
                }
                for b in 0..nb {
                    let hi = if b + 1 < nb {
                        BAND_EDGES_HZ[b + 1].min(nyq)
                    } else {
                        nyq
                    };
                    let w = (hi - BAND_EDGES_HZ[b]).max(0.0);
                    bands[b].1 += w / nyq * r.n as f64;
                }
            }
        }
    }
    let channels = shares(
        ch.iter()
            .enumerate()
            .filter(|(_, v)| v.1 > 0.0)
            .map(|(k, v)| (CHANNELS[k].to_string(), v.0, v.1))
            .collect(),
    );
    let bands = shares(
        (0..nb)
            .filter(|&b| bands[b].1 > 0.0)
            .map(|b| {
                let label = if b + 1 < nb {
                    format!("{}–{} Hz", BAND_EDGES_HZ[b], BAND_EDGES_HZ[b + 1])
                } else {
                    format!("above {} Hz", BAND_EDGES_HZ[b])
                };
                (label, bands[b].0, bands[b].1)
            })
            .collect(),
    );
    Location {
        channels,
        cases: shares(cases),
        winds: shares(winds),
        bands,
    }
}

/// A model's excess over the noise (RSS − N), of the fit to all runs and held out.
#[derive(Debug, Clone, Copy)]
struct Excess {
    train: f64,
    heldout: f64,
}

impl Excess {
    /// The excess of `base` over `noise_rss` (never below 0).
    fn of(base: &ModelScore, noise_rss: f64) -> Self {
        Self {
            train: (base.rss_train - noise_rss).max(0.0),
            heldout: (base.rss_heldout - noise_rss).max(0.0),
        }
    }
}

/// What a model is scored against: the previous model of the ladder.
#[derive(Debug, Clone)]
struct Reference {
    rss_train: f64,
    rss_heldout: f64,
    /// Held-out RSS of each held-out group ([`Evaluator::groups`]).
    group_rss_heldout: Vec<f64>,
    /// The reference model's excess over the noise (RSS − N).
    excess: Excess,
    /// Coordinates added over the reference.
    k_added: usize,
}

/// Scores a model from its fit and held-out residuals (every run, run order).
fn score(
    ev: &Evaluator,
    label: String,
    layout: &Layout,
    train: &LmOutcome,
    ho: &fit::HeldOut,
    reference: Option<Reference>,
    opts: &DiagnoseOptions,
) -> Result<ModelScore> {
    let heldout = ho.residual.as_slice();
    let all = ev.all_runs();
    let n = ev.len();
    let n_eff = fit::effective_samples(ev, &all, &train.residual)?;
    let n_eff_heldout = fit::effective_samples(ev, &all, heldout)?;
    let stats = if layout.is_empty() {
        None
    } else {
        Some(fit::parameter_stats(layout, train, n, n_eff, &ho.points)?)
    };
    let effect_test = presence_test(layout, stats.as_ref(), reference.as_ref());
    let (parameters, correlation) = stats.map_or_else(
        || (Vec::new(), Vec::new()),
        |st| (st.params, st.correlation),
    );
    let correlated_parameters = correlated_pairs(&parameters, &correlation, opts);
    let rss_heldout = rss(heldout);
    let share = |before: f64, after: f64, excess: f64| {
        if excess > 0.0 {
            (before - after) / excess
        } else {
            0.0
        }
    };
    let consistency = consistency_of(ev, heldout, reference.as_ref())?;
    let explained_share_without_top = without_top(ev, heldout, reference.as_ref());
    let (delta_bic, heldout_stat, explained_share, explained_share_train) = match &reference {
        Some(rf) if rf.k_added > 0 => (
            fit::delta_bic(train.rss, rf.rss_train, n_eff, rf.k_added)?,
            n_eff_heldout * (rss_heldout / rf.rss_heldout).ln(),
            share(rf.rss_heldout, rss_heldout, rf.excess.heldout),
            share(rf.rss_train, train.rss, rf.excess.train),
        ),
        _ => (0.0, 0.0, 0.0, 0.0),
    };
    let keys =
        crate::compare::operating_points(ev.runs.iter().map(|r| (r.control.as_str(), r.wind_mps)));
    let (runs, white, mut worst) = run_scores(ev, &keys, train, heldout, opts)?;
    let location = locate(ev, heldout);
    for s in &location.channels {
        if s.ratio > worst.1 {
            worst = (format!("channel {}", s.label), s.ratio);
        }
    }
    let operating_points = operating_scores(ev, &keys, &runs, train, heldout);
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
    let heldout_ratio = (rss_heldout / n.max(1) as f64).sqrt();
    let tol = 1.0 + opts.noise_tolerance;
    let model = layout.model(&train.p)?;
    Ok(ModelScore {
        label,
        effects: model.effects,
        theta: model.theta,
        parameters,
        correlation,
        correlated_parameters,
        rss_train: train.rss,
        rss_heldout,
        n,
        n_eff,
        n_eff_heldout,
        delta_bic,
        heldout_stat,
        explained_share,
        explained_share_train,
        explained_share_without_top,
        effect_test,
        consistency,
        train_ratio: (train.rss / n.max(1) as f64).sqrt(),
        heldout_ratio,
        white_fraction: white.0 as f64 / white.1.max(1) as f64,
        within_noise: heldout_ratio <= tol && location.worst_ratio() <= tol,
        worst,
        location,
        location_fit: locate(ev, &train.residual),
        runs,
        operating_points,
        max_freq_error_pct,
        max_damping_error,
        iterations: train.iterations,
        converged: train.converged,
    })
}

/// The Wald test of the coordinates a model added over its reference against their absent
/// values (`None` without a reference, without added coordinates or without statistics).
fn presence_test(
    layout: &Layout,
    stats: Option<&fit::ParamStats>,
    reference: Option<&Reference>,
) -> Option<EffectTest> {
    match (stats, reference) {
        (Some(st), Some(rf)) if rf.k_added > 0 => {
            let new = layout.last_effect_coords();
            st.wald(&layout.start(), &new)
                .map(|(statistic, p_value)| EffectTest {
                    kind: "Wald".into(),
                    statistic,
                    dof: new.len(),
                    p_value,
                })
        }
        _ => None,
    }
}

/// The held-out share of the reference's excess that `heldout` explains over every group but
/// the top wind speed: Σ_g (RSS_ref,g − RSS_g) / Σ_g (RSS_ref,g − noise_g) over those groups,
/// noise_g the group's expected noise RSS. `None` without a reference, without added
/// coordinates, with groups that are not wind speeds, with fewer than three, or without
/// excess left.
fn without_top(ev: &Evaluator, heldout: &[Vec<f64>], reference: Option<&Reference>) -> Option<f64> {
    let rf = reference.filter(|rf| rf.k_added > 0)?;
    if ev.groups.len() < 3 || held_out_by(ev) != "wind speed" {
        return None;
    }
    let top = (0..ev.runs.len())
        .max_by(|&a, &b| ev.runs[a].wind_mps.total_cmp(&ev.runs[b].wind_mps))
        .map(|i| ev.runs[i].group)?;
    let mut noise = vec![0.0; ev.groups.len()];
    for (i, run) in ev.runs.iter().enumerate() {
        noise[run.group] += run_noise_rss(ev, i);
    }
    share_without(&rf.group_rss_heldout, &group_rss(ev, heldout), &noise, top)
}

/// Σ_g (before_g − after_g) / Σ_g (before_g − noise_g) over the groups g other than `skip`
/// (per-group RSS before and after a step, and the noise RSS expected); `None` when that
/// excess is not positive.
fn share_without(before: &[f64], after: &[f64], noise: &[f64], skip: usize) -> Option<f64> {
    let (gain, excess) = (0..before.len())
        .filter(|&g| g != skip)
        .fold((0.0, 0.0), |(gain, excess), g| {
            (gain + before[g] - after[g], excess + before[g] - noise[g])
        });
    (excess > 0.0).then(|| gain / excess)
}

/// How many held-out groups the model's held-out residual `heldout` improves over the
/// reference's, with the one-sided sign test's p-value (`None` without a reference, without
/// added coordinates or with one group).
fn consistency_of(
    ev: &Evaluator,
    heldout: &[Vec<f64>],
    reference: Option<&Reference>,
) -> Result<Option<Consistency>> {
    Ok(match reference {
        Some(rf) if rf.k_added > 0 && ev.groups.len() > 1 => {
            let now = group_rss(ev, heldout);
            let improved = now
                .iter()
                .zip(&rf.group_rss_heldout)
                .filter(|(a, b)| a < b)
                .count();
            Some(Consistency {
                improved,
                groups: now.len(),
                p_value: sysid::robust::sign_test_p(improved, now.len())?,
            })
        }
        _ => None,
    })
}

/// Parameter pairs correlated beyond `opts.confounding` (two nuisance parameters) or 0.9
/// (any other pair).
fn correlated_pairs(
    parameters: &[FittedParam],
    correlation: &[Vec<f64>],
    opts: &DiagnoseOptions,
) -> Vec<(String, String, f64)> {
    let mut out = Vec::new();
    for i in 0..parameters.len() {
        for j in i + 1..parameters.len() {
            let both_nuisance = parameters[i].nuisance && parameters[j].nuisance;
            let limit = if both_nuisance {
                opts.confounding
            } else {
                0.9f64.min(opts.confounding)
            };
            if correlation[i][j].abs() > limit {
                out.push((
                    parameters[i].name.clone(),
                    parameters[j].name.clone(),
                    correlation[i][j],
                ));
            }
        }
    }
    out
}

/// Per run: the train and held-out residual ratios, each channel's RMS, fit % and
/// whiteness; with the (white, tested) channel counts and the worst run.
#[allow(clippy::type_complexity)]
fn run_scores(
    ev: &Evaluator,
    keys: &[(String, f64)],
    train: &LmOutcome,
    heldout: &[Vec<f64>],
    opts: &DiagnoseOptions,
) -> Result<(Vec<RunScore>, (usize, usize), (String, f64))> {
    let mut runs = Vec::new();
    let mut white = (0usize, 0usize);
    let mut worst = (String::new(), 0.0f64);
    for (i, r) in ev.runs.iter().enumerate() {
        let (tr, ho) = (&train.residual[i], &heldout[i]);
        let mut channels = Vec::new();
        for (c, &k) in r.channels.iter().enumerate() {
            let (a, b) = (&tr[c * r.n..(c + 1) * r.n], &ho[c * r.n..(c + 1) * r.n]);
            let s = r.noise_rms[c];
            let (rt, rh) = (mean_sq(a).sqrt() * s, mean_sq(b).sqrt() * s);
            let sq = (r.n as f64).sqrt();
            // ‖y − ȳ‖ of the channel
            let dev = r.nominal[k].signal_std * sq;
            let lb = sysid::residual::ljung_box(a, sysid::residual::default_lags(r.n), 0)
                .with_context(|| format!("run `{}` {}", r.id, CHANNELS[k]))?;
            let is_white = lb.is_white(opts.ljung_box_alpha);
            white.0 += usize::from(is_white);
            white.1 += 1;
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
    Ok((runs, white, worst))
}

/// Per operating point (case and wind speed, in the order of `keys`): the pooled residual
/// ratios, the mean fit % per channel and the modal errors.
fn operating_scores(
    ev: &Evaluator,
    keys: &[(String, f64)],
    runs: &[RunScore],
    train: &LmOutcome,
    heldout: &[Vec<f64>],
) -> Vec<OperatingScore> {
    let pairs: Vec<_> = ev
        .runs
        .par_iter()
        .zip(heldout)
        .map(|(r, ho)| modes::run_pairs(r, ho))
        .collect();
    keys.iter()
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
        .collect()
}

/// The current model of the ladder.
#[derive(Debug, Clone)]
struct Current {
    layout: Layout,
    fit: LmOutcome,
    heldout: Vec<Vec<f64>>,
    score: ModelScore,
}

impl Current {
    /// `fit` of `layout`, held out ([`fit::held_out`]) and scored against `reference`
    /// (`None`: a calibration, scored on its own).
    fn scored(
        ev: &Evaluator,
        label: String,
        layout: Layout,
        fit: LmOutcome,
        reference: Option<Reference>,
        opts: &DiagnoseOptions,
    ) -> Result<Self> {
        let heldout = fit::held_out(ev, &layout, &fit)?;
        let score = score(ev, label, &layout, &fit, &heldout, reference, opts)?;
        Ok(Self {
            layout,
            fit,
            heldout: heldout.residual,
            score,
        })
    }

    fn model(&self) -> Result<Model> {
        self.layout.model(&self.fit.p)
    }

    /// Σ r² of the held-out residual.
    fn rss_heldout(&self) -> f64 {
        rss(&self.heldout)
    }
}

/// Σ r² of the residuals `r` (every run, run order) within each held-out group.
fn group_rss(ev: &Evaluator, r: &[Vec<f64>]) -> Vec<f64> {
    let mut out = vec![0.0; ev.groups.len()];
    for (run, res) in ev.runs.iter().zip(r) {
        out[run.group] += res.iter().map(|v| v * v).sum::<f64>();
    }
    out
}

fn stage(ev: &Evaluator, msg: &str) {
    if let Some(pb) = &ev.progress {
        pb.set_message(msg.to_string());
    }
}

fn flat(r: &[Vec<f64>]) -> Vec<f64> {
    r.iter().flatten().copied().collect()
}

/// `m` with the law's sub-tick timing (the `law_timing` nuisance) at 0: the screening's short
/// profile of the control delay runs over whole ticks of the law as it is written (the
/// refit's profile fits the timing at each tick, [`fit::profile_ticks`]).
fn whole_ticks(ev: &Evaluator, mut m: Model) -> Model {
    if let Some(k) = ev.nuisance_index(nuisance::NuisanceKind::LawTiming)
        && k < m.theta.len()
    {
        m.theta[k] = 0.0;
    }
    m
}

/// The control delay's whole-tick parameter, as its fits name it.
const CONTROL_DELAY_TICKS: &str = "control_delay.ticks";

/// Expected Σ r² of pure noise: every residual sample less the drift profile's.
fn noise_rss(ev: &Evaluator) -> f64 {
    (0..ev.runs.len()).map(|i| run_noise_rss(ev, i)).sum()
}

/// The noise RSS expected of run `i`'s residual: its samples less the drift's degrees of
/// freedom (the residual is in units of the noise).
fn run_noise_rss(ev: &Evaluator, i: usize) -> f64 {
    ev.runs[i].len().saturating_sub(ev.drift_dof(i)) as f64
}

fn label_of(effects: &[Effect]) -> String {
    let names: Vec<&str> = effects.iter().map(|e| e.name()).collect();
    format!("+ {}", names.join(" + "))
}

/// The nominal baseline (every nuisance at 0) and the calibrated one.
fn calibrate(ev: &Evaluator, opts: &DiagnoseOptions) -> Result<(ModelScore, Current)> {
    let all = ev.all_runs();
    stage(ev, "nominal baseline");
    let res = ev.residuals(&all, &Model::default())?;
    let nominal_fit = LmOutcome {
        p: Vec::new(),
        rss: rss(&res),
        cost: rss(&res),
        residual: res.clone(),
        jacobian: Vec::new(),
        iterations: 0,
        converged: true,
    };
    // Without coordinates there is nothing to hold out: the residual is its own prediction.
    let nominal_ho = fit::HeldOut {
        residual: res,
        points: Vec::new(),
    };
    let empty = Layout::new(&[], &ev.fit_priors(), &[], false);
    let nominal = score(
        ev,
        "nominal baseline".into(),
        &empty,
        &nominal_fit,
        &nominal_ho,
        None,
        opts,
    )?;
    // The priors weigh against the data as N / n_eff more samples than a white residual
    // would count (evaluate::Evaluator::fit_priors).
    let _ = ev
        .prior_weight
        .set((nominal.n as f64 / nominal.n_eff.max(1.0)).max(1.0));
    let layout = Layout::new(&[], &ev.fit_priors(), &[], true);
    if layout.is_empty() {
        let mut s = nominal.clone();
        s.label = "calibrated baseline".into();
        return Ok((
            nominal,
            Current {
                layout,
                fit: nominal_fit,
                heldout: nominal_ho.residual,
                score: s,
            },
        ));
    }
    stage(ev, "calibrating the nuisance");
    let start = layout.start();
    Ok((nominal, calibrated(ev, layout, &start, opts)?))
}

/// The calibration's fit of the nuisance coordinates `layout` from `p0`, held out and scored.
fn calibrated(
    ev: &Evaluator,
    layout: Layout,
    p0: &[f64],
    opts: &DiagnoseOptions,
) -> Result<Current> {
    let fit = fit::levenberg_marquardt(ev, &ev.all_runs(), &layout, p0, &opts.calibration_lm)?;
    Current::scored(ev, "calibrated baseline".into(), layout, fit, None, opts)
}

/// A better calibration found through the first step's refits, with the reason: the
/// calibration is a local fit, and a refit moves the nuisance with its effect. When the
/// baseline (the effect left out) at a refit's nuisance values costs less than the
/// calibration by at least [`RECALIBRATION_GAIN`] of the calibration's excess over the
/// noise, the calibration had stopped in a poorer basin; it is fitted again from there
/// and the ladder starts again from it. `None`: no refit's nuisance does better.
fn recalibration(
    ev: &Evaluator,
    cal: &Current,
    fits: &[Refit],
    opts: &DiagnoseOptions,
) -> Result<Option<(Current, String)>> {
    let all = ev.all_runs();
    let layout = &cal.layout;
    let costs: Vec<(f64, f64, Vec<f64>, &str)> = fits
        .par_iter()
        .filter(|f| f.current.score.theta.len() == layout.len())
        .map(|f| {
            let p = layout.clamp(&f.current.score.theta);
            let r = rss(&ev.residuals(&all, &layout.model(&p)?)?);
            Ok((r + layout.prior_cost(&p), r, p, f.name.as_str()))
        })
        .collect::<Result<_>>()?;
    let excess = cal.fit.cost - noise_rss(ev);
    let Some((cost, rss_there, p, name)) = costs.into_iter().min_by(|a, b| a.0.total_cmp(&b.0))
    else {
        return Ok(None);
    };
    if !(excess > 0.0 && cal.fit.cost - cost >= RECALIBRATION_GAIN * excess) {
        return Ok(None);
    }
    stage(
        ev,
        &format!("calibrating again from the {name} refit's nuisance"),
    );
    let new = calibrated(ev, layout.clone(), &p, opts)?;
    if !(new.fit.cost < cal.fit.cost) {
        return Ok(None);
    }
    let mut why = format!(
        "calibrated again: the nuisance values of the refit with {name}, without {name}, fit \
         the campaign better than the first calibration did (residual {:.2}× → {:.2}× the \
         noise), so that calibration had stopped in a poorer minimum; the new one, from those \
         values, ends at {:.2}× and the ladder starts from it",
        cal.score.train_ratio,
        (rss_there / cal.score.n.max(1) as f64).sqrt(),
        new.score.train_ratio
    );
    let moved = moved_beyond_intervals(
        &calibration_of(&cal.score, &ev.priors),
        &calibration_of(&new.score, &ev.priors),
    );
    if !moved.is_empty() {
        why.push_str(&format!(
            "; moved beyond both calibrations' intervals: {} (those intervals are local)",
            moved.join(", ")
        ));
    }
    Ok(Some((new, why)))
}

/// The nuisance values of calibration `old` that `new` moved by more than either one's
/// 95 % interval, as "heave_mass -39.92 % → +16.90 %".
fn moved_beyond_intervals(
    old: &[nuisance::Calibrated],
    new: &[nuisance::Calibrated],
) -> Vec<String> {
    new.iter()
        .filter_map(|n| {
            let o = old.iter().find(|o| o.name == n.name)?;
            let kind = nuisance::NuisanceKind::named(&n.name)?;
            ((n.theta - o.theta).abs() > n.ci95.max(o.ci95))
                .then(|| format!("{} {} → {}", n.name, kind.show(o.theta), kind.show(n.theta)))
        })
        .collect()
}

/// The share of the calibration's excess over the noise that a refit's nuisance values
/// must take off the baseline for the calibration to be fitted again from them
/// ([`recalibration`]): well above the fit's own tolerance (3·10⁻⁴ of the cost), so that a
/// calibration stopped a little short of its minimum is not redone for nothing.
const RECALIBRATION_GAIN: f64 = 0.05;

/// Screens `cand` against the current model (module documentation, step 3).
fn screen(
    ev: &Evaluator,
    cur: &Current,
    cand: &Effect,
    step: usize,
    opts: &DiagnoseOptions,
) -> Result<Screening> {
    let all = ev.all_runs();
    let r = flat(&cur.fit.residual);
    let excess = (cur.fit.rss - noise_rss(ev)).max(0.0);
    let base = cur.model()?;
    let mk = |drop: f64, sens: Vec<f64>, predicted: Vec<f64>, params: Vec<String>| Screening {
        effect: cand.name().to_string(),
        meaning: cand.meaning().to_string(),
        parameters: params,
        predicted_drop: drop,
        explained_fraction: if excess > 0.0 { drop / excess } else { 0.0 },
        sensitivity: sens,
        predicted,
        step,
    };
    if fit::is_integer(cand) {
        let base = whole_ticks(ev, base);
        // A short profile: one and two ticks.
        let mut best = (0.0f64, 0.0f64);
        for t in 1..=2u32.min(opts.max_delay_ticks) {
            let mut m = base.clone();
            m.effects.push(Effect::ControlDelay { ticks: t });
            let v = rss(&ev.residuals(&all, &m)?);
            if cur.fit.rss - v > best.0 {
                best = (cur.fit.rss - v, f64::from(t));
            }
        }
        return Ok(mk(
            best.0,
            vec![best.0.sqrt()],
            vec![best.1],
            vec![format!("{}.ticks", cand.name())],
        ));
    }
    let mut effects: Vec<Effect> = cur.score.effects.clone();
    effects.push(cand.clone());
    let layout = Layout::new(&effects, &ev.fit_priors(), &cur.score.theta, true);
    let p = layout.start();
    let new = layout.last_effect_coords();
    let jn: Vec<Vec<f64>> = new
        .par_iter()
        .map(|&j| -> Result<Vec<f64>> {
            let h = layout.step(j, &p, opts.screening_step);
            let mut q = p.clone();
            q[j] += h;
            let rq = flat(&ev.residuals(&all, &layout.model(&q)?)?);
            Ok(rq.iter().zip(&r).map(|(a, b)| (a - b) / h).collect())
        })
        .collect::<Result<_>>()?;
    let one_sided: Vec<i8> = new
        .iter()
        .map(|&j| {
            let s = &layout.specs[j];
            if p[j] <= s.lower {
                1
            } else if p[j] >= s.upper {
                -1
            } else {
                0
            }
        })
        .collect();
    let po: Vec<f64> = (0..cur.layout.len())
        .map(|j| cur.layout.prior_precision(j))
        .collect();
    let go_prior: Vec<f64> = po.iter().zip(&cur.fit.p).map(|(w, v)| w * v).collect();
    let (drop, delta) = fit::score_drop(&jn, &one_sided, &cur.fit.jacobian, &po, &go_prior, &r);
    Ok(mk(
        drop,
        jn.iter()
            .map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt())
            .collect(),
        new.iter().zip(&delta).map(|(&j, d)| p[j] + d).collect(),
        new.iter().map(|&j| layout.name(j)).collect(),
    ))
}

/// A refit of the current model plus `cand`, scored against it.
struct Refit {
    current: Current,
    name: String,
}

impl Refit {
    /// The refit of `cand`: its layout, fit, held-out residuals and score.
    fn of(
        cand: &Effect,
        layout: Layout,
        fit: LmOutcome,
        heldout: Vec<Vec<f64>>,
        score: ModelScore,
    ) -> Self {
        Self {
            current: Current {
                layout,
                fit,
                heldout,
                score,
            },
            name: cand.name().into(),
        }
    }
}

/// The reference a refit of `cur` plus `k_added` coordinates is scored against.
fn reference_of(ev: &Evaluator, cur: &Current, k_added: usize) -> Reference {
    Reference {
        rss_train: cur.fit.rss,
        rss_heldout: cur.rss_heldout(),
        group_rss_heldout: group_rss(ev, &cur.heldout),
        excess: Excess::of(&cur.score, noise_rss(ev)),
        k_added,
    }
}

/// [`refit`] of the integer control delay: a profile over whole ticks (the law's sub-tick
/// timing fitted at each), the rest refitted at the best, each held-out group predicted at the
/// tick its own training groups prefer.
fn refit_control_delay(
    ev: &Evaluator,
    cur: &Current,
    cand: &Effect,
    mut effects: Vec<Effect>,
    opts: &DiagnoseOptions,
) -> Result<Option<Refit>> {
    let all = ev.all_runs();
    let priors = ev.fit_priors();
    let timing = ev.nuisance_index(nuisance::NuisanceKind::LawTiming);
    let mut prof = fit::profile_ticks(
        ev,
        &effects,
        &priors,
        &cur.score.theta,
        &cur.fit,
        timing,
        opts.max_delay_ticks,
        &opts.lm,
    )?;
    if prof[fit::lowest_tick(&prof)].ticks == 0 {
        return Ok(None);
    }
    // The profile fits the timing alone; the rest of the nuisance stays where the current
    // fit put it, which made up for the missing delay. So the whole ticks are chosen by full
    // refits (every nuisance and effect parameter) near the profile's best
    // ([`fit::refine_ticks`]). (On the test set's replicate the timing-only profile chose 1
    // tick with the timing at its bound; the full refits choose 2, the first draw's latency.)
    let mut fits = fit::refine_ticks(&mut prof, |p: &fit::TickPoint| {
        let mut e = effects.clone();
        e.push(Effect::ControlDelay { ticks: p.ticks });
        let layout = Layout::new(&e, &priors, &p.theta, true);
        let f = fit::levenberg_marquardt(ev, &all, &layout, &layout.start(), &opts.lm)?;
        let point = fit::TickPoint {
            ticks: p.ticks,
            residual: f.residual.clone(),
            cost: f.cost,
            theta: layout.model(&f.p)?.theta,
        };
        Ok((point, (layout, f)))
    })?;
    let costs: Vec<f64> = prof.iter().map(|p| p.cost).collect();
    let best = fit::lowest_tick(&prof);
    let ticks = prof[best].ticks;
    if ticks == 0 {
        return Ok(None);
    }
    effects.push(Effect::ControlDelay { ticks });
    let (layout, f) = fits[best].take().context("the best tick was refitted")?;
    let mut ho = fit::held_out(ev, &layout, &f)?;
    predict_at_own_ticks(ev, &prof, best, &mut ho);
    let mut s = score(
        ev,
        label_of(&effects),
        &layout,
        &f,
        &ho,
        Some(reference_of(ev, cur, 1)),
        opts,
    )?;
    // The profile interval: ticks whose cost, scaled to effective samples, is within
    // χ²₁(95 %) = 3.84 of the best.
    let scale = s.n_eff / s.n.max(1) as f64;
    let inside: Vec<&fit::TickPoint> = prof
        .iter()
        .filter(|p| (p.cost - costs[best]) * scale <= 3.84)
        .collect();
    // The profile starts at 0 ticks (the current model).
    let lr = ((costs[0] - costs[best]) * scale).max(0.0);
    s.effect_test = Some(EffectTest {
        kind: "profile likelihood ratio".into(),
        statistic: lr,
        dof: 1,
        p_value: sysid::robust::chi2_survival(lr, 1)?,
    });
    if let Some(k) = timing
        && let Some(c) = tick_timing_correlation(&inside, k)
    {
        s.correlated_parameters.push((
            CONTROL_DELAY_TICKS.into(),
            format!("nuisance.{}", priors[k].kind.name()),
            c,
        ));
    }
    let inside: Vec<u32> = inside.iter().map(|p| p.ticks).collect();
    let last = prof.last().map_or(ticks, |p| p.ticks);
    s.parameters
        .insert(0, delay_param(ticks, &inside, last, opts.max_delay_ticks));
    Ok(Some(Refit::of(cand, layout, f, ho.residual, s)))
}

/// A held-out group whose own profile (the delay's profile `prof` over the other groups)
/// prefers another tick than the campaign's `best` is predicted at that tick.
fn predict_at_own_ticks(
    ev: &Evaluator,
    prof: &[fit::TickPoint],
    best: usize,
    ho: &mut fit::HeldOut,
) {
    if ev.groups.len() < 2 {
        return;
    }
    for g in 0..ev.groups.len() {
        let (train, test) = ev.split(g);
        let train_rss = |k: usize| {
            train
                .iter()
                .map(|&i| prof[k].residual[i].iter().map(|v| v * v).sum::<f64>())
                .sum::<f64>()
        };
        let kbest = (0..prof.len())
            .min_by(|&a, &b| train_rss(a).total_cmp(&train_rss(b)))
            .unwrap_or(0);
        if kbest != best {
            for &i in &test {
                ho.residual[i] = prof[kbest].residual[i].clone();
            }
        }
    }
}

/// The control delay's parameter: `ticks` with the profile interval `inside` (the ticks
/// within χ²₁(95 %) of the best), `last` the highest tick profiled, `max` the search's limit.
fn delay_param(ticks: u32, inside: &[u32], last: u32, max: u32) -> FittedParam {
    let lo = inside.iter().copied().min().unwrap_or(ticks);
    let hi = inside.iter().copied().max().unwrap_or(ticks);
    let open = hi == last && hi < max;
    FittedParam {
        name: CONTROL_DELAY_TICKS.into(),
        unit: "ticks".into(),
        value: f64::from(ticks),
        ci95: f64::from((ticks - lo).max(hi - ticks)),
        lower: 0.0,
        upper: f64::from(max),
        identifiable: lo > 0 && !open,
        at_bound: ticks == max,
        nuisance: false,
    }
}

/// The correlation of the ticks with the fitted sub-tick timing (nuisance `k`) over the
/// points of the delay's profile interval: near −1 when the data fix the total latency and
/// not its split into whole ticks and a fraction. `None` for a one-tick interval or a timing
/// that did not move.
fn tick_timing_correlation(inside: &[&fit::TickPoint], k: usize) -> Option<f64> {
    if inside.len() < 2 {
        return None;
    }
    let centred = |v: Vec<f64>| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.into_iter().map(|x| x - m).collect::<Vec<f64>>()
    };
    let x = centred(inside.iter().map(|p| f64::from(p.ticks)).collect());
    let y = centred(
        inside
            .iter()
            .map(|p| p.theta.get(k).copied().unwrap_or(0.0))
            .collect(),
    );
    (y.iter().map(|v| v * v).sum::<f64>() > 1e-12).then(|| correlation(&x, &y))
}

/// Refits the current model plus `cand` (module documentation, step 4).
fn refit(
    ev: &Evaluator,
    cur: &Current,
    cand: &Effect,
    screened: Option<&Screening>,
    opts: &DiagnoseOptions,
) -> Result<Option<Refit>> {
    let all = ev.all_runs();
    let mut effects: Vec<Effect> = cur.score.effects.clone();
    if fit::is_integer(cand) {
        return refit_control_delay(ev, cur, cand, effects, opts);
    }
    effects.push(cand.clone());
    let layout = Layout::new(&effects, &ev.fit_priors(), &cur.score.theta, true);
    let k_added = layout.n_effect_params() - cur.layout.n_effect_params();
    // Start where the screening's score step pointed (off the bounds); a coordinate without
    // first-order effect there gets the multi-start of `fit::starts`.
    let new = layout.last_effect_coords();
    let mut p0 = layout.start();
    let mut zero = vec![false; layout.len()];
    if let Some(s) = screened {
        for (i, &j) in new.iter().enumerate() {
            if s.sensitivity.get(i).is_none_or(|v| *v == 0.0) {
                zero[j] = true;
            } else if let Some(v) = s.predicted.get(i) {
                let sp = &layout.specs[j];
                let margin = 0.01 * (sp.upper - sp.lower);
                p0[j] = v.clamp(sp.lower + margin, sp.upper - margin);
            }
        }
    }
    let mut f = fit::multi_start(
        ev,
        &all,
        &layout,
        &p0,
        screened.map(|_| zero.as_slice()),
        &opts.lm,
    )?;
    if !f.cost.is_finite() {
        f = fit::multi_start(ev, &all, &layout, &layout.start(), None, &opts.lm)?;
    }
    // The model without the candidate is a point of this one (its absent values): a refit
    // that ends above its cost started in another basin, so it is fitted from there too.
    if !(f.cost <= cur.fit.cost) {
        let g = fit::levenberg_marquardt(ev, &all, &layout, &layout.start(), &opts.lm)?;
        if g.cost < f.cost || !f.cost.is_finite() {
            f = g;
        }
    }
    let reference = Some(reference_of(ev, cur, k_added));
    Ok(Some(Refit {
        current: Current::scored(ev, label_of(&effects), layout, f, reference, opts)?,
        name: cand.name().into(),
    }))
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

fn fmt_param(p: &FittedParam) -> String {
    let mut s = if p.nuisance
        && let Some(k) = nuisance::NuisanceKind::named(&p.name)
    {
        format!(
            "{} = {} ± {}",
            p.name,
            k.show(p.value),
            k.show_width(p.ci95)
        )
    } else if p.name == CONTROL_DELAY_TICKS {
        format!(
            "{} = {} (95 %: {}–{} ticks)",
            p.name,
            p.value,
            (p.value - p.ci95).max(p.lower),
            (p.value + p.ci95).min(p.upper)
        )
    } else {
        format!(
            "{} = {:.4} ± {:.2e}{}",
            p.name,
            p.value,
            p.ci95,
            p.unit_suffix()
        )
    };
    if !p.identifiable {
        s.push_str(if p.nuisance {
            " (the prior's)"
        } else {
            " (not identifiable)"
        });
    }
    s
}

/// The calibrated nuisance of a model for people.
fn calibration_of(m: &ModelScore, priors: &[nuisance::Prior]) -> Vec<nuisance::Calibrated> {
    m.parameters
        .iter()
        .filter(|p| p.nuisance)
        .filter_map(|p| {
            let kind = p.name.strip_prefix("nuisance.")?;
            let prior = priors.iter().find(|q| q.kind.name() == kind)?;
            let informed = p.identifiable;
            Some(nuisance::Calibrated {
                name: kind.to_string(),
                theta: p.value,
                ci95: p.ci95,
                prior_width: prior.width,
                informed,
                determined: informed && nuisance::narrows_prior(p.ci95, prior.width),
            })
        })
        .collect()
}

/// Effect parameters confounded with a nuisance parameter (|corr| > 0.9): sentences.
fn nuisance_confounding(m: &ModelScore) -> Vec<String> {
    effect_nuisance_pairs(m)
        .map(|(e, n, c)| {
            format!(
                "{e} is confounded with {n} (corr {c:.2}): the data fix a combination of the two, so the effect's value rests on that nuisance's prior"
            )
        })
        .collect()
}

/// The correlated parameter pairs of `m` that join an effect's parameter with a nuisance
/// parameter: (effect parameter, `nuisance.…` parameter, correlation).
fn effect_nuisance_pairs(m: &ModelScore) -> impl Iterator<Item = (&str, &str, f64)> {
    m.correlated_parameters.iter().filter_map(|(a, b, c)| {
        let an = a.starts_with("nuisance.");
        let bn = b.starts_with("nuisance.");
        (an != bn).then(|| {
            let (e, n) = if an { (b, a) } else { (a, b) };
            (e.as_str(), n.as_str(), *c)
        })
    })
}

/// Diagnoses the campaign `manifest` (module documentation).
pub fn diagnose(manifest: &Path, opts: &DiagnoseOptions) -> Result<Diagnosis> {
    let t0 = Instant::now();
    let (ev, pb) = load_evaluator(manifest, opts)?;
    let d = diagnose_loaded(&ev, manifest, opts, t0);
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    d
}

/// The campaign loaded for `opts`: its progress spinner (when asked) and interrupt flag on.
fn load_evaluator(
    manifest: &Path,
    opts: &DiagnoseOptions,
) -> Result<(Evaluator, Option<ProgressBar>)> {
    let mut ev = Evaluator::load(manifest, &opts.read, &opts.process, &opts.eval)?;
    let pb = opts.progress.then(progress_bar);
    ev.progress = pb.clone();
    ev.interrupt = opts.interrupt.clone();
    Ok((ev, pb))
}

/// A spinner on stderr: the stage, elapsed time and simulations so far.
pub fn progress_bar() -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    if let Ok(style) =
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {pos} simulations: {msg}")
    {
        pb.set_style(style);
    }
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    pb
}

/// [`diagnose`] on an already loaded campaign: calibrate, stop there when the baseline
/// leaves only noise, else climb the ladder of effects, then give the verdict. When the
/// first step's refits show a better calibration, all of it is done once more from that.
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
    let sims0 = ev.simulations();
    // Calibrated values beyond their priors: those of the final model (diag.calibration is
    // the calibrated baseline's until an effect is accepted).
    let finish = |mut diag: Diagnosis, mut reasons: Vec<String>| {
        reasons.extend(nuisance::beyond_prior(&diag.calibration));
        reasons.extend(nuisance::common_scale(&diag.calibration));
        diag.reasons = reasons;
        diag.simulations = ev.simulations() - sims0;
        diag.elapsed_s = t0.elapsed().as_secs_f64();
        diag
    };
    let (nominal, mut cal) = calibrate(ev, opts)?;
    let mut recalibrated: Option<String> = None;
    let (nominal_at_ceiling, worst_run) = ev.nominal_at_ceiling();
    loop {
        let mut reasons = baseline_reasons(
            ev,
            &nominal,
            &cal.score,
            nominal_at_ceiling,
            worst_run.clone(),
        );
        reasons.extend(recalibrated.clone());
        let mut diag = Diagnosis {
            campaign: ev.campaign.campaign.name.clone(),
            manifest: manifest.display().to_string(),
            n_runs: ev.runs.len(),
            groups: ev.groups.clone(),
            held_out_by: held_out_by(ev).into(),
            nominal_at_ceiling,
            nuisance_names: ev
                .priors
                .iter()
                .map(|p| p.kind.name().to_string())
                .collect(),
            calibration: calibration_of(&cal.score, &ev.priors),
            screening: Vec::new(),
            refits: Vec::new(),
            confounded: Vec::new(),
            found_effects: Vec::new(),
            verdict: Verdict::NothingMissing,
            verdict_text: NOTHING_MISSING.into(),
            reasons: Vec::new(),
            ladder: vec![nominal.clone(), cal.score.clone()],
            simulations: 0,
            elapsed_s: 0.0,
        };
        if let Some(text) = baseline_verdict(&diag, &cal.score, opts, &mut reasons) {
            diag.verdict_text = text;
            return Ok(finish(diag, reasons));
        }
        let again = recalibrated.is_none();
        let (accepted, refused) =
            match climb_ladder(ev, cal.clone(), opts, &mut diag, &mut reasons, again)? {
                Climb::Recalibrated(new, why) => {
                    cal = new;
                    recalibrated = Some(why);
                    continue;
                }
                Climb::Done(accepted, refused) => (accepted, refused),
            };
        for c in &diag.confounded {
            reasons.push(format!(
                "{} and {} are confounded: their fits change the residual alike (corr {:.2})",
                c.a, c.b, c.correlation
            ));
        }
        give_verdict(
            ev,
            &cal.score,
            &accepted,
            refused.as_ref(),
            &mut diag,
            &mut reasons,
        );
        return Ok(finish(diag, reasons));
    }
}

/// The reasons that describe the nominal and the calibrated baseline.
fn baseline_reasons(
    ev: &Evaluator,
    nominal: &ModelScore,
    cal: &ModelScore,
    nominal_at_ceiling: bool,
    worst_run: Option<(String, &'static str, f64)>,
) -> Vec<String> {
    let worst_run = worst_run.map_or_else(String::new, |(id, ch, r)| {
        format!("; worst run channel {id} {ch} at {r:.2}×")
    });
    let mut reasons = vec![
        format!(
            "nominal model, per run and channel as compare tests it: {}{worst_run}",
            if nominal_at_ceiling {
                "at the noise ceiling everywhere"
            } else {
                "not at the noise ceiling"
            }
        ),
        format!(
            "nominal baseline: residual {:.2}× the noise (held-out {:.2}×), worst {} at {:.2}×, {} residual samples",
            nominal.train_ratio, nominal.heldout_ratio, nominal.worst.0, nominal.worst.1, nominal.n
        ),
        format!(
            "calibrated baseline ({} nuisance parameters, laser bias and drift profiled per run): residual {:.2}× the noise (held-out {:.2}×), n_eff {:.0}",
            ev.priors.len(),
            cal.train_ratio,
            cal.heldout_ratio,
            cal.n_eff
        ),
    ];
    reasons.extend(unconverged(cal).map(|u| format!("calibrated baseline: {u}")));
    let moving: Vec<String> = calibration_of(cal, &ev.priors)
        .into_iter()
        .filter(|c| c.undetermined() == Some(nuisance::Undetermined::MovesWithGroup))
        .map(|c| format!("nuisance.{}", c.name))
        .collect();
    let cal_params: Vec<String> = cal
        .parameters
        .iter()
        .filter(|p| p.identifiable)
        .map(|p| {
            let mut s = fmt_param(p);
            if moving.contains(&p.name) {
                s.push_str(&format!(
                    " ({})",
                    nuisance::Undetermined::MovesWithGroup.text()
                ));
            }
            s
        })
        .collect();
    if !cal_params.is_empty() {
        reasons.push(format!("calibrated: {}", cal_params.join(", ")));
    }
    reasons
}

/// "Nothing is missing" when the nominal model is at the noise ceiling in every run and
/// channel, or the calibrated baseline within the noise tolerance everywhere; `None` when
/// the ladder must climb.
fn baseline_verdict(
    diag: &Diagnosis,
    cal: &ModelScore,
    opts: &DiagnoseOptions,
    reasons: &mut Vec<String>,
) -> Option<String> {
    if diag.nominal_at_ceiling {
        reasons.push(
            "the nominal model leaves only the noise in every channel with signal of every run (compare's test): nothing to calibrate or add".into(),
        );
        return Some(format!(
            "{NOTHING_MISSING} (the nominal model is at the noise ceiling in every run and channel)"
        ));
    }
    if !cal.within_noise {
        return None;
    }
    reasons.push(format!(
        "the calibrated baseline's held-out residual is within {:.0} % of the noise, pooled ({:.2}×) and in every channel, case and wind speed (worst {:.2}×): no term is added",
        100.0 * opts.noise_tolerance,
        cal.heldout_ratio,
        cal.location.worst_ratio()
    ));
    let names: Vec<&str> = diag
        .calibration
        .iter()
        .filter(|c| c.beyond_prior())
        .map(|c| c.name.as_str())
        .collect();
    Some(if names.is_empty() {
        format!(
            "{NOTHING_MISSING} (the calibrated model is at {:.2}× the noise)",
            cal.heldout_ratio
        )
    } else {
        format!(
            "{NOTHING_MISSING} once the calibration moves {} beyond the prior (the calibrated model is at {:.2}× the noise): a missing effect may act like it",
            names.join(", "),
            cal.heldout_ratio
        )
    })
}

/// The ladder (module documentation, steps 3–5): from the calibrated baseline `cur`, add
/// the best refitted candidate while it is accepted, at most `max_effects`. Returns the
/// accepted models' scores, and the first step's best refit when it is refused; fills the
/// screening, refits and confounding of `diag`. When `may_recalibrate` and the first step's
/// refits show a better calibration ([`recalibration`]), returns that instead.
fn climb_ladder(
    ev: &Evaluator,
    mut cur: Current,
    opts: &DiagnoseOptions,
    diag: &mut Diagnosis,
    reasons: &mut Vec<String>,
    may_recalibrate: bool,
) -> Result<Climb> {
    let present: Vec<&str> = ev.runs[0]
        .scenario
        .effects
        .iter()
        .map(|e| e.name())
        .collect();
    let mut accepted: Vec<ModelScore> = Vec::new();
    let mut refused = None;
    for step in 0..opts.max_effects {
        let in_model: Vec<&str> = cur.score.effects.iter().map(|e| e.name()).collect();
        let candidates: Vec<&Effect> = opts
            .candidates
            .iter()
            .filter(|c| !present.contains(&c.name()) && !in_model.contains(&c.name()))
            .collect();
        if candidates.is_empty() {
            break;
        }
        let fits = ladder_step(ev, &cur, &candidates, step, opts, diag, reasons)?;
        if step == 0
            && may_recalibrate
            && let Some((new, why)) = recalibration(ev, &cur, &fits, opts)?
        {
            return Ok(Climb::Recalibrated(new, why));
        }
        let Some(best) = fits.into_iter().next() else {
            break;
        };
        let (best, fitted_on) = finished(ev, &cur, best, step, opts)?;
        if let Some(why) = fitted_on {
            reasons.push(why);
            let s = &best.current.score;
            if let Some(r) = diag.refits.iter_mut().rev().find(|r| r.label == s.label) {
                *r = s.clone();
            }
        }
        match acceptance(&best.current.score, candidates.len(), opts) {
            Ok(why) => {
                reasons.push(format!("step {}: {} accepted: {why}", step + 1, best.name));
                let b = &best.current.score;
                diag.found_effects.push(best.name.clone());
                accepted.push(b.clone());
                diag.ladder.push(b.clone());
                let done = b.within_noise;
                cur = best.current;
                if done {
                    break;
                }
            }
            Err(refusal) => {
                reasons.push(format!(
                    "step {}: best refit {} not accepted: {}",
                    step + 1,
                    best.name,
                    refusal.why.join("; ")
                ));
                if step == 0 {
                    refused = Some(Refused {
                        name: best.name,
                        score: best.current.score,
                        refusal,
                    });
                }
                break;
            }
        }
    }
    Ok(Climb::Done(accepted, refused))
}

/// `best`, the step's best refit, fitted on to its tolerance when it stopped at the refits'
/// step limit: the step's decision, and the values it reports, are then those of a minimum
/// the fit reached. It goes on from where it stopped, with the calibration's step limit; the
/// control delay's profile is left as it is. With the refit fitted on, the reason that says so.
fn finished(
    ev: &Evaluator,
    cur: &Current,
    best: Refit,
    step: usize,
    opts: &DiagnoseOptions,
) -> Result<(Refit, Option<String>)> {
    let c = &best.current;
    if c.fit.converged || c.layout.effects.last().is_some_and(fit::is_integer) {
        return Ok((best, None));
    }
    stage(ev, &format!("step {}: fitting {} on", step + 1, best.name));
    let mut f = fit::levenberg_marquardt(
        ev,
        &ev.all_runs(),
        &c.layout,
        &c.fit.p,
        &opts.calibration_lm,
    )?;
    if !(f.cost <= c.fit.cost) {
        return Ok((best, None));
    }
    let more = f.iterations;
    f.iterations += c.fit.iterations;
    let k_added = c.layout.n_effect_params() - cur.layout.n_effect_params();
    let reference = Some(reference_of(ev, cur, k_added));
    let label = c.score.label.clone();
    let current = Current::scored(ev, label, c.layout.clone(), f, reference, opts)?;
    let why = format!(
        "step {}: the best refit, {}, had stopped at its limit of {} steps; fitted on {} more: {}",
        step + 1,
        c.score.label,
        c.fit.iterations,
        more,
        refit_summary(&current.score)
    );
    let name = best.name;
    Ok((Refit { current, name }, Some(why)))
}

/// How the ladder ended ([`climb_ladder`]).
enum Climb {
    /// The accepted effects (in order) and the first step's refused best refit.
    Done(Vec<ModelScore>, Option<Refused>),
    /// The first step's refits found a better calibration ([`recalibration`]): the ladder
    /// starts again from it.
    Recalibrated(Current, String),
}

/// One step of the ladder: screen `candidates` against `cur`, refit the best `top`, note
/// the confounded pairs, and return the refits ranked by ΔBIC (best first).
fn ladder_step(
    ev: &Evaluator,
    cur: &Current,
    candidates: &[&Effect],
    step: usize,
    opts: &DiagnoseOptions,
    diag: &mut Diagnosis,
    reasons: &mut Vec<String>,
) -> Result<Vec<Refit>> {
    stage(
        ev,
        &format!(
            "step {}: screening {} candidates",
            step + 1,
            candidates.len()
        ),
    );
    let mut screening: Vec<Screening> = candidates
        .par_iter()
        .map(|c| screen(ev, cur, c, step, opts))
        .collect::<Result<_>>()?;
    screening.sort_by(|a, b| b.predicted_drop.total_cmp(&a.predicted_drop));
    let top: Vec<(Effect, Screening)> = screening
        .iter()
        .filter(|s| s.predicted_drop > 0.0)
        .take(opts.top)
        .filter_map(|s| {
            candidates
                .iter()
                .find(|c| c.name() == s.effect)
                .map(|c| ((*c).clone(), s.clone()))
        })
        .collect();
    diag.screening.extend(screening);
    stage(
        ev,
        &format!(
            "step {}: refitting {}",
            step + 1,
            top.iter()
                .map(|e| e.0.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    let mut fits: Vec<Refit> = top
        .par_iter()
        .map(|(c, s)| refit(ev, cur, c, Some(s), opts))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    diag.confounded.extend(confounded_refits(cur, &fits, opts));
    // Ranked by BIC of the fit to all runs (ΔBIC against the same current model): the
    // held-out residual tests the best, it does not pick it. Leaving out the top wind
    // speed, near flutter, makes the held-out residual of a term that grows with U² the
    // most sensitive of all, so ranking by it put the right effect below a weaker one.
    fits.sort_by(|a, b| {
        a.current
            .score
            .delta_bic
            .total_cmp(&b.current.score.delta_bic)
    });
    for f in &fits {
        reasons.push(refit_reason(step, &f.current.score));
        reasons.extend(nuisance_confounding(&f.current.score));
    }
    diag.refits
        .extend(fits.iter().map(|f| f.current.score.clone()));
    Ok(fits)
}

/// Pairs of useful refits (each lowers the RSS by 10 %) whose changes of the residual are
/// nearly collinear (|correlation| above `opts.confounding`).
fn confounded_refits(cur: &Current, fits: &[Refit], opts: &DiagnoseOptions) -> Vec<Confounding> {
    let r0 = flat(&cur.fit.residual);
    let changes: Vec<Vec<f64>> = fits
        .iter()
        .map(|f| {
            flat(&f.current.fit.residual)
                .iter()
                .zip(&r0)
                .map(|(a, b)| a - b)
                .collect()
        })
        .collect();
    let useful = |f: &Refit| f.current.fit.rss < 0.9 * cur.fit.rss;
    let mut out = Vec::new();
    for i in 0..fits.len() {
        for j in i + 1..fits.len() {
            let c = correlation(&changes[i], &changes[j]);
            if c.abs() > opts.confounding && useful(&fits[i]) && useful(&fits[j]) {
                out.push(Confounding {
                    a: fits[i].name.clone(),
                    b: fits[j].name.clone(),
                    correlation: c,
                });
            }
        }
    }
    out
}

/// The reason line of one refit: its residual, statistics and parameters.
fn refit_reason(step: usize, r: &ModelScore) -> String {
    format!("step {}: {}: {}", step + 1, r.label, refit_summary(r))
}

/// A refit's figures and parameters, as [`refit_reason`] gives them after its label.
fn refit_summary(r: &ModelScore) -> String {
    let params: Vec<String> = r
        .parameters
        .iter()
        .filter(|p| !p.nuisance)
        .map(fmt_param)
        .chain(
            r.correlated_parameters
                .iter()
                .filter(|(a, b, _)| !a.starts_with("nuisance.") && !b.starts_with("nuisance."))
                .map(|(a, b, c)| {
                    format!(
                        "{a} and {b} correlated (corr {c:.3}): the data fix a combination of them"
                    )
                }),
        )
        .chain(latency(r))
        .chain(unconverged(r))
        .collect();
    let without_top = r.explained_share_without_top.map_or_else(String::new, |v| {
        format!(" ({:.0} % without the top wind speed)", 100.0 * v)
    });
    format!(
        "held-out {:.2}× the noise (train {:.2}×), held-out statistic {:.0}, ΔBIC {:.0}, explains {:.0} % of the excess{without_top}; {}",
        r.heldout_ratio,
        r.train_ratio,
        r.heldout_stat,
        r.delta_bic,
        100.0 * r.explained_share,
        params.join(", ")
    )
}

/// What a fit that stopped at its iteration limit must say: its values are where it stopped.
fn unconverged(r: &ModelScore) -> Option<String> {
    (!r.converged).then(|| {
        format!(
            "the fit stopped at its limit of {} steps before its tolerance: these values are where it stopped, not a minimum it reached",
            r.iterations
        )
    })
}

/// What a fit with a control delay says about the latency: the whole ticks and the law's
/// sub-tick timing together (`None` without a delay or a calibrated timing).
fn latency(r: &ModelScore) -> Option<String> {
    let ticks = r.effects.iter().find_map(|e| match e {
        Effect::ControlDelay { ticks } => Some(*ticks),
        _ => None,
    })?;
    let timing = r.parameters.iter().find(|p| {
        nuisance::NuisanceKind::named(&p.name) == Some(nuisance::NuisanceKind::LawTiming)
    })?;
    let (lo, hi) = nuisance::NuisanceKind::LawTiming.bounds();
    Some(format!(
        "the latency beyond the model's law is {ticks} {:+.2} = {:.2} ticks (the delay's whole ticks and {}): the two trade against each other, so the whole-tick count rests on the timing's bounds ({lo:+} to {hi:+} ticks) and prior",
        timing.value,
        f64::from(ticks) + timing.value,
        timing.name
    ))
}

/// Why `m` is refused when an effect parameter sits at a bound other than its absent value
/// (0): such a value is where the bound stopped the fit, not where the data put it, so the
/// effect as physics bounds it is a stand-in for something else (in a trial on the test
/// set's drag-wire campaign, a laser geometry error of −100 mm, its bound, explained 64 % of
/// the excess). `None`: every effect parameter is inside its bounds or absent.
fn at_physical_bound(m: &ModelScore) -> Option<String> {
    let edge: Vec<String> = m
        .parameters
        .iter()
        .filter(|p| !p.nuisance && p.at_bound && p.value != 0.0)
        .map(|p| format!("{} at its bound {}{}", p.name, p.value, p.unit_suffix()))
        .collect();
    (!edge.is_empty()).then(|| {
        format!(
            "{}, where the data would take it further: beyond what the effect can physically be, it stands in for something else",
            edge.join(", ")
        )
    })
}

/// The acceptance rule (module documentation, step 5) for the best refit `b` among
/// `n_candidates`: why it is accepted, or every rule it fails.
fn acceptance(
    b: &ModelScore,
    n_candidates: usize,
    opts: &DiagnoseOptions,
) -> std::result::Result<String, Refusal> {
    let significant = b.heldout_stat < -opts.heldout_threshold;
    let bic_ok = b.delta_bic < opts.delta_bic_threshold;
    let share = b.explained_share.min(b.explained_share_train);
    let consistent = b
        .consistency
        .as_ref()
        .is_some_and(|c| c.p_value < opts.consistency_alpha);
    let material = share >= opts.min_share || (share >= opts.consistent_share && consistent);
    let consistency_text = b.consistency.as_ref().map_or_else(
        || "no held-out groups to count".to_string(),
        |c| {
            format!(
                "it lowers the held-out residual of {} of {} groups (sign test p = {:.2})",
                c.improved, c.groups, c.p_value
            )
        },
    );
    let alpha = opts.family_alpha / n_candidates as f64;
    let present = b.effect_test.as_ref().is_some_and(|t| t.p_value < alpha);
    let test_text = b.effect_test.as_ref().map_or_else(
        || "no presence test (the parameters' covariance is singular)".to_string(),
        |t| {
            format!(
                "{} test of its parameters against absent p = {:.1e}",
                t.kind, t.p_value
            )
        },
    );
    let edge = at_physical_bound(b);
    let inside = edge.is_none();
    if significant && bic_ok && material && present && inside {
        let material_text = if share >= opts.min_share {
            format!(
                "{:.0} % of the excess held out and {:.0} % in the fit ≥ {:.0} %",
                100.0 * b.explained_share,
                100.0 * b.explained_share_train,
                100.0 * opts.min_share
            )
        } else {
            format!(
                "{:.0} % of the excess held out and {:.0} % in the fit ≥ {:.0} %, and {consistency_text} < {}",
                100.0 * b.explained_share,
                100.0 * b.explained_share_train,
                100.0 * opts.consistent_share,
                opts.consistency_alpha
            )
        };
        return Ok(format!(
            "held-out statistic {:.0} < −{:.0}, ΔBIC {:.0} < {:.0}, {material_text}, {test_text} < {:.0e} ({} over {} candidates)",
            b.heldout_stat,
            opts.heldout_threshold,
            b.delta_bic,
            opts.delta_bic_threshold,
            alpha,
            opts.family_alpha,
            n_candidates
        ));
    }
    let mut why = Vec::new();
    if !significant {
        why.push(format!(
            "held-out statistic {:.0} not below −{:.0}",
            b.heldout_stat, opts.heldout_threshold
        ));
    }
    if !bic_ok {
        why.push(format!(
            "ΔBIC {:.0} not below {:.0}",
            b.delta_bic, opts.delta_bic_threshold
        ));
    }
    if !material {
        why.push(format!(
            "explains {:.0} % of the excess held out and {:.0} % in the fit to all runs, under {:.0} %, and {}",
            100.0 * b.explained_share,
            100.0 * b.explained_share_train,
            100.0 * opts.min_share,
            if share < opts.consistent_share {
                format!("under {:.0} % with any consistency", 100.0 * opts.consistent_share)
            } else {
                format!("{consistency_text}, not below {}", opts.consistency_alpha)
            }
        ));
    }
    if !present {
        why.push(format!(
            "{test_text}, not below {:.0e} ({} over {} candidates): the data do not tell it from absent",
            alpha, opts.family_alpha, n_candidates
        ));
    }
    why.extend(edge);
    Err(Refusal {
        only_immaterial: significant && bic_ok && present && inside,
        material,
        why,
    })
}

/// Why the best refit of a ladder step was not accepted.
#[derive(Debug)]
struct Refusal {
    /// Every acceptance rule it fails.
    why: Vec<String>,
    /// It passes every rule but materiality: a significant, present effect that explains
    /// too little of the excess.
    only_immaterial: bool,
    /// It explains enough of the excess (whatever else it fails).
    material: bool,
}

/// The first step's best refit when it was not accepted.
struct Refused {
    name: String,
    score: ModelScore,
    refusal: Refusal,
}

/// The verdict after the ladder: "missing: …" for the accepted effects, else
/// "unexplained", with where the residual lives; the calibration of the final model.
fn give_verdict(
    ev: &Evaluator,
    cal: &ModelScore,
    accepted: &[ModelScore],
    refused: Option<&Refused>,
    diag: &mut Diagnosis,
    reasons: &mut Vec<String>,
) {
    let last = diag.ladder.last().cloned().unwrap_or_else(|| cal.clone());
    diag.calibration = calibration_of(&last, &ev.priors);
    let where_ = last.location.summary_with_fit(&last.location_fit);
    reasons.extend(
        last.location
            .predicted_worse_than_fitted(&last.location_fit)
            .into_iter()
            .map(|s| format!("where the residual lives: {s}")),
    );
    if accepted.is_empty() {
        let tried: Vec<String> = diag
            .screening
            .iter()
            .filter(|s| s.step == 0)
            .map(|s| format!("{} ({:.0} %)", s.effect, 100.0 * s.explained_fraction))
            .collect();
        diag.verdict = Verdict::Unexplained;
        diag.verdict_text = format!(
            "{UNEXPLAINED}: the residual lives in {where_}; the calibrated model is at {:.2}× the noise and {}",
            cal.heldout_ratio,
            refused.map_or_else(|| "no candidate accounts for it".to_string(), best_refused)
        );
        reasons.push(format!(
            "tried (screened share of the excess): {}",
            tried.join(", ")
        ));
        return;
    }
    let parts: Vec<String> = diag
        .found_effects
        .iter()
        .zip(accepted)
        .enumerate()
        .map(|(i, (n, m))| {
            format!(
                "{n} (explains {:.0} % of {})",
                100.0 * m.explained_share,
                if i == 0 {
                    "the excess"
                } else {
                    "what remained"
                }
            )
        })
        .collect();
    let mut text = format!(
        "{MISSING}: {}; the model is now at {:.2}× the noise",
        parts.join(", "),
        last.heldout_ratio
    );
    if !last.within_noise {
        text.push_str(&format!("; what remains lives in {where_}"));
    }
    let firsts: Vec<String> = accepted.iter().flat_map(nuisance_confounding).collect();
    if !firsts.is_empty() {
        text.push_str(" (confounded with the calibration: see the reasons)");
    }
    diag.verdict = Verdict::Found {
        effect: diag.found_effects[0].clone(),
    };
    diag.verdict_text = text;
}

/// The close of an "unexplained" verdict about the first step's refused best refit: a
/// significant effect that explains too little, one the calibration stands in for, or none.
fn best_refused(r: &Refused) -> String {
    let b = &r.score;
    let params: Vec<String> = b
        .parameters
        .iter()
        .filter(|p| !p.nuisance)
        .map(fmt_param)
        .collect();
    if r.refusal.only_immaterial {
        return format!(
            "no candidate accounts for it: the best, {} ({}), is significant but explains {:.0} % of the excess held out and {:.0} % in the fit, part of what is missing or a stand-in for it",
            r.name,
            params.join(", "),
            100.0 * b.explained_share,
            100.0 * b.explained_share_train
        );
    }
    let with: Vec<String> = effect_nuisance_pairs(b)
        .map(|(_, n, corr)| format!("{} (corr {corr:.2})", n.trim_start_matches("nuisance.")))
        .collect();
    if with.is_empty() || !r.refusal.material {
        "no candidate accounts for it".to_string()
    } else {
        format!(
            "no candidate accounts for it alone: the best, {} ({}), explains {:.0} % of the excess but the data cannot tell it from the calibration's {}",
            r.name,
            params.join(", "),
            100.0 * b.explained_share.min(b.explained_share_train),
            with.join(", ")
        )
    }
}

impl Diagnosis {
    /// The effect the verdict names first, if any.
    pub fn found(&self) -> Option<&str> {
        match &self.verdict {
            Verdict::Found { effect } => Some(effect),
            _ => None,
        }
    }

    /// The refit of effect `name` at the first ladder step that tried it.
    pub fn refit_of(&self, name: &str) -> Option<&ModelScore> {
        self.refits
            .iter()
            .find(|m| m.effects.last().map(|e| e.name()) == Some(name))
    }

    /// Plain text: verdict, calibration, screening table, refits and the ladder.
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
        self.write_calibration(&mut o);
        self.write_screening(&mut o);
        self.write_ladder(&mut o);
        self.write_location(&mut o);
        let _ = writeln!(
            o,
            "simulations: {}, {:.1} s",
            self.simulations, self.elapsed_s
        );
        o
    }

    /// The calibration table: each nuisance value, its interval and prior, in its unit.
    fn write_calibration(&self, o: &mut String) {
        use std::fmt::Write;
        if !self.calibration.is_empty() {
            let _ = writeln!(
                o,
                "calibration (θ: change of the nominal, 95 % robust interval):"
            );
            for c in &self.calibration {
                let (v, ci, w) = c.shown();
                let _ = writeln!(
                    o,
                    "  {:<18} {v:>11} ± {ci:>11}  (prior {w}){}",
                    c.name,
                    c.undetermined()
                        .map_or_else(String::new, |u| format!("  {}", u.text()))
                );
            }
        }
    }

    /// The screening table: each candidate's predicted drop and share of the excess.
    fn write_screening(&self, o: &mut String) {
        use std::fmt::Write;
        if !self.screening.is_empty() {
            let _ = writeln!(
                o,
                "screening (score statistic with the nuisance re-optimized):"
            );
            let _ = writeln!(
                o,
                "  {:>4} {:<22} {:>12} {:>9}  parameters",
                "step", "effect", "drop", "excess %"
            );
            for s in &self.screening {
                let _ = writeln!(
                    o,
                    "  {:>4} {:<22} {:>12.1} {:>9.1}  {}",
                    s.step + 1,
                    s.effect,
                    s.predicted_drop,
                    100.0 * s.explained_fraction,
                    s.parameters.join(", ")
                );
            }
        }
    }

    /// The model ladder: each model's residual ratios, statistics and effect parameters.
    fn write_ladder(&self, o: &mut String) {
        use std::fmt::Write;
        let _ = writeln!(o, "model ladder (residual / noise RMS):");
        let _ = writeln!(
            o,
            "  {:<34} {:>8} {:>9} {:>9} {:>9} {:>7} {:>7}  parameters",
            "model", "train", "held-out", "ΔBIC", "ho-stat", "groups", "white"
        );
        for m in &self.ladder {
            let params: Vec<String> = m
                .parameters
                .iter()
                .filter(|p| !p.nuisance)
                .map(|p| format!("{} = {:.4} ± {:.2e}", p.name, p.value, p.ci95))
                .collect();
            let groups = m
                .consistency
                .as_ref()
                .map_or_else(String::new, |c| format!("{}/{}", c.improved, c.groups));
            let _ = writeln!(
                o,
                "  {:<34} {:>8.3} {:>9.3} {:>9.0} {:>9.0} {:>7} {:>6.0}%  {}",
                m.label,
                m.train_ratio,
                m.heldout_ratio,
                m.delta_bic,
                m.heldout_stat,
                groups,
                100.0 * m.white_fraction,
                params.join(", ")
            );
        }
    }

    /// Where the last model's residual lives, held out and in the fit (one block each, or
    /// one without a held-out split): channel, case, wind speed, band.
    fn write_location(&self, o: &mut String) {
        use std::fmt::Write;
        let Some(m) = self.ladder.last() else {
            return;
        };
        let _ = writeln!(o, "where the last model's residual lives:");
        let mut blocks = vec![("held out", &m.location)];
        if m.location_fit != m.location && m.location_fit != Location::default() {
            blocks.push(("in the fit", &m.location_fit));
        }
        for (title, loc) in blocks {
            let _ = writeln!(o, "  {title}:");
            for (what, v) in [
                ("channel", &loc.channels),
                ("case", &loc.cases),
                ("wind", &loc.winds),
                ("band", &loc.bands),
            ] {
                let parts: Vec<String> = v
                    .iter()
                    .take(4)
                    .map(|s| format!("{} {} ({:.2}×)", s.label, percent(s), s.ratio))
                    .collect();
                let _ = writeln!(o, "    {what:<8} {}", parts.join(", "));
            }
        }
    }
}

/// Outputs and settings of the CLI commands.
#[derive(Debug, Clone, Default)]
pub struct CliOutputs {
    /// Write `DIR/diagnosis.json` and `DIR/ladder.html`.
    pub report_dir: Option<PathBuf>,
    /// Write measured and ladder-model traces to a Rerun recording.
    pub rrd: Option<PathBuf>,
    /// Print JSON instead of text.
    pub json: bool,
    /// Nuisance prior widths `NAME=WIDTH` ([`nuisance::set_prior`]).
    pub priors: Vec<String>,
    /// Hide the progress bar.
    pub quiet: bool,
}

fn write_outputs(d: &Diagnosis, ev: &Evaluator, out: &CliOutputs) -> Result<()> {
    let mut wrote = Vec::new();
    if let Some(dir) = &out.report_dir {
        ladder::write_report(d, dir)?;
        wrote.push(format!(
            "{} and {}",
            dir.join("diagnosis.json").display(),
            dir.join("ladder.html").display()
        ));
    }
    if let Some(path) = &out.rrd {
        ladder::write_rrd(ev, &d.ladder, path)?;
        wrote.push(path.display().to_string());
    }
    if out.json {
        println!("{}", serde_json::to_string_pretty(d)?);
    } else {
        print!("{}", d.to_text());
        if !wrote.is_empty() {
            println!("wrote {}", wrote.join(", "));
        }
    }
    Ok(())
}

fn cli_options(out: &CliOutputs) -> Result<DiagnoseOptions> {
    let mut opts = DiagnoseOptions::default();
    for p in &out.priors {
        nuisance::set_prior(&mut opts.eval.priors, p)?;
    }
    opts.progress = !out.quiet && !out.json;
    Ok(opts)
}

/// `flutterlab diagnose <campaign> [--candidate NAME…] [--prior NAME=WIDTH…] [--json]
/// [--report DIR] [--rrd FILE]`.
pub fn cli_diagnose(manifest: &Path, candidates: &[String], out: &CliOutputs) -> Result<Diagnosis> {
    let mut opts = cli_options(out)?;
    if !candidates.is_empty() {
        opts.candidates = candidates
            .iter()
            .map(|n| library_effect(n))
            .collect::<Result<_>>()?;
    }
    let t0 = Instant::now();
    let (ev, pb) = load_evaluator(manifest, &opts)?;
    let d = diagnose_loaded(&ev, manifest, &opts, t0);
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let d = d?;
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
    /// The ladder: nominal and calibrated baselines, then each prefix of the effect list.
    pub ladder: Vec<ModelScore>,
}

/// Fits `names` on the campaign, one after the other, each jointly with the previous ones
/// and the nuisance (the ladder: calibrated baseline, + the first, + the first two, …), writes
/// the scenario extended with the fitted effects and the calibrated structure and air
/// density to `out` (default `<manifest dir>/<scenario stem>_fitted.ron`) and a manifest
/// `<manifest stem>_fitted.ron` beside the original whose runs point at it, so
/// `flutterlab compare` on that manifest replays the extended model. An integer parameter
/// (the control delay's ticks) is fitted by profile.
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
    let (ev, pb) = load_evaluator(manifest, opts)?;
    let src = the_scenario(&ev)?;
    let (nominal, cal) = calibrate(&ev, opts)?;
    let mut ladder = vec![nominal, cal.score.clone()];
    let mut cur = cal;
    for e in &effects {
        stage(&ev, &format!("fitting {}", e.name()));
        let r = refit(&ev, &cur, e, None, opts)?.ok_or_else(|| {
            invalid!(
                "`{}`: the profile over 0..={} ticks is lowest at 0 ticks: the data want no delay",
                e.name(),
                opts.max_delay_ticks
            )
        })?;
        ladder.push(r.current.score.clone());
        cur = r.current;
    }
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let last = ladder.last().cloned().unwrap_or_else(|| cur.score.clone());
    let names_s = names.join(", ");
    let out = write_fitted_scenario(&ev, &src, &last, &names_s, out)?;
    let new_manifest = write_fitted_manifest(&ev, manifest, &out, &names_s)?;
    let d = Diagnosis {
        campaign: ev.campaign.campaign.name.clone(),
        manifest: manifest.display().to_string(),
        n_runs: ev.runs.len(),
        groups: ev.groups.clone(),
        held_out_by: held_out_by(&ev).into(),
        nominal_at_ceiling: ev.nominal_at_ceiling().0,
        nuisance_names: ev
            .priors
            .iter()
            .map(|p| p.kind.name().to_string())
            .collect(),
        calibration: calibration_of(&last, &ev.priors),
        screening: Vec::new(),
        refits: ladder[2..].to_vec(),
        confounded: Vec::new(),
        found_effects: names.to_vec(),
        verdict: Verdict::Found {
            effect: names_s.clone(),
        },
        verdict_text: format!(
            "fitted {names_s}; the model is at {:.2}× the noise held out",
            last.heldout_ratio
        ),
        reasons: ladder.iter().flat_map(nuisance_confounding).collect(),
        ladder: ladder.clone(),
        simulations: ev.simulations(),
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

/// The one scenario file every run of the campaign uses (`fit` writes one extended scenario).
fn the_scenario(ev: &Evaluator) -> Result<PathBuf> {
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
    Ok(scen_paths.swap_remove(0))
}

/// Writes the scenario `src` extended with `last`'s effects and calibrated nuisance to `out`
/// (default `<campaign dir>/<stem>_fitted.ron`); returns the path written.
fn write_fitted_scenario(
    ev: &Evaluator,
    src: &Path,
    last: &ModelScore,
    names_s: &str,
    out: Option<PathBuf>,
) -> Result<PathBuf> {
    let mut scenario: scenarios::schema::Scenario = scenarios::load_validated(src, &[])?;
    scenario.effects.extend(last.effects.iter().cloned());
    nuisance::apply(&mut scenario, &ev.priors, &last.theta)?;
    let stem = src
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario");
    let out = out.unwrap_or_else(|| ev.campaign.dir.join(format!("{stem}_fitted.ron")));
    let body = ron::ser::to_string_pretty(&scenario, ron::ser::PrettyConfig::default())
        .context("serializing the fitted scenario")?;
    let cal_s: Vec<String> = calibration_of(last, &ev.priors)
        .iter()
        .map(|c| format!("{} {}", c.name, c.shown().0))
        .collect();
    std::fs::write(
        &out,
        format!(
            "// Written by `flutterlab fit` from {} with the fitted effects {names_s}\n// and the calibrated nuisance ({}); the law gain, if calibrated, is not\n// written (each run of the manifest sets its own controller).\n{body}\n",
            src.display(),
            cal_s.join(", ")
        ),
    )
    .map_err(io_error("writing", &out))?;
    Ok(out)
}

/// Writes `<campaign dir>/<manifest stem>_fitted.ron`: the campaign with every run replayed
/// on the fitted scenario `out`; returns its path.
fn write_fitted_manifest(
    ev: &Evaluator,
    manifest: &Path,
    out: &Path,
    names_s: &str,
) -> Result<PathBuf> {
    let mstem = manifest
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("campaign");
    let new_manifest = ev.campaign.dir.join(format!("{mstem}_fitted.ron"));
    let scen_ref = match (
        std::path::absolute(out).ok(),
        std::path::absolute(&ev.campaign.dir).ok(),
    ) {
        (Some(o), Some(d)) if o.parent() == Some(d.as_path()) => {
            PathBuf::from(o.file_name().unwrap_or_default())
        }
        (Some(o), _) => o,
        _ => out.to_path_buf(),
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
    measurements::campaign::write(&new_manifest, &c)?;
    Ok(new_manifest)
}

/// `flutterlab fit <campaign> --effect NAME… [--prior NAME=WIDTH…] [--out scenario.ron]
/// [--json] [--report DIR]`.
pub fn cli_fit(
    manifest: &Path,
    names: &[String],
    scenario_out: Option<PathBuf>,
    out: &CliOutputs,
) -> Result<FitOutput> {
    let opts = cli_options(out)?;
    let (o, d, ev) = fit_campaign(manifest, names, scenario_out, &opts)?;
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

#[cfg(test)]
mod tests {
    use super::Share;

    #[test]
    fn a_recalibration_names_the_values_it_moved_beyond_their_intervals() {
        let c = |name: &str, theta: f64, ci95: f64| super::nuisance::Calibrated {
            name: name.into(),
            theta,
            ci95,
            prior_width: 0.05,
            informed: true,
            determined: true,
        };
        let old = [
            c("heave_mass", -0.3992, 0.0068),
            c("pitch_frequency", -0.0207, 0.0001),
        ];
        let new = [
            c("heave_mass", 0.1690, 0.0113),
            c("pitch_frequency", -0.0207, 0.0001),
        ];
        assert_eq!(
            super::moved_beyond_intervals(&old, &new),
            ["heave_mass -39.92 % → +16.90 %"]
        );
        assert!(super::moved_beyond_intervals(&new, &new).is_empty());
    }

    /// The CI-size null campaign of the test set, synthesized into a temporary folder (kept
    /// while the first value lives): its evaluator and its calibration.
    fn calibrated_ci_null() -> (tempfile::TempDir, super::Evaluator, super::Current) {
        let dir = tempfile::tempdir().unwrap();
        let ev = ci_null(dir.path());
        let (_, cal) = super::calibrate(&ev, &quiet()).unwrap();
        (dir, ev, cal)
    }

    fn ci_null(dir: &std::path::Path) -> super::Evaluator {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let spec_path = root.join("campaigns/testset/ci/null.ron");
        let spec = crate::synth::load_spec(&spec_path).unwrap();
        let opts = crate::synth::SynthOptions {
            out_dir: Some(dir.join("null")),
            progress: false,
        };
        let manifest = crate::synth::synth(&spec, &spec_path, &opts)
            .unwrap()
            .manifest;
        super::load_evaluator(&manifest, &quiet()).unwrap().0
    }

    fn quiet() -> super::DiagnoseOptions {
        super::DiagnoseOptions {
            progress: false,
            ..Default::default()
        }
    }

    /// A best refit stopped at its step limit (here after one step) is fitted on to its
    /// tolerance, at a cost no higher, with a reason; one that converged is left as it is.
    #[test]
    fn a_best_refit_stopped_at_its_limit_is_fitted_on() {
        let (_dir, ev, cal) = calibrated_ci_null();
        let opts = quiet();
        let mut short = opts.clone();
        short.lm.max_iterations = 1;
        let cand = super::library_effect("eccentricity").unwrap();
        let stopped = super::refit(&ev, &cal, &cand, None, &short)
            .unwrap()
            .unwrap();
        assert!(!stopped.current.fit.converged);
        let cost = stopped.current.fit.cost;
        let (done, why) = super::finished(&ev, &cal, stopped, 0, &opts).unwrap();
        let why = why.expect("fitted on");
        assert!(done.current.fit.converged, "{why}");
        assert!(done.current.fit.cost <= cost);
        assert!(done.current.score.iterations > 1);
        assert!(
            why.starts_with(
                "step 1: the best refit, + eccentricity, had stopped at its limit of 1 steps; \
                 fitted on"
            ),
            "{why}"
        );
        let (again, none) = super::finished(&ev, &cal, done, 0, &opts).unwrap();
        assert!(none.is_none() && again.current.fit.converged);
    }

    /// A calibration stopped short of its minimum (here at its start, the nominal model) is
    /// fitted again from a refit's nuisance values that fit the campaign better, and ends
    /// as low as the calibration fitted in full; a calibration at its minimum is not redone.
    #[test]
    fn a_refit_with_better_nuisance_values_restarts_the_calibration() {
        let (_dir, ev, full) = calibrated_ci_null();
        let opts = quiet();
        let mut stop = opts.clone();
        stop.calibration_lm.max_iterations = 0;
        let start = full.layout.start();
        let stopped = super::calibrated(&ev, full.layout.clone(), &start, &stop).unwrap();
        assert!(stopped.fit.cost > 1.1 * full.fit.cost);
        let refit = super::Refit {
            current: full.clone(),
            name: "stand_in".into(),
        };
        let (again, why) = super::recalibration(&ev, &stopped, std::slice::from_ref(&refit), &opts)
            .unwrap()
            .expect("the stopped calibration is redone");
        assert!(again.fit.cost <= full.fit.cost * (1.0 + 1e-3), "{why}");
        assert!(why.contains("stand_in"), "{why}");
        let none = super::recalibration(&ev, &full, std::slice::from_ref(&refit), &opts).unwrap();
        assert!(none.is_none());
    }

    #[test]
    fn a_part_under_the_noise_holds_no_share_of_the_excess() {
        let part = |share| Share {
            label: "1.5–2 Hz".into(),
            share,
            ratio: 1.0,
        };
        assert_eq!(part(0.4321).percent_text(1), "43.2");
        assert_eq!(part(0.0).percent_text(0), "0");
        assert_eq!(part(-1e-6).percent_text(1), "below the noise");
        assert_eq!(part(-0.01).percent_text(0), "below the noise");
    }

    /// A refit that holds out, is present and explains `share` of the excess (held out and
    /// in the fit), improving `improved` of 10 held-out wind speeds.
    fn refit(share: f64, improved: usize) -> super::ModelScore {
        super::ModelScore {
            label: "+ wake_shadowing".into(),
            heldout_stat: -8000.0,
            delta_bic: -9000.0,
            explained_share: share,
            explained_share_train: share,
            effect_test: Some(super::EffectTest {
                kind: "Wald".into(),
                statistic: 300.0,
                dof: 2,
                p_value: 1e-30,
            }),
            consistency: Some(super::Consistency {
                improved,
                groups: 10,
                p_value: analysis::sysid::robust::sign_test_p(improved, 10).unwrap(),
            }),
            ..Default::default()
        }
    }

    /// A refit that stopped at its iteration limit says so beside its values (21 of the full
    /// test set's 63 refits take all 10 steps); a converged one does not. A diagnosis written
    /// before the field existed reads as converged.
    #[test]
    fn a_fit_stopped_at_its_limit_says_so() {
        let mut r = refit(0.6, 10);
        r.iterations = 10;
        r.converged = false;
        let text = super::refit_reason(0, &r);
        assert!(
            text.contains("the fit stopped at its limit of 10 steps before its tolerance"),
            "{text}"
        );
        r.converged = true;
        assert!(!super::refit_reason(0, &r).contains("stopped"));
        let mut json = serde_json::to_value(&r).unwrap();
        json.as_object_mut().unwrap().remove("converged");
        let back: super::ModelScore = serde_json::from_value(json).unwrap();
        assert!(back.converged);
    }

    /// Three groups with noise 100 each: the step takes group 0 from 300 to 200 and group 1
    /// from 200 to 150, and makes the top one (2) worse, 1000 → 1400. Pooled, it explains
    /// −250 of an excess of 1200; without the top, 150 of 300 = 50 %.
    #[test]
    fn the_share_without_the_top_group_leaves_its_residual_out() {
        let (before, after, noise) = ([300.0, 200.0, 1000.0], [200.0, 150.0, 1400.0], [100.0; 3]);
        assert_eq!(super::share_without(&before, &after, &noise, 2), Some(0.5));
        assert_eq!(
            super::share_without(&before, &after, &noise, 0),
            Some(-350.0 / 1000.0)
        );
        assert_eq!(
            super::share_without(&[100.0, 90.0], &[90.0, 80.0], &[100.0; 2], 0),
            None
        );
    }

    /// The first draw's null campaign: held out, 9.0 m/s holds 69 % of the excess (7.60×);
    /// in the fit, 8.0 m/s holds the most and 9.0 m/s 10 %. The summary gives both shares and
    /// the fit's largest part, and a sentence names the part the model fits but does not
    /// predict; a channel whose shares agree gets neither, nor does a location without a
    /// held-out split.
    #[test]
    fn a_part_held_out_worse_than_fitted_is_named_with_both_shares() {
        use super::{Location, Share};
        let sh = |label: &str, share: f64, ratio: f64| Share {
            label: label.into(),
            share,
            ratio,
        };
        let held = Location {
            channels: vec![sh("alpha", 0.42, 5.02), sh("h", 0.3, 3.0)],
            winds: vec![sh("9.0 m/s", 0.69, 7.60), sh("8.0 m/s", 0.05, 2.1)],
            ..Location::default()
        };
        let fit = Location {
            channels: vec![sh("h", 0.35, 2.87), sh("alpha", 0.30, 2.5)],
            winds: vec![
                sh("8.0 m/s", 0.24, 2.87),
                sh("9.0 m/s", 0.10, 2.10),
                sh("0.0 m/s", -0.01, 0.9),
            ],
            ..Location::default()
        };
        assert_eq!(
            held.summary_with_fit(&fit),
            "channel alpha (42 % of the excess held out, 5.02×; 30 % in the fit, 2.50×), \
             9.0 m/s (69 % of the excess held out, 7.60×; 10 % in the fit, 2.10×; the fit's \
             largest: 8.0 m/s, 24 %, 2.87×)"
        );
        let why = held.predicted_worse_than_fitted(&fit);
        assert_eq!(why.len(), 1, "{why:?}");
        assert!(
            why[0].starts_with(
                "9.0 m/s holds 69 % of the excess held out (7.60×) but 10 % of the fit's (2.10×)"
            ),
            "{why:?}"
        );
        assert_eq!(held.summary_with_fit(&held), held.summary());
        assert!(held.predicted_worse_than_fitted(&held).is_empty());
    }

    /// The first draw's damping-coupling calibration: the sandwich fixes the heave mass to
    /// ±0.35 %, the jackknife widens it to ±41 %, 8 times its prior's 95 % range of ±9.8 %.
    /// The value is informed but not determined: it moves with the group left out. A narrow
    /// interval is determined, one the sandwich does not narrow is the prior's.
    #[test]
    fn a_calibrated_value_that_moves_with_the_group_left_out_is_not_determined() {
        use super::nuisance::Undetermined;
        let param = |name: &str, value: f64, ci95: f64, identifiable: bool| super::FittedParam {
            name: format!("nuisance.{name}"),
            unit: "–".into(),
            value,
            ci95,
            lower: -0.8,
            upper: 0.8,
            identifiable,
            at_bound: false,
            nuisance: true,
        };
        let mut m = refit(0.9, 10);
        m.parameters = vec![
            param("heave_mass", -0.3996, 0.4123, true),
            param("pitch_inertia", 0.01, 0.0871, true),
            param("pitch_frequency", -0.0207, 0.0012, true),
            param("heave_damping", 0.1, 0.97, false),
        ];
        let cal = super::calibration_of(&m, &super::nuisance::default_priors());
        let states: Vec<_> = cal
            .iter()
            .map(|c| (c.informed, c.determined, c.undetermined()))
            .collect();
        assert_eq!(
            states,
            [
                (true, false, Some(Undetermined::MovesWithGroup)),
                (true, true, None),
                (true, true, None),
                (false, false, Some(Undetermined::Prior)),
            ]
        );
        // 0.0871 < 0.9 × 1.96 × 0.05 = 0.0882 ≤ 0.0883.
        m.parameters[1].ci95 = 0.0883;
        let cal = super::calibration_of(&m, &super::nuisance::default_priors());
        assert_eq!(cal[1].undetermined(), Some(Undetermined::MovesWithGroup));
    }

    /// An effect parameter held at a bound other than its absent value is refused however
    /// much the effect explains; one at its absent bound (a coefficient at 0) is not.
    #[test]
    fn an_effect_at_its_physical_bound_is_refused() {
        let opts = super::DiagnoseOptions::default();
        let param = |name: &str, value: f64| super::FittedParam {
            name: name.into(),
            unit: "mm".into(),
            value,
            ci95: 1.0,
            lower: -100.0,
            upper: 100.0,
            identifiable: true,
            at_bound: value <= -100.0 || value >= 100.0,
            nuisance: false,
        };
        let mut r = refit(0.9, 10);
        r.parameters = vec![
            param("laser_geometry.d_error_mm", 5.7),
            param("laser_geometry.l_error_mm", -100.0),
        ];
        let no = super::acceptance(&r, 10, &opts).unwrap_err();
        assert!(no.material && !no.only_immaterial);
        assert_eq!(no.why.len(), 1, "{:?}", no.why);
        assert!(
            no.why[0].starts_with("laser_geometry.l_error_mm at its bound -100 mm, where the data would take it further"),
            "{:?}",
            no.why
        );
        r.parameters[1] = super::FittedParam {
            lower: 0.0,
            at_bound: true,
            ..param("amplitude_damping.pitch_coefficient", 0.0)
        };
        assert!(super::acceptance(&r, 10, &opts).is_ok());
    }

    /// Issue 21: a weak real effect on data with an unmodellable floor explains under half
    /// of the excess but helps at every wind speed; a stand-in for the floor helps at some.
    #[test]
    fn a_smaller_share_is_material_only_when_it_holds_out_consistently() {
        let opts = super::DiagnoseOptions::default();
        let ok = super::acceptance(&refit(0.6, 6), 10, &opts);
        assert!(ok.is_ok_and(|t| t.contains("60 % of the excess held out")));
        let ok = super::acceptance(&refit(0.4, 10), 10, &opts).unwrap();
        assert!(ok.contains("10 of 10 groups"), "{ok}");
        let ok = super::acceptance(&refit(0.4, 9), 10, &opts);
        assert!(ok.is_ok(), "9 of 10: p = 0.011");
        let no = super::acceptance(&refit(0.4, 8), 10, &opts).unwrap_err();
        assert!(no.only_immaterial && !no.material);
        assert!(no.why[0].contains("8 of 10 groups"), "{:?}", no.why);
        let no = super::acceptance(&refit(0.2, 10), 10, &opts).unwrap_err();
        assert!(no.only_immaterial);
        assert!(
            no.why[0].contains("under 25 % with any consistency"),
            "{:?}",
            no.why
        );
    }

    /// Issue 22: a stray `–` followed every dimensionless parameter in the text.
    #[test]
    fn a_dimensionless_parameter_has_no_unit_in_text() {
        let mut p = super::FittedParam {
            name: "flap_inertia.scale".into(),
            unit: "–".into(),
            value: 1.0881,
            ci95: 0.221,
            lower: 0.0,
            upper: 3.0,
            identifiable: true,
            at_bound: false,
            nuisance: false,
        };
        assert_eq!(
            super::fmt_param(&p),
            "flap_inertia.scale = 1.0881 ± 2.21e-1"
        );
        p.unit = "mm".into();
        assert_eq!(
            super::fmt_param(&p),
            "flap_inertia.scale = 1.0881 ± 2.21e-1 mm"
        );
    }

    /// The law timing is a shift in control ticks, not a relative change: it printed as
    /// "+31.11 %" for 0.31 ticks. The control delay's whole ticks print as a tick range.
    #[test]
    fn the_law_timing_prints_in_ticks_and_the_delay_as_a_range() {
        let mut p = super::FittedParam {
            name: "nuisance.law_timing".into(),
            unit: "–".into(),
            value: 0.3111,
            ci95: 0.0707,
            lower: -0.5,
            upper: 0.5,
            identifiable: true,
            at_bound: false,
            nuisance: true,
        };
        assert_eq!(
            super::fmt_param(&p),
            "nuisance.law_timing = +0.31 ticks ± 0.07 ticks"
        );
        p.name = "nuisance.pitch_frequency".into();
        assert_eq!(
            super::fmt_param(&p),
            "nuisance.pitch_frequency = +31.11 % ± 7.07 %"
        );
        let d = super::FittedParam {
            name: super::CONTROL_DELAY_TICKS.into(),
            unit: "ticks".into(),
            value: 2.0,
            ci95: 1.0,
            lower: 0.0,
            upper: 12.0,
            nuisance: false,
            ..p
        };
        assert_eq!(
            super::fmt_param(&d),
            "control_delay.ticks = 2 (95 %: 1–3 ticks)"
        );
    }

    /// Two ticks of the delay's profile interval whose fitted timings differ by a tick: the
    /// data fix the latency, and the ticks and the timing are perfectly anti-correlated.
    #[test]
    fn ticks_that_trade_against_the_timing_are_anti_correlated() {
        let point = |ticks: u32, timing: f64| super::fit::TickPoint {
            ticks,
            residual: Vec::new(),
            cost: 0.0,
            theta: vec![0.0, timing],
        };
        let (a, b) = (point(1, 0.5), point(2, -0.46));
        let c = super::tick_timing_correlation(&[&a, &b], 1).unwrap();
        assert!((c + 1.0).abs() < 1e-12, "{c}");
        assert!(super::tick_timing_correlation(&[&a], 1).is_none());
        assert!(super::tick_timing_correlation(&[&a, &point(2, 0.5)], 1).is_none());
    }
}
