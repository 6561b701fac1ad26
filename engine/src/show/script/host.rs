//! A compiled show script and its engine ([`ScriptHost`]): compiling with
//! the show's parameters as constants, calling its functions within the
//! tick's CPU budget, compiling, evaluating and dry-running guards, and
//! what a guard reads for the rehearsal view. Called by the show runtime
//! once per load and every tick.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use rhai::{AST, CallFnOptions, Dynamic, Engine, EvalAltResult, ImmutableString, Position, Scope};

use super::api::{COMMANDS, GUARD_READS, READERS, show_value};
use super::check::{Constant, check_call, constant};
use super::error::{
    GuardError, InnerMessage, ScriptError, fn_position_in, innermost, innermost_position, module_of,
};
use super::{Budget, Known, LOAD_BUDGET, ScriptCtx, engine, lock};

/// A compiled script and its engine.
pub struct ScriptHost {
    engine: Engine,
    ast: AST,
    scope: Scope<'static>,
    pub ctx: Arc<Mutex<ScriptCtx>>,
    pub path: PathBuf,
    budget: Arc<Budget>,
    /// Every module file the script imported (for hot reload).
    pub modules: Vec<PathBuf>,
    /// The expressions that read a guard's values, compiled once each,
    /// and each guard's terms.
    read_asts: std::collections::HashMap<String, AST>,
    read_terms: std::collections::HashMap<String, Vec<String>>,
}

impl ScriptHost {
    /// Compiles `source` (from `path`) with `params` as constants; `known`
    /// lists the names the API's arguments must be among.
    pub fn compile(
        path: &Path,
        source: &str,
        params: &[(String, f64)],
        known: Known,
    ) -> Result<ScriptHost, ScriptError> {
        let mut scope = Scope::new();
        for (name, v) in params {
            scope.push_constant(name.clone(), *v);
        }
        for (name, v) in &known.flags {
            scope.push_constant(name.clone(), *v);
        }
        for (name, v) in &known.choices {
            scope.push_constant(name.clone(), ImmutableString::from(v.as_str()));
        }
        // Vars are variables of the scope (guards and `set:` read them by
        // name), kept in step with the context's values.
        for v in &known.vars {
            scope.push_dynamic(v.name.clone(), v.initial.to_dynamic());
        }
        let vars = known
            .vars
            .iter()
            .map(|v| (v.name.clone(), v.initial.clone()))
            .collect();
        let ctx = Arc::new(Mutex::new(ScriptCtx {
            known,
            vars,
            ..ScriptCtx::default()
        }));
        let folder = path.parent().unwrap_or(Path::new("."));
        let budget = Arc::new(Budget::default());
        let (engine, module_files) = engine(&ctx, folder, path, &budget);
        let ast = engine.compile(source).map_err(|e| {
            let pos = e.position();
            ScriptError {
                file: path.to_path_buf(),
                line: pos.line().unwrap_or(1),
                col: pos.position().unwrap_or(1),
                message: e.err_type().to_string(),
            }
        })?;
        let mut host = ScriptHost {
            engine,
            ast,
            scope,
            ctx,
            path: path.to_path_buf(),
            budget,
            modules: Vec::new(),
            read_asts: Default::default(),
            read_terms: Default::default(),
        };
        // Run the top level once (constants, globals, imports).
        let ast = host.ast.clone();
        host.budget.start(LOAD_BUDGET);
        let r = host.engine.run_ast_with_scope(&mut host.scope, &ast);
        host.budget.start(std::time::Duration::ZERO);
        host.budget
            .deadline_ns
            .store(0, std::sync::atomic::Ordering::Relaxed);
        r.map_err(|e| host.error(&e))?;
        host.ctx().clear_requests();
        // Imports inside functions (a shared module, `import "lib/x" as x;`
        // where it is used) are resolved now: a missing or broken module is
        // an error at load time, and its file is watched for reloads.
        let mut imports = Vec::new();
        host.ast.walk(&mut |path: &[rhai::ASTNode]| {
            if let Some(rhai::ASTNode::Stmt(rhai::Stmt::Import(x, pos))) = path.last()
                && let rhai::Expr::StringConstant(name, _) = &x.0
            {
                imports.push((name.to_string(), *pos));
            }
            true
        });
        for (name, pos) in imports {
            host.engine
                .module_resolver()
                .resolve(&host.engine, None, &name, pos)
                .map_err(|e| host.error(&e))?;
        }
        host.modules = module_files
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        Ok(host)
    }

    /// The API calls whose arguments are known at load time (literals, or
    /// the show's parameters) and would fail whenever they run: an unknown
    /// animation, colour or joint, `colors([])`, a negative twist, a rate
    /// out of range. Each is an error at the call (`check` reports it).
    pub fn check_constant_calls(&self) -> Vec<ScriptError> {
        let params: Vec<(String, f64)> = self
            .scope
            .iter()
            .filter_map(|(name, constant, v)| {
                let v = v
                    .as_float()
                    .ok()
                    .or_else(|| v.as_int().ok().map(|i| i as f64))?;
                constant.then(|| (name.to_string(), v))
            })
            .collect();
        let known = self.ctx().known.clone();
        let mut errors = Vec::new();
        self.ast.walk(&mut |path: &[rhai::ASTNode]| {
            // A call is an expression, or a statement of its own.
            let call = match path.last() {
                Some(rhai::ASTNode::Expr(rhai::Expr::FnCall(call, pos)))
                | Some(rhai::ASTNode::Stmt(rhai::Stmt::FnCall(call, pos))) => Some((call, pos)),
                _ => None,
            };
            if let Some((call, pos)) = call
                && call.namespace.is_empty()
            {
                let args: Vec<Option<Constant>> =
                    call.args.iter().map(|a| constant(a, &params)).collect();
                if let Err(message) = check_call(&call.name, &args, &known, &params) {
                    errors.push(ScriptError {
                        file: self.path.clone(),
                        line: pos.line().unwrap_or(1),
                        col: pos.position().unwrap_or(1),
                        message,
                    });
                }
            }
            true
        });
        errors
    }

    /// Starts the CPU-time budget that the calls from now on share.
    pub fn start_budget(&self, length: std::time::Duration) {
        self.budget.start(length);
    }

    /// True once this budget has run out (later calls would stop at once).
    pub fn budget_exhausted(&self) -> bool {
        self.budget.check()
    }

    /// True if the script defines `name` taking no arguments.
    /// The names of the functions the script itself defines (not its
    /// modules').
    pub fn function_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .ast
            .iter_functions()
            .map(|f| f.name.to_string())
            .collect();
        names.dedup();
        names
    }

    pub fn has_fn(&self, name: &str) -> bool {
        self.ast
            .iter_functions()
            .any(|f| f.name == name && f.params.is_empty())
    }

    /// Compiles a guard expression (written in the show file).
    pub fn compile_guard(&self, expr: &str) -> Result<AST, (usize, String)> {
        self.engine
            .compile_expression_with_scope(&self.scope, expr)
            .map_err(|e| {
                (
                    e.position().position().unwrap_or(1),
                    e.err_type().to_string(),
                )
            })
    }

    /// Evaluates a guard. Whatever it asks for is dropped: a guard reads.
    pub fn eval_guard(&mut self, guard: &AST) -> Result<bool, GuardError> {
        self.sync_vars();
        let r = self
            .engine
            .eval_ast_with_scope::<bool>(&mut self.scope, guard);
        self.ctx().clear_requests();
        r.map_err(|e| GuardError {
            over_budget: matches!(
                *e,
                EvalAltResult::ErrorTerminated(..) | EvalAltResult::ErrorTooManyOperations(..)
            ),
            message: self.describe(&e),
        })
    }

    /// What a guard reads (the API's [`READERS`] it calls, the parameters
    /// and variables it names) and their values now, for
    /// the rehearsal view's "why has it not fired". At most
    /// [`GUARD_READS`] of them, in the order written.
    pub fn guard_reads(&mut self, guard_text: &str) -> Vec<(String, String)> {
        self.sync_vars();
        if !self.read_terms.contains_key(guard_text) {
            let terms = self.terms_of(guard_text);
            for term in &terms {
                if !self.read_asts.contains_key(term)
                    && let Ok(ast) = self.engine.compile_expression(term)
                {
                    self.read_asts.insert(term.clone(), ast);
                }
            }
            self.read_terms.insert(guard_text.to_string(), terms);
        }
        let terms = self
            .read_terms
            .get(guard_text)
            .map_or(&[][..], Vec::as_slice);
        let out = terms
            .iter()
            .map(|term| {
                let value = self.read_asts.get(term).and_then(|ast| {
                    self.engine
                        .eval_ast_with_scope::<Dynamic>(&mut self.scope, ast)
                        .ok()
                });
                (
                    term.clone(),
                    value.map_or_else(|| "(cannot be read)".to_string(), |v| show_value(&v)),
                )
            })
            .collect();
        self.ctx().clear_requests();
        out
    }

    /// The readers and names a guard's text uses, in the order written.
    /// Compiled without the show's constants in scope, so none is folded
    /// away (the guard that runs is optimised with them).
    fn terms_of(&self, guard_text: &str) -> Vec<String> {
        let Ok(ast) = self
            .engine
            .compile_expression_with_scope(&Scope::new(), guard_text)
        else {
            return Vec::new();
        };
        let mut terms: Vec<String> = Vec::new();
        ast.walk(&mut |path: &[rhai::ASTNode]| {
            let term = match path.last() {
                Some(rhai::ASTNode::Expr(rhai::Expr::FnCall(call, _)))
                    if call.args.is_empty()
                        && call.namespace.is_empty()
                        && READERS.contains(&call.name.as_str()) =>
                {
                    Some(format!("{}()", call.name))
                }
                Some(rhai::ASTNode::Expr(rhai::Expr::Variable(v, _, _))) => Some(v.1.to_string()),
                _ => None,
            };
            if let Some(term) = term
                && !terms.contains(&term)
                && terms.len() < GUARD_READS
            {
                terms.push(term);
            }
            true
        });
        terms
    }

    /// The API functions a guard calls that command something (a guard
    /// only reads: its calls would take effect whenever it is tried).
    pub fn guard_commands(guard: &AST) -> Vec<String> {
        let mut found = Vec::new();
        guard.walk(&mut |path: &[rhai::ASTNode]| {
            if let Some(rhai::ASTNode::Expr(rhai::Expr::FnCall(call, _))) = path.last()
                && COMMANDS.contains(&call.name.as_str())
                && !found.contains(&call.name.to_string())
            {
                found.push(call.name.to_string());
            }
            true
        });
        found
    }

    /// Tries a guard once at load time, in a neutral moment (no ball, no
    /// throw): a guard that calls a function nobody defines, names an
    /// unknown variable, gives something other than true or false, or runs
    /// away would fail every time it is tried, so it is refused now. Other
    /// failures may depend on the moment and are left to the run.
    pub fn dry_run_guard(&mut self, guard: &AST) -> Result<(), String> {
        match self.dry_run_value(guard)? {
            Some(v) if !v.is_bool() => Err(format!(
                "a guard must be true or false, this one gives {} ({v})",
                v.type_name()
            )),
            _ => Ok(()),
        }
    }

    /// Evaluates an expression (a guard, a `set:` value) once at load time
    /// in the neutral moment: its value, `None` if it failed in a way that
    /// may depend on the moment, or the error that it would give every time
    /// (an unknown function or name, a runaway).
    pub fn dry_run_value(&mut self, expr: &AST) -> Result<Option<Dynamic>, String> {
        self.sync_vars();
        self.budget.start(LOAD_BUDGET);
        let r = self
            .engine
            .eval_ast_with_scope::<Dynamic>(&mut self.scope, expr);
        self.budget
            .deadline_ns
            .store(0, std::sync::atomic::Ordering::Relaxed);
        self.ctx().clear_requests();
        match r {
            Ok(v) => Ok(Some(v)),
            Err(e) => match innermost(&e) {
                EvalAltResult::ErrorFunctionNotFound(sig, _) => {
                    let called = sig.split([' ', '(']).next().unwrap_or("");
                    let mut known = self.function_names();
                    known.extend(READERS.iter().map(|r| r.to_string()));
                    Err(format!(
                        "calls `{sig}`, which neither the script nor the show API defines{}",
                        crate::diag::did_you_mean(called, &known)
                    ))
                }
                EvalAltResult::ErrorVariableNotFound(name, _) => {
                    let known: Vec<String> = self
                        .scope
                        .iter_raw()
                        .map(|(n, _, _)| n.to_string())
                        .collect();
                    Err(format!(
                        "`{name}` is not a parameter or a name the guard can use{}",
                        crate::diag::did_you_mean(name, &known)
                    ))
                }
                EvalAltResult::ErrorTerminated(..) | EvalAltResult::ErrorTooManyOperations(..) => {
                    Err("runs too long (a runaway loop?)".into())
                }
                _ => Ok(None),
            },
        }
    }

    /// Whether the expression `text` can be valued at load time: it names
    /// no var and calls no function (only literals, parameters and
    /// operators).
    pub fn is_constant(&self, text: &str) -> bool {
        let Ok(ast) = self
            .engine
            .compile_expression_with_scope(&Scope::new(), text)
        else {
            return false;
        };
        let vars: Vec<String> = self
            .ctx()
            .known
            .vars
            .iter()
            .map(|v| v.name.clone())
            .collect();
        let mut constant = true;
        ast.walk(&mut |path: &[rhai::ASTNode]| {
            match path.last() {
                Some(rhai::ASTNode::Expr(rhai::Expr::Variable(v, _, _)))
                    if vars.iter().any(|n| n.as_str() == v.1.as_str()) =>
                {
                    constant = false;
                }
                Some(rhai::ASTNode::Expr(rhai::Expr::FnCall(call, _)))
                | Some(rhai::ASTNode::Stmt(rhai::Stmt::FnCall(call, _)))
                    if call
                        .name
                        .chars()
                        .next()
                        .is_some_and(|c| c.is_alphabetic() || c == '_') =>
                {
                    constant = false;
                }
                _ => {}
            }
            true
        });
        constant
    }

    /// Evaluates a `set:` value now (the inputs primed, the vars as they
    /// are).
    pub fn eval_value(&mut self, expr: &AST) -> Result<Dynamic, String> {
        self.sync_vars();
        let r = self
            .engine
            .eval_ast_with_scope::<Dynamic>(&mut self.scope, expr);
        self.ctx().clear_requests();
        r.map_err(|e| self.describe(&e))
    }

    /// The vars' values now.
    pub fn var_values(&self) -> Vec<(String, crate::show::vars::VarValue)> {
        self.ctx().vars.clone()
    }

    /// Sets the vars' values (a `set:` block, a reload's carried values).
    pub fn set_var_values(&mut self, values: Vec<(String, crate::show::vars::VarValue)>) {
        self.ctx().vars = values;
        self.sync_vars();
    }

    /// The scope's vars made the context's values (a script's `set_var`
    /// changes the context).
    fn sync_vars(&mut self) {
        let values = self.ctx().vars.clone();
        for (name, v) in values {
            // (A constant of the same name, from the script's top level, is
            // refused at load; never updated, which would panic.)
            if self.scope.is_constant(&name) == Some(false) {
                self.scope.set_value(name, v.to_dynamic());
            }
        }
    }

    /// A script error as one line: the innermost message, with the module
    /// file it happened in, if not the main script.
    fn describe(&self, e: &EvalAltResult) -> String {
        let msg = e.unwrap_inner_message();
        match module_of(e) {
            Some((module, pos)) => format!(
                "{msg} (in the module `{module}`, line {}, column {})",
                pos.line().unwrap_or(1),
                pos.position().unwrap_or(1)
            ),
            None => msg,
        }
    }

    /// Calls `name()`, without re-running the script's top level.
    pub fn call(&mut self, name: &str) -> Result<Dynamic, ScriptError> {
        let options = CallFnOptions::new().eval_ast(false).rewind_scope(true);
        let ast = &self.ast;
        self.engine
            .call_fn_with_options::<Dynamic>(options, &mut self.scope, ast, name, ())
            .map_err(|e| {
                // The innermost error's position; for a script stopped by
                // its budget, the first loop written in the function; failing
                // those, the function's definition.
                let mut pos = innermost_position(&e);
                let stopped = matches!(
                    *e,
                    EvalAltResult::ErrorTerminated(..) | EvalAltResult::ErrorTooManyOperations(..)
                );
                let in_loop = if stopped { self.loop_in(name) } else { None };
                if let Some(p) = in_loop {
                    pos = p;
                }
                if pos.is_none() {
                    pos = self.fn_position(name);
                }
                let message = match *e {
                    EvalAltResult::ErrorTerminated(..) => format!(
                        "in {name}(): the script used its CPU budget ({:.0} ms for the tick) and was stopped {} (a runaway or slow loop?)",
                        self.budget.length_ms(),
                        if in_loop.is_some() { "in this loop" } else { "here" }
                    ),
                    _ => format!("in {name}(): {}", self.describe(&e)),
                };
                ScriptError {
                    file: self.path.clone(),
                    line: pos.line().unwrap_or(1),
                    col: pos.position().unwrap_or(1),
                    message,
                }
            })
    }

    /// Where `fn name(` is written in the script.
    /// The first loop (`loop`, `while`, `do`, `for`) written in the body of
    /// the function `name` in the show's script, if it has one: where a
    /// script stopped by its budget most likely ran away.
    fn loop_in(&self, name: &str) -> Option<Position> {
        let src = std::fs::read_to_string(&self.path).ok()?;
        let start = fn_position_in(&src, name).line()?;
        // The function ends where the next one starts (or the file does).
        let end = src
            .lines()
            .enumerate()
            .skip(start)
            .find(|(_, l)| l.trim_start().starts_with("fn "))
            .map_or(usize::MAX, |(i, _)| i + 1);
        let mut first: Option<Position> = None;
        self.ast.walk(&mut |path: &[rhai::ASTNode]| {
            if let Some(rhai::ASTNode::Stmt(
                rhai::Stmt::While(_, p) | rhai::Stmt::Do(_, _, p) | rhai::Stmt::For(_, p),
            )) = path.last()
                && let Some(line) = p.line()
                && line >= start
                && line < end
                && first
                    .is_none_or(|f| (line, p.position()) < (f.line().unwrap_or(0), f.position()))
            {
                first = Some(*p);
            }
            true
        });
        first
    }

    fn fn_position(&self, name: &str) -> Position {
        std::fs::read_to_string(&self.path).map_or(Position::NONE, |src| fn_position_in(&src, name))
    }

    fn error(&self, e: &EvalAltResult) -> ScriptError {
        let pos = innermost_position(e);
        let pos = if pos.is_none() { e.position() } else { pos };
        // An import's failure is placed at the import in this script.
        let pos = match e {
            EvalAltResult::ErrorInModule(_, _, p) => *p,
            _ => pos,
        };
        ScriptError {
            file: self.path.clone(),
            line: pos.line().unwrap_or(1),
            col: pos.position().unwrap_or(1),
            message: self.describe(e),
        }
    }

    pub fn ctx(&self) -> MutexGuard<'_, ScriptCtx> {
        lock(&self.ctx)
    }
}
