//! The search for a lost colour: a half-resolution HSV and depth mask of
//! the whole frame shared by every lost colour, its candidates (people's
//! patches skipped), the full-resolution masks of a window and the cut
//! along depth edges. Called by [`super::BallDetector::detect`].

use opencv::core::{self, Mat, Point, Scalar, Size, ToInputArray};
use opencv::imgproc;
use opencv::prelude::*;

use super::{BallDetector, DEPTH_EDGE_M, hsv_of};
use crate::perception::{BallColor, PerceptionError};

impl BallDetector {
    /// Half-resolution HSV and depth mask of the whole frame, shared by the
    /// searches of every lost colour.
    pub(super) fn prepare_search(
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
    pub(super) fn search(
        &mut self,
        ball_color: &BallColor,
    ) -> Result<Vec<(f64, f64, f64)>, PerceptionError> {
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
    pub(super) fn keep_only_new(&mut self, ball_color: &BallColor) -> Result<(), PerceptionError> {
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
    pub(super) fn masks(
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
    pub(super) fn select(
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
    pub(super) fn cut_depth_edges(
        &mut self,
        depth: &impl ToInputArray,
    ) -> Result<(), PerceptionError> {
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
}
