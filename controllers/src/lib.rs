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
    #[error("{0}")]
    Sections(String),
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

fn join(issues: &[ConfigIssue]) -> String {
    issues
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
