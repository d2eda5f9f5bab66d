//! The plugin host against real plugin libraries: the example plugins are built by running
//! cargo (same profile, same target dir as this test binary), the C example and two broken
//! libraries by `cc`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use controllers::plugin::{PluginConfig, PluginError, load_library};
use controllers::{
    AmplitudePhaseConfig, BoardInputs, ControlError, Controller, ControllerConfig, EdgeLaw, Gain,
    LawInput, Sections, Timing,
};
use flutterlab_plugin_abi as abi;

const TICK_S: f64 = 0.005;

struct Libs {
    decentralized: PathBuf,
    faulty: PathBuf,
    c_example: PathBuf,
    wrong_abi: PathBuf,
    no_symbol: PathBuf,
    layout_exe: PathBuf,
}

/// target/<profile> of this test binary (target/<profile>/deps/plugin_host-…).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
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
        cmd.current_dir(workspace_root()).args([
            "build",
            "-q",
            "-p",
            "flutterlab-plugin-decentralized",
            "-p",
            "flutterlab-plugin-faulty",
            "--lib",
        ]);
        cmd.arg("--target-dir").arg(dir.parent().unwrap());
        if profile != "debug" {
            cmd.args(["--profile", &profile]);
        }
        assert!(cmd.status().unwrap().success(), "building the plugins");
        let so = |n: &str| {
            dir.join(format!(
                "{}{n}{}",
                std::env::consts::DLL_PREFIX,
                std::env::consts::DLL_SUFFIX
            ))
        };
        let out = dir.join("plugin-tests-controllers");
        std::fs::create_dir_all(&out).unwrap();
        let root = workspace_root();
        let inc = root.join("plugins/abi/include");
        let src = root.join("plugins/c_example/pitch_delay.c");
        let s = |p: &Path| p.to_str().unwrap().to_string();
        let c_example = out.join("libpitch_delay_c.so");
        let wrong_abi = out.join("libpitch_delay_c_abi99.so");
        let no_symbol = out.join("libno_symbol.so");
        let layout_exe = out.join("layout");
        let inc_arg = format!("-I{}", s(&inc));
        for (lib, extra) in [
            (&c_example, None),
            (&wrong_abi, Some("-DFL_PLUGIN_REPORTED_ABI=99")),
        ] {
            let mut a = vec!["-shared", "-fPIC", "-O1", &inc_arg];
            if let Some(e) = extra {
                a.push(e);
            }
            let (src_s, lib_s) = (s(&src), s(lib));
            a.extend([src_s.as_str(), "-o", lib_s.as_str(), "-lm"]);
            cc(&a);
        }
        let none_src = out.join("no_symbol.c");
        std::fs::write(&none_src, "int not_a_plugin(void) { return 42; }\n").unwrap();
        cc(&["-shared", "-fPIC", &s(&none_src), "-o", &s(&no_symbol)]);
        let layout_src = root.join("plugins/c_example/layout.c");
        cc(&[&inc_arg, &s(&layout_src), "-o", &s(&layout_exe)]);
        Libs {
            decentralized: so("flutterlab_plugin_decentralized"),
            faulty: so("flutterlab_plugin_faulty"),
            c_example,
            wrong_abi,
            no_symbol,
            layout_exe,
        }
    })
}

fn plugin(lib: &Path, params: &[(&str, f64)]) -> PluginConfig {
    PluginConfig {
        library: lib.to_path_buf(),
        params: params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        setpoint_limit_deg: 30.0,
        step_budget_s: controllers::plugin::DEFAULT_STEP_BUDGET_S,
    }
}

fn local_heave_builtin(gl: f64, gt: f64, dl: f64, dt: f64) -> Box<dyn Controller> {
    let law = |gain, d| EdgeLaw {
        gain: Gain::RadPerM(gain),
        timing: Timing::Delay { delay_s: d },
    };
    ControllerConfig::AmplitudePhase(AmplitudePhaseConfig {
        input: LawInput::LocalHeave,
        leading: Some(law(gl, dl)),
        trailing: Some(law(gt, dt)),
        sections: Sections::All,
        heave_positive: Default::default(),
        limit_deg: 30.0,
    })
    .build(TICK_S)
    .unwrap()
}

/// A deterministic input sequence with distinct local heaves and a large excursion (to hit
/// the clamp).
fn inputs(k: usize) -> BoardInputs {
    let t = k as f64 * TICK_S;
    let h = 0.02 * (10.9 * t).sin() * (1.0 + t);
    let b = 0.01 * (7.3 * t).cos();
    let y = [-0.3, -0.1, 0.1, 0.3];
    BoardInputs {
        t_s: t,
        h_m: h,
        alpha_rad: 0.05 * (12.9 * t).sin(),
        beta_rad: b,
        local_heave_m: y.map(|yj| h + yj * b),
        wind_mps: 10.0,
        ..Default::default()
    }
}

#[test]
#[expect(
    clippy::too_many_lines,
    reason = "one comparison per field of the C header"
)]
fn header_layout_matches_the_rust_abi() {
    let out = Command::new(&libs().layout_exe).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    use std::mem::{offset_of, size_of};
    let want: Vec<(String, usize)> = vec![
        ("FlBoardInputs".into(), size_of::<abi::FlBoardInputs>()),
        ("FlFlapSetpoints".into(), size_of::<abi::FlFlapSetpoints>()),
        ("FlParamSpec".into(), size_of::<abi::FlParamSpec>()),
        (
            "FlPluginDescriptor".into(),
            size_of::<abi::FlPluginDescriptor>(),
        ),
        (
            "FlBoardInputs.lasers_mm".into(),
            offset_of!(abi::FlBoardInputs, lasers_mm),
        ),
        (
            "FlBoardInputs.h_m".into(),
            offset_of!(abi::FlBoardInputs, h_m),
        ),
        (
            "FlBoardInputs.alpha_rad".into(),
            offset_of!(abi::FlBoardInputs, alpha_rad),
        ),
        (
            "FlBoardInputs.beta_rad".into(),
            offset_of!(abi::FlBoardInputs, beta_rad),
        ),
        (
            "FlBoardInputs.local_heave_m".into(),
            offset_of!(abi::FlBoardInputs, local_heave_m),
        ),
        (
            "FlBoardInputs.flap_angle_rad".into(),
            offset_of!(abi::FlBoardInputs, flap_angle_rad),
        ),
        (
            "FlBoardInputs.motor_current_a".into(),
            offset_of!(abi::FlBoardInputs, motor_current_a),
        ),
        (
            "FlBoardInputs.wind_mps".into(),
            offset_of!(abi::FlBoardInputs, wind_mps),
        ),
        (
            "FlParamSpec.unit".into(),
            offset_of!(abi::FlParamSpec, unit),
        ),
        (
            "FlParamSpec.description".into(),
            offset_of!(abi::FlParamSpec, description),
        ),
        (
            "FlParamSpec.default_value".into(),
            offset_of!(abi::FlParamSpec, default_value),
        ),
        ("FlParamSpec.min".into(), offset_of!(abi::FlParamSpec, min)),
        ("FlParamSpec.max".into(), offset_of!(abi::FlParamSpec, max)),
        (
            "FlPluginDescriptor.struct_size".into(),
            offset_of!(abi::FlPluginDescriptor, struct_size),
        ),
        (
            "FlPluginDescriptor.board_inputs_size".into(),
            offset_of!(abi::FlPluginDescriptor, board_inputs_size),
        ),
        (
            "FlPluginDescriptor.setpoints_size".into(),
            offset_of!(abi::FlPluginDescriptor, setpoints_size),
        ),
        (
            "FlPluginDescriptor.name".into(),
            offset_of!(abi::FlPluginDescriptor, name),
        ),
        (
            "FlPluginDescriptor.version".into(),
            offset_of!(abi::FlPluginDescriptor, version),
        ),
        (
            "FlPluginDescriptor.description".into(),
            offset_of!(abi::FlPluginDescriptor, description),
        ),
        (
            "FlPluginDescriptor.n_params".into(),
            offset_of!(abi::FlPluginDescriptor, n_params),
        ),
        (
            "FlPluginDescriptor.params".into(),
            offset_of!(abi::FlPluginDescriptor, params),
        ),
        (
            "FlPluginDescriptor.create".into(),
            offset_of!(abi::FlPluginDescriptor, create),
        ),
        (
            "FlPluginDescriptor.step".into(),
            offset_of!(abi::FlPluginDescriptor, step),
        ),
        (
            "FlPluginDescriptor.reset".into(),
            offset_of!(abi::FlPluginDescriptor, reset),
        ),
        (
            "FlPluginDescriptor.destroy".into(),
            offset_of!(abi::FlPluginDescriptor, destroy),
        ),
    ];
    let got: Vec<(String, usize)> = text
        .lines()
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').unwrap();
            (k.to_string(), v.parse().unwrap())
        })
        .collect();
    assert_eq!(got, want);
    // And the host's own data structs have the ABI's size (copied field by field).
    assert_eq!(size_of::<BoardInputs>(), size_of::<abi::FlBoardInputs>());
    assert_eq!(
        size_of::<controllers::FlapSetpoints>(),
        size_of::<abi::FlFlapSetpoints>()
    );
}

#[test]
fn manifest_is_read_and_parameters_are_checked_by_name_and_range() {
    let lib = load_library(&libs().decentralized).unwrap();
    let m = lib.manifest();
    assert_eq!(m.name, "decentralized");
    assert_eq!(m.abi_version, abi::ABI_VERSION);
    let names: Vec<&str> = m.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names[..4],
        [
            "gain_leading_rad_per_m",
            "delay_leading_s",
            "gain_trailing_rad_per_m",
            "delay_trailing_s"
        ]
    );
    assert_eq!(m.params[1].unit, "s");
    assert_eq!(m.params[3].default_value, 0.295);
    // Loaded once: the same Arc.
    let again = load_library(&libs().decentralized).unwrap();
    assert!(std::sync::Arc::ptr_eq(&lib, &again));

    let bad = plugin(
        &libs().decentralized,
        &[("gian_leading_rad_per_m", 6.0), ("delay_trailing_s", 20.0)],
    );
    let issues = bad.check();
    let fields: Vec<&str> = issues.iter().map(|i| i.field.as_str()).collect();
    assert_eq!(
        fields,
        ["params.gian_leading_rad_per_m", "params.delay_trailing_s"],
        "{issues:?}"
    );
    assert!(
        issues[0].message.contains("gain_leading_rad_per_m"),
        "lists the known names"
    );
    assert!(
        issues[1].message.contains("[0, 10]"),
        "{}",
        issues[1].message
    );
    // Through the enum: build refuses before creating anything.
    let cfg = ControllerConfig::Plugin(bad);
    assert!(matches!(cfg.build(TICK_S), Err(ControlError::InvalidConfig(v)) if v.len() == 2));
    let mut nan = BTreeMap::new();
    nan.insert("gain_leading_rad_per_m".to_string(), f64::NAN);
    let cfg = PluginConfig {
        params: nan,
        ..plugin(&libs().decentralized, &[])
    };
    assert_eq!(cfg.check()[0].field, "params.gain_leading_rad_per_m");
}

#[test]
fn decentralized_plugin_steps_exactly_like_the_builtin_and_instances_are_independent() {
    // Two plugin instances of one library with different parameters, stepped alternately,
    // each against its own built-in twin: bit-identical set-points.
    let p1 = ControllerConfig::Plugin(plugin(&libs().decentralized, &[]));
    let p2 = ControllerConfig::Plugin(plugin(
        &libs().decentralized,
        &[
            ("gain_leading_rad_per_m", 20.0),
            ("delay_leading_s", 0.0),
            ("gain_trailing_rad_per_m", -3.0),
            ("delay_trailing_s", 0.1),
        ],
    ));
    let mut a = p1.build(TICK_S).unwrap();
    let mut b = p2.build(TICK_S).unwrap();
    let mut a_ref = local_heave_builtin(6.0, 6.0, 0.030, 0.295);
    let mut b_ref = local_heave_builtin(20.0, -3.0, 0.0, 0.1);
    let mut clamped = 0;
    let mut differ = 0;
    for k in 0..600 {
        let inp = inputs(k);
        let ya = a.step(&inp).unwrap();
        let yb = b.step(&inp).unwrap();
        assert_eq!(ya, a_ref.step(&inp).unwrap(), "instance 1, tick {k}");
        assert_eq!(yb, b_ref.step(&inp).unwrap(), "instance 2, tick {k}");
        clamped += yb
            .rad
            .iter()
            .filter(|v| v.abs() == 30f64.to_radians())
            .count();
        differ += usize::from(ya != yb);
    }
    assert!(clamped > 0, "the clamp was exercised");
    assert!(differ > 500, "the two instances differ ({differ} ticks)");
    // Reset empties the delay lines like the built-in's.
    a.reset();
    a_ref.reset();
    for k in 0..100 {
        assert_eq!(a.step(&inputs(k)).unwrap(), a_ref.step(&inputs(k)).unwrap());
    }
}

#[test]
fn instances_run_in_parallel_threads() {
    let gains = [2.0, 6.0, 12.0, 30.0];
    std::thread::scope(|s| {
        for g in gains {
            s.spawn(move || {
                let cfg = ControllerConfig::Plugin(plugin(
                    &libs().decentralized,
                    &[
                        ("gain_leading_rad_per_m", g),
                        ("gain_trailing_rad_per_m", g),
                    ],
                ));
                let mut c = cfg.build(TICK_S).unwrap();
                let mut r = local_heave_builtin(g, g, 0.030, 0.295);
                for k in 0..2000 {
                    assert_eq!(c.step(&inputs(k)).unwrap(), r.step(&inputs(k)).unwrap());
                }
            });
        }
    });
}

#[test]
fn c_plugin_matches_the_builtin_pitch_law() {
    let m = load_library(&libs().c_example).unwrap().manifest().clone();
    assert_eq!(m.name, "pitch-delay-c");
    assert_eq!(m.params.len(), 5);
    let cfg = ControllerConfig::Plugin(plugin(
        &libs().c_example,
        &[("leading_on", 1.0), ("gain_rad_per_rad", 8.0)],
    ));
    let mut c = cfg.build(TICK_S).unwrap();
    let law = EdgeLaw {
        gain: Gain::RadPerRad(8.0),
        timing: Timing::Delay { delay_s: 0.135 },
    };
    let mut r = ControllerConfig::AmplitudePhase(AmplitudePhaseConfig {
        input: LawInput::Pitch,
        leading: Some(law),
        trailing: Some(law),
        sections: Sections::All,
        heave_positive: Default::default(),
        limit_deg: 30.0,
    })
    .build(TICK_S)
    .unwrap();
    for k in 0..400 {
        assert_eq!(
            c.step(&inputs(k)).unwrap(),
            r.step(&inputs(k)).unwrap(),
            "tick {k}"
        );
    }
}

#[test]
fn wrong_abi_and_missing_symbol_are_refused_with_their_own_errors() {
    match load_library(&libs().wrong_abi) {
        Err(
            e @ PluginError::AbiMismatch {
                found: 99,
                expected: 1,
                ..
            },
        ) => {
            let t = e.to_string();
            assert!(
                t.contains("ABI version 99") && t.contains("ABI version 1"),
                "{t}"
            );
        }
        other => panic!("expected an ABI mismatch, got {other:?}"),
    }
    match load_library(&libs().no_symbol) {
        Err(e @ PluginError::MissingSymbol { .. }) => {
            assert!(
                e.to_string().contains("flutterlab_plugin_descriptor"),
                "{e}"
            );
        }
        other => panic!("expected a missing symbol, got {other:?}"),
    }
    match load_library(Path::new("/nonexistent/libnothing.so")) {
        Err(PluginError::Open { .. }) => {}
        other => panic!("expected an open error, got {other:?}"),
    }
    // As a scenario check: the issue is at `library`.
    let issues = plugin(&libs().wrong_abi, &[]).check();
    assert_eq!(issues.len(), 1);
    assert_eq!(issues[0].field, "library");
}

fn run_faulty(fault: f64) -> (usize, ControlError, String) {
    let cfg = ControllerConfig::Plugin(plugin(
        &libs().faulty,
        &[("fault", fault), ("fault_time_s", 0.5)],
    ));
    let mut c = cfg.build(TICK_S).unwrap();
    let name = c.name().to_string();
    for k in 0..400 {
        if let Err(e) = c.step(&inputs(k)) {
            // Not called again after a fault.
            let again = c.step(&inputs(k + 1)).unwrap_err().to_string();
            assert!(again.contains("earlier fault"), "{again}");
            return (k, e, name);
        }
    }
    panic!("fault {fault} did not fail");
}

#[test]
fn faults_are_caught_and_named() {
    // t = k · 5 ms > 0.5 s first at k = 101.
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let cases = [
        (1.0, "panicked (status 2)"),
        (2.0, "non-finite set-point NaN for flap_l4"),
        (3.0, "reported an error (status 1)"),
        (4.0, "set-point 60.000° for flap_t2"),
    ];
    let mut results = Vec::new();
    for (fault, want) in cases {
        results.push((run_faulty(fault), want));
    }
    std::panic::set_hook(prev);
    for ((k, e, name), want) in results {
        let text = e.to_string();
        assert_eq!(k, 101, "{text}");
        assert!(name.starts_with("plugin `faulty` 0.1.0"), "{name}");
        assert!(text.contains(&name), "names the plugin: {text}");
        assert!(text.contains(want), "{text}");
        assert!(text.contains("t = 0.5050 s"), "{text}");
    }
    // A panic in create is an error of build.
    let cfg = ControllerConfig::Plugin(plugin(&libs().faulty, &[("fault", 5.0)]));
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = cfg.build(TICK_S);
    std::panic::set_hook(prev);
    let e = r.err().expect("create panicked").to_string();
    assert!(
        e.contains("create panicked") && e.contains("fault = 5"),
        "{e}"
    );
}
