//! `flutterlab regress`: a regression suite in the OpenFAST style.
//!
//! A fixed set of bundled scenarios ([`CASES`]) runs for a few seconds each; every run's
//! frames are decimated to a table of channels (`regression/<name>.csv`, one header row,
//! numbers in Rust's shortest round-trip form) and compared channel by channel with the stored
//! baseline. The error of a channel is its largest deviation normalized by the baseline
//! channel's range, max|new − base| / (max base − min base); a channel that is constant in the
//! baseline is normalized by its largest magnitude instead. The normalization is never below
//! [`RANGE_FLOOR`] (in the channel's own unit): a channel whose whole range is smaller is zero
//! up to round-off, e.g. the roll of a symmetric release (about 1e-19 rad, driven by the 1-ulp
//! asymmetry of the section centres), and its range is no scale to compare with. A channel
//! passes when that error is at most the tolerance (default 1e-6). `--rebaseline` rewrites the
//! baselines deliberately and says, per scenario, what changed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use recorder::{FLAP_NAMES, Frame};
use scenarios::Override;
use scenarios::schema::Scenario;
use thiserror::Error;

use crate::error::chain_text;
use crate::simulate::simulate;

/// Default tolerance on the range-normalized error of a channel.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// One scenario of the suite.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// Name of the case and of its baseline `<name>.csv`.
    pub name: &'static str,
    /// What it covers.
    pub covers: &'static str,
    /// Scenario file, relative to the repository root.
    pub scenario: &'static str,
    /// Overrides (`--set` syntax) applied on load.
    pub set: &'static [&'static str],
}

/// Smallest normalization of a channel, in its own unit (m, rad, mm, A, m/s …).
pub const RANGE_FLOOR: f64 = 1e-9;

/// Simulated time of every case, s.
pub const DURATION_S: f64 = 3.0;

/// Keep every n-th recorded frame (200 Hz → 50 Hz).
pub const DECIMATION: usize = 4;

/// The suite.
pub const CASES: [Case; 6] = [
    Case {
        name: "ch10_flat_plate",
        covers: "Table 10.2 deck, flat-plate RFA, flaps fixed, 25 mm upwind release at 10 m/s",
        scenario: "scenarios/smartbridge_ch10.ron",
        set: &[],
    },
    Case {
        name: "table14_2_both",
        covers: "Table 14.2 triggered pitch control of both flaps, Table 14.1 deck, DC motors",
        scenario: "scenarios/table14_2_both.ron",
        set: &[],
    },
    Case {
        name: "ch10_leading_full_actuators",
        covers: "ch. 10 case II: leading-edge law, full DC-motor actuators, flap inertia, eccentricity",
        scenario: "scenarios/ch10_case2_leading.ron",
        set: &[],
    },
    Case {
        name: "turbulence_seeded",
        covers: "von Karman turbulence with a fixed seed on the ch. 10 deck",
        scenario: "scenarios/smartbridge_ch10.ron",
        set: &["wind.turbulence=Some((seed: 7))", "run.seed=3"],
    },
    Case {
        name: "decentralized_heave",
        covers: "decentralized local-heave law (Eq 13.2) with roll, DC motors",
        scenario: "scenarios/decentralized.ron",
        set: &[],
    },
    Case {
        name: "effects_wake_dragwire",
        covers: "effects: wake shadowing and drag-wire stiffness with both flaps controlled",
        scenario: "scenarios/ch10_case4_both.ron",
        set: &[
            "effects=[WakeShadowing(strength: 0.4, reference_deg: 10.0), DragWireStiffness(k_n_per_m: 300.0)]",
        ],
    },
];

/// What went wrong in the suite (not a failed comparison: that is a [`CaseResult`]).
#[derive(Debug, Error)]
pub enum RegressError {
    /// `--only` names a case the suite does not have.
    #[error("no case named `{name}` (cases: {known})")]
    UnknownCase {
        /// The name asked for.
        name: String,
        /// The suite's case names, comma-separated.
        known: String,
    },
    /// A case's scenario does not read, parse or validate.
    #[error("{case}: scenario {path}: {message}")]
    Scenario {
        /// The case.
        case: String,
        /// Its scenario file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A case's run could not be made or did not complete.
    #[error("{case}: simulation: {message}")]
    Simulation {
        /// The case.
        case: String,
        /// What went wrong.
        message: String,
    },
    /// A case has no stored baseline to compare with.
    #[error(
        "{path}: no baseline; run `flutterlab regress --rebaseline --only {case}` to create it"
    )]
    MissingBaseline {
        /// The case.
        case: String,
        /// Where its baseline should be.
        path: PathBuf,
    },
    /// A baseline file does not parse.
    #[error("{path}:{line}: {message}")]
    Baseline {
        /// The baseline file.
        path: PathBuf,
        /// The line, from 1.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A baseline file cannot be read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}

/// A table of channels: names and one row of values per kept frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Channels {
    /// Channel names with their units (`t_s`, `h_m`, `L1_mm`, …), the CSV header.
    pub names: Vec<String>,
    /// One row per kept frame, one value per channel, in `names` order.
    pub rows: Vec<Vec<f64>>,
}

impl Channels {
    /// The decimated channels of a run.
    pub fn from_frames(frames: &[Frame], step_ns: u64) -> Self {
        let mut names: Vec<String> = [
            "t_s",
            "h_m",
            "alpha_rad",
            "beta_rad",
            "h_dot_m_s",
            "alpha_dot_rad_s",
            "beta_dot_rad_s",
            "L1_mm",
            "L2_mm",
            "L3_mm",
            "L4_mm",
        ]
        .map(String::from)
        .to_vec();
        names.extend(FLAP_NAMES.iter().map(|f| format!("flap_{f}_rad")));
        names.extend(FLAP_NAMES.iter().map(|f| format!("setpoint_{f}_rad")));
        names.extend(FLAP_NAMES.iter().map(|f| format!("current_{f}_a")));
        names.push("wind_mps".into());
        let rows = frames
            .iter()
            .step_by(DECIMATION)
            .map(|f| {
                let d = &f.deck;
                let mut r = vec![
                    recorder::step_time_s(f.step, step_ns),
                    d.h_m,
                    d.alpha_rad,
                    d.beta_rad,
                    d.h_dot_m_s,
                    d.alpha_dot_rad_s,
                    d.beta_dot_rad_s,
                ];
                r.extend(f.lasers_mm);
                r.extend(f.flaps.iter().map(|s| s.angle_rad));
                r.extend(f.flaps.iter().map(|s| s.setpoint_rad));
                r.extend(f.flaps.iter().map(|s| s.current_a));
                r.push(f.wind.pitot_mps);
                r
            })
            .collect();
        Self { names, rows }
    }

    /// CSV text: the header, then one line per row.
    pub fn to_csv(&self) -> String {
        let mut s = self.names.join(",");
        s.push('\n');
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(|v| format!("{v:?}")).collect();
            s += &cells.join(",");
            s.push('\n');
        }
        s
    }

    /// Reads a baseline written by [`Self::to_csv`]; errors name the file and line.
    pub fn read_csv(path: &Path) -> Result<Self, RegressError> {
        let bad = |line: u64, message: String| RegressError::Baseline {
            path: path.to_path_buf(),
            line,
            message,
        };
        let mut r = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_path(path)
            .map_err(|e| bad(1, format!("cannot read: {e}")))?;
        let names: Vec<String> = r
            .headers()
            .map_err(|e| bad(1, format!("header: {e}")))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                bad(line, e.to_string())
            })?;
            let line = rec.position().map_or(0, |p| p.line());
            let row = rec
                .iter()
                .zip(&names)
                .map(|(c, n)| {
                    c.trim()
                        .parse::<f64>()
                        .map_err(|_| bad(line, format!("column {n}: `{c}` is not a number")))
                })
                .collect::<Result<Vec<f64>, _>>()?;
            rows.push(row);
        }
        Ok(Self { names, rows })
    }
}

/// One channel's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelResult {
    /// The channel's name.
    pub name: String,
    /// max|new − base| / normalization (module docs).
    pub error: f64,
    /// Whether `error` is at most the tolerance.
    pub pass: bool,
}

/// One case's comparison against its baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// The case's name.
    pub case: String,
    /// Per channel, in baseline order.
    pub channels: Vec<ChannelResult>,
    /// Structural mismatches (channels missing or added, row counts).
    pub problems: Vec<String>,
}

impl CaseResult {
    /// Whether the case passes: no structural mismatch and every channel within the
    /// tolerance.
    pub fn pass(&self) -> bool {
        self.problems.is_empty() && self.channels.iter().all(|c| c.pass)
    }

    /// The channel with the largest error.
    pub fn worst(&self) -> Option<&ChannelResult> {
        self.channels
            .iter()
            .max_by(|a, b| a.error.total_cmp(&b.error))
    }
}

/// Compares `new` with `base` channel by channel.
pub fn compare(case: &str, base: &Channels, new: &Channels, tolerance: f64) -> CaseResult {
    let mut problems = Vec::new();
    for n in &new.names {
        if !base.names.contains(n) {
            problems.push(format!("channel {n} is not in the baseline"));
        }
    }
    if base.rows.len() != new.rows.len() {
        problems.push(format!(
            "{} rows, the baseline has {}",
            new.rows.len(),
            base.rows.len()
        ));
    }
    let mut channels = Vec::new();
    for (i, name) in base.names.iter().enumerate() {
        let Some(j) = new.names.iter().position(|n| n == name) else {
            problems.push(format!("channel {name} of the baseline is missing"));
            continue;
        };
        let b: Vec<f64> = base.rows.iter().map(|r| r[i]).collect();
        let (lo, hi) = b
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let peak = b.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let norm = if hi > lo { hi - lo } else { peak }.max(RANGE_FLOOR);
        let mut dev = 0.0f64;
        for (rb, rn) in base.rows.iter().zip(&new.rows) {
            let d = (rn[j] - rb[i]).abs();
            // A NaN anywhere is a failure, not a silent max.
            dev = if d.is_nan() {
                f64::INFINITY
            } else {
                dev.max(d)
            };
        }
        let error = dev / norm;
        channels.push(ChannelResult {
            name: name.clone(),
            error,
            pass: error <= tolerance,
        });
    }
    CaseResult {
        case: case.to_string(),
        channels,
        problems,
    }
}

/// Options of a suite run.
#[derive(Debug, Clone)]
pub struct RegressOptions {
    /// Repository root (scenario paths are relative to it).
    pub root: PathBuf,
    /// Folder of the baselines.
    pub dir: PathBuf,
    /// Only the case of this name.
    pub only: Option<String>,
    /// Tolerance on the normalized error.
    pub tolerance: f64,
    /// Rewrite the baselines.
    pub rebaseline: bool,
}

impl Default for RegressOptions {
    fn default() -> Self {
        Self {
            root: PathBuf::from("."),
            dir: PathBuf::from("regression"),
            only: None,
            tolerance: DEFAULT_TOLERANCE,
            rebaseline: false,
        }
    }
}

/// What happened to one case.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Compared with its baseline.
    Compared(CaseResult),
    /// Rebaselined: `None` when there was no baseline before, else the comparison with the
    /// old one (what changed).
    Rebaselined(Option<CaseResult>),
}

/// The suite's result, in case order.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Each case's name and what happened to it.
    pub cases: Vec<(String, Outcome)>,
    /// The tolerance the channels were compared with (range-normalized, 1).
    pub tolerance: f64,
}

impl Report {
    /// Whether every compared case passed (rebaselining always passes).
    pub fn pass(&self) -> bool {
        self.cases.iter().all(|(_, o)| match o {
            Outcome::Compared(r) => r.pass(),
            Outcome::Rebaselined(_) => true,
        })
    }

    /// The table: per case, per channel, its normalized error and pass/fail; for a
    /// rebaseline, what changed.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for (name, o) in &self.cases {
            match o {
                Outcome::Compared(r) => {
                    let verdict = if r.pass() { "pass" } else { "FAIL" };
                    let _ = writeln!(s, "{name}: {verdict}");
                    let _ = writeln!(s, "  {:<20} {:>14}  result", "channel", "max norm. err");
                    for c in &r.channels {
                        let res = if c.pass { "pass" } else { "FAIL" };
                        let _ = writeln!(s, "  {:<20} {:>14.3e}  {res}", c.name, c.error);
                    }
                    for p in &r.problems {
                        let _ = writeln!(s, "  FAIL: {p}");
                    }
                }
                Outcome::Rebaselined(None) => {
                    let _ = writeln!(s, "{name}: new baseline written");
                }
                Outcome::Rebaselined(Some(r)) => {
                    let changed: Vec<&ChannelResult> =
                        r.channels.iter().filter(|c| c.error > 0.0).collect();
                    if changed.is_empty() && r.problems.is_empty() {
                        let _ = writeln!(s, "{name}: rebaselined, unchanged");
                        continue;
                    }
                    let over = r.channels.iter().filter(|c| !c.pass).count();
                    let worst = r.worst().map_or(String::new(), |w| {
                        format!(", largest change {} {:.3e}", w.name, w.error)
                    });
                    let _ = writeln!(
                        s,
                        "{name}: rebaselined, {} of {} channels changed, {over} beyond the tolerance{worst}",
                        changed.len(),
                        r.channels.len()
                    );
                    for p in &r.problems {
                        let _ = writeln!(s, "  {p}");
                    }
                }
            }
        }
        let n_fail = self
            .cases
            .iter()
            .filter(|(_, o)| matches!(o, Outcome::Compared(r) if !r.pass()))
            .count();
        let _ = writeln!(
            s,
            "{} cases, {n_fail} failed (tolerance {:e} of each baseline channel's range, at least {RANGE_FLOOR:e})",
            self.cases.len(),
            self.tolerance
        );
        s
    }
}

/// The scenario of a case, with the suite's duration.
pub fn case_scenario(case: &Case, root: &Path) -> Result<Scenario, RegressError> {
    let path = root.join(case.scenario);
    let err = |message: String| RegressError::Scenario {
        case: case.name.to_string(),
        path: path.clone(),
        message,
    };
    let mut ov = case
        .set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| err(e.to_string()))?;
    ov.push(
        Override::parse(&format!("run.duration_s={DURATION_S}")).map_err(|e| err(e.to_string()))?,
    );
    scenarios::load_validated(&path, &ov).map_err(|e| err(chain_text(&e)))
}

/// The channels of a case, simulated now.
pub fn run_case(case: &Case, root: &Path) -> Result<Channels, RegressError> {
    let s = case_scenario(case, root)?;
    let sim = simulate(&s).map_err(|e| RegressError::Simulation {
        case: case.name.to_string(),
        message: format!("{e:#}"),
    })?;
    if sim.stop != sim_core::StopReason::Completed {
        return Err(RegressError::Simulation {
            case: case.name.to_string(),
            message: format!("stopped early: {:?}", sim.stop),
        });
    }
    Ok(Channels::from_frames(&sim.frames, sim.step_ns))
}

/// Path of a case's baseline.
pub fn baseline_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.csv"))
}

/// Runs the suite (or one case): compares with the baselines, or rewrites them.
pub fn regress(opts: &RegressOptions) -> Result<Report, RegressError> {
    let cases: Vec<&Case> =
        match &opts.only {
            None => CASES.iter().collect(),
            Some(n) => vec![CASES.iter().find(|c| c.name == n).ok_or_else(|| {
                RegressError::UnknownCase {
                    name: n.clone(),
                    known: CASES.map(|c| c.name).join(", "),
                }
            })?],
        };
    let mut out = Vec::new();
    for case in cases {
        let path = baseline_path(&opts.dir, case.name);
        let new = run_case(case, &opts.root)?;
        let old = if path.exists() {
            Some(Channels::read_csv(&path)?)
        } else if opts.rebaseline {
            None
        } else {
            return Err(RegressError::MissingBaseline {
                case: case.name.to_string(),
                path,
            });
        };
        let cmp = old.map(|b| compare(case.name, &b, &new, opts.tolerance));
        let outcome = if opts.rebaseline {
            std::fs::create_dir_all(&opts.dir).map_err(|source| RegressError::Io {
                path: opts.dir.clone(),
                source,
            })?;
            std::fs::write(&path, new.to_csv()).map_err(|source| RegressError::Io {
                path: path.clone(),
                source,
            })?;
            Outcome::Rebaselined(cmp)
        } else {
            Outcome::Compared(cmp.expect("a baseline was read"))
        };
        out.push((case.name.to_string(), outcome));
    }
    Ok(Report {
        cases: out,
        tolerance: opts.tolerance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(names: &[&str], rows: Vec<Vec<f64>>) -> Channels {
        Channels {
            names: names.iter().map(|s| s.to_string()).collect(),
            rows,
        }
    }

    /// Range normalization: a deviation of 1e-3 on a channel spanning 2 → 5e-4; a constant
    /// channel by its magnitude; a round-off channel (range 1e-19) by the floor; NaN fails.
    #[test]
    fn errors_are_normalized_by_the_baseline_range() {
        let base = table(&["a", "c"], vec![vec![-1.0, 4.0], vec![1.0, 4.0]]);
        let new = table(&["a", "c"], vec![vec![-1.0, 4.0], vec![1.001, 4.004]]);
        let r = compare("x", &base, &new, 1e-3);
        assert!((r.channels[0].error - 5e-4).abs() < 1e-12);
        assert!(r.channels[0].pass);
        assert!((r.channels[1].error - 1e-3).abs() < 1e-12);
        let tiny = table(&["b"], vec![vec![1e-19], vec![-1e-19]]);
        let moved = table(&["b"], vec![vec![2e-19], vec![-1e-19]]);
        let r = compare("x", &tiny, &moved, 1e-6);
        assert!((r.channels[0].error - 1e-10).abs() < 1e-22 && r.pass());
        let grown = table(&["b"], vec![vec![1e-14], vec![-1e-19]]);
        assert!(!compare("x", &tiny, &grown, 1e-6).pass());
        let nan = table(&["a", "c"], vec![vec![f64::NAN, 4.0], vec![1.0, 4.0]]);
        let r = compare("x", &base, &nan, 1e-3);
        assert!(!r.channels[0].pass);
        let short = table(&["a"], vec![vec![-1.0]]);
        let r = compare("x", &base, &short, 1e-3);
        assert_eq!(r.problems.len(), 2, "{:?}", r.problems);
        assert!(!r.pass());
    }

    /// CSV round trip is exact (shortest round-trip formatting).
    #[test]
    fn csv_round_trips_exactly() {
        let t = table(
            &["a", "b"],
            vec![vec![0.1, -1e-300], vec![1.0 / 3.0, 12345.678]],
        );
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        std::fs::write(&p, t.to_csv()).unwrap();
        assert_eq!(Channels::read_csv(&p).unwrap(), t);
        std::fs::write(&p, "a,b\n1,2\n3,x\n").unwrap();
        let e = Channels::read_csv(&p).unwrap_err().to_string();
        assert!(e.ends_with(":3: column b: `x` is not a number"), "{e}");
    }
}
