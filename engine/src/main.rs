//! The `skyshow` command: parse the arguments, run, map errors to exit codes.

mod cli;

fn main() {
    // A file-size limit (`ulimit -f`) makes a write fail like a full disk
    // (EFBIG) instead of killing the process, figure and all: the take or
    // the log that hit it stops, the run goes on.
    // SAFETY: setting a signal's disposition to "ignore" at start-up, before
    // any other thread exists.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    std::process::exit(match cli::run() {
        Ok(0) if cli::output_lost() => {
            use std::io::Write as _;
            let _ = writeln!(
                std::io::stderr().lock(),
                "skyshow: error: the output could not be written (a full disk?)"
            );
            1
        }
        Ok(code) => code,
        Err(err) => {
            use std::io::Write as _;
            // Never panic on a closed stderr.
            // Nothing from a file or the network drives the terminal.
            let _ = writeln!(
                std::io::stderr().lock(),
                "skyshow: error: {}",
                skyshow::diag::printable_lines(&format!("{err:#}"))
            );
            2
        }
    });
}
