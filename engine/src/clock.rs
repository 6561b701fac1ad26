//! The injected clock: real time for the theatre, simulated time for tests.
//!
//! The control loop and the world thread ask a [`Clock`] for the time and
//! sleep on it. [`RealClock`] follows the monotonic system clock;
//! [`SimClock`] jumps straight to each deadline, so a simulated run goes as
//! fast as the CPU allows and the same seed gives the same run. Times are
//! nanoseconds since the clock started. [`join_within`] waits for a thread
//! on the wall clock, for a bounded time.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A source of time that the loop can sleep on.
pub trait Clock: Send + Sync {
    /// Nanoseconds since the clock started.
    fn now_ns(&self) -> u64;
    /// Returns once `now_ns() >= t_ns`.
    fn sleep_until_ns(&self, t_ns: u64);
    /// True for simulated time: stages run in lockstep with the world.
    fn is_simulated(&self) -> bool;
}

/// Wall-clock time from a monotonic source.
#[derive(Debug)]
pub struct RealClock {
    start: Instant,
}

impl RealClock {
    pub fn new() -> Self {
        RealClock {
            start: Instant::now(),
        }
    }
}

impl Default for RealClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for RealClock {
    fn now_ns(&self) -> u64 {
        self.start.elapsed().as_nanos() as u64
    }

    fn sleep_until_ns(&self, t_ns: u64) {
        // Sleep most of the way, then spin the last 200 µs: the OS wakes
        // threads up to a few tens of microseconds late.
        loop {
            let now = self.now_ns();
            if now >= t_ns {
                return;
            }
            let left = t_ns - now;
            if left > 200_000 {
                std::thread::sleep(Duration::from_nanos(left - 200_000));
            } else {
                std::hint::spin_loop();
            }
        }
    }

    fn is_simulated(&self) -> bool {
        false
    }
}

/// Simulated time: sleeping moves time forward at once.
#[derive(Debug, Default)]
pub struct SimClock {
    now_ns: AtomicU64,
}

impl SimClock {
    pub fn new() -> Self {
        SimClock::default()
    }
}

impl Clock for SimClock {
    fn now_ns(&self) -> u64 {
        self.now_ns.load(Ordering::Acquire)
    }

    fn sleep_until_ns(&self, t_ns: u64) {
        self.now_ns.fetch_max(t_ns, Ordering::AcqRel);
    }

    fn is_simulated(&self) -> bool {
        true
    }
}

/// Simulated time that keeps pace with the wall: a replay watched in real
/// time. Like [`SimClock`] the loop runs in lockstep with its source (the
/// same ticks get the same observations every time), but each deadline is
/// also waited for on the wall clock.
#[derive(Debug)]
pub struct PacedClock {
    sim: SimClock,
    wall: RealClock,
}

impl PacedClock {
    pub fn new() -> Self {
        PacedClock {
            sim: SimClock::new(),
            wall: RealClock::new(),
        }
    }
}

impl Default for PacedClock {
    fn default() -> Self {
        PacedClock::new()
    }
}

impl Clock for PacedClock {
    fn now_ns(&self) -> u64 {
        self.sim.now_ns()
    }

    fn sleep_until_ns(&self, t_ns: u64) {
        self.wall.sleep_until_ns(t_ns);
        self.sim.sleep_until_ns(t_ns);
    }

    fn is_simulated(&self) -> bool {
        true
    }
}

/// CPU time this thread has used, in nanoseconds (a script's cost, blind
/// to the thread being preempted on a loaded machine). Falls back to the
/// process's monotonic clock where the thread clock is not available.
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `clock_gettime` writes one `timespec` through a valid pointer.
    let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if r == 0 {
        ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
    } else {
        static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
        START.get_or_init(Instant::now).elapsed().as_nanos() as u64
    }
}

/// The `k`-th deadline of a `rate_hz` loop, in integer nanoseconds, so that
/// the loop never drifts (30 Hz is 33 333 333.3 ns: rounding each period
/// would lose 1 ns every three ticks).
pub fn deadline_ns(k: u64, rate_hz: u64) -> u64 {
    (u128::from(k) * 1_000_000_000u128 / u128::from(rate_hz)) as u64
}

/// Waits for a thread to end, for at most `wait`: a thread stuck in a
/// system call (a FIFO that nobody writes, a driver) is left running
/// rather than waited for forever. True if it ended.
pub fn join_within(handle: std::thread::JoinHandle<()>, wait: std::time::Duration) -> bool {
    let start = std::time::Instant::now();
    while !handle.is_finished() {
        if start.elapsed() >= wait {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = handle.join();
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadlines_do_not_drift() {
        assert_eq!(deadline_ns(30, 30), 1_000_000_000);
        assert_eq!(deadline_ns(30 * 3600, 30), 3600 * 1_000_000_000);
        assert_eq!(deadline_ns(1, 30), 33_333_333);
    }

    #[test]
    fn sim_clock_jumps_and_never_goes_back() {
        let c = SimClock::new();
        c.sleep_until_ns(50);
        c.sleep_until_ns(20);
        assert_eq!(c.now_ns(), 50);
    }

    #[test]
    fn thread_cpu_time_counts_work_not_sleep() {
        let t0 = thread_cpu_ns();
        std::thread::sleep(Duration::from_millis(30));
        let slept = thread_cpu_ns() - t0;
        let t1 = thread_cpu_ns();
        let mut x = 0u64;
        while thread_cpu_ns() - t1 < 5_000_000 {
            x = x.wrapping_add(1);
        }
        assert!(x > 0);
        assert!(slept < 10_000_000, "sleeping used {slept} ns of CPU");
    }

    #[test]
    fn real_clock_sleeps_until_the_deadline() {
        let c = RealClock::new();
        let t = c.now_ns() + 2_000_000;
        c.sleep_until_ns(t);
        assert!(c.now_ns() >= t);
    }
}
