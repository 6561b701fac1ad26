//! The guest: a person on a 42 cm stool in front of the figure (2.5 m in the
//! paper).
//!
//! Their head sways slowly (a sum of seeded sinusoids, a few centimetres at
//! 0.1-0.6 Hz, the kind of motion the figure's gaze must follow), they throw
//! underhand with their right hand, and they catch a ball that comes within
//! arm's reach of their chest.

use nalgebra::Vector3;

use crate::rng::RandomStream;

/// Where the guest stands and how they move.
#[derive(Debug, Clone)]
pub struct Guest {
    /// Distance from the figure along +x, metres.
    pub distance_m: f64,
    /// Sideways offset, metres.
    pub lateral_m: f64,
    pub stool_height_m: f64,
    /// Eye height above the stool's top.
    pub head_height_m: f64,
    /// Height of an underhand release above the stool's top.
    pub release_height_m: f64,
    /// How far from the chest a ball can be caught.
    pub reach_m: f64,
    /// (amplitude m, frequency Hz, phase rad) per axis.
    sway: [[(f64, f64, f64); 2]; 3],
}

impl Guest {
    /// A guest `distance_m` in front of the figure with a seeded sway.
    pub fn new(seed: u64, distance_m: f64) -> Guest {
        let mut rng = RandomStream::new(seed, "guest");
        let mut sway = [[(0.0, 0.0, 0.0); 2]; 3];
        let amplitude_m = [0.03, 0.04, 0.01];
        for (axis, waves) in sway.iter_mut().enumerate() {
            for w in waves.iter_mut() {
                *w = (
                    amplitude_m[axis] * rng.range(0.4, 1.0),
                    rng.range(0.1, 0.6),
                    rng.range(0.0, std::f64::consts::TAU),
                );
            }
        }
        Guest {
            distance_m,
            lateral_m: 0.0,
            stool_height_m: 0.42,
            head_height_m: 0.80,
            release_height_m: 0.70,
            reach_m: 0.55,
            sway,
        }
    }

    /// The centre of the guest's head at time `t_s`.
    pub fn head_m(&self, t_s: f64) -> Vector3<f64> {
        let mut offset = [0.0; 3];
        for (axis, waves) in self.sway.iter().enumerate() {
            for &(a, f, phase) in waves {
                offset[axis] += a * (std::f64::consts::TAU * f * t_s + phase).sin();
            }
        }
        Vector3::new(
            self.distance_m + offset[0],
            self.lateral_m + offset[1],
            self.stool_height_m + self.head_height_m + offset[2],
        )
    }

    /// The head's centre without the sway.
    pub fn rest_head_m(&self) -> Vector3<f64> {
        Vector3::new(
            self.distance_m,
            self.lateral_m,
            self.stool_height_m + self.head_height_m,
        )
    }

    /// Where the right hand lets go of an underhand throw.
    pub fn release_point_m(&self, t_s: f64) -> Vector3<f64> {
        let head = self.head_m(t_s);
        // The right hand is on the guest's +y side (they face -x), a little
        // in front of the body.
        Vector3::new(
            head.x - 0.25,
            head.y + 0.18,
            self.stool_height_m + self.release_height_m,
        )
    }

    /// The chest, the centre of the guest's catching reach.
    pub fn chest_m(&self, t_s: f64) -> Vector3<f64> {
        let head = self.head_m(t_s);
        Vector3::new(head.x - 0.15, head.y, head.z - 0.35)
    }

    /// True if a ball at `pos_m` is within the guest's reach.
    pub fn can_catch(&self, t_s: f64, pos_m: &Vector3<f64>) -> bool {
        (pos_m - self.chest_m(t_s)).norm() <= self.reach_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_head_sways_a_few_centimetres_around_the_stool_position() {
        let g = Guest::new(4, 2.5);
        let mut lo = Vector3::repeat(f64::MAX);
        let mut hi = Vector3::repeat(f64::MIN);
        for k in 0..3000 {
            let h = g.head_m(k as f64 * 0.01);
            lo = lo.inf(&h);
            hi = hi.sup(&h);
        }
        let span = hi - lo;
        assert!(span.x > 0.01 && span.x < 0.13, "{span:?}");
        assert!(span.y > 0.01 && span.y < 0.17, "{span:?}");
        assert!(((lo.z + hi.z) / 2.0 - 1.22).abs() < 0.03);
    }
}
