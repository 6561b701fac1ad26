//! The show's states built from the file: their animations, targets,
//! gaze and script hooks checked against what the show defines, their
//! transitions built (`transitions`), and the states of each group.
//! Called by [`Show::load_variant`].

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::animation::Clip;
use crate::animation::gaze::GazeTarget;
use crate::diag::{Diagnostics, YamlLocator, did_you_mean};
use crate::yaml_path;

use crate::show::file::{ShowFile, caps};
use crate::show::script::ScriptHost;
use crate::show::{State, Transition};

use super::transitions::build_transitions;
use super::vars::build_sets;

#[allow(clippy::too_many_arguments)]
pub(super) fn build_states(
    file: &ShowFile,
    loc: &YamlLocator,
    text: &str,
    script: &mut ScriptHost,
    clips: &BTreeMap<String, Clip>,
    params: &[(String, f64)],
    vars: &[crate::show::vars::VarDef],
    d: &mut Diagnostics,
) -> BTreeMap<String, Arc<State>> {
    let mut out = BTreeMap::new();
    // Groups: their members (each in one group at most), their tags, and
    // their transitions, built once for every member.
    let mut group_of: BTreeMap<&str, &str> = BTreeMap::new();
    let mut group_on: BTreeMap<&str, Vec<Transition>> = BTreeMap::new();
    for (g, gf) in &file.groups {
        if !crate::figure::valid_name(g) {
            d.push(loc.error(
                yaml_path!["groups", g],
                format!("group name `{g}`: use letters, digits and `_` (at most 64, starting with a letter)"),
            ));
        }
        if gf.states.is_empty() {
            d.push(loc.error(
                yaml_path!["groups", g, "states"],
                format!("group `{g}` has no states"),
            ));
        }
        for (i, m) in gf.states.iter().enumerate() {
            let kind = if file.groups.contains_key(m) {
                "group"
            } else {
                "state"
            };
            if !file.states.contains_key(m) && !file.groups.contains_key(m) {
                d.push(loc.error(
                    yaml_path!["groups", g, "states", i],
                    format!(
                        "group `{g}` names an unknown state `{m}` (nor is it a group){}",
                        did_you_mean(m, file.states.keys().chain(file.groups.keys()))
                    ),
                ));
            } else if m == g {
                d.push(loc.error(
                    yaml_path!["groups", g, "states", i],
                    format!("group `{g}` contains itself"),
                ));
            } else if let Some(other) = group_of.insert(m.as_str(), g.as_str()) {
                d.push(loc.error(
                    yaml_path!["groups", g, "states", i],
                    format!(
                        "{kind} `{m}` is in two groups, `{other}` and `{g}`: a {kind} is in one group (groups may be inside groups), so the order its transitions are tried in is clear"
                    ),
                ));
            }
        }
        for (i, tag) in gf.tags.iter().enumerate() {
            if !crate::figure::valid_name(tag) {
                d.push(loc.error(
                    yaml_path!["groups", g, "tags", i],
                    format!("tag `{tag}`: use letters, digits and `_` (at most 64, starting with a letter)"),
                ));
            }
        }
        if gf.on.len() > caps::TRANSITIONS_PER_STATE {
            d.push(loc.error(
                yaml_path!["groups", g, "on"],
                format!(
                    "group `{g}` has {} transitions, more than {}",
                    gf.on.len(),
                    caps::TRANSITIONS_PER_STATE
                ),
            ));
            continue;
        }
        let on = build_transitions(
            &gf.on,
            yaml_path!["groups", g],
            Some(g),
            file,
            loc,
            text,
            script,
            params,
            vars,
            d,
        );
        group_on.insert(g.as_str(), on);
    }
    for (name, raw) in &file.states {
        // `use:` fills unset fields from another state (one level).
        let mut st = raw.clone();
        if let Some(base) = &raw.use_ {
            match file.states.get(base) {
                Some(b) => {
                    st.enter = st.enter.or(b.enter.clone());
                    st.tick = st.tick.or(b.tick.clone());
                    st.exit = st.exit.or(b.exit.clone());
                    if st.play.is_empty() {
                        st.play = b.play.clone();
                    }
                    if st.play_one_of.is_empty() {
                        st.play_one_of = b.play_one_of.clone();
                    }
                    st.gaze = st.gaze.or(b.gaze);
                    st.body_follows = st.body_follows.or(b.body_follows);
                    if st.on.is_empty() {
                        st.on = b.on.clone();
                    }
                    if st.tags.is_empty() {
                        st.tags = b.tags.clone();
                    }
                }
                None => d.push(loc.error(
                    yaml_path!["states", name, "use"],
                    format!(
                        "state `{name}` uses `{base}`, which is not defined{}",
                        did_you_mean(base, file.states.keys())
                    ),
                )),
            }
        }
        for (key, f) in [("enter", &st.enter), ("tick", &st.tick), ("exit", &st.exit)] {
            if let Some(f) = f
                && !script.has_fn(f)
            {
                d.push(loc.error(
                    yaml_path!["states", name, key],
                    format!(
                        "state `{name}`: the script {} has no function `{f}()`{}",
                        script.path.display(),
                        did_you_mean(f, &script.function_names())
                    ),
                ));
            }
        }
        for (key, list) in [("play", &st.play), ("play_one_of", &st.play_one_of)] {
            for (i, a) in list.iter().enumerate() {
                if !clips.contains_key(a) && !file.animations.contains_key(a) {
                    d.push(loc.error(
                        yaml_path!["states", name, key, i],
                        format!(
                            "state `{name}` plays an unknown animation `{a}` (not in `animations`){}",
                            did_you_mean(a, file.animations.keys())
                        ),
                    ));
                }
            }
        }
        let mut on = build_transitions(
            &st.on,
            yaml_path!["states", name],
            None,
            file,
            loc,
            text,
            script,
            params,
            vars,
            d,
        );
        // (`use:` copies no sets: they are the state's own.)
        let set_on_enter = build_sets(
            &raw.set_on_enter,
            yaml_path!["states", name, "set_on_enter"],
            vars,
            loc,
            script,
            d,
        );
        let set_on_exit = build_sets(
            &raw.set_on_exit,
            yaml_path!["states", name, "set_on_exit"],
            vars,
            loc,
            script,
            d,
        );
        // The groups it is in, innermost first; their transitions go
        // before its own, the outermost group's first.
        let mut chain: Vec<&str> = Vec::new();
        let mut at = name.as_str();
        while let Some(&g) = group_of.get(at) {
            if chain.contains(&g) {
                d.push(loc.error(
                    yaml_path!["groups", g],
                    format!(
                        "group `{g}` is inside itself (through {})",
                        chain.join(", ")
                    ),
                ));
                break;
            }
            chain.push(g);
            at = g;
        }
        let group = chain.first().map(|g| g.to_string());
        let mut tags = st.tags.clone();
        let mut inherited = Vec::new();
        for g in chain.iter().rev() {
            inherited.extend(group_on.get(g).into_iter().flatten().cloned());
            for t in file
                .groups
                .get(*g)
                .map(|g| g.tags.as_slice())
                .unwrap_or_default()
            {
                if !tags.contains(t) {
                    tags.push(t.clone());
                }
            }
        }
        inherited.append(&mut on);
        let on = inherited;
        out.insert(
            name.clone(),
            Arc::new(State {
                name: name.clone(),
                enter: st.enter,
                tick: st.tick,
                exit: st.exit,
                play: st.play,
                play_one_of: st.play_one_of,
                gaze: st.gaze.unwrap_or(GazeTarget::User),
                body_follows: st.body_follows.unwrap_or(false),
                on,
                tags,
                group,
                set_on_enter,
                set_on_exit,
            }),
        );
    }
    out
}

/// The states in group `g`, its groups' states included, in the order
/// written (cycles are reported elsewhere and cut here).
pub(super) fn group_states(file: &ShowFile, g: &str) -> Vec<String> {
    pub(super) fn walk(file: &ShowFile, g: &str, depth: usize, out: &mut Vec<String>) {
        let Some(gf) = file.groups.get(g).filter(|_| depth <= caps::GROUPS) else {
            return;
        };
        for m in &gf.states {
            if file.groups.contains_key(m) {
                walk(file, m, depth + 1, out);
            } else if !out.contains(m) {
                out.push(m.clone());
            }
        }
    }
    let mut out = Vec::new();
    walk(file, g, 0, &mut out);
    out
}
