//! The Rerun stream of a run, behind the `viewer` cargo feature (default on).
//!
//! With the feature, [`ViewerSink`] and [`ViewerStream`] are `viewer::Sink` and
//! `viewer::Viewer`. Without it (a build that must not compile the Rerun SDK, such as the
//! Python module's default), they are types without values: `RunOptions::viewer` can only
//! be `None`, and the run's viewer calls compile to nothing.

#[cfg(feature = "viewer")]
pub use viewer::{Sink as ViewerSink, Viewer as ViewerStream};

#[cfg(not(feature = "viewer"))]
pub use none::{ViewerSink, ViewerStream};

#[cfg(not(feature = "viewer"))]
mod none {
    use recorder::{EventKind, Frame};

    /// Where a run would be streamed: no value exists without the `viewer` feature.
    #[derive(Debug, Clone)]
    pub enum ViewerSink {}

    /// An open stream: no value exists without the `viewer` feature.
    pub enum ViewerStream {}

    impl ViewerStream {
        pub fn frame(&mut self, _f: &Frame) -> Result<(), String> {
            match *self {}
        }
        pub fn event(&mut self, _step: u64, _kind: EventKind, _text: &str) -> Result<(), String> {
            match *self {}
        }
        pub fn finish(self) -> Result<(), String> {
            match self {}
        }
    }
}
