//! Test modules.

mod campaign;
mod damaged;
mod fuzz;
mod mcap;
mod process;
