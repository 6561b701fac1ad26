//! The ball pipeline's cost per 640x480 frame, on one core.
//!
//! `cargo bench --bench perception`: rendering a frame (the simulator's
//! share), the pipeline while tracking (a window around the predicted
//! position), a lost ball's half-resolution full-frame search, and the
//! naive full-frame, full-resolution pipeline for comparison. The paper's
//! pipeline took about 30 ms a frame (II-B).

use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;

use skyshow::figure::Figure;
use skyshow::perception::{BallDetector, PerceptionConfig, RgbdFrame};
use skyshow::sim::camera::SimCamera;
use skyshow::sim::guest::Guest;
use skyshow::sim::thrower::Profile;
use skyshow::sim::world::{BallTruth, World, WorldConfig};

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn setup() -> (
    Arc<Figure>,
    SimCamera,
    skyshow::sim::world::WorldSnapshot,
    BallDetector,
) {
    let figure = Arc::new(Figure::load(&repo().join("shows/figures/sky.yaml")).unwrap());
    let mut world = World::new(
        figure.clone(),
        WorldConfig::new(&figure, 1, Profile::Novice),
    );
    world.command(figure.pose("ready").unwrap());
    world.advance_to(500_000_000);
    let mut snap = world.snapshot();
    snap.balls = vec![BallTruth {
        id: 0,
        color: "red".into(),
        pos_m: Vector3::new(1.3, 0.2, 1.9),
        vel_mps: Vector3::zeros(),
        in_figure_hand: false,
        in_guest_hand: false,
    }];
    let model = skyshow::perception::CameraModel::load(&repo().join("shows/camera.yaml")).unwrap();
    let camera = SimCamera::new(model.clone(), &figure, world.guest(), 1);
    let _ = Guest::new(1, 2.5);
    let config = PerceptionConfig::load(&repo().join("shows/perception.yaml")).unwrap();
    let detector = BallDetector::new(config, model).unwrap();
    (figure, camera, snap, detector)
}

fn frame_costs(c: &mut Criterion) {
    let (figure, mut camera, snap, mut det) = setup();
    c.bench_function("render one 640x480 RGB-D frame (simulator)", |b| {
        b.iter(|| camera.render(&snap, &figure).frame.depth_raw.len())
    });
    let red = vec!["red".to_string()];
    // The room first, as the camera sees it before a throw: the ball is
    // what stands in front of it.
    let mut room = snap.clone();
    room.balls.clear();
    let empty: RgbdFrame = camera.render(&room, &figure).frame;
    assert!(det.detect(&empty, &red).unwrap().is_empty());
    let frame: RgbdFrame = camera.render(&snap, &figure).frame;
    assert_eq!(det.detect(&frame, &red).unwrap().len(), 1);
    c.bench_function("pipeline while tracking (one colour)", |b| {
        b.iter(|| det.detect(&frame, &red).unwrap().len())
    });
    let three = vec!["red".to_string(), "green".to_string(), "yellow".to_string()];
    c.bench_function("pipeline, one colour tracked, two lost (juggling)", |b| {
        b.iter(|| det.detect(&frame, &three).unwrap().len())
    });
    c.bench_function(
        "pipeline with the ball lost (half-resolution search)",
        |b| {
            b.iter(|| {
                det.reset();
                det.detect(&frame, &red).unwrap().len()
            })
        },
    );
    c.bench_function(
        "naive full-frame pipeline (full resolution, no window)",
        |b| b.iter(|| det.detect_full_frame(&frame, "red").unwrap().is_some()),
    );
}

criterion_group!(benches, frame_costs);
criterion_main!(benches);
