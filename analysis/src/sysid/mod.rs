//! System identification numerics for comparing a model with measured runs, identifying
//! its parameters and diagnosing what is left over. Everything works on plain slices of
//! uniformly sampled series (sample interval `dt_s` in s); units are the caller's unless a
//! function says otherwise.
//!
//! - [`fit`]: RMS, fit % (as MATLAB `compare`), the noise ceiling of the fit %, BIC.
//! - [`spectrum`]: Welch PSD, the white-noise floor, a zero-phase band-pass with the analytic
//!   (Hilbert) signal.
//! - [`equation_error`]: per-DOF residuals of M q̈ + C q̇ + K q = f, least-squares K̄, C̄.
//! - [`lm`]: the bounded Levenberg–Marquardt solver (a prior, a Jacobian callback, Broyden
//!   updates) and the parameter covariance.
//! - [`modal`]: ERA on multi-channel free decays; Hilbert-envelope log decrement with
//!   amplitude-dependent frequency and damping.
//! - [`robust`]: polynomial drift removal, the cluster-robust sandwich covariance, t quantiles.
//! - [`residual`]: autocorrelation, Ljung–Box, cross-correlation with an input and its
//!   ±1.96/√n bound, sliding-window RMS, effective sample size.

pub mod equation_error;
pub mod fit;
pub mod lm;
pub mod modal;
pub mod residual;
pub mod robust;
pub mod spectrum;

pub use equation_error::{SecondOrderFit, equation_error_residuals, fit_second_order};
pub use fit::{bic, delta_bic, fit_percent, median, noise_ceiling_percent, rms};
pub use lm::{
    FdStep, FnProblem, LeastSquares, LmOptions, LmResult, Termination, damped_step, fd_step,
    free_set, levenberg_marquardt, lm, normal_equations,
};
pub use modal::{Decay, DecayPoint, EnvelopeOptions, Era, EraOptions, Mode, envelope_decay, era};
pub use residual::{
    CrossCorrelation, LjungBox, autocorrelation, cross_correlation, default_lags,
    effective_sample_size, effective_sample_size_bartlett, ljung_box, sliding_rms,
};
pub use spectrum::{
    Psd, SpectralPeak, bandpass_analytic, estimate_noise_rms, spectral_peak, welch,
};
