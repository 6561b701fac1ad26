//! What a take records and carries ([`RecordConfig`]): its file, the live
//! server, the figure and camera, the run's metadata and the files it
//! attaches. Built by the command line before a run.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::Isometry3;

use super::ATTACHMENT_MAX_BYTES;
use crate::figure::Figure;

/// What to record, where, and what the take says about itself.
pub struct RecordConfig {
    /// The MCAP file (None: live only).
    pub path: Option<PathBuf>,
    /// Serve the channels live to Foxglove at this host and port.
    pub live: Option<(String, u16)>,
    /// Origins whose pages may read the live stream besides its own and
    /// Foxglove's desktop app (`--allow-origin`; `record/live.rs`).
    pub allow_origins: Vec<String>,
    pub figure: Arc<Figure>,
    pub camera_to_world: Isometry3<f64>,
    /// The run's metadata (`skyshow.run`): command line, seed, version...
    pub metadata: BTreeMap<String, String>,
    /// Files the take carries (their path as the take names them, and
    /// their bytes): the show, its scripts, animations, figure, calibration.
    pub attachments: Vec<(String, Vec<u8>)>,
    /// Record the camera's images too (colour as JPEG, depth raw).
    pub frames: bool,
}

impl RecordConfig {
    /// A take of a run of `figure` built from the files `sources`: the
    /// files (size-capped) as attachments, and beside `metadata` the
    /// control rate, the command line, the engine's version and the
    /// working folder; without camera images (set `frames` for them).
    pub fn new(
        path: Option<PathBuf>,
        live: Option<(String, u16)>,
        figure: &Arc<Figure>,
        camera_to_world: Isometry3<f64>,
        sources: &[PathBuf],
        mut metadata: BTreeMap<String, String>,
    ) -> RecordConfig {
        let mut attachments = Vec::new();
        for s in sources {
            let name = std::fs::canonicalize(s).unwrap_or_else(|_| s.clone());
            if let Ok(text) = crate::diag::read_text(s, ATTACHMENT_MAX_BYTES) {
                attachments.push((name.display().to_string(), text.into_bytes()));
            }
        }
        metadata.insert("rate_hz".into(), figure.control_rate_hz.to_string());
        metadata.insert(
            "command".into(),
            std::env::args().collect::<Vec<_>>().join(" "),
        );
        metadata.insert(
            "engine".into(),
            format!("skyshow {}", env!("CARGO_PKG_VERSION")),
        );
        if let Ok(cwd) = std::env::current_dir() {
            metadata.insert("cwd".into(), cwd.display().to_string());
        }
        RecordConfig {
            path,
            live,
            allow_origins: Vec::new(),
            figure: figure.clone(),
            camera_to_world,
            metadata,
            attachments,
            frames: false,
        }
    }

    /// A take of a run of `show` (which `skyshow replay` can play again):
    /// [`RecordConfig::new`] with the show's files, and its path and name
    /// in the metadata.
    pub fn for_show(
        path: Option<PathBuf>,
        live: Option<(String, u16)>,
        show: &crate::show::Show,
        mut metadata: BTreeMap<String, String>,
    ) -> RecordConfig {
        let show_path = show
            .sources
            .first()
            .map(|s| std::fs::canonicalize(s).unwrap_or_else(|_| s.clone()))
            .unwrap_or_default();
        metadata.insert("show".into(), show_path.display().to_string());
        metadata.insert("show_name".into(), show.name.clone());
        RecordConfig::new(
            path,
            live,
            &show.figure,
            show.camera.camera_to_world,
            &show.sources,
            metadata,
        )
    }
}
