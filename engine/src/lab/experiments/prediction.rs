//! The prediction experiment: catch-point and timing errors of both
//! estimators at 300, 200, 100 and 66 ms before the crossing.
//!
//! [`run`] has [`PredictionSetup::throws`] simulated throws seen through
//! the camera and the ball pipeline with the figure at rest (so every ball
//! flies freely through the plane, [`observe_throws`]), then runs every
//! estimator over the same measurements: the paper's Kalman filter stamped
//! on arrival (as the paper's system did) and on capture, and skyshow's
//! ballistic EKF. Each is scored against every throw's true crossing by its
//! last prediction available at each horizon. The measurements come back
//! too, for `--write-csv` ([`write_csv`], the input of `skyshow predict`).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use crate::figure::Figure;
use crate::perception::{CameraModel, PerceptionConfig};
use crate::prediction::learn::{FrameLearner, Learned};
use crate::prediction::{
    BallisticConfig, EstimatorKind, Stamp, ThrowEvent, ThrowTracker, TrackerConfig,
};

use super::super::observe::{Measurement, Session, observe_throws};
use super::super::report::{ThrowRecord, quantile};
use super::{ExperimentError, Spread};
use crate::sim::conditions::{Conditions, ConditionsName, RaySensor};
use crate::sim::driver::CameraTiming;
use crate::sim::thrower::Profile;

/// The files and throws to measure with.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionSetup {
    pub figure: PathBuf,
    pub perception: PathBuf,
    pub camera: PathBuf,
    pub throws: usize,
    pub seed: u64,
    pub profile: Profile,
    pub conditions: ConditionsName,
    pub sensor: SensorKind,
}

/// What measures the balls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// The simulated camera and the ball pipeline.
    Camera,
    /// The true centre with noise along the camera's rays and outliers
    /// ([`RaySensor::hard`]).
    Rays,
}

impl std::str::FromStr for SensorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "camera" => Ok(SensorKind::Camera),
            "rays" => Ok(SensorKind::Rays),
            _ => Err(format!("unknown sensor `{s}` (expected camera or rays)")),
        }
    }
}

/// How far before the true crossing each prediction is taken, ms.
pub const HORIZONS_MS: [f64; 4] = [300.0, 200.0, 100.0, 66.0];

/// How the estimators did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictionReport {
    pub throws: usize,
    pub profile: String,
    pub seed: u64,
    pub plane_z_m: f64,
    pub frames: usize,
    pub frames_with_detection: usize,
    pub camera_latency_ms: f64,
    pub conditions: ConditionsName,
    pub sensor: SensorKind,
    /// Gravity in the measuring frame (the truth the estimators are not told).
    pub gravity_mps2: [f64; 3],
    /// What skyshow's estimator learnt over the session.
    pub learned: LearnedReport,
    pub estimators: Estimators,
}

/// What skyshow's estimator learnt by the session's end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnedReport {
    pub throws: usize,
    pub gravity_mps2: [f64; 3],
    /// The angle between the learnt gravity and the true one.
    pub gravity_error_deg: f64,
    pub sigma_along_m: Option<f64>,
    pub sigma_across_m: Option<f64>,
    /// Each axis's standard deviation of a ball's own acceleration.
    pub spread_mps2: [f64; 3],
}

/// Each estimator's errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimators {
    /// The paper's filter, stamped on arrival.
    pub paper: EstimatorScore,
    /// The paper's filter, stamped on capture (latency compensated).
    pub paper_capture_stamped: EstimatorScore,
    /// The ballistic EKF, stamped on capture, learning the session.
    pub skyshow: EstimatorScore,
    /// A plain gravity filter: gravity along -z (the calibration's prior),
    /// drag, gating, nothing learnt and no residual acceleration.
    pub plain: EstimatorScore,
    /// The plain filter told the measuring frame's true gravity.
    pub plain_told_gravity: EstimatorScore,
}

/// One estimator's errors at each of [`HORIZONS_MS`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimatorScore {
    #[serde(rename = "300_ms")]
    pub at_300_ms: HorizonScore,
    #[serde(rename = "200_ms")]
    pub at_200_ms: HorizonScore,
    #[serde(rename = "100_ms")]
    pub at_100_ms: HorizonScore,
    #[serde(rename = "66_ms")]
    pub at_66_ms: HorizonScore,
    /// The median time of one update with a measurement (wall clock).
    pub update_us_median: f64,
}

/// Errors of the predictions taken at one horizon.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HorizonScore {
    /// Throws with a prediction by then.
    pub throws: usize,
    /// Throws without one.
    pub no_prediction: usize,
    pub point_error_cm: Spread,
    pub timing_error_ms: Spread,
}

/// The report and the measurements it came from.
#[derive(Debug, Clone)]
pub struct PredictionOutcome {
    pub report: PredictionReport,
    /// Every frame's measurement, in capture order.
    pub measurements: Vec<Measurement>,
}

/// Writes `samples` as the CSV `skyshow predict` reads
/// (`t_s,x_m,y_m,z_m`, empty coordinates for a frame without the ball).
pub fn write_csv(path: &Path, samples: &[Measurement]) -> Result<(), ExperimentError> {
    let io = ExperimentError::io(path);
    let write = || -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(f, "t_s,x_m,y_m,z_m")?;
        for s in samples {
            match s.z_m {
                Some(z) => writeln!(f, "{:.6},{:.6},{:.6},{:.6}", s.capture_s, z.x, z.y, z.z)?,
                None => writeln!(f, "{:.6},,,", s.capture_s)?,
            }
        }
        f.flush()
    };
    write().map_err(io)
}

/// Runs one estimator over the measurements and scores it.
fn score(
    kind: EstimatorKind,
    stamp: Stamp,
    ballistic: BallisticConfig,
    plane_z_m: f64,
    samples: &[Measurement],
    records: &[ThrowRecord],
) -> (EstimatorScore, Option<Learned>) {
    let mut tracker = ThrowTracker::new(TrackerConfig::new(plane_z_m), kind.build(ballistic));
    // (arrival time, throw number, prediction) after every frame.
    let mut outs = Vec::with_capacity(samples.len());
    let mut starts: Vec<(u32, f64)> = Vec::new();
    let mut update_us = Vec::new();
    for s in samples {
        let t = match stamp {
            Stamp::Capture => s.capture_s,
            Stamp::Arrival => s.arrival_s,
        };
        let clock = std::time::Instant::now();
        let o = tracker.step(t, s.z_m);
        if s.z_m.is_some() {
            update_us.push(clock.elapsed().as_secs_f64() * 1e6);
        }
        if let Some(ThrowEvent::Started { throw }) = o.event {
            starts.push((throw, s.capture_s));
        }
        outs.push((
            s.arrival_s,
            o.throw.filter(|_| o.active || o.prediction.is_some()),
            o.prediction,
        ));
    }
    let at = |h: f64| {
        let (mut point_cm, mut timing_ms, mut missing) = (Vec::new(), Vec::new(), 0usize);
        for r in records {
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
                        ((p.x_m - truth.x_m).powi(2) + (p.y_m - truth.y_m).powi(2)).sqrt() * 100.0,
                    );
                    timing_ms.push((p.t_catch_s - truth.t_s).abs() * 1000.0);
                }
                None => missing += 1,
            }
        }
        point_cm.sort_by(f64::total_cmp);
        timing_ms.sort_by(f64::total_cmp);
        HorizonScore {
            throws: point_cm.len(),
            no_prediction: missing,
            point_error_cm: Spread::of(&point_cm),
            timing_error_ms: Spread::of(&timing_ms),
        }
    };
    let [h300, h200, h100, h66] = HORIZONS_MS;
    let (at_300_ms, at_200_ms, at_100_ms, at_66_ms) = (at(h300), at(h200), at(h100), at(h66));
    update_us.sort_by(f64::total_cmp);
    let score = EstimatorScore {
        at_300_ms,
        at_200_ms,
        at_100_ms,
        at_66_ms,
        update_us_median: quantile(&update_us, 0.5),
    };
    (score, tracker.estimator().learned())
}

/// Runs the prediction experiment.
pub fn run(setup: &PredictionSetup) -> Result<PredictionOutcome, ExperimentError> {
    let figure = Arc::new(Figure::load(&setup.figure)?);
    let config = PerceptionConfig::load(&setup.perception)?;
    let plane_z = figure.catch_plane_z_m;
    let model = CameraModel::load(&setup.camera).map_err(ExperimentError::Camera)?;
    let timing = CameraTiming::default();
    let camera_m = model.camera_to_world.translation.vector;
    let conditions = Conditions::named(setup.conditions);
    let session = Session {
        conditions: conditions.clone(),
        sensor: match setup.sensor {
            SensorKind::Camera => None,
            SensorKind::Rays => Some(RaySensor::hard(camera_m)),
        },
        ..Session::new(setup.profile, setup.throws, 2.0, setup.seed)
    };
    let (samples, records) = observe_throws(&figure, config.clone(), model.clone(), &session)?;
    let ballistic = BallisticConfig {
        camera_m: Some(camera_m),
        drag_k_per_m: config.ball.drag_k_per_m(),
        ..BallisticConfig::default()
    };
    let gravity = conditions.gravity_mps2(setup.seed);
    let told = BallisticConfig {
        gravity_mps2: gravity,
        ..ballistic
    };
    let score = |kind, stamp, ballistic| score(kind, stamp, ballistic, plane_z, &samples, &records);
    let (skyshow, learned) = score(EstimatorKind::Skyshow, Stamp::Capture, ballistic);
    let estimators = Estimators {
        paper: score(EstimatorKind::Paper, Stamp::Arrival, ballistic).0,
        paper_capture_stamped: score(EstimatorKind::Paper, Stamp::Capture, ballistic).0,
        skyshow,
        plain: score(EstimatorKind::Skyshow, Stamp::Capture, ballistic.plain()).0,
        plain_told_gravity: score(EstimatorKind::Skyshow, Stamp::Capture, told.plain()).0,
    };
    let learned =
        learned.unwrap_or_else(|| FrameLearner::new(ballistic.gravity_mps2, 0.0).learned());
    let learned = LearnedReport {
        throws: learned.throws,
        gravity_mps2: learned.gravity_mps2.into(),
        gravity_error_deg: learned.gravity_mps2.angle(&gravity).to_degrees(),
        sigma_along_m: learned.sigma_along_m,
        sigma_across_m: learned.sigma_across_m,
        spread_mps2: learned.spread_var.map(f64::sqrt).into(),
    };
    let report = PredictionReport {
        throws: records.len(),
        profile: setup.profile.to_string(),
        seed: setup.seed,
        plane_z_m: plane_z,
        frames: samples.len(),
        frames_with_detection: samples.iter().filter(|s| s.z_m.is_some()).count(),
        camera_latency_ms: timing.latency_ns as f64 * 1e-6,
        conditions: setup.conditions,
        sensor: setup.sensor,
        gravity_mps2: gravity.into(),
        learned,
        estimators,
    };
    Ok(PredictionOutcome {
        report,
        measurements: samples,
    })
}
