//! The perception experiment: the ball pipeline's accuracy on simulated
//! throws.
//!
//! [`run`] renders every camera frame of [`PerceptionSetup::throws`]
//! simulated throws (the figure at rest, arm down, so every ball flies
//! freely) in the room [`PerceptionSetup::scene`] names, runs the ball
//! pipeline on each and scores it against the simulator's truth
//! ([`PerceptionScore`]): the 3D error overall and of balls 2-3 m from the
//! camera, the detection rate, the false detections and what they saw
//! (the room's things and walkers by name), and the pipeline's time per
//! frame (wall clock), tracking and full-frame searches apart. It scores
//! the guest's head as a real camera finds it, from people in depth
//! (`perception::people`, no face detector: the renderer draws no faces),
//! against the truth's heads ([`HeadScore`]).
//! [`run_scenes`] does it in several rooms, one report each.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;

use crate::figure::Figure;
use nalgebra::Vector3;

use crate::clock::deadline_ns;
use crate::perception::head::choose_head;
use crate::perception::{BallDetector, CameraModel, PerceptionConfig, RgbdFrame};
use crate::stats::LogHistogram;

use super::super::report::{PerceptionScore, quantile};
use super::{ExperimentError, Spread};
use crate::sim::camera::SimCamera;
use crate::sim::conditions::{Conditions, ConditionsName};
use crate::sim::scenes::SceneName;
use crate::sim::thrower::{Profile, Thrower};
use crate::sim::{World, WorldConfig};

/// The files and throws to measure with.
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionSetup {
    pub figure: PathBuf,
    pub perception: PathBuf,
    pub camera: PathBuf,
    pub throws: usize,
    pub seed: u64,
    pub profile: Profile,
    pub conditions: ConditionsName,
    pub scene: SceneName,
}

/// How the ball pipeline did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerceptionReport {
    pub throws: usize,
    pub profile: String,
    pub seed: u64,
    pub conditions: ConditionsName,
    /// The room (left out for the studio, so its report reads as it did
    /// before there were scenes).
    #[serde(skip_serializing_if = "is_studio")]
    pub scene: SceneName,
    pub frames: u64,
    /// Sightings of a ball in flight, at least half visible, inside the
    /// depth window.
    pub sightings: usize,
    pub detected: usize,
    pub detection_rate: f64,
    /// The first three frames after each release.
    pub first_frames: FirstFrames,
    pub error_cm: Spread,
    pub at_2_to_3_m: AtTwoToThreeM,
    pub false_detections: u64,
    pub false_detection_frames: u64,
    pub false_detections_by_source: BTreeMap<String, u64>,
    pub false_detection_frame_rate: f64,
    /// The pipeline's time per frame (wall clock).
    pub frame_us: FrameTimes,
    /// The head found in depth, against the truth.
    pub heads: HeadScore,
}

/// A reported head within this of a true one is right (issue 27's measure).
pub const HEAD_RIGHT_M: f64 = 0.15;
/// A reported head farther than this from every true head stands where
/// nobody is.
pub const HEAD_NOBODY_M: f64 = 0.5;

/// The head the perception stage would report on each frame (people in
/// depth, the one followed from frame to frame, no faces), against the
/// true heads in view: the seated guest's and the walkers'.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadScore {
    /// Frames on which a head was reported.
    pub reported_frames: u64,
    /// ...within [`HEAD_RIGHT_M`] of a true head.
    pub right_frames: u64,
    pub right_rate: f64,
    /// The distance from a reported head to the nearest true one.
    pub error_cm: Spread,
    /// Frames with a head farther than [`HEAD_NOBODY_M`] from every true
    /// head inside the image (hidden from depth or not): a head where
    /// nobody is.
    pub nobody_frames: u64,
    /// Frames on which a walker's head was in view and in depth range, and
    /// those on which a person was found within [`HEAD_RIGHT_M`] of it.
    pub walker_frames: u64,
    pub walker_found_frames: u64,
    pub walker_found_rate: f64,
    /// Frames on which the seated guest was found within
    /// [`HEAD_RIGHT_M`] (a guest seated from the first frame is part of the
    /// room until they move: docs/PERCEPTION.md).
    pub guest_found_frames: u64,
}

/// Tallies [`HeadScore`] frame by frame.
#[derive(Debug, Default)]
struct HeadTally {
    reported: u64,
    right: u64,
    errors_m: Vec<f64>,
    nobody: u64,
    walker: u64,
    walker_found: u64,
    guest_found: u64,
}

impl HeadTally {
    /// One frame: the head reported, the people found, the true heads in
    /// view (the guest's first, if in view), and every true head inside
    /// the image, hidden from depth or not (a reported head is scored
    /// against the heads that are there, seen or not).
    fn observe(
        &mut self,
        reported: Option<Vector3<f64>>,
        found: &[Vector3<f64>],
        guest: Option<Vector3<f64>>,
        walkers: &[Vector3<f64>],
        in_image: &[Vector3<f64>],
    ) {
        let near = |truth: &Vector3<f64>| found.iter().any(|f| (f - truth).norm() <= HEAD_RIGHT_M);
        if guest.as_ref().is_some_and(near) {
            self.guest_found += 1;
        }
        for w in walkers {
            self.walker += 1;
            if near(w) {
                self.walker_found += 1;
            }
        }
        let Some(head) = reported else { return };
        self.reported += 1;
        let error_m = in_image
            .iter()
            .map(|t| (t - head).norm())
            .fold(f64::INFINITY, f64::min);
        if error_m <= HEAD_RIGHT_M {
            self.right += 1;
        }
        if error_m > HEAD_NOBODY_M {
            self.nobody += 1;
        }
        if error_m.is_finite() {
            self.errors_m.push(error_m);
        }
    }

    fn score(mut self) -> HeadScore {
        self.errors_m.sort_by(f64::total_cmp);
        HeadScore {
            reported_frames: self.reported,
            right_frames: self.right,
            right_rate: self.right as f64 / self.reported.max(1) as f64,
            error_cm: Spread {
                median: quantile(&self.errors_m, 0.5) * 100.0,
                p90: quantile(&self.errors_m, 0.9) * 100.0,
            },
            nobody_frames: self.nobody,
            walker_frames: self.walker,
            walker_found_frames: self.walker_found,
            walker_found_rate: self.walker_found as f64 / self.walker.max(1) as f64,
            guest_found_frames: self.guest_found,
        }
    }
}

/// Whether a true head lies inside the image, in front of the camera.
fn in_image(camera: &CameraModel, head_m: &Vector3<f64>) -> bool {
    camera
        .project(head_m)
        .is_some_and(|(u, v, _)| pixel_in_image(camera, u, v))
}

/// Whether the pixel (u, v) lies inside the image.
fn pixel_in_image(camera: &CameraModel, u: f64, v: f64) -> bool {
    u >= 0.0 && v >= 0.0 && u < camera.width as f64 && v < camera.height as f64
}

/// A true head the camera can see and measure: in the image, inside the
/// depth sensor's range, and not hidden (a depth reading within a head's
/// size of it around its centre: a head's silhouette loses readings).
fn in_view(
    camera: &CameraModel,
    frame: &RgbdFrame,
    head_m: &Vector3<f64>,
    depth_max_m: f64,
) -> bool {
    let Some((u, v, z)) = camera
        .project(head_m)
        .filter(|&(u, v, _)| pixel_in_image(camera, u, v))
    else {
        return false;
    };
    let (w, h) = (frame.width as usize, frame.height as usize);
    let (u, v) = (u as usize, v as usize);
    let seen = (v.saturating_sub(3)..(v + 4).min(h))
        .flat_map(|y| (u.saturating_sub(3)..(u + 4).min(w)).map(move |x| y * w + x))
        .map(|i| frame.depth_raw[i])
        .any(|raw| raw != 0 && (f64::from(raw) * camera.depth_unit_m - z).abs() <= 0.25);
    z <= depth_max_m && seen
}

/// Sightings in the first frames after a release, and detections of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstFrames {
    pub sightings: u64,
    pub detected: u64,
    pub detection_rate: f64,
}

/// The balls 2-3 m from the camera (the paper's measure).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AtTwoToThreeM {
    pub sightings: usize,
    pub detected: usize,
    pub median_error_cm: f64,
    pub p90_error_cm: f64,
}

/// Median times of a frame while tracking and of a full-frame search, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameTimes {
    pub tracking_median: f64,
    pub tracking_frames: u64,
    pub search_median: f64,
    pub search_frames: u64,
}

fn is_studio(scene: &SceneName) -> bool {
    *scene == SceneName::Studio
}

/// One report per scene, in the order run: serialised as an object keyed
/// by the scene's name.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenesReport(pub Vec<PerceptionReport>);

impl Serialize for ScenesReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for r in &self.0 {
            map.serialize_entry(r.scene.as_str(), r)?;
        }
        map.end()
    }
}

/// Runs the perception experiment of `setup` in each of `scenes`.
pub fn run_scenes(
    setup: &PerceptionSetup,
    scenes: &[SceneName],
) -> Result<ScenesReport, ExperimentError> {
    let reports = scenes
        .iter()
        .map(|&scene| {
            run(&PerceptionSetup {
                scene,
                ..setup.clone()
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(ScenesReport(reports))
}

/// Runs the perception experiment.
pub fn run(setup: &PerceptionSetup) -> Result<PerceptionReport, ExperimentError> {
    let (throws, seed, profile) = (setup.throws, setup.seed, setup.profile);
    let figure = Arc::new(Figure::load(&setup.figure)?);
    let config = PerceptionConfig::load(&setup.perception)?;
    let conditions = Conditions::named(setup.conditions);
    let mut wc = WorldConfig::new(&figure, seed, profile).with_conditions(conditions);
    wc.scene = setup.scene;
    wc.max_throws = Some(throws);
    wc.throw_interval_s = if profile == Profile::Juggler {
        1.0
    } else {
        2.5
    };
    // The figure at rest, arm down: every ball flies freely (a ball caught
    // in the palm would lie there, in view, for the rest of the run).
    let mut world = World::new(figure.clone(), wc);
    world.command(&figure.rest_pose());
    let model = CameraModel::load(&setup.camera).map_err(ExperimentError::Camera)?;
    let mut camera = SimCamera::for_world(model.clone(), &world);
    let mut detector = BallDetector::new(config.clone(), model.clone())?;
    let mut score = PerceptionScore::in_scene(model.clone(), &config, world.scene().clone());
    let colors: Vec<String> = match profile {
        Profile::Juggler => Thrower::JUGGLING_COLORS
            .iter()
            .map(|c| c.to_string())
            .collect(),
        _ => vec!["red".to_string()],
    };
    let fps = model.fps.round() as u64;
    let mut k = 0;
    let mut tracking_us = LogHistogram::new();
    let mut search_us = LogHistogram::new();
    let mut heads = HeadTally::default();
    let mut last_head = None;
    let depth_max_m = camera.depth.max_range_m;
    while !(world.finished() && k > 0) {
        world.advance_to(deadline_ns(k, fps));
        let snap = world.snapshot();
        let rendered = camera.render(&snap, &figure);
        let start = std::time::Instant::now();
        let found = detector.detect(&rendered.frame, &colors)?;
        let us = start.elapsed().as_secs_f64() * 1e6;
        if detector.last_full_searches == 0 {
            tracking_us.record(us)
        } else {
            search_us.record(us)
        }
        score.observe(&snap, &rendered.ball_visible, &found);
        let people = detector.people(&rendered.frame);
        let head = choose_head(&people, None, last_head);
        last_head = head;
        let found_heads: Vec<_> = people.iter().map(|p| p.head_m).collect();
        let guest =
            Some(snap.guest_head_m).filter(|h| in_view(&model, &rendered.frame, h, depth_max_m));
        let walkers: Vec<_> = snap
            .people
            .iter()
            .map(|p| p.head_m)
            .filter(|h| in_view(&model, &rendered.frame, h, depth_max_m))
            .collect();
        let in_image: Vec<_> = std::iter::once(snap.guest_head_m)
            .chain(snap.people.iter().map(|p| p.head_m))
            .filter(|h| in_image(&model, h))
            .collect();
        heads.observe(head, &found_heads, guest, &walkers, &in_image);
        k += 1;
    }
    let (n_all, all) = score.in_range(0.0, f64::INFINITY);
    let (n_23, e_23) = score.in_range(2.0, 3.0);
    Ok(PerceptionReport {
        throws,
        profile: profile.to_string(),
        seed,
        conditions: setup.conditions,
        scene: setup.scene,
        frames: score.frames,
        sightings: n_all,
        detected: all.len(),
        detection_rate: all.len() as f64 / n_all.max(1) as f64,
        first_frames: FirstFrames {
            sightings: score.first_frames.0,
            detected: score.first_frames.1,
            detection_rate: score.first_frames.1 as f64 / score.first_frames.0.max(1) as f64,
        },
        error_cm: Spread {
            median: quantile(&all, 0.5) * 100.0,
            p90: quantile(&all, 0.9) * 100.0,
        },
        at_2_to_3_m: AtTwoToThreeM {
            sightings: n_23,
            detected: e_23.len(),
            median_error_cm: quantile(&e_23, 0.5) * 100.0,
            p90_error_cm: quantile(&e_23, 0.9) * 100.0,
        },
        false_detections: score.false_detections,
        false_detection_frames: score.false_frames,
        false_detections_by_source: score.false_by_source.clone(),
        false_detection_frame_rate: score.false_frames as f64 / score.frames.max(1) as f64,
        frame_us: FrameTimes {
            tracking_median: tracking_us.quantile(0.5),
            tracking_frames: tracking_us.len(),
            search_median: search_us.quantile(0.5),
            search_frames: search_us.len(),
        },
        heads: heads.score(),
    })
}
