//! The soak: hours of a show in the simulator with throws, reloads and
//! sensor faults, to see that nothing wears out.
//!
//! [`run`] plays a show (the catch show, as `skyshow experiment soak` does)
//! against the simulated world through the camera and the ball pipeline, in
//! lockstep, for [`SoakConfig::hours`] of simulated time. Every
//! [`SoakConfig::reload_every_s`] the show's files are loaded, checked and
//! swapped in as a hot reload would (the envelope re-adopts the figure's
//! limits); the sensors go through [`crate::sim::faults::FaultySensors`]. Every
//! [`SoakConfig::sample_every_s`] the process's resident memory is read.
//! The [`SoakReport`] gives the memory over time and its slope over the
//! second half, the ticks and missed ticks, and the catch rate hour by hour.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use crate::clock::{Clock, SimClock};
use crate::figure::Figure;
use crate::output::Tee;
use crate::runtime::{Controller, LoopConfig, StopFlag, TickInput, TickOutput};
use crate::show::Show;
use crate::show::runtime::ShowRuntime;

use super::report::{HandOutcome, ThrowLog};
use super::rig::{Sensing, SimRig};
use crate::sim::faults::{FaultPlan, FaultStats, FaultySensors};
use crate::sim::thrower::Profile;
use crate::sim::{World, WorldConfig};

/// What to soak, and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SoakConfig {
    pub show: PathBuf,
    pub hours: f64,
    pub seed: u64,
    pub profile: Profile,
    /// Seconds between the guest's throws.
    pub throw_interval_s: f64,
    /// Simulated seconds between reloads.
    pub reload_every_s: f64,
    /// Simulated seconds between memory readings.
    pub sample_every_s: f64,
    pub faults: FaultPlan,
}

impl SoakConfig {
    /// The soak: `hours` of the catch show, a throw every 5 s, a
    /// reload every 3 minutes, faults as [`FaultPlan::default`], memory
    /// read every 10 minutes.
    pub fn new(show: &Path, hours: f64, seed: u64) -> SoakConfig {
        SoakConfig {
            show: show.to_path_buf(),
            hours,
            seed,
            profile: Profile::Novice,
            throw_interval_s: 5.0,
            reload_every_s: 180.0,
            sample_every_s: 600.0,
            faults: FaultPlan::default(),
        }
    }
}

/// Errors that stop a soak before it starts.
#[derive(Debug, thiserror::Error)]
pub enum SoakError {
    #[error("{0}")]
    Show(crate::diag::Diagnostics),
    #[error(transparent)]
    Perception(#[from] crate::perception::PerceptionError),
    #[error(transparent)]
    Runtime(#[from] crate::runtime::RuntimeError),
}

/// One simulated hour's throws.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct HourStats {
    pub hour: usize,
    pub throws: usize,
    pub caught: usize,
    pub rate: f64,
}

/// One memory reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MemorySample {
    pub t_h: f64,
    pub rss_mb: f64,
}

/// How the soak went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SoakReport {
    pub config: SoakConfig,
    pub simulated_h: f64,
    pub wall_s: f64,
    pub ticks: u64,
    /// Ticks the loop did not run on time (lockstep: must be 0).
    pub missed_ticks: u64,
    pub overruns: u64,
    /// The run ended otherwise than by running out its time (it must not).
    pub estop: Option<String>,
    pub throws: usize,
    pub caught: usize,
    pub catch_rate: f64,
    pub hours: Vec<HourStats>,
    /// The lowest and highest hourly catch rate.
    pub hourly_rate_range: (f64, f64),
    pub memory: Vec<MemorySample>,
    /// Memory growth over the second half of the run, by least squares.
    pub rss_slope_mb_per_h: Option<f64>,
    pub reloads_accepted: u64,
    pub reloads_refused: u64,
    pub script_errors: u64,
    pub transitions: u64,
    pub faults: FaultStats,
    pub envelope_interventions: u64,
}

/// Resident memory of this process, if the system says (Linux).
pub fn rss_mb() -> Option<f64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: f64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    // SAFETY: `sysconf` only reads a system constant.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
    (page > 0).then(|| pages * page as f64 / (1024.0 * 1024.0))
}

/// The slope of `y` over `x` by least squares (None for fewer than two).
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The show, reloaded on schedule, scored by the world's truth.
struct SoakRun {
    rt: ShowRuntime,
    truth: crate::sim::driver::TruthQueue,
    running: Arc<Figure>,
    log: ThrowLog,
    config: SoakConfig,
    next_reload_s: f64,
    next_sample_s: f64,
    hours: Vec<HourStats>,
    memory: Vec<MemorySample>,
    reloads_accepted: u64,
    reloads_refused: u64,
}

impl Controller for SoakRun {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let now_s = input.t_ns as f64 * 1e-9;
        for o in input.new {
            for t in self.truth.up_to(o.capture_ns + input.clock_start_ns) {
                self.log.observe(&t.events, t.snapshot.t_ns as f64 * 1e-9);
            }
        }
        for r in self.log.take_done() {
            let hour = (r.t_release_s / 3600.0) as usize;
            while self.hours.len() <= hour {
                let h = self.hours.len();
                self.hours.push(HourStats {
                    hour: h,
                    ..HourStats::default()
                });
            }
            let h = &mut self.hours[hour];
            h.throws += 1;
            h.caught += usize::from(r.hand == HandOutcome::Held);
        }
        // The figure's throws back are not scored here.
        self.log.throw_backs.clear();
        if now_s >= self.next_reload_s {
            self.next_reload_s += self.config.reload_every_s;
            match Show::load_for_run(&self.config.show, None, Some(&self.running)) {
                Ok(show) => {
                    self.rt.swap(show, now_s);
                    self.reloads_accepted += 1;
                }
                Err(_) => self.reloads_refused += 1,
            }
        }
        if now_s >= self.next_sample_s {
            self.next_sample_s += self.config.sample_every_s;
            if let Some(mb) = rss_mb() {
                self.memory.push(MemorySample {
                    t_h: now_s / 3600.0,
                    rss_mb: mb,
                });
            }
        }
        let out = self.rt.tick(input);
        self.rt.messages.clear();
        out
    }
}

/// Runs the soak.
pub fn run(config: SoakConfig) -> Result<SoakReport, SoakError> {
    let started = std::time::Instant::now();
    let show = Show::load(&config.show).map_err(SoakError::Show)?;
    let figure = show.figure.clone();
    let colors = show.colors.clone();
    let mut wc = WorldConfig::new(&figure, config.seed, config.profile);
    wc.throw_interval_s = config.throw_interval_s;
    wc.plane_z_m = show.calibration.plane_z_m;
    let sensing = Sensing::for_show(&show);
    let clock: Arc<dyn Clock> = Arc::new(SimClock::new());
    let rig = SimRig::start(
        World::new(figure.clone(), wc.clone()),
        clock.clone(),
        sensing,
    )?;
    let mut run = SoakRun {
        truth: crate::sim::driver::TruthQueue::new(rig.truth().expect("the rig's own tap")),
        log: ThrowLog::new(wc.plane_z_m),
        rt: ShowRuntime::new(show, config.seed),
        running: figure.clone(),
        next_reload_s: config.reload_every_s,
        next_sample_s: 0.0,
        hours: Vec::new(),
        memory: Vec::new(),
        reloads_accepted: 0,
        reloads_refused: 0,
        config: config.clone(),
    };
    let mut sensors = rig.sensors();
    let mut faulty = FaultySensors::new(&mut sensors, config.faults, config.seed, colors);
    let mut output = Tee(vec![Box::new(rig.output())]);
    let ticks = (config.hours * 3600.0 * figure.control_rate_hz).round() as u64;
    let report = SimRig::drive_through(
        &mut faulty,
        clock,
        &figure,
        &mut run,
        &mut output,
        StopFlag::new(),
        LoopConfig {
            max_ticks: Some(ticks),
            ..LoopConfig::default()
        },
    );
    let faults = faulty.stats.clone();
    drop(faulty);
    rig.stop();
    let report = report?;
    for h in &mut run.hours {
        h.rate = h.caught as f64 / h.throws.max(1) as f64;
    }
    // Whole hours only: the last may be a part.
    let full: Vec<&HourStats> = run
        .hours
        .iter()
        .filter(|h| (h.hour as f64) + 1.0 <= config.hours + 1e-9)
        .collect();
    let range = full
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
            (lo.min(h.rate), hi.max(h.rate))
        });
    let half = config.hours / 2.0;
    let second_half: Vec<(f64, f64)> = run
        .memory
        .iter()
        .filter(|m| m.t_h >= half)
        .map(|m| (m.t_h, m.rss_mb))
        .collect();
    let throws: usize = run.hours.iter().map(|h| h.throws).sum();
    let caught: usize = run.hours.iter().map(|h| h.caught).sum();
    Ok(SoakReport {
        simulated_h: report.ticks as f64 / figure.control_rate_hz / 3600.0,
        wall_s: started.elapsed().as_secs_f64(),
        ticks: report.ticks,
        missed_ticks: report.missed_ticks,
        overruns: report.overruns,
        estop: report
            .estop
            .filter(|e| e.reason != crate::runtime::StopReason::OutOfTicks || !e.reached_rest)
            .map(|e| e.to_string()),
        throws,
        caught,
        catch_rate: caught as f64 / throws.max(1) as f64,
        hours: run.hours.clone(),
        hourly_rate_range: if full.is_empty() { (0.0, 0.0) } else { range },
        memory: run.memory.clone(),
        rss_slope_mb_per_h: slope(&second_half),
        reloads_accepted: run.reloads_accepted,
        reloads_refused: run.reloads_refused,
        script_errors: run.rt.script_errors,
        transitions: run.rt.transitions,
        faults,
        envelope_interventions: report.clamps.total(),
        config,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_by_least_squares() {
        assert_eq!(slope(&[(0.0, 1.0)]), None);
        let s = slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]).unwrap();
        assert!((s - 2.0).abs() < 1e-12);
    }

    #[test]
    fn memory_can_be_read() {
        let mb = rss_mb().expect("Linux has /proc/self/statm");
        assert!(mb > 1.0 && mb < 100_000.0, "{mb}");
    }
}
