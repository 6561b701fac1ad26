//! What recording costs the loop, and how fast the writer is.
//!
//! `cargo bench --bench record`: per tick, on the loop's thread, the
//! records of one tick handed to the recorder (the tick with one frame and
//! one ball, the desired and the safe pose), 3000 ticks 1 ms apart; and the writer thread's speed: a 30 Hz minute of ticks
//! handed over at 10 ticks a millisecond, written to a take and closed.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;

use skyshow::envelope::Envelope;
use skyshow::figure::Figure;
use skyshow::output::FigureOutput;
use skyshow::perception::BallDetection;
use skyshow::perception::observation::Observation;
use skyshow::record::{RecordConfig, Recorder};
use skyshow::runtime::TickInput;
use skyshow::show::runtime::ShowView;

fn figure() -> Arc<Figure> {
    Arc::new(Figure::load(Path::new("shows/figures/sky.yaml")).expect("the shipped figure"))
}

fn recorder(figure: &Arc<Figure>, path: &Path) -> Recorder {
    Recorder::start(RecordConfig {
        path: Some(path.to_path_buf()),
        live: None,
        allow_origins: Vec::new(),
        figure: figure.clone(),
        camera_to_world: nalgebra::Isometry3::identity(),
        metadata: [("seed".to_string(), "1".to_string())].into(),
        attachments: Vec::new(),
        frames: false,
    })
    .expect("a take in the temp folder")
}

fn observation(k: u64) -> Observation {
    let mut o = Observation::new(k * 33_333_333, k * 33_333_333 + 33_000_000, None);
    o.balls.push(BallDetection {
        color: "red".into(),
        pos_m: Vector3::new(1.5, 0.1, 1.8),
        u_px: 320.0,
        v_px: 200.0,
        radius_px: 8.0,
        depth_pixels: 120,
    });
    o.head_m = Some(Vector3::new(2.5, 0.0, 1.22));
    o
}

fn view() -> ShowView {
    ShowView {
        state: "catch".into(),
        ball_m: Some(Vector3::new(1.5, 0.1, 1.8)),
        catch: None,
        plane_z_m: 1.73,
        hand_target_m: Some(Vector3::new(0.4, 0.2, 1.73)),
        guest_m: Some(Vector3::new(2.5, 0.0, 1.22)),
    }
}

fn percentile(sorted: &[u64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize] as f64 * 1e-3
}

fn costs(_c: &mut Criterion) {
    let figure = figure();
    let dir = tempfile::tempdir().unwrap();
    let envelope = Envelope::new(figure.clone(), &figure.rest_pose());
    let safe = envelope.current();
    let desired = figure.rest_pose();
    let obs = [observation(1)];
    let view = view();
    let input = |k: u64| TickInput {
        tick: k,
        t_ns: k * 33_333_333,
        late_ns: 0,
        clock_start_ns: 0,
        new: &obs,
        commanded: &safe,
    };
    // The loop's side: 3000 ticks handed over 1 ms apart (33 times the
    // loop's rate, so the writer is busy), each timed.
    let mut rec = recorder(&figure, &dir.path().join("bench.mcap"));
    let mut out = rec.output();
    let mut spent_ns = Vec::new();
    for k in 0..3000u64 {
        let i = input(k);
        let t0 = Instant::now();
        rec.tick(&i, &view, &desired);
        out.send(i.t_ns, &safe).unwrap();
        spent_ns.push(t0.elapsed().as_nanos() as u64);
        std::thread::sleep(Duration::from_millis(1));
    }
    let summary = rec.finish(Duration::from_secs(60));
    spent_ns.sort_unstable();
    eprintln!(
        "loop side: one tick recorded: median {:.1} us, p99 {:.1} us, max {:.1} us ({} ticks, {} records dropped by a full queue)",
        percentile(&spent_ns, 0.5),
        percentile(&spent_ns, 0.99),
        percentile(&spent_ns, 1.0),
        spent_ns.len(),
        summary.dropped
    );

    // The writer: a minute of ticks (1800) handed over at once, then closed.
    let started = Instant::now();
    let path = dir.path().join("minute.mcap");
    let mut rec = recorder(&figure, &path);
    let mut out = rec.output();
    let mut handed = 0;
    for k in 0..1800u64 {
        let i = input(k);
        rec.tick(&i, &view, &desired);
        out.send(i.t_ns, &safe).unwrap();
        handed += 1;
        // 10 ticks a millisecond (333 times the loop's rate): the writer
        // keeps up with that if nothing is dropped.
        if k % 10 == 9 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    let summary = rec.finish(Duration::from_secs(60));
    eprintln!(
        "writer: {handed} ticks (a minute at 30 Hz) written and closed in {:.3} s, {} messages, {:.2} MB, {} dropped",
        started.elapsed().as_secs_f64(),
        summary.messages,
        summary.bytes as f64 / 1e6,
        summary.dropped
    );
}

criterion_group!(benches, costs);
criterion_main!(benches);
