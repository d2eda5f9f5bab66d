//! Faults during a run (issue 8, docs/reliability.md): each one ends with a clear message,
//! its own exit code and, where a file can be written at all, a finalized recording that says
//! why the run stopped, read back three ways: the recorder's reader, `flutterlab export
//! --csv`, and the `mcap` crate's own summary reader and message stream
//! (`recorder::mcap_check`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use recorder::{EndOfData, EventKind, Recording, mcap_check, read_recording};
use rig::run::{self, RunError, RunOptions, StopKind};

const RECORDING: &str = "smartbridge_ch10.mcap";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The faulty test plugin, built by cargo in this test binary's profile and target dir.
fn faulty() -> &'static Path {
    static L: OnceLock<PathBuf> = OnceLock::new();
    L.get_or_init(|| {
        let exe = std::env::current_exe().unwrap();
        let dir = exe.parent().unwrap().parent().unwrap().to_path_buf();
        let profile = dir.file_name().unwrap().to_str().unwrap().to_string();
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cmd.current_dir(root())
            .args(["build", "-q", "--lib", "-p", "flutterlab-plugin-faulty"])
            .arg("--target-dir")
            .arg(dir.parent().unwrap());
        if profile != "debug" {
            cmd.args(["--profile", &profile]);
        }
        assert!(
            cmd.status().unwrap().success(),
            "building the faulty plugin"
        );
        dir.join(format!(
            "{}flutterlab_plugin_faulty{}",
            std::env::consts::DLL_PREFIX,
            std::env::consts::DLL_SUFFIX
        ))
    })
}

/// The ch. 10 scenario with another controller and duration.
fn scenario(controller: &str, duration_s: f64) -> String {
    let base = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    let fixed = "controller: Fixed((angles_deg: (0, 0, 0, 0, 0, 0, 0, 0))),";
    assert!(base.contains(fixed) && base.contains("run: (duration_s: 10.0)"));
    base.replace(fixed, &format!("controller: {controller},"))
        .replace(
            "run: (duration_s: 10.0)",
            &format!("run: (duration_s: {duration_s:?})"),
        )
}

/// The faulty plugin as the controller: `fault` at the first tick after 0.5 s.
fn faulty_ctl(fault: u32, extra: &str) -> String {
    format!(
        "Plugin((library: {:?}, params: {{\"fault\": {fault}.0, \"fault_time_s\": 0.5, \
         \"hang_s\": 20.0}}{extra}))",
        faulty().display().to_string()
    )
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flutterlab"))
}

struct Cli {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn cli(out: Output) -> Cli {
    Cli {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// `flutterlab run <text> --out <dir>/out` (plus `args`).
fn run_cli(dir: &Path, text: &str, args: &[&str]) -> Cli {
    let sc = dir.join("scenario.ron");
    std::fs::write(&sc, text).unwrap();
    let out = bin()
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(dir.join("out"))
        .args(args)
        .output()
        .unwrap();
    cli(out)
}

/// A finalized recording that says why: complete for the recorder's reader, an `abort`
/// event and a summary with `why` in its stop reason and `kind` as its stop kind; the
/// `mcap` crate finds the summary section and streams every message it counts;
/// `flutterlab export --csv` writes one row per frame.
fn finalized(path: &Path, why: &str, kind: &str) -> Recording {
    let rec = read_recording(path).unwrap();
    assert_eq!(rec.end, EndOfData::Complete, "{}", path.display());
    let summary = rec.summary.as_ref().expect("a summary");
    let reason = summary["stop_reason"].as_str().unwrap();
    assert!(reason.contains(why), "summary stop_reason: {reason}");
    assert_eq!(summary["stop_kind"], kind, "{summary}");
    assert_eq!(summary["completed"], false);
    let abort = rec.events.iter().find(|e| e.kind == EventKind::Abort);
    let abort = abort.expect("an abort event");
    assert!(abort.text.contains(why), "abort event: {}", abort.text);

    let m = mcap_check(path).unwrap();
    assert!(
        m.finalized,
        "the mcap crate finds no summary section: {m:?}"
    );
    assert_eq!(m.stream_error, None);
    assert_eq!(m.summary_message_count, m.streamed_total(), "{m:?}");
    assert_eq!(m.streamed["/summary"], 1);
    let deck = m.streamed.get("/deck/state").copied().unwrap_or(0);
    assert_eq!(deck, rec.frames.len() as u64);

    let csv = path.with_extension("csv");
    let out = cli(bin()
        .arg("export")
        .arg(path)
        .arg("--csv")
        .arg("-o")
        .arg(&csv)
        .output()
        .unwrap());
    assert_eq!(out.code, Some(0), "export: {}", out.stderr);
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(rows, rec.frames.len() + 1, "header + one row per frame");
    rec
}

fn last_frame_s(rec: &Recording) -> f64 {
    rec.time_s(rec.frames.last().expect("frames").step)
}

#[test]
fn plugin_panic_error_and_nan_in_step_stop_the_run_with_exit_1() {
    let _ = faulty();
    for (fault, want) in [
        (
            1,
            "step panicked (status 2) at t = 0.5050 s: panic: faulty plugin: panic as asked",
        ),
        (
            3,
            "step reported an error (status 1) at t = 0.5050 s: faulty plugin: error as asked",
        ),
        (2, "non-finite set-point NaN for flap_l4 at t = 0.5050 s"),
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let r = run_cli(tmp.path(), &scenario(&faulty_ctl(fault, ""), 2.0), &[]);
        assert_eq!(r.code, Some(1), "fault {fault}: {}", r.stderr);
        assert!(r.stdout.contains(want), "fault {fault}: {}", r.stdout);
        assert!(r.stderr.contains("(exit code 1)"), "{}", r.stderr);
        let rec = finalized(
            &tmp.path().join("out").join(RECORDING),
            want,
            "component_fault",
        );
        let t = last_frame_s(&rec);
        assert!(
            (0.49..=0.51).contains(&t),
            "frames up to the fault: last at {t} s"
        );
    }
}

#[test]
fn plugin_panic_in_create_is_refused_with_exit_2_and_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let r = run_cli(tmp.path(), &scenario(&faulty_ctl(5, ""), 2.0), &[]);
    assert_eq!(r.code, Some(2), "{}{}", r.stdout, r.stderr);
    for w in [
        "plugin `faulty`",
        "create panicked",
        "fault = 5",
        "says why",
    ] {
        assert!(r.stderr.contains(w), "`{w}` not in {}", r.stderr);
    }
    let rec = finalized(
        &tmp.path().join("out").join(RECORDING),
        "create panicked",
        "not_started",
    );
    assert!(rec.frames.is_empty());
}

#[test]
fn a_hung_plugin_step_ends_the_run_after_its_budget_with_exit_5() {
    let tmp = tempfile::tempdir().unwrap();
    let text = scenario(&faulty_ctl(6, ", step_budget_s: 1.0"), 2.0);
    let t0 = Instant::now();
    let r = run_cli(tmp.path(), &text, &[]);
    let wall = t0.elapsed();
    assert_eq!(r.code, Some(5), "{}{}", r.stdout, r.stderr);
    let want = "step at t = 0.5050 s did not return within the budget of 1 s (step_budget_s)";
    assert!(r.stdout.contains(want), "{}", r.stdout);
    // The plugin sleeps 20 s; the process ends long before (the hung thread is left behind).
    assert!(wall < Duration::from_secs(15), "took {wall:?}");
    let rec = finalized(&tmp.path().join("out").join(RECORDING), want, "hang");
    assert!((0.49..=0.51).contains(&last_frame_s(&rec)));

    // In process: `run` returns after the budget too, while the plugin's thread sleeps on.
    let s = scenarios::from_str_validated(&text, "hang.ron", &[]).unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("lib")),
        ..RunOptions::default()
    };
    let t0 = Instant::now();
    let report = run::run(&s, &text, &opts).unwrap();
    assert!(t0.elapsed() < Duration::from_secs(15), "{:?}", t0.elapsed());
    assert_eq!(report.stop_kind, StopKind::Hang);
    assert_eq!(report.stop_kind.exit_code(), 5);
    assert!(report.stop_reason.contains(want), "{}", report.stop_reason);

    // A create that hangs: refused (the run does not start) with the hang's exit code.
    let r = run_cli(
        tmp.path(),
        &scenario(&faulty_ctl(7, ", step_budget_s: 0.3"), 2.0),
        &[],
    );
    assert_eq!(r.code, Some(5), "{}{}", r.stdout, r.stderr);
    let want = "create did not return within its budget of 10 s";
    assert!(r.stderr.contains(want), "{}", r.stderr);
    finalized(&tmp.path().join("out").join(RECORDING), want, "not_started");
}

#[test]
fn the_step_budget_is_checked_and_settable_from_the_command_line() {
    let tmp = tempfile::tempdir().unwrap();
    let text = scenario(&faulty_ctl(0, ""), 2.0);
    let r = run_cli(tmp.path(), &text, &["--set", "controller.step_budget_s=-1"]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("controller.step_budget_s"),
        "{}",
        r.stderr
    );
    // 0: no budget (calls on the simulation thread); a healthy plugin completes either way.
    for b in ["0", "0.5"] {
        let set = format!("controller.step_budget_s={b}");
        let r = run_cli(tmp.path(), &text, &["--set", &set]);
        assert_eq!(r.code, Some(0), "budget {b}: {}", r.stderr);
    }
}

#[test]
fn a_numerical_blow_up_stops_the_run_with_exit_3() {
    let tmp = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    let r = run_cli(
        tmp.path(),
        &base,
        &[
            "--set",
            "wind.mean_speed.0.speed_mps=1e7",
            "--set",
            "run=(duration_s: 10, safety: (threshold_mm: 1e308))",
        ],
    );
    assert_eq!(r.code, Some(3), "{}{}", r.stdout, r.stderr);
    let want = "numerical blow-up: state";
    assert!(
        r.stdout.contains(want) && r.stderr.contains(want),
        "{}",
        r.stderr
    );
    let rec = finalized(&tmp.path().join("out").join(RECORDING), want, "numerical");
    assert!(!rec.frames.is_empty());
}

#[test]
fn a_full_disk_at_the_start_is_an_output_error_with_exit_4() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // Every write to /dev/full fails with ENOSPC.
    std::os::unix::fs::symlink("/dev/full", out.join(RECORDING)).unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    let r = run_cli(tmp.path(), &base, &["--set", "run.duration_s=1"]);
    assert_eq!(r.code, Some(4), "{}{}", r.stdout, r.stderr);
    for w in [
        "cannot create the recording",
        RECORDING,
        "No space left on device",
    ] {
        assert!(r.stderr.contains(w), "`{w}` not in {}", r.stderr);
    }
}

#[test]
fn a_disk_that_fills_during_the_run_stops_it_with_exit_4_and_a_readable_prefix() {
    // A file size limit (EFBIG past 256 KiB, SIGXFSZ ignored) is a disk that fills up
    // part-way through the run; a full 10 s recording is about 1 MB.
    let tmp = tempfile::tempdir().unwrap();
    let sc = tmp.path().join("scenario.ron");
    std::fs::copy(root().join("scenarios/smartbridge_ch10.ron"), &sc).unwrap();
    let out = tmp.path().join("out");
    let script = "ulimit -f 512; trap '' XFSZ; exec \"$0\" run \"$1\" --out \"$2\"";
    let r = cli(Command::new("bash")
        .args(["-c", script, env!("CARGO_BIN_EXE_flutterlab")])
        .arg(&sc)
        .arg(&out)
        .output()
        .unwrap());
    assert_eq!(r.code, Some(4), "{}{}", r.stdout, r.stderr);
    for w in [
        "the recording could not be written",
        "File too large",
        RECORDING,
    ] {
        assert!(r.stderr.contains(w), "`{w}` not in {}", r.stderr);
    }
    let path = out.join(RECORDING);
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size <= 512 * 1024, "{size} bytes");
    // What reached the disk reads back: the header and the frames of the complete chunks.
    let rec = read_recording(&path).unwrap();
    assert!(
        matches!(rec.end, EndOfData::Truncated { .. }),
        "{:?}",
        rec.end
    );
    assert_eq!(rec.header.name, "smartbridge_ch10");
    assert!(rec.frames.len() > 100, "{} frames", rec.frames.len());
    assert!(last_frame_s(&rec) < 10.0);
    let m = mcap_check(&path).unwrap();
    assert!(!m.finalized && m.stream_error.is_some(), "{m:?}");
    assert!(
        m.streamed["/deck/state"] >= rec.frames.len() as u64,
        "{m:?}"
    );
}

#[test]
fn unwritable_output_is_an_output_error_with_exit_4() {
    let tmp = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    // The output folder below a regular file.
    let file = tmp.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let sc = tmp.path().join("s.ron");
    std::fs::write(&sc, &base).unwrap();
    let run_to = |out: &Path| {
        cli(bin()
            .arg("run")
            .arg(&sc)
            .arg("--out")
            .arg(out)
            .args(["--set", "run.duration_s=1"])
            .output()
            .unwrap())
    };
    let r = run_to(&file.join("out"));
    assert_eq!(r.code, Some(4), "{}", r.stderr);
    assert!(
        r.stderr.contains("cannot create the output folder") && r.stderr.contains("a_file/out"),
        "{}",
        r.stderr
    );
    // The recording's path taken by a folder.
    let taken = tmp.path().join("taken");
    std::fs::create_dir_all(taken.join(RECORDING)).unwrap();
    let r = run_to(&taken);
    assert_eq!(r.code, Some(4), "{}", r.stderr);
    assert!(
        r.stderr.contains("cannot create the recording") && r.stderr.contains("Is a directory"),
        "{}",
        r.stderr
    );
    // A read-only folder (only meaningful when not root: root writes anyway).
    let ro = tmp.path().join("ro");
    std::fs::create_dir_all(&ro).unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm).unwrap();
    if std::fs::write(ro.join("probe"), "x").is_err() {
        let r = run_to(&ro);
        assert_eq!(r.code, Some(4), "{}", r.stderr);
        assert!(r.stderr.contains("Permission denied"), "{}", r.stderr);
    }
}

#[test]
fn an_output_error_from_the_library_is_a_typed_run_error() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    let s = scenarios::from_str_validated(&text, "s.ron", &[]).unwrap();
    let opts = RunOptions {
        out_dir: Some(file.join("out")),
        ..RunOptions::default()
    };
    let e = run::run(&s, &text, &opts).unwrap_err();
    assert!(
        matches!(&e, rig::RigError::Run(RunError::Output { .. })),
        "{e}"
    );
    assert_eq!(run::error_exit_code(&e), 4);
    // wrapped by a caller's context, the exit code is still found
    let wrapped = anyhow::Error::new(e).context("a caller");
    assert_eq!(run::error_exit_code(wrapped.as_ref()), 4);
}

#[test]
fn ctrl_c_ends_the_run_with_exit_130_and_a_finalized_recording() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = tmp.path().join("long.ron");
    let base = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    std::fs::write(&sc, base.replace("duration_s: 10.0", "duration_s: 3600.0")).unwrap();
    let out = tmp.path().join("out");
    let child = bin()
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is under way: the file grows past its header (a chunk of frames).
    let path = out.join(RECORDING);
    let size = || std::fs::metadata(&path).map_or(0, |m| m.len());
    let t0 = Instant::now();
    let wait = |cond: &dyn Fn() -> bool| {
        while !cond() {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the run did not start"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    wait(&|| size() > 0);
    std::thread::sleep(Duration::from_millis(200));
    let header = size();
    wait(&|| size() > header);
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let r = cli(child.wait_with_output().unwrap());
    assert_eq!(r.code, Some(130), "{}{}", r.stdout, r.stderr);
    let want = "interrupted (Ctrl-C) at t =";
    assert!(r.stdout.contains(want), "{}", r.stdout);
    let rec = finalized(&path, want, "interrupted");
    let t = last_frame_s(&rec);
    assert!(t > 0.0 && t < 3600.0, "{t}");
}
