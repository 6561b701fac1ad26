//! Prediction: where and when the ball crosses the catching plane.
//!
//! The paper (II-C) predicts the crossing of a horizontal catching plane
//! with a linear Kalman filter re-initialised for every throw. Two
//! [`Estimator`]s implement that: [`paper::PaperKalman`], the faithful
//! baseline, and [`ballistic::BallisticEkf`], skyshow's default (gravity
//! and the noise learnt across the session, a ball's own residual
//! acceleration, drag, the camera's noise shape, outlier gating,
//! capture-time stamps). [`ThrowTracker`] wraps either: it segments the stream of
//! detections into throws, asks the estimator for the crossing, freezes the
//! prediction when less than 66 ms remain (two control cycles, paper II-E),
//! and raises the miss cues the shows need (ball below the plane, ball
//! behind the figure).
//!
//! Input: one optional measurement per camera frame (time in seconds, world
//! position in metres). Output: a [`TrackerOutput`] per frame. Rate: 30 Hz.
//!
//! Files: [`paper`] and [`ballistic`] (the two estimators), [`tracker`]
//! (the throw tracker: segmentation, freeze, cues), [`calibrate`] (gravity
//! from recorded throws), [`learn`] (gravity, the spread between balls and
//! the noise, from each finished throw). This file holds the types they share and the
//! stage as the engine runs it ([`Predictor`]).

pub mod ballistic;
pub mod calibrate;
pub mod learn;
pub mod paper;
pub mod tracker;

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;
use serde::Serialize;

pub use ballistic::{BallisticConfig, BallisticEkf};
pub use paper::{PaperConfig, PaperKalman};
pub use tracker::{ThrowTracker, TrackerConfig};

/// What a measurement did to an estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// Kept until there are enough to start.
    Initialising,
    Accepted,
    /// Out of order, or an outlier.
    Rejected,
}

/// A filter of one throw's flight.
pub trait Estimator: Send {
    /// Forgets the throw (the next measurements start a new one).
    fn reset(&mut self);
    /// The throw ended: an estimator that learns across a session takes
    /// what it tells.
    fn end_throw(&mut self) {}
    /// What it has learnt of the session (gravity, noise), if it learns.
    fn learned(&self) -> Option<learn::Learned> {
        None
    }
    /// Feeds a measurement taken at `t_s`.
    fn update(&mut self, t_s: f64, z_m: Vector3<f64>) -> Update;
    /// True once it has a state.
    fn ready(&self) -> bool;
    /// Position and velocity predicted for `t_s`.
    fn state_at(&self, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)>;
    /// When (absolute seconds) and where the ball falls through `z = plane_z_m`.
    fn crossing(&self, plane_z_m: f64) -> Option<(f64, Vector3<f64>)>;
    fn name(&self) -> &'static str;
}

/// Which estimator.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    Paper,
    Skyshow,
}

impl FromStr for EstimatorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(EstimatorKind::Paper),
            "skyshow" => Ok(EstimatorKind::Skyshow),
            _ => Err(format!(
                "unknown estimator `{s}` (expected paper or skyshow)"
            )),
        }
    }
}

impl fmt::Display for EstimatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            EstimatorKind::Paper => "paper",
            EstimatorKind::Skyshow => "skyshow",
        })
    }
}

impl EstimatorKind {
    /// A fresh estimator of this kind (`ballistic` configures skyshow's).
    pub fn build(self, ballistic: BallisticConfig) -> Box<dyn Estimator> {
        match self {
            EstimatorKind::Paper => Box::new(PaperKalman::new(PaperConfig::default())),
            EstimatorKind::Skyshow => Box::new(BallisticEkf::new(ballistic)),
        }
    }
}

/// Where the ball will cross the catching plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CatchPrediction {
    /// Absolute time of the crossing, seconds.
    pub t_catch_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    /// No longer updated (less than `freeze_s` remained).
    pub frozen: bool,
}

/// Why a throw ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ThrowEnd {
    /// Seen below the catching plane after the predicted catch.
    BelowPlane,
    /// Seen behind the figure.
    Behind,
    /// Came to rest (in the hand, most likely) after the catch time.
    Stopped,
    /// Not seen for `lost_after_s`.
    Lost,
}

/// The miss cues of the current (or last) throw, latched until the next.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Cues {
    pub ball_below_plane: bool,
    pub ball_behind: bool,
    /// Lost from sight after the catch time while still moving: it flew
    /// past (a ball at rest in the palm keeps being seen, or stops first).
    pub ball_lost: bool,
}

/// Something that happened to a throw this frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum ThrowEvent {
    Started { throw: u32 },
    Ended { throw: u32, reason: ThrowEnd },
}

/// The tracker's answer for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerOutput {
    /// The current throw, or the last one once it ended (None before any).
    pub throw: Option<u32>,
    /// True while a throw is in flight.
    pub active: bool,
    pub prediction: Option<CatchPrediction>,
    pub cues: Cues,
    pub event: Option<ThrowEvent>,
}

/// Which time a measurement is stamped with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stamp {
    /// When the camera took the frame (latency compensated).
    Capture,
    /// When the detection reached the engine (the paper's system).
    Arrival,
}

/// The prediction stage as the engine runs it: a tracker fed with the
/// active ball's detections from each observation, stamped as configured.
pub struct Predictor {
    pub tracker: ThrowTracker,
    pub stamp: Stamp,
    pub kind: EstimatorKind,
}

impl Predictor {
    /// `paper` stamps with arrival times, as the paper's system did;
    /// `skyshow` with capture times.
    pub fn new(kind: EstimatorKind, plane_z_m: f64, ballistic: BallisticConfig) -> Self {
        Predictor {
            tracker: ThrowTracker::new(TrackerConfig::new(plane_z_m), kind.build(ballistic)),
            stamp: match kind {
                EstimatorKind::Paper => Stamp::Arrival,
                EstimatorKind::Skyshow => Stamp::Capture,
            },
            kind,
        }
    }

    /// One observation with every detection of the active colours: the
    /// tracker follows the one [`ThrowTracker::choose`] picks. Returns it
    /// with the tracker's output.
    pub fn observe_all(
        &mut self,
        capture_s: f64,
        arrival_s: f64,
        detections: &[Vector3<f64>],
    ) -> (Option<Vector3<f64>>, TrackerOutput) {
        let t = match self.stamp {
            Stamp::Capture => capture_s,
            Stamp::Arrival => arrival_s,
        };
        let chosen = self.tracker.choose(t, detections);
        (chosen, self.tracker.step(t, chosen))
    }
}
