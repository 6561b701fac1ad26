//! The show's memory: `vars:`, their kinds and values, the `set:` blocks
//! that change them, and what a reload does with the values of a running
//! show.
//!
//! A var is written like a parameter (docs/SHOWS.md): a number whose name
//! ends with its unit (the unit's range is the var's: `_count` a whole
//! number 0 to 10^6, `_s` 0 to 3600 ...), `true` or `false`, or one word of
//! a list. Its value changes through `set:` on transitions and
//! `set_on_enter:` / `set_on_exit:` on states (expressions over vars,
//! parameters and the readers, evaluated by the script host) or
//! `set_var` in the script. A new value is checked against the var's kind
//! and range ([`VarDef::check`]); one that does not fit is refused and the
//! var keeps its value. Built by `load/vars.rs`, read by the runtime
//! (`runtime/transitions.rs` applies the sets, `mod.rs` carries values
//! over a reload with [`carry_over`]) and by the script API.

use std::fmt;

use rhai::Dynamic;

use super::file::PARAM_UNITS;

/// A var's kind, with what it may hold.
#[derive(Debug, Clone, PartialEq)]
pub enum VarKind {
    /// A number in `lo..=hi` (its unit's range); `whole` for `_count`.
    Number {
        lo: f64,
        hi: f64,
        whole: bool,
    },
    Flag,
    /// One of these words.
    Choice(Vec<String>),
}

impl VarKind {
    /// The kind for a number named `name` (its unit ends it), if it has a
    /// unit.
    pub fn number_for(name: &str) -> Option<VarKind> {
        PARAM_UNITS
            .iter()
            .find(|(u, _, _)| name.ends_with(u))
            .map(|&(u, lo, hi)| VarKind::Number {
                lo,
                hi,
                whole: u == "_count",
            })
    }

    /// What kind it is, for messages.
    pub fn word(&self) -> &'static str {
        match self {
            VarKind::Number { .. } => "a number",
            VarKind::Flag => "true or false",
            VarKind::Choice(_) => "a choice",
        }
    }
}

/// A var's value.
#[derive(Debug, Clone, PartialEq)]
pub enum VarValue {
    Number(f64),
    Flag(bool),
    Choice(String),
}

impl VarValue {
    /// The value for Rhai (numbers as `f64`, like parameters).
    pub fn to_dynamic(&self) -> Dynamic {
        match self {
            VarValue::Number(x) => Dynamic::from_float(*x),
            VarValue::Flag(b) => Dynamic::from_bool(*b),
            VarValue::Choice(w) => Dynamic::from(rhai::ImmutableString::from(w.as_str())),
        }
    }
}

impl fmt::Display for VarValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            // A whole number as one (a count), else as a person reads it.
            VarValue::Number(x) if x.fract() == 0.0 && x.abs() < 1e15 => write!(f, "{x:.0}"),
            VarValue::Number(x) => f.write_str(&crate::show::script::show_number(*x, None)),
            VarValue::Flag(b) => write!(f, "{b}"),
            VarValue::Choice(w) => write!(f, "{w}"),
        }
    }
}

/// A var as the show declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct VarDef {
    pub name: String,
    pub kind: VarKind,
    pub initial: VarValue,
}

impl VarDef {
    /// `value` as this var's value, or why it does not fit (NaN, out of
    /// the range, not a whole number, another kind, a word not in the list).
    pub fn check(&self, value: &Dynamic) -> Result<VarValue, String> {
        let name = &self.name;
        match &self.kind {
            VarKind::Number { lo, hi, whole } => {
                let x = value
                    .as_float()
                    .ok()
                    .or_else(|| value.as_int().ok().map(|i| i as f64))
                    .ok_or_else(|| {
                        format!(
                            "`{name}` is a number, and this gives {} ({value})",
                            value.type_name()
                        )
                    })?;
                if !x.is_finite() {
                    return Err(format!("`{name}` must be a finite number, this gives {x}"));
                }
                if !(*lo..=*hi).contains(&x) {
                    return Err(format!(
                        "`{name}` must be from {lo} to {hi}, this gives {}",
                        crate::diag::num(x)
                    ));
                }
                if *whole && x.fract() != 0.0 {
                    return Err(format!(
                        "`{name}` is a count, a whole number; this gives {x}"
                    ));
                }
                Ok(VarValue::Number(x))
            }
            VarKind::Flag => value.as_bool().map(VarValue::Flag).map_err(|_| {
                format!(
                    "`{name}` is true or false, and this gives {} ({value})",
                    value.type_name()
                )
            }),
            VarKind::Choice(words) => {
                let w = value.clone().into_immutable_string().map_err(|_| {
                    format!(
                        "`{name}` is one of {}, and this gives {} ({value})",
                        words.join(", "),
                        value.type_name()
                    )
                })?;
                if words.iter().any(|x| x.as_str() == w.as_str()) {
                    Ok(VarValue::Choice(w.to_string()))
                } else {
                    Err(format!(
                        "`{name}` is one of {}, and this gives `{w}`",
                        words.join(", ")
                    ))
                }
            }
        }
    }

    /// Whether `value` is of this var's kind (a number, a yes/no, a word),
    /// whatever its value.
    pub fn same_kind(&self, value: &Dynamic) -> bool {
        match &self.kind {
            VarKind::Number { .. } => value.is_float() || value.is_int(),
            VarKind::Flag => value.is_bool(),
            VarKind::Choice(_) => value.is_string(),
        }
    }

    /// Whether `value` fits this var (a value kept across a reload).
    pub fn fits(&self, value: &VarValue) -> bool {
        self.check(&value.to_dynamic()).is_ok()
    }
}

/// One var's new value in a `set:` block: its expression compiled, and
/// where it is written.
#[derive(Debug, Clone)]
pub struct VarSet {
    pub var: String,
    /// The expression as written (a number or `true` as its text).
    pub text: String,
    pub ast: rhai::AST,
    /// `file:line:col` of the var's key in the block.
    pub at: String,
}

/// What a reload did with the running show's vars.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Carried {
    /// Kept with their running value.
    pub kept: Vec<String>,
    /// New: at their initial value.
    pub new: Vec<String>,
    /// No longer in the show.
    pub dropped: Vec<String>,
    /// Their kind changed or their value no longer fits: back at their
    /// initial value.
    pub restarted: Vec<String>,
}

impl Carried {
    /// "vars: kept a, b; new c; restarted d (its kind or range changed)",
    /// or nothing when the show has and had no vars.
    pub fn describe(&self) -> Option<String> {
        let mut parts = Vec::new();
        for (word, list) in [
            ("kept", &self.kept),
            ("new", &self.new),
            ("dropped", &self.dropped),
        ] {
            if !list.is_empty() {
                parts.push(format!("{word} {}", list.join(", ")));
            }
        }
        if !self.restarted.is_empty() {
            parts.push(format!(
                "restarted at the initial value {} (kind, range or words changed)",
                self.restarted.join(", ")
            ));
        }
        (!parts.is_empty()).then(|| format!("vars: {}", parts.join("; ")))
    }
}

/// The values the new show's vars start with after a reload: by name from
/// `running` where the var is kept and its value fits its new kind (a
/// changed initial value does not reset it), else its initial value.
pub fn carry_over(
    running: &[(String, VarValue)],
    new: &[VarDef],
) -> (Vec<(String, VarValue)>, Carried) {
    let mut c = Carried::default();
    let mut values = Vec::with_capacity(new.len());
    for def in new {
        match running.iter().find(|(n, _)| *n == def.name) {
            Some((_, v)) if def.fits(v) => {
                c.kept.push(def.name.clone());
                values.push((def.name.clone(), v.clone()));
            }
            Some(_) => {
                c.restarted.push(def.name.clone());
                values.push((def.name.clone(), def.initial.clone()));
            }
            None => {
                c.new.push(def.name.clone());
                values.push((def.name.clone(), def.initial.clone()));
            }
        }
    }
    for (n, _) in running {
        if !new.iter().any(|d| d.name == *n) {
            c.dropped.push(n.clone());
        }
    }
    (values, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(name: &str, v: f64) -> VarDef {
        VarDef {
            name: name.into(),
            kind: VarKind::number_for(name).unwrap(),
            initial: VarValue::Number(v),
        }
    }

    #[test]
    fn a_value_must_fit_its_var() {
        let d = count("misses_count", 0.0);
        assert_eq!(d.check(&Dynamic::from_int(3)), Ok(VarValue::Number(3.0)));
        assert!(
            d.check(&Dynamic::from_float(f64::NAN))
                .unwrap_err()
                .contains("finite")
        );
        assert!(
            d.check(&Dynamic::from_float(-1.0))
                .unwrap_err()
                .contains("from 0 to")
        );
        assert!(
            d.check(&Dynamic::from_float(1.5))
                .unwrap_err()
                .contains("whole")
        );
        assert!(
            d.check(&Dynamic::from_bool(true))
                .unwrap_err()
                .contains("is a number")
        );
        let mood = VarDef {
            name: "mood".into(),
            kind: VarKind::Choice(vec!["calm".into(), "cross".into()]),
            initial: VarValue::Choice("calm".into()),
        };
        assert!(mood.check(&Dynamic::from("cross")).is_ok());
        assert!(
            mood.check(&Dynamic::from("angry"))
                .unwrap_err()
                .contains("calm, cross")
        );
    }

    #[test]
    fn a_reload_keeps_fits_restarts_and_drops_by_name() {
        let running = vec![
            ("a_count".to_string(), VarValue::Number(5.0)),
            ("b_count".to_string(), VarValue::Number(5.0)),
            ("gone".to_string(), VarValue::Flag(true)),
            ("c".to_string(), VarValue::Flag(true)),
        ];
        let c_choice = VarDef {
            name: "c".into(),
            kind: VarKind::Choice(vec!["x".into()]),
            initial: VarValue::Choice("x".into()),
        };
        // `a_count`'s initial value changed: it keeps running; `b_count` is
        // now a fraction, where 5 does not fit; `c` changed its kind.
        let new = vec![
            count("a_count", 1.0),
            count("fresh_count", 2.0),
            VarDef {
                name: "b_count".into(),
                kind: VarKind::Number {
                    lo: 0.0,
                    hi: 1.0,
                    whole: false,
                },
                initial: VarValue::Number(0.5),
            },
            c_choice,
        ];
        let (values, c) = carry_over(&running, &new);
        assert_eq!(
            values,
            vec![
                ("a_count".to_string(), VarValue::Number(5.0)),
                ("fresh_count".to_string(), VarValue::Number(2.0)),
                ("b_count".to_string(), VarValue::Number(0.5)),
                ("c".to_string(), VarValue::Choice("x".into())),
            ]
        );
        assert_eq!(c.kept, vec!["a_count"]);
        assert_eq!(c.new, vec!["fresh_count"]);
        assert_eq!(c.restarted, vec!["b_count", "c"]);
        assert_eq!(c.dropped, vec!["gone"]);
        assert_eq!(
            c.describe().unwrap(),
            "vars: kept a_count; new fresh_count; dropped gone; restarted at the initial value b_count, c (kind, range or words changed)"
        );
        assert_eq!(Carried::default().describe(), None);
    }
}
