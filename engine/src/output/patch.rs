//! The patch: which DMX channels carry which joint's setpoint.
//!
//! A figure on a show-control network takes its setpoints as DMX512 values
//! (over Art-Net or sACN, [`super::dmx`]). The patch file says, per joint,
//! the universe, the start address (1-512), the resolution (16-bit: the
//! coarse byte at the address, the fine byte after it; or 8-bit), and the
//! angles that DMX 0 and full scale stand for (by default the joint's own
//! limits). It is checked at load: every joint known, every number finite
//! and in range, no two channels on the same slot, each channel's range
//! covering its joint's limits (so every setpoint the envelope allows can be
//! sent), and each channel's step no coarser than its joint may move in one
//! tick at its velocity limit, nor than [`MAX_STEP_RAD`]. Joints left out of
//! the patch are not sent (a warning says which). A [`ChannelEncoder`] turns
//! each tick's angle into a step a controller decodes inside the joint's
//! limits and within its velocity limit.
//!
//! ```yaml
//! universe: 1
//! channels:
//!   l_shoulder_flex: { address: 1 }            # 16-bit, slots 1 and 2
//!   l_eye_yaw: { address: 101, bits: 8 }
//!   jaw: { address: 120, min_rad: 0.0, max_rad: 0.6, invert: true }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, Diagnostics, SourceLoc, YamlLocator, num};
use crate::figure::{Figure, Joint};
use crate::yaml_path;

/// Slots in a DMX universe.
pub const SLOTS: usize = 512;
/// The highest universe number either protocol has (sACN: 1-63999, Art-Net:
/// port-addresses 0-32767).
pub const MAX_UNIVERSE: u16 = 63_999;
/// How far a channel's range may reach, in radians.
const MAX_RANGE_RAD: f64 = 100.0;

/// The patch file as written.
#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PatchFile {
    /// The universe of every channel that does not name its own (default 1).
    #[serde(default)]
    pub universe: Option<i64>,
    /// One entry per joint, by the joint's name in the figure file.
    pub channels: BTreeMap<String, ChannelFile>,
}

/// One joint's channel as written.
#[derive(Debug, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChannelFile {
    /// The first slot, 1 to 512.
    pub address: i64,
    #[serde(default)]
    pub universe: Option<i64>,
    /// 16 (default: coarse byte, then fine byte) or 8.
    #[serde(default)]
    pub bits: Option<i64>,
    /// The angle DMX 0 stands for (default: the joint's `min_rad`).
    #[serde(default)]
    pub min_rad: Option<f64>,
    /// The angle full scale stands for (default: the joint's `max_rad`).
    #[serde(default)]
    pub max_rad: Option<f64>,
    /// Full scale at `min_rad` and 0 at `max_rad`.
    #[serde(default)]
    pub invert: bool,
}

/// One joint's channel, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Index of the joint in the running figure's order.
    pub joint: usize,
    pub universe: u16,
    /// The first slot, 0-based (slot 1 is index 0).
    pub slot: usize,
    pub bits16: bool,
    pub min_rad: f64,
    pub max_rad: f64,
    pub invert: bool,
    /// Where the channel's universe is given (its own `universe:`, the
    /// file's, or the channel itself when neither is written).
    pub universe_at: SourceLoc,
}

impl Channel {
    /// The channel's number of steps above 0 (65535 or 255).
    pub fn full_scale(&self) -> u32 {
        if self.bits16 { 65_535 } else { 255 }
    }

    /// The size of one step of the channel, radians.
    pub fn resolution_rad(&self) -> f64 {
        (self.max_rad - self.min_rad) / f64::from(self.full_scale())
    }

    /// The angle step `k` stands for (0: `min_rad`, full scale: `max_rad`).
    pub fn angle_of_step(&self, k: u32) -> f64 {
        self.min_rad + (self.max_rad - self.min_rad) * f64::from(k) / f64::from(self.full_scale())
    }

    /// The step nearest to `rad`, inside the channel's range (NaN gives 0).
    pub fn nearest_step(&self, rad: f64) -> u32 {
        let frac = ((rad - self.min_rad) / (self.max_rad - self.min_rad)).clamp(0.0, 1.0);
        if frac.is_nan() {
            return 0;
        }
        (frac * f64::from(self.full_scale())).round() as u32
    }

    /// The bytes on the wire for step `k` (coarse first; inverted if the
    /// channel is).
    pub fn bytes_of_step(&self, k: u32) -> ([u8; 2], usize) {
        let k = k.min(self.full_scale());
        let v = if self.invert {
            self.full_scale() - k
        } else {
            k
        };
        if self.bits16 {
            ((v as u16).to_be_bytes(), 2)
        } else {
            ([v as u8, 0], 1)
        }
    }

    /// The channel's bytes for `rad`: the nearest step, clamped into its
    /// range (stateless; the DMX output sends through a
    /// [`ChannelEncoder`], which also keeps the joint's limits).
    pub fn encode(&self, rad: f64) -> ([u8; 2], usize) {
        self.bytes_of_step(self.nearest_step(rad))
    }

    /// The angle bytes stand for, as a controller decodes them (the inverse
    /// of [`Channel::encode`]).
    pub fn decode(&self, bytes: &[u8]) -> f64 {
        let v = if self.bits16 {
            u32::from(u16::from_be_bytes([bytes[0], bytes[1]]))
        } else {
            u32::from(bytes[0])
        };
        let k = if self.invert {
            self.full_scale() - v
        } else {
            v
        };
        self.angle_of_step(k)
    }

    /// The steps whose angles lie inside `[min_rad, max_rad]`, if any.
    fn steps_within(&self, min_rad: f64, max_rad: f64) -> Option<(u32, u32)> {
        let full = self.full_scale();
        let mut lo = self.nearest_step(min_rad);
        while lo > 0 && self.angle_of_step(lo - 1) >= min_rad {
            lo -= 1;
        }
        while lo < full && self.angle_of_step(lo) < min_rad {
            lo += 1;
        }
        let mut hi = self.nearest_step(max_rad);
        while hi < full && self.angle_of_step(hi + 1) <= max_rad {
            hi += 1;
        }
        while hi > 0 && self.angle_of_step(hi) > max_rad {
            hi -= 1;
        }
        let inside = |k: u32| (min_rad..=max_rad).contains(&self.angle_of_step(k));
        (lo <= hi && inside(lo) && inside(hi)).then_some((lo, hi))
    }
}

/// The coarsest step a channel may have, radians, whatever the joint's
/// speed: the figure's pose on the wire is never further than half of it
/// from the envelope's (docs/SAFETY.md).
pub const MAX_STEP_RAD: f64 = 0.01;

/// What a channel may send a controller: the steps inside its joint's
/// limits in force, at most `max_steps` from the last step sent (the
/// joint's velocity limit over one tick), and the last step sent.
///
/// The envelope's setpoints are inside the limits and the velocity limit;
/// rounding to the channel's steps must not take them outside. The encoder
/// rounds to the nearest step, then clamps in step space: into the limits
/// (toward the inside), then to `max_steps` from the last step. What a
/// controller decodes is therefore inside the joint's limits and moves at
/// most its velocity limit per tick, whatever the patch's range and bits.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEncoder {
    lo: u32,
    hi: u32,
    max_steps: u32,
    last: Option<u32>,
}

impl ChannelEncoder {
    /// The encoder for `channel` with `joint`'s limits at `rate_hz`.
    pub fn new(channel: &Channel, joint: &Joint, rate_hz: f64) -> ChannelEncoder {
        let mut e = ChannelEncoder {
            lo: 0,
            hi: 0,
            max_steps: 0,
            last: None,
        };
        e.adopt(channel, joint, rate_hz);
        e
    }

    /// Takes new limits for the joint (a figure file reloaded during the
    /// run). A last step outside them comes back inside at the velocity
    /// limit; a channel coarser than the new velocity limit allows in a
    /// tick holds its step (it cannot move without breaking the limit).
    pub fn adopt(&mut self, channel: &Channel, joint: &Joint, rate_hz: f64) {
        let (lo, hi) = channel
            .steps_within(joint.min_rad, joint.max_rad)
            .unwrap_or_else(|| {
                let k = channel.nearest_step(joint.rest_rad);
                (k, k)
            });
        self.lo = lo;
        self.hi = hi;
        let per_tick = joint.max_velocity_rad_s / rate_hz / channel.resolution_rad();
        self.max_steps = if per_tick.is_finite() {
            per_tick.floor().clamp(0.0, f64::from(channel.full_scale())) as u32
        } else {
            0
        };
    }

    /// The step to send for `rad`; a value that is not a number holds the
    /// last step.
    pub fn step(&mut self, channel: &Channel, rad: f64) -> u32 {
        let wanted = if rad.is_finite() {
            channel.nearest_step(rad).clamp(self.lo, self.hi)
        } else {
            self.last.unwrap_or(self.lo)
        };
        let k = match self.last {
            Some(last) => wanted.clamp(
                last.saturating_sub(self.max_steps),
                last.saturating_add(self.max_steps),
            ),
            None => wanted,
        };
        self.last = Some(k);
        k
    }
}

/// A checked patch for one figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    pub path: PathBuf,
    pub channels: Vec<Channel>,
    /// Names of the figure's joints that no channel carries.
    pub unpatched: Vec<String>,
}

impl Patch {
    /// A problem with universe `number`, where the patch gives it.
    pub fn universe_error(&self, number: u16, message: String) -> Diagnostics {
        let loc = self
            .channels
            .iter()
            .find(|c| c.universe == number)
            .map_or_else(
                || SourceLoc {
                    file: self.path.clone(),
                    line: 1,
                    col: 1,
                },
                |c| c.universe_at.clone(),
            );
        Diagnostics(vec![Diagnostic::error(loc, message)])
    }

    /// The universes used, in order.
    pub fn universes(&self) -> Vec<u16> {
        let mut u: Vec<u16> = self.channels.iter().map(|c| c.universe).collect();
        u.sort_unstable();
        u.dedup();
        u
    }

    /// Loads and checks `path` against `figure`.
    pub fn load(path: &Path, figure: &Figure) -> Result<Patch, Diagnostics> {
        let text = crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
            Diagnostics(vec![Diagnostic::file_error(
                path,
                format!("cannot read the patch: {e}"),
            )])
        })?;
        Self::from_str(path, &text, figure)
    }

    pub fn from_str(path: &Path, text: &str, figure: &Figure) -> Result<Patch, Diagnostics> {
        let file: PatchFile = crate::diag::parse_yaml(path, text)?;
        let loc = YamlLocator::new(path, text);
        let mut c = crate::diag::Checks::new(&loc);
        let default_universe = file.universe.unwrap_or(1);
        let default_ok = (0..=i64::from(MAX_UNIVERSE)).contains(&default_universe);
        if !default_ok {
            c.fail(
                yaml_path!["universe"],
                format!("`universe` must be from 0 to {MAX_UNIVERSE}, got {default_universe}"),
            );
        }
        c.count(
            yaml_path!["channels"],
            file.channels.len(),
            figure.joints.len(),
            "channels (one per joint at most)",
        );
        let mut channels: Vec<Channel> = Vec::new();
        // Which channel holds each slot: (universe, slot) -> joint name.
        let mut taken: BTreeMap<(u16, usize), String> = BTreeMap::new();
        // In the file's order, so a clash is reported at the later channel.
        let mut entries: Vec<(&String, &ChannelFile)> = file.channels.iter().collect();
        entries.sort_by_key(|(name, _)| {
            let path = yaml_path!["channels", name.as_str()];
            let at = loc.locate(&path);
            (at.line, at.col)
        });
        for (name, ch) in entries {
            let Some(joint) = figure.joints.iter().position(|j| &j.name == name) else {
                c.fail(
                    yaml_path!["channels", name.as_str()],
                    format!(
                        "`{}` is not a joint of {} (its joints: {})",
                        crate::diag::printable(name),
                        figure.name,
                        figure
                            .joints
                            .iter()
                            .map(|j| j.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                );
                continue;
            };
            let j = &figure.joints[joint];
            let at = |key: &str| yaml_path!["channels", name.as_str(), key];
            let universe = ch.universe.unwrap_or(default_universe);
            if ch.universe.is_none() && !default_ok {
                continue;
            }
            if !(0..=i64::from(MAX_UNIVERSE)).contains(&universe) {
                c.fail(
                    at("universe"),
                    format!("`universe` must be from 0 to {MAX_UNIVERSE}, got {universe}"),
                );
                continue;
            }
            let bits = ch.bits.unwrap_or(16);
            if bits != 8 && bits != 16 {
                c.fail(at("bits"), format!("`bits` must be 8 or 16, got {bits}"));
                continue;
            }
            let width = if bits == 16 { 2 } else { 1 };
            let last = SLOTS as i64 - (width - 1);
            if !(1..=last).contains(&ch.address) {
                c.fail(
                    at("address"),
                    format!(
                        "`address` must be from 1 to {last} for a {bits}-bit channel, got {}",
                        ch.address
                    ),
                );
                continue;
            }
            let min_rad = ch.min_rad.unwrap_or(j.min_rad);
            let max_rad = ch.max_rad.unwrap_or(j.max_rad);
            let before = c.diags.len();
            c.range(at("min_rad"), min_rad, -MAX_RANGE_RAD, MAX_RANGE_RAD, "rad");
            c.range(at("max_rad"), max_rad, -MAX_RANGE_RAD, MAX_RANGE_RAD, "rad");
            if c.diags.len() > before {
                continue;
            }
            if min_rad > j.min_rad || max_rad < j.max_rad {
                c.fail(
                    at(if min_rad > j.min_rad {
                        "min_rad"
                    } else {
                        "max_rad"
                    }),
                    format!(
                        "the channel's range {} to {} rad must cover the joint's limits {} to {} rad, or some setpoints could not be sent",
                        num(min_rad),
                        num(max_rad),
                        num(j.min_rad),
                        num(j.max_rad)
                    ),
                );
                continue;
            }
            let step_rad = (max_rad - min_rad) / if bits == 16 { 65_535.0 } else { 255.0 };
            let tick_rad = j.max_velocity_rad_s / figure.control_rate_hz;
            if step_rad > tick_rad.min(MAX_STEP_RAD) {
                let key = if ch.bits.is_some() {
                    "bits"
                } else if ch.min_rad.is_some() {
                    "min_rad"
                } else if ch.max_rad.is_some() {
                    "max_rad"
                } else {
                    "address"
                };
                c.fail(
                    at(key),
                    format!(
                        "{} {bits}-bit channel over {} to {} rad moves in steps of {} rad, coarser than {}: rounding to its steps would send `{name}` past its limits or its speed; use 16 bits or a narrower range (min_rad, max_rad)",
                        if bits == 8 { "an" } else { "a" },
                        num(min_rad),
                        num(max_rad),
                        num(step_rad),
                        if tick_rad < MAX_STEP_RAD {
                            format!(
                                "the {} rad the joint may move in one tick ({} rad/s at {} Hz)",
                                num(tick_rad),
                                num(j.max_velocity_rad_s),
                                num(figure.control_rate_hz)
                            )
                        } else {
                            format!("the {MAX_STEP_RAD} rad a step may be")
                        }
                    ),
                );
                continue;
            }
            let probe = Channel {
                joint,
                universe: 0,
                slot: 0,
                bits16: bits == 16,
                min_rad,
                max_rad,
                invert: ch.invert,
                universe_at: loc.locate(&at("address")),
            };
            if probe.steps_within(j.min_rad, j.max_rad).is_none() {
                c.fail(
                    at("address"),
                    format!(
                        "no step of the channel lies within `{name}`'s limits {} to {} rad",
                        num(j.min_rad),
                        num(j.max_rad)
                    ),
                );
                continue;
            }
            let universe = universe as u16;
            let slot = (ch.address - 1) as usize;
            let mut clash = None;
            for s in slot..slot + width as usize {
                if let Some(other) = taken.get(&(universe, s)) {
                    clash = Some((s, other.clone()));
                    break;
                }
            }
            if let Some((s, other)) = clash {
                c.fail(
                    at("address"),
                    format!(
                        "slot {} of universe {universe} is already `{other}`'s",
                        s + 1
                    ),
                );
                continue;
            }
            for s in slot..slot + width as usize {
                taken.insert((universe, s), name.clone());
            }
            let universe_at = if ch.universe.is_some() {
                loc.locate(&at("universe"))
            } else if file.universe.is_some() {
                let path = yaml_path!["universe"];
                loc.locate(&path)
            } else {
                let path = yaml_path!["channels", name.as_str()];
                loc.locate(&path)
            };
            channels.push(Channel {
                joint,
                universe,
                slot,
                bits16: bits == 16,
                min_rad,
                max_rad,
                invert: ch.invert,
                universe_at,
            });
        }
        c.into_result()?;
        channels.sort_by_key(|ch| ch.joint);
        let unpatched = figure
            .joints
            .iter()
            .enumerate()
            .filter(|(i, _)| !channels.iter().any(|c| c.joint == *i))
            .map(|(_, j)| j.name.clone())
            .collect();
        Ok(Patch {
            path: path.to_path_buf(),
            channels,
            unpatched,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped figure with `pelvis_tilt` at `v` rad/s.
    fn slow_figure(v: f64) -> Figure {
        let mut f = (*crate::figure::test_figure()).clone();
        let j = f.joint_id("pelvis_tilt").unwrap().0;
        f.joints[j].max_velocity_rad_s = v;
        f
    }

    #[test]
    fn a_step_coarser_than_a_tick_of_a_slow_joint_is_refused() {
        let f = slow_figure(0.03);
        let e = Patch::from_str(
            Path::new("p.yaml"),
            "channels:\n  pelvis_tilt: {address: 1, bits: 8}\n",
            &f,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("p.yaml:2:29")
                && e.contains("the 0.001 rad")
                && e.contains("the joint may move in one tick (0.03 rad/s at 30 Hz)"),
            "{e}"
        );
    }

    #[test]
    fn the_encoder_comes_back_inside_lowered_limits_at_the_new_speed() {
        let f = crate::figure::test_figure();
        let patch = Patch::from_str(
            Path::new("p.yaml"),
            "channels:\n  l_elbow_flex: {address: 1}\n",
            &f,
        )
        .unwrap();
        let ch = &patch.channels[0];
        let mut joint = f.joints[ch.joint].clone();
        let mut enc = ChannelEncoder::new(ch, &joint, 30.0);
        let at = enc.step(ch, 2.2);
        assert!((ch.angle_of_step(at) - 2.2).abs() <= ch.resolution_rad());
        // The limit drops to 1.0 rad and the speed to 1 rad/s: the wire
        // comes down at no more than 1/30 rad a tick, and then stays inside.
        joint.max_rad = 1.0;
        joint.max_velocity_rad_s = 1.0;
        enc.adopt(ch, &joint, 30.0);
        let mut last = ch.angle_of_step(at);
        for _ in 0..60 {
            let now = ch.angle_of_step(enc.step(ch, 2.2));
            assert!(last - now <= 1.0 / 30.0 + 1e-12 && now <= last);
            last = now;
        }
        assert!(last <= 1.0 && last > 1.0 - ch.resolution_rad());
        // A value that is not a number holds the step.
        assert_eq!(ch.angle_of_step(enc.step(ch, f64::NAN)), last);
    }
}
