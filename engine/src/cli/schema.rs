//! `skyshow schema KIND`: JSON schemas generated from the Rust types, so
//! editors autocomplete and flag mistakes in the files people write.

use clap::{Args, ValueEnum};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Kind {
    /// A figure file (shows/figures/*.yaml).
    Figure,
    /// The ball pipeline's settings (shows/perception.yaml).
    Perception,
    /// A show file (shows/*.yaml).
    Show,
    /// A keyframe animation (animations/*.yaml).
    Animation,
    /// A behaviour scenario (`skyshow test`).
    Scenario,
    /// A camera's intrinsics and pose (shows/camera.yaml, recorded sequences).
    Camera,
    /// Which DMX channels carry which joint (shows/figures/*.patch.yaml).
    Patch,
}

#[derive(Debug, Args)]
pub struct SchemaArgs {
    /// Which format.
    pub kind: Kind,
}

pub fn run(a: SchemaArgs) -> anyhow::Result<i32> {
    let schema = match a.kind {
        Kind::Figure => schemars::schema_for!(skyshow::figure::FigureFile),
        Kind::Perception => schemars::schema_for!(skyshow::perception::PerceptionFile),
        Kind::Show => schemars::schema_for!(skyshow::show::ShowFile),
        Kind::Animation => schemars::schema_for!(skyshow::animation::ClipFile),
        Kind::Scenario => schemars::schema_for!(skyshow::lab::scenario::ScenarioFile),
        Kind::Camera => schemars::schema_for!(skyshow::perception::camera::CameraFile),
        Kind::Patch => schemars::schema_for!(skyshow::output::patch::PatchFile),
    };
    outln!("{}", serde_json::to_string_pretty(&schema)?);
    Ok(0)
}
