//! Grouped bars over categories (e.g. per model of a ladder: ΔBIC, or train and held-out fit
//! side by side).

use plotters::element::PathElement;
use plotters::prelude::*;

use super::xy::{Axis, dashed_path, label_span, range_of};
use super::{FONT, Result, draw_legend, palette, plot_err, render, rgb, tick_label};

/// Grouped bars over categories.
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
        let y_span = label_span(y0, y1, 6);
        let yf = |v: &f64| tick_label(*v, y_span);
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
        // Points over the bars' areas, for the legend's corner.
        let mut covered = Vec::new();
        for (k, (label, values)) in b.groups.iter().enumerate() {
            let c = rgb(palette(k));
            let bars: Vec<Rectangle<(f64, f64)>> = values
                .iter()
                .enumerate()
                .filter_map(|(i, v)| {
                    let v = v.filter(|v| v.is_finite())?;
                    let xa = i as f64 - 0.4 + slot * k as f64;
                    for f in [0.0, 0.25, 0.5, 0.75, 1.0] {
                        covered.extend([0.0, 0.46, 0.92].map(|d| (xa + slot * d, f * v)));
                    }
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
        draw_legend(&mut chart, &covered)
    })
}
