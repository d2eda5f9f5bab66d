//! The scenario file: one RON document that composes each crate's plain config struct.
//!
//! Data flows one way: a [`Scenario`] is read and validated here, the root program builds
//! the model (plant, aerodynamics, actuators, controller, wind) from it, the engine runs it,
//! recorders and analysis consume the run. Units are in field names; signs follow
//! `docs/conventions.md`.

use serde::{Deserialize, Serialize};

use aero_rfa::AeroConfig;
use controllers::ControllerConfig;
use flap_actuator::{ActuatorConfig, DcMotorConfig, Edge};
use plant::effects::Effect;
use plant::model::DeckConfig;
use plant::release::{PreRelease, Release};
use plant::sensors::{Encoder, LaserArray};
use sim_core::schedule::EngineConfig;
use tunnel::safety::SafetyConfig;
use tunnel::wind::WindConfig;

use crate::{Issues, Validate};

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in reports and recordings.
    pub name: String,
    /// What the scenario reproduces (free text).
    #[serde(default)]
    pub description: String,
    /// Structure, sections and flaps, locks, air density and width.
    pub deck: DeckConfig,
    /// Flutter derivatives and their time-domain approximation.
    pub aero: AeroConfig,
    /// Flap actuator model (default: ideal).
    #[serde(default)]
    pub actuators: ActuatorsConfig,
    /// Control law (default: all flaps fixed at 0).
    #[serde(default = "fixed_flaps")]
    pub controller: ControllerConfig,
    /// Wind (default: still air).
    #[serde(default = "still_air")]
    pub wind: WindConfig,
    /// Initial condition: a pull-up release; `None`: the deck starts at rest at zero.
    #[serde(default)]
    pub release: Option<Release>,
    /// What the control board did while the deck was held before the release: `Off` (default:
    /// the board starts with the release, delay lines empty, flaps at 0) or `Held` (the law
    /// ran while the deck was held: flaps at rest at A·u(0), delay lines full of u(0)).
    #[serde(default, skip_serializing_if = "PreRelease::is_off")]
    pub pre_release: PreRelease,
    /// Sensors (default: SmartBridge lasers and encoders).
    #[serde(default)]
    pub sensors: SensorsConfig,
    /// Run length, rates, integrator, safety, seed.
    #[serde(default)]
    pub run: RunConfig,
    /// Physical effects switched on over the baseline model (`docs/effects.md`), e.g.
    /// `[WakeShadowing(strength: 0.4, reference_deg: 10.0), DragWireStiffness(k_n_per_m: 300)]`;
    /// default none.
    #[serde(default)]
    pub effects: Vec<Effect>,
}

fn fixed_flaps() -> ControllerConfig {
    ControllerConfig::Fixed(Default::default())
}

fn still_air() -> WindConfig {
    WindConfig::uniform(0.0)
}

/// Flap actuators of all eight flaps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub enum ActuatorsConfig {
    /// Follows the setpoint exactly (within the ±30° software limit).
    #[default]
    Ideal,
    /// The full DC-motor model: the SmartBridge flap preset of each edge
    /// (`DcMotorConfig::smartbridge_flap`, model-based 16 m/s gains of Table 6.2).
    SmartBridgeFull,
    /// The full DC-motor model with one configuration per edge.
    Full {
        /// The leading flaps' motor.
        leading: Box<DcMotorConfig>,
        /// The trailing flaps' motor.
        trailing: Box<DcMotorConfig>,
    },
    /// The same reduced or full model for every flap.
    All(ActuatorConfig),
}

impl ActuatorsConfig {
    /// The actuator model of one flap.
    pub fn for_edge(&self, edge: Edge) -> ActuatorConfig {
        match self {
            Self::Ideal => ActuatorConfig::Ideal,
            Self::SmartBridgeFull => {
                ActuatorConfig::Full(Box::new(DcMotorConfig::smartbridge_flap(edge)))
            }
            Self::Full { leading, trailing } => ActuatorConfig::Full(match edge {
                Edge::Leading => leading.clone(),
                Edge::Trailing => trailing.clone(),
            }),
            Self::All(c) => c.clone(),
        }
    }
}

/// The rig's sensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorsConfig {
    /// The four lasers (Eq 5.2).
    #[serde(default)]
    pub lasers: LaserArray,
    /// The flap encoders.
    #[serde(default = "Encoder::smartbridge")]
    pub encoder: Encoder,
}

/// Run settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Simulated duration, s (default 10).
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Rates and integrator (default: 1 ms RK4, 200 Hz sensors and controller, 1 kHz
    /// actuators, 200 Hz recording).
    #[serde(default = "EngineConfig::smartbridge_default")]
    pub engine: EngineConfig,
    /// Safety switch: wind off when a laser exceeds the threshold (default 40 mm).
    #[serde(default)]
    pub safety: SafetyConfig,
    /// Seed of every random process (turbulence, noise); default 0.
    #[serde(default)]
    pub seed: u64,
}

fn default_duration() -> f64 {
    10.0
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            duration_s: default_duration(),
            engine: EngineConfig::smartbridge_default(),
            safety: SafetyConfig::default(),
            seed: 0,
        }
    }
}

impl Validate for Scenario {
    fn validate(&self) -> Result<(), Vec<crate::FieldIssue>> {
        let mut issues = Issues::new();
        if let Err(e) = self.deck.validate() {
            issues.push(format!("deck.{}", e.field()), e.to_string());
        }
        for issue in self.controller.check() {
            issues.push(format!("controller.{}", issue.field), issue.message);
        }
        if let Some(r) = &self.release
            && let Err(e) = r.validate()
        {
            issues.push(format!("release.{}", e.field()), e.to_string());
        }
        if let Err(e) = self.sensors.lasers.validate() {
            issues.push(format!("sensors.lasers.{}", e.field()), e.to_string());
        }
        if let Err(e) = self.sensors.encoder.validate() {
            issues.push(format!("sensors.encoder.{}", e.field()), e.to_string());
        }
        for (i, e) in self.effects.iter().enumerate() {
            if let Err(err) = e.validate() {
                issues.push(format!("effects[{i}].{}", err.field()), err.to_string());
            }
        }
        if self.run.engine.integrator == sim_core::IntegratorConfig::LinearExact {
            // Amplitude damping is held over each actuator step there (docs/effects.md).
            let nonlinear = self
                .effects
                .iter()
                .enumerate()
                .find(|(_, e)| matches!(e, Effect::Plugin { .. }));
            if let Some((i, e)) = nonlinear {
                issues.push(
                    "run.engine.integrator",
                    format!(
                        "LinearExact needs a model linear in its state, but effects[{i}] ({}) \
                         is not; use Rk4(dt_s: ...)",
                        e.name()
                    ),
                );
            }
            if self.wind.turbulence.is_some() {
                issues.push(
                    "run.engine.integrator",
                    "LinearExact with wind.turbulence would rebuild its matrix exponential at \
                     every actuator tick (the wind speed changes the state matrix), 15-30x \
                     slower than Rk4(dt_s: 0.001); use Rk4",
                );
            }
        }
        if let Err(e) = self.wind.validate() {
            issues.push(format!("wind.{}", e.field), e.message);
        }
        for edge in Edge::BOTH {
            if let Err(e) = self.actuators.for_edge(edge).validate() {
                let edge = match edge {
                    Edge::Leading => "leading",
                    Edge::Trailing => "trailing",
                };
                issues.push("actuators", format!("{edge} flaps: {e}"));
            }
        }
        if let Err(e) = self.run.safety.validate() {
            issues.push(format!("run.safety.{}", e.field), e.message);
        }
        let schedule = sim_core::Schedule::new(&self.run.engine);
        if let Err(e) = &schedule {
            issues.push(format!("run.engine.{}", engine_field(e)), e.to_string());
        }
        if !(self.run.duration_s.is_finite() && self.run.duration_s > 0.0) {
            issues.push(
                "run.duration_s",
                format!("must be > 0, found {}", self.run.duration_s),
            );
        } else if let Ok(sch) = &schedule
            && let Err(e) = sch.steps_for(self.run.duration_s)
        {
            issues.push("run.duration_s", e.to_string());
        }
        issues.finish()
    }
}

/// The engine field a schedule error is about (a path inside `run.engine`).
fn engine_field(e: &sim_core::SimError) -> &'static str {
    use sim_core::SimError::{NonIntegerRatio, NonPositive};
    match e {
        // the base step against the RK4 step: the integrator's dt_s is the one to change
        NonIntegerRatio {
            base_what: "integrator.dt_s",
            ..
        } => "integrator",
        NonPositive { what, .. } | NonIntegerRatio { what, .. } => what,
        _ => "integrator",
    }
}
