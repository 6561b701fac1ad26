//! The cost of one estimator update and one crossing prediction.
//!
//! `cargo bench --bench prediction`: each estimator warmed up on half a
//! throw, then one `update` with the next measurement, and one `crossing`
//! (solving, or for skyshow's filter integrating, to the catching plane).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;

use skyshow::prediction::{BallisticConfig, Estimator, EstimatorKind};

fn sample(k: usize) -> (f64, Vector3<f64>) {
    let t = k as f64 / 30.0;
    (
        t,
        Vector3::new(
            2.2 - 2.8 * t,
            0.2 + 0.05 * t,
            1.45 + 4.3 * t - 4.905 * t * t,
        ),
    )
}

fn warmed(kind: EstimatorKind) -> Box<dyn Estimator> {
    let mut e = kind.build(BallisticConfig {
        camera_m: Some(Vector3::new(1.3, 2.75, 1.95)),
        ..BallisticConfig::default()
    });
    for k in 0..10 {
        let (t, z) = sample(k);
        e.update(t, z);
    }
    e
}

fn costs(c: &mut Criterion) {
    for kind in [EstimatorKind::Paper, EstimatorKind::Skyshow] {
        c.bench_function(&format!("{kind}: one update"), |b| {
            b.iter_batched(
                || warmed(kind),
                |mut e| {
                    let (t, z) = sample(10);
                    e.update(t, z)
                },
                criterion::BatchSize::SmallInput,
            )
        });
        let e = warmed(kind);
        c.bench_function(&format!("{kind}: crossing of the catching plane"), |b| {
            b.iter(|| e.crossing(1.7))
        });
    }
}

criterion_group!(benches, costs);
criterion_main!(benches);
