//! How the figure's throws back ended for the guest: the `throw_back`
//! part of the catch and juggling reports.
//!
//! [`ThrowBackSummary::of`] sums up the simulator's [`ThrowBack`] records
//! (one per ball the figure threw) for a guest standing `guest_m` in front
//! of the figure: how many the guest caught, how many landed short of them
//! or past them, and how fast the caught ones arrived.

use serde::Serialize;

use super::super::report::{ThrowBack, quantile};

/// How the figure's throws ended for a guest `guest_m` away.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThrowBackSummary {
    pub guest_m: f64,
    pub throws: usize,
    pub guest_caught: usize,
    pub rate: f64,
    pub landed_short: usize,
    pub landed_past: usize,
    /// The median landing distance (`null`: none landed).
    pub landed_x_m_median: Option<f64>,
    /// The caught balls' speeds at the guest's hands (`null`: none caught).
    pub caught_speed_mps: Option<CaughtSpeed>,
    /// The first throw's release (`null`: no throw).
    pub release: Option<Release>,
}

/// Speeds of the balls the guest caught.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CaughtSpeed {
    pub median: f64,
    pub max: f64,
}

/// Where and how fast a throw left the figure's hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Release {
    /// Position, metres.
    pub m: [f64; 3],
    /// Velocity, metres per second.
    pub mps: [f64; 3],
}

impl ThrowBackSummary {
    /// Caught, or where they landed (short of the guest or past them).
    pub fn of(backs: &[ThrowBack], guest_m: f64) -> ThrowBackSummary {
        let caught = backs.iter().filter(|b| b.guest_caught).count();
        let mut landed_x: Vec<f64> = backs
            .iter()
            .filter_map(|b| b.landing.map(|p| p.x_m))
            .collect();
        landed_x.sort_by(f64::total_cmp);
        let mut speeds: Vec<f64> = backs.iter().filter_map(|b| b.caught_speed_mps).collect();
        speeds.sort_by(f64::total_cmp);
        ThrowBackSummary {
            guest_m,
            throws: backs.len(),
            guest_caught: caught,
            rate: caught as f64 / backs.len().max(1) as f64,
            landed_short: landed_x.iter().filter(|x| **x < guest_m).count(),
            landed_past: landed_x.iter().filter(|x| **x >= guest_m).count(),
            landed_x_m_median: (!landed_x.is_empty()).then(|| quantile(&landed_x, 0.5)),
            caught_speed_mps: (!speeds.is_empty()).then(|| CaughtSpeed {
                median: quantile(&speeds, 0.5),
                max: quantile(&speeds, 1.0),
            }),
            release: backs.first().map(|b| Release {
                m: b.release_m,
                mps: b.release_mps,
            }),
        }
    }
}
