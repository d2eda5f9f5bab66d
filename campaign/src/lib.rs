//! campaign: the model-versus-measurement workflows on top of [`rig`], `measurements` and
//! `analysis`: replay and compare ([`compare`]), synthetic campaigns ([`synth`]), reports
//! ([`report`]), the seed's identification ([`identify`]), the missing-effect search
//! ([`diagnose`]) and parameter sweeps ([`sweep`]), drawn by one plotting stack ([`plot`]);
//! [`residual`] is the one definition of a channel's residual, noise and noise ceiling they
//! share.
//!
//! Errors: the workflows return [`Error`]; its message is the outermost step, each cause is
//! a source, so the whole chain (`outer: cause: …`, what the CLI prints) is
//! [`rig::error::chain_text`]. Work stopped by its interrupt flag ends with [`Interrupted`]
//! ([`interrupted_in`] finds it in any chain).

#![warn(missing_docs)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub mod channels;
pub mod compare;
pub mod diagnose;
pub mod identify;
pub mod plot;
pub mod report;
pub mod residual;
pub mod sweep;
pub mod synth;

mod error;

pub use error::{Context, Error, Interrupted, Result, interrupted_in};
pub(crate) use error::{bail, invalid, io_error};

/// An [`Interrupted`] error when `flag` is set: long work (compare's replays, every replay
/// of diagnose and fit) looks at its flag before each simulation and stops there.
pub fn check_interrupt(flag: &Option<Arc<AtomicBool>>) -> Result<()> {
    if flag.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
        return Err(Interrupted { kept: None }.into());
    }
    Ok(())
}

/// A progress bar on stderr (hidden when `show` is false or stderr is not a terminal).
pub fn progress_bar(len: usize, what: &str, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} runs {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}
