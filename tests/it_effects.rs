//! Effects end to end (`docs/effects.md`): a scenario's `effects` through the whole rig —
//! every effect at its absent value gives the baseline run bit for bit; control delay shifts
//! the flap response by exactly n ticks; spanwise factors give the per-section speeds;
//! turbulence gives its intensity; H4*/A4* restores the undropped RFA; the example effect
//! plugin reimplementing drag-wire stiffness gives the built-in's run; bad values are named.

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use plant::effects::{Effect, library};
use rig::simulate::simulate;
use scenarios::schema::Scenario;

fn scenario(name: &str, duration_s: f64) -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/").to_string() + name;
    let mut s: Scenario = scenarios::load_validated(&path, &[]).unwrap();
    s.run.duration_s = duration_s;
    s
}

/// The example effect plugin, built by cargo into this test's target directory.
pub(crate) fn example_plugin() -> &'static PathBuf {
    static L: OnceLock<PathBuf> = OnceLock::new();
    L.get_or_init(|| {
        let exe = std::env::current_exe().unwrap();
        let dir = exe.parent().unwrap().parent().unwrap().to_path_buf();
        let profile = dir.file_name().unwrap().to_str().unwrap().to_string();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["build", "-q", "--lib", "-p", "flutterlab-effect-example"])
            .arg("--target-dir")
            .arg(dir.parent().unwrap());
        if profile != "debug" {
            cmd.args(["--profile", &profile]);
        }
        let so = dir.join(format!(
            "{}flutterlab_effect_example{}",
            std::env::consts::DLL_PREFIX,
            std::env::consts::DLL_SUFFIX
        ));
        // Skip cargo (and its lock, shared with other builds) when the library is newer
        // than its sources.
        let modified = |p: &std::path::Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let sources = [
            "plugins/effect_example/src/lib.rs",
            "plugins/effect_abi/src/lib.rs",
            "plugins/abi/src/lib.rs",
        ];
        let fresh = modified(&so).is_some_and(|t| {
            sources
                .iter()
                .all(|src| modified(&root.join(src)).is_some_and(|s| s <= t))
        });
        if !fresh {
            assert!(
                cmd.status().unwrap().success(),
                "building the effect plugin"
            );
        }
        so
    })
}

#[test]
fn absent_effects_reproduce_the_baseline_run_bit_for_bit() {
    // Full DC-motor actuators, delayed pitch feedback, flap inertia, eccentricity, release.
    let base = scenario("ch10_case2_leading.ron", 1.0);
    let a = simulate(&base).unwrap();
    for effects in [library(), vec![library()[4].clone()]] {
        let s = Scenario {
            effects,
            ..base.clone()
        };
        let b = simulate(&s).unwrap();
        assert_eq!(a.frames.len(), b.frames.len());
        assert!(a.frames == b.frames, "frames differ with {:?}", s.effects);
    }
}

/// Ideal actuators and fixed flaps: every set-point steps once, from 0 to its angle.
fn fixed_flap_step() -> Scenario {
    let mut base = scenario("ch10_case1_none.ron", 0.3);
    base.actuators = scenarios::schema::ActuatorsConfig::Ideal;
    base.controller = controllers::ControllerConfig::Fixed(controllers::config::FixedConfig {
        angles_deg: [3.0, -2.0, 1.0, 4.0, 5.0, 6.0, -7.0, 8.0],
    });
    base
}

#[test]
fn control_delay_shifts_the_flap_response_by_exactly_n_ticks() {
    let base = fixed_flap_step();
    let a = simulate(&base).unwrap();
    let n = 7;
    let s = Scenario {
        effects: vec![Effect::ControlDelay { ticks: n }],
        ..base.clone()
    };
    let b = simulate(&s).unwrap();
    // One frame per control tick (200 Hz both).
    assert_eq!(
        base.run.engine.record_period_s,
        base.run.engine.control_period_s
    );
    let n = n as usize;
    let first = a
        .frames
        .iter()
        .position(|f| f.flaps[0].setpoint_rad != 0.0)
        .expect("the step reaches the set-point");
    assert_eq!(
        b.frames.iter().position(|f| f.flaps[0].setpoint_rad != 0.0),
        Some(first + n)
    );
    for k in 0..a.frames.len() - n {
        for i in 0..8 {
            assert_eq!(
                b.frames[k + n].flaps[i].setpoint_rad,
                a.frames[k].flaps[i].setpoint_rad
            );
            assert_eq!(
                b.frames[k + n].flaps[i].angle_rad,
                a.frames[k].flaps[i].angle_rad,
                "flap {i}, frame {k}"
            );
        }
    }
}

/// The sub-tick control timing interpolates between consecutive set-points,
/// u_k − s·(u_k − u_{k−1}): on a set-point step the flaps take (1 − s) of the step at the
/// tick of the step and the whole step one tick later; s < 0 leads (1 − s > 1).
#[test]
fn control_timing_interpolates_between_consecutive_setpoints() {
    let base = fixed_flap_step();
    let a = simulate(&base).unwrap();
    let first = a
        .frames
        .iter()
        .position(|f| f.flaps[0].setpoint_rad != 0.0)
        .expect("the step reaches the set-point");
    for shift in [0.25, -0.5] {
        let s = Scenario {
            effects: vec![Effect::ControlTiming { shift_ticks: shift }],
            ..base.clone()
        };
        let b = simulate(&s).unwrap();
        for i in 0..8 {
            let step = a.frames[first].flaps[i].angle_rad;
            assert_eq!(b.frames[first - 1].flaps[i].angle_rad, 0.0);
            let got = b.frames[first].flaps[i].angle_rad;
            assert!(
                (got - (1.0 - shift) * step).abs() < 1e-15,
                "flap {i}, s = {shift}: {got} vs {}",
                (1.0 - shift) * step
            );
            for k in first + 1..a.frames.len() {
                assert_eq!(
                    b.frames[k].flaps[i].angle_rad,
                    a.frames[k].flaps[i].angle_rad
                );
            }
        }
    }
}

#[test]
fn spanwise_factors_give_the_per_section_speeds() {
    let mut base = scenario("ch10_case1_none.ron", 0.1);
    base.actuators = scenarios::schema::ActuatorsConfig::Ideal;
    let u = base.wind.mean_speed[0].speed_mps;
    let f = [1.0, 0.8, 0.9, 1.2];
    let s = Scenario {
        effects: vec![Effect::SpanwiseWind { factors: f }],
        ..base
    };
    let sim = simulate(&s).unwrap();
    let last = sim.frames.last().unwrap();
    for j in 0..4 {
        assert!(
            (last.wind.section_mps[j] - u * f[j]).abs() < 1e-12,
            "S{}: {} vs {}",
            j + 1,
            last.wind.section_mps[j],
            u * f[j]
        );
    }
}

#[test]
fn turbulence_effect_gives_its_intensity() {
    let mut base = scenario("ch10_case1_none.ron", 6.0);
    base.actuators = scenarios::schema::ActuatorsConfig::Ideal;
    base.release = None;
    let u = base.wind.mean_speed[0].speed_mps;
    let i = 0.05;
    let s = Scenario {
        effects: vec![Effect::Turbulence { intensity: i }],
        ..base
    };
    let sim = simulate(&s).unwrap();
    let v: Vec<f64> = sim.frames.iter().map(|f| f.wind.section_mps[0]).collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
    assert!((mean / u - 1.0).abs() < 0.02, "mean {mean}");
    assert!(
        (sd / (i * u) - 1.0).abs() < 0.2,
        "σ_u = {sd}, expected {}",
        i * u
    );
}

#[test]
fn aero_stiffness_scale_one_restores_dropped_h4_a4() {
    use aero_rfa::tabulated::DerivativeName;
    let full = scenario("ch10_case1_none.ron", 0.1);
    let mut reduced = full.clone();
    reduced.aero.drop = vec![DerivativeName::H4, DerivativeName::A4];
    let restored = Scenario {
        effects: vec![Effect::AeroStiffness { scale: 1.0 }],
        ..reduced.clone()
    };
    let (d_full, _) = rig::build::deck(&full).unwrap();
    let (d_red, _) = rig::build::deck(&reduced).unwrap();
    let (d_res, _) = rig::build::deck(&restored).unwrap();
    let (rf, rr, rs) = (&d_full.rfas()[0], &d_red.rfas()[0], &d_res.rfas()[0]);
    let h_col =
        |r: &aero_rfa::rfa::RogerRfa| [r.a0()[0][0], r.a0()[1][0], r.a1()[0][0], r.a2()[0][0]];
    let diff = h_col(rf)
        .iter()
        .zip(h_col(rr))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff > 1e-3, "H4/A4 matter: {diff}");
    let mats = |r: &aero_rfa::rfa::RogerRfa| {
        let mut v = Vec::new();
        for m in [r.a0(), r.a1(), r.a2()].into_iter().chain(r.lags().iter()) {
            v.extend(m.iter().flatten().copied());
        }
        v
    };
    for (a, b) in mats(rf).iter().zip(mats(rs)) {
        assert!((a - b).abs() < 1e-9 * a.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn example_plugin_reimplementing_drag_wire_stiffness_matches_the_builtin() {
    let lib = example_plugin().display().to_string();
    // No release (its static deflection uses the structural K, which a plugin's force does
    // not enter); the flaps step to fixed angles at 9 m/s and load the deck instead.
    let mut base = scenario("ch10_case1_none.ron", 2.0);
    base.actuators = scenarios::schema::ActuatorsConfig::Ideal;
    base.release = None;
    base.controller = controllers::ControllerConfig::Fixed(controllers::config::FixedConfig {
        angles_deg: [4.0; 8],
    });
    let k = 400.0;
    let builtin = Scenario {
        effects: vec![Effect::DragWireStiffness { k_n_per_m: k }],
        ..base.clone()
    };
    let plugin = Scenario {
        effects: vec![Effect::Plugin {
            library: lib.clone(),
            params: vec![k, 0.0],
        }],
        ..base.clone()
    };
    let (a, b, c) = (
        simulate(&builtin).unwrap(),
        simulate(&plugin).unwrap(),
        simulate(&base).unwrap(),
    );
    let h = |s: &rig::simulate::Simulated| s.frames.iter().map(|f| f.deck.h_m).collect::<Vec<_>>();
    let (ha, hb, hc) = (h(&a), h(&b), h(&c));
    let scale = ha.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let err = ha
        .iter()
        .zip(&hb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let effect = ha
        .iter()
        .zip(&hc)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        err < 1e-9 * scale,
        "plugin vs built-in: {err} (scale {scale})"
    );
    assert!(
        effect > 0.05 * scale,
        "the stiffness changes the run: {effect}"
    );
    // Out-of-range and wrong-count parameters are refused, naming them.
    for (params, needle) in [
        (vec![-1.0, 0.0], "params[0] (k_n_per_m"),
        (vec![1.0], "2 parameters"),
    ] {
        let bad = Scenario {
            effects: vec![Effect::Plugin {
                library: lib.clone(),
                params,
            }],
            ..base.clone()
        };
        let e = rig::error::chain_text(&rig::build::deck(&bad).unwrap_err());
        assert!(e.contains(needle) && e.contains("effects[0]"), "{e}");
    }
}

#[test]
fn out_of_bounds_effect_parameters_are_named_at_validation() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/ch10_case1_none.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replacen(
        "run: (",
        "effects: [DragWireStiffness(k_n_per_m: 10.0), WakeShadowing(strength: 1.5, reference_deg: 10.0)],\n    run: (",
        1,
    );
    assert!(text.contains("effects:"));
    let e = scenarios::from_str_validated::<Scenario>(&text, path, &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("effects[1].wake_shadowing.strength"), "{e}");
}
