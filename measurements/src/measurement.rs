//! A measured run in memory ([`Measurement`]) and the repairs made while reading it.
//!
//! All readers (rig CSV, MCAP recording, in-memory frames) produce the same raw table of
//! optional values with the line each row came from; [`assemble`] then rebuilds missing
//! times, detects rows lost entirely (jumps in `t_s`), fills short gaps linearly, refuses
//! long ones and reports every filled gap.

use std::fmt;
use std::path::{Path, PathBuf};

use recorder::{Frame, RIG_CSV_COLUMNS, step_time_s};

use crate::error::{MeasurementError, Result};

/// Number of columns of the rig table (`t_s` + 13 signals).
pub const N_COLUMNS: usize = RIG_CSV_COLUMNS.len();

/// Options of the readers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadOptions {
    /// Longest run of missing samples in one column that is filled by linear interpolation
    /// (held at the nearest value at the start or end of the record); longer runs are
    /// refused. Samples, default 10 (50 ms at 200 Hz).
    pub max_gap_samples: usize,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            max_gap_samples: 10,
        }
    }
}

/// One filled run of missing samples in one column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Gap {
    /// Column name as in the rig table (`L1_mm`, `t_s`, ...).
    pub column: String,
    /// 1-based line (frame number for in-memory frames) of the first missing sample; for
    /// rows lost entirely, the line of the row after the jump in `t_s`.
    pub first_line: usize,
    /// Number of samples filled.
    pub n_samples: usize,
}

/// What the reader repaired.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Repairs {
    /// Every filled gap, in column order, then line order.
    pub gaps: Vec<Gap>,
    /// Rows lost entirely (jumps of `t_s` by more than one sample period); each is part of a
    /// gap in every column.
    pub rows_dropped: usize,
    /// Other remarks (e.g. a recording that was cut off).
    pub notes: Vec<String>,
}

impl Repairs {
    /// Total number of samples filled, over all columns.
    pub fn filled_samples(&self) -> usize {
        self.gaps.iter().map(|g| g.n_samples).sum()
    }

    /// Nothing was repaired and nothing noted.
    pub fn is_empty(&self) -> bool {
        self.gaps.is_empty() && self.rows_dropped == 0 && self.notes.is_empty()
    }
}

impl fmt::Display for Repairs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("no repairs");
        }
        write!(
            f,
            "filled {} sample(s) in {} gap(s) ({} row(s) lost entirely)",
            self.filled_samples(),
            self.gaps.len(),
            self.rows_dropped
        )?;
        for g in &self.gaps {
            write!(
                f,
                "\n  {} from line {}: {} sample{}",
                g.column,
                g.first_line,
                g.n_samples,
                if g.n_samples == 1 { "" } else { "s" }
            )?;
        }
        for n in &self.notes {
            write!(f, "\n  note: {n}")?;
        }
        Ok(())
    }
}

/// A measured (or simulated) run: the rig table's channels, uniformly sampled, no gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The file it was read from (`<frames>` for in-memory frames).
    pub source: PathBuf,
    /// Time of each sample, s.
    pub t_s: Vec<f64>,
    /// Lasers L1..L4, mm, positive down.
    pub lasers_mm: [Vec<f64>; 4],
    /// Measured (encoder) flap angles, degrees, order l1..l4, t1..t4.
    pub flaps_deg: [Vec<f64>; 8],
    /// Pitot wind speed, m/s.
    pub wind_mps: Vec<f64>,
    /// What was repaired while reading.
    pub repairs: Repairs,
}

impl Measurement {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// No samples (never the case for a measurement returned by a reader).
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Mean sample period over the record, s (`(t_last − t_first)/(n − 1)`; 0 for fewer
    /// than two samples).
    pub fn sample_period_s(&self) -> f64 {
        let n = self.t_s.len();
        if n < 2 {
            0.0
        } else {
            (self.t_s[n - 1] - self.t_s[0]) / (n - 1) as f64
        }
    }

    /// Duration `t_last − t_first`, s.
    pub fn duration_s(&self) -> f64 {
        match (self.t_s.first(), self.t_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The measurement of simulated frames recorded every frame at `step × step_ns`: the
    /// quantized lasers, the encoder angles in degrees and the pitot wind, exactly the
    /// channels of the rig table. Frames missing from a regular sequence are gaps, repaired
    /// with the default [`ReadOptions`]; "lines" in messages are 1-based frame indices.
    pub fn from_frames(frames: &[Frame], step_ns: u64) -> Result<Measurement> {
        Self::from_frames_named(
            frames,
            step_ns,
            Path::new("<frames>"),
            &ReadOptions::default(),
        )
    }

    /// [`Measurement::from_frames`] with a name for messages and explicit options.
    pub fn from_frames_named(
        frames: &[Frame],
        step_ns: u64,
        name: &Path,
        opts: &ReadOptions,
    ) -> Result<Measurement> {
        if frames.is_empty() {
            return Err(MeasurementError::data(name, None, None, "no frames"));
        }
        if step_ns == 0 {
            return Err(MeasurementError::data(name, None, None, "step_ns is 0"));
        }
        let mut raw = RawTable::default();
        for (i, f) in frames.iter().enumerate() {
            let row = recorder::RigRow::from_frame(f, step_ns);
            let v = [
                step_time_s(f.step, step_ns),
                row.L1_mm,
                row.L2_mm,
                row.L3_mm,
                row.L4_mm,
                row.flap_l1_deg,
                row.flap_l2_deg,
                row.flap_l3_deg,
                row.flap_l4_deg,
                row.flap_t1_deg,
                row.flap_t2_deg,
                row.flap_t3_deg,
                row.flap_t4_deg,
                row.wind_mps,
            ];
            raw.push(i + 1, v.map(|x| x.is_finite().then_some(x)));
        }
        assemble(name, raw, opts)
    }
}

/// Rows of optional values with the line each came from (the readers' common output).
#[derive(Debug, Clone, Default)]
pub(crate) struct RawTable {
    /// 1-based line of each row.
    pub lines: Vec<usize>,
    /// Values by column (`RIG_CSV_COLUMNS` order); `None`: missing.
    pub cols: [Vec<Option<f64>>; N_COLUMNS],
}

impl RawTable {
    pub fn push(&mut self, line: usize, values: [Option<f64>; N_COLUMNS]) {
        self.lines.push(line);
        for (c, v) in self.cols.iter_mut().zip(values) {
            c.push(v);
        }
    }

    pub fn len(&self) -> usize {
        self.lines.len()
    }
}

/// Relative tolerance on "a whole number of sample periods".
const PERIOD_TOLERANCE: f64 = 0.25;

/// Rebuilds missing times, inserts rows lost entirely, fills short gaps and refuses long
/// ones (see the module documentation).
pub(crate) fn assemble(path: &Path, raw: RawTable, opts: &ReadOptions) -> Result<Measurement> {
    let n = raw.len();
    if n < 2 {
        return Err(MeasurementError::data(
            path,
            raw.lines.first().copied(),
            None,
            format!("{n} data row(s): at least 2 are needed"),
        ));
    }
    let mut repairs = Repairs::default();
    let lines = &raw.lines;
    let t_col = RIG_CSV_COLUMNS[0];
    let (valid, dt) = sample_period(path, &raw)?;
    let (t, t_gaps) = rebuild_times(path, &raw, &valid, dt)?;
    let rows = restore_lost_rows(path, lines, &t, dt, opts.max_gap_samples)?;
    repairs.rows_dropped += rows.dropped;
    for &(s, m) in &t_gaps {
        repairs.gaps.push(Gap {
            column: t_col.to_string(),
            first_line: lines[s],
            n_samples: m,
        });
    }

    // 4. Fill each value column.
    let RestoredRows {
        t: out_t,
        line: out_line,
        src,
        ..
    } = rows;
    let mut filled: Vec<Vec<f64>> = Vec::with_capacity(N_COLUMNS - 1);
    for (c, name) in RIG_CSV_COLUMNS.iter().enumerate().skip(1) {
        let vals: Vec<Option<f64>> = src.iter().map(|s| s.and_then(|i| raw.cols[c][i])).collect();
        let (v, gaps) = fill_column(path, name, &vals, &out_t, &out_line, opts.max_gap_samples)?;
        repairs.gaps.extend(gaps);
        filled.push(v);
    }
    let mut it = filled.into_iter();
    let mut take = || it.next().unwrap_or_default();
    let lasers_mm = [take(), take(), take(), take()];
    let flaps_deg = [
        take(),
        take(),
        take(),
        take(),
        take(),
        take(),
        take(),
        take(),
    ];
    let wind_mps = take();
    Ok(Measurement {
        source: path.to_path_buf(),
        t_s: out_t,
        lasers_mm,
        flaps_deg,
        wind_mps,
        repairs,
    })
}

/// Step 1 of [`assemble`]: the rows with a valid time (they must increase) and the sample
/// period, s, the median step between them.
fn sample_period(path: &Path, raw: &RawTable) -> Result<(Vec<usize>, f64)> {
    let n = raw.len();
    let lines = &raw.lines;
    let t_col = RIG_CSV_COLUMNS[0];
    let err =
        |line: Option<usize>, msg: String| MeasurementError::data(path, line, Some(t_col), msg);
    let valid: Vec<usize> = (0..n).filter(|&i| raw.cols[0][i].is_some()).collect();
    if valid.len() < 2 {
        // Located at the only valid time, else at the first row.
        return Err(err(
            Some(valid.first().map_or(lines[0], |&i| lines[i])),
            format!(
                "{} valid time(s) in the whole column: at least 2 are needed",
                valid.len()
            ),
        ));
    }
    let t_of = |i: usize| raw.cols[0][i].unwrap_or(f64::NAN);
    let mut steps = Vec::with_capacity(valid.len() - 1);
    for w in valid.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t_of(b) <= t_of(a) {
            return Err(err(
                Some(lines[b]),
                format!(
                    "time does not increase: {} s after {} s on line {}",
                    t_of(b),
                    t_of(a),
                    lines[a]
                ),
            ));
        }
        steps.push((t_of(b) - t_of(a)) / (b - a) as f64);
    }
    let dt = analysis::sysid::median(steps).unwrap_or(f64::NAN);
    if !(dt.is_finite() && dt > 0.0) {
        // Times too far apart to subtract (e.g. ±1e308): located at the first valid time.
        return Err(err(
            Some(lines[valid[0]]),
            format!("bad sample period {dt} s (median step between valid times)"),
        ));
    }
    Ok((valid, dt))
}

/// A run of rows: (first row, rows).
type RowRun = (usize, usize);

/// Step 2 of [`assemble`]: every row's time, s, the missing ones rebuilt from the
/// neighbours, and the runs rebuilt (first row, rows).
fn rebuild_times(
    path: &Path,
    raw: &RawTable,
    valid: &[usize],
    dt: f64,
) -> Result<(Vec<f64>, Vec<RowRun>)> {
    let n = raw.len();
    let lines = &raw.lines;
    let t_col = RIG_CSV_COLUMNS[0];
    let mut t: Vec<f64> = (0..n).map(|i| raw.cols[0][i].unwrap_or(f64::NAN)).collect();
    let mut t_gaps = Vec::new();
    let (first, last) = (valid[0], valid[valid.len() - 1]);
    for i in 0..first {
        t[i] = t[first] - (first - i) as f64 * dt;
    }
    if first > 0 {
        t_gaps.push((0, first));
    }
    for w in valid.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a < 2 {
            continue;
        }
        let m = b - a - 1;
        let ratio = (t[b] - t[a]) / dt;
        if (ratio - (m + 1) as f64).abs() > PERIOD_TOLERANCE {
            return Err(MeasurementError::data(
                path,
                Some(lines[a + 1]),
                Some(t_col),
                format!(
                    "time missing on {m} row(s) between line {} ({} s) and line {} ({} s), \
                     which span {ratio:.2} sample periods of {dt} s: cannot rebuild the time",
                    lines[a], t[a], lines[b], t[b]
                ),
            ));
        }
        for i in a + 1..b {
            t[i] = t[a] + (t[b] - t[a]) * (i - a) as f64 / (m + 1) as f64;
        }
        t_gaps.push((a + 1, m));
    }
    for i in last + 1..n {
        t[i] = t[last] + (i - last) as f64 * dt;
    }
    if last + 1 < n {
        t_gaps.push((last + 1, n - last - 1));
    }
    Ok((t, t_gaps))
}

/// The rows of a table on a regular time grid (step 3 of [`assemble`]).
struct RestoredRows {
    /// Time of each row, s.
    t: Vec<f64>,
    /// The file line of each row (a lost row: the line after it).
    line: Vec<usize>,
    /// The raw row of each row, `None` for a lost row.
    src: Vec<Option<usize>>,
    /// Rows lost entirely.
    dropped: usize,
}

/// Step 3 of [`assemble`]: a jump of k periods has k − 1 rows lost entirely; put them back
/// (times interpolated, values missing), refusing gaps longer than `max_gap` samples.
fn restore_lost_rows(
    path: &Path,
    lines: &[usize],
    t: &[f64],
    dt: f64,
    max_gap: usize,
) -> Result<RestoredRows> {
    let n = t.len();
    let t_col = RIG_CSV_COLUMNS[0];
    let mut out_t = Vec::with_capacity(n);
    let mut out_line = Vec::with_capacity(n);
    let mut src = Vec::with_capacity(n); // index into raw, or None for a lost row
    let mut dropped = 0;
    for i in 0..n {
        if i > 0 {
            let k = ((t[i] - t[i - 1]) / dt).round();
            if k >= 2.0 {
                let lost = k - 1.0;
                if lost > max_gap as f64 {
                    return Err(MeasurementError::data(
                        path,
                        Some(lines[i]),
                        Some(t_col),
                        format!(
                            "gap of {lost} samples (> max {}): time jumps from {} s (line {}) \
                             to {} s at a sample period of {dt} s",
                            max_gap,
                            t[i - 1],
                            lines[i - 1],
                            t[i]
                        ),
                    ));
                }
                let k = k as usize;
                for s in 1..k {
                    out_t.push(t[i - 1] + (t[i] - t[i - 1]) * s as f64 / k as f64);
                    out_line.push(lines[i]);
                    src.push(None);
                }
                dropped += k - 1;
            }
        }
        out_t.push(t[i]);
        out_line.push(lines[i]);
        src.push(Some(i));
    }
    Ok(RestoredRows {
        t: out_t,
        line: out_line,
        src,
        dropped,
    })
}

/// Fills the runs of `None` of one column: linearly inside, held at the ends; refuses runs
/// longer than `max_gap`.
fn fill_column(
    path: &Path,
    name: &str,
    vals: &[Option<f64>],
    t: &[f64],
    lines: &[usize],
    max_gap: usize,
) -> Result<(Vec<f64>, Vec<Gap>)> {
    let n = vals.len();
    let mut out: Vec<f64> = vals.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
    let mut gaps = Vec::new();
    let mut i = 0;
    while i < n {
        if vals[i].is_some() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && vals[i].is_none() {
            i += 1;
        }
        let len = i - start;
        let where_ = if start == 0 && i == n {
            return Err(MeasurementError::data(
                path,
                lines.first().copied(),
                Some(name),
                "no valid value in the whole column",
            ));
        } else if start == 0 {
            " at the start of the record"
        } else if i == n {
            " at the end of the record"
        } else {
            ""
        };
        if len > max_gap {
            return Err(MeasurementError::data(
                path,
                Some(lines[start]),
                Some(name),
                format!("gap of {len} samples{where_} (> max {max_gap})"),
            ));
        }
        if start == 0 {
            let v = out[i];
            out[..i].iter_mut().for_each(|x| *x = v);
        } else if i == n {
            let v = out[start - 1];
            out[start..].iter_mut().for_each(|x| *x = v);
        } else {
            let (a, b) = (start - 1, i);
            let (ta, tb, va, vb) = (t[a], t[b], out[a], out[b]);
            for k in start..i {
                out[k] = va + (vb - va) * (t[k] - ta) / (tb - ta);
            }
        }
        gaps.push(Gap {
            column: name.to_string(),
            first_line: lines[start],
            n_samples: len,
        });
    }
    Ok((out, gaps))
}
