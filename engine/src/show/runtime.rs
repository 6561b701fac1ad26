//! A running show: the loop's controller.
//!
//! Each tick, in order: the prediction stage takes the new observations;
//! the engine's events are raised (`ball_incoming`, `catch_time`,
//! `ball_below_plane`, `ball_behind`, `ball_lost`, `throw_ended`,
//! `animation_done`); the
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

use nalgebra::Vector3;

use crate::animation::gaze::{Gaze, GazeConfig, GazeTarget};
use crate::animation::{Layer, Player};
use crate::figure::Pose;
use crate::prediction::{BallisticConfig, Predictor, ThrowEvent};
use crate::rng::RandomStream;
use crate::runtime::{Controller, TickInput, TickOutput};

use super::{Show, Trigger};

/// A line for the console and the log.
#[derive(Debug, Clone, PartialEq)]
pub struct ShowMessage {
    pub t_s: f64,
    pub text: String,
}

/// The last transition.
#[derive(Debug, Clone, PartialEq)]
pub struct LastTransition {
    pub t_s: f64,
    pub from: String,
    pub to: String,
    pub why: String,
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
    pub last_transition: Option<LastTransition>,
    /// Every transition so far, if `keep_history` (experiments and
    /// reports; off by default, so a long run does not grow).
    pub history: Vec<LastTransition>,
    pub keep_history: bool,
    /// How many throws the tracker has started (numbers them for
    /// [`ShowRuntime::catch_prediction`]).
    pub throws_tracked: u64,
    pub script_errors: u64,
    pub transitions: u64,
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
}

/// How long the show stays in its fallback state after a script error.
pub const FALLBACK_HOLD_S: f64 = 1.0;

/// A script error that keeps happening.
#[derive(Debug, Clone)]
struct Repeated {
    text: String,
    first_s: f64,
    count: u64,
}

/// How long the same script error stays quiet after it is said.
const REPEAT_QUIET_S: f64 = 5.0;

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
            throws_tracked: 0,
            last_transition: None,
            history: Vec::new(),
            keep_history: false,
            script_errors: 0,
            transitions: 0,
            injected: Vec::new(),
            procedural: Default::default(),
            figure_changed: None,
            repeated: None,
            fallback_hold_until_s: f64::NEG_INFINITY,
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

    /// The current state's name.
    pub fn state(&self) -> &str {
        &self.state
    }

    /// Replaces the show (a hot reload) between ticks: the state is kept by
    /// name (or the fallback, if it is gone), timers and animations go on.
    pub fn swap(&mut self, show: Show, now_s: f64) {
        let keep = show.states.contains_key(&self.state);
        let note = if keep {
            format!("show reloaded; staying in `{}`", self.state)
        } else {
            format!(
                "show reloaded; state `{}` is gone, going to the fallback `{}`",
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

    /// Says a script error, once: the same error again within
    /// [`REPEAT_QUIET_S`] is counted, and the count said with the next
    /// different error or when the quiet time is over.
    fn say_error(&mut self, t_s: f64, text: String) {
        if let Some(r) = &mut self.repeated
            && r.text == text
            && t_s - r.first_s < REPEAT_QUIET_S
        {
            r.count += 1;
            return;
        }
        self.flush_repeats(t_s);
        self.say(t_s, text.clone());
        self.repeated = Some(Repeated {
            text,
            first_s: t_s,
            count: 0,
        });
    }

    /// Says how often the last error repeated, if it did.
    fn flush_repeats(&mut self, t_s: f64) {
        if let Some(r) = self.repeated.take()
            && r.count > 0
        {
            self.say(
                t_s,
                format!(
                    "(the error above happened {} more times in {:.1} s)",
                    r.count,
                    t_s - r.first_s
                ),
            );
        }
    }

    /// Fills the script's inputs.
    fn prime(&mut self, now_s: f64) {
        let mut c = self.show.script.ctx();
        c.now_s = now_s;
        c.state = self.state.clone();
        c.state_time_s = now_s - self.state_since_s;
        c.ball_m = self.ball_m;
        let catch = self.catch_prediction();
        c.catch_m = catch.map(|p| self.on_plane(&p));
        c.time_to_catch_s = catch.map(|p| p.t_catch_s - now_s);
        c.catch_frozen = self.catch.is_some_and(|p| p.frozen);
        c.plane_z_m = self.show.calibration.plane_z_m;
        c.catch_reachable = c.catch_m.is_some_and(|p| self.reachable(&p));
        c.catch_was_reachable = self.last_reachable.unwrap_or(false);
        c.below_plane = self.cues.ball_below_plane;
        c.behind = self.cues.ball_behind;
        c.lost = self.cues.ball_lost;
        c.guest_m = self.guest_m;
        c.throws = i64::from(self.predictor.tracker.throws());
        c.params = self.show.params.clone();
        c.playing = self.player.playing();
        if c.joint_names.is_empty() {
            c.joint_names = self
                .show
                .figure
                .joints
                .iter()
                .map(|j| j.name.clone())
                .collect();
        }
        if c.rng.is_none() {
            c.rng = Some(self.rng.clone());
        }
    }

    /// True if the IK can put the palm at `p` within the joint limits
    /// (twisting the torso as far as the script allows).
    fn reachable(&self, p: &Vector3<f64>) -> bool {
        self.twist_for(p).is_some()
    }

    /// The smallest torso twist (at most the allowed one) that brings `p`
    /// within the arm's reach; `None` if none does. The IK was calibrated
    /// with the torso straight, so a twist of theta reaches what the arm
    /// reaches at `p` turned by -theta about the body's vertical axis.
    fn twist_for(&self, p: &Vector3<f64>) -> Option<f64> {
        if let Some((q, allow, twist)) = self.reach_memo.get()
            && q == *p
            && allow == self.twist_allow_rad
        {
            return twist;
        }
        let twist = self.search_twist(p);
        self.reach_memo.set(Some((*p, self.twist_allow_rad, twist)));
        twist
    }

    /// [`Self::twist_for`] without the memo.
    fn search_twist(&self, p: &Vector3<f64>) -> Option<f64> {
        let model = self.show.calibration.model(self.show.ik);
        let fits = |theta: f64| model.within_limits(&self.show.figure, &turned(p, -theta));
        if fits(0.0) {
            return Some(0.0);
        }
        let joint_max = self.twist_joint.map_or(0.0, |j| {
            let lim = self.show.figure.joint(j);
            lim.max_rad.min(-lim.min_rad)
        });
        let steps = (self.twist_allow_rad.min(joint_max) / TWIST_STEP_RAD).floor() as usize;
        (1..=steps)
            .flat_map(|k| [k as f64 * TWIST_STEP_RAD, -(k as f64) * TWIST_STEP_RAD])
            .find(|&theta| fits(theta))
    }

    /// The catch point of a prediction, on the catching plane.
    fn on_plane(&self, p: &crate::prediction::CatchPrediction) -> Vector3<f64> {
        Vector3::new(p.x_m, p.y_m, self.show.calibration.plane_z_m)
    }

    /// Takes the script's requests.
    fn collect(&mut self, now_s: f64, current: &Pose) {
        let (set, release) = {
            let mut c = self.show.script.ctx();
            (
                std::mem::take(&mut c.set_joints),
                std::mem::take(&mut c.release_joints),
            )
        };
        for (n, v) in set {
            self.procedural.insert(n, v);
        }
        for n in release {
            self.procedural.remove(&n);
        }
        if let Some(t) = self.show.script.ctx().twist_allow_rad.take() {
            self.twist_allow_rad = t;
            self.twist_allowed_max_rad = self.twist_allowed_max_rad.max(t);
        }
        let (target, fingers, play, stop, gaze, colors, logs) = {
            let mut c = self.show.script.ctx();
            (
                c.hand_target.take(),
                c.fingers.take(),
                std::mem::take(&mut c.play),
                std::mem::take(&mut c.stop),
                c.gaze.take(),
                c.colors.take(),
                std::mem::take(&mut c.logs),
            )
        };
        if let Some(t) = target {
            self.hand_target = t;
        }
        if let Some(f) = fingers {
            self.fingers = f;
        }
        for name in stop {
            self.player.stop(&name);
        }
        for (name, rate) in play {
            match self.show.clips.get(&name) {
                Some(clip) => self.player.play_at_rate(clip, rate, now_s, current),
                None => self.say(
                    now_s,
                    format!("play(\"{name}\"): no such animation in the show"),
                ),
            }
        }
        if let Some(g) = gaze {
            self.gaze_target = g;
        }
        if let Some(c) = colors {
            self.colors = c;
            self.colors_changed = true;
        }
        for l in logs {
            self.say(now_s, format!("script: {l}"));
        }
        let dropped = std::mem::take(&mut self.show.script.ctx().logs_dropped);
        if dropped > 0 {
            self.say(
                now_s,
                format!(
                    "script: ... and {dropped} more log lines this tick (at most {} are shown)",
                    super::script::MAX_LOGS_PER_TICK
                ),
            );
        }
    }

    /// Calls a script function; a failure goes to the fallback state. Once
    /// the tick's script budget is spent, calls are skipped (false).
    fn call(&mut self, f: Option<String>, now_s: f64, current: &Pose) -> bool {
        let Some(f) = f else { return true };
        if self.show.script.budget_exhausted() {
            return false;
        }
        self.prime(now_s);
        let r = self.show.script.call(&f);
        self.collect(now_s, current);
        match r {
            Ok(_) => true,
            Err(e) => {
                self.fail_to_fallback(now_s, current, e.to_string());
                false
            }
        }
    }

    /// A script failed (`error`, located): count it, say it, and go to the
    /// fallback state, whose `enter()` gets a fresh budget of its own.
    fn fail_to_fallback(&mut self, now_s: f64, current: &Pose, error: String) {
        self.script_errors += 1;
        let fallback = self.show.fallback.clone();
        self.say_error(
            now_s,
            format!("{error}; going to the fallback state `{fallback}`"),
        );
        if self.state != fallback {
            self.show
                .script
                .start_budget(super::script::FALLBACK_BUDGET);
            self.switch(&fallback, now_s, "script error", current, false);
        }
        // Rest there a moment: a transition straight back into the state
        // that failed would fail again, tick after tick.
        self.fallback_hold_until_s = now_s + FALLBACK_HOLD_S;
    }

    fn enter(&mut self, name: &str, now_s: f64, _why: &str) {
        let current = self.base.clone();
        self.show.script.start_budget(super::script::TICK_BUDGET);
        self.switch(name, now_s, "start", &current, false);
    }

    /// Leaves the current state (`exit()` if `run_exit`) and enters `to`.
    /// An `exit()` that fails has sent the show to its fallback instead:
    /// the transition does not happen.
    fn switch(&mut self, to: &str, now_s: f64, why: &str, current: &Pose, run_exit: bool) {
        if run_exit {
            let exit = self
                .show
                .states
                .get(&self.state)
                .and_then(|s| s.exit.clone());
            if !self.call(exit, now_s, current) {
                return;
            }
        }
        let from = std::mem::replace(&mut self.state, to.to_string());
        self.state_since_s = now_s;
        self.transitions += 1;
        let t = LastTransition {
            t_s: now_s,
            from: from.clone(),
            to: to.to_string(),
            why: why.to_string(),
        };
        if self.keep_history {
            self.history.push(t.clone());
        }
        self.last_transition = Some(t);
        let Some(st) = self.show.states.get(to).cloned() else {
            return;
        };
        self.gaze_target = st.gaze;
        if st.gaze == GazeTarget::User
            && let Some(g) = self.guest_m
        {
            self.gaze.reset_to(&g);
        }
        let mut names = st.play.clone();
        if !st.play_one_of.is_empty() {
            let k = self.rng.below(st.play_one_of.len() as u64) as usize;
            names.push(st.play_one_of[k].clone());
        }
        for n in names {
            if let Some(c) = self.show.clips.get(&n) {
                self.player.play(c, now_s, current);
            }
        }
        self.say(now_s, format!("{from} -> {to} ({why})"));
        self.call(st.enter.clone(), now_s, current);
    }

    /// This tick's engine events.
    fn events(&mut self, input: &TickInput, now_s: f64, finished: &[String]) -> Vec<&'static str> {
        let mut ev = Vec::new();
        for o in input.new {
            // A head seen at a non-finite place (a bad depth reading) is
            // not seen.
            if let Some(h) = o.head_m.filter(|h| h.iter().all(|v| v.is_finite())) {
                self.guest_m = Some(h);
            }
            let candidates: Vec<Vector3<f64>> = o
                .balls
                .iter()
                .filter(|b| self.colors.contains(&b.color))
                .map(|b| b.pos_m)
                .collect();
            let (det, out) = self.predictor.observe_all(
                o.capture_ns as f64 * 1e-9,
                o.available_ns as f64 * 1e-9,
                &candidates,
            );
            self.ball_m = det;
            match out.event {
                Some(ThrowEvent::Started { .. }) => {
                    self.throws_tracked += 1;
                    self.last_reachable = None;
                    self.incoming_raised = false;
                    self.catch_time_raised = false;
                    self.cues = Default::default();
                }
                Some(ThrowEvent::Ended { .. }) => ev.push("throw_ended"),
                None => {}
            }
            if out.cues.ball_below_plane && !self.cues.ball_below_plane {
                ev.push("ball_below_plane");
            }
            if out.cues.ball_behind && !self.cues.ball_behind {
                ev.push("ball_behind");
            }
            if out.cues.ball_lost && !self.cues.ball_lost {
                ev.push("ball_lost");
            }
            self.cues = out.cues;
            self.throw_active = out.active;
            if out.active {
                self.catch = out.prediction;
                if let Some(p) = out.prediction {
                    self.last_reachable = Some(self.reachable(&self.on_plane(&p)));
                }
            }
        }
        if self.throw_active && self.catch.is_some() && !self.incoming_raised {
            self.incoming_raised = true;
            ev.push("ball_incoming");
        }
        if let Some(p) = self.catch
            && !self.catch_time_raised
            && self.incoming_raised
            && now_s >= p.t_catch_s
        {
            self.catch_time_raised = true;
            ev.push("catch_time");
        }
        if !finished.is_empty() {
            ev.push("animation_done");
        }
        ev.append(&mut self.injected);
        ev
    }

    /// Scenario tests: a throw whose catch is predicted at `t_catch_s` at
    /// (`x_m`, `y_m`) on the plane, as if perception and prediction had
    /// seen it (`ball_incoming` follows on the next tick).
    pub fn inject_throw(&mut self, t_catch_s: f64, x_m: f64, y_m: f64) {
        self.throw_active = true;
        self.catch = Some(crate::prediction::CatchPrediction {
            t_catch_s,
            x_m,
            y_m,
            frozen: false,
        });
        self.incoming_raised = false;
        self.catch_time_raised = false;
        self.cues = Default::default();
        let p = Vector3::new(x_m, y_m, self.show.calibration.plane_z_m);
        self.last_reachable = Some(self.reachable(&p));
        self.ball_m = Some(Vector3::new(
            x_m + 1.0,
            y_m,
            self.show.calibration.plane_z_m + 0.3,
        ));
    }

    /// Scenario tests: raise an engine event (and set its cue).
    pub fn inject_event(&mut self, name: &str) -> Result<(), String> {
        let known = super::EVENTS
            .iter()
            .find(|(e, _)| *e == name)
            .map(|(e, _)| *e);
        let Some(e) = known else {
            return Err(format!("unknown event `{name}`"));
        };
        match e {
            "ball_below_plane" => self.cues.ball_below_plane = true,
            "ball_behind" => self.cues.ball_behind = true,
            "ball_lost" => self.cues.ball_lost = true,
            "throw_ended" => self.throw_active = false,
            _ => {}
        }
        self.injected.push(e);
        Ok(())
    }
}

/// A reach query (catch point, allowed twist) and its answer (the twist).
type ReachMemo = (Vector3<f64>, f64, Option<f64>);

/// The torso-twist search's step.
const TWIST_STEP_RAD: f64 = 0.025;

/// `p` turned by `theta_rad` about the vertical axis through the figure's
/// root (the pelvis and torso turn about it).
fn turned(p: &Vector3<f64>, theta_rad: f64) -> Vector3<f64> {
    let (s, c) = theta_rad.sin_cos();
    Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
}

/// `from` moved toward `to` by at most `max_step_m`.
fn step_toward(from: &Vector3<f64>, to: &Vector3<f64>, max_step_m: f64) -> Vector3<f64> {
    let d = to - from;
    let n = d.norm();
    if n <= max_step_m || n == 0.0 {
        *to
    } else {
        from + d * (max_step_m / n)
    }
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
        let holding = self.state == self.show.fallback && now_s < self.fallback_hold_until_s;
        if let Some(st) = self
            .show
            .states
            .get(&self.state)
            .cloned()
            .filter(|_| !holding)
        {
            for t in &st.on {
                let fired = match &t.trigger {
                    Trigger::Event(e) => events.contains(&e.as_str()),
                    Trigger::AfterS(s) => now_s - self.state_since_s >= *s,
                    Trigger::AfterCatchS(s) => self.catch.is_some_and(|p| now_s >= p.t_catch_s + s),
                    Trigger::Always => true,
                };
                if !fired {
                    continue;
                }
                if let Some((text, guard)) = &t.guard {
                    if self.show.script.budget_exhausted() {
                        break;
                    }
                    self.prime(now_s);
                    match self.show.script.eval_guard(guard) {
                        Ok(true) => {}
                        Ok(false) => continue,
                        Err(e) if e.over_budget => {
                            self.fail_to_fallback(
                                now_s,
                                &current,
                                format!("{}: error: guard `{text}`: {e}", t.at),
                            );
                            break;
                        }
                        Err(e) => {
                            self.script_errors += 1;
                            self.say(
                                now_s,
                                format!(
                                    "{}: error: guard `{text}`: {e}; the transition is skipped",
                                    t.at
                                ),
                            );
                            continue;
                        }
                    }
                }
                let to = if t.to.len() == 1 {
                    t.to[0].clone()
                } else {
                    t.to[self.rng.below(t.to.len() as u64) as usize].clone()
                };
                let why = match &t.trigger {
                    Trigger::Event(e) => e.clone(),
                    Trigger::AfterS(s) => format!("after {s} s"),
                    Trigger::AfterCatchS(s) => format!("catch time {s:+} s"),
                    Trigger::Always => "guard".to_string(),
                };
                self.switch(&to, now_s, &why, &current, true);
                break;
            }
        }

        // The state's tick.
        let tick = self
            .show
            .states
            .get(&self.state)
            .and_then(|s| s.tick.clone());
        self.call(tick, now_s, &current);

        // The pose: base, IK arm, fingers, animations, gaze.
        let mut pose = self.base.clone();
        self.hand_cmd_m = self.hand_target.map(|t| {
            let from = self
                .hand_cmd_m
                .unwrap_or_else(|| self.show.figure.left_arm.forward(&current).position_m);
            step_toward(
                &from,
                &t,
                self.show.figure.positioning_speed_mps * self.show.figure.control_period_s(),
            )
        });
        if let Some(t) = self.hand_cmd_m {
            let twist = self.twist_for(&t).unwrap_or(0.0);
            pose = self
                .show
                .calibration
                .model(self.show.ik)
                .pose_for(&turned(&t, -twist), &pose);
            if let Some(j) = self.twist_joint {
                pose.set(j, twist);
            }
        }
        let fig = &self.show.figure;
        for &f in &fig.hand.fingers {
            let j = fig.joint(f);
            pose.set(f, j.min_rad + (j.max_rad - j.min_rad) * self.fingers);
        }
        self.player.apply(now_s, &mut pose);
        for (name, &v) in &self.procedural {
            if let Some(j) = fig.joint_id(name) {
                pose.set(j, v);
            }
        }
        let busy = self.player.busy_layers();
        let target = match self.gaze_target {
            GazeTarget::User => self.guest_m,
            GazeTarget::Ball => self.ball_m.or(self
                .catch
                .map(|p| Vector3::new(p.x_m, p.y_m, self.show.calibration.plane_z_m))),
            GazeTarget::None => None,
        };
        if !busy.contains(&Layer::Head) && !busy.contains(&Layer::Eyes) {
            let body = self
                .show
                .states
                .get(&self.state)
                .is_some_and(|s| s.body_follows)
                && !busy.contains(&Layer::Body);
            self.gaze
                .apply(target, body, fig.control_period_s(), &mut pose);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turning_a_point_keeps_its_height_and_distance() {
        let p = Vector3::new(0.5, 0.2, 1.7);
        let q = turned(&p, 0.3);
        assert!((q.z - p.z).abs() < 1e-12);
        assert!((q.xy().norm() - p.xy().norm()).abs() < 1e-12);
        assert!((turned(&q, -0.3) - p).norm() < 1e-12);
        // Positive is counter-clockwise seen from above: toward +y.
        assert!(turned(&Vector3::new(1.0, 0.0, 0.0), 0.1).y > 0.0);
    }

    #[test]
    fn a_step_toward_a_target_is_at_most_the_limit() {
        let from = Vector3::zeros();
        let to = Vector3::new(0.3, 0.4, 0.0);
        assert!((step_toward(&from, &to, 0.05).norm() - 0.05).abs() < 1e-12);
        assert_eq!(step_toward(&from, &to, 1.0), to);
    }
}
