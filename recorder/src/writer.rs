//! The incremental, deterministic MCAP writer of a run.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use serde::Serialize;

use crate::channels::*;
use crate::error::{RecorderError, Result};
use crate::frame::{Event, EventKind, Frame, step_time_s};

/// Identifies a run; stored at the start of the recording (attachment, metadata record
/// and `/scenario` message).
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// Scenario name.
    pub scenario_name: String,
    /// Format of the scenario text (`ron`).
    pub scenario_format: String,
    /// Scenario file text, verbatim.
    pub scenario_text: String,
    /// Duration of one engine step, ns: every message's time is `step × step_ns`.
    pub step_ns: u64,
}

/// Writer options.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderOptions {
    /// Target uncompressed chunk size, bytes. A file cut off before `finish` loses at most
    /// the chunk being filled; memory use is about one chunk.
    pub chunk_size_bytes: u64,
    /// Compress chunks with zstd (single-threaded, so the bytes are reproducible).
    pub zstd: bool,
    /// Write the `foxglove.FrameTransform` deck pose on `/tf`.
    pub frame_transform: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            chunk_size_bytes: 256 * 1024,
            zstd: true,
            frame_transform: true,
        }
    }
}

/// Counts returned by [`Recorder::finish`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecordingStats {
    /// MCAP messages written (all channels).
    pub messages: u64,
    /// Frames written.
    pub frames: u64,
    /// Events written.
    pub events: u64,
    /// Whether a summary was written.
    pub summary: bool,
}

struct Channels {
    scenario: u16,
    deck: u16,
    lasers: u16,
    derived: u16,
    flaps: u16,
    tf: u16,
    wind: u16,
    events: u16,
    summary: u16,
}

/// An MCAP recording being written.
///
/// Messages are written as they come, in chunks of about
/// [`RecorderOptions::chunk_size_bytes`]; nothing grows with the run length except the
/// per-chunk index (a few dozen bytes per chunk). Call [`Recorder::finish`] (or
/// [`Recorder::abort`]) and handle its error; if the recorder is dropped unfinished it
/// writes an `abort` event and tries to finish, ignoring errors.
pub struct Recorder<W: Write + Seek = BufWriter<File>> {
    writer: Option<mcap::Writer<W>>,
    path: PathBuf,
    channels: Channels,
    step_ns: u64,
    last_step: u64,
    frame_transform: bool,
    stats: RecordingStats,
    sequence: u32,
    buf: Vec<u8>,
    /// The first I/O or MCAP error: after it nothing more is written.
    failed: Option<String>,
}

impl Recorder<BufWriter<File>> {
    /// Creates (truncates) the file at `path` and writes the run header.
    pub fn create(
        path: impl AsRef<Path>,
        info: &RunInfo,
        options: &RecorderOptions,
    ) -> Result<Self> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| RecorderError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_writer(BufWriter::new(file), path, info, options)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Records into any seekable writer; `label` names it in errors.
    pub fn from_writer(
        w: W,
        label: impl AsRef<Path>,
        info: &RunInfo,
        options: &RecorderOptions,
    ) -> Result<Self> {
        let path = label.as_ref().to_path_buf();
        if info.step_ns == 0 {
            return Err(RecorderError::ZeroStep);
        }
        let mcap_err = |source| RecorderError::Mcap {
            path: path.clone(),
            source,
        };
        let opts = mcap::WriteOptions::new()
            .profile("")
            .library(format!("flutterlab-recorder {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(options.chunk_size_bytes.max(1)))
            .compression(options.zstd.then_some(mcap::Compression::Zstd))
            .compression_threads(0);
        let mut writer = opts.create(w).map_err(mcap_err)?;

        let mut ids = BTreeMap::new();
        for spec in channel_specs() {
            let schema = serde_json::to_vec(&spec.schema).expect("schemas are valid JSON");
            let sid = writer
                .add_schema(spec.schema_name, "jsonschema", &schema)
                .map_err(mcap_err)?;
            let cid = writer
                .add_channel(sid, spec.topic, "json", &BTreeMap::new())
                .map_err(mcap_err)?;
            ids.insert(spec.topic, cid);
        }
        let channels = Channels {
            scenario: ids[TOPIC_SCENARIO],
            deck: ids[TOPIC_DECK],
            lasers: ids[TOPIC_LASERS],
            derived: ids[TOPIC_DERIVED],
            flaps: ids[TOPIC_FLAPS],
            tf: ids[TOPIC_TF],
            wind: ids[TOPIC_WIND],
            events: ids[TOPIC_EVENTS],
            summary: ids[TOPIC_SUMMARY],
        };

        // Scenario as an attachment and a metadata record (for MCAP tools), times fixed at 0
        // so the bytes do not depend on the wall clock.
        writer
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: format!("scenario.{}", info.scenario_format),
                media_type: "text/plain".into(),
                data: info.scenario_text.as_bytes().into(),
            })
            .map_err(mcap_err)?;
        let mut meta = BTreeMap::new();
        meta.insert("scenario_name".to_string(), info.scenario_name.clone());
        meta.insert("step_ns".to_string(), info.step_ns.to_string());
        meta.insert(
            "recorder_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        );
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "flutterlab.run".into(),
                metadata: meta,
            })
            .map_err(mcap_err)?;

        let mut rec = Self {
            writer: Some(writer),
            path,
            channels,
            step_ns: info.step_ns,
            last_step: 0,
            frame_transform: options.frame_transform,
            stats: RecordingStats::default(),
            sequence: 0,
            buf: Vec::with_capacity(4096),
            failed: None,
        };
        let header = ScenarioMsg {
            name: info.scenario_name.clone(),
            format: info.scenario_format.clone(),
            text: info.scenario_text.clone(),
            step_ns: info.step_ns,
            recorder_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        rec.put(rec.channels.scenario, TOPIC_SCENARIO, 0, &header)?;
        // Close the first chunk at once so the header survives any later cut.
        rec.flush()?;
        Ok(rec)
    }

    /// Duration of one step, ns.
    pub fn step_ns(&self) -> u64 {
        self.step_ns
    }

    fn time_ns(&self, step: u64) -> Result<u64> {
        step.checked_mul(self.step_ns)
            .ok_or(RecorderError::TimeOverflow {
                step,
                step_ns: self.step_ns,
            })
    }

    fn check_step(&mut self, step: u64) -> Result<u64> {
        if step < self.last_step {
            return Err(RecorderError::StepWentBackwards {
                step,
                last_step: self.last_step,
            });
        }
        let t = self.time_ns(step)?;
        self.last_step = step;
        Ok(t)
    }

    fn put<T: Serialize>(
        &mut self,
        channel_id: u16,
        topic: &str,
        time_ns: u64,
        body: &T,
    ) -> Result<()> {
        self.usable()?;
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, body).map_err(|source| RecorderError::Json {
            topic: topic.to_string(),
            source,
        })?;
        let writer = self
            .writer
            .as_mut()
            .expect("the writer is present until finish consumes the recorder");
        let res = writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id,
                    sequence: self.sequence,
                    log_time: time_ns,
                    publish_time: time_ns,
                },
                &self.buf,
            )
            .map_err(|source| RecorderError::Mcap {
                path: self.path.clone(),
                source,
            });
        self.mark(res)?;
        self.sequence = self.sequence.wrapping_add(1);
        self.stats.messages += 1;
        Ok(())
    }

    /// Writes one frame: `/deck/state`, `/sensors/lasers`, `/sensors/derived`, `/flaps`,
    /// `/tf` (if enabled) and `/wind`, all at `frame.step × step_ns`.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<()> {
        let t_ns = self.check_step(frame.step)?;
        let step = frame.step;
        let t_s = step_time_s(step, self.step_ns);
        let c = (
            self.channels.deck,
            self.channels.lasers,
            self.channels.derived,
            self.channels.flaps,
            self.channels.tf,
            self.channels.wind,
        );
        self.put(
            c.0,
            TOPIC_DECK,
            t_ns,
            &Stamped {
                step,
                t_s,
                data: frame.deck,
            },
        )?;
        let l = frame.lasers_mm;
        let lasers = LasersMsg {
            L1_mm: l[0],
            L2_mm: l[1],
            L3_mm: l[2],
            L4_mm: l[3],
        };
        self.put(
            c.1,
            TOPIC_LASERS,
            t_ns,
            &Stamped {
                step,
                t_s,
                data: lasers,
            },
        )?;
        self.put(
            c.2,
            TOPIC_DERIVED,
            t_ns,
            &Stamped {
                step,
                t_s,
                data: frame.derived,
            },
        )?;
        let flaps = FlapsMsg::from_array(&frame.flaps);
        self.put(
            c.3,
            TOPIC_FLAPS,
            t_ns,
            &Stamped {
                step,
                t_s,
                data: flaps,
            },
        )?;
        if self.frame_transform {
            self.put(
                c.4,
                TOPIC_TF,
                t_ns,
                &FrameTransformMsg::from_deck(&frame.deck, t_ns),
            )?;
        }
        self.put(
            c.5,
            TOPIC_WIND,
            t_ns,
            &Stamped {
                step,
                t_s,
                data: frame.wind,
            },
        )?;
        self.stats.frames += 1;
        Ok(())
    }

    /// Writes a run event at `step`.
    pub fn write_event(
        &mut self,
        step: u64,
        kind: EventKind,
        text: impl Into<String>,
    ) -> Result<()> {
        let t_ns = self.check_step(step)?;
        let msg = EventMsg {
            t_s: step_time_s(step, self.step_ns),
            event: Event {
                step,
                kind,
                text: text.into(),
            },
        };
        self.put(self.channels.events, TOPIC_EVENTS, t_ns, &msg)?;
        self.stats.events += 1;
        // Events are rare and matter most in runs that end badly: close the chunk so the
        // event is on disk even if the process dies next.
        self.flush()
    }

    /// Closes the current chunk and flushes it to the underlying writer, so that everything
    /// written so far is readable even if the file is cut off later.
    pub fn flush(&mut self) -> Result<()> {
        self.usable()?;
        let writer = self
            .writer
            .as_mut()
            .expect("the writer is present until finish consumes the recorder");
        let res = writer.flush().map_err(|source| RecorderError::Mcap {
            path: self.path.clone(),
            source,
        });
        self.mark(res)
    }

    /// The first write error, if one occurred (nothing is written after it).
    pub fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    fn usable(&self) -> Result<()> {
        match &self.failed {
            Some(first) => Err(RecorderError::AfterFailure {
                path: self.path.clone(),
                first: first.clone(),
            }),
            None => Ok(()),
        }
    }

    /// Remember the first I/O or MCAP error.
    fn mark<T>(&mut self, r: Result<T>) -> Result<T> {
        if let Err(e @ (RecorderError::Io { .. } | RecorderError::Mcap { .. })) = &r
            && self.failed.is_none()
        {
            self.failed = Some(smartbridge::chain_text(e));
        }
        r
    }

    /// Writes the end-of-run summary (any value serializing to a JSON object) at the latest
    /// step written so far.
    pub fn write_summary<T: Serialize>(&mut self, summary: &T) -> Result<()> {
        let value = serde_json::to_value(summary).map_err(|source| RecorderError::Json {
            topic: TOPIC_SUMMARY.to_string(),
            source,
        })?;
        if !value.is_object() {
            let found = match value {
                serde_json::Value::Null => "null",
                serde_json::Value::Bool(_) => "bool",
                serde_json::Value::Number(_) => "number",
                serde_json::Value::String(_) => "string",
                serde_json::Value::Array(_) => "array",
                serde_json::Value::Object(_) => unreachable!(),
            };
            return Err(RecorderError::SummaryNotObject { found });
        }
        let t_ns = self.time_ns(self.last_step)?;
        self.put(self.channels.summary, TOPIC_SUMMARY, t_ns, &value)?;
        self.stats.summary = true;
        Ok(())
    }

    /// Ends the file (last chunk, summary section, footer), flushes it and returns the
    /// counts. Errors name the file.
    pub fn finish(mut self) -> Result<RecordingStats> {
        self.finish_inner().map(|(stats, _)| stats)
    }

    /// Like [`Recorder::finish`] but hands back the underlying writer (in-memory tests).
    pub fn finish_into_inner(mut self) -> Result<(RecordingStats, W)> {
        self.finish_inner()
    }

    /// Writes an `abort` event with `reason` at `step` (or the last step if earlier) and
    /// finishes the file.
    pub fn abort(mut self, step: u64, reason: impl Into<String>) -> Result<RecordingStats> {
        let step = step.max(self.last_step);
        self.write_event(step, EventKind::Abort, reason)?;
        self.finish()
    }

    fn finish_inner(&mut self) -> Result<(RecordingStats, W)> {
        let r = self.finish_writer();
        let r = self.mark(r);
        if r.is_err() {
            // A failed finish wrote part of the summary section at most; write no more.
            if let Some(w) = self.writer.take() {
                drop(w.into_inner());
            }
        }
        r
    }

    fn finish_writer(&mut self) -> Result<(RecordingStats, W)> {
        self.usable()?;
        let mcap_err = |source| RecorderError::Mcap {
            path: self.path.clone(),
            source,
        };
        let writer = self
            .writer
            .as_mut()
            .expect("the writer is present until finish consumes the recorder");
        writer.finish().map_err(mcap_err)?;
        let writer = self.writer.take().expect("present (above)");
        let mut inner = writer.into_inner();
        inner.flush().map_err(|source| RecorderError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok((self.stats, inner))
    }
}

impl<W: Write + Seek> Drop for Recorder<W> {
    fn drop(&mut self) {
        if self.failed.is_some() {
            // Write nothing after a failure (mcap's own Drop would try to finish).
            if let Some(w) = self.writer.take() {
                drop(w.into_inner());
            }
        } else if self.writer.is_some() {
            let step = self.last_step;
            let _ = self.write_event(step, EventKind::Abort, "recorder dropped without finish()");
            let _ = self.finish_inner();
        }
    }
}
