//! End-to-end check of the assembled model against the seed: the flat-plate (Theodorsen)
//! aerodynamics of aero-rfa, realized as a Roger RFA on each of the four sections, on the
//! Table 10.2 structure, loses stability at Table 10.8's "Theodorsen, 8 FDs" speeds
//! (theoretical FDs: 10.06 m/s; with eccentricity: 10.53 m/s). The time-domain model is
//! linear, so its state matrix is read off `rhs` column by column; flutter is where the
//! largest real part of its eigenvalues crosses zero. (nalgebra's uncapped
//! `complex_eigenvalues()` did not return on these matrices; a capped `Schur::try_new` does.)

mod common;

use aero_rfa::flat_plate::FlatPlate;
use aero_rfa::rfa::{KWeighting, PoleSearch, RfaData, RfaFitOptions, fit_roger_optimized};
use plant::{AeroelasticDeck, DofLocks, Eccentricity, IdentifiedStructure};

fn flutter_speed(deck: &AeroelasticDeck) -> f64 {
    let (mut lo, mut hi) = (6.0, 16.0);
    assert!(common::max_real_part(deck, lo) < 0.0 && common::max_real_part(deck, hi) > 0.0);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if common::max_real_part(deck, mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn flat_plate_flutter_speed_matches_table_10_8() {
    let data = RfaData::sample(
        &FlatPlate::smartbridge(),
        &RfaFitOptions::for_u_red(1.0, 100.0, 120),
    )
    .unwrap();
    let (rfa, rep) = fit_roger_optimized(
        &data,
        &[0.1, 0.6],
        KWeighting::Uniform,
        PoleSearch::default(),
    )
    .unwrap();
    eprintln!("poles {:?}, fit {:.1e}", rfa.poles(), rep.worst_max_rel());
    assert!(
        rep.worst_max_rel() < 1e-3,
        "RFA fit {}",
        rep.worst_max_rel()
    );
    for (ecc, expected) in [(None, 10.06), (Some(Eccentricity::TABLE_10_2), 10.53)] {
        let s = IdentifiedStructure {
            eccentricity: ecc,
            ..IdentifiedStructure::table_10_2()
        }
        .to_structure()
        .unwrap();
        let deck = common::deck(s, None, &rfa, DofLocks::default());
        let uf = flutter_speed(&deck);
        eprintln!("eccentricity {ecc:?}: U_f = {uf:.3} m/s (Table 10.8: {expected})");
        assert!(
            (uf / expected - 1.0).abs() < 0.005,
            "U_f = {uf}, seed {expected}"
        );
    }
}
