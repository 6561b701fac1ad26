//! The recorder: the loop hands it each tick's records without waiting,
//! and its own thread writes them to the take and to live viewers.
//!
//! The loop's side ([`Recorder`], [`RecordOutput`]) only builds small
//! records and puts them on a bounded channel; if the writer falls behind,
//! records are dropped and counted, never waited for. The writer thread
//! logs them through one Foxglove context, which feeds the MCAP file and,
//! with `--foxglove`, the WebSocket server: the same channels live and on
//! disk. Every second (of the wall, and of engine time when a run goes
//! faster than real time) it closes the current chunk and flushes the file,
//! so a run killed outright leaves a take readable up to its last second. A write
//! that fails (a full disk, a removed drive) stops the recording with one
//! message ([`Recorder::take_problem`]); the run and the figure go on.
//!
//! The rooms: this file holds the limits, the errors and the records on
//! their way from the loop to the thread; `config` what a take holds
//! ([`RecordConfig`]); `recorder` the loop's side; `thread` the writer
//! thread, its file and its channels; `draw` the Foxglove messages it
//! builds (joints, images, the arm, the scene, log lines).

mod config;
mod draw;
mod recorder;
mod thread;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use crate::perception::RgbdFrame;
use crate::record::topics::*;

pub use config::RecordConfig;
pub use draw::log_message;
pub use recorder::{RecordOutput, Recorder};

/// The largest file a take attaches.
pub const ATTACHMENT_MAX_BYTES: u64 = 16 << 20;
/// How many records may wait for the writer before new ones are dropped
/// (about 8 s of ticks).
const QUEUE: usize = 1024;
/// The longest between two flushes of the take.
pub const FLUSH_EVERY: Duration = Duration::from_secs(1);
/// How many of the ball's last positions the scene draws as its track.
const TRACK_LEN: usize = 45;
/// How long a drawn ball, prediction or target stays without an update.
const ENTITY_LIFETIME_NS: i32 = 150_000_000;

/// Errors that keep a recording from starting.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create the recording {path}: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot start the recording {path}: {message}")]
    Mcap { path: PathBuf, message: String },
    #[error("will not record to {path}: {why}")]
    Refused { path: PathBuf, why: String },
    #[error("cannot serve Foxglove on {addr}: {message}")]
    Live { addr: String, message: String },
}

/// One record on its way to the writer.
enum Event {
    Tick(Box<TickEvent>),
    Safe {
        t_ns: u64,
        rad: Vec<f64>,
    },
    Log {
        t_ns: u64,
        text: String,
    },
    Transition {
        t_ns: u64,
        rec: TransitionRecord,
    },
    Reload {
        t_ns: u64,
        rec: ReloadRecord,
        /// An accepted reload's files: the changed ones are attached.
        files: Vec<PathBuf>,
    },
    Truth {
        t_ns: u64,
        json: serde_json::Value,
    },
    /// The end of the take (outputs may still hold senders).
    Finish,
}

struct TickEvent {
    rec: TickRecord,
    /// The frames' images, with their capture times (`frames` only).
    images: Vec<(u64, Arc<RgbdFrame>)>,
    observations: Vec<ObservationRecord>,
    desired_rad: Vec<f64>,
    plane_z_m: f64,
    guest_m: Option<[f64; 3]>,
}

/// What the writer thread reports when it ends.
#[derive(Debug, Clone, Default)]
pub struct RecordSummary {
    pub path: Option<PathBuf>,
    pub bytes: u64,
    pub messages: u64,
    /// Records the writer could not keep up with.
    pub dropped: u64,
    /// Why the recording stopped early, if it did.
    pub stopped: Option<String>,
}

/// The media type of an attached file, by its extension.
fn media_type(name: &str) -> &'static str {
    match Path::new(name).extension().and_then(|e| e.to_str()) {
        Some("yaml" | "yml") => "application/yaml",
        Some("json") => "application/json",
        Some("rhai") => "text/x-rhai",
        _ => "application/octet-stream",
    }
}
