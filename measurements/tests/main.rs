//! Tests of the measurements crate (one binary; modules in `cases/`).

// Index loops over the three DOFs read most clearly in these checks.
#![allow(clippy::needless_range_loop)]

mod cases;
#[path = "../../scenarios/tests/fuzz_support/mod.rs"]
mod fuzz_support;
