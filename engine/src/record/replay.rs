//! Replay: a take's camera findings go back into the loop, on the take's
//! own clock, with the recorded show or an edited one.
//!
//! The observations are handed to the show on exactly the ticks that got
//! them in the take ([`ReplaySensors`]), the loop runs in lockstep
//! ([`crate::clock::SimClock`], or [`crate::clock::PacedClock`] to
//! watch it in real time), and the show's random stream starts from the
//! take's seed. A take replayed against its own files therefore makes the
//! same transitions and sends the same setpoints, bit for bit;
//! [`first_divergence`] says where an edited show first does otherwise.
//! The take's accepted reloads are made again on the same ticks, from the
//! versions of the files the take attached when they happened
//! ([`reloads`]). What replay cannot reproduce: ticks the take missed, and
//! a colour switch that would have changed what perception looked for.

use std::collections::VecDeque;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use super::Recorder;
use super::read::Take;
use super::topics::TransitionRecord;
use crate::clock::Clock;
use crate::envelope::SafePose;
use crate::output::{FigureOutput, OutputError, Tee};
use crate::perception::observation::Observation;
use crate::runtime::{
    Controller, LoopConfig, RunReport, RuntimeError, SensorSource, StopFlag, TickInput, TickOutput,
};
use crate::show::Show;
use crate::show::runtime::ShowRuntime;

/// A take's observations, each handed over on the tick that got it.
pub struct ReplaySensors {
    queue: VecDeque<(u64, Observation)>,
}

impl ReplaySensors {
    pub fn new(take: &Take) -> Self {
        ReplaySensors {
            queue: take
                .observations
                .iter()
                .map(|o| (o.t_ns, o.to_observation()))
                .collect(),
        }
    }
}

impl SensorSource for ReplaySensors {
    fn collect(
        &mut self,
        now_ns: u64,
        _lockstep: bool,
        _stop: &StopFlag,
        out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError> {
        // The replay's clock starts at 0: a deadline is its engine time.
        while self.queue.front().is_some_and(|(t, _)| *t <= now_ns) {
            if let Some((_, o)) = self.queue.pop_front() {
                out.push(o);
            }
        }
        Ok(())
    }
    fn set_active_colors(&mut self, _colors: &[String]) {}
}

/// The show under replay, with what it did.
struct Replayed<'a> {
    rt: ShowRuntime,
    /// The take's reloads still to make: engine time and the show.
    reloads: VecDeque<(u64, Show)>,
    recorder: Option<&'a mut Recorder>,
    transitions: Vec<TransitionRecord>,
    lines: Vec<String>,
}

impl Controller for Replayed<'_> {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        while self.reloads.front().is_some_and(|(t, _)| *t <= input.t_ns) {
            if let Some((_, show)) = self.reloads.pop_front() {
                self.rt.swap(show, input.t_ns as f64 * 1e-9);
            }
        }
        let out = self.rt.tick(input);
        for t in std::mem::take(&mut self.rt.history) {
            if let Some(r) = self.recorder.as_deref() {
                r.transition(input.t_ns, &t);
            }
            self.transitions.push((&t).into());
        }
        for m in std::mem::take(&mut self.rt.messages) {
            if let Some(r) = self.recorder.as_deref() {
                r.log((m.t_s * 1e9) as u64, &m.text);
            }
            self.lines.push(format!("[{:8.2} s] {}", m.t_s, m.text));
        }
        let view = self.rt.view();
        if let Some(r) = self.recorder.as_deref_mut() {
            r.tick(input, &view, &out.pose);
        }
        out
    }
}

/// The setpoints a replay sent.
#[derive(Default)]
struct Capture(Vec<(u64, Vec<f64>)>);

impl FigureOutput for Capture {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        self.0.push((t_ns, pose.pose().rad.clone()));
        Ok(())
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
    fn alive(&self) -> bool {
        true
    }
}

/// What a replay did.
pub struct ReplayRun {
    pub transitions: Vec<TransitionRecord>,
    pub safe: Vec<(u64, Vec<f64>)>,
    /// The show's lines, as the console prints them.
    pub lines: Vec<String>,
    pub report: RunReport,
}

/// Replays `take` against `rt` (the recorded show or an edited one,
/// started from the take's seed) on `clock`, recording to `recorder` if
/// given. Runs as many ticks as the take's show ran, then eases to rest
/// as the take did.
pub fn replay(
    take: &Take,
    mut rt: ShowRuntime,
    reloads: Vec<(u64, Show)>,
    clock: Arc<dyn Clock>,
    recorder: Option<&mut Recorder>,
    stop: StopFlag,
) -> Result<ReplayRun, RuntimeError> {
    rt.keep_history = true;
    let figure = rt.show.figure.clone();
    let ticks = take.ticks.last().map_or(0, |t| t.tick + 1);
    let mut sensors = ReplaySensors::new(take);
    let mut capture = Capture::default();
    let record_out = recorder.as_ref().map(|r| r.output());
    let mut controller = Replayed {
        rt,
        reloads: reloads.into(),
        recorder,
        transitions: Vec::new(),
        lines: Vec::new(),
    };
    // The show's first state is entered before the first tick.
    controller
        .transitions
        .extend(controller.rt.history.drain(..).map(|t| (&t).into()));
    let report = {
        let mut outs: Vec<Box<dyn FigureOutput>> = Vec::new();
        if let Some(o) = record_out {
            outs.push(Box::new(o));
        }
        let mut tee = Tee(outs);
        let mut both = Both(&mut capture, &mut tee);
        crate::runtime::drive(
            &mut sensors,
            clock,
            &figure,
            &mut controller,
            &mut both,
            stop,
            LoopConfig {
                max_ticks: Some(ticks),
                ..LoopConfig::default()
            },
        )?
    };
    Ok(ReplayRun {
        transitions: controller.transitions,
        safe: capture.0,
        lines: controller.lines,
        report,
    })
}

/// Two outputs at once.
struct Both<'a>(&'a mut Capture, &'a mut Tee);

impl FigureOutput for Both<'_> {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        self.0.send(t_ns, pose)?;
        self.1.send(t_ns, pose)
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        self.1.flush()
    }
    fn alive(&self) -> bool {
        true
    }
    fn adopt(&mut self, figure: &crate::figure::Figure) {
        self.1.adopt(figure);
    }
    fn standby(&mut self) -> Option<Box<dyn crate::output::Standby>> {
        self.1.standby()
    }
}

/// Where a replay first did otherwise than its take.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    pub t_s: f64,
    pub what: String,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.2} s: {}", self.t_s, self.what)
    }
}

fn arrow(t: &TransitionRecord) -> String {
    format!("{} -> {} ({})", t.from, t.to, t.why)
}

/// The first transition that differs (in its time, its states or its
/// trigger), and the first tick whose setpoints differ at all; each None if
/// the replay matched the take.
pub fn first_divergence(take: &Take, run: &ReplayRun) -> (Option<Divergence>, Option<Divergence>) {
    let rec = &take.transitions;
    let now = &run.transitions;
    let mut transition = None;
    let n = if take.truncated.is_some() {
        rec.len()
    } else {
        rec.len().max(now.len())
    };
    for k in 0..n {
        match (rec.get(k), now.get(k)) {
            (Some(a), Some(b)) if same_decision(a, b) => continue,
            (Some(a), Some(b)) => {
                let what = if a.from == b.from && a.to == b.to && a.why == b.why {
                    format!(
                        "{} recorded at {:.2} s, now at {:.2} s",
                        arrow(a),
                        a.t_s,
                        b.t_s
                    )
                } else if a.t_s.to_bits() == b.t_s.to_bits() {
                    format!("{} recorded, {} now", arrow(a), arrow(b))
                } else {
                    format!("{} recorded, {} at {:.2} s now", arrow(a), arrow(b), b.t_s)
                };
                transition = Some(Divergence {
                    t_s: a.t_s.min(b.t_s),
                    what,
                });
            }
            (Some(a), None) => {
                transition = Some(Divergence {
                    t_s: a.t_s,
                    what: format!("{} recorded, nothing now", arrow(a)),
                })
            }
            (None, Some(b)) => {
                transition = Some(Divergence {
                    t_s: b.t_s,
                    what: format!("nothing recorded, {} now", arrow(b)),
                })
            }
            (None, None) => {}
        }
        break;
    }
    let joints = take.joints();
    let mut setpoints = None;
    // A take cut short (a killed run) is compared as far as it goes.
    let n = if take.truncated.is_some() {
        take.safe.len().min(run.safe.len())
    } else {
        take.safe.len().max(run.safe.len())
    };
    for k in 0..n {
        match (take.safe.get(k), run.safe.get(k)) {
            (Some(a), Some(b)) if a.0 == b.0 && bitwise_eq(&a.1, &b.1) => continue,
            (Some(a), Some(b)) if a.0 == b.0 => {
                let (j, x, y) =
                    a.1.iter()
                        .zip(&b.1)
                        .enumerate()
                        .find(|(_, (x, y))| x.to_bits() != y.to_bits())
                        .map(|(j, (x, y))| (j, *x, *y))
                        .unwrap_or((0, f64::NAN, f64::NAN));
                let name = joints
                    .get(j)
                    .cloned()
                    .unwrap_or_else(|| format!("joint {j}"));
                setpoints = Some(Divergence {
                    t_s: a.0 as f64 * 1e-9,
                    what: format!("the setpoints differ: {name} {x:?} rad recorded, {y:?} rad now"),
                });
            }
            (a, b) => {
                let t = a.or(b).map_or(0, |s| s.0);
                setpoints = Some(Divergence {
                    t_s: t as f64 * 1e-9,
                    what: format!(
                        "the take has {} setpoints, the replay {}",
                        take.safe.len(),
                        run.safe.len()
                    ),
                });
            }
        }
        break;
    }
    (transition, setpoints)
}

/// The same transition at the same time for the same reasons (where it
/// is written may differ: a replayed show is read from elsewhere).
fn same_decision(a: &TransitionRecord, b: &TransitionRecord) -> bool {
    a.t_s.to_bits() == b.t_s.to_bits()
        && a.from == b.from
        && a.to == b.to
        && a.why == b.why
        && a.guard == b.guard
        && a.cues == b.cues
        // The vars after it, where both have them (a take from before
        // vars, or a show without them, compares the rest).
        && (a.vars == b.vars || a.vars.is_empty() || b.vars.is_empty())
}

fn bitwise_eq(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Writes the take's attached files under `dir`, each at its recorded
/// absolute path below it, and returns where the take's show file went.
/// A name that is not an absolute path without `..` is refused.
pub fn unpack(take: &Take, dir: &Path) -> Result<PathBuf, String> {
    let inside = |name: &str| inside(dir, name);
    for (name, data) in &take.files {
        let to = inside(name)?;
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::write(&to, data).map_err(|e| format!("{}: {e}", to.display()))?;
    }
    let show = take
        .run
        .get("show")
        .ok_or_else(|| "the take does not say which show it ran (a take of `skyshow sim` has none: replay takes of `skyshow run`)".to_string())?;
    if !take.files.contains_key(show) {
        return Err(format!(
            "the take does not carry its show file {}",
            crate::diag::quote(show)
        ));
    }
    inside(show)
}

/// The shows of the take's accepted reloads, in order, each with the
/// engine time it took over: the files unpacked under `dir` (see
/// [`unpack`]) are brought to each reload's versions in turn and loaded.
pub fn reloads(
    take: &Take,
    dir: &Path,
    show_path: &Path,
    variant: Option<&str>,
) -> Result<Vec<(u64, Show)>, String> {
    let mut out = Vec::new();
    for r in take.reloads.iter().filter(|r| r.accepted) {
        for (_, name, data) in take.versions.iter().filter(|v| v.0 == r.t_ns) {
            let to = inside(dir, name)?;
            std::fs::write(&to, data).map_err(|e| format!("{}: {e}", to.display()))?;
        }
        let show = Show::load_variant(show_path, variant).map_err(|d| {
            format!(
                "the reload at {:.2} s was accepted in the take but its files do not load now:\n{d}",
                r.t_s
            )
        })?;
        out.push((r.t_ns, show));
    }
    Ok(out)
}

/// Where a file the take names goes under `dir`: an absolute path without
/// `..`, or it is refused.
fn inside(dir: &Path, name: &str) -> Result<PathBuf, String> {
    let p = Path::new(name);
    if !p.is_absolute() || p.components().any(|c| matches!(c, Component::ParentDir)) {
        return Err(format!(
            "the take names a file `{}` that replay will not write",
            crate::diag::quote(name)
        ));
    }
    Ok(dir.join(p.strip_prefix("/").unwrap_or(p)))
}

/// Whether the regular file at `path` holds `data` (a name in a take may
/// point at a device or a FIFO: those are never read).
fn same_bytes(path: &Path, data: &[u8]) -> std::io::Result<bool> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    // The kernel's files (`/proc/kmsg` says it is a regular file of no
    // bytes, and blocks a read) are never a show's.
    if ["/proc", "/sys", "/dev"]
        .iter()
        .any(|p| path.starts_with(p))
    {
        return Ok(false);
    }
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() || meta.len() != data.len() as u64 {
        return Ok(false);
    }
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    if !file.metadata()?.is_file() {
        return Ok(false);
    }
    let mut now = Vec::with_capacity(data.len());
    file.take(data.len() as u64 + 1).read_to_end(&mut now)?;
    Ok(now == data)
}

/// The take's files that differ from the files on disk at their paths
/// (changed, or missing), with how.
pub fn changed_on_disk(take: &Take) -> Vec<String> {
    take.files
        .iter()
        .filter_map(|(name, data)| match same_bytes(Path::new(name), data) {
            Ok(true) => None,
            Ok(false) => Some(format!(
                "{} (changed since the take)",
                crate::diag::quote(name)
            )),
            Err(_) => Some(format!("{} (not on disk)", crate::diag::quote(name))),
        })
        .collect()
}
