//! The calibration run and the reference-grid evaluation, as controllers.
//!
//! Both run in the ordinary 30 Hz loop, so they drive the figure through the
//! safety envelope and the output boundary and see the hand only through the
//! camera and the ball pipeline, exactly as they would on the real figure
//! (never through the simulator's ground truth).
//!
//! - [`CalibrationRun`] steps the arm through the figure file's calibration
//!   grid with a ball on the open palm; at each posture it waits `settle_s`,
//!   averages the ball's detections over `measure_s`, and records the
//!   position with the posture's arm joint angles.
//! - [`GridRun`] sends the hand to each point of a reference grid through a
//!   model, waits, and records where the camera saw the ball.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::figure::{Figure, JointId, Pose};
use crate::runtime::{Controller, TickInput, TickOutput};

use super::Sample;

/// Visits poses one after another and averages what the camera sees at each.
struct Visitor {
    poses: Vec<Pose>,
    index: usize,
    /// Tick at which the current pose was first commanded.
    since_tick: Option<u64>,
    settle_ticks: u64,
    measure_ticks: u64,
    first_settle_ticks: u64,
    color: String,
    seen: Vec<Vector3<f64>>,
    /// Per pose: the mean position seen, if the ball was seen.
    results: Vec<Option<Vector3<f64>>>,
    rate_hz: f64,
}

impl Visitor {
    fn new(
        figure: &Figure,
        poses: Vec<Pose>,
        settle_s: f64,
        measure_s: f64,
        color: &str,
    ) -> Visitor {
        let rate = figure.control_rate_hz;
        Visitor {
            poses,
            index: 0,
            since_tick: None,
            settle_ticks: (settle_s * rate).ceil() as u64,
            measure_ticks: (measure_s * rate).ceil().max(1.0) as u64,
            first_settle_ticks: (1.5 * rate) as u64,
            color: color.to_string(),
            seen: Vec::new(),
            results: Vec::new(),
            rate_hz: rate,
        }
    }

    fn done(&self) -> bool {
        self.index >= self.poses.len()
    }

    fn tick(&mut self, input: &TickInput) -> Pose {
        if self.done() {
            return self
                .poses
                .last()
                .cloned()
                .unwrap_or_else(|| input.commanded.pose().clone());
        }
        let since = *self.since_tick.get_or_insert(input.tick);
        let settle = if self.index == 0 {
            self.first_settle_ticks
        } else {
            self.settle_ticks
        };
        let elapsed = input.tick - since;
        if elapsed >= settle {
            // Frames captured after the settling time belong to this pose.
            let from_ns = ((since + settle) as f64 / self.rate_hz * 1e9) as u64;
            for o in input.new.iter().filter(|o| o.capture_ns >= from_ns) {
                if let Some(b) = o.balls.iter().find(|b| b.color == self.color) {
                    self.seen.push(b.pos_m);
                }
            }
        }
        if elapsed >= settle + self.measure_ticks {
            let mean = (!self.seen.is_empty()).then(|| {
                self.seen.iter().fold(Vector3::zeros(), |a, b| a + b) / self.seen.len() as f64
            });
            self.results.push(mean);
            self.seen.clear();
            self.index += 1;
            self.since_tick = None;
        }
        self.poses[self.index.min(self.poses.len() - 1)].clone()
    }
}

/// Steps the arm through the calibration grid and records samples.
pub struct CalibrationRun {
    visitor: Visitor,
    joints: Vec<JointId>,
}

impl CalibrationRun {
    /// The figure's calibration grid, preceded by its base pose (whose
    /// sighting is the default hand position), watching a `color` ball.
    pub fn new(figure: &Arc<Figure>, color: &str) -> CalibrationRun {
        let plan = &figure.calibration;
        let mut poses = vec![plan.pose.clone()];
        poses.extend(plan.postures());
        let joints = figure
            .left_arm
            .joints()
            .filter(|&j| figure.joint(j).group == crate::figure::JointGroup::LeftArm)
            .collect();
        CalibrationRun {
            visitor: Visitor::new(figure, poses, plan.settle_s, plan.measure_s, color),
            joints,
        }
    }

    /// The arm joints the calibration varies (and the IK solves for).
    pub fn joints(&self) -> &[JointId] {
        &self.joints
    }

    /// Where the ball sat at the base pose (the default hand position).
    pub fn default_hand_m(&self) -> Option<Vector3<f64>> {
        self.visitor.results.first().copied().flatten()
    }

    /// The samples: every grid posture whose ball the camera saw.
    pub fn samples(&self) -> Vec<Sample> {
        self.visitor
            .poses
            .iter()
            .zip(&self.visitor.results)
            .skip(1)
            .filter_map(|(pose, seen)| {
                seen.map(|p| Sample {
                    pos_m: [p.x, p.y, p.z],
                    joints_rad: self.joints.iter().map(|&j| pose.get(j)).collect(),
                })
            })
            .collect()
    }

    /// Grid postures visited, and how many of them the camera missed.
    pub fn counts(&self) -> (usize, usize) {
        let n = self.visitor.results.len().saturating_sub(1);
        let missed = self
            .visitor
            .results
            .iter()
            .skip(1)
            .filter(|r| r.is_none())
            .count();
        (n, missed)
    }
}

impl Controller for CalibrationRun {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        self.visitor.tick(input).into()
    }
    fn done(&self) -> bool {
        self.visitor.done()
    }
}

/// Sends the hand to each target through given poses, records sightings.
pub struct GridRun {
    visitor: Visitor,
    pub targets: Vec<Vector3<f64>>,
}

impl GridRun {
    /// `poses[k]` is the model's pose for `targets[k]`.
    pub fn new(
        figure: &Figure,
        targets: Vec<Vector3<f64>>,
        poses: Vec<Pose>,
        settle_s: f64,
        measure_s: f64,
        color: &str,
    ) -> GridRun {
        GridRun {
            visitor: Visitor::new(figure, poses, settle_s, measure_s, color),
            targets,
        }
    }

    /// Per target, where the ball was seen.
    pub fn observed(&self) -> &[Option<Vector3<f64>>] {
        &self.visitor.results
    }
}

impl Controller for GridRun {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        self.visitor.tick(input).into()
    }
    fn done(&self) -> bool {
        self.visitor.done()
    }
}
