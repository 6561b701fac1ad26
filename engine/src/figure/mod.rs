//! The figure: Sky's joints, limits, poses and left-arm kinematics, as data.
//!
//! A figure file (`shows/figures/sky.yaml`) lists every degree of freedom by
//! name and group with its position limits (rad), maximum velocity (rad/s)
//! and acceleration (rad/s^2) and rest pose, plus the left arm's kinematic
//! chain and the hand's geometry. [`Figure::load`] reads and validates it;
//! every problem is a [`Diagnostic`](crate::diag::Diagnostic) at
//! `file:line:col`.
//!
//! Everything downstream indexes joints by [`JointId`] (the order of the
//! file) and carries joint vectors as [`Pose`] (radians).
//!
//! Files: [`model`] (the validated [`Figure`] and its parts), [`file`] (the
//! YAML format and loading), [`validate`] (the checks that build a
//! [`Figure`] from a file), [`ranges`] (the physical ranges numbers must lie
//! in), [`kinematics`] (the left arm's forward kinematics and Jacobian),
//! [`calibration`] (what the file says of the IK: the choice of model and
//! the calibration grid, which `crate::ik` reads from here).

pub mod calibration;
pub mod file;
pub mod kinematics;
pub mod model;
pub mod ranges;
pub mod urdf;
pub mod validate;

use crate::diag::Diagnostics;

pub use file::{
    ArmFile, CalibrationAxisFile, CalibrationFile, FigureFile, HandFile, HeadFile, JointFile,
    LinkFile, ServoFile,
};
pub use kinematics::{ArmChain, HandPose};
pub use model::{
    Actuator, Figure, HandGeometry, HeadGeometry, Joint, JointGroup, JointId, Pose, ServoParams,
};
pub use validate::valid_name;

/// The IK's choice of model, named in the figure file (`ik:`) and in a
/// show (`show/file.rs`).
pub use calibration::{CalibrationAxis, CalibrationPlan, IkKind};

/// Errors from loading a figure file.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{0}")]
    Invalid(Diagnostics),
}

/// The shipped figure, for unit tests across the crate.
#[cfg(test)]
pub(crate) fn test_figure() -> std::sync::Arc<Figure> {
    std::sync::Arc::new(
        Figure::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/figures/sky.yaml"),
        )
        .expect("the shipped figure loads"),
    )
}

#[cfg(test)]
mod tests {
    use std::path::Path;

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
            format!(
                "sky.yaml:{line}:5: error: pose `ready` names an unknown joint `l_elbo_flex`; did you mean `l_elbow_flex`?"
            )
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
