//! `skyshow record-sim` and `skyshow perceive`: recorded RGB-D sequences.
//!
//! `record-sim OUT` writes a sequence folder from the simulator (the figure
//! holding its ready pose, a thrower throwing, in the room `--scene`
//! names), with ground truth (the balls, the guest's head, the heads of the
//! people walking through).
//! `perceive DIR` (or `perceive openni2:FILE.oni`) runs the ball pipeline
//! (and the face detector for the head) on every frame of a sequence and
//! prints one JSON line per frame.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Args;

use super::args;
use serde_json::json;

use skyshow::camera::openni2::OniFile;
use skyshow::camera::recording::{FrameSupply, SequenceFrames};
use skyshow::clock::deadline_ns;
use skyshow::figure::Figure;
use skyshow::perception::head::{DEFAULT_CASCADE, HeadDetector};
use skyshow::perception::sequence::{Sequence, SequenceWriter};
use skyshow::perception::stage::Faces;
use skyshow::perception::{BallDetector, CameraModel, PerceptionConfig};
use skyshow::sim::camera::SimCamera;
use skyshow::sim::conditions::{Conditions, ConditionsName};
use skyshow::sim::scenes::SceneName;
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};
use skyshow::stats::LogHistogram;
use std::time::Instant;

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The folder to write (created if missing).
    pub out: PathBuf,
    #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>, default_value_t = 3)]
    pub throws: usize,
    #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value = "novice")]
    pub profile: Profile,
    /// Seconds between throws.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.5, 600.0, "s"), default_value_t = 2.5)]
    pub interval_s: f64,
    /// kind (the simulator as it was) or hard (spinning balls, a tilted
    /// measuring frame, motion blur, a thrower in a red shirt).
    #[arg(long, default_value = "kind")]
    pub conditions: ConditionsName,
    /// The room the camera films: studio (the default), living_room, hall
    /// or workshop (docs/SIMULATION.md, "Scenes").
    #[arg(long, default_value = "studio")]
    pub scene: SceneName,
    #[arg(long, default_value = "shows/figures/sky.yaml")]
    pub figure: PathBuf,
    /// The camera's intrinsics and pose (the simulator renders from it).
    #[arg(long, default_value = "shows/camera.yaml")]
    pub camera: PathBuf,
}

pub fn record(a: RecordArgs) -> anyhow::Result<i32> {
    anyhow::ensure!(
        a.interval_s.is_finite() && a.interval_s > 0.3,
        "--interval-s must be more than 0.3 s"
    );
    let figure = Arc::new(Figure::load(&a.figure)?);
    let conditions = Conditions::named(a.conditions);
    let mut config = WorldConfig::new(&figure, a.seed, a.profile).with_conditions(conditions);
    config.scene = a.scene;
    config.max_throws = Some(a.throws);
    config.throw_interval_s = a.interval_s;
    let mut world = World::new(figure.clone(), config);
    world.command(figure.pose("ready").unwrap_or(&figure.rest_pose()));
    let model = CameraModel::load(&a.camera).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut camera = SimCamera::for_world(model.clone(), &world);
    let mut writer = SequenceWriter::create(&a.out, &model)?;
    let fps = model.fps.round() as u64;
    let limit_ns = ((a.throws as f64 * a.interval_s + 4.0) * 1e9) as u64;
    let mut k = 0;
    loop {
        let t_ns = deadline_ns(k, fps);
        if t_ns > limit_ns || (world.finished() && t_ns > 1_500_000_000) {
            break;
        }
        world.advance_to(t_ns);
        let snap = world.snapshot();
        let rendered = camera.render(&snap, &figure);
        let mut truth: Vec<(String, nalgebra::Vector3<f64>)> = snap
            .balls
            .iter()
            .map(|b| (b.color.clone(), b.pos_m))
            .collect();
        truth.push(("head".to_string(), snap.guest_head_m));
        // The heads of the people walking through the room.
        truth.extend(snap.people.iter().map(|p| ("person".to_string(), p.head_m)));
        writer.push(t_ns as f64 * 1e-9, &rendered.frame, &truth)?;
        k += 1;
    }
    let n = writer.finish()?;
    errln!(
        "skyshow record-sim: wrote {n} frames to {}",
        a.out.display()
    );
    Ok(0)
}

#[derive(Debug, Args)]
pub struct PerceiveArgs {
    /// A recorded sequence folder, or `openni2:FILE.oni` (an OpenNI2
    /// recording, through OpenNI2's file driver).
    #[arg(value_name = "DIR|openni2:FILE")]
    pub source: String,
    /// For a `.oni` file with no camera.yaml beside it: the camera whose
    /// pose it is taken to have (its intrinsics are the file's own).
    #[arg(long, default_value = "shows/camera.yaml")]
    pub camera: PathBuf,
    /// Only these colours (comma-separated); default: every colour.
    #[arg(long, value_delimiter = ',')]
    pub colors: Vec<String>,
    /// The ball pipeline's settings.
    #[arg(long, default_value = "shows/perception.yaml")]
    pub perception: PathBuf,
    /// The face detector's cascade file.
    #[arg(long, default_value = DEFAULT_CASCADE)]
    pub cascade: PathBuf,
    /// Look for the face on every N-th frame (the head is held between
    /// looks), as the running engine does (6).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000), default_value_t = 6)]
    pub head_every: u32,
    /// Run the face detector on this thread instead of its own (slower, but
    /// each frame's head is the same every run).
    #[arg(long)]
    pub head_inline: bool,
    /// `ros2`: publish each frame's observation (balls and head, stamped
    /// with the capture time) on /skyshow/observations, for `skyshow run
    /// --camera ros2-observations` on another host; a recording is then
    /// played in real time (docs/ROS2.md).
    #[arg(long, value_name = "ros2")]
    pub publish: Option<PublishTo>,
}

/// Where `perceive` publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PublishTo {
    Ros2,
}

/// A ROS 2 camera's frames as a supply of frames (`perceive ros2[:NS]`).
struct Ros2Frames {
    cam: skyshow::camera::ros2::Ros2Camera,
}

impl FrameSupply for Ros2Frames {
    fn next_frame(&mut self) -> Result<Option<skyshow::camera::recording::SuppliedFrame>, String> {
        use skyshow::perception::observation::SensorMsg;
        loop {
            for n in std::mem::take(&mut *self.cam.notes.lock().unwrap_or_else(|e| e.into_inner()))
            {
                errln!("skyshow perceive: {n}");
            }
            match self
                .cam
                .frames
                .recv_timeout(std::time::Duration::from_millis(200))
            {
                Ok(SensorMsg::Observation(o)) => {
                    // On the clock that started with the command.
                    let offset_ns = o.capture_ns;
                    let frame = match (o.frame, o.frame_error) {
                        (Some(f), _) => Ok(Arc::try_unwrap(f).unwrap_or_else(|a| (*a).clone())),
                        (None, Some(e)) => Err(e),
                        (None, None) => continue,
                    };
                    return Ok(Some(skyshow::camera::recording::SuppliedFrame {
                        offset_ns,
                        t_s: o.capture_ns as f64 * 1e-9,
                        frame,
                    }));
                }
                Ok(SensorMsg::Barrier(_)) => continue,
                Ok(SensorMsg::Failed(why)) => return Err(why),
                Err(crossbeam::channel::RecvTimeoutError::Timeout) => continue,
                Err(crossbeam::channel::RecvTimeoutError::Disconnected) => return Ok(None),
            }
        }
    }
}

pub fn perceive(a: PerceiveArgs) -> anyhow::Result<i32> {
    let config = PerceptionConfig::load(&a.perception)?;
    let colors = if a.colors.is_empty() {
        config.color_names()
    } else {
        a.colors.clone()
    };
    for c in &colors {
        anyhow::ensure!(
            config.color(c).is_some(),
            "unknown colour `{c}` (known: {})",
            config.color_names().join(", ")
        );
    }
    // A folder, a `.oni` file through OpenNI2's file driver, or a ROS 2
    // camera's topics.
    let unix_at_start_ns = skyshow::ros2::stamps::unix_now_ns();
    let started = Arc::new(skyshow::clock::RealClock::new());
    let ros2_ns = match a.source.as_str() {
        "ros2" => Some(None),
        s => s.strip_prefix("ros2:").map(Some),
    };
    let (mut supply, camera): (Box<dyn FrameSupply>, CameraModel) =
        match a.source.strip_prefix("openni2:") {
            _ if ros2_ns.is_some() => {
                let stand_in = CameraModel::load(&a.camera).map_err(anyhow::Error::msg)?;
                let config = skyshow::ros2::Ros2Config::from_env()?;
                let cam = skyshow::camera::ros2::Ros2Camera::open(
                    &config,
                    skyshow::camera::ros2::Ros2Topics::new(ros2_ns.flatten(), None, None, None),
                    &stand_in,
                    started.clone(),
                    std::time::Duration::from_secs(10),
                )?;
                let camera = cam.camera.clone();
                (Box::new(Ros2Frames { cam }), camera)
            }
            Some(file) => {
                let stand_in = CameraModel::load(&a.camera).map_err(anyhow::Error::msg)?;
                let exe = std::env::current_exe()?;
                let (oni, setup) = OniFile::open(std::path::Path::new(file), &exe, &stand_in)?;
                errln!(
                    "skyshow perceive: {file}: {}; {}",
                    setup.camera_from,
                    setup.registration
                );
                (Box::new(oni), setup.camera)
            }
            None => {
                let seq = Sequence::open(std::path::Path::new(&a.source))?;
                let camera = seq.camera.clone();
                (Box::new(SequenceFrames::new(seq)), camera)
            }
        };
    let mut detector = BallDetector::new(config, camera.clone())?;
    let mut heads = match HeadDetector::new(&a.cascade) {
        Ok(h) => Some(Faces::start(
            Box::new(h),
            Box::new(camera.clone()),
            !a.head_inline,
        )),
        Err(e) => {
            errln!("skyshow perceive: warning: no head tracking: {e}");
            None
        }
    };
    let mut publisher = match a.publish {
        Some(PublishTo::Ros2) => {
            let config = skyshow::ros2::Ros2Config::from_env()?;
            let p = skyshow::ros2::observations::ObservationPublisher::open(&config)?;
            errln!(
                "skyshow perceive: publishing observations on {} (ROS_DOMAIN_ID {})",
                skyshow::camera::ros2::OBSERVATIONS_TOPIC,
                config.domain_id
            );
            Some(p)
        }
        None => None,
    };
    // A recording is played in real time when published (a live camera is
    // real time already).
    let pace_from = (publisher.is_some() && ros2_ns.is_none()).then(Instant::now);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    // Per-stage times on the frames' thread: decoding the images, the ball
    // pipeline, handing the frame to the face detector (or, inline, running
    // it on its turn), the perception stage's share (balls and head, not
    // decoding), in all (docs/BENCHMARKS.md).
    let mut stage_ms: [(&str, LogHistogram); 5] = [
        ("decode", LogHistogram::new()),
        ("balls", LogHistogram::new()),
        ("head", LogHistogram::new()),
        ("balls and head", LogHistogram::new()),
        ("total", LogHistogram::new()),
    ];
    let mut frames = 0usize;
    loop {
        let t0 = Instant::now();
        let Some(supplied) = supply.next_frame().map_err(anyhow::Error::msg)? else {
            break;
        };
        if let Some(start) = pace_from {
            let due = std::time::Duration::from_nanos(supplied.offset_ns);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let frame = match supplied.frame {
            Ok(f) => f,
            // A live camera's unusable frame is said and skipped.
            Err(e) if ros2_ns.is_some() => {
                errln!("skyshow perceive: a frame is unusable: {e}");
                continue;
            }
            Err(e) => anyhow::bail!("frame {frames}: {e}"),
        };
        let i = frames;
        frames += 1;
        let t1 = Instant::now();
        let balls = detector
            .detect(&frame, &colors)
            .with_context(|| format!("frame {i} (t_s {})", supplied.t_s))?;
        let t2 = Instant::now();
        let frame = Arc::new(frame);
        let head = match heads.as_mut() {
            Some(h) => {
                let people = detector.people(&frame);
                h.head(&frame, &people, i.is_multiple_of(a.head_every as usize))
            }
            None => None,
        };
        let t3 = Instant::now();
        if let Some(p) = publisher.as_mut() {
            // Capture times from the command's start: a live camera's on
            // its clock, a recording's as it is played.
            p.publish(
                unix_at_start_ns.saturating_add(supplied.offset_ns),
                &balls,
                head,
            );
        }
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        for (k, v) in [ms(t0, t1), ms(t1, t2), ms(t2, t3), ms(t1, t3), ms(t0, t3)]
            .into_iter()
            .enumerate()
        {
            stage_ms[k].1.record(v);
        }
        let line = json!({
            "t_s": supplied.t_s,
            "balls": balls.iter().map(|b| json!({
                "color": b.color,
                "x_m": b.pos_m.x,
                "y_m": b.pos_m.y,
                "z_m": b.pos_m.z,
                "radius_px": b.radius_px,
            })).collect::<Vec<_>>(),
            "head": head.map(|p| json!({"x_m": p.x, "y_m": p.y, "z_m": p.z})),
        });
        writeln!(out, "{line}")?;
    }
    if frames == 0 {
        return Ok(0);
    }
    let per_stage: Vec<String> = stage_ms
        .iter()
        .map(|(name, h)| {
            format!(
                "{name} {:.1} / {:.1} / {:.1} / {:.1} ms",
                h.mean(),
                h.quantile(0.5),
                h.quantile(0.95),
                h.max()
            )
        })
        .collect();
    let faces = match &heads {
        None => " (no head tracking)".to_string(),
        Some(f) if f.detect_ms().is_empty() => "; the face detector looked at no frame".to_string(),
        Some(f) => {
            let d = f.detect_ms();
            format!(
                "; the face detector looked at {} frame{} (every {}{}): {:.1} / {:.1} / {:.1} / {:.1} ms a look",
                d.len(),
                if d.len() == 1 { "" } else { "s" },
                a.head_every,
                if a.head_inline {
                    ", inline"
                } else {
                    ", on its own thread"
                },
                d.mean(),
                d.quantile(0.5),
                d.quantile(0.95),
                d.max()
            )
        }
    };
    errln!(
        "skyshow perceive: {frames} frame{}, mean / median / p95 / max a frame: {}{faces}",
        if frames == 1 { "" } else { "s" },
        per_stage.join(", "),
    );
    Ok(0)
}
