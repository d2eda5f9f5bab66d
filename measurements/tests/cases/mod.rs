//! Test modules.

mod campaign;
mod damaged;
mod mcap;
mod process;
