//! Modal identification from free decays: the Eigensystem Realization Algorithm (Juang &
//! Pappa 1985) on several output channels, and a one-channel Hilbert-envelope estimator
//! (log decrement of the band-passed envelope) that also gives the amplitude dependence of
//! frequency and damping.
//!
//! Frequencies are undamped natural frequencies f = |s| / 2π in Hz (s the continuous pole),
//! damping ratios ζ = −Re s / |s| (negative for a growing, fluttering mode).

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::spectrum::bandpass_analytic;
use crate::error::{AnalysisError, Result, finite, positive, same_len};

/// Options of [`era`].
#[derive(Debug, Clone, PartialEq)]
pub struct EraOptions {
    /// Block rows r of the Hankel matrix (time shifts; r × channels ≥ order). 0 = automatic:
    /// max(⌈4 order / channels⌉, samples / 40 within 10..=100), at most a third of the
    /// samples. More rows average
    /// the noise better at a higher SVD cost: with 1 % noise on a two-mode, two-channel
    /// decay of 4000 samples, order 4 with 10 rows overestimated a ζ of 0.003 by 24 %, with
    /// 100 rows it is within 10 % (or keep 10 rows and take order 12, see [`Mode::amplitude`]).
    pub block_rows: usize,
    /// Lowest frequency kept, Hz. Default 0.
    pub min_freq_hz: f64,
    /// Highest frequency kept, Hz. Default ∞ (up to Nyquist).
    pub max_freq_hz: f64,
    /// Modes with |ζ| above this are dropped as noise modes. Default 0.5.
    pub max_abs_damping: f64,
}

impl Default for EraOptions {
    fn default() -> Self {
        Self {
            block_rows: 0,
            min_freq_hz: 0.0,
            max_freq_hz: f64::INFINITY,
            max_abs_damping: 0.5,
        }
    }
}

/// One identified mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Undamped natural frequency, Hz.
    pub freq_hz: f64,
    /// Damped frequency Im s / 2π, Hz.
    pub damped_freq_hz: f64,
    /// Damping ratio (fraction of critical); negative for a growing mode.
    pub damping_ratio: f64,
    /// Complex mode shape over the channels, scaled so that its largest entry is 1 (real).
    pub shape: Vec<Complex64>,
    /// Initial amplitude of the mode in its largest channel (unit of the channels): how much
    /// of the decay it carries; noise modes have small amplitudes.
    pub amplitude: f64,
}

/// Result of [`era`].
#[derive(Debug, Clone, PartialEq)]
pub struct Era {
    /// Oscillatory modes (one per complex pair) within the options' limits, by frequency.
    pub modes: Vec<Mode>,
    /// Singular values of the Hankel matrix, largest first (a gap after 2 × modes shows the
    /// model order).
    pub singular_values: Vec<f64>,
}

fn inverse_iteration(a: &DMatrix<Complex64>, lambda: Complex64) -> Option<Vec<Complex64>> {
    let n = a.nrows();
    let shift = lambda + Complex64::new(1e-10, 1e-10) * lambda.norm().max(1e-12);
    let m = a - DMatrix::identity(n, n) * shift;
    let lu = m.lu();
    let mut v = nalgebra::DVector::from_element(n, Complex64::new(1.0, 0.3));
    for _ in 0..3 {
        v = lu.solve(&v)?;
        let norm = v.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        v /= Complex64::new(norm, 0.0);
    }
    Some(v.as_slice().to_vec())
}

/// The Hankel matrix's block rows for `order` from `channels` (checked: equal lengths,
/// finite): the options' or 4·order/m, at least len/40 within 10..100, at most len/3.
fn block_rows(channels: &[&[f64]], order: usize, opts: &EraOptions) -> Result<usize> {
    let m = channels.len();
    let len = channels[0].len();
    for (i, c) in channels.iter().enumerate() {
        same_len(&format!("channel {i} (must match channel 0)"), len, c.len())?;
        finite(&format!("channel {i}"), c)?;
    }
    let r = if opts.block_rows > 0 {
        opts.block_rows
    } else {
        (4 * order)
            .div_ceil(m)
            .max((len / 40).clamp(10, 100))
            .min(len / 3)
    };
    if r * m < order || len < r + order + 2 {
        return Err(AnalysisError::Numerical(format!(
            "{len} samples of {m} channels with {r} block rows cannot give order {order}"
        )));
    }
    Ok(r)
}

/// A mode's shape over the channels (`c` the output matrix, `psi` the eigenvector),
/// normalized to its largest entry, and its amplitude in that channel (twice the modal
/// coordinate `coeff` of the initial state times the entry; NaN without it).
fn mode_shape(
    c: &DMatrix<f64>,
    psi: &[Complex64],
    coeff: Option<Complex64>,
) -> (Vec<Complex64>, f64) {
    let (m, order) = c.shape();
    let phi: Vec<Complex64> = (0..m)
        .map(|i| (0..order).map(|j| c[(i, j)] * psi[j]).sum())
        .collect();
    let (imax, pmax) = phi
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
        .map(|(i, p)| (i, *p))
        .expect("at least one channel");
    let amp = coeff.map_or(f64::NAN, |cf| 2.0 * (phi[imax] * cf).norm());
    (phi.iter().map(|p| p / pmax).collect(), amp)
}

/// Eigensystem Realization Algorithm on free-decay `channels` (one slice per output, all the
/// same length, sampled every `dt_s` s, starting at the release): the block Hankel matrix
/// H0 of the outputs (the free response y_k = C A^k x0 plays the impulse response), its SVD
/// truncated to `order` states, A = Σ^{-½} Uᵀ H1 V Σ^{-½}, C = U₁ Σ^{½}, x0 = Σ^{½} Vᵀ e₁,
/// and the poles s = ln λ(A) / dt.
///
/// `order` is the state dimension (2 per mode; take more with noise and keep the modes of
/// large [`Mode::amplitude`]). Errors: no channel, unequal lengths, order 0, too few samples.
pub fn era(channels: &[&[f64]], dt_s: f64, order: usize, opts: &EraOptions) -> Result<Era> {
    positive("dt_s", dt_s)?;
    let m = channels.len();
    if m == 0 {
        return Err(AnalysisError::Empty("the channel list".into()));
    }
    if order == 0 {
        return Err(AnalysisError::InvalidParameter {
            name: "order",
            value: 0.0,
            why: "must be at least 1",
        });
    }
    let len = channels[0].len();
    let r = block_rows(channels, order, opts)?;
    let s = len - r - 1;
    let h0 = DMatrix::from_fn(r * m, s, |i, j| channels[i % m][i / m + j]);
    let h1 = DMatrix::from_fn(r * m, s, |i, j| channels[i % m][i / m + j + 1]);
    let svd = h0.svd(true, true);
    // nalgebra's SVD is not sorted: order by singular value.
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|a, b| svd.singular_values[*b].total_cmp(&svd.singular_values[*a]));
    let singular_values: Vec<f64> = idx.iter().map(|&i| svd.singular_values[i]).collect();
    let order = order.min(idx.len());
    if singular_values[order - 1] <= 0.0 {
        return Err(AnalysisError::Numerical(format!(
            "the Hankel matrix has rank below the order {order}"
        )));
    }
    let u = svd.u.as_ref().expect("computed");
    let vt = svd.v_t.as_ref().expect("computed");
    let un = DMatrix::from_fn(r * m, order, |i, k| u[(i, idx[k])]);
    let vn = DMatrix::from_fn(s, order, |j, k| vt[(idx[k], j)]);
    let sq: Vec<f64> = singular_values[..order].iter().map(|v| v.sqrt()).collect();
    let core = un.transpose() * &h1 * &vn;
    let a = DMatrix::from_fn(order, order, |i, k| core[(i, k)] / (sq[i] * sq[k]));
    let c = DMatrix::from_fn(m, order, |i, k| un[(i, k)] * sq[k]);
    let x0: Vec<f64> = (0..order).map(|k| sq[k] * vn[(0, k)]).collect();
    let ac = a.map(|v| Complex64::new(v, 0.0));
    let eig = a.complex_eigenvalues();
    // Modal coordinates of x0 need all eigenvectors: Ψ c = x0.
    let vecs: Vec<Option<Vec<Complex64>>> =
        eig.iter().map(|l| inverse_iteration(&ac, *l)).collect();
    let coeff: Option<Vec<Complex64>> = if vecs.iter().all(Option::is_some) {
        let psi = DMatrix::from_fn(order, order, |i, k| vecs[k].as_ref().expect("some")[i]);
        let rhs = nalgebra::DVector::from_fn(order, |i, _| Complex64::new(x0[i], 0.0));
        psi.lu().solve(&rhs).map(|v| v.as_slice().to_vec())
    } else {
        None
    };
    let mut modes = Vec::new();
    for (k, lambda) in eig.iter().enumerate() {
        if lambda.im <= 1e-12 * lambda.norm() {
            continue;
        }
        let sk = lambda.ln() / dt_s;
        let wn = sk.norm();
        let freq_hz = wn / std::f64::consts::TAU;
        let damping_ratio = -sk.re / wn;
        if freq_hz < opts.min_freq_hz
            || freq_hz > opts.max_freq_hz
            || damping_ratio.abs() > opts.max_abs_damping
        {
            continue;
        }
        let (shape, amplitude) = match &vecs[k] {
            Some(psi) => mode_shape(&c, psi, coeff.as_deref().map(|cf| cf[k])),
            None => (vec![Complex64::new(f64::NAN, 0.0); m], f64::NAN),
        };
        modes.push(Mode {
            freq_hz,
            damped_freq_hz: sk.im / std::f64::consts::TAU,
            damping_ratio,
            shape,
            amplitude,
        });
    }
    modes.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
    Ok(Era {
        modes,
        singular_values,
    })
}

/// Options of [`envelope_decay`].
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeOptions {
    /// Width of the band-pass's raised-cosine edges, Hz. 0 = automatic: 15 % of the band.
    pub transition_hz: f64,
    /// Seconds dropped at each end (band-pass and Hilbert end effects). Negative =
    /// automatic: 1.5 / band width.
    pub edge_s: f64,
    /// The fit stops where the envelope first falls below this fraction of its largest
    /// value inside the fit range (the noise floor of a decay). Default 0.02.
    pub min_amplitude_fraction: f64,
    /// Length of the windows of the amplitude-dependent points, in cycles (50 % overlap).
    /// Default 8.
    pub window_cycles: f64,
}

impl Default for EnvelopeOptions {
    fn default() -> Self {
        Self {
            transition_hz: 0.0,
            edge_s: -1.0,
            min_amplitude_fraction: 0.02,
            window_cycles: 8.0,
        }
    }
}

/// Frequency and damping over one window of an envelope fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayPoint {
    /// Window centre, s from the first sample.
    pub time_s: f64,
    /// Fitted envelope at the window centre (unit of x: the mode's amplitude).
    pub amplitude: f64,
    /// Undamped natural frequency over the window, Hz.
    pub freq_hz: f64,
    /// Damping ratio over the window.
    pub damping_ratio: f64,
}

/// Result of [`envelope_decay`].
#[derive(Debug, Clone, PartialEq)]
pub struct Decay {
    /// Undamped natural frequency over the whole fit range, Hz.
    pub freq_hz: f64,
    /// Damping ratio over the whole fit range (log decrement δ = 2π ζ / √(1 − ζ²)).
    pub damping_ratio: f64,
    /// Envelope fitted at the start of the fit range (unit of x).
    pub amplitude0: f64,
    /// Fit range (first, last) in s from the first sample.
    pub range_s: (f64, f64),
    /// Windowed estimates, in time order (amplitude-dependent frequency and damping).
    pub points: Vec<DecayPoint>,
}

/// Least-squares line y = a + b t; returns (a, b).
fn line(t: &[f64], y: &[f64]) -> (f64, f64) {
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let stt: f64 = t.iter().map(|v| (v - tm).powi(2)).sum();
    let sty: f64 = t.iter().zip(y).map(|(a, b)| (a - tm) * (b - ym)).sum();
    let b = sty / stt;
    (ym - b * tm, b)
}

/// (ω_n, ζ) from the envelope log slope −σ and the phase slope ω_d.
fn pole(log_slope: f64, phase_slope: f64) -> (f64, f64) {
    let sigma = -log_slope;
    let wn = (phase_slope * phase_slope + sigma * sigma).sqrt();
    (wn, sigma / wn)
}

/// Frequency and damping of one mode of a free decay `x` (sampled every `dt_s` s): zero-
/// phase band-pass to `band` = (f_lo, f_hi) Hz around the mode ([`bandpass_analytic`]),
/// Hilbert envelope a(t) and unwrapped phase φ(t), then straight-line fits of ln a (slope
/// −ζω_n) and φ (slope ω_d) over the fit range, and the same over sliding windows of
/// `window_cycles` cycles for the amplitude dependence.
///
/// Errors: band outside (0, Nyquist), a fit range shorter than two cycles (the signal died
/// in the edges, or the band holds no mode).
pub fn envelope_decay(
    x: &[f64],
    dt_s: f64,
    band: (f64, f64),
    opts: &EnvelopeOptions,
) -> Result<Decay> {
    let (f_lo, f_hi) = band;
    let width = f_hi - f_lo;
    let transition = if opts.transition_hz > 0.0 {
        opts.transition_hz
    } else {
        0.15 * width
    };
    let z = bandpass_analytic(x, dt_s, f_lo, f_hi, transition.min(f_lo.max(0.0)))?;
    let edge_s = if opts.edge_s >= 0.0 {
        opts.edge_s
    } else {
        1.5 / width
    };
    let edge = (edge_s / dt_s).round() as usize;
    let n = z.len();
    if 2 * edge + 4 >= n {
        return Err(AnalysisError::Numerical(format!(
            "{n} samples leave nothing inside {edge_s} s edges"
        )));
    }
    let env: Vec<f64> = z.iter().map(|c| c.norm()).collect();
    let mut phase = Vec::with_capacity(n);
    let mut acc = z[0].arg();
    phase.push(acc);
    for k in 1..n {
        let mut d = z[k].arg() - z[k - 1].arg();
        d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
        acc += d;
        phase.push(acc);
    }
    let start = edge;
    let peak = env[start..n - edge].iter().copied().fold(0.0, f64::max);
    let floor = opts.min_amplitude_fraction * peak;
    let end = (start..n - edge)
        .find(|&k| env[k] < floor)
        .unwrap_or(n - edge);
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt_s).collect();
    let span = (end - start) as f64 * dt_s;
    if end <= start + 4 || span * f_lo.max(0.1) < 2.0 {
        return Err(AnalysisError::Numerical(format!(
            "fit range of {span:.3} s in band {f_lo}–{f_hi} Hz is shorter than two cycles"
        )));
    }
    let lna: Vec<f64> = env.iter().map(|a| a.max(f64::MIN_POSITIVE).ln()).collect();
    let (a0, la) = line(&t[start..end], &lna[start..end]);
    let (_, wd) = line(&t[start..end], &phase[start..end]);
    let (wn, zeta) = pole(la, wd);
    let fd = wd.abs() / std::f64::consts::TAU;
    let win = ((opts.window_cycles / fd) / dt_s).round() as usize;
    let mut points = Vec::new();
    if win >= 4 {
        let step = (win / 2).max(1);
        let mut k = start;
        while k + win <= end {
            let (ts, ys, ps) = (&t[k..k + win], &lna[k..k + win], &phase[k..k + win]);
            let (a, b) = line(ts, ys);
            let (_, w) = line(ts, ps);
            let (wn_w, z_w) = pole(b, w);
            let tc = 0.5 * (ts[0] + ts[win - 1]);
            points.push(DecayPoint {
                time_s: tc,
                amplitude: (a + b * tc).exp(),
                freq_hz: wn_w / std::f64::consts::TAU,
                damping_ratio: z_w,
            });
            k += step;
        }
    }
    Ok(Decay {
        freq_hz: wn / std::f64::consts::TAU,
        damping_ratio: zeta,
        amplitude0: (a0 + la * t[start]).exp(),
        range_s: (t[start], t[end - 1]),
        points,
    })
}
