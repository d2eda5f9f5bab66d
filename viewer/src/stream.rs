//! [`Viewer`]: streams a run's frames and events to a Rerun recording stream.
//!
//! Frames are buffered (`batch_frames` of them, default 100 = 0.5 s at the 200 Hz recording
//! rate) and then sent column-wise (`send_columns`, one chunk per entity), so logging costs
//! little per frame and memory stays bounded by one batch whatever the run's length. Every
//! row carries two timelines computed from the frame's integer step: `sim_time` (a duration,
//! `step × step_ns` ns) and `step` (a sequence). Because `send_columns` carries its own time
//! columns, nothing depends on the stream's per-thread time context.

use std::path::PathBuf;

use recorder::{EventKind, FLAP_NAMES, Frame, RunInfo};
use rerun::external::re_build_info::CrateVersion;
use rerun::log::TimeColumn;
use rerun::{
    Arrows3D, Boxes3D, Color, FillMode, LineStrips3D, Points3D, RecordingStream,
    RecordingStreamBuilder, Scalars, SerializedComponentColumn, SeriesLines, SeriesPoints,
    TextDocument, TextLog, Transform3D, ViewCoordinates,
};
use serde::{Deserialize, Serialize};

use crate::error::{Result, ViewerError, invalid};
use crate::geometry::{DeckGeometry, N_SECTIONS, deck_rotation, flap_rotation, to_rerun};
use crate::paths::{self, TIMELINE_STEP, TIMELINE_TIME};

/// Application id of the recordings.
pub const APPLICATION_ID: &str = "flutterlab";

/// Version of the Rerun SDK this crate is built with: install the viewer of the same version
/// (`pip install rerun-sdk==<this>`).
pub fn rerun_sdk_version() -> String {
    CrateVersion::LOCAL.to_string()
}

/// Where the stream goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// Write an `.rrd` file (open it later with `rerun FILE.rrd`).
    Save(PathBuf),
    /// Spawn a viewer (the `rerun` binary on the PATH) and stream to it.
    Spawn,
    /// Connect to a running viewer: `host:port` (e.g. `127.0.0.1:9876`) or a full
    /// `rerun+http://host:port/proxy` URL.
    Connect(String),
}

/// The gRPC URL of a `--connect` address: `host:port` → `rerun+http://host:port/proxy`; a
/// full URL is kept.
pub fn connect_url(addr: &str) -> String {
    if addr.contains("://") {
        addr.to_string()
    } else {
        format!("rerun+http://{addr}/proxy")
    }
}

/// Display options (no physics here).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViewerOptions {
    /// Frames buffered before they are sent as columns (≥ 1). Larger is cheaper, smaller is
    /// more live; 100 = 0.5 s at 200 Hz.
    pub batch_frames: usize,
    /// Exaggeration of the deck's displacement (h, α, β and the laser spots) in the 3-D view
    /// only; 1 = true scale. The time series are never scaled.
    pub motion_scale: f64,
    /// Length of a wind arrow per unit wind speed, m per (m/s).
    pub wind_arrow_m_per_mps: f64,
    /// Height of the drawn laser heads above the deck, m (drawing only).
    pub laser_head_height_m: f64,
    /// Send the default layout (blueprint) at the start.
    pub blueprint: bool,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        Self {
            batch_frames: 100,
            motion_scale: 1.0,
            wind_arrow_m_per_mps: 0.03,
            laser_head_height_m: 0.35,
            blueprint: true,
        }
    }
}

impl ViewerOptions {
    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.batch_frames == 0 {
            return Err(invalid("batch_frames", "must be at least 1"));
        }
        for (n, v) in [
            ("motion_scale", self.motion_scale),
            ("wind_arrow_m_per_mps", self.wind_arrow_m_per_mps),
            ("laser_head_height_m", self.laser_head_height_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(n, format!("must be positive and finite, got {v}")));
            }
        }
        Ok(())
    }
}

/// Colours (RGBA).
mod colour {
    pub const DECK: [u8; 4] = [150, 160, 175, 255];
    pub const REST: [u8; 4] = [120, 120, 120, 160];
    pub const SUPPORT: [u8; 4] = [110, 110, 110, 255];
    pub const LEADING: [u8; 4] = [230, 120, 40, 255];
    pub const TRAILING: [u8; 4] = [60, 140, 230, 255];
    pub const SETPOINT: [u8; 4] = [255, 255, 255, 140];
    pub const SETPOINT_SERIES: [u8; 4] = [210, 210, 210, 255];
    pub const LASER: [u8; 4] = [235, 40, 40, 255];
    pub const WIND: [u8; 4] = [90, 200, 120, 255];
    pub const TRUE: [u8; 4] = [80, 160, 255, 255];
    pub const DERIVED: [u8; 4] = [255, 170, 60, 255];
    /// Eight distinguishable series colours (l1..l4 warm, t1..t4 cool).
    pub const FLAPS: [[u8; 4]; 8] = [
        [255, 120, 60, 255],
        [240, 180, 40, 255],
        [220, 90, 140, 255],
        [200, 60, 60, 255],
        [70, 150, 255, 255],
        [60, 200, 200, 255],
        [130, 110, 240, 255],
        [100, 200, 110, 255],
    ];
    pub const LASERS: [[u8; 4]; 4] = [
        [255, 90, 90, 255],
        [255, 170, 60, 255],
        [90, 200, 255, 255],
        [150, 120, 255, 255],
    ];
    pub const WIND_SERIES: [[u8; 4]; 6] = [
        [200, 200, 200, 255],
        [255, 255, 120, 255],
        [255, 120, 60, 255],
        [240, 180, 40, 255],
        [70, 150, 255, 255],
        [100, 200, 110, 255],
    ];
}

/// Streams one run to Rerun. Call [`Viewer::frame`] at every recording tick and
/// [`Viewer::event`] for each event, from the stepping thread, then [`Viewer::finish`].
pub struct Viewer {
    rec: RecordingStream,
    geometry: DeckGeometry,
    opts: ViewerOptions,
    step_ns: u64,
    buf: Vec<Frame>,
    /// Event markers waiting for the first frame at or after their step (its heave is the
    /// marker's value): (step, kind).
    pending_markers: Vec<(u64, EventKind)>,
    /// Marker kinds whose series style has been logged.
    styled_markers: Vec<EventKind>,
    last_h_mm: f64,
    frames: u64,
    finished: bool,
}

impl Viewer {
    /// Open a recording stream on `sink` and log the static scene (and the default layout).
    pub fn open(
        sink: &Sink,
        info: &RunInfo,
        geometry: &DeckGeometry,
        opts: &ViewerOptions,
    ) -> Result<Self> {
        geometry.validate()?;
        opts.validate()?;
        let builder = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(info.scenario_name.clone())
            .default_enabled(true);
        let rec = match sink {
            Sink::Save(path) => builder.save(path)?,
            Sink::Spawn => builder.spawn().map_err(|source| ViewerError::Spawn {
                source,
                version: rerun_sdk_version(),
            })?,
            Sink::Connect(addr) => builder.connect_grpc_opts(connect_url(addr))?,
        };
        Self::with_stream(rec, info, geometry, opts)
    }

    /// Use an existing recording stream (e.g. `RecordingStreamBuilder::memory()` in tests)
    /// and log the static scene (and the default layout).
    pub fn with_stream(
        rec: RecordingStream,
        info: &RunInfo,
        geometry: &DeckGeometry,
        opts: &ViewerOptions,
    ) -> Result<Self> {
        geometry.validate()?;
        opts.validate()?;
        if info.step_ns == 0 {
            return Err(invalid("step_ns", "must be positive"));
        }
        let v = Self {
            rec,
            geometry: *geometry,
            opts: opts.clone(),
            step_ns: info.step_ns,
            buf: Vec::with_capacity(opts.batch_frames),
            pending_markers: Vec::new(),
            styled_markers: Vec::new(),
            last_h_mm: 0.0,
            frames: 0,
            finished: false,
        };
        if opts.blueprint {
            crate::blueprint::default_layout()
                .send(&v.rec, rerun::blueprint::BlueprintActivation::default())?;
        }
        v.log_static(info)?;
        Ok(v)
    }

    /// The underlying recording stream.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Frames taken so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Take one recorded frame; sends a batch when `batch_frames` are buffered.
    pub fn frame(&mut self, f: &Frame) -> Result<()> {
        let h_mm = f.deck.h_m * 1e3;
        let mut resolved = Vec::new();
        self.pending_markers.retain(|&(step, kind)| {
            if step <= f.step {
                resolved.push((step, kind));
                false
            } else {
                true
            }
        });
        for (step, kind) in resolved {
            self.send_marker(step, kind, h_mm)?;
        }
        self.last_h_mm = h_mm;
        self.buf.push(*f);
        self.frames += 1;
        if self.buf.len() >= self.opts.batch_frames {
            self.flush()?;
        }
        Ok(())
    }

    /// Log a run event: a line in the `events` text log at its step, and a marker on the
    /// heave plot (at the heave of the first frame at or after the event).
    pub fn event(&mut self, step: u64, kind: EventKind, text: &str) -> Result<()> {
        let level = match kind {
            EventKind::SafetyTrip => rerun::TextLogLevel::WARN,
            EventKind::Abort => rerun::TextLogLevel::ERROR,
            _ => rerun::TextLogLevel::INFO,
        };
        let t_s = recorder::step_time_s(step, self.step_ns);
        let line = format!("{} at {t_s:.3} s: {text}", paths::event_kind_name(kind));
        let cols: Vec<_> = TextLog::new(line)
            .with_level(level)
            .columns_of_unit_batches()?
            .collect();
        self.rec
            .send_columns(paths::EVENTS, self.time_columns(&[step])?, cols)?;
        if self.buf.last().is_some_and(|f| f.step >= step) {
            // Already past it (an event reported after its frame): use the latest heave.
            self.send_marker(step, kind, self.last_h_mm)?;
        } else {
            self.pending_markers.push((step, kind));
        }
        Ok(())
    }

    /// Send the buffered frames now.
    pub fn flush(&mut self) -> Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let buf = std::mem::take(&mut self.buf);
        let res = self.send_frames(&buf);
        self.buf = buf;
        self.buf.clear();
        res
    }

    /// Send what is buffered, place the remaining event markers, flush the sink and close it
    /// (an `.rrd` file is complete when this returns).
    pub fn finish(mut self) -> Result<()> {
        self.finished = true;
        self.flush()?;
        for (step, kind) in std::mem::take(&mut self.pending_markers) {
            self.send_marker(step, kind, self.last_h_mm)?;
        }
        self.rec
            .flush_blocking()
            .map_err(|e| ViewerError::Flush(e.to_string()))?;
        // Completes a file sink (writes its footer); streaming sinks (gRPC, memory) stay as
        // they are, already flushed above.
        self.rec.finalize_deferred_sinks();
        Ok(())
    }

    fn time_columns(&self, steps: &[u64]) -> Result<[TimeColumn; 2]> {
        let mut seq = Vec::with_capacity(steps.len());
        let mut ns = Vec::with_capacity(steps.len());
        for &step in steps {
            let overflow = || ViewerError::TimeOverflow {
                step,
                step_ns: self.step_ns,
            };
            seq.push(i64::try_from(step).map_err(|_| overflow())?);
            let t = step.checked_mul(self.step_ns).ok_or_else(overflow)?;
            ns.push(i64::try_from(t).map_err(|_| overflow())?);
        }
        Ok([
            TimeColumn::new_duration_nanos(TIMELINE_TIME, ns),
            TimeColumn::new_sequence(TIMELINE_STEP, seq),
        ])
    }

    fn send(
        &self,
        path: &str,
        t: &[TimeColumn; 2],
        cols: Vec<SerializedComponentColumn>,
    ) -> Result<()> {
        self.rec.send_columns(path, t.clone(), cols)?;
        Ok(())
    }

    fn send_marker(&mut self, step: u64, kind: EventKind, h_mm: f64) -> Result<()> {
        let path = paths::event_marker(kind);
        if !self.styled_markers.contains(&kind) {
            let (c, shape) = match kind {
                EventKind::Release => (
                    [120, 220, 120, 255],
                    rerun::components::MarkerShape::Diamond,
                ),
                EventKind::ControlTrigger => {
                    ([90, 200, 255, 255], rerun::components::MarkerShape::Up)
                }
                EventKind::SafetyTrip => {
                    ([255, 60, 60, 255], rerun::components::MarkerShape::Cross)
                }
                EventKind::Abort => ([255, 0, 255, 255], rerun::components::MarkerShape::Asterisk),
                EventKind::Note => ([200, 200, 200, 255], rerun::components::MarkerShape::Circle),
            };
            self.rec.log_static(
                path.as_str(),
                &SeriesPoints::new()
                    .with_names([paths::event_kind_name(kind)])
                    .with_colors([c])
                    .with_markers([shape])
                    .with_marker_sizes([8.0]),
            )?;
            self.styled_markers.push(kind);
        }
        let t = self.time_columns(&[step])?;
        let cols = Scalars::new([h_mm]).columns_of_unit_batches()?.collect();
        self.send(&path, &t, cols)
    }

    fn log_static(&self, info: &RunInfo) -> Result<()> {
        let rec = &self.rec;
        self.log_deck()?;
        self.log_flaps()?;
        self.log_lasers_and_wind()?;
        self.log_series_styles()?;
        rec.log_static(
            paths::SCENARIO,
            &TextDocument::from_markdown(format!(
                "# {}\n\nstep {} ns\n\n```{}\n{}\n```\n",
                info.scenario_name, info.step_ns, info.scenario_format, info.scenario_text
            )),
        )?;
        // The static rows go through the SDK's batcher; push them out now so that they come
        // first in the stream (a viewer shows the scene, colours and series names at once).
        rec.flush_blocking()
            .map_err(|e| ViewerError::Flush(e.to_string()))?;
        Ok(())
    }

    /// The world's axes, the deck's sections, its rest outline and its support arms.
    fn log_deck(&self) -> Result<()> {
        let g = &self.geometry;
        let rec = &self.rec;
        rec.log_static(paths::WORLD, &ViewCoordinates::FRD())?;
        let (y0, y1) = g.span_extent_m();
        let half_t = 0.5 * g.thickness_m;
        // Deck sections (2 mm gaps show the four sections).
        let centers: Vec<[f64; 3]> = g.sections.iter().map(|s| [0.0, s.y_m, 0.0]).collect();
        let halves: Vec<[f64; 3]> = g
            .sections
            .iter()
            .map(|s| {
                [
                    0.5 * g.core_width_m,
                    (0.5 * s.span_m - 0.001).max(0.0),
                    half_t,
                ]
            })
            .collect();
        rec.log_static(
            paths::DECK_BODY,
            &Boxes3D::from_centers_and_half_sizes(f32s(&centers), f32s(&halves))
                .with_colors([colour::DECK])
                .with_fill_mode(FillMode::Solid)
                .with_labels(["S1", "S2", "S3", "S4"])
                .with_show_labels(false),
        )?;
        rec.log_static(
            paths::REST,
            &Boxes3D::from_centers_and_half_sizes(
                [[0.0, (0.5 * (y0 + y1)) as f32, 0.0]],
                [[
                    (0.5 * g.width_m) as f32,
                    (0.5 * (y1 - y0)) as f32,
                    half_t as f32,
                ]],
            )
            .with_colors([colour::REST])
            .with_fill_mode(FillMode::MajorWireframe)
            .with_radii([0.001]),
        )?;
        // Support arms: from each deck end to the pair of laser points on that side.
        let mut arms: Vec<Vec<[f32; 3]>> = Vec::new();
        for side in [[0usize, 1usize], [2, 3]] {
            let [a, b] = side.map(|i| g.lasers_xy_m[i]);
            let y_end = if a[1] < 0.0 { y0 } else { y1 };
            let y_arm = 0.5 * (a[1] + b[1]);
            arms.push(vec![
                [a[0] as f32, a[1] as f32, 0.0],
                [b[0] as f32, b[1] as f32, 0.0],
            ]);
            arms.push(vec![[0.0, y_end as f32, 0.0], [0.0, y_arm as f32, 0.0]]);
        }
        rec.log_static(
            paths::DECK_SUPPORT,
            &LineStrips3D::new(arms)
                .with_colors([colour::SUPPORT])
                .with_radii([0.006]),
        )?;
        Ok(())
    }

    /// Each flap: its hinge offset, its plate and its set-point outline.
    fn log_flaps(&self) -> Result<()> {
        let g = &self.geometry;
        let rec = &self.rec;
        // Flaps: hinge offset (static) on the flap entity, the plate on its turning child.
        for (i, name) in FLAP_NAMES.iter().enumerate() {
            let (f, y) = g.flap(i);
            let leading = i < N_SECTIONS;
            rec.log_static(
                paths::flap(i),
                &Transform3D::from_translation([f.hinge_x_m as f32, y as f32, 0.0]),
            )?;
            let (out, inb) = g.flap_plate_extent_m(&f);
            let dir = if leading { -1.0 } else { 1.0 };
            let centre = [(dir * 0.5 * (out - inb)) as f32, 0.0, 0.0];
            let half = [(0.5 * f.chord_m) as f32, (0.5 * f.length_m) as f32, 0.004];
            let c = if leading {
                colour::LEADING
            } else {
                colour::TRAILING
            };
            rec.log_static(
                paths::flap_blade(i),
                &Boxes3D::from_centers_and_half_sizes([centre], [half])
                    .with_colors([c])
                    .with_fill_mode(FillMode::Solid)
                    .with_labels([*name])
                    .with_show_labels(false),
            )?;
            rec.log_static(
                paths::flap_setpoint(i),
                &Boxes3D::from_centers_and_half_sizes([centre], [half])
                    .with_colors([colour::SETPOINT])
                    .with_fill_mode(FillMode::MajorWireframe)
                    .with_radii([0.0015]),
            )?;
        }
        Ok(())
    }

    /// The laser heads and the styles of the laser beams and the wind arrow.
    fn log_lasers_and_wind(&self) -> Result<()> {
        let g = &self.geometry;
        let rec = &self.rec;
        let heads: Vec<[f32; 3]> = g
            .lasers_xy_m
            .iter()
            .map(|l| {
                [
                    l[0] as f32,
                    l[1] as f32,
                    -self.opts.laser_head_height_m as f32,
                ]
            })
            .collect();
        rec.log_static(
            paths::LASER_HEADS,
            &Points3D::new(heads)
                .with_colors([colour::LASER])
                .with_radii([0.02])
                .with_labels(["L1", "L2", "L3", "L4"]),
        )?;
        rec.log_static(
            paths::LASER_BEAMS,
            &LineStrips3D::update_fields()
                .with_colors([colour::LASER])
                .with_radii([0.003]),
        )?;
        rec.log_static(
            paths::WIND,
            &Arrows3D::update_fields()
                .with_colors([colour::WIND])
                .with_radii([0.008]),
        )?;
        Ok(())
    }

    /// The names and colours of the plotted series.
    fn log_series_styles(&self) -> Result<()> {
        let rec = &self.rec;
        let two = |names: [&str; 2]| {
            SeriesLines::new()
                .with_names(names)
                .with_colors([colour::TRUE, colour::DERIVED])
        };
        rec.log_static(paths::PLOT_H, &two(["h true", "h from lasers"]))?;
        rec.log_static(paths::PLOT_ALPHA, &two(["α true", "α from lasers"]))?;
        rec.log_static(paths::PLOT_BETA, &two(["β true", "β from lasers"]))?;
        rec.log_static(
            paths::PLOT_LASERS,
            &SeriesLines::new()
                .with_names(["L1", "L2", "L3", "L4"])
                .with_colors(colour::LASERS),
        )?;
        for (i, n) in FLAP_NAMES.iter().enumerate() {
            rec.log_static(
                paths::plot_flap(i).as_str(),
                &SeriesLines::new()
                    .with_names([format!("{n} set-point"), format!("{n} angle")])
                    .with_colors([
                        Color::from(colour::SETPOINT_SERIES),
                        Color::from(colour::FLAPS[i]),
                    ])
                    .with_widths([1.0, 2.0]),
            )?;
        }
        rec.log_static(
            paths::PLOT_CURRENT,
            &SeriesLines::new()
                .with_names(FLAP_NAMES)
                .with_colors(colour::FLAPS),
        )?;
        rec.log_static(
            paths::PLOT_WIND,
            &SeriesLines::new()
                .with_names(["mean", "pitot", "S1", "S2", "S3", "S4"])
                .with_colors(colour::WIND_SERIES),
        )?;
        Ok(())
    }

    fn send_frames(&self, buf: &[Frame]) -> Result<()> {
        let steps: Vec<u64> = buf.iter().map(|f| f.step).collect();
        let t = self.time_columns(&steps)?;
        self.send_poses(buf, &t)?;
        self.send_beams_and_wind(buf, &t)?;
        self.send_series(buf, &t)
    }

    /// The deck's pose and each flap's angle and set-point, at the frames' times `t`.
    fn send_poses(&self, buf: &[Frame], t: &[TimeColumn; 2]) -> Result<()> {
        let s = self.opts.motion_scale;
        // Deck pose.
        let trans: Vec<[f32; 3]> = buf
            .iter()
            .map(|f| [0.0, 0.0, (s * f.deck.h_m) as f32])
            .collect();
        let quats: Vec<rerun::Quaternion> = buf
            .iter()
            .map(|f| to_rerun(&deck_rotation(s * f.deck.alpha_rad, s * f.deck.beta_rad)))
            .collect();
        self.send(
            paths::DECK,
            t,
            Transform3D::update_fields()
                .with_many_translation(trans)
                .with_many_quaternion(quats)
                .columns_of_unit_batches()?
                .collect(),
        )?;
        // Flaps: angle and set-point.
        for i in 0..FLAP_NAMES.len() {
            for (path, angle) in [
                (paths::flap_blade(i), true),
                (paths::flap_setpoint(i), false),
            ] {
                let q: Vec<rerun::Quaternion> = buf
                    .iter()
                    .map(|f| {
                        let fl = &f.flaps[i];
                        to_rerun(&flap_rotation(if angle {
                            fl.angle_rad
                        } else {
                            fl.setpoint_rad
                        }))
                    })
                    .collect();
                self.send(
                    &path,
                    t,
                    Transform3D::update_fields()
                        .with_many_quaternion(q)
                        .columns_of_unit_batches()?
                        .collect(),
                )?;
            }
        }
        Ok(())
    }

    /// The laser beams (head → measured point) and the wind arrows, at the frames' times `t`.
    fn send_beams_and_wind(&self, buf: &[Frame], t: &[TimeColumn; 2]) -> Result<()> {
        let n = buf.len();
        let s = self.opts.motion_scale;
        let g = &self.geometry;
        // Laser beams: head → measured point (x_i, y_i, reading).
        let head_z = -self.opts.laser_head_height_m as f32;
        let mut strips: Vec<[[f32; 3]; 2]> = Vec::with_capacity(4 * n);
        for f in buf {
            for (l, r) in g.lasers_xy_m.iter().zip(f.lasers_mm) {
                let (x, y) = (l[0] as f32, l[1] as f32);
                strips.push([[x, y, head_z], [x, y, (s * r * 1e-3) as f32]]);
            }
        }
        self.send(
            paths::LASER_BEAMS,
            t,
            LineStrips3D::new(strips)
                .columns(std::iter::repeat_n(4, n))?
                .collect(),
        )?;
        // Wind arrows: one per section, ending just upwind of the leading edge.
        let k = self.opts.wind_arrow_m_per_mps;
        let x_tip = -0.5 * g.width_m - 0.05;
        let mut vectors = Vec::with_capacity(N_SECTIONS * n);
        let mut origins = Vec::with_capacity(N_SECTIONS * n);
        let mut labels = Vec::with_capacity(N_SECTIONS * n);
        for f in buf {
            for (j, sec) in g.sections.iter().enumerate() {
                let u = f.wind.section_mps[j];
                vectors.push([(k * u) as f32, 0.0, 0.0]);
                origins.push([(x_tip - k * u) as f32, sec.y_m as f32, 0.0]);
                labels.push(format!("S{} {u:.1} m/s", j + 1));
            }
        }
        self.send(
            paths::WIND,
            t,
            Arrows3D::from_vectors(vectors)
                .with_origins(origins)
                .with_labels(labels)
                .columns(std::iter::repeat_n(N_SECTIONS, n))?
                .collect(),
        )?;
        Ok(())
    }

    /// The plotted time series, at the frames' times `t`.
    fn send_series(&self, buf: &[Frame], t: &[TimeColumn; 2]) -> Result<()> {
        // Time series. Values below PLOT_ROUND_OFF_FLOOR (e.g. the roll of a deck nothing
        // excites, 1e-19°) are drawn as 0: autoscaled, round-off looked like a large
        // oscillation.
        let deg = |v: f64| zero_round_off(f64::to_degrees(v));
        self.send(
            paths::PLOT_H,
            t,
            scalar_columns(buf, |f| {
                [
                    zero_round_off(f.deck.h_m * 1e3),
                    zero_round_off(f.derived.h_m * 1e3),
                ]
            })?,
        )?;
        self.send(
            paths::PLOT_ALPHA,
            t,
            scalar_columns(buf, |f| [deg(f.deck.alpha_rad), deg(f.derived.alpha_rad)])?,
        )?;
        self.send(
            paths::PLOT_BETA,
            t,
            scalar_columns(buf, |f| [deg(f.deck.beta_rad), deg(f.derived.beta_rad)])?,
        )?;
        self.send(paths::PLOT_LASERS, t, scalar_columns(buf, |f| f.lasers_mm)?)?;
        for i in 0..FLAP_NAMES.len() {
            self.send(
                &paths::plot_flap(i),
                t,
                scalar_columns(buf, |f| {
                    [deg(f.flaps[i].setpoint_rad), deg(f.flaps[i].angle_rad)]
                })?,
            )?;
        }
        self.send(
            paths::PLOT_CURRENT,
            t,
            scalar_columns(buf, |f| f.flaps.map(|fl| fl.current_a))?,
        )?;
        self.send(
            paths::PLOT_WIND,
            t,
            scalar_columns(buf, |f| {
                let w = &f.wind;
                [
                    w.mean_mps,
                    w.pitot_mps,
                    w.section_mps[0],
                    w.section_mps[1],
                    w.section_mps[2],
                    w.section_mps[3],
                ]
            })?,
        )?;
        Ok(())
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        if !self.finished {
            // Best effort: do not lose the last batch of a run that ended without finish().
            let _ = self.flush();
        }
    }
}

/// Magnitude below which a plotted value (mm or deg) is drawn as 0: a thousand times below
/// the finest sensor resolution (the encoders' 0.0033°, the lasers' 0.1 mm), far above
/// floating-point round-off.
pub const PLOT_ROUND_OFF_FLOOR: f64 = 1e-6;

/// `v`, or 0 when |v| < [`PLOT_ROUND_OFF_FLOOR`].
pub fn zero_round_off(v: f64) -> f64 {
    if v.abs() < PLOT_ROUND_OFF_FLOOR {
        0.0
    } else {
        v
    }
}

/// Columns of `K` scalars per frame.
fn scalar_columns<const K: usize>(
    buf: &[Frame],
    f: impl Fn(&Frame) -> [f64; K],
) -> Result<Vec<SerializedComponentColumn>> {
    let flat: Vec<f64> = buf.iter().flat_map(&f).collect();
    Ok(Scalars::new(flat)
        .columns(std::iter::repeat_n(K, buf.len()))?
        .collect())
}

fn f32s(v: &[[f64; 3]]) -> Vec<[f32; 3]> {
    v.iter().map(|p| p.map(|x| x as f32)).collect()
}

#[cfg(test)]
mod round_off_tests {
    /// Issue 22: roll round-off (1e-19°) was drawn as a large oscillation.
    #[test]
    fn round_off_is_plotted_as_zero_and_real_motion_is_kept() {
        assert_eq!(super::zero_round_off(1e-19), 0.0);
        assert_eq!(super::zero_round_off(-3e-9), 0.0);
        assert_eq!(super::zero_round_off(0.0033), 0.0033);
        assert_eq!(super::zero_round_off(-0.1), -0.1);
    }
}
