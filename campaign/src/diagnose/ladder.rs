//! The model ladder for people: one row per model (baseline, then each added effect) with
//! its parameters, train and held-out fit per operating point, ΔBIC, residual whiteness and
//! modal errors (frequency and damping of the deck's modes against the data's),
//! as one self-contained HTML page (the report's style and fit map, [`crate::plot`]'s bars), the
//! [`Diagnosis`] JSON beside it, and a Rerun overlay of measured against each model's traces.
//!
//! Fit is shown as residual RMS over noise RMS (1 = the noise ceiling) and as fit % against
//! its ceiling per channel and operating point (the heat map of `compare`, held out).

use std::path::Path;

use crate::{Result, io_error};
use maud::{Markup, html};

use super::evaluate::Evaluator;
#[cfg(feature = "viewer")]
use super::evaluate::Model;
use super::{Diagnosis, ModelScore};
#[cfg(feature = "viewer")]
use crate::channels::CHANNEL_UNITS;
use crate::channels::CHANNELS;
use crate::plot::{BarChart, bar_chart, fmt_num};
#[cfg(feature = "viewer")]
use crate::report::display_unit;
use crate::report::html::{fixed, page, svg};
use crate::report::plots::{FitMap, fit_map};

/// The ladder page.
pub fn render_html(d: &Diagnosis) -> Result<String> {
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
    let bars = [bar_chart(&ratio)?, bar_chart(&bic)?];
    let heats = d.ladder.iter().map(heat).collect::<Result<Vec<_>>>()?;
    let body = html! {
        h1 { "Model ladder: " (d.campaign) }
        p.note {
            (d.n_runs) " runs, held out by " (d.held_out_by) " (" (d.groups.join(", "))
            "); residual RMS is shown as a multiple of the noise RMS (1 = the noise ceiling)."
        }
        section id="verdict" {
            h2 { "Verdict" }
            p { b { (d.verdict_text) } }
            ul { @for r in &d.reasons { li { (r) } } }
        }
        (calibration_section(d))
        (location_section(d))
        (ladder_section(d, &bars))
        (screening_section(d))
        (operating_points_section(d, &heats))
        (modes_section(d))
    };
    Ok(page(&format!("diagnose: {}", d.campaign), body))
}

/// The parameters of `m` other than the nuisance, with their 95 % intervals.
fn parameters_text(m: &ModelScore) -> String {
    m.parameters
        .iter()
        .filter(|p| !p.nuisance)
        .map(|p| {
            format!(
                "{} = {} ± {}{}{}",
                p.name,
                fmt_num(p.value),
                fmt_num(p.ci95),
                p.unit_suffix(),
                if p.identifiable {
                    ""
                } else {
                    " (not identifiable)"
                }
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The fitted nuisance parameters (nothing without any).
fn calibration_section(d: &Diagnosis) -> Markup {
    html! {
        @if !d.calibration.is_empty() {
            section id="calibration" {
                h2 { "Calibration" }
                p.note {
                    "Nuisance parameters fitted with their priors before any effect is ranked (and \
                     refitted with each effect): θ is the relative change of the nominal value (the law \
                     timing's: its shift in control ticks); the \
                     interval is the run-clustered sandwich, never narrower than the classical one \
                     nor than the jackknife over the groups left out. A value is determined by the \
                     data when that interval is below 0.9 of its prior's 95 % range (1.96 × the \
                     prior). Laser bias and drift are profiled out of every run."
                }
                table {
                    tr {
                        th.l { "nuisance" } th { "θ" } th { "± 95 %" } th { "prior" }
                        th.l { "determined by the data" }
                    }
                    @for c in &d.calibration {
                        @let (v, ci, w) = c.shown();
                        tr {
                            td.l { (c.name) }
                            td { (v) }
                            td { (ci) }
                            td { (w) }
                            td.l {
                                @match c.undetermined() {
                                    None => { "yes" }
                                    Some(u) => { "no: " (u.text()) }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Where the last model's held-out residual lives (nothing without a model).
fn location_section(d: &Diagnosis) -> Markup {
    html! {
        @if let Some(m) = d.ladder.last() {
            section id="location" {
                h2 { "Where the residual lives" }
                p.note {
                    "The last model's residual, held out (each group predicted by the fit to \
                     the others) and in the fit to every run: each part's share of the excess \
                     over the noise and its RMS over the noise. A part much larger held out \
                     than in the fit is one the model fits but does not predict from the other \
                     groups."
                }
                @for ((what, v), f) in [
                    ("channel", &m.location.channels),
                    ("control case", &m.location.cases),
                    ("wind speed", &m.location.winds),
                    ("frequency band", &m.location.bands),
                ]
                .into_iter()
                .zip([
                    &m.location_fit.channels,
                    &m.location_fit.cases,
                    &m.location_fit.winds,
                    &m.location_fit.bands,
                ]) {
                    table {
                        tr {
                            th.l { (what) } th { "held out: share of the excess %" } th { "× noise" }
                            th { "in the fit: share %" } th { "× noise" }
                        }
                        @for s in v {
                            @let x = f.iter().find(|x| x.label == s.label);
                            tr {
                                td.l { (s.label) }
                                td { (s.percent_text(1)) }
                                td { (fixed(s.ratio, 3)) }
                                td { (x.map_or_else(|| "–".to_string(), |x| x.percent_text(1))) }
                                td { (x.map_or_else(|| "–".to_string(), |x| fixed(x.ratio, 3))) }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The ladder: its bar charts `bars` and one row per model.
fn ladder_section(d: &Diagnosis, bars: &[String]) -> Markup {
    html! {
        section id="ladder" {
            h2 { "Ladder" }
            @for s in bars { (svg(s)) }
            table {
                tr {
                    th.l { "model" } th { "train" } th { "held out" } th { "ΔBIC" }
                    th { "held-out stat" } th { "groups improved" } th { "n_eff" } th { "white %" }
                    th { "max |Δf| %" }
                    th { "max |Δζ|" } th.l { "worst" } th.l { "parameters (95 %)" }
                }
                @for m in &d.ladder {
                    tr {
                        td.l {
                            (m.label)
                            @if !m.converged {
                                br; small { "fit stopped at its limit of " (m.iterations) " steps" }
                            }
                        }
                        td { (fixed(m.train_ratio, 3)) }
                        td class=(if m.within_noise { "ok" } else { "bad" }) {
                            (fixed(m.heldout_ratio, 3))
                        }
                        td { (fixed(m.delta_bic, 0)) }
                        td { (fixed(m.heldout_stat, 0)) }
                        td {
                            @if let Some(c) = &m.consistency {
                                (c.improved) " of " (c.groups) " (p " (fixed(c.p_value, 3)) ")"
                            }
                        }
                        td { (fixed(m.n_eff, 0)) }
                        td { (fixed(100.0 * m.white_fraction, 0)) }
                        td { (fixed(m.max_freq_error_pct.unwrap_or(f64::NAN), 2)) }
                        td { (fixed(m.max_damping_error.unwrap_or(f64::NAN), 4)) }
                        td.l { (m.worst.0) " (" (fixed(m.worst.1, 2)) "×)" }
                        td.l { (parameters_text(m)) }
                    }
                }
            }
        }
    }
}

/// The screening of the candidates (nothing without any).
fn screening_section(d: &Diagnosis) -> Markup {
    html! {
        @if !d.screening.is_empty() {
            section id="screening" {
                h2 { "Screening" }
                p.note {
                    "Score statistic of each candidate against the model of its ladder step, the \
                     nuisance re-optimized (a short profile for whole ticks), as a share of that \
                     model's excess over the noise."
                }
                table {
                    tr {
                        th { "step" } th.l { "effect" } th { "predicted drop" }
                        th { "share of excess %" } th.l { "meaning" }
                    }
                    @for s in &d.screening {
                        tr {
                            td { (s.step + 1) }
                            td.l { (s.effect) }
                            td { (fixed(s.predicted_drop, 1)) }
                            td { (fixed(100.0 * s.explained_fraction, 1)) }
                            td.l { (s.meaning) }
                        }
                    }
                }
            }
        }
    }
}

/// Each model's held-out fit per operating point: its heat map (`heats`) and table.
fn operating_points_section(d: &Diagnosis, heats: &[String]) -> Markup {
    html! {
        section id="operating-points" {
            h2 { "Held-out fit per operating point" }
            @for (m, h) in d.ladder.iter().zip(heats) {
                (svg(h))
                table {
                    tr { th.l { (m.label) } th { "train ×noise" } th { "held out ×noise" } }
                    @for o in &m.operating_points {
                        tr {
                            td.l { (o.label) }
                            td { (fixed(o.train_ratio, 3)) }
                            td { (fixed(o.heldout_ratio, 3)) }
                        }
                    }
                }
            }
        }
    }
}

/// The modal errors of each model per operating point.
fn modes_section(d: &Diagnosis) -> Markup {
    html! {
        section id="modes" {
            h2 { "Modal errors per operating point" }
            p.note {
                "Deck modes identified by ERA from the measured free decays and, by the same method, \
                 from each model's held-out prediction (medians over the runs); a mode is listed \
                 under the deck channel that shows it most."
            }
            @for m in &d.ladder {
                table {
                    tr {
                        th.l { (m.label) } th.l { "mode" } th { "f data Hz" } th { "f model Hz" }
                        th { "Δf %" } th { "ζ data" } th { "ζ model" } th { "Δζ" } th { "runs" }
                    }
                    @for o in &m.operating_points {
                        @for e in &o.modes {
                            tr {
                                td.l { (o.label) }
                                td.l { (e.channel) }
                                td { (fixed(e.data_freq_hz, 3)) }
                                td { (fixed(e.model_freq_hz, 3)) }
                                td { (fixed(e.freq_error_pct, 2)) }
                                td { (fixed(e.data_damping, 4)) }
                                td { (fixed(e.model_damping, 4)) }
                                td { (fixed(e.damping_error, 4)) }
                                td { (e.runs) }
                            }
                        }
                    }
                }
            }
        }
    }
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
    std::fs::create_dir_all(dir).map_err(io_error("creating", dir))?;
    let json = dir.join("diagnosis.json");
    std::fs::write(&json, serde_json::to_string_pretty(d)? + "\n")
        .map_err(io_error("writing", &json))?;
    let html = dir.join("ladder.html");
    std::fs::write(&html, render_html(d)?).map_err(io_error("writing", &html))?;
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
    use crate::Context;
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
    // One tab per campaign run: its measured series, the first model's residual and every
    // model (`series` is model-major).
    let n = ev.runs.len();
    let tabs: Vec<viewer::overlay::LadderRun<'_>> = ev
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| viewer::overlay::LadderRun {
            run: &r.id,
            models: ladder
                .iter()
                .enumerate()
                .map(|(mi, m)| (series[mi * n + i].0.as_str(), m.label.as_str()))
                .collect(),
            channels: r
                .channels
                .iter()
                .zip(&scaled[i])
                .map(|(&k, (u, _, _))| (CHANNELS[k], u.as_str()))
                .collect(),
        })
        .collect();
    viewer::overlay::write_ladder_overlay(path, "flutterlab diagnose", &runs, &tabs)
        .with_context(|| format!("writing {}", path.display()))
}

/// Without the `viewer` feature: the error that says so.
#[cfg(not(feature = "viewer"))]
pub fn write_rrd(_ev: &Evaluator, _ladder: &[ModelScore], path: &Path) -> Result<()> {
    Err(crate::report::ReportError::NoViewer {
        path: path.display().to_string(),
    }
    .into())
}
