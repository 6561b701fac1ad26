//! Partner juggling with simulated skilled jugglers (paper II-H):
//! consecutive robot catches per session.
//!
//! [`run`] plays [`JuggleSetup::sessions`] sessions of the juggling show,
//! each with a fresh juggler (its own seed) throwing in the balls' colour
//! pattern every [`JuggleSetup::interval_s`], until the figure first fails
//! to hold a ball or after [`JuggleSetup::max_throws`]. The
//! [`JuggleReport`] gives each session's streak, their median and maximum,
//! and how the figure's throws back ended.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::show::Show;

use super::super::WorldConfig;
use super::super::report::HandOutcome;
use super::super::thrower::{Profile, Thrower};
use super::ExperimentError;
use super::catch_run::CatchRun;
use super::throw_back::ThrowBackSummary;

/// Where the juggling report measures the throws back from: the juggler
/// stands where the world puts a guest by default.
const JUGGLER_M: f64 = 2.5;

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
    /// `sessions` sessions of at most 40 throws, one every 1.6 s
    /// (`skyshow experiment juggle`'s defaults).
    pub fn new(show: &Path, sessions: usize, seed: u64) -> JuggleSetup {
        JuggleSetup {
            show: show.to_path_buf(),
            sessions,
            seed,
            max_throws: 40,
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
    pub throw_back: ThrowBackSummary,
    pub wall_s: f64,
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
    let mut sorted = streaks.clone();
    sorted.sort_unstable();
    Ok(JuggleReport {
        sessions: setup.sessions,
        seed: setup.seed,
        interval_s: setup.interval_s,
        max_throws: setup.max_throws,
        median_streak: sorted.get(sorted.len() / 2).copied().unwrap_or(0),
        max_streak: sorted.last().copied().unwrap_or(0),
        streaks,
        throw_back: ThrowBackSummary::of(&backs, JUGGLER_M),
        wall_s: started.elapsed().as_secs_f64(),
    })
}
