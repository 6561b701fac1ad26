//! Animations: keyframe clips in YAML, layered playback, and the gaze.
//!
//! A clip (`animations/*.yaml`) gives, per joint, keyframes (time, value,
//! easing into it) over a duration; values are absolute (radians) or
//! relative to the pose the clip starts from. The [`Player`] runs clips on
//! four layers, `arm`, `body`, `head` and `eyes` (a clip's layer is where
//! its joints are), so a shrug on the body layer plays while the eyes keep
//! tracking. Within a layer, a newly started clip replaces the running one;
//! a clip blends in from the pose underneath over `blend_s`. [`gaze`] moves the eyes at
//! their top speed and the head and body through low-pass filters
//! (paper II-G-1).

pub mod gaze;

use std::collections::BTreeMap;
use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, Diagnostics, YamlLocator};
use crate::figure::{Figure, JointGroup, JointId, Pose};
use crate::yaml_path;

/// A clip's longest duration (s), and its size caps.
pub const MAX_DURATION_S: f64 = 600.0;
pub const MAX_TRACKS: usize = 256;
pub const MAX_KEYS: usize = 10_000;

/// How a keyframe is approached from the previous one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Ease {
    #[default]
    Linear,
    In,
    Out,
    InOut,
    /// Hold the previous value, then jump.
    Step,
}

impl Ease {
    fn apply(self, t: f64) -> f64 {
        match self {
            Ease::Linear => t,
            Ease::In => t * t,
            Ease::Out => 1.0 - (1.0 - t) * (1.0 - t),
            Ease::InOut => t * t * (3.0 - 2.0 * t),
            Ease::Step => {
                if t >= 1.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// Absolute values, or offsets from the pose at the clip's start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    #[default]
    Absolute,
    Relative,
}

/// The four playback layers.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Layer {
    Arm,
    Body,
    Head,
    Eyes,
}

impl Layer {
    /// The layer a joint group plays on.
    pub fn of(group: JointGroup) -> Layer {
        match group {
            JointGroup::LeftArm
            | JointGroup::LeftFingers
            | JointGroup::RightArm
            | JointGroup::RightFingers => Layer::Arm,
            JointGroup::Pelvis | JointGroup::Torso | JointGroup::Shoulders => Layer::Body,
            JointGroup::Neck | JointGroup::Face => Layer::Head,
            JointGroup::Eyes => Layer::Eyes,
        }
    }
}

/// One keyframe as written: a value, or a named joint pose of the figure
/// file (`{t_s: 0.5, pose: ready}`: each joint of the track at its angle
/// in the pose; absolute clips only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KeyWritten {
    pub t_s: f64,
    #[serde(default)]
    pub value_rad: Option<f64>,
    #[serde(default)]
    pub pose: Option<String>,
    #[serde(default)]
    pub ease: Ease,
}

/// One keyframe of one joint, its value known.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KeyFile {
    pub t_s: f64,
    pub value_rad: f64,
    #[serde(default)]
    pub ease: Ease,
}

/// A clip file.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClipFile {
    pub duration_s: f64,
    #[serde(default)]
    pub mode: Mode,
    /// Seconds to blend in from the pose underneath (0: cut).
    #[serde(default)]
    pub blend_s: f64,
    /// Keyframes in time order, per joint (`l_elbow_flex`), per joint
    /// group of the figure file (`left_fingers`: each joint in it), or for
    /// joints separated by commas (`l_index, l_middle`). A joint has one
    /// track at most.
    pub tracks: BTreeMap<String, Vec<KeyWritten>>,
}

/// A validated clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    pub name: String,
    pub duration_s: f64,
    pub mode: Mode,
    pub blend_s: f64,
    pub layers: Vec<Layer>,
    pub tracks: Vec<(JointId, Vec<KeyFile>)>,
}

/// The joints a track's key names: a joint (`l_index`), a joint group of
/// the figure file (`left_fingers`: every joint in it) or joints separated
/// by commas (`l_index, l_middle`).
fn track_joints(key: &str, figure: &Figure) -> Result<Vec<JointId>, String> {
    if let Some(j) = figure.joint_id(key) {
        return Ok(vec![j]);
    }
    if let Ok(group) = serde_json::from_value::<crate::figure::JointGroup>(
        serde_json::Value::String(key.to_string()),
    ) {
        let js: Vec<JointId> = figure
            .joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.group == group)
            .filter_map(|(_, j)| figure.joint_id(&j.name))
            .collect();
        return if js.is_empty() {
            Err(format!(
                "moves the group `{key}`, which has no joint in this figure"
            ))
        } else {
            Ok(js)
        };
    }
    if key.contains(',') {
        let mut out = Vec::new();
        for name in key.split(',').map(str::trim) {
            match figure.joint_id(name) {
                Some(j) if !out.contains(&j) => out.push(j),
                Some(_) => return Err(format!("names `{name}` twice in `{key}`")),
                None => {
                    return Err(format!(
                        "names `{name}` in `{key}`, which is not a joint of the figure{}",
                        crate::diag::did_you_mean(name, figure.joints.iter().map(|j| &j.name))
                    ));
                }
            }
        }
        return Ok(out);
    }
    Err(format!(
        "moves an unknown joint `{key}` (a joint, a joint group such as `left_fingers`, or joints separated by commas){}",
        crate::diag::did_you_mean(key, figure.joints.iter().map(|j| &j.name))
    ))
}

impl Clip {
    pub fn load(name: &str, path: &Path, figure: &Figure) -> Result<Clip, Diagnostics> {
        let text = crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
            Diagnostics(vec![Diagnostic::file_error(
                path,
                format!("cannot read animation: {e}"),
            )])
        })?;
        Self::from_str(name, path, &text, figure)
    }

    pub fn from_str(
        name: &str,
        path: &Path,
        text: &str,
        figure: &Figure,
    ) -> Result<Clip, Diagnostics> {
        let file: ClipFile = crate::diag::parse_yaml(path, text)?;
        let loc = YamlLocator::new(path, text);
        let mut c = crate::diag::Checks::new(&loc);
        c.count(
            yaml_path!["tracks"],
            file.tracks.len(),
            MAX_TRACKS,
            "tracks",
        );
        for (joint, keys) in &file.tracks {
            c.count(
                yaml_path!["tracks", joint],
                keys.len(),
                MAX_KEYS,
                "keyframes",
            );
        }
        if !c.diags.is_empty() {
            return Err(c.diags);
        }
        let mut diags = Diagnostics::default();
        if !(file.duration_s > 0.0 && file.duration_s <= MAX_DURATION_S) {
            diags.push(loc.error(
                yaml_path!["duration_s"],
                format!(
                    "duration_s must be more than 0 and at most {MAX_DURATION_S} s, got {}",
                    file.duration_s
                ),
            ));
        }
        if !(file.blend_s >= 0.0 && file.blend_s <= file.duration_s.min(MAX_DURATION_S)) {
            diags.push(loc.error(
                yaml_path!["blend_s"],
                format!(
                    "blend_s must be from 0 to the clip's duration ({} s), got {}",
                    file.duration_s, file.blend_s
                ),
            ));
        }
        let mut tracks = Vec::new();
        let mut layers = Vec::new();
        let mut taken: BTreeMap<JointId, &str> = BTreeMap::new();
        for (track, keys) in &file.tracks {
            let joints = match track_joints(track, figure) {
                Ok(js) => js,
                Err(msg) => {
                    diags.push(loc.error(
                        yaml_path!["tracks", track],
                        format!("animation `{name}` {msg}"),
                    ));
                    continue;
                }
            };
            for (n, j) in joints.into_iter().enumerate() {
                if let Some(other) = taken.insert(j, track) {
                    diags.push(loc.error(
                        yaml_path!["tracks", track],
                        format!(
                            "animation `{name}`: {} has two tracks, `{other}` and `{track}`",
                            figure.joint(j).name
                        ),
                    ));
                }
                let keys =
                    Self::resolve_keys(&mut diags, &loc, track, keys, &file, figure, j, n == 0);
                Self::check_track(&mut diags, &loc, track, &keys, &file, figure, j, n == 0);
                let layer = Layer::of(figure.joint(j).group);
                if !layers.contains(&layer) {
                    layers.push(layer);
                }
                tracks.push((j, keys));
            }
        }
        if !diags.is_empty() {
            return Err(diags);
        }
        layers.sort();
        Ok(Clip {
            name: name.to_string(),
            duration_s: file.duration_s,
            mode: file.mode,
            blend_s: file.blend_s,
            layers,
            tracks,
        })
    }

    /// A track's keyframes as joint `j`'s values: each key's `value_rad`,
    /// or its `pose`'s angle for the joint (exactly one of the two; a pose
    /// the figure file names as joint angles, in an absolute clip). Said
    /// once per track, for its first joint.
    #[allow(clippy::too_many_arguments)]
    fn resolve_keys(
        diags: &mut Diagnostics,
        loc: &YamlLocator,
        track: &str,
        keys: &[KeyWritten],
        file: &ClipFile,
        figure: &Figure,
        j: JointId,
        first_joint: bool,
    ) -> Vec<KeyFile> {
        let mut out = Vec::with_capacity(keys.len());
        for (k, key) in keys.iter().enumerate() {
            let mut fail = |key_name: &str, msg: String| {
                if first_joint {
                    diags.push(loc.error(yaml_path!["tracks", track, k, key_name], msg));
                }
            };
            let value_rad = match (&key.value_rad, &key.pose) {
                (Some(v), None) => *v,
                (None, Some(p)) => match figure.pose(p) {
                    Some(_) if file.mode != Mode::Absolute => {
                        fail(
                            "pose",
                            format!(
                                "pose `{p}`: a relative clip adds offsets; a pose is where the joints go (use it in an absolute clip)"
                            ),
                        );
                        0.0
                    }
                    Some(pose) => pose.get(j),
                    None if figure.hand_poses.contains_key(p) => {
                        fail(
                            "pose",
                            format!(
                                "pose `{p}` is a hand target on the catching plane: an animation moves joints (a script sends the hand there with `pose(\"{p}\")`)"
                            ),
                        );
                        0.0
                    }
                    None => {
                        let names = figure.pose_names();
                        fail(
                            "pose",
                            format!(
                                "the figure file has no pose `{p}` (it has: {}){}",
                                names.join(", "),
                                crate::diag::did_you_mean(p, &names)
                            ),
                        );
                        0.0
                    }
                },
                (Some(_), Some(_)) => {
                    fail(
                        "pose",
                        "a keyframe has `value_rad` or `pose`, not both".to_string(),
                    );
                    0.0
                }
                (None, None) => {
                    fail(
                        "t_s",
                        "a keyframe needs `value_rad` (or `pose`, a named pose of the figure file)"
                            .to_string(),
                    );
                    0.0
                }
            };
            out.push(KeyFile {
                t_s: key.t_s,
                value_rad,
                ease: key.ease,
            });
        }
        out
    }

    /// One track's keyframes (written under `track`) checked for joint
    /// `j`: times rising within the clip (said once per track, for its
    /// first joint), values within the joint's limits or range.
    #[allow(clippy::too_many_arguments)]
    fn check_track(
        diags: &mut Diagnostics,
        loc: &YamlLocator,
        track: &str,
        keys: &[KeyFile],
        file: &ClipFile,
        figure: &Figure,
        j: JointId,
        first_joint: bool,
    ) {
        let joint = figure.joint(j);
        let joint_name = joint.name.as_str();
        if keys.is_empty() && first_joint {
            diags.push(loc.error(
                yaml_path!["tracks", track],
                "a track needs at least one keyframe",
            ));
        }
        let mut last_t = -1.0;
        for (k, key) in keys.iter().enumerate() {
            if first_joint
                && (!(key.t_s >= 0.0 && key.t_s <= file.duration_s + 1e-9) || key.t_s <= last_t)
            {
                diags.push(loc.error(
                    yaml_path!["tracks", track, k, "t_s"],
                    format!(
                        "keyframe times must increase within [0, duration_s = {}], got {}",
                        file.duration_s, key.t_s
                    ),
                ));
            }
            last_t = key.t_s;
            let absolute = file.mode == Mode::Absolute;
            let span = joint.max_rad - joint.min_rad;
            if !key.value_rad.is_finite()
                || (absolute && !(joint.min_rad..=joint.max_rad).contains(&key.value_rad))
                || (!absolute && key.value_rad.abs() > span)
            {
                diags.push(loc.error(
                    yaml_path!["tracks", track, k, "value_rad"],
                    if absolute {
                        format!(
                            "{joint_name} = {} rad is outside its limits [{}, {}]",
                            key.value_rad, joint.min_rad, joint.max_rad
                        )
                    } else {
                        format!(
                            "{joint_name}: an offset of {} rad is more than the joint's whole range ({span:.3} rad)",
                            key.value_rad
                        )
                    },
                ));
            }
        }
    }

    /// A track's value at `t_s` (held before the first and after the last
    /// keyframe).
    fn sample(keys: &[KeyFile], t_s: f64) -> f64 {
        let Some(first) = keys.first() else {
            return 0.0;
        };
        if t_s <= first.t_s {
            return first.value_rad;
        }
        for w in keys.windows(2) {
            let (a, b) = (w[0], w[1]);
            if t_s <= b.t_s {
                let u = (t_s - a.t_s) / (b.t_s - a.t_s);
                return a.value_rad + (b.value_rad - a.value_rad) * b.ease.apply(u);
            }
        }
        keys.last().map_or(0.0, |k| k.value_rad)
    }
}

/// A clip playing.
#[derive(Debug, Clone)]
struct Playing {
    clip: Clip,
    started_s: f64,
    /// Clip seconds per second (1: as authored; 0.8 plays it 25% longer).
    rate: f64,
    /// The pose when the clip started (for relative clips).
    start_pose: Pose,
}

impl Playing {
    /// Where in the clip it is at `now_s`.
    fn clip_time_s(&self, now_s: f64) -> f64 {
        (now_s - self.started_s) * self.rate
    }
}

/// Plays clips on layers over a base pose.
#[derive(Debug, Clone, Default)]
pub struct Player {
    playing: Vec<Playing>,
    /// Clips that finished since the last call to `take_finished`.
    finished: Vec<String>,
}

impl Player {
    /// Starts `clip` at `now_s`; it replaces whatever plays on its layers.
    pub fn play(&mut self, clip: &Clip, now_s: f64, current: &Pose) {
        self.play_at_rate(clip, 1.0, now_s, current);
    }

    /// Starts `clip` played `rate` times as fast as authored (clamped to
    /// [`Player::RATES`]).
    pub fn play_at_rate(&mut self, clip: &Clip, rate: f64, now_s: f64, current: &Pose) {
        self.playing
            .retain(|p| !p.clip.layers.iter().any(|l| clip.layers.contains(l)));
        let (lo, hi) = Self::RATES;
        self.playing.push(Playing {
            clip: clip.clone(),
            started_s: now_s,
            rate: if rate.is_finite() {
                rate.clamp(lo, hi)
            } else {
                1.0
            },
            start_pose: current.clone(),
        });
    }

    /// The playback rates a clip may be given: a quarter of its speed up to
    /// twice it (the envelope still limits what the joints do).
    pub const RATES: (f64, f64) = (0.25, 2.0);

    /// Stops the clip called `name`.
    pub fn stop(&mut self, name: &str) {
        self.playing.retain(|p| p.clip.name != name);
    }

    pub fn stop_all(&mut self) {
        self.playing.clear();
    }

    /// True while a clip called `name` plays.
    pub fn is_playing(&self, name: &str) -> bool {
        self.playing.iter().any(|p| p.clip.name == name)
    }

    /// Names of the clips playing.
    pub fn playing(&self) -> Vec<String> {
        self.playing.iter().map(|p| p.clip.name.clone()).collect()
    }

    /// Layers some clip is playing on.
    pub fn busy_layers(&self) -> Vec<Layer> {
        let mut v: Vec<Layer> = self
            .playing
            .iter()
            .flat_map(|p| p.clip.layers.clone())
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Clips that ended since the last call.
    pub fn take_finished(&mut self) -> Vec<String> {
        std::mem::take(&mut self.finished)
    }

    /// Applies every playing clip to `pose` at `now_s`; ends finished ones.
    pub fn apply(&mut self, now_s: f64, pose: &mut Pose) {
        let mut done = Vec::new();
        for p in &self.playing {
            let t = p.clip_time_s(now_s);
            let c = &p.clip;
            // Blend in over blend_s from the pose underneath. (No blend
            // out: a clip ends where the next one, or the base pose, starts.)
            let w = if c.blend_s > 0.0 {
                (t / c.blend_s).clamp(0.0, 1.0)
            } else {
                1.0
            };
            for (j, keys) in &c.tracks {
                let v = Clip::sample(keys, t);
                let target = match c.mode {
                    Mode::Absolute => v,
                    Mode::Relative => p.start_pose.get(*j) + v,
                };
                let base = pose.get(*j);
                pose.set(*j, base + (target - base) * w);
            }
            if t >= c.duration_s {
                done.push(c.name.clone());
            }
        }
        self.playing
            .retain(|p| p.clip_time_s(now_s) < p.clip.duration_s);
        self.finished.extend(done);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn easing_and_sampling() {
        let keys = [
            KeyFile {
                t_s: 0.0,
                value_rad: 0.0,
                ease: Ease::Linear,
            },
            KeyFile {
                t_s: 1.0,
                value_rad: 1.0,
                ease: Ease::InOut,
            },
            KeyFile {
                t_s: 2.0,
                value_rad: 0.0,
                ease: Ease::Step,
            },
        ];
        assert_eq!(Clip::sample(&keys, -1.0), 0.0);
        assert!((Clip::sample(&keys, 0.5) - 0.5).abs() < 1e-12);
        assert!(
            (Clip::sample(&keys, 1.5) - 1.0).abs() < 1e-12,
            "step holds until its time"
        );
        assert_eq!(Clip::sample(&keys, 2.0), 0.0);
        assert_eq!(Clip::sample(&keys, 3.0), 0.0);
        assert!((Ease::InOut.apply(0.5) - 0.5).abs() < 1e-12);
        assert!(Ease::In.apply(0.5) < 0.5 && Ease::Out.apply(0.5) > 0.5);
    }

    #[test]
    fn a_clip_at_half_rate_takes_twice_as_long_and_passes_the_same_values() {
        let figure = crate::figure::test_figure();
        let clip = Clip::from_str(
            "nod",
            Path::new("nod.yaml"),
            "duration_s: 1.0\ntracks:\n  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 1.0, value_rad: 0.4}]\n",
            &figure,
        )
        .unwrap();
        let nod = figure.joint_id("neck_nod").unwrap();
        let rest = figure.rest_pose();
        let mut player = Player::default();
        player.play_at_rate(&clip, 0.5, 0.0, &rest);
        let mut pose = rest.clone();
        player.apply(1.0, &mut pose);
        assert!((pose.get(nod) - 0.2).abs() < 1e-9, "half way after 1 s");
        assert!(player.take_finished().is_empty());
        player.apply(2.0, &mut pose);
        assert_eq!(player.take_finished(), vec!["nod".to_string()]);
        // Rates outside the allowed range are clamped, NaN plays as authored.
        player.play_at_rate(&clip, f64::NAN, 0.0, &rest);
        let mut pose = rest.clone();
        player.apply(0.5, &mut pose);
        assert!((pose.get(nod) - 0.2).abs() < 1e-9);
    }
}
