//! Reading recordings back, complete or cut off.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::channels::*;
use crate::error::{RecorderError, Result};
use crate::frame::{Event, Frame};

/// How the readable data of a recording ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EndOfData {
    /// The file ends with its summary section and end magic.
    Complete,
    /// The file is cut off or damaged after the last readable chunk; `reason` is the MCAP
    /// library's message.
    Truncated {
        /// Why reading stopped.
        reason: String,
    },
}

/// One item of a recording.
// Nearly every item is a frame, so boxing it would only add an allocation per frame.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// The run header (`/scenario`).
    Header(ScenarioMsg),
    /// A complete frame (all its channels were readable).
    Frame(Frame),
    /// An event.
    Event(Event),
    /// The summary object.
    Summary(serde_json::Value),
}

#[derive(Default)]
struct Pending {
    step: u64,
    deck: Option<crate::frame::DeckSample>,
    lasers: Option<[f64; 4]>,
    derived: Option<crate::frame::DerivedSample>,
    flaps: Option<[crate::frame::FlapSample; 8]>,
}

/// Streams the records of a recording in file order; memory is about one chunk.
///
/// A cut-off file yields everything up to its last complete chunk and then ends;
/// [`RecordingReader::end`] tells which case occurred. A frame whose channels were split
/// by the cut is dropped.
pub struct RecordingReader<R: Read> {
    inner: mcap::io::MessageReader<R>,
    path: PathBuf,
    pending: Pending,
    end: Option<EndOfData>,
}

impl RecordingReader<BufReader<File>> {
    /// Opens a recording file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|source| RecorderError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self::from_reader(BufReader::new(file), path))
    }
}

fn decode<T: DeserializeOwned>(topic: &str, data: &[u8]) -> Result<T> {
    serde_json::from_slice(data).map_err(|source| RecorderError::Json {
        topic: topic.to_string(),
        source,
    })
}

/// Longest MCAP record the reader accepts (flutterlab writes chunks of
/// `RecorderOptions::chunk_size_bytes`, 256 KiB by default). Without a limit a damaged length
/// field overflowed inside the mcap crate (a panic in debug builds, an allocation of
/// ~8 EB that aborts the process in release; found by fuzzing, measurements/tests/corpus/mcap/).
/// A longer record ends the readable data like a cut-off file.
pub const MAX_RECORD_BYTES: usize = 64 << 20;

impl<R: Read> RecordingReader<R> {
    /// Reads from any byte source; `label` names it in errors.
    pub fn from_reader(r: R, label: impl AsRef<Path>) -> Self {
        Self {
            inner: mcap::io::MessageReader::new_with_options(
                r,
                mcap::sans_io::LinearReaderOptions::default()
                    .with_record_length_limit(MAX_RECORD_BYTES),
            ),
            path: label.as_ref().to_path_buf(),
            pending: Pending::default(),
            end: None,
        }
    }

    /// `None` while reading; after the iterator ended, whether the file was complete.
    pub fn end(&self) -> Option<&EndOfData> {
        self.end.as_ref()
    }

    /// The file or label being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn handle(&mut self, topic: &str, data: &[u8]) -> Result<Option<Record>> {
        let p = &mut self.pending;
        // A message of a later step discards a partial frame of an earlier one.
        let start = |p: &mut Pending, step: u64| {
            if p.step != step {
                *p = Pending {
                    step,
                    ..Pending::default()
                };
            }
        };
        Ok(match topic {
            TOPIC_SCENARIO => Some(Record::Header(decode(topic, data)?)),
            TOPIC_DECK => {
                let m: DeckMsg = decode(topic, data)?;
                start(p, m.step);
                p.deck = Some(m.data);
                None
            }
            TOPIC_LASERS => {
                let m: StampedLasers = decode(topic, data)?;
                start(p, m.step);
                let l = m.data;
                p.lasers = Some([l.L1_mm, l.L2_mm, l.L3_mm, l.L4_mm]);
                None
            }
            TOPIC_DERIVED => {
                let m: DerivedMsg = decode(topic, data)?;
                start(p, m.step);
                p.derived = Some(m.data);
                None
            }
            TOPIC_FLAPS => {
                let m: StampedFlaps = decode(topic, data)?;
                start(p, m.step);
                p.flaps = Some(m.data.to_array());
                None
            }
            TOPIC_WIND => {
                let m: WindMsg = decode(topic, data)?;
                let p = std::mem::take(&mut self.pending);
                match (p.step == m.step, p.deck, p.lasers, p.derived, p.flaps) {
                    (true, Some(deck), Some(lasers_mm), Some(derived), Some(flaps)) => {
                        Some(Record::Frame(Frame {
                            step: m.step,
                            deck,
                            lasers_mm,
                            derived,
                            flaps,
                            wind: m.data,
                        }))
                    }
                    _ => None,
                }
            }
            TOPIC_EVENTS => {
                let m: EventMsg = decode(topic, data)?;
                Some(Record::Event(m.event))
            }
            TOPIC_SUMMARY => Some(Record::Summary(decode(topic, data)?)),
            _ => None, // `/tf` and unknown channels
        })
    }
}

impl<R: Read> Iterator for RecordingReader<R> {
    type Item = Result<Record>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.end.is_some() {
            return None;
        }
        loop {
            // mcap 0.26.0 panics on some damaged files (an uncompressed chunk whose inner
            // record is longer than the chunk: "attempt to subtract with overflow" in its
            // sans_io/linear_reader.rs; found by fuzzing, measurements/tests/corpus/mcap/).
            // That ends the readable data like a cut-off file; the reader is not used again.
            let next = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                self.inner.next()
            })) {
                Ok(next) => next,
                Err(p) => {
                    let what = p
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    self.end = Some(EndOfData::Truncated {
                        reason: format!("damaged data (the MCAP library failed: {what})"),
                    });
                    return None;
                }
            };
            match next {
                None => {
                    self.end = Some(EndOfData::Complete);
                    return None;
                }
                Some(Err(e)) => {
                    self.end = Some(EndOfData::Truncated {
                        reason: e.to_string(),
                    });
                    return None;
                }
                Some(Ok(msg)) => {
                    let topic = msg.channel.topic.clone();
                    match self.handle(&topic, &msg.data) {
                        Ok(Some(r)) => return Some(Ok(r)),
                        Ok(None) => continue,
                        Err(e) => return Some(Err(e)),
                    }
                }
            }
        }
    }
}

/// A whole recording in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The run header.
    pub header: ScenarioMsg,
    /// All complete frames, in order.
    pub frames: Vec<Frame>,
    /// All events, in order.
    pub events: Vec<Event>,
    /// The summary, if one was written and is readable.
    pub summary: Option<serde_json::Value>,
    /// Whether the file was complete.
    pub end: EndOfData,
}

impl Recording {
    /// Time of a step in this recording, s.
    pub fn time_s(&self, step: u64) -> f64 {
        crate::frame::step_time_s(step, self.header.step_ns)
    }
}

/// Reads a whole recording (complete or truncated) into memory.
pub fn read_recording(path: impl AsRef<Path>) -> Result<Recording> {
    collect(RecordingReader::open(path)?)
}

/// Collects a reader into a [`Recording`].
pub fn collect<R: Read>(mut reader: RecordingReader<R>) -> Result<Recording> {
    let mut header = None;
    let mut frames = Vec::new();
    let mut events = Vec::new();
    let mut summary = None;
    for rec in reader.by_ref() {
        match rec? {
            Record::Header(h) => header = Some(h),
            Record::Frame(f) => frames.push(f),
            Record::Event(e) => events.push(e),
            Record::Summary(s) => summary = Some(s),
        }
    }
    let header = header.ok_or_else(|| RecorderError::MissingHeader {
        path: reader.path().to_path_buf(),
    })?;
    Ok(Recording {
        header,
        frames,
        events,
        summary,
        end: reader.end().cloned().unwrap_or(EndOfData::Complete),
    })
}

/// The frames of a recording as one column per signal (for the `analysis` crate).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Columns {
    /// Time of each frame, s.
    pub t_s: Vec<f64>,
    /// True heave, m.
    pub h_m: Vec<f64>,
    /// True pitch, rad.
    pub alpha_rad: Vec<f64>,
    /// True roll, rad.
    pub beta_rad: Vec<f64>,
    /// True heave rate, m/s.
    pub h_dot_m_s: Vec<f64>,
    /// True pitch rate, rad/s.
    pub alpha_dot_rad_s: Vec<f64>,
    /// True roll rate, rad/s.
    pub beta_dot_rad_s: Vec<f64>,
    /// Lasers L1..L4, mm.
    pub lasers_mm: [Vec<f64>; 4],
    /// Derived heave, m.
    pub derived_h_m: Vec<f64>,
    /// Derived pitch, rad.
    pub derived_alpha_rad: Vec<f64>,
    /// Derived roll, rad.
    pub derived_beta_rad: Vec<f64>,
    /// True flap angles, rad (order of [`crate::FLAP_NAMES`]).
    pub flap_angle_rad: [Vec<f64>; 8],
    /// Encoder flap angles, rad.
    pub flap_measured_angle_rad: [Vec<f64>; 8],
    /// True flap rates, rad/s.
    pub flap_rate_rad_s: [Vec<f64>; 8],
    /// Pitot wind, m/s.
    pub pitot_mps: Vec<f64>,
}

impl Recording {
    /// One column per signal, one row per frame.
    pub fn columns(&self) -> Columns {
        let mut c = Columns::default();
        for f in &self.frames {
            c.t_s.push(self.time_s(f.step));
            c.h_m.push(f.deck.h_m);
            c.alpha_rad.push(f.deck.alpha_rad);
            c.beta_rad.push(f.deck.beta_rad);
            c.h_dot_m_s.push(f.deck.h_dot_m_s);
            c.alpha_dot_rad_s.push(f.deck.alpha_dot_rad_s);
            c.beta_dot_rad_s.push(f.deck.beta_dot_rad_s);
            for i in 0..4 {
                c.lasers_mm[i].push(f.lasers_mm[i]);
            }
            c.derived_h_m.push(f.derived.h_m);
            c.derived_alpha_rad.push(f.derived.alpha_rad);
            c.derived_beta_rad.push(f.derived.beta_rad);
            for (i, fl) in f.flaps.iter().enumerate() {
                c.flap_angle_rad[i].push(fl.angle_rad);
                c.flap_measured_angle_rad[i].push(fl.measured_angle_rad);
                c.flap_rate_rad_s[i].push(fl.rate_rad_s);
            }
            c.pitot_mps.push(f.wind.pitot_mps);
        }
        c
    }

    /// The constant spacing of the frames in steps, if they are uniformly spaced (at least
    /// two frames).
    pub fn frame_interval_steps(&self) -> Option<u64> {
        let d = self.frames.get(1)?.step.checked_sub(self.frames[0].step)?;
        self.frames
            .windows(2)
            .all(|w| w[1].step.checked_sub(w[0].step) == Some(d))
            .then_some(d)
    }

    /// Index of the first frame at or after `step` (e.g. the release or control-trigger
    /// event's step, to start a metric window there).
    pub fn frame_index_at_or_after(&self, step: u64) -> Option<usize> {
        let i = self.frames.partition_point(|f| f.step < step);
        (i < self.frames.len()).then_some(i)
    }
}

/// What the `mcap` crate's own readers find in a recording: its indexed summary reader
/// (summary section, statistics, chunk indexes: present only in a finalized file) and its
/// linear message stream. A check independent of [`RecordingReader`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct McapCheck {
    /// The file has a readable summary section with statistics (it was finished).
    pub finalized: bool,
    /// Messages counted by the summary's statistics (0 without a summary).
    pub summary_message_count: u64,
    /// Chunk indexes in the summary.
    pub chunk_indexes: usize,
    /// Messages the linear stream read, per topic, before the end or the first error.
    pub streamed: std::collections::BTreeMap<String, u64>,
    /// The stream's error, if it stopped on one (a cut-off file).
    pub stream_error: Option<String>,
}

impl McapCheck {
    /// All messages the linear stream read.
    pub fn streamed_total(&self) -> u64 {
        self.streamed.values().sum()
    }
}

/// Read `path` with the `mcap` crate's summary reader and message stream.
pub fn mcap_check(path: impl AsRef<Path>) -> Result<McapCheck> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| RecorderError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut c = McapCheck::default();
    if let Ok(Some(s)) = mcap::Summary::read(&bytes)
        && let Some(st) = &s.stats
    {
        c.finalized = true;
        c.summary_message_count = st.message_count;
        c.chunk_indexes = s.chunk_indexes.len();
    }
    match mcap::MessageStream::new(&bytes) {
        Ok(stream) => {
            for m in stream {
                match m {
                    Ok(m) => *c.streamed.entry(m.channel.topic.clone()).or_default() += 1,
                    Err(e) => {
                        c.stream_error = Some(e.to_string());
                        break;
                    }
                }
            }
        }
        Err(e) => c.stream_error = Some(e.to_string()),
    }
    Ok(c)
}
