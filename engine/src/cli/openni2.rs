//! `skyshow convert FILE.oni DIR` and the hidden `skyshow openni2-reader`.
//!
//! `convert` plays a `.oni` recording through OpenNI2's file driver (in
//! its own reader process) and writes it as a recorded sequence folder
//! (docs/PERCEPTION.md), so `perceive`, `run --camera recording:DIR` and the
//! tests can use it like any take. `openni2-reader` is that reader process
//! (`camera::openni2::reader`): skyshow starts it; people do not.

use std::io::Write;
use std::os::fd::FromRawFd;
use std::path::PathBuf;

use clap::Args;

use skyshow::camera::openni2::OniFile;
use skyshow::camera::openni2::reader::{self, ReaderConfig};
use skyshow::camera::recording::FrameSupply;
use skyshow::perception::CameraModel;
use skyshow::perception::sequence::SequenceWriter;

#[derive(Debug, Args)]
pub struct ReaderArgs {
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// A device URI or a `.oni` file (the first device if none).
    pub uri: Option<String>,
}

/// The reader process: frames to the pipe on its standard output, library
/// chatter to standard error. It leaves with `_exit`, past OpenNI2's own
/// teardown (which a damaged file can crash).
pub fn reader(a: ReaderArgs) -> anyhow::Result<i32> {
    // SAFETY: dup and dup2 on the process's own standard descriptors, at
    // start-up; the duplicate becomes the pipe's only writer.
    let pipe = unsafe {
        let fd = libc::dup(1);
        anyhow::ensure!(fd >= 0, "cannot duplicate standard output");
        libc::dup2(2, 1);
        std::fs::File::from_raw_fd(fd)
    };
    let code = reader::serve(
        &ReaderConfig {
            uri: a.uri,
            width: a.width,
            height: a.height,
        },
        std::io::BufWriter::with_capacity(1 << 20, pipe),
        std::io::stdin().lock(),
    );
    let _ = std::io::stderr().flush();
    // SAFETY: ends the process at once; everything it wrote is flushed.
    unsafe { libc::_exit(code) }
}

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The `.oni` recording.
    pub file: PathBuf,
    /// The sequence folder to write (created if missing).
    pub out: PathBuf,
    /// The camera to stand in when no `camera.yaml` lies beside the file:
    /// its pose is written with the file's own intrinsics.
    #[arg(long, default_value = "shows/camera.yaml")]
    pub camera: PathBuf,
}

pub fn convert(a: ConvertArgs) -> anyhow::Result<i32> {
    let show_camera = CameraModel::load(&a.camera).map_err(anyhow::Error::msg)?;
    let exe = std::env::current_exe()?;
    let (mut file, setup) = OniFile::open(&a.file, &exe, &show_camera)?;
    errln!(
        "skyshow convert: {} ({} {}): {}; {}",
        a.file.display(),
        file.info.vendor,
        file.info.name,
        setup.camera_from,
        setup.registration
    );
    let mut writer = SequenceWriter::create(&a.out, &setup.camera)?;
    let mut bad = 0usize;
    while let Some(f) = file.next_frame().map_err(anyhow::Error::msg)? {
        match f.frame {
            Ok(frame) => writer.push(f.t_s, &frame, &[])?,
            Err(e) => {
                bad += 1;
                errln!("skyshow convert: warning: {e}");
            }
        }
    }
    let n = writer.finish()?;
    errln!(
        "skyshow convert: wrote {n} frames to {}{}{}",
        a.out.display(),
        if bad > 0 {
            format!("; {bad} unusable frames left out")
        } else {
            String::new()
        },
        if file.unpaired > 0 {
            format!(
                "; {} frames had no partner in the other stream",
                file.unpaired
            )
        } else {
            String::new()
        }
    );
    Ok(0)
}
