//! `flutterlab compare`: replays every run of a measurement campaign through the model under
//! the run's own conditions and says, channel by channel and operating point by operating
//! point, where the model reaches the noise ceiling and where it does not.
//!
//! [`CompareReport`] is the whole result: everything the HTML report and the Rerun overlay
//! plot, and the JSON `--json` prints. All times are s, frequencies Hz, damping ratios are
//! fractions of critical, fits are percent.

use serde::{Deserialize, Serialize};

/// The compared channels, in report order: the deck's h (m), α (rad), β (rad) derived from
/// the lasers (Eq 5.2), and the eight measured flap angles (rad) `flap_l1..flap_t4`.
pub const CHANNELS: [&str; 11] = [
    "h", "alpha", "beta", "flap_l1", "flap_l2", "flap_l3", "flap_l4", "flap_t1", "flap_t2",
    "flap_t3", "flap_t4",
];

/// The unit of each entry of [`CHANNELS`] as stored in the report.
pub const CHANNEL_UNITS: [&str; 11] = [
    "m", "rad", "rad", "rad", "rad", "rad", "rad", "rad", "rad", "rad", "rad",
];

/// The plain name of a channel for sentences ("heave", "pitch", "roll", "flap l1").
pub fn channel_label(name: &str) -> String {
    match name {
        "h" => "heave".into(),
        "alpha" => "pitch".into(),
        "beta" => "roll".into(),
        other => other.replace('_', " "),
    }
}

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
    /// fraction (0.05: 5 %).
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
    /// Noise RMS of the measured channel, channel units, estimated from the data alone.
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
    /// The same for the model replay's own processed trajectory (what processing alone leaves).
    pub model_rms: f64,
    /// rms / model_rms: how much worse the data satisfies this equation than the model itself.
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
    /// How: `era` or `envelope`.
    pub method: String,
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
}
