//! The loading machinery on a test-local schema: located errors, validation, overrides.

use controllers::{ControllerConfig, Gain, Timing};
use scenarios::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Model {
    name: String,
    structure: Structure,
    sections: Vec<Section>,
    #[serde(default)]
    steps: u32,
    controller: ControllerConfig,
    #[serde(default)]
    wind: Wind,
}

fn default_zeta() -> f64 {
    0.006
}

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Structure {
    mass_kg: f64,
    stiffness_n_per_m: f64,
    #[serde(default = "default_zeta")]
    zeta_h: f64,
}

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Section {
    span_m: f64,
    #[serde(default)]
    truck: Option<Truck>,
}

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Truck {
    height_m: f64,
}

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
enum Wind {
    Uniform {
        speed_mps: f64,
    },
    Ramp {
        from_mps: f64,
        to_mps: f64,
        duration_s: f64,
    },
}

impl Default for Wind {
    fn default() -> Self {
        Wind::Uniform { speed_mps: 0.0 }
    }
}

impl Validate for Model {
    fn validate(&self) -> Result<(), Vec<FieldIssue>> {
        let mut is = Issues::new();
        is.positive("structure.mass_kg", self.structure.mass_kg);
        is.positive(
            "structure.stiffness_n_per_m",
            self.structure.stiffness_n_per_m,
        );
        is.within("structure.zeta_h", self.structure.zeta_h, 0.0, 1.0);
        for (i, s) in self.sections.iter().enumerate() {
            is.positive(&format!("sections.{i}.span_m"), s.span_m);
        }
        if let Wind::Uniform { speed_mps } = self.wind {
            is.non_negative("wind.speed_mps", speed_mps);
        }
        is.nested("controller", &self.controller);
        is.finish()
    }
}

const NAME: &str = "scenarios/tests/data/model.ron";

fn text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/model.ron")).unwrap()
}

/// The fixture with `from` replaced by `to` (exactly once).
fn edited(from: &str, to: &str) -> String {
    let t = text();
    assert_eq!(t.matches(from).count(), 1, "{from}");
    t.replace(from, to)
}

fn ov(specs: &[&str]) -> Vec<Override> {
    specs.iter().map(|s| s.parse().unwrap()).collect()
}

fn err_text<T: std::fmt::Debug>(r: Result<T, ScenarioError>) -> String {
    smartbridge::chain_text(&r.expect_err("expected an error"))
}

#[test]
fn the_fixture_loads_from_its_file() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/model.ron");
    let m: Model = load_validated(path, &[]).unwrap();
    assert_eq!(m.structure.mass_kg, 21.5);
    assert_eq!(m.structure.zeta_h, 0.006);
    assert_eq!(m.sections[1].truck, Some(Truck { height_m: 0.05 }));
    assert_eq!(m.steps, 1200);
    assert_eq!(m.wind, Wind::Uniform { speed_mps: 9.7 });
    let again: Model = load_ron(path).unwrap();
    assert_eq!(again, m);
}

#[test]
fn unknown_field_names_file_line_column_field_and_the_valid_names() {
    let e = err_text(from_str_named::<Model>(
        &edited("mass_kg: 21.5", "mas_kg: 21.5"),
        NAME,
    ));
    assert!(
        e.starts_with(&format!("{NAME}:5:9: field structure.mas_kg: ")),
        "{e}"
    );
    assert!(e.contains("Unexpected field named `mas_kg`"), "{e}");
    assert!(
        e.contains("`mass_kg`") && e.contains("`stiffness_n_per_m`") && e.contains("`zeta_h`"),
        "{e}"
    );
    // Inside an enum variant's struct, and a misspelt variant.
    let e = err_text(from_str_named::<Model>(
        &edited("delay_s: 0.295", "delay: 0.295"),
        NAME,
    ));
    assert!(
        e.starts_with(&format!(
            "{NAME}:17:59: field controller.trailing.timing.delay: "
        )),
        "{e}"
    );
    assert!(e.contains("delay_s"), "{e}");
    let e = err_text(from_str_named::<Model>(
        &edited("Uniform(", "Uniformm("),
        NAME,
    ));
    assert!(e.starts_with(&format!("{NAME}:20:11: field wind: ")), "{e}");
    assert!(e.contains("`Uniform`") && e.contains("`Ramp`"), "{e}");
}

#[test]
fn wrong_type_names_file_line_column_and_field() {
    let e = err_text(from_str_named::<Model>(&edited("21.5", "\"heavy\""), NAME));
    assert_eq!(
        e,
        format!("{NAME}:5:18: field structure.mass_kg: Expected float")
    );
    let e = err_text(from_str_named::<Model>(
        &edited("(span_m: 0.45),", "(span_m: true),"),
        NAME,
    ));
    assert_eq!(
        e,
        format!("{NAME}:9:18: field sections.0.span_m: Expected float")
    );
    // An integer in a float field is fine (PRACTICAL.md); a fraction in an integer field is
    // reported as such (ron itself says only "Expected comma").
    let m: Model = from_str_named(&edited("21.5", "21"), NAME).unwrap();
    assert_eq!(m.structure.mass_kg, 21.0);
    let e = err_text(from_str_named::<Model>(&edited("1200", "1200.5"), NAME));
    assert_eq!(
        e,
        format!(
            "{NAME}:12:12: field steps: expected an integer, found the fractional number `1200.5`"
        )
    );
    let e = err_text(from_str_named::<Model>(&edited("1200", "-3"), NAME));
    assert!(
        e.starts_with(&format!("{NAME}:12:12: field steps: ")),
        "{e}"
    );
}

#[test]
fn missing_field_and_syntax_errors_are_located() {
    let e = err_text(from_str_named::<Model>(
        &edited("        stiffness_n_per_m: 10384.0,\n", ""),
        NAME,
    ));
    assert!(e.contains("field structure.stiffness_n_per_m: "), "{e}");
    assert!(e.contains("missing field"), "{e}");
    assert!(e.starts_with(&format!("{NAME}:6:")), "{e}");
    let e = err_text(from_str_named::<Model>(
        &edited("(span_m: 0.45),", "(span_m: 0.45,"),
        NAME,
    ));
    assert!(e.starts_with(&format!("{NAME}:10:")), "{e}");
}

#[test]
fn negative_mass_and_zero_stiffness_name_file_line_and_field() {
    let t = edited("mass_kg: 21.5", "mass_kg: -3.0")
        .replace("stiffness_n_per_m: 10384.0", "stiffness_n_per_m: 0");
    let err = from_str_validated::<Model>(&t, NAME, &[]).unwrap_err();
    let ScenarioError::Invalid(d) = &err else {
        panic!("{err}")
    };
    assert_eq!(d.len(), 2);
    assert_eq!(
        d[0].to_string(),
        format!("{NAME}:5:18: field structure.mass_kg: must be > 0, found -3")
    );
    assert_eq!(
        d[1].to_string(),
        format!("{NAME}:6:28: field structure.stiffness_n_per_m: must be > 0, found 0")
    );
    // In a list element and inside the controller (an enum's active variant).
    let t = edited("(span_m: 0.45, truck", "(span_m: -0.45, truck")
        .replace(
            "leading: Some((gain: RadPerM(6.0)",
            "leading: Some((gain: RadPerRad(6.0)",
        )
        .replace("input: Heave", "input: Pitch")
        .replace(
            "trailing: Some((gain: RadPerM",
            "trailing: Some((gain: RadPerRad",
        );
    let err = from_str_validated::<Model>(&t, NAME, &[]).unwrap_err();
    let lines: Vec<String> = err.diagnostics().iter().map(|d| d.to_string()).collect();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(lines[0].starts_with(&format!(
        "{NAME}:10:18: field sections.1.span_m: must be > 0"
    )));
    let t = edited("input: Heave", "input: Pitch");
    let err = from_str_validated::<Model>(&t, NAME, &[]).unwrap_err();
    let d = err.diagnostics();
    assert_eq!(d.len(), 2);
    assert_eq!(d[0].line, Some(16));
    assert_eq!(d[0].field.as_deref(), Some("controller.leading.gain"));
    assert!(d[0].message.contains("RadPerRad"), "{}", d[0]);
    assert_eq!(d[1].line, Some(17));
}

#[test]
fn a_defaulted_field_is_located_at_its_struct() {
    // zeta_h is not in the file; an override puts a bad value there via the struct.
    let t = edited(
        "        mass_kg: 21.5,\n",
        "        mass_kg: 21.5, zeta_h: 2.0,\n",
    );
    let err = from_str_validated::<Model>(&t, NAME, &[]).unwrap_err();
    assert_eq!(err.diagnostics()[0].line, Some(5));
    // A validator path that is not in the document falls back to the field's name.
    #[derive(Debug, Serialize)]
    struct Odd;
    impl Validate for Odd {
        fn validate(&self) -> Result<(), Vec<FieldIssue>> {
            Err(vec![FieldIssue::new(
                "derived.stiffness_n_per_m",
                "inconsistent",
            )])
        }
    }
    impl<'de> Deserialize<'de> for Odd {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            serde::de::IgnoredAny::deserialize(d).map(|_| Odd)
        }
    }
    let e = from_str_validated::<Odd>(&text(), NAME, &[])
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        format!("{NAME}:6:9: field derived.stiffness_n_per_m: inconsistent")
    );
}

#[test]
fn overrides_set_values_list_elements_and_fields_of_the_active_variant() {
    let o = ov(&[
        "structure.mass_kg=30.5",
        "sections.1.span_m=0.4",
        "sections.1.truck.height_m=0.08",
        "controller.leading.timing.delay_s=0.05",
        "controller.AmplitudePhase.trailing.gain=RadPerM(12)",
        "controller.sections=All",
        "structure.zeta_h=0.015",
        "wind.speed_mps=12.5",
        "name=\"overridden\"",
    ]);
    let m: Model = from_str_validated(&text(), NAME, &o).unwrap();
    assert_eq!(m.structure.mass_kg, 30.5);
    assert_eq!(
        m.structure.zeta_h, 0.015,
        "a field absent from the file is inserted"
    );
    assert_eq!(m.sections[1].span_m, 0.4);
    assert_eq!(m.sections[0].span_m, 0.45);
    assert_eq!(m.sections[1].truck, Some(Truck { height_m: 0.08 }));
    assert_eq!(m.wind, Wind::Uniform { speed_mps: 12.5 });
    assert_eq!(m.name, "overridden");
    let ControllerConfig::AmplitudePhase(c) = &m.controller else {
        panic!()
    };
    assert_eq!(c.leading.unwrap().timing, Timing::Delay { delay_s: 0.05 });
    assert_eq!(c.trailing.unwrap().gain, Gain::RadPerM(12.0));
    assert_eq!(c.trailing.unwrap().timing, Timing::Delay { delay_s: 0.295 });
    assert_eq!(c.sections, controllers::Sections::All);
    // Replacing a whole variant, and a field the file leaves to its default.
    let o = ov(&[
        "wind=Ramp(from_mps: 0, to_mps: 16, duration_s: 60)",
        "steps=2400",
    ]);
    let t = edited("    steps: 1200,\n", "");
    let m: Model = from_str_validated(&t, NAME, &o).unwrap();
    assert_eq!(
        m.wind,
        Wind::Ramp {
            from_mps: 0.0,
            to_mps: 16.0,
            duration_s: 60.0
        }
    );
    assert_eq!(m.steps, 2400);
    // Without overrides the file is unchanged.
    let plain: Model = from_str_named_with(&text(), NAME, &[]).unwrap();
    assert_eq!(plain.structure.mass_kg, 21.5);
}

#[test]
fn errors_after_an_override_keep_the_files_lines() {
    // The override lengthens line 5; the type error on line 12 is still reported there, and
    // one on line 5 after the override at its original column.
    let t = edited("steps: 1200", "steps: \"many\"");
    let e = err_text(from_str_named_with::<Model>(
        &t,
        NAME,
        &ov(&["structure.mass_kg=21.5000000001"]),
    ));
    assert_eq!(
        e,
        format!("{NAME}:12:12: field steps: Expected integer"),
        "{e}"
    );
    let t = edited(
        "        mass_kg: 21.5,\n",
        "        mass_kg: 21.5, zeta_h: \"x\",\n",
    );
    let e = err_text(from_str_named_with::<Model>(
        &t,
        NAME,
        &ov(&["structure.mass_kg=21.5000000001"]),
    ));
    assert_eq!(
        e,
        format!("{NAME}:5:32: field structure.zeta_h: Expected float"),
        "{e}"
    );
}

#[test]
fn a_multi_line_value_replaced_by_one_line_keeps_later_lines() {
    // The override collapses lines 4-7 into one; the error on line 12 stays on line 12,
    // and a bad value inside the override names the override.
    let t = edited("steps: 1200", "steps: \"many\"");
    let o = ov(&["structure=(mass_kg: 1, stiffness_n_per_m: 2)"]);
    let e = err_text(from_str_named_with::<Model>(&t, NAME, &o));
    assert_eq!(e, format!("{NAME}:12:12: field steps: Expected integer"));
    let o = ov(&["structure=(mass_kg: 1, stiffness_n_per_m: -2)"]);
    let e = err_text(from_str_validated::<Model>(&text(), NAME, &o));
    assert_eq!(
        e,
        format!(
            "override `structure=(mass_kg: 1, stiffness_n_per_m: -2)` (on {NAME}): \
             field structure.stiffness_n_per_m: must be > 0, found -2"
        )
    );
}

#[test]
fn bad_overrides_are_clear() {
    let t = text();
    let set = |s: &str| err_text(from_str_validated::<Model>(&t, NAME, &ov(&[s])));
    // A misspelt last segment reaches the struct, which lists its fields.
    let e = set("structure.mas_kg=1");
    assert!(e.starts_with(&format!("override `structure.mas_kg=1` (on {NAME}): field structure.mas_kg: Unexpected field named `mas_kg`")), "{e}");
    assert!(e.contains("`mass_kg`"), "{e}");
    // A path through something that does not exist.
    let e = set("structure.springs.k=1");
    assert_eq!(
        e,
        "override `structure.springs.k=1`: `structure` has no field `springs` \
         (it has: mass_kg, stiffness_n_per_m, zeta_h)"
    );
    let e = set("sections.5.span_m=1");
    assert!(
        e.contains("index 5 is out of range: `sections` has 2 elements"),
        "{e}"
    );
    let e = set("sections.first.span_m=1");
    assert!(e.contains("`first` is not an index"), "{e}");
    let e = set("sections.0.truck.height_m=1");
    assert!(
        e.contains("`sections.0.truck` is not in the file and defaults to None"),
        "{e}"
    );
    let e = set("steps.x=1");
    assert!(
        e.contains("`steps` is `1200`, which has no field `x`"),
        "{e}"
    );
    // A value of the wrong type, and a physically wrong one, name the override.
    let e = set("structure.mass_kg=heavy");
    assert_eq!(
        e,
        format!(
            "override `structure.mass_kg=heavy` (on {NAME}): field structure.mass_kg: Expected float"
        )
    );
    let e = set("structure.mass_kg=-1");
    assert_eq!(
        e,
        format!(
            "override `structure.mass_kg=-1` (on {NAME}): field structure.mass_kg: must be > 0, found -1"
        )
    );
    // Malformed specs.
    for (spec, what) in [
        ("structure.mass_kg", "expected `path=value`"),
        ("=3", "path ``"),
        ("structure..mass_kg=3", "dot-separated"),
        ("structure.mass kg=3", "is not a name or an index"),
        ("structure.mass_kg=", "empty value"),
        ("structure.mass_kg=(1,", "is not a RON value"),
    ] {
        let e = spec.parse::<Override>().unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("override `{spec}`: ")) && e.contains(what),
            "{e}"
        );
    }
    // Overlapping targets.
    let o = ov(&[
        "structure=(mass_kg: 1, stiffness_n_per_m: 1)",
        "structure.mass_kg=2",
    ]);
    let e = err_text(from_str_validated::<Model>(&t, NAME, &o));
    assert!(
        e.contains("overlaps the override `structure=(mass_kg: 1, stiffness_n_per_m: 1)`"),
        "{e}"
    );
}

#[test]
fn comments_raw_strings_and_attributes_survive_overrides() {
    let t = format!(
        "#![enable(implicit_some)]\n{}",
        edited("\"loading test\"", "r#\"a \"raw\" name, (with: parens)\"#").replace(
            "truck: Some((height_m: 0.05))",
            "truck: (height_m: 0.05) /* implicit */"
        )
    );
    let m: Model = from_str_named_with(&t, NAME, &ov(&["sections.1.truck.height_m=0.1"])).unwrap();
    assert_eq!(m.name, "a \"raw\" name, (with: parens)");
    assert_eq!(m.sections[1].truck, Some(Truck { height_m: 0.1 }));
}

#[test]
fn unreadable_file_names_the_file() {
    let e = err_text(load_ron::<Model>("scenarios/tests/data/does_not_exist.ron"));
    assert!(
        e.starts_with("scenarios/tests/data/does_not_exist.ron: cannot read:"),
        "{e}"
    );
}

/// Issue 22: `--set run.engine.integrator=LinearExact` (the README's speed tip) failed on
/// every bundled scenario because none writes `run.engine`: a path through a struct the
/// file leaves to its default now starts from that default, written in full.
#[test]
fn a_nested_override_of_an_absent_struct_starts_from_its_default() {
    use scenarios::schema::Scenario;
    use sim_core::{EngineConfig, IntegratorConfig};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/smartbridge_ch10.ron");
    let t = std::fs::read_to_string(path).unwrap();
    assert!(
        !t.contains("engine"),
        "the fixture must leave run.engine out"
    );
    let s: Scenario =
        from_str_validated(&t, path, &ov(&["run.engine.integrator=LinearExact"])).unwrap();
    let want = EngineConfig {
        integrator: IntegratorConfig::LinearExact,
        ..EngineConfig::smartbridge_default()
    };
    assert_eq!(s.run.engine, want);
    // Two overrides into the same absent struct both apply; the file's fields stay.
    let plain: Scenario = from_str_validated(&t, path, &[]).unwrap();
    let s: Scenario = from_str_validated(
        &t,
        path,
        &ov(&[
            "run.engine.integrator=LinearExact",
            "run.engine.record_period_s=0.01",
        ]),
    )
    .unwrap();
    assert_eq!(s.run.engine.record_period_s, 0.01);
    assert_eq!(s.run.engine.integrator, IntegratorConfig::LinearExact);
    assert_eq!(s.run.duration_s, plain.run.duration_s);
    // A misspelt field inside the absent struct is still an error naming it.
    let e = err_text(from_str_validated::<Scenario>(
        &t,
        path,
        &ov(&["run.engine.integratr=LinearExact"]),
    ));
    assert!(e.contains("integratr"), "{e}");
    // A misspelt struct lists the fields that exist.
    let e = err_text(from_str_validated::<Scenario>(
        &t,
        path,
        &ov(&["run.engin.integrator=LinearExact"]),
    ));
    assert!(
        e.contains("`run` has no field `engin`") && e.contains("engine"),
        "{e}"
    );
}

/// Every part of a scenario is checked at load, and a bad value is reported at its line with
/// its field path: the wind, the actuators, the engine, the safety switch and the duration.
#[test]
fn every_part_of_a_scenario_reports_a_located_error() {
    use scenarios::schema::Scenario;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/smartbridge_ch10.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let line_of = |needle: &str| {
        let t = text.lines().position(|l| l.contains(needle)).unwrap();
        t + 1
    };
    let check = |from: &str, to: &str, field: &str, says: &str| {
        assert_eq!(text.matches(from).count(), 1, "{from}");
        let bad = text.replace(from, to);
        let e = err_text(scenarios::from_str_validated::<Scenario>(
            &bad,
            "s.ron",
            &[],
        ));
        let line = line_of(from.lines().next().unwrap());
        assert!(e.starts_with(&format!("s.ron:{line}:")), "{field}: {e}");
        assert!(e.contains(&format!("field {field}: ")), "{field}: {e}");
        assert!(e.contains(says), "{field}: {e}");
    };
    check(
        "speed_mps: 10.0",
        "speed_mps: -3.0",
        "wind.mean_speed[0].speed_mps",
        "must be finite and ≥ 0, got -3",
    );
    check(
        "wind: (mean_speed: [(t_s: 0.0, speed_mps: 10.0)]),",
        "wind: (mean_speed: [(t_s: 0.0, speed_mps: 10.0), (t_s: 0.0, speed_mps: 12.0)]),",
        "wind.mean_speed[1].t_s",
        "times must increase strictly",
    );
    check(
        "actuators: Ideal,",
        "actuators: All(SecondOrderLag((omega_rad_s: -60.0, zeta: 0.7))),",
        "actuators",
        "omega_rad_s",
    );
    check(
        "run: (duration_s: 10.0),",
        "run: (duration_s: 10.0, safety: (threshold_mm: 0.0)),",
        "run.safety.threshold_mm",
        "must be > 0",
    );
    check(
        "run: (duration_s: 10.0),",
        "run: (duration_s: 10.0, engine: (base_step_s: 0.001, sensor_period_s: 0.0025, \
         control_period_s: 0.005, actuator_period_s: 0.001, record_period_s: 0.005, \
         integrator: Rk4(dt_s: 0.001))),",
        "run.engine.sensor_period_s",
        "integer multiple",
    );
    check(
        "run: (duration_s: 10.0),",
        "run: (duration_s: 10.0005),",
        "run.duration_s",
        "integer multiple",
    );
}
