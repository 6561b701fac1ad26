//! Gravity from recorded throws: the one calibration skyshow's estimator needs.
//!
//! The camera's world frame may not be aligned with gravity (the paper kept
//! the acceleration free for that reason, II-C). Instead of estimating an
//! acceleration in every throw, skyshow estimates the gravity vector once,
//! from several recorded throws: a joint least-squares fit of one shared
//! gravity vector and each throw's initial position and velocity, with the
//! ball's known drag, by alternating Gauss-Newton steps (each throw's six
//! parameters for fixed gravity, then gravity's three for fixed throws).

use nalgebra::{DMatrix, DVector, Vector3};

/// One recorded throw: (time s, position m) in flight, in order.
pub type ThrowSamples = Vec<(f64, Vector3<f64>)>;

/// What the fit found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityFit {
    pub gravity_mps2: Vector3<f64>,
    /// Root-mean-square residual of all samples, metres.
    pub rms_m: f64,
    pub throws: usize,
    pub samples: usize,
}

fn accel(g: &Vector3<f64>, k: f64, v: &Vector3<f64>) -> Vector3<f64> {
    g - v * (k * v.norm())
}

/// Positions at the sample times of a flight from (p0, v0) at the first
/// sample's time.
fn simulate(
    g: &Vector3<f64>,
    k: f64,
    p0: Vector3<f64>,
    v0: Vector3<f64>,
    times: &[f64],
) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(times.len());
    let (mut p, mut v) = (p0, v0);
    let mut t = times[0];
    for &target in times {
        while t < target - 1e-12 {
            let h = (target - t).min(0.005);
            let a1 = accel(g, k, &v);
            let v2 = v + a1 * (0.5 * h);
            let a2 = accel(g, k, &v2);
            let v3 = v + a2 * (0.5 * h);
            let a3 = accel(g, k, &v3);
            let v4 = v + a3 * h;
            let a4 = accel(g, k, &v4);
            p += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
            t += h;
        }
        out.push(p);
    }
    out
}

/// Residuals (3 per sample) of a throw for parameters `x` (p0, v0) and `g`.
fn residuals(
    samples: &[(f64, Vector3<f64>)],
    g: &Vector3<f64>,
    k: f64,
    x: &[f64; 6],
) -> DVector<f64> {
    let times: Vec<f64> = samples.iter().map(|s| s.0).collect();
    let pred = simulate(
        g,
        k,
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
        &times,
    );
    let mut r = DVector::zeros(samples.len() * 3);
    for (i, (s, p)) in samples.iter().zip(pred).enumerate() {
        for a in 0..3 {
            r[i * 3 + a] = s.1[a] - p[a];
        }
    }
    r
}

/// Fits one gravity vector to `throws` (each at least 4 samples): joint
/// Gauss-Newton over gravity and every throw's (p0, v0), numeric Jacobian
/// (each throw's block touches only its own residuals).
pub fn estimate_gravity(throws: &[ThrowSamples], drag_k_per_m: f64) -> Option<GravityFit> {
    let throws: Vec<&ThrowSamples> = throws.iter().filter(|t| t.len() >= 4).collect();
    if throws.is_empty() {
        return None;
    }
    let n_throws = throws.len();
    let offsets: Vec<usize> = throws
        .iter()
        .scan(0, |acc, t| {
            let o = *acc;
            *acc += t.len() * 3;
            Some(o)
        })
        .collect();
    let n_res: usize = throws.iter().map(|t| t.len() * 3).sum();
    let n_par = 3 + 6 * n_throws;
    let mut g = Vector3::new(0.0, 0.0, -9.81);
    // Each throw starts from finite differences.
    let mut xs: Vec<[f64; 6]> = throws
        .iter()
        .map(|t| {
            let (t0, p0) = t[0];
            let (t1, p1) = t[1];
            let v = (p1 - p0) / (t1 - t0);
            [p0.x, p0.y, p0.z, v.x, v.y, v.z]
        })
        .collect();
    let all_residuals = |g: &Vector3<f64>, xs: &[[f64; 6]]| {
        let mut r = DVector::zeros(n_res);
        for (k, t) in throws.iter().enumerate() {
            let rk = residuals(t, g, drag_k_per_m, &xs[k]);
            r.rows_mut(offsets[k], rk.len()).copy_from(&rk);
        }
        r
    };
    for _ in 0..12 {
        let r0 = all_residuals(&g, &xs);
        let mut jac = DMatrix::zeros(n_res, n_par);
        for a in 0..3 {
            let mut gp = g;
            gp[a] += 1e-5;
            let col = (all_residuals(&gp, &xs) - &r0) / 1e-5;
            jac.set_column(a, &col);
        }
        for (k, t) in throws.iter().enumerate() {
            let base = residuals(t, &g, drag_k_per_m, &xs[k]);
            for j in 0..6 {
                let mut x = xs[k];
                x[j] += 1e-6;
                let col = (residuals(t, &g, drag_k_per_m, &x) - &base) / 1e-6;
                jac.view_mut((offsets[k], 3 + 6 * k + j), (col.len(), 1))
                    .copy_from(&col);
            }
        }
        // r(p + d) = r0 + J d; minimise |r|^2: (J^T J) d = -J^T r0.
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &r0;
        let Some(step) = jtj.lu().solve(&(-jtr)) else {
            break;
        };
        for a in 0..3 {
            g[a] += step[a];
        }
        for (k, x) in xs.iter_mut().enumerate() {
            for j in 0..6 {
                x[j] += step[3 + 6 * k + j];
            }
        }
        if step.norm() < 1e-9 {
            break;
        }
    }
    let r = all_residuals(&g, &xs);
    let samples = n_res / 3;
    Some(GravityFit {
        gravity_mps2: g,
        rms_m: (r.norm_squared() / samples as f64).sqrt(),
        throws: n_throws,
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::RandomStream;
    use nalgebra::{Rotation3, Unit};

    #[test]
    fn a_tilted_cameras_gravity_is_recovered_from_noisy_throws() {
        // The world seen by a camera tilted 6 degrees about x: gravity is
        // no longer -z in its frame.
        let tilt =
            Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::x()), 6f64.to_radians());
        let g_true = tilt * Vector3::new(0.0, 0.0, -9.81);
        let k = 0.0109;
        let mut rng = RandomStream::new(2, "gravity-test");
        let throws: Vec<ThrowSamples> = (0..12)
            .map(|i| {
                let p0 = tilt * Vector3::new(2.2, 0.1 * i as f64, 1.4);
                let v0 = tilt * Vector3::new(-3.0 - 0.1 * i as f64, 0.05, 4.0);
                let times: Vec<f64> = (0..20).map(|j| j as f64 / 30.0).collect();
                simulate(&g_true, k, p0, v0, &times)
                    .into_iter()
                    .zip(times)
                    .map(|(p, t)| {
                        (
                            t,
                            p + Vector3::new(
                                rng.gaussian(0.0, 0.005),
                                rng.gaussian(0.0, 0.005),
                                rng.gaussian(0.0, 0.005),
                            ),
                        )
                    })
                    .collect()
            })
            .collect();
        let fit = estimate_gravity(&throws, k).unwrap();
        let angle = fit.gravity_mps2.angle(&g_true).to_degrees();
        assert!(angle < 0.5, "direction off by {angle} degrees");
        assert!(
            (fit.gravity_mps2.norm() - 9.81).abs() < 0.15,
            "{}",
            fit.gravity_mps2.norm()
        );
        assert!(fit.rms_m < 0.01, "{}", fit.rms_m);
    }
}
