//! The figure's setpoints as ROS 2 messages: `--output ros2[:TOPIC]`.
//!
//! Each tick's safe setpoints (the envelope's [`SafePose`], as for every
//! output) go out as sensor_msgs/JointState (the figure's joint names,
//! positions in radians, the tick's time in the header) on
//! `/joint_states` unless a topic is named, so RViz with
//! robot_state_publisher (and `skyshow urdf`'s model) shows the figure
//! move. `--output ros2-trajectory:TOPIC` sends a
//! trajectory_msgs/JointTrajectory of one point a tick ahead instead, for a
//! ros2_control joint trajectory controller. Publishing runs on its own
//! thread behind a bounded queue ([`crate::ros2::outbox`]); a full queue
//! drops and counts, a failed write is the output's failure (the loop then
//! eases the figure to rest through the other outputs).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crossbeam::channel::Sender;

use super::{FigureOutput, OutputError, Standby};
use crate::envelope::SafePose;
use crate::figure::Figure;
use crate::ros2::msg::{
    Duration as RosDuration, Header, JointState, JointTrajectory, JointTrajectoryPoint, Time,
};
use crate::ros2::outbox::{Outbox, sent};
use crate::ros2::{Ros2Config, publisher, state_qos};

/// The joint states' topic unless one is named.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";
/// Ticks the queue holds (about 2 s at 30 Hz).
const QUEUE: usize = 64;

/// Which message a tick becomes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ros2Kind {
    JointState,
    Trajectory,
}

/// A `--output ros2...` value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Target {
    pub kind: Ros2Kind,
    pub topic: String,
}

impl Ros2Target {
    /// `ros2`, `ros2:TOPIC` or `ros2-trajectory:TOPIC`; None for anything
    /// else (a bad topic name is said when the output opens).
    pub fn parse(s: &str) -> Option<Ros2Target> {
        if s == "ros2" {
            return Some(Ros2Target {
                kind: Ros2Kind::JointState,
                topic: JOINT_STATES_TOPIC.into(),
            });
        }
        if let Some(t) = s.strip_prefix("ros2:").filter(|t| !t.is_empty()) {
            return Some(Ros2Target {
                kind: Ros2Kind::JointState,
                topic: t.into(),
            });
        }
        s.strip_prefix("ros2-trajectory:")
            .filter(|t| !t.is_empty())
            .map(|t| Ros2Target {
                kind: Ros2Kind::Trajectory,
                topic: t.into(),
            })
    }

    pub fn spec(&self) -> String {
        match self.kind {
            Ros2Kind::JointState if self.topic == JOINT_STATES_TOPIC => "ros2".into(),
            Ros2Kind::JointState => format!("ros2:{}", self.topic),
            Ros2Kind::Trajectory => format!("ros2-trajectory:{}", self.topic),
        }
    }
}

/// One tick on its way to the publishing thread.
struct Tick {
    unix_ns: u64,
    positions_rad: Vec<f64>,
}

/// The ROS 2 joint output.
pub struct Ros2Output {
    target: Ros2Target,
    outbox: Outbox<Tick>,
    /// Our UNIX time at the loop's time 0, set at the first tick (0 until
    /// then); shared with the watchdog's hold.
    unix_at_zero_ns: Arc<AtomicU64>,
    failed: bool,
    taken_over: Arc<AtomicBool>,
}

impl Ros2Output {
    /// Opens the topic for `figure`'s joints.
    pub fn open(
        target: Ros2Target,
        config: &Ros2Config,
        figure: &Figure,
    ) -> Result<Ros2Output, OutputError> {
        let err = |message: String| OutputError::Ros2 {
            target: target.spec(),
            message,
        };
        let mut node = config.node("skyshow").map_err(|e| err(e.to_string()))?;
        let names: Vec<String> = figure.joints.iter().map(|j| j.name.clone()).collect();
        let period_ns = (1e9 / figure.control_rate_hz).round() as u64;
        let publish: Box<dyn FnMut(Tick) -> crate::ros2::outbox::Sent + Send> = match target.kind {
            Ros2Kind::JointState => {
                let p = publisher::<JointState>(&mut node, &target.topic, state_qos())
                    .map_err(|e| err(e.to_string()))?;
                Box::new(move |t: Tick| {
                    let _node = &node;
                    sent(p.publish(JointState {
                        header: Header {
                            stamp: Time::from_unix_ns(t.unix_ns),
                            frame_id: String::new(),
                        },
                        name: names.clone(),
                        position: t.positions_rad,
                        velocity: Vec::new(),
                        effort: Vec::new(),
                    }))
                })
            }
            Ros2Kind::Trajectory => {
                let p = publisher::<JointTrajectory>(&mut node, &target.topic, state_qos())
                    .map_err(|e| err(e.to_string()))?;
                Box::new(move |t: Tick| {
                    let _node = &node;
                    sent(p.publish(JointTrajectory {
                        header: Header {
                            stamp: Time::from_unix_ns(t.unix_ns),
                            frame_id: String::new(),
                        },
                        joint_names: names.clone(),
                        points: vec![JointTrajectoryPoint {
                            positions: t.positions_rad,
                            time_from_start: RosDuration::from_ns(period_ns),
                            ..JointTrajectoryPoint::default()
                        }],
                    }))
                })
            }
        };
        let outbox = Outbox::spawn("ros2-joints", QUEUE, publish)
            .map_err(|e| err(format!("cannot start its thread: {e}")))?;
        Ok(Ros2Output {
            target,
            outbox,
            unix_at_zero_ns: Arc::new(AtomicU64::new(0)),
            failed: false,
            taken_over: Arc::new(AtomicBool::new(false)),
        })
    }

    /// Ticks dropped because the queue was full, and lost in DDS.
    pub fn counts(&self) -> (u64, u64) {
        (self.outbox.dropped, self.outbox.lost())
    }
}

impl FigureOutput for Ros2Output {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        if self.failed || self.taken_over.load(Ordering::Relaxed) {
            return Ok(());
        }
        if let Some(why) = self.outbox.failure() {
            self.failed = true;
            return Err(OutputError::Ros2 {
                target: self.target.spec(),
                message: why,
            });
        }
        self.outbox.offer(tick(&self.unix_at_zero_ns, t_ns, pose));
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        self.outbox.drain(Duration::from_secs(1));
        match self.outbox.failure() {
            Some(why) if !self.failed => {
                self.failed = true;
                Err(OutputError::Ros2 {
                    target: self.target.spec(),
                    message: why,
                })
            }
            _ => Ok(()),
        }
    }

    fn alive(&self) -> bool {
        !self.failed
    }

    fn standby(&mut self) -> Option<Box<dyn Standby>> {
        Some(Box::new(Ros2Standby {
            tx: self.outbox.sender()?,
            taken_over: self.taken_over.clone(),
            unix_at_zero_ns: self.unix_at_zero_ns.clone(),
            name: self.target.spec(),
        }))
    }
}

/// The tick at the loop's `t_ns`, stamped on our UNIX clock: the first
/// call fixes the loop's time 0 in `zero`.
fn tick(zero: &AtomicU64, t_ns: u64, pose: &SafePose) -> Tick {
    let mut z = zero.load(Ordering::Relaxed);
    if z == 0 {
        z = crate::ros2::stamps::unix_now_ns().saturating_sub(t_ns);
        zero.store(z, Ordering::Relaxed);
    }
    Tick {
        unix_ns: z.saturating_add(t_ns),
        positions_rad: pose.pose().rad.clone(),
    }
}

/// The watchdog's hold on the ROS 2 output.
struct Ros2Standby {
    tx: Sender<Tick>,
    taken_over: Arc<AtomicBool>,
    unix_at_zero_ns: Arc<AtomicU64>,
    name: String,
}

impl Standby for Ros2Standby {
    fn take_over(&mut self) {
        self.taken_over.store(true, Ordering::Relaxed);
    }
    fn send(&mut self, t_ns: u64, pose: &SafePose) {
        let _ = self.tx.try_send(tick(&self.unix_at_zero_ns, t_ns, pose));
    }
    fn end(&mut self) {}
    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse() {
        assert_eq!(Ros2Target::parse("ros2").unwrap().topic, "/joint_states");
        assert_eq!(
            Ros2Target::parse("ros2:/sky/joints").unwrap().topic,
            "/sky/joints"
        );
        let t = Ros2Target::parse("ros2-trajectory:/arm/joint_trajectory").unwrap();
        assert_eq!(t.kind, Ros2Kind::Trajectory);
        assert_eq!(t.spec(), "ros2-trajectory:/arm/joint_trajectory");
        assert!(Ros2Target::parse("ros2:").is_none());
        assert!(Ros2Target::parse("ros2-trajectory").is_none());
        assert!(Ros2Target::parse("ros").is_none());
    }
}
