//! The paper's estimator (II-C): a linear Kalman filter per axis over
//! position, velocity and acceleration, the acceleration left free.
//!
//! Kept as the faithful baseline. Per axis the state is `[p, v, a]` with the
//! constant-acceleration model `F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]`
//! and `H = [1, 0, 0]`. The paper gives "a standard deviation of 5 cm and
//! 5 mm for the measurement and process noise"; read literally, `R = 0.05^2`
//! and `Q = 0.005^2 I` per step on each state. It is re-initialised for each
//! new throw by finite differences of the first three measurements
//! (`p = z3`, `v = (z3 - z2)/dt`, `a = (z3 - 2 z2 + z1)/dt^2`), with the
//! covariance those differences imply.

use nalgebra::{Matrix3, Vector3};

use super::{Estimator, Update};

/// The paper's noise settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperConfig {
    pub measurement_sigma_m: f64,
    pub process_sigma: f64,
}

impl Default for PaperConfig {
    fn default() -> Self {
        PaperConfig {
            measurement_sigma_m: 0.05,
            process_sigma: 0.005,
        }
    }
}

/// One axis: state [p, v, a] and its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    x: Vector3<f64>,
    p: Matrix3<f64>,
}

/// Three independent constant-acceleration filters.
#[derive(Debug, Clone)]
pub struct PaperKalman {
    config: PaperConfig,
    axes: Option<[Axis; 3]>,
    t_s: f64,
    /// Measurements kept until three make the finite-difference start.
    pending: Vec<(f64, Vector3<f64>)>,
}

impl PaperKalman {
    pub fn new(config: PaperConfig) -> Self {
        PaperKalman {
            config,
            axes: None,
            t_s: 0.0,
            pending: Vec::new(),
        }
    }

    fn initialise(&mut self) {
        let [(t1, z1), (t2, z2), (t3, z3)] = [self.pending[0], self.pending[1], self.pending[2]];
        let (d1, d2) = (t2 - t1, t3 - t2);
        let r = self.config.measurement_sigma_m.powi(2);
        let dt = 0.5 * (d1 + d2);
        let mut axes = [Axis {
            x: Vector3::zeros(),
            p: Matrix3::zeros(),
        }; 3];
        for (k, axis) in axes.iter_mut().enumerate() {
            let v = (z3[k] - z2[k]) / d2;
            let v_prev = (z2[k] - z1[k]) / d1;
            let a = (v - v_prev) / dt;
            axis.x = Vector3::new(z3[k], v, a);
            // The finite differences' own covariance: P = r J J^T for the
            // map J from (z1, z2, z3) to (p, v, a).
            let jac = Matrix3::new(
                0.0,
                0.0,
                1.0,
                0.0,
                -1.0 / d2,
                1.0 / d2,
                1.0 / (d1 * dt),
                -1.0 / (d2 * dt) - 1.0 / (d1 * dt),
                1.0 / (d2 * dt),
            );
            axis.p = jac * jac.transpose() * r;
            axis.p = 0.5 * (axis.p + axis.p.transpose());
        }
        self.axes = Some(axes);
        self.t_s = t3;
    }

    fn transition(dt: f64) -> Matrix3<f64> {
        Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0)
    }
}

impl Estimator for PaperKalman {
    fn reset(&mut self) {
        self.axes = None;
        self.pending.clear();
    }

    fn update(&mut self, t_s: f64, z: Vector3<f64>) -> Update {
        let Some(axes) = self.axes.as_mut() else {
            self.pending.push((t_s, z));
            if self.pending.len() < 3 {
                return Update::Initialising;
            }
            self.initialise();
            return Update::Accepted;
        };
        let dt = t_s - self.t_s;
        if dt <= 0.0 {
            return Update::Rejected;
        }
        let f = Self::transition(dt);
        let q = Matrix3::identity() * self.config.process_sigma.powi(2);
        let r = self.config.measurement_sigma_m.powi(2);
        for (k, axis) in axes.iter_mut().enumerate() {
            let x = f * axis.x;
            let p = f * axis.p * f.transpose() + q;
            let s = p[(0, 0)] + r;
            let gain = p.column(0) / s;
            let innovation = z[k] - x[0];
            axis.x = x + gain * innovation;
            axis.p = p - gain * p.row(0);
        }
        self.t_s = t_s;
        Update::Accepted
    }

    fn ready(&self) -> bool {
        self.axes.is_some()
    }

    fn state_at(&self, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let axes = self.axes.as_ref()?;
        let tau = t_s - self.t_s;
        let mut p = Vector3::zeros();
        let mut v = Vector3::zeros();
        for k in 0..3 {
            let [x, xd, xdd] = [axes[k].x[0], axes[k].x[1], axes[k].x[2]];
            p[k] = x + xd * tau + 0.5 * xdd * tau * tau;
            v[k] = xd + xdd * tau;
        }
        Some((p, v))
    }

    fn crossing(&self, plane_z_m: f64) -> Option<(f64, Vector3<f64>)> {
        let axes = self.axes.as_ref()?;
        let (z, vz, az) = (axes[2].x[0], axes[2].x[1], axes[2].x[2]);
        // z + vz t + az t^2 / 2 = plane, the later (falling) root.
        let (a, b, c) = (0.5 * az, vz, z - plane_z_m);
        let tau = if a.abs() < 1e-9 {
            if b.abs() < 1e-9 {
                return None;
            }
            -c / b
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return None;
            }
            let r1 = (-b - disc.sqrt()) / (2.0 * a);
            let r2 = (-b + disc.sqrt()) / (2.0 * a);
            // Falling through the plane: dz/dt = b + 2 a t < 0.
            [r1, r2]
                .into_iter()
                .filter(|&t| b + 2.0 * a * t < 0.0)
                .fold(f64::NAN, f64::max)
        };
        if !(tau.is_finite() && tau > -0.5 && tau < 5.0) {
            return None;
        }
        let (p, _) = self.state_at(self.t_s + tau)?;
        Some((self.t_s + tau, p))
    }

    fn name(&self) -> &'static str {
        "paper"
    }
}
