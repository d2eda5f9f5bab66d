//! The assembled model: energy conservation, aerodynamic loads and apparent mass against
//! hand calculations, lag-state dynamics, DOF locks, flap inertia (Eq 9.5) and reactions.

#![allow(clippy::needless_range_loop)]

mod common;

use aero_rfa::rfa::RogerRfa;
use nalgebra::{Matrix3, Vector3};
use plant::model::N_DECK_STATES;
use plant::{
    DeckStructure, DofLocks, Eccentricity, FlapInertia, FlapInputs, FlapPair, LaserArray, Release,
    RigStructure, SectionWinds,
};

fn undamped_eccentric() -> DeckStructure {
    let mut rig = RigStructure::table_5_1();
    rig.zeta_h = 0.0;
    rig.zeta_a = 0.0;
    rig.roll.as_mut().unwrap().zeta_b = 0.0;
    rig.eccentricity = Some(Eccentricity { r_e_m: -0.02 });
    rig.to_structure().unwrap()
}

/// No damping, no wind: dE/dt = ẋᵀ M ẍ + ẋᵀ K x = 0 from rhs at arbitrary states, and E is
/// conserved along an RK4 trajectory to the integrator's accuracy.
#[test]
fn energy_conserved_without_damping_and_wind() {
    let deck = common::deck(
        undamped_eccentric(),
        Some(FlapInertia::TABLE_10_4),
        &common::test_rfa_without_apparent_mass(),
        DofLocks::default(),
    );
    let n4 = deck.n_sections();
    let (flaps, wind) = (FlapInputs::zeros(n4), SectionWinds::uniform(n4, 0.0));
    let mut dx = vec![0.0; deck.n_states()];
    let sm = deck.structural_matrices();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for _ in 0..50 {
        let mut x = deck.zero_state();
        for v in x.iter_mut() {
            *v = rnd() * 0.01;
        }
        deck.rhs(&x, &flaps, &wind, &mut dx);
        let q = Vector3::new(x[0], x[1], x[2]);
        let v = Vector3::new(x[3], x[4], x[5]);
        let a = Vector3::new(dx[3], dx[4], dx[5]);
        let kin = v.dot(&(sm.mass * a));
        let pot = v.dot(&(sm.stiffness * q));
        let de = kin + pot;
        assert!(
            de.abs() <= 1e-12 * pot.abs().max(1e-12),
            "dE/dt = {de} (terms {kin}, {pot})"
        );
        // Position derivatives are the velocities; U = 0 freezes the lag states.
        assert_eq!(&dx[..3], &x[3..6]);
        assert!(dx[N_DECK_STATES..].iter().all(|&d| d == 0.0));
    }
    let x0 = Release::Corner {
        corner: plant::Corner::L2,
        height_mm: 20.0,
    }
    .initial_state(&deck, &LaserArray::smartbridge())
    .unwrap();
    let e0 = deck.structural_energy(&x0);
    let mut worst: f64 = 0.0;
    common::simulate(&deck, &x0, &flaps, &wind, 1e-3, 5000, |_, x| {
        worst = worst.max((deck.structural_energy(x) - e0).abs() / e0);
    });
    assert!(worst < 1e-7, "relative energy drift {worst}");
}

/// With damping, energy only decreases, at the rate −ẋᵀ C ẋ.
#[test]
fn damping_dissipates_at_the_rate_of_c() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let deck = common::deck(
        s,
        None,
        &common::test_rfa_without_apparent_mass(),
        DofLocks::default(),
    );
    let n4 = deck.n_sections();
    let mut x = deck.zero_state();
    x[..6].copy_from_slice(&[0.01, -0.02, 0.005, 0.1, 0.3, -0.2]);
    let mut dx = vec![0.0; deck.n_states()];
    deck.rhs(
        &x,
        &FlapInputs::zeros(n4),
        &SectionWinds::uniform(n4, 0.0),
        &mut dx,
    );
    let sm = deck.structural_matrices();
    let (q, v, a) = (
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
        Vector3::new(dx[3], dx[4], dx[5]),
    );
    let de = v.dot(&(sm.mass * a)) + v.dot(&(sm.stiffness * q));
    let expected = -v.dot(&(sm.damping * v));
    assert!(expected < 0.0);
    assert!(
        (de - expected).abs() < 1e-12 * expected.abs(),
        "{de} vs {expected}"
    );
}

/// Aerodynamic stiffness and flap loads against a hand sum over the four sections:
/// L_j = ½ρU²B·span·(A0 q_j), M_j = ½ρU²B²·span·(A0 q_j), roll Σ y_j L_j.
#[test]
fn quasi_steady_loads_match_hand_sum() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let t = common::test_rfa();
    let z = [[0.0; 4]; 2];
    let rfa = RogerRfa::new(t.poles().to_vec(), *t.a0(), z, z, t.lags().to_vec()).unwrap();
    let deck = common::deck(s, None, &rfa, DofLocks::default());
    let n4 = deck.n_sections();
    let (u, rho, b) = (9.0, 1.3, 0.74);
    let mut x = deck.zero_state();
    x[..3].copy_from_slice(&[0.004, 0.02, -0.01]);
    // Lag states non-zero, different per section: chosen in the four-per-pole form (x_j,
    // summed against the lag matrices below) and set in the deck's realization, V_j x_j.
    let real = rfa.realize();
    let four: Vec<Vec<f64>> = (0..n4)
        .map(|j| {
            (0..4 * rfa.poles().len())
                .map(|k| 0.001 * (k as f64 + 1.0) * (j as f64 - 1.3))
                .collect()
        })
        .collect();
    for j in 0..n4 {
        x[deck.lag_range(j)].copy_from_slice(&real.lag_states_of(&four[j]));
    }
    let mut flaps = FlapInputs::zeros(n4);
    for (j, f) in flaps.sections.iter_mut().enumerate() {
        f.trailing.angle_rad = 0.05 * (j as f64 + 1.0);
        f.leading.angle_rad = -0.03 * j as f64;
    }
    let wind = SectionWinds::from_speeds(vec![u, 0.8 * u, 0.0, 1.1 * u]);
    let mut dx = vec![0.0; deck.n_states()];
    deck.rhs(&x, &flaps, &wind, &mut dx);
    let sm = deck.structural_matrices();
    let mut force = Vector3::zeros();
    for (j, sec) in deck.sections().iter().enumerate() {
        let uj = wind.speed_mps[j];
        if uj == 0.0 {
            continue;
        }
        let hj = x[0] + sec.y_m * x[2];
        let q = [
            hj / b,
            x[1],
            flaps.sections[j].trailing.angle_rad,
            flaps.sections[j].leading.angle_rad,
        ];
        let lag = &four[j];
        let mut c = [0.0; 2];
        for r in 0..2 {
            for i in 0..4 {
                c[r] += rfa.a0()[r][i] * q[i]
                    + rfa.lags()[0][r][i] * lag[i]
                    + rfa.lags()[1][r][i] * lag[4 + i];
            }
        }
        let qd = 0.5 * rho * uj * uj;
        let lift = qd * b * sec.span_m * c[0];
        force += Vector3::new(lift, qd * b * b * sec.span_m * c[1], sec.y_m * lift);
    }
    let qv = Vector3::new(x[0], x[1], x[2]);
    let expected = sm.mass.try_inverse().unwrap() * (force - sm.stiffness * qv);
    for i in 0..3 {
        assert!(
            (dx[3 + i] - expected[i]).abs() < 1e-10 * expected.norm(),
            "{i}: {} vs {}",
            dx[3 + i],
            expected[i]
        );
    }
    // Lag states: ẏ_j = V_j q̇ − (U/B) γ y_j at U > 0 (here q̇ = 0), frozen at U = 0.
    for j in 0..n4 {
        let r = deck.lag_range(j);
        for (k, i) in r.enumerate() {
            let g = rfa.poles()[k / real.rank()];
            let want = -(wind.speed_mps[j] / b) * g * x[i];
            assert!((dx[i] - want).abs() < 1e-15, "lag {j}/{k}");
        }
    }
}

/// Apparent mass (A2 on heave) lowers the heave frequency to √(K_h / (m − ½ρB²L·A2_hh)),
/// a closed form; measured from a simulated free vibration at U = 10 m/s.
#[test]
fn apparent_mass_shifts_heave_frequency() {
    let mut rig = RigStructure::table_5_1();
    rig.zeta_h = 0.0;
    rig.zeta_a = 0.0;
    let s = rig.to_structure().unwrap();
    let a2 = -std::f64::consts::FRAC_PI_2; // flat plate: L = −πρ(B/2)² ḧ per unit span
    let deck = common::deck(s, None, &common::apparent_mass_rfa(a2), DofLocks::default());
    let n4 = deck.n_sections();
    let mut x0 = deck.zero_state();
    x0[0] = -0.01;
    let dt = 1e-3;
    let mut h = Vec::new();
    common::simulate(
        &deck,
        &x0,
        &FlapInputs::zeros(n4),
        &SectionWinds::uniform(n4, 10.0),
        dt,
        3000,
        |_, x| h.push(x[0]),
    );
    let f = common::zero_crossing_frequency_hz(&h, dt);
    let added = 0.5 * 1.3 * 0.74 * 0.74 * 1.8 * (-a2);
    let f0 = (s.heave_stiffness_n_per_m / (s.mass_kg + added)).sqrt() / std::f64::consts::TAU;
    let f_dry = (s.heave_stiffness_n_per_m / s.mass_kg).sqrt() / std::f64::consts::TAU;
    assert!((f / f0 - 1.0).abs() < 1e-4, "f = {f}, closed form {f0}");
    assert!((f_dry / f0 - 1.0) > 0.02, "the test must see the shift");
}

/// Locked DOFs stay at their initial positions with zero velocity; the free ones move.
#[test]
fn locked_dofs_stay_put() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let rfa = common::test_rfa();
    for (locks, idx) in [
        (
            DofLocks {
                heave: false,
                pitch: true,
                roll: false,
            },
            vec![1],
        ),
        (
            DofLocks {
                heave: true,
                pitch: false,
                roll: true,
            },
            vec![0, 2],
        ),
        (
            DofLocks {
                heave: false,
                pitch: false,
                roll: true,
            },
            vec![2],
        ),
    ] {
        let deck = common::deck(s, Some(FlapInertia::TABLE_10_4), &rfa, locks);
        let n4 = deck.n_sections();
        let mut x0 = deck.zero_state();
        // Start displaced in every DOF (a collar can lock pitch at any angle).
        x0[..3].copy_from_slice(&[-0.01, 0.02, 0.004]);
        let mut flaps = FlapInputs::zeros(n4);
        flaps.sections[0].trailing.accel_rad_s2 = 30.0;
        flaps.sections[3].leading.rate_rad_s = 0.5;
        let mut moved = [0.0f64; 3];
        common::simulate(
            &deck,
            &x0,
            &flaps,
            &SectionWinds::uniform(n4, 8.0),
            1e-3,
            1000,
            |_, x| {
                for i in 0..3 {
                    moved[i] = moved[i].max((x[i] - x0[i]).abs());
                    if idx.contains(&i) {
                        assert_eq!(x[i], x0[i], "locked DOF {i} moved");
                        assert_eq!(x[3 + i], 0.0, "locked DOF {i} has velocity");
                    }
                }
            },
        );
        for i in 0..3 {
            if !idx.contains(&i) {
                assert!(moved[i] > 1e-4, "free DOF {i} did not move ({locks:?})");
            }
        }
    }
    // A structure without roll locks β.
    let mut rig = RigStructure::table_5_1();
    rig.roll = None;
    let deck = common::deck(rig.to_structure().unwrap(), None, &rfa, DofLocks::default());
    assert!(deck.locks()[2]);
    let mut x0 = deck.zero_state();
    x0[0] = 0.01;
    let mut flaps = FlapInputs::zeros(4);
    flaps.sections[0].trailing.angle_rad = 0.2;
    let x = common::simulate(
        &deck,
        &x0,
        &flaps,
        &SectionWinds::uniform(4, 8.0),
        1e-3,
        500,
        |_, _| {},
    );
    assert_eq!((x[2], x[5]), (0.0, 0.0));
}

/// Eq 9.5: a prescribed flap acceleration α̈_x on a deck at rest, no wind, gives the deck
/// the generalized force −(S_x, I'_x, y_j S_x) α̈_x × flap length; without flap inertia none.
#[test]
fn flap_inertia_force_as_eq_9_5() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let fi = FlapInertia::TABLE_10_4;
    let rfa = common::test_rfa_without_apparent_mass();
    let on = common::deck(s, Some(fi), &rfa, DofLocks::default());
    let off = common::deck(s, None, &rfa, DofLocks::default());
    let n4 = on.n_sections();
    let wind = SectionWinds::uniform(n4, 0.0);
    let x = on.zero_state();
    let (aat, aal) = (40.0, -25.0);
    let j = 0; // section S1, off centre: also a roll moment
    let mut flaps = FlapInputs::zeros(n4);
    flaps.sections[j].trailing.accel_rad_s2 = aat;
    flaps.sections[j].leading.accel_rad_s2 = aal;
    let len = 0.45; // section span (FlapInertiaLength::SectionSpan, the default)
    let y = on.sections()[j].y_m;
    let fh = -(fi.s_t_kg_m_per_m * aat + fi.s_l_kg_m_per_m * aal) * len;
    let fa = -(fi.i_t_kg_m2_per_m * aat + fi.i_l_kg_m2_per_m * aal) * len;
    let force = Vector3::new(fh, fa, y * fh);
    let acc = on.accelerations(&x, &flaps, &wind);
    let m_acc = on.structural_matrices().mass * Vector3::new(acc[0], acc[1], acc[2]);
    for i in 0..3 {
        assert!(
            (m_acc[i] - force[i]).abs() < 1e-12,
            "{i}: {} vs {}",
            m_acc[i],
            force[i]
        );
    }
    assert!(
        force.norm() > 0.1,
        "test must have a sizeable force: {force}"
    );
    assert_eq!(off.accelerations(&x, &flaps, &wind), [0.0; 3]);
    // The same with all four trailing flaps together on a heave-only deck:
    // m ḧ = −4 S_t L α̈.
    let heave_only = common::deck(
        s,
        Some(fi),
        &rfa,
        DofLocks {
            heave: false,
            pitch: true,
            roll: true,
        },
    );
    let mut all = FlapInputs::zeros(n4);
    for f in &mut all.sections {
        f.trailing.accel_rad_s2 = aat;
    }
    let a = heave_only.accelerations(&x, &all, &wind);
    let want = -4.0 * fi.s_t_kg_m_per_m * len * aat / s.mass_kg;
    assert!((a[0] - want).abs() < 1e-14, "{} vs {want}", a[0]);
    assert_eq!((a[1], a[2]), (0.0, 0.0));
    // The flap-length basis scales the coupling by 0.4 / 0.45.
    let mut secs = plant::smartbridge_sections(Some(fi));
    for sec in &mut secs {
        sec.flap_inertia_length = plant::FlapInertiaLength::FlapLength;
    }
    let by_flap = plant::AeroelasticDeck::new(
        s,
        secs,
        vec![rfa.clone(); 4],
        plant::AeroParams::smartbridge(),
        DofLocks {
            heave: false,
            pitch: true,
            roll: true,
        },
    )
    .unwrap();
    let b = by_flap.accelerations(&x, &all, &wind);
    assert!((b[0] / a[0] - 0.4 / 0.45).abs() < 1e-12);
}

/// Without flap inertia every reaction is zero (so the rig skips their deck solve); with it,
/// the deck says so.
#[test]
fn flap_reactions_are_zero_without_flap_inertia() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let none = common::deck(s.clone(), None, &common::test_rfa(), DofLocks::default());
    assert!(!none.has_flap_inertia());
    let mut out = vec![
        FlapPair {
            leading: 1.0,
            trailing: 1.0
        };
        none.n_sections()
    ];
    none.flap_reactions_from_accelerations(&[0.7, -3.0, 1.5], &mut out);
    assert!(out.iter().all(|p| p.leading == 0.0 && p.trailing == 0.0));
    let with = common::deck(
        s,
        Some(FlapInertia::TABLE_10_4),
        &common::test_rfa(),
        DofLocks::default(),
    );
    assert!(with.has_flap_inertia());
}

/// Reactions on the flaps are the transposed Eq 9.5 coupling: −(S_x ḧ_j + I'_x α̈) × length,
/// and the work they do is reciprocal to the deck force (coupling matrix symmetric).
#[test]
fn flap_reactions_are_the_transposed_coupling() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let fi = FlapInertia::TABLE_10_4;
    let deck = common::deck(
        s,
        Some(fi),
        &common::test_rfa_without_apparent_mass(),
        DofLocks::default(),
    );
    let n4 = deck.n_sections();
    let mut out = vec![FlapPair::default(); n4];
    let acc = [0.7, -3.0, 1.5];
    deck.flap_reactions_from_accelerations(&acc, &mut out);
    for (j, sec) in deck.sections().iter().enumerate() {
        let hdd = acc[0] + sec.y_m * acc[2];
        let t = -(fi.s_t_kg_m_per_m * hdd + fi.i_t_kg_m2_per_m * acc[1]) * 0.45;
        let l = -(fi.s_l_kg_m_per_m * hdd + fi.i_l_kg_m2_per_m * acc[1]) * 0.45;
        assert!((out[j].trailing - t).abs() < 1e-15 && (out[j].leading - l).abs() < 1e-15);
    }
    // Reciprocity: G (deck force per unit flap acceleration, from the model) and
    // R (flap reaction per unit deck acceleration) satisfy R = Gᵀ (both with the minus sign).
    let x = deck.zero_state();
    let wind = SectionWinds::uniform(n4, 0.0);
    let m = deck.structural_matrices().mass;
    let mut g = vec![[0.0; 3]; 2 * n4];
    for k in 0..2 * n4 {
        let mut flaps = FlapInputs::zeros(n4);
        let f = &mut flaps.sections[k / 2];
        if k % 2 == 0 {
            f.leading.accel_rad_s2 = 1.0
        } else {
            f.trailing.accel_rad_s2 = 1.0
        }
        let a = deck.accelerations(&x, &flaps, &wind);
        let force = m * Vector3::new(a[0], a[1], a[2]);
        g[k] = [force[0], force[1], force[2]];
    }
    for d in 0..3 {
        let mut acc = [0.0; 3];
        acc[d] = 1.0;
        deck.flap_reactions_from_accelerations(&acc, &mut out);
        for k in 0..2 * n4 {
            let r = if k % 2 == 0 {
                out[k / 2].leading
            } else {
                out[k / 2].trailing
            };
            assert!(
                (r - g[k][d]).abs() < 1e-14,
                "flap {k}, dof {d}: {r} vs {}",
                g[k][d]
            );
        }
    }
    // flap_reactions() uses the model's own accelerations.
    let mut flaps = FlapInputs::zeros(n4);
    flaps.sections[2].trailing.accel_rad_s2 = 10.0;
    let a = deck.accelerations(&x, &flaps, &wind);
    let mut direct = vec![FlapPair::default(); n4];
    deck.flap_reactions(&x, &flaps, &wind, &mut direct);
    deck.flap_reactions_from_accelerations(&a, &mut out);
    assert_eq!(direct, out);
}

/// The structural matrices are those of the structure, and M stays symmetric with
/// eccentricity (S = m r_e off the diagonal).
#[test]
fn structural_matrices_exposed() {
    let s = undamped_eccentric();
    let deck = common::deck(s, None, &common::test_rfa(), DofLocks::default());
    let sm = deck.structural_matrices();
    assert_eq!(sm.mass, s.mass_matrix());
    assert_eq!(sm.stiffness, s.stiffness_matrix());
    assert_eq!(sm.damping, s.damping_matrix());
    assert_eq!(sm.mass[(0, 1)], 21.5 * -0.02);
    assert_eq!(sm.mass, sm.mass.transpose());
    assert!(sm.mass.cholesky().is_some());
    let _: Matrix3<f64> = sm.mass;
}

/// A section's wind incidence ψ acts as an angle of attack in the quasi-steady term: with
/// pitch locked, a deck held at α = ψ in level flow and a level deck in a flow of incidence ψ
/// feel the same heave force, and an incidence only on one section gives roll.
#[test]
fn incidence_acts_as_angle_of_attack() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let rfa = common::test_rfa();
    let locks = DofLocks {
        heave: false,
        pitch: true,
        roll: false,
    };
    let deck = common::deck(s, None, &rfa, locks);
    let n = deck.n_sections();
    let flaps = FlapInputs::zeros(n);
    let psi = 0.01;
    let mut pitched = deck.zero_state();
    pitched[1] = psi;
    let level_flow = SectionWinds::uniform(n, 8.0);
    let mut inclined = SectionWinds::uniform(n, 8.0);
    inclined.incidence_rad = vec![psi; n];
    let a = deck.accelerations(&pitched, &flaps, &level_flow);
    let b = deck.accelerations(&deck.zero_state(), &flaps, &inclined);
    assert!(a[0].abs() > 1e-6, "the incidence produces a heave force");
    assert!((a[0] - b[0]).abs() <= 1e-12 * a[0].abs(), "{a:?} vs {b:?}");
    // Incidence on section 1 only: a roll moment of the sign of y_1 × lift.
    let mut one = SectionWinds::uniform(n, 8.0);
    one.incidence_rad = vec![0.0; n];
    one.incidence_rad[0] = psi;
    let c = deck.accelerations(&deck.zero_state(), &flaps, &one);
    let y0 = deck.sections()[0].y_m;
    assert!(
        c[2] != 0.0 && (c[2] * c[0] * y0) > 0.0,
        "roll from a one-sided incidence: {c:?}"
    );
}

/// Two realizations of the same aerodynamics give the same motion: the flat plate's rank-one
/// lag matrices (one lag state per pole) against the same matrices with one element moved
/// by 1e-12 of the largest (full rank: two states per pole, the lagged lift and moment). A
/// free decay at 10 m/s from a displaced deck with the trailing flaps deflected, 2 s of RK4
/// at 1 ms: the states agree to 1e-11 of their peak (7e-14 measured; a change of 1e-5
/// instead of 1e-12 gives 7e-7).
#[test]
fn rank_one_and_full_rank_realizations_give_the_same_motion() {
    let (rfa, _) = aero_rfa::AeroConfig::smartbridge_flat_plate()
        .rfa()
        .unwrap();
    let mut lags = rfa.lags().to_vec();
    let big = lags[0]
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    lags[0][1][0] += 1e-12 * big;
    let full = RogerRfa::new(rfa.poles().to_vec(), *rfa.a0(), *rfa.a1(), *rfa.a2(), lags).unwrap();
    assert_eq!((rfa.realize().rank(), full.realize().rank()), (1, 2));
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let one = common::deck(s.clone(), None, &rfa, DofLocks::default());
    let two = common::deck(s, None, &full, DofLocks::default());
    assert_eq!((one.n_states(), two.n_states()), (6 + 8, 6 + 16));
    let mut flaps = FlapInputs::zeros(one.n_sections());
    for f in flaps.sections.iter_mut() {
        f.trailing.angle_rad = 0.02;
    }
    let wind = SectionWinds::uniform(one.n_sections(), 10.0);
    let start = |deck: &plant::AeroelasticDeck| {
        let mut x = deck.zero_state();
        x[..3].copy_from_slice(&[0.01, 0.03, 0.002]);
        x
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    common::simulate(&one, &start(&one), &flaps, &wind, 1e-3, 2000, |_, x| {
        a.push(x[..N_DECK_STATES].to_vec())
    });
    common::simulate(&two, &start(&two), &flaps, &wind, 1e-3, 2000, |_, x| {
        b.push(x[..N_DECK_STATES].to_vec())
    });
    let peak = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(peak > 0.01 && worst < 1e-11 * peak, "{worst:e} of {peak:e}");
}
