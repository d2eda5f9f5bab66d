//! Campaign manifests: the example campaign, located errors, overrides, round trip.

use std::path::{Path, PathBuf};

use controllers::presets::{Edges, ch10_case};
use measurements::campaign::{self, Campaign, CampaignRun, LoadedCampaign, RunDefaults};
use measurements::{ControlCase, ReadOptions};
use plant::release::{Edge, Release};
use smartbridge::{DelayedLaw, LawInput};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn example() -> PathBuf {
    root().join("campaigns/example/campaign.ron")
}

#[test]
fn the_example_campaign_loads_and_its_scenarios_build() {
    let c = LoadedCampaign::load(example()).expect("example campaign");
    assert!(!c.runs().is_empty());
    for run in c.runs() {
        let (s, text) = c.scenario(run).unwrap_or_else(|e| panic!("{e}"));
        assert!(!text.is_empty());
        let w = &s.wind.mean_speed;
        assert_eq!(
            (w.len(), w[0].speed_mps),
            (1, run.wind_mps),
            "run {}",
            run.id
        );
        if let Some(d) = c.duration_s(run) {
            assert_eq!(s.run.duration_s, d);
        }
        if let Some(r) = c.release(run) {
            assert_eq!(s.release, Some(r));
        }
        if let Some(ctrl) = run.control.controller() {
            assert_eq!(s.controller, ctrl);
        }
        // The data: 6 s simulated with these conditions, starting from the release (the
        // upwind lasers L1, L3 at −25 mm: pulled up 25 mm).
        let m = c
            .read(run, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            (m.duration_s() - 6.0).abs() < 1e-9,
            "{}: {} s",
            run.id,
            m.duration_s()
        );
        assert!(m.repairs.is_empty(), "{}", m.repairs);
        assert_eq!(
            (m.lasers_mm[0][0], m.lasers_mm[2][0]),
            (-25.0, -25.0),
            "{}",
            run.id
        );
        let p = measurements::process(&m, &s.sensors.lasers, &Default::default())
            .unwrap_or_else(|e| panic!("{e}"));
        // The released deck oscillates about rest: the mean-removed pitch changes sign.
        assert!(
            p.positions.q[1].iter().any(|&a| a > 0.0) && p.positions.q[1].iter().any(|&a| a < 0.0)
        );
    }
}

#[test]
fn a_local_heave_case_is_the_decentralized_law_in_rad_per_m() {
    // A manifest's case law takes the same inputs as a scenario's controller (one LawInput).
    let law: DelayedLaw = ron::from_str("(input: LocalHeave, gain: 6.0, delay_s: 0.03)").unwrap();
    let Some(controllers::ControllerConfig::AmplitudePhase(c)) =
        ControlCase::Both(law).controller()
    else {
        panic!("not an amplitude-phase law")
    };
    assert_eq!(c.input, LawInput::LocalHeave);
    let edge = c.leading.unwrap();
    assert_eq!(edge.gain, controllers::Gain::RadPerM(6.0));
    assert_eq!(c.trailing, Some(edge));
}

#[test]
fn the_leading_case_is_the_ch10_preset() {
    let law = DelayedLaw {
        input: LawInput::Pitch,
        gain: 1.2,
        delay_s: 0.135,
    };
    assert_eq!(
        ControlCase::Leading(law).controller(),
        Some(ch10_case(Edges::Leading))
    );
    assert_eq!(
        ControlCase::Trailing(law).controller(),
        Some(ch10_case(Edges::Trailing))
    );
    assert_eq!(
        ControlCase::Both(law).controller(),
        Some(ch10_case(Edges::Both))
    );
    assert_eq!(
        ControlCase::None.controller(),
        Some(controllers::ControllerConfig::Fixed(Default::default()))
    );
    assert_eq!(ControlCase::Scenario.controller(), None);
}

/// A manifest in a temp folder next to a copy-free reference to the repository scenarios.
fn manifest(body: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("c.ron");
    std::fs::write(&path, body).expect("write");
    (dir, path)
}

fn scenario_ref() -> String {
    root()
        .join("scenarios/smartbridge_ch10.ron")
        .display()
        .to_string()
}

#[test]
fn manifest_errors_name_file_line_and_field() {
    let body = format!(
        "(\n    name: \"t\",\n    runs: [\n        (id: \"a\", data: \"a.csv\", scenario: \"{}\", wind_mps: 5.0),\n        (id: \"b\", data: \"b.csv\", scenario: \"x.ron\",\n         wind_mps: \"fast\"),\n    ],\n)\n",
        scenario_ref()
    );
    let (_d, path) = manifest(&body);
    let e = LoadedCampaign::load(&path).expect_err("bad type");
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("{}:6:", path.display())), "{msg}");
    assert!(msg.contains("field runs.1.wind_mps"), "{msg}");

    // Validation: negative wind, duplicate id, missing scenario, bad override.
    let body = "(\n    name: \"t\",\n    runs: [\n        (id: \"a\", data: \"a.csv\", scenario: \"s.ron\", wind_mps: -2.0),\n        (id: \"a\", data: \"b.csv\", wind_mps: 1.0, set: [\"nonsense\"]),\n    ],\n)\n";
    let (_d, path) = manifest(body);
    let msg = LoadedCampaign::load(&path)
        .expect_err("invalid")
        .to_string();
    let p = path.display().to_string();
    assert!(
        msg.contains(&format!("{p}:4:")) && msg.contains("field runs.0.wind_mps: must be >= 0"),
        "{msg}"
    );
    assert!(
        msg.contains("field runs.1.id: `a` is also the id of run 0"),
        "{msg}"
    );
    assert!(
        msg.contains("field runs.1.scenario: no scenario file"),
        "{msg}"
    );
    assert!(msg.contains("field runs.1.set.0:"), "{msg}");

    // Unknown field lists the valid ones.
    let (_d, path) = manifest(
        "(name: \"t\", runs: [(id: \"a\", data: \"a.csv\", scenario: \"s.ron\", wind: 1.0)])",
    );
    let msg = LoadedCampaign::load(&path)
        .expect_err("unknown")
        .to_string();
    assert!(
        msg.starts_with(&format!("{}:1:", path.display())) && msg.contains("wind_mps"),
        "{msg}"
    );
}

#[test]
fn a_bad_condition_is_reported_as_its_override() {
    let body = format!(
        "#![enable(implicit_some)]\n(\n    name: \"t\",\n    defaults: (scenario: \"{}\", duration_s: 6.0),\n    runs: [\n        (id: \"r\", data: \"r.csv\", wind_mps: 5.0, release: Edge(edge: Upwind, height_mm: 20.0),\n         set: [\"deck.structure=Preset(NoSuchPreset)\"]),\n    ],\n)\n",
        scenario_ref()
    );
    let (_d, path) = manifest(&body);
    let c = LoadedCampaign::load(&path).expect("implicit_some manifest");
    let run = &c.runs()[0];
    assert_eq!(
        c.release(run),
        Some(Release::Edge {
            edge: Edge::Upwind,
            height_mm: 20.0
        })
    );
    assert_eq!(c.scenario_path(run), PathBuf::from(scenario_ref()));
    let o = c.overrides(run);
    assert_eq!(o[0], "wind.mean_speed=[(t_s: 0.0, speed_mps: 5.0)]");
    assert!(o.iter().any(|s| s == "run.duration_s=6.0"), "{o:?}");
    let msg = smartbridge::chain_text(&c.scenario(run).expect_err("bad preset"));
    assert!(
        msg.starts_with("run `r`: override `deck.structure=Preset(NoSuchPreset)`"),
        "{msg}"
    );
}

#[test]
fn write_then_load_round_trips() {
    let camp = Campaign {
        name: "rt".into(),
        description: "round trip".into(),
        defaults: RunDefaults {
            scenario: Some(PathBuf::from(scenario_ref())),
            release: None,
            duration_s: Some(6.0),
            pre_release: Some(plant::PreRelease::Held),
            start: Some(measurements::StartState::Nominal),
        },
        runs: vec![CampaignRun {
            id: "v5".into(),
            data: "v5.csv".into(),
            scenario: PathBuf::new(),
            wind_mps: 5.0,
            control: ControlCase::Both(DelayedLaw {
                input: LawInput::Heave,
                gain: 6.0,
                delay_s: 0.03,
            }),
            release: Some(Release::Heave { height_mm: 10.0 }),
            repeat: 2,
            duration_s: None,
            pre_release: None,
            start: None,
            set: vec!["run.seed=3".into()],
        }],
    };
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("c.ron");
    campaign::write(&path, &camp).expect("write");
    let back = LoadedCampaign::load(&path).expect("load");
    assert_eq!(back.campaign, camp);
    assert_eq!(back.data_path(&camp.runs[0]), dir.path().join("v5.csv"));
    let (s, _) = back
        .scenario(&camp.runs[0])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.run.seed, 3);
    assert_eq!(s.run.duration_s, 6.0);
}
