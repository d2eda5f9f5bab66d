//! Controller plugins end to end: the plugin cdylibs are built by cargo (same profile and
//! target dir as this test binary), the C plugin and two broken libraries by `cc`; runs
//! go through `rig::run` and the `flutterlab` binary.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use recorder::{EndOfData, Recording, read_recording};
use rig::plugin_check::{self, CheckOptions};
use rig::run::{self, RunOptions, RunReport};
use scenarios::schema::Scenario;

struct Libs {
    decentralized: PathBuf,
    faulty: PathBuf,
    template: PathBuf,
    scheduled: PathBuf,
    c_example: PathBuf,
    wrong_abi: PathBuf,
    no_symbol: PathBuf,
}

fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cc(args: &[&str]) {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let st = Command::new(&cc).args(args).status().expect("running cc");
    assert!(st.success(), "{cc} {args:?} failed");
}

fn libs() -> &'static Libs {
    static L: OnceLock<Libs> = OnceLock::new();
    L.get_or_init(|| {
        let dir = profile_dir();
        let profile = dir.file_name().unwrap().to_str().unwrap().to_string();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(root()).args(["build", "-q", "--lib"]);
        for p in ["decentralized", "faulty", "template", "scheduled"] {
            cmd.args(["-p", &format!("flutterlab-plugin-{p}")]);
        }
        cmd.arg("--target-dir").arg(dir.parent().unwrap());
        if profile != "debug" {
            cmd.args(["--profile", &profile]);
        }
        assert!(cmd.status().unwrap().success(), "building the plugins");
        let so = |n: &str| {
            dir.join(format!(
                "{}flutterlab_plugin_{n}{}",
                std::env::consts::DLL_PREFIX,
                std::env::consts::DLL_SUFFIX
            ))
        };
        let out = dir.join("plugin-tests-root");
        std::fs::create_dir_all(&out).unwrap();
        let s = |p: &Path| p.to_str().unwrap().to_string();
        let inc = format!("-I{}", s(&root().join("plugins/abi/include")));
        let src = s(&root().join("plugins/c_example/pitch_delay.c"));
        let c_example = out.join("libpitch_delay_c.so");
        let wrong_abi = out.join("libpitch_delay_c_abi99.so");
        let no_symbol = out.join("libno_symbol.so");
        cc(&[
            "-shared",
            "-fPIC",
            "-O1",
            &inc,
            &src,
            "-o",
            &s(&c_example),
            "-lm",
        ]);
        cc(&[
            "-shared",
            "-fPIC",
            "-O1",
            &inc,
            "-DFL_PLUGIN_REPORTED_ABI=99",
            &src,
            "-o",
            &s(&wrong_abi),
            "-lm",
        ]);
        let none_src = out.join("no_symbol.c");
        std::fs::write(&none_src, "int not_a_plugin(void) { return 42; }\n").unwrap();
        cc(&["-shared", "-fPIC", &s(&none_src), "-o", &s(&no_symbol)]);
        Libs {
            decentralized: so("decentralized"),
            faulty: so("faulty"),
            template: so("template"),
            scheduled: so("scheduled"),
            c_example,
            wrong_abi,
            no_symbol,
        }
    })
}

const BASE_CONTROLLER: &str = "controller: Fixed((angles_deg: (0, 0, 0, 0, 0, 0, 0, 0))),";

/// The ch. 10 scenario with another controller and duration.
fn scenario_text(controller: &str, duration_s: f64) -> String {
    let base = std::fs::read_to_string(root().join("scenarios/smartbridge_ch10.ron")).unwrap();
    assert!(base.contains(BASE_CONTROLLER));
    assert!(base.contains("run: (duration_s: 10.0)"));
    base.replace(BASE_CONTROLLER, &format!("controller: {controller},"))
        .replace(
            "run: (duration_s: 10.0)",
            &format!("run: (duration_s: {duration_s:?})"),
        )
}

fn load(text: &str) -> Result<Scenario, String> {
    scenarios::from_str_validated(text, "test.ron", &[]).map_err(|e| e.to_string())
}

fn run_to(text: &str, dir: &Path) -> (RunReport, Recording) {
    let s = load(text).unwrap();
    let opts = RunOptions {
        out_dir: Some(dir.to_path_buf()),
        interrupt: None,
        viewer: None,
        ..Default::default()
    };
    let report = run::run(&s, text, &opts).unwrap();
    let rec = read_recording(report.recording.as_ref().unwrap()).unwrap();
    (report, rec)
}

fn plugin_ctl(lib: &Path, params: &str) -> String {
    format!(
        "Plugin((library: {:?}, params: {{{params}}}))",
        lib.display().to_string()
    )
}

const T14_3_LOCAL: &str = "AmplitudePhase((input: LocalHeave, \
    leading: Some((gain: RadPerM(6.0), timing: Delay(delay_s: 0.030))), \
    trailing: Some((gain: RadPerM(6.0), timing: Delay(delay_s: 0.295)))))";

fn assert_same_frames(a: &Recording, b: &Recording) {
    assert!(a.frames.len() > 100, "{} frames", a.frames.len());
    assert_eq!(a.frames.len(), b.frames.len());
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        assert_eq!(fa, fb, "frame at step {}", fa.step);
    }
    assert_eq!(a.events, b.events);
    assert_eq!(a.end, EndOfData::Complete);
    assert_eq!(b.end, EndOfData::Complete);
}

#[test]
fn decentralized_plugin_gives_the_same_recorded_frames_as_the_builtin() {
    let tmp = tempfile::tempdir().unwrap();
    let (rb, builtin) = run_to(
        &scenario_text(T14_3_LOCAL, 2.0),
        &tmp.path().join("builtin"),
    );
    let (rp, plugin) = run_to(
        &scenario_text(&plugin_ctl(&libs().decentralized, ""), 2.0),
        &tmp.path().join("plugin"),
    );
    assert!(rb.completed && rp.completed);
    assert_same_frames(&builtin, &plugin);
    // The law acted (flaps moved by several degrees), so the comparison is not trivial.
    assert!(rp.peak_flap_deg > 1.0, "peak flap {} deg", rp.peak_flap_deg);
    assert_eq!(rb.peak_h_mm, rp.peak_h_mm);
    // The files differ only by the recorded scenario text (the controller line).
    assert_ne!(builtin.header.text, plugin.header.text);
}

#[test]
fn c_plugin_runs_and_matches_the_builtin_pitch_law() {
    let tmp = tempfile::tempdir().unwrap();
    let builtin_ctl = "AmplitudePhase((input: Pitch, leading: None, \
        trailing: Some((gain: RadPerRad(1.2), timing: Delay(delay_s: 0.135)))))";
    let (rb, builtin) = run_to(&scenario_text(builtin_ctl, 2.0), &tmp.path().join("b"));
    let (rc, c) = run_to(
        &scenario_text(
            &plugin_ctl(&libs().c_example, "\"gain_rad_per_rad\": 1.2"),
            2.0,
        ),
        &tmp.path().join("c"),
    );
    assert!(rb.completed && rc.completed);
    assert_same_frames(&builtin, &c);
    assert!(rc.peak_flap_deg > 0.1, "peak flap {} deg", rc.peak_flap_deg);
}

#[test]
fn two_plugin_runs_in_parallel_threads_stay_independent() {
    // Two instances of one library, different gains, in parallel: each run equals the
    // built-in run with its gain.
    let tmp = tempfile::tempdir().unwrap();
    let gains = [3.0, 9.0];
    let runs: Vec<(Recording, Recording)> = std::thread::scope(|s| {
        let hs: Vec<_> = gains
            .iter()
            .map(|g| {
                let dir = tmp.path().join(format!("g{g}"));
                s.spawn(move || {
                    let p = plugin_ctl(
                        &libs().decentralized,
                        &format!(
                            "\"gain_leading_rad_per_m\": {g:?}, \"gain_trailing_rad_per_m\": {g:?}"
                        ),
                    );
                    let b = T14_3_LOCAL.replace("RadPerM(6.0)", &format!("RadPerM({g:?})"));
                    let (_, rp) = run_to(&scenario_text(&p, 1.0), &dir.join("p"));
                    let (_, rb) = run_to(&scenario_text(&b, 1.0), &dir.join("b"));
                    (rp, rb)
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (rp, rb) in &runs {
        assert_same_frames(rb, rp);
    }
    assert_ne!(
        runs[0].0.frames.last().unwrap().flaps,
        runs[1].0.frames.last().unwrap().flaps
    );
}

fn fault_run(fault: u32, dir: &Path) -> (RunReport, Recording) {
    let ctl = plugin_ctl(
        &libs().faulty,
        &format!("\"fault\": {fault}.0, \"fault_time_s\": 0.5"),
    );
    run_to(&scenario_text(&ctl, 2.0), dir)
}

#[test]
fn plugin_faults_stop_the_run_with_a_named_error_and_a_readable_recording() {
    let tmp = tempfile::tempdir().unwrap();
    for (fault, want) in [
        (1, "panicked (status 2)"),
        (2, "non-finite set-point NaN for flap_l4"),
        (3, "reported an error (status 1)"),
        (4, "set-point 60.000° for flap_t2"),
    ] {
        let (r, rec) = fault_run(fault, &tmp.path().join(format!("f{fault}")));
        assert!(!r.completed, "fault {fault}");
        assert!(
            r.stop_reason.contains("plugin `faulty` 0.1.0"),
            "{}",
            r.stop_reason
        );
        assert!(r.stop_reason.contains(want), "{}", r.stop_reason);
        assert!(r.stop_reason.contains("t = 0.5050 s"), "{}", r.stop_reason);
        // Stopped at the faulty tick, 0.505 s, recording readable up to there.
        assert!((r.simulated_s - 0.505).abs() < 0.006, "{}", r.simulated_s);
        let last = rec.frames.last().unwrap();
        let t_last = rec.time_s(last.step);
        assert!(t_last > 0.49 && t_last <= 0.51, "last frame at {t_last} s");
        assert!(rec.summary.is_some(), "summary written");
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flutterlab"))
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn the_cli_survives_plugin_faults_and_exits_non_zero() {
    let _ = libs();
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A panic inside the plugin: the run stops, exit 1, the recording is there.
    let panic = write(
        d,
        "panic.ron",
        &scenario_text(&plugin_ctl(&libs().faulty, "\"fault\": 1.0"), 2.0),
    );
    let out = bin()
        .arg("run")
        .arg(&panic)
        .arg("--out")
        .arg(d.join("out"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("plugin `faulty`") && stdout.contains("panicked"),
        "{stdout}"
    );
    let rec = read_recording(d.join("out/smartbridge_ch10.mcap")).unwrap();
    assert!(!rec.frames.is_empty());

    // Load-time errors: exit 2 with their own messages, before any run.
    let cases = [
        (
            "abi.ron",
            plugin_ctl(&libs().wrong_abi, ""),
            vec!["ABI version mismatch", "ABI version 99", "ABI version 1"],
        ),
        (
            "nosym.ron",
            plugin_ctl(&libs().no_symbol, ""),
            vec!["missing symbol `flutterlab_plugin_descriptor`"],
        ),
        (
            "param.ron",
            plugin_ctl(&libs().decentralized, "\"gian\": 6.0"),
            vec!["controller.params.gian", "gain_leading_rad_per_m"],
        ),
        (
            "range.ron",
            plugin_ctl(&libs().decentralized, "\"delay_leading_s\": -1.0"),
            vec!["controller.params.delay_leading_s", "[0, 10]"],
        ),
    ];
    for (name, ctl, wants) in cases {
        let p = write(d, name, &scenario_text(&ctl, 2.0));
        let out = bin()
            .arg("run")
            .arg(&p)
            .arg("--out")
            .arg(d.join("o2"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        for w in wants {
            assert!(stderr.contains(w), "{name}: `{w}` not in {stderr}");
        }
    }
}

#[test]
fn plugin_check_prints_the_manifest_and_runs_two_seconds() {
    let r = plugin_check::check(&libs().template, &CheckOptions::default()).unwrap();
    assert_eq!(r.manifest.name, "template");
    assert_eq!(r.manifest.abi_version, flutterlab_abi_version());
    assert!(r.ok(), "{}", r.to_text());
    assert!((r.run.simulated_s - rig::plugin_check::DEFAULT_CHECK_DURATION_S).abs() < 1e-9);
    let text = r.to_text();
    assert!(
        text.contains("gain_rad_per_rad") && text.contains("ABI version 1"),
        "{text}"
    );
    assert!(text.contains("plugin check: OK"), "{text}");

    // The scheduled law (not a built-in): at 10 m/s A(U) = 4/3 with the default schedule.
    let r = plugin_check::check(&libs().scheduled, &CheckOptions::default()).unwrap();
    assert!(r.ok(), "{}", r.to_text());
    assert!(r.run.peak_flap_deg > 0.1, "{}", r.to_text());

    // A faulty plugin fails the check, a wrong ABI is an error.
    let mut o = CheckOptions::default();
    o.params.insert("fault".into(), 2.0);
    let r = plugin_check::check(&libs().faulty, &o).unwrap();
    assert!(!r.ok() && r.to_text().contains("FAILED"));
    let e = plugin_check::check(&libs().wrong_abi, &CheckOptions::default()).unwrap_err();
    assert!(e.to_string().contains("ABI version 99"), "{e}");
}

fn flutterlab_abi_version() -> u32 {
    controllers::plugin::ABI_VERSION
}
