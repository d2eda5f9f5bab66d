//! ERA and the Hilbert-envelope decay on free decays with known modes.

use super::common::{decay, white};
use analysis::sysid::*;

const DT: f64 = 0.005;
const MODES: [(f64, f64); 2] = [(3.5, 0.003), (4.7, 0.014)];

/// Two channels (heave-like and pitch-like) of two damped modes plus white noise of 1 % of
/// the first mode's amplitude.
fn two_mode_channels(n: usize, seed: u64) -> [Vec<f64>; 2] {
    let m1a = decay(n, DT, MODES[0].0, MODES[0].1, 1.0, 0.3);
    let m2a = decay(n, DT, MODES[1].0, MODES[1].1, 0.6, 1.0);
    let m1b = decay(n, DT, MODES[0].0, MODES[0].1, 0.4, 0.3);
    let m2b = decay(n, DT, MODES[1].0, MODES[1].1, -0.9, 1.0);
    let ea = white(n, 0.01, seed);
    let eb = white(n, 0.01, seed + 1);
    [
        (0..n).map(|k| m1a[k] + m2a[k] + ea[k]).collect(),
        (0..n).map(|k| m1b[k] + m2b[k] + eb[k]).collect(),
    ]
}

fn check(f: f64, z: f64, want: (f64, f64), what: &str) {
    assert!(
        (f / want.0 - 1.0).abs() < 0.005,
        "{what}: f {f} vs {}",
        want.0
    );
    assert!(
        (z / want.1 - 1.0).abs() < 0.10,
        "{what}: ζ {z} vs {}",
        want.1
    );
}

#[test]
fn era_finds_two_noisy_modes() {
    let n = 4000;
    for seed in [1u64, 2, 3] {
        let [a, b] = two_mode_channels(n, seed);
        // Default block rows: 4000 / 40 = 100.
        let res = era(&[&a, &b], DT, 4, &EraOptions::default()).unwrap();
        assert_eq!(res.modes.len(), 2, "{:?}", res.modes);
        for (m, want) in res.modes.iter().zip(MODES) {
            check(m.freq_hz, m.damping_ratio, want, "ERA");
        }
        // Shapes: mode 1 is (1, 0.4), mode 2 is (0.6, −0.9) → (−0.667, 1) after scaling.
        let s1 = &res.modes[0].shape;
        assert!(
            (s1[0].re - 1.0).abs() < 1e-9 && (s1[1].re - 0.4).abs() < 0.02,
            "{s1:?}"
        );
        let s2 = &res.modes[1].shape;
        assert!((s2[0].re + 0.6 / 0.9).abs() < 0.03, "{s2:?}");
        assert!(
            (res.modes[0].amplitude - 1.0).abs() < 0.05,
            "{}",
            res.modes[0].amplitude
        );
        assert!(
            (res.modes[1].amplitude - 0.9).abs() < 0.05,
            "{}",
            res.modes[1].amplitude
        );
        // The singular values drop after the 4 states.
        assert!(res.singular_values[3] > 10.0 * res.singular_values[4]);
    }
}

#[test]
fn era_with_a_larger_order_keeps_the_physical_modes_by_amplitude() {
    let [a, b] = two_mode_channels(4000, 9);
    let res = era(&[&a, &b], DT, 12, &EraOptions::default()).unwrap();
    let mut big: Vec<&Mode> = res.modes.iter().filter(|m| m.amplitude > 0.1).collect();
    big.sort_by(|x, y| x.freq_hz.total_cmp(&y.freq_hz));
    assert_eq!(big.len(), 2, "{:?}", res.modes);
    for (m, want) in big.iter().zip(MODES) {
        check(m.freq_hz, m.damping_ratio, want, "ERA order 12");
    }
    assert!(era(&[&a, &b[..10]], DT, 4, &EraOptions::default()).is_err());
    assert!(era(&[], DT, 4, &EraOptions::default()).is_err());
}

#[test]
fn envelope_decay_separates_the_two_modes_of_one_channel() {
    let n = 4000;
    for seed in [4u64, 5] {
        let [a, _] = two_mode_channels(n, seed);
        let d1 = envelope_decay(&a, DT, (3.0, 4.1), &EnvelopeOptions::default()).unwrap();
        check(d1.freq_hz, d1.damping_ratio, MODES[0], "envelope mode 1");
        let d2 = envelope_decay(&a, DT, (4.1, 5.4), &EnvelopeOptions::default()).unwrap();
        check(d2.freq_hz, d2.damping_ratio, MODES[1], "envelope mode 2");
        assert!(!d1.points.is_empty());
        // Constant damping: every window agrees within noise.
        for p in &d1.points {
            assert!((p.damping_ratio / MODES[0].1 - 1.0).abs() < 0.5, "{p:?}");
            assert!((p.freq_hz / MODES[0].0 - 1.0).abs() < 0.005, "{p:?}");
        }
    }
}

/// RK4 of ẍ + 2 ζ(a) ω ẋ + ω² x = 0 with ζ(a) = ζ0 + ζ1 a, a = √(x² + (ẋ/ω)²).
fn amplitude_dependent(n: usize, f: f64, z0: f64, z1: f64) -> Vec<f64> {
    let w = std::f64::consts::TAU * f;
    let acc = |x: f64, v: f64| {
        let a = (x * x + (v / w).powi(2)).sqrt();
        -2.0 * (z0 + z1 * a) * w * v - w * w * x
    };
    let sub = 10;
    let h = DT / sub as f64;
    let (mut x, mut v) = (1.0f64, 0.0f64);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(x);
        for _ in 0..sub {
            let (k1x, k1v) = (v, acc(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
    }
    out
}

#[test]
fn amplitude_dependent_damping_is_recovered_as_a_rising_trend() {
    let (z0, z1) = (0.002, 0.02);
    let x = amplitude_dependent(6000, 3.5, z0, z1);
    let e = white(x.len(), 0.002, 77);
    let y: Vec<f64> = x.iter().zip(&e).map(|(a, b)| a + b).collect();
    let opts = EnvelopeOptions {
        window_cycles: 6.0,
        ..EnvelopeOptions::default()
    };
    let d = envelope_decay(&y, DT, (2.5, 4.5), &opts).unwrap();
    assert!(d.points.len() >= 8, "{}", d.points.len());
    // Amplitudes fall in time, damping falls with them.
    let pts = &d.points;
    assert!(pts.windows(2).all(|w| w[1].amplitude < w[0].amplitude));
    // Straight line ζ = b0 + b1 a through the windowed points.
    let n = pts.len() as f64;
    let am = pts.iter().map(|p| p.amplitude).sum::<f64>() / n;
    let zm = pts.iter().map(|p| p.damping_ratio).sum::<f64>() / n;
    let b1 = pts
        .iter()
        .map(|p| (p.amplitude - am) * (p.damping_ratio - zm))
        .sum::<f64>()
        / pts.iter().map(|p| (p.amplitude - am).powi(2)).sum::<f64>();
    let b0 = zm - b1 * am;
    assert!((b1 / z1 - 1.0).abs() < 0.15, "slope {b1} vs {z1}");
    assert!((b0 - z0).abs() < 0.001, "intercept {b0} vs {z0}");
    for p in pts {
        let want = z0 + z1 * p.amplitude;
        assert!(
            (p.damping_ratio - want).abs() < 0.1 * want + 3e-4,
            "{p:?} vs {want}"
        );
        assert!((p.freq_hz / 3.5 - 1.0).abs() < 0.005, "{p:?}");
    }
}
