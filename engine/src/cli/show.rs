//! `skyshow run`, `skyshow check`, `skyshow graph`: shows from the command line.
//!
//! `run SHOW` runs a show against the simulator (real time, or `--fast`),
//! printing every transition, script log line, error and reload as it
//! happens, and a status line (state, last transition and why, throws,
//! catches and misses) every few seconds. `check SHOW...` validates shows
//! with everything they use and prints `file:line:col: error: message`
//! lines. `graph SHOW` prints the state graph for Graphviz or Mermaid.

use std::path::PathBuf;
use std::sync::Arc;

use clap::{Args, ValueEnum};

use super::args;

use skyshow::output;
use skyshow::runtime::{
    Clock, Controller, LoopConfig, RealClock, SimClock, StopFlag, TickInput, TickOutput,
};
use skyshow::show::Show;
use skyshow::show::reload::Reloader;
use skyshow::show::runtime::ShowRuntime;
use skyshow::sim::report::{HandOutcome, ThrowLog};
use skyshow::sim::rig::{Sensing, SimRig};
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The show file.
    pub show: PathBuf,
    /// Run as fast as the CPU allows instead of in real time.
    #[arg(long)]
    pub fast: bool,
    /// Stop after this many throws (default: run until Ctrl-C).
    #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>)]
    pub throws: Option<usize>,
    #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value = "novice")]
    pub profile: Profile,
    /// Seconds between the guest's throws.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.6, 600.0, "s"))]
    pub interval_s: Option<f64>,
    /// Where setpoints go: `sim`, `log:FILE`, or both.
    #[arg(long, default_value = "sim")]
    pub output: String,
    /// Do not watch the show's files for changes.
    #[arg(long)]
    pub no_reload: bool,
    /// Seconds between status lines (0: none).
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.0, 3600.0, "s"), default_value_t = 5.0)]
    pub status_s: f64,
    /// Run one of the show's `variants:` (for example `paper`).
    #[arg(long)]
    pub variant: Option<String>,
    /// How far in front of the figure the simulated guest sits.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(1.0, 5.0, "m"), default_value_t = 2.5)]
    pub guest_m: f64,
}

/// The show plus the console: messages, status, reloads, the sim's truth.
struct Console {
    rt: ShowRuntime,
    reloader: Option<Reloader>,
    log: ThrowLog,
    /// The simulator's truth, for its verdict on each throw.
    truth: skyshow::sim::driver::TruthQueue,
    caught: usize,
    missed: usize,
    done_throws: usize,
    max_throws: Option<usize>,
    status_s: f64,
    next_status_s: f64,
    /// Where the lines go, without ever holding up a tick.
    term: super::console::Terminal,
}

impl Console {
    fn print(&mut self) {
        for m in std::mem::take(&mut self.rt.messages) {
            self.term.line(format!(
                "[{:8.2} s] {}",
                m.t_s,
                skyshow::diag::printable_lines(&m.text)
            ));
        }
    }
}

impl Controller for Console {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let now_s = input.t_ns as f64 * 1e-9;
        if let Some(r) = &mut self.reloader {
            for event in r.poll() {
                match event {
                    Ok(show) => self.rt.swap(*show, now_s),
                    Err(text) => self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                        t_s: now_s,
                        text: format!(
                            "reload refused, the last good version keeps running:\n{text}"
                        ),
                    }),
                }
            }
        }
        for o in input.new {
            for t in self.truth.up_to(o.capture_ns) {
                self.log.observe(&t.events);
            }
        }
        // The figure's throws back are not reported here.
        self.log.throw_backs.clear();
        for r in self.log.take_done() {
            self.done_throws += 1;
            let verdict = if r.hand == HandOutcome::Held {
                self.caught += 1;
                "caught"
            } else {
                self.missed += 1;
                "missed"
            };
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: format!("sim: throw {} {verdict} ({:?})", r.throw, r.hand),
            });
        }
        let out = self.rt.tick(input);
        if self.status_s > 0.0 && now_s >= self.next_status_s {
            self.next_status_s = now_s + self.status_s;
            let last = self
                .rt
                .last_transition
                .as_ref()
                .map(|t| format!("{} -> {} ({}) at {:.1} s", t.from, t.to, t.why, t.t_s))
                .unwrap_or_default();
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: format!(
                    "status: state {}, last {last}; throws {}, caught {}, missed {}, script errors {}",
                    self.rt.state(),
                    self.done_throws,
                    self.caught,
                    self.missed,
                    self.rt.script_errors
                ),
            });
        }
        self.print();
        out
    }

    fn done(&self) -> bool {
        self.max_throws.is_some_and(|n| self.done_throws >= n)
    }
}

pub fn run(a: RunArgs) -> anyhow::Result<i32> {
    let show = match Show::load_variant(&a.show, a.variant.as_deref()) {
        Ok(s) => s,
        Err(d) => {
            errln!("{d}");
            return Ok(1);
        }
    };
    let figure = show.figure.clone();
    let mut config = WorldConfig::new(&figure, a.seed, a.profile);
    config.max_throws = a.throws;
    config.plane_z_m = show.calibration.plane_z_m;
    anyhow::ensure!(
        (1.0..=5.0).contains(&a.guest_m),
        "--guest-m must be from 1 to 5 m"
    );
    config.guest_distance_m = a.guest_m;
    if let Some(s) = a.interval_s {
        anyhow::ensure!(
            s.is_finite() && s > 0.5,
            "--interval-s must be more than 0.5 s"
        );
        config.throw_interval_s = s;
    }
    let log = ThrowLog::new(config.plane_z_m);
    let world = World::new(figure.clone(), config);
    let clock: Arc<dyn Clock> = if a.fast {
        Arc::new(SimClock::new())
    } else {
        Arc::new(RealClock::new())
    };
    let sensing = Sensing::for_show(&show);
    let rig = SimRig::start(world, clock.clone(), sensing)?;
    let specs = output::parse_specs(&a.output)?;
    let mut outputs = output::build(&specs, &figure, Some(Box::new(rig.output())), &show.sources)?;
    let reloader = if a.no_reload {
        None
    } else {
        Some(Reloader::watch(&show)?)
    };
    outln!(
        "skyshow run: `{}` ({} states), {}, ik {:?}, estimator {}; Ctrl-C stops{}",
        show.name,
        show.states.len(),
        if a.fast {
            "as fast as the CPU allows"
        } else {
            "in real time"
        },
        show.ik,
        show.estimator,
        if reloader.is_some() {
            "; edit the show's files to reload them"
        } else {
            ""
        }
    );
    let mut console = Console {
        rt: ShowRuntime::new(show, a.seed),
        reloader,
        log,
        truth: skyshow::sim::driver::TruthQueue::new(rig.truth().expect("the rig's own tap")),
        caught: 0,
        missed: 0,
        done_throws: 0,
        max_throws: a.throws,
        status_s: a.status_s,
        next_status_s: a.status_s,
        term: super::console::Terminal::stdout(),
    };
    console.print();
    let stop = StopFlag::new();
    stop.install_signal_handlers()?;
    let report = rig.drive(
        clock,
        &figure,
        &mut console,
        &mut outputs,
        stop,
        LoopConfig::default(),
    )?;
    rig.stop();
    console.print();
    let summary = format!(
        "skyshow run: {} ticks, {} missed ({} overruns); throws {}, caught {}, missed {}; {} transitions, {} script errors{}",
        report.ticks,
        report.missed_ticks,
        report.overruns,
        console.done_throws,
        console.caught,
        console.missed,
        console.rt.transitions,
        console.rt.script_errors,
        match &report.estop {
            Some(e) => format!("; {e}"),
            None => String::new(),
        }
    );
    console
        .term
        .last_line(summary, std::time::Duration::from_secs(2));
    console.term.finish(std::time::Duration::from_secs(2));
    Ok(super::exit_code(&report))
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Show files.
    #[arg(required = true)]
    pub shows: Vec<PathBuf>,
}

pub fn check(a: CheckArgs) -> anyhow::Result<i32> {
    let mut failed = false;
    for path in &a.shows {
        match Show::load(path) {
            Ok(s) => outln!(
                "{}: ok: show `{}`, {} states, {} animations",
                path.display(),
                s.name,
                s.states.len(),
                s.clips.len()
            ),
            Err(d) => {
                outln!("{d}");
                failed = true;
            }
        }
    }
    Ok(i32::from(failed))
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum GraphFormat {
    Dot,
    Mermaid,
}

#[derive(Debug, Args)]
pub struct GraphArgs {
    pub show: PathBuf,
    #[arg(long, default_value = "dot")]
    pub format: GraphFormat,
}

pub fn graph(a: GraphArgs) -> anyhow::Result<i32> {
    match Show::load(&a.show) {
        Ok(s) => {
            out!(
                "{}",
                match a.format {
                    GraphFormat::Dot => s.to_dot(),
                    GraphFormat::Mermaid => s.to_mermaid(),
                }
            );
            Ok(0)
        }
        Err(d) => {
            errln!("{d}");
            Ok(1)
        }
    }
}

#[derive(Debug, Args)]
pub struct TestArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

pub fn test(a: TestArgs) -> anyhow::Result<i32> {
    let mut failed = false;
    for path in &a.scenarios {
        match skyshow::show::scenario::run(path) {
            Ok(o) if o.failures.is_empty() => {
                outln!("{}: ok: {} checks", path.display(), o.checks)
            }
            Ok(o) => {
                outln!("{}", o.failures);
                outln!(
                    "{}: FAILED: {} of {} checks",
                    path.display(),
                    o.failures.len(),
                    o.checks
                );
                failed = true;
            }
            Err(d) => {
                outln!("{d}");
                failed = true;
            }
        }
    }
    Ok(i32::from(failed))
}
