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
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use opencv::core::{self, Mat, Vector};
use opencv::imgcodecs;
use opencv::prelude::*;

use super::camera::CameraModel;
use super::frame::RgbdFrame;

/// Errors from reading or writing a sequence; each names its file.
#[derive(Debug, thiserror::Error)]
pub enum SequenceError {
    #[error("{path}: {message}")]
    Bad { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// camera.yaml's problem, with its file and place.
    #[error("{0}")]
    Camera(String),
    #[error("{path}: OpenCV: {source}")]
    OpenCv {
        path: PathBuf,
        source: opencv::Error,
    },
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

/// A sequence opened for reading.
#[derive(Debug)]
pub struct Sequence {
    pub dir: PathBuf,
    pub camera: CameraModel,
    pub frames: Vec<FrameEntry>,
    pub truth: Vec<TruthRow>,
}

impl Sequence {
    /// Opens and checks `camera.yaml`, `frames.csv` and `truth.csv`.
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
        let mut frames = Vec::new();
        for (line_no, fields) in read_csv(&frames_path, &["t_s", "color", "depth"])? {
            let t_s = parse_f64(&frames_path, line_no, "t_s", &fields[0])?;
            if frames.last().is_some_and(|f: &FrameEntry| t_s <= f.t_s) {
                return Err(bad(
                    &frames_path,
                    format!("line {line_no}: t_s {t_s} is not after the previous frame's"),
                ));
            }
            frames.push(FrameEntry {
                t_s,
                color: PathBuf::from(&fields[1]),
                depth: PathBuf::from(&fields[2]),
            });
        }
        if frames.is_empty() {
            return Err(bad(&frames_path, "no frames"));
        }

        let truth_path = dir.join("truth.csv");
        let mut truth = Vec::new();
        if truth_path.exists() {
            for (line_no, f) in read_csv(&truth_path, &["t_s", "color", "x_m", "y_m", "z_m"])? {
                truth.push(TruthRow {
                    t_s: parse_f64(&truth_path, line_no, "t_s", &f[0])?,
                    color: f[1].clone(),
                    pos_m: Vector3::new(
                        parse_f64(&truth_path, line_no, "x_m", &f[2])?,
                        parse_f64(&truth_path, line_no, "y_m", &f[3])?,
                        parse_f64(&truth_path, line_no, "z_m", &f[4])?,
                    ),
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
        let color = read_image(&color_path)?;
        let depth = read_image(&depth_path)?;
        check_image(
            &color_path,
            &color,
            core::CV_8UC3,
            "an 8-bit 3-channel colour PNG",
            w,
            h,
        )?;
        check_image(
            &depth_path,
            &depth,
            core::CV_16UC1,
            "a 16-bit 1-channel depth PNG",
            w,
            h,
        )?;
        let color_bytes = color.data_bytes().map_err(cv(&color_path))?.to_vec();
        let depth_vals = depth.data_typed::<u16>().map_err(cv(&depth_path))?.to_vec();
        Ok(RgbdFrame {
            width: w,
            height: h,
            color_bgr: color_bytes,
            depth_raw: depth_vals,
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

/// A PNG's width and height from its header, without decoding it.
fn png_size(path: &Path) -> Option<(u32, u32)> {
    use std::io::Read;
    let mut head = [0u8; 24];
    File::open(path).ok()?.read_exact(&mut head).ok()?;
    if &head[..8] != b"\x89PNG\r\n\x1a\n" || &head[12..16] != b"IHDR" {
        return None;
    }
    let w = u32::from_be_bytes([head[16], head[17], head[18], head[19]]);
    let h = u32::from_be_bytes([head[20], head[21], head[22], head[23]]);
    Some((w, h))
}

/// The largest image a sequence may hold (the camera's size is checked
/// after decoding; this keeps a forged header from taking gigabytes).
const MAX_IMAGE_PIXELS: u64 = 4096 * 4096;

fn read_image(path: &Path) -> Result<Mat, SequenceError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => {}
        Ok(_) => {
            return Err(bad(
                path,
                "not a regular file (a folder, a device or a FIFO)",
            ));
        }
        Err(_) => return Err(bad(path, "missing image")),
    }
    if let Some((w, h)) = png_size(path)
        && u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS
    {
        return Err(bad(
            path,
            format!("a {w}x{h} image is larger than a camera frame may be"),
        ));
    }
    let m = imgcodecs::imread(path, imgcodecs::IMREAD_UNCHANGED).map_err(cv(path))?;
    if m.empty() {
        return Err(bad(path, "not an image OpenCV can read"));
    }
    Ok(m)
}

fn check_image(
    path: &Path,
    m: &Mat,
    typ: i32,
    what: &str,
    w: u32,
    h: u32,
) -> Result<(), SequenceError> {
    if m.typ() != typ {
        let depth_bits = match m.depth() {
            core::CV_8U => "8-bit",
            core::CV_16U => "16-bit",
            _ => "other",
        };
        return Err(bad(
            path,
            format!(
                "expected {what}, found a {depth_bits} image with {} channel(s)",
                m.channels()
            ),
        ));
    }
    if m.cols() != w as i32 || m.rows() != h as i32 {
        return Err(bad(
            path,
            format!(
                "image is {}x{}, camera.yaml says {w}x{h}",
                m.cols(),
                m.rows()
            ),
        ));
    }
    if !m.is_continuous() {
        return Err(bad(path, "image data is not contiguous"));
    }
    Ok(())
}

/// Reads a CSV with the given header: (line number, fields) per row.
fn read_csv(path: &Path, header: &[&str]) -> Result<Vec<(usize, Vec<String>)>, SequenceError> {
    let file = crate::diag::open_capped(path, crate::diag::caps::CSV_BYTES)
        .map_err(|e| bad(path, format!("cannot read: {e}")))?;
    let mut lines = BufReader::new(file).lines();
    let first = lines
        .next()
        .transpose()
        .map_err(io(path))?
        .ok_or_else(|| bad(path, "empty file"))?;
    let got: Vec<&str> = first.trim().split(',').map(str::trim).collect();
    if got != header {
        return Err(bad(
            path,
            format!(
                "line 1: expected the header `{}`, found `{}`",
                header.join(","),
                first.trim()
            ),
        ));
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let line = line.map_err(io(path))?;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
        if fields.len() != header.len() {
            return Err(bad(
                path,
                format!(
                    "line {}: expected {} fields, found {}",
                    i + 2,
                    header.len(),
                    fields.len()
                ),
            ));
        }
        rows.push((i + 2, fields));
    }
    Ok(rows)
}

fn parse_f64(path: &Path, line: usize, name: &str, s: &str) -> Result<f64, SequenceError> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            bad(
                path,
                format!("line {line}: {name} `{s}` is not a finite number"),
            )
        })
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
