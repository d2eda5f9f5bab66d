//! A scenario run in memory: the frames at the recording rate, without writing a file.
//!
//! `compare`, `synth`, `identify` and `diagnose` replay many runs; they need the series, not
//! a recording. The frames are exactly those `flutterlab run` records (same builder, same
//! engine, same sensor models), so a replay and a recording of one scenario agree bit for bit.

use crate::error::{Context, Result};
use recorder::Frame;
use scenarios::schema::Scenario;
use sim_core::StopReason;
use sim_core::system::{Event, Flow, Observer, View};

use crate::build;
use crate::parts::{DeckPlant, RigParts};
use crate::run::frame;

/// The frames of a run and why it ended.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// One frame per recording tick (`run.engine.record_period_s`), the first at step 0.
    pub frames: Vec<Frame>,
    /// Base step, ns (a frame's time is `step × step_ns`).
    pub step_ns: u64,
    /// Why the run ended.
    pub stop: StopReason,
    /// Step at which the safety switch turned the wind off, if it did.
    pub safety_trip_step: Option<u64>,
    /// Step at which the control law was triggered, if it was.
    pub trigger_step: Option<u64>,
}

impl Simulated {
    /// The time of frame `i`, s.
    pub fn t_s(&self, i: usize) -> f64 {
        recorder::step_time_s(self.frames[i].step, self.step_ns)
    }
}

struct Collect {
    frames: Vec<Frame>,
    trip: Option<u64>,
    trigger: Option<u64>,
}

impl Observer<DeckPlant, RigParts> for Collect {
    fn on_tick(&mut self, view: &View<'_, DeckPlant, RigParts>) -> Flow {
        self.frames.push(frame(view));
        Flow::Continue
    }
    fn on_event(&mut self, ev: &Event) {
        match ev.name {
            "safety_trip" => {
                self.trip.get_or_insert(ev.step);
            }
            "control_trigger" => {
                self.trigger.get_or_insert(ev.step);
            }
            _ => {}
        }
    }
}

/// Runs `s` for its `run.duration_s` and returns the frames.
pub fn simulate(s: &Scenario) -> Result<Simulated> {
    simulate_with(s, |_| {})
}

/// [`simulate`] with a hook that may change the discrete parts before the run.
pub fn simulate_with(s: &Scenario, customize: impl FnOnce(&mut RigParts)) -> Result<Simulated> {
    let (deck, _) = build::deck(s)?;
    let x0 = build::initial_state(s, &deck)?;
    let plant = DeckPlant { deck };
    let mut parts = build::parts(s, &plant)?;
    customize(&mut parts);
    let (engine, n_steps) = build::engine(s)?;
    let per_record = (s.run.engine.record_period_s / s.run.engine.base_step_s).round() as u64;
    let mut obs = Collect {
        frames: Vec::with_capacity((n_steps / per_record.max(1) + 2) as usize),
        trip: None,
        trigger: None,
    };
    let summary = engine
        .run(&plant, &mut parts, &x0, n_steps, &mut [&mut obs])
        .with_context(|| format!("simulating {}", s.name))?;
    Ok(Simulated {
        frames: obs.frames,
        step_ns: (s.run.engine.base_step_s * 1e9).round() as u64,
        stop: summary.reason,
        safety_trip_step: obs.trip,
        trigger_step: obs.trigger,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The in-memory frames equal the recorded ones (same scenario, same seed).
    #[test]
    fn frames_match_the_recording() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/ch10_case1_none.ron"
        );
        let text = std::fs::read_to_string(path).unwrap();
        let mut s: Scenario = scenarios::load_validated(path, &[]).unwrap();
        s.run.duration_s = 0.5;
        let sim = simulate(&s).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let opts = crate::run::RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        };
        let rep = crate::run::run(&s, &text, &opts).unwrap();
        let rec = recorder::read_recording(rep.recording.unwrap()).unwrap();
        assert_eq!(rec.frames.len(), sim.frames.len());
        assert_eq!(rec.frames, sim.frames);
        assert_eq!(sim.stop, StopReason::Completed);
    }
}
