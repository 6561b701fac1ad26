//! Locally weighted linear models: the paper's linear IK, fitted around each
//! query.
//!
//! For a target `x`, every calibration sample gets the weight
//! `exp(-|x - x_k|^2 / (2 h^2))` and a weighted ridge regression centred at
//! `x` gives the joint angles there as its intercept. It keeps the paper's
//! advantages (data-driven, no camera-to-robot calibration, a closed-form
//! solve, no iteration) while following the arm's curvature, so the region
//! where the hand goes where it is sent is wider. Far from the data (too
//! little weight) the bandwidth doubles until enough samples count, which
//! extrapolates like the nearest local model.

use super::{Calibration, fit};

/// Samples' total weight below which the bandwidth widens.
const MIN_WEIGHT: f64 = 6.0;

/// The arm's joint angles for the ball at `x`.
pub fn solve(cal: &Calibration, x: [f64; 3]) -> Vec<f64> {
    let xs: Vec<[f64; 3]> = cal.samples.iter().map(|s| s.pos_m).collect();
    let ths: Vec<Vec<f64>> = cal.samples.iter().map(|s| s.joints_rad.clone()).collect();
    let mut h = cal.local_bandwidth_m;
    let mut weights = vec![0.0; xs.len()];
    for _ in 0..8 {
        let mut total = 0.0;
        for (w, p) in weights.iter_mut().zip(&xs) {
            let d2 = (p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2);
            *w = (-d2 / (2.0 * h * h)).exp();
            total += *w;
        }
        if total >= MIN_WEIGHT {
            break;
        }
        h *= 2.0;
    }
    // The ridge factor scales with the total weight's size so that it stays
    // "small" relative to the data, as in the global fit.
    match fit::weighted(&xs, &ths, Some(&weights), cal.lambda, Some(x)) {
        Some(c) => (0..c.ncols()).map(|j| c[(3, j)]).collect(),
        None => fit::evaluate(&cal.linear, x, [0.0; 3])
            .iter()
            .copied()
            .collect(),
    }
}
