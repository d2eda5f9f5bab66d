//! The compare report: one self-contained, deterministic HTML file with the documented
//! sections and inline SVG plots; the Rerun overlay holds measured and model per run.

use campaign::channels::{CHANNEL_UNITS, CHANNELS};
use campaign::compare::{
    ChannelComparison, CompareReport, EquationError, Finding, FitHeatmap, FlutterComparison,
    LjungBoxResult, Modal, ModeComparison, ModeEstimate, OperatingPoint, ResidualSpectrum,
    RunComparison, RunSeries, SlidingError, Thresholds, XcorrResult,
};
use campaign::report;

/// A decaying heave-like signal, m.
fn signal(t: f64, f_hz: f64, zeta: f64, a: f64) -> f64 {
    let w = std::f64::consts::TAU * f_hz;
    a * (-zeta * w * t).exp() * (w * t).cos()
}

fn channel(
    name: &str,
    fit: f64,
    ceiling: f64,
    has_signal: bool,
    flagged: bool,
) -> ChannelComparison {
    let f_hz: Vec<f64> = (0..65).map(|i| i as f64 * 100.0 / 64.0).collect();
    let floor = 1e-9;
    // A residual peak at 1.6 Hz when flagged, else on the floor.
    let psd = f_hz
        .iter()
        .map(|&f| {
            if flagged && (f - 1.5625).abs() < 1e-9 {
                40.0 * floor
            } else {
                floor
            }
        })
        .collect();
    ChannelComparison {
        name: name.into(),
        fit_pct: fit,
        ceiling_pct: ceiling,
        residual_rms: 2e-4,
        noise_rms: 1e-4,
        signal_std: if has_signal { 5e-3 } else { 1e-5 },
        has_signal,
        ljung_box: LjungBoxResult {
            lags: 20,
            q: if flagged { 180.0 } else { 18.0 },
            p_value: if flagged { 1e-12 } else { 0.58 },
            white: !flagged,
        },
        xcorr_flap: (!name.starts_with("flap")).then(|| XcorrResult {
            input: "flap_l1".into(),
            peak: 0.04,
            lag_s: 0.12,
            bound: 0.058,
            significant: false,
        }),
        spectrum: ResidualSpectrum {
            f_hz,
            psd,
            noise_floor: floor,
            peak_hz: flagged.then_some(1.5625),
            peak_over_floor: flagged.then_some(40.0),
            resolution_hz: flagged.then_some(0.33),
            peak_mode: None,
        },
        sliding_error: SlidingError {
            window_s: 0.5,
            t_s: vec![0.25, 0.75],
            rms: vec![2e-4, 1e-4],
        },
        flagged,
        reasons: if flagged {
            vec![
                "residual RMS 2.0 × noise".into(),
                "residual not white (p = 1e-12)".into(),
            ]
        } else {
            vec![]
        },
    }
}

fn run(id: &str, wind: f64, repeat: u32, op: usize, f_data: f64, flagged_h: bool) -> RunComparison {
    let dt = 0.01;
    let t_s: Vec<f64> = (0..300).map(|i| i as f64 * dt).collect();
    let mut measured = Vec::new();
    let mut model = Vec::new();
    for (k, _) in CHANNELS.iter().enumerate() {
        let (a, f) = match k {
            0 => (0.01, f_data),
            1 => (0.02, 3.1),
            2 => (0.01, 2.6),
            3 => (0.05, 3.1), // flap l1 moves
            _ => (0.0, 1.0),
        };
        measured.push(
            t_s.iter()
                .map(|&t| signal(t, f, 0.02, a))
                .collect::<Vec<_>>(),
        );
        model.push(
            t_s.iter()
                .map(|&t| signal(t, f * 1.01, 0.025, a))
                .collect::<Vec<_>>(),
        );
    }
    let channels = CHANNELS
        .iter()
        .enumerate()
        .map(|(k, n)| channel(n, 90.0 - k as f64, 95.0, k <= 3, k == 0 && flagged_h))
        .collect();
    RunComparison {
        id: id.into(),
        data: format!("data/{id}.csv"),
        model: "smartbridge ch10".into(),
        wind_mps: wind,
        control: "none".into(),
        repeat,
        operating_point: op,
        n_samples: 300,
        dt_s: dt,
        repairs: String::new(),
        data_trip_s: None,
        model_trip_s: None,
        channels,
        equation_error: ["h", "alpha", "beta"]
            .iter()
            .map(|d| EquationError {
                dof: (*d).into(),
                rms: 0.02,
                model_rms: 0.01,
                ratio: 2.0,
            })
            .collect(),
        modes: vec![ModeEstimate {
            channel: "h".into(),
            method: "envelope".into(),
            data: Some(Modal {
                freq_hz: f_data,
                damping: 0.02,
            }),
            model_replay: Some(Modal {
                freq_hz: 2.0,
                damping: 0.025,
            }),
            amplitude_dependence: vec![],
            damping_interval: None,
            freq_interval_hz: None,
            note: None,
        }],
        series: RunSeries {
            decimation: 2,
            t_s,
            measured,
            model,
        },
    }
}

/// Two operating points of case `none`: 4 m/s with three repeats (heave identified at 2.0,
/// 2.1, 2.3 Hz) and 8 m/s with one run whose estimate (3.0 Hz) is too far from the model's
/// heave (2.0 Hz) to count. The run id carries markup to check escaping.
fn sample_report() -> CompareReport {
    let runs = vec![
        run("r1 <b&>", 4.0, 0, 0, 2.0, true),
        run("r2", 4.0, 1, 0, 2.1, false),
        run("r3", 4.0, 2, 0, 2.3, false),
        run("r4", 8.0, 0, 1, 3.0, false),
    ];
    let heave = |w: f64| ModeComparison {
        mode: "heave".into(),
        model: Modal {
            freq_hz: 2.0,
            damping: 0.03 - 0.002 * w,
        },
        data: None,
        method: "envelope".into(),
        note: None,
    };
    let operating_points = vec![
        OperatingPoint {
            label: "none @ 4.0 m/s".into(),
            control: "none".into(),
            wind_mps: 4.0,
            runs: vec![0, 1, 2],
            modes: vec![heave(4.0)],
        },
        OperatingPoint {
            label: "none @ 8.0 m/s".into(),
            control: "none".into(),
            wind_mps: 8.0,
            runs: vec![3],
            modes: vec![heave(8.0)],
        },
    ];
    let nc = CHANNELS.len();
    CompareReport {
        campaign: "test campaign".into(),
        manifest: "campaign.ron".into(),
        models: vec!["smartbridge ch10".into()],
        channels: CHANNELS.iter().map(|s| s.to_string()).collect(),
        channel_units: CHANNEL_UNITS.iter().map(|s| s.to_string()).collect(),
        runs,
        heatmap: FitHeatmap {
            channels: CHANNELS.iter().map(|s| s.to_string()).collect(),
            operating_points: operating_points.iter().map(|o| o.label.clone()).collect(),
            fit_pct: (0..nc)
                .map(|k| {
                    vec![
                        (k <= 3).then_some(90.0 - k as f64),
                        (k <= 3).then_some(85.0),
                    ]
                })
                .collect(),
            ceiling_pct: (0..nc).map(|_| vec![Some(95.0), Some(96.0)]).collect(),
            flagged: (0..nc).map(|k| vec![k == 0, false]).collect(),
        },
        operating_points,
        flutter: vec![FlutterComparison {
            control: "none".into(),
            predicted_mps: Some(15.2),
            predicted_freq_hz: Some(2.7),
            seen_mps: None,
            seen_basis: "no run above 8 m/s".into(),
            max_wind_mps: 8.0,
        }],
        findings: vec![Finding {
            sentence: "heave fails at none @ 4.0 m/s, residual peak near 1.6 Hz".into(),
            channel: Some("h".into()),
            operating_points: vec!["none @ 4.0 m/s".into()],
            evidence: vec!["fit 90.0 % of ceiling 95.0 %".into()],
            score: 5.0,
            following: Vec::new(),
        }],
        at_ceiling_everywhere: false,
        thresholds: Thresholds {
            residual_over_noise: 0.1,
            ljung_box_alpha: 0.01,
            min_signal_to_noise: 3.0,
        },
    }
}

#[test]
fn the_html_report_is_one_self_contained_deterministic_file() {
    let r = sample_report();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.html");
    report::write_html(&r, &path).unwrap();
    let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(files.len(), 1, "one file, nothing beside it");
    let html = std::fs::read_to_string(&path).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    for id in [
        "findings",
        "heatmap",
        "flutter",
        "vg",
        "runs",
        "spectra",
        "whiteness",
        "equation-error",
        "modes",
    ] {
        assert!(
            html.contains(&format!("<section id=\"{id}\">")),
            "section {id}"
        );
    }
    // Findings come first, with their evidence.
    let f = html.find("<section id=\"findings\">").unwrap();
    assert!(f < html.find("<section id=\"heatmap\">").unwrap());
    assert!(
        html.contains("heave fails at none @ 4.0 m/s")
            && html.contains("fit 90.0 % of ceiling 95.0 %")
    );
    assert!(html.contains("does not reach the noise ceiling everywhere"));
    // Plots: 1 heat map + 1 V–g + 4 runs × (h, α, β, flap l1) overlays, each with its residual
    // plot, + 4 runs × 3 spectra.
    assert_eq!(html.matches("<svg").count(), 1 + 1 + 16 + 16 + 12);
    assert_eq!(
        html.matches("<details>").count(),
        8,
        "runs and spectra collapsible per run"
    );
    assert!(html.contains("Without signal (not plotted): flap l2"));
    // Self-contained: no URL, no script, no external resource.
    for bad in [
        "http", "<script", "<link", "src=", "<img", "@import", "url(",
    ] {
        assert!(!html.contains(bad), "found {bad:?}");
    }
    // Text is escaped, in the page and in the plots.
    assert!(!html.contains("r1 <b&>"));
    assert!(html.contains("r1 &lt;b&amp;&gt;"));
    // Display units: the 1.6 Hz residual peak, heave table in mm.
    assert!(html.contains("heave 1.56 Hz (40.0× floor)"));
    assert!(
        html.contains("<td>0.2 mm</td><td>0.1 mm</td>"),
        "residual and noise RMS in mm"
    );
    // Deterministic bytes.
    let again = dir.path().join("again.html");
    report::write_html(&r, &again).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
    // Unwritable path: an error naming it.
    let bad = dir.path().join("missing/report.html");
    let e = report::write_html(&r, &bad).unwrap_err().to_string();
    assert!(e.contains("missing"), "{e}");
}

#[test]
fn the_vg_data_spread_over_repeats_and_leave_out_other_modes() {
    let r = sample_report();
    let modes = report::html::vg_modes(&r, "none");
    assert_eq!(modes.len(), 1);
    let m = &modes[0];
    assert_eq!(m.label, "heave");
    // Model at both wind speeds, in wind order.
    assert_eq!(m.model.len(), 2);
    assert_eq!((m.model[0].0, m.model[1].0), (4.0, 8.0));
    assert!((m.model[1].2 - 0.014).abs() < 1e-12);
    // Data: only 4 m/s (the 8 m/s estimate at 3.0 Hz is 50 % off the model's 2.0 Hz).
    assert_eq!(m.data.len(), 1);
    let (w, f, d) = m.data[0];
    assert_eq!(w, 4.0);
    assert_eq!((f.lo, f.mid, f.hi), (2.0, 2.1, 2.3));
    assert_eq!((d.lo, d.mid, d.hi), (0.02, 0.02, 0.02));
}

#[test]
fn at_ceiling_everywhere_says_so() {
    let mut r = sample_report();
    r.at_ceiling_everywhere = true;
    r.findings.clear();
    let html = report::render_html(&r).unwrap();
    assert!(html.contains("The model reaches the noise ceiling on every channel."));
    assert!(!html.contains("does not reach"));
}

#[test]
fn the_rrd_overlay_holds_measured_and_model_per_run_in_display_units() {
    let r = sample_report();
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("compare.rrd");
    report::write_rrd(&r, &rrd, true).unwrap();
    let s = viewer::read_rrd_summary(&rrd).unwrap();
    for run in ["r2", "r3", "r4"] {
        for (k, ch) in CHANNELS.iter().enumerate() {
            for kind in ["measured", "model"] {
                let p = format!("runs/{run}/{kind}/{ch}");
                // The deck's channels and the moving flap l1; the fixed flaps (no signal,
                // `sample_report`) are left out, as in the HTML report.
                if k > 3 {
                    assert!(!s.entities.contains_key(&p), "{p}");
                    continue;
                }
                assert_eq!(
                    s.entities.get(&p).map(|e| e.temporal_rows),
                    Some(300),
                    "{p}"
                );
                assert!(s.entities[&p].timelines.contains("time"), "{p}");
            }
        }
    }
    assert!(s.has_blueprint);
    // Heave in mm: the first measured sample of r2 is 0.01 m = 10 mm.
    let rows = viewer::read_rrd_f64_rows(&rrd, "runs/r2/measured/h", "Scalars:scalars").unwrap();
    assert!((rows[0].1[0] - 10.0).abs() < 1e-12, "{:?}", rows[0]);
    // Pitch in degrees: 0.02 rad.
    let rows =
        viewer::read_rrd_f64_rows(&rrd, "runs/r2/measured/alpha", "Scalars:scalars").unwrap();
    assert!((rows[0].1[0] - 0.02f64.to_degrees()).abs() < 1e-12);
}
