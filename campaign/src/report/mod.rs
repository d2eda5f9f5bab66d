//! The compare report for people: one self-contained HTML file with inline SVG plots
//! ([`write_html`]), and measured against model traces side by side in Rerun
//! ([`write_rrd`]). The JSON for machines is the [`CompareReport`] itself (serde).
//!
//! - [`plots`]: the report's plots on plain data (time overlays, residuals, V–g, residual
//!   spectra, the fit map), each an `<svg>` element drawn by [`crate::plot`].
//! - [`html`]: the page: findings with their evidence first, then the heat map, the flutter
//!   table, V–g plots, per-run overlays (collapsible), residual spectra, whiteness and
//!   cross-correlation, equation-error residuals and modal estimates, built with `maud`, which
//!   escapes every text it is given (the plots' SVG is inserted as it is); the
//!   bytes depend only on the report (no date, no absolute path), so writing twice gives the
//!   same file.
//!
//! Display units: heave in mm, angles in degrees (the report stores m and rad,
//! [`display_unit`]).

pub mod html;
pub mod plots;

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::compare::{CompareOptions, CompareReport, compare};

pub use html::{render_html, write_html};

/// What can go wrong while drawing or writing a report.
#[derive(Debug, Error)]
pub enum ReportError {
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// Input data do not fit together (e.g. a series shorter than its times); names the field.
    #[error("invalid {field}: {reason}")]
    Invalid {
        /// Which data.
        field: String,
        /// Why.
        reason: String,
    },
    /// Writing the file failed (the I/O error is the source).
    #[error("writing {path}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// Writing the Rerun overlay failed.
    #[cfg(feature = "viewer")]
    #[error(transparent)]
    Viewer(#[from] viewer::ViewerError),
    /// A Rerun overlay was asked of a build without the `viewer` feature.
    #[error("{path}: this build has no Rerun support (the `viewer` cargo feature)")]
    NoViewer {
        /// The .rrd that was asked for.
        path: String,
    },
}

/// Result with [`ReportError`].
pub type Result<T> = std::result::Result<T, ReportError>;

/// The unit a stored unit is shown in and the factor to it: `m` → mm (1000), `rad` → deg
/// (180/π), anything else unchanged.
pub fn display_unit(unit: &str) -> (String, f64) {
    match unit {
        "m" => ("mm".into(), 1e3),
        "rad" => ("deg".into(), 180.0 / std::f64::consts::PI),
        other => (other.into(), 1.0),
    }
}

/// A channel in display units: name, unit, measured, model.
#[cfg(feature = "viewer")]
type ScaledChannel = (String, String, Vec<f64>, Vec<f64>);

/// Write the report's measured and model series to an `.rrd` file: per run
/// `runs/<id>/measured/<channel>` and `runs/<id>/model/<channel>` in display units
/// ([`display_unit`]), on the `time` timeline (see [`viewer::overlay`]), with a layout of one
/// tab per run when `blueprint` is set; the channels the HTML report draws
/// ([`crate::compare::RunComparison::draws_channel`]).
#[cfg(feature = "viewer")]
pub fn write_rrd(report: &CompareReport, path: &Path, blueprint: bool) -> Result<()> {
    let mut scaled: Vec<Vec<ScaledChannel>> = Vec::new();
    for (r, run) in report.runs.iter().enumerate() {
        let s = &run.series;
        let mut chans = Vec::new();
        for (k, name) in report.channels.iter().enumerate() {
            let (Some(meas), Some(model)) = (s.measured.get(k), s.model.get(k)) else {
                return Err(ReportError::Invalid {
                    field: format!("runs[{r}] ({}).series", run.id),
                    reason: format!("no measured/model series for channel {name}"),
                });
            };
            if !run.draws_channel(k, name) {
                continue;
            }
            let unit = report
                .channel_units
                .get(k)
                .map(String::as_str)
                .unwrap_or("");
            let (u, f) = display_unit(unit);
            chans.push((
                name.clone(),
                u,
                meas.iter().map(|v| v * f).collect(),
                model.iter().map(|v| v * f).collect(),
            ));
        }
        scaled.push(chans);
    }
    let runs: Vec<viewer::overlay::OverlayRun<'_>> = report
        .runs
        .iter()
        .zip(&scaled)
        .map(|(run, chans)| viewer::overlay::OverlayRun {
            id: &run.id,
            t_s: &run.series.t_s,
            channels: chans
                .iter()
                .map(|(name, unit, m, y)| viewer::overlay::OverlayChannel {
                    name,
                    unit,
                    measured: m,
                    model: y,
                })
                .collect(),
        })
        .collect();
    viewer::overlay::write_overlay(path, &report.campaign, &runs, blueprint)?;
    Ok(())
}

/// Without the `viewer` feature: the error that says so.
#[cfg(not(feature = "viewer"))]
pub fn write_rrd(_report: &CompareReport, path: &Path, _blueprint: bool) -> Result<()> {
    Err(ReportError::NoViewer {
        path: path.display().to_string(),
    })
}

/// Where `flutterlab compare` writes.
#[derive(Debug, Clone, Default)]
pub struct CliOutputs {
    /// `--report DIR`: `DIR/report.json` (and the HTML report).
    pub report_dir: Option<PathBuf>,
    /// `--rrd FILE`: measured and model traces in Rerun.
    pub rrd: Option<PathBuf>,
    /// `--json`: the report's JSON on stdout.
    pub json: bool,
}

/// `flutterlab compare <campaign.ron> [--report DIR] [--rrd FILE] [--json]`.
pub fn cli(manifest: &Path, out: &CliOutputs) -> crate::Result<CompareReport> {
    use crate::io_error;
    let opts = CompareOptions {
        progress: true,
        ..Default::default()
    };
    let report = compare(manifest, &opts)?;
    // Repairs of the data (filled gaps, dropped cut-off lines) belong on the console too.
    for r in report.runs.iter().filter(|r| !r.repairs.is_empty()) {
        eprintln!("run {} ({}): repaired: {}", r.id, r.data, r.repairs);
    }
    if let Some(dir) = &out.report_dir {
        std::fs::create_dir_all(dir).map_err(io_error("creating", dir))?;
        let p = dir.join("report.json");
        std::fs::write(&p, serde_json::to_string(&report)?).map_err(io_error("writing", &p))?;
        let html = dir.join("report.html");
        write_html(&report, &html)?;
        eprintln!("wrote {} and {}", p.display(), html.display());
    }
    if let Some(rrd) = &out.rrd {
        write_rrd(&report, rrd, true)?;
        eprintln!("wrote {}", rrd.display());
    }
    if out.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.to_text());
    }
    Ok(report)
}
