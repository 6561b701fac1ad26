//! The room as the camera sees it, ray-cast once: the scene's floor,
//! walls and ceiling with what is painted on them and the still objects,
//! colour and true depth, with depth in four noisy versions drawn in turn.
//! Called when the camera is built.

use nalgebra::Vector3;

use super::draw::raster;
use super::objects::Object;
use super::{NOISE_LEN, SimCamera, dot};

impl SimCamera {
    /// The scene's floor, walls and ceiling with what is painted on them,
    /// and the still objects, ray-cast once; depth in four noisy versions
    /// drawn in turn.
    pub(super) fn render_background(&mut self, still: &[Object]) {
        let (w, h) = (self.model.width as usize, self.model.height as usize);
        let origin = self.model.camera_to_world.translation.vector;
        let rot = self.model.camera_to_world.rotation;
        let scene = self.scene.clone();
        let room = &scene.room;
        let mut z_true = vec![0f32; w * h];
        for (i, z_out) in z_true.iter_mut().enumerate() {
            let r = self.rays[i];
            let d = rot * Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64);
            // (t, albedo, normal) of the nearest plane.
            let mut best: Option<(f64, [f32; 3], Vector3<f64>)> = None;
            let mut consider = |t: f64, albedo: [f32; 3], n: Vector3<f64>| {
                if t > 0.0 && best.is_none_or(|b| t < b.0) {
                    best = Some((t, albedo, n));
                }
            };
            // Each plane: where the ray meets it, and its colour there.
            let hit = |at_m: f64, o: f64, dk: f64| {
                let t = (at_m - o) / dk;
                (t, origin + d * t)
            };
            if d.z < 0.0 {
                let (t, p) = hit(room.floor.at_m, origin.z, d.z);
                consider(t, room.floor.albedo(p.x, p.y), Vector3::z());
            }
            if d.z > 0.0 {
                let (t, p) = hit(room.ceiling.at_m, origin.z, d.z);
                consider(t, room.ceiling.albedo(p.x, p.y), -Vector3::z());
            }
            if d.y < 0.0 {
                let (t, p) = hit(room.back.at_m, origin.y, d.y);
                consider(t, room.back.albedo(p.x, p.z), Vector3::y());
            }
            if d.y > 0.0 {
                let (t, p) = hit(room.front.at_m, origin.y, d.y);
                consider(t, room.front.albedo(p.x, p.z), -Vector3::y());
            }
            if d.x < 0.0 {
                let (t, p) = hit(room.left.at_m, origin.x, d.x);
                consider(t, room.left.albedo(p.y, p.z), Vector3::x());
            }
            if d.x > 0.0 {
                let (t, p) = hit(room.right.at_m, origin.x, d.x);
                consider(t, room.right.albedo(p.y, p.z), -Vector3::x());
            }
            let (t, albedo, n) = best.unwrap_or((10.0, [0.0; 3], Vector3::z()));
            let n_cam = rot.inverse_transform_vector(&n);
            let lambert = dot(
                &self.light_cam,
                &[n_cam.x as f32, n_cam.y as f32, n_cam.z as f32],
            )
            .max(0.0);
            let shade = 0.45 + 0.55 * lambert;
            for (c, a) in albedo.iter().enumerate() {
                let v = a * shade + 2.0 * self.noise[(i * 3 + c) % NOISE_LEN];
                self.bg_color[i * 3 + c] = v.clamp(0.0, 255.0) as u8;
            }
            *z_out = (t * r[2] as f64) as f32;
        }
        let mut grazing = vec![false; w * h];
        for obj in still {
            let light = self.light_cam;
            let noise = &self.noise;
            let bg_color = &mut self.bg_color;
            raster(&self.model, &self.rays, obj, |i, z, n, rd| {
                if z >= z_true[i] {
                    return;
                }
                z_true[i] = z;
                grazing[i] = -dot(&n, rd) < 0.3;
                let shade = 0.35 + 0.65 * dot(&light, &n).max(0.0);
                for (c, a) in obj.albedo_at(rd, z).iter().enumerate() {
                    let v = a * shade + 2.5 * noise[(i * 3 + c + 17) % NOISE_LEN];
                    bg_color[i * 3 + c] = v.clamp(0.0, 255.0) as u8;
                }
            });
        }
        for _ in 0..4 {
            let offset = self.rng.below(NOISE_LEN as u64) as usize;
            let shared = self.rng.normal() as f32;
            let depth: Vec<u16> = (0..w * h)
                .map(|i| {
                    let coin = self.noise[(offset + 104_729 + i) % NOISE_LEN];
                    if grazing[i] && coin < 0.0 {
                        0
                    } else {
                        self.noisy_depth(
                            z_true[i] as f64,
                            self.noise[(offset + i) % NOISE_LEN],
                            shared,
                        )
                    }
                })
                .collect();
            self.bg_depth.push(depth);
        }
        self.bg_z = z_true;
    }
}
