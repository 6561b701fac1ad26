//! The injected clock: real time for the theatre, simulated time for tests.
//!
//! The control loop and the world thread ask a [`Clock`] for the time and
//! sleep on it. [`RealClock`] follows the monotonic system clock;
//! [`SimClock`] jumps straight to each deadline, so a simulated run goes as
//! fast as the CPU allows and the same seed gives the same run. Times are
//! nanoseconds since the clock started.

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

/// The `k`-th deadline of a `rate_hz` loop, in integer nanoseconds, so that
/// the loop never drifts (30 Hz is 33 333 333.3 ns: rounding each period
/// would lose 1 ns every three ticks).
pub fn deadline_ns(k: u64, rate_hz: u64) -> u64 {
    (u128::from(k) * 1_000_000_000u128 / u128::from(rate_hz)) as u64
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
    fn real_clock_sleeps_until_the_deadline() {
        let c = RealClock::new();
        let t = c.now_ns() + 2_000_000;
        c.sleep_until_ns(t);
        assert!(c.now_ns() >= t);
    }
}
