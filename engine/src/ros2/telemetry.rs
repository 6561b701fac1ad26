//! What the show sees, for RViz and `ros2 topic echo`, and the e-stop topic.
//!
//! Each tick the show's ball, its predicted catch and the hand's target go
//! out as geometry_msgs/PointStamped in the world frame (`world`, metres;
//! the catch's stamp is the predicted time of the catch), the state as a
//! std_msgs/String when it changes, and every transition, with its
//! reason, as a std_msgs/String: standard types only, so no package of
//! skyshow's is needed to read them. All of it goes through one
//! [`Outbox`]: a slow or absent reader never holds up the loop.
//!
//! [`EstopListener`] takes std_msgs/Empty on `/skyshow/estop`: any message
//! there asks the run to stop, as Ctrl-C does (the loop then eases the
//! figure to rest).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use nalgebra::Vector3;
use ros2_client::Node;

use super::msg::{Empty, Header, Point, PointStamped, StringMsg, Time};
use super::outbox::{Outbox, Sent, sent};
use super::{Ros2Config, Ros2Error};

/// The world frame's name in every stamped message.
pub const WORLD_FRAME: &str = "world";
/// Where an e-stop is asked for.
pub const ESTOP_TOPIC: &str = "/skyshow/estop";
/// The telemetry's topics.
pub const BALL_TOPIC: &str = "/skyshow/ball";
pub const CATCH_TOPIC: &str = "/skyshow/catch";
pub const HAND_TARGET_TOPIC: &str = "/skyshow/hand_target";
pub const STATE_TOPIC: &str = "/skyshow/state";
pub const TRANSITIONS_TOPIC: &str = "/skyshow/transitions";

/// One tick of what the show sees (times on our UNIX clock).
#[derive(Debug, Clone, PartialEq)]
pub enum Sample {
    Tick {
        unix_ns: u64,
        ball_m: Option<Vector3<f64>>,
        /// When and where the tracked throw is predicted to be caught.
        catch: Option<(u64, Vector3<f64>)>,
        hand_target_m: Option<Vector3<f64>>,
        state: String,
    },
    Transition {
        unix_ns: u64,
        text: String,
    },
}

/// Publishes the show's telemetry.
pub struct Telemetry {
    outbox: Outbox<Sample>,
    last_state: String,
    /// Kept for its publishers' lifetime.
    _node: Node,
}

/// Messages the queue holds: about 4 s of ticks.
const QUEUE: usize = 128;

fn stamped(unix_ns: u64, p: &Vector3<f64>) -> PointStamped {
    PointStamped {
        header: Header {
            stamp: Time::from_unix_ns(unix_ns),
            frame_id: WORLD_FRAME.into(),
        },
        point: Point::from_m(p),
    }
}

impl Telemetry {
    /// Opens the telemetry's topics on `node`.
    pub fn start(node: Node) -> Result<Telemetry, Ros2Error> {
        let mut node = node;
        let qos = super::state_qos();
        let ball = super::publisher::<PointStamped>(&mut node, BALL_TOPIC, qos.clone())?;
        let catch = super::publisher::<PointStamped>(&mut node, CATCH_TOPIC, qos.clone())?;
        let hand = super::publisher::<PointStamped>(&mut node, HAND_TARGET_TOPIC, qos.clone())?;
        let state = super::publisher::<StringMsg>(&mut node, STATE_TOPIC, qos.clone())?;
        let transitions = super::publisher::<StringMsg>(&mut node, TRANSITIONS_TOPIC, qos)?;
        let outbox = Outbox::spawn("ros2-telemetry", QUEUE, move |s: Sample| match s {
            Sample::Tick {
                unix_ns,
                ball_m,
                catch: c,
                hand_target_m,
                state: st,
            } => {
                let mut worst = Sent::Published;
                let mut note = |r: Sent| {
                    if !matches!(worst, Sent::Failed(_)) && r != Sent::Published {
                        worst = r;
                    }
                };
                if let Some(b) = ball_m {
                    note(sent(ball.publish(stamped(unix_ns, &b))));
                }
                if let Some((at, p)) = c {
                    note(sent(catch.publish(stamped(at, &p))));
                }
                if let Some(h) = hand_target_m {
                    note(sent(hand.publish(stamped(unix_ns, &h))));
                }
                if !st.is_empty() {
                    note(sent(state.publish(StringMsg { data: st })));
                }
                worst
            }
            Sample::Transition { text, .. } => sent(transitions.publish(StringMsg { data: text })),
        })
        .map_err(|e| Ros2Error::Start {
            domain: 0,
            message: format!("cannot start the telemetry's thread: {e}"),
        })?;
        Ok(Telemetry {
            outbox,
            last_state: String::new(),
            _node: node,
        })
    }

    /// Queues a tick (the state goes out only when it changed).
    pub fn tick(&mut self, mut sample: Sample) {
        if let Sample::Tick { state, .. } = &mut sample {
            if *state == self.last_state {
                state.clear();
            } else {
                self.last_state = state.clone();
            }
        }
        self.outbox.offer(sample);
    }

    /// Queues a transition's line.
    pub fn transition(&mut self, unix_ns: u64, text: String) {
        self.outbox.offer(Sample::Transition { unix_ns, text });
    }

    /// Samples dropped (queue full) and lost (a slow reader), and the
    /// failure that stopped the publisher, if one did.
    pub fn counts(&self) -> (u64, u64, Option<String>) {
        (
            self.outbox.dropped,
            self.outbox.lost(),
            self.outbox.failure(),
        )
    }

    /// Publishes what is queued (for at most `wait`) and stops.
    pub fn finish(mut self, wait: Duration) {
        self.outbox.drain(wait);
        self.outbox.close(wait);
    }
}

/// Listens on `/skyshow/estop` on its own thread.
pub struct EstopListener {
    stop: Arc<AtomicBool>,
    join: Option<std::thread::JoinHandle<()>>,
}

impl EstopListener {
    /// Calls `estop` (once) when a message arrives on the e-stop topic.
    pub fn start(
        config: &Ros2Config,
        estop: impl Fn() + Send + 'static,
    ) -> Result<EstopListener, Ros2Error> {
        let mut node = config.node("skyshow_estop")?;
        let qos = super::state_qos();
        let sub = super::subscription::<Empty>(&mut node, ESTOP_TOPIC, qos)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let join = std::thread::Builder::new()
            .name("ros2-estop".into())
            .spawn(move || {
                let _node = node;
                while !flag.load(Ordering::Relaxed) {
                    match sub.take() {
                        Ok(Some(_)) => {
                            estop();
                            return;
                        }
                        Ok(None) | Err(_) => std::thread::sleep(Duration::from_millis(10)),
                    }
                }
            })
            .map_err(|e| Ros2Error::Start {
                domain: config.domain_id,
                message: format!("cannot start the e-stop's thread: {e}"),
            })?;
        Ok(EstopListener {
            stop,
            join: Some(join),
        })
    }
}

impl Drop for EstopListener {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            crate::clock::join_within(j, Duration::from_secs(1));
        }
    }
}
