//! The calibration plan: the predetermined grid of arm postures the IK's
//! calibration run (`crate::ik::procedure::CalibrationRun`) steps through,
//! and the choice of IK model: what a figure file says of its IK. The IK
//! reads them from here (the dependency runs from `ik/` to `figure/`).
//!
//! The figure file's `calibration:` section names a base pose and up to
//! eight axes, each adding joint offsets (rad per unit of the axis) over its
//! range in `steps` steps; the figure's validation builds a
//! [`CalibrationPlan`] from it and checks every posture against the joint
//! limits. Times in seconds, angles in radians.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{JointId, Pose};

/// Which inverse kinematics the engine uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum IkKind {
    /// The paper's single linear model per joint.
    Linear,
    /// Locally weighted linear models.
    #[default]
    Local,
}

/// One axis of the calibration grid.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationAxis {
    pub name: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    pub joints: Vec<(JointId, f64)>,
}

/// The predetermined calibration trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationPlan {
    pub pose: Pose,
    pub settle_s: f64,
    pub measure_s: f64,
    pub axes: Vec<CalibrationAxis>,
}

impl CalibrationPlan {
    /// Every posture of the grid, in a serpentine order (each step moves
    /// one axis by one step).
    pub fn postures(&self) -> Vec<Pose> {
        let mut out = Vec::new();
        let mut index = vec![0usize; self.axes.len()];
        let total: usize = self.axes.iter().map(|a| a.steps).product();
        let mut forward = vec![true; self.axes.len()];
        for n in 0..total {
            let mut pose = self.pose.clone();
            for (a, &i) in self.axes.iter().zip(&index) {
                let value = a.from + (a.to - a.from) * i as f64 / (a.steps - 1) as f64;
                for &(j, d) in &a.joints {
                    pose.set(j, pose.get(j) + value * d);
                }
            }
            out.push(pose);
            if n + 1 == total {
                break;
            }
            // Advance the first axis; at its end turn back and step the next.
            let mut k = 0;
            loop {
                let a = &self.axes[k];
                if forward[k] && index[k] + 1 < a.steps {
                    index[k] += 1;
                    break;
                }
                if !forward[k] && index[k] > 0 {
                    index[k] -= 1;
                    break;
                }
                forward[k] = !forward[k];
                k += 1;
            }
        }
        out
    }
}
