//! The heat map: a grid of labelled cells, each coloured by its value on a [`ColourMap`] (or
//! a plain colour for "no value"), with its numbers written in it when the cell is large
//! enough, an optional heavy outline, and a colour bar with notes at the right.
//!
//! Used by the compare and diagnose reports (fit against the noise ceiling per channel and
//! operating point) and by the sweeps (an output over two grid columns).

use plotters::coord::types::RangedCoordf64;
use plotters::element::PathElement;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::xy::label_span;
use super::{Area, Colour, FONT, Result, ink_on, plot_err, render, rgb, tick_label};

/// A colour scale: colours at positions 0..1 (ascending, first at 0, last at 1), linear in
/// between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourMap {
    /// (position in 0..1, colour).
    pub stops: &'static [(f64, Colour)],
}

impl ColourMap {
    /// The colour at `t` (clamped to 0..1; NaN is 0).
    pub fn at(&self, t: f64) -> Colour {
        let s = self.stops;
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        for w in s.windows(2) {
            let ((a, ca), (b, cb)) = (w[0], w[1]);
            if t <= b {
                let f = if b > a { (t - a) / (b - a) } else { 1.0 };
                let m =
                    |x: u8, y: u8| (f64::from(x) + f * (f64::from(y) - f64::from(x))).round() as u8;
                return (m(ca.0, cb.0), m(ca.1, cb.1), m(ca.2, cb.2));
            }
        }
        s[s.len() - 1].1
    }
}

/// A perceptually ordered sequential scale (viridis, 5 stops).
pub const VIRIDIS: ColourMap = ColourMap {
    stops: &[
        (0.0, (68, 1, 84)),
        (0.25, (59, 82, 139)),
        (0.5, (33, 145, 140)),
        (0.75, (94, 201, 98)),
        (1.0, (253, 231, 37)),
    ],
};

/// How a cell is filled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fill {
    /// A value on the colour bar's scale.
    Value(f64),
    /// A plain colour (no value: none found, no signal, failed).
    Plain(Colour),
}

/// One cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Its fill.
    pub fill: Fill,
    /// The main text (empty: none), written when the cell is large enough.
    pub text: String,
    /// A smaller second line under it (empty: none).
    pub sub: String,
    /// A heavy black outline (e.g. flagged).
    pub outlined: bool,
}

/// The colour bar: a value range on a colour map, with labelled ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourBar {
    /// Its title (the quantity and unit).
    pub label: String,
    /// The scale: `lo` at 0, `hi` at 1.
    pub map: ColourMap,
    /// Value at the bottom.
    pub lo: f64,
    /// Value at the top.
    pub hi: f64,
    /// (value, label) of each tick.
    pub ticks: Vec<(f64, String)>,
}

impl ColourBar {
    /// A bar over `lo..hi` with about eight round ticks ([`tick_label`]).
    pub fn new(label: impl Into<String>, map: ColourMap, lo: f64, hi: f64) -> Self {
        let hi = if hi > lo {
            hi
        } else {
            lo + 1e-12_f64.max(lo.abs() * 1e-12)
        };
        let range: RangedCoordf64 = (lo..hi).into();
        let span = label_span(lo, hi, 8);
        let ticks = range
            .key_points(8)
            .into_iter()
            .map(|v| (v, tick_label(v, span)))
            .collect();
        Self {
            label: label.into(),
            map,
            lo,
            hi,
            ticks,
        }
    }

    /// The colour of a value.
    pub fn colour(&self, v: f64) -> Colour {
        let span = self.hi - self.lo;
        self.map.at(if span > 0.0 {
            (v - self.lo) / span
        } else {
            0.0
        })
    }
}

/// Everything a heat map shows.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Caption.
    pub title: String,
    /// Title over the column labels (empty: none).
    pub x_label: String,
    /// Title beside the row labels (empty: none).
    pub y_label: String,
    /// Column labels, left to right (a label with " @ " is split on two lines there).
    pub cols: Vec<String>,
    /// Row labels, top to bottom.
    pub rows: Vec<String>,
    /// The cells [row][col]; a missing one is blank.
    pub cells: Vec<Vec<Cell>>,
    /// Cell size in px (width, height); `None`: at most 92 × 34, shrunk so that the grid
    /// stays within about 720 × 440 px.
    pub cell_px: Option<(u32, u32)>,
    /// The colour bar.
    pub bar: ColourBar,
    /// Lines under the colour bar (e.g. what grey means).
    pub notes: Vec<String>,
}

/// Rough width of `s` in px at font size `size` (for the layout only).
fn text_px(s: &str, size: i32) -> i32 {
    (s.chars().count() as f64 * 0.6 * f64::from(size)).ceil() as i32
}

/// Where the parts of a heat map go, px.
#[derive(Clone, Copy)]
struct Layout {
    /// Cell width and height.
    cw: i32,
    ch: i32,
    /// Whether the cells are large enough for their text.
    roomy: bool,
    /// The grid's left and top edges, width and height.
    left: i32,
    top: i32,
    grid_w: i32,
    grid_h: i32,
    /// The colour bar's left edge, top and bottom.
    bx: i32,
    by0: i32,
    by1: i32,
    /// The whole picture.
    width: i32,
    height: i32,
}

/// The layout of `h` ([`HeatMap::cell_px`], or cells fitted to about 720 × 440 px).
fn layout(h: &HeatMap) -> Layout {
    let (nr, nc) = (h.rows.len(), h.cols.len());
    let nci = nc.max(1) as i32;
    let nri = nr.max(1) as i32;
    let (cw, ch) = match h.cell_px {
        Some((w, h)) => (w.max(1) as i32, h.max(1) as i32),
        None => ((720 / nci).clamp(12, 92), (440 / nri).clamp(10, 34)),
    };
    let roomy = cw >= 40 && ch >= 16;
    let row_w = h
        .rows
        .iter()
        .map(|r| text_px(r, 12))
        .max()
        .unwrap_or(0)
        .max(30)
        + 12;
    let left = if h.y_label.is_empty() { 0 } else { 24 } + row_w;
    let top = 30 + if h.x_label.is_empty() { 0 } else { 18 } + 28;
    let grid_w = cw * nci;
    let grid_h = ch * nri;
    let bx = left + grid_w + 24;
    let (by0, by1) = (top, top + grid_h.max(120));
    let bar_label_w = text_px(&h.bar.label, 11);
    let tick_w = h
        .bar
        .ticks
        .iter()
        .map(|(_, s)| text_px(s, 10))
        .max()
        .unwrap_or(0);
    let notes_w = h.notes.iter().map(|n| text_px(n, 11)).max().unwrap_or(0);
    let width = (bx + (25 + tick_w).max(bar_label_w - 8).max(notes_w - 8) + 12).max(360);
    let height = (top + grid_h + 20)
        .max(by1 + 20 + 16 * h.notes.len() as i32)
        .max(200);
    Layout {
        cw,
        ch,
        roomy,
        left,
        top,
        grid_w,
        grid_h,
        bx,
        by0,
        by1,
        width,
        height,
    }
}

/// A text at `pos` in `colour`, anchored at `hp` and centred vertically.
fn text(
    s: &str,
    size: i32,
    pos: (i32, i32),
    hp: HPos,
    colour: RGBColor,
) -> Text<'static, (i32, i32), String> {
    Text::new(
        s.to_string(),
        pos,
        (FONT, size)
            .into_font()
            .color(&colour)
            .pos(Pos::new(hp, VPos::Center)),
    )
}

/// Render a heat map as an `<svg>` ([`HeatMap::cell_px`] sets the cells' size). Cells of 40 ×
/// 16 px or more carry their text and every column label; in smaller cells the text is left
/// out and the column labels are thinned to every k-th where they would overlap.
pub fn heat_map(h: &HeatMap) -> Result<String> {
    let l = layout(h);
    let what = if h.title.is_empty() {
        "heat map"
    } else {
        &h.title
    };
    render(what, (l.width as u32, l.height as u32), |root| {
        draw_labels(root, h, &l, what)?;
        draw_cells(root, h, &l, what)?;
        draw_colour_bar(root, h, &l, what)
    })
}

/// The title, the axis labels and the column labels.
fn draw_labels(root: &Area<'_>, h: &HeatMap, l: &Layout, what: &str) -> Result<()> {
    let Layout {
        cw,
        roomy,
        left,
        top,
        grid_w,
        grid_h,
        width,
        ..
    } = *l;
    let e = |err| plot_err(what, err);
    root.draw(&text(&h.title, 15, (width / 2, 14), HPos::Center, BLACK))
        .map_err(e)?;
    if !h.x_label.is_empty() {
        root.draw(&text(
            &h.x_label,
            13,
            (left + grid_w / 2, 39),
            HPos::Center,
            BLACK,
        ))
        .map_err(e)?;
    }
    if !h.y_label.is_empty() {
        root.draw(&Text::new(
            h.y_label.clone(),
            (6, top + grid_h / 2),
            (FONT, 13)
                .into_font()
                .transform(FontTransform::Rotate270)
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(e)?;
    }
    // In small cells every k-th column label, k as small as keeps them apart.
    let widest = h
        .cols
        .iter()
        .flat_map(|l| l.split(" @ "))
        .map(|l| text_px(l, 11) + 4)
        .max()
        .unwrap_or(0);
    let stride = if roomy { 1 } else { (widest / cw + 1) as usize };
    for (c, label) in h.cols.iter().enumerate().step_by(stride) {
        let x = left + cw * c as i32 + cw / 2;
        let (a, b) = match label.split_once(" @ ") {
            Some((a, b)) => (a.to_string(), format!("@ {b}")),
            None => (String::new(), label.clone()),
        };
        if !a.is_empty() {
            root.draw(&text(&a, 11, (x, top - 22), HPos::Center, BLACK))
                .map_err(e)?;
        }
        root.draw(&text(&b, 11, (x, top - 9), HPos::Center, BLACK))
            .map_err(e)?;
    }
    Ok(())
}

/// Each row's label and cells: fill, outline and text.
fn draw_cells(root: &Area<'_>, h: &HeatMap, l: &Layout, what: &str) -> Result<()> {
    let Layout {
        cw,
        ch,
        roomy,
        left,
        top,
        ..
    } = *l;
    let nc = h.cols.len();
    let e = |err| plot_err(what, err);
    for (r, label) in h.rows.iter().enumerate() {
        let y = top + ch * r as i32;
        root.draw(&text(label, 12, (left - 6, y + ch / 2), HPos::Right, BLACK))
            .map_err(e)?;
        for c in 0..nc {
            let x = left + cw * c as i32;
            let Some(cell) = h.cells.get(r).and_then(|v| v.get(c)) else {
                continue;
            };
            let fill = match cell.fill {
                Fill::Value(v) => h.bar.colour(v),
                Fill::Plain(c) => c,
            };
            root.draw(&Rectangle::new(
                [(x, y), (x + cw, y + ch)],
                rgb(fill).filled(),
            ))
            .map_err(e)?;
            if cell.outlined {
                root.draw(&Rectangle::new(
                    [(x + 1, y + 1), (x + cw - 1, y + ch - 1)],
                    BLACK.stroke_width(3),
                ))
                .map_err(e)?;
            } else if roomy {
                root.draw(&Rectangle::new(
                    [(x + 1, y + 1), (x + cw - 1, y + ch - 1)],
                    WHITE.stroke_width(1),
                ))
                .map_err(e)?;
            }
            if !roomy || cell.text.is_empty() {
                continue;
            }
            let ink = ink_on(fill);
            let main_y = if cell.sub.is_empty() {
                y + ch / 2
            } else {
                y + 11
            };
            root.draw(&text(
                &cell.text,
                13,
                (x + cw / 2, main_y),
                HPos::Center,
                ink,
            ))
            .map_err(e)?;
            if !cell.sub.is_empty() {
                root.draw(&text(
                    &cell.sub,
                    10,
                    (x + cw / 2, y + 25),
                    HPos::Center,
                    ink,
                ))
                .map_err(e)?;
            }
        }
    }
    Ok(())
}

/// The colour bar, its ticks and the notes under it.
fn draw_colour_bar(root: &Area<'_>, h: &HeatMap, l: &Layout, what: &str) -> Result<()> {
    let Layout {
        top, bx, by0, by1, ..
    } = *l;
    let e = |err| plot_err(what, err);
    let bar = &h.bar;
    root.draw(&text(&bar.label, 11, (bx - 8, top - 22), HPos::Left, BLACK))
        .map_err(e)?;
    let steps = 50;
    for k in 0..steps {
        let t = 1.0 - (f64::from(k) + 0.5) / f64::from(steps);
        let ya = by0 + (by1 - by0) * k / steps;
        let yb = by0 + (by1 - by0) * (k + 1) / steps;
        root.draw(&Rectangle::new(
            [(bx, ya), (bx + 18, yb)],
            rgb(bar.map.at(t)).filled(),
        ))
        .map_err(e)?;
    }
    root.draw(&Rectangle::new(
        [(bx, by0), (bx + 18, by1)],
        RGBColor(120, 120, 120),
    ))
    .map_err(e)?;
    let span = bar.hi - bar.lo;
    for (v, label) in &bar.ticks {
        let t = if span > 0.0 { (v - bar.lo) / span } else { 0.0 };
        if !(-1e-9..=1.0 + 1e-9).contains(&t) {
            continue;
        }
        let y = by1 - (f64::from(by1 - by0) * t).round() as i32;
        root.draw(&PathElement::new(vec![(bx + 18, y), (bx + 22, y)], BLACK))
            .map_err(e)?;
        root.draw(&text(label, 10, (bx + 25, y), HPos::Left, BLACK))
            .map_err(e)?;
    }
    for (k, n) in h.notes.iter().enumerate() {
        root.draw(&text(
            n,
            11,
            (bx - 8, by1 + 18 + 16 * k as i32),
            HPos::Left,
            BLACK,
        ))
        .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_maps_interpolate_between_their_stops_and_clamp() {
        assert_eq!(VIRIDIS.at(0.0), (68, 1, 84));
        assert_eq!(VIRIDIS.at(1.5), (253, 231, 37));
        assert_eq!(VIRIDIS.at(f64::NAN), (68, 1, 84));
        assert_eq!(VIRIDIS.at(0.125), (64, 42, 112));
        let bar = ColourBar::new("v", VIRIDIS, 10.0, 20.0);
        assert_eq!(bar.colour(15.0), VIRIDIS.at(0.5));
        assert!(bar.ticks.len() >= 3 && bar.ticks.iter().all(|(v, _)| (10.0..=20.0).contains(v)));
        assert!(
            bar.ticks.iter().all(|(_, s)| !s.contains('.')),
            "{:?}",
            bar.ticks
        );
    }

    #[test]
    fn small_cells_drop_their_text_and_long_labels_thin_out() {
        let cell = |v: f64| Cell {
            fill: Fill::Value(v),
            text: format!("{v:.3}"),
            sub: String::new(),
            outlined: false,
        };
        let cols: Vec<String> = (0..40).map(|i| format!("{}", 1000 + i)).collect();
        let h = HeatMap {
            title: "t".into(),
            x_label: "x (unit)".into(),
            y_label: "y (unit)".into(),
            cols: cols.clone(),
            rows: vec!["a".into(), "b".into()],
            cells: vec![(0..40).map(|i| cell(f64::from(i))).collect(); 2],
            cell_px: None,
            bar: ColourBar::new("z", VIRIDIS, 0.0, 39.0),
            notes: vec!["grey: none found".into()],
        };
        let svg = heat_map(&h).unwrap();
        assert!(!svg.contains("39.000"), "no text in 18 px cells");
        assert!(
            svg.contains("1000") && !svg.contains("1001"),
            "labels thinned"
        );
        assert!(svg.contains("grey: none found") && svg.contains("x (unit)"));
    }
}
