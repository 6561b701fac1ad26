//! The held ball: whether the figure believes its hand holds the ball, in
//! every state, and the `ball_dropped` event when it believes so and the
//! camera sees the ball leave.
//!
//! The belief starts when a throw's predicted catch time has come, the
//! fingers the tick asks for are closed (the left hand's fingers past half
//! their range) and no miss cue is set; it ends without a drop when the
//! fingers open (the figure's own throw opens them before the ball leaves
//! the palm, and a miss behaviour opens them to let go). While it lasts, a
//! drop is the ball of the active colours seen more than
//! [`DROP_FROM_PALM_M`] below the palm (where the last safe setpoints put
//! it, by the figure's forward kinematics):
//! `ball_dropped` is raised that tick and the belief ends. A ball out of
//! sight is not seen leaving (the arm swinging back to throw hides it), and
//! neither is one merely below the catching plane (the tracker's
//! `ball_below_plane` cue): the arm carries a held ball down and back on
//! its way to throw. A new throw in flight toward the
//! figure is that throw's ball, not the held one, and is not looked at.
//! Read by the script as `ball_in_hand()`. Called from the tick
//! (`mod.rs`): [`ShowRuntime::watch_drop`] with each observation,
//! [`ShowRuntime::update_held`] with the pose the tick built.

use nalgebra::Vector3;

use crate::figure::{JointGroup, Pose};

use super::ShowRuntime;

/// How far below the palm a ball seen has left the hand (m): a ball in
/// the hand is within about its radius of the palm's centre, but the palm
/// is where the setpoints put it, which the hydraulic arm reaches a little
/// later (0.3 m behind while it swings back to throw), the camera sees the
/// ball a frame or two late, and a replay of a take against an edited show
/// sees the ball where the take's arm carried it (0.4 m below where the
/// edited show holds the palm). A dropped ball falls this far in about
/// 0.3 s.
pub const DROP_FROM_PALM_M: f64 = 0.5;

/// The fraction of their range past which the fingers hold a ball.
const CLOSED_FRAC: f64 = 0.5;

impl ShowRuntime {
    /// With one observation's tracked ball (`seen`), the palm and whether
    /// a throw is in flight toward the figure: true when this is the held
    /// ball leaving the hand (the belief ends).
    pub(super) fn watch_drop(
        &mut self,
        seen: Option<Vector3<f64>>,
        palm_m: &Vector3<f64>,
        throw_in_flight: bool,
    ) -> bool {
        if !self.held {
            return false;
        }
        let away = seen
            .is_some_and(|b| b.iter().all(|v| v.is_finite()) && b.z < palm_m.z - DROP_FROM_PALM_M);
        let dropped = away && !throw_in_flight;
        if dropped {
            self.held = false;
        }
        dropped
    }

    /// After the tick's pose is built: the belief starts when the catch
    /// time has come with the fingers closed and no miss cue, and ends
    /// when the fingers open.
    pub(super) fn update_held(&mut self, pose: &Pose) {
        let closed = self.fingers_closed(pose);
        if self.held {
            self.held = closed;
            return;
        }
        let cue = self.cues.ball_below_plane || self.cues.ball_behind || self.cues.ball_lost;
        if closed && self.catch_time_raised && !cue && self.catch_armed {
            self.held = true;
            // One belief per throw: a hand opened and closed again (a
            // script's grip) does not make another ball.
            self.catch_armed = false;
        }
    }

    /// Whether the left hand's fingers, as asked for this tick, are closed.
    fn fingers_closed(&self, pose: &Pose) -> bool {
        let fig = &self.show.figure;
        let (mut sum, mut n) = (0.0, 0usize);
        for (i, j) in fig.joints.iter().enumerate() {
            if j.group == JointGroup::LeftFingers && j.max_rad > j.min_rad {
                let q = pose.rad.get(i).copied().unwrap_or(j.min_rad);
                sum += ((q - j.min_rad) / (j.max_rad - j.min_rad)).clamp(0.0, 1.0);
                n += 1;
            }
        }
        n > 0 && sum / n as f64 >= CLOSED_FRAC
    }

    /// Whether the figure believes its hand holds the ball now.
    pub fn ball_in_hand(&self) -> bool {
        self.held
    }
}
