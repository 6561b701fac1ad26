//! The safety envelope: the only way a setpoint reaches the figure.
//!
//! Everything upstream (shows, scripts, animations, the IK) produces a
//! desired [`Pose`] each control tick; [`Envelope::apply`] turns it into one
//! the figure can follow safely, and the output stage accepts nothing else
//! (it takes a [`SafePose`], which only this module can make). Per joint
//! and per tick it:
//!
//! 1. replaces a non-finite value (NaN, infinity) by the last safe one,
//! 2. clamps the target into the joint's position limits,
//! 3. picks the velocity closest to the one asked for that respects the
//!    velocity limit, the acceleration limit (so a velocity can only change
//!    by `max_accel * dt` per tick) and the braking distance to the limits
//!    (so the joint can always stop before a hard stop),
//! 4. scales the arm's velocities down if the palm would move faster than
//!    `hand_speed_max_mps`.
//!
//! Every intervention is counted per joint ([`ClampCounts`]). Rate: the
//! figure's control rate (30 Hz); `dt` is its period.
//!
//! The limits can change while the figure moves (a figure file saved during
//! a run): [`Envelope::adopt`] takes the new limits from the next tick on,
//! for a figure whose joints are the running one's, in the same order (the
//! reload maps them by name). A joint that is then faster than its new
//! velocity limit slows down at its acceleration limit; one that is outside
//! its new position limits comes back inside at its velocity limit. Neither
//! ever jumps.

use std::sync::Arc;

use crate::figure::{Figure, JointId, Pose};

/// Why the envelope refused new limits.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvelopeError {
    #[error(
        "the new figure's joints are not the running figure's (joint {index}: `{running}` running, `{new}` new): the joints of a running figure cannot change"
    )]
    JointsChanged {
        index: usize,
        running: String,
        new: String,
    },
    #[error("the new figure has {new} joints, the running one {running}")]
    JointCount { running: usize, new: usize },
    #[error(
        "the new figure's control rate ({new_hz} Hz) is not the running loop's ({running_hz} Hz)"
    )]
    Rate { running_hz: f64, new_hz: f64 },
}

/// One limit that a figure change moved, for the console.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitChange {
    pub joint: String,
    pub what: &'static str,
    pub from: f64,
    pub to: f64,
}

impl std::fmt::Display for LimitChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {} {} -> {}",
            self.joint, self.what, self.from, self.to
        )
    }
}

/// A pose that has passed through the envelope. Only [`Envelope`] builds
/// one, so nothing can reach the output without passing it.
#[derive(Debug, Clone, PartialEq)]
pub struct SafePose(Pose);

impl SafePose {
    pub fn pose(&self) -> &Pose {
        &self.0
    }
}

/// How often each kind of limit stepped in, per joint.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ClampCounts {
    pub non_finite: Vec<u64>,
    pub position: Vec<u64>,
    pub velocity: Vec<u64>,
    pub acceleration: Vec<u64>,
    /// Ticks on which the palm's speed was capped (for the whole arm).
    pub hand_speed: u64,
}

impl ClampCounts {
    fn new(n: usize) -> Self {
        ClampCounts {
            non_finite: vec![0; n],
            position: vec![0; n],
            velocity: vec![0; n],
            acceleration: vec![0; n],
            hand_speed: 0,
        }
    }

    /// All interventions of all kinds.
    pub fn total(&self) -> u64 {
        let sum = |v: &Vec<u64>| v.iter().sum::<u64>();
        sum(&self.non_finite)
            + sum(&self.position)
            + sum(&self.velocity)
            + sum(&self.acceleration)
            + self.hand_speed
    }
}

/// The envelope's state: the last safe pose and velocity.
#[derive(Debug, Clone)]
pub struct Envelope {
    dt_s: f64,
    min_rad: Vec<f64>,
    max_rad: Vec<f64>,
    vmax_rad_s: Vec<f64>,
    amax_rad_s2: Vec<f64>,
    pos_rad: Vec<f64>,
    vel_rad_s: Vec<f64>,
    figure: Arc<Figure>,
    arm: Vec<JointId>,
    counts: ClampCounts,
}

/// The limits that differ between two figures with the same joints.
pub fn limit_changes(old: &Figure, new: &Figure) -> Vec<LimitChange> {
    let mut changes = Vec::new();
    for (a, b) in old.joints.iter().zip(&new.joints) {
        for (what, from, to) in [
            ("min_rad", a.min_rad, b.min_rad),
            ("max_rad", a.max_rad, b.max_rad),
            (
                "max_velocity_rad_s",
                a.max_velocity_rad_s,
                b.max_velocity_rad_s,
            ),
            ("max_accel_rad_s2", a.max_accel_rad_s2, b.max_accel_rad_s2),
            ("rest_rad", a.rest_rad, b.rest_rad),
        ] {
            if from != to {
                changes.push(LimitChange {
                    joint: a.name.clone(),
                    what,
                    from,
                    to,
                });
            }
        }
    }
    if old.hand_speed_max_mps != new.hand_speed_max_mps {
        changes.push(LimitChange {
            joint: "palm".into(),
            what: "hand_speed_max_mps",
            from: old.hand_speed_max_mps,
            to: new.hand_speed_max_mps,
        });
    }
    changes
}

/// Fraction of `hand_speed_max_mps` the envelope aims at, so that the
/// figure's own lag and the curvature of the path stay under the limit.
const HAND_SPEED_MARGIN: f64 = 0.95;

impl Envelope {
    /// An envelope that starts with the figure standing still at `start`.
    pub fn new(figure: Arc<Figure>, start: &Pose) -> Envelope {
        let n = figure.dof();
        let pos_rad = start
            .rad
            .iter()
            .zip(&figure.joints)
            .map(|(&q, j)| {
                if q.is_finite() {
                    j.clamp(q)
                } else {
                    j.rest_rad
                }
            })
            .collect();
        Envelope {
            dt_s: figure.control_period_s(),
            min_rad: figure.joints.iter().map(|j| j.min_rad).collect(),
            max_rad: figure.joints.iter().map(|j| j.max_rad).collect(),
            vmax_rad_s: figure.joints.iter().map(|j| j.max_velocity_rad_s).collect(),
            amax_rad_s2: figure.joints.iter().map(|j| j.max_accel_rad_s2).collect(),
            pos_rad,
            vel_rad_s: vec![0.0; n],
            arm: figure.left_arm.joints().collect(),
            figure,
            counts: ClampCounts::new(n),
        }
    }

    /// An envelope that takes over from another's last state: the pose it
    /// let through and the joints' velocities (the watchdog, easing the
    /// figure to rest from where the stalled loop left it).
    pub fn resume(figure: Arc<Figure>, pose: &Pose, vel_rad_s: &[f64]) -> Envelope {
        let mut e = Envelope::new(figure, pose);
        for (v, &w) in e.vel_rad_s.iter_mut().zip(vel_rad_s) {
            *v = if w.is_finite() { w } else { 0.0 };
        }
        e
    }

    /// An upper bound on the time to ease every joint to rest from where it
    /// is (a full stop, then the way back at the joint's limits), plus a
    /// second; at most a minute.
    pub fn rest_time_bound_ns(&self) -> u64 {
        let mut worst_s: f64 = 0.0;
        for (i, j) in self.figure.joints.iter().enumerate() {
            let v = self.vel_rad_s[i];
            let a = self.amax_rad_s2[i];
            let stop_s = v.abs() / a;
            let stop_m = v * v / (2.0 * a);
            let d = (self.pos_rad[i] - j.rest_rad).abs() + stop_m;
            let vmax = self.vmax_rad_s[i];
            let travel_s = d / vmax + 2.0 * vmax / a;
            worst_s = worst_s.max(stop_s + travel_s);
        }
        ((worst_s + 1.0).min(60.0) * 1e9) as u64
    }

    /// The joint furthest from its rest value, if any is more than a
    /// milliradian away, and how far.
    pub fn furthest_from_rest(&self) -> Option<(String, f64)> {
        self.figure
            .joints
            .iter()
            .zip(&self.pos_rad)
            .map(|(j, q)| (j.name.clone(), (q - j.rest_rad).abs()))
            .filter(|(_, d)| *d > 1e-3)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Takes `figure`'s limits from the next tick on (a figure file
    /// reloaded during a run). Its joints must be the running figure's, in
    /// the same order; the pose and velocity carry over. Returns the limits
    /// that changed.
    pub fn adopt(&mut self, figure: Arc<Figure>) -> Result<Vec<LimitChange>, EnvelopeError> {
        let old = &self.figure;
        if figure.dof() != old.dof() {
            return Err(EnvelopeError::JointCount {
                running: old.dof(),
                new: figure.dof(),
            });
        }
        if let Some((index, (a, b))) = old
            .joints
            .iter()
            .zip(&figure.joints)
            .enumerate()
            .find(|(_, (a, b))| a.name != b.name)
        {
            return Err(EnvelopeError::JointsChanged {
                index,
                running: a.name.clone(),
                new: b.name.clone(),
            });
        }
        if figure.control_rate_hz != old.control_rate_hz {
            return Err(EnvelopeError::Rate {
                running_hz: old.control_rate_hz,
                new_hz: figure.control_rate_hz,
            });
        }
        let changes = limit_changes(old, &figure);
        self.min_rad = figure.joints.iter().map(|j| j.min_rad).collect();
        self.max_rad = figure.joints.iter().map(|j| j.max_rad).collect();
        self.vmax_rad_s = figure.joints.iter().map(|j| j.max_velocity_rad_s).collect();
        self.amax_rad_s2 = figure.joints.iter().map(|j| j.max_accel_rad_s2).collect();
        self.arm = figure.left_arm.joints().collect();
        self.figure = figure;
        Ok(changes)
    }

    /// The figure whose limits are in force.
    pub fn figure(&self) -> &Arc<Figure> {
        &self.figure
    }

    /// The last safe pose.
    pub fn current(&self) -> SafePose {
        SafePose(Pose {
            rad: self.pos_rad.clone(),
        })
    }

    /// The last safe velocities (rad/s).
    pub fn velocity(&self) -> &[f64] {
        &self.vel_rad_s
    }

    pub fn counts(&self) -> &ClampCounts {
        &self.counts
    }

    /// One tick: the safe pose closest to `desired`.
    pub fn apply(&mut self, desired: &Pose) -> SafePose {
        let n = self.pos_rad.len();
        let dt = self.dt_s;
        let mut lo = vec![0.0; n];
        let mut hi = vec![0.0; n];
        let mut vel = vec![0.0; n];
        for i in 0..n {
            let mut target = desired.rad.get(i).copied().unwrap_or(self.pos_rad[i]);
            if !target.is_finite() {
                self.counts.non_finite[i] += 1;
                target = self.pos_rad[i];
            }
            let clamped = target.clamp(self.min_rad[i], self.max_rad[i]);
            if clamped != target {
                self.counts.position[i] += 1;
            }
            (lo[i], hi[i]) = self.velocity_bounds(i);
            let wanted = (clamped - self.pos_rad[i]) / dt;
            let v = wanted.clamp(lo[i], hi[i]);
            if v != wanted {
                if wanted.abs() > self.vmax_rad_s[i] && v.abs() >= self.vmax_rad_s[i] - 1e-12 {
                    self.counts.velocity[i] += 1;
                } else {
                    self.counts.acceleration[i] += 1;
                }
            }
            vel[i] = v;
        }
        self.cap_hand_speed(&mut vel, &lo, &hi);
        for (i, v) in vel.iter().enumerate() {
            // Inside the limits; a joint left outside by tightened limits
            // (a reload) moves back in at its speed, never in a jump.
            let q = (self.pos_rad[i] + v * dt).clamp(
                self.min_rad[i].min(self.pos_rad[i]),
                self.max_rad[i].max(self.pos_rad[i]),
            );
            self.vel_rad_s[i] = (q - self.pos_rad[i]) / dt;
            self.pos_rad[i] = q;
        }
        self.current()
    }

    /// The velocities joint `i` may take this tick: within the velocity
    /// limit, one tick's acceleration from the last velocity, and slow
    /// enough to stop before either position limit.
    fn velocity_bounds(&self, i: usize) -> (f64, f64) {
        let dt = self.dt_s;
        let a = self.amax_rad_s2[i];
        let vmax = self.vmax_rad_s[i];
        let v0 = self.vel_rad_s[i];
        let q = self.pos_rad[i];
        // Braking: v <= sqrt(2 a d) - a dt keeps a stop possible within the
        // remaining distance d, tick after tick (see docs/ARCHITECTURE.md).
        // Within one tick's deceleration of the limit (d <= a dt^2) that
        // bound is 0; the joint may still creep onto the limit in one tick
        // (v = d / dt), from which it stops within the acceleration limit,
        // so a joint can reach a rest value that lies on its limit.
        let brake = |d: f64| {
            let d = d.max(0.0);
            let v = ((2.0 * a * d).sqrt() - a * dt).max(0.0);
            if d <= a * dt * dt { v.max(d / dt) } else { v }
        };
        let upper = vmax.min(v0 + a * dt).min(brake(self.max_rad[i] - q));
        let lower = (-vmax).max(v0 - a * dt).max(-brake(q - self.min_rad[i]));
        if lower <= upper {
            (lower, upper)
        } else {
            // Faster than the limits now allow (they were lowered by a
            // reload): brake as hard as allowed.
            let v = if v0 > 0.0 {
                (v0 - a * dt).max(0.0)
            } else {
                (v0 + a * dt).min(0.0)
            };
            (v, v)
        }
    }

    /// Scales the arm's velocities so the palm stays under the speed cap.
    fn cap_hand_speed(&mut self, vel: &mut [f64], lo: &[f64], hi: &[f64]) {
        let cap_mps = self.figure.hand_speed_max_mps * HAND_SPEED_MARGIN;
        let chain = &self.figure.left_arm;
        let mut capped = false;
        for _ in 0..6 {
            // The palm's speed at the start, middle and end of this tick's
            // motion: the joint-space line bends in Cartesian space.
            let mut speed: f64 = 0.0;
            for f in [0.0, 0.5, 1.0] {
                let mut at = Pose {
                    rad: self.pos_rad.clone(),
                };
                for &j in &self.arm {
                    at.rad[j.0] += f * vel[j.0] * self.dt_s;
                }
                let jac = chain.jacobian(&at);
                let mut palm = nalgebra::Vector3::zeros();
                for (k, &j) in self.arm.iter().enumerate() {
                    palm += jac.column(k) * vel[j.0];
                }
                speed = speed.max(palm.norm());
            }
            if speed <= cap_mps {
                break;
            }
            capped = true;
            let scale = cap_mps / speed;
            for &j in &self.arm {
                vel[j.0] = (vel[j.0] * scale).clamp(lo[j.0], hi[j.0]);
            }
        }
        if capped {
            self.counts.hand_speed += 1;
        }
    }

    /// Eases every joint toward `target` as fast as the limits allow: the
    /// e-stop's path to the rest pose. Returns true when all joints are
    /// within `tolerance_rad` of the target and still.
    pub fn ease_toward(&mut self, target: &Pose) -> (SafePose, bool) {
        let n = self.pos_rad.len();
        let mut goal = target.clone();
        for i in 0..n {
            // Aim where a trapezoidal stop lands on the target: ask for the
            // largest speed from which the joint can still brake in time.
            let d = target.rad[i] - self.pos_rad[i];
            let a = self.amax_rad_s2[i];
            let v = ((2.0 * a * d.abs()).sqrt() - a * self.dt_s)
                .max(0.0)
                .min(self.vmax_rad_s[i]);
            // The last small steps: half a tick's acceleration at a time,
            // so the joint creeps in instead of stalling short.
            let creep = 0.5 * a * self.dt_s * self.dt_s;
            let step = (v * self.dt_s).max(creep).min(d.abs());
            goal.rad[i] = self.pos_rad[i] + step * d.signum();
        }
        let safe = self.apply(&goal);
        let settled = (0..n).all(|i| {
            (self.pos_rad[i] - target.rad[i]).abs() < 1e-3 && self.vel_rad_s[i].abs() < 1e-2
        });
        (safe, settled)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn sky() -> Arc<Figure> {
        crate::figure::test_figure()
    }

    #[test]
    fn nan_holds_the_joint_and_is_counted() {
        let f = sky();
        let rest = f.rest_pose();
        let mut env = Envelope::new(f.clone(), &rest);
        let mut bad = rest.clone();
        bad.rad[3] = f64::NAN;
        bad.rad[4] = f64::INFINITY;
        let out = env.apply(&bad);
        assert_eq!(out.pose().rad[3], rest.rad[3]);
        assert_eq!(out.pose().rad[4], rest.rad[4]);
        assert_eq!(env.counts().non_finite[3], 1);
        assert_eq!(env.counts().non_finite[4], 1);
    }

    #[test]
    fn a_jump_becomes_a_ramp_within_limits() {
        let f = sky();
        let rest = f.rest_pose();
        let mut env = Envelope::new(f.clone(), &rest);
        let j = f.joint_id("neck_turn").unwrap();
        let mut target = rest.clone();
        target.set(j, 1.0);
        let dt = f.control_period_s();
        let mut last = rest.get(j);
        let mut last_v = 0.0;
        for _ in 0..60 {
            let q = env.apply(&target).pose().get(j);
            let v = (q - last) / dt;
            assert!(v.abs() <= f.joint(j).max_velocity_rad_s + 1e-9);
            assert!(((v - last_v) / dt).abs() <= f.joint(j).max_accel_rad_s2 + 1e-6);
            last = q;
            last_v = v;
        }
        assert!((last - 1.0).abs() < 1e-6, "{last}");
        assert!(env.counts().acceleration[j.0] > 0);
    }

    /// `f` with one joint's limits changed.
    fn edited(f: &Figure, joint: &str, edit: impl Fn(&mut crate::figure::Joint)) -> Arc<Figure> {
        let mut g = f.clone();
        edit(&mut g.joints[f.joint_id(joint).unwrap().0]);
        Arc::new(g)
    }

    #[test]
    fn a_lowered_position_limit_brings_the_joint_back_at_its_speed() {
        let f = sky();
        let j = f.joint_id("l_forearm_roll").unwrap();
        let mut start = f.rest_pose();
        start.set(j, 1.33);
        let mut env = Envelope::new(f.clone(), &start);
        let g = edited(&f, "l_forearm_roll", |j| j.max_rad = 0.90);
        let changes = env.adopt(g.clone()).unwrap();
        assert_eq!(changes.len(), 1);
        assert_eq!(changes[0].to_string(), "l_forearm_roll max_rad 1.4 -> 0.9");
        let (dt, jl) = (g.control_period_s(), g.joint(j).clone());
        let (mut last, mut last_v) = (1.33, 0.0);
        let mut ticks_outside = 0;
        for _ in 0..60 {
            let q = env.apply(&start).pose().get(j);
            let v = (q - last) / dt;
            assert!(v.abs() <= jl.max_velocity_rad_s + 1e-9, "{v} rad/s");
            assert!((v - last_v).abs() / dt <= jl.max_accel_rad_s2 + 1e-6);
            if last > 0.90 + 1e-9 {
                assert!(q < last, "moves only inward while outside: {last} -> {q}");
            } else {
                assert!(q <= 0.90 + 1e-9, "once inside it stays inside: {q}");
            }
            if q > 0.90 + 1e-9 {
                ticks_outside += 1;
            }
            (last, last_v) = (q, v);
        }
        // 0.43 rad at 4 rad/s and 40 rad/s^2: about 0.2 s.
        assert!(ticks_outside <= 8, "{ticks_outside} ticks outside");
        // It settles on the new limit.
        assert!((last - 0.90).abs() < 1e-9, "{last}");
    }

    #[test]
    fn a_lowered_velocity_limit_slows_the_joint_at_its_acceleration() {
        let f = sky();
        let j = f.joint_id("l_elbow_flex").unwrap();
        let mut env = Envelope::new(f.clone(), &f.rest_pose());
        let mut far = f.rest_pose();
        far.set(j, 2.2);
        for _ in 0..8 {
            env.apply(&far);
        }
        let v0 = env.velocity()[j.0];
        assert!(v0 > 4.9, "at speed first: {v0}");
        let g = edited(&f, "l_elbow_flex", |j| j.max_velocity_rad_s = 1.0);
        env.adopt(g.clone()).unwrap();
        let (dt, a) = (g.control_period_s(), g.joint(j).max_accel_rad_s2);
        let mut last_v = v0;
        let mut fast_ticks = 0;
        for _ in 0..30 {
            env.apply(&far);
            let v = env.velocity()[j.0];
            assert!((v - last_v).abs() <= a * dt + 1e-9, "a step in speed");
            if v > 1.0 + 1e-9 {
                fast_ticks += 1;
                assert!(v < last_v, "slowing down: {last_v} -> {v}");
            }
            last_v = v;
        }
        // (5 - 1) rad/s at 60 rad/s^2 is 0.067 s: two or three ticks.
        assert!(fast_ticks <= 3, "{fast_ticks}");
    }

    #[test]
    fn new_limits_for_other_joints_are_refused() {
        let f = sky();
        let mut env = Envelope::new(f.clone(), &f.rest_pose());
        let mut g = (*f).clone();
        g.joints.swap(0, 12);
        let e = env.adopt(Arc::new(g)).unwrap_err();
        assert!(
            matches!(e, EnvelopeError::JointsChanged { index: 0, .. }),
            "{e}"
        );
        let mut g = (*f).clone();
        g.joints.pop();
        assert!(env.adopt(Arc::new(g)).is_err());
        // The running limits stay in force.
        assert!(Arc::ptr_eq(env.figure(), &f));
    }

    #[test]
    fn a_joint_whose_rest_is_on_its_limit_reaches_rest() {
        // Before: it stopped a dt^2 / 2 short of the limit (0.011 rad for
        // the shrugs), so an e-stop after a shrug never reached rest.
        let f = sky();
        let j = f.joint_id("l_shrug").unwrap();
        assert_eq!(f.joint(j).rest_rad, f.joint(j).min_rad);
        let mut start = f.rest_pose();
        start.set(j, 0.35);
        let mut env = Envelope::new(f.clone(), &start);
        let rest = f.rest_pose();
        let settled = (0..60).any(|_| env.ease_toward(&rest).1);
        assert!(settled, "{}", env.current().pose().get(j));
        assert_eq!(env.current().pose().get(j), 0.0);
    }

    #[test]
    fn ease_toward_rest_settles() {
        let f = sky();
        let mut start = f.rest_pose();
        start.set(f.joint_id("l_elbow_flex").unwrap(), 2.0);
        let mut env = Envelope::new(f.clone(), &start);
        let rest = f.rest_pose();
        let mut ticks = 0;
        loop {
            let (_, done) = env.ease_toward(&rest);
            ticks += 1;
            if done || ticks > 100 {
                break;
            }
        }
        assert!(ticks <= 30, "took {ticks} ticks");
    }
}
