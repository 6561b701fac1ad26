//! The CSV files people bring: a recorded take's `frames.csv` and
//! `truth.csv`, `skyshow predict`'s measurements.
//!
//! [`Csv`] reads one row at a time (a file of millions of rows is never held
//! whole), from a regular file of at most [`crate::diag::caps::CSV_BYTES`].
//! It takes the line ends of any system (`\n`, `\r\n`, a lone `\r`) and a
//! leading byte-order mark, skips blank lines, checks the header and the
//! number of fields, and caps a line at [`MAX_LINE_BYTES`]. Every error
//! names the file and the line, and quotes at most a short, escaped piece
//! of what it found ([`crate::diag::quote`]). Fields are split at commas and
//! trimmed; quoting (`"a,b"`) is not part of these formats.

use std::fs::File;
use std::io::{BufRead, BufReader, Take};
use std::path::{Path, PathBuf};

use crate::diag::quote;

/// The longest line a CSV may have (a row of paths is far shorter).
pub const MAX_LINE_BYTES: usize = 64 << 10;

/// A CSV problem, at its file and line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{message}", path.display(), line.map(|l| format!("line {l}: ")).unwrap_or_default())]
pub struct CsvError {
    pub path: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

/// A CSV file opened for reading, its header checked.
pub struct Csv {
    path: PathBuf,
    reader: BufReader<Take<File>>,
    /// The number of the last line read (1-based).
    line_no: usize,
    columns: usize,
}

impl Csv {
    /// Opens `path` and checks that its first line is `header`.
    pub fn open(path: &Path, header: &[&str]) -> Result<Csv, CsvError> {
        let file =
            crate::diag::open_capped(path, crate::diag::caps::CSV_BYTES).map_err(|e| CsvError {
                path: path.to_path_buf(),
                line: None,
                message: format!("cannot read: {e}"),
            })?;
        let mut csv = Csv {
            path: path.to_path_buf(),
            reader: BufReader::new(file),
            line_no: 0,
            columns: header.len(),
        };
        let first = match csv.next_line()? {
            Some(l) => l,
            None => return Err(csv.error_at(None, "empty file")),
        };
        let first = first.strip_prefix('\u{feff}').unwrap_or(&first);
        let got: Vec<&str> = first.split(',').map(str::trim).collect();
        if got != header {
            return Err(csv.error(format!(
                "expected the header `{}`, found `{}`",
                header.join(","),
                quote(first.trim())
            )));
        }
        Ok(csv)
    }

    /// The next row that is not blank: its line number and its fields.
    pub fn next_row(&mut self) -> Result<Option<(usize, Vec<String>)>, CsvError> {
        loop {
            let Some(line) = self.next_line()? else {
                return Ok(None);
            };
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
            if fields.len() != self.columns {
                return Err(self.error(format!(
                    "expected {} fields, found {}",
                    self.columns,
                    fields.len()
                )));
            }
            return Ok(Some((self.line_no, fields)));
        }
    }

    /// An error at the last line read.
    pub fn error(&self, message: impl Into<String>) -> CsvError {
        self.error_at(Some(self.line_no), message)
    }

    fn error_at(&self, line: Option<usize>, message: impl Into<String>) -> CsvError {
        CsvError {
            path: self.path.clone(),
            line,
            message: message.into(),
        }
    }

    /// The next line without its end (`\n`, `\r\n` or `\r`), or None at
    /// the end of the file.
    fn next_line(&mut self) -> Result<Option<String>, CsvError> {
        let mut bytes = Vec::new();
        let mut ended = false;
        loop {
            let line = Some(self.line_no + 1);
            let path = &self.path;
            let buf = self.reader.fill_buf().map_err(|e| CsvError {
                path: path.clone(),
                line,
                message: e.to_string(),
            })?;
            if buf.is_empty() {
                break;
            }
            let end = buf.iter().position(|&b| b == b'\n' || b == b'\r');
            let take = end.unwrap_or(buf.len());
            if bytes.len() + take > MAX_LINE_BYTES {
                self.line_no += 1;
                return Err(self.error(format!(
                    "the line is longer than {MAX_LINE_BYTES} bytes (is this a CSV of this kind?)"
                )));
            }
            bytes.extend_from_slice(&buf[..take]);
            match end {
                Some(i) => {
                    let cr = buf[i] == b'\r';
                    self.reader.consume(i + 1);
                    if cr {
                        // A `\r\n` is one line end.
                        if let Ok([b'\n', ..]) = self.reader.fill_buf() {
                            self.reader.consume(1);
                        }
                    }
                    ended = true;
                    break;
                }
                None => self.reader.consume(take),
            }
        }
        if bytes.is_empty() && !ended {
            return Ok(None);
        }
        self.line_no += 1;
        String::from_utf8(bytes).map(Some).map_err(|e| {
            self.error(format!(
                "not UTF-8 text (byte {} of the line)",
                e.utf8_error().valid_up_to() + 1
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(text: &[u8]) -> Result<Vec<(usize, Vec<String>)>, CsvError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.csv");
        std::fs::write(&path, text).unwrap();
        let mut csv = Csv::open(&path, &["a", "b"])?;
        let mut out = Vec::new();
        while let Some(r) = csv.next_row()? {
            out.push(r);
        }
        Ok(out)
    }

    #[test]
    fn every_line_end_and_a_bom_read_the_same() {
        let want = vec![
            (2, vec!["1".to_string(), "x".to_string()]),
            (4, vec!["2".to_string(), "y".to_string()]),
        ];
        for text in [
            &b"a,b\n1,x\n\n2,y\n"[..],
            b"a,b\r\n1,x\r\n\r\n2,y\r\n",
            b"a,b\r1,x\r\r2,y",
            b"\xef\xbb\xbfa, b\n1 , x\n\n2,y",
        ] {
            assert_eq!(
                rows(text).unwrap(),
                want,
                "{:?}",
                String::from_utf8_lossy(text)
            );
        }
    }

    #[test]
    fn problems_name_their_line_and_quote_little() {
        let e = rows(b"a,b\n1,x,3\n").unwrap_err().to_string();
        assert!(
            e.ends_with("f.csv: line 2: expected 2 fields, found 3"),
            "{e}"
        );
        let e = rows(b"").unwrap_err().to_string();
        assert!(e.ends_with("f.csv: empty file"), "{e}");
        let long = format!("{}\n", "q".repeat(5000));
        let e = rows(long.as_bytes()).unwrap_err().to_string();
        assert!(
            e.contains("line 1: expected the header `a,b`, found `qqq"),
            "{e}"
        );
        assert!(e.len() < 400 && e.contains("(5000 bytes in all)"), "{e}");
        let huge = format!("a,b\n1,{}\n", "p".repeat(MAX_LINE_BYTES + 10));
        let e = rows(huge.as_bytes()).unwrap_err().to_string();
        assert!(
            e.contains("line 2: the line is longer than 65536 bytes"),
            "{e}"
        );
        let e = rows(b"a,b\n1,\xff\n").unwrap_err().to_string();
        assert!(e.contains("line 2: not UTF-8 text (byte 3"), "{e}");
        let e = rows(b"a,b\n\x1b[2J,x\x07\n").map(|r| format!("{r:?}"));
        assert!(e.is_ok());
    }
}
