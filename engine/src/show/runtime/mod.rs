//! A running show: the loop's controller.
//!
//! Each tick, in order: the prediction stage takes the new observations;
//! the engine's events are raised (`ball_incoming`, `catch_time`,
//! `ball_below_plane`, `ball_behind`, `ball_lost`, `throw_ended`,
//! `ball_dropped`, `animation_done`); the
//! current state's transitions are tried in order (the first that fires
//! wins: `exit()`, then the new state's animations, gaze and `enter()`); the
//! state's `tick()` runs; then the pose is built: the base pose, the arm from
//! the IK for the script's hand target, the fingers, the animation layers,
//! and the gaze on the eyes, neck and body where no animation plays. The
//! envelope comes after, in the loop.
//!
//! A script that fails or runs away sends the show to its fallback state and
//! the error, with its file:line:col, to the console; the tick completes.
//! [`ShowRuntime::swap`] replaces the show on a tick boundary (hot reload),
//! keeping the active state by name, and timers and animations running.
//!
//! This file holds [`ShowRuntime`] and its tick (the order above); the
//! stages are beside it: `events.rs` (observations to the prediction stage
//! and the engine's events, scenario injections), `hand.rs` (whether the
//! hand holds the ball, and its drop), `transitions.rs` (trying
//! the transitions, leaving and entering states, the fallback),
//! `bridge.rs` (the calls into the Rhai script: its inputs, what it asks
//! for, its errors said once) and `pose.rs` (the pose: base, IK arm with the
//! torso-twist search, fingers, animations, procedural joints, gaze).

mod bridge;
mod events;
mod hand;
mod pose;
mod transitions;

use nalgebra::Vector3;

use crate::animation::Player;
use crate::animation::gaze::{Gaze, GazeConfig, GazeTarget};
use crate::figure::Pose;
use crate::prediction::{BallisticConfig, Predictor};
use crate::rng::RandomStream;
use crate::runtime::{Controller, TickInput, TickOutput};

use super::Show;
use bridge::Repeated;
use pose::ReachMemo;

pub use transitions::{Explained, FALLBACK_HOLD_S, Waiting, WhyNot, reason_text};

/// A line for the console and the log.
#[derive(Debug, Clone, PartialEq)]
pub struct ShowMessage {
    pub t_s: f64,
    pub text: String,
}

/// A transition that happened: when, between which states, and what
/// decided it.
#[derive(Debug, Clone, PartialEq)]
pub struct LastTransition {
    pub t_s: f64,
    pub from: String,
    pub to: String,
    /// The trigger (an event, `after 2 s`, `catch time +0.3 s`, `guard`),
    /// or `start`, `script error`, `reload`.
    pub why: String,
    /// Where the transition is written (`file:line:col`), if in the show.
    pub at: Option<String>,
    /// The guard's text, if it had one (it held: the transition fired).
    pub guard: Option<String>,
    /// The miss cues set when it fired (`ball_below_plane`, `ball_behind`,
    /// `ball_lost`).
    pub cues: Vec<&'static str>,
    /// The tags of the state it went to (`miss`, `caught`, ...).
    pub to_tags: Vec<String>,
    /// The show's vars once it fired (every `set:` of it applied), by
    /// name, as written for a person.
    pub vars: Vec<(String, String)>,
}

/// What the show is looking at and aiming for this tick, for recordings
/// and views.
#[derive(Debug, Clone, PartialEq)]
pub struct ShowView {
    pub state: String,
    /// The ball the tracker follows, world frame, metres.
    pub ball_m: Option<Vector3<f64>>,
    /// The tracked throw's predicted catch on the plane, if any.
    pub catch: Option<crate::prediction::CatchPrediction>,
    pub plane_z_m: f64,
    /// Where the IK sends the palm this tick.
    pub hand_target_m: Option<Vector3<f64>>,
    pub guest_m: Option<Vector3<f64>>,
}

/// Runs a [`Show`].
pub struct ShowRuntime {
    pub show: Show,
    predictor: Predictor,
    player: Player,
    gaze: Gaze,
    gaze_target: GazeTarget,
    state: String,
    state_since_s: f64,
    hand_target: Option<Vector3<f64>>,
    /// Where the IK is sent this tick: follows `hand_target` at most at the
    /// figure's positioning speed (a filtered step, paper II-E).
    hand_cmd_m: Option<Vector3<f64>>,
    /// How far the script lets the torso twist to reach a target (0: the
    /// arm alone, as the paper).
    twist_allow_rad: f64,
    /// The most twist the script has allowed so far (for reports).
    pub twist_allowed_max_rad: f64,
    twist_joint: Option<crate::figure::JointId>,
    /// The last reach query and its answer: the same catch point is asked
    /// about by every guard and script call in a tick.
    reach_memo: std::cell::Cell<Option<ReachMemo>>,
    fingers: f64,
    base: Pose,
    rng: RandomStream,
    colors: Vec<String>,
    colors_changed: bool,
    // What the world looks like to the show this tick.
    ball_m: Option<Vector3<f64>>,
    guest_m: Option<Vector3<f64>>,
    catch: Option<crate::prediction::CatchPrediction>,
    throw_active: bool,
    /// Whether the throw's latest catch prediction was within the IK's
    /// reach (kept after the throw, for attributing a miss).
    last_reachable: Option<bool>,
    incoming_raised: bool,
    catch_time_raised: bool,
    cues: crate::prediction::Cues,
    /// Console lines not yet taken.
    pub messages: Vec<ShowMessage>,
    /// Where the transition being fired is written and its guard (set
    /// while it fires).
    firing: Option<(String, Option<String>)>,
    pub last_transition: Option<LastTransition>,
    /// Every transition so far, if `keep_history` (experiments and
    /// reports; off by default, so a long run does not grow).
    pub history: Vec<LastTransition>,
    pub keep_history: bool,
    /// Whether to say, each tick, why each of the current state's
    /// transitions did not fire (the rehearsal view; a guard that held
    /// false has the values it read evaluated once more).
    pub explain: bool,
    /// The last tick's answer, when `explain` is set (until taken).
    pub explained: Option<Explained>,
    /// How many throws the tracker has started (numbers them for
    /// [`ShowRuntime::catch_prediction`]).
    pub throws_tracked: u64,
    pub script_errors: u64,
    pub transitions: u64,
    /// The show's version: 0 as started, one more for each accepted
    /// reload (the number the rehearsal view shows).
    pub version: u64,
    /// Events injected by a scenario, raised on the next tick.
    injected: Vec<&'static str>,
    /// Procedural animation: joints a script holds at a value.
    procedural: std::collections::BTreeMap<String, f64>,
    /// A reload brought a new figure file: handed to the loop with the next
    /// tick's pose, so the envelope takes its limits.
    figure_changed: Option<std::sync::Arc<crate::figure::Figure>>,
    /// The last script error said, and how often it came again since.
    repeated: Option<Repeated>,
    /// After a script error the show stays in its fallback until then.
    fallback_hold_until_s: f64,
    /// The `set:` of the transition being fired (taken by `switch`).
    firing_set: Vec<crate::show::vars::VarSet>,
    /// Refused var values already said (each is said once).
    var_said: std::collections::BTreeSet<String>,
    /// Whether the figure believes its hand holds the ball (`hand.rs`).
    held: bool,
    /// The tracked throw may still become a held ball (once per throw).
    catch_armed: bool,
}

impl ShowRuntime {
    pub fn new(show: Show, seed: u64) -> ShowRuntime {
        let figure = show.figure.clone();
        let mut ballistic = BallisticConfig {
            camera_m: Some(show.camera.camera_to_world.translation.vector),
            drag_k_per_m: show.perception.ball.drag_k_per_m(),
            ..BallisticConfig::default()
        };
        if let Some(g) = show.calibration.gravity_mps2 {
            ballistic.gravity_mps2 = Vector3::from(g);
        }
        let predictor = Predictor::new(show.estimator, show.calibration.plane_z_m, ballistic);
        let base = figure
            .pose("ready")
            .cloned()
            .unwrap_or_else(|| figure.rest_pose());
        let state = show.initial.clone();
        let colors = show.colors.clone();
        let mut rt = ShowRuntime {
            predictor,
            player: Player::default(),
            gaze: Gaze::new(&figure, GazeConfig::default()),
            gaze_target: GazeTarget::User,
            state: state.clone(),
            state_since_s: 0.0,
            hand_target: None,
            hand_cmd_m: None,
            twist_allow_rad: 0.0,
            twist_allowed_max_rad: 0.0,
            twist_joint: figure.joint_id("torso_twist"),
            reach_memo: std::cell::Cell::new(None),
            fingers: 0.1,
            base,
            rng: RandomStream::new(seed, "show"),
            colors,
            colors_changed: true,
            ball_m: None,
            guest_m: None,
            catch: None,
            throw_active: false,
            last_reachable: None,
            incoming_raised: false,
            catch_time_raised: false,
            cues: Default::default(),
            messages: Vec::new(),
            firing: None,
            throws_tracked: 0,
            last_transition: None,
            history: Vec::new(),
            keep_history: false,
            explain: false,
            explained: None,
            script_errors: 0,
            transitions: 0,
            version: 0,
            injected: Vec::new(),
            procedural: Default::default(),
            figure_changed: None,
            repeated: None,
            fallback_hold_until_s: f64::NEG_INFINITY,
            firing_set: Vec::new(),
            var_said: Default::default(),
            held: false,
            catch_armed: false,
            show,
        };
        rt.enter(&state, 0.0, "start");
        rt
    }

    /// The anticipated catch of the throw being tracked (the latest
    /// prediction; frozen in the last 66 ms), if a throw is being tracked.
    pub fn catch_prediction(&self) -> Option<crate::prediction::CatchPrediction> {
        self.catch.filter(|_| self.throw_active)
    }

    /// The ball colours the show has perception look for now.
    pub fn colors(&self) -> &[String] {
        &self.colors
    }

    /// The current state's name.
    pub fn state(&self) -> &str {
        &self.state
    }

    /// What the show sees and aims for now.
    pub fn view(&self) -> ShowView {
        ShowView {
            state: self.state.clone(),
            ball_m: self.ball_m,
            catch: self.catch_prediction(),
            plane_z_m: self.show.calibration.plane_z_m,
            hand_target_m: self.hand_cmd_m,
            guest_m: self.guest_m,
        }
    }

    /// The miss cues set now.
    fn cue_names(&self) -> Vec<&'static str> {
        let c = &self.cues;
        [
            (c.ball_below_plane, "ball_below_plane"),
            (c.ball_behind, "ball_behind"),
            (c.ball_lost, "ball_lost"),
        ]
        .into_iter()
        .filter_map(|(set, name)| set.then_some(name))
        .collect()
    }

    /// Replaces the show (a hot reload) between ticks: the state is kept by
    /// name (or the fallback, if it is gone), timers and animations go on.
    /// What the prediction has learnt of the session (gravity in the
    /// camera's frame, the noise), if its estimator learns.
    pub fn learned(&self) -> Option<crate::prediction::learn::Learned> {
        self.predictor.tracker.estimator().learned()
    }

    pub fn swap(&mut self, mut show: Show, now_s: f64) {
        let keep = show.states.contains_key(&self.state);
        self.version += 1;
        let what = reload_what(self.version, &show.changed);
        // The vars go on by name (docs/SHOWS.md, "Vars across a reload").
        let (values, carried) =
            crate::show::vars::carry_over(&self.show.script.var_values(), &show.vars);
        show.script.set_var_values(values);
        let vars = carried
            .describe()
            .map_or_else(String::new, |v| format!("; {v}"));
        let note = if keep {
            format!("show reloaded ({what}); staying in `{}`{vars}", self.state)
        } else {
            format!(
                "show reloaded ({what}); state `{}` is gone, going to the fallback `{}`{vars}",
                self.state, show.fallback
            )
        };
        let fallback = show.fallback.clone();
        let changes = crate::envelope::limit_changes(&self.show.figure, &show.figure);
        self.show = show;
        // The new show may bring another calibration, IK or figure file.
        self.reach_memo.set(None);
        let figure = self.show.figure.clone();
        self.base = figure
            .pose("ready")
            .cloned()
            .unwrap_or_else(|| figure.rest_pose());
        self.twist_joint = figure.joint_id("torso_twist");
        self.figure_changed = Some(figure);
        self.say(now_s, note);
        if !changes.is_empty() {
            let list: Vec<String> = changes.iter().map(ToString::to_string).collect();
            self.say(
                now_s,
                format!(
                    "the figure's limits changed, in force from this tick: {}",
                    list.join("; ")
                ),
            );
        }
        if !keep {
            self.enter(&fallback, now_s, "reload");
        }
    }

    fn say(&mut self, t_s: f64, text: String) {
        self.messages.push(ShowMessage { t_s, text });
    }
}

/// "version 2: shows/catch.yaml changed": the version a reload brings (the
/// number the rehearsal view shows) and the files that changed for it.
fn reload_what(version: u64, changed: &[std::path::PathBuf]) -> String {
    if changed.is_empty() {
        return format!("version {version}");
    }
    let names: Vec<String> = changed
        .iter()
        .take(6)
        .map(|p| crate::diag::quote_path(p))
        .collect();
    let more = match changed.len().saturating_sub(6) {
        0 => String::new(),
        n => format!(" and {n} more"),
    };
    format!("version {version}: {}{more} changed", names.join(", "))
}

impl Controller for ShowRuntime {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let now_s = input.t_ns as f64 * 1e-9;
        let current = input.commanded.pose().clone();
        let finished = self.player.take_finished();
        let events = self.events(input, now_s, &finished);
        // Every script call of this tick shares one CPU budget.
        self.show.script.start_budget(super::script::TICK_BUDGET);

        // Transitions, in order; the first that fires wins (none while the
        // show rests in its fallback after a script error).
        self.fire_transitions(&events, now_s, &current);

        // The state's tick.
        let tick = self
            .show
            .states
            .get(&self.state)
            .and_then(|s| s.tick.clone());
        self.call(tick, now_s, &current);

        // The pose: base, IK arm, fingers, animations, gaze.
        let pose = self.compose_pose(now_s, &current);
        // What the hand holds, from the fingers asked for.
        self.update_held(&pose);
        let active_colors = if self.colors_changed {
            self.colors_changed = false;
            Some(self.colors.clone())
        } else {
            None
        };
        TickOutput {
            pose,
            active_colors,
            figure: self.figure_changed.take(),
        }
    }
}
