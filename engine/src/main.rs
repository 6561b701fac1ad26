//! The `skyshow` command: parse the arguments, run, map errors to exit codes.

mod cli;

fn main() {
    std::process::exit(match cli::run() {
        Ok(code) => code,
        Err(err) => {
            eprintln!("skyshow: error: {err:#}");
            2
        }
    });
}
