//! The hydraulic figure: 30 Hz joint setpoints in, joint motion out.
//!
//! Each joint has a valve loop running at the figure's inner rate (1 kHz for
//! the A100, paper II-A). The loop interpolates linearly from the previous
//! setpoint to the newest over one control period, as playback controllers
//! do, and tracks that reference with a first-order lag (`servo.lag_s`)
//! whose velocity and acceleration saturate at the joint's limits. Hard
//! stops at the position limits halt the joint.
//!
//! Inputs: [`ServoBank::command`] once per control tick. Output: joint
//! positions and velocities after each [`ServoBank::step`].

use crate::figure::{Figure, Pose};

/// Every joint's valve loop.
#[derive(Debug, Clone)]
pub struct ServoBank {
    pos_rad: Vec<f64>,
    vel_rad_s: Vec<f64>,
    /// The reference moves from `from_rad` to `to_rad` over one period.
    from_rad: Vec<f64>,
    to_rad: Vec<f64>,
    since_command_s: f64,
    period_s: f64,
    lag_s: f64,
    min_rad: Vec<f64>,
    max_rad: Vec<f64>,
    vmax_rad_s: Vec<f64>,
    amax_rad_s2: Vec<f64>,
}

impl ServoBank {
    /// All joints at rest, at `start`.
    pub fn new(figure: &Figure, start: &Pose) -> ServoBank {
        ServoBank {
            pos_rad: start.rad.clone(),
            vel_rad_s: vec![0.0; figure.dof()],
            from_rad: start.rad.clone(),
            to_rad: start.rad.clone(),
            since_command_s: 0.0,
            period_s: figure.control_period_s(),
            lag_s: figure.servo.lag_s,
            min_rad: figure.joints.iter().map(|j| j.min_rad).collect(),
            max_rad: figure.joints.iter().map(|j| j.max_rad).collect(),
            vmax_rad_s: figure.joints.iter().map(|j| j.max_velocity_rad_s).collect(),
            amax_rad_s2: figure.joints.iter().map(|j| j.max_accel_rad_s2).collect(),
        }
    }

    /// A new setpoint for every joint. Non-finite values hold the joint: the
    /// valve controller has its own sanity check, below the envelope's.
    pub fn command(&mut self, setpoint: &Pose) {
        for i in 0..self.pos_rad.len() {
            self.from_rad[i] = self.reference(i);
            let target = setpoint.rad[i];
            if target.is_finite() {
                self.to_rad[i] = target.clamp(self.min_rad[i], self.max_rad[i]);
            } else {
                self.to_rad[i] = self.from_rad[i];
            }
        }
        self.since_command_s = 0.0;
    }

    fn reference(&self, i: usize) -> f64 {
        let f = (self.since_command_s / self.period_s).min(1.0);
        self.from_rad[i] + (self.to_rad[i] - self.from_rad[i]) * f
    }

    /// Advances every valve loop by `dt_s`.
    pub fn step(&mut self, dt_s: f64) {
        self.since_command_s += dt_s;
        for i in 0..self.pos_rad.len() {
            let reference = self.reference(i);
            let vmax = self.vmax_rad_s[i];
            let amax = self.amax_rad_s2[i];
            let v_des = ((reference - self.pos_rad[i]) / self.lag_s).clamp(-vmax, vmax);
            let dv = (v_des - self.vel_rad_s[i]).clamp(-amax * dt_s, amax * dt_s);
            self.vel_rad_s[i] += dv;
            self.pos_rad[i] += self.vel_rad_s[i] * dt_s;
            if self.pos_rad[i] <= self.min_rad[i] {
                self.pos_rad[i] = self.min_rad[i];
                self.vel_rad_s[i] = self.vel_rad_s[i].max(0.0);
            } else if self.pos_rad[i] >= self.max_rad[i] {
                self.pos_rad[i] = self.max_rad[i];
                self.vel_rad_s[i] = self.vel_rad_s[i].min(0.0);
            }
        }
    }

    /// Joint positions now.
    pub fn positions(&self) -> Pose {
        Pose {
            rad: self.pos_rad.clone(),
        }
    }

    /// Joint velocities now.
    pub fn velocities(&self) -> Pose {
        Pose {
            rad: self.vel_rad_s.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sky() -> Figure {
        (*crate::figure::test_figure()).clone()
    }

    #[test]
    fn a_step_is_reached_at_no_more_than_the_velocity_limit() {
        let f = sky();
        let mut servo = ServoBank::new(&f, &f.rest_pose());
        let j = f.joint_id("l_elbow_flex").unwrap();
        let mut target = f.rest_pose();
        target.set(j, 1.5);
        servo.command(&target);
        let vmax = f.joint(j).max_velocity_rad_s;
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            servo.step(0.001);
            peak = peak.max(servo.velocities().get(j).abs());
        }
        assert!((servo.positions().get(j) - 1.5).abs() < 1e-3);
        assert!(peak <= vmax + 1e-12, "{peak} > {vmax}");
        assert!(peak > 0.9 * vmax, "a large step should saturate: {peak}");
    }

    #[test]
    fn tracking_lags_the_reference() {
        let f = sky();
        let mut servo = ServoBank::new(&f, &f.rest_pose());
        let j = f.joint_id("l_elbow_flex").unwrap();
        let mut target = f.rest_pose();
        target.set(j, f.joint(j).rest_rad + 0.02);
        servo.command(&target);
        for _ in 0..33 {
            servo.step(0.001);
        }
        let moved = servo.positions().get(j) - f.joint(j).rest_rad;
        assert!(moved > 0.0 && moved < 0.02, "{moved}");
    }
}
