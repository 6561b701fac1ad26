//! How much faster than real time the simulated world runs.
//!
//! `cargo bench --bench world`: one simulated second of the world alone
//! (1000 physics steps with balls in flight), and one simulated second of
//! the whole lockstep pipeline (world thread, 30 observations, the 30 Hz
//! loop, envelope and output) without the camera, and ten simulated seconds
//! with it (rendering and the ball pipeline on every frame).

use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};

use skyshow::figure::Figure;
use skyshow::lab::rig::{Sensing, run_in_sim};
use skyshow::runtime::{HoldPose, StopFlag};
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn sky() -> Arc<Figure> {
    Arc::new(Figure::load(&repo().join("shows/figures/sky.yaml")).unwrap())
}

fn world_one_second(c: &mut Criterion) {
    let figure = sky();
    let mut config = WorldConfig::new(&figure, 1, Profile::Juggler);
    config.throw_interval_s = 0.5;
    let mut world = World::new(figure.clone(), config);
    world.command(figure.pose("ready").unwrap());
    // Warm up until balls are in the air.
    world.advance_to(2_000_000_000);
    c.bench_function(
        "world: 1 simulated second (1000 steps, balls in flight)",
        |b| {
            b.iter(|| {
                let t = world.t_ns();
                world.advance_to(t + 1_000_000_000);
                world.drain_events().len()
            })
        },
    );
}

fn seconds_of(figure: &Arc<Figure>, camera: bool, seconds: u64) -> u64 {
    let mut config = WorldConfig::new(figure, 1, Profile::Novice);
    config.first_throw_s = 0.3;
    let sensing = if camera {
        Sensing::camera(
            &repo().join("shows/perception.yaml"),
            skyshow::perception::CameraModel::load(&repo().join("shows/camera.yaml")).unwrap(),
            vec!["red".into()],
        )
        .unwrap()
    } else {
        Sensing::TruthOnly
    };
    let mut hold = HoldPose(figure.pose("ready").unwrap().clone());
    let (report, _) = run_in_sim(
        figure,
        config,
        sensing,
        &mut hold,
        30 * seconds,
        None,
        StopFlag::new(),
    )
    .unwrap();
    report.ticks
}

fn pipeline_one_second(c: &mut Criterion) {
    let figure = sky();
    c.bench_function("pipeline: 1 simulated second, ground truth only", |b| {
        b.iter(|| seconds_of(&figure, false, 1))
    });
    let mut group = c.benchmark_group("pipeline with camera");
    group.sample_size(10);
    // Ten seconds, so that setting the camera up (ray-casting the static
    // background once) is a small part.
    group.bench_function(
        "10 simulated seconds, rendering + ball pipeline on 300 frames",
        |b| b.iter(|| seconds_of(&figure, true, 10)),
    );
    group.finish();
}

criterion_group!(benches, world_one_second, pipeline_one_second);
criterion_main!(benches);
