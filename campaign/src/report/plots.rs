//! Plot helpers on plain data, each returning one `<svg>` element as text (plotters, SVG
//! backend) ready to inline in HTML: no external references, no script, deterministic bytes
//! (pixel coordinates are integers and every label is formatted here).
//!
//! - [`xy_plot`]: the general x–y plot ([`XyPlot`]): lines, points with error bars, horizontal
//!   reference lines, log y, optional category x axis (for model ladders: one tick per model).
//! - [`time_overlay`]: measured against model (or any few series) over time.
//! - [`vg_plot`]: frequency and damping against wind speed, data with error bars over repeats
//!   and model curves, two panels sharing the wind axis.
//! - [`spectrum_plot`]: a residual PSD against its white-noise floor (log y).
//! - [`heat_map`]: fit as a percentage of its noise ceiling, colour scale with legend, the
//!   numbers in the cells.
//! - [`bar_chart`]: grouped bars over categories (e.g. ΔBIC per model of a ladder).
//!
//! Non-finite values (and non-positive ones on a log axis) are gaps: a line is split there
//! and a point is left out.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::{ErrorBar, PathElement};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{ReportError, Result};

/// An RGB colour.
pub type Colour = (u8, u8, u8);

/// Colour of measured data.
pub const MEASURED: Colour = (55, 55, 55);
/// Colour of the model.
pub const MODEL: Colour = (230, 110, 20);
/// Distinguishable series colours (Tableau 10), for more than two series.
pub const PALETTE: [Colour; 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

const FONT: &str = "sans-serif";

/// The `i`-th palette colour (cycling).
pub fn palette(i: usize) -> Colour {
    PALETTE[i % PALETTE.len()]
}

fn rgb(c: Colour) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// One axis.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Axis {
    /// Axis title (with its unit).
    pub label: String,
    /// Logarithmic (values ≤ 0 are gaps).
    pub log: bool,
    /// Fixed range (min, max) in data units; `None`: from the data, padded 5 %.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis with this title and its range from the data.
    pub fn linear(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            ..Self::default()
        }
    }
    /// A logarithmic axis with this title and its range from the data.
    pub fn log(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            log: true,
            range: None,
        }
    }
}

/// A polyline.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// (x, y) points in order.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: Colour,
    /// Stroke width, px.
    pub width: u32,
    /// Dashed (e.g. a model curve against data, a threshold).
    pub dashed: bool,
}

/// A value with its spread (e.g. median and min/max over repeats).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Lower end of the bar.
    pub lo: f64,
    /// The point.
    pub mid: f64,
    /// Upper end of the bar.
    pub hi: f64,
}

impl Spread {
    /// A point without a bar.
    pub fn point(v: f64) -> Self {
        Self {
            lo: v,
            mid: v,
            hi: v,
        }
    }

    /// Median, minimum and maximum of the finite values; `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mid = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Some(Self {
            lo: v[0],
            mid,
            hi: v[n - 1],
        })
    }
}

/// Points, each with a vertical error bar (drawn when lo < hi).
#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// (x, y spread).
    pub points: Vec<(f64, Spread)>,
    /// Colour.
    pub colour: Colour,
}

/// A horizontal reference line across the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Its y value.
    pub y: f64,
    /// Colour.
    pub colour: Colour,
}

/// Everything an x–y plot shows.
#[derive(Debug, Clone, PartialEq)]
pub struct XyPlot {
    /// Caption above the plot (empty: none).
    pub title: String,
    /// Size in px (width, height).
    pub size: (u32, u32),
    /// x axis.
    pub x: Axis,
    /// y axis.
    pub y: Axis,
    /// Category names at x = 0, 1, 2, … instead of numeric x ticks (model ladders).
    pub x_categories: Option<Vec<String>>,
    /// Lines.
    pub lines: Vec<Line>,
    /// Points with error bars.
    pub markers: Vec<Markers>,
    /// Horizontal reference lines (dashed).
    pub hlines: Vec<HLine>,
}

impl XyPlot {
    /// An empty plot of this size with these axes.
    pub fn new(title: impl Into<String>, size: (u32, u32), x: Axis, y: Axis) -> Self {
        Self {
            title: title.into(),
            size,
            x,
            y,
            x_categories: None,
            lines: Vec::new(),
            markers: Vec::new(),
            hlines: Vec::new(),
        }
    }
}

/// A tick label: at most 4 significant digits, no trailing zeros, scientific outside
/// [1e-3, 1e5).
pub fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        // 1.50e-5 -> 1.5e-5
        if let Some((m, e)) = s.split_once('e') {
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            return format!("{m}e{e}");
        }
        return s;
    }
    let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

fn plot_err(what: &str, e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot {
        plot: what.to_string(),
        reason: e.to_string(),
    }
}

/// Render into a fresh SVG string of `size`, via `draw` on the root area.
fn render(
    what: &str,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
) -> Result<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(what, e))?;
        draw(&root)?;
        root.present().map_err(|e| plot_err(what, e))?;
    }
    // Inline SVG in HTML needs no namespace declaration; dropping it leaves the document
    // without any URL.
    Ok(s.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1))
}

/// Map a y value to plot space (log10 on a log axis); `None` for a gap.
fn ty(axis: &Axis, v: f64) -> Option<f64> {
    if !v.is_finite() {
        None
    } else if axis.log {
        (v > 0.0).then(|| v.log10())
    } else {
        Some(v)
    }
}

/// Range of finite values (in plot space) padded 5 %; a fixed axis range wins.
fn range_of(axis: &Axis, values: impl Iterator<Item = f64>) -> (f64, f64) {
    if let Some((a, b)) = axis.range {
        let (a, b) = (ty(axis, a).unwrap_or(0.0), ty(axis, b).unwrap_or(1.0));
        if b > a {
            return (a, b);
        }
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter_map(|v| ty(axis, v)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Split a polyline at gaps into runs of drawable (plot-space) points.
fn segments(x: &Axis, y: &Axis, pts: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur = Vec::new();
    for &(a, b) in pts {
        match (ty(x, a), ty(y, b)) {
            (Some(a), Some(b)) => cur.push((a, b)),
            _ => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// A tick label for a plot-space value on this axis.
fn tick(axis: &Axis, v: f64) -> String {
    if axis.log {
        // Two significant digits: decades read 0.001, 0.01; half-decades 0.0032.
        let x = 10f64.powf(v);
        let p = 10f64.powf(x.log10().floor() - 1.0);
        fmt_num((x / p).round() * p)
    } else {
        fmt_num(v)
    }
}

fn dashed_path(
    pts: &[(f64, f64)],
    style: ShapeStyle,
) -> DashedLineSeries<std::vec::IntoIter<(f64, f64)>, i32> {
    DashedLineSeries::new(pts.to_vec(), 6, 4, style)
}

/// Draw an x–y plot on an area (used by [`xy_plot`] and the multi-panel plots).
fn draw_xy(area: &DrawingArea<SVGBackend<'_>, Shift>, p: &XyPlot) -> Result<()> {
    let what = if p.title.is_empty() { "plot" } else { &p.title };
    let e = |err| plot_err(what, err);
    let xs = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.0))
        .chain(p.markers.iter().flat_map(|m| m.points.iter().map(|q| q.0)));
    let (x0, x1) = match &p.x_categories {
        Some(c) => (-0.5, c.len().max(1) as f64 - 0.5),
        None => range_of(&p.x, xs),
    };
    let ys = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.1))
        .chain(
            p.markers
                .iter()
                .flat_map(|m| m.points.iter().flat_map(|q| [q.1.lo, q.1.mid, q.1.hi])),
        )
        .chain(p.hlines.iter().map(|h| h.y));
    let (y0, y1) = range_of(&p.y, ys);
    let mut b = ChartBuilder::on(area);
    b.margin(8).x_label_area_size(38).y_label_area_size(70);
    if !p.title.is_empty() {
        b.caption(&p.title, (FONT, 15));
    }
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
    let xf = |v: &f64| tick(&p.x, *v);
    let yf = |v: &f64| tick(&p.y, *v);
    let cat_fmt = |v: &f64| {
        let i = v.round();
        match &p.x_categories {
            Some(c) if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < c.len() => {
                c[i as usize].clone()
            }
            _ => String::new(),
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.x.label.as_str())
        .y_desc(p.y.label.as_str())
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .y_labels(6)
        .y_label_formatter(&yf);
    match &p.x_categories {
        Some(c) => {
            mesh.x_labels(c.len().max(1) * 2 + 1)
                .x_label_formatter(&cat_fmt)
                .disable_x_mesh();
        }
        None => {
            mesh.x_labels(8).x_label_formatter(&xf);
        }
    }
    mesh.draw().map_err(e)?;

    let mut legend = false;
    for h in &p.hlines {
        let Some(yv) = ty(&p.y, h.y) else { continue };
        let style = rgb(h.colour).stroke_width(1);
        let s = chart
            .draw_series(dashed_path(&[(x0, yv), (x1, yv)], style))
            .map_err(e)?;
        if !h.label.is_empty() {
            legend = true;
            let c = rgb(h.colour);
            s.label(h.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
        }
    }
    for l in &p.lines {
        let style = rgb(l.colour).stroke_width(l.width.max(1));
        let mut first = true;
        for seg in segments(&p.x, &p.y, &l.points) {
            let s = if l.dashed {
                chart.draw_series(dashed_path(&seg, style)).map_err(e)?
            } else {
                chart.draw_series(LineSeries::new(seg, style)).map_err(e)?
            };
            if first && !l.label.is_empty() {
                legend = true;
                let (c, w) = (rgb(l.colour), l.width.max(1));
                s.label(l.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(w))
                });
            }
            first = false;
        }
    }
    for m in &p.markers {
        let c = rgb(m.colour);
        let pts: Vec<(f64, Spread)> = m
            .points
            .iter()
            .filter_map(|(x, s)| {
                let x = ty(&p.x, *x)?;
                let mid = ty(&p.y, s.mid)?;
                let lo = ty(&p.y, s.lo).unwrap_or(mid);
                let hi = ty(&p.y, s.hi).unwrap_or(mid);
                Some((x, Spread { lo, mid, hi }))
            })
            .collect();
        chart
            .draw_series(
                pts.iter()
                    .filter(|(_, s)| s.hi > s.lo)
                    .map(|(x, s)| ErrorBar::new_vertical(*x, s.lo, s.mid, s.hi, c.filled(), 6)),
            )
            .map_err(e)?;
        let s = chart
            .draw_series(
                pts.iter()
                    .map(|(x, s)| Circle::new((*x, s.mid), 3, c.filled())),
            )
            .map_err(e)?;
        if !m.label.is_empty() {
            legend = true;
            s.label(m.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled()));
        }
    }
    if legend {
        draw_legend(&mut chart).map_err(e)?;
    }
    Ok(())
}

/// The series legend, upper right, on a translucent box.
fn draw_legend<'a, 'b: 'a>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> std::result::Result<(), DrawingAreaErrorKind<std::io::Error>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(190, 190, 190))
        .label_font((FONT, 12))
        .draw()
}

/// Render an x–y plot as an `<svg>` element.
pub fn xy_plot(p: &XyPlot) -> Result<String> {
    render(&p.title, p.size, |root| draw_xy(root, p))
}

/// At most about `max_points` points of a long series, keeping each bucket's minimum and
/// maximum in time order (the envelope survives, unlike a plain stride). Gaps (non-finite
/// values) are kept as gaps.
pub fn decimate_minmax(t: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let buckets = (max_points / 2).max(1);
    if n <= 2 * buckets {
        return t.iter().zip(y).map(|(&a, &b)| (a, b)).take(n).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for k in 0..buckets {
        let (a, b) = (k * n / buckets, (k + 1) * n / buckets);
        let idx: Vec<usize> = (a..b).filter(|&i| y[i].is_finite()).collect();
        if idx.len() < b - a {
            // A gap inside: keep it visible.
            out.push((t[a], f64::NAN));
        }
        if let (Some(&imin), Some(&imax)) = (
            idx.iter().min_by(|&&i, &&j| y[i].total_cmp(&y[j])),
            idx.iter().max_by(|&&i, &&j| y[i].total_cmp(&y[j])),
        ) {
            let (first, second) = if imin <= imax {
                (imin, imax)
            } else {
                (imax, imin)
            };
            out.push((t[first], y[first]));
            if second != first {
                out.push((t[second], y[second]));
            }
        }
    }
    out
}

/// Several series over time (e.g. `[("measured", …), ("model", …)]`): the first two take
/// the measured and model colours, further ones the palette. Long series are decimated to
/// about 1500 points ([`decimate_minmax`]).
pub fn time_overlay(
    title: &str,
    y_label: &str,
    t_s: &[f64],
    series: &[(&str, &[f64])],
) -> Result<String> {
    let mut p = XyPlot::new(
        title,
        (760, 250),
        Axis::linear("time (s)"),
        Axis::linear(y_label),
    );
    for (i, (label, y)) in series.iter().enumerate() {
        if y.len() != t_s.len() {
            return Err(ReportError::Invalid {
                field: format!("{title}: series {label}"),
                reason: format!("{} values for {} times", y.len(), t_s.len()),
            });
        }
        p.lines.push(Line {
            label: (*label).to_string(),
            points: decimate_minmax(t_s, y, 1500),
            colour: match i {
                0 => MEASURED,
                1 => MODEL,
                k => palette(k),
            },
            width: if i == 1 { 2 } else { 1 },
            dashed: false,
        });
    }
    xy_plot(&p)
}

/// Colour of a residual trace.
pub const RESIDUAL: Colour = (200, 30, 50);

/// The residual (measured − model) of one channel over time, with its sliding-window RMS
/// (`sliding_t_s`, `sliding_rms`, computed by compare) and the channel's noise RMS as a
/// reference line: at 93 % fit the overlay alone hides where the model misses.
pub fn residual_plot(
    title: &str,
    y_label: &str,
    t_s: &[f64],
    residual: &[f64],
    sliding: (&[f64], &[f64], f64),
    noise_rms: f64,
) -> Result<String> {
    let (sliding_t_s, sliding_rms, window_s) = sliding;
    if residual.len() != t_s.len() || sliding_rms.len() != sliding_t_s.len() {
        return Err(ReportError::Invalid {
            field: format!("{title}: residual"),
            reason: format!(
                "{} residual values for {} times, {} sliding values for {} times",
                residual.len(),
                t_s.len(),
                sliding_rms.len(),
                sliding_t_s.len()
            ),
        });
    }
    let mut p = XyPlot::new(
        title,
        (760, 190),
        Axis::linear("time (s)"),
        Axis::linear(y_label),
    );
    p.lines.push(Line {
        label: "residual".into(),
        points: decimate_minmax(t_s, residual, 1500),
        colour: RESIDUAL,
        width: 1,
        dashed: false,
    });
    p.lines.push(Line {
        label: format!("sliding RMS ({window_s} s)"),
        points: sliding_t_s
            .iter()
            .copied()
            .zip(sliding_rms.iter().copied())
            .collect(),
        colour: MEASURED,
        width: 2,
        dashed: false,
    });
    p.hlines.push(HLine {
        label: "noise RMS".into(),
        y: noise_rms,
        colour: MODEL,
    });
    xy_plot(&p)
}

/// One mode on a V–g plot.
#[derive(Debug, Clone, PartialEq)]
pub struct VgMode {
    /// Its name (`heave`, `pitch`, …).
    pub label: String,
    /// Identified from data: (wind m/s, frequency Hz, damping ratio), spreads over repeats.
    pub data: Vec<(f64, Spread, Spread)>,
    /// The model: (wind m/s, frequency Hz, damping ratio), in wind order.
    pub model: Vec<(f64, f64, f64)>,
}

/// Frequency (top) and damping in % of critical (bottom) against wind speed: data as points
/// with min–max bars over repeats, the model as dashed lines of the same colour, and the zero
/// damping line (flutter).
pub fn vg_plot(title: &str, modes: &[VgMode]) -> Result<String> {
    let size = (760, 520);
    let mut freq = XyPlot::new(
        title,
        (size.0, size.1 / 2),
        Axis::linear("wind speed (m/s)"),
        Axis::linear("frequency (Hz)"),
    );
    let mut damp = XyPlot::new(
        "",
        (size.0, size.1 / 2),
        Axis::linear("wind speed (m/s)"),
        Axis::linear("damping (% of critical)"),
    );
    damp.hlines.push(HLine {
        label: String::new(),
        y: 0.0,
        colour: (200, 0, 0),
    });
    let pct = |s: &Spread| Spread {
        lo: 100.0 * s.lo,
        mid: 100.0 * s.mid,
        hi: 100.0 * s.hi,
    };
    for (i, m) in modes.iter().enumerate() {
        let c = palette(i);
        for (plot, data, model) in [
            (
                &mut freq,
                m.data.iter().map(|d| (d.0, d.1)).collect::<Vec<_>>(),
                m.model.iter().map(|d| (d.0, d.1)).collect::<Vec<_>>(),
            ),
            (
                &mut damp,
                m.data.iter().map(|d| (d.0, pct(&d.2))).collect(),
                m.model.iter().map(|d| (d.0, 100.0 * d.2)).collect(),
            ),
        ] {
            plot.markers.push(Markers {
                label: format!("{} data", m.label),
                points: data,
                colour: c,
            });
            plot.lines.push(Line {
                label: format!("{} model", m.label),
                points: model,
                colour: c,
                width: 2,
                dashed: true,
            });
        }
    }
    // One wind axis for both panels.
    let winds = modes.iter().flat_map(|m| {
        m.data
            .iter()
            .map(|d| d.0)
            .chain(m.model.iter().map(|d| d.0))
    });
    let r = range_of(&Axis::default(), winds);
    freq.x.range = Some(r);
    damp.x.range = Some(r);
    render(title, size, |root| {
        let (top, bottom) = root.split_vertically(size.1 / 2);
        draw_xy(&top, &freq)?;
        draw_xy(&bottom, &damp)
    })
}

/// A residual's one-sided PSD against the white-noise floor (log y), `unit` being the PSD's
/// unit (e.g. `mm²/Hz`). The frequency 0 bin is left out (log axis of a detrended signal).
pub fn spectrum_plot(
    title: &str,
    unit: &str,
    f_hz: &[f64],
    psd: &[f64],
    noise_floor: f64,
) -> Result<String> {
    if f_hz.len() != psd.len() {
        return Err(ReportError::Invalid {
            field: format!("{title}: psd"),
            reason: format!("{} values for {} frequencies", psd.len(), f_hz.len()),
        });
    }
    let mut p = XyPlot::new(
        title,
        (760, 250),
        Axis::linear("frequency (Hz)"),
        Axis::log(format!("PSD ({unit})")),
    );
    p.lines.push(Line {
        label: "residual".into(),
        points: f_hz
            .iter()
            .zip(psd)
            .filter(|(f, _)| **f > 0.0)
            .map(|(&f, &v)| (f, v))
            .collect(),
        colour: MODEL,
        width: 1,
        dashed: false,
    });
    p.hlines.push(HLine {
        label: "noise floor".into(),
        y: noise_floor,
        colour: MEASURED,
    });
    xy_plot(&p)
}

/// A fit map: rows × columns of fit % with their noise ceilings.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Caption.
    pub title: String,
    /// Row labels (channels).
    pub rows: Vec<String>,
    /// Column labels (operating points).
    pub cols: Vec<String>,
    /// fit % [row][col]; `None`: no value (shown grey).
    pub fit_pct: Vec<Vec<Option<f64>>>,
    /// ceiling % [row][col].
    pub ceiling_pct: Vec<Vec<Option<f64>>>,
    /// Flagged cells get a heavy border [row][col] (may be empty: none).
    pub flagged: Vec<Vec<bool>>,
}

/// Colour stops of the heat map: fit as % of its ceiling → colour.
pub const HEAT_STOPS: [(f64, Colour); 5] = [
    (0.0, (165, 0, 38)),
    (50.0, (244, 109, 67)),
    (80.0, (254, 224, 139)),
    (95.0, (166, 217, 106)),
    (100.0, (26, 152, 80)),
];

/// Colour of a fit that is `rel_pct` % of its ceiling (clamped to 0..100, linear between
/// [`HEAT_STOPS`]).
pub fn heat_colour(rel_pct: f64) -> Colour {
    let v = if rel_pct.is_nan() {
        0.0
    } else {
        rel_pct.clamp(0.0, 100.0)
    };
    for w in HEAT_STOPS.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if v <= b {
            let s = (v - a) / (b - a);
            let m = |x: u8, y: u8| (x as f64 + s * (y as f64 - x as f64)).round() as u8;
            return (m(ca.0, cb.0), m(ca.1, cb.1), m(ca.2, cb.2));
        }
    }
    HEAT_STOPS[HEAT_STOPS.len() - 1].1
}

/// Fit relative to ceiling, %: 100 fit / ceiling; `None` unless both are finite and the
/// ceiling is positive.
pub fn relative_fit(fit: Option<f64>, ceiling: Option<f64>) -> Option<f64> {
    match (fit, ceiling) {
        (Some(f), Some(c)) if f.is_finite() && c.is_finite() && c > 0.0 => Some(100.0 * f / c),
        _ => None,
    }
}

/// The fit map as an `<svg>`: cell colour = fit as % of its ceiling ([`heat_colour`]), cell
/// text = fit % over "of <ceiling>", flagged cells outlined, a colour bar legend at the right.
pub fn heat_map(h: &HeatMap) -> Result<String> {
    let (nr, nc) = (h.rows.len(), h.cols.len());
    let get = |m: &Vec<Vec<Option<f64>>>, r: usize, c: usize| {
        m.get(r).and_then(|v| v.get(c)).copied().flatten()
    };
    let (cw, ch) = (92i32, 34i32);
    let (left, top) = (86i32, 64i32);
    let legend_w = 110i32;
    let width = (left + cw * nc as i32 + legend_w).max(360) as u32;
    let height = (top + ch * nr as i32 + 20).max(200) as u32;
    let what = if h.title.is_empty() {
        "heat map"
    } else {
        &h.title
    };
    let e = |err| plot_err(what, err);
    render(what, (width, height), |root| {
        let text = |s: &str, size: i32, pos: (i32, i32), hp: HPos, colour: RGBColor| {
            Text::new(
                s.to_string(),
                pos,
                (FONT, size)
                    .into_font()
                    .color(&colour)
                    .pos(Pos::new(hp, VPos::Center)),
            )
        };
        root.draw(&text(
            &h.title,
            15,
            (width as i32 / 2, 14),
            HPos::Center,
            BLACK,
        ))
        .map_err(e)?;
        for (c, label) in h.cols.iter().enumerate() {
            let x = left + cw * c as i32 + cw / 2;
            // Column labels on two lines when long ("case @ wind").
            let (a, b) = match label.split_once(" @ ") {
                Some((a, b)) => (a.to_string(), format!("@ {b}")),
                None => (label.clone(), String::new()),
            };
            root.draw(&text(&a, 11, (x, top - 28), HPos::Center, BLACK))
                .map_err(e)?;
            root.draw(&text(&b, 11, (x, top - 14), HPos::Center, BLACK))
                .map_err(e)?;
        }
        for (r, label) in h.rows.iter().enumerate() {
            let y = top + ch * r as i32;
            root.draw(&text(label, 12, (left - 6, y + ch / 2), HPos::Right, BLACK))
                .map_err(e)?;
            for c in 0..nc {
                let x = left + cw * c as i32;
                let fit = get(&h.fit_pct, r, c);
                let ceil = get(&h.ceiling_pct, r, c);
                let rel = relative_fit(fit, ceil);
                let fill = match (fit, rel) {
                    (Some(_), Some(v)) => rgb(heat_colour(v)),
                    (Some(_), None) => RGBColor(200, 200, 200),
                    _ => RGBColor(235, 235, 235),
                };
                root.draw(&Rectangle::new([(x, y), (x + cw, y + ch)], fill.filled()))
                    .map_err(e)?;
                let flagged = h
                    .flagged
                    .get(r)
                    .and_then(|v| v.get(c))
                    .copied()
                    .unwrap_or(false);
                let border = if flagged {
                    BLACK.stroke_width(3)
                } else {
                    WHITE.stroke_width(1)
                };
                root.draw(&Rectangle::new(
                    [(x + 1, y + 1), (x + cw - 1, y + ch - 1)],
                    border,
                ))
                .map_err(e)?;
                let ink = match rel {
                    Some(v) if !(25.0..97.0).contains(&v) => WHITE,
                    _ => BLACK,
                };
                let main = fit.map(|f| format!("{f:.1}")).unwrap_or_else(|| "—".into());
                root.draw(&text(&main, 13, (x + cw / 2, y + 11), HPos::Center, ink))
                    .map_err(e)?;
                if let (Some(_), Some(cv)) = (fit, ceil) {
                    root.draw(&text(
                        &format!("of {cv:.1}"),
                        10,
                        (x + cw / 2, y + 25),
                        HPos::Center,
                        ink,
                    ))
                    .map_err(e)?;
                }
            }
        }
        // Colour bar: fit as % of ceiling.
        let bx = left + cw * nc as i32 + 24;
        let (by0, by1) = (top, top + (ch * nr as i32).max(120));
        root.draw(&text(
            "fit / ceiling",
            11,
            (bx + 10, top - 28),
            HPos::Center,
            BLACK,
        ))
        .map_err(e)?;
        let steps = 50;
        for k in 0..steps {
            let v1 = 100.0 * (1.0 - k as f64 / steps as f64);
            let ya = by0 + (by1 - by0) * k / steps;
            let yb = by0 + (by1 - by0) * (k + 1) / steps;
            root.draw(&Rectangle::new(
                [(bx, ya), (bx + 18, yb)],
                rgb(heat_colour(v1)).filled(),
            ))
            .map_err(e)?;
        }
        root.draw(&Rectangle::new(
            [(bx, by0), (bx + 18, by1)],
            RGBColor(120, 120, 120),
        ))
        .map_err(e)?;
        for v in [0.0, 50.0, 80.0, 95.0, 100.0] {
            let y = by1 - ((by1 - by0) as f64 * v / 100.0).round() as i32;
            root.draw(&PathElement::new(vec![(bx + 18, y), (bx + 22, y)], BLACK))
                .map_err(e)?;
            root.draw(&text(
                &format!("{v:.0} %"),
                10,
                (bx + 25, y),
                HPos::Left,
                BLACK,
            ))
            .map_err(e)?;
        }
        Ok(())
    })
}

/// Grouped bars over categories (e.g. per model of a ladder: ΔBIC, or train and held-out
/// fit side by side).
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Caption.
    pub title: String,
    /// y axis title with unit.
    pub y_label: String,
    /// Category names along x.
    pub categories: Vec<String>,
    /// (legend label, one value per category; `None`: no bar).
    pub groups: Vec<(String, Vec<Option<f64>>)>,
    /// A dashed reference line (e.g. a threshold), with its label.
    pub reference: Option<(String, f64)>,
}

/// Render grouped bars as an `<svg>`: within each category one bar per group, palette
/// colours, the zero line always in range.
pub fn bar_chart(b: &BarChart) -> Result<String> {
    let n = b.categories.len().max(1);
    let g = b.groups.len().max(1);
    let width = (140 + 70 * n as u32 * (g as u32).min(3)).clamp(420, 900);
    let what = if b.title.is_empty() {
        "bar chart"
    } else {
        &b.title
    };
    let e = |err| plot_err(what, err);
    let vals = b
        .groups
        .iter()
        .flat_map(|(_, v)| v.iter().flatten().copied())
        .chain(b.reference.iter().map(|r| r.1))
        .chain([0.0]);
    let (y0, y1) = range_of(&Axis::default(), vals);
    render(what, (width, 300), |root| {
        let mut cb = ChartBuilder::on(root);
        cb.margin(8).x_label_area_size(38).y_label_area_size(70);
        if !b.title.is_empty() {
            cb.caption(&b.title, (FONT, 15));
        }
        let mut chart = cb
            .build_cartesian_2d(-0.5..(n as f64 - 0.5), y0..y1)
            .map_err(e)?;
        let yf = |v: &f64| fmt_num(*v);
        let xf = |v: &f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < b.categories.len() {
                b.categories[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(2 * n + 1)
            .x_label_formatter(&xf)
            .y_labels(6)
            .y_label_formatter(&yf)
            .y_desc(b.y_label.as_str())
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(e)?;
        let slot = 0.8 / g as f64;
        for (k, (label, values)) in b.groups.iter().enumerate() {
            let c = rgb(palette(k));
            let bars: Vec<Rectangle<(f64, f64)>> = values
                .iter()
                .enumerate()
                .filter_map(|(i, v)| {
                    let v = v.filter(|v| v.is_finite())?;
                    let xa = i as f64 - 0.4 + slot * k as f64;
                    Some(Rectangle::new(
                        [(xa, 0.0), (xa + slot * 0.92, v)],
                        c.filled(),
                    ))
                })
                .collect();
            let s = chart.draw_series(bars).map_err(e)?;
            if !label.is_empty() {
                s.label(label.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled())
                });
            }
        }
        chart
            .draw_series(LineSeries::new(
                vec![(-0.5, 0.0), (n as f64 - 0.5, 0.0)],
                BLACK.stroke_width(1),
            ))
            .map_err(e)?;
        if let Some((label, y)) = &b.reference {
            let s = chart
                .draw_series(dashed_path(
                    &[(-0.5, *y), (n as f64 - 0.5, *y)],
                    RGBColor(200, 0, 0).stroke_width(1),
                ))
                .map_err(e)?;
            s.label(label.as_str())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(200, 0, 0)));
        }
        draw_legend(&mut chart).map_err(e)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_exact_enough() {
        assert_eq!(fmt_num(0.30000000000000004), "0.3");
        assert_eq!(fmt_num(12.5), "12.5");
        assert_eq!(fmt_num(-0.0), "0");
        assert_eq!(fmt_num(1234.5678), "1235");
        assert_eq!(fmt_num(1.5e-5), "1.5e-5");
        assert_eq!(fmt_num(2e6), "2e6");
        assert_eq!(fmt_num(f64::NAN), "–");
    }

    #[test]
    fn spread_is_median_min_max_of_finite_values() {
        let s = Spread::of(&[3.0, f64::NAN, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((s.lo, s.mid, s.hi), (1.0, 2.5, 10.0));
        assert!(Spread::of(&[f64::NAN]).is_none());
    }

    #[test]
    fn heat_colours_follow_the_stops_and_clamp() {
        assert_eq!(heat_colour(100.0), HEAT_STOPS[4].1);
        assert_eq!(heat_colour(130.0), HEAT_STOPS[4].1);
        assert_eq!(heat_colour(-20.0), HEAT_STOPS[0].1);
        assert_eq!(heat_colour(80.0), HEAT_STOPS[2].1);
        // Halfway between the 0 and 50 stops.
        let c = heat_colour(25.0);
        assert_eq!(c, (205, 55, 53));
        assert_eq!(relative_fit(Some(45.0), Some(90.0)), Some(50.0));
        assert_eq!(relative_fit(Some(45.0), Some(0.0)), None);
    }

    #[test]
    fn minmax_decimation_keeps_the_extremes_in_time_order() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
        let mut y: Vec<f64> = t.iter().map(|t| (t * 3.0).sin()).collect();
        y[4321] = 7.0;
        y[777] = -7.0;
        let d = decimate_minmax(&t, &y, 500);
        assert!(d.len() <= 501, "{}", d.len());
        assert!(d.windows(2).all(|w| w[1].0 > w[0].0));
        assert!(d.contains(&(t[4321], 7.0)) && d.contains(&(t[777], -7.0)));
        y[5000] = f64::NAN;
        assert!(decimate_minmax(&t, &y, 500).iter().any(|p| p.1.is_nan()));
        // Short series pass through.
        assert_eq!(decimate_minmax(&t[..10], &y[..10], 500).len(), 10);
    }

    #[test]
    fn gaps_split_lines_and_log_axes_drop_non_positive_values() {
        let lin = Axis::linear("x");
        let log = Axis::log("y");
        let pts = [(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 4.0)];
        assert_eq!(segments(&lin, &lin, &pts).len(), 2);
        let pts = [(0.0, 10.0), (1.0, 100.0), (2.0, -1.0), (3.0, 1.0)];
        let s = segments(&lin, &log, &pts);
        assert_eq!(s, vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(3.0, 0.0)]]);
    }

    #[test]
    fn plots_are_svg_without_urls_and_deterministic() {
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.005).collect();
        let a: Vec<f64> = t.iter().map(|t| (6.0 * t).sin()).collect();
        let b: Vec<f64> = t.iter().map(|t| 0.9 * (6.0 * t + 0.1).sin()).collect();
        let svgs = [
            time_overlay(
                "h <run & 1>",
                "h (mm)",
                &t,
                &[("measured", &a), ("model", &b)],
            )
            .unwrap(),
            spectrum_plot(
                "psd",
                "mm²/Hz",
                &t,
                &a.iter().map(|v| v * v).collect::<Vec<_>>(),
                0.1,
            )
            .unwrap(),
            vg_plot(
                "V–g",
                &[VgMode {
                    label: "heave".into(),
                    data: vec![(
                        4.0,
                        Spread {
                            lo: 1.9,
                            mid: 2.0,
                            hi: 2.1,
                        },
                        Spread::point(0.01),
                    )],
                    model: vec![(2.0, 2.05, 0.012), (6.0, 2.02, 0.008)],
                }],
            )
            .unwrap(),
            heat_map(&HeatMap {
                title: "fit".into(),
                rows: vec!["h".into(), "alpha".into()],
                cols: vec!["none @ 4 m/s".into()],
                fit_pct: vec![vec![Some(80.0)], vec![None]],
                ceiling_pct: vec![vec![Some(90.0)], vec![Some(50.0)]],
                flagged: vec![vec![true], vec![false]],
            })
            .unwrap(),
            bar_chart(&BarChart {
                title: "ΔBIC".into(),
                y_label: "ΔBIC".into(),
                categories: vec!["baseline".into(), "+ friction".into()],
                groups: vec![("ΔBIC".into(), vec![Some(0.0), Some(-42.0)])],
                reference: Some(("−10".into(), -10.0)),
            })
            .unwrap(),
        ];
        for s in &svgs {
            assert!(s.starts_with("<svg"), "{}", &s[..40.min(s.len())]);
            assert!(s.trim_end().ends_with("</svg>"));
            assert!(!s.contains("http"), "no URL");
            assert!(
                !s.contains("NaN") && !s.contains("inf"),
                "finite coordinates"
            );
        }
        assert!(svgs[0].contains("h &lt;run &amp; 1&gt;"), "title escaped");
        assert!(svgs[0].contains("<polyline"), "lines drawn");
        assert!(svgs[3].contains("80.0") && svgs[3].contains("of 90.0") && svgs[3].contains("—"));
        assert!(svgs[4].contains("+ friction"));
        let again = time_overlay(
            "h <run & 1>",
            "h (mm)",
            &t,
            &[("measured", &a), ("model", &b)],
        )
        .unwrap();
        assert_eq!(svgs[0], again);
        assert!(time_overlay("x", "y", &t, &[("short", &a[..3])]).is_err());
    }
}
