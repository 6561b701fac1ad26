//! skyshow's estimator: an extended Kalman filter on the ball's own physics.
//!
//! State `[p, v, b]` (9), world frame: position, velocity and the ball's
//! own residual acceleration `b` (its spin's Magnus push, a drag
//! coefficient not quite the assumed one), which a ball keeps through its
//! flight. What it knows that the paper's filter leaves to be estimated:
//!
//! - **gravity** as a vector, learnt across the session's throws
//!   ([`super::learn`]): each finished throw's own fit adds to it, from the
//!   configured prior (`gravity_mps2`: -z, or the calibration's), so a
//!   camera mounted with a tilt is learnt without being told;
//! - **air drag** `a = g + b - k |v| v` (`k` from the ball: 0.0109 1/m for
//!   the paper's 7 cm, 100 g balls), propagated with RK4;
//! - **the residual acceleration** `b`: zero on average, with the spread
//!   between the session's balls as its prior, and a slow random walk;
//!   with it modelled, the white acceleration noise can be small
//!   (0.05 m/s^2), so the filter remembers the whole flight;
//! - the **camera's noise shape**: depth noise along the viewing ray is
//!   larger than across it, so `R = s_across^2 I + (s_along^2 - s_across^2) u u^T`
//!   with `u` the ray from the camera (isotropic when the camera is unknown),
//!   the two sigmas configured, and raised to what the throws' residuals
//!   show when those are larger;
//! - **outlier gating**: a measurement whose innovation has a Mahalanobis
//!   distance above the 99.9% bound (chi-square, 3 dof: 16.3) is rejected;
//!   three rejections in a row mean the ball's path changed (it hit
//!   something), and the filter restarts from the latest two;
//! - **latency**: measurements are stamped with their capture time, not the
//!   time they arrive, so predictions are absolute times.
//!
//! It starts from two measurements (the paper's filter needs three) with
//! the covariance their difference implies. With learning off and no
//! residual acceleration it is the plain gravity filter the benchmark
//! compares it with.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::learn::{FrameLearner, Learned, fit_throw};
use super::{Estimator, Update};

type Vector9 = SVector<f64, 9>;
type Matrix9 = SMatrix<f64, 9, 9>;

/// Settings of the ballistic filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallisticConfig {
    /// Gravity in the measuring frame: the prior the session refines when
    /// `learn` is on, or the value used when it is off.
    pub gravity_mps2: Vector3<f64>,
    pub drag_k_per_m: f64,
    /// Measurement noise along the camera's viewing ray and across it
    /// (until the session's throws tell it, when `learn` is on).
    pub sigma_along_m: f64,
    pub sigma_across_m: f64,
    /// Where the camera is (world frame), for the noise's shape.
    pub camera_m: Option<Vector3<f64>>,
    /// Unmodelled acceleration that changes within a flight, white noise.
    pub accel_noise_mps2: f64,
    /// A ball's own acceleration about gravity (spin, drag's spread):
    /// its standard deviation until the session's throws tell it. 0: none.
    pub residual_accel_mps2: f64,
    /// How fast the residual acceleration may wander, m/s^2 per sqrt(s).
    pub residual_walk_mps2: f64,
    /// Learn gravity, the spread between balls and the noise from the
    /// session's throws.
    pub learn: bool,
    /// Innovations beyond this squared Mahalanobis distance are rejected.
    pub gate_chi2: f64,
}

impl Default for BallisticConfig {
    fn default() -> Self {
        BallisticConfig {
            gravity_mps2: Vector3::new(0.0, 0.0, -9.81),
            drag_k_per_m: crate::perception::BallModel::default().drag_k_per_m(),
            sigma_along_m: 0.010,
            sigma_across_m: 0.004,
            camera_m: None,
            accel_noise_mps2: 0.05,
            residual_accel_mps2: 0.15,
            residual_walk_mps2: 0.02,
            learn: true,
            gate_chi2: 16.27,
        }
    }
}

impl BallisticConfig {
    /// The plain gravity filter (skyshow's until 2026-12-17): this gravity,
    /// no residual acceleration, nothing learnt, and the white acceleration
    /// noise that then had to cover spin and drag's spread (0.3 m/s^2).
    pub fn plain(self) -> BallisticConfig {
        BallisticConfig {
            accel_noise_mps2: PLAIN_ACCEL_NOISE_MPS2,
            residual_accel_mps2: 0.0,
            residual_walk_mps2: 0.0,
            learn: false,
            ..self
        }
    }
}

/// The plain filter's white acceleration noise, m/s^2.
const PLAIN_ACCEL_NOISE_MPS2: f64 = 0.3;

/// The ballistic extended Kalman filter.
#[derive(Debug, Clone)]
pub struct BallisticEkf {
    pub config: BallisticConfig,
    x: Option<Vector9>,
    p: Matrix9,
    t_s: f64,
    pending: Vec<(f64, Vector3<f64>)>,
    rejected: Vec<(f64, Vector3<f64>)>,
    /// Measurements rejected by the gate since the last reset.
    pub rejections: u32,
    /// The session so far.
    learner: FrameLearner,
    /// Used for this throw (taken from the learner when it starts).
    now: Learned,
    /// This throw's accepted measurements since the filter last started,
    /// for the learner...
    flight: Vec<(f64, Vector3<f64>)>,
    /// ...and the longest such run before a restart (a ball caught and
    /// moved by the hand restarts the filter: the flight before it is the
    /// part worth learning from).
    longest: Vec<(f64, Vector3<f64>)>,
}

impl BallisticEkf {
    pub fn new(config: BallisticConfig) -> Self {
        let learner = FrameLearner::new(config.gravity_mps2, config.residual_accel_mps2);
        BallisticEkf {
            now: learner.learned(),
            learner,
            config,
            x: None,
            p: Matrix9::zeros(),
            t_s: 0.0,
            pending: Vec::new(),
            rejected: Vec::new(),
            rejections: 0,
            flight: Vec::new(),
            longest: Vec::new(),
        }
    }

    /// The same filter continuing from what another session learnt (with
    /// `learn` off it is used as it is).
    pub fn with_learner(mut self, learner: FrameLearner) -> Self {
        self.learner = learner;
        self.now = self.learner.learned();
        self
    }

    /// What the session has learnt so far.
    pub fn learner(&self) -> &FrameLearner {
        &self.learner
    }

    fn gravity(&self) -> Vector3<f64> {
        if self.config.learn {
            self.now.gravity_mps2
        } else {
            self.config.gravity_mps2
        }
    }

    fn accel(&self, v: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        self.gravity() + b - v * (self.config.drag_k_per_m * v.norm())
    }

    /// Flies the state `(p, v)` with residual `b` forward by `dt` (RK4 in
    /// steps of at most 10 ms).
    fn fly(
        &self,
        mut p: Vector3<f64>,
        mut v: Vector3<f64>,
        b: &Vector3<f64>,
        dt: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let steps = (dt.abs() / 0.01).ceil().max(1.0) as usize;
        let h = dt / steps as f64;
        for _ in 0..steps {
            let a1 = self.accel(&v, b);
            let v2 = v + a1 * (0.5 * h);
            let a2 = self.accel(&v2, b);
            let v3 = v + a2 * (0.5 * h);
            let a3 = self.accel(&v3, b);
            let v4 = v + a3 * h;
            let a4 = self.accel(&v4, b);
            p += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        }
        (p, v)
    }

    /// The noise along and across the rays: learnt, but never below the
    /// configured (the sensor's specification: a fit's residuals hide the
    /// part of the error that stays from frame to frame).
    fn sigmas(&self) -> (f64, f64) {
        let (along, across) = (self.config.sigma_along_m, self.config.sigma_across_m);
        match (
            self.config.learn,
            self.now.sigma_along_m,
            self.now.sigma_across_m,
        ) {
            (true, Some(a), Some(c)) => (a.max(along), c.max(across)),
            _ => (along, across),
        }
    }

    fn measurement_cov(&self, at: &Vector3<f64>) -> Matrix3<f64> {
        let (along, across) = self.sigmas();
        let (a, c) = (along * along, across * across);
        match self.config.camera_m {
            Some(cam) if (at - cam).norm() > 1e-6 => {
                let u = (at - cam).normalize();
                Matrix3::identity() * c + u * u.transpose() * (a - c)
            }
            _ => Matrix3::identity() * a,
        }
    }

    /// The residual acceleration's prior variance per axis.
    fn residual_var(&self) -> Vector3<f64> {
        match (self.config.learn, self.config.residual_accel_mps2 > 0.0) {
            (_, false) => Vector3::zeros(),
            (true, true) => self.now.residual_var(),
            (false, true) => Vector3::repeat(self.config.residual_accel_mps2.powi(2)),
        }
    }

    fn start(&mut self, (t1, z1): (f64, Vector3<f64>), (t2, z2): (f64, Vector3<f64>)) {
        let dt = t2 - t1;
        let b = Vector3::zeros();
        let v = (z2 - z1) / dt + self.accel(&((z2 - z1) / dt), &b) * (0.5 * dt);
        let r1 = self.measurement_cov(&z1);
        let r2 = self.measurement_cov(&z2);
        let mut p = Matrix9::zeros();
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(&r2);
        p.fixed_view_mut::<3, 3>(0, 3).copy_from(&(r2 / dt));
        p.fixed_view_mut::<3, 3>(3, 0).copy_from(&(r2 / dt));
        p.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&((r1 + r2) / (dt * dt)));
        p.fixed_view_mut::<3, 3>(6, 6)
            .copy_from(&Matrix3::from_diagonal(&self.residual_var()));
        let mut x = Vector9::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&z2);
        x.fixed_rows_mut::<3>(3).copy_from(&v);
        self.x = Some(x);
        self.p = p;
        self.t_s = t2;
        self.rejected.clear();
        if self.flight.len() > self.longest.len() {
            std::mem::swap(&mut self.flight, &mut self.longest);
        }
        self.flight.clear();
        self.flight.extend([(t1, z1), (t2, z2)]);
    }

    /// State transition Jacobian over `dt` around velocity `v`.
    fn transition(&self, v: &Vector3<f64>, dt: f64) -> Matrix9 {
        let speed = v.norm();
        let d = if speed > 1e-9 {
            -(Matrix3::identity() * speed + v * v.transpose() / speed) * self.config.drag_k_per_m
        } else {
            Matrix3::zeros()
        };
        let mut a = Matrix9::zeros();
        a.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&d);
        a.fixed_view_mut::<3, 3>(3, 6)
            .copy_from(&Matrix3::identity());
        Matrix9::identity() + a * dt + a * a * (0.5 * dt * dt)
    }

    fn split(x: &Vector9) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        (
            x.fixed_rows::<3>(0).into_owned(),
            x.fixed_rows::<3>(3).into_owned(),
            x.fixed_rows::<3>(6).into_owned(),
        )
    }
}

impl Estimator for BallisticEkf {
    fn reset(&mut self) {
        self.x = None;
        self.pending.clear();
        self.rejected.clear();
        self.flight.clear();
        self.longest.clear();
        self.rejections = 0;
        self.now = self.learner.learned();
    }

    fn end_throw(&mut self) {
        let flight = if self.longest.len() > self.flight.len() {
            &self.longest
        } else {
            &self.flight
        };
        if self.config.learn
            && let Some(fit) = fit_throw(flight, self.config.drag_k_per_m, self.config.camera_m)
        {
            self.learner.add(fit);
        }
        self.flight.clear();
        self.longest.clear();
    }

    fn learned(&self) -> Option<Learned> {
        self.config.learn.then(|| self.learner.learned())
    }

    fn update(&mut self, t_s: f64, z: Vector3<f64>) -> Update {
        let Some(x) = self.x else {
            self.pending.push((t_s, z));
            if self.pending.len() < 2 {
                return Update::Initialising;
            }
            let n = self.pending.len();
            let (a, b) = (self.pending[n - 2], self.pending[n - 1]);
            if b.0 - a.0 <= 0.0 {
                self.pending.remove(0);
                return Update::Initialising;
            }
            self.start(a, b);
            self.pending.clear();
            return Update::Accepted;
        };
        let dt = t_s - self.t_s;
        if dt <= 0.0 {
            return Update::Rejected;
        }
        let (p0, v0, b0) = Self::split(&x);
        let (p1, v1) = self.fly(p0, v0, &b0, dt);
        let f = self.transition(&v0, dt);
        let q_a = self.config.accel_noise_mps2.powi(2);
        let q_b = self.config.residual_walk_mps2.powi(2);
        let i3 = Matrix3::identity();
        let mut q = Matrix9::zeros();
        q.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(i3 * (q_a * dt.powi(3) / 3.0)));
        q.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(i3 * (q_a * dt * dt / 2.0)));
        q.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(i3 * (q_a * dt * dt / 2.0)));
        q.fixed_view_mut::<3, 3>(3, 3).copy_from(&(i3 * (q_a * dt)));
        q.fixed_view_mut::<3, 3>(6, 6).copy_from(&(i3 * (q_b * dt)));
        let p_pred = f * self.p * f.transpose() + q;
        let r = self.measurement_cov(&z);
        let s = p_pred.fixed_view::<3, 3>(0, 0) + r;
        let Some(s_inv) = s.try_inverse() else {
            return Update::Rejected;
        };
        let y = z - p1;
        let d2 = (y.transpose() * s_inv * y)[(0, 0)];
        if d2 > self.config.gate_chi2 {
            self.rejections += 1;
            self.rejected.push((t_s, z));
            if self.rejected.len() >= 3 {
                // The ball's path changed: start again from the newest two.
                let n = self.rejected.len();
                let (a, b) = (self.rejected[n - 2], self.rejected[n - 1]);
                self.start(a, b);
            }
            return Update::Rejected;
        }
        self.rejected.clear();
        let gain = p_pred.fixed_view::<9, 3>(0, 0) * s_inv;
        let mut x1 = Vector9::zeros();
        x1.fixed_rows_mut::<3>(0).copy_from(&p1);
        x1.fixed_rows_mut::<3>(3).copy_from(&v1);
        x1.fixed_rows_mut::<3>(6).copy_from(&b0);
        self.x = Some(x1 + gain * y);
        let mut h = SMatrix::<f64, 3, 9>::zeros();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&i3);
        let ikh = Matrix9::identity() - gain * h;
        // Joseph form: stays symmetric and positive.
        self.p = ikh * p_pred * ikh.transpose() + gain * r * gain.transpose();
        self.t_s = t_s;
        self.flight.push((t_s, z));
        Update::Accepted
    }

    fn ready(&self) -> bool {
        self.x.is_some()
    }

    fn state_at(&self, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (p, v, b) = Self::split(&self.x?);
        Some(self.fly(p, v, &b, t_s - self.t_s))
    }

    fn crossing(&self, plane_z_m: f64) -> Option<(f64, Vector3<f64>)> {
        let (mut p, mut v, b) = Self::split(&self.x?);
        let mut t = self.t_s;
        let h = 0.002;
        if p.z < plane_z_m && v.z < 0.0 {
            return None;
        }
        for _ in 0..2500 {
            let (p1, v1) = self.fly(p, v, &b, h);
            if p.z >= plane_z_m && p1.z < plane_z_m && v1.z < 0.0 {
                let f = (p.z - plane_z_m) / (p.z - p1.z);
                return Some((t + f * h, p + (p1 - p) * f));
            }
            p = p1;
            v = v1;
            t += h;
        }
        None
    }

    fn name(&self) -> &'static str {
        "skyshow"
    }
}
