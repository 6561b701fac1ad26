//! Gaze: eyes fast, head low-passed, body lazier (paper II-G-1).
//!
//! For a target point (the guest's head, the ball, or none), the eyes' only
//! degree of freedom, `eye_pan`, goes to the remaining yaw at its top speed
//! (the envelope limits it); the neck's turn and nod follow the target
//! through a first-order low-pass filter; the pelvis turns through a much
//! lower one, and only while `body` is allowed (while waiting).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::figure::{Figure, JointId, Pose};

/// What the figure looks at.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum GazeTarget {
    #[default]
    User,
    Ball,
    None,
}

/// Low-pass time constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeConfig {
    pub head_tau_s: f64,
    pub body_tau_s: f64,
}

impl Default for GazeConfig {
    fn default() -> Self {
        GazeConfig {
            head_tau_s: 0.35,
            body_tau_s: 2.0,
        }
    }
}

/// The gaze's filter state.
#[derive(Debug, Clone)]
pub struct Gaze {
    pub config: GazeConfig,
    eye: Option<JointId>,
    turn: Option<JointId>,
    nod: Option<JointId>,
    pelvis: Option<JointId>,
    head_yaw: f64,
    head_pitch: f64,
    body_yaw: f64,
    eyes_m: Vector3<f64>,
}

impl Gaze {
    pub fn new(figure: &Figure, config: GazeConfig) -> Gaze {
        Gaze {
            config,
            eye: figure.joint_id("eye_pan"),
            turn: figure.joint_id("neck_turn"),
            nod: figure.joint_id("neck_nod"),
            pelvis: figure.joint_id("pelvis_turn"),
            head_yaw: 0.0,
            head_pitch: 0.0,
            body_yaw: 0.0,
            eyes_m: figure.head.eyes_m,
        }
    }

    /// Snaps the head straight at `target` (the gaze reset at a throw's
    /// start, paper II-G-1).
    pub fn reset_to(&mut self, target: &Vector3<f64>) {
        let (yaw, pitch) = self.angles(target);
        self.head_yaw = yaw - self.body_yaw;
        self.head_pitch = pitch;
    }

    fn angles(&self, target: &Vector3<f64>) -> (f64, f64) {
        let d = target - self.eyes_m;
        let yaw = d.y.atan2(d.x);
        // Positive nod looks down.
        let pitch = (-d.z).atan2(d.x.hypot(d.y));
        (yaw, pitch)
    }

    /// One tick of `dt_s` toward `target`; writes eyes, neck and (with
    /// `body`) pelvis into `pose`.
    pub fn apply(&mut self, target: Option<Vector3<f64>>, body: bool, dt_s: f64, pose: &mut Pose) {
        let Some(t) = target else { return };
        let (yaw, pitch) = self.angles(&t);
        if body {
            let a = dt_s / (self.config.body_tau_s + dt_s);
            self.body_yaw += (yaw * 0.6 - self.body_yaw) * a;
        }
        let a = dt_s / (self.config.head_tau_s + dt_s);
        self.head_yaw += (yaw - self.body_yaw - self.head_yaw) * a;
        self.head_pitch += (pitch - self.head_pitch) * a;
        let eye = yaw - self.body_yaw - self.head_yaw;
        let set = |pose: &mut Pose, j: Option<JointId>, v: f64| {
            if let Some(j) = j {
                pose.set(j, v);
            }
        };
        set(pose, self.pelvis, self.body_yaw);
        set(pose, self.turn, self.head_yaw);
        set(pose, self.nod, self.head_pitch);
        set(pose, self.eye, eye);
    }
}
