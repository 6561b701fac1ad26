//! Partner juggling with simulated skilled jugglers (paper II-H):
//! consecutive robot catches per session.
//!
//! [`run`] plays [`JuggleSetup::sessions`] sessions of the juggling show,
//! each with a fresh juggler (its own seed) throwing in the balls' colour
//! pattern every [`JuggleSetup::interval_s`], until the figure first fails
//! to hold a ball or after [`JuggleSetup::max_throws`]. The
//! [`JuggleReport`] gives each session's streak, their distribution (how
//! many reached the cap, the per-throw catch rate they imply) and how the
//! figure's throws back ended.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::show::Show;

use super::super::report::HandOutcome;
use super::ExperimentError;
use super::catch_run::CatchRun;
use super::throw_back::ThrowBackSummary;
use crate::sim::WorldConfig;
use crate::sim::thrower::{Profile, Thrower};

/// Where the juggling report measures the throws back from: the juggler
/// stands where the world puts a guest by default.
const JUGGLER_M: f64 = 2.5;

/// A session's default cap: high enough that the streaks, not the cap,
/// decide the median (at 40 most sessions reached it).
pub const MAX_THROWS: usize = 200;

/// Sessions of partner juggling.
#[derive(Debug, Clone, PartialEq)]
pub struct JuggleSetup {
    pub show: PathBuf,
    pub sessions: usize,
    pub seed: u64,
    /// A session ends after this many throws if the figure has not missed.
    pub max_throws: usize,
    /// Seconds between the juggler's throws.
    pub interval_s: f64,
}

impl JuggleSetup {
    /// `sessions` sessions of at most [`MAX_THROWS`] throws, one every
    /// 1.6 s (`skyshow experiment juggle`'s defaults).
    pub fn new(show: &Path, sessions: usize, seed: u64) -> JuggleSetup {
        JuggleSetup {
            show: show.to_path_buf(),
            sessions,
            seed,
            max_throws: MAX_THROWS,
            interval_s: 1.6,
        }
    }
}

/// How the juggling went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JuggleReport {
    pub sessions: usize,
    pub seed: u64,
    pub interval_s: f64,
    pub max_throws: usize,
    /// Each session's consecutive catches from its start.
    pub streaks: Vec<usize>,
    pub median_streak: usize,
    pub max_streak: usize,
    pub distribution: StreakDistribution,
    pub throw_back: ThrowBackSummary,
    pub wall_s: f64,
}

/// How the streaks spread.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StreakDistribution {
    pub min: usize,
    pub p10: usize,
    pub p25: usize,
    pub median: usize,
    pub p75: usize,
    pub p90: usize,
    pub max: usize,
    pub mean: f64,
    /// Sessions that reached `max_throws` without a miss (their streaks
    /// are lower bounds).
    pub capped: usize,
    /// Catches over throws tried, each session's ending miss counted:
    /// the per-throw catch rate the streaks imply.
    pub catch_rate_per_throw: f64,
}

impl StreakDistribution {
    /// Of `streaks` from sessions capped at `cap`.
    pub fn of(streaks: &[usize], cap: usize) -> StreakDistribution {
        let mut s = streaks.to_vec();
        s.sort_unstable();
        let at = |q: f64| {
            s.get(((q * s.len() as f64) as usize).min(s.len().saturating_sub(1)))
                .copied()
                .unwrap_or(0)
        };
        let capped = s.iter().filter(|&&k| k >= cap).count();
        let caught: usize = s.iter().sum();
        let tried = caught + (s.len() - capped);
        StreakDistribution {
            min: s.first().copied().unwrap_or(0),
            p10: at(0.1),
            p25: at(0.25),
            median: at(0.5),
            p75: at(0.75),
            p90: at(0.9),
            max: s.last().copied().unwrap_or(0),
            mean: if s.is_empty() {
                0.0
            } else {
                caught as f64 / s.len() as f64
            },
            capped,
            catch_rate_per_throw: if tried == 0 {
                0.0
            } else {
                caught as f64 / tried as f64
            },
        }
    }
}

/// Runs the sessions: each a fresh juggler (seed), throwing in the colour
/// pattern until the robot first fails to hold a ball.
pub fn run(setup: &JuggleSetup) -> Result<JuggleReport, ExperimentError> {
    let started = std::time::Instant::now();
    let mut streaks = Vec::new();
    let mut backs = Vec::new();
    for k in 0..setup.sessions {
        let s = setup.seed.wrapping_mul(1000).wrapping_add(k as u64);
        let show = Show::load(&setup.show).map_err(ExperimentError::Show)?;
        let figure = show.figure.clone();
        let mut wc = WorldConfig::new(&figure, s, Profile::Juggler);
        wc.max_throws = Some(setup.max_throws);
        wc.throw_interval_s = setup.interval_s;
        wc.plane_z_m = show.calibration.plane_z_m;
        let colors: Vec<String> = Thrower::JUGGLING_COLORS
            .iter()
            .map(|c| c.to_string())
            .collect();
        let mut run = CatchRun::run(show, wc, colors, s, true, None)?;
        backs.extend(run.log.throw_backs.iter().copied());
        let mut records = std::mem::take(&mut run.records);
        records.sort_by_key(|r| r.throw);
        let streak = records
            .iter()
            .take_while(|r| r.hand == HandOutcome::Held)
            .count();
        streaks.push(streak);
    }
    let distribution = StreakDistribution::of(&streaks, setup.max_throws);
    Ok(JuggleReport {
        sessions: setup.sessions,
        seed: setup.seed,
        interval_s: setup.interval_s,
        max_throws: setup.max_throws,
        median_streak: distribution.median,
        max_streak: distribution.max,
        distribution,
        streaks,
        throw_back: ThrowBackSummary::of(&backs, JUGGLER_M),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distribution_counts_capped_sessions_and_the_rate_they_imply() {
        let d = StreakDistribution::of(&[3, 200, 10, 200, 1], 200);
        assert_eq!((d.min, d.median, d.max, d.capped), (1, 10, 200, 2));
        // 414 caught; 3 sessions ended by a miss.
        assert!((d.catch_rate_per_throw - 414.0 / 417.0).abs() < 1e-12);
        assert!((d.mean - 82.8).abs() < 1e-12);
    }
}
