//! Eigenvalue flutter analysis of the time-domain model.
//!
//! The state matrix is the numerical Jacobian (central differences) of the very `rhs` the
//! simulator integrates ([`plant::AeroelasticDeck::rhs`]), so the time-domain physics has one
//! source of truth. The model is linear in its states and flap inputs, so the differences are
//! exact to rounding. The deck model takes flap position, rate and acceleration as inputs; the
//! analysis closes that loop with
//!
//! * a flap actuator per controlled flap: a second-order lag
//!   α̈_x = ω_a² (α_cmd − α_x) − 2 ζ_a ω_a α̇_x ([`ActuatorLag`]; [`ActuatorLag::ideal`] is a
//!   high-bandwidth limit), so the flap acceleration is a function of the state;
//! * the amplitude-gain / phase-shift law of Eq 10.1 / 13.1 per edge,
//!   α_cmd(t) = A · x(t − τ) with x the deck pitch, heave or local heave (Eq 13.2), the
//!   phase φ = ω τ coming from a constant delay τ (Eq 10.2), realized as a Padé approximant of
//!   stated order ([`pade_delay`]).
//!
//! Flaps without a law are held at zero. States whose derivative is identically zero (locked
//! DOFs, lag states of sections without wind) are frozen: they are removed before the
//! eigenvalue problem (their eigenvalues are exactly zero and carry no dynamics).
//!
//! [`EigenAnalysis::vg`] sweeps the wind speed, tracks the structural modes (frequency and
//! damping ratio against speed, the V–g table) and finds the lowest instability by
//! bisection, naming it [`InstabilityKind::Flutter`] (an oscillatory pair crossing into the
//! right half plane) or [`InstabilityKind::Divergence`] (a real root through zero).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use plant::{AeroelasticDeck, FlapInputs, FlapMotion, FlapPair, SectionWinds};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use smartbridge::{DelayedLaw, LawInput};

/// Errors of the eigenvalue analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EigenError {
    /// A configuration value is not usable.
    #[error("invalid {field}: {reason}")]
    Invalid {
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
}

fn invalid(field: &str, reason: impl Into<String>) -> EigenError {
    EigenError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Index of heave in the deck's state vector (positions; velocities + 3).
pub const HEAVE: usize = 0;
/// Index of pitch in the deck's state vector.
pub const PITCH: usize = 1;
/// Index of roll in the deck's state vector.
pub const ROLL: usize = 2;

/// What the analysis needs from a time-domain model: the state-vector layout
/// `[h, α, β, ḣ, α̇, β̇, …]` and its right-hand side with prescribed flap motion.
pub trait TimeDomainModel {
    /// Length of the state vector.
    fn n_states(&self) -> usize;
    /// Number of spanwise sections (one flap pair each).
    fn n_sections(&self) -> usize;
    /// Spanwise position y_j of section j, m (for the local-heave input h + y_j β).
    fn section_y_m(&self, j: usize) -> f64;
    /// Reference width B for the reduced frequency K = Bω/U, m.
    fn width_m(&self) -> f64;
    /// `dx = f(x, flaps, wind)`.
    fn rhs(&self, x: &[f64], flaps: &FlapInputs, wind: &SectionWinds, dx: &mut [f64]);
}

impl TimeDomainModel for AeroelasticDeck {
    fn n_states(&self) -> usize {
        AeroelasticDeck::n_states(self)
    }
    fn n_sections(&self) -> usize {
        AeroelasticDeck::n_sections(self)
    }
    fn section_y_m(&self, j: usize) -> f64 {
        self.sections()[j].y_m
    }
    fn width_m(&self) -> f64 {
        self.aero_params().width_m
    }
    fn rhs(&self, x: &[f64], flaps: &FlapInputs, wind: &SectionWinds, dx: &mut [f64]) {
        AeroelasticDeck::rhs(self, x, flaps, wind, dx)
    }
}

/// Second-order flap actuator: α̈ = ω_a² (α_cmd − α) − 2 ζ_a ω_a α̇ (unit static gain).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorLag {
    /// Natural circular frequency ω_a, rad/s.
    pub omega_rad_s: f64,
    /// Damping ratio ζ_a, –.
    pub zeta: f64,
}

impl ActuatorLag {
    /// The "ideal" actuator as a high-bandwidth limit: ω_a = 5000 rad/s, ζ_a = 1/√2
    /// (phase lag 2ζ_a ω/ω_a ≈ 0.2° at the deck's ≈ 12 rad/s).
    pub fn ideal() -> Self {
        Self {
            omega_rad_s: 5000.0,
            zeta: std::f64::consts::FRAC_1_SQRT_2,
        }
    }
}

impl Default for ActuatorLag {
    fn default() -> Self {
        Self::ideal()
    }
}

/// Control law of the flaps: one optional law per edge, applied to every section.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapLaw {
    /// Leading (upwind) flaps.
    #[serde(default)]
    pub leading: Option<DelayedLaw>,
    /// Trailing (downwind) flaps.
    #[serde(default)]
    pub trailing: Option<DelayedLaw>,
    /// Per-section factor on both gains (e.g. the seed's A6000: [1, 0, 0, 0]); `None`: all 1.
    #[serde(default)]
    pub section_factors: Option<Vec<f64>>,
}

impl FlapLaw {
    /// The time-domain law of a frequency-domain [`crate::control::ControlLaw`] whose phases
    /// are delays (a fixed phase at all frequencies has no finite-dimensional realization and
    /// is refused).
    pub fn from_control(law: &crate::control::ControlLaw) -> Result<Self, EigenError> {
        use crate::control::Phase;
        let edge = |l: Option<crate::control::FlapLaw>,
                    name: &str|
         -> Result<Option<DelayedLaw>, EigenError> {
            let Some(l) = l else { return Ok(None) };
            let delay_s = match l.phase {
                Phase::DelayS(t) => t,
                Phase::PhaseDeg(0.0) => 0.0,
                Phase::PhaseDeg(_) => {
                    return Err(invalid(
                        name,
                        "a fixed phase (PhaseDeg) is not realizable in time; use DelayS",
                    ));
                }
            };
            Ok(Some(DelayedLaw {
                input: law.input,
                gain: l.gain,
                delay_s,
            }))
        };
        Ok(Self {
            leading: edge(law.leading, "leading")?,
            trailing: edge(law.trailing, "trailing")?,
            section_factors: None,
        })
    }
}

fn default_pade_order() -> usize {
    6
}

/// Configuration of the eigenvalue analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EigenConfig {
    /// Flap control law; `None`: all flaps fixed at zero.
    #[serde(default)]
    pub law: Option<FlapLaw>,
    /// Actuator of every controlled flap (default: [`ActuatorLag::ideal`]).
    #[serde(default)]
    pub actuator: ActuatorLag,
    /// Order n of the (n, n) Padé approximant of each delay (1..=10; default 6).
    #[serde(default = "default_pade_order")]
    pub pade_order: usize,
    /// Wind of section j = factor_j × U (spanwise non-uniform wind); `None`: uniform.
    #[serde(default)]
    pub wind_factors: Option<Vec<f64>>,
}

impl Default for EigenConfig {
    fn default() -> Self {
        Self {
            law: None,
            actuator: ActuatorLag::ideal(),
            pade_order: default_pade_order(),
            wind_factors: None,
        }
    }
}

/// A linear state-space system (A, B, C, D) with scalar input and output.
#[derive(Debug, Clone, PartialEq)]
pub struct Siso {
    /// State matrix A.
    pub a: DMatrix<f64>,
    /// Input vector B.
    pub b: DVector<f64>,
    /// Output vector C.
    pub c: DVector<f64>,
    /// Feed-through D.
    pub d: f64,
}

impl Siso {
    /// Transfer function C (sI − A)⁻¹ B + D at complex s.
    pub fn response(&self, s: Complex64) -> Complex64 {
        let n = self.a.nrows();
        if n == 0 {
            return Complex64::new(self.d, 0.0);
        }
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.a[(i, j)], 0.0);
            if i == j { v + s } else { v }
        });
        let b = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(self.b[i], 0.0));
        let x = m
            .lu()
            .solve(&b)
            .unwrap_or_else(|| DVector::from_element(n, Complex64::new(f64::NAN, 0.0)));
        let y: Complex64 = (0..n).map(|i| self.c[i] * x[i]).sum();
        y + self.d
    }

    fn series(first: &Siso, second: &Siso) -> Siso {
        let (n1, n2) = (first.a.nrows(), second.a.nrows());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&first.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&second.a);
        a.view_mut((n1, 0), (n2, n1))
            .copy_from(&(&second.b * first.c.transpose()));
        let mut b = DVector::zeros(n1 + n2);
        b.rows_mut(0, n1).copy_from(&first.b);
        b.rows_mut(n1, n2).copy_from(&(&second.b * first.d));
        let mut c = DVector::zeros(n1 + n2);
        c.rows_mut(0, n1).copy_from(&(&first.c * second.d));
        c.rows_mut(n1, n2).copy_from(&second.c);
        Siso {
            a,
            b,
            c,
            d: first.d * second.d,
        }
    }
}

/// Coefficients c_k of the (n, n) Padé approximant of e^{−x}: P(−x)/P(x) with
/// P(x) = Σ c_k x^k, c_k = (2n−k)! n! / ((2n)! k! (n−k)!).
pub fn pade_coefficients(order: usize) -> Vec<f64> {
    let n = order;
    let mut c = vec![1.0];
    for k in 0..n {
        let next = c[k] * (n - k) as f64 / (((2 * n - k) * (k + 1)) as f64);
        c.push(next);
    }
    c
}

/// State-space realization of the (n, n) Padé approximant of the delay e^{−sτ}.
///
/// Built as a cascade of first- and second-order all-pass sections from the roots of the
/// Padé denominator (block-triangular, so the realization's poles are those roots without
/// the ill-conditioning of a companion form). τ = 0 or n = 0 gives the identity (no states).
pub fn pade_delay(delay_s: f64, order: usize) -> Siso {
    let identity = Siso {
        a: DMatrix::zeros(0, 0),
        b: DVector::zeros(0),
        c: DVector::zeros(0),
        d: 1.0,
    };
    if delay_s <= 0.0 || order == 0 {
        return identity;
    }
    let c = pade_coefficients(order);
    let n = order;
    // Roots of P(x) (unit delay): companion matrix of the monic polynomial.
    let mut comp = DMatrix::zeros(n, n);
    for i in 0..n - 1 {
        comp[(i + 1, i)] = 1.0;
    }
    for k in 0..n {
        comp[(k, n - 1)] = -c[k] / c[n];
    }
    let mut roots: Vec<Complex64> = comp.complex_eigenvalues().iter().copied().collect();
    roots.sort_by(|a, b| a.im.total_cmp(&b.im));
    let mut sys = identity;
    for r in roots {
        // Poles s = r/τ with Re r < 0: σ = −Re, ω = Im.
        let (sigma, w) = (-r.re / delay_s, r.im / delay_s);
        if w.abs() < 1e-9 * sigma.abs().max(1.0) {
            // (σ − s)/(σ + s) = −1 + 2σ/(s + σ)
            let sec = Siso {
                a: DMatrix::from_element(1, 1, -sigma),
                b: DVector::from_element(1, 1.0),
                c: DVector::from_element(1, 2.0 * sigma),
                d: -1.0,
            };
            sys = Siso::series(&sys, &sec);
        } else if w > 0.0 {
            // (s² − 2σ s + ρ²)/(s² + 2σ s + ρ²) = 1 − 4σ s/(s² + 2σ s + ρ²)
            let rho2 = sigma * sigma + w * w;
            let sec = Siso {
                a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -rho2, -2.0 * sigma]),
                b: DVector::from_column_slice(&[0.0, 1.0]),
                c: DVector::from_column_slice(&[0.0, -4.0 * sigma]),
                d: 1.0,
            };
            sys = Siso::series(&sys, &sec);
        }
        // w < 0: the conjugate of a pair already handled.
    }
    sys
}

/// Which kind of instability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum InstabilityKind {
    /// An oscillatory pair crossing into the right half plane.
    Flutter,
    /// A real root crossing zero (static divergence).
    Divergence,
}

/// The lowest instability found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Critical {
    /// Flutter or divergence.
    pub kind: InstabilityKind,
    /// Critical wind speed, m/s (bisected to the sweep's tolerance).
    pub speed_mps: f64,
    /// |Im λ| of the crossing root, rad/s (0 for divergence).
    pub frequency_rad_s: f64,
    /// K = Bω/U at the crossing, –.
    pub reduced_frequency: f64,
    /// Name of the tracked structural mode the root belongs to, if it is one.
    pub mode: Option<String>,
    /// True if the system is already unstable at the lowest speed of the sweep (the critical
    /// speed is then only an upper bound).
    pub unstable_at_start: bool,
}

/// One mode at one speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModePoint {
    /// |λ|, rad/s.
    pub omega_rad_s: f64,
    /// Im λ (damped frequency, ≥ 0), rad/s.
    pub damped_rad_s: f64,
    /// Damping ratio −Re λ / |λ|, –.
    pub damping_ratio: f64,
    /// Re λ, 1/s.
    pub real_s: f64,
}

impl ModePoint {
    fn from(l: Complex64) -> Self {
        let w = l.norm();
        Self {
            omega_rad_s: w,
            damped_rad_s: l.im.abs(),
            damping_ratio: if w > 0.0 { -l.re / w } else { 0.0 },
            real_s: l.re,
        }
    }
}

/// One row of the V–g table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VgRow {
    /// Mean wind speed, m/s.
    pub speed_mps: f64,
    /// One entry per tracked mode (order of [`VgResult::modes`]).
    pub modes: Vec<ModePoint>,
    /// Largest real part of all eigenvalues (structural or not), 1/s.
    pub max_real_s: f64,
}

/// Result of a speed sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VgResult {
    /// Names of the tracked structural modes ("heave", "pitch", "roll", by the dominant
    /// deck DOF of the still-air eigenvector).
    pub modes: Vec<String>,
    /// One row per swept speed, ascending.
    pub rows: Vec<VgRow>,
    /// Lowest instability in the swept range, if any.
    pub critical: Option<Critical>,
}

/// The speed sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// Lowest speed, m/s (≥ 0).
    pub u_min_mps: f64,
    /// Highest speed, m/s.
    pub u_max_mps: f64,
    /// Number of V–g rows (evenly spaced, ≥ 2).
    pub n_points: usize,
    /// Largest speed step of the mode tracking and instability scan, m/s (the rows are
    /// subdivided to it; an instability that appears and vanishes within one step is missed).
    pub track_step_mps: f64,
    /// Bisection tolerance on the critical speed, m/s.
    pub speed_tol_mps: f64,
}

impl Sweep {
    /// `n_points` rows from `u_min` to `u_max`, tracking step 0.1 m/s, tolerance 1e-5 m/s.
    pub fn new(u_min_mps: f64, u_max_mps: f64, n_points: usize) -> Self {
        Self {
            u_min_mps,
            u_max_mps,
            n_points,
            track_step_mps: 0.1,
            speed_tol_mps: 1e-5,
        }
    }

    /// Checks the sweep: 0 ≤ u_min < u_max finite, at least two rows, positive tracking step
    /// and tolerance.
    pub fn validate(&self) -> Result<(), EigenError> {
        if !(self.u_min_mps >= 0.0 && self.u_max_mps > self.u_min_mps && self.u_max_mps.is_finite())
        {
            return Err(invalid("sweep", "need 0 <= u_min_mps < u_max_mps"));
        }
        if self.n_points < 2 {
            return Err(invalid("sweep.n_points", "need >= 2"));
        }
        if !(self.track_step_mps > 0.0 && self.speed_tol_mps > 0.0) {
            return Err(invalid(
                "sweep",
                "track_step_mps and speed_tol_mps must be > 0",
            ));
        }
        Ok(())
    }
}

/// The critical point where the eigenvalue `lam` crosses into instability at `uc` (m/s):
/// divergence for a real root, else flutter at |Im λ|, with the tracked mode (`tracked`,
/// named `names`) it belongs to (the nearest, within 20 % of its frequency); `b` is the deck
/// width (m) of the reduced frequency.
fn crossing(
    uc: f64,
    lam: Complex64,
    tracked: &[Complex64],
    names: &[String],
    b: f64,
    at_start: bool,
) -> Critical {
    let kind = if lam.im.abs() < REAL_ROOT_TOL_RAD_S {
        InstabilityKind::Divergence
    } else {
        InstabilityKind::Flutter
    };
    let freq = if kind == InstabilityKind::Flutter {
        lam.im.abs()
    } else {
        0.0
    };
    let lam_up = Complex64::new(lam.re, lam.im.abs());
    let mode = tracked
        .iter()
        .enumerate()
        .map(|(i, t)| (i, (t - lam_up).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|(i, d)| *d <= 0.2 * tracked[*i].norm().max(1.0))
        .map(|(i, _)| names[i].clone());
    Critical {
        kind,
        speed_mps: uc,
        frequency_rad_s: freq,
        reduced_frequency: if uc > 0.0 {
            b * freq / uc
        } else {
            f64::INFINITY
        },
        mode,
        unstable_at_start: at_start,
    }
}

/// A real part above this (1/s) counts as unstable; well above the rounding level of the
/// eigenvalues (≈ 1e-16 ‖A‖ ≈ 1e-8 with the ideal actuator).
pub const UNSTABLE_TOL_S: f64 = 1e-7;
/// An eigenvalue with |Im λ| below this (rad/s) is a real root.
pub const REAL_ROOT_TOL_RAD_S: f64 = 1e-6;

struct Flap {
    section: usize,
    leading: bool,
    law: DelayedLaw,
    gain: f64,
    delay: Siso,
}

/// The eigenvalue analysis of a model with a control law.
pub struct EigenAnalysis<'a, M: TimeDomainModel> {
    model: &'a M,
    cfg: EigenConfig,
    flaps: Vec<Flap>,
}

impl<'a, M: TimeDomainModel> EigenAnalysis<'a, M> {
    /// Check the configuration against the model and prepare the law's delays.
    pub fn new(model: &'a M, cfg: EigenConfig) -> Result<Self, EigenError> {
        let ns = model.n_sections();
        if !(cfg.actuator.omega_rad_s.is_finite() && cfg.actuator.omega_rad_s > 0.0) {
            return Err(invalid("actuator.omega_rad_s", "must be > 0"));
        }
        if !(cfg.actuator.zeta.is_finite() && cfg.actuator.zeta > 0.0) {
            return Err(invalid("actuator.zeta", "must be > 0"));
        }
        if cfg.pade_order > 10 {
            return Err(invalid("pade_order", format!("{} > 10", cfg.pade_order)));
        }
        if let Some(w) = &cfg.wind_factors {
            if w.len() != ns {
                return Err(invalid(
                    "wind_factors",
                    format!("{} factors for {ns} sections", w.len()),
                ));
            }
            if w.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
                return Err(invalid("wind_factors", "factors must be finite and >= 0"));
            }
        }
        let mut flaps = Vec::new();
        if let Some(law) = &cfg.law {
            let factors = match &law.section_factors {
                Some(f) if f.len() != ns => {
                    return Err(invalid(
                        "law.section_factors",
                        format!("{} factors for {ns} sections", f.len()),
                    ));
                }
                Some(f) => f.clone(),
                None => vec![1.0; ns],
            };
            for (name, edge, leading) in [
                ("law.leading", law.leading, true),
                ("law.trailing", law.trailing, false),
            ] {
                let Some(e) = edge else { continue };
                if !e.gain.is_finite() {
                    return Err(invalid(&format!("{name}.gain"), "must be finite"));
                }
                if !(e.delay_s.is_finite() && e.delay_s >= 0.0) {
                    return Err(invalid(&format!("{name}.delay_s"), "must be >= 0"));
                }
                for (j, f) in factors.iter().enumerate() {
                    if *f != 0.0 {
                        flaps.push(Flap {
                            section: j,
                            leading,
                            law: e,
                            gain: e.gain * f,
                            delay: pade_delay(e.delay_s, cfg.pade_order),
                        });
                    }
                }
            }
        }
        Ok(Self { model, cfg, flaps })
    }

    fn winds(&self, u: f64) -> SectionWinds {
        let ns = self.model.n_sections();
        match &self.cfg.wind_factors {
            Some(f) => SectionWinds::from_speeds(f.iter().map(|f| f * u).collect()),
            None => SectionWinds::uniform(ns, u),
        }
    }

    /// Input row S_f of a flap's law over the plant states.
    fn input_row(&self, flap: &Flap, np: usize) -> DVector<f64> {
        let mut s = DVector::zeros(np);
        match flap.law.input {
            LawInput::Pitch => s[PITCH] = 1.0,
            LawInput::Heave => s[HEAVE] = 1.0,
            LawInput::LocalHeave => {
                s[HEAVE] = 1.0;
                s[ROLL] = self.model.section_y_m(flap.section);
            }
        }
        s
    }

    /// Central-difference Jacobian of the plant's rhs at U: d(dx)/dx and, per flap of `flaps`,
    /// d(dx)/d(angle, rate, acceleration).
    fn plant_jacobians(&self, u: f64) -> (DMatrix<f64>, Vec<[DVector<f64>; 3]>) {
        let np = self.model.n_states();
        let ns = self.model.n_sections();
        let wind = self.winds(u);
        let zero_flaps = FlapInputs::zeros(ns);
        let mut x = vec![0.0; np];
        let (mut fp, mut fm) = (vec![0.0; np], vec![0.0; np]);
        let h = 1e-3;
        let mut a = DMatrix::zeros(np, np);
        for i in 0..np {
            x[i] = h;
            self.model.rhs(&x, &zero_flaps, &wind, &mut fp);
            x[i] = -h;
            self.model.rhs(&x, &zero_flaps, &wind, &mut fm);
            x[i] = 0.0;
            for r in 0..np {
                a[(r, i)] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        let mut b = Vec::with_capacity(self.flaps.len());
        for flap in &self.flaps {
            let mut cols: [DVector<f64>; 3] =
                [DVector::zeros(np), DVector::zeros(np), DVector::zeros(np)];
            for (k, col) in cols.iter_mut().enumerate() {
                let run = |v: f64, out: &mut [f64]| {
                    let mut fl = FlapInputs::zeros(ns);
                    let m = FlapMotion {
                        angle_rad: if k == 0 { v } else { 0.0 },
                        rate_rad_s: if k == 1 { v } else { 0.0 },
                        accel_rad_s2: if k == 2 { v } else { 0.0 },
                    };
                    let p: &mut FlapPair<FlapMotion> = &mut fl.sections[flap.section];
                    if flap.leading {
                        p.leading = m
                    } else {
                        p.trailing = m
                    }
                    self.model.rhs(&x, &fl, &wind, out);
                };
                run(h, &mut fp);
                run(-h, &mut fm);
                for r in 0..np {
                    col[r] = (fp[r] - fm[r]) / (2.0 * h);
                }
            }
            b.push(cols);
        }
        (a, b)
    }

    /// Number of states of the closed loop before frozen states are removed: the plant's,
    /// plus per controlled flap 2 actuator states and the Padé states of its delay.
    pub fn n_closed_loop_states(&self) -> usize {
        self.model.n_states()
            + self
                .flaps
                .iter()
                .map(|f| 2 + f.delay.a.nrows())
                .sum::<usize>()
    }

    /// The closed-loop state matrix at wind speed `u` (m/s), with all states: plant states
    /// first, then per controlled flap [α_x, α̇_x, Padé states].
    pub fn state_matrix(&self, u: f64) -> DMatrix<f64> {
        let np = self.model.n_states();
        let n = self.n_closed_loop_states();
        let (ap, bp) = self.plant_jacobians(u);
        let (wa, za) = (self.cfg.actuator.omega_rad_s, self.cfg.actuator.zeta);
        let w2 = wa * wa;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (np, np)).copy_from(&ap);
        let mut o = np;
        for (flap, [b_ang, b_rate, b_acc]) in self.flaps.iter().zip(&bp) {
            let nz = flap.delay.a.nrows();
            let (ia, ir, iz) = (o, o + 1, o + 2);
            let s = self.input_row(flap, np);
            let g = flap.gain;
            // Flap acceleration as a row over the closed-loop states.
            let mut acc = DVector::zeros(n);
            for c in 0..np {
                acc[c] = w2 * g * flap.delay.d * s[c];
            }
            acc[ia] = -w2;
            acc[ir] = -2.0 * za * wa;
            for k in 0..nz {
                acc[iz + k] = w2 * g * flap.delay.c[k];
            }
            // Plant rows: angle, rate and acceleration inputs.
            for r in 0..np {
                a[(r, ia)] += b_ang[r];
                a[(r, ir)] += b_rate[r];
                if b_acc[r] != 0.0 {
                    for c in 0..n {
                        a[(r, c)] += b_acc[r] * acc[c];
                    }
                }
            }
            // Actuator rows.
            a[(ia, ir)] = 1.0;
            for c in 0..n {
                a[(ir, c)] += acc[c];
            }
            // Padé rows: ż = A_z z + B_z S x.
            for k in 0..nz {
                for m in 0..nz {
                    a[(iz + k, iz + m)] = flap.delay.a[(k, m)];
                }
                for c in 0..np {
                    a[(iz + k, c)] += flap.delay.b[k] * s[c];
                }
            }
            o += 2 + nz;
        }
        a
    }

    /// Eigenvalues at wind speed `u`, frozen states removed (module docs).
    pub fn eigenvalues(&self, u: f64) -> Vec<Complex64> {
        let a = self.state_matrix(u);
        let keep: Vec<usize> = (0..a.nrows())
            .filter(|&r| a.row(r).iter().any(|v| *v != 0.0))
            .collect();
        let m = DMatrix::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
        eigenvalues_of(m)
    }

    /// The deck's structural modes in still air with the flaps fixed: eigenvalues (Im ≥ 0),
    /// sorted by |λ|, named by the dominant DOF of the eigenvector (displacement amplitude).
    pub fn structural_modes(&self) -> Vec<(String, Complex64)> {
        let np = self.model.n_states();
        let ns = self.model.n_sections();
        let wind = SectionWinds::uniform(ns, 0.0);
        let zero_flaps = FlapInputs::zeros(ns);
        let h = 1e-3;
        let (mut fp, mut fm) = (vec![0.0; np], vec![0.0; np]);
        let mut x = vec![0.0; np];
        // The deck block (6 states) in still air.
        let mut a = DMatrix::zeros(6, 6);
        for i in 0..6 {
            x[i] = h;
            self.model.rhs(&x, &zero_flaps, &wind, &mut fp);
            x[i] = -h;
            self.model.rhs(&x, &zero_flaps, &wind, &mut fm);
            x[i] = 0.0;
            for r in 0..6 {
                a[(r, i)] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        let keep: Vec<usize> = (0..6)
            .filter(|&r| a.row(r).iter().any(|v| *v != 0.0))
            .collect();
        let m = DMatrix::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
        let mut modes: Vec<(String, Complex64)> = Vec::new();
        let names = ["heave", "pitch", "roll"];
        let eig = eigenvalues_of(m.clone());
        let mut counts = [0usize; 3];
        let mut found: Vec<(usize, Complex64)> = Vec::new();
        for l in eig.into_iter().filter(|l| l.im >= 0.0) {
            // Eigenvector: right singular vector of the smallest singular value of (A − λI).
            let k = m.nrows();
            let shifted = DMatrix::<Complex64>::from_fn(k, k, |i, j| {
                let v = Complex64::new(m[(i, j)], 0.0);
                if i == j { v - l } else { v }
            });
            let svd = shifted.svd(false, true);
            let v_t = svd.v_t.expect("v_t requested");
            let imin = (0..k)
                .min_by(|&p, &q| svd.singular_values[p].total_cmp(&svd.singular_values[q]))
                .unwrap_or(0);
            let mut best = (0usize, -1.0);
            for (pos, &state) in keep.iter().enumerate() {
                if state < 3 {
                    let amp = v_t[(imin, pos)].norm();
                    // Compare displacements: h in m; α and β times a typical arm
                    // (B/2 for pitch, 0.5 m of span for roll).
                    let scale = match state {
                        HEAVE => 1.0,
                        PITCH => 0.5 * self.model.width_m(),
                        _ => 0.5,
                    };
                    if amp * scale > best.1 {
                        best = (state, amp * scale);
                    }
                }
            }
            found.push((best.0, l));
        }
        found.sort_by(|a, b| a.1.norm().total_cmp(&b.1.norm()));
        for (dof, _) in &found {
            counts[*dof] += 1;
        }
        let mut seen = [0usize; 3];
        for (dof, l) in found {
            seen[dof] += 1;
            let name = if counts[dof] > 1 {
                format!("{} {}", names[dof], seen[dof])
            } else {
                names[dof].to_string()
            };
            modes.push((name, l));
        }
        modes
    }

    /// Whether the system is unstable at `u`, and its eigenvalue of largest real part.
    fn worst(&self, u: f64) -> (f64, Complex64) {
        let e = self.eigenvalues(u);
        let w = e
            .iter()
            .copied()
            .max_by(|a, b| a.re.total_cmp(&b.re))
            .unwrap_or(Complex64::new(f64::NEG_INFINITY, 0.0));
        (w.re, w)
    }

    /// V–g sweep with mode tracking and the lowest instability (module docs).
    pub fn vg(&self, sweep: &Sweep) -> Result<VgResult, EigenError>
    where
        M: Sync,
    {
        sweep.validate()?;
        let modes = self.structural_modes();
        let names: Vec<String> = modes.iter().map(|m| m.0.clone()).collect();
        let mut tracked: Vec<Complex64> = modes.iter().map(|m| m.1).collect();
        let b = self.model.width_m();

        let mut rows = Vec::new();
        let mut critical: Option<Critical> = None;
        let mut prev_stable = true;
        let du_row = (sweep.u_max_mps - sweep.u_min_mps) / (sweep.n_points - 1) as f64;
        let u_row_at = |irow: usize| sweep.u_min_mps + du_row * irow as f64;
        let nsub = |irow: usize| {
            if irow == 0 {
                1
            } else {
                ((du_row / sweep.track_step_mps).ceil() as usize).max(1)
            }
        };
        // The tracking speeds: sub-step `isub` of row `irow` lies between the rows.
        let speed = |irow: usize, isub: usize| {
            if irow == 0 {
                u_row_at(0)
            } else {
                let (a, b) = (u_row_at(irow - 1), u_row_at(irow));
                a + (b - a) * isub as f64 / nsub(irow) as f64
            }
        };
        // Their eigenvalues do not depend on one another: solved in parallel (in order, so
        // the result does not depend on the thread count), then tracked in sequence.
        let speeds: Vec<(usize, usize)> = (0..sweep.n_points)
            .flat_map(|irow| (1..=nsub(irow)).map(move |isub| (irow, isub)))
            .collect();
        let mut solved = speeds
            .par_iter()
            .map(|&(irow, isub)| self.eigenvalues(speed(irow, isub)))
            .collect::<Vec<_>>()
            .into_iter();
        for irow in 0..sweep.n_points {
            let u_row = u_row_at(irow);
            let nsub = nsub(irow);
            let mut eig = Vec::new();
            for isub in 1..=nsub {
                let u = speed(irow, isub);
                let u_from = if irow == 0 { u } else { speed(irow, isub - 1) };
                eig = solved.next().expect("one solve per tracking speed");
                track(&mut tracked, &eig);
                let max_re = eig.iter().fold(f64::NEG_INFINITY, |m, l| m.max(l.re));
                let unstable = max_re > UNSTABLE_TOL_S;
                if critical.is_none() && unstable {
                    let at_start = irow == 0;
                    let (uc, lam) = if at_start || !prev_stable {
                        (u, self.worst(u).1)
                    } else {
                        self.bisect(u_from, u, sweep.speed_tol_mps)
                    };
                    critical = Some(crossing(uc, lam, &tracked, &names, b, at_start));
                }
                prev_stable = !unstable;
            }
            rows.push(VgRow {
                speed_mps: u_row,
                modes: tracked.iter().map(|l| ModePoint::from(*l)).collect(),
                max_real_s: eig.iter().fold(f64::NEG_INFINITY, |m, l| m.max(l.re)),
            });
        }
        Ok(VgResult {
            modes: names,
            rows,
            critical,
        })
    }

    /// Bisection of the stability boundary between a stable `lo` and an unstable `hi`.
    /// Returns the speed and the eigenvalue of largest real part at the unstable end.
    fn bisect(&self, mut lo: f64, mut hi: f64, tol: f64) -> (f64, Complex64) {
        let mut lam = self.worst(hi).1;
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            let (re, l) = self.worst(mid);
            if re > UNSTABLE_TOL_S {
                hi = mid;
                lam = l;
            } else {
                lo = mid;
            }
        }
        (0.5 * (lo + hi), lam)
    }

    /// The lowest instability in the sweep (shorthand for `vg(sweep)?.critical`).
    pub fn critical_speed(&self, sweep: &Sweep) -> Result<Option<Critical>, EigenError>
    where
        M: Sync,
    {
        Ok(self.vg(sweep)?.critical)
    }
}

/// Eigenvalues of a real square matrix, robustly.
///
/// 1. Deflation: a state whose row (or column) has no off-diagonal entry is decoupled from
///    the rest (the matrix is block triangular after a permutation): its diagonal entry is an
///    eigenvalue and the state is removed; repeated until none is left. (E.g. the lag states
///    of fixed flaps, ẋ = −(U/B)γ x.)
/// 2. Real Schur form (nalgebra) of what remains after Parlett–Reinsch balancing, with an
///    iteration limit: nalgebra's unlimited `complex_eigenvalues` can stall on the many
///    repeated roots of identical sections. On failure the same unbalanced, the transposed matrix,
///    an orthogonal similarity, and finally a looser deflation tolerance (1e-13) are tried;
///    if all fail the eigenvalues are NaN.
pub fn eigenvalues_of(m: DMatrix<f64>) -> Vec<Complex64> {
    let mut out = Vec::new();
    let mut idx: Vec<usize> = (0..m.nrows()).collect();
    loop {
        let decoupled = (0..idx.len()).find(|&p| {
            let i = idx[p];
            let row_free = idx.iter().all(|&j| j == i || m[(i, j)] == 0.0);
            let col_free = idx.iter().all(|&j| j == i || m[(j, i)] == 0.0);
            row_free || col_free
        });
        match decoupled {
            Some(p) => {
                let i = idx.remove(p);
                out.push(Complex64::new(m[(i, i)], 0.0));
            }
            None => break,
        }
    }
    let n = idx.len();
    if n == 0 {
        return out;
    }
    let unbalanced = DMatrix::from_fn(n, n, |i, j| m[(idx[i], idx[j])]);
    // Balanced first (a similarity by powers of two: exact, the same eigenvalues): the closed
    // loop with the ideal actuator (ω_a² = 2.5e7) and heave gains in rad/m spans entries
    // from 1e-3 to 1e11, and the unbalanced Schur form of such a matrix is accurate only to
    // ε‖A‖ ≈ 1e-4 absolute — enough to turn well-damped actuator/Padé roots into spurious
    // unstable ones (Re λ = +188 1/s at U = 0 on the Table 14.3 heave law).
    let mut r = unbalanced.clone();
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut r);
    let eps = f64::EPSILON;
    let limit = 30 * n.max(10);
    let schur = nalgebra::linalg::Schur::try_new(r.clone(), eps, limit)
        .or_else(|| nalgebra::linalg::Schur::try_new(unbalanced.clone(), eps, limit))
        .or_else(|| nalgebra::linalg::Schur::try_new(r.transpose(), eps, limit))
        .or_else(|| {
            // A fixed Householder reflection H = I − 2 v vᵀ/vᵀv (orthogonal, H = H⁻¹).
            let v = DVector::from_fn(n, |i, _| 1.0 + 0.37 * i as f64);
            let h = DMatrix::identity(n, n) - (&v * v.transpose()) * (2.0 / v.norm_squared());
            nalgebra::linalg::Schur::try_new(&h * &r * &h, eps, 10 * limit)
        })
        .or_else(|| nalgebra::linalg::Schur::try_new(r.clone(), 1e-13, 10 * limit));
    match schur {
        Some(s) => out.extend(s.complex_eigenvalues().iter().copied()),
        None => out.extend(std::iter::repeat_n(Complex64::new(f64::NAN, f64::NAN), n)),
    }
    out
}

/// Move each tracked eigenvalue to its nearest new eigenvalue (upper half plane and real
/// axis), greedily by distance, each new eigenvalue used once.
fn track(tracked: &mut [Complex64], eig: &[Complex64]) {
    let cand: Vec<Complex64> = eig
        .iter()
        .copied()
        .filter(|l| l.im >= -REAL_ROOT_TOL_RAD_S)
        .collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, t) in tracked.iter().enumerate() {
        for (j, c) in cand.iter().enumerate() {
            pairs.push(((t - c).norm(), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut used_t = vec![false; tracked.len()];
    let mut used_c = vec![false; cand.len()];
    for (_, i, j) in pairs {
        if !used_t[i] && !used_c[j] {
            used_t[i] = true;
            used_c[j] = true;
            tracked[i] = Complex64::new(cand[j].re, cand[j].im.abs());
        }
    }
}
