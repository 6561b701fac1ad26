//! The ball pipeline on one frame, with tracking windows for speed.
//!
//! For each active colour, [`BallDetector::detect`] works in a window of the
//! image: around the ball's predicted pixel position while it is tracked
//! (the last position plus the last motion), or around candidates from a
//! half-resolution search of the whole frame when it is lost. In the window:
//!
//! 1. depth mask: `depth_near_m <= z <= depth_far_m` (0, no reading, fails),
//! 2. colour mask: BGR to HSV, the colour's HSV boxes, or-ed,
//! 3. both masks and-ed, then a 3x3 morphological opening,
//! 4. Hough circles (HOUGH_GRADIENT_ALT) up to the radius a ball has at the
//!    near limit: larger blobs (a red cushion) give no circle,
//! 5. for the best circle: the centroid and mean depth of the pixels active
//!    in both masks within it; too few pixels with depth, or a blob whose
//!    size does not fit a ball at that depth, gives no detection,
//! 6. a new sighting must stand in front of the room: at least half of its
//!    pixels nearer than the background model's depth there
//!    (`super::background`: learnt from the first frames, people in view or
//!    not, and kept up to date), so furniture, lamps and bins of the ball's
//!    colour that were there all along are never balls; a ball tracked into
//!    its window moved there and may lie against the room (a palm, the
//!    floor); and no sighting, new or tracked, is part of a person in
//!    front of the room (`super::people`: a stripe of a walker's sweater,
//!    a bag they carry; the half-resolution search skips those patches
//!    too, so a striped sweater never crowds the ball out of its
//!    candidates);
//! 7. back-projection of the centroid at the mean depth plus two thirds of
//!    the ball's radius (the visible cap's mean depth lies that far in front
//!    of the centre), then the camera-to-world transform.
//!
//! Buffers are reused from frame to frame.

use nalgebra::Vector3;
use opencv::core::{self, Mat, Point, Rect, Scalar, Size, ToInputArray, Vec3f, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use super::background::DepthBackground;
use super::people::{PeopleFinder, Person};
use super::{BallColor, CameraModel, PerceptionConfig, PerceptionError, RgbdFrame};

/// A ball found in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BallDetection {
    pub color: String,
    /// The ball's centre in the world frame, metres.
    pub pos_m: Vector3<f64>,
    pub u_px: f64,
    pub v_px: f64,
    pub radius_px: f64,
    /// Pixels active in both masks that had a depth reading.
    pub depth_pixels: u32,
}

/// Where a colour's ball was last seen, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    u: f64,
    v: f64,
    du: f64,
    dv: f64,
    radius_px: f64,
    lost: u32,
    /// Consecutive frames it moved less than [`STILL_PX`].
    still: u32,
}

/// Motion per frame below which a ball counts as still: the centroid's
/// jitter from the sensor's noise is about a pixel (lateral noise 0.8 px,
/// docs/PERCEPTION.md); 3 px is 1.3 cm a frame (0.4 m/s) at 2.5 m.
const STILL_PX: f64 = 3.0;
/// A ball still for this many frames (half a second) is at rest: in the
/// palm or on the floor.
const STILL_FRAMES: u32 = 15;
/// While the tracked ball is at rest, the whole frame is searched every
/// this many frames for another ball of its colour (a throw must not hide
/// behind a ball lying in view).
const STILL_SEARCH_EVERY: u32 = 5;

/// Frames a track survives without a detection before a full search.
const TRACK_PATIENCE: u32 = 2;
/// Fewest pixels with depth that make a detection.
const MIN_DEPTH_PIXELS: u32 = 10;
/// A jump in depth between neighbouring pixels of a colour's mask larger
/// than this separates two things: a ball's own surface spans its 3.5 cm
/// radius, and the sensor's noise and steps (about 1.8 cm at 2.5 m) fit too.
const DEPTH_EDGE_M: f64 = 0.08;
/// A blob with more than this share of the ring around it (1.3 to 2 radii)
/// in its colour at its depth is a piece of a larger surface of that
/// colour (a shirt), not a ball.
const MAX_SAME_SURFACE_RING: f64 = 0.35;
/// A blob that touches a surface of its colour at its depth (more than
/// [`MIN_SAME_SURFACE_RING`] of the ring) and has more than this share of
/// the ring either of that surface or nearer to the camera is a patch of
/// that surface seen past other things (a shirt between an arm and a
/// cushion). A ball in a closing hand has fingers in front, but no surface
/// of its colour beside it.
const MAX_IN_FRONT_RING: f64 = 0.35;
const MIN_SAME_SURFACE_RING: f64 = 0.02;
/// A new sighting with more than this share of the ring around it at its
/// depth, of any colour, is flush with a surface: a patch of a cardboard
/// box whose noisy colour strays into the ball's, a stripe or a print on
/// clothing. A ball flies free: the ring around it lies behind it (the
/// room, the thrower's body), except where the hand that has just let it
/// go still touches it.
const MAX_LEVEL_RING: f64 = 0.6;

/// The pipeline's state: settings, camera, tracks and reusable buffers.
pub struct BallDetector {
    pub config: PerceptionConfig,
    pub camera: CameraModel,
    tracks: Vec<(String, Option<Track>)>,
    kernel: Mat,
    hsv: Mat,
    mask_depth: Mat,
    mask_color: Mat,
    tmp: Mat,
    both: Mat,
    opened: Mat,
    blurred: Mat,
    mask16: Mat,
    depth_in: Mat,
    depth_hi: Mat,
    depth_max: Mat,
    depth_min: Mat,
    tmp16: Mat,
    edges: Mat,
    small_color: Mat,
    small_depth: Mat,
    small_hsv: Mat,
    small_mask_depth: Mat,
    labels: Mat,
    stats: Mat,
    centroids: Mat,
    circles: Vector<Vec3f>,
    /// Reused per circle: (x, y, raw depth) of its pixels in the mask, and
    /// their nonzero depths.
    pixels: Vec<(u16, u16, u16)>,
    depths: Vec<u16>,
    /// Windows searched in the last call (for the benchmark's accounting).
    pub last_full_searches: u32,
    /// Frames seen so far (paces the searches past a ball at rest).
    frames: u32,
    rest_spots: RestSpots,
    /// The room without its people: a ball stands in front of it.
    background: DepthBackground,
    people: PeopleFinder,
    /// The people of the frame `people_frame` counted (found once a frame).
    people_now: Vec<Person>,
    people_frame: Option<u32>,
}

impl BallDetector {
    pub fn new(
        config: PerceptionConfig,
        camera: CameraModel,
    ) -> Result<BallDetector, PerceptionError> {
        super::quiet_opencv();
        let kernel = imgproc::get_structuring_element(
            imgproc::MORPH_ELLIPSE,
            Size::new(3, 3),
            Point::new(-1, -1),
        )?;
        let tracks = config
            .colors
            .iter()
            .map(|c| (c.name.clone(), None))
            .collect();
        Ok(BallDetector {
            config,
            tracks,
            kernel,
            hsv: Mat::default(),
            mask_depth: Mat::default(),
            mask_color: Mat::default(),
            tmp: Mat::default(),
            both: Mat::default(),
            opened: Mat::default(),
            blurred: Mat::default(),
            mask16: Mat::default(),
            depth_in: Mat::default(),
            depth_hi: Mat::default(),
            depth_max: Mat::default(),
            depth_min: Mat::default(),
            tmp16: Mat::default(),
            edges: Mat::default(),
            small_color: Mat::default(),
            small_depth: Mat::default(),
            small_hsv: Mat::default(),
            small_mask_depth: Mat::default(),
            labels: Mat::default(),
            stats: Mat::default(),
            centroids: Mat::default(),
            circles: Vector::new(),
            pixels: Vec::new(),
            depths: Vec::new(),
            last_full_searches: 0,
            frames: 0,
            rest_spots: RestSpots::default(),
            background: DepthBackground::new(camera.width, camera.height, camera.depth_unit_m),
            people: PeopleFinder::new(),
            people_now: Vec::new(),
            people_frame: None,
            camera,
        })
    }

    /// The people in front of the room in `frame` (the frame last given
    /// to [`Self::detect`], whose depth the background has taken).
    pub fn people(&mut self, frame: &RgbdFrame) -> Vec<Person> {
        self.find_people(frame);
        self.people_now.clone()
    }

    /// Finds the people of `frame` once (the frame `detect` took last).
    fn find_people(&mut self, frame: &RgbdFrame) {
        if self.people_frame != Some(self.frames) {
            self.people_now = self.people.find(frame, &self.background, &self.camera);
            self.people_frame = Some(self.frames);
        }
    }

    /// The background model the pipeline keeps.
    pub fn background(&self) -> &DepthBackground {
        &self.background
    }

    /// Forgets every track (the next frame is searched in full).
    pub fn reset(&mut self) {
        for t in &mut self.tracks {
            t.1 = None;
        }
    }

    /// The ball's radius in pixels at depth `z_m`.
    fn radius_at(&self, z_m: f64) -> f64 {
        self.camera.fx * 0.5 * self.config.ball_diameter_m / z_m
    }

    fn depth_window_raw(&self) -> (f64, f64) {
        let unit = self.camera.depth_unit_m;
        (
            self.config.depth_near_m / unit,
            self.config.depth_far_m / unit,
        )
    }

    /// Finds the balls of the `active` colours (unknown names are ignored).
    pub fn detect(
        &mut self,
        frame: &RgbdFrame,
        active: &[String],
    ) -> Result<Vec<BallDetection>, PerceptionError> {
        let (w, h) = (self.camera.width, self.camera.height);
        if frame.width != w || frame.height != h || !frame.is_consistent() {
            return Err(PerceptionError::FrameSize {
                got: format!(
                    "{}x{} with {} colour bytes and {} depth values",
                    frame.width,
                    frame.height,
                    frame.color_bgr.len(),
                    frame.depth_raw.len()
                ),
                expected: format!("{w}x{h}"),
            });
        }
        let flat = Mat::new_rows_cols_with_data::<u8>(h as i32, (w * 3) as i32, &frame.color_bgr)?;
        let color = flat.reshape(3, h as i32)?;
        let depth = Mat::new_rows_cols_with_data::<u16>(h as i32, w as i32, &frame.depth_raw)?;
        self.last_full_searches = 0;
        self.frames = self.frames.wrapping_add(1);
        self.background.update(&frame.depth_raw, &frame.color_bgr);
        let mut found = Vec::new();
        let mut searched = false;
        // The people in front of the room, once a frame: what they wear and
        // carry is never a ball.
        self.find_people(frame);
        for name in active {
            let Some(ti) = self.tracks.iter().position(|(n, _)| n == name) else {
                continue;
            };
            let Some(ball_color) = self.config.color(name).cloned() else {
                continue;
            };
            let track = self.tracks[ti].1;
            let mut detection = None;
            if let Some(t) = track.filter(|t| t.lost <= TRACK_PATIENCE) {
                let steps = f64::from(t.lost + 1);
                let (pu, pv) = (t.u + t.du * steps, t.v + t.dv * steps);
                let half = (3.0 * t.radius_px + 1.5 * t.du.hypot(t.dv) * steps).clamp(24.0, 120.0);
                detection = self.detect_in(
                    &color,
                    &depth,
                    frame,
                    &ball_color,
                    window(pu, pv, half, w, h),
                    Room::TrackedHere,
                )?;
            }
            // A ball at rest is looked past now and then for another one:
            // its place, and those of other balls found at rest, are
            // skipped.
            let frames = self.frames;
            let resting = match (&detection, track) {
                (Some(d), Some(t)) if t.still >= STILL_FRAMES => {
                    self.rest_spots
                        .note(name, d.u_px, d.v_px, d.radius_px, frames);
                    frames % STILL_SEARCH_EVERY == 0
                }
                _ => false,
            };
            if detection.is_none() || resting {
                if !searched {
                    self.prepare_search(&color, &depth)?;
                    searched = true;
                }
                self.last_full_searches += 1;
                // Balls away from where balls were lying come first; those
                // lying still only when nothing else is found (and not at
                // all when looking past one).
                let (fresh, lying): (Vec<_>, Vec<_>) = self
                    .search(&ball_color)?
                    .into_iter()
                    .partition(|&(cu, cv, _)| !self.rest_spots.refresh(name, cu, cv, frames));
                let lying = if resting { Vec::new() } else { lying };
                let mut found = None;
                for (away_from_rest, candidates) in [(true, fresh), (false, lying)] {
                    for (cu, cv, r) in candidates {
                        let half = (3.0 * r).max(20.0);
                        let Some(d) = self.detect_in(
                            &color,
                            &depth,
                            frame,
                            &ball_color,
                            window(cu, cv, half, w, h),
                            Room::InFront,
                        )?
                        else {
                            continue;
                        };
                        // The window may have caught the ball at rest instead.
                        if away_from_rest && self.rest_spots.refresh(name, d.u_px, d.v_px, frames) {
                            continue;
                        }
                        found = Some(d);
                        break;
                    }
                    if found.is_some() {
                        break;
                    }
                }
                // Looking past a ball at rest and finding nothing else keeps it.
                if found.is_some() {
                    detection = found;
                }
            }
            self.tracks[ti].1 = next_track(track, detection.as_ref());
            found.extend(detection);
        }
        Ok(found)
    }

    /// The straightforward pipeline: every step on the whole frame at full
    /// resolution, no tracking. The baseline the benchmark compares the
    /// windowed pipeline with, and a cross-check for it in tests.
    pub fn detect_full_frame(
        &mut self,
        frame: &RgbdFrame,
        color_name: &str,
    ) -> Result<Option<BallDetection>, PerceptionError> {
        let (w, h) = (self.camera.width as i32, self.camera.height as i32);
        if frame.width as i32 != w || frame.height as i32 != h || !frame.is_consistent() {
            return Err(PerceptionError::FrameSize {
                got: format!("{}x{}", frame.width, frame.height),
                expected: format!("{w}x{h}"),
            });
        }
        let Some(ball_color) = self.config.color(color_name).cloned() else {
            return Ok(None);
        };
        let flat = Mat::new_rows_cols_with_data::<u8>(h, w * 3, &frame.color_bgr)?;
        let color = flat.reshape(3, h)?;
        let depth = Mat::new_rows_cols_with_data::<u16>(h, w, &frame.depth_raw)?;
        self.detect_in(
            &color,
            &depth,
            frame,
            &ball_color,
            Some(Rect::new(0, 0, w, h)),
            Room::InFront,
        )
    }

    /// Half-resolution HSV and depth mask of the whole frame, shared by the
    /// searches of every lost colour.
    fn prepare_search(
        &mut self,
        color: &(impl MatTraitConst + ToInputArray),
        depth: &(impl MatTraitConst + ToInputArray),
    ) -> Result<(), PerceptionError> {
        let half = Size::new(color.cols() / 2, color.rows() / 2);
        imgproc::resize(
            color,
            &mut self.small_color,
            half,
            0.0,
            0.0,
            imgproc::INTER_NEAREST,
        )?;
        imgproc::resize(
            depth,
            &mut self.small_depth,
            half,
            0.0,
            0.0,
            imgproc::INTER_NEAREST,
        )?;
        let (near, far) = self.depth_window_raw();
        core::in_range(
            &self.small_depth,
            &Scalar::all(near.max(1.0)),
            &Scalar::all(far),
            &mut self.small_mask_depth,
        )?;
        imgproc::cvt_color(
            &self.small_color,
            &mut self.small_hsv,
            imgproc::COLOR_BGR2HSV,
            0,
        )?;
        Ok(())
    }

    /// Candidate blobs of `ball_color` in the prepared half-resolution frame:
    /// (u, v, radius) in full-resolution pixels, largest first.
    fn search(&mut self, ball_color: &BallColor) -> Result<Vec<(f64, f64, f64)>, PerceptionError> {
        let hsv = std::mem::take(&mut self.small_hsv);
        let depth_mask = std::mem::take(&mut self.small_mask_depth);
        let depth = std::mem::take(&mut self.small_depth);
        let r = self.select(&hsv, &depth, &depth_mask, ball_color);
        self.small_hsv = hsv;
        self.small_mask_depth = depth_mask;
        self.small_depth = depth;
        r?;
        self.keep_only_new(ball_color)?;
        let n = imgproc::connected_components_with_stats(
            &self.opened,
            &mut self.labels,
            &mut self.stats,
            &mut self.centroids,
            8,
            core::CV_32S,
        )?;
        // A ball spans a few half-resolution pixels at the far limit, and no
        // more than its size at the near limit (with slack).
        let r_near = self.radius_at(self.config.depth_near_m) / 2.0;
        let max_area = (std::f64::consts::PI * (1.6 * r_near).powi(2)) as i32;
        let mut out = Vec::new();
        let cols = self.small_depth.cols().max(0) as usize;
        let small_depth = self.small_depth.data_typed::<u16>()?;
        for i in 1..n {
            let area = *self.stats.at_2d::<i32>(i, imgproc::CC_STAT_AREA)?;
            if !(3..=max_area).contains(&area) {
                continue;
            }
            let cu = *self.centroids.at_2d::<f64>(i, 0)?;
            let cv = *self.centroids.at_2d::<f64>(i, 1)?;
            // What a person walking past wears or carries is not searched:
            // a striped sweater's many patches would crowd the ball out.
            let raw = small_depth
                .get(cv.round() as usize * cols + cu.round() as usize)
                .copied()
                .unwrap_or(0);
            let z_m = f64::from(raw) * self.camera.depth_unit_m;
            if raw != 0 && self.people.worn(2.0 * cu + 0.5, 2.0 * cv + 0.5, z_m) {
                continue;
            }
            out.push((
                area,
                2.0 * cu + 0.5,
                2.0 * cv + 0.5,
                2.0 * (f64::from(area) / std::f64::consts::PI).sqrt(),
            ));
        }
        out.sort_by_key(|c| std::cmp::Reverse(c.0));
        Ok(out
            .into_iter()
            .take(4)
            .map(|(_, u, v, r)| (u, v, r))
            .collect())
    }

    /// Clears from the half-resolution mask in `opened` the pixels the
    /// room held all along (the background's depth there, and its colour
    /// already the ball's): the search then looks only at what is new in
    /// the room, and a room full of red things costs no more than an
    /// empty one.
    fn keep_only_new(&mut self, ball_color: &BallColor) -> Result<(), PerceptionError> {
        let cols = self.opened.cols().max(0) as usize;
        let depth = self.small_depth.data_typed::<u16>()?;
        let mask = self.opened.data_bytes_mut()?;
        for (i, m) in mask.iter_mut().enumerate() {
            if *m == 0 {
                continue;
            }
            let (x, y) = (2 * (i % cols), 2 * (i / cols));
            let raw = depth.get(i).copied().unwrap_or(0);
            let new_here = self.background.foreground_at(x, y, raw)
                || self
                    .background
                    .color_at(x, y)
                    .is_none_or(|bgr| !ball_color.contains(hsv_of(bgr)));
            if !new_here {
                *m = 0;
            }
        }
        Ok(())
    }

    /// Steps 1-3 in a window: depth mask, HSV, then [`Self::select`].
    fn masks(
        &mut self,
        color: &impl ToInputArray,
        depth: &impl ToInputArray,
        ball_color: &BallColor,
    ) -> Result<(), PerceptionError> {
        let (near, far) = self.depth_window_raw();
        core::in_range(
            depth,
            &Scalar::all(near.max(1.0)),
            &Scalar::all(far),
            &mut self.mask_depth,
        )?;
        imgproc::cvt_color(color, &mut self.hsv, imgproc::COLOR_BGR2HSV, 0)?;
        let hsv = std::mem::take(&mut self.hsv);
        let depth_mask = std::mem::take(&mut self.mask_depth);
        let r = self.select(&hsv, depth, &depth_mask, ball_color);
        self.hsv = hsv;
        self.mask_depth = depth_mask;
        r
    }

    /// The colour's HSV boxes or-ed, and-ed with the depth mask, cut along
    /// depth edges inside it ([`Self::cut_depth_edges`]), opened: the result
    /// is in `opened`.
    fn select(
        &mut self,
        hsv: &Mat,
        depth: &impl ToInputArray,
        depth_mask: &Mat,
        ball_color: &BallColor,
    ) -> Result<(), PerceptionError> {
        for (k, r) in ball_color.ranges.iter().enumerate() {
            let lo = Scalar::new(r.lo[0].into(), r.lo[1].into(), r.lo[2].into(), 0.0);
            let hi = Scalar::new(r.hi[0].into(), r.hi[1].into(), r.hi[2].into(), 0.0);
            if k == 0 {
                core::in_range(hsv, &lo, &hi, &mut self.mask_color)?;
            } else {
                core::in_range(hsv, &lo, &hi, &mut self.tmp)?;
                core::bitwise_or(
                    &self.mask_color,
                    &self.tmp,
                    &mut self.both,
                    &core::no_array(),
                )?;
                std::mem::swap(&mut self.mask_color, &mut self.both);
            }
        }
        core::bitwise_and(
            &self.mask_color,
            depth_mask,
            &mut self.both,
            &core::no_array(),
        )?;
        self.cut_depth_edges(depth)?;
        imgproc::morphology_ex(
            &self.both,
            &mut self.opened,
            imgproc::MORPH_OPEN,
            &self.kernel,
            Point::new(-1, -1),
            1,
            core::BORDER_CONSTANT,
            imgproc::morphology_default_border_value()?,
        )?;
        Ok(())
    }

    /// Removes from the mask in `both` the pixels where its depth jumps:
    /// those whose 3x3 neighbours in the mask span more than
    /// [`DEPTH_EDGE_M`]. A ball in front of a shirt (or a poster, a cushion)
    /// of its colour is one blob in colour, but 15 cm or more nearer: the
    /// cut makes it a blob of its own. Neighbours outside the mask do not
    /// count, so a ball against anything else keeps its rim.
    fn cut_depth_edges(&mut self, depth: &impl ToInputArray) -> Result<(), PerceptionError> {
        let edge_raw = DEPTH_EDGE_M / self.camera.depth_unit_m;
        // The mask as 16 bits (0 or 65535): depth inside it, 0 outside; and
        // depth inside it, 65535 outside.
        self.both
            .convert_to(&mut self.mask16, core::CV_16U, 257.0, 0.0)?;
        core::bitwise_and(depth, &self.mask16, &mut self.depth_in, &core::no_array())?;
        core::bitwise_not(&self.mask16, &mut self.tmp16, &core::no_array())?;
        core::bitwise_or(
            &self.depth_in,
            &self.tmp16,
            &mut self.depth_hi,
            &core::no_array(),
        )?;
        let rect = Mat::default();
        let border = imgproc::morphology_default_border_value()?;
        imgproc::dilate(
            &self.depth_in,
            &mut self.depth_max,
            &rect,
            Point::new(-1, -1),
            1,
            core::BORDER_CONSTANT,
            Scalar::all(0.0),
        )?;
        imgproc::erode(
            &self.depth_hi,
            &mut self.depth_min,
            &rect,
            Point::new(-1, -1),
            1,
            core::BORDER_CONSTANT,
            border,
        )?;
        core::subtract(
            &self.depth_max,
            &self.depth_min,
            &mut self.tmp16,
            &core::no_array(),
            core::CV_16U,
        )?;
        core::compare(
            &self.tmp16,
            &Scalar::all(edge_raw),
            &mut self.edges,
            core::CMP_GT,
        )?;
        core::bitwise_not(&self.edges, &mut self.tmp, &core::no_array())?;
        core::bitwise_and(
            &self.both,
            &self.tmp,
            &mut self.mask_color,
            &core::no_array(),
        )?;
        std::mem::swap(&mut self.both, &mut self.mask_color);
        Ok(())
    }

    /// Steps 1-6 in the window `win`.
    fn detect_in(
        &mut self,
        color: &impl MatTraitConst,
        depth: &impl MatTraitConst,
        frame: &RgbdFrame,
        ball_color: &BallColor,
        win: Option<Rect>,
        room: Room,
    ) -> Result<Option<BallDetection>, PerceptionError> {
        let Some(win) = win else { return Ok(None) };
        let color_roi = Mat::roi(color, win)?;
        let depth_roi = Mat::roi(depth, win)?;
        self.masks(&color_roi, &depth_roi, ball_color)?;
        let max_r = self.radius_at(self.config.depth_near_m).ceil() as i32 + 2;
        imgproc::gaussian_blur(
            &self.opened,
            &mut self.blurred,
            Size::new(5, 5),
            1.2,
            1.2,
            core::BORDER_DEFAULT,
        )?;
        self.circles.clear();
        imgproc::hough_circles(
            &self.blurred,
            &mut self.circles,
            imgproc::HOUGH_GRADIENT,
            1.0,
            f64::from(max_r),
            100.0,
            8.0,
            2,
            max_r,
        )?;
        let mask = self.opened.data_bytes()?;
        let ww = win.width as usize;
        let fw = frame.width as usize;
        for c in self.circles.iter() {
            let (cx, cy, r) = (f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
            // Pixels in both masks inside the circle (with a margin).
            let reach = 1.3 * r + 1.0;
            let (x0, x1) = (
                (cx - reach).floor().max(0.0) as usize,
                ((cx + reach).ceil() as usize).min(ww),
            );
            let (y0, y1) = (
                (cy - reach).floor().max(0.0) as usize,
                ((cy + reach).ceil() as usize).min(win.height as usize),
            );
            // (x, y, raw depth) of the pixels in the mask, 0 for no depth.
            let mut pixels = std::mem::take(&mut self.pixels);
            pixels.clear();
            for y in y0..y1 {
                for x in x0..x1 {
                    let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                    if dx * dx + dy * dy > reach * reach || mask[y * ww + x] == 0 {
                        continue;
                    }
                    let raw = frame.depth_raw[(win.y as usize + y) * fw + win.x as usize + x];
                    pixels.push((x as u16, y as u16, raw));
                }
            }
            // One surface: the pixels within DEPTH_EDGE_M of their median
            // depth. A circle over two things of the colour at different
            // depths (a cushion in front of a shirt) has no ball's depth.
            let mut depths = std::mem::take(&mut self.depths);
            depths.clear();
            depths.extend(pixels.iter().map(|p| p.2).filter(|&d| d != 0));
            let with_depth = depths.len();
            let median = if with_depth > 0 {
                let mid = with_depth / 2;
                *depths.select_nth_unstable(mid).1
            } else {
                0
            };
            self.depths = depths;
            let tolerance = DEPTH_EDGE_M / self.camera.depth_unit_m;
            let near_median = |d: u16| (f64::from(d) - f64::from(median)).abs() <= tolerance;
            let (mut n, mut su, mut sv, mut sz) = (0u32, 0.0, 0.0, 0.0);
            let mut active = 0u32;
            let mut in_front = 0u32;
            let (wx, wy) = (win.x as usize, win.y as usize);
            for &(x, y, raw) in &pixels {
                if raw != 0 && !near_median(raw) {
                    continue;
                }
                active += 1;
                if raw == 0 {
                    continue;
                }
                n += 1;
                su += f64::from(x) + 0.5;
                sv += f64::from(y) + 0.5;
                sz += f64::from(raw);
                // New here: in front of the room, or where the room was not
                // of the ball's colour (a ball just out of the thrower's
                // hand, a few centimetres in front of the body).
                let (fx, fy) = (wx + usize::from(x), wy + usize::from(y));
                let new_here = self.background.foreground_at(fx, fy, raw)
                    || self
                        .background
                        .color_at(fx, fy)
                        .is_some_and(|bgr| !ball_color.contains(hsv_of(bgr)));
                if new_here {
                    in_front += 1;
                }
            }
            self.pixels = pixels;
            if n < MIN_DEPTH_PIXELS || (n as usize) * 10 < with_depth * 7 {
                continue;
            }
            // A ball stands in front of the room: a thing of its colour that
            // was there from the start (a lamp, candles on a sill, a bin) is
            // part of the background. A ball being tracked may come to lie
            // against the room (in the palm, on the floor) and stays found.
            if room == Room::InFront && in_front * 2 < n {
                continue;
            }
            let z_surface = sz / f64::from(n) * self.camera.depth_unit_m;
            let u = f64::from(win.x) + su / f64::from(n) - 0.5;
            let v = f64::from(win.y) + sv / f64::from(n) - 0.5;
            // Part of a person in front of the room (a stripe of a
            // sweater, a red bag), new or tracked onto them: not a ball. A
            // ball in flight stands apart from the people behind it.
            if self.people.worn(u, v, z_surface) {
                continue;
            }
            let radius_m = 0.5 * self.config.ball_diameter_m;
            let z = z_surface + radius_m * 2.0 / 3.0;
            // The blob must be the size of a ball at that depth: between a
            // quarter of the disc (occluded by the hand) and 1.6 times it.
            let expected_px = self.radius_at(z);
            let disc = std::f64::consts::PI * expected_px * expected_px;
            let ratio = f64::from(active) / disc;
            if !(0.25..=1.6).contains(&ratio) {
                continue;
            }
            let cont = self.continues_around(mask, frame, ball_color, win, (cx, cy, r), z_surface);
            // A ball: the circle its size at its depth; not a piece of a
            // larger surface of its colour (the ring around it of that
            // colour at that depth), nor, touching such a surface, a piece
            // of it seen past something in front or less than half a disc.
            let Ring {
                same,
                nearer,
                level,
            } = cont;
            let radius_fits = (0.5..=1.5).contains(&(r / expected_px));
            if !radius_fits
                || (room == Room::InFront && level > MAX_LEVEL_RING)
                || same > MAX_SAME_SURFACE_RING
                || (same > MIN_SAME_SURFACE_RING
                    && (same + nearer > MAX_IN_FRONT_RING || ratio < 0.5))
            {
                continue;
            }
            let pos_m = self.camera.back_project(u, v, z);
            return Ok(Some(BallDetection {
                color: ball_color.name.clone(),
                pos_m,
                u_px: u,
                v_px: v,
                radius_px: expected_px,
                depth_pixels: n,
            }));
        }
        Ok(None)
    }
}

/// What a candidate must show of the room.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Room {
    /// Stand in front of the background (a new sighting).
    InFront,
    /// Nothing: the colour's ball was tracked into this window, so it moved
    /// here; it may now lie against the room (in a palm, on the floor).
    TrackedHere,
}

/// What lies in the ring 1.3 to 2 radii around a candidate circle, as
/// shares of the ring's pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ring {
    /// In the colour's mask at the blob's depth (within [`DEPTH_EDGE_M`]):
    /// near 0 for a ball, high for a ball-sized piece of a shirt of its
    /// colour.
    same: f64,
    /// Nearer the camera than the blob: what hides part of it.
    nearer: f64,
    /// At the blob's depth, of any colour: high for a patch flush with a
    /// surface, low for a ball in flight.
    level: f64,
}

impl BallDetector {
    /// What lies in the ring around the circle `(cx, cy, r)` (window
    /// pixels) whose blob's surface is at `z_surface_m`.
    fn continues_around(
        &self,
        mask: &[u8],
        frame: &RgbdFrame,
        ball_color: &BallColor,
        win: Rect,
        (cx, cy, r): (f64, f64, f64),
        z_surface_m: f64,
    ) -> Ring {
        let (inner, outer) = (1.3 * r + 1.0, 2.0 * r + 2.0);
        let (ww, fw, fh) = (win.width as usize, frame.width as i64, frame.height as i64);
        // In frame pixels: the ring may reach past the window (the mask is
        // known only inside it; depth everywhere).
        let (fcx, fcy) = (f64::from(win.x) + cx, f64::from(win.y) + cy);
        let (x0, x1) = (
            ((fcx - outer).floor() as i64).max(0),
            ((fcx + outer).ceil() as i64).min(fw),
        );
        let (y0, y1) = (
            ((fcy - outer).floor() as i64).max(0),
            ((fcy + outer).ceil() as i64).min(fh),
        );
        let in_window = |x: i64, y: i64| {
            let (wx, wy) = (x - i64::from(win.x), y - i64::from(win.y));
            (0..i64::from(win.width)).contains(&wx) && (0..i64::from(win.height)).contains(&wy)
        };
        let (mut ring, mut same, mut nearer, mut level) = (0u32, 0u32, 0u32, 0u32);
        for y in y0..y1 {
            for x in x0..x1 {
                let (dx, dy) = (x as f64 + 0.5 - fcx, y as f64 + 0.5 - fcy);
                let d2 = dx * dx + dy * dy;
                if d2 <= inner * inner || d2 > outer * outer {
                    continue;
                }
                ring += 1;
                let raw = frame.depth_raw[(y * fw + x) as usize];
                let z = f64::from(raw) * self.camera.depth_unit_m;
                if raw == 0 {
                    continue;
                }
                if z < z_surface_m - DEPTH_EDGE_M {
                    nearer += 1;
                } else if (z - z_surface_m).abs() < DEPTH_EDGE_M {
                    level += 1;
                    // Inside the window the mask says; beyond it, the colour.
                    let of_color = if in_window(x, y) {
                        mask[(y - i64::from(win.y)) as usize * ww + (x - i64::from(win.x)) as usize]
                            != 0
                    } else {
                        let i = (y * fw + x) as usize * 3;
                        let bgr = [
                            frame.color_bgr[i],
                            frame.color_bgr[i + 1],
                            frame.color_bgr[i + 2],
                        ];
                        ball_color.contains(hsv_of(bgr))
                    };
                    if of_color {
                        same += 1;
                    }
                }
            }
        }
        let ring = f64::from(ring.max(1));
        Ring {
            same: f64::from(same) / ring,
            nearer: f64::from(nearer) / ring,
            level: f64::from(level) / ring,
        }
    }
}

/// OpenCV's 8-bit BGR to HSV (H in 0-180, S and V in 0-255), for a pixel.
fn hsv_of([b, g, r]: [u8; 3]) -> [u8; 3] {
    let (bf, gf, rf) = (f64::from(b), f64::from(g), f64::from(r));
    let v = bf.max(gf).max(rf);
    let min = bf.min(gf).min(rf);
    let delta = v - min;
    let s = if v > 0.0 { 255.0 * delta / v } else { 0.0 };
    let h = if delta == 0.0 {
        0.0
    } else if v == rf {
        60.0 * (gf - bf) / delta
    } else if v == gf {
        120.0 + 60.0 * (bf - rf) / delta
    } else {
        240.0 + 60.0 * (rf - gf) / delta
    };
    let h = if h < 0.0 { h + 360.0 } else { h };
    [
        (h / 2.0).round().min(180.0) as u8,
        s.round() as u8,
        v.round() as u8,
    ]
}

/// The track after a frame: moved to the detection (with the motion since
/// the last sighting), or one more frame lost, or dropped.
fn next_track(track: Option<Track>, detection: Option<&BallDetection>) -> Option<Track> {
    match (detection, track) {
        (Some(d), Some(t)) if t.lost <= TRACK_PATIENCE => {
            let steps = f64::from(t.lost + 1);
            let (du, dv) = ((d.u_px - t.u) / steps, (d.v_px - t.v) / steps);
            // A jump of more than a few radii is another ball.
            let same = du.hypot(dv) < 6.0 * t.radius_px.max(d.radius_px);
            Some(Track {
                du: if same { du } else { 0.0 },
                dv: if same { dv } else { 0.0 },
                u: d.u_px,
                v: d.v_px,
                radius_px: d.radius_px,
                lost: 0,
                still: if same && du.hypot(dv) < STILL_PX {
                    t.still + 1
                } else {
                    0
                },
            })
        }
        (Some(d), _) => Some(Track {
            u: d.u_px,
            v: d.v_px,
            du: 0.0,
            dv: 0.0,
            radius_px: d.radius_px,
            lost: 0,
            still: 0,
        }),
        (None, Some(t)) if t.lost < TRACK_PATIENCE => Some(Track {
            lost: t.lost + 1,
            ..t
        }),
        (None, _) => None,
    }
}

/// Where balls were last seen lying still, per colour, in pixels: the
/// searches past a ball at rest skip them. A place not seen again for
/// [`REST_SPOT_FRAMES`] is forgotten (the ball was picked up).
#[derive(Debug, Default)]
struct RestSpots {
    spots: Vec<RestSpot>,
}

#[derive(Debug)]
struct RestSpot {
    color: String,
    u: f64,
    v: f64,
    near_px: f64,
    seen_frame: u32,
}

/// Frames (2 s) a resting ball's place is remembered without a sighting.
const REST_SPOT_FRAMES: u32 = 60;

impl RestSpots {
    /// A ball of `color` lies still at (u, v).
    fn note(&mut self, color: &str, u: f64, v: f64, radius_px: f64, frame: u32) {
        self.spots
            .retain(|s| frame.wrapping_sub(s.seen_frame) <= REST_SPOT_FRAMES);
        if !self.refresh(color, u, v, frame) {
            self.spots.push(RestSpot {
                color: color.to_string(),
                u,
                v,
                near_px: 2.0 * radius_px,
                seen_frame: frame,
            });
        }
    }

    /// True (and the place's sighting renewed) if (u, v) is where a ball
    /// of `color` was lying.
    fn refresh(&mut self, color: &str, u: f64, v: f64, frame: u32) -> bool {
        let hit = self.spots.iter_mut().find(|s| {
            s.color == color
                && frame.wrapping_sub(s.seen_frame) <= REST_SPOT_FRAMES
                && (s.u - u).hypot(s.v - v) < s.near_px
        });
        match hit {
            Some(s) => {
                s.seen_frame = frame;
                true
            }
            None => false,
        }
    }
}

/// A square window of half-size `half` around (u, v), clipped to the image;
/// None if too little of it is inside.
fn window(u: f64, v: f64, half: f64, w: u32, h: u32) -> Option<Rect> {
    if !(u.is_finite() && v.is_finite()) {
        return None;
    }
    let x0 = (u - half).floor().max(0.0) as i32;
    let y0 = (v - half).floor().max(0.0) as i32;
    let x1 = ((u + half).ceil() as i32).min(w as i32);
    let y1 = ((v + half).ceil() as i32).min(h as i32);
    (x1 - x0 >= 8 && y1 - y0 >= 8).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}
