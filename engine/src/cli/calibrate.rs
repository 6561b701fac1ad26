//! `skyshow calibrate`: the data-driven IK's calibration run, its error
//! maps, and the catching plane with the most coverage (paper II-E-1).
//!
//! The session itself is library code (`skyshow::lab::calibrate`: the
//! postures, the fit, the plane search, the error maps, gravity); this file
//! turns the flags into its setup, writes the calibration file and (with
//! `--map`) the PNG, and prints the JSON summary.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::args;

use skyshow::ik::DEFAULT_LAMBDA;
use skyshow::lab::calibrate::{self, CalibrateSetup, CalibrationReport};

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
    /// Record the calibration run as a take (MCAP; docs/RECORDING.md).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
}

/// The summary printed: the session's report and where the file went.
#[derive(Serialize)]
struct Summary<'a> {
    #[serde(flatten)]
    report: &'a CalibrationReport,
    out: String,
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<i32> {
    let done = calibrate::run(&CalibrateSetup {
        figure: a.figure,
        perception: a.perception,
        camera: a.camera,
        grid_m: a.grid_m,
        search_grid_m: a.search_grid_m,
        lambda: a.lambda,
        seed: a.seed,
        record: a.record,
    })?;
    done.calibration.save(&a.out)?;
    if let Some(path) = &a.map {
        done.write_maps(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let summary = Summary {
        report: &done.report,
        out: a.out.display().to_string(),
    };
    outln!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(0)
}
