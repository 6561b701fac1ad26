//! Perception: balls (and the guest's head) found in registered RGB-D frames.
//!
//! The paper's pipeline (II-B, Fig. 4) with OpenCV: a depth window removes
//! the foreground and background, an HSV threshold keeps the ball's colour,
//! a morphological opening drops small false positives, a Hough circle
//! detector rejects large ones, the ball's depth is the mean depth of the
//! pixels active in both masks, and back-projection with the intrinsics and
//! the camera's pose gives a 3D point in the world frame.
//!
//! Input: an [`RgbdFrame`] (30 Hz) and the active colours. Output: at most
//! one [`BallDetection`] per active colour, world frame, metres. A frame with
//! no usable depth where the ball is gives no detection rather than a wrong
//! one; a lost ball is a value (an empty list), never an error.
//!
//! Files: [`camera`] (geometry), [`frame`] (the boundary's data),
//! [`balls`] (the pipeline and its tracking windows), [`head`] (the
//! guest's face on real images), [`sequence`] (recorded sequences on disk).

pub mod background;
pub mod balls;
pub mod camera;
pub mod frame;
pub mod head;
pub mod observation;
pub mod people;
pub mod register;
pub mod sequence;
pub mod stage;

use std::collections::BTreeMap;
use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, Diagnostics, YamlLocator};
use crate::yaml_path;

pub use balls::{BallDetection, BallDetector};
pub use camera::CameraModel;
pub use frame::RgbdFrame;

/// Silences OpenCV's own log lines (`[ERROR:...]`, `imread_(...)`): what
/// goes wrong reaches people as skyshow's messages, escaped and placed,
/// never as a library's lines on the terminal. Once per process; every
/// user of OpenCV in the engine calls it.
pub fn quiet_opencv() {
    static QUIET: std::sync::Once = std::sync::Once::new();
    QUIET.call_once(|| {
        let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_SILENT);
    });
}

/// Errors from perception.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    #[error("frame is {got}, expected {expected}")]
    FrameSize { got: String, expected: String },
    #[error("{0}")]
    Config(Diagnostics),
}

/// Size caps of `perception.yaml`: colours, and HSV boxes per colour.
pub const MAX_COLORS: usize = 16;
pub const MAX_BOXES: usize = 8;

/// One HSV box (OpenCV scale: H 0-180, S and V 0-255), inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HsvRange {
    pub lo: [u8; 3],
    pub hi: [u8; 3],
}

/// A named ball colour: the union of its HSV boxes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BallColor {
    pub name: String,
    pub ranges: Vec<HsvRange>,
}

impl BallColor {
    /// True if the HSV pixel (OpenCV's 8-bit scale) is in one of the ranges.
    pub fn contains(&self, hsv: [u8; 3]) -> bool {
        self.ranges
            .iter()
            .any(|r| (0..3).all(|k| r.lo[k] <= hsv[k] && hsv[k] <= r.hi[k]))
    }
}

/// The balls' physical properties, for the prediction stage's drag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallModel {
    pub diameter_m: f64,
    pub mass_kg: f64,
    pub drag_coefficient: f64,
}

/// Air at sea level and 20 °C (kg/m^3).
pub const AIR_DENSITY_KG_M3: f64 = 1.2;

impl Default for BallModel {
    /// The paper's juggling balls: about 7 cm across and 100 g; a sphere's
    /// drag coefficient, 0.47.
    fn default() -> Self {
        BallModel {
            diameter_m: 0.07,
            mass_kg: 0.100,
            drag_coefficient: 0.47,
        }
    }
}

impl BallModel {
    /// `k` in the drag acceleration `-k |v| v`, in 1/m:
    /// `rho Cd A / (2 m)`.
    pub fn drag_k_per_m(&self) -> f64 {
        let area_m2 = std::f64::consts::PI * (0.5 * self.diameter_m).powi(2);
        0.5 * AIR_DENSITY_KG_M3 * self.drag_coefficient * area_m2 / self.mass_kg
    }
}

/// The pipeline's settings (`shows/perception.yaml`).
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionConfig {
    pub ball_diameter_m: f64,
    /// The ball's mass and drag (with `ball_diameter_m`), for prediction.
    pub ball: BallModel,
    pub depth_near_m: f64,
    pub depth_far_m: f64,
    pub colors: Vec<BallColor>,
}

/// `shows/perception.yaml` as written.
#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PerceptionFile {
    pub ball_diameter_m: f64,
    /// The ball's mass (default 0.100 kg: the paper's balls).
    #[serde(default)]
    pub ball_mass_kg: Option<f64>,
    /// The ball's drag coefficient (default 0.47: a sphere).
    #[serde(default)]
    pub ball_drag_coefficient: Option<f64>,
    pub depth_near_m: f64,
    pub depth_far_m: f64,
    pub colors: BTreeMap<String, ColorFile>,
}

#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ColorFile {
    /// `[h_lo, s_lo, v_lo, h_hi, s_hi, v_hi]` boxes.
    pub hsv: Vec<[i64; 6]>,
}

impl PerceptionConfig {
    pub fn load(path: &Path) -> Result<PerceptionConfig, PerceptionError> {
        let text = crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
            PerceptionError::Config(Diagnostics(vec![Diagnostic::file_error(
                path,
                format!("cannot read perception settings: {e}"),
            )]))
        })?;
        Self::from_str(path, &text)
    }

    pub fn from_str(path: &Path, text: &str) -> Result<PerceptionConfig, PerceptionError> {
        let file: PerceptionFile =
            crate::diag::parse_yaml(path, text).map_err(PerceptionError::Config)?;
        let loc = YamlLocator::new(path, text);
        let mut c = crate::diag::Checks::new(&loc);
        c.count(
            yaml_path!["colors"],
            file.colors.len(),
            MAX_COLORS,
            "colours",
        );
        for (name, col) in &file.colors {
            c.count(
                yaml_path!["colors", name, "hsv"],
                col.hsv.len(),
                MAX_BOXES,
                "HSV boxes",
            );
            if !crate::figure::valid_name(name) {
                c.fail(
                    yaml_path!["colors", name],
                    format!("colour name `{name}`: use letters, digits and `_` (at most 64, starting with a letter)"),
                );
            }
        }
        if !c.diags.is_empty() {
            return Err(PerceptionError::Config(c.diags));
        }
        // A ball the camera can see: 2 cm (a ping-pong ball is 4) to 50 cm.
        c.range(
            yaml_path!["ball_diameter_m"],
            file.ball_diameter_m,
            0.02,
            0.5,
            "m",
        );
        c.range(
            yaml_path!["depth_near_m"],
            file.depth_near_m,
            0.1,
            20.0,
            "m",
        );
        c.range(yaml_path!["depth_far_m"], file.depth_far_m, 0.1, 20.0, "m");
        let defaults = BallModel::default();
        let ball = BallModel {
            diameter_m: file.ball_diameter_m,
            mass_kg: file.ball_mass_kg.unwrap_or(defaults.mass_kg),
            drag_coefficient: file
                .ball_drag_coefficient
                .unwrap_or(defaults.drag_coefficient),
        };
        c.range(yaml_path!["ball_mass_kg"], ball.mass_kg, 0.001, 5.0, "kg");
        c.range(
            yaml_path!["ball_drag_coefficient"],
            ball.drag_coefficient,
            0.0,
            2.0,
            "",
        );
        let mut diags = c.diags;
        if file.depth_far_m <= file.depth_near_m {
            diags.push(loc.error(
                yaml_path!["depth_far_m"],
                format!(
                    "the depth window must have 0 < depth_near_m < depth_far_m, got {} and {}",
                    file.depth_near_m, file.depth_far_m
                ),
            ));
        }
        let mut colors = Vec::new();
        for (name, c) in &file.colors {
            let mut ranges = Vec::new();
            for (i, r) in c.hsv.iter().enumerate() {
                let limits = [180, 255, 255, 180, 255, 255];
                if r.iter()
                    .zip(limits)
                    .any(|(&v, max)| !(0..=max).contains(&v))
                    || r[0] > r[3]
                    || r[1] > r[4]
                    || r[2] > r[5]
                {
                    diags.push(loc.error(
                        yaml_path!["colors", name, "hsv", i],
                        format!(
                            "colour `{name}`: an HSV box is [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi] with H in 0-180, S and V in 0-255 and lo <= hi, got {r:?}"
                        ),
                    ));
                    continue;
                }
                ranges.push(HsvRange {
                    lo: [r[0] as u8, r[1] as u8, r[2] as u8],
                    hi: [r[3] as u8, r[4] as u8, r[5] as u8],
                });
            }
            if c.hsv.is_empty() {
                diags.push(loc.error(
                    yaml_path!["colors", name],
                    format!("colour `{name}` has no HSV box"),
                ));
            }
            colors.push(BallColor {
                name: name.clone(),
                ranges,
            });
        }
        if !diags.is_empty() {
            return Err(PerceptionError::Config(diags));
        }
        Ok(PerceptionConfig {
            ball_diameter_m: file.ball_diameter_m,
            ball,
            depth_near_m: file.depth_near_m,
            depth_far_m: file.depth_far_m,
            colors,
        })
    }

    /// The shipped settings' path.
    pub fn default_path() -> &'static Path {
        Path::new("shows/perception.yaml")
    }

    pub fn color(&self, name: &str) -> Option<&BallColor> {
        self.colors.iter().find(|c| c.name == name)
    }

    pub fn color_names(&self) -> Vec<String> {
        self.colors.iter().map(|c| c.name.clone()).collect()
    }
}
