//! The one plotting stack of the campaign reports and the sweeps (plotters, SVG backend):
//! each plot is one `<svg>` element as text, to write as a file or to inline in HTML, with
//! no external reference, no script and deterministic bytes (pixel coordinates are
//! integers and every label is formatted here).
//!
//! - [`xy`]: the x–y plot ([`XyPlot`]): lines, points with error bars, horizontal reference
//!   lines, markers for missing values, log or linear axes, category x axes; several of them
//!   as panels of one figure ([`panels`]).
//! - [`heat`]: the heat map ([`HeatMap`]): labelled cells coloured by a [`ColourMap`], numbers
//!   in the cells, a colour bar.
//! - [`bars`]: grouped bars over categories ([`BarChart`]).
//!
//! An SVG goes into HTML through [`inline`].
//!
//! Shared by all of them: the palette, [`fmt_num`] and the tick labels ([`tick_label`],
//! [`log_tick_label`]), and the legend placed in the corner with the fewest points
//! ([`quietest_corner`]).

pub mod bars;
pub mod heat;
pub mod xy;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use thiserror::Error;

pub use bars::{BarChart, bar_chart};
pub use heat::{Cell, ColourBar, ColourMap, Fill, HeatMap, VIRIDIS, heat_map};
pub use xy::{Axis, HLine, Line, Markers, Missing, Spread, XyPlot, panels, xy_plot};

/// What can go wrong while drawing a plot.
#[derive(Debug, Error)]
pub enum PlotError {
    /// plotters could not draw it.
    #[error("plot {plot:?}: {reason}")]
    Draw {
        /// The plot's title.
        plot: String,
        /// What failed.
        reason: String,
    },
    /// Input data do not fit together (e.g. a series shorter than its times); names the field.
    #[error("invalid {field}: {reason}")]
    Invalid {
        /// Which data.
        field: String,
        /// Why.
        reason: String,
    },
}

/// Result with [`PlotError`].
pub type Result<T> = std::result::Result<T, PlotError>;

/// An RGB colour.
pub type Colour = (u8, u8, u8);

/// Colour of measured data.
pub const MEASURED: Colour = (55, 55, 55);
/// Colour of the model.
pub const MODEL: Colour = (230, 110, 20);
/// Distinguishable series colours (Tableau 10).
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

/// The font family of every text.
pub(crate) const FONT: &str = "sans-serif";

/// The `i`-th palette colour (cycling).
pub fn palette(i: usize) -> Colour {
    PALETTE[i % PALETTE.len()]
}

pub(crate) fn rgb(c: Colour) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// A number as text: at most 4 significant digits, no trailing zeros, scientific outside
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

/// A linear axis' tick label for an axis spanning `span`: enough decimals to tell ticks
/// apart, or an exponent for spans under 10⁻³ and values from 10⁵ (so the ticks of a
/// 5e-6…2e-5 axis do not print as `0.00001` and `0.0`).
pub fn tick_label(v: f64, span: f64) -> String {
    if span > 0.0 && (span < 1e-3 || v.abs() >= 1e5) {
        return format!("{v:.2e}");
    }
    let decimals = if span > 0.0 {
        (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    // "-0.0" reads as a different tick from "0.0".
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// A log axis' tick label for `e` = log10 of the value: two significant digits (decades read
/// 0.001, 0.01; half-decades 0.0032).
pub fn log_tick_label(e: f64) -> String {
    let x = 10f64.powf(e);
    let p = 10f64.powf(x.log10().floor() - 1.0);
    fmt_num((x / p).round() * p)
}

pub(crate) fn plot_err(what: &str, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        plot: what.to_string(),
        reason: e.to_string(),
    }
}

/// The drawing area of one SVG.
pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A chart in plot-space coordinates (log10 on a log axis).
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Render into a fresh SVG string of `size`, via `draw` on the white root area.
pub(crate) fn render(
    what: &str,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<()>,
) -> Result<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(what, e))?;
        draw(&root)?;
        root.present().map_err(|e| plot_err(what, e))?;
    }
    Ok(s)
}

/// An SVG of ours for inlining in HTML: without the namespace declaration, which inline SVG
/// does not need (so the page holds no URL). A file of its own keeps it.
pub fn inline(svg: &str) -> String {
    svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
}

/// The corner of the plotting area (pixel ranges `xr`, `yr`) whose box of 40 % × 30 % holds
/// the fewest of `pixels`; the upper right on a tie.
pub fn quietest_corner(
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

/// The series legend on a translucent box, in the corner with the fewest of `points`
/// (plot-space coordinates).
pub(crate) fn draw_legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    points: &[(f64, f64)],
) -> Result<()> {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let pixels: Vec<(i32, i32)> = points.iter().map(|p| chart.backend_coord(p)).collect();
    chart
        .configure_series_labels()
        .position(quietest_corner(&pixels, xr, yr))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(190, 190, 190))
        .label_font((FONT, 12))
        .draw()
        .map_err(|e| plot_err("legend", e))
}

/// Black or white text, whichever reads on `fill`.
pub(crate) fn ink_on(fill: Colour) -> RGBColor {
    let luminance =
        0.2126 * f64::from(fill.0) + 0.7152 * f64::from(fill.1) + 0.0722 * f64::from(fill.2);
    if luminance < 0.5 * 255.0 {
        WHITE
    } else {
        BLACK
    }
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
    fn linear_tick_labels_tell_their_ticks_apart() {
        assert_eq!(tick_label(5e-6, 2e-5), "5.00e-6");
        assert_eq!(tick_label(0.0215, 0.009), "0.0215");
        assert_eq!(tick_label(0.02, 0.009), "0.0200");
        assert_eq!(tick_label(65.0, 40.0), "65");
        assert_eq!(tick_label(2.5, 4.0), "2.5");
        assert_eq!(tick_label(2.0e5, 1e5), "2.00e5");
        assert_eq!(tick_label(-0.01, 4.0), "0.0");
    }

    #[test]
    fn log_ticks_have_two_significant_digits() {
        assert_eq!(log_tick_label(-3.0), "0.001");
        assert_eq!(log_tick_label(-2.5), "0.0032");
        assert_eq!(log_tick_label(-5.0), "1e-5");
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
    fn ink_reads_on_dark_and_light_fills() {
        assert_eq!(ink_on((165, 0, 38)), WHITE);
        assert_eq!(ink_on((254, 224, 139)), BLACK);
        assert_eq!(ink_on((253, 231, 37)), BLACK);
        assert_eq!(ink_on((68, 1, 84)), WHITE);
    }
}
