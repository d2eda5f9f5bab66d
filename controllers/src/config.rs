//! Serde configuration of the built-in controllers and their checks.
//!
//! RON examples (with the loader's `unwrap_variant_newtypes` / `implicit_some` extensions
//! the double parentheses and `Some(..)` may be dropped):
//!
//! ```text
//! Fixed((angles_deg: [0, 0, 0, 0, 5, 5, 5, 5]))
//! AmplitudePhase((
//!     input: Heave,
//!     leading: Some((gain: RadPerM(6.0), timing: Delay(delay_s: 0.030))),
//!     trailing: Some((gain: RadPerM(6.0), timing: Delay(delay_s: 0.295))),
//!     sections: Seed("A6600"),
//! ))
//! Triggered((threshold_mm: 40.0, inner: AmplitudePhase((..))))
//! ```

use serde::{Deserialize, Serialize};

pub use smartbridge::LawInput;

use crate::SectionNotationError;
use crate::interface::{ConfigIssue, N_FLAPS, N_SECTIONS, SOFTWARE_LIMIT_DEG};

/// The sense in which a heave law reads its input (the x(t) of Eq 13.1 / 13.2 for
/// [`LawInput::Heave`] and [`LawInput::LocalHeave`]).
///
/// flutterlab's heave h is positive **down** (docs/conventions.md). `Down` feeds the law h
/// itself; `Up` feeds it −h, the heave of a board that counts it positive up. The seed's
/// Table 14.3 law is read `Up` (docs/conventions.md, "The seed's heave input": its ch. 14.2
/// says the parameters "were chosen so that they provided, individually, a favorable
/// performance in the flutter condition", which only the `Up` reading satisfies).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum HeaveSense {
    /// The law's input is h, positive down (flutterlab's convention).
    #[default]
    Down,
    /// The law's input is −h: heave positive up (the seed's Table 14.3 law).
    Up,
}

impl HeaveSense {
    /// +1 for `Down`, −1 for `Up`: the factor on flutterlab's h.
    pub fn sign(self) -> f64 {
        match self {
            HeaveSense::Down => 1.0,
            HeaveSense::Up => -1.0,
        }
    }
    /// True for `Down` (the default, not written when serializing).
    pub fn is_down(&self) -> bool {
        *self == HeaveSense::Down
    }
}

/// The amplitude gain A of Eq 10.1 / 13.1, with its unit. For pitch input the seed's A is
/// rad of flap per rad of pitch (A = 1.2 in ch. 10, A = 2 in Table 14.2), unit-free. For heave
/// input (Table 14.3, A = 6) the seed never states the unit; we read it as rad of flap per
/// metre of heave (SI, as the board's heave is computed from the lasers): 6 rad/m on the
/// ≈ 15–20 mm heave of the 30 mm step responses of ch. 14.2 gives 5–7° of flap, the same
/// order as A = 2 on their ≈ 0.04–0.06 rad of pitch, which is what ch. 13.1.2's
/// "equivalent ... if the parameters are modified appropriately" needs. A per-millimetre
/// reading (6 rad/mm) is impossible; a per-(h/B) reading would differ by B = 0.74 (a factor
/// 1.35) and cannot be excluded from the seed's text. The unit is explicit in every file so
/// the choice is visible. The sign of the heave the gain multiplies is the law's
/// [`HeaveSense`] (the seed's Table 14.3: heave positive up).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Gain {
    /// Flap rad per rad of pitch (pitch input).
    RadPerRad(f64),
    /// Flap rad per metre of heave (heave and local-heave input).
    RadPerM(f64),
}

impl Gain {
    /// The number, in the unit the variant names.
    pub fn value(self) -> f64 {
        match self {
            Gain::RadPerRad(v) | Gain::RadPerM(v) => v,
        }
    }
    fn unit(self) -> &'static str {
        match self {
            Gain::RadPerRad(_) => "RadPerRad",
            Gain::RadPerM(_) => "RadPerM",
        }
    }
}

/// The phase shift of Eq 10.1 / 13.1, realized as a constant time delay (Eq 10.2: φ = ω τ).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Timing {
    /// A delay τ, s.
    Delay {
        /// τ, s (≥ 0).
        delay_s: f64,
    },
    /// A phase φ at a stated design frequency ω; converted to τ = φ / ω.
    Phase {
        /// φ, degrees (a lag).
        phase_deg: f64,
        /// ω, rad/s (> 0).
        design_omega_rad_s: f64,
    },
}

impl Timing {
    /// The continuous delay τ, s, before rounding to ticks.
    pub fn delay_s(self) -> f64 {
        match self {
            Timing::Delay { delay_s } => delay_s,
            Timing::Phase {
                phase_deg,
                design_omega_rad_s,
            } => phase_deg.to_radians() / design_omega_rad_s,
        }
    }
}

/// One edge's law: α_x(t) = A_x · x(t − τ_x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeLaw {
    /// A_x, with its unit (rad/rad for a pitch input, rad/m for a heave input).
    pub gain: Gain,
    /// τ_x, as a delay or a phase at a design frequency.
    pub timing: Timing,
}

/// Which sections take part, and with which gain.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Sections {
    /// All four sections, each flap with its edge's gain.
    #[default]
    All,
    /// On/off per section S1..S4; flaps of sections that are off are held at 0°.
    Active([bool; N_SECTIONS]),
    /// The seed's notation (ch. 14.2.1, Fig 14.7): `A` followed by the amplitude gain of
    /// sections S1..S4, e.g. `A6000` = gain 6 on S1, S2..S4 not controlled (held at 0°),
    /// `A6606`. Each number is the gain A of both flaps of that section, in the edges' gain
    /// unit, replacing the edges' gain values (the seed always uses A_l = A_t). Gains of
    /// more than one digit are written separated by `-`: `A12-12-0-0` (the ramp runs of
    /// ch. 15.2.2 used 12 on half of the sections).
    Seed(String),
}

impl std::fmt::Display for ConfigIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Decode the seed's section notation (`A6000`, `A12-12-0-0`) into the gains of S1..S4.
pub fn parse_section_notation(s: &str) -> Result<[f64; N_SECTIONS], SectionNotationError> {
    let notation = || s.to_string();
    let body = s
        .strip_prefix('A')
        .ok_or_else(|| SectionNotationError::NoPrefix {
            notation: notation(),
        })?;
    let parts: Vec<String> = if body.contains('-') {
        body.split('-').map(str::to_string).collect()
    } else {
        body.chars().map(String::from).collect()
    };
    if parts.len() != N_SECTIONS {
        return Err(SectionNotationError::GainCount {
            notation: notation(),
            found: parts.len(),
        });
    }
    let mut gains = [0.0; N_SECTIONS];
    for (g, p) in gains.iter_mut().zip(&parts) {
        *g = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| SectionNotationError::BadGain {
                notation: notation(),
                gain: p.clone(),
            })?;
    }
    Ok(gains)
}

impl Sections {
    /// Per section: `None` if the section's flaps are held at 0°, `Some(None)` if they use
    /// the edge gain, `Some(Some(a))` if the gain is replaced by `a`.
    pub fn resolve(&self) -> Result<[Option<Option<f64>>; N_SECTIONS], SectionNotationError> {
        Ok(match self {
            Sections::All => [Some(None); N_SECTIONS],
            Sections::Active(on) => on.map(|o| o.then_some(None)),
            Sections::Seed(s) => parse_section_notation(s)?.map(|g| (g != 0.0).then_some(Some(g))),
        })
    }
}

fn default_limit_deg() -> f64 {
    SOFTWARE_LIMIT_DEG
}

fn default_threshold_mm() -> f64 {
    40.0
}

fn default_true() -> bool {
    true
}

/// All flaps held at given angles.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedConfig {
    /// Flap angles, degrees, order l1..l4, t1..t4 (default all 0, case I of ch. 10).
    #[serde(default)]
    pub angles_deg: [f64; N_FLAPS],
}

/// The amplitude-gain and phase-shift law of Eq 10.1, 13.1 (pitch or heave input) and
/// Eq 13.2 (local heave input), per edge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmplitudePhaseConfig {
    /// The deck signal x(t) the law feeds back.
    pub input: LawInput,
    /// Law of the leading flaps; `None` holds them at 0° (case III of ch. 10).
    pub leading: Option<EdgeLaw>,
    /// Law of the trailing flaps; `None` holds them at 0° (case II of ch. 10).
    pub trailing: Option<EdgeLaw>,
    /// Which sections are controlled (default all).
    #[serde(default)]
    pub sections: Sections,
    /// Sense of a heave input (`Heave`, `LocalHeave`): `Down` (default) feeds the law h as
    /// docs/conventions.md defines it, `Up` feeds −h (the seed's Table 14.3 law). Pitch input
    /// takes `Down` only.
    #[serde(default, skip_serializing_if = "HeaveSense::is_down")]
    pub heave_positive: HeaveSense,
    /// Set-points are clamped to ±`limit_deg` (default the rig's 30° software limit).
    #[serde(default = "default_limit_deg")]
    pub limit_deg: f64,
}

/// Start an inner controller when any laser exceeds a threshold (ch. 14.1.2: "when any of
/// the displacement sensors ... was oscillating with an amplitude above 40 mm").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriggerConfig {
    /// Threshold on |laser|, mm (default 40). Fires at the first tick with |L_i| > threshold.
    #[serde(default = "default_threshold_mm")]
    pub threshold_mm: f64,
    /// Before the trigger all flaps are held at 0°. If true (default) the inner controller
    /// is stepped from the first tick, so its delay lines hold the deck's history when it
    /// takes over (a board that runs the law and gates its output); if false it is reset
    /// and stepped only from the trigger tick on (delay lines start empty).
    #[serde(default = "default_true")]
    pub run_inner_before_trigger: bool,
    /// The controller that runs once triggered.
    pub inner: Box<ControllerConfig>,
}

/// A controller: a built-in law or a run-time plugin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ControllerConfig {
    /// All flaps at fixed angles.
    Fixed(FixedConfig),
    /// The amplitude-gain / phase-shift law (Eq 10.1, 13.1, 13.2).
    AmplitudePhase(AmplitudePhaseConfig),
    /// A controller that starts when a laser exceeds a threshold (ch. 14).
    Triggered(TriggerConfig),
    /// A controller loaded from a shared library (see `crate::plugin` and docs/plugins.md);
    /// `check` loads the library and checks its ABI and the parameters.
    Plugin(crate::plugin::PluginConfig),
}

fn finite(v: f64) -> bool {
    v.is_finite()
}

impl EdgeLaw {
    fn check(&self, input: LawInput) -> Vec<ConfigIssue> {
        let mut out = Vec::new();
        if self.gain.unit() != input.gain_unit() {
            out.push(ConfigIssue::new(
                "gain",
                format!(
                    "{} input needs a gain in {}, found {}",
                    input.name(),
                    input.gain_unit(),
                    self.gain.unit()
                ),
            ));
        }
        if !finite(self.gain.value()) {
            out.push(ConfigIssue::new("gain", "must be finite"));
        }
        match self.timing {
            Timing::Delay { delay_s } => {
                if !(finite(delay_s) && delay_s >= 0.0) {
                    out.push(ConfigIssue::new(
                        "timing.delay_s",
                        format!("must be finite and >= 0 (a delay cannot lead), found {delay_s}"),
                    ));
                }
            }
            Timing::Phase {
                phase_deg,
                design_omega_rad_s,
            } => {
                if !(finite(phase_deg) && phase_deg >= 0.0) {
                    out.push(ConfigIssue::new(
                        "timing.phase_deg",
                        format!(
                            "must be finite and >= 0 (it is realized as a delay), found {phase_deg}"
                        ),
                    ));
                }
                if !(finite(design_omega_rad_s) && design_omega_rad_s > 0.0) {
                    out.push(ConfigIssue::new(
                        "timing.design_omega_rad_s",
                        format!("must be > 0, found {design_omega_rad_s}"),
                    ));
                }
            }
        }
        out
    }
}

impl ControllerConfig {
    /// Check the configuration; field paths are relative to the enum's content (the active
    /// variant's fields).
    pub fn check(&self) -> Vec<ConfigIssue> {
        let mut out = Vec::new();
        match self {
            ControllerConfig::Fixed(c) => {
                for (i, a) in c.angles_deg.iter().enumerate() {
                    if !(finite(*a) && a.abs() <= SOFTWARE_LIMIT_DEG) {
                        out.push(ConfigIssue::new(
                            format!("angles_deg.{i}"),
                            format!("must be within ±{SOFTWARE_LIMIT_DEG}°, found {a}"),
                        ));
                    }
                }
            }
            ControllerConfig::AmplitudePhase(c) => {
                for (name, law) in [("leading", &c.leading), ("trailing", &c.trailing)] {
                    if let Some(law) = law {
                        out.extend(law.check(c.input).into_iter().map(|i| i.prefixed(name)));
                    }
                }
                if let Err(e) = c.sections.resolve() {
                    out.push(ConfigIssue::new("sections", e.to_string()));
                }
                if c.input == LawInput::Pitch && c.heave_positive != HeaveSense::Down {
                    out.push(ConfigIssue::new(
                        "heave_positive",
                        "applies to heave inputs (Heave, LocalHeave) only; pitch input needs Down",
                    ));
                }
                if !(finite(c.limit_deg) && c.limit_deg > 0.0 && c.limit_deg <= 45.0) {
                    out.push(ConfigIssue::new(
                        "limit_deg",
                        format!(
                            "must be in (0, 45] (45° is the hard stop), found {}",
                            c.limit_deg
                        ),
                    ));
                }
            }
            ControllerConfig::Triggered(c) => {
                if !(finite(c.threshold_mm) && c.threshold_mm >= 0.0) {
                    out.push(ConfigIssue::new(
                        "threshold_mm",
                        format!("must be finite and >= 0, found {}", c.threshold_mm),
                    ));
                }
                out.extend(c.inner.check().into_iter().map(|i| i.prefixed("inner")));
            }
            ControllerConfig::Plugin(c) => out.extend(c.check()),
        }
        out
    }
}
