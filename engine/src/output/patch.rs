//! The patch: which DMX channels carry which joint's setpoint.
//!
//! A figure on a show-control network takes its setpoints as DMX512 values
//! (over Art-Net or sACN, [`super::dmx`]). The patch file says, per joint,
//! the universe, the start address (1-512), the resolution (16-bit: the
//! coarse byte at the address, the fine byte after it; or 8-bit), and the
//! angles that DMX 0 and full scale stand for (by default the joint's own
//! limits). It is checked at load: every joint known, every number finite
//! and in range, no two channels on the same slot, and each channel's range
//! covering its joint's limits (so every setpoint the envelope allows can be
//! sent). Joints left out of the patch are not sent (a warning says which).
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

use crate::diag::{Diagnostic, Diagnostics, YamlLocator, num};
use crate::figure::Figure;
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
}

impl Channel {
    /// The channel's bytes for `rad` (coarse first), clamped into its range
    /// (NaN gives the low end: the DMX output never passes one).
    pub fn encode(&self, rad: f64) -> ([u8; 2], usize) {
        let mut frac = ((rad - self.min_rad) / (self.max_rad - self.min_rad)).clamp(0.0, 1.0);
        if frac.is_nan() {
            frac = 0.0;
        }
        if self.invert {
            frac = 1.0 - frac;
        }
        if self.bits16 {
            let v = (frac * 65_535.0).round() as u16;
            (v.to_be_bytes(), 2)
        } else {
            ([(frac * 255.0).round() as u8, 0], 1)
        }
    }

    /// The angle bytes stand for (the inverse of [`Channel::encode`]).
    pub fn decode(&self, bytes: &[u8]) -> f64 {
        let mut frac = if self.bits16 {
            f64::from(u16::from_be_bytes([bytes[0], bytes[1]])) / 65_535.0
        } else {
            f64::from(bytes[0]) / 255.0
        };
        if self.invert {
            frac = 1.0 - frac;
        }
        self.min_rad + frac * (self.max_rad - self.min_rad)
    }

    /// The size of one step of the channel, radians.
    pub fn resolution_rad(&self) -> f64 {
        (self.max_rad - self.min_rad) / if self.bits16 { 65_535.0 } else { 255.0 }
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
            channels.push(Channel {
                joint,
                universe,
                slot,
                bits16: bits == 16,
                min_rad,
                max_rad,
                invert: ch.invert,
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
