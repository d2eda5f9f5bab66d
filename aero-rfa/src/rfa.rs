//! Roger-type rational function approximation of the aerodynamic transfer matrix and its
//! time-domain realization as lag states.
//!
//! Q(p) ≈ A0 + A1 p + A2 p² + Σ_j A_{3+j} p / (p + γ_j),  p = iK = iBω/U.
//!
//! In time, with q = [h/B, α, α_t, α_l] and the local wind speed U of a section, the loads per
//! unit span are
//!
//!   [L/(q_d B), M/(q_d B²)] = A0 q + A1 (B/U) q̇ + A2 (B/U)² q̈ + Σ_j U_j y_j,   q_d = ½ρU²
//!
//! with each lag matrix factored as A_{3+j} = U_j V_j (U_j 2 × r, V_j r × 4) and r lag states
//! y_j per pole obeying ẏ_j = V_j q̇ − (U/B) γ_j y_j ([`LagRealization`]). A matrix commutes
//! with the scalar filter p/(p + γ_j), so this is the transfer function of the form with one
//! lag vector x_j ∈ R⁴ per pole (ẋ_j = q̇ − (U/B) γ_j x_j, loads Σ_j A_{3+j} x_j; y_j = V_j x_j)
//! with r ≤ 2 states per pole instead of 4: r = 2 keeps the lagged lift and moment
//! (U_j = I, V_j = A_{3+j}); r = 1 when every lag matrix has rank one (the flat plate: its
//! circulatory moment is its circulatory lift times an arm).

use crate::derivatives::{DerivativeSet, N_MOTION, transfer_matrix};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A 2×4 real coefficient matrix: rows lift, moment; columns h/B, α, α_t, α_l.
pub type Coeff = [[f64; N_MOTION]; 2];

/// A Roger approximation: poles γ_j (dimensionless, in units of K) and coefficient matrices.
/// Built by [`RogerRfa::new`] (which checks the poles) or by a fit ([`fit_roger`]); read by
/// its accessors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RogerRfa {
    /// Lag poles γ_j > 0 in reduced-frequency units (K = Bω/U).
    poles: Vec<f64>,
    /// A0 (stiffness), A1 (damping), A2 (apparent mass).
    a0: Coeff,
    a1: Coeff,
    a2: Coeff,
    /// One matrix per pole.
    lags: Vec<Coeff>,
}

impl RogerRfa {
    /// An approximation from its poles and matrices: A0 (stiffness), A1 (damping), A2
    /// (apparent mass) and one lag matrix per pole. Every pole must be finite and > 0.
    pub fn new(
        poles: Vec<f64>,
        a0: Coeff,
        a1: Coeff,
        a2: Coeff,
        lags: Vec<Coeff>,
    ) -> Result<Self, RfaError> {
        if let Some((index, &value)) = poles
            .iter()
            .enumerate()
            .find(|(_, g)| !(g.is_finite() && **g > 0.0))
        {
            return Err(RfaError::BadPole { index, value });
        }
        if lags.len() != poles.len() {
            return Err(RfaError::LagCount {
                lags: lags.len(),
                poles: poles.len(),
            });
        }
        Ok(Self {
            poles,
            a0,
            a1,
            a2,
            lags,
        })
    }

    /// The lag poles γ_j (> 0, units of K).
    pub fn poles(&self) -> &[f64] {
        &self.poles
    }

    /// A0, the quasi-static stiffness.
    pub fn a0(&self) -> &Coeff {
        &self.a0
    }

    /// A1, the quasi-static damping.
    pub fn a1(&self) -> &Coeff {
        &self.a1
    }

    /// A2, the apparent mass (the one term that does not vanish with U).
    pub fn a2(&self) -> &Coeff {
        &self.a2
    }

    /// The lag matrices A_{3+j}, one per pole.
    pub fn lags(&self) -> &[Coeff] {
        &self.lags
    }

    /// self += scale · d, element by element. `d` must have the same poles.
    pub fn add_scaled(&mut self, d: &RogerRfa, scale: f64) -> Result<(), RfaError> {
        if d.poles != self.poles {
            return Err(RfaError::PoleMismatch);
        }
        let dst = [&mut self.a0, &mut self.a1, &mut self.a2]
            .into_iter()
            .chain(self.lags.iter_mut());
        let src = [&d.a0, &d.a1, &d.a2].into_iter().chain(d.lags.iter());
        for (m, dm) in dst.zip(src) {
            for (row, drow) in m.iter_mut().zip(dm) {
                for (v, dv) in row.iter_mut().zip(drow) {
                    *v += scale * dv;
                }
            }
        }
        Ok(())
    }

    /// Scale the lift row of every matrix by `lift` and the moment row by `moment`.
    pub fn scale_rows(&mut self, lift: f64, moment: f64) {
        let mats = [&mut self.a0, &mut self.a1, &mut self.a2]
            .into_iter()
            .chain(self.lags.iter_mut());
        for m in mats {
            m[0].iter_mut().for_each(|v| *v *= lift);
            m[1].iter_mut().for_each(|v| *v *= moment);
        }
    }

    /// The time-domain realization with the fewest lag states the lag matrices allow.
    pub fn realize(&self) -> LagRealization {
        LagRealization::new(self)
    }
}

/// A lag matrix is taken as rank one, u vᵀ, when it deviates from u vᵀ by at most this much
/// of its largest element (a product u vᵀ evaluated in floating point is within a few units
/// in the last place).
const RANK_ONE_TOL: f64 = 1e-13;

/// The time-domain realization of a [`RogerRfa`] (module docs): r lag states per pole, the
/// same r for every pole, r = the largest rank of the lag matrices (0, 1 or 2).
#[derive(Debug, Clone, PartialEq)]
pub struct LagRealization {
    poles: Vec<f64>,
    rank: usize,
    a0: Coeff,
    a1: Coeff,
    a2: Coeff,
    /// U_j (a column) per pole when r = 1; U_j = I when r = 2.
    outputs: Vec<[f64; 2]>,
    /// V_j per pole: rows `..r` used.
    inputs: Vec<Coeff>,
}

/// u, v with `a` = u vᵀ when `a` has rank at most one (u = 0 for a zero matrix): v is the row
/// with the largest element and u's entry for it is 1.
fn rank_one(a: &Coeff) -> Option<([f64; 2], [f64; N_MOTION])> {
    let max = |row: &[f64; N_MOTION]| row.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let (m0, m1) = (max(&a[0]), max(&a[1]));
    if m0.max(m1) == 0.0 {
        return Some(([0.0; 2], [0.0; N_MOTION]));
    }
    let p = usize::from(m1 > m0);
    let v = a[p];
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let ratio = a[1 - p].iter().zip(&v).map(|(x, y)| x * y).sum::<f64>() / vv;
    let worst = a[1 - p]
        .iter()
        .zip(&v)
        .fold(0.0_f64, |w, (x, y)| w.max((x - ratio * y).abs()));
    (worst.is_finite() && worst <= RANK_ONE_TOL * m0.max(m1)).then(|| {
        let mut u = [ratio; 2];
        u[p] = 1.0;
        (u, v)
    })
}

impl LagRealization {
    fn new(rfa: &RogerRfa) -> Self {
        let factors: Option<Vec<_>> = rfa.lags.iter().map(rank_one).collect();
        let zero = rfa
            .lags
            .iter()
            .all(|a| a.iter().flatten().all(|&v| v == 0.0));
        let (rank, outputs, inputs) = match factors {
            _ if zero => (0, Vec::new(), Vec::new()),
            Some(f) => (
                1,
                f.iter().map(|(u, _)| *u).collect(),
                f.iter().map(|(_, v)| [*v, [0.0; N_MOTION]]).collect(),
            ),
            None => (2, Vec::new(), rfa.lags.clone()),
        };
        Self {
            poles: rfa.poles.clone(),
            rank,
            a0: rfa.a0,
            a1: rfa.a1,
            a2: rfa.a2,
            outputs,
            inputs,
        }
    }

    /// Lag states per pole, r.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Number of lag states of one section: r per pole.
    pub fn n_lag_states(&self) -> usize {
        self.poles.len() * self.rank
    }

    /// The lag states of the four-per-pole form (`x[j*4 + i]`, module docs) in this one:
    /// y_j = V_j x_j.
    pub fn lag_states_of(&self, x: &[f64]) -> Vec<f64> {
        let r = self.rank;
        let mut y = vec![0.0; self.n_lag_states()];
        for (j, v) in self.inputs.iter().enumerate() {
            let xj = &x[j * N_MOTION..(j + 1) * N_MOTION];
            for k in 0..r {
                y[j * r + k] = v[k].iter().zip(xj).map(|(a, b)| a * b).sum();
            }
        }
        y
    }

    /// Non-dimensional loads [L/(q_d B), M/(q_d B²)] of one section.
    ///
    /// `q`, `qd`, `qdd`: motion [h/B, α, α_t, α_l] and its first two time derivatives;
    /// `lag`: the section's lag states, pole-major (`lag[j*r + k]`); `u`: local wind, m/s;
    /// `b`: full width B, m.
    #[inline]
    pub fn loads(
        &self,
        u: f64,
        b: f64,
        q: &[f64; N_MOTION],
        qd: &[f64; N_MOTION],
        qdd: &[f64; N_MOTION],
        lag: &[f64],
    ) -> [f64; 2] {
        // This is on the hot path of every right-hand side: with the pole count and the rank
        // constants the loops unroll and lose their bounds checks (the same sums, the same
        // bits).
        let s1 = b / u;
        match (self.poles.len(), self.rank) {
            (1, 1) => self.loads_n::<1, 1>(s1, q, qd, qdd, lag),
            (2, 1) => self.loads_n::<2, 1>(s1, q, qd, qdd, lag),
            (3, 1) => self.loads_n::<3, 1>(s1, q, qd, qdd, lag),
            (4, 1) => self.loads_n::<4, 1>(s1, q, qd, qdd, lag),
            (1, 2) => self.loads_n::<1, 2>(s1, q, qd, qdd, lag),
            (2, 2) => self.loads_n::<2, 2>(s1, q, qd, qdd, lag),
            (3, 2) => self.loads_n::<3, 2>(s1, q, qd, qdd, lag),
            (4, 2) => self.loads_n::<4, 2>(s1, q, qd, qdd, lag),
            _ => self.loads_any(s1, q, qd, qdd, &self.outputs, self.rank, lag),
        }
    }

    #[inline(always)]
    fn loads_n<const NP: usize, const R: usize>(
        &self,
        s1: f64,
        q: &[f64; N_MOTION],
        qd: &[f64; N_MOTION],
        qdd: &[f64; N_MOTION],
        lag: &[f64],
    ) -> [f64; 2] {
        let outputs: &[[f64; 2]] = if R == 1 { &self.outputs[..NP] } else { &[] };
        self.loads_any(s1, q, qd, qdd, outputs, R, &lag[..NP * R])
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn loads_any(
        &self,
        s1: f64,
        q: &[f64; N_MOTION],
        qd: &[f64; N_MOTION],
        qdd: &[f64; N_MOTION],
        outputs: &[[f64; 2]],
        rank: usize,
        lag: &[f64],
    ) -> [f64; 2] {
        let s2 = s1 * s1;
        let mut out = [0.0; 2];
        for (r, o) in out.iter_mut().enumerate() {
            let motion = pairs(std::array::from_fn(|i| {
                self.a0[r][i] * q[i] + self.a1[r][i] * s1 * qd[i] + self.a2[r][i] * s2 * qdd[i]
            }));
            let lags = match rank {
                1 => outputs
                    .iter()
                    .zip(lag)
                    .fold(0.0, |acc, (u, y)| acc + u[r] * y),
                2 => lag.chunks_exact(2).fold(0.0, |acc, y| acc + y[r]),
                _ => 0.0,
            };
            *o = motion + lags;
        }
        out
    }

    /// Lag-state derivatives ẏ_j = V_j q̇ − (U/B) γ_j y_j, written into `dlag`.
    #[inline]
    pub fn lag_derivatives(
        &self,
        u: f64,
        b: f64,
        qd: &[f64; N_MOTION],
        lag: &[f64],
        dlag: &mut [f64],
    ) {
        let (ub, p, v) = (u / b, &self.poles, &self.inputs);
        match (p.len(), self.rank) {
            (1, 1) => lag_derivatives_n::<1, 1>(p, v, ub, qd, lag, dlag),
            (2, 1) => lag_derivatives_n::<2, 1>(p, v, ub, qd, lag, dlag),
            (3, 1) => lag_derivatives_n::<3, 1>(p, v, ub, qd, lag, dlag),
            (4, 1) => lag_derivatives_n::<4, 1>(p, v, ub, qd, lag, dlag),
            (1, 2) => lag_derivatives_n::<1, 2>(p, v, ub, qd, lag, dlag),
            (2, 2) => lag_derivatives_n::<2, 2>(p, v, ub, qd, lag, dlag),
            (3, 2) => lag_derivatives_n::<3, 2>(p, v, ub, qd, lag, dlag),
            (4, 2) => lag_derivatives_n::<4, 2>(p, v, ub, qd, lag, dlag),
            _ => lag_derivatives_any(p, v, self.rank, ub, qd, lag, dlag),
        }
    }
}

/// The four motion columns' terms summed pairwise, not in one running sum (a longer chain of
/// dependent adds).
#[inline(always)]
fn pairs(t: [f64; N_MOTION]) -> f64 {
    (t[0] + t[1]) + (t[2] + t[3])
}

/// [`LagRealization::lag_derivatives`] with `NP` poles of rank `R` (loops of constant
/// length).
#[inline(always)]
fn lag_derivatives_n<const NP: usize, const R: usize>(
    poles: &[f64],
    inputs: &[Coeff],
    ub: f64,
    qd: &[f64; N_MOTION],
    lag: &[f64],
    dlag: &mut [f64],
) {
    let poles: &[f64; NP] = poles.try_into().expect("NP poles");
    let inputs: &[Coeff; NP] = inputs.try_into().expect("one V per pole");
    lag_derivatives_any(
        poles,
        inputs,
        R,
        ub,
        qd,
        &lag[..NP * R],
        &mut dlag[..NP * R],
    );
}

#[inline(always)]
fn lag_derivatives_any(
    poles: &[f64],
    inputs: &[Coeff],
    rank: usize,
    ub: f64,
    qd: &[f64; N_MOTION],
    lag: &[f64],
    dlag: &mut [f64],
) {
    if rank == 0 {
        return;
    }
    for ((g, v), (d, y)) in poles
        .iter()
        .zip(inputs)
        .zip(dlag.chunks_exact_mut(rank).zip(lag.chunks_exact(rank)))
    {
        for k in 0..rank {
            d[k] = pairs(std::array::from_fn(|i| v[k][i] * qd[i])) - ub * g * y[k];
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Evaluation and least-squares fitting
// ---------------------------------------------------------------------------------------------

/// The complex 2×4 transfer matrix Q(iK) (rows lift, moment; columns h/B, α, α_t, α_l).
pub type TransferMatrix = [[Complex64; N_MOTION]; 2];

/// Errors of the RFA fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RfaError {
    /// The reduced-frequency grid is not usable.
    #[error("invalid K grid: {0}")]
    BadGrid(String),
    /// A pole is not finite and > 0.
    #[error("pole {index} is {value} (poles must be finite and > 0)")]
    BadPole {
        /// Which pole.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Not one lag matrix per pole.
    #[error("{lags} lag matrices for {poles} poles (one per pole)")]
    LagCount {
        /// Lag matrices given.
        lags: usize,
        /// Poles given.
        poles: usize,
    },
    /// Two approximations of different poles were added.
    #[error("the two approximations have different poles")]
    PoleMismatch,
    /// Too few K points for the unknowns.
    #[error("{rows} real equations cannot determine {unknowns} coefficients per element")]
    TooFewPoints {
        /// Real equations per element.
        rows: usize,
        /// Unknown coefficients per element.
        unknowns: usize,
    },
    /// The least-squares solve failed.
    #[error("the least-squares problem could not be solved: {0}")]
    Solve(String),
}

impl RogerRfa {
    /// The approximation's Q(iK) = A0 + A1 p + A2 p² + Σ_j A_{3+j} p/(p + γ_j), p = iK.
    pub fn evaluate(&self, k: f64) -> TransferMatrix {
        let p = Complex64::new(0.0, k);
        let mut q = [[Complex64::new(0.0, 0.0); N_MOTION]; 2];
        for r in 0..2 {
            for c in 0..N_MOTION {
                let mut v = self.a0[r][c] + self.a1[r][c] * p + self.a2[r][c] * p * p;
                for (g, a) in self.poles.iter().zip(&self.lags) {
                    v += a[r][c] * p / (p + g);
                }
                q[r][c] = v;
            }
        }
        q
    }
}

/// How the data points of one element are weighted in the least squares.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum KWeighting {
    /// Every K point counts the same (absolute error; the natural choice for a fit judged
    /// relative to the element's peak).
    #[default]
    Uniform,
    /// Weight 1/max(|Q(K)|, floor · peak): relative error, with a floor as a fraction of the
    /// element's peak magnitude to keep near-zero values from dominating.
    Relative {
        /// The floor, a fraction of the element's peak magnitude.
        floor: f64,
    },
}

/// The reduced-frequency grid and weighting of a fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RfaFitOptions {
    /// Smallest reduced frequency K = Bω/U of the grid, – (> 0).
    pub k_min: f64,
    /// Largest reduced frequency, –.
    pub k_max: f64,
    /// Number of K points, logarithmically spaced.
    pub n_k: usize,
    /// How the K points are weighted.
    #[serde(default)]
    pub weighting: KWeighting,
}

impl RfaFitOptions {
    /// A grid covering U_red = 2π/K from `u_red_min` to `u_red_max`.
    pub fn for_u_red(u_red_min: f64, u_red_max: f64, n_k: usize) -> Self {
        let two_pi = 2.0 * std::f64::consts::PI;
        Self {
            k_min: two_pi / u_red_max,
            k_max: two_pi / u_red_min,
            n_k,
            weighting: KWeighting::Uniform,
        }
    }

    /// The K points (log spaced from k_min to k_max).
    pub fn grid(&self) -> Result<Vec<f64>, RfaError> {
        if !(self.k_min > 0.0 && self.k_max > self.k_min && self.k_max.is_finite()) {
            return Err(RfaError::BadGrid(format!(
                "need 0 < k_min < k_max, got {} .. {}",
                self.k_min, self.k_max
            )));
        }
        if self.n_k < 2 {
            return Err(RfaError::BadGrid(format!(
                "need n_k >= 2, got {}",
                self.n_k
            )));
        }
        let (a, b) = (self.k_min.ln(), self.k_max.ln());
        Ok((0..self.n_k)
            .map(|i| (a + (b - a) * i as f64 / (self.n_k - 1) as f64).exp())
            .collect())
    }
}

/// Transfer-matrix samples of a derivative set on a K grid.
#[derive(Debug, Clone, PartialEq)]
pub struct RfaData {
    /// The K grid, –.
    pub k: Vec<f64>,
    /// Q(iK) at each K.
    pub q: Vec<TransferMatrix>,
}

impl RfaData {
    /// Sample `set` through [`transfer_matrix`] at the grid of `opts`.
    pub fn sample(set: &dyn DerivativeSet, opts: &RfaFitOptions) -> Result<Self, RfaError> {
        let k = opts.grid()?;
        let q = k.iter().map(|&k| transfer_matrix(&set.at(k), k)).collect();
        Ok(Self { k, q })
    }

    /// Peak magnitude of each element over the samples.
    pub fn peaks(&self) -> [[f64; N_MOTION]; 2] {
        let mut p = [[0.0; N_MOTION]; 2];
        for q in &self.q {
            for r in 0..2 {
                for c in 0..N_MOTION {
                    p[r][c] = f64::max(p[r][c], q[r][c].norm());
                }
            }
        }
        p
    }
}

/// Fit error of one element, relative to its peak magnitude over the fitting range.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ElementError {
    /// max |Q_fit − Q| over the grid / peak |Q|.
    pub max_rel: f64,
    /// RMS |Q_fit − Q| over the grid / peak |Q|.
    pub rms_rel: f64,
    /// Peak |Q| over the grid (if 0, the errors above are absolute).
    pub peak: f64,
}

/// Errors of a Roger fit per element (rows lift, moment; columns h/B, α, α_t, α_l).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FitReport {
    /// The error of each element (rows lift, moment; columns h/B, α, α_t, α_l).
    pub elements: [[ElementError; N_MOTION]; 2],
    /// Number of K points.
    pub n_k: usize,
    /// Smallest K of the grid, –.
    pub k_min: f64,
    /// Largest K of the grid, –.
    pub k_max: f64,
}

impl FitReport {
    /// Compare `rfa` with the samples.
    pub fn compare(rfa: &RogerRfa, data: &RfaData) -> Self {
        let peaks = data.peaks();
        let mut max = [[0.0_f64; N_MOTION]; 2];
        let mut ss = [[0.0_f64; N_MOTION]; 2];
        for (&k, q) in data.k.iter().zip(&data.q) {
            let f = rfa.evaluate(k);
            for r in 0..2 {
                for c in 0..N_MOTION {
                    let e = (f[r][c] - q[r][c]).norm();
                    max[r][c] = max[r][c].max(e);
                    ss[r][c] += e * e;
                }
            }
        }
        let n = data.k.len().max(1) as f64;
        let mut elements = [[ElementError::default(); N_MOTION]; 2];
        for r in 0..2 {
            for c in 0..N_MOTION {
                let peak = peaks[r][c];
                let scale = if peak > 0.0 { peak } else { 1.0 };
                elements[r][c] = ElementError {
                    max_rel: max[r][c] / scale,
                    rms_rel: (ss[r][c] / n).sqrt() / scale,
                    peak,
                };
            }
        }
        Self {
            elements,
            n_k: data.k.len(),
            k_min: data.k.first().copied().unwrap_or(0.0),
            k_max: data.k.last().copied().unwrap_or(0.0),
        }
    }

    /// The largest `max_rel` of all elements.
    pub fn worst_max_rel(&self) -> f64 {
        self.elements
            .iter()
            .flatten()
            .fold(0.0, |m, e| m.max(e.max_rel))
    }

    /// The largest `rms_rel` of all elements.
    pub fn worst_rms_rel(&self) -> f64 {
        self.elements
            .iter()
            .flatten()
            .fold(0.0, |m, e| m.max(e.rms_rel))
    }
}

fn check_poles(poles: &[f64]) -> Result<(), RfaError> {
    for (index, &value) in poles.iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(RfaError::BadPole { index, value });
        }
    }
    Ok(())
}

/// Least-squares Roger fit with given poles γ_j (reduced-frequency units, K = Bω/U).
///
/// Per element, the real unknowns [A0, A1, A2, A_{3+j}] are fitted to the complex samples:
/// Re Q = A0 − A2 K² + Σ A_{3+j} K²/(K² + γ_j²), Im Q = A1 K + Σ A_{3+j} γ_j K/(K² + γ_j²),
/// each K point weighted per `weighting`. Solved by SVD (columns normalized).
pub fn fit_roger(
    data: &RfaData,
    poles: &[f64],
    weighting: KWeighting,
) -> Result<(RogerRfa, FitReport), RfaError> {
    check_poles(poles)?;
    let nk = data.k.len();
    let nu = 3 + poles.len();
    if 2 * nk < nu {
        return Err(RfaError::TooFewPoints {
            rows: 2 * nk,
            unknowns: nu,
        });
    }
    // Shared design matrix (unweighted).
    let mut x = DMatrix::zeros(2 * nk, nu);
    for (i, &k) in data.k.iter().enumerate() {
        let k2 = k * k;
        x[(2 * i, 0)] = 1.0;
        x[(2 * i, 2)] = -k2;
        x[(2 * i + 1, 1)] = k;
        for (j, &g) in poles.iter().enumerate() {
            let d = k2 + g * g;
            x[(2 * i, 3 + j)] = k2 / d;
            x[(2 * i + 1, 3 + j)] = g * k / d;
        }
    }
    let peaks = data.peaks();
    let mut rfa = RogerRfa {
        poles: poles.to_vec(),
        a0: [[0.0; N_MOTION]; 2],
        a1: [[0.0; N_MOTION]; 2],
        a2: [[0.0; N_MOTION]; 2],
        lags: vec![[[0.0; N_MOTION]; 2]; poles.len()],
    };
    for r in 0..2 {
        for c in 0..N_MOTION {
            let mut xw = x.clone();
            let mut y = DVector::zeros(2 * nk);
            for (i, q) in data.q.iter().enumerate() {
                let v = q[r][c];
                let w = match weighting {
                    KWeighting::Uniform => 1.0,
                    KWeighting::Relative { floor } => {
                        1.0 / v.norm().max(floor * peaks[r][c]).max(f64::MIN_POSITIVE)
                    }
                };
                y[2 * i] = w * v.re;
                y[2 * i + 1] = w * v.im;
                for col in 0..nu {
                    xw[(2 * i, col)] *= w;
                    xw[(2 * i + 1, col)] *= w;
                }
            }
            // Column normalization for conditioning.
            let norms: Vec<f64> = (0..nu)
                .map(|col| xw.column(col).norm().max(f64::MIN_POSITIVE))
                .collect();
            for (col, n) in norms.iter().enumerate() {
                xw.column_mut(col).scale_mut(1.0 / n);
            }
            let svd = xw.svd(true, true);
            let eps = 1e-13 * svd.singular_values.max();
            let sol = svd
                .solve(&y, eps)
                .map_err(|e| RfaError::Solve(e.to_string()))?;
            let coef: Vec<f64> = (0..nu).map(|col| sol[col] / norms[col]).collect();
            if coef.iter().any(|v| !v.is_finite()) {
                return Err(RfaError::Solve("non-finite coefficients".into()));
            }
            rfa.a0[r][c] = coef[0];
            rfa.a1[r][c] = coef[1];
            rfa.a2[r][c] = coef[2];
            for j in 0..poles.len() {
                rfa.lags[j][r][c] = coef[3 + j];
            }
        }
    }
    let report = FitReport::compare(&rfa, data);
    Ok((rfa, report))
}

/// Sample `set` on the grid of `opts` and fit with the given poles.
pub fn fit_set(
    set: &dyn DerivativeSet,
    poles: &[f64],
    opts: &RfaFitOptions,
) -> Result<(RogerRfa, FitReport), RfaError> {
    let data = RfaData::sample(set, opts)?;
    fit_roger(&data, poles, opts.weighting)
}

/// Options of the pole search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoleSearch {
    /// Maximum number of Nelder–Mead iterations.
    pub max_iter: usize,
    /// Stop when the objective's spread over the simplex falls below this (relative).
    pub tol: f64,
}

impl Default for PoleSearch {
    fn default() -> Self {
        Self {
            max_iter: 400,
            tol: 1e-10,
        }
    }
}

/// Objective of the pole search: the mean over elements of the squared RMS relative error.
fn objective(data: &RfaData, log_poles: &[f64], weighting: KWeighting) -> f64 {
    let poles: Vec<f64> = log_poles.iter().map(|l| l.exp()).collect();
    match fit_roger(data, &poles, weighting) {
        Ok((_, rep)) => {
            rep.elements
                .iter()
                .flatten()
                .map(|e| e.rms_rel * e.rms_rel)
                .sum::<f64>()
                / 8.0
        }
        Err(_) => f64::INFINITY,
    }
}

/// Roger fit with optimized poles: a Nelder–Mead search on log γ_j starting from
/// `initial_poles`, each candidate solved by [`fit_roger`]. Minimizes the mean squared RMS
/// error relative to each element's peak.
pub fn fit_roger_optimized(
    data: &RfaData,
    initial_poles: &[f64],
    weighting: KWeighting,
    search: PoleSearch,
) -> Result<(RogerRfa, FitReport), RfaError> {
    check_poles(initial_poles)?;
    let n = initial_poles.len();
    if n == 0 {
        return fit_roger(data, initial_poles, weighting);
    }
    let x0: Vec<f64> = initial_poles.iter().map(|p| p.ln()).collect();
    let f = |x: &[f64]| objective(data, x, weighting);
    let best = nelder_mead(&f, &x0, 0.5, search);
    let poles: Vec<f64> = best.iter().map(|l| l.exp()).collect();
    fit_roger(data, &poles, weighting)
}

/// A plain Nelder–Mead minimizer (standard coefficients 1, 2, ½, ½).
fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, x0: &[f64], step: f64, search: PoleSearch) -> Vec<f64> {
    let n = x0.len();
    let mut simplex: Vec<Vec<f64>> = vec![x0.to_vec()];
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] += step;
        simplex.push(x);
    }
    let mut fv: Vec<f64> = simplex.iter().map(|x| f(x)).collect();
    for _ in 0..search.max_iter {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| fv[a].total_cmp(&fv[b]));
        simplex = idx.iter().map(|&i| simplex[i].clone()).collect();
        fv = idx.iter().map(|&i| fv[i]).collect();
        let (fbest, fworst) = (fv[0], fv[n]);
        if (fworst - fbest).abs() <= search.tol * (fbest.abs() + 1e-300) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|d| simplex[..n].iter().map(|x| x[d]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|d| centroid[d] + t * (simplex[n][d] - centroid[d]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < fv[0] {
            let xe = along(-2.0);
            let fe = f(&xe);
            if fe < fr {
                simplex[n] = xe;
                fv[n] = fe;
            } else {
                simplex[n] = xr;
                fv[n] = fr;
            }
        } else if fr < fv[n - 1] {
            simplex[n] = xr;
            fv[n] = fr;
        } else {
            let (xc, fc) = if fr < fv[n] {
                let xc = along(-0.5);
                let fc = f(&xc);
                (xc, fc)
            } else {
                let xc = along(0.5);
                let fc = f(&xc);
                (xc, fc)
            };
            if fc < fv[n].min(fr) {
                simplex[n] = xc;
                fv[n] = fc;
            } else {
                let best = simplex[0].clone();
                for i in 1..=n {
                    for (x, b) in simplex[i].iter_mut().zip(&best) {
                        *x = b + 0.5 * (*x - b);
                    }
                    fv[i] = f(&simplex[i]);
                }
            }
        }
    }
    let ib = (0..=n)
        .min_by(|&a, &b| fv[a].total_cmp(&fv[b]))
        .unwrap_or(0);
    simplex[ib].clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coeff(k: usize) -> Coeff {
        std::array::from_fn(|r| std::array::from_fn(|i| ((k * 8 + r * 4 + i) as f64).sin()))
    }

    /// A Roger form with `np` poles whose lag matrices have rank `rank` (0, 1 or 2).
    fn roger(np: usize, rank: usize) -> RogerRfa {
        let lag = |p: usize| -> Coeff {
            let a = coeff(3 + p);
            match rank {
                0 => [[0.0; N_MOTION]; 2],
                1 => [a[0], a[0].map(|v| -0.37 * (p as f64 + 1.0) * v)],
                _ => a,
            }
        };
        RogerRfa {
            poles: (0..np).map(|p| 0.2 + 0.3 * p as f64).collect(),
            a0: coeff(0),
            a1: coeff(1),
            a2: coeff(2),
            lags: (0..np).map(lag).collect(),
        }
    }

    /// `add_scaled` adds Q's of the same poles and refuses others; `scale_rows` scales Q's
    /// lift and moment rows.
    #[test]
    fn add_scaled_and_scale_rows_act_on_q() {
        let (a, b) = (roger(2, 2), roger(2, 1));
        let mut sum = a.clone();
        sum.add_scaled(&b, 0.5).unwrap();
        let mut rows = a.clone();
        rows.scale_rows(2.0, -3.0);
        for k in [0.1, 0.7, 3.0] {
            let (qa, qb, qs, qr) = (
                a.evaluate(k),
                b.evaluate(k),
                sum.evaluate(k),
                rows.evaluate(k),
            );
            for c in 0..N_MOTION {
                for r in 0..2 {
                    assert!((qs[r][c] - (qa[r][c] + 0.5 * qb[r][c])).norm() < 1e-12);
                }
                assert!((qr[0][c] - 2.0 * qa[0][c]).norm() < 1e-12);
                assert!((qr[1][c] + 3.0 * qa[1][c]).norm() < 1e-12);
            }
        }
        assert!(matches!(
            sum.add_scaled(&roger(3, 1), 1.0),
            Err(RfaError::PoleMismatch)
        ));
    }

    /// The rank is the largest of the lag matrices': rank-one matrices (also with a zero
    /// row or beside a zero matrix) give one state per pole, a single full-rank matrix two.
    #[test]
    fn rank_is_the_largest_lag_matrix_rank() {
        assert_eq!(roger(2, 2).realize().rank(), 2);
        assert_eq!(roger(2, 1).realize().rank(), 1);
        assert_eq!(roger(2, 0).realize().rank(), 0);
        assert_eq!(roger(2, 0).realize().n_lag_states(), 0);
        assert_eq!(roger(0, 2).realize().n_lag_states(), 0);
        let mut r = roger(3, 1);
        r.lags[1] = [[0.0; N_MOTION]; 2];
        r.lags[2][0] = [0.0; N_MOTION];
        assert_eq!(r.realize().rank(), 1);
        assert_eq!(r.realize().n_lag_states(), 3);
        r.lags[0][1][2] += 1e-6;
        assert_eq!(r.realize().rank(), 2);
        assert_eq!(r.realize().n_lag_states(), 6);
    }

    /// The kernels of constant pole count and rank give the bits of the general loop, and
    /// with y = V x they give the four-per-pole form's loads, Σ A x, and derivatives,
    /// V (q̇ − (U/B) γ x), to rounding: 1 to 6 poles, ranks 0 to 2.
    #[test]
    fn realization_matches_the_four_state_form() {
        let (u, b) = (7.3, 0.74);
        let q = [0.01, -0.02, 0.03, 0.015];
        let qd = [0.2, -0.1, 0.4, -0.3];
        let qdd = [0.0, 0.0, 2.0, -1.5];
        for rank in 0..=2 {
            for np in 1..=6 {
                let rfa = roger(np, rank);
                let real = rfa.realize();
                assert_eq!(real.rank(), rank);
                let x: Vec<f64> = (0..np * N_MOTION).map(|k| (k as f64 * 0.7).cos()).collect();
                let y = real.lag_states_of(&x);
                assert_eq!(y.len(), np * rank);
                let s1 = b / u;
                let general = real.loads_any(s1, &q, &qd, &qdd, &real.outputs, rank, &y);
                assert_eq!(real.loads(u, b, &q, &qd, &qdd, &y), general, "{np} poles");
                for r in 0..2 {
                    let mut plain = 0.0;
                    for i in 0..N_MOTION {
                        plain += rfa.a0[r][i] * q[i]
                            + rfa.a1[r][i] * s1 * qd[i]
                            + rfa.a2[r][i] * s1 * s1 * qdd[i];
                        for p in 0..np {
                            plain += rfa.lags[p][r][i] * x[p * N_MOTION + i];
                        }
                    }
                    assert!((plain - general[r]).abs() < 1e-13, "{np} poles, row {r}");
                }
                let (mut fast, mut any) = (vec![0.0; y.len()], vec![0.0; y.len()]);
                real.lag_derivatives(u, b, &qd, &y, &mut fast);
                lag_derivatives_any(&real.poles, &real.inputs, rank, u / b, &qd, &y, &mut any);
                assert_eq!(fast, any, "{np} poles");
                let dx: Vec<f64> = (0..x.len())
                    .map(|k| qd[k % N_MOTION] - u / b * rfa.poles[k / N_MOTION] * x[k])
                    .collect();
                for (d, want) in fast.iter().zip(real.lag_states_of(&dx)) {
                    assert!((d - want).abs() < 1e-14, "{np} poles, rank {rank}");
                }
            }
        }
    }
}
