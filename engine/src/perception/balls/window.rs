//! Steps 1-6 of the pipeline in one window of the image: masks, opening,
//! Hough circles, the blob's depth and size, the room and people checks,
//! the ring check; a detection in the world frame or none. Called by
//! [`super::BallDetector::detect`] for each colour's window.

use opencv::core::{self, Mat, Rect, Size};
use opencv::imgproc;
use opencv::prelude::*;

use super::ring::Ring;
use super::{
    BallDetection, BallDetector, DEPTH_EDGE_M, Found, MAX_IN_FRONT_RING, MAX_LEVEL_RING,
    MAX_SAME_SURFACE_RING, MIN_DEPTH_PIXELS, MIN_SAME_SURFACE_RING, Room, hsv_of,
};
use crate::perception::{BallColor, PerceptionError, RgbdFrame};

impl BallDetector {
    /// Steps 1-6 in the window `win`.
    pub(super) fn detect_in(
        &mut self,
        color: &impl MatTraitConst,
        depth: &impl MatTraitConst,
        frame: &RgbdFrame,
        ball_color: &BallColor,
        win: Option<Rect>,
        room: Room,
    ) -> Result<Option<Found>, PerceptionError> {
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
            let z_surface = sz / f64::from(n) * self.camera.depth_unit_m;
            let u = f64::from(win.x) + su / f64::from(n) - 0.5;
            let v = f64::from(win.y) + sv / f64::from(n) - 0.5;
            // Found in a tracked ball's window far from its prediction, it
            // must be new here as a sighting is (a stripe of a sweater that
            // lay on a chair all along is not); flush with a surface it may
            // be (a ball in the closing fingers of a moving hand).
            let flush = in_front * 2 < n;
            if flush && !room.may_lie_against_it(u, v) {
                continue;
            }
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
            // A new sighting is a whole disc: one cut by the image's edge
            // cannot show it is round and of a ball's size (a stripe of a
            // sleeve coming into view at the side). A ball flying in is
            // found a frame later; a tracked one is followed out of view.
            let whole = super::inside(u, v, expected_px, self.camera.width, self.camera.height);
            if !room.continues_track(u, v) && !whole {
                continue;
            }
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
            let detection = BallDetection {
                color: ball_color.name.clone(),
                pos_m,
                u_px: u,
                v_px: v,
                radius_px: expected_px,
                depth_pixels: n,
            };
            return Ok(Some(Found { detection, flush }));
        }
        Ok(None)
    }
}
