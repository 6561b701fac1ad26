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
/// if it had one, and the miss cues that decided it: those its guard read
/// (`ball_lost()`) other than the one that was its trigger. A cue set but
/// not read (`ball_lost` while a juggled ball flies on after a normal
/// throw) did not decide anything and is not said.
pub fn reason_text(t: &LastTransition) -> String {
    let mut reason = match &t.guard {
        Some(g) if t.why == "guard" => format!("guard `{g}`"),
        Some(g) => format!("{}, guard `{g}`", t.why),
        None => t.why.clone(),
    };
    let read = |c: &str| {
        t.guard
            .as_deref()
            .is_some_and(|g| crate::show::script::calls(g, c))
    };
    let cues: Vec<&str> = t
        .cues
        .iter()
        .copied()
        .filter(|c| *c != t.why && read(c))
        .collect();
    if !cues.is_empty() {
        reason += &format!("; cue {}", cues.join(", "));
    }
    reason
}

/// Why each of a state's transitions did or did not fire on a tick.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Explained {
    pub state: String,
    pub t_s: f64,
    pub transitions: Vec<Waiting>,
}

/// One transition of the current state, and why it has not fired.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Waiting {
    /// Where it is written (`file:line:col`).
    pub at: String,
    pub to: Vec<String>,
    /// Its trigger (`ball_incoming`, `after 2 s`, `catch time +0.3 s`,
    /// `when` for a guard alone).
    pub trigger: String,
    pub guard: Option<String>,
    pub status: WhyNot,
}

/// Why a transition did not fire (or that it did).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WhyNot {
    /// It fired, to this state.
    Fired { to: String },
    /// Its event was not raised this tick.
    EventNotRaised { event: String },
    /// Its time in the state has not come.
    TimeLeft { left_s: f64 },
    /// It waits for a time around the catch, and there is no prediction.
    NoPrediction,
    /// Its time around the predicted catch has not come.
    CatchTimeLeft { left_s: f64 },
    /// Its trigger fired, its guard held false; the values it read.
    GuardFalse { reads: Vec<(String, String)> },
    /// Its guard failed (the error is on the console too).
    GuardFailed { error: String },
    /// It was not tried.
    NotTried { because: String },
    /// The show rests in its fallback after a script error.
    Holding { left_s: f64 },
}

/// How long the show stays in its fallback state after a script error.
pub const FALLBACK_HOLD_S: f64 = 1.0;

impl ShowRuntime {
    /// Tries the current state's transitions in order; the first that fires
    /// wins (none while the show rests in its fallback after a script error).
    /// With `explain` set, says of each why it did or did not fire.
    pub(super) fn fire_transitions(&mut self, events: &[&'static str], now_s: f64, current: &Pose) {
        let holding = self.state == self.show.fallback && now_s < self.fallback_hold_until_s;
        let Some(st) = self.show.states.get(&self.state).cloned() else {
            return;
        };
        let mut explained = self.explain.then(|| Explained {
            state: st.name.clone(),
            t_s: now_s,
            transitions: Vec::with_capacity(st.on.len()),
        });
        let mut note = |t: &crate::show::Transition, status: WhyNot| {
            if let Some(e) = &mut explained {
                e.transitions.push(Waiting {
                    at: t.at.clone(),
                    to: t.to.clone(),
                    trigger: t.trigger.text("catch time"),
                    guard: t.guard.as_ref().map(|g| g.0.clone()),
                    status,
                });
            }
        };
        let mut decided: Option<WhyNot> = holding.then_some(WhyNot::Holding {
            left_s: self.fallback_hold_until_s - now_s,
        });
        for t in &st.on {
            if let Some(why) = &decided {
                note(t, why.clone());
                continue;
            }
            let waiting = match &t.trigger {
                Trigger::Event(e) => (!events.contains(&e.as_str()))
                    .then(|| WhyNot::EventNotRaised { event: e.clone() }),
                Trigger::AfterS(s) => {
                    let left_s = s - (now_s - self.state_since_s);
                    (left_s > 0.0).then_some(WhyNot::TimeLeft { left_s })
                }
                Trigger::AfterCatchS(s) => match self.catch {
                    None => Some(WhyNot::NoPrediction),
                    Some(p) => {
                        let left_s = p.t_catch_s + s - now_s;
                        (left_s > 0.0).then_some(WhyNot::CatchTimeLeft { left_s })
                    }
                },
                Trigger::Always => None,
            };
            if let Some(why) = waiting {
                note(t, why);
                continue;
            }
            if let Some((text, guard)) = &t.guard {
                if self.show.script.budget_exhausted() {
                    let why = WhyNot::NotTried {
                        because: "the script's time for this tick is spent".into(),
                    };
                    note(t, why.clone());
                    decided = Some(why);
                    continue;
                }
                self.prime(now_s);
                match self.show.script.eval_guard(guard) {
                    Ok(true) => {}
                    Ok(false) => {
                        if self.explain {
                            let reads = self.show.script.guard_reads(text);
                            note(t, WhyNot::GuardFalse { reads });
                        }
                        continue;
                    }
                    Err(e) if e.over_budget => {
                        note(
                            t,
                            WhyNot::GuardFailed {
                                error: e.to_string(),
                            },
                        );
                        self.fail_to_fallback(
                            now_s,
                            current,
                            format!("{}: error: guard `{text}`: {e}", t.at),
                        );
                        decided = Some(WhyNot::NotTried {
                            because: "a guard ran out of time".into(),
                        });
                        continue;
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
                        note(
                            t,
                            WhyNot::GuardFailed {
                                error: e.to_string(),
                            },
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
            // A guard alone is the reason (the console names its text).
            let why = match &t.trigger {
                Trigger::Always => "guard".to_string(),
                other => other.text("catch time"),
            };
            note(t, WhyNot::Fired { to: to.clone() });
            decided = Some(WhyNot::NotTried {
                because: "an earlier transition fired".into(),
            });
            self.firing = Some((t.at.clone(), t.guard.as_ref().map(|g| g.0.clone())));
            self.firing_set = t.set.clone();
            self.switch(&to, now_s, &why, current, true);
            self.firing = None;
            self.firing_set.clear();
        }
        if explained.is_some() {
            self.explained = explained;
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
        // The vars change in this order: the state left's `set_on_exit:`
        // (after its `exit()`), the transition's `set:`, the state
        // entered's `set_on_enter:` (before its `enter()`); each block sees
        // the values the one before it gave.
        if run_exit {
            let leaving = self.show.states.get(&self.state).cloned();
            let exit = leaving.as_ref().and_then(|s| s.exit.clone());
            if !self.call(exit, now_s, current) {
                return;
            }
            if let Some(st) = leaving {
                self.apply_sets(&st.set_on_exit, now_s);
            }
        }
        let set = std::mem::take(&mut self.firing_set);
        self.apply_sets(&set, now_s);
        let from = std::mem::replace(&mut self.state, to.to_string());
        self.state_since_s = now_s;
        self.transitions += 1;
        if let Some(st) = self.show.states.get(to).cloned() {
            self.apply_sets(&st.set_on_enter, now_s);
        }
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
            to_tags: self
                .show
                .states
                .get(to)
                .map(|s| s.tags.clone())
                .unwrap_or_default(),
            vars: self.var_texts(),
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

impl ShowRuntime {
    /// The vars' values now, by name, as written for a person.
    pub fn var_texts(&self) -> Vec<(String, String)> {
        self.show
            .script
            .var_values()
            .into_iter()
            .map(|(n, v)| (n, v.to_string()))
            .collect()
    }

    /// Applies a `set:` block: every value is computed from the vars as
    /// they were before the block (the inputs of this moment primed), then
    /// those that fit their var are set. One that does not (NaN, out of
    /// range, another kind, an error) leaves its var as it was, and is
    /// said once.
    pub(super) fn apply_sets(&mut self, sets: &[crate::show::vars::VarSet], now_s: f64) {
        if sets.is_empty() {
            return;
        }
        self.prime(now_s);
        let results: Vec<Result<rhai::Dynamic, String>> = sets
            .iter()
            .map(|s| self.show.script.eval_value(&s.ast))
            .collect();
        let mut values = self.show.script.var_values();
        for (set, r) in sets.iter().zip(results) {
            let Some(def) = self.show.vars.iter().find(|d| d.name == set.var) else {
                continue;
            };
            let checked = r.and_then(|v| def.check(&v));
            let Some(slot) = values.iter_mut().find(|(n, _)| *n == set.var) else {
                continue;
            };
            match checked {
                Ok(v) => slot.1 = v,
                Err(msg) => {
                    let text = format!(
                        "{}: warning: set `{}` to `{}`: {msg}; `{}` keeps {} (said once)",
                        set.at, set.var, set.text, set.var, slot.1
                    );
                    self.say_var_problem(now_s, set.at.clone(), text);
                }
            }
        }
        self.show.script.set_var_values(values);
    }

    /// Says a refused var value the first time it happens at `key`.
    pub(super) fn say_var_problem(&mut self, now_s: f64, key: String, text: String) {
        if self.var_said.insert(key) {
            self.say(now_s, text);
        }
    }
}
