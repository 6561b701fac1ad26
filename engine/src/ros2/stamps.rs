//! A peer's clock, watched: from the header stamps of what it sends to
//! capture times on ours.
//!
//! A ROS 2 message's header stamp is on its publisher's clock. On one
//! host, or on hosts kept in step by chrony or PTP, it is our clock too,
//! and `arrival - stamp` is the message's latency. A rosbag2 replay carries
//! the stamps of the day it was recorded, and an unsynchronised host's
//! clock can be seconds away: then the offset between the two clocks is
//! learnt from the first messages (the fastest of them is taken to have
//! come at once) and every stamp is moved by it; clocks in step whose
//! peer's stamps run ahead of ours (by less than a second) are moved back
//! just as far. A message faster than any before moves the offset (by up
//! to a second: the first ones may have waited on discovery). [`StampWatch`] does that
//! and keeps watching: a message older than its tolerance (stale) or
//! ahead of our clock (from the future) is dropped and counted, and a
//! run of them means the peer's clock jumped (the bag looped, the camera's
//! node restarted): the offset is then learnt again, and said.

/// Messages that set the offset at start (and after a jump).
pub const LEARN_MESSAGES: usize = 5;
/// Clocks closer than this are taken to be in step (no offset applied).
pub const IN_STEP_NS: i64 = 1_000_000_000;
/// Consecutive dropped messages that mean the peer's clock jumped.
pub const JUMP_AFTER: u32 = 15;

/// What a message's stamp says of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Captured at `capture_unix_ns` on our clock, `latency_ns` ago.
    Fresh {
        capture_unix_ns: u64,
        latency_ns: i64,
    },
    /// Older than the tolerance: dropped.
    Stale { age_ns: i64 },
    /// Ahead of our clock by more than the tolerance: dropped.
    Future { ahead_ns: i64 },
}

/// An event worth a line on the console.
#[derive(Debug, Clone, PartialEq)]
pub enum ClockNote {
    /// The offset was learnt (at start, or again after a jump).
    Learnt {
        offset_ns: i64,
        latency_ns: i64,
        in_step: bool,
        again: bool,
    },
    /// A message came faster than any before it: the offset moved.
    Refined { offset_ns: i64, by_ns: i64 },
}

/// Watches one peer's stamps.
#[derive(Debug, Clone)]
pub struct StampWatch {
    /// Our clock minus the peer's (0 when in step).
    offset_ns: Option<i64>,
    learning: Vec<i64>,
    stale_after_ns: i64,
    future_by_ns: i64,
    dropped_in_a_row: u32,
    pub stale: u64,
    pub future: u64,
    pub jumps: u32,
    pub notes: Vec<ClockNote>,
}

impl StampWatch {
    /// Drops what is older than `stale_after_ns` or ahead by more than
    /// `future_by_ns`.
    pub fn new(stale_after_ns: u64, future_by_ns: u64) -> StampWatch {
        StampWatch {
            offset_ns: None,
            learning: Vec::new(),
            stale_after_ns: stale_after_ns.min(i64::MAX as u64) as i64,
            future_by_ns: future_by_ns.min(i64::MAX as u64) as i64,
            dropped_in_a_row: 0,
            stale: 0,
            future: 0,
            jumps: 0,
            notes: Vec::new(),
        }
    }

    /// The offset in force (our clock minus the peer's), once learnt.
    pub fn offset_ns(&self) -> Option<i64> {
        self.offset_ns
    }

    /// Judges a message stamped `stamp_unix_ns` (the peer's clock) that
    /// arrived at `now_unix_ns` (ours).
    pub fn judge(&mut self, stamp_unix_ns: u64, now_unix_ns: u64) -> Verdict {
        let d = now_unix_ns as i128 - stamp_unix_ns as i128;
        let d = d.clamp(i64::MIN as i128 / 2, i64::MAX as i128 / 2) as i64;
        let offset = match self.offset_ns {
            Some(o) => o,
            None => {
                self.learning.push(d);
                let fastest = *self.learning.iter().min().unwrap_or(&d);
                let in_step = self.learning.iter().all(|x| x.abs() < IN_STEP_NS);
                // In step, a positive difference is latency and stays; a
                // peer whose stamps run ahead of ours is moved back.
                let offset = if in_step { fastest.min(0) } else { fastest };
                if self.learning.len() >= LEARN_MESSAGES {
                    self.offset_ns = Some(offset);
                    self.notes.push(ClockNote::Learnt {
                        offset_ns: offset,
                        latency_ns: fastest - offset,
                        in_step,
                        again: self.jumps > 0,
                    });
                    self.learning.clear();
                }
                offset
            }
        };
        let mut lag = d - offset;
        if lag < 0 && -lag <= IN_STEP_NS && self.offset_ns.is_some() {
            // Faster than any message before: the first ones were held up
            // (discovery, a queue), so the offset follows this one.
            self.offset_ns = Some(d);
            if -lag > self.future_by_ns {
                self.notes.push(ClockNote::Refined {
                    offset_ns: d,
                    by_ns: -lag,
                });
            }
            lag = 0;
        }
        let offset = self.offset_ns.unwrap_or(offset);
        let verdict = if lag > self.stale_after_ns {
            self.stale += 1;
            Verdict::Stale { age_ns: lag }
        } else if lag < -self.future_by_ns {
            self.future += 1;
            Verdict::Future { ahead_ns: -lag }
        } else {
            let capture = stamp_unix_ns as i128 + offset as i128;
            Verdict::Fresh {
                capture_unix_ns: capture.clamp(0, u64::MAX as i128) as u64,
                latency_ns: lag,
            }
        };
        if matches!(verdict, Verdict::Fresh { .. }) {
            self.dropped_in_a_row = 0;
        } else {
            self.dropped_in_a_row += 1;
            if self.dropped_in_a_row >= JUMP_AFTER && self.offset_ns.is_some() {
                // The peer's clock jumped: learn it again.
                self.jumps += 1;
                self.offset_ns = None;
                self.dropped_in_a_row = 0;
            }
        }
        verdict
    }
}

/// Our clock, nanoseconds since the UNIX epoch.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos().min(u64::MAX as u128) as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const NOW: u64 = 1_766_000_000_000_000_000;

    #[test]
    fn clocks_in_step_keep_the_stamp_and_measure_the_latency() {
        let mut w = StampWatch::new(200 * MS, 50 * MS);
        for k in 0..10u64 {
            let stamp = NOW + k * 33 * MS;
            match w.judge(stamp, stamp + 12 * MS) {
                Verdict::Fresh {
                    capture_unix_ns,
                    latency_ns,
                } => {
                    assert_eq!(capture_unix_ns, stamp);
                    assert_eq!(latency_ns, 12 * MS as i64);
                }
                v => panic!("{v:?}"),
            }
        }
        assert_eq!(w.offset_ns(), Some(0));
        assert!(matches!(
            w.notes[..],
            [ClockNote::Learnt { in_step: true, .. }]
        ));
    }

    #[test]
    fn a_peer_slightly_ahead_is_moved_back_not_dropped() {
        let mut w = StampWatch::new(200 * MS, 50 * MS);
        for k in 0..30u64 {
            let now = NOW + k * 33 * MS;
            // Its clock runs 150 ms ahead of ours; 5 ms of latency.
            let v = w.judge(now + 150 * MS - 5 * MS, now);
            assert!(k < 5 || matches!(v, Verdict::Fresh { .. }), "{k}: {v:?}");
        }
        assert_eq!(w.offset_ns(), Some(-145 * MS as i64));
        assert_eq!(w.jumps, 0);
    }

    #[test]
    fn held_up_first_messages_do_not_set_the_offset_for_good() {
        let mut w = StampWatch::new(200 * MS, 50 * MS);
        let ahead = 2_000 * MS; // the peer's clock, unsynchronised
        // The first five waited 130 ms on discovery; then 10 ms each.
        for k in 0..5u64 {
            let now = NOW + k * 33 * MS;
            w.judge(now + ahead - 130 * MS, now);
        }
        for k in 5..40u64 {
            let now = NOW + k * 33 * MS;
            let v = w.judge(now + ahead - 10 * MS, now);
            assert!(matches!(v, Verdict::Fresh { .. }), "{k}: {v:?}");
        }
        assert_eq!(w.offset_ns(), Some(-(ahead as i64) + 10 * MS as i64));
        assert!(matches!(
            w.notes[..],
            [ClockNote::Learnt { .. }, ClockNote::Refined { .. }]
        ));
    }

    #[test]
    fn a_replayed_bag_s_old_stamps_are_moved_to_our_clock() {
        let mut w = StampWatch::new(200 * MS, 50 * MS);
        let old = NOW - 86_400 * 1_000 * MS; // recorded a day ago
        let mut last = None;
        for k in 0..20u64 {
            let stamp = old + k * 33 * MS;
            // 10 ms of latency, with a jitter of up to 4 ms.
            let v = w.judge(stamp, NOW + k * 33 * MS + 10 * MS + (k % 5) * MS);
            last = Some(v);
            assert!(matches!(v, Verdict::Fresh { .. }), "{k}: {v:?}");
        }
        let Some(Verdict::Fresh {
            capture_unix_ns, ..
        }) = last
        else {
            unreachable!()
        };
        // Moved by a day, to within the latency.
        assert!(capture_unix_ns.abs_diff(NOW + 19 * 33 * MS) < 20 * MS);
        assert_eq!(w.stale + w.future, 0);
    }

    #[test]
    fn stale_and_future_messages_are_dropped_and_a_jump_is_learnt_again() {
        let mut w = StampWatch::new(200 * MS, 50 * MS);
        for k in 0..5u64 {
            w.judge(NOW + k * 33 * MS, NOW + k * 33 * MS + 5 * MS);
        }
        assert!(matches!(
            w.judge(NOW, NOW + 500 * MS),
            Verdict::Stale { .. }
        ));
        assert!(matches!(
            w.judge(NOW + 1_600 * MS, NOW + 200 * MS),
            Verdict::Future { .. }
        ));
        assert_eq!((w.stale, w.future), (1, 1));
        // The bag loops: its stamps go back ten seconds and stay there.
        let mut fresh_again = false;
        for k in 0..40u64 {
            let now = NOW + 1_000 * MS + k * 33 * MS;
            let v = w.judge(now - 10_000 * MS, now + 5 * MS);
            fresh_again |= matches!(v, Verdict::Fresh { .. });
        }
        assert_eq!(w.jumps, 1);
        assert!(fresh_again);
        assert!(w.notes.len() == 2, "{:?}", w.notes);
    }
}
