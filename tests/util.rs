//! Shared helpers: the shipped figure, a world thread, a controller that
//! moves, and a loop runner in simulated time.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use skyshow::figure::{Figure, Pose};
use skyshow::lab::rig::{Sensing, run_in_sim};
use skyshow::output::{FigureOutput, LogOutput};
use skyshow::runtime::{Controller, RunReport, StopFlag, TickInput, TickOutput};
use skyshow::sim::thrower::Profile;
use skyshow::sim::{World, WorldConfig};

/// A setpoint log's lines (`log:FILE`), each as the joints' values in
/// `figure`'s order.
pub fn setpoint_rows(text: &str, figure: &Figure) -> Vec<Vec<f64>> {
    text.lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            figure
                .joints
                .iter()
                .map(|j| v["setpoints_rad"][&j.name].as_f64().unwrap())
                .collect()
        })
        .collect()
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped camera (`shows/camera.yaml`).
pub fn camera() -> skyshow::perception::CameraModel {
    skyshow::perception::CameraModel::load(&repo().join("shows/camera.yaml"))
        .expect("the shipped camera loads")
}

pub fn sky() -> Arc<Figure> {
    Arc::new(
        Figure::load(&repo().join("shows/figures/sky.yaml")).expect("the shipped figure loads"),
    )
}

/// A controller whose setpoints depend on what it sees: it reaches toward
/// the ball perception found last (the shoulder follows its height and
/// side) and turns the head to it, so any change in the world or in
/// perception shows in the log.
pub struct Reacher {
    pub figure: Arc<Figure>,
    pub pose: Pose,
    pub stop_at_tick: Option<(u64, StopFlag)>,
}

impl Reacher {
    pub fn new(figure: Arc<Figure>) -> Self {
        let pose = figure.pose("ready").unwrap().clone();
        Reacher {
            figure,
            pose,
            stop_at_tick: None,
        }
    }
}

impl Controller for Reacher {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let f = &self.figure;
        if let Some(o) = input.new.last()
            && let Some(b) = o.balls.last()
        {
            let sf = f.joint_id("l_shoulder_flex").unwrap();
            let ab = f.joint_id("l_shoulder_abduct").unwrap();
            let nt = f.joint_id("neck_turn").unwrap();
            self.pose.set(sf, 0.55 + 0.8 * (b.pos_m.z - 1.7));
            self.pose.set(ab, 0.2 + 1.5 * (b.pos_m.y - 0.25));
            self.pose.set(nt, (b.pos_m.y).atan2(b.pos_m.x.max(0.1)));
        }
        if let Some((k, flag)) = &self.stop_at_tick
            && input.tick == *k
        {
            flag.request();
        }
        self.pose.clone().into()
    }
}

/// Runs `controller` against a seeded world in simulated time, logging to
/// `log` (if given). Returns the report and the world as it ended.
pub fn run_sim(
    figure: &Arc<Figure>,
    seed: u64,
    profile: Profile,
    ticks: u64,
    controller: &mut dyn Controller,
    log: Option<&Path>,
    stop: StopFlag,
) -> (RunReport, World) {
    let mut config = WorldConfig::new(figure, seed, profile);
    config.throw_interval_s = 2.5;
    let sensing = Sensing::camera(
        &repo().join("shows/perception.yaml"),
        camera(),
        vec!["red".into()],
    )
    .unwrap();
    let extra: Option<Box<dyn FigureOutput>> =
        log.map(|p| Box::new(LogOutput::create(p, figure).unwrap()) as Box<dyn FigureOutput>);
    run_in_sim(figure, config, sensing, controller, ticks, extra, stop).expect("the loop runs")
}

/// A copy of `shows/` and `animations/` in a temporary folder.
pub struct Sandbox {
    pub dir: tempfile::TempDir,
}

impl Sandbox {
    pub fn new() -> Sandbox {
        let dir = tempfile::tempdir().unwrap();
        for sub in [
            "shows",
            "shows/figures",
            "shows/lib",
            "shows/scenarios",
            "animations",
        ] {
            std::fs::create_dir_all(dir.path().join(sub)).unwrap();
            for e in std::fs::read_dir(repo().join(sub)).unwrap() {
                let p = e.unwrap().path();
                if p.is_file() {
                    std::fs::copy(&p, dir.path().join(sub).join(p.file_name().unwrap())).unwrap();
                }
            }
        }
        Sandbox { dir }
    }

    pub fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    pub fn edit(&self, rel: &str, from: &str, to: &str) {
        let p = self.path(rel);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains(from), "{rel} has no `{from}`");
        std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    }

    pub fn show(&self) -> PathBuf {
        self.path("shows/catch.yaml")
    }

    /// The line (from 1) of `rel` that holds `needle`.
    pub fn line_of(&self, rel: &str, needle: &str) -> usize {
        std::fs::read_to_string(self.path(rel))
            .unwrap()
            .lines()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("`{needle}` is not in {rel}"))
            + 1
    }

    /// The lines of what is wrong with the (edited) catch show, which must
    /// not load.
    pub fn load_errors(&self) -> Vec<String> {
        match skyshow::show::Show::load(&self.show()) {
            Ok(_) => panic!("the edit should not load"),
            Err(d) => d.to_string().lines().map(str::to_string).collect(),
        }
    }
}
