//! Test helpers: a small fixed-step RK4, zero-crossing frequency measurement, test RFAs.
#![allow(dead_code)]

use aero_rfa::rfa::RogerRfa;
use plant::{AeroParams, AeroelasticDeck, DeckStructure, DofLocks, FlapInputs, SectionWinds};

/// An RFA with made-up but non-trivial coefficients and two lag poles (tests only).
pub fn test_rfa() -> RogerRfa {
    RogerRfa::new(
        vec![0.3, 1.1],
        [[0.2, -6.0, -1.5, -0.7], [0.05, 1.4, 0.4, 0.15]],
        [[-6.0, -1.6, -0.9, -0.3], [1.5, -0.4, -0.2, 0.1]],
        [[-1.2, 0.05, -0.1, -0.04], [0.02, -0.08, 0.01, 0.02]],
        vec![
            [[0.4, -0.6, 0.2, 0.1], [-0.1, 0.2, -0.05, 0.03]],
            [[-0.3, 0.5, -0.1, 0.05], [0.08, -0.1, 0.04, -0.02]],
        ],
    )
    .unwrap()
}

/// [`test_rfa`] without its apparent-mass term (A2 = 0): in still air a deck with it has no
/// aerodynamic load at all (the apparent mass is the one load that does not vanish with U),
/// so the structure's own closed forms (M, C, K alone) hold exactly. The lag states are
/// still there (frozen in still air).
pub fn test_rfa_without_apparent_mass() -> RogerRfa {
    let t = test_rfa();
    RogerRfa::new(
        t.poles().to_vec(),
        *t.a0(),
        *t.a1(),
        [[0.0; 4]; 2],
        t.lags().to_vec(),
    )
    .unwrap()
}

/// An RFA with only an apparent-mass term on heave: A2[L][h] = a2_hh.
pub fn apparent_mass_rfa(a2_hh: f64) -> RogerRfa {
    let z = [[0.0; 4]; 2];
    let mut a2 = z;
    a2[0][0] = a2_hh;
    RogerRfa::new(vec![], z, z, a2, vec![]).unwrap()
}

/// A SmartBridge deck (four sections) with `rfa` on every section.
pub fn deck(
    structure: DeckStructure,
    flap_inertia: Option<plant::FlapInertia>,
    rfa: &RogerRfa,
    locks: DofLocks,
) -> AeroelasticDeck {
    let sections = plant::smartbridge_sections(flap_inertia);
    let n = sections.len();
    AeroelasticDeck::new(
        structure,
        sections,
        vec![rfa.clone(); n],
        AeroParams::smartbridge(),
        locks,
    )
    .expect("valid deck")
}

/// Integrate `deck` from `x0` for `n` steps of `dt` with RK4 at constant inputs; calls
/// `probe(step, x)` after every step (and at step 0).
pub fn simulate(
    deck: &AeroelasticDeck,
    x0: &[f64],
    flaps: &FlapInputs,
    wind: &SectionWinds,
    dt: f64,
    n: usize,
    mut probe: impl FnMut(usize, &[f64]),
) -> Vec<f64> {
    let m = deck.n_states();
    let mut x = x0.to_vec();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
    );
    probe(0, &x);
    for step in 1..=n {
        deck.rhs(&x, flaps, wind, &mut k1);
        for i in 0..m {
            tmp[i] = x[i] + 0.5 * dt * k1[i];
        }
        deck.rhs(&tmp, flaps, wind, &mut k2);
        for i in 0..m {
            tmp[i] = x[i] + 0.5 * dt * k2[i];
        }
        deck.rhs(&tmp, flaps, wind, &mut k3);
        for i in 0..m {
            tmp[i] = x[i] + dt * k3[i];
        }
        deck.rhs(&tmp, flaps, wind, &mut k4);
        for i in 0..m {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        probe(step, &x);
    }
    x
}

/// Frequency (Hz) of a sampled oscillation from its zero crossings (linear interpolation).
pub fn zero_crossing_frequency_hz(samples: &[f64], dt: f64) -> f64 {
    let mut crossings = Vec::new();
    for i in 1..samples.len() {
        let (a, b) = (samples[i - 1], samples[i]);
        if (a < 0.0 && b >= 0.0) || (a > 0.0 && b <= 0.0) {
            let t = (i - 1) as f64 + a / (a - b);
            crossings.push(t * dt);
        }
    }
    assert!(crossings.len() >= 3, "too few zero crossings");
    let span = crossings[crossings.len() - 1] - crossings[0];
    (crossings.len() - 1) as f64 / (2.0 * span)
}

/// Largest real part of the eigenvalues of the deck's state matrix at wind `u` (m/s, all
/// sections), flaps fixed: the state matrix column by column from `rhs` at unit states, then a
/// capped real Schur decomposition (an uncapped one did not return on these matrices).
pub fn max_real_part(deck: &AeroelasticDeck, u: f64) -> f64 {
    let n = deck.n_states();
    let n4 = deck.n_sections();
    let (flaps, wind) = (FlapInputs::zeros(n4), SectionWinds::uniform(n4, u));
    let mut a = nalgebra::DMatrix::zeros(n, n);
    let mut x = vec![0.0; n];
    let mut dx = vec![0.0; n];
    for i in 0..n {
        x.fill(0.0);
        x[i] = 1.0;
        deck.rhs(&x, &flaps, &wind, &mut dx);
        for r in 0..n {
            a[(r, i)] = dx[r];
        }
    }
    nalgebra::linalg::Schur::try_new(a, 1e-13, 100_000)
        .expect("Schur decomposition converges")
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max)
}
