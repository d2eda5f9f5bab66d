//! One run's 2-DOF state matrix (Eq 10.3–10.5) from its free decay after the release.
//!
//! The state is x = (h, α, ḣ, α̇) and A = [[0, I], [−K̄, −C̄]] (K̄ = M⁻¹K, C̄ = M⁻¹C: the
//! stiffness and damping "per unit mass" the seed calls K_mech, C_mech or K_mech − K_ae, …).
//! The seed fits the bottom rows of A with Matlab's `ssest` (a prediction-error method that
//! starts from a subspace estimate and keeps the best simulation fit). Here:
//!
//! 1. **equation error** (the start): least squares of q̈ = −K̄ q − C̄ q̇ over the window, with
//!    the rates from the seed's processing (differentiate, 3rd-order Butterworth W_n = 0.0742,
//!    zero phase; `analysis::filter::seed_rates`, applied twice for q̈);
//! 2. **output error** (the refinement, the seed's "focus on simulation"): Levenberg–Marquardt
//!    on the 8 entries of K̄ and C̄, the 4 initial conditions and the 2 position offsets, by
//!    simulating ẋ = A x exactly (x_{k+1} = e^{AΔt} x_k) against the measured h and α, each
//!    channel's residual scaled by its RMS over the window.
//!
//! The fit is reported as the seed's NRMSE fit, 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖) %, per channel.

use crate::{Context, Result, bail};
use nalgebra::{Complex, DMatrix, DVector, Matrix2, Matrix4, Vector4};
use serde::Serialize;

/// Number of free parameters of the output-error fit: K̄ (4), C̄ (4), x₀ (4), offsets (2).
const N_PARAMS: usize = 14;

/// Settings of one state-matrix fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Maximum Levenberg–Marquardt iterations.
    pub max_iterations: usize,
    /// Stop when the relative cost decrease of an accepted step is below this, –.
    pub tolerance: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            tolerance: 1e-10,
        }
    }
}

/// The identified state matrix of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StateMatrixFit {
    /// K̄ (rows h, α; columns h, α), 1/s² (mixed units: rad/m and m/rad off the diagonal).
    pub kbar: Matrix2<f64>,
    /// C̄, 1/s.
    pub cbar: Matrix2<f64>,
    /// The equation-error start, K̄.
    pub kbar_ls: Matrix2<f64>,
    /// The equation-error start, C̄.
    pub cbar_ls: Matrix2<f64>,
    /// Initial state (h, α, ḣ, α̇) at the window start.
    pub x0: [f64; 4],
    /// NRMSE fit of (h, α), %.
    pub fit_pct: [f64; 2],
    /// Levenberg–Marquardt iterations used.
    pub iterations: usize,
    /// The two modes sorted by frequency: (ω_d rad/s, ζ) of the lower (heave-like) and the
    /// higher (pitch-like) one.
    pub modes: [(f64, f64); 2],
}

/// The state matrix A = [[0, I], [−K̄, −C̄]].
pub fn state_matrix(kbar: &Matrix2<f64>, cbar: &Matrix2<f64>) -> Matrix4<f64> {
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = -kbar[(i, j)];
            a[(2 + i, 2 + j)] = -cbar[(i, j)];
        }
    }
    a
}

/// The modes of A sorted by damped frequency: (ω_d, ζ) with ω_n = |λ|, ζ = −Re λ / |λ|.
/// A real (overdamped or diverging) pair counts as frequency 0.
pub fn modes(kbar: &Matrix2<f64>, cbar: &Matrix2<f64>) -> [(f64, f64); 2] {
    let ev = state_matrix(kbar, cbar).complex_eigenvalues();
    let mut m: Vec<(f64, f64)> = ev
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| (l.im, -l.re / l.norm().max(1e-300)))
        .collect();
    m.sort_by(|a, b| a.0.total_cmp(&b.0));
    while m.len() < 2 {
        m.insert(0, (0.0, 1.0));
    }
    let n = m.len();
    [m[n - 2], m[n - 1]]
}

/// The two modes' eigenvalues s (Im s > 0, lower frequency first) and shape ratios: α/h of
/// the lower (heave-like) mode from the pitch row, h/α of the higher (pitch-like) mode from
/// the heave row of (s² I + s C̄ + K̄) φ = 0 (each the well-conditioned row for its mode).
pub fn mode_shapes(kbar: &Matrix2<f64>, cbar: &Matrix2<f64>) -> [(Complex<f64>, Complex<f64>); 2] {
    let mut ev: Vec<Complex<f64>> = state_matrix(kbar, cbar)
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|l| l.im > 0.0)
        .collect();
    ev.sort_by(|a, b| a.im.total_cmp(&b.im));
    let c = |v: f64| Complex::new(v, 0.0);
    let pick = |i: usize| ev.get(i).copied().unwrap_or(Complex::new(0.0, 0.0));
    let (s1, s2) = (pick(0), pick(ev.len().max(2) - 1));
    let r1 = -(s1 * c(cbar[(1, 0)]) + c(kbar[(1, 0)]))
        / (s1 * s1 + s1 * c(cbar[(1, 1)]) + c(kbar[(1, 1)]));
    let r2 = -(s2 * c(cbar[(0, 1)]) + c(kbar[(0, 1)]))
        / (s2 * s2 + s2 * c(cbar[(0, 0)]) + c(kbar[(0, 0)]));
    [(s1, r1), (s2, r2)]
}

/// Fit the state matrix to positions `h` (m) and `alpha` (rad) sampled every `dt_s` from
/// the window start, given their processed rates and accelerations for the start.
pub fn fit_state_matrix(
    dt_s: f64,
    q: [&[f64]; 2],
    q_dot: [&[f64]; 2],
    q_ddot: [&[f64]; 2],
    opts: &FitOptions,
) -> Result<StateMatrixFit> {
    let n = q[0].len();
    if n < 20 || q.iter().chain(&q_dot).chain(&q_ddot).any(|s| s.len() != n) {
        bail!("a state-matrix fit needs at least 20 samples of equal-length channels (got {n})");
    }
    let (kbar_ls, cbar_ls) = equation_error(q, q_dot, q_ddot)?;
    let scale = [rms(q[0]), rms(q[1])];
    if scale.iter().any(|s| !(*s > 0.0)) {
        bail!("a channel is constant over the identification window");
    }
    let mut p = DVector::zeros(N_PARAMS);
    for i in 0..2 {
        for j in 0..2 {
            p[2 * i + j] = kbar_ls[(i, j)];
            p[4 + 2 * i + j] = cbar_ls[(i, j)];
        }
    }
    p[8] = q[0][0];
    p[9] = q[1][0];
    p[10] = q_dot[0][0];
    p[11] = q_dot[1][0];
    let typical = typical_scales(&p, scale);
    let residual = |p: &DVector<f64>| output_residual(p, dt_s, q, scale);
    let (p, iterations) = levenberg_marquardt(&residual, p, &typical, opts)?;
    let (kbar, cbar) = unpack(&p);
    let sim = simulate(&p, dt_s, n);
    let fit_pct = [nrmse_fit(q[0], &sim[0]), nrmse_fit(q[1], &sim[1])];
    Ok(StateMatrixFit {
        kbar,
        cbar,
        kbar_ls,
        cbar_ls,
        x0: [p[8], p[9], p[10], p[11]],
        fit_pct,
        iterations,
        modes: modes(&kbar, &cbar),
    })
}

/// Least squares of q̈ = −K̄ q − C̄ q̇ (two rows, four regressors):
/// `analysis::sysid::fit_second_order`.
fn equation_error(
    q: [&[f64]; 2],
    q_dot: [&[f64]; 2],
    q_ddot: [&[f64]; 2],
) -> Result<(Matrix2<f64>, Matrix2<f64>)> {
    let f = analysis::sysid::fit_second_order(&q, &q_dot, &q_ddot)
        .context("equation-error least squares")?;
    let m2 = |m: &DMatrix<f64>| Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    Ok((m2(&f.kbar), m2(&f.cbar)))
}

fn unpack(p: &DVector<f64>) -> (Matrix2<f64>, Matrix2<f64>) {
    (
        Matrix2::new(p[0], p[1], p[2], p[3]),
        Matrix2::new(p[4], p[5], p[6], p[7]),
    )
}

/// The simulated positions (h, α) + offsets of parameter vector `p` at `n` samples.
fn simulate(p: &DVector<f64>, dt_s: f64, n: usize) -> [Vec<f64>; 2] {
    let (kbar, cbar) = unpack(p);
    let phi = (state_matrix(&kbar, &cbar) * dt_s).exp();
    let mut x = Vector4::new(p[8], p[9], p[10], p[11]);
    let mut out = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for _ in 0..n {
        out[0].push(x[0] + p[12]);
        out[1].push(x[1] + p[13]);
        x = phi * x;
    }
    out
}

fn output_residual(p: &DVector<f64>, dt_s: f64, q: [&[f64]; 2], scale: [f64; 2]) -> DVector<f64> {
    let n = q[0].len();
    let sim = simulate(p, dt_s, n);
    DVector::from_fn(2 * n, |k, _| {
        let (c, i) = (k / n, k % n);
        let r = (q[c][i] - sim[c][i]) / scale[c];
        if r.is_finite() { r } else { 1e150 }
    })
}

/// Finite-difference step sizes: relative to each parameter or to its typical size.
fn typical_scales(p: &DVector<f64>, scale: [f64; 2]) -> Vec<f64> {
    let k_typ = 0.5 * (p[0].abs() + p[3].abs()).max(1.0);
    let c_typ = 0.5 * (p[4].abs() + p[7].abs()).max(1e-3);
    let w = k_typ.sqrt();
    let mut t = vec![k_typ; 4];
    t.extend([c_typ; 4]);
    t.extend([
        scale[0],
        scale[1],
        w * scale[0],
        w * scale[1],
        scale[0],
        scale[1],
    ]);
    t
}

/// Output-error refinement with the workspace's bounded Levenberg–Marquardt
/// (`analysis::sysid::lm`, unbounded here); returns the parameters and the iterations used.
fn levenberg_marquardt(
    f: &impl Fn(&DVector<f64>) -> DVector<f64>,
    p: DVector<f64>,
    typical: &[f64],
    opts: &FitOptions,
) -> Result<(DVector<f64>, usize)> {
    // Work in parameters scaled by their typical sizes so one relative step suits them all.
    let n_res = f(&p).len();
    let scaled0: Vec<f64> = p.iter().zip(typical).map(|(v, t)| v / t).collect();
    let unscale =
        |x: &[f64]| DVector::from_iterator(x.len(), x.iter().zip(typical).map(|(v, t)| v * t));
    let lm_opts = analysis::sysid::LmOptions {
        max_iterations: opts.max_iterations,
        tolerance: opts.tolerance,
        fd: analysis::sysid::FdStep::Central {
            rel: 6e-6,
            floor: 1.0,
        },
        ..Default::default()
    };
    let res = analysis::sysid::lm(
        |x, out| out.copy_from_slice(f(&unscale(x)).as_slice()),
        n_res,
        &scaled0,
        &[],
        &lm_opts,
    )
    .context("output-error fit")?;
    Ok((unscale(&res.p), res.iterations))
}

fn rms(x: &[f64]) -> f64 {
    analysis::sysid::rms(x)
}

/// The seed's NRMSE fit, 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖), % (`analysis::sysid::fit_percent`;
/// −∞ when it cannot be formed).
pub fn nrmse_fit(y: &[f64], yhat: &[f64]) -> f64 {
    analysis::sysid::fit_percent(y, yhat).unwrap_or(f64::NEG_INFINITY)
}

/// One run's free decay as a sum of modes: two damped oscillations (the deck's coupled
/// modes) and `n` real exponentials (the aerodynamic lag states' decays that the release
/// excites), plus an offset per channel:
///
///   y_c(t) = o_c + Σ_j Re(R_cj e^{s_j t}) + Σ_k r_ck e^{−λ_k t},  c ∈ {h, α}.
///
/// The 4-state model of [`fit_state_matrix`] has no room for the real poles; near flutter,
/// where the heave-like mode decays faster than the slow lag pole, it bends its modes to
/// absorb the tail (measured: at 90 % of U_f its heave-like mode is 3.9 % high in ω and 20 %
/// high in ζ; this fit is within 0.1 %). The mode shapes are the residue ratios
/// (the displacement part of each eigenvector), which is all the derivative inversion needs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModalFit {
    /// s_j = −σ_j + iω_j of the lower (heave-like) and the higher (pitch-like) mode, 1/s.
    pub s: [Complex<f64>; 2],
    /// Residues R_hj, R_αj of each mode (m, rad).
    pub residues: [[Complex<f64>; 2]; 2],
    /// Decay rates λ_k of the real exponentials, 1/s.
    pub real_rates: Vec<f64>,
    /// NRMSE fit of (h, α), %.
    pub fit_pct: [f64; 2],
    /// Levenberg–Marquardt iterations used.
    pub iterations: usize,
}

impl ModalFit {
    /// The modes as [`mode_shapes`] gives them: (s_j, α/h of the lower mode, h/α of the
    /// higher mode).
    pub fn shapes(&self) -> [(Complex<f64>, Complex<f64>); 2] {
        let r = &self.residues;
        [
            (self.s[0], r[0][1] / r[0][0]),
            (self.s[1], r[1][0] / r[1][1]),
        ]
    }
}

/// The design matrix of [`ModalFit`] for nonlinear parameters θ = (σ₁, ω₁, σ₂, ω₂, λ…).
fn modal_basis(theta: &[f64], dt_s: f64, n: usize) -> DMatrix<f64> {
    let n_real = theta.len() - 4;
    DMatrix::from_fn(n, 5 + n_real, |i, c| {
        let t = i as f64 * dt_s;
        match c {
            0 => 1.0,
            1..=4 => {
                let j = (c - 1) / 2;
                let (sigma, omega) = (theta[2 * j], theta[2 * j + 1]);
                let e = (-sigma * t).exp();
                if c % 2 == 1 {
                    e * (omega * t).cos()
                } else {
                    e * (omega * t).sin()
                }
            }
            _ => (-theta[4 + c - 5] * t).exp(),
        }
    })
}

/// Linear least squares of each channel on the basis (SVD, small singular values dropped).
fn modal_coefficients(basis: &DMatrix<f64>, q: [&[f64]; 2]) -> Option<[DVector<f64>; 2]> {
    let svd = basis.clone().svd(true, true);
    let tol = 1e-10 * svd.singular_values.max();
    let solve = |y: &[f64]| svd.solve(&DVector::from_column_slice(y), tol).ok();
    Some([solve(q[0])?, solve(q[1])?])
}

/// Fit [`ModalFit`] by variable projection: Levenberg–Marquardt on the decay rates and
/// frequencies, the residues and offsets by linear least squares at every step, each channel
/// scaled by its RMS. `start` gives the two modes (e.g. from [`fit_state_matrix`]);
/// `real_rates` the starts of the real exponentials' rates (bounded to [0.02, 100] 1/s).
pub fn fit_modal(
    dt_s: f64,
    q: [&[f64]; 2],
    start: [Complex<f64>; 2],
    real_rates: &[f64],
    opts: &FitOptions,
) -> Result<ModalFit> {
    let n = q[0].len();
    if n < 20 || q[1].len() != n {
        bail!("a modal fit needs at least 20 samples of equal-length channels (got {n})");
    }
    let scale = [rms(q[0]), rms(q[1])];
    if scale.iter().any(|s| !(*s > 0.0)) {
        bail!("a channel is constant over the identification window");
    }
    let qs: [Vec<f64>; 2] = std::array::from_fn(|c| q[c].iter().map(|v| v / scale[c]).collect());
    let qs_ref = [qs[0].as_slice(), qs[1].as_slice()];
    let mut theta0 = vec![-start[0].re, start[0].im, -start[1].re, start[1].im];
    theta0.extend_from_slice(real_rates);
    let mut bounds = vec![
        (-10.0, 50.0),
        (0.5 * start[0].im, 2.0 * start[0].im),
        (-10.0, 50.0),
        (0.5 * start[1].im, 2.0 * start[1].im),
    ];
    bounds.extend(real_rates.iter().map(|_| (0.02, 100.0)));
    let residual = |theta: &[f64], out: &mut [f64]| {
        let basis = modal_basis(theta, dt_s, n);
        match modal_coefficients(&basis, qs_ref) {
            Some(coef) => {
                for c in 0..2 {
                    let fit = &basis * &coef[c];
                    for i in 0..n {
                        out[c * n + i] = qs[c][i] - fit[i];
                    }
                }
            }
            None => out.fill(1e150),
        }
    };
    let lm_opts = analysis::sysid::LmOptions {
        max_iterations: opts.max_iterations,
        tolerance: opts.tolerance,
        fd: analysis::sysid::FdStep::Central {
            rel: 6e-6,
            floor: 1e-2,
        },
        ..Default::default()
    };
    let res =
        analysis::sysid::lm(residual, 2 * n, &theta0, &bounds, &lm_opts).context("modal fit")?;
    let theta = res.p;
    let basis = modal_basis(&theta, dt_s, n);
    let coef = modal_coefficients(&basis, qs_ref).context("modal fit: singular least squares")?;
    let mut modes: Vec<(Complex<f64>, [Complex<f64>; 2])> = (0..2)
        .map(|j| {
            let s = Complex::new(-theta[2 * j], theta[2 * j + 1]);
            let r = std::array::from_fn(|c| {
                Complex::new(coef[c][1 + 2 * j], -coef[c][2 + 2 * j]) * scale[c]
            });
            (s, r)
        })
        .collect();
    modes.sort_by(|a, b| a.0.im.total_cmp(&b.0.im));
    let fit_pct = std::array::from_fn(|c| {
        let y: Vec<f64> = (&basis * &coef[c]).iter().map(|v| v * scale[c]).collect();
        nrmse_fit(q[c], &y)
    });
    Ok(ModalFit {
        s: [modes[0].0, modes[1].0],
        residues: [modes[0].1, modes[1].1],
        real_rates: theta[4..].to_vec(),
        fit_pct,
        iterations: res.iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two damped modes plus two real exponentials and offsets, sampled exactly: the modal
    /// fit recovers the eigenvalues, residues and rates from a start 3 % off.
    #[test]
    fn modal_fit_recovers_modes_and_real_exponentials() {
        let dt = 0.005;
        let n = 1200;
        let s = [Complex::new(-0.9, 10.8), Complex::new(-0.45, 12.3)];
        let res = [
            [Complex::new(0.012, -0.004), Complex::new(0.002, 0.001)],
            [Complex::new(-0.001, 0.0005), Complex::new(0.02, -0.01)],
        ];
        let rates = [0.9, 5.6];
        let real_res = [[0.0008, -0.0005], [0.001, 0.0007]];
        let y: [Vec<f64>; 2] = std::array::from_fn(|c| {
            (0..n)
                .map(|i| {
                    let t = i as f64 * dt;
                    let mut v = 1e-4 * (c as f64 + 1.0);
                    for j in 0..2 {
                        v += (res[j][c] * (s[j] * t).exp()).re;
                        v += real_res[j][c] * (-rates[j] * t).exp();
                    }
                    v
                })
                .collect()
        });
        let start = [s[0] * 1.03, s[1] * 0.97];
        let fit = fit_modal(
            dt,
            [&y[0], &y[1]],
            start,
            &[1.0, 5.0],
            &FitOptions::default(),
        )
        .unwrap();
        for j in 0..2 {
            assert!((fit.s[j] - s[j]).norm() < 1e-6, "{fit:?}");
            for c in 0..2 {
                assert!((fit.residues[j][c] - res[j][c]).norm() < 1e-7, "{fit:?}");
            }
        }
        let mut r = fit.real_rates.clone();
        r.sort_by(f64::total_cmp);
        assert!((r[0] - rates[0]).abs() < 1e-5 && (r[1] - rates[1]).abs() < 1e-5);
        assert!(fit.fit_pct.iter().all(|f| *f > 99.999));
    }

    /// A known 2-DOF system simulated exactly is recovered exactly by both stages.
    #[test]
    fn recovers_a_known_state_matrix() {
        let kbar = Matrix2::new(119.7, 0.3, 7.4, 193.0);
        let cbar = Matrix2::new(0.068, 0.01, 0.05, 0.39);
        let p = DVector::from_vec(vec![
            kbar[(0, 0)],
            kbar[(0, 1)],
            kbar[(1, 0)],
            kbar[(1, 1)],
            cbar[(0, 0)],
            cbar[(0, 1)],
            cbar[(1, 0)],
            cbar[(1, 1)],
            -0.0125,
            0.0305,
            0.0,
            0.0,
            0.0,
            0.0,
        ]);
        let dt = 0.005;
        let n = 1200;
        let q = simulate(&p, dt, n);
        let qd = [
            analysis::filter::seed_rates(&q[0], dt).unwrap(),
            analysis::filter::seed_rates(&q[1], dt).unwrap(),
        ];
        let qdd = [
            analysis::filter::seed_rates(&qd[0], dt).unwrap(),
            analysis::filter::seed_rates(&qd[1], dt).unwrap(),
        ];
        let fit = fit_state_matrix(
            dt,
            [&q[0], &q[1]],
            [&qd[0], &qd[1]],
            [&qdd[0], &qdd[1]],
            &FitOptions::default(),
        )
        .unwrap();
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    (fit.kbar[(i, j)] - kbar[(i, j)]).abs() < 1e-4 * 200.0,
                    "{fit:?}"
                );
                assert!((fit.cbar[(i, j)] - cbar[(i, j)]).abs() < 1e-4, "{fit:?}");
            }
        }
        // The equation-error start is close but not exact (filtered rates).
        assert!((fit.kbar_ls[(0, 0)] - kbar[(0, 0)]).abs() < 0.05 * kbar[(0, 0)]);
        assert!(fit.fit_pct[0] > 99.9 && fit.fit_pct[1] > 99.9);
        // Modes: lower ≈ √119.7, higher ≈ √193.
        assert!((fit.modes[0].0 - 119.7f64.sqrt()).abs() < 0.2);
        assert!((fit.modes[1].0 - 193f64.sqrt()).abs() < 0.2);
    }
}
