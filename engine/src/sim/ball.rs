//! Ball flight: a 7 cm, 100 g ball under gravity and quadratic air drag.
//!
//! `a = g - k |v| v` with `k = rho Cd A / (2 m)`; for the paper's balls
//! (7 cm, 100 g, Cd 0.47, air 1.2 kg/m^3) `k` is about 0.011 1/m, so drag is
//! about 3% of g at 5 m/s (docs/SIMULATION.md). The state is integrated with
//! classical Runge-Kutta at the world's 1 kHz step, which is exact for the
//! drag-free parabola and accurate to far below a millimetre with drag.
//! The floor (z = 0) bounces the ball with restitution and friction.
//!
//! A spinning ball also feels the Magnus force,
//! `a = (rho A r C / (2 m)) (omega x v)` with the lift coefficient taken
//! proportional to the spin parameter `S = r |omega| / |v|` (`C_L = S`, the
//! low-spin trend of the sphere measurements in docs/SIMULATION.md); the
//! spin is constant over a flight (its decay over a second is a few
//! percent). A backspin of 5 rev/s lifts a 5 m/s ball by about 0.13 m/s^2.
//! `gravity_mps2` is gravity in the world frame, which is the frame the
//! camera and the figure measure in: a camera mounted with a tilt makes it
//! point off -z.

use nalgebra::Vector3;

use crate::perception::BallModel;

/// Physical parameters of a ball and the air it flies through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallParams {
    pub diameter_m: f64,
    pub mass_kg: f64,
    pub drag_coefficient: f64,
    pub air_density_kg_m3: f64,
    pub gravity_mps2: Vector3<f64>,
    /// Vertical speed kept after a floor bounce.
    pub floor_restitution: f64,
    /// Horizontal speed kept after a floor bounce.
    pub floor_friction: f64,
    /// The ball's spin (angular velocity, world frame), rad/s.
    pub spin_radps: Vector3<f64>,
}

impl Default for BallParams {
    /// The paper's juggling balls (the engine's [`BallModel`] default):
    /// about 7 cm across and 100 g.
    fn default() -> Self {
        let ball = BallModel::default();
        BallParams {
            diameter_m: ball.diameter_m,
            mass_kg: ball.mass_kg,
            drag_coefficient: ball.drag_coefficient,
            air_density_kg_m3: crate::perception::AIR_DENSITY_KG_M3,
            gravity_mps2: Vector3::new(0.0, 0.0, -9.81),
            floor_restitution: 0.45,
            floor_friction: 0.7,
            spin_radps: Vector3::zeros(),
        }
    }
}

impl BallParams {
    /// The same ball in a vacuum.
    pub fn without_drag(self) -> Self {
        BallParams {
            drag_coefficient: 0.0,
            ..self
        }
    }

    pub fn radius_m(&self) -> f64 {
        0.5 * self.diameter_m
    }

    /// `k` in `a_drag = -k |v| v`, in 1/m.
    pub fn drag_k_per_m(&self) -> f64 {
        let area_m2 = std::f64::consts::PI * self.radius_m().powi(2);
        0.5 * self.air_density_kg_m3 * self.drag_coefficient * area_m2 / self.mass_kg
    }

    /// `k` in `a_magnus = k (omega x v)`, in m: `rho A r / (2 m)`.
    pub fn magnus_k_m(&self) -> f64 {
        let area_m2 = std::f64::consts::PI * self.radius_m().powi(2);
        0.5 * self.air_density_kg_m3 * area_m2 * self.radius_m() / self.mass_kg
    }

    /// Acceleration of a free ball moving at `vel_mps`.
    pub fn accel(&self, vel_mps: &Vector3<f64>) -> Vector3<f64> {
        let a = self.gravity_mps2 - vel_mps * (self.drag_k_per_m() * vel_mps.norm());
        if self.spin_radps == Vector3::zeros() {
            return a;
        }
        a + self.spin_radps.cross(vel_mps) * self.magnus_k_m()
    }
}

/// Position and velocity of a ball's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallState {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
}

/// One Runge-Kutta step of free flight.
pub fn rk4_step(params: &BallParams, s: &BallState, dt_s: f64) -> BallState {
    let a1 = params.accel(&s.vel_mps);
    let v1 = s.vel_mps;
    let v2 = s.vel_mps + a1 * (0.5 * dt_s);
    let a2 = params.accel(&v2);
    let v3 = s.vel_mps + a2 * (0.5 * dt_s);
    let a3 = params.accel(&v3);
    let v4 = s.vel_mps + a3 * dt_s;
    let a4 = params.accel(&v4);
    BallState {
        pos_m: s.pos_m + (v1 + v2 * 2.0 + v3 * 2.0 + v4) * (dt_s / 6.0),
        vel_mps: s.vel_mps + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt_s / 6.0),
    }
}

/// The drag-free closed form, for tests and for the thrower's first guess.
pub fn parabola(p0: &Vector3<f64>, v0: &Vector3<f64>, g: &Vector3<f64>, t_s: f64) -> BallState {
    BallState {
        pos_m: p0 + v0 * t_s + g * (0.5 * t_s * t_s),
        vel_mps: v0 + g * t_s,
    }
}

/// Bounces a ball that has sunk into the floor. Returns true on a bounce.
pub fn floor_contact(params: &BallParams, s: &mut BallState) -> bool {
    let r = params.radius_m();
    if s.pos_m.z >= r || s.vel_mps.z >= 0.0 {
        return false;
    }
    s.pos_m.z = r + (r - s.pos_m.z) * params.floor_restitution;
    s.vel_mps.z = -s.vel_mps.z * params.floor_restitution;
    s.vel_mps.x *= params.floor_friction;
    s.vel_mps.y *= params.floor_friction;
    if s.vel_mps.z < 0.05 {
        // Too slow to bounce again: it rolls to a stop.
        s.vel_mps.z = 0.0;
        s.pos_m.z = r;
    }
    true
}

/// Where and when a free flight crosses a height while falling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    pub t_s: f64,
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
}

/// Flies `start` freely (no obstacles but the floor is ignored) until it
/// falls through height `z_m` or `max_s` passes. Linear interpolation inside
/// the last step gives the crossing to well under a millimetre.
pub fn fly_to_height(
    params: &BallParams,
    start: &BallState,
    z_m: f64,
    dt_s: f64,
    max_s: f64,
) -> Option<Crossing> {
    let mut s = *start;
    let mut t = 0.0;
    while t < max_s {
        let next = rk4_step(params, &s, dt_s);
        if next.vel_mps.z < 0.0 && s.pos_m.z >= z_m && next.pos_m.z < z_m {
            let f = (s.pos_m.z - z_m) / (s.pos_m.z - next.pos_m.z);
            return Some(Crossing {
                t_s: t + f * dt_s,
                pos_m: s.pos_m + (next.pos_m - s.pos_m) * f,
                vel_mps: s.vel_mps + (next.vel_mps - s.vel_mps) * f,
            });
        }
        s = next;
        t += dt_s;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drag_is_about_three_percent_of_g_at_five_mps() {
        let p = BallParams::default();
        let drag = p.drag_k_per_m() * 25.0;
        assert!((drag - 0.27).abs() < 0.01, "{drag}");
    }

    #[test]
    fn backspin_lifts_a_ball_flying_toward_the_figure() {
        // Toward -x with backspin (about +y): lifted, by about 0.13 m/s^2 at
        // 5 rev/s and 5 m/s.
        let p = BallParams {
            spin_radps: Vector3::new(0.0, 5.0 * std::f64::consts::TAU, 0.0),
            ..BallParams::default()
        };
        let still = BallParams::default();
        let v = Vector3::new(-5.0, 0.0, 0.0);
        let lift = p.accel(&v) - still.accel(&v);
        assert!(lift.x.abs() < 1e-12 && lift.y.abs() < 1e-12, "{lift}");
        assert!((0.1..0.16).contains(&lift.z), "{lift}");
    }

    #[test]
    fn floor_bounce_loses_energy_and_settles() {
        let p = BallParams::default();
        let mut s = BallState {
            pos_m: Vector3::new(0.0, 0.0, 1.0),
            vel_mps: Vector3::zeros(),
        };
        let mut bounces = 0;
        for _ in 0..10_000 {
            s = rk4_step(&p, &s, 0.001);
            if floor_contact(&p, &mut s) {
                bounces += 1;
            }
        }
        assert!(bounces >= 2);
        assert!((s.pos_m.z - p.radius_m()).abs() < 1e-3);
        assert!(s.vel_mps.norm() < 0.1);
    }
}
