//! Equation-error identification of a second-order structure M q̈ + C q̇ + K q = f: the
//! per-DOF residual of a given model, and the least-squares fit of the M⁻¹-normalized
//! stiffness and damping matrices from measured (q, q̇, q̈) as in the seed's ch. 10
//! (the rows A(3:4, 1:4) of the state matrix).
//!
//! Series are given per DOF: `q[i][t]` is DOF i at sample t, in the DOF's unit (m for h, rad
//! for α, β), q̇ in unit/s, q̈ in unit/s². Matrices are n×n in consistent SI units.

use nalgebra::{DMatrix, DVector};

use crate::error::{AnalysisError, Result, finite, same_len};

fn check_channels(what: &str, x: &[&[f64]], dofs: usize, samples: usize) -> Result<()> {
    same_len(&format!("{what}: number of DOFs"), dofs, x.len())?;
    for (i, c) in x.iter().enumerate() {
        same_len(&format!("{what}[{i}]"), samples, c.len())?;
        finite(&format!("{what}[{i}]"), c)?;
    }
    Ok(())
}

/// Equation-error residual per DOF, r_i(t) = (M q̈ + C q̇ + K q − f)_i(t), in the unit of the
/// generalized force of DOF i (N for heave, N·m for the rotations, with SI matrices).
/// `force`: generalized force series per DOF, or `None` for a free response (f = 0).
/// Returns one series per DOF.
///
/// Errors: matrices not n×n with n = q.len(), series of different lengths or non-finite.
pub fn equation_error_residuals(
    m: &DMatrix<f64>,
    c: &DMatrix<f64>,
    k: &DMatrix<f64>,
    q: &[&[f64]],
    qd: &[&[f64]],
    qdd: &[&[f64]],
    force: Option<&[&[f64]]>,
) -> Result<Vec<Vec<f64>>> {
    let n = q.len();
    if n == 0 {
        return Err(AnalysisError::Empty("the DOF list q".into()));
    }
    for (name, mat) in [("M", m), ("C", c), ("K", k)] {
        if mat.nrows() != n || mat.ncols() != n {
            return Err(AnalysisError::LengthMismatch {
                what: format!(
                    "matrix {name} ({}×{}) for {n} DOFs",
                    mat.nrows(),
                    mat.ncols()
                ),
                expected: n,
                got: mat.nrows(),
            });
        }
    }
    let len = q[0].len();
    check_channels("q", q, n, len)?;
    check_channels("q_dot", qd, n, len)?;
    check_channels("q_ddot", qdd, n, len)?;
    if let Some(f) = force {
        check_channels("force", f, n, len)?;
    }
    Ok((0..n)
        .map(|i| {
            (0..len)
                .map(|t| {
                    let mut r = 0.0;
                    for j in 0..n {
                        r += m[(i, j)] * qdd[j][t] + c[(i, j)] * qd[j][t] + k[(i, j)] * q[j][t];
                    }
                    r - force.map_or(0.0, |f| f[i][t])
                })
                .collect()
        })
        .collect())
}

/// Least-squares M⁻¹-normalized second-order model q̈ = −K̄ q − C̄ q̇, with standard errors.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderFit {
    /// K̄ = M⁻¹ K, n×n, 1/s² (for DOFs of the same unit; mixed units otherwise).
    pub kbar: DMatrix<f64>,
    /// C̄ = M⁻¹ C, n×n, 1/s.
    pub cbar: DMatrix<f64>,
    /// Standard error of each entry of K̄ (same shape and unit).
    pub kbar_se: DMatrix<f64>,
    /// Standard error of each entry of C̄.
    pub cbar_se: DMatrix<f64>,
    /// RMS of the equation error of each row, q̈ unit (unit/s²).
    pub residual_rms: Vec<f64>,
    /// Samples used.
    pub samples: usize,
}

impl SecondOrderFit {
    /// The 2n×2n state matrix A = [[0, I], [−K̄, −C̄]] of x = (q, q̇).
    pub fn state_matrix(&self) -> DMatrix<f64> {
        let n = self.kbar.nrows();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for j in 0..n {
                a[(n + i, j)] = -self.kbar[(i, j)];
                a[(n + i, n + j)] = -self.cbar[(i, j)];
            }
        }
        a
    }
}

/// Fits q̈ = −K̄ q − C̄ q̇ row by row by linear least squares on the regressors [q, q̇]
/// (SVD solve), from n DOF series of positions `q`, rates `qd` and accelerations `qdd`
/// (measured or differentiated; units as the module says). Standard errors from
/// σ_i² (ΦᵀΦ)⁻¹ with σ_i² = RSS_i / (N − 2n).
///
/// The rows of the seed's A(3:4, 1:4) are [−K̄ −C̄]. Errors: fewer than 2n + 1 samples,
/// mismatched lengths, or regressors without full rank (a DOF that does not move).
pub fn fit_second_order(q: &[&[f64]], qd: &[&[f64]], qdd: &[&[f64]]) -> Result<SecondOrderFit> {
    let n = q.len();
    if n == 0 {
        return Err(AnalysisError::Empty("the DOF list q".into()));
    }
    let len = q[0].len();
    check_channels("q", q, n, len)?;
    check_channels("q_dot", qd, n, len)?;
    check_channels("q_ddot", qdd, n, len)?;
    let p = 2 * n;
    if len <= p {
        return Err(AnalysisError::Numerical(format!(
            "{len} samples cannot fit {p} parameters per row"
        )));
    }
    let phi = DMatrix::from_fn(len, p, |t, j| if j < n { q[j][t] } else { qd[j - n][t] });
    // Scale the columns so that the rank test does not mix units.
    let scale: Vec<f64> = (0..p).map(|j| phi.column(j).norm()).collect();
    if let Some(j) = scale.iter().position(|s| *s == 0.0) {
        return Err(AnalysisError::Numerical(format!(
            "regressor {} of the second-order fit is identically zero",
            if j < n {
                format!("q[{j}]")
            } else {
                format!("q_dot[{}]", j - n)
            }
        )));
    }
    let phis = DMatrix::from_fn(len, p, |t, j| phi[(t, j)] / scale[j]);
    let svd = phis.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    if smin <= 1e-10 * smax {
        return Err(AnalysisError::Numerical(format!(
            "regressors [q, q_dot] are rank deficient (condition {:.3e})",
            smax / smin
        )));
    }
    // (ΦsᵀΦs)⁻¹ = V Σ⁻² Vᵀ.
    let v = svd.v_t.as_ref().expect("computed").transpose();
    let inv_s2 = DMatrix::from_diagonal(&svd.singular_values.map(|s| 1.0 / (s * s)));
    let cov_unit = &v * inv_s2 * v.transpose();
    let mut kbar = DMatrix::zeros(n, n);
    let mut cbar = DMatrix::zeros(n, n);
    let mut kbar_se = DMatrix::zeros(n, n);
    let mut cbar_se = DMatrix::zeros(n, n);
    let mut residual_rms = Vec::with_capacity(n);
    for i in 0..n {
        let y = DVector::from_column_slice(qdd[i]);
        let theta_s = svd
            .solve(&y, 0.0)
            .map_err(|e| AnalysisError::Numerical(format!("least squares of row {i}: {e}")))?;
        let r = &y - &phis * &theta_s;
        let rss = r.norm_squared();
        let sigma2 = rss / (len - p) as f64;
        residual_rms.push((rss / len as f64).sqrt());
        for j in 0..p {
            let theta = theta_s[j] / scale[j];
            let se = (sigma2 * cov_unit[(j, j)]).sqrt() / scale[j];
            if j < n {
                kbar[(i, j)] = -theta;
                kbar_se[(i, j)] = se;
            } else {
                cbar[(i, j - n)] = -theta;
                cbar_se[(i, j - n)] = se;
            }
        }
    }
    Ok(SecondOrderFit {
        kbar,
        cbar,
        kbar_se,
        cbar_se,
        residual_rms,
        samples: len,
    })
}
