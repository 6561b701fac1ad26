//! The `--output` and `--patch` flags shared by `run` and `sim`: parses the
//! outputs and loads the patch when a DMX output needs one (`--patch`, or
//! else the one the figure file names).

use std::path::Path;

use skyshow::figure::Figure;
use skyshow::output::{self, OutputSpec, Patch};

/// The outputs named by `--output`, and the patch if one of them is DMX.
/// A figure on the network is refused with `--fast`: simulated time sends
/// a tick's motion many times a tick of the figure's own clock.
pub fn parse(
    output: &str,
    patch: Option<&Path>,
    figure: &Figure,
    fast: bool,
) -> anyhow::Result<(Vec<OutputSpec>, Option<Patch>)> {
    let specs = output::parse_specs(output)?;
    let Some(dmx) = specs.iter().find(|s| matches!(s, OutputSpec::Dmx(_))) else {
        return Ok((specs, None));
    };
    if fast {
        anyhow::bail!(
            "--fast runs on simulated time, and the figure behind `{dmx}` moves in real time: it would get a tick's motion many times a tick; drop --fast, or use log:FILE to see the setpoints"
        );
    }
    let Some(patch) = patch.or(figure.patch.as_deref()) else {
        anyhow::bail!(
            "{}: the figure file names no DMX patch for the {} output: add `patch: FILE` to it, or give --patch FILE (docs/HARDWARE.md)",
            figure.source.display(),
            specs
                .iter()
                .find(|s| matches!(s, OutputSpec::Dmx(_)))
                .map(|s| s.to_string())
                .unwrap_or_default()
        );
    };
    let patch = Patch::load(patch, figure).map_err(|d| anyhow::anyhow!("{d}"))?;
    if !patch.unpatched.is_empty() {
        errln!(
            "{}: warning: {} of {}'s {} joints are not patched and get no setpoints: {}",
            patch.path.display(),
            patch.unpatched.len(),
            figure.name,
            figure.joints.len(),
            patch.unpatched.join(", ")
        );
    }
    Ok((specs, Some(patch)))
}
