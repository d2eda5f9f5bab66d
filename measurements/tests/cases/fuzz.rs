//! Fuzzing the campaign manifest and the measurement readers (rig CSV, MCAP recording):
//! structure-aware mutations of the bundled files (`campaigns/example/`, a recording written
//! by `flutterlab run` and one written here with small uncompressed chunks) and random
//! bytes. Properties: no panic, no parse longer than `fuzz_support::TIME_LIMIT`, a
//! measurement that is read is uniform and finite, and every rejection names the file and
//! its line (and column or field where the format has them; for MCAP, which has no lines,
//! the file and what is wrong). The corpus in `tests/corpus/` is replayed by plain tests.
//!
//! 256 cases per target (`PROPTEST_CASES` overrides).

use std::path::{Path, PathBuf};

use measurements::{LoadedCampaign, Measurement, MeasurementError, ReadOptions};
use proptest::prelude::*;
use recorder::{Frame, Recorder, RecorderOptions, RunInfo};

use crate::fuzz_support::{
    assert_starts, check_error, config, corpus_files, guarded, mutate_binary, mutate_text, ops,
    random_bytes, save_if_asked_named, saving_on_failure,
};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn example_manifest() -> PathBuf {
    root().join("campaigns/example/campaign.ron")
}

fn corpus(kind: &str) -> Vec<PathBuf> {
    corpus_files(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/corpus")
            .join(kind),
    )
}

/// A measurement that was read is uniform in time and finite everywhere.
fn check_measurement(m: &Measurement, label: &str) {
    assert!(m.len() >= 2, "{label}: {} samples", m.len());
    assert!(
        m.t_s.windows(2).all(|w| w[1] > w[0]) && m.t_s.iter().all(|t| t.is_finite()),
        "{label}: time not increasing"
    );
    for c in m
        .lasers_mm
        .iter()
        .chain(m.flaps_deg.iter())
        .chain([&m.wind_mps])
    {
        assert_eq!(c.len(), m.len(), "{label}: column length");
        assert!(
            c.iter().all(|v| v.is_finite()),
            "{label}: a non-finite value"
        );
    }
}

/// A data error names the file, and the line where it is about one.
fn check_data_error(e: &MeasurementError, name: &Path, label: &str) {
    let text = smartbridge::chain_text(e);
    match e {
        MeasurementError::Data {
            path,
            line,
            column,
            message,
        } => {
            assert_eq!(path, name, "{label}: {text}");
            assert!(!message.trim().is_empty(), "{label}: {text}");
            let l = line.unwrap_or_else(|| panic!("{label}: no line in `{text}`"));
            let mut head = format!("{}:{l}: ", name.display());
            if let Some(c) = column {
                head = format!("{}:{l}: column {c}: ", name.display());
            }
            assert_starts(&text, &head, label);
        }
        other => panic!("{label}: not a located data error: {other}"),
    }
}

/// Reads `bytes` as a rig table named `fuzz.csv`.
fn check_csv(bytes: &[u8], label: &str) {
    let b = bytes.to_vec();
    let name = Path::new("fuzz.csv");
    let (r, _) = guarded(label, move || {
        measurements::read_rig_csv_from(&b[..], Path::new("fuzz.csv"), &ReadOptions::default())
    });
    saving_on_failure("csv", "csv", bytes, || match &r {
        Ok(m) => check_measurement(m, label),
        Err(e) => check_data_error(e, name, label),
    });
}

/// Reads `bytes` as a recording named `fuzz.mcap`: a measurement (possibly with a note
/// that it was cut off) or an error that names the file and says what is wrong.
fn check_mcap(bytes: &[u8], label: &str) {
    let b = bytes.to_vec();
    let (r, _) = guarded(label, move || {
        measurements::read_mcap_from(&b[..], Path::new("fuzz.mcap"), &ReadOptions::default())
    });
    saving_on_failure("mcap", "mcap", bytes, || match &r {
        Ok(m) => check_measurement(m, label),
        Err(e) => {
            let text = smartbridge::chain_text(e);
            assert_starts(&text, "fuzz.mcap", label);
            let rest = text
                .trim_start_matches("fuzz.mcap")
                .trim_start_matches(':')
                .trim();
            assert!(
                rest.len() > 10,
                "{label}: a message without content: {text}"
            );
            assert!(!text.contains('\n'), "{label}: one line: {text}");
        }
    });
}

/// Parses `bytes` as the example manifest (so its relative paths resolve), then builds the
/// scenario of each run: every rejection is located in the manifest, or names the run and
/// is located in its scenario file or the override that carries the run's condition.
fn check_campaign(bytes: &[u8], label: &str) {
    let b = bytes.to_vec();
    let manifest = example_manifest();
    let name = manifest.display().to_string();
    let (r, _) = guarded(label, move || {
        let Ok(text) = std::str::from_utf8(&b) else {
            // Not text: through the file reader, which must say where.
            let dir = tempfile::tempdir().expect("tmp");
            let p = dir.path().join("campaign.ron");
            std::fs::write(&p, &b).expect("write");
            return (
                LoadedCampaign::load(&p).map(|_| Vec::new()),
                Some(p.display().to_string()),
            );
        };
        let c = match LoadedCampaign::from_str(text, &manifest) {
            Ok(c) => c,
            Err(e) => return (Err(e), None),
        };
        let runs: Vec<_> = c.runs().iter().take(4).cloned().collect();
        let per_run = runs
            .iter()
            .map(|r| (r.id.clone(), c.scenario(r).map(|_| ())))
            .collect();
        (Ok(per_run), None)
    });
    saving_on_failure("campaign", "ron", bytes, || {
        let (res, file) = r;
        let name = file.unwrap_or(name);
        match res {
            Ok(runs) => {
                for (id, rr) in runs {
                    let Err(e) = rr else { continue };
                    let text = smartbridge::chain_text(&e);
                    assert_starts(&text, &format!("run `{id}`: "), label);
                    let MeasurementError::Scenario { source, .. } = &e else {
                        panic!("{label}: {text}")
                    };
                    if let scenarios::ScenarioError::Io { .. } = source {
                        // A scenario file that cannot be read: the message names it.
                        continue;
                    }
                    let file = source
                        .diagnostics()
                        .first()
                        .map(|d| d.file.clone())
                        .unwrap_or_default();
                    check_error(source, &file, true, label);
                }
            }
            Err(MeasurementError::Manifest(source)) => check_error(&source, &name, false, label),
            Err(e) => panic!("{label}: not a located manifest error: {e}"),
        }
    });
}

fn csv_seeds() -> Vec<(String, Vec<u8>)> {
    corpus_files(&root().join("campaigns/example"))
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .map(|p| (p.display().to_string(), std::fs::read(&p).expect("seed")))
        .collect()
}

/// A recording of 400 frames in 4 KiB uncompressed chunks (many chunks, readable JSON).
fn small_chunk_recording() -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("r.mcap");
    let info = RunInfo {
        scenario_name: "fuzz".into(),
        scenario_format: "ron".into(),
        scenario_text: "()".into(),
        step_ns: 1_000_000,
    };
    let opts = RecorderOptions {
        chunk_size_bytes: 4 * 1024,
        zstd: false,
        ..Default::default()
    };
    let mut rec = Recorder::create(&path, &info, &opts).expect("create");
    for k in 0..400u64 {
        let mut f = Frame {
            step: k * 5,
            ..Default::default()
        };
        f.lasers_mm = [1.0, -2.0, 3.0, -4.0].map(|v| v + 0.1 * (k % 7) as f64);
        f.wind.pitot_mps = 6.0;
        rec.write_frame(&f).expect("frame");
    }
    rec.finish().expect("finish");
    std::fs::read(&path).expect("read back")
}

fn mcap_seeds() -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = corpus("mcap")
        .into_iter()
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("seed_"))
        })
        .map(|p| (p.display().to_string(), std::fs::read(&p).expect("seed")))
        .collect();
    v.push(("small-chunk recording".into(), small_chunk_recording()));
    v
}

proptest! {
    #![proptest_config(config())]

    /// Structure-aware mutations of the example campaign manifest.
    #[test]
    fn mutated_manifests_are_loaded_or_refused_with_a_location(ops in ops(6)) {
        let seed = std::fs::read(example_manifest()).expect("manifest");
        let input = mutate_text(&seed, &ops);
        check_campaign(&input, &format!("manifest mutation {ops:?}"));
    }

    /// Structure-aware mutations of the example campaign's rig tables.
    #[test]
    fn mutated_rig_tables_are_read_or_refused_with_a_location(
        seed in any::<prop::sample::Index>(),
        ops in ops(8),
    ) {
        let seeds = csv_seeds();
        let (name, bytes) = &seeds[seed.index(seeds.len())];
        let input = mutate_text(bytes, &ops);
        check_csv(&input, &format!("mutation of {name} by {ops:?}"));
    }

    /// Random bytes as a rig table.
    #[test]
    fn random_rig_tables_are_refused_with_a_location(bytes in random_bytes(4096)) {
        check_csv(&bytes, &format!("{} random bytes", bytes.len()));
    }

    /// Mutations of recordings (bit flips, cuts, length fields set to extremes, ...).
    #[test]
    fn mutated_recordings_are_read_or_refused_naming_the_file(
        seed in any::<prop::sample::Index>(),
        ops in ops(6),
    ) {
        let seeds = mcap_seeds();
        let (name, bytes) = &seeds[seed.index(seeds.len())];
        let input = mutate_binary(bytes, &ops);
        check_mcap(&input, &format!("mutation of {name} by {ops:?}"));
    }

    /// Random bytes as a recording, with and without the MCAP magic in front.
    #[test]
    fn random_recordings_are_refused_naming_the_file(
        magic in any::<bool>(),
        bytes in random_bytes(4096),
    ) {
        let mut input = if magic { b"\x89MCAP0\r\n".to_vec() } else { Vec::new() };
        input.extend(bytes);
        check_mcap(&input, &format!("{} random bytes (magic: {magic})", input.len()));
    }
}

#[test]
fn the_seeds_read() {
    for (name, b) in csv_seeds() {
        let m = measurements::read_rig_csv_from(&b[..], Path::new(&name), &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        check_measurement(&m, &name);
    }
    for (name, b) in mcap_seeds() {
        let m = measurements::read_mcap_from(&b[..], Path::new(&name), &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(m.repairs.is_empty(), "{name}: {}", m.repairs);
        check_measurement(&m, &name);
    }
    LoadedCampaign::load(example_manifest()).unwrap_or_else(|e| panic!("{e}"));
}

/// Replays every file of the corpus folder `kind` (at least `min` of them) through `check`.
fn replay(kind: &str, min: usize, check: fn(&[u8], &str)) {
    let files = corpus(kind);
    assert!(files.len() >= min, "the corpus is missing: {files:?}");
    for f in files {
        check(
            &std::fs::read(&f).expect("corpus"),
            &f.display().to_string(),
        );
    }
}

#[test]
fn corpus_campaigns_replay() {
    replay("campaign", 5, check_campaign);
}

#[test]
fn corpus_rig_tables_replay() {
    replay("csv", 5, check_csv);
}

#[test]
fn corpus_recordings_replay() {
    replay("mcap", 3, check_mcap);
}

/// The input that made mcap 0.26.0 panic ("attempt to subtract with overflow"): an
/// uncompressed chunk whose first inner record claims more bytes than the chunk holds (its
/// CRC zeroed, as a writer without CRCs leaves it). Now the readable data ends there.
#[test]
fn a_chunk_record_longer_than_its_chunk_ends_the_readable_data() {
    let mut b = small_chunk_recording();
    let u64_at = |b: &[u8], i: usize| u64::from_le_bytes(b[i..i + 8].try_into().expect("8"));
    let mut i = 8; // after the magic
    let chunk = loop {
        let (op, len) = (b[i], u64_at(&b, i + 1) as usize);
        if op == 0x06 {
            break i + 9;
        }
        i += 9 + len;
    };
    // start, end, uncompressed size (u64 each), CRC (u32), compression (u32 length + text),
    // then the records' length (u64) and the records.
    let crc = chunk + 24;
    let comp_len = u32::from_le_bytes(b[crc + 4..crc + 8].try_into().expect("4")) as usize;
    let records_len_at = crc + 8 + comp_len;
    let records_len = u64_at(&b, records_len_at);
    let first = records_len_at + 8;
    b[crc..crc + 4].copy_from_slice(&0u32.to_le_bytes());
    b[first + 1..first + 9].copy_from_slice(&(records_len + 1000).to_le_bytes());
    save_if_asked_named("chunk_record_longer_than_chunk.mcap", &b);
    check_mcap(&b, "a chunk record longer than its chunk");
}
