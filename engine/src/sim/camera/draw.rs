//! The renderer's inner work: drawing an object into a frame with a
//! z-buffer and Lambert shading, a ball's motion blur over the exposure,
//! an object's depth with its noise, the rectangle its projection can
//! cover, and the ray-shape intersections. Called by
//! [`super::SimCamera::render`] and the background's ray-cast.

use super::objects::{Object, Shape};
use super::{BLUR_SAMPLES, NOISE_LEN, SimCamera, dot, scale, sub};
use crate::perception::{CameraModel, RgbdFrame};

impl SimCamera {
    /// Draws a ball moving during the exposure: at [`BLUR_SAMPLES`] instants
    /// centred on the frame's time; a pixel takes the ball's colour in the
    /// share of them it covered, and the ball's depth where that is most.
    pub(super) fn draw_blurred(
        &mut self,
        ball: &crate::sim::world::BallTruth,
        albedo: [f32; 3],
        frame: &mut RgbdFrame,
        noise_offset: usize,
        shared: f32,
    ) {
        let mut hits = std::mem::take(&mut self.hits);
        hits.clear();
        for j in 0..BLUR_SAMPLES {
            let f = (j as f64 + 0.5) / BLUR_SAMPLES as f64 - 0.5;
            let at = ball.pos_m + ball.vel_mps * (f * self.exposure_s);
            let obj = self.sphere(&at, 0.035, albedo);
            raster(&self.model, &self.rays, &obj, |i, z, n, rd| {
                hits.push((i, z, n, -dot(&n, rd) < 0.3));
            });
        }
        hits.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut k = 0;
        while k < hits.len() {
            let (i, z, n, grazing) = hits[k];
            let mut count = 0;
            while k < hits.len() && hits[k].0 == i {
                count += 1;
                k += 1;
            }
            if z >= self.zbuf[i] {
                continue;
            }
            let cover = count as f32 / BLUR_SAMPLES as f32;
            let shade = 0.35 + 0.65 * dot(&self.light_cam, &n).max(0.0);
            for (c, a) in albedo.iter().enumerate() {
                let under = f32::from(frame.color_bgr[i * 3 + c]);
                let ball = a * shade;
                let v = under * (1.0 - cover)
                    + ball * cover
                    + 2.5 * self.noise[(noise_offset + i * 3 + c) % NOISE_LEN];
                frame.color_bgr[i * 3 + c] = v.clamp(0.0, 255.0) as u8;
            }
            if 2 * count > BLUR_SAMPLES {
                self.zbuf[i] = z;
                frame.depth_raw[i] = self.object_depth(i, z, grazing, noise_offset, shared);
            }
        }
        self.hits = hits;
    }

    /// Ray-casts one moving object into the frame (z-buffered).
    pub(super) fn draw(
        &mut self,
        obj: &Object,
        frame: &mut RgbdFrame,
        noise_offset: usize,
        shared: f32,
    ) {
        let mut hits = std::mem::take(&mut self.hits);
        hits.clear();
        raster(&self.model, &self.rays, obj, |i, z, n, rd| {
            hits.push((i, z, n, -dot(&n, rd) < 0.3));
        });
        for &(i, z, n, grazing) in &hits {
            if z >= self.zbuf[i] {
                continue;
            }
            self.zbuf[i] = z;
            let shade = 0.35 + 0.65 * dot(&self.light_cam, &n).max(0.0);
            let albedo = obj.albedo_at(&self.rays[i], z);
            for (c, a) in albedo.iter().enumerate() {
                let noisy = a * shade + 2.5 * self.noise[(noise_offset + i * 3 + c) % NOISE_LEN];
                frame.color_bgr[i * 3 + c] = noisy.clamp(0.0, 255.0) as u8;
            }
            frame.depth_raw[i] = self.object_depth(i, z, grazing, noise_offset, shared);
        }
        self.hits = hits;
    }

    /// The depth reading of a moving object's pixel `i` at true depth `z`:
    /// dropped now and then where its surface grazes the ray, else noisy.
    pub(super) fn object_depth(
        &self,
        i: usize,
        z: f32,
        grazing: bool,
        noise_offset: usize,
        shared: f32,
    ) -> u16 {
        let dropped = grazing
            && self.depth.edge_dropout > 0.0
            && self.noise[(noise_offset + 104_729 + i) % NOISE_LEN] < 0.0;
        if dropped {
            return 0;
        }
        self.noisy_depth(
            z as f64,
            self.noise[(noise_offset + 7919 + i) % NOISE_LEN],
            shared,
        )
    }
}

/// Calls `hit(pixel index, z, normal, ray)` for every pixel whose ray hits
/// `obj`, within the rectangle its projection can cover.
pub(super) fn raster(
    model: &CameraModel,
    rays: &[[f32; 3]],
    obj: &Object,
    mut hit: impl FnMut(usize, f32, [f32; 3], &[f32; 3]),
) {
    let (w, h) = (model.width as usize, model.height as usize);
    let Some((u0, v0, u1, v1)) = bounds(model, &obj.shape, w, h) else {
        return;
    };
    for v in v0..v1 {
        for u in u0..u1 {
            let i = v * w + u;
            let rd = &rays[i];
            if let Some((t, n)) = intersect(&obj.shape, rd) {
                hit(i, t * rd[2], n, rd);
            }
        }
    }
}

/// The pixel rectangle an object can cover, clipped to the image.
pub(super) fn bounds(
    m: &CameraModel,
    shape: &Shape,
    w: usize,
    h: usize,
) -> Option<(usize, usize, usize, usize)> {
    let project = |p: &[f32; 3], r: f32| -> Option<(f64, f64, f64, f64)> {
        if p[2] <= r + 0.05 {
            return None;
        }
        let z = (p[2] - r) as f64;
        let u = m.fx * p[0] as f64 / p[2] as f64 + m.cx;
        let v = m.fy * p[1] as f64 / p[2] as f64 + m.cy;
        let rad = m.fx * r as f64 / z * 1.15 + 2.0;
        Some((u - rad, v - rad, u + rad, v + rad))
    };
    let (a, b) = match shape {
        Shape::Sphere { c, r } => (project(c, *r)?, project(c, *r)?),
        Shape::Capsule { a, b, r } | Shape::Cylinder { a, b, r } => {
            (project(a, *r)?, project(b, *r)?)
        }
        Shape::Cuboid { c, half, .. } => {
            let r = dot(half, half).sqrt();
            (project(c, r)?, project(c, r)?)
        }
    };
    let u0 = a.0.min(b.0).floor().max(0.0) as usize;
    let v0 = a.1.min(b.1).floor().max(0.0) as usize;
    let u1 = (a.2.max(b.2).ceil().max(0.0) as usize).min(w);
    let v1 = (a.3.max(b.3).ceil().max(0.0) as usize).min(h);
    (u0 < u1 && v0 < v1).then_some((u0, v0, u1, v1))
}

/// Ray (from the camera's origin, unit direction `rd`) against a shape:
/// the distance and the unit normal there.
pub(super) fn intersect(shape: &Shape, rd: &[f32; 3]) -> Option<(f32, [f32; 3])> {
    match *shape {
        Shape::Sphere { c, r } => {
            let b = dot(rd, &c);
            let disc = b * b - (dot(&c, &c) - r * r);
            if disc < 0.0 {
                return None;
            }
            let t = b - disc.sqrt();
            if t <= 0.0 {
                return None;
            }
            let p = scale(rd, t);
            Some((t, scale(&sub(&p, &c), 1.0 / r)))
        }
        Shape::Capsule { a, b, r } => {
            let ba = sub(&b, &a);
            let oa = scale(&a, -1.0);
            let baba = dot(&ba, &ba);
            let bard = dot(&ba, rd);
            let baoa = dot(&ba, &oa);
            let rdoa = dot(rd, &oa);
            let oaoa = dot(&oa, &oa);
            let qa = baba - bard * bard;
            let qb = baba * rdoa - baoa * bard;
            let qc = baba * oaoa - baoa * baoa - r * r * baba;
            let hh = qb * qb - qa * qc;
            if hh < 0.0 {
                return None;
            }
            let mut t = (-qb - hh.sqrt()) / qa;
            let y = baoa + t * bard;
            if !(y > 0.0 && y < baba) {
                // One of the caps.
                let oc = if y <= 0.0 { oa } else { scale(&b, -1.0) };
                let bb = dot(rd, &oc);
                let cc = dot(&oc, &oc) - r * r;
                let h2 = bb * bb - cc;
                if h2 <= 0.0 {
                    return None;
                }
                t = -bb - h2.sqrt();
            }
            if t <= 0.0 {
                return None;
            }
            let p = scale(rd, t);
            let k = (dot(&sub(&p, &a), &ba) / baba).clamp(0.0, 1.0);
            let axis = [a[0] + ba[0] * k, a[1] + ba[1] * k, a[2] + ba[2] * k];
            Some((t, scale(&sub(&p, &axis), 1.0 / r)))
        }
        Shape::Cylinder { a, b, r } => {
            // Inigo Quilez's capped cylinder, the ray from the origin.
            let ba = sub(&b, &a);
            let oc = scale(&a, -1.0);
            let baba = dot(&ba, &ba);
            let bard = dot(&ba, rd);
            let baoc = dot(&ba, &oc);
            let k2 = baba - bard * bard;
            if k2 < 1e-9 * baba {
                // Along the axis: its ends only, seen edge-on at most.
                return None;
            }
            let k1 = baba * dot(&oc, rd) - baoc * bard;
            let k0 = baba * dot(&oc, &oc) - baoc * baoc - r * r * baba;
            let h = k1 * k1 - k2 * k0;
            if h < 0.0 {
                return None;
            }
            let h = h.sqrt();
            let t = (-k1 - h) / k2;
            let y = baoc + t * bard;
            if y > 0.0 && y < baba {
                if t <= 0.0 {
                    return None;
                }
                let p = scale(rd, t);
                let axis = sub(&sub(&p, &a), &scale(&ba, y / baba));
                return Some((t, scale(&axis, 1.0 / r)));
            }
            // One of the ends.
            let t = (if y < 0.0 { 0.0 } else { baba } - baoc) / bard;
            if t > 0.0 && (k1 + k2 * t).abs() < h {
                let sign = if y < 0.0 { -1.0 } else { 1.0 };
                return Some((t, scale(&ba, sign / baba.sqrt())));
            }
            None
        }
        Shape::Cuboid { c, axes, half } => {
            // The slabs in the box's own frame.
            let (mut near, mut far, mut side) = (f32::NEG_INFINITY, f32::INFINITY, 0);
            for k in 0..3 {
                let o = -dot(&axes[k], &c);
                let d = dot(&axes[k], rd);
                if d.abs() < 1e-9 {
                    if o.abs() > half[k] {
                        return None;
                    }
                    continue;
                }
                let (mut t0, mut t1) = ((-half[k] - o) / d, (half[k] - o) / d);
                if t0 > t1 {
                    std::mem::swap(&mut t0, &mut t1);
                }
                if t0 > near {
                    near = t0;
                    side = k;
                }
                far = far.min(t1);
            }
            if near > far || near <= 0.0 {
                return None;
            }
            let sign = if dot(&axes[side], rd) > 0.0 {
                -1.0
            } else {
                1.0
            };
            Some((near, scale(&axes[side], sign)))
        }
    }
}
