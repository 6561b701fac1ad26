//! The sandbox a show's script runs in: the Rhai engine with its limits
//! ([`engine`]), imports only from inside the show's folder
//! ([`SandboxResolver`]) and the CPU-time budget the calls of a tick share
//! ([`Budget`], thread CPU time in ns). Called by [`super::ScriptHost`] when
//! it compiles a script.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rhai::{Dynamic, Engine, EvalAltResult, Position, Scope};

use super::api::register_api;
use super::{MAX_MODULES, MAX_OPERATIONS, ScriptCtx, lock};

/// The CPU-time budget of the script calls in progress.
#[derive(Debug, Default)]
pub struct Budget {
    /// Thread CPU time (ns) after which calls stop; 0: no budget.
    pub(super) deadline_ns: std::sync::atomic::AtomicU64,
    exhausted: std::sync::atomic::AtomicBool,
    /// The budget's length, for messages.
    length_ns: std::sync::atomic::AtomicU64,
}

impl Budget {
    pub(super) fn start(&self, length: std::time::Duration) {
        use std::sync::atomic::Ordering::Relaxed;
        let len = length.as_nanos() as u64;
        self.length_ns.store(len, Relaxed);
        self.deadline_ns
            .store(crate::clock::thread_cpu_ns() + len, Relaxed);
        self.exhausted.store(false, Relaxed);
    }

    /// True (and remembered) once the budget's time has passed.
    pub(super) fn check(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        if self.exhausted.load(Relaxed) {
            return true;
        }
        let d = self.deadline_ns.load(Relaxed);
        if d != 0 && crate::clock::thread_cpu_ns() > d {
            self.exhausted.store(true, Relaxed);
            return true;
        }
        false
    }

    pub(super) fn length_ms(&self) -> f64 {
        self.length_ns.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-6
    }
}

/// Imports for show scripts: only files inside the show's folder.
///
/// `import "lib"` names `lib.rhai` in the show's folder. The path is
/// resolved (links followed) and must stay inside the folder, also resolved;
/// it must be a regular file of at most [`crate::diag::caps::SCRIPT_BYTES`].
/// A module being imported while it is still loading is a cycle, refused
/// with the chain of files. Modules are compiled once per load and cached.
pub struct SandboxResolver {
    root: PathBuf,
    /// The resolved root, for the inside check.
    root_resolved: PathBuf,
    /// Files loading now: the main script, then the chain of imports.
    loading: Mutex<Vec<PathBuf>>,
    cache: Mutex<std::collections::BTreeMap<PathBuf, rhai::Shared<rhai::Module>>>,
    /// Every module file resolved, for the hot reload's watch.
    pub files: Arc<Mutex<Vec<PathBuf>>>,
}

impl SandboxResolver {
    pub fn new(root: &Path, main_script: &Path) -> SandboxResolver {
        let main = std::fs::canonicalize(main_script).unwrap_or_else(|_| main_script.to_path_buf());
        SandboxResolver {
            root: root.to_path_buf(),
            root_resolved: std::fs::canonicalize(root).unwrap_or_else(|_| root.to_path_buf()),
            loading: Mutex::new(vec![main]),
            cache: Mutex::new(Default::default()),
            files: Arc::new(Mutex::new(Vec::new())),
        }
    }

    /// A refused import. (Rhai replaces a resolver's "module not found"
    /// by its own message, so the reason travels as a runtime error in an
    /// unnamed module.)
    fn refuse(path: &str, why: String, pos: Position) -> Box<EvalAltResult> {
        Box::new(EvalAltResult::ErrorInModule(
            String::new(),
            Box::new(EvalAltResult::ErrorRuntime(
                format!("cannot import \"{path}\": {why}").into(),
                pos,
            )),
            pos,
        ))
    }

    /// The file `import "path"` names, checked.
    fn locate(&self, path: &str, pos: Position) -> Result<PathBuf, Box<EvalAltResult>> {
        let rel = Path::new(path);
        if path.is_empty()
            || rel.is_absolute()
            || rel.components().any(|c| {
                !matches!(
                    c,
                    std::path::Component::Normal(_) | std::path::Component::CurDir
                )
            })
        {
            return Err(Self::refuse(
                path,
                format!(
                    "imports name a file inside the show's folder {}, without `..` or a leading `/`",
                    self.root.display()
                ),
                pos,
            ));
        }
        let file = self.root.join(rel).with_extension("rhai");
        let resolved = std::fs::canonicalize(&file)
            .map_err(|e| Self::refuse(path, format!("cannot open {}: {e}", file.display()), pos))?;
        if !resolved.starts_with(&self.root_resolved) {
            return Err(Self::refuse(
                path,
                format!(
                    "{} leads to {}, outside the show's folder {}: imports must stay inside it",
                    file.display(),
                    resolved.display(),
                    self.root.display()
                ),
                pos,
            ));
        }
        Ok(resolved)
    }
}

impl rhai::ModuleResolver for SandboxResolver {
    fn resolve(
        &self,
        engine: &Engine,
        _source: Option<&str>,
        path: &str,
        pos: Position,
    ) -> Result<rhai::Shared<rhai::Module>, Box<EvalAltResult>> {
        let file = self.locate(path, pos)?;
        if let Some(m) = self
            .cache
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&file)
        {
            return Ok(m.clone());
        }
        {
            let mut loading = self.loading.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(i) = loading.iter().position(|f| *f == file) {
                let chain: Vec<String> = loading[i..]
                    .iter()
                    .chain(std::iter::once(&file))
                    .map(|f| {
                        f.file_name()
                            .map_or_else(|| f.display().to_string(), |n| n.to_string_lossy().into())
                    })
                    .collect();
                return Err(Self::refuse(
                    path,
                    format!("an import cycle: {}", chain.join(" imports ")),
                    pos,
                ));
            }
            if loading.len() > MAX_MODULES {
                return Err(Self::refuse(path, "imports nested too deep".into(), pos));
            }
            loading.push(file.clone());
        }
        let result = (|| {
            let text =
                crate::diag::read_text(&file, crate::diag::caps::SCRIPT_BYTES).map_err(|e| {
                    Self::refuse(path, format!("cannot read {}: {e}", file.display()), pos)
                })?;
            let mut ast = engine
                .compile(&text)
                .map_err(|e| EvalAltResult::ErrorInModule(path.to_string(), e.into(), pos))?;
            ast.set_source(file.display().to_string());
            rhai::Module::eval_ast_as_new(Scope::new(), &ast, engine)
                .map(rhai::Shared::new)
                .map_err(|e| Box::new(EvalAltResult::ErrorInModule(path.to_string(), e, pos)))
        })();
        self.loading
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .retain(|f| *f != file);
        let module = result?;
        self.files
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(file.clone());
        self.cache
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(file, module.clone());
        Ok(module)
    }
}

/// The engine with the sandbox and the API registered on `ctx`; `script`
/// is the main script (in `folder`), `budget` the CPU-time budget its calls
/// share. Returns the engine and the list its resolver fills with module
/// files.
pub fn engine(
    ctx: &Arc<Mutex<ScriptCtx>>,
    folder: &Path,
    script: &Path,
    budget: &Arc<Budget>,
) -> (Engine, Arc<Mutex<Vec<PathBuf>>>) {
    let mut e = Engine::new();
    let resolver = SandboxResolver::new(folder, script);
    let files = resolver.files.clone();
    e.set_module_resolver(resolver);
    e.disable_symbol("eval");
    e.set_max_operations(MAX_OPERATIONS);
    e.set_max_call_levels(32);
    e.set_max_expr_depths(64, 32);
    e.set_max_string_size(4096);
    e.set_max_array_size(1000);
    e.set_max_map_size(1000);
    e.set_max_modules(MAX_MODULES);
    {
        let budget = budget.clone();
        e.on_progress(move |ops| {
            // Reading the thread's CPU clock costs about as much as a few
            // dozen cheap operations: look every 16.
            (ops % 16 == 0 && budget.check()).then(|| Dynamic::from("budget"))
        });
    }
    e.on_print({
        let ctx = ctx.clone();
        move |s| lock(&ctx).log(s)
    });
    e.on_debug({
        let ctx = ctx.clone();
        move |s, _, _| lock(&ctx).log(s)
    });
    register_api(&mut e, ctx);
    (e, files)
}
