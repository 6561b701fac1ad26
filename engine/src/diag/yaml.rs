//! The guarded YAML parse ([`parse_yaml`]): nesting, duplicate keys and
//! non-finite numbers are refused at their place before the typed parse,
//! whose errors keep their position. Called by every YAML loader.

use std::path::Path;

use super::{Diagnostic, Diagnostics, PathSeg, SourceLoc, YamlLocator};

/// The deepest nesting a YAML file may have (flow brackets, or block
/// indentation in columns): parsing cost grows with its square, and no
/// file people write comes near it.
pub const MAX_FLOW_DEPTH: usize = 64;
pub const MAX_INDENT_COLS: usize = 256;

/// Parses a YAML file people write, refusing before the typed parse what
/// it would let through: nesting deeper than [`MAX_FLOW_DEPTH`] or
/// [`MAX_INDENT_COLS`], a key given twice in the same mapping, NaN or
/// infinity anywhere; then the typed parse, whose errors keep their place.
pub fn parse_yaml<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
) -> Result<T, Diagnostics> {
    if let Some(d) = too_deep(path, text) {
        return Err(Diagnostics(vec![d]));
    }
    let value: serde_yaml::Value = serde_yaml::from_str(text)
        .map_err(|e| Diagnostics(vec![Diagnostic::from_yaml_in(path, text, &e)]))?;
    let file: T = serde_yaml::from_str(text)
        .map_err(|e| Diagnostics(vec![Diagnostic::from_yaml_in(path, text, &e)]))?;
    let loc = YamlLocator::new(path, text);
    let mut d = Diagnostics::default();
    let mut at = Vec::new();
    walk_numbers(&value, &mut at, &mut |p, v| {
        d.push(loc.error(
            p,
            format!(
                "`{}` must be a finite number, got {v} (NaN and infinity are not allowed in any file)",
                path_text(p)
            ),
        ));
    });
    if d.is_empty() { Ok(file) } else { Err(d) }
}

/// Nesting past the limits, located where it goes too deep.
pub(super) fn too_deep(path: &Path, text: &str) -> Option<Diagnostic> {
    let at = |line: usize, col: usize| SourceLoc {
        file: path.to_path_buf(),
        line: line + 1,
        col: col + 1,
    };
    let mut depth = 0usize;
    let mut quote: Option<char> = None;
    for (i, line) in text.lines().enumerate() {
        let indent = line.len() - line.trim_start_matches(' ').len();
        if indent > MAX_INDENT_COLS && !line.trim().is_empty() {
            return Some(Diagnostic::error(
                at(i, indent),
                format!(
                    "this line is indented {indent} columns, more than the {MAX_INDENT_COLS} a file may nest"
                ),
            ));
        }
        let mut prev = ' ';
        let mut escaped = false;
        for (j, c) in line.char_indices() {
            match quote {
                Some(q) => {
                    if q == '"' && c == '\\' && !escaped {
                        escaped = true;
                        continue;
                    }
                    if c == q && !escaped {
                        quote = None;
                    }
                    escaped = false;
                }
                None => match c {
                    '#' if prev.is_whitespace() => break,
                    '"' | '\'' => quote = Some(c),
                    '[' | '{' => {
                        depth += 1;
                        if depth > MAX_FLOW_DEPTH {
                            return Some(Diagnostic::error(
                                at(i, j),
                                format!("brackets nested deeper than {MAX_FLOW_DEPTH}"),
                            ));
                        }
                    }
                    ']' | '}' => depth = depth.saturating_sub(1),
                    _ => {}
                },
            }
            prev = c;
        }
    }
    None
}

/// Every NaN or infinite number in a YAML document, as an error at its
/// place (`what` names the kind of file). An unparsable document gives
/// none: the typed parse reports it.
pub fn non_finite_numbers(loc: &YamlLocator, text: &str) -> Diagnostics {
    let mut d = Diagnostics::default();
    let Ok(doc) = serde_yaml::from_str::<serde_yaml::Value>(text) else {
        return d;
    };
    let mut path = Vec::new();
    walk_numbers(&doc, &mut path, &mut |path, v| {
        d.push(loc.error(
            path,
            format!(
                "`{}` must be a finite number, got {v} (NaN and infinity are not allowed in any file)",
                path_text(path)
            ),
        ));
    });
    d
}

pub(super) fn walk_numbers(
    v: &serde_yaml::Value,
    path: &mut Vec<PathSeg>,
    bad: &mut dyn FnMut(&[PathSeg], f64),
) {
    match v {
        serde_yaml::Value::Number(n) => {
            if let Some(f) = n.as_f64()
                && !f.is_finite()
            {
                bad(path, f);
            }
        }
        serde_yaml::Value::Sequence(items) => {
            for (i, item) in items.iter().enumerate() {
                path.push(PathSeg::Index(i));
                walk_numbers(item, path, bad);
                path.pop();
            }
        }
        serde_yaml::Value::Mapping(m) => {
            for (k, item) in m {
                let key = match k {
                    serde_yaml::Value::String(s) => s.clone(),
                    other => serde_yaml::to_string(other)
                        .unwrap_or_default()
                        .trim()
                        .to_string(),
                };
                path.push(PathSeg::Key(key));
                walk_numbers(item, path, bad);
                path.pop();
            }
        }
        serde_yaml::Value::Tagged(t) => walk_numbers(&t.value, path, bad),
        _ => {}
    }
}

/// A key path as people read it: `joints[3].max_rad`.
pub fn path_text(path: &[PathSeg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            PathSeg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            PathSeg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}
