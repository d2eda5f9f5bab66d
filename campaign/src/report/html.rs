//! The compare report as one self-contained HTML page (inline SVG, a little CSS, no script,
//! no external reference), built with `maud`: every text is escaped as it is spliced in, the
//! SVG of the plots (ours) is inserted as it is.
//!
//! Sections, in order (each an `<section id=…>`): `findings` (the sentences with their
//! evidence, most important first), `heatmap` (fit against noise ceiling per channel and
//! operating point), `flutter` (predicted against seen), `vg` (frequency and damping against
//! wind speed, data and model, per control case), `runs` (measured against model for h, α,
//! β and the flaps, one collapsible `<details>` per run), `spectra` (residual spectra against
//! the noise floor), `whiteness` (Ljung–Box and residual–flap cross-correlation per run and
//! channel), `equation-error` (residual RMS per DOF) and `modes` (modal estimates per run).

use std::path::Path;

use maud::{DOCTYPE, Markup, PreEscaped, html};

use super::plots::{self, FitMap, VgMode};
use super::{ReportError, Result, display_unit};
use crate::channels::{FIRST_FLAP_CHANNEL, channel_label};
use crate::compare::{CompareReport, RunComparison};
use crate::plot::{self, Spread, fmt_num};

/// The style of the report pages (compare and the diagnose ladder).
const CSS: &str = "body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}\
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.6em}\
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}\
th,td{border:1px solid #ddd;padding:2px 6px;text-align:right}th{background:#f3f3f3}\
td.l,th.l{text-align:left}tr.flag td{background:#fde8e8}\
.meta{color:#555;font-size:.9em}.ok{color:#1a7f37}.bad{color:#b42318}\
ul.evidence{color:#444;font-size:.9em}details{margin:.4em 0;border:1px solid #e3e3e3;padding:.3em .6em}\
summary{cursor:pointer}.plots svg{display:block;margin:.3em 0;max-width:100%;height:auto}.note{color:#666;font-size:.85em}";

/// A whole report page: `title`, the report style, `body`.
pub fn page(title: &str, body: Markup) -> String {
    html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                title { (title) }
                style { (PreEscaped(CSS)) }
            }
            body { (body) }
        }
    }
    .into_string()
        + "\n"
}

/// An SVG of ours, inserted unescaped ([`plot::inline`]).
pub fn svg(s: &str) -> PreEscaped<String> {
    PreEscaped(plot::inline(s))
}

/// `v` with `d` decimals, or `–` when not finite.
pub fn fixed(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".into()
    }
}

/// Number with `d` decimals, or `–` when absent or not finite.
fn num(v: Option<f64>, d: usize) -> String {
    fixed(v.unwrap_or(f64::NAN), d)
}

/// Index of a channel name in the report's channel list.
fn channel_index(r: &CompareReport, name: &str) -> Option<usize> {
    r.channels.iter().position(|c| c == name)
}

fn unit_of(r: &CompareReport, k: usize) -> (String, f64) {
    display_unit(r.channel_units.get(k).map(String::as_str).unwrap_or(""))
}

/// `s` unless `n` is 1.
fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Render the report as one HTML page (see the module docs for its sections).
pub fn render_html(r: &CompareReport) -> Result<String> {
    let body = html! {
        (header(r))
        (findings(r))
        (heatmap(r)?)
        (flutter(r))
        (vg(r)?)
        (runs(r)?)
        (spectra(r)?)
        (whiteness(r))
        (equation_error(r))
        (modes(r))
    };
    Ok(page(&format!("compare: {}", r.campaign), body))
}

/// Write the report as one self-contained HTML file (see [`render_html`]).
pub fn write_html(report: &CompareReport, path: &Path) -> Result<()> {
    let html = render_html(report)?;
    std::fs::write(path, html).map_err(|source| ReportError::Io {
        path: path.display().to_string(),
        source,
    })
}

fn header(r: &CompareReport) -> Markup {
    let t = &r.thresholds;
    html! {
        h1 { "Model against measurements: " (r.campaign) }
        p.meta {
            "Manifest " code { (r.manifest) } "; model scenario" (plural(r.models.len())) " "
            (r.models.join(", ")) "; " (r.runs.len()) " run" (plural(r.runs.len())) " at "
            (r.operating_points.len()) " operating point" (plural(r.operating_points.len()))
            "; " (r.channels.len()) " channels (" (r.channels.join(", ")) ")."
            br;
            "A channel is flagged where it carries signal (std ≥ " (fmt_num(t.min_signal_to_noise))
            " × noise RMS) and its residual RMS exceeds the noise RMS by more than "
            (format!("{:.0}", 100.0 * t.residual_over_noise))
            " %, or its residual is not white (Ljung–Box, α = " (fmt_num(t.ljung_box_alpha)) ")."
        }
        nav.meta {
            "Sections: " a href="#findings" { "findings" } " · " a href="#heatmap" { "fit map" }
            " · " a href="#flutter" { "flutter" } " · " a href="#vg" { "V–g" } " · "
            a href="#runs" { "runs" } " · " a href="#spectra" { "residual spectra" } " · "
            a href="#whiteness" { "whiteness" } " · " a href="#equation-error" { "equation error" }
            " · " a href="#modes" { "modes" }
        }
    }
}

fn findings(r: &CompareReport) -> Markup {
    let flagged: usize = r
        .runs
        .iter()
        .map(|run| run.channels.iter().filter(|c| c.flagged).count())
        .sum();
    html! {
        section id="findings" {
            h2 { "Findings" }
            @if r.at_ceiling_everywhere {
                p.ok { b { "The model reaches the noise ceiling on every channel." } }
            } @else {
                p.bad {
                    b { "The model does not reach the noise ceiling everywhere" } ": "
                    (flagged) " channel" (plural(flagged)) " of runs flagged."
                }
            }
            @if r.findings.is_empty() {
                p.note { "No findings." }
            } @else {
                ol {
                    @for f in &r.findings {
                        li {
                            p {
                                (f.sentence)
                                @if !f.operating_points.is_empty() {
                                    " " span.note { "(" (f.operating_points.join("; ")) ")" }
                                }
                            }
                            @if !f.evidence.is_empty() {
                                ul.evidence { @for e in &f.evidence { li { (e) } } }
                            }
                        }
                    }
                }
            }
        }
    }
}

fn heatmap(r: &CompareReport) -> Result<Markup> {
    let m = &r.heatmap;
    let map = plots::fit_map(&FitMap {
        title: "fit % of the model replay (of the noise ceiling)".into(),
        rows: m.channels.iter().map(|c| channel_label(c)).collect(),
        cols: m.operating_points.clone(),
        fit_pct: m.fit_pct.clone(),
        ceiling_pct: m.ceiling_pct.clone(),
        flagged: m.flagged.clone(),
    })?;
    Ok(html! {
        section id="heatmap" {
            h2 { "Fit against the noise ceiling" }
            p.note {
                "Each cell: fit % (median over repeats) of the model replay against the measured \
                 channel, over the ceiling % a perfect model would reach given the channel's noise. \
                 Colour: fit as a percentage of its ceiling. Heavy border: flagged in a run of that \
                 operating point. Grey: the channel carries no signal there."
            }
            div.plots { (svg(&map)) }
        }
    })
}

fn flutter(r: &CompareReport) -> Markup {
    html! {
        section id="flutter" {
            h2 { "Flutter speed: predicted against seen" }
            @if r.flutter.is_empty() {
                p.note { "No control case with a flutter analysis." }
            } @else {
                table {
                    tr {
                        th.l { "control case" } th { "predicted (m/s)" } th { "at (Hz)" }
                        th { "seen (m/s)" } th.l { "how seen" } th { "highest wind run (m/s)" }
                    }
                    @for f in &r.flutter {
                        tr {
                            td.l { (f.control) }
                            td { (num(f.predicted_mps, 2)) }
                            td { (num(f.predicted_freq_hz, 2)) }
                            td { (num(f.seen_mps, 2)) }
                            td.l { (f.seen_basis) }
                            td { (num(Some(f.max_wind_mps), 2)) }
                        }
                    }
                }
            }
        }
    }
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

fn vg(r: &CompareReport) -> Result<Markup> {
    let mut controls: Vec<&str> = Vec::new();
    for o in &r.operating_points {
        if !controls.contains(&o.control.as_str()) {
            controls.push(&o.control);
        }
    }
    let mut svgs = Vec::new();
    for c in controls {
        let modes = vg_modes(r, c);
        if modes
            .iter()
            .all(|m| m.model.is_empty() && m.data.is_empty())
        {
            continue;
        }
        svgs.push(plots::vg_plot(&format!("control case {c}"), &modes)?);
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
    Ok(html! {
        section id="vg" {
            h2 { "Frequency and damping against wind speed" }
            p.note {
                "Points: identified from the measured runs (envelope method), median with min–max \
                 bars over the repeats of an operating point. Dashed lines: the model's eigenvalues \
                 at the same wind speeds. Damping below zero is flutter."
            }
            @for s in &svgs { div.plots { (svg(s)) } }
            @if svgs.is_empty() {
                p.note { "No modal estimates or model eigenvalues to plot." }
            }
            @if !notes.is_empty() {
                p.note { "Not drawn as data points:" }
                ul.note { @for n in &notes { li { (n) } } }
            }
        }
    })
}

fn run_summary(run: &RunComparison) -> Markup {
    let flagged: Vec<String> = run
        .channels
        .iter()
        .filter(|c| c.flagged)
        .map(|c| channel_label(&c.name))
        .collect();
    html! {
        b { (run.id) } " — " (run.control) " @ " (format!("{:.1}", run.wind_mps)) " m/s, repeat "
        (run.repeat) " — "
        @if flagged.is_empty() {
            span.ok { "at ceiling" }
        } @else {
            span.bad { "flagged: " (flagged.join(", ")) }
        }
    }
}

/// The overlay and residual plots of one run, and the channels without signal.
fn run_plots(r: &CompareReport, run: &RunComparison) -> Result<(Vec<String>, Vec<String>)> {
    let s = &run.series;
    let mut quiet = Vec::new();
    let mut svgs = Vec::new();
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
        svgs.push(plots::time_overlay(
            &title,
            &format!("{} ({u})", channel_label(name)),
            &s.t_s,
            &[("measured", &meas), ("model", &model)],
        )?);
        if let Some(c) = ch {
            let resid: Vec<f64> = meas.iter().zip(&model).map(|(a, b)| a - b).collect();
            let sl: Vec<f64> = c.sliding_error.rms.iter().map(|v| v * f).collect();
            // Window centres count from the run's first sample.
            let t0 = s.t_s.first().copied().unwrap_or(0.0);
            let st: Vec<f64> = c.sliding_error.t_s.iter().map(|t| t + t0).collect();
            svgs.push(plots::residual_plot(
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
            )?);
        }
    }
    Ok((svgs, quiet))
}

fn runs(r: &CompareReport) -> Result<Markup> {
    let mut parts = Vec::new();
    for run in &r.runs {
        let (svgs, quiet) = run_plots(r, run)?;
        parts.push(html! {
            details {
                summary { (run_summary(run)) }
                p.meta {
                    "data " code { (run.data) } ", model " code { (run.model) } ", "
                    (run.n_samples) " samples at " (fmt_num(run.dt_s)) " s"
                    @if !run.repairs.is_empty() { "; repairs: " (run.repairs) }
                    @if let Some(t) = run.data_trip_s {
                        (format!("; data tripped the safety switch at {t:.3} s"))
                    }
                    @if let Some(t) = run.model_trip_s {
                        (format!("; model tripped it at {t:.3} s"))
                    }
                }
                div.plots { @for s in &svgs { (svg(s)) } }
                @if !quiet.is_empty() {
                    p.note { "Without signal (not plotted): " (quiet.join(", ")) "." }
                }
            }
        });
    }
    Ok(html! {
        section id="runs" {
            h2 { "Runs: measured against model" }
            p.note {
                "Measured (grey) and model replay (orange) of heave, pitch, roll (from the lasers, \
                 Eq 5.2) and the flap angles carrying signal; h in mm, angles in degrees. Under each, \
                 the residual (measured − model, red), its RMS over a sliding window (grey) and the \
                 channel's noise RMS (orange line): a model at the noise ceiling keeps the sliding \
                 RMS on that line."
            }
            @for p in &parts { (p) }
        }
    })
}

fn spectra(r: &CompareReport) -> Result<Markup> {
    let mut parts = Vec::new();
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
        let mut svgs = Vec::new();
        for (k, c) in run.channels.iter().enumerate() {
            if k >= FIRST_FLAP_CHANNEL && !c.flagged {
                continue;
            }
            let idx = channel_index(r, &c.name).unwrap_or(k);
            let (u, f) = unit_of(r, idx);
            let f2 = f * f;
            let psd: Vec<f64> = c.spectrum.psd.iter().map(|v| v * f2).collect();
            svgs.push(plots::spectrum_plot(
                &format!("{} {} residual", run.id, channel_label(&c.name)),
                &format!("{u}²/Hz"),
                &c.spectrum.f_hz,
                &psd,
                c.spectrum.noise_floor * f2,
            )?);
        }
        parts.push(html! {
            details {
                summary {
                    b { (run.id) } " — residual peaks: "
                    @if peaks.is_empty() { "none above the floor" } @else { (peaks.join(", ")) }
                }
                div.plots { @for s in &svgs { (svg(s)) } }
            }
        });
    }
    Ok(html! {
        section id="spectra" {
            h2 { "Residual spectra against the noise floor" }
            p.note {
                "Welch PSD of the residual (measured − model) and the channel's white-noise floor. \
                 A model at the noise ceiling leaves a residual on the floor; a peak above it is \
                 dynamics the model misses."
            }
            @for p in &parts { (p) }
        }
    })
}

fn whiteness(r: &CompareReport) -> Markup {
    html! {
        section id="whiteness" {
            h2 { "Residual whiteness and correlation with the flaps" }
            p.note {
                "Residual and noise RMS in display units (mm, deg). Ljung–Box: white when p ≥ α. \
                 Cross-correlation: the largest normalized residual–flap correlation, its lag and \
                 the 99 % bound for white, uncorrelated series. Flagged rows are shaded."
            }
            table {
                tr {
                    th.l { "run" } th.l { "channel" } th { "fit %" } th { "ceiling %" }
                    th { "residual RMS" } th { "noise RMS" } th { "LB lags" } th { "LB Q" }
                    th { "LB p" } th { "white" } th.l { "xcorr input" } th { "peak" }
                    th { "lag (s)" } th { "bound" } th.l { "reasons" }
                }
                @for run in &r.runs {
                    @for (k, c) in run.channels.iter().enumerate() {
                        @let (u, f) = unit_of(r, channel_index(r, &c.name).unwrap_or(k));
                        @let lb = &c.ljung_box;
                        tr class=[c.flagged.then_some("flag")] {
                            td.l { (run.id) }
                            td.l { (channel_label(&c.name)) }
                            td { (num(Some(c.fit_pct), 1)) }
                            td { (num(Some(c.ceiling_pct), 1)) }
                            td { (fmt_num(c.residual_rms * f)) " " (u) }
                            td { (fmt_num(c.noise_rms * f)) " " (u) }
                            td { (lb.lags) }
                            td { (num(Some(lb.q), 1)) }
                            td { (num(Some(lb.p_value), 3)) }
                            td { @if lb.white { "yes" } @else { "no" } }
                            @if let Some(x) = &c.xcorr_flap {
                                td.l {
                                    (channel_label(&x.input))
                                    @if x.significant { " (significant)" }
                                }
                                td { (num(Some(x.peak), 3)) }
                                td { (num(Some(x.lag_s), 3)) }
                                td { (num(Some(x.bound), 3)) }
                            } @else {
                                td.l { "–" } td { "–" } td { "–" } td { "–" }
                            }
                            td.l { (c.reasons.join("; ")) }
                        }
                    }
                }
            }
        }
    }
}

fn equation_error(r: &CompareReport) -> Markup {
    let mut dofs: Vec<String> = Vec::new();
    for run in &r.runs {
        for e in &run.equation_error {
            if !dofs.contains(&e.dof) {
                dofs.push(e.dof.clone());
            }
        }
    }
    html! {
        section id="equation-error" {
            h2 { "Equation-error residual RMS per DOF" }
            p.note {
                "r = q̈ measured − q̈ of the model's equations of motion evaluated along the measured \
                 trajectory (m/s² for h, rad/s² for α, β); the same for the model replay's own \
                 processed trajectory (what processing alone leaves), and their ratio."
            }
            @if dofs.is_empty() {
                p.note { "No equation-error residuals." }
            } @else {
                table {
                    tr {
                        th.l { "run" }
                        @for d in &dofs {
                            @let d = channel_label(d);
                            th { (d) " data" } th { (d) " model" } th { (d) " ratio" }
                        }
                    }
                    @for run in &r.runs {
                        tr {
                            td.l { (run.id) }
                            @for d in &dofs {
                                @if let Some(e) = run.equation_error.iter().find(|e| &e.dof == d) {
                                    td { (fmt_num(e.rms)) } td { (fmt_num(e.model_rms)) }
                                    td { (num(Some(e.ratio), 2)) }
                                } @else {
                                    td { "–" } td { "–" } td { "–" }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// A value (× `scale`, `d` decimals) with its interval in brackets.
fn with_interval(v: Option<f64>, iv: Option<(f64, f64)>, scale: f64, d: usize) -> String {
    match (v, iv) {
        (Some(x), Some((lo, hi))) => format!(
            "{} [{}, {}]",
            num(Some(x * scale), d),
            num(Some(lo * scale), d),
            num(Some(hi * scale), d)
        ),
        (Some(x), None) => format!("{} (no interval)", num(Some(x * scale), d)),
        (None, _) => num(None, d),
    }
}

fn modes(r: &CompareReport) -> Markup {
    let pct = |v: Option<f64>| v.map(|x| 100.0 * x);
    html! {
        section id="modes" {
            h2 { "Modal estimates per run" }
            table {
                tr {
                    th.l { "run" } th.l { "channel" } th.l { "method" } th { "data f (Hz)" }
                    th { "data ζ (%)" } th { "model replay f (Hz)" } th { "model replay ζ (%)" }
                    th { "amplitude points" } th.l { "note" }
                }
                @for run in &r.runs {
                    @for m in &run.modes {
                        tr {
                            td.l { (run.id) }
                            td.l { (channel_label(&m.channel)) }
                            td.l { (m.method) }
                            @if m.note.is_some() {
                                td { "not resolvable" } td { "not resolvable" }
                            } @else {
                                td { (with_interval(m.data.map(|x| x.freq_hz), m.freq_interval_hz, 1.0, 3)) }
                                td { (with_interval(m.data.map(|x| x.damping), m.damping_interval, 100.0, 2)) }
                            }
                            td { (num(m.model_replay.map(|x| x.freq_hz), 3)) }
                            td { (num(pct(m.model_replay.map(|x| x.damping)), 2)) }
                            td { (m.amplitude_dependence.len()) }
                            td.l { (m.note.as_deref().unwrap_or("")) }
                        }
                    }
                }
            }
            p.note {
                "Intervals: ± 2 standard errors from the scatter of the 1 s envelope windows (every \
                 other window; ERA gives none). \"Not resolvable\": another structural mode lies \
                 within the record's resolution 2/T of the estimate, so the band-pass holds both and \
                 their beat reads as damping."
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_svg_is_not() {
        let name = r#"run <1> & "case""#;
        let body = html! {
            td.l { (name) }
            div.plots { (svg(r#"<svg xmlns="http://www.w3.org/2000/svg"><text>a &amp; b</text></svg>"#)) }
        };
        let page = page(name, body);
        assert!(
            page.contains("<title>run &lt;1&gt; &amp; &quot;case&quot;</title>"),
            "{page}"
        );
        assert!(page.contains(r#"<td class="l">run &lt;1&gt; &amp; &quot;case&quot;</td>"#));
        assert!(!page.contains(name));
        assert!(
            page.contains("<svg><text>a &amp; b</text></svg>"),
            "svg as it is"
        );
        assert!(page.starts_with("<!DOCTYPE html><html lang=\"en\">"));
    }
}
