//! The built-in controllers: fixed flaps, the amplitude-gain / delay law, and the trigger.

use crate::config::{
    AmplitudePhaseConfig, ControllerConfig, FixedConfig, HeaveSense, LawInput, TriggerConfig,
};
use crate::interface::{
    BoardInputs, ControlEvent, Controller, ControllerState, DelayLineState, Edge, FlapSetpoints,
    N_FLAPS, flap_of_index,
};
use crate::{ControlError, StateError};

/// The longest delay a law may ask for, s (a guard against unit mistakes such as ms in a
/// `delay_s` field).
pub const MAX_DELAY_S: f64 = 10.0;

/// The number of ticks realizing a delay: τ / tick rounded to the nearest integer (halves
/// away from zero). At 200 Hz the seed's delays 30, 135 and 295 ms are exactly 6, 27, 59
/// ticks; a phase given at a design frequency generally is not (Table 14.2: 65° at
/// 12.95 rad/s is 87.6 ms → 18 ticks = 90 ms), so the realized delay, not the asked one,
/// decides the phase: φ(ω) = ω · n · tick.
pub fn delay_ticks(delay_s: f64, tick_s: f64) -> Result<usize, ControlError> {
    if !(tick_s.is_finite() && tick_s > 0.0) {
        return Err(ControlError::BadTick { tick_s });
    }
    if !(delay_s.is_finite() && (0.0..=MAX_DELAY_S).contains(&delay_s)) {
        return Err(ControlError::BadDelay {
            delay_s,
            max_s: MAX_DELAY_S,
        });
    }
    Ok((delay_s / tick_s).round() as usize)
}

/// A delay of `n` ticks as a ring buffer: `push(x_k)` returns x_{k−n}. Before n samples
/// have been pushed it returns `T::default()` (0: the input is taken as 0 before the
/// controller starts). The built-in laws keep one per flap (`f64`); the rig's control delay
/// is one of [`crate::FlapSetpoints`].
#[derive(Clone, Debug)]
pub struct DelayLine<T = f64> {
    buf: Vec<T>,
    head: usize,
}

impl<T: Copy + Default> DelayLine<T> {
    /// A delay of `n_ticks`, all slots `T::default()`.
    pub fn new(n_ticks: usize) -> Self {
        Self {
            buf: vec![T::default(); n_ticks],
            head: 0,
        }
    }
    /// The delay, ticks.
    pub fn ticks(&self) -> usize {
        self.buf.len()
    }
    /// Push x_k, return x_{k−n} (`T::default()` before n pushes; x_k itself for n = 0).
    pub fn push(&mut self, x: T) -> T {
        if self.buf.is_empty() {
            return x;
        }
        let out = std::mem::replace(&mut self.buf[self.head], x);
        self.head = (self.head + 1) % self.buf.len();
        out
    }
    /// What the next push returns: x_{k−n+1} once x_k has been pushed; `None` for a delay of
    /// 0 ticks.
    pub fn peek(&self) -> Option<T> {
        self.buf.get(self.head).copied()
    }
    /// Every slot back to `T::default()`.
    pub fn clear(&mut self) {
        self.fill(T::default());
    }
    /// Every slot at `x`: the line after `x` has been pushed for at least its delay.
    pub fn fill(&mut self, x: T) {
        self.buf.fill(x);
        self.head = 0;
    }
    /// Its buffer and head.
    pub fn state(&self) -> DelayLineState<T> {
        DelayLineState {
            buffer: self.buf.clone(),
            head: self.head,
        }
    }
    /// Back into `s`, taken from a line of the same delay.
    pub fn restore(&mut self, s: &DelayLineState<T>) -> Result<(), StateError> {
        if s.buffer.len() != self.buf.len() {
            return Err(StateError::DelayLength {
                ticks: self.buf.len(),
                saved: s.buffer.len(),
            });
        }
        if s.head >= self.buf.len().max(1) {
            return Err(StateError::DelayHead {
                head: s.head,
                ticks: self.buf.len(),
            });
        }
        self.buf.copy_from_slice(&s.buffer);
        self.head = s.head;
        Ok(())
    }
}

/// All flaps held at fixed angles.
#[derive(Clone, Debug)]
pub struct FixedFlaps {
    setpoints: FlapSetpoints,
}

impl FixedFlaps {
    /// The flaps at `cfg`'s angles.
    pub fn new(cfg: &FixedConfig) -> Self {
        Self {
            setpoints: FlapSetpoints {
                rad: cfg.angles_deg.map(f64::to_radians),
            },
        }
    }
}

impl Controller for FixedFlaps {
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        check_inputs(inp)?;
        Ok(self.setpoints)
    }
    fn reset(&mut self) {}
    fn name(&self) -> &str {
        "fixed"
    }
    fn snapshot_state(&self) -> Option<ControllerState> {
        Some(ControllerState::Fixed)
    }
    fn restore_state(&mut self, state: &ControllerState) -> Result<(), StateError> {
        match state {
            ControllerState::Fixed => Ok(()),
            other => Err(mismatch("fixed", other)),
        }
    }
}

/// One controlled flap: gain and delay line.
#[derive(Clone, Debug)]
struct FlapLaw {
    gain: f64,
    delay: DelayLine,
}

/// α_{x,j}(t_k) = A_{x,j} · x_j(t_{k−n_x}), clamped to ±limit, for each flap (edge x,
/// section j); x_j is α, h or h_j by [`LawInput`], the heaves times the law's
/// [`crate::config::HeaveSense`] sign (−1 when read positive up). Flaps without a law are
/// held at 0.
#[derive(Clone, Debug)]
pub struct AmplitudePhase {
    input: LawInput,
    /// Factor on the heave inputs: [`crate::config::HeaveSense::sign`] (1 for pitch input).
    heave_sign: f64,
    flaps: [Option<FlapLaw>; N_FLAPS],
    limit_rad: f64,
    name: String,
}

impl AmplitudePhase {
    /// The law of `cfg` ticking every `tick_s` s (its delays rounded to whole ticks).
    pub fn new(cfg: &AmplitudePhaseConfig, tick_s: f64) -> Result<Self, ControlError> {
        let issues = ControllerConfig::AmplitudePhase(cfg.clone()).check();
        if !issues.is_empty() {
            return Err(ControlError::InvalidConfig(issues));
        }
        let sections = cfg.sections.resolve().map_err(ControlError::Sections)?;
        let mut flaps: [Option<FlapLaw>; N_FLAPS] = Default::default();
        for (i, slot) in flaps.iter_mut().enumerate() {
            let (edge, j) = flap_of_index(i);
            let law = match edge {
                Edge::Leading => cfg.leading,
                Edge::Trailing => cfg.trailing,
            };
            let (Some(law), Some(section_gain)) = (law, sections[j]) else {
                continue;
            };
            let n = delay_ticks(law.timing.delay_s(), tick_s)?;
            *slot = Some(FlapLaw {
                gain: section_gain.unwrap_or(law.gain.value()),
                delay: DelayLine::new(n),
            });
        }
        let up = cfg.heave_positive == HeaveSense::Up;
        let name = match (cfg.input, up) {
            (LawInput::Pitch, _) => "amplitude-phase (pitch input)",
            (LawInput::Heave, false) => "amplitude-phase (heave input)",
            (LawInput::Heave, true) => "amplitude-phase (heave input, positive up)",
            (LawInput::LocalHeave, false) => "decentralized amplitude-phase (local heave input)",
            (LawInput::LocalHeave, true) => {
                "decentralized amplitude-phase (local heave input, positive up)"
            }
        };
        Ok(Self {
            input: cfg.input,
            heave_sign: cfg.heave_positive.sign(),
            flaps,
            limit_rad: cfg.limit_deg.to_radians(),
            name: name.to_string(),
        })
    }

    /// Gain and delay (ticks) of flap `index`, `None` if the flap is held at 0.
    pub fn flap_law(&self, index: usize) -> Option<(f64, usize)> {
        self.flaps[index]
            .as_ref()
            .map(|f| (f.gain, f.delay.ticks()))
    }
}

/// The deck signal x(t) that flap `index` follows, with the law's heave sign applied.
fn law_input(input: LawInput, heave_sign: f64, inp: &BoardInputs, index: usize) -> f64 {
    let (_, section) = flap_of_index(index);
    match input {
        LawInput::Pitch => inp.alpha_rad,
        LawInput::Heave => heave_sign * inp.h_m,
        LawInput::LocalHeave => heave_sign * inp.local_heave_m[section],
    }
}

impl Controller for AmplitudePhase {
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        check_inputs(inp)?;
        let mut out = FlapSetpoints::ZERO;
        for (i, slot) in self.flaps.iter_mut().enumerate() {
            let Some(f) = slot else { continue };
            let x = law_input(self.input, self.heave_sign, inp, i);
            out.rad[i] = f.gain * f.delay.push(x);
        }
        Ok(out.clamped(self.limit_rad))
    }
    fn reset(&mut self) {
        for f in self.flaps.iter_mut().flatten() {
            f.delay.clear();
        }
    }
    /// Every delay line full of the held input: the set-points are A·x(0) (clamped).
    fn hold(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        check_inputs(inp)?;
        let mut out = FlapSetpoints::ZERO;
        for (i, slot) in self.flaps.iter_mut().enumerate() {
            let Some(f) = slot else { continue };
            let x = law_input(self.input, self.heave_sign, inp, i);
            f.delay.fill(x);
            out.rad[i] = f.gain * x;
        }
        Ok(out.clamped(self.limit_rad))
    }
    fn name(&self) -> &str {
        &self.name
    }
    fn snapshot_state(&self) -> Option<ControllerState> {
        let delays = self
            .flaps
            .iter()
            .map(|f| f.as_ref().map(|f| f.delay.state()))
            .collect();
        Some(ControllerState::AmplitudePhase { delays })
    }
    fn restore_state(&mut self, state: &ControllerState) -> Result<(), StateError> {
        let ControllerState::AmplitudePhase { delays } = state else {
            return Err(mismatch("amplitude-phase", state));
        };
        if delays.len() != N_FLAPS {
            return Err(StateError::DelayLines {
                saved: delays.len(),
                expected: N_FLAPS,
            });
        }
        for (i, (slot, saved)) in self.flaps.iter_mut().zip(delays).enumerate() {
            let flap = crate::FLAP_CHANNELS[i];
            match (slot, saved) {
                (Some(f), Some(d)) => f.delay.restore(d).map_err(|e| StateError::Flap {
                    flap,
                    cause: Box::new(e),
                })?,
                (None, None) => {}
                (Some(_), None) => return Err(StateError::ControlledHere { flap }),
                (None, Some(_)) => return Err(StateError::HeldHere { flap }),
            }
        }
        Ok(())
    }
}

/// Flaps at 0 until any |laser| exceeds the threshold, then the inner controller.
pub struct Triggered {
    threshold_mm: f64,
    run_inner_before: bool,
    inner: Box<dyn Controller>,
    tick: u64,
    fired_at: Option<u64>,
    events: Vec<ControlEvent>,
    name: String,
}

impl Triggered {
    /// The trigger of `cfg` around its inner controller, ticking every `tick_s` s.
    pub fn new(cfg: &TriggerConfig, tick_s: f64) -> Result<Self, ControlError> {
        let issues = ControllerConfig::Triggered(cfg.clone()).check();
        if !issues.is_empty() {
            return Err(ControlError::InvalidConfig(issues));
        }
        let inner = cfg.inner.build(tick_s)?;
        let name = format!(
            "{} (triggered at |laser| > {} mm)",
            inner.name(),
            cfg.threshold_mm
        );
        Ok(Self {
            threshold_mm: cfg.threshold_mm,
            run_inner_before: cfg.run_inner_before_trigger,
            inner,
            tick: 0,
            fired_at: None,
            events: Vec::new(),
            name,
        })
    }
    /// The tick at which the trigger fired, if it has.
    pub fn fired_at(&self) -> Option<u64> {
        self.fired_at
    }
}

impl Controller for Triggered {
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        check_inputs(inp)?;
        let tick = self.tick;
        self.tick += 1;
        if self.fired_at.is_none()
            && let Some(laser) = inp
                .lasers_mm
                .iter()
                .position(|l| l.abs() > self.threshold_mm)
        {
            self.fired_at = Some(tick);
            self.events.push(ControlEvent::Triggered {
                tick,
                t_s: inp.t_s,
                laser,
                laser_mm: inp.lasers_mm[laser],
                threshold_mm: self.threshold_mm,
            });
            if !self.run_inner_before {
                self.inner.reset();
            }
        }
        if self.fired_at.is_some() {
            self.inner.step(inp)
        } else {
            if self.run_inner_before {
                self.inner.step(inp)?;
            }
            Ok(FlapSetpoints::ZERO)
        }
    }
    fn reset(&mut self) {
        self.inner.reset();
        self.tick = 0;
        self.fired_at = None;
        self.events.clear();
    }
    /// Not fired while held (the trigger looks at the released deck): zero set-points; the
    /// inner law is held too when it runs before the trigger. The tick count is unchanged.
    fn hold(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        check_inputs(inp)?;
        if self.run_inner_before {
            self.inner.hold(inp)?;
        }
        Ok(FlapSetpoints::ZERO)
    }
    fn name(&self) -> &str {
        &self.name
    }
    fn drain_events(&mut self, out: &mut Vec<ControlEvent>) {
        out.append(&mut self.events);
        self.inner.drain_events(out);
    }
    /// `None` when the inner controller's state is opaque.
    fn snapshot_state(&self) -> Option<ControllerState> {
        Some(ControllerState::Triggered {
            tick: self.tick,
            fired_at: self.fired_at,
            pending: self.events.clone(),
            inner: Box::new(self.inner.snapshot_state()?),
        })
    }
    fn restore_state(&mut self, state: &ControllerState) -> Result<(), StateError> {
        let ControllerState::Triggered {
            tick,
            fired_at,
            pending,
            inner,
        } = state
        else {
            return Err(mismatch("triggered", state));
        };
        if let Some(f) = *fired_at
            && f >= *tick
        {
            return Err(StateError::FiredLater {
                fired_at: f,
                tick: *tick,
            });
        }
        self.inner
            .restore_state(inner)
            .map_err(|e| StateError::Inner(Box::new(e)))?;
        self.tick = *tick;
        self.fired_at = *fired_at;
        self.events = pending.clone();
        Ok(())
    }
}

/// The error for a saved state of another kind of controller than `kind`.
fn mismatch(kind: &'static str, saved: &ControllerState) -> StateError {
    let saved = match saved {
        ControllerState::Fixed => "fixed",
        ControllerState::AmplitudePhase { .. } => "amplitude-phase",
        ControllerState::Triggered { .. } => "triggered",
    };
    StateError::OtherKind { kind, saved }
}

fn check_inputs(inp: &BoardInputs) -> Result<(), ControlError> {
    match inp.first_non_finite() {
        Some(field) => Err(ControlError::NonFiniteInput { field }),
        None => Ok(()),
    }
}

impl ControllerConfig {
    /// Build the controller for a control tick of `tick_s` seconds (0.005 on the rig).
    pub fn build(&self, tick_s: f64) -> Result<Box<dyn Controller>, ControlError> {
        if !(tick_s.is_finite() && tick_s > 0.0) {
            return Err(ControlError::BadTick { tick_s });
        }
        let issues = self.check();
        if !issues.is_empty() {
            return Err(ControlError::InvalidConfig(issues));
        }
        Ok(match self {
            ControllerConfig::Fixed(c) => Box::new(FixedFlaps::new(c)),
            ControllerConfig::AmplitudePhase(c) => Box::new(AmplitudePhase::new(c, tick_s)?),
            ControllerConfig::Triggered(c) => Box::new(Triggered::new(c, tick_s)?),
            ControllerConfig::Plugin(c) => Box::new(c.build(tick_s)?),
        })
    }
}
