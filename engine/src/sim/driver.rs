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
//! available to the engine (capture plus the camera's latency): the
//! engine's own [`Observation`], nothing from the simulator in it. The
//! ground truth of each frame (the world's state, what happened since the
//! last frame, how much of each ball the camera could see) goes out on a
//! tap of its own, [`SimHandle::truth`], for reports and experiments; the
//! loop and the show never see it.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{self, Receiver, Sender};

use crate::clock::Clock;
use crate::figure::Pose;
use crate::perception::observation::{Observation, SensorMsg};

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
        self.phase_ns + crate::clock::deadline_ns(k, self.rate_hz)
    }
}

/// The simulator's ground truth of one camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub capture_ns: u64,
    /// The world at the capture time.
    pub snapshot: WorldSnapshot,
    /// Per ball of `snapshot`: the fraction of it the camera could see
    /// (empty without a camera).
    pub ball_visible: Vec<f64>,
    /// What happened in the world since the previous frame.
    pub events: Vec<WorldEvent>,
}

impl Truth {
    /// This frame's truth as JSON, for a take's `/sim/truth` (`t_ns`: the
    /// capture in engine time), with the walkers' heads under `people`.
    pub fn to_json(&self, t_ns: u64) -> serde_json::Value {
        let t = self;
        let balls: Vec<serde_json::Value> = t
            .snapshot
            .balls
            .iter()
            .map(|b| {
                serde_json::json!({
                    "id": b.id,
                    "color": b.color,
                    "pos_m": [b.pos_m.x, b.pos_m.y, b.pos_m.z],
                    "vel_mps": [b.vel_mps.x, b.vel_mps.y, b.vel_mps.z],
                    "in_figure_hand": b.in_figure_hand,
                    "in_guest_hand": b.in_guest_hand,
                })
            })
            .collect();
        let mut json = serde_json::json!({
            "capture_ns": t_ns,
            "balls": balls,
            "visible": t.ball_visible,
            "events": t.events.iter().map(|e| format!("{e:?}")).collect::<Vec<_>>(),
        });
        // The people walking through the room (none in the studio, whose
        // takes read as they always did).
        if !t.snapshot.people.is_empty() {
            json["people"] = t
                .snapshot
                .people
                .iter()
                .map(|p| {
                    serde_json::json!({
                        "name": p.name,
                        "head_m": [p.head_m.x, p.head_m.y, p.head_m.z],
                    })
                })
                .collect();
        }
        json
    }
}

/// A reader of the truth tap that hands out each frame's truth when the
/// engine has seen that frame: [`TruthQueue::up_to`] the capture time of
/// the latest observation a controller got. Reports then line up with what
/// the show knew at the time (the truth itself arrives a frame's latency
/// earlier).
pub struct TruthQueue {
    rx: Receiver<Truth>,
    pending: std::collections::VecDeque<Truth>,
}

impl TruthQueue {
    pub fn new(rx: Receiver<Truth>) -> Self {
        TruthQueue {
            rx,
            pending: Default::default(),
        }
    }

    /// Every frame's truth captured at or before `capture_ns`, oldest first.
    pub fn up_to(&mut self, capture_ns: u64) -> Vec<Truth> {
        while let Ok(t) = self.rx.try_recv() {
            self.pending.push_back(t);
        }
        let n = self
            .pending
            .iter()
            .take_while(|t| t.capture_ns <= capture_ns)
            .count();
        self.pending.drain(..n).collect()
    }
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
    /// The ground-truth tap: one [`Truth`] per frame, sent before the
    /// frame's observation (None if the caller gave its own sender).
    pub truth: Option<Receiver<Truth>>,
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
/// rendered RGB-D frame. The ground truth goes to `tap` if given, else to
/// [`SimHandle::truth`].
pub fn spawn(
    world: World,
    clock: Arc<dyn Clock>,
    timing: CameraTiming,
    camera: Option<SimCamera>,
    tap: Option<Sender<Truth>>,
) -> SimHandle {
    let (cmd_tx, cmd_rx) = channel::unbounded::<WorldCmd>();
    let (sensor_tx, sensor_rx) = channel::unbounded::<SensorMsg>();
    let (truth_tx, truth_rx) = match tap {
        Some(t) => (t, None),
        None => {
            let (t, r) = channel::unbounded::<Truth>();
            (t, Some(r))
        }
    };
    let join = std::thread::Builder::new()
        .name("sim-world".into())
        .spawn(move || {
            let mut runner = Runner {
                world,
                timing,
                camera,
                next_frame: 0,
                tx: sensor_tx,
                truth: truth_tx,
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
        truth: truth_rx,
        join,
    }
}

struct Runner {
    world: World,
    timing: CameraTiming,
    camera: Option<SimCamera>,
    next_frame: u64,
    tx: Sender<SensorMsg>,
    truth: Sender<Truth>,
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
            let capture_ns = self.world.t_ns();
            let mut obs = Observation::new(capture_ns, capture_ns + self.timing.latency_ns, frame);
            // The simulated camera's head tracker reports the guest's head
            // (real images go through a face detector instead).
            if obs.frame.is_some() {
                obs.head_m = Some(truth.guest_head_m);
            }
            // The truth first: a tap reader has it by the time the frame's
            // observation (and the lockstep barrier) arrives.
            let _ = self.truth.send(Truth {
                capture_ns,
                snapshot: truth,
                ball_visible,
                events: self.world.drain_events(),
            });
            self.next_frame += 1;
            if self.tx.send(SensorMsg::Observation(Box::new(obs))).is_err() {
                return;
            }
        }
        self.world.advance_to(t_ns);
    }
}
