//! What a show declares and never uses: parameters, animations, script
//! functions and vars no guard, script or `set:` expression reads, each a
//! warning at its declaration (`skyshow check` prints them, and so do
//! `run` and a reload; the show still loads and runs).
//!
//! Uses are found by name in the text that can use them: the script and
//! its modules, the guards, the transitions' times, the states' `play`
//! lists and functions. A name counts as used where it appears as a whole
//! word (so `param("settle_s")` and `play("shrug")` count). A var counts
//! as read where a guard, the script (`get_var("x")` or its name) or the
//! value of a `set:` names it; the var a `set:` or `set_var` sets is not
//! read by that. A var never read says which name written where it could
//! be read is one slip from it (did you mean?).

use std::path::Path;

use crate::diag::{Diagnostic, Diagnostics, SourceLoc, YamlLocator};
use crate::yaml_path;

use super::file::{Number, ShowFile};

/// Whether `name` appears in `text` as a whole word (letters, digits and
/// `_` on neither side), counting at most `limit` appearances.
fn appearances(text: &str, name: &str, limit: usize) -> usize {
    let word = |c: char| c.is_alphanumeric() || c == '_';
    let mut n = 0;
    let mut from = 0;
    while let Some(i) = text[from..].find(name) {
        let start = from + i;
        let end = start + name.len();
        let before = text[..start].chars().next_back();
        let after = text[end..].chars().next();
        if !before.is_some_and(word) && !after.is_some_and(word) {
            n += 1;
            if n >= limit {
                break;
            }
        }
        from = end;
    }
    n
}

/// The warnings for `file` (at `loc`), whose script and modules are
/// `scripts` (path and text) and whose script defines `functions`.
pub(super) fn warnings(
    file: &ShowFile,
    loc: &YamlLocator,
    scripts: &[(&Path, String)],
    functions: &[String],
) -> Diagnostics {
    let mut d = Diagnostics::default();
    // Everything in the show file that can name a parameter, an animation
    // or a function: guards, transition times, plays, state functions.
    let mut show_uses = String::new();
    let transitions = file
        .states
        .values()
        .flat_map(|s| &s.on)
        .chain(file.groups.values().flat_map(|g| &g.on));
    for t in transitions {
        show_uses += t.guard.as_deref().unwrap_or_default();
        show_uses.push('\n');
        for n in [&t.after_s, &t.after_catch_s].into_iter().flatten() {
            if let Number::Param(p) = n {
                show_uses += p;
                show_uses.push('\n');
            }
        }
    }
    for s in file.states.values() {
        for name in s
            .play
            .iter()
            .chain(&s.play_one_of)
            .chain(s.enter.iter())
            .chain(s.tick.iter())
            .chain(s.exit.iter())
        {
            show_uses += name;
            show_uses.push('\n');
        }
    }
    // What reads vars besides the guards: the values of every `set:`.
    let mut set_values = String::new();
    let sets = file
        .states
        .values()
        .flat_map(|s| s.set_on_enter.values().chain(s.set_on_exit.values()))
        .chain(
            file.states
                .values()
                .flat_map(|s| &s.on)
                .chain(file.groups.values().flat_map(|g| &g.on))
                .flat_map(|t| t.set.values()),
        );
    for v in sets {
        set_values += &v.expression();
        set_values.push('\n');
    }
    let script_text: String = scripts
        .iter()
        .map(|(_, t)| t.as_str())
        .collect::<Vec<_>>()
        .join("\n");
    for name in file.params.keys() {
        if appearances(&show_uses, name, 1) == 0 && appearances(&script_text, name, 1) == 0 {
            d.push(loc.warning(
                yaml_path!["params", name],
                format!(
                    "parameter `{name}` is never used (no guard, transition or script names it): remove it, or use it"
                ),
            ));
        }
    }
    for name in file.animations.keys() {
        if appearances(&show_uses, name, 1) == 0 && appearances(&script_text, name, 1) == 0 {
            d.push(loc.warning(
                yaml_path!["animations", name],
                format!(
                    "animation `{name}` is never played (no state's `play` and no script names it)"
                ),
            ));
        }
    }
    for name in file.vars.keys() {
        // `set_var("x", ..)` sets x; it does not read it.
        let sets_in_script = ["\"", "'"]
            .iter()
            .map(|q| appearances(&script_text, &format!("set_var({q}{name}{q}"), usize::MAX))
            .sum::<usize>();
        let read = appearances(&show_uses, name, 1) > 0
            || appearances(&set_values, name, 1) > 0
            || appearances(&script_text, name, sets_in_script + 1) > sets_in_script;
        if read {
            continue;
        }
        let words: Vec<&str> = [
            show_uses.as_str(),
            set_values.as_str(),
            script_text.as_str(),
        ]
        .into_iter()
        .flat_map(|t| t.split(|c: char| !(c.is_alphanumeric() || c == '_')))
        .filter(|w| !w.is_empty() && !file.vars.contains_key(*w))
        .collect();
        let slip = match crate::diag::closest(name, &words) {
            Some(w) => {
                format!("; `{w}` is written where it could be read: did you mean `{name}` there?")
            }
            None => String::new(),
        };
        d.push(loc.warning(
            yaml_path!["vars", name],
            format!(
                "var `{name}` is never read (no guard, script or `set:` value reads it, so its value changes nothing): remove it, or read it{slip}"
            ),
        ));
    }
    let Some((main_path, main_text)) = scripts.first() else {
        return d;
    };
    for f in functions {
        // Its definition is one appearance; a call or a state another.
        if appearances(&show_uses, f, 1) == 0 && appearances(&script_text, f, 2) < 2 {
            let at = main_text
                .find(&format!("fn {f}("))
                .map_or((1, 1), |i| line_col(main_text, i));
            d.push(Diagnostic::warning(
                SourceLoc {
                    file: main_path.to_path_buf(),
                    line: at.0,
                    col: at.1,
                },
                format!(
                    "function `{f}()` is never called (no state's enter, tick or exit, no guard and no other function calls it)"
                ),
            ));
        }
    }
    d
}

/// The 1-based line and column of byte `i` in `text`.
fn line_col(text: &str, i: usize) -> (usize, usize) {
    let before = &text[..i];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_counts_as_a_whole_word_only() {
        assert_eq!(appearances("settle_s + settle_short", "settle_s", 5), 1);
        assert_eq!(appearances("param(\"settle_s\")", "settle_s", 5), 1);
        assert_eq!(appearances("xsettle_s", "settle_s", 5), 0);
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
