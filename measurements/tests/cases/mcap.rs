//! flutterlab recordings read as measurements, complete and cut off.

use std::path::Path;

use measurements::{Measurement, ReadOptions, read};
use recorder::{Frame, Recorder, RecorderOptions, RunInfo};

const STEP_NS: u64 = 1_000_000; // 1 ms engine step
const EVERY: u64 = 5; // a frame every 5 steps (200 Hz)

fn frames(n: u64) -> Vec<Frame> {
    (0..n)
        .map(|k| {
            let t = (k * EVERY) as f64 * 1e-3;
            let mut f = Frame {
                step: k * EVERY,
                ..Default::default()
            };
            f.lasers_mm = [-25.0 + t, 14.2 - t, -25.0, 14.2].map(|v| (v * 10.0_f64).round() / 10.0);
            f.flaps[0].measured_angle_rad = 0.01 * t;
            f.wind.pitot_mps = 7.0;
            f
        })
        .collect()
}

fn record(path: &Path, frames: &[Frame]) {
    let info = RunInfo {
        scenario_name: "t".into(),
        scenario_format: "ron".into(),
        scenario_text: "()".into(),
        step_ns: STEP_NS,
    };
    let opts = RecorderOptions {
        chunk_size_bytes: 8 * 1024,
        ..Default::default()
    };
    let mut rec = Recorder::create(path, &info, &opts).expect("create");
    for f in frames {
        rec.write_frame(f).expect("frame");
    }
    rec.finish().expect("finish");
}

#[test]
fn a_recording_reads_like_its_frames() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("run.mcap");
    let fr = frames(1000);
    record(&path, &fr);
    let m = read(&path, &ReadOptions::default()).expect("recording");
    let mut expected = Measurement::from_frames(&fr, STEP_NS).expect("frames");
    expected.source = path.clone();
    assert_eq!(m, expected);
    assert!(m.repairs.is_empty());
    assert!((m.sample_period_s() - 0.005).abs() < 1e-12);
    assert_eq!(m.wind_mps[500], 7.0);
}

#[test]
fn a_cut_off_recording_is_accepted_with_a_note() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("cut.mcap");
    record(&path, &frames(2000));
    let bytes = std::fs::read(&path).expect("read");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("cut");
    let m = read(&path, &ReadOptions::default()).expect("truncated recording");
    assert!(m.len() > 10 && m.len() < 2000, "{} frames", m.len());
    assert_eq!(m.repairs.notes.len(), 1, "{}", m.repairs);
    assert!(
        m.repairs.notes[0].starts_with("incomplete recording"),
        "{}",
        m.repairs
    );
    // Garbage is an error naming the file.
    std::fs::write(&path, b"not an mcap file at all").expect("write");
    let e = read(&path, &ReadOptions::default()).expect_err("garbage");
    assert!(
        e.to_string().starts_with(&path.display().to_string()),
        "{e}"
    );
}
