//! The data-driven IK's calibration session on the simulated figure: the
//! fit, its error maps, and the catching plane with the most coverage
//! (paper II-E-1). `skyshow calibrate` runs it, writes the file and prints
//! the [`CalibrationReport`].
//!
//! 1. The figure, a ball on its open palm, steps through the figure file's
//!    calibration grid ([`CalibrationRun`]); the camera and the ball
//!    pipeline record where the ball is at each posture. The linear model
//!    is fitted (ridge, [`Calibration::fit`]).
//! 2. For several heights (every 4 cm through the samples' extent), the
//!    linear model sends the hand over a coarse reference grid
//!    ([`CalibrateSetup::search_grid_m`]); the height whose feasible region
//!    is largest becomes the catching plane.
//! 3. On that plane both models (linear, local) send the hand over the fine
//!    grid ([`CalibrateSetup::grid_m`]): their error maps, feasible areas
//!    and mean errors, stored in the calibration as its [`Evaluation`]
//!    (the experiments read the feasible maps back from it).
//! 4. Twelve throws watched by the camera give gravity's vector in the
//!    camera's frame, for the prediction stage.
//!
//! Every run is in simulated time and seeded: the same setup gives the same
//! calibration, byte for byte.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::Vector3;
use serde::Serialize;

use crate::figure::{Figure, Pose};
use crate::ik::map::{self, Cell, ErrorMap, Grid, MapSummary};
use crate::ik::procedure::{CalibrationRun, GridRun};
use crate::ik::{Calibration, DEFAULT_LAMBDA, IkError, IkKind};
use crate::perception::{CameraModel, PerceptionConfig};
use crate::prediction::calibrate::estimate_gravity;
use crate::runtime::StopFlag;

use super::observe::{Session, observe_throws, segment_flights};
use super::rig::{RigError, Sensing, run_in_sim};
use crate::sim::WorldConfig;
use crate::sim::thrower::Profile;

/// The ball on the palm, and the colour the pipeline looks for.
const BALL: &str = "red";
/// Throws watched to estimate gravity.
const GRAVITY_THROWS: usize = 12;
/// Time a grid posture settles before it is measured, and how long.
const SETTLE_S: f64 = 0.2;
const MEASURE_S: f64 = 0.07;
/// The finest grid spacing accepted.
pub const GRID_MIN_M: f64 = 0.005;

/// The files and grids to calibrate with.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateSetup {
    pub figure: PathBuf,
    pub perception: PathBuf,
    /// The camera's intrinsics and pose (the simulator renders from it).
    pub camera: PathBuf,
    /// Spacing of the reference grid on the chosen plane.
    pub grid_m: f64,
    /// Spacing of the coarser grid used to compare plane heights.
    pub search_grid_m: f64,
    /// Ridge factor.
    pub lambda: f64,
    pub seed: u64,
    /// Record the calibration run (the grid of postures, not the map
    /// evaluations) as a take.
    pub record: Option<PathBuf>,
}

impl CalibrateSetup {
    /// `skyshow calibrate`'s defaults: a 2.5 cm grid, a 5 cm search grid,
    /// [`DEFAULT_LAMBDA`], seed 1.
    pub fn new(figure: &Path, perception: &Path, camera: &Path) -> CalibrateSetup {
        CalibrateSetup {
            figure: figure.to_path_buf(),
            perception: perception.to_path_buf(),
            camera: camera.to_path_buf(),
            grid_m: 0.025,
            search_grid_m: 0.05,
            lambda: DEFAULT_LAMBDA,
            seed: 1,
            record: None,
        }
    }
}

/// Errors that stop the calibration.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    #[error("grid spacings must be at least 5 mm")]
    GridTooFine,
    /// `--record` was asked for and the take could not be written.
    #[error("{0}")]
    Record(String),
    #[error(transparent)]
    Figure(#[from] crate::figure::FigureError),
    #[error(transparent)]
    Perception(#[from] crate::perception::PerceptionError),
    /// The camera file cannot be used.
    #[error("{0}")]
    Camera(String),
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Ik(#[from] IkError),
    #[error("the camera never saw the ball at the calibration pose")]
    HandUnseen,
    #[error("no throw was seen well enough to estimate gravity")]
    NoGravity,
    #[error("the evaluation cannot be stored: {0}")]
    Evaluation(serde_json::Error),
    #[error("cannot draw {path}: {source}")]
    Draw {
        path: PathBuf,
        source: opencv::Error,
    },
}

/// One plane height the search tried.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlaneCoverage {
    pub plane_z_m: f64,
    pub feasible_area_m2: f64,
}

/// A map's feasible cells as a grid and one string of `0`/`1` per row
/// (y index), for the experiments' "inside the feasible region"
/// ([`map::Region::from_json`] reads it back).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeasibleMap {
    pub x0_m: f64,
    pub y0_m: f64,
    pub nx: usize,
    pub ny: usize,
    pub cell_m: f64,
    pub rows: Vec<String>,
}

impl FeasibleMap {
    pub fn of(m: &ErrorMap) -> FeasibleMap {
        let g = m.grid;
        let rows: Vec<String> = (0..g.ny)
            .map(|j| {
                (0..g.nx)
                    .map(|i| if m.cell(i, j).feasible() { '1' } else { '0' })
                    .collect()
            })
            .collect();
        FeasibleMap {
            x0_m: g.x0_m,
            y0_m: g.y0_m,
            nx: g.nx,
            ny: g.ny,
            cell_m: g.cell_m,
            rows,
        }
    }
}

/// The local model's figures inside the linear model's feasible region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WithinLinear {
    pub mean_error_m: f64,
    pub feasible_area_m2: f64,
}

/// The evaluation stored in the calibration file (`evaluation:`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub grid_m: f64,
    pub grid_points: usize,
    pub default_hand_m: [f64; 3],
    pub plane_search: Vec<PlaneCoverage>,
    pub linear: MapSummary,
    pub local: MapSummary,
    pub local_in_linear_feasible: WithinLinear,
    pub area_ratio_local_to_linear: f64,
    pub linear_feasible_map: FeasibleMap,
    pub local_feasible_map: FeasibleMap,
}

/// What the calibration found (`skyshow calibrate` prints it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationReport {
    pub samples: usize,
    pub postures: usize,
    pub postures_unseen: usize,
    pub lambda: f64,
    /// The linear model's mean error over its feasible region.
    pub mean_error_m: f64,
    /// The linear model's feasible area.
    pub feasible_area_m2: f64,
    pub plane_z_m: f64,
    pub local: LocalSummary,
    pub linear_inaccurate: Inaccurate,
    pub gravity: GravityReport,
}

/// The local model on the chosen plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LocalSummary {
    pub mean_error_m: f64,
    pub feasible_area_m2: f64,
    pub mean_error_in_linear_feasible_m: f64,
}

/// Where the linear model reaches within the joint limits but 5 cm or
/// more off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Inaccurate {
    pub area_m2: f64,
    pub mean_error_m: f64,
}

/// Gravity in the camera's frame, fitted to the throws it saw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GravityReport {
    pub gravity_mps2: [f64; 3],
    pub magnitude_mps2: f64,
    /// Its angle from straight down.
    pub tilt_deg: f64,
    pub throws: usize,
    pub rms_m: f64,
}

/// The fitted calibration, its maps and the report.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// Ready to save (its evaluation and gravity included).
    pub calibration: Calibration,
    pub linear: ErrorMap,
    pub local: ErrorMap,
    /// Where the ball lay on the palm at the calibration pose.
    pub default_hand_m: Vector3<f64>,
    pub report: CalibrationReport,
}

impl Calibrated {
    /// Draws both error maps side by side (PNG at `path`).
    pub fn write_maps(&self, path: &Path) -> Result<(), CalibrateError> {
        map::write_png(
            path,
            &[("linear (paper)", &self.linear), ("local", &self.local)],
            Some(self.default_hand_m),
        )
        .map_err(|source| CalibrateError::Draw {
            path: path.to_path_buf(),
            source,
        })
    }
}

fn world(figure: &Figure, seed: u64) -> WorldConfig {
    let mut c = WorldConfig::new(figure, seed, Profile::Novice);
    c.max_throws = Some(0);
    c.ball_on_palm = Some(BALL.to_string());
    c
}

/// The camera seeing the ball on the palm.
fn sensing(setup: &CalibrateSetup, camera: &CameraModel) -> Result<Sensing, CalibrateError> {
    Ok(Sensing::camera(
        &setup.perception,
        camera.clone(),
        vec![BALL.to_string()],
    )?)
}

/// Sends the hand to every point of `grid` through `kind` and maps the
/// errors the camera saw.
fn evaluate(
    figure: &Arc<Figure>,
    setup: &CalibrateSetup,
    camera: &CameraModel,
    cal: &Calibration,
    kind: IkKind,
    grid: Grid,
    base: &Pose,
) -> Result<ErrorMap, CalibrateError> {
    let model = cal.model(kind);
    let points = grid.points();
    let targets: Vec<Vector3<f64>> = points.iter().map(|p| p.2).collect();
    let poses: Vec<Pose> = targets.iter().map(|t| model.pose_for(t, base)).collect();
    let mut run = GridRun::new(figure, targets.clone(), poses, SETTLE_S, MEASURE_S, BALL);
    let ticks =
        (points.len() as f64 * (SETTLE_S + MEASURE_S + 0.1) * figure.control_rate_hz) as u64 + 200;
    run_in_sim(
        figure,
        world(figure, setup.seed),
        sensing(setup, camera)?,
        &mut run,
        ticks,
        None,
        StopFlag::new(),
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

/// Runs the calibration session.
pub fn run(setup: &CalibrateSetup) -> Result<Calibrated, CalibrateError> {
    if !(setup.grid_m >= GRID_MIN_M && setup.search_grid_m >= GRID_MIN_M) {
        return Err(CalibrateError::GridTooFine);
    }
    let figure = Arc::new(Figure::load(&setup.figure)?);
    let camera = CameraModel::load(&setup.camera).map_err(CalibrateError::Camera)?;
    let base = figure.calibration.pose.clone();

    // 1. The calibration run.
    let mut cal_run = CalibrationRun::new(&figure, BALL);
    let plan = &figure.calibration;
    let postures: usize = plan.axes.iter().map(|x| x.steps).product();
    let ticks = ((postures as f64 * (plan.settle_s + plan.measure_s + 0.1) + 3.0)
        * figure.control_rate_hz) as u64;
    let mut recorder = match &setup.record {
        None => None,
        Some(path) => {
            let sources = [
                setup.figure.clone(),
                setup.perception.clone(),
                setup.camera.clone(),
            ];
            let metadata = [
                ("seed".to_string(), setup.seed.to_string()),
                ("experiment".to_string(), "calibrate".to_string()),
            ];
            let config = crate::record::RecordConfig::new(
                Some(path.clone()),
                None,
                &figure,
                camera.camera_to_world,
                &sources,
                metadata.into(),
            );
            Some(
                crate::record::Recorder::start(config)
                    .map_err(|e| CalibrateError::Record(e.to_string()))?,
            )
        }
    };
    let extra = recorder
        .as_ref()
        .map(|r| Box::new(r.output()) as Box<dyn crate::output::FigureOutput>);
    let mut tap;
    let controller: &mut dyn crate::runtime::Controller = match recorder.as_mut() {
        Some(recorder) => {
            tap = crate::record::tap::Tap {
                inner: &mut cal_run,
                recorder,
                state: "calibrating",
                plane_z_m: figure.catch_plane_z_m,
            };
            &mut tap
        }
        None => &mut cal_run,
    };
    run_in_sim(
        &figure,
        world(&figure, setup.seed),
        sensing(setup, &camera)?,
        controller,
        ticks,
        extra,
        StopFlag::new(),
    )?;
    if let Some(why) = recorder.and_then(|r| r.finish(std::time::Duration::from_secs(30)).stopped) {
        return Err(CalibrateError::Record(why));
    }
    let samples = cal_run.samples();
    let (visited, missed) = cal_run.counts();
    let default_hand = cal_run.default_hand_m().ok_or(CalibrateError::HandUnseen)?;
    let mut cal = Calibration::fit(
        &figure,
        cal_run.joints().to_vec(),
        samples,
        default_hand.z,
        setup.lambda,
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
            setup,
            &camera,
            &cal,
            IkKind::Linear,
            Grid::covering(xr, yr, setup.search_grid_m, z),
            &base,
        )?;
        let area = m.summary().feasible_area_m2;
        coverage.push(PlaneCoverage {
            plane_z_m: z,
            feasible_area_m2: area,
        });
        if area > best.0 {
            best = (area, z);
        }
    }
    cal.plane_z_m = best.1;

    // 3. Both models on the chosen plane.
    let grid = Grid::covering(xr, yr, setup.grid_m, cal.plane_z_m);
    let linear = evaluate(&figure, setup, &camera, &cal, IkKind::Linear, grid, &base)?;
    let local = evaluate(&figure, setup, &camera, &cal, IkKind::Local, grid, &base)?;
    let ls = linear.summary();
    let os = local.summary();
    // The local model's error inside the linear model's feasible region.
    let local_in_linear = local.summary_within(|i, j| linear.cell(i, j).feasible());
    let evaluation = Evaluation {
        grid_m: setup.grid_m,
        grid_points: grid.nx * grid.ny,
        default_hand_m: [default_hand.x, default_hand.y, default_hand.z],
        plane_search: coverage,
        linear: ls,
        local: os,
        local_in_linear_feasible: WithinLinear {
            mean_error_m: local_in_linear.mean_error_feasible_m,
            feasible_area_m2: local_in_linear.feasible_area_m2,
        },
        area_ratio_local_to_linear: os.feasible_area_m2 / ls.feasible_area_m2,
        linear_feasible_map: FeasibleMap::of(&linear),
        local_feasible_map: FeasibleMap::of(&local),
    };

    // 4. Gravity in the camera's frame, for the prediction stage: fitted to
    //    throws the camera saw (docs/PREDICTION.md).
    let perception = PerceptionConfig::load(&setup.perception)?;
    let drag = perception.ball.drag_k_per_m();
    let (measurements, _) = observe_throws(
        &figure,
        perception,
        camera,
        &Session::new(Profile::Novice, GRAVITY_THROWS, 2.0, setup.seed),
    )?;
    let flights = segment_flights(&measurements, cal.plane_z_m);
    let gravity = estimate_gravity(&flights, drag).ok_or(CalibrateError::NoGravity)?;
    let g = gravity.gravity_mps2;
    cal.gravity_mps2 = Some([g.x, g.y, g.z]);
    cal.evaluation = Some(serde_json::to_value(&evaluation).map_err(CalibrateError::Evaluation)?);
    let report = CalibrationReport {
        samples: cal.samples.len(),
        postures: visited,
        postures_unseen: missed,
        lambda: cal.lambda,
        mean_error_m: ls.mean_error_feasible_m,
        feasible_area_m2: ls.feasible_area_m2,
        plane_z_m: cal.plane_z_m,
        local: LocalSummary {
            mean_error_m: os.mean_error_feasible_m,
            feasible_area_m2: os.feasible_area_m2,
            mean_error_in_linear_feasible_m: local_in_linear.mean_error_feasible_m,
        },
        linear_inaccurate: Inaccurate {
            area_m2: ls.inaccurate_area_m2,
            mean_error_m: ls.mean_error_inaccurate_m,
        },
        gravity: GravityReport {
            gravity_mps2: [g.x, g.y, g.z],
            magnitude_mps2: g.norm(),
            tilt_deg: g.angle(&-Vector3::z()).to_degrees(),
            throws: gravity.throws,
            rms_m: gravity.rms_m,
        },
    };
    Ok(Calibrated {
        calibration: cal,
        linear,
        local,
        default_hand_m: default_hand,
        report,
    })
}
