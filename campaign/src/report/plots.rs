//! The plots of the compare report on the shared plotting stack ([`crate::plot`]): measured
//! against model over time, the residual with its sliding RMS, V–g, residual spectra, and the
//! fit map (fit as a percentage of the noise ceiling per channel and operating point, also
//! drawn by the diagnose ladder).

use crate::plot::{
    self, Axis, Cell, Colour, ColourBar, ColourMap, Fill, HLine, HeatMap, Line, MEASURED, MODEL,
    Markers, PlotError, Result, Spread, XyPlot, palette, panels, xy, xy_plot,
};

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
            return Err(PlotError::Invalid {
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
        return Err(PlotError::Invalid {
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
            plot.markers
                .push(Markers::new(format!("{} data", m.label), data, c));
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
    let r = xy::range_of(&Axis::default(), winds);
    freq.x.range = Some(r);
    damp.x.range = Some(r);
    panels("", size, 1, &[freq, damp], None)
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
        return Err(PlotError::Invalid {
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
pub struct FitMap {
    /// Caption.
    pub title: String,
    /// Row labels (channels).
    pub rows: Vec<String>,
    /// Column labels (operating points).
    pub cols: Vec<String>,
    /// fit % [row][col]; `None`: no value (shown light grey).
    pub fit_pct: Vec<Vec<Option<f64>>>,
    /// ceiling % [row][col].
    pub ceiling_pct: Vec<Vec<Option<f64>>>,
    /// Flagged cells get a heavy border [row][col] (may be empty: none).
    pub flagged: Vec<Vec<bool>>,
}

/// The colour of a fit as a fraction of its ceiling (0..1): red below half, yellow at 80 %,
/// green from 95 %.
pub const FIT_COLOURS: ColourMap = ColourMap {
    stops: &[
        (0.0, (165, 0, 38)),
        (0.5, (244, 109, 67)),
        (0.8, (254, 224, 139)),
        (0.95, (166, 217, 106)),
        (1.0, (26, 152, 80)),
    ],
};

/// Fit relative to ceiling, %: 100 fit / ceiling; `None` unless both are finite and the
/// ceiling is positive.
pub fn relative_fit(fit: Option<f64>, ceiling: Option<f64>) -> Option<f64> {
    match (fit, ceiling) {
        (Some(f), Some(c)) if f.is_finite() && c.is_finite() && c > 0.0 => Some(100.0 * f / c),
        _ => None,
    }
}

/// The fit map as an `<svg>` ([`plot::heat_map`]): cell colour = fit as % of its ceiling
/// ([`FIT_COLOURS`]; grey where the channel carries no signal, light grey without a fit),
/// cell text = fit % over "of <ceiling>", flagged cells outlined, cells of 92 × 34 px (a wide
/// map grows wider), the colour bar at the right.
pub fn fit_map(h: &FitMap) -> Result<String> {
    let get = |m: &Vec<Vec<Option<f64>>>, r: usize, c: usize| {
        m.get(r).and_then(|v| v.get(c)).copied().flatten()
    };
    let cells = (0..h.rows.len())
        .map(|r| {
            (0..h.cols.len())
                .map(|c| {
                    let fit = get(&h.fit_pct, r, c);
                    let ceil = get(&h.ceiling_pct, r, c);
                    let fill = match (fit, relative_fit(fit, ceil)) {
                        (Some(_), Some(v)) => Fill::Value(v),
                        (Some(_), None) => Fill::Plain((200, 200, 200)),
                        _ => Fill::Plain((235, 235, 235)),
                    };
                    Cell {
                        fill,
                        text: fit.map(|f| format!("{f:.1}")).unwrap_or_else(|| "—".into()),
                        sub: match (fit, ceil) {
                            (Some(_), Some(cv)) => format!("of {cv:.1}"),
                            _ => String::new(),
                        },
                        outlined: h
                            .flagged
                            .get(r)
                            .and_then(|v| v.get(c))
                            .copied()
                            .unwrap_or(false),
                    }
                })
                .collect()
        })
        .collect();
    plot::heat_map(&HeatMap {
        title: h.title.clone(),
        x_label: String::new(),
        y_label: String::new(),
        cols: h.cols.clone(),
        rows: h.rows.clone(),
        cells,
        cell_px: Some((92, 34)),
        bar: ColourBar {
            label: "fit / ceiling".into(),
            map: FIT_COLOURS,
            lo: 0.0,
            hi: 100.0,
            ticks: [0.0, 50.0, 80.0, 95.0, 100.0]
                .map(|v| (v, format!("{v:.0} %")))
                .to_vec(),
        },
        notes: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_colours_follow_the_stops_and_clamp() {
        let (stops, at) = (FIT_COLOURS.stops, |pct: f64| FIT_COLOURS.at(pct / 100.0));
        assert_eq!(at(100.0), stops[4].1);
        assert_eq!(at(130.0), stops[4].1);
        assert_eq!(at(-20.0), stops[0].1);
        assert_eq!(at(80.0), stops[2].1);
        // Halfway between the 0 and 50 stops.
        assert_eq!(at(25.0), (205, 55, 53));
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
            fit_map(&FitMap {
                title: "fit".into(),
                rows: vec!["h".into(), "alpha".into()],
                cols: vec!["none @ 4 m/s".into()],
                fit_pct: vec![vec![Some(80.0)], vec![None]],
                ceiling_pct: vec![vec![Some(90.0)], vec![Some(50.0)]],
                flagged: vec![vec![true], vec![false]],
            })
            .unwrap(),
            plot::bar_chart(&plot::BarChart {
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
            assert!(!plot::inline(s).contains("http"), "no URL inline");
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
