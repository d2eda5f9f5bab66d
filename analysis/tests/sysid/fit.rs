//! Fit %, noise ceiling, RMS and BIC.

use super::common::white;
use analysis::sysid::*;
use approx::assert_relative_eq;

#[test]
fn rms_of_a_sine_is_amplitude_over_root_two() {
    let x: Vec<f64> = (0..1000)
        .map(|k| 3.0 * (std::f64::consts::TAU * k as f64 / 100.0).sin())
        .collect();
    assert_relative_eq!(rms(&x), 3.0 / 2f64.sqrt(), max_relative = 1e-12);
    assert_eq!(rms(&[]), 0.0);
}

#[test]
fn fit_percent_closed_forms() {
    let y = [1.0, 2.0, 3.0, 4.0];
    assert_relative_eq!(fit_percent(&y, &y).unwrap(), 100.0);
    // The mean as the model: 0 %.
    assert_relative_eq!(fit_percent(&y, &[2.5; 4]).unwrap(), 0.0, epsilon = 1e-12);
    // ‖y − ȳ‖ = √5; an error of 0.5 everywhere has norm 1 → 100 (1 − 1/√5).
    let yhat = [1.5, 2.5, 3.5, 4.5];
    assert_relative_eq!(
        fit_percent(&y, &yhat).unwrap(),
        100.0 * (1.0 - 1.0 / 5f64.sqrt()),
        max_relative = 1e-12
    );
    assert!(fit_percent(&y, &[1.0, 2.0]).is_err());
    assert!(fit_percent(&[1.0; 3], &[1.0; 3]).is_err());
}

#[test]
fn a_perfect_model_reaches_the_noise_ceiling() {
    // y = s + e: the true signal s as the model fits to the ceiling computed from σ.
    let n = 4000;
    let sigma = 0.3;
    let s: Vec<f64> = (0..n)
        .map(|k| (std::f64::consts::TAU * 3.5 * k as f64 * 0.005).sin())
        .collect();
    let e = white(n, sigma, 7);
    let y: Vec<f64> = s.iter().zip(&e).map(|(a, b)| a + b).collect();
    let fit = fit_percent(&y, &s).unwrap();
    let ceiling = noise_ceiling_percent(&y, sigma).unwrap();
    assert!(
        (fit - ceiling).abs() < 1.0,
        "fit {fit} vs ceiling {ceiling}"
    );
    // ‖y − ȳ‖ ≈ √(n (1/2 + σ²)) → ceiling ≈ 100 (1 − σ/√(0.5 + σ²)) ≈ 60.6 %.
    let want = 100.0 * (1.0 - sigma / (0.5 + sigma * sigma).sqrt());
    assert!((ceiling - want).abs() < 1.0, "{ceiling} vs {want}");
    assert!(noise_ceiling_percent(&y, -1.0).is_err());
}

#[test]
fn bic_prefers_the_true_order_of_a_polynomial() {
    // y = 1 + 2t + noise: the linear model beats the constant by a lot, a cubic gains only
    // noise and pays 2 ln n.
    let n = 200;
    let e = white(n, 0.1, 3);
    let rss_const = {
        let y: Vec<f64> = (0..n)
            .map(|k| 1.0 + 2.0 * k as f64 / n as f64 + e[k])
            .collect();
        let m = y.iter().sum::<f64>() / n as f64;
        y.iter().map(|v| (v - m).powi(2)).sum::<f64>()
    };
    let rss_lin: f64 = e.iter().map(|v| v * v).sum::<f64>();
    let b0 = bic(rss_const, n as f64, 1).unwrap();
    let b1 = bic(rss_lin, n as f64, 2).unwrap();
    let b3 = bic(rss_lin * 0.99, n as f64, 4).unwrap();
    assert!(delta_bic(b1, b0) < -10.0);
    assert!(delta_bic(b3, b1) > 0.0);
    // Closed form: n ln(RSS/n) + k ln n.
    assert_relative_eq!(
        b1,
        n as f64 * (rss_lin / n as f64).ln() + 2.0 * (n as f64).ln()
    );
    assert!(bic(0.0, 10.0, 1).is_err());
}
