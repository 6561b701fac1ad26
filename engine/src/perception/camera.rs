//! The RGB-D camera's geometry: intrinsics, pose, projection, back-projection.
//!
//! Camera frame as in OpenCV: x right, y down, z forward (the optical axis);
//! depth images store z (not the ray's length) in `depth_unit_m` steps, 0
//! meaning no reading. `camera_to_world` maps camera coordinates to the
//! world frame (metres, z up). The same model serves the simulated camera,
//! recorded sequences (`camera.yaml`) and the ball pipeline; a show names
//! its camera's file (`camera: camera.yaml`, `shows/camera.yaml` shipped).

use nalgebra::{Matrix3, Matrix4, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Intrinsics and pose of a registered colour + depth camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub depth_unit_m: f64,
    pub fps: f64,
    pub camera_to_world: nalgebra::Isometry3<f64>,
    /// The depth camera, when its images are not registered to the colour
    /// image's pixels (a recording of a device that did not register them):
    /// skyshow then registers each depth image in software
    /// (`perception::register`).
    pub registration: Option<DepthCamera>,
}

/// A depth camera beside the colour camera: its intrinsics, and where it
/// sits in the colour camera's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthCamera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Depth camera coordinates to colour camera coordinates, metres.
    pub depth_to_color: nalgebra::Isometry3<f64>,
}

/// `registration:` in `camera.yaml`: the depth camera of an unregistered
/// recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RegistrationFile {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// 4x4, row-major: the depth camera's coordinates to the colour
    /// camera's (metres); a rotation and a translation within 0.5 m.
    pub depth_to_color: MatrixFile,
}

/// A `camera.yaml` (the show's camera, or a recorded sequence's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub depth_unit_m: f64,
    /// 4x4, row-major: four rows of four, or sixteen numbers.
    pub camera_to_world: MatrixFile,
    pub fps: f64,
    /// The depth camera, for a recording whose depth is not registered to
    /// its colour (docs/HARDWARE.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub registration: Option<RegistrationFile>,
}

/// A 4x4 matrix as written: rows, or one flat row-major list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum MatrixFile {
    Rows(Vec<Vec<f64>>),
    Flat(Vec<f64>),
}

impl MatrixFile {
    fn values(&self, name: &str) -> Result<Vec<f64>, String> {
        match self {
            MatrixFile::Flat(v) if v.len() == 16 => Ok(v.clone()),
            MatrixFile::Rows(rows) if rows.len() == 4 && rows.iter().all(|r| r.len() == 4) => {
                Ok(rows.iter().flatten().copied().collect())
            }
            MatrixFile::Flat(v) => Err(format!(
                "{name} must be 4x4 (four rows of four, or 16 numbers row-major), found {} numbers",
                v.len()
            )),
            MatrixFile::Rows(rows) => Err(format!(
                "{name} must be 4x4 (four rows of four, or 16 numbers row-major), found {} rows of {:?}",
                rows.len(),
                rows.iter().map(Vec::len).collect::<Vec<_>>()
            )),
        }
    }

    /// The matrix as a rigid transform: finite, a rotation, its
    /// translation within `max_m`.
    fn isometry(&self, name: &str, max_m: f64) -> Result<nalgebra::Isometry3<f64>, String> {
        let values = self.values(name)?;
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(format!("{name} must be finite numbers, got {v}"));
        }
        if values[3..12].iter().step_by(4).any(|t| t.abs() > max_m) {
            return Err(format!("{name}'s translation must be within {max_m} m"));
        }
        if values[12..] != [0.0, 0.0, 0.0, 1.0] {
            return Err(format!("{name}'s last row must be [0, 0, 0, 1]"));
        }
        let m = Matrix4::from_row_slice(&values);
        let rot = m.fixed_view::<3, 3>(0, 0).into_owned();
        let ortho = (rot.transpose() * rot - Matrix3::identity()).norm();
        if !(ortho < 1e-4 && (rot.determinant() - 1.0).abs() < 1e-4) {
            return Err(format!("{name}'s upper-left 3x3 must be a rotation"));
        }
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        let t = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
        Ok(nalgebra::Isometry3::from_parts(
            Translation3::from(t),
            rotation,
        ))
    }
}

/// Checks a camera's intrinsics: a size from 1 to 8192 px, focal lengths
/// over 0 and at most 1e5 px, the principal point inside the image.
fn check_intrinsics(
    what: &str,
    (width, height): (u32, u32),
    (fx, fy, cx, cy): (f64, f64, f64, f64),
) -> Result<(), String> {
    if !(1..=8192).contains(&width) || !(1..=8192).contains(&height) {
        return Err(format!(
            "{what}width and height must be from 1 to 8192 pixels, got {width} x {height}"
        ));
    }
    for (name, v) in [("fx", fx), ("fy", fy)] {
        if !(v.is_finite() && v > 0.0 && v <= 1e5) {
            return Err(format!(
                "{what}{name} must be more than 0 and at most 100000, got {v}"
            ));
        }
    }
    for (name, v, size) in [("cx", cx, width), ("cy", cy, height)] {
        if !(v.is_finite() && v >= 0.0 && v <= f64::from(size)) {
            return Err(format!(
                "{what}{name} (the principal point) must be inside the image, 0 to {size} px, got {v}"
            ));
        }
    }
    Ok(())
}

impl CameraModel {
    /// Reads a `camera.yaml` (a regular file, at most 1 MiB, no NaN or
    /// infinity, every value in its range); errors name the file and place.
    pub fn load(path: &std::path::Path) -> Result<CameraModel, String> {
        let text = crate::diag::read_text(path, crate::diag::caps::YAML_BYTES)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let file: CameraFile = crate::diag::parse_yaml(path, &text).map_err(|d| d.to_string())?;
        CameraModel::from_file(&file).map_err(|m| {
            // Placed at the key the message names, if it names one.
            let loc = crate::diag::YamlLocator::new(path, &text);
            let mut keys = Vec::new();
            let mut rest = m.as_str();
            if let Some(r) = rest.strip_prefix("registration: ") {
                keys.push(crate::diag::PathSeg::Key("registration".into()));
                rest = r;
            }
            // The key the message starts with (`camera_to_world's ...`).
            let word = rest.split_whitespace().next().unwrap_or("");
            let key = word.trim_matches('`');
            let key = key.strip_suffix("'s").unwrap_or(key);
            keys.push(crate::diag::PathSeg::Key(key.to_string()));
            let at = loc.locate(&keys);
            crate::diag::Diagnostic::error(at, m).to_string()
        })
    }

    /// An ASUS Xtion PRO LIVE class camera (640x480, f about 570 px, 30 Hz;
    /// REFERENCE.md) at `position_m`, looking at `target_m`, upright.
    pub fn xtion_looking_at(position_m: Vector3<f64>, target_m: Vector3<f64>) -> CameraModel {
        let forward = (target_m - position_m).normalize();
        let right = forward.cross(&Vector3::z()).normalize();
        let down = forward.cross(&right);
        let rot = Matrix3::from_columns(&[right, down, forward]);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        CameraModel {
            width: 640,
            height: 480,
            fx: 570.0,
            fy: 570.0,
            cx: 319.5,
            cy: 239.5,
            depth_unit_m: 0.001,
            fps: 30.0,
            camera_to_world: nalgebra::Isometry3::from_parts(
                Translation3::from(position_m),
                rotation,
            ),
            registration: None,
        }
    }

    /// Tilts the camera by `angle_rad` about its optical axis (a camera not
    /// aligned with gravity).
    pub fn rolled(mut self, angle_rad: f64) -> CameraModel {
        let roll = UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::z()), angle_rad);
        self.camera_to_world.rotation *= roll;
        self
    }

    /// A world point in camera coordinates.
    pub fn to_camera(&self, p_world: &Vector3<f64>) -> Vector3<f64> {
        self.camera_to_world
            .inverse_transform_point(&Point3::from(*p_world))
            .coords
    }

    /// A camera point in world coordinates.
    pub fn to_world(&self, p_cam: &Vector3<f64>) -> Vector3<f64> {
        self.camera_to_world
            .transform_point(&Point3::from(*p_cam))
            .coords
    }

    /// Pixel coordinates and depth of a world point (None behind the camera).
    pub fn project(&self, p_world: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        let c = self.to_camera(p_world);
        if c.z <= 1e-6 {
            return None;
        }
        Some((
            self.fx * c.x / c.z + self.cx,
            self.fy * c.y / c.z + self.cy,
            c.z,
        ))
    }

    /// The world point seen at pixel (u, v) with depth `z_m`.
    pub fn back_project(&self, u: f64, v: f64, z_m: f64) -> Vector3<f64> {
        let c = Vector3::new(
            (u - self.cx) / self.fx * z_m,
            (v - self.cy) / self.fy * z_m,
            z_m,
        );
        self.to_world(&c)
    }

    /// The unit ray through pixel (u, v), in camera coordinates.
    pub fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0).normalize()
    }

    /// As written in `camera.yaml`.
    pub fn to_file(&self) -> CameraFile {
        let m = self.camera_to_world.to_homogeneous();
        let rows = (0..4)
            .map(|r| (0..4).map(|c| m[(r, c)]).collect())
            .collect();
        CameraFile {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            depth_unit_m: self.depth_unit_m,
            camera_to_world: MatrixFile::Rows(rows),
            fps: self.fps,
            registration: self.registration.as_ref().map(|r| {
                let m = r.depth_to_color.to_homogeneous();
                RegistrationFile {
                    width: r.width,
                    height: r.height,
                    fx: r.fx,
                    fy: r.fy,
                    cx: r.cx,
                    cy: r.cy,
                    depth_to_color: MatrixFile::Rows(
                        (0..4)
                            .map(|row| (0..4).map(|c| m[(row, c)]).collect())
                            .collect(),
                    ),
                }
            }),
        }
    }

    /// `camera.yaml`'s text, commented, one matrix row per line.
    pub fn to_yaml(&self) -> String {
        let f = self.to_file();
        let mut s = String::from(
            "# A recorded RGB-D sequence's camera (docs/PERCEPTION.md).\n\
             # Pixels: x right, y down; depth: z along the optical axis in depth_unit_m steps.\n",
        );
        s += &format!(
            "width: {}\nheight: {}\nfx: {}\nfy: {}\ncx: {}\ncy: {}\ndepth_unit_m: {}\nfps: {}\n",
            f.width, f.height, f.fx, f.fy, f.cx, f.cy, f.depth_unit_m, f.fps
        );
        s += "# Camera (x right, y down, z forward) to world (metres, z up), row-major.\ncamera_to_world:\n";
        let m = self.camera_to_world.to_homogeneous();
        for r in 0..4 {
            s += &format!(
                "  - [{}, {}, {}, {}]\n",
                m[(r, 0)],
                m[(r, 1)],
                m[(r, 2)],
                m[(r, 3)]
            );
        }
        s
    }

    /// From `camera.yaml`; the message says what is wrong.
    pub fn from_file(f: &CameraFile) -> Result<CameraModel, String> {
        let camera_to_world = f.camera_to_world.isometry("camera_to_world", 100.0)?;
        check_intrinsics("", (f.width, f.height), (f.fx, f.fy, f.cx, f.cy))?;
        for (name, v, hi) in [
            ("depth_unit_m", f.depth_unit_m, 0.1),
            ("fps", f.fps, 1000.0),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= hi) {
                return Err(format!(
                    "{name} must be more than 0 and at most {hi}, got {v}"
                ));
            }
        }
        let registration = match &f.registration {
            None => None,
            Some(r) => {
                check_intrinsics(
                    "registration: ",
                    (r.width, r.height),
                    (r.fx, r.fy, r.cx, r.cy),
                )?;
                Some(DepthCamera {
                    width: r.width,
                    height: r.height,
                    fx: r.fx,
                    fy: r.fy,
                    cx: r.cx,
                    cy: r.cy,
                    depth_to_color: r
                        .depth_to_color
                        .isometry("registration: depth_to_color", 0.5)?,
                })
            }
        };
        Ok(CameraModel {
            width: f.width,
            height: f.height,
            fx: f.fx,
            fy: f.fy,
            cx: f.cx,
            cy: f.cy,
            depth_unit_m: f.depth_unit_m,
            fps: f.fps,
            camera_to_world,
            registration,
        })
    }
}

/// The shipped `shows/camera.yaml`'s camera, for unit tests.
#[cfg(test)]
pub(crate) fn test_camera() -> CameraModel {
    CameraModel::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/camera.yaml"))
        .expect("the shipped camera loads")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_and_back_projection_agree() {
        let cam = test_camera();
        let p = Vector3::new(0.5, 0.3, 1.7);
        let (u, v, z) = cam.project(&p).unwrap();
        assert!(
            (0.0..640.0).contains(&u) && (0.0..480.0).contains(&v),
            "{u} {v}"
        );
        assert!((cam.back_project(u, v, z) - p).norm() < 1e-9);
    }

    #[test]
    fn the_default_camera_sees_the_thrower_and_the_hand() {
        let cam = test_camera();
        for p in [
            Vector3::new(2.25, 0.18, 1.42),
            Vector3::new(0.45, 0.25, 1.7),
            Vector3::new(1.3, 0.2, 2.3),
        ] {
            let (u, v, z) = cam.project(&p).unwrap();
            assert!(
                (20.0..620.0).contains(&u) && (20.0..460.0).contains(&v),
                "{p:?} at {u} {v}"
            );
            assert!((2.0..3.2).contains(&z), "{p:?} at {z} m");
        }
    }

    #[test]
    fn the_file_form_round_trips() {
        let cam = test_camera().rolled(0.1);
        let back = CameraModel::from_file(&cam.to_file()).unwrap();
        let p = Vector3::new(1.0, 0.2, 1.5);
        assert!((cam.to_camera(&p) - back.to_camera(&p)).norm() < 1e-9);
        let text = cam.to_yaml();
        let parsed: CameraFile = serde_yaml::from_str(&text).unwrap();
        let again = CameraModel::from_file(&parsed).unwrap();
        assert!((again.to_camera(&p) - cam.to_camera(&p)).norm() < 1e-9);
        let mut bad = cam.to_file();
        bad.camera_to_world = MatrixFile::Flat(vec![1.0; 15]);
        assert!(
            CameraModel::from_file(&bad)
                .unwrap_err()
                .contains("found 15 numbers")
        );
    }
}
