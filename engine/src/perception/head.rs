//! The guest's head on real images: people in depth, confirmed by OpenCV's
//! face detector.
//!
//! The paper used the OpenNI user tracker, which found people in depth; it
//! no longer exists. skyshow finds people in depth itself
//! (`super::people`: blobs of a person's size in front of the background
//! model, the head at the top) on every frame, and confirms them with the
//! Haar cascade Debian ships
//! (`/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml`,
//! package `opencv-data`) on the grey image when it sees a face. The face
//! search looks around the last face and around the heads found in depth,
//! enlarged so that faces 4-5 m away (20 px) are found; the whole frame at
//! full resolution (faces of 32 px and more, 2.9 m away or nearer), which
//! costs many times more, only every [`WHOLE_FRAME_WHEN_LOST_EVERY`] looks
//! when there is nothing to go on, and every [`WHOLE_FRAME_EVERY`] looks
//! otherwise (a guest who sat down before the camera started is part of
//! the background: only a face finds them). The grey levels are searched
//! as the camera gives them: equalising the histogram (of a room, or of
//! a region around a head) washed small faces out (tests/perception.rs,
//! `faces`: a real face 20-24 px wide was found around its head at 4 of 10
//! places equalised, 10 of 10 not).
//! A face is placed at the median depth of its central pixels.
//! [`choose_head`] decides which head is the guest's. In the simulator the
//! head comes from the world's ground truth instead (the rendered head is a
//! sphere without a face), unless the experiment measures this pipeline.

use std::path::Path;

use nalgebra::Vector3;
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::imgproc;
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::*;

use super::people::Person;
use super::{CameraModel, PerceptionError, RgbdFrame};

/// Debian's frontal-face cascade.
pub const DEFAULT_CASCADE: &str =
    "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

/// A face found, and the head behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceHead {
    pub head_m: Vector3<f64>,
    /// The face in the image, full-resolution pixels.
    pub rect: Rect,
}

/// How often (in looks) the whole frame is searched even when people in
/// depth give places to look: a guest who sat down before the camera
/// started is part of the room's background, and only a face shows them
/// (every 30 looks: 6 s at a look every sixth frame).
pub const WHOLE_FRAME_EVERY: u32 = 30;
/// How often the whole frame is searched when nothing at all is known (no
/// face, nobody in depth): a whole-frame search at full resolution costs
/// 100 ms or more (docs/BENCHMARKS.md), so at most once a second.
pub const WHOLE_FRAME_WHEN_LOST_EVERY: u32 = 5;

/// Finds a face and its depth.
pub struct HeadDetector {
    cascade: CascadeClassifier,
    gray: Mat,
    small: Mat,
    faces: Vector<Rect>,
    /// The last face found (full-resolution pixels): the next search's region.
    last_face: Option<Rect>,
    /// Looks that searched only the region around the last face.
    pub region_searches: u64,
    looks: u32,
}

impl HeadDetector {
    pub fn new(cascade_path: &Path) -> Result<HeadDetector, PerceptionError> {
        super::quiet_opencv();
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
            faces: Vector::new(),
            last_face: None,
            region_searches: 0,
            looks: 0,
        })
    }

    /// The largest face in the region `roi` of the colour image
    /// (full-resolution pixels), searched at `scale` (above 1: enlarged,
    /// for faces under the cascade's 24 px).
    fn search(
        &mut self,
        color: &impl MatTraitConst,
        roi: Rect,
        scale: f64,
    ) -> Result<Option<Rect>, PerceptionError> {
        let region = Mat::roi(color, roi)?;
        imgproc::cvt_color(&region, &mut self.gray, imgproc::COLOR_BGR2GRAY, 0)?;
        let size = Size::new(
            ((f64::from(roi.width) * scale).round() as i32).max(1),
            ((f64::from(roi.height) * scale).round() as i32).max(1),
        );
        imgproc::resize(
            &self.gray,
            &mut self.small,
            size,
            0.0,
            0.0,
            if scale < 1.0 {
                imgproc::INTER_AREA
            } else {
                imgproc::INTER_LINEAR
            },
        )?;
        self.faces.clear();
        if size.width < 24 || size.height < 24 {
            return Ok(None);
        }
        self.cascade.detect_multi_scale(
            &self.small,
            &mut self.faces,
            1.15,
            4,
            0,
            Size::new(20, 20),
            Size::new(0, 0),
        )?;
        Ok(self.faces.iter().max_by_key(|r| r.area()).map(|f| {
            let back = |v: i32| (f64::from(v) / scale).round() as i32;
            Rect::new(
                roi.x + back(f.x),
                roi.y + back(f.y),
                back(f.width),
                back(f.height),
            )
        }))
    }

    /// The head's centre in the world, if a face with depth is in view:
    /// looked for around the last face, then around the heads `people`
    /// found in depth (at full resolution, enlarged for faces 4-5 m away,
    /// 20 px across), and over the whole frame at full resolution when
    /// nothing else is known or every [`WHOLE_FRAME_EVERY`] looks.
    pub fn detect(
        &mut self,
        frame: &RgbdFrame,
        camera: &CameraModel,
        people: &[Person],
    ) -> Result<Option<FaceHead>, PerceptionError> {
        let (w, h) = (frame.width as i32, frame.height as i32);
        let flat = Mat::new_rows_cols_with_data::<u8>(h, w * 3, &frame.color_bgr)?;
        let color = flat.reshape(3, h)?;
        self.looks = self.looks.wrapping_add(1);
        let clip = |x0: i32, y0: i32, x1: i32, y1: i32| {
            let (x0, y0, x1, y1) = (x0.max(0), y0.max(0), x1.min(w), y1.min(h));
            (x1 - x0 >= 16 && y1 - y0 >= 16).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
        };
        // (region, scale) in the order to try.
        let mut regions: Vec<(Rect, f64)> = Vec::new();
        if let Some(f) = self.last_face
            && let Some(r) = clip(
                f.x - f.width,
                f.y - f.height,
                f.x + 2 * f.width,
                f.y + 2 * f.height,
            )
        {
            regions.push((r, (36.0 / f64::from(f.width.max(1))).clamp(0.5, 2.0)));
        }
        for p in people.iter().take(3) {
            let (u, v, half) = (p.head_px.0, p.head_px.1, p.head_half_px.max(6.0));
            let side = 3.0 * half;
            if let Some(r) = clip(
                (u - side) as i32,
                (v - side) as i32,
                (u + side) as i32,
                (v + side) as i32,
            ) {
                // A face is about 1.6 head half-widths across: bring it to
                // 36 px, above the cascade's 20 px.
                regions.push((r, (36.0 / (1.6 * half)).clamp(0.5, 2.0)));
            }
        }
        let whole = if regions.is_empty() {
            self.looks % WHOLE_FRAME_WHEN_LOST_EVERY == 1
        } else {
            self.looks.is_multiple_of(WHOLE_FRAME_EVERY)
        };
        let mut face = None;
        for (k, (roi, scale)) in regions.iter().enumerate() {
            if k == 0 && self.last_face.is_some() {
                self.region_searches += 1;
            }
            face = self.search(&color, *roi, *scale)?;
            if face.is_some() {
                break;
            }
        }
        if face.is_none() && whole {
            face = self.search(&color, Rect::new(0, 0, w, h), 1.0)?;
        }
        self.last_face = face;
        let Some(face) = face else {
            return Ok(None);
        };
        // The median depth of the face's central half.
        let mut zs: Vec<u16> = Vec::new();
        for y in (face.y + face.height / 4)..(face.y + 3 * face.height / 4) {
            for x in (face.x + face.width / 4)..(face.x + 3 * face.width / 4) {
                if x < 0 || y < 0 || x >= w || y >= h {
                    continue;
                }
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
        Ok(Some(FaceHead {
            head_m: camera.back_project(u, v, z_m),
            rect: face,
        }))
    }
}

/// How far a face's head and a person's head in depth may be apart and
/// still be one person's, metres.
const SAME_HEAD_M: f64 = 0.3;
/// How far the guest's head may move between two frames and still be
/// followed, metres.
const FOLLOW_M: f64 = 0.5;

/// The guest's head this frame, from the people found in depth and the
/// latest face: a person whose head a face confirms, else the face, else
/// the person nearest the head reported last (within [`FOLLOW_M`]), else
/// the nearest person. None when nobody is seen.
pub fn choose_head(
    people: &[Person],
    face: Option<&FaceHead>,
    last: Option<Vector3<f64>>,
) -> Option<Vector3<f64>> {
    if let Some(f) = face {
        return Some(
            people
                .iter()
                .map(|p| p.head_m)
                .find(|h| (h - f.head_m).norm() < SAME_HEAD_M)
                .unwrap_or(f.head_m),
        );
    }
    let followed = last.and_then(|l| {
        people
            .iter()
            .map(|p| p.head_m)
            .filter(|h| (h - l).norm() < FOLLOW_M)
            .min_by(|a, b| (a - l).norm().total_cmp(&(b - l).norm()))
    });
    followed.or_else(|| people.first().map(|p| p.head_m))
}
