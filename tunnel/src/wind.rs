//! The wind model (seed ch. 13): mean speed ramps, per-section speed factors and incidence
//! (funnel, ramp under the deck), seeded von Kármán turbulence (1.8 % in the tunnel), the
//! "truck" local aerodynamic change, the pitot reading and the safety switch-off.
//!
//! Per section j (S1..S4, conventions) at time t:
//!
//! ```text
//! U_j(t) = U_eff(t) · f_j · f_truck,j · (1 + I · ξ_j(X(t)))
//! θ_j(t) = θ_j + Δθ_truck,j
//! ```
//!
//! * `U_eff(t)`: the piecewise-linear mean speed `U(t)`, or after a switch-off the run-down
//!   (immediate by default: the seed only says the wind was turned off, it gives no run-down
//!   time constant; an optional first-order time constant can be set).
//! * `ξ_j`: a zero-mean, unit-variance random field of the travelled air distance
//!   `X(t) = ∫ U_eff dt` (Taylor's frozen turbulence), built as a sum of cosines whose
//!   wavenumber spectrum is the von Kármán longitudinal spectrum. At a constant mean speed U
//!   its time spectrum is the von Kármán spectrum
//!   `S_u(f) = σ² · (4 L / U) / (1 + 70.8 (f L / U)²)^(5/6)`, σ = I U; with ramps it follows
//!   the local mean speed. The amplitudes are normalized so that the represented band
//!   carries exactly the variance σ² (the band is κL ∈ [min_kappa_l, max_kappa_l]).
//! * Spanwise: `Full` coherence (default, the same ξ for all sections: the 1.8 m model is
//!   short compared with the tunnel's large eddies — an assumption) or `Independent`
//!   (one independent stream per section, seeded from the same seed).
//! * The pitot tube (fixed, on the wall near S1, ch. 14) reads `U_eff · f_pitot · (1 + I ξ_p)`
//!   where ξ_p is the stream of the section it is mounted by.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::modes::Modes;

pub use smartbridge::N_SECTIONS;

/// The von Kármán constant 70.8 of the longitudinal spectrum.
pub const VON_KARMAN_C: f64 = 70.8;

/// A node of the piecewise-linear mean speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RampPoint {
    /// Time, s.
    pub t_s: f64,
    /// Mean speed at that time, m/s.
    pub speed_mps: f64,
}

/// Static (time-invariant) wind of one section: the funnel (speed factor) and the ramp under
/// the deck (incidence).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionWindConfig {
    /// Local speed / mean speed, –.
    #[serde(default = "one")]
    pub speed_factor: f64,
    /// Mean incidence of the local flow, rad (positive nose-up relative flow, i.e. the same
    /// sense as pitch).
    #[serde(default)]
    pub incidence_rad: f64,
}

impl Default for SectionWindConfig {
    fn default() -> Self {
        Self {
            speed_factor: 1.0,
            incidence_rad: 0.0,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// Spanwise structure of the turbulence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SpanwiseCoherence {
    /// The same fluctuation on every section.
    #[default]
    Full,
    /// Independent fluctuations per section (same spectrum, different phases).
    Independent,
}

/// Seeded von Kármán longitudinal turbulence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceConfig {
    /// Turbulence intensity σ_u / U, – (seed ch. 13: 1.8 % averaged over the section).
    #[serde(default = "default_intensity")]
    pub intensity: f64,
    /// Integral length scale L, m. The seed does not state it: the default 0.2 m (a tenth of
    /// the 2 m wide channel) is an assumption.
    #[serde(default = "default_length_scale")]
    pub length_scale_m: f64,
    /// Seed of the random phases and wavenumbers.
    pub seed: u64,
    /// Number of cosine modes per stream.
    #[serde(default = "default_modes")]
    pub n_modes: usize,
    /// Lowest represented wavenumber × L (κ in cycles per metre), –.
    #[serde(default = "default_min_kl")]
    pub min_kappa_l: f64,
    /// Highest represented wavenumber × L, –.
    #[serde(default = "default_max_kl")]
    pub max_kappa_l: f64,
    /// Spanwise coherence.
    #[serde(default)]
    pub spanwise: SpanwiseCoherence,
}

fn default_intensity() -> f64 {
    0.018
}
fn default_length_scale() -> f64 {
    0.2
}
fn default_modes() -> usize {
    256
}
fn default_min_kl() -> f64 {
    1e-3
}
fn default_max_kl() -> f64 {
    100.0
}

impl TurbulenceConfig {
    /// The tunnel's turbulence (1.8 %) with the default length scale and modes.
    pub fn tunnel(seed: u64) -> Self {
        Self {
            intensity: default_intensity(),
            length_scale_m: default_length_scale(),
            seed,
            n_modes: default_modes(),
            min_kappa_l: default_min_kl(),
            max_kappa_l: default_max_kl(),
            spanwise: SpanwiseCoherence::Full,
        }
    }

    /// One-sided von Kármán time spectrum S_u(f), (m/s)²/Hz, at a constant mean speed.
    pub fn spectrum_mps2_per_hz(&self, mean_speed_mps: f64, f_hz: f64) -> f64 {
        let sigma = self.intensity * mean_speed_mps;
        let a = self.length_scale_m / mean_speed_mps;
        sigma * sigma * 4.0 * a / (1.0 + VON_KARMAN_C * (f_hz * a).powi(2)).powf(5.0 / 6.0)
    }
}

/// The "truck" (ch. 13.2.1): a 5×8×20 cm block on one section. The seed only measured its
/// effect, so it is modelled (assumption) as a named local term: a wind-speed factor, an
/// incidence offset and lift/moment coefficient scales on that section, all neutral by
/// default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruckConfig {
    /// The section it sits on, 1..=4 (S1..S4; the seed's truck is on S1).
    pub section: usize,
    /// Local speed factor, –.
    #[serde(default = "one")]
    pub speed_factor: f64,
    /// Incidence offset, rad.
    #[serde(default)]
    pub incidence_offset_rad: f64,
    /// Scale of the section's lift, –.
    #[serde(default = "one")]
    pub lift_scale: f64,
    /// Scale of the section's moment, –.
    #[serde(default = "one")]
    pub moment_scale: f64,
}

/// The fixed pitot tube.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PitotConfig {
    /// Pitot speed / mean speed, – (ch. 14: 9.7 m/s normal, 10.0 with the funnel, 10.2 with
    /// the ramp at the same fan speed).
    #[serde(default = "one")]
    pub speed_factor: f64,
    /// The section it is mounted by, 1..=4 (ch. 14: near S1); it sees that section's
    /// turbulence stream.
    #[serde(default = "pitot_section")]
    pub section: usize,
}

fn pitot_section() -> usize {
    1
}

impl Default for PitotConfig {
    fn default() -> Self {
        Self {
            speed_factor: 1.0,
            section: 1,
        }
    }
}

/// What happens when the wind is switched off (safety trip).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchOffConfig {
    /// First-order fan run-down time constant, s. `None` (default): the wind is zero from
    /// the trip step on (the seed gives no run-down time).
    #[serde(default)]
    pub rundown_time_constant_s: Option<f64>,
}

/// Wind configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindConfig {
    /// Mean speed nodes, strictly increasing in time; linear in between, constant before the
    /// first and after the last.
    pub mean_speed: Vec<RampPoint>,
    /// Per-section static wind (S1..S4).
    #[serde(default)]
    pub sections: [SectionWindConfig; N_SECTIONS],
    /// Turbulence, none by default.
    #[serde(default)]
    pub turbulence: Option<TurbulenceConfig>,
    /// The truck, none by default.
    #[serde(default)]
    pub truck: Option<TruckConfig>,
    /// The pitot tube.
    #[serde(default)]
    pub pitot: PitotConfig,
    /// Switch-off behaviour.
    #[serde(default)]
    pub switch_off: SwitchOffConfig,
}

impl WindConfig {
    /// A uniform, steady wind.
    pub fn uniform(speed_mps: f64) -> Self {
        Self {
            mean_speed: vec![RampPoint {
                t_s: 0.0,
                speed_mps,
            }],
            sections: Default::default(),
            turbulence: None,
            truck: None,
            pitot: PitotConfig::default(),
            switch_off: SwitchOffConfig::default(),
        }
    }
}

/// The wind seen by one section.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionSample {
    /// Local longitudinal speed, m/s.
    pub speed_mps: f64,
    /// Local incidence, rad.
    pub incidence_rad: f64,
    /// Lift coefficient scale (truck), –.
    pub lift_scale: f64,
    /// Moment coefficient scale (truck), –.
    pub moment_scale: f64,
}

/// The wind at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindSample {
    /// Mean speed U_eff (ramp, after switch-off), m/s.
    pub mean_mps: f64,
    /// Per section S1..S4.
    pub per_section: [SectionSample; N_SECTIONS],
    /// Pitot reading, m/s.
    pub pitot_mps: f64,
    /// Whether the wind has been switched off.
    pub switched_off: bool,
}

/// The wind's dynamic state: the switch-off, if it happened (turbulence is a function of the
/// step alone). [`sim_core::Snapshot::State`] of [`WindField`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SwitchOff {
    step: u64,
    t_s: f64,
    speed_mps: f64,
    distance_m: f64,
}

impl sim_core::Snapshot for WindField {
    type State = Option<SwitchOff>;
    fn snapshot(&self) -> Self::State {
        self.off
    }
    fn restore(&mut self, state: &Self::State) -> Result<(), sim_core::RestoreError> {
        self.off = *state;
        Ok(())
    }
}

/// The wind field, built from a [`WindConfig`]. `sample` does not allocate.
#[derive(Debug, Clone, PartialEq)]
pub struct WindField {
    cfg: WindConfig,
    /// ∫U dt from 0 to each node time, m.
    node_distance_m: Vec<f64>,
    /// One stream (Full) or one per section (Independent).
    streams: Vec<Modes>,
    off: Option<SwitchOff>,
    /// Per section, what does not change in time: (speed factor, incidence, lift scale,
    /// moment scale) with the truck's applied, and the stream it reads; the pitot's factor
    /// and stream.
    sections: [(SectionSample, usize); N_SECTIONS],
    pitot: (f64, usize),
}

fn err(field: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError {
        part: "wind",
        field: field.into(),
        message: message.into(),
    }
}

fn finite_nonneg(what: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(err(what, format!("must be finite and ≥ 0, got {v}")))
    }
}

impl WindConfig {
    /// Check every value (what [`WindField::new`] checks before it builds the field).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let cfg = self;
        let nodes = &cfg.mean_speed;
        if nodes.is_empty() {
            return Err(err("mean_speed", "needs at least one node"));
        }
        for (i, p) in nodes.iter().enumerate() {
            if !p.t_s.is_finite() {
                return Err(err(format!("mean_speed[{i}].t_s"), "is not finite"));
            }
            finite_nonneg(&format!("mean_speed[{i}].speed_mps"), p.speed_mps)?;
            if i > 0 && p.t_s <= nodes[i - 1].t_s {
                return Err(err(
                    format!("mean_speed[{i}].t_s"),
                    format!(
                        "times must increase strictly: node {i} at {} s after {} s",
                        p.t_s,
                        nodes[i - 1].t_s
                    ),
                ));
            }
        }
        for (j, s) in cfg.sections.iter().enumerate() {
            finite_nonneg(&format!("sections[{j}].speed_factor"), s.speed_factor)?;
            if !s.incidence_rad.is_finite() {
                return Err(err(format!("sections[{j}].incidence_rad"), "is not finite"));
            }
        }
        if let Some(t) = &cfg.truck {
            if !(1..=N_SECTIONS).contains(&t.section) {
                return Err(err(
                    "truck.section",
                    format!("must be 1..=4, got {}", t.section),
                ));
            }
            finite_nonneg("truck.speed_factor", t.speed_factor)?;
            finite_nonneg("truck.lift_scale", t.lift_scale)?;
            finite_nonneg("truck.moment_scale", t.moment_scale)?;
            if !t.incidence_offset_rad.is_finite() {
                return Err(err("truck.incidence_offset_rad", "is not finite"));
            }
        }
        if !(1..=N_SECTIONS).contains(&cfg.pitot.section) {
            return Err(err(
                "pitot.section",
                format!("must be 1..=4, got {}", cfg.pitot.section),
            ));
        }
        finite_nonneg("pitot.speed_factor", cfg.pitot.speed_factor)?;
        if let Some(tau) = cfg.switch_off.rundown_time_constant_s
            && !(tau.is_finite() && tau > 0.0)
        {
            return Err(err(
                "switch_off.rundown_time_constant_s",
                format!("must be > 0, got {tau}"),
            ));
        }
        if let Some(t) = &cfg.turbulence {
            finite_nonneg("turbulence.intensity", t.intensity)?;
            if !(t.length_scale_m.is_finite() && t.length_scale_m > 0.0) {
                return Err(err(
                    "turbulence.length_scale_m",
                    format!("must be > 0, got {}", t.length_scale_m),
                ));
            }
            if t.n_modes == 0 {
                return Err(err("turbulence.n_modes", "must be ≥ 1"));
            }
            if !(t.min_kappa_l > 0.0 && t.max_kappa_l > t.min_kappa_l && t.max_kappa_l.is_finite())
            {
                return Err(err(
                    "turbulence.min_kappa_l",
                    "needs 0 < min_kappa_l < max_kappa_l",
                ));
            }
        }
        Ok(())
    }
}

impl WindField {
    /// Validate the configuration and build the turbulence modes.
    pub fn new(cfg: WindConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let nodes = &cfg.mean_speed;
        // cumulative distance at the nodes (trapezoid = exact for piecewise linear)
        let mut node_distance_m = Vec::with_capacity(nodes.len());
        let mut d = 0.0;
        node_distance_m.push(nodes[0].speed_mps * nodes[0].t_s); // constant before node 0
        for w in nodes.windows(2) {
            d += 0.5 * (w[0].speed_mps + w[1].speed_mps) * (w[1].t_s - w[0].t_s);
            node_distance_m.push(node_distance_m[0] + d);
        }
        let streams = match &cfg.turbulence {
            None => Vec::new(),
            Some(t) => {
                let n_streams = match t.spanwise {
                    SpanwiseCoherence::Full => 1,
                    SpanwiseCoherence::Independent => N_SECTIONS,
                };
                (0..n_streams).map(|j| build_modes(t, j as u64)).collect()
            }
        };
        let stream_of = |j: usize| if streams.len() == 1 { 0 } else { j };
        let sections = std::array::from_fn(|j| {
            let c = cfg.sections[j];
            let mut sec = SectionSample {
                speed_mps: c.speed_factor,
                incidence_rad: c.incidence_rad,
                lift_scale: 1.0,
                moment_scale: 1.0,
            };
            if let Some(t) = &cfg.truck
                && t.section == j + 1
            {
                sec.speed_mps *= t.speed_factor;
                sec.incidence_rad += t.incidence_offset_rad;
                sec.lift_scale = t.lift_scale;
                sec.moment_scale = t.moment_scale;
            }
            (sec, stream_of(j))
        });
        let pitot = (cfg.pitot.speed_factor, stream_of(cfg.pitot.section - 1));
        Ok(Self {
            cfg,
            node_distance_m,
            streams,
            off: None,
            sections,
            pitot,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &WindConfig {
        &self.cfg
    }

    /// The undisturbed mean speed U(t) of the ramps, m/s (ignores a switch-off).
    #[inline]
    pub fn ramp_speed_mps(&self, t_s: f64) -> f64 {
        let nodes = &self.cfg.mean_speed;
        let i = nodes.partition_point(|p| p.t_s <= t_s);
        if i == 0 {
            return nodes[0].speed_mps;
        }
        if i == nodes.len() {
            return nodes[i - 1].speed_mps;
        }
        let (a, b) = (nodes[i - 1], nodes[i]);
        a.speed_mps + (b.speed_mps - a.speed_mps) * ((t_s - a.t_s) / (b.t_s - a.t_s))
    }

    /// ∫₀ᵗ U dt of the ramps, m (negative t integrates the constant first node backwards).
    pub fn ramp_distance_m(&self, t_s: f64) -> f64 {
        let nodes = &self.cfg.mean_speed;
        let i = nodes.partition_point(|p| p.t_s <= t_s);
        if i == 0 {
            return nodes[0].speed_mps * t_s;
        }
        let a = nodes[i - 1];
        let u = self.ramp_speed_mps(t_s);
        self.node_distance_m[i - 1] + 0.5 * (a.speed_mps + u) * (t_s - a.t_s)
    }

    /// Switch the wind off from `step` (time `t_s`) on; later calls are ignored.
    pub fn switch_off(&mut self, step: u64, t_s: f64) {
        if self.off.is_none() {
            self.off = Some(SwitchOff {
                step,
                t_s,
                speed_mps: self.ramp_speed_mps(t_s),
                distance_m: self.ramp_distance_m(t_s),
            });
        }
    }

    /// The step of the switch-off, if any.
    pub fn switched_off_at(&self) -> Option<u64> {
        self.off.map(|o| o.step)
    }

    /// Effective mean speed and travelled distance (the turbulence's frozen-field coordinate;
    /// 0 unless `distance`: a search of the ramp's nodes that only turbulence needs).
    #[inline]
    fn mean_and_distance(&self, step: u64, t_s: f64, distance: bool) -> (f64, f64, bool) {
        match self.off {
            Some(o) if step >= o.step => {
                let dt = t_s - o.t_s;
                match self.cfg.switch_off.rundown_time_constant_s {
                    None => (0.0, o.distance_m, true),
                    Some(tau) => {
                        let e = (-dt / tau).exp();
                        (
                            o.speed_mps * e,
                            o.distance_m + o.speed_mps * tau * (1.0 - e),
                            true,
                        )
                    }
                }
            }
            _ => {
                let x_m = if distance {
                    self.ramp_distance_m(t_s)
                } else {
                    0.0
                };
                (self.ramp_speed_mps(t_s), x_m, false)
            }
        }
    }

    /// Normalized fluctuation ξ (unit variance) of a stream at travelled distance `x_m`.
    fn xi(&self, stream: usize, x_m: f64) -> f64 {
        self.streams[stream].sum(x_m)
    }

    /// The wind at `step` (time `t_s` = step × dt). No allocation.
    pub fn sample(&self, step: u64, t_s: f64) -> WindSample {
        let mut out = WindSample::default();
        self.sample_into(step, t_s, &mut out);
        out
    }

    /// [`Self::sample`] written into `out` (the step loop's form: no copy of the sample).
    #[inline]
    pub fn sample_into(&self, step: u64, t_s: f64, out: &mut WindSample) {
        let (mean, x_m, switched_off) = self.mean_and_distance(step, t_s, !self.streams.is_empty());
        let intensity = self.cfg.turbulence.map_or(0.0, |t| t.intensity);
        let mut xi = [0.0; N_SECTIONS];
        if !self.streams.is_empty() && mean > 0.0 {
            for (s, v) in xi.iter_mut().enumerate().take(self.streams.len()) {
                *v = self.xi(s, x_m);
            }
        }
        out.mean_mps = mean;
        out.switched_off = switched_off;
        for (sec, (c, stream)) in out.per_section.iter_mut().zip(&self.sections) {
            *sec = SectionSample {
                speed_mps: mean * c.speed_mps * (1.0 + intensity * xi[*stream]),
                ..*c
            };
        }
        let (factor, stream) = self.pitot;
        out.pitot_mps = mean * factor * (1.0 + intensity * xi[stream]);
    }
}

/// Modes of one stream: log-spaced wavenumber bins over [min_kappa_l, max_kappa_l] / L, one
/// mode per bin at a random wavenumber inside it, amplitude √(2 S(κ) Δκ), random phase; then
/// normalized to unit variance (Σ a²/2 = 1).
fn build_modes(t: &TurbulenceConfig, stream: u64) -> Modes {
    let mut rng = ChaCha8Rng::seed_from_u64(t.seed);
    rng.set_stream(stream);
    let l = t.length_scale_m;
    let (lo, hi) = (t.min_kappa_l.ln(), t.max_kappa_l.ln());
    let n = t.n_modes;
    // wavenumber spectrum of unit variance, κ in cycles/m: S(κ) = 4L / (1 + 70.8 (κL)²)^(5/6)
    let s_kappa = |k: f64| 4.0 * l / (1.0 + VON_KARMAN_C * (k * l).powi(2)).powf(5.0 / 6.0);
    // (wavenumber, amplitude, phase in cycles) of each mode
    let modes: Vec<(f64, f64, f64)> = (0..n)
        .map(|i| {
            let b0 = (lo + (hi - lo) * i as f64 / n as f64).exp() / l;
            let b1 = (lo + (hi - lo) * (i + 1) as f64 / n as f64).exp() / l;
            let k = b0 + (b1 - b0) * rng.random::<f64>();
            let a = (2.0 * s_kappa(k) * (b1 - b0)).sqrt();
            (k, a, rng.random::<f64>())
        })
        .collect();
    let var: f64 = modes.iter().map(|m| 0.5 * m.1 * m.1).sum();
    let scale = 1.0 / var.sqrt();
    Modes::new(modes.into_iter().map(|(k, a, p)| (k, a * scale, p)))
}
