//! Flap inertia under the seed's delayed control (ch. 10.3.2, Table 10.3): in still air, with
//! the flaps following the pitch, α_x(t) = A α(t − τ) (A = 1.2, τ = 135 ms), the flaps'
//! inertia (Eq 9.5, Table 10.4) changes the pitch damping and stiffness. Table 10.3's
//! reconstruction (Eq 10.13): C_mech(2,2) = 0.73 with one flap array, 1.07 with both
//! (0.40 without control), K_mech(2,2) = 194.50 with one array (192.99 without). We simulate
//! the Table 10.2 deck with heave locked, measure the decay rate σ and damped frequency ω_d
//! of pitch, and compare 2σ and ω_d² + σ² to those numbers.

mod common;

use plant::{DofLocks, FlapInertia, FlapInputs, IdentifiedStructure, SectionWinds};

#[derive(Clone, Copy)]
enum Arrays {
    None,
    Leading,
    Trailing,
    Both,
}

/// Simulate and return (C22 = 2σ, K22 = ω_d² + σ²) of the pitch decay.
#[expect(
    clippy::too_many_lines,
    reason = "a hand-written march with the delayed law, independent of the engine, in one body"
)]
fn pitch_decay(arrays: Arrays) -> (f64, f64) {
    let s = IdentifiedStructure::table_10_2().to_structure().unwrap();
    let deck = common::deck(
        s,
        Some(FlapInertia::TABLE_10_4),
        &common::test_rfa_without_apparent_mass(),
        DofLocks {
            heave: true,
            pitch: false,
            roll: true,
        },
    );
    let n4 = deck.n_sections();
    let wind = SectionWinds::uniform(n4, 0.0);
    let (gain, dt, delay) = (1.2, 1e-3, 135usize);
    let n = 8000;
    let a0 = 0.02;
    let mut x = deck.zero_state();
    x[1] = a0;
    // History of (α, α̇, α̈) at the step points; before release the deck is held at rest.
    let mut hist: Vec<[f64; 3]> = Vec::with_capacity(n + 1);
    let delayed = |hist: &Vec<[f64; 3]>, n_now: usize, c: f64| -> [f64; 3] {
        let t = n_now as f64 + c - delay as f64;
        if t <= 0.0 {
            return [a0, 0.0, 0.0];
        }
        let i = t.floor() as usize;
        let f = t - i as f64;
        if f == 0.0 {
            return hist[i];
        }
        let (p, q) = (hist[i], hist[i + 1]);
        // Cubic Hermite for α (slopes α̇) and α̇ (slopes α̈); linear for α̈.
        let h = |y0: f64, y1: f64, d0: f64, d1: f64| {
            let (f2, f3) = (f * f, f * f * f);
            (2.0 * f3 - 3.0 * f2 + 1.0) * y0
                + (f3 - 2.0 * f2 + f) * dt * d0
                + (-2.0 * f3 + 3.0 * f2) * y1
                + (f3 - f2) * dt * d1
        };
        [
            h(p[0], q[0], p[1], q[1]),
            h(p[1], q[1], p[2], q[2]),
            p[2] + f * (q[2] - p[2]),
        ]
    };
    let flaps_at = |d: [f64; 3]| {
        let mut fl = FlapInputs::zeros(n4);
        let m = plant::FlapMotion {
            angle_rad: gain * d[0],
            rate_rad_s: gain * d[1],
            accel_rad_s2: gain * d[2],
        };
        for p in &mut fl.sections {
            if matches!(arrays, Arrays::Leading | Arrays::Both) {
                p.leading = m;
            }
            if matches!(arrays, Arrays::Trailing | Arrays::Both) {
                p.trailing = m;
            }
        }
        fl
    };
    let m = deck.n_states();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
    );
    let mut alpha = Vec::with_capacity(n + 1);
    for step in 0..=n {
        let fl0 = flaps_at(delayed(&hist, step, 0.0));
        let acc = deck.accelerations(&x, &fl0, &wind);
        hist.push([x[1], x[4], acc[1]]);
        alpha.push(x[1]);
        if step == n {
            break;
        }
        let flh = flaps_at(delayed(&hist, step, 0.5));
        let fl1 = flaps_at(delayed(&hist, step, 1.0));
        deck.rhs(&x, &fl0, &wind, &mut k1);
        for i in 0..m {
            tmp[i] = x[i] + 0.5 * dt * k1[i];
        }
        deck.rhs(&tmp, &flh, &wind, &mut k2);
        for i in 0..m {
            tmp[i] = x[i] + 0.5 * dt * k2[i];
        }
        deck.rhs(&tmp, &flh, &wind, &mut k3);
        for i in 0..m {
            tmp[i] = x[i] + dt * k3[i];
        }
        deck.rhs(&tmp, &fl1, &wind, &mut k4);
        for i in 0..m {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    // Skip the first second (delay start-up), then fit ln|peak| against time.
    let skip = 1000;
    let tail = &alpha[skip..];
    let (mut ts, mut ls) = (Vec::new(), Vec::new());
    for i in 1..tail.len() - 1 {
        let (a, b, c) = (tail[i - 1].abs(), tail[i].abs(), tail[i + 1].abs());
        if b > a && b >= c {
            // parabolic peak refinement
            let d = 0.5 * (a - c) / (a - 2.0 * b + c);
            ts.push((i as f64 + d) * dt);
            ls.push((b - 0.25 * (a - c) * d).ln());
        }
    }
    let nn = ts.len() as f64;
    let (mt, ml) = (ts.iter().sum::<f64>() / nn, ls.iter().sum::<f64>() / nn);
    let slope = ts
        .iter()
        .zip(&ls)
        .map(|(t, l)| (t - mt) * (l - ml))
        .sum::<f64>()
        / ts.iter().map(|t| (t - mt).powi(2)).sum::<f64>();
    let sigma = -slope;
    let wd = std::f64::consts::TAU * common::zero_crossing_frequency_hz(tail, dt);
    (2.0 * sigma, wd * wd + sigma * sigma)
}

/// The exact root of the pitch-only delay equation
/// (I + g e^{−sτ}) s² + C s + K = 0, g = n_arrays · A · I'_x · 1.8 m (Newton, complex).
fn characteristic_root(n_arrays: f64) -> (f64, f64) {
    use nalgebra::Complex;
    let m = plant::ModalStructure::TABLE_10_2;
    let span = 1.8;
    let (i, c, k) = (
        m.inertia_kg_m2_per_m * span,
        2.0 * m.inertia_kg_m2_per_m * span * m.zeta_a * m.omega_a_rad_s,
        m.inertia_kg_m2_per_m * span * m.omega_a_rad_s.powi(2),
    );
    let g = n_arrays * 1.2 * FlapInertia::TABLE_10_4.i_t_kg_m2_per_m * span;
    let tau = 0.135;
    let mut s = Complex::new(-m.zeta_a * m.omega_a_rad_s, m.omega_a_rad_s);
    for _ in 0..50 {
        let e = (-s * tau).exp();
        let f = (i + g * e) * s * s + c * s + k;
        let df = (i + g * e) * 2.0 * s - g * tau * e * s * s + c;
        s -= f / df;
    }
    (-2.0 * s.re, s.norm_sqr())
}

#[test]
fn flap_control_pitch_damping() {
    let (c0, k0) = pitch_decay(Arrays::None);
    let (cl, kl) = pitch_decay(Arrays::Leading);
    let (ct, kt) = pitch_decay(Arrays::Trailing);
    let (cb, _kb) = pitch_decay(Arrays::Both);
    eprintln!("C22: none {c0:.4}, leading {cl:.4}, trailing {ct:.4}, both {cb:.4}");
    eprintln!("K22: none {k0:.2}, leading {kl:.2}, trailing {kt:.2}");
    // Uncontrolled: 2 ζ_α ω_α = 0.389 (Table 10.1 estimation 0.40), ω_α² = 192.93.
    assert!((c0 / (2.0 * 0.014 * 13.89) - 1.0).abs() < 0.01, "{c0}");
    assert!((k0 / (13.89f64 * 13.89) - 1.0).abs() < 1e-3, "{k0}");
    // Independent: the exact root of the delay equation.
    let (c1, k1) = characteristic_root(1.0);
    let (c2, k2) = characteristic_root(2.0);
    let (_, kb) = pitch_decay(Arrays::Both);
    eprintln!("exact root: one array C22 {c1:.4} K22 {k1:.2}; both C22 {c2:.4} K22 {k2:.2}");
    for (sim, exact) in [(cl, c1), (ct, c1), (cb, c2), (kl, k1), (kt, k1), (kb, k2)] {
        assert!(
            (sim / exact - 1.0).abs() < 2e-3,
            "simulated {sim} vs exact {exact}"
        );
    }
    // Table 10.3, one array: measured C22 0.75 (leading) and 0.73 (trailing), reconstruction
    // 0.73; measured K22 194.37 / 194.52, reconstruction 194.50.
    assert!((cl / 0.75 - 1.0).abs() < 0.05, "C22 leading {cl} vs 0.75");
    assert!((ct / 0.73 - 1.0).abs() < 0.05, "C22 trailing {ct} vs 0.73");
    for k in [kl, kt] {
        assert!((k / 194.50 - 1.0).abs() < 2e-3, "K22 {k} vs 194.50");
    }
    // Both arrays: the seed's Eq 10.13 approximation (1.07) and measurement (1.04) are lower
    // than the exact delay dynamics of the same model; only the direction is checked here.
    assert!(cb > 1.04 && cb < 1.2, "C22 both {cb}");
    // K22 with both arrays: Table 10.3 reconstruction 196.0.
    assert!((kb / 196.0 - 1.0).abs() < 2e-3, "K22 both {kb} vs 196.0");
}
