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

use crate::runtime::SensorMsg;
use crate::stats::LogHistogram;

use super::BallDetector;

/// Requests to the perception stage.
#[derive(Debug, Clone, PartialEq)]
pub enum PerceptionCmd {
    /// Look only for these colours from now on.
    SetColors(Vec<String>),
}

/// Where the guest's head comes from.
pub enum HeadSource {
    /// The source's own head tracker, if it has one (the simulated camera
    /// reports the guest's head with each frame).
    Source,
    /// OpenCV's face detector on every `every`-th frame, the head held
    /// between detections (a real camera: [`super::head`]).
    Faces {
        detector: Box<super::head::HeadDetector>,
        camera: Box<super::CameraModel>,
        every: u32,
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

/// Starts the stage on `input`, looking for `colors`.
pub fn spawn(
    mut detector: BallDetector,
    mut head: HeadSource,
    input: Receiver<SensorMsg>,
    colors: Vec<String>,
) -> PerceptionStage {
    let (tx, rx) = channel::unbounded::<SensorMsg>();
    let (cmd_tx, cmd_rx) = channel::unbounded::<PerceptionCmd>();
    let join = std::thread::Builder::new()
        .name("perception".into())
        .spawn(move || {
            let mut colors = colors;
            let mut stats = StageStats::default();
            let mut frame_k: u32 = 0;
            let mut last_head = None;
            for msg in input {
                let msg = match msg {
                    SensorMsg::Observation(mut o) => {
                        while let Ok(PerceptionCmd::SetColors(c)) = cmd_rx.try_recv() {
                            colors = c;
                        }
                        if let (
                            Some(frame),
                            HeadSource::Faces {
                                detector,
                                camera,
                                every,
                            },
                        ) = (&o.frame, &mut head)
                        {
                            if frame_k % (*every).max(1) == 0 {
                                // A frame the face detector cannot read has
                                // no head; the ball search reports why.
                                last_head = detector.detect(frame, camera).ok().flatten();
                            }
                            frame_k = frame_k.wrapping_add(1);
                            o.head_m = last_head;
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
                            stats.frames += 1;
                            let us = start.elapsed().as_secs_f64() * 1e6;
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
