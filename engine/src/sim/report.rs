//! Per-throw records built from the world's events (ground truth).
//!
//! [`ThrowLog`] follows each thrown ball from release to where it ends (in
//! the figure's hand, on the floor, with the guest) and yields one
//! [`ThrowRecord`] per throw: the rows of `skyshow sim` and the ground truth
//! the experiments score against.

use std::collections::BTreeMap;

use serde::Serialize;

use super::ball::{BallParams, fly_to_height};
use super::hand::ContactEvent;
use super::world::WorldEvent;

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

/// Follows throws through the world's events.
#[derive(Debug)]
pub struct ThrowLog {
    ball: BallParams,
    plane_z_m: f64,
    open: BTreeMap<usize, ThrowRecord>,
    done: Vec<ThrowRecord>,
}

impl ThrowLog {
    /// `plane` in each record is where the ball's own flight (drag
    /// included, nothing in the way) crosses `plane_z_m`.
    pub fn new(ball: BallParams, plane_z_m: f64) -> Self {
        ThrowLog {
            ball,
            plane_z_m,
            open: BTreeMap::new(),
            done: Vec::new(),
        }
    }

    /// Feeds events in the order they happened.
    pub fn observe(&mut self, events: &[WorldEvent]) {
        for e in events {
            match e {
                WorldEvent::Released { ball, t_s, plan } => {
                    let p = &plan.release;
                    let crossing = fly_to_height(&self.ball, p, self.plane_z_m, 0.001, 5.0);
                    self.open.insert(
                        *ball,
                        ThrowRecord {
                            throw: plan.index,
                            color: plan.color.clone(),
                            profile: plan.profile.to_string(),
                            t_release_s: *t_s,
                            release_m: [p.pos_m.x, p.pos_m.y, p.pos_m.z],
                            release_mps: [p.vel_mps.x, p.vel_mps.y, p.vel_mps.z],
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
                WorldEvent::Hand { ball, event, .. } => {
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
                    if let Some(mut r) = self.open.remove(ball) {
                        r.landing = Some(PlanePoint {
                            t_s: *t_s,
                            x_m: pos_m.x,
                            y_m: pos_m.y,
                        });
                        self.done.push(r);
                    }
                }
                WorldEvent::CrossedPlane { .. } | WorldEvent::GuestCaught { .. } => {}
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
    /// Sightings of balls in flight, at least half visible.
    pub balls_in_play: u64,
    pub detected: u64,
    pub false_detections: u64,
    pub errors_m: Vec<f64>,
}

impl PerceptionScore {
    /// Scores against `camera`'s view and the pipeline's depth window.
    pub fn new(
        camera: crate::perception::CameraModel,
        config: &crate::perception::PerceptionConfig,
    ) -> Self {
        PerceptionScore {
            camera,
            depth_window_m: (config.depth_near_m, config.depth_far_m),
            frames: 0,
            balls_in_play: 0,
            detected: 0,
            false_detections: 0,
            errors_m: Vec::new(),
        }
    }

    /// Scores one observation's detections against its truth.
    pub fn observe(&mut self, o: &super::driver::Observation) {
        self.frames += 1;
        // Balls in flight (not in a hand) that the camera could see at
        // least half of, inside the depth window.
        let (near, far) = self.depth_window_m;
        for (k, b) in o.truth.balls.iter().enumerate() {
            let in_window = self
                .camera
                .project(&b.pos_m)
                .is_some_and(|(_, _, z)| (near..=far).contains(&z));
            let seen = o.ball_visible.get(k).is_some_and(|&v| v >= 0.5);
            if b.in_figure_hand || b.in_guest_hand || !in_window || !seen {
                continue;
            }
            self.balls_in_play += 1;
            if let Some(d) = o.balls.iter().find(|d| d.color == b.color) {
                let err = (d.pos_m - b.pos_m).norm();
                if err < 0.10 {
                    self.detected += 1;
                    self.errors_m.push(err);
                }
            }
        }
        for d in &o.balls {
            let near_truth = o
                .truth
                .balls
                .iter()
                .any(|b| b.color == d.color && (d.pos_m - b.pos_m).norm() < 0.10);
            if !near_truth {
                self.false_detections += 1;
            }
        }
    }

    /// The median error in metres (NaN with no detection).
    pub fn median_error_m(&mut self) -> f64 {
        self.errors_m.sort_by(f64::total_cmp);
        self.errors_m
            .get(self.errors_m.len() / 2)
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// One line for the console.
    pub fn summary(&mut self) -> String {
        let median_cm = self.median_error_m() * 100.0;
        format!(
            "perception: {} frames, {} of {} sightings of visible balls in flight detected, median error {:.1} cm, {} false detections",
            self.frames, self.detected, self.balls_in_play, median_cm, self.false_detections
        )
    }
}
