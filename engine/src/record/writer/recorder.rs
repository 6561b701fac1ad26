//! The loop's side of a recording ([`Recorder`], [`RecordOutput`]): it
//! opens the take, starts the writer thread and then only puts small
//! records on a bounded channel, never waiting (a full queue drops and
//! counts). Called by the loop every tick and by the outputs.

use std::collections::VecDeque;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{Sender, TrySendError};
use foxglove::{Context, McapWriteOptions};

use super::thread::{Channels, Guarded, Writer};
use super::{
    Event, FLUSH_EVERY, QUEUE, RecordConfig, RecordError, RecordSummary, TickEvent, media_type,
};
use crate::envelope::SafePose;
use crate::figure::Pose;
use crate::output::{FigureOutput, OutputError};
use crate::record::live::Live;
use crate::record::topics::*;
use crate::runtime::TickInput;
use crate::show::runtime::{LastTransition, ShowView};

/// The loop's end of a recording.
pub struct Recorder {
    tx: Option<Sender<Event>>,
    dropped: Arc<AtomicU64>,
    problem: Arc<Mutex<Option<String>>>,
    problem_said: bool,
    thread: Option<JoinHandle<RecordSummary>>,
    live: Option<Live>,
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
                Live::start(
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
pub(super) fn refuse_to_overwrite(path: &Path) -> Result<(), RecordError> {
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
