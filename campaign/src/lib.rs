//! campaign: the model-versus-measurement workflows on top of [`rig`], `measurements` and
//! `analysis`: replay and compare ([`compare`]), synthetic campaigns ([`synth`]), reports
//! ([`report`]), the seed's identification ([`identify`]), the missing-effect search
//! ([`diagnose`]) and parameter sweeps ([`sweep`]); [`residual`] is the one definition of a
//! channel's residual, noise and noise ceiling they share.

pub mod compare;
pub mod diagnose;
pub mod identify;
pub mod report;
pub mod residual;
pub mod sweep;
pub mod synth;
