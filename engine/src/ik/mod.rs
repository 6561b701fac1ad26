//! Inverse kinematics learned from the camera: a hand target to joint angles.
//!
//! The paper (II-E-1) maps a desired hand position in the camera's world
//! frame straight to joint angles with one linear model per joint, fitted by
//! ridge regression to a calibration run in which the hand, carrying a ball
//! on its open palm, steps through a predetermined trajectory while the
//! vision system watches. No camera-to-robot calibration, no iteration at
//! run time. skyshow keeps that model ([`IkKind::Linear`]) and adds
//! locally weighted linear models ([`IkKind::Local`], [`local`]): the same
//! data, the same closed-form solve, but fitted around each query, so the
//! map follows the arm's curvature over a wider region.
//!
//! Files: [`fit`] (ridge regression), [`local`] (the local models),
//! [`plan`] (the calibration grid a figure file describes),
//! [`procedure`] (the calibration run and the reference-grid evaluation as
//! controllers in the 30 Hz loop), [`map`] (error maps and their PNG).
//! A [`Calibration`] is what `skyshow calibrate` writes and the engine loads.

pub mod fit;
pub mod local;
pub mod map;
pub mod procedure;

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, Diagnostics, YamlLocator};
use crate::figure::{Figure, JointId, Pose};
use crate::yaml_path;

pub use crate::figure::calibration::{CalibrationAxis, CalibrationPlan, IkKind};

/// Errors from calibration files and fitting.
#[derive(Debug, thiserror::Error)]
pub enum IkError {
    #[error("{0}")]
    Invalid(Diagnostics),
    #[error("the calibration has too few samples ({0}) to fit a model")]
    TooFewSamples(usize),
    #[error("the ridge regression is singular (lambda {0}): the samples do not span space")]
    Singular(f64),
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// One calibration sample: where the camera saw the ball on the palm, and
/// the arm's joint angles then.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub pos_m: [f64; 3],
    pub joints_rad: Vec<f64>,
}

/// A fitted calibration: the data and both models.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub figure: String,
    pub joints: Vec<JointId>,
    pub joint_names: Vec<String>,
    pub plane_z_m: f64,
    pub lambda: f64,
    pub local_bandwidth_m: f64,
    pub samples: Vec<Sample>,
    /// 4 x joints: `[a_x, a_y, a_z, a_0]` per joint.
    pub linear: DMatrix<f64>,
    /// Gravity in the camera's world frame, if estimated (prediction).
    pub gravity_mps2: Option<[f64; 3]>,
    /// The evaluation `skyshow calibrate` made (kept for reference).
    pub evaluation: Option<serde_json::Value>,
}

/// A calibration file's size caps.
pub const MAX_JOINTS: usize = 64;
pub const MAX_SAMPLES: usize = 100_000;

/// Default ridge factor: "a small ridge factor" (paper II-E-1).
pub const DEFAULT_LAMBDA: f64 = 1e-4;
/// Default width of the local models' Gaussian weights.
pub const DEFAULT_BANDWIDTH_M: f64 = 0.05;

impl Calibration {
    /// Fits the linear model to `samples` of the arm `joints`.
    pub fn fit(
        figure: &Figure,
        joints: Vec<JointId>,
        samples: Vec<Sample>,
        plane_z_m: f64,
        lambda: f64,
    ) -> Result<Calibration, IkError> {
        if samples.len() < 8 {
            return Err(IkError::TooFewSamples(samples.len()));
        }
        let xs: Vec<[f64; 3]> = samples.iter().map(|s| s.pos_m).collect();
        let ths: Vec<Vec<f64>> = samples.iter().map(|s| s.joints_rad.clone()).collect();
        let linear = fit::ridge(&xs, &ths, lambda).ok_or(IkError::Singular(lambda))?;
        Ok(Calibration {
            figure: figure.name.clone(),
            joint_names: joints
                .iter()
                .map(|&j| figure.joint(j).name.clone())
                .collect(),
            joints,
            plane_z_m,
            lambda,
            local_bandwidth_m: DEFAULT_BANDWIDTH_M,
            samples,
            linear,
            gravity_mps2: None,
            evaluation: None,
        })
    }

    /// The model of `kind`, ready to solve.
    pub fn model(&self, kind: IkKind) -> Ik<'_> {
        Ik {
            calibration: self,
            kind,
        }
    }

    /// Reads a calibration file and checks it against `figure`.
    pub fn load(path: &Path, figure: &Figure) -> Result<Calibration, IkError> {
        let text =
            crate::diag::read_text(path, crate::diag::caps::CALIBRATION_BYTES).map_err(|e| {
                IkError::Invalid(Diagnostics(vec![Diagnostic::file_error(
                    path,
                    format!("cannot read calibration file: {e}"),
                )]))
            })?;
        Self::from_str(path, &text, figure)
    }

    pub fn from_str(path: &Path, text: &str, figure: &Figure) -> Result<Calibration, IkError> {
        let file: CalibrationFile =
            crate::diag::parse_yaml(path, text).map_err(IkError::Invalid)?;
        let loc = YamlLocator::new(path, text);
        let mut c = crate::diag::Checks::new(&loc);
        c.count(
            yaml_path!["joints"],
            file.joints.len(),
            MAX_JOINTS,
            "joints",
        );
        c.count(
            yaml_path!["samples"],
            file.samples.len(),
            MAX_SAMPLES,
            "samples",
        );
        if !c.diags.is_empty() {
            return Err(IkError::Invalid(c.diags));
        }
        c.range(yaml_path!["plane_z_m"], file.plane_z_m, 0.0, 5.0, "m");
        c.range(yaml_path!["lambda"], file.lambda, 0.0, 1e3, "");
        c.positive(
            yaml_path!["local_bandwidth_m"],
            file.local_bandwidth_m,
            2.0,
            "m",
        );
        if let Some(g) = file.gravity_mps2 {
            let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
            if norm > 0.0 && -g[2] / norm < 0.7 {
                c.fail(
                    yaml_path!["gravity_mps2"],
                    format!(
                        "gravity_mps2 points {:.0} degrees away from straight down: a camera frame tilted that far is a mistake (z is up in the world frame)",
                        (-g[2] / norm).clamp(-1.0, 1.0).acos().to_degrees()
                    ),
                );
            }
            if !(5.0..=15.0).contains(&norm) {
                c.fail(
                    yaml_path!["gravity_mps2"],
                    format!(
                        "gravity_mps2 must be about 9.81 m/s^2 long (5 to 15), this one is {norm:.3}"
                    ),
                );
            }
        }
        let n = file.joints.len();
        for (i, row) in file.samples.iter().enumerate() {
            if row.len() == 3 + n
                && (row[..3].iter().any(|v| v.abs() > 10.0)
                    || row[3..]
                        .iter()
                        .any(|v| v.abs() > crate::figure::ranges::JOINT_RAD))
            {
                c.fail(
                    yaml_path!["samples", i],
                    "a sample's position must be within 10 m and its angles within two turns",
                );
            }
        }
        let mut diags = c.diags;
        if file.figure != figure.name {
            diags.push(loc.error(
                yaml_path!["figure"],
                format!(
                    "this calibration is for the figure `{}`, not `{}`",
                    file.figure, figure.name
                ),
            ));
        }
        let mut joints = Vec::new();
        for (i, name) in file.joints.iter().enumerate() {
            match figure.joint_id(name) {
                Some(j) => joints.push(j),
                None => diags.push(loc.error(
                    yaml_path!["joints", i],
                    format!(
                        "unknown joint `{name}` (not in {})",
                        figure.source.display()
                    ),
                )),
            }
        }
        let n = file.joints.len();
        let mut samples = Vec::new();
        for (i, row) in file.samples.iter().enumerate() {
            if row.len() != 3 + n {
                diags.push(loc.error(
                    yaml_path!["samples", i],
                    format!(
                        "a sample is [x_m, y_m, z_m] and one angle per joint: {} numbers, found {}",
                        3 + n,
                        row.len()
                    ),
                ));
                continue;
            }
            if row.iter().any(|v| !v.is_finite()) {
                diags.push(loc.error(yaml_path!["samples", i], "a sample has a non-finite number"));
                continue;
            }
            samples.push(Sample {
                pos_m: [row[0], row[1], row[2]],
                joints_rad: row[3..].to_vec(),
            });
        }
        let mut linear = DMatrix::zeros(4, n);
        for (j, name) in file.joints.iter().enumerate() {
            match file.linear.get(name) {
                Some(c) if c.len() == 4 && c.iter().all(|v| v.is_finite() && v.abs() <= 1e3) => {
                    for r in 0..4 {
                        linear[(r, j)] = c[r];
                    }
                }
                Some(_) => diags.push(loc.error(
                    yaml_path!["linear", name],
                    format!("joint `{name}`'s linear model must be 4 numbers [a_x, a_y, a_z, a_0], each within 1000"),
                )),
                None => diags.push(loc.error(
                    yaml_path!["linear"],
                    format!("the linear model has no coefficients for joint `{name}`"),
                )),
            }
        }
        for name in file.linear.keys() {
            if !file.joints.contains(name) {
                diags.push(loc.error(
                    yaml_path!["linear", name],
                    format!("`{name}` has coefficients but is not in `joints`"),
                ));
            }
        }

        if samples.len() < 8 && diags.is_empty() {
            diags.push(loc.error(
                yaml_path!["samples"],
                format!("too few samples ({})", samples.len()),
            ));
        }
        if !diags.is_empty() {
            return Err(IkError::Invalid(diags));
        }
        Ok(Calibration {
            figure: file.figure,
            joints,
            joint_names: file.joints,
            plane_z_m: file.plane_z_m,
            lambda: file.lambda,
            local_bandwidth_m: file.local_bandwidth_m,
            samples,
            linear,
            gravity_mps2: file.gravity_mps2,
            evaluation: file.evaluation,
        })
    }

    /// Writes the calibration file; refuses one with a non-finite number
    /// (a calibration run gone wrong must not replace a good file).
    pub fn save(&self, path: &Path) -> Result<(), IkError> {
        let finite = self.linear.iter().all(|v| v.is_finite())
            && self.plane_z_m.is_finite()
            && self
                .samples
                .iter()
                .all(|s| s.pos_m.iter().chain(&s.joints_rad).all(|v| v.is_finite()))
            && self
                .gravity_mps2
                .is_none_or(|g| g.iter().all(|v| v.is_finite()));
        if !finite {
            return Err(IkError::Write {
                path: path.display().to_string(),
                source: std::io::Error::other(
                    "the calibration has non-finite numbers (NaN or infinity); the file was not written",
                ),
            });
        }
        let mut linear = BTreeMap::new();
        for (j, name) in self.joint_names.iter().enumerate() {
            linear.insert(name.clone(), (0..4).map(|r| self.linear[(r, j)]).collect());
        }
        let file = CalibrationFile {
            figure: self.figure.clone(),
            plane_z_m: self.plane_z_m,
            lambda: self.lambda,
            local_bandwidth_m: self.local_bandwidth_m,
            joints: self.joint_names.clone(),
            linear,
            gravity_mps2: self.gravity_mps2,
            evaluation: self.evaluation.clone(),
            samples: self
                .samples
                .iter()
                .map(|s| s.pos_m.iter().chain(&s.joints_rad).copied().collect())
                .collect(),
        };
        let body = serde_yaml::to_string(&file).map_err(|e| IkError::Write {
            path: path.display().to_string(),
            source: std::io::Error::other(e.to_string()),
        })?;
        let text = format!(
            "# skyshow calibration (`skyshow calibrate`): the data-driven IK of paper II-E-1.\n\
             # samples: [x_m, y_m, z_m, then one angle per joint in `joints`, rad], as the camera saw the ball on the palm.\n\
             # linear: per joint [a_x, a_y, a_z, a_0], theta = a . [x y z 1].\n{body}"
        );
        std::fs::write(path, text).map_err(|source| IkError::Write {
            path: path.display().to_string(),
            source,
        })
    }
}

/// `skyshow calibrate`'s file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    pub figure: String,
    pub plane_z_m: f64,
    pub lambda: f64,
    pub local_bandwidth_m: f64,
    pub joints: Vec<String>,
    pub linear: BTreeMap<String, Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_mps2: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluation: Option<serde_json::Value>,
    pub samples: Vec<Vec<f64>>,
}

/// A model ready to solve: hand (ball) target to the arm's joint angles.
pub struct Ik<'a> {
    calibration: &'a Calibration,
    pub kind: IkKind,
}

impl Ik<'_> {
    /// The arm's joint angles for a ball at `target_m` (closed form).
    pub fn solve(&self, target_m: &Vector3<f64>) -> Vec<f64> {
        let x = [target_m.x, target_m.y, target_m.z];
        match self.kind {
            IkKind::Linear => fit::evaluate(&self.calibration.linear, x, [0.0; 3])
                .iter()
                .copied()
                .collect(),
            IkKind::Local => local::solve(self.calibration, x),
        }
    }

    /// `base` with the arm's joints set for `target_m`.
    pub fn pose_for(&self, target_m: &Vector3<f64>, base: &Pose) -> Pose {
        let mut pose = base.clone();
        for (&j, v) in self.calibration.joints.iter().zip(self.solve(target_m)) {
            pose.set(j, v);
        }
        pose
    }

    /// True if every solved joint is inside its limits.
    pub fn within_limits(&self, figure: &Figure, target_m: &Vector3<f64>) -> bool {
        self.calibration
            .joints
            .iter()
            .zip(self.solve(target_m))
            .all(|(&j, v)| (figure.joint(j).min_rad..=figure.joint(j).max_rad).contains(&v))
    }
}
