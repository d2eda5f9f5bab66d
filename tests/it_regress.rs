//! `flutterlab regress`: the suite passes on the stored baselines; a perturbed baseline is
//! caught, naming the scenario and the channel (library and command line); `--rebaseline` in
//! a temporary copy rewrites the baselines, says what changed, and the suite passes again.

use std::path::{Path, PathBuf};
use std::process::Command;

use rig::regress::{self, CASES, Channels, Outcome, RegressError, RegressOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn opts(dir: &Path, only: Option<&str>, rebaseline: bool) -> RegressOptions {
    RegressOptions {
        root: root(),
        dir: dir.to_path_buf(),
        only: only.map(str::to_string),
        rebaseline,
        ..Default::default()
    }
}

/// A temporary copy of the stored baselines.
fn copy_of_baselines() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    for c in &CASES {
        let from = regress::baseline_path(&root().join("regression"), c.name);
        std::fs::copy(&from, regress::baseline_path(tmp.path(), c.name))
            .unwrap_or_else(|e| panic!("{}: {e}", from.display()));
    }
    tmp
}

/// Adds 1e-4 of the channel's range to one sample of `channel` in the baseline of `case`.
fn perturb(dir: &Path, case: &str, channel: &str) {
    let p = regress::baseline_path(dir, case);
    let mut t = Channels::read_csv(&p).unwrap();
    let i = t.names.iter().position(|n| n == channel).unwrap();
    let col: Vec<f64> = t.rows.iter().map(|r| r[i]).collect();
    let range = col.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - col.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(range > 0.0, "{case} {channel} is constant");
    let k = t.rows.len() / 2;
    t.rows[k][i] += 1e-4 * range;
    std::fs::write(&p, t.to_csv()).unwrap();
}

/// The whole suite against the baselines in `regression/`: every case compared, every
/// channel within the default tolerance, with real content (the deck moves in every case).
#[test]
fn the_suite_passes_on_the_stored_baselines() {
    let rep = regress::regress(&opts(&root().join("regression"), None, false)).unwrap();
    assert_eq!(rep.cases.len(), CASES.len());
    assert!(rep.pass(), "{}", rep.to_text());
    for (name, o) in &rep.cases {
        let Outcome::Compared(r) = o else {
            panic!("{name}: not compared")
        };
        assert!(
            r.channels.len() >= 30,
            "{name}: {} channels",
            r.channels.len()
        );
    }
    for c in &CASES {
        let t = Channels::read_csv(&regress::baseline_path(&root().join("regression"), c.name))
            .unwrap();
        assert_eq!(t.rows.len(), 151, "{}: 3 s at 50 Hz", c.name);
        let h = t.names.iter().position(|n| n == "h_m").unwrap();
        let peak = t.rows.iter().fold(0.0f64, |a, r| a.max(r[h].abs()));
        assert!(peak > 1e-3, "{}: peak heave {peak} m", c.name);
    }
}

/// A baseline perturbed by 1e-4 of one channel's range fails that channel only, and the
/// command exits 1 with a table naming the scenario and the channel.
#[test]
fn a_perturbed_baseline_is_caught_naming_scenario_and_channel() {
    let tmp = copy_of_baselines();
    perturb(tmp.path(), "turbulence_seeded", "alpha_rad");
    let rep = regress::regress(&opts(tmp.path(), Some("turbulence_seeded"), false)).unwrap();
    assert!(!rep.pass());
    let Outcome::Compared(r) = &rep.cases[0].1 else {
        panic!("not compared")
    };
    let failed: Vec<&str> = r
        .channels
        .iter()
        .filter(|c| !c.pass)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(failed, ["alpha_rad"]);
    let err = r.worst().unwrap().error;
    // 1e-4 of the range (to 1e-3 of it: the perturbed sample may move the range itself).
    assert!((err / 1e-4 - 1.0).abs() < 1e-3, "normalized error {err}");

    let out = Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .current_dir(root())
        .args(["regress", "--only", "turbulence_seeded", "--dir"])
        .arg(tmp.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("turbulence_seeded: FAIL"), "{text}");
    let line = text.lines().find(|l| l.contains("alpha_rad ")).unwrap();
    let err_text = line.split_whitespace().nth(1).unwrap();
    let shown: f64 = err_text.parse().unwrap();
    assert!(
        (shown / 1e-4 - 1.0).abs() < 2e-3 && line.ends_with("FAIL"),
        "{line}"
    );
    // A looser tolerance passes it.
    let out = Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .current_dir(root())
        .args([
            "regress",
            "--only",
            "turbulence_seeded",
            "--tolerance",
            "2e-4",
            "--dir",
        ])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
}

/// `--rebaseline` in a copy: says which channel changed, restores the run's own numbers
/// (the stored baseline's bytes), after which the suite passes; a missing baseline is an
/// error naming the file until a rebaseline writes it.
#[test]
fn rebaseline_in_a_temporary_copy() {
    let tmp = copy_of_baselines();
    let case = "ch10_flat_plate";
    perturb(tmp.path(), case, "L2_mm");
    let rep = regress::regress(&opts(tmp.path(), Some(case), true)).unwrap();
    assert!(rep.pass());
    let text = rep.to_text();
    assert!(
        text.contains("ch10_flat_plate: rebaselined, 1 of")
            && text.contains("1 beyond the tolerance, largest change L2_mm "),
        "{text}"
    );
    let stored = std::fs::read(regress::baseline_path(&root().join("regression"), case)).unwrap();
    let written = std::fs::read(regress::baseline_path(tmp.path(), case)).unwrap();
    assert!(
        stored == written,
        "the rebaselined file differs from the stored one"
    );
    let rep = regress::regress(&opts(tmp.path(), Some(case), true)).unwrap();
    assert!(
        rep.to_text()
            .contains("ch10_flat_plate: rebaselined, unchanged")
    );

    std::fs::remove_file(regress::baseline_path(tmp.path(), case)).unwrap();
    let e = regress::regress(&opts(tmp.path(), Some(case), false)).unwrap_err();
    assert!(matches!(e, RegressError::MissingBaseline { .. }), "{e}");
    assert!(
        e.to_string().contains("ch10_flat_plate.csv: no baseline"),
        "{e}"
    );
    let rep = regress::regress(&opts(tmp.path(), Some(case), true)).unwrap();
    assert!(
        rep.to_text()
            .contains("ch10_flat_plate: new baseline written")
    );
    assert!(
        regress::regress(&opts(tmp.path(), Some(case), false))
            .unwrap()
            .pass()
    );

    let e = regress::regress(&opts(tmp.path(), Some("nope"), false)).unwrap_err();
    assert!(
        e.to_string()
            .contains("no case named `nope` (cases: ch10_flat_plate"),
        "{e}"
    );
}
