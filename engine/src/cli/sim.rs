//! `skyshow sim`: the simulated world end to end, one JSON line per throw.
//!
//! The world runs on its own thread behind the camera and figure boundaries;
//! the 30 Hz control loop holds the figure in its ready pose through the
//! safety envelope and the chosen outputs. Each throw is printed when its
//! ball comes to rest (in the hand or on the floor).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use clap::Args;

use super::args;

use skyshow::clock::{Clock, RealClock, SimClock};
use skyshow::figure::Figure;
use skyshow::figure::Pose;
use skyshow::lab::report::{PerceptionScore, ThrowLog};
use skyshow::lab::rig::{Sensing, SimRig};
use skyshow::output::{self, OutputSpec};
use skyshow::perception::{CameraModel, PerceptionConfig};
use skyshow::prediction::{BallisticConfig, CatchPrediction, EstimatorKind, Predictor, ThrowEvent};
use skyshow::runtime::{Controller, LoopConfig, StopFlag, TickInput, TickOutput};
use skyshow::sim::thrower::{Profile, Thrower};
use skyshow::sim::{World, WorldConfig};

#[derive(Debug, Args)]
pub struct SimArgs {
    /// Number of throws.
    #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>, default_value_t = 10)]
    pub throws: usize,
    /// Seed of the run: the same seed gives the same run.
    #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
    pub seed: u64,
    /// Who throws: novice, expert or juggler.
    #[arg(long, default_value = "novice")]
    pub profile: Profile,
    /// kind, or hard (spinning balls, a camera mounted 2.5 degrees off,
    /// motion blur, a thrower in a red shirt; docs/SIMULATION.md).
    #[arg(long, default_value = "kind")]
    pub conditions: skyshow::sim::conditions::ConditionsName,
    /// The room the camera films: studio (the default), living_room, hall
    /// or workshop (docs/SIMULATION.md, "Scenes").
    #[arg(long, default_value = "studio")]
    pub scene: skyshow::sim::scenes::SceneName,
    /// Run as fast as the CPU allows instead of in real time.
    #[arg(long)]
    pub fast: bool,
    /// Seconds between throws (default: 5, a juggler 2).
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.6, 600.0, "s"))]
    pub interval_s: Option<f64>,
    /// Height of the catching plane (default: the figure's).
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.0, 5.0, "m"))]
    pub plane_z_m: Option<f64>,
    /// The figure file.
    #[arg(long, default_value = "shows/figures/sky.yaml")]
    pub figure: PathBuf,
    /// Where setpoints go: `sim`, `log:FILE`, `artnet:HOST[:PORT]`,
    /// `sacn[:UNIVERSE][@HOST[:PORT]]`, several joined by commas.
    #[arg(long, default_value = "sim")]
    pub output: String,
    /// Which DMX channels carry which joint (for `artnet:` and `sacn`);
    /// without it, the patch the figure file names.
    #[arg(long)]
    pub patch: Option<PathBuf>,
    /// The ball pipeline's settings.
    #[arg(long, default_value = "shows/perception.yaml")]
    pub perception: PathBuf,
    /// The camera's intrinsics and pose (the simulator renders from it).
    #[arg(long, default_value = "shows/camera.yaml")]
    pub camera: PathBuf,
    /// The prediction stage's estimator: `paper` or `skyshow`.
    #[arg(long, default_value = "skyshow")]
    pub estimator: EstimatorKind,
    /// `--record FILE` records the run as a take; `--foxglove` serves it live.
    #[command(flatten)]
    pub record: super::record::RecordArgs,
    /// The calibration file (its gravity estimate feeds the prediction
    /// stage; without one, gravity is taken as 9.81 m/s^2 straight down).
    #[arg(long, default_value = "shows/calibration.yaml")]
    pub calibration: PathBuf,
}

/// How long after a ball comes to lie in the palm the standby figure
/// turns its palm over, and for how long.
const TIP_AFTER_S: f64 = 0.5;
const TIP_FOR_S: f64 = 1.2;
/// The forearm roll that turns the palm over (as the catch show's miss).
const TIP_ROLL_RAD: f64 = 1.3;

/// Holds the ready pose, turns the world's events into throw records, and
/// scores perception against the ground truth. A ball that comes to lie
/// in its palm is tipped out (the palm turned over for a moment), so every
/// throw ends on the floor and `--throws N` ends after N.
struct Standby {
    /// When to turn the palm over, and until when.
    tip_s: Option<(f64, f64)>,
    roll_joint: Option<skyshow::figure::JointId>,
    /// Where the rows go, without ever holding up a tick.
    term: super::console::Terminal,
    pose: Pose,
    log: ThrowLog,
    truth: skyshow::sim::driver::TruthQueue,
    printed: usize,
    throws: usize,
    score: PerceptionScore,
    predictor: Predictor,
    /// Per predicted throw: when it started (capture time) and its last
    /// prediction.
    predicted: Vec<(f64, Option<CatchPrediction>)>,
    /// Catch-point errors of the frozen predictions, metres.
    prediction_errors_m: Vec<f64>,
    /// The take, with `--record FILE` (or `--foxglove`).
    recorder: Option<skyshow::record::Recorder>,
    /// The tracker's ball and prediction, for the take's scene.
    ball_m: Option<nalgebra::Vector3<f64>>,
    catch: Option<CatchPrediction>,
    plane_z_m: f64,
}

impl Standby {
    /// Prints each record with what the running prediction stage said
    /// about its throw.
    fn print(&mut self, records: Vec<skyshow::lab::report::ThrowRecord>) {
        for r in records {
            let mut row = serde_json::to_value(&r).unwrap_or_default();
            let end = r.plane.map_or(f64::INFINITY, |p| p.t_s);
            let predicted = self
                .predicted
                .iter()
                .find(|(t, _)| *t >= r.t_release_s - 0.3 && *t <= end)
                .and_then(|(_, p)| *p);
            if let (Some(p), Some(truth)) = (predicted, r.plane) {
                self.prediction_errors_m
                    .push(((p.x_m - truth.x_m).powi(2) + (p.y_m - truth.y_m).powi(2)).sqrt());
            }
            row["predicted"] = serde_json::to_value(predicted).unwrap_or_default();
            self.term.line(row.to_string());
            self.printed += 1;
        }
    }
}

impl Controller for Standby {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let now_s = input.t_ns as f64 * 1e-9;
        for o in input.new {
            // The truth is stamped on the clock, the observation in engine time.
            let stamp_ns = o.capture_ns + input.clock_start_ns;
            for t in self.truth.up_to(stamp_ns) {
                self.log.observe(&t.events, t.snapshot.t_ns as f64 * 1e-9);
                let in_palm = t.events.iter().any(|e| {
                    matches!(
                        e,
                        skyshow::sim::world::WorldEvent::Hand {
                            event: skyshow::sim::hand::ContactEvent::Landed
                                | skyshow::sim::hand::ContactEvent::Gripped
                                | skyshow::sim::hand::ContactEvent::Released,
                            ..
                        }
                    )
                });
                if in_palm && self.tip_s.is_none() {
                    self.tip_s = Some((now_s + TIP_AFTER_S, now_s + TIP_AFTER_S + TIP_FOR_S));
                }
                if let Some(rec) = &self.recorder {
                    let t_ns = t.capture_ns.saturating_sub(input.clock_start_ns);
                    rec.truth(t_ns, t.to_json(t_ns));
                }
                if t.capture_ns == stamp_ns {
                    self.score.observe(&t.snapshot, &t.ball_visible, &o.balls);
                }
            }
            let capture_s = o.capture_ns as f64 * 1e-9;
            let candidates: Vec<_> = o.balls.iter().map(|b| b.pos_m).collect();
            let (det, out) =
                self.predictor
                    .observe_all(capture_s, o.available_ns as f64 * 1e-9, &candidates);
            self.ball_m = det;
            self.catch = out.prediction.filter(|_| out.active);
            // The rows are on the world's clock, the engine counts from its
            // first tick: one clock in the report (in real time the two
            // start apart).
            let world_s = input.clock_start_ns as f64 * 1e-9;
            let on_world_clock = |p: CatchPrediction| CatchPrediction {
                t_catch_s: p.t_catch_s + world_s,
                ..p
            };
            if let Some(ThrowEvent::Started { .. }) = out.event {
                self.predicted.push((capture_s + world_s, None));
            }
            if let (true, Some(last)) = (out.active, self.predicted.last_mut()) {
                last.1 = out.prediction.map(on_world_clock).or(last.1);
            }
        }
        let done = self.log.take_done();
        self.print(done);
        if let Some(rec) = &mut self.recorder {
            let view = skyshow::show::runtime::ShowView {
                state: "standby".into(),
                ball_m: self.ball_m,
                catch: self.catch,
                plane_z_m: self.plane_z_m,
                hand_target_m: None,
                guest_m: None,
            };
            rec.tick(input, &view, &self.pose);
        }
        let mut pose = self.pose.clone();
        match self.tip_s {
            Some((from, until)) if now_s >= from && now_s < until => {
                if let Some(j) = self.roll_joint {
                    pose.set(j, TIP_ROLL_RAD);
                }
            }
            Some((_, until)) if now_s >= until => self.tip_s = None,
            _ => {}
        }
        pose.into()
    }
    fn done(&self) -> bool {
        self.printed >= self.throws
    }
}

pub fn run(a: SimArgs) -> anyhow::Result<i32> {
    let figure = Arc::new(Figure::load(&a.figure)?);
    let mut config = WorldConfig::new(&figure, a.seed, a.profile)
        .with_conditions(skyshow::sim::conditions::Conditions::named(a.conditions));
    config.scene = a.scene;
    config.max_throws = Some(a.throws);
    if let Some(s) = a.interval_s {
        anyhow::ensure!(
            s.is_finite() && s > 0.3,
            "--interval-s must be more than 0.3 s, got {s}"
        );
        config.throw_interval_s = s;
    }
    if let Some(z) = a.plane_z_m {
        anyhow::ensure!(
            z.is_finite() && z > 0.0,
            "--plane-z-m must be a positive height, got {z}"
        );
        config.plane_z_m = z;
    }
    let gravity = if a.calibration.exists() {
        let cal = skyshow::ik::Calibration::load(&a.calibration, &figure)?;
        cal.gravity_mps2.map_or(
            BallisticConfig::default().gravity_mps2,
            nalgebra::Vector3::from,
        )
    } else {
        BallisticConfig::default().gravity_mps2
    };
    let log = ThrowLog::new(config.plane_z_m);
    let config_plane_z = config.plane_z_m;
    let world = World::new(figure.clone(), config);
    let scene = world.scene().clone();
    let clock: Arc<dyn Clock> = if a.fast {
        Arc::new(SimClock::new())
    } else {
        Arc::new(RealClock::new())
    };
    let (specs, patch) = super::outputs::parse(&a.output, a.patch.as_deref(), &figure, a.fast)?;
    let colors = match a.profile {
        Profile::Juggler => Thrower::JUGGLING_COLORS
            .iter()
            .map(|c| c.to_string())
            .collect(),
        _ => vec!["red".to_string()],
    };
    let camera = CameraModel::load(&a.camera).map_err(|e| anyhow::anyhow!("{e}"))?;
    let sensing = Sensing::camera(&a.perception, camera.clone(), colors)?;
    let rig = SimRig::start(world, clock.clone(), sensing)?;
    let protected = [
        a.figure.clone(),
        a.perception.clone(),
        a.camera.clone(),
        a.calibration.clone(),
    ];
    let mut outputs = output::build(
        &specs,
        &figure,
        Some(Box::new(rig.output())),
        patch.as_ref(),
        &protected,
        a.fast,
    )
    .context("setting up the outputs")?;
    let ready = figure
        .pose("ready")
        .cloned()
        .unwrap_or_else(|| figure.rest_pose());
    let mut metadata = std::collections::BTreeMap::new();
    metadata.insert("seed".to_string(), a.seed.to_string());
    metadata.insert("fast".to_string(), a.fast.to_string());
    metadata.insert("output".to_string(), a.output.clone());
    metadata.insert("scene".to_string(), a.scene.to_string());
    let recorder = super::record::start_for(
        a.record.path(Path::new("sim"), false),
        a.record.live()?,
        &figure,
        camera.camera_to_world,
        &protected,
        metadata,
        &a.record.allow_origin,
    )?;
    if let Some(r) = &recorder {
        outputs.0.push(Box::new(r.output()));
    }
    let mut standby = Standby {
        tip_s: None,
        roll_joint: figure.joint_id("l_forearm_roll"),
        recorder,
        ball_m: None,
        catch: None,
        plane_z_m: config_plane_z,
        term: super::console::Terminal::stdout(),
        pose: ready,
        log,
        truth: skyshow::sim::driver::TruthQueue::new(rig.truth().expect("the rig's own tap")),
        printed: 0,
        throws: a.throws,
        predictor: Predictor::new(
            a.estimator,
            config_plane_z,
            BallisticConfig {
                camera_m: Some(camera.camera_to_world.translation.vector),
                drag_k_per_m: PerceptionConfig::load(&a.perception)?.ball.drag_k_per_m(),
                gravity_mps2: gravity,
                ..BallisticConfig::default()
            },
        ),
        predicted: Vec::new(),
        prediction_errors_m: Vec::new(),
        score: PerceptionScore::in_scene(
            camera.clone(),
            &PerceptionConfig::load(&a.perception)?,
            scene,
        ),
    };
    let stop = StopFlag::new();
    stop.install_signal_handlers()?;
    let config = LoopConfig {
        // Long enough for every throw and its ball to come down.
        max_ticks: Some(((a.throws as f64 * 6.0 + 10.0) * figure.control_rate_hz) as u64),
        watchdog: Some(super::watchdog()),
        ..LoopConfig::default()
    };
    if let Some(rt) = super::realtime(a.fast, false).filter(|r| r.is_ordinary()) {
        errln!("skyshow sim: {}", rt.describe());
    }
    let report = rig.drive(clock, &figure, &mut standby, &mut outputs, stop, config)?;
    let (_, stats) = rig.stop();
    if let Some(line) = standby.recorder.take().and_then(super::record::finished) {
        errln!("{line}");
    }
    let open = standby.log.take_open();
    standby.print(open);
    // Every row out before the summaries on stderr.
    std::mem::replace(&mut standby.term, super::console::Terminal::closed())
        .finish(std::time::Duration::from_secs(5));
    errln!("skyshow sim: {}", standby.score.summary());
    let errors = &mut standby.prediction_errors_m;
    errors.sort_by(f64::total_cmp);
    errln!(
        "skyshow sim: prediction ({}): {} throws predicted, median catch-point error of the last prediction {:.1} cm",
        a.estimator,
        errors.len(),
        skyshow::lab::report::quantile(errors, 0.5) * 100.0
    );
    if let Some(stats) = stats {
        errln!(
            "skyshow sim: perception took a median {:.0} µs a frame while tracking ({} frames), {:.0} µs with a full search ({} frames); {} unusable frames",
            stats.tracking_us.quantile(0.5),
            stats.tracking_us.len(),
            stats.search_us.quantile(0.5),
            stats.search_us.len(),
            stats.bad_frames
        );
    }
    if specs.contains(&OutputSpec::Sim) {
        errln!(
            "skyshow sim: {} ticks, {} missed ({} overruns), max lateness {:.2} ms{}",
            report.ticks,
            report.missed_ticks,
            report.overruns,
            report.max_late_ns as f64 * 1e-6,
            match &report.estop {
                Some(e) => format!(", {e}"),
                None => String::new(),
            }
        );
    }
    Ok(super::exit_code(&report))
}
