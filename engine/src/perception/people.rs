//! People in depth, and their heads: what OpenNI's user tracker gave the
//! paper, from the background model (`super::background`).
//!
//! The foreground (what stands in front of the room) is sampled on a grid
//! of one pixel in [`CELL_PX`] each way (160x120 at 640x480). Neighbouring
//! foreground cells whose depths differ by less than [`JOIN_M`] are one
//! blob. A blob is a person's body when it has a person's size at its
//! depth: at least [`MIN_HEIGHT_M`] tall (a seated person's upper body),
//! at most 2.3 m, between 0.2 and 1.6 m wide; at the image's left or right
//! side any sliver at least [`SLIVER_HEIGHT_M`] tall that reaches the floor
//! or the image's bottom, or stands apart from the room (a person entering
//! or leaving; a moved part of the room, the figure's own arm reaching out
//! of the image, is held to it at its depth). It has a
//! head when its top [`HEAD_BAND_M`] is narrower than the rest of it and no
//! wider than a head and neck, its widest row near the top is a head's and
//! the shoulders below are wider, and the head's centre is at a head's
//! height above the floor ([`HEAD_HEIGHT_M`]). The head is the top band's centroid, at its median depth
//! plus a head's radius (the camera sees the face, the centre lies behind
//! it). A body gives no head when the head may be out of view or hidden:
//! its top at the image's top edge, its top band at a side edge (a
//! shoulder), or its top row under something nearer (legs below a panel).
//!
//! Every body, head or not, is what the ball pipeline asks
//! [`PeopleFinder::worn`] about: a ball-sized patch of a person's colour is
//! their clothing.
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
/// The least height of a body at the image's left or right side (a
/// sliver of someone entering or leaving): four balls' worth.
pub const SLIVER_HEIGHT_M: f64 = 0.3;
/// A blob whose lowest cell is this near the floor stands on it, metres.
const GROUNDED_M: f64 = 0.3;
/// A blob's cell beside the room at its depth within this is held to it,
/// metres (a contact, not a person a step in front of a wall).
const ATTACHED_M: f32 = 0.08;
/// Cells held to the room above the floor that make a blob a moved part of
/// the room.
const ATTACHED_CELLS: usize = 2;
/// The head: the blob's top this far down.
pub const HEAD_BAND_M: f64 = 0.24;
/// How far behind the face the head's centre lies.
const HEAD_RADIUS_M: f64 = 0.09;
/// A head's widest row lies in the blob's top this far down...
const HEAD_TOP_M: f64 = 0.2;
/// ...and is at most this wide (a head seen from the side, hair and all).
const MAX_HEAD_WIDTH_M: f64 = 0.3;
/// The shoulders: the rows this far below the blob's top...
const SHOULDERS_M: (f64, f64) = (0.25, 0.55);
/// ...are at least this much wider than the head.
const SHOULDER_MARGIN_M: f64 = 0.04;
/// The heights a head's centre may have above the floor: a seated child's
/// to a tall person's standing, metres (the camera's pose puts the head in
/// the world).
pub const HEAD_HEIGHT_M: (f64, f64) = (0.85, 2.3);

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
    /// Per cell: its depth in metres whatever it is (0: no reading).
    seen: Vec<f32>,
    label: Vec<u32>,
    stack: Vec<usize>,
    /// Per blob (by label, from 1; 0 unused): whether it is a person's
    /// body (its head found or not).
    is_person: Vec<bool>,
    /// The grid's width of the last frame.
    grid_w: usize,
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
        self.is_person.clear();
        self.is_person.push(false);
        self.grid_w = gw;
        if gw < 4 || gh < 4 || frame.depth_raw.len() != w * h {
            self.label.clear();
            return Vec::new();
        }
        let unit = camera.depth_unit_m;
        self.depth.clear();
        self.depth.resize(gw * gh, 0.0);
        self.seen.clear();
        self.seen.resize(gw * gh, 0.0);
        for gy in 0..gh {
            for gx in 0..gw {
                let (x, y) = (gx * CELL_PX + CELL_PX / 2, gy * CELL_PX + CELL_PX / 2);
                let raw = frame.depth_raw[y * w + x];
                self.seen[gy * gw + gx] = (f64::from(raw) * unit) as f32;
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
            match blob_kind(&blob, &self.depth, &self.seen, &self.label, gw, camera) {
                Blob::Other => self.is_person.push(false),
                Blob::Body => self.is_person.push(true),
                Blob::Person(p) => {
                    self.is_person.push(true);
                    people.push(p);
                }
            }
        }
        people.sort_by(|a, b| a.depth_m.total_cmp(&b.depth_m));
        people
    }

    /// Whether the pixel `(u_px, v_px)` at `z_m` is part of a person
    /// found in the last frame [`Self::find`] took: a cell of a person's
    /// blob there or next to it, at that depth (within [`JOIN_M`]). A ball
    /// in flight stands apart from the people behind it; a ball-sized patch
    /// of a walker's clothing, or a thing a walker carries, is part of
    /// them.
    pub fn worn(&self, u_px: f64, v_px: f64, z_m: f64) -> bool {
        let gw = self.grid_w;
        if gw == 0 || self.label.is_empty() || !(u_px >= 0.0 && v_px >= 0.0) {
            return false;
        }
        let gh = self.label.len() / gw;
        let (gx, gy) = ((u_px as usize) / CELL_PX, (v_px as usize) / CELL_PX);
        (gy.saturating_sub(1)..(gy + 2).min(gh))
            .flat_map(|y| (gx.saturating_sub(1)..(gx + 2).min(gw)).map(move |x| y * gw + x))
            .any(|c| {
                let label = self.label[c] as usize;
                label != 0
                    && self.is_person.get(label).copied().unwrap_or(false)
                    && (f64::from(self.depth[c]) - z_m).abs() <= JOIN_M
            })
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

/// What a blob is: nothing of a person's size, a body (a person's size
/// and shape, its head perhaps out of view or hidden) or a person with
/// their head.
#[derive(Debug, Clone, PartialEq)]
enum Blob {
    Other,
    Body,
    Person(Person),
}

/// A blob's cells on the grid, its bounds and median depth.
struct Extent<'a> {
    cells: &'a [usize],
    gw: usize,
    top: usize,
    z_m: f64,
    height_m: f64,
    width_m: f64,
    /// Whether it touches the image's left or right side.
    at_side: bool,
    /// Whether it reaches the image's bottom or down to the floor (within
    /// [`GROUNDED_M`]): what a person standing shows.
    grounded: bool,
}

impl Extent<'_> {
    fn row(&self, c: usize) -> usize {
        c / self.gw
    }
    fn col(&self, c: usize) -> usize {
        c % self.gw
    }
    /// `cells` grid cells' size at the blob's depth, metres.
    fn size_m(&self, cells: usize, focal_px: f64) -> f64 {
        (cells * CELL_PX) as f64 * self.z_m / focal_px
    }
}

/// What the blob of `cells` is.
fn blob_kind(
    cells: &[usize],
    depth: &[f32],
    seen: &[f32],
    label: &[u32],
    gw: usize,
    camera: &CameraModel,
) -> Blob {
    let Some(blob) = extent(cells, depth, gw, camera) else {
        return Blob::Other;
    };
    // A person entering or leaving at the image's side shows a sliver of
    // themselves: a sliver taller than a few balls is enough there, unless
    // it is a moved part of the room, held to it where it is fixed (the
    // figure's own arm reaching out of the image, at its shoulder). A
    // person standing on the floor touches the room only there.
    let sliver = blob.at_side
        && (SLIVER_HEIGHT_M..=2.3).contains(&blob.height_m)
        && blob.width_m <= 1.6
        && (blob.grounded || !attached_to_room(cells, depth, seen, gw, camera));
    let body = sliver
        || (MIN_HEIGHT_M..=2.3).contains(&blob.height_m) && (0.2..=1.6).contains(&blob.width_m);
    if !body {
        return Blob::Other;
    }
    match head(&blob, depth, seen, label, camera) {
        Some(p) => Blob::Person(p),
        None => Blob::Body,
    }
}

/// Whether the blob is held to the room above the floor: at least
/// [`ATTACHED_CELLS`] of its cells higher than [`GROUNDED_M`] have a
/// neighbour that is the room (not foreground) at their depth, within
/// [`ATTACHED_M`]. A moved part of the room (the figure's arm, a door) is
/// joined to what it is fixed to; a person in front of a wall stands apart
/// from it, a sensor's depth step or more.
fn attached_to_room(
    cells: &[usize],
    depth: &[f32],
    seen: &[f32],
    gw: usize,
    camera: &CameraModel,
) -> bool {
    let gh = depth.len() / gw;
    let mut held = 0;
    for &c in cells {
        let (x, y, z) = (c % gw, c / gw, depth[c]);
        let touches = (y.saturating_sub(1)..(y + 2).min(gh))
            .flat_map(|ny| (x.saturating_sub(1)..(x + 2).min(gw)).map(move |nx| ny * gw + nx))
            .any(|n| depth[n] == 0.0 && seen[n] > 0.0 && (seen[n] - z).abs() <= ATTACHED_M);
        if !touches {
            continue;
        }
        let (u, v) = (
            (x * CELL_PX + CELL_PX / 2) as f64,
            (y * CELL_PX + CELL_PX / 2) as f64,
        );
        if camera.back_project(u, v, f64::from(z)).z > GROUNDED_M {
            held += 1;
            if held >= ATTACHED_CELLS {
                return true;
            }
        }
    }
    false
}

/// The blob's bounds and median depth (None for a speck, or a depth no
/// person is seen at).
fn extent<'a>(
    cells: &'a [usize],
    depth: &[f32],
    gw: usize,
    camera: &CameraModel,
) -> Option<Extent<'a>> {
    if cells.len() < 12 {
        return None;
    }
    let mut zs: Vec<f32> = cells.iter().map(|&c| depth[c]).collect();
    let mid = zs.len() / 2;
    let z_m = f64::from(*zs.select_nth_unstable_by(mid, f32::total_cmp).1);
    if !(0.8..=6.5).contains(&z_m) {
        return None;
    }
    let top = cells.iter().map(|&c| c / gw).min()?;
    let bottom = cells.iter().map(|&c| c / gw).max()?;
    let left = cells.iter().map(|&c| c % gw).min()?;
    let right = cells.iter().map(|&c| c % gw).max()?;
    let mut e = Extent {
        cells,
        gw,
        top,
        z_m,
        height_m: 0.0,
        width_m: 0.0,
        at_side: left == 0 || right + 1 >= gw,
        grounded: false,
    };
    let gh = depth.len() / gw;
    let lowest = cells
        .iter()
        .copied()
        .filter(|&c| c / gw == bottom)
        .min_by(|&a, &b| depth[a].total_cmp(&depth[b]))?;
    let (u, v) = (
        (lowest % gw * CELL_PX + CELL_PX / 2) as f64,
        (bottom * CELL_PX + CELL_PX / 2) as f64,
    );
    e.grounded =
        bottom + 2 >= gh || camera.back_project(u, v, f64::from(depth[lowest])).z <= GROUNDED_M;
    e.height_m = e.size_m(bottom - top + 1, camera.fy);
    e.width_m = e.size_m(right - left + 1, camera.fx);
    Some(e)
}

/// The head of a body: the top band's centroid, if the band is a head's
/// and in view.
fn head(
    blob: &Extent,
    depth: &[f32],
    seen: &[f32],
    label: &[u32],
    camera: &CameraModel,
) -> Option<Person> {
    let (top, gw, z) = (blob.top, blob.gw, blob.z_m);
    // A blob touching the image's top has its head out of view.
    if top == 0 {
        return None;
    }
    // The head band: the top HEAD_BAND_M of the blob.
    let band_rows = ((HEAD_BAND_M * camera.fy / z) / CELL_PX as f64).ceil() as usize;
    let band: Vec<usize> = blob
        .cells
        .iter()
        .copied()
        .filter(|&c| blob.row(c) < top + band_rows.max(2))
        .collect();
    let band_left = band.iter().map(|&c| blob.col(c)).min()?;
    let band_right = band.iter().map(|&c| blob.col(c)).max()?;
    let band_width_m = blob.size_m(band_right - band_left + 1, camera.fx);
    if !(0.08..=0.4).contains(&band_width_m) || band_width_m > 0.85 * blob.width_m {
        return None;
    }
    // The blob's rows from its top to its shoulders: each row's leftmost
    // and rightmost cell (None where the row has none).
    let rows = rows_of(SHOULDERS_M.1, z, camera).max(band_rows) + 1;
    let mut spans: Vec<Option<(usize, usize)>> = vec![None; rows];
    for &c in blob.cells {
        if let Some(span) = spans.get_mut(blob.row(c) - top) {
            let x = blob.col(c);
            *span = Some(span.map_or((x, x), |(lo, hi)| (lo.min(x), hi.max(x))));
        }
    }
    let widest_m = |from_m: f64, to_m: f64| {
        let (r0, r1) = (rows_of(from_m, z, camera), rows_of(to_m, z, camera).max(1));
        let cells = spans[r0.min(rows)..r1.min(rows)]
            .iter()
            .flatten()
            .map(|(lo, hi)| hi - lo + 1)
            .max()
            .unwrap_or(0);
        blob.size_m(cells, camera.fx)
    };
    // A head sits on shoulders: the blob's widest row in its top
    // HEAD_TOP_M is a head's, and the rows below it (the shoulders) are
    // wider. The rounded top of a body whose head is lost to the sensor
    // (out of range, hidden) is as wide as what lies under it.
    let head_width_m = widest_m(0.0, HEAD_TOP_M);
    let shoulder_width_m = widest_m(SHOULDERS_M.0, SHOULDERS_M.1);
    if head_width_m > MAX_HEAD_WIDTH_M || shoulder_width_m < head_width_m + SHOULDER_MARGIN_M {
        return None;
    }
    // A band cut at its side by something nearer (a leg seen beside its
    // own torso, a head half behind a pillar) is narrow because it is
    // hidden, not because it is a head.
    let nearer = |c: usize| {
        let d = seen[c];
        d > 0.0 && f64::from(d) < z - JOIN_M
    };
    let (mut cut_left, mut cut_right, mut band_rows_seen) = (0, 0, 0);
    for (i, span) in spans[..band_rows.max(2).min(rows)].iter().enumerate() {
        let (Some((lo, hi)), r) = (*span, top + i) else {
            continue;
        };
        band_rows_seen += 1;
        cut_left += usize::from(lo > 0 && nearer(r * gw + lo - 1));
        cut_right += usize::from(hi + 1 < gw && nearer(r * gw + hi + 1));
    }
    if cut_left * 2 > band_rows_seen || cut_right * 2 > band_rows_seen {
        return None;
    }
    // A band at the image's side may be a shoulder whose head is out of
    // view.
    if band_left == 0 || band_right + 1 >= gw {
        return None;
    }
    // The top hidden behind something nearer (legs under a panel, a body
    // behind a bench, the legs under a walker's own torso when a stride
    // puts them farther than JOIN_M from it): its head is not the top of
    // what shows. The band's upper outline (its cells whose cell above is
    // not the blob's) is looked at: a head's has the room above it.
    let outline: Vec<usize> = band
        .iter()
        .copied()
        .filter(|&c| c >= gw && label[c - gw] != label[c])
        .collect();
    let hidden = outline
        .iter()
        .filter(|&&c| {
            let above = seen[c - gw];
            above > 0.0 && f64::from(above) < z - JOIN_M
        })
        .count();
    if hidden * 2 > outline.len() {
        return None;
    }
    let mut bz: Vec<f32> = band.iter().map(|&c| depth[c]).collect();
    let bmid = bz.len() / 2;
    let face_z = f64::from(*bz.select_nth_unstable_by(bmid, f32::total_cmp).1);
    let n = band.len() as f64;
    let u = band.iter().map(|&c| blob.col(c) as f64).sum::<f64>() / n;
    let v = band.iter().map(|&c| blob.row(c) as f64).sum::<f64>() / n;
    let (u, v) = (
        u * CELL_PX as f64 + (CELL_PX / 2) as f64,
        v * CELL_PX as f64 + (CELL_PX / 2) as f64,
    );
    let head_m = camera.back_project(u, v, face_z + HEAD_RADIUS_M);
    // Where a head can be: over a seated child's, under a tall person's.
    if !(HEAD_HEIGHT_M.0..=HEAD_HEIGHT_M.1).contains(&head_m.z) {
        return None;
    }
    Some(Person {
        head_m,
        head_px: (u, v),
        head_half_px: 0.5 * band_width_m * camera.fx / face_z,
        depth_m: z,
        height_m: blob.height_m,
    })
}

/// Grid rows covering `m` metres at depth `z_m`.
fn rows_of(m: f64, z_m: f64, camera: &CameraModel) -> usize {
    ((m * camera.fy / z_m) / CELL_PX as f64).round() as usize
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

    #[test]
    fn what_a_person_wears_is_theirs_and_a_ball_before_them_is_not() {
        let cam = test_camera();
        let mut bg = DepthBackground::new(cam.width, cam.height, cam.depth_unit_m);
        let room = frame_with(|_, _| None);
        bg.update(&room.depth_raw, &room.color_bgr);
        let px = |m: f64| (m * cam.fx / 2.5) as usize;
        let (cx, top) = (320usize, 120usize);
        // A person 2.5 m away, and a ball 1.8 m away before their chest.
        let (bu, bv) = (cx + px(0.15), top + px(0.6));
        let scene = frame_with(|x, y| {
            if x.abs_diff(bu) <= 6 && y.abs_diff(bv) <= 6 {
                return Some(1800);
            }
            let dy = y.checked_sub(top)?;
            let half = if dy < px(0.25) { px(0.1) } else { px(0.25) };
            (x.abs_diff(cx) <= half && dy < px(1.1)).then_some(2500)
        });
        let mut finder = PeopleFinder::new();
        assert_eq!(finder.find(&scene, &bg, &cam).len(), 1);
        // A patch of their sweater, at their depth.
        assert!(finder.worn((cx - px(0.1)) as f64, (top + px(0.5)) as f64, 2.5));
        // The ball in front of them, and the empty room beside them.
        assert!(!finder.worn(bu as f64, bv as f64, 1.8));
        assert!(!finder.worn(40.0, 400.0, 4.0));
    }

    #[test]
    fn a_body_whose_head_may_be_out_of_view_or_hidden_has_none() {
        let cam = test_camera();
        let mut bg = DepthBackground::new(cam.width, cam.height, cam.depth_unit_m);
        let room = frame_with(|_, _| None);
        bg.update(&room.depth_raw, &room.color_bgr);
        let px = |m: f64| (m * cam.fx / 2.5) as usize;
        let top = 120usize;
        let shape = |cx: usize, x: usize, y: usize| {
            let dy = y.checked_sub(top)?;
            let half = if dy < px(0.25) { px(0.1) } else { px(0.25) };
            (x.abs_diff(cx) <= half && dy < px(1.1)).then_some(2500)
        };
        let mut finder = PeopleFinder::new();
        // At the image's left edge: the narrow top may be a shoulder.
        let at_edge = frame_with(|x, y| shape(px(0.05), x, y));
        assert!(finder.find(&at_edge, &bg, &cam).is_empty());
        // Its body is still theirs.
        assert!(finder.worn(4.0, (top + px(0.5)) as f64, 2.5));
        // Under a panel 1.5 m away that hides the top of them, what shows
        // has a person's shape: its narrow top is not their head.
        let below = top + px(0.3);
        let under = |panel: bool| {
            frame_with(move |x, y| {
                if panel && y < below && y + px(0.3) > below && x.abs_diff(320) <= px(0.5) {
                    return Some(1500);
                }
                let dy = y.checked_sub(below)?;
                let half = if dy < px(0.25) { px(0.1) } else { px(0.25) };
                (x.abs_diff(320) <= half && dy < px(1.1)).then_some(2500)
            })
        };
        assert_eq!(finder.find(&under(false), &bg, &cam).len(), 1);
        assert!(finder.find(&under(true), &bg, &cam).is_empty());
    }

    #[test]
    fn a_top_as_wide_as_its_shoulders_or_too_low_is_no_head() {
        let cam = test_camera();
        let mut bg = DepthBackground::new(cam.width, cam.height, cam.depth_unit_m);
        let room = frame_with(|_, _| None);
        bg.update(&room.depth_raw, &room.color_bgr);
        let px = |m: f64| (m * cam.fx / 2.5) as usize;
        let mut finder = PeopleFinder::new();
        // A body whose head the sensor lost (out of range, hidden): its
        // rounded top, 0.17 m in radius, is as wide as what lies under it
        // (and narrower than its legs, spread in a stride).
        let top = 120usize;
        let r = px(0.17) as f64;
        let rounded = frame_with(|x, y| {
            let dy = y.checked_sub(top)? as f64;
            let half = if dy < r {
                (r * r - (r - dy).powi(2)).sqrt()
            } else if dy < px(0.6) as f64 {
                r
            } else {
                px(0.25) as f64
            };
            (x.abs_diff(320) as f64 <= half && dy < px(1.1) as f64).then_some(2500)
        });
        assert!(finder.find(&rounded, &bg, &cam).is_empty());
        assert!(
            finder.worn(320.0, (top + px(0.5)) as f64, 2.5),
            "it is still a body"
        );
        // A person's shape whose head would be 0.6 m above the floor (legs
        // whose upper body is lost): no head is that low.
        let low_v = (0..cam.height as usize)
            .find(|&v| cam.back_project(320.0, v as f64, 2.6).z < 0.6)
            .expect("the floor is in view");
        let person_at = |top: usize| {
            frame_with(move |x, y| {
                let dy = y.checked_sub(top)?;
                let half = if dy < px(0.25) { px(0.1) } else { px(0.25) };
                (x.abs_diff(320) <= half && dy < px(1.1)).then_some(2500)
            })
        };
        assert!(finder.find(&person_at(low_v), &bg, &cam).is_empty());
        assert_eq!(
            finder.find(&person_at(top), &bg, &cam).len(),
            1,
            "the same shape higher up has its head"
        );
    }

    #[test]
    fn a_sliver_at_the_images_side_is_someone_entering_unless_held_to_the_room() {
        let cam = test_camera();
        let mut bg = DepthBackground::new(cam.width, cam.height, cam.depth_unit_m);
        let room = frame_with(|_, _| None);
        bg.update(&room.depth_raw, &room.color_bgr);
        let px = |m: f64| (m * cam.fx / 2.5) as usize;
        let (w, top) = (cam.width as usize, 300usize);
        // 12 px of someone, from 300 px down to the image's bottom: at the
        // side, their clothing is theirs.
        let sliver = |x0: usize, bottom: usize| {
            frame_with(move |x, y| {
                (x >= x0 && x < x0 + 12 && y >= top && y < bottom).then_some(2500)
            })
        };
        let h = cam.height as usize;
        let mut finder = PeopleFinder::new();
        assert!(
            finder.find(&sliver(w - 12, h), &bg, &cam).is_empty(),
            "no head on a sliver"
        );
        assert!(finder.worn((w - 6) as f64, (top + px(0.2)) as f64, 2.5));
        // The same sliver inside the image is nobody's.
        finder.find(&sliver(300, h), &bg, &cam);
        assert!(!finder.worn(306.0, (top + px(0.2)) as f64, 2.5));
        // An arm at the side, 0.4 m of it in the air, in front of the wall:
        // a walker's arm coming into view; theirs.
        finder.find(&sliver(w - 12, top + px(0.4)), &bg, &cam);
        assert!(finder.worn((w - 6) as f64, (top + px(0.2)) as f64, 2.5));
        // The same arm held at its shoulder to a body that is part of the
        // room (the figure's own, reaching out of the image with a ball in
        // its hand): a moved part of the room, nobody's.
        let torso = move |x: usize, y: usize| {
            (x + 12 < w && x + 60 >= w && y + 40 >= top && y < top + px(0.4)).then_some(2500)
        };
        let mut bg_figure = DepthBackground::new(cam.width, cam.height, cam.depth_unit_m);
        let figure_room = frame_with(torso);
        bg_figure.update(&figure_room.depth_raw, &figure_room.color_bgr);
        let reaching = frame_with(move |x, y| {
            torso(x, y).or((x + 12 >= w && y >= top && y < top + px(0.4)).then_some(2500))
        });
        finder.find(&reaching, &bg_figure, &cam);
        assert!(!finder.worn((w - 6) as f64, (top + px(0.2)) as f64, 2.5));
    }
}
