//! The `skyshow` command: parse the arguments, run, map errors to exit codes.

mod cli;

fn main() {
    std::process::exit(match cli::run() {
        Ok(code) => code,
        Err(err) => {
            use std::io::Write as _;
            // Never panic on a closed stderr.
            let _ = writeln!(std::io::stderr().lock(), "skyshow: error: {err:#}");
            2
        }
    });
}
