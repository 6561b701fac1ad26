//! Loading a show: reading the show file and everything it uses (figure,
//! calibration, animations, ball pipeline settings, camera, script),
//! applying a variant, and validating all of it into a [`Show`], with every
//! problem reported as `file:line:col: error: ...` at the key that caused
//! it.
//!
//! Input: a show file's path (an optional variant, and for a hot reload the
//! running figure); output: a [`Show`] or the [`Diagnostics`]. Called by
//! the command line (`run`, `check`, `graph`, `test`), the hot reload and
//! the experiments, never from the loop's tick.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;

use crate::animation::Clip;
use crate::animation::gaze::GazeTarget;
use crate::diag::{Diagnostic, Diagnostics, PathSeg, YamlLocator};
use crate::figure::Figure;
use crate::ik::Calibration;
use crate::prediction::EstimatorKind;
use crate::yaml_path;

use super::file::{EVENTS, Number, PARAM_UNITS, ParamValue, ShowFile, Targets, caps};
use super::script::{self, ScriptHost};
use super::{Show, State, Transition, Trigger};

/// The show's lists within their caps, and its names fit to print and to
/// draw (letters, digits and `_`): checked before anything else is loaded.
fn check_sizes_and_names(file: &ShowFile, loc: &YamlLocator) -> Result<(), Diagnostics> {
    use crate::figure::valid_name;
    let mut c = crate::diag::Checks::new(loc);
    c.count(
        yaml_path!["states"],
        file.states.len(),
        caps::STATES,
        "states",
    );
    c.count(
        yaml_path!["params"],
        file.params.len(),
        caps::PARAMS,
        "parameters",
    );
    c.count(
        yaml_path!["animations"],
        file.animations.len(),
        caps::ANIMATIONS,
        "animations",
    );
    c.count(
        yaml_path!["groups"],
        file.groups.len(),
        caps::GROUPS,
        "groups",
    );
    c.count(
        yaml_path!["variants"],
        file.variants.len(),
        caps::VARIANTS,
        "variants",
    );
    c.count(
        yaml_path!["colors"],
        file.colors.len(),
        caps::COLORS,
        "colours",
    );
    if file.colors.is_empty() {
        c.fail(
            yaml_path!["colors"],
            "`colors: []` leaves the figure blind: give at least one ball colour",
        );
    }
    if !c.diags.is_empty() {
        return Err(c.diags);
    }
    for name in file.params.keys() {
        if !valid_name(name) {
            c.fail(
                yaml_path!["params", name],
                format!("parameter name `{name}`: use letters, digits and `_` (at most 64, starting with a letter): it becomes a script constant"),
            );
        }
    }
    if file.show.is_empty()
        || file.show.chars().count() > 100
        || file.show.chars().any(char::is_control)
    {
        c.fail(
            yaml_path!["show"],
            "the show's name must be 1 to 100 characters, none of them control characters",
        );
    }
    for (name, st) in &file.states {
        if st.use_.as_deref() == Some(name.as_str()) {
            c.fail(
                yaml_path!["states", name, "use"],
                format!("state `{name}` uses itself"),
            );
        }
        if !valid_name(name) {
            c.fail(
                yaml_path!["states", name],
                format!(
                    "state name `{name}`: use letters, digits and `_` (at most 64, starting with a letter)"
                ),
            );
        }
        c.count(
            yaml_path!["states", name, "on"],
            st.on.len(),
            caps::TRANSITIONS_PER_STATE,
            "transitions",
        );
        c.count(
            yaml_path!["states", name, "tags"],
            st.tags.len(),
            caps::TAGS_PER_STATE,
            "tags",
        );
        for (i, tag) in st.tags.iter().enumerate() {
            if !valid_name(tag) {
                c.fail(
                    yaml_path!["states", name, "tags", i],
                    format!("tag `{tag}`: use letters, digits and `_` (at most 64, starting with a letter)"),
                );
            } else if st.tags[..i].contains(tag) {
                c.fail(
                    yaml_path!["states", name, "tags", i],
                    format!("state `{name}` has the tag `{tag}` twice"),
                );
            }
        }
        for (i, t) in st.on.iter().enumerate() {
            if let Targets::AnyOf(v) = &t.to {
                c.count(
                    yaml_path!["states", name, "on", i, "to"],
                    v.len(),
                    caps::TARGETS,
                    "states to pick from",
                );
            }
        }
    }
    for (kind, names) in [
        ("animations", file.animations.keys().collect::<Vec<_>>()),
        ("variants", file.variants.keys().collect()),
    ] {
        for name in names {
            if !valid_name(name) {
                c.fail(
                    yaml_path![kind, name],
                    format!(
                        "name `{name}`: use letters, digits and `_` (at most 64, starting with a letter)"
                    ),
                );
            }
        }
    }
    c.into_result()
}

/// What is wrong with parameter `name` written as `value`, if anything;
/// `show` is the show's own value when `value` is a variant's.
fn value_problem(name: &str, value: &ParamValue, show: Option<&ParamValue>) -> Option<String> {
    use crate::figure::valid_name;
    if let Some(s) = show
        && std::mem::discriminant(s) != std::mem::discriminant(value)
    {
        return Some(format!(
            "parameter `{name}` is {} in the show, and {} here",
            s.kind(),
            value.kind()
        ));
    }
    let unit = PARAM_UNITS.iter().find(|(u, _, _)| name.ends_with(u));
    match value {
        ParamValue::Number(x) => param_problem(name, *x),
        ParamValue::Flag(_) | ParamValue::Choice { .. } if unit.is_some() => Some(format!(
            "parameter `{name}` is {} but its name ends with the unit `{}`: only numbers have units (rename it `{}`)",
            value.kind(),
            unit.map_or("", |u| u.0),
            name.trim_end_matches(unit.map_or("", |u| u.0))
        )),
        ParamValue::Flag(_) => None,
        ParamValue::Choice { choice, of } => {
            let own_words = match show {
                Some(ParamValue::Choice { of: words, .. }) => words,
                _ => of,
            };
            if own_words.is_empty() || own_words.len() > caps::CHOICES {
                return Some(format!(
                    "parameter `{name}`: `of` lists the words to choose from, 1 to {}",
                    caps::CHOICES
                ));
            }
            if let Some(w) = own_words.iter().find(|w| !valid_name(w)) {
                return Some(format!(
                    "parameter `{name}`: the word `{w}`: use letters, digits and `_` (at most 64, starting with a letter)"
                ));
            }
            if !own_words.contains(choice) {
                return Some(format!(
                    "parameter `{name}`: `{choice}` is not one of {}",
                    own_words.join(", ")
                ));
            }
            None
        }
    }
}

/// What is wrong with the number `name = value`, if anything.
fn param_problem(name: &str, value: f64) -> Option<String> {
    let Some(&(unit, lo, hi)) = PARAM_UNITS.iter().find(|(u, _, _)| name.ends_with(u)) else {
        let units: Vec<&str> = PARAM_UNITS.iter().map(|u| u.0).collect();
        return Some(format!(
            "parameter `{name}` has no unit in its name (end it with one of {})",
            units.join(", ")
        ));
    };
    if !(value.is_finite() && value >= lo && value <= hi) {
        return Some(format!(
            "parameter `{name}` ({unit}) must be from {lo} to {hi}, got {value}"
        ));
    }
    if unit == "_count" && value.fract() != 0.0 {
        return Some(format!(
            "parameter `{name}` is a count: a whole number, got {value}"
        ));
    }
    None
}

impl Show {
    /// Loads and checks a show and everything it uses.
    pub fn load(path: &Path) -> Result<Show, Diagnostics> {
        Self::load_variant(path, None)
    }

    /// Loads a show as its variant `variant` (its changes applied), or as
    /// written if `None`.
    pub fn load_variant(path: &Path, variant: Option<&str>) -> Result<Show, Diagnostics> {
        Self::load_for_run(path, variant, None)
    }

    /// Loads a show for a run already driving `running` (a hot reload): its
    /// figure file must keep the running figure's joints and rate, and its
    /// joints come in the running order ([`Figure::load_matching`]).
    pub fn load_for_run(
        path: &Path,
        variant: Option<&str>,
        running: Option<&Figure>,
    ) -> Result<Show, Diagnostics> {
        let text = crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
            Diagnostics(vec![Diagnostic::file_error(
                path,
                format!("cannot read show file: {e}"),
            )])
        })?;
        let mut file: ShowFile = crate::diag::parse_yaml(path, &text)?;
        let loc = YamlLocator::new(path, &text);
        check_sizes_and_names(&file, &loc)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut d = Diagnostics::default();

        // Variants change only what the show defines.
        for (vname, v) in &file.variants {
            for k in v.params.keys() {
                if !file.params.contains_key(k) {
                    d.push(loc.error(
                        yaml_path!["variants", vname, "params", k],
                        format!("variant `{vname}` sets `{k}`, which is not in the show's params"),
                    ));
                }
            }
        }
        // The parameters as the show writes them (a variant's must keep
        // their kinds).
        let file_before_variant = file.params.clone();
        if let Some(name) = variant {
            let Some(v) = file.variants.get(name).cloned() else {
                let known: Vec<&str> = file.variants.keys().map(String::as_str).collect();
                d.push(Diagnostic::file_error(
                    path,
                    format!(
                        "the show has no variant `{name}` (it has: {})",
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        }
                    ),
                ));
                return Err(d);
            };
            file.ik = v.ik.or(file.ik);
            file.estimator = v.estimator.or(file.estimator);
            for (k, val) in v.params {
                file.params.insert(k, val);
            }
        }
        let mut sources = vec![path.to_path_buf()];

        if let Some(s) = file.partner.as_ref().and_then(|p| p.interval_s)
            && !(s.is_finite() && (0.6..=600.0).contains(&s))
        {
            d.push(loc.error(
                yaml_path!["partner", "interval_s"],
                format!("partner: interval_s must be from 0.6 to 600 s, got {s}"),
            ));
        }

        // The figure and calibration.
        let figure_path = crate::diag::join_clean(dir, &file.figure);
        sources.push(figure_path.clone());
        let figure_text = match crate::diag::read_text(&figure_path, crate::diag::caps::YAML_BYTES)
        {
            Ok(t) => t,
            Err(e) => {
                d.push(loc.error(
                    yaml_path!["figure"],
                    format!("cannot read the figure file {}: {e}", figure_path.display()),
                ));
                return Err(d);
            }
        };
        let loaded = match running {
            Some(r) => Figure::from_str_matching(&figure_path, &figure_text, r),
            None => Figure::from_str(&figure_path, &figure_text),
        };
        let figure = match loaded {
            Ok(f) => Arc::new(f),
            Err(crate::figure::FigureError::Invalid(ds)) => {
                d.push(loc.error(
                    yaml_path!["figure"],
                    format!("the figure file {} has errors:", figure_path.display()),
                ));
                d.0.extend(ds.0);
                return Err(d);
            }
        };
        let calibration_path = crate::diag::join_clean(dir, &file.calibration);
        sources.push(calibration_path.clone());
        let calibration = match Calibration::load(&calibration_path, &figure) {
            Ok(c) => Arc::new(c),
            Err(crate::ik::IkError::Invalid(ds)) => {
                d.push(loc.error(
                    yaml_path!["calibration"],
                    format!("the calibration {} has errors:", calibration_path.display()),
                ));
                d.0.extend(ds.0);
                return Err(d);
            }
            Err(e) => {
                d.push(loc.error(
                    yaml_path!["calibration"],
                    format!("the calibration cannot be used: {e}"),
                ));
                return Err(d);
            }
        };

        // Parameters: numbers with units in their names and values in the
        // unit's range, flags without units, choices among their words (the
        // show's own, and every variant's, which must keep each kind).
        let mut params = Vec::new();
        let mut flags = Vec::new();
        let mut choices = Vec::new();
        for (name, v) in &file.params {
            if let Some(msg) = value_problem(name, v, None) {
                d.push(loc.error(yaml_path!["params", name], msg));
            }
            match v {
                ParamValue::Number(x) => params.push((name.clone(), *x)),
                ParamValue::Flag(b) => flags.push((name.clone(), *b)),
                ParamValue::Choice { choice, .. } => choices.push((name.clone(), choice.clone())),
            }
        }
        for (vname, v) in &file.variants {
            for (name, value) in &v.params {
                let shown = file_before_variant.get(name);
                if let Some(msg) = value_problem(name, value, shown) {
                    d.push(loc.error(
                        yaml_path!["variants", vname, "params", name],
                        format!("variant `{vname}`: {msg}"),
                    ));
                }
            }
        }

        // Animations.
        let mut clips = BTreeMap::new();
        for (name, rel) in &file.animations {
            let p = crate::diag::join_clean(dir, rel);
            sources.push(p.clone());
            // A file that cannot be read is the show's error, at its key.
            let text = match crate::diag::read_text(&p, crate::diag::caps::YAML_BYTES) {
                Ok(t) => t,
                Err(e) => {
                    d.push(loc.error(
                        yaml_path!["animations", name],
                        format!("animation `{name}`: cannot read {}: {e}", p.display()),
                    ));
                    continue;
                }
            };
            match Clip::from_str(name, &p, &text, &figure) {
                Ok(c) => {
                    clips.insert(name.clone(), c);
                }
                Err(ds) => d.0.extend(ds.0),
            }
        }

        // Ball colours must be ones the ball pipeline knows.
        let perception_path = crate::diag::join_clean(dir, &file.perception);
        sources.push(perception_path.clone());
        let mut known_colors = Vec::new();
        let mut perception = None;
        match crate::perception::PerceptionConfig::load(&perception_path) {
            Ok(p) => {
                known_colors = p.color_names();
                perception = Some(p.clone());
                for (i, c) in file.colors.iter().enumerate() {
                    if p.color(c).is_none() {
                        d.push(loc.error(
                            yaml_path!["colors", i],
                            format!(
                                "unknown ball colour `{c}` (known: {})",
                                p.color_names().join(", ")
                            ),
                        ));
                    }
                }
            }
            Err(e) => d.push(loc.error(
                yaml_path!["perception"],
                format!("the ball pipeline's settings cannot be used: {e}"),
            )),
        }
        // The camera.
        let camera_path = crate::diag::join_clean(dir, &file.camera);
        sources.push(camera_path.clone());
        let camera = match crate::perception::CameraModel::load(&camera_path) {
            Ok(c) => Some(c),
            Err(e) => {
                d.push(loc.error(
                    yaml_path!["camera"],
                    format!("the camera cannot be used: {e}"),
                ));
                None
            }
        };
        // The script.
        let script_path = crate::diag::join_clean(dir, &file.script);
        sources.push(script_path.clone());
        let script_src = match crate::diag::read_text(&script_path, crate::diag::caps::SCRIPT_BYTES)
        {
            Err(e) => {
                d.push(loc.error(
                    yaml_path!["script"],
                    format!("cannot read script {}: {e}", script_path.display()),
                ));
                return Err(d);
            }
            Ok(src) => src,
        };
        let mut script = match ScriptHost::compile(
            &script_path,
            &script_src,
            &params,
            script::Known {
                flags: flags.clone(),
                choices: choices.clone(),
                colors: known_colors,
                clips: file.animations.keys().cloned().collect(),
                joints: figure.joints.iter().map(|j| j.name.clone()).collect(),
            },
        ) {
            Ok(h) => {
                sources.extend(h.modules.iter().cloned());
                for e in h.check_constant_calls() {
                    d.push(Diagnostic::error(
                        crate::diag::SourceLoc {
                            file: e.file.clone(),
                            line: e.line,
                            col: e.col,
                        },
                        e.message,
                    ));
                }
                h
            }
            Err(e) => {
                d.push(Diagnostic::error(
                    crate::diag::SourceLoc {
                        file: e.file.clone(),
                        line: e.line,
                        col: e.col,
                    },
                    e.message.clone(),
                ));
                return Err(d);
            }
        };

        let states = build_states(&file, &loc, &text, &mut script, &clips, &params, &mut d);
        for (key, name) in [("initial", &file.initial), ("fallback", &file.fallback)] {
            if !file.states.contains_key(name) {
                d.push(loc.error(
                    yaml_path![key],
                    format!("{key} state `{name}` is not defined"),
                ));
            }
        }
        // Every state must be reachable from the initial or fallback state.
        let mut reached: BTreeSet<&str> = BTreeSet::new();
        let mut todo = vec![file.initial.as_str(), file.fallback.as_str()];
        while let Some(s) = todo.pop() {
            if !reached.insert(s) {
                continue;
            }
            if let Some(st) = states.get(s) {
                for t in &st.on {
                    todo.extend(t.to.iter().map(String::as_str));
                }
            }
        }
        for name in file.states.keys() {
            if !reached.contains(name.as_str()) {
                d.push(loc.error(
                    yaml_path!["states", name],
                    format!("state `{name}` is unreachable: no transition leads to it"),
                ));
            }
        }
        let (Some(perception), Some(camera)) = (perception, camera) else {
            return Err(d);
        };
        // The script as read above, and its modules.
        let mut scripts: Vec<(&Path, String)> = vec![(script_path.as_path(), script_src)];
        for p in &script.modules {
            if let Ok(t) = crate::diag::read_text(p, crate::diag::caps::SCRIPT_BYTES) {
                scripts.push((p.as_path(), t));
            }
        }
        let warnings = super::unused::warnings(&file, &loc, &scripts, &script.function_names());
        if !d.is_empty() {
            return Err(d);
        }
        Ok(Show {
            perception,
            camera,
            name: file.show.clone(),
            path: path.to_path_buf(),
            ik: file.ik.unwrap_or(figure.ik),
            figure,
            calibration,
            perception_path: crate::diag::join_clean(dir, &file.perception),
            estimator: file.estimator.unwrap_or(EstimatorKind::Skyshow),
            colors: file.colors.clone(),
            initial: file.initial.clone(),
            fallback: file.fallback.clone(),
            params,
            flags,
            choices,
            variant: variant.map(str::to_string),
            variant_names: file.variants.keys().cloned().collect(),
            clips,
            states,
            groups: file
                .groups
                .iter()
                .map(|(g, gf)| {
                    let info = super::Group {
                        members: gf.states.clone(),
                        states: group_states(&file, g),
                    };
                    (g.clone(), info)
                })
                .collect(),
            partner: file.partner.clone(),
            script,
            sources,
            warnings,
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn build_states(
    file: &ShowFile,
    loc: &YamlLocator,
    text: &str,
    script: &mut ScriptHost,
    clips: &BTreeMap<String, Clip>,
    params: &[(String, f64)],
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
                    format!("group `{g}` names an unknown state `{m}` (nor is it a group)"),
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
                    format!("state `{name}` uses `{base}`, which is not defined"),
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
                        "state `{name}`: the script {} has no function `{f}()`",
                        script.path.display()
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
                            "state `{name}` plays an unknown animation `{a}` (not in `animations`)"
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
            }),
        );
    }
    out
}

/// The transitions written at `base` (a state's or a group's `on:`),
/// validated and compiled; `group` names the group they belong to.
#[allow(clippy::too_many_arguments)]
fn build_transitions(
    on_file: &[super::file::TransitionFile],
    base: Vec<PathSeg>,
    group: Option<&str>,
    file: &ShowFile,
    loc: &YamlLocator,
    text: &str,
    script: &mut ScriptHost,
    params: &[(String, f64)],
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
                        d.push(loc.error(path, format!("unknown parameter `{p}`")));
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
                    format!("unknown event `{e}` (known: {})", events.join(", ")),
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
                d.push(loc.error(path, format!("transition to an unknown state `{s}`")));
            }
        }
        on.push(Transition {
            trigger,
            guard,
            to,
            at: loc.locate(&at).to_string(),
            group: group.map(str::to_string),
        });
    }
    on
}

/// The states in group `g`, its groups' states included, in the order
/// written (cycles are reported elsewhere and cut here).
fn group_states(file: &ShowFile, g: &str) -> Vec<String> {
    fn walk(file: &ShowFile, g: &str, depth: usize, out: &mut Vec<String>) {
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
