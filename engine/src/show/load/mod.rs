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
//!
//! The rooms: this file holds [`Show::load`] and its variants, the order
//! of the load; `checks` the show file's sizes, names and parameters,
//! checked before anything else; `states` the states built, their script
//! hooks checked; `transitions` the transitions, their guards compiled and
//! tried; `vars` the vars and the `set:` blocks that change them.

mod checks;
mod states;
mod transitions;
mod vars;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;

use crate::animation::Clip;
use crate::diag::{Diagnostic, Diagnostics, YamlLocator, did_you_mean};
use crate::figure::Figure;
use crate::ik::Calibration;
use crate::prediction::EstimatorKind;
use crate::yaml_path;

use super::Show;
use super::file::{ParamValue, ShowFile};
use super::script::{self, ScriptHost};
use checks::{check_sizes_and_names, value_problem};
use states::{build_states, group_states};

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
        // Errors in the order the files are read, each file's in line order.
        Self::load_unsorted(path, variant, running).map_err(Diagnostics::in_place_order)
    }

    fn load_unsorted(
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
                        format!(
                            "variant `{vname}` sets `{k}`, which is not in the show's params{}",
                            did_you_mean(k, file.params.keys())
                        ),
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
                        "the show has no variant `{name}` (it has: {}){}",
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        },
                        did_you_mean(name, &known)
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

        // Vars: the show's memory, written like parameters.
        let var_defs = vars::build_vars(&file, &loc, &mut d);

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
                vars: var_defs.clone(),
                joint_poses: figure
                    .pose_joints
                    .iter()
                    .map(|(n, js)| {
                        let named = js
                            .iter()
                            .map(|(j, v)| (figure.joint(*j).name.clone(), *v))
                            .collect();
                        (n.clone(), named)
                    })
                    .collect(),
                hand_poses: figure
                    .hand_poses
                    .iter()
                    .map(|(n, xy)| (n.clone(), *xy))
                    .collect(),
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

        let states = build_states(
            &file,
            &loc,
            &text,
            &mut script,
            &clips,
            &params,
            &var_defs,
            &mut d,
        );
        for (key, name) in [("initial", &file.initial), ("fallback", &file.fallback)] {
            if !file.states.contains_key(name) {
                d.push(loc.error(
                    yaml_path![key],
                    format!(
                        "{key} state `{name}` is not defined{}",
                        did_you_mean(name, file.states.keys())
                    ),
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
        // Every state must be reachable from the initial or fallback state;
        // said only when nothing else is wrong, since a misspelled target
        // (the cause) leaves the states behind it unreachable (its effect).
        if !d.has_errors() {
            check_reachable(&file, &states, &loc, &mut d);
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
            vars: var_defs,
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
            changed: Vec::new(),
            warnings,
        })
    }
}

/// States no transition leads to from the initial or fallback state, each
/// an error at its name.
fn check_reachable(
    file: &ShowFile,
    states: &BTreeMap<String, Arc<super::State>>,
    loc: &YamlLocator,
    d: &mut Diagnostics,
) {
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
}
