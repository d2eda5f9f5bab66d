//! Scenario → model: the deck with its per-section aerodynamics, the actuators, the
//! controller, the wind, the sensors and the initial state, with the scenario's `effects`
//! applied where they physically live (`docs/effects.md`): structure and right-hand side in
//! the deck ([`plant::effects`]), H4*/A4* in the RFA, spanwise and turbulence in the wind,
//! lag, delay, friction and laser geometry in the rig parts.

use crate::error::{Context, Result, RigError, bail};
use aero_rfa::rfa::{FitReport, RogerRfa};
use flap_actuator::{ActuatorBank, Edge, Member};
use plant::effects::{Effect, ExternalEffect};
use plant::model::AeroelasticDeck;
use scenarios::schema::Scenario;
use sim_core::{Engine, IntegratorConfig};
use std::sync::Arc;
use tunnel::safety::SafetySwitch;
use tunnel::wind::WindField;

use crate::parts::{DeckPlant, RigParts};

/// The deck of a scenario and the fit report of its RFA.
pub fn deck(s: &Scenario) -> Result<(AeroelasticDeck, FitReport)> {
    let (mut rfa, report) = s.aero.rfa().context("building the aerodynamics (aero)")?;
    for e in &s.effects {
        if let Effect::AeroStiffness { scale } = e {
            let d = h4_a4_rfa(&s.aero, rfa.poles())?;
            rfa.add_scaled(&d, *scale)
                .context("effects: aero_stiffness")?;
        }
    }
    let n = s.deck.sections.sections().len();
    let mut rfas: Vec<RogerRfa> = vec![rfa; n];
    if let Some(truck) = &s.wind.truck {
        // The truck's lift and moment scales act on that section's loads.
        let j = truck
            .section
            .checked_sub(1)
            .filter(|j| *j < n)
            .with_context(|| {
                format!(
                    "wind.truck.section: {} is not a section 1..={n}",
                    truck.section
                )
            })?;
        rfas[j].scale_rows(truck.lift_scale, truck.moment_scale);
    }
    let external = plugin_effects(s)?;
    let deck = s
        .deck
        .build_with_effects(rfas, &s.effects, external)
        .map_err(|e| RigError::Invalid(format!("deck.{}: {e}", e.field())))?;
    // The exact integrator needs a deck affine in its state: amplitude damping is then held
    // over each actuator step (`docs/effects.md`).
    let deck = if matches!(s.run.engine.integrator, IntegratorConfig::LinearExact) {
        deck.holding_amplitude_damping()
    } else {
        deck
    };
    Ok((deck, report))
}

/// The loaded effect plugins of a scenario, in list order.
fn plugin_effects(s: &Scenario) -> Result<Vec<Arc<dyn ExternalEffect>>> {
    let mut out: Vec<Arc<dyn ExternalEffect>> = Vec::new();
    for (i, e) in s.effects.iter().enumerate() {
        if let Effect::Plugin { library, params } = e {
            let sections = s.deck.sections.sections();
            if sections.len() != flutterlab_effect_abi::FL_N_SECTIONS {
                bail!(
                    "effects[{i}]: effect plugins need {} sections, the deck has {}",
                    flutterlab_effect_abi::FL_N_SECTIONS,
                    sections.len()
                );
            }
            let geometry = flutterlab_effect_abi::FlEffectGeometry {
                section_y_m: std::array::from_fn(|j| sections[j].y_m),
                section_span_m: std::array::from_fn(|j| sections[j].span_m),
                width_m: s.deck.aero.width_m,
                air_density_kg_m3: s.deck.aero.air_density_kg_m3,
            };
            let path = std::path::Path::new(library);
            let p = crate::effect_plugin::EffectPlugin::load(path, params, &geometry)
                .with_context(|| format!("effects[{i}]: plugin {library}"))?;
            out.push(Arc::new(p));
        }
    }
    Ok(out)
}

/// The derivative set of `aero` (ignoring `drop`) with every derivative but H4*, A4* zero.
struct OnlyH4A4(aero_rfa::config::Dropped);

impl aero_rfa::DerivativeSet for OnlyH4A4 {
    fn at(&self, k: f64) -> aero_rfa::FlutterDerivatives {
        let fd = self.0.at(k);
        let mut out = aero_rfa::FlutterDerivatives::default();
        out.h[3] = fd.h[3];
        out.a[3] = fd.a[3];
        out
    }
}

/// The RFA of the H4*, A4* terms alone, fitted (linear least squares) with the given poles
/// on the scenario's fitting range: adding it to an RFA without H4*, A4* gives the RFA with
/// them, since the fit with fixed poles is linear in the data.
fn h4_a4_rfa(aero: &aero_rfa::AeroConfig, poles: &[f64]) -> Result<RogerRfa> {
    use aero_rfa::rfa::{KWeighting, RfaData, RfaFitOptions, fit_roger};
    let full = aero_rfa::AeroConfig {
        drop: Vec::new(),
        ..aero.clone()
    };
    let set = OnlyH4A4(full.derivative_set().context("effects: aero_stiffness")?);
    let opts = RfaFitOptions {
        weighting: KWeighting::Uniform,
        ..RfaFitOptions::for_u_red(aero.rfa.u_red_min, aero.rfa.u_red_max, aero.rfa.n_k)
    };
    let data = RfaData::sample(&set, &opts).context("effects: aero_stiffness")?;
    let (d, _) = fit_roger(&data, poles, KWeighting::Uniform).context("effects: aero_stiffness")?;
    Ok(d)
}

/// The scenario's engine and the number of base steps its run takes.
pub fn engine(s: &Scenario) -> Result<(Engine, u64)> {
    let engine =
        Engine::new(s.run.engine).map_err(|e| RigError::Invalid(format!("run.engine: {e}")))?;
    let n_steps = engine
        .schedule()
        .steps_for(s.run.duration_s)
        .map_err(|e| RigError::Invalid(format!("run.duration_s: {e}")))?;
    Ok((engine, n_steps))
}

/// The initial state: the release's static deflection, or rest.
pub fn initial_state(s: &Scenario, deck: &AeroelasticDeck) -> Result<Vec<f64>> {
    match &s.release {
        Some(r) => r
            .initial_state(deck, &s.sensors.lasers)
            .map_err(|e| RigError::Invalid(format!("release.{}: {e}", e.field()))),
        None => Ok(deck.zero_state()),
    }
}

/// The discrete parts of the rig, held before the release when the scenario says
/// `pre_release: Held` ([`RigParts::hold`]).
pub fn parts(s: &Scenario, plant: &DeckPlant) -> Result<RigParts> {
    let tick_s = s.run.engine.control_period_s;
    let controller = s
        .controller
        .build(tick_s)
        .map_err(|e| RigError::Invalid(format!("controller: {e}")))?;
    let mut actuators = Vec::with_capacity(8);
    for edge in [Edge::Leading, Edge::Trailing] {
        for j in 0..4 {
            let a = Member::build(&s.actuators.for_edge(edge)).map_err(|e| {
                RigError::Invalid(format!("actuators ({edge:?} flap {}): {e}", j + 1))
            })?;
            actuators.push(a);
        }
    }
    let actuators = ActuatorBank::new(actuators);
    let wind = WindField::new(with_seed(s, with_effects(s.wind.clone(), &s.effects)))
        .map_err(|e| RigError::Invalid(format!("wind: {e}")))?;
    let parts = RigParts::new(
        &plant.deck,
        s.sensors.lasers,
        s.sensors.encoder,
        controller,
        actuators,
        wind,
        SafetySwitch::new(&s.run.safety),
        s.run.engine.actuator_period_s,
    );
    let mut parts = if s.effects.is_empty() {
        parts
    } else {
        parts.with_effects(&s.effects)
    };
    if s.pre_release == plant::PreRelease::Held {
        let x0 = initial_state(s, &plant.deck)?;
        parts.hold(&x0).context("pre_release: Held")?;
    }
    Ok(parts)
}

/// The wind with the spanwise factors and the turbulence level of `effects`: speed factors
/// multiplied, turbulence intensities added in quadrature (a wind without turbulence gets the
/// tunnel's spectrum, `TurbulenceConfig::tunnel`, at the effect's intensity).
pub fn with_effects(
    mut w: tunnel::wind::WindConfig,
    effects: &[Effect],
) -> tunnel::wind::WindConfig {
    for e in effects {
        match e {
            Effect::SpanwiseWind { factors } => {
                for (sec, f) in w.sections.iter_mut().zip(factors) {
                    sec.speed_factor *= f;
                }
            }
            Effect::Turbulence { intensity } => {
                let t = w.turbulence.get_or_insert(tunnel::wind::TurbulenceConfig {
                    intensity: 0.0,
                    ..tunnel::wind::TurbulenceConfig::tunnel(0)
                });
                t.intensity = t.intensity.hypot(*intensity);
            }
            _ => {}
        }
    }
    w
}

/// The wind configuration with the run's seed mixed into the turbulence seed, so that a sweep
/// over `run.seed` changes every random process.
fn with_seed(s: &Scenario, mut w: tunnel::wind::WindConfig) -> tunnel::wind::WindConfig {
    if let Some(t) = w.turbulence.as_mut() {
        t.seed = t
            .seed
            .wrapping_add(s.run.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    }
    w
}
