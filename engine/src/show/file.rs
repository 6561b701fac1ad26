//! The show file format as written: the serde structs of a show file
//! (`ShowFile`, its states, transitions and variants), from which
//! `skyshow schema show` generates `docs/schema/show.schema.json`, and the
//! format's vocabulary and limits: the engine's events, the units a
//! parameter's name may end with and their ranges, the size caps.
//!
//! Pure data, no checks: `load/` parses a file into these types and
//! validates them into a [`super::Show`]. Used also by the runtime (the
//! events) and the script host (the colour cap).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::animation::gaze::GazeTarget;
use crate::figure::IkKind;
use crate::prediction::EstimatorKind;

/// The events the engine raises for transitions.
pub const EVENTS: [(&str, &str); 8] = [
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
        "ball_dropped",
        "the figure believed its hand held the ball and the camera saw it leave (the figure's own throw is not a drop)",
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
    pub const GROUPS: usize = 100;
    /// Vars a show may have.
    pub const VARS: usize = 100;
    /// Vars one `set:` may set.
    pub const SETS: usize = 32;
    /// Words a choice parameter may take.
    pub const CHOICES: usize = 32;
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
    /// Constants for the script and the transitions: a number, whose name
    /// ends with its unit (`_s`, `_m`, `_rad`, `_mps`, ...); `true` or
    /// `false` (no unit); or a word from a list, `{choice: W, of: [...]}`.
    #[serde(default)]
    pub params: BTreeMap<String, ParamValue>,
    /// The show's memory: values that change while it runs (`set:` on
    /// transitions, `set_on_enter:` and `set_on_exit:` on states, or
    /// `set_var` in the script), written like parameters: a number (its unit
    /// at the end of its name sets its range), `true` or `false`, or one
    /// word of a list. The value given is the initial value.
    #[serde(default)]
    pub vars: BTreeMap<String, ParamValue>,
    /// Animation name to file, relative to the show file.
    #[serde(default)]
    pub animations: BTreeMap<String, String>,
    pub states: BTreeMap<String, StateFile>,
    /// The simulated partner the show is written for: `skyshow run` with
    /// the simulator's camera throws like this unless `--profile` says
    /// otherwise.
    #[serde(default)]
    pub partner: Option<PartnerFile>,
    /// Groups of states that share transitions: each member tries its own
    /// transitions first, then its group's. A state is in one group at
    /// most.
    #[serde(default)]
    pub groups: BTreeMap<String, GroupFile>,
    /// Named variations of the show (`skyshow run --variant NAME`): another
    /// IK, estimator or parameter values, for comparing methods.
    #[serde(default)]
    pub variants: BTreeMap<String, VariantFile>,
}

/// The simulated partner as written.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PartnerFile {
    /// How the partner throws: `novice` (one red ball, near the hand),
    /// `expert` (over the catching region), `juggler` (three coloured
    /// balls in a fixed pattern), `mixed` (the paper's third novice, two
    /// thirds expert).
    pub profile: PartnerProfile,
    /// Seconds between throws (default: the profile's own).
    #[serde(default)]
    pub interval_s: Option<f64>,
}

/// The simulator's thrower profiles, by name (the simulator maps them; the
/// show only names one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PartnerProfile {
    Novice,
    Expert,
    Juggler,
    Mixed,
}

impl std::fmt::Display for PartnerProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PartnerProfile::Novice => "novice",
            PartnerProfile::Expert => "expert",
            PartnerProfile::Juggler => "juggler",
            PartnerProfile::Mixed => "mixed",
        })
    }
}

/// A group of states as written.
#[derive(Debug, Clone, Default, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GroupFile {
    /// The states in the group.
    pub states: Vec<String>,
    /// Transitions every member has, tried after the member's own.
    #[serde(default)]
    pub on: Vec<TransitionFile>,
    /// Tags every member has (besides its own).
    #[serde(default)]
    pub tags: Vec<String>,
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
    pub params: BTreeMap<String, ParamValue>,
}

/// A parameter's value as written.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// A number; the parameter's name ends with its unit.
    Number(f64),
    /// Yes or no (`true`, `false`); the name has no unit.
    Flag(bool),
    /// One word of a list: `{choice: overhand, of: [underhand, overhand]}`.
    Choice { choice: String, of: Vec<String> },
}

impl ParamValue {
    /// What kind of value it is, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            ParamValue::Number(_) => "a number",
            ParamValue::Flag(_) => "true or false",
            ParamValue::Choice { .. } => "a choice",
        }
    }
}

impl<'de> Deserialize<'de> for ParamValue {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        const EXPECTED: &str =
            "a number (its unit in the name), true or false, or {choice: WORD, of: [WORDS]}";
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = ParamValue;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(EXPECTED)
            }
            fn visit_f64<E>(self, v: f64) -> Result<ParamValue, E> {
                Ok(ParamValue::Number(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<ParamValue, E> {
                Ok(ParamValue::Number(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<ParamValue, E> {
                Ok(ParamValue::Number(v as f64))
            }
            fn visit_bool<E>(self, v: bool) -> Result<ParamValue, E> {
                Ok(ParamValue::Flag(v))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ParamValue, E> {
                Err(E::custom(format!(
                    "`{v}` is a word: a parameter is {EXPECTED} (quotes make `\"true\"` a word too)"
                )))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<ParamValue, A::Error> {
                #[derive(Deserialize)]
                #[serde(deny_unknown_fields)]
                struct Choice {
                    choice: String,
                    of: Vec<String>,
                }
                let c = Choice::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(ParamValue::Choice {
                    choice: c.choice,
                    of: c.of,
                })
            }
        }
        d.deserialize_any(V)
    }
}

// The schema of `ParamValue` (its `Deserialize` is written by hand, for
// its messages).
/// A parameter: a number (its unit at the end of its name), `true` or
/// `false`, or one word of a list, `{choice: WORD, of: [WORDS]}`.
#[derive(JsonSchema)]
#[serde(untagged)]
#[allow(dead_code)]
enum ParamValueSchema {
    Number(f64),
    Flag(bool),
    Choice { choice: String, of: Vec<String> },
}

impl JsonSchema for ParamValue {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "ParamValue".into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        ParamValueSchema::json_schema(generator)
    }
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
    /// Vars set on entering the state (after the transition's `set:`,
    /// before `enter()`): var name to a value or an expression.
    #[serde(default)]
    pub set_on_enter: BTreeMap<String, SetValue>,
    /// Vars set on leaving the state (after `exit()`, before the
    /// transition's `set:`).
    #[serde(default)]
    pub set_on_exit: BTreeMap<String, SetValue>,
}

/// A var's new value as written: a number, `true` or `false`, or a Rhai
/// expression over vars, parameters and the readers
/// (`"misses_in_row_count + 1"`; a choice's word is a string: `"'cross'"`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum SetValue {
    Number(f64),
    Flag(bool),
    Expr(String),
}

impl SetValue {
    /// The value as an expression's text.
    pub fn expression(&self) -> String {
        match self {
            SetValue::Number(x) => {
                let t = format!("{x}");
                if t.contains(['.', 'e', 'E', 'i', 'N']) {
                    t
                } else {
                    format!("{t}.0")
                }
            }
            SetValue::Flag(b) => b.to_string(),
            SetValue::Expr(e) => e.clone(),
        }
    }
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

/// The schema of an event name: one of [`EVENTS`], each described.
fn event_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    let names: Vec<&str> = EVENTS.iter().map(|e| e.0).collect();
    let about: Vec<&str> = EVENTS.iter().map(|e| e.1).collect();
    let description = format!(
        "An engine event: {}",
        EVENTS
            .iter()
            .map(|e| format!("`{}` ({})", e.0, e.1))
            .collect::<Vec<_>>()
            .join("; ")
    );
    schemars::json_schema!({
        "description": description,
        "type": "string",
        "enum": names,
        "enumDescriptions": about,
    })
}

/// A transition as written.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TransitionFile {
    #[schemars(schema_with = "event_schema")]
    pub event: Option<String>,
    pub after_s: Option<Number>,
    pub after_catch_s: Option<Number>,
    /// A Rhai expression that must be true.
    pub guard: Option<String>,
    pub to: Targets,
    /// Vars set when it fires (after the state left's `set_on_exit:`,
    /// before the state entered's `set_on_enter:`).
    #[serde(default)]
    pub set: BTreeMap<String, SetValue>,
}
