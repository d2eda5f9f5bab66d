//! Tests of `analysis::sysid` against closed forms and simulated data with known answers.

mod common;
mod fit;
mod residual;
mod spectrum;
