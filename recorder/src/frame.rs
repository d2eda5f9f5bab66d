//! Plain-data samples the engine fills at each recording tick.
//!
//! All quantities are SI (see `docs/conventions.md`) except where the field name says
//! otherwise (`lasers_mm`). Signs follow the conventions page: h down, α nose-up, β side B
//! down, flap angles in the sense of positive pitch.

use serde::{Deserialize, Serialize};

pub use smartbridge::FLAP_NAMES;

/// True state of the deck's generalized coordinates and their rates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DeckSample {
    /// Heave, m, positive down.
    pub h_m: f64,
    /// Pitch, rad, positive nose-up.
    pub alpha_rad: f64,
    /// Roll, rad, positive side B down.
    pub beta_rad: f64,
    /// Heave rate, m/s.
    pub h_dot_m_s: f64,
    /// Pitch rate, rad/s.
    pub alpha_dot_rad_s: f64,
    /// Roll rate, rad/s.
    pub beta_dot_rad_s: f64,
}

/// The deck state as the rig derives it from the four (quantized) lasers (Eq 5.2).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DerivedSample {
    /// Derived heave, m.
    pub h_m: f64,
    /// Derived pitch, rad.
    pub alpha_rad: f64,
    /// Derived roll, rad.
    pub beta_rad: f64,
    /// Local heave of sections S1..S4, m (h_j = h + y_j β, Eq 13.2).
    pub local_heave_m: [f64; 4],
}

/// One flap's actuator signals.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FlapSample {
    /// Angle set-point given to the positioning controller, rad.
    pub setpoint_rad: f64,
    /// True flap angle, rad.
    pub angle_rad: f64,
    /// Angle as the encoder reports it (quantized), rad.
    pub measured_angle_rad: f64,
    /// True flap angular rate, rad/s.
    pub rate_rad_s: f64,
    /// Motor armature current, A.
    pub current_a: f64,
    /// Motor armature voltage, V.
    pub voltage_v: f64,
}

/// Wind at this tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WindSample {
    /// Mean (nominal) wind speed of the run, m/s.
    pub mean_mps: f64,
    /// Wind speed as the wall pitot tube reports it, m/s.
    pub pitot_mps: f64,
    /// Instantaneous wind speed at sections S1..S4, m/s.
    pub section_mps: [f64; 4],
}

/// Everything recorded at one recording tick.
///
/// The time of the frame is `step × step_ns` (see [`crate::RunInfo::step_ns`]); the frame
/// carries only the integer step counter.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Frame {
    /// Integer step counter of the engine (base steps since the start of the run).
    pub step: u64,
    /// True deck state.
    pub deck: DeckSample,
    /// Laser readings L1..L4 as quantized by the sensors, mm, positive down.
    pub lasers_mm: [f64; 4],
    /// Deck state derived from the lasers as the rig does.
    pub derived: DerivedSample,
    /// The eight flaps in the order of [`FLAP_NAMES`].
    pub flaps: [FlapSample; 8],
    /// Wind.
    pub wind: WindSample,
}

/// Kinds of run events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The deck was released from its initial (pulled-up) position.
    Release,
    /// The control law was switched on (e.g. a laser exceeded the trigger threshold).
    ControlTrigger,
    /// The safety system tripped (e.g. a laser exceeded 40 mm: wind off).
    SafetyTrip,
    /// The run was aborted; the text gives the reason.
    Abort,
    /// Any other noteworthy occurrence.
    Note,
}

/// A run event: a time (step) and a text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Step counter at which the event happened.
    pub step: u64,
    /// What happened.
    pub kind: EventKind,
    /// Free text (reason, values).
    pub text: String,
}

/// Simulation time in seconds of a step counter: `step × step_ns / 1e9`, computed from the
/// exact integer nanosecond count (exact for runs shorter than 2^53 ns ≈ 104 days).
pub fn step_time_s(step: u64, step_ns: u64) -> f64 {
    let ns = u128::from(step) * u128::from(step_ns);
    ns as f64 / 1e9
}
