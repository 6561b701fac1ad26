//! The simulated rig: the world thread, its camera and the perception stage,
//! wired up the way the theatre's hardware would be.
//!
//! [`SimRig::start`] spawns the world (rendering RGB-D frames when asked)
//! and the perception thread behind it, and hands out the loop's two ends:
//! [`SimRig::sensors`] (observations in) and [`SimRig::setpoints`] (the
//! `sim` output's channel). [`SimRig::stop`] ends both threads and returns
//! the world and perception's statistics.

use std::path::Path;
use std::sync::Arc;

use crossbeam::channel::Sender;

use crate::perception::stage::{self, HeadSource, PerceptionStage, StageStats};
use crate::perception::{BallDetector, CameraModel, PerceptionConfig, PerceptionError};
use crate::runtime::{Clock, SimSensors};

use super::camera::SimCamera;
use super::driver::{self, CameraTiming, SimHandle, WorldCmd};
use super::world::World;

/// How the rig senses.
pub enum Sensing {
    /// Render frames and run the ball pipeline on every one.
    Camera {
        model: CameraModel,
        config: PerceptionConfig,
        colors: Vec<String>,
    },
    /// Ground truth only (no frames): for tests of other stages.
    TruthOnly,
}

impl Sensing {
    /// The default camera with the shipped perception settings from
    /// `perception_yaml`, looking for `colors`.
    pub fn camera(perception_yaml: &Path, colors: Vec<String>) -> Result<Sensing, PerceptionError> {
        Ok(Sensing::Camera {
            model: CameraModel::sim_default(),
            config: PerceptionConfig::load(perception_yaml)?,
            colors,
        })
    }
}

/// The running rig.
pub struct SimRig {
    sim: SimHandle,
    perception: Option<PerceptionStage>,
}

impl SimRig {
    pub fn start(
        world: World,
        clock: Arc<dyn Clock>,
        sensing: Sensing,
    ) -> Result<SimRig, PerceptionError> {
        let seed = world.config().seed;
        match sensing {
            Sensing::TruthOnly => Ok(SimRig {
                sim: driver::spawn(world, clock, CameraTiming::default(), None),
                perception: None,
            }),
            Sensing::Camera {
                model,
                config,
                colors,
            } => {
                let camera = SimCamera::new(model.clone(), world.figure(), world.guest(), seed);
                let detector = BallDetector::new(config, model)?;
                let sim = driver::spawn(world, clock, CameraTiming::default(), Some(camera));
                let perception =
                    stage::spawn(detector, HeadSource::Truth, sim.sensors.clone(), colors);
                Ok(SimRig {
                    sim,
                    perception: Some(perception),
                })
            }
        }
    }

    /// The loop's sensor source.
    pub fn sensors(&self) -> SimSensors {
        match &self.perception {
            Some(p) => SimSensors {
                cmds: self.sim.cmds.clone(),
                rx: p.rx.clone(),
                perception: Some(p.cmds.clone()),
            },
            None => SimSensors {
                cmds: self.sim.cmds.clone(),
                rx: self.sim.sensors.clone(),
                perception: None,
            },
        }
    }

    /// The `sim` output's channel.
    pub fn setpoints(&self) -> Sender<WorldCmd> {
        self.sim.cmds.clone()
    }

    /// Runs `controller` in the 30 Hz loop on this rig: the rig's sensors
    /// in, the envelope (from rest), `output` out, until the controller is
    /// done, `stop` is requested or `config.max_ticks` pass.
    pub fn drive(
        &self,
        clock: Arc<dyn Clock>,
        figure: &Arc<crate::figure::Figure>,
        controller: &mut dyn crate::runtime::Controller,
        output: &mut dyn crate::output::FigureOutput,
        stop: crate::runtime::StopFlag,
        config: crate::runtime::LoopConfig,
    ) -> Result<crate::runtime::RunReport, crate::runtime::RuntimeError> {
        let mut sensors = self.sensors();
        Self::drive_through(
            &mut sensors,
            clock,
            figure,
            controller,
            output,
            stop,
            config,
        )
    }

    /// [`SimRig::drive`] with another sensor source (this rig's, wrapped:
    /// faults injected, for instance).
    pub fn drive_through(
        sensors: &mut dyn crate::runtime::SensorSource,
        clock: Arc<dyn Clock>,
        figure: &Arc<crate::figure::Figure>,
        controller: &mut dyn crate::runtime::Controller,
        output: &mut dyn crate::output::FigureOutput,
        stop: crate::runtime::StopFlag,
        config: crate::runtime::LoopConfig,
    ) -> Result<crate::runtime::RunReport, crate::runtime::RuntimeError> {
        crate::runtime::ControlLoop {
            clock,
            figure: figure.clone(),
            sensors,
            controller,
            envelope: crate::envelope::Envelope::new(figure.clone(), &figure.rest_pose()),
            output,
            stop,
            config,
        }
        .run()
    }

    /// Stops the world, then perception; returns both.
    pub fn stop(self) -> (World, Option<StageStats>) {
        let world = self.sim.stop();
        let stats = self.perception.map(PerceptionStage::join);
        (world, stats)
    }
}

/// Runs `controller` in the 30 Hz loop against a fresh world of `config`,
/// in simulated time (as fast as the CPU allows), until it is done, `stop`
/// is requested (then the e-stop eases to rest) or `max_ticks` pass;
/// setpoints also go to `extra_output` if given.
pub fn run_in_sim(
    figure: &Arc<crate::figure::Figure>,
    config: super::WorldConfig,
    sensing: Sensing,
    controller: &mut dyn crate::runtime::Controller,
    max_ticks: u64,
    extra_output: Option<Box<dyn crate::output::FigureOutput>>,
    stop: crate::runtime::StopFlag,
) -> Result<(crate::runtime::RunReport, World), RigError> {
    use crate::output::{FigureOutput, SimOutput, Tee};
    use crate::runtime::{LoopConfig, SimClock};

    let world = World::new(figure.clone(), config);
    let clock: Arc<dyn Clock> = Arc::new(SimClock::new());
    let rig = SimRig::start(world, clock.clone(), sensing)?;
    let mut outs: Vec<Box<dyn FigureOutput>> = vec![Box::new(SimOutput::new(rig.setpoints()))];
    outs.extend(extra_output);
    let mut output = Tee(outs);
    let config = LoopConfig {
        max_ticks: Some(max_ticks),
        ..LoopConfig::default()
    };
    let report = rig.drive(clock, figure, controller, &mut output, stop, config);
    let (world, _) = rig.stop();
    Ok((report?, world))
}

/// Errors from running the rig.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error(transparent)]
    Perception(#[from] PerceptionError),
    #[error(transparent)]
    Runtime(#[from] crate::runtime::RuntimeError),
}
