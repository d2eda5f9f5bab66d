//! Shared test signals.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// n samples of white Gaussian noise of standard deviation `sigma`.
pub fn white(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    let d = Normal::new(0.0, sigma).unwrap();
    (0..n).map(|_| d.sample(&mut r)).collect()
}

/// AR(1) series x[k] = ρ x[k−1] + e[k] with unit innovation variance, started stationary.
pub fn ar1(n: usize, rho: f64, seed: u64) -> Vec<f64> {
    let e = white(n, 1.0, seed);
    let mut x = Vec::with_capacity(n);
    let mut prev = e[0] / (1.0 - rho * rho).sqrt();
    x.push(prev);
    for v in &e[1..] {
        prev = rho * prev + v;
        x.push(prev);
    }
    x
}

/// Free decay of one mode: a e^{−ζωt} cos(ω_d t + φ), ω = 2π f (natural), t = k dt.
pub fn decay(n: usize, dt: f64, f_hz: f64, zeta: f64, a: f64, phase: f64) -> Vec<f64> {
    let w = std::f64::consts::TAU * f_hz;
    let wd = w * (1.0 - zeta * zeta).sqrt();
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            a * (-zeta * w * t).exp() * (wd * t + phase).cos()
        })
        .collect()
}
