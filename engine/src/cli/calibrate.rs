//! `skyshow calibrate`: the data-driven IK's calibration run, its error
//! maps, and the catching plane with the most coverage (paper II-E-1).
//!
//! 1. The figure, a ball on its open palm, steps through the figure file's
//!    calibration grid; the camera and the ball pipeline record where the
//!    ball is at each posture. The linear model is fitted (ridge).
//! 2. For several heights, the linear model sends the hand over a coarse
//!    reference grid; the height whose feasible region is largest becomes
//!    the catching plane.
//! 3. On that plane both models (linear, local) send the hand over the fine
//!    grid: their error maps, feasible areas and mean errors.
//! 4. Twelve throws watched by the camera give gravity's vector in the
//!    camera's frame, for the prediction stage.
//! 5. The calibration file and (with `--map`) the PNG are written; a JSON
//!    summary is printed.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Args;

use super::args;
use nalgebra::Vector3;
use serde_json::json;

use skyshow::figure::{Figure, Pose};
use skyshow::ik::map::{self, Cell, ErrorMap, Grid};
use skyshow::ik::procedure::{CalibrationRun, GridRun};
use skyshow::ik::{Calibration, DEFAULT_LAMBDA, IkKind};
use skyshow::perception::{CameraModel, PerceptionConfig};
use skyshow::prediction::calibrate::estimate_gravity;
use skyshow::sim::WorldConfig;
use skyshow::sim::observe::{observe_throws, segment_flights};
use skyshow::sim::rig::{Sensing, run_in_sim};
use skyshow::sim::thrower::Profile;

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Where to write the calibration file.
    #[arg(long, default_value = "shows/calibration.yaml")]
    pub out: PathBuf,
    /// Also draw the error maps (PNG).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Spacing of the reference grid on the chosen plane.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.005, 0.5, "m"), default_value_t = 0.025)]
    pub grid_m: f64,
    /// Spacing of the coarser grid used to compare plane heights.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.005, 0.5, "m"), default_value_t = 0.05)]
    pub search_grid_m: f64,
    /// Ridge factor.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.0, 1e3, ""), default_value_t = DEFAULT_LAMBDA)]
    pub lambda: f64,
    #[arg(long, allow_negative_numbers = true, value_parser = args::seed, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value = "shows/figures/sky.yaml")]
    pub figure: PathBuf,
    #[arg(long, default_value = "shows/perception.yaml")]
    pub perception: PathBuf,
    /// The camera's intrinsics and pose (the simulator renders from it).
    #[arg(long, default_value = "shows/camera.yaml")]
    pub camera: PathBuf,
}

const BALL: &str = "red";

fn camera(a: &CalibrateArgs) -> anyhow::Result<CameraModel> {
    CameraModel::load(&a.camera).map_err(|e| anyhow::anyhow!("{e}"))
}
/// Throws watched to estimate gravity.
const GRAVITY_THROWS: usize = 12;
const SETTLE_S: f64 = 0.2;
const MEASURE_S: f64 = 0.07;

fn world(figure: &Figure, seed: u64) -> WorldConfig {
    let mut c = WorldConfig::new(figure, seed, Profile::Novice);
    c.max_throws = Some(0);
    c.ball_on_palm = Some(BALL.to_string());
    c
}

/// Sends the hand to every point of `grid` through `kind` and maps the
/// errors the camera saw.
fn evaluate(
    figure: &Arc<Figure>,
    a: &CalibrateArgs,
    cal: &Calibration,
    kind: IkKind,
    grid: Grid,
    base: &Pose,
) -> anyhow::Result<ErrorMap> {
    let model = cal.model(kind);
    let points = grid.points();
    let targets: Vec<Vector3<f64>> = points.iter().map(|p| p.2).collect();
    let poses: Vec<Pose> = targets.iter().map(|t| model.pose_for(t, base)).collect();
    let mut run = GridRun::new(figure, targets.clone(), poses, SETTLE_S, MEASURE_S, BALL);
    let ticks =
        (points.len() as f64 * (SETTLE_S + MEASURE_S + 0.1) * figure.control_rate_hz) as u64 + 200;
    let sensing = Sensing::camera(&a.perception, camera(a)?, vec![BALL.to_string()])?;
    run_in_sim(
        figure,
        world(figure, a.seed),
        sensing,
        &mut run,
        ticks,
        None,
        skyshow::runtime::StopFlag::new(),
    )?;
    let mut m = ErrorMap::new(grid);
    for ((i, j, target), seen) in points.iter().zip(run.observed()) {
        m.set(
            *i,
            *j,
            Cell {
                within_limits: model.within_limits(figure, target),
                error_m: seen.map(|s| (s - target).norm()),
            },
        );
    }
    Ok(m)
}

/// A map's feasible cells as a grid and one string of `0`/`1` per row
/// (y index), for the experiments' "inside the feasible region".
fn feasible_map(m: &ErrorMap) -> serde_json::Value {
    let g = m.grid;
    let rows: Vec<String> = (0..g.ny)
        .map(|j| {
            (0..g.nx)
                .map(|i| if m.cell(i, j).feasible() { '1' } else { '0' })
                .collect()
        })
        .collect();
    json!({"x0_m": g.x0_m, "y0_m": g.y0_m, "nx": g.nx, "ny": g.ny, "cell_m": g.cell_m, "rows": rows})
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<i32> {
    anyhow::ensure!(
        a.grid_m >= 0.005 && a.search_grid_m >= 0.005,
        "grid spacings must be at least 5 mm"
    );
    let figure = Arc::new(Figure::load(&a.figure)?);
    let base = figure.calibration.pose.clone();

    // 1. The calibration run.
    let mut cal_run = CalibrationRun::new(&figure, BALL);
    let plan = &figure.calibration;
    let postures: usize = plan.axes.iter().map(|x| x.steps).product();
    let ticks = ((postures as f64 * (plan.settle_s + plan.measure_s + 0.1) + 3.0)
        * figure.control_rate_hz) as u64;
    let sensing = Sensing::camera(&a.perception, camera(&a)?, vec![BALL.to_string()])?;
    run_in_sim(
        &figure,
        world(&figure, a.seed),
        sensing,
        &mut cal_run,
        ticks,
        None,
        skyshow::runtime::StopFlag::new(),
    )?;
    let samples = cal_run.samples();
    let (visited, missed) = cal_run.counts();
    let default_hand = cal_run
        .default_hand_m()
        .context("the camera never saw the ball at the calibration pose")?;
    let mut cal = Calibration::fit(
        &figure,
        cal_run.joints().to_vec(),
        samples,
        default_hand.z,
        a.lambda,
    )?;

    // The area to map: the samples' extent and 15 cm around it.
    let (mut lo, mut hi) = (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN));
    for s in &cal.samples {
        let p = Vector3::from(s.pos_m);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let xr = (lo.x - 0.15, hi.x + 0.15);
    let yr = (lo.y - 0.15, hi.y + 0.15);

    // 2. The plane with the most coverage (linear model, coarse grid).
    let mut heights = Vec::new();
    let mut z = lo.z + 0.02;
    while z <= hi.z - 0.02 + 1e-9 {
        heights.push(z);
        z += 0.04;
    }
    let mut best = (f64::MIN, default_hand.z);
    let mut coverage = Vec::new();
    for &z in &heights {
        let m = evaluate(
            &figure,
            &a,
            &cal,
            IkKind::Linear,
            Grid::covering(xr, yr, a.search_grid_m, z),
            &base,
        )?;
        let area = m.summary().feasible_area_m2;
        coverage.push(json!({"plane_z_m": z, "feasible_area_m2": area}));
        if area > best.0 {
            best = (area, z);
        }
    }
    cal.plane_z_m = best.1;

    // 3. Both models on the chosen plane.
    let grid = Grid::covering(xr, yr, a.grid_m, cal.plane_z_m);
    let linear = evaluate(&figure, &a, &cal, IkKind::Linear, grid, &base)?;
    let local = evaluate(&figure, &a, &cal, IkKind::Local, grid, &base)?;
    let ls = linear.summary();
    let os = local.summary();
    // The local model's error inside the linear model's feasible region.
    let local_in_linear = local.summary_within(|i, j| linear.cell(i, j).feasible());
    let evaluation = json!({
        "grid_m": a.grid_m,
        "grid_points": grid.nx * grid.ny,
        "default_hand_m": [default_hand.x, default_hand.y, default_hand.z],
        "plane_search": coverage,
        "linear": ls,
        "local": os,
        "local_in_linear_feasible": {
            "mean_error_m": local_in_linear.mean_error_feasible_m,
            "feasible_area_m2": local_in_linear.feasible_area_m2,
        },
        "area_ratio_local_to_linear": os.feasible_area_m2 / ls.feasible_area_m2,
        "linear_feasible_map": feasible_map(&linear),
        "local_feasible_map": feasible_map(&local),
    });
    // 4. Gravity in the camera's frame, for the prediction stage: fitted to
    //    throws the camera saw (docs/PREDICTION.md).
    let (measurements, _) = observe_throws(
        &figure,
        PerceptionConfig::load(&a.perception)?,
        camera(&a)?,
        Profile::Novice,
        GRAVITY_THROWS,
        2.0,
        a.seed,
    )?;
    let flights = segment_flights(&measurements, cal.plane_z_m);
    let drag = PerceptionConfig::load(&a.perception)?.ball.drag_k_per_m();
    let gravity = estimate_gravity(&flights, drag)
        .context("no throw was seen well enough to estimate gravity")?;
    cal.gravity_mps2 = Some([
        gravity.gravity_mps2.x,
        gravity.gravity_mps2.y,
        gravity.gravity_mps2.z,
    ]);
    cal.evaluation = Some(evaluation.clone());
    cal.save(&a.out)?;
    if let Some(path) = &a.map {
        map::write_png(
            path,
            &[("linear (paper)", &linear), ("local", &local)],
            Some(default_hand),
        )
        .with_context(|| format!("writing {}", path.display()))?;
    }
    let summary = json!({
        "samples": cal.samples.len(),
        "postures": visited,
        "postures_unseen": missed,
        "lambda": cal.lambda,
        "mean_error_m": ls.mean_error_feasible_m,
        "feasible_area_m2": ls.feasible_area_m2,
        "plane_z_m": cal.plane_z_m,
        "local": {
            "mean_error_m": os.mean_error_feasible_m,
            "feasible_area_m2": os.feasible_area_m2,
            "mean_error_in_linear_feasible_m": local_in_linear.mean_error_feasible_m,
        },
        "linear_inaccurate": {"area_m2": ls.inaccurate_area_m2, "mean_error_m": ls.mean_error_inaccurate_m},
        "gravity": {
            "gravity_mps2": [gravity.gravity_mps2.x, gravity.gravity_mps2.y, gravity.gravity_mps2.z],
            "magnitude_mps2": gravity.gravity_mps2.norm(),
            "tilt_deg": gravity.gravity_mps2.angle(&-Vector3::z()).to_degrees(),
            "throws": gravity.throws,
            "rms_m": gravity.rms_m,
        },
        "out": a.out.display().to_string(),
    });
    outln!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(0)
}
