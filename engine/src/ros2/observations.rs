//! One host's perception for another's show: observations as
//! vision_msgs/Detection3DArray on `/skyshow/observations`.
//!
//! `skyshow perceive --publish ros2` on the camera's host sends one array a
//! frame, stamped with the frame's capture time: each ball a detection
//! whose class is its colour and whose pose is its centre in the world
//! frame (metres), the guest's head a detection of class `head`. No
//! images cross the network. `camera::ros2::Ros2Observations` is the
//! other end.

use nalgebra::Vector3;

use super::msg::{
    BoundingBox3D, Detection3D, Detection3DArray, Header, ObjectHypothesis,
    ObjectHypothesisWithPose, Point, Pose, PoseWithCovariance, Time, Vector3 as RosVector3,
};
use super::outbox::{Outbox, sent};
use super::telemetry::WORLD_FRAME;
use super::{Ros2Config, Ros2Error};
use crate::perception::BallDetection;

/// The observations' topic.
pub const TOPIC: &str = "/skyshow/observations";
/// The class of the head's detection.
pub const HEAD_CLASS: &str = "head";
/// A ball's size in the detection's box (metres; the paper's balls).
const BALL_DIAMETER_M: f64 = 0.07;

/// One observation as its message.
pub fn to_message(
    capture_unix_ns: u64,
    balls: &[BallDetection],
    head_m: Option<Vector3<f64>>,
) -> Detection3DArray {
    let header = Header {
        stamp: Time::from_unix_ns(capture_unix_ns),
        frame_id: WORLD_FRAME.into(),
    };
    let detection = |class: &str, p: &Vector3<f64>, size_m: f64| {
        let pose = Pose {
            position: Point::from_m(p),
            ..Pose::default()
        };
        Detection3D {
            header: header.clone(),
            results: vec![ObjectHypothesisWithPose {
                hypothesis: ObjectHypothesis {
                    class_id: class.to_string(),
                    score: 1.0,
                },
                pose: PoseWithCovariance {
                    pose,
                    ..PoseWithCovariance::default()
                },
            }],
            bbox: BoundingBox3D {
                center: pose,
                size: RosVector3 {
                    x: size_m,
                    y: size_m,
                    z: size_m,
                },
            },
            id: class.to_string(),
        }
    };
    let mut detections: Vec<Detection3D> = balls
        .iter()
        .map(|b| detection(&b.color, &b.pos_m, BALL_DIAMETER_M))
        .collect();
    if let Some(h) = head_m {
        detections.push(detection(HEAD_CLASS, &h, 0.2));
    }
    Detection3DArray { header, detections }
}

/// Publishes observations from its own thread.
pub struct ObservationPublisher {
    outbox: Outbox<Detection3DArray>,
}

impl ObservationPublisher {
    pub fn open(config: &Ros2Config) -> Result<ObservationPublisher, Ros2Error> {
        let mut node = config.node("skyshow_perceive")?;
        let p = super::publisher::<Detection3DArray>(&mut node, TOPIC, super::state_qos())?;
        let outbox = Outbox::spawn("ros2-observations", 32, move |m| {
            let _node = &node;
            sent(p.publish(m))
        })
        .map_err(|e| Ros2Error::Start {
            domain: config.domain_id,
            message: format!("cannot start the publisher's thread: {e}"),
        })?;
        Ok(ObservationPublisher { outbox })
    }

    /// Queues one frame's observation (dropped if DDS is behind).
    pub fn publish(
        &mut self,
        capture_unix_ns: u64,
        balls: &[BallDetection],
        head_m: Option<Vector3<f64>>,
    ) {
        self.outbox
            .offer(to_message(capture_unix_ns, balls, head_m));
    }

    /// Dropped (queue full) and lost (a slow reader).
    pub fn counts(&self) -> (u64, u64) {
        (self.outbox.dropped, self.outbox.lost())
    }
}
