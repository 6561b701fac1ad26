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
//!
//! The rooms: this file holds the context a script shares with the API
//! ([`ScriptCtx`], [`Known`]) and the per-tick limits; `sandbox` the engine,
//! its imports and its CPU budget; `api` the functions registered for
//! scripts (readers and requests) and their argument checks; `host` the
//! compiled script ([`ScriptHost`]) and its calls and guards; `check` the
//! load-time check of calls whose arguments are constants; `error` the
//! errors and where in a script they happened.

mod api;
mod check;
mod error;
mod host;
mod sandbox;

use std::sync::{Arc, Mutex, MutexGuard};

use nalgebra::Vector3;

use crate::animation::gaze::GazeTarget;
use crate::rng::RandomStream;

pub use api::{GUARD_READS, READERS, show_number};
pub use error::{GuardError, ScriptError};
pub use host::ScriptHost;
pub use sandbox::{Budget, SandboxResolver, engine};

/// Whether the expression `text` calls the function `name` (`name(` with
/// no letter, digit or `_` before it): what a guard read, from its text.
pub fn calls(text: &str, name: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(name).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + name.len()..].trim_start();
        !before.is_some_and(ident) && after.starts_with('(')
    })
}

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
    /// The figure believes its hand holds the ball.
    pub ball_in_hand: bool,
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
    /// The show's vars and their values now (the runtime's memory; guards
    /// read them from the scope, which [`ScriptHost`] keeps in step).
    pub vars: Vec<(String, crate::show::vars::VarValue)>,
    /// `set_var` calls refused (a value that does not fit): said by the
    /// runtime, once each; the var kept its value.
    pub var_problems: Vec<String>,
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
    /// The show's vars (`get_var`, `set_var`; guards read them by name).
    pub vars: Vec<crate::show::vars::VarDef>,
    /// The figure's named joint poses (the joints each lists, with their
    /// angles) and hand targets on the catching plane, for `pose(name)`.
    pub joint_poses: Vec<(String, Vec<(String, f64)>)>,
    pub hand_poses: Vec<(String, [f64; 2])>,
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

/// The sandbox's limits.
pub const MAX_OPERATIONS: u64 = 200_000;

fn lock(ctx: &Arc<Mutex<ScriptCtx>>) -> MutexGuard<'_, ScriptCtx> {
    ctx.lock().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_guard_calls_a_function_only_by_its_whole_name() {
        assert!(super::calls("miss_when_lost && ball_lost()", "ball_lost"));
        assert!(super::calls("!ball_lost ()", "ball_lost"));
        assert!(!super::calls("was_ball_lost()", "ball_lost"));
        assert!(!super::calls("miss_when_lost", "ball_lost"));
        assert!(!super::calls("ball_lost_ok()", "ball_lost"));
    }
}
