//! The one definition of a channel's residual, its measurement noise and the noise ceiling,
//! shared by `compare`, `diagnose`, `fit` and the reports (issue 22: compare said "at the
//! noise ceiling, residual 0.011× the noise" where diagnose said "unexplained, 1.57×" on
//! the same data, because compare estimated the noise from the measured signal and
//! diagnose from the residual).
//!
//! For measured y and model ŷ of one channel of one run, n samples every dt:
//!
//! - residual r = y − ŷ, its RMS ‖r‖ / √n;
//! - noise RMS σ_n = min(σ_band, RMS(r)), where σ_band is the white level of r's Welch
//!   spectrum above [`NOISE_BAND_MIN_HZ`] scaled to the whole band
//!   (`analysis::sysid::estimate_noise_rms`). Above 25 Hz the residual holds only the
//!   measurement noise: model errors live at the deck's modes (< 10 Hz), and content the data
//!   and the model share there (flap steps, whose edges are broadband in y itself) cancels.
//!   The noise inside a residual cannot exceed the residual: the clamp makes
//!   fit ≤ ceiling by construction (without it a flap channel showed "fit 96.7 % of a
//!   94.7 % ceiling": its noise was estimated from y, whose flap steps put broadband power
//!   above 25 Hz and so inflated σ_n and lowered the ceiling);
//! - ratio = RMS(r) / σ_n ≥ 1 (1 for a model that leaves only the noise);
//! - fit % = 100 (1 − ‖r‖ / ‖y − ȳ‖), ceiling % = 100 (1 − σ_n √n / ‖y − ȳ‖);
//! - the channel carries signal when std(y) > `min_signal_to_noise` · σ_n;
//! - at the noise ceiling when ratio ≤ 1 + [`CEILING_TOLERANCE`] (or without signal).
//!
//! A run or campaign is at the noise ceiling when each of its channels with signal is.
//!
//! The residual's spectral peak ([`residual_peak`]) is found with Welch's average (whose
//! scatter the [`PEAK_OVER_FLOOR`] test is calibrated for), then placed with the periodogram
//! of the whole record (zero-padded, interpolated: `analysis::sysid::spectral_peak`) and
//! stated with its resolution, 2 / T, and the nearest named mode.

use analysis::sysid::{self, fit_percent, noise_ceiling_percent, rms};
use serde::{Deserialize, Serialize};

/// Lower edge of the band the white-noise floor is estimated in, Hz: the deck's modes and
/// the flap motion are below 10 Hz; 25 Hz leaves the filter and alias region of the rig
/// (200 Hz sampling) with 3/4 of the band for the estimate.
pub const NOISE_BAND_MIN_HZ: f64 = 25.0;

/// A channel is at the noise ceiling when its residual RMS is at most (1 + this) × its noise
/// RMS (10 %): compare's `residual_over_noise` and diagnose's `noise_tolerance`.
pub const CEILING_TOLERANCE: f64 = 0.10;

/// Default signal-to-noise a channel needs to count (std(y) over σ_n).
pub const MIN_SIGNAL_TO_NOISE: f64 = 3.0;

/// A residual spectral peak counts when it is this many times the noise floor (a Welch
/// estimate with ≥ 8 averaged segments exceeds 4× its mean by chance with p < 1e-4).
pub const PEAK_OVER_FLOOR: f64 = 4.0;

/// Band searched for residual peaks, Hz.
pub const PEAK_BAND_HZ: (f64, f64) = (0.2, 20.0);

/// Zero padding of the periodogram that places a peak (bins 1 / (8 T) apart).
pub const PEAK_ZERO_PADDING: usize = 8;

/// Errors of the residual analysis: which channel, and why.
#[derive(Debug, thiserror::Error)]
pub enum ResidualError {
    /// The measured and model series differ in length.
    #[error("{channel}: {measured} measured samples but {model} model samples")]
    Length {
        /// The channel.
        channel: String,
        /// Measured samples.
        measured: usize,
        /// Model samples.
        model: usize,
    },
    /// The analysis crate refused the series (too short, non-finite, …).
    #[error("{channel}: {error}")]
    Analysis {
        /// The channel.
        channel: String,
        /// Why.
        error: analysis::AnalysisError,
    },
}

/// The residual of one channel of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChannelResidual {
    /// RMS of y − ŷ, channel units.
    pub residual_rms: f64,
    /// The noise RMS σ_n (module documentation), channel units.
    pub noise_rms: f64,
    /// residual_rms / noise_rms (≥ 1; 1 when both are 0).
    pub ratio: f64,
    /// Standard deviation of y, channel units.
    pub signal_std: f64,
    /// std(y) > min_signal_to_noise · σ_n.
    pub has_signal: bool,
    /// fit %; 100 for a constant y matched exactly, 0 for one missed.
    pub fit_pct: f64,
    /// The noise ceiling of the fit % (≥ fit_pct).
    pub ceiling_pct: f64,
}

impl ChannelResidual {
    /// Whether the channel is at the noise ceiling (no signal counts as at the ceiling).
    pub fn at_ceiling(&self) -> bool {
        !self.has_signal || at_noise_ceiling(self.ratio)
    }
}

/// ratio ≤ 1 + [`CEILING_TOLERANCE`].
pub fn at_noise_ceiling(ratio: f64) -> bool {
    ratio <= 1.0 + CEILING_TOLERANCE
}

/// The noise RMS of a residual: min(white level above [`NOISE_BAND_MIN_HZ`], RMS).
pub fn residual_noise_rms(channel: &str, resid: &[f64], dt_s: f64) -> Result<f64, ResidualError> {
    let band = sysid::estimate_noise_rms(resid, dt_s, NOISE_BAND_MIN_HZ).map_err(|error| {
        ResidualError::Analysis {
            channel: channel.to_string(),
            error,
        }
    })?;
    Ok(band.min(rms(resid)))
}

/// The residual of measured `y` against model `yhat` (same length, every `dt_s`).
pub fn channel_residual(
    channel: &str,
    y: &[f64],
    yhat: &[f64],
    dt_s: f64,
    min_signal_to_noise: f64,
) -> Result<ChannelResidual, ResidualError> {
    if y.len() != yhat.len() {
        return Err(ResidualError::Length {
            channel: channel.to_string(),
            measured: y.len(),
            model: yhat.len(),
        });
    }
    let an = |error| ResidualError::Analysis {
        channel: channel.to_string(),
        error,
    };
    let n = y.len();
    let resid: Vec<f64> = y.iter().zip(yhat).map(|(a, b)| a - b).collect();
    let residual_rms = rms(&resid);
    let noise_rms = residual_noise_rms(channel, &resid, dt_s)?;
    let mean = y.iter().sum::<f64>() / n as f64;
    let signal_std = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    let (fit_pct, ceiling_pct) = if signal_std > 0.0 {
        (
            fit_percent(y, yhat).map_err(an)?,
            noise_ceiling_percent(y, noise_rms).map_err(an)?,
        )
    } else {
        let f = if residual_rms == 0.0 { 100.0 } else { 0.0 };
        (f, 100.0)
    };
    let ratio = if noise_rms > 0.0 {
        residual_rms / noise_rms
    } else if residual_rms > 0.0 {
        f64::INFINITY
    } else {
        1.0
    };
    Ok(ChannelResidual {
        residual_rms,
        noise_rms,
        ratio,
        signal_std,
        has_signal: signal_std > min_signal_to_noise * noise_rms,
        fit_pct,
        ceiling_pct,
    })
}

/// A residual's spectral peak above the noise floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualPeak {
    /// Where, Hz (periodogram of the whole record, interpolated).
    pub f_hz: f64,
    /// The record's frequency resolution, Hz (2 / T).
    pub resolution_hz: f64,
    /// The Welch peak's height over the white-noise floor.
    pub over_floor: f64,
    /// The nearest named mode (name, Hz) within the resolution, if any.
    pub mode: Option<(String, f64)>,
}

impl ResidualPeak {
    /// "at 1.89 Hz (± 0.33 Hz), at the pitch mode (1.91 Hz)".
    pub fn describe(&self) -> String {
        let mut s = format!(
            "at {:.2} Hz (resolution {:.2} Hz)",
            self.f_hz, self.resolution_hz
        );
        if let Some((name, f)) = &self.mode {
            s += &format!(", at the {name} mode ({f:.2} Hz)");
        }
        s
    }
}

/// The nearest of `modes` (name, Hz) to `f_hz` within `tolerance_hz`; modes closer to each
/// other than the tolerance are named together ("heave/pitch").
pub fn nearest_mode(
    f_hz: f64,
    tolerance_hz: f64,
    modes: &[(String, f64)],
) -> Option<(String, f64)> {
    let mut near: Vec<&(String, f64)> = modes
        .iter()
        .filter(|(_, f)| f.is_finite() && (f - f_hz).abs() <= tolerance_hz)
        .collect();
    near.sort_by(|a, b| (a.1 - f_hz).abs().total_cmp(&(b.1 - f_hz).abs()));
    let first = near.first()?;
    if near.len() > 1 {
        // Not resolvable at this record length: name them all, the nearest's frequency.
        let names: Vec<&str> = near.iter().map(|m| m.0.as_str()).collect();
        Some((names.join("/"), first.1))
    } else {
        Some((first.0.clone(), first.1))
    }
}

/// The strongest peak of residual `resid` in [`PEAK_BAND_HZ`] that stands
/// [`PEAK_OVER_FLOOR`] times above the white floor of `noise_rms` in Welch's average, placed
/// by the whole record's periodogram within ± one Welch bin, and named after the nearest of
/// `modes` within the resolution. `None`: no peak above the floor.
pub fn residual_peak(
    channel: &str,
    resid: &[f64],
    dt_s: f64,
    noise_rms: f64,
    modes: &[(String, f64)],
) -> Result<Option<ResidualPeak>, ResidualError> {
    let an = |error| ResidualError::Analysis {
        channel: channel.to_string(),
        error,
    };
    let psd =
        sysid::welch(resid, dt_s, sysid::spectrum::default_nperseg(resid.len())).map_err(an)?;
    let floor = 2.0 * noise_rms * noise_rms * dt_s;
    if floor <= 0.0 {
        return Ok(None);
    }
    let best = psd
        .freq_hz
        .iter()
        .zip(&psd.psd)
        .filter(|(f, _)| (PEAK_BAND_HZ.0..=PEAK_BAND_HZ.1).contains(*f))
        .max_by(|a, b| a.1.total_cmp(b.1))
        .filter(|(_, p)| **p > PEAK_OVER_FLOOR * floor);
    let Some((fw, pw)) = best else {
        return Ok(None);
    };
    let df = psd.df_hz();
    let lo = (fw - df).max(PEAK_BAND_HZ.0);
    let hi = (fw + df).min(PEAK_BAND_HZ.1);
    let fine = sysid::spectral_peak(resid, dt_s, lo, hi, PEAK_ZERO_PADDING).map_err(an)?;
    let (f_hz, resolution_hz) = match fine {
        Some(p) => (p.f_hz, p.resolution_hz.max(f64::MIN_POSITIVE)),
        None => (*fw, df),
    };
    Ok(Some(ResidualPeak {
        f_hz,
        resolution_hz,
        over_floor: pw / floor,
        mode: nearest_mode(f_hz, resolution_hz, modes),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// A perfect model leaves the noise: ratio ≈ 1, at the ceiling, fit ≤ ceiling. A model
    /// missing 20 % of a 1.9 Hz mode is not at the ceiling, and its residual peak is placed
    /// at the mode and named.
    #[test]
    fn the_noise_comes_from_the_residual_and_bounds_the_fit() {
        let dt = 0.005;
        let n = 2400;
        let mut u = lcg(3);
        let truth: Vec<f64> = (0..n)
            .map(|k| 2.0 * (std::f64::consts::TAU * 1.91 * k as f64 * dt).sin())
            .collect();
        let y: Vec<f64> = truth.iter().map(|v| v + 0.05 * u()).collect();
        let c = channel_residual("h", &y, &truth, dt, MIN_SIGNAL_TO_NOISE).unwrap();
        assert!(c.has_signal && c.at_ceiling(), "{c:?}");
        assert!((c.noise_rms - 0.05 / 12f64.sqrt()).abs() < 0.002, "{c:?}");
        assert!(c.fit_pct <= c.ceiling_pct + 1e-9, "{c:?}");
        // Flap-step data: steps in y and ŷ alike (broadband in y, not in y − ŷ).
        let steps: Vec<f64> = (0..n)
            .map(|k| if (k / 300) % 2 == 0 { 0.0 } else { 5.0 })
            .collect();
        let ys: Vec<f64> = steps.iter().map(|v| v + 0.01 * u()).collect();
        let cs = channel_residual("flap_t1", &ys, &steps, dt, MIN_SIGNAL_TO_NOISE).unwrap();
        assert!(cs.fit_pct <= cs.ceiling_pct + 1e-9, "{cs:?}");
        assert!(cs.at_ceiling());
        // A model missing 20 % of the mode.
        let weak: Vec<f64> = truth.iter().map(|v| 0.8 * v).collect();
        let cw = channel_residual("h", &y, &weak, dt, MIN_SIGNAL_TO_NOISE).unwrap();
        assert!(!cw.at_ceiling() && cw.ratio > 5.0, "{cw:?}");
        let r: Vec<f64> = y.iter().zip(&weak).map(|(a, b)| a - b).collect();
        let modes = vec![("heave".to_string(), 1.3), ("pitch".to_string(), 1.91)];
        let p = residual_peak("h", &r, dt, cw.noise_rms, &modes)
            .unwrap()
            .unwrap();
        assert!((p.f_hz - 1.91).abs() < 0.02, "{p:?}");
        assert!((p.resolution_hz - 2.0 / 12.0).abs() < 1e-12);
        assert_eq!(p.mode.as_ref().unwrap().0, "pitch");
        assert!(
            p.describe().contains("at the pitch mode (1.91 Hz)"),
            "{}",
            p.describe()
        );
    }
}
