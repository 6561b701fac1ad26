//! Frame times from outside the engine: the one rule every source obeys.
//!
//! A camera frame carries the time it was captured: a `frames.csv` row's
//! `t_s`, an OpenNI2 frame's device timestamp, a network message's header
//! stamp. Before such a time becomes an engine time (integer nanoseconds on
//! the injected clock) it passes [`FrameTimes::check`]: a finite number of
//! seconds, at most [`MAX_ABS_S`] from zero (Unix times are fine, `1e300`
//! is not), strictly after the previous frame's, and at most [`MAX_SPAN_S`]
//! after the first frame's. What comes out is the offset from the first
//! frame in nanoseconds, at most a day's worth, so no arithmetic on it can
//! overflow, saturate or wrap whatever the file or the network says.
//!
//! Called by the sequence reader (`perception::sequence`, once per row),
//! the OpenNI2 backend (per frame) and every later source of stamps.

/// The largest time from zero a frame may carry, seconds (about the year
/// 2286 as a Unix time).
pub const MAX_ABS_S: f64 = 1e10;

/// The longest a take may span from its first frame to its last, seconds.
pub const MAX_SPAN_S: f64 = 86_400.0;

/// Why a frame time was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StampError {
    #[error("the time `{0}` is not a finite number of seconds")]
    NotFinite(String),
    #[error("the time {} s is further from 0 than a camera's clock goes ({} s)", crate::diag::num(*.0), crate::diag::num(MAX_ABS_S))]
    Absurd(f64),
    #[error("the time {} s is not after the previous frame's ({} s)", crate::diag::num(*.t_s), crate::diag::num(*.previous_s))]
    NotIncreasing { t_s: f64, previous_s: f64 },
    #[error("the time {} s is {} s after the first frame's: a take spans at most a day ({} s)", crate::diag::num(*.t_s), crate::diag::num(*.after_s), MAX_SPAN_S)]
    TooLong { t_s: f64, after_s: f64 },
}

/// The frame times of one source, checked one after the other.
#[derive(Debug, Clone, Default)]
pub struct FrameTimes {
    first_s: Option<f64>,
    previous_s: Option<f64>,
}

impl FrameTimes {
    pub fn new() -> Self {
        FrameTimes::default()
    }

    /// Checks the next frame's time, seconds; its offset from the first
    /// frame's, nanoseconds (0 for the first).
    pub fn check(&mut self, t_s: f64) -> Result<u64, StampError> {
        if !t_s.is_finite() {
            return Err(StampError::NotFinite(t_s.to_string()));
        }
        if t_s.abs() > MAX_ABS_S {
            return Err(StampError::Absurd(t_s));
        }
        if let Some(previous_s) = self.previous_s
            && t_s <= previous_s
        {
            return Err(StampError::NotIncreasing { t_s, previous_s });
        }
        let first_s = *self.first_s.get_or_insert(t_s);
        let after_s = t_s - first_s;
        if after_s > MAX_SPAN_S {
            return Err(StampError::TooLong { t_s, after_s });
        }
        self.previous_s = Some(t_s);
        Ok(offset_ns(after_s))
    }

    /// Parses and checks a time written in a file (`t_s` of a CSV row).
    pub fn check_text(&mut self, text: &str) -> Result<u64, StampError> {
        let t_s = text
            .trim()
            .parse::<f64>()
            .map_err(|_| StampError::NotFinite(crate::diag::quote(text)))?;
        self.check(t_s)
    }

    /// The first frame's time, once one was checked.
    pub fn first_s(&self) -> Option<f64> {
        self.first_s
    }
}

/// Seconds after the first frame (0 to [`MAX_SPAN_S`]) as nanoseconds.
fn offset_ns(after_s: f64) -> u64 {
    (after_s.clamp(0.0, MAX_SPAN_S) * 1e9).round() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordinary_takes_pass_with_their_offsets() {
        let mut t = FrameTimes::new();
        assert_eq!(t.check(1_734_000_000.0), Ok(0));
        assert_eq!(t.check(1_734_000_000.5), Ok(500_000_000));
        let mut t = FrameTimes::new();
        assert_eq!(t.check(0.0), Ok(0));
        assert_eq!(t.check(1.0 / 30.0), Ok(33_333_333));
    }

    #[test]
    fn absurd_and_backward_times_are_refused() {
        let mut t = FrameTimes::new();
        assert!(matches!(t.check(f64::NAN), Err(StampError::NotFinite(_))));
        assert!(matches!(t.check(1e300), Err(StampError::Absurd(_))));
        assert!(matches!(t.check(-2e10), Err(StampError::Absurd(_))));
        assert_eq!(t.check(2.0), Ok(0));
        assert!(matches!(
            t.check(2.0),
            Err(StampError::NotIncreasing { .. })
        ));
        assert!(matches!(
            t.check(1.0),
            Err(StampError::NotIncreasing { .. })
        ));
        let e = t.check(1.8e10).unwrap_err();
        assert!(matches!(e, StampError::Absurd(_)), "{e}");
        let e = t.check(100_000.0).unwrap_err();
        assert!(e.to_string().contains("at most a day"), "{e}");
        // A refused time does not move the previous one.
        assert_eq!(t.check(3.0), Ok(1_000_000_000));
        assert!(matches!(
            t.check_text("1e999"),
            Err(StampError::NotFinite(_))
        ));
        assert!(matches!(t.check_text("x"), Err(StampError::NotFinite(_))));
    }
}
