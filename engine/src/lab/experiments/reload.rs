//! The reload experiment: the time from saving a show file to the new
//! version being ready.
//!
//! [`run`] copies the show's folder and the animations beside it into a
//! temporary place, watches the copy as `skyshow run` does
//! ([`Reloader`]), and saves [`ReloadSetup::edits`] changes to it in one of
//! the ways editors save ([`SaveStyle`]), timing each from the end of the
//! save to the rebuilt show arriving (ready) and to the first tick of a
//! 30 Hz loop that runs it (live: the loop takes a new show at a tick
//! boundary, swaps it in and ticks it, as `skyshow run` does), optionally
//! while [`ReloadSetup::hog`] threads keep both cores busy (a build beside
//! the rehearsal). All times are wall-clock milliseconds.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::runtime::{Controller, TickInput};
use crate::show::Show;
use crate::show::reload::{DEBOUNCE, Reloader};
use crate::show::runtime::ShowRuntime;

use super::super::report::quantile;
use super::ExperimentError;

/// How long one edit may take to arrive.
const WAIT_S: u64 = 5;

/// How a save is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SaveStyle {
    /// A temporary file renamed over the show (most editors, Python's
    /// `os.replace`, `sed -i`).
    Rename,
    /// The show truncated and written in place (`cat >`, some editors).
    InPlace,
    /// vim's default: the show renamed to a backup, a new file written,
    /// the backup removed.
    Vim,
    /// Truncated, half the file written, 0.2 s of nothing, the rest (a slow
    /// writer or a network share).
    TwoPart,
}

impl std::str::FromStr for SaveStyle {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "rename" => Ok(SaveStyle::Rename),
            "in-place" => Ok(SaveStyle::InPlace),
            "vim" => Ok(SaveStyle::Vim),
            "two-part" => Ok(SaveStyle::TwoPart),
            _ => Err(format!(
                "unknown save style `{s}` (rename, in-place, vim, two-part)"
            )),
        }
    }
}

/// The show to edit, how often, how, and under what load.
#[derive(Debug, Clone, PartialEq)]
pub struct ReloadSetup {
    pub show: PathBuf,
    pub edits: usize,
    pub style: SaveStyle,
    /// Threads that spin for the whole experiment (0: none).
    pub hog: usize,
}

/// How fast the edits arrived.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReloadReport {
    pub edits: usize,
    pub style: SaveStyle,
    pub hog_threads: usize,
    pub debounce_ms: f64,
    /// One load of the show: parse, validate, compile.
    pub load_validate_compile_ms: f64,
    pub save_to_ready_ms: SaveToReady,
    /// To the end of the first tick that ran the new show.
    pub save_to_live_ms: SaveToReady,
}

/// Times from a save to the rebuilt show, ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SaveToReady {
    pub median: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

/// Copies the files of the folders a show names (`shows`, `shows/figures`,
/// `animations` under `root`) to `tmp`.
fn copy_show_folders(root: &Path, tmp: &Path) -> Result<(), ExperimentError> {
    for sub in ["shows", "shows/figures", "shows/lib", "animations"] {
        let from = root.join(sub);
        let to = tmp.join(sub);
        std::fs::create_dir_all(&to).map_err(ExperimentError::io(&to))?;
        for e in std::fs::read_dir(&from).map_err(ExperimentError::io(&from))? {
            let p = e.map_err(ExperimentError::io(&from))?.path();
            if p.is_file() {
                let dest = to.join(p.file_name().unwrap_or_default());
                std::fs::copy(&p, &dest).map_err(ExperimentError::io(&dest))?;
            }
        }
    }
    Ok(())
}

/// Runs the reload experiment.
pub fn run(setup: &ReloadSetup) -> Result<ReloadReport, ExperimentError> {
    let show = &setup.show;
    let src = show.parent().unwrap_or(Path::new("."));
    let root = src.parent().unwrap_or(Path::new("."));
    let tmp = std::env::temp_dir().join(format!("skyshow-reload-{}", std::process::id()));
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let hogs: Vec<_> = (0..setup.hog)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let result = edit_and_time(show, root, &tmp, setup.edits, setup.style).map(|mut r| {
        r.hog_threads = setup.hog;
        r
    });
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for h in hogs {
        let _ = h.join();
    }
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

/// Saves `text` over `path` in `style`; returns when the save ended.
fn save(path: &Path, text: &str, style: SaveStyle) -> Result<Instant, ExperimentError> {
    use std::io::Write;
    let io = ExperimentError::io(path);
    match style {
        SaveStyle::Rename => {
            let part = path.with_extension("yaml.part");
            std::fs::write(&part, text).map_err(ExperimentError::io(&part))?;
            std::fs::rename(&part, path).map_err(io)?;
        }
        SaveStyle::InPlace => std::fs::write(path, text).map_err(io)?,
        SaveStyle::Vim => {
            let backup = path.with_extension("yaml~");
            std::fs::rename(path, &backup).map_err(ExperimentError::io(&backup))?;
            std::fs::write(path, text).map_err(ExperimentError::io(path))?;
            std::fs::remove_file(&backup).map_err(ExperimentError::io(&backup))?;
        }
        SaveStyle::TwoPart => {
            let (a, b) = text.split_at(text.len() / 2);
            let mut f = std::fs::File::create(path).map_err(ExperimentError::io(path))?;
            f.write_all(a.as_bytes())
                .map_err(ExperimentError::io(path))?;
            f.flush().map_err(ExperimentError::io(path))?;
            std::thread::sleep(Duration::from_millis(200));
            f.write_all(b.as_bytes())
                .map_err(ExperimentError::io(path))?;
        }
    }
    Ok(Instant::now())
}

/// The experiment in the copy at `tmp`.
fn edit_and_time(
    show: &Path,
    root: &Path,
    tmp: &Path,
    edits: usize,
    style: SaveStyle,
) -> Result<ReloadReport, ExperimentError> {
    copy_show_folders(root, tmp)?;
    let copy = tmp.join("shows").join(show.file_name().unwrap_or_default());
    let loaded = Show::load(&copy).map_err(ExperimentError::Show)?;
    let load_start = Instant::now();
    Show::load(&copy).map_err(ExperimentError::Show)?;
    let load_ms = load_start.elapsed().as_secs_f64() * 1e3;
    let mut reloader = Reloader::watch(&loaded)?;
    let figure = loaded.figure.clone();
    let mut rt = ShowRuntime::new(loaded, 1);
    let envelope = crate::envelope::Envelope::new(figure.clone(), &figure.rest_pose());
    let commanded = envelope.current();
    let period_ns = (1e9 / figure.control_rate_hz) as u64;
    let epoch = Instant::now();
    std::thread::sleep(Duration::from_millis(200));
    let text = std::fs::read_to_string(&copy).map_err(ExperimentError::io(&copy))?;
    let mut latencies = Vec::new();
    let mut live = Vec::new();
    for k in 0..edits {
        let edited = format!("{text}\n# edit {k}\n");
        // Saves land anywhere between two ticks: the k-th at the fraction
        // k times the golden ratio of a period after a tick boundary.
        let since_ns = epoch.elapsed().as_nanos() as u64;
        let phase_ns = ((k as f64 * 0.618_034).fract() * period_ns as f64) as u64;
        let at_ns = (since_ns / period_ns + 1) * period_ns + phase_ns;
        std::thread::sleep(Duration::from_nanos(at_ns - since_ns));
        let saved = save(&copy, &edited, style)?;
        let show = match reloader.wait(Duration::from_secs(WAIT_S)) {
            Some((_, Ok(show))) => show,
            Some((_, Err(e))) => return Err(ExperimentError::ReloadRefused(e)),
            None => return Err(ExperimentError::ReloadTimeout(WAIT_S)),
        };
        latencies.push(saved.elapsed().as_secs_f64() * 1e3);
        // The loop's next tick boundary takes it.
        let since_ns = epoch.elapsed().as_nanos() as u64;
        let tick = since_ns / period_ns + 1;
        std::thread::sleep(Duration::from_nanos(tick * period_ns - since_ns));
        let now_s = (tick * period_ns) as f64 * 1e-9;
        rt.swap(*show, now_s);
        let input = TickInput {
            tick,
            t_ns: tick * period_ns,
            late_ns: 0,
            clock_start_ns: 0,
            new: &[],
            commanded: &commanded,
        };
        Controller::tick(&mut rt, &input);
        rt.messages.clear();
        live.push(saved.elapsed().as_secs_f64() * 1e3);
        std::thread::sleep(Duration::from_millis(150));
    }
    latencies.sort_by(f64::total_cmp);
    live.sort_by(f64::total_cmp);
    let summary = |v: &[f64]| SaveToReady {
        median: quantile(v, 0.5),
        p90: quantile(v, 0.9),
        p99: quantile(v, 0.99),
        max: quantile(v, 1.0),
    };
    Ok(ReloadReport {
        edits,
        style,
        hog_threads: 0,
        debounce_ms: DEBOUNCE.as_secs_f64() * 1e3,
        load_validate_compile_ms: load_ms,
        save_to_ready_ms: summary(&latencies),
        save_to_live_ms: summary(&live),
    })
}
