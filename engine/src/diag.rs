//! Diagnostics for the files people write: `file:line:col: error: message`.
//!
//! Show designers and integrators edit YAML files by hand. Every problem the
//! engine finds in one of them is reported as a [`Diagnostic`] that names the
//! file, the 1-based line and column, and what is wrong, in the format
//! compilers use so editors can jump to it.
//!
//! Syntax and type errors come with their position from `serde_yaml`. Errors
//! found after parsing (a joint limit that is inverted, a state that does not
//! exist) are placed with [`YamlLocator`], which finds the line of a key path
//! such as `joints[3].max_rad` in the source text.

use std::fmt;
use std::path::{Path, PathBuf};

/// A 1-based position in a source file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceLoc {
    pub file: PathBuf,
    pub line: usize,
    pub col: usize,
}

impl fmt::Display for SourceLoc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.col)
    }
}

/// How serious a diagnostic is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// One problem in one file, at one place.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    pub loc: SourceLoc,
    pub severity: Severity,
    pub message: String,
}

impl Diagnostic {
    pub fn error(loc: SourceLoc, message: impl Into<String>) -> Self {
        Diagnostic {
            loc,
            severity: Severity::Error,
            message: message.into(),
        }
    }

    pub fn warning(loc: SourceLoc, message: impl Into<String>) -> Self {
        Diagnostic {
            loc,
            severity: Severity::Warning,
            message: message.into(),
        }
    }

    /// A diagnostic for a whole file (line 1, column 1), for example when it
    /// cannot be read at all.
    pub fn file_error(file: &Path, message: impl Into<String>) -> Self {
        Diagnostic::error(
            SourceLoc {
                file: file.to_path_buf(),
                line: 1,
                col: 1,
            },
            message,
        )
    }

    /// Converts a `serde_yaml` parse or type error, keeping its position.
    pub fn from_yaml(file: &Path, err: &serde_yaml::Error) -> Self {
        let (line, col) = err
            .location()
            .map(|l| (l.line(), l.column()))
            .unwrap_or((1, 1));
        Diagnostic::error(
            SourceLoc {
                file: file.to_path_buf(),
                line,
                col,
            },
            clean_yaml_message(&err.to_string()),
        )
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let word = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        write!(f, "{}: {}: {}", self.loc, word, self.message)
    }
}

/// A list of diagnostics, displayed one per line.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    pub fn has_errors(&self) -> bool {
        self.0.iter().any(|d| d.severity == Severity::Error)
    }
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    pub fn len(&self) -> usize {
        self.0.len()
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

/// serde_yaml appends " at line L column C" to its messages; the location is
/// already in front of ours, so drop the repetition.
fn clean_yaml_message(msg: &str) -> String {
    match msg.find(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

/// One step of a path into a YAML document.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathSeg {
    Key(String),
    Index(usize),
}

/// Shorthand for building a path: `path!["joints", 3, "max_rad"]`.
#[macro_export]
macro_rules! yaml_path {
    ($($seg:expr),* $(,)?) => {
        vec![$($crate::diag::PathSeg::from($seg)),*]
    };
}

impl From<&str> for PathSeg {
    fn from(s: &str) -> Self {
        PathSeg::Key(s.to_string())
    }
}
impl From<String> for PathSeg {
    fn from(s: String) -> Self {
        PathSeg::Key(s)
    }
}
impl From<&String> for PathSeg {
    fn from(s: &String) -> Self {
        PathSeg::Key(s.clone())
    }
}
impl From<usize> for PathSeg {
    fn from(i: usize) -> Self {
        PathSeg::Index(i)
    }
}

/// Finds where a key path sits in a YAML source text.
///
/// It understands the block style people write by hand (indented mappings,
/// `- ` sequences) and flow mappings on one line (`{name: a, max_rad: 1}`).
/// When a step cannot be found it answers with the deepest step it found,
/// so a diagnostic always points somewhere sensible.
pub struct YamlLocator<'a> {
    file: &'a Path,
    lines: Vec<&'a str>,
}

/// A place in the text: a line, the column where its content starts, and the
/// range of lines that belong to the node there.
#[derive(Clone, Copy, Debug)]
struct Node {
    line: usize,
    col: usize,
    /// Lines `line+1 .. end` are this node's block children.
    end: usize,
    /// Indentation of the node's key (children are indented further).
    indent: usize,
}

impl<'a> YamlLocator<'a> {
    pub fn new(file: &'a Path, text: &'a str) -> Self {
        YamlLocator {
            file,
            lines: text.lines().collect(),
        }
    }

    /// The location of `path`, or of its deepest prefix that exists.
    pub fn locate(&self, path: &[PathSeg]) -> SourceLoc {
        let (line, col) = self.find(path);
        SourceLoc {
            file: self.file.to_path_buf(),
            line: line + 1,
            col: col + 1,
        }
    }

    /// An error diagnostic at `path`.
    pub fn error(&self, path: impl AsRef<[PathSeg]>, message: impl Into<String>) -> Diagnostic {
        Diagnostic::error(self.locate(path.as_ref()), message)
    }

    fn find(&self, path: &[PathSeg]) -> (usize, usize) {
        // The root: every line, indentation "below zero".
        let first = (0..self.lines.len())
            .find(|&i| content_start(self.lines[i]).is_some())
            .unwrap_or(0);
        let mut node = Node {
            line: first,
            col: 0,
            end: self.lines.len(),
            indent: 0,
        };
        let mut root = true;
        let mut best = (first, 0);
        // Set when the path continues inside a flow collection on one line.
        let mut inline: Option<(usize, usize)> = None;
        for seg in path {
            if let Some((line, col)) = inline {
                match find_inline(self.lines[line], col, seg) {
                    Some(c) => {
                        best = (line, c);
                        inline = Some((line, c));
                        continue;
                    }
                    None => return best,
                }
            }
            let found = if root {
                self.find_in_block(node.line, node.end, None, seg)
            } else {
                self.find_child(node, seg)
            };
            match found {
                Some(next) => {
                    best = (next.line, next.col);
                    node = next;
                    root = false;
                    let rest = &self.lines[next.line][next.col..];
                    let value = match rest.strip_prefix("- ") {
                        Some(item) => item.trim_start(),
                        None => value_after_key(rest),
                    };
                    if value.starts_with('{') || value.starts_with('[') {
                        let offset = rest.len() - value.len();
                        inline = Some((next.line, next.col + offset));
                    }
                }
                None => return best,
            }
        }
        best
    }

    /// Children of `node`: either written on the same line after `- ` (for a
    /// sequence item holding a mapping) or on the following, deeper lines.
    fn find_child(&self, node: Node, seg: &PathSeg) -> Option<Node> {
        let text = self.lines[node.line];
        let rest = &text[node.col..];
        // A sequence item `- key: v` holds its first key on the same line.
        if let PathSeg::Key(_) = seg
            && let Some(after_dash) = rest.strip_prefix("- ")
        {
            let col = node.col + 2 + (after_dash.len() - after_dash.trim_start().len());
            let item = Node {
                line: node.line,
                col,
                end: node.end,
                indent: col,
            };
            return self.find_in_block(node.line, node.end, Some(item), seg);
        }
        self.find_in_block(node.line + 1, node.end, None, seg)
            .filter(|n| n.indent > node.indent || node.line == n.line)
    }

    /// Searches lines `start..end` at the block's own indentation.
    fn find_in_block(
        &self,
        start: usize,
        end: usize,
        same_line: Option<Node>,
        seg: &PathSeg,
    ) -> Option<Node> {
        // The block's indentation is that of its first content line (or the
        // column after `- ` when it starts on a sequence item's line).
        let (indent, first_line) = match same_line {
            Some(n) => (n.col, n.line),
            None => {
                let l = (start..end).find(|&i| content_start(self.lines[i]).is_some())?;
                (content_start(self.lines[l])?, l)
            }
        };
        let mut index = 0usize;
        let mut i = first_line;
        while i < end {
            let line = self.lines[i];
            let (c, text) = if same_line.is_some() && i == first_line {
                (indent, &line[indent..])
            } else {
                match content_start(line) {
                    Some(c) => (c, &line[c..]),
                    None => {
                        i += 1;
                        continue;
                    }
                }
            };
            if c < indent {
                break;
            }
            if c == indent {
                let block_end = self.block_end(i, c);
                match seg {
                    PathSeg::Key(k) => {
                        if key_of(text) == Some(k.as_str()) {
                            return Some(Node {
                                line: i,
                                col: c,
                                end: block_end,
                                indent: c,
                            });
                        }
                    }
                    PathSeg::Index(n) => {
                        if text.starts_with("- ") || text == "-" {
                            if index == *n {
                                return Some(Node {
                                    line: i,
                                    col: c,
                                    end: block_end,
                                    indent: c,
                                });
                            }
                            index += 1;
                        }
                    }
                }
            }
            i += 1;
        }
        None
    }

    /// The first line after `line` whose indentation is at most `indent`
    /// (a `- ` at the same indentation also ends a sequence item).
    fn block_end(&self, line: usize, indent: usize) -> usize {
        let mut i = line + 1;
        while i < self.lines.len() {
            if let Some(c) = content_start(self.lines[i])
                && c <= indent
            {
                return i;
            }
            i += 1;
        }
        self.lines.len()
    }
}

/// Column of the first character that is not a space, if the line has
/// content that is not a comment.
fn content_start(line: &str) -> Option<usize> {
    let c = line.len() - line.trim_start().len();
    let rest = &line[c..];
    if rest.is_empty() || rest.starts_with('#') || rest == "---" {
        None
    } else {
        Some(c)
    }
}

/// The key of a `key: value` line, without quotes.
fn key_of(text: &str) -> Option<&str> {
    let colon = text.find(':')?;
    let key = text[..colon].trim();
    let key = key.trim_matches(|c| c == '"' || c == '\'');
    if key.is_empty() || key.starts_with('-') {
        None
    } else {
        Some(key)
    }
}

/// What follows `key:` on a line.
fn value_after_key(text: &str) -> &str {
    match text.find(':') {
        Some(i) => text[i + 1..].trim_start(),
        None => "",
    }
}

/// Finds `seg` inside a flow collection that starts at or after `from`.
fn find_inline(line: &str, from: usize, seg: &PathSeg) -> Option<usize> {
    let bytes = line.as_bytes();
    match seg {
        PathSeg::Key(k) => {
            let mut search = from;
            while let Some(pos) = line[search..].find(k.as_str()) {
                let at = search + pos;
                let before = if at == 0 { b' ' } else { bytes[at - 1] };
                let after = line[at + k.len()..].trim_start();
                if matches!(before, b'{' | b' ' | b',' | b'"' | b'\'') && after.starts_with(':') {
                    return Some(at);
                }
                search = at + k.len();
            }
            None
        }
        PathSeg::Index(n) => {
            // Skip to the opening bracket, then count top-level commas.
            let open = line[from..].find('[')? + from;
            let mut depth = 0i32;
            let mut index = 0usize;
            let mut start = open + 1;
            for (i, &b) in bytes.iter().enumerate().skip(open) {
                match b {
                    b'[' | b'{' => depth += 1,
                    b']' | b'}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    b',' if depth == 1 => {
                        if index == *n {
                            break;
                        }
                        index += 1;
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            if index == *n {
                let skip = line[start..].len() - line[start..].trim_start().len();
                Some(start + skip)
            } else {
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::ptr_arg)]
    use super::*;

    const DOC: &str = "\
# a figure
name: Sky
joints:
  - name: a
    max_rad: 1.0
  - name: b
    max_rad: 2.0
  - {name: c, max_rad: 3.0}
chain:
  shoulder_m: [0.0, 0.19, 2.0]
  links:
    - joint: a
      axis: [0, -1, 0]
";

    fn at(path: &Vec<PathSeg>) -> (usize, usize) {
        let loc = YamlLocator::new(Path::new("f.yaml"), DOC).locate(path);
        (loc.line, loc.col)
    }

    #[test]
    fn finds_top_level_keys() {
        assert_eq!(at(&yaml_path!["name"]), (2, 1));
        assert_eq!(at(&yaml_path!["chain"]), (9, 1));
    }

    #[test]
    fn finds_sequence_items_and_their_keys() {
        assert_eq!(at(&yaml_path!["joints", 0]), (4, 3));
        assert_eq!(at(&yaml_path!["joints", 0, "name"]), (4, 5));
        assert_eq!(at(&yaml_path!["joints", 1, "max_rad"]), (7, 5));
    }

    #[test]
    fn finds_keys_in_flow_mappings() {
        assert_eq!(at(&yaml_path!["joints", 2, "max_rad"]), (8, 15));
    }

    #[test]
    fn finds_flow_sequence_items() {
        assert_eq!(at(&yaml_path!["chain", "shoulder_m", 2]), (10, 27));
        assert_eq!(at(&yaml_path!["chain", "links", 0, "axis", 1]), (13, 17));
    }

    #[test]
    fn missing_steps_fall_back_to_the_deepest_found() {
        assert_eq!(at(&yaml_path!["joints", 1, "nope"]), (6, 3));
        assert_eq!(at(&yaml_path!["nothing"]), (2, 1));
    }

    #[test]
    fn yaml_errors_keep_their_position() {
        let err = serde_yaml::from_str::<serde_yaml::Value>("a: [1, 2\nb: 3").unwrap_err();
        let d = Diagnostic::from_yaml(Path::new("x.yaml"), &err);
        let text = d.to_string();
        assert!(text.starts_with("x.yaml:"), "{text}");
        assert!(!text.contains(" at line "), "{text}");
    }
}
