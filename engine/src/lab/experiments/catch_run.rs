//! The controller the catch and juggling experiments run: a show's
//! runtime, plus the simulator's truth about every throw.
//!
//! [`CatchRun::run`] plays a loaded show against a fresh simulated world
//! (camera and ball pipeline in the loop, lockstep, 30 Hz) until the world's
//! throws are done, or the first ball the hand did not hold. Meanwhile it
//! follows each throw through the world's events ([`ThrowLog`]: released,
//! crossed the plane, held or dropped, thrown back) and keeps the show's
//! last anticipated catch of every throw it tracked. The show's transitions
//! stay in its history ([`ShowRuntime::history`]), from which the
//! experiments read its verdicts.

use std::collections::BTreeMap;

use crate::prediction::CatchPrediction;
use crate::record::{RecordConfig, Recorder};
use crate::runtime::{Controller, StopFlag, TickInput, TickOutput};
use crate::show::Show;
use crate::show::runtime::ShowRuntime;

use super::super::report::{HandOutcome, ThrowLog, ThrowRecord};
use super::super::rig::{self, Sensing, SimRun};
use super::ExperimentError;
use crate::sim::WorldConfig;
use crate::sim::driver::TruthQueue;

/// The catch show plus the simulator's per-throw truth.
pub(crate) struct CatchRun {
    pub rt: ShowRuntime,
    pub log: ThrowLog,
    truth: TruthQueue,
    /// Throws finished so far (the rest are still open in `log`).
    pub records: Vec<ThrowRecord>,
    /// The last anticipated catch of each tracked throw, by the tracker's
    /// count (the paper recorded it for every toss, III).
    pub anticipated: BTreeMap<u64, CatchPrediction>,
    throws: usize,
    stop_on_miss: bool,
    /// The take, if the run is recorded, and how many of the show's
    /// transitions it has so far.
    recorder: Option<Recorder>,
    recorded_transitions: usize,
}

impl CatchRun {
    /// Runs `show` in the simulated world `wc` (camera and ball pipeline
    /// looking for `colors`) until `wc.max_throws` throws are done, or the
    /// first one the hand did not hold if `stop_on_miss`; recorded as a
    /// take if `record` says where.
    pub fn run(
        show: Show,
        wc: WorldConfig,
        colors: Vec<String>,
        seed: u64,
        stop_on_miss: bool,
        record: Option<RecordConfig>,
    ) -> Result<CatchRun, ExperimentError> {
        let recorder = record
            .map(Recorder::start)
            .transpose()
            .map_err(|e| ExperimentError::Record(e.to_string()))?;
        let figure = show.figure.clone();
        let throws = wc.max_throws.unwrap_or(0);
        let mut sensing = Sensing::for_show(&show);
        if let Sensing::Camera { colors: c, .. } = &mut sensing {
            *c = colors;
        }
        let (tap, truth) = crossbeam::channel::unbounded();
        let mut run = CatchRun {
            truth: TruthQueue::new(truth),
            log: ThrowLog::new(wc.plane_z_m),
            rt: {
                let mut rt = ShowRuntime::new(show, seed);
                rt.keep_history = true;
                rt
            },
            records: Vec::new(),
            anticipated: BTreeMap::new(),
            throws,
            stop_on_miss,
            recorded_transitions: 0,
            recorder,
        };
        let extra = run
            .recorder
            .as_ref()
            .map(|r| Box::new(r.output()) as Box<dyn crate::output::FigureOutput>);
        let ticks = ((throws as f64 * wc.throw_interval_s + 10.0) * figure.control_rate_hz) as u64;
        rig::run_tapped(
            &figure,
            wc,
            sensing,
            SimRun {
                controller: &mut run,
                truth: Some(tap),
            },
            ticks,
            extra,
            StopFlag::new(),
        )?;
        if let Some(r) = run.recorder.take()
            && let Some(why) = r.finish(std::time::Duration::from_secs(30)).stopped
        {
            return Err(ExperimentError::Record(why));
        }
        Ok(run)
    }
}

impl Controller for CatchRun {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        for o in input.new {
            for t in self.truth.up_to(o.capture_ns + input.clock_start_ns) {
                self.log.observe(&t.events, t.snapshot.t_ns as f64 * 1e-9);
                if let Some(r) = &self.recorder {
                    let t_ns = t.capture_ns.saturating_sub(input.clock_start_ns);
                    r.truth(t_ns, t.to_json(t_ns));
                }
            }
        }
        self.records.extend(self.log.take_done());
        if let Some(r) = &self.recorder {
            for m in &self.rt.messages {
                r.log((m.t_s.max(0.0) * 1e9) as u64, &m.text);
            }
        }
        self.rt.messages.clear();
        let out = self.rt.tick(input);
        if let Some(r) = &mut self.recorder {
            for t in &self.rt.history[self.recorded_transitions..] {
                r.transition(input.t_ns, t);
            }
            self.recorded_transitions = self.rt.history.len();
            r.tick(input, &self.rt.view(), &out.pose);
        }
        if let Some(p) = self.rt.catch_prediction() {
            self.anticipated.insert(self.rt.throws_tracked, p);
        }
        out
    }
    fn done(&self) -> bool {
        self.records.len() >= self.throws
            || (self.stop_on_miss && self.records.iter().any(|r| r.hand != HandOutcome::Held))
    }
}
