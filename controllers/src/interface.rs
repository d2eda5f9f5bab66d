//! The plain-data interface every controller shares: what the rig's control board sees
//! ([`BoardInputs`]), what it sends to the flap drives ([`FlapSetpoints`]), the
//! [`Controller`] trait, and the [`ControlEvent`]s a controller reports to the engine.
//!
//! The two data structs are `#[repr(C)]` with fixed-size `f64` arrays only, so the same
//! layout can later cross the C ABI of run-time plugins unchanged.

use serde::{Deserialize, Serialize};

use crate::{ControlError, StateError};

pub use smartbridge::{
    Edge, FLAP_CHANNELS, N_FLAPS, N_LASERS, N_SECTIONS, flap_index, flap_of_index,
};
/// The control board's loop rate on the rig (ch. 5: CAN bus, 200 Hz loop), Hz.
pub const RIG_TICK_HZ: f64 = 200.0;
/// The flaps' software limit (ch. 5), degrees. Built-in laws clamp their set-points to it.
pub const SOFTWARE_LIMIT_DEG: f64 = 30.0;

/// Everything the rig's control board sees at one tick, in the units and signs of
/// `docs/conventions.md`. Filled by the engine from the sensor models (lasers, encoders,
/// motor current, pitot); `h_m`, `alpha_rad`, `beta_rad` and `local_heave_m` are the values
/// the board derives from the lasers (Eq 5.2), not the true deck state.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoardInputs {
    /// Time of this tick, s (tick counter × tick period, computed by the engine).
    pub t_s: f64,
    /// Laser readings L1..L4, mm, positive down (deck displacement at the corners).
    pub lasers_mm: [f64; N_LASERS],
    /// Heave derived from the lasers, m, positive down.
    pub h_m: f64,
    /// Pitch derived from the lasers, rad, positive nose-up.
    pub alpha_rad: f64,
    /// Roll derived from the lasers, rad, positive when side B goes down.
    pub beta_rad: f64,
    /// Local heave of sections S1..S4, m, positive down (h + y_j β, from the lasers).
    pub local_heave_m: [f64; N_SECTIONS],
    /// Flap angles from the encoders, rad, order l1..l4, t1..t4, positive like pitch.
    pub flap_angle_rad: [f64; N_FLAPS],
    /// Motor currents, A, same order as the flaps.
    pub motor_current_a: [f64; N_FLAPS],
    /// Wind speed from the pitot tube, m/s.
    pub wind_mps: f64,
}

impl BoardInputs {
    /// The name of the first field holding a NaN or infinity, if any.
    #[inline]
    pub fn first_non_finite(&self) -> Option<&'static str> {
        // every field at once without branches (it vectorizes), then the search for a name
        let finite = |a: &[f64]| a.iter().fold(true, |ok, v| ok & v.is_finite());
        if finite(&[
            self.t_s,
            self.h_m,
            self.alpha_rad,
            self.beta_rad,
            self.wind_mps,
        ]) & finite(&self.lasers_mm)
            & finite(&self.local_heave_m)
            & finite(&self.flap_angle_rad)
            & finite(&self.motor_current_a)
        {
            return None;
        }
        let scalars = [
            ("t_s", self.t_s),
            ("h_m", self.h_m),
            ("alpha_rad", self.alpha_rad),
            ("beta_rad", self.beta_rad),
            ("wind_mps", self.wind_mps),
        ];
        if let Some((name, _)) = scalars.iter().find(|(_, v)| !v.is_finite()) {
            return Some(name);
        }
        let arrays: [(&'static str, &[f64]); 4] = [
            ("lasers_mm", &self.lasers_mm),
            ("local_heave_m", &self.local_heave_m),
            ("flap_angle_rad", &self.flap_angle_rad),
            ("motor_current_a", &self.motor_current_a),
        ];
        arrays
            .iter()
            .find(|(_, a)| a.iter().any(|v| !v.is_finite()))
            .map(|(name, _)| *name)
    }
}

/// Flap angle set-points sent to the eight positioning controllers, rad, order l1..l4,
/// t1..t4, positive like pitch.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlapSetpoints {
    /// Set-points, rad, l1..l4 then t1..t4.
    pub rad: [f64; N_FLAPS],
}

impl FlapSetpoints {
    /// All flaps at 0.
    pub const ZERO: FlapSetpoints = FlapSetpoints {
        rad: [0.0; N_FLAPS],
    };

    /// Set-point of one flap.
    pub fn get(&self, edge: Edge, section: usize) -> f64 {
        self.rad[flap_index(edge, section)]
    }

    /// Every set-point clamped to ±`limit_rad`.
    pub fn clamped(mut self, limit_rad: f64) -> FlapSetpoints {
        for v in &mut self.rad {
            *v = v.clamp(-limit_rad, limit_rad);
        }
        self
    }
}

/// Something a controller reports for the engine to log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ControlEvent {
    /// A trigger fired: control is active from this tick on.
    Triggered {
        /// Index of the controller's tick (0 = first call of `step` after construction or
        /// `reset`).
        tick: u64,
        /// `BoardInputs::t_s` of that tick, s.
        t_s: f64,
        /// The laser that exceeded the threshold first (0-based: L1 is 0).
        laser: usize,
        /// Its reading, mm.
        laser_mm: f64,
        /// The threshold, mm.
        threshold_mm: f64,
    },
}

/// The dynamic state of a built-in controller between two ticks, plain serde data, to save a
/// run and continue it bit for bit ([`Controller::snapshot_state`]). Configuration (gains,
/// delays, thresholds) is not in it: it is restored into a controller built from the same
/// configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ControllerState {
    /// [`crate::FixedFlaps`]: nothing changes.
    Fixed,
    /// [`crate::AmplitudePhase`]: the delay line of each flap (l1..l4, t1..t4), `None` for a
    /// flap held at 0.
    AmplitudePhase {
        /// One per flap.
        delays: Vec<Option<DelayLineState>>,
    },
    /// [`crate::Triggered`]: the tick counter, the tick at which it fired, the events not yet
    /// drained, and the inner controller's state.
    Triggered {
        /// Ticks so far.
        tick: u64,
        /// The tick at which it fired.
        fired_at: Option<u64>,
        /// Events not yet drained.
        pending: Vec<ControlEvent>,
        /// The inner controller's state.
        inner: Box<ControllerState>,
    },
}

/// A delay line's ring buffer and its head ([`crate::DelayLine`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DelayLineState<T = f64> {
    /// The ring buffer, one slot per tick of delay.
    pub buffer: Vec<T>,
    /// The slot the next push replaces.
    pub head: usize,
}

/// A flap controller, stepped once per control tick (200 Hz on the rig; the tick period is
/// fixed when the controller is built).
pub trait Controller: Send {
    /// Compute the set-points for this tick from what the board sees now.
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError>;
    /// Return to the state right after construction (delay lines emptied, triggers re-armed).
    fn reset(&mut self);
    /// The law running while the deck is held still before a release (scenario
    /// `pre_release: Held`): take the state it would have after running for ever on `inp`
    /// (every delay line full of the present input, no trigger fired) and return the
    /// set-points it then gives. Default: one [`Self::step`] on `inp`, all a controller with
    /// opaque state (a plugin) can be asked; its own history is then not at equilibrium.
    fn hold(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        self.step(inp)
    }
    /// A short human-readable name for logs.
    fn name(&self) -> &str;
    /// Move the events raised since the last call into `out` (default: none).
    fn drain_events(&mut self, _out: &mut Vec<ControlEvent>) {}
    /// Its dynamic state, to continue a run later ([`ControllerState`]). Default: `None`, the
    /// state is opaque (plugin controllers, user implementations): a run with it cannot be
    /// saved and restored.
    fn snapshot_state(&self) -> Option<ControllerState> {
        None
    }
    /// Back into `state`, taken from a controller built from the same configuration. The
    /// error says what does not fit. Default: refused (opaque state).
    fn restore_state(&mut self, _state: &ControllerState) -> Result<(), StateError> {
        Err(StateError::Unsupported {
            name: self.name().to_string(),
        })
    }
}

/// What is wrong with a configuration value; `field` is relative to the checked struct,
/// dot-separated, indices as numbers (e.g. `inner.leading.timing.delay_s`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigIssue {
    /// The field's path.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl ConfigIssue {
    /// An issue of `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
    pub(crate) fn prefixed(mut self, prefix: &str) -> Self {
        self.field = if self.field.is_empty() {
            prefix.to_string()
        } else {
            format!("{prefix}.{}", self.field)
        };
        self
    }
}
