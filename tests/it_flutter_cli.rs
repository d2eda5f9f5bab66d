//! `flutterlab flutter`: the bundled chapter-10 scenarios against the seed's Table 10.8.

use std::path::Path;
use std::process::Command;

/// `flutterlab flutter SCENARIO ARGS --json`'s output, on `threads` rayon threads (default:
/// one per core).
fn flutter_stdout(scenario: &str, args: &[&str], threads: Option<&str>) -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(scenario);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_flutterlab"));
    if let Some(n) = threads {
        cmd.env("RAYON_NUM_THREADS", n);
    }
    let out = cmd
        .arg("flutter")
        .arg(&p)
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn flutter_json(scenario: &str, args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&flutter_stdout(scenario, args, None)).expect("one JSON object")
}

fn speed(v: &serde_json::Value) -> f64 {
    v["flutter_speed_mps"].as_f64().expect("a flutter speed")
}

fn within(got: f64, want: f64, rel: f64) -> bool {
    ((got - want) / want).abs() <= rel
}

#[test]
fn theodorsen_reproduces_table_10_8() {
    // (scenario, --drop, Table 10.8 theoretical value)
    let cases = [
        ("smartbridge_ch10.ron", "", 10.06),
        ("smartbridge_ch10.ron", "H4,A4", 12.12),
        ("smartbridge_ch10.ron", "H4", 10.03),
        ("smartbridge_ch10.ron", "A4", 12.12),
        ("smartbridge_ch10_eccentric.ron", "", 10.53),
        ("smartbridge_ch10_eccentric.ron", "H4,A4", 13.56),
        ("smartbridge_ch10_eccentric.ron", "H4", 10.52),
        ("smartbridge_ch10_eccentric.ron", "A4", 13.64),
    ];
    for (file, drop, want) in cases {
        let mut args = vec!["--method", "theodorsen"];
        if !drop.is_empty() {
            args.extend(["--drop", drop]);
        }
        let v = flutter_json(file, &args);
        let u = speed(&v);
        assert!(within(u, want, 0.03), "{file} --drop {drop}: {u} vs {want}");
        let w = v["flutter_frequency_rad_s"].as_f64().unwrap();
        assert!(
            w > 10.94 && w < 13.89,
            "flutter frequency between ω_h and ω_α: {w}"
        );
    }
}

#[test]
fn selberg_reproduces_table_10_8() {
    let v = flutter_json("smartbridge_ch10.ron", &["--method", "selberg"]);
    assert!(within(speed(&v), 9.02, 0.03), "{v}");
}

/// Table 10.7 (theoretical derivatives): pitch-input control with A = 1.2 and a 135 ms
/// delay. Leading-edge control raises the flutter speed above the uncontrolled deck,
/// trailing-edge control lowers it, and flap inertia ("+ mass") raises the leading case
/// further. The divergence speed of each case is reported too (the eigen analysis of the
/// same deck): with leading-edge control the flat plate diverges statically near 12.5 m/s.
#[test]
fn table_10_7_ordering_and_divergence() {
    use rig::flutter_analysis::{FlutterMethod, analyze};
    let law = |l: bool, t: bool| {
        let e = "Some((gain: RadPerRad(1.2), timing: Delay(delay_s: 0.135)))";
        format!(
            "controller=AmplitudePhase((input: Pitch, leading: {}, trailing: {}))",
            if l { e } else { "None" },
            if t { e } else { "None" }
        )
    };
    let mut table = Vec::new();
    for file in ["smartbridge_ch10.ron", "smartbridge_ch10_eccentric.ron"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(file);
        let mut row = Vec::new();
        for (l, t) in [(false, false), (true, false), (false, true), (true, true)] {
            let ov = scenarios::Override::parse(&law(l, t)).unwrap();
            let s: scenarios::schema::Scenario = scenarios::load_validated(&p, &[ov]).unwrap();
            let r = analyze(&s, FlutterMethod::Theodorsen, &[]).unwrap();
            row.push((r.flutter_speed_mps.unwrap(), r.divergence_speed_mps));
        }
        table.push(row);
    }
    eprintln!("Table 10.7 (flutter, divergence) m/s: none, leading, trailing, both: {table:?}");
    for row in &table {
        let (none, lead, trail) = (row[0].0, row[1].0, row[2].0);
        assert!(lead > none, "leading control raises U_f: {lead} vs {none}");
        assert!(
            trail < none,
            "trailing control lowers U_f: {trail} vs {none}"
        );
    }
    assert!(
        table[1][1].0 > table[0][1].0,
        "flap inertia raises the leading case"
    );
    // Divergence with leading-edge control, independent of the mass terms (a static root).
    let (d0, d1) = (table[0][1].1.unwrap(), table[1][1].1.unwrap());
    assert!(
        (d0 - d1).abs() < 1e-2,
        "static divergence does not depend on inertia: {d0} {d1}"
    );
    assert!(
        table[1][1].1.unwrap() < table[1][1].0,
        "with mass the leading case diverges first"
    );
}

/// The eigen analysis solves its V–g speeds and the divergence scan's blocks in parallel
/// (Theodorsen's method runs both to look for divergence): the report is the same, bit for
/// bit, on one thread and on two.
#[test]
fn flutter_report_is_the_same_for_any_thread_count() {
    let run = |n| flutter_stdout("smartbridge_ch10.ron", &[], Some(n));
    let (one, two) = (run("1"), run("2"));
    let report: serde_json::Value = serde_json::from_slice(&one).unwrap();
    assert!(
        report["divergence_speed_mps"].as_f64().is_some(),
        "{report}"
    );
    assert_eq!(one, two);
}

/// Issue 22: a phase "at the flutter frequency" is printed only when there is a flutter
/// frequency (Table 14.2 with both flaps: none found up to the search limit).
#[test]
fn no_flap_phase_is_printed_without_a_flutter_frequency() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join("table14_2_both.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .arg("flutter")
        .arg(&p)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let none = text.contains("flutter frequency   none found");
    assert_eq!(
        none,
        !text.contains("at the flutter frequency"),
        "a phase is printed exactly when a flutter frequency is:\n{text}"
    );
    let v = flutter_json("table14_2_both.ron", &[]);
    if v["flutter_frequency_rad_s"].is_null() {
        assert!(v["phase_leading_deg"].is_null(), "{v}");
        assert!(v["phase_trailing_deg"].is_null(), "{v}");
    }
}
