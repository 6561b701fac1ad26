//! What a take holds: its channels' topics, and the records of the JSON
//! channels with their schemas.
//!
//! The well-known channels use Foxglove's schemas (protobuf): the joints
//! (`foxglove.JointStates`), the scene (`foxglove.SceneUpdate`), the
//! camera's frame (`foxglove.FrameTransform`) and the log (`foxglove.Log`).
//! The rest are JSON with an inlined JSON schema: one record type per
//! channel, below. Every time in them is engine time (nanoseconds or
//! seconds since the loop's first deadline); the messages' log times are
//! the wall-clock start of the take plus engine time.

use schemars::JsonSchema;
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::perception::BallDetection;
use crate::perception::observation::Observation;
use crate::show::runtime::LastTransition;

/// The desired pose each tick (what the show asked for).
pub const JOINTS_DESIRED: &str = "/joints/desired";
/// The safe pose each tick (what the envelope let through to the figure).
pub const JOINTS_SAFE: &str = "/joints/safe";
/// The joints the envelope held back this tick ([`ClampRecord`]).
pub const JOINTS_CLAMPED: &str = "/joints/clamped";
/// How far the envelope held each joint back this tick, desired minus safe
/// (rad), every joint every tick: a channel to plot.
pub const JOINTS_HELD_BACK: &str = "/joints/held_back";
/// The ball, its track, the predicted catch, the plane, the hand target.
pub const SCENE: &str = "/scene";
/// The camera's pose in the world.
pub const TF: &str = "/tf";
/// The show's lines: transitions, script logs, errors with file:line:col.
pub const LOG: &str = "/log";
/// One [`TickRecord`] per tick the show ran.
pub const TICKS: &str = "/skyshow/ticks";
/// One [`ObservationRecord`] per camera frame the show got.
pub const OBSERVATIONS: &str = "/skyshow/observations";
/// One [`TransitionRecord`] per transition.
pub const TRANSITIONS: &str = "/skyshow/transitions";
/// One [`ReloadRecord`] per reload, accepted or refused.
pub const RELOADS: &str = "/skyshow/reloads";
/// The simulator's ground truth, one JSON object per frame (simulated
/// runs only).
pub const TRUTH: &str = "/sim/truth";
/// The camera's colour images, JPEG (`--record-frames`).
pub const CAMERA_COLOR: &str = "/camera/color";
/// The camera's depth images, 16-bit millimetres (`--record-frames`).
pub const CAMERA_DEPTH: &str = "/camera/depth";

/// The MCAP profile skyshow's takes declare.
pub const PROFILE: &str = "skyshow";
/// The metadata record that describes the run.
pub const RUN_METADATA: &str = "skyshow.run";

/// A ball found in a frame (world frame, metres; the image position in
/// pixels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BallRecord {
    pub color: String,
    pub pos_m: [f64; 3],
    pub u_px: f64,
    pub v_px: f64,
    pub radius_px: f64,
    pub depth_pixels: u32,
}

/// A camera frame as the show got it: on which tick, captured and
/// available when, what was found in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObservationRecord {
    /// The tick that handed it to the show, and that tick's engine time.
    pub tick: u64,
    pub t_ns: u64,
    pub capture_ns: u64,
    pub available_ns: u64,
    pub balls: Vec<BallRecord>,
    pub head_m: Option<[f64; 3]>,
    pub frame_error: Option<String>,
    /// Colours of balls in view that perception was not looking for.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_colors: Vec<String>,
}

impl ObservationRecord {
    pub fn new(tick: u64, t_ns: u64, o: &Observation) -> Self {
        ObservationRecord {
            tick,
            t_ns,
            capture_ns: o.capture_ns,
            available_ns: o.available_ns,
            balls: o
                .balls
                .iter()
                .map(|b| BallRecord {
                    color: b.color.clone(),
                    pos_m: b.pos_m.into(),
                    u_px: b.u_px,
                    v_px: b.v_px,
                    radius_px: b.radius_px,
                    depth_pixels: b.depth_pixels,
                })
                .collect(),
            head_m: o.head_m.map(Into::into),
            frame_error: o.frame_error.clone(),
            other_colors: o.other_colors.clone(),
        }
    }

    /// The observation again (without its images).
    pub fn to_observation(&self) -> Observation {
        Observation {
            capture_ns: self.capture_ns,
            available_ns: self.available_ns,
            frame: None,
            balls: self
                .balls
                .iter()
                .map(|b| BallDetection {
                    color: b.color.clone(),
                    pos_m: b.pos_m.into(),
                    u_px: b.u_px,
                    v_px: b.v_px,
                    radius_px: b.radius_px,
                    depth_pixels: b.depth_pixels,
                })
                .collect(),
            head_m: self.head_m.map(Into::into),
            frame_error: self.frame_error.clone(),
            other_colors: self.other_colors.clone(),
        }
    }
}

/// A predicted catch on the plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CatchRecord {
    /// Engine time of the crossing, seconds.
    pub t_catch_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub frozen: bool,
}

/// One tick the show ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TickRecord {
    pub tick: u64,
    pub t_ns: u64,
    /// How late the tick started after its deadline.
    pub late_ns: u64,
    /// Ticks skipped before this one because a tick ran long.
    pub skipped_before: u64,
    /// The state after the tick's transitions.
    pub state: String,
    pub observations: u32,
    pub ball_m: Option<[f64; 3]>,
    pub catch: Option<CatchRecord>,
    pub hand_target_m: Option<[f64; 3]>,
}

/// A transition: when, from where to where, and what decided it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TransitionRecord {
    pub t_s: f64,
    pub from: String,
    pub to: String,
    /// The trigger: an event, `after 2 s`, `catch time +0.3 s`, `guard`,
    /// `start`, `script error`, `reload`.
    pub why: String,
    /// Where the transition is written, `file:line:col`.
    pub at: Option<String>,
    /// The guard's text, if it had one.
    pub guard: Option<String>,
    /// The guard's value when the transition fired (true), if it had one.
    pub guard_value: Option<bool>,
    /// The miss cues set when it fired.
    pub cues: Vec<String>,
    /// The tags of the state it went to (takes before issue 16 have none).
    #[serde(default)]
    pub to_tags: Vec<String>,
    /// The show's vars once it fired (its `set:` blocks applied), as the
    /// console writes them (takes before issue 31 have none).
    #[serde(default)]
    pub vars: BTreeMap<String, String>,
}

impl From<&LastTransition> for TransitionRecord {
    fn from(t: &LastTransition) -> Self {
        TransitionRecord {
            t_s: t.t_s,
            from: t.from.clone(),
            to: t.to.clone(),
            why: t.why.clone(),
            at: t.at.clone(),
            guard_value: t.guard.as_ref().map(|_| true),
            guard: t.guard.clone(),
            cues: t.cues.iter().map(|c| c.to_string()).collect(),
            to_tags: t.to_tags.clone(),
            vars: t.vars.iter().cloned().collect(),
        }
    }
}

/// A reload of the show's files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ReloadRecord {
    /// The tick the reloaded show took over on (engine time).
    pub t_ns: u64,
    pub t_s: f64,
    pub accepted: bool,
    /// What was said: the diagnostics of a refused reload
    /// (`file:line:col: error: ...` lines), or the note of an accepted one.
    pub text: String,
}

/// A joint the envelope held back: what the show asked for, what went out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ClampedJoint {
    pub name: String,
    pub desired_rad: f64,
    pub safe_rad: f64,
    pub min_rad: f64,
    pub max_rad: f64,
}

/// The joints whose safe setpoint differed from the desired one this tick
/// by more than [`CLAMP_REPORT_RAD`] (a position limit, or the velocity and
/// acceleration limits slowing a move).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ClampRecord {
    pub t_ns: u64,
    pub joints: Vec<ClampedJoint>,
}

/// The least difference between desired and safe that [`ClampRecord`]
/// lists.
pub const CLAMP_REPORT_RAD: f64 = 1e-4;

/// The JSON schema of a record type, every subschema inlined (Foxglove
/// does not follow `$ref`).
pub fn json_schema<T: JsonSchema>() -> Vec<u8> {
    let generator = schemars::generate::SchemaSettings::draft07()
        .with(|s| s.inline_subschemas = true)
        .into_generator();
    let schema = generator.into_root_schema_for::<T>();
    serde_json::to_vec(&schema).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_inlined() {
        for s in [
            json_schema::<ObservationRecord>(),
            json_schema::<TickRecord>(),
            json_schema::<TransitionRecord>(),
            json_schema::<ClampRecord>(),
        ] {
            let text = String::from_utf8(s).unwrap();
            assert!(text.contains("\"properties\""), "{text}");
            assert!(!text.contains("$ref"), "{text}");
        }
    }

    #[test]
    fn observations_round_trip_exactly() {
        let o = Observation {
            capture_ns: 1_234_567_891,
            available_ns: 1_267_901_224,
            frame: None,
            balls: vec![BallDetection {
                color: "red".into(),
                pos_m: nalgebra::Vector3::new(0.1 + 0.2, -1.0 / 3.0, 1.7000000000000002),
                u_px: 312.25,
                v_px: 1e-300,
                radius_px: std::f64::consts::PI,
                depth_pixels: 77,
            }],
            head_m: Some(nalgebra::Vector3::new(2.5, 0.0, 1.22)),
            frame_error: None,
            other_colors: vec!["green".into()],
        };
        let r = ObservationRecord::new(3, 100_000_000, &o);
        let text = serde_json::to_string(&r).unwrap();
        let back: ObservationRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(back.to_observation(), o);
    }
}
