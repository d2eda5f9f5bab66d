//! `flutterlab sweep` / `sweep-merge`: determinism over thread counts, shards, errors, the
//! bundled sweep files.

use std::path::{Path, PathBuf};
use std::process::Command;

use campaign::sweep::{LoadedSweep, Shard, SweepError, SweepOptions, Table, merge, run_sweep};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A 2 × 2 sweep (wind speed × release height) with 2 seeds of turbulence: 0.4 s runs and
/// Theodorsen's flutter speed of each point.
fn tiny_sweep(dir: &Path, axis_path: &str) -> PathBuf {
    let text = format!(
        r#"(
    name: "tiny",
    base: "{base}",
    set: ["run.duration_s=0.4", "wind.turbulence=Some((seed: 5))"],
    points: Grid([
        Values(name: Some("wind_mps"), path: "{axis_path}", values: ["8.0", "9.5"]),
        Range(name: Some("release_mm"), path: "release.height_mm", from: 10.0, to: 20.0, n: 2),
    ]),
    seeds: [3, 4],
    time_domain: Some((metrics: [peak_h_mm, peak_alpha_deg, peak_beta_deg, verdict])),
    flutter: Some((method: Theodorsen, divergence: false)),
)"#,
        base = repo("scenarios/smartbridge_ch10.ron").display(),
    );
    let p = dir.join("tiny.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn opts(threads: usize, shard: Option<Shard>) -> SweepOptions {
    SweepOptions {
        threads: Some(threads),
        shard,
        progress: false,
        ..Default::default()
    }
}

#[test]
fn same_csv_bytes_on_one_and_two_threads_and_shards_merge_to_the_whole() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = LoadedSweep::load(tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps")).unwrap();
    assert_eq!(sweep.points.len(), 4);
    let one = run_sweep(&sweep, &opts(1, None)).unwrap();
    let two = run_sweep(&sweep, &opts(2, None)).unwrap();
    let (b1, b2) = (one.to_csv().unwrap(), two.to_csv().unwrap());
    assert_eq!(b1, b2, "the table depends on the thread count");
    // Point-major, seeds in file order, the axes' values in the columns.
    assert_eq!(one.rows.len(), 8);
    let col = |name: &str| one.column(name).unwrap();
    let cells: Vec<(String, String, String, String)> = one
        .rows
        .iter()
        .map(|r| {
            (
                r[0].clone(),
                r[1].clone(),
                r[col("wind_mps")].clone(),
                r[col("release_mm")].clone(),
            )
        })
        .collect();
    assert_eq!(
        cells[0],
        ("0".into(), "3".into(), "8.0".into(), "10.0".into())
    );
    assert_eq!(
        cells[1],
        ("0".into(), "4".into(), "8.0".into(), "10.0".into())
    );
    assert_eq!(
        cells[2],
        ("1".into(), "3".into(), "8.0".into(), "20.0".into())
    );
    assert_eq!(
        cells[7],
        ("3".into(), "4".into(), "9.5".into(), "20.0".into())
    );
    for r in &one.rows {
        assert_eq!(r[col("status")], "ok", "{r:?}");
    }
    // The outputs are the real computations: the peak heave grows with the release height,
    // the seeds change the turbulence and with it the (small) roll, and the flutter speed is that of
    // `flutterlab flutter` (10.08 m/s, Table 10.8: 10.06), the same for every point.
    let num = |r: usize, c: &str| one.rows[r][col(c)].parse::<f64>().unwrap();
    assert!(num(2, "peak_h_mm") > 1.5 * num(0, "peak_h_mm"));
    assert_ne!(
        one.rows[0][col("peak_beta_deg")],
        one.rows[1][col("peak_beta_deg")]
    );
    for r in 0..8 {
        assert!((num(r, "flutter_speed_mps") - 10.079).abs() < 0.01);
    }
    // Shards 0/2 and 1/2 hold the even and the odd points; merged they are the whole table.
    let s0 = run_sweep(&sweep, &opts(2, Some(Shard { k: 0, n: 2 }))).unwrap();
    let s1 = run_sweep(&sweep, &opts(1, Some(Shard { k: 1, n: 2 }))).unwrap();
    assert!(s0.rows.iter().all(|r| r[0] == "0" || r[0] == "2"));
    let p0 = dir.path().join("tiny.shard-0-of-2.csv");
    let p1 = dir.path().join("tiny.shard-1-of-2.csv");
    s0.write_csv(&p0).unwrap();
    s1.write_csv(&p1).unwrap();
    let read = |p: &Path| (p.to_path_buf(), Table::read_csv(p).unwrap());
    let merged = merge(&sweep, &[read(&p1), read(&p0)]).unwrap();
    assert_eq!(merged.to_csv().unwrap(), b1);
    // A missing shard is refused, and so is a shard given twice.
    let e = merge(&sweep, &[read(&p0)]).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, SweepError::Merge { .. }) && msg.contains("2 of 4 points missing (1, 3"),
        "{msg}"
    );
    let e = merge(&sweep, &[read(&p0), read(&p1), read(&p0)]).unwrap_err();
    assert!(e.to_string().contains("shards overlap"), "{e}");
}

#[test]
fn a_bad_path_in_an_axis_names_the_sweep_file_and_the_axis() {
    let dir = tempfile::tempdir().unwrap();
    let p = tiny_sweep(dir.path(), "wind.mean_sped.0.speed_mps");
    let e = LoadedSweep::load(&p).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SweepError::Axis { .. }), "{msg}");
    assert!(msg.starts_with(&p.display().to_string()), "{msg}");
    assert!(
        msg.contains("axis 0 `wind_mps`, value `8.0`") && msg.contains("mean_sped"),
        "{msg}"
    );
    // A value of the wrong type in the second axis names that axis.
    let text = std::fs::read_to_string(tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps"))
        .unwrap()
        .replace(
            "from: 10.0, to: 20.0, n: 2",
            "from: 10.0, to: 20.0, n: 2, template: Some(\"high\")",
        );
    std::fs::write(&p, text).unwrap();
    let msg = LoadedSweep::load(&p).unwrap_err().to_string();
    assert!(msg.contains("axis 1 `release_mm`"), "{msg}");
}

/// A grid too large to hold (a typo in `n`) and a file that is not UTF-8 are refused with
/// the file named, before anything is allocated.
#[test]
fn a_huge_grid_and_a_non_utf8_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps");
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("n: 2)", "n: 100000000000)");
    std::fs::write(&p, text).unwrap();
    let msg = LoadedSweep::load(&p).unwrap_err().to_string();
    assert!(
        msg.starts_with(&p.display().to_string()) && msg.contains("200000000000 points"),
        "{msg}"
    );
    let mut bytes = std::fs::read(tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps")).unwrap();
    bytes.splice(40..40, [0xff, 0xfe]);
    std::fs::write(&p, bytes).unwrap();
    let msg = LoadedSweep::load(&p).unwrap_err().to_string();
    assert!(msg.contains(&format!("{}:", p.display())), "{msg}");
}

#[test]
fn a_table_of_another_sweep_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = LoadedSweep::load(tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps")).unwrap();
    let mut header = sweep.header();
    header.swap(2, 3);
    let t = Table {
        header,
        rows: Vec::new(),
    };
    let e = merge(&sweep, &[(dir.path().join("other.csv"), t)]).unwrap_err();
    assert!(
        e.to_string().contains("other.csv: the header differs")
            && e.to_string().contains("column 3"),
        "{e}"
    );
}

#[test]
fn the_cli_writes_the_table_and_a_heat_map_and_merges_shards() {
    let dir = tempfile::tempdir().unwrap();
    let p = tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps");
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_flutterlab");
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let ps = p.to_str().unwrap();
    let os = out.to_str().unwrap();
    run(&["sweep", ps, "--out", os, "--threads", "2", "--quiet"]);
    let whole = std::fs::read(out.join("tiny.csv")).unwrap();
    let svg = std::fs::read_to_string(out.join("tiny.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("<rect"),
        "a heat map"
    );
    let shards = dir.path().join("shards");
    let ss = shards.to_str().unwrap();
    run(&["sweep", ps, "--out", ss, "--shard", "0/2", "--quiet"]);
    run(&["sweep", ps, "--out", ss, "--shard", "1/2", "--quiet"]);
    let merged = dir.path().join("merged.csv");
    run(&[
        "sweep-merge",
        ps,
        shards.join("tiny.shard-0-of-2.csv").to_str().unwrap(),
        shards.join("tiny.shard-1-of-2.csv").to_str().unwrap(),
        "-o",
        merged.to_str().unwrap(),
        "--no-plots",
    ]);
    assert_eq!(std::fs::read(&merged).unwrap(), whole);
    let o = Command::new(bin)
        .args(["sweep-merge", ps])
        .arg(shards.join("tiny.shard-1-of-2.csv"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
}

#[test]
fn every_bundled_sweep_loads_and_checks_its_axes() {
    let mut n = 0;
    for e in std::fs::read_dir(repo("sweeps")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            let s = LoadedSweep::load(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.points.is_empty() && !s.output_columns().is_empty());
            n += 1;
        }
    }
    assert!(
        n >= 6,
        "the six bundled sweeps (Fig 10.12 a/b, 14.1 a/b, 14.6, 14.7)"
    );
}

/// Issue 22: Ctrl-C discarded every finished point. Rows go to `<table>.partial` as they
/// finish; a rerun reuses them (a doctored kept row comes back as written), the completed
/// table is the same bytes as one run in one go, and an interrupt says what was kept.
#[test]
fn an_interrupted_sweep_keeps_its_rows_and_resumes() {
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    let dir = tempfile::tempdir().unwrap();
    let sweep = LoadedSweep::load(tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps")).unwrap();
    let whole = run_sweep(&sweep, &opts(2, None)).unwrap();
    let partial = dir.path().join("tiny.csv.partial");
    // An interrupted run that finished rows 0..3, one of them doctored to prove reuse.
    let mut kept = Table {
        header: whole.header.clone(),
        rows: whole.rows[..3].to_vec(),
    };
    let pk = kept.column("peak_h_mm").unwrap();
    kept.rows[1][pk] = "123.456".into();
    kept.write_csv(&partial).unwrap();
    // Ctrl-C before anything new runs: the kept rows are counted, nothing is lost.
    let flag = Arc::new(AtomicBool::new(true));
    let o = SweepOptions {
        interrupt: Some(flag.clone()),
        partial: Some(partial.clone()),
        ..opts(2, None)
    };
    let e = run_sweep(&sweep, &o).unwrap_err();
    let kept = e
        .interrupted()
        .and_then(|i| i.kept.as_ref())
        .expect("an interrupted sweep");
    assert_eq!((kept.rows, kept.total), (3, 8), "{e}");
    assert!(
        e.to_string()
            .contains("run the same command again to resume")
    );
    assert_eq!(Table::read_csv(&partial).unwrap().rows.len(), 3);
    // Resume: the five missing rows run, the kept ones are reused.
    flag.store(false, std::sync::atomic::Ordering::SeqCst);
    let resumed = run_sweep(&sweep, &o).unwrap();
    assert_eq!(resumed.rows[1][pk], "123.456", "the kept row is reused");
    let mut fixed = resumed.clone();
    fixed.rows[1][pk] = whole.rows[1][pk].clone();
    assert_eq!(fixed.to_csv().unwrap(), whole.to_csv().unwrap());
    assert_eq!(
        Table::read_csv(&partial).unwrap().rows.len(),
        8,
        "every row kept"
    );
}

/// Issue 22: `sweep --out /proc/x` failed after computing everything, without the path;
/// non-converged points made the bundled Fig 10.12/14.1 sweeps always exit 1.
#[test]
fn outputs_are_checked_first_and_non_converged_points_are_data() {
    let dir = tempfile::tempdir().unwrap();
    let p = tiny_sweep(dir.path(), "wind.mean_speed.0.speed_mps");
    let t0 = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_flutterlab"))
        .args([
            "sweep",
            p.to_str().unwrap(),
            "--out",
            "/proc/flutterlab/x",
            "--quiet",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("/proc/flutterlab/x"), "{err}");
    assert!(t0.elapsed().as_secs_f64() < 5.0, "checked before the work");
    // The exit rule on tables with every kind of row.
    use campaign::sweep::SweepOutcome;
    let t = |statuses: &[&str]| Table {
        header: vec!["point".into(), "status".into()],
        rows: statuses
            .iter()
            .enumerate()
            .map(|(k, s)| vec![k.to_string(), s.to_string()])
            .collect(),
    };
    let mixed = SweepOutcome::of(&t(&["ok", "not_converged: delay phase did not converge"]));
    assert_eq!((mixed.ok, mixed.not_converged, mixed.failed), (1, 1, 0));
    assert!(!mixed.is_failure(false));
    assert!(mixed.is_failure(true), "--strict");
    assert!(
        SweepOutcome::of(&t(&["not_converged: x"])).is_failure(false),
        "none converged"
    );
    assert!(SweepOutcome::of(&t(&["ok", "error: x"])).is_failure(false));
}
