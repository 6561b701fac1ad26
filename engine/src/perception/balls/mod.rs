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
//!    colour that were there all along are never balls; a ball found
//!    near where its track predicts it ([`Room::TrackedNear`]) moved there
//!    and may lie against the room (a palm, the floor) for half a second
//!    ([`FLUSH_FRAMES`]) while its prediction is in the image, but a track
//!    never jumps onto, nor comes to rest on, a thing that was there all
//!    along; a new sighting is a whole disc inside the image; and no
//!    sighting, new or tracked, is part of a person in
//!    front of the room (`super::people`: a stripe of a walker's sweater,
//!    a bag they carry; the half-resolution search skips those patches
//!    too, so a striped sweater never crowds the ball out of its
//!    candidates);
//! 7. back-projection of the centroid at the mean depth plus two thirds of
//!    the ball's radius (the visible cap's mean depth lies that far in front
//!    of the centre), then the camera-to-world transform.
//!
//! Buffers are reused from frame to frame.
//!
//! The rooms: this file holds the detector, its per-colour tracks and
//! [`BallDetector::detect`], which picks each colour's window; `search` the
//! half-resolution search of the whole frame for a lost colour and the
//! shared masks; `window` steps 1-6 in one window; `ring` what lies around
//! a candidate circle (a ball stands free, a patch of a shirt does not);
//! `rest` the spots where a ball lies still.

mod rest;
mod ring;
mod search;
mod window;

use nalgebra::Vector3;
use opencv::core::{Mat, Point, Rect, Size, Vec3f, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use super::background::DepthBackground;
use super::people::{PeopleFinder, Person};
use super::{CameraModel, PerceptionConfig, PerceptionError, RgbdFrame};
use rest::RestSpots;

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
    /// Consecutive frames it was found only because a track may lie
    /// against the room (not new here: flush with a thing of its colour
    /// that was there all along).
    flush: u32,
}

/// A track found flush with the room this many frames in a row (half a
/// second) is lying on a thing of its colour that was there all along, or
/// is that thing: it must stand in front of the room again to go on. A
/// ball in closing fingers is flush for a few frames; a track that came to
/// rest on a stripe of a sweater past which its ball rolled out of view,
/// or on a floor of its colour at the image's edge, stayed for good before.
const FLUSH_FRAMES: u32 = 15;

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
            let mut flush = false;
            if let Some(t) = track.filter(|t| t.lost <= TRACK_PATIENCE) {
                let steps = f64::from(t.lost + 1);
                let (pu, pv) = (t.u + t.du * steps, t.v + t.dv * steps);
                let motion_px = t.du.hypot(t.dv) * steps;
                let half = (3.0 * t.radius_px + 1.5 * motion_px).clamp(24.0, 120.0);
                let room = Room::TrackedNear {
                    u_px: pu,
                    v_px: pv,
                    reach_px: TRACK_REACH_RADII * t.radius_px + 0.5 * motion_px,
                    // Flush with the room too long, or predicted out of
                    // the image (its ball has left the view: what lies at
                    // the edge where it left is the room's), it must stand
                    // in front of the room.
                    may_lie: t.flush < FLUSH_FRAMES && inside(pu, pv, t.radius_px, w, h),
                };
                if let Some(f) = self.detect_in(
                    &color,
                    &depth,
                    frame,
                    &ball_color,
                    window(pu, pv, half, w, h),
                    room,
                )? {
                    (detection, flush) = (Some(f.detection), f.flush);
                }
            }
            // A ball at rest is looked past now and then for another one:
            // its place, and those of other balls found at rest, are
            // skipped.
            let frames = self.frames;
            let resting = match (&detection, track) {
                (Some(d), Some(t)) if t.still >= STILL_FRAMES => {
                    self.rest_spots
                        .note(name, d.u_px, d.v_px, d.radius_px, frames);
                    frames.is_multiple_of(STILL_SEARCH_EVERY)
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
                        let Some(Found { detection: d, .. }) = self.detect_in(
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
                    flush = false;
                }
            }
            self.tracks[ti].1 = next_track(track, detection.as_ref(), flush);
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
        Ok(self
            .detect_in(
                &color,
                &depth,
                frame,
                &ball_color,
                Some(Rect::new(0, 0, w, h)),
                Room::InFront,
            )?
            .map(|f| f.detection))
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

/// A window's detection, and whether it was found flush with the room
/// (not new here: allowed only because its track may lie against it).
struct Found {
    detection: BallDetection,
    flush: bool,
}

/// What a candidate must show of the room.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Room {
    /// Stand in front of the background (a new sighting).
    InFront,
    /// Near the tracked ball's predicted place (within `reach_px` of
    /// `(u_px, v_px)`), the track goes on: the ball moved there, may be cut
    /// by the image's edge as it leaves, and if `may_lie` may now lie
    /// against the room (in a palm, on the floor). Farther off, what the
    /// window holds is a new sighting and must stand in front of the room:
    /// a track never jumps onto a thing of its colour that was there all
    /// along (a sweater on a chair that the ball flew past).
    TrackedNear {
        u_px: f64,
        v_px: f64,
        reach_px: f64,
        may_lie: bool,
    },
}

impl Room {
    /// Whether a candidate at `(u_px, v_px)` goes on with the track (is
    /// not a new sighting).
    fn continues_track(self, u_px: f64, v_px: f64) -> bool {
        match self {
            Room::InFront => false,
            Room::TrackedNear {
                u_px: pu,
                v_px: pv,
                reach_px,
                ..
            } => (u_px - pu).hypot(v_px - pv) <= reach_px,
        }
    }

    /// Whether a candidate at `(u_px, v_px)` may lie against the room.
    fn may_lie_against_it(self, u_px: f64, v_px: f64) -> bool {
        match self {
            Room::InFront => false,
            Room::TrackedNear { may_lie, .. } => may_lie && self.continues_track(u_px, v_px),
        }
    }
}

/// How far from its predicted place a tracked ball may be found against
/// the room: this many of its radii, plus half its motion since the last
/// sighting (a ball whose flight ends in a palm or on the floor slows).
const TRACK_REACH_RADII: f64 = 3.0;

/// The track after a frame: moved to the detection (with the motion since
/// the last sighting), or one more frame lost, or dropped.
/// `flush`: the detection was found flush with the room.
fn next_track(
    track: Option<Track>,
    detection: Option<&BallDetection>,
    flush: bool,
) -> Option<Track> {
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
                flush: if flush { t.flush + 1 } else { 0 },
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
            flush: u32::from(flush),
        }),
        (None, Some(t)) if t.lost < TRACK_PATIENCE => Some(Track {
            lost: t.lost + 1,
            ..t
        }),
        (None, _) => None,
    }
}

/// Whether a disc of `radius_px` at (u, v) lies wholly inside a `w` x `h`
/// image.
fn inside(u: f64, v: f64, radius_px: f64, w: u32, h: u32) -> bool {
    u >= radius_px
        && v >= radius_px
        && u + radius_px <= f64::from(w) - 1.0
        && v + radius_px <= f64::from(h) - 1.0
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
