//! Measured runs in: the rig's CSV table and flutterlab's own MCAP recordings read into one
//! [`Measurement`] (short sample losses repaired and reported, long ones refused), the rig's
//! processing ([`process`]: Eq 5.2, bias removal, zero-phase filtered rates) and campaign
//! manifests ([`campaign`]) that list runs with their conditions.
//!
//! Simulated frames go through the same path ([`Measurement::from_frames`] then
//! [`process`]), so model and experiment are compared through one sensor and processing
//! chain. Format and conventions: `docs/measurements.md`, `docs/conventions.md`.

#![warn(missing_docs)]

pub mod campaign;
pub mod error;
pub mod measurement;
pub mod process;
pub mod rig_csv;

use std::path::Path;

pub use campaign::{Campaign, CampaignRun, ControlCase, LoadedCampaign, RunDefaults, StartState};
pub use error::{MeasurementError, Result};
pub use measurement::{Gap, Measurement, ReadOptions, Repairs};
pub use process::{BiasMode, Positions, ProcessOptions, Processed, positions, process};
pub use rig_csv::{read_rig_csv, read_rig_csv_from, write_rig_csv, write_rig_csv_to};

/// Reads a measurement: a `.csv` rig table or a `.mcap` flutterlab recording (by the
/// extension, case-insensitive).
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Measurement> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("csv") => read_rig_csv(path, opts),
        Some("mcap") => read_mcap(path, opts),
        _ => Err(MeasurementError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Reads a flutterlab recording: its frames' lasers, encoder angles and pitot wind. A
/// cut-off recording is accepted with a note in the repairs.
pub fn read_mcap(path: &Path, opts: &ReadOptions) -> Result<Measurement> {
    let file = std::fs::File::open(path).map_err(|source| MeasurementError::Io {
        path: path.to_path_buf(),
        what: "cannot open",
        source,
    })?;
    read_mcap_from(std::io::BufReader::new(file), path, opts)
}

/// [`read_mcap`] from any reader; `path` names it in messages.
pub fn read_mcap_from<R: std::io::Read>(
    r: R,
    path: &Path,
    opts: &ReadOptions,
) -> Result<Measurement> {
    let reader = recorder::RecordingReader::from_reader(r, path);
    let rec = recorder::collect(reader).map_err(|source| MeasurementError::Recording {
        path: path.to_path_buf(),
        source,
    })?;
    if rec.frames.is_empty() {
        return Err(MeasurementError::data(
            path,
            None,
            None,
            "the recording holds no complete frame",
        ));
    }
    let mut m = Measurement::from_frames_named(&rec.frames, rec.header.step_ns, path, opts)?;
    if let recorder::EndOfData::Truncated { reason } = &rec.end {
        m.repairs.notes.push(format!(
            "incomplete recording: read {} frames up to t = {} s, then: {reason}",
            rec.frames.len(),
            m.t_s.last().copied().unwrap_or(0.0)
        ));
    }
    Ok(m)
}
