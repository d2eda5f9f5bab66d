//! Classification of synthetic signals with known growth rates and frequencies.

use analysis::*;
use approx::assert_relative_eq;
use std::f64::consts::TAU;

const DT: f64 = 1.0 / 200.0;

fn damped(n: usize, amp: f64, sigma: f64, f_hz: f64, phase: f64, offset: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = k as f64 * DT;
            offset + amp * (sigma * t).exp() * (TAU * f_hz * t + phase).cos()
        })
        .collect()
}

fn opts() -> DofOptions {
    DofOptions::with_noise_floor(1e-6)
}

#[test]
fn decaying_oscillation_recovers_rate_frequency_and_damping() {
    // Table 10.2 pitch: ω_α = 13.89 rad/s, ζ_α = 0.014 → σ = −ζω, ω_d = ω√(1−ζ²).
    let (w, z): (f64, f64) = (13.89, 0.014);
    let sigma = -z * w;
    let fd = w * (1.0 - z * z).sqrt() / TAU;
    let x = damped(1200, 0.02, sigma, fd, 0.3, 1e-3);
    let d = analyze_dof(&x, DT, &opts()).unwrap();
    eprintln!("{:?}", d);
    assert_eq!(d.verdict, Verdict::Decaying);
    assert!(d.oscillatory);
    assert!(d.extrema > 20);
    assert_relative_eq!(d.growth_rate_1_s.unwrap(), sigma, max_relative = 0.02);
    assert_relative_eq!(d.frequency_hz.unwrap(), fd, max_relative = 0.002);
    assert_relative_eq!(d.damping_ratio.unwrap(), z, max_relative = 0.02);
    // The largest sample is the first one: 1e-3 + 0.02 cos 0.3.
    assert_relative_eq!(d.peak_abs, 1e-3 + 0.02 * 0.3f64.cos(), max_relative = 1e-12);
}

#[test]
fn growing_oscillation_is_flutter() {
    let x = damped(1200, 1e-3, 0.35, 1.9, 1.0, 0.0);
    let d = analyze_dof(&x, DT, &opts()).unwrap();
    eprintln!("{:?}", d);
    assert_eq!(d.verdict, Verdict::Fluttering);
    assert_relative_eq!(d.growth_rate_1_s.unwrap(), 0.35, max_relative = 0.02);
    assert_relative_eq!(d.frequency_hz.unwrap(), 1.9, max_relative = 0.002);
    assert!(d.damping_ratio.unwrap() < 0.0);
}

#[test]
fn constant_amplitude_is_neutral() {
    let x = damped(1200, 5e-3, 0.0, 2.2, 0.0, 0.0);
    let d = analyze_dof(&x, DT, &opts()).unwrap();
    eprintln!("{:?}", d);
    assert_eq!(d.verdict, Verdict::Neutral);
    assert!(d.growth_rate_1_s.unwrap().abs() < 2e-3);
}

#[test]
fn exponential_ramps_are_divergence_or_decay() {
    // Monotonic departure x = c + a e^{λt}, λ = 0.8 1/s: divergence.
    let x: Vec<f64> = (0..1200)
        .map(|k| 2e-3 + 1e-3 * (0.8 * k as f64 * DT).exp())
        .collect();
    let d = analyze_dof(&x, DT, &opts()).unwrap();
    eprintln!("{:?}", d);
    assert_eq!(d.verdict, Verdict::Diverging);
    assert!(!d.oscillatory);
    assert_relative_eq!(d.growth_rate_1_s.unwrap(), 0.8, max_relative = 0.01);
    // Negative ramp (pitch diverging nose-down) too.
    let xn: Vec<f64> = x.iter().map(|v| -v).collect();
    let dn = analyze_dof(&xn, DT, &opts()).unwrap();
    eprintln!("{:?}", dn);
    assert_eq!(dn.verdict, Verdict::Diverging);
    assert_relative_eq!(dn.growth_rate_1_s.unwrap(), 0.8, max_relative = 0.01);
    // Overdamped return x = 0.02 e^{−1.5 t}: decaying, non-oscillatory.
    let y: Vec<f64> = (0..1200)
        .map(|k| 0.02 * (-1.5 * k as f64 * DT).exp())
        .collect();
    let dy = analyze_dof(&y, DT, &opts()).unwrap();
    eprintln!("{:?}", dy);
    assert_eq!(dy.verdict, Verdict::Decaying);
    assert!(!dy.oscillatory);
    assert_relative_eq!(dy.growth_rate_1_s.unwrap(), -1.5, max_relative = 0.01);
}

#[test]
fn quantized_noisy_laser_signal_still_gives_the_rate() {
    // Heave flutter seen through 0.1 mm quantization with ±0.05 mm deterministic noise.
    let mut seed = 12345u64;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-4
    };
    let x: Vec<f64> = damped(1200, 3e-3, 0.25, 1.75, 0.0, 0.0)
        .into_iter()
        .map(|v| ((v + noise()) * 1e4).round() / 1e4)
        .collect();
    let o = DofOptions::with_noise_floor(1e-4);
    let d = analyze_dof(&x, DT, &o).unwrap();
    eprintln!("{:?}", d);
    assert_eq!(d.verdict, Verdict::Fluttering);
    assert_relative_eq!(d.growth_rate_1_s.unwrap(), 0.25, max_relative = 0.05);
    assert_relative_eq!(d.frequency_hz.unwrap(), 1.75, max_relative = 0.005);
}

#[test]
fn run_verdict_is_the_worst_non_quiet_dof() {
    let n = 1200;
    let h = damped(n, 5e-3, -0.1, 1.74, 0.0, 0.0);
    let a = damped(n, 1e-3, 0.2, 2.1, 0.0, 0.0);
    let b = vec![1e-9; n]; // roll at rest (round-off level)
    let r = classify_run(&h, &a, &b, DT, &ClassifyOptions::default()).unwrap();
    assert_eq!(r.h.verdict, Verdict::Decaying);
    assert_eq!(r.alpha.verdict, Verdict::Fluttering);
    assert!(r.beta.quiet);
    assert_eq!(r.verdict, Verdict::Fluttering);

    let a2 = damped(n, 1e-3, -0.3, 2.1, 0.0, 0.0);
    let r2 = classify_run(&h, &a2, &b, DT, &ClassifyOptions::default()).unwrap();
    assert_eq!(r2.verdict, Verdict::Decaying);

    let div: Vec<f64> = (0..n).map(|k| 1e-4 * (1.2 * k as f64 * DT).exp()).collect();
    let r3 = classify_run(&h, &a, &div, DT, &ClassifyOptions::default()).unwrap();
    assert_eq!(r3.beta.verdict, Verdict::Diverging);
    assert_eq!(r3.verdict, Verdict::Diverging);

    let z = vec![0.0; n];
    let r4 = classify_run(&z, &z, &z, DT, &ClassifyOptions::default()).unwrap();
    assert!(r4.h.quiet && r4.alpha.quiet && r4.beta.quiet);
    assert_eq!(r4.verdict, Verdict::Neutral);
}

#[test]
fn coupled_two_mode_response_reports_the_dominant_mode() {
    // Heave dominated by its mode (1.74 Hz) with a small pitch-mode (2.21 Hz) contribution.
    let n = 1200;
    let h1 = damped(n, 5e-3, -0.04, 1.74, 0.0, 0.0);
    let h2 = damped(n, 4e-4, -0.2, 2.21, 0.5, 0.0);
    let h: Vec<f64> = h1.iter().zip(&h2).map(|(a, b)| a + b).collect();
    let d = analyze_dof(&h, DT, &DofOptions::with_noise_floor(1e-6)).unwrap();
    eprintln!("{:?}", d);
    assert_eq!(d.verdict, Verdict::Decaying);
    assert_relative_eq!(d.frequency_hz.unwrap(), 1.74, max_relative = 0.01);
    assert_relative_eq!(d.growth_rate_1_s.unwrap(), -0.04, epsilon = 0.015);
}

/// Issue 22: a record shorter than `min_cycles` periods of the lowest mode gets no verdict,
/// and says why; the same signal, long enough, gets its verdict.
#[test]
fn a_record_too_short_for_its_lowest_mode_is_undetermined() {
    // A slowly decaying 1.9 Hz pitch oscillation (ζ = 0.01), lowest mode 1.87 Hz.
    let (f, z) = (1.9f64, 0.01f64);
    let sigma = -z * TAU * f;
    let o = opts().with_lowest_mode_hz(Some(1.87));
    let short = damped(400, 1e-3, sigma, f, 0.4, 0.0); // 2 s: 3.7 cycles of 1.87 Hz
    let d = analyze_dof(&short, DT, &o).unwrap();
    assert_eq!(d.verdict, Verdict::Undetermined, "{d:?}");
    let why = d.undetermined.as_deref().unwrap();
    assert!(why.starts_with("record too short (3.7 cycles"), "{why}");
    assert!(why.contains("1.87 Hz") && why.contains("needs 6"), "{why}");
    let long = damped(1600, 1e-3, sigma, f, 0.4, 0.0); // 8 s: 15 cycles
    let d = analyze_dof(&long, DT, &o).unwrap();
    assert_eq!(d.verdict, Verdict::Decaying, "{d:?}");
    assert!(d.undetermined.is_none());
    // Its ζ interval holds the signal's ζ = −σ / √(σ² + ω_d²) (ω_d = 2π f here).
    let wd = TAU * f;
    let z_true = -sigma / (sigma * sigma + wd * wd).sqrt();
    let (lo, hi) = d.damping_ratio_interval.unwrap();
    assert!(
        lo <= z_true + 1e-9 && z_true - 1e-9 <= hi,
        "{lo} {hi} vs {z_true}"
    );
    assert!((z_true - z).abs() < 1e-4);
}

/// Issue 22: half a cycle of a 1.9 Hz mode (a run cut at 0.25 s) looks like a monotonic
/// departure; it is not static divergence.
#[test]
fn a_cut_record_is_not_divergence() {
    let x = damped(50, 1e-3, 0.0, 1.9, 0.0, 0.0); // 0.25 s of cos: a monotonic fall
    let plain = analyze_dof(&x, DT, &opts()).unwrap();
    assert_ne!(plain.verdict, Verdict::Undetermined, "{plain:?}");
    let d = analyze_dof(&x, DT, &opts().with_lowest_mode_hz(Some(1.87))).unwrap();
    assert_eq!(d.verdict, Verdict::Undetermined, "{d:?}");
    let r = classify_run(
        &x,
        &x,
        &x,
        DT,
        &ClassifyOptions::with_lowest_mode_hz(Some(1.87)),
    )
    .unwrap();
    assert_eq!(r.verdict, Verdict::Undetermined);
    assert!(
        r.undetermined
            .as_deref()
            .unwrap()
            .contains("record too short"),
        "{r:?}"
    );
}

/// Issue 22: a growth rate the record cannot tell from zero (noise on the envelope) is
/// undetermined, with the interval; a clear one keeps its verdict.
#[test]
fn a_growth_rate_within_its_error_is_undetermined() {
    let mut seed = 99u64;
    let mut noise = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6e-4
    };
    let mut noisy = |sigma: f64| -> Vec<f64> {
        damped(1200, 1e-3, sigma, 1.9, 0.0, 0.0)
            .into_iter()
            .map(|v| v + noise())
            .collect()
    };
    let o = DofOptions::with_noise_floor(1e-4);
    // σ = 0.01 1/s (ζ = −8e-4, outside the neutral band) under ±0.3 mm of noise.
    let d = analyze_dof(&noisy(0.01), DT, &o).unwrap();
    assert_eq!(d.verdict, Verdict::Undetermined, "{d:?}");
    assert!(
        d.undetermined
            .as_deref()
            .unwrap()
            .contains("does not exclude 0")
    );
    let (lo, hi) = d.damping_ratio_interval.unwrap();
    assert!(lo < 0.0 && hi > 0.0, "{lo} {hi}");
    // σ = 0.3 1/s under the same noise: flutter.
    let d = analyze_dof(&noisy(0.3), DT, &o).unwrap();
    assert_eq!(d.verdict, Verdict::Fluttering, "{d:?}");
}
