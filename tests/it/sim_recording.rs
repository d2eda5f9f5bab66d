//! Proofs 4 and 5: recordings are byte-for-byte reproducible, and every abort leaves a
//! readable recording that says why.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use controllers::{BoardInputs, ControlError, Controller, FlapSetpoints};
use recorder::{EndOfData, EventKind};
use rig::run::{RunOptions, run, run_with};

use crate::it_sim_common::{load, run_recorded};

fn refs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// The recording's bytes (the file is removed after reading).
fn bytes_of(dir: &std::path::Path, set: &[&str]) -> Vec<u8> {
    let (s, text) = load("smartbridge_ch10.ron", set);
    let r = run_recorded(&s, &text, dir);
    let path = r.recording.unwrap();
    let b = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    b
}

#[test]
fn same_scenario_gives_identical_recording_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = ["run.duration_s=1"];
    let a = bytes_of(d, &plain);
    assert!(a == bytes_of(d, &plain), "same scenario: same bytes");
    let other = tempfile::tempdir().unwrap();
    assert!(
        a == bytes_of(&other.path().join("elsewhere"), &plain),
        "another output folder: same bytes"
    );
    let turb = |seed: &str| {
        vec![
            "run.duration_s=1".to_string(),
            "wind.turbulence=Some((seed: 7))".to_string(),
            format!("run.seed={seed}"),
        ]
    };
    let t0 = turb("3");
    let t1 = turb("4");
    let ta = bytes_of(d, &refs(&t0));
    let tb = bytes_of(d, &refs(&t0));
    let tc = bytes_of(d, &refs(&t1));
    assert!(ta == tb, "same turbulence seed: same bytes");
    assert!(ta != tc, "another seed: other bytes");
    assert!(ta != a, "turbulence changes the run");
}

fn aborted(path: &std::path::Path) -> (recorder::Recording, String) {
    let rec = recorder::read_recording(path).unwrap();
    assert_eq!(
        rec.end,
        EndOfData::Complete,
        "the aborted file is finished cleanly"
    );
    let ev = rec
        .events
        .iter()
        .find(|e| e.kind == EventKind::Abort)
        .expect("abort event");
    let text = ev.text.clone();
    (rec, text)
}

#[test]
fn numerical_blow_up_aborts_with_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (s, text) = load(
        "smartbridge_ch10.ron",
        &[
            "wind.mean_speed.0.speed_mps=1e7",
            "run=(duration_s: 10, safety: (threshold_mm: 1e308))",
        ],
    );
    let r = run_recorded(&s, &text, dir.path());
    assert!(!r.completed);
    assert!(
        r.stop_reason.contains("numerical blow-up"),
        "{}",
        r.stop_reason
    );
    let (rec, why) = aborted(r.recording.as_ref().unwrap());
    assert!(why.contains("numerical blow-up"), "{why}");
    assert!(!rec.frames.is_empty());
    assert!(rec.summary.is_some());
}

struct FailsAt {
    t_s: f64,
}

impl Controller for FailsAt {
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        if inp.t_s >= self.t_s {
            Err(ControlError::NonFiniteInput { field: "h_m" })
        } else {
            Ok(FlapSetpoints::ZERO)
        }
    }
    fn reset(&mut self) {}
    fn name(&self) -> &str {
        "fails_at"
    }
}

#[test]
fn controller_error_mid_run_aborts_with_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (s, text) = load("smartbridge_ch10.ron", &["run.duration_s=2"]);
    let opts = RunOptions {
        out_dir: Some(dir.path().to_path_buf()),
        interrupt: None,
        viewer: None,
        ..Default::default()
    };
    let r = run_with(&s, &text, &opts, |p| {
        p.controller = Box::new(FailsAt { t_s: 0.3 });
    })
    .unwrap();
    assert!(!r.completed);
    assert!(
        r.stop_reason.contains("controller fails_at"),
        "{}",
        r.stop_reason
    );
    assert!((r.simulated_s - 0.3).abs() < 0.011, "{}", r.simulated_s);
    // Issue 22: the stop is the outcome; 0.3 s of a 1.74 Hz deck supports no verdict (it
    // was reported as static divergence).
    assert!(r.outcome.contains("controller fails_at"), "{}", r.outcome);
    assert_eq!(
        r.verdict,
        analysis::Verdict::Undetermined,
        "{}",
        r.to_text()
    );
    let text = r.to_text();
    assert!(
        text.contains("verdict          undetermined: record too short"),
        "{text}"
    );
    assert!(!text.contains("diverg"), "{text}");
    let (rec, why) = aborted(r.recording.as_ref().unwrap());
    assert!(why.contains("not finite"), "{why}");
    let last = rec.frames.last().unwrap().step;
    assert!((295..=310).contains(&last), "last frame at step {last}");
}

#[test]
fn interrupt_flag_aborts_with_a_readable_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (s, text) = load("smartbridge_ch10.ron", &["run.duration_s=3600"]);
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let h = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(100));
        f.store(true, Ordering::SeqCst);
    });
    let opts = RunOptions {
        out_dir: Some(dir.path().to_path_buf()),
        interrupt: Some(flag),
        viewer: None,
        ..Default::default()
    };
    let r = run(&s, &text, &opts).unwrap();
    h.join().unwrap();
    assert!(!r.completed);
    assert!(r.stop_reason.contains("interrupted"), "{}", r.stop_reason);
    assert!(r.simulated_s > 0.0 && r.simulated_s < 3600.0);
    let (rec, why) = aborted(r.recording.as_ref().unwrap());
    assert!(why.contains("interrupted"), "{why}");
    assert!(rec.frames.len() > 1);
}

#[test]
fn run_command_exits_non_zero_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .args(["run"])
        .arg(crate::it_sim_common::scenario_path("smartbridge_ch10.ron"))
        .arg("--out")
        .arg(dir.path())
        .args([
            "--set",
            "wind.mean_speed.0.speed_mps=1e7",
            "--set",
            "run=(duration_s: 10, safety: (threshold_mm: 1e308))",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(all.contains("numerical blow-up"), "{all}");
    let rec = dir.path().join("smartbridge_ch10.mcap");
    let (_, why) = aborted(&rec);
    assert!(why.contains("numerical blow-up"));
}

/// Issue 22: the chapter-10 deck at 10 m/s (just below flutter) gave "Fluttering" for 2 s,
/// "Neutral" for 3 s and "Decaying" from 4 s. A record shorter than six cycles of its
/// 1.74 Hz lowest mode is undetermined; a long one decays.
#[test]
fn a_short_record_gets_no_verdict() {
    for (d, want) in [
        (2.0, analysis::Verdict::Undetermined),
        (10.0, analysis::Verdict::Decaying),
    ] {
        let set = format!("run.duration_s={d}");
        let (s, text) = load("smartbridge_ch10.ron", &[set.as_str()]);
        let r = run(&s, &text, &RunOptions::default()).unwrap();
        assert_eq!(r.verdict, want, "{d} s: {}", r.to_text());
        if want == analysis::Verdict::Undetermined {
            let note = r.verdict_note.as_deref().unwrap();
            assert!(
                note.contains("cycles of the 1.74 Hz") && note.contains("needs 6"),
                "{note}"
            );
        }
    }
}

/// Issue 22: `duration_s: 1e9` started silently towards a 280 TB recording. The run is
/// refused before it starts, with the estimate, unless `--force`.
#[test]
fn a_run_whose_recording_would_not_fit_is_refused_before_it_starts() {
    let dir = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .args(["run"])
        .arg(crate::it_sim_common::scenario_path("smartbridge_ch10.ron"))
        .arg("--out")
        .arg(dir.path())
        .args(["--set", "run.duration_s=1e9"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(t0.elapsed().as_secs_f64() < 30.0);
    assert!(
        err.contains("about 64.0 TB") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written"
    );
    // The estimate against a real recording: within 10 % for a 10 s run.
    let (s, text) = load("smartbridge_ch10.ron", &[]);
    let r = run_recorded(&s, &text, dir.path());
    let bytes = std::fs::metadata(r.recording.unwrap()).unwrap().len() as f64;
    let est = rig::run::estimated_recording_bytes(&s);
    assert!(
        (est / bytes - 1.0).abs() < 0.1,
        "estimate {est} B, written {bytes} B"
    );
}

/// Issue 22: `export /etc/passwd --csv` exited 0 with a header-only table, a cut recording
/// was exported without a word, and numbers came out as `14.200000000000001`.
#[test]
fn export_refuses_non_recordings_notes_a_cut_and_writes_short_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_flutterlab");
    let export = |rec: &std::path::Path, out: &std::path::Path| {
        std::process::Command::new(bin)
            .arg("export")
            .arg(rec)
            .args(["--csv", "-o"])
            .arg(out)
            .output()
            .unwrap()
    };
    let junk = dir.path().join("passwd");
    std::fs::write(&junk, "root:x:0:0:root:/root:/bin/bash\n").unwrap();
    let o = export(&junk, &dir.path().join("j.csv"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("is not a flutterlab recording"), "{err}");
    assert!(!dir.path().join("j.csv").exists());

    let (s, text) = load("smartbridge_ch10.ron", &["run.duration_s=2"]);
    let r = run_recorded(&s, &text, dir.path());
    let rec = r.recording.unwrap();
    let csv = dir.path().join("full.csv");
    let o = export(&rec, &csv);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("401 rows") && !err.contains("cut off"),
        "{err}"
    );
    let table = std::fs::read_to_string(&csv).unwrap();
    for line in table.lines().skip(1) {
        for (k, cell) in line.split(',').enumerate().skip(1) {
            let decimals = cell.split_once('.').map_or(0, |(_, d)| d.len());
            assert!(decimals <= 4, "column {k}: `{cell}` in `{line}`");
        }
    }
    // Cut the recording in half: exported up to the cut, and said so.
    let bytes = std::fs::read(&rec).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = export(&cut, &dir.path().join("cut.csv"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("note: the recording is cut off after t = "),
        "{err}"
    );
}

/// Issue 22: a failed `--rrd` left a half-written `.mcap` without saying so. The recording
/// is closed with the reason, and the message names it.
#[test]
fn a_failed_rerun_stream_closes_the_recording_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .args(["run"])
        .arg(crate::it_sim_common::scenario_path("smartbridge_ch10.ron"))
        .arg("--out")
        .arg(dir.path())
        .args([
            "--set",
            "run.duration_s=0.2",
            "--rrd",
            "/proc/flutterlab/x.rrd",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("opening the Rerun stream"), "{err}");
    assert!(err.contains("holds no frames and says why"), "{err}");
    let mcap = dir.path().join("smartbridge_ch10.mcap");
    let (rec, why) = aborted(&mcap);
    assert!(rec.frames.is_empty());
    assert!(why.contains("Rerun stream failed"), "{why}");
}
