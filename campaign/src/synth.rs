//! `flutterlab synth`: a synthetic measurement campaign generated from a known model.
//!
//! A spec (RON, [`SynthSpec`]) names a model scenario, a grid of runs (wind speeds × control
//! cases × repeats, each with a pull-up release whose height is jittered per repeat), a run
//! length and the sensor noise ([`NoiseConfig`]). Each run is simulated with
//! [`rig::simulate::simulate`], the rig's sensor imperfections are added (laser white noise,
//! laser drift, 0.1 mm laser quantization after the noise as on the rig, encoder quantization,
//! flap-angle noise, dropped samples and lost rows), and the run is written as a rig CSV
//! table. A campaign manifest (`campaign.ron`) lists the runs with their conditions and points
//! at the ORIGINAL model scenario, so `flutterlab compare` on it replays the true model; a
//! sidecar `truth.ron` ([`Truth`]) records the noise actually injected into each compared
//! channel, so a test can check the noise ceiling.
//!
//! The truth is simulated with the scenario's laser quantization set to 0 (and the spec's
//! `truth_set` overrides, e.g. a hidden model error); the manifest's runs carry the same
//! `sensors.lasers.quantization_m=0` override, because synth itself injects the laser noise
//! and quantization: the replay of a run is then the noise-free truth, and
//! data − replay is exactly the injected noise (plus the reader's repairs of the dropouts).
//!
//! Every random draw comes from a ChaCha stream seeded from the spec's seed and the run's
//! index ([`run_seed`]), so the campaign does not depend on the order the runs are simulated
//! in or on the number of threads; the runs are simulated in parallel (rayon).
//!
//! # Imperfections
//! With all of them off (the default) the truth is the manifest's model itself, so a perfect
//! model replays the data to the noise. [`Imperfections`] gives the truth what a real rig has
//! and the model does not, each switched on by itself: a hidden release jitter (the manifest
//! keeps the nominal pull-up), laser bias and slow drift, flaps held before the release, a
//! board sampling faster than the model's (near-continuous control), the exact Theodorsen
//! function (through a 4-pole RFA fitted to it: the time domain needs a realization; its fit
//! error is in `truth.ron`), a finer integration step, structural values a few % off, and
//! the tunnel's turbulence. What was drawn is in `truth.ron` ([`DrawnRig`], [`RunImperfections`]).
//! The draws use their own streams, so switching one imperfection on or off leaves the
//! others' draws, and the sensor noise, unchanged.

use std::path::{Path, PathBuf};

use measurements::campaign::{Campaign, CampaignRun, ControlCase};
use measurements::{Measurement, ProcessOptions, process};
use plant::effects::Effect;
use plant::release::{PreRelease, Release};
use plant::structure::{IdentifiedStructure, StructureConfig, StructurePreset};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use scenarios::schema::Scenario;
use scenarios::{FieldIssue, Issues, Override, Validate};
use serde::{Deserialize, Serialize};

use crate::channels::channels_of;
use crate::{Context, Result, bail, io_error};

/// The override that turns the scenario's own laser quantization off in the truth and in
/// the replay (synth injects noise and quantization itself).
pub const NO_LASER_QUANTIZATION: &str = "sensors.lasers.quantization_m=0.0";

/// A synthetic campaign spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthSpec {
    /// Campaign name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The model scenario, relative to the spec file.
    pub scenario: PathBuf,
    /// Overrides applied to the simulated truth only (not recorded in the manifest): a known
    /// model error or a hidden effect, e.g. `deck.structure.modal.zeta_h=0.0155`.
    #[serde(default)]
    pub truth_set: Vec<String>,
    /// Groups of runs; each group is the grid wind_mps × control × repeats.
    pub runs: Vec<RunGroup>,
    /// Length of every run, s.
    pub duration_s: f64,
    /// Sensor imperfections.
    #[serde(default)]
    pub noise: NoiseConfig,
    /// What a real rig does that the model does not (default: none; module docs).
    #[serde(default, skip_serializing_if = "Imperfections::is_off")]
    pub imperfections: Imperfections,
    /// Seed of every random draw of the campaign.
    #[serde(default)]
    pub seed: u64,
}

/// A real rig's departures from the model, put into the truth only (module docs). Every one
/// is off by default; a spec without `imperfections` writes the campaign it always wrote.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Imperfections {
    /// The pull-up set by hand: the truth's release differs from the nominal one per run,
    /// and the manifest keeps the NOMINAL release (what a rig log says). Beside the run
    /// groups' `release_jitter_mm`, which writes the jittered height into the manifest.
    pub release_jitter: Option<ReleaseJitter>,
    /// Constant zero offset of each laser, drawn per laser and run, RMS mm.
    pub laser_bias_mm: f64,
    /// Slow drift of each laser over a run: b₁(t/T) + b₂(t/T)² with b₁, b₂ drawn per laser
    /// and run, RMS mm (T the run length). Beside `noise.laser_drift_mm_per_sqrt_s` (a
    /// random walk).
    pub laser_slow_drift_mm: f64,
    /// The board's law ran while the deck was held: the truth runs with `pre_release: Held`.
    pub flaps_held: bool,
    /// Also say so in the manifest (`pre_release: Held` on every run), as a campaign whose
    /// log records it; default false: the manifest does not know.
    pub declare_held: bool,
    /// The truth's sensor and control period, s (0: the model's). A board much faster than
    /// the model's 5 ms (e.g. 0.001) is near-continuous control against the model's sampled
    /// one; delays in ticks (`control_delay`) are rescaled to the same time. Must be a
    /// multiple of the base step and divide the model's control period.
    pub control_period_s: f64,
    /// The truth's aerodynamics use the exact Theodorsen function (Bessel functions) instead
    /// of Jones' approximation, realized by a 4-pole RFA fitted over U_red 1–100 (a stand-in:
    /// the time domain needs lag states). Needs flat-plate derivatives.
    pub exact_theodorsen: bool,
    /// The truth's base step and RK4 step, s (0: the model's), e.g. 0.0002 against the
    /// model's 0.001; ideal actuators are updated at it too. Every period of the engine must
    /// be a multiple of it.
    pub fine_step_s: f64,
    /// Structural values off the model's, drawn once per campaign (one rig).
    pub structure: Option<StructureSpread>,
    /// The tunnel's turbulence in the truth: intensity σ_u/U (the seed's tunnel: 0.018),
    /// von Kármán spectrum of `TurbulenceConfig::tunnel`, a realization per run the replay
    /// does not know.
    pub turbulence_intensity: f64,
}

impl Imperfections {
    /// Whether every imperfection is off (the default).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }
}

/// How far a hand-set pull-up misses the nominal one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseJitter {
    /// RMS of the height error, mm.
    pub height_mm: f64,
    /// RMS of the pull point's error in x and in y, mm (a release with a pull point then
    /// becomes `Point` in the truth; a pure heave release keeps its shape).
    #[serde(default)]
    pub point_mm: f64,
}

/// Relative spread of the truth's structure around the model's (each value × (1 + s·N(0,1)),
/// the draw clipped to ±3 s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureSpread {
    /// For mass, inertia, the three natural frequencies and the roll inertia (e.g. 0.03).
    pub relative: f64,
    /// For the three damping ratios (e.g. 0.15: damping is the least certain value).
    pub damping_relative: f64,
}

/// A grid of runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunGroup {
    /// Mean wind speeds, m/s.
    pub wind_mps: Vec<f64>,
    /// Control cases (default: the scenario's controller).
    #[serde(default = "scenario_case")]
    pub control: Vec<ControlCase>,
    /// The nominal pull-up release.
    pub release: Release,
    /// Standard deviation of the release height per repeat, mm (the rig's pull-up is set by
    /// hand); 0: every repeat starts from the nominal height.
    #[serde(default)]
    pub release_jitter_mm: f64,
    /// Repeats of each (wind, control) pair (≥ 1).
    #[serde(default = "one")]
    pub repeats: u32,
}

fn scenario_case() -> Vec<ControlCase> {
    vec![ControlCase::Scenario]
}

fn one() -> u32 {
    1
}

/// The rig's sensor imperfections, all seeded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Laser white noise, RMS mm (independent per laser and sample).
    pub laser_white_mm: f64,
    /// Laser drift: a random walk per laser, mm/√s (the increment over dt has RMS
    /// `laser_drift_mm_per_sqrt_s · √dt`).
    pub laser_drift_mm_per_sqrt_s: f64,
    /// Laser quantization applied after the noise, mm (the rig: 0.1); 0: none.
    pub laser_quantization_mm: f64,
    /// Encoder steps per flap revolution applied after the flap noise (the rig: 108544);
    /// 0: no quantization.
    pub encoder_steps_per_rev: u32,
    /// Flap angle white noise, RMS degrees.
    pub flap_white_deg: f64,
    /// Probability that one field of a row (a laser, a flap or the wind) is missing.
    pub dropout_probability: f64,
    /// Probability that a whole row is lost.
    pub lost_row_probability: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            laser_white_mm: 0.1,
            laser_drift_mm_per_sqrt_s: 0.0,
            laser_quantization_mm: 0.1,
            encoder_steps_per_rev: 108_544,
            flap_white_deg: 0.02,
            dropout_probability: 0.0,
            lost_row_probability: 0.0,
        }
    }
}

impl Validate for SynthSpec {
    fn validate(&self) -> std::result::Result<(), Vec<FieldIssue>> {
        let mut is = Issues::new();
        if self.name.trim().is_empty() {
            is.push("name", "must not be empty");
        }
        is.positive("duration_s", self.duration_s);
        if self.runs.is_empty() {
            is.push("runs", "a spec needs at least one run group");
        }
        for (i, g) in self.runs.iter().enumerate() {
            if g.wind_mps.is_empty() {
                is.push(
                    format!("runs.{i}.wind_mps"),
                    "needs at least one wind speed",
                );
            }
            for (k, w) in g.wind_mps.iter().enumerate() {
                is.non_negative(&format!("runs.{i}.wind_mps.{k}"), *w);
            }
            if g.control.is_empty() {
                is.push(
                    format!("runs.{i}.control"),
                    "needs at least one control case",
                );
            }
            if g.repeats == 0 {
                is.push(format!("runs.{i}.repeats"), "must be at least 1");
            }
            is.non_negative(&format!("runs.{i}.release_jitter_mm"), g.release_jitter_mm);
        }
        for (k, s) in self.truth_set.iter().enumerate() {
            if let Err(e) = Override::parse(s) {
                is.push(format!("truth_set.{k}"), e.to_string());
            }
        }
        let n = &self.noise;
        is.non_negative("noise.laser_white_mm", n.laser_white_mm);
        is.non_negative(
            "noise.laser_drift_mm_per_sqrt_s",
            n.laser_drift_mm_per_sqrt_s,
        );
        is.non_negative("noise.laser_quantization_mm", n.laser_quantization_mm);
        is.non_negative("noise.flap_white_deg", n.flap_white_deg);
        is.within("noise.dropout_probability", n.dropout_probability, 0.0, 0.2);
        is.within(
            "noise.lost_row_probability",
            n.lost_row_probability,
            0.0,
            0.2,
        );
        let im = &self.imperfections;
        if let Some(j) = &im.release_jitter {
            is.non_negative("imperfections.release_jitter.height_mm", j.height_mm);
            is.non_negative("imperfections.release_jitter.point_mm", j.point_mm);
        }
        is.non_negative("imperfections.laser_bias_mm", im.laser_bias_mm);
        is.non_negative("imperfections.laser_slow_drift_mm", im.laser_slow_drift_mm);
        is.non_negative("imperfections.control_period_s", im.control_period_s);
        is.non_negative("imperfections.fine_step_s", im.fine_step_s);
        if let Some(sp) = &im.structure {
            is.within("imperfections.structure.relative", sp.relative, 0.0, 0.3);
            is.within(
                "imperfections.structure.damping_relative",
                sp.damping_relative,
                0.0,
                0.3,
            );
        }
        is.within(
            "imperfections.turbulence_intensity",
            im.turbulence_intensity,
            0.0,
            0.2,
        );
        if im.declare_held && !im.flaps_held {
            is.push(
                "imperfections.declare_held",
                "declares a hold the truth does not have: set flaps_held too",
            );
        }
        is.finish()
    }
}

/// What synth injected, per run: the sidecar `truth.ron`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// The spec's name.
    pub campaign: String,
    /// The overrides the truth was simulated with beyond the manifest's (the hidden part).
    pub truth_set: Vec<String>,
    /// The noise settings.
    pub noise: NoiseConfig,
    /// The imperfections switched on (left out when none).
    #[serde(default, skip_serializing_if = "Imperfections::is_off")]
    pub imperfections: Imperfections,
    /// What was drawn for the whole campaign (left out without imperfections).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<DrawnRig>,
    /// One entry per run, in manifest order.
    pub runs: Vec<RunTruth>,
}

/// The campaign-wide draws of the imperfections: the truth's rig.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DrawnRig {
    /// The truth's structure factors (m, I, ω_h, ω_α, ζ_h, ζ_α, ω_β, ζ_β, I_β), each × the
    /// model's value, when `structure` is on.
    pub structure_factors: Option<[f64; 9]>,
    /// The model's structure with these factors (a `truth_set` that changes the structure
    /// gets the same factors on its own values).
    pub structure: Option<IdentifiedStructure>,
    /// The poles of the RFA fitted to the exact Theodorsen function, K units.
    pub exact_rfa_poles: Option<Vec<f64>>,
    /// Its worst fit error relative to each element's peak over U_red 1–100.
    pub exact_rfa_worst_max_rel: Option<f64>,
}

/// The per-run draws of the imperfections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunImperfections {
    /// The release the truth started from (the manifest may say another).
    pub release: Option<Release>,
    /// Zero offset of L1..L4, mm (applied when `laser_bias_mm` > 0).
    pub laser_bias_mm: [f64; 4],
    /// Slow drift (b₁, b₂) of L1..L4, mm (applied when `laser_slow_drift_mm` > 0).
    pub laser_drift_mm: [[f64; 2]; 4],
    /// Seed of the truth's turbulence (used when `turbulence_intensity` > 0).
    pub turbulence_seed: u64,
}

/// The injected noise of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunTruth {
    /// Run id.
    pub id: String,
    /// Seed of the run's noise stream.
    pub seed: u64,
    /// RMS of (noisy − clean) per compared channel after the same processing `compare`
    /// applies ([`crate::channels::CHANNELS`] order; h in m, angles in rad), before dropouts.
    pub noise_rms: Vec<f64>,
    /// Fields written empty (dropouts).
    pub dropped_fields: usize,
    /// Rows left out.
    pub lost_rows: usize,
    /// Whether the truth tripped the safety switch.
    pub safety_trip: bool,
    /// The imperfections' draws for this run (left out without imperfections).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imperfect: Option<RunImperfections>,
}

/// Options of [`synth`].
#[derive(Debug, Clone, Default)]
pub struct SynthOptions {
    /// Output folder; default `out/<name>`.
    pub out_dir: Option<PathBuf>,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// What [`synth`] wrote.
#[derive(Debug, Clone)]
pub struct SynthOutput {
    /// The campaign manifest.
    pub manifest: PathBuf,
    /// The truth sidecar.
    pub truth_path: PathBuf,
    /// The truth.
    pub truth: Truth,
}

/// The seed of run `index`'s noise stream: SplitMix64 of the spec seed and the index, so
/// each run's draws are fixed by (seed, index) alone.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Reads and validates a spec file (errors name the file, line, column and field).
pub fn load_spec(path: &Path) -> Result<SynthSpec> {
    Ok(scenarios::load_validated(path, &[])?)
}

/// One planned run.
struct Planned {
    run: CampaignRun,
    seed: u64,
    /// The imperfections' draws (`None` without imperfections).
    imp: Option<RunImperfections>,
}

/// Salt of the per-run stream of the imperfections' draws ("imperf").
const IMPERFECTION_SALT: u64 = 0x696D_7065_7266;
/// Salt of the campaign's stream of the structure draws ("struct").
const STRUCTURE_SALT: u64 = 0x7374_7275_6374;

/// The per-run draws, always all of them in a fixed order (so switching one imperfection
/// leaves the others' values): release height, pull point x and y, four biases, eight drift
/// coefficients, the turbulence seed.
fn draw_run(
    im: &Imperfections,
    seed: u64,
    nominal: Release,
    lasers: &plant::LaserArray,
) -> RunImperfections {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ IMPERFECTION_SALT);
    let unit: Normal<f64> = Normal::new(0.0, 1.0).expect("unit normal");
    let mut z = || unit.sample(&mut rng);
    let (dh, dx, dy) = (z(), z(), z());
    let bias: [f64; 4] = std::array::from_fn(|_| z());
    let drift: [[f64; 2]; 4] = std::array::from_fn(|_| [z(), z()]);
    let turbulence_seed = rng.random::<u64>();
    let release = im.release_jitter.map(|j| {
        let h = nominal.height_mm().map_or(0.0, |h| h + j.height_mm * dh);
        match (nominal.pull_point(lasers), nominal) {
            (_, Release::Lasers { .. }) => nominal,
            (None, _) => with_height(nominal, j.height_mm * dh),
            (Some((x, y)), _) => Release::Point {
                x_m: x + 1e-3 * j.point_mm * dx,
                y_m: y + 1e-3 * j.point_mm * dy,
                height_mm: h,
            },
        }
    });
    RunImperfections {
        release: release.or(Some(nominal)),
        laser_bias_mm: bias.map(|b| im.laser_bias_mm * b),
        laser_drift_mm: drift.map(|d| d.map(|v| im.laser_slow_drift_mm * v)),
        turbulence_seed,
    }
}

fn case_tag(c: &ControlCase) -> &'static str {
    match c {
        ControlCase::Scenario => "scn",
        ControlCase::None => "none",
        ControlCase::Leading(_) => "lead",
        ControlCase::Trailing(_) => "trail",
        ControlCase::Both(_) => "both",
    }
}

fn with_height(r: Release, dh_mm: f64) -> Release {
    match r {
        Release::Heave { height_mm } => Release::Heave {
            height_mm: height_mm + dh_mm,
        },
        Release::Edge { edge, height_mm } => Release::Edge {
            edge,
            height_mm: height_mm + dh_mm,
        },
        Release::Corner { corner, height_mm } => Release::Corner {
            corner,
            height_mm: height_mm + dh_mm,
        },
        Release::Point {
            x_m,
            y_m,
            height_mm,
        } => Release::Point {
            x_m,
            y_m,
            height_mm: height_mm + dh_mm,
        },
        Release::Lasers { .. } => r,
    }
}

fn plan(spec: &SynthSpec, scenario_rel: &Path, lasers: &plant::LaserArray) -> Result<Vec<Planned>> {
    let im = &spec.imperfections;
    let mut out = Vec::new();
    for g in &spec.runs {
        for &w in &g.wind_mps {
            for c in &g.control {
                for rep in 0..g.repeats {
                    let index = out.len();
                    let seed = run_seed(spec.seed, index);
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    let jitter = if g.release_jitter_mm > 0.0 {
                        Normal::new(0.0, g.release_jitter_mm)
                            .map_err(|e| crate::invalid!("{e}"))?
                            .sample(&mut rng)
                    } else {
                        0.0
                    };
                    let id = format!("r{index:03}_{}_v{:04.1}_{rep}", case_tag(c), w);
                    let release = with_height(g.release, jitter);
                    let imp = (!im.is_off()).then(|| draw_run(im, seed, release, lasers));
                    out.push(Planned {
                        run: CampaignRun {
                            id: id.clone(),
                            data: PathBuf::from(format!("{id}.csv")),
                            scenario: scenario_rel.to_path_buf(),
                            wind_mps: w,
                            control: *c,
                            release: Some(release),
                            repeat: rep,
                            duration_s: Some(spec.duration_s),
                            pre_release: (im.flaps_held && im.declare_held)
                                .then_some(PreRelease::Held),
                            start: None,
                            set: vec![
                                NO_LASER_QUANTIZATION.to_string(),
                                // The turbulence (if the scenario has any) differs per run.
                                format!("run.seed={}", seed % (1 << 32)),
                            ],
                        },
                        seed,
                        imp,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// A path from `from_dir` to `target` (both made absolute), for the manifest.
fn relative_path(target: &Path, from_dir: &Path) -> Result<PathBuf> {
    let abs =
        |p: &Path| -> Result<PathBuf> { std::path::absolute(p).map_err(io_error("resolving", p)) };
    let (t, f) = (abs(target)?, abs(from_dir)?);
    let tc: Vec<_> = t.components().collect();
    let fc: Vec<_> = f.components().collect();
    let common = tc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    let mut p = PathBuf::new();
    for _ in common..fc.len() {
        p.push("..");
    }
    for c in &tc[common..] {
        p.push(c);
    }
    Ok(p)
}

/// Adds the noise of `cfg` to a clean measurement (in place copy); returns the noisy
/// measurement before dropouts.
pub fn add_noise(clean: &Measurement, cfg: &NoiseConfig, rng: &mut ChaCha8Rng) -> Measurement {
    let mut m = clean.clone();
    let n = m.len();
    let dt = m.sample_period_s();
    let white = Normal::new(0.0, 1.0).expect("unit normal");
    for l in m.lasers_mm.iter_mut() {
        let mut drift = 0.0;
        let step = cfg.laser_drift_mm_per_sqrt_s * dt.sqrt();
        for v in l.iter_mut().take(n) {
            let noisy = *v + cfg.laser_white_mm * white.sample(rng) + drift;
            drift += step * white.sample(rng);
            *v = quantize(noisy, cfg.laser_quantization_mm);
        }
    }
    let enc_deg = if cfg.encoder_steps_per_rev > 0 {
        360.0 / f64::from(cfg.encoder_steps_per_rev)
    } else {
        0.0
    };
    for f in m.flaps_deg.iter_mut() {
        for v in f.iter_mut() {
            *v = quantize(*v + cfg.flap_white_deg * white.sample(rng), enc_deg);
        }
    }
    m
}

fn quantize(v: f64, q: f64) -> f64 {
    if q > 0.0 { (v / q).round() * q } else { v }
}

/// Drops fields (NaN) and rows of a noisy measurement; returns (fields dropped, rows lost).
fn damage(m: &mut Measurement, cfg: &NoiseConfig, rng: &mut ChaCha8Rng) -> (usize, usize) {
    let n = m.len();
    let mut dropped = 0;
    if cfg.dropout_probability > 0.0 {
        // Never the first or last row: a gap must have neighbours to be filled.
        for col in m
            .lasers_mm
            .iter_mut()
            .chain(m.flaps_deg.iter_mut())
            .chain(std::iter::once(&mut m.wind_mps))
        {
            for v in col.iter_mut().take(n.saturating_sub(1)).skip(1) {
                if rng.random::<f64>() < cfg.dropout_probability {
                    *v = f64::NAN;
                    dropped += 1;
                }
            }
        }
    }
    let mut keep = vec![true; n];
    if cfg.lost_row_probability > 0.0 {
        for k in keep.iter_mut().take(n.saturating_sub(1)).skip(1) {
            *k = rng.random::<f64>() >= cfg.lost_row_probability;
        }
    }
    let lost = keep.iter().filter(|k| !**k).count();
    if lost > 0 {
        let filt = |v: &mut Vec<f64>| {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                keep[i - 1]
            });
        };
        filt(&mut m.t_s);
        m.lasers_mm.iter_mut().for_each(filt);
        m.flaps_deg.iter_mut().for_each(filt);
        filt(&mut m.wind_mps);
    }
    (dropped, lost)
}

fn rms_diff(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n as f64).sqrt()
}

/// The truth scenario of a planned run: the manifest's scenario plus `truth_set`.
fn truth_scenario(
    loaded: &measurements::LoadedCampaign,
    run: &CampaignRun,
    truth_set: &[String],
) -> Result<Scenario> {
    let path = loaded.scenario_path(run);
    let text = std::fs::read_to_string(&path).map_err(io_error("reading", &path))?;
    let mut all = loaded.overrides(run);
    all.extend(truth_set.iter().cloned());
    let ov = all
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    scenarios::from_str_validated(&text, &path.display().to_string(), &ov)
        .with_context(|| format!("run {}", run.id))
}

/// Simulates the campaign of `spec` (read from `spec_path`) and writes it.
pub fn synth(spec: &SynthSpec, spec_path: &Path, opts: &SynthOptions) -> Result<SynthOutput> {
    if let Err(issues) = spec.validate() {
        let text: Vec<String> = issues
            .iter()
            .map(|i| format!("{}: {}", i.field, i.message))
            .collect();
        bail!("{}: {}", spec_path.display(), text.join("; "));
    }
    let out_dir = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&spec.name));
    std::fs::create_dir_all(&out_dir).map_err(io_error("creating", &out_dir))?;
    let spec_dir = spec_path.parent().unwrap_or(Path::new("."));
    let model_path = spec_dir.join(&spec.scenario);
    let model: Scenario = scenarios::load_validated(&model_path, &[])?;
    let scenario_rel = relative_path(&model_path, &out_dir)?;
    let planned = plan(spec, &scenario_rel, &model.sensors.lasers)?;
    let rig = draw_rig(&spec.imperfections, spec.seed, &model)?;
    let campaign = Campaign {
        name: spec.name.clone(),
        description: format!(
            "synthetic campaign generated by `flutterlab synth` from {} (seed {}). {}",
            spec_path.display(),
            spec.seed,
            spec.description
        ),
        // The manifest records each run's true release, so its replay starts there; with a
        // hidden release jitter it holds the nominal one and the replay starts where the
        // run's lasers read (the default `FromLasers`).
        defaults: measurements::RunDefaults {
            start: spec
                .imperfections
                .release_jitter
                .is_none()
                .then_some(measurements::StartState::Nominal),
            ..Default::default()
        },
        runs: planned.iter().map(|p| p.run.clone()).collect(),
    };
    let manifest = out_dir.join("campaign.ron");
    measurements::campaign::write(&manifest, &campaign)?;
    let loaded = measurements::LoadedCampaign::load(&manifest)?;

    let bar = crate::progress_bar(planned.len(), "synth", opts.progress);
    let runs: Vec<RunTruth> = planned
        .par_iter()
        .map(|p| {
            let r = synth_run(&loaded, p, spec, rig.as_ref());
            bar.inc(1);
            r
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    let truth = Truth {
        campaign: spec.name.clone(),
        truth_set: spec.truth_set.clone(),
        noise: spec.noise,
        imperfections: spec.imperfections,
        rig: rig.map(|r| r.drawn),
        runs,
    };
    let truth_path = out_dir.join("truth.ron");
    let text = ron::ser::to_string_pretty(&truth, ron::ser::PrettyConfig::new())?;
    std::fs::write(&truth_path, text + "\n").map_err(io_error("writing", &truth_path))?;
    Ok(SynthOutput {
        manifest,
        truth_path,
        truth,
    })
}

/// The campaign-wide part of the imperfections: the drawn structure factors and the RFA of
/// the exact Theodorsen function (`None` without imperfections).
struct RigDraw {
    drawn: DrawnRig,
    /// The aerodynamics' time-domain approximation with exact C(k).
    exact_rfa: Option<aero_rfa::config::RfaConfig>,
}

/// The RFA range of the exact-Theodorsen stand-in.
const EXACT_RFA_U_RED: (f64, f64) = (1.0, 100.0);
/// Its pole count.
const EXACT_RFA_POLES: usize = 4;

fn with_exact_circulation(aero: &mut aero_rfa::AeroConfig) -> Result<()> {
    use aero_rfa::config::DerivativesConfig;
    use aero_rfa::theodorsen::Approximation;
    match &mut aero.derivatives {
        DerivativesConfig::FlatPlate(fp) => fp.circulation.approximation = Approximation::Exact,
        DerivativesConfig::TabulatedOverFlatPlate { flat_plate, .. } => {
            flat_plate.circulation.approximation = Approximation::Exact
        }
        DerivativesConfig::Tabulated(_) => bail!(
            "imperfections.exact_theodorsen: needs flat-plate derivatives (Theodorsen's function \
             enters only there); the scenario's are tabulated"
        ),
    }
    Ok(())
}

fn draw_rig(im: &Imperfections, seed: u64, model: &Scenario) -> Result<Option<RigDraw>> {
    if im.is_off() {
        return Ok(None);
    }
    let mut drawn = DrawnRig::default();
    if let Some(sp) = &im.structure {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ STRUCTURE_SALT);
        let unit: Normal<f64> = Normal::new(0.0, 1.0).expect("unit normal");
        let mut f = [1.0; 9];
        for (k, v) in f.iter_mut().enumerate() {
            let s = if matches!(k, 4 | 5 | 7) {
                sp.damping_relative
            } else {
                sp.relative
            };
            *v = 1.0 + s * unit.sample(&mut rng).clamp(-3.0, 3.0);
        }
        drawn.structure_factors = Some(f);
        drawn.structure = Some(spread_structure(&model.deck.structure, &f)?);
    }
    let mut exact_rfa = None;
    if im.exact_theodorsen {
        let mut aero = model.aero.clone();
        with_exact_circulation(&mut aero)?;
        let (u_lo, u_hi) = EXACT_RFA_U_RED;
        aero.rfa = aero_rfa::config::RfaConfig {
            poles: aero_rfa::config::RfaPoles::Fitted { n: EXACT_RFA_POLES },
            u_red_min: u_lo,
            u_red_max: u_hi,
            n_k: 160,
        };
        let (rfa, report) = aero
            .rfa()
            .context("imperfections.exact_theodorsen: fitting the RFA")?;
        drawn.exact_rfa_poles = Some(rfa.poles().to_vec());
        drawn.exact_rfa_worst_max_rel = Some(report.worst_max_rel());
        exact_rfa = Some(aero_rfa::config::RfaConfig {
            poles: aero_rfa::config::RfaPoles::Given(rfa.poles().to_vec()),
            ..aero.rfa
        });
    }
    Ok(Some(RigDraw { drawn, exact_rfa }))
}

/// The identified form of a structure with the factors of [`DrawnRig::structure_factors`].
fn spread_structure(cfg: &StructureConfig, f: &[f64; 9]) -> Result<IdentifiedStructure> {
    let mut s = match cfg {
        StructureConfig::Identified(i) => *i,
        StructureConfig::Preset(StructurePreset::Table10_2) => IdentifiedStructure::table_10_2(),
        StructureConfig::Preset(StructurePreset::Table10_2Eccentric) => IdentifiedStructure {
            eccentricity: Some(plant::Eccentricity::TABLE_10_2),
            ..IdentifiedStructure::table_10_2()
        },
        StructureConfig::Preset(StructurePreset::Table14_1) => IdentifiedStructure::table_14_1(),
        _ => bail!(
            "imperfections.structure: needs an identified structure (Identified, or the \
             Table10_2 presets) to spread"
        ),
    };
    let m = &mut s.modal;
    m.mass_kg_per_m *= f[0];
    m.inertia_kg_m2_per_m *= f[1];
    m.omega_h_rad_s *= f[2];
    m.omega_a_rad_s *= f[3];
    m.zeta_h *= f[4];
    m.zeta_a *= f[5];
    if let Some(r) = s.roll.as_mut() {
        r.omega_b_rad_s *= f[6];
        r.zeta_b *= f[7];
        r.inertia_kg_m2 *= f[8];
    }
    Ok(s)
}

/// The truth scenario `s` (manifest model + `truth_set`) with the imperfections applied.
fn imperfect(s: &mut Scenario, im: &Imperfections, p: &Planned, rig: &RigDraw) -> Result<()> {
    let imp = p.imp.as_ref().expect("drawn with the imperfections");
    if im.release_jitter.is_some() && s.release.is_some() {
        s.release = imp.release;
    }
    if im.flaps_held {
        s.pre_release = PreRelease::Held;
    }
    if im.structure.is_some() {
        // The same factors on whatever structure the truth has (a `truth_set` may change it).
        let f = rig
            .drawn
            .structure_factors
            .expect("drawn with the structure");
        s.deck.structure = StructureConfig::Identified(spread_structure(&s.deck.structure, &f)?);
    }
    if let Some(r) = &rig.exact_rfa {
        with_exact_circulation(&mut s.aero)?;
        s.aero.rfa = r.clone();
    }
    let e = &mut s.run.engine;
    if im.control_period_s > 0.0 {
        let ratio = e.control_period_s / im.control_period_s;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio.round() < 1.0 {
            bail!(
                "imperfections.control_period_s: {} s does not divide the model's control \
                 period {} s",
                im.control_period_s,
                e.control_period_s
            );
        }
        let ratio = ratio.round() as u32;
        e.control_period_s = im.control_period_s;
        e.sensor_period_s = im.control_period_s;
        for eff in &mut s.effects {
            if let Effect::ControlDelay { ticks } = eff {
                *ticks *= ratio;
            }
        }
    }
    if im.fine_step_s > 0.0 {
        // The base step and RK4 at the fine step; ideal actuators (no controller of their
        // own) are updated at it too: a set-point change reaches the flap within one fine
        // step instead of one actuator period.
        let f = im.fine_step_s;
        if s.actuators == scenarios::schema::ActuatorsConfig::Ideal {
            e.actuator_period_s = f;
        }
        e.base_step_s = f;
        e.integrator = sim_core::IntegratorConfig::Rk4 { dt_s: f };
    }
    if im.turbulence_intensity > 0.0 {
        let t = s
            .wind
            .turbulence
            .get_or_insert(tunnel::wind::TurbulenceConfig {
                intensity: 0.0,
                ..tunnel::wind::TurbulenceConfig::tunnel(0)
            });
        t.seed = imp.turbulence_seed;
        t.intensity = t.intensity.hypot(im.turbulence_intensity);
        if s.run.engine.integrator == sim_core::IntegratorConfig::LinearExact {
            s.run.engine.integrator = sim_core::IntegratorConfig::Rk4 {
                dt_s: s.run.engine.base_step_s,
            };
        }
    }
    if let Err(issues) = s.validate() {
        let text: Vec<String> = issues
            .iter()
            .map(|i| format!("{}: {}", i.field, i.message))
            .collect();
        bail!(
            "the imperfect truth of run {}: {}",
            p.run.id,
            text.join("; ")
        );
    }
    Ok(())
}

/// Laser bias and slow drift of `imp` added to the lasers of `m` (t from its first sample,
/// T its length).
fn bias_and_drift(m: &mut Measurement, im: &Imperfections, imp: &RunImperfections) {
    if im.laser_bias_mm == 0.0 && im.laser_slow_drift_mm == 0.0 {
        return;
    }
    let t0 = m.t_s.first().copied().unwrap_or(0.0);
    let span = (m.t_s.last().copied().unwrap_or(t0) - t0).max(f64::MIN_POSITIVE);
    for (i, l) in m.lasers_mm.iter_mut().enumerate() {
        let [b1, b2] = imp.laser_drift_mm[i];
        for (v, t) in l.iter_mut().zip(&m.t_s) {
            let u = (t - t0) / span;
            *v += imp.laser_bias_mm[i] + b1 * u + b2 * u * u;
        }
    }
}

fn synth_run(
    loaded: &measurements::LoadedCampaign,
    p: &Planned,
    spec: &SynthSpec,
    rig: Option<&RigDraw>,
) -> Result<RunTruth> {
    let mut s = truth_scenario(loaded, &p.run, &spec.truth_set)?;
    if let Some(rig) = rig {
        imperfect(&mut s, &spec.imperfections, p, rig)?;
    }
    let sim = rig::simulate::simulate(&s)?;
    let mut clean = Measurement::from_frames(&sim.frames, sim.step_ns)?;
    if let Some(imp) = &p.imp {
        bias_and_drift(&mut clean, &spec.imperfections, imp);
    }
    // The jitter drew the first number of this seed's stream; the noise uses its own stream.
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed ^ 0x6E6F_6973_65); // "noise"
    let mut noisy = add_noise(&clean, &spec.noise, &mut rng);
    let popts = ProcessOptions::default();
    let lasers = &s.sensors.lasers;
    let pc = process(&clean, lasers, &popts)?;
    let pn = process(&noisy, lasers, &popts)?;
    let noise_rms = channels_of(&pn.positions.q, &pn.positions.flaps_rad)
        .iter()
        .zip(channels_of(&pc.positions.q, &pc.positions.flaps_rad))
        .map(|(a, b)| rms_diff(a, b))
        .collect();
    let (dropped_fields, lost_rows) = damage(&mut noisy, &spec.noise, &mut rng);
    let path = loaded.data_path(&p.run);
    measurements::write_rig_csv(&path, &noisy)?;
    Ok(RunTruth {
        id: p.run.id.clone(),
        seed: p.seed,
        noise_rms,
        dropped_fields,
        lost_rows,
        safety_trip: sim.safety_trip_step.is_some(),
        imperfect: p.imp.clone(),
    })
}

/// `flutterlab synth <spec> [--out DIR] [--seed N]`: prints where it wrote the campaign;
/// `seed` replaces the spec's (a replicate with other random draws).
pub fn cli(spec_path: &Path, out: Option<PathBuf>, seed: Option<u64>) -> Result<()> {
    let mut spec = load_spec(spec_path)?;
    if let Some(seed) = seed {
        spec.seed = seed;
    }
    let o = synth(
        &spec,
        spec_path,
        &SynthOptions {
            out_dir: out,
            progress: true,
        },
    )?;
    println!(
        "wrote {} runs: {} (truth: {})",
        o.truth.runs.len(),
        o.manifest.display(),
        o.truth_path.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per-run seeds differ between runs and do not depend on anything but (seed, index).
    #[test]
    fn run_seeds_are_distinct_and_fixed() {
        let a: Vec<u64> = (0..100).map(|i| run_seed(7, i)).collect();
        let mut b = a.clone();
        b.sort();
        b.dedup();
        assert_eq!(b.len(), 100);
        assert_eq!(run_seed(7, 3), a[3]);
        assert_ne!(run_seed(8, 3), a[3]);
    }

    /// Laser white noise of σ then 0.1 mm quantization: RMS ≈ √(σ² + q²/12).
    #[test]
    fn laser_noise_rms_matches_white_plus_quantization() {
        let n = 40_000;
        let clean = Measurement {
            source: "<t>".into(),
            t_s: (0..n).map(|k| k as f64 * 0.005).collect(),
            lasers_mm: std::array::from_fn(|i| {
                (0..n)
                    .map(|k| 3.0 * (k as f64 * 0.01 + i as f64).sin())
                    .collect()
            }),
            flaps_deg: std::array::from_fn(|_| vec![0.0; n]),
            wind_mps: vec![8.0; n],
            repairs: Default::default(),
        };
        let cfg = NoiseConfig {
            laser_white_mm: 0.05,
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let noisy = add_noise(&clean, &cfg, &mut rng);
        let r = rms_diff(&noisy.lasers_mm[2], &clean.lasers_mm[2]);
        let expect = (0.05f64.powi(2) + 0.01 / 12.0).sqrt();
        assert!((r / expect - 1.0).abs() < 0.02, "{r} vs {expect}");
        // Quantized to the 0.1 mm grid.
        let v = noisy.lasers_mm[0][123] / 0.1;
        assert!((v - v.round()).abs() < 1e-9);
        // Drift: a random walk's RMS over T grows like σ_d √(T/2) on average.
        let cfg = NoiseConfig {
            laser_white_mm: 0.0,
            laser_quantization_mm: 0.0,
            laser_drift_mm_per_sqrt_s: 0.1,
            ..Default::default()
        };
        let mut acc = 0.0;
        for s in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + s);
            let noisy = add_noise(&clean, &cfg, &mut rng);
            acc += rms_diff(&noisy.lasers_mm[0], &clean.lasers_mm[0]).powi(2);
        }
        let t = (n - 1) as f64 * 0.005;
        let expect = 0.1f64.powi(2) * t / 2.0;
        assert!(
            (acc / 20.0 / expect - 1.0).abs() < 0.5,
            "{} vs {expect}",
            acc / 20.0
        );
    }
}
