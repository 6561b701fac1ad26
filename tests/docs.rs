//! The commands the README's quick start and the tutorial show (issue 18):
//! each is run, shortened (`--fast`, `--throws 2`, no recording), and must
//! succeed without a panic. A command that stops working fails here before
//! a new user finds it.

use std::process::Command;

use crate::util::{Sandbox, repo};

/// The shell lines of a document's ```sh blocks that run skyshow.
fn commands(doc: &str) -> Vec<String> {
    let text = std::fs::read_to_string(repo().join(doc)).unwrap();
    let mut out = Vec::new();
    let mut in_block = false;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_block = !in_block && (t == "```sh" || t == "```bash");
            continue;
        }
        if !in_block {
            continue;
        }
        let code = t.split(" #").next().unwrap_or_default().trim();
        for prefix in ["bash .ci/skyshow ", "skyshow "] {
            if let Some(rest) = code.strip_prefix(prefix) {
                out.push(rest.to_string());
            }
        }
    }
    out
}

/// `args` made short: a run is fast, throws twice, records nothing unless
/// asked, and serves its view on a free port.
fn shortened(args: &str) -> Vec<String> {
    let mut words: Vec<String> = args.split_whitespace().map(str::to_string).collect();
    let sub = words.first().cloned().unwrap_or_default();
    if let Some(i) = words.iter().position(|w| w == "--view") {
        words.insert(i + 1, "127.0.0.1:0".into());
    }
    let has = |w: &[String], flag: &str| w.iter().any(|x| x == flag);
    if ["run", "sim", "replay"].contains(&sub.as_str()) && !has(&words, "--fast") {
        words.push("--fast".into());
    }
    if sub == "run" || sub == "sim" {
        words.extend(["--throws".to_string(), "2".to_string()]);
    }
    if sub == "run" {
        if !has(&words, "--record") {
            words.push("--no-record".into());
        }
        words.extend(["--status-s".to_string(), "0".to_string()]);
    }
    words
}

#[test]
fn every_command_of_the_quick_start_and_the_tutorial_works() {
    let mut all: Vec<(String, String)> = Vec::new();
    for doc in ["README.md", "docs/TUTORIAL.md"] {
        for c in commands(doc) {
            all.push((doc.to_string(), c));
        }
    }
    assert!(
        all.iter()
            .any(|(d, c)| d == "README.md" && c.starts_with("run ")),
        "{all:?}"
    );
    assert!(
        all.iter()
            .any(|(d, c)| d == "docs/TUTORIAL.md" && c.starts_with("replay ")),
        "{all:?}"
    );
    let sandbox = Sandbox::new();
    // The tutorial replays a take it names: record one there first.
    for (_, c) in &all {
        let words: Vec<&str> = c.split_whitespace().collect();
        if words.first() == Some(&"replay") {
            let take = words[1];
            let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
                .current_dir(sandbox.dir.path())
                .args(["run", "shows/catch.yaml", "--fast", "--throws", "2"])
                .args(["--status-s", "0", "--record", take])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
    for (doc, c) in &all {
        let args = shortened(c);
        let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .current_dir(sandbox.dir.path())
            .args(&args)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string()
            + String::from_utf8_lossy(&out.stderr).as_ref();
        assert!(
            out.status.success() && !text.contains("panicked"),
            "{doc}: `skyshow {c}` (run as `skyshow {}`) failed:\n{text}",
            args.join(" ")
        );
    }
}

#[test]
fn the_juggle_show_juggles_out_of_the_box() {
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(repo().join("shows/juggle.yaml"))
        .args(["--fast", "--throws", "10", "--no-record", "--status-s", "0"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("the simulated guest throwing as `juggler` (the show's `partner:`)"),
        "{text}"
    );
    let caught = text
        .lines()
        .filter(|l| l.contains("sim: throw") && l.contains("caught"))
        .count();
    assert!(caught >= 5, "{caught} of 10 caught:\n{text}");
    // The console's numbers are rounded to what matters.
    let long = text
        .lines()
        .chain(
            Command::new(env!("CARGO_BIN_EXE_skyshow"))
                .arg("run")
                .arg(repo().join("shows/catch.yaml"))
                .args(["--fast", "--throws", "3", "--no-record", "--status-s", "0"])
                .output()
                .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
                .unwrap()
                .lines(),
        )
        .filter(|l| {
            l.split(|c: char| !(c.is_ascii_digit() || c == '.'))
                .any(|w| w.split('.').nth(1).is_some_and(|d| d.len() > 3))
        })
        .map(str::to_string)
        .collect::<Vec<_>>();
    assert!(long.is_empty(), "raw numbers on the console: {long:?}");
}

#[test]
fn sim_ends_after_its_throws_even_when_a_ball_stays_in_the_palm() {
    // Seed 1's first ball lands in the standby figure's open palm.
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .current_dir(repo())
        .args(["sim", "--throws", "4", "--fast", "--seed", "1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("e-stop (the show is done)"), "{err}");
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().any(|r| r["hand"] == "dropped"), "{rows:?}");
    assert!(rows.iter().all(|r| !r["landing"].is_null()), "{rows:?}");
}

#[test]
fn a_show_looking_for_colours_not_in_view_says_so() {
    // The juggle show looks for green; a novice throws red.
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(repo().join("shows/juggle.yaml"))
        .args([
            "--fast",
            "--profile",
            "novice",
            "--max-s",
            "12",
            "--no-record",
        ])
        .args(["--status-s", "0"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let said: Vec<&str> = text.lines().filter(|l| l.contains("perception:")).collect();
    assert_eq!(said.len(), 1, "{text}");
    assert!(
        said[0].contains("no green ball seen for 5 s, but red balls are in view"),
        "{}",
        said[0]
    );
    // The catch show with its own partner never says it.
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(repo().join("shows/catch.yaml"))
        .args(["--fast", "--throws", "4", "--no-record", "--status-s", "0"])
        .output()
        .unwrap();
    assert!(!String::from_utf8_lossy(&out.stdout).contains("perception:"));
}
