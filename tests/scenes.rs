//! The simulator's scenes (`skyshow::sim::scenes`, docs/SIMULATION.md):
//! every room renders and renders the same for the same seed, the studio
//! is what it was before there were scenes, walkers come and go (in the
//! frames and in the truth), the perception experiment reports each room,
//! the command line refuses an unknown room with the names, and a take
//! keeps its room for `replay --world`.

use std::path::Path;
use std::process::{Command, Output};

use skyshow::perception::RgbdFrame;
use skyshow::sim::camera::SimCamera;
use skyshow::sim::conditions::Conditions;
use skyshow::sim::scenes::SceneName;
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

use crate::util::{Sandbox, camera, repo, sky};

/// The frames the camera takes of a world in `scene` (the figure ready,
/// a novice throwing) at each of `times_s`, rendered by a camera built
/// for that world.
fn frames(scene: SceneName, seed: u64, times_s: &[f64]) -> Vec<RgbdFrame> {
    let figure = sky();
    let mut config = WorldConfig::new(&figure, seed, Profile::Novice);
    config.scene = scene;
    let mut world = World::new(figure.clone(), config);
    world.command(figure.pose("ready").unwrap());
    let mut cam = SimCamera::for_world(camera(), &world);
    times_s
        .iter()
        .map(|&t| {
            world.advance_to((t * 1e9) as u64);
            cam.render(&world.snapshot(), &figure).frame
        })
        .collect()
}

/// FNV-1a over the frames' colour bytes and depth readings.
fn digest(frames: &[RgbdFrame]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: u8| {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    for f in frames {
        f.color_bgr.iter().for_each(|&b| eat(b));
        f.depth_raw
            .iter()
            .for_each(|d| d.to_le_bytes().into_iter().for_each(&mut eat));
    }
    h
}

#[test]
fn every_scene_renders_the_same_frames_for_the_same_seed() {
    let times = [0.5, 1.1, 4.0];
    for scene in SceneName::ALL {
        let a = frames(scene, 5, &times);
        let b = frames(scene, 5, &times);
        assert!(a == b, "{scene}: the same seed gave other frames");
        // The rooms vary with the seed; the studio does not (its noise
        // does).
        if scene != SceneName::Studio {
            let c = frames(scene, 6, &times[..1]);
            assert!(a[0] != c[0], "{scene}: another seed gave the same room");
        }
    }
}

/// Frames 24-39 (0.8-1.3 s: the swing, the release, the first frames of
/// the flight) of `skyshow record-sim OUT --seed 1`, rendered here as
/// record-sim renders them (every frame from the first, the figure ready).
fn studio_frames(new_camera: bool) -> Vec<RgbdFrame> {
    let figure = sky();
    let mut config = WorldConfig::new(&figure, 1, Profile::Novice);
    config.max_throws = Some(3);
    config.throw_interval_s = 2.5;
    let mut world = World::new(figure.clone(), config);
    world.command(figure.pose("ready").unwrap());
    let mut cam = if new_camera {
        SimCamera::for_world(camera(), &world)
    } else {
        // The camera that knows nothing of scenes.
        SimCamera::new_in(camera(), &figure, world.guest(), 1, &Conditions::kind())
    };
    (0..40u64)
        .filter_map(|k| {
            world.advance_to(skyshow::clock::deadline_ns(k, 30));
            let frame = cam.render(&world.snapshot(), &figure).frame;
            (k >= 24).then_some(frame)
        })
        .collect()
}

/// The digest of [`studio_frames`]: that of frames 24-39 of the PNGs
/// `skyshow record-sim OUT --seed 1` wrote before scenes existed (c96d35d),
/// decoded by `Sequence::load` (docs/BENCHMARKS.md, "Scenes").
const STUDIO_DIGEST: u64 = 0x6e4e_3a12_9b8c_7b11;

#[test]
fn the_studio_is_the_scene_it_always_was() {
    let figure = sky();
    assert_eq!(
        WorldConfig::new(&figure, 1, Profile::Novice).scene,
        SceneName::Studio
    );
    let now = studio_frames(true);
    assert_eq!(
        digest(&now),
        STUDIO_DIGEST,
        "the studio's frames changed: {:#x}",
        digest(&now)
    );
    assert!(studio_frames(false) == now);
}

#[test]
fn walkers_come_into_view_and_leave_it() {
    let model = camera();
    let figure = sky();
    for scene in [SceneName::Hall, SceneName::Workshop] {
        for seed in 1..=3 {
            let mut config = WorldConfig::new(&figure, seed, Profile::Novice);
            config.scene = scene;
            let world = World::new(figure.clone(), config);
            let people = |t_s: f64| world.scene().people_at(t_s);
            // A minute of frames, the truth alone.
            let in_view: Vec<bool> = (0..1800)
                .map(|k| {
                    people(k as f64 / 30.0).iter().any(|p| {
                        model.project(&p.head_m).is_some_and(|(u, v, z)| {
                            z > 0.5 && (0.0..640.0).contains(&u) && (0.0..480.0).contains(&v)
                        })
                    })
                })
                .collect();
            let seen = in_view.iter().filter(|&&s| s).count();
            assert!(
                seen > 30 && seen < in_view.len() - 30,
                "{scene} seed {seed}: a walker in view in {seen} of {} frames",
                in_view.len()
            );
            // The studio has no one walking.
            assert!(
                World::new(
                    figure.clone(),
                    WorldConfig::new(&figure, seed, Profile::Novice)
                )
                .snapshot()
                .people
                .is_empty()
            );
        }
    }
}

#[test]
fn a_walker_in_view_is_drawn_where_the_truth_has_their_head() {
    let model = camera();
    let figure = sky();
    let mut config = WorldConfig::new(&figure, 2, Profile::Novice);
    config.scene = SceneName::Hall;
    let mut world = World::new(figure.clone(), config);
    world.command(figure.pose("ready").unwrap());
    let mut cam = SimCamera::for_world(model.clone(), &world);
    let (mut drawn, mut looked) = (0, 0);
    for k in 0..120 {
        world.advance_to(k * 250_000_000);
        let snap = world.snapshot();
        let heads: Vec<_> = snap
            .people
            .iter()
            .filter_map(|p| model.project(&p.head_m).map(|uvz| (p, uvz)))
            .filter(|(_, (u, v, z))| {
                *z > 1.0 && (5.0..635.0).contains(u) && (5.0..475.0).contains(v)
            })
            .collect();
        if heads.is_empty() {
            continue;
        }
        let frame = cam.render(&snap, &figure).frame;
        for (p, (u, v, z)) in heads {
            looked += 1;
            let i = v as usize * 640 + u as usize;
            let read_m = f64::from(frame.depth_raw[i]) * model.depth_unit_m;
            let radius_m = world.scene().walkers[p.walker].head_radius_m;
            // The head's front, or something in front of it (the figure,
            // the guest, another walker); never the room behind.
            assert!(
                read_m < z + 0.1,
                "{}: read {read_m} m, head at {z} m",
                p.name
            );
            drawn += usize::from((read_m - (z - radius_m)).abs() < 0.06);
        }
    }
    assert!(looked > 4 && drawn * 2 > looked, "{drawn} of {looked}");
}

fn skyshow(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
    c.current_dir(dir);
    c
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn the_perception_experiment_reports_every_scene_by_name() {
    let out = skyshow(&repo())
        .args([
            "experiment",
            "perception",
            "--throws",
            "1",
            "--scene",
            "all",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = report
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(names, ["studio", "living_room", "hall", "workshop"]);
    for (name, r) in report.as_object().unwrap() {
        assert!(r["frames"].as_u64().unwrap() > 30, "{name}: {r}");
        assert!(r["false_detections_by_source"].is_object(), "{name}: {r}");
        // The studio's report reads as it did before scenes.
        match name.as_str() {
            "studio" => assert!(r.get("scene").is_none(), "{r}"),
            _ => assert_eq!(r["scene"], name.as_str()),
        }
    }
}

#[test]
fn an_unknown_scene_is_refused_with_the_names_of_the_known_ones() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("seq");
    let commands: [Vec<&str>; 4] = [
        vec![
            "record-sim",
            out_dir.to_str().unwrap(),
            "--scene",
            "kitchen",
        ],
        vec!["sim", "--fast", "--throws", "1", "--scene", "kitchen"],
        vec!["run", "shows/catch.yaml", "--fast", "--scene", "kitchen"],
        vec!["experiment", "perception", "--scene", "kitchen"],
    ];
    for args in commands {
        let out = skyshow(&repo()).args(&args).output().unwrap();
        let said = text(&out);
        assert!(!out.status.success(), "{args:?}: {said}");
        assert!(
            said.contains("unknown scene `kitchen` (known: studio, living_room, hall, workshop"),
            "{args:?}: {said}"
        );
    }
    assert!(!out_dir.exists());
    // A room is the simulator's: a recorded camera has its own.
    let out = skyshow(&repo())
        .args([
            "run",
            "shows/catch.yaml",
            "--fast",
            "--no-record",
            "--scene",
            "hall",
        ])
        .args(["--camera", "recording:/nonexistent"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(text(&out).contains("--scene"), "{}", text(&out));
}

#[test]
fn record_sim_writes_the_walkers_heads_as_person() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("hall");
    let out = skyshow(&repo())
        .arg("record-sim")
        .arg(&seq)
        .args(["--throws", "1", "--interval-s", "0.5", "--scene", "hall"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let truth = std::fs::read_to_string(seq.join("truth.csv")).unwrap();
    let rows = |colour: &str| {
        truth
            .lines()
            .filter(|l| l.split(',').nth(1) == Some(colour))
            .count()
    };
    let frames = std::fs::read_to_string(seq.join("frames.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    // The guest's head in every frame; the walkers while in the room.
    assert_eq!(rows("head"), frames);
    assert!(rows("person") > 0, "{truth}");
    // The sequence reads back, its truth with it.
    let s = skyshow::perception::sequence::Sequence::open(&seq).unwrap();
    assert!(s.truth.iter().any(|r| r.color == "person"));
}

#[test]
fn a_take_keeps_its_scene_and_replay_world_films_the_same_walkers() {
    let sandbox = Sandbox::new();
    let out = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--no-reload"])
        .args(["--status-s", "0", "--throws", "2", "--scene", "hall"])
        .args(["--record", "hall.mcap"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let out = skyshow(&sandbox.path(""))
        .args([
            "replay",
            "hall.mcap",
            "--world",
            "--fast",
            "--record",
            "world.mcap",
        ])
        .output()
        .unwrap();
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(said.contains("the throws are the take's"), "{said}");
    let take = skyshow::record::Take::open(&sandbox.path("hall.mcap")).unwrap();
    let again = skyshow::record::Take::open(&sandbox.path("world.mcap")).unwrap();
    assert_eq!(take.run.get("scene").map(String::as_str), Some("hall"));
    assert_eq!(again.run.get("scene").map(String::as_str), Some("hall"));
    let people = |t: &skyshow::record::Take| -> Vec<serde_json::Value> {
        t.truth.iter().map(|r| r["people"].clone()).collect()
    };
    let (was, now) = (people(&take), people(&again));
    let n = was.len().min(now.len());
    assert!(n > 60, "{n} frames of truth");
    assert!(
        was[..n].iter().any(|p| p.is_array()),
        "no walker in the take"
    );
    assert_eq!(was[..n], now[..n]);
}
