//! Where a colour's ball was seen lying still ([`RestSpots`], pixels and
//! frame numbers): a spot not seen again for [`REST_SPOT_FRAMES`] frames is
//! forgotten (the ball was picked up). Kept by the detector per colour.

/// Where balls were last seen lying still, per colour, in pixels: the
/// searches past a ball at rest skip them. A place not seen again for
/// [`REST_SPOT_FRAMES`] is forgotten (the ball was picked up).
#[derive(Debug, Default)]
pub(super) struct RestSpots {
    spots: Vec<RestSpot>,
}

#[derive(Debug)]
pub(super) struct RestSpot {
    color: String,
    u: f64,
    v: f64,
    near_px: f64,
    seen_frame: u32,
}

/// Frames (2 s) a resting ball's place is remembered without a sighting.
pub(super) const REST_SPOT_FRAMES: u32 = 60;

impl RestSpots {
    /// A ball of `color` lies still at (u, v).
    pub(super) fn note(&mut self, color: &str, u: f64, v: f64, radius_px: f64, frame: u32) {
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
    pub(super) fn refresh(&mut self, color: &str, u: f64, v: f64, frame: u32) -> bool {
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
