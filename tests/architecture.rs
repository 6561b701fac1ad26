//! The dependency rules (docs/ARCHITECTURE.md): nothing in the engine uses
//! the simulator, and the simulator knows nothing of shows. The simulator
//! (`engine/src/sim/`) stands behind the engine's own doors, the sensor
//! source, the figure output and the clock, like a real camera and a real
//! figure; only the simulator itself, the lab (`engine/src/lab/`: the
//! experiments, the soak, the calibration session, the behaviour test
//! runner) and the command line may name it. The simulator names neither
//! the show nor the lab, only the command line names the lab, and the
//! loop's doors (cameras, perception, outputs) never name the loop. These
//! tests read every engine source file and fail on any use that breaks a
//! rule; another checks that the loop is assembled in one place,
//! `runtime::drive`.

use std::path::{Path, PathBuf};

use crate::util::repo;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a line, without its comment.
fn code(line: &str) -> &str {
    let t = line.trim_start();
    if t.starts_with("//") {
        return "";
    }
    match line.find("//") {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Every line of code (comments left out) in the engine's files that
/// `may` does not allow and that names one of `modules`, as `file:line:
/// text`.
fn uses_of(modules: &[&str], may: impl Fn(&Path) -> bool) -> Vec<String> {
    let src = repo().join("engine/src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 40, "{} files", files.len());
    let mut offenders = Vec::new();
    for f in files.iter().filter(|f| !may(f)) {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let c = code(line);
            let uses = modules.iter().any(|m| {
                [
                    format!("crate::{m}"),
                    format!("super::{m}"),
                    format!("skyshow::{m}"),
                    format!("{m}::"),
                ]
                .iter()
                .any(|pat| c.contains(pat.as_str()))
            });
            // lib.rs declares the modules; that is all it may do.
            let declaration = modules.iter().any(|m| c.trim() == format!("pub mod {m};"));
            if uses && !declaration {
                offenders.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
            }
        }
    }
    offenders
}

fn src(dir: &str) -> PathBuf {
    repo().join("engine/src").join(dir)
}

#[test]
fn nothing_outside_the_simulator_the_lab_and_the_command_line_uses_the_simulator() {
    let offenders = uses_of(&["sim"], |p| {
        p.starts_with(src("sim"))
            || p.starts_with(src("lab"))
            || p.starts_with(src("cli"))
            || p == src("main.rs")
    });
    assert!(
        offenders.is_empty(),
        "the engine uses the simulator (docs/ARCHITECTURE.md, the dependency rules):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn the_simulator_knows_nothing_of_shows_nor_of_the_lab() {
    let in_sim = |p: &Path| p.starts_with(src("sim"));
    let offenders = uses_of(&["show", "lab", "ik", "envelope", "animation"], |p| {
        !in_sim(p)
    });
    assert!(
        offenders.is_empty(),
        "the simulator names the show's side (docs/ARCHITECTURE.md, the dependency rules):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn the_figure_names_nothing_of_the_ik_that_reads_it() {
    // The figure file says which IK and which calibration grid; the IK
    // reads them from `figure/`, never the other way round.
    let offenders = uses_of(&["ik"], |p| !p.starts_with(src("figure")));
    assert!(
        offenders.is_empty(),
        "figure/ names the IK (docs/ARCHITECTURE.md, the dependency rules):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn only_the_command_line_uses_the_lab() {
    let offenders = uses_of(&["lab"], |p| {
        p.starts_with(src("lab")) || p.starts_with(src("cli")) || p == src("main.rs")
    });
    assert!(
        offenders.is_empty(),
        "the engine uses the lab (docs/ARCHITECTURE.md, the dependency rules):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn the_boundary_lies_below_the_loop() {
    // Cameras, perception and outputs are the loop's doors: the loop
    // (`runtime/`) names them, never the other way round. The messages
    // through the doors (`perception/observation.rs`) and the clock
    // (`clock.rs`) lie below the loop.
    let below = [
        "camera",
        "perception",
        "output",
        "figure",
        "envelope",
        "prediction",
    ];
    let offenders = uses_of(&["runtime"], |p| {
        !(below.iter().any(|d| p.starts_with(src(d))) || p == src("clock.rs"))
    });
    assert!(
        offenders.is_empty(),
        "a door of the loop names the loop (docs/ARCHITECTURE.md, the dependency rules):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn ros_2_lies_below_the_doors_that_use_it() {
    // The middleware knows nothing of the loop, the show, the simulator,
    // nor the camera source and output built on it.
    let offenders = uses_of(
        &["runtime", "show", "sim", "lab", "camera", "output", "cli"],
        |p| !p.starts_with(src("ros2")),
    );
    assert!(
        offenders.is_empty(),
        "ros2/ names what it lies below (docs/ARCHITECTURE.md, the dependency rules):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn the_rule_is_checked_by_what_it_reads() {
    // The check itself: a use of the simulator is found, a comment is not.
    assert!(code("use crate::sim::rng; // x").contains("crate::sim"));
    assert_eq!(code("    // see sim::driver"), "");
    assert!(!code("let x = 1; // sim::world").contains("sim::"));
}

#[test]
fn the_loop_is_assembled_in_one_place() {
    // Every run goes through runtime::drive: no other engine file builds
    // the loop itself (tests may, to test the loop).
    let src = repo().join("engine/src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let builders: Vec<String> = files
        .iter()
        .filter(|f| {
            std::fs::read_to_string(f)
                .unwrap()
                .lines()
                .any(|l| code(l).contains("ControlLoop {") && !code(l).contains("impl"))
        })
        .map(|f| f.strip_prefix(&src).unwrap().display().to_string())
        .collect();
    assert_eq!(builders, vec!["runtime/mod.rs".to_string()]);
}
