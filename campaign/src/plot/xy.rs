//! The x–y plot: lines, points with error bars, reference lines and markers for missing
//! values over linear, log or category axes; one per SVG ([`xy_plot`]) or several as panels
//! of one figure ([`panels`]).
//!
//! Non-finite values (and non-positive ones on a log axis) are gaps: a line is split there
//! (a lone point of a split line is a dot, hollow on a dashed line so that a model's point does
//! not read as data) and a point is left out.

use plotters::coord::types::RangedCoordf64;
use plotters::element::{ErrorBar, PathElement};
use plotters::prelude::*;

use super::{
    Area, Chart, Colour, FONT, PlotError, Result, draw_legend, log_tick_label, plot_err, render,
    rgb, tick_label,
};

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
    /// (x, y) points in order; a non-finite y breaks the line.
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
    /// Dot radius, px.
    pub radius: u32,
    /// Opacity of the dots, 0..1.
    pub opacity: f64,
}

impl Markers {
    /// Opaque dots of radius 3 px.
    pub fn new(label: impl Into<String>, points: Vec<(f64, Spread)>, colour: Colour) -> Self {
        Self {
            label: label.into(),
            points,
            colour,
            radius: 3,
            opacity: 1.0,
        }
    }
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

/// x positions where a series has no value (e.g. no flutter found): hollow triangles at the
/// top of the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Missing {
    /// The x values.
    pub xs: Vec<f64>,
    /// Colour (of the series).
    pub colour: Colour,
}

/// Everything an x–y plot shows.
#[derive(Debug, Clone, PartialEq)]
pub struct XyPlot {
    /// Caption above the plot (empty: none).
    pub title: String,
    /// Size in px (width, height) of a plot of its own ([`xy_plot`]).
    pub size: (u32, u32),
    /// x axis.
    pub x: Axis,
    /// y axis.
    pub y: Axis,
    /// Category names at x = 0, 1, 2, … instead of numeric x ticks.
    pub x_categories: Option<Vec<String>>,
    /// Lines.
    pub lines: Vec<Line>,
    /// Points with error bars.
    pub markers: Vec<Markers>,
    /// Horizontal reference lines (dashed).
    pub hlines: Vec<HLine>,
    /// Missing values, at the top.
    pub missing: Vec<Missing>,
    /// Legend text of the missing-value triangle (shown when any is drawn).
    pub missing_label: String,
    /// Room above the data, as a fraction of the y span (for the legend).
    pub headroom: f64,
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
            missing: Vec::new(),
            missing_label: String::new(),
            headroom: 0.0,
        }
    }

    /// Every y value it draws (in data units, gaps included): the lines' points, the markers'
    /// spreads and the reference lines.
    pub fn y_values(&self) -> impl Iterator<Item = f64> + '_ {
        self.lines
            .iter()
            .flat_map(|l| l.points.iter().map(|q| q.1))
            .chain(
                self.markers
                    .iter()
                    .flat_map(|m| m.points.iter().flat_map(|q| [q.1.lo, q.1.mid, q.1.hi])),
            )
            .chain(self.hlines.iter().map(|h| h.y))
    }

    fn has_missing(&self) -> bool {
        self.missing.iter().any(|m| !m.xs.is_empty())
    }
}

/// Map a value to plot space (log10 on a log axis); `None` for a gap.
pub(crate) fn ty(axis: &Axis, v: f64) -> Option<f64> {
    if !v.is_finite() {
        None
    } else if axis.log {
        (v > 0.0).then(|| v.log10())
    } else {
        Some(v)
    }
}

/// Range of finite values (in plot space) padded 5 %; a fixed axis range wins.
pub(crate) fn range_of(axis: &Axis, values: impl Iterator<Item = f64>) -> (f64, f64) {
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
pub(crate) fn segments(x: &Axis, y: &Axis, pts: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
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

/// The span to pass [`tick_label`] for the ticks plotters puts on `lo..hi` with at most `n`
/// labels: ten tick steps, so the labels carry the decimals of the step (ticks 0, 1, 2 and
/// not 0.0, 1.0, 2.0).
pub(crate) fn label_span(lo: f64, hi: f64, n: usize) -> f64 {
    let range: RangedCoordf64 = (lo..hi).into();
    match range.key_points(n)[..] {
        [a, b, ..] => 10.0 * (b - a),
        _ => hi - lo,
    }
}

pub(crate) fn dashed_path(
    pts: &[(f64, f64)],
    style: ShapeStyle,
) -> DashedLineSeries<std::vec::IntoIter<(f64, f64)>, i32> {
    DashedLineSeries::new(pts.to_vec(), 6, 4, style)
}

/// Draw an x–y plot on an area.
fn draw_xy(area: &Area<'_>, p: &XyPlot) -> Result<()> {
    let what = if p.title.is_empty() { "plot" } else { &p.title };
    let e = |err| plot_err(what, err);
    let xs = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.0))
        .chain(p.markers.iter().flat_map(|m| m.points.iter().map(|q| q.0)))
        .chain(p.missing.iter().flat_map(|m| m.xs.iter().copied()));
    let (x0, x1) = match &p.x_categories {
        Some(c) => (-0.5, c.len().max(1) as f64 - 0.5),
        None => range_of(&p.x, xs),
    };
    let (y0, y1) = range_of(&p.y, p.y_values());
    let y1 = y1 + p.headroom.max(0.0) * (y1 - y0);
    let mut b = ChartBuilder::on(area);
    b.margin(8).x_label_area_size(40).y_label_area_size(70);
    if !p.title.is_empty() {
        b.caption(&p.title, (FONT, 15));
    }
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
    let (width, _) = area.dim_in_pixel();
    draw_mesh(&mut chart, p, width, (x0, x1), (y0, y1), what)?;

    // Plot-space points under the legend's candidate corners.
    let mut drawn: Vec<(f64, f64)> = Vec::new();
    let mut legend = draw_hlines(&mut chart, p, (x0, x1), what)?;
    legend |= draw_lines_and_markers(&mut chart, p, &mut drawn, what)?;
    // Missing values sit just under the top edge.
    let y_top = y1 - 0.02 * (y1 - y0);
    legend |= draw_missing(&mut chart, p, y_top, &mut drawn, what)?;
    if legend {
        draw_legend(&mut chart, &drawn)?;
    }
    Ok(())
}

/// The axes, their labels (about one per 95 px of `width` on x) and the grid.
fn draw_mesh<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    p: &XyPlot,
    width: u32,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    what: &str,
) -> Result<()> {
    let e = |err| plot_err(what, err);
    let tick = |axis: &Axis, v: f64, span: f64| {
        if axis.log {
            log_tick_label(v)
        } else {
            tick_label(v, span)
        }
    };
    let n_x = (width as usize / 95).clamp(4, 10);
    let (x_span, y_span) = (label_span(x0, x1, n_x), label_span(y0, y1, 6));
    let xf = |v: &f64| tick(&p.x, *v, x_span);
    let yf = |v: &f64| tick(&p.y, *v, y_span);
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
                .x_label_style((FONT, if c.len() > 8 { 10 } else { 12 }))
                .disable_x_mesh();
        }
        None => {
            mesh.x_labels(n_x).x_label_formatter(&xf);
        }
    }
    mesh.draw().map_err(e)?;

    Ok(())
}

/// The horizontal lines across the plot (`x0..x1`); whether one has a legend entry.
fn draw_hlines<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    p: &XyPlot,
    (x0, x1): (f64, f64),
    what: &str,
) -> Result<bool> {
    let e = |err| plot_err(what, err);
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
    Ok(legend)
}

/// The lines, segment by segment (a one-point segment as a dot), then the markers with
/// their error bars, their points added to `drawn`; whether one has a legend entry.
fn draw_lines_and_markers<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    p: &XyPlot,
    drawn: &mut Vec<(f64, f64)>,
    what: &str,
) -> Result<bool> {
    let e = |err| plot_err(what, err);
    let mut legend = false;
    for l in &p.lines {
        let style = rgb(l.colour).stroke_width(l.width.max(1));
        let mut first = true;
        for seg in segments(&p.x, &p.y, &l.points) {
            drawn.extend_from_slice(&seg);
            let s = if l.dashed {
                chart.draw_series(dashed_path(&seg, style)).map_err(e)?
            } else {
                chart
                    .draw_series(LineSeries::new(seg.clone(), style))
                    .map_err(e)?
            };
            if first && !l.label.is_empty() {
                legend = true;
                let (c, w) = (rgb(l.colour), l.width.max(1));
                s.label(l.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(w))
                });
            }
            first = false;
            if seg.len() == 1 {
                let dot = if l.dashed {
                    rgb(l.colour).stroke_width(1)
                } else {
                    rgb(l.colour).filled()
                };
                chart
                    .draw_series(seg.iter().map(|q| Circle::new(*q, 3, dot)))
                    .map_err(e)?;
            }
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
        drawn.extend(pts.iter().map(|(x, s)| (*x, s.mid)));
        chart
            .draw_series(
                pts.iter()
                    .filter(|(_, s)| s.hi > s.lo)
                    .map(|(x, s)| ErrorBar::new_vertical(*x, s.lo, s.mid, s.hi, c.filled(), 6)),
            )
            .map_err(e)?;
        let dot = c.mix(m.opacity.clamp(0.0, 1.0)).filled();
        let r = m.radius.max(1);
        let s = chart
            .draw_series(pts.iter().map(|(x, s)| Circle::new((*x, s.mid), r, dot)))
            .map_err(e)?;
        if !m.label.is_empty() {
            legend = true;
            s.label(m.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 9, y), r, dot));
        }
    }
    Ok(legend)
}

/// The missing values as triangles at `y_top`, added to `drawn`; whether they have a legend
/// entry.
fn draw_missing<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    p: &XyPlot,
    y_top: f64,
    drawn: &mut Vec<(f64, f64)>,
    what: &str,
) -> Result<bool> {
    let e = |err| plot_err(what, err);
    let mut legend = false;
    for m in &p.missing {
        let c = rgb(m.colour);
        let pts: Vec<(f64, f64)> =
            m.xs.iter()
                .filter_map(|x| ty(&p.x, *x))
                .map(|x| (x, y_top))
                .collect();
        drawn.extend_from_slice(&pts);
        chart
            .draw_series(
                pts.iter()
                    .map(|q| TriangleMarker::new(*q, 6, c.stroke_width(2))),
            )
            .map_err(e)?;
    }
    if p.has_missing() && !p.missing_label.is_empty() {
        legend = true;
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(e)?
            .label(p.missing_label.as_str())
            .legend(|(x, y)| TriangleMarker::new((x + 9, y), 5, BLACK.stroke_width(2)));
    }
    Ok(legend)
}

/// Render an x–y plot as an `<svg>` element of its size.
pub fn xy_plot(p: &XyPlot) -> Result<String> {
    render(&p.title, p.size, |root| draw_xy(root, p))
}

/// Several x–y plots as panels of one `<svg>` of `size`: `columns` per row, in order, under
/// `title` (empty: none; each panel keeps its own caption), and a `footer` line in orange
/// under all of them (e.g. how many points are not drawn).
pub fn panels(
    title: &str,
    size: (u32, u32),
    columns: usize,
    plots: &[XyPlot],
    footer: Option<&str>,
) -> Result<String> {
    if plots.is_empty() {
        return Err(PlotError::Invalid {
            field: format!("{title}: panels"),
            reason: "no panel to draw".into(),
        });
    }
    let what = if title.is_empty() { "panels" } else { title };
    let e = |err| plot_err(what, err);
    render(what, size, |root| {
        let area = match footer {
            Some(text) => {
                let (plots, foot) = root.split_vertically(size.1.saturating_sub(22));
                foot.draw(&Text::new(
                    text.to_string(),
                    (12, 4),
                    (FONT, 12).into_font().color(&RGBColor(160, 60, 0)),
                ))
                .map_err(e)?;
                plots
            }
            None => root.clone(),
        };
        let area = if title.is_empty() {
            area
        } else {
            area.titled(title, (FONT, 20)).map_err(e)?
        };
        let columns = columns.clamp(1, plots.len());
        let cells = area.split_evenly((plots.len().div_ceil(columns), columns));
        for (cell, p) in cells.iter().zip(plots) {
            draw_xy(cell, p)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_median_min_max_of_finite_values() {
        let s = Spread::of(&[3.0, f64::NAN, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((s.lo, s.mid, s.hi), (1.0, 2.5, 10.0));
        assert!(Spread::of(&[f64::NAN]).is_none());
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
}
