//! skyshow's estimator: an extended Kalman filter on the ball's own physics.
//!
//! State `[p, v]` (6), world frame. What it knows that the paper's filter
//! leaves to be estimated:
//!
//! - **gravity** as a known vector (`gravity_mps2`, estimated once during
//!   calibration from recorded throws, [`super::calibrate`], so a camera
//!   not aligned with gravity is still handled);
//! - **air drag** `a = g - k |v| v` (`k` from the ball: 0.0109 1/m for the
//!   paper's 7 cm, 100 g balls), propagated with RK4;
//! - the **camera's noise shape**: depth noise along the viewing ray is
//!   larger than across it, so `R = s_across^2 I + (s_along^2 - s_across^2) u u^T`
//!   with `u` the ray from the camera (isotropic when the camera is unknown);
//! - **outlier gating**: a measurement whose innovation has a Mahalanobis
//!   distance above the 99.9% bound (chi-square, 3 dof: 16.3) is rejected;
//!   three rejections in a row mean the ball's path changed (it hit
//!   something), and the filter restarts from the latest two;
//! - **latency**: measurements are stamped with their capture time, not the
//!   time they arrive, so predictions are absolute times.
//!
//! It starts from two measurements (the paper's filter needs three) with
//! the covariance their difference implies.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::{Estimator, Update};

/// Settings of the ballistic filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallisticConfig {
    pub gravity_mps2: Vector3<f64>,
    pub drag_k_per_m: f64,
    /// Measurement noise along the camera's viewing ray and across it.
    pub sigma_along_m: f64,
    pub sigma_across_m: f64,
    /// Where the camera is (world frame), for the noise's shape.
    pub camera_m: Option<Vector3<f64>>,
    /// Unmodelled acceleration (spin, drag's spread), white noise.
    pub accel_noise_mps2: f64,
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
            accel_noise_mps2: 0.3,
            gate_chi2: 16.27,
        }
    }
}

/// The ballistic extended Kalman filter.
#[derive(Debug, Clone)]
pub struct BallisticEkf {
    pub config: BallisticConfig,
    x: Option<Vector6<f64>>,
    p: Matrix6<f64>,
    t_s: f64,
    pending: Vec<(f64, Vector3<f64>)>,
    rejected: Vec<(f64, Vector3<f64>)>,
    /// Measurements rejected by the gate since the last reset.
    pub rejections: u32,
}

impl BallisticEkf {
    pub fn new(config: BallisticConfig) -> Self {
        BallisticEkf {
            config,
            x: None,
            p: Matrix6::zeros(),
            t_s: 0.0,
            pending: Vec::new(),
            rejected: Vec::new(),
            rejections: 0,
        }
    }

    fn accel(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.config.gravity_mps2 - v * (self.config.drag_k_per_m * v.norm())
    }

    /// Flies the state `(p, v)` forward by `dt` (RK4 in steps of at most
    /// 10 ms).
    fn fly(
        &self,
        mut p: Vector3<f64>,
        mut v: Vector3<f64>,
        dt: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let steps = (dt.abs() / 0.01).ceil().max(1.0) as usize;
        let h = dt / steps as f64;
        for _ in 0..steps {
            let a1 = self.accel(&v);
            let v2 = v + a1 * (0.5 * h);
            let a2 = self.accel(&v2);
            let v3 = v + a2 * (0.5 * h);
            let a3 = self.accel(&v3);
            let v4 = v + a3 * h;
            let a4 = self.accel(&v4);
            p += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        }
        (p, v)
    }

    fn measurement_cov(&self, at: &Vector3<f64>) -> Matrix3<f64> {
        let (a, c) = (
            self.config.sigma_along_m.powi(2),
            self.config.sigma_across_m.powi(2),
        );
        match self.config.camera_m {
            Some(cam) if (at - cam).norm() > 1e-6 => {
                let u = (at - cam).normalize();
                Matrix3::identity() * c + u * u.transpose() * (a - c)
            }
            _ => Matrix3::identity() * a,
        }
    }

    fn start(&mut self, (t1, z1): (f64, Vector3<f64>), (t2, z2): (f64, Vector3<f64>)) {
        let dt = t2 - t1;
        let v = (z2 - z1) / dt + self.accel(&((z2 - z1) / dt)) * (0.5 * dt);
        let r1 = self.measurement_cov(&z1);
        let r2 = self.measurement_cov(&z2);
        let mut p = Matrix6::zeros();
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(&r2);
        p.fixed_view_mut::<3, 3>(0, 3).copy_from(&(r2 / dt));
        p.fixed_view_mut::<3, 3>(3, 0).copy_from(&(r2 / dt));
        p.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&((r1 + r2) / (dt * dt)));
        let mut x = Vector6::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&z2);
        x.fixed_rows_mut::<3>(3).copy_from(&v);
        self.x = Some(x);
        self.p = p;
        self.t_s = t2;
        self.rejected.clear();
    }

    /// State transition Jacobian over `dt` around velocity `v`.
    fn transition(&self, v: &Vector3<f64>, dt: f64) -> Matrix6<f64> {
        let speed = v.norm();
        let d = if speed > 1e-9 {
            -(Matrix3::identity() * speed + v * v.transpose() / speed) * self.config.drag_k_per_m
        } else {
            Matrix3::zeros()
        };
        let mut a = Matrix6::zeros();
        a.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&d);
        Matrix6::identity() + a * dt + a * a * (0.5 * dt * dt)
    }
}

impl Estimator for BallisticEkf {
    fn reset(&mut self) {
        self.x = None;
        self.pending.clear();
        self.rejected.clear();
        self.rejections = 0;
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
        let p0: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
        let v0: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        let (p1, v1) = self.fly(p0, v0, dt);
        let f = self.transition(&v0, dt);
        let q_a = self.config.accel_noise_mps2.powi(2);
        let mut q = Matrix6::zeros();
        q.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * (q_a * dt.powi(3) / 3.0)));
        q.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(Matrix3::identity() * (q_a * dt * dt / 2.0)));
        q.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(Matrix3::identity() * (q_a * dt * dt / 2.0)));
        q.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * (q_a * dt)));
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
        let gain = p_pred.fixed_view::<6, 3>(0, 0) * s_inv;
        let mut x1 = Vector6::zeros();
        x1.fixed_rows_mut::<3>(0).copy_from(&p1);
        x1.fixed_rows_mut::<3>(3).copy_from(&v1);
        self.x = Some(x1 + gain * y);
        let mut h = nalgebra::Matrix3x6::zeros();
        h.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        let ikh = Matrix6::identity() - gain * h;
        // Joseph form: stays symmetric and positive.
        self.p = ikh * p_pred * ikh.transpose() + gain * r * gain.transpose();
        self.t_s = t_s;
        Update::Accepted
    }

    fn ready(&self) -> bool {
        self.x.is_some()
    }

    fn state_at(&self, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let x = self.x?;
        Some(self.fly(
            x.fixed_rows::<3>(0).into_owned(),
            x.fixed_rows::<3>(3).into_owned(),
            t_s - self.t_s,
        ))
    }

    fn crossing(&self, plane_z_m: f64) -> Option<(f64, Vector3<f64>)> {
        let x = self.x?;
        let mut p: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
        let mut v: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        let mut t = self.t_s;
        let h = 0.002;
        if p.z < plane_z_m && v.z < 0.0 {
            return None;
        }
        for _ in 0..2500 {
            let (p1, v1) = self.fly(p, v, h);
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
