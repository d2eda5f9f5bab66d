//! The entity paths the viewer logs (documented in `docs/viewer.md`).
//!
//! 3-D scene (metres, the frame of `docs/conventions.md`, z down):
//! - [`WORLD`]: view coordinates (x forward = downwind, y right = towards side B, z down).
//! - [`REST`]: wireframe of the deck at rest (static), to see the motion against.
//! - [`DECK`]: the deck's pose (translation (0, 0, h), rotation from α and β) per frame;
//!   [`DECK_BODY`] its four section boxes, [`DECK_SUPPORT`] the support arms to the laser
//!   points (static, in the deck frame).
//! - [`flap`]`(i)`: `world/deck/flap_l1` … `flap_t4`, a fixed translation to the hinge line;
//!   its child `…/blade` turns with the flap angle (the plate), `…/setpoint` with the angle
//!   set-point (a wireframe ghost).
//! - [`LASER_HEADS`]: L1..L4 (static points above the deck), [`LASER_BEAMS`]: a line from each
//!   head to the point it measures (x_i, y_i, reading) per frame.
//! - [`WIND`]: one arrow per section, upwind of the deck, length ∝ local wind speed.
//!
//! Time series (one entity per plot; several named series per entity):
//! [`PLOT_H`], [`PLOT_ALPHA`], [`PLOT_BETA`] (true state and as derived from the lasers),
//! [`PLOT_LASERS`], [`plot_flap`]`(i)` (set-point and angle per flap), [`PLOT_CURRENT`],
//! [`PLOT_WIND`]; event markers on the heave plot: [`event_marker`]`(kind)`.
//!
//! Text: [`EVENTS`] (text log of release, control trigger, safety trip, abort, notes) and
//! [`SCENARIO`] (the scenario file, static).

/// Name of the duration timeline (simulation time, from the step counter).
pub const TIMELINE_TIME: &str = "sim_time";
/// Name of the sequence timeline (the engine's integer step counter).
pub const TIMELINE_STEP: &str = "step";

use recorder::{EventKind, FLAP_NAMES};

/// Root of the 3-D scene.
pub const WORLD: &str = "world";
/// The deck at rest (static wireframe).
pub const REST: &str = "world/rest";
/// The moving deck (its transform carries h, α, β).
pub const DECK: &str = "world/deck";
/// The deck's section boxes (in the deck frame).
pub const DECK_BODY: &str = "world/deck/body";
/// Support arms from the deck ends to the laser measurement points.
pub const DECK_SUPPORT: &str = "world/deck/support";
/// Laser heads (static).
pub const LASER_HEADS: &str = "world/lasers/heads";
/// Laser beams (per frame).
pub const LASER_BEAMS: &str = "world/lasers/beams";
/// Wind arrows per section.
pub const WIND: &str = "world/wind";

/// Heave, mm: true and from the lasers.
pub const PLOT_H: &str = "plots/deck/h_mm";
/// Pitch, deg: true and from the lasers.
pub const PLOT_ALPHA: &str = "plots/deck/alpha_deg";
/// Roll, deg: true and from the lasers.
pub const PLOT_BETA: &str = "plots/deck/beta_deg";
/// Laser readings L1..L4, mm.
pub const PLOT_LASERS: &str = "plots/lasers_mm";
/// Motor currents of the eight flaps, A.
pub const PLOT_CURRENT: &str = "plots/current_a";
/// Wind: mean, pitot, sections S1..S4, m/s.
pub const PLOT_WIND: &str = "plots/wind_mps";

/// Text log of the run's events.
pub const EVENTS: &str = "events";
/// The scenario file (static text document).
pub const SCENARIO: &str = "run/scenario";

/// The fixed hinge entity of flap `i` (order of [`FLAP_NAMES`]): `world/deck/flap_l1`, ….
pub fn flap(i: usize) -> String {
    format!("{DECK}/flap_{}", FLAP_NAMES[i])
}

/// The turning plate of flap `i`: `world/deck/flap_l1/blade`.
pub fn flap_blade(i: usize) -> String {
    format!("{}/blade", flap(i))
}

/// The set-point ghost of flap `i`: `world/deck/flap_l1/setpoint`.
pub fn flap_setpoint(i: usize) -> String {
    format!("{}/setpoint", flap(i))
}

/// Parent of the flaps' set-point and angle series.
pub const PLOT_FLAPS: &str = "plots/flaps_deg";

/// Set-point and angle of flap `i`, deg: `plots/flaps_deg/l1`, ….
pub fn plot_flap(i: usize) -> String {
    format!("{PLOT_FLAPS}/{}", FLAP_NAMES[i])
}

/// Snake-case name of an event kind (as in the MCAP recording).
pub fn event_kind_name(kind: EventKind) -> &'static str {
    match kind {
        EventKind::Release => "release",
        EventKind::ControlTrigger => "control_trigger",
        EventKind::SafetyTrip => "safety_trip",
        EventKind::Abort => "abort",
        EventKind::Note => "note",
    }
}

/// Marker of an event on the heave plot: `plots/deck/h_mm/release`, ….
pub fn event_marker(kind: EventKind) -> String {
    format!("{PLOT_H}/{}", event_kind_name(kind))
}

/// Every path a run with frames logs (event markers only appear with their events).
pub fn frame_paths() -> Vec<String> {
    let mut v: Vec<String> = [
        WORLD,
        REST,
        DECK,
        DECK_BODY,
        DECK_SUPPORT,
        LASER_HEADS,
        LASER_BEAMS,
        WIND,
        PLOT_H,
        PLOT_ALPHA,
        PLOT_BETA,
        PLOT_LASERS,
        PLOT_CURRENT,
        PLOT_WIND,
        SCENARIO,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for i in 0..FLAP_NAMES.len() {
        v.extend([flap(i), flap_blade(i), flap_setpoint(i), plot_flap(i)]);
    }
    v
}
