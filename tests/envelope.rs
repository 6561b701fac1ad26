//! The safety envelope's promises, for arbitrary setpoint streams: inside
//! the position limits, under the velocity and acceleration limits, always
//! finite, and the simulated palm never faster than the figure's cap.

use proptest::prelude::*;

use skyshow::envelope::Envelope;
use skyshow::figure::Pose;
use skyshow::sim::hydraulics::ServoBank;

use crate::util::sky;

/// Any value a buggy script or sensor could produce.
fn wild_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -4.0f64..4.0,
        1 => -1e6f64..1e6,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

fn stream(dof: usize, ticks: usize) -> impl Strategy<Value = Vec<Vec<f64>>> {
    // Each tick either holds the last request or jumps anywhere: steps and
    // holds are what animations and IK targets look like.
    prop::collection::vec(
        prop_oneof![1 => Just(None), 2 => prop::collection::vec(wild_value(), dof).prop_map(Some)],
        ticks,
    )
    .prop_map(move |ticks| {
        let mut last = vec![0.0; dof];
        ticks
            .into_iter()
            .map(|t| {
                if let Some(v) = t {
                    last = v;
                }
                last.clone()
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_streams_never_leave_the_envelope(stream in stream(39, 120)) {
        let f = sky();
        let dt = f.control_period_s();
        let mut env = Envelope::new(f.clone(), &f.rest_pose());
        let mut last = f.rest_pose().rad;
        let mut last_v = vec![0.0; f.dof()];
        for desired in stream {
            let out = env.apply(&Pose { rad: desired });
            for (i, j) in f.joints.iter().enumerate() {
                let q = out.pose().rad[i];
                prop_assert!(q.is_finite());
                prop_assert!(q >= j.min_rad && q <= j.max_rad, "{} at {q}", j.name);
                let v = (q - last[i]) / dt;
                prop_assert!(v.abs() <= j.max_velocity_rad_s * (1.0 + 1e-9), "{} at {v} rad/s", j.name);
                let a = (v - last_v[i]) / dt;
                prop_assert!(a.abs() <= j.max_accel_rad_s2 * (1.0 + 1e-6) + 1e-6, "{} at {a} rad/s^2", j.name);
                last[i] = q;
                last_v[i] = v;
            }
        }
    }

    #[test]
    fn the_simulated_palm_never_exceeds_the_speed_cap(stream in stream(39, 90), cap_mps in prop_oneof![Just(1.5), Just(2.5), Just(4.0)]) {
        // The shipped cap (4 m/s) rarely binds on random streams (they peak
        // near 3 m/s), so lower caps are tried too: the paper's 1.5 m/s.
        let mut f = (*sky()).clone();
        f.hand_speed_max_mps = cap_mps;
        let f = std::sync::Arc::new(f);
        let mut env = Envelope::new(f.clone(), &f.rest_pose());
        let mut servo = ServoBank::new(&f, &f.rest_pose());
        let mut peak_mps: f64 = 0.0;
        for desired in stream {
            servo.command(env.apply(&Pose { rad: desired }).pose());
            for _ in 0..33 {
                servo.step(0.001);
                let v = f.left_arm.palm_velocity(&servo.positions(), &servo.velocities());
                peak_mps = peak_mps.max(v.norm());
            }
        }
        prop_assert!(peak_mps <= f.hand_speed_max_mps, "palm at {peak_mps} m/s");
    }
}

#[test]
fn a_wild_stream_is_counted() {
    let f = sky();
    let mut env = Envelope::new(f.clone(), &f.rest_pose());
    let mut p = f.rest_pose();
    p.rad[0] = f64::NAN;
    p.rad[1] = 100.0;
    env.apply(&p);
    let c = env.counts();
    assert_eq!(c.non_finite[0], 1);
    assert_eq!(c.position[1], 1);
    assert!(c.total() >= 2);
}
