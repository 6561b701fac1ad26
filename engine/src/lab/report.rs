//! Per-throw records built from the world's events (ground truth).
//!
//! [`ThrowLog`] follows each thrown ball from release to where it ends (in
//! the figure's hand, on the floor, with the guest) and yields one
//! [`ThrowRecord`] per throw: the rows of `skyshow sim` and the ground truth
//! the experiments score against.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::Serialize;

use crate::sim::ball::fly_to_height;
use crate::sim::hand::ContactEvent;
use crate::sim::scenes::Scene;
use crate::sim::world::WorldEvent;

/// A point on a horizontal plane, at a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanePoint {
    pub t_s: f64,
    pub x_m: f64,
    pub y_m: f64,
}

/// What became of a thrown ball at the figure's hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HandOutcome {
    /// Never touched the hand.
    Missed,
    /// Hit the hand and flew off.
    Bounced,
    /// Landed in the palm but was not trapped.
    Dropped,
    /// Trapped by the fingers.
    Held,
}

/// One throw, from release to rest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThrowRecord {
    pub throw: usize,
    pub color: String,
    pub profile: String,
    pub t_release_s: f64,
    pub release_m: [f64; 3],
    pub release_mps: [f64; 3],
    /// This ball's drag coefficient.
    pub drag_coefficient: f64,
    /// From release to crossing the catching plane while falling (the
    /// ball's own flight, as if nothing were in the way).
    pub flight_time_s: Option<f64>,
    /// Where the thrower meant it to cross the plane.
    pub intended: PlanePoint,
    /// Where and when its own flight crosses the catching plane.
    pub plane: Option<PlanePoint>,
    /// Where it first touched the floor (None if held or caught).
    pub landing: Option<PlanePoint>,
    pub hand: HandOutcome,
}

/// A ball the figure threw back, from leaving its hand to where it ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ThrowBack {
    pub t_s: f64,
    pub release_m: [f64; 3],
    pub release_mps: [f64; 3],
    /// Caught by the guest.
    pub guest_caught: bool,
    /// Its speed as it reached the guest's hands, if caught.
    pub caught_speed_mps: Option<f64>,
    /// Where it first touched the floor, if the guest did not catch it.
    pub landing: Option<PlanePoint>,
}

/// Follows throws through the world's events.
#[derive(Debug)]
pub struct ThrowLog {
    plane_z_m: f64,
    open: BTreeMap<usize, ThrowRecord>,
    done: Vec<ThrowRecord>,
    /// The figure's throws still in the air, by ball.
    backs_open: BTreeMap<usize, ThrowBack>,
    /// The figure's throws that ended, in order.
    pub throw_backs: Vec<ThrowBack>,
    /// Open throws whose ball lies in the open palm, untrapped: since when
    /// (world time, seconds), by ball.
    in_palm_since_s: BTreeMap<usize, f64>,
}

/// A thrown ball lying this long in the open palm, the fingers never
/// closing on it, has come to rest there: its throw ends as dropped.
pub const PALM_SETTLE_S: f64 = 2.0;

impl ThrowLog {
    /// `plane` in each record is where the ball's own flight (drag
    /// included, nothing in the way) crosses `plane_z_m`.
    pub fn new(plane_z_m: f64) -> Self {
        ThrowLog {
            plane_z_m,
            open: BTreeMap::new(),
            done: Vec::new(),
            backs_open: BTreeMap::new(),
            throw_backs: Vec::new(),
            in_palm_since_s: BTreeMap::new(),
        }
    }

    /// Feeds events in the order they happened, up to the world's time
    /// `world_t_s`, and ends the throws whose ball has lain in the open
    /// palm for [`PALM_SETTLE_S`] by then.
    pub fn observe(&mut self, events: &[WorldEvent], world_t_s: f64) {
        for e in events {
            match e {
                WorldEvent::Released { ball, t_s, plan } => {
                    let p = &plan.release;
                    let crossing = fly_to_height(&plan.ball, p, self.plane_z_m, 0.001, 5.0);
                    self.open.insert(
                        *ball,
                        ThrowRecord {
                            throw: plan.index,
                            color: plan.color.clone(),
                            profile: plan.profile.to_string(),
                            t_release_s: *t_s,
                            release_m: [p.pos_m.x, p.pos_m.y, p.pos_m.z],
                            release_mps: [p.vel_mps.x, p.vel_mps.y, p.vel_mps.z],
                            drag_coefficient: plan.ball.drag_coefficient,
                            flight_time_s: crossing.map(|c| c.t_s),
                            intended: PlanePoint {
                                t_s: plan.t_release_s + plan.intended_flight_s,
                                x_m: plan.intended_m.x,
                                y_m: plan.intended_m.y,
                            },
                            plane: crossing.map(|c| PlanePoint {
                                t_s: t_s + c.t_s,
                                x_m: c.pos_m.x,
                                y_m: c.pos_m.y,
                            }),
                            landing: None,
                            hand: HandOutcome::Missed,
                        },
                    );
                }
                WorldEvent::ThrownBack {
                    ball,
                    t_s,
                    pos_m,
                    vel_mps,
                } => {
                    // Out of the palm: thrown, not lying there.
                    self.in_palm_since_s.remove(ball);
                    self.backs_open.insert(
                        *ball,
                        ThrowBack {
                            t_s: *t_s,
                            release_m: [pos_m.x, pos_m.y, pos_m.z],
                            release_mps: [vel_mps.x, vel_mps.y, vel_mps.z],
                            guest_caught: false,
                            caught_speed_mps: None,
                            landing: None,
                        },
                    );
                }
                WorldEvent::Hand { ball, event, t_s } => {
                    if *event == ContactEvent::Landed {
                        self.in_palm_since_s.insert(*ball, *t_s);
                    } else {
                        self.in_palm_since_s.remove(ball);
                    }
                    if let Some(r) = self.open.get_mut(ball) {
                        r.hand = match (r.hand, event) {
                            (_, ContactEvent::Gripped) => HandOutcome::Held,
                            (HandOutcome::Held, _) => HandOutcome::Held,
                            (_, ContactEvent::Landed) | (_, ContactEvent::PoppedOut) => {
                                HandOutcome::Dropped
                            }
                            (HandOutcome::Missed, ContactEvent::Bounced) => HandOutcome::Bounced,
                            (h, _) => h,
                        };
                        if r.hand == HandOutcome::Held
                            && let Some(r) = self.open.remove(ball)
                        {
                            self.done.push(r);
                        }
                    }
                }
                WorldEvent::Landed { ball, t_s, pos_m } => {
                    self.in_palm_since_s.remove(ball);
                    if let Some(mut b) = self.backs_open.remove(ball) {
                        b.landing = Some(PlanePoint {
                            t_s: *t_s,
                            x_m: pos_m.x,
                            y_m: pos_m.y,
                        });
                        self.throw_backs.push(b);
                    }
                    if let Some(mut r) = self.open.remove(ball) {
                        r.landing = Some(PlanePoint {
                            t_s: *t_s,
                            x_m: pos_m.x,
                            y_m: pos_m.y,
                        });
                        self.done.push(r);
                    }
                }
                WorldEvent::GuestCaught {
                    ball, speed_mps, ..
                } => {
                    if let Some(mut b) = self.backs_open.remove(ball) {
                        b.guest_caught = true;
                        b.caught_speed_mps = Some(*speed_mps);
                        self.throw_backs.push(b);
                    }
                }
                WorldEvent::CrossedPlane { .. } => {}
            }
        }
        self.settle(world_t_s);
    }

    /// Ends the throws whose ball has lain in the open palm for
    /// [`PALM_SETTLE_S`] by `world_t_s` (nothing else would end them: a
    /// throw ends on a grip or on the floor).
    fn settle(&mut self, world_t_s: f64) {
        let settled: Vec<usize> = self
            .in_palm_since_s
            .iter()
            .filter(|&(_, &since_s)| world_t_s - since_s >= PALM_SETTLE_S)
            .map(|(&ball, _)| ball)
            .collect();
        for ball in settled {
            self.in_palm_since_s.remove(&ball);
            if let Some(r) = self.open.remove(&ball) {
                self.done.push(r);
            }
        }
    }

    /// Records completed since the last call, in completion order.
    pub fn take_done(&mut self) -> Vec<ThrowRecord> {
        std::mem::take(&mut self.done)
    }

    /// Every record still open (the run ended before the ball came down).
    pub fn take_open(&mut self) -> Vec<ThrowRecord> {
        std::mem::take(&mut self.open).into_values().collect()
    }
}

/// Detections against ground truth: how many visible balls in flight were
/// found, how far off, and how many detections had no ball behind them.
#[derive(Debug, Clone)]
pub struct PerceptionScore {
    camera: crate::perception::CameraModel,
    depth_window_m: (f64, f64),
    pub frames: u64,
    /// One per sighting of a ball in flight, at least half visible, inside
    /// the depth window: (distance from the camera, error if detected
    /// within 10 cm).
    pub sightings: Vec<(f64, Option<f64>)>,
    /// Detections with no ball of their colour within 10 cm.
    pub false_detections: u64,
    /// Frames with at least one such detection.
    pub false_frames: u64,
    /// False detections by what lay there ([`false_detection_source`]).
    pub false_by_source: BTreeMap<String, u64>,
    /// Sightings in the first [`FIRST_FRAMES`] frames after a ball left
    /// the thrower's hand, and how many of them were detected.
    pub first_frames: (u64, u64),
    /// Frames each ball has been out of the thrower's hand (by ball id).
    since_release: BTreeMap<usize, u32>,
    /// The room, whose things (and walkers) false detections are put down
    /// to.
    scene: Arc<Scene>,
}

/// The frames after release that [`PerceptionScore::first_frames`] counts.
pub const FIRST_FRAMES: u32 = 3;

/// What a false detection at `pos_m` of `color` most likely saw in the
/// studio ([`false_detection_source_in`]).
pub fn false_detection_source(
    truth: &crate::sim::world::WorldSnapshot,
    camera_m: &nalgebra::Vector3<f64>,
    color: &str,
    pos_m: &nalgebra::Vector3<f64>,
) -> String {
    false_detection_source_in(&Scene::studio(), truth, camera_m, color, pos_m)
}

/// What a false detection at `pos_m` of `color` most likely saw in
/// `scene`: the named thing whose surface is nearest, if within 10 cm (a
/// piece of furniture or clutter, a walker's body or what they carry, a
/// patch of wall or floor), a ball of another colour within 10 cm, its own
/// ball on the same line of sight from the camera (within 5 cm of it: a
/// wrong depth), its own ball 10-30 cm off, or something else in view.
pub fn false_detection_source_in(
    scene: &Scene,
    truth: &crate::sim::world::WorldSnapshot,
    camera_m: &nalgebra::Vector3<f64>,
    color: &str,
    pos_m: &nalgebra::Vector3<f64>,
) -> String {
    if let Some((_, name)) = scene
        .nearest_named(&truth.people, pos_m)
        .filter(|(d, _)| *d < MATCH_M)
    {
        return name;
    }
    let near = |b: &&crate::sim::world::BallTruth| (b.pos_m - pos_m).norm();
    if let Some(b) = truth
        .balls
        .iter()
        .filter(|b| b.color != color && near(b) < MATCH_M)
        .min_by(|a, b| near(a).total_cmp(&near(b)))
    {
        return format!("{} ball", b.color);
    }
    // Its own ball on the same line of sight: the right pixels, a wrong
    // depth (mixed with what lies behind or in front of it).
    let ray = (pos_m - camera_m).normalize();
    let off_ray = |b: &crate::sim::world::BallTruth| {
        let v = b.pos_m - camera_m;
        (v - ray * v.dot(&ray)).norm()
    };
    if truth
        .balls
        .iter()
        .any(|b| b.color == color && off_ray(b) < 0.5 * MATCH_M)
    {
        return "its ball, at a wrong depth".to_string();
    }
    if truth
        .balls
        .iter()
        .any(|b| b.color == color && near(&b) < 3.0 * MATCH_M)
    {
        return "its ball, 10-30 cm off".to_string();
    }
    "something else".to_string()
}

/// A detection this far from every true ball of its colour is false.
const MATCH_M: f64 = 0.10;

impl PerceptionScore {
    /// Scores against `camera`'s view and the pipeline's depth window, in
    /// the studio.
    pub fn new(
        camera: crate::perception::CameraModel,
        config: &crate::perception::PerceptionConfig,
    ) -> Self {
        Self::in_scene(camera, config, Arc::new(Scene::studio()))
    }

    /// Scores in `scene`, whose things and walkers false detections are
    /// put down to.
    pub fn in_scene(
        camera: crate::perception::CameraModel,
        config: &crate::perception::PerceptionConfig,
        scene: Arc<Scene>,
    ) -> Self {
        PerceptionScore {
            camera,
            depth_window_m: (config.depth_near_m, config.depth_far_m),
            frames: 0,
            sightings: Vec::new(),
            false_detections: 0,
            false_frames: 0,
            false_by_source: BTreeMap::new(),
            first_frames: (0, 0),
            since_release: BTreeMap::new(),
            scene,
        }
    }

    /// Scores one frame's detections against its truth (`visible`: per
    /// ball of `truth`, the fraction the camera could see).
    pub fn observe(
        &mut self,
        truth: &crate::sim::world::WorldSnapshot,
        visible: &[f64],
        found: &[crate::perception::BallDetection],
    ) {
        self.frames += 1;
        let (near, far) = self.depth_window_m;
        for (k, b) in truth.balls.iter().enumerate() {
            // Counted only for balls seen leaving the thrower's hand.
            let frames_out = if b.in_guest_hand {
                self.since_release.insert(b.id, 0);
                None
            } else {
                self.since_release.get_mut(&b.id).map(|n| {
                    *n += 1;
                    *n
                })
            };
            let Some((_, _, z)) = self.camera.project(&b.pos_m) else {
                continue;
            };
            let seen = visible.get(k).is_some_and(|&v| v >= 0.5);
            if b.in_figure_hand || b.in_guest_hand || !(near..=far).contains(&z) || !seen {
                continue;
            }
            let dist = (b.pos_m - self.camera.camera_to_world.translation.vector).norm();
            let err = found
                .iter()
                .find(|d| d.color == b.color)
                .map(|d| (d.pos_m - b.pos_m).norm())
                .filter(|&e| e < MATCH_M);
            if frames_out.is_some_and(|n| n <= FIRST_FRAMES) {
                self.first_frames.0 += 1;
                self.first_frames.1 += u64::from(err.is_some());
            }
            self.sightings.push((dist, err));
        }
        let false_found: Vec<_> = found
            .iter()
            .filter(|d| {
                !truth
                    .balls
                    .iter()
                    .any(|b| b.color == d.color && (d.pos_m - b.pos_m).norm() < MATCH_M)
            })
            .collect();
        for d in &false_found {
            *self
                .false_by_source
                .entry(false_detection_source_in(
                    &self.scene,
                    truth,
                    &self.camera.camera_to_world.translation.vector,
                    &d.color,
                    &d.pos_m,
                ))
                .or_default() += 1;
        }
        let false_here = false_found.len() as u64;
        self.false_detections += false_here;
        self.false_frames += u64::from(false_here > 0);
    }

    /// Sightings and detections of balls between `lo_m` and `hi_m` from the
    /// camera, and the sorted errors of the detections.
    pub fn in_range(&self, lo_m: f64, hi_m: f64) -> (usize, Vec<f64>) {
        let inside: Vec<_> = self
            .sightings
            .iter()
            .filter(|(d, _)| (lo_m..=hi_m).contains(d))
            .collect();
        let mut errors: Vec<f64> = inside.iter().filter_map(|(_, e)| *e).collect();
        errors.sort_by(f64::total_cmp);
        (inside.len(), errors)
    }

    /// One line for the console.
    pub fn summary(&self) -> String {
        let (n, errors) = self.in_range(0.0, f64::INFINITY);
        let median_cm = errors.get(errors.len() / 2).map_or(f64::NAN, |e| e * 100.0);
        format!(
            "perception: {} frames, {} of {} sightings of visible balls in flight detected, median error {:.1} cm, {} false detections",
            self.frames,
            errors.len(),
            n,
            median_cm,
            self.false_detections
        )
    }
}

/// The `p`-quantile of sorted values (NaN if empty).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}
