//! What lies in the ring 1.3 to 2 radii around a candidate circle
//! ([`Ring`]): the colour at the blob's depth, what is nearer, what is
//! level with it. A ball stands free; a patch of a shirt or a box does
//! not. Called by the window's step 6.

use opencv::core::Rect;

use super::{BallDetector, DEPTH_EDGE_M, hsv_of};
use crate::perception::{BallColor, RgbdFrame};

/// What lies in the ring 1.3 to 2 radii around a candidate circle, as
/// shares of the ring's pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ring {
    /// In the colour's mask at the blob's depth (within [`DEPTH_EDGE_M`]):
    /// near 0 for a ball, high for a ball-sized piece of a shirt of its
    /// colour.
    pub(super) same: f64,
    /// Nearer the camera than the blob: what hides part of it.
    pub(super) nearer: f64,
    /// At the blob's depth, of any colour: high for a patch flush with a
    /// surface, low for a ball in flight.
    pub(super) level: f64,
}

impl BallDetector {
    /// What lies in the ring around the circle `(cx, cy, r)` (window
    /// pixels) whose blob's surface is at `z_surface_m`.
    pub(super) fn continues_around(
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
