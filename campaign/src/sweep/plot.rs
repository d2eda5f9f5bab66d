//! Plots of a sweep table (SVG, [`crate::plot`]): curves against one column, one line per value of
//! a series column, and heat maps over two numeric columns.
//!
//! Rows whose `status` is not `ok` are left out. Several rows at one (series, x) — seeds —
//! are drawn as dots and joined by their mean. A missing y (an empty cell: e.g. no flutter
//! found) is a hollow triangle at the top of its panel; a missing heat-map cell is grey.

use std::path::Path;

use serde::Deserialize;

use super::Table;
use crate::plot::{
    Axis, Cell, ColourBar, Fill, HeatMap, Line, Markers, Missing, Spread, VIRIDIS, XyPlot, fmt_num,
    heat_map as draw_heat_map, palette, panels,
};
use crate::{Result, bail, invalid, io_error};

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
        invalid!(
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

/// Draw `spec` of `table` into an SVG file.
pub fn draw(table: &Table, spec: &PlotSpec, default_title: &str, path: &Path) -> Result<()> {
    let svg = match spec {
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
        )?,
        PlotSpec::HeatMap { x, y, z, title, .. } => {
            heat_map(table, x, y, z, title.as_deref().unwrap_or(default_title))?
        }
    };
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(io_error("creating", d))?;
    }
    std::fs::write(path, svg).map_err(io_error("writing", path))
}

/// One line: (x, ys at that x, some row at x has no y).
type Points = Vec<(f64, Vec<f64>, bool)>;

fn curves(
    table: &Table,
    x: &str,
    ys: &[String],
    series: Option<&str>,
    log_y: bool,
    title: &str,
) -> Result<String> {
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
    let mut plots = Vec::new();
    for yname in ys {
        let yi = col(table, yname)?;
        let mut p = XyPlot::new(
            "",
            (0, 0),
            Axis::linear(column_label(x)),
            Axis::linear(column_label(yname)),
        );
        if categorical {
            p.x_categories = Some(cats.clone());
        }
        p.missing_label = "triangle at top: none found (empty cell)".into();
        for (k, name) in names.iter().enumerate() {
            let members = rows
                .iter()
                .copied()
                .filter(|r| si.is_none_or(|i| r[i] == *name));
            let line = series_points(members, &xv, yi, log_y, !categorical);
            let label = if si.is_some() {
                name.clone()
            } else {
                String::new()
            };
            add_series(&mut p, label, &line, palette(k));
        }
        // A log axis is labelled at its decades: over less than [`LOG_MIN_SPAN`] it would
        // carry hardly a label, so such a panel is drawn linear.
        let (lo, hi) = p
            .y_values()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        p.y.log = log_y && lo > 0.0 && hi / lo >= LOG_MIN_SPAN;
        // Room above the data for the legend.
        if si.is_some() || p.missing.iter().any(|m| !m.xs.is_empty()) {
            p.headroom = 0.3;
        }
        plots.push(p);
    }
    let footer = not_converged_footer(table);
    let n = ys.len();
    let (size, columns) = if n == 1 {
        ((820, 520), 1)
    } else {
        ((1100, 380 * n.div_ceil(2) as u32 + 40), 2)
    };
    Ok(panels(title, size, columns, &plots, footer.as_deref())?)
}

/// Adds one series to `p`: the mean line (broken where a value is missing), every value
/// where there are several (seeds) as markers, and the x of the missing values.
fn add_series(p: &mut XyPlot, label: String, line: &Points, colour: crate::plot::Colour) {
    // The mean, broken where a value is missing.
    p.lines.push(Line {
        label,
        points: line
            .iter()
            .map(|(x, v, _)| {
                let mean = if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                };
                (*x, mean)
            })
            .collect(),
        colour,
        width: 2,
        dashed: false,
    });
    // Every value where there are several (seeds).
    p.markers.push(Markers {
        radius: 2,
        opacity: 0.6,
        ..Markers::new(
            "",
            line.iter()
                .filter(|(_, v, _)| v.len() > 1)
                .flat_map(|(x, v, _)| v.iter().map(|y| (*x, Spread::point(*y))))
                .collect(),
            colour,
        )
    });
    p.missing.push(Missing {
        xs: line.iter().filter(|l| l.2).map(|l| l.0).collect(),
        colour,
    });
}

/// One line's points from its rows: x (`xv`) → the values of column `yi` there (several:
/// seeds; only positive ones on a `log_y` axis), and whether a row there has none; sorted
/// by x when `sort`.
fn series_points<'a>(
    rows: impl Iterator<Item = &'a Vec<String>>,
    xv: &dyn Fn(&Vec<String>) -> f64,
    yi: usize,
    log_y: bool,
    sort: bool,
) -> Points {
    let mut line: Points = Vec::new();
    for r in rows {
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
    if sort {
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    line
}

/// Points whose delay phase did not converge are data: the footer (under the panels' axis
/// titles) says how many are not drawn; `None` when every point converged.
fn not_converged_footer(table: &Table) -> Option<String> {
    let not_converged = table.column("status").map_or(0, |st| {
        table
            .rows
            .iter()
            .filter(|r| r[st].starts_with(super::NOT_CONVERGED))
            .count()
    });
    (not_converged > 0).then(|| {
        format!(
            "{not_converged} of {} points did not converge (status `{}` in the table): not drawn",
            table.rows.len(),
            super::NOT_CONVERGED
        )
    })
}

fn heat_map(table: &Table, x: &str, y: &str, z: &str, title: &str) -> Result<String> {
    let (xi, yi, zi) = (col(table, x)?, col(table, y)?, col(table, z)?);
    // All rows place their cell; a failed one (status not `ok`) is drawn white.
    let st = table.column("status");
    let rows: Vec<&Vec<String>> = table.rows.iter().collect();
    let sorted = |i: usize| -> Result<Vec<f64>> {
        let mut v = Vec::new();
        for r in &rows {
            let a = num(&r[i]).ok_or_else(|| {
                invalid!(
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
    let mut notes = Vec::new();
    if vals.len() < xs.len() * ys.len() {
        notes.push("grey: none found".to_string());
        if failed.iter().flatten().any(|f| *f) {
            notes.push("white: failed (status)".to_string());
        }
    }
    // Rows top to bottom: the largest y first.
    let cells = (0..ys.len())
        .rev()
        .map(|iy| {
            (0..xs.len())
                .map(|ix| Cell {
                    fill: match cell(iy, ix) {
                        Some(v) => Fill::Value(v),
                        None if failed[iy][ix] => Fill::Plain((255, 255, 255)),
                        None => Fill::Plain((200, 200, 200)),
                    },
                    text: cell(iy, ix).map(|v| format!("{v:.3}")).unwrap_or_default(),
                    sub: String::new(),
                    outlined: false,
                })
                .collect()
        })
        .collect();
    Ok(draw_heat_map(&HeatMap {
        title: title.to_string(),
        x_label: column_label(x),
        y_label: column_label(y),
        cols: xs.iter().map(|v| fmt_num(*v)).collect(),
        rows: ys.iter().rev().map(|v| fmt_num(*v)).collect(),
        cells,
        cell_px: None,
        bar: ColourBar::new(column_label(z), VIRIDIS, lo, hi),
        notes,
    })?)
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
        assert!(has("50") && has("45"), "no linear labels: {svg}");
        assert!(has("1e-5"), "no decade label on the log panel");
    }
}
