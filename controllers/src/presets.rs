//! The seed's control configurations as ready-made [`ControllerConfig`]s.

use crate::config::{
    AmplitudePhaseConfig, ControllerConfig, EdgeLaw, FixedConfig, Gain, HeaveSense, LawInput,
    Sections, Timing, TriggerConfig,
};
use crate::interface::SOFTWARE_LIMIT_DEG;

/// Which flap edges a preset controls (the others are held at 0°).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edges {
    /// No flap (case I).
    None,
    /// The leading flaps (case II).
    Leading,
    /// The trailing flaps (case III).
    Trailing,
    /// Both (case IV).
    Both,
}

impl Edges {
    fn pick(self, law_l: EdgeLaw, law_t: EdgeLaw) -> (Option<EdgeLaw>, Option<EdgeLaw>) {
        match self {
            Edges::None => (None, None),
            Edges::Leading => (Some(law_l), None),
            Edges::Trailing => (None, Some(law_t)),
            Edges::Both => (Some(law_l), Some(law_t)),
        }
    }
}

/// Ch. 10.1: amplitude gain A = 1.2 (rad/rad, pitch input) and τ = 135 ms on the
/// controlled edges. Cases I–IV are `Edges::None`, `Leading`, `Trailing`, `Both`.
pub const CH10_GAIN: f64 = 1.2;
/// Ch. 10.1 delay, s.
pub const CH10_DELAY_S: f64 = 0.135;

/// Table 14.2 (pitch input): A = 2, rad/rad.
pub const T14_2_GAIN: f64 = 2.0;
/// Table 14.2: φ_l = 65°.
pub const T14_2_PHASE_L_DEG: f64 = 65.0;
/// Table 14.2: φ_t = 222°.
pub const T14_2_PHASE_T_DEG: f64 = 222.0;
/// The frequency at which Table 14.2's phases hold: the seed reports them as "actual
/// observed values" at flutter; we take the flutter frequency of Table 14.1, rad/s.
pub const T14_2_DESIGN_OMEGA_RAD_S: f64 = 12.95;
/// Trigger threshold of ch. 14.1.2, mm.
pub const TRIGGER_MM: f64 = 40.0;

/// Table 14.3 (heave input): A = 6 (rad/m, see [`Gain`]).
pub const T14_3_GAIN_RAD_PER_M: f64 = 6.0;
/// Table 14.3: τ_l = 30 ms.
pub const T14_3_DELAY_L_S: f64 = 0.030;
/// Table 14.3: τ_t = 295 ms.
pub const T14_3_DELAY_T_S: f64 = 0.295;
/// The frequency at which Table 14.3 states its phases (the heave frequency), rad/s.
pub const T14_3_PHASE_OMEGA_RAD_S: f64 = 10.94;
/// The sense of Table 14.3's heave input: positive **up**, the opposite of flutterlab's h.
/// Ch. 14.2: the parameters "were chosen so that they provided, individually, a favorable
/// performance in the flutter condition". Only this reading makes the leading law alone and
/// the trailing law alone favorable at 9.7 m/s (the table in docs/conventions.md, "The
/// seed's heave input", test `it_sim_heave_sign`); read positive down, the leading law alone
/// drives the deck into flutter.
pub const T14_3_HEAVE_POSITIVE: HeaveSense = HeaveSense::Up;

fn amp(
    input: LawInput,
    heave_positive: HeaveSense,
    leading: Option<EdgeLaw>,
    trailing: Option<EdgeLaw>,
    sections: Sections,
) -> ControllerConfig {
    if leading.is_none() && trailing.is_none() {
        return ControllerConfig::Fixed(FixedConfig::default());
    }
    ControllerConfig::AmplitudePhase(AmplitudePhaseConfig {
        input,
        leading,
        trailing,
        sections,
        heave_positive,
        limit_deg: SOFTWARE_LIMIT_DEG,
    })
}

/// Ch. 10.1 identification runs: case I (`None`) .. IV (`Both`).
pub fn ch10_case(edges: Edges) -> ControllerConfig {
    let law = EdgeLaw {
        gain: Gain::RadPerRad(CH10_GAIN),
        timing: Timing::Delay {
            delay_s: CH10_DELAY_S,
        },
    };
    let (l, t) = edges.pick(law, law);
    amp(LawInput::Pitch, HeaveSense::Down, l, t, Sections::All)
}

/// Table 14.2: pitch input, A = 2, φ_l = 65°, φ_t = 222° at 12.95 rad/s, started when any
/// laser exceeds 40 mm. `Edges::None` is the uncontrolled reference run (flaps at 0°).
pub fn table_14_2(edges: Edges) -> ControllerConfig {
    let law = |phase_deg| EdgeLaw {
        gain: Gain::RadPerRad(T14_2_GAIN),
        timing: Timing::Phase {
            phase_deg,
            design_omega_rad_s: T14_2_DESIGN_OMEGA_RAD_S,
        },
    };
    let (l, t) = edges.pick(law(T14_2_PHASE_L_DEG), law(T14_2_PHASE_T_DEG));
    ControllerConfig::Triggered(TriggerConfig {
        threshold_mm: TRIGGER_MM,
        run_inner_before_trigger: true,
        inner: Box::new(amp(LawInput::Pitch, HeaveSense::Down, l, t, Sections::All)),
    })
}

/// Table 14.3: heave input read positive up ([`T14_3_HEAVE_POSITIVE`]), A = 6 rad/m,
/// τ_l = 30 ms, τ_t = 295 ms, both edges, on the given sections. `decentralized` selects Eq 13.2 (each section follows its local heave,
/// ch. 15) instead of the synchronized law (deck heave, ch. 14.2).
pub fn table_14_3(decentralized: bool, sections: Sections) -> ControllerConfig {
    let law = |delay_s| EdgeLaw {
        gain: Gain::RadPerM(T14_3_GAIN_RAD_PER_M),
        timing: Timing::Delay { delay_s },
    };
    let input = if decentralized {
        LawInput::LocalHeave
    } else {
        LawInput::Heave
    };
    amp(
        input,
        T14_3_HEAVE_POSITIVE,
        Some(law(T14_3_DELAY_L_S)),
        Some(law(T14_3_DELAY_T_S)),
        sections,
    )
}
