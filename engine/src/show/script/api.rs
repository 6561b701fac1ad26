//! The show designers' API as Rhai functions: the readers of the tick's
//! inputs ([`READERS`]), the requests a script writes into the
//! [`ScriptCtx`] (hand, fingers, animations, gaze, colours, joints, logs),
//! number formatting and seeded randomness, and the checks of their
//! arguments (shared with the load-time check in `check`). Registered on
//! each engine by [`super::engine`].

use std::sync::{Arc, Mutex};

use nalgebra::Vector3;
use rhai::{Dynamic, Engine, EvalAltResult, ImmutableString};

use super::{Known, MAX_CLIP_REQUESTS_PER_TICK, ScriptCtx, lock};
use crate::animation::gaze::GazeTarget;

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
    pub(super) fn clip(&self, name: &str, call: &str) -> Result<(), String> {
        if self.clips.iter().any(|c| c == name) {
            return Ok(());
        }
        Err(format!(
            "{call}(\"{name}\"): the show has no animation `{name}` (it has: {}){}",
            list_or_none(&self.clips),
            crate::diag::did_you_mean(name, &self.clips)
        ))
    }

    pub(super) fn color(&self, name: &str, call: &str) -> Result<(), String> {
        if self.colors.iter().any(|c| c == name) {
            return Ok(());
        }
        Err(format!(
            "{call}(\"{name}\"): the ball pipeline knows no colour `{name}` (it knows: {}){}",
            list_or_none(&self.colors),
            crate::diag::did_you_mean(name, &self.colors)
        ))
    }

    pub(super) fn pose(&self, name: &str, call: &str) -> Result<(), String> {
        if self.joint_poses.iter().any(|(n, _)| n == name)
            || self.hand_poses.iter().any(|(n, _)| n == name)
        {
            return Ok(());
        }
        let names: Vec<String> = self
            .joint_poses
            .iter()
            .map(|p| p.0.clone())
            .chain(self.hand_poses.iter().map(|p| p.0.clone()))
            .collect();
        Err(format!(
            "{call}(\"{name}\"): the figure file has no pose `{name}` (it has: {}){}",
            list_or_none(&names),
            crate::diag::did_you_mean(name, &names)
        ))
    }

    pub(super) fn unknown_var(&self, name: &str, call: &str) -> String {
        format!(
            "{call}(\"{name}\"): the show has no var `{name}`{} (vars are declared under `vars:`)",
            crate::diag::did_you_mean(name, self.vars.iter().map(|v| &v.name))
        )
    }

    pub(super) fn joint(&self, name: &str, call: &str) -> Result<(), String> {
        if self.joints.iter().any(|j| j == name) {
            return Ok(());
        }
        Err(format!(
            "{call}(\"{name}\", ...): the figure has no such joint{}",
            crate::diag::did_you_mean(name, &self.joints)
        ))
    }
}

/// `allow_twist`'s argument.
pub(super) fn twist_problem(max_rad: f64) -> Result<(), String> {
    if (0.0..=std::f64::consts::PI).contains(&max_rad) {
        Ok(())
    } else {
        Err(format!(
            "allow_twist({max_rad}): the twist must be from 0 to pi radians"
        ))
    }
}

/// `play_at_rate`'s rate.
pub(super) fn rate_problem(name: &str, rate: f64) -> Result<(), String> {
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
pub(super) fn gaze_target(target: &str) -> Result<GazeTarget, String> {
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

pub(super) fn register_api(e: &mut Engine, ctx: &Arc<Mutex<ScriptCtx>>) {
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
    reader!(e, ctx, "ball_in_hand", |c| c.ball_in_hand);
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
        e.register_fn(
            "get_var",
            move |name: ImmutableString| -> Result<Dynamic, Box<EvalAltResult>> {
                let c = lock(&ctx);
                c.vars
                    .iter()
                    .find(|(n, _)| n.as_str() == name.as_str())
                    .map(|(_, v)| v.to_dynamic())
                    .ok_or_else(|| c.known.unknown_var(&name, "get_var").into())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "set_var",
            move |name: ImmutableString, value: Dynamic| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                let Some(def) = c.known.vars.iter().find(|v| v.name == name.as_str()) else {
                    return Err(c.known.unknown_var(&name, "set_var").into());
                };
                // A value that does not fit is refused (the var keeps its
                // value) and said by the runtime, not a script error.
                match def.check(&value) {
                    Ok(v) => {
                        if let Some(slot) = c.vars.iter_mut().find(|(n, _)| n == name.as_str()) {
                            slot.1 = v;
                        }
                    }
                    Err(msg) => {
                        let text = format!("set_var(\"{name}\", ...): {msg}");
                        c.var_problems.push(text);
                    }
                }
                Ok(())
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
    {
        // A named pose of the figure file: joint angles held like
        // `set_joint` (until `release_pose`), or the hand sent to a point
        // on the catching plane like `hand_to`.
        let ctx = ctx.clone();
        e.register_fn(
            "pose",
            move |name: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                c.known.pose(&name, "pose")?;
                if let Some((_, [x, y])) =
                    c.known.hand_poses.iter().find(|(n, _)| *n == name.as_str())
                {
                    let target = Vector3::new(*x, *y, c.plane_z_m);
                    c.hand_target = Some(Some(target));
                    return Ok(());
                }
                let joints = c
                    .known
                    .joint_poses
                    .iter()
                    .find(|(n, _)| *n == name.as_str())
                    .map(|(_, js)| js.clone())
                    .unwrap_or_default();
                for (joint, rad) in joints {
                    match c.set_joints.iter_mut().find(|(n, _)| *n == joint) {
                        Some(slot) => slot.1 = rad,
                        None => c.set_joints.push((joint, rad)),
                    }
                }
                Ok(())
            },
        );
    }
    {
        let ctx = ctx.clone();
        e.register_fn(
            "release_pose",
            move |name: ImmutableString| -> Result<(), Box<EvalAltResult>> {
                let mut c = lock(&ctx);
                c.known.pose(&name, "release_pose")?;
                if c.known.hand_poses.iter().any(|(n, _)| *n == name.as_str()) {
                    c.hand_target = Some(None);
                    return Ok(());
                }
                let joints: Vec<String> = c
                    .known
                    .joint_poses
                    .iter()
                    .find(|(n, _)| *n == name.as_str())
                    .map(|(_, js)| js.iter().map(|j| j.0.clone()).collect())
                    .unwrap_or_default();
                for joint in joints {
                    if !c.release_joints.contains(&joint) {
                        c.release_joints.push(joint);
                    }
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

/// The API functions that command the figure, the show or the console.
/// The API's readers: functions without arguments or side effects, which
/// the view may call again to show what a guard read (not `random()`,
/// whose second call would change the run). Each is registered with
/// `reader!` (a test checks the two agree).
pub const READERS: [&str; 25] = [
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
    "ball_in_hand",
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
pub(super) fn show_value(v: &Dynamic) -> String {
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

pub(super) const COMMANDS: [&str; 19] = [
    "set_var",
    "pose",
    "release_pose",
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
        let src = include_str!("api.rs");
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
