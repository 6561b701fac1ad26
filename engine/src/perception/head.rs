//! The guest's head on real images: OpenCV's face detector plus depth.
//!
//! The paper used the OpenNI skeleton tracker, which no longer exists. On
//! real frames skyshow runs the Haar cascade Debian ships
//! (`/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml`,
//! package `opencv-data`) on the grey image, takes the largest face, and
//! places the head at the median depth of the face's central pixels. Once a
//! face is found, the next look searches only around it (three times its
//! size), which costs a small part of the whole frame's search; the whole
//! frame is searched again when it is not found there. In the simulator the
//! head comes from the world's ground truth instead (the rendered head is a
//! sphere without a face).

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
    /// The last face found (full-resolution pixels): the next search's region.
    last_face: Option<Rect>,
    /// Looks that searched only the region around the last face.
    pub region_searches: u64,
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
            last_face: None,
            region_searches: 0,
        })
    }

    /// The largest face in the region `roi` of the colour image
    /// (full-resolution pixels), searched at half resolution.
    fn search(
        &mut self,
        color: &impl MatTraitConst,
        roi: Rect,
    ) -> Result<Option<Rect>, PerceptionError> {
        let region = Mat::roi(color, roi)?;
        imgproc::cvt_color(&region, &mut self.gray, imgproc::COLOR_BGR2GRAY, 0)?;
        // Half resolution: a face 2-3 m away is still 30-40 px across there,
        // and the cascade runs about four times faster.
        imgproc::resize(
            &self.gray,
            &mut self.small,
            Size::new(roi.width / 2, roi.height / 2),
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
        Ok(self
            .faces
            .iter()
            .max_by_key(|r| r.area())
            .map(|f| Rect::new(roi.x + f.x * 2, roi.y + f.y * 2, f.width * 2, f.height * 2)))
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
        let whole = Rect::new(0, 0, w, h);
        let around_last = self.last_face.and_then(|f| {
            let (x0, y0) = ((f.x - f.width).max(0), (f.y - f.height).max(0));
            let (x1, y1) = ((f.x + 2 * f.width).min(w), (f.y + 2 * f.height).min(h));
            (x1 - x0 >= 32 && y1 - y0 >= 32).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
        });
        let mut face = None;
        if let Some(roi) = around_last {
            self.region_searches += 1;
            face = self.search(&color, roi)?;
        }
        if face.is_none() {
            face = self.search(&color, whole)?;
        }
        self.last_face = face;
        let Some(face) = face else {
            return Ok(None);
        };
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
