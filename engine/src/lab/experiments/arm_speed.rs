//! The arm-speed experiment: the left arm's top palm speeds, from the
//! figure file alone.
//!
//! For catching moves: horizontal directions, from poses sampled around
//! `ready` (the arm joints each within ±0.35 rad), with the smallest joint
//! velocities that give the direction (pseudo-inverse of the arm's
//! Jacobian), scaled until one joint reaches its velocity limit. For the
//! throwing arc: shoulder, elbow and wrist pitch all at their velocity
//! limits, turning the palm forward and up. Both in m/s, beside the
//! figure's hand speed cap.

use std::path::PathBuf;

use nalgebra::{DMatrix, DVector, Vector3};
use serde::Serialize;

use crate::figure::{Figure, JointGroup, Pose};
use crate::rng::RandomStream;

use super::ExperimentError;

/// The figure and the poses to sample.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSpeedSetup {
    pub figure: PathBuf,
    /// Poses sampled around `ready`.
    pub samples: usize,
    pub seed: u64,
}

/// The palm's top speeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmSpeedReport {
    pub catching_moves_mps: CatchingMoves,
    pub throwing_arc_mps: f64,
    /// The figure file's `hand_speed_max_mps`.
    pub hand_speed_cap_mps: f64,
}

/// The top speeds of catching moves over the sampled poses and directions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CatchingMoves {
    pub samples: usize,
    pub median: f64,
    pub p90: f64,
    pub max: f64,
}

/// Runs the arm-speed experiment.
pub fn run(setup: &ArmSpeedSetup) -> Result<ArmSpeedReport, ExperimentError> {
    let f = Figure::load(&setup.figure)?;
    Ok(measure(&f, setup.samples, setup.seed))
}

/// The palm's top speeds of figure `f`, over `samples` poses.
pub fn measure(f: &Figure, samples: usize, seed: u64) -> ArmSpeedReport {
    let ready = f.pose("ready").cloned().unwrap_or_else(|| f.rest_pose());
    let chain = &f.left_arm;
    // Catching uses the arm and fingers only (paper II-E): the body joints
    // of the chain stay still.
    let arm: Vec<usize> = chain
        .links
        .iter()
        .enumerate()
        .filter(|(_, l)| f.joint(l.joint).group == JointGroup::LeftArm)
        .map(|(k, _)| k)
        .collect();
    let mut rng = RandomStream::new(seed, "arm-speed");
    let mut catching = Vec::with_capacity(samples);
    for _ in 0..samples {
        let mut pose = ready.clone();
        for &k in &arm {
            let j = chain.links[k].joint;
            let lim = f.joint(j);
            pose.set(j, lim.clamp(pose.get(j) + rng.range(-0.35, 0.35)));
        }
        let angle = rng.range(0.0, std::f64::consts::TAU);
        let dir = Vector3::new(angle.cos(), angle.sin(), 0.0);
        catching.push(max_speed_along(f, &pose, &arm, &dir));
    }
    catching.sort_by(f64::total_cmp);
    // NaN (printed `null`) with no samples.
    let pct = |p: f64| super::super::report::quantile(&catching, p);

    // The throwing arc: the pitch joints (axes along -y) all at their limits,
    // turning the palm forward and up.
    let jac = chain.jacobian(&ready);
    let mut qdot = Pose {
        rad: vec![0.0; f.dof()],
    };
    for &k in &arm {
        let link = &chain.links[k];
        if link.axis.y.abs() > 0.99 {
            qdot.set(
                link.joint,
                f.joint(link.joint).max_velocity_rad_s * -link.axis.y.signum(),
            );
        }
    }
    let mut throw = Vector3::zeros();
    for (k, link) in chain.links.iter().enumerate() {
        throw += jac.column(k) * qdot.get(link.joint);
    }
    ArmSpeedReport {
        catching_moves_mps: CatchingMoves {
            samples,
            median: pct(0.5),
            p90: pct(0.9),
            max: pct(1.0),
        },
        throwing_arc_mps: throw.norm(),
        hand_speed_cap_mps: f.hand_speed_max_mps,
    }
}

/// The fastest the palm can move along `dir` with the smallest joint
/// velocities that produce that direction (pseudo-inverse), scaled until one
/// joint reaches its velocity limit.
fn max_speed_along(f: &Figure, pose: &Pose, arm: &[usize], dir: &Vector3<f64>) -> f64 {
    let jac = f.left_arm.jacobian(pose);
    let sub = DMatrix::from_fn(3, arm.len(), |r, c| jac[(r, arm[c])]);
    let Ok(pinv) = sub.pseudo_inverse(1e-9) else {
        return 0.0;
    };
    let q = pinv * DVector::from_column_slice(dir.as_slice());
    let mut scale = f64::INFINITY;
    for (c, &k) in arm.iter().enumerate() {
        let vmax = f.joint(f.left_arm.links[k].joint).max_velocity_rad_s;
        if q[c].abs() > 1e-12 {
            scale = scale.min(vmax / q[c].abs());
        }
    }
    scale
}
