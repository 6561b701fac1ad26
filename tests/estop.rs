//! The e-stop eases the figure to its rest pose within a second and flushes
//! the log.

use skyshow::runtime::StopFlag;
use skyshow::sim::thrower::Profile;

use crate::util::{Reacher, run_sim, sky};

#[test]
fn estop_eases_to_rest_within_a_second_and_flushes_the_log() {
    let f = sky();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("estop.jsonl");
    let stop = StopFlag::new();
    let mut c = Reacher::new(f.clone());
    c.stop_at_tick = Some((90, stop.clone()));
    let (report, world) = run_sim(&f, 3, Profile::Novice, 10_000, &mut c, Some(&path), stop);

    let e = report.estop.expect("the run ended by e-stop");
    assert!(e.reached_rest, "{e:?}");
    assert!(
        e.settle_ns <= 1_000_000_000,
        "took {} s",
        e.settle_ns as f64 * 1e-9
    );
    assert!(
        report.ticks < 200,
        "the run went on after the e-stop: {} ticks",
        report.ticks
    );

    // Every tick was written, the last one at rest.
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len() as u64, report.ticks);
    let last: serde_json::Value = serde_json::from_str(lines.last().unwrap()).unwrap();
    for j in &f.joints {
        let v = last["setpoints_rad"][&j.name].as_f64().unwrap();
        assert!((v - j.rest_rad).abs() < 1e-3, "{} at {v}", j.name);
    }
    // Before the e-stop the figure was away from rest.
    let before: serde_json::Value = serde_json::from_str(lines[89]).unwrap();
    let sf = before["setpoints_rad"]["l_shoulder_flex"].as_f64().unwrap();
    assert!((sf - f.joint(f.joint_id("l_shoulder_flex").unwrap()).rest_rad).abs() > 0.2);
    // The simulated figure follows: its joints end near rest too.
    let joints = world.snapshot().joints;
    let elbow = f.joint_id("l_elbow_flex").unwrap();
    assert!((joints.get(elbow) - f.joint(elbow).rest_rad).abs() < 0.05);
}
