//! The rig's CSV table: columns exactly [`recorder::RIG_CSV_COLUMNS`]
//! (`t_s, L1_mm..L4_mm, flap_l1_deg..flap_l4_deg, flap_t1_deg..flap_t4_deg, wind_mps`).
//!
//! Reading is tolerant of what the rig's UART loses: a missing value (empty, `NaN`, `inf`,
//! any non-numeric text such as `#ERR`) is a dropped sample of that column; a row whose
//! `t_s` is missing gets its time from its neighbours; rows lost entirely show as jumps of
//! `t_s`. Short gaps are filled, long ones refused (see [`crate::measurement`]). A last
//! row cut off (too few fields: the logger stopped mid-line) is dropped with a note. A
//! wrong header, any other row with too few or too many fields, decreasing time or an
//! empty file are errors naming the file, the line and the column.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::Path;

use recorder::RIG_CSV_COLUMNS;

use crate::error::{MeasurementError, Result};
use crate::measurement::{Measurement, N_COLUMNS, RawTable, ReadOptions, assemble};

/// Parses one field: a finite number, else missing.
fn parse_field(bytes: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(bytes).ok()?.trim();
    let v: f64 = s.parse().ok()?;
    v.is_finite().then_some(v)
}

/// Reads a rig table from a file.
pub fn read_rig_csv(path: &Path, opts: &ReadOptions) -> Result<Measurement> {
    let file = File::open(path).map_err(|source| MeasurementError::Io {
        path: path.to_path_buf(),
        what: "cannot open",
        source,
    })?;
    read_rig_csv_from(file, path, opts)
}

/// Reads a rig table from any reader; `name` labels it in messages.
pub fn read_rig_csv_from<R: Read>(r: R, name: &Path, opts: &ReadOptions) -> Result<Measurement> {
    let err = |line: Option<usize>, col: Option<&str>, msg: String| {
        MeasurementError::data(name, line, col, msg)
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(r);
    let mut rec = csv::ByteRecord::new();
    let io = |e: csv::Error| {
        let line = e.position().map(|p| p.line() as usize);
        err(line, None, format!("cannot read: {e}"))
    };
    // Header.
    if !rdr.read_byte_record(&mut rec).map_err(io)? {
        return Err(err(
            Some(1),
            None,
            format!(
                "empty file: expected the header `{}`",
                RIG_CSV_COLUMNS.join(",")
            ),
        ));
    }
    let header_line = rec.position().map_or(1, |p| p.line() as usize);
    let header: Vec<String> = rec
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let s = String::from_utf8_lossy(f);
            let s = if i == 0 {
                s.trim_start_matches('\u{feff}')
            } else {
                &s
            };
            s.trim().to_string()
        })
        .collect();
    check_header(name, header_line, &header)?;
    // Rows.
    let mut raw = RawTable::default();
    let mut notes = Vec::new();
    let mut next = csv::ByteRecord::new();
    let mut have = rdr.read_byte_record(&mut rec).map_err(io)?;
    while have {
        let more = rdr.read_byte_record(&mut next).map_err(io)?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        if !more && rec.len() < N_COLUMNS && raw.len() > 0 {
            // A logger stopped mid-line: the last row is cut off, not damaged data.
            notes.push(format!(
                "last row (line {line}) cut off after {} of {N_COLUMNS} fields: dropped",
                rec.len()
            ));
            break;
        }
        if rec.len() != N_COLUMNS {
            let (col, what) = if rec.len() < N_COLUMNS {
                (
                    RIG_CSV_COLUMNS[rec.len()].to_string(),
                    format!("missing from field {} on", rec.len() + 1),
                )
            } else {
                (
                    format!(
                        "{} (field {}, beyond the header)",
                        N_COLUMNS + 1,
                        N_COLUMNS + 1
                    ),
                    "extra".to_string(),
                )
            };
            return Err(err(
                Some(line),
                Some(&col),
                format!(
                    "row has {} fields, expected {N_COLUMNS} ({what})",
                    rec.len()
                ),
            ));
        }
        let mut v = [None; N_COLUMNS];
        for (slot, f) in v.iter_mut().zip(rec.iter()) {
            *slot = parse_field(f);
        }
        raw.push(line, v);
        std::mem::swap(&mut rec, &mut next);
        have = more;
    }
    if raw.len() == 0 {
        return Err(err(
            Some(header_line),
            None,
            "no data rows after the header".to_string(),
        ));
    }
    let mut m = assemble(name, raw, opts)?;
    m.repairs.notes.extend(notes);
    Ok(m)
}

/// The header must be exactly [`RIG_CSV_COLUMNS`]; the error says which are missing or
/// unexpected, or that the order is wrong.
fn check_header(name: &Path, line: usize, header: &[String]) -> Result<()> {
    if header.iter().map(String::as_str).eq(RIG_CSV_COLUMNS) {
        return Ok(());
    }
    let missing: Vec<&str> = RIG_CSV_COLUMNS
        .iter()
        .copied()
        .filter(|c| !header.iter().any(|h| h == c))
        .collect();
    let unexpected: Vec<&str> = header
        .iter()
        .map(String::as_str)
        .filter(|h| !RIG_CSV_COLUMNS.contains(h))
        .collect();
    let mut parts = Vec::new();
    if !missing.is_empty() {
        parts.push(format!("missing {}", quote_list(&missing)));
    }
    if !unexpected.is_empty() {
        parts.push(format!("unexpected {}", quote_list(&unexpected)));
    }
    let dup = header
        .iter()
        .enumerate()
        .find(|(i, h)| header[..*i].contains(h))
        .map(|(_, h)| h.as_str());
    if let Some(d) = dup {
        parts.push(format!("`{}` appears twice", shown(d)));
    }
    if parts.is_empty() {
        parts.push("columns out of order".to_string());
    }
    let first = missing
        .first()
        .or(unexpected.first())
        .copied()
        .or(dup)
        .or_else(|| {
            header
                .iter()
                .zip(RIG_CSV_COLUMNS)
                .find(|(h, c)| h.as_str() != *c)
                .map(|(h, _)| h.as_str())
        })
        .unwrap_or("");
    let first = shown(first);
    Err(MeasurementError::data(
        name,
        Some(line),
        Some(&first),
        format!(
            "bad header: {}; expected exactly `{}`",
            parts.join(", "),
            RIG_CSV_COLUMNS.join(",")
        ),
    ))
}

/// A header cell as an error shows it: control and non-printable characters escaped, at
/// most [`SHOWN_CHARS`] characters (a binary file given as CSV must not dump raw bytes
/// into the message).
pub(crate) fn shown(s: &str) -> String {
    let escaped: String = s
        .chars()
        .flat_map(|c| {
            if c.is_control() || c == char::REPLACEMENT_CHARACTER {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect();
    if escaped.chars().count() > SHOWN_CHARS {
        let cut: String = escaped.chars().take(SHOWN_CHARS).collect();
        format!("{cut}…")
    } else {
        escaped
    }
}

/// Longest header cell an error shows, characters.
const SHOWN_CHARS: usize = 32;
/// Most header cells an error lists.
const SHOWN_CELLS: usize = 6;

fn quote_list(v: &[&str]) -> String {
    let mut out: Vec<String> = v
        .iter()
        .take(SHOWN_CELLS)
        .map(|s| format!("`{}`", shown(s)))
        .collect();
    if v.len() > SHOWN_CELLS {
        out.push(format!("and {} more", v.len() - SHOWN_CELLS));
    }
    out.join(", ")
}

/// A number with at most `decimals` decimals, trailing zeros dropped (`-0` written `0`).
fn compact(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".to_string() } else { s }
}

/// Decimals written for time (ns resolution).
const TIME_DECIMALS: usize = 9;
/// Decimals written for lasers (mm), flap angles (deg) and wind (m/s): the lasers resolve
/// 0.1 mm, the encoders 0.0033°.
const VALUE_DECIMALS: usize = 4;

/// Writes a measurement as a rig table (header first), numbers written compactly.
pub fn write_rig_csv(path: &Path, m: &Measurement) -> Result<()> {
    let io = |source| MeasurementError::Io {
        path: path.to_path_buf(),
        what: "cannot write",
        source,
    };
    let file = File::create(path).map_err(io)?;
    let mut w = BufWriter::new(file);
    write_rig_csv_to(&mut w, m).map_err(io)?;
    w.flush().map_err(io)
}

/// Writes a measurement as a rig table to any writer.
pub fn write_rig_csv_to<W: Write>(w: &mut W, m: &Measurement) -> std::io::Result<()> {
    writeln!(w, "{}", RIG_CSV_COLUMNS.join(","))?;
    let get = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    for k in 0..m.len() {
        let mut line = compact(m.t_s[k], TIME_DECIMALS);
        let values = m
            .lasers_mm
            .iter()
            .chain(m.flaps_deg.iter())
            .chain(std::iter::once(&m.wind_mps));
        for v in values {
            line.push(',');
            line.push_str(&compact(get(v, k), VALUE_DECIMALS));
        }
        writeln!(w, "{line}")?;
    }
    Ok(())
}
