//! The show file format as written: the serde structs of a show file
//! (`ShowFile`, its states, transitions and variants), from which
//! `skyshow schema show` generates `docs/schema/show.schema.json`, and the
//! format's vocabulary and limits: the engine's events, the units a
//! parameter's name may end with and their ranges, the size caps.
//!
//! Pure data, no checks: `load.rs` parses a file into these types and
//! validates them into a [`super::Show`]. Used also by the runtime (the
//! events) and the script host (the colour cap).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::animation::gaze::GazeTarget;
use crate::figure::IkKind;
use crate::prediction::EstimatorKind;

/// The events the engine raises for transitions.
pub const EVENTS: [(&str, &str); 7] = [
    (
        "ball_incoming",
        "a throw toward the figure has a predicted catch",
    ),
    ("catch_time", "the predicted catch time has come"),
    (
        "ball_below_plane",
        "the ball was seen below the catching plane after the catch time",
    ),
    ("ball_behind", "the ball was seen behind the figure"),
    (
        "ball_lost",
        "the ball went out of sight after the catch time, moving (not at rest in the hand)",
    ),
    (
        "throw_ended",
        "the throw's ball is no longer in flight (caught, dropped, lost)",
    ),
    (
        "animation_done",
        "an animation the state played has finished",
    ),
];

/// Units a parameter's name may end with, and the range of its values.
pub const PARAM_UNITS: [(&str, f64, f64); 9] = [
    ("_s", 0.0, 3600.0),
    ("_m", 0.0, 100.0),
    (
        "_rad",
        -4.0 * std::f64::consts::PI,
        4.0 * std::f64::consts::PI,
    ),
    ("_mps", 0.0, 100.0),
    ("_mps2", 0.0, 1000.0),
    ("_hz", 0.0, 1000.0),
    ("_frac", 0.0, 1.0),
    ("_deg", -720.0, 720.0),
    ("_count", 0.0, 1e6),
];

/// Size caps of a show file.
pub mod caps {
    pub const STATES: usize = 1000;
    pub const TRANSITIONS_PER_STATE: usize = 64;
    pub const PARAMS: usize = 500;
    pub const ANIMATIONS: usize = 500;
    pub const VARIANTS: usize = 32;
    pub const COLORS: usize = 16;
    /// States a transition may pick from at random.
    pub const TARGETS: usize = 32;
    /// Tags on one state.
    pub const TAGS_PER_STATE: usize = 16;
}

/// A show file as written.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShowFile {
    /// The show's name.
    pub show: String,
    /// The figure file, relative to the show file.
    pub figure: String,
    /// The IK calibration, relative to the show file.
    pub calibration: String,
    /// The ball pipeline's settings, relative to the show file.
    #[serde(default = "default_perception")]
    pub perception: String,
    /// The camera's intrinsics and pose, relative to the show file.
    #[serde(default = "default_camera")]
    pub camera: String,
    /// The Rhai script, relative to the show file.
    pub script: String,
    /// Which IK (default: the figure's).
    #[serde(default)]
    pub ik: Option<IkKind>,
    /// Which estimator (default: skyshow).
    #[serde(default)]
    pub estimator: Option<EstimatorKind>,
    /// Ball colours perception looks for at the start.
    #[serde(default = "default_colors")]
    pub colors: Vec<String>,
    pub initial: String,
    /// Where the show goes when a script fails.
    pub fallback: String,
    /// Numbers for the script (constants there) and the transitions; each
    /// name ends with its unit (`_s`, `_m`, `_rad`, `_mps`, ...).
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Animation name to file, relative to the show file.
    #[serde(default)]
    pub animations: BTreeMap<String, String>,
    pub states: BTreeMap<String, StateFile>,
    /// Named variations of the show (`skyshow run --variant NAME`): another
    /// IK, estimator or parameter values, for comparing methods.
    #[serde(default)]
    pub variants: BTreeMap<String, VariantFile>,
}

/// A variant as written: what it changes.
#[derive(Debug, Clone, Default, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VariantFile {
    #[serde(default)]
    pub ik: Option<IkKind>,
    #[serde(default)]
    pub estimator: Option<EstimatorKind>,
    /// New values for parameters the show defines.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
}

fn default_perception() -> String {
    "perception.yaml".into()
}
fn default_camera() -> String {
    "camera.yaml".into()
}
fn default_colors() -> Vec<String> {
    vec!["red".into()]
}

/// A state as written.
#[derive(Debug, Clone, Default, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StateFile {
    /// Copy every unset field from this state.
    #[serde(default, rename = "use")]
    pub use_: Option<String>,
    pub enter: Option<String>,
    pub tick: Option<String>,
    pub exit: Option<String>,
    /// Animations started on entry.
    #[serde(default)]
    pub play: Vec<String>,
    /// One of these, at random, on entry.
    #[serde(default)]
    pub play_one_of: Vec<String>,
    pub gaze: Option<GazeTarget>,
    /// Let the body turn toward the gaze target (waiting).
    #[serde(default)]
    pub body_follows: Option<bool>,
    #[serde(default)]
    pub on: Vec<TransitionFile>,
    /// Words that say what the state means to tools reading the show (the
    /// experiments score a `miss` state as the show's verdict "missed" and
    /// a `caught` state as "caught"); the engine does not act on them.
    #[serde(default)]
    pub tags: Vec<String>,
}

/// A number, or the name of a parameter.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum Number {
    Value(f64),
    Param(String),
}

/// One or several target states.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum Targets {
    One(String),
    /// One of these at random.
    AnyOf(Vec<String>),
}

/// A transition as written.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TransitionFile {
    pub event: Option<String>,
    pub after_s: Option<Number>,
    pub after_catch_s: Option<Number>,
    /// A Rhai expression that must be true.
    pub guard: Option<String>,
    pub to: Targets,
}
