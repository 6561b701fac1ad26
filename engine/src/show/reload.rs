//! Hot reload: watch a show's files, rebuild off the control thread, swap
//! on a tick boundary.
//!
//! [`Reloader::watch`] watches the *folders* of every file the show was
//! built from (editors replace files on save: vim writes a backup and
//! renames, others write a temporary file and rename it over, some truncate
//! and write in place), with notify's debouncer (20 ms). A change to one of
//! the show's files starts a rebuild on a worker thread: it waits until the
//! file has stopped changing and is not empty (a half-written file is not
//! an error to act on), then loads, validates and compiles the whole show.
//! The control loop calls [`Reloader::poll`] once per tick and gets either
//! the new show (to swap in) or the diagnostics (the last good version
//! keeps running). Nothing blocks the tick.
//!
//! A file is matched by its folder and name, not by where a link leads, so
//! replacing a file by a link (even to `/dev/zero`) is seen, and refused
//! with a message. The figure file is loaded against the running figure
//! (same joints, joints in the running order: [`Show::load_for_run`]). A
//! panic while loading (an engine defect) is reported as a refusal; the
//! reload thread goes on.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam::channel::{self, Receiver, Sender};
use notify_debouncer_full::notify::RecursiveMode;
use notify_debouncer_full::{DebounceEventResult, Debouncer, RecommendedCache, new_debouncer};

use super::Show;
use crate::figure::Figure;

/// Errors from setting up the watch.
#[derive(Debug, thiserror::Error)]
pub enum ReloadError {
    #[error("cannot watch {path}: {source}")]
    Watch {
        path: PathBuf,
        source: notify_debouncer_full::notify::Error,
    },
    #[error("cannot start the reload thread: {0}")]
    Thread(std::io::Error),
}

/// The debounce: changes closer together than this are one change.
pub const DEBOUNCE: Duration = Duration::from_millis(20);

/// A reload's outcome: the new show, or what is wrong with the edit.
pub type ReloadResult = Result<Box<Show>, String>;

/// Watches a show's files and rebuilds it when they change.
pub struct Reloader {
    _debouncer: Debouncer<notify_debouncer_full::notify::RecommendedWatcher, RecommendedCache>,
    results: Receiver<(Instant, ReloadResult)>,
    /// When the last change was seen, for the latency report.
    pub last_latency: Option<Duration>,
}

/// A file's identity for the watch: its folder (links resolved) and its
/// own name (not resolved: a file replaced by a link is the same file).
fn identity(p: &Path) -> PathBuf {
    let name = p.file_name().map(PathBuf::from).unwrap_or_default();
    let parent = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::canonicalize(parent)
        .unwrap_or_else(|_| parent.to_path_buf())
        .join(name)
}

impl Reloader {
    /// Starts watching the folders of `show`'s sources.
    pub fn watch(show: &Show) -> Result<Reloader, ReloadError> {
        let files: BTreeSet<PathBuf> = show.sources.iter().map(|p| identity(p)).collect();
        let folders: BTreeSet<PathBuf> = files
            .iter()
            .filter_map(|p| p.parent().map(Path::to_path_buf))
            .collect();
        let show_path = show.path.clone();
        let variant = show.variant.clone();
        let running = show.figure.clone();
        let sources = show.sources.clone();
        let (change_tx, change_rx) = channel::unbounded::<(Instant, PathBuf)>();
        let (result_tx, result_rx) = channel::unbounded();
        let watched = files.clone();
        let mut debouncer = new_debouncer(
            DEBOUNCE,
            Some(Duration::from_millis(10)),
            move |r: DebounceEventResult| {
                let Ok(events) = r else { return };
                for e in events {
                    for p in &e.paths {
                        let p = identity(p);
                        if watched.contains(&p) {
                            let _ = change_tx.send((Instant::now(), p));
                        }
                    }
                }
            },
        )
        .map_err(|source| ReloadError::Watch {
            path: show_path.clone(),
            source,
        })?;
        for f in &folders {
            debouncer
                .watch(f, RecursiveMode::NonRecursive)
                .map_err(|source| ReloadError::Watch {
                    path: f.clone(),
                    source,
                })?;
        }
        std::thread::Builder::new()
            .name("show-reload".into())
            // Compiling scripts recurses; give it room.
            .stack_size(16 << 20)
            .spawn(move || {
                rebuild_loop(
                    &show_path,
                    variant.as_deref(),
                    &running,
                    sources,
                    &change_rx,
                    &result_tx,
                )
            })
            .map_err(ReloadError::Thread)?;
        Ok(Reloader {
            _debouncer: debouncer,
            results: result_rx,
            last_latency: None,
        })
    }

    /// Rebuilt shows (or refusals) since the last call; never blocks.
    pub fn poll(&mut self) -> Vec<ReloadResult> {
        let mut out = Vec::new();
        while let Ok((seen, r)) = self.results.try_recv() {
            self.last_latency = Some(seen.elapsed());
            out.push(r);
        }
        out
    }

    /// Waits up to `timeout` for the next rebuild (for tests and tools).
    pub fn wait(&mut self, timeout: Duration) -> Option<(Duration, ReloadResult)> {
        let (seen, r) = self.results.recv_timeout(timeout).ok()?;
        let latency = seen.elapsed();
        self.last_latency = Some(latency);
        Some((latency, r))
    }
}

/// How often the show's files are looked at besides the file watch, which
/// loses a folder that is deleted or replaced (a `git checkout`, a folder
/// copied over) and does not know files a reload added.
pub const POLL: Duration = Duration::from_millis(500);

/// What a file looks like from outside: kind, size, time, identity (and
/// for a link, where it leads). A change in any is a save.
type Stamp = Option<(
    bool,
    u64,
    Option<std::time::SystemTime>,
    u64,
    Option<PathBuf>,
)>;

fn stamp(p: &Path) -> Stamp {
    let link = std::fs::symlink_metadata(p).ok()?;
    let target = link
        .file_type()
        .is_symlink()
        .then(|| std::fs::read_link(p).ok())
        .flatten();
    let meta = std::fs::metadata(p).ok();
    #[cfg(unix)]
    let ino = {
        use std::os::unix::fs::MetadataExt;
        meta.as_ref().map_or(link.ino(), |m| m.ino())
    };
    #[cfg(not(unix))]
    let ino = 0;
    Some((
        meta.as_ref().is_some_and(|m| m.is_file()),
        meta.as_ref().map_or(0, |m| m.len()),
        meta.as_ref().and_then(|m| m.modified().ok()),
        ino,
        target,
    ))
}

/// How long the files must stay unchanged before a failed rebuild is
/// reported: a save written in two parts (half the file, a pause, the
/// rest) fails to load after the first part, and is not an error to show.
pub const REFUSE_AFTER: Duration = Duration::from_millis(400);

/// What the show's files hold, to tell a real edit from a save that
/// changed nothing (vim's backup-and-rename, two files saved together).
fn fingerprint(files: &[PathBuf]) -> Vec<Option<u64>> {
    use std::hash::{Hash, Hasher};
    files
        .iter()
        .map(|f| {
            let text = crate::diag::read_text(f, crate::diag::caps::CALIBRATION_BYTES).ok()?;
            let mut h = std::collections::hash_map::DefaultHasher::new();
            text.hash(&mut h);
            Some(h.finish())
        })
        .collect()
}

/// Waits for changes (from the watch, or found by looking every [`POLL`]),
/// lets the files settle, rebuilds the show. A rebuild whose files hold
/// what the last result was built from is not sent again; a failed one is
/// sent only once the files have been quiet for [`REFUSE_AFTER`].
fn rebuild_loop(
    show: &Path,
    variant: Option<&str>,
    running: &Arc<Figure>,
    mut files: Vec<PathBuf>,
    changes: &Receiver<(Instant, PathBuf)>,
    results: &Sender<(Instant, ReloadResult)>,
) {
    let mut stamps: Vec<Stamp> = files.iter().map(|f| stamp(f)).collect();
    // What the last result (or the running show) was built from.
    let mut last_built = fingerprint(&files);
    // What the running version was built from, file by file: a new
    // version names the files that changed since it.
    let mut running_files: Vec<(PathBuf, Option<u64>)> = files
        .iter()
        .cloned()
        .zip(last_built.iter().copied())
        .collect();
    loop {
        let (mut first_seen, mut path) = match changes.recv_timeout(POLL) {
            Ok(change) => change,
            Err(channel::RecvTimeoutError::Disconnected) => return,
            Err(channel::RecvTimeoutError::Timeout) => {
                let now: Vec<Stamp> = files.iter().map(|f| stamp(f)).collect();
                match files
                    .iter()
                    .zip(now.iter().zip(&stamps))
                    .find(|(_, (a, b))| a != b)
                {
                    Some((f, _)) => (Instant::now(), f.clone()),
                    None => continue,
                }
            }
        };
        let r = loop {
            // Take every change already queued: one rebuild for a burst.
            while let Ok((t, p)) = changes.try_recv() {
                first_seen = first_seen.min(t);
                path = p;
            }
            settle(&path);
            // Later changes are seen by the next look.
            stamps = files.iter().map(|f| stamp(f)).collect();
            let load =
                std::panic::catch_unwind(|| Show::load_for_run(show, variant, Some(running)));
            match load {
                Ok(Ok(mut s)) => {
                    // A reload may bring files (a new animation, a module).
                    if s.sources != files {
                        files = s.sources.clone();
                        stamps = files.iter().map(|f| stamp(f)).collect();
                    }
                    let now: Vec<(PathBuf, Option<u64>)> =
                        files.iter().cloned().zip(fingerprint(&files)).collect();
                    s.changed = now
                        .iter()
                        .filter(|f| !running_files.contains(f))
                        .map(|(p, _)| p.clone())
                        .collect();
                    running_files = now;
                    break Ok(Box::new(s));
                }
                Ok(Err(d)) => match changes.recv_timeout(REFUSE_AFTER) {
                    // More is being written: try again with it.
                    Ok((t, p)) => {
                        first_seen = first_seen.min(t);
                        path = p;
                    }
                    Err(channel::RecvTimeoutError::Disconnected) => return,
                    Err(channel::RecvTimeoutError::Timeout) => {
                        let now: Vec<Stamp> = files.iter().map(|f| stamp(f)).collect();
                        if now == stamps {
                            break Err(d.to_string());
                        }
                    }
                },
                Err(_) => {
                    break Err(format!(
                        "{}: error: internal error while loading the show (a skyshow defect; please report it)",
                        show.display()
                    ));
                }
            }
        };
        let built = fingerprint(&files);
        if built == last_built {
            // The files hold what was last built from: nothing to say.
            continue;
        }
        last_built = built;
        if results.send((first_seen, r)).is_err() {
            return;
        }
    }
}

/// Waits (up to half a second) until `path` exists, is not empty, and reads
/// the same twice 15 ms apart: a truncate-then-write save is finished. A
/// path that is no regular file or too large returns at once (the load
/// says why).
fn settle(path: &Path) {
    use crate::diag::{ReadError, caps, read_text};
    let deadline = Instant::now() + Duration::from_millis(500);
    let mut last: Option<String> = None;
    while Instant::now() < deadline {
        match read_text(path, caps::CALIBRATION_BYTES) {
            Ok(now) if !now.is_empty() => {
                if last.as_ref() == Some(&now) {
                    return;
                }
                last = Some(now);
            }
            Err(ReadError::NotAFile(_) | ReadError::TooLarge { .. }) => return,
            _ => last = None,
        }
        std::thread::sleep(Duration::from_millis(15));
    }
}
