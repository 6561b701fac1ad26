//! People in depth, and their heads: what OpenNI's user tracker gave the
//! paper, from the background model (`super::background`).
//!
//! The foreground (what stands in front of the room) is sampled on a grid
//! of one pixel in [`CELL_PX`] each way (160x120 at 640x480). Neighbouring
//! foreground cells whose depths differ by less than [`JOIN_M`] are one
//! blob. A blob is a person when it has a person's size at its depth: at
//! least [`MIN_HEIGHT_M`] tall (a seated person's upper body), at most
//! 2.3 m, between 0.2 and 1.6 m wide, and its top [`HEAD_BAND_M`] (the
//! head) narrower than the rest of it and no wider than a head and neck.
//! The head is the top band's centroid, at its median depth plus a head's
//! radius (the camera sees the face, the centre lies behind it). A blob
//! touching the image's top edge has its head out of view and gives none.
//!
//! About 0.3 ms a frame at 640x480. Called by `BallDetector::people` with
//! the same background the ball pipeline uses.

use nalgebra::Vector3;

use super::background::DepthBackground;
use super::{CameraModel, RgbdFrame};

/// The grid's pitch, pixels.
pub const CELL_PX: usize = 4;
/// Neighbouring cells nearer in depth than this belong to one blob.
pub const JOIN_M: f64 = 0.25;
/// The least height a person shows (a seated one's upper body).
pub const MIN_HEIGHT_M: f64 = 0.6;
/// The head: the blob's top this far down.
pub const HEAD_BAND_M: f64 = 0.24;
/// How far behind the face the head's centre lies.
const HEAD_RADIUS_M: f64 = 0.09;

/// A person found in depth.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    /// The head's centre, world frame, metres.
    pub head_m: Vector3<f64>,
    /// The head in the image: its centre and an estimate of its half
    /// width, pixels (where to look for a face).
    pub head_px: (f64, f64),
    pub head_half_px: f64,
    /// The blob's median distance from the camera, metres.
    pub depth_m: f64,
    pub height_m: f64,
}

/// Finds people; buffers reused from frame to frame.
#[derive(Debug, Default)]
pub struct PeopleFinder {
    /// Per cell: its depth in metres (0: not foreground) and its blob.
    depth: Vec<f32>,
    label: Vec<u32>,
    stack: Vec<usize>,
}

impl PeopleFinder {
    pub fn new() -> Self {
        PeopleFinder::default()
    }

    /// The people in `frame` against `background`, nearest first.
    pub fn find(
        &mut self,
        frame: &RgbdFrame,
        background: &DepthBackground,
        camera: &CameraModel,
    ) -> Vec<Person> {
        let (w, h) = (frame.width as usize, frame.height as usize);
        let (gw, gh) = (w / CELL_PX, h / CELL_PX);
        if gw < 4 || gh < 4 || frame.depth_raw.len() != w * h {
            return Vec::new();
        }
        let unit = camera.depth_unit_m;
        self.depth.clear();
        self.depth.resize(gw * gh, 0.0);
        for gy in 0..gh {
            for gx in 0..gw {
                let (x, y) = (gx * CELL_PX + CELL_PX / 2, gy * CELL_PX + CELL_PX / 2);
                let raw = frame.depth_raw[y * w + x];
                if background.foreground_at(x, y, raw) {
                    self.depth[gy * gw + gx] = (f64::from(raw) * unit) as f32;
                }
            }
        }
        self.label.clear();
        self.label.resize(gw * gh, 0);
        let mut people = Vec::new();
        let mut next = 0u32;
        for start in 0..gw * gh {
            if self.depth[start] == 0.0 || self.label[start] != 0 {
                continue;
            }
            next += 1;
            let blob = self.grow(start, next, gw, gh);
            if let Some(p) = person(&blob, &self.depth, gw, camera) {
                people.push(p);
            }
        }
        people.sort_by(|a, b| a.depth_m.total_cmp(&b.depth_m));
        people
    }

    /// Labels the blob around `start` with `id`; its cells.
    fn grow(&mut self, start: usize, id: u32, gw: usize, gh: usize) -> Vec<usize> {
        let mut cells = Vec::new();
        self.stack.clear();
        self.stack.push(start);
        self.label[start] = id;
        while let Some(c) = self.stack.pop() {
            cells.push(c);
            let (cx, cy) = ((c % gw) as i64, (c / gw) as i64);
            let z = self.depth[c];
            for (dx, dy) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (1, -1),
                (-1, 1),
                (1, 1),
            ] {
                let (nx, ny) = (cx + dx, cy + dy);
                if nx < 0 || ny < 0 || nx >= gw as i64 || ny >= gh as i64 {
                    continue;
                }
                let n = ny as usize * gw + nx as usize;
                let zn = self.depth[n];
                if zn == 0.0 || self.label[n] != 0 || f64::from((zn - z).abs()) > JOIN_M {
                    continue;
                }
                self.label[n] = id;
                self.stack.push(n);
            }
        }
        cells
    }
}

/// The person a blob is, if it is one.
fn person(cells: &[usize], depth: &[f32], gw: usize, camera: &CameraModel) -> Option<Person> {
    if cells.len() < 12 {
        return None;
    }
    let mut zs: Vec<f32> = cells.iter().map(|&c| depth[c]).collect();
    let mid = zs.len() / 2;
    let z = f64::from(*zs.select_nth_unstable_by(mid, f32::total_cmp).1);
    if !(0.8..=6.5).contains(&z) {
        return None;
    }
    let rows = |c: usize| c / gw;
    let cols = |c: usize| c % gw;
    let top = cells.iter().map(|&c| rows(c)).min()?;
    let bottom = cells.iter().map(|&c| rows(c)).max()?;
    let left = cells.iter().map(|&c| cols(c)).min()?;
    let right = cells.iter().map(|&c| cols(c)).max()?;
    let px_m = |cells: usize, f: f64| (cells * CELL_PX) as f64 * z / f;
    let height_m = px_m(bottom - top + 1, camera.fy);
    let width_m = px_m(right - left + 1, camera.fx);
    if !(MIN_HEIGHT_M..=2.3).contains(&height_m) || !(0.2..=1.6).contains(&width_m) || top == 0 {
        return None;
    }
    // The head band: the top HEAD_BAND_M of the blob.
    let band_rows = ((HEAD_BAND_M * camera.fy / z) / CELL_PX as f64).ceil() as usize;
    let band: Vec<usize> = cells
        .iter()
        .copied()
        .filter(|&c| rows(c) < top + band_rows.max(2))
        .collect();
    let band_left = band.iter().map(|&c| cols(c)).min()?;
    let band_right = band.iter().map(|&c| cols(c)).max()?;
    let band_width_m = px_m(band_right - band_left + 1, camera.fx);
    if !(0.08..=0.4).contains(&band_width_m) || band_width_m > 0.85 * width_m {
        return None;
    }
    let mut bz: Vec<f32> = band.iter().map(|&c| depth[c]).collect();
    let bmid = bz.len() / 2;
    let face_z = f64::from(*bz.select_nth_unstable_by(bmid, f32::total_cmp).1);
    let n = band.len() as f64;
    let u = band.iter().map(|&c| cols(c) as f64).sum::<f64>() / n;
    let v = band.iter().map(|&c| rows(c) as f64).sum::<f64>() / n;
    let (u, v) = (
        u * CELL_PX as f64 + (CELL_PX / 2) as f64,
        v * CELL_PX as f64 + (CELL_PX / 2) as f64,
    );
    Some(Person {
        head_m: camera.back_project(u, v, face_z + HEAD_RADIUS_M),
        head_px: (u, v),
        head_half_px: 0.5 * band_width_m * camera.fx / face_z,
        depth_m: z,
        height_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::camera::test_camera;

    /// A frame of a wall 4 m away, with `draw` putting things in front.
    fn frame_with(draw: impl Fn(usize, usize) -> Option<u16>) -> RgbdFrame {
        let cam = test_camera();
        let (w, h) = (cam.width as usize, cam.height as usize);
        let mut f = RgbdFrame::blank(cam.width, cam.height);
        for y in 0..h {
            for x in 0..w {
                f.depth_raw[y * w + x] = draw(x, y).unwrap_or(4000);
            }
        }
        f
    }

    #[test]
    fn a_standing_person_has_a_head_and_a_box_has_none() {
        let cam = test_camera();
        let mut bg = DepthBackground::new(cam.width, cam.height, cam.depth_unit_m);
        let room = frame_with(|_, _| None);
        bg.update(&room.depth_raw, &room.color_bgr);
        // A person 2.5 m away: 0.2 m head on 0.5 m shoulders, 1.1 m shown.
        let px = |m: f64| (m * cam.fx / 2.5) as usize;
        let (cx, top) = (320usize, 120usize);
        let person = frame_with(|x, y| {
            let dy = y.checked_sub(top)?;
            let half = if dy < px(0.25) { px(0.1) } else { px(0.25) };
            (x.abs_diff(cx) <= half && dy < px(1.1)).then_some(2500)
        });
        let mut finder = PeopleFinder::new();
        let found = finder.find(&person, &bg, &cam);
        assert_eq!(found.len(), 1, "{found:?}");
        let p = &found[0];
        assert!((p.depth_m - 2.5).abs() < 0.01);
        assert!((p.head_px.0 - cx as f64).abs() < 6.0, "{p:?}");
        let head_v = top as f64 + px(0.12) as f64;
        assert!((p.head_px.1 - head_v).abs() < 12.0, "{p:?}");
        // A box of the same size has no narrower top: no head.
        let crate_ = frame_with(|x, y| {
            (x.abs_diff(cx) <= px(0.25) && y >= top && y < top + px(1.1)).then_some(2500)
        });
        assert!(finder.find(&crate_, &bg, &cam).is_empty());
        // Nothing in front of the room: nobody.
        assert!(finder.find(&frame_with(|_, _| None), &bg, &cam).is_empty());
    }
}
