//! `--record FILE`, `--no-record` and `--foxglove [ADDR]`: starting a
//! take's recorder for `run` and `replay`, with the files, the command line
//! and the seed it carries.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Args;

use skyshow::figure::Figure;
use skyshow::record::{RecordConfig, Recorder};
use skyshow::show::Show;

/// The folder `run` records into when no `--record FILE` is given
/// (`SKYSHOW_RECORDINGS` names another, a larger disk for example).
pub const RECORDINGS: &str = "recordings";
/// Where `--foxglove` serves when given no address.
pub const FOXGLOVE_DEFAULT: &str = "127.0.0.1:8765";

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Record the run to this MCAP file (default for `run`: a time-stamped
    /// file under recordings/).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Do not record the run.
    #[arg(long, conflicts_with = "record")]
    pub no_record: bool,
    /// Serve the run live to Foxglove (a WebSocket server; default
    /// 127.0.0.1:8765). Open it in Foxglove with "Open connection".
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = FOXGLOVE_DEFAULT)]
    pub foxglove: Option<String>,
    /// Record the camera's images too: colour as JPEG, depth raw (about
    /// 1 GB a minute at 640x480; see docs/RECORDING.md).
    #[arg(long)]
    pub record_frames: bool,
}

impl RecordArgs {
    /// The file to record to: `--record`, else (if `by_default`) a new
    /// time-stamped one under recordings/, else none.
    pub fn path(&self, show: &Path, by_default: bool) -> Option<PathBuf> {
        if self.no_record {
            return None;
        }
        if let Some(p) = &self.record {
            return Some(p.clone());
        }
        by_default.then(|| {
            let folder = std::env::var_os("SKYSHOW_RECORDINGS")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from(RECORDINGS));
            let stem = show
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("show")
                .to_string();
            let mut path = folder.join(format!("{}-{stem}.mcap", utc_stamp()));
            let mut n = 2;
            while path.exists() {
                path = folder.join(format!("{}-{stem}-{n}.mcap", utc_stamp()));
                n += 1;
            }
            path
        })
    }

    /// Where to serve live, parsed.
    pub fn live(&self) -> anyhow::Result<Option<(String, u16)>> {
        let Some(addr) = &self.foxglove else {
            return Ok(None);
        };
        let (host, port) = addr.rsplit_once(':').unwrap_or((addr.as_str(), "8765"));
        let port: u16 = port.parse().ok().filter(|p| *p > 0).ok_or_else(|| {
            anyhow::anyhow!("--foxglove {addr}: expected HOST:PORT, for example {FOXGLOVE_DEFAULT}")
        })?;
        anyhow::ensure!(
            !host.is_empty(),
            "--foxglove {addr}: no host (for example {FOXGLOVE_DEFAULT})"
        );
        Ok(Some((host.trim_matches(['[', ']']).to_string(), port)))
    }
}

/// The current UTC time as `YYYYMMDD-HHMMSS`.
fn utc_stamp() -> String {
    let s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, secs) = (s.div_euclid(86_400), s.rem_euclid(86_400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// Starts the recorder for `show`, if anything is to be recorded or
/// served (see [`start_for`]).
pub fn start(
    path: Option<PathBuf>,
    live: Option<(String, u16)>,
    show: &Show,
    mut metadata: BTreeMap<String, String>,
) -> anyhow::Result<Option<Recorder>> {
    let show_path = show
        .sources
        .first()
        .map(|s| std::fs::canonicalize(s).unwrap_or_else(|_| s.clone()))
        .unwrap_or_default();
    metadata.insert("show".into(), show_path.display().to_string());
    metadata.insert("show_name".into(), show.name.clone());
    start_for(
        path,
        live,
        &show.figure,
        show.camera.camera_to_world,
        &show.sources,
        metadata,
    )
}

/// Starts the recorder for a run of `figure` built from the files
/// `sources`, if anything is to be recorded or served. A take that cannot
/// be created is said and the run goes on without it; a live server that
/// cannot start is an error (it was asked for by name).
pub fn start_for(
    path: Option<PathBuf>,
    live: Option<(String, u16)>,
    figure: &Arc<Figure>,
    camera_to_world: nalgebra::Isometry3<f64>,
    sources: &[PathBuf],
    mut metadata: BTreeMap<String, String>,
) -> anyhow::Result<Option<Recorder>> {
    let frames = metadata.get("record_frames").is_some_and(|v| v == "true");
    if path.is_none() && live.is_none() {
        return Ok(None);
    }
    if let Some(p) = &path {
        anyhow::ensure!(
            !sources.iter().any(|s| same_file(s, p)),
            "--record {}: that is one of the run's own files: choose another name",
            p.display()
        );
    }
    let mut attachments = Vec::new();
    for s in sources {
        let name = std::fs::canonicalize(s).unwrap_or_else(|_| s.clone());
        if let Ok(text) = skyshow::diag::read_text(s, skyshow::record::writer::ATTACHMENT_MAX_BYTES)
        {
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
    let config = RecordConfig {
        path: path.clone(),
        live: live.clone(),
        figure: figure.clone(),
        camera_to_world,
        metadata: metadata.clone(),
        attachments: attachments.clone(),
        frames,
    };
    match Recorder::start(config) {
        Ok(r) => {
            if let Some(p) = &path {
                outln!("skyshow: recording to {}", p.display());
            }
            if let (Some((host, _)), Some(port)) = (&live, r.live_port()) {
                outln!(
                    "skyshow: serving Foxglove on ws://{host}:{port} (layout: docs/foxglove/rehearsal.json)"
                );
            }
            Ok(Some(r))
        }
        Err(e @ skyshow::record::RecordError::Live { .. }) => Err(e.into()),
        Err(e) => {
            errln!("skyshow: warning: {e}; the run goes on unrecorded");
            // The live view may still be wanted.
            if live.is_some() {
                let config = RecordConfig {
                    path: None,
                    live,
                    figure: figure.clone(),
                    camera_to_world,
                    metadata,
                    attachments,
                    frames,
                };
                return Ok(Some(Recorder::start(config)?));
            }
            Ok(None)
        }
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The end of a take, in one line.
pub fn finished(recorder: Recorder) -> Option<String> {
    let s = recorder.finish(std::time::Duration::from_secs(10));
    let path = s.path.as_ref()?;
    let mut line = format!(
        "skyshow: recorded {:.1} MB to {} ({} messages",
        s.bytes as f64 / 1e6,
        path.display(),
        s.messages
    );
    if s.dropped > 0 {
        line += &format!(", {} dropped: the writer fell behind", s.dropped);
    }
    line += ")";
    if let Some(why) = &s.stopped {
        line += &format!("; {why}");
    }
    Some(line)
}

/// The simulator's truth for one frame, for the take's `/sim/truth`.
pub fn truth_json(t_ns: u64, t: &skyshow::sim::driver::Truth) -> serde_json::Value {
    let balls: Vec<serde_json::Value> = t
        .snapshot
        .balls
        .iter()
        .map(|b| {
            serde_json::json!({
                "id": b.id,
                "color": b.color,
                "pos_m": [b.pos_m.x, b.pos_m.y, b.pos_m.z],
                "vel_mps": [b.vel_mps.x, b.vel_mps.y, b.vel_mps.z],
                "in_figure_hand": b.in_figure_hand,
                "in_guest_hand": b.in_guest_hand,
            })
        })
        .collect();
    serde_json::json!({
        "capture_ns": t_ns,
        "balls": balls,
        "visible": t.ball_visible,
        "events": t.events.iter().map(|e| format!("{e:?}")).collect::<Vec<_>>(),
    })
}
