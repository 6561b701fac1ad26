//! `skyshow urdf`: the figure file as a URDF (`figure::urdf`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use skyshow::figure::Figure;

#[derive(Debug, Args)]
pub struct UrdfArgs {
    /// The figure file.
    #[arg(default_value = "shows/figures/sky.yaml")]
    pub figure: PathBuf,
    /// Write it here (default: standard output).
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
}

pub fn run(a: UrdfArgs) -> anyhow::Result<i32> {
    let figure = Figure::load(&a.figure)?;
    let text = skyshow::figure::urdf::urdf(&figure);
    match &a.out {
        Some(path) => {
            std::fs::write(path, &text)
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
            errln!(
                "skyshow urdf: {} ({} joints) written to {}",
                figure.name,
                figure.joints.len(),
                path.display()
            );
        }
        None => {
            let stdout = std::io::stdout();
            super::note_write(stdout.lock().write_all(text.as_bytes()));
        }
    }
    Ok(0)
}
