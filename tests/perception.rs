//! The ball pipeline on rendered frames: accuracy, colour switching,
//! occlusion, clutter and bad input.

use std::path::Path;
use std::sync::Arc;

use nalgebra::Vector3;

use skyshow::figure::Figure;
use skyshow::perception::{BallDetector, CameraModel, PerceptionConfig, RgbdFrame};
use skyshow::sim::camera::SimCamera;
use skyshow::sim::thrower::Profile;
use skyshow::sim::world::{BallTruth, World, WorldConfig, WorldSnapshot};

use crate::util::{repo, sky};

pub fn config() -> PerceptionConfig {
    PerceptionConfig::load(&repo().join("shows/perception.yaml")).unwrap()
}

/// A still world (figure ready, no throws yet) with `balls` placed in it.
pub fn scene(figure: &Arc<Figure>, balls: &[(&str, Vector3<f64>)]) -> WorldSnapshot {
    let mut world = World::new(figure.clone(), WorldConfig::new(figure, 1, Profile::Novice));
    world.command(figure.pose("ready").unwrap());
    world.advance_to(500_000_000);
    let mut snap = world.snapshot();
    snap.balls = balls
        .iter()
        .enumerate()
        .map(|(i, (c, p))| BallTruth {
            id: i,
            color: c.to_string(),
            pos_m: *p,
            vel_mps: Vector3::zeros(),
            in_figure_hand: false,
            in_guest_hand: false,
        })
        .collect();
    snap
}

pub fn save(frame: &RgbdFrame, path: &Path) {
    use opencv::prelude::*;
    let flat = opencv::core::Mat::new_rows_cols_with_data::<u8>(
        frame.height as i32,
        frame.width as i32 * 3,
        &frame.color_bgr,
    )
    .unwrap();
    let color = flat.reshape(3, frame.height as i32).unwrap();
    opencv::imgcodecs::imwrite(path.to_str().unwrap(), &color, &opencv::core::Vector::new())
        .unwrap();
}

#[test]
fn debug_render() {
    let f = sky();
    let cam = CameraModel::sim_default();
    let mut sc = SimCamera::new(cam.clone(), &f, &skyshow::sim::guest::Guest::new(1), 1);
    let ball = Vector3::new(1.3, 0.2, 1.9);
    let snap = scene(
        &f,
        &[
            ("red", ball),
            ("green", Vector3::new(2.0, 0.1, 1.6)),
            ("yellow", Vector3::new(0.6, 0.3, 1.8)),
        ],
    );
    let t = std::time::Instant::now();
    let frame = sc.render(&snap, &f);
    eprintln!("render {:?}", t.elapsed());
    save(&frame, Path::new("/tmp/pv/frame.png"));
    let mut det = BallDetector::new(config(), cam).unwrap();
    let colors = vec!["red".to_string(), "green".to_string(), "yellow".to_string()];
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let found = det.detect(&frame, &colors).unwrap();
        eprintln!("detect {:?} full={}", t.elapsed(), det.last_full_searches);
        for d in &found {
            eprintln!(
                "{} {:?} err {:.4}",
                d.color,
                d.pos_m,
                (d.pos_m
                    - snap
                        .balls
                        .iter()
                        .find(|b| b.color == d.color)
                        .unwrap()
                        .pos_m)
                    .norm()
            );
        }
    }
}
