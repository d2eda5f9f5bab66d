//! The model ladder for people: one row per model (baseline, then each added effect) with
//! its parameters, train and held-out fit per operating point, ΔBIC, residual whiteness and
//! modal errors (frequency and damping of the deck's modes against the data's),
//! as one self-contained HTML page (the plot helpers of [`crate::report::plots`]), the
//! [`Diagnosis`] JSON beside it, and a Rerun overlay of measured against each model's traces.
//!
//! Fit is shown as residual RMS over noise RMS (1 = the noise ceiling) and as fit % against
//! its ceiling per channel and operating point (the heat map of `compare`, held out).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, anyhow};

use super::evaluate::Evaluator;
#[cfg(feature = "viewer")]
use super::evaluate::Model;
use super::{Diagnosis, ModelScore};
#[cfg(feature = "viewer")]
use crate::channels::CHANNEL_UNITS;
use crate::channels::CHANNELS;
use crate::plot::{self, BarChart};
#[cfg(feature = "viewer")]
use crate::report::display_unit;
use crate::report::html::escape;
use crate::report::plots::{FitMap, fit_map};

const CSS: &str = "body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}\
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.6em}\
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}\
th,td{border:1px solid #ddd;padding:2px 6px;text-align:right}th{background:#f3f3f3}\
td.l,th.l{text-align:left}.ok{color:#1a7f37}.bad{color:#b42318}.note{color:#666;font-size:.85em}";

fn f(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".into()
    }
}

/// The ladder page.
pub fn render_html(d: &Diagnosis) -> Result<String> {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n",
        escape(&format!("diagnose: {}", d.campaign))
    );
    let _ = writeln!(
        h,
        "<h1>Model ladder: {}</h1>\n<p class=\"note\">{} runs, held out by {} ({}); residual RMS is shown as a multiple of the noise RMS (1 = the noise ceiling).</p>",
        escape(&d.campaign),
        d.n_runs,
        escape(&d.held_out_by),
        escape(&d.groups.join(", "))
    );
    let _ = writeln!(
        h,
        "<section id=\"verdict\"><h2>Verdict</h2><p><b>{}</b></p><ul>",
        escape(&d.verdict_text)
    );
    for r in &d.reasons {
        let _ = writeln!(h, "<li>{}</li>", escape(r));
    }
    h.push_str("</ul></section>\n");

    if !d.calibration.is_empty() {
        h.push_str("<section id=\"calibration\"><h2>Calibration</h2><p class=\"note\">Nuisance parameters fitted with their priors before any effect is ranked (and refitted with each effect): θ is the relative change of the nominal value; the interval is the run-clustered sandwich. Laser bias and drift are profiled out of every run.</p><table><tr><th class=\"l\">nuisance</th><th>θ %</th><th>± 95 % %</th><th>prior %</th><th class=\"l\">determined by the data</th></tr>\n");
        for c in &d.calibration {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                escape(&c.name),
                f(100.0 * c.theta, 2),
                f(100.0 * c.ci95, 2),
                f(100.0 * c.prior_width, 1),
                if c.determined {
                    "yes"
                } else {
                    "no: the prior's"
                }
            );
        }
        h.push_str("</table></section>\n");
    }
    if let Some(m) = d.ladder.last() {
        h.push_str("<section id=\"location\"><h2>Where the residual lives</h2><p class=\"note\">The last model's held-out residual: each part's share of the excess over the noise and its RMS over the noise.</p>\n");
        for (what, v) in [
            ("channel", &m.location.channels),
            ("control case", &m.location.cases),
            ("wind speed", &m.location.winds),
            ("frequency band", &m.location.bands),
        ] {
            let _ = writeln!(
                h,
                "<table><tr><th class=\"l\">{what}</th><th>share of the excess %</th><th>× noise</th></tr>"
            );
            for s in v {
                let _ = writeln!(
                    h,
                    "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td></tr>",
                    escape(&s.label),
                    s.percent_text(1),
                    f(s.ratio, 3)
                );
            }
            h.push_str("</table>\n");
        }
        h.push_str("</section>\n");
    }

    let cats: Vec<String> = d.ladder.iter().map(|m| m.label.clone()).collect();
    let ratio = BarChart {
        title: "residual / noise RMS per model".into(),
        y_label: "residual RMS / noise RMS".into(),
        categories: cats.clone(),
        groups: vec![
            (
                "train".into(),
                d.ladder.iter().map(|m| Some(m.train_ratio)).collect(),
            ),
            (
                "held out".into(),
                d.ladder.iter().map(|m| Some(m.heldout_ratio)).collect(),
            ),
        ],
        reference: Some(("noise ceiling".into(), 1.0)),
    };
    let bic = BarChart {
        title: "ΔBIC against the previous model".into(),
        y_label: "ΔBIC".into(),
        categories: cats,
        groups: vec![(
            "ΔBIC".into(),
            d.ladder.iter().map(|m| Some(m.delta_bic)).collect(),
        )],
        reference: Some(("−10".into(), -10.0)),
    };
    h.push_str("<section id=\"ladder\"><h2>Ladder</h2>\n");
    h.push_str(&plot::inline(&plot::bar_chart(&ratio)?));
    h.push_str(&plot::inline(&plot::bar_chart(&bic)?));
    h.push_str("<table><tr><th class=\"l\">model</th><th>train</th><th>held out</th><th>ΔBIC</th><th>held-out stat</th><th>n_eff</th><th>white %</th><th>max |Δf| %</th><th>max |Δζ|</th><th class=\"l\">worst</th><th class=\"l\">parameters (95 %)</th></tr>\n");
    for m in &d.ladder {
        let params: Vec<String> = m
            .parameters
            .iter()
            .filter(|p| !p.nuisance)
            .map(|p| {
                format!(
                    "{} = {} ± {}{}{}",
                    p.name,
                    plot::fmt_num(p.value),
                    plot::fmt_num(p.ci95),
                    p.unit_suffix(),
                    if p.identifiable {
                        ""
                    } else {
                        " (not identifiable)"
                    }
                )
            })
            .collect();
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{} ({}×)</td><td class=\"l\">{}</td></tr>",
            escape(&m.label),
            f(m.train_ratio, 3),
            if m.within_noise { "ok" } else { "bad" },
            f(m.heldout_ratio, 3),
            f(m.delta_bic, 0),
            f(m.heldout_stat, 0),
            f(m.n_eff, 0),
            f(100.0 * m.white_fraction, 0),
            f(m.max_freq_error_pct.unwrap_or(f64::NAN), 2),
            f(m.max_damping_error.unwrap_or(f64::NAN), 4),
            escape(&m.worst.0),
            f(m.worst.1, 2),
            escape(&params.join("; "))
        );
    }
    h.push_str("</table></section>\n");

    if !d.screening.is_empty() {
        h.push_str("<section id=\"screening\"><h2>Screening</h2><p class=\"note\">Score statistic of each candidate against the model of its ladder step, the nuisance re-optimized (a short profile for whole ticks), as a share of that model's excess over the noise.</p><table><tr><th>step</th><th class=\"l\">effect</th><th>predicted drop</th><th>share of excess %</th><th class=\"l\">meaning</th></tr>\n");
        for s in &d.screening {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                s.step + 1,
                escape(&s.effect),
                f(s.predicted_drop, 1),
                f(100.0 * s.explained_fraction, 1),
                escape(&s.meaning)
            );
        }
        h.push_str("</table></section>\n");
    }

    h.push_str("<section id=\"operating-points\"><h2>Held-out fit per operating point</h2>\n");
    for m in &d.ladder {
        h.push_str(&plot::inline(&heat(m)?));
        let _ = writeln!(
            h,
            "<table><tr><th class=\"l\">{}</th><th>train ×noise</th><th>held out ×noise</th></tr>",
            escape(&m.label)
        );
        for o in &m.operating_points {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td></tr>",
                escape(&o.label),
                f(o.train_ratio, 3),
                f(o.heldout_ratio, 3)
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("</section>\n");

    h.push_str("<section id=\"modes\"><h2>Modal errors per operating point</h2><p class=\"note\">Deck modes identified by ERA from the measured free decays and, by the same method, from each model's held-out prediction (medians over the runs); a mode is listed under the deck channel that shows it most.</p>\n");
    for m in &d.ladder {
        let _ = writeln!(
            h,
            "<table><tr><th class=\"l\">{}</th><th class=\"l\">mode</th><th>f data Hz</th><th>f model Hz</th><th>Δf %</th><th>ζ data</th><th>ζ model</th><th>Δζ</th><th>runs</th></tr>",
            escape(&m.label)
        );
        for o in &m.operating_points {
            for e in &o.modes {
                let _ = writeln!(
                    h,
                    "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(&o.label),
                    escape(&e.channel),
                    f(e.data_freq_hz, 3),
                    f(e.model_freq_hz, 3),
                    f(e.freq_error_pct, 2),
                    f(e.data_damping, 4),
                    f(e.model_damping, 4),
                    f(e.damping_error, 4),
                    e.runs
                );
            }
        }
        h.push_str("</table>\n");
    }
    h.push_str("</section>\n</body>\n</html>\n");
    Ok(h)
}

/// Held-out fit % against its ceiling: channels × operating points of one model.
fn heat(m: &ModelScore) -> Result<String> {
    let rows: Vec<String> = CHANNELS
        .iter()
        .filter(|c| {
            m.runs
                .iter()
                .any(|r| r.channels.iter().any(|x| x.name == **c))
        })
        .map(|c| c.to_string())
        .collect();
    let cols: Vec<String> = m.operating_points.iter().map(|o| o.label.clone()).collect();
    let cell = |row: &str, o: usize, pick: &dyn Fn(&super::ChannelScore) -> f64| -> Option<f64> {
        let v: Vec<f64> = m
            .runs
            .iter()
            .filter(|r| r.operating_point == o)
            .flat_map(|r| r.channels.iter())
            .filter(|c| c.name == row)
            .map(pick)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let hm = FitMap {
        title: format!("{}: held-out fit % / ceiling %", m.label),
        rows: rows.clone(),
        cols: cols.clone(),
        fit_pct: rows
            .iter()
            .map(|r| {
                (0..cols.len())
                    .map(|o| cell(r, o, &|c| c.heldout_fit_pct))
                    .collect()
            })
            .collect(),
        ceiling_pct: rows
            .iter()
            .map(|r| {
                (0..cols.len())
                    .map(|o| cell(r, o, &|c| c.ceiling_pct))
                    .collect()
            })
            .collect(),
        flagged: Vec::new(),
    };
    Ok(fit_map(&hm)?)
}

/// Writes `dir/diagnosis.json` and `dir/ladder.html`.
pub fn write_report(d: &Diagnosis, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let json = dir.join("diagnosis.json");
    std::fs::write(&json, serde_json::to_string_pretty(d)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    let html = dir.join("ladder.html");
    std::fs::write(&html, render_html(d)?)
        .with_context(|| format!("writing {}", html.display()))?;
    Ok(())
}

/// One channel in display units: (unit, measured, model).
#[cfg(feature = "viewer")]
type Scaled = (String, Vec<f64>, Vec<f64>);

#[cfg(feature = "viewer")]
fn slug(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect::<String>()
        .trim_matches('_')
        .to_string()
}

/// Writes measured against every ladder model's traces to an `.rrd`: one overlay run per
/// (campaign run, model), id `<run>__<model>` (Rerun escapes `@`), channels in display units (mm, deg).
#[cfg(feature = "viewer")]
pub fn write_rrd(ev: &Evaluator, ladder: &[ModelScore], path: &Path) -> Result<()> {
    let mut series = Vec::new();
    for m in ladder {
        for i in 0..ev.runs.len() {
            let model = Model {
                effects: m.effects.clone(),
                theta: m.theta.clone(),
            };
            let ys = ev.model_series(i, &model)?;
            series.push((format!("{}__{}", ev.runs[i].id, slug(&m.label)), i, ys));
        }
    }
    let scaled: Vec<Vec<Scaled>> = series
        .iter()
        .map(|(_, i, ys)| {
            let r = &ev.runs[*i];
            r.channels
                .iter()
                .zip(ys)
                .zip(&r.measured)
                .map(|((&k, y), meas)| {
                    let (u, fct) = display_unit(CHANNEL_UNITS[k]);
                    (
                        u,
                        meas.iter().map(|v| v * fct).collect(),
                        y.iter().map(|v| v * fct).collect(),
                    )
                })
                .collect()
        })
        .collect();
    let runs: Vec<viewer::overlay::OverlayRun<'_>> = series
        .iter()
        .zip(&scaled)
        .map(|((id, i, _), chans)| viewer::overlay::OverlayRun {
            id,
            t_s: &ev.runs[*i].t_s,
            channels: ev.runs[*i]
                .channels
                .iter()
                .zip(chans)
                .map(|(&k, (u, meas, model))| viewer::overlay::OverlayChannel {
                    name: CHANNELS[k],
                    unit: u,
                    measured: meas,
                    model,
                })
                .collect(),
        })
        .collect();
    viewer::overlay::write_overlay(path, "flutterlab diagnose", &runs, false)
        .map_err(|e| anyhow!("writing {}: {e}", path.display()))
}

/// Without the `viewer` feature: the error that says so.
#[cfg(not(feature = "viewer"))]
pub fn write_rrd(_ev: &Evaluator, _ladder: &[ModelScore], path: &Path) -> Result<()> {
    Err(anyhow!(
        "{}: this build has no Rerun support (the `viewer` cargo feature)",
        path.display()
    ))
}
