//! The depth sensor's faults ([`DepthModel`]): axial noise growing with
//! the square of the distance (m), part shared by a whole object;
//! quantisation in disparity steps (px); readings missing out of range.
//! Applied to every depth reading the camera renders.

use super::SimCamera;

/// Depth-sensor faults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthModel {
    pub sigma_base_m: f64,
    pub sigma_quad_per_m: f64,
    pub sigma_z0_m: f64,
    /// Share of the noise variance that a whole object shares.
    pub correlated_variance: f64,
    pub baseline_m: f64,
    pub disparity_step_px: f64,
    /// Probability that a grazing pixel has no reading.
    pub edge_dropout: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

impl Default for DepthModel {
    fn default() -> Self {
        DepthModel {
            sigma_base_m: 0.0012,
            sigma_quad_per_m: 0.0019,
            sigma_z0_m: 0.4,
            correlated_variance: 0.64,
            baseline_m: 0.075,
            disparity_step_px: 0.125,
            edge_dropout: 0.5,
            min_range_m: 0.5,
            max_range_m: 6.0,
        }
    }
}

impl DepthModel {
    /// Axial standard deviation at depth `z_m` (Nguyen et al. 2012).
    pub fn sigma_m(&self, z_m: f64) -> f64 {
        self.sigma_base_m + self.sigma_quad_per_m * (z_m - self.sigma_z0_m).powi(2)
    }
}

impl SimCamera {
    /// A depth reading for true depth `z_m`: noise, disparity quantisation,
    /// range limits; 0 for no reading.
    pub(super) fn noisy_depth(&self, z_m: f64, n_pixel: f32, n_object: f32) -> u16 {
        let d = &self.depth;
        if !(z_m >= d.min_range_m && z_m <= d.max_range_m) {
            return 0;
        }
        let c = d.correlated_variance;
        let n = (1.0 - c).sqrt() * n_pixel as f64 + c.sqrt() * n_object as f64;
        let z = z_m + d.sigma_m(z_m) * n;
        let fb = self.model.fx * d.baseline_m;
        let disparity = (fb / z / d.disparity_step_px).round() * d.disparity_step_px;
        if disparity <= 0.0 {
            return 0;
        }
        let zq = fb / disparity;
        (zq / self.model.depth_unit_m).round().clamp(0.0, 65535.0) as u16
    }
}
