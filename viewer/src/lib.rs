//! viewer: streams a flutterlab run to the [Rerun](https://rerun.io) viewer.
//!
//! Plain data in: the recorder's [`recorder::Frame`]s (deck state, lasers, derived state,
//! eight flaps, wind), its events ([`recorder::EventKind`] + text), the run header
//! ([`recorder::RunInfo`]: name, scenario text, `step_ns`) and a static [`DeckGeometry`].
//! Out: a Rerun recording stream to an `.rrd` file, a spawned viewer or a running one
//! ([`Sink`]), with a default layout ([`blueprint::default_layout`]).
//!
//! ```no_run
//! # use viewer::*;
//! # fn demo(info: &recorder::RunInfo, frames: &[recorder::Frame]) -> viewer::Result<()> {
//! let mut v = Viewer::open(
//!     &Sink::Save("run.rrd".into()),
//!     info,
//!     &DeckGeometry::smartbridge(),
//!     &ViewerOptions::default(),
//! )?;
//! v.event(0, recorder::EventKind::Release, "released from 25 mm")?;
//! for f in frames {
//!     v.frame(f)?; // at every recording tick, from the stepping thread
//! }
//! v.finish()?; // the .rrd is complete
//! # Ok(()) }
//! ```
//!
//! Entity paths: [`paths`]; timelines: `sim_time` (duration) and `step` (sequence), both
//! from the frame's integer step. [`read_rrd_summary`] reads a saved file back;
//! [`replay_recording`] streams a saved MCAP recording to Rerun.

#![warn(missing_docs)]

pub mod blueprint;
mod error;
pub mod geometry;
pub mod overlay;
pub mod paths;
mod readback;
mod replay;
mod stream;

pub use error::{Result, ViewerError};
pub use geometry::{
    DeckGeometry, FlapGeometry, N_SECTIONS, SectionGeometry, deck_point, deck_rotation,
    flap_rotation,
};
pub use paths::{TIMELINE_STEP, TIMELINE_TIME};
pub use readback::{
    EntitySummary, RrdSummary, read_rrd_f32x3_rows, read_rrd_f32x4_rows, read_rrd_f64_rows,
    read_rrd_summary,
};
pub use replay::{ReplayStats, replay_recording};
pub use stream::{APPLICATION_ID, Sink, Viewer, ViewerOptions, connect_url, rerun_sdk_version};

/// Re-export of the Rerun SDK this crate is built with.
pub use rerun;
