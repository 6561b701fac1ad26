//! The camera boundary: what a sensor source hands the loop.
//!
//! An [`Observation`] is one camera frame as the engine sees it: when it was
//! captured and when it became available (capture plus the source's
//! latency), the RGB-D images until the perception stage has used them, the
//! balls and the guest's head found in it, and why it could not be used, if
//! it could not. Nothing in it comes from a simulator: ground truth, where
//! there is any, travels on the simulator's own tap (`sim::driver::Truth`).
//!
//! Sources run on their own threads and send [`SensorMsg`]s through a
//! channel: observations, and in lockstep [`SensorMsg::Barrier`]s saying
//! that everything up to a time has been sent. [`ChannelSensors`] is the
//! loop's end of such a channel for any source (the simulated camera, a
//! recorded sequence, a live camera), through the perception stage; a
//! source that can be paced (simulated, or a recording played in lockstep)
//! gives a [`Pace`], which the loop tells to advance to each deadline.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, TryRecvError};
use nalgebra::Vector3;

use crate::perception::stage::PerceptionCmd;
use crate::perception::{BallDetection, RgbdFrame};

use super::{RuntimeError, StopFlag};

/// One camera frame, as the engine sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub capture_ns: u64,
    pub available_ns: u64,
    /// The image pair (dropped by the perception stage once used).
    pub frame: Option<Arc<RgbdFrame>>,
    /// Balls found by the perception stage, world frame.
    pub balls: Vec<BallDetection>,
    /// The guest's head, world frame, if known.
    pub head_m: Option<Vector3<f64>>,
    /// Why the frame could not be used, if it could not.
    pub frame_error: Option<String>,
    /// Colours of balls in view that perception was not looking for
    /// (looked for once a second; empty between).
    pub other_colors: Vec<String>,
}

impl Observation {
    /// An observation with nothing found yet.
    pub fn new(capture_ns: u64, available_ns: u64, frame: Option<Arc<RgbdFrame>>) -> Self {
        Observation {
            capture_ns,
            available_ns,
            frame,
            balls: Vec::new(),
            head_m: None,
            frame_error: None,
            other_colors: Vec::new(),
        }
    }
}

/// From a sensor source (through the perception stage) to the loop.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorMsg {
    Observation(Box<Observation>),
    /// Lockstep: everything up to this time has been sent.
    Barrier(u64),
    /// The source cannot go on, and why (a frame time that breaks the
    /// rule, a camera reader that crashed): the loop ends the run through
    /// the e-stop with this reason.
    Failed(String),
}

/// Where observations come from.
pub trait SensorSource: Send {
    /// Appends every observation received by `now_ns`. In lockstep, first
    /// lets the source advance to `now_ns` and waits until it has (for at
    /// most [`LOCKSTEP_WAIT_MAX`], and no longer once `stop` is requested).
    fn collect(
        &mut self,
        now_ns: u64,
        lockstep: bool,
        stop: &StopFlag,
        out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError>;
    /// Looks only for balls of these colours from the next frame on.
    fn set_active_colors(&mut self, colors: &[String]);
    /// Hands each frame's images to the loop with the observation (for a
    /// take that records the camera); sources without images ignore it.
    fn keep_frames(&mut self, _keep: bool) {}
}

/// The longest a lockstep tick waits for the sensors before the run is
/// declared stalled (wall time).
pub const LOCKSTEP_WAIT_MAX: Duration = Duration::from_secs(20);

/// A source that can be told to advance (lockstep): it then sends what it
/// captured up to that time, and a barrier.
pub trait Pace: Send {
    /// Asks the source to advance to `t_ns`; false if it is gone.
    fn advance_to(&mut self, t_ns: u64) -> bool;
    /// Real time: the loop's sensing began at `t_ns` on the clock (called
    /// on every tick; a recorded take starts playing at the first).
    fn start_at(&mut self, _t_ns: u64) {}
}

/// The loop's end of a source's channel (usually through the perception
/// stage), with the source's [`Pace`] if it has one.
pub struct ChannelSensors {
    pub rx: Receiver<SensorMsg>,
    pub pace: Option<Box<dyn Pace>>,
    /// Where colour switches go (the perception stage), if anywhere.
    pub perception: Option<Sender<PerceptionCmd>>,
}

impl SensorSource for ChannelSensors {
    fn set_active_colors(&mut self, colors: &[String]) {
        if let Some(p) = &self.perception {
            let _ = p.send(PerceptionCmd::SetColors(colors.to_vec()));
        }
    }

    fn keep_frames(&mut self, keep: bool) {
        if let Some(p) = &self.perception {
            let _ = p.send(PerceptionCmd::KeepFrames(keep));
        }
    }

    fn collect(
        &mut self,
        now_ns: u64,
        lockstep: bool,
        stop: &StopFlag,
        out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError> {
        if let (false, Some(pace)) = (lockstep, self.pace.as_mut()) {
            pace.start_at(now_ns);
        }
        if let (true, Some(pace)) = (lockstep, self.pace.as_mut()) {
            if !pace.advance_to(now_ns) {
                return Err(RuntimeError::SensorsGone);
            }
            let started = Instant::now();
            loop {
                match self.rx.recv_timeout(Duration::from_millis(50)) {
                    Ok(SensorMsg::Observation(o)) => out.push(*o),
                    Ok(SensorMsg::Barrier(t)) if t >= now_ns => return Ok(()),
                    Ok(SensorMsg::Barrier(_)) => {}
                    Ok(SensorMsg::Failed(why)) => return Err(RuntimeError::SensorsFailed(why)),
                    Err(RecvTimeoutError::Disconnected) => return Err(RuntimeError::SensorsGone),
                    Err(RecvTimeoutError::Timeout) => {}
                }
                // Looked at after every message too: a source that never
                // stops sending (thousands of frames due at once) must not
                // keep a stop or the stall limit waiting.
                if stop.requested() {
                    return Ok(());
                }
                if started.elapsed() > LOCKSTEP_WAIT_MAX {
                    return Err(RuntimeError::SensorsStalled(
                        started.elapsed().as_secs_f64(),
                    ));
                }
            }
        }
        // What is waiting now, and no more: a source that keeps sending
        // cannot keep the tick here.
        for _ in 0..self.rx.len().max(1) {
            match self.rx.try_recv() {
                Ok(SensorMsg::Observation(o)) => out.push(*o),
                Ok(SensorMsg::Barrier(_)) => {}
                Ok(SensorMsg::Failed(why)) => return Err(RuntimeError::SensorsFailed(why)),
                Err(TryRecvError::Empty) => return Ok(()),
                Err(TryRecvError::Disconnected) => return Err(RuntimeError::SensorsGone),
            }
        }
        Ok(())
    }
}

/// A source that sees nothing (behaviour scenarios, tools without a camera).
#[derive(Debug, Default)]
pub struct NoSensors;

impl SensorSource for NoSensors {
    fn collect(
        &mut self,
        _now_ns: u64,
        _lockstep: bool,
        _stop: &StopFlag,
        _out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError> {
        Ok(())
    }
    fn set_active_colors(&mut self, _colors: &[String]) {}
}
