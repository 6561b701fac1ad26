//! The figure file (`shows/figures/sky.yaml`): its YAML format and loading.
//!
//! The `*File` structs mirror the file key for key (units in the key names);
//! serde parses them with `deny_unknown_fields` and `JsonSchema` generates
//! the schema editors autocomplete from (`skyshow schema figure`).
//! [`Figure::load`] and [`Figure::load_matching`] (a hot reload against the
//! running figure) read the file through `diag` (size cap, NaN and
//! infinity refused, duplicate keys refused) and hand it to
//! [`super::validate`], which builds the [`Figure`]. Every problem is a
//! [`Diagnostic`] at `file:line:col`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::calibration::IkKind;
use super::validate::build;
use super::{Actuator, Figure, FigureError, JointGroup};
use crate::diag::{Diagnostic, Diagnostics, YamlLocator};
use crate::yaml_path;

impl Figure {
    /// Reads and validates a figure file.
    pub fn load(path: &Path) -> Result<Figure, FigureError> {
        let text = read(path)?;
        Figure::from_str(path, &text)
    }

    /// Parses and validates figure text; `path` is used in diagnostics.
    pub fn from_str(path: &Path, text: &str) -> Result<Figure, FigureError> {
        let loc = YamlLocator::new(path, text);
        let file = parse(path, text, &loc)?;
        build(path, file, &loc).map_err(FigureError::Invalid)
    }

    /// Reads a figure file saved while `running` drives the figure (a hot
    /// reload). Its limits may change; its joints may not: the same names,
    /// and the control rate, as the running figure (a joint added, removed
    /// or renamed is refused, located, with the advice to restart). The
    /// joints come back in the running figure's order, whatever order the
    /// file lists them in: everything downstream matches them by name.
    pub fn load_matching(path: &Path, running: &Figure) -> Result<Figure, FigureError> {
        let text = read(path)?;
        Figure::from_str_matching(path, &text, running)
    }

    /// [`Figure::load_matching`] on text already read.
    pub fn from_str_matching(
        path: &Path,
        text: &str,
        running: &Figure,
    ) -> Result<Figure, FigureError> {
        let loc = YamlLocator::new(path, text);
        let fresh = build(path, parse(path, text, &loc)?, &loc).map_err(FigureError::Invalid)?;
        let mut d = Diagnostics::default();
        let restart =
            "the joints of a running figure cannot change: restart skyshow to use this figure file";
        for (i, j) in fresh.joints.iter().enumerate() {
            if running.joint_id(&j.name).is_none() {
                d.push(loc.error(
                    yaml_path!["joints", i, "name"],
                    format!("joint `{}` is not in the running figure; {restart}", j.name),
                ));
            }
        }
        for j in &running.joints {
            if fresh.joint_id(&j.name).is_none() {
                d.push(loc.error(
                    yaml_path!["joints"],
                    format!(
                        "joint `{}` of the running figure is missing; {restart}",
                        j.name
                    ),
                ));
            }
        }
        if fresh.control_rate_hz != running.control_rate_hz {
            d.push(loc.error(
                yaml_path!["control_rate_hz"],
                format!(
                    "the control rate cannot change while the loop runs ({} Hz running, {} Hz here): restart skyshow to use it",
                    running.control_rate_hz, fresh.control_rate_hz
                ),
            ));
        }
        if !d.is_empty() {
            return Err(FigureError::Invalid(d));
        }
        if fresh
            .joints
            .iter()
            .zip(&running.joints)
            .all(|(a, b)| a.name == b.name)
        {
            return Ok(fresh);
        }
        // Put the joints in the running order, then build again: every id
        // (links, fingers, poses, the calibration grid) follows by name.
        let mut file = parse(path, text, &loc)?;
        file.joints
            .sort_by_key(|j| running.joint_id(&j.name).map_or(usize::MAX, |id| id.0));
        build(path, file, &loc).map_err(FigureError::Invalid)
    }
}

/// Reads a figure file (a regular file, at most the YAML size cap).
fn read(path: &Path) -> Result<String, FigureError> {
    crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
        FigureError::Invalid(Diagnostics(vec![Diagnostic::file_error(
            path,
            format!("cannot read figure file: {e}"),
        )]))
    })
}

/// Parses figure text, refusing NaN and infinity anywhere.
fn parse(path: &Path, text: &str, loc: &YamlLocator) -> Result<FigureFile, FigureError> {
    let _ = loc;
    crate::diag::parse_yaml(path, text).map_err(FigureError::Invalid)
}

/// A figure file.
#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FigureFile {
    pub name: String,
    #[serde(default)]
    pub model: String,
    pub base_height_m: f64,
    pub control_rate_hz: f64,
    pub servo: ServoFile,
    pub hand_speed_max_mps: f64,
    /// The palm's top speed when the IK moves it to a target.
    pub positioning_speed_mps: f64,
    pub joints: Vec<JointFile>,
    /// Named poses: joint angles (joints not listed keep their rest
    /// value), or a hand target on the catching plane, `{hand_x_m: X,
    /// hand_y_m: Y}`. Scripts take them with `pose(name)`, animations with
    /// `{t_s: T, pose: NAME}` keyframes.
    #[serde(default)]
    pub poses: BTreeMap<String, BTreeMap<String, f64>>,
    pub left_arm: ArmFile,
    pub hand: HandFile,
    pub head: HeadFile,
    pub catch_plane_z_m: f64,
    #[serde(default)]
    pub ik: IkKind,
    pub calibration: CalibrationFile,
    /// The DMX patch for `artnet:` and `sacn` outputs (a file beside this
    /// one, or a path relative to it).
    #[serde(default)]
    pub patch: Option<PathBuf>,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// The named pose the axes are added to.
    pub pose: String,
    pub settle_s: f64,
    pub measure_s: f64,
    pub axes: Vec<CalibrationAxisFile>,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationAxisFile {
    pub name: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    /// Joint offsets (rad) per unit of the axis.
    pub joints: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServoFile {
    pub inner_rate_hz: f64,
    pub lag_s: f64,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointFile {
    pub name: String,
    pub group: JointGroup,
    #[serde(default)]
    pub actuator: Actuator,
    pub min_rad: f64,
    pub max_rad: f64,
    pub max_velocity_rad_s: f64,
    pub max_accel_rad_s2: f64,
    pub rest_rad: f64,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    pub root_m: [f64; 3],
    pub links: Vec<LinkFile>,
    pub palm_m: [f64; 3],
    pub palm_normal: [f64; 3],
    pub palm_width_axis: [f64; 3],
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkFile {
    pub joint: String,
    pub offset_m: [f64; 3],
    pub axis: [f64; 3],
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HandFile {
    pub palm_size_m: f64,
    pub rim_m: f64,
    pub fingers: Vec<String>,
    pub grip_fraction: f64,
    pub block_fraction: f64,
    pub rim_height_m: f64,
    pub bounce_speed_mps: f64,
    pub restitution: f64,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HeadFile {
    pub neck_m: [f64; 3],
    pub eyes_m: [f64; 3],
}
