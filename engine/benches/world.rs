//! How much faster than real time the simulated world runs.
//!
//! `cargo bench --bench world`: one simulated second of the world alone
//! (1000 physics steps with a throw in flight), and one simulated second of
//! the whole lockstep pipeline (world thread, camera observations, the 30 Hz
//! loop, envelope and output). Real-time factor = 1 s / the time shown.

use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};

use skyshow::envelope::Envelope;
use skyshow::figure::Figure;
use skyshow::output::{SimOutput, Tee};
use skyshow::runtime::{Clock, ControlLoop, HoldPose, LoopConfig, SimClock, SimSensors, StopFlag};
use skyshow::sim::driver::{self, CameraTiming};
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

fn sky() -> Arc<Figure> {
    Arc::new(
        Figure::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/figures/sky.yaml"))
            .unwrap(),
    )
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

fn pipeline_one_second(c: &mut Criterion) {
    let figure = sky();
    c.bench_function(
        "pipeline: 1 simulated second (world thread + 30 Hz loop)",
        |b| {
            b.iter(|| {
                let mut config = WorldConfig::new(&figure, 1, Profile::Novice);
                config.first_throw_s = 0.3;
                let world = World::new(figure.clone(), config);
                let clock: Arc<dyn Clock> = Arc::new(SimClock::new());
                let sim = driver::spawn(world, clock.clone(), CameraTiming::default());
                let mut output = Tee(vec![Box::new(SimOutput::new(sim.cmds.clone()))]);
                let mut sensors = SimSensors {
                    cmds: sim.cmds.clone(),
                    rx: sim.sensors.clone(),
                };
                let mut hold = HoldPose(figure.pose("ready").unwrap().clone());
                let report = ControlLoop {
                    clock,
                    figure: figure.clone(),
                    sensors: &mut sensors,
                    controller: &mut hold,
                    envelope: Envelope::new(figure.clone(), &figure.rest_pose()),
                    output: &mut output,
                    stop: StopFlag::new(),
                    config: LoopConfig {
                        max_ticks: Some(30),
                        ..LoopConfig::default()
                    },
                }
                .run()
                .unwrap();
                drop(sensors);
                sim.stop();
                report.ticks
            })
        },
    );
}

criterion_group!(benches, world_one_second, pipeline_one_second);
criterion_main!(benches);
