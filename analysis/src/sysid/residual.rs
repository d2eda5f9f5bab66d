//! Residual diagnostics: is what a model leaves over white (Ljung–Box), independent of the
//! input (cross-correlation with its 95 % bound), steady in time (sliding RMS), and how many
//! independent samples it really holds (effective sample size, for BIC).

use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::error::{AnalysisError, Result, finite, same_len};

fn centred(what: &str, x: &[f64], min_len: usize) -> Result<Vec<f64>> {
    finite(what, x)?;
    if x.len() < min_len {
        return Err(AnalysisError::Empty(format!(
            "{what} of fewer than {min_len} samples"
        )));
    }
    let m = x.iter().sum::<f64>() / x.len() as f64;
    Ok(x.iter().map(|v| v - m).collect())
}

/// Sample autocorrelation ρ_k = Σ_t x̃_t x̃_{t+k} / Σ_t x̃_t², k = 0..=max_lag (x̃ = x minus
/// its mean; the biased estimator, as Box–Jenkins). ρ_0 = 1; a constant series gives zeros
/// after ρ_0. Errors: fewer than `max_lag` + 2 samples, non-finite samples.
pub fn autocorrelation(x: &[f64], max_lag: usize) -> Result<Vec<f64>> {
    let c = centred("residual", x, max_lag + 2)?;
    let c0: f64 = c.iter().map(|v| v * v).sum();
    Ok((0..=max_lag)
        .map(|k| {
            if k == 0 {
                1.0
            } else if c0 == 0.0 {
                0.0
            } else {
                c.iter().zip(&c[k..]).map(|(a, b)| a * b).sum::<f64>() / c0
            }
        })
        .collect())
}

/// Result of a Ljung–Box portmanteau test.
#[derive(Debug, Clone, PartialEq)]
pub struct LjungBox {
    /// Q = n (n + 2) Σ_{k=1}^{h} ρ_k² / (n − k).
    pub q: f64,
    /// Lags h tested.
    pub lags: usize,
    /// Degrees of freedom of the χ² reference: h minus the fitted parameters.
    pub dof: usize,
    /// P(χ²_dof ≥ Q): small values reject whiteness.
    pub p_value: f64,
}

impl LjungBox {
    /// Whether whiteness is kept at significance `alpha` (e.g. 0.01): p ≥ alpha.
    pub fn is_white(&self, alpha: f64) -> bool {
        self.p_value >= alpha
    }
}

/// Ljung–Box test that the residual `x` is white up to lag `lags`, with `fitted_params`
/// subtracted from the degrees of freedom (for residuals of an ARMA-type fit; 0 otherwise).
/// A common choice is lags = min(20, n/5) ([`default_lags`]). Errors: lags ≤ fitted_params,
/// too few samples.
pub fn ljung_box(x: &[f64], lags: usize, fitted_params: usize) -> Result<LjungBox> {
    if lags == 0 || lags <= fitted_params {
        return Err(AnalysisError::InvalidParameter {
            name: "lags",
            value: lags as f64,
            why: "must exceed the fitted parameters and be at least 1",
        });
    }
    let rho = autocorrelation(x, lags)?;
    let n = x.len() as f64;
    let q = n
        * (n + 2.0)
        * (1..=lags)
            .map(|k| rho[k] * rho[k] / (n - k as f64))
            .sum::<f64>();
    let dof = lags - fitted_params;
    let chi = ChiSquared::new(dof as f64)
        .map_err(|e| AnalysisError::Numerical(format!("χ² with {dof} dof: {e}")))?;
    Ok(LjungBox {
        q,
        lags,
        dof,
        p_value: chi.sf(q),
    })
}

/// The usual number of Ljung–Box lags for n samples: min(20, n / 5), at least 1.
pub fn default_lags(n: usize) -> usize {
    (n / 5).clamp(1, 20)
}

/// Cross-correlation of a residual with an input, and its 95 % whiteness bound.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossCorrelation {
    /// Lags τ in samples, −max_lag..=max_lag. Positive τ: the input leads the residual.
    pub lags: Vec<i64>,
    /// r(τ) = Σ_t ε̃(t) ũ(t − τ) / √(Σ ε̃² Σ ũ²) (means removed), unit-free, |r| ≤ 1.
    pub values: Vec<f64>,
    /// 1.96 / √n: the 95 % band of r(τ) for a white residual independent of the input.
    pub bound: f64,
    /// The lags whose |r(τ)| exceeds `bound`.
    pub exceeding: Vec<i64>,
}

/// Cross-correlation of `residual` with `input` for lags −max_lag..=max_lag (samples), with
/// the ±1.96/√n bound and the lags that exceed it. Correlation at τ > 0 means part of the
/// response to past input is left in the residual (missing dynamics); at τ < 0 it points to
/// feedback from the output to the input. Errors: different lengths, too few samples.
pub fn cross_correlation(
    residual: &[f64],
    input: &[f64],
    max_lag: usize,
) -> Result<CrossCorrelation> {
    same_len(
        "input (must match the residual)",
        residual.len(),
        input.len(),
    )?;
    let e = centred("residual", residual, max_lag + 2)?;
    let u = centred("input", input, max_lag + 2)?;
    let n = e.len();
    let norm = (e.iter().map(|v| v * v).sum::<f64>() * u.iter().map(|v| v * v).sum::<f64>()).sqrt();
    let lags: Vec<i64> = (-(max_lag as i64)..=max_lag as i64).collect();
    let values: Vec<f64> = lags
        .iter()
        .map(|&tau| {
            if norm == 0.0 {
                return 0.0;
            }
            let s: f64 = if tau >= 0 {
                let t = tau as usize;
                e[t..].iter().zip(&u[..n - t]).map(|(a, b)| a * b).sum()
            } else {
                let t = (-tau) as usize;
                e[..n - t].iter().zip(&u[t..]).map(|(a, b)| a * b).sum()
            };
            s / norm
        })
        .collect();
    let bound = 1.96 / (n as f64).sqrt();
    let exceeding = lags
        .iter()
        .zip(&values)
        .filter(|(_, v)| v.abs() > bound)
        .map(|(l, _)| *l)
        .collect();
    Ok(CrossCorrelation {
        lags,
        values,
        bound,
        exceeding,
    })
}

/// RMS of `x` over sliding windows of `window` samples: element i is the RMS of
/// x[i..i + window] (so n − window + 1 values; the window of element i is centred at
/// sample i + (window − 1)/2). Unit of x. Errors: window 0 or longer than the series.
pub fn sliding_rms(x: &[f64], window: usize) -> Result<Vec<f64>> {
    finite("series", x)?;
    if window == 0 || window > x.len() {
        return Err(AnalysisError::InvalidParameter {
            name: "window",
            value: window as f64,
            why: "must be between 1 and the series length",
        });
    }
    let mut out = Vec::with_capacity(x.len() - window + 1);
    // Running sum re-accumulated every window to bound rounding drift.
    let mut acc: f64 = x[..window].iter().map(|v| v * v).sum();
    out.push((acc.max(0.0) / window as f64).sqrt());
    for i in 1..=x.len() - window {
        if i % window == 0 {
            acc = x[i..i + window].iter().map(|v| v * v).sum();
        } else {
            acc += x[i + window - 1].powi(2) - x[i - 1].powi(2);
        }
        out.push((acc.max(0.0) / window as f64).sqrt());
    }
    Ok(out)
}

/// Effective number of independent samples of an autocorrelated residual, from its lag-1
/// autocorrelation ρ₁: n_eff = n (1 − ρ₁) / (1 + ρ₁) (exact for the mean of an AR(1)
/// series), clamped to [1, n]. Use it as n in [`super::fit::bic`]. Errors: fewer than 3
/// samples.
pub fn effective_sample_size(x: &[f64]) -> Result<f64> {
    let rho1 = autocorrelation(x, 1)?[1];
    let n = x.len() as f64;
    Ok((n * (1.0 - rho1) / (1.0 + rho1)).clamp(1.0, n))
}

/// Effective sample size from the Bartlett sum n_eff = n / (1 + 2 Σ_{k≥1} ρ_k), the sum
/// taken over lags 1..=max_lag and stopped at the first lag where ρ_k falls to or below
/// zero (the initial positive sequence); clamped to [1, n]. Better than
/// [`effective_sample_size`] for residuals that are not AR(1)-like. Errors: too few samples.
pub fn effective_sample_size_bartlett(x: &[f64], max_lag: usize) -> Result<f64> {
    let rho = autocorrelation(x, max_lag)?;
    let s: f64 = rho[1..].iter().take_while(|r| **r > 0.0).sum();
    let n = x.len() as f64;
    Ok((n / (1.0 + 2.0 * s)).clamp(1.0, n))
}
