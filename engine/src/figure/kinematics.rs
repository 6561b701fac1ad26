//! Forward kinematics of the left arm: joint angles to the palm's pose.
//!
//! The chain is data (from the figure file): from a root point on the body,
//! each link translates by `offset_m` in its parent's frame and then rotates
//! by its joint's angle about `axis`. The palm's centre sits at `palm_m` in
//! the last frame. Used by the simulator (where the hand is), the safety
//! envelope (how fast the hand would move) and, later, calibration.
//!
//! The engine itself never needs this model to catch: its inverse kinematics
//! is learned from camera observations (paper II-E-1).

use nalgebra::{Matrix3xX, Rotation3, Unit, Vector3};

use super::{JointId, Pose};

/// One revolute link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub joint: JointId,
    pub offset_m: Vector3<f64>,
    pub axis: Vector3<f64>,
}

/// The left arm's chain, from the body's root to the palm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmChain {
    pub root_m: Vector3<f64>,
    pub links: Vec<Link>,
    pub palm_m: Vector3<f64>,
    pub palm_normal: Vector3<f64>,
    pub palm_width_axis: Vector3<f64>,
}

/// Where the palm is and which way it faces, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPose {
    /// The palm's centre, metres.
    pub position_m: Vector3<f64>,
    /// Unit vector out of the palm (the side a ball lands on).
    pub normal: Vector3<f64>,
    /// Unit vector across the palm.
    pub width_axis: Vector3<f64>,
}

impl HandPose {
    /// The third in-plane axis (along the fingers).
    pub fn length_axis(&self) -> Vector3<f64> {
        self.normal.cross(&self.width_axis)
    }
}

impl ArmChain {
    /// The palm's pose for the joint angles in `pose`.
    pub fn forward(&self, pose: &Pose) -> HandPose {
        let (position_m, rotation) = self.walk(pose, |_, _, _| {});
        HandPose {
            position_m,
            normal: rotation * self.palm_normal,
            width_axis: rotation * self.palm_width_axis,
        }
    }

    /// The palm position's Jacobian: column k is d(palm)/d(angle of link k),
    /// in metres per radian.
    pub fn jacobian(&self, pose: &Pose) -> Matrix3xX<f64> {
        let mut origins = Vec::with_capacity(self.links.len());
        let (tip, _) = self.walk(pose, |_, origin, axis| origins.push((origin, axis)));
        let mut jac = Matrix3xX::zeros(self.links.len());
        for (k, (origin, axis)) in origins.into_iter().enumerate() {
            jac.set_column(k, &axis.cross(&(tip - origin)));
        }
        jac
    }

    /// The palm's velocity (m/s) for joint velocities `qdot_rad_s` (a full
    /// joint vector, as a [`Pose`] of rates).
    pub fn palm_velocity(&self, pose: &Pose, qdot_rad_s: &Pose) -> Vector3<f64> {
        let jac = self.jacobian(pose);
        let mut v = Vector3::zeros();
        for (k, link) in self.links.iter().enumerate() {
            v += jac.column(k) * qdot_rad_s.get(link.joint);
        }
        v
    }

    /// Where each link's joint sits in the world, root first (for drawing
    /// the arm: the elbow and wrist are among them).
    pub fn link_origins(&self, pose: &Pose) -> Vec<Vector3<f64>> {
        let mut origins = Vec::with_capacity(self.links.len());
        self.walk(pose, |_, origin, _| origins.push(origin));
        origins
    }

    /// The joints of the chain, root first.
    pub fn joints(&self) -> impl Iterator<Item = JointId> + '_ {
        self.links.iter().map(|l| l.joint)
    }

    /// Walks the chain, calling `visit(k, joint origin, world axis)` for each
    /// link; returns the palm's position and the last frame's rotation.
    fn walk(
        &self,
        pose: &Pose,
        mut visit: impl FnMut(usize, Vector3<f64>, Vector3<f64>),
    ) -> (Vector3<f64>, Rotation3<f64>) {
        let mut position = self.root_m;
        let mut rotation = Rotation3::identity();
        for (k, link) in self.links.iter().enumerate() {
            position += rotation * link.offset_m;
            let axis_world = rotation * link.axis;
            visit(k, position, axis_world);
            let angle = pose.get(link.joint);
            rotation *= Rotation3::from_axis_angle(&Unit::new_unchecked(link.axis), angle);
        }
        (position + rotation * self.palm_m, rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figure::Figure;

    fn sky() -> Figure {
        (*crate::figure::test_figure()).clone()
    }

    #[test]
    fn hanging_arm_points_down_from_the_shoulder() {
        let f = sky();
        let mut pose = f.rest_pose();
        for j in f.left_arm.joints().collect::<Vec<_>>() {
            pose.set(j, 0.0);
        }
        let hand = f.left_arm.forward(&pose);
        // Shoulder at (0, 0.19, 1.98); upper arm 0.30, forearm 0.26, palm 0.08.
        assert!((hand.position_m - Vector3::new(0.0, 0.19, 1.98 - 0.64)).norm() < 1e-12);
        assert!((hand.normal - Vector3::x()).norm() < 1e-12);
    }

    #[test]
    fn ready_pose_holds_the_palm_up_in_front() {
        let f = sky();
        let hand = f.left_arm.forward(f.pose("ready").unwrap());
        assert!(hand.position_m.x > 0.35, "{:?}", hand.position_m);
        assert!(hand.normal.z > 0.9, "{:?}", hand.normal);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let f = sky();
        let pose = f.pose("ready").unwrap().clone();
        let jac = f.left_arm.jacobian(&pose);
        for (k, link) in f.left_arm.links.iter().enumerate() {
            let h = 1e-6;
            let mut p = pose.clone();
            p.set(link.joint, pose.get(link.joint) + h);
            let d = (f.left_arm.forward(&p).position_m - f.left_arm.forward(&pose).position_m) / h;
            assert!((d - jac.column(k)).norm() < 1e-5, "link {k}");
        }
    }
}
