//! Bad scenario files fail with a message naming the file, the line and the field.

use std::path::{Path, PathBuf};
use std::process::Command;

const BASE: &str = include_str!("../scenarios/smartbridge_ch10.ron");

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Run `flutterlab flutter FILE` and return (exit code, stderr).
fn flutter(path: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .args(["flutter", path.to_str().unwrap(), "--method", "selberg"])
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .expect("needle in text")
        + 1
}

fn check(name: &str, text: &str, needle: &str, field: &str, what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), name, text);
    let (code, err) = flutter(&p);
    assert_ne!(code, 0, "{name}: must fail");
    let line = line_of(text, needle);
    let loc = format!("{}:{line}:", p.display());
    assert!(
        err.contains(&loc),
        "{name}: message must name file and line {loc}: {err}"
    );
    assert!(
        err.contains(field),
        "{name}: message must name the field {field}: {err}"
    );
    assert!(
        err.to_lowercase().contains(what),
        "{name}: message must say {what}: {err}"
    );
}

#[test]
fn the_bundled_scenario_loads() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/smartbridge_ch10.ron");
    let (code, err) = flutter(&p);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn unknown_field_is_named_with_its_line() {
    let text = BASE.replace(
        "run: (duration_s: 10.0),",
        "run: (duration_s: 10.0, duraton: 3.0),",
    );
    check("unknown.ron", &text, "duraton", "run", "unexpected field");
}

#[test]
fn wrong_type_is_named_with_its_line() {
    let text = BASE.replace("air_density_kg_m3: 1.3", "air_density_kg_m3: \"dense\"");
    check(
        "wrong_type.ron",
        &text,
        "\"dense\"",
        "deck.aero.air_density_kg_m3",
        "expected",
    );
}

/// A scenario with the structure given from the rig's springs (Eq 5.1).
fn rig_scenario(mass: &str, k: &str) -> String {
    BASE.replace(
        "structure: Preset(Table10_2),",
        &format!(
            "structure: Rig((\n            spring_stiffness_n_per_m: {k},\n            spring_count: 8,\n            spring_half_distance_m: 0.29,\n            total_mass_kg: {mass},\n            pitch_inertia_kg_m2: 0.99,\n            zeta_h: 0.0031,\n            zeta_a: 0.014,\n            reference_span_m: 1.8,\n            roll: None,\n            eccentricity: None,\n        )),"
        ),
    )
}

#[test]
fn negative_mass_is_named_with_its_line() {
    let text = rig_scenario("-21.5", "1298.0");
    check(
        "negative_mass.ron",
        &text,
        "total_mass_kg",
        "total_mass_kg",
        "-21.5",
    );
}

#[test]
fn zero_stiffness_is_named_with_its_line() {
    let text = rig_scenario("21.5", "0.0");
    check(
        "zero_stiffness.ron",
        &text,
        "spring_stiffness_n_per_m",
        "spring_stiffness_n_per_m",
        "0",
    );
}

#[test]
fn bad_override_names_the_override() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/smartbridge_ch10.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .args([
            "flutter",
            p.to_str().unwrap(),
            "--set",
            "deck.aero.air_density_kg_m3=-1",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("deck.aero.air_density_kg_m3=-1"), "{err}");
}

/// The exact integrator is refused where it cannot or should not run: a model that is not
/// linear in its state (an effect plugin is opaque), and turbulence (a new matrix exponential at every actuator tick).
#[test]
fn exact_integrator_where_it_does_not_apply_is_named_with_its_line() {
    let exact = BASE.replace(
        "run: (duration_s: 10.0),",
        "run: (duration_s: 10.0, engine: (base_step_s: 0.001, sensor_period_s: 0.005, \
         control_period_s: 0.005, actuator_period_s: 0.001, record_period_s: 0.005,\n        \
         integrator: LinearExact)),",
    );
    let nonlinear = exact.replace(
        "    actuators: Ideal,",
        "    effects: [Plugin(library: \"effect.so\", params: [])],\n    actuators: Ideal,",
    );
    let turbulent = exact.replace(
        "wind: (mean_speed: [(t_s: 0.0, speed_mps: 10.0)]),",
        "wind: (mean_speed: [(t_s: 0.0, speed_mps: 10.0)], turbulence: Some((seed: 3))),",
    );
    for (name, text, what) in [
        ("exact_nonlinear.ron", nonlinear, "effects[0] (plugin)"),
        ("exact_turbulent.ron", turbulent, "wind.turbulence"),
    ] {
        check(
            name,
            &text,
            "integrator: LinearExact",
            "run.engine.integrator",
            what,
        );
    }
}
