//! The output boundary: safe joint setpoints leave the engine here.
//!
//! The A100 takes joint position setpoints at 30 Hz (paper II-A). Every
//! backend implements [`FigureOutput`] and accepts only a [`SafePose`], so a
//! setpoint cannot skip the safety envelope. Backends:
//!
//! - `sim`: to the simulated figure's valve loops (`sim::rig::SimOutput`,
//!   handed to [`build`] by whoever started the simulator).
//! - `log:FILE` ([`LogOutput`]): one JSON line per tick,
//!   `{"t_s": ..., "setpoints_rad": {"l_shoulder_flex": ..., ...}}`.
//!
//! [`OutputSpec`] parses the `--output` flag; several backends can run at
//! once (`sim,log:run.jsonl`). A backend that fails (a full disk, a reader
//! that went away) reports its error once and is dropped from the [`Tee`];
//! the others go on, so the loop can still ease the figure to rest through
//! them.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use crate::envelope::SafePose;
use crate::figure::{Figure, Pose};

/// Errors from an output backend.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write setpoint log {path}: {source}")]
    Log {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the simulated figure is gone (its thread ended)")]
    SimGone,
    #[error("unknown output `{0}` (expected `sim` or `log:FILE`)")]
    UnknownSpec(String),
    #[error("no output given (expected `sim`, `log:FILE`, or both: `sim,log:FILE`)")]
    NoOutput,
    #[error("the output `{0}` is given twice")]
    Duplicate(String),
}

/// Where setpoints go.
pub trait FigureOutput: Send {
    /// Sends one tick's setpoints, stamped with the engine time.
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError>;
    /// Makes sure everything sent so far has reached its destination.
    fn flush(&mut self) -> Result<(), OutputError>;
    /// False once the backend has failed: it takes nothing more.
    fn alive(&self) -> bool;
}

/// One backend named on the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputSpec {
    Sim,
    Log(PathBuf),
}

impl FromStr for OutputSpec {
    type Err = OutputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sim" => Ok(OutputSpec::Sim),
            _ => match s.strip_prefix("log:") {
                Some(path) if !path.is_empty() => Ok(OutputSpec::Log(PathBuf::from(path))),
                _ => Err(OutputError::UnknownSpec(s.to_string())),
            },
        }
    }
}

/// Parses `sim,log:FILE` into its backends (at least one, none twice).
pub fn parse_specs(s: &str) -> Result<Vec<OutputSpec>, OutputError> {
    let specs: Vec<OutputSpec> = s
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    if specs.is_empty() {
        return Err(OutputError::NoOutput);
    }
    for (i, a) in specs.iter().enumerate() {
        if specs[..i].contains(a) {
            return Err(OutputError::Duplicate(match a {
                OutputSpec::Sim => "sim".into(),
                OutputSpec::Log(p) => format!("log:{}", p.display()),
            }));
        }
    }
    Ok(specs)
}

/// Writes one JSON line per tick.
pub struct LogOutput {
    path: PathBuf,
    names: Vec<String>,
    out: BufWriter<File>,
    line: String,
    failed: bool,
}

impl LogOutput {
    pub fn create(path: &Path, figure: &Figure) -> Result<Self, OutputError> {
        let file = File::create(path).map_err(|source| OutputError::Log {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(LogOutput {
            path: path.to_path_buf(),
            names: figure.joints.iter().map(|j| j.name.clone()).collect(),
            out: BufWriter::new(file),
            line: String::with_capacity(2048),
            failed: false,
        })
    }

    fn io(&self, source: std::io::Error) -> OutputError {
        OutputError::Log {
            path: self.path.clone(),
            source,
        }
    }
}

/// Formats one log line (shared with tests that read logs back).
pub fn format_log_line(line: &mut String, names: &[String], t_ns: u64, pose: &Pose) {
    use std::fmt::Write as _;
    line.clear();
    let _ = write!(line, "{{\"t_s\":{}", json_f64(t_ns as f64 * 1e-9));
    line.push_str(",\"setpoints_rad\":{");
    for (i, (name, v)) in names.iter().zip(&pose.rad).enumerate() {
        if i > 0 {
            line.push(',');
        }
        let _ = write!(line, "\"{name}\":{}", json_f64(*v));
    }
    line.push_str("}}\n");
}

/// A float as JSON (shortest round-trip form; non-finite as null).
fn json_f64(v: f64) -> String {
    if v.is_finite() {
        serde_json::Number::from_f64(v).map_or_else(|| "null".into(), |n| n.to_string())
    } else {
        "null".into()
    }
}

impl FigureOutput for LogOutput {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        if self.failed {
            return Ok(());
        }
        let mut line = std::mem::take(&mut self.line);
        format_log_line(&mut line, &self.names, t_ns, pose.pose());
        let r = self.out.write_all(line.as_bytes());
        self.line = line;
        self.failed |= r.is_err();
        r.map_err(|e| self.io(e))
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        if self.failed {
            return Ok(());
        }
        let r = self.out.flush();
        self.failed |= r.is_err();
        r.map_err(|e| self.io(e))
    }
    fn alive(&self) -> bool {
        !self.failed
    }
}

/// Several backends at once, in order. A backend that fails is reported
/// once and skipped from then on; the others go on.
pub struct Tee(pub Vec<Box<dyn FigureOutput>>);

impl FigureOutput for Tee {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        let mut first = Ok(());
        for o in self.0.iter_mut().filter(|o| o.alive()) {
            if let Err(e) = o.send(t_ns, pose)
                && first.is_ok()
            {
                first = Err(e);
            }
        }
        first
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        let mut first = Ok(());
        for o in self.0.iter_mut().filter(|o| o.alive()) {
            if let Err(e) = o.flush()
                && first.is_ok()
            {
                first = Err(e);
            }
        }
        first
    }
    fn alive(&self) -> bool {
        self.0.iter().any(|o| o.alive())
    }
}

/// Builds the backends named by `specs`; `sim` is the simulated figure's
/// backend, if a simulator runs.
pub fn build(
    specs: &[OutputSpec],
    figure: &Arc<Figure>,
    mut sim: Option<Box<dyn FigureOutput>>,
) -> Result<Tee, OutputError> {
    let mut outs: Vec<Box<dyn FigureOutput>> = Vec::new();
    for spec in specs {
        match spec {
            OutputSpec::Sim => outs.push(sim.take().ok_or(OutputError::SimGone)?),
            OutputSpec::Log(path) => outs.push(Box::new(LogOutput::create(path, figure)?)),
        }
    }
    Ok(Tee(outs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!(
            parse_specs("sim,log:out/run.jsonl").unwrap(),
            vec![
                OutputSpec::Sim,
                OutputSpec::Log(PathBuf::from("out/run.jsonl"))
            ]
        );
        assert!(parse_specs("serial:/dev/tty").is_err());
        assert!(parse_specs("log:").is_err());
        assert!(matches!(parse_specs(""), Err(OutputError::NoOutput)));
        assert!(matches!(parse_specs(" , "), Err(OutputError::NoOutput)));
        assert!(matches!(
            parse_specs("sim,sim"),
            Err(OutputError::Duplicate(_))
        ));
    }

    #[test]
    fn log_lines_are_json_with_every_joint() {
        let names = vec!["a".to_string(), "b".to_string()];
        let mut line = String::new();
        format_log_line(
            &mut line,
            &names,
            33_333_333,
            &Pose {
                rad: vec![0.5, -1.25],
            },
        );
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["t_s"], 0.033333333);
        assert_eq!(v["setpoints_rad"]["b"], -1.25);
    }
}
