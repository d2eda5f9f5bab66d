//! analysis: post-processing of recorded flutterlab runs. It takes plain sample arrays and
//! never depends on the engine.
//!
//! - [`metrics`]: the seed's flap cost C_f, deck costs C_h, C_α, C_β, benefit B_X and the
//!   performance indices P1, P2 (Eq 13.3–13.5) over a window (6 s, n = 1200 at 200 Hz).
//! - [`classify_run`] / [`analyze_dof`]: peak amplitudes, envelope growth rate, dominant
//!   frequency, damping ratio and a verdict (decaying, neutral, fluttering, diverging, or
//!   undetermined with the reason when the record cannot tell).
//! - [`filter`]: the seed's velocity estimation (differentiation and a 3rd-order Butterworth
//!   low-pass, W_n = 0.0742) and bias removal, for positions measured like the rig's.
//! - [`sysid`]: fit %, noise floor, Welch PSD, ERA and envelope modal identification,
//!   residual diagnostics (Ljung–Box, cross-correlation, n_eff), equation-error least
//!   squares, bounded Levenberg–Marquardt, BIC.

#![warn(missing_docs)]

mod classify;
mod error;
pub mod filter;
mod metrics;
pub mod sysid;

pub use classify::{
    ClassifyOptions, DEFAULT_MIN_CYCLES, DofAnalysis, DofOptions, RunClassification, Verdict,
    analyze_dof, classify_run, half_wave_extrema,
};
pub use error::{AnalysisError, Result};
pub use metrics::{
    MetricParams, Metrics, MotionSeries, SEED_SAMPLE_RATE_HZ, SEED_WINDOW_SAMPLES, Window,
    mean_kinetic_energy, metrics,
};
