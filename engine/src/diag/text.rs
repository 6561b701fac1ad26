//! Text from a file made safe and short to print: control and format
//! characters escaped, quotes cut to [`QUOTE_CHARS`], numbers written for
//! a person. Used by every diagnostic and console line that quotes a file.

use std::path::Path;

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
pub(super) fn is_format_char(c: char) -> bool {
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
