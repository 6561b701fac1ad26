//! The figure's model: joints, their groups and limits, poses, the hand and
//! head geometry, and the validated [`Figure`] that holds them.
//!
//! Units: positions and sizes in metres, angles in radians, velocities in
//! rad/s, accelerations in rad/s^2, rates in Hz. A [`Figure`] is built only
//! by [`super::validate`] from a parsed file ([`super::file`]); everything
//! downstream (IK, show, animation, envelope, output, simulator) reads it and
//! indexes its joints by [`JointId`].

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::calibration::{CalibrationPlan, IkKind};
use super::kinematics::ArmChain;

/// Index of a joint in the figure's joint list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct JointId(pub usize);

/// The body part a joint belongs to. Animation layers blend by group.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum JointGroup {
    LeftArm,
    LeftFingers,
    RightArm,
    RightFingers,
    Pelvis,
    Torso,
    Shoulders,
    Neck,
    Eyes,
    Face,
}

/// What drives a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Actuator {
    #[default]
    Hydraulic,
    Electric,
}

/// One degree of freedom.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub group: JointGroup,
    pub actuator: Actuator,
    pub min_rad: f64,
    pub max_rad: f64,
    pub max_velocity_rad_s: f64,
    pub max_accel_rad_s2: f64,
    pub rest_rad: f64,
}

impl Joint {
    /// `value` clamped into the joint's position limits.
    pub fn clamp(&self, value_rad: f64) -> f64 {
        value_rad.clamp(self.min_rad, self.max_rad)
    }
}

/// A value for every joint of a figure, in radians, in the figure's order.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub rad: Vec<f64>,
}

impl Pose {
    pub fn get(&self, j: JointId) -> f64 {
        self.rad[j.0]
    }
    pub fn set(&mut self, j: JointId, value_rad: f64) {
        self.rad[j.0] = value_rad;
    }
    pub fn len(&self) -> usize {
        self.rad.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rad.is_empty()
    }
}

/// The valve controllers' model parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoParams {
    pub inner_rate_hz: f64,
    pub lag_s: f64,
}

/// The catching hand.
#[derive(Debug, Clone, PartialEq)]
pub struct HandGeometry {
    pub palm_size_m: f64,
    pub rim_m: f64,
    pub fingers: Vec<JointId>,
    pub grip_fraction: f64,
    pub block_fraction: f64,
    /// Height of the foam rim above the palm: a ball resting against it
    /// holds sideways pulls up to tan(acos((r - h) / r)) times the palm's
    /// push (r the ball's radius).
    pub rim_height_m: f64,
    pub bounce_speed_mps: f64,
    pub restitution: f64,
}

/// Where the head is, for gaze.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadGeometry {
    pub neck_m: Vector3<f64>,
    pub eyes_m: Vector3<f64>,
}

/// A validated figure.
#[derive(Debug, Clone)]
pub struct Figure {
    pub name: String,
    pub model: String,
    pub source: PathBuf,
    pub base_height_m: f64,
    pub control_rate_hz: f64,
    pub servo: ServoParams,
    pub hand_speed_max_mps: f64,
    /// The palm's top speed when the IK moves it to a target (the paper's
    /// figure: about 1.5 m/s, II-A); animations are limited only by the
    /// joints and `hand_speed_max_mps`.
    pub positioning_speed_mps: f64,
    pub joints: Vec<Joint>,
    /// The named joint poses (joints not listed at rest).
    pub poses: BTreeMap<String, Pose>,
    /// The joints each named joint pose lists, with their angles.
    pub pose_joints: BTreeMap<String, Vec<(JointId, f64)>>,
    /// The named hand targets on the catching plane (x, y in metres,
    /// world frame): `{hand_x_m, hand_y_m}` in the file's `poses:`.
    pub hand_poses: BTreeMap<String, [f64; 2]>,
    pub left_arm: ArmChain,
    pub hand: HandGeometry,
    pub head: HeadGeometry,
    pub catch_plane_z_m: f64,
    pub ik: IkKind,
    pub calibration: CalibrationPlan,
    /// The DMX patch the figure file names, relative to the working folder.
    pub patch: Option<PathBuf>,
    pub(super) by_name: BTreeMap<String, JointId>,
}

impl Figure {
    /// The joint called `name`.
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.by_name.get(name).copied()
    }

    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Every joint at its rest value.
    pub fn rest_pose(&self) -> Pose {
        Pose {
            rad: self.joints.iter().map(|j| j.rest_rad).collect(),
        }
    }

    /// A named pose from the file.
    pub fn pose(&self, name: &str) -> Option<&Pose> {
        self.poses.get(name)
    }

    /// Every pose name, joint poses and hand targets (for messages).
    pub fn pose_names(&self) -> Vec<String> {
        self.poses
            .keys()
            .chain(self.hand_poses.keys())
            .cloned()
            .collect()
    }

    /// The control period in seconds (1/30 s for Sky).
    pub fn control_period_s(&self) -> f64 {
        1.0 / self.control_rate_hz
    }

    /// Joints of one group, in file order.
    pub fn group(&self, group: JointGroup) -> impl Iterator<Item = JointId> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.group == group)
            .map(|(i, _)| JointId(i))
    }

    /// The path of the figure file that ships with skyshow.
    pub fn default_path() -> PathBuf {
        PathBuf::from("shows/figures/sky.yaml")
    }
}
