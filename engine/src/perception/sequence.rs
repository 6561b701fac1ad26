//! Recorded RGB-D sequences on disk: the documented folder format.
//!
//! A sequence is a folder with
//!
//! - `camera.yaml`: `width`, `height`, `fx`, `fy`, `cx`, `cy`,
//!   `depth_unit_m`, `camera_to_world` (4x4, row-major), `fps`;
//! - `frames.csv`: header `t_s,color,depth`, then one row per frame with the
//!   paths (relative to the folder) of an 8-bit 3-channel colour PNG and a
//!   16-bit 1-channel depth PNG (0 = no reading);
//! - optionally `truth.csv`: header `t_s,color,x_m,y_m,z_m`, the true ball
//!   positions (world frame), one row per ball per frame; the colour `head`
//!   marks the guest's head.
//!
//! [`SequenceWriter`] writes one (`skyshow record-sim`), [`Sequence`] reads
//! one (`skyshow perceive`). Every problem names the file it is in
//! (docs/PERCEPTION.md shows how to record one from any RGB-D camera).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use opencv::core::{Mat, Vector};
use opencv::imgcodecs;
use opencv::prelude::*;

use super::camera::CameraModel;
use super::frame::RgbdFrame;
use crate::csv::{Csv, CsvError};
use crate::diag::{quote, quote_path};
use crate::stamps::FrameTimes;

/// Errors from reading or writing a sequence; each names its file.
#[derive(Debug, thiserror::Error)]
pub enum SequenceError {
    #[error("{}: {message}", quote_path(path))]
    Bad { path: PathBuf, message: String },
    #[error("{}: {source}", quote_path(path))]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// camera.yaml's problem, with its file and place.
    #[error("{0}")]
    Camera(String),
    #[error("{}: OpenCV: {source}", quote_path(path))]
    OpenCv {
        path: PathBuf,
        source: opencv::Error,
    },
    #[error(transparent)]
    Csv(#[from] CsvError),
}

fn bad(path: &Path, message: impl Into<String>) -> SequenceError {
    SequenceError::Bad {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SequenceError + '_ {
    move |source| SequenceError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn cv(path: &Path) -> impl FnOnce(opencv::Error) -> SequenceError + '_ {
    move |source| SequenceError::OpenCv {
        path: path.to_path_buf(),
        source,
    }
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEntry {
    pub t_s: f64,
    /// After the first frame, nanoseconds (checked: see [`crate::stamps`]).
    pub offset_ns: u64,
    pub color: PathBuf,
    pub depth: PathBuf,
}

/// One row of `truth.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthRow {
    pub t_s: f64,
    pub color: String,
    pub pos_m: Vector3<f64>,
}

/// The most frames a sequence may hold: four hours at 30 Hz.
pub const MAX_FRAMES: usize = 432_000;
/// The most rows `truth.csv` may hold (several balls and a head a frame).
pub const MAX_TRUTH_ROWS: usize = 4 * MAX_FRAMES;
/// The longest path a row may give (Linux's PATH_MAX).
const MAX_PATH_BYTES: usize = 4096;

/// A sequence opened for reading.
#[derive(Debug)]
pub struct Sequence {
    pub dir: PathBuf,
    pub camera: CameraModel,
    pub frames: Vec<FrameEntry>,
    pub truth: Vec<TruthRow>,
}

impl Sequence {
    /// Opens and checks `camera.yaml`, `frames.csv` and `truth.csv`: every
    /// frame time by the rule of [`crate::stamps`] (finite, increasing,
    /// within a day of the first), at its line.
    pub fn open(dir: &Path) -> Result<Sequence, SequenceError> {
        if !dir.is_dir() {
            return Err(bad(
                dir,
                "not a folder (a recorded sequence is a folder with camera.yaml and frames.csv)",
            ));
        }
        let cam_path = dir.join("camera.yaml");
        let camera = CameraModel::load(&cam_path).map_err(SequenceError::Camera)?;

        let frames_path = dir.join("frames.csv");
        let mut csv = Csv::open(&frames_path, &["t_s", "color", "depth"])?;
        let mut frames = Vec::new();
        let mut times = FrameTimes::new();
        while let Some((_, mut fields)) = csv.next_row()? {
            if frames.len() == MAX_FRAMES {
                return Err(csv
                    .error(format!(
                        "a sequence holds at most {MAX_FRAMES} frames (four hours at 30 Hz): split the take"
                    ))
                    .into());
            }
            let offset_ns = times
                .check_text(&fields[0])
                .map_err(|e| csv.error(format!("t_s: {e}")))?;
            let t_s = fields[0].parse::<f64>().unwrap_or_default();
            let depth = row_path(&csv, "depth", fields.pop().unwrap_or_default())?;
            let color = row_path(&csv, "color", fields.pop().unwrap_or_default())?;
            frames.push(FrameEntry {
                t_s,
                offset_ns,
                color,
                depth,
            });
        }
        if frames.is_empty() {
            return Err(bad(&frames_path, "no frames"));
        }

        let truth_path = dir.join("truth.csv");
        let mut truth = Vec::new();
        if truth_path.exists() {
            let mut csv = Csv::open(&truth_path, &["t_s", "color", "x_m", "y_m", "z_m"])?;
            while let Some((_, f)) = csv.next_row()? {
                if truth.len() == MAX_TRUTH_ROWS {
                    return Err(csv
                        .error(format!("truth.csv holds at most {MAX_TRUTH_ROWS} rows"))
                        .into());
                }
                let num = |name: &str, s: &str| -> Result<f64, SequenceError> {
                    s.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            csv.error(format!("{name} `{}` is not a finite number", quote(s)))
                                .into()
                        })
                };
                truth.push(TruthRow {
                    t_s: num("t_s", &f[0])?,
                    color: f[1].clone(),
                    pos_m: Vector3::new(num("x_m", &f[2])?, num("y_m", &f[3])?, num("z_m", &f[4])?),
                });
            }
        }
        Ok(Sequence {
            dir: dir.to_path_buf(),
            camera,
            frames,
            truth,
        })
    }

    /// Loads frame `i`'s images and checks their types and sizes.
    pub fn load(&self, i: usize) -> Result<RgbdFrame, SequenceError> {
        let entry = &self.frames[i];
        let (w, h) = (self.camera.width, self.camera.height);
        let color_path = self.dir.join(&entry.color);
        let depth_path = self.dir.join(&entry.depth);
        let color_bgr = read_color(&color_path, w, h)?;
        let depth_raw = read_depth(&depth_path, w, h)?;
        Ok(RgbdFrame {
            width: w,
            height: h,
            color_bgr,
            depth_raw,
        })
    }

    /// The truth rows of the frame at `t_s` (within half a frame).
    pub fn truth_at(&self, t_s: f64) -> impl Iterator<Item = &TruthRow> {
        let half = 0.5 / self.camera.fps;
        self.truth
            .iter()
            .filter(move |r| (r.t_s - t_s).abs() < half)
    }
}

/// A row's image path, checked for length.
fn row_path(csv: &Csv, what: &str, text: String) -> Result<PathBuf, SequenceError> {
    if text.is_empty() {
        return Err(csv
            .error(format!("the {what} image's path is empty"))
            .into());
    }
    if text.len() > MAX_PATH_BYTES {
        return Err(csv
            .error(format!(
                "the {what} image's path `{}` is longer than a path may be ({MAX_PATH_BYTES} bytes)",
                quote(&text)
            ))
            .into());
    }
    Ok(PathBuf::from(text))
}

/// The largest image a sequence may hold (the camera's size is checked
/// after decoding; this keeps a forged header from taking gigabytes).
const MAX_IMAGE_PIXELS: u64 = 4096 * 4096;

/// Checks that `path` is a regular file that can be read.
fn check_file(path: &Path) -> Result<(), SequenceError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(_) => Err(bad(
            path,
            "not a regular file (a folder, a device or a FIFO)",
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(bad(path, "missing image")),
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => Err(bad(
            path,
            "a symbolic link that leads round in a loop (or through too many links)",
        )),
        Err(e) => Err(bad(path, format!("cannot read the image: {e}"))),
    }
}

/// What a decoded image is, for messages.
fn describe(bits: u8, channels: usize) -> String {
    format!("a {bits}-bit image with {channels} channel(s)")
}

/// A PNG's decoded pixels, through the `png` decoder: its errors are
/// values, never lines of its own on the terminal (libpng's were).
enum Decoded {
    /// 8-bit samples, `channels` per pixel, in RGB order for colour.
    U8 { data: Vec<u8>, channels: usize },
    /// 16-bit samples.
    U16 { data: Vec<u16>, channels: usize },
}

/// Decodes the PNG at `path`, checking its size against `w`x`h` before
/// the pixels are read.
fn decode(path: &Path, w: u32, h: u32) -> Result<Decoded, SequenceError> {
    use std::io::{Read, Seek};
    check_file(path)?;
    // Opened without waiting (a file swapped for a FIFO since the check
    // would block the open), then checked again on what was opened.
    let mut file = {
        use std::os::unix::fs::OpenOptionsExt;
        std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(io(path))?
    };
    if !file.metadata().map_err(io(path))?.is_file() {
        return Err(bad(
            path,
            "not a regular file (a folder, a device or a FIFO)",
        ));
    }
    let mut head = [0u8; 8];
    let is_png = file.read_exact(&mut head).is_ok() && &head == b"\x89PNG\r\n\x1a\n";
    file.rewind().map_err(io(path))?;
    if !is_png {
        return Err(bad(
            path,
            "not a PNG image (a recorded sequence's frames are PNGs: docs/PERCEPTION.md)",
        ));
    }
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder
        .read_info()
        .map_err(|e| bad(path, format!("not a PNG that can be read: {e}")))?;
    let info = reader.info();
    let (iw, ih) = (info.width, info.height);
    if u64::from(iw) * u64::from(ih) > MAX_IMAGE_PIXELS {
        return Err(bad(
            path,
            format!("a {iw}x{ih} image is larger than a camera frame may be"),
        ));
    }
    if (iw, ih) != (w, h) {
        return Err(bad(
            path,
            format!("image is {iw}x{ih}, camera.yaml says {w}x{h}"),
        ));
    }
    let (color, depth) = reader.output_color_type();
    let channels = color.samples();
    let mut buf = vec![0u8; reader.output_buffer_size().unwrap_or(0)];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(path, format!("the PNG is damaged: {e}")))?;
    buf.truncate(frame.buffer_size());
    match depth {
        png::BitDepth::Sixteen => Ok(Decoded::U16 {
            data: buf
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
                .collect(),
            channels,
        }),
        png::BitDepth::Eight => Ok(Decoded::U8 {
            data: buf,
            channels,
        }),
        other => Err(bad(
            path,
            format!(
                "a PNG of {} bits a sample is not a camera frame",
                other as u8
            ),
        )),
    }
}

/// A colour image as BGR bytes.
fn read_color(path: &Path, w: u32, h: u32) -> Result<Vec<u8>, SequenceError> {
    let want = "expected an 8-bit 3-channel colour PNG, found";
    match decode(path, w, h)? {
        Decoded::U8 { data, channels: 3 } => {
            let mut bgr = data;
            for px in bgr.chunks_exact_mut(3) {
                px.swap(0, 2);
            }
            Ok(bgr)
        }
        Decoded::U8 { channels, .. } => Err(bad(path, format!("{want} {}", describe(8, channels)))),
        Decoded::U16 { channels, .. } => {
            Err(bad(path, format!("{want} {}", describe(16, channels))))
        }
    }
}

/// A depth image as raw 16-bit readings.
fn read_depth(path: &Path, w: u32, h: u32) -> Result<Vec<u16>, SequenceError> {
    let want = "expected a 16-bit 1-channel depth PNG, found";
    match decode(path, w, h)? {
        Decoded::U16 { data, channels: 1 } => Ok(data),
        Decoded::U16 { channels, .. } => {
            Err(bad(path, format!("{want} {}", describe(16, channels))))
        }
        Decoded::U8 { channels, .. } => Err(bad(path, format!("{want} {}", describe(8, channels)))),
    }
}

/// Writes a sequence folder.
pub struct SequenceWriter {
    dir: PathBuf,
    frames: BufWriter<File>,
    truth: BufWriter<File>,
    count: usize,
    params: Vector<i32>,
}

impl SequenceWriter {
    /// Creates `dir` (and `color/`, `depth/`) and writes `camera.yaml`.
    pub fn create(dir: &Path, camera: &CameraModel) -> Result<SequenceWriter, SequenceError> {
        super::quiet_opencv();
        for sub in ["", "color", "depth"] {
            let d = dir.join(sub);
            std::fs::create_dir_all(&d).map_err(io(&d))?;
        }
        let cam_path = dir.join("camera.yaml");
        std::fs::write(&cam_path, camera.to_yaml()).map_err(io(&cam_path))?;
        let frames_path = dir.join("frames.csv");
        let truth_path = dir.join("truth.csv");
        let mut frames = BufWriter::new(File::create(&frames_path).map_err(io(&frames_path))?);
        let mut truth = BufWriter::new(File::create(&truth_path).map_err(io(&truth_path))?);
        writeln!(frames, "t_s,color,depth").map_err(io(&frames_path))?;
        writeln!(truth, "t_s,color,x_m,y_m,z_m").map_err(io(&truth_path))?;
        let mut params = Vector::new();
        params.push(imgcodecs::IMWRITE_PNG_COMPRESSION);
        params.push(1);
        Ok(SequenceWriter {
            dir: dir.to_path_buf(),
            frames,
            truth,
            count: 0,
            params,
        })
    }

    /// Appends a frame and its ground truth.
    pub fn push(
        &mut self,
        t_s: f64,
        frame: &RgbdFrame,
        truth: &[(String, Vector3<f64>)],
    ) -> Result<(), SequenceError> {
        let name = format!("{:06}.png", self.count);
        let color_rel = format!("color/{name}");
        let depth_rel = format!("depth/{name}");
        let (w, h) = (frame.width as i32, frame.height as i32);
        let color_path = self.dir.join(&color_rel);
        let depth_path = self.dir.join(&depth_rel);
        let flat = Mat::new_rows_cols_with_data::<u8>(h, w * 3, &frame.color_bgr)
            .map_err(cv(&color_path))?;
        let color = flat.reshape(3, h).map_err(cv(&color_path))?;
        imgcodecs::imwrite(&color_path, &color, &self.params).map_err(cv(&color_path))?;
        let depth =
            Mat::new_rows_cols_with_data::<u16>(h, w, &frame.depth_raw).map_err(cv(&depth_path))?;
        imgcodecs::imwrite(&depth_path, &depth, &self.params).map_err(cv(&depth_path))?;
        let frames_path = self.dir.join("frames.csv");
        writeln!(self.frames, "{t_s:.6},{color_rel},{depth_rel}").map_err(io(&frames_path))?;
        let truth_path = self.dir.join("truth.csv");
        for (c, p) in truth {
            writeln!(self.truth, "{t_s:.6},{c},{:.6},{:.6},{:.6}", p.x, p.y, p.z)
                .map_err(io(&truth_path))?;
        }
        self.count += 1;
        Ok(())
    }

    /// Flushes the CSV files.
    pub fn finish(mut self) -> Result<usize, SequenceError> {
        let frames_path = self.dir.join("frames.csv");
        self.frames.flush().map_err(io(&frames_path))?;
        let truth_path = self.dir.join("truth.csv");
        self.truth.flush().map_err(io(&truth_path))?;
        Ok(self.count)
    }
}
