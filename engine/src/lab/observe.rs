//! Throws seen through the simulated camera: measurement streams for the
//! prediction experiment and the gravity calibration.
//!
//! [`observe_throws`] throws balls at the figure standing at rest (so every
//! ball flies freely through the catching plane), renders each camera frame
//! while a ball is in the air, runs the ball pipeline on it and returns one
//! [`Measurement`] per frame, with each throw's ground-truth record. It
//! steps the world directly (no control loop: the figure does not move).

use std::sync::Arc;

use nalgebra::Vector3;

use crate::clock::deadline_ns;
use crate::figure::Figure;
use crate::perception::{BallDetector, CameraModel, PerceptionConfig, PerceptionError};
use crate::rng::RandomStream;

use super::report::{ThrowLog, ThrowRecord};
use crate::sim::camera::SimCamera;
use crate::sim::conditions::{Conditions, RaySensor};
use crate::sim::driver::CameraTiming;
use crate::sim::thrower::Profile;
use crate::sim::{World, WorldConfig};

/// One camera frame's detection of the active ball.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    pub capture_s: f64,
    pub arrival_s: f64,
    pub z_m: Option<Vector3<f64>>,
}

/// The throws to watch and how they are seen.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    pub profile: Profile,
    pub throws: usize,
    /// Seconds between releases.
    pub interval_s: f64,
    pub seed: u64,
    pub conditions: Conditions,
    /// Measure with this instead of the camera and the ball pipeline.
    pub sensor: Option<RaySensor>,
}

impl Session {
    /// `throws` throws of `profile`, one every `interval_s`, in a kind world,
    /// seen by the camera.
    pub fn new(profile: Profile, throws: usize, interval_s: f64, seed: u64) -> Session {
        Session {
            profile,
            throws,
            interval_s,
            seed,
            conditions: Conditions::kind(),
            sensor: None,
        }
    }
}

/// The session's throws seen by `camera` (through the ball pipeline) or by
/// its ray sensor: one measurement per camera frame, and each throw's
/// ground truth.
pub fn observe_throws(
    figure: &Arc<Figure>,
    perception: PerceptionConfig,
    camera: CameraModel,
    session: &Session,
) -> Result<(Vec<Measurement>, Vec<ThrowRecord>), PerceptionError> {
    let profile = session.profile;
    let mut wc =
        WorldConfig::new(figure, session.seed, profile).with_conditions(session.conditions.clone());
    wc.max_throws = Some(session.throws);
    wc.throw_interval_s = session.interval_s;
    let mut log = ThrowLog::new(wc.plane_z_m);
    let mut world = World::new(figure.clone(), wc);
    world.command(&figure.rest_pose());
    let timing = CameraTiming::default();
    let mut sim_camera = SimCamera::for_world(camera.clone(), &world);
    let mut sensor_rng = RandomStream::new(session.seed, "ray sensor");
    let mut detector = BallDetector::new(perception, camera)?;
    let colors = vec![match profile {
        Profile::Juggler => crate::sim::thrower::Thrower::JUGGLING_COLORS[0].to_string(),
        _ => "red".to_string(),
    }];
    let mut out = Vec::new();
    let mut records = Vec::new();
    let mut k = 0u64;
    while !(world.finished() && k > 0) {
        let t_ns = timing.phase_ns + deadline_ns(k, timing.rate_hz);
        world.advance_to(t_ns);
        log.observe(&world.drain_events(), t_ns as f64 * 1e-9);
        records.extend(log.take_done());
        let snap = world.snapshot();
        // Frames with nothing in the air are not worth rendering.
        let in_air = |b: &&crate::sim::world::BallTruth| b.pos_m.z > 0.2 && b.vel_mps.norm() > 0.3;
        let z_m = match &session.sensor {
            Some(sensor) => snap
                .balls
                .iter()
                .filter(in_air)
                .find(|b| colors.contains(&b.color))
                .map(|b| sensor.measure(&mut sensor_rng, &b.pos_m)),
            None if snap.balls.iter().any(|b| in_air(&b)) => {
                let r = sim_camera.render(&snap, figure);
                detector.detect(&r.frame, &colors)?.first().map(|d| d.pos_m)
            }
            None => {
                detector.reset();
                None
            }
        };
        out.push(Measurement {
            capture_s: t_ns as f64 * 1e-9,
            arrival_s: (t_ns + timing.latency_ns) as f64 * 1e-9,
            z_m,
        });
        k += 1;
    }
    records.extend(log.take_open());
    records.sort_by_key(|r| r.throw);
    Ok((out, records))
}

/// Splits measurements into the flights the throw tracker segments (each
/// throw's detections from its start to its end).
pub fn segment_flights(
    measurements: &[Measurement],
    plane_z_m: f64,
) -> Vec<Vec<(f64, Vector3<f64>)>> {
    use crate::prediction::{
        BallisticConfig, EstimatorKind, ThrowEvent, ThrowTracker, TrackerConfig,
    };
    let mut tracker = ThrowTracker::new(
        TrackerConfig::new(plane_z_m),
        EstimatorKind::Paper.build(BallisticConfig::default()),
    );
    let mut flights: Vec<Vec<(f64, Vector3<f64>)>> = Vec::new();
    let mut recent: Vec<(f64, Vector3<f64>)> = Vec::new();
    for m in measurements {
        if let Some(z) = m.z_m {
            recent.push((m.capture_s, z));
            if recent.len() > 3 {
                recent.remove(0);
            }
        }
        let o = tracker.step(m.capture_s, m.z_m);
        match o.event {
            Some(ThrowEvent::Started { .. }) => flights.push(recent.clone()),
            Some(ThrowEvent::Ended { .. }) => {}
            None if o.active => {
                if let (Some(z), Some(f)) = (m.z_m, flights.last_mut()) {
                    f.push((m.capture_s, z));
                }
            }
            None => {}
        }
    }
    flights
}
