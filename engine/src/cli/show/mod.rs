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
//!
//! The rooms: this file holds `run`'s arguments and the run itself;
//! `console` the show's controller that prints as the run goes; `live` a
//! real camera source (a take or an OpenNI2 device) and its perception
//! stage; `check` the commands that do not run a show (`check`, `graph`,
//! `test`).

mod check;
mod console;
mod live;

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;

use super::args;

use skyshow::camera::CameraSpec;
use skyshow::clock::{Clock, RealClock, SimClock};
use skyshow::lab::report::ThrowLog;
use skyshow::lab::rig::{Sensing, SimRig};
use skyshow::output::{self, OutputSpec};
use skyshow::runtime::{LoopConfig, SensorSource, StopFlag};
use skyshow::show::Show;
use skyshow::show::reload::Reloader;
use skyshow::show::runtime::ShowRuntime;
use skyshow::sim::conditions::{Conditions, ConditionsName};
use skyshow::sim::scenes::SceneName;
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

pub use check::{CheckArgs, GraphArgs, TestArgs, check, graph, test};
use console::{ColorsSeen, Console};
use live::Live;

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
    /// pace), `openni2[:URI]` (a PrimeSense/Xtion camera; see
    /// docs/HARDWARE.md), `ros2[:NAMESPACE]` (a ROS 2 camera driver's
    /// topics, realsense-ros's `/camera/camera` by default) or
    /// `ros2-observations` (another host's perception; docs/ROS2.md).
    #[arg(long, default_value = "sim")]
    pub camera: CameraSpec,
    /// `--camera ros2`: the colour image's topic, below the namespace or
    /// absolute (openni2_camera: `rgb/image_raw`).
    #[arg(long, value_name = "TOPIC")]
    pub ros2_color: Option<String>,
    /// `--camera ros2`: the depth image aligned to colour (openni2_camera:
    /// `depth_registered/image_raw`).
    #[arg(long, value_name = "TOPIC")]
    pub ros2_depth: Option<String>,
    /// `--camera ros2`: the colour camera's camera_info (openni2_camera:
    /// `rgb/camera_info`).
    #[arg(long, value_name = "TOPIC")]
    pub ros2_info: Option<String>,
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
    /// Print no line of the run itself (its transitions, script lines and
    /// status): `replay --world --quiet`. Not a flag of `run`.
    #[arg(skip)]
    pub quiet: bool,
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
        CameraSpec::Ros2(_) | CameraSpec::Ros2Observations => {
            anyhow::ensure!(
                !specs.contains(&OutputSpec::Sim),
                "`--output sim` drives the simulated figure, which runs only with `--camera sim`: use ros2, log:FILE, artnet:HOST or sacn with a ROS 2 camera"
            );
            anyhow::ensure!(
                !a.fast,
                "--fast runs on simulated time, which a live ROS 2 topic cannot follow"
            );
            let source = match &a.camera {
                CameraSpec::Ros2(ns) => Live::ros2(
                    skyshow::camera::ros2::Ros2Topics::new(
                        ns.as_deref(),
                        a.ros2_color.as_deref(),
                        a.ros2_depth.as_deref(),
                        a.ros2_info.as_deref(),
                    ),
                    clock.clone(),
                    &show,
                )?,
                _ => Live::observations(clock.clone())?,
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
    if !a.quiet {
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
    }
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
    // A run that uses ROS 2 publishes what the show sees and takes an
    // e-stop from it.
    let stop = StopFlag::new();
    let uses_ros2 = matches!(a.camera, CameraSpec::Ros2(_) | CameraSpec::Ros2Observations)
        || specs.iter().any(|s| matches!(s, OutputSpec::Ros2(_)));
    let (telemetry, _estop) = if uses_ros2 {
        let config = skyshow::ros2::Ros2Config::from_env()?;
        let tm = skyshow::ros2::telemetry::Telemetry::start(config.node("skyshow_telemetry")?)?;
        let flag = stop.clone();
        let estop =
            skyshow::ros2::telemetry::EstopListener::start(&config, move || flag.request_remote())?;
        outln!(
            "skyshow run: ROS 2 on domain {}: telemetry on /skyshow/..., an e-stop on {}",
            config.domain_id,
            skyshow::ros2::telemetry::ESTOP_TOPIC
        );
        (Some(tm), Some(estop))
    } else {
        (None, None)
    };
    let mut rt = ShowRuntime::new(show, a.seed);
    // Drained every tick into the take and the view.
    rt.keep_history = recorder.is_some() || view.is_some() || telemetry.is_some();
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
        term: if a.quiet {
            super::console::Terminal::closed()
        } else {
            super::console::Terminal::stdout()
        },
        telemetry,
        source_notes: live.as_ref().and_then(Live::notes),
        unix_at_zero_ns: 0,
    };
    console.print();
    if let Some(rt) = super::realtime(a.fast, a.no_realtime) {
        console.term.line(format!("skyshow run: {}", rt.describe()));
    }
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
    let live_line = live.as_ref().and_then(Live::end_line);
    if let Some(l) = live {
        l.stop();
    }
    let report = report?;
    if let Some(line) = live_line {
        console.term.line(line);
    }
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
    if let Some(tm) = console.telemetry.take() {
        let (dropped, lost, failure) = tm.counts();
        if dropped + lost > 0 || failure.is_some() {
            console.term.line(format!(
                "skyshow run: ROS 2 telemetry: {dropped} samples dropped (queue full), {lost} lost (a slow reader){}",
                failure.map(|f| format!("; it stopped: {f}")).unwrap_or_default()
            ));
        }
        tm.finish(std::time::Duration::from_secs(1));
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
