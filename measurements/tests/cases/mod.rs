//! Test modules.

mod campaign;
mod damaged;
mod process;
