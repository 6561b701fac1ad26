//! `skyshow run`, `skyshow check`, `skyshow graph`: shows from the command line.
//!
//! `run SHOW` runs a show (real time, or `--fast`) with the camera
//! `--camera` names (the simulator's, or a recorded take) and the outputs
//! `--output` names (the simulated figure, a setpoint log, Art-Net, sACN),
//! printing every transition, script log line, error and reload as it
//! happens, and a status line (state, last transition and why, throws,
//! catches and misses) every few seconds. `check SHOW...` validates shows
//! with everything they use and prints `file:line:col: error: message`
//! lines. `graph SHOW` prints the state graph for Graphviz or Mermaid.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, ValueEnum};

use super::args;

use skyshow::camera::CameraSpec;
use skyshow::camera::recording::{self, Recording};
use skyshow::lab::report::{HandOutcome, ThrowLog};
use skyshow::lab::rig::{Sensing, SimRig};
use skyshow::output::{self, OutputSpec};
use skyshow::perception::BallDetector;
use skyshow::perception::head::{DEFAULT_CASCADE, HeadDetector};
use skyshow::perception::stage::{self, HeadSource};
use skyshow::runtime::{
    ChannelSensors, Clock, Controller, LoopConfig, RealClock, SensorSource, SimClock, StopFlag,
    TickInput, TickOutput,
};
use skyshow::show::Show;
use skyshow::show::reload::Reloader;
use skyshow::show::runtime::ShowRuntime;
use skyshow::sim::conditions::{Conditions, ConditionsName};
use skyshow::sim::scenes::SceneName;
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The show file.
    pub show: PathBuf,
    /// Run as fast as the CPU allows instead of in real time (a recorded
    /// take then plays in lockstep with the loop).
    #[arg(long)]
    pub fast: bool,
    /// Where frames come from: `sim` (the simulator's camera, filming the
    /// world it simulates), `recording:DIR` (a recorded take, at its own
    /// pace) or `openni2[:URI]` (a PrimeSense/Xtion camera; see
    /// docs/HARDWARE.md).
    #[arg(long, default_value = "sim")]
    pub camera: CameraSpec,
    /// Stop after this many throws (default: run until Ctrl-C; the
    /// simulator's throws only).
    #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>)]
    pub throws: Option<usize>,
    #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
    pub seed: u64,
    /// How the simulated guest throws (default: the show's `partner:`, else
    /// novice).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// The simulated world: kind, or hard (spinning balls, a camera mounted
    /// 2.5 degrees off, motion blur, a thrower in a red shirt;
    /// docs/SIMULATION.md).
    #[arg(long, default_value = "kind")]
    pub conditions: ConditionsName,
    /// The room the simulator's camera films: studio (the default),
    /// living_room, hall or workshop (docs/SIMULATION.md, "Scenes"); with
    /// `--camera sim` only.
    #[arg(long)]
    pub scene: Option<SceneName>,
    /// Seconds between the guest's throws.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.6, 600.0, "s"))]
    pub interval_s: Option<f64>,
    /// Where setpoints go: `sim`, `log:FILE`, `artnet:HOST[:PORT]`,
    /// `sacn[:UNIVERSE][@HOST[:PORT]]`, several joined by commas.
    #[arg(long, default_value = "sim")]
    pub output: String,
    /// Which DMX channels carry which joint (for `artnet:` and `sacn`);
    /// without it, the patch the figure file names.
    #[arg(long)]
    pub patch: Option<PathBuf>,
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
    /// Run the loop as an ordinary thread: no SCHED_FIFO, no locked memory
    /// (by default a real-time run asks for both; docs/HARDWARE.md).
    #[arg(long)]
    pub no_realtime: bool,
    /// Stop after this many seconds of the run (default: when the throws
    /// or the take are done, or Ctrl-C).
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.1, 1e6, "s"))]
    pub max_s: Option<f64>,
    #[command(flatten)]
    pub record: super::record::RecordArgs,
    /// Serve the rehearsal view (a page for a browser: the state graph,
    /// why transitions wait, the plane, the joints, the reload status) on
    /// this address (default 127.0.0.1:8080; port 0 picks a free one).
    /// Beyond loopback it asks for the token the console prints in its URL
    /// (docs/VIEW.md).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = skyshow::view::DEFAULT_ADDR)]
    pub view: Option<String>,
}

/// The show plus the console: messages, status, reloads, the sim's truth.
struct Console {
    rt: ShowRuntime,
    reloader: Option<Reloader>,
    log: ThrowLog,
    /// The simulator's truth, for its verdict on each throw (a real camera
    /// has none).
    truth: Option<skyshow::sim::driver::TruthQueue>,
    caught: usize,
    missed: usize,
    done_throws: usize,
    max_throws: Option<usize>,
    status_s: f64,
    next_status_s: f64,
    /// Set by a recorded take once its last frame is out.
    source_finished: Option<Arc<AtomicBool>>,
    /// When the take was seen to end.
    source_ended_s: Option<f64>,
    now_s: f64,
    /// Frames the camera or the ball pipeline could not use, and when the
    /// last was reported (at most one line per [`FRAME_ERROR_EVERY_S`]).
    frame_errors: u64,
    frame_error_said_s: Option<f64>,
    /// Where the lines go, without ever holding up a tick.
    term: super::console::Terminal,
    /// The take being recorded (and served live), if any.
    recorder: Option<skyshow::record::Recorder>,
    /// Each simulated throw's number and whether it was caught.
    verdicts: Vec<(usize, bool)>,
    /// When the running version of the show's files was loaded (0: at the
    /// start).
    running_since_s: f64,
    /// Set while the files on disk do not load: since when, and the first
    /// line of what is wrong (the status line repeats it until fixed).
    disk_broken: Option<(f64, String)>,
    /// The rehearsal view, if served.
    view: Option<skyshow::view::View>,
    /// Which ball colours were seen when, for "no ball of the colours
    /// looked for".
    colors_seen: ColorsSeen,
    /// Counts the accepted reloads.
    version: u64,
}

/// The least time between two lines about unusable frames.
const FRAME_ERROR_EVERY_S: f64 = 5.0;

/// How long a run goes on after a recorded take's last frame (its last
/// balls reach the show, the show reacts).
const AFTER_TAKE_S: f64 = 1.0;

impl Console {
    fn print(&mut self) {
        if let Some(p) = self.recorder.as_mut().and_then(|r| r.take_problem()) {
            self.term.line(format!("skyshow: warning: {p}"));
        }
        for m in std::mem::take(&mut self.rt.messages) {
            if let Some(r) = &self.recorder {
                r.log((m.t_s.max(0.0) * 1e9) as u64, &m.text);
            }
            if let Some(v) = &self.view {
                v.log(m.t_s, &m.text);
            }
            self.term.line(format!(
                "[{:8.2} s] {}",
                m.t_s,
                skyshow::diag::printable_lines(&m.text)
            ));
        }
    }
}

/// How long no ball of the colours looked for may go by, with balls of
/// other colours in view, before the console says so (and then at most
/// every [`WRONG_COLORS_EVERY_S`]).
const WRONG_COLORS_AFTER_S: f64 = 5.0;
const WRONG_COLORS_EVERY_S: f64 = 30.0;

/// When a ball of the colours looked for was last seen, when balls of
/// other colours were (and which), and when the console said so.
#[derive(Default)]
struct ColorsSeen {
    active_s: f64,
    other: Option<(f64, Vec<String>)>,
    said_s: Option<f64>,
}

impl Console {
    /// Says so when balls are in view but none of the colours the show
    /// looks for (a show written for another partner, a wrong `colors:`).
    fn watch_colors(&mut self, input: &TickInput, now_s: f64) {
        let ColorsSeen {
            active_s,
            other,
            said_s,
        } = &mut self.colors_seen;
        for o in input.new {
            if !o.balls.is_empty() {
                *active_s = now_s;
            }
            if !o.other_colors.is_empty() {
                *other = Some((now_s, o.other_colors.clone()));
            }
        }
        let Some((other_s, others)) = other.as_ref() else {
            return;
        };
        if now_s - *active_s < WRONG_COLORS_AFTER_S
            || now_s - other_s > 2.0
            || said_s.is_some_and(|t| now_s - t < WRONG_COLORS_EVERY_S)
        {
            return;
        }
        *said_s = Some(now_s);
        let looking = self.rt.colors().join(", ");
        let text = format!(
            "perception: no {looking} ball seen for {:.0} s, but {} balls are in view: the show looks for {looking} (its `colors:`, or `color()` in its script); is it written for this partner?",
            now_s - *active_s,
            others.join(" and ")
        );
        self.rt
            .messages
            .push(skyshow::show::runtime::ShowMessage { t_s: now_s, text });
    }
}

impl Controller for Console {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let now_s = input.t_ns as f64 * 1e-9;
        if let Some(r) = &mut self.reloader {
            for event in r.poll() {
                if let Some(rec) = &self.recorder {
                    match &event {
                        Ok(show) => rec.reload(input.t_ns, true, "show reloaded", &show.sources),
                        Err(text) => rec.reload(input.t_ns, false, text, &[]),
                    }
                }
                match &event {
                    Ok(_) => {
                        self.running_since_s = now_s;
                        self.disk_broken = None;
                        self.version += 1;
                    }
                    Err(text) => {
                        let first = text.lines().next().unwrap_or_default().to_string();
                        let since = self.disk_broken.as_ref().map_or(now_s, |b| b.0);
                        self.disk_broken = Some((since, first));
                    }
                }
                if let Some(v) = &self.view {
                    let disk = match (&event, &self.disk_broken) {
                        (Err(text), Some((since, _))) => Some(skyshow::view::DiskProblem {
                            broken_since_s: *since,
                            text: text.clone(),
                            diagnostics: Vec::new(),
                        }),
                        _ => None,
                    };
                    let info = event
                        .as_ref()
                        .ok()
                        .map(|show| skyshow::view::ShowInfo::of(show, self.version, now_s));
                    v.reload(
                        skyshow::view::ReloadMsg {
                            t_s: now_s,
                            accepted: event.is_ok(),
                            version: self.version,
                            running_since_s: self.running_since_s,
                            disk,
                        },
                        info,
                    );
                }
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
        self.now_s = now_s;
        self.watch_colors(input, now_s);
        for o in input.new {
            let Some(e) = &o.frame_error else { continue };
            self.frame_errors += 1;
            if self
                .frame_error_said_s
                .is_none_or(|t| now_s - t >= FRAME_ERROR_EVERY_S)
            {
                self.frame_error_said_s = Some(now_s);
                self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                    t_s: now_s,
                    text: format!(
                        "camera: the frame of {:.2} s is unusable, the show goes on without it: {e} ({} unusable so far)",
                        o.capture_ns as f64 * 1e-9,
                        self.frame_errors
                    ),
                });
            }
        }
        if let Some(truth) = &mut self.truth {
            for o in input.new {
                for t in truth.up_to(o.capture_ns + input.clock_start_ns) {
                    self.log.observe(&t.events);
                    if let Some(rec) = &self.recorder {
                        let t_ns = t.capture_ns.saturating_sub(input.clock_start_ns);
                        rec.truth(t_ns, t.to_json(t_ns));
                    }
                }
            }
        }
        if self.source_ended_s.is_none()
            && self
                .source_finished
                .as_ref()
                .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            self.source_ended_s = Some(now_s);
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: "the recording has ended".to_string(),
            });
        }
        // The figure's throws back are not reported here.
        self.log.throw_backs.clear();
        for r in self.log.take_done() {
            self.done_throws += 1;
            self.verdicts.push((r.throw, r.hand == HandOutcome::Held));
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
        let history = std::mem::take(&mut self.rt.history);
        if let Some(rec) = &mut self.recorder {
            for t in &history {
                rec.transition(input.t_ns, t);
            }
            rec.tick(input, &self.rt.view(), &out.pose);
        }
        if let Some(v) = &mut self.view {
            for t in &history {
                v.transition(t);
            }
            v.tick(input, &self.rt.view(), &out.pose, self.rt.explained.take());
        }
        if self.status_s > 0.0 && now_s >= self.next_status_s {
            self.next_status_s = now_s + self.status_s;
            let last = self
                .rt
                .last_transition
                .as_ref()
                .map(|t| format!("{} -> {} ({}) at {:.1} s", t.from, t.to, t.why, t.t_s))
                .unwrap_or_default();
            let files = match &self.disk_broken {
                Some((since, first)) => format!(
                    "; the files on disk are broken since {since:.1} s ({first}), the version loaded at {:.1} s runs",
                    self.running_since_s
                ),
                None => String::new(),
            };
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: format!(
                    "status: state {}, last {last}; throws {}, caught {}, missed {}, script errors {}{files}",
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
            || self
                .source_ended_s
                .is_some_and(|t| self.now_s - t >= AFTER_TAKE_S)
    }
}

/// How a run went, for `replay --world`.
pub struct RunOutcome {
    pub code: i32,
    /// Each simulated throw's number and whether the figure caught it.
    pub verdicts: Vec<(usize, bool)>,
}

pub fn run(a: RunArgs) -> anyhow::Result<i32> {
    Ok(run_show(a)?.code)
}

/// `run`, saying how each simulated throw went.
pub fn run_show(a: RunArgs) -> anyhow::Result<RunOutcome> {
    let show = match Show::load_variant(&a.show, a.variant.as_deref()) {
        Ok(s) => s,
        Err(d) => {
            errln!("{d}");
            return Ok(RunOutcome {
                code: 1,
                verdicts: Vec::new(),
            });
        }
    };
    if !show.warnings.is_empty() {
        errln!("{}", show.warnings);
    }
    let figure = show.figure.clone();
    let clock: Arc<dyn Clock> = if a.fast {
        Arc::new(SimClock::new())
    } else {
        Arc::new(RealClock::new())
    };
    let (specs, patch) = super::outputs::parse(&a.output, a.patch.as_deref(), &figure, a.fast)?;
    // The simulated partner: --profile, else the show's, else a novice.
    let partner = show.partner.as_ref();
    let profile = match (a.profile, partner) {
        (Some(p), _) => p,
        (None, Some(p)) => p.profile.to_string().parse().map_err(anyhow::Error::msg)?,
        (None, None) => Profile::Novice,
    };
    let interval_s = a.interval_s.or(partner.and_then(|p| p.interval_s));
    anyhow::ensure!(
        a.scene.is_none() || a.camera == CameraSpec::Sim,
        "--scene chooses the room the simulator's camera films: it needs `--camera sim`"
    );
    // The camera: the simulator's (which also simulates the world it
    // films and the figure behind `--output sim`), or a real source.
    let mut rig = None;
    let mut live = None;
    let mut truth = None;
    let mut sensors: Box<dyn SensorSource> = match &a.camera {
        CameraSpec::Sim => {
            let mut config = WorldConfig::new(&figure, a.seed, profile)
                .with_conditions(Conditions::named(a.conditions));
            config.scene = a.scene.unwrap_or_default();
            config.max_throws = a.throws;
            config.plane_z_m = show.calibration.plane_z_m;
            anyhow::ensure!(
                (1.0..=5.0).contains(&a.guest_m),
                "--guest-m must be from 1 to 5 m"
            );
            config.guest_distance_m = a.guest_m;
            if let Some(s) = interval_s {
                anyhow::ensure!(
                    s.is_finite() && s > 0.5,
                    "--interval-s must be more than 0.5 s"
                );
                config.throw_interval_s = s;
            }
            let world = World::new(figure.clone(), config);
            let r = SimRig::start(world, clock.clone(), Sensing::for_show(&show))?;
            truth = Some(skyshow::sim::driver::TruthQueue::new(
                r.truth().expect("the rig's own tap"),
            ));
            let sensors = Box::new(r.sensors());
            rig = Some(r);
            sensors
        }
        CameraSpec::Recording(dir) => {
            anyhow::ensure!(
                !specs.contains(&OutputSpec::Sim),
                "`--output sim` drives the simulated figure, which runs only with `--camera sim`: use log:FILE, artnet:HOST or sacn with a recording"
            );
            let source = Live::recording(dir, clock.clone(), &show)?;
            let sensors = Box::new(source.sensors());
            live = Some(source);
            sensors
        }
        CameraSpec::OpenNi2(uri) => {
            anyhow::ensure!(
                !specs.contains(&OutputSpec::Sim),
                "`--output sim` drives the simulated figure, which runs only with `--camera sim`: use log:FILE, artnet:HOST or sacn with a camera"
            );
            let source = match a.camera.oni_file() {
                Some(file) => Live::oni_file(&file, clock.clone(), &show)?,
                None => {
                    anyhow::ensure!(
                        !a.fast,
                        "--fast runs on simulated time, which a live camera cannot follow"
                    );
                    Live::openni2(uri.as_deref(), clock.clone(), &show)?
                }
            };
            let sensors = Box::new(source.sensors());
            live = Some(source);
            sensors
        }
    };
    let mut outputs = output::build(
        &specs,
        &figure,
        rig.as_ref()
            .map(|r| Box::new(r.output()) as Box<dyn output::FigureOutput>),
        patch.as_ref(),
        &show.sources,
        a.fast,
    )?;
    let reloader = if a.no_reload {
        None
    } else {
        Some(Reloader::watch(&show)?)
    };
    let plane_z_m = show.calibration.plane_z_m;
    outln!(
        "skyshow run: `{}` ({} states), {}, ik {:?}, estimator {}, camera {}; Ctrl-C stops{}",
        show.name,
        show.states.len(),
        if a.fast {
            "as fast as the CPU allows"
        } else {
            "in real time"
        },
        show.ik,
        show.estimator,
        match &live {
            Some(l) => l.describe(),
            None => {
                let t = skyshow::sim::driver::CameraTiming::default();
                format!(
                    "the simulator's ({} Hz, each frame available {:.0} ms after its capture), the simulated guest throwing as `{profile}` ({})",
                    t.rate_hz,
                    t.latency_ns as f64 * 1e-6,
                    match (a.profile, partner) {
                        (Some(_), _) => "--profile",
                        (None, Some(_)) => "the show's `partner:`",
                        (None, None) =>
                            "the default; a show's `partner:` or --profile chooses another",
                    }
                )
            }
        },
        if reloader.is_some() {
            "; edit the show's files to reload them"
        } else {
            ""
        }
    );
    let mut metadata = std::collections::BTreeMap::new();
    metadata.insert("seed".to_string(), a.seed.to_string());
    metadata.insert("camera".to_string(), format!("{:?}", a.camera));
    metadata.insert("output".to_string(), a.output.clone());
    metadata.insert("fast".to_string(), a.fast.to_string());
    metadata.insert("variant".to_string(), a.variant.clone().unwrap_or_default());
    metadata.insert("profile".to_string(), format!("{profile:?}").to_lowercase());
    metadata.insert("guest_m".to_string(), a.guest_m.to_string());
    metadata.insert("conditions".to_string(), a.conditions.to_string());
    if a.camera == CameraSpec::Sim {
        metadata.insert("scene".to_string(), a.scene.unwrap_or_default().to_string());
    }
    if let Some(s) = interval_s {
        metadata.insert("interval_s".to_string(), s.to_string());
    }
    if let Some(n) = a.throws {
        metadata.insert("throws".to_string(), n.to_string());
    }
    metadata.insert(
        "record_frames".to_string(),
        a.record.record_frames.to_string(),
    );
    if a.record.record_frames {
        sensors.keep_frames(true);
    }
    let recorder = super::record::start(
        a.record.path(&a.show, true),
        a.record.live()?,
        &show,
        metadata,
        a.record.record_frames,
        &a.record.allow_origin,
    )?;
    if let Some(r) = &recorder {
        outputs.0.push(Box::new(r.output()));
    }
    let view = match &a.view {
        None => None,
        Some(addr) => {
            let v = skyshow::view::View::start(
                addr,
                skyshow::view::ShowInfo::of(&show, 0, 0.0),
                figure.clone(),
                &a.record.allow_origin,
            )?;
            outln!("skyshow run: the rehearsal view is at {}", v.url());
            for url in v.network_urls() {
                outln!("skyshow run: from the hall's network: {url}");
            }
            if v.token().is_some() {
                outln!(
                    "skyshow run: the view listens beyond loopback and asks for the token in these addresses (docs/VIEW.md)"
                );
            }
            Some(v)
        }
    };
    let mut rt = ShowRuntime::new(show, a.seed);
    // Drained every tick into the take and the view.
    rt.keep_history = recorder.is_some() || view.is_some();
    rt.explain = view.is_some();
    let mut console = Console {
        verdicts: Vec::new(),
        running_since_s: 0.0,
        disk_broken: None,
        view,
        colors_seen: ColorsSeen::default(),
        version: 0,
        recorder,
        rt,
        reloader,
        log: ThrowLog::new(plane_z_m),
        truth,
        caught: 0,
        missed: 0,
        done_throws: 0,
        max_throws: a.throws,
        status_s: a.status_s,
        next_status_s: a.status_s,
        source_finished: live.as_ref().and_then(Live::finished),
        source_ended_s: None,
        now_s: 0.0,
        frame_errors: 0,
        frame_error_said_s: None,
        term: super::console::Terminal::stdout(),
    };
    console.print();
    if let Some(rt) = super::realtime(a.fast, a.no_realtime) {
        console.term.line(format!("skyshow run: {}", rt.describe()));
    }
    let stop = StopFlag::new();
    stop.install_signal_handlers()?;
    let report = skyshow::runtime::drive(
        sensors.as_mut(),
        clock,
        &figure,
        &mut console,
        &mut outputs,
        stop,
        LoopConfig {
            max_ticks: a.max_s.map(|s| (s * figure.control_rate_hz).ceil() as u64),
            watchdog: Some(super::watchdog()),
            ..LoopConfig::default()
        },
    );
    drop(sensors);
    drop(outputs);
    if let Some(r) = rig {
        r.stop();
    }
    if let Some(l) = live {
        l.stop();
    }
    let report = report?;
    console.print();
    console.term.line(timing_line(&report));
    if let Some(line) = console.rt.learned().and_then(|l| learned_line(&l)) {
        console.term.line(line);
    }
    if let Some(line) = console.recorder.take().and_then(super::record::finished) {
        console.term.line(line);
    }
    if let Some(v) = console.view.take() {
        v.finish(std::time::Duration::from_secs(1));
    }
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
    Ok(RunOutcome {
        code: super::exit_code(&report),
        verdicts: std::mem::take(&mut console.verdicts),
    })
}

/// What the prediction learnt of the camera's frame over the run, once
/// enough throws told it; a frame leaning more than a degree is worth
/// calibrating (docs/PREDICTION.md).
fn learned_line(l: &skyshow::prediction::learn::Learned) -> Option<String> {
    const ENOUGH_THROWS: usize = 5;
    if l.throws < ENOUGH_THROWS {
        return None;
    }
    let lean_deg = l.gravity_mps2.angle(&-nalgebra::Vector3::z()).to_degrees();
    let advice = if lean_deg > 1.0 {
        "; the camera's frame is not level with gravity: `skyshow calibrate` measures it, or set the camera's pose again"
    } else {
        ""
    };
    Some(format!(
        "skyshow run: the prediction learnt from {} throws: gravity leans {lean_deg:.1} degrees from the camera frame's -z{advice}",
        l.throws
    ))
}

/// How punctual the loop was, and how old the frames were when used.
fn timing_line(report: &skyshow::runtime::RunReport) -> String {
    let late = &report.lateness_us;
    let age = &report.frame_age_ms;
    let mut line = format!(
        "skyshow run: ticks started {:.3} ms after their deadlines (median; p99 {:.3} ms, max {:.3} ms)",
        late.quantile(0.5) * 1e-3,
        late.quantile(0.99) * 1e-3,
        report.max_late_ns as f64 * 1e-6
    );
    if !age.is_empty() {
        line.push_str(&format!(
            "; camera frames were {:.0} ms old when the show used them (median; p99 {:.0} ms)",
            age.quantile(0.5),
            age.quantile(0.99)
        ));
    }
    line
}

/// A real camera source and the perception stage reading it.
struct Live {
    source: LiveSource,
    stage: stage::PerceptionStage,
}

/// Where a live run's frames come from.
enum LiveSource {
    /// A recorded folder or an OpenNI2 file, played.
    Take {
        recording: Recording,
        what: String,
    },
    OpenNi2(skyshow::camera::openni2::OpenNi2Live),
}

impl Live {
    /// Plays the take in `dir` through the show's ball pipeline (with the
    /// take's own camera) and the face detector for the guest's head.
    fn recording(
        dir: &std::path::Path,
        clock: Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let recording = Recording::open(dir, clock.clone(), recording::DEFAULT_LATENCY_NS)?;
        let camera = recording.camera.clone();
        let frames = recording.frames.clone();
        let what = format!(
            "a recorded take ({} frames at {:.0} Hz, each available {:.0} ms after its capture)",
            recording.frame_count.unwrap_or(0),
            recording.camera.fps,
            recording::DEFAULT_LATENCY_NS as f64 * 1e-6
        );
        Self::start(
            LiveSource::Take { recording, what },
            frames,
            camera,
            &clock,
            show,
        )
    }

    /// Plays a `.oni` recording through OpenNI2's file driver.
    fn oni_file(
        file: &std::path::Path,
        clock: Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let exe = std::env::current_exe()?;
        let (oni, setup) = skyshow::camera::openni2::OniFile::open(file, &exe, &show.camera)?;
        let what = format!(
            "the OpenNI2 recording {} ({} frames at {} Hz, {} {}, each available {:.0} ms after its capture); {}; {}",
            file.display(),
            oni.info
                .frames
                .map_or_else(|| "some".to_string(), |n| n.to_string()),
            oni.info.depth.fps,
            skyshow::diag::quote(&oni.info.vendor),
            skyshow::diag::quote(&oni.info.name),
            recording::DEFAULT_LATENCY_NS as f64 * 1e-6,
            setup.camera_from,
            setup.registration
        );
        let frame_count = oni.info.frames.map(|n| n as usize);
        let recording = Recording::play(
            Box::new(oni),
            setup.camera.clone(),
            frame_count,
            clock.clone(),
            recording::DEFAULT_LATENCY_NS,
        )?;
        let frames = recording.frames.clone();
        Self::start(
            LiveSource::Take { recording, what },
            frames,
            setup.camera,
            &clock,
            show,
        )
    }

    /// Streams an OpenNI2 camera standing where the show's camera.yaml says.
    fn openni2(uri: Option<&str>, clock: Arc<dyn Clock>, show: &Show) -> anyhow::Result<Live> {
        let exe = std::env::current_exe()?;
        let cam =
            skyshow::camera::openni2::OpenNi2Live::open(uri, &show.camera, &exe, clock.clone())?;
        let frames = cam.frames.clone();
        Self::start(
            LiveSource::OpenNi2(cam),
            frames,
            show.camera.clone(),
            &clock,
            show,
        )
    }

    fn start(
        source: LiveSource,
        frames: crossbeam::channel::Receiver<skyshow::runtime::SensorMsg>,
        camera: skyshow::perception::CameraModel,
        clock: &Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let detector = BallDetector::new(show.perception.clone(), camera.clone())?;
        let head = match HeadDetector::new(std::path::Path::new(DEFAULT_CASCADE)) {
            Ok(d) => HeadSource::Faces {
                detector: Box::new(d),
                camera: Box::new(camera),
                every: 6,
                threaded: !clock.is_simulated(),
            },
            Err(e) => {
                errln!(
                    "skyshow run: warning: no head tracking (the guest's distance is assumed): {e}"
                );
                HeadSource::None
            }
        };
        let stage = stage::spawn(detector, head, frames, show.colors.clone());
        Ok(Live { source, stage })
    }

    fn sensors(&self) -> ChannelSensors {
        ChannelSensors {
            rx: self.stage.rx.clone(),
            pace: match &self.source {
                LiveSource::Take { recording, .. } => recording.pace(),
                LiveSource::OpenNi2(_) => None,
            },
            perception: Some(self.stage.cmds.clone()),
        }
    }

    /// Set once a recorded take has sent its last frame.
    fn finished(&self) -> Option<Arc<AtomicBool>> {
        match &self.source {
            LiveSource::Take { recording, .. } => Some(recording.finished()),
            LiveSource::OpenNi2(_) => None,
        }
    }

    /// A line for the start of the run.
    fn describe(&self) -> String {
        match &self.source {
            LiveSource::Take { what, .. } => what.clone(),
            LiveSource::OpenNi2(cam) => format!(
                "an OpenNI2 camera ({} {}, {}x{} at {} Hz, registration {}; each frame taken as captured {:.0} ms before it arrives)",
                skyshow::diag::quote(&cam.info.vendor),
                skyshow::diag::quote(&cam.info.name),
                cam.info.color.width,
                cam.info.color.height,
                cam.info.depth.fps,
                cam.info.registration,
                skyshow::camera::openni2::EXPOSURE_TO_HOST_NS as f64 * 1e-6,
            ),
        }
    }

    /// Stops the source, then the stage.
    fn stop(self) {
        drop(self.source);
        let _ = self.stage.join();
    }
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
            Ok(s) => {
                if !s.warnings.is_empty() {
                    outln!("{}", s.warnings);
                }
                outln!(
                    "{}: ok: show `{}`, {} states, {} animations{}",
                    path.display(),
                    s.name,
                    s.states.len(),
                    s.clips.len(),
                    match s.warnings.0.len() {
                        0 => String::new(),
                        n => format!(", {n} warning{}", if n == 1 { "" } else { "s" }),
                    }
                )
            }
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
    /// The graph as the rehearsal view draws it (columns from the initial
    /// state), as a standalone SVG file.
    Svg,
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
                    GraphFormat::Svg => s.to_svg(),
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
        match skyshow::lab::scenario::run(path) {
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
