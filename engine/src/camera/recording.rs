//! A recorded take as a camera: `--camera recording:DIR` (and an OpenNI2
//! file, through the same player).
//!
//! Plays the frames of a [`FrameSupply`] (a sequence folder,
//! `perception::sequence`: the format `skyshow record-sim` writes and
//! docs/PERCEPTION.md tells how to record from any RGB-D camera; or a
//! `.oni` file) as if a camera were taking them now: a frame is captured at
//! the engine time the playing started plus its offset after the first
//! frame, and becomes available `latency_ns` later. With a real
//! clock the player sleeps to each frame's time (so a take is seen at the
//! pace it was filmed); with a simulated clock it plays in lockstep with the
//! loop (each tick's [`Pace::advance_to`] releases the frames due by then,
//! and a barrier), as fast as the CPU allows and the same every time.
//!
//! A frame whose images cannot be read reaches the loop as an observation
//! with its error (the show goes on, blind for that frame); a take that
//! cannot go on (a frame time found to break the rule while streaming, a
//! reader that died) sends [`SensorMsg::Failed`], and the run ends through
//! the e-stop with the reason. When the last frame has been sent,
//! [`Recording::finished`] turns true; the channel stays open until the
//! recording is dropped, so the end of a take is not mistaken for a camera
//! failure.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{self, Receiver, Sender};

use crate::clock::Clock;
use crate::perception::observation::{Observation, Pace, SensorMsg};
use crate::perception::sequence::{Sequence, SequenceError};
use crate::perception::{CameraModel, RgbdFrame};

/// A USB RGB-D camera's usual delay from exposure to the frame in memory.
pub const DEFAULT_LATENCY_NS: u64 = 50_000_000;

enum Cmd {
    Advance(u64),
    /// Real time: the loop's first tick, on the clock.
    Start(u64),
}

/// Where a played take's frames come from, in order: a recorded folder
/// ([`SequenceFrames`]), an OpenNI2 file (`camera::openni2`).
pub trait FrameSupply: Send + 'static {
    /// The next frame: when it was captured, in nanoseconds after the first
    /// frame (checked by the rule of [`crate::stamps`]), and the frame or
    /// why it cannot be used. `Ok(None)` at the end of the take; `Err` when
    /// the take cannot go on (a time that breaks the rule, a reader that
    /// died): the run then ends through the e-stop, with the reason.
    fn next_frame(&mut self) -> Result<Option<SuppliedFrame>, String>;
}

/// One frame of a take, as supplied.
pub struct SuppliedFrame {
    pub offset_ns: u64,
    /// The time the source gives the frame, seconds (a `frames.csv` row's
    /// `t_s`, a `.oni` frame's timestamp).
    pub t_s: f64,
    pub frame: Result<RgbdFrame, String>,
}

/// A recorded folder's frames, read as they are played.
pub struct SequenceFrames {
    seq: Sequence,
    next: usize,
}

impl SequenceFrames {
    pub fn new(seq: Sequence) -> Self {
        SequenceFrames { seq, next: 0 }
    }
}

impl FrameSupply for SequenceFrames {
    fn next_frame(&mut self) -> Result<Option<SuppliedFrame>, String> {
        let Some(entry) = self.seq.frames.get(self.next) else {
            return Ok(None);
        };
        let (offset_ns, t_s) = (entry.offset_ns, entry.t_s);
        let frame = self.seq.load(self.next).map_err(|e| e.to_string());
        self.next += 1;
        Ok(Some(SuppliedFrame {
            offset_ns,
            t_s,
            frame,
        }))
    }
}

/// A take being played.
pub struct Recording {
    /// The frames, for the perception stage.
    pub frames: Receiver<SensorMsg>,
    /// The camera the take was recorded with.
    pub camera: CameraModel,
    /// How many frames it has, if known before playing.
    pub frame_count: Option<usize>,
    cmds: Sender<Cmd>,
    finished: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
}

/// The loop's handle for pacing a recording: every tick's deadline in
/// lockstep, the first tick's time in real time.
struct RecordingPace {
    cmds: Sender<Cmd>,
    started: bool,
}

impl Pace for RecordingPace {
    fn advance_to(&mut self, t_ns: u64) -> bool {
        self.cmds.send(Cmd::Advance(t_ns)).is_ok()
    }
    fn start_at(&mut self, t_ns: u64) {
        if !self.started {
            self.started = true;
            let _ = self.cmds.send(Cmd::Start(t_ns));
        }
    }
}

/// How long a real-time take waits for the loop's first tick before it
/// starts playing anyway (a player without a loop).
const START_WAIT: Duration = Duration::from_secs(2);

impl Recording {
    /// Opens the sequence in `dir` (its `camera.yaml` and `frames.csv`
    /// checked now; images are read as they are played) and starts playing
    /// it on `clock`.
    pub fn open(
        dir: &Path,
        clock: Arc<dyn Clock>,
        latency_ns: u64,
    ) -> Result<Recording, SequenceError> {
        let seq = Sequence::open(dir)?;
        let camera = seq.camera.clone();
        let frame_count = seq.frames.len();
        Recording::play(
            Box::new(SequenceFrames::new(seq)),
            camera,
            Some(frame_count),
            clock,
            latency_ns,
        )
        .map_err(|source| SequenceError::Io {
            path: dir.to_path_buf(),
            source,
        })
    }

    /// Plays `supply`'s frames, filmed with `camera`, on `clock`: in
    /// lockstep if the clock is simulated, at the recorded pace if not.
    pub fn play(
        supply: Box<dyn FrameSupply>,
        camera: CameraModel,
        frame_count: Option<usize>,
        clock: Arc<dyn Clock>,
        latency_ns: u64,
    ) -> std::io::Result<Recording> {
        let (tx, frames) = channel::bounded::<SensorMsg>(64);
        let (cmds, cmd_rx) = channel::unbounded::<Cmd>();
        let finished = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let lockstep = clock.is_simulated();
        let player = Player {
            supply,
            start_ns: clock.now_ns(),
            clock,
            latency_ns,
            tx,
            finished: finished.clone(),
            stop: stop.clone(),
        };
        let join = std::thread::Builder::new()
            .name("recording".into())
            .spawn(move || {
                if lockstep {
                    player.lockstep(&cmd_rx)
                } else {
                    player.real_time(&cmd_rx)
                }
            })?;
        Ok(Recording {
            frames,
            camera,
            frame_count,
            cmds,
            finished,
            stop,
            join: Some(join),
        })
    }

    /// The loop's pace: lockstep's ticks, or real time's first tick (the
    /// take starts playing with the loop, not when it was opened).
    pub fn pace(&self) -> Option<Box<dyn Pace>> {
        Some(Box::new(RecordingPace {
            cmds: self.cmds.clone(),
            started: false,
        }))
    }

    /// True once the last frame has been sent.
    pub fn finished(&self) -> Arc<AtomicBool> {
        self.finished.clone()
    }
}

impl Drop for Recording {
    fn drop(&mut self) {
        // The player looks at the flag between frames and every 50 ms while
        // it waits; one stuck in a file system call is left behind rather
        // than waited for.
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            crate::clock::join_within(j, Duration::from_secs(3));
        }
    }
}

struct Player {
    supply: Box<dyn FrameSupply>,
    clock: Arc<dyn Clock>,
    start_ns: u64,
    latency_ns: u64,
    tx: Sender<SensorMsg>,
    finished: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
}

/// What the player has next.
enum Next {
    Frame(Observation),
    End,
    Failed(String),
}

impl Player {
    /// The next frame, stamped with its capture and availability.
    fn next(&mut self) -> Next {
        match self.supply.next_frame() {
            Ok(None) => Next::End,
            Err(why) => Next::Failed(why),
            Ok(Some(f)) => {
                // The offset was checked (at most a day): no overflow.
                let capture_ns = self.start_ns.saturating_add(f.offset_ns);
                let available_ns = capture_ns.saturating_add(self.latency_ns);
                Next::Frame(match f.frame {
                    Ok(frame) => Observation::new(capture_ns, available_ns, Some(Arc::new(frame))),
                    Err(e) => {
                        let mut o = Observation::new(capture_ns, available_ns, None);
                        o.frame_error = Some(e);
                        o
                    }
                })
            }
        }
    }

    fn send(&self, msg: SensorMsg) -> bool {
        // The channel is bounded: wait for room, but not past a stop.
        let mut msg = msg;
        loop {
            match self.tx.send_timeout(msg, Duration::from_millis(50)) {
                Ok(()) => return true,
                Err(channel::SendTimeoutError::Timeout(m)) => {
                    if self.stop.load(Ordering::Relaxed) {
                        return false;
                    }
                    msg = m;
                }
                Err(channel::SendTimeoutError::Disconnected(_)) => return false,
            }
        }
    }

    fn lockstep(mut self, cmds: &Receiver<Cmd>) {
        let mut loaded: Option<Observation> = None;
        let mut ended = false;
        loop {
            let t_ns = match cmds.recv_timeout(Duration::from_millis(50)) {
                Ok(Cmd::Advance(t_ns)) => t_ns,
                Ok(Cmd::Start(_)) => continue,
                Err(channel::RecvTimeoutError::Timeout) if !self.stop.load(Ordering::Relaxed) => {
                    continue;
                }
                Err(_) => return,
            };
            while !ended {
                if self.stop.load(Ordering::Relaxed) {
                    return;
                }
                let o = match loaded.take() {
                    Some(o) => o,
                    None => match self.next() {
                        Next::Frame(o) => o,
                        Next::End => {
                            ended = true;
                            break;
                        }
                        Next::Failed(why) => {
                            let _ = self.send(SensorMsg::Failed(why));
                            return;
                        }
                    },
                };
                if o.available_ns > t_ns {
                    loaded = Some(o);
                    break;
                }
                if !self.send(SensorMsg::Observation(Box::new(o))) {
                    return;
                }
            }
            if ended {
                self.finished.store(true, Ordering::Relaxed);
            }
            if !self.send(SensorMsg::Barrier(t_ns)) {
                return;
            }
        }
    }

    fn real_time(mut self, cmds: &Receiver<Cmd>) {
        // Frame 0 is captured when the loop starts ticking.
        let waited = std::time::Instant::now();
        let mut started = None;
        while started.is_none() && waited.elapsed() < START_WAIT {
            match cmds.recv_timeout(Duration::from_millis(50)) {
                Ok(Cmd::Start(t_ns)) => started = Some(t_ns),
                Ok(Cmd::Advance(_)) => {}
                Err(channel::RecvTimeoutError::Timeout) => {
                    if self.stop.load(Ordering::Relaxed) {
                        return;
                    }
                }
                Err(channel::RecvTimeoutError::Disconnected) => break,
            }
        }
        self.start_ns = started.unwrap_or_else(|| self.clock.now_ns());
        loop {
            if self.stop.load(Ordering::Relaxed) {
                return;
            }
            let o = match self.next() {
                Next::Frame(o) => o,
                Next::End => break,
                Next::Failed(why) => {
                    let _ = self.send(SensorMsg::Failed(why));
                    return;
                }
            };
            // Sleep in short steps, so a stop is never kept waiting.
            while self.clock.now_ns() < o.available_ns {
                if self.stop.load(Ordering::Relaxed) {
                    return;
                }
                let left = o.available_ns - self.clock.now_ns().min(o.available_ns);
                std::thread::sleep(Duration::from_nanos(left.min(50_000_000)));
            }
            if !self.send(SensorMsg::Observation(Box::new(o))) {
                return;
            }
        }
        self.finished.store(true, Ordering::Relaxed);
        // Keep the channel open until the recording is dropped.
        while !self.stop.load(Ordering::Relaxed) {
            if let Err(channel::RecvTimeoutError::Disconnected) =
                cmds.recv_timeout(Duration::from_millis(100))
            {
                return;
            }
        }
    }
}
