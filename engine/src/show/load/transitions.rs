//! A state's or a group's transitions (`on:`) built from the file: each
//! trigger's event or guard checked, compiled and dry-run, and its target
//! state known. Called by `states` for every state and group.

use crate::diag::{Diagnostic, Diagnostics, PathSeg, YamlLocator, did_you_mean};

use crate::show::file::{EVENTS, Number, ShowFile, Targets};
use crate::show::script::ScriptHost;
use crate::show::{Transition, Trigger};

/// The transitions written at `base` (a state's or a group's `on:`),
/// validated and compiled; `group` names the group they belong to.
#[allow(clippy::too_many_arguments)]
pub(super) fn build_transitions(
    on_file: &[crate::show::file::TransitionFile],
    base: Vec<PathSeg>,
    group: Option<&str>,
    file: &ShowFile,
    loc: &YamlLocator,
    text: &str,
    script: &mut ScriptHost,
    params: &[(String, f64)],
    vars: &[crate::show::vars::VarDef],
    d: &mut Diagnostics,
) -> Vec<Transition> {
    let events: Vec<&str> = EVENTS.iter().map(|e| e.0).collect();
    let mut on = Vec::new();
    for (i, t) in on_file.iter().enumerate() {
        let mut at: Vec<PathSeg> = base.clone();
        at.push(PathSeg::Key("on".into()));
        at.push(PathSeg::Index(i));
        let number = |n: &Number, key: &str, d: &mut Diagnostics| -> f64 {
            match n {
                Number::Value(v) => *v,
                Number::Param(p) => match params.iter().find(|(n, _)| n == p) {
                    Some((_, v)) => *v,
                    None => {
                        let mut path = at.clone();
                        path.push(PathSeg::Key(key.into()));
                        d.push(loc.error(
                            path,
                            format!(
                                "unknown parameter `{p}`{}",
                                did_you_mean(p, params.iter().map(|(n, _)| n))
                            ),
                        ));
                        0.0
                    }
                },
            }
        };
        let mut triggers = Vec::new();
        if let Some(e) = &t.event {
            if !events.contains(&e.as_str()) {
                let mut path = at.clone();
                path.push(PathSeg::Key("event".into()));
                d.push(loc.error(
                    path,
                    format!(
                        "unknown event `{e}` (known: {}){}",
                        events.join(", "),
                        did_you_mean(e, &events)
                    ),
                ));
            }
            triggers.push(Trigger::Event(e.clone()));
        }
        if let Some(n) = &t.after_s {
            let v = number(n, "after_s", d);
            if !(0.0..=3600.0).contains(&v) {
                let mut path = at.clone();
                path.push(PathSeg::Key("after_s".into()));
                d.push(loc.error(path, format!("after_s must be from 0 to 3600 s, got {v}")));
            }
            triggers.push(Trigger::AfterS(v));
        }
        if let Some(n) = &t.after_catch_s {
            let v = number(n, "after_catch_s", d);
            if !(-10.0..=10.0).contains(&v) {
                let mut path = at.clone();
                path.push(PathSeg::Key("after_catch_s".into()));
                d.push(loc.error(
                    path,
                    format!(
                        "after_catch_s must be from -10 to 10 s of the predicted catch, got {v}"
                    ),
                ));
            }
            triggers.push(Trigger::AfterCatchS(v));
        }
        if triggers.len() > 1 {
            d.push(loc.error(
                at.clone(),
                "a transition has one trigger: `event`, `after_s` or `after_catch_s`",
            ));
        }
        let trigger = triggers.into_iter().next().unwrap_or(Trigger::Always);
        if trigger == Trigger::Always && t.guard.is_none() {
            d.push(loc.error(
                at.clone(),
                "a transition needs a trigger (`event`, `after_s`, `after_catch_s`) or a `guard`",
            ));
        }
        let guard = match &t.guard {
            None => None,
            Some(g) => match script.compile_guard(g) {
                Ok(ast) => {
                    let commands = ScriptHost::guard_commands(&ast);
                    if !commands.is_empty() {
                        let mut path = at.clone();
                        path.push(PathSeg::Key("guard".into()));
                        d.push(loc.error(
                            path,
                            format!(
                                "guard `{g}` calls {}, which command the figure or the show: a guard only reads (call them in a state's enter, tick or exit)",
                                commands.iter().map(|c| format!("`{c}()`")).collect::<Vec<_>>().join(", ")
                            ),
                        ));
                    } else if let Err(msg) = script.dry_run_guard(&ast) {
                        let mut path = at.clone();
                        path.push(PathSeg::Key("guard".into()));
                        d.push(loc.error(path, format!("guard `{g}`: {msg}")));
                    }
                    Some((g.clone(), ast))
                }
                Err((col, msg)) => {
                    let mut path = at.clone();
                    path.push(PathSeg::Key("guard".into()));
                    let mut l = loc.locate(&path);
                    // Point into the expression where the error is.
                    let line = text.lines().nth(l.line - 1).unwrap_or("");
                    if let Some(off) = line.find(g.as_str()) {
                        l.col = off + col;
                    }
                    d.push(Diagnostic::error(l, format!("guard `{g}`: {msg}")));
                    None
                }
            },
        };
        let to = match &t.to {
            Targets::One(s) => vec![s.clone()],
            Targets::AnyOf(v) => v.clone(),
        };
        if to.is_empty() {
            let mut path = at.clone();
            path.push(PathSeg::Key("to".into()));
            d.push(loc.error(
                path,
                "`to: []` names no state: give a state, or a list of states to pick from at random",
            ));
        }
        for (k, s) in to.iter().enumerate() {
            if !file.states.contains_key(s) {
                let mut path = at.clone();
                path.push(PathSeg::Key("to".into()));
                if to.len() > 1 {
                    path.push(PathSeg::Index(k));
                }
                d.push(loc.error(
                    path,
                    format!(
                        "transition to an unknown state `{s}`{}",
                        did_you_mean(s, file.states.keys())
                    ),
                ));
            }
        }
        let mut set_at = at.clone();
        set_at.push(PathSeg::Key("set".into()));
        let set = super::vars::build_sets(&t.set, set_at, vars, loc, script, d);
        on.push(Transition {
            trigger,
            guard,
            to,
            at: loc.locate(&at).to_string(),
            group: group.map(str::to_string),
            set,
        });
    }
    on
}
