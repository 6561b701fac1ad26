//! A live run's camera ([`Live`]): a recorded take, an OpenNI2 device or a
//! ROS 2 camera, played through the show's ball pipeline and the face
//! detector on the perception stage's thread; or another host's
//! observations over ROS 2, which need no stage. Built by
//! [`super::run_show`] for any camera but the simulator's.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use skyshow::camera::recording::{self, Recording};
use skyshow::clock::Clock;
use skyshow::perception::BallDetector;
use skyshow::perception::head::{DEFAULT_CASCADE, HeadDetector};
use skyshow::perception::stage::{self, HeadSource};
use skyshow::runtime::ChannelSensors;
use skyshow::show::Show;

/// A real camera source and the perception stage reading it.
pub(super) struct Live {
    pub(super) source: LiveSource,
    /// None for observations perceived on another host.
    pub(super) stage: Option<stage::PerceptionStage>,
}

/// Where a live run's frames come from.
pub(super) enum LiveSource {
    /// A recorded folder or an OpenNI2 file, played.
    Take {
        recording: Recording,
        what: String,
    },
    OpenNi2(skyshow::camera::openni2::OpenNi2Live),
    Ros2(skyshow::camera::ros2::Ros2Camera),
    Observations(skyshow::camera::ros2::Ros2Observations),
}

impl Live {
    /// Plays the take in `dir` through the show's ball pipeline (with the
    /// take's own camera) and the face detector for the guest's head.
    pub(super) fn recording(
        dir: &std::path::Path,
        clock: Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let recording = Recording::open(dir, clock.clone(), recording::DEFAULT_LATENCY_NS)?;
        let camera = recording.camera.clone();
        let frames = recording.frames.clone();
        let what = format!(
            "a recorded take ({} frames at {:.0} Hz, each available {:.0} ms after its capture)",
            recording.frame_count.unwrap_or(0),
            recording.camera.fps,
            recording::DEFAULT_LATENCY_NS as f64 * 1e-6
        );
        Self::start(
            LiveSource::Take { recording, what },
            frames,
            camera,
            &clock,
            show,
        )
    }

    /// Plays a `.oni` recording through OpenNI2's file driver.
    pub(super) fn oni_file(
        file: &std::path::Path,
        clock: Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let exe = std::env::current_exe()?;
        let (oni, setup) = skyshow::camera::openni2::OniFile::open(file, &exe, &show.camera)?;
        let what = format!(
            "the OpenNI2 recording {} ({} frames at {} Hz, {} {}, each available {:.0} ms after its capture); {}; {}",
            file.display(),
            oni.info
                .frames
                .map_or_else(|| "some".to_string(), |n| n.to_string()),
            oni.info.depth.fps,
            skyshow::diag::quote(&oni.info.vendor),
            skyshow::diag::quote(&oni.info.name),
            recording::DEFAULT_LATENCY_NS as f64 * 1e-6,
            setup.camera_from,
            setup.registration
        );
        let frame_count = oni.info.frames.map(|n| n as usize);
        let recording = Recording::play(
            Box::new(oni),
            setup.camera.clone(),
            frame_count,
            clock.clone(),
            recording::DEFAULT_LATENCY_NS,
        )?;
        let frames = recording.frames.clone();
        Self::start(
            LiveSource::Take { recording, what },
            frames,
            setup.camera,
            &clock,
            show,
        )
    }

    /// Streams an OpenNI2 camera standing where the show's camera.yaml says.
    pub(super) fn openni2(
        uri: Option<&str>,
        clock: Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let exe = std::env::current_exe()?;
        let cam =
            skyshow::camera::openni2::OpenNi2Live::open(uri, &show.camera, &exe, clock.clone())?;
        let frames = cam.frames.clone();
        Self::start(
            LiveSource::OpenNi2(cam),
            frames,
            show.camera.clone(),
            &clock,
            show,
        )
    }

    /// Subscribes to a ROS 2 camera's topics (its intrinsics from their
    /// camera_info, its pose from the show's camera.yaml).
    pub(super) fn ros2(
        topics: skyshow::camera::ros2::Ros2Topics,
        clock: Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let config = skyshow::ros2::Ros2Config::from_env()?;
        let cam = skyshow::camera::ros2::Ros2Camera::open(
            &config,
            topics,
            &show.camera,
            clock.clone(),
            std::time::Duration::from_secs(10),
        )?;
        let frames = cam.frames.clone();
        let camera = cam.camera.clone();
        Self::start(LiveSource::Ros2(cam), frames, camera, &clock, show)
    }

    /// Takes the observations another host's perception publishes.
    pub(super) fn observations(clock: Arc<dyn Clock>) -> anyhow::Result<Live> {
        let config = skyshow::ros2::Ros2Config::from_env()?;
        let obs = skyshow::camera::ros2::Ros2Observations::open(
            &config,
            clock,
            skyshow::camera::ros2::STALE_AFTER_NS,
        )?;
        Ok(Live {
            source: LiveSource::Observations(obs),
            stage: None,
        })
    }

    /// Lines the source's thread found worth printing, since last asked.
    pub(super) fn notes(&self) -> Option<skyshow::camera::ros2::Notes> {
        match &self.source {
            LiveSource::Ros2(c) => Some(c.notes.clone()),
            LiveSource::Observations(o) => Some(o.notes.clone()),
            _ => None,
        }
    }

    pub(super) fn start(
        source: LiveSource,
        frames: crossbeam::channel::Receiver<skyshow::perception::observation::SensorMsg>,
        camera: skyshow::perception::CameraModel,
        clock: &Arc<dyn Clock>,
        show: &Show,
    ) -> anyhow::Result<Live> {
        let detector = BallDetector::new(show.perception.clone(), camera.clone())?;
        let head = match HeadDetector::new(std::path::Path::new(DEFAULT_CASCADE)) {
            Ok(d) => HeadSource::Faces {
                detector: Box::new(d),
                camera: Box::new(camera),
                every: 6,
                threaded: !clock.is_simulated(),
            },
            Err(e) => {
                errln!(
                    "skyshow run: warning: no head tracking (the guest's distance is assumed): {e}"
                );
                HeadSource::None
            }
        };
        let stage = stage::spawn(detector, head, frames, show.colors.clone());
        Ok(Live {
            source,
            stage: Some(stage),
        })
    }

    pub(super) fn sensors(&self) -> ChannelSensors {
        let pace = match &self.source {
            LiveSource::Take { recording, .. } => recording.pace(),
            _ => None,
        };
        match (&self.stage, &self.source) {
            (Some(stage), _) => ChannelSensors {
                rx: stage.rx.clone(),
                pace,
                perception: Some(stage.cmds.clone()),
            },
            (None, LiveSource::Observations(o)) => ChannelSensors {
                rx: o.frames.clone(),
                pace: None,
                perception: None,
            },
            // A camera without its stage sends nothing: an outage.
            (None, _) => ChannelSensors {
                rx: crossbeam::channel::never(),
                pace: None,
                perception: None,
            },
        }
    }

    /// Set once a recorded take has sent its last frame.
    pub(super) fn finished(&self) -> Option<Arc<AtomicBool>> {
        match &self.source {
            LiveSource::Take { recording, .. } => Some(recording.finished()),
            _ => None,
        }
    }

    /// A line for the start of the run.
    pub(super) fn describe(&self) -> String {
        match &self.source {
            LiveSource::Take { what, .. } => what.clone(),
            LiveSource::OpenNi2(cam) => format!(
                "an OpenNI2 camera ({} {}, {}x{} at {} Hz, registration {}; each frame taken as captured {:.0} ms before it arrives)",
                skyshow::diag::quote(&cam.info.vendor),
                skyshow::diag::quote(&cam.info.name),
                cam.info.color.width,
                cam.info.color.height,
                cam.info.depth.fps,
                cam.info.registration,
                skyshow::camera::openni2::EXPOSURE_TO_HOST_NS as f64 * 1e-6,
            ),
            LiveSource::Ros2(cam) => format!(
                "a ROS 2 camera ({}, {} and {}: {}x{}, fx {:.1} px; each frame captured at its header stamp)",
                cam.topics.color,
                cam.topics.depth,
                cam.topics.info,
                cam.camera.width,
                cam.camera.height,
                cam.camera.fx
            ),
            LiveSource::Observations(_) => format!(
                "another host's perception over ROS 2 ({}: balls and the head, no images)",
                skyshow::camera::ros2::OBSERVATIONS_TOPIC
            ),
        }
    }

    /// What the source took, for the end of the run (a ROS 2 camera's).
    pub(super) fn end_line(&self) -> Option<String> {
        match &self.source {
            LiveSource::Ros2(cam) => Some(cam.counts.line(&cam.topics)),
            _ => None,
        }
    }

    /// Stops the source, then the stage.
    pub(super) fn stop(self) {
        drop(self.source);
        if let Some(stage) = self.stage {
            let _ = stage.join();
        }
    }
}
