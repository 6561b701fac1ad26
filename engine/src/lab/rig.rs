//! The simulated rig: the world thread, its camera and the perception stage,
//! wired up the way the theatre's hardware would be.
//!
//! [`SimRig::start`] spawns the world (rendering RGB-D frames when asked)
//! and the perception thread behind it, and hands out the engine's two
//! doors, the same a real camera and figure use: [`SimRig::sensors`] (the
//! engine's [`ChannelSensors`], paced by the world in lockstep) and
//! [`SimRig::output`] (a [`SimOutput`], the `sim` figure output); and the
//! simulator's own ground-truth tap, [`SimRig::truth`], for reports and
//! experiments. [`SimRig::stop`] ends both threads and returns the world and
//! perception's statistics.

use std::path::Path;
use std::sync::{Arc, Mutex};

use crossbeam::channel::Sender;

use crate::clock::Clock;
use crate::envelope::SafePose;
use crate::output::{FigureOutput, OutputError, Standby};
use crate::perception::observation::Pace;
use crate::perception::stage::{self, HeadSource, PerceptionStage, StageStats};
use crate::perception::{BallDetector, CameraModel, PerceptionConfig, PerceptionError};
use crate::runtime::ChannelSensors;

use crate::sim::camera::SimCamera;
use crate::sim::driver::{self, CameraTiming, SimHandle, Truth, WorldCmd};
use crate::sim::world::World;

/// Sends setpoints to the simulated figure's thread: the `sim` output.
pub struct SimOutput {
    tx: Sender<WorldCmd>,
    /// Set when the watchdog took the figure over (the loop stopped
    /// ticking): the loop's setpoints go nowhere from then on.
    taken_over: Arc<Mutex<bool>>,
    failed: bool,
}

impl SimOutput {
    pub fn new(tx: Sender<WorldCmd>) -> Self {
        SimOutput {
            tx,
            taken_over: Arc::new(Mutex::new(false)),
            failed: false,
        }
    }
}

impl FigureOutput for SimOutput {
    fn send(&mut self, _t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        let taken_over = self.taken_over.lock().unwrap_or_else(|p| p.into_inner());
        if *taken_over {
            return Ok(());
        }
        let r = self
            .tx
            .send(WorldCmd::Setpoints(pose.pose().clone()))
            .map_err(|_| OutputError::SimGone);
        self.failed |= r.is_err();
        r
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
    fn alive(&self) -> bool {
        !self.failed
    }
    fn standby(&mut self) -> Option<Box<dyn Standby>> {
        Some(Box::new(SimStandby {
            tx: self.tx.clone(),
            taken_over: self.taken_over.clone(),
        }))
    }
}

/// The watchdog's hold on the simulated figure.
struct SimStandby {
    tx: Sender<WorldCmd>,
    taken_over: Arc<Mutex<bool>>,
}

impl Standby for SimStandby {
    fn take_over(&mut self) {
        *self.taken_over.lock().unwrap_or_else(|p| p.into_inner()) = true;
    }
    fn send(&mut self, _t_ns: u64, pose: &SafePose) {
        let _ = self.tx.send(WorldCmd::Setpoints(pose.pose().clone()));
    }
    fn end(&mut self) {}
    fn name(&self) -> String {
        "sim".to_string()
    }
}

/// Lockstep pacing: the world steps to each deadline when asked.
struct WorldPace(Sender<WorldCmd>);

impl Pace for WorldPace {
    fn advance_to(&mut self, t_ns: u64) -> bool {
        self.0.send(WorldCmd::AdvanceTo(t_ns)).is_ok()
    }
}

/// How the rig senses.
pub enum Sensing {
    /// Render frames and run the ball pipeline on every one.
    Camera {
        model: Box<CameraModel>,
        config: PerceptionConfig,
        colors: Vec<String>,
    },
    /// Ground truth only (no frames): for tests of other stages.
    TruthOnly,
}

impl Sensing {
    /// The camera `model` (the simulator renders from it, the pipeline
    /// back-projects through it) with the perception settings from
    /// `perception_yaml`, looking for `colors`.
    pub fn camera(
        perception_yaml: &Path,
        model: CameraModel,
        colors: Vec<String>,
    ) -> Result<Sensing, PerceptionError> {
        Ok(Sensing::Camera {
            model: Box::new(model),
            config: PerceptionConfig::load(perception_yaml)?,
            colors,
        })
    }

    /// A show's camera and perception settings, looking for its colours.
    pub fn for_show(show: &crate::show::Show) -> Sensing {
        Sensing::Camera {
            model: Box::new(show.camera.clone()),
            config: show.perception.clone(),
            colors: show.colors.clone(),
        }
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
        Self::start_tapped(world, clock, sensing, None)
    }

    /// [`SimRig::start`], the ground truth going to `tap` (a controller
    /// made before the rig holds its receiver).
    pub fn start_tapped(
        world: World,
        clock: Arc<dyn Clock>,
        sensing: Sensing,
        tap: Option<Sender<Truth>>,
    ) -> Result<SimRig, PerceptionError> {
        match sensing {
            Sensing::TruthOnly => Ok(SimRig {
                sim: driver::spawn(world, clock, CameraTiming::default(), None, tap),
                perception: None,
            }),
            Sensing::Camera {
                model,
                config,
                colors,
            } => {
                let camera = SimCamera::for_world((*model).clone(), &world);
                let detector = BallDetector::new(config, *model)?;
                let sim = driver::spawn(world, clock, CameraTiming::default(), Some(camera), tap);
                let perception =
                    stage::spawn(detector, HeadSource::Source, sim.sensors.clone(), colors);
                Ok(SimRig {
                    sim,
                    perception: Some(perception),
                })
            }
        }
    }

    /// The loop's sensor source.
    pub fn sensors(&self) -> ChannelSensors {
        let pace: Option<Box<dyn Pace>> = Some(Box::new(WorldPace(self.sim.cmds.clone())));
        match &self.perception {
            Some(p) => ChannelSensors {
                rx: p.rx.clone(),
                pace,
                perception: Some(p.cmds.clone()),
            },
            None => ChannelSensors {
                rx: self.sim.sensors.clone(),
                pace,
                perception: None,
            },
        }
    }

    /// The `sim` figure output.
    pub fn output(&self) -> SimOutput {
        SimOutput::new(self.sim.cmds.clone())
    }

    /// The ground-truth tap: one [`Truth`] per camera frame (None if the
    /// rig was started with a tap of the caller's).
    pub fn truth(&self) -> Option<crossbeam::channel::Receiver<Truth>> {
        self.sim.truth.clone()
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
        crate::runtime::drive(sensors, clock, figure, controller, output, stop, config)
    }

    /// Stops the world, then perception; returns both.
    pub fn stop(self) -> (World, Option<StageStats>) {
        let world = self.sim.stop();
        let stats = self.perception.map(PerceptionStage::join);
        (world, stats)
    }
}

/// What [`run_in_sim`] runs: the controller, and where the ground truth
/// goes (a sender whose receiver the controller holds), if anywhere.
pub struct SimRun<'a> {
    pub controller: &'a mut dyn crate::runtime::Controller,
    pub truth: Option<Sender<Truth>>,
}

/// Runs `controller` in the 30 Hz loop against a fresh world of `config`,
/// in simulated time (as fast as the CPU allows), until it is done, `stop`
/// is requested (then the e-stop eases to rest) or `max_ticks` pass;
/// setpoints also go to `extra_output` if given.
pub fn run_in_sim(
    figure: &Arc<crate::figure::Figure>,
    config: crate::sim::WorldConfig,
    sensing: Sensing,
    controller: &mut dyn crate::runtime::Controller,
    max_ticks: u64,
    extra_output: Option<Box<dyn crate::output::FigureOutput>>,
    stop: crate::runtime::StopFlag,
) -> Result<(crate::runtime::RunReport, World), RigError> {
    run_tapped(
        figure,
        config,
        sensing,
        SimRun {
            controller,
            truth: None,
        },
        max_ticks,
        extra_output,
        stop,
    )
}

/// [`run_in_sim`] with the ground truth tapped for the controller.
pub fn run_tapped(
    figure: &Arc<crate::figure::Figure>,
    config: crate::sim::WorldConfig,
    sensing: Sensing,
    run: SimRun,
    max_ticks: u64,
    extra_output: Option<Box<dyn crate::output::FigureOutput>>,
    stop: crate::runtime::StopFlag,
) -> Result<(crate::runtime::RunReport, World), RigError> {
    use crate::clock::SimClock;
    use crate::output::Tee;
    use crate::runtime::LoopConfig;

    let controller = run.controller;
    let world = World::new(figure.clone(), config);
    let clock: Arc<dyn Clock> = Arc::new(SimClock::new());
    let rig = SimRig::start_tapped(world, clock.clone(), sensing, run.truth)?;
    let mut outs: Vec<Box<dyn FigureOutput>> = vec![Box::new(rig.output())];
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
