//! Issue 22: a residual spectral peak resolved finely enough to name the deck's mode.

use analysis::sysid::{spectral_peak, welch};
use std::f64::consts::TAU;

#[test]
fn the_peak_of_a_mode_is_placed_within_its_resolution_not_at_the_first_welch_bin() {
    let dt = 0.005;
    let n = 4000; // 20 s at 200 Hz
    let mut seed = 7u64;
    let mut noise = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2
    };
    let x: Vec<f64> = (0..n)
        .map(|k| (TAU * 1.91 * k as f64 * dt).sin() * (-0.02 * k as f64 * dt).exp() + noise())
        .collect();
    // What compare printed: the Welch bins of 128 samples are 1.5625 Hz apart.
    let w = welch(&x, dt, 128).unwrap();
    assert_eq!(w.df_hz(), 1.5625);
    let p = spectral_peak(&x, dt, 0.2, 20.0, 8).unwrap().unwrap();
    assert!((p.resolution_hz - 0.1).abs() < 1e-12, "2 / 20 s");
    assert!((p.f_hz - 1.91).abs() < 0.01, "{p:?}");
    // 6 s of the same: a coarser, stated resolution, the peak still within it.
    let p6 = spectral_peak(&x[..1200], dt, 0.2, 20.0, 8)
        .unwrap()
        .unwrap();
    assert!((p6.resolution_hz - 1.0 / 3.0).abs() < 1e-12);
    assert!((p6.f_hz - 1.91).abs() < p6.resolution_hz / 4.0, "{p6:?}");
    // No bin in the band: none.
    assert!(spectral_peak(&x, dt, 150.0, 160.0, 1).unwrap().is_none());
}
