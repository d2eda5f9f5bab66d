//! External torques at the flap hinge (seed §6.2.3, Eq 6.3–6.8).
//!
//! Sign convention (docs/conventions.md): a flap angle δ is positive in the nose-up sense;
//! a hinge torque is positive when it drives δ positive. A flap is a plate from its hinge
//! towards its free edge, which points downwind for a trailing flap and upwind for a leading
//! flap ([`Edge::free_edge_sign`] = +1 / −1).
//!
//! * Gravity (Eq 6.3): the centre of mass sits `cg_offset_m` from the hinge along the plate,
//!   so `τ_G = e · r_G · m · g · cos(δ + α_deck)`: it pulls the free edge down (towards +δ for
//!   a trailing flap, −δ for a leading flap).
//! * Wind (Eq 6.4–6.8): the seed's torque magnitude `r_W (F_L |cos θ| + F_D |sin θ|)` is the
//!   moment about the hinge of the plate's normal force, acting at the aerodynamic centre
//!   (quarter chord from the flap's upwind edge). With the angle of attack
//!   θ_w = δ + deck pitch + incidence, the normal force points up for θ_w > 0; with x_W the
//!   signed distance from the hinge to the aerodynamic centre, positive downwind,
//!   `τ_W = −x_W · (F_L |cos θ_w| + F_D |sin θ_w|)`, |x_W| = r_W. A flap hinged at its upwind
//!   edge (a trailing flap) has x_W = +c/4 and a restoring (weathervane) torque; a flap hinged
//!   at its downwind edge (a leading flap) has x_W = −3c/4 and a divergent one.

use serde::{Deserialize, Serialize};

use crate::FlapEnvironment;
use crate::error::{ActuatorError, check_non_negative, check_positive};
pub use smartbridge::Edge;

/// Hinge axis inside the flap's deck-side edge, m: the 139 mm flap adds only 120 mm to the
/// deck width because it is partially incorporated in the deck (§5.1.3), 19 mm.
pub const HINGE_INSET_M: f64 = 0.139 - 0.120;

/// Standard gravity, m/s² (the seed's 9.81).
pub const G_M_S2: f64 = 9.81;

/// Gravity torque, Eq 6.3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravityTorque {
    /// Mass whose centre is off the hinge axis, kg (the seed excludes motor and driver,
    /// which sit on the axis).
    pub mass_kg: f64,
    /// r_G: hinge to centre of mass along the flap's symmetry axis, m.
    pub cg_offset_m: f64,
    /// Gravitational acceleration, m/s².
    pub g_m_s2: f64,
}

impl GravityTorque {
    /// τ_G (N m, positive towards +δ) for flap angle `angle_rad` relative to the deck and the
    /// deck's pitch `deck_pitch_rad`.
    pub fn torque_nm(&self, edge: Edge, angle_rad: f64, deck_pitch_rad: f64) -> f64 {
        edge.free_edge_sign()
            * self.cg_offset_m
            * self.mass_kg
            * self.g_m_s2
            * (angle_rad + deck_pitch_rad).cos()
    }

    pub(crate) fn validate(&self) -> Result<(), ActuatorError> {
        check_non_negative("gravity.mass_kg", self.mass_kg)?;
        check_non_negative("gravity.cg_offset_m", self.cg_offset_m)?;
        check_non_negative("gravity.g_m_s2", self.g_m_s2)
    }
}

/// Lift coefficient of the flap against its angle of attack.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum LiftModel {
    /// Eq 6.7, the seed's stall model `C_L = C_Lmax sin(π θ / (2 θ_s))`. It peaks at the
    /// stall angle θ_s and falls beyond it, reaching 0 at 2 θ_s; past 2 θ_s the flow is taken
    /// as fully separated (C_L = 0, drag only, as the seed's 90° point: "only drag and no
    /// lift"), so C_L never turns negative on the positive side.
    StallSine {
        /// C_Lθs, the maximal lift coefficient (the seed's fit: 2.9).
        cl_max: f64,
        /// θ_s, the stall angle, degrees (the seed: 30°).
        stall_angle_deg: f64,
    },
    /// Eq 6.6, thin-airfoil theory `C_L = 2π θ` (no stall; the seed's comparison curve).
    ThinAirfoil,
}

impl LiftModel {
    /// C_L at angle of attack `theta_rad` (odd in θ).
    pub fn cl(&self, theta_rad: f64) -> f64 {
        match *self {
            LiftModel::StallSine {
                cl_max,
                stall_angle_deg,
            } => {
                let ts = stall_angle_deg.to_radians();
                if theta_rad.abs() >= 2.0 * ts {
                    0.0
                } else {
                    cl_max * (std::f64::consts::PI * theta_rad / (2.0 * ts)).sin()
                }
            }
            LiftModel::ThinAirfoil => 2.0 * std::f64::consts::PI * theta_rad,
        }
    }
}

/// Wind torque with the seed's flap force model, Eq 6.4–6.8.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindTorque {
    /// A, flap surface area (span × chord), m².
    pub area_m2: f64,
    /// x_W: signed distance from the hinge to the aerodynamic centre, positive downwind, m
    /// (|x_W| is the seed's r_W).
    pub aero_center_downwind_of_hinge_m: f64,
    /// Air density ρ, kg/m³ (conventions: 1.3).
    pub air_density_kg_m3: f64,
    /// C_L(θ), Eq 6.6 or 6.7.
    pub lift: LiftModel,
    /// C_D90 in `C_D = C_D90 sin θ`, Eq 6.8 (the seed's fit: 2.0).
    pub cd_90: f64,
}

impl WindTorque {
    /// The seed's coefficients (Eq 6.7, 6.8 with C_Lθs = 2.9 at θ_s = 30°, C_D90 = 2.0) for a
    /// flap of `span_m` × `chord_m` on `edge`, ρ = 1.3 kg/m³. The hinge axis sits
    /// [`HINGE_INSET_M`] inside the flap's deck-side edge, so the aerodynamic centre (quarter
    /// chord from the upwind edge) is x_W = c/4 − inset downwind of it for a trailing flap and
    /// x_W = −(3c/4 − inset) for a leading flap.
    pub fn seed(span_m: f64, chord_m: f64, edge: Edge) -> Self {
        WindTorque {
            area_m2: span_m * chord_m,
            aero_center_downwind_of_hinge_m: match edge {
                Edge::Trailing => 0.25 * chord_m - HINGE_INSET_M,
                Edge::Leading => -(0.75 * chord_m - HINGE_INSET_M),
            },
            air_density_kg_m3: 1.3,
            lift: LiftModel::StallSine {
                cl_max: 2.9,
                stall_angle_deg: 30.0,
            },
            cd_90: 2.0,
        }
    }

    /// C_D at angle of attack `theta_rad`, Eq 6.8 (odd in θ, as printed).
    pub fn cd(&self, theta_rad: f64) -> f64 {
        self.cd_90 * theta_rad.sin()
    }

    /// The magnitude form of Eq 6.4, `r_W (F_L |cos θ| + F_D |sin θ|)`, N m, with
    /// F = ½ ρ U² C A (Eq 6.5). Odd in θ; θ is clamped to ±90°.
    pub fn seed_torque_nm(&self, wind_mps: f64, theta_rad: f64) -> f64 {
        let t = theta_rad.clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        let qa = 0.5 * self.air_density_kg_m3 * wind_mps * wind_mps * self.area_m2;
        let f_l = qa * self.lift.cl(t);
        let f_d = qa * self.cd(t);
        self.aero_center_downwind_of_hinge_m.abs() * (f_l * t.cos().abs() + f_d * t.sin().abs())
    }

    /// τ_W at the hinge, N m, positive towards +δ (see the module doc for the sign).
    pub fn torque_nm(&self, wind_mps: f64, flow_angle_rad: f64) -> f64 {
        -self.aero_center_downwind_of_hinge_m.signum()
            * self.seed_torque_nm(wind_mps, flow_angle_rad)
    }

    pub(crate) fn validate(&self) -> Result<(), ActuatorError> {
        check_non_negative("wind.area_m2", self.area_m2)?;
        if !self.aero_center_downwind_of_hinge_m.is_finite() {
            return Err(ActuatorError::InvalidParameter {
                name: "wind.aero_center_downwind_of_hinge_m",
                value: self.aero_center_downwind_of_hinge_m,
                reason: "must be finite",
            });
        }
        check_non_negative("wind.air_density_kg_m3", self.air_density_kg_m3)?;
        check_non_negative("wind.cd_90", self.cd_90)?;
        if let LiftModel::StallSine {
            cl_max,
            stall_angle_deg,
        } = self.lift
        {
            check_non_negative("wind.lift.cl_max", cl_max)?;
            check_positive("wind.lift.stall_angle_deg", stall_angle_deg)?;
        }
        Ok(())
    }
}

/// The external hinge torque (gravity + wind + a constant torque) as a function of the flap
/// angle alone, for an environment held over an actuator step: everything that does not
/// depend on the angle is computed once in [`HeldTorque::new`], and [`HeldTorque::at`] needs
/// one `sin_cos` per call instead of five transcendental calls. It equals the sum of
/// [`GravityTorque::torque_nm`], [`WindTorque::torque_nm`] and the constant to rounding
/// (gravity through cos(θ_w − ψ) = cos θ_w cos ψ + sin θ_w sin ψ with ψ = θ_w − δ − α_deck;
/// the seed's stall sine at θ_s = 30° through sin 3θ = sin θ (3 − 4 sin² θ)); beyond ±90°
/// of flow angle it falls back to the direct formulas.
///
/// [`HeldTorque::around`] makes it cheaper still for angles near a reference angle δ₀ (the
/// flap's angle at the start of the actuator step; at the seed's profile velocity of 600°/s
/// it moves 0.0105 rad a millisecond): sin θ and cos θ are then taken from sin θ₀, cos θ₀
/// (one `sin_cos` per step) and the angle-addition formulas, with sin Δ and 1 − cos Δ of the
/// small Δ = δ − δ₀ from their Taylor series to Δ⁷ and Δ⁶ (truncation below 7e-19 for
/// |Δ| ≤ [`HeldTorque::NEAR_RAD`]; farther angles use `sin_cos`), equal to rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldTorque {
    gravity: Option<(GravityTorque, Edge)>,
    wind: Option<WindTorque>,
    /// e · r_G · m · g.
    g_coef: f64,
    /// −x_W · ½ ρ U² A.
    w_coef: f64,
    /// Flow angle minus flap angle (deck pitch + incidence), rad.
    offset_rad: f64,
    /// Deck pitch, rad.
    pitch_rad: f64,
    /// ψ = offset − pitch, rad.
    psi_rad: f64,
    wind_mps: f64,
    constant_nm: f64,
    /// Of [`HeldTorque::around`].
    reference: Option<Reference>,
}

/// The reference angle δ₀ of [`HeldTorque::around`], sin θ₀ and cos θ₀ of its flow angle,
/// and sin ψ, cos ψ.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reference {
    a0: f64,
    s0: f64,
    c0: f64,
    sin_psi: f64,
    cos_psi: f64,
}

impl HeldTorque {
    /// Largest |δ − δ₀|, rad, taken through the reference angle of [`HeldTorque::around`].
    pub const NEAR_RAD: f64 = 0.02;

    /// The torque of `gravity` and `wind` (either may be absent) on a flap on `edge`, with
    /// wind speed `wind_mps`, flow angle offset `offset_rad` (deck pitch + incidence), deck
    /// pitch `pitch_rad`, plus `constant_nm`.
    pub fn new(
        gravity: Option<GravityTorque>,
        wind: Option<WindTorque>,
        edge: Edge,
        wind_mps: f64,
        offset_rad: f64,
        pitch_rad: f64,
        constant_nm: f64,
    ) -> Self {
        HeldTorque {
            gravity: gravity.map(|g| (g, edge)),
            wind,
            g_coef: gravity_coef(gravity, edge),
            w_coef: wind_coef(wind, wind_mps),
            offset_rad,
            pitch_rad,
            psi_rad: offset_rad - pitch_rad,
            wind_mps,
            constant_nm,
            reference: None,
        }
    }

    /// The same torque, evaluated through the reference angle `angle_rad` (type doc; sin θ₀,
    /// cos θ₀, sin ψ and cos ψ by [`crate::trig::sin_cos`], as the lanes take them).
    pub fn around(self, angle_rad: f64) -> Self {
        let (s0, c0) = crate::trig::sin_cos(angle_rad + self.offset_rad);
        let (sin_psi, cos_psi) = crate::trig::sin_cos(self.psi_rad);
        HeldTorque {
            reference: Some(Reference {
                a0: angle_rad,
                s0,
                c0,
                sin_psi,
                cos_psi,
            }),
            ..self
        }
    }

    /// (sin ψ, cos ψ) and (sin θ, cos θ) of the flow angle θ at flap angle `angle_rad`.
    #[inline]
    fn sin_cos(&self, angle_rad: f64, theta: f64) -> ((f64, f64), (f64, f64)) {
        match self.reference {
            Some(r) => {
                let d = angle_rad - r.a0;
                let sc = if d.abs() <= Self::NEAR_RAD {
                    near_sin_cos(d, r.s0, r.c0)
                } else {
                    theta.sin_cos()
                };
                ((r.sin_psi, r.cos_psi), sc)
            }
            None => (crate::trig::sin_cos(self.psi_rad), theta.sin_cos()),
        }
    }
}

/// e · r_G · m · g of [`HeldTorque`] (0 without gravity).
#[inline]
fn gravity_coef(gravity: Option<GravityTorque>, edge: Edge) -> f64 {
    gravity.map_or(0.0, |g| {
        edge.free_edge_sign() * g.cg_offset_m * g.mass_kg * g.g_m_s2
    })
}

/// −x_W · ½ ρ U² A of [`HeldTorque`] (0 without wind).
#[inline]
fn wind_coef(wind: Option<WindTorque>, wind_mps: f64) -> f64 {
    wind.map_or(0.0, |w| {
        -w.aero_center_downwind_of_hinge_m
            * (0.5 * w.air_density_kg_m3 * wind_mps * wind_mps * w.area_m2)
    })
}

/// The wind lift of a lane of [`TorqueLanes`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum LaneLift {
    None,
    Stall30,
    Thin,
}

/// `N` [`HeldTorque`]s near their reference angles, as arrays of plain numbers (one lane
/// each, for the motor bank's lanes, `dc_motor::lanes`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TorqueLanes<const N: usize> {
    wind: [Option<WindTorque>; N],
    gravity: [bool; N],
    lift: [LaneLift; N],
    g_coef: [f64; N],
    w_coef: [f64; N],
    offset_rad: [f64; N],
    psi_rad: [f64; N],
    sin_psi: [f64; N],
    cos_psi: [f64; N],
    constant_nm: [f64; N],
    cl_max: [f64; N],
    cd_90: [f64; N],
    a0: [f64; N],
    s0: [f64; N],
    c0: [f64; N],
}

impl<const N: usize> TorqueLanes<N> {
    /// The lanes of flaps with these loads (gravity, wind, edge), their environment to be
    /// set by [`Self::set`]; `None` unless every lift model is one the lanes handle (the
    /// seed's stall sine at θ_s = 30° or thin-airfoil theory).
    pub(crate) fn new(
        loads: [(Option<GravityTorque>, Option<WindTorque>, Edge); N],
    ) -> Option<Self> {
        let mut lanes = TorqueLanes {
            wind: [None; N],
            gravity: [false; N],
            lift: [LaneLift::None; N],
            g_coef: [0.0; N],
            w_coef: [0.0; N],
            offset_rad: [0.0; N],
            psi_rad: [0.0; N],
            sin_psi: [0.0; N],
            cos_psi: [0.0; N],
            constant_nm: [0.0; N],
            cl_max: [0.0; N],
            cd_90: [0.0; N],
            a0: [0.0; N],
            s0: [0.0; N],
            c0: [0.0; N],
        };
        for (l, (gravity, wind, edge)) in loads.into_iter().enumerate() {
            (lanes.lift[l], lanes.cl_max[l], lanes.cd_90[l]) = match wind {
                None => (LaneLift::None, 0.0, 0.0),
                Some(w) => match w.lift {
                    LiftModel::StallSine {
                        cl_max,
                        stall_angle_deg: 30.0,
                    } => (LaneLift::Stall30, cl_max, w.cd_90),
                    LiftModel::ThinAirfoil => (LaneLift::Thin, 0.0, w.cd_90),
                    LiftModel::StallSine { .. } => return None,
                },
            };
            lanes.wind[l] = wind;
            lanes.gravity[l] = gravity.is_some();
            lanes.g_coef[l] = gravity_coef(gravity, edge);
        }
        Some(lanes)
    }

    /// Lane `l` in `env` around the reference angle `a0`: as [`HeldTorque::new`] and
    /// [`HeldTorque::around`] would have it once [`Self::reference`] has run.
    #[inline]
    pub(crate) fn set(&mut self, l: usize, env: &FlapEnvironment, a0: f64) {
        self.a0[l] = a0;
        self.w_coef[l] = wind_coef(self.wind[l], env.wind_mps);
        self.offset_rad[l] = env.flow_angle_offset_rad;
        self.psi_rad[l] = env.flow_angle_offset_rad - env.deck_pitch_rad;
        self.constant_nm[l] = env.reaction_torque_nm;
    }

    /// sin θ₀, cos θ₀ of every lane's reference angle and sin ψ, cos ψ, as
    /// [`HeldTorque::around`] takes them ([`crate::trig::sin_cos`]; the loops vectorize).
    #[inline(always)]
    pub(crate) fn reference(&mut self) {
        let theta0 = std::array::from_fn(|l| self.a0[l] + self.offset_rad[l]);
        (self.s0, self.c0) = crate::trig::sin_cos_each(&theta0);
        (self.sin_psi, self.cos_psi) = crate::trig::sin_cos_each(&self.psi_rad);
    }

    /// Lane `l`'s [`HeldTorque::at`] (the same series and [`InRange::torque`], so the same
    /// bits), and `false` where that takes another path (flow angle beyond ±90°, or farther
    /// than [`HeldTorque::NEAR_RAD`] from the reference angle). Without branches, so that a
    /// loop over the lanes vectorizes.
    #[inline(always)]
    pub(crate) fn at(&self, l: usize, angle_rad: f64) -> (f64, bool) {
        let theta = angle_rad + self.offset_rad[l];
        let d = angle_rad - self.a0[l];
        let ok = theta.abs() <= std::f64::consts::FRAC_PI_2 && d.abs() <= HeldTorque::NEAR_RAD;
        let (s, c) = near_sin_cos(d, self.s0[l], self.c0[l]);
        let stall = if theta.abs() < 2.0 * 30f64.to_radians() {
            stall30_cl(self.cl_max[l], s)
        } else {
            0.0
        };
        let thin = LiftModel::ThinAirfoil.cl(theta);
        let cl = if self.lift[l] == LaneLift::Stall30 {
            stall
        } else {
            thin
        };
        let parts = InRange {
            constant_nm: self.constant_nm[l],
            gravity: self.gravity[l],
            g_coef: self.g_coef[l],
            cos_psi: self.cos_psi[l],
            sin_psi: self.sin_psi[l],
            wind: self.lift[l] != LaneLift::None,
            w_coef: self.w_coef[l],
            cd_90: self.cd_90[l],
        };
        (parts.torque(s, c, cl), ok)
    }
}

/// The parts of a [`HeldTorque`] at a flow angle within ±90°, as plain numbers.
#[derive(Debug, Clone, Copy)]
struct InRange {
    constant_nm: f64,
    gravity: bool,
    g_coef: f64,
    cos_psi: f64,
    sin_psi: f64,
    wind: bool,
    w_coef: f64,
    cd_90: f64,
}

impl InRange {
    /// The torque from sin θ, cos θ of the flow angle θ (|θ| ≤ 90°) and the lift
    /// coefficient `cl`: the constant, gravity through cos(δ + α_deck) = cos(θ − ψ), and the
    /// wind's F_L |cos θ| + F_D |sin θ| with C_D = C_D90 sin θ. The one formula of
    /// [`HeldTorque::at`] and the lanes' [`TorqueLanes::at`]; selects only, so that it
    /// vectorizes.
    #[inline(always)]
    fn torque(&self, s: f64, c: f64, cl: f64) -> f64 {
        let tau = self.constant_nm;
        let g = tau + self.g_coef * (c * self.cos_psi + s * self.sin_psi);
        let tau = if self.gravity { g } else { tau };
        let w = tau + self.w_coef * (cl * c + self.cd_90 * s * s.abs());
        if self.wind { w } else { tau }
    }
}

/// The seed's stall sine at θ_s = 30° from s = sin θ: sin(π θ / (2 θ_s)) = sin 3θ =
/// s (3 − 4 s²).
#[inline(always)]
fn stall30_cl(cl_max: f64, s: f64) -> f64 {
    cl_max * s * (3.0 - 4.0 * s * s)
}

/// sin θ, cos θ at θ = θ₀ + Δ from s₀ = sin θ₀, c₀ = cos θ₀ and the Taylor series of sin Δ
/// and 1 − cos Δ (exact to rounding for |Δ| ≤ [`HeldTorque::NEAR_RAD`]).
#[inline(always)]
fn near_sin_cos(d: f64, s0: f64, c0: f64) -> (f64, f64) {
    let d2 = d * d;
    let d4 = d2 * d2;
    // sin Δ = Δ − Δ³/3! + Δ⁵/5! − Δ⁷/7! and 1 − cos Δ = Δ²/2! − Δ⁴/4! + Δ⁶/6!, the
    // polynomials in Δ² in Estrin's form (a shorter chain of dependent operations than
    // Horner's: this is on the critical path of a motor's current-loop tick).
    let sin_d = d + (d * d2) * ((-1.0 / 6.0 + d2 * (1.0 / 120.0)) + d4 * (-1.0 / 5040.0));
    let vers_d = d2 * ((0.5 + d2 * (-1.0 / 24.0)) + d4 * (1.0 / 720.0));
    (
        s0 + (c0 * sin_d - s0 * vers_d),
        c0 - (c0 * vers_d + s0 * sin_d),
    )
}

impl HeldTorque {
    /// The torque at flap angle `angle_rad`, N m, positive towards +δ.
    #[inline]
    pub fn at(&self, angle_rad: f64) -> f64 {
        let theta = angle_rad + self.offset_rad;
        if theta.abs() > std::f64::consts::FRAC_PI_2 {
            return self.direct(angle_rad);
        }
        let ((sin_psi, cos_psi), (s, c)) = self.sin_cos(angle_rad, theta);
        let cl = self.wind.map_or(0.0, |w| match w.lift {
            LiftModel::StallSine {
                cl_max,
                stall_angle_deg,
            } if stall_angle_deg == 30.0 && theta.abs() < 2.0 * 30f64.to_radians() => {
                stall30_cl(cl_max, s)
            }
            lift => lift.cl(theta),
        });
        InRange {
            constant_nm: self.constant_nm,
            gravity: self.gravity.is_some(),
            g_coef: self.g_coef,
            cos_psi,
            sin_psi,
            wind: self.wind.is_some(),
            w_coef: self.w_coef,
            cd_90: self.wind.map_or(0.0, |w| w.cd_90),
        }
        .torque(s, c, cl)
    }

    /// The direct formulas (any angle).
    pub fn direct(&self, angle_rad: f64) -> f64 {
        let g = self
            .gravity
            .map_or(0.0, |(g, e)| g.torque_nm(e, angle_rad, self.pitch_rad));
        let w = self.wind.map_or(0.0, |w| {
            w.torque_nm(self.wind_mps, angle_rad + self.offset_rad)
        });
        g + w + self.constant_nm
    }
}
