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
//! An e-stop (Ctrl-C, SIGTERM, SIGHUP, SIGQUIT, [`StopFlag::request`], an
//! output or the sensors failing, a panic in the controller) switches the
//! loop to easing the figure to its rest pose as fast as the envelope
//! allows (within a second for Sky), then flushes every output and returns;
//! the report says why, and whether the figure reached rest.

pub mod realtime;
pub mod sensors;
pub mod watchdog;

use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::clock::{Clock, deadline_ns};
use crate::envelope::{ClampCounts, Envelope, LimitChange, SafePose};
use crate::figure::{Figure, Pose};
use crate::output::{FigureOutput, OutputError};
use crate::perception::observation::Observation;
use crate::stats::LogHistogram;

pub use sensors::{ChannelSensors, LOCKSTEP_WAIT_MAX, NoSensors, SensorSource};
pub use watchdog::{Stage, WatchdogConfig, WatchdogTrip};

/// Errors that end a run.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("the camera's source stopped")]
    SensorsGone,
    #[error("{0}")]
    SensorsFailed(String),
    #[error("the camera's source sent nothing for {0:.1} s in lockstep (stalled)")]
    SensorsStalled(f64),
    #[error("cannot install the signal handler: {0}")]
    Signal(std::io::Error),
}

/// What the controller gets each tick.
///
/// Times are engine time: nanoseconds since the loop's first deadline. The
/// observations' capture and availability times are moved onto the same
/// base before the controller sees them (a source stamps them with the
/// clock, which started earlier), so a prediction made from them and the
/// tick's own time agree.
pub struct TickInput<'a> {
    pub tick: u64,
    pub t_ns: u64,
    /// How late the tick started after its deadline (wall time in real
    /// time; 0 in lockstep).
    pub late_ns: u64,
    /// The clock's reading at engine time 0: add it to an observation's
    /// time to compare it with the source's own stamps (the simulator's
    /// truth).
    pub clock_start_ns: u64,
    /// Observations that became available since the last tick, oldest first.
    pub new: &'a [Observation],
    /// The pose the envelope let through last tick.
    pub commanded: &'a SafePose,
}

/// What the controller asks for this tick.
#[derive(Debug, Clone)]
pub struct TickOutput {
    /// The desired pose (any values: the envelope makes them safe).
    pub pose: Pose,
    /// Switch perception to these ball colours (juggling, paper II-H).
    pub active_colors: Option<Vec<String>>,
    /// The controller now works with this figure (its file was reloaded):
    /// the envelope takes its limits from this tick on. Its joints are the
    /// running figure's, in the run's order.
    pub figure: Option<Arc<Figure>>,
}

impl From<Pose> for TickOutput {
    fn from(pose: Pose) -> Self {
        TickOutput {
            pose,
            active_colors: None,
            figure: None,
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
    /// Told once when the loop starts easing the figure to rest, and why
    /// (the console says so; a show may log it).
    fn stopping(&mut self, _why: &StopReason) {}
}

/// Why the loop eased the figure to rest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// The controller had nothing more to do (`--throws N` were thrown).
    Finished,
    /// The run's tick limit ([`LoopConfig::max_ticks`]) was reached.
    OutOfTicks,
    /// [`StopFlag::request`] (a test, a tool, the console).
    Requested,
    /// A signal: SIGINT (Ctrl-C), SIGTERM, SIGHUP (the terminal closed),
    /// SIGQUIT.
    Signal(&'static str),
    /// An e-stop asked for over the network (ROS 2's `/skyshow/estop`).
    Remote,
    /// An output failed (the others carry the easing).
    OutputFailed(String),
    /// The sensors stopped or stalled.
    SensorsFailed(String),
    /// The controller panicked (an engine defect): it is not called again.
    ControllerPanicked(String),
    /// The figure file changed in a way the running loop cannot take.
    FigureRefused(String),
    /// The loop stopped ticking and the watchdog eased the figure to rest
    /// without it.
    Watchdog(String),
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Finished => write!(f, "the show is done"),
            StopReason::OutOfTicks => write!(f, "the run's time is up"),
            StopReason::Requested => write!(f, "stop requested"),
            StopReason::Signal(s) => write!(f, "{s}"),
            StopReason::Remote => write!(f, "an e-stop message on /skyshow/estop (ROS 2)"),
            StopReason::OutputFailed(e) => write!(f, "an output failed: {e}"),
            StopReason::SensorsFailed(e) => write!(f, "the sensors failed: {e}"),
            StopReason::ControllerPanicked(e) => {
                write!(f, "internal error in the show's controller: {e}")
            }
            StopReason::FigureRefused(e) => write!(f, "figure change refused: {e}"),
            StopReason::Watchdog(e) => write!(f, "the watchdog tripped: {e}"),
        }
    }
}

/// Requests an e-stop from anywhere (a signal handler, a test, the console).
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicUsize>);

/// The signals that stop a run, with the code they leave in the flag.
const SIGNALS: [(i32, usize, &str); 4] = [
    (signal_hook::consts::SIGINT, 2, "SIGINT (Ctrl-C)"),
    (signal_hook::consts::SIGTERM, 3, "SIGTERM"),
    (
        signal_hook::consts::SIGHUP,
        4,
        "SIGHUP (the terminal closed)",
    ),
    (signal_hook::consts::SIGQUIT, 5, "SIGQUIT"),
];

impl StopFlag {
    pub fn new() -> Self {
        StopFlag::default()
    }
    pub fn request(&self) {
        let _ = self
            .0
            .compare_exchange(0, 1, Ordering::SeqCst, Ordering::SeqCst);
    }
    /// An e-stop from the network (ROS 2's e-stop topic).
    pub fn request_remote(&self) {
        let _ = self
            .0
            .compare_exchange(0, REMOTE, Ordering::SeqCst, Ordering::SeqCst);
    }
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst) != 0
    }
    /// Why it was requested, if it was.
    pub fn reason(&self) -> Option<StopReason> {
        match self.0.load(Ordering::SeqCst) {
            0 => None,
            1 => Some(StopReason::Requested),
            REMOTE => Some(StopReason::Remote),
            code => Some(StopReason::Signal(
                SIGNALS
                    .iter()
                    .find(|s| s.1 == code)
                    .map_or("a signal", |s| s.2),
            )),
        }
    }
    /// Sets the flag on SIGINT (Ctrl-C), SIGTERM, SIGHUP (a closed
    /// terminal) and SIGQUIT: each eases the figure to rest. (SIGKILL
    /// cannot be caught: the figure's own controllers then hold it.)
    pub fn install_signal_handlers(&self) -> Result<(), RuntimeError> {
        for (sig, code, _) in SIGNALS {
            signal_hook::flag::register_usize(sig, self.0.clone(), code)
                .map_err(RuntimeError::Signal)?;
        }
        Ok(())
    }
}

/// The flag's code for [`StopFlag::request_remote`].
const REMOTE: usize = 6;

/// How long to run.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// Stop after this many ticks (None: until stopped or done).
    pub max_ticks: Option<u64>,
    /// Give up easing to rest after this long (the figure is then stopped
    /// wherever the envelope has brought it). None: long enough for the
    /// figure's limits from where it is (at least 2 s; see
    /// [`ControlLoop::run`]).
    pub estop_timeout_ns: Option<u64>,
    /// The watchdog (on by default; [`watchdog`]).
    pub watchdog: Option<WatchdogConfig>,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            max_ticks: None,
            estop_timeout_ns: None,
            watchdog: Some(WatchdogConfig::default()),
        }
    }
}

/// How a run went.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub ticks: u64,
    /// Ticks that ended after the next deadline.
    pub overruns: u64,
    /// Deadlines skipped because a tick ran long: the ticks the figure did
    /// not get a setpoint on time.
    pub missed_ticks: u64,
    /// The latest any tick started after its deadline.
    pub max_late_ns: u64,
    /// How late each tick started after its deadline, microseconds.
    pub lateness_us: LogHistogram,
    /// How old each observation was when the tick that used it started:
    /// from the camera's exposure to the decision its setpoint carries,
    /// milliseconds (the camera's latency and the wait for the next tick).
    pub frame_age_ms: LogHistogram,
    /// Set if the run ended by an e-stop: why, how long easing to rest
    /// took, and whether the figure got there.
    pub estop: Option<EstopReport>,
    pub clamps: ClampCounts,
    /// Outputs that failed during the run (each once), and flush failures.
    pub output_errors: Vec<String>,
    /// Figure changes the envelope took on, with the limits they moved.
    pub figure_changes: Vec<Vec<LimitChange>>,
    /// What the watchdog did, if it tripped.
    pub watchdog: Option<WatchdogTrip>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct EstopReport {
    pub reason: StopReason,
    pub requested_ns: u64,
    pub settle_ns: u64,
    pub reached_rest: bool,
    /// The joint furthest from rest when the e-stop ended, and how far.
    pub furthest_rad: Option<(String, f64)>,
}

impl std::fmt::Display for EstopReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.settle_ns as f64 * 1e-9;
        if self.reached_rest {
            write!(f, "e-stop ({}): at rest after {t:.2} s", self.reason)
        } else {
            write!(
                f,
                "e-stop ({}): NOT at rest: gave up after {t:.2} s",
                self.reason
            )?;
            if let Some((j, d)) = &self.furthest_rad {
                write!(f, ", {j} {d:.3} rad from rest")?;
            }
            Ok(())
        }
    }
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

/// The one place a run is assembled: runs `controller` in the loop on
/// `clock`, `sensors` in, the envelope starting from the figure's rest
/// pose, `output` out, until the controller is done, `stop` is requested or
/// `config.max_ticks` pass. `skyshow run` (any camera, any outputs), `sim`,
/// `calibrate`, the experiments and the tests all come through here; the
/// simulator only provides a source and an output (`lab::rig`).
pub fn drive(
    sensors: &mut dyn SensorSource,
    clock: Arc<dyn Clock>,
    figure: &Arc<Figure>,
    controller: &mut dyn Controller,
    output: &mut dyn FigureOutput,
    stop: StopFlag,
    config: LoopConfig,
) -> Result<RunReport, RuntimeError> {
    ControlLoop {
        clock,
        figure: figure.clone(),
        sensors,
        controller,
        envelope: Envelope::new(figure.clone(), &figure.rest_pose()),
        output,
        stop,
        config,
    }
    .run()
}

/// The text of a panic's payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_string())
}

impl ControlLoop<'_> {
    /// This is the loop: one iteration per control tick, at the figure's rate.
    ///
    /// Every way a run ends goes through the e-stop, which eases the figure
    /// to rest through the envelope and then flushes the outputs: the
    /// controller done, the tick limit reached, a signal, a stop request,
    /// an output failing (the others carry on), the sensors stopping, the
    /// controller panicking, a figure change the envelope refuses.
    pub fn run(&mut self) -> Result<RunReport, RuntimeError> {
        let rate_hz = self.figure.control_rate_hz.round().max(1.0) as u64;
        let lockstep = self.clock.is_simulated();
        let start_ns = self.clock.now_ns();
        let mut report = RunReport {
            ticks: 0,
            overruns: 0,
            missed_ticks: 0,
            max_late_ns: 0,
            lateness_us: LogHistogram::new(),
            frame_age_ms: LogHistogram::new(),
            estop: None,
            clamps: ClampCounts::default(),
            output_errors: Vec::new(),
            figure_changes: Vec::new(),
            watchdog: None,
        };
        let progress = self.config.watchdog.clone().map(|config| {
            let standby = self.output.standby();
            watchdog::Progress::start(config, &self.envelope, lockstep, standby)
        });
        let stage = |k: u64, s: Stage| {
            if let Some(p) = &progress {
                p.stage(k, s);
            }
        };
        let tripped = || progress.as_ref().is_some_and(|p| p.tripped());
        let mut pending: Vec<Observation> = Vec::new();
        let mut ready: Vec<Observation> = Vec::new();
        let mut estop: Option<(u64, StopReason, u64)> = None;
        let mut sensors_ok = true;
        let mut k: u64 = 0;
        loop {
            let deadline = start_ns + deadline_ns(k, rate_hz);
            stage(k, Stage::Sleeping);
            self.clock.sleep_until_ns(deadline);
            if tripped() {
                break;
            }
            let now = self.clock.now_ns();
            let late_ns = now.saturating_sub(deadline);
            report.max_late_ns = report.max_late_ns.max(now.saturating_sub(deadline));
            report
                .lateness_us
                .record(now.saturating_sub(deadline) as f64 * 1e-3);

            // 1. Sense: what the camera has delivered by now (in lockstep
            // the sensors also move the simulated world, e-stop or not).
            stage(k, Stage::Sensing);
            if sensors_ok
                && let Err(e) = self
                    .sensors
                    .collect(deadline, lockstep, &self.stop, &mut pending)
            {
                sensors_ok = false;
                self.begin_estop(
                    &mut estop,
                    deadline,
                    StopReason::SensorsFailed(e.to_string()),
                );
            }
            ready.clear();
            pending.retain(|o| {
                if o.available_ns <= deadline {
                    report
                        .frame_age_ms
                        .record(deadline.saturating_sub(o.capture_ns) as f64 * 1e-6);
                    let mut o = o.clone();
                    o.capture_ns = o.capture_ns.saturating_sub(start_ns);
                    o.available_ns = o.available_ns.saturating_sub(start_ns);
                    ready.push(o);
                    false
                } else {
                    true
                }
            });

            // 2. Decide, 3. make safe.
            stage(
                k,
                if estop.is_none() {
                    Stage::Deciding
                } else {
                    Stage::Ending
                },
            );
            if estop.is_none()
                && let Some(why) = self.stop.reason()
            {
                self.begin_estop(&mut estop, deadline, why);
            }
            let safe = match estop.clone() {
                None => {
                    let commanded = self.envelope.current();
                    let input = TickInput {
                        tick: k,
                        t_ns: deadline - start_ns,
                        late_ns,
                        clock_start_ns: start_ns,
                        new: &ready,
                        commanded: &commanded,
                    };
                    let controller = &mut *self.controller;
                    match std::panic::catch_unwind(AssertUnwindSafe(|| controller.tick(&input))) {
                        Ok(out) => {
                            if let Some(colors) = &out.active_colors {
                                self.sensors.set_active_colors(colors);
                            }
                            if let Some(f) = out.figure {
                                match self.envelope.adopt(f.clone()) {
                                    Ok(changes) => {
                                        self.output.adopt(&f);
                                        self.figure = f;
                                        report.figure_changes.push(changes);
                                    }
                                    Err(e) => self.begin_estop(
                                        &mut estop,
                                        deadline,
                                        StopReason::FigureRefused(e.to_string()),
                                    ),
                                }
                            }
                            if estop.is_none() {
                                self.envelope.apply(&out.pose)
                            } else {
                                self.ease_step().0
                            }
                        }
                        Err(payload) => {
                            let text = panic_text(payload.as_ref());
                            self.begin_estop(
                                &mut estop,
                                deadline,
                                StopReason::ControllerPanicked(text),
                            );
                            self.ease_step().0
                        }
                    }
                }
                Some((t0, reason, timeout_ns)) => {
                    let (safe, settled) = self.ease_step();
                    let elapsed = deadline - t0;
                    if settled || elapsed >= timeout_ns {
                        if tripped() {
                            break;
                        }
                        self.send(
                            deadline - start_ns,
                            &safe,
                            &mut report,
                            &mut estop,
                            deadline,
                        );
                        report.estop = Some(EstopReport {
                            reason,
                            requested_ns: t0 - start_ns,
                            settle_ns: elapsed,
                            reached_rest: settled,
                            furthest_rad: self.furthest_from_rest(),
                        });
                        report.ticks = k + 1;
                        break;
                    }
                    safe
                }
            };

            // 4. Act.
            if tripped() {
                break;
            }
            stage(k, Stage::Sending);
            if !self.send(
                deadline - start_ns,
                &safe,
                &mut report,
                &mut estop,
                deadline,
            ) {
                // No output is left to ease the figure through.
                let (t0, reason, _) = estop
                    .clone()
                    .unwrap_or((deadline, StopReason::Requested, 0));
                report.estop = Some(EstopReport {
                    reason,
                    requested_ns: t0 - start_ns,
                    settle_ns: deadline - t0,
                    reached_rest: false,
                    furthest_rad: self.furthest_from_rest(),
                });
                report.ticks = k + 1;
                break;
            }
            if let Some(p) = &progress {
                p.finished(deadline - start_ns, &self.envelope);
            }
            k += 1;
            report.ticks = k;

            let after = self.clock.now_ns();
            let next = start_ns + deadline_ns(k, rate_hz);
            if after > next {
                report.overruns += 1;
                // Skip the deadlines already missed; each is a missed tick.
                while start_ns + deadline_ns(k, rate_hz) < after {
                    k += 1;
                    report.missed_ticks += 1;
                }
            }
            // The end of the run: the controller is done, or the ticks are
            // used up. Like every ending, it eases the figure to rest.
            if estop.is_none() {
                if self.controller.done() {
                    self.begin_estop(&mut estop, next, StopReason::Finished);
                } else if self.config.max_ticks.is_some_and(|n| k >= n) {
                    self.begin_estop(&mut estop, next, StopReason::OutOfTicks);
                }
            }
        }
        // The watchdog ends first (the flush may wait for a slow disk), and
        // if it tripped, its ease is the run's e-stop.
        if let Some(trip) = progress.and_then(watchdog::Progress::finish) {
            report.estop = Some(EstopReport {
                reason: StopReason::Watchdog(trip.why()),
                requested_ns: trip.t_ns,
                settle_ns: trip.settle_ns,
                reached_rest: trip.reached_rest,
                furthest_rad: trip.furthest_rad.clone(),
            });
            report.ticks = report.ticks.max(trip.tick);
            report.watchdog = Some(trip);
        }
        if let Err(e) = self.output.flush() {
            report.output_errors.push(e.to_string());
        }
        report.clamps = self.envelope.counts().clone();
        Ok(report)
    }

    /// Starts the e-stop (once): its reason, and how long it may take.
    fn begin_estop(
        &mut self,
        estop: &mut Option<(u64, StopReason, u64)>,
        at_ns: u64,
        why: StopReason,
    ) {
        if estop.is_some() {
            return;
        }
        self.controller_stopping(&why);
        let timeout = self
            .config
            .estop_timeout_ns
            .unwrap_or_else(|| self.rest_time_bound_ns().max(2_000_000_000));
        *estop = Some((at_ns, why, timeout));
    }

    fn controller_stopping(&mut self, why: &StopReason) {
        if matches!(why, StopReason::ControllerPanicked(_)) {
            return;
        }
        let controller = &mut *self.controller;
        let _ = std::panic::catch_unwind(AssertUnwindSafe(|| controller.stopping(why)));
    }

    /// One tick of easing to rest.
    fn ease_step(&mut self) -> (SafePose, bool) {
        let rest = self.figure.rest_pose();
        self.envelope.ease_toward(&rest)
    }

    /// Sends one tick to the outputs. A failing output is reported once and
    /// starts the e-stop; false if no output is left.
    fn send(
        &mut self,
        t_ns: u64,
        safe: &SafePose,
        report: &mut RunReport,
        estop: &mut Option<(u64, StopReason, u64)>,
        deadline: u64,
    ) -> bool {
        match self.output.send(t_ns, safe) {
            Ok(()) => true,
            Err(e) => {
                let text = e.to_string();
                if !report.output_errors.contains(&text) {
                    report.output_errors.push(text.clone());
                }
                self.begin_estop(estop, deadline, StopReason::OutputFailed(text));
                self.output.alive()
            }
        }
    }

    /// An upper bound on the time to ease every joint to rest from where it
    /// is: lowered limits make it longer than the default.
    fn rest_time_bound_ns(&self) -> u64 {
        self.envelope.rest_time_bound_ns()
    }

    /// The joint furthest from its rest value, if any is more than a
    /// milliradian away.
    fn furthest_from_rest(&self) -> Option<(String, f64)> {
        self.envelope.furthest_from_rest()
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
