//! A PrimeSense / Asus Xtion RGB-D camera through OpenNI2:
//! `--camera openni2[:URI]`, built with the cargo feature `openni2`
//! (Debian's `libopenni2-dev`, and `OPENNI2_REDIST` set to the folder with
//! `libOpenNI2.so`; docs/HARDWARE.md).
//!
//! The device is opened, and its colour and depth streams started, on a
//! thread of its own: OpenNI2's handles stay on the thread that made them.
//! The streams run at the show's `camera.yaml` resolution and 30 Hz, with
//! depth registered to the colour image and in millimetres (`camera.yaml`
//! must say `depth_unit_m: 0.001`). The thread waits for a depth frame at
//! most 100 ms at a time (so a stop is never kept waiting), reads the colour
//! frame beside it, and sends the pair as an observation stamped with the
//! engine's clock: captured [`EXPOSURE_TO_HOST_NS`] before it arrived,
//! available on arrival. A camera that sends nothing for
//! [`SILENT_FAIL_NS`] is a sensor outage: reported once (an observation
//! with its error), the loop keeps ticking and the show sees no ball until
//! frames come back.
//!
//! Not tested against a device (none was at hand); the tests check that a
//! build with the feature reports a missing camera clearly.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{self, Receiver, Sender};
use openni2::{Device, OniDepthPixel, OniRGB888Pixel, SensorType, Status};

use crate::perception::{CameraModel, RgbdFrame};
use crate::runtime::{Clock, Observation, SensorMsg};

/// An assumed delay from exposure to the frame reaching the host (USB 2,
/// one frame of buffering).
pub const EXPOSURE_TO_HOST_NS: u64 = 40_000_000;
/// How long the camera may send nothing before the outage is reported.
pub const SILENT_FAIL_NS: u64 = 2_000_000_000;
/// How long opening the device may take.
const OPEN_WAIT: Duration = Duration::from_secs(15);

/// Why the camera could not be used.
#[derive(Debug, thiserror::Error)]
pub enum OpenNi2Error {
    #[error("OpenNI2: {0}")]
    Device(String),
    #[error(
        "the camera's camera.yaml says {width}x{height} with depth_unit_m {unit}: an OpenNI2 camera needs its stream's size (640x480 or 320x240) and depth_unit_m: 0.001"
    )]
    Model { width: u32, height: u32, unit: f64 },
}

fn device_error(what: &str, s: Status) -> String {
    format!("{what}: {s}")
}

/// A running OpenNI2 camera.
pub struct OpenNi2 {
    /// The frames, for the perception stage.
    pub frames: Receiver<SensorMsg>,
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
}

impl OpenNi2 {
    /// Opens the camera at `uri` (the first one found if `None`) at the
    /// size `camera` gives, and starts sending frames.
    pub fn open(
        uri: Option<&str>,
        camera: &CameraModel,
        clock: Arc<dyn Clock>,
    ) -> Result<OpenNi2, OpenNi2Error> {
        let size_ok = matches!((camera.width, camera.height), (640, 480) | (320, 240));
        if !size_ok || (camera.depth_unit_m - 0.001).abs() > 1e-9 {
            return Err(OpenNi2Error::Model {
                width: camera.width,
                height: camera.height,
                unit: camera.depth_unit_m,
            });
        }
        let (tx, frames) = channel::bounded::<SensorMsg>(8);
        let (ready_tx, ready_rx) = channel::bounded::<Result<(), String>>(1);
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let uri = uri.map(str::to_string);
        let (w, h) = (camera.width, camera.height);
        let join = std::thread::Builder::new()
            .name("openni2".into())
            .spawn(move || stream(uri.as_deref(), (w, h), &clock, &tx, &ready_tx, &flag))
            .map_err(|e| OpenNi2Error::Device(format!("cannot start its thread: {e}")))?;
        let opened = ready_rx
            .recv_timeout(OPEN_WAIT)
            .map_err(|_| OpenNi2Error::Device("the camera did not open within 15 s".into()))
            .and_then(|r| r.map_err(OpenNi2Error::Device));
        let cam = OpenNi2 {
            frames,
            stop,
            join: Some(join),
        };
        opened.map(|_| cam)
    }
}

impl Drop for OpenNi2 {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// The camera's thread: open, stream, close.
fn stream(
    uri: Option<&str>,
    (w, h): (u32, u32),
    clock: &Arc<dyn Clock>,
    tx: &Sender<SensorMsg>,
    ready: &Sender<Result<(), String>>,
    stop: &AtomicBool,
) {
    if let Err(s) = openni2::init() {
        let _ = ready.send(Err(device_error("cannot start OpenNI2", s)));
        return;
    }
    let device = match uri {
        Some(u) => Device::open_uri(u),
        None => Device::open_default(),
    };
    let device = match device {
        Ok(d) => d,
        Err(s) => {
            let _ = ready.send(Err(device_error(
                "no camera could be opened (is it plugged in, and is its driver installed?)",
                s,
            )));
            openni2::shutdown();
            return;
        }
    };
    let started = (|| -> Result<_, String> {
        let depth = device
            .create_stream(SensorType::DEPTH)
            .map_err(|s| device_error("no depth stream", s))?;
        let color = device
            .create_stream(SensorType::COLOR)
            .map_err(|s| device_error("no colour stream", s))?;
        for (stream, format) in [
            (&depth, openni2::PixelFormat::DEPTH_1_MM),
            (&color, openni2::PixelFormat::RGB888),
        ] {
            stream
                .set_video_mode(openni2::VideoMode {
                    pixel_format: format,
                    resolution_x: w as i32,
                    resolution_y: h as i32,
                    fps: 30,
                })
                .map_err(|s| device_error(&format!("the camera has no {w}x{h} 30 Hz mode"), s))?;
        }
        let _ = device.set_image_registration(true);
        depth
            .start()
            .and_then(|_| color.start())
            .map_err(|s| device_error("the streams would not start", s))?;
        Ok((depth, color))
    })();
    let (depth, color) = match started {
        Ok(s) => s,
        Err(e) => {
            let _ = ready.send(Err(e));
            openni2::shutdown();
            return;
        }
    };
    let _ = ready.send(Ok(()));
    let mut last_frame_ns = clock.now_ns();
    let mut silent = false;
    while !stop.load(Ordering::Relaxed) {
        let mut handle = depth.handle();
        let mut index = 0;
        // SAFETY: one valid stream handle, and an index to write.
        let waited = unsafe { openni2_sys::oniWaitForAnyStream(&mut handle, 1, &mut index, 100) };
        if waited != openni2_sys::ONI_STATUS_OK {
            // A camera lost mid-run is a sensor outage: said once, and the
            // loop keeps ticking with no ball until frames come back.
            let now = clock.now_ns();
            if !silent && now.saturating_sub(last_frame_ns) > SILENT_FAIL_NS {
                silent = true;
                let mut o = Observation::new(now, now, None);
                o.frame_error = Some(format!(
                    "the camera has sent nothing for {:.0} s (unplugged, or its USB link lost?); waiting for it",
                    SILENT_FAIL_NS as f64 * 1e-9
                ));
                if tx.send(SensorMsg::Observation(Box::new(o))).is_err() {
                    break;
                }
            }
            continue;
        }
        silent = false;
        let (d, c) = match (
            depth.read_frame::<OniDepthPixel>(),
            color.read_frame::<OniRGB888Pixel>(),
        ) {
            (Ok(d), Ok(c)) => (d, c),
            _ => continue,
        };
        let now = clock.now_ns();
        last_frame_ns = now;
        let capture_ns = now.saturating_sub(EXPOSURE_TO_HOST_NS);
        let mut o = Observation::new(capture_ns, now, None);
        if d.dimensions() == (w as u16, h as u16) && c.dimensions() == (w as u16, h as u16) {
            let mut frame = RgbdFrame::blank(w, h);
            for (out, p) in frame.color_bgr.chunks_exact_mut(3).zip(c.pixels()) {
                out.copy_from_slice(&[p.b, p.g, p.r]);
            }
            frame.depth_raw.copy_from_slice(d.pixels());
            o.frame = Some(Arc::new(frame));
        } else {
            o.frame_error = Some(format!(
                "the camera sent {:?} and {:?} frames, not {w}x{h}",
                d.dimensions(),
                c.dimensions()
            ));
        }
        match tx.send_timeout(
            SensorMsg::Observation(Box::new(o)),
            Duration::from_millis(100),
        ) {
            Ok(()) | Err(channel::SendTimeoutError::Timeout(_)) => {}
            Err(channel::SendTimeoutError::Disconnected(_)) => break,
        }
    }
    depth.stop();
    color.stop();
    drop((depth, color));
    device.close();
    openni2::shutdown();
}
