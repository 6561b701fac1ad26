//! `skyshow predict MEAS.csv --plane-z-m Z`: the prediction stage on a file.
//!
//! Reads measurements (`t_s,x_m,y_m,z_m`, world frame, z up; empty position
//! fields: no detection that frame; non-finite values count as none) and
//! prints one JSON line per row: `t_s`, the current `throw`, and while a
//! throw has a prediction, `t_catch_s` (absolute), `x_m`, `y_m` and
//! `frozen`. Malformed rows are errors that give the line number.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::args;
use nalgebra::Vector3;
use serde_json::json;

use skyshow::perception::camera::CameraModel;
use skyshow::prediction::learn::{FrameLearner, Learned};
use skyshow::prediction::{
    BallisticConfig, BallisticEkf, EstimatorKind, ThrowTracker, TrackerConfig,
};

#[derive(Debug, Args)]
pub struct PredictArgs {
    /// Measurements: a CSV with the header `t_s,x_m,y_m,z_m`.
    pub meas: PathBuf,
    /// Height of the catching plane.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.0, 5.0, "m"))]
    pub plane_z_m: f64,
    /// `paper` (the paper's filter) or `skyshow` (the default).
    #[arg(long, default_value = "skyshow")]
    pub estimator: EstimatorKind,
    /// The gravity vector in the measurements' frame, `x,y,z` (from
    /// calibration; default `0,0,-9.81`).
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub gravity_mps2: Option<Vec<f64>>,
    /// The camera (`camera.yaml`), to shape the measurement noise along its
    /// rays; without it the noise is taken as the same in every direction.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// The horizontal direction from the thrower toward the figure, `x,y`
    /// (the figure at the origin; default `-1,0`: throws fly toward -x).
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub toward_figure: Option<Vec<f64>>,
    /// A throw starts at least this far from the figure, on the thrower's
    /// side.
    #[arg(long, allow_negative_numbers = true, value_parser = args::number(0.0, 20.0, "m"), default_value_t = 1.0)]
    pub thrower_from_m: f64,
    /// What skyshow's estimator learns gravity and the noise from: `file`
    /// (every throw of the file first, then each is predicted with it) or
    /// `online` (each throw from those before it, as the running engine).
    #[arg(long, default_value = "file")]
    pub learn: LearnFrom,
}

/// Where the estimator learns the frame from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LearnFrom {
    File,
    Online,
}

/// What the measurements looked like, for the "no throw found" message.
#[derive(Default)]
struct Seen {
    detections: usize,
    first_t_s: Option<f64>,
    last_t_s: f64,
    z_m: (f64, f64),
    from_figure_m: (f64, f64),
    /// Sum of the steps between consecutive detections (horizontal).
    travel: Vector3<f64>,
    last: Option<(f64, Vector3<f64>)>,
}

impl Seen {
    fn add(&mut self, t_s: f64, p: Vector3<f64>, toward: &Vector3<f64>) {
        let d = -toward.dot(&p);
        if self.detections == 0 {
            self.z_m = (p.z, p.z);
            self.from_figure_m = (d, d);
            self.first_t_s = Some(t_s);
        }
        self.detections += 1;
        self.last_t_s = t_s;
        self.z_m = (self.z_m.0.min(p.z), self.z_m.1.max(p.z));
        self.from_figure_m = (self.from_figure_m.0.min(d), self.from_figure_m.1.max(d));
        if let Some((t0, p0)) = self.last
            && t_s - t0 < 0.1
        {
            self.travel += Vector3::new(p.x - p0.x, p.y - p0.y, 0.0);
        }
        self.last = Some((t_s, p));
    }

    /// The horizontal direction the balls moved in, if they moved enough
    /// (30 cm in all) to tell.
    fn direction(&self) -> Option<Vector3<f64>> {
        let moved = self.travel.norm();
        (moved > 0.3).then(|| self.travel / moved)
    }

    /// Why no throw was found, and what was assumed.
    fn explain(&self, a: &PredictArgs, toward: &Vector3<f64>) -> String {
        let assumed = format!(
            "a throw is a ball moving toward the figure (direction {:.2},{:.2}; --toward-figure) at 0.8 m/s or more, from at least {:.1} m away on the thrower's side (--thrower-from-m), falling freely, and reaching the plane z = {:.2} m (--plane-z-m)",
            toward.x + 0.0,
            toward.y + 0.0,
            a.thrower_from_m,
            a.plane_z_m
        );
        if self.detections < 3 {
            return format!(
                "no throw found: only {} rows have a ball, and a throw needs 3 in a row; {assumed}",
                self.detections
            );
        }
        let mut why = format!(
            "no throw found: {} rows with a ball over {:.1} s, z from {:.2} to {:.2} m, {:.2} to {:.2} m from the figure along the thrower's side; {assumed}",
            self.detections,
            self.last_t_s - self.first_t_s.unwrap_or(self.last_t_s),
            self.z_m.0,
            self.z_m.1,
            self.from_figure_m.0,
            self.from_figure_m.1
        );
        if let Some(dir) = self.direction()
            && dir.dot(toward) < 0.7
        {
            why += &format!(
                "; the balls moved mostly toward {:.2},{:.2}: if that is toward the figure, try --toward-figure {:.2},{:.2}",
                dir.x, dir.y, dir.x, dir.y
            );
        }
        if self.from_figure_m.1 < a.thrower_from_m {
            why += &format!(
                "; no ball was {:.1} m or more from the figure: try --thrower-from-m {:.1}",
                a.thrower_from_m,
                (self.from_figure_m.1 * 0.8).max(0.0)
            );
        }
        if self.z_m.0 > a.plane_z_m {
            why += &format!(
                "; every ball was above the plane: is --plane-z-m {} right?",
                a.plane_z_m
            );
        }
        why
    }
}

/// One parsed row: time and an optional position.
/// One measurement row's time and position (None: no detection, the
/// position's fields empty or not finite). The time is checked already.
fn parse_row(fields: &[String]) -> Result<(f64, Option<Vector3<f64>>), String> {
    let t_s: f64 = fields[0].parse().unwrap_or_default();
    if fields[1..].iter().all(|f| f.is_empty()) {
        return Ok((t_s, None));
    }
    let mut p = [0.0f64; 3];
    for (k, name) in ["x_m", "y_m", "z_m"].iter().enumerate() {
        let f = &fields[k + 1];
        p[k] = f.parse().map_err(|_| {
            format!(
                "{name} `{}` is not a number (leave x_m, y_m and z_m all empty for a frame with no detection)",
                skyshow::diag::quote(f)
            )
        })?;
    }
    if let Some(v) = p.iter().find(|v| v.is_finite() && v.abs() > 100.0) {
        return Err(format!(
            "a position of {v:e} m is beyond the 100 m a camera sees"
        ));
    }
    let z = Vector3::new(p[0], p[1], p[2]);
    Ok((t_s, p.iter().all(|v| v.is_finite()).then_some(z)))
}

pub fn run(a: PredictArgs) -> anyhow::Result<i32> {
    anyhow::ensure!(
        (0.0..=5.0).contains(&a.plane_z_m),
        "--plane-z-m must be a height from 0 to 5 m"
    );
    let mut ballistic = BallisticConfig::default();
    if let Some(g) = &a.gravity_mps2 {
        anyhow::ensure!(
            g.len() == 3,
            "--gravity-mps2 takes three numbers, x,y,z (for example 0,0,-9.81)"
        );
        let g = Vector3::new(g[0], g[1], g[2]);
        anyhow::ensure!(
            g.iter().all(|v: &f64| v.is_finite()) && (5.0..=15.0).contains(&g.norm()),
            "--gravity-mps2 must be a finite vector about 9.81 m/s^2 long (5 to 15)"
        );
        ballistic.gravity_mps2 = g;
    }
    if let Some(path) = &a.camera {
        let cam = CameraModel::load(path).map_err(|m| anyhow::anyhow!("{m}"))?;
        ballistic.camera_m = Some(cam.camera_to_world.translation.vector);
    }
    let mut csv = skyshow::csv::Csv::open(&a.meas, &["t_s", "x_m", "y_m", "z_m"])?;
    // Every row first: the direction toward the figure may come from them.
    // Measurement times obey the rule of every frame time (finite,
    // increasing, within a day).
    let mut rows: Vec<(f64, Option<Vector3<f64>>)> = Vec::new();
    let mut times = skyshow::stamps::FrameTimes::new();
    while let Some((_, fields)) = csv.next_row()? {
        times
            .check_text(&fields[0])
            .map_err(|e| csv.error(format!("t_s: {e}")))?;
        rows.push(parse_row(&fields).map_err(|e| csv.error(e))?);
    }
    let mut config = TrackerConfig::new(a.plane_z_m);
    if let Some(v) = &a.toward_figure {
        anyhow::ensure!(
            v.len() == 2,
            "--toward-figure takes two numbers, x,y (for example -1,0)"
        );
        let d = Vector3::new(v[0], v[1], 0.0);
        anyhow::ensure!(
            d.iter().all(|x| x.is_finite()) && d.norm() > 1e-6,
            "--toward-figure must be a horizontal direction x,y, not zero"
        );
        config.toward_figure = d.normalize();
    }
    config.start_min_x_m = a.thrower_from_m;
    let seen_along = |toward: &Vector3<f64>| {
        let mut seen = Seen::default();
        for (t_s, z) in &rows {
            if let Some(p) = z {
                seen.add(*t_s, *p, toward);
            }
        }
        seen
    };
    let estimator = a.estimator;
    let pass = |config: &TrackerConfig, learned: Option<Learned>| {
        let built = match learned {
            Some(l) => Box::new(BallisticEkf::new(ballistic).with_learner(FrameLearner::fixed(l))),
            None => estimator.build(ballistic),
        };
        let mut tracker = ThrowTracker::new(*config, built);
        let mut predicted = false;
        let out: Vec<serde_json::Value> = rows
            .iter()
            .map(|&(t_s, z)| {
                let o = tracker.step(t_s, z);
                let mut row = json!({"t_s": t_s});
                if let Some(n) = o.throw {
                    row["throw"] = json!(n);
                }
                if o.active
                    && let Some(p) = o.prediction
                {
                    row["t_catch_s"] = json!(p.t_catch_s);
                    row["x_m"] = json!(p.x_m);
                    row["y_m"] = json!(p.y_m);
                    row["frozen"] = json!(p.frozen);
                    predicted = true;
                }
                row
            })
            .collect();
        (out, predicted, tracker.estimator().learned())
    };
    let (mut out_rows, mut predicted, mut learned) = pass(&config, None);
    let mut seen = seen_along(&config.toward_figure);
    // Not told the direction, no throw found, and the balls fly another way
    // than Sky's guests throw: try the way they fly, and say so.
    if !predicted
        && a.toward_figure.is_none()
        && let Some(dir) = seen.direction()
        && dir.dot(&config.toward_figure) < 0.7
    {
        errln!(
            "skyshow predict: {}: no throw toward {:.2},{:.2}, but the balls move toward {:.2},{:.2}: taking that as the direction toward the figure (--toward-figure sets it)",
            a.meas.display(),
            config.toward_figure.x + 0.0,
            config.toward_figure.y + 0.0,
            dir.x + 0.0,
            dir.y + 0.0
        );
        config.toward_figure = dir;
        (out_rows, predicted, learned) = pass(&config, None);
        seen = seen_along(&dir);
    }
    // Learnt from the whole file: predict every throw again with it.
    if let Some(l) = learned.filter(|l| l.throws > 0)
        && a.learn == LearnFrom::File
        && estimator == EstimatorKind::Skyshow
    {
        (out_rows, predicted, _) = pass(&config, Some(l));
    }
    if let Some(l) = learned.filter(|l| l.throws > 0) {
        let g = l.gravity_mps2;
        let noise = match (l.sigma_along_m, l.sigma_across_m, ballistic.camera_m) {
            (Some(along), Some(across), Some(_)) => format!(
                "; noise {:.1} cm along the camera's rays, {:.1} cm across",
                along * 100.0,
                across * 100.0
            ),
            (Some(along), Some(across), None) => format!(
                "; noise {:.1} cm (no --camera: not shaped along its rays)",
                ((along * along + 2.0 * across * across) / 3.0).sqrt() * 100.0
            ),
            _ => String::new(),
        };
        // Gravity is 9.81 m/s^2 long everywhere: much else is wrong units
        // (or not throws).
        let length = if (g.norm() - 9.81).abs() > 0.5 {
            format!(
                "; gravity should be about 9.81 m/s^2 long, not {:.2}: are the times in seconds and the positions in metres?",
                g.norm()
            )
        } else {
            String::new()
        };
        errln!(
            "skyshow predict: learnt from {} throws ({}): gravity {:.2},{:.2},{:.2} m/s^2, {:.2} degrees from -z{noise}{length}",
            l.throws,
            match a.learn {
                LearnFrom::File => "the whole file, before predicting",
                LearnFrom::Online => "each from those before it",
            },
            g.x,
            g.y,
            g.z,
            g.angle(&-Vector3::z()).to_degrees()
        );
    }
    let toward = config.toward_figure;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for row in &out_rows {
        if let Err(e) = writeln!(out, "{row}") {
            // A closed pipe (`| head`) ends the output quietly.
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                return Ok(0);
            }
            return Err(e.into());
        }
    }
    if !predicted {
        errln!(
            "skyshow predict: {}: {}",
            a.meas.display(),
            seen.explain(&a, &toward)
        );
    }
    Ok(0)
}
