//! The held ball (issue 31, item 2): whether the figure believes its hand
//! holds the ball (`ball_in_hand()`), `ball_dropped` when it does and the
//! camera sees the ball leave, in any state, and the figure's own throw not
//! taken for a drop.

use nalgebra::Vector3;
use skyshow::perception::observation::Observation;
use skyshow::show::Show;
use skyshow::show::runtime::ShowRuntime;

use crate::util::{Sandbox, repo};

/// Runs `rt` from tick `from` to `to` (30 Hz), the figure at rest; at tick
/// `ball_at.0` the camera sees a red ball at `ball_at.1`.
fn run(rt: &mut ShowRuntime, from: u64, to: u64, ball_at: Option<(u64, Vector3<f64>)>) {
    let figure = rt.show.figure.clone();
    let env = skyshow::envelope::Envelope::new(figure.clone(), &figure.rest_pose());
    let commanded = env.current();
    for k in from..to {
        let t_ns = skyshow::clock::deadline_ns(k, 30);
        let mut seen = Vec::new();
        if let Some((at, pos_m)) = ball_at
            && at == k
        {
            let mut o = Observation::new(t_ns.saturating_sub(1), t_ns, None);
            o.balls.push(skyshow::perception::BallDetection {
                color: "red".into(),
                pos_m,
                u_px: 320.0,
                v_px: 240.0,
                radius_px: 8.0,
                depth_pixels: 50,
            });
            seen.push(o);
        }
        let input = skyshow::runtime::TickInput {
            tick: k,
            t_ns,
            late_ns: 0,
            clock_start_ns: 0,
            new: &seen,
            commanded: &commanded,
        };
        skyshow::runtime::Controller::tick(rt, &input);
    }
}

/// The catch show running (its sandbox kept: a script's modules are read
/// where they are imported).
fn catch_show() -> (Sandbox, ShowRuntime) {
    let s = Sandbox::new();
    let mut rt = ShowRuntime::new(Show::load(&s.show()).unwrap(), 1);
    rt.keep_history = true;
    (s, rt)
}

#[test]
fn a_caught_ball_is_in_hand_until_the_figure_throws_it() {
    let (_s, mut rt) = catch_show();
    run(&mut rt, 0, 30, None);
    assert!(!rt.ball_in_hand(), "nothing caught yet");
    rt.inject_throw(1.5, 0.49, 0.28);
    run(&mut rt, 30, 50, None);
    // After the catch time, the fingers closed: held, in whatever state.
    assert_eq!(rt.state(), "settle");
    assert!(rt.ball_in_hand());
    let mut held_in = Vec::new();
    let mut k = 50;
    while k < 150 {
        run(&mut rt, k, k + 1, None);
        if rt.ball_in_hand() && !held_in.contains(&rt.state().to_string()) {
            held_in.push(rt.state().to_string());
        }
        k += 1;
    }
    // Held through `to_throw` and into `throw`, let go by the throw itself
    // (its fingers open): no drop.
    assert!(held_in.contains(&"to_throw".to_string()), "{held_in:?}");
    assert!(held_in.contains(&"throw".to_string()), "{held_in:?}");
    assert!(!rt.ball_in_hand(), "the throw let go, in {}", rt.state());
    assert!(
        rt.history.iter().all(|t| t.why != "ball_dropped"),
        "{:?}",
        rt.history
    );
    assert!(
        rt.history.iter().any(|t| t.to == "back"),
        "{:?}",
        rt.history
    );
}

#[test]
fn a_held_ball_seen_leaving_the_hand_is_a_drop_in_any_state() {
    let (_s, mut rt) = catch_show();
    run(&mut rt, 0, 30, None);
    rt.inject_throw(1.5, 0.49, 0.28);
    run(&mut rt, 30, 60, None);
    assert_eq!(rt.state(), "to_throw");
    assert!(rt.ball_in_hand());
    // The ball seen on its way to the floor, far below the palm.
    let plane_z_m = rt.show.calibration.plane_z_m;
    run(
        &mut rt,
        60,
        62,
        Some((60, Vector3::new(0.45, 0.3, plane_z_m - 0.9))),
    );
    assert!(!rt.ball_in_hand());
    let t = rt.last_transition.clone().unwrap();
    assert_eq!(
        (t.from.as_str(), t.to.as_str(), t.why.as_str()),
        ("to_throw", "missed", "ball_dropped")
    );
    // A ball seen near the palm is no drop.
    let (_s, mut rt) = catch_show();
    run(&mut rt, 0, 30, None);
    rt.inject_throw(1.5, 0.49, 0.28);
    run(&mut rt, 30, 50, None);
    let palm = rt
        .show
        .figure
        .left_arm
        .forward(&rt.show.figure.rest_pose())
        .position_m;
    run(&mut rt, 50, 52, Some((50, palm)));
    assert!(rt.ball_in_hand());
}

#[test]
fn a_script_reads_ball_in_hand_and_a_guard_may_too() {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "      - {event: animation_done, to: throw}",
        "      - {event: animation_done, guard: \"ball_in_hand()\", to: throw}\n      - {event: animation_done, to: missed}",
    );
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    let mut rt = ShowRuntime::new(show, 1);
    rt.keep_history = true;
    run(&mut rt, 0, 30, None);
    rt.inject_throw(1.5, 0.49, 0.28);
    run(&mut rt, 30, 110, None);
    assert!(
        rt.history.iter().any(|t| t.from == "to_throw"
            && t.to == "throw"
            && t.guard.as_deref() == Some("ball_in_hand()")),
        "{:?}",
        rt.history
    );
}

/// The shipped catch show with a novice: every drop it says is a ball the
/// simulator says was missed, and the figure's own throws are never drops.
#[test]
fn the_catch_show_s_drops_are_the_simulator_s_misses() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(repo().join("shows/catch.yaml"))
        .args([
            "--fast",
            "--throws",
            "20",
            "--profile",
            "novice",
            "--seed",
            "1",
        ])
        .args(["--no-record", "--status-s", "0"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{text}");
    let lines: Vec<&str> = text.lines().collect();
    let mut drops = 0;
    for (i, l) in lines.iter().enumerate() {
        if !l.contains("(ball_dropped)") {
            continue;
        }
        drops += 1;
        assert!(
            !l.contains("] throw ->") && !l.contains("] back ->"),
            "a throw taken for a drop: {l}"
        );
        let verdict = lines[i..]
            .iter()
            .find(|v| v.contains("sim: throw"))
            .unwrap_or_else(|| panic!("no verdict after {l}"));
        assert!(verdict.contains(" missed "), "{l} but {verdict}");
    }
    assert!(drops >= 3, "{drops} drops:\n{text}");
}

/// The shipped juggle show, its fingers' grip in `catch` replaced by
/// `catch_tick` if given.
fn juggle_show(catch_tick: Option<&str>) -> (Sandbox, ShowRuntime) {
    let s = Sandbox::new();
    if let Some(body) = catch_tick {
        s.edit(
            "shows/juggle.rhai",
            "    catching::follow_and_grip(finger_lead_s);",
            body,
        );
    }
    let show = Show::load(&s.path("shows/juggle.yaml")).unwrap_or_else(|d| panic!("{d}"));
    let mut rt = ShowRuntime::new(show, 1);
    rt.keep_history = true;
    (s, rt)
}

#[test]
fn the_juggle_show_throws_only_a_ball_it_holds() {
    // Gripped at the catch time: held, and thrown on.
    let (_s, mut rt) = juggle_show(None);
    run(&mut rt, 0, 30, None);
    rt.inject_throw(1.5, 0.49, 0.28);
    run(&mut rt, 30, 110, None);
    assert!(
        rt.history.iter().any(|t| t.from == "catch"
            && t.to == "throw"
            && t.guard.as_deref() == Some("ball_in_hand()")),
        "{:?}",
        rt.history
    );
    // Fingers left open: nothing in the hand at the catch time, so no
    // throw with an empty hand: the next ball.
    let (_s, mut rt) = juggle_show(Some("    fingers(0.1);"));
    run(&mut rt, 0, 30, None);
    rt.inject_throw(1.5, 0.49, 0.28);
    run(&mut rt, 30, 110, None);
    assert!(
        rt.history.iter().all(|t| t.to != "throw"),
        "{:?}",
        rt.history
    );
    assert!(
        rt.history
            .iter()
            .any(|t| t.from == "catch" && t.to == "lost"),
        "{:?}",
        rt.history
    );
}

/// The juggle show looks for green; the novice throws red, and at seed 1
/// the first ball falls into the figure's open palm and lies there. Its
/// throw ends as dropped once it has lain there (before, nothing ended
/// it: a throw ended on a grip or on the floor, and `--throws 2` never
/// came).
#[test]
fn a_ball_left_lying_in_the_open_palm_ends_its_throw() {
    use std::time::{Duration, Instant};
    let dir = Sandbox::new();
    let out_path = dir.path("out.txt");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(repo().join("shows/juggle.yaml"))
        .args([
            "--fast",
            "--throws",
            "2",
            "--profile",
            "novice",
            "--seed",
            "1",
        ])
        .args(["--no-record", "--status-s", "0"])
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // A guard against a run that never ends, not a timing: it takes a few
    // seconds.
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(300) {
            child.kill().ok();
            child.wait().ok();
            panic!(
                "the run never ended:\n{}",
                std::fs::read_to_string(&out_path).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let text = std::fs::read_to_string(&out_path).unwrap();
    assert!(status.success(), "{text}");
    assert!(
        text.contains("sim: throw 0 missed (Dropped)"),
        "the first ball's throw did not end as dropped:\n{text}"
    );
    assert!(text.contains("throws 2, caught 0, missed 2"), "{text}");
}
