//! Frequency-domain flutter prediction for a bridge deck section with flaps.
//!
//! * [`theodorsen`]: Theodorsen's method (Eq 9.13–9.21, Appendices A–B) for the uncontrolled
//!   and the flap-controlled deck, with switchable eccentricity, flap inertia and derivative
//!   dropping.
//! * [`control`]: amplitude-gain and phase-shift flap laws (Eq 9.17, 10.1, 10.2).
//! * [`selberg`]: Selberg's empirical formula (Eq 9.22).
//! * [`eigen`]: eigenvalue analysis of the time-domain model.
//!
//! Units and signs follow `docs/conventions.md`.

#![warn(missing_docs)]

pub mod control;
pub mod eigen;
pub mod selberg;
pub mod theodorsen;

use serde::Serialize;

pub use control::{ControlLaw, FlapLaw, LawInput, Phase};
pub use theodorsen::{Crossing, StructureModel, TheodorsenConfig, TheodorsenMethod};

/// Which method produced a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Method {
    /// Theodorsen's method (Eq 9.13–9.21).
    Theodorsen,
    /// Selberg's formula (Eq 9.22).
    Selberg,
}

/// A predicted flutter point. `None` fields: no flutter found (in the K range searched).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlutterResult {
    /// The method.
    pub method: Method,
    /// U_f, m/s.
    pub flutter_speed_mps: Option<f64>,
    /// ω_f, rad/s.
    pub flutter_frequency_rad_s: Option<f64>,
    /// K_f = B ω_f / U_f, –.
    pub reduced_frequency: Option<f64>,
    /// Phase lag of the leading flap law at the flutter frequency, degrees (controlled only).
    pub phase_leading_deg: Option<f64>,
    /// Phase lag of the trailing flap law at the flutter frequency, degrees.
    pub phase_trailing_deg: Option<f64>,
    /// Fixed-point iterations used for delay laws (0 for fixed phases).
    pub phase_iterations: usize,
    /// All crossings found, by descending K (the first is the flutter point).
    pub crossings: Vec<Crossing>,
}

/// Errors of the flutter solvers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlutterError {
    /// A configuration value is not usable.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    #[error(
        "delay phase did not converge in {iterations} iterations (last change {last_change_deg} deg)"
    )]
    /// The delay laws' phase did not reach a fixed point.
    PhaseNotConverged {
        /// Iterations made.
        iterations: usize,
        /// The last change of the phase, degrees.
        last_change_deg: f64,
    },
}
