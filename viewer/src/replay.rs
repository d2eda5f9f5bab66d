//! Replaying a flutterlab MCAP recording into Rerun (streaming: about one MCAP chunk and one
//! viewer batch in memory). The same [`Viewer`] a live run uses, fed from the file.

use std::path::Path;

use recorder::{Record, RecordingReader, RunInfo};

use crate::error::{Result, ViewerError};
use crate::geometry::DeckGeometry;
use crate::stream::{Sink, Viewer, ViewerOptions};

/// What a replay sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReplayStats {
    /// Frames sent.
    pub frames: u64,
    /// Events sent.
    pub events: u64,
    /// Whether the MCAP file was complete (not cut off).
    pub complete: bool,
}

/// Stream the MCAP recording `mcap` (written by `recorder::Recorder`) to `sink`.
pub fn replay_recording(
    mcap: &Path,
    sink: &Sink,
    geometry: &DeckGeometry,
    opts: &ViewerOptions,
) -> Result<ReplayStats> {
    let err = |reason: String| ViewerError::Read {
        path: mcap.display().to_string(),
        reason,
    };
    let mut reader = RecordingReader::open(mcap).map_err(|e| err(smartbridge::chain_text(&e)))?;
    let mut viewer: Option<Viewer> = None;
    let mut stats = ReplayStats::default();
    for rec in reader.by_ref() {
        match rec.map_err(|e| err(smartbridge::chain_text(&e)))? {
            Record::Header(h) => {
                if viewer.is_none() {
                    let info = RunInfo {
                        scenario_name: h.name,
                        scenario_format: h.format,
                        scenario_text: h.text,
                        step_ns: h.step_ns,
                    };
                    viewer = Some(Viewer::open(sink, &info, geometry, opts)?);
                }
            }
            Record::Frame(f) => {
                let v = viewer
                    .as_mut()
                    .ok_or_else(|| err("a frame before the run header".into()))?;
                v.frame(&f)?;
                stats.frames += 1;
            }
            Record::Event(e) => {
                let v = viewer
                    .as_mut()
                    .ok_or_else(|| err("an event before the run header".into()))?;
                v.event(e.step, e.kind, &e.text)?;
                stats.events += 1;
            }
            Record::Summary(_) => {}
        }
    }
    stats.complete = matches!(reader.end(), Some(recorder::EndOfData::Complete));
    viewer
        .ok_or_else(|| err("no run header (not a flutterlab recording?)".into()))?
        .finish()?;
    Ok(stats)
}
