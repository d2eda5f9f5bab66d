//! The closed-form cubic of Theodorsen's method against known roots and against the
//! companion matrix's eigenvalues (the method it replaced).

use flutter::theodorsen::{cubic_roots, positive_real_roots};
use nalgebra::Matrix3;
use num_complex::Complex64;

/// A deterministic stream in [0, 1).
fn stream(mut u: u64) -> impl FnMut() -> f64 {
    move || {
        u ^= u << 13;
        u ^= u >> 7;
        u ^= u << 17;
        (u >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

/// Cubics built from three real roots, or one real root and a complex pair, spread over
/// magnitudes 1e-3..1e3: every root is found to 1e-9 of the largest root's size (the
/// closed form before any polishing), and the positive real ones by `positive_real_roots`
/// to 1e-12.
#[test]
fn cubic_roots_recover_known_roots() {
    let mut rnd = stream(0x2545_F491_4F6C_DD1D);
    let mut worst = 0.0f64;
    for case in 0..20_000 {
        let scale = 10f64.powf(6.0 * rnd() - 3.0);
        let r1 = scale * (2.0 * rnd() - 1.0);
        let roots: [Complex64; 3] = if case % 2 == 0 {
            [r1, scale * (2.0 * rnd() - 1.0), scale * (2.0 * rnd() - 1.0)]
                .map(|r| Complex64::new(r, 0.0))
        } else {
            let (re, im) = (scale * (2.0 * rnd() - 1.0), scale * (0.05 + rnd()));
            [
                Complex64::new(r1, 0.0),
                Complex64::new(re, im),
                Complex64::new(re, -im),
            ]
        };
        // (x − r1)(x − r2)(x − r3) = x³ + a2 x² + a1 x + a0
        let [p, q, r] = roots;
        let a2 = -(p + q + r);
        let a1 = p * q + q * r + r * p;
        let a0 = -(p * q * r);
        let got = sorted(cubic_roots(a0.re, a1.re, a2.re).to_vec());
        let want = sorted(roots.to_vec());
        let size = roots.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if case % 2 == 0 {
            // Well-separated real roots only (near-double roots are ill-conditioned).
            let mut re: Vec<f64> = roots.iter().map(|z| z.re).collect();
            re.sort_by(f64::total_cmp);
            if (re[1] - re[0]).min(re[2] - re[1]) < 0.05 * size {
                continue;
            }
        }
        for (g, w) in got.iter().zip(&want) {
            worst = worst.max((g - w).norm() / size);
        }
        let c = [a0.re, a1.re, a2.re, 1.0];
        let mut pos: Vec<f64> = roots
            .iter()
            .filter(|z| z.im == 0.0 && z.re > 0.0)
            .map(|z| z.re)
            .collect();
        pos.sort_by(f64::total_cmp);
        let found = positive_real_roots(&c);
        assert_eq!(found.len(), pos.len(), "{roots:?}: {found:?}");
        for (f, w) in found.iter().zip(&pos) {
            assert!((f - w).abs() <= 1e-12 * size, "{roots:?}: {found:?}");
        }
    }
    println!("worst |root error| / size = {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}

/// On random cubics the closed form and the companion matrix's eigenvalues agree.
#[test]
fn cubic_roots_match_the_companion_matrix() {
    let mut rnd = stream(0x9E37_79B9_7F4A_7C15);
    let mut worst = 0.0f64;
    for _ in 0..20_000 {
        let [a0, a1, a2] = [0; 3].map(|_| 10f64.powf(4.0 * rnd() - 2.0) * (2.0 * rnd() - 1.0));
        let m = Matrix3::new(0.0, 0.0, -a0, 1.0, 0.0, -a1, 0.0, 1.0, -a2);
        let want = sorted(m.complex_eigenvalues().iter().copied().collect());
        let got = sorted(cubic_roots(a0, a1, a2).to_vec());
        let size = want.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let disc_gap = {
            // distance between the closest two roots: near-double roots are ill-conditioned
            let d = |i: usize, j: usize| (want[i] - want[j]).norm();
            d(0, 1).min(d(1, 2)).min(d(0, 2))
        };
        if disc_gap < 1e-3 * size {
            continue;
        }
        for (g, w) in got.iter().zip(&want) {
            worst = worst.max((g - w).norm() / size);
        }
    }
    println!("worst |closed form − companion| / size = {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}
