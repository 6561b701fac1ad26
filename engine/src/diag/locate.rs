//! Where a key path ([`PathSeg`], `joints[3].max_rad`) sits in a YAML
//! source text ([`YamlLocator`]): block mappings and sequences, and flow
//! mappings on one line; a missing step falls back to the deepest found.
//! Used to place the diagnostics found after parsing.

use std::path::Path;

use super::{Diagnostic, SourceLoc};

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
pub(super) struct Node {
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

    /// A warning diagnostic at `path`.
    pub fn warning(&self, path: impl AsRef<[PathSeg]>, message: impl Into<String>) -> Diagnostic {
        Diagnostic::warning(self.locate(path.as_ref()), message)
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
                        if key_of(text).as_deref() == Some(k.as_str()) {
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
pub(super) fn content_start(line: &str) -> Option<usize> {
    let c = line.len() - line.trim_start().len();
    let rest = &line[c..];
    if rest.is_empty() || rest.starts_with('#') || rest == "---" {
        None
    } else {
        Some(c)
    }
}

/// The key of a `key: value` line, without quotes.
pub(super) fn key_of(text: &str) -> Option<std::borrow::Cow<'_, str>> {
    // A double-quoted key may hold escaped quotes and colons.
    if let Some(rest) = text.strip_prefix('"') {
        let mut key = String::new();
        let mut chars = rest.chars();
        while let Some(c) = chars.next() {
            match c {
                '\\' => key.push(chars.next()?),
                '"' => {
                    return chars
                        .as_str()
                        .trim_start()
                        .starts_with(':')
                        .then_some(std::borrow::Cow::Owned(key));
                }
                c => key.push(c),
            }
        }
        return None;
    }
    let colon = text.find(':')?;
    let key = text[..colon].trim();
    let key = key.trim_matches(|c| c == '"' || c == '\'');
    if key.is_empty() || key.starts_with('-') {
        None
    } else {
        Some(std::borrow::Cow::Borrowed(key))
    }
}

/// What follows `key:` on a line.
pub(super) fn value_after_key(text: &str) -> &str {
    match text.find(':') {
        Some(i) => text[i + 1..].trim_start(),
        None => "",
    }
}

/// Finds `seg` inside a flow collection that starts at or after `from`.
pub(super) fn find_inline(line: &str, from: usize, seg: &PathSeg) -> Option<usize> {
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
