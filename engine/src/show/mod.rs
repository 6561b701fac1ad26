//! Shows: game modes and behaviours as YAML state graphs with Rhai scripts.
//!
//! A show file (`shows/*.yaml`, schema `docs/schema/show.schema.json`)
//! names its figure, script, parameters (units in their names), the
//! animations it uses, its states and its initial and fallback states. A
//! state has `enter`, `tick` and `exit` script functions, the animations it
//! plays on entry (one at random with `play_one_of`), its gaze, and its
//! transitions, checked in order each tick: on an engine event, after a time
//! in the state (`after_s`), at a time relative to the predicted catch
//! (`after_catch_s`), each optionally guarded by a Rhai expression, to a
//! state or to one of several at random. `use:` copies another state's
//! settings, so similar states stay short. `tags:` say what a state means
//! to the tools that read the show (the experiments find the show's miss
//! and catch verdicts by them, [`Show::states_tagged`]).
//!
//! [`Show::load`] parses, validates and compiles everything and reports
//! every problem as `file:line:col: error: ...`. [`runtime::ShowRuntime`]
//! runs a loaded show as the loop's controller.
//!
//! `vars:` are the show's memory: values set on transitions and on
//! entering or leaving states (`vars.rs`).
//!
//! The files: `file.rs` the format as written (and its JSON schema),
//! `load/` loading and validation, `vars.rs` the vars, their values and
//! sets, `graph.rs` the dot and Mermaid export,
//! `layout.rs` the laid-out graph as SVG (the rehearsal view draws it);
//! this file the validated types.

mod file;
mod graph;
pub mod layout;
mod load;
pub mod reload;
pub mod runtime;
pub mod script;
mod unused;
pub mod vars;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use crate::animation::Clip;
use crate::animation::gaze::GazeTarget;
use crate::figure::{Figure, IkKind};
use crate::ik::Calibration;
use crate::prediction::EstimatorKind;

use script::ScriptHost;

pub use file::{
    EVENTS, Number, PARAM_UNITS, PartnerFile, PartnerProfile, SetValue, ShowFile, StateFile,
    Targets, TransitionFile, VariantFile, caps,
};

/// What fires a transition.
#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    Event(String),
    AfterS(f64),
    AfterCatchS(f64),
    /// Only the guard.
    Always,
}

impl Trigger {
    /// The trigger in words: an event's name, `after 2 s`, `CATCH +0.3 s`
    /// (`catch` names the catch-relative trigger: `catch time` on the
    /// console and in the view, `catch` in drawings), `when` for a guard
    /// alone.
    pub fn text(&self, catch: &str) -> String {
        match self {
            Trigger::Event(e) => e.clone(),
            Trigger::AfterS(s) => format!("after {s} s"),
            Trigger::AfterCatchS(s) => format!("{catch} {s:+} s"),
            Trigger::Always => "when".to_string(),
        }
    }
}

/// A validated transition.
#[derive(Debug, Clone)]
pub struct Transition {
    pub trigger: Trigger,
    pub guard: Option<(String, rhai::AST)>,
    pub to: Vec<String>,
    /// Where it is written, for messages.
    pub at: String,
    /// The group whose transition it is, if it is a group's (written once,
    /// in `groups:`, for every member).
    pub group: Option<String>,
    /// The vars it sets when it fires (`set:`).
    pub set: Vec<vars::VarSet>,
}

/// A group of states that share transitions (`groups:`). A member's
/// transitions are tried in this order: its outermost group's, ..., its
/// own group's, then its own: a group's transitions interrupt its members.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// The states and groups it lists, in the order written.
    pub members: Vec<String>,
    /// Every state in it (its groups' too), in the order written.
    pub states: Vec<String>,
}

/// A validated state.
#[derive(Debug, Clone)]
pub struct State {
    pub name: String,
    pub enter: Option<String>,
    pub tick: Option<String>,
    pub exit: Option<String>,
    pub play: Vec<String>,
    pub play_one_of: Vec<String>,
    pub gaze: GazeTarget,
    pub body_follows: bool,
    pub on: Vec<Transition>,
    /// The state's tags (`tags:`, then its group's), in the order written.
    pub tags: Vec<String>,
    /// The group it is in directly, if any.
    pub group: Option<String>,
    /// The vars set on entering it and on leaving it.
    pub set_on_enter: Vec<vars::VarSet>,
    pub set_on_exit: Vec<vars::VarSet>,
}

/// A loaded, validated show.
pub struct Show {
    pub name: String,
    pub path: PathBuf,
    pub figure: Arc<Figure>,
    pub calibration: Arc<Calibration>,
    pub perception_path: PathBuf,
    /// The ball pipeline's settings (the ball's size, mass and drag too).
    pub perception: crate::perception::PerceptionConfig,
    /// The camera (`camera:`): the pipeline's geometry, the prediction's
    /// noise shape, and where the simulator's camera stands.
    pub camera: crate::perception::CameraModel,
    pub ik: IkKind,
    pub estimator: EstimatorKind,
    pub colors: Vec<String>,
    pub initial: String,
    pub fallback: String,
    /// The numbers among the parameters.
    pub params: Vec<(String, f64)>,
    /// The yes/no parameters and the choices (script constants too).
    pub flags: Vec<(String, bool)>,
    pub choices: Vec<(String, String)>,
    /// The show's vars, in name order.
    pub vars: Vec<vars::VarDef>,
    /// The variant it was loaded as, if any.
    pub variant: Option<String>,
    /// The variants the show file defines.
    pub variant_names: Vec<String>,
    pub clips: BTreeMap<String, Clip>,
    /// Shared, so the tick can hold a state while it changes the runtime.
    pub states: BTreeMap<String, Arc<State>>,
    /// The groups of states.
    pub groups: BTreeMap<String, Group>,
    /// The simulated partner the show is written for (`partner:`).
    pub partner: Option<PartnerFile>,
    pub script: ScriptHost,
    /// Every file the show was built from (for hot reload).
    pub sources: Vec<PathBuf>,
    /// For a show built by a hot reload: its files whose contents differ
    /// from the version it replaces (new files included), in `sources`
    /// order. Empty for a show loaded at the start.
    pub changed: Vec<PathBuf>,
    /// What the show declares and never uses (`skyshow check` says).
    pub warnings: crate::diag::Diagnostics,
}
impl Show {
    /// The names of the states tagged `tag` (`tags:` in the show file), in
    /// name order.
    pub fn states_tagged(&self, tag: &str) -> Vec<&str> {
        self.states
            .values()
            .filter(|s| s.tags.iter().any(|t| t == tag))
            .map(|s| s.name.as_str())
            .collect()
    }
}
