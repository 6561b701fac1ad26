//! `skyshow experiment ...`: the measurements that back the figures in
//! docs/BENCHMARKS.md.
//!
//! The experiments, their scoring and their reports are library code
//! (`skyshow::lab::experiments`, and `skyshow::lab::soak`); this file only
//! turns the flags into each experiment's setup, runs it and prints its
//! report as JSON (and, for `catch`, writes the per-throw records and the
//! success-rate map; for `prediction`, the measurements' CSV).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::args;

use skyshow::lab::experiments::{arm_speed, catch, juggle, perception, prediction, reload};
use skyshow::prediction::EstimatorKind;
use skyshow::sim::conditions::ConditionsName;
use skyshow::sim::scenes::SceneName;
use skyshow::sim::thrower::Profile;

/// `--scene NAME` or `--scene all`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenes {
    One(SceneName),
    All,
}

impl std::str::FromStr for Scenes {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "all" {
            return Ok(Scenes::All);
        }
        s.parse().map(Scenes::One).map_err(|_| {
            format!(
                "unknown scene `{s}` (known: {}, or all)",
                SceneName::names()
            )
        })
    }
}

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
        /// A session ends after this many throws if the figure has not
        /// missed.
        #[arg(long, allow_negative_numbers = true, value_parser = args::count::<10_000>, default_value_t = skyshow::lab::experiments::juggle::MAX_THROWS)]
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
        /// Record the run as a take (MCAP; docs/RECORDING.md).
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
        /// Seconds between throws.
        #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.5, 600.0, "s"), default_value_t = 4.0)]
        interval_s: f64,
        /// How far in front of the figure the guest sits.
        #[arg(long, allow_negative_numbers = true, value_parser = args::number(1.0, 5.0, "m"), default_value_t = 2.5)]
        guest_m: f64,
        /// kind (the simulator as it was) or hard (spinning balls, a
        /// measuring frame tilted 2.5 degrees, motion blur, a red shirt).
        #[arg(long, default_value = "kind")]
        conditions: ConditionsName,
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
        /// How each edit is saved: rename, in-place, vim, two-part.
        #[arg(long, default_value = "rename")]
        style: reload::SaveStyle,
        /// Threads that keep the cores busy meanwhile (a build beside the
        /// rehearsal).
        #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=16))]
        hog: u8,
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
        /// kind (the simulator as it was) or hard (spinning balls, a
        /// measuring frame tilted 2.5 degrees, motion blur, a red shirt).
        #[arg(long, default_value = "kind")]
        conditions: ConditionsName,
        /// camera (rendered frames through the ball pipeline) or rays (the
        /// true centre, 2 cm noise along the camera's rays, 0.6 cm across,
        /// 2% outliers).
        #[arg(long, default_value = "camera")]
        sensor: prediction::SensorKind,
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
        /// kind (the simulator as it was) or hard (spinning balls, a
        /// tilted measuring frame, an 8 ms exposure's motion blur, a thrower
        /// in a red shirt).
        #[arg(long, default_value = "kind")]
        conditions: ConditionsName,
        /// The room the camera films: studio, living_room, hall, workshop
        /// (docs/SIMULATION.md), or all (one report for each, keyed by
        /// name).
        #[arg(long, default_value = "studio")]
        scene: Scenes,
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

/// Prints a report as pretty JSON.
fn print(report: &impl serde::Serialize) -> anyhow::Result<()> {
    outln!("{}", serde_json::to_string_pretty(report)?);
    Ok(())
}

pub fn run(a: ExperimentArgs) -> anyhow::Result<i32> {
    match a.which {
        Which::ArmSpeed {
            figure,
            samples,
            seed,
        } => print(&arm_speed::run(&arm_speed::ArmSpeedSetup {
            figure,
            samples,
            seed,
        })?)?,
        Which::Perception {
            throws,
            seed,
            profile,
            conditions,
            scene,
            figure,
            perception,
            camera,
        } => {
            let mut setup = perception::PerceptionSetup {
                figure,
                perception,
                camera,
                throws,
                seed,
                profile,
                conditions,
                scene: SceneName::Studio,
            };
            match scene {
                Scenes::One(s) => {
                    setup.scene = s;
                    print(&perception::run(&setup)?)?
                }
                Scenes::All => print(&perception::run_scenes(&setup, &SceneName::ALL)?)?,
            }
        }
        Which::Reload {
            show,
            edits,
            style,
            hog,
        } => print(&reload::run(&reload::ReloadSetup {
            show,
            edits,
            style,
            hog: usize::from(hog),
        })?)?,
        Which::Soak {
            hours,
            seed,
            show,
            reload_every_s,
            fault_every_s,
            sample_every_s,
        } => {
            let mut config = skyshow::lab::soak::SoakConfig::new(&show, hours, seed);
            config.reload_every_s = reload_every_s;
            config.sample_every_s = sample_every_s;
            config.faults.episode_every_s = fault_every_s;
            let report = skyshow::lab::soak::run(config)?;
            print(&report)?;
            return Ok(i32::from(report.estop.is_some() || report.missed_ticks > 0));
        }
        Which::Juggle {
            sessions,
            seed,
            show,
            max_throws,
            interval_s,
        } => print(&juggle::run(&juggle::JuggleSetup {
            show,
            sessions,
            seed,
            max_throws,
            interval_s,
        })?)?,
        Which::Catch {
            throws,
            seed,
            profile,
            config,
            show,
            heatmap,
            records,
            record,
            interval_s,
            guest_m,
            conditions,
        } => {
            let outcome = catch::run(&catch::CatchSetup {
                show,
                throws,
                seed,
                profile,
                estimator: config,
                interval_s,
                guest_m,
                record,
                conditions,
            })?;
            if let Some(p) = records {
                std::fs::write(&p, outcome.records_jsonl()).map_err(|e| {
                    anyhow::anyhow!("cannot write the records to {}: {e}", p.display())
                })?;
            }
            if let Some(p) = heatmap {
                outcome.write_heatmap(&p)?;
            }
            print(&outcome.report)?
        }
        Which::Prediction {
            throws,
            seed,
            profile,
            write_csv,
            conditions,
            sensor,
            figure,
            perception,
            camera,
        } => {
            let outcome = prediction::run(&prediction::PredictionSetup {
                figure,
                perception,
                camera,
                throws,
                seed,
                profile,
                conditions,
                sensor,
            })?;
            if let Some(p) = write_csv {
                prediction::write_csv(&p, &outcome.measurements)?;
            }
            print(&outcome.report)?
        }
    }
    Ok(0)
}
