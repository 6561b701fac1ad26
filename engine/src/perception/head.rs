//! The guest's head on real images: OpenCV's face detector plus depth.
//!
//! The paper used the OpenNI skeleton tracker, which no longer exists. On
//! real frames skyshow runs the Haar cascade Debian ships
//! (`/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml`,
//! package `opencv-data`) on the grey image, takes the largest face, and
//! places the head at the median depth of the face's central pixels. In the
//! simulator the head comes from the world's ground truth instead (the
//! rendered head is a sphere without a face).

use std::path::Path;

use nalgebra::Vector3;
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::imgproc;
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::*;

use super::{CameraModel, PerceptionError, RgbdFrame};

/// Debian's frontal-face cascade.
pub const DEFAULT_CASCADE: &str =
    "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

/// Finds a face and its depth.
pub struct HeadDetector {
    cascade: CascadeClassifier,
    gray: Mat,
    small: Mat,
    equalized: Mat,
    faces: Vector<Rect>,
}

impl HeadDetector {
    pub fn new(cascade_path: &Path) -> Result<HeadDetector, PerceptionError> {
        let cascade = CascadeClassifier::new(cascade_path)?;
        if cascade.empty()? {
            return Err(PerceptionError::OpenCv(opencv::Error::new(
                opencv::core::StsError,
                format!("cannot load the face cascade {}", cascade_path.display()),
            )));
        }
        Ok(HeadDetector {
            cascade,
            gray: Mat::default(),
            small: Mat::default(),
            equalized: Mat::default(),
            faces: Vector::new(),
        })
    }

    /// The head's centre in the world, if a face with depth is in view.
    pub fn detect(
        &mut self,
        frame: &RgbdFrame,
        camera: &CameraModel,
    ) -> Result<Option<Vector3<f64>>, PerceptionError> {
        let (w, h) = (frame.width as i32, frame.height as i32);
        let flat = Mat::new_rows_cols_with_data::<u8>(h, w * 3, &frame.color_bgr)?;
        let color = flat.reshape(3, h)?;
        imgproc::cvt_color(&color, &mut self.gray, imgproc::COLOR_BGR2GRAY, 0)?;
        // Half resolution: a face 2-3 m away is still 30-40 px across there,
        // and the cascade runs about four times faster.
        imgproc::resize(
            &self.gray,
            &mut self.small,
            Size::new(w / 2, h / 2),
            0.0,
            0.0,
            imgproc::INTER_AREA,
        )?;
        imgproc::equalize_hist(&self.small, &mut self.equalized)?;
        self.faces.clear();
        self.cascade.detect_multi_scale(
            &self.equalized,
            &mut self.faces,
            1.2,
            4,
            0,
            Size::new(16, 16),
            Size::new(0, 0),
        )?;
        let Some(small_face) = self.faces.iter().max_by_key(|r| r.area()) else {
            return Ok(None);
        };
        let face = Rect::new(
            small_face.x * 2,
            small_face.y * 2,
            small_face.width * 2,
            small_face.height * 2,
        );
        // The median depth of the face's central half.
        let mut zs: Vec<u16> = Vec::new();
        for y in (face.y + face.height / 4)..(face.y + 3 * face.height / 4) {
            for x in (face.x + face.width / 4)..(face.x + 3 * face.width / 4) {
                let z = frame.depth_raw[(y * w + x) as usize];
                if z > 0 {
                    zs.push(z);
                }
            }
        }
        if zs.len() < 8 {
            return Ok(None);
        }
        zs.sort_unstable();
        let z_m = f64::from(zs[zs.len() / 2]) * camera.depth_unit_m + 0.08;
        let u = f64::from(face.x) + f64::from(face.width) / 2.0;
        let v = f64::from(face.y) + f64::from(face.height) / 2.0;
        Ok(Some(camera.back_project(u, v, z_m)))
    }
}
