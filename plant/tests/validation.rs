//! Bad values are rejected by `validate()` with the offending field named; configurations
//! parse from RON and reject unknown fields.

mod common;

use aero_rfa::rfa::{RfaError, RogerRfa};
use plant::model::DeckConfig;
use plant::{
    AeroParams, AeroelasticDeck, DofLocks, IdentifiedStructure, LaserArray, RigStructure,
    StructureConfig, smartbridge_sections,
};

#[test]
fn rig_errors_name_the_field() {
    let mut r = RigStructure::table_5_1();
    r.total_mass_kg = -1.0;
    assert_eq!(r.validate().unwrap_err().field(), "total_mass_kg");
    let mut r = RigStructure::table_5_1();
    r.spring_stiffness_n_per_m = 0.0;
    assert_eq!(
        r.validate().unwrap_err().field(),
        "spring_stiffness_n_per_m"
    );
    let mut r = RigStructure::table_5_1();
    r.spring_count = 6;
    assert_eq!(r.validate().unwrap_err().field(), "spring_count");
    let mut r = RigStructure::table_5_1();
    r.zeta_a = 1.5;
    assert_eq!(r.validate().unwrap_err().field(), "zeta_a");
    let mut r = RigStructure::table_5_1();
    r.roll.as_mut().unwrap().roll_inertia_kg_m2 = f64::NAN;
    assert_eq!(
        StructureConfig::Rig(r).validate().unwrap_err().field(),
        "rig.roll.roll_inertia_kg_m2"
    );
    assert!(RigStructure::table_5_1().validate().is_ok());
}

#[test]
fn identified_errors_name_the_field() {
    let mut i = IdentifiedStructure::table_10_2();
    i.modal.omega_h_rad_s = 0.0;
    let e = StructureConfig::Identified(i).validate().unwrap_err();
    assert_eq!(e.field(), "identified.modal.omega_h_rad_s");
    assert!(
        e.to_string().contains("identified.modal.omega_h_rad_s"),
        "{e}"
    );
    let mut i = IdentifiedStructure::table_10_2();
    i.reference_span_m = -1.8;
    assert_eq!(i.validate().unwrap_err().field(), "reference_span_m");
    // Eccentricity so large that the mass matrix is no longer positive definite.
    let mut i = IdentifiedStructure::table_10_2();
    i.eccentricity = Some(plant::Eccentricity { r_e_m: 0.5 });
    assert_eq!(i.to_structure().unwrap_err().field(), "eccentricity.r_e_m");
}

#[test]
fn section_and_model_errors_name_the_field() {
    let s = RigStructure::table_5_1().to_structure().unwrap();
    let rfa = common::test_rfa();
    let build = |sections: Vec<plant::Section>, n_rfa: usize| {
        AeroelasticDeck::new(
            s,
            sections,
            vec![rfa.clone(); n_rfa],
            AeroParams::smartbridge(),
            DofLocks::default(),
        )
    };
    let mut secs = smartbridge_sections(None);
    secs[2].span_m = -0.45;
    assert_eq!(build(secs, 4).unwrap_err().field(), "sections[2].span_m");
    let mut secs = smartbridge_sections(None);
    secs[0].leading.hinge_x_m = 0.25;
    assert_eq!(
        build(secs, 4).unwrap_err().field(),
        "sections[0].leading.hinge_x_m"
    );
    let mut secs = smartbridge_sections(None);
    secs[1].trailing.length_m = 0.6;
    assert_eq!(
        build(secs, 4).unwrap_err().field(),
        "sections[1].trailing.length_m"
    );
    let mut secs = smartbridge_sections(None);
    secs[3].y_m = secs[2].y_m + 0.1;
    assert_eq!(build(secs, 4).unwrap_err().field(), "sections[3].y_m");
    assert_eq!(
        build(smartbridge_sections(None), 3).unwrap_err().field(),
        "rfa"
    );
    // A bad pole is refused where the RFA is built, so no deck can hold one.
    let e = RogerRfa::new(
        vec![rfa.poles()[0], -0.2],
        *rfa.a0(),
        *rfa.a1(),
        *rfa.a2(),
        rfa.lags().to_vec(),
    )
    .unwrap_err();
    assert!(matches!(e, RfaError::BadPole { index: 1, .. }), "{e}");
    let e = RogerRfa::new(
        rfa.poles().to_vec(),
        *rfa.a0(),
        *rfa.a1(),
        *rfa.a2(),
        vec![],
    );
    assert!(matches!(e, Err(RfaError::LagCount { lags: 0, poles: 2 })));
    let mut bad = s;
    bad.mass_kg = 0.0;
    let e = AeroelasticDeck::new(
        bad,
        smartbridge_sections(None),
        vec![rfa.clone(); 4],
        AeroParams::smartbridge(),
        DofLocks::default(),
    )
    .unwrap_err();
    assert_eq!(e.field(), "structure.mass_kg");
    let l = LaserArray {
        d_m: 0.0,
        ..LaserArray::smartbridge()
    };
    assert_eq!(l.validate().unwrap_err().field(), "d_m");
}

#[test]
fn deck_config_from_ron() {
    let text = r#"(
        structure: Preset(Table10_2Eccentric),
        sections: SmartBridge(flap_inertia: Some((
            s_l_kg_m_per_m: -0.0257, s_t_kg_m_per_m: 0.0257,
            i_l_kg_m2_per_m: 0.0113, i_t_kg_m2_per_m: 0.0113,
        ))),
        locks: (roll: true),
    )"#;
    let cfg: DeckConfig = ron::from_str(text).unwrap();
    assert_eq!(cfg.aero.air_density_kg_m3, 1.3);
    let deck = cfg.build(vec![common::test_rfa(); 4]).unwrap();
    // 2 poles × 2 lag states (the lag matrices have full rank) per section.
    assert_eq!(deck.n_states(), 6 + 4 * 4);
    assert_eq!(deck.locks(), [false, false, true]);
    let (_, ecc) = deck.modal_structure();
    assert_eq!(ecc.unwrap().r_e_m, -0.0018);

    let rig = r#"(
        structure: Rig((
            spring_count: 8, spring_stiffness_n_per_m: 1298.0, spring_half_distance_m: 0.29,
            total_mass_kg: -21.5, pitch_inertia_kg_m2: 0.99, zeta_h: 0.003, zeta_a: 0.014,
            roll: None, eccentricity: None, reference_span_m: 1.8,
        )),
        sections: SmartBridge(flap_inertia: None),
        aero: (width_m: 0.74),
    )"#;
    let cfg: DeckConfig = ron::from_str(rig).unwrap();
    assert_eq!(
        cfg.validate().unwrap_err().field(),
        "structure.rig.total_mass_kg"
    );
    let unknown = rig.replace("zeta_h:", "zeta_hh:");
    assert!(ron::from_str::<DeckConfig>(&unknown).is_err());
}
