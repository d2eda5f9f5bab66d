//! Tests of `analysis::sysid` against closed forms and simulated data with known answers.

mod common;
mod equation_error;
mod fit;
mod lm;
mod modal;
mod residual;
mod spectrum;
