//! Running a scenario headless: the engine with the recorder as an observer, and the run's
//! summary (peaks, verdict, safety trip, the seed's metrics).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::error::{Result, RigError, bail, chain_text};
pub use crate::outcome::{RunError, StopKind};
use analysis::{ClassifyOptions, RunClassification, Verdict, classify_run};
use analysis::{MetricParams, Metrics, Window, metrics};
use recorder::{DeckSample, DerivedSample, EventKind, FlapSample, Frame, WindSample};
use recorder::{Recorder, RecorderOptions, RunInfo};
use scenarios::schema::Scenario;
use serde::Serialize;
use sim_core::system::{Event, Flow, Observer, View};
use sim_core::{RunSummary, StopReason};

use crate::build;
use crate::parts::{DeckPlant, N_FLAPS, RigParts};
pub use crate::stream::{ViewerError, ViewerSink, ViewerStream};

/// The summary of a run, printed by `flutterlab run` and stored in the recording.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// The scenario's name.
    pub scenario: String,
    /// The MCAP recording written, if one was asked for.
    pub recording: Option<PathBuf>,
    /// Why the run ended (`completed`, or the reason it stopped early).
    pub stop_reason: String,
    /// How the run ended, as the user should read it first: `completed`, the stop (fault,
    /// interrupt, numerical blow-up, output failure) or the safety trip.
    pub outcome: String,
    /// The class of that reason (decides the exit code of `flutterlab run`).
    pub stop_kind: StopKind,
    /// Whether the run did every requested step.
    pub completed: bool,
    /// Simulated time up to the end of the run, s.
    pub simulated_s: f64,
    /// Largest |heave| h, mm.
    pub peak_h_mm: f64,
    /// Largest |pitch| α, deg.
    pub peak_alpha_deg: f64,
    /// Largest |roll| β, deg.
    pub peak_beta_deg: f64,
    /// Largest |laser reading|, mm.
    pub peak_laser_mm: f64,
    /// Largest |flap angle|, deg.
    pub peak_flap_deg: f64,
    /// decaying | neutral | fluttering | diverging | undetermined (from the recorded deck
    /// motion up to the stop or the safety trip).
    pub verdict: Verdict,
    /// Why the verdict is undetermined (e.g. the record is too short for the lowest mode).
    pub verdict_note: Option<String>,
    /// The structure's lowest natural frequency (uncoupled, still air), Hz: the mode a
    /// record must span a few cycles of for a verdict.
    pub lowest_mode_hz: Option<f64>,
    /// Whether the deck fluttered (a growing oscillation).
    pub fluttered: bool,
    /// Whether it diverged statically (a growing monotonic departure).
    pub diverged: bool,
    /// Classification of the deck motion up to the safety trip (all of it without a trip).
    pub classification: Option<RunClassification>,
    /// Time the safety switch turned the wind off, s.
    pub safety_trip_s: Option<f64>,
    /// Time the control law was triggered, s.
    pub control_trigger_s: Option<f64>,
    /// Eq 13.3–13.5 over the seed's 6 s window from the release (or the trigger), when the
    /// run is long enough.
    pub metrics: Option<Metrics>,
    /// Worst RFA fit error over U_red 2–60, relative to each element's peak.
    pub rfa_fit_max_rel_error: f64,
}

impl RunReport {
    /// Human-readable text.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "{}: {} after {:.3} s simulated\n",
            self.scenario, self.stop_reason, self.simulated_s
        );
        s += &format!("  outcome          {}\n", self.outcome);
        let span = if self.completed && self.safety_trip_s.is_none() {
            String::new()
        } else {
            let end = self.safety_trip_s.unwrap_or(self.simulated_s);
            let what = if self.safety_trip_s.is_some() {
                "the safety trip"
            } else {
                "the stop"
            };
            format!(" (deck motion up to {what} at {end:.3} s)")
        };
        s += &format!("  verdict          {}{span}\n", self.verdict_text());
        let floors = ClassifyOptions::default();
        let shown = |v: f64, floor: f64, digits: usize, unit: &str| {
            if v <= floor {
                "none".to_string()
            } else {
                format!("{v:.digits$} {unit}")
            }
        };
        s += &format!(
            "  peaks            h {}, alpha {}, beta {}, laser {:.2} mm, flap {:.2} deg\n",
            shown(self.peak_h_mm, floors.h.noise_floor * 1e3, 2, "mm"),
            shown(
                self.peak_alpha_deg,
                floors.alpha.noise_floor.to_degrees(),
                3,
                "deg"
            ),
            shown(
                self.peak_beta_deg,
                floors.beta.noise_floor.to_degrees(),
                3,
                "deg"
            ),
            self.peak_laser_mm,
            self.peak_flap_deg
        );
        if let Some(c) = &self.classification {
            for (name, d) in [("h", &c.h), ("alpha", &c.alpha), ("beta", &c.beta)] {
                if let (Some(f), Some(z)) = (d.frequency_hz, d.damping_ratio) {
                    let interval = d
                        .damping_ratio_interval
                        .map(|(lo, hi)| format!(" (2 SE: {lo:.4} to {hi:.4})"))
                        .unwrap_or_default();
                    s += &format!("  {name:<16} {f:.3} Hz, damping ratio {z:.4}{interval}\n");
                }
            }
        }
        if let Some(t) = self.safety_trip_s {
            s += &format!("  safety trip      at {t:.3} s: wind switched off\n");
        }
        if let Some(t) = self.control_trigger_s {
            s += &format!("  control trigger  at {t:.3} s\n");
        }
        if let Some(m) = &self.metrics {
            let costs = [m.c_f_j, m.c_h_j, m.c_alpha_j, m.c_beta_j];
            let floor = costs.iter().fold(0.0f64, |a, b| a.max(b.abs())) * COST_FLOOR_RELATIVE;
            let e = |v: f64| {
                if v.abs() <= floor {
                    "0".to_string()
                } else {
                    format!("{v:.3e}")
                }
            };
            s += &format!(
                "  metrics (6 s)    C_f {} J, C_h {} J, C_alpha {} J, C_beta {} J, B_X {:.3e} 1/J, P1 {:.3e} J, P2 {:.3e} J^2\n",
                e(m.c_f_j),
                e(m.c_h_j),
                e(m.c_alpha_j),
                e(m.c_beta_j),
                m.b_x_per_j,
                m.p1_j,
                m.p2_j2
            );
        }
        if let Some(p) = &self.recording {
            s += &format!("  recording        {}\n", p.display());
        }
        s
    }

    /// The verdict as a user reads it: the class and what it means, or `undetermined: why`.
    pub fn verdict_text(&self) -> String {
        match self.verdict {
            Verdict::Undetermined => format!(
                "undetermined: {}",
                self.verdict_note
                    .as_deref()
                    .unwrap_or("the record cannot support a verdict")
            ),
            Verdict::Fluttering => "fluttering (a growing oscillation)".into(),
            Verdict::Diverging => {
                "diverging (static divergence: a growing monotonic departure)".into()
            }
            Verdict::Neutral => "neutral (constant amplitude, or at rest)".into(),
            Verdict::Decaying => "decaying".into(),
        }
    }
}

/// A deck cost (C_f, C_h, C_α, C_β) below this fraction of the run's largest cost is
/// summation round-off of a motion that is not there (e.g. C_β of a deck without roll
/// excitation, 1e-35 J) and is printed as 0.
pub const COST_FLOOR_RELATIVE: f64 = 1e-9;

/// The exit code of `flutterlab run` for an error from [`run`], however it was wrapped since
/// (its source chain is searched): a [`RunError`]'s own, otherwise 2 (refused input).
pub fn error_exit_code(e: &(dyn std::error::Error + 'static)) -> u8 {
    run_error_in(e).map_or(StopKind::NotStarted.exit_code(), RunError::exit_code)
}

/// The [`RunError`] in the source chain of `e`, if any.
pub fn run_error_in<'a>(e: &'a (dyn std::error::Error + 'static)) -> Option<&'a RunError> {
    let mut cur = Some(e);
    while let Some(err) = cur {
        if let Some(r) = err.downcast_ref::<RunError>() {
            return Some(r);
        }
        if let Some(crate::RigError::Run(r)) = err.downcast_ref::<crate::RigError>() {
            return Some(r);
        }
        cur = err.source();
    }
    None
}

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Where to write `<scenario name>.mcap`; `None`: no recording.
    pub out_dir: Option<PathBuf>,
    /// Ctrl-C flag.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Also stream the run to Rerun (save an .rrd, spawn or connect to a viewer).
    pub viewer: Option<ViewerSink>,
    /// Refuse a run whose recording is estimated beyond this many bytes
    /// ([`estimated_recording_bytes`]); `None`: no limit (`flutterlab run --force`).
    pub max_recording_bytes: Option<u64>,
    /// Draw a progress bar on stderr once the run has taken more than
    /// [`PROGRESS_AFTER_S`] of wall time.
    pub progress: bool,
    /// Exaggeration of the deck's motion in the viewer's 3-D view (`None`: true scale).
    pub viewer_scale: Option<f64>,
}

/// Recording bytes per recorded frame, measured on the bundled scenarios (MCAP with JSON
/// messages, 200 Hz: `smartbridge_ch10.mcap` of a 10 s run holds 2001 frames in 641 kB,
/// 320 B per frame). An estimate for the size guard, not a promise.
pub const RECORDING_BYTES_PER_FRAME: f64 = 320.0;

/// Default [`RunOptions::max_recording_bytes`] of `flutterlab run`: 2 GB (about 10 simulated
/// hours at 200 Hz).
pub const DEFAULT_MAX_RECORDING_BYTES: u64 = 2_000_000_000;

/// Wall time after which a run shows its progress, s.
pub const PROGRESS_AFTER_S: f64 = 2.0;

/// The estimated size of the recording of `s`, bytes: its frames (duration over the record
/// period) times [`RECORDING_BYTES_PER_FRAME`].
pub fn estimated_recording_bytes(s: &Scenario) -> f64 {
    let frames = s.run.duration_s / s.run.engine.record_period_s + 1.0;
    frames * RECORDING_BYTES_PER_FRAME
}

/// Bytes as a user reads them (`55.4 TB`).
pub fn human_bytes(b: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = b;
    let mut k = 0;
    while v >= 1000.0 && k + 1 < units.len() {
        v /= 1000.0;
        k += 1;
    }
    if k == 0 {
        format!("{v:.0} {}", units[k])
    } else {
        format!("{v:.1} {}", units[k])
    }
}

/// The deck series kept for the summary (200 Hz, three DOFs, rates and flap rates).
#[derive(Default)]
struct Series {
    h: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    hd: Vec<f64>,
    ad: Vec<f64>,
    bd: Vec<f64>,
    flap_rates: [Vec<f64>; N_FLAPS],
    peak_laser_m: f64,
    peak_flap_rad: f64,
}

struct RunObserver {
    recorder: Option<Recorder>,
    record_error: Option<String>,
    viewer: Option<ViewerStream>,
    viewer_error: Option<String>,
    series: Series,
    step_s: f64,
    safety_trip_step: Option<u64>,
    trigger_step: Option<u64>,
    summary: Option<RunSummary>,
    progress: Option<Progress>,
}

/// A progress bar in simulated seconds, drawn once the run is slow enough to need one.
struct Progress {
    bar: indicatif::ProgressBar,
    started: std::time::Instant,
    shown: bool,
    total_s: f64,
}

impl Progress {
    fn new(total_s: f64, name: &str) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some((total_s * 1000.0).round().max(1.0) as u64),
            indicatif::ProgressDrawTarget::hidden(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {percent}% of the simulated time, {elapsed} elapsed, eta {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        bar.set_message(name.to_string());
        Self {
            bar,
            started: std::time::Instant::now(),
            shown: false,
            total_s,
        }
    }

    fn at(&mut self, t_s: f64) {
        if !self.shown && self.started.elapsed().as_secs_f64() > PROGRESS_AFTER_S {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar
            .set_position((t_s.min(self.total_s) * 1000.0).round() as u64);
    }
}

impl RunObserver {
    /// The run's observer: its recorder and viewer stream (either may be absent), the base
    /// step `step_s` (s), a progress bar.
    fn new(
        recorder: Option<Recorder>,
        viewer: Option<ViewerStream>,
        step_s: f64,
        progress: Option<Progress>,
    ) -> Self {
        Self {
            recorder,
            record_error: None,
            viewer,
            viewer_error: None,
            series: Series::default(),
            step_s,
            safety_trip_step: None,
            trigger_step: None,
            summary: None,
            progress,
        }
    }

    /// The release event at step 0, in the recording and the viewer (a failure is kept for
    /// the report, not raised).
    fn log_release(&mut self, s: &Scenario) {
        if let Some(r) = self.recorder.as_mut() {
            let res = r.write_event(0, EventKind::Release, release_text(s));
            self.record(res);
        }
        if let Some(v) = self.viewer.as_mut()
            && let Err(e) = v.event(0, EventKind::Release, &release_text(s))
        {
            self.viewer_error.get_or_insert(chain_text(&e));
        }
    }

    fn record<T>(&mut self, r: recorder::Result<T>) {
        if let Err(e) = r
            && self.record_error.is_none()
        {
            self.record_error = Some(chain_text(&e));
        }
    }
}

/// One recorded frame from the engine's view.
pub fn frame(view: &View<'_, DeckPlant, RigParts>) -> Frame {
    let x = view.state;
    let p = view.parts;
    // Sensors as they read this very state (the board's own sample is up to one tick old).
    let (lasers_m, [dh, da, db]) = p.read_lasers([x[0], x[1], x[2]]);
    let local_heave_m = std::array::from_fn(|j| dh + p.section_y_m(j) * db);
    let flaps: [FlapSample; N_FLAPS] = std::array::from_fn(|i| {
        let s = &p.flap_states[i];
        FlapSample {
            setpoint_rad: p.setpoints.rad[i],
            angle_rad: s.angle_rad,
            measured_angle_rad: s.measured_angle_rad,
            rate_rad_s: s.rate_rad_s,
            current_a: s.current_a,
            voltage_v: s.voltage_v,
        }
    });
    Frame {
        step: view.step,
        deck: DeckSample {
            h_m: x[0],
            alpha_rad: x[1],
            beta_rad: x[2],
            h_dot_m_s: x[3],
            alpha_dot_rad_s: x[4],
            beta_dot_rad_s: x[5],
        },
        lasers_mm: lasers_m.map(|l| l * 1e3),
        derived: DerivedSample {
            h_m: dh,
            alpha_rad: da,
            beta_rad: db,
            local_heave_m,
        },
        flaps,
        wind: WindSample {
            mean_mps: p.wind_sample.mean_mps,
            pitot_mps: p.wind_sample.pitot_mps,
            section_mps: std::array::from_fn(|j| p.wind_sample.per_section[j].speed_mps),
        },
    }
}

impl Observer<DeckPlant, RigParts> for RunObserver {
    fn on_tick(&mut self, view: &View<'_, DeckPlant, RigParts>) -> sim_core::system::Flow {
        let f = frame(view);
        if let Some(p) = self.progress.as_mut()
            && f.step % 200 == 0
        {
            p.at(f.step as f64 * self.step_s);
        }
        let s = &mut self.series;
        s.h.push(f.deck.h_m);
        s.a.push(f.deck.alpha_rad);
        s.b.push(f.deck.beta_rad);
        s.hd.push(f.deck.h_dot_m_s);
        s.ad.push(f.deck.alpha_dot_rad_s);
        s.bd.push(f.deck.beta_dot_rad_s);
        for (i, fl) in f.flaps.iter().enumerate() {
            s.flap_rates[i].push(fl.rate_rad_s);
            s.peak_flap_rad = s.peak_flap_rad.max(fl.angle_rad.abs());
        }
        for l in f.lasers_mm {
            s.peak_laser_m = s.peak_laser_m.max(l.abs() * 1e-3);
        }
        if let Some(r) = self.recorder.as_mut() {
            let res = r.write_frame(&f);
            self.record(res);
        }
        if let Some(v) = self.viewer.as_mut()
            && let Err(e) = v.frame(&f)
        {
            self.viewer_error.get_or_insert(chain_text(&e));
        }
        // Running on without a recording would lose the run: stop at the first failure.
        if let Some(e) = &self.record_error {
            return Flow::Stop(format!("the recording failed: {e}"));
        }
        Flow::Continue
    }

    fn on_event(&mut self, ev: &Event) {
        match ev.name {
            "safety_trip" => {
                self.safety_trip_step.get_or_insert(ev.step);
            }
            "control_trigger" => {
                self.trigger_step.get_or_insert(ev.step);
            }
            _ => {}
        }
        let (kind, text) = event_record(ev);
        if let Some(v) = self.viewer.as_mut()
            && let Err(e) = v.event(ev.step, kind, &text)
        {
            self.viewer_error.get_or_insert(chain_text(&e));
        }
        if let Some(r) = self.recorder.as_mut() {
            let res = r.write_event(ev.step, kind, text);
            self.record(res);
        }
    }

    fn on_finish(&mut self, summary: &RunSummary) {
        self.summary = Some(summary.clone());
    }
}

/// The kind and text an engine event is recorded with (in the MCAP and the Rerun stream).
pub fn event_record(ev: &Event) -> (EventKind, String) {
    match ev.name {
        "safety_trip" => (
            EventKind::SafetyTrip,
            format!(
                "laser L{} beyond the safety threshold: wind off",
                ev.value as usize + 1
            ),
        ),
        "control_trigger" => (
            EventKind::ControlTrigger,
            format!("control triggered by laser L{}", ev.value as usize + 1),
        ),
        other => (EventKind::Note, other.to_string()),
    }
}

fn stop_text(r: &StopReason) -> String {
    match r {
        StopReason::Completed => "completed".into(),
        StopReason::NonFinite { t_s, index, .. } => {
            format!("numerical blow-up: state {index} became non-finite at t = {t_s:.4} s")
        }
        StopReason::Requested { t_s, reason, .. } => format!("stopped at t = {t_s:.4} s: {reason}"),
        StopReason::Interrupted { t_s, .. } => format!("interrupted (Ctrl-C) at t = {t_s:.4} s"),
        StopReason::SolverFailed { t_s, message, .. } => {
            format!("adaptive solver failed at t = {t_s:.4} s: {message}")
        }
    }
}

/// Run a scenario; `text` is the scenario file's text (stored in the recording).
pub fn run(s: &Scenario, text: &str, opts: &RunOptions) -> Result<RunReport> {
    run_with(s, text, opts, |_| {})
}

/// [`run`] with a hook that may change the discrete parts built from the scenario before
/// the run starts (e.g. replace the controller by a user-supplied or failing one).
pub fn run_with(
    s: &Scenario,
    text: &str,
    opts: &RunOptions,
    customize: impl FnOnce(&mut RigParts),
) -> Result<RunReport> {
    run_custom(s, text, opts, None, customize, &mut [])
}

/// [`run_with`], writing the recording to the file `recording` when given (instead of
/// `<out_dir>/<scenario name>.mcap`), with `extra` observers of the engine after the run's
/// own (e.g. one that keeps the frames in memory).
pub fn run_custom(
    s: &Scenario,
    text: &str,
    opts: &RunOptions,
    recording: Option<PathBuf>,
    customize: impl FnOnce(&mut RigParts),
    extra: &mut [&mut dyn Observer<DeckPlant, RigParts>],
) -> Result<RunReport> {
    check_recording_size(s, opts, recording.is_some())?;
    let (deck, fit) = build::deck(s)?;
    let x0 = build::initial_state(s, &deck)?;
    let plant = DeckPlant { deck };
    let (mut engine, n_steps) = build::engine(s)?;
    if let Some(flag) = &opts.interrupt {
        engine = engine.with_interrupt(flag.clone());
    }
    let step_s = s.run.engine.base_step_s;
    let step_ns = (step_s * 1e9).round() as u64;
    let recording = recording.or_else(|| {
        opts.out_dir
            .as_ref()
            .map(|d| d.join(format!("{}.mcap", file_stem(&s.name))))
    });
    let info = RunInfo {
        scenario_name: s.name.clone(),
        scenario_format: "ron".into(),
        scenario_text: text.to_string(),
        step_ns,
    };
    let recorder = match &recording {
        Some(path) => Some(create_recorder(path, &info)?),
        None => None,
    };
    // The discrete parts create the controller (a plugin's `create` runs here): a failure is
    // recorded as a run that did not start.
    let mut parts = match build::parts(s, &plant) {
        Ok(p) => p,
        Err(e) => {
            return Err(parts_failed(
                s,
                &e,
                recorder,
                recording,
                fit.worst_max_rel(),
            ));
        }
    };
    customize(&mut parts);
    // Without the `viewer` feature a sink cannot exist, so its arm cannot be reached.
    #[cfg_attr(not(feature = "viewer"), allow(unreachable_code))]
    let viewer = match &opts.viewer {
        Some(sink) => match open_viewer(sink, &info, s, &parts, opts.viewer_scale) {
            Ok(v) => Some(v),
            Err(e) => return Err(viewer_failed(&e, recorder, recording.as_deref())),
        },
        None => None,
    };
    let progress = opts
        .progress
        .then(|| Progress::new(s.run.duration_s, &s.name));
    let mut obs = RunObserver::new(recorder, viewer, step_s, progress);
    obs.log_release(s);
    let result = {
        let mut observers: Vec<&mut dyn Observer<DeckPlant, RigParts>> =
            Vec::with_capacity(1 + extra.len());
        observers.push(&mut obs);
        for o in extra.iter_mut() {
            observers.push(&mut **o);
        }
        engine.run(&plant, &mut parts, &x0, n_steps, &mut observers)
    };
    if let Some(p) = obs.progress.take() {
        p.bar.finish_and_clear();
    }
    let summary = match result {
        Ok(sum) => sum,
        Err(e) => {
            if let Some(r) = obs.recorder.take() {
                let _ = r.abort(0, format!("engine error: {e}"));
            }
            return Err(RigError::Invalid(format!("engine: {e}")));
        }
    };
    let report = summarize(
        s,
        &obs,
        &summary,
        &parts,
        fit.worst_max_rel(),
        recording.clone(),
    );
    close_outputs(obs, &summary, report)
}

/// A run that would write a recording larger than `opts.max_recording_bytes` (when it
/// writes one: `recording`, or an output folder) is refused.
fn check_recording_size(s: &Scenario, opts: &RunOptions, recording: bool) -> Result<()> {
    if let (Some(limit), true) = (
        opts.max_recording_bytes,
        opts.out_dir.is_some() || recording,
    ) {
        let est = estimated_recording_bytes(s);
        if est > limit as f64 {
            bail!(
                "run.duration_s = {} s would write a recording of about {} ({:.0} frames at {} B each), beyond the limit of {}; shorten the run or pass --force",
                s.run.duration_s,
                human_bytes(est),
                est / RECORDING_BYTES_PER_FRAME,
                RECORDING_BYTES_PER_FRAME,
                human_bytes(limit as f64)
            );
        }
    }
    Ok(())
}

/// The error of a run whose discrete parts (the controller) could not be built: a run that
/// did not start, its recording (if open) closed with a summary saying why.
fn parts_failed(
    s: &Scenario,
    e: &RigError,
    recorder: Option<Recorder>,
    recording: Option<PathBuf>,
    fit_err: f64,
) -> RigError {
    let message = format!("{e:#}");
    if let Some(mut r) = recorder {
        let report = not_started(s, &message, recording.clone(), fit_err);
        let res = r
            .write_summary(&report)
            .and_then(|_| r.abort(0, format!("not started: {message}")));
        if let Err(w) = res {
            return output_error(&w, Some(&message)).into();
        }
    }
    RunError::NotStarted { message, recording }.into()
}

/// The error of a Rerun stream that did not open; the recording, already open, is closed
/// saying why, and the message names it.
fn viewer_failed(
    e: &ViewerError,
    recorder: Option<Recorder>,
    recording: Option<&Path>,
) -> RigError {
    let note = match (recorder, recording) {
        (Some(r), Some(path)) => {
            let why = format!(
                "not started: opening the Rerun stream failed: {}",
                chain_text(e)
            );
            match r.abort(0, why) {
                Ok(_) => format!(
                    "; the recording {} holds no frames and says why",
                    path.display()
                ),
                Err(w) => format!(
                    "; the recording {} could not be closed either ({w}): delete it",
                    path.display()
                ),
            }
        }
        _ => String::new(),
    };
    RigError::Invalid(format!("opening the Rerun stream: {}{note}", chain_text(e)))
}

/// Close the recording (its summary, then finished or cut at the stop) and the Rerun
/// stream; an output that failed is the run's error, naming the other output's state.
fn close_outputs(
    mut obs: RunObserver,
    summary: &RunSummary,
    report: RunReport,
) -> Result<RunReport> {
    if let Some(mut r) = obs.recorder.take() {
        // The recording names itself by file name only: its bytes do not depend on the
        // output folder (same scenario and seed, same recording).
        let mut stored = report.clone();
        stored.recording = stored
            .recording
            .as_ref()
            .and_then(|p| p.file_name())
            .map(PathBuf::from);
        let res = r.write_summary(&stored);
        obs.record(res);
        let res = if summary.reason == StopReason::Completed {
            r.finish().map(|_| ())
        } else {
            r.abort(summary.steps, report.stop_reason.clone())
                .map(|_| ())
        };
        obs.record(res);
    }
    if let Some(v) = obs.viewer.take()
        && let Err(e) = v.finish()
    {
        obs.viewer_error.get_or_insert(chain_text(&e));
    }
    if let Some(e) = obs.viewer_error {
        let rec = match (&report.recording, &obs.record_error) {
            (Some(p), None) => format!("; the recording {} is complete", p.display()),
            (Some(p), Some(w)) => format!("; the recording {} failed too: {w}", p.display()),
            (None, _) => String::new(),
        };
        bail!(
            "the Rerun stream failed: {e} (run: {}{rec})",
            report.stop_reason
        );
    }
    if let Some(e) = obs.record_error {
        let run = if report.stop_kind == StopKind::Output {
            format!("the run stopped at t = {:.4} s", report.simulated_s)
        } else {
            format!("run: {}", report.stop_reason)
        };
        return Err(RunError::Output {
            message: format!("the recording could not be written: {e} ({run})"),
            stop_reason: Some(report.stop_reason),
        }
        .into());
    }
    Ok(report)
}

/// The output folder and the recording's header; errors name the folder or file.
fn create_recorder(path: &Path, info: &RunInfo) -> Result<Recorder, RunError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| RunError::Output {
            message: format!("cannot create the output folder {}: {e}", dir.display()),
            stop_reason: None,
        })?;
    }
    Recorder::create(path, info, &RecorderOptions::default()).map_err(|e| RunError::Output {
        message: format!(
            "cannot create the recording {}: {}",
            path.display(),
            chain_text(&e)
        ),
        stop_reason: None,
    })
}

fn output_error(e: &recorder::RecorderError, run: Option<&str>) -> RunError {
    RunError::Output {
        message: format!(
            "the recording could not be written: {}{}",
            chain_text(e),
            run.map(|r| format!(" (run: {r})")).unwrap_or_default()
        ),
        stop_reason: run.map(str::to_string),
    }
}

/// The summary of a run that did not start.
fn not_started(s: &Scenario, reason: &str, recording: Option<PathBuf>, fit_err: f64) -> RunReport {
    RunReport {
        scenario: s.name.clone(),
        recording,
        stop_reason: format!("not started: {reason}"),
        outcome: format!("not started: {reason}"),
        stop_kind: StopKind::NotStarted,
        completed: false,
        simulated_s: 0.0,
        peak_h_mm: 0.0,
        peak_alpha_deg: 0.0,
        peak_beta_deg: 0.0,
        peak_laser_mm: 0.0,
        peak_flap_deg: 0.0,
        verdict: Verdict::Undetermined,
        verdict_note: Some("the run did not start".into()),
        lowest_mode_hz: None,
        fluttered: false,
        diverged: false,
        classification: None,
        safety_trip_s: None,
        control_trigger_s: None,
        metrics: None,
        rfa_fit_max_rel_error: fit_err,
    }
}

/// The Rerun stream of a run.
#[cfg(feature = "viewer")]
fn open_viewer(
    sink: &ViewerSink,
    info: &RunInfo,
    s: &Scenario,
    parts: &RigParts,
    scale: Option<f64>,
) -> Result<ViewerStream, ViewerError> {
    viewer::Viewer::open(
        sink,
        info,
        &viewer_geometry(s, parts),
        &viewer::ViewerOptions {
            motion_scale: scale.unwrap_or(1.0),
            ..viewer::ViewerOptions::default()
        },
    )
}

/// Without the `viewer` feature there is no sink to open.
#[cfg(not(feature = "viewer"))]
fn open_viewer(
    sink: &ViewerSink,
    _info: &RunInfo,
    _s: &Scenario,
    _parts: &RigParts,
    _scale: Option<f64>,
) -> Result<ViewerStream, ViewerError> {
    match *sink {}
}

/// The deck's geometry for the viewer, from the scenario's sections and lasers.
#[cfg(feature = "viewer")]
fn viewer_geometry(s: &Scenario, parts: &RigParts) -> viewer::DeckGeometry {
    let secs = s.deck.sections.sections();
    let fl = |f: &plant::section::FlapGeometry| viewer::FlapGeometry {
        hinge_x_m: f.hinge_x_m,
        chord_m: f.chord_m,
        length_m: f.length_m,
    };
    let mut g = viewer::DeckGeometry::smartbridge();
    g.core_width_m = secs[0].trailing.hinge_x_m - secs[0].leading.hinge_x_m;
    g.width_m = s.deck.aero.width_m;
    for (j, sec) in secs.iter().enumerate().take(4) {
        g.sections[j] = viewer::SectionGeometry {
            y_m: sec.y_m,
            span_m: sec.span_m,
            leading: fl(&sec.leading),
            trailing: fl(&sec.trailing),
        };
    }
    g.lasers_xy_m = parts.lasers.positions().map(|(x, y)| [x, y]);
    g
}

/// The release as a sentence ("released: upwind edge lifted 45 mm").
pub fn release_text(s: &Scenario) -> String {
    use plant::release::{Edge, Release};
    match &s.release {
        Some(Release::Heave { height_mm }) => format!("released: deck lifted {height_mm} mm"),
        Some(Release::Edge { edge, height_mm }) => format!(
            "released: {} edge lifted {height_mm} mm",
            match edge {
                Edge::Upwind => "upwind",
                Edge::Downwind => "downwind",
            }
        ),
        Some(Release::Corner { corner, height_mm }) => {
            format!("released: corner at laser {corner:?} lifted {height_mm} mm")
        }
        Some(Release::Point {
            x_m,
            y_m,
            height_mm,
        }) => format!("released: point (x {x_m} m, y {y_m} m) lifted {height_mm} mm"),
        Some(Release::Lasers { readings_mm: l }) => format!(
            "released where the lasers read L1 {:.2}, L2 {:.2}, L3 {:.2}, L4 {:.2} mm",
            l[0], l[1], l[2], l[3]
        ),
        None => "started at rest".into(),
    }
}

fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn summarize(
    s: &Scenario,
    obs: &RunObserver,
    summary: &RunSummary,
    parts: &RigParts,
    fit_err: f64,
    recording: Option<PathBuf>,
) -> RunReport {
    let ser = &obs.series;
    let rec_dt = s.run.engine.record_period_s;
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // The verdict is the deck's own motion in the wind: after a safety trip the wind is off
    // and the deck decays whatever it did before, so only the frames up to the trip count.
    let n_pre = obs.safety_trip_step.map_or(ser.h.len(), |k| {
        let rec_steps = (rec_dt / obs.step_s).round().max(1.0) as u64;
        ((k / rec_steps) as usize + 1).min(ser.h.len())
    });
    let lowest_mode_hz = lowest_mode_hz(s);
    let classification = classify_run(
        &ser.h[..n_pre],
        &ser.a[..n_pre],
        &ser.b[..n_pre],
        rec_dt,
        &ClassifyOptions::with_lowest_mode_hz(lowest_mode_hz),
    );
    let (verdict, verdict_note) = match &classification {
        Ok(c) => (c.verdict, c.undetermined.clone()),
        Err(e) => (Verdict::Undetermined, Some(format!("no analysis: {e}"))),
    };
    let classification = classification.ok();
    let safety_trip_s = obs.safety_trip_step.map(|k| k as f64 * obs.step_s);
    let stop_reason = stop_text(&summary.reason);
    let outcome = match (&summary.reason, safety_trip_s) {
        (StopReason::Completed, None) => "completed".to_string(),
        (StopReason::Completed, Some(t)) => {
            format!("completed; the safety switch turned the wind off at {t:.3} s")
        }
        (_, _) => stop_reason.clone(),
    };
    let trigger = obs.trigger_step.or(parts.trigger_step);
    let window_start_s = trigger.map_or(0.0, |k| k as f64 * obs.step_s);
    let metrics = metric_params(s).and_then(|p| {
        let w = Window::from_time(window_start_s, 6.0, rec_dt).ok()?;
        let flap_rates: Vec<&[f64]> = ser.flap_rates.iter().map(|v| v.as_slice()).collect();
        let m = analysis::MotionSeries {
            h_dot_m_s: &ser.hd,
            alpha_dot_rad_s: &ser.ad,
            beta_dot_rad_s: &ser.bd,
            flap_rates_rad_s: &flap_rates,
        };
        metrics(&m, w, &p).ok()
    });
    RunReport {
        scenario: s.name.clone(),
        recording,
        stop_reason,
        outcome,
        stop_kind: StopKind::of(&summary.reason),
        completed: summary.reason == StopReason::Completed,
        simulated_s: summary.t_end_s,
        peak_h_mm: peak(&ser.h) * 1e3,
        peak_alpha_deg: peak(&ser.a).to_degrees(),
        peak_beta_deg: peak(&ser.b).to_degrees(),
        peak_laser_mm: ser.peak_laser_m * 1e3,
        peak_flap_deg: ser.peak_flap_rad.to_degrees(),
        verdict,
        verdict_note,
        lowest_mode_hz,
        fluttered: verdict == Verdict::Fluttering,
        diverged: verdict == Verdict::Diverging,
        classification,
        safety_trip_s,
        control_trigger_s: trigger.map(|k| k as f64 * obs.step_s),
        metrics,
        rfa_fit_max_rel_error: fit_err,
    }
}

/// The structure's lowest uncoupled natural frequency (still air), Hz.
pub fn lowest_mode_hz(s: &Scenario) -> Option<f64> {
    let st = s.deck.structure.to_structure().ok()?;
    st.uncoupled_frequencies_rad_s()
        .into_iter()
        .filter(|w| w.is_finite() && *w > 0.0)
        .map(|w| w / std::f64::consts::TAU)
        .reduce(f64::min)
}

/// Inertial parameters of the metrics from the deck's structure and its flaps (mass from
/// the sections' flap geometry; hinge inertia: the flap-actuator crate's rigid-body estimate).
fn metric_params(s: &Scenario) -> Option<MetricParams> {
    let st = s.deck.structure.to_structure().ok()?;
    let m = st.mass_matrix();
    let sections = s.deck.sections.sections();
    let flap_mass_kg = sections.first()?.leading.mass_kg;
    Some(MetricParams {
        deck_mass_kg: m[(0, 0)],
        pitch_inertia_kg_m2: m[(1, 1)],
        roll_inertia_kg_m2: m[(2, 2)],
        flap_hinge_inertia_kg_m2: flap_actuator::FlapInertia::smartbridge_estimate()
            .hinge_inertia_kg_m2,
        flap_mass_kg,
        weight: None,
    })
}

/// The output folder default: `out/`.
pub fn default_out_dir() -> &'static Path {
    Path::new("out")
}
