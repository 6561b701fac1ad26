//! What the camera draws, in camera coordinates (m): spheres, capsules
//! and boxes ([`Shape`], [`Object`]) with their colours (BGR albedo, 0-255)
//! for the balls, the guest, the figure and the scene's parts; the still
//! ones for the background and the moving ones for each frame.

use nalgebra::Vector3;

use super::{SimCamera, dot, scale, sub};
use crate::figure::Figure;
use crate::sim::guest::Guest;
use crate::sim::scenes::{Paint, Part, Solid};
use crate::sim::world::WorldSnapshot;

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

pub(super) const SKIN: [f32; 3] = [140.0, 172.0, 224.0];
pub(super) const FIGURE_CLOTH: [f32; 3] = [120.0, 104.0, 92.0];
pub(super) const FIGURE_SKIN: [f32; 3] = [128.0, 146.0, 178.0];

/// A shape in camera coordinates.
#[derive(Debug, Clone, Copy)]
pub(super) enum Shape {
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
pub(super) struct Object {
    pub(super) shape: Shape,
    pub(super) albedo: [f32; 3],
    /// Painted in bands: the other colour, and where the bands are.
    pub(super) bands: Option<Bands>,
}

/// Bands across `axis` (camera coordinates), `1 / inv_width_m` wide from
/// `origin`: the even ones the object's albedo, the odd ones `other`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Bands {
    pub(super) other: [f32; 3],
    pub(super) origin: [f32; 3],
    pub(super) axis: [f32; 3],
    pub(super) inv_width_m: f32,
}

impl Object {
    /// The albedo where the ray `rd` meets the object at depth `z`.
    pub(super) fn albedo_at(&self, rd: &[f32; 3], z: f32) -> [f32; 3] {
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

impl SimCamera {
    /// A sphere given in world coordinates.
    pub(super) fn sphere(&self, p: &Vector3<f64>, r: f64, albedo: [f32; 3]) -> Object {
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
    pub(super) fn capsule(
        &self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        r: f64,
        albedo: [f32; 3],
    ) -> Object {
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
    pub(super) fn dir_to_cam(&self, v: &Vector3<f64>) -> [f32; 3] {
        let c = self
            .model
            .camera_to_world
            .rotation
            .inverse_transform_vector(v);
        [c.x as f32, c.y as f32, c.z as f32]
    }

    /// A scene's part in camera coordinates.
    pub(super) fn object(&self, part: &Part) -> Object {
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
    pub(super) fn still_objects(&self, figure: &Figure, guest: &Guest) -> Vec<Object> {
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

    pub(super) fn to_cam(&self, p: &Vector3<f64>) -> [f32; 3] {
        let c = self.model.to_camera(p);
        [c.x as f32, c.y as f32, c.z as f32]
    }

    /// The moving objects, in camera coordinates (the walkers, then the
    /// balls last).
    pub(super) fn scene(&self, snap: &WorldSnapshot, figure: &Figure) -> Vec<Object> {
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
}
