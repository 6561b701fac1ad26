//! The ball pipeline on rendered frames: accuracy, colour switching,
//! occlusion, clutter and bad input.

use std::path::Path;
use std::sync::Arc;

use nalgebra::Vector3;

use skyshow::figure::Figure;
use skyshow::perception::head::{DEFAULT_CASCADE, HeadDetector};
use skyshow::perception::{BallDetector, PerceptionConfig, RgbdFrame};
use skyshow::sim::camera::SimCamera;
use skyshow::sim::guest::Guest;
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

fn colors(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn camera(f: &Arc<Figure>) -> SimCamera {
    SimCamera::new(crate::util::camera(), f, &Guest::new(1, 2.5), 1)
}

fn detector() -> BallDetector {
    BallDetector::new(config(), crate::util::camera()).unwrap()
}

/// A detector that has seen the room once without balls, as a camera does
/// before the first throw: its background model knows the room, and a
/// ball is what stands in front of it. The room is filmed by a camera of
/// its own (the same place, other noise), so `cam`'s noise is the test's.
fn primed(cam: &mut SimCamera, f: &Arc<Figure>) -> BallDetector {
    primed_in(cam, f, &skyshow::sim::conditions::Conditions::kind())
}

/// A detector that has seen the room with a red ball-sized ornament at
/// `ornament_m` in it three times (its own camera, as in [`primed`]): the
/// ornament is part of the room.
fn primed_with_ornament(
    cam: &SimCamera,
    f: &Arc<Figure>,
    ornament_m: Vector3<f64>,
) -> BallDetector {
    let mut det = detector();
    let mut before = SimCamera::new(cam.model.clone(), f, &Guest::new(1, 2.5), 99);
    let room = before.render(&scene(f, &[("red", ornament_m)]), f).frame;
    for _ in 0..3 {
        det.detect(&room, &colors(&["red"])).unwrap();
    }
    det
}

/// [`primed`] in a room under `conditions` (the thrower's shirt).
fn primed_in(
    cam: &mut SimCamera,
    f: &Arc<Figure>,
    conditions: &skyshow::sim::conditions::Conditions,
) -> BallDetector {
    let mut det = detector();
    let mut before = SimCamera::new_in(cam.model.clone(), f, &Guest::new(1, 2.5), 99, conditions);
    let frame = before.render(&scene(f, &[]), f).frame;
    det.detect(&frame, &colors(&["red"])).unwrap();
    det
}

#[test]
fn balls_two_to_three_metres_away_are_found_to_a_centimetre() {
    let f = sky();
    let mut cam = camera(&f);
    let model = crate::util::camera();
    let mut errors = Vec::new();
    // Points along a throw's path, each colour, fresh noise every frame; the
    // camera saw the room before the throw.
    for color in ["red", "green", "yellow"] {
        let mut det = primed(&mut cam, &f);
        for k in 0..30 {
            // From the release to 15 cm short of the figure's hand.
            let s = 0.9 * k as f64 / 29.0;
            let p = Vector3::new(
                2.2 - 1.7 * s,
                0.18 + 0.1 * s,
                1.45 + 1.6 * s * (1.0 - s) + 0.25 * s,
            );
            let z = model.project(&p).unwrap().2;
            assert!((2.0..=3.2).contains(&z), "{p:?} is {z} m away");
            let frame = cam.render(&scene(&f, &[(color, p)]), &f).frame;
            let found = det.detect(&frame, &colors(&[color])).unwrap();
            assert_eq!(found.len(), 1, "{color} ball at {p:?} not found");
            errors.push((found[0].pos_m - p).norm());
        }
    }
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    let worst = errors[errors.len() - 1];
    assert!(median <= 0.015, "median error {median} m");
    assert!(worst <= 0.05, "worst error {worst} m");
}

#[test]
fn only_the_active_colour_is_seen_and_switching_is_immediate() {
    let f = sky();
    let mut cam = camera(&f);
    let red = Vector3::new(1.3, 0.2, 1.9);
    let green = Vector3::new(1.8, 0.1, 1.7);
    let mut det = primed(&mut cam, &f);
    let frame = cam
        .render(&scene(&f, &[("red", red), ("green", green)]), &f)
        .frame;
    let g = det.detect(&frame, &colors(&["green"])).unwrap();
    assert_eq!(g.len(), 1);
    assert_eq!(g[0].color, "green");
    assert!((g[0].pos_m - green).norm() < 0.03);
    let r = det.detect(&frame, &colors(&["red"])).unwrap();
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].color, "red");
    assert!((r[0].pos_m - red).norm() < 0.03);
    assert!(det.detect(&frame, &colors(&["yellow"])).unwrap().is_empty());
}

#[test]
fn a_ball_lying_in_view_does_not_hide_a_thrown_one_of_its_colour() {
    let f = sky();
    let mut cam = camera(&f);
    // The ball came to lie there after the camera started.
    let mut det = primed(&mut cam, &f);
    let red = colors(&["red"]);
    let lying = Vector3::new(1.2, 0.45, 1.3);
    for _ in 0..20 {
        let frame = cam.render(&scene(&f, &[("red", lying)]), &f).frame;
        let found = det.detect(&frame, &red).unwrap();
        assert!(found.len() == 1 && (found[0].pos_m - lying).norm() < 0.05);
    }
    // A throw of the same colour: one ball per colour is reported, and it
    // must soon be the flying one.
    let mut on_flying = Vec::new();
    for k in 0..15 {
        let s = k as f64 / 20.0;
        let flying = Vector3::new(2.2 - 1.2 * s, 0.18, 1.45 + 0.8 * s * (1.0 - s));
        let frame = cam
            .render(&scene(&f, &[("red", lying), ("red", flying)]), &f)
            .frame;
        let found = det.detect(&frame, &red).unwrap();
        on_flying.push(
            found
                .first()
                .is_some_and(|d| (d.pos_m - flying).norm() < 0.05),
        );
    }
    let first = on_flying
        .iter()
        .position(|&b| b)
        .expect("the thrown ball is never reported");
    assert!(first <= 5, "found after {first} frames: {on_flying:?}");
    assert!(
        on_flying[first..].iter().all(|&b| b),
        "lost the thrown ball again: {on_flying:?}"
    );
}

/// A ball flying past a ball-sized thing of its colour that was there
/// from the start (a red ornament on a shelf, a stripe of a sweater on a
/// chair) and then lost from view (caught, hidden) never hands its track
/// to the thing: farther from the prediction than the ball can be, a
/// candidate is a new sighting and must stand in front of the room.
#[test]
fn a_track_never_jumps_onto_a_thing_of_its_colour_that_was_there_all_along() {
    let f = sky();
    let mut cam = camera(&f);
    let red = colors(&["red"]);
    let ornament = Vector3::new(1.25, 0.0, 1.4);
    // The room with the ornament in it, as the camera first saw it.
    let mut det = primed_with_ornament(&cam, &f, ornament);
    // A ball at 3 m/s, 20 cm above the ornament, gone once it is over it;
    // then a second of frames with the ornament alone.
    let mut flying_found = 0;
    let mut on_ornament = Vec::new();
    for k in 0..40 {
        let x_m = 1.85 - 0.1 * k as f64;
        let mut balls = vec![("red", ornament)];
        let flying = Vector3::new(x_m, 0.0, 1.6);
        if x_m > ornament.x {
            balls.push(("red", flying));
        }
        let frame = cam.render(&scene(&f, &balls), &f).frame;
        for d in det.detect(&frame, &red).unwrap() {
            if (d.pos_m - flying).norm() < 0.05 && x_m > ornament.x {
                flying_found += 1;
            }
            if (d.pos_m - ornament).norm() < 0.1 {
                on_ornament.push(k);
            }
        }
    }
    assert!(
        flying_found >= 5,
        "the flying ball was found in {flying_found} of its 6 frames"
    );
    assert!(
        on_ornament.is_empty(),
        "the ornament was reported on frames {on_ornament:?}"
    );
}

/// A track never comes to rest on a thing of its colour that was there all
/// along: not where its ball left the image (at the bottom, past a red
/// thing lying there), nor where its ball vanished beside one inside the
/// image (hidden): flush with the room for half a second, it must stand in
/// front of it again. Before, such a track stayed on the thing for good.
#[test]
fn a_track_never_comes_to_rest_on_a_thing_of_its_colour_where_its_ball_left() {
    let f = sky();
    let model = crate::util::camera();
    let red = colors(&["red"]);
    let z_m = 2.5;
    let radius_px = model.fx * 0.035 / z_m;
    let bottom = f64::from(model.height) - 1.0;
    // (name, the ornament's pixel, the ball's start and motion a frame,
    // the frame it vanishes at if it does not fall out of the image)
    let cases = [
        (
            "left the image",
            (320.0, bottom - 1.8 * radius_px),
            (344.0, 300.0),
            (0.0, 12.0),
            None,
        ),
        (
            "vanished beside it",
            (320.0, 240.0),
            (200.0, 240.0),
            (12.0, 0.0),
            Some(8),
        ),
    ];
    for (case, (ou, ov), (u0, v0), (du, dv), vanish_at) in cases {
        let ornament = model.back_project(ou, ov, z_m);
        let mut cam = camera(&f);
        let mut det = primed_with_ornament(&cam, &f, ornament);
        let mut flying_found = 0;
        let mut on_ornament = Vec::new();
        for k in 0..60 {
            let (u, v) = (u0 + du * k as f64, v0 + dv * k as f64);
            let flying = model.back_project(u, v, z_m);
            let mut balls = vec![("red", ornament)];
            let in_view = v < bottom + radius_px && vanish_at.is_none_or(|at| k < at);
            if in_view {
                balls.push(("red", flying));
            }
            let frame = cam.render(&scene(&f, &balls), &f).frame;
            for d in det.detect(&frame, &red).unwrap() {
                if in_view && (d.pos_m - flying).norm() < 0.05 {
                    flying_found += 1;
                } else if (d.pos_m - ornament).norm() < 0.1 && !in_view {
                    on_ornament.push(k);
                }
            }
        }
        assert!(
            flying_found >= 5,
            "{case}: the ball was found in {flying_found} frames"
        );
        // Half a second's grace at most while the track is flush with it.
        assert!(
            on_ornament.len() <= 15 && on_ornament.last().is_none_or(|&k| k < 40),
            "{case}: the ornament was reported on frames {on_ornament:?}"
        );
    }
}

/// A thing of the ball's colour cut by the image's side cannot show that
/// it is round and of a ball's size (a stripe of a sleeve coming into
/// view): it is no new ball. Wholly inside, the same ball is one; and a
/// ball tracked toward the side is followed until it is half out of view.
#[test]
fn a_ball_cut_by_the_image_s_side_is_no_new_sighting_but_a_tracked_one_is_followed_out() {
    let f = sky();
    let mut cam = camera(&f);
    let model = crate::util::camera();
    let red = colors(&["red"]);
    let z_m = 2.5;
    // The ball's centre at pixel column u, on the image's middle row.
    let at = |u: f64| model.back_project(u, 240.0, z_m);
    let radius_px = model.fx * 0.035 / z_m;
    let edge_u = f64::from(model.width) - 1.0;
    for (u, found) in [
        (edge_u - 0.4 * radius_px, false),
        (edge_u - 3.0 * radius_px, true),
    ] {
        let mut det = primed(&mut cam, &f);
        let frame = cam.render(&scene(&f, &[("red", at(u))]), &f).frame;
        let hits = det.detect(&frame, &red).unwrap();
        assert_eq!(
            !hits.is_empty(),
            found,
            "a ball {:.1} px inside the side: {hits:?}",
            edge_u - u
        );
    }
    // Flying to the side, 5 px a frame from well inside the image.
    let mut det = primed(&mut cam, &f);
    let mut last_found_u = None;
    for k in 0..12 {
        let u = edge_u - 4.0 * radius_px + 5.0 * k as f64;
        let frame = cam.render(&scene(&f, &[("red", at(u))]), &f).frame;
        if !det.detect(&frame, &red).unwrap().is_empty() {
            last_found_u = Some(u);
        }
    }
    let last = last_found_u.expect("the ball was never found");
    assert!(
        last >= edge_u - 0.5 * radius_px,
        "the track was lost {:.1} px inside the side",
        edge_u - last
    );
}

#[test]
fn false_detections_are_put_down_to_what_lay_there() {
    use skyshow::lab::report::false_detection_source;
    let f = sky();
    let red = Vector3::new(2.5, 0.2, 0.7);
    let green = Vector3::new(1.5, 0.3, 1.6);
    let truth = scene(&f, &[("red", red), ("green", green)]);
    let camera = crate::util::camera().camera_to_world.translation.vector;
    let source = |p: Vector3<f64>| false_detection_source(&truth, &camera, "red", &p);
    // The cushion's surface, a few centimetres out.
    assert_eq!(source(Vector3::new(2.1, 0.9, 1.03)), "red cushion");
    assert_eq!(source(green + Vector3::new(0.03, 0.0, 0.0)), "green ball");
    // On the line of sight to the red ball, 35 cm nearer the camera.
    let nearer = red + (camera - red).normalize() * 0.35;
    assert_eq!(source(nearer), "its ball, at a wrong depth");
    assert_eq!(
        source(red + Vector3::new(0.0, 0.0, 0.2)),
        "its ball, 10-30 cm off"
    );
    assert_eq!(source(Vector3::new(0.5, -0.5, 1.0)), "something else");
}

#[test]
fn clutter_and_an_empty_scene_give_no_detections() {
    // The red cushion (ball colour, too big), orange, teal and magenta balls
    // (ball-sized, near hues), a brown post, posters in every ball colour
    // behind the depth window, the guest's skin.
    let f = sky();
    let mut cam = camera(&f);
    let mut det = detector();
    let snap = scene(&f, &[]);
    let mut false_detections = 0;
    for _ in 0..60 {
        let frame = cam.render(&snap, &f).frame;
        false_detections += det
            .detect(&frame, &colors(&["red", "green", "yellow"]))
            .unwrap()
            .len();
    }
    assert_eq!(false_detections, 0);
}

#[test]
fn a_ball_in_the_closed_hand_is_never_misplaced() {
    let f = sky();
    let mut cam = camera(&f);
    let mut world = World::new(f.clone(), WorldConfig::new(&f, 1, Profile::Novice));
    let mut pose = f.pose("ready").unwrap().clone();
    for &j in &f.hand.fingers {
        pose.set(j, 1.5);
    }
    world.command(&pose);
    world.advance_to(1_500_000_000);
    let mut snap = world.snapshot();
    let h = snap.hand;
    let in_palm = h.position_m + h.normal * 0.035;
    snap.balls = vec![BallTruth {
        id: 0,
        color: "red".into(),
        pos_m: in_palm,
        vel_mps: Vector3::zeros(),
        in_figure_hand: true,
        in_guest_hand: false,
    }];
    let mut det = detector();
    for _ in 0..20 {
        let r = cam.render(&snap, &f);
        assert!(
            r.ball_visible[0] < 0.95,
            "the fingers should hide part of the ball: {}",
            r.ball_visible[0]
        );
        // Partly hidden: found or not, but never somewhere else.
        for d in det.detect(&r.frame, &colors(&["red"])).unwrap() {
            assert!(
                (d.pos_m - in_palm).norm() < 0.05,
                "detection {:?} for a ball at {in_palm:?}",
                d.pos_m
            );
        }
    }
}

#[test]
fn missing_or_corrupt_depth_gives_no_detection_and_bad_frames_an_error() {
    let f = sky();
    let mut cam = camera(&f);
    let p = Vector3::new(1.3, 0.2, 1.9);
    let mut det = primed(&mut cam, &f);
    let mut frame = cam.render(&scene(&f, &[("red", p)]), &f).frame;
    assert_eq!(det.detect(&frame, &colors(&["red"])).unwrap().len(), 1);
    frame.depth_raw.iter_mut().for_each(|d| *d = 0);
    det.reset();
    assert!(det.detect(&frame, &colors(&["red"])).unwrap().is_empty());
    // Saturated depth (65535 mm): outside the window, no detection.
    frame.depth_raw.iter_mut().for_each(|d| *d = u16::MAX);
    assert!(det.detect(&frame, &colors(&["red"])).unwrap().is_empty());
    // A frame whose buffers do not match its size is an error, not a panic.
    frame.depth_raw.truncate(100);
    let err = det
        .detect(&frame, &colors(&["red"]))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("frame is 640x480 with 921600 colour bytes and 100 depth values"),
        "{err}"
    );
    let small = RgbdFrame::blank(320, 240);
    assert!(det.detect(&small, &colors(&["red"])).is_err());
}

#[test]
fn the_face_detector_loads_debians_cascade_and_finds_no_face_on_a_sphere() {
    let f = sky();
    let mut cam = camera(&f);
    let frame = cam.render(&scene(&f, &[]), &f).frame;
    let mut heads = HeadDetector::new(Path::new(DEFAULT_CASCADE)).expect("opencv-data's cascade");
    assert_eq!(
        heads.detect(&frame, &crate::util::camera(), &[]).unwrap(),
        None
    );
    assert!(HeadDetector::new(Path::new("/nonexistent.xml")).is_err());
}

mod sequences {
    use super::*;
    use opencv::core::{Mat, Scalar, Vector};
    use skyshow::perception::sequence::{Sequence, SequenceWriter};

    /// Writes a 6-frame sequence with a red ball moving across.
    fn record(dir: &Path) -> Vec<Vector3<f64>> {
        let f = sky();
        let mut cam = camera(&f);
        let model = crate::util::camera();
        let mut w = SequenceWriter::create(dir, &model).unwrap();
        // The room first, as the camera saw it before the throw.
        let empty = scene(&f, &[]);
        w.push(0.0, &cam.render(&empty, &f).frame, &[]).unwrap();
        let mut truth = Vec::new();
        for k in 1..=6 {
            let p = Vector3::new(2.0 - 0.2 * k as f64, 0.2, 1.8);
            let snap = scene(&f, &[("red", p)]);
            let frame = cam.render(&snap, &f).frame;
            w.push(
                k as f64 / 30.0,
                &frame,
                &[("red".into(), p), ("head".into(), snap.guest_head_m)],
            )
            .unwrap();
            truth.push(p);
        }
        assert_eq!(w.finish().unwrap(), 7);
        truth
    }

    #[test]
    fn a_recorded_sequence_reads_back_and_its_balls_are_found() {
        let dir = tempfile::tempdir().unwrap();
        let truth = record(dir.path());
        let seq = Sequence::open(dir.path()).unwrap();
        assert_eq!(seq.frames.len(), 7);
        assert_eq!(seq.truth.len(), 12);
        let mut det = BallDetector::new(config(), seq.camera.clone()).unwrap();
        // The room, with no ball: nothing found, and the background learnt.
        assert!(
            det.detect(&seq.load(0).unwrap(), &colors(&["red"]))
                .unwrap()
                .is_empty()
        );
        for (k, p) in truth.iter().enumerate() {
            let i = k + 1;
            let frame = seq.load(i).unwrap();
            let found = det.detect(&frame, &colors(&["red"])).unwrap();
            assert_eq!(found.len(), 1);
            assert!((found[0].pos_m - p).norm() < 0.03);
            let t = seq.frames[i].t_s;
            assert!(
                seq.truth_at(t)
                    .any(|r| r.color == "red" && (r.pos_m - p).norm() < 1e-5)
            );
        }
    }

    fn err(dir: &Path) -> String {
        match Sequence::open(dir).and_then(|s| s.load(0)) {
            Ok(_) => panic!("{} should not load", dir.display()),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn bad_folders_name_the_file_at_fault() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        record(d);
        // A depth image saved as 8-bit.
        let depth0 = d.join("depth/000000.png");
        let eight =
            Mat::new_rows_cols_with_default(480, 640, opencv::core::CV_8UC1, Scalar::all(7.0))
                .unwrap();
        opencv::imgcodecs::imwrite(&depth0, &eight, &Vector::new()).unwrap();
        let e = err(d);
        assert!(
            e.contains("depth/000000.png") && e.contains("expected a 16-bit 1-channel depth PNG"),
            "{e}"
        );
        // A colour image of the wrong size.
        let small =
            Mat::new_rows_cols_with_default(240, 320, opencv::core::CV_8UC3, Scalar::all(7.0))
                .unwrap();
        opencv::imgcodecs::imwrite(d.join("color/000000.png"), &small, &Vector::new()).unwrap();
        let e = err(d);
        assert!(
            e.contains("color/000000.png: image is 320x240, camera.yaml says 640x480"),
            "{e}"
        );
        // A missing image.
        std::fs::remove_file(d.join("color/000000.png")).unwrap();
        let e = err(d);
        assert!(e.contains("color/000000.png: missing image"), "{e}");
        // A link that leads round in a loop (before: "missing image").
        std::os::unix::fs::symlink("000000.png", d.join("color/000000.png")).unwrap();
        let e = err(d);
        assert!(
            e.contains("color/000000.png: a symbolic link that leads round in a loop"),
            "{e}"
        );
        std::fs::remove_file(d.join("color/000000.png")).unwrap();
        // A broken header.
        let text = std::fs::read_to_string(d.join("frames.csv")).unwrap();
        std::fs::write(
            d.join("frames.csv"),
            text.replacen("t_s,color,depth", "time,rgb,depth", 1),
        )
        .unwrap();
        let e = err(d);
        assert!(
            e.contains("frames.csv: line 1: expected the header `t_s,color,depth`"),
            "{e}"
        );
        // No camera.yaml.
        std::fs::remove_file(d.join("camera.yaml")).unwrap();
        let e = err(d);
        assert!(e.contains("camera.yaml"), "{e}");
        // Not a folder.
        let e = err(&d.join("nothing"));
        assert!(e.contains("nothing: not a folder"), "{e}");
    }
}

#[test]
fn the_windowed_pipeline_agrees_with_the_naive_full_frame_one() {
    let f = sky();
    let mut cam = camera(&f);
    let mut det = primed(&mut cam, &f);
    for k in 0..8 {
        let p = Vector3::new(2.0 - 0.2 * k as f64, 0.2, 1.7 + 0.05 * k as f64);
        let frame = cam.render(&scene(&f, &[("yellow", p)]), &f).frame;
        let windowed = det.detect(&frame, &colors(&["yellow"])).unwrap();
        let naive = det.detect_full_frame(&frame, "yellow").unwrap().unwrap();
        assert_eq!(windowed.len(), 1);
        assert!(
            (windowed[0].pos_m - naive.pos_m).norm() < 0.005,
            "{:?} vs {:?}",
            windowed[0].pos_m,
            naive.pos_m
        );
    }
}

/// Asks for one colour until `switch_tick`, then another; records what
/// perception reports.
struct Switcher {
    pose: skyshow::figure::Pose,
    switch_tick: u64,
    seen: Vec<(u64, String)>,
}

impl skyshow::runtime::Controller for Switcher {
    fn tick(&mut self, input: &skyshow::runtime::TickInput) -> skyshow::runtime::TickOutput {
        for o in input.new {
            for b in &o.balls {
                self.seen.push((input.tick, b.color.clone()));
            }
        }
        let color = if input.tick < self.switch_tick {
            "green"
        } else {
            "yellow"
        };
        skyshow::runtime::TickOutput {
            pose: self.pose.clone(),
            active_colors: Some(vec![color.to_string()]),
            figure: None,
        }
    }
}

#[test]
fn the_show_switches_the_active_colour_mask_in_the_running_loop() {
    // A juggler throws green, red, yellow in turn; the controller asks for
    // green only, then yellow only (paper II-H).
    let f = sky();
    let mut c = Switcher {
        pose: f.pose("ready").unwrap().clone(),
        switch_tick: 200,
        seen: Vec::new(),
    };
    crate::util::run_sim(
        &f,
        6,
        Profile::Juggler,
        400,
        &mut c,
        None,
        skyshow::runtime::StopFlag::new(),
    );
    let before: Vec<&str> = c
        .seen
        .iter()
        .filter(|(t, _)| *t < 200)
        .map(|(_, s)| s.as_str())
        .collect();
    // Frames in flight when the switch is made may still be green.
    let after: Vec<&str> = c
        .seen
        .iter()
        .filter(|(t, _)| *t >= 205)
        .map(|(_, s)| s.as_str())
        .collect();
    assert!(
        !before.is_empty() && !after.is_empty(),
        "{before:?} {after:?}"
    );
    assert!(before.iter().all(|&s| s == "green"), "{before:?}");
    assert!(after.iter().all(|&s| s == "yellow"), "{after:?}");
}

/// The hard conditions' thrower wears red: a red ball leaving the hand is
/// seen against a shirt of its colour (and blurred by the exposure). It is
/// found from the first frame, and the shirt, the cushion and the rest of
/// the room give no detection.
#[test]
fn a_ball_leaving_a_hand_in_front_of_a_shirt_of_its_colour_is_found_and_the_shirt_is_not() {
    use skyshow::sim::conditions::Conditions;
    let f = sky();
    let guest = Guest::new(1, 2.5);
    let mut cam = SimCamera::new_in(crate::util::camera(), &f, &guest, 1, &Conditions::hard());
    let release = guest.release_point_m(1.0);
    let vel = Vector3::new(-3.6, 0.15, 3.2);
    let mut det = primed_in(&mut cam, &f, &Conditions::hard());
    let mut errors = Vec::new();
    for k in 1..=6 {
        let t = k as f64 / 30.0;
        let p = release + vel * t - Vector3::z() * (4.9 * t * t);
        let mut snap = scene(&f, &[("red", p)]);
        snap.balls[0].vel_mps = vel - Vector3::z() * (9.81 * t);
        let frame = cam.render(&snap, &f).frame;
        let found = det.detect(&frame, &colors(&["red"])).unwrap();
        assert_eq!(found.len(), 1, "frame {k} after release: {found:?}");
        errors.push((found[0].pos_m - p).norm());
    }
    assert!(
        errors.iter().all(|e| *e < 0.03),
        "errors after release (m): {errors:?}"
    );
    // Nothing thrown: 30 frames of the shirt, the cushion and the posters.
    let mut det = detector();
    for k in 0..30 {
        let frame = cam.render(&scene(&f, &[]), &f).frame;
        let found = det.detect(&frame, &colors(&["red"])).unwrap();
        assert!(found.is_empty(), "frame {k}: {found:?}");
    }
}

/// The face detector on a real face (NASA's portrait of Eileen Collins,
/// tests/data/faces/README.md) put into the real living room of the ONI
/// recording, scaled to the 20-48 px a face has 2-5 m from the camera.
mod faces {
    use super::*;
    use opencv::core::{Mat, Size};
    use opencv::prelude::*;
    use opencv::{imgcodecs, imgproc};
    use skyshow::perception::CameraModel;
    use skyshow::perception::people::Person;
    use skyshow::perception::sequence::Sequence;

    /// The face's box in `astronaut_head.png`.
    const FACE_PX: (f64, f64, f64) = (22.0, 22.0, 52.0);
    /// How wide a face is (the cascade's box), metres.
    const FACE_M: f64 = 0.16;
    /// Where the head is put in the room (its image's top-left corner).
    const PLACES: [(usize, usize); 5] = [(300, 120), (100, 200), (450, 60), (200, 40), (380, 220)];

    /// The real living room's frames and camera.
    fn living_room() -> (Vec<RgbdFrame>, CameraModel) {
        let sandbox = crate::util::Sandbox::new();
        let dir = sandbox.path("living_room");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .current_dir(repo())
            .arg("convert")
            .arg(repo().join("tests/data/oni/living_room.oni"))
            .arg(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        let seq = Sequence::open(&dir).unwrap();
        let frames = (0..seq.frames.len())
            .map(|i| seq.load(i).unwrap())
            .collect();
        (frames, seq.camera)
    }

    /// `room` with the head put at `at`, scaled so that its face is
    /// `face_px` wide, lit as the room is there, at the depth a face that
    /// wide has; the face's centre.
    fn with_face(
        room: &RgbdFrame,
        camera: &CameraModel,
        at: (usize, usize),
        face_px: f64,
    ) -> (RgbdFrame, (f64, f64)) {
        let path = repo().join("tests/data/faces/astronaut_head.png");
        let head = imgcodecs::imread(&path, imgcodecs::IMREAD_COLOR).unwrap();
        assert!(!head.empty(), "cannot read {}", path.display());
        let s = face_px / FACE_PX.2;
        let mut small = Mat::default();
        imgproc::resize(
            &head,
            &mut small,
            Size::new(0, 0),
            s,
            s,
            imgproc::INTER_AREA,
        )
        .unwrap();
        let (hw, hh) = (small.cols() as usize, small.rows() as usize);
        let bytes = small.data_bytes().unwrap().to_vec();
        let (w, (x0, y0)) = (room.width as usize, at);
        let mut frame = room.clone();
        let index = |x: usize, y: usize| ((y0 + y) * w + x0 + x) * 3;
        let mean = |v: &mut dyn Iterator<Item = u8>| {
            let (sum, n) = v.fold((0.0, 0.0), |(s, n), b| (s + f64::from(b), n + 1.0));
            sum / n
        };
        let place = mean(
            &mut (0..hh)
                .flat_map(|y| (0..hw).flat_map(move |x| (0..3).map(move |c| (x, y, c))))
                .map(|(x, y, c)| room.color_bgr[index(x, y) + c]),
        );
        let light = place / mean(&mut bytes.iter().copied());
        let z_mm = (camera.fx * FACE_M / face_px / camera.depth_unit_m) as u16;
        for y in 0..hh {
            for x in 0..hw {
                for c in 0..3 {
                    let b = f64::from(bytes[(y * hw + x) * 3 + c]) * light;
                    frame.color_bgr[index(x, y) + c] = b.round().clamp(0.0, 255.0) as u8;
                }
                frame.depth_raw[(y0 + y) * w + x0 + x] = z_mm;
            }
        }
        let centre = (
            x0 as f64 + (FACE_PX.0 + FACE_PX.2 / 2.0) * s,
            y0 as f64 + (FACE_PX.1 + FACE_PX.2 / 2.0) * s,
        );
        (frame, centre)
    }

    /// Whether a new detector's first look (the whole frame, nothing known
    /// in depth; or around `person`'s head) finds the face within half its
    /// width of `centre`.
    fn found(
        frame: &RgbdFrame,
        camera: &CameraModel,
        centre: (f64, f64),
        face_px: f64,
        people: &[Person],
    ) -> bool {
        let mut heads = HeadDetector::new(Path::new(DEFAULT_CASCADE)).unwrap();
        heads
            .detect(frame, camera, people)
            .unwrap()
            .is_some_and(|f| {
                let u = f64::from(f.rect.x) + f64::from(f.rect.width) / 2.0;
                let v = f64::from(f.rect.y) + f64::from(f.rect.height) / 2.0;
                (u - centre.0).hypot(v - centre.1) <= face_px / 2.0
            })
    }

    #[test]
    fn a_face_32_to_48_px_wide_is_found_in_the_whole_frame_and_none_in_the_empty_room() {
        let (frames, camera) = living_room();
        for (k, room) in frames.iter().enumerate() {
            let mut heads = HeadDetector::new(Path::new(DEFAULT_CASCADE)).unwrap();
            assert_eq!(
                heads.detect(room, &camera, &[]).unwrap(),
                None,
                "a face in the empty room's frame {k}"
            );
        }
        let mut missed = Vec::new();
        // 32 px: a face 2.85 m away (28 px, 3.3 m: found at 3 of the 5
        // places; smaller ones around a head found in depth, below).
        for face_px in [32.0, 36.0, 40.0, 48.0] {
            for at in PLACES {
                let (frame, centre) = with_face(&frames[0], &camera, at, face_px);
                if !found(&frame, &camera, centre, face_px, &[]) {
                    missed.push((face_px, at));
                }
            }
        }
        assert!(
            missed.is_empty(),
            "faces missed (width px, place): {missed:?}"
        );
    }

    #[test]
    fn a_face_20_to_24_px_wide_is_found_around_a_head_found_in_depth() {
        let (frames, camera) = living_room();
        let mut missed = Vec::new();
        for face_px in [20.0, 24.0] {
            for at in PLACES {
                let (frame, centre) = with_face(&frames[0], &camera, at, face_px);
                // The head a person found in depth gives: about a quarter
                // wider than the face, its centre a little off it.
                let z_m = camera.fx * FACE_M / face_px;
                let person = Person {
                    head_m: camera.back_project(centre.0, centre.1, z_m),
                    head_px: (centre.0 + 2.0, centre.1 - 3.0),
                    head_half_px: 0.62 * face_px,
                    depth_m: z_m,
                    height_m: 1.7,
                };
                if !found(&frame, &camera, centre, face_px, &[person]) {
                    missed.push((face_px, at));
                }
            }
        }
        assert!(
            missed.is_empty(),
            "faces missed (width px, place): {missed:?}"
        );
    }
}
