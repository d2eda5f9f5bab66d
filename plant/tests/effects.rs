//! The effects library (plant side): names, parameters and bounds; every effect at its
//! "absent" value reproduces the baseline bit for bit; each structural and right-hand-side
//! effect against a number it does not choose (closed forms, Table 10.8, Table 10.4).

mod common;

use std::sync::Arc;

use aero_rfa::flat_plate::FlatPlate;
use aero_rfa::rfa::{KWeighting, PoleSearch, RfaData, RfaFitOptions, fit_roger_optimized};
use plant::effects::{
    ActiveEffects, Effect, ExternalEffect, FirstOrderLag, coulomb_torque_nm, library,
};
use plant::model::{DeckConfig, SectionsConfig};
use plant::structure::{StructureConfig, StructurePreset};
use plant::{
    AeroParams, AeroelasticDeck, DofLocks, FlapInertia, FlapInputs, FlapMotion, LaserArray,
    SectionWinds,
};

fn config(preset: StructurePreset, flap_inertia: Option<FlapInertia>) -> DeckConfig {
    DeckConfig {
        structure: StructureConfig::Preset(preset),
        sections: SectionsConfig::SmartBridge { flap_inertia },
        locks: DofLocks::default(),
        aero: AeroParams::smartbridge(),
    }
}

fn rfas() -> Vec<aero_rfa::rfa::RogerRfa> {
    vec![common::test_rfa(); 4]
}

/// [`rfas`] without apparent mass: in still air the structure's closed forms hold exactly.
fn still_air_rfas() -> Vec<aero_rfa::rfa::RogerRfa> {
    vec![common::test_rfa_without_apparent_mass(); 4]
}

/// A deterministic pseudo-random number in [−1, 1).
fn rnd(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn random_inputs(deck: &AeroelasticDeck, seed: &mut u64) -> (Vec<f64>, FlapInputs, SectionWinds) {
    let x: Vec<f64> = (0..deck.n_states()).map(|_| 0.01 * rnd(seed)).collect();
    let mut flaps = FlapInputs::zeros(4);
    for p in &mut flaps.sections {
        for m in [&mut p.leading, &mut p.trailing] {
            *m = FlapMotion {
                angle_rad: 0.2 * rnd(seed),
                rate_rad_s: rnd(seed),
                accel_rad_s2: 10.0 * rnd(seed),
            };
        }
    }
    let wind = SectionWinds::from_speeds((0..4).map(|_| 8.0 + rnd(seed)).collect());
    (x, flaps, wind)
}

#[test]
fn library_names_parameters_and_round_trip() {
    let lib = library();
    assert!(lib.len() >= 13, "{} effects", lib.len());
    let mut names: Vec<&str> = lib.iter().map(Effect::name).collect();
    for n in &names {
        assert!(
            n.chars()
                .all(|c| c.is_ascii_lowercase() || c == '_' || c.is_ascii_digit())
        );
    }
    names.sort();
    names.dedup();
    assert_eq!(names.len(), lib.len(), "names unique");
    for e in &lib {
        assert!(!e.meaning().is_empty());
        e.validate().unwrap();
        let specs = e.parameters();
        assert!(!specs.is_empty());
        for s in &specs {
            assert!(
                s.lower <= s.value && s.value <= s.upper,
                "{}.{}",
                e.name(),
                s.name
            );
            assert!(!s.unit.is_empty());
        }
        let v: Vec<f64> = specs.iter().map(|s| s.value).collect();
        assert_eq!(&e.with_parameters(&v).unwrap(), e);
        // An upper bound is accepted, beyond it is refused with the field named.
        let mut hi = v.clone();
        hi[0] = specs[0].upper;
        assert!(e.with_parameters(&hi).is_ok());
        hi[0] = specs[0].upper + 1.0;
        let err = e.with_parameters(&hi).unwrap_err();
        assert_eq!(err.field(), format!("{}.{}", e.name(), specs[0].name));
        assert!(e.with_parameters(&v[1..]).is_err(), "wrong length refused");
    }
    assert!(
        Effect::ControlDelay { ticks: 0 }
            .with_parameters(&[2.5])
            .is_err()
    );
    // The scenario syntax.
    let e: Vec<Effect> = ron::from_str(
        "[WakeShadowing(strength: 0.4, reference_deg: 10.0), DragWireStiffness(k_n_per_m: 300.0), \
         SpanwiseWind(factors: (1.0, 0.9, 0.95, 1.05)), Plugin(library: \"x.so\", params: [1.0])]",
    )
    .unwrap();
    assert_eq!(e[0].name(), "wake_shadowing");
    assert_eq!(e[2].parameters()[1].value, 0.9);
    assert!(ron::from_str::<Effect>("DragWireStiffness(k: 3.0)").is_err());
}

#[test]
fn every_effect_at_its_absent_value_reproduces_the_baseline_bit_for_bit() {
    for (preset, fi) in [
        (StructurePreset::Table10_2, None),
        (
            StructurePreset::Table10_2Eccentric,
            Some(FlapInertia::TABLE_10_4),
        ),
    ] {
        let cfg = config(preset, fi);
        let base = cfg.build(rfas()).unwrap();
        let mut seed = 7;
        for e in library() {
            let d = cfg
                .build_with_effects(rfas(), std::slice::from_ref(&e), vec![])
                .unwrap();
            assert_eq!(
                d.structural_matrices(),
                base.structural_matrices(),
                "{}",
                e.name()
            );
            for (a, b) in d.sections().iter().zip(base.sections()) {
                assert_eq!(a.flap_coupling(), b.flap_coupling(), "{}", e.name());
            }
            for _ in 0..5 {
                let (x, flaps, wind) = random_inputs(&base, &mut seed);
                let (mut a, mut b) = (vec![0.0; base.n_states()], vec![0.0; base.n_states()]);
                base.rhs(&x, &flaps, &wind, &mut a);
                d.rhs(&x, &flaps, &wind, &mut b);
                let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "{}", e.name());
            }
        }
        // All absent at once, with the right-hand-side ones installed (not skipped).
        let all = cfg.build_with_effects(rfas(), &library(), vec![]).unwrap();
        assert!(
            all.effects().is_some(),
            "wake shadowing and damping installed"
        );
        let (x, flaps, wind) = random_inputs(&base, &mut seed);
        let (mut a, mut b) = (vec![0.0; base.n_states()], vec![0.0; base.n_states()]);
        base.rhs(&x, &flaps, &wind, &mut a);
        all.rhs(&x, &flaps, &wind, &mut b);
        assert_eq!(a, b);
    }
}

#[test]
fn drag_wire_stiffness_raises_the_heave_frequency_to_the_closed_form() {
    let k = 600.0;
    let cfg = DeckConfig {
        locks: DofLocks {
            heave: false,
            pitch: true,
            roll: true,
        },
        ..config(StructurePreset::Table10_2, None)
    };
    let deck = cfg
        .build_with_effects(
            still_air_rfas(),
            &[Effect::DragWireStiffness { k_n_per_m: k }],
            vec![],
        )
        .unwrap();
    let s = deck.structure();
    let expected = ((s.heave_stiffness_n_per_m) / s.mass_kg).sqrt() / std::f64::consts::TAU;
    let base = cfg.build(still_air_rfas()).unwrap();
    let kb = base.structure().heave_stiffness_n_per_m;
    assert_eq!(s.heave_stiffness_n_per_m, kb + k);
    // Simulated free vibration in still air.
    let mut x0 = deck.zero_state();
    x0[0] = 0.01;
    let dt = 1e-3;
    let mut h = Vec::new();
    common::simulate(
        &deck,
        &x0,
        &FlapInputs::zeros(4),
        &SectionWinds::uniform(4, 0.0),
        dt,
        4000,
        |_, x| h.push(x[0]),
    );
    let f = common::zero_crossing_frequency_hz(&h, dt);
    let closed = ((kb + k) / base.structure().mass_kg).sqrt() / std::f64::consts::TAU;
    assert!((closed - expected).abs() < 1e-12);
    // Damped frequency: ζ_h = 0.0031 shifts it by ~5e-6 relative.
    assert!(
        (f / closed - 1.0).abs() < 2e-4,
        "f = {f}, √((K+k)/M)/2π = {closed}"
    );
    let f0 = ((kb) / base.structure().mass_kg).sqrt() / std::f64::consts::TAU;
    assert!(f > f0 * 1.05, "raised from {f0}");
}

#[test]
fn eccentricity_effect_reproduces_table_10_8_with_eccentricity() {
    let data = RfaData::sample(
        &FlatPlate::smartbridge(),
        &RfaFitOptions::for_u_red(1.0, 100.0, 120),
    )
    .unwrap();
    let (rfa, _) = fit_roger_optimized(
        &data,
        &[0.1, 0.6],
        KWeighting::Uniform,
        PoleSearch::default(),
    )
    .unwrap();
    let cfg = config(StructurePreset::Table10_2, None);
    let deck = cfg
        .build_with_effects(
            vec![rfa.clone(); 4],
            &[Effect::Eccentricity { r_e_mm: -1.8 }],
            vec![],
        )
        .unwrap();
    // The same matrices as the eccentric preset.
    let preset = config(StructurePreset::Table10_2Eccentric, None)
        .build(vec![rfa; 4])
        .unwrap();
    let (m1, m2) = (
        deck.structural_matrices().mass,
        preset.structural_matrices().mass,
    );
    assert!((m1 - m2).abs().max() < 1e-15, "{m1} vs {m2}");
    let (mut lo, mut hi) = (9.0, 12.0);
    assert!(common::max_real_part(&deck, lo) < 0.0 && common::max_real_part(&deck, hi) > 0.0);
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        if common::max_real_part(&deck, mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let uf = 0.5 * (lo + hi);
    assert!(
        (uf / 10.53 - 1.0).abs() < 0.005,
        "U_f = {uf}, Table 10.8 +ecc 10.53"
    );
}

#[test]
fn flap_inertia_effect_equals_table_10_4_sections() {
    let with = config(StructurePreset::Table10_2, Some(FlapInertia::TABLE_10_4))
        .build(rfas())
        .unwrap();
    let eff = config(StructurePreset::Table10_2, None)
        .build_with_effects(rfas(), &[Effect::FlapInertia { scale: 1.0 }], vec![])
        .unwrap();
    assert_eq!(with.sections(), eff.sections());
    let mut seed = 3;
    let (x, flaps, wind) = random_inputs(&with, &mut seed);
    assert_eq!(
        with.accelerations(&x, &flaps, &wind),
        eff.accelerations(&x, &flaps, &wind)
    );
}

#[test]
fn damping_coupling_appears_in_the_damping_matrix_and_the_accelerations() {
    let (c_ha, c_ah) = (3.0, -0.7);
    let cfg = config(StructurePreset::Table10_2, None);
    let base = cfg.build(still_air_rfas()).unwrap();
    let d = cfg
        .build_with_effects(
            still_air_rfas(),
            &[Effect::DampingCoupling {
                c_h_alpha_n_s_per_rad: c_ha,
                c_alpha_h_n_s: c_ah,
            }],
            vec![],
        )
        .unwrap();
    let (c0, c) = (
        base.structural_matrices().damping,
        d.structural_matrices().damping,
    );
    assert_eq!(c[(0, 1)], c_ha);
    assert_eq!(c[(1, 0)], c_ah);
    assert_eq!((c - c0)[(0, 0)], 0.0);
    // Still air, no eccentricity: α̈ from a heave rate alone is −c_αh ḣ / I_T.
    let mut x = d.zero_state();
    x[3] = 0.2;
    let a = d.accelerations(&x, &FlapInputs::zeros(4), &SectionWinds::uniform(4, 0.0));
    let i_t = d.structure().pitch_inertia_kg_m2;
    assert!((a[1] - (-c_ah * 0.2 / i_t)).abs() < 1e-14, "{a:?}");
}

#[test]
fn wake_shadowing_changes_nothing_with_one_edge_and_follows_the_formula_with_both() {
    let (s, aref) = (0.4, 10.0);
    let cfg = config(StructurePreset::Table10_2, None);
    let base = cfg.build(rfas()).unwrap();
    let d = cfg
        .build_with_effects(
            rfas(),
            &[Effect::WakeShadowing {
                strength: s,
                reference_deg: aref,
            }],
            vec![],
        )
        .unwrap();
    let wind = SectionWinds::uniform(4, 9.0);
    let x = d.zero_state();
    let set = |l: f64, t: f64| {
        let mut f = FlapInputs::zeros(4);
        for p in &mut f.sections {
            p.leading.angle_rad = l;
            p.trailing.angle_rad = t;
        }
        f
    };
    let (al, at) = (4f64.to_radians(), 6f64.to_radians());
    for f in [set(al, 0.0), set(0.0, at), set(0.0, 0.0)] {
        assert_eq!(
            base.accelerations(&x, &f, &wind),
            d.accelerations(&x, &f, &wind)
        );
    }
    // Both: the trailing flap's contribution is scaled by η = 1 − s·|α_l|/α_ref.
    let eta = 1.0 - s * (4.0 / aref);
    let a_l = base.accelerations(&x, &set(al, 0.0), &wind);
    let a_t = base.accelerations(&x, &set(0.0, at), &wind);
    let a_0 = base.accelerations(&x, &set(0.0, 0.0), &wind);
    let a_both = d.accelerations(&x, &set(al, at), &wind);
    for i in 0..2 {
        let expected = a_l[i] + eta * (a_t[i] - a_0[i]);
        assert!(
            (a_both[i] - expected).abs() < 1e-12 * a_t[i].abs().max(1.0),
            "dof {i}: {} vs {expected}",
            a_both[i]
        );
    }
    // Saturates at α_ref.
    let big = d.accelerations(&x, &set(0.5, at), &wind);
    let a_lb = base.accelerations(&x, &set(0.5, 0.0), &wind);
    let expected = a_lb[0] + (1.0 - s) * (a_t[0] - a_0[0]);
    assert!((big[0] - expected).abs() < 1e-12 * expected.abs().max(1.0));
}

#[test]
fn amplitude_damping_dissipates_its_closed_form_energy_per_cycle() {
    let c_h = 2.5;
    let cfg = config(StructurePreset::Table10_2, None);
    let d = cfg
        .build_with_effects(
            still_air_rfas(),
            &[Effect::AmplitudeDamping {
                heave_coefficient: c_h,
                pitch_coefficient: 0.0,
            }],
            vec![],
        )
        .unwrap();
    let base = cfg.build(still_air_rfas()).unwrap();
    let m = base.structure().mass_kg;
    let (amp, w) = (0.02, 11.0);
    let n = 20_000;
    let dt = std::f64::consts::TAU / w / n as f64;
    let (flaps, wind) = (FlapInputs::zeros(4), SectionWinds::uniform(4, 0.0));
    let mut e = 0.0;
    for k in 0..n {
        let t = (k as f64 + 0.5) * dt;
        let mut x = d.zero_state();
        x[0] = amp * (w * t).sin();
        x[3] = amp * w * (w * t).cos();
        let df =
            m * (d.accelerations(&x, &flaps, &wind)[0] - base.accelerations(&x, &flaps, &wind)[0]);
        e -= df * x[3] * dt;
    }
    // E = (8/3) c A³ ω², c = ½ρ C_h B L.
    let c = 0.5 * 1.3 * c_h * 0.74 * 1.8;
    let closed = 8.0 / 3.0 * c * amp.powi(3) * w * w;
    assert!(
        (e / closed - 1.0).abs() < 1e-6,
        "E = {e}, closed form {closed}"
    );
}

#[test]
fn first_order_lag_phase_is_atan_omega_tau() {
    let (tau, w, dt) = (0.04, std::f64::consts::TAU * 3.0, 1e-3);
    let mut lag = FirstOrderLag::new(tau, 0.0);
    let n = 4000;
    let (mut s, mut c) = (0.0, 0.0);
    let u = |k: usize| (w * k as f64 * dt).sin();
    // Settle 2 s, then project the last 2 s (6 periods) onto sin and cos.
    for k in 0..n {
        let y = lag.advance(dt, u(k), u(k + 1));
        if k >= n / 2 {
            let t = (k + 1) as f64 * dt;
            s += y * (w * t).sin();
            c += y * (w * t).cos();
        }
    }
    let phase = -(c.atan2(s));
    let gain = 2.0 * (s * s + c * c).sqrt() / (n / 2) as f64;
    assert!(
        (phase - (w * tau).atan()).abs() < 2e-4,
        "phase {phase} vs {}",
        (w * tau).atan()
    );
    assert!(
        (gain - 1.0 / (1.0 + (w * tau).powi(2)).sqrt()).abs() < 2e-4,
        "gain {gain}"
    );
    let mut pass = FirstOrderLag::new(0.0, 0.0);
    assert_eq!(pass.advance(dt, 0.1, 0.3), 0.3);
}

#[test]
fn laser_geometry_error_and_hinge_friction() {
    let nominal = LaserArray {
        quantization_m: 0.0,
        ..LaserArray::smartbridge()
    };
    let e = Effect::LaserGeometry {
        d_error_mm: 20.0,
        l_error_mm: -45.0,
    };
    let truth = e.true_lasers(&nominal);
    // Pure pitch read by lasers at d + Δd, derived with d: α·(d + Δd)/d; roll likewise.
    let [_, a, _] = nominal.derive(&truth.measure([0.0, 0.01, 0.0]));
    assert!((a - 0.01 * 0.840 / 0.820).abs() < 1e-15);
    let [_, _, b] = nominal.derive(&truth.measure([0.0, 0.0, 0.002]));
    assert!((b - 0.002 * 2.200 / 2.245).abs() < 1e-15);
    assert_eq!(coulomb_torque_nm(0.05, 2.0), -0.05);
    assert_eq!(coulomb_torque_nm(0.05, -1e-9), 0.05);
    assert_eq!(coulomb_torque_nm(0.05, 0.0), 0.0);
}

/// A Rust external effect: heave force −k h and a leading-flap effectiveness.
#[derive(Debug)]
struct Spring(f64, f64);

impl ExternalEffect for Spring {
    fn name(&self) -> &str {
        "spring"
    }
    fn generalized_forces(&self, x: &[f64], _: &FlapInputs, _: &SectionWinds, out: &mut [f64; 3]) {
        out[0] = -self.0 * x[0];
    }
    fn flap_effectiveness(&self, _: &[f64], _: &FlapInputs, _: &SectionWinds, out: &mut [f64]) {
        let n = out.len() / 2;
        out[..n].fill(self.1);
    }
}

#[test]
fn external_effects_add_forces_and_scale_flaps() {
    let cfg = config(StructurePreset::Table10_2, None);
    let builtin = cfg
        .build_with_effects(
            rfas(),
            &[Effect::DragWireStiffness { k_n_per_m: 400.0 }],
            vec![],
        )
        .unwrap();
    let ext: Arc<dyn ExternalEffect> = Arc::new(Spring(400.0, 1.0));
    let plug = cfg.build_with_effects(rfas(), &[], vec![ext]).unwrap();
    let mut seed = 11;
    for _ in 0..5 {
        let (x, flaps, wind) = random_inputs(&builtin, &mut seed);
        let (a, b) = (
            builtin.accelerations(&x, &flaps, &wind),
            plug.accelerations(&x, &flaps, &wind),
        );
        for i in 0..3 {
            assert!(
                (a[i] - b[i]).abs() < 1e-12 * a[i].abs().max(1.0),
                "{a:?} {b:?}"
            );
        }
    }
    // Effectiveness 0 on the leading flaps = leading flaps at rest for the aerodynamics.
    let off: Arc<dyn ExternalEffect> = Arc::new(Spring(0.0, 0.0));
    let d = cfg.build_with_effects(rfas(), &[], vec![off]).unwrap();
    let base = cfg.build(rfas()).unwrap();
    let (x, mut flaps, wind) = random_inputs(&base, &mut seed);
    let a = d.accelerations(&x, &flaps, &wind);
    for p in &mut flaps.sections {
        p.leading.angle_rad = 0.0;
        p.leading.rate_rad_s = 0.0;
        p.leading.accel_rad_s2 = 0.0;
    }
    let b = base.accelerations(&x, &flaps, &wind);
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() < 1e-12 * b[i].abs().max(1.0));
    }
    assert!(ActiveEffects::default().rhs_is_empty());
}

/// Wake shadowing (a per-flap factor) on a deck of more sections than the effects support is
/// refused with the reason, as effect plugins are; without it such a deck builds and its
/// right-hand side is finite and loads the deck.
#[test]
fn per_flap_effects_refuse_more_than_eight_sections() {
    let n = 9;
    let sections: Vec<plant::Section> = (0..n)
        .map(|j| plant::Section {
            y_m: 0.45 * (j as f64 - 4.0),
            ..plant::section::smartbridge_sections(None)[0].clone()
        })
        .collect();
    let cfg = DeckConfig {
        sections: SectionsConfig::Custom(sections),
        ..config(StructurePreset::Table10_2, None)
    };
    let rfa = vec![common::test_rfa(); n];
    let shadow = Effect::WakeShadowing {
        strength: 0.4,
        reference_deg: 10.0,
    };
    let e = cfg
        .build_with_effects(rfa.clone(), &[shadow], vec![])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("wake shadowing support up to 8 sections, the deck has 9"),
        "{e}"
    );
    let deck = cfg.build(rfa).unwrap();
    let x: Vec<f64> = (0..deck.n_states())
        .map(|k| 1e-3 * (k as f64).sin())
        .collect();
    let mut dx = vec![0.0; x.len()];
    deck.rhs(
        &x,
        &FlapInputs::zeros(n),
        &SectionWinds::uniform(n, 9.0),
        &mut dx,
    );
    assert!(dx.iter().all(|v| v.is_finite()) && dx[3..6].iter().any(|v| *v != 0.0));
}
