//! The figure: Sky's joints, limits, poses and left-arm kinematics, as data.
//!
//! A figure file (`shows/figures/sky.yaml`) lists every degree of freedom by
//! name and group with its position limits (rad), maximum velocity (rad/s)
//! and acceleration (rad/s^2) and rest pose, plus the left arm's kinematic
//! chain and the hand's geometry. [`Figure::load`] reads and validates it;
//! every problem is a [`Diagnostic`] at `file:line:col`.
//!
//! Everything downstream indexes joints by [`JointId`] (the order of the
//! file) and carries joint vectors as [`Pose`] (radians).

pub mod kinematics;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::diag::{Checks, Diagnostic, Diagnostics, YamlLocator};
use crate::yaml_path;

pub use kinematics::{ArmChain, HandPose};

/// Errors from loading a figure file.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{0}")]
    Invalid(Diagnostics),
}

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
    pub poses: BTreeMap<String, Pose>,
    pub left_arm: ArmChain,
    pub hand: HandGeometry,
    pub head: HeadGeometry,
    pub catch_plane_z_m: f64,
    pub ik: IkKind,
    pub calibration: CalibrationPlan,
    by_name: BTreeMap<String, JointId>,
}

/// Which inverse kinematics the engine uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum IkKind {
    /// The paper's single linear model per joint.
    Linear,
    /// Locally weighted linear models.
    #[default]
    Local,
}

/// One axis of the calibration grid.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationAxis {
    pub name: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    pub joints: Vec<(JointId, f64)>,
}

/// The predetermined calibration trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationPlan {
    pub pose: Pose,
    pub settle_s: f64,
    pub measure_s: f64,
    pub axes: Vec<CalibrationAxis>,
}

impl CalibrationPlan {
    /// Every posture of the grid, in a serpentine order (each step moves
    /// one axis by one step).
    pub fn postures(&self) -> Vec<Pose> {
        let mut out = Vec::new();
        let mut index = vec![0usize; self.axes.len()];
        let total: usize = self.axes.iter().map(|a| a.steps).product();
        let mut forward = vec![true; self.axes.len()];
        for n in 0..total {
            let mut pose = self.pose.clone();
            for (a, &i) in self.axes.iter().zip(&index) {
                let value = a.from + (a.to - a.from) * i as f64 / (a.steps - 1) as f64;
                for &(j, d) in &a.joints {
                    pose.set(j, pose.get(j) + value * d);
                }
            }
            out.push(pose);
            if n + 1 == total {
                break;
            }
            // Advance the first axis; at its end turn back and step the next.
            let mut k = 0;
            loop {
                let a = &self.axes[k];
                if forward[k] && index[k] + 1 < a.steps {
                    index[k] += 1;
                    break;
                }
                if !forward[k] && index[k] > 0 {
                    index[k] -= 1;
                    break;
                }
                forward[k] = !forward[k];
                k += 1;
            }
        }
        out
    }
}

impl Figure {
    /// Reads and validates a figure file.
    pub fn load(path: &Path) -> Result<Figure, FigureError> {
        let text = read(path)?;
        Figure::from_str(path, &text)
    }

    /// Parses and validates figure text; `path` is used in diagnostics.
    pub fn from_str(path: &Path, text: &str) -> Result<Figure, FigureError> {
        let loc = YamlLocator::new(path, text);
        let file = parse(path, text, &loc)?;
        build(path, file, &loc).map_err(FigureError::Invalid)
    }

    /// Reads a figure file saved while `running` drives the figure (a hot
    /// reload). Its limits may change; its joints may not: the same names,
    /// and the control rate, as the running figure (a joint added, removed
    /// or renamed is refused, located, with the advice to restart). The
    /// joints come back in the running figure's order, whatever order the
    /// file lists them in: everything downstream matches them by name.
    pub fn load_matching(path: &Path, running: &Figure) -> Result<Figure, FigureError> {
        let text = read(path)?;
        Figure::from_str_matching(path, &text, running)
    }

    /// [`Figure::load_matching`] on text already read.
    pub fn from_str_matching(
        path: &Path,
        text: &str,
        running: &Figure,
    ) -> Result<Figure, FigureError> {
        let loc = YamlLocator::new(path, text);
        let fresh = build(path, parse(path, text, &loc)?, &loc).map_err(FigureError::Invalid)?;
        let mut d = Diagnostics::default();
        let restart =
            "the joints of a running figure cannot change: restart skyshow to use this figure file";
        for (i, j) in fresh.joints.iter().enumerate() {
            if running.joint_id(&j.name).is_none() {
                d.push(loc.error(
                    yaml_path!["joints", i, "name"],
                    format!("joint `{}` is not in the running figure; {restart}", j.name),
                ));
            }
        }
        for j in &running.joints {
            if fresh.joint_id(&j.name).is_none() {
                d.push(loc.error(
                    yaml_path!["joints"],
                    format!(
                        "joint `{}` of the running figure is missing; {restart}",
                        j.name
                    ),
                ));
            }
        }
        if fresh.control_rate_hz != running.control_rate_hz {
            d.push(loc.error(
                yaml_path!["control_rate_hz"],
                format!(
                    "the control rate cannot change while the loop runs ({} Hz running, {} Hz here): restart skyshow to use it",
                    running.control_rate_hz, fresh.control_rate_hz
                ),
            ));
        }
        if !d.is_empty() {
            return Err(FigureError::Invalid(d));
        }
        if fresh
            .joints
            .iter()
            .zip(&running.joints)
            .all(|(a, b)| a.name == b.name)
        {
            return Ok(fresh);
        }
        // Put the joints in the running order, then build again: every id
        // (links, fingers, poses, the calibration grid) follows by name.
        let mut file = parse(path, text, &loc)?;
        file.joints
            .sort_by_key(|j| running.joint_id(&j.name).map_or(usize::MAX, |id| id.0));
        build(path, file, &loc).map_err(FigureError::Invalid)
    }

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

/// A name people give a joint, state or show: letters, digits and `_`,
/// starting with a letter, at most 64 characters (it goes into graphs,
/// logs and schemas unquoted).
pub fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    name.len() <= 64
        && chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Reads a figure file (a regular file, at most the YAML size cap).
fn read(path: &Path) -> Result<String, FigureError> {
    crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
        FigureError::Invalid(Diagnostics(vec![Diagnostic::file_error(
            path,
            format!("cannot read figure file: {e}"),
        )]))
    })
}

/// Parses figure text, refusing NaN and infinity anywhere.
fn parse(path: &Path, text: &str, loc: &YamlLocator) -> Result<FigureFile, FigureError> {
    let _ = loc;
    crate::diag::parse_yaml(path, text).map_err(FigureError::Invalid)
}

// ---------------------------------------------------------------------------
// The file format. `JsonSchema` gives editors autocompletion.

/// A figure file.
#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FigureFile {
    pub name: String,
    #[serde(default)]
    pub model: String,
    pub base_height_m: f64,
    pub control_rate_hz: f64,
    pub servo: ServoFile,
    pub hand_speed_max_mps: f64,
    /// The palm's top speed when the IK moves it to a target.
    pub positioning_speed_mps: f64,
    pub joints: Vec<JointFile>,
    #[serde(default)]
    pub poses: BTreeMap<String, BTreeMap<String, f64>>,
    pub left_arm: ArmFile,
    pub hand: HandFile,
    pub head: HeadFile,
    pub catch_plane_z_m: f64,
    #[serde(default)]
    pub ik: IkKind,
    pub calibration: CalibrationFile,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// The named pose the axes are added to.
    pub pose: String,
    pub settle_s: f64,
    pub measure_s: f64,
    pub axes: Vec<CalibrationAxisFile>,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationAxisFile {
    pub name: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    /// Joint offsets (rad) per unit of the axis.
    pub joints: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServoFile {
    pub inner_rate_hz: f64,
    pub lag_s: f64,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointFile {
    pub name: String,
    pub group: JointGroup,
    #[serde(default)]
    pub actuator: Actuator,
    pub min_rad: f64,
    pub max_rad: f64,
    pub max_velocity_rad_s: f64,
    pub max_accel_rad_s2: f64,
    pub rest_rad: f64,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    pub root_m: [f64; 3],
    pub links: Vec<LinkFile>,
    pub palm_m: [f64; 3],
    pub palm_normal: [f64; 3],
    pub palm_width_axis: [f64; 3],
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkFile {
    pub joint: String,
    pub offset_m: [f64; 3],
    pub axis: [f64; 3],
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HandFile {
    pub palm_size_m: f64,
    pub rim_m: f64,
    pub fingers: Vec<String>,
    pub grip_fraction: f64,
    pub block_fraction: f64,
    pub rim_height_m: f64,
    pub bounce_speed_mps: f64,
    pub restitution: f64,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HeadFile {
    pub neck_m: [f64; 3],
    pub eyes_m: [f64; 3],
}

/// The physical ranges a figure file's numbers must lie in: wide enough
/// for any human-sized animatronic figure, narrow enough that a typo (a
/// missing decimal point, a sign) is caught before it drives a joint.
pub mod ranges {
    /// Joint limits and rest values: two turns either way (rad).
    pub const JOINT_RAD: f64 = 4.0 * std::f64::consts::PI;
    /// Joint velocity (rad/s).
    pub const VELOCITY_RAD_S: f64 = 50.0;
    /// Joint acceleration (rad/s^2).
    pub const ACCEL_RAD_S2: f64 = 5000.0;
    /// The control loop's rate: whole ticks per second.
    pub const CONTROL_RATE_HZ: (f64, f64) = (1.0, 200.0);
    /// The valve loops' rate (Hz).
    pub const INNER_RATE_HZ: f64 = 100_000.0;
    /// The valve loop's time constant (s).
    pub const LAG_S: f64 = 1.0;
    /// The palm's speed cap and positioning speed (m/s).
    pub const HAND_SPEED_MPS: f64 = 20.0;
    /// Positions of the figure's points in the world frame (m).
    pub const POSITION_M: f64 = 5.0;
    /// A link's offset from the previous joint (m).
    pub const LINK_M: f64 = 2.0;
    /// The base's height (m).
    pub const BASE_HEIGHT_M: f64 = 5.0;
    /// Sizes of the palm and its rim (m).
    pub const PALM_M: f64 = 0.5;
    /// A ball's bounce speed threshold (m/s).
    pub const BOUNCE_MPS: f64 = 20.0;
    /// Calibration: settle and measure times (s), offsets per unit (rad).
    pub const CALIBRATION_S: f64 = 60.0;
    pub const AXIS_VALUE: f64 = 100.0;
    /// Counts.
    pub const JOINTS: usize = 256;
    pub const POSES: usize = 64;
    pub const LINKS: usize = 16;
    pub const FINGERS: usize = 16;
    pub const AXES: usize = 8;
    pub const AXIS_STEPS: usize = 100;
    /// Postures in the whole calibration grid.
    pub const POSTURES: usize = 20_000;
}

fn vec3(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

fn build(path: &Path, file: FigureFile, loc: &YamlLocator) -> Result<Figure, Diagnostics> {
    use ranges::*;
    let mut c = Checks::new(loc);
    c.positive(
        yaml_path!["base_height_m"],
        file.base_height_m,
        BASE_HEIGHT_M,
        "m",
    );
    let (lo_hz, hi_hz) = CONTROL_RATE_HZ;
    if !(file.control_rate_hz >= lo_hz
        && file.control_rate_hz <= hi_hz
        && file.control_rate_hz.fract() == 0.0)
    {
        c.fail(
            yaml_path!["control_rate_hz"],
            format!(
                "control_rate_hz must be a whole number of ticks per second from {lo_hz} to {hi_hz} (the loop's deadlines are 1/rate s apart), got {}",
                file.control_rate_hz
            ),
        );
    }
    c.range(
        yaml_path!["servo", "inner_rate_hz"],
        file.servo.inner_rate_hz,
        file.control_rate_hz.max(1.0),
        INNER_RATE_HZ,
        "Hz (at least the control rate)",
    );
    c.positive(yaml_path!["servo", "lag_s"], file.servo.lag_s, LAG_S, "s");
    c.positive(
        yaml_path!["hand_speed_max_mps"],
        file.hand_speed_max_mps,
        HAND_SPEED_MPS,
        "m/s",
    );
    c.positive(
        yaml_path!["positioning_speed_mps"],
        file.positioning_speed_mps,
        HAND_SPEED_MPS,
        "m/s",
    );
    c.range(
        yaml_path!["catch_plane_z_m"],
        file.catch_plane_z_m,
        0.0,
        POSITION_M,
        "m",
    );
    c.count(yaml_path!["joints"], file.joints.len(), JOINTS, "joints");
    c.count(yaml_path!["poses"], file.poses.len(), POSES, "poses");
    c.count(
        yaml_path!["left_arm", "links"],
        file.left_arm.links.len(),
        LINKS,
        "links",
    );
    c.count(
        yaml_path!["hand", "fingers"],
        file.hand.fingers.len(),
        FINGERS,
        "fingers",
    );
    if file.joints.is_empty() {
        c.fail(yaml_path!["joints"], "a figure needs at least one joint");
    }
    if !c.diags.is_empty() {
        // Sizes first: nothing below runs over an oversized list.
        return Err(c.diags);
    }

    let mut by_name = BTreeMap::new();
    let mut joints = Vec::with_capacity(file.joints.len());
    for (i, j) in file.joints.iter().enumerate() {
        if by_name.insert(j.name.clone(), JointId(i)).is_some() {
            c.fail(
                yaml_path!["joints", i, "name"],
                format!("joint `{}` is listed twice", j.name),
            );
        }
        if !valid_name(&j.name) {
            c.fail(
                yaml_path!["joints", i, "name"],
                format!(
                    "joint name `{}`: use letters, digits and `_` (at most 64, starting with a letter)",
                    j.name
                ),
            );
        }
        for (key, v) in [
            ("min_rad", j.min_rad),
            ("max_rad", j.max_rad),
            ("rest_rad", j.rest_rad),
        ] {
            c.range(
                yaml_path!["joints", i, key],
                v,
                -JOINT_RAD,
                JOINT_RAD,
                "rad",
            );
        }
        c.positive(
            yaml_path!["joints", i, "max_velocity_rad_s"],
            j.max_velocity_rad_s,
            VELOCITY_RAD_S,
            "rad/s",
        );
        c.positive(
            yaml_path!["joints", i, "max_accel_rad_s2"],
            j.max_accel_rad_s2,
            ACCEL_RAD_S2,
            "rad/s^2",
        );
        if j.min_rad >= j.max_rad {
            c.fail(
                yaml_path!["joints", i, "max_rad"],
                format!(
                    "joint `{}`: max_rad ({}) must be greater than min_rad ({})",
                    j.name, j.max_rad, j.min_rad
                ),
            );
        } else if !(j.min_rad..=j.max_rad).contains(&j.rest_rad) {
            c.fail(
                yaml_path!["joints", i, "rest_rad"],
                format!(
                    "joint `{}`: rest_rad ({}) is outside its limits [{}, {}]",
                    j.name, j.rest_rad, j.min_rad, j.max_rad
                ),
            );
        }
        joints.push(Joint {
            name: j.name.clone(),
            group: j.group,
            actuator: j.actuator,
            min_rad: j.min_rad,
            max_rad: j.max_rad,
            max_velocity_rad_s: j.max_velocity_rad_s,
            max_accel_rad_s2: j.max_accel_rad_s2,
            rest_rad: j.rest_rad,
        });
    }

    let rest = Pose {
        rad: joints.iter().map(|j| j.rest_rad).collect(),
    };
    let mut poses = BTreeMap::new();
    for (pose_name, values) in &file.poses {
        let mut pose = rest.clone();
        for (joint_name, &v) in values {
            match by_name.get(joint_name) {
                None => c.fail(
                    yaml_path!["poses", pose_name, joint_name],
                    format!("pose `{pose_name}` names an unknown joint `{joint_name}`"),
                ),
                Some(&id) => {
                    let j = &joints[id.0];
                    if !(v.is_finite() && (j.min_rad..=j.max_rad).contains(&v)) {
                        c.fail(
                            yaml_path!["poses", pose_name, joint_name],
                            format!(
                                "pose `{pose_name}`: {joint_name} = {v} is outside its limits [{}, {}]",
                                j.min_rad, j.max_rad
                            ),
                        );
                    }
                    pose.set(id, v);
                }
            }
        }
        poses.insert(pose_name.clone(), pose);
    }

    let mut links = Vec::with_capacity(file.left_arm.links.len());
    for (i, l) in file.left_arm.links.iter().enumerate() {
        let Some(&id) = by_name.get(&l.joint) else {
            c.fail(
                yaml_path!["left_arm", "links", i, "joint"],
                format!("link {i} names an unknown joint `{}`", l.joint),
            );
            continue;
        };
        c.vector(
            yaml_path!["left_arm", "links", i, "offset_m"],
            &l.offset_m,
            LINK_M,
            "m",
        );
        let axis = vec3(l.axis);
        if !(axis.norm() > 1e-9 && axis.iter().all(|v| v.is_finite() && v.abs() <= 1e3)) {
            c.fail(
                yaml_path!["left_arm", "links", i, "axis"],
                "a link's axis must be a non-zero vector".to_string(),
            );
            continue;
        }
        if links.iter().any(|k: &kinematics::Link| k.joint == id) {
            c.fail(
                yaml_path!["left_arm", "links", i, "joint"],
                format!("joint `{}` is in the arm's chain twice", l.joint),
            );
            continue;
        }
        links.push(kinematics::Link {
            joint: id,
            offset_m: vec3(l.offset_m),
            axis: axis.normalize(),
        });
    }
    c.vector(
        yaml_path!["left_arm", "root_m"],
        &file.left_arm.root_m,
        POSITION_M,
        "m",
    );
    c.vector(
        yaml_path!["left_arm", "palm_m"],
        &file.left_arm.palm_m,
        PALM_M,
        "m",
    );
    c.vector(
        yaml_path!["head", "neck_m"],
        &file.head.neck_m,
        POSITION_M,
        "m",
    );
    c.vector(
        yaml_path!["head", "eyes_m"],
        &file.head.eyes_m,
        POSITION_M,
        "m",
    );
    let normal = vec3(file.left_arm.palm_normal);
    let width = vec3(file.left_arm.palm_width_axis);
    let usable = |v: &Vector3<f64>| (1e-9..=1e3).contains(&v.norm());
    if !(usable(&normal) && usable(&width))
        || normal.normalize().dot(&width.normalize()).abs() > 1e-6
    {
        c.fail(
            yaml_path!["left_arm", "palm_width_axis"],
            "palm_normal and palm_width_axis must be non-zero and perpendicular".to_string(),
        );
    }

    if file.left_arm.links.is_empty() {
        c.fail(
            yaml_path!["left_arm", "links"],
            "the arm needs at least one link (its chain of joints, shoulder to wrist)",
        );
    }
    let mut fingers = Vec::new();
    for (i, name) in file.hand.fingers.iter().enumerate() {
        match by_name.get(name) {
            Some(&id) if fingers.contains(&id) => c.fail(
                yaml_path!["hand", "fingers", i],
                format!("finger joint `{name}` is listed twice"),
            ),
            Some(&id) => fingers.push(id),
            None => c.fail(
                yaml_path!["hand", "fingers", i],
                format!("hand names an unknown finger joint `{name}`"),
            ),
        }
    }
    if file.hand.fingers.is_empty() {
        c.fail(
            yaml_path!["hand", "fingers"],
            "the hand needs at least one finger".to_string(),
        );
    }
    c.positive(
        yaml_path!["hand", "palm_size_m"],
        file.hand.palm_size_m,
        PALM_M,
        "m",
    );
    c.positive(
        yaml_path!["hand", "bounce_speed_mps"],
        file.hand.bounce_speed_mps,
        BOUNCE_MPS,
        "m/s",
    );
    c.range(
        yaml_path!["hand", "rim_m"],
        file.hand.rim_m,
        0.0,
        PALM_M,
        "m",
    );
    if !(file.hand.grip_fraction > 0.0 && file.hand.grip_fraction <= 1.0) {
        c.fail(
            yaml_path!["hand", "grip_fraction"],
            format!(
                "grip_fraction must be in (0, 1], got {}",
                file.hand.grip_fraction
            ),
        );
    }
    if !(file.hand.block_fraction > file.hand.grip_fraction && file.hand.block_fraction <= 1.0) {
        c.fail(
            yaml_path!["hand", "block_fraction"],
            "block_fraction must be above grip_fraction and at most 1".to_string(),
        );
    }
    c.positive(
        yaml_path!["hand", "rim_height_m"],
        file.hand.rim_height_m,
        PALM_M,
        "m",
    );
    if !(0.0..=1.0).contains(&file.hand.restitution) {
        c.fail(
            yaml_path!["hand", "restitution"],
            "restitution must be in [0, 1]".to_string(),
        );
    }
    let calibration = build_calibration(&mut c, &file.calibration, &poses, &by_name, &joints);
    if !c.diags.is_empty() {
        return Err(c.diags);
    }

    Ok(Figure {
        ik: file.ik,
        calibration,
        name: file.name,
        model: file.model,
        source: path.to_path_buf(),
        base_height_m: file.base_height_m,
        control_rate_hz: file.control_rate_hz,
        servo: ServoParams {
            inner_rate_hz: file.servo.inner_rate_hz,
            lag_s: file.servo.lag_s,
        },
        hand_speed_max_mps: file.hand_speed_max_mps,
        positioning_speed_mps: file.positioning_speed_mps,
        poses,
        left_arm: ArmChain {
            root_m: vec3(file.left_arm.root_m),
            links,
            palm_m: vec3(file.left_arm.palm_m),
            palm_normal: normal.normalize(),
            palm_width_axis: width.normalize(),
        },
        hand: HandGeometry {
            palm_size_m: file.hand.palm_size_m,
            rim_m: file.hand.rim_m,
            fingers,
            grip_fraction: file.hand.grip_fraction,
            block_fraction: file.hand.block_fraction,
            rim_height_m: file.hand.rim_height_m,
            bounce_speed_mps: file.hand.bounce_speed_mps,
            restitution: file.hand.restitution,
        },
        head: HeadGeometry {
            neck_m: vec3(file.head.neck_m),
            eyes_m: vec3(file.head.eyes_m),
        },
        catch_plane_z_m: file.catch_plane_z_m,
        joints,
        by_name,
    })
}

fn build_calibration(
    c: &mut Checks,
    f: &CalibrationFile,
    poses: &BTreeMap<String, Pose>,
    by_name: &BTreeMap<String, JointId>,
    joints: &[Joint],
) -> CalibrationPlan {
    let rest = Pose {
        rad: joints.iter().map(|j| j.rest_rad).collect(),
    };
    let pose = match poses.get(&f.pose) {
        Some(p) => p.clone(),
        None => {
            c.fail(
                yaml_path!["calibration", "pose"],
                format!(
                    "calibration pose `{}` is not among the figure's poses",
                    f.pose
                ),
            );
            rest
        }
    };
    use ranges::*;
    c.positive(
        yaml_path!["calibration", "settle_s"],
        f.settle_s,
        CALIBRATION_S,
        "s",
    );
    c.positive(
        yaml_path!["calibration", "measure_s"],
        f.measure_s,
        CALIBRATION_S,
        "s",
    );
    c.count(
        yaml_path!["calibration", "axes"],
        f.axes.len(),
        AXES,
        "axes",
    );
    let mut axes = Vec::new();
    let mut postures: usize = 1;
    for (i, a) in f.axes.iter().enumerate().take(AXES) {
        if !(2..=AXIS_STEPS).contains(&a.steps) {
            c.fail(
                yaml_path!["calibration", "axes", i, "steps"],
                format!(
                    "calibration axis `{}` needs from 2 to {AXIS_STEPS} steps, got {}",
                    a.name, a.steps
                ),
            );
        }
        postures = postures.saturating_mul(a.steps.clamp(2, AXIS_STEPS));
        for (key, v) in [("from", a.from), ("to", a.to)] {
            c.range(
                yaml_path!["calibration", "axes", i, key],
                v,
                -AXIS_VALUE,
                AXIS_VALUE,
                "",
            );
        }
        for (name, &d) in &a.joints {
            c.range(
                yaml_path!["calibration", "axes", i, "joints", name],
                d,
                -JOINT_RAD,
                JOINT_RAD,
                "rad per unit",
            );
        }
        let mut offsets = Vec::new();
        for (name, &d) in &a.joints {
            match by_name.get(name) {
                Some(&id) => offsets.push((id, d)),
                None => c.fail(
                    yaml_path!["calibration", "axes", i, "joints", name],
                    format!(
                        "calibration axis `{}` names an unknown joint `{name}`",
                        a.name
                    ),
                ),
            }
        }
        axes.push(CalibrationAxis {
            name: a.name.clone(),
            from: a.from,
            to: a.to,
            steps: a.steps.max(2),
            joints: offsets,
        });
    }
    if postures > POSTURES {
        c.fail(
            yaml_path!["calibration", "axes"],
            format!(
                "the calibration grid has {postures} postures, more than the {POSTURES} a calibration run may take"
            ),
        );
    }
    let plan = CalibrationPlan {
        pose,
        settle_s: f.settle_s,
        measure_s: f.measure_s,
        axes,
    };
    if c.diags.is_empty() {
        // Every posture must be inside the joint limits.
        for p in plan.postures() {
            if let Some((j, joint)) = joints
                .iter()
                .enumerate()
                .find(|(i, j)| p.rad[*i] < j.min_rad - 1e-9 || p.rad[*i] > j.max_rad + 1e-9)
            {
                c.fail(
                    yaml_path!["calibration", "axes"],
                    format!(
                        "the calibration grid puts {} at {:.3} rad, outside its limits [{}, {}]",
                        joint.name, p.rad[j], joint.min_rad, joint.max_rad
                    ),
                );
                break;
            }
        }
    }
    plan
}

/// The shipped figure, for unit tests across the crate.
#[cfg(test)]
pub(crate) fn test_figure() -> std::sync::Arc<Figure> {
    std::sync::Arc::new(
        Figure::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/figures/sky.yaml"))
            .expect("the shipped figure loads"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sky_text() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/shows/figures/sky.yaml"
        ))
        .unwrap()
    }

    #[test]
    fn sky_has_39_joints_in_the_papers_groups() {
        let f = Figure::from_str(Path::new("sky.yaml"), &sky_text()).unwrap();
        assert_eq!(f.dof(), 39);
        assert_eq!(f.group(JointGroup::LeftArm).count(), 7);
        assert_eq!(f.group(JointGroup::LeftFingers).count(), 5);
        let hydraulic = f
            .joints
            .iter()
            .filter(|j| j.actuator == Actuator::Hydraulic)
            .count();
        assert_eq!(hydraulic, 38);
        assert_eq!(f.base_height_m, 0.6);
        assert!(f.pose("ready").is_some());
    }

    #[test]
    fn inverted_limits_are_reported_at_the_key() {
        let text = sky_text().replacen(
            "min_rad: -0.70, max_rad: 2.60",
            "min_rad: 2.70, max_rad: 2.60",
            1,
        );
        let err = Figure::from_str(Path::new("sky.yaml"), &text).unwrap_err();
        let msg = err.to_string();
        let line = text
            .lines()
            .position(|l| l.contains("min_rad: 2.70"))
            .unwrap()
            + 1;
        assert!(msg.starts_with(&format!("sky.yaml:{line}:")), "{msg}");
        assert!(
            msg.contains("max_rad (2.6) must be greater than min_rad (2.7)"),
            "{msg}"
        );
    }

    #[test]
    fn unknown_joint_in_a_pose_is_named() {
        let text = sky_text().replacen("    l_elbow_flex: 1.05", "    l_elbo_flex: 1.05", 1);
        let err = Figure::from_str(Path::new("sky.yaml"), &text)
            .unwrap_err()
            .to_string();
        let line = text
            .lines()
            .position(|l| l.contains("l_elbo_flex"))
            .unwrap()
            + 1;
        assert_eq!(
            err,
            format!("sky.yaml:{line}:5: error: pose `ready` names an unknown joint `l_elbo_flex`")
        );
    }

    #[test]
    fn unknown_fields_and_syntax_errors_have_positions() {
        let text = sky_text().replacen("base_height_m: 0.60", "base_hieght_m: 0.60", 1);
        let err = Figure::from_str(Path::new("sky.yaml"), &text)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `base_hieght_m`"), "{err}");
        assert!(err.starts_with("sky.yaml:"), "{err}");
        let err = Figure::from_str(Path::new("sky.yaml"), "name: Sky\n  model: x\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "sky.yaml:2:8: error: mapping values are not allowed in this context"
        );
    }
}
