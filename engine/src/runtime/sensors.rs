//! The camera boundary, the loop's side: where observations come from.
//!
//! A [`SensorSource`] hands the loop every observation received by a tick's
//! time. [`ChannelSensors`] is the loop's end of a source's channel for any
//! source (the simulated camera, a recorded sequence, a live camera),
//! through the perception stage; the messages themselves
//! ([`Observation`], [`SensorMsg`], [`Pace`]) are perception's
//! (`perception/observation.rs`).

use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, TryRecvError};

use crate::perception::observation::{Observation, Pace, SensorMsg};
use crate::perception::stage::PerceptionCmd;

use super::{RuntimeError, StopFlag};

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
