//! `identify` on synthetic campaigns of the seed's cases I–III: runs simulated from the
//! scenario (the truth), the lasers given seeded Gaussian noise per repeat, then identified.
//! The truth is the scenario's own structure and its derivative set at the identified K.

use std::sync::OnceLock;

use aero_rfa::derivatives::DerivativeSet;
use flutterlab::flutter_cmd::{FlutterMethod, analyze};
use flutterlab::identify::{
    ControlCase, DECK_NAMES, Identification, IdentifyConfig, RunSeries, identified_scenario,
    identify, scenario_ron,
};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use scenarios::schema::{ActuatorsConfig, Scenario};

use crate::it_sim_common::load;

/// Laser noise, mm (1 σ), on top of the lasers' 0.1 mm quantization.
const LASER_NOISE_MM: f64 = 0.05;
/// Repeats per wind speed.
const REPEATS: u32 = 3;

/// The runs of one case: each wind speed simulated once per repeat with a slightly
/// different pull-up (24.5, 25, 25.5 mm) and its own laser noise.
fn campaign(
    file: &str,
    case: ControlCase,
    winds: &[f64],
    actuators: ActuatorsConfig,
) -> (Scenario, Vec<RunSeries>) {
    let (base, _) = load(file, &[]);
    let mut runs = Vec::new();
    for (w, &u) in winds.iter().enumerate() {
        for r in 0..REPEATS {
            let mut s = base.clone();
            s.actuators = actuators.clone();
            s.wind.mean_speed[0].speed_mps = u;
            s.run.duration_s = case.window_s() + 0.6;
            if let Some(plant::release::Release::Edge { height_mm, .. }) = &mut s.release {
                *height_mm = 24.5 + 0.5 * r as f64;
            }
            let sim = flutterlab::simulate::simulate(&s).expect("simulate");
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 * w as u64 + r as u64);
            let noise = Normal::new(0.0, LASER_NOISE_MM).unwrap();
            let mut frames = sim.frames.clone();
            for f in &mut frames {
                for l in &mut f.lasers_mm {
                    *l += noise.sample(&mut rng);
                }
            }
            let id = format!("{}_{u}mps_r{r}", s.name);
            runs.push(
                RunSeries::from_frames(&id, case, r, &frames, sim.step_ns, &s.sensors.lasers)
                    .expect("series"),
            );
        }
    }
    (base, runs)
}

const CASE_I_WINDS: [f64; 8] = [0.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

fn case_i() -> &'static (Scenario, Vec<RunSeries>) {
    static C: OnceLock<(Scenario, Vec<RunSeries>)> = OnceLock::new();
    // Flaps fixed: the actuator model does not matter, ideal ones are faster.
    C.get_or_init(|| {
        campaign(
            "ch10_case1_none.ron",
            ControlCase::None,
            &CASE_I_WINDS,
            ActuatorsConfig::Ideal,
        )
    })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn case_i_structure_and_derivatives_recovered() {
    let (base, runs) = case_i();
    let cfg = IdentifyConfig::from_scenario(base).unwrap();
    let id: Identification = identify(runs, &cfg).unwrap();
    println!("{}", id.to_text());

    // Structure (Table 10.2 form, per unit span) against the scenario's.
    let (truth, ecc) = base.deck.structure.to_structure().unwrap().to_modal();
    let m = &id
        .structures
        .iter()
        .find(|s| s.case == ControlCase::None)
        .unwrap()
        .modal;
    for (name, est, tru, tol) in [
        ("omega_h", m.omega_h_rad_s.mean, truth.omega_h_rad_s, 0.02),
        ("omega_a", m.omega_a_rad_s.mean, truth.omega_a_rad_s, 0.02),
        ("m", m.mass_kg_per_m.mean, truth.mass_kg_per_m, 0.02),
        (
            "I",
            m.inertia_kg_m2_per_m.mean,
            truth.inertia_kg_m2_per_m,
            0.02,
        ),
        ("zeta_h", m.zeta_h.mean, truth.zeta_h, 0.02),
        ("zeta_a", m.zeta_a.mean, truth.zeta_a, 0.02),
    ] {
        println!(
            "{name}: identified {est:.6}, truth {tru:.6}, error {:.3} %",
            100.0 * rel(est, tru)
        );
        assert!(rel(est, tru) < tol, "{name}: {est} vs {tru}");
    }
    let r_e = ecc.unwrap().r_e_m;
    println!(
        "r_e: identified {:.3} mm, truth {:.3} mm",
        1e3 * m.r_e_m.mean,
        1e3 * r_e
    );
    assert!(rel(m.r_e_m.mean, r_e) < 0.2);

    // Derivatives against the model's own at the same K.
    let set = base.aero.derivative_set().unwrap();
    // Worst relative error per derivative over U <= 7 m/s (<= 70 % of U_f = 10.08 m/s) and
    // over all speeds (8 and 9 m/s: reported, see docs/identify.md).
    let mut worst = [[0.0f64; 8]; 2];
    for p in id
        .derivatives
        .iter()
        .filter(|p| p.case == ControlCase::None)
    {
        for (d, name) in DECK_NAMES.iter().enumerate() {
            let col = if matches!(d, 0 | 3 | 4 | 7) { 0 } else { 1 };
            let k = 2.0 * std::f64::consts::PI / p.u_red[col].mean;
            let tru = name.get(&set.at(k));
            let e = rel(p.values[d].mean, tru);
            if p.wind_mps < 7.5 {
                worst[0][d] = worst[0][d].max(e);
            }
            worst[1][d] = worst[1][d].max(e);
            println!(
                "U = {:.1}: {name:?} = {:.4} ± {:.4}, truth {tru:.4} ({:.1} %)",
                p.wind_mps,
                p.values[d].mean,
                p.values[d].std,
                100.0 * e
            );
        }
    }
    for (d, name) in DECK_NAMES.iter().enumerate() {
        println!(
            "worst {name:?}: {:.1} % (U <= 7 m/s), {:.1} % (all)",
            100.0 * worst[0][d],
            100.0 * worst[1][d]
        );
    }
    // The identified scenario loads and flutters within a few % of the true model.
    // With the seed's plain Eq 10.15 the 9 m/s point (H2*, A2* far off near flutter) bends
    // the fits so that no flutter is found; the mode-coupling correction is used here.
    let cfg3 = IdentifyConfig {
        mode_correction_passes: 3,
        ..cfg.clone()
    };
    let id3 = identify(runs, &cfg3).unwrap();
    let s = identified_scenario(base, &id3, &cfg3).unwrap();
    let text = scenario_ron(&s).unwrap();
    let back: Scenario = scenarios::from_str_validated(&text, "identified.ron", &[]).unwrap();
    let uf = analyze(&back, FlutterMethod::Theodorsen, &[])
        .unwrap()
        .flutter_speed_mps
        .unwrap();
    let uf_true = analyze(base, FlutterMethod::Theodorsen, &[])
        .unwrap()
        .flutter_speed_mps
        .unwrap();
    println!("flutter: identified scenario {uf:.3} m/s, truth {uf_true:.3} m/s");
    // H1*, A2*, A3* within 10 % up to 7 m/s.
    for d in [0, 5, 6] {
        assert!(
            worst[0][d] < 0.10,
            "{:?}: worst error {:.1} %",
            DECK_NAMES[d],
            100.0 * worst[0][d]
        );
    }
    assert!(rel(uf, uf_true) < 0.03, "{uf} vs {uf_true}");
}
