//! Nuisance removal and intervals that hold when the model is not exact.
//!
//! - [`polynomial_basis`], [`project_out`]: a low-order polynomial in time removed from a
//!   residual by least squares (a laser's bias and slow drift profiled out analytically:
//!   the fit of the polynomial is linear, so its optimum for any model is a projection).
//! - [`cluster_sandwich`]: the cluster-robust ("sandwich") covariance A⁻¹ B A⁻¹ of a
//!   least-squares estimate, with A = JᵀJ (plus any prior information) and
//!   B = G/(G − 1) Σ_g s_g s_gᵀ the outer products of the clusters' scores s_g = J_gᵀ r_g.
//!   With runs as clusters it needs neither white residuals nor a correct model: it is the
//!   spread of the estimate from run to run (White 1980; Liang & Zeger 1986).
//! - [`t_quantile`]: Student's t quantile for G − 1 degrees of freedom (few clusters).
//! - [`sign_test_p`]: the one-sided sign test of "k of n independent groups improved",
//!   whose only sample size is the number of groups: it holds whatever the residual's
//!   autocorrelation and the model's mismatch within a group.

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{
    Binomial, ChiSquared, ContinuousCDF, DiscreteCDF, FisherSnedecor, StudentsT,
};

use crate::error::{AnalysisError, Result};

/// An orthonormal basis of the polynomials of degree ≤ `degree` sampled at n uniformly
/// spaced points (Gram–Schmidt on the monomials of t scaled to [−1, 1], twice for
/// stability). Column j has unit norm. Errors: n ≤ degree.
pub fn polynomial_basis(n: usize, degree: usize) -> Result<Vec<Vec<f64>>> {
    if n <= degree {
        return Err(AnalysisError::Numerical(format!(
            "{n} samples cannot hold a polynomial of degree {degree}"
        )));
    }
    let t: Vec<f64> = (0..n)
        .map(|i| {
            if n > 1 {
                2.0 * i as f64 / (n - 1) as f64 - 1.0
            } else {
                0.0
            }
        })
        .collect();
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(degree + 1);
    for d in 0..=degree {
        let mut v: Vec<f64> = t.iter().map(|x| x.powi(d as i32)).collect();
        for _ in 0..2 {
            for b in &basis {
                let c: f64 = v.iter().zip(b).map(|(a, b)| a * b).sum();
                for (vi, bi) in v.iter_mut().zip(b) {
                    *vi -= c * bi;
                }
            }
        }
        let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if !(norm > 1e-12) {
            return Err(AnalysisError::Numerical(format!(
                "degenerate polynomial basis of degree {d} on {n} samples"
            )));
        }
        v.iter_mut().for_each(|a| *a /= norm);
        basis.push(v);
    }
    Ok(basis)
}

/// Removes from `x` its least-squares fit on the orthonormal `basis`
/// ([`polynomial_basis`]); returns the coefficients (unit of x, per unit-norm column).
/// Panics if a column's length differs from x's.
pub fn project_out(x: &mut [f64], basis: &[Vec<f64>]) -> Vec<f64> {
    basis
        .iter()
        .map(|b| {
            assert_eq!(b.len(), x.len(), "basis column and series lengths differ");
            let c: f64 = x.iter().zip(b).map(|(a, b)| a * b).sum();
            for (xi, bi) in x.iter_mut().zip(b) {
                *xi -= c * bi;
            }
            c
        })
        .collect()
}

/// Cluster-robust covariance A⁻¹ B A⁻¹ with B = G/(G − 1) Σ s_g s_gᵀ (module docs).
/// `bread` is the k × k matrix A (JᵀJ plus prior information), `scores` one k-vector
/// J_gᵀ r_g per cluster; `prior_meat`, the prior information P, is added to B (a Gaussian
/// prior is an independent pseudo-observation whose score has variance P, so a parameter
/// the data do not determine keeps the prior's variance). Parameters whose diagonal of A is zero get NaN rows and columns.
/// Errors: fewer than 2 clusters, a score of the wrong length, or a singular A.
pub fn cluster_sandwich(
    bread: &DMatrix<f64>,
    scores: &[DVector<f64>],
    prior_meat: Option<&DMatrix<f64>>,
) -> Result<DMatrix<f64>> {
    let k = bread.nrows();
    if bread.ncols() != k {
        return Err(AnalysisError::Numerical(
            "the bread matrix is not square".into(),
        ));
    }
    let g = scores.len();
    if g < 2 {
        return Err(AnalysisError::Numerical(format!(
            "a cluster-robust covariance needs at least 2 clusters, got {g}"
        )));
    }
    if let Some(s) = scores.iter().find(|s| s.len() != k) {
        return Err(AnalysisError::LengthMismatch {
            what: "cluster score (one entry per parameter)".into(),
            expected: k,
            got: s.len(),
        });
    }
    let dmax = (0..k).map(|j| bread[(j, j)]).fold(0.0, f64::max);
    let live: Vec<usize> = (0..k)
        .filter(|&j| bread[(j, j)] > 1e-12 * dmax.max(f64::MIN_POSITIVE))
        .collect();
    let m = live.len();
    let mut out = DMatrix::from_element(k, k, f64::NAN);
    if m == 0 {
        return Ok(out);
    }
    let a = DMatrix::from_fn(m, m, |i, j| bread[(live[i], live[j])]);
    let inv = a.try_inverse().ok_or_else(|| {
        AnalysisError::Numerical(
            "singular information matrix: the parameters are not identifiable".into(),
        )
    })?;
    let mut meat = DMatrix::zeros(m, m);
    for s in scores {
        let v = DVector::from_fn(m, |i, _| s[live[i]]);
        meat += &v * v.transpose();
    }
    meat *= g as f64 / (g - 1) as f64;
    if let Some(p) = prior_meat {
        if p.nrows() != k || p.ncols() != k {
            return Err(AnalysisError::Numerical(
                "the prior information matrix does not match the bread".into(),
            ));
        }
        meat += DMatrix::from_fn(m, m, |i, j| p[(live[i], live[j])]);
    }
    let cov = &inv * meat * &inv;
    for i in 0..m {
        for j in 0..m {
            out[(live[i], live[j])] = cov[(i, j)];
        }
    }
    Ok(out)
}

/// The two-sided quantile of Student's t with `df` degrees of freedom: t with
/// P(|T| ≤ t) = `level` (0.95 → 12.71 for df 1, 1.96 as df → ∞). Errors: df ≤ 0 or a level
/// outside (0, 1).
pub fn t_quantile(level: f64, df: f64) -> Result<f64> {
    if !(level > 0.0 && level < 1.0) {
        return Err(AnalysisError::InvalidParameter {
            name: "level",
            value: level,
            why: "must lie in (0, 1)",
        });
    }
    let t = StudentsT::new(0.0, 1.0, df).map_err(|_| AnalysisError::InvalidParameter {
        name: "df",
        value: df,
        why: "must be positive",
    })?;
    Ok(t.inverse_cdf(0.5 + 0.5 * level))
}

/// The one-sided sign test: P(K ≥ `improved`) for K ~ Binomial(`groups`, ½), the chance
/// that at least `improved` of `groups` independent groups improve when a change helps no
/// group more often than it harms it (1 of 1 → 0.5, 9 of 10 → 0.011, 10 of 10 → 0.00098).
/// 1 when `groups` is 0. Errors: `improved` > `groups`.
pub fn sign_test_p(improved: usize, groups: usize) -> Result<f64> {
    if improved > groups {
        return Err(AnalysisError::InvalidParameter {
            name: "improved",
            value: improved as f64,
            why: "must not exceed the number of groups",
        });
    }
    if groups == 0 || improved == 0 {
        return Ok(1.0);
    }
    let b =
        Binomial::new(0.5, groups as u64).map_err(|e| AnalysisError::Numerical(e.to_string()))?;
    Ok(b.sf(improved as u64 - 1))
}

/// The p-value of a cluster-robust Wald statistic `w` of `k` restrictions from `clusters`
/// clusters: P(F(k, clusters − 1) > w / k), the small-sample calibration that matches the
/// t intervals of [`t_quantile`] (k = 1: the two-sided t test). Errors: k = 0, fewer than
/// two clusters or a negative or non-finite `w`.
pub fn wald_p_value(w: f64, k: usize, clusters: usize) -> Result<f64> {
    if !(w.is_finite() && w >= 0.0) {
        return Err(AnalysisError::InvalidParameter {
            name: "w",
            value: w,
            why: "must be finite and non-negative",
        });
    }
    let f = FisherSnedecor::new(k as f64, clusters as f64 - 1.0).map_err(|_| {
        AnalysisError::InvalidParameter {
            name: "k, clusters",
            value: k as f64,
            why: "need k ≥ 1 restrictions and at least two clusters",
        }
    })?;
    Ok(f.sf(w / k as f64))
}

/// P(χ²_dof > x), the p-value of a likelihood-ratio statistic `x` of `dof` restrictions.
/// Errors: dof = 0 or a negative or non-finite `x`.
pub fn chi2_survival(x: f64, dof: usize) -> Result<f64> {
    if !(x.is_finite() && x >= 0.0) {
        return Err(AnalysisError::InvalidParameter {
            name: "x",
            value: x,
            why: "must be finite and non-negative",
        });
    }
    let c = ChiSquared::new(dof as f64).map_err(|_| AnalysisError::InvalidParameter {
        name: "dof",
        value: dof as f64,
        why: "must be at least 1",
    })?;
    Ok(c.sf(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_test_matches_the_binomial_tail_by_hand() {
        // Σ_{i ≥ k} C(n, i) / 2ⁿ, counted by hand.
        let by_hand = |k: usize, n: usize| {
            let c =
                |n: usize, i: usize| (0..i).fold(1.0, |a, j| a * (n - j) as f64 / (j + 1) as f64);
            (k..=n).map(|i| c(n, i)).sum::<f64>() / 2f64.powi(n as i32)
        };
        for n in 1..=12 {
            for k in 1..=n {
                let p = sign_test_p(k, n).unwrap();
                assert!((p - by_hand(k, n)).abs() < 1e-12, "{k} of {n}: {p}");
            }
        }
        assert!((sign_test_p(9, 10).unwrap() - 11.0 / 1024.0).abs() < 1e-15);
        assert_eq!(sign_test_p(0, 10).unwrap(), 1.0);
        assert_eq!(sign_test_p(0, 0).unwrap(), 1.0);
        assert!(sign_test_p(3, 2).is_err());
    }
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    #[test]
    fn a_polynomial_is_removed_exactly_and_noise_is_kept_orthogonal() {
        let n = 500;
        let basis = polynomial_basis(n, 2).unwrap();
        for (i, a) in basis.iter().enumerate() {
            for (j, b) in basis.iter().enumerate() {
                let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
                assert!(
                    (d - f64::from(u8::from(i == j))).abs() < 1e-12,
                    "{i} {j} {d}"
                );
            }
        }
        let mut x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * 0.005;
                3.0 - 0.7 * t + 0.02 * t * t
            })
            .collect();
        project_out(&mut x, &basis);
        assert!(x.iter().all(|v| v.abs() < 1e-10));
        // A sine of many cycles keeps almost all its power.
        let mut s: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).sin()).collect();
        let p0: f64 = s.iter().map(|v| v * v).sum();
        project_out(&mut s, &basis);
        let p1: f64 = s.iter().map(|v| v * v).sum();
        assert!(p1 > 0.99 * p0 && p1 <= p0, "{p0} {p1}");
        assert!(polynomial_basis(2, 2).is_err());
    }

    /// Linear regression y = a x + e with heteroscedastic, cluster-correlated errors: the
    /// classical σ²(XᵀX)⁻¹ interval undercovers, the cluster sandwich covers about 95 %.
    #[test]
    fn the_sandwich_covers_under_correlated_errors() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (g, m) = (30, 40);
        let (mut cover_s, mut cover_c) = (0, 0);
        let trials = 400;
        for _ in 0..trials {
            let mut xtx = 0.0;
            let mut xty = 0.0;
            let mut data = Vec::new();
            for _ in 0..g {
                // A cluster-level error shared by its samples (a run's own mismatch).
                let u: f64 = rng.sample(StandardNormal);
                let mut cl = Vec::new();
                for _ in 0..m {
                    let x: f64 = rng.random_range(0.0..2.0);
                    let e: f64 = rng.sample::<f64, _>(StandardNormal) * 0.3 + u * x;
                    let y = 1.5 * x + e;
                    xtx += x * x;
                    xty += x * y;
                    cl.push((x, y));
                }
                data.push(cl);
            }
            let a_hat = xty / xtx;
            let mut rss = 0.0;
            let scores: Vec<DVector<f64>> = data
                .iter()
                .map(|cl| {
                    let s: f64 = cl.iter().map(|(x, y)| x * (y - a_hat * x)).sum();
                    rss += cl.iter().map(|(x, y)| (y - a_hat * x).powi(2)).sum::<f64>();
                    DVector::from_element(1, s)
                })
                .collect();
            let bread = DMatrix::from_element(1, 1, xtx);
            let cov = cluster_sandwich(&bread, &scores, None).unwrap();
            let t = t_quantile(0.95, (g - 1) as f64).unwrap();
            if (a_hat - 1.5).abs() <= t * cov[(0, 0)].sqrt() {
                cover_s += 1;
            }
            let s2 = rss / (g * m - 1) as f64;
            if (a_hat - 1.5).abs() <= 1.96 * (s2 / xtx).sqrt() {
                cover_c += 1;
            }
        }
        let (cs, cc) = (
            cover_s as f64 / trials as f64,
            cover_c as f64 / trials as f64,
        );
        assert!((0.90..=0.99).contains(&cs), "sandwich coverage {cs}");
        assert!(cc < 0.6, "classical coverage {cc} (it should fail here)");
    }

    #[test]
    fn t_quantiles_match_tables() {
        assert!((t_quantile(0.95, 1.0).unwrap() - 12.706).abs() < 1e-2);
        assert!((t_quantile(0.95, 3.0).unwrap() - 3.182).abs() < 1e-3);
        assert!((t_quantile(0.95, 1e6).unwrap() - 1.960).abs() < 1e-3);
        assert!(t_quantile(1.5, 3.0).is_err());
    }

    #[test]
    fn wald_p_values_match_tables() {
        // k = 1: the two-sided t test (t = 2.023 is t(0.975) for 39 degrees of freedom).
        let p = wald_p_value(2.023f64.powi(2), 1, 40).unwrap();
        assert!((p - 0.05).abs() < 1e-3, "{p}");
        // F(2, 20) has its 99 % point at 5.849.
        let p = wald_p_value(2.0 * 5.849, 2, 21).unwrap();
        assert!((p - 0.01).abs() < 1e-4, "{p}");
        assert!(wald_p_value(1.0, 0, 40).is_err());
        assert!(wald_p_value(1.0, 1, 1).is_err());
        assert!(wald_p_value(f64::NAN, 1, 40).is_err());
        // χ²₁ has its 95 % point at 3.841, χ²₂ its 99 % point at 9.210.
        assert!((chi2_survival(3.841, 1).unwrap() - 0.05).abs() < 1e-4);
        assert!((chi2_survival(9.210, 2).unwrap() - 0.01).abs() < 1e-4);
        assert!(chi2_survival(1.0, 0).is_err());
        assert!(cluster_sandwich(&DMatrix::identity(1, 1), &[DVector::zeros(1)], None).is_err());
    }
}
