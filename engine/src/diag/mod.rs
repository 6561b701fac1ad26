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
//!
//! Every file a person writes is read with [`read_text`]: a regular file
//! (not a device, a FIFO or a folder, wherever a link points), at most a
//! size cap, UTF-8. [`non_finite_numbers`] finds every NaN or infinity in a
//! YAML document (`.nan`, `.inf`, `1e999`) at its place, so no loader takes
//! one; [`Checks`] states the physical range of each number it does take.
//! A diagnostic prints what it quotes from a file with control characters
//! escaped, so nothing in a file can drive the terminal.
//!
//! The rooms: this file holds the diagnostic itself ([`Diagnostic`],
//! [`Diagnostics`]); `text` quoting and escaping what a file says; `read`
//! reading files people write under their size caps ([`caps`]); `yaml` the
//! guarded YAML parse and its non-finite numbers; `checks` the range checks;
//! `locate` finding a key path's line and column ([`YamlLocator`]);
//! `suggest` the known name closest to a misspelled one ("did you mean").

mod checks;
mod locate;
mod read;
mod suggest;
mod text;
mod yaml;

use std::fmt;
use std::path::{Path, PathBuf};

pub use checks::Checks;
pub use locate::{PathSeg, YamlLocator};
use locate::{content_start, key_of};
pub use read::{ReadError, caps, join_clean, open_capped, read_text};
pub use suggest::{closest, did_you_mean};
pub use text::{QUOTE_CHARS, num, printable, printable_lines, quote, quote_n, quote_path};
pub use yaml::{MAX_FLOW_DEPTH, MAX_INDENT_COLS, non_finite_numbers, parse_yaml, path_text};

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

    /// [`Diagnostic::from_yaml`], with the text to place errors that give a
    /// byte position instead of a line (a control character in the file).
    pub fn from_yaml_in(file: &Path, text: &str, err: &serde_yaml::Error) -> Self {
        let mut d = Self::from_yaml(file, err);
        let msg = err.to_string();
        if let Some(i) = msg.find(" at position ")
            && let Ok(pos) = msg[i + 13..].trim().parse::<usize>()
            && pos <= text.len()
        {
            let mut cut = pos;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            let before = &text[..cut];
            d.loc.line = before.matches('\n').count() + 1;
            d.loc.col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            d.message = msg[..i].to_string();
        }
        // A duplicate key is reported at its mapping's first key: point at
        // the second time the key is given instead.
        if let Some(i) = d.message.find("duplicate entry with key \"") {
            let key = d.message[i + 26..]
                .split('"')
                .next()
                .unwrap_or("")
                .to_string();
            let indent = d.loc.col - 1;
            let mut seen = 0;
            for (n, line) in text.lines().enumerate().skip(d.loc.line - 1) {
                let Some(c) = content_start(line) else {
                    continue;
                };
                if c < indent {
                    break;
                }
                let at = &line[c..];
                let at = at.strip_prefix("- ").unwrap_or(at);
                if c == indent && key_of(at).as_deref() == Some(key.as_str()) {
                    seen += 1;
                    if seen == 2 {
                        d.loc.line = n + 1;
                        break;
                    }
                }
            }
        }
        d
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
        write!(f, "{}: {}: {}", self.loc, word, printable(&self.message))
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

    /// The diagnostics in the order a reader meets them: each file's in line
    /// and column order, the files in the order they were first reported
    /// (a show file before the animation it names), and the same message at
    /// the same place said once (a transition copied by `use:` is one
    /// mistake).
    pub fn in_place_order(mut self) -> Self {
        let mut files: Vec<PathBuf> = Vec::new();
        for d in &self.0 {
            if !files.contains(&d.loc.file) {
                files.push(d.loc.file.clone());
            }
        }
        let rank = |f: &PathBuf| files.iter().position(|x| x == f).unwrap_or(usize::MAX);
        self.0
            .sort_by_key(|d| (rank(&d.loc.file), d.loc.line, d.loc.col));
        let mut out: Vec<Diagnostic> = Vec::with_capacity(self.0.len());
        for d in self.0 {
            if !out.contains(&d) {
                out.push(d);
            }
        }
        Diagnostics(out)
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

#[cfg(test)]
mod tests {
    #![allow(clippy::ptr_arg)]
    use super::*;
    use crate::yaml_path;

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
    fn non_finite_numbers_are_found_at_their_place() {
        // (`1e999` is no YAML float: a typed parse refuses it as a string.)
        let text = "a: 1.0\nb:\n  - {x: .nan, y: 2}\n  - -.inf\nc: .Inf\n";
        let d = non_finite_numbers(&YamlLocator::new(Path::new("f.yaml"), text), text);
        let lines: Vec<String> = d.0.iter().map(|d| d.to_string()).collect();
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(
            lines[0].starts_with("f.yaml:3:6: error: `b[0].x` must be a finite number, got NaN"),
            "{lines:?}"
        );
        assert!(
            lines[1].starts_with("f.yaml:4:3: error: `b[1]`"),
            "{lines:?}"
        );
        assert!(lines[2].starts_with("f.yaml:5:1: error: `c`"), "{lines:?}");
        #[derive(serde::Deserialize, Debug)]
        struct X {
            #[allow(dead_code)]
            c: f64,
        }
        assert!(serde_yaml::from_str::<X>("c: 1e999").is_err());
    }

    #[test]
    fn control_characters_are_escaped_when_printed() {
        let d = Diagnostic::file_error(Path::new("f.yaml"), "name `a\u{1b}[2Jb\0`");
        assert_eq!(
            d.to_string(),
            "f.yaml:1:1: error: name `a\\u{1b}[2Jb\\u{0}`"
        );
    }

    #[test]
    fn devices_and_large_files_are_not_read() {
        assert!(matches!(
            read_text(Path::new("/dev/zero"), 100),
            Err(ReadError::NotAFile(_))
        ));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.yaml");
        std::fs::write(&p, "x".repeat(101)).unwrap();
        assert!(matches!(
            read_text(&p, 100),
            Err(ReadError::TooLarge {
                size: 101,
                cap: 100
            })
        ));
        std::fs::write(&p, [b'a', 0xff]).unwrap();
        assert_eq!(read_text(&p, 100), Err(ReadError::NotUtf8(1)));
        #[cfg(unix)]
        {
            let link = dir.path().join("zero.yaml");
            std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
            let e = read_text(&link, 100).unwrap_err().to_string();
            assert!(e.contains("leads to /dev/zero"), "{e}");
        }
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
