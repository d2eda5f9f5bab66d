//! Fuzzing the scenario loader: structure-aware mutations of every bundled scenario file,
//! random bytes, and mutated `--set` overrides on a real scenario. Properties: the loader
//! never panics, finishes within `fuzz_support::TIME_LIMIT`, and every rejection names the
//! file with a line and column (syntax and type errors) or a line and field (validation),
//! or names the override that carries the bad text. The corpus in `tests/corpus/` (inputs
//! that once failed, and hand-made hostile ones) is replayed by plain tests.
//!
//! 256 cases per target (`PROPTEST_CASES` overrides). `docs/reliability.md` says how many
//! were tried and what was found.

mod fuzz_support;

use std::path::{Path, PathBuf};

use fuzz_support::{
    assert_starts, check_error, config, guarded, mutate_text, ops, random_bytes, saving_on_failure,
};
use proptest::prelude::*;
use scenarios::schema::Scenario;
use scenarios::{Override, ScenarioError, load_validated};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Every bundled scenario: `scenarios/*.ron` and the campaigns' model scenarios.
fn seeds() -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<PathBuf> = fuzz_support::corpus_files(&root())
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    for c in ["walkthrough", "synthetic"] {
        files.push(root().join("../campaigns").join(c).join("model.ron"));
    }
    files
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (p.display().to_string(), b)
        })
        .collect()
}

/// Loads `bytes` as a scenario file through [`load_validated`] (the CLI's path) and checks
/// the contract.
fn check_scenario_bytes(dir: &Path, bytes: &[u8], label: &str) {
    let path = dir.join("fuzz.ron");
    std::fs::write(&path, bytes).expect("write the input");
    let p = path.clone();
    let (r, _) = guarded(label, move || {
        load_validated::<Scenario>(&p, &[]).map(|_| ())
    });
    if let Err(e) = r {
        let name = path.display().to_string();
        saving_on_failure("scenario", "ron", bytes, || {
            check_error(&e, &name, false, label)
        });
    }
}

/// Applies `specs` as overrides to `text` (named `name`) and checks the contract.
fn check_overrides(text: &str, name: &str, specs: &[String], label: &str) {
    let (text2, name2, specs2) = (text.to_string(), name.to_string(), specs.to_vec());
    let (r, _) = guarded(label, move || {
        let mut ovs = Vec::new();
        for s in &specs2 {
            match Override::parse(s) {
                Ok(o) => ovs.push(o),
                Err(e) => return Err((e, true)),
            }
        }
        scenarios::from_str_validated::<Scenario>(&text2, &name2, &ovs)
            .map(|_| ())
            .map_err(|e| (e, false))
    });
    match r {
        Ok(()) => {}
        Err((e, true)) => {
            assert!(matches!(e, ScenarioError::Override(_)), "{label}: {e}");
            let t = e.to_string();
            assert_starts(&t, "override `", label);
            let spec_lines: usize = specs.iter().map(|s| s.matches('\n').count()).sum();
            // One line, unless the override itself holds a line break (it is quoted).
            assert!(
                spec_lines > 0 || !t.contains('\n'),
                "{label}: one line: {t}"
            );
        }
        Err((e, false)) => {
            saving_on_failure("override", "txt", specs.join("\n").as_bytes(), || {
                check_error(&e, name, true, label)
            });
        }
    }
}

/// Real overrides (README, docs/sweeps.md, the campaign loader's) to mutate.
const OVERRIDES: &[&str] = &[
    "wind.mean_speed.0.speed_mps=9.5",
    "controller=AmplitudePhase((input: Pitch, leading: Some((gain: RadPerRad(1.2), timing: Delay(delay_s: 0.135))), trailing: None))",
    "wind.mean_speed=[(t_s: 0.0, speed_mps: 7.0)]",
    "release=Some(Edge(edge: Upwind, height_mm: 25.0))",
    "run.duration_s=6.0",
    "run.seed=42",
    "deck.aero.air_density_kg_m3=1.25",
    "deck.structure=Preset(Table10_2)",
    "aero.rfa.poles=Jones",
    "actuators=SmartBridgeFull",
    "controller.leading.gain=RadPerRad(2.0)",
    "effects=[WakeShadowing(strength: 0.4, reference_deg: 10.0)]",
];

fn ch10() -> (String, String) {
    let p = root().join("smartbridge_ch10.ron");
    (
        std::fs::read_to_string(&p).expect("ch10"),
        p.display().to_string(),
    )
}

proptest! {
    #![proptest_config(config())]

    /// Structure-aware mutations of the bundled scenarios.
    #[test]
    fn mutated_scenarios_are_loaded_or_refused_with_a_location(
        seed in any::<prop::sample::Index>(),
        ops in ops(6),
    ) {
        let seeds = seeds();
        let (name, bytes) = &seeds[seed.index(seeds.len())];
        let input = mutate_text(bytes, &ops);
        let dir = tempfile::tempdir().expect("tmp");
        check_scenario_bytes(dir.path(), &input, &format!("mutation of {name} by {ops:?}"));
    }

    /// Random bytes (mostly refused at line 1).
    #[test]
    fn random_bytes_are_refused_with_a_location(bytes in random_bytes(4096)) {
        let dir = tempfile::tempdir().expect("tmp");
        check_scenario_bytes(dir.path(), &bytes, &format!("{} random bytes", bytes.len()));
    }

    /// Random ASCII made of RON's tokens (gets further into the grammar than bytes).
    #[test]
    fn token_soup_is_refused_with_a_location(
        toks in prop::collection::vec(prop::sample::select(vec![
            "(", ")", "[", "]", "{", "}", ",", ":", " ", "\n", "name", "deck", "\"s\"", "1.0",
            "-2", "Some", "None", "Preset", "Table10_2", "//c\n", "/*", "*/", "#![enable(implicit_some)]",
            "structure", "mass_kg", "sections", "aero", "r#\"x\"#", "'c'", "true", "1e400",
        ]), 0..400),
    ) {
        let text: String = toks.concat();
        let dir = tempfile::tempdir().expect("tmp");
        check_scenario_bytes(dir.path(), text.as_bytes(), &format!("token soup {text:?}"));
    }

    /// Mutated `--set` overrides on the chapter-10 scenario.
    #[test]
    fn mutated_overrides_are_applied_or_refused_clearly(
        picks in prop::collection::vec((any::<prop::sample::Index>(), ops(3)), 1..4),
    ) {
        let (text, name) = ch10();
        let specs: Vec<String> = picks
            .iter()
            .map(|(i, o)| {
                let s = OVERRIDES[i.index(OVERRIDES.len())];
                String::from_utf8_lossy(&mutate_text(s.as_bytes(), o)).into_owned()
            })
            .collect();
        check_overrides(&text, &name, &specs, &format!("overrides {specs:?}"));
    }
}

/// Every file of `tests/corpus/scenario/` is loaded (or refused) under the contract.
#[test]
fn corpus_scenarios_replay() {
    let files = fuzz_support::corpus_files(&root().join("tests/corpus/scenario"));
    assert!(files.len() >= 10, "the corpus is missing: {files:?}");
    let dir = tempfile::tempdir().expect("tmp");
    for f in files {
        let bytes = std::fs::read(&f).expect("corpus file");
        check_scenario_bytes(dir.path(), &bytes, &f.display().to_string());
    }
}

/// Every file of `tests/corpus/override/` (one override per line) is applied to the
/// chapter-10 scenario under the contract.
#[test]
fn corpus_overrides_replay() {
    let files = fuzz_support::corpus_files(&root().join("tests/corpus/override"));
    assert!(!files.is_empty(), "the corpus is missing");
    let (text, name) = ch10();
    for f in files {
        let specs: Vec<String> = std::fs::read_to_string(&f)
            .expect("corpus file")
            .lines()
            .map(str::to_string)
            .collect();
        check_overrides(&text, &name, &specs, &f.display().to_string());
    }
}

/// The bundled seeds themselves load.
#[test]
fn the_seeds_load() {
    for (name, _) in seeds() {
        load_validated::<Scenario>(&name, &[]).unwrap_or_else(|e| panic!("{e}"));
    }
}
