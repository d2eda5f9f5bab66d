//! Plots of a sweep table (SVG, `plotters`): curves against one column, one line per value of
//! a series column, and heat maps over two numeric columns.
//!
//! Rows whose `status` is not `ok` are left out. Several rows at one (series, x) — seeds —
//! are drawn as dots and joined by their mean. A missing y (an empty cell: e.g. no flutter
//! found) is a hollow triangle at the top of its panel; a missing heat-map cell is grey.

use std::path::Path;

use anyhow::{Result, anyhow, bail};
use plotters::prelude::*;
use serde::Deserialize;

use super::Table;

/// A plot of a sweep table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum PlotSpec {
    /// One panel per `y` column against `x`, one line per value of `series`.
    Curves {
        /// x column (numeric, or categorical: then its values in order of appearance).
        x: String,
        /// y columns, one panel each.
        y: Vec<String>,
        /// Column whose values make separate lines.
        #[serde(default)]
        series: Option<String>,
        /// Logarithmic y axes; a panel whose values span less than 1.5 decades (or reach 0)
        /// is drawn linear, since a log axis is labelled only at its decades.
        #[serde(default)]
        log_y: bool,
        /// Title (default: the sweep's name).
        #[serde(default)]
        title: Option<String>,
        /// Output file name (default: `<sweep name>.svg`, or `_<k>` added for plot k > 0).
        #[serde(default)]
        file: Option<String>,
    },
    /// `z` coloured over the (`x`, `y`) grid.
    HeatMap {
        /// x column (numeric).
        x: String,
        /// y column (numeric).
        y: String,
        /// Colour column (numeric; empty cells grey).
        z: String,
        /// Title (default: the sweep's name).
        #[serde(default)]
        title: Option<String>,
        /// Output file name.
        #[serde(default)]
        file: Option<String>,
    },
}

impl PlotSpec {
    /// Its file name, `default` when the spec names none.
    pub fn file_name(&self, default: &str) -> String {
        match self {
            PlotSpec::Curves { file, .. } | PlotSpec::HeatMap { file, .. } => {
                file.clone().unwrap_or_else(|| default.to_string())
            }
        }
    }
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// The default plots of a sweep: a heat map of the first numeric output over two numeric
/// axes; otherwise curves of it against the first axis (the second, if any, as series).
pub fn default_plots(table: &Table, axes: &[String], outputs: &[String]) -> Vec<PlotSpec> {
    let numeric = |c: &str| {
        table.column(c).is_some_and(|i| {
            table
                .rows
                .iter()
                .any(|r| !r[i].is_empty() && r[i].parse::<f64>().is_ok())
                && table
                    .rows
                    .iter()
                    .all(|r| r[i].is_empty() || r[i].parse::<f64>().is_ok())
        })
    };
    let Some(z) = outputs.iter().find(|c| numeric(c)) else {
        return Vec::new();
    };
    match axes {
        [x, y] if numeric(x) && numeric(y) => vec![PlotSpec::HeatMap {
            x: x.clone(),
            y: y.clone(),
            z: z.clone(),
            title: None,
            file: None,
        }],
        [] => Vec::new(),
        [x, rest @ ..] => vec![PlotSpec::Curves {
            x: x.clone(),
            y: vec![z.clone()],
            series: rest.first().cloned(),
            log_y: false,
            title: None,
            file: None,
        }],
    }
}

/// A column's name as an axis or panel title: the quantity and its unit in brackets
/// (`c_f_j` → `C_f (J)`, `flutter_speed_mps` → `flutter speed (m/s)`, `zeta_h` → `ζ heave`,
/// no unit for a ratio). Axis columns named in the sweep file keep their name, with a unit
/// read from its suffix.
pub fn column_label(name: &str) -> String {
    let known = match name {
        "c_f_j" => Some("C_f (J)"),
        "c_h_j" => Some("C_h (J)"),
        "c_alpha_j" => Some("C_α (J)"),
        "c_beta_j" => Some("C_β (J)"),
        "b_x_per_j" => Some("B_X (1/J)"),
        "p1_j" => Some("P1 (J)"),
        "p2_j2" => Some("P2 (J²)"),
        "peak_h_mm" => Some("peak heave (mm)"),
        "peak_alpha_deg" => Some("peak pitch (deg)"),
        "peak_beta_deg" => Some("peak roll (deg)"),
        "peak_laser_mm" => Some("peak laser (mm)"),
        "peak_flap_deg" => Some("peak flap angle (deg)"),
        "f_h_hz" => Some("heave frequency (Hz)"),
        "f_alpha_hz" => Some("pitch frequency (Hz)"),
        "f_beta_hz" => Some("roll frequency (Hz)"),
        "zeta_h" => Some("ζ heave"),
        "zeta_alpha" => Some("ζ pitch"),
        "zeta_beta" => Some("ζ roll"),
        "flutter_speed_mps" => Some("flutter speed (m/s)"),
        "flutter_frequency_rad_s" => Some("flutter frequency (rad/s)"),
        "divergence_speed_mps" => Some("divergence speed (m/s)"),
        "critical_speed_mps" => Some("critical speed (m/s)"),
        "phase_leading_deg" => Some("leading-flap phase at the flutter frequency (deg)"),
        "phase_trailing_deg" => Some("trailing-flap phase at the flutter frequency (deg)"),
        "safety_trip_s" => Some("safety trip (s)"),
        "control_trigger_s" => Some("control trigger (s)"),
        _ => None,
    };
    if let Some(k) = known {
        return k.to_string();
    }
    for (suffix, unit) in [
        ("_mps", "m/s"),
        ("_rad_per_m", "rad/m"),
        ("_rad_per_rad", "rad/rad"),
        ("_rad_s", "rad/s"),
        ("_deg", "deg"),
        ("_mm", "mm"),
        ("_hz", "Hz"),
        ("_s", "s"),
        ("_m", "m"),
    ] {
        if let Some(stem) = name.strip_suffix(suffix).filter(|s| !s.is_empty()) {
            return format!("{} ({unit})", stem.replace('_', " "));
        }
    }
    name.replace('_', " ")
}

/// A linear axis' tick label for an axis spanning `span`: enough decimals to tell ticks
/// apart, or an exponent for spans under 10⁻³ and values from 10⁵ (plotters' default
/// printed the ticks of a 5e-6…2e-5 axis as `0.00001` and `0.0`).
fn tick_label(v: f64, span: f64) -> String {
    if span > 0.0 && (span < 1e-3 || v.abs() >= 1e5) {
        return format!("{v:.2e}");
    }
    let decimals = if span > 0.0 {
        (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    format!("{v:.decimals$}")
}

/// The smallest max/min ratio drawn on a log axis (1.5 decades: at least one labelled
/// decade inside the padded range).
const LOG_MIN_SPAN: f64 = 30.0;

/// A phase column (`phase_*_deg`): drawn wrapped into [0°, 360°), so one point unwrapped to
/// 550° does not stretch the axis.
fn is_phase(name: &str) -> bool {
    name.starts_with("phase_") && name.ends_with("_deg")
}

fn col(table: &Table, name: &str) -> Result<usize> {
    table.column(name).ok_or_else(|| {
        anyhow!(
            "plot: the table has no column `{name}` (it has: {})",
            table.header.join(", ")
        )
    })
}

fn ok_rows(table: &Table) -> Vec<&Vec<String>> {
    let st = table.column("status");
    table
        .rows
        .iter()
        .filter(|r| st.is_none_or(|i| r[i] == "ok"))
        .collect()
}

fn num(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// First-appearance order of the distinct values.
fn distinct<'a>(it: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for s in it {
        if !v.iter().any(|x| x == s) {
            v.push(s.to_string());
        }
    }
    v
}

fn pad(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        let d = 0.5 * hi.abs().max(1e-9);
        return (lo - d, hi + d);
    }
    let d = 0.05 * (hi - lo);
    (lo - d, hi + d)
}

/// Draw `spec` of `table` into an SVG file.
pub fn draw(table: &Table, spec: &PlotSpec, default_title: &str, path: &Path) -> Result<()> {
    let mut svg = String::new();
    match spec {
        PlotSpec::Curves {
            x,
            y,
            series,
            log_y,
            title,
            ..
        } => curves(
            table,
            x,
            y,
            series.as_deref(),
            *log_y,
            title.as_deref().unwrap_or(default_title),
            &mut svg,
        )?,
        PlotSpec::HeatMap { x, y, z, title, .. } => heat_map(
            table,
            x,
            y,
            z,
            title.as_deref().unwrap_or(default_title),
            &mut svg,
        )?,
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    std::fs::write(path, svg).map_err(|e| anyhow!("writing {}: {e}", path.display()))
}

fn e<E: std::fmt::Debug>(err: E) -> anyhow::Error {
    anyhow!("plot: {err:?}")
}

/// One line: (x, ys at that x).
type Line = Vec<(f64, Vec<f64>, bool)>;

fn curves(
    table: &Table,
    x: &str,
    ys: &[String],
    series: Option<&str>,
    log_y: bool,
    title: &str,
    out: &mut String,
) -> Result<()> {
    if ys.is_empty() {
        bail!("plot: curves need at least one y column");
    }
    let xi = col(table, x)?;
    let si = series.map(|s| col(table, s)).transpose()?;
    let rows = ok_rows(table);
    // Rows without an x (an output column left empty) cannot be placed.
    let rows: Vec<_> = rows.into_iter().filter(|r| !r[xi].is_empty()).collect();
    let categorical = rows.iter().any(|r| num(&r[xi]).is_none());
    let cats = distinct(rows.iter().map(|r| r[xi].as_str()));
    let wrap_x = is_phase(x);
    let xv = |r: &Vec<String>| -> f64 {
        if categorical {
            cats.iter().position(|c| *c == r[xi]).unwrap_or(0) as f64
        } else {
            let v = num(&r[xi]).unwrap_or(f64::NAN);
            if wrap_x { v.rem_euclid(360.0) } else { v }
        }
    };
    let names = si.map_or(vec![String::new()], |i| {
        distinct(rows.iter().map(|r| r[i].as_str()))
    });
    let n = ys.len();
    let (h, w) = if n == 1 {
        (520, 820)
    } else {
        (380 * n.div_ceil(2) as u32 + 40, 1100)
    };
    let area = SVGBackend::with_string(out, (w, h)).into_drawing_area();
    area.fill(&WHITE).map_err(e)?;
    // Points whose delay phase did not converge are data: say how many are not drawn, in a
    // footer of its own (under the panels' axis titles).
    let not_converged = table.column("status").map_or(0, |st| {
        table
            .rows
            .iter()
            .filter(|r| r[st].starts_with(super::NOT_CONVERGED))
            .count()
    });
    let area = if not_converged > 0 {
        let (plots, footer) = area.split_vertically(h - 22);
        footer
            .draw(&Text::new(
                format!(
                    "{not_converged} of {} points did not converge (status `{}` in the table): not drawn",
                    table.rows.len(),
                    super::NOT_CONVERGED
                ),
                (12, 4),
                ("sans-serif", 12).into_font().color(&RGBColor(160, 60, 0)),
            ))
            .map_err(e)?;
        plots
    } else {
        area
    };
    let root = area.titled(title, ("sans-serif", 20)).map_err(e)?;
    let panels = if n == 1 {
        vec![root]
    } else {
        root.split_evenly((n.div_ceil(2), 2))
    };
    for (p, yname) in panels.iter().zip(ys) {
        let yi = col(table, yname)?;
        // Per series: x -> values.
        let mut lines: Vec<(String, Line)> = Vec::new();
        for name in &names {
            let mut line: Line = Vec::new();
            for r in rows.iter().filter(|r| si.is_none_or(|i| r[i] == *name)) {
                let xx = xv(r);
                let yy = num(&r[yi]).filter(|v| !log_y || *v > 0.0);
                match line.iter_mut().find(|(a, _, _)| *a == xx) {
                    Some(entry) => {
                        if let Some(v) = yy {
                            entry.1.push(v);
                        } else {
                            entry.2 = true;
                        }
                    }
                    None => line.push((xx, yy.into_iter().collect(), yy.is_none())),
                }
            }
            if !categorical {
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            lines.push((name.clone(), line));
        }
        let all_x: Vec<f64> = lines
            .iter()
            .flat_map(|(_, l)| l.iter().map(|(x, _, _)| *x))
            .filter(|v| v.is_finite())
            .collect();
        let all_y: Vec<f64> = lines
            .iter()
            .flat_map(|(_, l)| l.iter().flat_map(|(_, v, _)| v.iter().copied()))
            .collect();
        let (x0, x1) = if categorical {
            (-0.5, cats.len() as f64 - 0.5)
        } else {
            pad(
                all_x.iter().copied().fold(f64::INFINITY, f64::min),
                all_x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let ymin = all_y.iter().copied().fold(f64::INFINITY, f64::min);
        let ymax = all_y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut cb = ChartBuilder::on(p);
        cb.margin(12)
            .x_label_area_size(if categorical { 60 } else { 40 })
            .y_label_area_size(70);
        let x_fmt = |v: &f64| {
            if categorical {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < cats.len() {
                    cats[i as usize].clone()
                } else {
                    String::new()
                }
            } else {
                tick_label(*v, x1 - x0)
            }
        };
        let n_xlabels = if categorical { cats.len() + 1 } else { 10 };
        let x_font = if categorical && cats.len() > 8 {
            10
        } else {
            12
        };
        let has_missing = lines.iter().any(|(_, l)| l.iter().any(|(_, _, m)| *m));
        // A log axis is labelled at its decades: over less than [`LOG_MIN_SPAN`] it would
        // carry no label at all, so such a panel is drawn linear.
        let log_y = log_y && ymin > 0.0 && ymax / ymin >= LOG_MIN_SPAN;
        let x_light = if categorical { 0 } else { 10 };
        // Room above the data for the legend (a fraction of the y span).
        let legend = si.is_some() || has_missing;
        let headroom = if legend { 0.3 } else { 0.0 };
        if log_y {
            let (lo, hi) = if ymin.is_finite() {
                (ymin / 1.5, ymax * 1.5)
            } else {
                (1e-3, 1.0)
            };
            let hi = hi * (hi / lo).powf(headroom);
            let mut chart = cb
                .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc(column_label(x))
                .y_desc(column_label(yname))
                .x_labels(n_xlabels)
                .x_max_light_lines(x_light)
                .y_labels(12)
                .x_label_style(("sans-serif", x_font))
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&|v| format!("{v:.1e}"))
                .draw()
                .map_err(e)?;
            draw_lines(&mut chart, &lines, hi, si.is_some(), has_missing)?;
        } else {
            let (lo, hi) = pad(ymin, ymax);
            let hi = hi + headroom * (hi - lo);
            let mut chart = cb.build_cartesian_2d(x0..x1, lo..hi).map_err(e)?;
            let y_fmt = |v: &f64| tick_label(*v, hi - lo);
            chart
                .configure_mesh()
                .x_desc(column_label(x))
                .y_desc(column_label(yname))
                .x_labels(n_xlabels)
                .x_max_light_lines(x_light)
                .x_label_style(("sans-serif", x_font))
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .draw()
                .map_err(e)?;
            draw_lines(&mut chart, &lines, hi, si.is_some(), has_missing)?;
        }
    }
    Ok(())
}

fn draw_lines<'a, DB: DrawingBackend + 'a, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
    lines: &[(String, Line)],
    y_top: f64,
    legend: bool,
    has_missing: bool,
) -> Result<()>
where
    Y: Ranged<ValueType = f64>,
{
    for (k, (name, line)) in lines.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        // Mean line, broken where a value is missing.
        let mut segs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (x, v, _) in line {
            if v.is_empty() {
                segs.push(Vec::new());
            } else {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                segs.last_mut().expect("one segment").push((*x, m));
            }
        }
        let mut first = true;
        for s in segs.into_iter().filter(|s| !s.is_empty()) {
            let series = chart
                .draw_series(LineSeries::new(s.clone(), c.stroke_width(2)))
                .map_err(e)?;
            if first && legend {
                series
                    .label(name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            }
            first = false;
            if s.len() == 1 {
                chart
                    .draw_series(s.iter().map(|p| Circle::new(*p, 3, c.filled())))
                    .map_err(e)?;
            }
        }
        // Every value (several per x: seeds).
        chart
            .draw_series(
                line.iter()
                    .filter(|(_, v, _)| v.len() > 1)
                    .flat_map(|(x, v, _)| {
                        v.iter()
                            .map(move |y| Circle::new((*x, *y), 2, c.mix(0.6).filled()))
                    }),
            )
            .map_err(e)?;
        // Missing values at the top.
        chart
            .draw_series(
                line.iter()
                    .filter(|(_, _, m)| *m)
                    .map(|(x, _, _)| TriangleMarker::new((*x, y_top), 6, c.stroke_width(2))),
            )
            .map_err(e)?;
    }
    if legend || has_missing {
        if has_missing {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(e)?
                .label("triangle at top: none found (empty cell)")
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 5, BLACK.stroke_width(2)));
        }
        // The legend goes to the corner with the fewest data points under it.
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let pixels: Vec<(i32, i32)> = lines
            .iter()
            .flat_map(|(_, l)| {
                l.iter().flat_map(|(x, v, missing)| {
                    v.iter()
                        .map(move |y| (*x, *y))
                        .chain(missing.then_some((*x, y_top)))
                })
            })
            .map(|p| chart.backend_coord(&p))
            .collect();
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(quietest_corner(&pixels, xr, yr))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// The corner of the plotting area (pixel ranges `xr`, `yr`) whose box of 40 % × 30 % holds
/// the fewest of `pixels`; the upper right on a tie.
fn quietest_corner(
    pixels: &[(i32, i32)],
    xr: std::ops::Range<i32>,
    yr: std::ops::Range<i32>,
) -> SeriesLabelPosition {
    let (w, h) = (xr.end - xr.start, yr.end - yr.start);
    let (bw, bh) = (w * 2 / 5, h * 3 / 10);
    let count = |left: bool, top: bool| {
        let x0 = if left { xr.start } else { xr.end - bw };
        let y0 = if top { yr.start } else { yr.end - bh };
        pixels
            .iter()
            .filter(|(x, y)| (x0..x0 + bw).contains(x) && (y0..y0 + bh).contains(y))
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, count(false, true)),
        (SeriesLabelPosition::UpperLeft, count(true, true)),
        (SeriesLabelPosition::LowerRight, count(false, false)),
        (SeriesLabelPosition::LowerLeft, count(true, false)),
    ]
    .into_iter()
    .min_by_key(|(_, n)| *n)
    .map_or(SeriesLabelPosition::UpperRight, |(p, _)| p)
}

/// A perceptually ordered colour scale (viridis, 5 stops), `t` in 0..1.
fn colour(t: f64) -> RGBColor {
    const S: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (S.len() - 1) as f64;
    let i = (t.floor() as usize).min(S.len() - 2);
    let f = t - i as f64;
    let l = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(
        l(S[i].0, S[i + 1].0),
        l(S[i].1, S[i + 1].1),
        l(S[i].2, S[i + 1].2),
    )
}

/// Cell edges of sorted grid values: midpoints, the ends mirrored.
fn edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let mut e = vec![v[0] - 0.5 * (v[1] - v[0])];
    for w in v.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    let n = v.len();
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

fn heat_map(table: &Table, x: &str, y: &str, z: &str, title: &str, out: &mut String) -> Result<()> {
    let (xi, yi, zi) = (col(table, x)?, col(table, y)?, col(table, z)?);
    // All rows place their cell; a failed one (status not `ok`) is drawn white.
    let st = table.column("status");
    let rows: Vec<&Vec<String>> = table.rows.iter().collect();
    let sorted = |i: usize| -> Result<Vec<f64>> {
        let mut v = Vec::new();
        for r in &rows {
            let a = num(&r[i]).ok_or_else(|| {
                anyhow!(
                    "plot: heat map: `{}` in column `{}` is not a number",
                    r[i],
                    table.header[i]
                )
            })?;
            if !v.contains(&a) {
                v.push(a);
            }
        }
        v.sort_by(f64::total_cmp);
        Ok(v)
    };
    let (xs, ys) = (sorted(xi)?, sorted(yi)?);
    if xs.is_empty() || ys.is_empty() {
        bail!("plot: heat map: no rows");
    }
    // Mean of z per cell (over seeds); None: no number.
    let mut sum = vec![vec![(0.0, 0usize); xs.len()]; ys.len()];
    let mut failed = vec![vec![false; xs.len()]; ys.len()];
    for r in &rows {
        let (Some(a), Some(b)) = (num(&r[xi]), num(&r[yi])) else {
            continue;
        };
        let ix = xs.iter().position(|v| *v == a).expect("a grid value");
        let iy = ys.iter().position(|v| *v == b).expect("a grid value");
        if st.is_some_and(|i| r[i] != "ok") {
            failed[iy][ix] = true;
        } else if let Some(v) = num(&r[zi]) {
            sum[iy][ix].0 += v;
            sum[iy][ix].1 += 1;
        }
    }
    let cell = |iy: usize, ix: usize| {
        let (s, n) = sum[iy][ix];
        (n > 0).then(|| s / n as f64)
    };
    let vals: Vec<f64> = (0..ys.len())
        .flat_map(|iy| (0..xs.len()).filter_map(move |ix| cell(iy, ix)))
        .collect();
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() {
        (lo, hi.max(lo + 1e-12))
    } else {
        (0.0, 1.0)
    };
    let (ex, ey) = (edges(&xs), edges(&ys));
    let root = SVGBackend::with_string(out, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
    let (left, right) = root.split_horizontally(760);
    let mut chart = ChartBuilder::on(&left)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(ex[0]..ex[xs.len()], ey[0]..ey[ys.len()])
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(column_label(x))
        .y_desc(column_label(y))
        .draw()
        .map_err(e)?;
    let grey = RGBColor(200, 200, 200);
    chart
        .draw_series(
            (0..ys.len())
                .flat_map(|iy| (0..xs.len()).map(move |ix| (iy, ix)))
                .map(|(iy, ix)| {
                    let c = match cell(iy, ix) {
                        Some(v) => colour((v - lo) / (hi - lo)),
                        None if failed[iy][ix] => WHITE,
                        None => grey,
                    };
                    Rectangle::new([(ex[ix], ey[iy]), (ex[ix + 1], ey[iy + 1])], c.filled())
                }),
        )
        .map_err(e)?;
    if xs.len() * ys.len() <= 160 {
        chart
            .draw_series(
                (0..ys.len())
                    .flat_map(|iy| (0..xs.len()).map(move |ix| (iy, ix)))
                    .filter_map(|(iy, ix)| {
                        cell(iy, ix).map(|v| {
                            let t = (v - lo) / (hi - lo);
                            let c = if t > 0.6 { BLACK } else { WHITE };
                            Text::new(
                                format!("{v:.3}"),
                                (xs[ix], ys[iy]),
                                ("sans-serif", 10).into_font().color(&c).pos(
                                    plotters::style::text_anchor::Pos::new(
                                        plotters::style::text_anchor::HPos::Center,
                                        plotters::style::text_anchor::VPos::Center,
                                    ),
                                ),
                            )
                        })
                    }),
            )
            .map_err(e)?;
    }
    // Colour bar.
    let mut bar = ChartBuilder::on(&right)
        .margin_top(12)
        .margin_bottom(52)
        .margin_right(20)
        .y_label_area_size(56)
        .caption(column_label(z), ("sans-serif", 12))
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .draw()
        .map_err(e)?;
    let steps = 100;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + (hi - lo) * k as f64 / steps as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            colour(k as f64 / (steps - 1) as f64).filled(),
        )
    }))
    .map_err(e)?;
    let any_failed = failed.iter().flatten().any(|f| *f);
    if vals.len() < xs.len() * ys.len() {
        let mut note = vec!["grey: none found"];
        if any_failed {
            note.push("white: failed (status)");
        }
        for (k, n) in note.iter().enumerate() {
            right
                .draw(&Text::new(
                    *n,
                    (2, 560 - 62 + 14 * k as i32),
                    ("sans-serif", 11).into_font(),
                ))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod label_tests {
    use super::*;

    /// Issue 22: raw column names (`c_f_j`) were the panel titles; ratios got a stray unit.
    #[test]
    fn columns_are_titled_with_their_quantity_and_unit() {
        assert_eq!(column_label("c_f_j"), "C_f (J)");
        assert_eq!(column_label("p2_j2"), "P2 (J²)");
        assert_eq!(column_label("zeta_alpha"), "ζ pitch");
        assert_eq!(column_label("flutter_speed_mps"), "flutter speed (m/s)");
        assert_eq!(column_label("delay_s"), "delay (s)");
        assert_eq!(column_label("gain_rad_per_m"), "gain (rad/m)");
        assert_eq!(column_label("gain_rad_per_rad"), "gain (rad/rad)");
        assert_eq!(column_label("wind_mps"), "wind (m/s)");
        assert_eq!(column_label("model"), "model");
        assert!(is_phase("phase_trailing_deg") && !is_phase("delay_s"));
        assert_eq!(550.0f64.rem_euclid(360.0), 190.0);
    }

    /// Issue 22: a log axis over less than a decade (B_X 40…60 in Fig 14.6) had no label at
    /// all; it is drawn linear, with labels, while a panel spanning decades stays log.
    #[test]
    fn a_log_axis_over_less_than_a_decade_is_drawn_linear_and_labelled() {
        let table = Table {
            header: ["gain", "b_x_per_j", "c_f_j", "status"]
                .map(String::from)
                .to_vec(),
            rows: (0..5)
                .map(|i| {
                    let i = f64::from(i);
                    vec![
                        format!("{i}"),
                        format!("{}", 40.0 + 5.0 * i),
                        format!("{}", 1e-7 * 10f64.powf(i)),
                        "ok".into(),
                    ]
                })
                .collect(),
        };
        let spec = PlotSpec::Curves {
            x: "gain".into(),
            y: vec!["b_x_per_j".into(), "c_f_j".into()],
            series: None,
            log_y: true,
            title: None,
            file: None,
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.svg");
        draw(&table, &spec, "t", &path).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        // Linear labels on the narrow panel, decade labels on the wide one (plotters writes
        // each text on its own line).
        let has = |label: &str| svg.lines().any(|l| l.trim() == label);
        assert!(has("50") && has("44"), "no linear labels: {svg}");
        assert!(has("1.0e-5"), "no decade label on the log panel");
    }

    /// Issue 22: legends sat on the data.
    #[test]
    fn the_legend_goes_to_the_corner_without_data() {
        let busy_top: Vec<(i32, i32)> = (0..100).map(|i| (i * 10, 5)).collect();
        assert!(matches!(
            quietest_corner(&busy_top, 0..1000, 0..500),
            SeriesLabelPosition::LowerRight
        ));
        let mut busy = busy_top;
        busy.extend((0..60).map(|i| (600 + i * 5, 480)));
        assert!(matches!(
            quietest_corner(&busy, 0..1000, 0..500),
            SeriesLabelPosition::LowerLeft
        ));
        assert!(matches!(
            quietest_corner(&[], 0..1000, 0..500),
            SeriesLabelPosition::UpperRight
        ));
    }

    #[test]
    fn linear_tick_labels_tell_their_ticks_apart() {
        assert_eq!(tick_label(5e-6, 2e-5), "5.00e-6");
        assert_eq!(tick_label(0.0215, 0.009), "0.0215");
        assert_eq!(tick_label(0.02, 0.009), "0.0200");
        assert_eq!(tick_label(65.0, 40.0), "65");
        assert_eq!(tick_label(2.5, 4.0), "2.5");
        assert_eq!(tick_label(2.0e5, 1e5), "2.00e5");
    }
}
