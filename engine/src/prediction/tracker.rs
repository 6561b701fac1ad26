//! The throw tracker: the stream of one ball's detections segmented into
//! throws, each throw's catch predicted, frozen near the end, and its miss
//! cues raised.
//!
//! A throw starts when three consecutive sightings on the thrower's side
//! move toward the figure and fall freely; the [`Estimator`] is reset and
//! fed the throw's measurements, and asked where it crosses the catching
//! plane. The prediction freezes when less than `freeze_s` (66 ms, two
//! control cycles, paper II-E) remains, the ball is near the predicted
//! point and the crossing time has settled (moved less than 10 ms since
//! the frame before). A throw ends when the ball is seen behind the figure, below the
//! plane after the catch, at rest after the catch, or not seen for
//! `lost_after_s`. Input: one optional detection per camera frame (time in
//! seconds, world position in metres); output: a [`TrackerOutput`] per
//! frame, 30 Hz. Driven by [`super::Predictor`] in the engine and directly
//! by the prediction experiment and `skyshow predict`.

use nalgebra::Vector3;

use super::{CatchPrediction, Cues, Estimator, ThrowEnd, ThrowEvent, TrackerOutput};

/// The tracker's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    pub plane_z_m: f64,
    /// Predictions stop changing when less than this remains (paper: 66 ms).
    pub freeze_s: f64,
    /// A ball is behind the figure when its distance from the figure, along
    /// the thrower's side (`-toward_figure`), is below this.
    pub behind_x_m: f64,
    /// A ball this far below the plane after the catch time is a miss.
    pub below_margin_m: f64,
    /// A throw ends when its ball is not seen for this long.
    pub lost_after_s: f64,
    /// A throw starts when a ball moves toward the figure at least this fast...
    pub start_speed_mps: f64,
    /// ...on the thrower's side: at least this far from the figure (along
    /// `-toward_figure`; x for Sky).
    pub start_min_x_m: f64,
    /// The horizontal unit vector toward the figure (world frame, the
    /// figure at the origin): -x for Sky.
    pub toward_figure: Vector3<f64>,
}

impl TrackerConfig {
    pub fn new(plane_z_m: f64) -> Self {
        TrackerConfig {
            plane_z_m,
            freeze_s: 0.066,
            behind_x_m: -0.05,
            below_margin_m: 0.10,
            lost_after_s: 0.30,
            start_speed_mps: 0.8,
            start_min_x_m: 1.0,
            toward_figure: -Vector3::x(),
        }
    }
}

/// The highest vertical acceleration (from three sightings) that still
/// looks like free fall when a throw starts.
const MAX_START_ACCEL_Z_MPS2: f64 = -3.0;

/// A prediction only freezes when the ball is this close (horizontally) to
/// the predicted catch point: "less than 66 ms to go" is only believable for
/// a ball that is nearly there.
const FREEZE_NEAR_M: f64 = 0.6;

/// A prediction only freezes when its crossing time moved less than this
/// since the frame before (a 30 Hz frame's prediction of a settled
/// estimate moves by a millisecond or two).
const FREEZE_STEADY_S: f64 = 0.010;

/// Segments detections into throws and predicts each throw's catch.
pub struct ThrowTracker {
    pub config: TrackerConfig,
    estimator: Box<dyn Estimator>,
    throws: u32,
    active: bool,
    /// The latest measurements (for starting a throw).
    recent: Vec<(f64, Vector3<f64>)>,
    last_seen_s: f64,
    prediction: Option<CatchPrediction>,
    cues: Cues,
}

impl ThrowTracker {
    pub fn new(config: TrackerConfig, estimator: Box<dyn Estimator>) -> Self {
        ThrowTracker {
            config,
            estimator,
            throws: 0,
            active: false,
            recent: Vec::new(),
            last_seen_s: f64::NEG_INFINITY,
            prediction: None,
            cues: Cues::default(),
        }
    }

    /// The estimator, for what it has learnt.
    pub fn estimator(&self) -> &dyn Estimator {
        self.estimator.as_ref()
    }

    pub fn estimator_name(&self) -> &'static str {
        self.estimator.name()
    }

    /// The throw number of the current or last throw.
    pub fn throws(&self) -> u32 {
        self.throws
    }

    /// Which of several detections of the active colour in one frame taken
    /// at `t_s` the tracker follows. While a throw is tracked, the one
    /// nearest where the last two sightings say the ball should be now (a
    /// free fall from them); while waiting for one, the one furthest toward
    /// the thrower (a throw can only start on the thrower's side, so a ball
    /// lying in the palm or on the floor by the figure must not hide it).
    pub fn choose(&self, t_s: f64, candidates: &[Vector3<f64>]) -> Option<Vector3<f64>> {
        let finite = candidates
            .iter()
            .filter(|z| z.iter().all(|v| v.is_finite()));
        let expected = match self.recent[..] {
            [.., (t0, p0), (t1, p1)] if self.active && t1 > t0 => {
                let v = (p1 - p0) / (t1 - t0);
                let dt = t_s - t1;
                Some(p1 + v * dt - Vector3::z() * (0.5 * 9.81 * dt * dt))
            }
            [.., (_, p1)] if self.active => Some(p1),
            _ => None,
        };
        match expected {
            Some(e) => finite.min_by(|a, b| (*a - e).norm().total_cmp(&(*b - e).norm())),
            None => finite.min_by(|a, b| {
                let toward = &self.config.toward_figure;
                a.dot(toward).total_cmp(&b.dot(toward))
            }),
        }
        .copied()
    }

    /// One camera frame: `z_m` is the detection, if any, taken at `t_s`.
    /// Non-finite positions count as no detection.
    pub fn step(&mut self, t_s: f64, z_m: Option<Vector3<f64>>) -> TrackerOutput {
        let z_m = z_m.filter(|z| z.iter().all(|v| v.is_finite()));
        let mut event = None;
        if let Some(z) = z_m {
            if self.recent.last().is_some_and(|&(t, _)| t_s - t > 0.1) {
                self.recent.clear();
            }
            self.recent.push((t_s, z));
            if self.recent.len() > 3 {
                self.recent.remove(0);
            }
            self.last_seen_s = t_s;
        }
        if !self.active {
            if let Some(z) = z_m
                && self.starting()
            {
                self.throws += 1;
                self.active = true;
                self.prediction = None;
                self.cues = Cues::default();
                self.estimator.reset();
                let start = self.recent.clone();
                for (t, p) in start {
                    self.estimator.update(t, p);
                }
                let _ = z;
                event = Some(ThrowEvent::Started { throw: self.throws });
            }
        } else if let Some(z) = z_m {
            self.estimator.update(t_s, z);
        }
        if self.active {
            self.refresh_prediction(t_s);
            if let Some(reason) = self.ended(t_s, z_m) {
                self.active = false;
                self.estimator.end_throw();
                event = Some(ThrowEvent::Ended {
                    throw: self.throws,
                    reason,
                });
            }
        }
        TrackerOutput {
            throw: (self.throws > 0).then_some(self.throws),
            active: self.active,
            prediction: self.prediction,
            cues: self.cues,
            event,
        }
    }

    /// A throw starts when three consecutive sightings on the thrower's side
    /// move toward the figure fast enough and fall freely: an underhand
    /// swing accelerates the ball upward (about +16 m/s^2), a free flight
    /// downward (-9.8).
    fn starting(&self) -> bool {
        let [(t0, p0), (t1, p1), (t2, p2)] = match self.recent[..] {
            [a, b, c] => [a, b, c],
            _ => return false,
        };
        let v1 = (p1 - p0) / (t1 - t0);
        let v2 = (p2 - p1) / (t2 - t1);
        let accel = (v2 - v1) / (0.5 * (t2 - t0));
        // Both steps toward the figure: a detection flickering between two
        // places (a ball-coloured patch of clutter) makes one fast step.
        let toward = &self.config.toward_figure;
        v1.dot(toward) >= self.config.start_speed_mps
            && v2.dot(toward) >= self.config.start_speed_mps
            && accel.z < MAX_START_ACCEL_Z_MPS2
            && -toward.dot(&p2) > self.config.start_min_x_m
    }

    fn refresh_prediction(&mut self, t_s: f64) {
        if self.prediction.is_some_and(|p| p.frozen) {
            return;
        }
        let Some((t_catch, at)) = self.estimator.crossing(self.config.plane_z_m) else {
            return;
        };
        let near = self.recent.last().is_some_and(|(_, p)| {
            ((p.x - at.x).powi(2) + (p.y - at.y).powi(2)).sqrt() < FREEZE_NEAR_M
        });
        // Frozen only once the crossing time has settled: an estimate whose
        // time still moves (a restart after outliers, an early guess) is not
        // locked in.
        let steady = self
            .prediction
            .is_some_and(|p| (p.t_catch_s - t_catch).abs() < FREEZE_STEADY_S);
        let frozen = t_catch - t_s < self.config.freeze_s && near && steady;
        self.prediction = Some(CatchPrediction {
            t_catch_s: t_catch,
            x_m: at.x,
            y_m: at.y,
            frozen,
        });
    }

    fn ended(&mut self, t_s: f64, z_m: Option<Vector3<f64>>) -> Option<ThrowEnd> {
        if let Some(z) = z_m {
            if -self.config.toward_figure.dot(&z) < self.config.behind_x_m {
                self.cues.ball_behind = true;
                return Some(ThrowEnd::Behind);
            }
            let after_catch = self.prediction.is_some_and(|p| t_s >= p.t_catch_s - 0.02);
            if after_catch && z.z < self.config.plane_z_m - self.config.below_margin_m {
                self.cues.ball_below_plane = true;
                return Some(ThrowEnd::BelowPlane);
            }
            if after_catch
                && let [.., (ta, pa), (tb, pb)] = self.recent[..]
                && tb > ta
                && ((pb - pa) / (tb - ta)).norm() < 1.0
                && t_s > self.prediction.map_or(f64::INFINITY, |p| p.t_catch_s) + 0.1
            {
                return Some(ThrowEnd::Stopped);
            }
        }
        if t_s - self.last_seen_s > self.config.lost_after_s {
            let after_catch = self
                .prediction
                .is_some_and(|p| self.last_seen_s >= p.t_catch_s - 0.05);
            let moving = matches!(self.recent[..], [.., (ta, pa), (tb, pb)]
                if tb > ta && ((pb - pa) / (tb - ta)).norm() >= 1.0);
            self.cues.ball_lost = after_catch && moving;
            return Some(ThrowEnd::Lost);
        }
        None
    }
}
