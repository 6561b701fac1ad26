//! A script's failures: [`ScriptError`] (placed in its file, as
//! `file:line:col: error: ...`), [`GuardError`], and the helpers that find
//! the innermost message, module and position inside Rhai's nested errors.

use std::path::PathBuf;

use rhai::{EvalAltResult, Position};

use super::MAX_OPERATIONS;

/// A script failure, placed in its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptError {
    pub file: PathBuf,
    pub line: usize,
    pub col: usize,
    pub message: String,
}

impl std::fmt::Display for ScriptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}:{}: error: {}",
            self.file.display(),
            self.line,
            self.col,
            self.message
        )
    }
}

/// Why a guard could not be evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct GuardError {
    /// It ran past the tick's budget (the show goes to its fallback).
    pub over_budget: bool,
    pub message: String,
}

impl std::fmt::Display for GuardError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// The innermost error, through function calls and modules.
pub(super) fn innermost(e: &EvalAltResult) -> &EvalAltResult {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, _, inner, _)
        | EvalAltResult::ErrorInModule(_, inner, _) => innermost(inner),
        other => other,
    }
}

/// The module an error happened in, and where in it.
pub(super) fn module_of(e: &EvalAltResult) -> Option<(String, Position)> {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, src, inner, pos) => module_of(inner).or_else(|| {
            (!src.is_empty()).then(|| (src.clone(), innermost_position(inner).or_else(*pos)))
        }),
        EvalAltResult::ErrorInModule(name, inner, _) => module_of(inner)
            .or_else(|| (!name.is_empty()).then(|| (name.clone(), innermost_position(inner)))),
        _ => None,
    }
}

/// The position of the innermost error that has one.
pub(super) fn innermost_position(e: &EvalAltResult) -> Position {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, _, inner, pos) => {
            let p = innermost_position(inner);
            if p.is_none() { *pos } else { p }
        }
        EvalAltResult::ErrorInModule(_, _, pos) => *pos,
        other => other.position(),
    }
}

pub(super) trait InnerMessage {
    fn unwrap_inner_message(&self) -> String;
}

impl InnerMessage for EvalAltResult {
    /// The innermost error's message (a function call wraps the error of
    /// the function it called).
    fn unwrap_inner_message(&self) -> String {
        match self {
            EvalAltResult::ErrorInFunctionCall(_, _, inner, _)
            | EvalAltResult::ErrorInModule(_, inner, _) => inner.unwrap_inner_message(),
            EvalAltResult::ErrorTerminated(..) => {
                "the script used its CPU budget and was stopped (a runaway or slow loop?)".into()
            }
            EvalAltResult::ErrorModuleNotFound(what, _) => format!("cannot import \"{what}\""),
            EvalAltResult::ErrorRuntime(v, _) => v.to_string(),
            EvalAltResult::ErrorTooManyOperations(_) => format!(
                "the script ran past {MAX_OPERATIONS} operations in one call (a runaway loop?)"
            ),
            other => other
                .to_string()
                .split(" (line ")
                .next()
                .unwrap_or_default()
                .to_string(),
        }
    }
}

/// Where `fn name(` is written in `src`.
pub(super) fn fn_position_in(src: &str, name: &str) -> Position {
    let needle = format!("fn {name}(");
    for (i, line) in src.lines().enumerate() {
        if let Some(c) = line.find(&needle) {
            return Position::new((i + 1) as u16, (c + 1) as u16);
        }
    }
    Position::NONE
}
