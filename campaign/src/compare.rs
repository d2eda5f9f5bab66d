//! `flutterlab compare`: replays every run of a measurement campaign through the model under
//! the run's own conditions and says, channel by channel and operating point by operating
//! point, where the model reaches the noise ceiling and where it does not.
//!
//! [`CompareReport`] is the whole result: everything the HTML report and the Rerun overlay
//! plot, and the JSON `--json` prints. All times are s, frequencies Hz, damping ratios are
//! fractions of critical, fits are percent.

use serde::{Deserialize, Serialize};

use crate::channels::{CHANNEL_UNITS, CHANNELS, FIRST_FLAP_CHANNEL, channel_label};

/// Everything `compare` found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareReport {
    /// The campaign's name.
    pub campaign: String,
    /// The manifest compared, as given.
    pub manifest: String,
    /// Names of the model scenarios the runs were replayed with (distinct, sorted).
    pub models: Vec<String>,
    /// Channel names, [`CHANNELS`].
    pub channels: Vec<String>,
    /// Channel units, [`CHANNEL_UNITS`].
    pub channel_units: Vec<String>,
    /// One entry per campaign run, in manifest order.
    pub runs: Vec<RunComparison>,
    /// The distinct (control case, wind speed) pairs, sorted by case then wind speed.
    pub operating_points: Vec<OperatingPoint>,
    /// Fit heat map: channels × operating points.
    pub heatmap: FitHeatmap,
    /// Flutter speed seen in the campaign against the model's, per control case.
    pub flutter: Vec<FlutterComparison>,
    /// Plain sentences, most important first, each with its evidence.
    pub findings: Vec<Finding>,
    /// True when no channel of any run is flagged (fit within the tolerance of its ceiling
    /// and residual white): "the model reaches the noise ceiling on every channel".
    pub at_ceiling_everywhere: bool,
    /// The thresholds used to flag channels.
    pub thresholds: Thresholds,
}

/// The thresholds `compare` flags with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// A channel is flagged when its residual RMS exceeds its noise RMS by more than this
    /// fraction (default `crate::residual::CEILING_TOLERANCE`, 10 %).
    pub residual_over_noise: f64,
    /// Significance level of the Ljung–Box whiteness test.
    pub ljung_box_alpha: f64,
    /// Channels whose standard deviation is below this multiple of their noise RMS carry no
    /// signal (e.g. fixed flaps); they are reported but never flagged by fit.
    pub min_signal_to_noise: f64,
}

/// One run replayed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunComparison {
    /// The run's id in the manifest.
    pub id: String,
    /// Its data file as named in the manifest.
    pub data: String,
    /// The model scenario's name.
    pub model: String,
    /// Mean wind speed, m/s.
    pub wind_mps: f64,
    /// The control case as a short label (e.g. `none`, `leading pitch g=1.2 d=0.135s`).
    pub control: String,
    /// Repeat index within the operating point.
    pub repeat: u32,
    /// Index into [`CompareReport::operating_points`].
    pub operating_point: usize,
    /// Samples compared (after repairs and alignment).
    pub n_samples: usize,
    /// Sample period of the compared series, s.
    pub dt_s: f64,
    /// Repairs the reader made (gaps filled, rows dropped), as text; empty when none.
    pub repairs: String,
    /// When the data's safety switch tripped (a laser beyond its limit), s; null if it did not.
    pub data_trip_s: Option<f64>,
    /// When the model's did, s.
    pub model_trip_s: Option<f64>,
    /// Per channel, in [`CHANNELS`] order.
    pub channels: Vec<ChannelComparison>,
    /// Per-DOF equation-error residuals (h, α, β).
    pub equation_error: Vec<EquationError>,
    /// Modal estimates of this run, data against model replay.
    pub modes: Vec<ModeEstimate>,
    /// Measured and model series for plots, decimated.
    pub series: RunSeries,
}

impl RunComparison {
    /// Whether the report and its `.rrd` draw channel `k` (`name`, [`CHANNELS`] order): the
    /// deck's three channels always, a flap channel only when it carries signal (a fixed
    /// flap's encoder noise, autoscaled, looks like motion).
    pub fn draws_channel(&self, k: usize, name: &str) -> bool {
        k < FIRST_FLAP_CHANNEL || self.channels.iter().any(|c| c.name == name && c.has_signal)
    }
}

/// Measured and model series of one run, decimated for plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSeries {
    /// Every `decimation`-th compared sample is kept.
    pub decimation: usize,
    /// Times, s.
    pub t_s: Vec<f64>,
    /// Measured values per channel (outer index: [`CHANNELS`]), channel units.
    pub measured: Vec<Vec<f64>>,
    /// Model values per channel, channel units.
    pub model: Vec<Vec<f64>>,
}

/// One channel of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelComparison {
    /// The channel's name ([`CHANNELS`]).
    pub name: String,
    /// fit % = 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖).
    pub fit_pct: f64,
    /// The fit a perfect model would reach given the noise: 100 (1 − σ_n √N / ‖y − ȳ‖).
    pub ceiling_pct: f64,
    /// RMS of the residual y − ŷ, channel units.
    pub residual_rms: f64,
    /// Noise RMS of the channel, channel units: [`crate::residual`]'s estimate from the
    /// residual's band above 25 Hz (at most the residual RMS), shared with diagnose.
    pub noise_rms: f64,
    /// Standard deviation of the measured channel, channel units.
    pub signal_std: f64,
    /// True when the channel carries signal above [`Thresholds::min_signal_to_noise`].
    pub has_signal: bool,
    /// Ljung–Box whiteness of the residual.
    pub ljung_box: LjungBoxResult,
    /// Largest normalized cross-correlation of the residual with the flap commands (the
    /// measured flap angles), with its lag and the 99 % bound; null for the flap channels.
    pub xcorr_flap: Option<XcorrResult>,
    /// Residual spectrum against the noise floor.
    pub spectrum: ResidualSpectrum,
    /// Sliding-window RMS of the residual, channel units.
    pub sliding_error: SlidingError,
    /// True when this channel fails: residual above noise by more than the threshold, or
    /// not white, where the channel carries signal.
    pub flagged: bool,
    /// Why it is flagged (empty when not).
    pub reasons: Vec<String>,
}

/// Ljung–Box test of a residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LjungBoxResult {
    /// Number of lags.
    pub lags: usize,
    /// The Q statistic.
    pub q: f64,
    /// Its p-value under whiteness (χ² with `lags` degrees of freedom).
    pub p_value: f64,
    /// p ≥ α.
    pub white: bool,
}

/// The strongest residual–input cross-correlation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct XcorrResult {
    /// Which input (a flap channel name).
    pub input: String,
    /// Normalized cross-correlation at the peak.
    pub peak: f64,
    /// Lag of the peak, s (positive: residual follows the input).
    pub lag_s: f64,
    /// 99 % bound for white, uncorrelated series (≈ 2.58/√N).
    pub bound: f64,
    /// |peak| > bound.
    pub significant: bool,
}

/// Welch spectrum of a residual and the channel's noise floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualSpectrum {
    /// Frequencies, Hz.
    pub f_hz: Vec<f64>,
    /// One-sided power spectral density of the residual, unit²/Hz.
    pub psd: Vec<f64>,
    /// The white-noise floor σ_n² / (f_s / 2), unit²/Hz.
    pub noise_floor: f64,
    /// Frequency of the highest residual peak above the floor, Hz (null: none above it).
    pub peak_hz: Option<f64>,
    /// That peak's height over the floor (ratio).
    pub peak_over_floor: Option<f64>,
    /// The record's frequency resolution at the peak, Hz (2 / T).
    #[serde(default)]
    pub resolution_hz: Option<f64>,
    /// The nearest identified mode (name, Hz) within the resolution.
    #[serde(default)]
    pub peak_mode: Option<(String, f64)>,
}

/// Sliding-window RMS of a residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlidingError {
    /// Window length, s.
    pub window_s: f64,
    /// Window centres, s.
    pub t_s: Vec<f64>,
    /// RMS in each window, channel units.
    pub rms: Vec<f64>,
}

/// Equation-error residual of one equation of motion along the measured trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EquationError {
    /// `h`, `alpha` or `beta`.
    pub dof: String,
    /// RMS of r = q̈_measured − q̈_model(q, q̇, flaps, wind), m/s² or rad/s².
    pub rms: f64,
    /// The same for the model replay's processed trajectory (what processing alone leaves).
    pub model_rms: f64,
    /// rms / model_rms: how much worse the data satisfy this equation than the model's own
    /// trajectory (the data's noise raises it: compare DOFs and campaigns, not with 1).
    pub ratio: f64,
}

/// A mode's frequency and damping identified from one signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeEstimate {
    /// Which channel it was identified on.
    pub channel: String,
    /// Method: `era` or `envelope`.
    pub method: String,
    /// From the data.
    pub data: Option<Modal>,
    /// From the model replay (same method, same processing).
    pub model_replay: Option<Modal>,
    /// Amplitude dependence from the Hilbert envelope: (amplitude, frequency, damping) for the
    /// data, channel units / Hz / fraction.
    pub amplitude_dependence: Vec<AmplitudePoint>,
    /// The data's damping ratio ± 2 standard errors, from the scatter of the 1 s envelope
    /// windows (every other one: they overlap by half); null with fewer than three.
    #[serde(default)]
    pub damping_interval: Option<(f64, f64)>,
    /// The data's frequency ± 2 standard errors, Hz (as `damping_interval`).
    #[serde(default)]
    pub freq_interval_hz: Option<(f64, f64)>,
    /// Why the estimate is not to be trusted (null: nothing known against it).
    #[serde(default)]
    pub note: Option<String>,
}

/// ± 2 standard errors of the mean of `v` (independent values), as (low, high) around
/// `centre`; `None` with fewer than three values.
fn two_se_interval(centre: f64, v: &[f64]) -> Option<(f64, f64)> {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 3 {
        return None;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = sd / n.sqrt();
    Some((centre - 2.0 * se, centre + 2.0 * se))
}

/// Fill the intervals of a run's mode estimates from the scatter of their envelope windows.
fn qualify_modes(est: &mut [ModeEstimate]) {
    for m in est.iter_mut() {
        let Some(d) = m.data else { continue };
        let every_other: Vec<&AmplitudePoint> = m.amplitude_dependence.iter().step_by(2).collect();
        let z: Vec<f64> = every_other.iter().map(|p| p.damping).collect();
        let f: Vec<f64> = every_other.iter().map(|p| p.freq_hz).collect();
        m.damping_interval = two_se_interval(d.damping, &z);
        m.freq_interval_hz = two_se_interval(d.freq_hz, &f);
    }
}

/// Frequency and damping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Modal {
    /// Damped natural frequency, Hz.
    pub freq_hz: f64,
    /// Damping ratio.
    pub damping: f64,
}

/// Frequency and damping at one amplitude (envelope analysis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AmplitudePoint {
    /// Envelope amplitude, channel units.
    pub amplitude: f64,
    /// Instantaneous frequency, Hz.
    pub freq_hz: f64,
    /// Local damping ratio.
    pub damping: f64,
}

/// One (control case, wind speed) pair of the campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// A short label, e.g. `none @ 8.0 m/s`.
    pub label: String,
    /// Control case label (as [`RunComparison::control`]).
    pub control: String,
    /// Mean wind speed, m/s.
    pub wind_mps: f64,
    /// Indices of its runs in [`CompareReport::runs`].
    pub runs: Vec<usize>,
    /// The modes identified from the data (median over runs) against the model's eigenvalues
    /// at this wind speed.
    pub modes: Vec<ModeComparison>,
}

/// A mode at one operating point: identified from the data against the model's eigenvalue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeComparison {
    /// The model mode's name (`heave`, `pitch`, `roll` by dominant DOF).
    pub mode: String,
    /// The model eigenvalue's frequency and damping at this wind speed.
    pub model: Modal,
    /// Identified from the data (median over the operating point's runs); null when not found.
    pub data: Option<Modal>,
    /// How: `envelope`, `era`, `envelope+era` (runs differ) or `none` (not found).
    pub method: String,
    /// "not resolvable in this record: …" when another model mode at this wind speed lies
    /// within the record's resolution 2 / T (the band-pass then holds both and their beat
    /// reads as damping); null otherwise.
    #[serde(default)]
    pub note: Option<String>,
}

/// Channels × operating points fit map (medians over repeats).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitHeatmap {
    /// Row labels: channels.
    pub channels: Vec<String>,
    /// Column labels: operating points.
    pub operating_points: Vec<String>,
    /// fit % [channel][operating point]; null where the channel carries no signal.
    pub fit_pct: Vec<Vec<Option<f64>>>,
    /// ceiling % [channel][operating point].
    pub ceiling_pct: Vec<Vec<Option<f64>>>,
    /// flagged in any run of that operating point [channel][operating point].
    pub flagged: Vec<Vec<bool>>,
}

/// Flutter speed seen against predicted for one control case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlutterComparison {
    /// The control case.
    pub control: String,
    /// The model's flutter speed (eigen analysis of the model deck with this case's law), m/s.
    pub predicted_mps: Option<f64>,
    /// Its frequency, Hz.
    pub predicted_freq_hz: Option<f64>,
    /// Lowest wind speed where an identified damping turns negative (linear interpolation
    /// between operating points) or a run trips the safety switch, m/s; null: not seen.
    pub seen_mps: Option<f64>,
    /// How `seen_mps` was found, or why it is null (e.g. "no run above 9 m/s").
    pub seen_basis: String,
    /// Highest wind speed of the campaign for this case, m/s.
    pub max_wind_mps: f64,
}

/// A plain sentence and its evidence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// The sentence, e.g. "heave fails at every operating point of case none, residual
    /// peak near 1.6 Hz, growing with wind speed".
    pub sentence: String,
    /// The channel it is about, if one.
    pub channel: Option<String>,
    /// Operating point labels it concerns.
    pub operating_points: Vec<String>,
    /// The numbers behind it (one short line each).
    pub evidence: Vec<String>,
    /// Ranking score (ceiling − fit, summed over the operating points), percent points.
    pub score: f64,
    /// Channels whose failure follows this one (their residual peaks at the same
    /// frequency, within the resolution): consequences grouped under their cause.
    #[serde(default)]
    pub following: Vec<String>,
}

// ---------------------------------------------------------------------------------------
// The comparison.
// ---------------------------------------------------------------------------------------

use std::path::Path;

use analysis::sysid::{self, median, rms};
use measurements::campaign::ControlCase;
use measurements::{LoadedCampaign, Measurement, ProcessOptions, Processed, ReadOptions, process};
use plant::inputs::{FlapInputs, FlapMotion, FlapPair, SectionWinds};
use plant::model::{AeroelasticDeck, N_DECK_STATES};
use rayon::prelude::*;
use scenarios::schema::Scenario;

use crate::channels::channels_of;
use crate::{Context, Result, bail};
use rig::flutter_analysis::{self, FlutterMethod};

pub use crate::residual::{NOISE_BAND_MIN_HZ, PEAK_BAND_HZ, PEAK_OVER_FLOOR};
/// Sliding-error window, s.
pub const SLIDING_WINDOW_S: f64 = 0.5;
/// Largest lag of the residual–flap cross-correlation, s.
pub const XCORR_MAX_LAG_S: f64 = 0.5;

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            residual_over_noise: crate::residual::CEILING_TOLERANCE,
            ljung_box_alpha: 0.01,
            min_signal_to_noise: crate::residual::MIN_SIGNAL_TO_NOISE,
        }
    }
}

/// Options of [`compare`].
#[derive(Debug, Clone)]
pub struct CompareOptions {
    /// Flagging thresholds.
    pub thresholds: Thresholds,
    /// Keep every n-th sample in the plot series.
    pub decimation: usize,
    /// Reader options (gap repair).
    pub read: ReadOptions,
    /// Processing (the rig's, default).
    pub process: ProcessOptions,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Also run the eigen analysis per control case (modal comparison and predicted
    /// flutter speed).
    pub eigen: bool,
    /// Stop (with [`crate::Interrupted`]) before the next replay once this is set.
    pub interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            thresholds: Thresholds::default(),
            decimation: 4,
            read: ReadOptions::default(),
            process: ProcessOptions::default(),
            progress: false,
            eigen: true,
            interrupt: None,
        }
    }
}

/// The control case as a short label.
pub fn case_label(c: &ControlCase) -> String {
    let law = |edge: &str, l: &smartbridge::DelayedLaw| {
        format!("{edge} {} g={} d={}s", l.input.name(), l.gain, l.delay_s)
    };
    match c {
        ControlCase::Scenario => "scenario".into(),
        ControlCase::None => "none".into(),
        ControlCase::Leading(l) => law("leading", l),
        ControlCase::Trailing(l) => law("trailing", l),
        ControlCase::Both(l) => law("both", l),
    }
}

/// The control case of a run as a label, naming the scenario's own controller when the
/// manifest keeps it (`plugin decentralized`, `scenario AmplitudePhase`) instead of merging
/// every such run into one case "scenario".
pub fn run_case_label(c: &ControlCase, s: &Scenario) -> String {
    fn of(cfg: &controllers::ControllerConfig) -> String {
        use controllers::ControllerConfig as C;
        match cfg {
            C::Plugin(p) => {
                let stem = p
                    .library
                    .file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default();
                format!("plugin {}", stem.trim_start_matches("lib"))
            }
            C::Triggered(t) => of(&t.inner),
            C::Fixed(f) if f.angles_deg.iter().all(|a| *a == 0.0) => "none".into(),
            other => {
                let text = ron::to_string(other).unwrap_or_default();
                let name: String = text
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                format!(
                    "scenario {}",
                    if name.is_empty() { "controller" } else { &name }
                )
            }
        }
    }
    match c {
        ControlCase::Scenario => of(&s.controller),
        other => case_label(other),
    }
}

/// The operating points (case label, wind speed, m/s) of runs, once each, sorted by case
/// label then wind speed (compare's tables, diagnose's scores).
pub(crate) fn operating_points<'a>(
    runs: impl Iterator<Item = (&'a str, f64)>,
) -> Vec<(String, f64)> {
    let mut keys: Vec<(String, f64)> = runs.map(|(c, w)| (c.to_string(), w)).collect();
    keys.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    keys.dedup();
    keys
}

/// Replays every run of the campaign `manifest` and compares (module documentation).
///
/// Errors: an unreadable manifest, scenario or data file (the message names the file and
/// line), a run whose model fails to simulate.
pub fn compare(manifest: &Path, opts: &CompareOptions) -> Result<CompareReport> {
    let loaded = LoadedCampaign::load(manifest)?;
    let runs = loaded.runs().to_vec();
    let bar = crate::progress_bar(runs.len(), "compare", opts.progress);
    let replayed: Vec<(RunComparison, Scenario)> = runs
        .par_iter()
        .map(|r| {
            let out = compare_run(&loaded, r, opts).with_context(|| format!("run `{}`", r.id));
            bar.inc(1);
            out
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    let (mut runs_cmp, scenarios): (Vec<RunComparison>, Vec<Scenario>) =
        replayed.into_iter().unzip();

    let keys = operating_points(runs_cmp.iter().map(|r| (r.control.as_str(), r.wind_mps)));
    for r in runs_cmp.iter_mut() {
        r.operating_point = keys
            .iter()
            .position(|k| k.0 == r.control && k.1 == r.wind_mps)
            .unwrap_or(0);
    }

    // Eigen analysis once per control case, on the first run's scenario of that case.
    let mut cases: Vec<String> = keys.iter().map(|k| k.0.clone()).collect();
    cases.dedup();
    let eigen: Vec<Option<flutter_analysis::FlutterReport>> = if opts.eigen {
        cases
            .par_iter()
            .map(|c| {
                let i = runs_cmp.iter().position(|r| &r.control == c)?;
                flutter_analysis::analyze(&scenarios[i], FlutterMethod::Eigen, &[]).ok()
            })
            .collect()
    } else {
        vec![None; cases.len()]
    };

    let operating_points: Vec<OperatingPoint> = keys
        .iter()
        .enumerate()
        .map(|(k, (control, wind))| {
            let members: Vec<usize> = (0..runs_cmp.len())
                .filter(|&i| runs_cmp[i].operating_point == k)
                .collect();
            let ci = cases.iter().position(|c| c == control).unwrap_or(0);
            OperatingPoint {
                label: format!("{control} @ {wind:.1} m/s"),
                control: control.clone(),
                wind_mps: *wind,
                modes: mode_comparisons(&runs_cmp, &members, eigen[ci].as_ref(), *wind),
                runs: members,
            }
        })
        .collect();

    let flutter = cases
        .iter()
        .zip(&eigen)
        .map(|(c, e)| flutter_comparison(c, e.as_ref(), &runs_cmp, &operating_points))
        .collect();
    let heatmap = heatmap(&runs_cmp, &operating_points);
    let findings = findings(&runs_cmp, &operating_points, &opts.thresholds);
    let at_ceiling = runs_cmp
        .iter()
        .all(|r| r.channels.iter().all(|c| !c.flagged));
    let mut models: Vec<String> = runs_cmp.iter().map(|r| r.model.clone()).collect();
    models.sort();
    models.dedup();
    Ok(CompareReport {
        campaign: loaded.campaign.name.clone(),
        manifest: manifest.display().to_string(),
        models,
        channels: CHANNELS.iter().map(|s| s.to_string()).collect(),
        channel_units: CHANNEL_UNITS.iter().map(|s| s.to_string()).collect(),
        runs: runs_cmp,
        operating_points,
        heatmap,
        flutter,
        findings,
        at_ceiling_everywhere: at_ceiling,
        thresholds: opts.thresholds,
    })
}

/// The model's processed replay of a run and the data's, aligned sample by sample.
struct Aligned {
    data: Processed,
    model: Processed,
    /// Model index of data sample 0.
    offset: usize,
    n: usize,
}

fn align(data: Processed, model: Processed) -> Result<Aligned> {
    let dt = data.positions.dt_s;
    if (dt - model.positions.dt_s).abs() > 1e-6 * dt {
        bail!(
            "the data are sampled every {:.6} s, the model records every {:.6} s: set the scenario's run.engine.record_period_s to the data's period",
            dt,
            model.positions.dt_s
        );
    }
    let off = ((data.positions.t_s[0] - model.positions.t_s[0]) / dt).round();
    if off < 0.0 {
        bail!(
            "the data start at {} s, before the model's first sample",
            data.positions.t_s[0]
        );
    }
    let offset = off as usize;
    let n = data
        .positions
        .t_s
        .len()
        .min(model.positions.t_s.len().saturating_sub(offset));
    if n < 64 {
        bail!("only {n} samples overlap between data and model (need 64)");
    }
    Ok(Aligned {
        data,
        model,
        offset,
        n,
    })
}

fn compare_run(
    loaded: &LoadedCampaign,
    run: &measurements::CampaignRun,
    opts: &CompareOptions,
) -> Result<(RunComparison, Scenario)> {
    crate::check_interrupt(&opts.interrupt)?;
    let data = loaded.read(run, &opts.read)?;
    // Released runs start where their own lasers read (the manifest's `start`, default
    // `FromLasers`): a pull-up set by hand is millimetres off its nominal height.
    let (s, _) = loaded.scenario_for_data(run, &data)?;
    let sim = rig::simulate::simulate(&s)?;
    let model_m = Measurement::from_frames(&sim.frames, sim.step_ns)?;
    let lasers = &s.sensors.lasers;
    let pd = process(&data, lasers, &opts.process)?;
    let pm = process(&model_m, lasers, &opts.process)?;
    let a = align(pd, pm)?;
    let (n, off, dt) = (a.n, a.offset, a.data.positions.dt_s);
    let yd = channels_of(&a.data.positions.q, &a.data.positions.flaps_rad);
    let ym = channels_of(&a.model.positions.q, &a.model.positions.flaps_rad);
    let flap_inputs: Vec<(&str, &[f64])> = (3..CHANNELS.len())
        .map(|k| (CHANNELS[k], &yd[k][..n]))
        .filter(|(_, u)| {
            let m = u.iter().sum::<f64>() / n as f64;
            u.iter().any(|v| (v - m).abs() > 1e-9)
        })
        .collect();
    let channels = (0..CHANNELS.len())
        .map(|k| {
            channel_comparison(
                CHANNELS[k],
                &yd[k][..n],
                &ym[k][off..off + n],
                dt,
                (k < FIRST_FLAP_CHANNEL).then_some(flap_inputs.as_slice()),
                &opts.thresholds,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let (deck, _) = rig::build::deck(&s)?;
    let equation_error = equation_errors(&deck, &a, run.wind_mps, &channels, &opts.process)
        .context("equation-error residuals")?;
    let thr = s.run.safety.threshold_mm;
    let data_trip_s = (0..data.len())
        .find(|&k| data.lasers_mm.iter().any(|l| l[k].abs() > thr))
        .map(|k| data.t_s[k]);
    let model_trip_s = sim
        .safety_trip_step
        .map(|st| recorder::step_time_s(st, sim.step_ns));
    let dec = opts.decimation.max(1);
    let series = RunSeries {
        decimation: dec,
        t_s: a.data.positions.t_s[..n]
            .iter()
            .step_by(dec)
            .copied()
            .collect(),
        measured: (0..CHANNELS.len())
            .map(|k| yd[k][..n].iter().step_by(dec).copied().collect())
            .collect(),
        model: (0..CHANNELS.len())
            .map(|k| ym[k][off..off + n].iter().step_by(dec).copied().collect())
            .collect(),
    };
    let mut modes = run_modes(&a, &channels);
    let mut channels = channels;
    let named = named_modes(&s, &modes);
    name_peaks(&mut channels, &named);
    qualify_modes(&mut modes);
    Ok((
        RunComparison {
            id: run.id.clone(),
            data: run.data.display().to_string(),
            model: s.name.clone(),
            wind_mps: run.wind_mps,
            control: run_case_label(&run.control, &s),
            repeat: run.repeat,
            operating_point: 0,
            n_samples: n,
            dt_s: dt,
            repairs: if data.repairs.is_empty() {
                String::new()
            } else {
                data.repairs.to_string()
            },
            data_trip_s,
            model_trip_s,
            channels,
            equation_error,
            modes,
            series,
        },
        s,
    ))
}

fn channel_comparison(
    name: &str,
    y: &[f64],
    yhat: &[f64],
    dt: f64,
    flaps: Option<&[(&str, &[f64])]>,
    th: &Thresholds,
) -> Result<ChannelComparison> {
    let n = y.len();
    let resid: Vec<f64> = y.iter().zip(yhat).map(|(a, b)| a - b).collect();
    let cr = crate::residual::channel_residual(name, y, yhat, dt, th.min_signal_to_noise)?;
    let (residual_rms, noise_rms, signal_std) = (cr.residual_rms, cr.noise_rms, cr.signal_std);
    let (fit_pct, ceiling_pct, has_signal) = (cr.fit_pct, cr.ceiling_pct, cr.has_signal);
    let lb = sysid::residual::ljung_box(&resid, sysid::residual::default_lags(n), 0)
        .with_context(|| format!("{name}: Ljung–Box"))?;
    let ljung_box = LjungBoxResult {
        lags: lb.lags,
        q: lb.q,
        p_value: lb.p_value,
        white: lb.is_white(th.ljung_box_alpha),
    };
    let max_lag = ((XCORR_MAX_LAG_S / dt).round() as usize).min(n / 4);
    let xcorr_flap = match flaps {
        Some(inputs) if !inputs.is_empty() && residual_rms > 0.0 => {
            strongest_flap_correlation(name, &resid, inputs, max_lag, dt)?
        }
        _ => None,
    };
    let spectrum = residual_spectrum(&resid, dt, noise_rms)?;
    let sliding_error = sliding_error(name, &resid, dt)?;
    let mut reasons = Vec::new();
    let excess = if noise_rms > 0.0 {
        residual_rms / noise_rms - 1.0
    } else if residual_rms > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    let flagged = has_signal && excess > th.residual_over_noise;
    if flagged {
        reasons.push(format!(
            "residual RMS {:.3e} is {:.0} % above the noise RMS {:.3e}",
            residual_rms,
            100.0 * excess,
            noise_rms
        ));
        if !ljung_box.white {
            reasons.push(format!(
                "residual not white (Ljung–Box Q = {:.0}, p = {:.1e})",
                ljung_box.q, ljung_box.p_value
            ));
        }
        if let Some(x) = xcorr_flap.as_ref().filter(|x| x.significant) {
            reasons.push(format!(
                "residual correlates with {} (r = {:.2} at {:.3} s)",
                x.input, x.peak, x.lag_s
            ));
        }
        // The spectral peak's reason is added by `name_peaks` once the run's modes are known.
    }
    Ok(ChannelComparison {
        name: name.to_string(),
        fit_pct,
        ceiling_pct,
        residual_rms,
        noise_rms,
        signal_std,
        has_signal,
        ljung_box,
        xcorr_flap,
        spectrum,
        sliding_error,
        flagged,
        reasons,
    })
}

/// The flap input whose cross-correlation with the residual `resid` peaks highest within
/// ±`max_lag` samples, with that peak, its lag and its significance bound.
fn strongest_flap_correlation(
    name: &str,
    resid: &[f64],
    inputs: &[(&str, &[f64])],
    max_lag: usize,
    dt: f64,
) -> Result<Option<XcorrResult>> {
    let mut best: Option<XcorrResult> = None;
    for (iname, u) in inputs {
        let c = sysid::residual::cross_correlation(resid, u, max_lag)
            .with_context(|| format!("{name} × {iname}"))?;
        let (i, v) = c
            .values
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map(|(i, v)| (i, *v))
            .unwrap_or((0, 0.0));
        if best.as_ref().is_none_or(|b| v.abs() > b.peak.abs()) {
            best = Some(XcorrResult {
                input: iname.to_string(),
                peak: v,
                lag_s: c.lags[i] as f64 * dt,
                bound: c.bound,
                significant: v.abs() > c.bound,
            });
        }
    }
    Ok(best)
}

/// The residual's RMS in a sliding window of [`SLIDING_WINDOW_S`], every quarter window.
fn sliding_error(name: &str, resid: &[f64], dt: f64) -> Result<SlidingError> {
    let n = resid.len();
    let w = ((SLIDING_WINDOW_S / dt).round() as usize).clamp(1, n);
    let sl = sysid::residual::sliding_rms(resid, w).context(name)?;
    let hop = (w / 4).max(1);
    Ok(SlidingError {
        window_s: w as f64 * dt,
        t_s: (0..sl.len())
            .step_by(hop)
            .map(|i| (i as f64 + (w as f64 - 1.0) / 2.0) * dt)
            .collect(),
        rms: sl.iter().step_by(hop).copied().collect(),
    })
}

fn residual_spectrum(resid: &[f64], dt: f64, noise_rms: f64) -> Result<ResidualSpectrum> {
    let psd = sysid::welch(resid, dt, sysid::spectrum::default_nperseg(resid.len()))
        .context("residual spectrum")?;
    // White noise of RMS σ spread over 0..f_s/2: σ² / (f_s / 2) = 2 σ² dt.
    let noise_floor = 2.0 * noise_rms * noise_rms * dt;
    let peak = crate::residual::residual_peak("residual", resid, dt, noise_rms, &[])?;
    Ok(ResidualSpectrum {
        peak_hz: peak.as_ref().map(|p| p.f_hz),
        peak_over_floor: peak.as_ref().map(|p| p.over_floor),
        resolution_hz: peak.as_ref().map(|p| p.resolution_hz),
        peak_mode: None,
        f_hz: psd.freq_hz,
        psd: psd.psd,
        noise_floor,
    })
}

/// The modes a residual peak is named after: those identified from the run's data (by the
/// DOF of their channel), else the structure's uncoupled natural frequencies.
fn named_modes(s: &Scenario, modes: &[ModeEstimate]) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for m in modes {
        if let Some(d) = m.data {
            let name = channel_label(&m.channel);
            if !out.iter().any(|(n, _)| *n == name) {
                out.push((name, d.freq_hz));
            }
        }
    }
    if let Ok(st) = s.deck.structure.to_structure() {
        for (name, w) in ["heave", "pitch", "roll"]
            .iter()
            .zip(st.uncoupled_frequencies_rad_s())
        {
            if w > 0.0 && !out.iter().any(|(n, _)| n == name) {
                out.push((name.to_string(), w / std::f64::consts::TAU));
            }
        }
    }
    out
}

/// Name each flagged channel's residual peak after the nearest mode and give its reason.
fn name_peaks(channels: &mut [ChannelComparison], modes: &[(String, f64)]) {
    for c in channels.iter_mut() {
        let (Some(f), Some(res), Some(r)) = (
            c.spectrum.peak_hz,
            c.spectrum.resolution_hz,
            c.spectrum.peak_over_floor,
        ) else {
            continue;
        };
        let peak = crate::residual::ResidualPeak {
            f_hz: f,
            resolution_hz: res,
            over_floor: r,
            mode: crate::residual::nearest_mode(f, res, modes),
        };
        c.spectrum.peak_mode = peak.mode.clone();
        if c.flagged {
            c.reasons.push(format!(
                "residual spectrum peaks {}, {r:.0}× the noise floor",
                peak.describe()
            ));
        }
    }
}

/// The model's deck accelerations along a processed trajectory (samples `range` of `p`):
/// the state is the measured one, (q + bias, q̇) with the processing's bias added back, and the
/// RFA lag states are driven by it (Heun's method at the sample period, from rest at the
/// release: the lag states obey ẋ_lag = A x_lag + B q̇, and the deck is held still before
/// it); the flaps' rates and accelerations are formed as the deck's (central differences, the
/// same zero-phase low-pass), the wind is the run's mean wind at every section.
fn forced_accelerations(
    deck: &AeroelasticDeck,
    p: &Processed,
    range: std::ops::Range<usize>,
    wind_mps: f64,
    filter: &analysis::filter::Iir,
) -> Result<[Vec<f64>; 3]> {
    let dt = p.positions.dt_s;
    let n_sec = deck.n_sections();
    let rate = |x: &[f64]| -> Result<Vec<f64>> {
        Ok(filter.filtfilt(&analysis::filter::differentiate(x, dt)?))
    };
    let mut flaps = Vec::with_capacity(8);
    for f in &p.positions.flaps_rad {
        let angle = &f[range.clone()];
        let r = rate(angle)?;
        let acc = rate(&r)?;
        flaps.push((angle.to_vec(), r, acc));
    }
    let inputs_at = |k: usize| -> FlapInputs {
        let motion = |i: usize| FlapMotion {
            angle_rad: flaps[i].0[k],
            rate_rad_s: flaps[i].1[k],
            accel_rad_s2: flaps[i].2[k],
        };
        FlapInputs {
            sections: (0..n_sec)
                .map(|j| {
                    if j < 4 {
                        FlapPair {
                            leading: motion(j),
                            trailing: motion(4 + j),
                        }
                    } else {
                        FlapPair::default()
                    }
                })
                .collect(),
        }
    };
    let wind = SectionWinds::uniform(n_sec, wind_mps);
    let ns = deck.n_states();
    let state_at = |k: usize, lag: &[f64], x: &mut Vec<f64>| {
        for i in 0..3 {
            x[i] = p.positions.q[i][k] + p.positions.bias[i];
            x[3 + i] = p.q_dot[i][k];
        }
        x[N_DECK_STATES..].copy_from_slice(lag);
    };
    let (mut x, mut dx, mut x1, mut dx1) =
        (vec![0.0; ns], vec![0.0; ns], vec![0.0; ns], vec![0.0; ns]);
    let mut lag = vec![0.0; ns - N_DECK_STATES];
    let mut pred = lag.clone();
    let mut out: [Vec<f64>; 3] = Default::default();
    let ks: Vec<usize> = range.collect();
    for (idx, &k) in ks.iter().enumerate() {
        state_at(k, &lag, &mut x);
        let fl = inputs_at(idx);
        // One right-hand side gives the accelerations (dx[3..6]) and the lag derivatives.
        deck.rhs(&x, &fl, &wind, &mut dx);
        for i in 0..3 {
            out[i].push(dx[3 + i]);
        }
        if let Some(&k1) = ks.get(idx + 1) {
            for (p, (l, d)) in pred.iter_mut().zip(lag.iter().zip(&dx[N_DECK_STATES..])) {
                *p = l + dt * d;
            }
            state_at(k1, &pred, &mut x1);
            deck.rhs(&x1, &inputs_at(idx + 1), &wind, &mut dx1);
            for (j, l) in lag.iter_mut().enumerate() {
                *l += 0.5 * dt * (dx[N_DECK_STATES + j] + dx1[N_DECK_STATES + j]);
            }
        }
    }
    Ok(out)
}

/// Upper edge of the band in which equation errors are measured, Hz (the SmartBridge's
/// modes are at 1.7–2.2 Hz).
const EQUATION_ERROR_BAND_HZ: f64 = 4.0;

/// Equation-error residuals per DOF along the measured trajectory: r = q̈_measured −
/// q̈_model(q, q̇, lag states, flaps, wind) ([`forced_accelerations`]), low-passed to the
/// deck's band ([`EQUATION_ERROR_BAND_HZ`]: differentiation puts the noise of q̈ at high
/// frequency), against the same computed on the model replay's processed trajectory, which
/// satisfies the model's equations before processing: its residual is what differentiation,
/// filtering and the release transient alone leave. The data's noise adds to `rms` and not to
/// `model_rms`: compare the DOFs' ratios with each other and with a same-model campaign, not
/// with 1. Only the mean wind is reproduced (turbulence and spanwise profiles are not).
/// `ratio` is 0 for a DOF without signal.
fn equation_errors(
    deck: &AeroelasticDeck,
    a: &Aligned,
    wind_mps: f64,
    channels: &[ChannelComparison],
    opts: &ProcessOptions,
) -> Result<Vec<EquationError>> {
    let filter =
        analysis::filter::Iir::butterworth_lowpass(opts.butterworth_order, opts.cutoff_normalized)?;
    let (n, off) = (a.n, a.offset);
    let model = &a.model;
    let ad = forced_accelerations(deck, &a.data, 0..n, wind_mps, &filter)?;
    let am = forced_accelerations(deck, model, off..off + n, wind_mps, &filter)?;
    // The deck's band: differentiation puts the noise of q̈ at high frequency (∝ f²), a
    // model error lives at the deck's modes.
    let band = analysis::filter::Iir::butterworth_lowpass(
        4,
        (EQUATION_ERROR_BAND_HZ * 2.0 * a.data.positions.dt_s).min(0.99),
    )?;
    Ok(["h", "alpha", "beta"]
        .iter()
        .enumerate()
        .map(|(i, dof)| {
            let rd: Vec<f64> = (0..n).map(|t| a.data.q_ddot[i][t] - ad[i][t]).collect();
            let rm: Vec<f64> = (0..n)
                .map(|t| model.q_ddot[i][t + off] - am[i][t])
                .collect();
            let (rd, rm) = (band.filtfilt(&rd), band.filtfilt(&rm));
            let (rr, fr) = (rms(&rd), rms(&rm));
            EquationError {
                dof: dof.to_string(),
                rms: rr,
                model_rms: fr,
                ratio: if channels[i].has_signal && fr > 0.0 {
                    rr / fr
                } else {
                    0.0
                },
            }
        })
        .collect())
}

/// Frequency and damping of the dominant mode of `x` by the Hilbert envelope
/// (`sysid::envelope_decay`): the band ±12 % around `f0_hz` (the heave and pitch modes of
/// the SmartBridge are 27 % apart) with edges of 5 % of `f0_hz`, the first and last
/// 1/(band) seconds dropped, the whole interior fitted; the amplitude dependence in windows
/// of about 1 s. Frequencies are damped ones, f_n √(1 − ζ²), as every frequency of this
/// module. `None` when the band leaves too few samples.
fn envelope_modal(x: &[f64], dt: f64, f0_hz: f64) -> Option<(Modal, Vec<AmplitudePoint>)> {
    let (lo, hi) = (0.88 * f0_hz, 1.12 * f0_hz);
    let opts = sysid::EnvelopeOptions {
        transition_hz: 0.05 * f0_hz,
        edge_s: 1.0 / (hi - lo),
        min_amplitude_fraction: 0.0,
        window_cycles: f0_hz,
    };
    let d = sysid::envelope_decay(x, dt, (lo, hi), &opts).ok()?;
    let damped = |f: f64, z: f64| f * (1.0 - z * z).max(0.0).sqrt();
    let points = d
        .points
        .iter()
        .map(|p| AmplitudePoint {
            amplitude: p.amplitude,
            freq_hz: damped(p.freq_hz, p.damping_ratio),
            damping: p.damping_ratio,
        })
        .collect();
    let modal = Modal {
        freq_hz: damped(d.freq_hz, d.damping_ratio),
        damping: d.damping_ratio,
    };
    Some((modal, points))
}

/// ERA model order for the deck's free decays: 2 states per deck mode, the rest absorbs the
/// noise (see `EraOptions::block_rows`); the modes of largest amplitude are kept.
const ERA_ORDER: usize = 12;
/// Band searched for the deck's modes, Hz.
const MODE_BAND_HZ: (f64, f64) = (0.3, 15.0);

/// The mode each channel of a multi-channel free decay shows most, by ERA ([`sysid::era`],
/// order [`ERA_ORDER`], band [`MODE_BAND_HZ`]; the 2 × channels modes of largest amplitude
/// are candidates): for channel i the mode of largest energy in that channel over the
/// record, (a |shape_i|)² ∫₀ᵀ e^(−2σt) dt with σ = ζ ω_n — what a one-channel method on
/// channel i would see (a heavily damped mode with a large start loses to a lightly damped
/// one that lasts). Scale the channels to comparable units first (e.g. by their noise RMS).
/// `None` for every channel when ERA fails.
pub fn era_channel_modes(series: &[&[f64]], dt_s: f64) -> Vec<Option<sysid::Mode>> {
    let opts = sysid::EraOptions {
        min_freq_hz: MODE_BAND_HZ.0,
        max_freq_hz: MODE_BAND_HZ.1,
        ..sysid::EraOptions::default()
    };
    let Ok(era) = sysid::era(series, dt_s, ERA_ORDER, &opts) else {
        return vec![None; series.len()];
    };
    let mut modes = era.modes;
    modes.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    modes.truncate(2 * series.len());
    let t_s = series.first().map_or(0.0, |x| x.len() as f64 * dt_s);
    let energy = |m: &sysid::Mode, i: usize| {
        let sigma = m.damping_ratio * std::f64::consts::TAU * m.freq_hz;
        let x = 2.0 * sigma * t_s;
        let duration = if x.abs() < 1e-9 {
            t_s
        } else {
            -(-x).exp_m1() / (2.0 * sigma)
        };
        (m.amplitude * m.shape[i].norm()).powi(2) * duration
    };
    (0..series.len())
        .map(|i| {
            modes
                .iter()
                .max_by(|a, b| energy(a, i).total_cmp(&energy(b, i)))
                .cloned()
        })
        .collect()
}

/// [`era_channel_modes`] of the deck channels `y[0..3]` with signal, scaled by `scale`
/// (samples `range`).
fn era_by_channel(
    y: &[Vec<f64>],
    range: std::ops::Range<usize>,
    scale: &[f64; 3],
    signal: &[bool; 3],
    dt: f64,
) -> [Option<Modal>; 3] {
    let deck: Vec<usize> = (0..3).filter(|&i| signal[i]).collect();
    let scaled: Vec<Vec<f64>> = deck
        .iter()
        .map(|&i| y[i][range.clone()].iter().map(|v| v / scale[i]).collect())
        .collect();
    let refs: Vec<&[f64]> = scaled.iter().map(Vec::as_slice).collect();
    let mut out = [None; 3];
    for (k, m) in era_channel_modes(&refs, dt).into_iter().enumerate() {
        out[deck[k]] = m.map(|m| Modal {
            freq_hz: m.damped_freq_hz,
            damping: m.damping_ratio,
        });
    }
    out
}

/// Heave on h, pitch on α, roll on β (where the channel carries signal): the model replay's
/// spectral peak sets the band; the same envelope method runs on data and model. Where the
/// record is too short for the envelope (about 6 s at the deck's frequencies), ERA on the
/// deck channels (scaled by their noise RMS) gives the mode the channel shows most, again
/// the same on data and model.
fn run_modes(a: &Aligned, channels: &[ChannelComparison]) -> Vec<ModeEstimate> {
    let (n, off, dt) = (a.n, a.offset, a.data.positions.dt_s);
    let signal = [0, 1, 2].map(|i| channels[i].has_signal);
    let scale = [0, 1, 2].map(|i| channels[i].noise_rms.max(f64::MIN_POSITIVE));
    let mut era: Option<[[Option<Modal>; 3]; 2]> = None;
    let mut era_of = || {
        *era.get_or_insert_with(|| {
            [
                era_by_channel(&a.data.positions.q, 0..n, &scale, &signal, dt),
                era_by_channel(&a.model.positions.q, off..off + n, &scale, &signal, dt),
            ]
        })
    };
    let mut out = Vec::new();
    for (i, ch) in channels.iter().enumerate().take(3) {
        if !ch.has_signal {
            continue;
        }
        let y = &a.data.positions.q[i][..n];
        let ym = &a.model.positions.q[i][off..off + n];
        let Ok(psd) = sysid::welch(ym, dt, sysid::spectrum::default_nperseg(n)) else {
            continue;
        };
        let Some((f0, _)) = psd
            .freq_hz
            .iter()
            .zip(&psd.psd)
            .filter(|(f, _)| (0.3..=15.0).contains(*f))
            .max_by(|x, y| x.1.total_cmp(y.1))
        else {
            continue;
        };
        let d = envelope_modal(y, dt, *f0);
        let m = envelope_modal(ym, dt, *f0);
        if d.is_none() || m.is_none() {
            let [de, me] = era_of();
            out.push(ModeEstimate {
                channel: ch.name.clone(),
                method: "era".into(),
                data: de[i],
                model_replay: me[i],
                amplitude_dependence: Vec::new(),
                damping_interval: None,
                freq_interval_hz: None,
                note: None,
            });
            continue;
        }
        out.push(ModeEstimate {
            channel: ch.name.clone(),
            method: "envelope".into(),
            data: d.as_ref().map(|x| x.0),
            model_replay: m.map(|x| x.0),
            amplitude_dependence: d.map(|x| x.1).unwrap_or_default(),
            damping_interval: None,
            freq_interval_hz: None,
            note: None,
        });
    }
    out
}

/// The model's eigen modes at `wind` (linear interpolation in the V–g table) against the
/// estimates of the operating point's runs (median): an estimate (on any deck channel) counts
/// for the eigen mode nearest to it in frequency, within 25 %, one per run (the nearest), so
/// a mode no channel shows is reported as not found rather than matched to its neighbour.
fn mode_comparisons(
    runs: &[RunComparison],
    members: &[usize],
    eigen: Option<&flutter_analysis::FlutterReport>,
    wind: f64,
) -> Vec<ModeComparison> {
    let Some(vg) = eigen.and_then(|e| e.vg.as_ref()) else {
        return Vec::new();
    };
    let rows = &vg.rows;
    let j = rows
        .iter()
        .position(|r| r.speed_mps >= wind)
        .unwrap_or(rows.len().saturating_sub(1));
    let i = j.saturating_sub(1);
    let (Some(a), Some(b)) = (rows.get(i), rows.get(j)) else {
        return Vec::new();
    };
    let w = if b.speed_mps > a.speed_mps {
        ((wind - a.speed_mps) / (b.speed_mps - a.speed_mps)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp = |x: f64, y: f64| x + w * (y - x);
    let models: Vec<(&String, Modal)> = vg
        .modes
        .iter()
        .enumerate()
        .filter_map(|(k, name)| {
            let (ma, mb) = (a.modes.get(k)?, b.modes.get(k)?);
            Some((
                name,
                Modal {
                    freq_hz: lerp(ma.damped_rad_s, mb.damped_rad_s) / std::f64::consts::TAU,
                    damping: lerp(ma.damping_ratio, mb.damping_ratio),
                },
            ))
        })
        .collect();
    let gap = |m: &Modal, k: usize| (m.freq_hz / models[k].1.freq_hz - 1.0).abs();
    let nearest = |m: &Modal| {
        (0..models.len())
            .min_by(|&x, &y| gap(m, x).total_cmp(&gap(m, y)))
            .unwrap_or(0)
    };
    (0..models.len())
        .map(|k| {
            let (name, model) = (models[k].0, models[k].1);
            let found: Vec<(Modal, &str)> = members
                .iter()
                .filter_map(|&r| {
                    runs[r]
                        .modes
                        .iter()
                        .filter_map(|m| Some((m.data?, m.method.as_str())))
                        .filter(|(m, _)| nearest(m) == k && gap(m, k) < 0.25)
                        .min_by(|x, y| gap(&x.0, k).total_cmp(&gap(&y.0, k)))
                })
                .collect();
            let est: Vec<Modal> = found.iter().map(|x| x.0).collect();
            let mut methods: Vec<&str> = found.iter().map(|x| x.1).collect();
            methods.sort_unstable();
            methods.dedup();
            let data = median(est.iter().map(|m| m.freq_hz).collect()).map(|f| Modal {
                freq_hz: f,
                damping: median(est.iter().map(|m| m.damping).collect()).unwrap_or(f64::NAN),
            });
            // The shortest record of the operating point sets its resolution.
            let duration = members
                .iter()
                .map(|&r| runs[r].n_samples as f64 * runs[r].dt_s)
                .fold(f64::INFINITY, f64::min);
            let resolution = 2.0 / duration;
            let close: Vec<String> = models
                .iter()
                .filter(|(_, m)| (m.freq_hz - model.freq_hz).abs() <= resolution)
                .map(|(n, m)| format!("{n} ({:.2} Hz)", m.freq_hz))
                .collect();
            let note = (close.len() > 1 && resolution.is_finite()).then(|| {
                format!(
                    "not resolvable in this record: the {} modes are closer than its resolution {resolution:.2} Hz ({duration:.1} s)",
                    close.join(" and ")
                )
            });
            ModeComparison {
                mode: name.clone(),
                model,
                data,
                method: if methods.is_empty() {
                    "none".into()
                } else {
                    methods.join("+")
                },
                note,
            }
        })
        .collect()
}

/// Predicted (eigen) against seen: the lowest wind speed where a mode's identified damping
/// crosses zero (linear interpolation between operating points of this case), or the lowest
/// wind speed of a run whose data trip the safety switch, whichever is lower.
fn flutter_comparison(
    control: &str,
    eigen: Option<&flutter_analysis::FlutterReport>,
    runs: &[RunComparison],
    ops: &[OperatingPoint],
) -> FlutterComparison {
    let mine: Vec<&OperatingPoint> = ops.iter().filter(|o| o.control == control).collect();
    let max_wind = mine.iter().map(|o| o.wind_mps).fold(0.0, f64::max);
    let mut seen: Option<(f64, String)> = None;
    let mut consider = |u: f64, why: String| {
        if seen.as_ref().is_none_or(|s| u < s.0) {
            seen = Some((u, why));
        }
    };
    if let Some(r) = runs
        .iter()
        .filter(|r| r.control == control && r.data_trip_s.is_some())
        .min_by(|a, b| a.wind_mps.total_cmp(&b.wind_mps))
    {
        consider(
            r.wind_mps,
            format!(
                "run {} tripped the safety switch at {:.2} s",
                r.id,
                r.data_trip_s.unwrap_or(0.0)
            ),
        );
    }
    let names: Vec<String> = mine
        .iter()
        .flat_map(|o| o.modes.iter().map(|m| m.mode.clone()))
        .collect();
    for name in names.iter().collect::<std::collections::BTreeSet<_>>() {
        let pts: Vec<(f64, f64)> = mine
            .iter()
            .filter_map(|o| {
                let m = o.modes.iter().find(|m| &m.mode == name)?;
                Some((o.wind_mps, m.data?.damping))
            })
            .collect();
        for w in pts.windows(2) {
            let ((u0, z0), (u1, z1)) = (w[0], w[1]);
            if z0 > 0.0 && z1 <= 0.0 {
                let u = u0 + (u1 - u0) * z0 / (z0 - z1);
                consider(
                    u,
                    format!("{name} damping crosses zero between {u0:.1} and {u1:.1} m/s"),
                );
            }
        }
        if let Some(&(u, z)) = pts.first()
            && z <= 0.0
        {
            consider(u, format!("{name} damping already negative at {u:.1} m/s"));
        }
    }
    FlutterComparison {
        control: control.to_string(),
        predicted_mps: eigen.and_then(|e| e.flutter_speed_mps),
        predicted_freq_hz: eigen
            .and_then(|e| e.flutter_frequency_rad_s)
            .map(|w| w / std::f64::consts::TAU),
        seen_basis: seen.as_ref().map_or_else(
            || format!("no negative damping and no safety trip up to {max_wind:.1} m/s"),
            |s| s.1.clone(),
        ),
        seen_mps: seen.map(|s| s.0),
        max_wind_mps: max_wind,
    }
}

fn heatmap(runs: &[RunComparison], ops: &[OperatingPoint]) -> FitHeatmap {
    let cell = |k: usize, o: &OperatingPoint, f: &dyn Fn(&ChannelComparison) -> f64| {
        let v: Vec<f64> = o
            .runs
            .iter()
            .map(|&r| &runs[r].channels[k])
            .filter(|c| c.has_signal)
            .map(f)
            .collect();
        median(v)
    };
    FitHeatmap {
        channels: CHANNELS.iter().map(|s| s.to_string()).collect(),
        operating_points: ops.iter().map(|o| o.label.clone()).collect(),
        fit_pct: (0..CHANNELS.len())
            .map(|k| ops.iter().map(|o| cell(k, o, &|c| c.fit_pct)).collect())
            .collect(),
        ceiling_pct: (0..CHANNELS.len())
            .map(|k| ops.iter().map(|o| cell(k, o, &|c| c.ceiling_pct)).collect())
            .collect(),
        flagged: (0..CHANNELS.len())
            .map(|k| {
                ops.iter()
                    .map(|o| o.runs.iter().any(|&r| runs[r].channels[k].flagged))
                    .collect()
            })
            .collect(),
    }
}

/// "growing", "falling" or "flat" with wind speed: the sign of the least-squares slope of
/// y against u, when it changes y by more than 20 % of its mean over the range.
fn trend(points: &[(f64, f64)]) -> Option<&'static str> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (mu, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = points.iter().map(|p| (p.0 - mu).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let b = points.iter().map(|p| (p.0 - mu) * (p.1 - my)).sum::<f64>() / sxx;
    let range = points.iter().map(|p| p.0).fold(f64::MIN, f64::max)
        - points.iter().map(|p| p.0).fold(f64::MAX, f64::min);
    Some(if (b * range).abs() < 0.2 * my.abs() {
        "about constant with wind speed"
    } else if b > 0.0 {
        "growing with wind speed"
    } else {
        "falling with wind speed"
    })
}

/// The findings: one sentence per failing channel, ranked by the summed (ceiling − fit) of
/// its flagged operating points, channels whose residual peaks where a stronger finding's
/// does grouped under it; or the single sentence that the model reaches the ceiling.
fn findings(runs: &[RunComparison], ops: &[OperatingPoint], th: &Thresholds) -> Vec<Finding> {
    // Each finding with its residual peak (Hz, resolution Hz).
    let mut out: Vec<(Finding, Option<(f64, f64)>)> = CHANNELS
        .iter()
        .enumerate()
        .filter_map(|(k, ch)| channel_finding(runs, ops, th, k, ch))
        .collect();
    out.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));
    let mut out = group_by_peak(out);
    if out.is_empty() {
        out.push(ceiling_reached(runs, ops, th));
    }
    out
}

/// The finding of channel `k` (`ch`) with its residual peak (Hz, resolution Hz); `None` when
/// no operating point flags it.
fn channel_finding(
    runs: &[RunComparison],
    ops: &[OperatingPoint],
    th: &Thresholds,
    k: usize,
    ch: &str,
) -> Option<(Finding, Option<(f64, f64)>)> {
    let flagged_ops: Vec<&OperatingPoint> = ops
        .iter()
        .filter(|o| o.runs.iter().any(|&r| runs[r].channels[k].flagged))
        .collect();
    if flagged_ops.is_empty() {
        return None;
    }
    let cs = |o: &OperatingPoint| -> Vec<&ChannelComparison> {
        o.runs.iter().map(|&r| &runs[r].channels[k]).collect()
    };
    let gap = |o: &OperatingPoint| {
        median(cs(o).iter().map(|c| c.ceiling_pct - c.fit_pct).collect()).unwrap_or(0.0)
    };
    let score: f64 = flagged_ops.iter().map(|o| gap(o)).sum();
    // Where: all operating points, or per case the wind speeds.
    let signal_ops = ops
        .iter()
        .filter(|o| cs(o).iter().any(|c| c.has_signal))
        .count();
    let where_ = where_text(ops, &flagged_ops, signal_ops);
    let peaks: Vec<f64> = flagged_ops
        .iter()
        .flat_map(|o| cs(o).into_iter().filter_map(|c| c.spectrum.peak_hz))
        .collect();
    let peak = median(peaks);
    let resolution = median(
        flagged_ops
            .iter()
            .flat_map(|o| cs(o).into_iter().filter_map(|c| c.spectrum.resolution_hz))
            .collect(),
    );
    let mode = peak_mode(runs, &flagged_ops, k);
    // The residual over the noise per operating point (each its own runs).
    let ratio_of = |o: &OperatingPoint| noise_ratio(&cs(o));
    let ratio_pts: Vec<(f64, f64)> = flagged_ops
        .iter()
        .map(|o| (o.wind_mps, ratio_of(o)))
        .collect();
    let mut sentence = format!("{} fails {where_}", channel_label(ch));
    if let Some(f) = peak {
        let p = crate::residual::ResidualPeak {
            f_hz: f,
            resolution_hz: resolution.unwrap_or(f64::NAN),
            over_floor: 0.0,
            mode: mode.clone(),
        };
        sentence += &format!(", residual {}", p.describe());
    }
    if let Some(t) = trend(&ratio_pts) {
        sentence += &format!(", {t}");
    }
    let mut evidence: Vec<String> = flagged_ops
        .iter()
        .map(|o| operating_evidence(o, &cs(o)))
        .collect();
    let white_fail = flagged_ops
        .iter()
        .flat_map(|o| cs(o))
        .filter(|c| !c.ljung_box.white)
        .count();
    evidence.push(format!(
        "Ljung–Box rejects whiteness in {white_fail} of the flagged runs (α = {})",
        th.ljung_box_alpha
    ));
    if let Some((d, r)) = largest_equation_error(runs, &flagged_ops) {
        evidence.push(format!(
            "equation error largest in the {} equation ({:.1}× what processing alone leaves)",
            channel_label(&d),
            r
        ));
    }
    Some((
        Finding {
            sentence,
            channel: Some(ch.to_string()),
            operating_points: flagged_ops.iter().map(|o| o.label.clone()).collect(),
            evidence,
            score,
            following: Vec::new(),
        },
        peak.map(|f| (f, resolution.unwrap_or(0.0))),
    ))
}

/// The median residual over the noise of a channel's comparisons (one operating point's runs).
fn noise_ratio(cs: &[&ChannelComparison]) -> f64 {
    median(
        cs.iter()
            .map(|c| c.residual_rms / c.noise_rms.max(1e-300))
            .collect(),
    )
    .unwrap_or(0.0)
}

/// One evidence line of a finding: the operating point's median fit against its ceiling and
/// its residual over the noise (`cs` its runs' comparisons of the channel).
fn operating_evidence(o: &OperatingPoint, cs: &[&ChannelComparison]) -> String {
    let fit = median(cs.iter().map(|c| c.fit_pct).collect()).unwrap_or(0.0);
    let ceil = median(cs.iter().map(|c| c.ceiling_pct).collect()).unwrap_or(0.0);
    format!(
        "{}: fit {fit:.1} % vs ceiling {ceil:.1} %, residual {:.1}× noise",
        o.label,
        noise_ratio(cs)
    )
}

/// The mode most of the flagged operating points' residual peaks in channel `k` sit at.
fn peak_mode(
    runs: &[RunComparison],
    flagged_ops: &[&OperatingPoint],
    k: usize,
) -> Option<(String, f64)> {
    let mut mode_votes: Vec<((String, f64), usize)> = Vec::new();
    for m in flagged_ops
        .iter()
        .flat_map(|o| o.runs.iter())
        .filter_map(|&r| runs[r].channels[k].spectrum.peak_mode.clone())
    {
        match mode_votes.iter_mut().find(|(k, _)| k.0 == m.0) {
            Some((_, n)) => *n += 1,
            None => mode_votes.push((m, 1)),
        }
    }
    mode_votes
        .into_iter()
        .max_by_key(|(_, n)| *n)
        .map(|(m, _)| m)
}

/// The equation (h, alpha, beta) with the largest median equation error over the flagged
/// operating points' runs, with that median (× what processing alone leaves).
fn largest_equation_error(
    runs: &[RunComparison],
    flagged_ops: &[&OperatingPoint],
) -> Option<(String, f64)> {
    let eq: Vec<(String, f64)> = ["h", "alpha", "beta"]
        .iter()
        .map(|d| {
            let v: Vec<f64> = flagged_ops
                .iter()
                .flat_map(|o| o.runs.iter())
                .filter_map(|&r| runs[r].equation_error.iter().find(|e| e.dof == *d))
                .map(|e| e.ratio)
                .collect();
            (d.to_string(), median(v).unwrap_or(0.0))
        })
        .collect();
    eq.into_iter().max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Where a channel fails: at every operating point with a signal (`signal_ops` of them), or
/// per case the wind speeds of `flagged_ops`.
fn where_text(
    ops: &[OperatingPoint],
    flagged_ops: &[&OperatingPoint],
    signal_ops: usize,
) -> String {
    let mut cases: Vec<&str> = flagged_ops.iter().map(|o| o.control.as_str()).collect();
    cases.dedup();
    let all_cases: std::collections::BTreeSet<&str> =
        ops.iter().map(|o| o.control.as_str()).collect();
    if flagged_ops.len() == signal_ops {
        "at every operating point".to_string()
    } else {
        let per_case: Vec<String> = cases
            .iter()
            .map(|c| {
                let winds: Vec<String> = flagged_ops
                    .iter()
                    .filter(|o| o.control == *c)
                    .map(|o| format!("{:.1}", o.wind_mps))
                    .collect();
                format!("case {c} at {} m/s", winds.join(", "))
            })
            .collect();
        let only = if cases.len() < all_cases.len() {
            " only"
        } else {
            ""
        };
        format!("{}{only}", per_case.join("; "))
    }
}

/// `out` (strongest first) with each channel whose residual peaks at the frequency of a
/// stronger finding's residual listed under that finding.
fn group_by_peak(out: Vec<(Finding, Option<(f64, f64)>)>) -> Vec<Finding> {
    // A channel whose residual peaks at the frequency of a stronger finding's residual (within
    // the resolution) is most likely driven by that error through the coupling (aerodynamic
    // or inertial): it is listed under that finding, not as one of its own.
    let mut grouped: Vec<(Finding, Option<(f64, f64)>)> = Vec::new();
    for (f, peak) in out {
        let cause = grouped.iter_mut().find(|(_, p)| {
            matches!((peak, p), (Some((a, ra)), Some((b, rb))) if (a - b).abs() <= ra.max(*rb).max(0.05 * b))
        });
        match cause {
            Some((c, _)) => {
                if let Some(ch) = &f.channel {
                    c.following.push(ch.clone());
                }
            }
            None => grouped.push((f, peak)),
        }
    }
    let mut out: Vec<Finding> = grouped.into_iter().map(|(f, _)| f).collect();
    for f in &mut out {
        if !f.following.is_empty() {
            let src = f.channel.as_deref().map(channel_label).unwrap_or_default();
            let names: Vec<String> = f.following.iter().map(|c| channel_label(c)).collect();
            f.evidence.push(format!(
                "following it (residual at the same frequency, probably carried over from {src}): {}",
                names.join(", ")
            ));
        }
    }
    out
}

/// The single finding of a model that reaches the noise ceiling on every channel, with the
/// closest channel.
fn ceiling_reached(runs: &[RunComparison], ops: &[OperatingPoint], th: &Thresholds) -> Finding {
    let worst = runs
        .iter()
        .flat_map(|r| r.channels.iter().map(move |c| (r, c)))
        .filter(|(_, c)| c.has_signal && c.noise_rms > 0.0)
        .max_by(|a, b| {
            (a.1.residual_rms / a.1.noise_rms).total_cmp(&(b.1.residual_rms / b.1.noise_rms))
        });
    let mut evidence = vec![format!(
        "{} runs, {} operating points; no channel's residual RMS exceeds its noise RMS by more than {:.0} %",
        runs.len(),
        ops.len(),
        100.0 * th.residual_over_noise
    )];
    if let Some((r, c)) = worst {
        evidence.push(format!(
            "closest: {} in run {}, residual {:.3}× the noise RMS",
            channel_label(&c.name),
            r.id,
            c.residual_rms / c.noise_rms
        ));
    }
    Finding {
        sentence: "the model reaches the noise ceiling on every channel".into(),
        channel: None,
        operating_points: ops.iter().map(|o| o.label.clone()).collect(),
        evidence,
        score: 0.0,
        following: Vec::new(),
    }
}

impl CompareReport {
    /// Plain text: the findings and a fit table per operating point.
    pub fn to_text(&self) -> String {
        let mut s = format!("campaign {} ({} runs)\n", self.campaign, self.runs.len());
        for f in &self.findings {
            s += &format!("- {}\n", f.sentence);
            for e in &f.evidence {
                s += &format!("    {e}\n");
            }
        }
        s += "fit % / ceiling % (median over repeats; - : no signal; * : flagged). The ceiling is the fit\n\
              a model leaving only the noise reaches; the noise is the residual's white level above 25 Hz,\n\
              at most the residual itself, so a fit never exceeds its ceiling (campaign::residual).\n";
        let w = self
            .heatmap
            .operating_points
            .iter()
            .map(|o| o.chars().count())
            .max()
            .unwrap_or(0)
            .max("operating point".len())
            + 2;
        s += &format!("{:<w$}", "operating point");
        for c in &self.channels {
            s += &format!("{c:>14}");
        }
        s += "\n";
        for (j, op) in self.heatmap.operating_points.iter().enumerate() {
            s += &format!("{op:<w$}");
            for k in 0..self.channels.len() {
                match (self.heatmap.fit_pct[k][j], self.heatmap.ceiling_pct[k][j]) {
                    (Some(f), Some(c)) => {
                        let mark = if self.heatmap.flagged[k][j] { "*" } else { " " };
                        s += &format!("{:>13}{mark}", format!("{f:.1}/{c:.1}"));
                    }
                    _ => s += &format!("{:>14}", "-"),
                }
            }
            s += "\n";
        }
        for f in &self.flutter {
            let p = f
                .predicted_mps
                .map_or("none".to_string(), |v| format!("{v:.2} m/s"));
            let seen = f
                .seen_mps
                .map_or("not seen".to_string(), |v| format!("{v:.2} m/s"));
            s += &format!(
                "flutter, case {}: predicted {p}, seen {seen} ({})\n",
                f.control, f.seen_basis
            );
        }
        s
    }
}
