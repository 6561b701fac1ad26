//! Named poses of the figure file (issue 31, item 3): joint angles or a
//! hand target on the catching plane, checked at their place, taken by
//! scripts (`pose(name)`) and by animations (`{t_s, pose: name}` keys).

use skyshow::show::Show;
use skyshow::show::runtime::ShowRuntime;

use crate::util::{Sandbox, repo};

/// Ticks `rt` from `from` to `to` at 30 Hz, the figure at rest; the last
/// tick's pose.
fn run(rt: &mut ShowRuntime, from: u64, to: u64) -> skyshow::figure::Pose {
    let figure = rt.show.figure.clone();
    let env = skyshow::envelope::Envelope::new(figure.clone(), &figure.rest_pose());
    let commanded = env.current();
    let mut last = figure.rest_pose();
    for k in from..to {
        let input = skyshow::runtime::TickInput {
            tick: k,
            t_ns: skyshow::clock::deadline_ns(k, 30),
            late_ns: 0,
            clock_start_ns: 0,
            new: &[],
            commanded: &commanded,
        };
        last = skyshow::runtime::Controller::tick(rt, &input).pose;
    }
    last
}

#[test]
fn a_hand_target_pose_is_checked_at_its_place() {
    let rel = "shows/figures/sky.yaml";
    let s = Sandbox::new();
    s.edit(
        rel,
        "show_ball: {hand_x_m: 0.5, hand_y_m: 0.2}",
        "show_ball: {hand_x_m: 0.5, hand_y_m: 7.0}",
    );
    let e = s.load_errors();
    let line = s.line_of(rel, "hand_y_m: 7.0");
    assert!(
        e.iter().any(|l| l.contains(&format!("sky.yaml:{line}:"))
            && l.ends_with("pose `show_ball`: hand_y_m must be from -1.5 to 1.5 m, got 7")),
        "{e:?}"
    );
    let s = Sandbox::new();
    s.edit(
        rel,
        "show_ball: {hand_x_m: 0.5, hand_y_m: 0.2}",
        "show_ball: {hand_x_m: 0.5, l_elbow_flex: 1.0}",
    );
    let e = s.load_errors();
    assert!(
        e.iter()
            .any(|l| l.contains("a pose is joint angles or a hand target")),
        "{e:?}"
    );
    let s = Sandbox::new();
    s.edit(
        rel,
        "show_ball: {hand_x_m: 0.5, hand_y_m: 0.2}",
        "show_ball: {hand_x_m: 0.5}",
    );
    let e = s.load_errors();
    assert!(
        e.iter()
            .any(|l| l.contains("a hand target needs both `hand_x_m` and `hand_y_m`")),
        "{e:?}"
    );
}

#[test]
fn a_script_sends_the_hand_to_a_named_target_and_holds_a_named_pose() {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.rhai",
        "fn on_wait() {\n    palm_up();\n    allow_twist(0.0);\n    hand_rest();",
        "fn on_wait() {\n    palm_up();\n    allow_twist(0.0);\n    pose(\"show_ball\");\n    pose(\"ready\");",
    );
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    let figure = show.figure.clone();
    let plane_z_m = show.calibration.plane_z_m;
    let mut rt = ShowRuntime::new(show, 1);
    let pose = run(&mut rt, 0, 60);
    // The hand target reached (at the figure's positioning speed).
    let target = rt.view().hand_target_m.expect("a hand target");
    assert!(
        (target.x - 0.5).abs() < 1e-6 && (target.y - 0.2).abs() < 1e-6,
        "{target:?}"
    );
    assert!((target.z - plane_z_m).abs() < 1e-9);
    // `ready`'s joints are held (like `set_joint`): its fingers at their
    // angle in the pose, not where `fingers(0.1)` would put them.
    let index = figure.joint_id("l_index").unwrap();
    assert!((pose.get(index) - 0.10).abs() < 1e-9, "{}", pose.get(index));
    // An unknown pose, written out, fails the load at the call.
    s.edit("shows/catch.rhai", "pose(\"ready\")", "pose(\"redy\")");
    let e = s.load_errors();
    let line = s.line_of("shows/catch.rhai", "pose(\"redy\")");
    assert!(
        e.iter()
            .any(|l| l.contains(&format!("catch.rhai:{line}:"))
                && l.ends_with("did you mean `ready`?")),
        "{e:?}"
    );
}

#[test]
fn an_animation_keyframe_takes_a_named_pose() {
    // The shipped `from_throw` ends in `ready`.
    let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
    let clip = &show.clips["from_throw"];
    let ready = show.figure.pose("ready").unwrap();
    let elbow = show.figure.joint_id("l_elbow_flex").unwrap();
    let keys = &clip.tracks.iter().find(|(j, _)| *j == elbow).unwrap().1;
    assert_eq!(keys.last().unwrap().value_rad, ready.get(elbow));
    assert_eq!(ready.get(elbow), 1.05);
    // A hand target is no pose for joints; an unknown pose is named.
    let rel = "animations/from_throw.yaml";
    for (to, wanted) in [
        (
            "pose: show_ball",
            "pose `show_ball` is a hand target on the catching plane",
        ),
        ("pose: raedy", "did you mean `ready`?"),
    ] {
        let s = Sandbox::new();
        std::fs::write(
            s.path(rel),
            std::fs::read_to_string(s.path(rel))
                .unwrap()
                .replacen("pose: ready", to, 1),
        )
        .unwrap();
        let e = s.load_errors();
        let line = s.line_of(rel, to);
        assert!(
            e.iter()
                .any(|l| l.contains(&format!("from_throw.yaml:{line}:")) && l.contains(wanted)),
            "{to}: {e:?}"
        );
    }
}
