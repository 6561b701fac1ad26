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

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, TrySendError};
use foxglove::messages as fg;
use foxglove::{Channel, Context, McapWriteOptions, PartialMetadata, RawChannel, Schema};
use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use super::topics::*;
use crate::envelope::SafePose;
use crate::figure::{Figure, Pose};
use crate::output::{FigureOutput, OutputError};
use crate::perception::RgbdFrame;
use crate::runtime::TickInput;
use crate::show::runtime::{LastTransition, ShowView};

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

/// What to record, where, and what the take says about itself.
pub struct RecordConfig {
    /// The MCAP file (None: live only).
    pub path: Option<PathBuf>,
    /// Serve the channels live to Foxglove at this host and port.
    pub live: Option<(String, u16)>,
    /// Origins whose pages may read the live stream besides its own and
    /// Foxglove's desktop app (`--allow-origin`; `record/live.rs`).
    pub allow_origins: Vec<String>,
    pub figure: Arc<Figure>,
    pub camera_to_world: Isometry3<f64>,
    /// The run's metadata (`skyshow.run`): command line, seed, version...
    pub metadata: BTreeMap<String, String>,
    /// Files the take carries (their path as the take names them, and
    /// their bytes): the show, its scripts, animations, figure, calibration.
    pub attachments: Vec<(String, Vec<u8>)>,
    /// Record the camera's images too (colour as JPEG, depth raw).
    pub frames: bool,
}

impl RecordConfig {
    /// A take of a run of `figure` built from the files `sources`: the
    /// files (size-capped) as attachments, and beside `metadata` the
    /// control rate, the command line, the engine's version and the
    /// working folder; without camera images (set `frames` for them).
    pub fn new(
        path: Option<PathBuf>,
        live: Option<(String, u16)>,
        figure: &Arc<Figure>,
        camera_to_world: Isometry3<f64>,
        sources: &[PathBuf],
        mut metadata: BTreeMap<String, String>,
    ) -> RecordConfig {
        let mut attachments = Vec::new();
        for s in sources {
            let name = std::fs::canonicalize(s).unwrap_or_else(|_| s.clone());
            if let Ok(text) = crate::diag::read_text(s, ATTACHMENT_MAX_BYTES) {
                attachments.push((name.display().to_string(), text.into_bytes()));
            }
        }
        metadata.insert("rate_hz".into(), figure.control_rate_hz.to_string());
        metadata.insert(
            "command".into(),
            std::env::args().collect::<Vec<_>>().join(" "),
        );
        metadata.insert(
            "engine".into(),
            format!("skyshow {}", env!("CARGO_PKG_VERSION")),
        );
        if let Ok(cwd) = std::env::current_dir() {
            metadata.insert("cwd".into(), cwd.display().to_string());
        }
        RecordConfig {
            path,
            live,
            allow_origins: Vec::new(),
            figure: figure.clone(),
            camera_to_world,
            metadata,
            attachments,
            frames: false,
        }
    }

    /// A take of a run of `show` (which `skyshow replay` can play again):
    /// [`RecordConfig::new`] with the show's files, and its path and name
    /// in the metadata.
    pub fn for_show(
        path: Option<PathBuf>,
        live: Option<(String, u16)>,
        show: &crate::show::Show,
        mut metadata: BTreeMap<String, String>,
    ) -> RecordConfig {
        let show_path = show
            .sources
            .first()
            .map(|s| std::fs::canonicalize(s).unwrap_or_else(|_| s.clone()))
            .unwrap_or_default();
        metadata.insert("show".into(), show_path.display().to_string());
        metadata.insert("show_name".into(), show.name.clone());
        RecordConfig::new(
            path,
            live,
            &show.figure,
            show.camera.camera_to_world,
            &show.sources,
            metadata,
        )
    }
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

/// The loop's end of a recording.
pub struct Recorder {
    tx: Option<Sender<Event>>,
    dropped: Arc<AtomicU64>,
    problem: Arc<Mutex<Option<String>>>,
    problem_said: bool,
    thread: Option<JoinHandle<RecordSummary>>,
    live: Option<super::live::Live>,
    last_tick: Option<u64>,
    frames: bool,
}

impl Recorder {
    /// Opens the take (and the live server) and starts the writer thread.
    pub fn start(config: RecordConfig) -> Result<Recorder, RecordError> {
        let ctx = Context::new();
        let problem = Arc::new(Mutex::new(None));
        let io_error = Arc::new(Mutex::new(None));
        let start_unix_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let mut metadata = config.metadata.clone();
        metadata.insert("start_unix_ns".into(), start_unix_ns.to_string());
        metadata.insert("figure".into(), config.figure.name.clone());
        metadata.insert(
            "joints".into(),
            config
                .figure
                .joints
                .iter()
                .map(|j| j.name.as_str())
                .collect::<Vec<_>>()
                .join(","),
        );
        let mcap = match &config.path {
            None => None,
            Some(path) => {
                let mcap_err = |e: foxglove::FoxgloveError| RecordError::Mcap {
                    path: path.clone(),
                    message: e.to_string(),
                };
                refuse_to_overwrite(path)?;
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|source| RecordError::Create {
                        path: path.clone(),
                        source,
                    })?;
                }
                let file = File::create(path).map_err(|source| RecordError::Create {
                    path: path.clone(),
                    source,
                })?;
                let writer = Guarded {
                    inner: BufWriter::new(file),
                    error: io_error.clone(),
                    failed: false,
                };
                let options = McapWriteOptions::new()
                    .profile(PROFILE)
                    .compression(Some(foxglove::McapCompression::Zstd));
                let handle = ctx
                    .mcap_writer_with_options(options)
                    .create(writer)
                    .map_err(mcap_err)?;
                handle
                    .write_metadata(RUN_METADATA, metadata.clone())
                    .map_err(mcap_err)?;
                for (name, data) in &config.attachments {
                    handle
                        .attach(&foxglove::McapAttachment {
                            log_time: start_unix_ns,
                            create_time: start_unix_ns,
                            name: name.clone(),
                            media_type: media_type(name).to_string(),
                            data: std::borrow::Cow::Borrowed(data),
                        })
                        .map_err(mcap_err)?;
                }
                handle.flush().map_err(mcap_err)?;
                Some((path.clone(), handle))
            }
        };
        let channels = Channels::new(&ctx, &config.figure);
        let live = match &config.live {
            None => None,
            Some((host, port)) => Some(
                super::live::Live::start(
                    &ctx,
                    format!("skyshow {}", config.figure.name),
                    host,
                    *port,
                    &config.allow_origins,
                )
                .map_err(|e| RecordError::Live {
                    addr: format!("{host}:{port}"),
                    message: e.to_string(),
                })?,
            ),
        };
        let (tx, rx) = crossbeam::channel::bounded(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let mut writer = Writer {
            rx,
            ctx,
            mcap,
            io_error,
            problem: problem.clone(),
            channels,
            figure: config.figure.clone(),
            camera_to_world: config.camera_to_world,
            start_unix_ns,
            track: VecDeque::new(),
            desired: None,
            next_tf_ns: 0,
            next_flush_ns: FLUSH_EVERY.as_nanos() as u64,
            attached: config.attachments.iter().cloned().collect(),
            messages: 0,
            dropped: dropped.clone(),
        };
        let thread = std::thread::Builder::new()
            .name("skyshow-record".into())
            .spawn(move || writer.run())
            .map_err(|e| RecordError::Mcap {
                path: config.path.clone().unwrap_or_default(),
                message: format!("cannot start the writer thread: {e}"),
            })?;
        Ok(Recorder {
            tx: Some(tx),
            dropped,
            problem,
            problem_said: false,
            thread: Some(thread),
            live,
            last_tick: None,
            frames: config.frames,
        })
    }

    /// The port the live server listens on, if there is one.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(|l| l.port())
    }

    /// The token the live server asks for, if it listens beyond loopback.
    pub fn live_token(&self) -> Option<&str> {
        self.live.as_ref().and_then(|l| l.token())
    }

    /// The origins the live server lets in besides its address's own.
    pub fn live_origins(&self) -> Vec<&str> {
        self.live.as_ref().map(|l| l.origins()).unwrap_or_default()
    }

    fn send(&self, event: Event) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(event) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
            // The writer stopped (its problem is said once).
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// This tick: what the show got and saw, and what it asked for.
    pub fn tick(&mut self, input: &TickInput, view: &ShowView, desired: &Pose) {
        let skipped_before = self
            .last_tick
            .map_or(input.tick, |k| input.tick.saturating_sub(k + 1));
        self.last_tick = Some(input.tick);
        let rec = TickRecord {
            tick: input.tick,
            t_ns: input.t_ns,
            late_ns: input.late_ns,
            skipped_before,
            state: view.state.clone(),
            observations: input.new.len() as u32,
            ball_m: view.ball_m.map(Into::into),
            catch: view.catch.map(|c| CatchRecord {
                t_catch_s: c.t_catch_s,
                x_m: c.x_m,
                y_m: c.y_m,
                frozen: c.frozen,
            }),
            hand_target_m: view.hand_target_m.map(Into::into),
        };
        let observations = input
            .new
            .iter()
            .map(|o| ObservationRecord::new(input.tick, input.t_ns, o))
            .collect();
        let images = if self.frames {
            input
                .new
                .iter()
                .filter_map(|o| o.frame.as_ref().map(|f| (o.capture_ns, f.clone())))
                .collect()
        } else {
            Vec::new()
        };
        self.send(Event::Tick(Box::new(TickEvent {
            rec,
            images,
            observations,
            desired_rad: desired.rad.clone(),
            plane_z_m: view.plane_z_m,
            guest_m: view.guest_m.map(Into::into),
        })));
    }

    /// A transition the show made this tick.
    pub fn transition(&self, t_ns: u64, t: &LastTransition) {
        self.send(Event::Transition {
            t_ns,
            rec: t.into(),
        });
    }

    /// A line the show or the console said.
    pub fn log(&self, t_ns: u64, text: &str) {
        self.send(Event::Log {
            t_ns,
            text: text.to_string(),
        });
    }

    /// A reload, accepted (with the files the new show was built from:
    /// the writer attaches those that changed, so replay can make the same
    /// reload) or refused.
    pub fn reload(&self, t_ns: u64, accepted: bool, text: &str, files: &[PathBuf]) {
        self.send(Event::Reload {
            t_ns,
            rec: ReloadRecord {
                t_ns,
                t_s: t_ns as f64 * 1e-9,
                accepted,
                text: text.to_string(),
            },
            files: if accepted { files.to_vec() } else { Vec::new() },
        });
    }

    /// The simulator's truth for a frame.
    pub fn truth(&self, t_ns: u64, json: serde_json::Value) {
        self.send(Event::Truth { t_ns, json });
    }

    /// The output that records each tick's safe setpoints (it never fails
    /// the run).
    pub fn output(&self) -> RecordOutput {
        RecordOutput {
            tx: self.tx.clone(),
            dropped: self.dropped.clone(),
        }
    }

    /// Why the recording stopped, said once.
    pub fn take_problem(&mut self) -> Option<String> {
        if self.problem_said {
            return None;
        }
        let p = self.problem.lock().ok()?.clone();
        self.problem_said = p.is_some();
        p
    }

    /// Writes what is left, closes the take and says how it went (waits
    /// at most `wait` for the writer).
    pub fn finish(mut self, wait: Duration) -> RecordSummary {
        self.close();
        let summary = self.thread.take().and_then(|t| {
            let started = Instant::now();
            while !t.is_finished() && started.elapsed() < wait {
                std::thread::sleep(Duration::from_millis(10));
            }
            if t.is_finished() { t.join().ok() } else { None }
        });
        if let Some(l) = self.live.take() {
            l.stop();
        }
        let mut s = summary.unwrap_or_else(|| RecordSummary {
            stopped: Some(format!(
                "the writer did not finish within {:.0} s",
                wait.as_secs_f64()
            )),
            ..Default::default()
        });
        s.dropped += self.dropped.load(Ordering::Relaxed);
        s
    }
}

impl Recorder {
    /// Tells the writer the take has ended: it writes what it has and
    /// closes the file (waiting, if the queue is full, at most a second).
    fn close(&mut self) {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send_timeout(Event::Finish, Duration::from_secs(1));
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.close();
        if let Some(t) = self.thread.take() {
            let started = Instant::now();
            while !t.is_finished() && started.elapsed() < Duration::from_secs(5) {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

/// A take goes to a new file, or over an earlier take: never over a file
/// that is not one (a show, a camera file, a link to one), nor into a FIFO
/// or a device, which would hold up or swallow the recording.
fn refuse_to_overwrite(path: &Path) -> Result<(), RecordError> {
    let refuse = |why: &str| RecordError::Refused {
        path: path.to_path_buf(),
        why: why.to_string(),
    };
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if !meta.is_file() {
        return Err(refuse(
            "it is not a regular file (a folder, a FIFO or a device)",
        ));
    }
    let mut magic = [0u8; 8];
    let is_take = File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic))
        .is_ok_and(|_| magic[..] == *mcap::MAGIC);
    if meta.len() > 0 && !is_take {
        return Err(refuse(
            "it exists and is not a take (an MCAP file): choose another name",
        ));
    }
    Ok(())
}

/// Records the safe setpoints that go to the figure.
pub struct RecordOutput {
    tx: Option<Sender<Event>>,
    dropped: Arc<AtomicU64>,
}

impl FigureOutput for RecordOutput {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        if let Some(tx) = &self.tx
            && let Err(TrySendError::Full(_)) = tx.try_send(Event::Safe {
                t_ns,
                rad: pose.pose().rad.clone(),
            })
        {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
    fn alive(&self) -> bool {
        true
    }
}

/// A writer that remembers its first error and refuses everything after
/// it (the recording then stops; nothing is retried against a full disk).
struct Guarded {
    inner: BufWriter<File>,
    error: Arc<Mutex<Option<String>>>,
    failed: bool,
}

impl Guarded {
    fn fail(&mut self, e: std::io::Error) -> std::io::Error {
        if !self.failed {
            self.failed = true;
            if let Ok(mut slot) = self.error.lock() {
                *slot = Some(e.to_string());
            }
        }
        e
    }
    fn refused() -> std::io::Error {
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
struct Channels {
    desired: Channel<fg::JointStates>,
    safe: Channel<fg::JointStates>,
    held_back: Channel<fg::JointStates>,
    scene: Channel<fg::SceneUpdate>,
    tf: Channel<fg::FrameTransform>,
    log: Channel<fg::Log>,
    color: Channel<fg::CompressedImage>,
    depth: Channel<fg::RawImage>,
    clamped: Arc<RawChannel>,
    ticks: Arc<RawChannel>,
    observations: Arc<RawChannel>,
    transitions: Arc<RawChannel>,
    reloads: Arc<RawChannel>,
    truth: Arc<RawChannel>,
}

/// A JSON channel with its schema (an empty schema for free-form JSON).
fn json_channel(ctx: &Arc<Context>, topic: &str, name: &str, schema: Vec<u8>) -> Arc<RawChannel> {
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
fn records_channel<T: schemars::JsonSchema>(ctx: &Arc<Context>, topic: &str) -> Arc<RawChannel> {
    json_channel(
        ctx,
        topic,
        &format!("skyshow.{}", T::schema_name()),
        json_schema::<T>(),
    )
}

impl Channels {
    fn new(ctx: &Arc<Context>, _figure: &Figure) -> Channels {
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
struct Writer {
    rx: Receiver<Event>,
    #[allow(dead_code)]
    ctx: Arc<Context>,
    mcap: Option<(PathBuf, foxglove::McapWriterHandle<Guarded>)>,
    io_error: Arc<Mutex<Option<String>>>,
    problem: Arc<Mutex<Option<String>>>,
    channels: Channels,
    figure: Arc<Figure>,
    camera_to_world: Isometry3<f64>,
    start_unix_ns: u64,
    track: VecDeque<[f64; 3]>,
    /// The last tick's desired pose, to compare with its safe pose.
    desired: Option<(u64, Vec<f64>)>,
    next_tf_ns: u64,
    /// The engine time of the next flush (a take played faster than real
    /// time is flushed every second of it, too).
    next_flush_ns: u64,
    messages: u64,
    dropped: Arc<AtomicU64>,
    /// The last attached version of each file.
    attached: BTreeMap<String, Vec<u8>>,
}

impl Writer {
    fn run(&mut self) -> RecordSummary {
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
    fn attach_changed(&mut self, t_ns: u64, files: &[PathBuf]) {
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
    fn check_disk(&mut self) {
        let error = self.io_error.lock().ok().and_then(|mut e| e.take());
        if let Some(e) = error
            && let Some((path, handle)) = self.mcap.take()
        {
            self.set_problem(&path, &e);
            // Closing writes nothing more: the file refuses it.
            drop(handle);
        }
    }

    fn set_problem(&self, path: &Path, e: &str) {
        if let Ok(mut p) = self.problem.lock() {
            *p = Some(format!(
                "recording stopped: cannot write {}: {e}; the run goes on unrecorded from here (the take reads up to its last flushed second)",
                path.display()
            ));
        }
    }

    fn time(&self, t_ns: u64) -> u64 {
        self.start_unix_ns + t_ns
    }

    fn json<T: Serialize>(&mut self, channel: &Arc<RawChannel>, t_ns: u64, rec: &T) {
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

    fn joints(&self, t_ns: u64, rad: &[f64]) -> fg::JointStates {
        fg::JointStates {
            timestamp: Some(timestamp(self.time(t_ns))),
            joints: self
                .figure
                .joints
                .iter()
                .zip(rad)
                .map(|(j, &q)| fg::JointState {
                    name: j.name.clone(),
                    position: Some(q),
                    ..Default::default()
                })
                .collect(),
        }
    }

    fn write(&mut self, event: Event) {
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

    fn write_tick(&mut self, t: TickEvent) {
        let t_ns = t.rec.t_ns;
        let ch = self.channels.ticks.clone();
        self.json(&ch, t_ns, &t.rec);
        let ch = self.channels.observations.clone();
        for o in &t.observations {
            self.json(&ch, o.t_ns, o);
        }
        for (capture_ns, frame) in &t.images {
            self.write_images(*capture_ns, frame);
        }
        let msg = self.joints(t_ns, &t.desired_rad);
        self.channels.desired.log_with_time(&msg, self.time(t_ns));
        self.messages += 1;
        self.desired = Some((t_ns, t.desired_rad));
        if let Some(b) = t.rec.ball_m {
            if self.track.len() == TRACK_LEN {
                self.track.pop_front();
            }
            self.track.push_back(b);
        }
        let scene = self.scene(&t.rec, t.plane_z_m, t.guest_m);
        self.channels.scene.log_with_time(&scene, self.time(t_ns));
        self.messages += 1;
        if t_ns >= self.next_tf_ns {
            // Once a second, so a viewer that joins late has the frames.
            self.next_tf_ns = t_ns + 1_000_000_000;
            let iso = &self.camera_to_world;
            let q = iso.rotation.quaternion();
            let tf = fg::FrameTransform {
                timestamp: Some(timestamp(self.time(t_ns))),
                parent_frame_id: "world".into(),
                child_frame_id: "camera".into(),
                translation: Some(vec3(&iso.translation.vector)),
                rotation: Some(fg::Quaternion {
                    x: q.i,
                    y: q.j,
                    z: q.k,
                    w: q.w,
                }),
            };
            self.channels.tf.log_with_time(&tf, self.time(t_ns));
            self.messages += 1;
        }
    }

    /// A frame's images: colour as JPEG (a frame OpenCV cannot encode is
    /// left out), depth as it came.
    fn write_images(&mut self, capture_ns: u64, frame: &RgbdFrame) {
        let stamp = Some(timestamp(self.time(capture_ns)));
        if let Some(jpeg) = jpeg(frame) {
            let msg = fg::CompressedImage {
                timestamp: stamp,
                frame_id: "camera".into(),
                data: jpeg.into(),
                format: "jpeg".into(),
            };
            self.channels
                .color
                .log_with_time(&msg, self.time(capture_ns));
            self.messages += 1;
        }
        let mut depth = Vec::with_capacity(frame.depth_raw.len() * 2);
        for d in &frame.depth_raw {
            depth.extend_from_slice(&d.to_le_bytes());
        }
        let msg = fg::RawImage {
            timestamp: stamp,
            frame_id: "camera".into(),
            width: frame.width,
            height: frame.height,
            encoding: "16UC1".into(),
            step: frame.width * 2,
            data: depth.into(),
        };
        self.channels
            .depth
            .log_with_time(&msg, self.time(capture_ns));
        self.messages += 1;
    }

    /// The left arm as the safe setpoints put it: its links drawn in the
    /// scene, and the palm's frame (`palm`: x across the palm, y along the
    /// fingers, z out of it).
    fn write_arm(&mut self, t_ns: u64, rad: &[f64]) {
        let pose = Pose { rad: rad.to_vec() };
        let arm = &self.figure.left_arm;
        let hand = arm.forward(&pose);
        let mut points = arm.link_origins(&pose);
        points.push(hand.position_m);
        let stamp = Some(timestamp(self.time(t_ns)));
        let entity = fg::SceneEntity {
            timestamp: stamp,
            frame_id: "world".into(),
            id: "arm".into(),
            lifetime: Some(fg::Duration::new(0, ENTITY_LIFETIME_NS as u32)),
            lines: vec![fg::LinePrimitive {
                r#type: 0, // a line strip
                thickness: 0.03,
                points: points
                    .iter()
                    .map(|p| fg::Point3 {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    })
                    .collect(),
                color: Some(rgba(0.85, 0.85, 0.9, 1.0)),
                ..Default::default()
            }],
            ..Default::default()
        };
        let scene = fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![entity],
        };
        self.channels.scene.log_with_time(&scene, self.time(t_ns));
        let basis =
            nalgebra::Matrix3::from_columns(&[hand.width_axis, hand.length_axis(), hand.normal]);
        let q = nalgebra::UnitQuaternion::from_matrix(&basis);
        let tf = fg::FrameTransform {
            timestamp: stamp,
            parent_frame_id: "world".into(),
            child_frame_id: "palm".into(),
            translation: Some(vec3(&hand.position_m)),
            rotation: Some(fg::Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            }),
        };
        self.channels.tf.log_with_time(&tf, self.time(t_ns));
        self.messages += 2;
    }

    fn write_clamps(&mut self, t_ns: u64, desired: &[f64], safe: &[f64]) {
        let held: Vec<f64> = desired.iter().zip(safe).map(|(d, s)| d - s).collect();
        let msg = self.joints(t_ns, &held);
        self.channels.held_back.log_with_time(&msg, self.time(t_ns));
        self.messages += 1;
        let joints: Vec<ClampedJoint> = self
            .figure
            .joints
            .iter()
            .zip(desired.iter().zip(safe))
            // A NaN desired value was held back too.
            .filter(|(_, (d, s))| (*d - *s).abs() > CLAMP_REPORT_RAD || d.is_nan())
            .map(|(j, (&d, &s))| ClampedJoint {
                name: j.name.clone(),
                desired_rad: d,
                safe_rad: s,
                min_rad: j.min_rad,
                max_rad: j.max_rad,
            })
            .collect();
        if !joints.is_empty() {
            let ch = self.channels.clamped.clone();
            self.json(&ch, t_ns, &ClampRecord { t_ns, joints });
        }
    }

    fn scene(&self, t: &TickRecord, plane_z_m: f64, guest_m: Option<[f64; 3]>) -> fg::SceneUpdate {
        let stamp = Some(timestamp(self.time(t.t_ns)));
        let lifetime = Some(fg::Duration::new(0, ENTITY_LIFETIME_NS as u32));
        let entity = |id: &str| fg::SceneEntity {
            timestamp: stamp,
            frame_id: "world".into(),
            id: id.into(),
            lifetime,
            ..Default::default()
        };
        let sphere = |p: [f64; 3], d: f64, c: fg::Color| fg::SpherePrimitive {
            pose: Some(pose_at(p)),
            size: Some(fg::Vector3 { x: d, y: d, z: d }),
            color: Some(c),
        };
        let mut entities = Vec::new();
        let mut plane = entity("plane");
        plane.lifetime = None;
        plane.cubes.push(fg::CubePrimitive {
            pose: Some(pose_at([0.45, 0.0, plane_z_m])),
            size: Some(fg::Vector3 {
                x: 0.9,
                y: 1.4,
                z: 0.002,
            }),
            color: Some(rgba(0.3, 0.5, 1.0, 0.25)),
        });
        entities.push(plane);
        if let Some(b) = t.ball_m {
            let mut e = entity("ball");
            e.spheres.push(sphere(b, 0.07, rgba(1.0, 0.2, 0.1, 1.0)));
            entities.push(e);
        }
        if self.track.len() >= 2 {
            let mut e = entity("track");
            e.lifetime = Some(fg::Duration::new(1, 0));
            e.lines.push(fg::LinePrimitive {
                r#type: 0, // a line strip
                thickness: 0.01,
                points: self
                    .track
                    .iter()
                    .map(|p| fg::Point3 {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    })
                    .collect(),
                color: Some(rgba(1.0, 0.6, 0.2, 0.8)),
                ..Default::default()
            });
            entities.push(e);
        }
        if let Some(c) = t.catch {
            let mut e = entity("catch");
            e.spheres.push(sphere(
                [c.x_m, c.y_m, plane_z_m],
                0.09,
                rgba(0.1, 0.9, 0.2, 0.8),
            ));
            entities.push(e);
        }
        if let Some(h) = t.hand_target_m {
            let mut e = entity("hand_target");
            e.spheres.push(sphere(h, 0.06, rgba(0.2, 0.4, 1.0, 0.9)));
            entities.push(e);
        }
        if let Some(g) = guest_m {
            let mut e = entity("guest");
            e.spheres.push(sphere(g, 0.2, rgba(0.9, 0.8, 0.6, 0.6)));
            entities.push(e);
        }
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }
}

/// A frame's colour image as JPEG (quality 85).
fn jpeg(frame: &RgbdFrame) -> Option<Vec<u8>> {
    use opencv::core::{Mat, Vector};
    use opencv::prelude::*;
    if !frame.is_consistent() {
        return None;
    }
    let (w, h) = (frame.width as i32, frame.height as i32);
    let flat = Mat::new_rows_cols_with_data::<u8>(h, w * 3, &frame.color_bgr).ok()?;
    let color = flat.reshape(3, h).ok()?;
    let mut out = Vector::<u8>::new();
    let params = Vector::<i32>::from_slice(&[opencv::imgcodecs::IMWRITE_JPEG_QUALITY, 85]);
    opencv::imgcodecs::imencode(".jpg", &color, &mut out, &params).ok()?;
    Some(out.to_vec())
}

fn timestamp(unix_ns: u64) -> fg::Timestamp {
    fg::Timestamp::new(
        (unix_ns / 1_000_000_000) as u32,
        (unix_ns % 1_000_000_000) as u32,
    )
}

fn vec3(v: &Vector3<f64>) -> fg::Vector3 {
    fg::Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn pose_at(p: [f64; 3]) -> fg::Pose {
    fg::Pose {
        position: Some(fg::Vector3 {
            x: p[0],
            y: p[1],
            z: p[2],
        }),
        orientation: Some(fg::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> fg::Color {
    fg::Color { r, g, b, a }
}

/// A console line as a Foxglove log message: its level from the words in
/// it, its file and line from a leading `file:line:col:`.
pub fn log_message(unix_ns: u64, text: &str) -> fg::Log {
    const INFO: i32 = 2;
    const WARNING: i32 = 3;
    const ERROR: i32 = 4;
    let level = if text.contains("error:") || text.contains("e-stop") {
        ERROR
    } else if text.contains("warning:") || text.contains("refused") {
        WARNING
    } else {
        INFO
    };
    let (file, line) = located(text).unwrap_or_default();
    fg::Log {
        timestamp: Some(timestamp(unix_ns)),
        level,
        message: text.to_string(),
        name: "show".into(),
        file,
        line,
    }
}

/// The `file` and `line` of a text that starts `file:line:col: `.
fn located(text: &str) -> Option<(String, u32)> {
    let head = text.split(": ").next()?;
    let mut parts = head.rsplitn(3, ':');
    let _col: u32 = parts.next()?.parse().ok()?;
    let line: u32 = parts.next()?.parse().ok()?;
    let file = parts.next()?;
    (!file.is_empty()).then(|| (file.to_string(), line))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_lines_are_located() {
        let m = log_message(
            5,
            "shows/catch.yaml:12:7: error: guard `x > 1`: unknown variable",
        );
        assert_eq!(
            (m.file.as_str(), m.line, m.level),
            ("shows/catch.yaml", 12, 4)
        );
        let m = log_message(5, "wait -> settle (ball_incoming)");
        assert_eq!((m.file.as_str(), m.line, m.level), ("", 0, 2));
    }
}
