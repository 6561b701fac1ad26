//! Every run is a recording: a take, one MCAP file in Foxglove's schemas,
//! that Foxglove (or Lichtblick) opens, `skyshow replay` plays against the
//! recorded show or an edited one, and `--foxglove` serves live.
//!
//! What is in a take ([`topics`]): the joints desired and safe each tick
//! and the ones the envelope held back; the scene (ball, its track, the
//! predicted catch, the plane, the hand target) and the camera's frame;
//! the show's log with file and line; and JSON channels for each tick, each
//! camera frame's findings, each transition with what decided it, each
//! reload, and the simulator's truth. The take carries the show's files,
//! the figure, the calibration and the camera as attachments, and the
//! command line, seed and engine version as metadata, so it replays on its
//! own.
//!
//! [`writer::Recorder`] is the loop's side (it never waits: docs/SAFETY.md);
//! [`read::Take`] reads a take back, up to its last flushed second if the
//! run was killed; [`replay`] plays one into the loop again and finds where
//! a show does otherwise; [`tap::Tap`] records a controller that is not a
//! show.

pub mod live;
pub mod read;
pub mod replay;
pub mod tap;
pub mod topics;
pub mod writer;

pub use read::{Take, TakeError};
pub use writer::{RecordConfig, RecordError, RecordOutput, RecordSummary, Recorder};
