//! Goodness of fit: RMS, the normalized fit percentage (as MATLAB's `compare`), the best fit
//! a perfect model can reach through white measurement noise, and the Bayesian information
//! criterion for model selection.
//!
//! All series are in the caller's units (m, rad, mm…); the percentages are unit-free.

use crate::error::{AnalysisError, Result, finite, same_len};

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn deviation_norm(y: &[f64]) -> f64 {
    let m = mean(y);
    y.iter().map(|v| (v - m).powi(2)).sum::<f64>().sqrt()
}

fn nonempty(what: &str, x: &[f64]) -> Result<()> {
    if x.is_empty() {
        Err(AnalysisError::Empty(what.to_string()))
    } else {
        finite(what, x)
    }
}

/// Median (the mean of the two middle values for an even count), in the unit of the values;
/// `None` for an empty set. Sorts `v` in place (NaN last, by `f64::total_cmp`).
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Root mean square √(Σ x² / n), in the unit of `x`. 0 for an empty series.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Normalized fit 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖) in %, of a model output `yhat` to the
/// measured `y` (same length, same unit). 100 % is a perfect fit, 0 % is no better than the
/// mean of `y`; it is negative for a model worse than the mean.
///
/// Errors: different lengths, an empty or non-finite series, or a constant `y`.
pub fn fit_percent(y: &[f64], yhat: &[f64]) -> Result<f64> {
    nonempty("measured series y", y)?;
    same_len("model series yhat (must match y)", y.len(), yhat.len())?;
    finite("model series yhat", yhat)?;
    let dev = deviation_norm(y);
    if dev == 0.0 {
        return Err(AnalysisError::Numerical(
            "fit percentage of a constant measured series is undefined".into(),
        ));
    }
    let err = y
        .iter()
        .zip(yhat)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    Ok(100.0 * (1.0 - err / dev))
}

/// The highest [`fit_percent`] a perfect model can reach on `y` when `y` carries white
/// measurement noise of RMS `noise_rms` (unit of `y`): 100 (1 − σ √n / ‖y − ȳ‖), since the
/// residual of the true system is then the noise itself, of norm ≈ σ √n.
///
/// A model whose fit reaches this ceiling explains everything but the noise. Errors as
/// [`fit_percent`], or a negative `noise_rms`.
pub fn noise_ceiling_percent(y: &[f64], noise_rms: f64) -> Result<f64> {
    nonempty("measured series y", y)?;
    if !(noise_rms >= 0.0 && noise_rms.is_finite()) {
        return Err(AnalysisError::InvalidParameter {
            name: "noise_rms",
            value: noise_rms,
            why: "must be non-negative and finite",
        });
    }
    let dev = deviation_norm(y);
    if dev == 0.0 {
        return Err(AnalysisError::Numerical(
            "fit ceiling of a constant measured series is undefined".into(),
        ));
    }
    Ok(100.0 * (1.0 - noise_rms * (y.len() as f64).sqrt() / dev))
}

/// Bayesian information criterion of a least-squares fit with Gaussian residuals:
/// BIC = n ln(RSS / n) + k ln n, with `rss` the residual sum of squares (unit of the
/// residual squared), `n_eff` the (effective) number of independent samples (see
/// [`super::residual::effective_sample_size`] for autocorrelated residuals) and `k` the number
/// of fitted parameters. Lower is better; only differences between models fitted to the same
/// data mean anything.
///
/// Errors: `rss` or `n_eff` not positive.
pub fn bic(rss: f64, n_eff: f64, k: usize) -> Result<f64> {
    crate::error::positive("rss", rss)?;
    crate::error::positive("n_eff", n_eff)?;
    Ok(n_eff * (rss / n_eff).ln() + k as f64 * n_eff.ln())
}

/// ΔBIC = BIC(candidate) − BIC(reference). Negative favours the candidate; by Kass and
/// Raftery's scale |ΔBIC| > 2 is positive evidence, > 6 strong, > 10 very strong.
pub fn delta_bic(candidate: f64, reference: f64) -> f64 {
    candidate - reference
}
