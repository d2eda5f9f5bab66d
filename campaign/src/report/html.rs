//! The compare report as one self-contained HTML page (inline SVG, a little CSS, no script,
//! no external reference).
//!
//! Sections, in order (each an `<section id=…>`): `findings` (the sentences with their
//! evidence, most important first), `heatmap` (fit against noise ceiling per channel and
//! operating point), `flutter` (predicted against seen), `vg` (frequency and damping against
//! wind speed, data and model, per control case), `runs` (measured against model for h, α,
//! β and the flaps, one collapsible `<details>` per run), `spectra` (residual spectra against
//! the noise floor), `whiteness` (Ljung–Box and residual–flap cross-correlation per run and
//! channel), `equation-error` (residual RMS per DOF) and `modes` (modal estimates per run).

use std::fmt::Write as _;
use std::path::Path;

use super::plots::{self, FitMap, VgMode};
use super::{ReportError, Result, display_unit};
use crate::channels::{FIRST_FLAP_CHANNEL, channel_label};
use crate::compare::{CompareReport, RunComparison};
use crate::plot::{self, Spread, fmt_num};

/// Escape text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const CSS: &str = "body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}\
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.6em}\
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}\
th,td{border:1px solid #ddd;padding:2px 6px;text-align:right}th{background:#f3f3f3}\
td.l,th.l{text-align:left}tr.flag td{background:#fde8e8}\
.meta{color:#555;font-size:.9em}.ok{color:#1a7f37}.bad{color:#b42318}\
ul.evidence{color:#444;font-size:.9em}details{margin:.4em 0;border:1px solid #e3e3e3;padding:.3em .6em}\
summary{cursor:pointer}.plots svg{display:block;margin:.3em 0;max-width:100%;height:auto}.note{color:#666;font-size:.85em}";

/// Number with `d` decimals, or `–` when absent or not finite.
fn num(v: Option<f64>, d: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.d$}"),
        _ => "–".into(),
    }
}

/// A fixed-decimal number in display units.
fn sig(v: f64) -> String {
    fmt_num(v)
}

/// Index of a channel name in the report's channel list.
fn channel_index(r: &CompareReport, name: &str) -> Option<usize> {
    r.channels.iter().position(|c| c == name)
}

fn unit_of(r: &CompareReport, k: usize) -> (String, f64) {
    display_unit(r.channel_units.get(k).map(String::as_str).unwrap_or(""))
}

/// Render the report as one HTML page (see the module docs for its sections).
pub fn render_html(r: &CompareReport) -> Result<String> {
    let mut h = String::with_capacity(1 << 20);
    let title = format!("compare: {}", r.campaign);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n",
        escape(&title)
    );
    header(&mut h, r);
    findings(&mut h, r);
    heatmap(&mut h, r)?;
    flutter(&mut h, r);
    vg(&mut h, r)?;
    runs(&mut h, r)?;
    spectra(&mut h, r)?;
    whiteness(&mut h, r);
    equation_error(&mut h, r);
    modes(&mut h, r);
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

/// Write the report as one self-contained HTML file (see [`render_html`]).
pub fn write_html(report: &CompareReport, path: &Path) -> Result<()> {
    let html = render_html(report)?;
    std::fs::write(path, html).map_err(|source| ReportError::Io {
        path: path.display().to_string(),
        source,
    })
}

fn header(h: &mut String, r: &CompareReport) {
    let _ = writeln!(
        h,
        "<h1>Model against measurements: {}</h1>",
        escape(&r.campaign)
    );
    let t = &r.thresholds;
    let _ = writeln!(
        h,
        "<p class=\"meta\">Manifest <code>{}</code>; model scenario{} {}; {} run{} at {} operating point{}; \
         {} channels ({}).<br>A channel is flagged where it carries signal (std ≥ {} × noise RMS) and its residual RMS exceeds \
         the noise RMS by more than {:.0} %, or its residual is not white (Ljung–Box, α = {}).</p>",
        escape(&r.manifest),
        if r.models.len() == 1 { "" } else { "s" },
        escape(&r.models.join(", ")),
        r.runs.len(),
        if r.runs.len() == 1 { "" } else { "s" },
        r.operating_points.len(),
        if r.operating_points.len() == 1 {
            ""
        } else {
            "s"
        },
        r.channels.len(),
        escape(&r.channels.join(", ")),
        sig(t.min_signal_to_noise),
        100.0 * t.residual_over_noise,
        sig(t.ljung_box_alpha),
    );
    let _ = writeln!(
        h,
        "<nav class=\"meta\">Sections: <a href=\"#findings\">findings</a> · <a href=\"#heatmap\">fit map</a> · \
         <a href=\"#flutter\">flutter</a> · <a href=\"#vg\">V–g</a> · <a href=\"#runs\">runs</a> · \
         <a href=\"#spectra\">residual spectra</a> · <a href=\"#whiteness\">whiteness</a> · \
         <a href=\"#equation-error\">equation error</a> · <a href=\"#modes\">modes</a></nav>"
    );
}

fn findings(h: &mut String, r: &CompareReport) {
    h.push_str("<section id=\"findings\">\n<h2>Findings</h2>\n");
    if r.at_ceiling_everywhere {
        h.push_str(
            "<p class=\"ok\"><b>The model reaches the noise ceiling on every channel.</b></p>\n",
        );
    } else {
        let n: usize = r
            .runs
            .iter()
            .map(|run| run.channels.iter().filter(|c| c.flagged).count())
            .sum();
        let _ = writeln!(
            h,
            "<p class=\"bad\"><b>The model does not reach the noise ceiling everywhere</b>: {n} channel{} of runs flagged.</p>",
            if n == 1 { "" } else { "s" }
        );
    }
    if r.findings.is_empty() {
        h.push_str("<p class=\"note\">No findings.</p>\n");
    } else {
        h.push_str("<ol>\n");
        for f in &r.findings {
            let _ = write!(h, "<li><p>{}", escape(&f.sentence));
            if !f.operating_points.is_empty() {
                let _ = write!(
                    h,
                    " <span class=\"note\">({})</span>",
                    escape(&f.operating_points.join("; "))
                );
            }
            h.push_str("</p>");
            if !f.evidence.is_empty() {
                h.push_str("<ul class=\"evidence\">");
                for e in &f.evidence {
                    let _ = write!(h, "<li>{}</li>", escape(e));
                }
                h.push_str("</ul>");
            }
            h.push_str("</li>\n");
        }
        h.push_str("</ol>\n");
    }
    h.push_str("</section>\n");
}

fn heatmap(h: &mut String, r: &CompareReport) -> Result<()> {
    h.push_str("<section id=\"heatmap\">\n<h2>Fit against the noise ceiling</h2>\n");
    h.push_str(
        "<p class=\"note\">Each cell: fit % (median over repeats) of the model replay against the measured \
         channel, over the ceiling % a perfect model would reach given the channel's noise. Colour: fit as \
         a percentage of its ceiling. Heavy border: flagged in a run of that operating point. Grey: the \
         channel carries no signal there.</p>\n",
    );
    let m = &r.heatmap;
    let svg = plots::fit_map(&FitMap {
        title: "fit % of the model replay (of the noise ceiling)".into(),
        rows: m.channels.iter().map(|c| channel_label(c)).collect(),
        cols: m.operating_points.clone(),
        fit_pct: m.fit_pct.clone(),
        ceiling_pct: m.ceiling_pct.clone(),
        flagged: m.flagged.clone(),
    })?;
    let _ = writeln!(
        h,
        "<div class=\"plots\">{}</div>\n</section>",
        plot::inline(&svg)
    );
    Ok(())
}

fn flutter(h: &mut String, r: &CompareReport) {
    h.push_str("<section id=\"flutter\">\n<h2>Flutter speed: predicted against seen</h2>\n");
    if r.flutter.is_empty() {
        h.push_str("<p class=\"note\">No control case with a flutter analysis.</p>\n</section>\n");
        return;
    }
    h.push_str(
        "<table><tr><th class=\"l\">control case</th><th>predicted (m/s)</th><th>at (Hz)</th>\
         <th>seen (m/s)</th><th class=\"l\">how seen</th><th>highest wind run (m/s)</th></tr>\n",
    );
    for f in &r.flutter {
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td><td>{}</td></tr>",
            escape(&f.control),
            num(f.predicted_mps, 2),
            num(f.predicted_freq_hz, 2),
            num(f.seen_mps, 2),
            escape(&f.seen_basis),
            num(Some(f.max_wind_mps), 2)
        );
    }
    h.push_str("</table>\n</section>\n");
}

/// The channel a model mode is identified on (as `compare` matches them).
fn mode_channel(mode: &str) -> &str {
    match mode {
        "heave" => "h",
        "pitch" => "alpha",
        "roll" => "beta",
        other => other,
    }
}

/// V–g data of one control case: per model mode, the data spread over the runs of each
/// operating point (estimates within 25 % of the model frequency, as `compare` takes them)
/// and the model's frequency and damping at each operating point's wind speed.
pub fn vg_modes(r: &CompareReport, control: &str) -> Vec<VgMode> {
    let mut names: Vec<String> = Vec::new();
    let ops: Vec<_> = r
        .operating_points
        .iter()
        .filter(|o| o.control == control)
        .collect();
    for o in &ops {
        for m in &o.modes {
            if !names.contains(&m.mode) {
                names.push(m.mode.clone());
            }
        }
    }
    names
        .iter()
        .map(|name| {
            let mut data = Vec::new();
            let mut model = Vec::new();
            for o in &ops {
                let Some(mc) = o.modes.iter().find(|m| &m.mode == name) else {
                    continue;
                };
                model.push((o.wind_mps, mc.model.freq_hz, mc.model.damping));
                // A mode the record cannot resolve from its neighbour has no data point.
                if mc.note.is_some() {
                    continue;
                }
                let est: Vec<_> = o
                    .runs
                    .iter()
                    .filter_map(|&i| r.runs.get(i))
                    .filter_map(|run| {
                        run.modes
                            .iter()
                            .find(|m| m.channel == mode_channel(name))
                            .and_then(|m| m.data)
                    })
                    .filter(|m| (m.freq_hz / mc.model.freq_hz - 1.0).abs() < 0.25)
                    .collect();
                let f = Spread::of(&est.iter().map(|m| m.freq_hz).collect::<Vec<_>>());
                let d = Spread::of(&est.iter().map(|m| m.damping).collect::<Vec<_>>());
                if let (Some(f), Some(d)) = (f, d) {
                    data.push((o.wind_mps, f, d));
                }
            }
            model.sort_by(|a, b| a.0.total_cmp(&b.0));
            VgMode {
                label: name.clone(),
                data,
                model,
            }
        })
        .collect()
}

fn vg(h: &mut String, r: &CompareReport) -> Result<()> {
    h.push_str("<section id=\"vg\">\n<h2>Frequency and damping against wind speed</h2>\n");
    h.push_str(
        "<p class=\"note\">Points: identified from the measured runs (envelope method), median with \
         min–max bars over the repeats of an operating point. Dashed lines: the model's eigenvalues at the \
         same wind speeds. Damping below zero is flutter.</p>\n",
    );
    let mut controls: Vec<&str> = Vec::new();
    for o in &r.operating_points {
        if !controls.contains(&o.control.as_str()) {
            controls.push(&o.control);
        }
    }
    let mut any = false;
    for c in controls {
        let modes = vg_modes(r, c);
        if modes
            .iter()
            .all(|m| m.model.is_empty() && m.data.is_empty())
        {
            continue;
        }
        any = true;
        let svg = plots::vg_plot(&format!("control case {c}"), &modes)?;
        let _ = writeln!(h, "<div class=\"plots\">{}</div>", plot::inline(&svg));
    }
    if !any {
        h.push_str("<p class=\"note\">No modal estimates or model eigenvalues to plot.</p>\n");
    }
    let notes: Vec<String> = r
        .operating_points
        .iter()
        .flat_map(|o| {
            o.modes.iter().filter_map(move |m| {
                m.note
                    .as_ref()
                    .map(|n| format!("{} {}: {n}", o.label, m.mode))
            })
        })
        .collect();
    if !notes.is_empty() {
        h.push_str("<p class=\"note\">Not drawn as data points:</p>\n<ul class=\"note\">\n");
        for n in notes {
            let _ = writeln!(h, "<li>{}</li>", escape(&n));
        }
        h.push_str("</ul>\n");
    }
    h.push_str("</section>\n");
    Ok(())
}

fn run_summary(run: &RunComparison) -> String {
    let flagged: Vec<String> = run
        .channels
        .iter()
        .filter(|c| c.flagged)
        .map(|c| channel_label(&c.name))
        .collect();
    let status = if flagged.is_empty() {
        "<span class=\"ok\">at ceiling</span>".to_string()
    } else {
        format!(
            "<span class=\"bad\">flagged: {}</span>",
            escape(&flagged.join(", "))
        )
    };
    format!(
        "<b>{}</b> — {} @ {:.1} m/s, repeat {} — {status}",
        escape(&run.id),
        escape(&run.control),
        run.wind_mps,
        run.repeat
    )
}

fn runs(h: &mut String, r: &CompareReport) -> Result<()> {
    h.push_str("<section id=\"runs\">\n<h2>Runs: measured against model</h2>\n");
    h.push_str(
        "<p class=\"note\">Measured (grey) and model replay (orange) of heave, pitch, roll (from the lasers, \
         Eq 5.2) and the flap angles carrying signal; h in mm, angles in degrees. Under each, the residual \
         (measured − model, red), its RMS over a sliding window (grey) and the channel's noise RMS (orange \
         line): a model at the noise ceiling keeps the sliding RMS on that line.</p>\n",
    );
    for run in &r.runs {
        let _ = writeln!(h, "<details>\n<summary>{}</summary>", run_summary(run));
        let _ = writeln!(
            h,
            "<p class=\"meta\">data <code>{}</code>, model <code>{}</code>, {} samples at {} s{}{}{}</p>",
            escape(&run.data),
            escape(&run.model),
            run.n_samples,
            sig(run.dt_s),
            if run.repairs.is_empty() {
                String::new()
            } else {
                format!("; repairs: {}", escape(&run.repairs))
            },
            run.data_trip_s
                .map(|t| format!("; data tripped the safety switch at {t:.3} s"))
                .unwrap_or_default(),
            run.model_trip_s
                .map(|t| format!("; model tripped it at {t:.3} s"))
                .unwrap_or_default(),
        );
        let s = &run.series;
        let mut quiet = Vec::new();
        h.push_str("<div class=\"plots\">\n");
        for (k, name) in r.channels.iter().enumerate() {
            let (Some(meas), Some(model)) = (s.measured.get(k), s.model.get(k)) else {
                continue;
            };
            if !run.draws_channel(k, name) {
                quiet.push(channel_label(name));
                continue;
            }
            let ch = run.channels.iter().find(|c| &c.name == name);
            let (u, f) = unit_of(r, k);
            let meas: Vec<f64> = meas.iter().map(|v| v * f).collect();
            let model: Vec<f64> = model.iter().map(|v| v * f).collect();
            let title = match ch {
                Some(c) => format!(
                    "{} {} — fit {} % of ceiling {} %",
                    run.id,
                    channel_label(name),
                    num(Some(c.fit_pct), 1),
                    num(Some(c.ceiling_pct), 1)
                ),
                None => format!("{} {}", run.id, channel_label(name)),
            };
            let svg = plots::time_overlay(
                &title,
                &format!("{} ({u})", channel_label(name)),
                &s.t_s,
                &[("measured", &meas), ("model", &model)],
            )?;
            h.push_str(&plot::inline(&svg));
            if let Some(c) = ch {
                let resid: Vec<f64> = meas.iter().zip(&model).map(|(a, b)| a - b).collect();
                let sl: Vec<f64> = c.sliding_error.rms.iter().map(|v| v * f).collect();
                // Window centres count from the run's first sample.
                let t0 = s.t_s.first().copied().unwrap_or(0.0);
                let st: Vec<f64> = c.sliding_error.t_s.iter().map(|t| t + t0).collect();
                let svg = plots::residual_plot(
                    &format!(
                        "{} {} residual — {:.2}× the noise RMS",
                        run.id,
                        channel_label(name),
                        c.residual_rms / c.noise_rms.max(f64::MIN_POSITIVE)
                    ),
                    &format!("measured − model ({u})"),
                    &s.t_s,
                    &resid,
                    (&st, &sl, c.sliding_error.window_s),
                    c.noise_rms * f,
                )?;
                h.push_str(&plot::inline(&svg));
            }
        }
        h.push_str("</div>\n");
        if !quiet.is_empty() {
            let _ = writeln!(
                h,
                "<p class=\"note\">Without signal (not plotted): {}.</p>",
                escape(&quiet.join(", "))
            );
        }
        h.push_str("</details>\n");
    }
    h.push_str("</section>\n");
    Ok(())
}

fn spectra(h: &mut String, r: &CompareReport) -> Result<()> {
    h.push_str("<section id=\"spectra\">\n<h2>Residual spectra against the noise floor</h2>\n");
    h.push_str(
        "<p class=\"note\">Welch PSD of the residual (measured − model) and the channel's white-noise floor. \
         A model at the noise ceiling leaves a residual on the floor; a peak above it is dynamics the model \
         misses.</p>\n",
    );
    for run in &r.runs {
        let peaks: Vec<String> = run
            .channels
            .iter()
            .filter_map(|c| {
                let f = c.spectrum.peak_hz?;
                Some(format!(
                    "{} {:.2} Hz ({}× floor)",
                    channel_label(&c.name),
                    f,
                    num(c.spectrum.peak_over_floor, 1)
                ))
            })
            .collect();
        let _ = writeln!(
            h,
            "<details>\n<summary><b>{}</b> — residual peaks: {}</summary>\n<div class=\"plots\">",
            escape(&run.id),
            if peaks.is_empty() {
                "none above the floor".to_string()
            } else {
                escape(&peaks.join(", "))
            }
        );
        for (k, c) in run.channels.iter().enumerate() {
            if k >= FIRST_FLAP_CHANNEL && !c.flagged {
                continue;
            }
            let idx = channel_index(r, &c.name).unwrap_or(k);
            let (u, f) = unit_of(r, idx);
            let f2 = f * f;
            let psd: Vec<f64> = c.spectrum.psd.iter().map(|v| v * f2).collect();
            let svg = plots::spectrum_plot(
                &format!("{} {} residual", run.id, channel_label(&c.name)),
                &format!("{u}²/Hz"),
                &c.spectrum.f_hz,
                &psd,
                c.spectrum.noise_floor * f2,
            )?;
            h.push_str(&plot::inline(&svg));
        }
        h.push_str("</div>\n</details>\n");
    }
    h.push_str("</section>\n");
    Ok(())
}

fn whiteness(h: &mut String, r: &CompareReport) {
    h.push_str(
        "<section id=\"whiteness\">\n<h2>Residual whiteness and correlation with the flaps</h2>\n",
    );
    h.push_str(
        "<p class=\"note\">Residual and noise RMS in display units (mm, deg). Ljung–Box: white when p ≥ α. \
         Cross-correlation: the largest normalized residual–flap correlation, its lag and the 99 % bound \
         for white, uncorrelated series. Flagged rows are shaded.</p>\n",
    );
    h.push_str(
        "<table><tr><th class=\"l\">run</th><th class=\"l\">channel</th><th>fit %</th><th>ceiling %</th>\
         <th>residual RMS</th><th>noise RMS</th><th>LB lags</th><th>LB Q</th><th>LB p</th><th>white</th>\
         <th class=\"l\">xcorr input</th><th>peak</th><th>lag (s)</th><th>bound</th><th class=\"l\">reasons</th></tr>\n",
    );
    for run in &r.runs {
        for (k, c) in run.channels.iter().enumerate() {
            let idx = channel_index(r, &c.name).unwrap_or(k);
            let (u, f) = unit_of(r, idx);
            let lb = &c.ljung_box;
            let (xi, xp, xl, xb) = match &c.xcorr_flap {
                Some(x) => (
                    format!(
                        "{}{}",
                        escape(&channel_label(&x.input)),
                        if x.significant { " (significant)" } else { "" }
                    ),
                    num(Some(x.peak), 3),
                    num(Some(x.lag_s), 3),
                    num(Some(x.bound), 3),
                ),
                None => ("–".into(), "–".into(), "–".into(), "–".into()),
            };
            let _ = writeln!(
                h,
                "<tr{}><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{} {u}</td>\
                 <td>{} {u}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{xi}</td>\
                 <td>{xp}</td><td>{xl}</td><td>{xb}</td><td class=\"l\">{}</td></tr>",
                if c.flagged { " class=\"flag\"" } else { "" },
                escape(&run.id),
                escape(&channel_label(&c.name)),
                num(Some(c.fit_pct), 1),
                num(Some(c.ceiling_pct), 1),
                sig(c.residual_rms * f),
                sig(c.noise_rms * f),
                lb.lags,
                num(Some(lb.q), 1),
                num(Some(lb.p_value), 3),
                if lb.white { "yes" } else { "no" },
                escape(&c.reasons.join("; ")),
            );
        }
    }
    h.push_str("</table>\n</section>\n");
}

fn equation_error(h: &mut String, r: &CompareReport) {
    h.push_str("<section id=\"equation-error\">\n<h2>Equation-error residual RMS per DOF</h2>\n");
    h.push_str(
        "<p class=\"note\">r = q̈ measured − q̈ of the model's equations of motion evaluated along the \
         measured trajectory (m/s² for h, rad/s² for α, β); the same for the model replay's own processed \
         trajectory (what processing alone leaves), and their ratio.</p>\n",
    );
    let dofs: Vec<String> = {
        let mut d: Vec<String> = Vec::new();
        for run in &r.runs {
            for e in &run.equation_error {
                if !d.contains(&e.dof) {
                    d.push(e.dof.clone());
                }
            }
        }
        d
    };
    if dofs.is_empty() {
        h.push_str("<p class=\"note\">No equation-error residuals.</p>\n</section>\n");
        return;
    }
    h.push_str("<table><tr><th class=\"l\">run</th>");
    for d in &dofs {
        let d = escape(&channel_label(d));
        let _ = write!(h, "<th>{d} data</th><th>{d} model</th><th>{d} ratio</th>");
    }
    h.push_str("</tr>\n");
    for run in &r.runs {
        let _ = write!(h, "<tr><td class=\"l\">{}</td>", escape(&run.id));
        for d in &dofs {
            match run.equation_error.iter().find(|e| &e.dof == d) {
                Some(e) => {
                    let _ = write!(
                        h,
                        "<td>{}</td><td>{}</td><td>{}</td>",
                        sig(e.rms),
                        sig(e.model_rms),
                        num(Some(e.ratio), 2)
                    );
                }
                None => h.push_str("<td>–</td><td>–</td><td>–</td>"),
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n</section>\n");
}

fn modes(h: &mut String, r: &CompareReport) {
    h.push_str("<section id=\"modes\">\n<h2>Modal estimates per run</h2>\n");
    h.push_str(
        "<table><tr><th class=\"l\">run</th><th class=\"l\">channel</th><th class=\"l\">method</th>\
         <th>data f (Hz)</th><th>data ζ (%)</th><th>model replay f (Hz)</th><th>model replay ζ (%)</th>\
         <th>amplitude points</th><th class=\"l\">note</th></tr>\n",
    );
    let pct = |v: Option<f64>| v.map(|x| 100.0 * x);
    let with_interval = |v: Option<f64>, iv: Option<(f64, f64)>, scale: f64, d: usize| match (v, iv)
    {
        (Some(x), Some((lo, hi))) => format!(
            "{} [{}, {}]",
            num(Some(x * scale), d),
            num(Some(lo * scale), d),
            num(Some(hi * scale), d)
        ),
        (Some(x), None) => format!("{} (no interval)", num(Some(x * scale), d)),
        (None, _) => num(None, d),
    };
    for run in &r.runs {
        for m in &run.modes {
            let (f, z) = if m.note.is_some() {
                ("not resolvable".to_string(), "not resolvable".to_string())
            } else {
                (
                    with_interval(m.data.map(|x| x.freq_hz), m.freq_interval_hz, 1.0, 3),
                    with_interval(m.data.map(|x| x.damping), m.damping_interval, 100.0, 2),
                )
            };
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td>\
                 <td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
                escape(&run.id),
                escape(&channel_label(&m.channel)),
                escape(&m.method),
                f,
                z,
                num(m.model_replay.map(|x| x.freq_hz), 3),
                num(pct(m.model_replay.map(|x| x.damping)), 2),
                m.amplitude_dependence.len(),
                escape(m.note.as_deref().unwrap_or(""))
            );
        }
    }
    h.push_str("</table>\n");
    h.push_str(
        "<p class=\"note\">Intervals: ± 2 standard errors from the scatter of the 1 s envelope windows \
         (every other window; ERA gives none). \"Not resolvable\": another structural mode lies within the \
         record's resolution 2/T of the estimate, so the band-pass holds both and their beat reads as damping.</p>\n",
    );
    h.push_str("</section>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_covers_markup_and_quotes() {
        assert_eq!(
            escape(r#"<a href="x">&'"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(escape("α β — ok"), "α β — ok");
    }
}
