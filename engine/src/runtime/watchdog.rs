//! The watchdog: a thread of its own that notices when the loop stops
//! ticking, and keeps the figure safe without it.
//!
//! The loop reports its progress to the watchdog ([`Progress`]): which stage
//! of the tick it is in (sleeping to its deadline, collecting the sensors,
//! deciding, sending), when the last tick finished, and the pose and
//! velocities the envelope let through. The watchdog looks every
//! [`POLL`]. When the loop has not finished a tick for longer than its
//! limit ([`DEFAULT_STALL`]: three ticks at 30 Hz; an ordinary missed tick
//! is 67 ms and does not trip it) and its thread is stuck in a call or busy
//! on the CPU (a loop that waits for a core on an overloaded machine is
//! given [`STARVED_STALL`]), it trips:
//!
//! 1. it takes every output over that can be driven from its thread
//!    ([`crate::output::Standby`]: Art-Net, sACN, the setpoint log, the
//!    simulated figure): the loop's sends through them go nowhere from then
//!    on;
//! 2. it eases the figure to rest through them with an envelope of its own,
//!    started from the last safe pose and velocities, at the figure's rate
//!    on the wall clock, for as long as the figure's limits need;
//! 3. it ends their streams the way a controller understands as the source
//!    lost (three sACN packets with Stream_Terminated; Art-Net stops);
//! 4. it says why, and how the ease went.
//!
//! Should the loop come back, it sees the trip and ends the run with the
//! watchdog's report as its e-stop. Should it not, the command line's
//! `on_hung` hook ends the process (a stuck thread cannot be stopped).
//!
//! In lockstep the time a tick spends waiting for the sensors does not
//! count: the sensors have a limit of their own ([`LOCKSTEP_WAIT_MAX`]),
//! past which the watchdog trips too. When the loop runs with real-time
//! scheduling the watchdog's thread runs one priority above it
//! (`runtime::realtime`), so a loop that spins cannot starve it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{self, Receiver, Sender};

use crate::envelope::{Envelope, SafePose};
use crate::figure::{Figure, Pose};
use crate::output::Standby;

use super::LOCKSTEP_WAIT_MAX;

/// How long the loop may go without finishing a tick: three ticks at
/// 30 Hz.
pub const DEFAULT_STALL: Duration = Duration::from_millis(100);
/// How often the watchdog looks.
pub const POLL: Duration = Duration::from_millis(5);

/// Where in its tick the loop is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Before the first tick.
    Starting,
    /// Sleeping to the tick's deadline.
    Sleeping,
    /// Collecting what the sensors delivered (in lockstep: waiting for
    /// them).
    Sensing,
    /// The show deciding the pose, the envelope making it safe.
    Deciding,
    /// Sending the setpoints to the outputs.
    Sending,
    /// Easing to rest or flushing at the end of the run.
    Ending,
}

impl Stage {
    fn text(self) -> &'static str {
        match self {
            Stage::Starting => "starting",
            Stage::Sleeping => "sleeping to its deadline",
            Stage::Sensing => "collecting the camera's frames",
            Stage::Deciding => "in the show's tick",
            Stage::Sending => "sending the setpoints",
            Stage::Ending => "ending the run",
        }
    }
}

/// What the watchdog did.
#[derive(Debug, Clone, PartialEq)]
pub struct WatchdogTrip {
    /// How long the loop had not finished a tick.
    pub stalled_ns: u64,
    pub stage: Stage,
    /// The tick it was in, and the engine time of the last one it
    /// finished.
    pub tick: u64,
    pub t_ns: u64,
    /// The outputs it eased the figure through (empty: none could be).
    pub outputs: String,
    /// How long its ease took, and whether the figure reached rest.
    pub settle_ns: u64,
    pub reached_rest: bool,
    pub furthest_rad: Option<(String, f64)>,
}

impl WatchdogTrip {
    /// Why the watchdog tripped, for the run's e-stop report.
    pub fn why(&self) -> String {
        format!(
            "the loop had not finished a tick for {:.2} s ({}, tick {})",
            self.stalled_ns as f64 * 1e-9,
            self.stage.text(),
            self.tick,
        )
    }
}

/// How long a lockstep loop may go without finishing a tick, the time it
/// waits for its sensors aside: a lockstep tick's work varies with the
/// machine, and no figure waits on it.
pub const DEFAULT_STALL_LOCKSTEP: Duration = Duration::from_secs(2);

/// Where the watchdog says what it does (the console).
pub type Notify = Arc<dyn Fn(&str) + Send + Sync>;
/// What the watchdog calls when the loop stays stuck.
pub type OnHung = Arc<dyn Fn() + Send + Sync>;

/// The watchdog's settings.
#[derive(Clone)]
pub struct WatchdogConfig {
    /// How long the loop may go without finishing a tick, in real time.
    pub stall: Duration,
    /// The same in lockstep (the sensors' wait not counted).
    pub stall_lockstep: Duration,
    /// Told what the watchdog does, as it does it (the console).
    pub notify: Option<Notify>,
    /// Called when the loop is still stuck this long after the watchdog
    /// eased the figure to rest (the command line ends the process).
    pub on_hung: Option<(Duration, OnHung)>,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        WatchdogConfig {
            stall: DEFAULT_STALL,
            stall_lockstep: DEFAULT_STALL_LOCKSTEP,
            notify: None,
            on_hung: None,
        }
    }
}

impl std::fmt::Debug for WatchdogConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WatchdogConfig")
            .field("stall", &self.stall)
            .field("stall_lockstep", &self.stall_lockstep)
            .field("notify", &self.notify.is_some())
            .field("on_hung", &self.on_hung.as_ref().map(|h| h.0))
            .finish()
    }
}

/// What the loop tells the watchdog.
struct State {
    tick: u64,
    stage: Stage,
    /// Wall time (since `epoch`) the last tick finished, and the current
    /// stage began.
    finished_ns: u64,
    stage_since_ns: u64,
    /// Time this tick spent collecting the sensors (lockstep excuses it).
    sensed_ns: u64,
    /// The loop thread's CPU time when its last tick finished, ns.
    cpu_at_finish_ns: u64,
    /// The last safe pose, velocities and engine time.
    pose: Pose,
    vel_rad_s: Vec<f64>,
    t_ns: u64,
    figure: Arc<Figure>,
}

struct Shared {
    epoch: Instant,
    lockstep: bool,
    /// The loop's thread: its id (for its scheduler state in /proc) and
    /// its CPU-time clock.
    loop_tid: i32,
    loop_cpu_clock: Option<libc::clockid_t>,
    state: Mutex<State>,
    tripped: AtomicBool,
    outcome: Mutex<Option<WatchdogTrip>>,
}

impl Shared {
    fn state(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
    fn now_ns(&self) -> u64 {
        self.epoch.elapsed().as_nanos() as u64
    }
}

/// The loop's side of the watchdog: progress reports, and the trip.
pub struct Progress {
    shared: Arc<Shared>,
    done: Option<Sender<()>>,
    join: Option<JoinHandle<()>>,
}

impl Progress {
    /// Starts the watchdog for a loop starting from `envelope` on a clock
    /// that is simulated (`lockstep`) or not, with `standby` the outputs'
    /// holds.
    pub fn start(
        config: WatchdogConfig,
        envelope: &Envelope,
        lockstep: bool,
        standby: Option<Box<dyn Standby>>,
    ) -> Progress {
        let epoch = Instant::now();
        // SAFETY: gettid and pthread_getcpuclockid on the calling thread
        // (the loop's), with a valid out-pointer.
        let (loop_tid, loop_cpu_clock) = unsafe {
            let mut clock: libc::clockid_t = 0;
            let ok = libc::pthread_getcpuclockid(libc::pthread_self(), &mut clock) == 0;
            (libc::gettid(), ok.then_some(clock))
        };
        let shared = Arc::new(Shared {
            epoch,
            lockstep,
            loop_tid,
            loop_cpu_clock,
            state: Mutex::new(State {
                tick: 0,
                stage: Stage::Starting,
                finished_ns: 0,
                stage_since_ns: 0,
                sensed_ns: 0,
                cpu_at_finish_ns: cpu_ns(loop_cpu_clock),
                pose: envelope.current().pose().clone(),
                vel_rad_s: envelope.velocity().to_vec(),
                t_ns: 0,
                figure: envelope.figure().clone(),
            }),
            tripped: AtomicBool::new(false),
            outcome: Mutex::new(None),
        });
        let (done, done_rx) = channel::bounded::<()>(1);
        let priority = super::realtime::current_fifo_priority();
        let watched = shared.clone();
        let join = std::thread::Builder::new()
            .name("watchdog".into())
            .spawn(move || {
                if let Some(p) = priority {
                    // One above the loop: a spinning loop cannot starve it.
                    let _ = super::realtime::set_fifo_priority(p + 1);
                }
                watch(&watched, &config, standby, &done_rx);
            })
            .ok();
        Progress {
            shared,
            done: Some(done),
            join,
        }
    }

    /// The loop enters `stage` of tick `tick`.
    pub fn stage(&self, tick: u64, stage: Stage) {
        let now = self.shared.now_ns();
        let mut s = self.shared.state();
        if s.stage == Stage::Sensing {
            s.sensed_ns += now.saturating_sub(s.stage_since_ns);
        }
        s.tick = tick;
        s.stage = stage;
        s.stage_since_ns = now;
    }

    /// The loop finished a tick: the pose the envelope let through, and
    /// its velocities and figure.
    pub fn finished(&self, t_ns: u64, envelope: &Envelope) {
        let now = self.shared.now_ns();
        let cpu = cpu_ns(self.shared.loop_cpu_clock);
        let mut s = self.shared.state();
        s.finished_ns = now;
        s.stage_since_ns = now;
        s.sensed_ns = 0;
        s.cpu_at_finish_ns = cpu;
        s.t_ns = t_ns;
        let safe = envelope.current();
        s.pose.rad.copy_from_slice(&safe.pose().rad);
        s.vel_rad_s.copy_from_slice(envelope.velocity());
        if !Arc::ptr_eq(&s.figure, envelope.figure()) {
            s.figure = envelope.figure().clone();
        }
    }

    /// True once the watchdog has tripped.
    pub fn tripped(&self) -> bool {
        self.shared.tripped.load(Ordering::SeqCst)
    }

    /// Ends the watchdog; what it did, if it tripped (waiting for its ease
    /// to finish).
    pub fn finish(mut self) -> Option<WatchdogTrip> {
        self.stop();
        self.shared
            .outcome
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    fn stop(&mut self) {
        self.done.take();
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop();
    }
}

/// How long the loop may wait for a core before the watchdog takes it for
/// lost: a machine so loaded that the loop gets no CPU for a second.
pub const STARVED_STALL: Duration = Duration::from_secs(1);

/// How long the loop has gone without progress that counts, and in which
/// stage and tick; None while it is fine.
///
/// Past the limit the loop is tripped on when it is stuck (its thread
/// blocked in a call, sleeping where no tick waits) or busy (its thread
/// used at least half the time on the CPU: a loop that spins, a tick's
/// work gone wild). A loop that was runnable but got no core (a machine
/// overloaded, a debug build beside a compiler) is given
/// [`STARVED_STALL`] before it counts as lost: that is the machine's
/// trouble, not a defect, and no output can be served better from here.
fn stalled(shared: &Shared, limit_ns: u64) -> Option<(u64, Stage, u64)> {
    let now = shared.now_ns();
    let s = shared.state();
    let mut gap = now.saturating_sub(s.finished_ns);
    if shared.lockstep {
        let mut sensing = s.sensed_ns;
        if s.stage == Stage::Sensing {
            let this = now.saturating_sub(s.stage_since_ns);
            // The sensors' own limit, and a little more, and no longer.
            if this > LOCKSTEP_WAIT_MAX.as_nanos() as u64 + 2_000_000_000 {
                return Some((this, s.stage, s.tick));
            }
            sensing += this;
        }
        gap = gap.saturating_sub(sensing);
    }
    if gap <= limit_ns {
        return None;
    }
    let (stage, tick, cpu_at_finish) = (s.stage, s.tick, s.cpu_at_finish_ns);
    drop(s);
    let busy_ns = cpu_ns(shared.loop_cpu_clock).saturating_sub(cpu_at_finish);
    let blocked = matches!(thread_state(shared.loop_tid), Some('S' | 'D'));
    // Without a CPU clock for the thread nothing says it was starved: the
    // plain limit holds.
    let starved = shared.loop_cpu_clock.is_some() && !blocked && busy_ns * 2 < gap;
    if starved && gap <= STARVED_STALL.as_nanos() as u64 {
        return None;
    }
    Some((gap, stage, tick))
}

/// A thread CPU clock's reading, ns (0 without one).
fn cpu_ns(clock: Option<libc::clockid_t>) -> u64 {
    let Some(clock) = clock else { return 0 };
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a clock id from pthread_getcpuclockid and a valid out-pointer.
    if unsafe { libc::clock_gettime(clock, &mut t) } != 0 {
        return 0;
    }
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// A thread's scheduler state letter from /proc (`R` running, `S`
/// sleeping, `D` in an uninterruptible call, ...).
fn thread_state(tid: i32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).ok()?;
    // `pid (comm) S ...`: the state follows the last parenthesis.
    stat.rsplit_once(')')?.1.trim_start().chars().next()
}

/// The watchdog's thread.
fn watch(
    shared: &Shared,
    config: &WatchdogConfig,
    mut standby: Option<Box<dyn Standby>>,
    done: &Receiver<()>,
) {
    let limit_ns = if shared.lockstep {
        config.stall_lockstep
    } else {
        config.stall
    }
    .as_nanos() as u64;
    let tripped_at = loop {
        match done.recv_timeout(POLL) {
            Err(channel::RecvTimeoutError::Timeout) => {}
            _ => return,
        }
        if let Some(s) = stalled(shared, limit_ns) {
            break s;
        }
    };
    let (stalled_ns, stage, tick) = tripped_at;
    shared.tripped.store(true, Ordering::SeqCst);
    if let Some(s) = standby.as_mut() {
        s.take_over();
    }
    let outputs = standby.as_ref().map(|s| s.name()).unwrap_or_default();
    let t_ns = shared.state().t_ns;
    let mut trip = WatchdogTrip {
        stalled_ns,
        stage,
        tick,
        t_ns,
        outputs,
        settle_ns: 0,
        reached_rest: false,
        furthest_rad: None,
    };
    tell(
        config,
        format!(
            "watchdog: {}: easing the figure to rest through {}",
            trip.why(),
            if trip.outputs.is_empty() {
                "no output (none can be driven without the loop)"
            } else {
                &trip.outputs
            }
        ),
    );
    let (pose, vel, t_ns, figure) = {
        let s = shared.state();
        (
            s.pose.clone(),
            s.vel_rad_s.clone(),
            s.t_ns,
            s.figure.clone(),
        )
    };
    let mut envelope = Envelope::resume(figure.clone(), &pose, &vel);
    let (settle_ns, reached) = match standby.as_mut() {
        Some(s) => ease(&mut envelope, &figure, t_ns, s.as_mut()),
        None => (0, false),
    };
    if let Some(s) = standby.as_mut() {
        s.end();
    }
    trip.settle_ns = settle_ns;
    trip.reached_rest = reached;
    trip.furthest_rad = envelope.furthest_from_rest();
    tell(
        config,
        match (&standby, reached) {
            (None, _) => "watchdog: no output could be driven without the loop; the figure's controllers hold their last setpoint until their own timeout".to_string(),
            (Some(_), true) => format!(
                "watchdog: at rest after {:.2} s; the outputs' streams are ended",
                settle_ns as f64 * 1e-9
            ),
            (Some(_), false) => format!(
                "watchdog: NOT at rest after {:.2} s{}; the outputs' streams are ended",
                settle_ns as f64 * 1e-9,
                trip.furthest_rad
                    .as_ref()
                    .map(|(j, d)| format!(", {j} {d:.3} rad from rest"))
                    .unwrap_or_default()
            ),
        },
    );
    *shared.outcome.lock().unwrap_or_else(|p| p.into_inner()) = Some(trip);
    if let Some((grace, hung)) = &config.on_hung {
        // The loop coming back ends the wait (its end drops the sender).
        if let Err(channel::RecvTimeoutError::Timeout) = done.recv_timeout(*grace) {
            hung();
        }
    }
}

/// Eases the figure to rest through `standby` at the figure's rate on the
/// wall clock; how long it took and whether it got there.
fn ease(
    envelope: &mut Envelope,
    figure: &Figure,
    t0_ns: u64,
    standby: &mut dyn Standby,
) -> (u64, bool) {
    let rest = figure.rest_pose();
    let period_ns = (1e9 / figure.control_rate_hz).round() as u64;
    let timeout_ns = envelope.rest_time_bound_ns().max(2_000_000_000);
    let start = Instant::now();
    let mut k: u64 = 0;
    loop {
        k += 1;
        let (safe, settled): (SafePose, bool) = envelope.ease_toward(&rest);
        standby.send(t0_ns + k * period_ns, &safe);
        let elapsed_ns = k * period_ns;
        if settled || elapsed_ns >= timeout_ns {
            return (elapsed_ns, settled);
        }
        let due = start + Duration::from_nanos(k * period_ns);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
}

/// Tells the console, on a thread of its own: a terminal that does not
/// read never holds up the ease.
fn tell(config: &WatchdogConfig, text: String) {
    if let Some(notify) = config.notify.clone() {
        let _ = std::thread::Builder::new()
            .name("watchdog-says".into())
            .spawn(move || notify(&text));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thread_s_state_and_cpu_time_are_read() {
        // SAFETY: gettid on the calling thread.
        let me = unsafe { libc::gettid() };
        assert_eq!(thread_state(me), Some('R'));
        let (tx, rx) = channel::bounded(1);
        let sleeper = std::thread::spawn(move || {
            // SAFETY: as above.
            let _ = tx.send(unsafe { libc::gettid() });
            std::thread::sleep(Duration::from_millis(300));
        });
        let tid = rx.recv().unwrap();
        std::thread::sleep(Duration::from_millis(50));
        assert_eq!(thread_state(tid), Some('S'));
        sleeper.join().unwrap();
        // This thread's CPU clock moves while it works.
        // SAFETY: the calling thread, a valid out-pointer.
        let clock = unsafe {
            let mut c: libc::clockid_t = 0;
            (libc::pthread_getcpuclockid(libc::pthread_self(), &mut c) == 0).then_some(c)
        };
        let before = cpu_ns(clock);
        let mut x = 0u64;
        for k in 0..5_000_000u64 {
            x = x.wrapping_add(k * k);
        }
        assert!(x > 0 && cpu_ns(clock) > before);
    }
}
