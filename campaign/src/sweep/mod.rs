//! `flutterlab sweep` and `flutterlab sweep-merge`: parameter sweeps over scenario fields.
//!
//! A sweep file (RON, [`SweepFile`]) names a base scenario, the points to run (a [`Points::Grid`]
//! of axes over scenario fields by path, as `--set`, or a [`Points::List`] of override sets),
//! seeds, and what to compute per point: the time-domain run's summary numbers
//! ([`TimeDomain`], from [`rig::run::run`] without a recording) and/or the frequency-domain
//! flutter analysis ([`FlutterSpec`], from [`rig::flutter_analysis::analyze_with`]).
//!
//! The result is a tidy [`Table`]: one row per point × seed, in point order, columns `point`,
//! `seed`, the axis values, the outputs and `status`. Points run in parallel on a rayon pool;
//! each point is independent and the rows are collected by index, so the table is the same
//! bytes for any thread count. `--shard K/N` runs the points whose index % N == K; [`merge`]
//! joins shard tables and checks that they cover the sweep exactly once.
//!
//! `flutterlab sweep` appends each row to `<table>.partial` as it finishes: Ctrl-C keeps
//! the finished rows (and says so), and the same command run again skips them. The whole
//! table is written in point order when the sweep completes, the same bytes as a sweep run
//! in one go. A point whose delay-phase iteration does not converge is data
//! (`status` = `not_converged: …`): the sweep exits non-zero only under `--strict`, or
//! when a row failed otherwise, or when no row converged.

pub mod plot;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;
use scenarios::schema::Scenario;
use scenarios::{Override, ScenarioError};
use serde::Deserialize;

use rig::flutter_analysis::{self, FlutterMethod};
use rig::run::{self, RunOptions, RunReport};

use crate::{Interrupted, bail, io_error};

pub use plot::PlotSpec;

/// Errors of sweep input (the sweep file, its axes, shard tables); each names its file.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file does not read or parse.
    #[error("{0}")]
    File(String),
    /// An axis (or list point, or the global `set`) whose override does not apply to the base
    /// scenario.
    #[error("{file}: {axis}: {}", rig::error::chain_text(.error))]
    Axis {
        /// The sweep file.
        file: String,
        /// Which axis and value, e.g. ``axis 1 `controller.leading.gain`, value `2.0` ``.
        axis: String,
        /// The scenario loader's error (file:line:column: field path: message).
        error: ScenarioError,
    },
    /// A `--shard K/N` that is not two integers with K < N.
    #[error("--shard `{0}`: expected K/N with 0 <= K < N, e.g. 0/4")]
    Shard(String),
    /// A shard table that does not belong to the sweep, or shards that do not cover it
    /// exactly once.
    #[error("{file}: {message}")]
    Merge {
        /// The table (or the sweep file, for coverage).
        file: String,
        /// What is wrong.
        message: String,
    },
}

/// Most points a sweep file may expand to (rows are this times the seeds).
pub const MAX_POINTS: usize = 10_000_000;

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Short name: output files are `<name>.csv` and `<name>.svg`.
    pub name: String,
    /// What the sweep reproduces (free text).
    #[serde(default)]
    pub description: String,
    /// The base scenario, relative to the sweep file's folder.
    pub base: PathBuf,
    /// Overrides applied to every point before the point's own (`path=value`, as `--set`).
    #[serde(default)]
    pub set: Vec<String>,
    /// The points.
    pub points: Points,
    /// Seeds: each point runs once per seed with `run.seed` set to it; empty: once, with the
    /// scenario's own seed.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Time-domain run per point, and which of its summary numbers to tabulate.
    #[serde(default)]
    pub time_domain: Option<TimeDomain>,
    /// Frequency-domain flutter analysis per point.
    #[serde(default)]
    pub flutter: Option<FlutterSpec>,
    /// Plots of the table; empty: a heat map for two numeric axes, curves otherwise.
    #[serde(default)]
    pub plots: Vec<PlotSpec>,
}

/// The points of a sweep.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub enum Points {
    /// Every combination of the axes' values; the first axis varies slowest.
    Grid(Vec<Axis>),
    /// An explicit list of points, each a set of overrides.
    List(Vec<ListPoint>),
}

/// One axis of a grid.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Axis {
    /// One field, by path; each value is RON text (`"1.2"`, `"RadPerRad(1.2)"`, `"Seed(\"A6000\")"`).
    Values {
        /// Field path, as `--set` (`controller.leading.timing.delay_s`).
        path: String,
        /// The values, RON text.
        values: Vec<String>,
        /// More paths set to the same value (e.g. both edges' gains).
        #[serde(default)]
        also: Vec<String>,
        /// Column name (default: the path).
        #[serde(default)]
        name: Option<String>,
    },
    /// `n` evenly spaced numbers from `from` to `to` (both included), rounded to 12
    /// significant decimals; `template` wraps each number, `{}` marking where
    /// (`"RadPerRad({})"`).
    Range {
        /// Field path, as `--set`.
        path: String,
        /// First value (unit of the field).
        from: f64,
        /// Last value (unit of the field).
        to: f64,
        /// Number of values (≥ 1; 1 gives `from`).
        n: usize,
        /// RON text around the number, `{}` replaced by it.
        #[serde(default)]
        template: Option<String>,
        /// More paths set to the same value.
        #[serde(default)]
        also: Vec<String>,
        /// Column name (default: the path).
        #[serde(default)]
        name: Option<String>,
    },
    /// Named options, each a set of overrides (a model variant, a flap subset, ...).
    Choice {
        /// Column name.
        name: String,
        /// The options; the column holds their labels.
        options: Vec<ListPoint>,
    },
}

/// A labelled set of overrides.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListPoint {
    /// Label written in the table.
    pub label: String,
    /// Overrides (`path=value`, as `--set`).
    pub set: Vec<String>,
}

/// The time-domain run of each point.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeDomain {
    /// Summary numbers to tabulate; empty: all of them.
    #[serde(default)]
    pub metrics: Vec<Metric>,
}

/// A number of the run summary ([`RunReport`]); the column is named as the variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[allow(non_camel_case_types)]
pub enum Metric {
    /// `true` when the run went to its end.
    completed,
    /// decaying | neutral | fluttering | diverging.
    verdict,
    /// Largest |h|, mm.
    peak_h_mm,
    /// Largest |α|, deg.
    peak_alpha_deg,
    /// Largest |β|, deg.
    peak_beta_deg,
    /// Largest |laser|, mm.
    peak_laser_mm,
    /// Largest |flap angle|, deg.
    peak_flap_deg,
    /// Heave frequency, Hz (run classification; empty when not oscillatory).
    f_h_hz,
    /// Heave damping ratio, – (empty when not oscillatory).
    zeta_h,
    /// Pitch frequency, Hz.
    f_alpha_hz,
    /// Pitch damping ratio, –.
    zeta_alpha,
    /// Roll frequency, Hz.
    f_beta_hz,
    /// Roll damping ratio, –.
    zeta_beta,
    /// Time of the safety trip, s (empty: none).
    safety_trip_s,
    /// Time of the control trigger, s (empty: none).
    control_trigger_s,
    /// Eq 13.3: flap cost, J.
    c_f_j,
    /// Eq 13.3: heave cost C_h, J.
    c_h_j,
    /// Eq 13.3: pitch cost C_α, J.
    c_alpha_j,
    /// Eq 13.3: roll cost C_β, J.
    c_beta_j,
    /// Eq 13.4: benefit B_X = 1/(C_h + C_α + C_β), 1/J.
    b_x_per_j,
    /// Eq 13.4: P1 = C_X + w C_f, J.
    p1_j,
    /// Eq 13.5: P2 = C_f C_X, J².
    p2_j2,
}

impl Metric {
    /// Every metric, in table order.
    pub const ALL: [Metric; 22] = [
        Metric::completed,
        Metric::verdict,
        Metric::peak_h_mm,
        Metric::peak_alpha_deg,
        Metric::peak_beta_deg,
        Metric::peak_laser_mm,
        Metric::peak_flap_deg,
        Metric::f_h_hz,
        Metric::zeta_h,
        Metric::f_alpha_hz,
        Metric::zeta_alpha,
        Metric::f_beta_hz,
        Metric::zeta_beta,
        Metric::safety_trip_s,
        Metric::control_trigger_s,
        Metric::c_f_j,
        Metric::c_h_j,
        Metric::c_alpha_j,
        Metric::c_beta_j,
        Metric::b_x_per_j,
        Metric::p1_j,
        Metric::p2_j2,
    ];

    /// The column name.
    pub fn name(self) -> String {
        format!("{self:?}")
    }

    /// The cell of a run summary (empty when the run has no such number).
    pub fn cell(self, r: &RunReport) -> String {
        let c = r.classification.as_ref();
        let m = r.metrics.as_ref();
        let num = |v: Option<f64>| v.map_or(String::new(), cell);
        match self {
            Metric::completed => r.completed.to_string(),
            Metric::verdict => format!("{:?}", r.verdict).to_lowercase(),
            Metric::peak_h_mm => cell(r.peak_h_mm),
            Metric::peak_alpha_deg => cell(r.peak_alpha_deg),
            Metric::peak_beta_deg => cell(r.peak_beta_deg),
            Metric::peak_laser_mm => cell(r.peak_laser_mm),
            Metric::peak_flap_deg => cell(r.peak_flap_deg),
            Metric::f_h_hz => num(c.and_then(|c| c.h.frequency_hz)),
            Metric::zeta_h => num(c.and_then(|c| c.h.damping_ratio)),
            Metric::f_alpha_hz => num(c.and_then(|c| c.alpha.frequency_hz)),
            Metric::zeta_alpha => num(c.and_then(|c| c.alpha.damping_ratio)),
            Metric::f_beta_hz => num(c.and_then(|c| c.beta.frequency_hz)),
            Metric::zeta_beta => num(c.and_then(|c| c.beta.damping_ratio)),
            Metric::safety_trip_s => num(r.safety_trip_s),
            Metric::control_trigger_s => num(r.control_trigger_s),
            Metric::c_f_j => num(m.map(|m| m.c_f_j)),
            Metric::c_h_j => num(m.map(|m| m.c_h_j)),
            Metric::c_alpha_j => num(m.map(|m| m.c_alpha_j)),
            Metric::c_beta_j => num(m.map(|m| m.c_beta_j)),
            Metric::b_x_per_j => num(m.map(|m| m.b_x_per_j)),
            Metric::p1_j => num(m.map(|m| m.p1_j)),
            Metric::p2_j2 => num(m.map(|m| m.p2_j2)),
        }
    }
}

/// The frequency-domain analysis of each point.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlutterSpec {
    /// Solver (default Theodorsen's method).
    #[serde(default)]
    pub method: Method,
    /// Derivatives to drop (`H4`, `A4`, ...).
    #[serde(default)]
    pub drop: Vec<String>,
    /// Theodorsen's method: also look for a static divergence with the eigen analysis
    /// (default true; costly with delay laws, about 20× the flutter solution).
    #[serde(default = "yes")]
    pub divergence: bool,
}

fn yes() -> bool {
    true
}

/// The solver of [`FlutterSpec`] (as `flutterlab flutter --method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Method {
    /// Theodorsen's method with the scenario's flap law (Eq 9.13–9.21).
    #[default]
    Theodorsen,
    /// Eigenvalues of the linearized time-domain model against wind speed (V–g).
    Eigen,
    /// Selberg's formula (Eq 9.22).
    Selberg,
}

/// The flutter columns, in table order.
pub const FLUTTER_COLUMNS: [&str; 7] = [
    "flutter_speed_mps",
    "flutter_frequency_rad_s",
    "divergence_speed_mps",
    "first_instability",
    "critical_speed_mps",
    "phase_leading_deg",
    "phase_trailing_deg",
];

/// A sweep file with its base scenario, expanded into points.
#[derive(Debug, Clone)]
pub struct LoadedSweep {
    /// The sweep file's path.
    pub path: PathBuf,
    /// Its content.
    pub file: SweepFile,
    /// The base scenario's path (resolved against the sweep file's folder).
    pub base_path: PathBuf,
    /// The base scenario's text.
    pub base_text: String,
    /// Axis column names.
    pub axis_columns: Vec<String>,
    /// The points, in index order.
    pub points: Vec<Point>,
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Index (row order; the shard of the point is `index % N`).
    pub index: usize,
    /// One cell per axis column.
    pub cells: Vec<String>,
    /// Its overrides (after the sweep's global `set`).
    pub set: Vec<String>,
}

/// One override source, for messages.
struct Source {
    what: String,
    set: Vec<String>,
}

/// A number's cell: the shortest text that reads back to the same f64, with an exponent
/// for very small and large magnitudes (`2.03e-18`, not eighteen zeros).
pub fn cell(v: f64) -> String {
    format!("{v:?}")
}

fn format_number(v: f64) -> String {
    // 12 significant decimals: 0.1 * 3 is written 0.3, and the text is what is applied.
    if v == 0.0 || !v.is_finite() {
        return format!("{v:?}");
    }
    let digits = 11 - v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits.clamp(-300, 300));
    let r = (v * scale).round() / scale;
    format!("{r:?}")
}

impl Axis {
    /// Column name.
    pub fn column(&self) -> String {
        match self {
            Axis::Values { path, name, .. } | Axis::Range { path, name, .. } => {
                name.clone().unwrap_or_else(|| path.clone())
            }
            Axis::Choice { name, .. } => name.clone(),
        }
    }

    /// Number of values.
    fn len(&self) -> usize {
        match self {
            Axis::Values { values, .. } => values.len(),
            Axis::Range { n, .. } => *n,
            Axis::Choice { options, .. } => options.len(),
        }
    }

    /// The axis's values as (cell, overrides).
    fn expand(&self) -> Vec<(String, Vec<String>)> {
        match self {
            Axis::Values {
                path, values, also, ..
            } => values
                .iter()
                .map(|v| (v.clone(), set_all(path, also, v)))
                .collect(),
            Axis::Range {
                path,
                from,
                to,
                n,
                template,
                also,
                ..
            } => (0..*n)
                .map(|i| {
                    let v = if *n <= 1 {
                        *from
                    } else {
                        from + (to - from) * i as f64 / (*n - 1) as f64
                    };
                    let num = format_number(v);
                    let text = template
                        .as_ref()
                        .map_or(num.clone(), |t| t.replace("{}", &num));
                    (num, set_all(path, also, &text))
                })
                .collect(),
            Axis::Choice { options, .. } => options
                .iter()
                .map(|o| (o.label.clone(), o.set.clone()))
                .collect(),
        }
    }
}

/// `path=value` for the path and each of `also`.
fn set_all(path: &str, also: &[String], value: &str) -> Vec<String> {
    std::iter::once(path)
        .chain(also.iter().map(String::as_str))
        .map(|p| format!("{p}={value}"))
        .collect()
}

fn parse_overrides(set: &[String]) -> Result<Vec<Override>, ScenarioError> {
    set.iter().map(|s| Override::parse(s)).collect()
}

impl LoadedSweep {
    /// Read a sweep file and its base scenario, expand its points and check every axis
    /// value on the base scenario (an error names the sweep file and the axis).
    pub fn load(path: impl AsRef<Path>) -> Result<LoadedSweep, SweepError> {
        let path = path.as_ref();
        let text =
            scenarios::read_text(path).map_err(|e| SweepError::File(rig::error::chain_text(&e)))?;
        let file: SweepFile = scenarios::from_str_named(&text, &path.display().to_string())
            .map_err(|e| SweepError::File(rig::error::chain_text(&e)))?;
        Self::from_file(path, file)
    }

    /// [`LoadedSweep::load`] from a parsed file (`path` locates the base scenario).
    pub fn from_file(path: &Path, file: SweepFile) -> Result<LoadedSweep, SweepError> {
        let fname = path.display().to_string();
        let dir = path.parent().unwrap_or(Path::new("."));
        let base_path = dir.join(&file.base);
        let base_text = std::fs::read_to_string(&base_path).map_err(|e| {
            SweepError::File(format!(
                "{fname}: field base: cannot read the base scenario {}: {e}",
                base_path.display()
            ))
        })?;
        Self::from_base(path, file, base_path, base_text)
    }

    /// [`LoadedSweep::from_file`] with the base scenario's text given (`file.base` is not
    /// read; `base_path` names the scenario in messages): a sweep built in memory, e.g. from
    /// Python over a scenario with overrides.
    pub fn from_base(
        path: &Path,
        file: SweepFile,
        base_path: PathBuf,
        base_text: String,
    ) -> Result<LoadedSweep, SweepError> {
        let fname = path.display().to_string();
        let (axis_columns, per_axis, sources) = match &file.points {
            Points::Grid(axes) => {
                if axes.is_empty() {
                    return Err(SweepError::File(format!(
                        "{fname}: field points: a grid needs at least one axis"
                    )));
                }
                // Count before expanding: a typo like n: 100000000000 must not allocate.
                let total = axes
                    .iter()
                    .try_fold(1usize, |acc, a| acc.checked_mul(a.len()));
                if total.is_none_or(|t| t > MAX_POINTS) {
                    return Err(SweepError::File(format!(
                        "{fname}: field points: the grid has {} points, more than the {MAX_POINTS} a sweep file may hold (split it with --shard or into several files)",
                        total.map_or("too many".to_string(), |t| t.to_string())
                    )));
                }
                let mut sources = Vec::new();
                let mut per_axis = Vec::new();
                for (i, a) in axes.iter().enumerate() {
                    let vals = a.expand();
                    if vals.is_empty() {
                        return Err(SweepError::File(format!(
                            "{fname}: axis {i} `{}` has no values",
                            a.column()
                        )));
                    }
                    for (cell, set) in &vals {
                        sources.push(Source {
                            what: format!("axis {i} `{}`, value `{cell}`", a.column()),
                            set: set.clone(),
                        });
                    }
                    per_axis.push(vals);
                }
                (axes.iter().map(Axis::column).collect(), per_axis, sources)
            }
            Points::List(list) => {
                if list.is_empty() {
                    return Err(SweepError::File(format!(
                        "{fname}: field points: the list is empty"
                    )));
                }
                let sources = list
                    .iter()
                    .enumerate()
                    .map(|(i, p)| Source {
                        what: format!("list point {i} `{}`", p.label),
                        set: p.set.clone(),
                    })
                    .collect();
                let vals = list
                    .iter()
                    .map(|p| (p.label.clone(), p.set.clone()))
                    .collect();
                (vec!["case".to_string()], vec![vals], sources)
            }
        };
        let sweep = LoadedSweep {
            path: path.to_path_buf(),
            points: grid_points(&per_axis),
            file,
            base_path,
            base_text,
            axis_columns,
        };
        // The global overrides alone, then each axis value with them: an error names its axis.
        sweep.check(&Source {
            what: "field set".into(),
            set: Vec::new(),
        })?;
        for s in &sources {
            sweep.check(s)?;
        }
        Ok(sweep)
    }

    fn check(&self, src: &Source) -> Result<(), SweepError> {
        self.scenario(&src.set, None)
            .map(|_| ())
            .map_err(|error| SweepError::Axis {
                file: self.path.display().to_string(),
                axis: src.what.clone(),
                error,
            })
    }

    /// The base scenario with the global overrides, `set`, and `run.seed` when given.
    pub fn scenario(&self, set: &[String], seed: Option<u64>) -> Result<Scenario, ScenarioError> {
        let mut all = self.file.set.clone();
        all.extend(set.iter().cloned());
        if let Some(s) = seed {
            all.push(format!("run.seed={s}"));
        }
        let ov = parse_overrides(&all)?;
        scenarios::from_str_validated(&self.base_text, &self.base_path.display().to_string(), &ov)
    }

    /// The seeds of each point (`None`: the scenario's own).
    pub fn seeds(&self) -> Vec<Option<u64>> {
        if self.file.seeds.is_empty() {
            vec![None]
        } else {
            self.file.seeds.iter().map(|s| Some(*s)).collect()
        }
    }

    /// Output columns (after `point`, `seed` and the axes; `status` follows).
    pub fn output_columns(&self) -> Vec<String> {
        let mut c = Vec::new();
        if let Some(td) = &self.file.time_domain {
            let ms: Vec<Metric> = if td.metrics.is_empty() {
                Metric::ALL.to_vec()
            } else {
                td.metrics.clone()
            };
            c.extend(ms.iter().map(|m| m.name()));
        }
        if self.file.flutter.is_some() {
            c.extend(FLUTTER_COLUMNS.iter().map(|s| s.to_string()));
        }
        c
    }

    /// The table's header.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["point".to_string(), "seed".to_string()];
        h.extend(self.axis_columns.iter().cloned());
        h.extend(self.output_columns());
        h.push("status".into());
        h
    }

    /// Number of rows of the whole sweep.
    pub fn n_rows(&self) -> usize {
        self.points.len() * self.seeds().len()
    }
}

/// The cartesian product of the axes' values, the first axis varying slowest.
fn grid_points(per_axis: &[Vec<(String, Vec<String>)>]) -> Vec<Point> {
    let n: usize = per_axis.iter().map(Vec::len).product();
    (0..n)
        .map(|index| {
            let mut rem = index;
            let mut picks = vec![0; per_axis.len()];
            for (k, vals) in per_axis.iter().enumerate().rev() {
                picks[k] = rem % vals.len();
                rem /= vals.len();
            }
            let mut cells = Vec::new();
            let mut set = Vec::new();
            for (k, p) in picks.iter().enumerate() {
                cells.push(per_axis[k][*p].0.clone());
                set.extend(per_axis[k][*p].1.iter().cloned());
            }
            Point { index, cells, set }
        })
        .collect()
}

/// A deterministic slice of a sweep: the points whose index % `n` == `k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// Parse `K/N`.
    pub fn parse(s: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::Shard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Whether point `index` belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k
    }
}

/// How to run a sweep.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Threads of the rayon pool (default: rayon's, the number of cores).
    pub threads: Option<usize>,
    /// Run one slice only.
    pub shard: Option<Shard>,
    /// Draw a progress bar on stderr (when it is a terminal).
    pub progress: bool,
    /// Ctrl-C flag: no new point starts once it is set, and a point it cut short is not
    /// kept.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Append each finished row to this CSV file, and skip the rows it already holds
    /// (resume).
    pub partial: Option<PathBuf>,
}

/// What a sweep stopped by Ctrl-C kept (the [`crate::Interrupted`] of a sweep).
#[derive(Debug, Clone, PartialEq)]
pub struct Kept {
    /// Rows finished (this run and earlier ones).
    pub rows: usize,
    /// Rows of the sweep (or shard).
    pub total: usize,
    /// The partial table.
    pub partial: Option<PathBuf>,
}

/// Status prefix of a row whose delay-phase iteration did not converge.
pub const NOT_CONVERGED: &str = "not_converged";

/// The rows already in a partial table of the same header, by (point, seed) cells.
fn read_partial(path: &Path, header: &[String]) -> BTreeMap<(String, String), Vec<String>> {
    let mut done = BTreeMap::new();
    let Ok(t) = Table::read_csv(path) else {
        return done;
    };
    if t.header != header {
        return done;
    }
    for r in t.rows {
        if r.len() == header.len() {
            done.insert((r[0].clone(), r[1].clone()), r);
        }
    }
    done
}

/// A tidy table: the header and the rows (all cells text, numbers as Rust writes f64:
/// the shortest text that reads back to the same number).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, one cell per column.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// The index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// CSV text.
    pub fn to_csv(&self) -> Result<Vec<u8>, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header)?;
        for r in &self.rows {
            w.write_record(r)?;
        }
        w.into_inner().map_err(|e| e.into_error().into())
    }

    /// Write the CSV file (creating its folder).
    pub fn write_csv(&self, path: &Path) -> crate::Result<()> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(io_error("creating", d))?;
        }
        std::fs::write(path, self.to_csv()?).map_err(io_error("writing", path))
    }

    /// Read a CSV table.
    pub fn read_csv(path: &Path) -> Result<Table, SweepError> {
        let err = |message: String| SweepError::Merge {
            file: path.display().to_string(),
            message,
        };
        let mut r = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_path(path)
            .map_err(|e| err(format!("cannot read: {e}")))?;
        let header = r
            .headers()
            .map_err(|e| err(format!("header: {e}")))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| err(e.to_string()))?;
            rows.push(rec.iter().map(str::to_string).collect());
        }
        Ok(Table { header, rows })
    }
}

/// One job: a point and a seed.
struct Job<'a> {
    point: &'a Point,
    seed: Option<u64>,
}

/// Run a sweep (or one shard of it). Rows are in point order, seeds in file order, whatever
/// the number of threads. Bad combinations of axis values stop the sweep before any point
/// runs; a point whose computation fails has its message in `status` and empty outputs.
pub fn run_sweep(sweep: &LoadedSweep, opts: &SweepOptions) -> crate::Result<Table> {
    let seeds = sweep.seeds();
    let jobs: Vec<Job<'_>> = sweep
        .points
        .iter()
        .filter(|p| opts.shard.is_none_or(|s| s.contains(p.index)))
        .flat_map(|p| seeds.iter().map(move |s| Job { point: p, seed: *s }))
        .collect();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = opts.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder.build().map_err(|e| crate::invalid!("{e}"))?;
    let bar = progress_bar(opts.progress, jobs.len(), &sweep.file.name);
    let n_out = sweep.output_columns().len();
    let header = sweep.header();
    let stop = opts.interrupt.clone();
    let stopped = || stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst));
    // Rows a previous, interrupted run finished; the partial file gets the new ones.
    let done = opts
        .partial
        .as_deref()
        .map(|p| read_partial(p, &header))
        .unwrap_or_default();
    let writer = match &opts.partial {
        Some(p) => Some(Mutex::new(partial_writer(p, done.is_empty(), &header)?)),
        None => None,
    };
    let key = |j: &Job<'_>, s: &Scenario| (j.point.index.to_string(), s.run.seed.to_string());
    let rows = pool.install(|| {
        // Scenarios first: a bad combination stops the sweep before anything runs.
        let scenarios = point_scenarios(sweep, &jobs)?;
        // One task per point: points differ in cost (a run that trips the safety switch
        // stops its turbulence; one that stops early is shorter), and rayon's adaptive
        // split would otherwise hand a thread a block of costly points that no idle thread
        // can steal from.
        let rows: Vec<Option<Vec<String>>> = jobs
            .par_iter()
            .zip(scenarios.into_par_iter())
            .with_max_len(1)
            .map(|(j, s)| {
                if let Some(r) = done.get(&key(j, &s)) {
                    bar.inc(1);
                    return Some(r.clone());
                }
                if stopped() {
                    return None;
                }
                let mut row = vec![j.point.index.to_string(), s.run.seed.to_string()];
                row.extend(j.point.cells.iter().cloned());
                let (outs, status) = point_outputs(sweep, &s, stop.clone(), n_out);
                // A point Ctrl-C cut short is not a result.
                if stopped() {
                    return None;
                }
                row.extend(outs);
                row.push(status);
                if let Some(w) = &writer {
                    let mut w = w.lock().expect("the partial table's lock");
                    // A row that cannot be kept is still in the table at the end.
                    let _ = w
                        .write_record(&row)
                        .and_then(|_| w.flush().map_err(Into::into));
                }
                bar.inc(1);
                Some(row)
            })
            .collect();
        Ok::<_, crate::Error>(rows)
    })?;
    bar.finish_and_clear();
    if rows.iter().any(Option::is_none) {
        return Err(Interrupted {
            kept: Some(Kept {
                rows: rows.iter().filter(|r| r.is_some()).count(),
                total: rows.len(),
                partial: opts.partial.clone(),
            }),
        }
        .into());
    }
    Ok(Table {
        header,
        rows: rows.into_iter().flatten().collect(),
    })
}

/// Every job's scenario, or the first bad combination of axis values as an error naming
/// the sweep file and the point.
fn point_scenarios(sweep: &LoadedSweep, jobs: &[Job<'_>]) -> crate::Result<Vec<Scenario>> {
    let mut scenarios: Vec<Result<Scenario, ScenarioError>> = jobs
        .par_iter()
        .map(|j| sweep.scenario(&j.point.set, j.seed))
        .collect();
    if let Some(k) = scenarios.iter().position(Result::is_err) {
        let j = &jobs[k];
        return Err(crate::Error::Context {
            what: format!(
                "{}: point {} ({})",
                sweep.path.display(),
                j.point.index,
                j.point.set.join(", ")
            ),
            source: Box::new(scenarios.swap_remove(k).expect_err("an error").into()),
        });
    }
    Ok(scenarios
        .into_iter()
        .map(|s| s.expect("checked above"))
        .collect())
}

/// The sweep's progress bar over `n` points (hidden unless `show`), labelled `name`.
fn progress_bar(show: bool, n: usize, name: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(n as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} points, {elapsed} elapsed, eta {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    b.set_message(name.to_string());
    b
}

/// The partial table's writer at `p`: a `fresh` file gets the `header`, else the new rows
/// are appended to the rows a previous, interrupted run finished.
fn partial_writer(
    p: &std::path::Path,
    fresh: bool,
    header: &[String],
) -> crate::Result<csv::Writer<std::fs::File>> {
    let f = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(!fresh)
        .truncate(fresh)
        .open(p)
        .map_err(io_error("cannot write the partial table", p))?;
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(f);
    if fresh {
        w.write_record(header)?;
        w.flush()
            .map_err(io_error("cannot write the partial table", p))?;
    }
    Ok(w)
}

/// One point's output cells and status: `ok`, `not converged: …` or `error: …` (then
/// `n_out` empty cells).
fn point_outputs(
    sweep: &LoadedSweep,
    s: &Scenario,
    interrupt: Option<Arc<AtomicBool>>,
    n_out: usize,
) -> (Vec<String>, String) {
    match evaluate(sweep, s, interrupt) {
        Ok(o) => (o, "ok".to_string()),
        Err(e) => {
            let msg = rig::error::chain_text(&e);
            let status = if msg.contains("did not converge") {
                format!("{NOT_CONVERGED}: {msg}")
            } else {
                format!("error: {msg}")
            };
            (vec![String::new(); n_out], status)
        }
    }
}

/// The output cells of one point.
fn evaluate(
    sweep: &LoadedSweep,
    s: &Scenario,
    interrupt: Option<Arc<AtomicBool>>,
) -> Result<Vec<String>, rig::RigError> {
    let mut out = Vec::new();
    if let Some(td) = &sweep.file.time_domain {
        let opts = RunOptions {
            interrupt,
            ..RunOptions::default()
        };
        let report = run::run(s, "", &opts)?;
        let ms: &[Metric] = if td.metrics.is_empty() {
            &Metric::ALL
        } else {
            &td.metrics
        };
        out.extend(ms.iter().map(|m| m.cell(&report)));
    }
    if let Some(f) = &sweep.file.flutter {
        let method = match f.method {
            Method::Theodorsen => FlutterMethod::Theodorsen,
            Method::Eigen => FlutterMethod::Eigen,
            Method::Selberg => FlutterMethod::Selberg,
        };
        let r = flutter_analysis::analyze_with(s, method, &f.drop, f.divergence)?;
        let num = |v: Option<f64>| v.map_or(String::new(), cell);
        out.extend([
            num(r.flutter_speed_mps),
            num(r.flutter_frequency_rad_s),
            num(r.divergence_speed_mps),
            r.first_instability.clone().unwrap_or_default(),
            num(r.critical_speed_mps),
            num(r.phase_leading_deg),
            num(r.phase_trailing_deg),
        ]);
    }
    Ok(out)
}

/// Join shard tables of `sweep` into the whole table. Each table must have the sweep's
/// header; every (point, seed) of the sweep must appear exactly once, with the point's axis
/// values. Rows come out in point order.
pub fn merge(sweep: &LoadedSweep, shards: &[(PathBuf, Table)]) -> Result<Table, SweepError> {
    let header = sweep.header();
    let n_axes = sweep.axis_columns.len();
    let seeds = sweep.seeds();
    let mut rows: BTreeMap<(usize, usize), (Vec<String>, &Path)> = BTreeMap::new();
    for (path, t) in shards {
        let err = |message: String| SweepError::Merge {
            file: path.display().to_string(),
            message,
        };
        if t.header != header {
            let at = header
                .iter()
                .zip(&t.header)
                .position(|(a, b)| a != b)
                .unwrap_or(header.len().min(t.header.len()));
            return Err(err(format!(
                "the header differs from the sweep {}'s at column {} (expected `{}`, found `{}`): not a shard of this sweep",
                sweep.path.display(),
                at + 1,
                header.get(at).map_or("end of header", String::as_str),
                t.header.get(at).map_or("end of header", String::as_str),
            )));
        }
        for (line, r) in t.rows.iter().enumerate() {
            let line = line + 2;
            let point: usize = r[0]
                .parse()
                .map_err(|_| err(format!("line {line}: point `{}` is not an index", r[0])))?;
            let Some(p) = sweep.points.get(point) else {
                return Err(err(format!(
                    "line {line}: point {point} is beyond the sweep's {} points",
                    sweep.points.len()
                )));
            };
            if r[2..2 + n_axes] != p.cells[..] {
                return Err(err(format!(
                    "line {line}: point {point} has axis values {:?}, the sweep's are {:?}",
                    &r[2..2 + n_axes],
                    p.cells
                )));
            }
            let seed_k = match seeds
                .iter()
                .position(|s| s.is_none_or(|s| s.to_string() == r[1]))
            {
                Some(k) => k,
                None => {
                    return Err(err(format!(
                        "line {line}: seed {} is not among the sweep's seeds",
                        r[1]
                    )));
                }
            };
            if let Some((_, other)) = rows.get(&(point, seed_k)) {
                return Err(err(format!(
                    "line {line}: point {point} seed {} is also in {}: shards overlap",
                    r[1],
                    other.display()
                )));
            }
            rows.insert((point, seed_k), (r.clone(), path.as_path()));
        }
    }
    let missing: BTreeSet<usize> = (0..sweep.points.len())
        .filter(|p| (0..seeds.len()).any(|k| !rows.contains_key(&(*p, k))))
        .collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().take(12).map(|p| p.to_string()).collect();
        return Err(SweepError::Merge {
            file: sweep.path.display().to_string(),
            message: format!(
                "the shards do not cover the sweep: {} of {} points missing ({}{}); is a shard missing?",
                missing.len(),
                sweep.points.len(),
                list.join(", "),
                if missing.len() > 12 { ", ..." } else { "" }
            ),
        });
    }
    Ok(Table {
        header,
        rows: rows.into_values().map(|(r, _)| r).collect(),
    })
}

/// Where the whole sweep's table and plots go: `<dir>/<name>.csv`; a shard's table is
/// `<dir>/<name>.shard-<K>-of-<N>.csv`.
pub fn table_path(dir: &Path, sweep: &LoadedSweep, shard: Option<Shard>) -> PathBuf {
    match shard {
        None => dir.join(format!("{}.csv", sweep.file.name)),
        Some(s) => dir.join(format!("{}.shard-{}-of-{}.csv", sweep.file.name, s.k, s.n)),
    }
}

/// Draw the sweep's plots (or the default ones) of the whole table into `dir`; returns the
/// files written.
pub fn write_plots(sweep: &LoadedSweep, table: &Table, dir: &Path) -> crate::Result<Vec<PathBuf>> {
    let specs = if sweep.file.plots.is_empty() {
        plot::default_plots(table, &sweep.axis_columns, &sweep.output_columns())
    } else {
        sweep.file.plots.clone()
    };
    let title = if sweep.file.description.is_empty() {
        sweep.file.name.clone()
    } else {
        sweep.file.description.clone()
    };
    let mut files = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        let default = if k == 0 {
            format!("{}.svg", sweep.file.name)
        } else {
            format!("{}_{k}.svg", sweep.file.name)
        };
        let path = dir.join(spec.file_name(&default));
        plot::draw(table, spec, &title, &path)?;
        files.push(path);
    }
    Ok(files)
}

/// What a finished sweep's rows say: converged, not converged (data, flagged), failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepOutcome {
    /// Rows with status `ok`.
    pub ok: usize,
    /// Rows whose delay-phase iteration did not converge (data, flagged).
    pub not_converged: usize,
    /// Rows whose computation failed.
    pub failed: usize,
}

impl SweepOutcome {
    /// Count the rows of a table by `status`.
    pub fn of(t: &Table) -> Self {
        let st = t
            .column("status")
            .expect("a sweep table has a status column");
        let mut o = SweepOutcome {
            ok: 0,
            not_converged: 0,
            failed: 0,
        };
        for r in &t.rows {
            if r[st] == "ok" {
                o.ok += 1;
            } else if r[st].starts_with(NOT_CONVERGED) {
                o.not_converged += 1;
            } else {
                o.failed += 1;
            }
        }
        o
    }

    /// Whether `flutterlab sweep` exits non-zero: a failed row, no converged row (of a
    /// non-empty table), or, under `strict`, any row not `ok`.
    pub fn is_failure(&self, strict: bool) -> bool {
        let rows = self.ok + self.not_converged + self.failed;
        self.failed > 0 || (rows > 0 && self.ok == 0) || (strict && self.not_converged > 0)
    }
}

/// Check that `dir` can hold the sweep's outputs before any point runs: create it and a
/// probe file; the error names the path.
pub fn check_output_dir(dir: &Path) -> crate::Result<()> {
    std::fs::create_dir_all(dir).map_err(io_error("cannot create the output folder", dir))?;
    let probe = dir.join(".flutterlab-write-check");
    std::fs::write(&probe, b"").map_err(io_error("cannot write into the output folder", dir))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The partial table of a sweep's table: `<table>.partial`.
pub fn partial_path(table: &Path) -> PathBuf {
    let mut p = table.as_os_str().to_owned();
    p.push(".partial");
    PathBuf::from(p)
}

/// `flutterlab sweep`: check the output folder, run (resuming from `<table>.partial`),
/// write the table (and the plots of a whole sweep), report on stderr. Returns the rows'
/// outcome; Ctrl-C returns an [`Interrupted`] error after saying what was kept.
pub fn cli_sweep(
    path: &Path,
    out: &Path,
    opts: &SweepOptions,
    plots: bool,
) -> crate::Result<SweepOutcome> {
    let sweep = LoadedSweep::load(path)?;
    check_output_dir(out)?;
    let csv = table_path(out, &sweep, opts.shard);
    let partial = partial_path(&csv);
    let mut opts = opts.clone();
    opts.partial = Some(partial.clone());
    let resumed = read_partial(&partial, &sweep.header()).len();
    if resumed > 0 {
        eprintln!(
            "{}: resuming: {resumed} rows already in {}",
            sweep.file.name,
            partial.display()
        );
    }
    let t0 = std::time::Instant::now();
    let table = run_sweep(&sweep, &opts)?;
    let wall = t0.elapsed().as_secs_f64();
    table.write_csv(&csv)?;
    let _ = std::fs::remove_file(&partial);
    let outcome = SweepOutcome::of(&table);
    eprintln!(
        "{}: {} rows in {wall:.2} s ({:.2} rows/s on {} threads); wrote {}",
        sweep.file.name,
        table.rows.len(),
        (table.rows.len() - resumed) as f64 / wall.max(1e-9),
        opts.threads.unwrap_or_else(rayon::current_num_threads),
        csv.display()
    );
    if plots && opts.shard.is_none() {
        for f in write_plots(&sweep, &table, out)? {
            eprintln!("wrote {}", f.display());
        }
    }
    if outcome.not_converged > 0 {
        eprintln!(
            "{} rows did not converge (status `{NOT_CONVERGED}`: data, flagged in the table and the plots)",
            outcome.not_converged
        );
    }
    if outcome.failed > 0 {
        eprintln!("{} rows failed (see their `status`)", outcome.failed);
    }
    if outcome.ok == 0 && !table.rows.is_empty() {
        eprintln!("no row converged");
    }
    Ok(outcome)
}

/// Rows whose `status` is not `ok`.
pub fn failed_rows(t: &Table) -> usize {
    let st = t
        .column("status")
        .expect("a sweep table has a status column");
    t.rows.iter().filter(|r| r[st] != "ok").count()
}

/// `flutterlab sweep-merge`: join shard tables into `out` (default: `<dir of the first
/// shard>/<name>.csv`) and draw the plots beside it.
pub fn cli_merge(
    sweep_path: &Path,
    shards: &[PathBuf],
    out: Option<PathBuf>,
    plots: bool,
) -> crate::Result<()> {
    let sweep = LoadedSweep::load(sweep_path)?;
    if shards.is_empty() {
        bail!("sweep-merge: no shard tables given");
    }
    let tables = shards
        .iter()
        .map(|p| Table::read_csv(p).map(|t| (p.clone(), t)))
        .collect::<Result<Vec<_>, _>>()?;
    let table = merge(&sweep, &tables)?;
    let out = out
        .unwrap_or_else(|| table_path(shards[0].parent().unwrap_or(Path::new(".")), &sweep, None));
    table.write_csv(&out)?;
    eprintln!(
        "{}: merged {} shards, {} rows; wrote {}",
        sweep.file.name,
        shards.len(),
        table.rows.len(),
        out.display()
    );
    if plots {
        for f in write_plots(&sweep, &table, out.parent().unwrap_or(Path::new(".")))? {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_the_points() {
        assert_eq!(Shard::parse("1/4").unwrap(), Shard { k: 1, n: 4 });
        for bad in ["4/4", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        // Every index is in exactly one shard.
        for i in 0..20 {
            let n = (0..3).filter(|k| Shard { k: *k, n: 3 }.contains(i)).count();
            assert_eq!(n, 1);
        }
    }

    #[test]
    fn ranges_are_written_as_short_decimals_and_grids_vary_the_last_axis_fastest() {
        let a = Axis::Range {
            path: "x".into(),
            from: 0.0,
            to: 0.3,
            n: 4,
            template: Some("W({})".into()),
            also: vec!["y".into()],
            name: None,
        };
        let v = a.expand();
        assert_eq!(v[3].0, "0.3");
        assert_eq!(v[1].1, vec!["x=W(0.1)".to_string(), "y=W(0.1)".to_string()]);
        assert_eq!(format_number(-1234.5678901234567), "-1234.56789012");
        let b = Axis::Values {
            path: "z".into(),
            values: vec!["1".into(), "2".into(), "3".into()],
            also: Vec::new(),
            name: Some("zed".into()),
        };
        let pts = grid_points(&[a.expand(), b.expand()]);
        assert_eq!(pts.len(), 12);
        assert_eq!(pts[1].cells, vec!["0.0".to_string(), "2".to_string()]);
        assert_eq!(pts[3].cells, vec!["0.1".to_string(), "1".to_string()]);
        assert_eq!(pts[11].set.last().unwrap(), "z=3");
        assert_eq!(b.column(), "zed");
    }
}
