//! What keeps the figure safe when something goes wrong: every way a run
//! ends eases the figure to rest, a figure file edited during a run moves
//! the limits in force (never a joint onto another), and the console tells
//! what happened. Each test is named after what broke before it.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use skyshow::clock::{RealClock, SimClock};
use skyshow::envelope::{Envelope, SafePose};
use skyshow::figure::{Figure, Pose};
use skyshow::output::{FigureOutput, LogOutput, OutputError, Tee};
use skyshow::perception::observation::Observation;
use skyshow::runtime::{
    ControlLoop, Controller, LoopConfig, RuntimeError, SensorSource, StopFlag, StopReason,
    TickInput, TickOutput,
};

use crate::util::{Sandbox, sky};

/// Sensors that see nothing, and fail from `fail_at_ns` on if given.
struct NoSensors {
    fail_at_ns: Option<u64>,
}

impl SensorSource for NoSensors {
    fn collect(
        &mut self,
        now_ns: u64,
        _lockstep: bool,
        _stop: &StopFlag,
        _out: &mut Vec<Observation>,
    ) -> Result<(), RuntimeError> {
        match self.fail_at_ns {
            Some(t) if now_ns >= t => Err(RuntimeError::SensorsGone),
            _ => Ok(()),
        }
    }
    fn set_active_colors(&mut self, _colors: &[String]) {}
}

/// Every setpoint sent, and a failure from tick `fail_at` on if given.
#[derive(Default)]
struct Recorder {
    poses: Vec<Pose>,
    fail_at: Option<usize>,
    failed: bool,
}

impl FigureOutput for Recorder {
    fn send(&mut self, _t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        if self.fail_at.is_some_and(|k| self.poses.len() >= k) {
            self.failed = true;
            return Err(OutputError::Log {
                path: "/full/disk.jsonl".into(),
                source: std::io::Error::other("No space left on device"),
            });
        }
        self.poses.push(pose.pose().clone());
        Ok(())
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
    fn alive(&self) -> bool {
        !self.failed
    }
}

/// Swings the left elbow and the forearm far from rest; panics at
/// `panic_at` or sleeps `stall` once at `stall_at` if asked.
struct Swinger {
    figure: Arc<Figure>,
    panic_at: Option<u64>,
    stall_at: Option<(u64, Duration)>,
}

impl Controller for Swinger {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        if self.panic_at == Some(input.tick) {
            panic!("a defect in the show");
        }
        if let Some((k, d)) = self.stall_at
            && k == input.tick
        {
            std::thread::sleep(d);
        }
        let mut p = self.figure.pose("ready").unwrap().clone();
        let t = input.t_ns as f64 * 1e-9;
        p.set(
            self.figure.joint_id("l_elbow_flex").unwrap(),
            1.1 + (t * 6.0).sin(),
        );
        p.set(self.figure.joint_id("l_forearm_roll").unwrap(), 1.33);
        p.into()
    }
}

fn swinger(f: &Arc<Figure>) -> Swinger {
    Swinger {
        figure: f.clone(),
        panic_at: None,
        stall_at: None,
    }
}

/// Runs the loop in simulated time on `outputs` for at most `ticks`.
fn run_loop(
    f: &Arc<Figure>,
    controller: &mut dyn Controller,
    sensors: &mut dyn SensorSource,
    output: &mut dyn FigureOutput,
    stop: StopFlag,
    config: LoopConfig,
) -> skyshow::runtime::RunReport {
    ControlLoop {
        clock: Arc::new(SimClock::new()),
        figure: f.clone(),
        sensors,
        controller,
        envelope: Envelope::new(f.clone(), &f.rest_pose()),
        output,
        stop,
        config,
    }
    .run()
    .expect("the loop returns a report")
}

fn at_rest(f: &Figure, p: &Pose) -> bool {
    f.joints
        .iter()
        .zip(&p.rad)
        .all(|(j, q)| (q - j.rest_rad).abs() < 1e-3)
}

fn config(ticks: u64) -> LoopConfig {
    LoopConfig {
        max_ticks: Some(ticks),
        ..LoopConfig::default()
    }
}

#[test]
fn a_panicking_show_eases_the_figure_to_rest() {
    let f = sky();
    let mut c = swinger(&f);
    c.panic_at = Some(45);
    let mut out = Recorder::default();
    let report = run_loop(
        &f,
        &mut c,
        &mut NoSensors { fail_at_ns: None },
        &mut out,
        StopFlag::new(),
        config(600),
    );
    let e = report.estop.expect("an e-stop");
    assert!(
        matches!(&e.reason, StopReason::ControllerPanicked(t) if t.contains("a defect")),
        "{e}"
    );
    assert!(e.reached_rest, "{e}");
    assert!(!at_rest(&f, &out.poses[44]), "away from rest before");
    assert!(at_rest(&f, out.poses.last().unwrap()));
    assert!(out.poses.len() < 100, "ended after the ease");
}

#[test]
fn a_failing_log_eases_the_figure_to_rest_through_the_other_outputs() {
    // Before: the first failing write ended the loop at once, the figure
    // 0.80 rad from rest.
    let f = sky();
    let mut tee = Tee(vec![
        Box::new(Recorder {
            fail_at: Some(60),
            ..Recorder::default()
        }),
        Box::new(Recorder::default()),
    ]);
    let report = run_loop(
        &f,
        &mut swinger(&f),
        &mut NoSensors { fail_at_ns: None },
        &mut tee,
        StopFlag::new(),
        config(600),
    );
    let e = report.estop.clone().expect("an e-stop");
    assert!(
        matches!(&e.reason, StopReason::OutputFailed(t) if t.contains("No space left")),
        "{e}"
    );
    assert!(e.reached_rest);
    assert_eq!(report.output_errors.len(), 1, "{:?}", report.output_errors);
    assert!(!tee.0[0].alive() && tee.0[1].alive());
    assert!(report.ticks > 60 && report.ticks < 120, "{}", report.ticks);
}

#[test]
fn the_log_of_a_failing_run_ends_at_rest() {
    let f = sky();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.jsonl");
    let mut tee = Tee(vec![
        Box::new(Recorder {
            fail_at: Some(60),
            ..Recorder::default()
        }),
        Box::new(LogOutput::create(&path, &f).unwrap()),
    ]);
    let report = run_loop(
        &f,
        &mut swinger(&f),
        &mut NoSensors { fail_at_ns: None },
        &mut tee,
        StopFlag::new(),
        config(600),
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len() as u64, report.ticks, "every tick logged");
    let last: serde_json::Value = serde_json::from_str(lines.last().unwrap()).unwrap();
    for j in &f.joints {
        let v = last["setpoints_rad"][&j.name].as_f64().unwrap();
        assert!((v - j.rest_rad).abs() < 1e-3, "{} at {v}", j.name);
    }
}

#[test]
fn dead_sensors_ease_the_figure_to_rest() {
    // Before: the loop returned an error at once, without easing.
    let f = sky();
    let mut out = Recorder::default();
    let report = run_loop(
        &f,
        &mut swinger(&f),
        &mut NoSensors {
            fail_at_ns: Some(1_500_000_000),
        },
        &mut out,
        StopFlag::new(),
        config(600),
    );
    let e = report.estop.expect("an e-stop");
    assert!(matches!(e.reason, StopReason::SensorsFailed(_)), "{e}");
    assert!(e.reached_rest);
    assert!(at_rest(&f, out.poses.last().unwrap()));
}

#[test]
fn an_estop_that_times_out_says_it_did_not_reach_rest() {
    // Before: "at rest after 2.00 s" whether or not it was.
    let f = sky();
    let stop = StopFlag::new();
    let mut c = Stopper {
        inner: swinger(&f),
        at: 30,
        stop: stop.clone(),
    };
    let report = run_loop(
        &f,
        &mut c,
        &mut NoSensors { fail_at_ns: None },
        &mut Recorder::default(),
        stop,
        LoopConfig {
            max_ticks: Some(600),
            estop_timeout_ns: Some(100_000_000),
            ..LoopConfig::default()
        },
    );
    let e = report.estop.expect("an e-stop");
    assert!(!e.reached_rest);
    let text = e.to_string();
    assert!(text.contains("NOT at rest: gave up after 0.10 s"), "{text}");
    let (joint, d) = e.furthest_rad.expect("the furthest joint");
    assert!(d > 0.1, "{joint} {d}");
    assert!(text.contains(&joint), "{text}");
}

/// Requests a stop at tick `at`.
struct Stopper {
    inner: Swinger,
    at: u64,
    stop: StopFlag,
}

impl Controller for Stopper {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        if input.tick == self.at {
            self.stop.request();
        }
        self.inner.tick(input)
    }
}

#[test]
fn a_long_tick_counts_every_deadline_it_missed() {
    // Before: one overrun whatever its length.
    let f = sky();
    let mut c = swinger(&f);
    c.stall_at = Some((10, Duration::from_millis(120)));
    let report = ControlLoop {
        clock: Arc::new(RealClock::new()),
        figure: f.clone(),
        sensors: &mut NoSensors { fail_at_ns: None },
        controller: &mut c,
        envelope: Envelope::new(f.clone(), &f.rest_pose()),
        output: &mut Recorder::default(),
        stop: StopFlag::new(),
        // 120 ms is past the watchdog's 100 ms; this counts missed ticks.
        config: LoopConfig {
            watchdog: None,
            ..config(20)
        },
    }
    .run()
    .unwrap();
    // 120 ms from tick 10's deadline: ticks 11, 12 and 13 are missed (the
    // fourth deadline is 133 ms on); a loaded machine may miss more.
    assert!(report.missed_ticks >= 3, "{report:?}");
    assert!(report.overruns >= 1 && report.overruns <= report.missed_ticks);
}

/// The shipped figure file with `edit` applied, written to `path`.
fn write_figure(path: &Path, edit: impl Fn(String) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    let new = edit(text.clone());
    assert_ne!(new, text, "the edit changed nothing");
    // Write, then rename over: the way most editors save.
    let tmp = path.with_extension("yaml.tmp");
    std::fs::write(&tmp, new).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

/// The catch show, swinging the elbow and forearm like [`Swinger`] on top,
/// reloading through the real file watch; at `edit_at` it saves `edit` to
/// the figure file and waits (simulated time stands still) for the reload.
struct Reloading {
    rt: skyshow::show::runtime::ShowRuntime,
    reloader: skyshow::show::reload::Reloader,
    swing: Swinger,
    figure_path: std::path::PathBuf,
    edit_at: u64,
    edit: Box<dyn Fn(String) -> String>,
    /// The tick the new figure went to the loop, and the reload's result.
    swapped_at: Option<u64>,
    refused: Option<String>,
}

impl Controller for Reloading {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        if input.tick == self.edit_at {
            std::thread::sleep(Duration::from_millis(150));
            write_figure(&self.figure_path, &self.edit);
            match self.reloader.wait(Duration::from_secs(10)) {
                Some((_, Ok(show))) => {
                    self.rt.swap(*show, input.t_ns as f64 * 1e-9);
                    self.swapped_at = Some(input.tick);
                }
                Some((_, Err(text))) => self.refused = Some(text),
                None => panic!("no reload within 10 s"),
            }
        }
        let mut out = self.rt.tick(input);
        let swing = self.swing.tick(input);
        for name in ["l_elbow_flex", "l_forearm_roll"] {
            let j = self.swing.figure.joint_id(name).unwrap();
            out.pose.set(j, swing.pose.get(j));
        }
        out
    }
}

/// Runs the catch show in the sandbox for 6 s with the figure file edited
/// at 2 s; returns the controller and the setpoint log's joint vectors.
fn reload_run(s: &Sandbox, edit: Box<dyn Fn(String) -> String>) -> (Reloading, Vec<Vec<f64>>) {
    let show = skyshow::show::Show::load(&s.show()).unwrap();
    let f = show.figure.clone();
    let reloader = skyshow::show::reload::Reloader::watch(&show).unwrap();
    let mut c = Reloading {
        rt: skyshow::show::runtime::ShowRuntime::new(show, 1),
        reloader,
        swing: swinger(&f),
        figure_path: s.path("shows/figures/sky.yaml"),
        edit_at: 60,
        edit,
        swapped_at: None,
        refused: None,
    };
    let log = s.path("setpoints.jsonl");
    let mut out = LogOutput::create(&log, &f).unwrap();
    run_loop(
        &f,
        &mut c,
        &mut NoSensors { fail_at_ns: None },
        &mut out,
        StopFlag::new(),
        config(180),
    );
    let rows = crate::util::setpoint_rows(&std::fs::read_to_string(&log).unwrap(), &f);
    (c, rows)
}

#[test]
fn a_figure_file_saved_during_a_run_moves_the_limits_in_force() {
    // Before: lowering l_forearm_roll's max_rad from 1.40 to 0.90 left
    // setpoints at 1.333 rad for 231 ticks; lowering l_elbow_flex's
    // velocity limit from 5.0 to 1.0 rad/s left the elbow at 5.0.
    let s = Sandbox::new();
    let (c, rows) = reload_run(
        &s,
        Box::new(|t| {
            t.replacen(
                "name: l_forearm_roll,    group: left_arm, min_rad: -1.40, max_rad: 1.40",
                "name: l_forearm_roll,    group: left_arm, min_rad: -1.40, max_rad: 0.90",
                1,
            )
            .replacen(
                "max_rad: 2.30, max_velocity_rad_s: 5.0, max_accel_rad_s2: 60.0",
                "max_rad: 2.30, max_velocity_rad_s: 1.0, max_accel_rad_s2: 60.0",
                1,
            )
        }),
    );
    assert!(c.refused.is_none(), "{:?}", c.refused);
    let k0 = c.swapped_at.expect("the reload was taken") as usize;
    assert!(
        c.rt.messages
            .iter()
            .any(|m| m.text.contains("l_forearm_roll max_rad 1.4 -> 0.9")),
        "the console names the change"
    );
    let f = sky();
    let (roll, elbow) = (
        f.joint_id("l_forearm_roll").unwrap().0,
        f.joint_id("l_elbow_flex").unwrap().0,
    );
    let dt = f.control_period_s();
    assert!(
        rows[k0 - 1][roll] > 1.3,
        "the forearm was above the new limit"
    );
    let v = |k: usize, j: usize| (rows[k][j] - rows[k - 1][j]) / dt;
    assert!(
        (k0 - 20..k0).any(|k| v(k, elbow).abs() > 2.0),
        "the elbow was faster than the new limit"
    );
    // From the swap on: the forearm moves only inward until inside 0.90,
    // then stays inside; the elbow slows at its acceleration limit to
    // 1.0 rad/s and stays under it; nothing moves faster or accelerates
    // harder than the limits in force allow.
    let mut outside = 0;
    for k in k0..rows.len() {
        let q = rows[k][roll];
        if rows[k - 1][roll] > 0.90 + 1e-9 {
            assert!(q < rows[k - 1][roll], "tick {k}: forearm {q}");
            outside += 1;
        } else {
            assert!(q <= 0.90 + 1e-9, "tick {k}: forearm back out at {q}");
        }
        let (ve, ve0) = (v(k, elbow), v(k - 1, elbow));
        assert!((ve - ve0).abs() <= 60.0 * dt + 1e-6, "tick {k}: elbow jerk");
        if k >= k0 + 3 {
            assert!(ve.abs() <= 1.0 + 1e-9, "tick {k}: elbow at {ve} rad/s");
        } else {
            assert!(
                ve.abs() <= ve0.abs().max(1.0) + 1e-9,
                "tick {k}: elbow sped up"
            );
        }
        for (i, j) in f.joints.iter().enumerate().filter(|(i, _)| *i != elbow) {
            assert!(
                v(k, i).abs() <= j.max_velocity_rad_s + 1e-9,
                "tick {k}: {} at {} rad/s",
                j.name,
                v(k, i)
            );
        }
    }
    assert!(outside <= 8, "{outside} ticks outside the new limit");
}

#[test]
fn a_joint_added_to_a_running_figure_is_refused_and_the_show_goes_on() {
    // Before: a joint inserted at the top shifted every setpoint by one
    // (the finger closure landed on r_shoulder_flex).
    let s = Sandbox::new();
    let (c, rows) = reload_run(
        &s,
        Box::new(|t| {
            t.replacen(
                "joints:\n",
                "joints:\n  - {name: tail_wag, group: pelvis, min_rad: -0.5, max_rad: 0.5, max_velocity_rad_s: 1.0, max_accel_rad_s2: 10.0, rest_rad: 0.0}\n",
                1,
            )
        }),
    );
    let text = c.refused.expect("the reload is refused");
    assert!(
        text.contains("joint `tail_wag` is not in the running figure")
            && text.contains("restart skyshow"),
        "{text}"
    );
    let line = std::fs::read_to_string(s.path("shows/figures/sky.yaml"))
        .unwrap()
        .lines()
        .position(|l| l.contains("tail_wag"))
        .unwrap()
        + 1;
    assert!(text.contains(&format!("sky.yaml:{line}:")), "{text}");
    // The fingers stay the fingers: the running figure's order holds.
    let f = sky();
    let thumb = f.joint_id("l_thumb").unwrap().0;
    let r_shoulder = f.joint_id("r_shoulder_flex").unwrap().0;
    let ready = f.pose("ready").unwrap();
    for row in &rows[60..] {
        assert!((row[r_shoulder] - ready.rad[r_shoulder]).abs() < 0.3);
        assert!(row[thumb] >= 0.0 && row[thumb] <= 1.57);
    }
}

#[test]
fn a_running_figure_whose_file_lists_its_joints_in_another_order_keeps_its_order() {
    let s = Sandbox::new();
    let (c, _) = reload_run(
        &s,
        Box::new(|t| {
            // Move the first joint (l_shoulder_flex) after the fingers.
            let mut lines: Vec<&str> = t.lines().collect();
            let i = lines
                .iter()
                .position(|l| l.contains("{name: l_shoulder_flex,"))
                .unwrap();
            let moved = lines.remove(i);
            let pinky = lines
                .iter()
                .position(|l| l.contains("{name: l_pinky,"))
                .unwrap();
            lines.insert(pinky + 1, moved);
            lines.join("\n") + "\n"
        }),
    );
    assert!(c.refused.is_none(), "{:?}", c.refused);
    let f = sky();
    let names: Vec<&str> =
        c.rt.show
            .figure
            .joints
            .iter()
            .map(|j| j.name.as_str())
            .collect();
    let running: Vec<&str> = f.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, running);
}

mod command {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use crate::util::{repo, sky};

    fn skyshow() -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
        c.current_dir(repo());
        // Runs record by default: not into the repository.
        c.env(
            "SKYSHOW_RECORDINGS",
            std::env::temp_dir().join(format!("skyshow-test-takes-{}", std::process::id())),
        );
        c
    }

    /// Sends `signal` (`-INT`, `-HUP`, ...) to the process `pid`.
    fn kill(pid: u32, signal: &str) {
        let sig = match signal {
            "-INT" => libc::SIGINT,
            "-HUP" => libc::SIGHUP,
            "-TERM" => libc::SIGTERM,
            "-QUIT" => libc::SIGQUIT,
            other => panic!("no signal {other}"),
        };
        // SAFETY: kill(2) on a child process of this test.
        let r = unsafe { libc::kill(pid as libc::pid_t, sig) };
        assert_eq!(r, 0, "kill {signal} {pid}");
    }

    /// Waits for the child to exit, at most `limit`.
    fn wait(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                return s;
            }
            assert!(start.elapsed() < limit, "no exit within {limit:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    #[test]
    fn a_closed_terminal_eases_the_figure_to_rest_and_keeps_the_log() {
        // Before: SIGHUP killed the process at once, the log's tail lost.
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("run.jsonl");
        let mut child = skyshow()
            .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "0"])
            .arg("--output")
            .arg(format!("sim,log:{}", log.display()))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        // The first line says the show runs; give it two seconds more.
        assert!(lines.next().unwrap().unwrap().contains("skyshow run:"));
        std::thread::sleep(Duration::from_secs(2));
        kill(child.id(), "-HUP");
        let status = wait(&mut child, Duration::from_secs(20));
        let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
        let last = rest.last().cloned().unwrap_or_default();
        assert!(status.success(), "{status:?}: {last}");
        assert!(
            last.contains("e-stop (SIGHUP (the terminal closed)): at rest after"),
            "{last}"
        );
        let text = std::fs::read_to_string(&log).unwrap();
        let row: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
        for j in &sky().joints {
            let v = row["setpoints_rad"][&j.name].as_f64().unwrap();
            assert!((v - j.rest_rad).abs() < 1e-3, "{} at {v}", j.name);
        }
    }

    #[test]
    fn a_full_disk_under_the_log_eases_to_rest_and_exits_1() {
        let out = skyshow()
            .args([
                "run",
                "shows/catch.yaml",
                "--fast",
                "--no-reload",
                "--throws",
                "3",
            ])
            .args(["--output", "sim,log:/dev/full", "--status-s", "0"])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
        assert!(
            stdout.contains("e-stop (an output failed: cannot write setpoint log /dev/full")
                && stdout.contains("at rest after"),
            "{stdout}"
        );
        assert!(stderr.contains("No space left on device"), "{stderr}");
    }

    /// The setpoint log's times, and the longest gap between two lines.
    fn log_gaps(path: &std::path::Path) -> (usize, f64) {
        let text = std::fs::read_to_string(path).unwrap();
        let t: Vec<f64> = text
            .lines()
            .map(|l| {
                serde_json::from_str::<serde_json::Value>(l).unwrap()["t_s"]
                    .as_f64()
                    .unwrap()
            })
            .collect();
        let gap = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        (t.len(), gap)
    }

    #[test]
    fn a_terminal_that_stops_reading_does_not_hold_up_the_figure() {
        // Before: with stdout in a pipe nobody read, the loop stopped at the
        // first full pipe (a 9 s gap in the setpoints) and Ctrl-C waited.
        let s = crate::util::Sandbox::new();
        // Every state logs 20 lines a tick (the most a tick may).
        s.edit(
            "shows/catch.rhai",
            "fn on_wait() {",
            "fn flood() { for i in 0..20 { log(\"a line to fill the terminal's pipe, and more of it\"); } }\nfn on_wait() {",
        );
        s.edit(
            "shows/catch.rhai",
            "fn catch_tick() {",
            "fn catch_tick() {\n    flood();",
        );
        let yaml = std::fs::read_to_string(s.show()).unwrap();
        let mut out = String::new();
        let mut in_catch = false;
        let mut in_states = false;
        for line in yaml.lines() {
            if !line.starts_with(' ') && !line.starts_with('#') && !line.is_empty() {
                in_states = line == "states:";
            }
            if line.starts_with("  ") && !line.starts_with("   ") {
                in_catch = line == "  catch:";
            }
            if line == "    on:" && !in_catch && in_states {
                out.push_str("    tick: flood\n");
            }
            out.push_str(line);
            out.push('\n');
        }
        std::fs::write(s.show(), out).unwrap();
        let log = s.path("run.jsonl");
        let mut child = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .current_dir(s.dir.path())
            .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "0"])
            .arg("--output")
            .arg(format!("sim,log:{}", log.display()))
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Nobody reads stdout for 4 s: the pipe fills in about one.
        std::thread::sleep(Duration::from_secs(4));
        kill(child.id(), "-INT");
        let started = Instant::now();
        let mut out = child.stdout.take().unwrap();
        let reader = std::thread::spawn(move || {
            let mut sink = Vec::new();
            let _ = std::io::Read::read_to_end(&mut out, &mut sink);
            String::from_utf8_lossy(&sink).to_string()
        });
        let status = wait(&mut child, Duration::from_secs(20));
        let text = reader.join().unwrap();
        assert!(status.success(), "{status:?}");
        assert!(started.elapsed() < Duration::from_secs(10));
        let (lines, gap) = log_gaps(&log);
        // Start-up takes part of the 4 s on a loaded machine; the gap is the point.
        assert!(lines >= 90, "{lines} setpoints in about 4 s");
        assert!(gap < 0.1, "a {gap} s gap in the setpoints");
        assert!(
            text.contains("lines dropped: the terminal was not reading"),
            "{}",
            &text[text.len().saturating_sub(500)..]
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_log_fifo_with_a_stalled_reader_does_not_hold_up_the_figure() {
        // Before: the loop froze at the first full pipe; Ctrl-C was ignored
        // until the reader left. And a FIFO with no reader hung at start.
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("log.fifo");
        assert!(
            Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        let out = skyshow()
            .args([
                "run",
                "shows/catch.yaml",
                "--fast",
                "--throws",
                "1",
                "--no-reload",
            ])
            .arg("--output")
            .arg(format!("sim,log:{}", fifo.display()))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("it is a FIFO that no process is reading"),
            "{err}"
        );
        // A reader that opens the FIFO and never reads.
        let mut holder = Command::new("sh")
            .arg("-c")
            .arg(format!("exec 3<'{}'; sleep 30", fifo.display()))
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
        let mirror = dir.path().join("mirror.jsonl");
        let mut child = skyshow()
            .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "0"])
            .arg("--output")
            .arg(format!(
                "sim,log:{},log:{}",
                fifo.display(),
                mirror.display()
            ))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs(4));
        kill(child.id(), "-INT");
        let status = wait(&mut child, Duration::from_secs(20));
        let _ = holder.kill();
        let _ = holder.wait();
        let out = child.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(status.code(), Some(1), "{stdout}{stderr}");
        assert!(
            stdout.contains("e-stop (SIGINT (Ctrl-C)): at rest after"),
            "{stdout}"
        );
        assert!(
            stderr.contains("could not be written out within 3 s"),
            "{stderr}"
        );
        let (lines, gap) = log_gaps(&mirror);
        assert!(lines >= 90 && gap < 0.1, "{lines} lines, gap {gap} s");
    }

    #[test]
    fn a_finished_run_eases_the_figure_to_rest() {
        // Before: `--throws N` ended the run wherever the figure was (the
        // last setpoint the catch pose).
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("run.jsonl");
        let out = skyshow()
            .args([
                "run",
                "shows/catch.yaml",
                "--fast",
                "--throws",
                "2",
                "--no-reload",
                "--status-s",
                "0",
            ])
            .arg("--output")
            .arg(format!("sim,log:{}", log.display()))
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{stdout}");
        assert!(
            stdout.contains("e-stop (the show is done): at rest after"),
            "{stdout}"
        );
        let text = std::fs::read_to_string(&log).unwrap();
        let row: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
        for j in &sky().joints {
            let v = row["setpoints_rad"][&j.name].as_f64().unwrap();
            assert!((v - j.rest_rad).abs() < 1e-3, "{} at {v}", j.name);
        }
    }

    #[test]
    fn a_closed_stdout_does_not_stop_or_crash_anything() {
        // Before: `skyshow run ... | head -1` (and check, test, schema)
        // panicked with "failed printing to stdout".
        for args in [
            vec!["check", "shows/catch.yaml", "shows/juggle.yaml"],
            vec!["schema", "show"],
            vec!["graph", "shows/catch.yaml"],
        ] {
            let mut child = skyshow()
                .args(&args)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            drop(child.stdout.take());
            let out = child.wait_with_output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
            assert!(out.status.code().is_some_and(|c| c <= 1), "{args:?}");
        }
        let mut child = skyshow()
            .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "1"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        // The reader is gone; the show goes on printing into nothing.
        std::thread::sleep(Duration::from_secs(2));
        assert!(child.try_wait().unwrap().is_none(), "still running");
        kill(child.id(), "-INT");
        let status = wait(&mut child, Duration::from_secs(20));
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        assert!(status.success(), "{status:?} {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

mod scripts {
    use skyshow::envelope::Envelope;
    use skyshow::runtime::{Controller, TickInput};
    use skyshow::show::Show;
    use skyshow::show::runtime::ShowRuntime;

    use crate::util::Sandbox;

    /// The sandbox's show after `edit`, as `check` reports it.
    fn load_after(s: &Sandbox, rel: &str, from: &str, to: &str) -> Result<Show, String> {
        s.edit(rel, from, to);
        Show::load(&s.show()).map_err(|d| d.to_string())
    }

    /// Ticks `rt` for `ticks` at 30 Hz from `t0_s`, through an envelope;
    /// a throw is predicted at tick 3, caught 0.5 s later.
    fn drive(rt: &mut ShowRuntime, ticks: u64) {
        let f = rt.show.figure.clone();
        let mut env = Envelope::new(f.clone(), &f.rest_pose());
        for k in 0..ticks {
            let t_ns = skyshow::clock::deadline_ns(k, 30);
            if k == 3 {
                rt.inject_throw(t_ns as f64 * 1e-9 + 0.5, 0.45, 0.28);
            }
            let commanded = env.current();
            let out = rt.tick(&TickInput {
                tick: k,
                t_ns,
                late_ns: 0,
                clock_start_ns: 0,
                new: &[],
                commanded: &commanded,
            });
            env.apply(&out.pose);
        }
    }

    fn texts(rt: &ShowRuntime) -> Vec<String> {
        rt.messages.iter().map(|m| m.text.clone()).collect()
    }

    #[cfg(unix)]
    #[test]
    fn links_out_of_the_show_folder_are_refused() {
        // Before: a link `shows/lib.rhai` to an outside script was
        // imported, and /etc/passwd behind a link was opened and parsed.
        use std::os::unix::fs::symlink;
        let s = Sandbox::new();
        let outside = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join("lib.rhai"), "fn secret() { 42 }").unwrap();
        symlink(outside.path().join("lib.rhai"), s.path("shows/lib.rhai")).unwrap();
        let e = load_after(
            &s,
            "shows/catch.rhai",
            "fn on_wait() {",
            "import \"lib\" as lib;\nfn on_wait() {",
        )
        .err()
        .expect("refused");
        assert!(e.contains("outside the show's folder"), "{e}");
        let line = std::fs::read_to_string(s.path("shows/catch.rhai"))
            .unwrap()
            .lines()
            .position(|l| l.starts_with("import"))
            .unwrap()
            + 1;
        assert!(
            e.contains(&format!("catch.rhai:{line}:8:")),
            "at the import: {e}"
        );
        // A folder link, and a link to the password file.
        let s = Sandbox::new();
        std::fs::create_dir_all(outside.path().join("d")).unwrap();
        std::fs::write(outside.path().join("d/m.rhai"), "fn f() { 1 }").unwrap();
        symlink(outside.path().join("d"), s.path("shows/d")).unwrap();
        symlink("/etc/passwd", s.path("shows/pw.rhai")).unwrap();
        for (import, name) in [("d/m", "m.rhai"), ("pw", "passwd")] {
            let e = load_after(
                &s,
                "shows/catch.rhai",
                "fn on_wait() {",
                &format!("import \"{import}\" as x;\nfn on_wait() {{"),
            )
            .err()
            .expect("refused");
            assert!(
                e.contains("outside the show's folder") && e.contains(name),
                "{e}"
            );
            assert!(!e.contains("root:"), "the file was read: {e}");
            s.edit(
                "shows/catch.rhai",
                &format!("import \"{import}\" as x;\n"),
                "",
            );
        }
        // `..` and absolute paths too.
        for bad in ["../animations/x", "/etc/passwd"] {
            let s = Sandbox::new();
            let e = load_after(
                &s,
                "shows/catch.rhai",
                "fn on_wait() {",
                &format!("import \"{bad}\" as x;\nfn on_wait() {{"),
            )
            .err()
            .expect("refused");
            assert!(e.contains("without `..` or a leading `/`"), "{e}");
        }
    }

    #[test]
    fn an_import_cycle_is_an_error_not_a_crash() {
        // Before: a script importing itself overflowed the stack (SIGABRT)
        // in `check`, and killed a running show when it came by reload.
        let s = Sandbox::new();
        let e = load_after(
            &s,
            "shows/catch.rhai",
            "fn on_wait() {",
            "import \"catch\" as me;\nfn on_wait() {",
        )
        .err()
        .expect("refused");
        assert!(
            e.contains("an import cycle: catch.rhai imports catch.rhai"),
            "{e}"
        );
        let s = Sandbox::new();
        std::fs::write(
            s.path("shows/a.rhai"),
            "import \"b\" as b;\nfn fa() { 1 }\n",
        )
        .unwrap();
        std::fs::write(
            s.path("shows/b.rhai"),
            "import \"a\" as a;\nfn fb() { 2 }\n",
        )
        .unwrap();
        let e = load_after(
            &s,
            "shows/catch.rhai",
            "fn on_wait() {",
            "import \"a\" as a;\nfn on_wait() {",
        )
        .err()
        .expect("refused");
        assert!(e.contains("a.rhai imports b.rhai imports a.rhai"), "{e}");
        // A module that is fine loads, and is watched for reloads.
        let s = Sandbox::new();
        std::fs::write(s.path("shows/util.rhai"), "fn twice(x) { 2.0 * x }\n").unwrap();
        let show = load_after(
            &s,
            "shows/catch.rhai",
            "fn on_wait() {",
            "import \"util\" as util;\nfn on_wait() {",
        )
        .expect("loads");
        assert!(
            show.sources.iter().any(|p| p.ends_with("util.rhai")),
            "{:?}",
            show.sources
        );
    }

    #[test]
    fn a_slow_api_heavy_loop_costs_one_tick_then_the_fallback() {
        // Before: logging 4 KB strings under the 200 000-operation cap
        // took 3 s in one tick.
        let s = Sandbox::new();
        let show = load_after(
            &s,
            "shows/catch.rhai",
            "fn catch_tick() {",
            "fn catch_tick() { let big = \"x\"; for i in 0..12 { big += big; } for i in 0..100000 { log(big); set_joint(\"brows\", 0.1); } }\nfn unused_tick() {",
        )
        .expect("loads");
        let mut rt = ShowRuntime::new(show, 1);
        drive(&mut rt, 30);
        let t = texts(&rt);
        let stopped: Vec<&String> = t.iter().filter(|m| m.contains("CPU budget")).collect();
        assert!(!stopped.is_empty(), "{t:?}");
        assert!(
            stopped[0].contains("going to the fallback state `wait`"),
            "{}",
            stopped[0]
        );
        // At most 20 lines a tick were kept, the rest counted.
        let mut per_tick = std::collections::BTreeMap::<u64, usize>::new();
        for m in rt
            .messages
            .iter()
            .filter(|m| m.text.starts_with("script: xxxx"))
        {
            *per_tick.entry((m.t_s * 1e6) as u64).or_default() += 1;
        }
        assert!(per_tick.values().all(|&n| n <= 20), "{per_tick:?}");
        assert!(
            t.iter().any(|m| m.contains("more log lines this tick")),
            "{t:?}"
        );
        assert_eq!(rt.state(), "wait");
    }

    #[test]
    fn a_failing_exit_goes_to_the_fallback_and_the_transition_does_not_run() {
        // Before: it said it went to the fallback, then the transition ran.
        let s = Sandbox::new();
        let show = load_after(
            &s,
            "shows/catch.rhai",
            "fn on_catch_end() {",
            "fn on_catch_end() { gaze(if now_s() >= 0.0 { \"sideways\" } else { \"ball\" });",
        )
        .expect("loads");
        let mut rt = ShowRuntime::new(show, 1);
        drive(&mut rt, 40);
        let t = texts(&rt);
        let i = t
            .iter()
            .position(|m| {
                m.contains("sideways") && m.contains("going to the fallback state `wait`")
            })
            .unwrap_or_else(|| panic!("{t:?}"));
        assert!(
            t[i + 1].starts_with("catch -> wait (script error)"),
            "{t:?}"
        );
        assert!(!t.iter().any(|m| m.starts_with("catch -> settle")), "{t:?}");
    }

    #[test]
    fn unknown_colours_and_animations_are_errors_at_their_call() {
        // Before: color("purple") and colors([]) left the figure blind, and
        // play("moonwalk") repeated an unlocated message every tick.
        for (literal, computed, expect) in [
            (
                "color(\"purple\");",
                "color(if now_s() >= 0.0 { \"purple\" } else { \"red\" });",
                "the ball pipeline knows no colour `purple`",
            ),
            (
                "colors([]);",
                "let none = []; colors(none);",
                "colors([]): give at least one ball colour",
            ),
            (
                "play(\"moonwalk\");",
                "play(if now_s() >= 0.0 { \"moonwalk\" } else { \"throw\" });",
                "the show has no animation `moonwalk`",
            ),
        ] {
            // Written out, `check` finds it at its call.
            let s = Sandbox::new();
            let e = load_after(
                &s,
                "shows/catch.rhai",
                "fn on_catch() {",
                &format!("fn on_catch() {{ {literal}"),
            )
            .err()
            .unwrap_or_else(|| panic!("{literal} passed check"));
            let line = std::fs::read_to_string(s.path("shows/catch.rhai"))
                .unwrap()
                .lines()
                .position(|l| l.contains(literal))
                .unwrap()
                + 1;
            assert!(
                e.contains(&format!("catch.rhai:{line}:")) && e.contains(expect),
                "{e}"
            );
            // Computed, the call fails where it runs, once.
            let s = Sandbox::new();
            let show = load_after(
                &s,
                "shows/catch.rhai",
                "fn on_catch() {",
                &format!("fn on_catch() {{ {computed}"),
            )
            .expect("loads");
            let mut rt = ShowRuntime::new(show, 1);
            drive(&mut rt, 10);
            let t = texts(&rt);
            let m = t
                .iter()
                .find(|m| m.contains(expect))
                .unwrap_or_else(|| panic!("{computed}: {t:?}"));
            assert!(m.contains(&format!("catch.rhai:{line}:")), "{m}");
            // Said once; the repeats are counted.
            assert_eq!(t.iter().filter(|m| m.contains(expect)).count(), 1, "{t:?}");
        }
    }

    #[test]
    fn a_negative_twist_from_the_params_fails_check_at_its_call() {
        // Before: `twist_max_rad: -5` passed check.
        let s = Sandbox::new();
        let e = load_after(
            &s,
            "shows/catch.yaml",
            "  twist_max_rad: 0.3",
            "  twist_max_rad: -5",
        )
        .err()
        .expect("refused");
        assert!(
            e.contains("allow_twist(-5): the twist must be from 0 to pi radians (`twist_max_rad` is -5 in the show's params)"),
            "{e}"
        );
    }

    #[test]
    fn guards_that_can_never_work_and_empty_targets_fail_check() {
        // Before: `to: []` passed check and panicked when it fired; guards
        // "42" and "no_such_fn()" passed check and failed every tick.
        for (to, expect) in [
            (
                "guard: \"42\"",
                "a guard must be true or false, this one gives i64",
            ),
            (
                "guard: \"no_such_fn()\"",
                "calls `no_such_fn ()`, which neither",
            ),
            ("guard: \"nope > 1\"", "`nope` is not a parameter"),
        ] {
            let s = Sandbox::new();
            let e = load_after(
                &s,
                "shows/catch.yaml",
                "{after_s: 0.6, to: wait}",
                &format!("{{after_s: 0.6, {to}, to: wait}}"),
            )
            .err()
            .unwrap_or_else(|| panic!("{to} loads"));
            assert!(e.contains(expect), "{to}: {e}");
        }
        let s = Sandbox::new();
        let e = load_after(
            &s,
            "shows/catch.yaml",
            "{after_s: 0.6, to: wait}",
            "{after_s: 0.6, to: []}",
        )
        .err()
        .expect("refused");
        assert!(e.contains("`to: []` names no state"), "{e}");
    }
}

/// A short soak (the full one is `skyshow experiment soak`, recorded in
/// docs/BENCHMARKS.md): three simulated minutes of the catch show with
/// every kind of sensor fault and reloads, in lockstep.
#[test]
fn a_short_soak_with_faults_and_reloads_misses_no_tick() {
    let mut config =
        skyshow::lab::soak::SoakConfig::new(&crate::util::repo().join("shows/catch.yaml"), 0.05, 3);
    config.reload_every_s = 40.0;
    config.sample_every_s = 30.0;
    config.faults.episode_every_s = 20.0;
    let r = skyshow::lab::soak::run(config).expect("the soak runs");
    // 5400 ticks, then the ease to rest.
    assert!(r.ticks >= 5400 && r.ticks < 5400 + 90, "{}", r.ticks);
    assert_eq!(r.missed_ticks, 0);
    assert!(r.estop.is_none(), "{:?}", r.estop);
    let f = &r.faults;
    assert!(f.episodes >= 8, "{f:?}");
    for (kind, n) in [
        ("outage", f.frames_in_outage),
        ("nan", f.frames_nan),
        ("false", f.false_detections),
        ("late", f.frames_late),
        ("corrupt", f.frames_corrupt),
        ("dropped", f.frames_dropped),
    ] {
        assert!(n > 0, "no {kind} frames: {f:?}");
    }
    assert!(r.reloads_accepted >= 4 && r.reloads_refused == 0, "{r:?}");
    assert_eq!(r.script_errors, 0);
    // The show still plays: most of the throws are caught.
    assert!(r.throws >= 30, "{} throws", r.throws);
    assert!(r.catch_rate > 0.5, "{} of {}", r.caught, r.throws);
    assert!(r.memory.len() >= 5);
}

mod reloads {
    use std::time::Duration;

    use skyshow::show::Show;
    use skyshow::show::reload::Reloader;

    use crate::util::Sandbox;

    fn watch(s: &Sandbox) -> Reloader {
        let r = Reloader::watch(&Show::load(&s.show()).unwrap()).unwrap();
        std::thread::sleep(Duration::from_millis(150));
        r
    }

    fn refusal(r: &mut Reloader) -> String {
        match r.wait(Duration::from_secs(10)) {
            Some((_, Err(text))) => text,
            Some((_, Ok(_))) => panic!("the reload was accepted"),
            None => panic!("no reload within 10 s"),
        }
    }

    #[test]
    fn an_import_cycle_saved_during_a_run_is_refused() {
        // Before: it overflowed the stack and killed the running show.
        let s = Sandbox::new();
        let mut r = watch(&s);
        s.edit(
            "shows/catch.rhai",
            "fn on_wait() {",
            "import \"catch\" as me;\nfn on_wait() {",
        );
        let text = refusal(&mut r);
        assert!(
            text.contains("an import cycle: catch.rhai imports catch.rhai"),
            "{text}"
        );
    }

    #[test]
    fn a_folder_deleted_and_put_back_is_still_watched() {
        // Before: after `rm -rf animations; cp -r ... animations` (a git
        // checkout does as much), no later edit was ever reloaded or
        // reported.
        let s = Sandbox::new();
        let mut r = watch(&s);
        let anims = s.path("animations");
        let keep = s.path("animations.keep");
        std::fs::rename(&anims, &keep).unwrap();
        std::fs::create_dir(&anims).unwrap();
        for e in std::fs::read_dir(&keep).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, anims.join(p.file_name().unwrap())).unwrap();
        }
        // Whatever the folder swap itself triggered.
        while r.wait(Duration::from_secs(2)).is_some() {}
        s.edit("animations/shrug.yaml", "duration_s: 1.4", "duration_s: -1");
        let text = refusal(&mut r);
        assert!(
            text.contains("shrug.yaml") && text.contains("duration_s must be more than 0"),
            "{text}"
        );
    }

    #[test]
    fn an_animation_a_reload_added_is_watched() {
        // Before: edits to a clip added by a reload were ignored until the
        // show file was saved again.
        let s = Sandbox::new();
        let mut r = watch(&s);
        std::fs::write(
            s.path("animations/wave.yaml"),
            "duration_s: 1.0\ntracks:\n  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 1.0, value_rad: 0.1}]\n",
        )
        .unwrap();
        s.edit(
            "shows/catch.yaml",
            "  shrug: ../animations/shrug.yaml\n",
            "  shrug: ../animations/shrug.yaml\n  wave: ../animations/wave.yaml\n",
        );
        s.edit(
            "shows/catch.yaml",
            "    play: [from_throw]\n",
            "    play: [from_throw, wave]\n",
        );
        let (_, first) = r.wait(Duration::from_secs(10)).expect("a reload");
        assert!(first.is_ok(), "{:?}", first.err());
        while r.wait(Duration::from_secs(1)).is_some() {}
        s.edit("animations/wave.yaml", "duration_s: 1.0", "duration_s: -2");
        let text = refusal(&mut r);
        assert!(text.contains("wave.yaml"), "{text}");
    }

    #[cfg(unix)]
    #[test]
    fn a_file_swapped_for_a_link_to_the_zero_device_is_refused_not_ignored() {
        // Before: the swap was ignored without a word (or, at start-up,
        // the file was read until memory ran out).
        let s = Sandbox::new();
        let mut r = watch(&s);
        let p = s.path("animations/shrug.yaml");
        let tmp = s.path("animations/.shrug.tmp");
        std::os::unix::fs::symlink("/dev/zero", &tmp).unwrap();
        std::fs::rename(&tmp, &p).unwrap();
        let text = refusal(&mut r);
        assert!(
            text.contains("animation `shrug`: cannot read") && text.contains("not a regular file"),
            "{text}"
        );
    }
}

#[test]
fn a_lockstep_log_waits_for_a_slow_reader_instead_of_failing() {
    // Before: `run --fast` on a take with a long gap between frames ticked
    // faster than the log's writer, and the log failed 300 lines behind
    // ("the log's reader is not keeping up"), which ended the run.
    use std::io::Read;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("log.fifo");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let f = sky();
    // A reader that takes 4 KiB every 2 ms: slower than the ticks.
    let path = fifo.clone();
    let reader = std::thread::spawn(move || {
        let mut file = std::fs::File::open(path).unwrap();
        let mut buf = [0u8; 4096];
        let mut lines = 0usize;
        loop {
            match file.read(&mut buf) {
                Ok(0) | Err(_) => return lines,
                Ok(n) => lines += buf[..n].iter().filter(|&&b| b == b'\n').count(),
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    });
    // Opening a FIFO for writing needs its reader: wait for it.
    let mut out = loop {
        match LogOutput::create(&fifo, &f) {
            Ok(o) => break o.in_lockstep(true),
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    };
    let pose = Envelope::new(f.clone(), &f.rest_pose()).current();
    for k in 0..3000u64 {
        out.send(k * 33_333_333, &pose)
            .unwrap_or_else(|e| panic!("tick {k}: {e}"));
    }
    out.flush().unwrap();
    drop(out);
    assert_eq!(reader.join().unwrap(), 3000);
}
