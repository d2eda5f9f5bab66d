//! campaign: the model-versus-measurement workflows on top of [`rig`], `measurements` and
//! `analysis`: replay and compare ([`compare`]), synthetic campaigns ([`synth`]), reports
//! ([`report`]), the seed's identification ([`identify`]), the missing-effect search
//! ([`diagnose`]) and parameter sweeps ([`sweep`]).

pub mod compare;
pub mod diagnose;
pub mod identify;
pub mod report;
pub mod sweep;
pub mod synth;
