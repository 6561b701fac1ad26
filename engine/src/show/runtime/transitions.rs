//! Transitions: trying the current state's transitions, leaving one state
//! and entering another, and the fallback after a script error.
//!
//! Each tick the transitions of the current state are tried in the order the
//! show lists them; the first whose trigger fires (an engine event, a time
//! in the state, a time relative to the predicted catch, or always) and
//! whose guard, if any, holds, wins: the old state's `exit()` runs, then
//! the new state's animations start, its gaze is set and its `enter()` runs.
//! A script that fails sends the show to its fallback state, where it rests
//! [`FALLBACK_HOLD_S`] before any transition is tried again. Times in
//! seconds of the loop's clock. Called from the tick in `mod.rs` and from
//! the script bridge (`bridge.rs`).

use crate::animation::gaze::GazeTarget;
use crate::figure::Pose;
use crate::show::Trigger;

use super::{LastTransition, ShowRuntime};

/// A transition's reason for the console: the trigger, the guard's text
/// if it had one, and the miss cues set when it fired (other than the one
/// that was its trigger).
pub fn reason_text(t: &LastTransition) -> String {
    let mut reason = match &t.guard {
        Some(g) if t.why == "guard" => format!("guard `{g}`"),
        Some(g) => format!("{}, guard `{g}`", t.why),
        None => t.why.clone(),
    };
    let cues: Vec<&str> = t.cues.iter().copied().filter(|c| *c != t.why).collect();
    if !cues.is_empty() {
        reason += &format!("; cue {}", cues.join(", "));
    }
    reason
}

/// How long the show stays in its fallback state after a script error.
pub const FALLBACK_HOLD_S: f64 = 1.0;

impl ShowRuntime {
    /// Tries the current state's transitions in order; the first that fires
    /// wins (none while the show rests in its fallback after a script error).
    pub(super) fn fire_transitions(&mut self, events: &[&'static str], now_s: f64, current: &Pose) {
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
                                current,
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
                self.firing = Some((t.at.clone(), t.guard.as_ref().map(|g| g.0.clone())));
                self.switch(&to, now_s, &why, current, true);
                self.firing = None;
                break;
            }
        }
    }

    /// A script failed (`error`, located): count it, say it, and go to the
    /// fallback state, whose `enter()` gets a fresh budget of its own.
    pub(super) fn fail_to_fallback(&mut self, now_s: f64, current: &Pose, error: String) {
        self.script_errors += 1;
        let fallback = self.show.fallback.clone();
        self.say_error(
            now_s,
            format!("{error}; going to the fallback state `{fallback}`"),
        );
        if self.state != fallback {
            self.show
                .script
                .start_budget(crate::show::script::FALLBACK_BUDGET);
            self.switch(&fallback, now_s, "script error", current, false);
        }
        // Rest there a moment: a transition straight back into the state
        // that failed would fail again, tick after tick.
        self.fallback_hold_until_s = now_s + FALLBACK_HOLD_S;
    }

    /// Enters `name` without leaving the current state's `exit()` (the
    /// show's start, or a reload that removed the current state), `why`.
    pub(super) fn enter(&mut self, name: &str, now_s: f64, why: &str) {
        let current = self.base.clone();
        self.show
            .script
            .start_budget(crate::show::script::TICK_BUDGET);
        self.switch(name, now_s, why, &current, false);
    }

    /// Leaves the current state (`exit()` if `run_exit`) and enters `to`.
    /// An `exit()` that fails has sent the show to its fallback instead:
    /// the transition does not happen.
    pub(super) fn switch(
        &mut self,
        to: &str,
        now_s: f64,
        why: &str,
        current: &Pose,
        run_exit: bool,
    ) {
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
        let (at, guard) = match self.firing.take() {
            Some((at, guard)) => (Some(at), guard),
            None => (None, None),
        };
        let t = LastTransition {
            t_s: now_s,
            from: from.clone(),
            to: to.to_string(),
            why: why.to_string(),
            at,
            guard,
            cues: self.cue_names(),
        };
        let reason = reason_text(&t);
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
        self.say(now_s, format!("{from} -> {to} ({reason})"));
        self.call(st.enter.clone(), now_s, current);
    }
}
