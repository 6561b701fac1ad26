//! The standing corpus of bad inputs: `tests/corpus/*.yaml`, one case per
//! file, each with the diagnostic it must produce.
//!
//! A case edits a copy of `shows/` and `animations/` (a [`Sandbox`]), then
//! either loads something in-process or runs the `skyshow` command in the
//! sandbox (with a time limit), and expects its output to contain
//! `FILE:LINE:COL: error: MESSAGE`, the place found from a text in the
//! edited file. It must not panic, hang, or pass silently.
//!
//! ```yaml
//! about: what broke, and where it was found
//! edit:                       # replace `replace` by `with` (once) in `file`
//!   - {file: shows/figures/sky.yaml, replace: "control_rate_hz: 30", with: "control_rate_hz: 29.5"}
//! write: {shows/lib.rhai: "fn f() { 1 }"}     # new files
//! link: {shows/lib.rhai: /etc/passwd}        # symbolic links
//! load: show                  # show | scenario | figure | perception |
//!                             # calibration | animation | camera | sequence
//! path: shows/catch.yaml      # what to load (default: the catch show)
//! command: [graph, shows/catch.yaml]   # instead of `load`: run skyshow
//! expect:
//!   file: shows/figures/sky.yaml     # the file the error is in
//!   at: "control_rate_hz: 29.5"      # the place: where this text starts
//!   message: "control_rate_hz must be a whole number"
//!   exit: 2                          # for `command`: the exit code
//! ```

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

use crate::util::{Sandbox, repo};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    about: String,
    #[serde(default)]
    edit: Vec<Edit>,
    #[serde(default)]
    write: BTreeMap<String, String>,
    #[serde(default)]
    link: BTreeMap<String, String>,
    load: Option<String>,
    path: Option<String>,
    command: Option<Vec<String>>,
    expect: Expect,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Edit {
    file: String,
    replace: String,
    with: String,
    /// Replace every occurrence (default: the first).
    #[serde(default)]
    all: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Expect {
    /// The file the diagnostic names (none: a message without a place,
    /// such as a command-line error).
    file: Option<String>,
    /// Where the diagnostic points: the first occurrence of this text in
    /// the edited file (its line, and the column it starts at).
    at: Option<String>,
    /// Point at the line of `at` only, any column.
    #[serde(default)]
    any_col: bool,
    message: String,
    exit: Option<i32>,
}

/// The output of running a case, and the exit code for commands.
fn run_case(s: &Sandbox, case: &Case) -> (String, Option<i32>) {
    let path = s.path(case.path.as_deref().unwrap_or("shows/catch.yaml"));
    if let Some(args) = &case.command {
        return run_command(s, args);
    }
    let load = case.load.as_deref().unwrap_or("show");
    let text = match load {
        "show" => match skyshow::show::Show::load(&path) {
            Ok(_) => "loaded".to_string(),
            Err(d) => d.to_string(),
        },
        "scenario" => match skyshow::lab::scenario::run(&path) {
            Ok(o) => format!("ran: {}", o.failures),
            Err(d) => d.to_string(),
        },
        "figure" => match skyshow::figure::Figure::load(&path) {
            Ok(_) => "loaded".to_string(),
            Err(e) => e.to_string(),
        },
        "perception" => match skyshow::perception::PerceptionConfig::load(&path) {
            Ok(_) => "loaded".to_string(),
            Err(e) => e.to_string(),
        },
        "calibration" => {
            let f = skyshow::figure::Figure::load(&s.path("shows/figures/sky.yaml")).unwrap();
            match skyshow::ik::Calibration::load(&path, &f) {
                Ok(_) => "loaded".to_string(),
                Err(e) => e.to_string(),
            }
        }
        "animation" => {
            let f = skyshow::figure::Figure::load(&s.path("shows/figures/sky.yaml")).unwrap();
            match skyshow::animation::Clip::load("case", &path, &f) {
                Ok(_) => "loaded".to_string(),
                Err(e) => e.to_string(),
            }
        }
        "camera" => match skyshow::perception::CameraModel::load(&path) {
            Ok(_) => "loaded".to_string(),
            Err(e) => e,
        },
        "sequence" => match skyshow::perception::sequence::Sequence::open(&path) {
            Ok(_) => "loaded".to_string(),
            Err(e) => e.to_string(),
        },
        other => panic!("unknown load kind `{other}`"),
    };
    (text, None)
}

/// Runs `skyshow ARGS` in the sandbox, for at most 60 s.
fn run_command(s: &Sandbox, args: &[String]) -> (String, Option<i32>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .args(args)
        .current_dir(s.dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("`skyshow {}` ran for more than 60 s", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (text, out.status.code())
}

/// `FILE:LINE:COL` for the first occurrence of `at` in the sandbox file.
fn place(s: &Sandbox, file: &str, at: &str, any_col: bool) -> Result<String, String> {
    let text = std::fs::read_to_string(s.path(file)).map_err(|e| format!("{file}: {e}"))?;
    let (line, l) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains(at))
        .ok_or_else(|| format!("{file} has no `{at}` (the case's `at`)"))?;
    let col = l.find(at).unwrap_or(0) + 1;
    let name = Path::new(file).file_name().unwrap().to_string_lossy();
    Ok(if any_col {
        format!("{name}:{}:", line + 1)
    } else {
        format!("{name}:{}:{col}:", line + 1)
    })
}

fn check(name: &str, case: &Case) -> Result<(), String> {
    let s = Sandbox::new();
    for e in &case.edit {
        let p = s.path(&e.file);
        let text = std::fs::read_to_string(&p).map_err(|err| format!("{}: {err}", e.file))?;
        if !text.contains(&e.replace) {
            return Err(format!("{} has no `{}` to replace", e.file, e.replace));
        }
        let new = if e.all {
            text.replace(&e.replace, &e.with)
        } else {
            text.replacen(&e.replace, &e.with, 1)
        };
        std::fs::write(&p, new).unwrap();
    }
    for (rel, text) in &case.write {
        let p = s.path(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    for (rel, target) in &case.link {
        let p = s.path(rel);
        let _ = std::fs::remove_file(&p);
        let target = target.replace("{sandbox}", &s.dir.path().display().to_string());
        std::os::unix::fs::symlink(target, &p).unwrap();
    }
    let (out, code) = run_case(&s, case);
    let e = &case.expect;
    let want = match (&e.file, &e.at) {
        (Some(f), Some(at)) => format!("{} error: {}", place(&s, f, at, e.any_col)?, e.message),
        _ => e.message.clone(),
    };
    let found = if e.any_col {
        let (prefix, _) = want.split_once(" error: ").unwrap_or((&want, ""));
        out.lines()
            .any(|l| l.contains(prefix) && l.contains(&e.message))
    } else {
        out.contains(&want)
    };
    if !found {
        return Err(format!(
            "{name} ({}):\n  expected: {want}\n  got:\n{out}",
            case.about
        ));
    }
    if out.contains("panicked") {
        return Err(format!("{name}: panicked:\n{out}"));
    }
    if let (Some(want), Some(got)) = (e.exit, code)
        && want != got
    {
        return Err(format!("{name}: exit code {got}, expected {want}:\n{out}"));
    }
    Ok(())
}

#[test]
fn every_bad_input_in_the_corpus_gets_its_located_error() {
    let dir = repo().join("tests/corpus");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    names.sort();
    assert!(names.len() >= 40, "the corpus has {} cases", names.len());
    let failures: Vec<String> = std::thread::scope(|scope| {
        let handles: Vec<_> = names
            .chunks(names.len().div_ceil(4))
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .iter()
                        .filter_map(|p| {
                            let name = p.file_name().unwrap().to_string_lossy().to_string();
                            let text = std::fs::read_to_string(p).unwrap();
                            let case: Case = match serde_yaml::from_str(&text) {
                                Ok(c) => c,
                                Err(e) => return Some(format!("{name}: the case itself: {e}")),
                            };
                            match std::panic::catch_unwind(|| check(&name, &case)) {
                                Ok(r) => r.err(),
                                Err(_) => Some(format!("{name}: the case panicked")),
                            }
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        names.len(),
        failures.join("\n\n")
    );
}
