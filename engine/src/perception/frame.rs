//! One registered RGB-D frame: the camera boundary's unit of data.
//!
//! Colour is 8-bit BGR (OpenCV's order), row-major, `width * height * 3`
//! bytes; depth is 16-bit z in the camera's `depth_unit_m` steps, 0 meaning
//! no reading. The simulated camera, recorded sequences and (one day) a live
//! camera all produce this; the ball pipeline reads it without copying.

/// A registered colour and depth image pair.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdFrame {
    pub width: u32,
    pub height: u32,
    pub color_bgr: Vec<u8>,
    pub depth_raw: Vec<u16>,
}

impl RgbdFrame {
    /// A black frame with no depth readings.
    pub fn blank(width: u32, height: u32) -> RgbdFrame {
        let n = (width * height) as usize;
        RgbdFrame {
            width,
            height,
            color_bgr: vec![0; n * 3],
            depth_raw: vec![0; n],
        }
    }

    /// True if the buffers have the sizes the dimensions promise.
    pub fn is_consistent(&self) -> bool {
        let n = (self.width as usize) * (self.height as usize);
        self.color_bgr.len() == n * 3 && self.depth_raw.len() == n
    }
}
