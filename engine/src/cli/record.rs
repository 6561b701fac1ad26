//! `--record FILE`, `--no-record`, `--foxglove [ADDR]` and
//! `--allow-origin ORIGIN`: starting a take's recorder for `run` and
//! `replay`, with the files, the command line and the seed it carries.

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
    /// Let pages of this origin (scheme://host[:port]) read the live
    /// stream and the rehearsal view too, besides their own address's
    /// (repeat it, or separate origins with commas; for Foxglove's web
    /// app: https://app.foxglove.dev). docs/SAFETY.md.
    #[arg(long, value_name = "ORIGIN", value_delimiter = ',', value_parser = origin)]
    pub allow_origin: Vec<String>,
    /// Record the camera's images too: colour as JPEG, depth raw (about
    /// 185 MB a minute of the simulator's 640x480; docs/RECORDING.md).
    #[arg(long, conflicts_with = "no_record")]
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
            anyhow::anyhow!(
                "--foxglove {addr}: expected HOST:PORT with a port from 1 to 65535, for example {FOXGLOVE_DEFAULT}"
            )
        })?;
        anyhow::ensure!(
            !host.is_empty(),
            "--foxglove {addr}: no host (for example {FOXGLOVE_DEFAULT})"
        );
        Ok(Some((host.trim_matches(['[', ']']).to_string(), port)))
    }
}

/// An origin as a browser sends it: `scheme://host[:port]` with no path
/// (`file://` and `null` as they are).
fn origin(text: &str) -> Result<String, String> {
    let t = text.trim().trim_end_matches('/');
    let bad = || {
        format!(
            "{text}: expected an origin, scheme://host[:port] with no path (for example https://app.foxglove.dev)"
        )
    };
    if t == "file:" || t == "null" {
        return Ok(if t == "null" {
            "null".into()
        } else {
            "file://".into()
        });
    }
    let (scheme, rest) = t.split_once("://").ok_or_else(bad)?;
    let scheme_ok = !scheme.is_empty()
        && scheme
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
    if !scheme_ok || rest.is_empty() || rest.contains(['/', '?', '#', '@', ' ']) {
        return Err(bad());
    }
    Ok(t.to_ascii_lowercase())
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

/// Starts the recorder for `show` (with the camera's images if `frames`),
/// if anything is to be recorded or served (see [`start_with`]).
pub fn start(
    path: Option<PathBuf>,
    live: Option<(String, u16)>,
    show: &Show,
    metadata: BTreeMap<String, String>,
    frames: bool,
    allow_origins: &[String],
) -> anyhow::Result<Option<Recorder>> {
    if path.is_none() && live.is_none() {
        return Ok(None);
    }
    let mut config = RecordConfig::for_show(path, live, show, metadata);
    config.frames = frames;
    config.allow_origins = allow_origins.to_vec();
    start_with(config, &show.sources)
}

/// Starts the recorder for a run of `figure` built from the files
/// `sources`, if anything is to be recorded or served (see
/// [`start_with`]).
pub fn start_for(
    path: Option<PathBuf>,
    live: Option<(String, u16)>,
    figure: &Arc<Figure>,
    camera_to_world: nalgebra::Isometry3<f64>,
    sources: &[PathBuf],
    metadata: BTreeMap<String, String>,
    allow_origins: &[String],
) -> anyhow::Result<Option<Recorder>> {
    if path.is_none() && live.is_none() {
        return Ok(None);
    }
    let mut config = RecordConfig::new(path, live, figure, camera_to_world, sources, metadata);
    config.allow_origins = allow_origins.to_vec();
    start_with(config, sources)
}

/// Starts a recorder. A take that cannot be created is said and the run
/// goes on without it; a live server that cannot start is an error (it
/// was asked for by name); `--record` may not name one of `sources`.
fn start_with(config: RecordConfig, sources: &[PathBuf]) -> anyhow::Result<Option<Recorder>> {
    if let Some(p) = &config.path {
        anyhow::ensure!(
            !sources.iter().any(|s| same_file(s, p)),
            "--record {}: that is one of the run's own files: choose another name",
            p.display()
        );
    }
    let path = config.path.clone();
    let live = config.live.clone();
    let fallback = RecordConfig {
        path: None,
        live: live.clone(),
        allow_origins: config.allow_origins.clone(),
        figure: config.figure.clone(),
        camera_to_world: config.camera_to_world,
        metadata: config.metadata.clone(),
        attachments: Vec::new(),
        frames: config.frames,
    };
    match Recorder::start(config) {
        Ok(r) => {
            if let Some(p) = &path {
                outln!("skyshow: recording to {}", p.display());
            }
            if let (Some((host, _)), Some(port)) = (&live, r.live_port()) {
                outln!(
                    "{}",
                    live_line(host, port, r.live_token(), &r.live_origins())
                );
            }
            Ok(Some(r))
        }
        Err(e @ skyshow::record::RecordError::Live { .. }) => Err(e.into()),
        Err(e) => {
            errln!("skyshow: warning: {e}; the run goes on unrecorded");
            // The live view may still be wanted.
            if live.is_some() {
                return Ok(Some(Recorder::start(fallback)?));
            }
            Ok(None)
        }
    }
}

/// The console's line for the live stream: its URL (with the token it
/// asks for beyond loopback) and whom it lets in.
fn live_line(host: &str, port: u16, token: Option<&str>, origins: &[&str]) -> String {
    let shown = match host {
        "0.0.0.0" | "" => "127.0.0.1".to_string(),
        "::" => "[::1]".to_string(),
        h if h.contains(':') => format!("[{h}]"),
        h => h.to_string(),
    };
    let query = token.map(|t| format!("?token={t}")).unwrap_or_default();
    let mut whom = vec!["clients that send no Origin (Foxglove's desktop app, tools)".to_string()];
    whom.extend(origins.iter().map(|o| o.to_string()));
    format!(
        "skyshow: serving Foxglove on ws://{shown}:{port}/{query} (it lets in {}; layout: docs/foxglove/rehearsal.json)",
        whom.join(", ")
    )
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
