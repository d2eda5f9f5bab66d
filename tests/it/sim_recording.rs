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
