//! The perception stage: its own thread between the camera and the loop.
//!
//! [`spawn`] starts a thread that takes observations carrying RGB-D frames
//! (from the simulated camera, a recorded sequence or a live camera), runs
//! the ball pipeline on every frame with the active colours, keeps (or
//! drops) the guest's head the source reported, drops the images and passes
//! the observation on. Barriers
//! pass through in order, so in lockstep the control loop still waits for
//! everything up to its deadline, perception included.
//!
//! The active colour mask is switched through [`PerceptionCmd`]; a switch
//! applies from the next frame the stage takes (in lockstep: from the first
//! frame captured after the tick that asked for it).

use std::thread::JoinHandle;
use std::time::Instant;

use crossbeam::channel::{self, Receiver, Sender};

use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

use super::RgbdFrame;
use crate::perception::observation::SensorMsg;
use crate::stats::LogHistogram;

use super::BallDetector;
use super::head::{FaceHead, choose_head};
use super::people::Person;

/// Requests to the perception stage.
#[derive(Debug, Clone, PartialEq)]
pub enum PerceptionCmd {
    /// Look only for these colours from now on.
    SetColors(Vec<String>),
    /// Pass each frame's images on to the loop with its findings (a take
    /// that records the camera), or drop them once used (the default).
    KeepFrames(bool),
}

/// Where the guest's head comes from.
pub enum HeadSource {
    /// The source's own head tracker, if it has one (the simulated camera
    /// reports the guest's head with each frame).
    Source,
    /// OpenCV's face detector on every `every`-th frame, the head held
    /// between detections (a real camera: [`super::head`]). `threaded`: on a
    /// thread of its own, so the ball pipeline never waits behind it (real
    /// time); otherwise inline, so a lockstep replay sees the same head
    /// every time.
    Faces {
        detector: Box<super::head::HeadDetector>,
        camera: Box<super::CameraModel>,
        every: u32,
        threaded: bool,
    },
    /// Nowhere: the head is unknown.
    None,
}

/// How the stage went.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageStats {
    pub frames: u64,
    pub bad_frames: u64,
    /// Per-frame processing times, microseconds, of frames where every
    /// active colour was found in its tracking window...
    pub tracking_us: LogHistogram,
    /// ...and of frames that needed a full-frame search.
    pub search_us: LogHistogram,
}

/// The guest's head as the stage (and `skyshow perceive`) finds it:
/// people in depth on every frame, and the face detector on its turns,
/// inline or on a thread of its own that takes at most one frame at a time;
/// each face search's time is kept.
pub enum Faces {
    Inline {
        detector: Box<super::head::HeadDetector>,
        camera: Box<super::CameraModel>,
        face: Option<FaceHead>,
        last: Option<Vector3<f64>>,
        detect_ms: LogHistogram,
    },
    Threaded {
        /// Frames (with the people in them) to the detector's thread (one
        /// at a time: a frame that arrives while it is busy is skipped).
        frames: Sender<(Arc<RgbdFrame>, Vec<Person>)>,
        face: Arc<Mutex<Option<FaceHead>>>,
        last: Option<Vector3<f64>>,
        detect_ms: Arc<Mutex<LogHistogram>>,
    },
}

impl Faces {
    /// Each face search's time so far, milliseconds.
    pub fn detect_ms(&self) -> LogHistogram {
        match self {
            Faces::Inline { detect_ms, .. } => detect_ms.clone(),
            Faces::Threaded { detect_ms, .. } => {
                detect_ms.lock().unwrap_or_else(|p| p.into_inner()).clone()
            }
        }
    }

    pub fn start(
        detector: Box<super::head::HeadDetector>,
        camera: Box<super::CameraModel>,
        threaded: bool,
    ) -> Faces {
        if !threaded {
            return Faces::Inline {
                detector,
                camera,
                face: None,
                last: None,
                detect_ms: LogHistogram::new(),
            };
        }
        let (frames, rx) = channel::bounded::<(Arc<RgbdFrame>, Vec<Person>)>(1);
        let face = Arc::new(Mutex::new(None));
        let detect_ms = Arc::new(Mutex::new(LogHistogram::new()));
        let (slot, times) = (face.clone(), detect_ms.clone());
        let mut detector = detector;
        let spawned = std::thread::Builder::new()
            .name("faces".into())
            .spawn(move || {
                for (frame, people) in rx {
                    let start = Instant::now();
                    // A frame the detector cannot read has no face; the
                    // ball search reports why.
                    let found = detector.detect(&frame, &camera, &people).ok().flatten();
                    *slot.lock().unwrap_or_else(|p| p.into_inner()) = found;
                    times
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .record(start.elapsed().as_secs_f64() * 1e3);
                }
            });
        if spawned.is_err() {
            // No thread to be had: heads from depth alone.
            let (dead, _) = channel::bounded(1);
            return Faces::Threaded {
                frames: dead,
                face,
                last: None,
                detect_ms,
            };
        }
        Faces::Threaded {
            frames,
            face,
            last: None,
            detect_ms,
        }
    }

    /// The guest's head in `frame`: from `people` (found in it, in depth),
    /// confirmed by the latest face; the face detector looks at the frame
    /// if `look`.
    pub fn head(
        &mut self,
        frame: &Arc<RgbdFrame>,
        people: &[Person],
        look: bool,
    ) -> Option<Vector3<f64>> {
        let (face, last) = match self {
            Faces::Inline {
                detector,
                camera,
                face,
                last,
                detect_ms,
            } => {
                if look {
                    let start = Instant::now();
                    *face = detector.detect(frame, camera, people).ok().flatten();
                    detect_ms.record(start.elapsed().as_secs_f64() * 1e3);
                }
                (*face, last)
            }
            Faces::Threaded {
                frames, face, last, ..
            } => {
                if look {
                    let _ = frames.try_send((frame.clone(), people.to_vec()));
                }
                (*face.lock().unwrap_or_else(|p| p.into_inner()), last)
            }
        };
        let head = choose_head(people, face.as_ref(), *last);
        *last = head;
        head
    }
}

/// The loop's end of the stage.
pub struct PerceptionStage {
    pub rx: Receiver<SensorMsg>,
    pub cmds: Sender<PerceptionCmd>,
    join: JoinHandle<StageStats>,
}

impl PerceptionStage {
    /// Waits for the stage to end (its input closed) and returns its stats.
    pub fn join(self) -> StageStats {
        drop(self.cmds);
        drop(self.rx);
        match self.join.join() {
            Ok(stats) => stats,
            Err(panic) => std::panic::resume_unwind(panic),
        }
    }
}

/// Frames between two looks for the colours not looked for (1 s at 30 Hz).
const OTHER_COLORS_EVERY: u32 = 30;

/// The colours the pipeline knows, not among `active`, with a ball of them
/// in `frame` (a full-frame search each: about 0.9 ms a colour).
fn other_colors(detector: &mut BallDetector, frame: &RgbdFrame, active: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for name in detector.config.color_names() {
        if active.contains(&name) {
            continue;
        }
        if let Ok(Some(_)) = detector.detect_full_frame(frame, &name) {
            out.push(name);
        }
    }
    out
}

/// Starts the stage on `input`, looking for `colors`.
pub fn spawn(
    mut detector: BallDetector,
    head: HeadSource,
    input: Receiver<SensorMsg>,
    colors: Vec<String>,
) -> PerceptionStage {
    let mut faces = None;
    let mut every_frames = 1;
    let head = match head {
        HeadSource::Faces {
            detector,
            camera,
            every,
            threaded,
        } => {
            faces = Some(Faces::start(detector, camera, threaded));
            every_frames = every.max(1);
            HeadSource::Source
        }
        other => other,
    };
    let (tx, rx) = channel::unbounded::<SensorMsg>();
    let (cmd_tx, cmd_rx) = channel::unbounded::<PerceptionCmd>();
    let join = std::thread::Builder::new()
        .name("perception".into())
        .spawn(move || {
            let mut colors = colors;
            let mut keep_frames = false;
            let mut stats = StageStats::default();
            let mut frame_k: u32 = 0;
            let mut frame_n: u32 = 0;
            for msg in input {
                let msg = match msg {
                    SensorMsg::Observation(mut o) => {
                        while let Ok(cmd) = cmd_rx.try_recv() {
                            match cmd {
                                PerceptionCmd::SetColors(c) => colors = c,
                                PerceptionCmd::KeepFrames(k) => keep_frames = k,
                            }
                        }
                        if let Some(frame) = o.frame.take() {
                            let start = Instant::now();
                            match detector.detect(&frame, &colors) {
                                Ok(balls) => o.balls = balls,
                                Err(e) => {
                                    stats.bad_frames += 1;
                                    o.frame_error = Some(e.to_string());
                                }
                            }
                            // The head after the balls: the background has
                            // taken this frame's depth.
                            if let Some(faces) = faces.as_mut() {
                                let people = detector.people(&frame);
                                o.head_m = faces.head(
                                    &frame,
                                    &people,
                                    frame_k.is_multiple_of(every_frames),
                                );
                                frame_k = frame_k.wrapping_add(1);
                            }
                            // Once a second, the colours not looked for: a
                            // show looking for the wrong ones can be told.
                            if o.frame_error.is_none() && frame_n.is_multiple_of(OTHER_COLORS_EVERY)
                            {
                                o.other_colors = other_colors(&mut detector, &frame, &colors);
                            }
                            frame_n = frame_n.wrapping_add(1);
                            stats.frames += 1;
                            let us = start.elapsed().as_secs_f64() * 1e6;
                            if keep_frames {
                                o.frame = Some(frame);
                            }
                            if detector.last_full_searches == 0 {
                                stats.tracking_us.record(us);
                            } else {
                                stats.search_us.record(us);
                            }
                        }
                        if let HeadSource::None = head {
                            o.head_m = None;
                        }
                        SensorMsg::Observation(o)
                    }
                    barrier => barrier,
                };
                if tx.send(msg).is_err() {
                    break;
                }
            }
            stats
        })
        .expect("spawning the perception thread");
    PerceptionStage {
        rx,
        cmds: cmd_tx,
        join,
    }
}
