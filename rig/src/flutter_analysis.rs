//! `flutterlab flutter`: frequency-domain stability of a scenario's deck.
//!
//! Every method takes its numbers from the same scenario objects the time-domain run uses:
//! the 2-DOF per-unit-span structure is the 3-DOF deck's (`DeckStructure::to_modal`), the flap
//! inertia is the sections' total coupling divided by the reference span, the derivatives are
//! the scenario's derivative set with its dropped derivatives, and the eigenvalue method
//! linearizes the very deck model the engine integrates.

use crate::error::{Context, Result, RigError, bail};
use aero_rfa::tabulated::DerivativeName;
use controllers::config::ControllerConfig;
use flutter::eigen::{ActuatorLag, EigenAnalysis, EigenConfig, FlapLaw, Sweep, VgResult};
use flutter::selberg::{SelbergForm, selberg};
use flutter::{ControlLaw, Phase, StructureModel, TheodorsenConfig, TheodorsenMethod};
use plant::FlapInertia;
use plant::model::AeroelasticDeck;
use rayon::prelude::*;
use scenarios::schema::Scenario;
use serde::Serialize;
use smartbridge::{DelayedLaw, LawInput};

use crate::build;

/// The solver of `flutterlab flutter`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlutterMethod {
    /// Theodorsen's method with flutter derivatives and the flap laws (Eq 9.13–9.21).
    Theodorsen,
    /// Eigenvalues of the linearized time-domain deck against wind speed (V–g).
    Eigen,
    /// Selberg's empirical formula (Eq 9.22).
    Selberg,
}

/// What `flutterlab flutter` prints.
#[derive(Debug, Clone, Serialize)]
pub struct FlutterReport {
    /// The scenario's name.
    pub scenario: String,
    /// The solver used.
    pub method: FlutterMethod,
    /// Lowest speed of an oscillatory instability, m/s (null: none found).
    pub flutter_speed_mps: Option<f64>,
    /// Its circular frequency, rad/s.
    pub flutter_frequency_rad_s: Option<f64>,
    /// K_f = B ω_f / U_f.
    pub reduced_frequency: Option<f64>,
    /// Lowest speed of a static divergence (a real root through zero), m/s (eigen method; for
    /// Theodorsen's method taken from the eigen analysis of the same deck as a check).
    pub divergence_speed_mps: Option<f64>,
    /// The lowest instability of either kind: `flutter`, `divergence` or null.
    pub first_instability: Option<String>,
    /// Its speed, m/s.
    pub critical_speed_mps: Option<f64>,
    /// Phase lag of the leading flaps' law at the flutter frequency (delay laws), degrees.
    pub phase_leading_deg: Option<f64>,
    /// Phase lag of the trailing flaps' law at the flutter frequency (delay laws), degrees.
    pub phase_trailing_deg: Option<f64>,
    /// Derivatives set to zero.
    pub dropped: Vec<DerivativeName>,
    /// Eigen method: frequency and damping of each mode against wind speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vg: Option<VgResult>,
    /// Eigen method with `--at U`: the structural modes at that wind speed ([`modes_at`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modes_at: Option<ModesAtSpeed>,
    /// Plain remarks the user must know (e.g. divergence before flutter).
    pub notes: Vec<String>,
}

impl FlutterReport {
    /// Human-readable text.
    pub fn to_text(&self) -> String {
        let f = |v: Option<f64>, unit: &str| {
            v.map_or("none found".to_string(), |v| format!("{v:.3} {unit}"))
        };
        let mut s = format!("{} ({:?})\n", self.scenario, self.method);
        s += &format!(
            "  flutter speed       {}\n",
            f(self.flutter_speed_mps, "m/s")
        );
        s += &format!(
            "  flutter frequency   {}\n",
            f(self.flutter_frequency_rad_s, "rad/s")
        );
        if self.method != FlutterMethod::Selberg {
            s += &format!(
                "  divergence speed    {}\n",
                f(self.divergence_speed_mps, "m/s")
            );
        }
        if let Some(k) = &self.first_instability {
            s += &format!(
                "  first instability   {k} at {}\n",
                f(self.critical_speed_mps, "m/s")
            );
        }
        // A phase "at the flutter frequency" exists only when there is one.
        if self.flutter_frequency_rad_s.is_some() {
            if let Some(p) = self.phase_leading_deg {
                s += &format!("  leading phase       {p:.1} deg at the flutter frequency\n");
            }
            if let Some(p) = self.phase_trailing_deg {
                s += &format!("  trailing phase      {p:.1} deg at the flutter frequency\n");
            }
        }
        if let Some(m) = &self.modes_at {
            s += &format!(
                "  modes at {:.3} m/s (eigen, ideal actuators)\n",
                m.speed_mps
            );
            for mode in &m.modes {
                s += &format!(
                    "    {:<8} {:9.3} rad/s  damping ratio {:+.5}\n",
                    mode.mode, mode.frequency_rad_s, mode.damping_ratio
                );
            }
        }
        for n in &self.notes {
            s += &format!("  note: {n}\n");
        }
        s
    }
}

/// Parse `--drop` names (`H4`, `A4`, …).
pub fn parse_drop(names: &[String]) -> Result<Vec<DerivativeName>> {
    names
        .iter()
        .map(|n| {
            let t = n.trim();
            DerivativeName::ALL
                .into_iter()
                .find(|d| format!("{d:?}").eq_ignore_ascii_case(t))
                .ok_or_else(|| {
                    RigError::Invalid(format!(
                        "--drop: `{t}` is not a flutter derivative (H1..H8, A1..A8)"
                    ))
                })
        })
        .collect()
}

/// The control law of the scenario, if any, as (input, leading, trailing, section factors).
struct Law {
    input: LawInput,
    leading: Option<(f64, f64)>,
    trailing: Option<(f64, f64)>,
    sections: [f64; 4],
}

fn law_of(c: &ControllerConfig) -> Result<Option<Law>> {
    match c {
        ControllerConfig::Fixed(f) => {
            if f.angles_deg.iter().any(|a| *a != 0.0) {
                bail!(
                    "controller: fixed non-zero flap angles have no flutter analysis (they only add a static load)"
                );
            }
            Ok(None)
        }
        ControllerConfig::Triggered(t) => law_of(&t.inner),
        ControllerConfig::Plugin(p) => bail!(
            "controller: the plugin {} has no frequency-domain model; use `flutterlab run`",
            p.library.display()
        ),
        ControllerConfig::AmplitudePhase(a) => {
            // The law's heave sense enters here, once, as the sign of the gain on
            // flutterlab's h (docs/conventions.md, "The seed's heave input"); pitch input
            // always has sign +1 (`ControllerConfig::check`).
            let sign = a.heave_positive.sign();
            let edge = |e: &Option<controllers::config::EdgeLaw>| {
                e.map(|e| (sign * e.gain.value(), e.timing.delay_s()))
            };
            let resolved = a.sections.resolve().context("controller.sections")?;
            // The seed's notation (`A6600`) *replaces* the edges' gain by the section's number
            // (`controllers::Sections::Seed`); the solvers multiply the edge gain by the
            // factor, so the factor is that number over the edge gain (both edges share it).
            let base = [a.leading, a.trailing]
                .iter()
                .flatten()
                .map(|e| e.gain.value())
                .collect::<Vec<_>>();
            let replaced = resolved.iter().any(|s| matches!(s, Some(Some(_))));
            if replaced && (base.is_empty() || base.iter().any(|g| *g != base[0] || *g == 0.0)) {
                bail!(
                    "controller.sections: the seed's notation replaces the gains; the frequency-domain methods need equal, non-zero leading and trailing gains with it, found {base:?}"
                );
            }
            let sections = resolved.map(|s| match s {
                None => 0.0,
                Some(None) => 1.0,
                Some(Some(g)) => g / base[0],
            });
            Ok(Some(Law {
                input: a.input,
                leading: edge(&a.leading),
                trailing: edge(&a.trailing),
                sections,
            }))
        }
    }
}

/// Analyze a scenario's deck.
pub fn analyze(s: &Scenario, method: FlutterMethod, drop: &[String]) -> Result<FlutterReport> {
    analyze_with(s, method, drop, true)
}

/// [`analyze`]; with `divergence_check` false Theodorsen's method skips the eigen analysis
/// that looks for a static divergence below the flutter speed (most of its cost with delay
/// laws; `divergence_speed_mps` is then `None`). Sweeps over many points use it.
pub fn analyze_with(
    s: &Scenario,
    method: FlutterMethod,
    drop: &[String],
    divergence_check: bool,
) -> Result<FlutterReport> {
    let mut s = s.clone();
    for d in parse_drop(drop)? {
        if !s.aero.drop.contains(&d) {
            s.aero.drop.push(d);
        }
    }
    let (deck, _) = build::deck(&s)?;
    let law = law_of(&s.controller)?;
    let mut notes = Vec::new();
    let mut report = FlutterReport {
        scenario: s.name.clone(),
        method,
        flutter_speed_mps: None,
        flutter_frequency_rad_s: None,
        reduced_frequency: None,
        divergence_speed_mps: None,
        first_instability: None,
        critical_speed_mps: None,
        phase_leading_deg: None,
        phase_trailing_deg: None,
        dropped: s.aero.drop.clone(),
        vg: None,
        modes_at: None,
        notes: Vec::new(),
    };
    let width = s.deck.aero.width_m;
    match method {
        FlutterMethod::Selberg => {
            let (modal, _) = deck.structure().to_modal();
            let rho = s.deck.aero.air_density_kg_m3;
            let r = selberg(&modal, width, rho, SelbergForm::Seed).map_err(RigError::part)?;
            report.flutter_speed_mps = r.flutter_speed_mps;
            report.critical_speed_mps = r.flutter_speed_mps;
            report.first_instability = r.flutter_speed_mps.map(|_| "flutter".into());
            notes.push("Selberg's formula (Eq 9.22) ignores damping, eccentricity, flaps and the derivative set".into());
        }
        FlutterMethod::Theodorsen => {
            theodorsen(&s, &deck, &law, divergence_check, &mut report, &mut notes)?
        }
        FlutterMethod::Eigen => eigen_flutter(&deck, &law, width, &mut report, &mut notes)?,
    }
    report.notes = notes;
    Ok(report)
}

/// Theodorsen's method on the deck (with the law's 2-D form), then, with
/// `divergence_check`, the eigen analysis for a static divergence below its flutter speed.
fn theodorsen(
    s: &Scenario,
    deck: &AeroelasticDeck,
    law: &Option<Law>,
    divergence_check: bool,
    report: &mut FlutterReport,
    notes: &mut Vec<String>,
) -> Result<()> {
    let width = s.deck.aero.width_m;
    let rho = s.deck.aero.air_density_kg_m3;
    let structure = deck.structure();
    let (modal, ecc) = structure.to_modal();
    let set = s.aero.derivative_set().context("aero")?;
    // Flap inertia per unit span from the sections' totals.
    let model = StructureModel {
        modal,
        eccentricity: ecc,
        flap_inertia: flap_inertia_per_span(deck, structure.reference_span_m),
    };
    let cfg = TheodorsenConfig {
        air_density_kg_m3: rho,
        width_m: width,
        ..TheodorsenConfig::default()
    };
    let control = two_d_law(deck, law, notes);
    // The dropped derivatives are already zero in `set` (one source for both paths).
    let tm = TheodorsenMethod {
        structure: model,
        derivatives: &set,
        control: Some(control),
        config: cfg,
    };
    let r = tm
        .solve()
        .map_err(|e| RigError::Invalid(format!("Theodorsen's method: {e}")))?;
    report.flutter_speed_mps = r.flutter_speed_mps;
    report.flutter_frequency_rad_s = r.flutter_frequency_rad_s;
    report.reduced_frequency = r.reduced_frequency;
    // Phases at the flutter frequency: none without a flutter frequency.
    if r.flutter_frequency_rad_s.is_some() {
        report.phase_leading_deg = r.phase_leading_deg;
        report.phase_trailing_deg = r.phase_trailing_deg;
    }
    // Theodorsen's method only sees flutter: check divergence on the same deck.
    let div = if divergence_check {
        eigen(deck, law, report.flutter_speed_mps)?.1
    } else {
        None
    };
    if let Some(d) = div {
        report.divergence_speed_mps = Some(d);
        if report.flutter_speed_mps.is_none_or(|uf| d < uf) {
            notes.push(format!(
                "the deck diverges statically at {d:.3} m/s, below the flutter speed: Theodorsen's method cannot see divergence (eigen analysis of the same deck)"
            ));
        }
    }
    set_first(report);
    Ok(())
}

/// The eigen (V–g) analysis: the flutter speed when the first instability is a flutter, the
/// divergence speed, the V–g table; `width` the deck's, m.
fn eigen_flutter(
    deck: &AeroelasticDeck,
    law: &Option<Law>,
    width: f64,
    report: &mut FlutterReport,
    notes: &mut Vec<String>,
) -> Result<()> {
    let (vg, div) = eigen(deck, law, None)?;
    report.divergence_speed_mps = div;
    if let Some(c) = vg
        .critical
        .as_ref()
        .filter(|c| c.kind == flutter::eigen::InstabilityKind::Flutter)
    {
        report.flutter_speed_mps = Some(c.speed_mps);
        report.flutter_frequency_rad_s = Some(c.frequency_rad_s);
        report.reduced_frequency = Some(width * c.frequency_rad_s / c.speed_mps);
    }
    if report.flutter_speed_mps.is_none() && div.is_some() {
        notes.push("the lowest instability is a static divergence; a flutter above it is not searched by the V-g sweep".into());
    }
    report.vg = Some(vg);
    set_first(report);
    Ok(())
}

/// The flap inertia per unit span (`span`, m) of the deck's sections; `None` without flap
/// inertia.
fn flap_inertia_per_span(deck: &AeroelasticDeck, span: f64) -> Option<FlapInertia> {
    let (mut st, mut sl, mut it, mut il) = (0.0, 0.0, 0.0, 0.0);
    for sec in deck.sections() {
        let c = sec.flap_coupling();
        st += c.s_t_kg_m;
        sl += c.s_l_kg_m;
        it += c.i_t_kg_m2;
        il += c.i_l_kg_m2;
    }
    (st != 0.0 || sl != 0.0 || it != 0.0 || il != 0.0).then(|| FlapInertia {
        s_l_kg_m_per_m: sl / span,
        s_t_kg_m_per_m: st / span,
        i_l_kg_m2_per_m: il / span,
        i_t_kg_m2_per_m: it / span,
    })
}

/// The flap law `law` as Theodorsen's 2-D method takes it: the span-weighted mean gain
/// factor of the sections; `notes` say what the 2-D method does not represent.
fn two_d_law(deck: &AeroelasticDeck, law: &Option<Law>, notes: &mut Vec<String>) -> ControlLaw {
    match law {
        None => ControlLaw::default(),
        Some(l) => {
            let span_total: f64 = deck.sections().iter().map(|x| x.span_m).sum();
            let mean_factor = deck
                .sections()
                .iter()
                .zip(l.sections)
                .map(|(x, f)| x.span_m * f)
                .sum::<f64>()
                / span_total;
            if l.sections.iter().any(|f| (f - l.sections[0]).abs() > 1e-12) {
                notes.push(format!(
                    "the flap law differs between sections; Theodorsen's 2-D method uses the span-weighted mean gain factor {mean_factor:.3}"
                ));
            }
            if l.input == LawInput::LocalHeave {
                notes.push(
                    "local-heave input is treated as heave in the 2-D method (no roll)".into(),
                );
            }
            let input = l.input;
            let mk = |e: Option<(f64, f64)>| {
                e.map(|(g, tau)| flutter::FlapLaw {
                    gain: g * mean_factor,
                    phase: Phase::DelayS(tau),
                })
            };
            ControlLaw {
                input,
                leading: mk(l.leading),
                trailing: mk(l.trailing),
            }
        }
    }
}

fn set_first(r: &mut FlutterReport) {
    let (kind, u) = match (r.flutter_speed_mps, r.divergence_speed_mps) {
        (Some(f), Some(d)) if d < f => ("divergence", d),
        (Some(f), _) => ("flutter", f),
        (None, Some(d)) => ("divergence", d),
        (None, None) => return,
    };
    r.first_instability = Some(kind.into());
    r.critical_speed_mps = Some(u);
}

/// Lowest speed at which a real eigenvalue of the deck's state matrix is positive (a static
/// divergence), found on a 0.1 m/s scan up to `u_max` and refined by bisection to 1 mm/s; it
/// is searched independently of flutter so that both speeds can be reported.
fn divergence_speed<M: flutter::eigen::TimeDomainModel + Sync>(
    ea: &EigenAnalysis<'_, M>,
    u_max: f64,
) -> Option<f64> {
    let diverging = |u: f64| {
        ea.eigenvalues(u).iter().any(|l| {
            l.im.abs() < flutter::eigen::REAL_ROOT_TOL_RAD_S
                && l.re > flutter::eigen::UNSTABLE_TOL_S
        })
    };
    let n = (u_max / DIVERGENCE_SCAN_STEP_MPS).ceil() as usize;
    let speed = |i: usize| i as f64 * DIVERGENCE_SCAN_STEP_MPS;
    // The scan in blocks of a few speeds solved in parallel; the first diverging speed in
    // order ends it, so the result does not depend on the thread count.
    let block = 2 * rayon::current_num_threads();
    let mut start = 1;
    while start <= n {
        let end = (start + block - 1).min(n);
        let hits: Vec<bool> = (start..=end)
            .into_par_iter()
            .map(|i| diverging(speed(i)))
            .collect();
        if let Some(k) = hits.iter().position(|&d| d) {
            let i = start + k;
            let (mut a, mut b) = (speed(i - 1), speed(i));
            while b - a > 1e-3 {
                let m = 0.5 * (a + b);
                if diverging(m) { b = m } else { a = m }
            }
            return Some(b);
        }
        start = end + 1;
    }
    None
}

/// Scan step of the divergence search, m/s.
const DIVERGENCE_SCAN_STEP_MPS: f64 = 0.1;

/// Highest wind speed swept by the eigen analysis, m/s.
const EIGEN_MAX_SPEED_MPS: f64 = 40.0;

/// The eigen (V–g) table of the scenario's deck with its flap law on `sweep`: the analysis
/// of `--method eigen` (ideal actuators, Padé delays) on speeds of the caller's choice;
/// `drop` as [`analyze`]'s.
pub fn vg(s: &Scenario, sweep: &Sweep, drop: &[String]) -> Result<VgResult> {
    let mut s = s.clone();
    for d in parse_drop(drop)? {
        if !s.aero.drop.contains(&d) {
            s.aero.drop.push(d);
        }
    }
    let (deck, _) = build::deck(&s)?;
    let law = law_of(&s.controller)?;
    eigen_analysis(&deck, &law)?
        .vg(sweep)
        .map_err(|e| RigError::Invalid(format!("eigen analysis: {e}")))
}

/// The structural modes at one wind speed (`flutterlab flutter --method eigen --at U`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModesAtSpeed {
    /// The wind speed, m/s.
    pub speed_mps: f64,
    /// The structural modes at that speed.
    pub modes: Vec<ModeAt>,
}

/// One structural mode of the deck at one wind speed ([`modes_at`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeAt {
    /// "heave", "pitch", "roll" (the dominant DOF of the still-air mode).
    pub mode: String,
    /// |λ|, rad/s.
    pub frequency_rad_s: f64,
    /// −Re λ / |λ| (negative: growing).
    pub damping_ratio: f64,
}

/// The deck's structural modes at `speed_mps` with the scenario's law, by the eigen method
/// of `flutterlab flutter --method eigen` (ideal actuators, Padé delays; the modes tracked
/// from still air in steps of at most 0.1 m/s). `flutterlab flutter --method eigen --at U`
/// prints them.
pub fn modes_at(s: &Scenario, speed_mps: f64, drop: &[String]) -> Result<Vec<ModeAt>> {
    if !(speed_mps.is_finite() && speed_mps > 0.0) {
        bail!("--at: the wind speed must be > 0 m/s, found {speed_mps}");
    }
    let mut s = s.clone();
    for d in parse_drop(drop)? {
        if !s.aero.drop.contains(&d) {
            s.aero.drop.push(d);
        }
    }
    let s = &s;
    let (deck, _) = build::deck(s)?;
    let law = law_of(&s.controller)?;
    let ea = EigenAnalysis::new(&deck, eigen_config(&law))
        .map_err(|e| RigError::Invalid(format!("eigen analysis: {e}")))?;
    let vg = ea
        .vg(&Sweep::new(0.0, speed_mps, 2))
        .map_err(|e| RigError::Invalid(format!("eigen analysis: {e}")))?;
    let last = vg.rows.last().context("the V-g sweep has rows")?;
    Ok(vg
        .modes
        .iter()
        .zip(&last.modes)
        .map(|(name, m)| ModeAt {
            mode: name.clone(),
            frequency_rad_s: m.omega_rad_s,
            damping_ratio: m.damping_ratio,
        })
        .collect())
}

/// The eigen configuration of a scenario's law (ideal actuators, Padé delays).
fn eigen_config(law: &Option<Law>) -> EigenConfig {
    let flap_law = law.as_ref().map(|l| {
        let input = l.input;
        let mk = |e: Option<(f64, f64)>| {
            e.map(|(gain, delay_s)| DelayedLaw {
                input,
                gain,
                delay_s,
            })
        };
        FlapLaw {
            leading: mk(l.leading),
            trailing: mk(l.trailing),
            section_factors: Some(l.sections.to_vec()),
        }
    });
    EigenConfig {
        law: flap_law,
        actuator: ActuatorLag::ideal(),
        ..EigenConfig::default()
    }
}

/// The eigen analysis of the deck with the scenario's law (ideal actuators, Padé delay).
fn eigen_analysis<'a>(
    deck: &'a plant::AeroelasticDeck,
    law: &Option<Law>,
) -> Result<EigenAnalysis<'a, plant::AeroelasticDeck>> {
    EigenAnalysis::new(deck, eigen_config(law))
        .map_err(|e| RigError::Invalid(format!("eigen analysis: {e}")))
}

/// The eigen analysis of the deck with the scenario's law: the V–g table up to 40 m/s (or
/// 1.5 × `near`) and the divergence speed.
fn eigen(
    deck: &plant::AeroelasticDeck,
    law: &Option<Law>,
    near: Option<f64>,
) -> Result<(VgResult, Option<f64>)> {
    let ea = eigen_analysis(deck, law)?;
    let top = near.map_or(EIGEN_MAX_SPEED_MPS, |u| (1.5 * u).max(EIGEN_MAX_SPEED_MPS));
    let vg = ea
        .vg(&Sweep::new(0.0, top, 41))
        .map_err(|e| RigError::Invalid(format!("eigen analysis: {e}")))?;
    Ok((vg, divergence_speed(&ea, top)))
}
