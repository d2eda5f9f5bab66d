//! The rig's processing of a measurement (ch. 5.1.4, 10.2.2): lasers → h, α, β (Eq 5.2),
//! bias removal, velocities by differentiation with a zero-phase low-pass Butterworth
//! filter, accelerations likewise; flap angles to radians.
//!
//! Measured and simulated runs go through this one function, so model and experiment are
//! compared through the same sensor and processing path; [`positions`] is its first half, for
//! a comparison of positions and flap angles only (diagnose's replays).

use analysis::filter::{Iir, SEED_VELOCITY_CUTOFF, SEED_VELOCITY_FILTER_ORDER, differentiate};
use plant::sensors::LaserArray;

use crate::error::{MeasurementError, Result};
use crate::measurement::Measurement;

/// What is subtracted from each of h, α, β before differentiation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BiasMode {
    /// The mean over the whole record (the seed's choice, ch. 10.2.2).
    Mean,
    /// Nothing: the positions are taken as measured.
    None,
    /// The mean over the last `seconds` of the record (a decayed release at rest).
    Tail {
        /// Length of the tail, s (> 0; the whole record if longer).
        seconds: f64,
    },
}

/// Options of [`process`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessOptions {
    /// Order of the low-pass Butterworth filter of the rates (seed: 3).
    pub butterworth_order: usize,
    /// Its cut-off as a fraction of the Nyquist frequency, as in MATLAB's `butter`
    /// (seed: 0.0742, i.e. 7.42 Hz at 200 Hz sampling).
    pub cutoff_normalized: f64,
    /// Bias removal (seed: [`BiasMode::Mean`]).
    pub bias: BiasMode,
}

impl Default for ProcessOptions {
    fn default() -> Self {
        Self {
            butterworth_order: SEED_VELOCITY_FILTER_ORDER,
            cutoff_normalized: SEED_VELOCITY_CUTOFF,
            bias: BiasMode::Mean,
        }
    }
}

/// A processed run: generalized coordinates and their filtered rates, SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Processed {
    /// Time, positions, flap angles, wind and the bias removed ([`positions`]).
    pub positions: Positions,
    /// The rates of `positions.q` (m/s, rad/s): central differences, then the zero-phase
    /// low-pass.
    pub q_dot: [Vec<f64>; 3],
    /// Accelerations (m/s², rad/s²): the same operation applied to `q_dot`.
    pub q_ddot: [Vec<f64>; 3],
}

/// A run's positions as [`process`] derives them, before it differentiates: what a
/// comparison on positions and flap angles needs (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Positions {
    /// Time of each sample, s.
    pub t_s: Vec<f64>,
    /// Sample period, s.
    pub dt_s: f64,
    /// h (m, down), α (rad, nose-up), β (rad, side B down), bias removed.
    pub q: [Vec<f64>; 3],
    /// Flap angles, rad, order l1..l4, t1..t4.
    pub flaps_rad: [Vec<f64>; 8],
    /// Pitot wind, m/s.
    pub wind_mps: Vec<f64>,
    /// The bias subtracted from h (m), α (rad), β (rad).
    pub bias: [f64; 3],
}

/// Processes a measurement as the rig does (see the module documentation).
///
/// Errors: invalid options (order 0, cut-off outside (0, 1), a non-positive tail), fewer
/// than 2 samples, non-uniform or non-finite data.
pub fn process(m: &Measurement, lasers: &LaserArray, opts: &ProcessOptions) -> Result<Processed> {
    let p = positions(m, lasers, opts)?;
    let bad = |message: String| MeasurementError::Process {
        source_name: m.source.display().to_string(),
        message,
    };
    let filter = Iir::butterworth_lowpass(opts.butterworth_order, opts.cutoff_normalized)
        .map_err(|e| bad(e.to_string()))?;
    let dt = p.dt_s;
    let rate = |x: &[f64]| -> Result<Vec<f64>> {
        Ok(filter.filtfilt(&differentiate(x, dt).map_err(|e| bad(e.to_string()))?))
    };
    let q_dot = [rate(&p.q[0])?, rate(&p.q[1])?, rate(&p.q[2])?];
    let q_ddot = [rate(&q_dot[0])?, rate(&q_dot[1])?, rate(&q_dot[2])?];
    Ok(Processed {
        positions: p,
        q_dot,
        q_ddot,
    })
}

/// [`process`] without the rates: the same checks (the options' filter too), the same
/// positions and flap angles to the bit.
pub fn positions(m: &Measurement, lasers: &LaserArray, opts: &ProcessOptions) -> Result<Positions> {
    let name = m.source.display().to_string();
    let bad = |message: String| MeasurementError::Process {
        source_name: name.clone(),
        message,
    };
    let n = m.len();
    if n < 2 || m.lasers_mm.iter().any(|l| l.len() != n) {
        return Err(bad(format!(
            "{n} samples (lasers: {:?}): at least 2, all channels of equal length",
            m.lasers_mm.each_ref().map(Vec::len)
        )));
    }
    let dt = m.sample_period_s();
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad(format!("bad sample period {dt} s")));
    }
    Iir::butterworth_lowpass(opts.butterworth_order, opts.cutoff_normalized)
        .map_err(|e| bad(e.to_string()))?;
    lasers.validate().map_err(|e| bad(e.to_string()))?;

    // Eq 5.2 on every sample (lasers in m).
    let mut q: [Vec<f64>; 3] = Default::default();
    for k in 0..n {
        let l = [0, 1, 2, 3].map(|i| m.lasers_mm[i][k] * 1e-3);
        let d = lasers.derive(&l);
        for (qi, di) in q.iter_mut().zip(d) {
            qi.push(di);
        }
    }
    let bias = match opts.bias {
        BiasMode::Mean => q.each_ref().map(|x| mean(x)),
        BiasMode::None => [0.0; 3],
        BiasMode::Tail { seconds } => {
            if !(seconds.is_finite() && seconds > 0.0) {
                return Err(bad(format!("bias tail must be > 0 s, found {seconds}")));
            }
            let t_end = m.t_s[n - 1];
            let from = m.t_s.partition_point(|&t| t < t_end - seconds).min(n - 1);
            q.each_ref().map(|x| mean(&x[from..]))
        }
    };
    for (qi, b) in q.iter_mut().zip(bias) {
        qi.iter_mut().for_each(|v| *v -= b);
    }
    Ok(Positions {
        t_s: m.t_s.clone(),
        dt_s: dt,
        q,
        flaps_rad: m
            .flaps_deg
            .each_ref()
            .map(|f| f.iter().map(|d| d.to_radians()).collect()),
        wind_mps: m.wind_mps.clone(),
        bias,
    })
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}
