//! Real OpenNI2 recordings: `--camera openni2:FILE.oni` through OpenNI2's
//! own file driver (in its reader process), in lockstep and in real time,
//! `skyshow convert` to the folder format, and damaged files.
//!
//! `tests/data/oni/living_room.oni` is a real PrimeSense recording (MIT;
//! its README says where from): 12 frames of a living room, no ball.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::util::{Sandbox, repo};

fn living_room() -> PathBuf {
    repo().join("tests/data/oni/living_room.oni")
}

fn skyshow(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
    c.current_dir(dir);
    c
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `run shows/catch.yaml --camera openni2:FILE` to the log `log`.
fn run_oni(sandbox: &Sandbox, file: &Path, log: &str, extra: &[&str]) -> Output {
    skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "0"])
        .arg(format!("--camera=openni2:{}", file.display()))
        .args(["--output", &format!("log:{log}"), "--no-record"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_real_oni_recording_plays_in_lockstep_and_in_real_time() {
    // Before: refused at start ("the camera has no 640x480 30 Hz mode:
    // Stream setProperty(3) failed"): a file plays the modes it was
    // recorded in, and they cannot be set.
    let sandbox = Sandbox::new();
    let out = run_oni(&sandbox, &living_room(), "a.jsonl", &["--fast"]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("the OpenNI2 recording")
            && said.contains("(12 frames at 30 Hz, PrimeSense, Ltd. oni File")
            && said.contains("depth 640x480 and colour 640x480 at 30 Hz"),
        "{said}"
    );
    // It says which pose and registration it uses.
    assert!(
        said.contains("standing where the show's camera.yaml says")
            && said.contains("the depth is taken as registered to the colour"),
        "{said}"
    );
    assert!(said.contains("the recording has ended"), "{said}");
    assert!(
        said.contains("e-stop (the show is done): at rest"),
        "{said}"
    );
    let first = std::fs::read_to_string(sandbox.path("a.jsonl")).unwrap();
    // 12 frames (0.37 s), a second after the take, the ease to rest.
    let ticks = first.lines().count();
    assert!((40..120).contains(&ticks), "{ticks} ticks");
    // Lockstep: the same setpoints on every run, to the byte.
    let again = run_oni(&sandbox, &living_room(), "b.jsonl", &["--fast"]);
    assert!(again.status.success(), "{}", text(&again));
    assert!(first == std::fs::read_to_string(sandbox.path("b.jsonl")).unwrap());

    // Real time: at the recorded pace.
    let started = std::time::Instant::now();
    let out = run_oni(&sandbox, &living_room(), "r.jsonl", &[]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(said.contains("the recording has ended"), "{said}");
    let took = started.elapsed().as_secs_f64();
    assert!(
        took > 1.3,
        "{took} s: the take's 0.37 s and a second after it"
    );
}

#[test]
fn an_oni_recording_and_its_converted_folder_give_the_same_frames() {
    let sandbox = Sandbox::new();
    let dir = sandbox.path("living_room");
    let out = skyshow(&sandbox.path(""))
        .arg("convert")
        .arg(living_room())
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("wrote 12 frames"), "{}", text(&out));
    let frames = std::fs::read_to_string(dir.join("frames.csv")).unwrap();
    assert_eq!(frames.lines().count(), 13);
    assert!(frames.contains("\n0.011680,color/000000.png,depth/000000.png\n"));
    let perceive = |source: String| {
        let out = skyshow(&sandbox.path(""))
            .args(["perceive", &source, "--head-inline", "--head-every", "1"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out));
        String::from_utf8(out.stdout).unwrap()
    };
    let from_file = perceive(format!("openni2:{}", living_room().display()));
    let from_folder = perceive(dir.display().to_string());
    assert_eq!(from_file.lines().count(), 12);
    assert_eq!(from_file, from_folder, "the same detections and heads");
    // A real living room with red things in it, and no ball: none is found
    // (11 of its 12 frames held a false red ball before the background
    // model, docs/PERCEPTION.md).
    for line in from_file.lines() {
        assert!(
            line.contains("\"balls\":[]"),
            "a ball in a room with none: {line}"
        );
    }
}

#[test]
fn damaged_and_wrong_oni_files_are_refused_with_the_reason() {
    let sandbox = Sandbox::new();
    let bytes = std::fs::read(living_room()).unwrap();
    // Cut short: OpenNI2 refuses to open it.
    let cut = sandbox.path("cut.oni");
    std::fs::write(&cut, &bytes[..5000]).unwrap();
    // One byte of the header changed: OpenNI2's file driver crashes on it
    // (in its reader process, not skyshow's).
    let mut flipped = bytes.clone();
    flipped[978] ^= 146;
    let crash = sandbox.path("crash.oni");
    std::fs::write(&crash, &flipped).unwrap();
    // A camera.yaml beside it that says another size.
    let elsewhere = sandbox.path("other");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let small = elsewhere.join("living_room.oni");
    std::fs::copy(living_room(), &small).unwrap();
    let camera = std::fs::read_to_string(sandbox.path("shows/camera.yaml")).unwrap();
    std::fs::write(
        elsewhere.join("living_room.camera.yaml"),
        camera
            .replace("width: 640", "width: 320")
            .replace("height: 480", "height: 240")
            .replace("cx: 319.5", "cx: 159.5")
            .replace("cy: 239.5", "cy: 119.5"),
    )
    .unwrap();
    for (file, words) in [
        (cut.clone(), "OpenNI2 cannot open"),
        (crash.clone(), "crashed (signal 11, a segmentation fault)"),
        (
            small.clone(),
            "the recording's streams are depth 640x480 and colour 640x480 at 30 Hz, but its camera",
        ),
        (sandbox.path("shows"), "not a regular file"),
        (PathBuf::from("/dev/zero"), "not a regular file"),
        (sandbox.path("missing.oni"), "cannot read the recording"),
    ] {
        let out = run_oni(&sandbox, &file, "x.jsonl", &["--fast"]);
        let said = text(&out);
        assert!(!out.status.success(), "{file:?}: {said}");
        assert!(said.contains(words), "{file:?}: {words}\n{said}");
        assert!(!said.contains("panicked"), "{said}");
    }
    // A camera.yaml beside it gives its pose, and the run says so.
    std::fs::write(elsewhere.join("living_room.camera.yaml"), &camera).unwrap();
    let out = run_oni(&sandbox, &small, "y.jsonl", &["--fast"]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("the camera and its pose from") && said.contains("living_room.camera.yaml"),
        "{said}"
    );
}
