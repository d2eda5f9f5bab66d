//! Spectra: Welch's power spectral density, a white-noise floor estimate from the band above
//! the structure's modes, and a zero-phase FFT band-pass with its analytic (Hilbert) signal.

use num_complex::Complex64;
use rustfft::FftPlanner;

use crate::error::{AnalysisError, Result, finite, positive};

/// A one-sided power spectral density.
#[derive(Debug, Clone, PartialEq)]
pub struct Psd {
    /// Frequencies of the bins, Hz, from 0 to the Nyquist frequency, spacing 1 / (nperseg dt).
    pub freq_hz: Vec<f64>,
    /// Density, (unit of x)² / Hz. One-sided: Σ psd · Δf ≈ the variance of x.
    pub psd: Vec<f64>,
}

impl Psd {
    /// Bin spacing Δf, Hz.
    pub fn df_hz(&self) -> f64 {
        if self.freq_hz.len() < 2 {
            0.0
        } else {
            self.freq_hz[1] - self.freq_hz[0]
        }
    }

    /// Power Σ psd · Δf over the bins with f_lo ≤ f ≤ f_hi (Hz), in (unit of x)².
    pub fn band_power(&self, f_lo_hz: f64, f_hi_hz: f64) -> f64 {
        let df = self.df_hz();
        self.freq_hz
            .iter()
            .zip(&self.psd)
            .filter(|(f, _)| **f >= f_lo_hz && **f <= f_hi_hz)
            .map(|(_, p)| p * df)
            .sum()
    }

    /// Total power Σ psd · Δf, (unit of x)²: the variance of the (segment-mean-removed) series.
    pub fn total_power(&self) -> f64 {
        self.band_power(f64::NEG_INFINITY, f64::INFINITY)
    }
}

fn hann(n: usize) -> Vec<f64> {
    // Periodic Hann (as scipy's default for spectral estimation).
    (0..n)
        .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n as f64).cos())
        .collect()
}

/// Welch's averaged periodogram: segments of `nperseg` samples, Hann window, 50 % overlap,
/// each segment's mean removed, one-sided and density-scaled (as scipy's
/// `welch(x, fs, nperseg=…)`), so that Σ psd · Δf equals the variance of `x`.
///
/// `dt_s`: sample interval, s. If `nperseg` exceeds the series, one segment of the whole
/// series is used. Errors: `nperseg` < 8, `dt_s` not positive, non-finite samples, fewer
/// than 8 samples.
pub fn welch(x: &[f64], dt_s: f64, nperseg: usize) -> Result<Psd> {
    positive("dt_s", dt_s)?;
    finite("series", x)?;
    if x.len() < 8 {
        return Err(AnalysisError::Empty(
            "a series of fewer than 8 samples for a spectrum".into(),
        ));
    }
    if nperseg < 8 {
        return Err(AnalysisError::InvalidParameter {
            name: "nperseg",
            value: nperseg as f64,
            why: "must be at least 8 samples",
        });
    }
    let nseg = nperseg.min(x.len());
    let step = (nseg / 2).max(1);
    let w = hann(nseg);
    let wss: f64 = w.iter().map(|v| v * v).sum();
    let fs = 1.0 / dt_s;
    let fft = FftPlanner::new().plan_fft_forward(nseg);
    let nbins = nseg / 2 + 1;
    let mut acc = vec![0.0; nbins];
    let mut count = 0usize;
    let mut buf = vec![Complex64::new(0.0, 0.0); nseg];
    let mut start = 0;
    while start + nseg <= x.len() {
        let seg = &x[start..start + nseg];
        let m = seg.iter().sum::<f64>() / nseg as f64;
        for (b, (v, wk)) in buf.iter_mut().zip(seg.iter().zip(&w)) {
            *b = Complex64::new((v - m) * wk, 0.0);
        }
        fft.process(&mut buf);
        for (a, b) in acc.iter_mut().zip(&buf) {
            *a += b.norm_sqr();
        }
        count += 1;
        start += step;
    }
    let scale = 1.0 / (fs * wss * count as f64);
    let psd = acc
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let one_sided = if k == 0 || (nseg.is_multiple_of(2) && k == nseg / 2) {
                1.0
            } else {
                2.0
            };
            a * scale * one_sided
        })
        .collect();
    let freq_hz = (0..nbins).map(|k| k as f64 * fs / nseg as f64).collect();
    Ok(Psd { freq_hz, psd })
}

/// The strongest spectral peak of a series in a band, resolved as finely as the record
/// allows ([`spectral_peak`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpectralPeak {
    /// Peak frequency, Hz (parabolic interpolation of the zero-padded periodogram).
    pub f_hz: f64,
    /// Peak density, (unit of x)² / Hz.
    pub psd: f64,
    /// Frequency resolution of the record, Hz: 2 / T for the whole record of length T (the
    /// half-width of the Hann window's main lobe). Two modes closer than this cannot be
    /// told apart.
    pub resolution_hz: f64,
}

/// The strongest peak of `x` (sampled every `dt_s`) with `f_lo_hz` ≤ f ≤ `f_hi_hz`: one
/// Hann-windowed periodogram of the whole record (the finest resolution it has, 2 / T),
/// zero-padded to `pad` times its length, the peak refined by a parabola through the log
/// density of the three bins around it. `None` when the band holds no bin.
///
/// A Welch average of short segments (e.g. 128 samples at 200 Hz: 1.56 Hz bins) cannot
/// place a peak between the deck's modes; this can, to within its stated resolution.
pub fn spectral_peak(
    x: &[f64],
    dt_s: f64,
    f_lo_hz: f64,
    f_hi_hz: f64,
    pad: usize,
) -> Result<Option<SpectralPeak>> {
    positive("dt_s", dt_s)?;
    finite("series", x)?;
    if x.len() < 8 {
        return Err(AnalysisError::Empty(
            "a series of fewer than 8 samples for a spectrum".into(),
        ));
    }
    let n = x.len();
    let nfft = n * pad.max(1);
    let w = hann(n);
    let wss: f64 = w.iter().map(|v| v * v).sum();
    let m = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex64> = x
        .iter()
        .zip(&w)
        .map(|(v, wk)| Complex64::new((v - m) * wk, 0.0))
        .chain(std::iter::repeat(Complex64::new(0.0, 0.0)))
        .take(nfft)
        .collect();
    FftPlanner::new().plan_fft_forward(nfft).process(&mut buf);
    let fs = 1.0 / dt_s;
    let df = fs / nfft as f64;
    let nbins = nfft / 2 + 1;
    let dens: Vec<f64> = buf[..nbins]
        .iter()
        .map(|b| 2.0 * b.norm_sqr() / (fs * wss))
        .collect();
    let best = (0..nbins)
        .filter(|k| {
            let f = *k as f64 * df;
            f >= f_lo_hz && f <= f_hi_hz
        })
        .max_by(|a, b| dens[*a].total_cmp(&dens[*b]));
    let Some(k) = best else { return Ok(None) };
    let mut f = k as f64 * df;
    let mut p = dens[k];
    if k > 0 && k + 1 < nbins && dens[k - 1] > 0.0 && dens[k + 1] > 0.0 && dens[k] > 0.0 {
        let (a, b, c) = (dens[k - 1].ln(), dens[k].ln(), dens[k + 1].ln());
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            let d = (0.5 * (a - c) / den).clamp(-0.5, 0.5);
            f += d * df;
            p = (b - 0.25 * (a - c) * d).exp();
        }
    }
    Ok(Some(SpectralPeak {
        f_hz: f,
        psd: p,
        resolution_hz: 2.0 / (n as f64 * dt_s),
    }))
}

/// A default Welch segment length for a series of `n` samples: the largest power of two not
/// above n / 4, within 64..=4096 (and never above n).
pub fn default_nperseg(n: usize) -> usize {
    let mut p = 64usize;
    while p * 2 <= n / 4 && p < 4096 {
        p *= 2;
    }
    p.min(n)
}

/// RMS of the white measurement noise in `x` (unit of x), from the mean Welch PSD level
/// above `f_min_hz` (a band where the structure has no signal: a deck with modes below
/// 10 Hz sampled at 200 Hz has none above ~20 Hz), scaled to the full band 0..f_Nyquist:
/// σ = √(S̄ · f_s / 2).
///
/// Laser quantization of step q adds (q²/12) as white noise when the motion spans many
/// steps, and is measured with it. Errors: `f_min_hz` not below the Nyquist frequency, or as
/// [`welch`].
pub fn estimate_noise_rms(x: &[f64], dt_s: f64, f_min_hz: f64) -> Result<f64> {
    positive("dt_s", dt_s)?;
    let nyquist = 0.5 / dt_s;
    if !(f_min_hz >= 0.0 && f_min_hz < nyquist) {
        return Err(AnalysisError::InvalidParameter {
            name: "f_min_hz",
            value: f_min_hz,
            why: "must lie in [0, Nyquist frequency)",
        });
    }
    let psd = welch(x, dt_s, default_nperseg(x.len()))?;
    // Exclude the Nyquist bin (density halved by the one-sided convention).
    let last = psd.freq_hz.len() - 1;
    let band: Vec<f64> = psd.freq_hz[..last]
        .iter()
        .zip(&psd.psd[..last])
        .filter(|(f, _)| **f >= f_min_hz)
        .map(|(_, p)| *p)
        .collect();
    if band.is_empty() {
        return Err(AnalysisError::InvalidParameter {
            name: "f_min_hz",
            value: f_min_hz,
            why: "leaves no spectral bin below the Nyquist frequency",
        });
    }
    let level = band.iter().sum::<f64>() / band.len() as f64;
    Ok((level * nyquist).sqrt())
}

/// Zero-phase FFT band-pass of `x` to [f_lo_hz, f_hi_hz], returned as the analytic signal
/// z = x_bp + i H(x_bp) (H the Hilbert transform): |z| is the envelope and arg z the phase
/// of the band-passed series, Re z the band-passed series itself (unit of x).
///
/// The series is extended at both ends by even reflection (continuous, so a free decay's
/// abrupt start leaks little), transformed, multiplied by a mask that is 1 inside the band
/// with raised-cosine edges `transition_hz` wide outside it (0 for negative frequencies,
/// 2 for positive, the analytic signal), and transformed back. The first and last
/// ~1 / (f_hi − f_lo) seconds still carry edge effects.
///
/// Errors: band not within (0, Nyquist), `transition_hz` negative, fewer than 4 samples.
pub fn bandpass_analytic(
    x: &[f64],
    dt_s: f64,
    f_lo_hz: f64,
    f_hi_hz: f64,
    transition_hz: f64,
) -> Result<Vec<Complex64>> {
    positive("dt_s", dt_s)?;
    finite("series", x)?;
    let nyquist = 0.5 / dt_s;
    if !(f_lo_hz >= 0.0 && f_hi_hz > f_lo_hz && f_hi_hz <= nyquist) {
        return Err(AnalysisError::InvalidParameter {
            name: "f_hi_hz",
            value: f_hi_hz,
            why: "band must satisfy 0 <= f_lo < f_hi <= Nyquist",
        });
    }
    if !(transition_hz >= 0.0 && transition_hz.is_finite()) {
        return Err(AnalysisError::InvalidParameter {
            name: "transition_hz",
            value: transition_hz,
            why: "must be non-negative and finite",
        });
    }
    let n = x.len();
    if n < 4 {
        return Err(AnalysisError::Empty(
            "a series of fewer than 4 samples for a band-pass".into(),
        ));
    }
    // Even reflection: x[n-1..1] x[0..n] x[n-2..0] (no repeated end samples).
    let pad = n - 1;
    let mut ext: Vec<Complex64> = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|i| Complex64::new(x[i], 0.0)));
    ext.extend(x.iter().map(|v| Complex64::new(*v, 0.0)));
    ext.extend((0..pad).rev().map(|i| Complex64::new(x[i], 0.0)));
    let len = ext.len();
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(len).process(&mut ext);
    let df = 1.0 / (len as f64 * dt_s);
    let gain = |f: f64| -> f64 {
        if f >= f_lo_hz && f <= f_hi_hz {
            1.0
        } else if transition_hz > 0.0 && f < f_lo_hz && f > f_lo_hz - transition_hz {
            0.5 + 0.5 * (std::f64::consts::PI * (f_lo_hz - f) / transition_hz).cos()
        } else if transition_hz > 0.0 && f > f_hi_hz && f < f_hi_hz + transition_hz {
            0.5 + 0.5 * (std::f64::consts::PI * (f - f_hi_hz) / transition_hz).cos()
        } else {
            0.0
        }
    };
    for (k, c) in ext.iter_mut().enumerate() {
        let analytic = if k == 0 || (len.is_multiple_of(2) && k == len / 2) {
            1.0
        } else if k < len.div_ceil(2) {
            2.0
        } else {
            0.0
        };
        *c *= analytic * gain(k as f64 * df) / len as f64;
    }
    planner.plan_fft_inverse(len).process(&mut ext);
    Ok(ext[pad..pad + n].to_vec())
}
