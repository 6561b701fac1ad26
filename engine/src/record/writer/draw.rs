//! The Foxglove messages the writer builds from a tick's records: joint
//! states, the camera's images, the arm and the palm's frame, the joints
//! the envelope held back, the scene (ball, track, catch, plane, target,
//! guest) and log lines located in their file.

use foxglove::messages as fg;
use nalgebra::Vector3;

use super::thread::Writer;
use super::{ENTITY_LIFETIME_NS, TRACK_LEN, TickEvent};
use crate::figure::Pose;
use crate::perception::RgbdFrame;
use crate::record::topics::*;

impl Writer {
    pub(super) fn joints(&self, t_ns: u64, rad: &[f64]) -> fg::JointStates {
        fg::JointStates {
            timestamp: Some(timestamp(self.time(t_ns))),
            joints: self
                .figure
                .joints
                .iter()
                .zip(rad)
                .map(|(j, &q)| fg::JointState {
                    name: j.name.clone(),
                    position: Some(q),
                    ..Default::default()
                })
                .collect(),
        }
    }

    pub(super) fn write_tick(&mut self, t: TickEvent) {
        let t_ns = t.rec.t_ns;
        let ch = self.channels.ticks.clone();
        self.json(&ch, t_ns, &t.rec);
        let ch = self.channels.observations.clone();
        for o in &t.observations {
            self.json(&ch, o.t_ns, o);
        }
        for (capture_ns, frame) in &t.images {
            self.write_images(*capture_ns, frame);
        }
        let msg = self.joints(t_ns, &t.desired_rad);
        self.channels.desired.log_with_time(&msg, self.time(t_ns));
        self.messages += 1;
        self.desired = Some((t_ns, t.desired_rad));
        if let Some(b) = t.rec.ball_m {
            if self.track.len() == TRACK_LEN {
                self.track.pop_front();
            }
            self.track.push_back(b);
        }
        let scene = self.scene(&t.rec, t.plane_z_m, t.guest_m);
        self.channels.scene.log_with_time(&scene, self.time(t_ns));
        self.messages += 1;
        if t_ns >= self.next_tf_ns {
            // Once a second, so a viewer that joins late has the frames.
            self.next_tf_ns = t_ns + 1_000_000_000;
            let iso = &self.camera_to_world;
            let q = iso.rotation.quaternion();
            let tf = fg::FrameTransform {
                timestamp: Some(timestamp(self.time(t_ns))),
                parent_frame_id: "world".into(),
                child_frame_id: "camera".into(),
                translation: Some(vec3(&iso.translation.vector)),
                rotation: Some(fg::Quaternion {
                    x: q.i,
                    y: q.j,
                    z: q.k,
                    w: q.w,
                }),
            };
            self.channels.tf.log_with_time(&tf, self.time(t_ns));
            self.messages += 1;
        }
    }

    /// A frame's images: colour as JPEG (a frame OpenCV cannot encode is
    /// left out), depth as it came.
    pub(super) fn write_images(&mut self, capture_ns: u64, frame: &RgbdFrame) {
        let stamp = Some(timestamp(self.time(capture_ns)));
        if let Some(jpeg) = jpeg(frame) {
            let msg = fg::CompressedImage {
                timestamp: stamp,
                frame_id: "camera".into(),
                data: jpeg.into(),
                format: "jpeg".into(),
            };
            self.channels
                .color
                .log_with_time(&msg, self.time(capture_ns));
            self.messages += 1;
        }
        let mut depth = Vec::with_capacity(frame.depth_raw.len() * 2);
        for d in &frame.depth_raw {
            depth.extend_from_slice(&d.to_le_bytes());
        }
        let msg = fg::RawImage {
            timestamp: stamp,
            frame_id: "camera".into(),
            width: frame.width,
            height: frame.height,
            encoding: "16UC1".into(),
            step: frame.width * 2,
            data: depth.into(),
        };
        self.channels
            .depth
            .log_with_time(&msg, self.time(capture_ns));
        self.messages += 1;
    }

    /// The left arm as the safe setpoints put it: its links drawn in the
    /// scene, and the palm's frame (`palm`: x across the palm, y along the
    /// fingers, z out of it).
    pub(super) fn write_arm(&mut self, t_ns: u64, rad: &[f64]) {
        let pose = Pose { rad: rad.to_vec() };
        let arm = &self.figure.left_arm;
        let hand = arm.forward(&pose);
        let mut points = arm.link_origins(&pose);
        points.push(hand.position_m);
        let stamp = Some(timestamp(self.time(t_ns)));
        let entity = fg::SceneEntity {
            timestamp: stamp,
            frame_id: "world".into(),
            id: "arm".into(),
            lifetime: Some(fg::Duration::new(0, ENTITY_LIFETIME_NS as u32)),
            lines: vec![fg::LinePrimitive {
                r#type: 0, // a line strip
                thickness: 0.03,
                points: points
                    .iter()
                    .map(|p| fg::Point3 {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    })
                    .collect(),
                color: Some(rgba(0.85, 0.85, 0.9, 1.0)),
                ..Default::default()
            }],
            ..Default::default()
        };
        let scene = fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![entity],
        };
        self.channels.scene.log_with_time(&scene, self.time(t_ns));
        let basis =
            nalgebra::Matrix3::from_columns(&[hand.width_axis, hand.length_axis(), hand.normal]);
        let q = nalgebra::UnitQuaternion::from_matrix(&basis);
        let tf = fg::FrameTransform {
            timestamp: stamp,
            parent_frame_id: "world".into(),
            child_frame_id: "palm".into(),
            translation: Some(vec3(&hand.position_m)),
            rotation: Some(fg::Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            }),
        };
        self.channels.tf.log_with_time(&tf, self.time(t_ns));
        self.messages += 2;
    }

    pub(super) fn write_clamps(&mut self, t_ns: u64, desired: &[f64], safe: &[f64]) {
        let held: Vec<f64> = desired.iter().zip(safe).map(|(d, s)| d - s).collect();
        let msg = self.joints(t_ns, &held);
        self.channels.held_back.log_with_time(&msg, self.time(t_ns));
        self.messages += 1;
        let joints: Vec<ClampedJoint> = self
            .figure
            .joints
            .iter()
            .zip(desired.iter().zip(safe))
            // A NaN desired value was held back too.
            .filter(|(_, (d, s))| (*d - *s).abs() > CLAMP_REPORT_RAD || d.is_nan())
            .map(|(j, (&d, &s))| ClampedJoint {
                name: j.name.clone(),
                desired_rad: d,
                safe_rad: s,
                min_rad: j.min_rad,
                max_rad: j.max_rad,
            })
            .collect();
        if !joints.is_empty() {
            let ch = self.channels.clamped.clone();
            self.json(&ch, t_ns, &ClampRecord { t_ns, joints });
        }
    }

    pub(super) fn scene(
        &self,
        t: &TickRecord,
        plane_z_m: f64,
        guest_m: Option<[f64; 3]>,
    ) -> fg::SceneUpdate {
        let stamp = Some(timestamp(self.time(t.t_ns)));
        let lifetime = Some(fg::Duration::new(0, ENTITY_LIFETIME_NS as u32));
        let entity = |id: &str| fg::SceneEntity {
            timestamp: stamp,
            frame_id: "world".into(),
            id: id.into(),
            lifetime,
            ..Default::default()
        };
        let sphere = |p: [f64; 3], d: f64, c: fg::Color| fg::SpherePrimitive {
            pose: Some(pose_at(p)),
            size: Some(fg::Vector3 { x: d, y: d, z: d }),
            color: Some(c),
        };
        let mut entities = Vec::new();
        let mut plane = entity("plane");
        plane.lifetime = None;
        plane.cubes.push(fg::CubePrimitive {
            pose: Some(pose_at([0.45, 0.0, plane_z_m])),
            size: Some(fg::Vector3 {
                x: 0.9,
                y: 1.4,
                z: 0.002,
            }),
            color: Some(rgba(0.3, 0.5, 1.0, 0.25)),
        });
        entities.push(plane);
        if let Some(b) = t.ball_m {
            let mut e = entity("ball");
            e.spheres.push(sphere(b, 0.07, rgba(1.0, 0.2, 0.1, 1.0)));
            entities.push(e);
        }
        if self.track.len() >= 2 {
            let mut e = entity("track");
            e.lifetime = Some(fg::Duration::new(1, 0));
            e.lines.push(fg::LinePrimitive {
                r#type: 0, // a line strip
                thickness: 0.01,
                points: self
                    .track
                    .iter()
                    .map(|p| fg::Point3 {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    })
                    .collect(),
                color: Some(rgba(1.0, 0.6, 0.2, 0.8)),
                ..Default::default()
            });
            entities.push(e);
        }
        if let Some(c) = t.catch {
            let mut e = entity("catch");
            e.spheres.push(sphere(
                [c.x_m, c.y_m, plane_z_m],
                0.09,
                rgba(0.1, 0.9, 0.2, 0.8),
            ));
            entities.push(e);
        }
        if let Some(h) = t.hand_target_m {
            let mut e = entity("hand_target");
            e.spheres.push(sphere(h, 0.06, rgba(0.2, 0.4, 1.0, 0.9)));
            entities.push(e);
        }
        if let Some(g) = guest_m {
            let mut e = entity("guest");
            e.spheres.push(sphere(g, 0.2, rgba(0.9, 0.8, 0.6, 0.6)));
            entities.push(e);
        }
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }
}

/// A frame's colour image as JPEG (quality 85).
pub(super) fn jpeg(frame: &RgbdFrame) -> Option<Vec<u8>> {
    use opencv::core::{Mat, Vector};
    use opencv::prelude::*;
    if !frame.is_consistent() {
        return None;
    }
    let (w, h) = (frame.width as i32, frame.height as i32);
    let flat = Mat::new_rows_cols_with_data::<u8>(h, w * 3, &frame.color_bgr).ok()?;
    let color = flat.reshape(3, h).ok()?;
    let mut out = Vector::<u8>::new();
    let params = Vector::<i32>::from_slice(&[opencv::imgcodecs::IMWRITE_JPEG_QUALITY, 85]);
    opencv::imgcodecs::imencode(".jpg", &color, &mut out, &params).ok()?;
    Some(out.to_vec())
}

pub(super) fn timestamp(unix_ns: u64) -> fg::Timestamp {
    fg::Timestamp::new(
        (unix_ns / 1_000_000_000) as u32,
        (unix_ns % 1_000_000_000) as u32,
    )
}

pub(super) fn vec3(v: &Vector3<f64>) -> fg::Vector3 {
    fg::Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

pub(super) fn pose_at(p: [f64; 3]) -> fg::Pose {
    fg::Pose {
        position: Some(fg::Vector3 {
            x: p[0],
            y: p[1],
            z: p[2],
        }),
        orientation: Some(fg::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

pub(super) fn rgba(r: f64, g: f64, b: f64, a: f64) -> fg::Color {
    fg::Color { r, g, b, a }
}

/// A console line as a Foxglove log message: its level from the words in
/// it, its file and line from a leading `file:line:col:`.
pub fn log_message(unix_ns: u64, text: &str) -> fg::Log {
    const INFO: i32 = 2;
    const WARNING: i32 = 3;
    const ERROR: i32 = 4;
    let level = if text.contains("error:") || text.contains("e-stop") {
        ERROR
    } else if text.contains("warning:") || text.contains("refused") {
        WARNING
    } else {
        INFO
    };
    let (file, line) = located(text).unwrap_or_default();
    fg::Log {
        timestamp: Some(timestamp(unix_ns)),
        level,
        message: text.to_string(),
        name: "show".into(),
        file,
        line,
    }
}

/// The `file` and `line` of a text that starts `file:line:col: `.
pub(super) fn located(text: &str) -> Option<(String, u32)> {
    let head = text.split(": ").next()?;
    let mut parts = head.rsplitn(3, ':');
    let _col: u32 = parts.next()?.parse().ok()?;
    let line: u32 = parts.next()?.parse().ok()?;
    let file = parts.next()?;
    (!file.is_empty()).then(|| (file.to_string(), line))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_lines_are_located() {
        let m = log_message(
            5,
            "shows/catch.yaml:12:7: error: guard `x > 1`: unknown variable",
        );
        assert_eq!(
            (m.file.as_str(), m.line, m.level),
            ("shows/catch.yaml", 12, 4)
        );
        let m = log_message(5, "wait -> settle (ball_incoming)");
        assert_eq!((m.file.as_str(), m.line, m.level), ("", 0, 2));
    }
}
