//! Tests of the measurements crate (one binary; modules in `cases/`).

mod cases;
