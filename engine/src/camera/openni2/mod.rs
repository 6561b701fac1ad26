//! PrimeSense / Asus Xtion cameras and their `.oni` recordings, through
//! OpenNI2: `--camera openni2[:URI]`, `--camera openni2:FILE.oni`.
//!
//! OpenNI2 runs in a reader process of its own ([`reader`], started as
//! `skyshow openni2-reader`), loaded at run time from Debian's
//! `libopenni2-0` ([`ffi`]): a driver that crashes on a damaged file takes
//! down the reader, and skyshow says so. The reader sends colour and depth
//! frame pairs down a pipe ([`protocol`]); this module checks everything it
//! reads there as untrusted input.
//!
//! - **A `.oni` file** ([`OniFile`]) plays through OpenNI2's own file driver,
//!   in the modes it was recorded in, depth in millimetres. Its frames go
//!   through the recording player (`camera::recording`): at the recorded
//!   pace in real time, frame by frame in lockstep with `--fast` (the same
//!   setpoints every run), the end of the file the end of the take. Frame
//!   times are the file's, checked by the rule of [`crate::stamps`] as they
//!   come; one that breaks it ends the take through the e-stop, named. The
//!   camera is the `camera.yaml` beside the file (`NAME.camera.yaml`, else
//!   `camera.yaml` in its folder), or else the file's own intrinsics (from
//!   its field of view) standing where the show's `camera.yaml` says; the
//!   depth is taken as registered to the colour, unless that `camera.yaml`
//!   has a `registration:` block, from which it is registered in software
//!   (`perception::register`).
//! - **A device** ([`OpenNi2Live`]) is asked for the show's camera size at
//!   30 Hz with registered depth; each frame is stamped on arrival, as
//!   captured [`EXPOSURE_TO_HOST_NS`] before. A camera that sends nothing
//!   for 2 s, or a reader that dies, is a sensor outage: said once, the loop
//!   keeps ticking and the show sees no ball.

pub mod ffi;
pub mod protocol;
pub mod reader;

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{self, Receiver, Sender};

use crate::clock::Clock;
use crate::perception::observation::{Observation, SensorMsg};
use crate::perception::register::register_depth;
use crate::perception::{CameraModel, RgbdFrame};
use crate::stamps::FrameTimes;

use super::recording::{FrameSupply, SuppliedFrame};
use protocol::{FramePair, Info, Msg};

/// An assumed delay from exposure to the frame reaching the host (USB 2,
/// one frame of buffering).
pub const EXPOSURE_TO_HOST_NS: u64 = 40_000_000;
/// How long opening a device or a file may take.
const OPEN_WAIT: Duration = Duration::from_secs(15);
/// How long a file's next frame may take to come.
const FRAME_WAIT: Duration = Duration::from_secs(10);
/// Lines of the reader's standard error kept for messages.
const STDERR_LINES: usize = 8;

/// Why the camera could not be used.
#[derive(Debug, thiserror::Error)]
pub enum OpenNi2Error {
    #[error("{0}")]
    Device(String),
    #[error("{0}")]
    Camera(String),
}

/// The reader process, and the thread reading its pipe.
struct ReaderProcess {
    child: Child,
    requests: Option<ChildStdin>,
    msgs: Receiver<Result<Msg, String>>,
    stderr: Arc<Mutex<VecDeque<String>>>,
    what: String,
}

impl ReaderProcess {
    /// Starts `exe openni2-reader` on `uri` and waits for its description.
    fn spawn(
        exe: &Path,
        uri: Option<&str>,
        size: (u32, u32),
    ) -> Result<(ReaderProcess, Info), OpenNi2Error> {
        let mut cmd = Command::new(exe);
        cmd.arg("openni2-reader").args([
            "--width",
            &size.0.to_string(),
            "--height",
            &size.1.to_string(),
        ]);
        if let Some(u) = uri {
            cmd.arg("--").arg(u);
        }
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                OpenNi2Error::Device(format!(
                    "cannot start the reader process ({}): {e}",
                    exe.display()
                ))
            })?;
        let stdout = child.stdout.take().expect("a piped stdout");
        let stderr_pipe = child.stderr.take().expect("a piped stderr");
        let (tx, msgs) = channel::bounded::<Result<Msg, String>>(4);
        std::thread::Builder::new()
            .name("openni2-pipe".into())
            .spawn(move || {
                let mut r = BufReader::with_capacity(1 << 20, stdout);
                loop {
                    let m = protocol::read(&mut r);
                    let last = !matches!(m, Ok(Some(_)));
                    let sent = match m {
                        Ok(Some(msg)) => tx.send(Ok(msg)),
                        Ok(None) => break,
                        Err(e) => tx.send(Err(e)),
                    };
                    if sent.is_err() || last {
                        break;
                    }
                }
            })
            .map_err(|e| OpenNi2Error::Device(format!("cannot start a thread: {e}")))?;
        let stderr = Arc::new(Mutex::new(VecDeque::new()));
        let tail = stderr.clone();
        let _ = std::thread::Builder::new()
            .name("openni2-stderr".into())
            .spawn(move || {
                for line in BufReader::new(stderr_pipe).lines().map_while(Result::ok) {
                    let mut t = tail.lock().unwrap_or_else(|p| p.into_inner());
                    if t.len() == STDERR_LINES {
                        t.pop_front();
                    }
                    t.push_back(crate::diag::quote(&line));
                }
            });
        let mut process = ReaderProcess {
            requests: child.stdin.take(),
            child,
            msgs,
            stderr,
            what: uri.map_or_else(|| "the first camera found".to_string(), crate::diag::quote),
        };
        loop {
            match process.recv(OPEN_WAIT) {
                Ok(Msg::Info(info)) => return Ok((process, info)),
                Ok(Msg::Note(_)) => {}
                Ok(Msg::Error(e)) => {
                    return Err(OpenNi2Error::Device(format!(
                        "OpenNI2: {}",
                        crate::diag::quote_n(&e, 600)
                    )));
                }
                Ok(other) => {
                    return Err(OpenNi2Error::Device(format!(
                        "the reader spoke out of turn ({other:?})"
                    )));
                }
                Err(e) => return Err(OpenNi2Error::Device(e)),
            }
        }
    }

    /// Asks a file's reader for its next frame pair.
    fn request_next(&mut self) -> Result<(), String> {
        let sent = self.requests.as_mut().map(|r| {
            r.write_all(&[protocol::REQUEST_NEXT])
                .and_then(|_| r.flush())
        });
        match sent {
            Some(Ok(())) => Ok(()),
            _ => Err(self.gone()),
        }
    }

    /// The next message, within `wait`; a reader that sends nothing in
    /// that time is stopped.
    fn recv(&mut self, wait: Duration) -> Result<Msg, String> {
        match self.recv_within(wait)? {
            Some(m) => Ok(m),
            None => {
                let _ = self.child.kill();
                Err(format!(
                    "the OpenNI2 reader of {} sent nothing for {:.0} s, and was stopped",
                    self.what,
                    wait.as_secs_f64()
                ))
            }
        }
    }

    /// The next message if one comes within `wait`.
    fn recv_within(&mut self, wait: Duration) -> Result<Option<Msg>, String> {
        match self.msgs.recv_timeout(wait) {
            Ok(Ok(m)) => Ok(Some(m)),
            Ok(Err(e)) => Err(format!("the OpenNI2 reader of {}: {e}", self.what)),
            Err(channel::RecvTimeoutError::Timeout) => Ok(None),
            Err(channel::RecvTimeoutError::Disconnected) => Err(self.gone()),
        }
    }

    /// Why the reader is gone: how it ended, and its last words.
    fn gone(&mut self) -> String {
        let mut status = None;
        for _ in 0..20 {
            if let Ok(Some(s)) = self.child.try_wait() {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(25));
        }
        let how = match status {
            Some(s) => {
                use std::os::unix::process::ExitStatusExt;
                match (s.code(), s.signal()) {
                    (_, Some(sig)) => format!(
                        "it crashed (signal {sig}{}): OpenNI2 fails on damaged files",
                        if sig == libc::SIGSEGV {
                            ", a segmentation fault"
                        } else {
                            ""
                        }
                    ),
                    (Some(c), _) => format!("it exited with code {c}"),
                    _ => "it ended".to_string(),
                }
            }
            None => "its pipe closed".to_string(),
        };
        let tail: Vec<String> = self
            .stderr
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
            .cloned()
            .collect();
        format!(
            "the OpenNI2 reader of {} stopped: {how}{}",
            self.what,
            if tail.is_empty() {
                String::new()
            } else {
                format!(" (it said: {})", tail.join(" / "))
            }
        )
    }
}

impl Drop for ReaderProcess {
    fn drop(&mut self) {
        if let Some(mut r) = self.requests.take() {
            let _ = r.write_all(&[protocol::REQUEST_QUIT]);
        }
        for _ in 0..20 {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A `.oni` file opened for playing.
pub struct OniFile {
    reader: ReaderProcess,
    path: PathBuf,
    camera: CameraModel,
    times: FrameTimes,
    /// What opened: the device's name, the modes, the frame count.
    pub info: Info,
    /// Frames the reader could not pair, over the take.
    pub unpaired: u64,
}

/// What `OniFile::open` found out, for the start of a run.
pub struct OniSetup {
    pub camera: CameraModel,
    /// Where the camera model came from, and which pose the run uses.
    pub camera_from: String,
    /// How the depth is registered.
    pub registration: String,
}

impl OniFile {
    /// Opens the recording at `path` through a reader started from
    /// `reader_exe`; `show_camera` stands in where no `camera.yaml` lies
    /// beside the file.
    pub fn open(
        path: &Path,
        reader_exe: &Path,
        show_camera: &CameraModel,
    ) -> Result<(OniFile, OniSetup), OpenNi2Error> {
        match std::fs::metadata(path) {
            Ok(m) if m.is_file() => {}
            Ok(_) => {
                return Err(OpenNi2Error::Camera(format!(
                    "{}: not a regular file (a folder, a device or a FIFO)",
                    crate::diag::quote_path(path)
                )));
            }
            Err(e) => {
                return Err(OpenNi2Error::Camera(format!(
                    "{}: cannot read the recording: {e}",
                    crate::diag::quote_path(path)
                )));
            }
        }
        let uri = path.to_string_lossy().into_owned();
        let (reader, info) = ReaderProcess::spawn(
            reader_exe,
            Some(&uri),
            (show_camera.width, show_camera.height),
        )?;
        if !info.file {
            return Err(OpenNi2Error::Camera(format!(
                "{}: OpenNI2 opened it as a device ({}), not a recording",
                crate::diag::quote_path(path),
                crate::diag::quote(&info.name)
            )));
        }
        let setup = file_camera(path, &info, show_camera)?;
        Ok((
            OniFile {
                reader,
                path: path.to_path_buf(),
                camera: setup.camera.clone(),
                times: FrameTimes::new(),
                info,
                unpaired: 0,
            },
            setup,
        ))
    }

    /// The frame pair as the engine's frame: depth registered in software
    /// if the camera says how.
    fn frame(&self, p: FramePair) -> RgbdFrame {
        let depth_raw = match &self.camera.registration {
            Some(reg) => register_depth(&p.depth_mm, reg, &self.camera),
            None => p.depth_mm,
        };
        RgbdFrame {
            width: self.camera.width,
            height: self.camera.height,
            color_bgr: p.color_bgr,
            depth_raw,
        }
    }
}

impl FrameSupply for OniFile {
    fn next_frame(&mut self) -> Result<Option<SuppliedFrame>, String> {
        self.reader.request_next()?;
        loop {
            match self.reader.recv(FRAME_WAIT)? {
                Msg::Frame(p) => {
                    self.unpaired += u64::from(p.unpaired);
                    let at = format!("{}: frame {}", crate::diag::quote_path(&self.path), p.index);
                    let p_us_s = p.depth_us as f64 / 1e6;
                    let offset_ns = self.times.check(p_us_s).map_err(|e| format!("{at}: {e}"))?;
                    let fits = p.width == self.info.depth.width
                        && p.height == self.info.depth.height
                        && p.width == self.info.color.width
                        && p.height == self.info.color.height;
                    let frame = if fits {
                        Ok(self.frame(p))
                    } else {
                        Err(format!(
                            "{at}: a {}x{} frame pair in a recording of {}x{}",
                            p.width, p.height, self.info.color.width, self.info.color.height
                        ))
                    };
                    return Ok(Some(SuppliedFrame {
                        offset_ns,
                        t_s: p_us_s,
                        frame,
                    }));
                }
                Msg::End => return Ok(None),
                Msg::Note(_) => {}
                Msg::Error(e) => {
                    return Err(format!(
                        "{}: {}",
                        crate::diag::quote_path(&self.path),
                        crate::diag::quote_n(&e, 600)
                    ));
                }
                Msg::Info(_) => return Err("the OpenNI2 reader described itself twice".into()),
            }
        }
    }
}

/// The camera model for a recording: the `camera.yaml` beside it, or the
/// file's own intrinsics where the show's camera stands.
fn file_camera(
    path: &Path,
    info: &Info,
    show_camera: &CameraModel,
) -> Result<OniSetup, OpenNi2Error> {
    let beside = [
        path.with_extension("camera.yaml"),
        path.parent().unwrap_or(Path::new(".")).join("camera.yaml"),
    ];
    let modes = format!(
        "depth {}x{} and colour {}x{} at {} Hz",
        info.depth.width, info.depth.height, info.color.width, info.color.height, info.depth.fps
    );
    let (camera, camera_from) = match beside.iter().find(|p| p.is_file()) {
        Some(p) => {
            let cam = CameraModel::load(p).map_err(OpenNi2Error::Camera)?;
            (cam, format!("the camera and its pose from {}", p.display()))
        }
        None => {
            let (w, h) = (info.color.width, info.color.height);
            let focal = |fov: f64, side: u32| {
                if fov > 0.1 && fov < 3.0 {
                    f64::from(side) / 2.0 / (fov / 2.0).tan()
                } else {
                    570.0 * f64::from(w) / 640.0
                }
            };
            let mut cam = show_camera.clone();
            cam.width = w;
            cam.height = h;
            cam.fx = focal(info.depth_hfov_rad, w);
            cam.fy = focal(info.depth_vfov_rad, h);
            cam.cx = (f64::from(w) - 1.0) / 2.0;
            cam.cy = (f64::from(h) - 1.0) / 2.0;
            cam.depth_unit_m = 0.001;
            cam.fps = f64::from(info.depth.fps.max(1));
            cam.registration = None;
            (
                cam,
                format!(
                    "the file's own intrinsics (f {:.0} px from its field of view), standing where the show's camera.yaml says: a recording from another room is not there; put {} beside it to say where it stood",
                    focal(info.depth_hfov_rad, w),
                    path.with_extension("camera.yaml").display()
                ),
            )
        }
    };
    if (camera.depth_unit_m - 0.001).abs() > 1e-9 {
        return Err(OpenNi2Error::Camera(format!(
            "{camera_from}: depth_unit_m must be 0.001 for an OpenNI2 recording (depth in millimetres), got {}",
            camera.depth_unit_m
        )));
    }
    let (dw, dh) = camera
        .registration
        .as_ref()
        .map_or((camera.width, camera.height), |r| (r.width, r.height));
    if (info.color.width, info.color.height) != (camera.width, camera.height)
        || (info.depth.width, info.depth.height) != (dw, dh)
    {
        return Err(OpenNi2Error::Camera(format!(
            "{}: the recording's streams are {modes}, but its camera ({camera_from}) says colour {}x{} and depth {dw}x{dh}: a recording plays in the modes it was made in",
            crate::diag::quote_path(path),
            camera.width,
            camera.height
        )));
    }
    let registration = match (&camera.registration, info.registration.as_str()) {
        (Some(_), _) => {
            "the depth is registered to the colour in software, from the camera's `registration:`"
                .to_string()
        }
        (None, "depth_to_color") => {
            "the depth was registered to the colour by the device".to_string()
        }
        (None, how) => format!(
            "the depth is taken as registered to the colour (the file's driver reports registration {}); a `registration:` block in its camera.yaml registers it in software",
            if how == "off" { "off" } else { "as unknown" }
        ),
    };
    Ok(OniSetup {
        camera,
        camera_from: format!("{modes}; {camera_from}"),
        registration,
    })
}

/// A live OpenNI2 camera, streaming.
pub struct OpenNi2Live {
    /// The frames, for the perception stage.
    pub frames: Receiver<SensorMsg>,
    pub info: Info,
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
}

impl OpenNi2Live {
    /// Opens the device at `uri` (the first found if None) at `camera`'s
    /// size through a reader started from `reader_exe`, and starts
    /// sending frames stamped on `clock`.
    pub fn open(
        uri: Option<&str>,
        camera: &CameraModel,
        reader_exe: &Path,
        clock: Arc<dyn Clock>,
    ) -> Result<OpenNi2Live, OpenNi2Error> {
        let size_ok = matches!((camera.width, camera.height), (640, 480) | (320, 240));
        if !size_ok || (camera.depth_unit_m - 0.001).abs() > 1e-9 {
            return Err(OpenNi2Error::Camera(format!(
                "the camera's camera.yaml says {}x{} with depth_unit_m {}: an OpenNI2 camera needs its stream's size (640x480 or 320x240) and depth_unit_m: 0.001",
                camera.width, camera.height, camera.depth_unit_m
            )));
        }
        let (reader, info) = ReaderProcess::spawn(reader_exe, uri, (camera.width, camera.height))?;
        if info.file {
            return Err(OpenNi2Error::Camera(
                "OpenNI2 opened a recording: give a .oni file's path to play it as one".into(),
            ));
        }
        let (tx, frames) = channel::bounded::<SensorMsg>(8);
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let (w, h) = (camera.width, camera.height);
        let join = std::thread::Builder::new()
            .name("openni2".into())
            .spawn(move || stream_live(reader, (w, h), &clock, &tx, &flag))
            .map_err(|e| OpenNi2Error::Device(format!("cannot start its thread: {e}")))?;
        Ok(OpenNi2Live {
            frames,
            info,
            stop,
            join: Some(join),
        })
    }
}

impl Drop for OpenNi2Live {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// A live camera's frames, stamped on arrival, until stopped. A silent
/// camera and a dead reader are outages, said once each.
fn stream_live(
    mut reader: ReaderProcess,
    (w, h): (u32, u32),
    clock: &Arc<dyn Clock>,
    tx: &Sender<SensorMsg>,
    stop: &AtomicBool,
) {
    let outage = |text: String| {
        let now = clock.now_ns();
        let mut o = Observation::new(now, now, None);
        o.frame_error = Some(text);
        SensorMsg::Observation(Box::new(o))
    };
    while !stop.load(Ordering::Relaxed) {
        let msg = match reader.recv_within(Duration::from_millis(100)) {
            Ok(Some(m)) => m,
            // Nothing yet: look at the stop flag, then wait again (the
            // reader says so itself after 2 s of nothing).
            Ok(None) => continue,
            Err(e) => {
                let _ = tx.send(outage(format!("{e}; the show goes on without a camera")));
                // Keep the channel open (a gone camera is not a failed
                // run) until the run stops.
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(50));
                }
                return;
            }
        };
        let sent = match msg {
            Msg::Frame(p) if p.width == w && p.height == h => {
                let now = clock.now_ns();
                let mut o = Observation::new(now.saturating_sub(EXPOSURE_TO_HOST_NS), now, None);
                o.frame = Some(Arc::new(RgbdFrame {
                    width: w,
                    height: h,
                    color_bgr: p.color_bgr,
                    depth_raw: p.depth_mm,
                }));
                tx.send_timeout(
                    SensorMsg::Observation(Box::new(o)),
                    Duration::from_millis(100),
                )
                .map_err(|e| matches!(e, channel::SendTimeoutError::Disconnected(_)))
            }
            Msg::Frame(p) => tx
                .send(outage(format!(
                    "the camera sent a {}x{} frame pair, not {w}x{h}",
                    p.width, p.height
                )))
                .map_err(|_| true),
            Msg::Note(n) => tx
                .send(outage(crate::diag::quote_n(&n, 600)))
                .map_err(|_| true),
            Msg::Error(e) => tx
                .send(outage(format!(
                    "the camera failed: {}; the show goes on without it",
                    crate::diag::quote_n(&e, 600)
                )))
                .map_err(|_| true),
            Msg::End | Msg::Info(_) => Ok(()),
        };
        if sent == Err(true) {
            return;
        }
    }
}
