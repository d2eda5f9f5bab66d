//! The effects library: named physical model terms that the baseline model leaves out, each
//! with parameters (units, bounds) and a one-line physical meaning, switchable in a scenario
//! (`effects: [WakeShadowing(strength: 0.4, reference_deg: 10.0), …]`). Table and
//! verification: `docs/effects.md`.
//!
//! An [`Effect`] is plain data. Each acts where it physically lives:
//! * structure, at build ([`apply_to_structure`], [`apply_to_sections`],
//!   [`ActiveEffects::damping_coupling`]): eccentricity, flap inertia coupling, drag-wire heave
//!   stiffness, structural damping coupling;
//! * the deck's right-hand side ([`ActiveEffects`], installed with
//!   [`crate::AeroelasticDeck::with_effects`]): wake shadowing, amplitude-dependent aerodynamic
//!   damping, effect plugins ([`ExternalEffect`]);
//! * the aerodynamics at build (the root program): the H4*/A4* terms;
//! * the rig (the root program): actuation lag ([`FirstOrderLag`]), control delay, hinge
//!   friction ([`coulomb_torque_nm`]), laser geometry error ([`Effect::true_lasers`]);
//! * the wind (the root program): spanwise non-uniformity, turbulence level.
//!
//! Every effect at its "absent" value ([`library`]) reproduces the baseline bit for bit: the
//! terms are written so that the neutral value is an exact identity (× 1, + 0), not skipped.
//!
//! For a fitter: [`Effect::parameters`] lists the free parameters in a fixed order with their
//! bounds, [`Effect::with_parameters`] rebuilds the effect from a vector in that order.

use std::fmt::Debug;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{PlantError, Result};
use crate::inputs::{FlapInputs, SectionWinds};
use crate::sensors::LaserArray;
use crate::structure::DeckStructure;
use crate::{Eccentricity, FlapInertia, Section};

pub use smartbridge::N_SECTIONS;
/// Largest number of sections an [`ExternalEffect`]'s effectiveness buffer holds.
pub const MAX_SECTIONS: usize = 8;

/// One free parameter of an effect: its name, unit, current value and bounds (inclusive).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Field name in the scenario (`strength`, `k_n_per_m`, …).
    pub name: &'static str,
    /// Unit ("–" for dimensionless).
    pub unit: &'static str,
    /// Current value.
    pub value: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

/// A named physical effect that the baseline model lacks (module docs, `docs/effects.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Effect {
    /// Centre of mass off the centre of rotation: S = m r_e couples heave and pitch (Eq 9.1);
    /// added to the structure's own r_e.
    Eccentricity {
        /// r_e, mm, positive downwind; absent 0.
        r_e_mm: f64,
    },
    /// Flap inertia coupling (Eq 9.5): `scale` × Table 10.4 added to every section's flaps.
    FlapInertia {
        /// Multiple of Table 10.4, –; absent 0.
        scale: f64,
    },
    /// The upwind flap's wake shadows the downwind flap of the same section: the trailing
    /// flap's aerodynamic input is scaled by η = 1 − s·min(1, |α_l|/α_ref).
    WakeShadowing {
        /// s, –, in [0, 1]; absent 0.
        strength: f64,
        /// α_ref, deg: leading-flap angle at which the shadowing saturates.
        reference_deg: f64,
    },
    /// The flap the air sees lags the actuator output by a first-order lag τ (linkage and
    /// flap compliance).
    ActuationLag {
        /// τ, s; absent 0.
        tau_s: f64,
    },
    /// Extra delay of the control set-points, in control ticks (board latency).
    ControlDelay {
        /// n, ticks; absent 0.
        ticks: u32,
    },
    /// Sub-tick timing of the set-points: each reaches the actuators `shift_ticks` of a
    /// control tick later (positive) or earlier (negative) than the model's sampling puts it,
    /// by linear interpolation (extrapolation) between consecutive set-points,
    /// u_k − s·(u_k − u_{k−1}). It stands for a law the rig samples faster or with another
    /// latency than the model (a 1 kHz board against a 200 Hz model is s ≈ −0.4).
    ControlTiming {
        /// s, control ticks, in [−1, 1]; absent 0.
        shift_ticks: f64,
    },
    /// The heave aerodynamic stiffness terms H4*, A4*: `scale` × the derivative set's own
    /// H4*, A4* added to the aerodynamics (scale 1 restores them when `aero.drop` removes them).
    AeroStiffness {
        /// Multiple of the set's H4*, A4*, –; absent 0.
        scale: f64,
    },
    /// Amplitude-dependent aerodynamic damping: quadratic cross-flow drag of the moving deck,
    /// F_h = −½ρ C_h B L |ḣ_j| ḣ_j per section, M = −½ρ C_α (B⁴/32) L |α̇| α̇.
    AmplitudeDamping {
        /// C_h, –; absent 0.
        heave_coefficient: f64,
        /// C_α, –; absent 0.
        pitch_coefficient: f64,
    },
    /// The drag wires holding the deck in the wind add a vertical stiffness k to heave.
    DragWireStiffness {
        /// k, N/m; absent 0.
        k_n_per_m: f64,
    },
    /// Off-diagonal structural damping (suspension friction coupling heave and pitch).
    DampingCoupling {
        /// c_hα: heave force per pitch rate, N s/rad; absent 0.
        c_h_alpha_n_s_per_rad: f64,
        /// c_αh: pitch moment per heave rate, N s; absent 0.
        c_alpha_h_n_s: f64,
    },
    /// Spanwise wind non-uniformity: each section's speed factor S1..S4 multiplied by these.
    SpanwiseWind {
        /// Factors S1..S4, –; absent 1.
        factors: [f64; N_SECTIONS],
    },
    /// Turbulence level: longitudinal intensity σ_u/U added (in quadrature) to the wind's.
    Turbulence {
        /// σ_u/U, –; absent 0.
        intensity: f64,
    },
    /// Laser geometry error: the lasers sit at d + Δd, l + Δl while the rig derives h, α, β
    /// with the nominal d, l (Eq 5.2).
    LaserGeometry {
        /// Δd, mm; absent 0.
        d_error_mm: f64,
        /// Δl, mm; absent 0.
        l_error_mm: f64,
    },
    /// Coulomb friction in every flap hinge: a torque T opposing the flap rate, added to the
    /// actuator's external torque.
    HingeFriction {
        /// T, N m; absent 0.
        torque_nm: f64,
    },
    /// A user effect in a shared library (`docs/effects.md`, effect plugins).
    Plugin {
        /// Path of the library.
        library: String,
        /// Parameter values in the plugin's manifest order.
        #[serde(default)]
        params: Vec<f64>,
    },
}

fn p(name: &'static str, unit: &'static str, value: f64, lower: f64, upper: f64) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        value,
        lower,
        upper,
    }
}

impl Effect {
    /// Stable snake_case name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Eccentricity { .. } => "eccentricity",
            Self::FlapInertia { .. } => "flap_inertia",
            Self::WakeShadowing { .. } => "wake_shadowing",
            Self::ActuationLag { .. } => "actuation_lag",
            Self::ControlDelay { .. } => "control_delay",
            Self::ControlTiming { .. } => "control_timing",
            Self::AeroStiffness { .. } => "aero_stiffness",
            Self::AmplitudeDamping { .. } => "amplitude_damping",
            Self::DragWireStiffness { .. } => "drag_wire_stiffness",
            Self::DampingCoupling { .. } => "damping_coupling",
            Self::SpanwiseWind { .. } => "spanwise_wind",
            Self::Turbulence { .. } => "turbulence",
            Self::LaserGeometry { .. } => "laser_geometry",
            Self::HingeFriction { .. } => "hinge_friction",
            Self::Plugin { .. } => "plugin",
        }
    }

    /// One-line physical meaning.
    pub fn meaning(&self) -> &'static str {
        match self {
            Self::Eccentricity { .. } => {
                "centre of mass off the centre of rotation couples heave and pitch inertia (Eq 9.1)"
            }
            Self::FlapInertia { .. } => {
                "flap masses and inertias couple flap accelerations into the deck (Eq 9.5)"
            }
            Self::WakeShadowing { .. } => {
                "a deflected upwind flap disturbs the flow over the downwind flap of its section"
            }
            Self::ActuationLag { .. } => {
                "the flap the air sees lags the actuator output (first-order, linkage compliance)"
            }
            Self::ControlDelay { .. } => {
                "extra latency of the control board between sensing and set-point, in ticks"
            }
            Self::ControlTiming { .. } => {
                "set-points land a fraction of a control tick later or earlier (sampled control)"
            }
            Self::AeroStiffness { .. } => {
                "aerodynamic lift and moment proportional to heave displacement (H4*, A4*)"
            }
            Self::AmplitudeDamping { .. } => {
                "quadratic cross-flow drag of the moving deck: damping growing with amplitude"
            }
            Self::DragWireStiffness { .. } => {
                "the drag wires holding the deck against the wind add heave stiffness"
            }
            Self::DampingCoupling { .. } => {
                "suspension damping that couples heave and pitch (off-diagonal C)"
            }
            Self::SpanwiseWind { .. } => "the wind speed differs from section to section",
            Self::Turbulence { .. } => "longitudinal turbulence of the tunnel flow",
            Self::LaserGeometry { .. } => {
                "the lasers sit off their nominal d, l; the rig derives h, α, β with nominal ones"
            }
            Self::HingeFriction { .. } => "Coulomb friction in the flap hinges opposes flap motion",
            Self::Plugin { .. } => {
                "a user effect from a shared library (generalized forces, flap effectiveness)"
            }
        }
    }

    /// The free parameters, in the order [`Self::with_parameters`] takes them.
    /// A plugin's parameters are unbounded here (its manifest holds the bounds).
    pub fn parameters(&self) -> Vec<ParamSpec> {
        match self {
            Self::Eccentricity { r_e_mm } => vec![p("r_e_mm", "mm", *r_e_mm, -10.0, 10.0)],
            Self::FlapInertia { scale } => vec![p("scale", "–", *scale, 0.0, 3.0)],
            Self::WakeShadowing {
                strength,
                reference_deg,
            } => vec![
                p("strength", "–", *strength, 0.0, 1.0),
                p("reference_deg", "deg", *reference_deg, 0.5, 45.0),
            ],
            Self::ActuationLag { tau_s } => vec![p("tau_s", "s", *tau_s, 0.0, 0.2)],
            Self::ControlDelay { ticks } => {
                vec![p("ticks", "ticks", f64::from(*ticks), 0.0, 100.0)]
            }
            Self::ControlTiming { shift_ticks } => {
                vec![p("shift_ticks", "ticks", *shift_ticks, -1.0, 1.0)]
            }
            Self::AeroStiffness { scale } => vec![p("scale", "–", *scale, -2.0, 2.0)],
            Self::AmplitudeDamping {
                heave_coefficient,
                pitch_coefficient,
            } => vec![
                // Bounds from physics, not convenience: at C = 500 a 25 mm, 1.7 Hz heave
                // decay has an equivalent damping ratio of about 14 % (C ≈ 11 matches the
                // Table 10.2 structural ζ_h); the term also stands for quadratic friction of
                // the suspension, and an independent generator needed 50–150 (issue 21).
                p("heave_coefficient", "–", *heave_coefficient, 0.0, 500.0),
                p("pitch_coefficient", "–", *pitch_coefficient, 0.0, 500.0),
            ],
            Self::DragWireStiffness { k_n_per_m } => {
                vec![p("k_n_per_m", "N/m", *k_n_per_m, 0.0, 5000.0)]
            }
            Self::DampingCoupling {
                c_h_alpha_n_s_per_rad,
                c_alpha_h_n_s,
            } => vec![
                p(
                    "c_h_alpha_n_s_per_rad",
                    "N s/rad",
                    *c_h_alpha_n_s_per_rad,
                    -20.0,
                    20.0,
                ),
                p("c_alpha_h_n_s", "N s", *c_alpha_h_n_s, -20.0, 20.0),
            ],
            Self::SpanwiseWind { factors } => ["s1", "s2", "s3", "s4"]
                .iter()
                .zip(factors)
                .map(|(n, f)| p(n, "–", *f, 0.5, 1.5))
                .collect(),
            Self::Turbulence { intensity } => vec![p("intensity", "–", *intensity, 0.0, 0.2)],
            Self::LaserGeometry {
                d_error_mm,
                l_error_mm,
            } => vec![
                p("d_error_mm", "mm", *d_error_mm, -50.0, 50.0),
                p("l_error_mm", "mm", *l_error_mm, -100.0, 100.0),
            ],
            Self::HingeFriction { torque_nm } => vec![p("torque_nm", "N m", *torque_nm, 0.0, 0.5)],
            Self::Plugin { params, .. } => params
                .iter()
                .map(|v| p("param", "", *v, f64::NEG_INFINITY, f64::INFINITY))
                .collect(),
        }
    }

    /// The same effect with new parameter values (order of [`Self::parameters`]); each is
    /// checked against its bounds, `ticks` must be a whole number.
    pub fn with_parameters(&self, v: &[f64]) -> Result<Effect> {
        let specs = self.parameters();
        if v.len() != specs.len() {
            return Err(PlantError::Inconsistent {
                field: self.name().into(),
                reason: format!(
                    "{} parameter values for {} parameters",
                    v.len(),
                    specs.len()
                ),
            });
        }
        let e = match self {
            Self::Eccentricity { .. } => Self::Eccentricity { r_e_mm: v[0] },
            Self::FlapInertia { .. } => Self::FlapInertia { scale: v[0] },
            Self::WakeShadowing { .. } => Self::WakeShadowing {
                strength: v[0],
                reference_deg: v[1],
            },
            Self::ActuationLag { .. } => Self::ActuationLag { tau_s: v[0] },
            Self::ControlDelay { .. } => {
                if v[0].fract() != 0.0 || !(0.0..=f64::from(u32::MAX)).contains(&v[0]) {
                    return Err(PlantError::Invalid {
                        field: "control_delay.ticks".into(),
                        value: v[0],
                        reason: "must be a whole number of ticks",
                    });
                }
                Self::ControlDelay { ticks: v[0] as u32 }
            }
            Self::ControlTiming { .. } => Self::ControlTiming { shift_ticks: v[0] },
            Self::AeroStiffness { .. } => Self::AeroStiffness { scale: v[0] },
            Self::AmplitudeDamping { .. } => Self::AmplitudeDamping {
                heave_coefficient: v[0],
                pitch_coefficient: v[1],
            },
            Self::DragWireStiffness { .. } => Self::DragWireStiffness { k_n_per_m: v[0] },
            Self::DampingCoupling { .. } => Self::DampingCoupling {
                c_h_alpha_n_s_per_rad: v[0],
                c_alpha_h_n_s: v[1],
            },
            Self::SpanwiseWind { .. } => Self::SpanwiseWind {
                factors: [v[0], v[1], v[2], v[3]],
            },
            Self::Turbulence { .. } => Self::Turbulence { intensity: v[0] },
            Self::LaserGeometry { .. } => Self::LaserGeometry {
                d_error_mm: v[0],
                l_error_mm: v[1],
            },
            Self::HingeFriction { .. } => Self::HingeFriction { torque_nm: v[0] },
            Self::Plugin { library, .. } => Self::Plugin {
                library: library.clone(),
                params: v.to_vec(),
            },
        };
        e.validate()?;
        Ok(e)
    }

    /// Every parameter finite and within its bounds; the error names `<name>.<parameter>`.
    pub fn validate(&self) -> Result<()> {
        for s in self.parameters() {
            if s.value.is_nan() || (s.lower.is_finite() && !(s.lower..=s.upper).contains(&s.value))
            {
                return Err(PlantError::Invalid {
                    field: format!("{}.{}", self.name(), s.name),
                    value: s.value,
                    reason: "not within the effect's bounds (docs/effects.md)",
                });
            }
            if !s.value.is_finite() {
                return Err(PlantError::Invalid {
                    field: format!("{}.{}", self.name(), s.name),
                    value: s.value,
                    reason: "must be finite",
                });
            }
        }
        if let Self::Plugin { library, .. } = self
            && library.is_empty()
        {
            return Err(PlantError::Inconsistent {
                field: "plugin.library".into(),
                reason: "empty library path".into(),
            });
        }
        Ok(())
    }

    /// The true laser array of the rig for the nominal one: d + Δd, l + Δl with
    /// [`Effect::LaserGeometry`], the nominal array for every other effect.
    pub fn true_lasers(&self, nominal: &LaserArray) -> LaserArray {
        match self {
            Self::LaserGeometry {
                d_error_mm,
                l_error_mm,
            } => LaserArray {
                d_m: nominal.d_m + d_error_mm * 1e-3,
                l_m: nominal.l_m + l_error_mm * 1e-3,
                ..*nominal
            },
            _ => *nominal,
        }
    }
}

/// Every built-in effect at its "absent" value (each reproduces the baseline exactly), in
/// the order of `docs/effects.md`: the starting point of a fitter.
pub fn library() -> Vec<Effect> {
    vec![
        Effect::Eccentricity { r_e_mm: 0.0 },
        Effect::FlapInertia { scale: 0.0 },
        Effect::WakeShadowing {
            strength: 0.0,
            reference_deg: 10.0,
        },
        Effect::ActuationLag { tau_s: 0.0 },
        Effect::ControlDelay { ticks: 0 },
        Effect::ControlTiming { shift_ticks: 0.0 },
        Effect::AeroStiffness { scale: 0.0 },
        Effect::AmplitudeDamping {
            heave_coefficient: 0.0,
            pitch_coefficient: 0.0,
        },
        Effect::DragWireStiffness { k_n_per_m: 0.0 },
        Effect::DampingCoupling {
            c_h_alpha_n_s_per_rad: 0.0,
            c_alpha_h_n_s: 0.0,
        },
        Effect::SpanwiseWind {
            factors: [1.0; N_SECTIONS],
        },
        Effect::Turbulence { intensity: 0.0 },
        Effect::LaserGeometry {
            d_error_mm: 0.0,
            l_error_mm: 0.0,
        },
        Effect::HingeFriction { torque_nm: 0.0 },
    ]
}

/// Check a list of effects; the error names `effects[i].<name>.<parameter>`.
pub fn validate_all(effects: &[Effect]) -> Result<()> {
    for (i, e) in effects.iter().enumerate() {
        e.validate()
            .map_err(|err| err.within(&format!("effects[{i}]")))?;
    }
    Ok(())
}

/// Structural effects on the 3-DOF totals: eccentricity (r_e added) and drag-wire heave
/// stiffness (k added to K_h).
pub fn apply_to_structure(effects: &[Effect], s: &mut DeckStructure) {
    for e in effects {
        match e {
            Effect::Eccentricity { r_e_mm } => {
                let base = s.eccentricity.map_or(0.0, |e| e.r_e_m);
                s.eccentricity = Some(Eccentricity {
                    r_e_m: base + r_e_mm * 1e-3,
                });
            }
            Effect::DragWireStiffness { k_n_per_m } => s.heave_stiffness_n_per_m += k_n_per_m,
            _ => {}
        }
    }
}

/// Flap inertia coupling: `scale` × Table 10.4 added to every section's flap inertia.
pub fn apply_to_sections(effects: &[Effect], sections: &mut [Section]) {
    for e in effects {
        if let Effect::FlapInertia { scale } = e {
            let t = FlapInertia::TABLE_10_4;
            for s in sections.iter_mut() {
                let b = s.flap_inertia.unwrap_or(FlapInertia {
                    s_l_kg_m_per_m: 0.0,
                    s_t_kg_m_per_m: 0.0,
                    i_l_kg_m2_per_m: 0.0,
                    i_t_kg_m2_per_m: 0.0,
                });
                s.flap_inertia = Some(FlapInertia {
                    s_l_kg_m_per_m: b.s_l_kg_m_per_m + scale * t.s_l_kg_m_per_m,
                    s_t_kg_m_per_m: b.s_t_kg_m_per_m + scale * t.s_t_kg_m_per_m,
                    i_l_kg_m2_per_m: b.i_l_kg_m2_per_m + scale * t.i_l_kg_m2_per_m,
                    i_t_kg_m2_per_m: b.i_t_kg_m2_per_m + scale * t.i_t_kg_m2_per_m,
                });
            }
        }
    }
}

/// A user effect evaluated inside the deck's right-hand side (an effect plugin, or any Rust
/// implementation). Both functions must be pure functions of their arguments: the integrator
/// calls them several times per step at trial states.
pub trait ExternalEffect: Send + Sync + Debug {
    /// Name for messages.
    fn name(&self) -> &str;
    /// Generalized forces (heave N, pitch N m, roll N m) added to the deck's right-hand side.
    /// `x`: the state (`x[..6]` = h, α, β, ḣ, α̇, β̇). `out` starts at zero.
    fn generalized_forces(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        out: &mut [f64; 3],
    );
    /// Aerodynamic effectiveness factor of every flap (l1..ln, t1..tn; `out` has 2n entries
    /// and starts at 1): it multiplies the flap's angle, rate and acceleration as the
    /// aerodynamics see them (not its inertia).
    fn flap_effectiveness(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        out: &mut [f64],
    );
    /// A fault seen during evaluation (the rig stops the run on it); `None` when healthy.
    fn fault(&self) -> Option<String> {
        None
    }
}

/// Wake shadowing of the trailing flaps by the leading flaps (one section each).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WakeShadowing {
    /// s, –, in [0, 1].
    pub strength: f64,
    /// α_ref, rad.
    pub reference_rad: f64,
}

impl WakeShadowing {
    /// Effectiveness of the trailing flap for a leading-flap angle α_l, rad:
    /// η = 1 − s·min(1, |α_l|/α_ref). η = 1 exactly when α_l = 0 or s = 0.
    pub fn trailing_effectiveness(&self, leading_angle_rad: f64) -> f64 {
        1.0 - self.strength * (leading_angle_rad.abs() / self.reference_rad).min(1.0)
    }
}

/// The effects that act inside [`crate::AeroelasticDeck`]'s right-hand side and its
/// structural damping matrix.
#[derive(Debug, Clone, Default)]
pub struct ActiveEffects {
    /// Wake shadowing of the trailing flaps.
    pub wake_shadowing: Option<WakeShadowing>,
    /// Quadratic cross-flow drag coefficients (C_h, C_α), –.
    pub amplitude_damping: Option<[f64; 2]>,
    /// The quadratic drag is held over each actuator step instead of acting in the
    /// right-hand side: the rig evaluates it from the state at the step's start
    /// ([`crate::AeroelasticDeck::held_drag_forces`]) and passes it in as a held force, as it
    /// does the flap motion, so that the deck stays affine in its state for the exact
    /// integrator ([`crate::AeroelasticDeck::holding_amplitude_damping`]).
    pub hold_amplitude_damping: bool,
    /// Off-diagonal damping (c_hα N s/rad, c_αh N s), added to C at build.
    pub damping_coupling: [f64; 2],
    /// User effects (plugins).
    pub external: Vec<Arc<dyn ExternalEffect>>,
}

impl ActiveEffects {
    /// The right-hand-side and damping effects of a list; `external` are the loaded plugins
    /// (in the order of the list's `Plugin` entries).
    pub fn from_effects(effects: &[Effect], external: Vec<Arc<dyn ExternalEffect>>) -> Self {
        let mut a = Self {
            external,
            ..Self::default()
        };
        for e in effects {
            match e {
                Effect::WakeShadowing {
                    strength,
                    reference_deg,
                } => {
                    a.wake_shadowing = Some(WakeShadowing {
                        strength: *strength,
                        reference_rad: reference_deg.to_radians(),
                    })
                }
                Effect::AmplitudeDamping {
                    heave_coefficient,
                    pitch_coefficient,
                } => {
                    let d = a.amplitude_damping.get_or_insert([0.0; 2]);
                    d[0] += heave_coefficient;
                    d[1] += pitch_coefficient;
                }
                Effect::DampingCoupling {
                    c_h_alpha_n_s_per_rad,
                    c_alpha_h_n_s,
                } => {
                    a.damping_coupling[0] += c_h_alpha_n_s_per_rad;
                    a.damping_coupling[1] += c_alpha_h_n_s;
                }
                _ => {}
            }
        }
        a
    }

    /// True when nothing acts in the right-hand side (the damping coupling acts at build).
    pub fn rhs_is_empty(&self) -> bool {
        self.wake_shadowing.is_none()
            && self.amplitude_damping.is_none()
            && self.external.is_empty()
    }

    /// The first fault reported by an external effect.
    pub fn fault(&self) -> Option<String> {
        self.external
            .iter()
            .find_map(|e| e.fault().map(|f| format!("effect {}: {f}", e.name())))
    }
}

/// Quadratic cross-flow drag force of one section, N: −½ρ C_h B span |v| v for the local
/// heave velocity v, m/s.
pub fn heave_drag_n(rho: f64, c_h: f64, width_m: f64, span_m: f64, v_mps: f64) -> f64 {
    -0.5 * rho * c_h * width_m * span_m * v_mps.abs() * v_mps
}

/// Quadratic cross-flow drag moment of one section, N m: −½ρ C_α (B⁴/32) span |α̇| α̇ (the
/// drag ½ρ C_α |x α̇| x α̇ of each chord strip at x, times x, integrated over the width).
pub fn pitch_drag_nm(rho: f64, c_a: f64, width_m: f64, span_m: f64, rate_rad_s: f64) -> f64 {
    -0.5 * rho * c_a * width_m.powi(4) / 32.0 * span_m * rate_rad_s.abs() * rate_rad_s
}

/// Coulomb hinge friction, N m: −T sign(ω) (zero at rest; no stiction).
pub fn coulomb_torque_nm(torque_nm: f64, rate_rad_s: f64) -> f64 {
    if rate_rad_s > 0.0 {
        -torque_nm
    } else if rate_rad_s < 0.0 {
        torque_nm
    } else {
        0.0
    }
}

/// A first-order lag τ ẏ = u − y, advanced exactly over a step in which the input moves
/// linearly (first-order hold). τ = 0 passes the input through unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderLag {
    /// τ, s.
    pub tau_s: f64,
    /// Output y.
    pub y: f64,
    /// Output rate ẏ.
    pub rate: f64,
}

impl FirstOrderLag {
    /// At rest at `y0`.
    pub fn new(tau_s: f64, y0: f64) -> Self {
        Self {
            tau_s,
            y: y0,
            rate: 0.0,
        }
    }

    /// Advance over `dt` with the input going linearly from `u0` to `u1`; returns the new y:
    /// y(dt) = u1 − τ r + (y0 − u0 + τ r) e^(−dt/τ), r = (u1 − u0)/dt.
    pub fn advance(&mut self, dt: f64, u0: f64, u1: f64) -> f64 {
        if self.tau_s == 0.0 {
            self.rate = (u1 - u0) / dt;
            self.y = u1;
            return u1;
        }
        let r = (u1 - u0) / dt;
        let tr = self.tau_s * r;
        self.y = u1 - tr + (self.y - u0 + tr) * (-dt / self.tau_s).exp();
        self.rate = (u1 - self.y) / self.tau_s;
        self.y
    }
}
