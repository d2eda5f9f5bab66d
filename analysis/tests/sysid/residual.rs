//! Ljung–Box, cross-correlation, sliding RMS and effective sample size on series with known
//! statistics.

use super::common::{ar1, white};
use analysis::sysid::*;
use approx::assert_relative_eq;

#[test]
fn white_noise_passes_ljung_box_and_ar1_fails() {
    let n = 2000;
    let mut passed = 0;
    for seed in 0..20 {
        let lb = ljung_box(&white(n, 1.0, seed), 20, 0).unwrap();
        assert_eq!(lb.dof, 20);
        if lb.is_white(0.01) {
            passed += 1;
        }
    }
    // 1 % test: on average 19.8 of 20 pass; 17 or fewer has probability < 1e-3.
    assert!(passed >= 18, "only {passed} of 20 white series passed");
    for seed in 0..5 {
        let lb = ljung_box(&ar1(n, 0.9, seed), 20, 0).unwrap();
        assert!(lb.p_value < 1e-10, "AR(1) p = {}", lb.p_value);
    }
    assert!(ljung_box(&white(100, 1.0, 1), 2, 2).is_err());
}

#[test]
fn ljung_box_q_and_p_closed_form() {
    // Alternating ±1 series: ρ_1 = −(n−1)/n exactly; with one lag Q = n (n+2) ρ_1² / (n−1).
    let n = 50;
    let x: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let lb = ljung_box(&x, 1, 0).unwrap();
    let nf = n as f64;
    let rho1 = -(nf - 1.0) / nf;
    assert_relative_eq!(
        lb.q,
        nf * (nf + 2.0) * rho1 * rho1 / (nf - 1.0),
        max_relative = 1e-12
    );
    assert!(lb.p_value < 1e-10);
    // Two degrees of freedom: the χ²₂ survival function is e^{−Q/2}.
    for seed in 0..5 {
        let x = white(300, 1.0, seed);
        let lb = ljung_box(&x, 2, 0).unwrap();
        let rho = autocorrelation(&x, 2).unwrap();
        let n = 300.0;
        let q = n * (n + 2.0) * (rho[1] * rho[1] / (n - 1.0) + rho[2] * rho[2] / (n - 2.0));
        assert_relative_eq!(lb.q, q, max_relative = 1e-12);
        assert_relative_eq!(lb.p_value, (-q / 2.0).exp(), max_relative = 1e-9);
        // With one fitted parameter of 3 lags the reference is χ²₂ as well.
        let lb3 = ljung_box(&x, 3, 1).unwrap();
        assert_eq!(lb3.dof, 2);
        assert_relative_eq!(lb3.p_value, (-lb3.q / 2.0).exp(), max_relative = 1e-9);
    }
    assert_eq!(default_lags(1000), 20);
    assert_eq!(default_lags(30), 6);
}

#[test]
fn ljung_box_p_value_matches_chi_square_table() {
    // χ² table: 5 dof, P(X > 11.070) = 0.05; 10 dof, P(X > 23.209) = 0.01; 1 dof,
    // P(X > 6.635) = 0.01 (the survival function ljung_box uses).
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    for (k, q, p) in [
        (5.0, 11.070, 0.05),
        (10.0, 23.209, 0.01),
        (1.0, 6.635, 0.01),
    ] {
        assert_relative_eq!(ChiSquared::new(k).unwrap().sf(q), p, max_relative = 2e-3);
    }
}

#[test]
fn cross_correlation_finds_the_delay_of_a_leaked_input() {
    // Residual = white + 0.5 × input delayed by 7 samples: r(7) ≈ 0.5/√1.25 ≈ 0.447,
    // nothing else beyond the bound except by chance.
    let n = 4000;
    let u = white(n, 1.0, 5);
    let e = white(n, 1.0, 6);
    let r: Vec<f64> = (0..n)
        .map(|t| e[t] + if t >= 7 { 0.5 * u[t - 7] } else { 0.0 })
        .collect();
    let cc = cross_correlation(&r, &u, 30).unwrap();
    assert_eq!(cc.lags.len(), 61);
    assert_relative_eq!(cc.bound, 1.96 / (n as f64).sqrt());
    let i7 = cc.lags.iter().position(|l| *l == 7).unwrap();
    assert_relative_eq!(cc.values[i7], 0.5 / 1.25f64.sqrt(), epsilon = 0.03);
    assert!(cc.exceeding.contains(&7));
    // By chance ≈ 5 % of 60 others: far fewer than 15.
    assert!(cc.exceeding.len() < 15, "{:?}", cc.exceeding);
    // Independent white series: few exceed.
    let cc = cross_correlation(&e, &u, 30).unwrap();
    assert!(!cc.exceeding.contains(&7));
    assert!(cross_correlation(&e, &u[..10], 3).is_err());
}

#[test]
fn sliding_rms_follows_a_step_in_amplitude() {
    let mut x = vec![1.0; 300];
    for v in x.iter_mut().skip(100).step_by(2) {
        *v = -1.0;
    }
    for v in x.iter_mut().skip(200) {
        *v *= 3.0;
    }
    let s = sliding_rms(&x, 50).unwrap();
    assert_eq!(s.len(), 251);
    assert_relative_eq!(s[0], 1.0, max_relative = 1e-12);
    assert_relative_eq!(s[120], 1.0, max_relative = 1e-12);
    assert_relative_eq!(s[250], 3.0, max_relative = 1e-12);
    // Half the window over the step: √((25 + 25·9)/50) = √5.
    assert_relative_eq!(s[175], 5f64.sqrt(), max_relative = 1e-12);
    assert!(sliding_rms(&x, 0).is_err());
    assert!(sliding_rms(&x, 301).is_err());
}

#[test]
fn effective_sample_size_of_ar1_matches_closed_form() {
    let n = 20_000;
    for rho in [0.5, 0.9] {
        let want = n as f64 * (1.0 - rho) / (1.0 + rho);
        let x = ar1(n, rho, 9);
        let a = effective_sample_size(&x).unwrap();
        assert!((a / want - 1.0).abs() < 0.1, "ρ {rho}: {a} vs {want}");
        let b = effective_sample_size_bartlett(&x, 200).unwrap();
        assert!(
            (b / want - 1.0).abs() < 0.2,
            "ρ {rho}: Bartlett {b} vs {want}"
        );
    }
    // White: close to n.
    let w = white(n, 1.0, 10);
    assert!(effective_sample_size(&w).unwrap() > 0.95 * n as f64);
}
