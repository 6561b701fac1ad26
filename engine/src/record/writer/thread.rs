//! The writer thread: its file ([`Guarded`], which stops at the first
//! failed write), the take's channels, and the loop that takes records
//! off the queue, logs them with their engine time and flushes every
//! second. Started by [`super::Recorder::start`].

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, RecvTimeoutError};
use foxglove::messages as fg;
use foxglove::{Channel, Context, PartialMetadata, RawChannel, Schema};
use nalgebra::Isometry3;
use serde::Serialize;

use super::{ATTACHMENT_MAX_BYTES, Event, FLUSH_EVERY, RecordSummary, log_message, media_type};
use crate::figure::Figure;
use crate::record::topics::*;

/// A writer that remembers its first error and refuses everything after
/// it (the recording then stops; nothing is retried against a full disk).
pub(super) struct Guarded {
    pub(super) inner: BufWriter<File>,
    pub(super) error: Arc<Mutex<Option<String>>>,
    pub(super) failed: bool,
}

impl Guarded {
    pub(super) fn fail(&mut self, e: std::io::Error) -> std::io::Error {
        if !self.failed {
            self.failed = true;
            if let Ok(mut slot) = self.error.lock() {
                *slot = Some(e.to_string());
            }
        }
        e
    }
    pub(super) fn refused() -> std::io::Error {
        std::io::Error::other("the recording has stopped")
    }
}

impl Write for Guarded {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.failed {
            return Err(Self::refused());
        }
        self.inner.write(buf).map_err(|e| self.fail(e))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        if self.failed {
            return Err(Self::refused());
        }
        self.inner
            .flush()
            .and_then(|_| self.inner.get_ref().sync_data().or(Ok(())))
            .map_err(|e| self.fail(e))
    }
}

impl Seek for Guarded {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        if self.failed {
            return Err(Self::refused());
        }
        self.inner.seek(pos).map_err(|e| self.fail(e))
    }
}

/// The take's channels.
pub(super) struct Channels {
    pub(super) desired: Channel<fg::JointStates>,
    pub(super) safe: Channel<fg::JointStates>,
    pub(super) held_back: Channel<fg::JointStates>,
    pub(super) scene: Channel<fg::SceneUpdate>,
    pub(super) tf: Channel<fg::FrameTransform>,
    pub(super) log: Channel<fg::Log>,
    pub(super) color: Channel<fg::CompressedImage>,
    pub(super) depth: Channel<fg::RawImage>,
    pub(super) clamped: Arc<RawChannel>,
    pub(super) ticks: Arc<RawChannel>,
    pub(super) observations: Arc<RawChannel>,
    pub(super) transitions: Arc<RawChannel>,
    pub(super) reloads: Arc<RawChannel>,
    pub(super) truth: Arc<RawChannel>,
}

/// A JSON channel with its schema (an empty schema for free-form JSON).
pub(super) fn json_channel(
    ctx: &Arc<Context>,
    topic: &str,
    name: &str,
    schema: Vec<u8>,
) -> Arc<RawChannel> {
    let builder = ctx.channel_builder(topic).message_encoding("json");
    let builder = if schema.is_empty() {
        builder
    } else {
        builder.schema(Schema::new(name, "jsonschema", schema))
    };
    // A topic is taken once per context: this cannot fail here.
    builder
        .build_raw()
        .unwrap_or_else(|_| ctx.get_channel_by_topic(topic).expect("the topic exists"))
}

/// The JSON channel of the records `T`, its schema named `skyshow.T`.
pub(super) fn records_channel<T: schemars::JsonSchema>(
    ctx: &Arc<Context>,
    topic: &str,
) -> Arc<RawChannel> {
    json_channel(
        ctx,
        topic,
        &format!("skyshow.{}", T::schema_name()),
        json_schema::<T>(),
    )
}

impl Channels {
    pub(super) fn new(ctx: &Arc<Context>, _figure: &Figure) -> Channels {
        Channels {
            desired: ctx.channel_builder(JOINTS_DESIRED).build(),
            safe: ctx.channel_builder(JOINTS_SAFE).build(),
            held_back: ctx.channel_builder(JOINTS_HELD_BACK).build(),
            scene: ctx.channel_builder(SCENE).build(),
            tf: ctx.channel_builder(TF).build(),
            log: ctx.channel_builder(LOG).build(),
            color: ctx.channel_builder(CAMERA_COLOR).build(),
            depth: ctx.channel_builder(CAMERA_DEPTH).build(),
            clamped: records_channel::<ClampRecord>(ctx, JOINTS_CLAMPED),
            ticks: records_channel::<TickRecord>(ctx, TICKS),
            observations: records_channel::<ObservationRecord>(ctx, OBSERVATIONS),
            transitions: records_channel::<TransitionRecord>(ctx, TRANSITIONS),
            reloads: records_channel::<ReloadRecord>(ctx, RELOADS),
            truth: json_channel(ctx, TRUTH, "skyshow.Truth", Vec::new()),
        }
    }
}

/// The writer thread's state.
pub(super) struct Writer {
    pub(super) rx: Receiver<Event>,
    #[allow(dead_code)]
    pub(super) ctx: Arc<Context>,
    pub(super) mcap: Option<(PathBuf, foxglove::McapWriterHandle<Guarded>)>,
    pub(super) io_error: Arc<Mutex<Option<String>>>,
    pub(super) problem: Arc<Mutex<Option<String>>>,
    pub(super) channels: Channels,
    pub(super) figure: Arc<Figure>,
    pub(super) camera_to_world: Isometry3<f64>,
    pub(super) start_unix_ns: u64,
    pub(super) track: VecDeque<[f64; 3]>,
    /// The last tick's desired pose, to compare with its safe pose.
    pub(super) desired: Option<(u64, Vec<f64>)>,
    pub(super) next_tf_ns: u64,
    /// The engine time of the next flush (a take played faster than real
    /// time is flushed every second of it, too).
    pub(super) next_flush_ns: u64,
    pub(super) messages: u64,
    pub(super) dropped: Arc<AtomicU64>,
    /// The last attached version of each file.
    pub(super) attached: BTreeMap<String, Vec<u8>>,
}

impl Writer {
    pub(super) fn run(&mut self) -> RecordSummary {
        let mut last_flush = Instant::now();
        loop {
            let mut engine_second = false;
            match self.rx.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::Finish) => break,
                Ok(event) => {
                    if let Event::Tick(t) = &event
                        && t.rec.t_ns >= self.next_flush_ns
                    {
                        self.next_flush_ns = t.rec.t_ns + FLUSH_EVERY.as_nanos() as u64;
                        engine_second = true;
                    }
                    self.write(event)
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if engine_second || last_flush.elapsed() >= FLUSH_EVERY {
                last_flush = Instant::now();
                if let Some((_, h)) = &self.mcap {
                    let _ = h.flush();
                }
            }
            self.check_disk();
        }
        let mut summary = RecordSummary {
            messages: self.messages,
            dropped: self.dropped.load(Ordering::Relaxed),
            ..Default::default()
        };
        if let Some((path, handle)) = self.mcap.take() {
            let closed = handle.close();
            self.check_disk();
            summary.bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
            if let Err(e) = closed
                && self.problem.lock().is_ok_and(|p| p.is_none())
            {
                self.set_problem(&path, &e.to_string());
            }
            summary.path = Some(path);
        }
        summary.stopped = self.problem.lock().ok().and_then(|p| p.clone());
        summary
    }

    /// Attaches the files that differ from their last attached version,
    /// stamped with the reload's time.
    pub(super) fn attach_changed(&mut self, t_ns: u64, files: &[PathBuf]) {
        let Some((_, handle)) = &self.mcap else {
            return;
        };
        for f in files {
            let name = std::fs::canonicalize(f)
                .unwrap_or_else(|_| f.clone())
                .display()
                .to_string();
            let Ok(data) = crate::diag::read_text(f, ATTACHMENT_MAX_BYTES).map(String::into_bytes)
            else {
                continue;
            };
            if self.attached.get(&name) == Some(&data) {
                continue;
            }
            let _ = handle.attach(&foxglove::McapAttachment {
                log_time: self.start_unix_ns + t_ns,
                create_time: self.start_unix_ns + t_ns,
                name: name.clone(),
                media_type: media_type(&name).to_string(),
                data: std::borrow::Cow::Borrowed(&data),
            });
            self.attached.insert(name, data);
        }
    }

    /// A failed write stops the recording (once).
    pub(super) fn check_disk(&mut self) {
        let error = self.io_error.lock().ok().and_then(|mut e| e.take());
        if let Some(e) = error
            && let Some((path, handle)) = self.mcap.take()
        {
            self.set_problem(&path, &e);
            // Closing writes nothing more: the file refuses it.
            drop(handle);
        }
    }

    pub(super) fn set_problem(&self, path: &Path, e: &str) {
        if let Ok(mut p) = self.problem.lock() {
            *p = Some(format!(
                "recording stopped: cannot write {}: {e}; the run goes on unrecorded from here (the take reads up to its last flushed second)",
                path.display()
            ));
        }
    }

    pub(super) fn time(&self, t_ns: u64) -> u64 {
        self.start_unix_ns + t_ns
    }

    pub(super) fn json<T: Serialize>(&mut self, channel: &Arc<RawChannel>, t_ns: u64, rec: &T) {
        if let Ok(bytes) = serde_json::to_vec(rec) {
            channel.log_with_meta(
                &bytes,
                PartialMetadata {
                    log_time: Some(self.start_unix_ns + t_ns),
                },
            );
            self.messages += 1;
        }
    }

    pub(super) fn write(&mut self, event: Event) {
        match event {
            Event::Tick(t) => self.write_tick(*t),
            Event::Safe { t_ns, rad } => {
                let msg = self.joints(t_ns, &rad);
                self.channels.safe.log_with_time(&msg, self.time(t_ns));
                self.messages += 1;
                self.write_arm(t_ns, &rad);
                if let Some((t, desired)) = self.desired.take()
                    && t == t_ns
                {
                    self.write_clamps(t_ns, &desired, &rad);
                }
            }
            Event::Log { t_ns, text } => {
                let msg = log_message(self.time(t_ns), &text);
                self.channels.log.log_with_time(&msg, self.time(t_ns));
                self.messages += 1;
            }
            Event::Transition { t_ns, rec } => {
                let ch = self.channels.transitions.clone();
                self.json(&ch, t_ns, &rec);
            }
            Event::Reload { t_ns, rec, files } => {
                self.attach_changed(t_ns, &files);
                let ch = self.channels.reloads.clone();
                self.json(&ch, t_ns, &rec);
            }
            Event::Truth { t_ns, json } => {
                let ch = self.channels.truth.clone();
                self.json(&ch, t_ns, &json);
            }
            Event::Finish => {}
        }
    }
}
