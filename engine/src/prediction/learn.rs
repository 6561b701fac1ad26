//! What the frame and the balls do, learnt across the throws of a session.
//!
//! Each finished throw is fitted on its own: per axis, position as a
//! quadratic in time (a free constant acceleration) plus the ball's known
//! drag, by least squares with its outliers dropped ([`fit_throw`]). A
//! throw's fitted acceleration is gravity in the measuring frame plus that
//! ball's own push (spin, a drag coefficient not quite the assumed one).
//! Across throws [`FrameLearner`] keeps:
//!
//! - **gravity**: the throws' accelerations averaged, each weighted by its
//!   fit's variance plus the spread between balls, starting from a prior
//!   (the configured gravity, 0.3 m/s^2 per axis: about 1.8 degrees), so a
//!   camera mounted with a tilt is learnt without being told;
//! - **the spread between balls**: how much a ball's acceleration differs
//!   from gravity (variance between throws less the fits' own), the prior
//!   of the filter's residual acceleration;
//! - **the measurement noise** along the camera's rays and across them,
//!   from the fits' residuals, so the filter weighs and gates measurements
//!   as the sensor really is.
//!
//! A throw whose acceleration is far off the others (it hit something) is
//! left out. The estimator ([`super::ballistic`]) asks for [`Learned`] when
//! a throw starts.

use nalgebra::{Matrix3, Vector3};

/// Fewest samples of a throw worth fitting.
const MIN_SAMPLES: usize = 10;
/// Shortest throw worth fitting, seconds (shorter ones tell little of the
/// acceleration).
const MIN_SPAN_S: f64 = 0.3;
/// The prior's standard deviation of each axis of gravity, m/s^2.
const PRIOR_SIGMA_MPS2: f64 = 0.3;
/// Throws kept (the oldest are forgotten).
const MAX_FITS: usize = 200;
/// Throws before the noise is taken from the fits.
const MIN_FITS_FOR_NOISE: usize = 3;
/// Throws before one far off the others is left out.
const MIN_FITS_FOR_GATE: usize = 5;

/// One throw fitted on its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrowFit {
    pub accel_mps2: Vector3<f64>,
    /// Each axis's variance of the fitted acceleration.
    pub accel_var: Vector3<f64>,
    /// Sum of squared residuals along the camera's rays and across them
    /// (two axes), and the degrees of freedom they share.
    pub along_sq_m2: f64,
    pub across_sq_m2: f64,
    pub dof: f64,
    pub samples: usize,
}

/// Fits a throw's samples: per axis `p0 + v0 t + a t^2 / 2` plus the drag's
/// displacement along the fitted path (three rounds), dropping samples more
/// than four times the median residual off (and 3 cm). `camera_m` shapes the
/// residuals along and across the rays (isotropic when None).
pub fn fit_throw(
    samples: &[(f64, Vector3<f64>)],
    drag_k_per_m: f64,
    camera_m: Option<Vector3<f64>>,
) -> Option<ThrowFit> {
    if samples.len() < MIN_SAMPLES {
        return None;
    }
    let (t_first, t_last) = (samples[0].0, samples[samples.len() - 1].0);
    if t_last - t_first < MIN_SPAN_S || !(t_last - t_first).is_finite() {
        return None;
    }
    let t_mid = 0.5 * (t_first + t_last);
    let tau: Vec<f64> = samples.iter().map(|s| s.0 - t_mid).collect();
    let mut keep = vec![true; samples.len()];
    let mut drag = vec![Vector3::zeros(); samples.len()];
    let mut coef = [Vector3::<f64>::zeros(); 3];
    // The inverse normal matrix of the last round (its samples are the
    // kept ones: the outliers are dropped in round 1), for the
    // acceleration's variance.
    let mut inv = Matrix3::zeros();
    for round in 0..4 {
        // Normal equations of [1, t, t^2/2], shared by the axes.
        let mut ata = Matrix3::zeros();
        let mut atb = [Vector3::<f64>::zeros(); 3];
        for (i, s) in samples.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            let row = Vector3::new(1.0, tau[i], 0.5 * tau[i] * tau[i]);
            ata += row * row.transpose();
            let y = s.1 - drag[i];
            for (axis, b) in atb.iter_mut().enumerate() {
                *b += row * y[axis];
            }
        }
        inv = ata.try_inverse()?;
        for axis in 0..3 {
            let c = inv * atb[axis];
            for (k, ck) in coef.iter_mut().enumerate() {
                ck[axis] = c[k];
            }
        }
        drag = drag_displacement(&tau, &coef, drag_k_per_m);
        if round == 1 {
            let mut norms: Vec<f64> = residuals(samples, &tau, &coef, &drag)
                .iter()
                .map(|r| r.norm())
                .collect();
            let mut sorted = norms.clone();
            sorted.sort_by(f64::total_cmp);
            let limit = (4.0 * sorted[sorted.len() / 2]).max(0.03);
            for (k, n) in norms.drain(..).enumerate() {
                keep[k] = n <= limit;
            }
            if keep.iter().filter(|k| **k).count() < MIN_SAMPLES {
                return None;
            }
        }
    }
    let r = residuals(samples, &tau, &coef, &drag);
    let kept = keep.iter().filter(|k| **k).count();
    let dof = (kept as f64 - 3.0).max(1.0);
    let (mut along, mut across, mut axis_sq) = (0.0, 0.0, Vector3::zeros());
    for (i, r) in r.iter().enumerate() {
        if !keep[i] {
            continue;
        }
        axis_sq += r.component_mul(r);
        let u = camera_m.and_then(|c| (samples[i].1 - c).try_normalize(1e-9));
        match u {
            Some(u) => {
                let a = r.dot(&u);
                along += a * a;
                across += r.norm_squared() - a * a;
            }
            None => {
                along += r.norm_squared() / 3.0;
                across += r.norm_squared() * 2.0 / 3.0;
            }
        }
    }
    let c22 = inv[(2, 2)];
    Some(ThrowFit {
        accel_mps2: coef[2],
        accel_var: axis_sq / dof * c22,
        along_sq_m2: along,
        across_sq_m2: across,
        dof,
        samples: kept,
    })
}

/// Each sample's residual from the fitted path.
fn residuals(
    samples: &[(f64, Vector3<f64>)],
    tau: &[f64],
    coef: &[Vector3<f64>; 3],
    drag: &[Vector3<f64>],
) -> Vec<Vector3<f64>> {
    samples
        .iter()
        .zip(tau)
        .zip(drag)
        .map(|((s, t), d)| s.1 - (coef[0] + coef[1] * *t + coef[2] * (0.5 * t * t) + d))
        .collect()
}

/// The displacement drag adds along the fitted path, zero with zero slope
/// at the middle (those parts belong to the fit's p0 and v0): the drag
/// acceleration integrated twice from the middle outward, in 5 ms steps.
fn drag_displacement(tau: &[f64], coef: &[Vector3<f64>; 3], k: f64) -> Vec<Vector3<f64>> {
    let accel = |t: f64| {
        let v = coef[1] + coef[2] * t;
        -v * (k * v.norm())
    };
    tau.iter()
        .map(|&target| {
            let steps = ((target.abs() / 0.005).ceil() as usize).max(1);
            let h = target / steps as f64;
            let (mut d, mut dv) = (Vector3::zeros(), Vector3::zeros());
            for j in 0..steps {
                let t = j as f64 * h;
                let (a0, a1) = (accel(t), accel(t + h));
                d += dv * h + (a0 * 2.0 + a1) * (h * h / 6.0);
                dv += (a0 + a1) * (0.5 * h);
            }
            d
        })
        .collect()
}

/// What the learner believes now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned {
    pub gravity_mps2: Vector3<f64>,
    /// Each axis's variance of `gravity_mps2`.
    pub gravity_var: Vector3<f64>,
    /// Each axis's variance of a ball's own acceleration about gravity.
    pub spread_var: Vector3<f64>,
    /// The measurement noise, once enough throws told it.
    pub sigma_along_m: Option<f64>,
    pub sigma_across_m: Option<f64>,
    /// Throws it learnt from.
    pub throws: usize,
}

impl Learned {
    /// The variance of a new ball's acceleration about `gravity_mps2`.
    pub fn residual_var(&self) -> Vector3<f64> {
        self.gravity_var + self.spread_var
    }
}

/// Gravity, the spread between balls and the noise, from the throws so far.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLearner {
    prior_mps2: Vector3<f64>,
    /// The spread between balls assumed until the throws tell it.
    prior_spread_var: f64,
    fits: Vec<ThrowFit>,
    /// Throws left out: too far off the others.
    pub outlying_throws: usize,
    learned: Learned,
    /// Learns nothing more (what another pass learnt, used as it is).
    fixed: bool,
}

impl FrameLearner {
    /// Starting from `gravity_mps2` and a spread of `spread_mps2` between balls.
    pub fn new(gravity_mps2: Vector3<f64>, spread_mps2: f64) -> FrameLearner {
        let prior_spread_var = spread_mps2 * spread_mps2;
        FrameLearner {
            prior_mps2: gravity_mps2,
            prior_spread_var,
            fits: Vec::new(),
            outlying_throws: 0,
            learned: Learned {
                gravity_mps2,
                gravity_var: Vector3::repeat(PRIOR_SIGMA_MPS2 * PRIOR_SIGMA_MPS2),
                spread_var: Vector3::repeat(prior_spread_var),
                sigma_along_m: None,
                sigma_across_m: None,
                throws: 0,
            },
            fixed: false,
        }
    }

    /// A learner that knows `learned` and learns nothing more.
    pub fn fixed(learned: Learned) -> FrameLearner {
        FrameLearner {
            learned,
            fixed: true,
            ..FrameLearner::new(learned.gravity_mps2, 0.0)
        }
    }

    pub fn learned(&self) -> Learned {
        self.learned
    }

    /// Takes a finished throw's fit; false if it was left out.
    pub fn add(&mut self, fit: ThrowFit) -> bool {
        if self.fixed
            || !(fit.accel_mps2.iter().all(|a| a.is_finite())
                && fit.accel_var.iter().all(|v| v.is_finite() && *v > 0.0))
        {
            return false;
        }
        if self.fits.len() >= MIN_FITS_FOR_GATE {
            let l = &self.learned;
            let off = (fit.accel_mps2 - l.gravity_mps2)
                .component_div(&(fit.accel_var + l.residual_var()).map(f64::sqrt));
            if off.amax() > 5.0 {
                self.outlying_throws += 1;
                return false;
            }
        }
        if self.fits.len() >= MAX_FITS {
            self.fits.remove(0);
        }
        self.fits.push(fit);
        self.relearn();
        true
    }

    fn relearn(&mut self) {
        let prior_var = PRIOR_SIGMA_MPS2 * PRIOR_SIGMA_MPS2;
        let n = self.fits.len();
        let mut spread = Vector3::repeat(self.prior_spread_var);
        let (mut g, mut g_var) = (self.prior_mps2, Vector3::repeat(prior_var));
        for _ in 0..4 {
            for axis in 0..3 {
                let (mut info, mut sum) = (1.0 / prior_var, self.prior_mps2[axis] / prior_var);
                for f in &self.fits {
                    let w = 1.0 / (f.accel_var[axis] + spread[axis]);
                    info += w;
                    sum += w * f.accel_mps2[axis];
                }
                g[axis] = sum / info;
                g_var[axis] = 1.0 / info;
            }
            // The spread: what the throws scatter beyond their own fits'
            // variance, once there are enough to tell (the prior until then,
            // blended in by the count).
            if n >= MIN_FITS_FOR_GATE {
                for axis in 0..3 {
                    let excess = self
                        .fits
                        .iter()
                        .map(|f| (f.accel_mps2[axis] - g[axis]).powi(2) - f.accel_var[axis])
                        .sum::<f64>()
                        / n as f64;
                    let w = n as f64 / (n as f64 + 10.0);
                    spread[axis] = w * excess.max(0.0) + (1.0 - w) * self.prior_spread_var;
                }
            }
        }
        let (sigma_along_m, sigma_across_m) = if n >= MIN_FITS_FOR_NOISE {
            let dof: f64 = self.fits.iter().map(|f| f.dof).sum();
            let along: f64 = self.fits.iter().map(|f| f.along_sq_m2).sum();
            let across: f64 = self.fits.iter().map(|f| f.across_sq_m2).sum();
            (
                Some((along / dof).sqrt().clamp(0.002, 0.10)),
                Some((across / (2.0 * dof)).sqrt().clamp(0.002, 0.10)),
            )
        } else {
            (None, None)
        };
        self.learned = Learned {
            gravity_mps2: g,
            gravity_var: g_var,
            spread_var: spread,
            sigma_along_m,
            sigma_across_m,
            throws: n,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::RandomStream;

    /// A flight from `p0`, `v0` under `accel` (no drag), sampled at 30 Hz for
    /// `n` frames with 1 cm noise.
    fn flight(
        rng: &mut RandomStream,
        p0: Vector3<f64>,
        v0: Vector3<f64>,
        accel: Vector3<f64>,
        n: usize,
    ) -> Vec<(f64, Vector3<f64>)> {
        (0..n)
            .map(|k| {
                let t = k as f64 / 30.0;
                let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.01;
                (10.0 + t, p0 + v0 * t + accel * (0.5 * t * t) + noise)
            })
            .collect()
    }

    #[test]
    fn one_throws_fit_finds_its_acceleration_and_drops_an_outlier() {
        let mut rng = RandomStream::new(3, "fit");
        let a = Vector3::new(0.3, -0.4, -9.7);
        let mut s = flight(
            &mut rng,
            Vector3::new(2.3, 0.0, 1.5),
            Vector3::new(-3.5, 0.1, 3.0),
            a,
            24,
        );
        s[12].1 += Vector3::new(0.0, 0.4, 0.0);
        let fit = fit_throw(&s, 0.0, None).unwrap();
        assert_eq!(fit.samples, 23);
        let err = fit.accel_mps2 - a;
        let sigma = fit.accel_var.map(f64::sqrt);
        for axis in 0..3 {
            assert!(err[axis].abs() < 4.0 * sigma[axis], "{err} {sigma}");
        }
        assert!(sigma.amax() < 0.3, "{sigma}");
        // The residuals tell the noise: 1 cm per axis.
        let per_axis = ((fit.along_sq_m2 + fit.across_sq_m2) / (3.0 * fit.dof)).sqrt();
        assert!((per_axis - 0.01).abs() < 0.003, "{per_axis}");
        // Too short a throw is not fitted.
        assert!(fit_throw(&s[..8], 0.0, None).is_none());
    }

    #[test]
    fn the_learner_finds_a_tilted_gravity_and_leaves_out_a_bounced_throw() {
        let mut rng = RandomStream::new(4, "learn");
        let g = Vector3::new(0.35, -0.25, -9.80);
        let mut learner = FrameLearner::new(Vector3::new(0.0, 0.0, -9.81), 0.15);
        for i in 0..30 {
            let spin = Vector3::new(rng.gaussian(0.0, 0.1), rng.gaussian(0.0, 0.1), 0.0);
            let v0 = Vector3::new(-3.0 - 0.05 * i as f64, 0.2, 3.2);
            let s = flight(&mut rng, Vector3::new(2.2, 0.0, 1.4), v0, g + spin, 22);
            assert!(learner.add(fit_throw(&s, 0.0, None).unwrap()));
        }
        let l = learner.learned();
        let angle = l.gravity_mps2.angle(&g).to_degrees();
        assert!(angle < 0.4, "off by {angle} degrees: {}", l.gravity_mps2);
        assert_eq!(l.throws, 30);
        let noise = l.sigma_along_m.unwrap();
        assert!((noise - 0.01).abs() < 0.002, "{noise}");
        // A throw that bounced off something: its acceleration is far off.
        let s = flight(
            &mut rng,
            Vector3::new(2.2, 0.0, 1.4),
            Vector3::new(-3.0, 0.2, 3.2),
            g + Vector3::new(0.0, 4.0, 0.0),
            22,
        );
        assert!(!learner.add(fit_throw(&s, 0.0, None).unwrap()));
        assert_eq!(learner.outlying_throws, 1);
        assert_eq!(learner.learned().throws, 30);
    }
}
