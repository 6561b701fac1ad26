//! The experiments behind docs/BENCHMARKS.md, as library code with typed
//! reports (`skyshow experiment ...` only parses its flags and prints).
//!
//! One module per experiment, each with a setup struct (`...Setup`: the
//! files and figures to run with), a `run(&setup)` and a
//! `#[derive(Serialize)]` report whose JSON is what the command prints
//! (keys with their units, in the order written):
//!
//! | module | measures |
//! |---|---|
//! | [`catch`] | the paper's catching experiment (III, Fig. 7): catch rates inside the feasible region and overall, the show's miss detection, the throws back |
//! | [`juggle`] | partner juggling: consecutive catches per session |
//! | [`prediction`] | both estimators' catch-point and timing errors at 300 to 66 ms before the crossing |
//! | [`perception`] | the ball pipeline's 3D error, detection rate and false detections |
//! | [`arm_speed`] | the left arm's top palm speeds (catching moves, the throwing arc) |
//! | [`reload`] | the time from saving a show file to the new version being ready |
//!
//! The soak is [`super::soak`]. [`catch_run`] is the controller the catch
//! and juggling experiments share: the show's runtime plus the simulator's
//! truth about every throw. All run in simulated time, seeded: the same
//! setup gives the same report, except the fields measured on the wall
//! clock (`wall_s`, `frame_us`, `update_us_median`, the reload timings).

pub mod arm_speed;
pub mod catch;
pub mod catch_run;
pub mod juggle;
pub mod perception;
pub mod prediction;
pub mod reload;
pub mod throw_back;

use std::path::PathBuf;

use serde::Serialize;

/// Errors that stop an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{0}")]
    Show(crate::diag::Diagnostics),
    #[error(transparent)]
    Figure(#[from] crate::figure::FigureError),
    #[error(transparent)]
    Perception(#[from] crate::perception::PerceptionError),
    /// The camera file cannot be used.
    #[error("{0}")]
    Camera(String),
    #[error(transparent)]
    Rig(#[from] super::rig::RigError),
    #[error("the calibration has no feasible map: run `skyshow calibrate`")]
    NoFeasibleMap,
    #[error(transparent)]
    Watch(#[from] crate::show::reload::ReloadError),
    #[error("the reload was refused: {0}")]
    ReloadRefused(String),
    /// `--record` was asked for and the take could not be written.
    #[error("{0}")]
    Record(String),
    #[error("no reload within {0} s")]
    ReloadTimeout(u64),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot draw {path}: {source}")]
    Draw {
        path: PathBuf,
        source: opencv::Error,
    },
}

impl ExperimentError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ExperimentError {
        let path = path.to_path_buf();
        move |source| ExperimentError::Io { path, source }
    }
}

/// A median and a 90th percentile, in the unit the key names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub median: f64,
    pub p90: f64,
}

impl Spread {
    /// The median and 90th percentile of `sorted` (NaN, printed `null`, if
    /// it is empty).
    pub fn of(sorted: &[f64]) -> Spread {
        Spread {
            median: super::report::quantile(sorted, 0.5),
            p90: super::report::quantile(sorted, 0.9),
        }
    }
}
