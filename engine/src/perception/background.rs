//! The room without its people: a model of the background's depth and
//! colour, learnt with people in view and kept up to date.
//!
//! Real footage never shows an empty room, so the model is learnt from the
//! first frames of a take or of a camera's start, whatever is in them, and
//! corrected as things move. Per pixel it keeps the background's depth
//! (0: not yet known), taking a reading:
//!
//! - as the background at once when it has none;
//! - as the background again, smoothed, when it agrees with it (within
//!   [`DepthBackground::tolerance_raw`], the sensor's noise at that depth);
//! - as the background when it is **farther** and stays so for
//!   [`REVEAL_FRAMES`]: whatever stood there has moved away (a person who
//!   was in view at the start, a ball that lay on a shelf);
//! - as the background when it is **nearer** and stays so for
//!   [`ABSORB_FRAMES`] (ten minutes at 30 Hz): something was put down and
//!   stays (a bin moved into view). Until then it is foreground, so a guest
//!   who sits down in front of the figure stays a person for a rehearsal's
//!   stretch.
//!
//! A reading nearer than the background by more than the tolerance is
//! **foreground**: a thrown ball, a person walking. Things that stood there
//! from the start (furniture, a red lamp, candles on a sill) are background
//! from the first frame, so they never become balls; a ball is something
//! in front of the room.
//!
//! The background's colour is kept beside its depth (taken with the depth,
//! then followed slowly while the depth agrees): a ball that has just left
//! the thrower's hand may stand only a few centimetres in front of the
//! thrower, too little to tell in depth, but where it stands the room was
//! not of its colour. Colour alone never makes a thing new: a red lamp's
//! pixels were red all along.
//!
//! One pass over the frame (`update`, about 1.5 ms at 640x480); the ball
//! pipeline reads single pixels ([`DepthBackground::foreground_at`],
//! [`DepthBackground::color_at`]).

/// Frames a farther reading must hold to become the background.
pub const REVEAL_FRAMES: u8 = 3;
/// Frames a nearer reading must hold to become the background.
pub const ABSORB_FRAMES: u16 = 18_000;

/// The background's depth, per pixel.
#[derive(Debug, Clone)]
pub struct DepthBackground {
    width: usize,
    height: usize,
    unit_m: f64,
    bg: Vec<u16>,
    /// A farther reading waiting to be taken, and for how many frames.
    farther: Vec<u16>,
    farther_n: Vec<u8>,
    /// Frames in a row a pixel read nearer than the background.
    nearer_n: Vec<u16>,
    /// The tolerance for each raw depth value, by 64-step bins.
    tolerance: Vec<u16>,
    /// The background's colour, BGR, 3 bytes a pixel (meaningful where
    /// `bg` is not 0).
    color: Vec<u8>,
    frames: u64,
}

impl DepthBackground {
    /// An empty model for `width`x`height` depth images in `unit_m` steps.
    pub fn new(width: u32, height: u32, unit_m: f64) -> Self {
        let n = width as usize * height as usize;
        let unit_m = if unit_m.is_finite() && unit_m > 0.0 {
            unit_m
        } else {
            0.001
        };
        let tolerance = (0..1024)
            .map(|bin| {
                let z = f64::from(bin * 64) * unit_m;
                (tolerance_m(z) / unit_m).round().clamp(1.0, 65_535.0) as u16
            })
            .collect();
        DepthBackground {
            width: width as usize,
            height: height as usize,
            unit_m,
            bg: vec![0; n],
            farther: vec![0; n],
            farther_n: vec![0; n],
            nearer_n: vec![0; n],
            tolerance,
            color: vec![0; 3 * n],
            frames: 0,
        }
    }

    /// Forgets everything (a camera that moved).
    pub fn reset(&mut self) {
        self.bg.fill(0);
        self.farther_n.fill(0);
        self.nearer_n.fill(0);
        self.frames = 0;
    }

    /// Frames the model has seen.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// How far nearer than the background a reading of raw depth `raw`
    /// must be to be foreground, in raw steps.
    pub fn tolerance_raw(&self, raw: u16) -> u16 {
        self.tolerance[usize::from(raw >> 6)]
    }

    /// Takes one frame's depth (0: no reading) and colour (BGR). A frame of
    /// another size is ignored.
    pub fn update(&mut self, depth: &[u16], color_bgr: &[u8]) {
        let n = self.width * self.height;
        if depth.len() != n || color_bgr.len() != 3 * n {
            return;
        }
        self.frames += 1;
        for (i, &d) in depth.iter().enumerate() {
            if d == 0 {
                continue;
            }
            let px = &color_bgr[3 * i..3 * i + 3];
            let b = self.bg[i];
            if b == 0 {
                self.take(i, d, px);
                continue;
            }
            let tol = self.tolerance[usize::from(b >> 6)];
            if d > b.saturating_add(tol) {
                // Farther: something moved away, if it holds.
                let f = self.farther[i];
                if self.farther_n[i] > 0 && d.abs_diff(f) <= tol {
                    self.farther_n[i] += 1;
                } else {
                    self.farther[i] = d;
                    self.farther_n[i] = 1;
                }
                if self.farther_n[i] >= REVEAL_FRAMES {
                    self.take(i, d, px);
                }
            } else if d.saturating_add(tol) < b {
                // Nearer: foreground, until it has stayed a long while.
                self.farther_n[i] = 0;
                self.nearer_n[i] += 1;
                if self.nearer_n[i] >= ABSORB_FRAMES {
                    self.take(i, d, px);
                }
            } else {
                // The background again: follow it slowly.
                self.bg[i] = ((u32::from(b) * 7 + u32::from(d) + 4) / 8) as u16;
                for (c, &p) in self.color[3 * i..3 * i + 3].iter_mut().zip(px) {
                    *c = ((u16::from(*c) * 7 + u16::from(p) + 4) / 8) as u8;
                }
                self.farther_n[i] = 0;
                self.nearer_n[i] = 0;
            }
        }
    }

    /// Takes a reading as pixel `i`'s background.
    fn take(&mut self, i: usize, d: u16, px: &[u8]) {
        self.bg[i] = d;
        self.color[3 * i..3 * i + 3].copy_from_slice(px);
        self.farther_n[i] = 0;
        self.nearer_n[i] = 0;
    }

    /// The background's colour at (x, y), BGR (None: not known).
    pub fn color_at(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        let i = y * self.width + x;
        (x < self.width && *self.bg.get(i)? != 0).then(|| {
            [
                self.color[3 * i],
                self.color[3 * i + 1],
                self.color[3 * i + 2],
            ]
        })
    }

    /// True if raw depth `raw` at pixel (x, y) stands in front of the
    /// background (a reading of 0, or a pixel with no background yet, is
    /// not).
    pub fn foreground_at(&self, x: usize, y: usize, raw: u16) -> bool {
        if raw == 0 || x >= self.width || y >= self.height {
            return false;
        }
        let b = self.bg[y * self.width + x];
        b != 0 && raw.saturating_add(self.tolerance[usize::from(b >> 6)]) < b
    }

    /// The background's depth at (x, y), metres (None: not known).
    pub fn depth_m(&self, x: usize, y: usize) -> Option<f64> {
        let b = *self.bg.get(y * self.width + x)?;
        (b != 0).then(|| f64::from(b) * self.unit_m)
    }

    /// Marks the foreground of `depth` in `mask` (255 foreground, 0 not),
    /// one byte per pixel.
    pub fn foreground_mask(&self, depth: &[u16], mask: &mut Vec<u8>) {
        mask.clear();
        mask.extend(depth.iter().zip(&self.bg).map(|(&d, &b)| {
            let fg = d != 0 && b != 0 && d.saturating_add(self.tolerance[usize::from(b >> 6)]) < b;
            if fg { 255 } else { 0 }
        }));
    }
}

/// How far nearer than the background a thing must stand to be told from
/// it, metres: three times the sensor's axial noise at that depth (Nguyen,
/// Izadi and Lovell 2012: 0.0012 + 0.0019 (z - 0.4)^2 m), and at least
/// 4 cm (the depth steps, 1.8 cm at 2.5 m, and the model's smoothing).
pub fn tolerance_m(z_m: f64) -> f64 {
    let sigma = 0.0012 + 0.0019 * (z_m - 0.4).max(0.0).powi(2);
    (3.0 * sigma).max(0.04)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_room_at_the_start_is_background_and_a_thing_in_front_is_not() {
        let mut bg = DepthBackground::new(4, 1, 0.001);
        // A wall at 3 m, a lamp at 2 m in the first frame.
        bg.update(&[3000, 3000, 2000, 3000], &[9; 12]);
        assert!(
            !bg.foreground_at(2, 0, 2000),
            "the lamp stood there from the start"
        );
        // A ball at 2.5 m in front of the wall.
        assert!(bg.foreground_at(0, 0, 2500));
        assert!(!bg.foreground_at(0, 0, 2980), "noise on the wall");
        assert!(!bg.foreground_at(0, 0, 0), "no reading");
    }

    #[test]
    fn a_person_who_walks_away_reveals_the_room() {
        let mut bg = DepthBackground::new(1, 1, 0.001);
        bg.update(&[1500], &[9; 3]);
        // The person leaves: the wall at 3.5 m holds for REVEAL_FRAMES.
        for _ in 0..REVEAL_FRAMES {
            bg.update(&[3500], &[9; 3]);
        }
        assert_eq!(bg.depth_m(0, 0), Some(3.5));
        // The person comes back: foreground.
        assert!(bg.foreground_at(0, 0, 1500));
    }

    #[test]
    fn something_put_down_becomes_background_after_a_while() {
        let mut bg = DepthBackground::new(1, 1, 0.001);
        bg.update(&[3000], &[9; 3]);
        for k in 0..ABSORB_FRAMES {
            assert!(bg.foreground_at(0, 0, 2000), "frame {k}");
            bg.update(&[2000], &[9; 3]);
        }
        assert!(!bg.foreground_at(0, 0, 2000));
        // A single far reading does not undo it.
        bg.update(&[3000], &[9; 3]);
        assert!(!bg.foreground_at(0, 0, 2000));
    }

    #[test]
    fn the_tolerance_follows_the_sensor_noise() {
        assert!((tolerance_m(1.0) - 0.04).abs() < 1e-9);
        assert!(tolerance_m(4.0) > 0.07 && tolerance_m(4.0) < 0.08);
    }
}
