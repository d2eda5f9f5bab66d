//! Eq 5.1 (Table 5.1): f_h = 3.5 Hz, f_α = 4.7 Hz from the springs, and the same two
//! frequencies measured from a simulated free vibration of the assembled model at U = 0.

mod common;

use plant::{
    DofLocks, FlapInputs, IdentifiedStructure, LaserArray, ModalStructure, Release, RigStructure,
    SectionWinds,
};

fn within(value: f64, expected: f64, rel: f64) -> bool {
    ((value - expected) / expected).abs() <= rel
}

#[test]
fn eq_5_1_from_springs() {
    let rig = RigStructure::table_5_1();
    let (fh, fa) = rig.frequencies_hz();
    assert!(within(fh, 3.5, 0.01), "f_h = {fh} Hz");
    assert!(within(fa, 4.7, 0.01), "f_α = {fa} Hz");
    let s = rig.to_structure().unwrap();
    // K_h = 8k, K_α = 8 k a².
    assert!((s.heave_stiffness_n_per_m - 8.0 * 1298.0).abs() < 1e-9);
    assert!((s.pitch_stiffness_n_m_per_rad - 8.0 * 1298.0 * 0.29 * 0.29).abs() < 1e-9);
}

/// Free vibration after an upwind-edge release: h and α oscillate (uncoupled without
/// eccentricity) at f_h and f_α; measured from zero crossings.
#[test]
fn eq_5_1_from_simulated_free_vibration() {
    let structure = RigStructure::table_5_1().to_structure().unwrap();
    let deck = common::deck(
        structure,
        None,
        &common::test_rfa_without_apparent_mass(),
        DofLocks::default(),
    );
    let lasers = LaserArray::smartbridge();
    let x0 = Release::seed_identification()
        .initial_state(&deck, &lasers)
        .unwrap();
    assert!(
        x0[0] < 0.0 && x0[1] > 0.0,
        "upwind edge up: h < 0, α > 0: {x0:?}"
    );
    let n4 = deck.n_sections();
    let (dt, n) = (1e-3, 4000);
    let (mut h, mut a) = (Vec::new(), Vec::new());
    common::simulate(
        &deck,
        &x0,
        &FlapInputs::zeros(n4),
        &SectionWinds::uniform(n4, 0.0),
        dt,
        n,
        |_, x| {
            h.push(x[0]);
            a.push(x[1]);
        },
    );
    let fh = common::zero_crossing_frequency_hz(&h, dt);
    let fa = common::zero_crossing_frequency_hz(&a, dt);
    eprintln!("simulated f_h = {fh:.4} Hz, f_α = {fa:.4} Hz");
    assert!(within(fh, 3.5, 0.01), "f_h = {fh} Hz");
    assert!(within(fa, 4.7, 0.01), "f_α = {fa} Hz");
    // And against the closed form of the spring model itself, tighter.
    let (fh0, fa0) = RigStructure::table_5_1().frequencies_hz();
    assert!(within(fh, fh0, 1e-3) && within(fa, fa0, 1e-3));
}

/// Table 10.2 → totals → per unit span is the identity; the simulated frequencies are
/// Table 10.2's ω_h, ω_α.
#[test]
fn table_10_2_round_trip_and_frequencies() {
    let s = IdentifiedStructure::table_10_2().to_structure().unwrap();
    let (m, ecc) = s.to_modal();
    let t = ModalStructure::TABLE_10_2;
    for (a, b) in [
        (m.mass_kg_per_m, t.mass_kg_per_m),
        (m.inertia_kg_m2_per_m, t.inertia_kg_m2_per_m),
        (m.omega_h_rad_s, t.omega_h_rad_s),
        (m.omega_a_rad_s, t.omega_a_rad_s),
        (m.zeta_h, t.zeta_h),
        (m.zeta_a, t.zeta_a),
    ] {
        assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
    }
    assert!(ecc.is_none());
    assert!((s.mass_kg - 17.92 * 1.8).abs() < 1e-12);

    let deck = common::deck(
        s,
        None,
        &common::test_rfa_without_apparent_mass(),
        DofLocks::default(),
    );
    let x0 = Release::seed_identification()
        .initial_state(&deck, &LaserArray::smartbridge())
        .unwrap();
    let n4 = deck.n_sections();
    let dt = 2e-3;
    let (mut h, mut a) = (Vec::new(), Vec::new());
    common::simulate(
        &deck,
        &x0,
        &FlapInputs::zeros(n4),
        &SectionWinds::uniform(n4, 0.0),
        dt,
        3000,
        |_, x| {
            h.push(x[0]);
            a.push(x[1]);
        },
    );
    let tau = std::f64::consts::TAU;
    let wh = tau * common::zero_crossing_frequency_hz(&h, dt);
    let wa = tau * common::zero_crossing_frequency_hz(&a, dt);
    assert!(within(wh, 10.94, 2e-3), "ω_h = {wh}");
    assert!(within(wa, 13.89, 2e-3), "ω_α = {wa}");
}

/// Table 14.1 read as totals over the 1.8 m deck.
#[test]
fn table_14_1_totals() {
    let s = IdentifiedStructure::table_14_1().to_structure().unwrap();
    assert!((s.mass_kg - 30.5).abs() < 1e-12);
    assert!((s.pitch_inertia_kg_m2 - 1.02).abs() < 1e-12);
    let [wh, wa, _] = s.uncoupled_frequencies_rad_s();
    assert!((wh - 11.85).abs() < 1e-12 && (wa - 14.75).abs() < 1e-12);
    let (m, _) = s.to_modal();
    assert!((m.zeta_h - 0.006).abs() < 1e-15 && (m.zeta_a - 0.015).abs() < 1e-15);
}

/// The roll estimate follows its documented geometry: I_β = 14.1·1.8²/12 + 7.4·1.1225²,
/// K_β = 8k (l/2)².
#[test]
fn roll_estimate_from_rig_geometry() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let r = s.roll.unwrap();
    let ib = 14.1 * 1.8 * 1.8 / 12.0 + 7.4 * 1.1225 * 1.1225;
    assert!((r.inertia_kg_m2 - ib).abs() < 1e-12, "{}", r.inertia_kg_m2);
    assert!((r.stiffness_n_m_per_rad - 8.0 * 1298.0 * 1.1225 * 1.1225).abs() < 1e-9);
    // Simulated roll frequency after a corner release, with heave and pitch locked.
    let deck = common::deck(
        s,
        None,
        &common::test_rfa_without_apparent_mass(),
        DofLocks {
            heave: true,
            pitch: true,
            roll: false,
        },
    );
    let x0 = Release::Corner {
        corner: plant::Corner::L1,
        height_mm: 10.0,
    }
    .initial_state(&deck, &LaserArray::smartbridge())
    .unwrap();
    assert!(x0[0] == 0.0 && x0[1] == 0.0 && x0[2] > 0.0);
    let n4 = deck.n_sections();
    let dt = 1e-3;
    let mut b = Vec::new();
    common::simulate(
        &deck,
        &x0,
        &FlapInputs::zeros(n4),
        &SectionWinds::uniform(n4, 0.0),
        dt,
        2000,
        |_, x| b.push(x[2]),
    );
    let fb = common::zero_crossing_frequency_hz(&b, dt);
    let fb0 = (r.stiffness_n_m_per_rad / r.inertia_kg_m2).sqrt() / std::f64::consts::TAU;
    assert!(within(fb, fb0, 1e-3), "f_β = {fb} vs {fb0}");
}
