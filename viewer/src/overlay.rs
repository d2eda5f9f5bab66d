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

use crate::error::{Result, ViewerError, invalid};
use crate::stream::{APPLICATION_ID, TIMELINE_STEP};

/// Name of the overlay's duration timeline (the sample's time).
pub const TIMELINE_OVERLAY: &str = "time";

/// Colour of the measured series (RGBA).
pub const MEASURED_COLOUR: [u8; 4] = [200, 200, 200, 255];
/// Colour of the model series (RGBA).
pub const MODEL_COLOUR: [u8; 4] = [255, 150, 40, 255];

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
/// measured and model together), on the [`TIMELINE_OVERLAY`] timeline.
pub fn overlay_blueprint(runs: &[OverlayRun<'_>]) -> Blueprint {
    let tabs: Vec<ContainerLike> = runs
        .iter()
        .map(|run| {
            let views: Vec<ContainerLike> = run
                .channels
                .iter()
                .map(|ch| {
                    TimeSeriesView::new(format!("{} {} ({})", run.id, ch.name, ch.unit))
                        .with_origin(EntityPath::new(vec![
                            EntityPathPart::new("runs"),
                            EntityPathPart::new(run.id),
                        ]))
                        .with_contents([
                            format!("+ {}", measured_path(run.id, ch.name)),
                            format!("+ {}", model_path(run.id, ch.name)),
                        ])
                        .into()
                })
                .collect();
            Grid::new(views).with_grid_columns(3).into()
        })
        .collect();
    Blueprint::new(Tabs::new(tabs))
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_timeline(TIMELINE_OVERLAY))
}

/// Log the runs to a recording stream (styles static, values as columns), and the layout when
/// `blueprint` is set. Validates first ([`validate`]).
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
            for (path, values) in [
                (measured_path(run.id, ch.name), ch.measured),
                (model_path(run.id, ch.name), ch.model),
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
                ("runs/r2/measured/h", 30),
                ("runs/r2/model/h", 30),
            ]
        );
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
