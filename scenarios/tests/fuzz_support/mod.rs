//! Shared machinery of the parser fuzz tests (scenarios, and the measurements crate through
//! `#[path]`): structure-aware mutations of real files, random bytes, a guard that runs one
//! parse in its own thread with a time limit and turns a panic or a hang into a test
//! failure, and the corpus of saved inputs replayed on every run.
//!
//! Case counts: 256 per target unless `PROPTEST_CASES` says otherwise. Set
//! `FUZZ_SAVE_CORPUS=DIR` to have every input that fails a property written to `DIR` (to be
//! reviewed and moved into a corpus folder).

#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::Config as ProptestConfig;
use scenarios::ScenarioError;

/// Longest time one parse may take.
pub const TIME_LIMIT: Duration = Duration::from_secs(2);
/// Mutated inputs are cut to this many bytes.
pub const MAX_INPUT: usize = 1 << 20;
/// Parses slower than this are printed when they are the slowest so far.
const SLOW_NOTE: Duration = Duration::from_millis(20);
static SLOWEST_NS: AtomicU64 = AtomicU64::new(0);

/// The first 120 characters of a label.
fn short(label: &str) -> String {
    label.chars().take(120).collect()
}

/// Stack of the thread a parse runs in (the test harness's default).
const STACK: usize = 2 << 20;

/// 256 cases, or `PROPTEST_CASES`.
pub fn config() -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = 256;
    }
    c
}

/// Runs `parse` in its own thread; panics (failing the test case) with a message naming
/// `label` when it panics or takes longer than [`TIME_LIMIT`]. Returns its value and time.
pub fn guarded<T: Send + 'static>(
    label: &str,
    parse: impl FnOnce() -> T + Send + 'static,
) -> (T, Duration) {
    let (tx, rx) = mpsc::channel();
    let handle = std::thread::Builder::new()
        .name(format!("fuzz {label}"))
        .stack_size(STACK)
        .spawn(move || {
            let t0 = Instant::now();
            let v = parse();
            let _ = tx.send((v, t0.elapsed()));
        })
        .expect("spawn the parse thread");
    match rx.recv_timeout(TIME_LIMIT) {
        Ok(v) => {
            let _ = handle.join();
            // The slowest parses, for `--nocapture` runs (docs/reliability.md quotes them).
            let ns = u64::try_from(v.1.as_nanos()).unwrap_or(u64::MAX);
            if ns > SLOWEST_NS.fetch_max(ns, Ordering::Relaxed) && v.1 > SLOW_NOTE {
                eprintln!("slowest parse so far: {:?} for {}", v.1, short(label));
            }
            v
        }
        Err(mpsc::RecvTimeoutError::Timeout) => {
            panic!("{label}: the parse did not finish within {TIME_LIMIT:?} (hang)")
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            let payload = handle.join().err();
            let msg = payload
                .as_ref()
                .and_then(|p| {
                    p.downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                })
                .unwrap_or_else(|| "(no message)".into());
            panic!("{label}: the parse panicked: {msg}")
        }
    }
}

/// Writes `bytes` to `$FUZZ_SAVE_CORPUS/<prefix>_<hash>.<ext>` when that variable is set.
pub fn save_if_asked(prefix: &str, ext: &str, bytes: &[u8]) {
    let Some(dir) = std::env::var_os("FUZZ_SAVE_CORPUS") else {
        return;
    };
    let dir = PathBuf::from(dir);
    let _ = std::fs::create_dir_all(&dir);
    // FNV-1a: a stable name for the same input.
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    let _ = std::fs::write(dir.join(format!("{prefix}_{h:016x}.{ext}")), bytes);
}

/// Writes `bytes` to `$FUZZ_SAVE_CORPUS/<name>` when that variable is set.
pub fn save_if_asked_named(name: &str, bytes: &[u8]) {
    if let Some(dir) = std::env::var_os("FUZZ_SAVE_CORPUS") {
        let _ = std::fs::create_dir_all(&dir);
        let _ = std::fs::write(Path::new(&dir).join(name), bytes);
    }
}

/// The files of a corpus folder, sorted (empty if it does not exist).
pub fn corpus_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// One mutation; the numbers pick positions and parameters (taken modulo what fits).
#[derive(Debug, Clone, Copy)]
pub struct Op {
    pub kind: u8,
    pub a: u64,
    pub b: u64,
    pub c: u64,
}

/// Up to `max` mutations.
pub fn ops(max: usize) -> impl Strategy<Value = Vec<Op>> {
    prop::collection::vec(
        (any::<u8>(), any::<u64>(), any::<u64>(), any::<u64>()).prop_map(|(kind, a, b, c)| Op {
            kind,
            a,
            b,
            c,
        }),
        1..=max,
    )
}

/// Random bytes, up to `max` long.
pub fn random_bytes(max: usize) -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(any::<u8>(), 0..=max)
}

/// Text that replaces a number: non-finite, huge, negative, wrong kind.
const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "1e999",
    "-1e999",
    "-1",
    "-0",
    "0",
    "0.0",
    "99999999999999999999999999",
    "-99999999999999999999999999",
    "18446744073709551616",
    "4294967296",
    "1.5",
    "0x1F",
    "1_000",
    "2.",
    ".5",
    "1e",
    "--1",
    "\"7\"",
    "",
    "true",
    "None",
    "Some(1)",
    "[]",
    "()",
];

/// Tokens inserted anywhere: brackets, separators, comments, attributes, odd characters.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "'",
    "r#\"",
    "/*",
    "*/",
    "//",
    "\n",
    "\r\n",
    "\t",
    "\0",
    "\u{feff}",
    "é",
    "\u{1F600}",
    "#![enable(implicit_some)]",
    "#![enable(unwrap_newtypes)]",
    "#![enable(unwrap_variant_newtypes)]",
    "Some(",
    "None",
    "x: 1,",
    "name: \"n\",",
    "\\",
    "b\"",
    "'\\u{110000}'",
];

fn pick(x: u64, n: usize) -> usize {
    if n == 0 { 0 } else { (x % n as u64) as usize }
}

/// Byte offsets of the line starts (and the end).
fn line_bounds(t: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        t.iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .map(|(i, _)| i + 1),
    );
    if *v.last().unwrap_or(&0) != t.len() {
        v.push(t.len());
    }
    v
}

/// Spans `[start, end)` of numeric literals (a digit run with signs, dots and exponents).
fn number_spans(t: &[u8]) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let starts = t[i].is_ascii_digit()
            && (i == 0 || !(t[i - 1].is_ascii_alphanumeric() || t[i - 1] == b'_'));
        if starts {
            let s = if i > 0 && matches!(t[i - 1], b'-' | b'+') {
                i - 1
            } else {
                i
            };
            let mut e = i;
            while e < t.len()
                && (t[e].is_ascii_alphanumeric()
                    || t[e] == b'.'
                    || t[e] == b'_'
                    || (matches!(t[e], b'+' | b'-') && matches!(t[e - 1], b'e' | b'E')))
            {
                e += 1;
            }
            v.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    v
}

/// Spans of identifiers followed by `:` (RON field names) or separated by commas (CSV header
/// names): any run of `[A-Za-z_][A-Za-z0-9_]*`.
fn ident_spans(t: &[u8]) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut i = 0;
    while i < t.len() {
        if t[i].is_ascii_alphabetic() || t[i] == b'_' {
            let s = i;
            while i < t.len() && (t[i].is_ascii_alphanumeric() || t[i] == b'_') {
                i += 1;
            }
            v.push((s, i));
        } else {
            i += 1;
        }
    }
    v
}

fn splice(t: &mut Vec<u8>, start: usize, end: usize, with: &[u8]) {
    t.splice(start..end, with.iter().copied());
}

/// Deletes up to `max` bytes from a position of `op.a` (`t` not empty).
fn delete_range(t: &mut Vec<u8>, op: &Op, max: usize) {
    let n = t.len();
    let s = pick(op.a, n);
    let e = (s + 1 + pick(op.b, max)).min(n);
    t.drain(s..e);
}

/// Copies up to `max` bytes from a position of `op.a` to a position of `op.c` (`t` not empty).
fn copy_range(t: &mut Vec<u8>, op: &Op, max: usize) {
    let n = t.len();
    let s = pick(op.a, n);
    let e = (s + 1 + pick(op.b, max)).min(n);
    let piece = t[s..e].to_vec();
    let d = pick(op.c, n + 1);
    splice(t, d, d, &piece);
}

/// Applies text mutations (RON, CSV) to `seed`; the result is at most [`MAX_INPUT`] bytes.
/// Kinds: byte flip, truncation, line deletion / duplication / swap, field (identifier)
/// rename, number replaced by NaN / inf / huge / negative / wrong kind, deep nesting, a very
/// long line, token insertion, range deletion and copy, a field (comma-separated) deleted or
/// doubled.
#[expect(clippy::too_many_lines, reason = "one match arm per mutation kind")]
pub fn mutate_text(seed: &[u8], ops: &[Op]) -> Vec<u8> {
    let mut t = seed.to_vec();
    for op in ops {
        let n = t.len();
        match op.kind % 14 {
            0 if n > 0 => {
                let i = pick(op.a, n);
                t[i] ^= 1u8 << (op.b % 8);
            }
            1 => t.truncate(pick(op.a, n + 1)),
            2..=4 => {
                let lb = line_bounds(&t);
                let nl = lb.len() - 1;
                if nl == 0 {
                    continue;
                }
                let i = pick(op.a, nl);
                let (s, e) = (lb[i], lb[i + 1]);
                match op.kind % 14 {
                    2 => {
                        t.drain(s..e);
                    }
                    3 => {
                        let line = t[s..e].to_vec();
                        splice(&mut t, s, s, &line);
                    }
                    _ => {
                        let j = pick(op.b, nl);
                        let (s2, e2) = (lb[j], lb[j + 1]);
                        if j != i {
                            let (a, b) = if i < j {
                                ((s, e), (s2, e2))
                            } else {
                                ((s2, e2), (s, e))
                            };
                            let la = t[a.0..a.1].to_vec();
                            let lb2 = t[b.0..b.1].to_vec();
                            splice(&mut t, b.0, b.1, &la);
                            splice(&mut t, a.0, a.1, &lb2);
                        }
                    }
                }
            }
            5 => {
                let ids = ident_spans(&t);
                if ids.is_empty() {
                    continue;
                }
                let (s, e) = ids[pick(op.a, ids.len())];
                let mut name = t[s..e].to_vec();
                match op.b % 5 {
                    0 => name.push(b'x'),
                    1 => {
                        name.pop();
                    }
                    2 => name.make_ascii_uppercase(),
                    3 => name = b"unknown_field".to_vec(),
                    _ => name.insert(0, b'_'),
                }
                splice(&mut t, s, e, &name);
            }
            6 | 7 => {
                let nums = number_spans(&t);
                if nums.is_empty() {
                    continue;
                }
                let (s, e) = nums[pick(op.a, nums.len())];
                let with = NUMBERS[pick(op.b, NUMBERS.len())];
                splice(&mut t, s, e, with.as_bytes());
            }
            8 => {
                let depth = 1 + pick(op.b, 20_000);
                let (open, close) = match op.c % 3 {
                    0 => (b'[', b']'),
                    1 => (b'(', b')'),
                    _ => (b'{', b'}'),
                };
                let mut nest = vec![open; depth];
                if op.c % 2 == 0 {
                    nest.extend(std::iter::repeat_n(close, depth));
                }
                let i = pick(op.a, n + 1);
                splice(&mut t, i, i, &nest);
            }
            9 => {
                let len = 1 + pick(op.b, 200_000);
                let ch = [b'9', b'a', b' ', b',', b'"', b'-'][pick(op.c, 6)];
                let i = pick(op.a, n + 1);
                splice(&mut t, i, i, &vec![ch; len]);
            }
            10 => {
                let tok = TOKENS[pick(op.b, TOKENS.len())];
                let i = pick(op.a, n + 1);
                // Keep the text valid UTF-8 where it was: insert at a character boundary.
                let i = (i..=n)
                    .find(|&k| k == n || (t[k] & 0xC0) != 0x80)
                    .unwrap_or(n);
                splice(&mut t, i, i, tok.as_bytes());
            }
            11 if n > 0 => delete_range(&mut t, op, 64),
            12 if n > 0 => copy_range(&mut t, op, 256),
            13 => {
                // A comma-separated field deleted or doubled.
                let commas: Vec<usize> = (0..n).filter(|&i| t[i] == b',').collect();
                if commas.is_empty() {
                    continue;
                }
                let i = commas[pick(op.a, commas.len())];
                let e = (i + 1..n)
                    .find(|&k| matches!(t[k], b',' | b'\n'))
                    .unwrap_or(n);
                if op.b % 2 == 0 {
                    t.drain(i..e);
                } else {
                    let piece = t[i..e].to_vec();
                    splice(&mut t, e, e, &piece);
                }
            }
            _ => {}
        }
        t.truncate(MAX_INPUT);
    }
    t
}

/// Applies binary mutations (MCAP) to `seed`: bit flips, truncation, range deletion,
/// duplication and overwrite with random bytes, 1/2/4/8-byte little-endian integers set to
/// extreme values (length and offset fields), random insertion. At most [`MAX_INPUT`] bytes.
pub fn mutate_binary(seed: &[u8], ops: &[Op]) -> Vec<u8> {
    let mut t = seed.to_vec();
    for op in ops {
        let n = t.len();
        match op.kind % 7 {
            0 if n > 0 => {
                let i = pick(op.a, n);
                t[i] ^= 1u8 << (op.b % 8);
            }
            1 => t.truncate(pick(op.a, n + 1)),
            2 if n > 0 => delete_range(&mut t, op, 4096),
            3 if n > 0 => copy_range(&mut t, op, 4096),
            4 if n > 0 => {
                let width = [1usize, 2, 4, 8][pick(op.b, 4)];
                let i = pick(op.a, n);
                let v: u64 = [0, 1, u64::MAX, u64::MAX / 2, 0x7FFF_FFFF, 0x8000_0000, op.c]
                    [pick(op.c >> 3, 7)];
                let bytes = v.to_le_bytes();
                for (k, b) in bytes.iter().take(width).enumerate() {
                    if i + k < n {
                        t[i + k] = *b;
                    }
                }
            }
            5 if n > 0 => {
                let s = pick(op.a, n);
                let len = 1 + pick(op.b, 64);
                let mut x = op.c;
                for b in &mut t[s..(s + len).min(n)] {
                    x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    *b = (x >> 56) as u8;
                }
            }
            6 => {
                let i = pick(op.a, n + 1);
                let len = 1 + pick(op.b, 64);
                let mut x = op.c;
                let ins: Vec<u8> = (0..len)
                    .map(|_| {
                        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                        (x >> 56) as u8
                    })
                    .collect();
                splice(&mut t, i, i, &ins);
            }
            _ => {}
        }
        t.truncate(MAX_INPUT);
    }
    t
}

/// `msg` must start with `prefix`; the failure shows both.
pub fn assert_starts(msg: &str, prefix: &str, input_label: &str) {
    assert!(
        msg.starts_with(prefix),
        "{input_label}: the message\n  {msg}\nshould start with\n  {prefix}"
    );
}

/// The located-error contract of a scenario rejection. `name` is the file as the loader
/// names it; `overrides` whether overrides were given (then a message may name one instead).
pub fn check_error(e: &ScenarioError, name: &str, overrides: bool, label: &str) {
    let text = e.to_string();
    let ds = e.diagnostics();
    assert!(
        !ds.is_empty(),
        "{label}: an error without a diagnostic: {text}"
    );
    // One diagnostic a line (a diagnostic quoting text with a line break spans more).
    let each: Vec<String> = ds.iter().map(|d| d.to_string()).collect();
    assert_eq!(text, each.join("\n"), "{label}: one diagnostic a line");
    for (d, line) in ds.iter().zip(each.iter().map(String::as_str)) {
        assert!(
            !d.message.trim().is_empty(),
            "{label}: empty message: {text}"
        );
        if let Some(spec) = &d.override_spec {
            assert!(
                overrides,
                "{label}: an override named without overrides: {text}"
            );
            assert_starts(line, &format!("override `{spec}`"), label);
            continue;
        }
        assert_eq!(d.file, name, "{label}: {text}");
        let l = d
            .line
            .unwrap_or_else(|| panic!("{label}: no line in `{line}`"));
        match e {
            ScenarioError::Parse(_) => {
                let c = d
                    .col
                    .unwrap_or_else(|| panic!("{label}: no column in `{line}`"));
                assert_starts(line, &format!("{name}:{l}:{c}: "), label);
            }
            ScenarioError::Invalid(_) => {
                let f = d
                    .field
                    .as_deref()
                    .unwrap_or_else(|| panic!("{label}: no field in `{line}`"));
                assert!(
                    line.starts_with(&format!("{name}:{l}:")),
                    "{label}: `{line}`"
                );
                assert!(line.contains(&format!("field {f}: ")), "{label}: `{line}`");
            }
            _ => panic!("{label}: unexpected error kind: {text}"),
        }
    }
}

/// Runs the checks `f`; when one fails, saves `bytes` (see [`save_if_asked`]) and fails.
pub fn saving_on_failure(prefix: &str, ext: &str, bytes: &[u8], f: impl FnOnce()) {
    if let Err(p) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        save_if_asked(prefix, ext, bytes);
        std::panic::resume_unwind(p);
    }
}
