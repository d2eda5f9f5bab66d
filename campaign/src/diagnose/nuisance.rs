//! Calibration nuisance: the rig values a user's baseline never has exactly, fitted before
//! any effect is ranked (`docs/compare.md`, "Calibrate before diagnosing").
//!
//! Each campaign-wide nuisance parameter is a relative change θ of one rig value
//! (value = nominal × (1 + θ)) with a Gaussian prior θ ~ N(0, w²) whose width w the user
//! sets (`flutterlab diagnose --prior pitch_frequency=0.02`). The fit adds (θ/w)² to the
//! residual sum of squares (a prior in the units of the normalized residual), so a value the
//! data do not determine stays at its nominal and its interval is the prior's.
//!
//! Still-air runs fix the structure (the seed's chapter 10 identifies it from still-air
//! decays); wind runs then carry the aerodynamics. Both enter the same joint fit: the
//! structure's parameters are determined by every run, the still-air ones included.
//!
//! Per run, the lasers' bias and slow drift are not parameters here: they are linear, so
//! they are profiled out of each deck channel's residual by least squares
//! ([`analysis::sysid::robust::project_out`], [`super::evaluate`]).
//!
//! The law's timing has two parts. Whole control ticks (the board's delay line) are the
//! `control_delay` candidate, searched by profile. The sub-tick part is a nuisance,
//! `law_timing`: the rig's board rarely samples exactly as the model does (a faster board,
//! another latency), so its set-points land a fraction of a tick earlier or later. Its θ is
//! that shift as a fraction of one control tick (`plant::effects::Effect::ControlTiming`),
//! not a relative change.

use controllers::{ControllerConfig, Gain};
use plant::effects::Effect;
use plant::{Eccentricity, IdentifiedStructure, StructureConfig, StructurePreset};
use scenarios::schema::Scenario;
use serde::{Deserialize, Serialize};

use crate::{Result, bail, invalid};

/// One uncertain rig value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NuisanceKind {
    /// Modal mass per unit span m (heave); K and C follow so that ω_h, ζ_h stay.
    HeaveMass,
    /// Pitch inertia per unit span I_α; K_α and C_α follow.
    PitchInertia,
    /// Heave natural frequency ω_h.
    HeaveFrequency,
    /// Pitch natural frequency ω_α.
    PitchFrequency,
    /// Heave damping ratio ζ_h.
    HeaveDamping,
    /// Pitch damping ratio ζ_α.
    PitchDamping,
    /// Roll natural frequency ω_β.
    RollFrequency,
    /// Roll damping ratio ζ_β.
    RollDamping,
    /// Air density ρ.
    AirDensity,
    /// Effective gain of the flap law (every edge law of an amplitude–phase controller).
    LawGain,
    /// Sub-tick timing of the flap law's set-points: θ is the shift in control ticks
    /// (`Effect::ControlTiming`), positive later.
    LawTiming,
}

impl NuisanceKind {
    /// Every kind, in report order.
    pub const ALL: [NuisanceKind; 11] = [
        Self::HeaveMass,
        Self::PitchInertia,
        Self::HeaveFrequency,
        Self::PitchFrequency,
        Self::HeaveDamping,
        Self::PitchDamping,
        Self::RollFrequency,
        Self::RollDamping,
        Self::AirDensity,
        Self::LawGain,
        Self::LawTiming,
    ];

    /// snake_case name (`--prior NAME=WIDTH`).
    pub fn name(self) -> &'static str {
        match self {
            Self::HeaveMass => "heave_mass",
            Self::PitchInertia => "pitch_inertia",
            Self::HeaveFrequency => "heave_frequency",
            Self::PitchFrequency => "pitch_frequency",
            Self::HeaveDamping => "heave_damping",
            Self::PitchDamping => "pitch_damping",
            Self::RollFrequency => "roll_frequency",
            Self::RollDamping => "roll_damping",
            Self::AirDensity => "air_density",
            Self::LawGain => "law_gain",
            Self::LawTiming => "law_timing",
        }
    }

    /// The kind named `name` ([`NuisanceKind::name`], with or without a `nuisance.` prefix).
    pub fn named(name: &str) -> Option<Self> {
        let n = name.strip_prefix("nuisance.").unwrap_or(name);
        Self::ALL.into_iter().find(|k| k.name() == n)
    }

    /// A value of θ as people read it: the law timing in control ticks (`+0.31 ticks`),
    /// every other kind in % of its nominal value (`+1.94 %`).
    pub fn show(self, theta: f64) -> String {
        match self {
            Self::LawTiming => format!("{theta:+.2} ticks"),
            _ => format!("{:+.2} %", 100.0 * theta),
        }
    }

    /// A width (an interval's half-width or a prior's) in the unit of [`NuisanceKind::show`].
    pub fn show_width(self, w: f64) -> String {
        match self {
            Self::LawTiming => format!("{w:.2} ticks"),
            _ => format!("{:.2} %", 100.0 * w),
        }
    }

    /// The default prior width w of θ (relative): masses, density and gain 5 %,
    /// frequencies 3 %, damping ratios 50 % (a free-decay ζ is rarely better known); the
    /// law's timing a quarter of a control tick.
    pub fn default_width(self) -> f64 {
        match self {
            Self::LawTiming => 0.25,
            Self::HeaveMass | Self::PitchInertia | Self::AirDensity | Self::LawGain => 0.05,
            Self::HeaveFrequency | Self::PitchFrequency | Self::RollFrequency => 0.03,
            Self::HeaveDamping | Self::PitchDamping | Self::RollDamping => 0.5,
        }
    }

    /// The library effects (`plant::effects`, by name) whose first action on the deck is
    /// a change of this value, so that a calibration far off the prior may be one of them:
    /// a drag wire or an aerodynamic heave stiffness (H4*) raises the heave frequency;
    /// amplitude-dependent damping and a damping coupling change the decay rates; flap
    /// inertia and an eccentric centre of mass add to the inertia the modes see; wake
    /// shadowing and a spanwise wind change what the flap law achieves; a spanwise wind's
    /// mean changes the dynamic pressure, as the air density does.
    pub fn acts_like(self) -> &'static [&'static str] {
        match self {
            Self::HeaveFrequency => &["drag_wire_stiffness", "aero_stiffness"],
            Self::HeaveDamping | Self::PitchDamping => &["amplitude_damping", "damping_coupling"],
            Self::HeaveMass | Self::PitchInertia => &["flap_inertia", "eccentricity"],
            Self::PitchFrequency => &["aero_stiffness", "eccentricity"],
            Self::LawGain => &["wake_shadowing", "spanwise_wind"],
            Self::LawTiming => &["actuation_lag", "control_delay"],
            Self::AirDensity => &["spanwise_wind"],
            Self::RollFrequency | Self::RollDamping => &[],
        }
    }

    /// Physical bounds of θ: a value stays positive and within a factor the rig allows
    /// (masses and frequencies ±40 %, damping ratios from 5 % to 5× their nominal); the
    /// law's timing within half a control tick either way (whole ticks are the
    /// `control_delay` candidate's).
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Self::LawTiming => (-0.5, 0.5),
            Self::HeaveDamping | Self::PitchDamping | Self::RollDamping => (-0.95, 4.0),
            _ => (-0.4, 0.4),
        }
    }
}

/// A nuisance parameter with its prior width.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Prior {
    /// What it is.
    pub kind: NuisanceKind,
    /// Prior standard deviation of θ (relative, –).
    pub width: f64,
}

/// Every kind at its default width.
pub fn default_priors() -> Vec<Prior> {
    NuisanceKind::ALL
        .iter()
        .map(|&kind| Prior {
            kind,
            width: kind.default_width(),
        })
        .collect()
}

/// Sets the width of `NAME=WIDTH` in `priors` (a width of 0 removes the parameter: the
/// nominal is taken as exact). Errors name the known kinds.
pub fn set_prior(priors: &mut Vec<Prior>, spec: &str) -> Result<()> {
    let (name, w) = spec.split_once('=').ok_or_else(|| {
        invalid!("--prior `{spec}`: expected NAME=WIDTH, e.g. pitch_frequency=0.02")
    })?;
    let kind = NuisanceKind::ALL
        .iter()
        .copied()
        .find(|k| k.name() == name.trim())
        .ok_or_else(|| {
            let names: Vec<&str> = NuisanceKind::ALL.iter().map(|k| k.name()).collect();
            invalid!(
                "--prior `{spec}`: no nuisance `{}` (known: {})",
                name.trim(),
                names.join(", ")
            )
        })?;
    let width: f64 = w
        .trim()
        .parse()
        .map_err(|_| invalid!("--prior `{spec}`: width `{}` is not a number", w.trim()))?;
    if !(width >= 0.0 && width.is_finite()) {
        bail!("--prior `{spec}`: the width must be finite and ≥ 0");
    }
    priors.retain(|p| p.kind != kind);
    if width > 0.0 {
        priors.push(Prior { kind, width });
        priors.sort_by_key(|p| NuisanceKind::ALL.iter().position(|k| *k == p.kind));
    }
    Ok(())
}

/// The structure as identified per-unit-span values, when the scenario's form allows it.
fn identified(c: &StructureConfig) -> Option<IdentifiedStructure> {
    match c {
        StructureConfig::Identified(i) => Some(*i),
        StructureConfig::Preset(StructurePreset::Table10_2) => {
            Some(IdentifiedStructure::table_10_2())
        }
        StructureConfig::Preset(StructurePreset::Table10_2Eccentric) => Some(IdentifiedStructure {
            eccentricity: Some(Eccentricity::TABLE_10_2),
            ..IdentifiedStructure::table_10_2()
        }),
        StructureConfig::Preset(StructurePreset::Table14_1) => {
            Some(IdentifiedStructure::table_14_1())
        }
        StructureConfig::Rig(_) | StructureConfig::Preset(StructurePreset::Table5_1) => None,
    }
}

/// Whether `kind` can act on `s` (a structural value needs an identified structure or a
/// preset of one; roll needs a roll DOF; the law gain an amplitude–phase controller).
pub fn applicable(s: &Scenario, kind: NuisanceKind) -> bool {
    use NuisanceKind::*;
    match kind {
        AirDensity => true,
        LawGain | LawTiming => matches!(s.controller, ControllerConfig::AmplitudePhase(_)),
        RollFrequency | RollDamping => {
            identified(&s.deck.structure).is_some_and(|i| i.roll.is_some())
        }
        _ => identified(&s.deck.structure).is_some(),
    }
}

/// Applies nuisance values `theta` (relative changes, one per prior) to `s`. A kind that
/// cannot act on `s` ([`applicable`]) is left alone.
pub fn apply(s: &mut Scenario, priors: &[Prior], theta: &[f64]) -> Result<()> {
    if priors.len() != theta.len() {
        bail!(
            "{} nuisance values for {} nuisance parameters",
            theta.len(),
            priors.len()
        );
    }
    let mut st = identified(&s.deck.structure);
    let mut structural = false;
    for (p, &t) in priors.iter().zip(theta) {
        if t == 0.0 {
            continue;
        }
        let f = 1.0 + t;
        use NuisanceKind::*;
        match p.kind {
            AirDensity => s.deck.aero.air_density_kg_m3 *= f,
            LawGain => {
                if let ControllerConfig::AmplitudePhase(c) = &mut s.controller {
                    for law in [&mut c.leading, &mut c.trailing].into_iter().flatten() {
                        law.gain = match law.gain {
                            Gain::RadPerRad(g) => Gain::RadPerRad(g * f),
                            Gain::RadPerM(g) => Gain::RadPerM(g * f),
                        };
                    }
                }
            }
            LawTiming => {
                if let Some(Effect::ControlTiming { shift_ticks }) = s
                    .effects
                    .iter_mut()
                    .find(|e| matches!(e, Effect::ControlTiming { .. }))
                {
                    *shift_ticks += t;
                } else {
                    s.effects.push(Effect::ControlTiming { shift_ticks: t });
                }
            }
            kind => {
                let Some(i) = st.as_mut() else { continue };
                let m = &mut i.modal;
                match kind {
                    HeaveMass => m.mass_kg_per_m *= f,
                    PitchInertia => m.inertia_kg_m2_per_m *= f,
                    HeaveFrequency => m.omega_h_rad_s *= f,
                    PitchFrequency => m.omega_a_rad_s *= f,
                    HeaveDamping => m.zeta_h *= f,
                    PitchDamping => m.zeta_a *= f,
                    RollFrequency => {
                        if let Some(r) = i.roll.as_mut() {
                            r.omega_b_rad_s *= f;
                        }
                    }
                    RollDamping => {
                        if let Some(r) = i.roll.as_mut() {
                            r.zeta_b *= f;
                        }
                    }
                    AirDensity | LawGain | LawTiming => unreachable!(),
                }
                structural = true;
            }
        }
    }
    if structural && let Some(i) = st {
        s.deck.structure = StructureConfig::Identified(i);
    }
    Ok(())
}

/// A calibrated nuisance value for people.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibrated {
    /// Kind name.
    pub name: String,
    /// Fitted θ (relative change of the nominal, –; the law timing's: control ticks).
    pub theta: f64,
    /// Half-width of its 95 % interval (robust, [`super::fit::parameter_stats`]).
    pub ci95: f64,
    /// Prior width.
    pub prior_width: f64,
    /// The data inform the value: the run-clustered sandwich's interval, before the
    /// jackknife widens it, is below 0.9 × the prior's 95 % range (1.96 × the prior width).
    #[serde(default)]
    pub informed: bool,
    /// The data fix the value: informed, and its interval (the jackknife's included) still
    /// below 0.9 × the prior's 95 % range. An informed value that is not determined moves
    /// with the group left out by more than its prior allows ([`Self::undetermined`]).
    pub determined: bool,
}

/// Whether a 95 % interval of half-width `half` narrows a prior of width `prior_width`: below
/// 0.9 of the prior's 95 % range (1.96 × its width). The rule of [`Calibrated::informed`]
/// (on the sandwich's interval) and [`Calibrated::determined`] (on the final one).
pub fn narrows_prior(half: f64, prior_width: f64) -> bool {
    half < 0.9 * 1.96 * prior_width
}

/// Why a calibrated value is not fixed by the data ([`Calibrated::undetermined`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Undetermined {
    /// At a bound of its kind: the data want more than the calibration allows.
    AtBound,
    /// The data inform it, but it moves with the group left out by more than its prior's
    /// range: the jackknife's interval is wider than the prior.
    MovesWithGroup,
    /// The data do not narrow the prior: the value is the prior's.
    Prior,
}

impl Undetermined {
    /// The reason as the reports print it.
    pub fn text(self) -> &'static str {
        match self {
            Self::AtBound => "at its bound",
            Self::MovesWithGroup => "varies with the group left out by more than its prior",
            Self::Prior => "the prior's",
        }
    }
}

impl Calibrated {
    /// θ, its interval's half-width and the prior width as people read them
    /// ([`NuisanceKind::show`]).
    pub fn shown(&self) -> (String, String, String) {
        match NuisanceKind::named(&self.name) {
            Some(k) => (
                k.show(self.theta),
                k.show_width(self.ci95),
                k.show_width(self.prior_width),
            ),
            None => (
                self.theta.to_string(),
                self.ci95.to_string(),
                self.prior_width.to_string(),
            ),
        }
    }

    /// Why the data do not fix the value; `None` when they do.
    pub fn undetermined(&self) -> Option<Undetermined> {
        if self.at_bound() {
            Some(Undetermined::AtBound)
        } else if self.determined {
            None
        } else if self.informed {
            Some(Undetermined::MovesWithGroup)
        } else {
            Some(Undetermined::Prior)
        }
    }

    /// The calibrated value lies outside its prior's 95 % range (|θ| > 1.96 w): the data
    /// contradict the prior.
    pub fn beyond_prior(&self) -> bool {
        self.theta.abs() > 1.96 * self.prior_width
    }

    /// The calibrated value sits at a bound of its kind ([`NuisanceKind::bounds`]): the data
    /// want more than the calibration allows, and the interval is not the data's.
    pub fn at_bound(&self) -> bool {
        NuisanceKind::named(&self.name).is_some_and(|k| {
            let (lo, hi) = k.bounds();
            self.theta <= lo || self.theta >= hi
        })
    }
}

/// The nuisance kinds whose common factor the deck's motion hardly sees ([`common_scale`]).
const COMMON_SCALE: [NuisanceKind; 3] = [
    NuisanceKind::HeaveMass,
    NuisanceKind::PitchInertia,
    NuisanceKind::AirDensity,
];

/// A sentence when the heave mass, the pitch inertia and the air density moved together:
/// each beyond its prior's 95 % range, with the same sign, the largest move at most twice the
/// smallest. One factor on the three scales the deck's inertia, its stiffness and damping
/// (their frequencies and damping ratios are nuisance values of their own) and every air
/// load alike, so the motion changes only through the terms with absolute values: the roll
/// inertia, and flap inertia, a damping coupling or a drag wire when present. The data then
/// fix that factor weakly, and an effect value in absolute units scales with it.
pub fn common_scale(calibration: &[Calibrated]) -> Option<String> {
    let moved: Vec<&Calibrated> = COMMON_SCALE
        .iter()
        .map(|k| calibration.iter().find(|c| c.name == k.name()))
        .collect::<Option<_>>()?;
    let (lo, hi) = moved.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), c| {
        (lo.min(c.theta.abs()), hi.max(c.theta.abs()))
    });
    let same_sign = moved.iter().all(|c| c.theta > 0.0) || moved.iter().all(|c| c.theta < 0.0);
    if !(same_sign && moved.iter().all(|c| c.beyond_prior()) && hi <= 2.0 * lo) {
        return None;
    }
    let values: Vec<String> = moved
        .iter()
        .map(|c| format!("{} {}", c.name, c.shown().0))
        .collect();
    Some(format!(
        "{} moved together: one factor on the deck's masses and the air density changes the \
         motion only through the terms with absolute values (the roll inertia; flap inertia, a \
         damping coupling or a drag wire when present), so the data fix it weakly, and an \
         effect value in absolute units (flap_inertia.scale, damping_coupling, \
         drag_wire_stiffness) scales with it",
        values.join(", ")
    ))
}

/// Sentences on the calibrated values that lie beyond their prior's 95 % range, each with
/// the effects that act like it ([`NuisanceKind::acts_like`]).
pub fn beyond_prior(calibration: &[Calibrated]) -> Vec<String> {
    calibration
        .iter()
        .filter(|c| c.beyond_prior())
        .map(|c| {
            let kind = NuisanceKind::named(&c.name);
            let like = kind.map(|k| k.acts_like()).unwrap_or(&[]);
            let or = if like.is_empty() {
                String::new()
            } else {
                format!(", or a missing effect acts like it ({})", like.join(", "))
            };
            let (v, ci, w) = c.shown();
            let moved = if c.at_bound() {
                format!("to its bound, {v}, where the data would take it further")
            } else {
                format!("by {v} ± {ci}")
            };
            format!(
                "calibration moved {} {moved}, {:.1} times its prior width {w}: either the rig's value is that far off{or}; narrow its prior (`--prior {}=WIDTH`, e.g. from still-air runs) to tell them apart",
                c.name,
                c.theta.abs() / c.prior_width,
                c.name
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../campaigns/walkthrough/model.ron");
        scenarios::load_validated(&p, &[]).unwrap()
    }

    #[test]
    fn nuisance_values_change_the_structure_they_name() {
        let s0 = scenario();
        let base = s0.deck.structure.to_structure().unwrap();
        let priors = default_priors();
        let mut theta = vec![0.0; priors.len()];
        let at = |k: NuisanceKind| priors.iter().position(|p| p.kind == k).unwrap();
        theta[at(NuisanceKind::HeaveFrequency)] = 0.02;
        theta[at(NuisanceKind::AirDensity)] = -0.1;
        let mut s = s0.clone();
        apply(&mut s, &priors, &theta).unwrap();
        let st = s.deck.structure.to_structure().unwrap();
        // K_h = m ω²: 2 % on ω is 4.04 % on K_h; the mass, pitch and eccentricity stay.
        let r = st.heave_stiffness_n_per_m / base.heave_stiffness_n_per_m;
        assert!((r - 1.02f64.powi(2)).abs() < 1e-12, "{r}");
        assert_eq!(st.mass_kg, base.mass_kg);
        assert_eq!(
            st.pitch_stiffness_n_m_per_rad,
            base.pitch_stiffness_n_m_per_rad
        );
        assert_eq!(st.eccentricity, base.eccentricity);
        assert!((s.deck.aero.air_density_kg_m3 - 1.3 * 0.9).abs() < 1e-12);
        // Zero everywhere is the scenario itself.
        let mut z = s0.clone();
        apply(&mut z, &priors, &vec![0.0; priors.len()]).unwrap();
        assert_eq!(z, s0);
    }

    /// A value at its bound is no fitted value: the sentence says the data would take it
    /// further and gives no interval; the law timing reads in ticks.
    #[test]
    fn a_calibration_at_its_bound_says_so_in_its_own_unit() {
        let c = |theta: f64| Calibrated {
            name: "law_timing".into(),
            theta,
            ci95: 0.11,
            prior_width: 0.25,
            informed: false,
            determined: false,
        };
        let s = beyond_prior(&[c(-0.5)]);
        assert_eq!(s.len(), 1);
        assert!(
            s[0].starts_with(
                "calibration moved law_timing to its bound, -0.50 ticks, where the data would \
                 take it further, 2.0 times its prior width 0.25 ticks"
            ),
            "{}",
            s[0]
        );
        assert!(c(-0.5).at_bound() && !c(-0.49).at_bound());
        let inside = Calibrated {
            prior_width: 0.2,
            ..c(-0.49)
        };
        let s = beyond_prior(&[inside]);
        assert!(s[0].contains("by -0.49 ticks ± 0.11 ticks"), "{}", s[0]);
    }

    /// The masses and the air density moved together by −40 %, −37 %, −37 % (the first draw's
    /// damping-coupling campaign) give the sentence; one inside its prior, an opposite sign
    /// or moves more than a factor 2 apart give none.
    #[test]
    fn masses_and_air_density_moved_together_are_named_a_common_scale() {
        let cal = |m: f64, i: f64, rho: f64| -> Vec<Calibrated> {
            [
                ("heave_mass", m),
                ("pitch_inertia", i),
                ("air_density", rho),
                ("law_gain", 0.0),
            ]
            .into_iter()
            .map(|(name, theta)| Calibrated {
                name: name.into(),
                theta,
                ci95: 0.4,
                prior_width: 0.05,
                informed: true,
                determined: false,
            })
            .collect()
        };
        let s = common_scale(&cal(-0.40, -0.373, -0.366)).expect("moved together");
        assert!(
            s.starts_with(
                "heave_mass -40.00 %, pitch_inertia -37.30 %, air_density -36.60 % moved together"
            ),
            "{s}"
        );
        assert!(common_scale(&cal(-0.40, -0.373, -0.05)).is_none());
        assert!(common_scale(&cal(-0.40, 0.373, -0.366)).is_none());
        assert!(common_scale(&cal(-0.40, -0.15, -0.366)).is_none());
        assert!(common_scale(&cal(0.17, 0.21, 0.22)).is_some());
        assert!(common_scale(&cal(-0.40, -0.373, -0.366)[..2]).is_none());
    }

    #[test]
    fn priors_are_set_by_name_and_bad_names_are_listed() {
        let mut p = default_priors();
        set_prior(&mut p, "pitch_frequency=0.01").unwrap();
        assert_eq!(
            p.iter()
                .find(|x| x.kind == NuisanceKind::PitchFrequency)
                .unwrap()
                .width,
            0.01
        );
        set_prior(&mut p, "law_gain=0").unwrap();
        assert!(p.iter().all(|x| x.kind != NuisanceKind::LawGain));
        let e = set_prior(&mut p, "pitch_freq=0.01")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pitch_frequency"), "{e}");
        assert!(set_prior(&mut p, "air_density=-1").is_err());
    }
}
