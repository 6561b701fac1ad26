//! Camera sources behind the engine's boundary: a recorded take played as
//! the camera of `skyshow run`, with no simulator, to a setpoint log.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use crate::util::Sandbox;

fn skyshow(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
    c.current_dir(dir);
    c
}

/// One simulated throw, recorded once for every test here.
pub fn take() -> &'static Path {
    static TAKE: OnceLock<PathBuf> = OnceLock::new();
    TAKE.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("skyshow-take-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = skyshow(&crate::util::repo())
            .args(["record-sim", "--throws", "1", "--interval-s", "1"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir
    })
}

fn run_take(sandbox: &Sandbox, take: &Path, log: &str, extra: &[&str]) -> Output {
    skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "0"])
        .arg("--camera")
        .arg(format!("recording:{}", take.display()))
        .arg("--output")
        .arg(format!("log:{log}"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_recorded_take_drives_the_show_without_the_simulator() {
    let sandbox = Sandbox::new();
    let out = run_take(&sandbox, take(), "a.jsonl", &["--fast"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The take's ball reached the show through the ball pipeline.
    assert!(stdout.contains("wait -> catch (ball_incoming)"), "{stdout}");
    assert!(stdout.contains("the recording has ended"), "{stdout}");
    assert!(
        stdout.contains("e-stop (the show is done): at rest"),
        "{stdout}"
    );
    let log = std::fs::read_to_string(sandbox.path("a.jsonl")).unwrap();
    let frames = std::fs::read_to_string(take().join("frames.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    // As many ticks as the take lasts, plus a second and the easing.
    let ticks = log.lines().count();
    assert!(
        ticks >= frames && ticks < frames + 90,
        "{ticks} ticks, {frames} frames"
    );

    // In lockstep the same take gives the same setpoints, to the byte.
    let again = run_take(&sandbox, take(), "b.jsonl", &["--fast"]);
    assert!(again.status.success());
    assert_eq!(
        log,
        std::fs::read_to_string(sandbox.path("b.jsonl")).unwrap()
    );
}

/// A copy of the shared take in the sandbox, to damage.
fn copy_take(sandbox: &Sandbox, name: &str) -> PathBuf {
    let copy = sandbox.path(name);
    std::fs::create_dir_all(copy.join("color")).unwrap();
    std::fs::create_dir_all(copy.join("depth")).unwrap();
    for entry in walk(take()) {
        let rel = entry.strip_prefix(take()).unwrap();
        std::fs::copy(&entry, copy.join(rel)).unwrap();
    }
    copy
}

#[test]
fn a_damaged_frame_costs_that_frame_only() {
    let sandbox = Sandbox::new();
    let copy = copy_take(&sandbox, "take");
    // Frame 10's colour image is cut short, frame 11's is not an image.
    let frames = std::fs::read_to_string(copy.join("frames.csv")).unwrap();
    let row = |k: usize| {
        frames
            .lines()
            .nth(k + 1)
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .to_string()
    };
    let png = copy.join(row(10));
    let bytes = std::fs::read(&png).unwrap();
    std::fs::write(&png, &bytes[..bytes.len() / 3]).unwrap();
    std::fs::write(copy.join(row(11)), "not a PNG").unwrap();
    let out = run_take(&sandbox, &copy, "c.jsonl", &["--fast"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("wait -> catch (ball_incoming)"), "{stdout}");
    // Said once, with the file and the reason (the second within 5 s is
    // counted, not repeated).
    let said: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("camera: the frame"))
        .collect();
    assert_eq!(said.len(), 1, "{stdout}");
    assert!(
        said[0].contains(&row(10)) && said[0].contains("unusable so far"),
        "{}",
        said[0]
    );
    // Before: libpng printed lines of its own past the engine's messages.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("libpng"), "{stderr}");
}

#[test]
fn absurd_or_backward_frame_times_are_refused_at_their_line() {
    // Before: a frame stamped 2e10 s in the middle of a throw wrapped the
    // time arithmetic and hung `run --fast` (no e-stop, Ctrl-C ignored).
    let sandbox = Sandbox::new();
    let copy = copy_take(&sandbox, "take");
    let frames = std::fs::read_to_string(take().join("frames.csv")).unwrap();
    let rows: Vec<&str> = frames.lines().collect();
    for (edit, words) in [
        (
            Box::new(|k: usize, t: f64| if k >= 20 { 2e10 + t } else { t })
                as Box<dyn Fn(usize, f64) -> f64>,
            "frames.csv: line 22: t_s: the time 2.00000000",
        ),
        (
            Box::new(|k: usize, t: f64| if k == 20 { 1e300 } else { t }),
            "frames.csv: line 22: t_s: the time 1e300 s is further from 0 than a camera's clock goes",
        ),
        (
            Box::new(|k: usize, t: f64| if k == 20 { t - 0.5 } else { t }),
            "frames.csv: line 22: t_s: the time 0.1",
        ),
        (
            Box::new(|k: usize, t: f64| if k >= 20 { t + 1e5 } else { t }),
            "line 22: t_s: the time 100000.6",
        ),
    ] {
        let mut text = String::from("t_s,color,depth\n");
        for (k, row) in rows[1..].iter().enumerate() {
            let (t, rest) = row.split_once(',').unwrap();
            text += &format!("{},{rest}\n", edit(k, t.parse().unwrap()));
        }
        std::fs::write(copy.join("frames.csv"), text).unwrap();
        let started = std::time::Instant::now();
        let out = run_take(&sandbox, &copy, "c.jsonl", &["--fast"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{stderr}");
        assert!(stderr.contains(words), "{words}\n{stderr}");
        assert!(started.elapsed() < std::time::Duration::from_secs(30));
    }
}

#[test]
fn a_burst_of_frames_does_not_keep_ctrl_c_waiting() {
    // Before: 3000 frames 1 us apart kept `run --fast` from hearing Ctrl-C
    // for 49 s (the sensors looked at the stop flag only when no frame
    // came for 50 ms).
    let sandbox = Sandbox::new();
    let copy = copy_take(&sandbox, "take");
    let frames = std::fs::read_to_string(take().join("frames.csv")).unwrap();
    let rows: Vec<&str> = frames.lines().skip(1).collect();
    let mut text = String::from("t_s,color,depth\n");
    for k in 0..3000 {
        let (_, rest) = rows[k % rows.len()].split_once(',').unwrap();
        text += &format!("{:.6},{rest}\n", k as f64 * 1e-6);
    }
    std::fs::write(copy.join("frames.csv"), text).unwrap();
    let mut child = skyshow(&sandbox.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--no-reload",
            "--status-s",
            "0",
            "--fast",
        ])
        .arg(format!("--camera=recording:{}", copy.display()))
        .args(["--output", "log:b.jsonl", "--no-record"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(3));
    let sent = std::time::Instant::now();
    // SAFETY: a signal to the child this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        assert!(
            sent.elapsed() < std::time::Duration::from_secs(15),
            "still running 15 s after Ctrl-C"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("e-stop (SIGINT (Ctrl-C))"), "{stdout}");
}

#[test]
fn a_frames_csv_from_any_system_plays_the_same() {
    // Before: a file with a byte-order mark or classic Mac line ends was
    // refused with a header it could not show.
    let sandbox = Sandbox::new();
    let copy = copy_take(&sandbox, "take");
    let first = run_take(&sandbox, &copy, "a.jsonl", &["--fast"]);
    assert!(first.status.success());
    let want = std::fs::read_to_string(sandbox.path("a.jsonl")).unwrap();
    let frames = std::fs::read_to_string(take().join("frames.csv")).unwrap();
    for (name, text) in [
        ("crlf", frames.replace('\n', "\r\n")),
        ("cr", frames.replace('\n', "\r")),
        ("bom", format!("\u{feff}{frames}")),
    ] {
        std::fs::write(copy.join("frames.csv"), &text).unwrap();
        let log = format!("{name}.jsonl");
        let out = run_take(&sandbox, &copy, &log, &["--fast"]);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let got = std::fs::read_to_string(sandbox.path(&log)).unwrap();
        assert!(got == want, "{name}: other setpoints");
    }
    // A 5 MB path is quoted short.
    let mut text = frames.clone();
    text.push_str(&format!("99.0,{},depth/x.png\n", "c".repeat(5 << 20)));
    std::fs::write(copy.join("frames.csv"), &text).unwrap();
    let out = run_take(&sandbox, &copy, "d.jsonl", &["--fast"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.len() < 1000, "{} bytes of message", stderr.len());
    assert!(stderr.contains("longer than 65536 bytes"), "{stderr}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files.extend(walk(&p));
        } else {
            files.push(p);
        }
    }
    files
}

#[test]
fn a_recording_in_real_time_keeps_its_pace() {
    let sandbox = Sandbox::new();
    let started = std::time::Instant::now();
    let out = run_take(&sandbox, take(), "r.jsonl", &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames: Vec<f64> = std::fs::read_to_string(take().join("frames.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let take_s = frames.last().unwrap() - frames[0];
    // It cannot finish before the take has played (a bound, not a timing).
    assert!(started.elapsed().as_secs_f64() >= take_s, "{take_s} s take");
}

#[test]
fn camera_mistakes_are_explained() {
    let sandbox = Sandbox::new();
    for (args, words) in [
        (
            vec!["--camera", "usb0"],
            "unknown camera `usb0` (expected `sim`, `recording:DIR`, `openni2[:URI]`, `openni2:FILE.oni`, `ros2[:NAMESPACE]` or `ros2-observations`)",
        ),
        (
            vec!["--camera", "recording:no/such/take"],
            "no/such/take: not a folder",
        ),
        // OpenNI2 is in every build; this machine has no camera (CI).
        (
            vec!["--camera", "openni2"],
            "no camera could be opened (is it plugged in",
        ),
        (
            vec!["--camera", "openni2:no/such/device"],
            "OpenNI2 cannot open `no/such/device`",
        ),
        (
            vec!["--camera", "openni2", "--fast"],
            "a live camera cannot follow",
        ),
    ] {
        let out = skyshow(&sandbox.path(""))
            .args(["run", "shows/catch.yaml", "--output", "log:x.jsonl"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(words),
            "{args:?}: {err}"
        );
    }
    let out = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--output", "sim"])
        .arg(format!("--camera=recording:{}", take().display()))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("runs only with `--camera sim`"),
        "{err}"
    );
}

#[test]
fn perceive_reports_each_stage_s_time_per_frame() {
    let out = skyshow(&crate::util::repo())
        .arg("perceive")
        .arg(take())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let frames = String::from_utf8_lossy(&out.stdout).lines().count();
    let line = err
        .lines()
        .find(|l| l.contains("mean / median / p95 / max a frame"))
        .unwrap_or_else(|| panic!("no timing line in {err}"));
    assert!(line.contains(&format!("{frames} frames")), "{line}");
    for stage in ["decode", "balls", "head", "balls and head", "total"] {
        assert!(line.contains(&format!("{stage} ")), "{line}");
    }
    // The face detector looks at every 6th frame, on its own thread unless
    // told otherwise.
    if !line.contains("no head tracking") {
        assert!(line.contains("(every 6, on its own thread)"), "{line}");
        let looks: usize = line
            .split("looked at ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("{line}"));
        assert!(
            looks >= 1 && looks <= frames.div_ceil(6),
            "{looks} looks: {line}"
        );
    }
}
