//! Sensor faults on purpose: a [`SensorSource`] that spoils what another
//! delivers, on a seeded schedule, for soak tests.
//!
//! Besides frames dropped at random ([`FaultPlan::drop_frac`]), one episode
//! every [`FaultPlan::episode_every_s`] cycles through the kinds of
//! [`FaultKind`]: a camera outage (no frame for 0.5 s), NaN depth (every
//! ball and the head at NaN for 1 s), a burst of false detections (three
//! balls of the active colours at random places in each frame for 0.3 s), a
//! latency spike (frames arrive 100 ms late for 1 s) and corrupt frames
//! (the perception stage reports an error, no balls, for 0.5 s).
//!
//! Only the engine's view is spoiled: the simulator's ground truth travels
//! on its own tap, so an experiment's scoring loses nothing.

use nalgebra::Vector3;

use crate::perception::BallDetection;
use crate::perception::observation::Observation;
use crate::rng::RandomStream;
use crate::runtime::{RuntimeError, SensorSource, StopFlag};

/// The kinds of fault episode, in the order they come.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    Outage,
    NanDepth,
    FalseDetections,
    LatencySpike,
    CorruptFrames,
}

impl FaultKind {
    const CYCLE: [FaultKind; 5] = [
        FaultKind::Outage,
        FaultKind::NanDepth,
        FaultKind::FalseDetections,
        FaultKind::LatencySpike,
        FaultKind::CorruptFrames,
    ];

    /// How long an episode lasts.
    pub fn duration_ns(self) -> u64 {
        match self {
            FaultKind::Outage | FaultKind::CorruptFrames => 500_000_000,
            FaultKind::NanDepth | FaultKind::LatencySpike => 1_000_000_000,
            FaultKind::FalseDetections => 300_000_000,
        }
    }
}

/// When and how often faults come.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FaultPlan {
    /// Fraction of frames dropped at random, outside episodes too.
    pub drop_frac: f64,
    /// One episode this often (simulated seconds), the first at half of it.
    pub episode_every_s: f64,
    /// How late frames arrive during a latency spike.
    pub spike_ns: u64,
}

impl Default for FaultPlan {
    /// 1% of frames dropped, an episode every 45 s, 100 ms spikes.
    fn default() -> Self {
        FaultPlan {
            drop_frac: 0.01,
            episode_every_s: 45.0,
            spike_ns: 100_000_000,
        }
    }
}

/// What was injected.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FaultStats {
    pub frames_seen: u64,
    pub frames_dropped: u64,
    pub frames_in_outage: u64,
    pub frames_nan: u64,
    pub false_detections: u64,
    pub frames_late: u64,
    pub frames_corrupt: u64,
    pub episodes: u64,
}

/// `inner`'s observations, spoiled by `plan`.
pub struct FaultySensors<'a> {
    inner: &'a mut dyn SensorSource,
    plan: FaultPlan,
    rng: RandomStream,
    colors: Vec<String>,
    buffer: Vec<Observation>,
    pub stats: FaultStats,
    last_episode: Option<u64>,
}

impl<'a> FaultySensors<'a> {
    pub fn new(
        inner: &'a mut dyn SensorSource,
        plan: FaultPlan,
        seed: u64,
        colors: Vec<String>,
    ) -> Self {
        FaultySensors {
            inner,
            plan,
            rng: RandomStream::new(seed, "faults"),
            colors,
            buffer: Vec::new(),
            stats: FaultStats::default(),
            last_episode: None,
        }
    }

    /// The episode under way at `t_ns`, if any.
    fn episode(&self, t_ns: u64) -> Option<(u64, FaultKind)> {
        let period = (self.plan.episode_every_s * 1e9) as u64;
        if period == 0 {
            return None;
        }
        let start = period / 2;
        if t_ns < start {
            return None;
        }
        let k = (t_ns - start) / period;
        let kind = FaultKind::CYCLE[(k % FaultKind::CYCLE.len() as u64) as usize];
        let into = t_ns - start - k * period;
        (into < kind.duration_ns()).then_some((k, kind))
    }

    /// One observation through the plan: None if the engine must not see it.
    fn spoil(&mut self, mut o: Observation) -> Option<Observation> {
        self.stats.frames_seen += 1;
        let episode = self.episode(o.capture_ns);
        if let Some((k, _)) = episode
            && self.last_episode != Some(k)
        {
            self.last_episode = Some(k);
            self.stats.episodes += 1;
        }
        let dropped = self.rng.uniform() < self.plan.drop_frac;
        let outage = matches!(episode, Some((_, FaultKind::Outage)));
        if dropped || outage {
            if outage {
                self.stats.frames_in_outage += 1;
            } else {
                self.stats.frames_dropped += 1;
            }
            return None;
        }
        match episode.map(|e| e.1) {
            Some(FaultKind::NanDepth) => {
                self.stats.frames_nan += 1;
                let nan = Vector3::repeat(f64::NAN);
                for b in &mut o.balls {
                    b.pos_m = nan;
                }
                if o.head_m.is_some() {
                    o.head_m = Some(nan);
                }
                // A NaN ball even when the camera saw none.
                if let Some(c) = self.colors.first() {
                    o.balls.push(detection(c, nan));
                }
            }
            Some(FaultKind::FalseDetections) => {
                for _ in 0..3 {
                    let c = self.rng.below(self.colors.len().max(1) as u64) as usize;
                    let Some(color) = self.colors.get(c).cloned() else {
                        break;
                    };
                    let p = Vector3::new(
                        self.rng.range(0.3, 2.8),
                        self.rng.range(-1.0, 1.0),
                        self.rng.range(0.5, 2.5),
                    );
                    o.balls.push(detection(&color, p));
                    self.stats.false_detections += 1;
                }
            }
            Some(FaultKind::LatencySpike) => {
                self.stats.frames_late += 1;
                o.available_ns += self.plan.spike_ns;
            }
            Some(FaultKind::CorruptFrames) => {
                self.stats.frames_corrupt += 1;
                o.balls.clear();
                o.head_m = None;
                o.frame_error = Some("injected: a corrupt frame".into());
            }
            Some(FaultKind::Outage) | None => {}
        }
        Some(o)
    }
}

fn detection(color: &str, pos_m: Vector3<f64>) -> BallDetection {
    BallDetection {
        color: color.to_string(),
        pos_m,
        u_px: 320.0,
        v_px: 240.0,
        radius_px: 10.0,
        depth_pixels: 50,
    }
}

impl SensorSource for FaultySensors<'_> {
    fn collect(
        &mut self,
        now_ns: u64,
        lockstep: bool,
        stop: &StopFlag,
        out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError> {
        let mut got = std::mem::take(&mut self.buffer);
        let r = self.inner.collect(now_ns, lockstep, stop, &mut got);
        for o in got.drain(..) {
            if let Some(o) = self.spoil(o) {
                out.push(o);
            }
        }
        self.buffer = got;
        r
    }

    fn set_active_colors(&mut self, colors: &[String]) {
        self.colors = colors.to_vec();
        self.inner.set_active_colors(colors);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episodes_cycle_through_every_kind_on_schedule() {
        let mut inner = crate::runtime::NoSensors;
        let f = FaultySensors::new(&mut inner, FaultPlan::default(), 1, vec!["red".into()]);
        let s = 1_000_000_000u64;
        // The first episode at 22.5 s, then one every 45 s.
        assert_eq!(f.episode(10 * s), None);
        assert_eq!(f.episode(22 * s + s / 4), None);
        assert_eq!(f.episode(22 * s + 3 * s / 4), Some((0, FaultKind::Outage)));
        assert_eq!(f.episode(23 * s), None, "the outage lasts 0.5 s");
        assert_eq!(f.episode(68 * s), Some((1, FaultKind::NanDepth)));
        let kinds: Vec<FaultKind> = (0..5)
            .map(|k| f.episode(22 * s + s / 2 + k * 45 * s + s / 10).unwrap().1)
            .collect();
        assert_eq!(kinds, FaultKind::CYCLE);
    }
}
