//! The `skyshow` command: parse the arguments, run, map errors to exit codes.

mod cli;

fn main() {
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
            let _ = writeln!(std::io::stderr().lock(), "skyshow: error: {err:#}");
            2
        }
    });
}
