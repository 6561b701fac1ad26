//! ROS 2 camera topics as a camera source: `--camera ros2[:NAMESPACE]`,
//! and another host's observations: `--camera ros2-observations`.
//!
//! [`Ros2Camera`] subscribes to a camera driver's colour image, its depth
//! image aligned to colour, and the colour camera's camera_info (the
//! intrinsics come from it; where the camera stands comes from the show's
//! camera.yaml). The default namespace and names are realsense-ros's;
//! openni2_camera's are given with [`Ros2Topics`]. Colour and depth are
//! paired by header stamp within half a frame period (sensor-data QoS:
//! best effort, the newest few). A frame's capture time is its header
//! stamp, moved to our clock by a [`StampWatch`]; stale frames and frames
//! from the future are dropped and counted. A publisher that goes quiet is
//! an outage (the show goes on without the camera, said once), and an
//! image whose size, encoding or row length does not fit is refused for
//! that frame, with its reason.
//!
//! [`Ros2Observations`] takes what `skyshow perceive --publish ros2` sends
//! from the camera's host (vision_msgs/Detection3DArray on
//! `/skyshow/observations`): balls and the head, no images.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crossbeam::channel::{self, Receiver, Sender};
use nalgebra::Vector3;

use crate::clock::Clock;
use crate::perception::observation::{Observation, SensorMsg};
use crate::perception::{BallDetection, CameraModel, RgbdFrame};
use crate::ros2::msg::{CameraInfo, Detection3DArray, Image};
use crate::ros2::stamps::{ClockNote, StampWatch, Verdict, unix_now_ns};
use crate::ros2::{Ros2Config, Ros2Error, info_qos, join, sensor_qos, subscription};

/// realsense-ros's camera namespace.
pub const DEFAULT_NAMESPACE: &str = "/camera/camera";
/// The observations' topic between two hosts.
pub const OBSERVATIONS_TOPIC: &str = crate::ros2::observations::TOPIC;
/// The class of a detection that is the guest's head.
pub const HEAD_CLASS: &str = crate::ros2::observations::HEAD_CLASS;
/// The largest image side taken (pixels).
pub const IMAGE_SIDE_MAX: u32 = 4096;
/// The most detections one observation may carry.
pub const DETECTIONS_MAX: usize = 64;
/// No frame for this long is an outage.
pub const OUTAGE_AFTER: Duration = Duration::from_secs(1);
/// A frame older than this (after the clock offset) is stale.
pub const STALE_AFTER_NS: u64 = 250_000_000;
/// A frame ahead of our clock by more than this is from the future.
pub const FUTURE_BY_NS: u64 = 50_000_000;
/// Farther than this from the world's origin is not a ball in the room.
pub const POSITION_MAX_M: f64 = 100.0;

/// Errors that keep a ROS 2 source from starting.
#[derive(Debug, thiserror::Error)]
pub enum Ros2CameraError {
    #[error("{0}")]
    Dds(#[from] Ros2Error),
    #[error(
        "no camera_info on {topic} within {wait_s:.0} s (ROS_DOMAIN_ID {domain}): is the camera's node running, on this domain and network? (topics: --ros2-color, --ros2-depth, --ros2-info)"
    )]
    NoInfo {
        topic: String,
        wait_s: f64,
        domain: u16,
    },
    #[error("the camera_info on {topic} cannot be used: {why}")]
    BadInfo { topic: String, why: String },
    #[error("cannot start the ROS 2 camera's thread: {0}")]
    Thread(std::io::Error),
}

/// The three topics a camera source reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Topics {
    pub color: String,
    pub depth: String,
    pub info: String,
}

impl Ros2Topics {
    /// realsense-ros's names below `namespace`; `color`, `depth`, `info`
    /// replace them (relative to the namespace, or absolute).
    pub fn new(
        namespace: Option<&str>,
        color: Option<&str>,
        depth: Option<&str>,
        info: Option<&str>,
    ) -> Ros2Topics {
        let ns = namespace.unwrap_or(DEFAULT_NAMESPACE);
        Ros2Topics {
            color: join(ns, color.unwrap_or("color/image_raw")),
            depth: join(ns, depth.unwrap_or("aligned_depth_to_color/image_raw")),
            info: join(ns, info.unwrap_or("color/camera_info")),
        }
    }
}

/// Lines worth printing that a source's thread found (the clock offset,
/// outages), taken by the console.
pub type Notes = Arc<Mutex<Vec<String>>>;

/// What a ROS 2 camera's thread took, and what it cost.
#[derive(Debug, Default)]
pub struct CameraCounts {
    pub color_images: AtomicU64,
    pub depth_images: AtomicU64,
    /// Pairs handed to perception.
    pub frames: AtomicU64,
    /// Images refused (size, encoding, rows, stamp).
    pub refused: AtomicU64,
    pub stale: AtomicU64,
    pub future: AtomicU64,
    /// The thread's CPU time, nanoseconds (converting and pairing; the
    /// DDS library's own receiving threads are not in it).
    pub cpu_ns: AtomicU64,
}

impl CameraCounts {
    /// One line for the end of a run.
    pub fn line(&self, topics: &Ros2Topics) -> String {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let (c, d, f) = (
            g(&self.color_images),
            g(&self.depth_images),
            g(&self.frames),
        );
        format!(
            "ros2 camera: {c} colour and {d} depth images on {} and {}, {f} frames paired ({} colour and {} depth left unpaired), {} refused, {} stale, {} from the future; the camera thread used {:.1} ms of CPU a frame",
            topics.color,
            topics.depth,
            c.saturating_sub(f),
            d.saturating_sub(f),
            g(&self.refused),
            g(&self.stale),
            g(&self.future),
            g(&self.cpu_ns) as f64 * 1e-6 / (f.max(1)) as f64
        )
    }
}

/// A ROS 2 camera, streaming.
pub struct Ros2Camera {
    pub frames: Receiver<SensorMsg>,
    pub counts: Arc<CameraCounts>,
    /// The intrinsics from camera_info, the pose from the show's camera.
    pub camera: CameraModel,
    pub topics: Ros2Topics,
    pub notes: Notes,
    stop: Arc<AtomicBool>,
    join: Option<std::thread::JoinHandle<()>>,
}

/// The camera model a camera_info gives, standing where `pose_from` does.
pub fn camera_from_info(info: &CameraInfo, pose_from: &CameraModel) -> Result<CameraModel, String> {
    let (w, h) = (info.width, info.height);
    if !(16..=IMAGE_SIDE_MAX).contains(&w) || !(16..=IMAGE_SIDE_MAX).contains(&h) {
        return Err(format!(
            "its image is {w}x{h} (16 to {IMAGE_SIDE_MAX} pixels a side expected)"
        ));
    }
    let k = info.k;
    if k.iter().any(|x| !x.is_finite()) {
        return Err("its matrix k holds a number that is not finite".into());
    }
    let (fx, fy, cx, cy) = (k[0], k[4], k[2], k[5]);
    let fits = |f: f64| f > 0.1 * f64::from(w) && f < 100.0 * f64::from(w);
    if !fits(fx) || !fits(fy) {
        return Err(format!(
            "its focal lengths fx {fx}, fy {fy} px do not fit a {w}-pixel-wide image"
        ));
    }
    if !(0.0..=f64::from(w)).contains(&cx) || !(0.0..=f64::from(h)).contains(&cy) {
        return Err(format!(
            "its principal point ({cx}, {cy}) px lies outside the {w}x{h} image"
        ));
    }
    Ok(CameraModel {
        width: w,
        height: h,
        fx,
        fy,
        cx,
        cy,
        depth_unit_m: 0.001,
        fps: pose_from.fps,
        camera_to_world: pose_from.camera_to_world,
        registration: None,
    })
}

/// The colour image as BGR rows, or why it does not fit `camera`.
pub fn color_bgr(img: &Image, camera: &CameraModel) -> Result<Vec<u8>, String> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let swap = match img.encoding.as_str() {
        "bgr8" => false,
        "rgb8" => true,
        other => {
            return Err(format!(
                "a colour image in `{}` (bgr8 or rgb8 expected)",
                crate::diag::quote_n(other, 40)
            ));
        }
    };
    let step = fit_rows(img, w, h, 3)?;
    let mut out = Vec::with_capacity(w * h * 3);
    for row in img.data.chunks(step).take(h) {
        for px in row[..w * 3].chunks_exact(3) {
            if swap {
                out.extend_from_slice(&[px[2], px[1], px[0]]);
            } else {
                out.extend_from_slice(px);
            }
        }
    }
    Ok(out)
}

/// The depth image in millimetres (0: no reading), or why it does not fit.
pub fn depth_mm(img: &Image, camera: &CameraModel) -> Result<Vec<u16>, String> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let big = img.is_bigendian != 0;
    let mut out = Vec::with_capacity(w * h);
    match img.encoding.as_str() {
        "16UC1" | "mono16" => {
            let step = fit_rows(img, w, h, 2)?;
            for row in img.data.chunks(step).take(h) {
                for b in row[..w * 2].chunks_exact(2) {
                    let v = [b[0], b[1]];
                    out.push(if big {
                        u16::from_be_bytes(v)
                    } else {
                        u16::from_le_bytes(v)
                    });
                }
            }
        }
        "32FC1" => {
            let step = fit_rows(img, w, h, 4)?;
            for row in img.data.chunks(step).take(h) {
                for b in row[..w * 4].chunks_exact(4) {
                    let v = [b[0], b[1], b[2], b[3]];
                    let m = if big {
                        f32::from_be_bytes(v)
                    } else {
                        f32::from_le_bytes(v)
                    };
                    // NaN, infinities and nonsense are "no reading".
                    let mm = f64::from(m) * 1000.0;
                    out.push(if mm.is_finite() && (1.0..65535.0).contains(&mm) {
                        mm.round() as u16
                    } else {
                        0
                    });
                }
            }
        }
        other => {
            return Err(format!(
                "a depth image in `{}` (16UC1 in millimetres or 32FC1 in metres expected)",
                crate::diag::quote_n(other, 40)
            ));
        }
    }
    Ok(out)
}

/// Checks an image's size and rows; its row length in bytes.
fn fit_rows(img: &Image, w: usize, h: usize, bytes_per_px: usize) -> Result<usize, String> {
    if img.width as usize != w || img.height as usize != h {
        return Err(format!(
            "a {}x{} image, not the camera_info's {w}x{h}",
            img.width, img.height
        ));
    }
    let step = img.step as usize;
    if step < w * bytes_per_px {
        return Err(format!(
            "rows of {step} bytes, shorter than {w} pixels of {bytes_per_px} bytes"
        ));
    }
    if img.data.len() < step * (h - 1) + w * bytes_per_px {
        return Err(format!(
            "{} bytes of data, fewer than {h} rows of {step} bytes",
            img.data.len()
        ));
    }
    Ok(step)
}

/// An image waiting for its partner.
struct Pending<T> {
    stamp_ns: u64,
    data: T,
}

/// Colour and depth paired by stamp.
struct Pairer {
    colors: VecDeque<Pending<Vec<u8>>>,
    depths: VecDeque<Pending<Vec<u16>>>,
    half_period_ns: u64,
}

impl Pairer {
    const KEEP: usize = 4;

    fn new(fps: f64) -> Pairer {
        Pairer {
            colors: VecDeque::new(),
            depths: VecDeque::new(),
            half_period_ns: (0.5e9 / fps.clamp(1.0, 240.0)) as u64,
        }
    }

    /// A pair, once both halves of a frame are in.
    fn take(&mut self) -> Option<(u64, Vec<u8>, Vec<u16>)> {
        while self.colors.len() > Self::KEEP {
            self.colors.pop_front();
        }
        while self.depths.len() > Self::KEEP {
            self.depths.pop_front();
        }
        for (ci, c) in self.colors.iter().enumerate() {
            if let Some(di) = self
                .depths
                .iter()
                .position(|d| d.stamp_ns.abs_diff(c.stamp_ns) <= self.half_period_ns)
            {
                let stamp = c.stamp_ns;
                // Everything older than the pair has lost its partner.
                let c = self.colors.drain(..=ci).next_back()?;
                let d = self.depths.drain(..=di).next_back()?;
                return Some((stamp, c.data, d.data));
            }
        }
        None
    }
}

impl Ros2Camera {
    /// Subscribes to `topics`, waits up to `info_wait` for a camera_info,
    /// and streams frames stamped on `clock` (standing where `pose_from`
    /// says).
    pub fn open(
        config: &Ros2Config,
        topics: Ros2Topics,
        pose_from: &CameraModel,
        clock: Arc<dyn Clock>,
        info_wait: Duration,
    ) -> Result<Ros2Camera, Ros2CameraError> {
        let mut node = config.node("skyshow_camera")?;
        let color = subscription::<Image>(&mut node, &topics.color, sensor_qos())?;
        let depth = subscription::<Image>(&mut node, &topics.depth, sensor_qos())?;
        let info = subscription::<CameraInfo>(&mut node, &topics.info, info_qos())?;
        let start = Instant::now();
        let camera = loop {
            if let Ok(Some((i, _))) = info.take() {
                break camera_from_info(&i, pose_from).map_err(|why| Ros2CameraError::BadInfo {
                    topic: topics.info.clone(),
                    why,
                })?;
            }
            if start.elapsed() >= info_wait {
                return Err(Ros2CameraError::NoInfo {
                    topic: topics.info.clone(),
                    wait_s: info_wait.as_secs_f64(),
                    domain: config.domain_id,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let (tx, frames) = channel::bounded::<SensorMsg>(8);
        let stop = Arc::new(AtomicBool::new(false));
        let notes: Notes = Arc::new(Mutex::new(Vec::new()));
        let counts = Arc::new(CameraCounts::default());
        let stream = CameraStream {
            counts: counts.clone(),
            camera: camera.clone(),
            topics: topics.clone(),
            link: Link {
                clock,
                tx,
                notes: notes.clone(),
            },
            unix_at_zero_ns: 0,
        };
        let flag = stop.clone();
        let join = std::thread::Builder::new()
            .name("ros2-camera".into())
            .spawn(move || {
                let _node = node;
                stream.run(&color, &depth, &flag)
            })
            .map_err(Ros2CameraError::Thread)?;
        Ok(Ros2Camera {
            frames,
            counts,
            camera,
            topics,
            notes,
            stop,
            join: Some(join),
        })
    }
}

impl Drop for Ros2Camera {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            crate::clock::join_within(j, Duration::from_secs(2));
        }
    }
}

/// The camera thread's state.
struct CameraStream {
    counts: Arc<CameraCounts>,
    camera: CameraModel,
    topics: Ros2Topics,
    link: Link,
    unix_at_zero_ns: u64,
}

/// A source thread's way to the loop: its channel, its clock, its notes.
struct Link {
    clock: Arc<dyn Clock>,
    tx: Sender<SensorMsg>,
    notes: Notes,
}

impl Link {
    fn note(&self, text: String) {
        self.notes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(text);
    }

    /// An observation, now, that says why there is no frame.
    fn unusable(&self, why: String) -> SensorMsg {
        let now = self.clock.now_ns();
        let mut o = Observation::new(now, now, None);
        o.frame_error = Some(why);
        SensorMsg::Observation(Box::new(o))
    }

    /// False once the loop's end is gone.
    fn send(&self, m: SensorMsg) -> bool {
        !matches!(
            self.tx.send_timeout(m, Duration::from_millis(100)),
            Err(channel::SendTimeoutError::Disconnected(_))
        )
    }

    /// Says the clock notes `watch` made since the `said` first.
    fn say_clock_notes(&self, watch: &StampWatch, said: &mut usize, whose: &str) {
        for n in &watch.notes[*said..] {
            self.note(describe_note(n, whose));
        }
        *said = watch.notes.len();
    }
}

impl CameraStream {
    fn run(
        mut self,
        color: &ros2_client::Subscription<Image>,
        depth: &ros2_client::Subscription<Image>,
        stop: &AtomicBool,
    ) {
        self.unix_at_zero_ns = unix_now_ns().saturating_sub(self.link.clock.now_ns());
        let mut watch = StampWatch::new(STALE_AFTER_NS, FUTURE_BY_NS);
        let mut pairer = Pairer::new(self.camera.fps);
        let mut last_frame = Instant::now();
        let mut out = false;
        let mut said_notes = 0;
        let cpu_at_start = crate::clock::thread_cpu_ns();
        while !stop.load(Ordering::Relaxed) {
            let mut got = false;
            for (is_color, sub) in [(true, color), (false, depth)] {
                while let Ok(Some((img, _))) = sub.take() {
                    got = true;
                    let n = if is_color {
                        &self.counts.color_images
                    } else {
                        &self.counts.depth_images
                    };
                    n.fetch_add(1, Ordering::Relaxed);
                    let Some(stamp) = img.header.stamp.to_unix_ns() else {
                        let m = self.link.unusable(format!(
                            "an image on {} with a malformed stamp",
                            self.which(is_color)
                        ));
                        if !self.link.send(m) {
                            return;
                        }
                        continue;
                    };
                    let converted = if is_color {
                        color_bgr(&img, &self.camera).map(|c| {
                            pairer.colors.push_back(Pending {
                                stamp_ns: stamp,
                                data: c,
                            })
                        })
                    } else {
                        depth_mm(&img, &self.camera).map(|d| {
                            pairer.depths.push_back(Pending {
                                stamp_ns: stamp,
                                data: d,
                            })
                        })
                    };
                    if let Err(why) = converted {
                        self.counts.refused.fetch_add(1, Ordering::Relaxed);
                        let m = self
                            .link
                            .unusable(format!("{} sent {why}", self.which(is_color)));
                        if !self.link.send(m) {
                            return;
                        }
                    }
                }
            }
            while let Some((stamp, color_bgr, depth_raw)) = pairer.take() {
                last_frame = Instant::now();
                self.counts.cpu_ns.store(
                    crate::clock::thread_cpu_ns().saturating_sub(cpu_at_start),
                    Ordering::Relaxed,
                );
                if out {
                    out = false;
                    self.link.note(format!(
                        "ros2 camera: frames again on {} after an outage",
                        self.topics.color
                    ));
                }
                let verdict = watch.judge(stamp, unix_now_ns());
                self.link
                    .say_clock_notes(&watch, &mut said_notes, "the camera");
                let m = match verdict {
                    Verdict::Fresh {
                        capture_unix_ns, ..
                    } => {
                        self.counts.frames.fetch_add(1, Ordering::Relaxed);
                        let capture_ns = capture_unix_ns.saturating_sub(self.unix_at_zero_ns);
                        let now = self.link.clock.now_ns();
                        let mut o = Observation::new(capture_ns.min(now), now, None);
                        o.frame = Some(Arc::new(RgbdFrame {
                            width: self.camera.width,
                            height: self.camera.height,
                            color_bgr,
                            depth_raw,
                        }));
                        SensorMsg::Observation(Box::new(o))
                    }
                    Verdict::Stale { age_ns } => {
                        self.counts.stale.fetch_add(1, Ordering::Relaxed);
                        self.link.unusable(format!(
                            "stale by {:.0} ms, dropped ({} stale, {} from the future so far)",
                            age_ns as f64 * 1e-6,
                            watch.stale,
                            watch.future
                        ))
                    }
                    Verdict::Future { ahead_ns } => {
                        self.counts.future.fetch_add(1, Ordering::Relaxed);
                        self.link.unusable(format!(
                                "stamped {:.0} ms ahead of this clock, dropped ({} stale, {} from the future so far)",
                                ahead_ns as f64 * 1e-6,
                                watch.stale,
                                watch.future
                            ),
                        )
                    }
                };
                if !self.link.send(m) {
                    return;
                }
            }
            if !out && last_frame.elapsed() >= OUTAGE_AFTER {
                out = true;
                let why = format!(
                    "no frames on {} and {} for {:.1} s (the camera's publisher is gone?); the show goes on without the camera",
                    self.topics.color,
                    self.topics.depth,
                    OUTAGE_AFTER.as_secs_f64()
                );
                self.link.note(format!("ros2 camera: {why}"));
                let m = self.link.unusable(why);
                if !self.link.send(m) {
                    return;
                }
            }
            if !got {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }

    fn which(&self, is_color: bool) -> &str {
        if is_color {
            &self.topics.color
        } else {
            &self.topics.depth
        }
    }
}

/// A clock note as a console line.
pub fn describe_note(n: &ClockNote, whose: &str) -> String {
    match n {
        ClockNote::Learnt {
            offset_ns,
            latency_ns,
            in_step,
            again,
        } => {
            let again = if *again {
                " again (its clock jumped)"
            } else {
                ""
            };
            if *in_step {
                format!(
                    "ros2: {whose}'s stamps are on this clock{again}: frames arrive {:.1} ms after their capture",
                    *latency_ns as f64 * 1e-6
                )
            } else {
                format!(
                    "ros2: {whose}'s stamps run {:.3} s {} this clock{again} (a replayed bag, or hosts not kept in step by chrony or PTP): moved by that much; the fastest came {:.1} ms after its stamp",
                    offset_ns.unsigned_abs() as f64 * 1e-9,
                    if *offset_ns < 0 { "ahead of" } else { "behind" },
                    *latency_ns as f64 * 1e-6
                )
            }
        }
        ClockNote::Refined { offset_ns, by_ns } => format!(
            "ros2: {whose}'s messages came {:.0} ms faster than the first ones: its stamps are now taken to run {:.3} s {} this clock",
            *by_ns as f64 * 1e-6,
            offset_ns.unsigned_abs() as f64 * 1e-9,
            if *offset_ns < 0 { "ahead of" } else { "behind" }
        ),
    }
}

/// Another host's observations: `--camera ros2-observations`.
pub struct Ros2Observations {
    pub frames: Receiver<SensorMsg>,
    pub notes: Notes,
    stop: Arc<AtomicBool>,
    join: Option<std::thread::JoinHandle<()>>,
}

/// An observation from a Detection3DArray, or why it cannot be one.
pub fn observation_balls(
    msg: &Detection3DArray,
) -> Result<(Vec<BallDetection>, Option<Vector3<f64>>), String> {
    if msg.detections.len() > DETECTIONS_MAX {
        return Err(format!(
            "{} detections in one observation (at most {DETECTIONS_MAX})",
            msg.detections.len()
        ));
    }
    let mut balls = Vec::new();
    let mut head = None;
    for d in &msg.detections {
        let Some(r) = d.results.first() else {
            return Err("a detection with no result".into());
        };
        let p = r.pose.pose.position;
        if !p.is_finite() || p.to_m().norm() > POSITION_MAX_M {
            return Err(format!(
                "a detection at ({}, {}, {}) m: not a place in the room",
                p.x, p.y, p.z
            ));
        }
        let class = &r.hypothesis.class_id;
        let name_ok = !class.is_empty()
            && class.len() <= 64
            && class
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !name_ok {
            return Err(format!(
                "a detection of class `{}` (a colour's name or `head` expected)",
                crate::diag::quote_n(class, 64)
            ));
        }
        if class == HEAD_CLASS {
            head = Some(p.to_m());
        } else {
            balls.push(BallDetection {
                color: class.clone(),
                pos_m: p.to_m(),
                u_px: 0.0,
                v_px: 0.0,
                radius_px: 0.0,
                depth_pixels: 0,
            });
        }
    }
    Ok((balls, head))
}

impl Ros2Observations {
    /// Subscribes to [`OBSERVATIONS_TOPIC`]; observations are stamped on
    /// `clock`, those older than `stale_after_ns` dropped.
    pub fn open(
        config: &Ros2Config,
        clock: Arc<dyn Clock>,
        stale_after_ns: u64,
    ) -> Result<Ros2Observations, Ros2CameraError> {
        let mut node = config.node("skyshow_observations")?;
        let sub = subscription::<Detection3DArray>(
            &mut node,
            OBSERVATIONS_TOPIC,
            crate::ros2::state_qos(),
        )?;
        let (tx, frames) = channel::bounded::<SensorMsg>(16);
        let stop = Arc::new(AtomicBool::new(false));
        let notes: Notes = Arc::new(Mutex::new(Vec::new()));
        let (flag, n) = (stop.clone(), notes.clone());
        let join = std::thread::Builder::new()
            .name("ros2-observations".into())
            .spawn(move || {
                let _node = node;
                let link = Link {
                    clock,
                    tx,
                    notes: n,
                };
                stream_observations(&sub, &link, &flag, stale_after_ns)
            })
            .map_err(Ros2CameraError::Thread)?;
        Ok(Ros2Observations {
            frames,
            notes,
            stop,
            join: Some(join),
        })
    }
}

impl Drop for Ros2Observations {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            crate::clock::join_within(j, Duration::from_secs(2));
        }
    }
}

fn stream_observations(
    sub: &ros2_client::Subscription<Detection3DArray>,
    link: &Link,
    stop: &AtomicBool,
    stale_after_ns: u64,
) {
    let clock = &link.clock;
    let unix_at_zero = unix_now_ns().saturating_sub(clock.now_ns());
    let mut watch = StampWatch::new(stale_after_ns, FUTURE_BY_NS);
    let mut said = 0;
    let mut last = Instant::now();
    let mut out = false;
    let mut newest_capture_ns = 0u64;
    let mut out_of_order = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let msg = match sub.take() {
            Ok(Some((m, _))) => m,
            _ => {
                if !out && last.elapsed() >= OUTAGE_AFTER {
                    out = true;
                    let why = format!(
                        "no observations on {OBSERVATIONS_TOPIC} for {:.1} s (the perception host is gone?); the show goes on without them",
                        OUTAGE_AFTER.as_secs_f64()
                    );
                    link.note(format!("ros2: {why}"));
                    if !link.send(link.unusable(why)) {
                        return;
                    }
                }
                std::thread::sleep(Duration::from_millis(2));
                continue;
            }
        };
        last = Instant::now();
        if out {
            out = false;
            link.note(format!("ros2: observations again on {OBSERVATIONS_TOPIC}"));
        }
        let m = match (msg.header.stamp.to_unix_ns(), observation_balls(&msg)) {
            (None, _) => link.unusable("an observation with a malformed stamp".into()),
            (_, Err(why)) => link.unusable(format!("an observation refused: {why}")),
            (Some(stamp), Ok((balls, head))) => {
                let v = watch.judge(stamp, unix_now_ns());
                link.say_clock_notes(&watch, &mut said, "the perception host");
                match v {
                    Verdict::Fresh {
                        capture_unix_ns, ..
                    } if capture_unix_ns <= newest_capture_ns => {
                        out_of_order += 1;
                        link.unusable(format!(
                            "an observation out of order (captured before one already taken), dropped ({out_of_order} so far)"
                        ))
                    }
                    Verdict::Fresh {
                        capture_unix_ns, ..
                    } => {
                        newest_capture_ns = capture_unix_ns;
                        let now = clock.now_ns();
                        let capture = capture_unix_ns.saturating_sub(unix_at_zero).min(now);
                        let mut o = Observation::new(capture, now, None);
                        o.balls = balls;
                        o.head_m = head;
                        SensorMsg::Observation(Box::new(o))
                    }
                    Verdict::Stale { age_ns } => link.unusable(format!(
                        "an observation stale by {:.0} ms, dropped ({} so far)",
                        age_ns as f64 * 1e-6,
                        watch.stale
                    )),
                    Verdict::Future { ahead_ns } => link.unusable(format!(
                        "an observation {:.0} ms ahead of this clock, dropped ({} so far)",
                        ahead_ns as f64 * 1e-6,
                        watch.future
                    )),
                }
            }
        };
        if !link.send(m) {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> CameraModel {
        let mut c = CameraModel::xtion_looking_at(Vector3::new(0.0, -3.0, 1.5), Vector3::zeros());
        c.width = 4;
        c.height = 2;
        c
    }

    fn image(encoding: &str, step: u32, data: Vec<u8>) -> Image {
        Image {
            width: 4,
            height: 2,
            encoding: encoding.into(),
            step,
            data,
            ..Image::default()
        }
    }

    #[test]
    fn images_are_converted_and_misfits_refused() {
        let c = camera();
        let rgb: Vec<u8> = (0..24).collect();
        let bgr = color_bgr(&image("rgb8", 12, rgb.clone()), &c).unwrap();
        assert_eq!(&bgr[..6], &[2, 1, 0, 5, 4, 3]);
        assert_eq!(color_bgr(&image("bgr8", 12, rgb.clone()), &c).unwrap(), rgb);
        // Padded rows.
        let mut padded = vec![0u8; 16 * 2];
        padded[16] = 7;
        assert_eq!(color_bgr(&image("bgr8", 16, padded), &c).unwrap()[12], 7);
        assert!(color_bgr(&image("yuv422", 12, rgb.clone()), &c).is_err());
        assert!(color_bgr(&image("bgr8", 11, rgb.clone()), &c).is_err());
        assert!(color_bgr(&image("bgr8", 12, rgb[..20].to_vec()), &c).is_err());
        let mm: Vec<u8> = [1000u16, 0, 2500, 65535, 1, 2, 3, 4]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(
            depth_mm(&image("16UC1", 8, mm), &c).unwrap()[..3],
            [1000, 0, 2500]
        );
        let m: Vec<u8> = [1.25f32, f32::NAN, f32::INFINITY, -1.0, 70.0, 0.0, 0.5, 2.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(
            depth_mm(&image("32FC1", 16, m), &c).unwrap(),
            vec![1250, 0, 0, 0, 0, 0, 500, 2000]
        );
        let mut wrong = image("16UC1", 8, vec![0; 16]);
        wrong.width = 5;
        assert!(depth_mm(&wrong, &c).unwrap_err().contains("5x2"));
    }

    #[test]
    fn camera_info_gives_the_intrinsics_and_nonsense_is_refused() {
        let pose = camera();
        let mut info = CameraInfo {
            width: 640,
            height: 480,
            k: [615.0, 0.0, 320.5, 0.0, 615.5, 240.5, 0.0, 0.0, 1.0],
            ..CameraInfo::default()
        };
        let c = camera_from_info(&info, &pose).unwrap();
        assert_eq!((c.fx, c.fy, c.cx, c.cy), (615.0, 615.5, 320.5, 240.5));
        assert_eq!(c.camera_to_world, pose.camera_to_world);
        info.k[0] = f64::NAN;
        assert!(camera_from_info(&info, &pose).is_err());
        info.k[0] = 615.0;
        info.k[2] = 900.0;
        assert!(camera_from_info(&info, &pose).is_err());
        info.k[2] = 320.0;
        info.width = 100_000;
        assert!(camera_from_info(&info, &pose).is_err());
    }

    #[test]
    fn colour_and_depth_pair_by_stamp_within_half_a_frame() {
        let mut p = Pairer::new(30.0);
        p.colors.push_back(Pending {
            stamp_ns: 1_000_000_000,
            data: vec![1],
        });
        assert!(p.take().is_none());
        // 20 ms away: more than half a period at 30 Hz.
        p.depths.push_back(Pending {
            stamp_ns: 1_020_000_000,
            data: vec![9],
        });
        assert!(p.take().is_none());
        p.colors.push_back(Pending {
            stamp_ns: 1_033_000_000,
            data: vec![2],
        });
        p.depths.push_back(Pending {
            stamp_ns: 1_034_000_000,
            data: vec![3],
        });
        let (stamp, c, _) = p.take().unwrap();
        // The colour of 1.033 s pairs with the depth of 1.020 s (13 ms).
        assert_eq!((stamp, c), (1_033_000_000, vec![2]));
        assert_eq!(p.colors.len(), 0);
        assert_eq!(p.depths.len(), 1);
    }

    #[test]
    fn observations_from_the_network_are_checked() {
        use crate::ros2::msg::*;
        let det = |class: &str, x: f64| Detection3D {
            results: vec![ObjectHypothesisWithPose {
                hypothesis: ObjectHypothesis {
                    class_id: class.into(),
                    score: 1.0,
                },
                pose: PoseWithCovariance {
                    pose: Pose {
                        position: Point { x, y: 0.5, z: 1.0 },
                        ..Pose::default()
                    },
                    ..PoseWithCovariance::default()
                },
            }],
            ..Detection3D::default()
        };
        let ok = Detection3DArray {
            detections: vec![det("red", 0.1), det("head", 0.0)],
            ..Detection3DArray::default()
        };
        let (balls, head) = observation_balls(&ok).unwrap();
        assert_eq!(balls[0].color, "red");
        assert_eq!(head.unwrap().z, 1.0);
        for bad in [
            det("red", f64::NAN),
            det("red", 1e6),
            det("re d", 0.0),
            det("", 0.0),
        ] {
            let m = Detection3DArray {
                detections: vec![bad],
                ..Detection3DArray::default()
            };
            assert!(observation_balls(&m).is_err());
        }
        let flood = Detection3DArray {
            detections: vec![det("red", 0.0); 65],
            ..Detection3DArray::default()
        };
        assert!(observation_balls(&flood).is_err());
    }
}
