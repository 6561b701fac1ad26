//! The data-driven IK: a small calibration run through the camera, and bad
//! calibration files.

use std::path::Path;
use std::sync::Arc;

use nalgebra::Vector3;

use skyshow::figure::Figure;
use skyshow::ik::procedure::CalibrationRun;
use skyshow::ik::{Calibration, IkKind};
use skyshow::lab::rig::{Sensing, run_in_sim};
use skyshow::sim::WorldConfig;
use skyshow::sim::thrower::Profile;

use crate::util::{repo, sky};

/// The shipped figure with a 6 x 6 x 2 calibration grid (for speed).
fn small_figure() -> Arc<Figure> {
    let mut f = (*sky()).clone();
    for (axis, steps) in f.calibration.axes.iter_mut().zip([6, 6, 2]) {
        axis.steps = steps;
    }
    Arc::new(f)
}

fn calibrate(figure: &Arc<Figure>) -> (Calibration, Vector3<f64>) {
    let mut run = CalibrationRun::new(figure, "red");
    let mut config = WorldConfig::new(figure, 1, Profile::Novice);
    config.max_throws = Some(0);
    config.ball_on_palm = Some("red".into());
    let sensing = Sensing::camera(
        &repo().join("shows/perception.yaml"),
        crate::util::camera(),
        vec!["red".into()],
    )
    .unwrap();
    run_in_sim(
        figure,
        config,
        sensing,
        &mut run,
        3000,
        None,
        skyshow::runtime::StopFlag::new(),
    )
    .unwrap();
    let (visited, missed) = run.counts();
    assert_eq!(visited, 72);
    assert!(missed <= 1, "the camera missed {missed} postures");
    let default = run
        .default_hand_m()
        .expect("the ball seen at the calibration pose");
    let cal = Calibration::fit(
        figure,
        run.joints().to_vec(),
        run.samples(),
        default.z,
        1e-4,
    )
    .unwrap();
    (cal, default)
}

#[test]
fn a_calibration_run_through_the_camera_fits_and_reads_back() {
    let f = small_figure();
    let (cal, default) = calibrate(&f);
    // The camera saw the ball at the calibration pose where the simulator
    // has it (the ball's centre sits 3.5 cm off the palm).
    let ball_at = |pose: &skyshow::figure::Pose| {
        let h = f.left_arm.forward(pose);
        h.position_m + h.normal * 0.035
    };
    let ready = f.pose("ready").unwrap();
    assert!(
        (default - ball_at(ready)).norm() < 0.03,
        "{default:?} vs {:?}",
        ball_at(ready)
    );
    // Sent to where the camera saw each sample, the hand (by the
    // simulator's kinematics, the ground truth) puts the ball close by.
    // A single linear model over the whole (wide, curved) grid misses more.
    for (kind, limit_m) in [(IkKind::Linear, 0.10), (IkKind::Local, 0.03)] {
        let model = cal.model(kind);
        let mean = cal
            .samples
            .iter()
            .map(|s| {
                let target = Vector3::from(s.pos_m);
                (ball_at(&model.pose_for(&target, ready)) - target).norm()
            })
            .sum::<f64>()
            / cal.samples.len() as f64;
        assert!(mean < limit_m, "{kind:?}: mean miss {mean} m");
    }
    // The file round-trips.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cal.yaml");
    cal.save(&path).unwrap();
    let back = Calibration::load(&path, &f).unwrap();
    assert_eq!(back.samples.len(), cal.samples.len());
    let p = Vector3::new(0.45, 0.25, 1.73);
    let (a, b) = (
        cal.model(IkKind::Linear).solve(&p),
        back.model(IkKind::Linear).solve(&p),
    );
    assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9));
}

fn load_err(text: &str) -> String {
    let f = sky();
    match Calibration::from_str(Path::new("cal.yaml"), text, &f) {
        Ok(_) => panic!("should not load"),
        Err(e) => e.to_string(),
    }
}

const GOOD: &str = "\
figure: Sky
plane_z_m: 1.73
lambda: 0.0001
local_bandwidth_m: 0.05
joints: [l_shoulder_flex, l_elbow_flex]
linear:
  l_shoulder_flex: [0.1, 0.2, 0.3, 0.4]
  l_elbow_flex: [0.1, 0.2, 0.3, 0.4]
samples:
  - [0.4, 0.2, 1.7, 0.5, 1.0]
  - [0.5, 0.2, 1.7, 0.6, 1.0]
  - [0.4, 0.3, 1.7, 0.5, 1.1]
  - [0.5, 0.3, 1.7, 0.6, 1.1]
  - [0.4, 0.2, 1.8, 0.5, 1.2]
  - [0.5, 0.2, 1.8, 0.6, 1.2]
  - [0.4, 0.3, 1.8, 0.5, 1.3]
  - [0.5, 0.3, 1.8, 0.6, 1.3]
";

#[test]
fn a_good_file_loads() {
    let f = sky();
    let cal = Calibration::from_str(Path::new("cal.yaml"), GOOD, &f).unwrap();
    assert_eq!(cal.samples.len(), 8);
    assert_eq!(cal.joints.len(), 2);
}

#[test]
fn bad_calibration_files_say_what_and_where() {
    let e = load_err(&GOOD.replace(
        "joints: [l_shoulder_flex, l_elbow_flex]",
        "joints: [l_shoulder_flex, l_elbo_flex]",
    ));
    assert!(e.starts_with("cal.yaml:5:"), "{e}");
    assert!(e.contains("unknown joint `l_elbo_flex`"), "{e}");
    let e = load_err(&GOOD.replace("  - [0.5, 0.2, 1.7, 0.6, 1.0]", "  - [0.5, 0.2, 1.7, 0.6]"));
    assert!(e.contains("cal.yaml:11:3: error: a sample is [x_m, y_m, z_m] and one angle per joint: 5 numbers, found 4"), "{e}");
    let e = load_err(&GOOD.replace("  l_elbow_flex: [0.1, 0.2, 0.3, 0.4]\n", ""));
    assert!(
        e.contains("the linear model has no coefficients for joint `l_elbow_flex`"),
        "{e}"
    );
    let e = load_err(&GOOD.replace("figure: Sky", "figure: Rex"));
    assert!(
        e.contains("cal.yaml:1:1: error: this calibration is for the figure `Rex`, not `Sky`"),
        "{e}"
    );
    let e = load_err(&GOOD.replace("lambda: 0.0001", "lambda: [1]"));
    assert!(e.starts_with("cal.yaml:3:"), "{e}");
}

#[test]
fn the_shipped_calibration_matches_the_shipped_figure() {
    let f = sky();
    let cal = Calibration::load(&repo().join("shows/calibration.yaml"), &f).unwrap();
    assert!(cal.samples.len() > 200);
    // It was made with the figure's own calibration grid.
    let postures: usize = f.calibration.axes.iter().map(|a| a.steps).product();
    assert!(cal.samples.len() + 3 >= postures);
}
