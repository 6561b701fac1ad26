//! The dependency rule (docs/ARCHITECTURE.md): nothing in the engine uses
//! the simulator. The simulator (`engine/src/sim/`) stands behind the
//! engine's own doors, the sensor source, the figure output and the clock,
//! like a real camera and a real figure; only the simulator itself and the
//! command line (which assembles simulated runs) may name it. This test
//! reads every engine source file and fails on any use of `sim`; another
//! checks that the loop is assembled in one place, `runtime::drive`.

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

#[test]
fn nothing_outside_the_simulator_uses_it() {
    let src = repo().join("engine/src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 40, "{} files", files.len());
    let allowed = |p: &Path| {
        p.starts_with(src.join("sim")) || p.starts_with(src.join("cli")) || p == src.join("main.rs")
    };
    let mut offenders = Vec::new();
    for f in files.iter().filter(|f| !allowed(f)) {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let c = code(line);
            let uses = ["crate::sim", "super::sim", "skyshow::sim", "sim::"]
                .iter()
                .any(|pat| c.contains(pat));
            // lib.rs declares the module; that is all it may do.
            let declaration = c.trim() == "pub mod sim;";
            if uses && !declaration {
                offenders.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "the engine uses the simulator (docs/ARCHITECTURE.md, the dependency rule):\n{}",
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
