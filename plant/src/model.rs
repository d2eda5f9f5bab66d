//! The assembled aeroelastic model: the 3-DOF deck, its spanwise sections with flaps, and one
//! Roger RFA per section ([`aero_rfa::rfa::RogerRfa`]).
//!
//! # State vector
//! `[h, α, β, ḣ, α̇, β̇, lag states of section 1, section 2, …]` (m, rad, m/s, rad/s; lag
//! states are dimensionless, pole-major per section: r per pole, r ≤ 2 the rank of the
//! section's lag matrices, [`aero_rfa::rfa::LagRealization`]).
//!
//! # Equations
//! With a = (ḧ, α̈, β̈) and the flaps prescribed (position, rate, acceleration as inputs):
//!
//! (M_s − M_a) a = −C ẋ − K x + F_aero − Σ_j coupling_j · (α̈_t,j, α̈_l,j)
//!
//! * M_s, C, K: [`DeckStructure`] (Eq 9.1 + roll), the same numbers as the frequency domain.
//! * Section j sees q_j = [h_j/B, α, α_t,j, α_l,j], h_j = h + y_j β, and its local wind U_j.
//!   Its loads per unit span (lift positive down, moment nose-up) are
//!   L_j = q_d B ℓ_j, M_j = q_d B² m_j with [ℓ_j, m_j] from `LagRealization::loads`,
//!   q_d = ½ρU_j²; the generalized force is (L_j, M_j, y_j L_j) × span_j.
//! * The RFA's apparent-mass term A2 (B/U)² q̈ depends on the unknown deck accelerations: its
//!   deck columns are moved to the left-hand side (M_a, ½ρB²·span scaled, independent of U);
//!   its flap columns use the prescribed flap accelerations.
//! * Flap inertia (Eq 9.5), per section × its span (or the flap length, see
//!   [`crate::section::FlapInertiaLength`]): heave row S_x α̈_x, pitch row I'_x α̈_x, roll row
//!   y_j S_x α̈_x (the same mass-matrix coupling seen from roll). The reaction on a flap is
//!   the transposed coupling: −(S_x ḧ_j + I'_x α̈) × length
//!   ([`AeroelasticDeck::flap_reactions`]).
//! * A section in still air (U_j = 0, or below) keeps the one load that does not vanish
//!   with U: the apparent mass ½ρB²·A2 (deck columns on the left-hand side, flap columns
//!   with the prescribed flap accelerations), the limit U → 0 of the loads above (for the flat
//!   plate πρb² per unit length in heave, πρb⁴(1/8 + a²) in pitch). Its lag states are frozen.
//! * A locked DOF (decoupling system, or roll absent) keeps its initial position: its velocity
//!   derivative and acceleration are zero; its row and column are removed from the solve.
//! * Effects ([`crate::effects`], installed with [`AeroelasticDeck::with_effects`]): flap
//!   effectiveness factors η scale each flap's angle, rate and acceleration as the RFA sees
//!   them (wake shadowing, plugins); extra generalized forces (amplitude-dependent damping,
//!   plugins) add to the right-hand side; damping coupling adds to C. Without effects none of
//!   this runs.

use aero_rfa::rfa::{LagRealization, RogerRfa};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::effects::{ActiveEffects, Effect, MAX_SECTIONS};
use crate::error::{PlantError, Result, positive};
use crate::inputs::{FlapInputs, FlapPair, SectionWinds};
use crate::section::{FlapCoupling, Section, validate_sections};
use crate::structure::{DeckStructure, HEAVE, PITCH, ROLL};

/// Number of deck states (positions and velocities of h, α, β).
pub const N_DECK_STATES: usize = 6;

/// Default air density ρ, kg/m³ (`docs/conventions.md`).
pub const DEFAULT_AIR_DENSITY_KG_M3: f64 = 1.3;

fn default_air_density() -> f64 {
    DEFAULT_AIR_DENSITY_KG_M3
}

/// The decoupling system (ch. 5.1.2): lock any DOF at its initial position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DofLocks {
    /// Lock heave.
    pub heave: bool,
    /// Lock pitch.
    pub pitch: bool,
    /// Lock roll (roll is also locked when the structure has no roll DOF).
    pub roll: bool,
}

impl DofLocks {
    /// Locks as an array indexed by [`HEAVE`], [`PITCH`], [`ROLL`].
    pub fn as_array(&self) -> [bool; 3] {
        [self.heave, self.pitch, self.roll]
    }
}

/// Air and reference width of the aerodynamic model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroParams {
    /// Air density ρ, kg/m³ (default 1.3).
    #[serde(default = "default_air_density")]
    pub air_density_kg_m3: f64,
    /// Full deck width with flaps B, m (the RFA's reference length; 0.74 m).
    pub width_m: f64,
}

impl AeroParams {
    /// SmartBridge: ρ = 1.3 kg/m³, B = 0.74 m.
    pub fn smartbridge() -> Self {
        Self {
            air_density_kg_m3: DEFAULT_AIR_DENSITY_KG_M3,
            width_m: crate::section::SMARTBRIDGE_WIDTH_M,
        }
    }

    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        positive("air_density_kg_m3", self.air_density_kg_m3)?;
        positive("width_m", self.width_m)
    }
}

/// Structural matrices (h, α, β) of the deck, totals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StructuralMatrices {
    /// Mass, kg / kg m / kg m².
    pub mass: Matrix3<f64>,
    /// Damping.
    pub damping: Matrix3<f64>,
    /// Stiffness.
    pub stiffness: Matrix3<f64>,
}

/// The assembled aeroelastic model of the deck with its sections (module docs).
#[derive(Debug, Clone)]
pub struct AeroelasticDeck {
    structure: DeckStructure,
    matrices: StructuralMatrices,
    locks: [bool; 3],
    sections: Vec<Section>,
    couplings: Vec<FlapCoupling>,
    rfa: Vec<RogerRfa>,
    /// The time-domain realization of every section's RFA.
    lags: Vec<LagRealization>,
    lag_offsets: Vec<usize>,
    n_states: usize,
    aero: AeroParams,
    /// Right-hand-side effects; `None`: the baseline model.
    effects: Option<Box<ActiveEffects>>,
    /// Apparent-mass matrix M_a of every section (independent of U).
    apparent_mass: Vec<Matrix3<f64>>,
    /// Inverse of the locked (M_s − Σ_{j in the set} M_a,j) for every set of sections (bit j
    /// of the index: section j's apparent mass included; `solve` includes every section's,
    /// wind or not), up to [`MAX_CACHED_SECTIONS`] sections; `None` if singular.
    /// (A 3 × 3 product, on the hot path of every right-hand side, is several times cheaper
    /// than an LU solve.)
    lhs_inv: Vec<Option<Matrix3<f64>>>,
}

/// Decks with up to this many sections keep the inverse of their left-hand side for every set
/// of loaded sections (2^n matrices); larger decks factor it at every evaluation.
const MAX_CACHED_SECTIONS: usize = 8;

impl AeroelasticDeck {
    /// Build and validate the model: one `RogerRfa` per section, in section order.
    pub fn new(
        structure: DeckStructure,
        sections: Vec<Section>,
        rfa: Vec<RogerRfa>,
        aero: AeroParams,
        locks: DofLocks,
    ) -> Result<Self> {
        structure.validate().map_err(|e| e.within("structure"))?;
        validate_sections(&sections)?;
        aero.validate()?;
        if rfa.len() != sections.len() {
            return Err(PlantError::Inconsistent {
                field: "rfa".into(),
                reason: format!("{} RFAs for {} sections", rfa.len(), sections.len()),
            });
        }
        // Each RogerRfa checked its poles and lag count when it was built (`RogerRfa::new`).
        let lags: Vec<LagRealization> = rfa.iter().map(RogerRfa::realize).collect();
        let mut lag_offsets = Vec::with_capacity(rfa.len());
        let mut n = N_DECK_STATES;
        for r in &lags {
            lag_offsets.push(n);
            n += r.n_lag_states();
        }
        let mut locks = locks.as_array();
        if structure.roll.is_none() {
            locks[ROLL] = true;
        }
        let couplings = sections.iter().map(Section::flap_coupling).collect();
        let apparent_mass = sections
            .iter()
            .zip(&rfa)
            .map(|(sec, r)| apparent_mass(sec, r, &aero))
            .collect();
        let mut deck = Self {
            matrices: StructuralMatrices {
                mass: structure.mass_matrix(),
                damping: structure.damping_matrix(),
                stiffness: structure.stiffness_matrix(),
            },
            structure,
            locks,
            sections,
            couplings,
            rfa,
            lags,
            lag_offsets,
            n_states: n,
            aero,
            effects: None,
            apparent_mass,
            lhs_inv: Vec::new(),
        };
        if deck.sections.len() <= MAX_CACHED_SECTIONS {
            deck.lhs_inv = (0..1usize << deck.sections.len())
                .map(|mask| deck.lhs(mask).try_inverse())
                .collect();
        }
        Ok(deck)
    }

    /// The locked left-hand side M_s − Σ M_a,j over the sections in `mask` (bit j: U_j > 0),
    /// subtracted in section order.
    fn lhs(&self, mask: usize) -> Matrix3<f64> {
        let mut lhs = self.matrices.mass;
        for (j, ma) in self.apparent_mass.iter().enumerate() {
            if mask & (1 << j) != 0 {
                lhs -= ma;
            }
        }
        for (i, &locked) in self.locks.iter().enumerate() {
            if locked {
                for k in 0..3 {
                    lhs[(i, k)] = 0.0;
                    lhs[(k, i)] = 0.0;
                }
                lhs[(i, i)] = 1.0;
            }
        }
        lhs
    }

    /// Install effects: the damping coupling is added to C (c_hα in the heave row, pitch
    /// column; c_αh in the pitch row, heave column), the right-hand-side effects are kept for
    /// [`Self::rhs`]. A list with nothing for the right-hand side leaves `rhs` untouched.
    pub fn with_effects(mut self, effects: ActiveEffects) -> Result<Self> {
        let per_flap = !effects.external.is_empty() || effects.wake_shadowing.is_some();
        if per_flap && self.sections.len() > MAX_SECTIONS {
            return Err(PlantError::Inconsistent {
                field: "effects".into(),
                reason: format!(
                    "effect plugins and wake shadowing support up to {MAX_SECTIONS} sections, \
                     the deck has {}",
                    self.sections.len()
                ),
            });
        }
        if let Some(w) = &effects.wake_shadowing {
            positive("effects.wake_shadowing.reference_deg", w.reference_rad)?;
        }
        let [c_ha, c_ah] = effects.damping_coupling;
        self.matrices.damping[(HEAVE, PITCH)] += c_ha;
        self.matrices.damping[(PITCH, HEAVE)] += c_ah;
        self.effects = if effects.rhs_is_empty() {
            None
        } else {
            Some(Box::new(effects))
        };
        Ok(self)
    }

    /// The right-hand-side effects installed, if any.
    pub fn effects(&self) -> Option<&ActiveEffects> {
        self.effects.as_deref()
    }

    /// The first fault an external effect reported (the rig stops the run on it).
    #[inline]
    pub fn effect_fault(&self) -> Option<String> {
        self.effects.as_ref().and_then(|e| e.fault())
    }

    /// Length of the state vector.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of spanwise sections.
    pub fn n_sections(&self) -> usize {
        self.sections.len()
    }

    /// The sections, in model order.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }

    /// The RFAs, one per section.
    pub fn rfas(&self) -> &[RogerRfa] {
        &self.rfa
    }

    /// The structure.
    pub fn structure(&self) -> &DeckStructure {
        &self.structure
    }

    /// Air density and reference width.
    pub fn aero_params(&self) -> &AeroParams {
        &self.aero
    }

    /// Effective locks [h, α, β] (roll locked also when the structure has no roll).
    pub fn locks(&self) -> [bool; 3] {
        self.locks
    }

    /// Structural M, C, K (h, α, β), the same numbers used by `rhs`.
    pub fn structural_matrices(&self) -> StructuralMatrices {
        self.matrices
    }

    /// The 2-DOF per-unit-span structure back (Table 10.2 form) and its eccentricity.
    pub fn modal_structure(&self) -> (crate::modal::ModalStructure, Option<crate::Eccentricity>) {
        self.structure.to_modal()
    }

    /// Index range of section j's lag states in the state vector.
    pub fn lag_range(&self, j: usize) -> std::ops::Range<usize> {
        let o = self.lag_offsets[j];
        o..o + self.lags[j].n_lag_states()
    }

    /// A zero state vector (deck at rest at its equilibrium, lag states zero).
    pub fn zero_state(&self) -> Vec<f64> {
        vec![0.0; self.n_states]
    }

    /// Local heave h_j = h + y_j β of section j, m.
    pub fn local_heave(&self, x: &[f64], j: usize) -> f64 {
        x[HEAVE] + self.sections[j].y_m * x[ROLL]
    }

    /// Structural energy ½ ẋᵀ M ẋ + ½ xᵀ K x of the deck, J.
    pub fn structural_energy(&self, x: &[f64]) -> f64 {
        let q = Vector3::new(x[0], x[1], x[2]);
        let v = Vector3::new(x[3], x[4], x[5]);
        0.5 * v.dot(&(self.matrices.mass * v)) + 0.5 * q.dot(&(self.matrices.stiffness * q))
    }

    /// The mass matrix of the deck in still air, M_s − Σ_j M_a,j: the structure's with every
    /// section's apparent mass (the matrix [`Self::rhs`] solves with), kg / kg m / kg m².
    pub fn still_air_mass_matrix(&self) -> Matrix3<f64> {
        self.apparent_mass
            .iter()
            .fold(self.matrices.mass, |m, ma| m - ma)
    }

    /// Energy ½ ẋᵀ M ẋ + ½ xᵀ K x with M the still-air mass matrix (the structure's kinetic
    /// energy plus the air's the deck carries along), J: conserved in still air without
    /// damping when that matrix is symmetric (the flat plate's is).
    pub fn still_air_energy(&self, x: &[f64]) -> f64 {
        let q = Vector3::new(x[0], x[1], x[2]);
        let v = Vector3::new(x[3], x[4], x[5]);
        let m = self.still_air_mass_matrix();
        0.5 * v.dot(&(m * v)) + 0.5 * q.dot(&(self.matrices.stiffness * q))
    }

    /// Deck accelerations (ḧ, α̈, β̈) at state `x`; if `dlag` is given, the lag-state
    /// derivatives are written into it (same layout as `x[N_DECK_STATES..]`).
    #[expect(
        clippy::too_many_lines,
        reason = "the deck's right-hand side, called at every integrator stage: kept in one body"
    )]
    fn solve(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        held: Option<&[f64; 3]>,
        mut dlag: Option<&mut [f64]>,
    ) -> Vector3<f64> {
        assert!(x.len() >= self.n_states, "state vector too short");
        assert_eq!(
            flaps.sections.len(),
            self.sections.len(),
            "flap inputs per section"
        );
        assert_eq!(
            wind.speed_mps.len(),
            self.sections.len(),
            "winds per section"
        );
        let q = Vector3::new(x[0], x[1], x[2]);
        let v = Vector3::new(x[3], x[4], x[5]);
        let b = self.aero.width_m;
        let rho = self.aero.air_density_kg_m3;
        let mut f = -(self.matrices.stiffness * q) - self.matrices.damping * v;
        let mut mask = 0usize;
        let n_sec = self.sections.len();
        // Flap effectiveness l1..ln, t1..tn (exactly 1 without effects).
        let mut eta = [1.0; 2 * MAX_SECTIONS];
        if let Some(e) = &self.effects {
            let mut buf = [1.0; 2 * MAX_SECTIONS];
            for ext in &e.external {
                buf[..2 * n_sec].fill(1.0);
                ext.flap_effectiveness(x, flaps, wind, &mut buf[..2 * n_sec]);
                for (a, b) in eta.iter_mut().zip(&buf[..2 * n_sec]) {
                    *a *= b;
                }
            }
            if let Some(w) = &e.wake_shadowing {
                for (j, fl) in flaps.sections.iter().enumerate() {
                    eta[n_sec + j] *= w.trailing_effectiveness(fl.leading.angle_rad);
                }
            }
        }

        for (j, sec) in self.sections.iter().enumerate() {
            let y = sec.y_m;
            let fl = &flaps.sections[j];
            let (t, l) = (&fl.trailing, &fl.leading);
            // Flap inertia (Eq 9.5), moved to the right-hand side.
            let c = &self.couplings[j];
            let fh = c.s_t_kg_m * t.accel_rad_s2 + c.s_l_kg_m * l.accel_rad_s2;
            let fa = c.i_t_kg_m2 * t.accel_rad_s2 + c.i_l_kg_m2 * l.accel_rad_s2;
            f[HEAVE] -= fh;
            f[PITCH] -= fa;
            f[ROLL] -= y * fh;

            let u = wind.speed_mps[j];
            let range = self.lag_range(j);
            let lag = &x[range.clone()];
            if u > 0.0 {
                let real = &self.lags[j];
                let hj = x[HEAVE] + y * x[ROLL];
                let hdj = x[3 + HEAVE] + y * x[3 + ROLL];
                let psi = wind.incidence_rad.get(j).copied().unwrap_or(0.0);
                let (et, el) = if self.effects.is_some() {
                    (eta[n_sec + j], eta[j])
                } else {
                    (1.0, 1.0)
                };
                let qv = [hj / b, x[PITCH] + psi, et * t.angle_rad, el * l.angle_rad];
                let qd = [hdj / b, x[3 + PITCH], et * t.rate_rad_s, el * l.rate_rad_s];
                let qdd_flaps = [0.0, 0.0, et * t.accel_rad_s2, el * l.accel_rad_s2];
                let [cl, cm] = real.loads(u, b, &qv, &qd, &qdd_flaps, lag);
                let qdyn = 0.5 * rho * u * u;
                let lift = qdyn * b * cl * sec.span_m;
                let moment = qdyn * b * b * cm * sec.span_m;
                f[HEAVE] += lift;
                f[PITCH] += moment;
                f[ROLL] += y * lift;
                // Apparent mass of the deck columns: on the left-hand side (`Self::lhs`).
                mask |= 1 << j;
                if let Some(d) = dlag.as_deref_mut() {
                    let o = range.start - N_DECK_STATES;
                    real.lag_derivatives(u, b, &qd, lag, &mut d[o..o + range.len()]);
                }
            } else {
                // Still air: of q_d B [A0 q + A1 (B/U) q̇ + A2 (B/U)² q̈ + lags] only the
                // apparent-mass term, ½ρB³ A2 q̈ (lift), is independent of U; the others
                // vanish as U → 0 (the lag states are frozen, and their loads carry q_d). Its
                // deck columns are on the left-hand side (`Self::lhs`), its flap columns here.
                let a2 = self.rfa[j].a2();
                let (et, el) = if self.effects.is_some() {
                    (eta[n_sec + j], eta[j])
                } else {
                    (1.0, 1.0)
                };
                let (at, al) = (et * t.accel_rad_s2, el * l.accel_rad_s2);
                let kl = 0.5 * rho * b * b * b * sec.span_m;
                let lift = kl * (a2[0][2] * at + a2[0][3] * al);
                let moment = kl * b * (a2[1][2] * at + a2[1][3] * al);
                f[HEAVE] += lift;
                f[PITCH] += moment;
                f[ROLL] += y * lift;
                mask |= 1 << j;
                if let Some(d) = dlag.as_deref_mut() {
                    let o = range.start - N_DECK_STATES;
                    d[o..o + range.len()].fill(0.0);
                }
            }
        }

        if let Some(e) = &self.effects {
            self.effect_forces(e, x, flaps, wind, &mut f);
        }
        if let Some(h) = held {
            for (fi, hi) in f.iter_mut().zip(h) {
                *fi += hi;
            }
        }

        for (i, &locked) in self.locks.iter().enumerate() {
            if locked {
                f[i] = 0.0;
            }
        }
        let solved = match self.lhs_inv.get(mask) {
            Some(inv) => inv.map(|inv| inv * f),
            None => self.lhs(mask).lu().solve(&f),
        };
        solved.unwrap_or_else(|| {
            panic!(
                "singular deck mass matrix (structure + apparent mass): {}",
                self.lhs(mask)
            )
        })
    }

    /// Generalized forces of the right-hand-side effects, added to `f`.
    fn effect_forces(
        &self,
        e: &ActiveEffects,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        f: &mut Vector3<f64>,
    ) {
        if let Some(c) = e.amplitude_damping
            && !e.hold_amplitude_damping
        {
            self.quadratic_drag(c, [x[3], x[4], x[5]], f);
        }
        for ext in &e.external {
            let mut out = [0.0; 3];
            ext.generalized_forces(x, flaps, wind, &mut out);
            for (fi, o) in f.iter_mut().zip(out) {
                *fi += o;
            }
        }
    }

    /// The quadratic cross-flow drag of every section (amplitude damping, coefficients
    /// `[C_h, C_α]`) at the deck rates `v` (ḣ m/s, α̇ rad/s, β̇ rad/s), added to the
    /// generalized forces `f`.
    fn quadratic_drag(&self, [c_h, c_a]: [f64; 2], v: [f64; 3], f: &mut Vector3<f64>) {
        let (rho, b) = (self.aero.air_density_kg_m3, self.aero.width_m);
        for sec in &self.sections {
            let vj = v[HEAVE] + sec.y_m * v[ROLL];
            let fh = crate::effects::heave_drag_n(rho, c_h, b, sec.span_m, vj);
            f[HEAVE] += fh;
            f[ROLL] += sec.y_m * fh;
            f[PITCH] += crate::effects::pitch_drag_nm(rho, c_a, b, sec.span_m, v[PITCH]);
        }
    }

    /// The deck with its amplitude damping held over each actuator step
    /// ([`ActiveEffects::hold_amplitude_damping`]): [`Self::rhs`] leaves the quadratic drag
    /// out, and the caller adds [`Self::held_drag_forces`] at the step's rates through
    /// [`Self::rhs_with_held`]. Unchanged without amplitude damping.
    pub fn holding_amplitude_damping(mut self) -> Self {
        if let Some(e) = self.effects.as_mut()
            && e.amplitude_damping.is_some()
        {
            e.hold_amplitude_damping = true;
        }
        self
    }

    /// The held quadratic drag at the deck rates `v` (ḣ m/s, α̇ rad/s, β̇ rad/s): heave N,
    /// pitch N m, roll N m, when the deck holds its amplitude damping
    /// ([`Self::holding_amplitude_damping`]); `None` otherwise.
    pub fn held_drag_forces(&self, v: [f64; 3]) -> Option<[f64; 3]> {
        let e = self.effects.as_deref()?;
        let c = e.amplitude_damping.filter(|_| e.hold_amplitude_damping)?;
        let mut f = Vector3::zeros();
        self.quadratic_drag(c, v, &mut f);
        Some([f[0], f[1], f[2]])
    }

    /// Whether [`Self::rhs`] is affine in the state for held flaps and winds, with a state
    /// matrix that depends on the winds' speeds only: true unless amplitude damping (quadratic
    /// in the rates; unless held, [`Self::holding_amplitude_damping`]) or an effect plugin
    /// (opaque) is on. What the exact integrator needs.
    pub fn is_affine_in_state(&self) -> bool {
        self.effects.as_ref().is_none_or(|e| {
            (e.amplitude_damping.is_none() || e.hold_amplitude_damping) && e.external.is_empty()
        })
    }

    /// Time derivative of the state: `dx = f(x, flaps, wind)`; no allocation.
    ///
    /// `x` and `dx` have length [`Self::n_states`]; `flaps` and `wind` one entry per section.
    pub fn rhs(&self, x: &[f64], flaps: &FlapInputs, wind: &SectionWinds, dx: &mut [f64]) {
        self.rhs_held(x, flaps, wind, None, dx);
    }

    /// [`Self::rhs`] with the generalized forces `held` (heave N, pitch N m, roll N m) added:
    /// the held quadratic drag ([`Self::held_drag_forces`]) of a deck holding its amplitude
    /// damping.
    pub fn rhs_with_held(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        held: &[f64; 3],
        dx: &mut [f64],
    ) {
        self.rhs_held(x, flaps, wind, Some(held), dx);
    }

    fn rhs_held(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        held: Option<&[f64; 3]>,
        dx: &mut [f64],
    ) {
        assert!(dx.len() >= self.n_states, "derivative vector too short");
        let (deck, lags) = dx.split_at_mut(N_DECK_STATES);
        let acc = self.solve(
            x,
            flaps,
            wind,
            held,
            Some(&mut lags[..self.n_states - N_DECK_STATES]),
        );
        for i in 0..3 {
            if self.locks[i] {
                deck[i] = 0.0;
                deck[3 + i] = 0.0;
            } else {
                deck[i] = x[3 + i];
                deck[3 + i] = acc[i];
            }
        }
    }

    /// Deck accelerations (ḧ, α̈, β̈) at state `x`, m/s², rad/s², rad/s² (zero if locked); a
    /// held amplitude damping acts with its drag at `x`.
    pub fn accelerations(&self, x: &[f64], flaps: &FlapInputs, wind: &SectionWinds) -> [f64; 3] {
        let held = self.held_drag_forces([x[3], x[4], x[5]]);
        let a = self.solve(x, flaps, wind, held.as_ref(), None);
        [a[0], a[1], a[2]]
    }

    /// Hinge moment the deck's motion exerts on every flap, N m, positive in the flap's
    /// positive sense: −(S_x ḧ_j + I'_x α̈) × length, with ḧ_j = ḧ + y_j β̈ (the transpose of
    /// the Eq 9.5 coupling). Zero for sections without flap inertia. `out`: one per section.
    pub fn flap_reactions(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        out: &mut [FlapPair<f64>],
    ) {
        let a = self.accelerations(x, flaps, wind);
        self.flap_reactions_from_accelerations(&a, out);
    }

    /// Whether any section has flap inertia (else every [`Self::flap_reactions`] is zero and
    /// need not be solved for).
    pub fn has_flap_inertia(&self) -> bool {
        self.couplings.iter().any(|c| {
            c.s_t_kg_m != 0.0 || c.s_l_kg_m != 0.0 || c.i_t_kg_m2 != 0.0 || c.i_l_kg_m2 != 0.0
        })
    }

    /// [`Self::flap_reactions`] for known deck accelerations (ḧ, α̈, β̈).
    pub fn flap_reactions_from_accelerations(&self, acc: &[f64; 3], out: &mut [FlapPair<f64>]) {
        assert_eq!(
            out.len(),
            self.sections.len(),
            "one reaction pair per section"
        );
        for ((o, sec), c) in out.iter_mut().zip(&self.sections).zip(&self.couplings) {
            let hdd = acc[HEAVE] + sec.y_m * acc[ROLL];
            o.trailing = -(c.s_t_kg_m * hdd + c.i_t_kg_m2 * acc[PITCH]);
            o.leading = -(c.s_l_kg_m * hdd + c.i_l_kg_m2 * acc[PITCH]);
        }
    }
}

/// Apparent mass of the deck columns of one section: force = M_a · (ḧ, α̈, β̈), with
/// q_d B (B/U)² / B = ½ρB² per unit span for ḧ_j, ½ρB³ for α̈ (lift row), one more B for the
/// moment row; independent of U.
fn apparent_mass(sec: &Section, rfa: &RogerRfa, aero: &AeroParams) -> Matrix3<f64> {
    let (b, rho, y) = (aero.width_m, aero.air_density_kg_m3, sec.y_m);
    let kl = 0.5 * rho * b * b * sec.span_m;
    let a2 = rfa.a2();
    let l_h = kl * a2[0][0];
    let l_a = kl * b * a2[0][1];
    let m_h = kl * b * a2[1][0];
    let m_a = kl * b * b * a2[1][1];
    Matrix3::new(
        l_h,
        l_a,
        y * l_h,
        m_h,
        m_a,
        y * m_h,
        y * l_h,
        y * l_a,
        y * y * l_h,
    )
}

/// The sections of a deck as a scenario gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SectionsConfig {
    /// The SmartBridge's four sections ([`crate::section::smartbridge_sections`]).
    SmartBridge {
        /// Flap inertia coupling of every flap (Table 10.4: `FlapInertia::TABLE_10_4`);
        /// `None`: ignored.
        flap_inertia: Option<crate::FlapInertia>,
    },
    /// Any list of sections.
    Custom(Vec<Section>),
}

impl SectionsConfig {
    /// The sections.
    pub fn sections(&self) -> Vec<Section> {
        match self {
            Self::SmartBridge { flap_inertia } => {
                crate::section::smartbridge_sections(*flap_inertia)
            }
            Self::Custom(s) => s.clone(),
        }
    }
}

/// A whole deck as a scenario describes it (the aerodynamics, one RFA per section, come
/// from `aero-rfa` and are passed to [`DeckConfig::build`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeckConfig {
    /// The structure.
    pub structure: crate::structure::StructureConfig,
    /// The sections and their flaps.
    pub sections: SectionsConfig,
    /// Locked DOFs (decoupling system); default none.
    #[serde(default)]
    pub locks: DofLocks,
    /// Air density and reference width; default SmartBridge (ρ = 1.3 kg/m³, B = 0.74 m).
    #[serde(default = "AeroParams::smartbridge")]
    pub aero: AeroParams,
}

impl DeckConfig {
    /// Check every value; the error names the field (`structure.rig.total_mass_kg`, …).
    pub fn validate(&self) -> Result<()> {
        self.structure
            .validate()
            .map_err(|e| e.within("structure"))?;
        validate_sections(&self.sections.sections())?;
        self.aero.validate().map_err(|e| e.within("aero"))
    }

    /// The model, with `rfa[j]` the aerodynamics of section j.
    pub fn build(&self, rfa: Vec<RogerRfa>) -> Result<AeroelasticDeck> {
        self.validate()?;
        let structure = self
            .structure
            .to_structure()
            .map_err(|e| e.within("structure"))?;
        AeroelasticDeck::new(
            structure,
            self.sections.sections(),
            rfa,
            self.aero,
            self.locks,
        )
    }

    /// The model with the structural and right-hand-side effects of `effects` applied
    /// ([`crate::effects`]); `external`: the loaded `Plugin` effects, in list order. An empty
    /// list gives exactly [`Self::build`].
    pub fn build_with_effects(
        &self,
        rfa: Vec<RogerRfa>,
        effects: &[Effect],
        external: Vec<std::sync::Arc<dyn crate::effects::ExternalEffect>>,
    ) -> Result<AeroelasticDeck> {
        if effects.is_empty() && external.is_empty() {
            return self.build(rfa);
        }
        self.validate()?;
        crate::effects::validate_all(effects)?;
        let mut structure = self
            .structure
            .to_structure()
            .map_err(|e| e.within("structure"))?;
        crate::effects::apply_to_structure(effects, &mut structure);
        let mut sections = self.sections.sections();
        crate::effects::apply_to_sections(effects, &mut sections);
        AeroelasticDeck::new(structure, sections, rfa, self.aero, self.locks)
            .map_err(|e| e.within("effects"))?
            .with_effects(ActiveEffects::from_effects(effects, external))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flat-plate SmartBridge deck (Table 10.2, no eccentricity, flaps fixed) and the
    /// total heave mass, pitch inertia and roll inertia of its structure.
    fn flat_plate_deck() -> AeroelasticDeck {
        let (rfa, _) = aero_rfa::AeroConfig::smartbridge_flat_plate()
            .rfa()
            .unwrap();
        let structure = crate::IdentifiedStructure::table_10_2()
            .to_structure()
            .unwrap();
        let sections = crate::smartbridge_sections(None);
        let n = sections.len();
        AeroelasticDeck::new(
            structure,
            sections,
            vec![rfa; n],
            AeroParams::smartbridge(),
            DofLocks::default(),
        )
        .unwrap()
    }

    /// In still air the deck keeps the flat plate's apparent mass: a static heave or pitch
    /// offset accelerates as −K q / (M + M_a) with M_a = πρb² per unit length in heave and
    /// πρb⁴/8 in pitch about mid-chord (Theodorsen's non-circulatory terms, a = 0), and the
    /// accelerations at U = 0 and at U = 0.001 m/s agree (no jump at U = 0).
    #[test]
    fn still_air_keeps_the_apparent_mass() {
        let deck = flat_plate_deck();
        let m = deck.structural_matrices();
        let (rho, b) = (
            DEFAULT_AIR_DENSITY_KG_M3,
            0.5 * crate::section::SMARTBRIDGE_WIDTH_M,
        );
        let span = crate::structure::SMARTBRIDGE_SPAN_M;
        let ma_h = std::f64::consts::PI * rho * b * b * span;
        let ma_a = std::f64::consts::PI * rho * b.powi(4) / 8.0 * span;
        let flaps = FlapInputs::zeros(4);
        let acc_at = |u: f64, i: usize| {
            let mut x = deck.zero_state();
            x[i] = 1e-3;
            deck.accelerations(&x, &flaps, &SectionWinds::uniform(4, u))[i]
        };
        let want_h = -m.stiffness[(0, 0)] * 1e-3 / (m.mass[(0, 0)] + ma_h);
        let want_a = -m.stiffness[(1, 1)] * 1e-3 / (m.mass[(1, 1)] + ma_a);
        for (i, want) in [(0, want_h), (1, want_a)] {
            let (a0, a1) = (acc_at(0.0, i), acc_at(1e-3, i));
            assert!((a0 / want - 1.0).abs() < 1e-9, "dof {i}: {a0} vs {want}");
            assert!(
                (a1 / a0 - 1.0).abs() < 1e-6,
                "dof {i}: {a1} at 1 mm/s vs {a0}"
            );
        }
        // Without air the frequency would be 10.94 rad/s; with it, 10.77 rad/s.
        let w = (-want_h / 1e-3).sqrt();
        assert!((w - 10.773).abs() < 1e-3, "{w}");
    }

    /// A flap accelerating in still air loads the deck through the apparent mass of its
    /// column, ½ρB³ A2[L][flap] per unit span, and as at U → 0+.
    #[test]
    fn still_air_flap_acceleration_loads_the_deck() {
        let deck = flat_plate_deck();
        let x = deck.zero_state();
        let mut flaps = FlapInputs::zeros(4);
        for p in &mut flaps.sections {
            p.trailing.accel_rad_s2 = 100.0;
        }
        let a0 = deck.accelerations(&x, &flaps, &SectionWinds::uniform(4, 0.0));
        let a1 = deck.accelerations(&x, &flaps, &SectionWinds::uniform(4, 1e-4));
        assert!(a0[0].abs() > 1e-4 && a0[1].abs() > 1e-4, "{a0:?}");
        for i in 0..2 {
            assert!(
                (a1[i] / a0[i] - 1.0).abs() < 1e-4,
                "dof {i}: {a1:?} vs {a0:?}"
            );
        }
    }

    /// The hand-written equalities keep `f64`'s `==` (−0 equals 0, NaN equals nothing) and
    /// tell every value and a differing length apart.
    #[test]
    fn input_equality_is_the_derived_one() {
        let mut a = FlapInputs::zeros(4);
        let b = FlapInputs::zeros(4);
        assert_eq!(a, b);
        a.sections[3].trailing.accel_rad_s2 = -0.0;
        assert_eq!(a, b);
        for j in 0..4 {
            for k in 0..6 {
                let mut c = FlapInputs::zeros(4);
                let p = &mut c.sections[j];
                let m = if k < 3 {
                    &mut p.leading
                } else {
                    &mut p.trailing
                };
                *[&mut m.angle_rad, &mut m.rate_rad_s, &mut m.accel_rad_s2][k % 3] = 1e-300;
                assert_ne!(c, b, "section {j}, value {k}");
            }
        }
        a.sections[0].leading.angle_rad = f64::NAN;
        assert_ne!(a, a.clone());
        assert_ne!(FlapInputs::zeros(3), b);

        let w = SectionWinds::uniform(4, 10.0);
        assert_eq!(w, SectionWinds::uniform(4, 10.0));
        assert_ne!(w, SectionWinds::uniform(3, 10.0));
        let mut v = SectionWinds::uniform(4, 10.0);
        v.speed_mps[2] = 10.000000001;
        assert_ne!(v, w);
        let mut v = SectionWinds::uniform(4, 10.0);
        v.incidence_rad = vec![0.0, 0.0, 0.0, 1e-9];
        assert_ne!(v, w);
    }
}
