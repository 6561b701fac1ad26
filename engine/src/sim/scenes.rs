//! The rooms the simulated camera films: named scenes of furniture, objects
//! and people walking through (docs/SIMULATION.md, "Scenes").
//!
//! A [`Scene`] is a room ([`Room`]: floor, walls and ceiling, each a plane
//! with painted patches), still things made of simple solids ([`Part`]:
//! spheres, capsules, flat-ended cylinders and boxes, plain or painted in
//! bands) and people walking across it ([`Walker`]). The seated thrower
//! and the figure are in every scene; the camera (`sim/camera/`) draws
//! the rest from here.
//!
//! [`SceneName::Studio`] is the simulator's one scene as it always was (the
//! default: every run in it is byte for byte what it was before scenes
//! existed). The others bring what real rooms hold and the ball pipeline
//! must not take for balls: red furniture, thin red candles, striped
//! clothing, large areas of a ball colour, people walking, some of them in
//! red or carrying something red.
//!
//! Whatever varies (sizes, places, colours, how many people walk, where
//! and when) is drawn from the run's seed on the scene's own random
//! streams (`scene NAME`, and one stream per walker and crossing), so no
//! other stream of the run changes. Walkers are functions of world time:
//! [`Scene::people_at`] says where each is at `t_s` (the ground truth in
//! [`WorldSnapshot::people`](super::world::WorldSnapshot)) and
//! [`Walker::body`] gives the solids the camera draws for one of them.
//!
//! Units: metres in the world frame (z up, origin on the floor under the
//! figure, +x toward the guest), seconds, albedo as BGR 0-255.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use nalgebra::{Rotation3, Vector2, Vector3};

use crate::rng::RandomStream;

use super::world::PersonTruth;

/// The scenes, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneName {
    /// The studio as it always was: a red cushion and ball-sized clutter.
    #[default]
    Studio,
    /// Red bins, a red-cushioned sofa, a red lamp base, red candles on a
    /// window sill, a red-striped sweater on a chair, a warm floor.
    LivingRoom,
    /// A reddish wall and floor runner, one to three people walking
    /// through, some in red, one carrying something red.
    Hall,
    /// Tools and panels in the balls' colours and a person in a
    /// red-striped sweater walking.
    Workshop,
}

impl SceneName {
    /// Every scene, in the order reports list them.
    pub const ALL: [SceneName; 4] = [
        SceneName::Studio,
        SceneName::LivingRoom,
        SceneName::Hall,
        SceneName::Workshop,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            SceneName::Studio => "studio",
            SceneName::LivingRoom => "living_room",
            SceneName::Hall => "hall",
            SceneName::Workshop => "workshop",
        }
    }

    /// The names, comma-separated (for messages).
    pub fn names() -> String {
        SceneName::ALL
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl FromStr for SceneName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SceneName::ALL
            .into_iter()
            .find(|n| n.as_str() == s)
            .ok_or_else(|| format!("unknown scene `{s}` (known: {})", SceneName::names()))
    }
}

impl fmt::Display for SceneName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A solid in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    Sphere {
        centre_m: Vector3<f64>,
        radius_m: f64,
    },
    /// A cylinder with round ends, around the segment `a_m`-`b_m`.
    Capsule {
        a_m: Vector3<f64>,
        b_m: Vector3<f64>,
        radius_m: f64,
    },
    /// A cylinder with flat ends at `a_m` and `b_m`.
    Cylinder {
        a_m: Vector3<f64>,
        b_m: Vector3<f64>,
        radius_m: f64,
    },
    /// A box: its centre, half its size along its own axes, and the
    /// rotation from its axes to the world's.
    Cuboid {
        centre_m: Vector3<f64>,
        half_m: Vector3<f64>,
        rotation: Rotation3<f64>,
    },
}

impl Solid {
    /// An upright box between two opposite corners.
    pub fn cuboid(lo_m: [f64; 3], hi_m: [f64; 3]) -> Solid {
        let (lo, hi) = (Vector3::from(lo_m), Vector3::from(hi_m));
        Solid::Cuboid {
            centre_m: (lo + hi) / 2.0,
            half_m: (hi - lo).abs() / 2.0,
            rotation: Rotation3::identity(),
        }
    }

    /// An upright cylinder standing on `base_m`.
    pub fn upright_cylinder(base_m: [f64; 3], radius_m: f64, height_m: f64) -> Solid {
        let a = Vector3::from(base_m);
        Solid::Cylinder {
            a_m: a,
            b_m: a + Vector3::new(0.0, 0.0, height_m),
            radius_m,
        }
    }

    /// How far `p_m` is from the solid's surface (negative inside; for the
    /// attribution of false detections, so a few millimetres' error at
    /// the edges of a cylinder or a box do not matter).
    pub fn distance_m(&self, p_m: &Vector3<f64>) -> f64 {
        match *self {
            Solid::Sphere { centre_m, radius_m } => (p_m - centre_m).norm() - radius_m,
            Solid::Capsule { a_m, b_m, radius_m } => {
                let ab = b_m - a_m;
                let k = ((p_m - a_m).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
                (p_m - (a_m + ab * k)).norm() - radius_m
            }
            Solid::Cylinder { a_m, b_m, radius_m } => {
                let ab = b_m - a_m;
                let len = ab.norm().max(1e-12);
                let axis = ab / len;
                let along = (p_m - a_m).dot(&axis);
                let radial = (p_m - a_m - axis * along).norm() - radius_m;
                let axial = (along - len / 2.0).abs() - len / 2.0;
                outside_distance(&[radial, axial])
            }
            Solid::Cuboid {
                centre_m,
                half_m,
                rotation,
            } => {
                let q = rotation.inverse_transform_vector(&(p_m - centre_m));
                outside_distance(&[
                    q.x.abs() - half_m.x,
                    q.y.abs() - half_m.y,
                    q.z.abs() - half_m.z,
                ])
            }
        }
    }
}

/// The distance of a point outside a box whose sides it is `d` beyond
/// (negative: inside), or how deep inside it is.
fn outside_distance(d: &[f64]) -> f64 {
    let out = d.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
    let inside = d.iter().copied().fold(f64::NEG_INFINITY, f64::max).min(0.0);
    out + inside
}

/// How a solid is coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Paint {
    Plain([f32; 3]),
    /// Bands `width_m` wide across `axis` (a unit vector), counted from
    /// `origin_m`: the even ones `a`, the odd ones `b` (stripes).
    Bands {
        a: [f32; 3],
        b: [f32; 3],
        origin_m: Vector3<f64>,
        axis: Vector3<f64>,
        width_m: f64,
    },
}

/// A named solid of a scene (what a false detection on it is put down to).
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub name: String,
    pub solid: Solid,
    pub paint: Paint,
}

impl Part {
    fn new(name: &str, solid: Solid, bgr: [f32; 3]) -> Part {
        Part {
            name: name.to_string(),
            solid,
            paint: Paint::Plain(bgr),
        }
    }
}

/// A rectangle painted on a plane, in the plane's own two coordinates
/// (floor and ceiling: x, y; the back and front walls: x, z; the side
/// walls: y, z).
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Named patches are what a false detection can be put down to.
    pub name: Option<String>,
    pub lo_m: [f64; 2],
    pub hi_m: [f64; 2],
    pub bgr: [f32; 3],
}

/// A floor, wall or ceiling: where it lies along its normal axis, its
/// colour and what is painted on it (the first patch containing a point
/// gives its colour).
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    pub at_m: f64,
    pub bgr: [f32; 3],
    pub name: Option<String>,
    pub patches: Vec<Patch>,
}

impl Plane {
    fn plain(at_m: f64, bgr: [f32; 3]) -> Plane {
        Plane {
            at_m,
            bgr,
            name: None,
            patches: Vec::new(),
        }
    }

    fn named(at_m: f64, bgr: [f32; 3], name: &str) -> Plane {
        Plane {
            name: Some(name.to_string()),
            ..Plane::plain(at_m, bgr)
        }
    }

    /// The colour at (`u`, `v`) on the plane.
    pub fn albedo(&self, u: f64, v: f64) -> [f32; 3] {
        for p in &self.patches {
            if (p.lo_m[0]..p.hi_m[0]).contains(&u) && (p.lo_m[1]..p.hi_m[1]).contains(&v) {
                return p.bgr;
            }
        }
        self.bgr
    }

    /// The nearest named thing of the plane to a point `off_m` from it at
    /// (`u`, `v`): a named patch, else the plane itself if it is named.
    fn nearest_named(&self, off_m: f64, u: f64, v: f64) -> Option<(f64, &str)> {
        let patches = self.patches.iter().filter_map(|p| {
            let name = p.name.as_deref()?;
            let du = (p.lo_m[0] - u).max(u - p.hi_m[0]).max(0.0);
            let dv = (p.lo_m[1] - v).max(v - p.hi_m[1]).max(0.0);
            Some(((off_m * off_m + du * du + dv * dv).sqrt(), name))
        });
        let plane = self.name.as_deref().map(|n| (off_m.abs(), n));
        patches.chain(plane).min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// The room's six planes. The camera stands inside it, looking toward the
/// back wall (-y).
#[derive(Debug, Clone, PartialEq)]
pub struct Room {
    /// z = `at_m` (0); coordinates x, y.
    pub floor: Plane,
    /// z = `at_m`; x, y.
    pub ceiling: Plane,
    /// y = `at_m`, behind the figure and the guest as the camera sees
    /// them; x, z.
    pub back: Plane,
    /// y = `at_m`, behind the camera; x, z.
    pub front: Plane,
    /// x = `at_m`, beyond the figure; y, z.
    pub left: Plane,
    /// x = `at_m`, beyond the guest; y, z.
    pub right: Plane,
}

impl Room {
    /// The nearest named surface to `p_m` (a patch or a named plane).
    fn nearest_named(&self, p_m: &Vector3<f64>) -> Option<(f64, &str)> {
        let p = p_m;
        [
            self.floor.nearest_named(p.z - self.floor.at_m, p.x, p.y),
            self.ceiling
                .nearest_named(p.z - self.ceiling.at_m, p.x, p.y),
            self.back.nearest_named(p.y - self.back.at_m, p.x, p.z),
            self.front.nearest_named(p.y - self.front.at_m, p.x, p.z),
            self.left.nearest_named(p.x - self.left.at_m, p.y, p.z),
            self.right.nearest_named(p.x - self.right.at_m, p.y, p.z),
        ]
        .into_iter()
        .flatten()
        .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// A static thing of the studio that the pipeline must not take for a ball.
#[derive(Debug, Clone, Copy)]
pub struct Clutter {
    pub name: &'static str,
    pub centre_m: [f64; 3],
    pub radius_m: f64,
    pub bgr: [f32; 3],
}

/// The studio's clutter inside the depth range (world frame, radius, BGR
/// albedo).
pub const CLUTTER: [Clutter; 5] = [
    // The right colour, far too big (Hough rejects it).
    Clutter {
        name: "red cushion",
        centre_m: [2.1, 0.9, 0.85],
        radius_m: 0.15,
        bgr: [30.0, 30.0, 200.0],
    },
    // Ball-sized, hue between red and yellow.
    Clutter {
        name: "orange ball",
        centre_m: [0.95, 0.95, 1.25],
        radius_m: 0.035,
        bgr: [20.0, 120.0, 230.0],
    },
    // Near green.
    Clutter {
        name: "teal ball",
        centre_m: [1.8, -0.35, 1.05],
        radius_m: 0.05,
        bgr: [150.0, 160.0, 30.0],
    },
    // Near red the other way round the hue circle.
    Clutter {
        name: "magenta ball",
        centre_m: [0.1, 0.85, 1.15],
        radius_m: 0.04,
        bgr: [180.0, 60.0, 220.0],
    },
    // Between red and yellow, desaturated.
    Clutter {
        name: "brown post",
        centre_m: [2.2, 1.0, 0.7],
        radius_m: 0.06,
        bgr: [40.0, 70.0, 110.0],
    },
];

/// The studio's back wall's posters (beyond the depth mask's far limit):
/// rectangles in the balls' own colours, and others; (x0, x1, z0, z1, BGR).
const POSTERS: [(f64, f64, f64, f64, [f32; 3]); 5] = [
    (-0.8, -0.2, 1.2, 1.9, [30.0, 30.0, 200.0]),
    (0.2, 0.7, 1.5, 2.2, [40.0, 170.0, 40.0]),
    (1.0, 1.8, 0.9, 1.4, [30.0, 200.0, 220.0]),
    (2.2, 2.9, 1.6, 2.4, [20.0, 120.0, 230.0]),
    (3.2, 3.8, 1.0, 1.6, [150.0, 160.0, 30.0]),
];

/// What a walker wears on top.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clothing {
    Plain([f32; 3]),
    /// Horizontal stripes `band_m` wide, alternately `a` and `b`.
    Striped {
        a: [f32; 3],
        b: [f32; 3],
        band_m: f64,
    },
}

/// Something a walker carries in the hand on the far side from the lead
/// leg (their right).
#[derive(Debug, Clone, PartialEq)]
pub struct Carried {
    pub name: String,
    pub kind: CarriedKind,
    pub bgr: [f32; 3],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CarriedKind {
    /// A shopping bag, 34 x 11 x 35 cm, hanging from the hand.
    Bag,
    /// A waste bin held by its rim, 13 cm in radius and 35 cm tall.
    Bin,
}

/// Where and when a walker crosses the room: one crossing per period, each
/// drawn from its own stream (`{stream} pass {k}`), so where a walker is at
/// any time is a function of the time alone.
#[derive(Debug, Clone, PartialEq)]
struct Route {
    seed: u64,
    stream: String,
    /// The ranges of y the walker's crossings keep to (lanes that clear the
    /// figure, the guest, the furniture and the other walkers).
    lanes_y_m: Vec<(f64, f64)>,
    /// The crossing runs between these x (outside the camera's view).
    x_m: (f64, f64),
    period_s: f64,
    /// When crossing 0 starts.
    offset_s: f64,
}

/// One crossing: from and to (x, y on the floor), at a steady speed.
struct Crossing {
    start_s: f64,
    from_m: Vector2<f64>,
    to_m: Vector2<f64>,
    speed_mps: f64,
}

/// Walking speeds, m/s (a stroll to a brisk walk).
const WALK_MPS: (f64, f64) = (0.8, 1.5);

impl Route {
    fn crossing(&self, k: i64) -> Crossing {
        let mut rng = RandomStream::new(self.seed, &format!("{} pass {k}", self.stream));
        let n = self.lanes_y_m.len().max(1) as u64;
        let lane = self
            .lanes_y_m
            .get(rng.below(n) as usize)
            .copied()
            .unwrap_or((0.6, 0.6));
        let y0 = rng.range(lane.0, lane.1);
        let y1 = rng.range(lane.0, lane.1);
        let speed_mps = rng.range(WALK_MPS.0, WALK_MPS.1);
        let (x0, x1) = if rng.chance(0.5) {
            (self.x_m.0, self.x_m.1)
        } else {
            (self.x_m.1, self.x_m.0)
        };
        Crossing {
            start_s: self.offset_s + k as f64 * self.period_s,
            from_m: Vector2::new(x0, y0),
            to_m: Vector2::new(x1, y1),
            speed_mps,
        }
    }

    /// The shortest period that fits the slowest crossing and a pause.
    fn shortest_period_s(x_m: (f64, f64), lanes_y_m: &[(f64, f64)]) -> f64 {
        let widest = lanes_y_m.iter().map(|l| l.1 - l.0).fold(0.0, f64::max);
        (x_m.1 - x_m.0).hypot(widest) / WALK_MPS.0 + 2.0
    }
}

/// How far each leg swings either side of straight down, radians.
const LEG_SWING_RAD: f64 = 0.35;
/// The arms swing opposite to the legs, this much of their angle.
const ARM_SWING: f64 = 0.8;

/// A person walking across the room.
#[derive(Debug, Clone, PartialEq)]
pub struct Walker {
    /// What a false detection on their body is put down to ("walker in
    /// red"); the truth's name for them.
    pub name: String,
    pub height_m: f64,
    pub head_radius_m: f64,
    pub torso_radius_m: f64,
    pub skin_bgr: [f32; 3],
    pub top: Clothing,
    pub trousers_bgr: [f32; 3],
    pub carries: Option<Carried>,
    route: Route,
}

impl Walker {
    /// Hip height standing straight: the legs' length.
    fn leg_m(&self) -> f64 {
        0.53 * self.height_m
    }

    /// One step's length (two to a gait cycle).
    fn step_m(&self) -> f64 {
        0.41 * self.height_m
    }

    /// From the hips to the head's centre.
    fn hip_to_head_m(&self) -> f64 {
        self.height_m - self.head_radius_m - self.leg_m()
    }

    /// Where walker `index` is at `t_s`, or None while they are out of the
    /// room (between crossings).
    pub fn at(&self, index: usize, t_s: f64) -> Option<PersonTruth> {
        let r = &self.route;
        let k = ((t_s - r.offset_s) / r.period_s).floor();
        if !k.is_finite() {
            return None;
        }
        let c = r.crossing(k as i64);
        let along = c.to_m - c.from_m;
        let len_m = along.norm();
        let s = t_s - c.start_s;
        if len_m <= 0.0 || !(0.0..=len_m / c.speed_mps).contains(&s) {
            return None;
        }
        let dir = along / len_m;
        let walked_m = c.speed_mps * s;
        let ground = c.from_m + dir * walked_m;
        let stride_rad = walked_m * PI / self.step_m();
        // The hips ride over the legs: lowest with the legs apart.
        let hip_z = self.leg_m() * (LEG_SWING_RAD * stride_rad.sin()).cos();
        Some(PersonTruth {
            name: self.name.clone(),
            walker: index,
            head_m: Vector3::new(ground.x, ground.y, hip_z + self.hip_to_head_m()),
            vel_mps: Vector3::new(dir.x, dir.y, 0.0) * c.speed_mps,
            stride_rad,
        })
    }

    /// The solids of the walker in the pose `p` gives (their head, walking
    /// direction and stride): legs, torso, neck, arms, hands, head and
    /// what they carry.
    pub fn body(&self, p: &PersonTruth) -> Vec<Part> {
        let z = Vector3::z();
        let f = Vector3::new(p.vel_mps.x, p.vel_mps.y, 0.0)
            .try_normalize(1e-9)
            .unwrap_or(Vector3::x());
        let l = z.cross(&f);
        let theta = LEG_SWING_RAD * p.stride_rad.sin();
        let hip = p.head_m - z * self.hip_to_head_m();
        let leg = self.leg_m();
        let shoulder_z = p.head_m.z - self.head_radius_m - 0.10;
        let rt = self.torso_radius_m;
        let top = match self.top {
            Clothing::Plain(bgr) => Paint::Plain(bgr),
            Clothing::Striped { a, b, band_m } => Paint::Bands {
                a,
                b,
                origin_m: hip,
                axis: z,
                width_m: band_m,
            },
        };
        let name = self.name.as_str();
        let part = |solid: Solid, paint: Paint| Part {
            name: name.to_string(),
            solid,
            paint,
        };
        let mut out = Vec::with_capacity(12);
        for side in [1.0, -1.0] {
            let joint = hip + l * (0.09 * side);
            let angle = side * theta;
            let foot = joint + f * (leg * angle.sin()) - z * (leg * angle.cos());
            out.push(part(
                Solid::Capsule {
                    a_m: joint,
                    b_m: foot + z * 0.06,
                    radius_m: 0.065,
                },
                Paint::Plain(self.trousers_bgr),
            ));
        }
        let torso_a = Vector3::new(hip.x, hip.y, hip.z - 0.04 + rt);
        let torso_b = Vector3::new(hip.x, hip.y, (shoulder_z + 0.04 - rt).max(torso_a.z));
        out.push(part(
            Solid::Capsule {
                a_m: torso_a,
                b_m: torso_b,
                radius_m: rt,
            },
            top,
        ));
        let neck = Vector3::new(p.head_m.x, p.head_m.y, shoulder_z);
        out.push(part(
            Solid::Cylinder {
                a_m: neck,
                b_m: p.head_m - z * (self.head_radius_m * 0.6),
                radius_m: 0.05,
            },
            Paint::Plain(self.skin_bgr),
        ));
        out.push(part(
            Solid::Sphere {
                centre_m: p.head_m,
                radius_m: self.head_radius_m,
            },
            Paint::Plain(self.skin_bgr),
        ));
        let arm_m = 0.34 * self.height_m;
        for side in [1.0, -1.0] {
            let shoulder = neck + l * ((rt + 0.03) * side);
            let carrying = side < 0.0 && self.carries.is_some();
            let angle = if carrying {
                0.05
            } else {
                -side * ARM_SWING * theta
            };
            let hand = shoulder + f * (arm_m * angle.sin()) - z * (arm_m * angle.cos())
                + l * (0.02 * side);
            let down = (hand - shoulder).normalize();
            out.push(part(
                Solid::Capsule {
                    a_m: shoulder,
                    b_m: hand - down * 0.05,
                    radius_m: 0.045,
                },
                top,
            ));
            out.push(part(
                Solid::Sphere {
                    centre_m: hand,
                    radius_m: 0.045,
                },
                Paint::Plain(self.skin_bgr),
            ));
            if let (true, Some(c)) = (carrying, &self.carries) {
                let solid = match c.kind {
                    CarriedKind::Bag => Solid::Cuboid {
                        centre_m: hand - z * 0.2 - l * 0.05,
                        half_m: Vector3::new(0.17, 0.055, 0.175),
                        rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), f.y.atan2(f.x)),
                    },
                    CarriedKind::Bin => {
                        let axis = hand - l * 0.13;
                        Solid::Cylinder {
                            a_m: axis - z * 0.33,
                            b_m: axis + z * 0.02,
                            radius_m: 0.13,
                        }
                    }
                };
                out.push(Part::new(&c.name, solid, c.bgr));
            }
        }
        out
    }
}

/// A room with what stands in it and who walks through.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub name: SceneName,
    pub room: Room,
    /// The still things (drawn once, into the camera's background).
    pub parts: Vec<Part>,
    pub walkers: Vec<Walker>,
}

impl Scene {
    /// The scene `name`, its variations drawn from `seed`.
    pub fn build(name: SceneName, seed: u64) -> Scene {
        match name {
            SceneName::Studio => Scene::studio(),
            SceneName::LivingRoom => living_room(seed),
            SceneName::Hall => hall(seed),
            SceneName::Workshop => workshop(seed),
        }
    }

    /// The studio as it always was (it does not vary with the seed).
    pub fn studio() -> Scene {
        Scene {
            name: SceneName::Studio,
            room: Room {
                floor: Plane::plain(0.0, [105.0, 108.0, 112.0]),
                ceiling: Plane::plain(3.3, [200.0, 200.0, 200.0]),
                back: Plane {
                    patches: POSTERS
                        .iter()
                        .map(|&(x0, x1, z0, z1, bgr)| Patch {
                            name: None,
                            lo_m: [x0, z0],
                            hi_m: [x1, z1],
                            bgr,
                        })
                        .collect(),
                    ..Plane::plain(-1.6, [150.0, 170.0, 190.0])
                },
                front: Plane::plain(4.0, [150.0, 165.0, 180.0]),
                left: Plane::plain(-1.6, [160.0, 150.0, 140.0]),
                right: Plane::plain(4.6, [140.0, 160.0, 150.0]),
            },
            parts: CLUTTER
                .iter()
                .map(|c| {
                    Part::new(
                        c.name,
                        Solid::Sphere {
                            centre_m: Vector3::from(c.centre_m),
                            radius_m: c.radius_m,
                        },
                        c.bgr,
                    )
                })
                .collect(),
            walkers: Vec::new(),
        }
    }

    /// Where every walker in the room is at `t_s`.
    pub fn people_at(&self, t_s: f64) -> Vec<PersonTruth> {
        self.walkers
            .iter()
            .enumerate()
            .filter_map(|(k, w)| w.at(k, t_s))
            .collect()
    }

    /// The nearest named thing to `p_m` and how far its surface is: a
    /// still part, one of `people` (the walkers as they are at that
    /// moment), a named patch or plane of the room.
    pub fn nearest_named(
        &self,
        people: &[PersonTruth],
        p_m: &Vector3<f64>,
    ) -> Option<(f64, String)> {
        let parts = self
            .parts
            .iter()
            .map(|part| (part.solid.distance_m(p_m), part.name.clone()));
        let bodies = people.iter().flat_map(|person| {
            self.walkers
                .get(person.walker)
                .map(|w| w.body(person))
                .unwrap_or_default()
                .into_iter()
                .map(|part| (part.solid.distance_m(p_m), part.name))
        });
        let room = self
            .room
            .nearest_named(p_m)
            .map(|(d, n)| (d, n.to_string()));
        parts
            .chain(bodies)
            .chain(room)
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

// ---------------------------------------------------------------------
// The rooms. The camera (shows/camera.yaml) stands at (1.3, 2.75, 1.95)
// looking toward -y; the figure stands at x = 0 and the guest sits at
// x = 2.5, both at y = 0, 2.75 m from it. The ball pipeline's depth window
// (1.0-3.6 m) reaches about 0.8 m behind them, and the camera sees the
// floor only from about 3.25 m away (y < -0.5), so what is meant to test
// the pipeline stands between y = -0.8 and y = 0.8.
// ---------------------------------------------------------------------

/// `bgr` with each channel moved by up to `by` either way.
fn jitter(rng: &mut RandomStream, bgr: [f32; 3], by: f64) -> [f32; 3] {
    bgr.map(|c| (f64::from(c) + rng.range(-by, by)).clamp(0.0, 255.0) as f32)
}

/// A red of a ball's hue, drawn: things that are red in real rooms are of
/// many reds.
fn some_red(rng: &mut RandomStream) -> [f32; 3] {
    [
        rng.range(20.0, 50.0) as f32,
        rng.range(20.0, 45.0) as f32,
        rng.range(165.0, 215.0) as f32,
    ]
}

fn lerp(a: [f32; 3], b: [f32; 3], u: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * u,
        a[1] + (b[1] - a[1]) * u,
        a[2] + (b[2] - a[2]) * u,
    ]
}

/// One of `items`, drawn.
fn pick<T: Copy>(rng: &mut RandomStream, items: &[T]) -> T {
    items[rng.below(items.len() as u64) as usize]
}

const WHITE: [f32; 3] = [225.0, 228.0, 230.0];

const SKINS: [[f32; 3]; 5] = [
    [140.0, 172.0, 224.0],
    [150.0, 185.0, 230.0],
    [110.0, 140.0, 200.0],
    [80.0, 110.0, 160.0],
    [60.0, 80.0, 120.0],
];

/// Tops that are not a ball colour, by name.
const OTHER_TOPS: [(&str, [f32; 3]); 5] = [
    ("grey", [120.0, 120.0, 125.0]),
    ("navy", [90.0, 45.0, 25.0]),
    ("white", [215.0, 220.0, 222.0]),
    ("black", [35.0, 35.0, 38.0]),
    ("dark green", [50.0, 80.0, 40.0]),
];

const TROUSERS: [[f32; 3]; 4] = [
    [110.0, 70.0, 40.0],
    [40.0, 40.0, 45.0],
    [90.0, 100.0, 110.0],
    [60.0, 90.0, 120.0],
];

/// A walker of drawn build, skin and trousers, wearing `top`, crossing in
/// `lanes_y_m` between `x_m`, on the streams `{stream} pass k`.
#[allow(clippy::too_many_arguments)]
fn walker(
    rng: &mut RandomStream,
    seed: u64,
    stream: String,
    name: String,
    top: Clothing,
    carries: Option<Carried>,
    lanes_y_m: Vec<(f64, f64)>,
    x_m: (f64, f64),
) -> Walker {
    let shortest = Route::shortest_period_s(x_m, &lanes_y_m);
    let period_s = rng.range(shortest, shortest + 8.0);
    Walker {
        name,
        height_m: rng.range(1.55, 1.95),
        head_radius_m: rng.range(0.1, 0.115),
        torso_radius_m: rng.range(0.14, 0.19),
        skin_bgr: {
            let skin = pick(rng, &SKINS);
            jitter(rng, skin, 6.0)
        },
        top,
        trousers_bgr: {
            let trousers = pick(rng, &TROUSERS);
            jitter(rng, trousers, 8.0)
        },
        carries,
        route: Route {
            seed,
            stream,
            lanes_y_m,
            x_m,
            period_s,
            offset_s: rng.range(0.0, period_s),
        },
    }
}

/// The lanes of `lanes` walker `w` of `n` keeps to: each walker its own,
/// so they never walk into each other.
fn lanes_of(lanes: &[(f64, f64)], w: usize, n: usize) -> Vec<(f64, f64)> {
    lanes
        .iter()
        .enumerate()
        .filter(|(i, _)| i % n == w)
        .map(|(_, l)| *l)
        .collect()
}

/// Names made unique by their order ("walker in red", "walker in red (2)").
fn unique(names: &mut [String]) {
    for i in 1..names.len() {
        let same = names[..i].iter().filter(|n| **n == names[i]).count();
        if same > 0 {
            names[i] = format!("{} ({})", names[i], same + 1);
        }
    }
}

/// A room with plain walls at the studio's places but `back_y_m`, named
/// floor and back wall.
fn room(back_y_m: f64, back_bgr: [f32; 3], floor_bgr: [f32; 3], ceiling_m: f64) -> Room {
    Room {
        floor: Plane::named(0.0, floor_bgr, "floor"),
        ceiling: Plane::plain(ceiling_m, [225.0, 230.0, 235.0]),
        back: Plane::named(back_y_m, back_bgr, "back wall"),
        front: Plane::plain(4.0, [170.0, 180.0, 190.0]),
        left: Plane::plain(-1.6, [160.0, 160.0, 155.0]),
        right: Plane::plain(4.6, [155.0, 165.0, 160.0]),
    }
}

/// Red bins on the floor, a sofa with red cushions under a window whose
/// sill holds thin red candles, a lamp with a red base on a side table, a
/// red-and-white striped sweater over a chair in front, a warm floor.
fn living_room(seed: u64) -> Scene {
    let mut rng = RandomStream::new(seed, "scene living_room");
    let back_y = rng.range(-0.8, -0.6);
    let wall = jitter(&mut rng, [150.0, 180.0, 205.0], 12.0);
    // Warm floors run from oak to terracotta, whose hue is red's.
    let floor = lerp(
        [70.0, 120.0, 175.0],
        [50.0, 80.0, 170.0],
        rng.uniform() as f32,
    );
    let mut room = room(back_y, wall, floor, 2.7);
    let mut parts = Vec::new();

    // Along the back wall, between the figure and the guest (x 0-2.35,
    // where neither hides it): a side table, the sofa and a bin, the
    // table and the bin at either end.
    let table_w = 0.40;
    let sofa_w = rng.range(1.2, 1.45);
    let bin_r = rng.range(0.10, 0.15);
    let slack = 2.35 - table_w - sofa_w - 2.0 * bin_r;
    let weights: Vec<f64> = (0..4).map(|_| rng.range(0.2, 1.0)).collect();
    let total: f64 = weights.iter().sum();
    let gap = |k: usize| slack * weights[k] / total;
    let table_first = rng.chance(0.5);
    let first_w = if table_first { table_w } else { 2.0 * bin_r };
    let first_x = gap(0);
    let sofa_x0 = first_x + first_w + gap(1);
    let sofa_x1 = sofa_x0 + sofa_w;
    let last_x = sofa_x1 + gap(2);
    let (table_x, bin_x) = if table_first {
        (first_x, last_x)
    } else {
        (last_x, first_x)
    };

    // The sofa, its seat and back cushions red.
    let depth = rng.range(0.75, 0.85);
    let fabric = pick(
        &mut rng,
        &[
            [120.0, 125.0, 130.0],
            [95.0, 110.0, 125.0],
            [110.0, 90.0, 70.0],
            [80.0, 80.0, 85.0],
        ],
    );
    let fabric = jitter(&mut rng, fabric, 8.0);
    let (y0, y1) = (back_y, back_y + depth);
    for (lo, hi) in [
        ([sofa_x0, y0, 0.0], [sofa_x1, y1, 0.40]),
        ([sofa_x0, y0, 0.40], [sofa_x1, y0 + 0.2, 0.85]),
        ([sofa_x0, y0, 0.40], [sofa_x0 + 0.14, y1, 0.62]),
        ([sofa_x1 - 0.14, y0, 0.40], [sofa_x1, y1, 0.62]),
    ] {
        parts.push(Part::new("sofa", Solid::cuboid(lo, hi), fabric));
    }
    let cushions = 2 + rng.below(2) as usize;
    let cushion_red = some_red(&mut rng);
    let inner = (sofa_x0 + 0.14, sofa_x1 - 0.14);
    let w = (inner.1 - inner.0) / cushions as f64;
    for k in 0..cushions {
        let (xa, xb) = (
            inner.0 + w * k as f64 + 0.01,
            inner.0 + w * (k + 1) as f64 - 0.01,
        );
        let red = jitter(&mut rng, cushion_red, 6.0);
        parts.push(Part::new(
            "red sofa cushion",
            Solid::cuboid([xa, y0 + 0.2, 0.40], [xb, y1 - 0.02, 0.52]),
            red,
        ));
        parts.push(Part::new(
            "red sofa cushion",
            Solid::cuboid([xa, y0 + 0.2, 0.52], [xb, y0 + 0.34, 0.82]),
            red,
        ));
    }

    // The window over the sofa, its sill and the candles on it.
    let window_top = rng.range(1.9, 2.2);
    room.back.patches.push(Patch {
        name: Some("window".into()),
        lo_m: [sofa_x0 + 0.1, 1.08],
        hi_m: [sofa_x1 - 0.1, window_top],
        bgr: jitter(&mut rng, [230.0, 215.0, 195.0], 8.0),
    });
    let sill_d = rng.range(0.2, 0.3);
    parts.push(Part::new(
        "window sill",
        Solid::cuboid([sofa_x0, y0, 1.0], [sofa_x1, y0 + sill_d, 1.05]),
        jitter(&mut rng, [215.0, 220.0, 222.0], 6.0),
    ));
    let candles = 3 + rng.below(3) as usize;
    let mut x = sofa_x0 + rng.range(0.1, 0.3);
    for _ in 0..candles {
        if x > sofa_x1 - 0.08 {
            break;
        }
        let radius_m = rng.range(0.015, 0.02);
        let height_m = rng.range(0.10, 0.15);
        let y = y0 + sill_d * rng.range(0.45, 0.75);
        let red = some_red(&mut rng);
        parts.push(Part::new(
            "red candle",
            Solid::upright_cylinder([x, y, 1.05], radius_m, height_m),
            red,
        ));
        x += rng.range(0.08, 0.22);
    }

    // The side table with the lamp: a red ceramic base, 2-3 balls wide.
    let tx = table_x + table_w / 2.0;
    let ty = y0 + 0.25;
    let wood = jitter(&mut rng, [50.0, 90.0, 140.0], 10.0);
    parts.push(Part::new(
        "side table",
        Solid::cuboid(
            [table_x, y0 + 0.05, 0.5],
            [table_x + table_w, y0 + 0.45, 0.54],
        ),
        wood,
    ));
    parts.push(Part::new(
        "side table",
        Solid::upright_cylinder([tx, ty, 0.0], 0.04, 0.5),
        wood,
    ));
    let base_r = rng.range(0.07, 0.11);
    let base_red = some_red(&mut rng);
    parts.push(Part::new(
        "red lamp base",
        Solid::Sphere {
            centre_m: Vector3::new(tx, ty, 0.54 + base_r),
            radius_m: base_r,
        },
        base_red,
    ));
    let neck_z = 0.54 + 2.0 * base_r;
    parts.push(Part::new(
        "lamp",
        Solid::upright_cylinder([tx, ty, neck_z - 0.01], 0.012, 0.2),
        [60.0, 150.0, 190.0],
    ));
    let shade_r = rng.range(0.14, 0.19);
    parts.push(Part::new(
        "lampshade",
        Solid::upright_cylinder([tx, ty, neck_z + 0.12], shade_r, 0.26),
        jitter(&mut rng, [190.0, 225.0, 240.0], 8.0),
    ));

    // A bin at the end of the row, another beside the guest at the edge
    // of the view.
    let bin_h = rng.range(0.25, 0.40);
    let red = some_red(&mut rng);
    parts.push(Part::new(
        "red bin",
        Solid::upright_cylinder([bin_x + bin_r, y0 + bin_r + 0.05, 0.0], bin_r, bin_h),
        red,
    ));
    let (r2, h2) = (rng.range(0.10, 0.15), rng.range(0.25, 0.40));
    let (x2, y2) = (rng.range(2.9, 3.05), rng.range(-0.3, -0.1));
    let red = some_red(&mut rng);
    parts.push(Part::new(
        "red bin",
        Solid::upright_cylinder([x2, y2, 0.0], r2, h2),
        red,
    ));

    // A chair between the camera and the flight, its back to the camera,
    // a red-and-white striped sweater over it (the camera sees its upper
    // part above the bottom of the image).
    let (cx, cy) = (rng.range(0.7, 1.9), rng.range(0.4, 0.55));
    let chair = jitter(&mut rng, [40.0, 60.0, 90.0], 8.0);
    parts.push(Part::new(
        "chair",
        Solid::cuboid([cx - 0.22, cy - 0.2, 0.43], [cx + 0.22, cy + 0.2, 0.46]),
        chair,
    ));
    parts.push(Part::new(
        "chair",
        Solid::cuboid([cx - 0.22, cy + 0.17, 0.46], [cx + 0.22, cy + 0.2, 0.92]),
        chair,
    ));
    for (dx, dy) in [(-0.2, -0.18), (0.2, -0.18), (-0.2, 0.18), (0.2, 0.18)] {
        parts.push(Part::new(
            "chair",
            Solid::cuboid(
                [cx + dx - 0.015, cy + dy - 0.015, 0.0],
                [cx + dx + 0.015, cy + dy + 0.015, 0.43],
            ),
            chair,
        ));
    }
    let stripes = Paint::Bands {
        a: some_red(&mut rng),
        b: jitter(&mut rng, WHITE, 6.0),
        origin_m: Vector3::new(cx, cy, rng.range(0.0, 0.1)),
        axis: Vector3::z(),
        width_m: rng.range(0.035, 0.06),
    };
    let sweater = |solid: Solid| Part {
        name: "red-striped sweater".into(),
        solid,
        paint: stripes,
    };
    parts.push(sweater(Solid::cuboid(
        [cx - 0.21, cy + 0.12, 0.6],
        [cx + 0.21, cy + 0.25, 0.95],
    )));
    parts.push(sweater(Solid::cuboid(
        [cx - 0.2, cy - 0.15, 0.46],
        [cx + 0.2, cy + 0.12, 0.5],
    )));
    for side in [-1.0, 1.0] {
        parts.push(sweater(Solid::Capsule {
            a_m: Vector3::new(cx + 0.17 * side, cy + 0.27, 0.9),
            b_m: Vector3::new(cx + 0.2 * side, cy + 0.28, 0.55),
            radius_m: 0.035,
        }));
    }

    Scene {
        name: SceneName::LivingRoom,
        room,
        parts,
        walkers: Vec::new(),
    }
}

/// A hall with a reddish wall and a red runner along the floor, a bench
/// and a pillar, and one to three people walking through 2-5 m from the
/// camera: the first in red, one carrying a red bag or bin.
fn hall(seed: u64) -> Scene {
    let mut rng = RandomStream::new(seed, "scene hall");
    let back_y = rng.range(-2.8, -2.5);
    let brick = jitter(&mut rng, [55.0, 65.0, 150.0], 10.0);
    let stone = jitter(&mut rng, [120.0, 125.0, 130.0], 8.0);
    let mut room = room(back_y, brick, stone, 3.2);
    room.back.name = Some("reddish wall".into());
    room.left.at_m = -2.6;
    room.right.at_m = 5.6;
    // The runner's near part lies inside the depth window.
    room.floor.patches.push(Patch {
        name: Some("red floor runner".into()),
        lo_m: [-2.6, rng.range(-1.4, -1.1)],
        hi_m: [5.6, rng.range(-0.6, -0.35)],
        bgr: jitter(&mut rng, [50.0, 50.0, 140.0], 10.0),
    });
    let bench_x = rng.range(-0.5, 1.5);
    let pillar_x = rng.range(3.4, 4.2);
    let parts = vec![
        Part::new(
            "bench",
            Solid::cuboid([bench_x, back_y, 0.0], [bench_x + 1.4, back_y + 0.4, 0.45]),
            jitter(&mut rng, [50.0, 90.0, 130.0], 10.0),
        ),
        Part::new(
            "pillar",
            Solid::upright_cylinder([pillar_x, back_y + 0.25, 0.0], 0.2, 3.2),
            jitter(&mut rng, [170.0, 172.0, 175.0], 6.0),
        ),
    ];

    // Lanes: in front of the flight (2.0-2.2 m from the camera), just
    // behind the figure and the guest (3.2-3.7 m, inside the depth window
    // in part), and farther back (4.2-4.5 m).
    let lanes = [(0.55, 0.75), (-0.95, -0.45), (-1.75, -1.45)];
    let n = 1 + rng.below(3) as usize;
    let carrier = n.min(2) - 1;
    let mut names = Vec::new();
    let mut tops = Vec::new();
    for w in 0..n {
        let red = w == 0 || (w == 2 && rng.chance(0.5));
        let (colour, bgr) = if red {
            ("red", some_red(&mut rng))
        } else {
            let (name, bgr) = pick(&mut rng, &OTHER_TOPS);
            (name, jitter(&mut rng, bgr, 8.0))
        };
        names.push(format!("walker in {colour}"));
        tops.push(Clothing::Plain(bgr));
    }
    unique(&mut names);
    let mut walkers = Vec::new();
    for (w, (name, top)) in names.into_iter().zip(tops).enumerate() {
        let carries = (w == carrier).then(|| {
            let kind = if rng.chance(0.5) {
                CarriedKind::Bag
            } else {
                CarriedKind::Bin
            };
            Carried {
                name: match kind {
                    CarriedKind::Bag => "red bag (carried)",
                    CarriedKind::Bin => "red bin (carried)",
                }
                .into(),
                kind,
                bgr: some_red(&mut rng),
            }
        });
        walkers.push(walker(
            &mut rng,
            seed,
            format!("scene hall walker {w}"),
            name,
            top,
            carries,
            lanes_of(&lanes, w, n),
            (-2.3, 5.3),
        ));
    }
    Scene {
        name: SceneName::Hall,
        room,
        parts,
        walkers,
    }
}

/// A workshop: a panel in a ball colour on legs behind the figure, a
/// workbench with tools in the balls' colours, a red extinguisher and a
/// blue bucket on the floor, a yellow line on it; a person in a
/// red-and-white striped sweater walking through, sometimes a second in
/// a ball colour.
fn workshop(seed: u64) -> Scene {
    let mut rng = RandomStream::new(seed, "scene workshop");
    let back_y = rng.range(-1.75, -1.6);
    let concrete = jitter(&mut rng, [150.0, 150.0, 145.0], 8.0);
    let floor = jitter(&mut rng, [110.0, 115.0, 115.0], 8.0);
    let mut room = room(back_y, concrete, floor, 3.5);
    room.left.at_m = -2.0;
    room.right.at_m = 5.0;
    let line_y = rng.range(-0.8, -0.55);
    room.floor.patches.push(Patch {
        name: Some("yellow floor marking".into()),
        lo_m: [-2.0, line_y],
        hi_m: [5.0, line_y + 0.05],
        bgr: jitter(&mut rng, [30.0, 190.0, 215.0], 8.0),
    });
    let mut parts = Vec::new();

    // The panel on legs, inside the depth window, behind the figure.
    let (panel_name, panel_bgr) = if rng.chance(0.5) {
        ("green wall panel", [40.0, 160.0, 50.0])
    } else {
        ("yellow wall panel", [30.0, 190.0, 215.0])
    };
    let panel_bgr = jitter(&mut rng, panel_bgr, 10.0);
    let px0 = rng.range(-0.3, 0.1);
    let px1 = px0 + rng.range(0.9, 1.2);
    let py = rng.range(-0.6, -0.5);
    let pz0 = rng.range(0.8, 1.0);
    let pz1 = pz0 + rng.range(0.8, 1.0);
    parts.push(Part::new(
        panel_name,
        Solid::cuboid([px0, py - 0.01, pz0], [px1, py + 0.01, pz1]),
        panel_bgr,
    ));
    for x in [px0 + 0.03, px1 - 0.03] {
        parts.push(Part::new(
            "panel stand",
            Solid::cuboid([x - 0.02, py - 0.02, 0.0], [x + 0.02, py + 0.02, pz0]),
            [90.0, 90.0, 95.0],
        ));
    }

    // The workbench between the figure and the guest, its tools on top.
    let bx0 = (px1 + 0.1).max(1.3) + rng.range(0.0, 0.1);
    let bx1 = (bx0 + rng.range(0.8, 1.0)).min(2.4);
    let (by0, by1, top_z) = (-0.75, -0.3, 0.9);
    let wood = jitter(&mut rng, [60.0, 110.0, 150.0], 10.0);
    parts.push(Part::new(
        "workbench",
        Solid::cuboid([bx0, by0, top_z - 0.04], [bx1, by1, top_z]),
        wood,
    ));
    for (x, y) in [(bx0, by0), (bx1, by0), (bx0, by1), (bx1, by1)] {
        let (x, y) = (
            x.clamp(bx0 + 0.03, bx1 - 0.03),
            y.clamp(by0 + 0.03, by1 - 0.03),
        );
        parts.push(Part::new(
            "workbench",
            Solid::cuboid(
                [x - 0.025, y - 0.025, 0.0],
                [x + 0.025, y + 0.025, top_z - 0.04],
            ),
            wood,
        ));
    }
    // Tools along the bench in a drawn order, each of a drawn size.
    let mut order: Vec<usize> = (0..5).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.below(i as u64 + 1) as usize);
    }
    let mut x = bx0 + rng.range(0.03, 0.1);
    for tool in order {
        let y = rng.range(by0 + 0.12, by1 - 0.12);
        let width = match tool {
            // A roll of yellow tape, lying flat.
            0 => {
                let r = rng.range(0.05, 0.06);
                parts.push(Part::new(
                    "yellow tape roll",
                    Solid::upright_cylinder([x + r, y, top_z], r, 0.05),
                    jitter(&mut rng, [30.0, 200.0, 220.0], 8.0),
                ));
                2.0 * r
            }
            // A green bottle, about a ball wide.
            1 => {
                let r = rng.range(0.033, 0.04);
                let h = rng.range(0.18, 0.22);
                let green = jitter(&mut rng, [40.0, 170.0, 40.0], 10.0);
                parts.push(Part::new(
                    "green bottle",
                    Solid::upright_cylinder([x + r, y, top_z], r, h),
                    green,
                ));
                parts.push(Part::new(
                    "green bottle",
                    Solid::upright_cylinder([x + r, y, top_z + h], 0.013, 0.08),
                    green,
                ));
                2.0 * r
            }
            // A red can.
            2 => {
                let r = 0.033;
                let red = some_red(&mut rng);
                parts.push(Part::new(
                    "red can",
                    Solid::upright_cylinder([x + r, y, top_z], r, 0.115),
                    red,
                ));
                2.0 * r
            }
            // A yellow hard hat, its dome above the bench.
            3 => {
                let r = rng.range(0.1, 0.12);
                parts.push(Part::new(
                    "yellow hard hat",
                    Solid::Sphere {
                        centre_m: Vector3::new(x + r, y, top_z),
                        radius_m: r,
                    },
                    jitter(&mut rng, [30.0, 200.0, 220.0], 8.0),
                ));
                2.0 * r
            }
            // A green toolbox.
            _ => {
                let (w, d, h) = (rng.range(0.35, 0.45), 0.2, rng.range(0.15, 0.2));
                parts.push(Part::new(
                    "green toolbox",
                    Solid::cuboid([x, y - d / 2.0, top_z], [x + w, y + d / 2.0, top_z + h]),
                    jitter(&mut rng, [40.0, 150.0, 50.0], 10.0),
                ));
                w
            }
        };
        x += width + rng.range(0.03, 0.12);
        if x > bx1 - 0.05 {
            break;
        }
    }
    // On the floor: the extinguisher in front of the bench, a bucket
    // under the panel.
    let red = some_red(&mut rng);
    parts.push(Part::new(
        "red fire extinguisher",
        Solid::upright_cylinder(
            [bx0 + rng.range(0.1, 0.4), by1 + 0.11, 0.0],
            rng.range(0.075, 0.09),
            rng.range(0.5, 0.6),
        ),
        red,
    ));
    parts.push(Part::new(
        "blue bucket",
        Solid::upright_cylinder(
            [rng.range(px0 + 0.2, px1 - 0.2), -0.35, 0.0],
            0.14,
            rng.range(0.25, 0.3),
        ),
        jitter(&mut rng, [200.0, 90.0, 30.0], 10.0),
    ));

    // In front of the flight, or behind the bench and the panel.
    let lanes = [(0.55, 0.75), (-1.3, -1.1)];
    let n = 1 + rng.below(2) as usize;
    let mut walkers = Vec::new();
    let stripes = Clothing::Striped {
        a: some_red(&mut rng),
        b: jitter(&mut rng, WHITE, 6.0),
        band_m: rng.range(0.04, 0.07),
    };
    walkers.push(walker(
        &mut rng,
        seed,
        "scene workshop walker 0".into(),
        "walker in a red-striped sweater".into(),
        stripes,
        None,
        lanes_of(&lanes, 0, n),
        (-1.7, 4.7),
    ));
    if n == 2 {
        let (colour, bgr) = if rng.chance(0.5) {
            ("yellow", [30.0, 200.0, 220.0])
        } else {
            ("green", [40.0, 160.0, 40.0])
        };
        let top = Clothing::Plain(jitter(&mut rng, bgr, 10.0));
        walkers.push(walker(
            &mut rng,
            seed,
            "scene workshop walker 1".into(),
            format!("walker in {colour}"),
            top,
            None,
            lanes_of(&lanes, 1, n),
            (-1.7, 4.7),
        ));
    }
    Scene {
        name: SceneName::Workshop,
        room,
        parts,
        walkers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_reads_back_and_an_unknown_one_lists_them() {
        for s in SceneName::ALL {
            assert_eq!(s.as_str().parse::<SceneName>(), Ok(s));
        }
        let e = "kitchen".parse::<SceneName>().unwrap_err();
        assert!(e.contains("studio, living_room, hall, workshop"), "{e}");
    }

    #[test]
    fn scenes_vary_with_the_seed_and_the_studio_does_not() {
        assert_eq!(
            Scene::build(SceneName::Studio, 1),
            Scene::build(SceneName::Studio, 2)
        );
        for s in [SceneName::LivingRoom, SceneName::Hall, SceneName::Workshop] {
            assert_eq!(Scene::build(s, 3), Scene::build(s, 3));
            assert_ne!(Scene::build(s, 3), Scene::build(s, 4), "{s}");
        }
    }

    #[test]
    fn walkers_cross_at_walking_speed_and_leave_the_room_between_crossings() {
        for seed in 1..6 {
            let scene = Scene::build(SceneName::Hall, seed);
            assert!((1..=3).contains(&scene.walkers.len()));
            let mut inside = 0;
            let n = 6000;
            for k in 0..n {
                let t = k as f64 * 0.01;
                for p in scene.people_at(t) {
                    inside += 1;
                    let v = p.vel_mps.norm();
                    assert!((0.8..=1.5).contains(&v), "{v}");
                    assert!(p.head_m.z > 1.3 && p.head_m.z < 1.9, "{:?}", p.head_m);
                }
            }
            // Each walker is out of the room part of the time.
            assert!(inside > 0 && inside < n * scene.walkers.len(), "{inside}");
        }
    }

    #[test]
    fn the_head_and_the_feet_of_a_walker_fit_their_height() {
        let scene = Scene::build(SceneName::Workshop, 2);
        let w = &scene.walkers[0];
        let p = (0..4000)
            .find_map(|k| w.at(0, k as f64 * 0.05))
            .expect("the walker crosses within 200 s");
        let body = w.body(&p);
        // Every leg reaches the floor, nothing goes below it.
        for part in &body {
            if let Solid::Capsule { b_m, radius_m, .. } = part.solid {
                assert!(b_m.z - radius_m > -0.02, "{part:?}");
            }
        }
        let top = p.head_m.z + w.head_radius_m;
        assert!((top - w.height_m).abs() < 0.07, "{top} {}", w.height_m);
    }

    #[test]
    fn distances_to_solids_are_measured_from_their_surface() {
        let p = Vector3::new(0.0, 0.0, 0.0);
        let c = Solid::upright_cylinder([0.0, 0.0, 0.1], 0.05, 0.2);
        assert!((c.distance_m(&p) - 0.1).abs() < 1e-12);
        assert!((c.distance_m(&Vector3::new(0.15, 0.0, 0.2)) - 0.1).abs() < 1e-12);
        let b = Solid::cuboid([-0.1, -0.1, 0.2], [0.1, 0.1, 0.4]);
        assert!((b.distance_m(&p) - 0.2).abs() < 1e-12);
        assert!(b.distance_m(&Vector3::new(0.0, 0.0, 0.3)) < 0.0);
    }
}
