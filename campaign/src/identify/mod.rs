//! `flutterlab identify`: structural and aerodynamic model parameters from step responses,
//! the seed's chapter-10 method (Eq 10.3–10.18, Tables 10.1–10.6). Guide: `docs/identify.md`.
//!
//! Per run, the 2-DOF state matrix A = [[0, I], [−K̄, −C̄]] of the free decay after the
//! release is fitted ([`fit`]: equation-error start, output-error refinement). Then
//!
//! * **no-wind runs** → K̄_mech, C̄_mech (mean, σ, SNR over repeats: Table 10.1). With the
//!   spring stiffness per unit span K_s = diag(k_h, k_α) **assumed known** (Eq 5.1: n k and
//!   n k a²; for a scenario, the stiffness of its structure), the mass matrix follows exactly
//!   as M = K_s K̄_mech⁻¹ (K̄ = M⁻¹K_s with M = [[m, m r_e], [m r_e, I]], Eq 9.1), hence m, I,
//!   r_e, ω_h = √(k_h/m), ω_α = √(k_α/I) and, from C_s = M C̄_mech, ζ_h, ζ_α (Table 10.2). For a
//!   small r_e this is the seed's Eq 10.8/10.9 reading (ω_h² = K̄₁₁, ω_α² = K̄₂₂, …: its factor
//!   1/(1 − m r_e²/I) is 1.0001);
//! * **wind runs** (default): the modes s_j, φ_j from a modal fit with two real exponentials
//!   for the aerodynamic lag decays ([`fit::fit_modal`]; the 4-state fit's modes are biased
//!   near flutter), the forces along each mode G_j = M (s_j² + s_j C̄_mech + K̄_mech) φ_j, and
//!   both modes solved together for the h and α columns ([`coupled_derivatives`]);
//!   docs/identify.md has the measurements. The seed's route ([`IdentifyConfig::seed_method`]):
//! * **wind runs (seed)** → K_ae = M (K̄_mech − K̄), C_ae = M (C̄_mech − C̄) (forces per unit span; the
//!   seed's Eq 10.15 divides by diag(m, I), the same when r_e = 0), and Eq 10.15 gives
//!   H1*..H4*, A1*..A4* at the run's reduced frequency K = Bω/U. The identified aero matrices
//!   reproduce the true transfer matrix along each mode shape at that mode's frequency; the h
//!   column (H1*, H4*, A1*, A4*) is set by the heave-like (lower) mode and the α column (H2*,
//!   H3*, A2*, A3*) by the pitch-like (higher) mode, so each column uses its mode's ω;
//! * **controlled runs** (leading only, trailing only) → the modified H2*′, H3*′, A2*′, A3*′
//!   (Eq 10.16, with the controlled no-wind K̄_mech, C̄_mech: the seed's choice "a"), the actual
//!   flap law (gain A and phase φ, fitted from the measured flap angle against α and α̇ at the
//!   pitch-like mode's ω: flap = A e^{−iφ} α) and the flap derivatives by inverting Eq 9.20
//!   (Eq 10.17, 10.18) against the uncontrolled derivatives' fit at the same U_red. Note: the
//!   seed's printed Eq 10.17/10.18 carry a factor A on the sine term that the inversion of its
//!   own Eq 9.20 does not have; the exact inverse is used: H5* = (cos φ ΔH2 + sin φ ΔH3)/A,
//!   H6* = (cos φ ΔH3 − sin φ ΔH2)/A (the same for A5*, A6*; 7, 8 for the leading flap);
//! * **weighted polynomial fits** (weights 1/σ, Table 10.6 orders, lowered when too few points)
//!   of every derivative against U_red = 2π/K ([`aero_rfa::tabulated::fit_polynomial`]);
//! * a **scenario** using the identified structure and derivatives
//!   ([`identified_scenario`]), which `flutterlab flutter` and `run` accept.

pub mod fit;

use std::collections::BTreeMap;
use std::f64::consts::PI;

use crate::{Context, Result, bail, io_error};
use aero_rfa::config::DerivativesConfig;
use aero_rfa::flat_plate::FlatPlate;
use aero_rfa::tabulated::{
    DerivativeName, DerivativeSource, Extrapolation, IdentifiedPoint, PolynomialSpec,
    TABLE_10_6_ORDERS, TabulatedConfig, UredPolynomial, Weighting, fit_polynomial,
};
use nalgebra::{Complex, Matrix2};
use plant::modal::{Eccentricity, ModalStructure};
use plant::sensors::LaserArray;
use plant::structure::{IdentifiedStructure, RollModel, StructureConfig};
use recorder::Frame;
use scenarios::schema::Scenario;
use serde::Serialize;

pub use fit::{FitOptions, ModalFit, StateMatrixFit, fit_modal, fit_state_matrix};

/// Which flaps follow the deck pitch in a run (the seed's cases I–IV).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum ControlCase {
    /// Case I: flaps fixed.
    None,
    /// Case II: leading-edge flaps controlled.
    Leading,
    /// Case III: trailing-edge flaps controlled.
    Trailing,
    /// Case IV: all flaps controlled.
    Both,
}

impl ControlCase {
    /// The seed's identification window after the release: 6 s for cases I and III, 3 s for
    /// II and IV (ch. 10.2.1: the leading-edge control damps the deck too fast for longer).
    pub fn window_s(self) -> f64 {
        match self {
            Self::None | Self::Trailing => 6.0,
            Self::Leading | Self::Both => 3.0,
        }
    }
}

/// One run's processed series from the release on (the measurement or a simulation).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSeries {
    /// Run name.
    pub id: String,
    /// Control case.
    pub case: ControlCase,
    /// Mean wind speed of the run, m/s.
    pub wind_mps: f64,
    /// Repeat number.
    pub repeat: u32,
    /// Sample period, s.
    pub dt_s: f64,
    /// Heave from the lasers (Eq 5.2), m.
    pub h_m: Vec<f64>,
    /// Pitch from the lasers (Eq 5.2), rad.
    pub alpha_rad: Vec<f64>,
    /// Mean of the four leading flap encoders, rad (empty: not recorded).
    pub flap_leading_rad: Vec<f64>,
    /// Mean of the four trailing flap encoders, rad (empty: not recorded).
    pub flap_trailing_rad: Vec<f64>,
}

impl RunSeries {
    /// A run from recorded or simulated frames: h, α from the laser readings by Eq 5.2,
    /// the flaps from the encoders, the wind as the pitot reports it.
    pub fn from_frames(
        id: &str,
        case: ControlCase,
        repeat: u32,
        frames: &[Frame],
        step_ns: u64,
        lasers: &LaserArray,
    ) -> Result<Self> {
        if frames.len() < 2 {
            bail!("{id}: fewer than two frames");
        }
        let dt_s = recorder::step_time_s(frames[1].step - frames[0].step, step_ns);
        let mut h = Vec::with_capacity(frames.len());
        let mut a = Vec::with_capacity(frames.len());
        let mut fl = Vec::with_capacity(frames.len());
        let mut ft = Vec::with_capacity(frames.len());
        for f in frames {
            let q = lasers.derive(&f.lasers_mm.map(|v| v * 1e-3));
            h.push(q[0]);
            a.push(q[1]);
            fl.push(
                f.flaps[..4]
                    .iter()
                    .map(|s| s.measured_angle_rad)
                    .sum::<f64>()
                    / 4.0,
            );
            ft.push(
                f.flaps[4..]
                    .iter()
                    .map(|s| s.measured_angle_rad)
                    .sum::<f64>()
                    / 4.0,
            );
        }
        let wind_mps = frames.iter().map(|f| f.wind.pitot_mps).sum::<f64>() / frames.len() as f64;
        Ok(Self {
            id: id.to_string(),
            case,
            wind_mps,
            repeat,
            dt_s,
            h_m: h,
            alpha_rad: a,
            flap_leading_rad: fl,
            flap_trailing_rad: ft,
        })
    }

    /// Index of the release: the last sample before the pitch first leaves its held value by
    /// more than `threshold_rad` (0 for a run that starts at the release).
    pub fn release_index(&self, threshold_rad: f64) -> usize {
        let a0 = self.alpha_rad.first().copied().unwrap_or(0.0);
        self.alpha_rad
            .iter()
            .position(|a| (a - a0).abs() > threshold_rad)
            .map_or(0, |i| i.saturating_sub(1))
    }
}

/// Settings of an identification.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyConfig {
    /// Air density ρ, kg/m³.
    pub air_density_kg_m3: f64,
    /// Deck width B (with flaps), m.
    pub width_m: f64,
    /// Known heave spring stiffness per unit span k_h, N/m per m (Eq 5.1a / span).
    pub heave_stiffness_n_per_m_per_m: f64,
    /// Known pitch spring stiffness per unit span k_α, N m/rad per m (Eq 5.1b / span).
    pub pitch_stiffness_n_m_per_rad_per_m: f64,
    /// Runs below this wind speed are no-wind runs, m/s.
    pub still_air_mps: f64,
    /// Polynomial orders, H1*..H8*, A1*..A8* (Table 10.6).
    pub orders: [usize; 16],
    /// The written polynomials stay valid this fraction of the data's U_red range beyond it
    /// (then held), –.
    pub u_red_margin: f64,
    /// Release detection: pitch departure from the held value, rad.
    pub release_threshold_rad: f64,
    /// Passes of the mode-coupling correction of the derivatives (0: the seed's plain
    /// Eq 10.15, each column at its mode's K).
    pub mode_correction_passes: usize,
    /// In the correction passes, also account for each mode's decay: the identified forces
    /// equal the transfer matrix at the mode's complex eigenvalue s, not at iω
    /// ([`corrected_derivatives`]).
    pub decay_correction: bool,
    /// Solve both modes of a run together for the two columns ([`coupled_derivatives`])
    /// instead of Eq 10.15 and its correction; `mode_correction_passes` then counts the
    /// passes that shift the modes' frequencies by the previous pass's fits.
    pub coupled_inversion: bool,
    /// Starts of the decay rates (1/s) of the real exponentials of the per-run modal fit
    /// ([`fit::fit_modal`]), whose modes then replace the 4-state fit's in the wind runs;
    /// empty: the 4-state fit's modes (the seed's).
    pub lag_rate_starts_per_s: Vec<f64>,
    /// The window starts this long after the release, s (0: the seed's choice).
    pub window_delay_s: f64,
    /// The per-run fit.
    pub fit: FitOptions,
    /// The air a deck carries along in still air, per unit span: the heave/pitch block of the
    /// model's apparent mass (kg/m, kg, kg m: [[m_a,hh, m_a,hα], [m_a,αh, m_a,αα]]). The
    /// still-air runs measure structure plus this air; it is subtracted from their mass matrix
    /// to give the structure, and its force −M_a q̈ is added back to the identified
    /// aerodynamic forces so that the derivatives hold the non-circulatory term the model's
    /// do (flat plate: ΔH4* = π/2). Zero: the seed's reading (still-air mass taken as the
    /// structure's, derivatives relative to still air).
    pub apparent_mass: Matrix2<f64>,
}

impl IdentifyConfig {
    /// The seed's own method on top of [`Self::from_scenario`]: the 4-state fit's modes and
    /// the plain Eq 10.15 (biased near flutter, docs/identify.md).
    pub fn seed_method(self) -> Self {
        Self {
            mode_correction_passes: 0,
            decay_correction: false,
            coupled_inversion: false,
            lag_rate_starts_per_s: Vec::new(),
            ..self
        }
    }

    /// The settings for a deck described by a scenario: its ρ and B, and its spring
    /// stiffness (the one structural value assumed known) per unit of the reference span.
    pub fn from_scenario(s: &Scenario) -> Result<Self> {
        let st = s.deck.structure.to_structure().context("deck.structure")?;
        let span = st.reference_span_m;
        Ok(Self {
            air_density_kg_m3: s.deck.aero.air_density_kg_m3,
            width_m: s.deck.aero.width_m,
            heave_stiffness_n_per_m_per_m: st.heave_stiffness_n_per_m / span,
            pitch_stiffness_n_m_per_rad_per_m: st.pitch_stiffness_n_m_per_rad / span,
            still_air_mps: 0.5,
            orders: TABLE_10_6_ORDERS,
            // Flutter lies beyond the last sub-flutter run in U_red (campaigns/identify:
            // data to U_red 6.4, flutter at 7.8): 25 % held the fits short of it.
            u_red_margin: 0.5,
            release_threshold_rad: 3e-4,
            mode_correction_passes: 3,
            decay_correction: false,
            coupled_inversion: true,
            lag_rate_starts_per_s: vec![1.0, 5.0],
            window_delay_s: 0.0,
            fit: FitOptions::default(),
            apparent_mass: apparent_mass_per_span(s, span)?,
        })
    }

    /// The known spring stiffness per unit span, diag(k_h, k_α).
    fn spring_stiffness(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.heave_stiffness_n_per_m_per_m,
            0.0,
            0.0,
            self.pitch_stiffness_n_m_per_rad_per_m,
        )
    }
}

/// The heave/pitch block of the scenario's apparent mass per unit of `span_m`: the deck's
/// still-air mass matrix less its structural one (the matrices the time domain solves with,
/// `plant::AeroelasticDeck::still_air_mass_matrix`).
fn apparent_mass_per_span(s: &Scenario, span_m: f64) -> Result<Matrix2<f64>> {
    let (deck, _) = rig::build::deck(s)?;
    let added = deck.still_air_mass_matrix() - deck.structural_matrices().mass;
    Ok(added.fixed_view::<2, 2>(0, 0) / span_m)
}

/// Mean, standard deviation (sample, n − 1) and count of repeated estimates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean of the estimates, in their unit.
    pub mean: f64,
    /// Sample standard deviation (n − 1), in their unit; 0 for one estimate.
    pub std: f64,
    /// Number of estimates.
    pub n: usize,
}

impl Stat {
    /// The statistics of `v` (σ = 0 for one value).
    pub fn of(v: &[f64]) -> Self {
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n.max(1) as f64;
        let std = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Self { mean, std, n }
    }

    /// The seed's SNR = μ/σ (∞ for σ = 0).
    pub fn snr(&self) -> f64 {
        self.mean / self.std
    }
}

/// Per-unit-span structural parameters (Table 10.2) of one control case's no-wind runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModalEstimate {
    /// m, kg/m.
    pub mass_kg_per_m: Stat,
    /// I, kg m²/m.
    pub inertia_kg_m2_per_m: Stat,
    /// ω_h, rad/s.
    pub omega_h_rad_s: Stat,
    /// ω_α, rad/s.
    pub omega_a_rad_s: Stat,
    /// ζ_h, –.
    pub zeta_h: Stat,
    /// ζ_α, –.
    pub zeta_a: Stat,
    /// r_e, m (centre of mass downwind of the centre of rotation).
    pub r_e_m: Stat,
}

/// The structural estimate of one control case (Tables 10.1–10.3).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructureEstimate {
    /// The control case of the no-wind runs.
    pub case: ControlCase,
    /// K̄_mech entries (row-major h-h, h-α, α-h, α-α), 1/s².
    pub kbar_mech: [Stat; 4],
    /// C̄_mech entries, 1/s.
    pub cbar_mech: [Stat; 4],
    /// The structural parameters.
    pub modal: ModalEstimate,
}

/// The flap law a controlled run actually had: flap = A e^{−iφ} α at the pitch-like mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlapLaw {
    /// Gain A, rad/rad.
    pub gain: f64,
    /// Phase lag φ, rad.
    pub phase_rad: f64,
}

/// One run's estimates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunEstimate {
    /// The campaign run's id.
    pub id: String,
    /// Its control case.
    pub case: ControlCase,
    /// Its mean wind speed, m/s.
    pub wind_mps: f64,
    /// Its repeat index at this case and wind.
    pub repeat: u32,
    /// The state-matrix fit.
    pub fit: StateMatrixFit,
    /// The modal fit with real exponentials (wind runs, when configured).
    pub modal: Option<ModalFit>,
    /// K of the heave-like and the pitch-like mode (wind runs), –.
    pub k: Option<[f64; 2]>,
    /// H1*, H2*, H3*, H4*, A1*, A2*, A3*, A4* (modified for controlled runs).
    pub derivatives: Option<[f64; 8]>,
    /// The actual flap law (controlled runs).
    pub flap_law: Option<FlapLaw>,
    /// Flap derivatives (H5*, H6*, A5*, A6* or H7*, H8*, A7*, A8*).
    pub flap_derivatives: Option<[f64; 4]>,
}

/// The deck derivatives at one wind speed of one case over its repeats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DerivativePoint {
    /// The control case.
    pub case: ControlCase,
    /// The wind speed, m/s.
    pub wind_mps: f64,
    /// U_red = 2π/K of the heave-like and the pitch-like mode.
    pub u_red: [Stat; 2],
    /// H1*..H4*, A1*..A4* (modified H2*′, H3*′, A2*′, A3*′ for controlled cases).
    pub values: [Stat; 8],
}

/// The flap derivatives at one wind speed of a single-edge case over its repeats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlapPoint {
    /// The control case (leading or trailing flap).
    pub case: ControlCase,
    /// The wind speed, m/s.
    pub wind_mps: f64,
    /// U_red of the pitch-like mode.
    pub u_red: Stat,
    /// The actual gain A, rad/rad.
    pub gain: Stat,
    /// The actual phase lag φ, deg.
    pub phase_deg: Stat,
    /// Which derivatives.
    pub names: [DerivativeName; 4],
    /// Their values (dimensionless), in the order of `names`.
    pub values: [Stat; 4],
}

/// A derivative's weighted polynomial fit in U_red.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedDerivative {
    /// Which derivative.
    pub name: DerivativeName,
    /// The polynomial's order.
    pub order: usize,
    /// The identified points it was fitted to.
    pub points: Vec<IdentifiedPoint>,
    /// Coefficients in ascending powers of U_red, on the data's range.
    pub polynomial: UredPolynomial,
    /// Weighted RMS residual.
    pub weighted_rms_residual: f64,
}

/// Everything `identify` estimates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    /// Each run's estimates.
    pub runs: Vec<RunEstimate>,
    /// The structure of each control case (its no-wind runs).
    pub structures: Vec<StructureEstimate>,
    /// The deck derivatives per case and wind speed.
    pub derivatives: Vec<DerivativePoint>,
    /// The flap derivatives per single-edge case and wind speed.
    pub flap_derivatives: Vec<FlapPoint>,
    /// The polynomial fits of the derivatives in U_red.
    pub fits: Vec<FittedDerivative>,
    /// What was assumed or could not be done.
    pub notes: Vec<String>,
}

/// The deck derivative names in the order of [`RunEstimate::derivatives`].
pub const DECK_NAMES: [DerivativeName; 8] = [
    DerivativeName::H1,
    DerivativeName::H2,
    DerivativeName::H3,
    DerivativeName::H4,
    DerivativeName::A1,
    DerivativeName::A2,
    DerivativeName::A3,
    DerivativeName::A4,
];

/// Whether deck derivative `i` of [`DECK_NAMES`] is in the h column (heave-like mode's K).
fn heave_column(i: usize) -> bool {
    matches!(i, 0 | 3 | 4 | 7)
}

/// A run's identification window: h and α with the bias removed, their seed-filtered rates
/// and accelerations, from sample `i0`, `n` samples.
struct Window {
    q: [Vec<f64>; 2],
    qd: [Vec<f64>; 2],
    qdd: [Vec<f64>; 2],
    i0: usize,
    n: usize,
}

fn window(run: &RunSeries, cfg: &IdentifyConfig) -> Result<Window> {
    let n_all = run.h_m.len();
    if run.alpha_rad.len() != n_all {
        bail!("{}: h and α have different lengths", run.id);
    }
    let i0 = run.release_index(cfg.release_threshold_rad)
        + (cfg.window_delay_s / run.dt_s).round() as usize;
    if i0 >= n_all {
        bail!(
            "{}: the record ends before the identification window",
            run.id
        );
    }
    let n = ((run.case.window_s() / run.dt_s).round() as usize).min(n_all - i0);
    if n < 50 {
        bail!(
            "{}: only {n} samples after the release (window {} s)",
            run.id,
            run.case.window_s()
        );
    }
    let mut q = [Vec::new(), Vec::new()];
    let mut qd = [Vec::new(), Vec::new()];
    let mut qdd = [Vec::new(), Vec::new()];
    for (c, x) in [&run.h_m, &run.alpha_rad].into_iter().enumerate() {
        // Bias removed over the window (the seed removes it from the positions).
        let w = &x[i0..i0 + n];
        let bias = w.iter().sum::<f64>() / n as f64;
        let xb: Vec<f64> = x.iter().map(|v| v - bias).collect();
        let v = analysis::filter::seed_rates(&xb, run.dt_s)?;
        let a = analysis::filter::seed_rates(&v, run.dt_s)?;
        q[c] = xb[i0..i0 + n].to_vec();
        qd[c] = v[i0..i0 + n].to_vec();
        qdd[c] = a[i0..i0 + n].to_vec();
    }
    Ok(Window { q, qd, qdd, i0, n })
}

fn mat_entries(m: &Matrix2<f64>) -> [f64; 4] {
    [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]
}

fn stats4(v: &[[f64; 4]]) -> [Stat; 4] {
    std::array::from_fn(|k| Stat::of(&v.iter().map(|e| e[k]).collect::<Vec<_>>()))
}

fn mean_matrix(v: &[[f64; 4]]) -> Matrix2<f64> {
    let s = stats4(v);
    Matrix2::new(s[0].mean, s[1].mean, s[2].mean, s[3].mean)
}

/// Structural parameters from one K̄_mech, C̄_mech with the known spring stiffness.
fn modal_of(kbar: &Matrix2<f64>, cbar: &Matrix2<f64>, cfg: &IdentifyConfig) -> Option<[f64; 7]> {
    let ks = cfg.spring_stiffness();
    // Still-air mass (structure and air); the structure's damping C_s = M C̄.
    let m_air = ks * kbar.try_inverse()?;
    let cs = m_air * cbar;
    let m = m_air - cfg.apparent_mass;
    let (mass, inertia) = (m[(0, 0)], m[(1, 1)]);
    let s = 0.5 * (m[(0, 1)] + m[(1, 0)]);
    let wh = (ks[(0, 0)] / mass).sqrt();
    let wa = (ks[(1, 1)] / inertia).sqrt();
    Some([
        mass,
        inertia,
        wh,
        wa,
        cs[(0, 0)] / (2.0 * mass * wh),
        cs[(1, 1)] / (2.0 * inertia * wa),
        s / mass,
    ])
}

/// Eq 10.15 from the aero force matrices per unit span at wind `u` and K of each mode.
fn deck_derivatives(
    fk: &Matrix2<f64>,
    fc: &Matrix2<f64>,
    u: f64,
    k: [f64; 2],
    cfg: &IdentifyConfig,
) -> [f64; 8] {
    let b = cfg.width_m;
    let q = 0.5 * cfg.air_density_kg_m3;
    let (kh, ka) = (k[0], k[1]);
    [
        fc[(0, 0)] / (q * u * b * kh),
        fc[(0, 1)] / (q * u * b * b * ka),
        fk[(0, 1)] / (q * u * u * b * ka * ka),
        fk[(0, 0)] / (q * u * u * kh * kh),
        fc[(1, 0)] / (q * u * b * b * kh),
        fc[(1, 1)] / (q * u * b * b * b * ka),
        fk[(1, 1)] / (q * u * u * b * b * ka * ka),
        fk[(1, 0)] / (q * u * u * b * kh * kh),
    ]
}

/// The actual flap law: least squares of flap ≈ a α + b α̇, A e^{−iφ} = a + iωb.
fn flap_law(flap: &[f64], alpha: &[f64], alpha_dot: &[f64], omega: f64) -> Option<FlapLaw> {
    let (mut saa, mut sab, mut sbb, mut sfa, mut sfb) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let fm = flap.iter().sum::<f64>() / flap.len().max(1) as f64;
    for ((f, a), d) in flap.iter().zip(alpha).zip(alpha_dot) {
        let f = f - fm;
        saa += a * a;
        sab += a * d;
        sbb += d * d;
        sfa += f * a;
        sfb += f * d;
    }
    let det = saa * sbb - sab * sab;
    if !(det.abs() > 0.0) {
        return None;
    }
    let a = (sfa * sbb - sfb * sab) / det;
    let b = (saa * sfb - sab * sfa) / det;
    let z = nalgebra::Complex::new(a, omega * b);
    Some(FlapLaw {
        gain: z.norm(),
        phase_rad: -z.arg(),
    })
}

/// One wind run's aero force matrices per unit span and its modes.
#[derive(Debug, Clone, Copy)]
struct WindRun {
    /// K_ae = M (K̄_mech − K̄), N/m per m (mixed units).
    fk: Matrix2<f64>,
    /// C_ae = M (C̄_mech − C̄).
    fc: Matrix2<f64>,
    u: f64,
    k: [f64; 2],
    shapes: [(Complex<f64>, Complex<f64>); 2],
    /// The aerodynamic forces along each mode, G_j = Q(s_j) φ_j = M (s_j² + s_j C̄_mech +
    /// K̄_mech) φ_j, φ₁ = (1, ρ₁), φ₂ = (μ₂, 1).
    g: [[Complex<f64>; 2]; 2],
}

/// Weighted polynomial fits of one case's deck derivatives.
fn fit_deck(
    points: &[DerivativePoint],
    case: ControlCase,
    cfg: &IdentifyConfig,
    notes: &mut Vec<String>,
) -> Vec<FittedDerivative> {
    DECK_NAMES
        .iter()
        .enumerate()
        .filter_map(|(d, name)| {
            let pts: Vec<IdentifiedPoint> = points
                .iter()
                .filter(|p| p.case == case)
                .map(|p| {
                    point(
                        p.u_red[if heave_column(d) { 0 } else { 1 }].mean,
                        p.values[d],
                    )
                })
                .collect();
            fit_series(*name, pts, cfg, notes)
        })
        .collect()
}

/// One column of the aerodynamic transfer matrix from the previous pass's fits: the loads
/// per unit span (lift, moment) per unit h (`col` 0) or α (`col` 1) for harmonic motion at
/// ω (Eq 9.2 with ḣ = iωh): h column q K² (H4* + iH1*), q B K² (A4* + iA1*); α column
/// q B K² (H3* + iH2*), q B² K² (A3* + iA2*), q = ½ρU², K = Bω/U.
fn fitted_column(
    fits: &[FittedDerivative],
    col: usize,
    u: f64,
    omega: f64,
    cfg: &IdentifyConfig,
) -> [Complex<f64>; 2] {
    use DerivativeName as N;
    let b = cfg.width_m;
    let k = b * omega / u;
    let val = |name: DerivativeName| {
        fits.iter().find(|f| f.name == name).map_or(0.0, |f| {
            f.polynomial
                .eval_with(2.0 * PI / k, Extrapolation::Polynomial)
        })
    };
    let s = 0.5 * cfg.air_density_kg_m3 * u * u * k * k;
    if col == 0 {
        [
            Complex::new(val(N::H4), val(N::H1)) * s,
            Complex::new(val(N::A4), val(N::A1)) * (s * b),
        ]
    } else {
        [
            Complex::new(val(N::H3), val(N::H2)) * (s * b),
            Complex::new(val(N::A3), val(N::A2)) * (s * b * b),
        ]
    }
}

/// The fitted column at the complex frequency s = −σ + iω of a decaying mode, by the Taylor
/// series of the (analytic) transfer function about iω to second order:
/// Q(s) ≈ Q(iω) + iσ ∂Q/∂ω − ½σ² ∂²Q/∂ω² (exact for the apparent-mass term Q ∝ s²).
fn fitted_column_at(
    fits: &[FittedDerivative],
    col: usize,
    u: f64,
    s: Complex<f64>,
    cfg: &IdentifyConfig,
) -> [Complex<f64>; 2] {
    let (omega, sigma) = (s.im, -s.re);
    let d = 1e-3 * omega;
    let q0 = fitted_column(fits, col, u, omega, cfg);
    let qp = fitted_column(fits, col, u, omega + d, cfg);
    let qm = fitted_column(fits, col, u, omega - d, cfg);
    let i = Complex::new(0.0, 1.0);
    std::array::from_fn(|r| {
        let d1 = (qp[r] - qm[r]) / (2.0 * d);
        let d2 = (qp[r] - 2.0 * q0[r] + qm[r]) / (d * d);
        q0[r] + i * sigma * d1 - 0.5 * sigma * sigma * d2
    })
}

/// Eq 10.15 with the other mode's share removed and, with `decay`, the modes' decay rate
/// accounted for.
///
/// Along mode j (eigenvalue s_j, shape φ_j) the identified linear forces equal the true
/// ones: (s_j C_ae + K_ae) φ_j = Q(s_j) φ_j, where Q(s) is the aerodynamic transfer matrix
/// at the Laplace variable s. With φ₁ = (1, ρ₁) (heave-like) the h column at K₁ is
/// Q_·h(iω₁) = (s₁C + K)_·h + ((s₁C + K)_·α − Q_·α(s₁)) ρ₁ − (Q_·h(s₁) − Q_·h(iω₁)), the α
/// column at K₂ likewise with φ₂ = (μ₂, 1). The other column and the frequency slope of the
/// own column come from the previous pass's fits ([`fitted_column_at`]). Without `decay`,
/// s_j is replaced by iω_j everywhere (the last term vanishes); with ρ₁ = μ₂ = 0 as well
/// this is Eq 10.15. Eq 10.15 reads the damping derivatives from C_ae alone, which is
/// biased by −ζ_j ∂K_ae/∂ω when the mode decays (e.g. H1* by the apparent mass of heave).
fn corrected_derivatives(
    w: &WindRun,
    fits: &[FittedDerivative],
    decay: bool,
    cfg: &IdentifyConfig,
) -> [f64; 8] {
    let b = cfg.width_m;
    let q = 0.5 * cfg.air_density_kg_m3 * w.u * w.u;
    // The column of mode j: own column `own`, shape ratio r of the other column.
    let column = |j: usize, own: usize| -> [Complex<f64>; 2] {
        let (s_mode, r) = w.shapes[j];
        let omega = s_mode.im;
        let s = if decay {
            s_mode
        } else {
            Complex::new(0.0, omega)
        };
        let other = 1 - own;
        let lin = |row: usize, c: usize| Complex::new(w.fk[(row, c)], 0.0) + s * w.fc[(row, c)];
        let q_other = fitted_column_at(fits, other, w.u, s, cfg);
        let (q_own_s, q_own_iw) = if decay {
            (
                fitted_column_at(fits, own, w.u, s, cfg),
                fitted_column(fits, own, w.u, omega, cfg),
            )
        } else {
            let zero = [Complex::new(0.0, 0.0); 2];
            (zero, zero)
        };
        std::array::from_fn(|row| {
            lin(row, own) + (lin(row, other) - q_other[row]) * r - (q_own_s[row] - q_own_iw[row])
        })
    };
    let [g_lh, g_mh] = column(0, 0);
    let [g_la, g_ma] = column(1, 1);
    let (k1, k2) = (w.k[0], w.k[1]);
    let (s1, s2) = (q * k1 * k1, q * k2 * k2);
    [
        g_lh.im / s1,
        g_la.im / (s2 * b),
        g_la.re / (s2 * b),
        g_lh.re / s1,
        g_mh.im / (s1 * b),
        g_ma.im / (s2 * b * b),
        g_ma.re / (s2 * b * b),
        g_mh.re / (s1 * b),
    ]
}

/// Both modes of one run solved together for the h column at K₁ and the α column at K₂.
///
/// Along mode j (eigenvalue s_j, shape φ₁ = (1, ρ₁), φ₂ = (μ₂, 1)) the identified forces
/// G_j = (s_j C_ae + K_ae) φ_j equal Q(s_j) φ_j. Writing Q_·h(s) = Q_·h(iω₁) + D_h(s) and
/// Q_·α(s) = Q_·α(iω₂) + D_α(s), per row
///
///   G₁ = x + D_h(s₁) + ρ₁ (y + D_α(s₁)),   G₂ = μ₂ (x + D_h(s₂)) + y + D_α(s₂)
///
/// (G_j from the mode's s_j and φ_j and the no-wind structure, [`WindRun::g`])
/// for x = Q_·h(iω₁), y = Q_·α(iω₂): a 2×2 system with determinant 1 − ρ₁μ₂ (the mode shapes
/// stay independent as the frequencies merge near flutter). The shifts D (to the other
/// mode's frequency and to the decaying s) are differences of the previous pass's fits
/// ([`fitted_column_at`]), so only their slopes in ω enter, not their values; without fits
/// (the first pass) they are 0. Unlike Eq 10.15 this neither drops the other column nor
/// reads the transfer function at iω where the run saw it at s.
fn coupled_derivatives(
    w: &WindRun,
    fits: Option<&[FittedDerivative]>,
    cfg: &IdentifyConfig,
) -> [f64; 8] {
    let b = cfg.width_m;
    let q = 0.5 * cfg.air_density_kg_m3 * w.u * w.u;
    let zero = [Complex::new(0.0, 0.0); 2];
    let (s1, rho1) = w.shapes[0];
    let (s2, mu2) = w.shapes[1];
    let shift = |col: usize, s: Complex<f64>, omega_ref: f64| match fits {
        Some(f) => {
            let at = fitted_column_at(f, col, w.u, s, cfg);
            let re = fitted_column(f, col, w.u, omega_ref, cfg);
            [at[0] - re[0], at[1] - re[1]]
        }
        None => zero,
    };
    let (dh1, da1) = (shift(0, s1, s1.im), shift(1, s1, s2.im));
    let (dh2, da2) = (shift(0, s2, s1.im), shift(1, s2, s2.im));
    let one = Complex::new(1.0, 0.0);
    let det = one - rho1 * mu2;
    let mut x = zero;
    let mut y = zero;
    for row in 0..2 {
        let r1 = w.g[0][row] - dh1[row] - rho1 * da1[row];
        let r2 = w.g[1][row] - da2[row] - mu2 * dh2[row];
        x[row] = (r1 - rho1 * r2) / det;
        y[row] = (r2 - mu2 * r1) / det;
    }
    let (k1, k2) = (w.k[0], w.k[1]);
    let (q1, q2) = (q * k1 * k1, q * k2 * k2);
    [
        x[0].im / q1,
        y[0].im / (q2 * b),
        y[0].re / (q2 * b),
        x[0].re / q1,
        x[1].im / (q1 * b),
        y[1].im / (q2 * b * b),
        y[1].re / (q2 * b * b),
        x[1].re / (q1 * b),
    ]
}

fn key(case: ControlCase, wind: f64) -> (ControlCase, i64) {
    (case, (wind * 10.0).round() as i64)
}

/// Identify everything the runs allow (module docs).
pub fn identify(runs: &[RunSeries], cfg: &IdentifyConfig) -> Result<Identification> {
    let mut notes = vec![format!(
        "known spring stiffness per unit span: k_h = {:.2} N/m/m, k_α = {:.3} N m/rad/m (Eq 5.1); m, I, r_e follow from it",
        cfg.heave_stiffness_n_per_m_per_m, cfg.pitch_stiffness_n_m_per_rad_per_m
    )];
    let mut est = estimate_runs(runs, cfg)?;
    // No-wind runs: the structure per case.
    let (structures, mech) = still_air_structures(&est, cfg);
    let Some(&(k_none, _)) = mech.get(&ControlCase::None) else {
        bail!(
            "no no-wind run of the uncontrolled deck (case I): the structure cannot be identified"
        );
    };
    // The still-air mass matrix: structure plus the air it carries (`apparent_mass`).
    let mass = cfg.spring_stiffness() * k_none.try_inverse().context("singular K̄_mech")?;
    let mass = 0.5 * (mass + mass.transpose());
    if cfg.apparent_mass != Matrix2::zeros() {
        notes.push(format!(
            "still-air runs carry the apparent mass (model's, per unit span): m_a = {:.4} kg/m, I_a = {:.3e} kg m; subtracted from the structure, added to the derivatives",
            cfg.apparent_mass[(0, 0)], cfg.apparent_mass[(1, 1)]
        ));
    }

    // Wind runs: aero force matrices per unit span, K of each mode, mode shapes, flap law.
    let aero = wind_runs(runs, &mut est, &mech, &mass, cfg, &mut notes)?;
    // Group over repeats.
    let groups = repeat_groups(&est, &aero);
    // Eq 10.15 (pass 0), then the mode-coupling correction with the previous pass's fits.
    let (derivatives, mut fits) = derivative_passes(&mut est, &aero, &groups, cfg, &mut notes);
    // Flap derivatives (Eq 10.17, 10.18 as the inverse of Eq 9.20).
    let flap_derivatives = flap_points(&mut est, &groups, &fits);
    for case in [ControlCase::Trailing, ControlCase::Leading] {
        for d in 0..4 {
            let pts: Vec<IdentifiedPoint> = flap_derivatives
                .iter()
                .filter(|p| p.case == case)
                .map(|p| point(p.u_red.mean, p.values[d]))
                .collect();
            let Some(name) = flap_derivatives
                .iter()
                .find(|p| p.case == case)
                .map(|p| p.names[d])
            else {
                continue;
            };
            if let Some(f) = fit_series(name, pts, cfg, &mut notes) {
                fits.push(f);
            }
        }
    }

    Ok(Identification {
        runs: est.into_iter().map(|(e, _)| e).collect(),
        structures,
        derivatives,
        flap_derivatives,
        fits,
        notes,
    })
}

/// The state-matrix fit of every run (module documentation, step 1).
fn estimate_runs(runs: &[RunSeries], cfg: &IdentifyConfig) -> Result<Vec<(RunEstimate, Window)>> {
    let mut est: Vec<(RunEstimate, Window)> = Vec::new();
    for r in runs {
        let p = window(r, cfg)?;
        let f = fit_state_matrix(
            r.dt_s,
            [&p.q[0], &p.q[1]],
            [&p.qd[0], &p.qd[1]],
            [&p.qdd[0], &p.qdd[1]],
            &cfg.fit,
        )
        .with_context(|| format!("run {}", r.id))?;
        est.push((
            RunEstimate {
                id: r.id.clone(),
                case: r.case,
                wind_mps: r.wind_mps,
                repeat: r.repeat,
                fit: f,
                modal: None,
                k: None,
                derivatives: None,
                flap_law: None,
                flap_derivatives: None,
            },
            p,
        ));
    }
    Ok(est)
}

type Mech = BTreeMap<ControlCase, (Matrix2<f64>, Matrix2<f64>)>;
type Groups = BTreeMap<(ControlCase, i64), Vec<usize>>;

/// The structure of each control case from its no-wind runs: the mean mechanical K̄, C̄ and
/// the modal estimate.
fn still_air_structures(
    est: &[(RunEstimate, Window)],
    cfg: &IdentifyConfig,
) -> (Vec<StructureEstimate>, Mech) {
    let mut structures = Vec::new();
    let mut mech: Mech = BTreeMap::new();
    for case in [
        ControlCase::None,
        ControlCase::Leading,
        ControlCase::Trailing,
        ControlCase::Both,
    ] {
        let still: Vec<&RunEstimate> = est
            .iter()
            .map(|e| &e.0)
            .filter(|e| e.case == case && e.wind_mps < cfg.still_air_mps)
            .collect();
        if still.is_empty() {
            continue;
        }
        let ks: Vec<[f64; 4]> = still.iter().map(|e| mat_entries(&e.fit.kbar)).collect();
        let cs: Vec<[f64; 4]> = still.iter().map(|e| mat_entries(&e.fit.cbar)).collect();
        let modal: Vec<[f64; 7]> = still
            .iter()
            .filter_map(|e| modal_of(&e.fit.kbar, &e.fit.cbar, cfg))
            .collect();
        let s7: [Stat; 7] =
            std::array::from_fn(|k| Stat::of(&modal.iter().map(|v| v[k]).collect::<Vec<_>>()));
        mech.insert(case, (mean_matrix(&ks), mean_matrix(&cs)));
        structures.push(StructureEstimate {
            case,
            kbar_mech: stats4(&ks),
            cbar_mech: stats4(&cs),
            modal: ModalEstimate {
                mass_kg_per_m: s7[0],
                inertia_kg_m2_per_m: s7[1],
                omega_h_rad_s: s7[2],
                omega_a_rad_s: s7[3],
                zeta_h: s7[4],
                zeta_a: s7[5],
                r_e_m: s7[6],
            },
        });
    }
    (structures, mech)
}

/// The wind runs' aerodynamic force matrices per unit span, reduced frequencies, mode
/// shapes and flap law (`None` for a no-wind run).
fn wind_runs(
    runs: &[RunSeries],
    est: &mut [(RunEstimate, Window)],
    mech: &Mech,
    mass: &Matrix2<f64>,
    cfg: &IdentifyConfig,
    notes: &mut Vec<String>,
) -> Result<Vec<Option<WindRun>>> {
    let mut aero: Vec<Option<WindRun>> = vec![None; est.len()];
    let ma = cfg.apparent_mass;
    for (i, (e, p)) in est.iter_mut().enumerate() {
        if e.wind_mps < cfg.still_air_mps {
            continue;
        }
        let (km, cm) = match mech.get(&e.case) {
            Some(m) => *m,
            None => {
                notes.push(format!(
                    "{}: no no-wind run of case {:?}; the uncontrolled K̄_mech, C̄_mech are used (flap inertia counted as aerodynamics)",
                    e.id, e.case
                ));
                mech[&ControlCase::None]
            }
        };
        let u = e.wind_mps;
        let shapes = if cfg.lag_rate_starts_per_s.is_empty() {
            fit::mode_shapes(&e.fit.kbar, &e.fit.cbar)
        } else {
            let start = fit::mode_shapes(&e.fit.kbar, &e.fit.cbar).map(|m| m.0);
            let m = fit::fit_modal(
                runs[i].dt_s,
                [&p.q[0], &p.q[1]],
                start,
                &cfg.lag_rate_starts_per_s,
                &cfg.fit,
            )
            .with_context(|| format!("run {}", e.id))?;
            let sh = m.shapes();
            e.modal = Some(m);
            sh
        };
        let k = [
            cfg.width_m * shapes[0].0.im / u,
            cfg.width_m * shapes[1].0.im / u,
        ];
        e.k = Some(k);
        let one = Complex::new(1.0, 0.0);
        let force = |s: Complex<f64>, phi: [Complex<f64>; 2]| -> [Complex<f64>; 2] {
            let z = |r: usize| -> Complex<f64> {
                (0..2)
                    .map(|c| {
                        let d = if r == c {
                            s * s
                        } else {
                            Complex::new(0.0, 0.0)
                        };
                        (d + s * cm[(r, c)] + km[(r, c)]) * phi[c]
                    })
                    .sum()
            };
            let (z0, z1) = (z(0), z(1));
            // The air's force −M_a s² φ, on top of the forces relative to still air.
            let s2 = s * s;
            [
                z0 * mass[(0, 0)] + z1 * mass[(0, 1)]
                    - s2 * (ma[(0, 0)] * phi[0] + ma[(0, 1)] * phi[1]),
                z0 * mass[(1, 0)] + z1 * mass[(1, 1)]
                    - s2 * (ma[(1, 0)] * phi[0] + ma[(1, 1)] * phi[1]),
            ]
        };
        let g = [
            force(shapes[0].0, [one, shapes[0].1]),
            force(shapes[1].0, [shapes[1].1, one]),
        ];
        // K_s − M_s K̄ and C_s − M_s C̄ (M_s = M − M_a): with q̈ = −K̄ q − C̄ q̇, the
        // air's −M_a q̈ is M_a K̄ q + M_a C̄ q̇.
        aero[i] = Some(WindRun {
            fk: *mass * (km - e.fit.kbar) + ma * e.fit.kbar,
            fc: *mass * (cm - e.fit.cbar) + ma * e.fit.cbar,
            u,
            k,
            shapes,
            g,
        });
        let run = runs
            .iter()
            .find(|r| r.id == e.id)
            .expect("run of an estimate");
        let flap = match e.case {
            ControlCase::Leading => Some(&run.flap_leading_rad),
            ControlCase::Trailing => Some(&run.flap_trailing_rad),
            _ => None,
        };
        if let Some(fl) = flap.filter(|f| f.len() == run.alpha_rad.len()) {
            let fl = &fl[p.i0..p.i0 + p.n];
            e.flap_law = flap_law(fl, &p.q[1], &p.qd[1], e.fit.modes[1].0);
        }
    }
    Ok(aero)
}

/// The wind runs grouped over repeats by (case, wind speed).
fn repeat_groups(est: &[(RunEstimate, Window)], aero: &[Option<WindRun>]) -> Groups {
    let mut groups: BTreeMap<(ControlCase, i64), Vec<usize>> = BTreeMap::new();
    for (i, w) in aero.iter().enumerate() {
        if w.is_some() {
            groups
                .entry(key(est[i].0.case, est[i].0.wind_mps))
                .or_default()
                .push(i);
        }
    }
    groups
}

/// The deck derivatives per run and per group (Eq 10.15), corrected for mode coupling in
/// `cfg.mode_correction_passes` passes, and the uncontrolled deck's fitted series.
fn derivative_passes(
    est: &mut [(RunEstimate, Window)],
    aero: &[Option<WindRun>],
    groups: &Groups,
    cfg: &IdentifyConfig,
    notes: &mut Vec<String>,
) -> (Vec<DerivativePoint>, Vec<FittedDerivative>) {
    let mut derivatives = Vec::new();
    let mut case_fits: BTreeMap<ControlCase, Vec<FittedDerivative>> = BTreeMap::new();
    for pass in 0..=cfg.mode_correction_passes {
        for (i, w) in aero.iter().enumerate() {
            let Some(w) = w else { continue };
            let case = est[i].0.case;
            let fits = case_fits
                .get(&case)
                .filter(|f| f.len() == 8)
                .or_else(|| case_fits.get(&ControlCase::None));
            let fits = fits.filter(|_| pass > 0).map(|f| f.as_slice());
            est[i].0.derivatives = Some(match fits {
                _ if cfg.coupled_inversion => coupled_derivatives(w, fits, cfg),
                Some(f) => corrected_derivatives(w, f, cfg.decay_correction, cfg),
                None => deck_derivatives(&w.fk, &w.fc, w.u, w.k, cfg),
            });
        }
        derivatives.clear();
        for ((case, _), idx) in groups {
            let get = |f: &dyn Fn(&RunEstimate) -> f64| {
                Stat::of(&idx.iter().map(|&i| f(&est[i].0)).collect::<Vec<_>>())
            };
            derivatives.push(DerivativePoint {
                case: *case,
                wind_mps: get(&|e| e.wind_mps).mean,
                u_red: std::array::from_fn(|m| get(&|e| 2.0 * PI / e.k.unwrap()[m])),
                values: std::array::from_fn(|d| get(&|e| e.derivatives.unwrap()[d])),
            });
        }
        let last = pass == cfg.mode_correction_passes;
        let mut scratch = Vec::new();
        let cases: Vec<ControlCase> = groups.keys().map(|k| k.0).collect();
        case_fits.clear();
        for case in cases {
            let n = if last && case == ControlCase::None {
                &mut *notes
            } else {
                &mut scratch
            };
            case_fits.insert(case, fit_deck(&derivatives, case, cfg, n));
        }
    }
    if cfg.mode_correction_passes > 0 {
        notes.push(format!(
            "deck derivatives: {} ({} passes)",
            if cfg.coupled_inversion {
                "both modes solved together, shifted to each mode's iω by the fits' slopes"
            } else {
                "corrected for the other mode's share of each mode shape"
            },
            cfg.mode_correction_passes
        ));
    }
    let fits = case_fits.remove(&ControlCase::None).unwrap_or_default();
    (derivatives, fits)
}

/// The flap derivatives per run (Eq 10.17, 10.18 as the inverse of Eq 9.20), written into
/// `est`, and per flapped group.
fn flap_points(
    est: &mut [(RunEstimate, Window)],
    groups: &Groups,
    fits: &[FittedDerivative],
) -> Vec<FlapPoint> {
    let deck_fit = |name: DerivativeName, u_red: f64| {
        fits.iter()
            .find(|f| f.name == name)
            .map(|f| f.polynomial.eval_with(u_red, Extrapolation::Polynomial))
    };
    let mut flap_by_run: Vec<(usize, [f64; 4])> = Vec::new();
    for (i, (e, _)) in est.iter().enumerate() {
        let (Some(d), Some(law), Some(k)) = (e.derivatives, e.flap_law, e.k) else {
            continue;
        };
        let u_red = 2.0 * PI / k[1];
        let (Some(h2), Some(h3), Some(a2), Some(a3)) = (
            deck_fit(DerivativeName::H2, u_red),
            deck_fit(DerivativeName::H3, u_red),
            deck_fit(DerivativeName::A2, u_red),
            deck_fit(DerivativeName::A3, u_red),
        ) else {
            continue;
        };
        let (s, c) = law.phase_rad.sin_cos();
        let inv = |d2: f64, d3: f64| ((c * d2 + s * d3) / law.gain, (c * d3 - s * d2) / law.gain);
        let (x5, x6) = inv(d[1] - h2, d[2] - h3);
        let (y5, y6) = inv(d[5] - a2, d[6] - a3);
        flap_by_run.push((i, [x5, x6, y5, y6]));
    }
    for (i, v) in &flap_by_run {
        est[*i].0.flap_derivatives = Some(*v);
    }
    let mut flap_derivatives = Vec::new();
    for ((case, _), idx) in groups {
        let names = match case {
            ControlCase::Trailing => [
                DerivativeName::H5,
                DerivativeName::H6,
                DerivativeName::A5,
                DerivativeName::A6,
            ],
            ControlCase::Leading => [
                DerivativeName::H7,
                DerivativeName::H8,
                DerivativeName::A7,
                DerivativeName::A8,
            ],
            _ => continue,
        };
        let idx: Vec<usize> = idx
            .iter()
            .copied()
            .filter(|&i| est[i].0.flap_derivatives.is_some())
            .collect();
        if idx.is_empty() {
            continue;
        }
        let get = |f: &dyn Fn(&RunEstimate) -> f64| {
            Stat::of(&idx.iter().map(|&i| f(&est[i].0)).collect::<Vec<_>>())
        };
        flap_derivatives.push(FlapPoint {
            case: *case,
            wind_mps: get(&|e| e.wind_mps).mean,
            u_red: get(&|e| 2.0 * PI / e.k.unwrap()[1]),
            gain: get(&|e| e.flap_law.unwrap().gain),
            phase_deg: get(&|e| e.flap_law.unwrap().phase_rad.to_degrees()),
            names,
            values: std::array::from_fn(|d| get(&|e| e.flap_derivatives.unwrap()[d])),
        });
    }
    flap_derivatives
}

/// An identified point; σ is floored (one repeat, or identical repeats, give σ = 0).
fn point(u_red: f64, s: Stat) -> IdentifiedPoint {
    IdentifiedPoint {
        u_red,
        value: s.mean,
        sigma: s.std.max(1e-3 * s.mean.abs()).max(1e-9),
    }
}

fn fit_series(
    name: DerivativeName,
    pts: Vec<IdentifiedPoint>,
    cfg: &IdentifyConfig,
    notes: &mut Vec<String>,
) -> Option<FittedDerivative> {
    if pts.is_empty() {
        return None;
    }
    let want = cfg.orders[name.index()];
    let order = want.min(pts.len() - 1);
    if order < want {
        notes.push(format!(
            "{name:?}: {} points, polynomial order {order} instead of {want}",
            pts.len()
        ));
    }
    match fit_polynomial(name, &pts, order, Weighting::InverseSigma) {
        Ok(f) => Some(FittedDerivative {
            name,
            order,
            points: pts,
            polynomial: f.polynomial,
            weighted_rms_residual: f.weighted_rms_residual,
        }),
        Err(e) => {
            notes.push(format!("{name:?}: fit failed: {e}"));
            None
        }
    }
}

/// A scenario like `base` with the identified structure (case I no-wind runs) and the
/// identified derivatives (polynomials valid over the data's U_red range widened by
/// `u_red_margin` on each side, held beyond; derivatives not identified stay flat plate).
pub fn identified_scenario(
    base: &Scenario,
    id: &Identification,
    cfg: &IdentifyConfig,
) -> Result<Scenario> {
    let st = id
        .structures
        .iter()
        .find(|s| s.case == ControlCase::None)
        .context("no case-I structure")?;
    let base_st = base
        .deck
        .structure
        .to_structure()
        .context("deck.structure")?;
    let m = &st.modal;
    let roll = base_st.roll.map(|r| {
        let wb = (r.stiffness_n_m_per_rad / r.inertia_kg_m2).sqrt();
        RollModel {
            omega_b_rad_s: wb,
            zeta_b: r.damping_n_m_s_per_rad / (2.0 * r.inertia_kg_m2 * wb),
            inertia_kg_m2: r.inertia_kg_m2,
        }
    });
    let structure = IdentifiedStructure {
        modal: ModalStructure {
            mass_kg_per_m: m.mass_kg_per_m.mean,
            inertia_kg_m2_per_m: m.inertia_kg_m2_per_m.mean,
            omega_h_rad_s: m.omega_h_rad_s.mean,
            omega_a_rad_s: m.omega_a_rad_s.mean,
            zeta_h: m.zeta_h.mean,
            zeta_a: m.zeta_a.mean,
        },
        reference_span_m: base_st.reference_span_m,
        eccentricity: Some(Eccentricity {
            r_e_m: m.r_e_m.mean,
        }),
        roll,
    };
    let flat_plate = match &base.aero.derivatives {
        DerivativesConfig::FlatPlate(fp) => *fp,
        DerivativesConfig::TabulatedOverFlatPlate { flat_plate, .. } => *flat_plate,
        DerivativesConfig::Tabulated(_) => FlatPlate::smartbridge(),
    };
    let derivatives = id
        .fits
        .iter()
        .map(|f| {
            let p = &f.polynomial;
            let w = cfg.u_red_margin * (p.u_red_max - p.u_red_min).max(0.1 * p.u_red_max);
            DerivativeSource::Polynomial(PolynomialSpec {
                name: f.name,
                coefficients: p.coefficients.clone(),
                u_red_min: (p.u_red_min - w).max(0.5 * p.u_red_min),
                u_red_max: p.u_red_max + w,
            })
        })
        .collect();
    let mut s = base.clone();
    s.name = format!("{}_identified", base.name);
    s.description = format!(
        "identified by flutterlab identify from runs of {}: structure (Table 10.2 form) and {} derivative fits",
        base.name,
        id.fits.len()
    );
    s.deck.structure = StructureConfig::Identified(structure);
    s.aero.derivatives = DerivativesConfig::TabulatedOverFlatPlate {
        tabulated: TabulatedConfig {
            weighting: Weighting::InverseSigma,
            extrapolation: Extrapolation::Hold,
            derivatives,
        },
        flat_plate,
    };
    Ok(s)
}

/// The scenario as RON text with a header comment.
pub fn scenario_ron(s: &Scenario) -> Result<String> {
    let body = ron::ser::to_string_pretty(s, ron::ser::PrettyConfig::default())
        .context("serializing the identified scenario")?;
    Ok(format!(
        "// Written by `flutterlab identify`: {}\n{body}\n",
        s.description
    ))
}

fn pm(s: &Stat) -> String {
    format!("{:>10.4} ± {:<9.2e}", s.mean, s.std)
}

impl Identification {
    /// Text tables: per-run fits, structure (Tables 10.1/10.2), derivatives, flap
    /// derivatives, polynomial fits; each estimate as mean ± σ over repeats.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut o = String::new();
        let _ = writeln!(o, "runs ({}):", self.runs.len());
        let _ = writeln!(
            o,
            "  {:<28} {:>6} {:>8} {:>8} {:>8} {:>8}",
            "id", "U m/s", "fit h %", "fit α %", "ω1", "ω2"
        );
        for r in &self.runs {
            let _ = writeln!(
                o,
                "  {:<28} {:>6.2} {:>8.1} {:>8.1} {:>8.3} {:>8.3}",
                r.id,
                r.wind_mps,
                r.fit.fit_pct[0],
                r.fit.fit_pct[1],
                r.fit.modes[0].0,
                r.fit.modes[1].0
            );
        }
        self.write_structures(&mut o);
        self.write_derivatives(&mut o);
        let _ = writeln!(o, "\npolynomial fits in U_red (weights 1/σ):");
        for f in &self.fits {
            let _ = writeln!(
                o,
                "  {:<3} order {} on [{:.2}, {:.2}], coefficients {:?}, weighted rms {:.3e}",
                format!("{:?}", f.name),
                f.order,
                f.polynomial.u_red_min,
                f.polynomial.u_red_max,
                f.polynomial.coefficients,
                f.weighted_rms_residual
            );
        }
        for n in &self.notes {
            let _ = writeln!(o, "note: {n}");
        }
        o
    }

    /// The still-air structure of each case: K, C and the modal values.
    fn write_structures(&self, o: &mut String) {
        use std::fmt::Write;
        for s in &self.structures {
            let _ = writeln!(
                o,
                "\nstructure, case {:?} (no wind, n = {}):",
                s.case, s.kbar_mech[0].n
            );
            for (name, v) in [("K_mech", &s.kbar_mech), ("C_mech", &s.cbar_mech)] {
                let _ = writeln!(
                    o,
                    "  {name} μ ± σ (SNR): [{} ({:.1})  {} ({:.1})]",
                    pm(&v[0]),
                    v[0].snr(),
                    pm(&v[1]),
                    v[1].snr()
                );
                let _ = writeln!(
                    o,
                    "  {:width$}        [{} ({:.1})  {} ({:.1})]",
                    "",
                    pm(&v[2]),
                    v[2].snr(),
                    pm(&v[3]),
                    v[3].snr(),
                    width = name.len()
                );
            }
            let m = &s.modal;
            for (n, v, scale) in [
                ("ω_h rad/s", &m.omega_h_rad_s, 1.0),
                ("ω_α rad/s", &m.omega_a_rad_s, 1.0),
                ("ζ_h", &m.zeta_h, 1.0),
                ("ζ_α", &m.zeta_a, 1.0),
                ("m kg/m", &m.mass_kg_per_m, 1.0),
                ("I kg m²/m", &m.inertia_kg_m2_per_m, 1.0),
                ("r_e mm", &m.r_e_m, 1e3),
            ] {
                let _ = writeln!(
                    o,
                    "  {n:<10} {:>10.5} ± {:.2e}",
                    v.mean * scale,
                    v.std * scale
                );
            }
        }
    }

    /// The deck's flutter derivatives per operating point, then the flap derivatives.
    fn write_derivatives(&self, o: &mut String) {
        use std::fmt::Write;
        let _ = writeln!(
            o,
            "\nderivatives (mean ± σ over repeats; primed for controlled cases):"
        );
        for p in &self.derivatives {
            let _ = writeln!(
                o,
                "  {:?} U = {:.2} m/s, U_red heave {:.3}, pitch {:.3}",
                p.case, p.wind_mps, p.u_red[0].mean, p.u_red[1].mean
            );
            for (d, name) in DECK_NAMES.iter().enumerate() {
                let _ = writeln!(o, "    {:<3} {}", format!("{name:?}"), pm(&p.values[d]));
            }
        }
        if !self.flap_derivatives.is_empty() {
            let _ = writeln!(
                o,
                "\nflap derivatives (Eq 10.17/10.18 with the actual law):"
            );
            for p in &self.flap_derivatives {
                let _ = writeln!(
                    o,
                    "  {:?} U = {:.2} m/s, U_red {:.3}, A = {:.3} ± {:.3}, φ = {:.1} ± {:.1} deg",
                    p.case,
                    p.wind_mps,
                    p.u_red.mean,
                    p.gain.mean,
                    p.gain.std,
                    p.phase_deg.mean,
                    p.phase_deg.std
                );
                for (d, name) in p.names.iter().enumerate() {
                    let _ = writeln!(o, "    {:<3} {}", format!("{name:?}"), pm(&p.values[d]));
                }
            }
        }
    }
}

impl RunSeries {
    /// A run from a measurement (rig CSV or recording): h, α from the lasers by Eq 5.2, the
    /// flaps as the mean of each edge's four encoders.
    pub fn from_measurement(
        id: &str,
        case: ControlCase,
        repeat: u32,
        m: &measurements::Measurement,
        lasers: &LaserArray,
    ) -> Result<Self> {
        let n = m.t_s.len();
        if n < 2 {
            bail!("{id}: fewer than two samples");
        }
        let dt_s = (m.t_s[n - 1] - m.t_s[0]) / (n - 1) as f64;
        let mut h = Vec::with_capacity(n);
        let mut a = Vec::with_capacity(n);
        for i in 0..n {
            let q = lasers.derive(&std::array::from_fn(|k| m.lasers_mm[k][i] * 1e-3));
            h.push(q[0]);
            a.push(q[1]);
        }
        let edge = |r: std::ops::Range<usize>| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    r.clone()
                        .map(|k| m.flaps_deg[k][i].to_radians())
                        .sum::<f64>()
                        / 4.0
                })
                .collect()
        };
        Ok(Self {
            id: id.to_string(),
            case,
            wind_mps: m.wind_mps.iter().sum::<f64>() / n as f64,
            repeat,
            dt_s,
            h_m: h,
            alpha_rad: a,
            flap_leading_rad: edge(0..4),
            flap_trailing_rad: edge(4..8),
        })
    }
}

/// Identify a campaign manifest: every run's data read (gaps repaired as `measurements`
/// does), its control case from the manifest (`Scenario` counts as case I when the
/// scenario's flaps are fixed). Returns the identification, the scenario of the first
/// case-I run (the base of [`identified_scenario`]) and the settings used. The method is
/// [`IdentifyConfig::from_scenario`]'s (modal fit, coupled inversion); `passes` > 0 sets its
/// number of frequency-shift passes (0: the default, 3).
pub fn identify_campaign(
    path: &std::path::Path,
    passes: usize,
) -> Result<(Identification, Scenario, IdentifyConfig)> {
    use measurements::campaign::ControlCase as Mc;
    let c = measurements::LoadedCampaign::load(path)?;
    let mut series = Vec::new();
    let mut base: Option<Scenario> = None;
    for run in c.runs() {
        let (s, _) = c.scenario(run)?;
        let case = match run.control {
            Mc::None => ControlCase::None,
            Mc::Leading(_) => ControlCase::Leading,
            Mc::Trailing(_) => ControlCase::Trailing,
            Mc::Both(_) => ControlCase::Both,
            Mc::Scenario => match s.controller {
                controllers::ControllerConfig::Fixed(_) => ControlCase::None,
                _ => bail!(
                    "run {}: control Scenario with a controller: give the case (None, Leading, Trailing, Both)",
                    run.id
                ),
            },
        };
        let m = c
            .read(run, &measurements::ReadOptions::default())
            .with_context(|| format!("run {}", run.id))?;
        series.push(RunSeries::from_measurement(
            &run.id,
            case,
            run.repeat,
            &m,
            &s.sensors.lasers,
        )?);
        if case == ControlCase::None && base.is_none() {
            base = Some(s);
        }
    }
    let base = base.context("the campaign has no case-I (uncontrolled) run")?;
    let default = IdentifyConfig::from_scenario(&base)?;
    let cfg = IdentifyConfig {
        mode_correction_passes: if passes == 0 {
            default.mode_correction_passes
        } else {
            passes
        },
        ..default
    };
    Ok((identify(&series, &cfg)?, base, cfg))
}

/// `flutterlab identify <campaign.ron>`: prints the tables (or the JSON), writes
/// `OUT/<scenario>_identified.ron` and `OUT/<campaign>_identify.json`.
pub fn cli(
    campaign: &std::path::Path,
    out: &std::path::Path,
    passes: usize,
    json: bool,
) -> Result<std::process::ExitCode> {
    let (id, base, cfg) = identify_campaign(campaign, passes)?;
    std::fs::create_dir_all(out).map_err(io_error("creating", out))?;
    let s = identified_scenario(&base, &id, &cfg)?;
    let ron_path = out.join(format!("{}.ron", s.name));
    std::fs::write(&ron_path, scenario_ron(&s)?).map_err(io_error("writing", &ron_path))?;
    let stem = campaign
        .file_stem()
        .map_or("campaign".into(), |s| s.to_string_lossy().into_owned());
    let json_path = out.join(format!("{stem}_identify.json"));
    let text = serde_json::to_string_pretty(&id)?;
    std::fs::write(&json_path, &text).map_err(io_error("writing", &json_path))?;
    if json {
        println!("{text}");
    } else {
        print!("{}", id.to_text());
    }
    eprintln!("wrote {} and {}", ron_path.display(), json_path.display());
    Ok(std::process::ExitCode::SUCCESS)
}
