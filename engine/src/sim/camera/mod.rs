//! The simulated RGB-D camera: renders the world as an Xtion-class sensor sees it.
//!
//! Each 30 Hz frame is 640x480 8-bit BGR colour and 16-bit depth, ray-cast
//! from the camera's pose (`perception::CameraModel`): the balls as shaded
//! coloured spheres, the guest, the figure's body, arm, hand and fingers
//! (which hide the ball), and the room of the world's [`Scene`]: its walls,
//! floor and ceiling with what is painted on them, its furniture and
//! objects (in the studio: ball-sized and ball-coloured clutter, and
//! posters in the balls' colours), and the people walking through it. The
//! depth channel has the sensor's faults (docs/SIMULATION.md):
//!
//! - axial noise `sigma_z = 0.0012 + 0.0019 (z - 0.4)^2` m (Nguyen, Izadi,
//!   Lovell 2012), part per pixel and part shared by a whole object (real
//!   structured-light noise is correlated, so averaging a ball's pixels does
//!   not remove it all);
//! - quantisation in 1/8-pixel disparity steps (baseline 7.5 cm, f 570 px),
//!   about 1.8 cm at 2.5 m;
//! - readings missing on grazing surfaces and silhouettes, and beyond range.
//!
//! Under [`Conditions`] a frame can integrate an exposure (a moving ball is
//! drawn at several instants of it and each pixel takes the share of them
//! the ball covered: a smear of paler colour, with depth where it covered
//! most), and the thrower can wear a shirt of a ball colour.
//!
//! The static background is ray-cast once; each frame copies it and draws
//! the moving objects (the walkers among them) with a z-buffer. Noise comes
//! from a seeded table read at a random offset per frame, so rendering
//! stays cheap and deterministic.
//!
//! The rooms: this file holds the camera ([`SimCamera`]), its buffers and
//! [`SimCamera::render`], the frame's order of work; `depth` the sensor's
//! depth faults ([`DepthModel`]); `objects` what is drawn, as spheres,
//! capsules and boxes in camera coordinates, and their colours; `background`
//! the room ray-cast once; `draw` the rasteriser, the shading, the motion
//! blur and the ray-shape intersections.

mod background;
mod depth;
mod draw;
mod objects;

use objects::Shape;

use std::sync::Arc;

use nalgebra::Vector3;

use crate::figure::Figure;
use crate::perception::{CameraModel, RgbdFrame};

use super::conditions::Conditions;
use super::guest::Guest;
use super::scenes::Scene;
use super::world::{World, WorldSnapshot};
use crate::rng::RandomStream;

pub use depth::DepthModel;
use draw::raster;
pub use objects::ball_albedo;

/// A rendered frame and its ground truth of visibility.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub frame: RgbdFrame,
    /// Per ball of the snapshot, in order: the fraction of its disc in the
    /// image that is not hidden (0 when out of view).
    pub ball_visible: Vec<f64>,
}

/// The simulated camera and its buffers.
pub struct SimCamera {
    pub model: CameraModel,
    pub depth: DepthModel,
    rays: Vec<[f32; 3]>,
    bg_color: Vec<u8>,
    bg_depth: Vec<Vec<u16>>,
    /// The background's true depth (the z-buffer's starting point).
    bg_z: Vec<f32>,
    zbuf: Vec<f32>,
    noise: Vec<f32>,
    light_cam: [f32; 3],
    rng: RandomStream,
    /// Reused per object: (pixel, z, normal, grazing).
    hits: Vec<(usize, f32, [f32; 3], bool)>,
    /// The thrower's shirt.
    shirt_bgr: [f32; 3],
    /// How long a frame integrates, seconds (0: sharp).
    exposure_s: f64,
    /// The room: its planes and still parts are in the background; its
    /// walkers are drawn every frame.
    scene: Arc<Scene>,
}

/// The instants of an exposure a moving ball is drawn at.
const BLUR_SAMPLES: usize = 5;
/// The thrower's usual dark blue shirt.
const SHIRT: [f32; 3] = [90.0, 50.0, 30.0];

const NOISE_LEN: usize = 1 << 18;

fn dot(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: &[f32; 3], b: &[f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: &[f32; 3], s: f32) -> [f32; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

impl SimCamera {
    /// A camera at `model`'s pose with noise seeded by `seed`, looking at
    /// `figure` and `guest` (whose still parts are drawn once, into the
    /// background) in the studio.
    pub fn new(model: CameraModel, figure: &Figure, guest: &Guest, seed: u64) -> SimCamera {
        SimCamera::new_in(model, figure, guest, seed, &Conditions::kind())
    }

    /// The same camera under `conditions` (its exposure, the thrower's
    /// shirt), in the studio.
    pub fn new_in(
        model: CameraModel,
        figure: &Figure,
        guest: &Guest,
        seed: u64,
        conditions: &Conditions,
    ) -> SimCamera {
        SimCamera::build(
            model,
            figure,
            guest,
            seed,
            conditions,
            Arc::new(Scene::studio()),
        )
    }

    /// The camera at `model`'s pose filming `world`: its figure, guest,
    /// conditions and scene, with noise seeded by the world's seed.
    pub fn for_world(model: CameraModel, world: &World) -> SimCamera {
        let config = world.config();
        SimCamera::build(
            model,
            world.figure(),
            world.guest(),
            config.seed,
            &config.conditions,
            world.scene().clone(),
        )
    }

    fn build(
        model: CameraModel,
        figure: &Figure,
        guest: &Guest,
        seed: u64,
        conditions: &Conditions,
        scene: Arc<Scene>,
    ) -> SimCamera {
        let mut rng = RandomStream::new(seed, "camera");
        let (w, h) = (model.width as usize, model.height as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let r = model.ray(u as f64, v as f64);
                rays.push([r.x as f32, r.y as f32, r.z as f32]);
            }
        }
        let noise = (0..NOISE_LEN).map(|_| rng.normal() as f32).collect();
        let l = model
            .camera_to_world
            .rotation
            .inverse_transform_vector(&Vector3::new(0.3, 0.45, 0.85).normalize());
        let mut cam = SimCamera {
            depth: DepthModel::default(),
            rays,
            bg_color: vec![0; w * h * 3],
            bg_depth: Vec::new(),
            bg_z: Vec::new(),
            zbuf: vec![f32::INFINITY; w * h],
            noise,
            light_cam: [l.x as f32, l.y as f32, l.z as f32],
            rng,
            hits: Vec::new(),
            shirt_bgr: conditions.shirt_color.as_deref().map_or(SHIRT, ball_albedo),
            exposure_s: conditions.exposure_ms * 1e-3,
            model,
            scene,
        };
        let still = cam.still_objects(figure, guest);
        cam.render_background(&still);
        cam
    }

    /// Renders what the camera sees of `snap`.
    pub fn render(&mut self, snap: &WorldSnapshot, figure: &Figure) -> Rendered {
        let mut frame = RgbdFrame {
            width: self.model.width,
            height: self.model.height,
            color_bgr: self.bg_color.clone(),
            depth_raw: self.bg_depth[self.rng.below(4) as usize].clone(),
        };
        self.zbuf.copy_from_slice(&self.bg_z);
        let objects = self.scene(snap, figure);
        let noise_offset = self.rng.below(NOISE_LEN as u64) as usize;
        // The balls come last in the scene.
        let first_ball = objects.len() - snap.balls.len();
        // A blurred ball's smear is not a surface in front of the ball: its
        // visibility is judged against what was drawn before the balls.
        let mut before_balls = None;
        for (k, obj) in objects.iter().enumerate() {
            if k == first_ball && self.exposure_s > 0.0 {
                before_balls = Some(self.zbuf.clone());
            }
            let shared = self.rng.normal() as f32;
            match k.checked_sub(first_ball).map(|b| &snap.balls[b]) {
                Some(ball) if self.exposure_s > 0.0 && ball.vel_mps.norm() > 0.05 => {
                    self.draw_blurred(ball, obj.albedo, &mut frame, noise_offset, shared)
                }
                _ => self.draw(obj, &mut frame, noise_offset, shared),
            }
        }
        // How much of each ball is in view.
        let zbuf = before_balls.as_ref().unwrap_or(&self.zbuf);
        let ball_visible = objects[first_ball..]
            .iter()
            .map(|obj| {
                let (mut hit, mut seen) = (0u32, 0u32);
                raster(&self.model, &self.rays, obj, |i, z, _, _| {
                    hit += 1;
                    if z <= zbuf[i] {
                        seen += 1;
                    }
                });
                if hit == 0 {
                    0.0
                } else {
                    f64::from(seen) / f64::from(hit) * in_image_fraction(&self.model, &obj.shape)
                }
            })
            .collect();
        Rendered {
            frame,
            ball_visible,
        }
    }
}

/// How much of a ball's disc lies inside the image (1 for anything but a
/// sphere): the raster sees only the pixels inside, so a ball mostly past
/// the image's edge would otherwise count as wholly in view.
fn in_image_fraction(model: &CameraModel, shape: &Shape) -> f64 {
    let Shape::Sphere { c, r } = shape else {
        return 1.0;
    };
    let z = f64::from(c[2]);
    if z <= 1e-6 {
        return 0.0;
    }
    let u = model.fx * f64::from(c[0]) / z + model.cx;
    let v = model.fy * f64::from(c[1]) / z + model.cy;
    let r_px = (model.fx * f64::from(*r) / z).max(0.5);
    let n = r_px.ceil() as i64;
    let (w, h) = (f64::from(model.width), f64::from(model.height));
    let (mut inside, mut all) = (0u32, 0u32);
    for dy in -n..=n {
        for dx in -n..=n {
            let (x, y) = (dx as f64, dy as f64);
            if x * x + y * y > r_px * r_px {
                continue;
            }
            all += 1;
            let (pu, pv) = (u + x, v + y);
            inside += u32::from(pu >= -0.5 && pv >= -0.5 && pu < w - 0.5 && pv < h - 0.5);
        }
    }
    if all == 0 {
        return 0.0;
    }
    f64::from(inside) / f64::from(all)
}

#[cfg(test)]
mod tests {
    use super::draw::intersect;
    use super::objects::Shape;
    use super::*;

    #[test]
    fn a_ball_past_the_image_s_edge_is_only_partly_in_view() {
        let model = crate::perception::camera::test_camera();
        let at = |u: f64, z: f64| Shape::Sphere {
            c: [((u - model.cx) * z / model.fx) as f32, 0.0, z as f32],
            r: 0.035,
        };
        let w = f64::from(model.width);
        assert_eq!(in_image_fraction(&model, &at(320.0, 2.5)), 1.0);
        let half = in_image_fraction(&model, &at(w - 0.5, 2.5));
        assert!((0.4..=0.6).contains(&half), "{half}");
        assert_eq!(in_image_fraction(&model, &at(w + 20.0, 2.5)), 0.0);
    }

    #[test]
    fn rays_hit_spheres_and_capsules_where_expected() {
        let rd = [0.0, 0.0, 1.0];
        let (t, n) = intersect(
            &Shape::Sphere {
                c: [0.0, 0.0, 2.0],
                r: 0.5,
            },
            &rd,
        )
        .unwrap();
        assert!((t - 1.5).abs() < 1e-6 && (n[2] + 1.0).abs() < 1e-6);
        let cap = Shape::Capsule {
            a: [-1.0, 0.0, 3.0],
            b: [1.0, 0.0, 3.0],
            r: 0.2,
        };
        let (t, _) = intersect(&cap, &rd).unwrap();
        assert!((t - 2.8).abs() < 1e-5, "{t}");
        assert!(intersect(&cap, &[0.0, 0.6f32.sin(), 0.6f32.cos()]).is_none());
    }

    #[test]
    fn rays_hit_cylinders_and_boxes_on_their_sides_and_ends() {
        let rd = [0.0, 0.0, 1.0];
        // Across the view: the side, 2 m away less the radius.
        let across = Shape::Cylinder {
            a: [-0.5, 0.0, 2.0],
            b: [0.5, 0.0, 2.0],
            r: 0.1,
        };
        let (t, n) = intersect(&across, &rd).unwrap();
        assert!(
            (t - 1.9).abs() < 1e-5 && (n[2] + 1.0).abs() < 1e-4,
            "{t} {n:?}"
        );
        // Flat ends: no round cap beyond them.
        assert!(intersect(&across, &[0.55f32.sin(), 0.0, 0.55f32.cos()]).is_none());
        // Along the view, a little tilted: its near end.
        let toward = Shape::Cylinder {
            a: [0.0, 0.01, 2.0],
            b: [0.0, -0.01, 3.0],
            r: 0.1,
        };
        let (t, n) = intersect(&toward, &rd).unwrap();
        assert!((t - 2.0).abs() < 1e-3 && n[2] < -0.99, "{t} {n:?}");
        let cube = Shape::Cuboid {
            c: [0.0, 0.0, 2.0],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            half: [0.2, 0.2, 0.3],
        };
        let (t, n) = intersect(&cube, &rd).unwrap();
        assert!((t - 1.7).abs() < 1e-6 && n == [0.0, 0.0, -1.0], "{t} {n:?}");
        assert!(intersect(&cube, &[0.2f32.sin(), 0.0, 0.2f32.cos()]).is_none());
    }

    #[test]
    fn depth_noise_follows_nguyen_at_two_and_a_half_metres() {
        let d = DepthModel::default();
        assert!((d.sigma_m(2.5) - 0.0096).abs() < 1e-4);
    }
}
