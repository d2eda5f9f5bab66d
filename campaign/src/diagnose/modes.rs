//! Modal errors of a model in the ladder: the deck's modes identified by ERA
//! ([`crate::compare::era_channel_modes`]) from each run's measured free decay and, by the
//! same method, from the model's held-out prediction of that run; the model's frequency and
//! damping against the data's, per operating point (medians over its runs).
//!
//! The same identification on both sides makes the comparison independent of the method's
//! own bias (the record length, the noise), and it works for every effect, linear or not.
//! Channels are scaled by their noise RMS, so each enters ERA by its signal-to-noise ratio.

use analysis::sysid::{Mode, median};
use serde::{Deserialize, Serialize};

use super::evaluate::RunData;
use crate::channels::CHANNELS;
use crate::compare::era_channel_modes;

/// One deck mode at one operating point: data against the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModalError {
    /// The deck channel it is seen on (`h`, `alpha`, `beta`): the mode that channel shows most.
    pub channel: String,
    /// Natural frequency from the data, Hz (median over the runs).
    pub data_freq_hz: f64,
    /// Damping ratio from the data (median).
    pub data_damping: f64,
    /// Natural frequency of the model's prediction, Hz (median).
    pub model_freq_hz: f64,
    /// Damping ratio of the model's prediction (median).
    pub model_damping: f64,
    /// 100 (f_model − f_data) / f_data, %.
    pub freq_error_pct: f64,
    /// ζ_model − ζ_data (damping ratio, not a percentage: ζ is often near 0).
    pub damping_error: f64,
    /// Runs in which the mode was found in both.
    pub runs: usize,
}

/// Per-run modal pairs of run `r` whose normalized model residual (model − data) / σ is
/// `resid` (channel blocks in the order of `r.channels`): for each deck channel, the mode it
/// shows most in the data and in the model ([`crate::compare::era_channel_modes`]).
/// Returns (channel index into [`CHANNELS`], data mode, model mode).
pub fn run_pairs(r: &RunData, resid: &[f64]) -> Vec<(usize, Mode, Mode)> {
    let deck: Vec<usize> = (0..r.channels.len())
        .filter(|&c| r.channels[c] < 3)
        .collect();
    let data: Vec<Vec<f64>> = deck
        .iter()
        .map(|&c| r.measured[c].iter().map(|y| y / r.noise_rms[c]).collect())
        .collect();
    let model: Vec<Vec<f64>> = deck
        .iter()
        .zip(&data)
        .map(|(&c, d)| {
            d.iter()
                .zip(&resid[c * r.n..(c + 1) * r.n])
                .map(|(y, e)| y + e)
                .collect()
        })
        .collect();
    if deck.is_empty() {
        return Vec::new();
    }
    let md = r
        .data_modes
        .get_or_init(|| era_channel_modes(&slices(&data), r.dt_s))
        .clone();
    let mm = era_channel_modes(&slices(&model), r.dt_s);
    deck.iter()
        .zip(md.into_iter().zip(mm))
        .filter_map(|(&c, (d, m))| Some((r.channels[c], d?, m?)))
        .collect()
}

fn slices(x: &[Vec<f64>]) -> Vec<&[f64]> {
    x.iter().map(Vec::as_slice).collect()
}

/// The modal errors of an operating point from its runs' pairs ([`run_pairs`]), one per
/// deck channel, by frequency.
pub fn operating_point(pairs: &[Vec<(usize, Mode, Mode)>]) -> Vec<ModalError> {
    let mut out: Vec<ModalError> = (0..3)
        .filter_map(|k| {
            let mine: Vec<&(usize, Mode, Mode)> =
                pairs.iter().flatten().filter(|p| p.0 == k).collect();
            if mine.is_empty() {
                return None;
            }
            let med = |f: &dyn Fn(&(usize, Mode, Mode)) -> f64| {
                median(mine.iter().map(|p| f(p)).collect()).unwrap_or(f64::NAN)
            };
            let (fd, zd) = (med(&|p| p.1.freq_hz), med(&|p| p.1.damping_ratio));
            let (fm, zm) = (med(&|p| p.2.freq_hz), med(&|p| p.2.damping_ratio));
            Some(ModalError {
                channel: CHANNELS[k].to_string(),
                data_freq_hz: fd,
                data_damping: zd,
                model_freq_hz: fm,
                model_damping: zm,
                freq_error_pct: 100.0 * (fm - fd) / fd,
                damping_error: zm - zd,
                runs: mine.len(),
            })
        })
        .collect();
    out.sort_by(|a, b| a.data_freq_hz.total_cmp(&b.data_freq_hz));
    out
}
