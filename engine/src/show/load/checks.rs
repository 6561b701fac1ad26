//! The show file's own checks, made before anything else is loaded: its
//! lists within their caps, its names fit to print and to draw, and each
//! parameter's value within the range its unit allows (`_m`, `_s`,
//! `_count`...). Called by [`Show::load_variant`].

use crate::diag::{Diagnostics, YamlLocator};
use crate::yaml_path;

use crate::show::file::{PARAM_UNITS, ParamValue, ShowFile, Targets, caps};

/// The show's lists within their caps, and its names fit to print and to
/// draw (letters, digits and `_`): checked before anything else is loaded.
pub(super) fn check_sizes_and_names(file: &ShowFile, loc: &YamlLocator) -> Result<(), Diagnostics> {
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
pub(super) fn value_problem(
    name: &str,
    value: &ParamValue,
    show: Option<&ParamValue>,
) -> Option<String> {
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
pub(super) fn param_problem(name: &str, value: f64) -> Option<String> {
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
