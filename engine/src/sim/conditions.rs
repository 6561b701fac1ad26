//! How kind the simulated world is: the conditions the experiments run in.
//!
//! The default world is kind: balls without spin, gravity along -z in the
//! frame the camera and the figure measure in, a sharp image, a thrower in
//! a dark blue shirt. [`Conditions::hard`] takes those gifts away, as a
//! rehearsal hall does:
//!
//! - **spin**: every throw carries backspin of 2-8 rev/s about an axis
//!   within 40 degrees of the throw's horizontal normal (sidespin beside
//!   it), so the Magnus force (docs/SIMULATION.md) bends each flight by its
//!   own 0.05-0.2 m/s^2;
//! - **a tilted measuring frame**: the camera was mounted 2.5 degrees off
//!   (about a seeded horizontal axis), so in the frame it and the figure
//!   measure in, gravity is not -z;
//! - **motion blur**: each frame integrates an 8 ms exposure, so a fast
//!   ball is a smear of paler colour over the background;
//! - **a shirt of the ball's colour**: the thrower wears red, so a ball
//!   leaving the hand is seen against a large patch of its own colour.
//!
//! The prediction experiment can also measure without the camera, with a
//! [`RaySensor`]: the true centre plus noise shaped along the camera's rays
//! (2 cm along, 0.6 cm across) and 2% outliers.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Rotation3, Unit, Vector3};

use crate::rng::RandomStream;

/// What the simulated world does to the engine.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    pub name: ConditionsName,
    /// Backspin per throw, drawn uniformly in this range, rev/s (`(0, 0)`:
    /// no spin).
    pub spin_rps: (f64, f64),
    /// How far the measuring frame's z leans from straight up, degrees.
    pub gravity_tilt_deg: f64,
    /// The camera's exposure, over which a frame is integrated (0: sharp).
    pub exposure_ms: f64,
    /// The thrower's shirt, when it is of a ball colour.
    pub shirt_color: Option<String>,
}

/// The named sets of conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConditionsName {
    Kind,
    Hard,
}

impl FromStr for ConditionsName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "kind" => Ok(ConditionsName::Kind),
            "hard" => Ok(ConditionsName::Hard),
            _ => Err(format!("unknown conditions `{s}` (expected kind or hard)")),
        }
    }
}

impl fmt::Display for ConditionsName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ConditionsName::Kind => "kind",
            ConditionsName::Hard => "hard",
        })
    }
}

impl Default for Conditions {
    fn default() -> Self {
        Conditions::kind()
    }
}

/// Gravity's magnitude, m/s^2.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.81;

impl Conditions {
    /// The simulator as it always was.
    pub fn kind() -> Conditions {
        Conditions {
            name: ConditionsName::Kind,
            spin_rps: (0.0, 0.0),
            gravity_tilt_deg: 0.0,
            exposure_ms: 0.0,
            shirt_color: None,
        }
    }

    /// Spin, a 2.5 degree tilt, an 8 ms exposure and a red shirt.
    pub fn hard() -> Conditions {
        Conditions {
            name: ConditionsName::Hard,
            spin_rps: (2.0, 8.0),
            gravity_tilt_deg: 2.5,
            exposure_ms: 8.0,
            shirt_color: Some("red".to_string()),
        }
    }

    pub fn named(name: ConditionsName) -> Conditions {
        match name {
            ConditionsName::Kind => Conditions::kind(),
            ConditionsName::Hard => Conditions::hard(),
        }
    }

    /// Gravity in the measuring frame: -z leaned by the tilt about a
    /// horizontal axis whose direction the seed draws.
    pub fn gravity_mps2(&self, seed: u64) -> Vector3<f64> {
        let down = Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_MPS2);
        if self.gravity_tilt_deg == 0.0 {
            return down;
        }
        let azimuth = RandomStream::new(seed, "mount tilt").range(0.0, std::f64::consts::TAU);
        let axis = Unit::new_normalize(Vector3::new(azimuth.cos(), azimuth.sin(), 0.0));
        Rotation3::from_axis_angle(&axis, self.gravity_tilt_deg.to_radians()) * down
    }

    /// A throw's spin (rad/s) for a release velocity `vel_mps`: backspin
    /// about the horizontal normal of the throw, leaned toward sidespin.
    pub fn draw_spin_radps(&self, rng: &mut RandomStream, vel_mps: &Vector3<f64>) -> Vector3<f64> {
        let (lo, hi) = self.spin_rps;
        if hi <= 0.0 {
            return Vector3::zeros();
        }
        let rate = rng.range(lo, hi) * std::f64::consts::TAU;
        let lean = rng.range(-40f64, 40.0).to_radians();
        let along = Vector3::new(vel_mps.x, vel_mps.y, 0.0);
        let Some(along) = along.try_normalize(1e-9) else {
            return Vector3::zeros();
        };
        let back = along.cross(&Vector3::z());
        let axis = Rotation3::from_axis_angle(&Unit::new_unchecked(along), lean) * back;
        axis * rate
    }
}

/// A sensor without a camera: the ball's true centre with noise shaped
/// along the camera's rays, and now and then an outlier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaySensor {
    pub camera_m: Vector3<f64>,
    pub sigma_along_m: f64,
    pub sigma_across_m: f64,
    /// The share of measurements that are outliers (a detection somewhere
    /// else: 10-60 cm off in a random direction).
    pub outlier_fraction: f64,
}

impl RaySensor {
    /// 2 cm along the ray, 0.6 cm across, 2% outliers.
    pub fn hard(camera_m: Vector3<f64>) -> RaySensor {
        RaySensor {
            camera_m,
            sigma_along_m: 0.02,
            sigma_across_m: 0.006,
            outlier_fraction: 0.02,
        }
    }

    /// One measurement of a ball whose centre is at `truth_m`.
    pub fn measure(&self, rng: &mut RandomStream, truth_m: &Vector3<f64>) -> Vector3<f64> {
        let Some(u) = (truth_m - self.camera_m).try_normalize(1e-9) else {
            return *truth_m;
        };
        let a = u
            .cross(&Vector3::z())
            .try_normalize(1e-9)
            .unwrap_or(Vector3::x());
        let b = u.cross(&a);
        let noise = u * rng.gaussian(0.0, self.sigma_along_m)
            + a * rng.gaussian(0.0, self.sigma_across_m)
            + b * rng.gaussian(0.0, self.sigma_across_m);
        if rng.chance(self.outlier_fraction) {
            let dir = Vector3::new(rng.normal(), rng.normal(), rng.normal())
                .try_normalize(1e-9)
                .unwrap_or(Vector3::x());
            return truth_m + dir * rng.range(0.10, 0.60);
        }
        truth_m + noise
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hard_frame_leans_gravity_by_its_tilt_and_keeps_its_size() {
        let g = Conditions::hard().gravity_mps2(7);
        let angle = g.angle(&-Vector3::z()).to_degrees();
        assert!((angle - 2.5).abs() < 1e-9, "{angle}");
        assert!((g.norm() - STANDARD_GRAVITY_MPS2).abs() < 1e-9);
        assert_eq!(
            Conditions::kind().gravity_mps2(7),
            Vector3::new(0.0, 0.0, -9.81)
        );
    }

    #[test]
    fn spin_is_mostly_backspin_at_the_drawn_rate() {
        let hard = Conditions::hard();
        let mut rng = RandomStream::new(1, "t");
        let v = Vector3::new(-4.0, 0.5, 2.0);
        for _ in 0..100 {
            let w = hard.draw_spin_radps(&mut rng, &v);
            let rps = w.norm() / std::f64::consts::TAU;
            assert!((2.0..=8.0).contains(&rps), "{rps}");
            // Backspin: the Magnus force lifts the ball.
            assert!(w.cross(&v).z > 0.0, "{w}");
        }
        assert_eq!(
            Conditions::kind().draw_spin_radps(&mut rng, &v),
            Vector3::zeros()
        );
    }

    #[test]
    fn ray_noise_is_larger_along_the_ray() {
        let sensor = RaySensor {
            outlier_fraction: 0.0,
            ..RaySensor::hard(Vector3::zeros())
        };
        let mut rng = RandomStream::new(1, "t");
        let truth = Vector3::new(0.0, 2.5, 0.0);
        let (mut along, mut across) = (0.0, 0.0);
        for _ in 0..4000 {
            let e = sensor.measure(&mut rng, &truth) - truth;
            along += e.y * e.y;
            across += e.x * e.x;
        }
        let (along, across) = ((along / 4000.0f64).sqrt(), (across / 4000.0f64).sqrt());
        assert!((along - 0.02).abs() < 0.002, "{along}");
        assert!((across - 0.006).abs() < 0.0006, "{across}");
    }
}
