//! The reload experiment: the time from saving a show file to the new
//! version being ready.
//!
//! [`run`] copies the show's folder and the animations beside it into a
//! temporary place, watches the copy as `skyshow run` does
//! ([`Reloader`]), and saves [`ReloadSetup::edits`] changes to it
//! (write-then-rename, as editors save), timing each from the save to the
//! rebuilt show arriving. All times are wall-clock milliseconds.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::show::Show;
use crate::show::reload::{DEBOUNCE, Reloader};

use super::super::report::quantile;
use super::ExperimentError;

/// How long one edit may take to arrive.
const WAIT_S: u64 = 5;

/// The show to edit, and how often.
#[derive(Debug, Clone, PartialEq)]
pub struct ReloadSetup {
    pub show: PathBuf,
    pub edits: usize,
}

/// How fast the edits arrived.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReloadReport {
    pub edits: usize,
    pub debounce_ms: f64,
    /// One load of the show: parse, validate, compile.
    pub load_validate_compile_ms: f64,
    pub save_to_ready_ms: SaveToReady,
}

/// Times from a save to the rebuilt show, ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SaveToReady {
    pub median: f64,
    pub p90: f64,
    pub max: f64,
}

/// Copies the files of the folders a show names (`shows`, `shows/figures`,
/// `animations` under `root`) to `tmp`.
fn copy_show_folders(root: &Path, tmp: &Path) -> Result<(), ExperimentError> {
    for sub in ["shows", "shows/figures", "animations"] {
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
    let result = edit_and_time(show, root, &tmp, setup.edits);
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

/// The experiment in the copy at `tmp`.
fn edit_and_time(
    show: &Path,
    root: &Path,
    tmp: &Path,
    edits: usize,
) -> Result<ReloadReport, ExperimentError> {
    copy_show_folders(root, tmp)?;
    let copy = tmp.join("shows").join(show.file_name().unwrap_or_default());
    let loaded = Show::load(&copy).map_err(ExperimentError::Show)?;
    let load_start = Instant::now();
    Show::load(&copy).map_err(ExperimentError::Show)?;
    let load_ms = load_start.elapsed().as_secs_f64() * 1e3;
    let mut reloader = Reloader::watch(&loaded)?;
    std::thread::sleep(Duration::from_millis(200));
    let text = std::fs::read_to_string(&copy).map_err(ExperimentError::io(&copy))?;
    let mut latencies = Vec::new();
    for k in 0..edits {
        let edited = format!("{text}\n# edit {k}\n");
        let part = copy.with_extension("yaml.part");
        std::fs::write(&part, edited).map_err(ExperimentError::io(&part))?;
        let saved = Instant::now();
        std::fs::rename(&part, &copy).map_err(ExperimentError::io(&copy))?;
        match reloader.wait(Duration::from_secs(WAIT_S)) {
            Some((_, Ok(_))) => latencies.push(saved.elapsed().as_secs_f64() * 1e3),
            Some((_, Err(e))) => return Err(ExperimentError::ReloadRefused(e)),
            None => return Err(ExperimentError::ReloadTimeout(WAIT_S)),
        }
        std::thread::sleep(Duration::from_millis(150));
    }
    latencies.sort_by(f64::total_cmp);
    Ok(ReloadReport {
        edits,
        debounce_ms: DEBOUNCE.as_secs_f64() * 1e3,
        load_validate_compile_ms: load_ms,
        save_to_ready_ms: SaveToReady {
            median: quantile(&latencies, 0.5),
            p90: quantile(&latencies, 0.9),
            max: quantile(&latencies, 1.0),
        },
    })
}
