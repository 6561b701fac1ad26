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

/// `text` with control characters escaped (`\u{1b}`), so that a name or a
/// log line from a file cannot move the cursor, clear the screen or hide
/// what follows. Tabs stay.
pub fn printable(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if (c.is_control() && c != '\t') || is_format_char(c) {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

/// The most characters of a file's or a network peer's text a message
/// quotes.
pub const QUOTE_CHARS: usize = 120;

/// A piece of text from a file or the network, for a message: escaped as
/// [`printable`] does, and cut to [`QUOTE_CHARS`] characters with its
/// length said (a 5 MB path in a CSV is not a 5 MB console line).
pub fn quote(text: &str) -> String {
    quote_n(text, QUOTE_CHARS)
}

/// [`quote`] with a cap of `chars` characters (a whole message from a
/// helper process, say).
pub fn quote_n(text: &str, chars: usize) -> String {
    let mut at = text.char_indices();
    match at.nth(chars) {
        None => printable(text),
        Some((cut, _)) => format!(
            "{}... ({} bytes in all)",
            printable(&text[..cut]),
            text.len()
        ),
    }
}

/// A path from a file or the network, for a message: [`quote`]d.
pub fn quote_path(path: &Path) -> String {
    quote(&path.to_string_lossy())
}

/// Invisible characters that change how text around them shows: the
/// bidirectional overrides and isolates (U+202A-202E, U+2066-2069), marks,
/// zero-width characters and the byte-order mark.
fn is_format_char(c: char) -> bool {
    matches!(c, '\u{200B}'..='\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2060}'..='\u{2069}' | '\u{FEFF}')
}

/// A number for a message: plain when it reads well, in exponent form
/// when it is huge or tiny (1e308, not 309 digits).
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// [`printable`], keeping line breaks (a message of several lines).
pub fn printable_lines(text: &str) -> String {
    text.split('\n')
        .map(printable)
        .collect::<Vec<_>>()
        .join("\n")
}

/// Why a file people write could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReadError {
    #[error("{0}")]
    Io(String),
    #[error("it is not a regular file (a folder, a device or a FIFO{0})")]
    NotAFile(String),
    #[error("it is {size} bytes, more than the {cap} bytes such a file may have")]
    TooLarge { size: u64, cap: u64 },
    #[error("it is not UTF-8 text (byte {0})")]
    NotUtf8(usize),
}

/// Size caps for the files people write.
pub mod caps {
    /// Show, figure, animation, perception, camera and scenario files.
    pub const YAML_BYTES: u64 = 1 << 20;
    /// A calibration file (thousands of samples).
    pub const CALIBRATION_BYTES: u64 = 16 << 20;
    /// A Rhai script or module.
    pub const SCRIPT_BYTES: u64 = 256 << 10;
    /// A CSV of measurements or frames.
    pub const CSV_BYTES: u64 = 256 << 20;
}

/// `dir` joined with `rel`, with `.` and `name/..` taken out, so messages
/// name `shows/animations/x.yaml` rather than `shows/../shows/animations/x.yaml`;
/// the path as joined if the shorter one would name another file (a link
/// on the way).
pub fn join_clean(dir: &Path, rel: impl AsRef<Path>) -> std::path::PathBuf {
    use std::path::Component;
    let joined = dir.join(rel);
    let mut out = std::path::PathBuf::new();
    for c in joined.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other),
        }
    }
    if out.as_os_str().is_empty() {
        return joined;
    }
    let same = match (std::fs::canonicalize(&joined), std::fs::canonicalize(&out)) {
        (Ok(a), Ok(b)) => a == b,
        (Err(_), Err(_)) => true,
        _ => false,
    };
    if same { out } else { joined }
}

/// Reads a text file of at most `cap` bytes. Links are followed, but what
/// they lead to must be a regular file: `/dev/zero` or a FIFO is refused
/// before a byte is read (reading one would never end).
pub fn read_text(path: &Path, cap: u64) -> Result<String, ReadError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| ReadError::Io(e.to_string()))?;
    if !meta.is_file() {
        let target = std::fs::canonicalize(path)
            .ok()
            .filter(|t| t != path)
            .map(|t| format!(": it leads to {}", t.display()))
            .unwrap_or_default();
        return Err(ReadError::NotAFile(target));
    }
    if meta.len() > cap {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            cap,
        });
    }
    let file = open_regular(path)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow between the two looks: never read past the cap.
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    if bytes.len() as u64 > cap {
        return Err(ReadError::TooLarge {
            size: bytes.len() as u64,
            cap,
        });
    }
    String::from_utf8(bytes).map_err(|e| ReadError::NotUtf8(e.utf8_error().valid_up_to()))
}

/// Opens a regular file of at most `cap` bytes for reading line by line
/// (CSV files): the same checks as [`read_text`], and reading stops at the
/// cap whatever the file does meanwhile.
pub fn open_capped(path: &Path, cap: u64) -> Result<std::io::Take<std::fs::File>, ReadError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| ReadError::Io(e.to_string()))?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile(String::new()));
    }
    if meta.len() > cap {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            cap,
        });
    }
    let file = open_regular(path)?;
    Ok(file.take(cap))
}

/// Opens `path` for reading without waiting, and checks that what was
/// opened is a regular file: a file swapped for a FIFO after the first look
/// would otherwise block the open.
fn open_regular(path: &Path) -> Result<std::fs::File, ReadError> {
    use std::os::unix::fs::OpenOptionsExt;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    match file.metadata() {
        Ok(m) if m.is_file() => Ok(file),
        Ok(_) => Err(ReadError::NotAFile(String::new())),
        Err(e) => Err(ReadError::Io(e.to_string())),
    }
}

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
fn too_deep(path: &Path, text: &str) -> Option<Diagnostic> {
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

fn walk_numbers(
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

/// Range checks for the numbers of one file, collected as diagnostics at
/// their keys: each number finite and within its physical range, each list
/// within its size cap.
pub struct Checks<'a> {
    pub loc: &'a YamlLocator<'a>,
    pub diags: Diagnostics,
}

impl<'a> Checks<'a> {
    pub fn new(loc: &'a YamlLocator<'a>) -> Self {
        Checks {
            loc,
            diags: Diagnostics::default(),
        }
    }

    pub fn fail(&mut self, path: Vec<PathSeg>, message: impl Into<String>) {
        self.diags.push(self.loc.error(&path, message));
    }

    /// `value` in `[lo, hi]`, `unit` for the message (`rad`, `m/s`, ...).
    pub fn range(&mut self, path: Vec<PathSeg>, value: f64, lo: f64, hi: f64, unit: &str) {
        if !(value.is_finite() && value >= lo && value <= hi) {
            let name = path_text(&path);
            self.fail(
                path,
                format!(
                    "`{name}` must be from {} to {} {unit}, got {}",
                    num(lo),
                    num(hi),
                    num(value)
                ),
            );
        }
    }

    /// `value` in `(0, hi]`.
    pub fn positive(&mut self, path: Vec<PathSeg>, value: f64, hi: f64, unit: &str) {
        if !(value.is_finite() && value > 0.0 && value <= hi) {
            let name = path_text(&path);
            self.fail(
                path,
                format!(
                    "`{name}` must be more than 0 and at most {} {unit}, got {}",
                    num(hi),
                    num(value)
                ),
            );
        }
    }

    /// Each of a vector's components within `±limit`.
    pub fn vector(&mut self, path: Vec<PathSeg>, v: &[f64], limit: f64, unit: &str) {
        for (i, &x) in v.iter().enumerate() {
            let mut p = path.clone();
            p.push(PathSeg::Index(i));
            self.range(p, x, -limit, limit, unit);
        }
    }

    /// A list of at most `max` items.
    pub fn count(&mut self, path: Vec<PathSeg>, n: usize, max: usize, what: &str) {
        if n > max {
            let name = path_text(&path);
            self.fail(
                path,
                format!("`{name}` has {n} {what}, more than the {max} allowed"),
            );
        }
    }

    pub fn into_result(self) -> Result<(), Diagnostics> {
        if self.diags.is_empty() {
            Ok(())
        } else {
            Err(self.diags)
        }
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
fn key_of(text: &str) -> Option<std::borrow::Cow<'_, str>> {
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
