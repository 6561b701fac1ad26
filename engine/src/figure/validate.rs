//! Validation: a parsed figure file checked and built into a [`Figure`].
//!
//! Sizes first (nothing runs over an oversized list), then every number
//! against its physical range ([`super::ranges`]), every name a joint is
//! referred by (poses, the arm's links, the fingers, the calibration grid)
//! against the joint list, the limits against each other, the palm's axes,
//! and every posture of the calibration grid against the joint limits. All
//! problems are collected, each located at its key (`file:line:col`).
//! Called by [`super::file`]'s loaders; [`valid_name`] is also the name rule
//! for states, shows and colours.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Vector3;

use super::calibration::{CalibrationAxis, CalibrationPlan};
use super::file::{CalibrationFile, FigureFile};
use super::kinematics::{self, ArmChain};
use super::{Figure, HandGeometry, HeadGeometry, Joint, JointId, Pose, ServoParams};
use crate::diag::{Checks, Diagnostics, YamlLocator};
use crate::yaml_path;

/// A name people give a joint, state or show: letters, digits and `_`,
/// starting with a letter, at most 64 characters (it goes into graphs,
/// logs and schemas unquoted).
pub fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    name.len() <= 64
        && chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn vec3(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

pub(super) fn build(
    path: &Path,
    file: FigureFile,
    loc: &YamlLocator,
) -> Result<Figure, Diagnostics> {
    use super::ranges::*;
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
    let mut pose_joints = BTreeMap::new();
    let mut hand_poses = BTreeMap::new();
    for (pose_name, values) in &file.poses {
        // A hand target on the catching plane: `{hand_x_m: X, hand_y_m: Y}`.
        if values.keys().any(|k| HAND_KEYS.contains(&k.as_str())) {
            match hand_pose(pose_name, values) {
                Ok(xy) => {
                    hand_poses.insert(pose_name.clone(), xy);
                }
                Err((key, msg)) => c.fail(yaml_path!["poses", pose_name, key], msg),
            }
            continue;
        }
        let mut pose = rest.clone();
        let mut named = Vec::new();
        for (joint_name, &v) in values {
            match by_name.get(joint_name) {
                None => c.fail(
                    yaml_path!["poses", pose_name, joint_name],
                    format!(
                        "pose `{pose_name}` names an unknown joint `{joint_name}`{}",
                        crate::diag::did_you_mean(joint_name, joints.iter().map(|j| &j.name))
                    ),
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
                    named.push((id, v));
                }
            }
        }
        poses.insert(pose_name.clone(), pose);
        pose_joints.insert(pose_name.clone(), named);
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
        patch: file
            .patch
            .map(|p| path.parent().unwrap_or_else(|| Path::new("")).join(p)),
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
        pose_joints,
        hand_poses,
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
    use super::ranges::*;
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

/// The keys of a hand-target pose.
const HAND_KEYS: [&str; 2] = ["hand_x_m", "hand_y_m"];

/// The hand target's range on the catching plane (m, world frame): in
/// front of the figure, within a wide reach either side.
pub const HAND_POSE_X_M: (f64, f64) = (0.0, 2.0);
pub const HAND_POSE_Y_M: (f64, f64) = (-1.5, 1.5);

/// A hand-target pose's point, or the key that is wrong and why.
fn hand_pose(name: &str, values: &BTreeMap<String, f64>) -> Result<[f64; 2], (String, String)> {
    if let Some(k) = values.keys().find(|k| !HAND_KEYS.contains(&k.as_str())) {
        return Err((
            k.clone(),
            format!(
                "pose `{name}` is a hand target (`hand_x_m`, `hand_y_m` on the catching plane) and names a joint `{k}` too: a pose is joint angles or a hand target"
            ),
        ));
    }
    let mut xy = [0.0; 2];
    for (i, (key, (lo, hi))) in HAND_KEYS
        .iter()
        .zip([HAND_POSE_X_M, HAND_POSE_Y_M])
        .enumerate()
    {
        let Some(&v) = values.get(*key) else {
            return Err((
                HAND_KEYS[1 - i].to_string(),
                format!("pose `{name}`: a hand target needs both `hand_x_m` and `hand_y_m`"),
            ));
        };
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            return Err((
                key.to_string(),
                format!("pose `{name}`: {key} must be from {lo} to {hi} m, got {v}"),
            ));
        }
        xy[i] = v;
    }
    Ok(xy)
}
