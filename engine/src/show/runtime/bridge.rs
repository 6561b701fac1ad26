//! The script bridge: the calls into the show's Rhai script and what comes
//! back.
//!
//! Before each call the script's context is filled with what the show sees
//! this tick (`prime`: the time, the state, the ball, the predicted catch and
//! whether it is reachable, the cues, the guest, the parameters); after it
//! the script's requests are taken (`collect`: the hand target, fingers,
//! torso twist allowed, procedural joints, animations to play or stop, gaze,
//! active colours, log lines). A failed call goes to the fallback state
//! (`transitions.rs`); a script error that keeps happening is said once,
//! then counted (`say_error`). Every call of a tick shares the tick's CPU
//! budget. Distances in metres, times in seconds.

use crate::figure::Pose;

use super::ShowRuntime;

/// A script error that keeps happening.
#[derive(Debug, Clone)]
pub(super) struct Repeated {
    text: String,
    first_s: f64,
    count: u64,
}

/// How long the same script error stays quiet after it is said.
const REPEAT_QUIET_S: f64 = 5.0;

impl ShowRuntime {
    /// Says a script error, once: the same error again within
    /// [`REPEAT_QUIET_S`] is counted, and the count said with the next
    /// different error or when the quiet time is over.
    pub(super) fn say_error(&mut self, t_s: f64, text: String) {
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
    pub(super) fn prime(&mut self, now_s: f64) {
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
        c.ball_in_hand = self.held;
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

    /// Takes the script's requests.
    pub(super) fn collect(&mut self, now_s: f64, current: &Pose) {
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
        let problems = std::mem::take(&mut self.show.script.ctx().var_problems);
        for p in problems {
            let text = format!("script: warning: {p}; the var keeps its value (said once)");
            self.say_var_problem(now_s, p, text);
        }
        let dropped = std::mem::take(&mut self.show.script.ctx().logs_dropped);
        if dropped > 0 {
            self.say(
                now_s,
                format!(
                    "script: ... and {dropped} more log lines this tick (at most {} are shown)",
                    crate::show::script::MAX_LOGS_PER_TICK
                ),
            );
        }
    }

    /// Calls a script function; a failure goes to the fallback state. Once
    /// the tick's script budget is spent, calls are skipped (false).
    pub(super) fn call(&mut self, f: Option<String>, now_s: f64, current: &Pose) -> bool {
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
}
