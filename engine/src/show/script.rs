//! Rhai scripts: compiled once per load, called per tick, sandboxed.
//!
//! The show designers' API (docs/SHOWS.md lists it) reads the tick's inputs
//! (the ball, its prediction, the miss cues, the guest, times, parameters)
//! and writes requests (the hand's target, the fingers, animations, gaze,
//! the active ball colours, log lines) into a [`ScriptCtx`] shared with the
//! registered functions. A script cannot command the figure any other way:
//! what it asks for goes through the IK, the animation layers and then the
//! safety envelope.
//!
//! The sandbox ([`SandboxResolver`], [`engine`]): no `eval`; imports only
//! of files inside the show's folder, wherever a link points (each path is
//! resolved and must stay inside), regular files of at most 256 KiB, an
//! import cycle is an error naming the cycle; at most 200 000 operations per
//! call, 32 call levels, strings of 4 KiB, arrays and maps of 1000 items; a
//! CPU-time budget shared by every call in a tick ([`ScriptHost::start_budget`],
//! 10 ms: a slow or runaway script costs at most that one tick, then the
//! show goes to its fallback); at most 20 log lines and 16 animation
//! requests per tick. The API checks its arguments (an unknown colour,
//! animation or joint is an error at its call). A call that breaks a limit
//! or fails returns an error with its position in the script.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use nalgebra::Vector3;
use rhai::{AST, CallFnOptions, Dynamic, Engine, EvalAltResult, ImmutableString, Position, Scope};

use crate::animation::gaze::GazeTarget;
use crate::rng::RandomStream;

/// What a script sees and asks for during one call.
#[derive(Debug, Default)]
pub struct ScriptCtx {
    // Inputs.
    pub now_s: f64,
    pub state: String,
    pub state_time_s: f64,
    pub ball_m: Option<Vector3<f64>>,
    pub catch_m: Option<Vector3<f64>>,
    pub time_to_catch_s: Option<f64>,
    pub catch_frozen: bool,
    /// The catching plane's height (from the calibration).
    pub plane_z_m: f64,
    /// The IK reaches the catch point without a joint limit.
    pub catch_reachable: bool,
    /// The throw's latest prediction was within reach (kept after it).
    pub catch_was_reachable: bool,
    pub below_plane: bool,
    pub behind: bool,
    pub lost: bool,
    pub guest_m: Option<Vector3<f64>>,
    pub throws: i64,
    pub params: Vec<(String, f64)>,
    pub playing: Vec<String>,
    // Requests.
    pub hand_target: Option<Option<Vector3<f64>>>,
    /// How far the torso may twist to reach the hand's target (rad).
    pub twist_allow_rad: Option<f64>,
    pub fingers: Option<f64>,
    /// Clips to start, with their playback rates.
    pub play: Vec<(String, f64)>,
    pub stop: Vec<String>,
    pub gaze: Option<GazeTarget>,
    pub colors: Option<Vec<String>>,
    pub logs: Vec<String>,
    /// Procedural joint targets (`set_joint`), and joints released.
    pub set_joints: Vec<(String, f64)>,
    pub release_joints: Vec<String>,
    pub joint_names: Vec<String>,
    pub rng: Option<RandomStream>,
    /// Log lines dropped this tick (over [`MAX_LOGS_PER_TICK`]).
    pub logs_dropped: usize,
    /// What the show's files define, for checking the API's arguments.
    pub known: Known,
}

/// What the API's names must be among: the ball colours the pipeline
/// knows, the show's animations, the figure's joints.
#[derive(Debug, Clone, Default)]
pub struct Known {
    pub colors: Vec<String>,
    pub clips: Vec<String>,
    pub joints: Vec<String>,
    /// The show's yes/no parameters and choices: constants too.
    pub flags: Vec<(String, bool)>,
    pub choices: Vec<(String, String)>,
}

impl ScriptCtx {
    /// Forgets every request (after a dry run at load time).
    pub fn clear_requests(&mut self) {
        self.hand_target = None;
        self.twist_allow_rad = None;
        self.fingers = None;
        self.play.clear();
        self.stop.clear();
        self.gaze = None;
        self.colors = None;
        self.logs.clear();
        self.logs_dropped = 0;
        self.set_joints.clear();
        self.release_joints.clear();
    }

    fn log(&mut self, line: &str) {
        if self.logs.len() < MAX_LOGS_PER_TICK {
            self.logs.push(line.to_string());
        } else {
            self.logs_dropped += 1;
        }
    }
}

/// Log lines a script may write per tick (`log`, `print`, `debug`); more
/// are counted and dropped.
pub const MAX_LOGS_PER_TICK: usize = 20;
/// `play`/`stop` requests per tick: more is a runaway loop, an error.
pub const MAX_CLIP_REQUESTS_PER_TICK: usize = 16;
/// The CPU time every script call of one tick may use together.
pub const TICK_BUDGET: std::time::Duration = std::time::Duration::from_millis(10);
/// A fresh budget for the fallback state's `enter()` after a failure.
pub const FALLBACK_BUDGET: std::time::Duration = std::time::Duration::from_millis(5);
/// The budget for a script's top level and each guard's dry run at load.
pub const LOAD_BUDGET: std::time::Duration = std::time::Duration::from_millis(500);
/// Modules one script may import (directly or not).
pub const MAX_MODULES: usize = 32;

/// The CPU-time budget of the script calls in progress.
#[derive(Debug, Default)]
pub struct Budget {
    /// Thread CPU time (ns) after which calls stop; 0: no budget.
    deadline_ns: std::sync::atomic::AtomicU64,
    exhausted: std::sync::atomic::AtomicBool,
    /// The budget's length, for messages.
    length_ns: std::sync::atomic::AtomicU64,
}

impl Budget {
    fn start(&self, length: std::time::Duration) {
        use std::sync::atomic::Ordering::Relaxed;
        let len = length.as_nanos() as u64;
        self.length_ns.store(len, Relaxed);
        self.deadline_ns
            .store(crate::runtime::clock::thread_cpu_ns() + len, Relaxed);
        self.exhausted.store(false, Relaxed);
    }

    /// True (and remembered) once the budget's time has passed.
    fn check(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        if self.exhausted.load(Relaxed) {
            return true;
        }
        let d = self.deadline_ns.load(Relaxed);
        if d != 0 && crate::runtime::clock::thread_cpu_ns() > d {
            self.exhausted.store(true, Relaxed);
            return true;
        }
        false
    }

    fn length_ms(&self) -> f64 {
        self.length_ns.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-6
    }
}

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

/// The sandbox's limits.
pub const MAX_OPERATIONS: u64 = 200_000;

fn lock(ctx: &Arc<Mutex<ScriptCtx>>) -> MutexGuard<'_, ScriptCtx> {
    ctx.lock().unwrap_or_else(|p| p.into_inner())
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

macro_rules! reader {
    ($e:expr, $ctx:expr, $name:literal, |$c:ident| $body:expr) => {{
        let ctx = $ctx.clone();
        $e.register_fn($name, move || {
            let $c = lock(&ctx);
            $body
        });
    }};
}

fn too_many(what: &str) -> String {
    format!(
        "{what}(): more than {MAX_CLIP_REQUESTS_PER_TICK} requests in one tick (a runaway loop?)"
    )
}

impl Known {
    fn clip(&self, name: &str, call: &str) -> Result<(), String> {
        if self.clips.iter().any(|c| c == name) {
            return Ok(());
        }
        Err(format!(
            "{call}(\"{name}\"): the show has no animation `{name}` (it has: {})",
            list_or_none(&self.clips)
        ))
    }

    fn color(&self, name: &str, call: &str) -> Result<(), String> {
        if self.colors.iter().any(|c| c == name) {
            return Ok(());
        }
        Err(format!(
            "{call}(\"{name}\"): the ball pipeline knows no colour `{name}` (it knows: {})",
            list_or_none(&self.colors)
        ))
    }

    fn joint(&self, name: &str, call: &str) -> Result<(), String> {
        if self.joints.iter().any(|j| j == name) {
            return Ok(());
        }
        Err(format!(
            "{call}(\"{name}\", ...): the figure has no such joint"
        ))
    }
}

/// `allow_twist`'s argument.
fn twist_problem(max_rad: f64) -> Result<(), String> {
    if (0.0..=std::f64::consts::PI).contains(&max_rad) {
        Ok(())
    } else {
        Err(format!(
            "allow_twist({max_rad}): the twist must be from 0 to pi radians"
        ))
    }
}

/// `play_at_rate`'s rate.
fn rate_problem(name: &str, rate: f64) -> Result<(), String> {
    let (lo, hi) = crate::animation::Player::RATES;
    if (lo..=hi).contains(&rate) {
        Ok(())
    } else {
        Err(format!(
            "play_at_rate(\"{name}\", {rate}): the rate must be from {lo} to {hi}"
        ))
    }
}

/// `gaze`'s target.
fn gaze_target(target: &str) -> Result<GazeTarget, String> {
    match target {
        "user" => Ok(GazeTarget::User),
        "ball" => Ok(GazeTarget::Ball),
        "none" => Ok(GazeTarget::None),
        other => Err(format!(
            "gaze(\"{other}\"): expected \"user\", \"ball\" or \"none\""
        )),
    }
}

impl ScriptCtx {
    fn known_clip(&self, name: &str, call: &str) -> Result<(), Box<EvalAltResult>> {
        self.known.clip(name, call).map_err(Into::into)
    }

    fn known_color(&self, name: &str, call: &str) -> Result<(), Box<EvalAltResult>> {
        self.known.color(name, call).map_err(Into::into)
    }

    fn request_clip(
        &mut self,
        name: &str,
        rate: f64,
        call: &str,
    ) -> Result<(), Box<EvalAltResult>> {
        self.known_clip(name, call)?;
        if self.play.len() >= MAX_CLIP_REQUESTS_PER_TICK {
            return Err(too_many(call).into());
        }
        self.play.push((name.to_string(), rate));
        Ok(())
    }
}

fn list_or_none(names: &[String]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn register_api(e: &mut Engine, ctx: &Arc<Mutex<ScriptCtx>>) {
    let nan = f64::NAN;
    reader!(e, ctx, "now_s", |c| c.now_s);
    reader!(e, ctx, "state_time_s", |c| c.state_time_s);
    reader!(e, ctx, "state", |c| ImmutableString::from(c.state.as_str()));
    reader!(e, ctx, "ball_seen", |c| c.ball_m.is_some());
    reader!(e, ctx, "ball_x", |c| c.ball_m.map_or(nan, |b| b.x));
    reader!(e, ctx, "ball_y", |c| c.ball_m.map_or(nan, |b| b.y));
    reader!(e, ctx, "ball_z", |c| c.ball_m.map_or(nan, |b| b.z));
    reader!(e, ctx, "has_catch", |c| c.catch_m.is_some());
    reader!(e, ctx, "catch_x", |c| c.catch_m.map_or(nan, |b| b.x));
    reader!(e, ctx, "catch_y", |c| c.catch_m.map_or(nan, |b| b.y));
    reader!(e, ctx, "catch_z", |c| c.catch_m.map_or(nan, |b| b.z));
    reader!(e, ctx, "time_to_catch_s", |c| c
        .time_to_catch_s
        .unwrap_or(nan));
    reader!(e, ctx, "catch_frozen", |c| c.catch_frozen);
    reader!(e, ctx, "catch_plane_z", |c| c.plane_z_m);
    reader!(e, ctx, "catch_reachable", |c| c.catch_reachable);
    reader!(e, ctx, "catch_was_reachable", |c| c.catch_was_reachable);
    reader!(e, ctx, "ball_below_plane", |c| c.below_plane);
    reader!(e, ctx, "ball_behind", |c| c.behind);
    reader!(e, ctx, "ball_lost", |c| c.lost);
    reader!(e, ctx, "guest_x", |c| c.guest_m.map_or(nan, |b| b.x));
    reader!(e, ctx, "guest_y", |c| c.guest_m.map_or(nan, |b| b.y));
    reader!(e, ctx, "guest_z", |c| c.guest_m.map_or(nan, |b| b.z));
    reader!(e, ctx, "guest_distance_m", |c| c
        .guest_m
        .map_or(nan, |b| (b.x * b.x + b.y * b.y).sqrt()));
    reader!(e, ctx, "throws", |c| c.throws);
    {
        let ctx = ctx.clone();
        e.register_fn(
            "param",
            move |name: ImmutableString| -> Result<f64, Box<EvalAltResult>> {
                let c = lock(&ctx);
                c.params
                    .iter()
                    .find(|(n, _)| n.as_str() == name.as_str())
                    .map(|(_, v)| *v)
                    .ok_or_else(|| format!("unknown parameter `{name}`").into())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn("playing", move |name: ImmutableString| {
            lock(&ctx).playing.iter().any(|p| p == name.as_str())
        });
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "hand_to",
            move |x: f64, y: f64, z: f64| -> Result<(), Box<EvalAltResult>> {
                if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                    return Err(format!("hand_to({x}, {y}, {z}): the target must be finite").into());
                }
                lock(&ctx).hand_target = Some(Some(Vector3::new(x, y, z)));
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn("hand_to_catch", move || -> bool {
            let mut c = lock(&ctx);
            match c.catch_m {
                Some(p) => {
                    c.hand_target = Some(Some(p));
                    true
                }
                None => false,
            }
        });
    }
    {
        let ctx = ctx.clone();
        e.register_fn("hand_rest", move || lock(&ctx).hand_target = Some(None));
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "allow_twist",
            move |max_rad: f64| -> Result<(), Box<EvalAltResult>> {
                twist_problem(max_rad)?;
                lock(&ctx).twist_allow_rad = Some(max_rad);
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn("fingers", move |f: f64| -> Result<(), Box<EvalAltResult>> {
            if !f.is_finite() {
                return Err(
                    "fingers(): the closure must be a number from 0 (open) to 1 (closed)".into(),
                );
            }
            lock(&ctx).fingers = Some(f.clamp(0.0, 1.0));
            Ok(())
        });
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "play",
            move |name: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                lock(&ctx).request_clip(&name, 1.0, "play")
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "play_at_rate",
            move |name: ImmutableString, rate: f64| -> Result<(), Box<EvalAltResult>> {
                rate_problem(&name, rate)?;
                lock(&ctx).request_clip(&name, rate, "play_at_rate")
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "stop",
            move |name: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                c.known_clip(&name, "stop")?;
                if c.stop.len() >= MAX_CLIP_REQUESTS_PER_TICK {
                    return Err(too_many("stop").into());
                }
                c.stop.push(name.to_string());
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "gaze",
            move |target: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                let g = gaze_target(&target)?;
                lock(&ctx).gaze = Some(g);
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "color",
            move |name: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                c.known_color(&name, "color")?;
                c.colors = Some(vec![name.to_string()]);
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "colors",
            move |names: rhai::Array| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                if names.len() > crate::show::caps::COLORS {
                    return Err(format!(
                        "colors([...]): {} colours, more than the {} perception can look for",
                        names.len(),
                        crate::show::caps::COLORS
                    )
                    .into());
                }
                if names.is_empty() {
                    return Err("colors([]): give at least one ball colour (an empty list would leave the figure blind)".into());
                }
                let mut v: Vec<String> = Vec::new();
                for n in names {
                    let n = n
                        .into_immutable_string()
                        .map_err(|t| format!("colors([...]): expected strings, got {t}"))?;
                    c.known_color(&n, "colors")?;
                    if !v.iter().any(|x| x == n.as_str()) {
                        v.push(n.to_string());
                    }
                }
                c.colors = Some(v);
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn("log", move |msg: ImmutableString| lock(&ctx).log(&msg));
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "set_joint",
            move |name: ImmutableString, rad: f64| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                c.known.joint(&name, "set_joint")?;
                if !rad.is_finite() {
                    return Err(
                        format!("set_joint(\"{name}\", {rad}): the angle must be finite").into(),
                    );
                }
                // One request per joint: the last wins.
                match c.set_joints.iter_mut().find(|(n, _)| n == name.as_str()) {
                    Some(slot) => slot.1 = rad,
                    None => c.set_joints.push((name.to_string(), rad)),
                }
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "release_joint",
            move |name: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                if !c.known.joints.iter().any(|n| n == name.as_str()) {
                    return Err(
                        format!("release_joint(\"{name}\"): the figure has no such joint").into(),
                    );
                }
                if !c.release_joints.iter().any(|n| n == name.as_str()) {
                    c.release_joints.push(name.to_string());
                }
                Ok(())
            },
        );
    }
    e.register_fn("sin", f64::sin);
    e.register_fn("cos", f64::cos);
    // Numbers for a person to read: `fmt(2.4880523)` is "2.49",
    // `fmt(x, 3)` gives three decimals.
    e.register_fn("fmt", |x: f64| show_number(x, None));
    e.register_fn("fmt", |x: i64| x.to_string());
    e.register_fn("fmt", |x: f64, decimals: i64| {
        show_number(x, Some(decimals))
    });
    {
        let ctx = ctx.clone();
        e.register_fn("random", move || {
            lock(&ctx).rng.as_mut().map_or(0.5, |r| r.uniform())
        });
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "random_int",
            move |n: i64| -> Result<i64, Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                if n <= 0 {
                    return Err(format!(
                        "random_int({n}): n must be 1 or more (it gives 0 to n - 1)"
                    )
                    .into());
                }
                Ok(c.rng.as_mut().map_or(0, |r| r.below(n as u64) as i64))
            },
        );
    }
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
        let ctx = Arc::new(Mutex::new(ScriptCtx {
            known,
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
        self.budget.start(LOAD_BUDGET);
        let r = self
            .engine
            .eval_ast_with_scope::<Dynamic>(&mut self.scope, guard);
        self.budget
            .deadline_ns
            .store(0, std::sync::atomic::Ordering::Relaxed);
        self.ctx().clear_requests();
        match r {
            Ok(v) if v.is_bool() => Ok(()),
            Ok(v) => Err(format!(
                "a guard must be true or false, this one gives {} ({v})",
                v.type_name()
            )),
            Err(e) => match innermost(&e) {
                EvalAltResult::ErrorFunctionNotFound(sig, _) => Err(format!(
                    "calls `{sig}`, which neither the script nor the show API defines"
                )),
                EvalAltResult::ErrorVariableNotFound(name, _) => Err(format!(
                    "`{name}` is not a parameter or a name the guard can use"
                )),
                EvalAltResult::ErrorTerminated(..) | EvalAltResult::ErrorTooManyOperations(..) => {
                    Err("runs too long (a runaway loop?)".into())
                }
                _ => Ok(()),
            },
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

/// The API functions that command the figure, the show or the console.
/// The API's readers: functions without arguments or side effects, which
/// the view may call again to show what a guard read (not `random()`,
/// whose second call would change the run). Each is registered with
/// `reader!` (a test checks the two agree).
pub const READERS: [&str; 24] = [
    "now_s",
    "state_time_s",
    "state",
    "ball_seen",
    "ball_x",
    "ball_y",
    "ball_z",
    "has_catch",
    "catch_x",
    "catch_y",
    "catch_z",
    "time_to_catch_s",
    "catch_frozen",
    "catch_plane_z",
    "catch_reachable",
    "catch_was_reachable",
    "ball_below_plane",
    "ball_behind",
    "ball_lost",
    "guest_x",
    "guest_y",
    "guest_z",
    "guest_distance_m",
    "throws",
];

/// The most values the view shows for one guard.
pub const GUARD_READS: usize = 8;

/// `x` for a person to read: `decimals` places (0 to 9), or by default as
/// many as matter at its size (2 below 10, 1 below 100, none above).
pub fn show_number(x: f64, decimals: Option<i64>) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "NaN".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    let places = match decimals {
        Some(d) => d.clamp(0, 9) as usize,
        None if x.abs() < 10.0 => 2,
        None if x.abs() < 100.0 => 1,
        None => 0,
    };
    let t = format!("{x:.places$}");
    if t.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return t.trim_start_matches('-').to_string();
    }
    t
}

/// A script value as the view shows it: numbers to 3 decimals, without
/// trailing zeros.
fn show_value(v: &Dynamic) -> String {
    if let Ok(x) = v.as_float() {
        let t = show_number(x, Some(3));
        if !x.is_finite() || !t.contains('.') {
            return t;
        }
        return t.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if v.is_unit() {
        return "()".into();
    }
    v.to_string()
}

const COMMANDS: [&str; 16] = [
    "hand_to",
    "hand_to_catch",
    "hand_rest",
    "allow_twist",
    "fingers",
    "play",
    "play_at_rate",
    "stop",
    "gaze",
    "color",
    "colors",
    "log",
    "print",
    "debug",
    "set_joint",
    "release_joint",
];

/// An argument known at load time, and the parameter it came from.
struct Constant {
    value: Dynamic,
    param: Option<String>,
}

impl Constant {
    fn number(&self) -> Option<f64> {
        self.value
            .as_float()
            .ok()
            .or_else(|| self.value.as_int().ok().map(|i| i as f64))
    }
    fn text(&self) -> Option<String> {
        self.value
            .clone()
            .into_immutable_string()
            .ok()
            .map(|s| s.to_string())
    }
    /// " (`name` is V in the show's params)" for a parameter.
    fn param_note(&self) -> String {
        match (&self.param, self.number()) {
            (Some(p), Some(v)) => format!(" (`{p}` is {v} in the show's params)"),
            _ => String::new(),
        }
    }
}

/// `arg`'s value if it is known at load time.
fn constant(arg: &rhai::Expr, params: &[(String, f64)]) -> Option<Constant> {
    if let rhai::Expr::Variable(v, _, _) = arg {
        let name = v.1.as_str();
        return params
            .iter()
            .find(|(n, _)| n == name)
            .map(|(n, x)| Constant {
                value: Dynamic::from_float(*x),
                param: Some(n.clone()),
            });
    }
    arg.get_literal_value(None)
        .map(|value| Constant { value, param: None })
}

/// The load-time check of one API call with the arguments known then.
fn check_call(
    name: &str,
    args: &[Option<Constant>],
    known: &Known,
    params: &[(String, f64)],
) -> Result<(), String> {
    let text = |i: usize| {
        args.get(i)
            .and_then(|a| a.as_ref())
            .and_then(Constant::text)
    };
    let number = |i: usize| {
        args.get(i)
            .and_then(|a| a.as_ref())
            .and_then(|c| c.number().map(|v| (v, c.param_note())))
    };
    match name {
        "play" | "stop" => text(0).map_or(Ok(()), |n| known.clip(&n, name)),
        "play_at_rate" => {
            if let Some(n) = text(0) {
                known.clip(&n, name)?;
            }
            match (text(0), number(1)) {
                (Some(n), Some((r, why))) => rate_problem(&n, r).map_err(|e| e + why.as_str()),
                _ => Ok(()),
            }
        }
        "color" => text(0).map_or(Ok(()), |n| known.color(&n, name)),
        "colors" => match args.first().and_then(|a| a.as_ref()) {
            Some(c) => match c.value.clone().into_array() {
                Ok(items) if items.is_empty() => Err(
                    "colors([]): give at least one ball colour (an empty list would leave the figure blind)".into(),
                ),
                Ok(items) => items
                    .into_iter()
                    .filter_map(|i| i.into_immutable_string().ok())
                    .try_for_each(|n| known.color(&n, name)),
                Err(_) => Ok(()),
            },
            None => Ok(()),
        },
        "set_joint" | "release_joint" => text(0).map_or(Ok(()), |n| known.joint(&n, name)),
        "allow_twist" => number(0).map_or(Ok(()), |(v, why)| twist_problem(v).map_err(|e| e + why.as_str())),
        "gaze" => text(0).map_or(Ok(()), |t| gaze_target(&t).map(|_| ())),
        "param" => match text(0) {
            Some(p) if !params.iter().any(|(n, _)| *n == p) => {
                Err(format!("param(\"{p}\"): the show has no parameter `{p}`"))
            }
            _ => Ok(()),
        },
        _ => Ok(()),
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
fn innermost(e: &EvalAltResult) -> &EvalAltResult {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, _, inner, _)
        | EvalAltResult::ErrorInModule(_, inner, _) => innermost(inner),
        other => other,
    }
}

/// The module an error happened in, and where in it.
fn module_of(e: &EvalAltResult) -> Option<(String, Position)> {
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
fn innermost_position(e: &EvalAltResult) -> Position {
    match e {
        EvalAltResult::ErrorInFunctionCall(_, _, inner, pos) => {
            let p = innermost_position(inner);
            if p.is_none() { *pos } else { p }
        }
        EvalAltResult::ErrorInModule(_, _, pos) => *pos,
        other => other.position(),
    }
}

trait InnerMessage {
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
fn fn_position_in(src: &str, name: &str) -> Position {
    let needle = format!("fn {name}(");
    for (i, line) in src.lines().enumerate() {
        if let Some(c) = line.find(&needle) {
            return Position::new((i + 1) as u16, (c + 1) as u16);
        }
    }
    Position::NONE
}

#[cfg(test)]
mod tests {
    use super::READERS;

    #[test]
    fn numbers_are_shown_to_what_matters() {
        use super::show_number;
        assert_eq!(show_number(2.4880523342701877, None), "2.49");
        assert_eq!(show_number(0.9782347394611038, None), "0.98");
        assert_eq!(show_number(-0.001, None), "0.00");
        assert_eq!(show_number(42.26, None), "42.3");
        assert_eq!(show_number(1234.5, None), "1234");
        assert_eq!(show_number(1.23456, Some(3)), "1.235");
        assert_eq!(show_number(f64::NAN, None), "NaN");
    }

    #[test]
    fn the_readers_list_is_what_is_registered_as_readers() {
        let src = include_str!("script.rs");
        let registered: Vec<&str> = src
            .split("reader!(e, ctx, \"")
            .skip(1)
            .filter_map(|rest| rest.split('"').next())
            .collect();
        assert_eq!(registered.len(), READERS.len(), "{registered:?}");
        for name in READERS {
            assert!(registered.contains(&name), "{name} is not a reader");
        }
    }
}
