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

    /// Stops the world, then perception; returns both.
    pub fn stop(self) -> (World, Option<StageStats>) {
        let world = self.sim.stop();
        let stats = self.perception.map(PerceptionStage::join);
        (world, stats)
    }
}
