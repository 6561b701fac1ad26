//! The command line: one subcommand per job, each in its own file.
//!
//! Flags are parsed by clap into the structs here, then each command turns
//! them into ready library objects and runs. Errors are `anyhow` here and
//! typed in the library.
//!
//! Everything printed goes through [`outln!`] and [`errln!`], which never
//! panic: a closed pipe (`skyshow check ... | head -1`) or a terminal that
//! went away loses the text, not the run (`println!` would panic).

/// `println!` that never panics: a closed pipe loses the text quietly,
/// any other failure (a full disk) is remembered for the exit code.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        $crate::cli::note_write(writeln!(std::io::stdout().lock(), $($arg)*));
    }};
}

/// `print!`, as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut o = std::io::stdout().lock();
        $crate::cli::note_write(write!(o, $($arg)*).and_then(|_| o.flush()));
    }};
}

/// `eprintln!` that ignores a closed stderr.
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

mod args;
mod calibrate;
mod console;
mod experiment;
mod openni2;
mod outputs;
mod perception;
mod predict;
mod record;
mod replay;
mod schema;
mod show;
mod sim;
mod urdf;

use clap::{Parser, Subcommand};

/// skyshow: an animatronic figure that plays catch and juggles with people.
#[derive(Debug, Parser)]
#[command(name = "skyshow", version, about)]
pub struct Args {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a show against the simulated figure (real time; `--fast` for as
    /// fast as the CPU allows). The show's files reload when edited.
    Run(show::RunArgs),
    /// Check shows, their animations and scripts without running them.
    Check(show::CheckArgs),
    /// Print a show's state graph (Graphviz dot or Mermaid).
    Graph(show::GraphArgs),
    /// Run behaviour scenarios (timed events and expected states) against
    /// their shows, without the figure.
    Test(show::TestArgs),
    /// Run the simulated world (a thrower and the figure holding its ready
    /// pose) and print one JSON line per throw.
    Sim(sim::SimArgs),
    /// Write a recorded RGB-D sequence from the simulator, with ground truth.
    RecordSim(perception::RecordArgs),
    /// Find the balls (and the guest's head) in a recorded sequence: one
    /// JSON line per frame.
    Perceive(perception::PerceiveArgs),
    /// Predict where and when each throw crosses the catching plane, from a
    /// CSV of measurements: one JSON line per row.
    Predict(predict::PredictArgs),
    /// Calibrate the data-driven IK on the simulated figure: a calibration
    /// file, error maps, and the catching plane with the most coverage.
    Calibrate(calibrate::CalibrateArgs),
    /// Measurements behind docs/BENCHMARKS.md.
    Experiment(experiment::ExperimentArgs),
    /// Print the JSON schema of a file format (for editors).
    Schema(schema::SchemaArgs),
    /// Replay a take against its own show or an edited one: the decision
    /// trace, and where it first differs from the take.
    Replay(replay::ReplayArgs),
    /// Write a `.oni` recording (OpenNI2) as a recorded sequence folder.
    Convert(openni2::ConvertArgs),
    /// Write the figure as a URDF (for RViz and robot_state_publisher with
    /// `--output ros2`; docs/ROS2.md).
    Urdf(urdf::UrdfArgs),
    /// The OpenNI2 reader process skyshow starts for itself.
    #[command(hide = true)]
    Openni2Reader(openni2::ReaderArgs),
}

/// Set when writing the command's output failed otherwise than by a
/// closed pipe: the command then exits 1 (its output is lost).
static OUTPUT_LOST: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Remembers a failed write of the command's output.
pub fn note_write(r: std::io::Result<()>) {
    if let Err(e) = r
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        OUTPUT_LOST.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// True if some of the command's output could not be written.
pub fn output_lost() -> bool {
    OUTPUT_LOST.load(std::sync::atomic::Ordering::Relaxed)
}

/// A run's exit code: 0 when it ended as asked (its end, Ctrl-C, a signal),
/// 1 when it ended because something failed (an output, the sensors, the
/// engine) or the figure did not reach rest. Failures are printed here.
fn exit_code(report: &skyshow::runtime::RunReport) -> i32 {
    use skyshow::runtime::StopReason;
    for e in &report.output_errors {
        errln!("skyshow: error: output: {e}");
    }
    if !report.output_errors.is_empty() {
        return 1;
    }
    match &report.estop {
        Some(e) if !e.reached_rest => 1,
        Some(e) => i32::from(!matches!(
            e.reason,
            StopReason::Requested
                | StopReason::Signal(_)
                | StopReason::Remote
                | StopReason::Finished
                | StopReason::OutOfTicks
        )),
        None => i32::from(!report.output_errors.is_empty()),
    }
}

/// The watchdog as the command line runs it: what it does goes to stderr
/// as it happens; a loop still stuck 2 s after the watchdog eased the
/// figure to rest ends the process with exit code 3 (a stuck thread cannot
/// be stopped otherwise; the take holds everything to its last second).
fn watchdog() -> skyshow::runtime::WatchdogConfig {
    use std::sync::Arc;
    skyshow::runtime::WatchdogConfig {
        notify: Some(Arc::new(|text: &str| errln!("skyshow: {text}"))),
        on_hung: Some((
            std::time::Duration::from_secs(2),
            Arc::new(|| {
                errln!(
                    "skyshow: error: the loop is still stuck 2 s after the watchdog eased the figure to rest: exiting (code 3); this is an engine defect, please report it"
                );
                std::process::exit(3)
            }),
        )),
        ..Default::default()
    }
}

/// Real-time scheduling for a run's loop, which runs on this thread: asked
/// for unless the run is in simulated time (`--fast`) or `off`.
fn realtime(fast: bool, off: bool) -> Option<skyshow::runtime::realtime::Realtime> {
    (!fast && !off).then(skyshow::runtime::realtime::request)
}

/// Runs the command line; the value is the exit code.
pub fn run() -> anyhow::Result<i32> {
    let args = Args::parse();
    match args.command {
        Command::Sim(a) => sim::run(a),
        Command::Run(a) => show::run(a),
        Command::Check(a) => show::check(a),
        Command::Graph(a) => show::graph(a),
        Command::Test(a) => show::test(a),
        Command::Schema(a) => schema::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Experiment(a) => experiment::run(a),
        Command::RecordSim(a) => perception::record(a),
        Command::Perceive(a) => perception::perceive(a),
        Command::Predict(a) => predict::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Convert(a) => openni2::convert(a),
        Command::Urdf(a) => urdf::run(a),
        Command::Openni2Reader(a) => openni2::reader(a),
    }
}
