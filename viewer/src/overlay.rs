//! Measured against model, side by side in Rerun (`flutterlab compare --rrd`).
//!
//! Plain data in (no dependency on the root crate): per run an id, its sample times (s) and
//! per channel the measured and the model series on those times. Out: a recording where each
//! run has the entities `runs/<id>/measured/<channel>` and `runs/<id>/model/<channel>`
//! ([`measured_path`], [`model_path`]), one `Scalars` row per sample on the duration
//! timeline [`TIMELINE_OVERLAY`] (`time`, from the sample's time in s) and the sequence
//! timeline `step` (the sample index). The series are styled (measured grey, model orange,
//! named `measured <channel> (<unit>)` / `model <channel> (<unit>)`) and the optional layout
//! ([`overlay_blueprint`]) puts one tab per run with one time-series view per channel, holding
//! that channel's measured and model series together.
//!
//! ```no_run
//! # fn demo() -> viewer::Result<()> {
//! use viewer::overlay::{OverlayChannel, OverlayRun, write_overlay};
//! let t = [0.0, 0.005, 0.010];
//! let run = OverlayRun {
//!     id: "r1",
//!     t_s: &t,
//!     channels: vec![OverlayChannel {
//!         name: "h",
//!         unit: "mm",
//!         measured: &[0.0, 1.0, 2.0],
//!         model: &[0.0, 1.1, 1.9],
//!     }],
//! };
//! write_overlay("compare.rrd".as_ref(), "campaign", &[run], true)?;
//! # Ok(()) }
//! ```

use std::path::Path;

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, SelectionPanel, Tabs,
    TimePanel, TimeSeriesView,
};
use rerun::log::TimeColumn;
use rerun::{EntityPath, EntityPathPart, RecordingStream, RecordingStreamBuilder, Scalars};
use rerun::{SeriesLines, TimelineName};

use crate::blueprint::{Layout, blueprint_path};
use crate::error::{Result, ViewerError, invalid};
use crate::paths::TIMELINE_STEP;
use crate::stream::APPLICATION_ID;

/// Name of the overlay's duration timeline (the sample's time).
pub const TIMELINE_OVERLAY: &str = "time";

/// Colour of the measured series (RGBA).
pub const MEASURED_COLOUR: [u8; 4] = [200, 200, 200, 255];
/// Colour of the model series (RGBA).
pub const MODEL_COLOUR: [u8; 4] = [255, 150, 40, 255];
/// Colour of the residual (measured − model) series (RGBA).
pub const RESIDUAL_COLOUR: [u8; 4] = [220, 40, 60, 255];
/// Colours of the further models of a ladder ([`ladder_blueprint`]), in turn.
pub const LADDER_COLOURS: [[u8; 4]; 4] = [
    [60, 140, 255, 255],
    [60, 190, 90, 255],
    [190, 90, 220, 255],
    [240, 200, 40, 255],
];

/// One channel of one run: the measured and the model series on the run's times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverlayChannel<'a> {
    /// Channel name (an entity path part, e.g. `h`, `alpha`, `flap_l1`).
    pub name: &'a str,
    /// Unit of the values as logged (e.g. `mm`, `deg`), used in the series names.
    pub unit: &'a str,
    /// Measured values, one per time.
    pub measured: &'a [f64],
    /// Model values, one per time.
    pub model: &'a [f64],
}

/// One run: its id and the channels to overlay.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayRun<'a> {
    /// The run's id (an entity path part).
    pub id: &'a str,
    /// Sample times, s (finite, non-decreasing).
    pub t_s: &'a [f64],
    /// The channels.
    pub channels: Vec<OverlayChannel<'a>>,
}

fn path_of(run: &str, kind: &str, channel: &str) -> EntityPath {
    EntityPath::new(vec![
        EntityPathPart::new("runs"),
        EntityPathPart::new(run),
        EntityPathPart::new(kind),
        EntityPathPart::new(channel),
    ])
}

/// Entity path of a run's measured channel: `runs/<id>/measured/<channel>`.
pub fn measured_path(run: &str, channel: &str) -> EntityPath {
    path_of(run, "measured", channel)
}

/// Entity path of a run's model channel: `runs/<id>/model/<channel>`.
pub fn model_path(run: &str, channel: &str) -> EntityPath {
    path_of(run, "model", channel)
}

/// Entity path of a run's residual (measured − model): `runs/<id>/residual/<channel>`.
pub fn residual_path(run: &str, channel: &str) -> EntityPath {
    path_of(run, "residual", channel)
}

/// Check the runs: ids and channel names non-empty and unique, every series as long as its
/// run's times, times finite and non-decreasing. The error names the run and field.
pub fn validate(runs: &[OverlayRun<'_>]) -> Result<()> {
    let mut ids = std::collections::BTreeSet::new();
    for (r, run) in runs.iter().enumerate() {
        let field = |f: &str| format!("runs[{r}] ({}).{f}", run.id);
        if run.id.is_empty() {
            return Err(invalid(format!("runs[{r}].id"), "is empty"));
        }
        if !ids.insert(run.id) {
            return Err(invalid(field("id"), "appears twice"));
        }
        for (i, w) in run.t_s.windows(2).enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[1] >= w[0]) {
                return Err(invalid(
                    field(&format!("t_s[{}]", i + 1)),
                    format!(
                        "times must be finite and non-decreasing ({} then {})",
                        w[0], w[1]
                    ),
                ));
            }
        }
        if let Some(t) = run.t_s.first().filter(|t| !t.is_finite()) {
            return Err(invalid(field("t_s[0]"), format!("is not finite ({t})")));
        }
        let mut names = std::collections::BTreeSet::new();
        for (c, ch) in run.channels.iter().enumerate() {
            let cf = |f: &str| field(&format!("channels[{c}] ({}).{f}", ch.name));
            if ch.name.is_empty() {
                return Err(invalid(cf("name"), "is empty"));
            }
            if !names.insert(ch.name) {
                return Err(invalid(cf("name"), "appears twice"));
            }
            for (f, s) in [("measured", ch.measured), ("model", ch.model)] {
                if s.len() != run.t_s.len() {
                    return Err(invalid(
                        cf(f),
                        format!("has {} values for {} times", s.len(), run.t_s.len()),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn time_columns(t_s: &[f64]) -> Result<[TimeColumn; 2]> {
    let mut ns = Vec::with_capacity(t_s.len());
    for (i, &t) in t_s.iter().enumerate() {
        let v = (t * 1e9).round();
        if v.is_nan() || v.abs() >= 9.2e18 {
            return Err(invalid(
                format!("t_s[{i}]"),
                format!("{t} s does not fit a timeline"),
            ));
        }
        ns.push(v as i64);
    }
    let seq: Vec<i64> = (0..t_s.len() as i64).collect();
    Ok([
        TimeColumn::new_duration_nanos(TimelineName::from(TIMELINE_OVERLAY), ns),
        TimeColumn::new_sequence(TIMELINE_STEP, seq),
    ])
}

/// The overlay layout: one tab per run, each a grid of time-series views (one per channel,
/// measured and model together, the legend at the top right), on the [`TIMELINE_OVERLAY`]
/// timeline.
pub fn overlay_blueprint(runs: &[OverlayRun<'_>]) -> Layout {
    let mut legend_paths = Vec::new();
    let tabs: Vec<ContainerLike> = runs
        .iter()
        .map(|run| {
            let views: Vec<ContainerLike> = run
                .channels
                .iter()
                .map(|ch| {
                    let view = TimeSeriesView::new(format!("{} {} ({})", run.id, ch.name, ch.unit))
                        .with_origin(EntityPath::new(vec![
                            EntityPathPart::new("runs"),
                            EntityPathPart::new(run.id),
                        ]))
                        .with_contents([
                            format!("+ {}", measured_path(run.id, ch.name)),
                            format!("+ {}", model_path(run.id, ch.name)),
                            format!("+ {}", residual_path(run.id, ch.name)),
                        ])
                        .into();
                    legend_paths.extend(blueprint_path(&view));
                    view
                })
                .collect();
            Grid::new(views)
                .with_grid_columns(3)
                .with_name(format!("run {}", run.id))
                .into()
        })
        .collect();
    tabs_layout(tabs, legend_paths)
}

/// Tabs of grids with the blueprint and selection panels collapsed, on the overlay timeline,
/// each view of `views` (blueprint paths) with its legend at the top right.
fn tabs_layout(tabs: Vec<ContainerLike>, views: Vec<EntityPath>) -> Layout {
    let mut layout = Layout::new(
        Blueprint::new(Tabs::new(tabs))
            .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
            .with_time_panel(TimePanel::new().with_timeline(TIMELINE_OVERLAY)),
    );
    for v in views {
        layout.legend_top_right(v);
    }
    layout
}

/// One run of a model ladder (`flutterlab diagnose --rrd`) for [`ladder_blueprint`]: the run
/// and, per ladder model (baseline first), the overlay run id under which that model's
/// series of this run were logged (`runs/<overlay id>/{measured,model,residual}/<channel>`)
/// and the model's label.
#[derive(Debug, Clone, PartialEq)]
pub struct LadderRun<'a> {
    /// The campaign run's id (names its tab).
    pub run: &'a str,
    /// (overlay run id, model label), the baseline first.
    pub models: Vec<(&'a str, &'a str)>,
    /// Channel names, with their units (for the view titles).
    pub channels: Vec<(&'a str, &'a str)>,
}

/// The layout of a model ladder: one tab per campaign run, named `run <id>`; in it one view
/// per channel with the measured series, every ladder model's series and the baseline's
/// residual overlaid, the legend at the top right. Without it the viewer laid ~1000 series
/// out as 8 unrelated panels.
pub fn ladder_blueprint(runs: &[LadderRun<'_>]) -> Layout {
    let mut legend_paths = Vec::new();
    let tabs: Vec<ContainerLike> = runs
        .iter()
        .map(|run| {
            let views: Vec<ContainerLike> = run
                .channels
                .iter()
                .map(|(ch, unit)| {
                    let mut contents = Vec::new();
                    if let Some((base, _)) = run.models.first() {
                        contents.push(format!("+ {}", measured_path(base, ch)));
                        contents.push(format!("+ {}", residual_path(base, ch)));
                    }
                    for (id, _) in &run.models {
                        contents.push(format!("+ {}", model_path(id, ch)));
                    }
                    let view = TimeSeriesView::new(format!("{} {ch} ({unit})", run.run))
                        .with_origin("runs")
                        .with_contents(contents)
                        .into();
                    legend_paths.extend(blueprint_path(&view));
                    view
                })
                .collect();
            Grid::new(views)
                .with_grid_columns(3)
                .with_name(format!("run {}", run.run))
                .into()
        })
        .collect();
    tabs_layout(tabs, legend_paths)
}

/// The series names of a ladder's models: `runs/<overlay id>/model/<channel>` named after
/// the model's label, coloured in turn (the baseline keeps [`MODEL_COLOUR`]). Log after
/// [`log_overlay`].
pub fn log_ladder_styles(rec: &RecordingStream, runs: &[LadderRun<'_>]) -> Result<()> {
    for run in runs {
        for (k, (id, label)) in run.models.iter().enumerate() {
            let colour = if k == 0 {
                MODEL_COLOUR
            } else {
                LADDER_COLOURS[(k - 1) % LADDER_COLOURS.len()]
            };
            for (ch, unit) in &run.channels {
                rec.log_static(
                    model_path(id, ch),
                    &SeriesLines::new()
                        .with_names([format!("{label} {ch} ({unit})")])
                        .with_colors([colour])
                        .with_widths([1.5]),
                )?;
            }
        }
    }
    Ok(())
}

/// [`write_overlay`] with a given layout (e.g. [`ladder_blueprint`]) instead of the default
/// one, and the ladder's series styles.
pub fn write_ladder_overlay(
    path: &Path,
    recording_name: &str,
    runs: &[OverlayRun<'_>],
    ladder: &[LadderRun<'_>],
) -> Result<()> {
    validate(runs)?;
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_name(recording_name)
        .default_enabled(true)
        .save(path)?;
    ladder_blueprint(ladder).send(&rec, BlueprintActivation::default())?;
    log_overlay(&rec, runs, false)?;
    log_ladder_styles(&rec, ladder)?;
    rec.flush_blocking()
        .map_err(|e| ViewerError::Flush(e.to_string()))?;
    rec.finalize_deferred_sinks();
    Ok(())
}

/// Log the runs to a recording stream (styles static, values as columns: measured, model
/// and their residual measured − model), and the layout when `blueprint` is set. Validates
/// first ([`validate`]).
pub fn log_overlay(rec: &RecordingStream, runs: &[OverlayRun<'_>], blueprint: bool) -> Result<()> {
    validate(runs)?;
    if blueprint {
        overlay_blueprint(runs).send(rec, BlueprintActivation::default())?;
    }
    for run in runs {
        for ch in &run.channels {
            for (path, kind, colour) in [
                (measured_path(run.id, ch.name), "measured", MEASURED_COLOUR),
                (model_path(run.id, ch.name), "model", MODEL_COLOUR),
                (residual_path(run.id, ch.name), "residual", RESIDUAL_COLOUR),
            ] {
                rec.log_static(
                    path,
                    &SeriesLines::new()
                        .with_names([format!("{kind} {} ({})", ch.name, ch.unit)])
                        .with_colors([colour])
                        .with_widths([if kind == "model" { 1.5 } else { 1.0 }]),
                )?;
            }
        }
    }
    rec.flush_blocking()
        .map_err(|e| ViewerError::Flush(e.to_string()))?;
    for run in runs {
        if run.t_s.is_empty() {
            continue;
        }
        let t = time_columns(run.t_s).map_err(|e| match e {
            ViewerError::Invalid { field, reason } => {
                invalid(format!("run {}: {field}", run.id), reason)
            }
            other => other,
        })?;
        for ch in &run.channels {
            let residual: Vec<f64> = ch
                .measured
                .iter()
                .zip(ch.model)
                .map(|(a, b)| a - b)
                .collect();
            for (path, values) in [
                (measured_path(run.id, ch.name), ch.measured),
                (model_path(run.id, ch.name), ch.model),
                (residual_path(run.id, ch.name), residual.as_slice()),
            ] {
                let cols = Scalars::new(values.iter().copied())
                    .columns_of_unit_batches()?
                    .collect::<Vec<_>>();
                rec.send_columns(path, t.clone(), cols)?;
            }
        }
    }
    Ok(())
}

/// Write the runs to an `.rrd` file named `recording_name` inside (see [`log_overlay`]); the
/// file is complete when this returns.
pub fn write_overlay(
    path: &Path,
    recording_name: &str,
    runs: &[OverlayRun<'_>],
    blueprint: bool,
) -> Result<()> {
    validate(runs)?;
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_name(recording_name)
        .default_enabled(true)
        .save(path)?;
    log_overlay(&rec, runs, blueprint)?;
    rec.flush_blocking()
        .map_err(|e| ViewerError::Flush(e.to_string()))?;
    rec.finalize_deferred_sinks();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{read_rrd_f64_rows, read_rrd_summary};

    fn series(n: usize, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.005).collect();
        let y = t.iter().map(|&t| f(t)).collect();
        (t, y)
    }

    #[test]
    fn an_overlay_file_reads_back_with_measured_and_model_per_run_and_channel() {
        let (t1, h1) = series(50, |t| (2.0 * t).sin());
        let h1m: Vec<f64> = h1.iter().map(|v| 0.9 * v).collect();
        let a1: Vec<f64> = t1.iter().map(|t| t * 3.0).collect();
        let (t2, h2) = series(30, |t| -t);
        let runs = [
            OverlayRun {
                id: "r1",
                t_s: &t1,
                channels: vec![
                    OverlayChannel {
                        name: "h",
                        unit: "mm",
                        measured: &h1,
                        model: &h1m,
                    },
                    OverlayChannel {
                        name: "alpha",
                        unit: "deg",
                        measured: &a1,
                        model: &a1,
                    },
                ],
            },
            OverlayRun {
                id: "r2",
                t_s: &t2,
                channels: vec![OverlayChannel {
                    name: "h",
                    unit: "mm",
                    measured: &h2,
                    model: &h2,
                }],
            },
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("overlay.rrd");
        write_overlay(&path, "test campaign", &runs, true).unwrap();
        let s = read_rrd_summary(&path).unwrap();
        let mut temporal: Vec<(&str, usize)> = s
            .entities
            .iter()
            .filter(|(_, e)| e.temporal_rows > 0)
            .map(|(p, e)| (p.as_str(), e.temporal_rows))
            .collect();
        temporal.sort();
        assert_eq!(
            temporal,
            vec![
                ("runs/r1/measured/alpha", 50),
                ("runs/r1/measured/h", 50),
                ("runs/r1/model/alpha", 50),
                ("runs/r1/model/h", 50),
                ("runs/r1/residual/alpha", 50),
                ("runs/r1/residual/h", 50),
                ("runs/r2/measured/h", 30),
                ("runs/r2/model/h", 30),
                ("runs/r2/residual/h", 30),
            ]
        );
        // Issue 22: the residual is drawn (measured − model), and the tabs are named.
        let rows = read_rrd_f64_rows(&path, "runs/r1/residual/h", "Scalars:scalars").unwrap();
        assert_eq!(rows[10].1, vec![h1[10] - h1m[10]]);
        let e = &s.entities["runs/r1/model/h"];
        assert!(e.timelines.contains(TIMELINE_OVERLAY), "{:?}", e.timelines);
        assert_eq!(e.step_range, Some((0, 49)));
        assert!(e.static_rows > 0, "series style is static");
        assert_eq!(s.application_id.as_deref(), Some(APPLICATION_ID));
        assert!(s.has_blueprint && s.blueprint_activated);
        // Values come back as logged, in order.
        let rows = read_rrd_f64_rows(&path, "runs/r1/model/h", "Scalars:scalars").unwrap();
        assert_eq!(rows.len(), 50);
        for (i, (step, v)) in rows.iter().enumerate() {
            assert_eq!(*step, i as i64);
            assert_eq!(v, &vec![h1m[i]]);
        }
    }

    /// Issue 22: `diagnose --rrd` had no layout. The ladder layout has one named tab per run
    /// and one view per channel holding the measured series, the baseline's residual and
    /// every ladder model.
    #[test]
    fn a_ladder_file_has_one_named_tab_per_run_with_every_model_per_channel() {
        let (t, h) = series(40, |t| (3.0 * t).sin());
        let m0: Vec<f64> = h.iter().map(|v| 0.8 * v).collect();
        let m1: Vec<f64> = h.iter().map(|v| 0.95 * v).collect();
        let ch = |model| {
            vec![OverlayChannel {
                name: "h",
                unit: "mm",
                measured: &h,
                model,
            }]
        };
        let runs = [
            OverlayRun {
                id: "r1__baseline",
                t_s: &t,
                channels: ch(&m0[..]),
            },
            OverlayRun {
                id: "r1__wake",
                t_s: &t,
                channels: ch(&m1[..]),
            },
        ];
        let ladder = [LadderRun {
            run: "r1",
            models: vec![
                ("r1__baseline", "baseline"),
                ("r1__wake", "+ wake_shadowing"),
            ],
            channels: vec![("h", "mm")],
        }];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ladder.rrd");
        write_ladder_overlay(&path, "ladder", &runs, &ladder).unwrap();
        let s = read_rrd_summary(&path).unwrap();
        assert!(s.has_blueprint && s.blueprint_activated);
        for p in [
            "runs/r1__baseline/measured/h",
            "runs/r1__baseline/model/h",
            "runs/r1__baseline/residual/h",
            "runs/r1__wake/model/h",
        ] {
            assert!(
                s.entities.get(p).is_some_and(|e| e.temporal_rows == 40),
                "{p}"
            );
        }
        // One tab container and one view (per run × channel) in the layout.
        let views = s
            .blueprint_entities
            .iter()
            .filter(|e| e.starts_with("view/") && e.matches('/').count() == 1)
            .count();
        let containers = s
            .blueprint_entities
            .iter()
            .filter(|e| e.starts_with("container/"))
            .count();
        assert_eq!(views, 1, "{:?}", s.blueprint_entities);
        assert_eq!(
            containers, 2,
            "tabs and one grid: {:?}",
            s.blueprint_entities
        );
        // Issue 22: the SDK's default legend sat bottom left, over the troughs of a decay.
        let legends = s
            .blueprint_entities
            .iter()
            .filter(|e| e.starts_with("view/") && e.ends_with("/PlotLegend"))
            .count();
        assert_eq!(legends, 1, "{:?}", s.blueprint_entities);
        let layout = overlay_blueprint(&runs);
        assert_eq!(layout.legends.len(), 2, "one legend per run and channel");
    }

    #[test]
    fn mismatched_lengths_and_duplicates_are_refused_with_the_field() {
        let t = [0.0, 0.1, 0.2];
        let bad = [OverlayRun {
            id: "r1",
            t_s: &t,
            channels: vec![OverlayChannel {
                name: "h",
                unit: "mm",
                measured: &t,
                model: &t[..2],
            }],
        }];
        let e = validate(&bad).unwrap_err().to_string();
        assert!(
            e.contains("runs[0] (r1).channels[0] (h).model") && e.contains("2 values for 3"),
            "{e}"
        );
        let back = [0.0, 0.2, 0.1];
        let bad = [OverlayRun {
            id: "r1",
            t_s: &back,
            channels: vec![],
        }];
        let e = validate(&bad).unwrap_err().to_string();
        assert!(e.contains("t_s[2]"), "{e}");
        let ok = OverlayRun {
            id: "r1",
            t_s: &t,
            channels: vec![],
        };
        let e = validate(&[ok.clone(), ok]).unwrap_err().to_string();
        assert!(e.contains("appears twice"), "{e}");
    }
}
