//! Welch PSD (Parseval, peak location), noise-floor estimate, band-pass + Hilbert envelope.

use super::common::{decay, white};
use analysis::sysid::*;
use approx::assert_relative_eq;
use rand::Rng;
use std::f64::consts::TAU;

const DT: f64 = 0.005;

#[test]
fn welch_integrates_to_the_variance_parseval() {
    // White noise: flat at σ² / (f_s / 2) and integrating to σ².
    let x = white(20_000, 2.0, 1);
    let p = welch(&x, DT, 512).unwrap();
    assert_eq!(p.freq_hz.len(), 257);
    assert_relative_eq!(p.df_hz(), 200.0 / 512.0, max_relative = 1e-12);
    assert_relative_eq!(p.total_power(), 4.0, max_relative = 0.03);
    let mid: f64 = p.psd[10..240].iter().sum::<f64>() / 230.0;
    assert_relative_eq!(mid, 4.0 / 100.0, max_relative = 0.03);
    // A sinusoid of amplitude A: power A²/2, all near its frequency.
    let a = 1.5;
    let s: Vec<f64> = (0..8000)
        .map(|k| a * (TAU * 12.5 * k as f64 * DT).sin())
        .collect();
    let p = welch(&s, DT, 1024).unwrap();
    assert_relative_eq!(p.total_power(), a * a / 2.0, max_relative = 0.01);
    assert_relative_eq!(p.band_power(12.0, 13.0), a * a / 2.0, max_relative = 0.01);
    let peak = p
        .psd
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(y.1))
        .unwrap()
        .0;
    assert_relative_eq!(p.freq_hz[peak], 12.5, epsilon = p.df_hz());
    assert!(welch(&s, DT, 4).is_err());
    assert!(welch(&s, 0.0, 64).is_err());
}

fn deck_like(n: usize, seed: u64) -> Vec<f64> {
    // Two decaying modes (mm) below 10 Hz plus a slow drift-free sine.
    let a = decay(n, DT, 3.5, 0.003, 20.0, 0.3);
    let b = decay(n, DT, 4.7, 0.014, 12.0, 1.1);
    let mut r = super::common::rng(seed);
    let ph: f64 = r.random::<f64>() * TAU;
    (0..n)
        .map(|k| a[k] + b[k] + 5.0 * (TAU * 1.3 * k as f64 * DT + ph).sin())
        .collect()
}

#[test]
fn noise_floor_of_modes_plus_white_noise_within_5_percent() {
    let n = 6000;
    for (seed, sigma) in [(11u64, 0.05), (12, 0.2), (13, 1.0)] {
        let s = deck_like(n, seed);
        let e = white(n, sigma, seed + 100);
        let y: Vec<f64> = s.iter().zip(&e).map(|(a, b)| a + b).collect();
        let est = estimate_noise_rms(&y, DT, 20.0).unwrap();
        assert!((est / sigma - 1.0).abs() < 0.05, "σ {sigma}: {est}");
    }
}

#[test]
fn noise_floor_includes_laser_quantization() {
    // 0.1 mm quantization adds q²/12 of white noise when the motion spans many steps.
    let n = 6000;
    let q = 0.1;
    let sigma = 0.03;
    let s = deck_like(n, 21);
    let e = white(n, sigma, 22);
    let y: Vec<f64> = s
        .iter()
        .zip(&e)
        .map(|(a, b)| ((a + b) / q).round() * q)
        .collect();
    let est = estimate_noise_rms(&y, DT, 20.0).unwrap();
    let want = (sigma * sigma + q * q / 12.0).sqrt();
    assert!((est / want - 1.0).abs() < 0.05, "{est} vs {want}");
    // Quantization alone.
    let yq: Vec<f64> = s.iter().map(|a| (a / q).round() * q).collect();
    let est = estimate_noise_rms(&yq, DT, 20.0).unwrap();
    let want = q / 12f64.sqrt();
    assert!((est / want - 1.0).abs() < 0.05, "{est} vs {want}");
    assert!(estimate_noise_rms(&yq, DT, 100.0).is_err());
}

#[test]
fn analytic_signal_gives_envelope_and_phase_of_one_mode() {
    // Two modes; the band-pass around the first returns its exact envelope and frequency
    // away from the ends.
    let n = 4000;
    let f = 3.5;
    let zeta = 0.01;
    let a = decay(n, DT, f, zeta, 1.0, 0.4);
    let b = decay(n, DT, 4.7, 0.014, 1.0, 0.0);
    let x: Vec<f64> = a.iter().zip(&b).map(|(u, v)| u + v).collect();
    let z = bandpass_analytic(&x, DT, 3.0, 4.1, 0.2).unwrap();
    let w = TAU * f;
    for k in (400..3600).step_by(97) {
        let t = k as f64 * DT;
        let env = (-zeta * w * t).exp();
        assert!(
            (z[k].norm() / env - 1.0).abs() < 0.02,
            "k {k}: {} vs {env}",
            z[k].norm()
        );
        let d = (z[k].re - a[k]).abs() / env;
        // The phase is off by up to ~1.5° near the start (the transition band rings for
        // ~1 / 0.2 Hz).
        assert!(d < 0.03, "k {k}: re error {d}");
    }
    assert!(bandpass_analytic(&x, DT, 3.0, 200.0, 0.2).is_err());
}
