//! recorder: deterministic, incremental MCAP recordings of flutterlab runs, their reader,
//! and the rig-style CSV export.
//!
//! - [`Recorder`] writes a run: the run header ([`RunInfo`], scenario text) first, then one
//!   [`Frame`] per recording tick, [`Event`]s and one summary object; every message's MCAP
//!   log and publish time is `step × step_ns` (no wall clock), so the same run gives the
//!   same bytes. Channels and their fields: see `channels` and recorder/README.md.
//! - [`RecordingReader`] streams a recording back (also one cut off before `finish`);
//!   [`read_recording`] collects it.
//! - [`export_rig_csv`] writes the rig's measurement table ([`RIG_CSV_COLUMNS`]).
//!
//! The crate takes plain data and depends on no other workspace crate.

#![warn(missing_docs)]

pub mod channels;
mod csv_export;
mod error;
mod frame;
mod reader;
mod writer;

pub use channels::ScenarioMsg;
pub use csv_export::{
    CsvExport, RIG_CSV_COLUMNS, RigRow, export_from_reader, export_rig_csv, read_rig_csv,
    write_rig_csv,
};
pub use error::{RecorderError, Result};
pub use frame::{
    DeckSample, DerivedSample, Event, EventKind, FLAP_NAMES, FlapSample, Frame, WindSample,
    step_time_s,
};
pub use reader::{
    Columns, EndOfData, McapCheck, Record, Recording, RecordingReader, collect, mcap_check,
    read_recording,
};
pub use writer::{Recorder, RecorderOptions, RecordingStats, RunInfo};
