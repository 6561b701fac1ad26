//! The simulated hardware on its own thread, behind the engine's boundaries.
//!
//! [`spawn`] moves a [`World`] onto a thread that takes joint setpoints (the
//! figure's input) and publishes camera observations at 30 Hz (the camera's
//! output), through crossbeam channels, exactly where the real camera and
//! figure would plug in.
//!
//! Two pacings, chosen by the injected clock:
//! - real time: the thread steps the world to the wall clock every
//!   millisecond and publishes frames when their time comes;
//! - simulated (lockstep): the control loop asks the thread to advance to
//!   each tick's deadline ([`WorldCmd::AdvanceTo`]); the thread steps,
//!   publishes what the camera saw meanwhile, then a [`SensorMsg::Barrier`].
//!   The loop waits for the barrier, so a run depends only on its seed.
//!
//! Each observation carries its capture time and the time it becomes
//! available to the engine (capture plus the camera's latency).

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{self, Receiver, Sender};

use nalgebra::Vector3;

use crate::figure::Pose;
use crate::perception::{BallDetection, RgbdFrame};
use crate::runtime::clock::Clock;

use super::camera::SimCamera;
use super::world::{World, WorldEvent, WorldSnapshot};

/// When the camera takes frames and how late they arrive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraTiming {
    pub rate_hz: u64,
    /// Offset of the first frame from time zero (the camera and the control
    /// loop are not synchronised).
    pub phase_ns: u64,
    /// From exposure to the frame being available to the engine.
    pub latency_ns: u64,
}

impl Default for CameraTiming {
    /// 30 Hz, 11 ms out of phase with the control loop, 33 ms latency
    /// (one frame; docs/SIMULATION.md).
    fn default() -> Self {
        CameraTiming {
            rate_hz: 30,
            phase_ns: 11_000_000,
            latency_ns: 33_000_000,
        }
    }
}

impl CameraTiming {
    fn frame_time_ns(&self, k: u64) -> u64 {
        self.phase_ns + crate::runtime::clock::deadline_ns(k, self.rate_hz)
    }
}

/// What the camera saw at one instant, and what perception made of it.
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
    /// Per ball of `truth`: the fraction of it the camera could see (empty
    /// without a camera).
    pub ball_visible: Vec<f64>,
    /// Ground truth at the capture time (for reports and experiments; the
    /// show never sees it).
    pub truth: WorldSnapshot,
    /// What happened in the world since the previous observation (ground
    /// truth, for reports and experiments).
    pub events: Vec<WorldEvent>,
}

/// From the world thread to the engine.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorMsg {
    Observation(Box<Observation>),
    /// Lockstep: everything up to this time has been sent.
    Barrier(u64),
}

/// From the engine to the world thread (and on, to perception).
#[derive(Debug, Clone, PartialEq)]
pub enum WorldCmd {
    Setpoints(Pose),
    /// Lockstep: step the world to this time, then send a barrier.
    AdvanceTo(u64),
    Stop,
}

/// The engine's end of the simulated hardware.
pub struct SimHandle {
    pub cmds: Sender<WorldCmd>,
    pub sensors: Receiver<SensorMsg>,
    join: JoinHandle<World>,
}

impl SimHandle {
    /// Stops the thread and returns the world as it ended.
    pub fn stop(self) -> World {
        let _ = self.cmds.send(WorldCmd::Stop);
        match self.join.join() {
            Ok(world) => world,
            Err(panic) => std::panic::resume_unwind(panic),
        }
    }
}

/// Starts the world thread. With a `camera`, every observation carries a
/// rendered RGB-D frame.
pub fn spawn(
    world: World,
    clock: Arc<dyn Clock>,
    timing: CameraTiming,
    camera: Option<SimCamera>,
) -> SimHandle {
    let (cmd_tx, cmd_rx) = channel::unbounded::<WorldCmd>();
    let (sensor_tx, sensor_rx) = channel::unbounded::<SensorMsg>();
    let join = std::thread::Builder::new()
        .name("sim-world".into())
        .spawn(move || {
            let mut runner = Runner {
                world,
                timing,
                camera,
                next_frame: 0,
                tx: sensor_tx,
            };
            if clock.is_simulated() {
                runner.lockstep(&cmd_rx);
            } else {
                runner.real_time(&cmd_rx, clock.as_ref());
            }
            runner.world
        })
        .expect("spawning the world thread");
    SimHandle {
        cmds: cmd_tx,
        sensors: sensor_rx,
        join,
    }
}

struct Runner {
    world: World,
    timing: CameraTiming,
    camera: Option<SimCamera>,
    next_frame: u64,
    tx: Sender<SensorMsg>,
}

impl Runner {
    fn lockstep(&mut self, cmds: &Receiver<WorldCmd>) {
        for cmd in cmds {
            match cmd {
                WorldCmd::Setpoints(pose) => self.world.command(&pose),
                WorldCmd::AdvanceTo(t_ns) => {
                    self.advance(t_ns);
                    if self.tx.send(SensorMsg::Barrier(t_ns)).is_err() {
                        return;
                    }
                }
                WorldCmd::Stop => return,
            }
        }
    }

    fn real_time(&mut self, cmds: &Receiver<WorldCmd>, clock: &dyn Clock) {
        loop {
            loop {
                match cmds.try_recv() {
                    Ok(WorldCmd::Setpoints(pose)) => self.world.command(&pose),
                    Ok(WorldCmd::AdvanceTo(_)) => {}
                    Ok(WorldCmd::Stop) | Err(channel::TryRecvError::Disconnected) => return,
                    Err(channel::TryRecvError::Empty) => break,
                }
            }
            self.advance(clock.now_ns());
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    /// Steps the world to `t_ns`, publishing every frame taken on the way.
    fn advance(&mut self, t_ns: u64) {
        loop {
            let frame_ns = self.timing.frame_time_ns(self.next_frame);
            if frame_ns > t_ns {
                break;
            }
            self.world.advance_to(frame_ns);
            let truth = self.world.snapshot();
            let rendered = self
                .camera
                .as_mut()
                .map(|c| c.render(&truth, self.world.figure()));
            let (frame, ball_visible) = match rendered {
                Some(r) => (Some(Arc::new(r.frame)), r.ball_visible),
                None => (None, Vec::new()),
            };
            let obs = Observation {
                capture_ns: self.world.t_ns(),
                available_ns: self.world.t_ns() + self.timing.latency_ns,
                frame,
                ball_visible,
                balls: Vec::new(),
                head_m: None,
                frame_error: None,
                truth,
                events: self.world.drain_events(),
            };
            self.next_frame += 1;
            if self.tx.send(SensorMsg::Observation(Box::new(obs))).is_err() {
                return;
            }
        }
        self.world.advance_to(t_ns);
    }
}
