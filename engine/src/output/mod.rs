//! The output boundary: safe joint setpoints leave the engine here.
//!
//! The A100 takes joint position setpoints at 30 Hz (paper II-A). Every
//! backend implements [`FigureOutput`] and accepts only a [`SafePose`], so a
//! setpoint cannot skip the safety envelope. Backends:
//!
//! - `sim`: to the simulated figure's valve loops (`lab::rig::SimOutput`,
//!   handed to [`build`] by whoever started the simulator).
//! - `log:FILE` ([`LogOutput`]): one JSON line per tick,
//!   `{"t_s": ..., "setpoints_rad": {"l_shoulder_flex": ..., ...}}`.
//! - `artnet:HOST[:PORT]` and `sacn[:UNIVERSE][@HOST[:PORT]]` (also
//!   `sacn:HOST[:PORT]`)
//!   ([`dmx::DmxOutput`]): DMX512 on a show-control network, each joint on
//!   the channels its [`patch::Patch`] gives (docs/HARDWARE.md).
//!
//! [`OutputSpec`] parses the `--output` flag; several backends can run at
//! once (`sim,log:run.jsonl`, `artnet:10.0.0.20,log:take.jsonl`). A backend that fails (a full disk, a reader
//! that went away) reports its error once and is dropped from the [`Tee`];
//! the others go on, so the loop can still ease the figure to rest through
//! them.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::{Arc, Mutex};

use crate::envelope::SafePose;
use crate::figure::{Figure, Pose};

pub mod dmx;
pub mod patch;
pub mod ros2;

pub use dmx::{DmxOutput, DmxTarget};
pub use patch::Patch;
pub use ros2::{Ros2Output, Ros2Target};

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
    #[error(
        "unknown output `{0}` (expected `sim`, `log:FILE`, `artnet:HOST[:PORT]`, `sacn[:UNIVERSE][@HOST[:PORT]]`, `ros2[:TOPIC]`, `ros2-trajectory:TOPIC`)"
    )]
    UnknownSpec(String),
    #[error(
        "unknown output `{0}`: port 0 cannot be sent to (give the receiver's port, or leave it out for the protocol's own)"
    )]
    PortZero(String),
    #[error(
        "no output given (expected `sim`, `log:FILE`, `artnet:HOST[:PORT]`, `sacn[:UNIVERSE][@HOST[:PORT]]`, `ros2[:TOPIC]`, `ros2-trajectory:TOPIC`, several joined by commas)"
    )]
    NoOutput,
    #[error("{target}: {message}")]
    Dmx { target: String, message: String },
    #[error("the {0} output needs a patch (--patch FILE): which DMX channels carry which joint")]
    NoPatch(String),
    #[error("{0}")]
    Patch(crate::diag::Diagnostics),
    #[error("the output {target} cannot publish: {message}")]
    Ros2 { target: String, message: String },
    #[error("the output `{0}` is given twice")]
    Duplicate(String),
    #[error("the log {0} would overwrite one of the show's own files: choose another name")]
    Protected(PathBuf),
}

/// Where setpoints go.
pub trait FigureOutput: Send {
    /// Sends one tick's setpoints, stamped with the engine time.
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError>;
    /// Makes sure everything sent so far has reached its destination.
    fn flush(&mut self) -> Result<(), OutputError>;
    /// False once the backend has failed: it takes nothing more.
    fn alive(&self) -> bool;
    /// The limits in force changed: a figure file reloaded during the run
    /// (its joints are the running figure's, in the same order). The loop
    /// calls it on the tick the envelope takes them.
    fn adopt(&mut self, _figure: &Figure) {}
    /// A hold on this output for the watchdog's thread, when the loop has
    /// stopped ticking (`runtime::watchdog`); None for an output the
    /// watchdog cannot drive (it then gets nothing more from the loop).
    fn standby(&mut self) -> Option<Box<dyn Standby>> {
        None
    }
}

/// The watchdog's hold on an output: once the loop has not finished a
/// tick for too long, the watchdog's thread silences the loop's side,
/// eases the figure to rest through it and ends its stream.
pub trait Standby: Send {
    /// From now on the loop's sends through this output go nowhere.
    fn take_over(&mut self);
    /// Sends one tick's setpoints, stamped with engine time.
    fn send(&mut self, t_ns: u64, pose: &SafePose);
    /// Ends the stream the way its receivers understand as the source lost
    /// (sACN: stream terminated); an output without such a thing stops.
    fn end(&mut self);
    /// How the output is named on the command line.
    fn name(&self) -> String;
}

/// Several outputs' holds, as one.
struct TeeStandby(Vec<Box<dyn Standby>>);

impl Standby for TeeStandby {
    fn take_over(&mut self) {
        self.0.iter_mut().for_each(|s| s.take_over());
    }
    fn send(&mut self, t_ns: u64, pose: &SafePose) {
        self.0.iter_mut().for_each(|s| s.send(t_ns, pose));
    }
    fn end(&mut self) {
        self.0.iter_mut().for_each(|s| s.end());
    }
    fn name(&self) -> String {
        self.0
            .iter()
            .map(|s| s.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// One backend named on the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputSpec {
    Sim,
    Log(PathBuf),
    Dmx(DmxTarget),
    Ros2(Ros2Target),
}

impl std::fmt::Display for OutputSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputSpec::Sim => f.write_str("sim"),
            OutputSpec::Log(p) => write!(f, "log:{}", p.display()),
            OutputSpec::Dmx(t) => f.write_str(&t.spec()),
            OutputSpec::Ros2(t) => f.write_str(&t.spec()),
        }
    }
}

impl FromStr for OutputSpec {
    type Err = OutputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || {
            if s.ends_with(":0") {
                OutputError::PortZero(s.to_string())
            } else {
                OutputError::UnknownSpec(s.to_string())
            }
        };
        if s == "sim" {
            return Ok(OutputSpec::Sim);
        }
        if let Some(t) = Ros2Target::parse(s) {
            return Ok(OutputSpec::Ros2(t));
        }
        if s == "sacn" {
            return Ok(OutputSpec::Dmx(DmxTarget::Sacn {
                universe: None,
                host: None,
                port: dmx::SACN_PORT,
            }));
        }
        if let Some(path) = s.strip_prefix("log:") {
            return (!path.is_empty())
                .then(|| OutputSpec::Log(PathBuf::from(path)))
                .ok_or_else(unknown);
        }
        if let Some(rest) = s.strip_prefix("artnet:") {
            let (host, port) = DmxTarget::parse_host(rest, dmx::ARTNET_PORT).ok_or_else(unknown)?;
            return Ok(OutputSpec::Dmx(DmxTarget::ArtNet { host, port }));
        }
        // `sacn:...` and `sacn@HOST[:PORT]`, as `--help` writes them.
        if let Some(rest) = s
            .strip_prefix("sacn:")
            .or_else(|| s.strip_prefix("sacn").filter(|r| r.starts_with('@')))
        {
            return DmxTarget::parse_sacn(rest)
                .map(OutputSpec::Dmx)
                .ok_or_else(unknown);
        }
        Err(unknown())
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
            return Err(OutputError::Duplicate(a.to_string()));
        }
    }
    Ok(specs)
}

/// Writes one JSON line per tick, on a thread of its own: the tick only
/// queues the line, so a slow disk or a reader that stops reading a FIFO
/// never holds up the loop. When the queue is full (ten seconds of ticks
/// behind) or a write fails, the log has failed: the error is reported once
/// and the loop eases the figure to rest through its other outputs.
pub struct LogOutput {
    path: PathBuf,
    names: Vec<String>,
    /// The writer's queue; shared with the watchdog's [`LogStandby`], which
    /// takes it over when the loop stops ticking.
    queue: Arc<Mutex<LogQueue>>,
    /// The writer's first error, if it had one.
    error: std::sync::Arc<std::sync::Mutex<Option<std::io::Error>>>,
    line: String,
    failed: bool,
    /// In lockstep a full queue is waited on (for at most
    /// [`LOCKSTEP_LOG_WAIT`]), not a failure: simulated time runs ahead of
    /// any disk, and no figure waits on the tick.
    lockstep: bool,
}

enum LogCmd {
    Line(String),
    Flush(crossbeam::channel::Sender<()>),
}

/// Lines the log's writer may fall behind by: ten seconds at 30 Hz.
pub const LOG_QUEUE_LINES: usize = 300;
/// How long a lockstep tick waits for room in the log's queue (less than
/// the watchdog's lockstep limit).
pub const LOCKSTEP_LOG_WAIT: std::time::Duration = std::time::Duration::from_secs(1);
/// How long the end of a run waits for the log to be written.
pub const LOG_FLUSH_WAIT: std::time::Duration = std::time::Duration::from_secs(3);

impl LogOutput {
    pub fn create(path: &Path, figure: &Figure) -> Result<Self, OutputError> {
        let err = |source| OutputError::Log {
            path: path.to_path_buf(),
            source,
        };
        let file = open_for_log(path).map_err(err)?;
        let (tx, rx) = crossbeam::channel::bounded::<LogCmd>(LOG_QUEUE_LINES);
        let error = std::sync::Arc::new(std::sync::Mutex::new(None));
        let slot = error.clone();
        std::thread::Builder::new()
            .name("log-writer".into())
            .spawn(move || write_log(file, &rx, &slot))
            .map_err(err)?;
        Ok(LogOutput {
            path: path.to_path_buf(),
            names: figure.joints.iter().map(|j| j.name.clone()).collect(),
            queue: Arc::new(Mutex::new(LogQueue {
                tx: Some(tx),
                taken_over: false,
            })),
            error,
            line: String::with_capacity(2048),
            failed: false,
            lockstep: false,
        })
    }

    /// Waits for room when the queue is full instead of failing (a run in
    /// simulated time).
    pub fn in_lockstep(mut self, lockstep: bool) -> Self {
        self.lockstep = lockstep;
        self
    }

    fn io(&self, source: std::io::Error) -> OutputError {
        OutputError::Log {
            path: self.path.clone(),
            source,
        }
    }

    /// The writer's error, if it had one (then the log has failed).
    fn writer_error(&mut self) -> Option<OutputError> {
        let e = self
            .error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()?;
        self.failed = true;
        self.lock_queue().tx = None;
        Some(self.io(e))
    }
}

/// Opens a log file for writing without waiting: a FIFO that no process
/// reads is an error now, not a start that hangs.
fn open_for_log(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        use std::os::unix::io::AsRawFd;
        options.custom_flags(libc::O_NONBLOCK);
        let file = options.open(path).map_err(|e| {
            if e.raw_os_error() == Some(libc::ENXIO) {
                std::io::Error::other("it is a FIFO that no process is reading")
            } else {
                e
            }
        })?;
        // Writes may wait (on the writer's thread, not the loop's).
        // SAFETY: fcntl on a descriptor this function owns.
        unsafe {
            let fd = file.as_raw_fd();
            let flags = libc::fcntl(fd, libc::F_GETFL);
            if flags >= 0 {
                libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
            }
        }
        Ok(file)
    }
    #[cfg(not(unix))]
    {
        options.open(path)
    }
}

/// The log's writer thread: lines until the queue closes or a write fails.
fn write_log(
    file: File,
    rx: &crossbeam::channel::Receiver<LogCmd>,
    error: &std::sync::Mutex<Option<std::io::Error>>,
) {
    let mut out = BufWriter::new(file);
    let fail = |e: std::io::Error| *error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
    for cmd in rx {
        match cmd {
            LogCmd::Line(line) => {
                if let Err(e) = out.write_all(line.as_bytes()) {
                    return fail(e);
                }
            }
            LogCmd::Flush(done) => {
                if let Err(e) = out.flush() {
                    return fail(e);
                }
                let _ = done.send(());
            }
        }
    }
    if let Err(e) = out.flush() {
        fail(e);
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
        if let Some(e) = self.writer_error() {
            return Err(e);
        }
        let mut line = std::mem::take(&mut self.line);
        format_log_line(&mut line, &self.names, t_ns, pose.pose());
        // The sender is taken out of the lock, so a wait for room never
        // holds the watchdog's hold on the queue.
        let (taken_over, tx) = {
            let q = self.lock_queue();
            (q.taken_over, q.tx.clone())
        };
        let cmd = LogCmd::Line(line.clone());
        let queued = (!taken_over).then_some(()).and(tx).map(|q| {
            if self.lockstep {
                q.send_timeout(cmd, LOCKSTEP_LOG_WAIT).map_err(|e| match e {
                    crossbeam::channel::SendTimeoutError::Timeout(c) => {
                        crossbeam::channel::TrySendError::Full(c)
                    }
                    crossbeam::channel::SendTimeoutError::Disconnected(c) => {
                        crossbeam::channel::TrySendError::Disconnected(c)
                    }
                })
            } else {
                q.try_send(cmd)
            }
        });
        self.line = line;
        if taken_over {
            return Ok(());
        }
        match queued {
            Some(Ok(())) => Ok(()),
            Some(Err(crossbeam::channel::TrySendError::Full(_))) => {
                self.failed = true;
                self.lock_queue().tx = None;
                Err(self.io(std::io::Error::other(format!(
                    "the log's reader is not keeping up ({LOG_QUEUE_LINES} lines behind): the log stops here"
                ))))
            }
            _ => {
                self.failed = true;
                Err(self
                    .writer_error()
                    .unwrap_or_else(|| self.io(std::io::Error::other("the log's writer stopped"))))
            }
        }
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        if self.failed {
            return Ok(());
        }
        let (done_tx, done_rx) = crossbeam::channel::bounded(1);
        let tx = self.lock_queue().tx.clone();
        let sent = tx.is_some_and(|q| {
            q.send_timeout(LogCmd::Flush(done_tx), LOG_FLUSH_WAIT)
                .is_ok()
        });
        if sent && done_rx.recv_timeout(LOG_FLUSH_WAIT).is_ok() {
            return match self.writer_error() {
                Some(e) => Err(e),
                None => Ok(()),
            };
        }
        self.failed = true;
        Err(self.writer_error().unwrap_or_else(|| {
            self.io(std::io::Error::other(format!(
                "could not be written out within {} s (its reader stopped reading?)",
                LOG_FLUSH_WAIT.as_secs()
            )))
        }))
    }

    fn alive(&self) -> bool {
        !self.failed
    }

    fn standby(&mut self) -> Option<Box<dyn Standby>> {
        Some(Box::new(LogStandby {
            queue: self.queue.clone(),
            names: self.names.clone(),
            path: self.path.clone(),
            line: String::new(),
        }))
    }
}

/// The log's writer queue, and whether the watchdog has taken it.
struct LogQueue {
    tx: Option<crossbeam::channel::Sender<LogCmd>>,
    taken_over: bool,
}

impl LogOutput {
    fn lock_queue(&self) -> std::sync::MutexGuard<'_, LogQueue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The watchdog's hold on a setpoint log: its lines go on through the
/// same writer, so the log shows the ease to rest.
struct LogStandby {
    queue: Arc<Mutex<LogQueue>>,
    names: Vec<String>,
    path: PathBuf,
    line: String,
}

impl Standby for LogStandby {
    fn take_over(&mut self) {
        self.queue
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .taken_over = true;
    }
    fn send(&mut self, t_ns: u64, pose: &SafePose) {
        format_log_line(&mut self.line, &self.names, t_ns, pose.pose());
        let q = self.queue.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(tx) = &q.tx {
            let _ = tx.try_send(LogCmd::Line(self.line.clone()));
        }
    }
    fn end(&mut self) {
        let q = self.queue.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(tx) = &q.tx {
            let (done, _) = crossbeam::channel::bounded(1);
            let _ = tx.try_send(LogCmd::Flush(done));
        }
    }
    fn name(&self) -> String {
        format!("log:{}", self.path.display())
    }
}

/// Setpoints to nowhere: behaviour scenarios (`skyshow test`), which need
/// the envelope's effect on the commanded pose but no figure.
pub struct Discard;

impl FigureOutput for Discard {
    fn send(&mut self, _t_ns: u64, _pose: &SafePose) -> Result<(), OutputError> {
        Ok(())
    }
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
    fn alive(&self) -> bool {
        true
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
    fn adopt(&mut self, figure: &Figure) {
        self.0.iter_mut().for_each(|o| o.adopt(figure));
    }
    fn standby(&mut self) -> Option<Box<dyn Standby>> {
        let holds: Vec<Box<dyn Standby>> = self
            .0
            .iter_mut()
            .filter(|o| o.alive())
            .filter_map(|o| o.standby())
            .collect();
        (!holds.is_empty()).then(|| Box::new(TeeStandby(holds)) as Box<dyn Standby>)
    }
}

/// Builds the backends named by `specs`; `sim` is the simulated figure's
/// backend, if a simulator runs, `patch` the DMX channels if a DMX output
/// is named. A log may not replace any of `protected` (the show's own
/// files); in `lockstep` it waits for its disk rather than fail.
pub fn build(
    specs: &[OutputSpec],
    figure: &Arc<Figure>,
    mut sim: Option<Box<dyn FigureOutput>>,
    patch: Option<&Patch>,
    protected: &[PathBuf],
    lockstep: bool,
) -> Result<Tee, OutputError> {
    let resolved = |p: &Path| -> PathBuf {
        let name = p.file_name().map(PathBuf::from).unwrap_or_default();
        let dir = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::canonicalize(dir)
            .unwrap_or_else(|_| dir.to_path_buf())
            .join(name)
    };
    let protected: Vec<PathBuf> = protected
        .iter()
        .map(|p| std::fs::canonicalize(p).unwrap_or_else(|_| resolved(p)))
        .collect();
    let mut outs: Vec<Box<dyn FigureOutput>> = Vec::new();
    for spec in specs {
        if let OutputSpec::Log(path) = spec {
            let target = std::fs::canonicalize(path).unwrap_or_else(|_| resolved(path));
            if protected.contains(&target) {
                return Err(OutputError::Protected(path.clone()));
            }
        }
        match spec {
            OutputSpec::Sim => outs.push(sim.take().ok_or(OutputError::SimGone)?),
            OutputSpec::Log(path) => outs.push(Box::new(
                LogOutput::create(path, figure)?.in_lockstep(lockstep),
            )),
            OutputSpec::Dmx(target) => {
                let patch = patch.ok_or_else(|| OutputError::NoPatch(target.spec()))?;
                outs.push(Box::new(DmxOutput::open(
                    target.clone(),
                    patch.clone(),
                    figure,
                )?))
            }
            OutputSpec::Ros2(target) => {
                let config =
                    crate::ros2::Ros2Config::from_env().map_err(|e| OutputError::Ros2 {
                        target: target.spec(),
                        message: e.to_string(),
                    })?;
                outs.push(Box::new(Ros2Output::open(target.clone(), &config, figure)?))
            }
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
        assert_eq!(
            parse_specs("artnet:10.0.0.20,sacn,sacn:10.0.0.21:6000,sacn:2,sacn:3@node-1").unwrap(),
            vec![
                OutputSpec::Dmx(DmxTarget::ArtNet {
                    host: "10.0.0.20".into(),
                    port: 6454
                }),
                OutputSpec::Dmx(DmxTarget::Sacn {
                    universe: None,
                    host: None,
                    port: 5568
                }),
                OutputSpec::Dmx(DmxTarget::Sacn {
                    universe: None,
                    host: Some("10.0.0.21".into()),
                    port: 6000
                }),
                OutputSpec::Dmx(DmxTarget::Sacn {
                    universe: Some(2),
                    host: None,
                    port: 5568
                }),
                OutputSpec::Dmx(DmxTarget::Sacn {
                    universe: Some(3),
                    host: Some("node-1".into()),
                    port: 5568
                }),
            ]
        );
        assert!(parse_specs("artnet:").is_err());
        assert!(parse_specs("sacn:0").is_err());
        assert!(parse_specs("sacn:64000").is_err());
        assert!(parse_specs("sacn:2@").is_err());
        assert!(parse_specs("sacn:x@host").is_err());
        assert!(parse_specs("artnet:host:99999").is_err());
        assert!(parse_specs("artnet:127.0.0.1:0").is_err());
        assert!(parse_specs("artnet:[::1").is_err());
        assert_eq!(
            parse_specs("sacn@127.0.0.1:15568").unwrap(),
            vec![OutputSpec::Dmx(DmxTarget::Sacn {
                universe: None,
                host: Some("127.0.0.1".into()),
                port: 15568
            })]
        );
        assert!(parse_specs("sacn@").is_err());
        assert!(parse_specs("sacnx").is_err());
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
