//! The pose: the composition of the base pose, the IK's arm, the fingers,
//! the animation layers, the script's procedural joints and the gaze.
//!
//! Each tick, after the transitions and the state's `tick()`: the IK's
//! target follows the script's hand target at most at the figure's
//! `positioning_speed_mps` (a rate-limited step per tick, paper II-E); the
//! IK puts the arm there, twisting the torso (`torso_twist`) by the smallest
//! angle the script allows that brings the target within the arm's limits;
//! the fingers close by the script's fraction; the animation layers play
//! over it, the procedural joints hold their values, and the gaze moves the
//! eyes, neck and body where no animation plays. Positions in metres (world
//! frame), angles in radians. The result is the desired pose; the envelope
//! makes it safe, in the loop. The reach query is also asked by the script
//! bridge (`catch_reachable`) and the events (a throw's reachability).

use nalgebra::Vector3;

use crate::animation::Layer;
use crate::animation::gaze::GazeTarget;
use crate::figure::Pose;

use super::ShowRuntime;

impl ShowRuntime {
    /// The desired pose of this tick (before the envelope): base, IK arm,
    /// fingers, animations, procedural joints, gaze.
    pub(super) fn compose_pose(&mut self, now_s: f64, current: &Pose) -> Pose {
        let mut pose = self.base.clone();
        self.hand_cmd_m = self.hand_target.map(|t| {
            let from = self
                .hand_cmd_m
                .unwrap_or_else(|| self.show.figure.left_arm.forward(current).position_m);
            step_toward(
                &from,
                &t,
                self.show.figure.positioning_speed_mps * self.show.figure.control_period_s(),
            )
        });
        if let Some(t) = self.hand_cmd_m {
            let twist = self.twist_for(&t).unwrap_or(0.0);
            pose = self
                .show
                .calibration
                .model(self.show.ik)
                .pose_for(&turned(&t, -twist), &pose);
            if let Some(j) = self.twist_joint {
                pose.set(j, twist);
            }
        }
        let fig = &self.show.figure;
        for &f in &fig.hand.fingers {
            let j = fig.joint(f);
            pose.set(f, j.min_rad + (j.max_rad - j.min_rad) * self.fingers);
        }
        self.player.apply(now_s, &mut pose);
        for (name, &v) in &self.procedural {
            if let Some(j) = fig.joint_id(name) {
                pose.set(j, v);
            }
        }
        let busy = self.player.busy_layers();
        let target = match self.gaze_target {
            GazeTarget::User => self.guest_m,
            GazeTarget::Ball => self.ball_m.or(self
                .catch
                .map(|p| Vector3::new(p.x_m, p.y_m, self.show.calibration.plane_z_m))),
            GazeTarget::None => None,
        };
        if !busy.contains(&Layer::Head) && !busy.contains(&Layer::Eyes) {
            let body = self
                .show
                .states
                .get(&self.state)
                .is_some_and(|s| s.body_follows)
                && !busy.contains(&Layer::Body);
            self.gaze
                .apply(target, body, fig.control_period_s(), &mut pose);
        }
        pose
    }

    /// True if the IK can put the palm at `p` within the joint limits
    /// (twisting the torso as far as the script allows).
    pub(super) fn reachable(&self, p: &Vector3<f64>) -> bool {
        self.twist_for(p).is_some()
    }

    /// The smallest torso twist (at most the allowed one) that brings `p`
    /// within the arm's reach; `None` if none does. The IK was calibrated
    /// with the torso straight, so a twist of theta reaches what the arm
    /// reaches at `p` turned by -theta about the body's vertical axis.
    pub(super) fn twist_for(&self, p: &Vector3<f64>) -> Option<f64> {
        if let Some((q, allow, twist)) = self.reach_memo.get()
            && q == *p
            && allow == self.twist_allow_rad
        {
            return twist;
        }
        let twist = self.search_twist(p);
        self.reach_memo.set(Some((*p, self.twist_allow_rad, twist)));
        twist
    }

    /// [`Self::twist_for`] without the memo.
    fn search_twist(&self, p: &Vector3<f64>) -> Option<f64> {
        let model = self.show.calibration.model(self.show.ik);
        let fits = |theta: f64| model.within_limits(&self.show.figure, &turned(p, -theta));
        if fits(0.0) {
            return Some(0.0);
        }
        let joint_max = self.twist_joint.map_or(0.0, |j| {
            let lim = self.show.figure.joint(j);
            lim.max_rad.min(-lim.min_rad)
        });
        let steps = (self.twist_allow_rad.min(joint_max) / TWIST_STEP_RAD).floor() as usize;
        (1..=steps)
            .flat_map(|k| [k as f64 * TWIST_STEP_RAD, -(k as f64) * TWIST_STEP_RAD])
            .find(|&theta| fits(theta))
    }

    /// The catch point of a prediction, on the catching plane.
    pub(super) fn on_plane(&self, p: &crate::prediction::CatchPrediction) -> Vector3<f64> {
        Vector3::new(p.x_m, p.y_m, self.show.calibration.plane_z_m)
    }
}

/// A reach query (catch point, allowed twist) and its answer (the twist).
pub(super) type ReachMemo = (Vector3<f64>, f64, Option<f64>);

/// The torso-twist search's step.
const TWIST_STEP_RAD: f64 = 0.025;

/// `p` turned by `theta_rad` about the vertical axis through the figure's
/// root (the pelvis and torso turn about it).
fn turned(p: &Vector3<f64>, theta_rad: f64) -> Vector3<f64> {
    let (s, c) = theta_rad.sin_cos();
    Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
}

/// `from` moved toward `to` by at most `max_step_m`.
fn step_toward(from: &Vector3<f64>, to: &Vector3<f64>, max_step_m: f64) -> Vector3<f64> {
    let d = to - from;
    let n = d.norm();
    if n <= max_step_m || n == 0.0 {
        *to
    } else {
        from + d * (max_step_m / n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turning_a_point_keeps_its_height_and_distance() {
        let p = Vector3::new(0.5, 0.2, 1.7);
        let q = turned(&p, 0.3);
        assert!((q.z - p.z).abs() < 1e-12);
        assert!((q.xy().norm() - p.xy().norm()).abs() < 1e-12);
        assert!((turned(&q, -0.3) - p).norm() < 1e-12);
        // Positive is counter-clockwise seen from above: toward +y.
        assert!(turned(&Vector3::new(1.0, 0.0, 0.0), 0.1).y > 0.0);
    }

    #[test]
    fn a_step_toward_a_target_is_at_most_the_limit() {
        let from = Vector3::zeros();
        let to = Vector3::new(0.3, 0.4, 0.0);
        assert!((step_toward(&from, &to, 0.05).norm() - 0.05).abs() < 1e-12);
        assert_eq!(step_toward(&from, &to, 1.0), to);
    }
}
