//! The prediction stage: re-initialisation between throws, missing
//! detections, outliers, a tilted camera, and `skyshow predict`.

use nalgebra::{Rotation3, Unit, Vector3};

use skyshow::prediction::calibrate::estimate_gravity;
use skyshow::prediction::{
    BallisticConfig, EstimatorKind, ThrowEvent, ThrowTracker, TrackerConfig, TrackerOutput,
};
use skyshow::rng::RandomStream;
use skyshow::sim::ball::{BallParams, BallState, fly_to_height, rk4_step};
use skyshow::sim::thrower::solve_release;

const PLANE_Z_M: f64 = 1.7;

/// A throw from the thrower's hand to `to` in `flight_s`, sampled at 30 Hz
/// from `t0_s`, with 6 mm of noise; and its true crossing (t, x, y).
struct Throw {
    samples: Vec<(f64, Vector3<f64>)>,
    t_cross_s: f64,
    cross_m: Vector3<f64>,
}

fn throw(t0_s: f64, to: Vector3<f64>, flight_s: f64, rng: &mut RandomStream) -> Throw {
    let params = BallParams::default();
    let from = Vector3::new(2.25, 0.18, 1.42);
    let start = BallState {
        pos_m: from,
        vel_mps: solve_release(&params, &from, &to, flight_s),
    };
    let c = fly_to_height(&params, &start, PLANE_Z_M, 0.0005, 3.0).unwrap();
    let mut s = start;
    let mut samples = Vec::new();
    let mut t = 0.0;
    while t < c.t_s + 0.25 {
        let noise = Vector3::new(
            rng.gaussian(0.0, 0.006),
            rng.gaussian(0.0, 0.006),
            rng.gaussian(0.0, 0.006),
        );
        samples.push((t0_s + t, s.pos_m + noise));
        for _ in 0..33 {
            s = rk4_step(&params, &s, 0.001);
        }
        s = rk4_step(&params, &s, 1.0 / 30.0 - 0.033);
        t += 1.0 / 30.0;
    }
    Throw {
        samples,
        t_cross_s: t0_s + c.t_s,
        cross_m: c.pos_m,
    }
}

fn tracker(kind: EstimatorKind, cfg: BallisticConfig) -> ThrowTracker {
    ThrowTracker::new(TrackerConfig::new(PLANE_Z_M), kind.build(cfg))
}

/// The prediction in force `before_s` ahead of the crossing.
fn prediction_before(
    outs: &[(f64, TrackerOutput)],
    t_cross_s: f64,
    before_s: f64,
) -> skyshow::prediction::CatchPrediction {
    outs.iter()
        .rev()
        .filter(|(t, o)| *t <= t_cross_s - before_s && o.active)
        .find_map(|(_, o)| o.prediction)
        .expect("a prediction in time")
}

fn point_error_m(p: &skyshow::prediction::CatchPrediction, truth: &Vector3<f64>) -> f64 {
    ((p.x_m - truth.x).powi(2) + (p.y_m - truth.y).powi(2)).sqrt()
}

#[test]
fn each_throw_starts_a_fresh_filter() {
    let mut rng = RandomStream::new(1, "reinit");
    let a = throw(1.0, Vector3::new(0.45, 0.1, PLANE_Z_M), 0.6, &mut rng);
    let b = throw(4.0, Vector3::new(0.60, 0.45, PLANE_Z_M), 0.85, &mut rng);
    for kind in [EstimatorKind::Paper, EstimatorKind::Skyshow] {
        let mut t = tracker(kind, BallisticConfig::default());
        let mut outs = Vec::new();
        let mut started = Vec::new();
        for &(ts, z) in a.samples.iter().chain(&b.samples) {
            let o = t.step(ts, Some(z));
            if let Some(ThrowEvent::Started { throw }) = o.event {
                started.push((throw, ts));
            }
            outs.push((ts, o));
        }
        assert_eq!(
            started.iter().map(|s| s.0).collect::<Vec<_>>(),
            [1, 2],
            "{kind}: {started:?}"
        );
        assert!(
            started[1].1 >= 4.0,
            "{kind}: the second throw starts with its own ball"
        );
        let p = prediction_before(&outs, b.t_cross_s, 0.1);
        assert!(
            point_error_m(&p, &b.cross_m) < 0.03,
            "{kind}: {p:?} vs {:?}",
            b.cross_m
        );
    }
}

#[test]
fn missing_detections_leave_the_prediction_on_track() {
    let mut rng = RandomStream::new(2, "gaps");
    let a = throw(1.0, Vector3::new(0.5, 0.3, PLANE_Z_M), 0.75, &mut rng);
    let mut t = tracker(EstimatorKind::Skyshow, BallisticConfig::default());
    let mut outs = Vec::new();
    for (k, &(ts, z)) in a.samples.iter().enumerate() {
        // Every third frame lost, and four in a row mid-flight.
        let seen = k % 3 != 2 && !(9..13).contains(&k);
        outs.push((ts, t.step(ts, seen.then_some(z))));
    }
    let p = prediction_before(&outs, a.t_cross_s, 0.1);
    assert!(
        point_error_m(&p, &a.cross_m) < 0.02,
        "{p:?} vs {:?}",
        a.cross_m
    );
    assert!((p.t_catch_s - a.t_cross_s).abs() < 0.01);
}

#[test]
fn outliers_are_gated_out() {
    let mut rng = RandomStream::new(3, "outliers");
    let a = throw(1.0, Vector3::new(0.45, 0.25, PLANE_Z_M), 0.7, &mut rng);
    let mut errors = Vec::new();
    for kind in [EstimatorKind::Paper, EstimatorKind::Skyshow] {
        let mut t = tracker(kind, BallisticConfig::default());
        let mut outs = Vec::new();
        for (k, &(ts, z)) in a.samples.iter().enumerate() {
            // Two wrong detections (say, a red shirt) 40 cm off.
            let z = if k == 8 || k == 12 {
                z + Vector3::new(0.0, 0.4, -0.2)
            } else {
                z
            };
            outs.push((ts, t.step(ts, Some(z))));
        }
        let p = prediction_before(&outs, a.t_cross_s, 0.2);
        errors.push(point_error_m(&p, &a.cross_m));
    }
    assert!(errors[1] < 0.02, "skyshow off by {} m", errors[1]);
    assert!(
        errors[1] < errors[0],
        "gating should beat the paper's filter: {errors:?}"
    );
}

#[test]
fn a_tilted_camera_is_handled_by_calibrated_gravity() {
    // The camera's world frame is tilted 8 degrees from gravity: every
    // measurement and the catching plane live in that frame.
    let tilt = Rotation3::from_axis_angle(
        &Unit::new_normalize(Vector3::new(1.0, 1.0, 0.0)),
        8f64.to_radians(),
    );
    let mut rng = RandomStream::new(4, "tilt");
    let tilted = |th: Throw| -> Vec<(f64, Vector3<f64>)> {
        th.samples
            .iter()
            .map(|&(t, z)| (t, tilt.inverse() * z))
            .collect()
    };
    // Calibration: ten recorded throws.
    let calibration: Vec<_> = (0..10)
        .map(|i| {
            let th = throw(
                0.0,
                Vector3::new(0.3 + 0.05 * i as f64, 0.1 + 0.03 * i as f64, PLANE_Z_M),
                0.6 + 0.03 * i as f64,
                &mut rng,
            );
            tilted(th)
        })
        .collect();
    let fit = estimate_gravity(&calibration, BallParams::default().drag_k_per_m()).unwrap();
    let g_true = tilt.inverse() * Vector3::new(0.0, 0.0, -9.81);
    assert!(fit.gravity_mps2.angle(&g_true).to_degrees() < 0.5);

    // Throws seen through the tilted camera, predicted on a plane of the
    // tilted frame: with calibrated gravity, and with the untilted default.
    let plane_z = 1.55;
    let mut calibrated = Vec::new();
    let mut naive = Vec::new();
    for i in 0..8 {
        let to = Vector3::new(0.35 + 0.04 * i as f64, 0.15 + 0.03 * i as f64, PLANE_Z_M);
        let flight = 0.6 + 0.04 * i as f64;
        let samples = tilted(throw(1.0, to, flight, &mut rng));
        // The noise-free flight's crossing of the tilted plane.
        let params = BallParams {
            gravity_mps2: g_true,
            ..BallParams::default()
        };
        let from = Vector3::new(2.25, 0.18, 1.42);
        let v = solve_release(&BallParams::default(), &from, &to, flight);
        let start = BallState {
            pos_m: tilt.inverse() * from,
            vel_mps: tilt.inverse() * v,
        };
        let truth = fly_to_height(&params, &start, plane_z, 0.0005, 3.0).unwrap();
        let run = |g: Vector3<f64>, plain: bool| {
            let cfg = BallisticConfig {
                gravity_mps2: g,
                ..BallisticConfig::default()
            };
            let cfg = if plain { cfg.plain() } else { cfg };
            let mut t = ThrowTracker::new(
                TrackerConfig {
                    toward_figure: tilt.inverse() * -Vector3::x(),
                    ..TrackerConfig::new(plane_z)
                },
                EstimatorKind::Skyshow.build(cfg),
            );
            let outs: Vec<_> = samples
                .iter()
                .map(|&(ts, z)| (ts, t.step(ts, Some(z))))
                .collect();
            let p = prediction_before(&outs, 1.0 + truth.t_s, 0.2);
            point_error_m(&p, &truth.pos_m)
        };
        calibrated.push(run(fit.gravity_mps2, false));
        // The plain filter (nothing learnt, no residual acceleration) told
        // the untilted default.
        naive.push(run(Vector3::new(0.0, 0.0, -9.81), true));
    }
    calibrated.sort_by(f64::total_cmp);
    naive.sort_by(f64::total_cmp);
    let (c, n) = (calibrated[4], naive[4]);
    assert!(c < 0.02, "calibrated gravity: median error {c} m");
    assert!(
        n > 2.0 * c,
        "assuming untilted gravity should be worse: {n} vs {c} m"
    );
}

mod cli {
    use std::process::Command;

    fn predict(csv: &str, extra: &[&str]) -> std::process::Output {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("meas.csv");
        std::fs::write(&path, csv).unwrap();
        Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .arg("predict")
            .arg(&path)
            .args(["--plane-z-m", "1.7"])
            .args(extra)
            .output()
            .unwrap()
    }

    #[test]
    fn predict_prints_a_line_per_row_and_treats_nan_as_no_detection() {
        let mut csv = String::from("t_s,x_m,y_m,z_m\n");
        csv += "0.000,,,\n";
        // A throw toward the figure at 30 Hz (no drag, no noise).
        for k in 0..22 {
            let t = k as f64 / 30.0;
            let (x, y, z) = (
                2.2 - 2.8 * t,
                0.2 + 0.05 * t,
                1.45 + 4.3 * t - 4.905 * t * t,
            );
            if k == 5 {
                csv += &format!("{:.4},nan,{y},{z}\n", t + 0.1);
            } else {
                csv += &format!("{:.4},{x},{y},{z}\n", t + 0.1);
            }
        }
        for kind in ["paper", "skyshow"] {
            let out = predict(&csv, &["--estimator", kind]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let rows: Vec<serde_json::Value> = String::from_utf8(out.stdout)
                .unwrap()
                .lines()
                .map(|l| serde_json::from_str(l).unwrap())
                .collect();
            assert_eq!(rows.len(), 23);
            assert!(rows[0].get("throw").is_none() && rows[0].get("t_catch_s").is_none());
            let with: Vec<_> = rows
                .iter()
                .filter(|r| r.get("t_catch_s").is_some())
                .collect();
            assert!(
                with.len() > 10,
                "{kind}: {} rows with a prediction",
                with.len()
            );
            assert_eq!(with[0]["throw"], 1);
            let last = with.last().unwrap();
            assert!(last["x_m"].is_f64() && last["y_m"].is_f64());
        }
    }

    /// Throws whose fall is half of gravity's (positions in units twice too
    /// large, say): what predict learns is said, with what looks wrong.
    #[test]
    fn predict_says_when_the_gravity_it_learnt_is_not_9_81_long() {
        let mut csv = String::from("t_s,x_m,y_m,z_m\n");
        for throw in 0..6 {
            let t0 = throw as f64 * 2.0;
            for k in 0..30 {
                let t = k as f64 / 30.0;
                let (x, z) = (2.3 - 3.0 * t, 1.4 + 3.0 * t - 0.5 * 4.9 * t * t);
                csv += &format!("{:.4},{x:.4},0.2,{z:.4}\n", t0 + t);
            }
            csv += &format!("{:.4},,,\n", t0 + 1.5);
        }
        let out = predict(&csv, &[]);
        assert!(out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("learnt from 6 throws"), "{err}");
        assert!(
            err.contains("gravity should be about 9.81 m/s^2 long, not 5."),
            "{err}"
        );
    }

    #[test]
    fn malformed_rows_give_their_line_number() {
        let out = predict("t_s,x_m,y_m,z_m\n0.0,1,2,3\n0.033,1,oops,3\n", &[]);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("line 3: y_m `oops` is not a number"), "{err}");
        let out = predict("t,x,y,z\n", &[]);
        assert!(
            String::from_utf8_lossy(&out.stderr)
                .contains("line 1: expected the header `t_s,x_m,y_m,z_m`")
        );
        let out = predict("t_s,x_m,y_m,z_m\n0.0,1,2\n", &[]);
        assert!(String::from_utf8_lossy(&out.stderr).contains("line 2: expected 4 fields"));
        let out = predict("t_s,x_m,y_m,z_m\n0.1,1,2,3\n0.05,1,2,3\n", &[]);
        assert!(
            String::from_utf8_lossy(&out.stderr)
                .contains("line 3: t_s: the time 0.05 s is not after the previous frame's (0.1 s)")
        );
    }
}

/// The tracker on flights from the simulator's ball model (moved here: the
/// engine's own tests do not use the simulator).
mod tracker {
    use nalgebra::Vector3;
    use skyshow::prediction::*;
    use skyshow::sim::ball::{BallParams, BallState, fly_to_height, rk4_step};

    /// Timed measurements of one flight.
    type Samples = Vec<(f64, Vector3<f64>)>;

    /// Measurements every 1/30 s of a throw, with `noise(k)` added, and the
    /// true crossing's time and place.
    fn throw_samples(
        params: &BallParams,
        noise: impl Fn(usize) -> Vector3<f64>,
    ) -> (Samples, f64, Vector3<f64>) {
        throw_samples_from(params, Vector3::new(2.25, 0.18, 1.42), 0.7, noise)
    }

    /// The same, released at `from` for a flight of `flight_s` to the hand.
    fn throw_samples_from(
        params: &BallParams,
        from: Vector3<f64>,
        flight_s: f64,
        noise: impl Fn(usize) -> Vector3<f64>,
    ) -> (Samples, f64, Vector3<f64>) {
        let to = Vector3::new(0.45, 0.28, 1.7);
        let start = BallState {
            pos_m: from,
            vel_mps: skyshow::sim::thrower::solve_release(params, &from, &to, flight_s),
        };
        let c = fly_to_height(params, &start, 1.7, 0.0005, 3.0).unwrap();
        let mut s = start;
        let mut out = Vec::new();
        let mut t = 0.0;
        let mut k = 0;
        while t < c.t_s + 0.3 {
            out.push((t + 1.0, s.pos_m + noise(k)));
            for _ in 0..33 {
                s = rk4_step(params, &s, 0.001);
            }
            s = rk4_step(params, &s, 1.0 / 30.0 - 0.033);
            t += 1.0 / 30.0;
            k += 1;
        }
        (out, c.t_s + 1.0, c.pos_m)
    }

    fn track(
        kind: EstimatorKind,
        samples: &[(f64, Vector3<f64>)],
        cfg: BallisticConfig,
    ) -> Vec<TrackerOutput> {
        let mut t = ThrowTracker::new(TrackerConfig::new(1.7), kind.build(cfg));
        samples.iter().map(|&(ts, z)| t.step(ts, Some(z))).collect()
    }

    #[test]
    fn the_tracker_follows_the_thrown_ball_among_balls_of_its_colour() {
        let params = BallParams::default();
        let (samples, _, _) = throw_samples(&params, |_| Vector3::zeros());
        let mut t = ThrowTracker::new(
            TrackerConfig::new(1.7),
            EstimatorKind::Skyshow.build(BallisticConfig::default()),
        );
        // One lying in the palm, one on the floor behind the thrower's
        // line of flight, and the throw.
        let palm = Vector3::new(0.5, 0.25, 1.75);
        let mut started = false;
        for &(ts, z) in &samples {
            // Waiting, the one toward the thrower; tracking, the one that
            // continues the flight, also once it is as near the figure as
            // the palm's ball (until the throw ends below the plane).
            let chosen = t.choose(ts, &[palm, z]);
            assert_eq!(chosen, Some(z), "at {ts} s, tracking: {started}");
            let active = t.step(ts, chosen).active;
            if started && !active {
                break;
            }
            started |= active;
        }
        assert!(started, "the throw was never tracked");
        assert_eq!(t.choose(0.0, &[]), None);
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(t.choose(0.0, &[nan, palm]), Some(palm));
    }

    #[test]
    fn without_noise_or_drag_both_estimators_find_the_closed_form_crossing() {
        let params = BallParams::default().without_drag();
        let (samples, t_true, p_true) = throw_samples(&params, |_| Vector3::zeros());
        for kind in [EstimatorKind::Paper, EstimatorKind::Skyshow] {
            let cfg = BallisticConfig {
                drag_k_per_m: 0.0,
                ..BallisticConfig::default()
            };
            let outs = track(kind, &samples, cfg);
            // The last prediction made before the freeze.
            let p = outs
                .iter()
                .filter_map(|o| o.prediction)
                .find(|p| p.frozen)
                .unwrap();
            assert!(
                (p.t_catch_s - t_true).abs() < 0.002,
                "{kind}: {} vs {t_true}",
                p.t_catch_s
            );
            assert!(
                (p.x_m - p_true.x).abs() < 0.003 && (p.y_m - p_true.y).abs() < 0.003,
                "{kind}: {p:?} vs {p_true:?}"
            );
        }
    }

    #[test]
    fn the_prediction_freezes_66_ms_before_the_catch() {
        let params = BallParams::default();
        let (samples, _, _) = throw_samples(&params, |k| {
            Vector3::new(0.0, 0.0, if k % 2 == 0 { 0.004 } else { -0.004 })
        });
        let outs = track(EstimatorKind::Skyshow, &samples, BallisticConfig::default());
        let first_frozen = outs
            .iter()
            .position(|o| o.prediction.is_some_and(|p| p.frozen))
            .unwrap();
        let frozen = outs[first_frozen].prediction.unwrap();
        let t_frozen = samples[first_frozen].0;
        assert!(frozen.t_catch_s - t_frozen < 0.066 && frozen.t_catch_s - t_frozen > 0.0);
        for o in &outs[first_frozen..] {
            if let Some(p) = o.prediction {
                assert_eq!(p, frozen, "a frozen prediction never changes");
            }
        }
    }

    #[test]
    fn a_slow_high_throw_from_a_near_guest_starts_a_throw() {
        // A seated guest 1.8 m away releases at x = 1.55 m; a 0.9 s flight
        // crosses toward the figure at about 1.2 m/s.
        let params = BallParams::default();
        let (samples, _, _) =
            throw_samples_from(&params, Vector3::new(1.55, 0.18, 1.12), 0.9, |_| {
                Vector3::zeros()
            });
        let outs = track(EstimatorKind::Skyshow, &samples, BallisticConfig::default());
        assert!(
            outs.iter()
                .any(|o| matches!(o.event, Some(ThrowEvent::Started { .. }))),
            "the throw was never started"
        );
        assert!(outs.iter().any(|o| o.prediction.is_some()));
    }

    /// The tracker after `samples`, then `gap_s` of frames with no ball.
    fn lost_after(samples: &[(f64, Vector3<f64>)], gap_s: f64) -> (Cues, Option<ThrowEvent>) {
        let mut t = ThrowTracker::new(
            TrackerConfig::new(1.7),
            EstimatorKind::Skyshow.build(BallisticConfig::default()),
        );
        let mut last = None;
        for &(ts, z) in samples {
            last = t.step(ts, Some(z)).event.or(last);
        }
        let t0 = samples.last().unwrap().0;
        let mut k = 1;
        while k as f64 / 30.0 <= gap_s {
            let o = t.step(t0 + k as f64 / 30.0, None);
            last = o.event.or(last);
            k += 1;
        }
        (t.step(t0 + gap_s + 0.04, None).cues, last)
    }

    #[test]
    fn a_ball_that_vanishes_in_flight_after_the_catch_time_is_lost_and_one_at_rest_is_not() {
        let params = BallParams::default();
        let (samples, t_catch, _) = throw_samples(&params, |_| Vector3::zeros());
        // Seen moving up to the catch time, then out of sight (flew past
        // the hand, out of the camera's view).
        let past: Vec<_> = samples
            .iter()
            .copied()
            .filter(|(t, _)| *t < t_catch)
            .collect();
        let (cues, event) = lost_after(&past, 0.4);
        assert!(cues.ball_lost, "{cues:?}");
        assert!(matches!(
            event,
            Some(ThrowEvent::Ended {
                reason: ThrowEnd::Lost,
                ..
            })
        ));
        // Seen until just before the catch time, then gone (before the catch:
        // nothing is known yet about a miss).
        let early: Vec<_> = samples
            .iter()
            .copied()
            .filter(|(t, _)| *t < t_catch - 0.15)
            .collect();
        assert!(!lost_after(&early, 0.4).0.ball_lost);
        // Lands in the palm and lies still, then is hidden by the fingers.
        let mut still: Vec<_> = samples
            .iter()
            .copied()
            .filter(|(t, _)| *t < t_catch)
            .collect();
        let at = still.last().unwrap().1;
        for k in 1..=6 {
            still.push((t_catch + k as f64 / 30.0, at));
        }
        assert!(!lost_after(&still, 0.4).0.ball_lost);
    }
}

#[test]
fn predict_says_why_it_found_no_throw_and_takes_the_figure_s_direction() {
    use std::process::Command;
    // A throw toward +x, from x = -3 m: not toward the figure as assumed.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("plus_x.csv");
    let mut text = String::from("t_s,x_m,y_m,z_m\n");
    for k in 0..40 {
        let t = f64::from(k) / 30.0;
        text += &format!(
            "{t},{},{},{}\n",
            -3.0 + 4.0 * t,
            0.1,
            1.2 + 3.0 * t - 4.905 * t * t
        );
    }
    std::fs::write(&csv, text).unwrap();
    let predict = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .arg("predict")
            .arg(&csv)
            .args(["--plane-z-m", "1.0"])
            .args(extra)
            .output()
            .unwrap()
    };
    // Told Sky's direction, it finds none and says why.
    let out = predict(&["--toward-figure", "-1,0"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no throw found: 40 rows with a ball"), "{err}");
    assert!(
        err.contains("direction -1.00,0.00; --toward-figure"),
        "{err}"
    );
    assert!(err.contains("try --toward-figure 1.00,0.00"), "{err}");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("t_catch_s"));
    // Not told, it finds none toward -x, takes the way the balls fly, says so.
    let out = predict(&[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no throw toward -1.00,0.00, but the balls move toward 1.00,0.00"),
        "{err}"
    );
    let inferred = String::from_utf8_lossy(&out.stdout).to_string();
    let out = predict(&["--toward-figure", "1,0", "--gravity-mps2", "0,0,-9.81"]);
    assert_eq!(inferred, String::from_utf8_lossy(&out.stdout));
    let rows = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let predicted: Vec<serde_json::Value> = rows
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|r| r["t_catch_s"].is_number())
        .collect();
    assert!(predicted.len() > 10, "{rows}");
    // No word of the direction (the default found the throw); only what it
    // learnt from the file.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("toward")
            && !err.contains("no throw")
            && err.contains("learnt from 1 throws"),
        "{err}"
    );
    // The crossing of z = 1.0 while falling: 3 t - 4.905 t^2 = -0.2.
    let t_cross = (3.0 + (9.0f64 + 4.0 * 4.905 * 0.2).sqrt()) / (2.0 * 4.905);
    let last = predicted.last().unwrap();
    assert!(
        (last["t_catch_s"].as_f64().unwrap() - t_cross).abs() < 0.02,
        "{last}"
    );
    assert!(
        (last["x_m"].as_f64().unwrap() - (-3.0 + 4.0 * t_cross)).abs() < 0.05,
        "{last}"
    );
}

/// The hard conditions (spin, a tilted measuring frame, 2 cm of noise along
/// the camera's rays and 2% outliers): the estimator learns gravity and the
/// noise without being told, and predicts better than the plain filter, even
/// the plain filter told gravity.
#[test]
fn the_estimator_learns_a_tilted_frame_and_the_noise_without_being_told() {
    use skyshow::lab::experiments::prediction::{PredictionSetup, SensorKind, run};
    use skyshow::sim::conditions::ConditionsName;
    let repo = crate::util::repo();
    let setup = PredictionSetup {
        figure: repo.join("shows/figures/sky.yaml"),
        perception: repo.join("shows/perception.yaml"),
        camera: repo.join("shows/camera.yaml"),
        throws: 80,
        seed: 3,
        profile: skyshow::sim::thrower::Profile::Novice,
        conditions: ConditionsName::Hard,
        sensor: SensorKind::Rays,
    };
    let r = run(&setup).expect("the experiment runs").report;
    let tilt = Vector3::from(r.gravity_mps2)
        .angle(&-Vector3::z())
        .to_degrees();
    assert!((tilt - 2.5).abs() < 1e-6, "the frame leans {tilt} degrees");
    assert!(r.learned.throws >= 60, "{:?}", r.learned);
    assert!(r.learned.gravity_error_deg < 0.5, "{:?}", r.learned);
    let along = r.learned.sigma_along_m.unwrap();
    let across = r.learned.sigma_across_m.unwrap();
    assert!((along - 0.02).abs() < 0.004, "{along}");
    assert!((across - 0.006).abs() < 0.0015, "{across}");
    let e = &r.estimators;
    for (h, sky, plain, told) in [
        (
            "200 ms",
            &e.skyshow.at_200_ms,
            &e.plain.at_200_ms,
            &e.plain_told_gravity.at_200_ms,
        ),
        (
            "100 ms",
            &e.skyshow.at_100_ms,
            &e.plain.at_100_ms,
            &e.plain_told_gravity.at_100_ms,
        ),
    ] {
        assert_eq!(sky.no_prediction, 0, "{h}");
        let best_plain = told.point_error_cm.median.min(plain.point_error_cm.median);
        assert!(
            sky.point_error_cm.median < 0.8 * best_plain,
            "{h}: learning {:?}, told {:?}, plain {:?}",
            sky.point_error_cm,
            told.point_error_cm,
            plain.point_error_cm
        );
    }
}

/// The hard conditions are seeded like the kind ones: the same seed gives
/// the same throws, measurements and predictions.
#[test]
fn the_hard_conditions_give_the_same_run_for_the_same_seed() {
    use skyshow::lab::experiments::prediction::{PredictionSetup, SensorKind, run};
    use skyshow::sim::conditions::ConditionsName;
    let repo = crate::util::repo();
    let setup = |seed| PredictionSetup {
        figure: repo.join("shows/figures/sky.yaml"),
        perception: repo.join("shows/perception.yaml"),
        camera: repo.join("shows/camera.yaml"),
        throws: 12,
        seed,
        profile: skyshow::sim::thrower::Profile::Novice,
        conditions: ConditionsName::Hard,
        sensor: SensorKind::Rays,
    };
    let a = run(&setup(5)).unwrap();
    let b = run(&setup(5)).unwrap();
    let c = run(&setup(6)).unwrap();
    assert_eq!(a.measurements, b.measurements);
    assert_eq!(a.report.learned, b.report.learned);
    assert_eq!(
        a.report.estimators.skyshow.at_200_ms,
        b.report.estimators.skyshow.at_200_ms
    );
    assert_ne!(a.measurements, c.measurements, "another seed, other throws");
}

/// A stand-in estimator whose crossing is whatever the test says.
struct Scripted {
    t_catch_s: std::sync::Arc<std::sync::Mutex<f64>>,
}

impl skyshow::prediction::Estimator for Scripted {
    fn reset(&mut self) {}
    fn update(&mut self, _: f64, _: Vector3<f64>) -> skyshow::prediction::Update {
        skyshow::prediction::Update::Accepted
    }
    fn ready(&self) -> bool {
        true
    }
    fn state_at(&self, _: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        None
    }
    fn crossing(&self, _: f64) -> Option<(f64, Vector3<f64>)> {
        Some((
            *self.t_catch_s.lock().unwrap(),
            Vector3::new(0.45, 0.28, PLANE_Z_M),
        ))
    }
    fn name(&self) -> &'static str {
        "scripted"
    }
}

#[test]
fn a_crossing_time_that_still_moves_is_not_frozen() {
    let t_catch = std::sync::Arc::new(std::sync::Mutex::new(0.0));
    let mut tracker = ThrowTracker::new(
        TrackerConfig::new(PLANE_Z_M),
        Box::new(Scripted {
            t_catch_s: t_catch.clone(),
        }),
    );
    // A ball flying in from 2.3 m: near the catch point for the last frames.
    let at = |k: usize| {
        let t = k as f64 / 30.0;
        (
            t,
            Vector3::new(2.3 - 3.0 * t, 0.28, 1.4 + 2.0 * t - 4.9 * t * t),
        )
    };
    let mut frozen_at = None;
    for k in 0..20 {
        let (t, p) = at(k);
        // The estimate's crossing stays 40 ms ahead of the clock: inside the
        // 66 ms, but a frame later each frame.
        *t_catch.lock().unwrap() = t + 0.04;
        if tracker
            .step(t, Some(p))
            .prediction
            .is_some_and(|p| p.frozen)
        {
            frozen_at = Some(k);
            break;
        }
    }
    assert_eq!(
        frozen_at, None,
        "a crossing 33 ms later each frame was frozen"
    );
    // Once it holds still, it freezes.
    let (t, p) = at(20);
    let settled = t + 0.06;
    *t_catch.lock().unwrap() = settled;
    assert!(!tracker.step(t, Some(p)).prediction.unwrap().frozen);
    let (t, p) = at(21);
    let o = tracker.step(t, Some(p));
    assert!(
        o.prediction
            .is_some_and(|p| p.frozen && p.t_catch_s == settled),
        "{:?}",
        o.prediction
    );
}

/// A ball caught and held: the hand's motion restarts the filter (three
/// rejections), and the flight before it is still what the estimator
/// learns from when the throw ends.
#[test]
fn a_caught_ball_still_teaches_the_estimator_its_flight() {
    use skyshow::prediction::{BallisticEkf, Estimator};
    let mut rng = RandomStream::new(9, "learn-caught");
    let th = throw(1.0, Vector3::new(0.45, 0.25, PLANE_Z_M), 0.7, &mut rng);
    let flight: Vec<_> = th
        .samples
        .iter()
        .filter(|(t, _)| *t <= th.t_cross_s)
        .copied()
        .collect();
    assert!(flight.len() >= 15, "{} samples", flight.len());
    let mut ekf = BallisticEkf::new(BallisticConfig::default());
    for &(t, z) in &flight {
        ekf.update(t, z);
    }
    // Then held still in the palm for eight frames.
    let (t_last, z_last) = *flight.last().unwrap();
    for k in 1..=8 {
        ekf.update(t_last + k as f64 / 30.0, z_last);
    }
    assert!(
        ekf.rejections >= 3,
        "the hand's stop should restart the filter"
    );
    ekf.end_throw();
    let learned = ekf.learned().unwrap();
    assert_eq!(learned.throws, 1, "{learned:?}");
    // One throw tells gravity to within a few tenths of a m/s^2.
    assert!((learned.gravity_mps2 - Vector3::new(0.0, 0.0, -9.81)).norm() < 0.3);
}
