//! The Rerun stream of a run, behind the `viewer` cargo feature (default on).
//!
//! With the feature, [`ViewerSink`], [`ViewerStream`] and [`ViewerError`] are `viewer::Sink`,
//! `viewer::Viewer` and `viewer::ViewerError`. Without it (a build that must not compile the
//! Rerun SDK, such as the Python module's default), they are types without values:
//! `RunOptions::viewer` can only be `None`, and the run's viewer calls compile to nothing.

#[cfg(feature = "viewer")]
pub use viewer::{Sink as ViewerSink, Viewer as ViewerStream, ViewerError};

#[cfg(not(feature = "viewer"))]
pub use none::{ViewerError, ViewerSink, ViewerStream};

#[cfg(not(feature = "viewer"))]
mod none {
    use recorder::{EventKind, Frame};

    /// Where a run would be streamed: no value exists without the `viewer` feature.
    #[derive(Debug, Clone)]
    pub enum ViewerSink {}

    /// An open stream: no value exists without the `viewer` feature.
    pub enum ViewerStream {}

    /// A stream's error: none can happen without the `viewer` feature.
    pub type ViewerError = std::convert::Infallible;

    impl ViewerStream {
        /// Stream one frame (as `viewer::Viewer::frame`).
        pub fn frame(&mut self, _f: &Frame) -> Result<(), ViewerError> {
            match *self {}
        }
        /// Stream one event (as `viewer::Viewer::event`).
        pub fn event(
            &mut self,
            _step: u64,
            _kind: EventKind,
            _text: &str,
        ) -> Result<(), ViewerError> {
            match *self {}
        }
        /// Close the stream (as `viewer::Viewer::finish`).
        pub fn finish(self) -> Result<(), ViewerError> {
            match self {}
        }
    }
}
