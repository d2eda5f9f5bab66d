//! Theodorsen's flutter method (Eq 9.13–9.21, Appendices A and B), for the uncontrolled and
//! the flap-controlled deck.
//!
//! With X = ω/ω_h, γ = ω_α/ω_h and the flaps following the deck (α_x = T·[h, α]), the system
//! matrix of Eq 9.12 divided by ω² is (Eq A.2–A.4, generalized)
//!
//!   A'(K, X) = −M_eff − (ρB²/2K²) diag(B, B²) Q(K) E + i diag(2mζ_h, 2Iζ_αγ)/X + diag(m, Iγ²)/X²
//!
//! where M_eff = M_s + C_f T (deck mass matrix with eccentricity S = m r_e, plus the flap
//! inertia coupling C_f of Eq 9.5 times the flap participation), Q(K) the 2×4 aerodynamic
//! transfer matrix of `aero_rfa::derivatives` and E the 4×2 map from [h, α] to its columns
//! [h/B, α, α_t, α_l] (this is Eq 9.20/B.10 in matrix form). Each entry of X²A' is a
//! quadratic a + bX + cX² with complex coefficients, so X⁴ det A' is a complex quartic in X,
//! built here numerically from the entries. Its real part (a real quartic) has the positive
//! roots X_r(K), its imaginary part divided by X (a real cubic) the roots X_i(K). A flutter
//! point is a K where a root of one equals a root of the other; it is found as a sign change
//! of Re p(K, X_i(K)) along a traced X_i branch and refined by bisection in K. The seed takes
//! the crossing at the highest K (Eq 9.16); U_f = B ω_h X_f / K_f.

use aero_rfa::derivatives::{DerivativeSet, FlutterDerivatives, transfer_matrix};
use aero_rfa::tabulated::DerivativeName;
use nalgebra::{Matrix2, Matrix4};
use num_complex::Complex64;
use plant::modal::{Eccentricity, FlapInertia, ModalStructure};
use serde::{Deserialize, Serialize};

use crate::control::ControlLaw;
use crate::{FlutterError, FlutterResult, Method};

/// The 2-DOF structure and its switchable structural terms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureModel {
    /// The 2-DOF per-unit-span structure (masses, frequencies, damping).
    pub modal: ModalStructure,
    /// Deck eccentricity S = m r_e (Eq 9.1); `None`: symmetric deck.
    #[serde(default)]
    pub eccentricity: Option<Eccentricity>,
    /// Flap inertia coupling (Eq 9.5, Table 10.4); `None`: massless flaps.
    #[serde(default)]
    pub flap_inertia: Option<FlapInertia>,
}

impl StructureModel {
    /// Table 10.2 without eccentricity and flap inertia.
    pub fn table_10_2() -> Self {
        Self {
            modal: ModalStructure::TABLE_10_2,
            eccentricity: None,
            flap_inertia: None,
        }
    }
}

/// Settings of Theodorsen's method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TheodorsenConfig {
    /// Air density ρ, kg/m³ (default 1.3).
    #[serde(default = "default_rho")]
    pub air_density_kg_m3: f64,
    /// Full deck width B, m (default 0.74).
    #[serde(default = "default_width")]
    pub width_m: f64,
    /// Smallest reduced frequency K = Bω/U of the grid (highest speed), –.
    #[serde(default = "default_k_min")]
    pub k_min: f64,
    /// Largest reduced frequency of the grid (lowest speed), –.
    #[serde(default = "default_k_max")]
    pub k_max: f64,
    /// Number of logarithmically spaced grid points.
    #[serde(default = "default_k_points")]
    pub k_points: usize,
    /// Derivatives set to zero (model reductions of Table 10.8), e.g. `[H4, A4]`.
    #[serde(default)]
    pub dropped_derivatives: Vec<DerivativeName>,
    /// Maximum number of fixed-point iterations on the flutter frequency for delay laws.
    #[serde(default = "default_iterations")]
    pub max_phase_iterations: usize,
    /// Convergence tolerance of the delay phase, degrees.
    #[serde(default = "default_phase_tol")]
    pub phase_tolerance_deg: f64,
}

fn default_rho() -> f64 {
    1.3
}
fn default_width() -> f64 {
    0.74
}
fn default_k_min() -> f64 {
    0.05
}
fn default_k_max() -> f64 {
    6.0
}
fn default_k_points() -> usize {
    600
}
fn default_iterations() -> usize {
    60
}
fn default_phase_tol() -> f64 {
    1e-6
}

impl Default for TheodorsenConfig {
    fn default() -> Self {
        Self {
            air_density_kg_m3: default_rho(),
            width_m: default_width(),
            k_min: default_k_min(),
            k_max: default_k_max(),
            k_points: default_k_points(),
            dropped_derivatives: Vec::new(),
            max_phase_iterations: default_iterations(),
            phase_tolerance_deg: default_phase_tol(),
        }
    }
}

impl TheodorsenConfig {
    fn validate(&self) -> Result<(), FlutterError> {
        let bad = |what: &str| Err(FlutterError::InvalidConfig(what.to_string()));
        if !(self.air_density_kg_m3 > 0.0 && self.air_density_kg_m3.is_finite()) {
            return bad("air_density_kg_m3 must be > 0");
        }
        if !(self.width_m > 0.0 && self.width_m.is_finite()) {
            return bad("width_m must be > 0");
        }
        if !(self.k_min > 0.0 && self.k_max > self.k_min && self.k_max.is_finite()) {
            return bad("need 0 < k_min < k_max");
        }
        if self.k_points < 10 {
            return bad("k_points must be >= 10");
        }
        Ok(())
    }
}

/// One point where the real and imaginary root curves meet: an undamped harmonic solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossing {
    /// K = Bω/U, –.
    pub reduced_frequency: f64,
    /// X = ω/ω_h, –.
    pub x: f64,
    /// ω = X ω_h, rad/s.
    pub frequency_rad_s: f64,
    /// U = Bω/K, m/s.
    pub speed_mps: f64,
}

/// Positive real roots of the two determinant polynomials at one K.
#[derive(Debug, Clone, PartialEq)]
pub struct RootCurves {
    /// Roots X_r of Re(X⁴ det A') = 0, ascending.
    pub real_part_roots: Vec<f64>,
    /// Roots X_i of Im(X⁴ det A') / X = 0, ascending.
    pub imaginary_part_roots: Vec<f64>,
}

/// A flutter problem: structure, aerodynamics and (optional) flap control.
pub struct TheodorsenMethod<'a> {
    /// The structure.
    pub structure: StructureModel,
    /// The flutter derivatives.
    pub derivatives: &'a dyn DerivativeSet,
    /// The flap control; `None`: flaps fixed.
    pub control: Option<ControlLaw>,
    /// Width, air density and the K search.
    pub config: TheodorsenConfig,
}

type Quad = [Complex64; 3]; // a + b X + c X², as [a, b, c]

impl<'a> TheodorsenMethod<'a> {
    /// Uncontrolled problem with the default configuration.
    pub fn new(structure: StructureModel, derivatives: &'a dyn DerivativeSet) -> Self {
        Self {
            structure,
            derivatives,
            control: None,
            config: TheodorsenConfig::default(),
        }
    }

    /// The flutter derivatives at K with the dropped ones set to zero.
    pub fn derivatives_at(&self, k: f64) -> FlutterDerivatives {
        let mut fd = self.derivatives.at(k);
        for name in &self.config.dropped_derivatives {
            name.set(&mut fd, 0.0);
        }
        fd
    }

    /// Flap participation T at the oscillation frequency (zero without control).
    fn participation(&self, omega_rad_s: f64) -> [[Complex64; 2]; 2] {
        self.control
            .map_or([[Complex64::new(0.0, 0.0); 2]; 2], |c| {
                c.participation(omega_rad_s)
            })
    }

    /// Entries of X² A'(K, X) as quadratics in X, with the flap participation evaluated at
    /// `omega_rad_s` (which sets the delay phases; ignored for fixed phases).
    fn entries(&self, k: f64, omega_rad_s: f64) -> [[Quad; 2]; 2] {
        let s = &self.structure;
        let m = s.modal.mass_kg_per_m;
        let i_a = s.modal.inertia_kg_m2_per_m;
        let gamma = s.modal.omega_a_rad_s / s.modal.omega_h_rad_s;
        let b = self.config.width_m;
        let rho = self.config.air_density_kg_m3;
        let t = self.participation(omega_rad_s);
        let c = |x: f64| Complex64::new(x, 0.0);

        // M_eff = M_s + C_f T
        let ms = s.modal.mass_matrix(s.eccentricity);
        let mut meff = [
            [c(ms[(0, 0)]), c(ms[(0, 1)])],
            [c(ms[(1, 0)]), c(ms[(1, 1)])],
        ];
        if let Some(fi) = s.flap_inertia {
            let cf = fi.coupling_matrix(); // rows h, α; columns α̈_t, α̈_l
            for (r, row) in meff.iter_mut().enumerate() {
                for (col, e) in row.iter_mut().enumerate() {
                    *e += cf[(r, 0)] * t[0][col] + cf[(r, 1)] * t[1][col];
                }
            }
        }

        // Aerodynamic part: diag(B, B²) Q E
        let q = transfer_matrix(&self.derivatives_at(k), k);
        let e = [[c(1.0 / b), c(0.0)], [c(0.0), c(1.0)], t[0], t[1]]; // 4×2
        let row_scale = [b, b * b];
        let aero_factor = rho * b * b / (2.0 * k * k);
        let mut out = [[[c(0.0); 3]; 2]; 2];
        for r in 0..2 {
            for col in 0..2 {
                let mut qa = c(0.0);
                for (j, ej) in e.iter().enumerate() {
                    qa += q[r][j] * ej[col];
                }
                let p0 = -meff[r][col] - aero_factor * row_scale[r] * qa;
                out[r][col][2] = p0;
            }
        }
        out[0][0][1] = Complex64::new(0.0, 2.0 * m * s.modal.zeta_h);
        out[1][1][1] = Complex64::new(0.0, 2.0 * i_a * s.modal.zeta_a * gamma);
        out[0][0][0] = c(m);
        out[1][1][0] = c(i_a * gamma * gamma);
        out
    }

    /// The system matrix A'(K, X) of Eq 9.14 / A.4, with the flap phases evaluated at
    /// `omega_rad_s`.
    pub fn system_matrix(&self, k: f64, x: f64, omega_rad_s: f64) -> Matrix2<Complex64> {
        let e = self.entries(k, omega_rad_s);
        let ev = |q: &Quad| q[0] / (x * x) + q[1] / x + q[2];
        Matrix2::new(ev(&e[0][0]), ev(&e[0][1]), ev(&e[1][0]), ev(&e[1][1]))
    }

    /// The flutter mode shape h/(B α) at (K, X): the null vector of A' (from its first row).
    pub fn mode_shape(&self, k: f64, x: f64, omega_rad_s: f64) -> Complex64 {
        let a = self.system_matrix(k, x, omega_rad_s);
        -a[(0, 1)] / a[(0, 0)] / self.config.width_m
    }

    /// Coefficients (ascending powers of X, degree 4) of X⁴ det A'(K, X).
    pub fn determinant_polynomial(&self, k: f64, omega_rad_s: f64) -> [Complex64; 5] {
        let e = self.entries(k, omega_rad_s);
        let mul = |p: &Quad, q: &Quad| {
            let mut r = [Complex64::new(0.0, 0.0); 5];
            for i in 0..3 {
                for j in 0..3 {
                    r[i + j] += p[i] * q[j];
                }
            }
            r
        };
        let d = mul(&e[0][0], &e[1][1]);
        let o = mul(&e[0][1], &e[1][0]);
        let mut out = [Complex64::new(0.0, 0.0); 5];
        for i in 0..5 {
            out[i] = d[i] - o[i];
        }
        out
    }

    /// X_r(K) and X_i(K) with the flap phases evaluated at `omega_rad_s`.
    pub fn root_curves(&self, k: f64, omega_rad_s: f64) -> RootCurves {
        let p = self.determinant_polynomial(k, omega_rad_s);
        let re: Vec<f64> = p.iter().map(|c| c.re).collect();
        RootCurves {
            real_part_roots: positive_real_roots(&re),
            imaginary_part_roots: Self::imaginary_part_roots_of(&p),
        }
    }

    /// X_i(K) alone ([`Self::root_curves`]' `imaginary_part_roots`): the scan and its
    /// refinement trace these and test the real part by its residual, so they need not find
    /// the real part's roots.
    fn imaginary_part_roots(&self, k: f64, omega_rad_s: f64) -> Vec<f64> {
        Self::imaginary_part_roots_of(&self.determinant_polynomial(k, omega_rad_s))
    }

    fn imaginary_part_roots_of(p: &[Complex64; 5]) -> Vec<f64> {
        // Im p has a zero constant term (det of the stiffness part is real): divide by X.
        let im: Vec<f64> = p[1..].iter().map(|c| c.im).collect();
        positive_real_roots(&im)
    }

    /// Re p(K, X) scaled by Σ|Re p_j| X^j: a dimensionless residual whose sign changes where
    /// X is also a root of the real part.
    fn real_residual(&self, k: f64, x: f64, omega_rad_s: f64) -> f64 {
        let p = self.determinant_polynomial(k, omega_rad_s);
        let (mut v, mut s, mut xp) = (0.0, 0.0, 1.0);
        for c in p.iter() {
            v += c.re * xp;
            s += c.re.abs() * xp;
            xp *= x;
        }
        v / s
    }

    /// All crossings of X_r and X_i on the K grid with the phases evaluated at `omega_rad_s`
    /// (fixed during the scan), sorted by descending K.
    pub fn crossings_at(&self, omega_rad_s: f64) -> Vec<Crossing> {
        let cfg = &self.config;
        let n = cfg.k_points;
        let ratio = (cfg.k_min / cfg.k_max).ln();
        let kgrid: Vec<f64> = (0..n)
            .map(|j| cfg.k_max * (ratio * j as f64 / (n - 1) as f64).exp())
            .collect();
        let omega_h = self.structure.modal.omega_h_rad_s;
        let mut out = Vec::new();
        let mut prev: Option<(f64, Vec<f64>, Vec<f64>)> = None; // K, X_i roots, residuals
        for &k in &kgrid {
            let xi = self.imaginary_part_roots(k, omega_rad_s);
            let res: Vec<f64> = xi
                .iter()
                .map(|&x| self.real_residual(k, x, omega_rad_s))
                .collect();
            if let Some((k0, xi0, res0)) = &prev {
                for (j0, &x0) in xi0.iter().enumerate() {
                    // match the branch: nearest root at the new K
                    let Some((j1, &x1)) = xi
                        .iter()
                        .enumerate()
                        .min_by(|a, b| (a.1 - x0).abs().total_cmp(&(b.1 - x0).abs()))
                    else {
                        continue;
                    };
                    if (x1 - x0).abs() > 0.05 * x0.max(1e-3) {
                        continue; // branch ended or jumped
                    }
                    // and the new root's nearest old root must be this one
                    let back = xi0
                        .iter()
                        .enumerate()
                        .min_by(|a, b| (a.1 - x1).abs().total_cmp(&(b.1 - x1).abs()))
                        .map(|(j, _)| j);
                    if back != Some(j0) {
                        continue;
                    }
                    if res0[j0].signum() != res[j1].signum()
                        && let Some(c) = self.refine(*k0, k, x0, x1, omega_rad_s)
                    {
                        out.push(Crossing {
                            reduced_frequency: c.0,
                            x: c.1,
                            frequency_rad_s: c.1 * omega_h,
                            speed_mps: cfg.width_m * c.1 * omega_h / c.0,
                        });
                    }
                }
            }
            prev = Some((k, xi, res));
        }
        out.sort_by(|a, b| b.reduced_frequency.total_cmp(&a.reduced_frequency));
        out
    }

    /// Bisection in K between `ka` (root `xa`) and `kb` (root `xb`) on the residual along
    /// the traced X_i branch.
    fn refine(&self, ka: f64, kb: f64, xa: f64, xb: f64, w: f64) -> Option<(f64, f64)> {
        let branch = |k: f64, near: f64| -> Option<f64> {
            self.imaginary_part_roots(k, w)
                .into_iter()
                .min_by(|a, b| (a - near).abs().total_cmp(&(b - near).abs()))
        };
        let (mut ka, mut kb, mut xa, mut xb) = (ka, kb, xa, xb);
        let mut ra = self.real_residual(ka, xa, w);
        for _ in 0..80 {
            let km = 0.5 * (ka + kb);
            let guess = xa + (xb - xa) * (km - ka) / (kb - ka);
            let xm = branch(km, guess)?;
            let rm = self.real_residual(km, xm, w);
            if rm == 0.0 {
                return Some((km, xm));
            }
            if rm.signum() == ra.signum() {
                ka = km;
                xa = xm;
                ra = rm;
            } else {
                kb = km;
                xb = xm;
            }
            if (kb - ka).abs() < 1e-13 * ka {
                break;
            }
        }
        Some((0.5 * (ka + kb), 0.5 * (xa + xb)))
    }

    /// Solve for the flutter point. Fixed phases: one scan. Delays: fixed-point iteration of
    /// the flutter frequency that sets φ = ω τ, starting at ω_α, until the phase changes less
    /// than `phase_tolerance_deg`.
    pub fn solve(&self) -> Result<FlutterResult, FlutterError> {
        self.config.validate()?;
        let delay = self.control.is_some_and(|c| c.has_delay());
        let mut omega = self.structure.modal.omega_a_rad_s;
        let mut iterations = 0;
        let mut crossings = self.crossings_at(omega);
        if delay {
            loop {
                iterations += 1;
                let Some(first) = crossings.first() else {
                    break;
                };
                let new_omega = first.frequency_rad_s;
                let dphi = self.max_phase_change_deg(omega, new_omega);
                omega = new_omega;
                crossings = self.crossings_at(omega);
                if dphi < self.config.phase_tolerance_deg {
                    break;
                }
                if iterations >= self.config.max_phase_iterations {
                    return Err(FlutterError::PhaseNotConverged {
                        iterations,
                        last_change_deg: dphi,
                    });
                }
            }
        }
        let first = crossings.first().copied();
        let omega_phase = first.map_or(omega, |c| c.frequency_rad_s);
        let phase =
            |l: Option<crate::control::FlapLaw>| l.map(|l| l.phase_rad(omega_phase).to_degrees());
        Ok(FlutterResult {
            method: Method::Theodorsen,
            flutter_speed_mps: first.map(|c| c.speed_mps),
            flutter_frequency_rad_s: first.map(|c| c.frequency_rad_s),
            reduced_frequency: first.map(|c| c.reduced_frequency),
            phase_leading_deg: self.control.and_then(|c| phase(c.leading)),
            phase_trailing_deg: self.control.and_then(|c| phase(c.trailing)),
            phase_iterations: iterations,
            crossings,
        })
    }

    fn max_phase_change_deg(&self, w0: f64, w1: f64) -> f64 {
        let Some(c) = self.control else { return 0.0 };
        [c.leading, c.trailing]
            .into_iter()
            .flatten()
            .map(|l| (l.phase_rad(w1) - l.phase_rad(w0)).abs().to_degrees())
            .fold(0.0, f64::max)
    }
}

/// Positive real roots of the real polynomial with ascending coefficients `c`, ascending.
/// The roots (a cubic's in closed form, [`cubic_roots`]; otherwise companion-matrix
/// eigenvalues, nalgebra) are kept when their imaginary part is negligible, then polished by
/// Newton's method.
pub fn positive_real_roots(c: &[f64]) -> Vec<f64> {
    // trim vanishing leading coefficients
    let scale = c.iter().fold(0.0_f64, |a, &b| a.max(b.abs()));
    if scale == 0.0 {
        return Vec::new();
    }
    let mut deg = c.len() - 1;
    while deg > 0 && c[deg].abs() <= 1e-14 * scale {
        deg -= 1;
    }
    let lead = c[deg];
    let monic: Vec<f64> = c[..deg].iter().map(|&x| x / lead).collect();
    let roots: Vec<Complex64> = match deg {
        0 => Vec::new(),
        1 => vec![Complex64::new(-monic[0], 0.0)],
        2 => {
            let m = Matrix2::new(0.0, -monic[0], 1.0, -monic[1]);
            m.complex_eigenvalues().iter().copied().collect()
        }
        3 => cubic_roots(monic[0], monic[1], monic[2]).to_vec(),
        _ => {
            let mut m = Matrix4::zeros();
            for i in 1..4 {
                m[(i, i - 1)] = 1.0;
            }
            for i in 0..4 {
                m[(i, 3)] = -monic.get(i).copied().unwrap_or(0.0);
            }
            if deg > 4 {
                return Vec::new(); // not needed here
            }
            m.complex_eigenvalues().iter().copied().collect()
        }
    };
    let eval = |x: f64| {
        let (mut v, mut d) = (0.0, 0.0);
        for &a in c[..=deg].iter().rev() {
            d = d * x + v;
            v = v * x + a;
        }
        (v, d)
    };
    let mut out: Vec<f64> = roots
        .into_iter()
        .filter(|r| r.re > 0.0 && r.im.abs() <= 1e-7 * r.norm().max(1e-12))
        .map(|r| {
            let mut x = r.re;
            for _ in 0..4 {
                let (v, d) = eval(x);
                if d == 0.0 {
                    break;
                }
                let nx = x - v / d;
                if !nx.is_finite() || nx <= 0.0 {
                    break;
                }
                x = nx;
            }
            x
        })
        .collect();
    out.sort_by(f64::total_cmp);
    out
}

/// The three roots of the monic cubic x³ + a2 x² + a1 x + a0 in closed form (Numerical
/// Recipes §5.6: the trigonometric form for three real roots, otherwise one real root and a
/// complex pair, whose imaginary part goes to 0 at a double root as the companion matrix's
/// eigenvalues do). About 30× cheaper than the 3 × 3 companion matrix's Schur form; the
/// caller polishes the real roots by Newton's method.
pub fn cubic_roots(a0: f64, a1: f64, a2: f64) -> [Complex64; 3] {
    let q = (a2 * a2 - 3.0 * a1) / 9.0;
    let r = (2.0 * a2 * a2 * a2 - 9.0 * a2 * a1 + 27.0 * a0) / 54.0;
    let shift = a2 / 3.0;
    let q3 = q * q * q;
    if r * r < q3 {
        let theta = (r / q3.sqrt()).clamp(-1.0, 1.0).acos();
        let m = -2.0 * q.sqrt();
        let tau = std::f64::consts::TAU;
        [theta, theta + tau, theta - tau].map(|t| Complex64::new(m * (t / 3.0).cos() - shift, 0.0))
    } else {
        let a = -r.signum() * (r.abs() + (r * r - q3).sqrt()).cbrt();
        let b = if a == 0.0 { 0.0 } else { q / a };
        let re = -0.5 * (a + b) - shift;
        let im = 0.5 * 3f64.sqrt() * (a - b);
        [
            Complex64::new(a + b - shift, 0.0),
            Complex64::new(re, im),
            Complex64::new(re, -im),
        ]
    }
}
