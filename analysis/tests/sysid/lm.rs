//! Bounded Levenberg–Marquardt on Rosenbrock and an exponential decay, covariance against
//! the Monte-Carlo spread.

use super::common::white;
use analysis::sysid::*;
use approx::assert_relative_eq;

fn rosenbrock(p: &[f64], r: &mut [f64]) {
    r[0] = 10.0 * (p[1] - p[0] * p[0]);
    r[1] = 1.0 - p[0];
}

#[test]
fn rosenbrock_from_the_classic_start() {
    let res = lm(rosenbrock, 2, &[-1.2, 1.0], &[], &LmOptions::default()).unwrap();
    assert!(res.converged, "{:?}", res.termination);
    assert_relative_eq!(res.p[0], 1.0, epsilon = 1e-6);
    assert_relative_eq!(res.p[1], 1.0, epsilon = 1e-6);
    assert!(res.cost < 1e-12);
    // Jacobian at (1, 1): [[−20, 10], [−1, 0]].
    assert_relative_eq!(res.jacobian[0][0], -20.0, epsilon = 1e-5);
    assert_relative_eq!(res.jacobian[1][0], 10.0, epsilon = 1e-5);
    assert_relative_eq!(res.jacobian[0][1], -1.0, epsilon = 1e-6);
    assert!(res.iterations < 100);
}

#[test]
fn rosenbrock_with_an_active_bound() {
    // x ≤ 0.5: the constrained minimum is (0.5, 0.25) (y = x² exactly, then 1 − x is least).
    let res = lm(
        rosenbrock,
        2,
        &[-1.2, 1.0],
        &[(-2.0, 0.5), (f64::NEG_INFINITY, f64::INFINITY)],
        &LmOptions::default(),
    )
    .unwrap();
    assert!(res.converged, "{:?}", res.termination);
    assert_relative_eq!(res.p[0], 0.5, epsilon = 1e-9);
    assert_relative_eq!(res.p[1], 0.25, epsilon = 1e-6);
    assert_eq!(res.at_bound, vec![true, false]);
    assert!(
        lm(
            rosenbrock,
            2,
            &[0.0, 0.0],
            &[(1.0, 0.0), (0.0, 1.0)],
            &LmOptions::default()
        )
        .is_err()
    );
    assert!(lm(rosenbrock, 1, &[0.0, 0.0], &[], &LmOptions::default()).is_err());
}

#[test]
fn rejects_a_blown_up_trial_and_still_converges() {
    // Residuals are NaN for p < 0 (a "simulation" that fails), the optimum p = 0.2 sits
    // near that region.
    let f = |p: &[f64], r: &mut [f64]| {
        for (i, v) in r.iter_mut().enumerate() {
            *v = if p[0] < 0.0 {
                f64::NAN
            } else {
                p[0].sqrt() - (0.2f64).sqrt() + 0.0 * i as f64
            };
        }
    };
    let res = lm(f, 3, &[5.0], &[], &LmOptions::default()).unwrap();
    assert!(res.converged, "{:?}", res.termination);
    assert_relative_eq!(res.p[0], 0.2, epsilon = 1e-6);
}

#[test]
fn exponential_decay_covariance_matches_monte_carlo() {
    // y = A e^{−t/τ} + noise, A = 2, τ = 1.5 s, σ = 0.05, 100 samples over 5 s.
    let (a, tau, sigma) = (2.0, 1.5, 0.05);
    let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.05).collect();
    let mut fits = Vec::new();
    let mut reported = Vec::new();
    for seed in 0..200 {
        let e = white(t.len(), sigma, 500 + seed);
        let y: Vec<f64> = t
            .iter()
            .zip(&e)
            .map(|(t, e)| a * (-t / tau).exp() + e)
            .collect();
        let res = lm(
            |p: &[f64], r: &mut [f64]| {
                for ((ri, ti), yi) in r.iter_mut().zip(&t).zip(&y) {
                    *ri = p[0] * (-ti / p[1]).exp() - yi;
                }
            },
            t.len(),
            &[1.0, 0.5],
            &[(0.0, 10.0), (0.01, 100.0)],
            &LmOptions::default(),
        )
        .unwrap();
        assert!(res.converged);
        // σ from 98 dof: ±7 % (1/√196); 30 % is over 4 standard deviations.
        assert!(
            (res.sigma2().sqrt() / sigma - 1.0).abs() < 0.3,
            "seed {seed}: σ {} p {:?}",
            res.sigma2().sqrt(),
            res.p
        );
        fits.push([res.p[0], res.p[1]]);
        let se = res.std_errors();
        reported.push([se[0], se[1], res.correlation()[(0, 1)]]);
    }
    let nf = fits.len() as f64;
    let mean = |i: usize| fits.iter().map(|f| f[i]).sum::<f64>() / nf;
    let (ma, mt) = (mean(0), mean(1));
    let sd = |i: usize, m: f64| {
        (fits.iter().map(|f| (f[i] - m).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt()
    };
    let (sa, st) = (sd(0, ma), sd(1, mt));
    let corr = fits.iter().map(|f| (f[0] - ma) * (f[1] - mt)).sum::<f64>() / ((nf - 1.0) * sa * st);
    let rep = |i: usize| reported.iter().map(|r| r[i]).sum::<f64>() / nf;
    assert!((ma - a).abs() < 3.0 * sa / nf.sqrt() + 1e-3, "A mean {ma}");
    assert!(
        (mt - tau).abs() < 3.0 * st / nf.sqrt() + 1e-3,
        "τ mean {mt}"
    );
    // The spread of 200 fits is known to ≈ ±5 % (1/√(2·200)); allow 15 %.
    assert!(
        (sa / rep(0) - 1.0).abs() < 0.15,
        "A: scatter {sa} vs reported {}",
        rep(0)
    );
    assert!(
        (st / rep(1) - 1.0).abs() < 0.15,
        "τ: scatter {st} vs reported {}",
        rep(1)
    );
    assert!(
        (corr - rep(2)).abs() < 0.1,
        "correlation {corr} vs reported {}",
        rep(2)
    );
    // A and τ of a decay are positively correlated in this parametrization? No: a larger A
    // is compensated by a shorter τ, so the correlation is negative.
    assert!(rep(2) < -0.3);
}
