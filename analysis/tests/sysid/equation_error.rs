//! Equation-error residuals and the least-squares K̄, C̄ of a simulated 2-DOF free decay.

use analysis::filter::differentiate;
use analysis::sysid::*;
use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};

/// RK4 free decay of M q̈ + C q̇ + K q = 0 sampled every `dt` with `sub` steps between samples.
fn simulate(
    m: &DMatrix<f64>,
    c: &DMatrix<f64>,
    k: &DMatrix<f64>,
    q0: [f64; 2],
    n: usize,
    dt: f64,
    sub: usize,
) -> [Vec<f64>; 2] {
    let minv = m.clone().try_inverse().unwrap();
    let kb = &minv * k;
    let cb = &minv * c;
    let f = |x: &DVector<f64>| {
        let q = x.rows(0, 2).into_owned();
        let v = x.rows(2, 2).into_owned();
        let a = -(&kb * &q) - (&cb * &v);
        DVector::from_vec(vec![v[0], v[1], a[0], a[1]])
    };
    let h = dt / sub as f64;
    let mut x = DVector::from_vec(vec![q0[0], q0[1], 0.0, 0.0]);
    let mut out = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for _ in 0..n {
        out[0].push(x[0]);
        out[1].push(x[1]);
        for _ in 0..sub {
            let k1 = f(&x);
            let k2 = f(&(&x + &k1 * (h / 2.0)));
            let k3 = f(&(&x + &k2 * (h / 2.0)));
            let k4 = f(&(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
    }
    out
}

fn sl(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(|x| x.as_slice()).collect()
}

fn deck() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    // Heave (m) and pitch (rad) of a section model: modes near 3.5 and 4.7 Hz, coupled.
    let m = DMatrix::from_row_slice(2, 2, &[10.0, 0.3, 0.3, 0.25]);
    let k = DMatrix::from_row_slice(2, 2, &[4836.0, 20.0, 20.0, 218.0]);
    let c = DMatrix::from_row_slice(2, 2, &[2.0, 0.05, 0.05, 0.2]);
    (m, c, k)
}

#[test]
fn fit_second_order_recovers_the_normalized_matrices_from_differentiated_positions() {
    let (m, c, k) = deck();
    let dt = 1.0 / 1000.0;
    let q = simulate(&m, &c, &k, [0.01, 0.02], 8000, dt, 4);
    // Rates and accelerations by central differences of the sampled positions only.
    let qd: Vec<Vec<f64>> = q.iter().map(|x| differentiate(x, dt).unwrap()).collect();
    let qdd: Vec<Vec<f64>> = qd.iter().map(|x| differentiate(x, dt).unwrap()).collect();
    // Drop the one-sided ends.
    let cut = |x: &Vec<f64>| x[2..x.len() - 2].to_vec();
    let (q, qd, qdd): (Vec<_>, Vec<_>, Vec<_>) = (
        q.iter().map(cut).collect(),
        qd.iter().map(cut).collect(),
        qdd.iter().map(cut).collect(),
    );
    let fit = fit_second_order(&sl(&q), &sl(&qd), &sl(&qdd)).unwrap();
    let minv = m.clone().try_inverse().unwrap();
    let kb = &minv * &k;
    let cb = &minv * &c;
    for i in 0..2 {
        for j in 0..2 {
            let tol = 0.01 * kb.abs().max();
            assert!(
                (fit.kbar[(i, j)] - kb[(i, j)]).abs() < tol,
                "K̄ {i}{j}: {} vs {}",
                fit.kbar[(i, j)],
                kb[(i, j)]
            );
            if i == j {
                assert_relative_eq!(fit.kbar[(i, j)], kb[(i, j)], max_relative = 0.01);
                assert_relative_eq!(fit.cbar[(i, j)], cb[(i, j)], max_relative = 0.01);
            }
            assert!(fit.kbar_se[(i, j)] >= 0.0 && fit.cbar_se[(i, j)] >= 0.0);
        }
    }
    let a = fit.state_matrix();
    assert_eq!(a[(0, 2)], 1.0);
    assert_relative_eq!(a[(2, 0)], -fit.kbar[(0, 0)]);
    // With the true matrices, the equation error is the differentiation error only: tiny
    // against the inertial term.
    let r = equation_error_residuals(&m, &c, &k, &sl(&q), &sl(&qd), &sl(&qdd), None).unwrap();
    let inertial = rms(&qdd[0]) * m[(0, 0)];
    assert!(
        rms(&r[0]) < 0.01 * inertial,
        "{} vs {}",
        rms(&r[0]),
        inertial
    );
}

#[test]
fn standard_errors_match_the_scatter_of_noisy_fits() {
    // Exact q, q̇ and q̈ with white noise added to q̈: the fitted K̄, C̄ scatter across seeds
    // as the reported standard errors say.
    use super::common::white;
    let (m, c, k) = deck();
    let dt = 0.005;
    let n = 2000;
    let q = simulate(&m, &c, &k, [0.01, 0.02], n + 2, dt, 20);
    let minv = m.clone().try_inverse().unwrap();
    let kb = &minv * &k;
    let cb = &minv * &c;
    let qd: Vec<Vec<f64>> = q.iter().map(|x| differentiate(x, dt).unwrap()).collect();
    let qdd_true: Vec<Vec<f64>> = (0..2)
        .map(|i| {
            (0..n + 2)
                .map(|t| {
                    -(0..2)
                        .map(|j| kb[(i, j)] * q[j][t] + cb[(i, j)] * qd[j][t])
                        .sum::<f64>()
                })
                .collect()
        })
        .collect();
    let mut est = Vec::new();
    let mut se = Vec::new();
    for seed in 0..60 {
        let noise = white(n + 2, 0.5, 1000 + seed);
        let qdd0: Vec<f64> = qdd_true[0].iter().zip(&noise).map(|(a, b)| a + b).collect();
        let qs = [q[0].as_slice(), q[1].as_slice()];
        let qds = [qd[0].as_slice(), qd[1].as_slice()];
        let fit = fit_second_order(&qs, &qds, &[qdd0.as_slice(), qdd_true[1].as_slice()]).unwrap();
        est.push(fit.kbar[(0, 0)]);
        se.push(fit.kbar_se[(0, 0)]);
        assert!(fit.kbar_se[(1, 1)] < 1e-6 * kb[(1, 1)]);
    }
    let mean = est.iter().sum::<f64>() / est.len() as f64;
    let sd = (est.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (est.len() - 1) as f64).sqrt();
    let se_mean = se.iter().sum::<f64>() / se.len() as f64;
    assert!((mean - kb[(0, 0)]).abs() < 3.0 * se_mean);
    assert!(
        (sd / se_mean - 1.0).abs() < 0.3,
        "scatter {sd} vs reported {se_mean}"
    );
}

#[test]
fn equation_error_subtracts_the_force_and_checks_shapes() {
    let m = DMatrix::identity(1, 1) * 2.0;
    let c = DMatrix::identity(1, 1) * 0.5;
    let k = DMatrix::identity(1, 1) * 8.0;
    let q = [1.0, 2.0];
    let qd = [0.1, 0.2];
    let qdd = [-1.0, 0.0];
    let f = [3.0, 1.0];
    let r = equation_error_residuals(&m, &c, &k, &[&q], &[&qd], &[&qdd], Some(&[&f])).unwrap();
    assert_relative_eq!(r[0][0], -2.0 + 0.5 * 0.1 + 8.0 - 3.0);
    assert_relative_eq!(r[0][1], 0.5 * 0.2 + 16.0 - 1.0);
    assert!(equation_error_residuals(&m, &c, &k, &[&q], &[&qd[..1]], &[&qdd], None).is_err());
    let k2 = DMatrix::identity(2, 2);
    assert!(equation_error_residuals(&m, &c, &k2, &[&q], &[&qd], &[&qdd], None).is_err());
    assert!(fit_second_order(&[&[0.0; 10]], &[&[1.0; 10]], &[&[1.0; 10]]).is_err());
}
