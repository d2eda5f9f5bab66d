//! Flap controllers of the SmartBridge: the plain-data interface shared by built-in laws and
//! (later) run-time plugins, and the seed's control laws.
//!
//! * [`interface`]: [`BoardInputs`] (what the control board sees at a tick), [`FlapSetpoints`],
//!   the [`Controller`] trait, [`ControlEvent`].
//! * [`config`]: the serde configuration [`ControllerConfig`] and its checks.
//! * [`laws`]: fixed flaps, the amplitude-gain / phase-shift law realized as a delay (Eq 10.1,
//!   10.2, 13.1) on pitch, heave or local heave (Eq 13.2), section masks (the seed's `A6000`),
//!   and the 40 mm trigger of ch. 14.
//! * [`presets`]: ch. 10 cases I–IV, Table 14.2 and Table 14.3.
//! * [`plugin`]: controllers loaded at run time from shared libraries through the C ABI of
//!   `flutterlab-plugin-abi` ([`PluginConfig`], [`load_library`], [`PluginController`]).
//!
//! Who limits what: the built-in laws clamp their set-points to ±`limit_deg` (default the
//! rig's 30° software limit), i.e. the control board never sends more. The flap actuator's
//! positioning controller (crate `flap-actuator`) applies the same software limit to the
//! reference it receives from any controller, including plugins, and the hard stop at 45° is
//! mechanical (also the actuator's). A controller may therefore rely on neither, and the
//! actuator must not rely on the controller.
//!
//! Signs follow `docs/conventions.md`: flap angles positive in the sense of positive pitch
//! (nose-up), heave positive down; the law is α_x(t) = A · x(t − τ) with these signs.

#![warn(missing_docs)]

pub mod config;
pub mod interface;
pub mod laws;
pub mod plugin;
pub mod presets;

pub use config::{
    AmplitudePhaseConfig, ControllerConfig, EdgeLaw, FixedConfig, Gain, HeaveSense, LawInput,
    Sections, Timing, TriggerConfig, parse_section_notation,
};
pub use interface::{
    BoardInputs, ConfigIssue, ControlEvent, Controller, Edge, FLAP_CHANNELS, FlapSetpoints,
    N_FLAPS, N_LASERS, N_SECTIONS, RIG_TICK_HZ, SOFTWARE_LIMIT_DEG, flap_index, flap_of_index,
};
pub use laws::{AmplitudePhase, DelayLine, FixedFlaps, MAX_DELAY_S, Triggered, delay_ticks};
pub use plugin::{
    Manifest, ParamInfo, PluginConfig, PluginController, PluginError, PluginLibrary, load_library,
};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The configuration has issues (each with its field).
    #[error("invalid controller configuration: {}", join(.0))]
    InvalidConfig(Vec<ConfigIssue>),
    /// The section selection is not usable.
    #[error(transparent)]
    Sections(#[from] SectionNotationError),
    /// The control tick is not a positive finite time.
    #[error("control tick must be a positive finite time, found {tick_s} s")]
    BadTick {
        /// The tick, s.
        tick_s: f64,
    },
    /// A delay outside [0, MAX_DELAY_S].
    #[error("delay {delay_s} s outside [0, {max_s}] s")]
    BadDelay {
        /// The delay, s.
        delay_s: f64,
        /// The largest delay, s.
        max_s: f64,
    },
    /// A board input is NaN or infinite.
    #[error("board input `{field}` is not finite")]
    NonFiniteInput {
        /// Which input.
        field: &'static str,
    },
    /// A failure reported by a controller implementation (e.g. a plugin).
    #[error("controller `{name}` failed: {message}")]
    Failed {
        /// The controller's name.
        name: String,
        /// What it reported.
        message: String,
    },
}

/// A seed section notation (`A6000`, `A12-12-0-0`) that does not decode
/// ([`parse_section_notation`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SectionNotationError {
    /// The notation does not start with `A`.
    #[error("section notation `{notation}`: must start with `A` ({SECTION_NOTATION_EXPECTED})")]
    NoPrefix {
        /// The notation as written.
        notation: String,
    },
    /// The notation does not have one gain per section.
    #[error("section notation `{notation}`: found {found} gains ({SECTION_NOTATION_EXPECTED})")]
    GainCount {
        /// The notation as written.
        notation: String,
        /// The number of gains found.
        found: usize,
    },
    /// A gain is not a finite non-negative number.
    #[error(
        "section notation `{notation}`: `{gain}` is not a non-negative number \
         ({SECTION_NOTATION_EXPECTED})"
    )]
    BadGain {
        /// The notation as written.
        notation: String,
        /// The gain as written.
        gain: String,
    },
}

const SECTION_NOTATION_EXPECTED: &str =
    "expected `A` and four section gains, e.g. `A6000` or `A12-12-0-0`";

/// Why a saved state does not fit a controller ([`Controller::restore_state`]); the saved
/// state is meant to come from a controller built from the same configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The controller does not implement saving and restoring its state.
    #[error("controller `{name}` does not support saving and restoring its state")]
    Unsupported {
        /// The controller's name.
        name: String,
    },
    /// A plugin controller: the plugin ABI cannot save or restore its state.
    #[error(
        "plugin controller `{name}`: its state is opaque (the plugin ABI cannot save or \
         restore it)"
    )]
    OpaquePlugin {
        /// The controller's name.
        name: String,
    },
    /// The saved state is of another kind of controller.
    #[error("a {kind} controller cannot take the state of a {saved} controller")]
    OtherKind {
        /// This controller's kind (`fixed`, `amplitude-phase`, `triggered`).
        kind: &'static str,
        /// The saved state's kind.
        saved: &'static str,
    },
    /// A saved delay line of another length.
    #[error("delay line of {ticks} ticks, the saved one has {saved}")]
    DelayLength {
        /// This line's delay, ticks.
        ticks: usize,
        /// The saved line's, ticks.
        saved: usize,
    },
    /// A saved delay line whose head is outside it.
    #[error("delay line head {head} outside its {ticks} ticks")]
    DelayHead {
        /// The saved head.
        head: usize,
        /// The line's delay, ticks.
        ticks: usize,
    },
    /// An amplitude-phase state without one entry per flap.
    #[error("amplitude-phase: {saved} saved delay lines, expected {expected}")]
    DelayLines {
        /// Entries saved.
        saved: usize,
        /// Flaps ([`N_FLAPS`]).
        expected: usize,
    },
    /// A flap's saved delay line does not fit.
    #[error("amplitude-phase {flap}: {cause}")]
    Flap {
        /// The flap (l1..l4, t1..t4).
        flap: &'static str,
        /// Why its line does not fit.
        cause: Box<StateError>,
    },
    /// A flap controlled here is held at 0 in the saved state.
    #[error("amplitude-phase {flap}: controlled here, held at 0 in the saved state")]
    ControlledHere {
        /// The flap (l1..l4, t1..t4).
        flap: &'static str,
    },
    /// A flap held at 0 here is controlled in the saved state.
    #[error("amplitude-phase {flap}: held at 0 here, controlled in the saved state")]
    HeldHere {
        /// The flap (l1..l4, t1..t4).
        flap: &'static str,
    },
    /// A triggered state that fired at or after the tick it was saved at.
    #[error("triggered: fired at tick {fired_at} but only {tick} ticks taken")]
    FiredLater {
        /// The tick it fired at.
        fired_at: u64,
        /// Ticks taken.
        tick: u64,
    },
    /// A triggered controller's inner controller refused its saved state.
    #[error("triggered, inner controller: {0}")]
    Inner(Box<StateError>),
}

fn join(issues: &[ConfigIssue]) -> String {
    issues
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
