//! The show's `vars:` and its `set:` blocks built from the file: each var's
//! name, kind and initial value checked like a parameter's; each `set:`
//! (on a transition, `set_on_enter:` or `set_on_exit:` on a state) naming
//! vars the show has, its expressions compiled, never commanding, and tried
//! once in the neutral moment guards are tried in. A value that can be seen
//! at load (an expression of literals and parameters only) must fit its
//! var; any expression must give the var's kind. Called by
//! [`super::Show::load_variant`] (the vars) and by `states`/`transitions`
//! (the sets).

use std::collections::BTreeMap;

use crate::diag::{Diagnostics, PathSeg, YamlLocator, did_you_mean};
use crate::show::file::{ParamValue, SetValue, ShowFile, caps};
use crate::show::script::ScriptHost;
use crate::show::vars::{VarDef, VarKind, VarSet, VarValue};
use crate::yaml_path;

use super::checks::value_problem;

/// The show's vars, checked: names, kinds (a number's unit in its name),
/// initial values in their range, no name shared with a parameter.
pub(super) fn build_vars(file: &ShowFile, loc: &YamlLocator, d: &mut Diagnostics) -> Vec<VarDef> {
    let mut out = Vec::new();
    if file.vars.len() > caps::VARS {
        d.push(loc.error(
            yaml_path!["vars"],
            format!(
                "a show has at most {} vars, this one {}",
                caps::VARS,
                file.vars.len()
            ),
        ));
        return out;
    }
    for (name, v) in &file.vars {
        if !crate::figure::valid_name(name) {
            d.push(loc.error(
                yaml_path!["vars", name],
                format!("var name `{name}`: use letters, digits and `_` (at most 64, starting with a letter)"),
            ));
            continue;
        }
        if file.params.contains_key(name) {
            d.push(loc.error(
                yaml_path!["vars", name],
                format!("`{name}` is a parameter and a var: give the var another name"),
            ));
            continue;
        }
        if let Some(msg) = value_problem(name, v, None) {
            d.push(loc.error(
                yaml_path!["vars", name],
                msg.replacen("parameter", "var", 1),
            ));
            continue;
        }
        let (kind, initial) = match v {
            ParamValue::Number(x) => match VarKind::number_for(name) {
                Some(k) => (k, VarValue::Number(*x)),
                None => continue,
            },
            ParamValue::Flag(b) => (VarKind::Flag, VarValue::Flag(*b)),
            ParamValue::Choice { choice, of } => (
                VarKind::Choice(of.clone()),
                VarValue::Choice(choice.clone()),
            ),
        };
        out.push(VarDef {
            name: name.clone(),
            kind,
            initial,
        });
    }
    out
}

/// A `set:` block written at `base` (`[..., "set"]`), validated and compiled.
pub(super) fn build_sets(
    block: &BTreeMap<String, SetValue>,
    base: Vec<PathSeg>,
    vars: &[VarDef],
    loc: &YamlLocator,
    script: &mut ScriptHost,
    d: &mut Diagnostics,
) -> Vec<VarSet> {
    let mut out = Vec::new();
    if block.len() > caps::SETS {
        d.push(loc.error(base, format!("a `set:` sets at most {} vars", caps::SETS)));
        return out;
    }
    for (var, value) in block {
        let mut at = base.clone();
        at.push(PathSeg::Key(var.clone()));
        let Some(def) = vars.iter().find(|v| v.name == *var) else {
            d.push(loc.error(
                at,
                format!(
                    "set: the show has no var `{var}`{} (vars are declared under `vars:`)",
                    did_you_mean(var, vars.iter().map(|v| &v.name))
                ),
            ));
            continue;
        };
        let text = value.expression();
        let ast = match script.compile_guard(&text) {
            Ok(ast) => ast,
            Err((_, msg)) => {
                d.push(loc.error(at, format!("set `{var}` to `{text}`: {msg}")));
                continue;
            }
        };
        let commands = ScriptHost::guard_commands(&ast);
        if !commands.is_empty() {
            d.push(loc.error(
                at,
                format!(
                    "set `{var}` to `{text}`: it calls {}, which command the figure or the show: a value only reads",
                    commands.iter().map(|c| format!("`{c}()`")).collect::<Vec<_>>().join(", ")
                ),
            ));
            continue;
        }
        match script.dry_run_value(&ast) {
            Err(msg) => {
                d.push(loc.error(at, format!("set `{var}` to `{text}`: {msg}")));
                continue;
            }
            Ok(Some(v)) => {
                let seen_at_load = script.is_constant(&text);
                match def.check(&v) {
                    Err(msg) if seen_at_load || !def.same_kind(&v) => {
                        d.push(loc.error(at, format!("set `{var}` to `{text}`: {msg}")));
                        continue;
                    }
                    _ => {}
                }
            }
            // Depends on the moment (it failed in the neutral one): the run
            // says so if it keeps failing.
            Ok(None) => {}
        }
        out.push(VarSet {
            var: var.clone(),
            text,
            ast,
            at: loc.locate(&at).to_string(),
        });
    }
    out
}
