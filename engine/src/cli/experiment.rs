//! `skyshow experiment ...`: measurements that back the figures in
//! docs/BENCHMARKS.md.
//!
//! `arm-speed` measures the left arm's top palm speeds from the figure file:
//! for catching moves (horizontal directions, from poses around `ready`,
//! with the smallest joint velocities that give the direction, scaled until
//! one joint reaches its limit) and for the throwing arc (shoulder, elbow
//! and wrist pitch all at their velocity limits, the same way).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::args;
use nalgebra::{DMatrix, Vector3};
use serde_json::json;

use skyshow::figure::{Figure, Pose};
use skyshow::perception::{BallDetector, CameraModel, PerceptionConfig};
use skyshow::prediction::EstimatorKind;
use skyshow::rng::RandomStream;
use skyshow::runtime::deadline_ns;
use skyshow::sim::camera::SimCamera;
use skyshow::sim::report::{PerceptionScore, quantile};
use skyshow::sim::thrower::{Profile, Thrower};
use skyshow::sim::{World, WorldConfig};
use skyshow::stats::LogHistogram;

#[derive(Debug, Args)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    pub which: Which,
}

#[derive(Debug, Subcommand)]
pub enum Which {
    /// Partner juggling with simulated skilled jugglers: consecutive robot
    /// catches per session (a session ends at the robot's first miss, or
    /// after `--max-throws`).
    Juggle {
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<10_000>, default_value_t = 20)]
        sessions: usize,
        #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "shows/juggle.yaml")]
        show: PathBuf,
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<10_000>, default_value_t = 40)]
        max_throws: usize,
        /// Seconds between the juggler's throws.
        #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.5, 600.0, "s"), default_value_t = 1.6)]
        interval_s: f64,
    },
    /// The paper's catching experiment (III, Fig. 7): throws at the figure
    /// running the catch show through the camera, perception, prediction
    /// and IK; success inside the feasible region, overall, and the
    /// missed-ball detection.
    Catch {
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>, default_value_t = 600)]
        throws: usize,
        #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "mixed")]
        profile: Profile,
        /// `paper`: the paper's estimator and linear IK, and the show's
        /// `paper` variant (its timings) if it has one; `skyshow`: the show
        /// as written, the best the engine does with the same figure.
        #[arg(long, default_value = "skyshow")]
        config: EstimatorKind,
        #[arg(long, default_value = "shows/catch.yaml")]
        show: PathBuf,
        /// Where to draw the success-rate map (PNG).
        #[arg(long)]
        heatmap: Option<PathBuf>,
        /// Where to write one JSON line per throw: the simulator's record
        /// of it, the anticipated catch and the show's verdict.
        #[arg(long)]
        records: Option<PathBuf>,
        /// Seconds between throws.
        #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.5, 600.0, "s"), default_value_t = 4.0)]
        interval_s: f64,
        /// How far in front of the figure the guest sits.
        #[arg(long, allow_negative_numbers = true, value_parser = args::number(1.0, 5.0, "m"), default_value_t = 2.5)]
        guest_m: f64,
    },
    /// Hours of the catch show in the simulator, with throws, a reload
    /// every few minutes and injected sensor faults (dropped frames,
    /// outages, NaN depth, false detections, latency spikes, corrupt
    /// frames): memory over time, missed ticks, the catch rate hour by
    /// hour (JSON).
    Soak {
        #[arg(long, default_value_t = 8.0, allow_negative_numbers = true, value_parser = args::number(0.01, 48.0, "h"))]
        hours: f64,
        #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = args::seed)]
        seed: u64,
        #[arg(long, default_value = "shows/catch.yaml")]
        show: PathBuf,
        /// Simulated seconds between reloads of the show's files.
        #[arg(long, default_value_t = 180.0, allow_negative_numbers = true, value_parser = args::number(1.0, 86_400.0, "s"))]
        reload_every_s: f64,
        /// Simulated seconds between fault episodes (0: none).
        #[arg(long, default_value_t = 45.0, allow_negative_numbers = true, value_parser = args::number(0.0, 86_400.0, "s"))]
        fault_every_s: f64,
        /// Simulated seconds between memory readings.
        #[arg(long, default_value_t = 600.0, allow_negative_numbers = true, value_parser = args::number(1.0, 86_400.0, "s"))]
        sample_every_s: f64,
    },
    /// Time from saving a show file to the new version being ready, over
    /// repeated edits (write-then-rename saves of a copy of the show).
    Reload {
        #[arg(long, default_value = "shows/catch.yaml")]
        show: PathBuf,
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<1000>, default_value_t = 20)]
        edits: usize,
    },
    /// Catch-point and timing errors of both estimators at 300, 200, 100
    /// and 66 ms before the crossing, on simulated throws seen through the
    /// camera and the ball pipeline.
    Prediction {
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>, default_value_t = 1000)]
        throws: usize,
        #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "novice")]
        profile: Profile,
        /// Also write the measurements as a CSV for `skyshow predict`.
        #[arg(long)]
        write_csv: Option<PathBuf>,
        #[arg(long, default_value = "shows/figures/sky.yaml")]
        figure: PathBuf,
        #[arg(long, default_value = "shows/perception.yaml")]
        perception: PathBuf,
        /// The camera's intrinsics and pose.
        #[arg(long, default_value = "shows/camera.yaml")]
        camera: PathBuf,
    },
    /// The ball pipeline's accuracy on simulated throws: 3D error of balls
    /// 2-3 m from the camera, detection rate, false detections.
    Perception {
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<100_000>, default_value_t = 100)]
        throws: usize,
        #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "novice")]
        profile: Profile,
        #[arg(long, default_value = "shows/figures/sky.yaml")]
        figure: PathBuf,
        #[arg(long, default_value = "shows/perception.yaml")]
        perception: PathBuf,
        /// The camera's intrinsics and pose.
        #[arg(long, default_value = "shows/camera.yaml")]
        camera: PathBuf,
    },
    /// Top palm speeds of catching moves and of the throwing arc.
    ArmSpeed {
        #[arg(long, default_value = "shows/figures/sky.yaml")]
        figure: PathBuf,
        /// Poses sampled around `ready`.
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<1_000_000>, default_value_t = 2000)]
        samples: usize,
        #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
        seed: u64,
    },
}

pub fn run(a: ExperimentArgs) -> anyhow::Result<i32> {
    match a.which {
        Which::ArmSpeed {
            figure,
            samples,
            seed,
        } => arm_speed(&Figure::load(&figure)?, samples, seed),
        Which::Perception {
            throws,
            seed,
            profile,
            figure,
            perception,
            camera,
        } => perception_accuracy(&figure, &perception, &camera, throws, seed, profile),
        Which::Reload { show, edits } => reload_latency(&show, edits),
        Which::Soak {
            hours,
            seed,
            show,
            reload_every_s,
            fault_every_s,
            sample_every_s,
        } => {
            let mut config = skyshow::sim::soak::SoakConfig::new(&show, hours, seed);
            config.reload_every_s = reload_every_s;
            config.sample_every_s = sample_every_s;
            config.faults.episode_every_s = fault_every_s;
            let report = skyshow::sim::soak::run(config)?;
            outln!("{}", serde_json::to_string_pretty(&report)?);
            Ok(i32::from(report.estop.is_some() || report.missed_ticks > 0))
        }
        Which::Juggle {
            sessions,
            seed,
            show,
            max_throws,
            interval_s,
        } => juggle_experiment(&show, sessions, seed, max_throws, interval_s),
        Which::Catch {
            throws,
            seed,
            profile,
            config,
            show,
            heatmap,
            records,
            interval_s,
            guest_m,
        } => catch_experiment(
            &show,
            CatchSetup {
                throws,
                seed,
                profile,
                config,
                interval_s,
                guest_m,
            },
            heatmap.as_deref(),
            records.as_deref(),
        ),
        Which::Prediction {
            throws,
            seed,
            profile,
            write_csv,
            figure,
            perception,
            camera,
        } => prediction_accuracy(
            &figure,
            &perception,
            &camera,
            throws,
            seed,
            profile,
            write_csv.as_deref(),
        ),
    }
}

fn arm_speed(f: &Figure, samples: usize, seed: u64) -> anyhow::Result<i32> {
    let ready = f.pose("ready").cloned().unwrap_or_else(|| f.rest_pose());
    let chain = &f.left_arm;
    // Catching uses the arm and fingers only (paper II-E): the body joints
    // of the chain stay still.
    let arm: Vec<usize> = chain
        .links
        .iter()
        .enumerate()
        .filter(|(_, l)| f.joint(l.joint).group == skyshow::figure::JointGroup::LeftArm)
        .map(|(k, _)| k)
        .collect();
    let mut rng = RandomStream::new(seed, "arm-speed");
    let mut catching = Vec::with_capacity(samples);
    for _ in 0..samples {
        let mut pose = ready.clone();
        for &k in &arm {
            let j = chain.links[k].joint;
            let lim = f.joint(j);
            pose.set(j, lim.clamp(pose.get(j) + rng.range(-0.35, 0.35)));
        }
        let angle = rng.range(0.0, std::f64::consts::TAU);
        let dir = Vector3::new(angle.cos(), angle.sin(), 0.0);
        catching.push(max_speed_along(f, &pose, &arm, &dir));
    }
    catching.sort_by(f64::total_cmp);
    let pct = |p: f64| catching[((catching.len() - 1) as f64 * p).round() as usize];

    // The throwing arc: the pitch joints (axes along -y) all at their limits,
    // turning the palm forward and up.
    let jac = chain.jacobian(&ready);
    let mut qdot = Pose {
        rad: vec![0.0; f.dof()],
    };
    for &k in &arm {
        let link = &chain.links[k];
        if link.axis.y.abs() > 0.99 {
            qdot.set(
                link.joint,
                f.joint(link.joint).max_velocity_rad_s * -link.axis.y.signum(),
            );
        }
    }
    let mut throw = Vector3::zeros();
    for (k, link) in chain.links.iter().enumerate() {
        throw += jac.column(k) * qdot.get(link.joint);
    }
    let report = json!({
        "catching_moves_mps": {"samples": samples, "median": pct(0.5), "p90": pct(0.9), "max": pct(1.0)},
        "throwing_arc_mps": throw.norm(),
        "hand_speed_cap_mps": f.hand_speed_max_mps,
    });
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(0)
}

/// The fastest the palm can move along `dir` with the smallest joint
/// velocities that produce that direction (pseudo-inverse), scaled until one
/// joint reaches its velocity limit.
fn max_speed_along(f: &Figure, pose: &Pose, arm: &[usize], dir: &Vector3<f64>) -> f64 {
    let jac = f.left_arm.jacobian(pose);
    let sub = DMatrix::from_fn(3, arm.len(), |r, c| jac[(r, arm[c])]);
    let Ok(pinv) = sub.pseudo_inverse(1e-9) else {
        return 0.0;
    };
    let q = pinv * nalgebra::DVector::from_column_slice(dir.as_slice());
    let mut scale = f64::INFINITY;
    for (c, &k) in arm.iter().enumerate() {
        let vmax = f.joint(f.left_arm.links[k].joint).max_velocity_rad_s;
        if q[c].abs() > 1e-12 {
            scale = scale.min(vmax / q[c].abs());
        }
    }
    scale
}

/// Renders every camera frame of `throws` simulated throws (the figure
/// at rest), runs the ball pipeline on each and scores it
/// against the ground truth.
fn perception_accuracy(
    figure_path: &std::path::Path,
    perception_path: &std::path::Path,
    camera_path: &std::path::Path,
    throws: usize,
    seed: u64,
    profile: Profile,
) -> anyhow::Result<i32> {
    let figure = std::sync::Arc::new(Figure::load(figure_path)?);
    let config = PerceptionConfig::load(perception_path)?;
    let mut wc = WorldConfig::new(&figure, seed, profile);
    wc.max_throws = Some(throws);
    wc.throw_interval_s = if profile == Profile::Juggler {
        1.0
    } else {
        2.5
    };
    // The figure at rest, arm down: every ball flies freely (a ball caught
    // in the palm would lie there, in view, for the rest of the run).
    let mut world = World::new(figure.clone(), wc);
    world.command(&figure.rest_pose());
    let model = CameraModel::load(camera_path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut camera = SimCamera::new(model.clone(), &figure, world.guest(), seed);
    let mut detector = BallDetector::new(config.clone(), model.clone())?;
    let mut score = PerceptionScore::new(model.clone(), &config);
    let colors: Vec<String> = match profile {
        Profile::Juggler => Thrower::JUGGLING_COLORS
            .iter()
            .map(|c| c.to_string())
            .collect(),
        _ => vec!["red".to_string()],
    };
    let fps = model.fps.round() as u64;
    let mut k = 0;
    let mut tracking_us = LogHistogram::new();
    let mut search_us = LogHistogram::new();
    while !(world.finished() && k > 0) {
        world.advance_to(deadline_ns(k, fps));
        let snap = world.snapshot();
        let rendered = camera.render(&snap, &figure);
        let start = std::time::Instant::now();
        let found = detector.detect(&rendered.frame, &colors)?;
        let us = start.elapsed().as_secs_f64() * 1e6;
        if detector.last_full_searches == 0 {
            tracking_us.record(us)
        } else {
            search_us.record(us)
        }
        score.observe(&snap, &rendered.ball_visible, &found);
        k += 1;
    }
    let (n_all, all) = score.in_range(0.0, f64::INFINITY);
    let (n_23, e_23) = score.in_range(2.0, 3.0);
    let report = json!({
        "throws": throws,
        "profile": profile.to_string(),
        "seed": seed,
        "frames": score.frames,
        "sightings": n_all,
        "detected": all.len(),
        "detection_rate": all.len() as f64 / n_all.max(1) as f64,
        "error_cm": {"median": quantile(&all, 0.5) * 100.0, "p90": quantile(&all, 0.9) * 100.0},
        "at_2_to_3_m": {
            "sightings": n_23,
            "detected": e_23.len(),
            "median_error_cm": quantile(&e_23, 0.5) * 100.0,
            "p90_error_cm": quantile(&e_23, 0.9) * 100.0,
        },
        "false_detections": score.false_detections,
        "false_detection_frames": score.false_frames,
        "false_detections_by_source": score.false_by_source,
        "false_detection_frame_rate": score.false_frames as f64 / score.frames.max(1) as f64,
        "frame_us": {
            "tracking_median": tracking_us.quantile(0.5),
            "tracking_frames": tracking_us.len(),
            "search_median": search_us.quantile(0.5),
            "search_frames": search_us.len(),
        },
    });
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(0)
}

/// Throws seen through the camera with the figure at rest (so every ball
/// flies freely through the plane), then every estimator on the same
/// measurements, scored against each throw's true crossing.
fn prediction_accuracy(
    figure_path: &std::path::Path,
    perception_path: &std::path::Path,
    camera_path: &std::path::Path,
    throws: usize,
    seed: u64,
    profile: Profile,
    csv: Option<&std::path::Path>,
) -> anyhow::Result<i32> {
    use skyshow::prediction::{BallisticConfig, EstimatorKind, Stamp, ThrowTracker, TrackerConfig};
    use skyshow::sim::driver::CameraTiming;
    use skyshow::sim::observe::observe_throws;
    use std::io::Write as _;

    let figure = std::sync::Arc::new(Figure::load(figure_path)?);
    let config = PerceptionConfig::load(perception_path)?;
    let plane_z = figure.catch_plane_z_m;
    let model = CameraModel::load(camera_path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let timing = CameraTiming::default();
    let (samples, records) = observe_throws(
        &figure,
        config.clone(),
        model.clone(),
        profile,
        throws,
        2.0,
        seed,
    )?;
    if let Some(path) = csv {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(f, "t_s,x_m,y_m,z_m")?;
        for s in &samples {
            match s.z_m {
                Some(z) => writeln!(f, "{:.6},{:.6},{:.6},{:.6}", s.capture_s, z.x, z.y, z.z)?,
                None => writeln!(f, "{:.6},,,", s.capture_s)?,
            }
        }
    }

    let horizons_ms = [300.0, 200.0, 100.0, 66.0];
    let variants = [
        ("paper", EstimatorKind::Paper, Stamp::Arrival),
        (
            "paper_capture_stamped",
            EstimatorKind::Paper,
            Stamp::Capture,
        ),
        ("skyshow", EstimatorKind::Skyshow, Stamp::Capture),
    ];
    let ballistic = BallisticConfig {
        camera_m: Some(model.camera_to_world.translation.vector),
        drag_k_per_m: config.ball.drag_k_per_m(),
        ..BallisticConfig::default()
    };
    let mut results = serde_json::Map::new();
    for (name, kind, stamp) in variants {
        let mut tracker = ThrowTracker::new(TrackerConfig::new(plane_z), kind.build(ballistic));
        // (arrival time, throw number, prediction) after every frame.
        let mut outs = Vec::with_capacity(samples.len());
        let mut starts: Vec<(u32, f64)> = Vec::new();
        let mut update_us = Vec::new();
        for s in &samples {
            let t = match stamp {
                Stamp::Capture => s.capture_s,
                Stamp::Arrival => s.arrival_s,
            };
            let clock = std::time::Instant::now();
            let o = tracker.step(t, s.z_m);
            if s.z_m.is_some() {
                update_us.push(clock.elapsed().as_secs_f64() * 1e6);
            }
            if let Some(skyshow::prediction::ThrowEvent::Started { throw }) = o.event {
                starts.push((throw, s.capture_s));
            }

            outs.push((
                s.arrival_s,
                o.throw.filter(|_| o.active || o.prediction.is_some()),
                o.prediction,
            ));
        }
        let mut per_h = serde_json::Map::new();
        for h in horizons_ms {
            let (mut point_cm, mut timing_ms, mut missing) = (Vec::new(), Vec::new(), 0usize);
            for r in &records {
                let Some(truth) = r.plane else { continue };
                // The tracker's throw that started during this flight.
                let Some(&(throw, _)) = starts
                    .iter()
                    .find(|(_, t)| *t >= r.t_release_s - 0.3 && *t <= truth.t_s)
                else {
                    missing += 1;
                    continue;
                };
                let q = truth.t_s - h / 1000.0;
                let pred = outs
                    .iter()
                    .take_while(|(arrival, _, _)| *arrival <= q)
                    .filter(|(_, t, _)| *t == Some(throw))
                    .filter_map(|(_, _, p)| *p)
                    .last();
                match pred {
                    Some(p) => {
                        point_cm.push(
                            ((p.x_m - truth.x_m).powi(2) + (p.y_m - truth.y_m).powi(2)).sqrt()
                                * 100.0,
                        );
                        timing_ms.push((p.t_catch_s - truth.t_s).abs() * 1000.0);
                    }
                    None => missing += 1,
                }
            }
            point_cm.sort_by(f64::total_cmp);
            timing_ms.sort_by(f64::total_cmp);
            per_h.insert(
                format!("{h:.0}_ms"),
                json!({
                    "throws": point_cm.len(),
                    "no_prediction": missing,
                    "point_error_cm": {"median": quantile(&point_cm, 0.5), "p90": quantile(&point_cm, 0.9)},
                    "timing_error_ms": {"median": quantile(&timing_ms, 0.5), "p90": quantile(&timing_ms, 0.9)},
                }),
            );
        }
        update_us.sort_by(f64::total_cmp);
        per_h.insert("update_us_median".into(), json!(quantile(&update_us, 0.5)));
        results.insert(name.to_string(), serde_json::Value::Object(per_h));
    }
    let report = json!({
        "throws": records.len(),
        "profile": profile.to_string(),
        "seed": seed,
        "plane_z_m": plane_z,
        "frames": samples.len(),
        "frames_with_detection": samples.iter().filter(|s| s.z_m.is_some()).count(),
        "camera_latency_ms": timing.latency_ns as f64 * 1e-6,
        "estimators": results,
    });
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(0)
}

/// Copies the show's folder and the animations beside it into a temporary
/// place, watches it, and saves `edits` changes, timing each from the save
/// to the rebuilt show arriving.
fn reload_latency(show: &std::path::Path, edits: usize) -> anyhow::Result<i32> {
    use skyshow::show::Show;
    use skyshow::show::reload::{DEBOUNCE, Reloader};
    use std::time::{Duration, Instant};

    let src = show.parent().unwrap_or(std::path::Path::new("."));
    let root = src.parent().unwrap_or(std::path::Path::new("."));
    let tmp = std::env::temp_dir().join(format!("skyshow-reload-{}", std::process::id()));
    for sub in ["shows", "shows/figures", "animations"] {
        let from = root.join(sub);
        let to = tmp.join(sub);
        std::fs::create_dir_all(&to)?;
        for e in std::fs::read_dir(&from)? {
            let p = e?.path();
            if p.is_file() {
                std::fs::copy(&p, to.join(p.file_name().unwrap_or_default()))?;
            }
        }
    }
    let copy = tmp.join("shows").join(show.file_name().unwrap_or_default());
    let loaded = Show::load(&copy).map_err(|d| anyhow::anyhow!("{d}"))?;
    let load_start = Instant::now();
    let _ = Show::load(&copy).map_err(|d| anyhow::anyhow!("{d}"))?;
    let load_ms = load_start.elapsed().as_secs_f64() * 1e3;
    let mut reloader = Reloader::watch(&loaded)?;
    std::thread::sleep(Duration::from_millis(200));
    let text = std::fs::read_to_string(&copy)?;
    let mut latencies = Vec::new();
    for k in 0..edits {
        let edited = format!("{text}\n# edit {k}\n");
        let part = copy.with_extension("yaml.part");
        std::fs::write(&part, edited)?;
        let saved = Instant::now();
        std::fs::rename(&part, &copy)?;
        match reloader.wait(Duration::from_secs(5)) {
            Some((_, Ok(_))) => latencies.push(saved.elapsed().as_secs_f64() * 1e3),
            Some((_, Err(e))) => anyhow::bail!("the reload was refused: {e}"),
            None => anyhow::bail!("no reload within 5 s"),
        }
        std::thread::sleep(Duration::from_millis(150));
    }
    let _ = std::fs::remove_dir_all(&tmp);
    latencies.sort_by(f64::total_cmp);
    let report = json!({
        "edits": edits,
        "debounce_ms": DEBOUNCE.as_secs_f64() * 1e3,
        "load_validate_compile_ms": load_ms,
        "save_to_ready_ms": {
            "median": quantile(&latencies, 0.5),
            "p90": quantile(&latencies, 0.9),
            "max": quantile(&latencies, 1.0),
        },
    });
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(0)
}

/// The catch show plus the simulator's per-throw truth.
struct CatchRun {
    rt: skyshow::show::runtime::ShowRuntime,
    log: skyshow::sim::report::ThrowLog,
    truth: skyshow::sim::driver::TruthQueue,
    records: Vec<skyshow::sim::report::ThrowRecord>,
    /// The last anticipated catch of each tracked throw, by the tracker's
    /// count (the paper recorded it for every toss, III).
    anticipated: std::collections::BTreeMap<u64, skyshow::prediction::CatchPrediction>,
    throws: usize,
    stop_on_miss: bool,
}

impl CatchRun {
    /// Runs `show` in the simulated world `wc` (camera and ball pipeline
    /// looking for `colors`) until `wc.max_throws` throws are done, or the
    /// first one the hand did not hold if `stop_on_miss`.
    fn run(
        show: skyshow::show::Show,
        wc: WorldConfig,
        colors: Vec<String>,
        seed: u64,
        stop_on_miss: bool,
    ) -> anyhow::Result<CatchRun> {
        let figure = show.figure.clone();
        let throws = wc.max_throws.unwrap_or(0);
        let mut sensing = skyshow::sim::rig::Sensing::for_show(&show);
        if let skyshow::sim::rig::Sensing::Camera { colors: c, .. } = &mut sensing {
            *c = colors;
        }
        let (tap, truth) = crossbeam::channel::unbounded();
        let mut run = CatchRun {
            truth: skyshow::sim::driver::TruthQueue::new(truth),
            log: skyshow::sim::report::ThrowLog::new(wc.plane_z_m),
            rt: {
                let mut rt = skyshow::show::runtime::ShowRuntime::new(show, seed);
                rt.keep_history = true;
                rt
            },
            records: Vec::new(),
            anticipated: Default::default(),
            throws,
            stop_on_miss,
        };
        let ticks = ((throws as f64 * wc.throw_interval_s + 10.0) * figure.control_rate_hz) as u64;
        skyshow::sim::rig::run_tapped(
            &figure,
            wc,
            sensing,
            skyshow::sim::rig::SimRun {
                controller: &mut run,
                truth: Some(tap),
            },
            ticks,
            None,
            skyshow::runtime::StopFlag::new(),
        )?;
        Ok(run)
    }
}

impl skyshow::runtime::Controller for CatchRun {
    fn tick(&mut self, input: &skyshow::runtime::TickInput) -> skyshow::runtime::TickOutput {
        for o in input.new {
            for t in self.truth.up_to(o.capture_ns) {
                self.log.observe(&t.events);
            }
        }
        self.records.extend(self.log.take_done());
        self.rt.messages.clear();
        let out = self.rt.tick(input);
        if let Some(p) = self.rt.catch_prediction() {
            self.anticipated.insert(self.rt.throws_tracked, p);
        }
        out
    }
    fn done(&self) -> bool {
        self.records.len() >= self.throws
            || (self.stop_on_miss
                && self
                    .records
                    .iter()
                    .any(|r| r.hand != skyshow::sim::report::HandOutcome::Held))
    }
}

/// One run of the catching experiment.
struct CatchSetup {
    throws: usize,
    seed: u64,
    profile: Profile,
    config: EstimatorKind,
    interval_s: f64,
    guest_m: f64,
}

fn catch_experiment(
    show_path: &std::path::Path,
    setup: CatchSetup,
    heatmap: Option<&std::path::Path>,
    records_path: Option<&std::path::Path>,
) -> anyhow::Result<i32> {
    let CatchSetup {
        throws,
        seed,
        profile,
        config,
        interval_s,
        guest_m,
    } = setup;
    use skyshow::ik::IkKind;
    use skyshow::ik::map::Region;
    use skyshow::show::Show;
    use skyshow::sim::report::HandOutcome;

    let started = std::time::Instant::now();
    let variant = match config {
        EstimatorKind::Paper => Some("paper"),
        EstimatorKind::Skyshow => None,
    };
    let load = |v| Show::load_variant(show_path, v).map_err(|d| anyhow::anyhow!("{d}"));
    let mut show = load(None)?;
    // A show without a `paper` variant runs as written.
    if let Some(v) = variant.filter(|v| show.variant_names.iter().any(|n| n == v)) {
        show = load(Some(v))?;
    }
    show.estimator = config;
    show.ik = match config {
        EstimatorKind::Paper => IkKind::Linear,
        EstimatorKind::Skyshow => IkKind::Local,
    };
    let figure = show.figure.clone();
    let evaluation = show.calibration.evaluation.clone().unwrap_or_default();
    let region = Region::from_json(&evaluation["linear_feasible_map"]).ok_or_else(|| {
        anyhow::anyhow!("the calibration has no feasible map: run `skyshow calibrate`")
    })?;
    let own_region = Region::from_json(
        &evaluation[if config == EstimatorKind::Paper {
            "linear_feasible_map"
        } else {
            "local_feasible_map"
        }],
    );
    let default_hand = evaluation["default_hand_m"]
        .as_array()
        .and_then(|v| Some((v.first()?.as_f64()?, v.get(1)?.as_f64()?)));
    let mut wc = WorldConfig::new(&figure, seed, profile);
    wc.max_throws = Some(throws);
    wc.throw_interval_s = interval_s;
    wc.plane_z_m = show.calibration.plane_z_m;
    wc.guest_distance_m = guest_m;
    // The experts cover the paper's feasible catching region (both
    // configurations get the same throws).
    wc.expert_area = Some(skyshow::sim::thrower::AimArea {
        cell_m: region.cell_m,
        centres_m: region.cell_centres_m(),
    });
    let colors = show.colors.clone();
    let mut run = CatchRun::run(show, wc, colors, seed, false)?;
    // The region the torso twist adds, if the show let the torso twist.
    let twist_max_rad = Some(run.rt.twist_allowed_max_rad).filter(|&t| t > 0.0);
    let mut records = std::mem::take(&mut run.records);
    records.extend(run.log.take_open());
    records.sort_by_key(|r| r.throw);

    // The show's verdict on each throw: the first miss animation or throw
    // after its release (a throw started is a ball believed caught).
    let decisions: Vec<(f64, bool)> = run
        .rt
        .history
        .iter()
        .filter_map(|t| match t.to.as_str() {
            "missed" | "missed_behind" => Some((t.t_s, true)),
            "throw" => Some((t.t_s, false)),
            _ => None,
        })
        .collect();
    let (mut in_n, mut in_ok, mut all_ok) = (0usize, 0usize, 0usize);
    let (mut correct, mut false_pos, mut false_neg, mut undecided) =
        (0usize, 0usize, 0usize, 0usize);
    let mut points = Vec::new();
    let mut lines = String::new();
    // The paper's measure (III, Fig. 7): by the anticipated catch point.
    let (mut anticipated_n, mut anticipated_in_n, mut anticipated_in_ok) = (0usize, 0usize, 0usize);
    let mut outcomes_in_region = std::collections::BTreeMap::<String, usize>::new();
    // False negatives by what the hand did (the show threw an empty hand).
    let mut missed_but_thrown = std::collections::BTreeMap::<String, usize>::new();
    for r in &records {
        let caught = r.hand == HandOutcome::Held;
        let in_region = r.plane.is_some_and(|p| region.contains(p.x_m, p.y_m));
        if in_region {
            *outcomes_in_region
                .entry(format!("{:?}", r.hand).to_lowercase())
                .or_default() += 1;
            in_n += 1;
            in_ok += usize::from(caught);
        }
        all_ok += usize::from(caught);
        if let Some(p) = r.plane {
            points.push((p.x_m, p.y_m, caught));
        }
        // The throw's anticipated catch: the last tracked throw whose
        // predicted catch falls between its release and the next throw.
        let anticipated = run
            .anticipated
            .values()
            .rev()
            .find(|p| p.t_catch_s >= r.t_release_s && p.t_catch_s < r.t_release_s + interval_s);
        if let Some(p) = anticipated {
            anticipated_n += 1;
            if region.contains(p.x_m, p.y_m) {
                anticipated_in_n += 1;
                anticipated_in_ok += usize::from(caught);
            }
        }
        let decision = decisions
            .iter()
            .find(|(t, _)| *t >= r.t_release_s && *t <= r.t_release_s + interval_s)
            .map(|d| d.1);
        if records_path.is_some() {
            let line = json!({
                "record": r,
                "in_region": in_region,
                "anticipated": anticipated,
                "verdict": decision.map(|missed| if missed { "missed" } else { "caught" }),
            });
            lines.push_str(&format!("{line}\n"));
        }
        match (decision, caught) {
            (Some(true), false) | (Some(false), true) => correct += 1,
            (Some(true), true) => false_pos += 1,
            (Some(false), false) => {
                false_neg += 1;
                *missed_but_thrown
                    .entry(format!("{:?}", r.hand).to_lowercase())
                    .or_default() += 1;
            }
            // The show never reacted: it did not throw with an empty hand.
            (None, false) => {
                correct += 1;
                undecided += 1;
            }
            (None, true) => {
                false_pos += 1;
                undecided += 1;
            }
        }
    }
    let n = records.len().max(1);
    if let Some(p) = records_path {
        std::fs::write(p, lines)
            .map_err(|e| anyhow::anyhow!("cannot write the records to {}: {e}", p.display()))?;
    }
    if let Some(p) = heatmap {
        let title = format!(
            "catching ({config}): {:.0}% inside the feasible region, {:.0}% overall, {} throws",
            100.0 * in_ok as f64 / in_n.max(1) as f64,
            100.0 * all_ok as f64 / n as f64,
            records.len()
        );
        skyshow::ik::map::write_rate_png(p, &title, &region, &points, default_hand)?;
    }
    let report = json!({
        "config": config.to_string(),
        "variant": run.rt.show.variant,
        "profile": profile.to_string(),
        "seed": seed,
        "throws": records.len(),
        "in_region": {
            "throws": in_n,
            "caught": in_ok,
            "rate": in_ok as f64 / in_n.max(1) as f64,
            "region_m2": region.area_m2(),
            "hand_outcomes": outcomes_in_region,
        },
        "in_region_anticipated": {
            "tracked": anticipated_n,
            "throws": anticipated_in_n,
            "caught": anticipated_in_ok,
            "rate": anticipated_in_ok as f64 / anticipated_in_n.max(1) as f64,
        },
        "in_twist_region": own_region.as_ref().zip(twist_max_rad).map(|(r, max)| {
            let r = r.turned(max);
            let inside: Vec<_> = points.iter().filter(|p| r.contains(p.0, p.1)).collect();
            json!({"twist_max_rad": max, "region_m2": r.area_m2(), "throws": inside.len(), "rate": inside.iter().filter(|p| p.2).count() as f64 / inside.len().max(1) as f64})
        }),
        "in_own_region": own_region.map(|r| {
            let inside: Vec<_> = points.iter().filter(|p| r.contains(p.0, p.1)).collect();
            json!({"region_m2": r.area_m2(), "throws": inside.len(), "rate": inside.iter().filter(|p| p.2).count() as f64 / inside.len().max(1) as f64})
        }),
        "overall_rate": all_ok as f64 / n as f64,
        "throw_back": throw_back_summary(&run.log.throw_backs, guest_m),
        "miss_detection": {
            "accuracy": correct as f64 / n as f64,
            "false_positives": false_pos,
            "false_negatives": false_neg,
            "false_negatives_by_hand": missed_but_thrown,
            "undecided": undecided,
        },
        "wall_s": started.elapsed().as_secs_f64(),
    });
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(0)
}

/// How the figure's throws ended for a guest `guest_m` away: caught, or
/// where they landed (short of the guest or past them).
fn throw_back_summary(
    backs: &[skyshow::sim::report::ThrowBack],
    guest_m: f64,
) -> serde_json::Value {
    let caught = backs.iter().filter(|b| b.guest_caught).count();
    let mut landed_x: Vec<f64> = backs
        .iter()
        .filter_map(|b| b.landing.map(|p| p.x_m))
        .collect();
    landed_x.sort_by(f64::total_cmp);
    let mut speeds: Vec<f64> = backs.iter().filter_map(|b| b.caught_speed_mps).collect();
    speeds.sort_by(f64::total_cmp);
    json!({
        "guest_m": guest_m,
        "throws": backs.len(),
        "guest_caught": caught,
        "rate": caught as f64 / backs.len().max(1) as f64,
        "landed_short": landed_x.iter().filter(|x| **x < guest_m).count(),
        "landed_past": landed_x.iter().filter(|x| **x >= guest_m).count(),
        "landed_x_m_median": (!landed_x.is_empty()).then(|| quantile(&landed_x, 0.5)),
        "caught_speed_mps": (!speeds.is_empty()).then(|| json!({
            "median": quantile(&speeds, 0.5),
            "max": quantile(&speeds, 1.0),
        })),
        "release": backs.first().map(|b| json!({"m": b.release_m, "mps": b.release_mps})),
    })
}

/// Sessions of partner juggling: each a fresh juggler (seed), throwing in
/// the colour pattern until the robot first fails to hold a ball.
fn juggle_experiment(
    show_path: &std::path::Path,
    sessions: usize,
    seed: u64,
    max_throws: usize,
    interval_s: f64,
) -> anyhow::Result<i32> {
    use skyshow::show::Show;
    use skyshow::sim::report::HandOutcome;

    let started = std::time::Instant::now();
    let mut streaks = Vec::new();
    let mut backs = Vec::new();
    for k in 0..sessions {
        let s = seed.wrapping_mul(1000).wrapping_add(k as u64);
        let show = Show::load(show_path).map_err(|d| anyhow::anyhow!("{d}"))?;
        let figure = show.figure.clone();
        let mut wc = WorldConfig::new(&figure, s, Profile::Juggler);
        wc.max_throws = Some(max_throws);
        wc.throw_interval_s = interval_s;
        wc.plane_z_m = show.calibration.plane_z_m;
        let colors: Vec<String> = Thrower::JUGGLING_COLORS
            .iter()
            .map(|c| c.to_string())
            .collect();
        let mut run = CatchRun::run(show, wc, colors, s, true)?;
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
    let report = json!({
        "sessions": sessions,
        "seed": seed,
        "interval_s": interval_s,
        "max_throws": max_throws,
        "streaks": streaks,
        "median_streak": sorted.get(sorted.len() / 2).copied().unwrap_or(0),
        "max_streak": sorted.last().copied().unwrap_or(0),
        "throw_back": throw_back_summary(&backs, 2.5),
        "wall_s": started.elapsed().as_secs_f64(),
    });
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(0)
}
