//! The runtime: the one 30 Hz control loop, its clock, its inputs and its stop.
//!
//! [`ControlLoop::run`] is the loop. Each tick it sleeps to its deadline on
//! the injected [`Clock`], collects the observations that have become
//! available ([`SensorSource`]), asks the [`Controller`] (the show and
//! everything it drives) for the desired pose, passes it through the safety
//! [`Envelope`] and sends the result to the [`FigureOutput`]. Deadlines are
//! computed from the tick count in integer nanoseconds, so the loop never
//! drifts; a tick that finishes after the next deadline is an overrun: it is
//! counted, and the loop skips to the next deadline still ahead rather than
//! bursting to catch up.
//!
//! An e-stop (Ctrl-C, SIGTERM, or [`StopFlag::request`]) switches the loop to
//! easing the figure to its rest pose as fast as the envelope allows (within
//! a second for Sky), then flushes every output and returns.

pub mod clock;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crossbeam::channel::{Receiver, Sender};

use crate::envelope::{ClampCounts, Envelope, SafePose};
use crate::figure::{Figure, Pose};
use crate::output::{FigureOutput, OutputError};
use crate::perception::stage::PerceptionCmd;
use crate::sim::driver::{Observation, SensorMsg, WorldCmd};

pub use clock::{Clock, RealClock, SimClock, deadline_ns};

/// Errors that end a run.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("the camera's source stopped")]
    SensorsGone,
    #[error("cannot install the signal handler: {0}")]
    Signal(std::io::Error),
}

/// Where observations come from.
pub trait SensorSource: Send {
    /// Appends every observation received by `now_ns`. In lockstep, first
    /// lets the source advance to `now_ns` and waits until it has.
    fn collect(
        &mut self,
        now_ns: u64,
        lockstep: bool,
        out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError>;
    /// Looks only for balls of these colours from the next frame on.
    fn set_active_colors(&mut self, colors: &[String]);
}

/// The simulated camera's observations, through the perception stage (and
/// the world's lockstep control).
pub struct SimSensors {
    pub cmds: Sender<WorldCmd>,
    pub rx: Receiver<SensorMsg>,
    pub perception: Option<Sender<PerceptionCmd>>,
}

impl SensorSource for SimSensors {
    fn set_active_colors(&mut self, colors: &[String]) {
        if let Some(p) = &self.perception {
            let _ = p.send(PerceptionCmd::SetColors(colors.to_vec()));
        }
    }

    fn collect(
        &mut self,
        now_ns: u64,
        lockstep: bool,
        out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError> {
        if lockstep {
            self.cmds
                .send(WorldCmd::AdvanceTo(now_ns))
                .map_err(|_| RuntimeError::SensorsGone)?;
            loop {
                match self.rx.recv().map_err(|_| RuntimeError::SensorsGone)? {
                    SensorMsg::Observation(o) => out.push(*o),
                    SensorMsg::Barrier(t) if t >= now_ns => return Ok(()),
                    SensorMsg::Barrier(_) => {}
                }
            }
        }
        while let Ok(msg) = self.rx.try_recv() {
            if let SensorMsg::Observation(o) = msg {
                out.push(*o);
            }
        }
        Ok(())
    }
}

/// What the controller gets each tick.
pub struct TickInput<'a> {
    pub tick: u64,
    pub t_ns: u64,
    /// Observations that became available since the last tick, oldest first.
    pub new: &'a [Observation],
    /// The pose the envelope let through last tick.
    pub commanded: &'a SafePose,
}

/// What the controller asks for this tick.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// The desired pose (any values: the envelope makes them safe).
    pub pose: Pose,
    /// Switch perception to these ball colours (juggling, paper II-H).
    pub active_colors: Option<Vec<String>>,
}

impl From<Pose> for TickOutput {
    fn from(pose: Pose) -> Self {
        TickOutput {
            pose,
            active_colors: None,
        }
    }
}

/// Everything between the camera and the envelope: the show.
pub trait Controller {
    /// What the figure should do this tick.
    fn tick(&mut self, input: &TickInput) -> TickOutput;
    /// True when the controller has nothing more to do (the run may end).
    fn done(&self) -> bool {
        false
    }
}

/// Requests an e-stop from anywhere (a signal handler, a test, the console).
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    pub fn new() -> Self {
        StopFlag::default()
    }
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
    /// Sets the flag on SIGINT (Ctrl-C) and SIGTERM.
    pub fn install_signal_handlers(&self) -> Result<(), RuntimeError> {
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, self.0.clone()).map_err(RuntimeError::Signal)?;
        }
        Ok(())
    }
}

/// How long to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Stop after this many ticks (None: until stopped or done).
    pub max_ticks: Option<u64>,
    /// Give up easing to rest after this long (the figure is then stopped
    /// wherever the envelope has brought it).
    pub estop_timeout_ns: u64,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            max_ticks: None,
            estop_timeout_ns: 2_000_000_000,
        }
    }
}

/// How a run went.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub ticks: u64,
    pub overruns: u64,
    /// The latest any tick started after its deadline.
    pub max_late_ns: u64,
    /// Set if the run ended by an e-stop: how long easing to rest took, and
    /// whether the figure got there.
    pub estop: Option<EstopReport>,
    pub clamps: ClampCounts,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstopReport {
    pub requested_ns: u64,
    pub settle_ns: u64,
    pub reached_rest: bool,
}

/// The control loop and the stages it calls.
pub struct ControlLoop<'a> {
    pub clock: Arc<dyn Clock>,
    pub figure: Arc<Figure>,
    pub sensors: &'a mut dyn SensorSource,
    pub controller: &'a mut dyn Controller,
    pub envelope: Envelope,
    pub output: &'a mut dyn FigureOutput,
    pub stop: StopFlag,
    pub config: LoopConfig,
}

impl ControlLoop<'_> {
    /// This is the loop: one iteration per control tick, at the figure's rate.
    pub fn run(&mut self) -> Result<RunReport, RuntimeError> {
        let rate_hz = self.figure.control_rate_hz.round() as u64;
        let lockstep = self.clock.is_simulated();
        let start_ns = self.clock.now_ns();
        let rest = self.figure.rest_pose();
        let mut report = RunReport {
            ticks: 0,
            overruns: 0,
            max_late_ns: 0,
            estop: None,
            clamps: ClampCounts::default(),
        };
        let mut pending: Vec<Observation> = Vec::new();
        let mut ready: Vec<Observation> = Vec::new();
        let mut estop_at: Option<u64> = None;
        let mut k: u64 = 0;
        loop {
            let deadline = start_ns + deadline_ns(k, rate_hz);
            self.clock.sleep_until_ns(deadline);
            let now = self.clock.now_ns();
            report.max_late_ns = report.max_late_ns.max(now - deadline);

            // 1. Sense: what the camera has delivered by now.
            self.sensors.collect(deadline, lockstep, &mut pending)?;
            ready.clear();
            pending.retain(|o| {
                if o.available_ns <= deadline {
                    ready.push(o.clone());
                    false
                } else {
                    true
                }
            });

            // 2. Decide, 3. make safe.
            if estop_at.is_none() && self.stop.requested() {
                estop_at = Some(deadline);
            }
            let safe = match estop_at {
                None => {
                    let commanded = self.envelope.current();
                    let input = TickInput {
                        tick: k,
                        t_ns: deadline - start_ns,
                        new: &ready,
                        commanded: &commanded,
                    };
                    let out = self.controller.tick(&input);
                    if let Some(colors) = &out.active_colors {
                        self.sensors.set_active_colors(colors);
                    }
                    self.envelope.apply(&out.pose)
                }
                Some(t0) => {
                    let (safe, settled) = self.envelope.ease_toward(&rest);
                    let elapsed = deadline - t0;
                    if settled || elapsed >= self.config.estop_timeout_ns {
                        self.output.send(deadline - start_ns, &safe)?;
                        report.estop = Some(EstopReport {
                            requested_ns: t0 - start_ns,
                            settle_ns: elapsed,
                            reached_rest: settled,
                        });
                        report.ticks = k + 1;
                        break;
                    }
                    safe
                }
            };

            // 4. Act.
            self.output.send(deadline - start_ns, &safe)?;
            k += 1;
            report.ticks = k;

            let after = self.clock.now_ns();
            let next = start_ns + deadline_ns(k, rate_hz);
            if after > next {
                report.overruns += 1;
                // Skip the deadlines already missed.
                while start_ns + deadline_ns(k, rate_hz) < after {
                    k += 1;
                }
            }
            let out_of_ticks = self.config.max_ticks.is_some_and(|n| k >= n);
            if estop_at.is_none() && (out_of_ticks || self.controller.done()) {
                break;
            }
        }
        self.output.flush()?;
        report.clamps = self.envelope.counts().clone();
        Ok(report)
    }
}

/// A controller that holds one pose: the figure's stand-by.
#[derive(Debug, Clone)]
pub struct HoldPose(pub Pose);

impl Controller for HoldPose {
    fn tick(&mut self, _input: &TickInput) -> TickOutput {
        self.0.clone().into()
    }
}
