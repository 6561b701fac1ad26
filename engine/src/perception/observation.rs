//! What a sensor source and the perception stage hand the control loop.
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
//! that everything up to a time has been sent. A source that can be paced
//! (simulated, or a recording played in lockstep) gives a [`Pace`], which
//! the loop tells to advance to each deadline. The loop's end of the
//! channel is `runtime::ChannelSensors`: the types live here, below the
//! loop, so that cameras and perception never name the loop.

use std::sync::Arc;

use nalgebra::Vector3;

use super::{BallDetection, RgbdFrame};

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

/// A source that can be told to advance (lockstep): it then sends what it
/// captured up to that time, and a barrier.
pub trait Pace: Send {
    /// Asks the source to advance to `t_ns`; false if it is gone.
    fn advance_to(&mut self, t_ns: u64) -> bool;
    /// Real time: the loop's sensing began at `t_ns` on the clock (called
    /// on every tick; a recorded take starts playing at the first).
    fn start_at(&mut self, _t_ns: u64) {}
}
