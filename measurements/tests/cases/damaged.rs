//! Damaged rig tables: every problem is repaired and reported, or refused with a message
//! naming the file, the line and the column; random corruption never panics.

use std::path::{Path, PathBuf};

use measurements::{ReadOptions, read, read_rig_csv_from};
use proptest::prelude::*;
use recorder::RIG_CSV_COLUMNS;

const N: usize = 120;
const DT: f64 = 0.005;

/// Value of column `c` (1..14) at row `k` of the clean table: linear in k (so linear
/// interpolation restores it exactly), different per column.
fn value(c: usize, k: usize) -> f64 {
    c as f64 * 0.5 + 0.01 * c as f64 * k as f64
}

/// The clean table as lines (header first); data row k is on line k + 2.
fn clean_lines() -> Vec<String> {
    let mut out = vec![RIG_CSV_COLUMNS.join(",")];
    for k in 0..N {
        let mut f = vec![format!("{}", k as f64 * DT)];
        f.extend((1..14).map(|c| format!("{}", value(c, k))));
        out.push(f.join(","));
    }
    out
}

/// Line (1-based) of data row k.
fn line_of(k: usize) -> usize {
    k + 2
}

/// Replaces field `c` of data row `k`.
fn set_field(lines: &mut [String], k: usize, c: usize, text: &str) {
    let mut f: Vec<String> = lines[k + 1].split(',').map(str::to_string).collect();
    f[c] = text.to_string();
    lines[k + 1] = f.join(",");
}

struct Written {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

fn write(lines: &[String]) -> Written {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("run.csv");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write");
    Written { _dir: dir, path }
}

fn read_err(lines: &[String]) -> (String, PathBuf) {
    let w = write(lines);
    let e = read(&w.path, &ReadOptions::default()).expect_err("must be refused");
    (smartbridge::chain_text(&e), w.path.clone())
}

fn assert_located(msg: &str, path: &Path, line: usize, column: &str) {
    let head = format!("{}:{line}: column {column}: ", path.display());
    assert!(
        msg.starts_with(&head),
        "message `{msg}` should start with `{head}`"
    );
}

#[test]
fn clean_table_reads_without_repairs() {
    let w = write(&clean_lines());
    let m = read(&w.path, &ReadOptions::default()).expect("clean");
    assert_eq!(m.len(), N);
    assert!(m.repairs.is_empty(), "{}", m.repairs);
    assert_eq!(m.repairs.to_string(), "no repairs");
    assert!((m.sample_period_s() - DT).abs() < 1e-12);
    assert_eq!(m.lasers_mm[1][7], value(2, 7));
    assert_eq!(m.flaps_deg[7][9], value(12, 9));
    assert_eq!(m.wind_mps[3], value(13, 3));
    assert_eq!(m.source, w.path);
}

#[test]
fn short_gap_is_filled_linearly_and_reported() {
    let mut l = clean_lines();
    for (k, text) in [(20, ""), (21, "NaN"), (22, "#ERR")] {
        set_field(&mut l, k, 2, text);
    }
    set_field(&mut l, 50, 13, "nan");
    set_field(&mut l, 51, 13, " garbage ");
    let w = write(&l);
    let m = read(&w.path, &ReadOptions::default()).expect("short gaps");
    for k in 19..=23 {
        assert!((m.lasers_mm[1][k] - value(2, k)).abs() < 1e-12, "row {k}");
    }
    assert!((m.wind_mps[51] - value(13, 51)).abs() < 1e-12);
    let g = &m.repairs.gaps;
    assert_eq!(g.len(), 2, "{}", m.repairs);
    assert_eq!(
        (g[0].column.as_str(), g[0].first_line, g[0].n_samples),
        ("L2_mm", line_of(20), 3)
    );
    assert_eq!(
        (g[1].column.as_str(), g[1].first_line, g[1].n_samples),
        ("wind_mps", line_of(50), 2)
    );
    assert_eq!(m.repairs.filled_samples(), 5);
    assert_eq!(m.repairs.rows_dropped, 0);
    let text = m.repairs.to_string();
    assert!(text.contains("L2_mm from line 22: 3 samples"), "{text}");
}

#[test]
fn long_gap_is_refused_with_file_line_column() {
    let mut l = clean_lines();
    for k in 30..41 {
        set_field(&mut l, k, 3, "");
    }
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(30), "L3_mm");
    assert!(msg.ends_with("gap of 11 samples (> max 10)"), "{msg}");
    // The limit is an option.
    let w = write(&l);
    let m = read(
        &w.path,
        &ReadOptions {
            max_gap_samples: 11,
        },
    )
    .expect("allowed");
    assert_eq!(m.repairs.filled_samples(), 11);
}

#[test]
fn gaps_at_the_ends_are_held_if_short_else_refused() {
    let mut l = clean_lines();
    for k in 0..3 {
        set_field(&mut l, k, 5, "x");
    }
    set_field(&mut l, N - 1, 6, "");
    let w = write(&l);
    let m = read(&w.path, &ReadOptions::default()).expect("short end gaps");
    assert_eq!(m.flaps_deg[0][0], value(5, 3));
    assert_eq!(m.flaps_deg[1][N - 1], value(6, N - 2));
    let mut l = clean_lines();
    for k in N - 12..N {
        set_field(&mut l, k, 4, "");
    }
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(N - 12), "L4_mm");
    assert!(
        msg.contains("gap of 12 samples at the end of the record (> max 10)"),
        "{msg}"
    );
}

#[test]
fn a_column_without_any_value_is_refused() {
    let mut l = clean_lines();
    for k in 0..N {
        set_field(&mut l, k, 8, "-");
    }
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, 2, "flap_l4_deg");
    assert!(msg.contains("no valid value"), "{msg}");
}

#[test]
fn rows_lost_entirely_are_gaps_in_every_column() {
    let mut l = clean_lines();
    l.drain(line_of(40) - 1..line_of(43) - 1); // rows 40, 41, 42
    let w = write(&l);
    let m = read(&w.path, &ReadOptions::default()).expect("3 rows lost");
    assert_eq!(m.len(), N);
    assert_eq!(m.repairs.rows_dropped, 3);
    // 13 value columns, each one gap of 3 at the line of the row after the jump (row 43,
    // now on line 42).
    assert_eq!(m.repairs.gaps.len(), 13, "{}", m.repairs);
    assert!(
        m.repairs
            .gaps
            .iter()
            .all(|g| g.n_samples == 3 && g.first_line == 42)
    );
    for k in 38..45 {
        assert!((m.t_s[k] - k as f64 * DT).abs() < 1e-12);
        assert!((m.lasers_mm[0][k] - value(1, k)).abs() < 1e-12);
    }
    // Too many rows lost.
    let mut l = clean_lines();
    l.drain(line_of(40) - 1..line_of(60) - 1);
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, 42, "t_s");
    assert!(msg.contains("gap of 20 samples (> max 10)"), "{msg}");
}

#[test]
fn missing_time_is_rebuilt_from_the_neighbours() {
    let mut l = clean_lines();
    set_field(&mut l, 10, 0, "");
    set_field(&mut l, 11, 0, "??");
    set_field(&mut l, 0, 0, "");
    let w = write(&l);
    let m = read(&w.path, &ReadOptions::default()).expect("times rebuilt");
    for k in [0, 10, 11] {
        assert!(
            (m.t_s[k] - k as f64 * DT).abs() < 1e-12,
            "{k}: {}",
            m.t_s[k]
        );
    }
    let t_gaps: Vec<_> = m
        .repairs
        .gaps
        .iter()
        .filter(|g| g.column == "t_s")
        .collect();
    assert_eq!(t_gaps.len(), 2);
    // A missing time next to lost rows cannot be placed.
    let mut l = clean_lines();
    set_field(&mut l, 10, 0, "");
    l.remove(line_of(11) - 1);
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(10), "t_s");
    assert!(msg.contains("cannot rebuild the time"), "{msg}");
}

#[test]
fn non_increasing_time_is_refused() {
    let mut l = clean_lines();
    set_field(&mut l, 30, 0, &format!("{}", 29.0 * DT));
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(30), "t_s");
    assert!(msg.contains("time does not increase"), "{msg}");
    let mut l = clean_lines();
    set_field(&mut l, 30, 0, "0.01");
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(30), "t_s");
}

#[test]
fn wrong_header_names_missing_and_unexpected_columns() {
    let mut l = clean_lines();
    l[0] = l[0].replace("L3_mm", "L3").replace("wind_mps", "wind");
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, 1, "L3_mm");
    assert!(msg.contains("missing `L3_mm`, `wind_mps`"), "{msg}");
    assert!(msg.contains("unexpected `L3`, `wind`"), "{msg}");
    // Same names, wrong order.
    let mut l = clean_lines();
    l[0] = l[0].replace("L1_mm,L2_mm", "L2_mm,L1_mm");
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, 1, "L2_mm");
    assert!(msg.contains("out of order"), "{msg}");
    // A column too few.
    let mut l = clean_lines();
    l[0] = l[0].replace(",wind_mps", "");
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, 1, "wind_mps");
}

#[test]
fn rows_of_unequal_length_are_refused() {
    let mut l = clean_lines();
    let short = line_of(50) - 1;
    l[short] = l[short]
        .rsplit_once(',')
        .map(|(a, _)| a.to_string())
        .unwrap_or_default();
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(50), "wind_mps");
    assert!(msg.contains("row has 13 fields, expected 14"), "{msg}");
    let mut l = clean_lines();
    l[short].push_str(",1.0");
    let (msg, path) = read_err(&l);
    assert_located(&msg, &path, line_of(50), "15 (field 15, beyond the header)");
    assert!(msg.contains("row has 15 fields"), "{msg}");
}

#[test]
fn a_cut_off_last_row_is_dropped_with_a_note() {
    let mut l = clean_lines();
    let last = l.len() - 1;
    let half = l[last].len() / 2;
    l[last].truncate(half);
    let w = write(&l);
    let m = read(&w.path, &ReadOptions::default()).expect("cut-off last row");
    assert_eq!(m.len(), N - 1);
    assert_eq!(m.repairs.notes.len(), 1);
    assert!(
        m.repairs.notes[0].starts_with(&format!("last row (line {}) cut off", line_of(N - 1))),
        "{}",
        m.repairs
    );
    // A last row with too many fields is still refused.
    let mut l = clean_lines();
    l[last].push_str(",3");
    let (msg, path) = read_err(&l);
    assert_located(
        &msg,
        &path,
        line_of(N - 1),
        "15 (field 15, beyond the header)",
    );
}

#[test]
fn empty_and_header_only_files_are_refused() {
    let (msg, path) = read_err(&[]);
    assert!(
        msg.starts_with(&format!("{}:1: empty file", path.display())),
        "{msg}"
    );
    let (msg, path) = read_err(&clean_lines()[..1]);
    assert!(
        msg.starts_with(&format!(
            "{}:1: no data rows after the header",
            path.display()
        )),
        "{msg}"
    );
    let (msg, path) = read_err(&clean_lines()[..2]);
    assert!(
        msg.starts_with(&format!("{}:2: 1 data row(s)", path.display())),
        "{msg}"
    );
}

#[test]
fn unknown_extension_and_missing_file_are_errors() {
    let e = read(Path::new("run.txt"), &ReadOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("run.txt: unknown measurement format"),
        "{e}"
    );
    let e = read(Path::new("/nonexistent/run.csv"), &ReadOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/run.csv: cannot open"),
        "{e}"
    );
}

fn clean_bytes() -> Vec<u8> {
    (clean_lines().join("\n") + "\n").into_bytes()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Random byte edits never panic; the result is a measurement or an error naming the file.
    #[test]
    fn byte_corruption_never_panics(edits in prop::collection::vec((any::<usize>(), any::<u8>()), 0..40)) {
        let mut b = clean_bytes();
        for (pos, byte) in edits {
            let i = pos % b.len();
            b[i] = byte;
        }
        let name = Path::new("fuzz.csv");
        match read_rig_csv_from(&b[..], name, &ReadOptions::default()) {
            Ok(m) => {
                prop_assert!(m.t_s.windows(2).all(|w| w[1] > w[0]));
                prop_assert!(m.lasers_mm.iter().chain(m.flaps_deg.iter()).all(|c| c.len() == m.len() && c.iter().all(|v| v.is_finite())));
            }
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.csv"), "{}", e),
        }
    }

    /// Random line deletions, duplications and truncations never panic.
    #[test]
    fn line_corruption_never_panics(ops in prop::collection::vec((0u8..4, any::<usize>(), any::<usize>()), 0..12)) {
        let mut l = clean_lines();
        for (op, a, b) in ops {
            if l.is_empty() { break; }
            let i = a % l.len();
            match op {
                0 => { l.remove(i); }
                1 => { let s = l[i].clone(); l.insert(i, s); }
                2 => { let cut = b % (l[i].len() + 1); l[i].truncate(cut); }
                _ => { let j = b % l.len(); l.swap(i, j); }
            }
        }
        let text = l.join("\n");
        match read_rig_csv_from(text.as_bytes(), Path::new("fuzz.csv"), &ReadOptions::default()) {
            Ok(m) => prop_assert!(m.t_s.windows(2).all(|w| w[1] > w[0])),
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.csv"), "{}", e),
        }
    }
}

/// Issue 22: a binary file given as CSV dumped its raw bytes into the error. Header cells
/// are shown escaped, truncated, and only the first few.
#[test]
fn a_binary_file_as_csv_gives_a_short_printable_error() {
    // Bytes of an ELF-like binary with commas: many long, unprintable "header cells".
    let mut bytes = b"\x7fELF\x02\x01\x01\x00\x00\x00".to_vec();
    for k in 0..400u32 {
        bytes.extend_from_slice(&[0x00, 0x1b, 0x07, (k % 251) as u8, 0xff, 0xfe]);
        bytes.extend_from_slice(&[b'x'; 50]);
        if k % 3 == 0 {
            bytes.push(b',');
        }
    }
    let e = read_rig_csv_from(&bytes[..], Path::new("a.out"), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("a.out"), "{e}");
    assert!(e.len() < 1200, "{} bytes: {e}", e.len());
    assert!(
        !e.chars()
            .any(|c| c.is_control() || c == char::REPLACEMENT_CHARACTER),
        "raw bytes in {e:?}"
    );
    assert!(e.contains("more"), "the list is cut: {e}");
}
