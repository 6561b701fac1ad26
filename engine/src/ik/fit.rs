//! Ridge regression: the paper's fit of one linear model per joint.
//!
//! For inputs `X` (one row `[x y z 1]` per sample) and a joint's angles
//! `Theta_i`, `alpha_i = (X^T X + lambda I)^-1 X^T Theta_i` (paper II-E-1).
//! All joints share `X`, so one solve gives every joint's coefficients.
//! [`weighted`] is the same with a weight per sample (the local models).

use nalgebra::{DMatrix, DVector, Matrix4, Vector4};

/// Coefficients (4 per joint, `[a_x, a_y, a_z, a_0]`) fitted to `xs`
/// (positions) and `thetas` (one row of joint angles per sample).
pub fn ridge(xs: &[[f64; 3]], thetas: &[Vec<f64>], lambda: f64) -> Option<DMatrix<f64>> {
    weighted(xs, thetas, None, lambda, None)
}

/// Weighted ridge regression. With `centre`, inputs are taken relative to
/// it (the local models' own origin), which keeps the normal equations well
/// conditioned; the returned coefficients are then for `[x - c, 1]`.
pub fn weighted(
    xs: &[[f64; 3]],
    thetas: &[Vec<f64>],
    weights: Option<&[f64]>,
    lambda: f64,
    centre: Option<[f64; 3]>,
) -> Option<DMatrix<f64>> {
    let n_joints = thetas.first()?.len();
    let c = centre.unwrap_or([0.0; 3]);
    let mut xtx = Matrix4::<f64>::zeros();
    let mut xtt = DMatrix::<f64>::zeros(4, n_joints);
    for (k, (x, th)) in xs.iter().zip(thetas).enumerate() {
        let w = weights.map_or(1.0, |w| w[k]);
        if w == 0.0 {
            continue;
        }
        let row = Vector4::new(x[0] - c[0], x[1] - c[1], x[2] - c[2], 1.0);
        xtx += row * row.transpose() * w;
        for j in 0..n_joints {
            for r in 0..4 {
                xtt[(r, j)] += w * row[r] * th[j];
            }
        }
    }
    let a = xtx + Matrix4::identity() * lambda;
    let inv = a.try_inverse()?;
    let inv = DMatrix::from_iterator(4, 4, inv.iter().copied());
    Some(inv * xtt)
}

/// The joint angles the coefficients give at `x` (relative to `centre`).
pub fn evaluate(coeffs: &DMatrix<f64>, x: [f64; 3], centre: [f64; 3]) -> DVector<f64> {
    let row = DVector::from_vec(vec![
        x[0] - centre[0],
        x[1] - centre[1],
        x[2] - centre[2],
        1.0,
    ]);
    coeffs.transpose() * row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_linear_map_is_recovered() {
        // theta_0 = 2x - y + 0.5z + 0.1, theta_1 = -x + 3z - 0.2
        let mut xs = Vec::new();
        let mut ths = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..3 {
                    let (x, y, z) = (0.3 + 0.1 * i as f64, 0.1 * j as f64, 1.6 + 0.1 * k as f64);
                    xs.push([x, y, z]);
                    ths.push(vec![2.0 * x - y + 0.5 * z + 0.1, -x + 3.0 * z - 0.2]);
                }
            }
        }
        let a = ridge(&xs, &ths, 1e-9).unwrap();
        let expect = [[2.0, -1.0, 0.5, 0.1], [-1.0, 0.0, 3.0, -0.2]];
        for (j, e) in expect.iter().enumerate() {
            for r in 0..4 {
                assert!(
                    (a[(r, j)] - e[r]).abs() < 1e-6,
                    "joint {j} coefficient {r}: {}",
                    a[(r, j)]
                );
            }
        }
        let th = evaluate(&a, [0.45, 0.2, 1.7], [0.0; 3]);
        assert!((th[0] - (0.9 - 0.2 + 0.85 + 0.1)).abs() < 1e-6);
    }

    #[test]
    fn the_ridge_term_makes_degenerate_data_solvable() {
        // Every sample on one line: X^T X is singular (rank 2).
        let xs: Vec<[f64; 3]> = (0..10)
            .map(|i| [0.1 * i as f64, 0.2 * i as f64, 0.3 * i as f64])
            .collect();
        let ths: Vec<Vec<f64>> = xs.iter().map(|x| vec![x[0] + x[1]]).collect();
        assert!(
            ridge(&xs, &ths, 0.0).is_none() || {
                // Numerically singular: the plain solve blows up or is garbage.
                let a = ridge(&xs, &ths, 0.0).unwrap();
                a.iter().any(|v| !v.is_finite() || v.abs() > 1e6)
            }
        );
        let a = ridge(&xs, &ths, 1e-3).unwrap();
        assert!(a.iter().all(|v| v.is_finite() && v.abs() < 10.0), "{a}");
        // Along the line it still predicts well.
        let th = evaluate(&a, [0.5, 1.0, 1.5], [0.0; 3]);
        assert!((th[0] - 1.5).abs() < 0.01, "{}", th[0]);
    }
}
