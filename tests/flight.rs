//! Ball flight against closed forms, and the known effect of drag.

use nalgebra::Vector3;
use skyshow::sim::ball::{BallParams, BallState, fly_to_height, parabola, rk4_step};

#[test]
fn without_drag_the_flight_is_the_parabola_to_a_micrometre() {
    let params = BallParams::default().without_drag();
    let p0 = Vector3::new(2.25, 0.18, 1.42);
    let v0 = Vector3::new(-3.6, 0.1, 3.9);
    let mut s = BallState {
        pos_m: p0,
        vel_mps: v0,
    };
    for k in 1..=1000 {
        s = rk4_step(&params, &s, 0.001);
        let exact = parabola(&p0, &v0, &params.gravity_mps2, k as f64 * 0.001);
        assert!(
            (s.pos_m - exact.pos_m).norm() < 1e-6,
            "step {k}: {:?} vs {:?}",
            s.pos_m,
            exact.pos_m
        );
        assert!((s.vel_mps - exact.vel_mps).norm() < 1e-6);
    }
}

#[test]
fn drag_shortens_a_paper_throw_by_a_few_centimetres() {
    // A 2.5 m underhand throw with a 0.7 s flight (REFERENCE.md: 4-6 cm
    // short of the drag-free parabola over a full flight).
    let with = BallParams::default();
    let without = with.without_drag();
    let p0 = Vector3::new(2.25, 0.18, 1.42);
    let t = 0.7;
    let target = Vector3::new(0.45, 0.25, 1.7);
    let v0 = (target - p0 - without.gravity_mps2 * (0.5 * t * t)) / t;
    let start = BallState {
        pos_m: p0,
        vel_mps: v0,
    };
    let a = fly_to_height(&without, &start, 1.7, 0.001, 2.0).unwrap();
    let b = fly_to_height(&with, &start, 1.7, 0.001, 2.0).unwrap();
    assert!(
        (a.pos_m - target).norm() < 1e-3,
        "drag-free hits the target"
    );
    let short_m = (a.pos_m - b.pos_m).norm();
    assert!(
        (0.03..0.08).contains(&short_m),
        "drag moved the crossing by {short_m} m"
    );
    assert!(
        b.pos_m.x > a.pos_m.x,
        "with drag the ball falls short (it flies toward -x)"
    );
    // The deceleration at release is k |v|^2 along the flight.
    let decel = (with.accel(&v0) - with.gravity_mps2).norm();
    assert!((decel - with.drag_k_per_m() * v0.norm_squared()).abs() < 1e-12);
}
