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

use std::sync::Arc;

use nalgebra::Vector3;

use crate::figure::Figure;
use crate::perception::{CameraModel, RgbdFrame};

use super::conditions::Conditions;
use super::guest::Guest;
use super::scenes::{Paint, Part, Scene, Solid};
use super::world::{World, WorldSnapshot};
use crate::rng::RandomStream;

/// Depth-sensor faults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthModel {
    pub sigma_base_m: f64,
    pub sigma_quad_per_m: f64,
    pub sigma_z0_m: f64,
    /// Share of the noise variance that a whole object shares.
    pub correlated_variance: f64,
    pub baseline_m: f64,
    pub disparity_step_px: f64,
    /// Probability that a grazing pixel has no reading.
    pub edge_dropout: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

impl Default for DepthModel {
    fn default() -> Self {
        DepthModel {
            sigma_base_m: 0.0012,
            sigma_quad_per_m: 0.0019,
            sigma_z0_m: 0.4,
            correlated_variance: 0.64,
            baseline_m: 0.075,
            disparity_step_px: 0.125,
            edge_dropout: 0.5,
            min_range_m: 0.5,
            max_range_m: 6.0,
        }
    }
}

impl DepthModel {
    /// Axial standard deviation at depth `z_m` (Nguyen et al. 2012).
    pub fn sigma_m(&self, z_m: f64) -> f64 {
        self.sigma_base_m + self.sigma_quad_per_m * (z_m - self.sigma_z0_m).powi(2)
    }
}

/// Albedo (BGR, 0-255) of a named ball colour.
pub fn ball_albedo(color: &str) -> [f32; 3] {
    match color {
        "red" => [30.0, 30.0, 210.0],
        "green" => [40.0, 170.0, 40.0],
        "yellow" => [30.0, 200.0, 220.0],
        "blue" => [200.0, 90.0, 30.0],
        _ => [200.0, 200.0, 200.0],
    }
}

const SKIN: [f32; 3] = [140.0, 172.0, 224.0];
const FIGURE_CLOTH: [f32; 3] = [120.0, 104.0, 92.0];
const FIGURE_SKIN: [f32; 3] = [128.0, 146.0, 178.0];

/// A shape in camera coordinates.
#[derive(Debug, Clone, Copy)]
enum Shape {
    Sphere {
        c: [f32; 3],
        r: f32,
    },
    Capsule {
        a: [f32; 3],
        b: [f32; 3],
        r: f32,
    },
    /// Flat ends at `a` and `b`.
    Cylinder {
        a: [f32; 3],
        b: [f32; 3],
        r: f32,
    },
    /// `axes`: the box's unit axes; `half`: half its size along them.
    Cuboid {
        c: [f32; 3],
        axes: [[f32; 3]; 3],
        half: [f32; 3],
    },
}

#[derive(Debug, Clone, Copy)]
struct Object {
    shape: Shape,
    albedo: [f32; 3],
    /// Painted in bands: the other colour, and where the bands are.
    bands: Option<Bands>,
}

/// Bands across `axis` (camera coordinates), `1 / inv_width_m` wide from
/// `origin`: the even ones the object's albedo, the odd ones `other`.
#[derive(Debug, Clone, Copy)]
struct Bands {
    other: [f32; 3],
    origin: [f32; 3],
    axis: [f32; 3],
    inv_width_m: f32,
}

impl Object {
    /// The albedo where the ray `rd` meets the object at depth `z`.
    fn albedo_at(&self, rd: &[f32; 3], z: f32) -> [f32; 3] {
        match &self.bands {
            None => self.albedo,
            Some(b) => {
                let p = scale(rd, z / rd[2]);
                let band = (dot(&sub(&p, &b.origin), &b.axis) * b.inv_width_m).floor();
                if (band as i64).rem_euclid(2) == 0 {
                    self.albedo
                } else {
                    b.other
                }
            }
        }
    }
}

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

    /// A sphere given in world coordinates.
    fn sphere(&self, p: &Vector3<f64>, r: f64, albedo: [f32; 3]) -> Object {
        Object {
            shape: Shape::Sphere {
                c: self.to_cam(p),
                r: r as f32,
            },
            albedo,
            bands: None,
        }
    }

    /// A capsule given in world coordinates.
    fn capsule(&self, a: &Vector3<f64>, b: &Vector3<f64>, r: f64, albedo: [f32; 3]) -> Object {
        Object {
            shape: Shape::Capsule {
                a: self.to_cam(a),
                b: self.to_cam(b),
                r: r as f32,
            },
            albedo,
            bands: None,
        }
    }

    /// A direction given in world coordinates.
    fn dir_to_cam(&self, v: &Vector3<f64>) -> [f32; 3] {
        let c = self
            .model
            .camera_to_world
            .rotation
            .inverse_transform_vector(v);
        [c.x as f32, c.y as f32, c.z as f32]
    }

    /// A scene's part in camera coordinates.
    fn object(&self, part: &Part) -> Object {
        let shape = match part.solid {
            Solid::Sphere { centre_m, radius_m } => Shape::Sphere {
                c: self.to_cam(&centre_m),
                r: radius_m as f32,
            },
            Solid::Capsule { a_m, b_m, radius_m } => Shape::Capsule {
                a: self.to_cam(&a_m),
                b: self.to_cam(&b_m),
                r: radius_m as f32,
            },
            Solid::Cylinder { a_m, b_m, radius_m } => Shape::Cylinder {
                a: self.to_cam(&a_m),
                b: self.to_cam(&b_m),
                r: radius_m as f32,
            },
            Solid::Cuboid {
                centre_m,
                half_m,
                rotation,
            } => {
                let m = rotation.matrix();
                Shape::Cuboid {
                    c: self.to_cam(&centre_m),
                    axes: [0, 1, 2].map(|k| self.dir_to_cam(&m.column(k).into_owned())),
                    half: [half_m.x as f32, half_m.y as f32, half_m.z as f32],
                }
            }
        };
        let (albedo, bands) = match part.paint {
            Paint::Plain(bgr) => (bgr, None),
            Paint::Bands {
                a,
                b,
                origin_m,
                axis,
                width_m,
            } => (
                a,
                Some(Bands {
                    other: b,
                    origin: self.to_cam(&origin_m),
                    axis: self.dir_to_cam(&axis),
                    inv_width_m: (1.0 / width_m.max(1e-3)) as f32,
                }),
            ),
        };
        Object {
            shape,
            albedo,
            bands,
        }
    }

    /// What never moves in view: the scene's still parts (the studio's
    /// clutter), the figure's body, head and right arm, the guest's body
    /// and stool.
    fn still_objects(&self, figure: &Figure, guest: &Guest) -> Vec<Object> {
        let sphere = |p: &Vector3<f64>, r: f64, albedo: [f32; 3]| self.sphere(p, r, albedo);
        let capsule = |a: &Vector3<f64>, b: &Vector3<f64>, r: f64, albedo: [f32; 3]| {
            self.capsule(a, b, r, albedo)
        };
        let mut out: Vec<Object> = self.scene.parts.iter().map(|p| self.object(p)).collect();
        let head = guest.rest_head_m();
        let chest = head - Vector3::new(0.0, 0.0, 0.30);
        let hip = head - Vector3::new(0.0, 0.0, 0.75);
        out.push(capsule(&chest, &hip, 0.17, self.shirt_bgr));
        let seat = Vector3::new(hip.x, hip.y, guest.stool_height_m);
        out.push(capsule(&hip, &seat, 0.13, [60.0, 60.0, 60.0]));
        out.push(capsule(
            &Vector3::new(hip.x, hip.y, 0.0),
            &Vector3::new(hip.x, hip.y, guest.stool_height_m - 0.02),
            0.18,
            [40.0, 70.0, 110.0],
        ));
        out.push(capsule(
            &Vector3::new(0.0, 0.0, 1.25),
            &Vector3::new(0.0, 0.0, 1.95),
            0.15,
            FIGURE_CLOTH,
        ));
        out.push(capsule(
            &Vector3::new(0.0, -0.19, 1.98),
            &Vector3::new(0.0, 0.19, 1.98),
            0.06,
            FIGURE_CLOTH,
        ));
        out.push(sphere(
            &(figure.head.neck_m + Vector3::new(0.0, 0.0, 0.1)),
            0.11,
            FIGURE_SKIN,
        ));
        out.push(capsule(
            &Vector3::new(0.0, -0.19, 1.98),
            &Vector3::new(0.05, -0.22, 1.40),
            0.045,
            FIGURE_CLOTH,
        ));
        out
    }

    fn to_cam(&self, p: &Vector3<f64>) -> [f32; 3] {
        let c = self.model.to_camera(p);
        [c.x as f32, c.y as f32, c.z as f32]
    }

    /// The scene's floor, walls and ceiling with what is painted on them,
    /// and the still objects, ray-cast once; depth in four noisy versions
    /// drawn in turn.
    fn render_background(&mut self, still: &[Object]) {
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

    /// A depth reading for true depth `z_m`: noise, disparity quantisation,
    /// range limits; 0 for no reading.
    fn noisy_depth(&self, z_m: f64, n_pixel: f32, n_object: f32) -> u16 {
        let d = &self.depth;
        if !(z_m >= d.min_range_m && z_m <= d.max_range_m) {
            return 0;
        }
        let c = d.correlated_variance;
        let n = (1.0 - c).sqrt() * n_pixel as f64 + c.sqrt() * n_object as f64;
        let z = z_m + d.sigma_m(z_m) * n;
        let fb = self.model.fx * d.baseline_m;
        let disparity = (fb / z / d.disparity_step_px).round() * d.disparity_step_px;
        if disparity <= 0.0 {
            return 0;
        }
        let zq = fb / disparity;
        (zq / self.model.depth_unit_m).round().clamp(0.0, 65535.0) as u16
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
                    f64::from(seen) / f64::from(hit)
                }
            })
            .collect();
        Rendered {
            frame,
            ball_visible,
        }
    }

    /// The moving objects, in camera coordinates (the walkers, then the
    /// balls last).
    fn scene(&self, snap: &WorldSnapshot, figure: &Figure) -> Vec<Object> {
        let mut out = Vec::with_capacity(8 + snap.balls.len());
        let sphere = |p: &Vector3<f64>, r: f64, albedo: [f32; 3]| self.sphere(p, r, albedo);
        let capsule = |a: &Vector3<f64>, b: &Vector3<f64>, r: f64, albedo: [f32; 3]| {
            self.capsule(a, b, r, albedo)
        };
        // The guest's head and throwing arm.
        let head = snap.guest_head_m;
        out.push(sphere(&head, 0.10, SKIN));
        let shoulder = head + Vector3::new(0.0, 0.2, -0.25);
        let hand = match snap.balls.iter().find(|b| b.in_guest_hand) {
            Some(b) => b.pos_m + (shoulder - b.pos_m).normalize() * 0.05,
            None => shoulder + Vector3::new(-0.05, 0.02, -0.6),
        };
        out.push(capsule(&shoulder, &hand, 0.04, SKIN));

        // The figure's left arm, hand and fingers, from its joints.
        let origins = figure.left_arm.link_origins(&snap.joints);
        let at = |name: &str| {
            figure
                .left_arm
                .links
                .iter()
                .position(|l| figure.joint(l.joint).name == name)
                .map(|k| origins[k])
        };
        let pose = &snap.hand;
        if let (Some(shoulder), Some(elbow), Some(wrist)) = (
            at("l_shoulder_flex"),
            at("l_elbow_flex"),
            at("l_wrist_flex"),
        ) {
            out.push(capsule(&shoulder, &elbow, 0.045, FIGURE_CLOTH));
            out.push(capsule(&elbow, &wrist, 0.038, FIGURE_SKIN));
        }
        let length = pose.length_axis();
        let below = pose.position_m - pose.normal * 0.027;
        out.push(capsule(
            &(below - length * 0.045),
            &(below + length * 0.035),
            0.025,
            FIGURE_SKIN,
        ));
        // The fingers: a bar across the palm's far edge that curls up over
        // the ball as they close.
        let c = snap.finger_closure;
        let tip = pose.position_m + length * (0.055 - 0.04 * c) + pose.normal * (0.01 + 0.055 * c);
        out.push(capsule(
            &(tip - pose.width_axis * 0.04),
            &(tip + pose.width_axis * 0.04),
            0.014,
            FIGURE_SKIN,
        ));
        // The thumb, on the palm's +width side, curling over the ball.
        let thumb_base = pose.position_m + pose.width_axis * 0.055 - length * 0.02;
        let thumb_tip = pose.position_m
            + pose.width_axis * (0.055 - 0.035 * c)
            + pose.normal * (0.015 + 0.05 * c)
            + length * 0.015;
        out.push(capsule(&thumb_base, &thumb_tip, 0.015, FIGURE_SKIN));
        // The people walking through the room.
        for p in &snap.people {
            if let Some(walker) = self.scene.walkers.get(p.walker) {
                out.extend(walker.body(p).iter().map(|part| self.object(part)));
            }
        }
        for b in &snap.balls {
            out.push(sphere(&b.pos_m, 0.035, ball_albedo(&b.color)));
        }
        out
    }

    /// Draws a ball moving during the exposure: at [`BLUR_SAMPLES`] instants
    /// centred on the frame's time; a pixel takes the ball's colour in the
    /// share of them it covered, and the ball's depth where that is most.
    fn draw_blurred(
        &mut self,
        ball: &super::world::BallTruth,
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
    fn draw(&mut self, obj: &Object, frame: &mut RgbdFrame, noise_offset: usize, shared: f32) {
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
    fn object_depth(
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
fn raster(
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
fn bounds(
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
fn intersect(shape: &Shape, rd: &[f32; 3]) -> Option<(f32, [f32; 3])> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
