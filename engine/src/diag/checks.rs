//! Range checks for the numbers of one file ([`Checks`]): each number
//! finite and within its physical range (its unit in its key), each list
//! within its size cap, collected as diagnostics at their keys.

use super::{Diagnostics, PathSeg, YamlLocator, num, path_text};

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
