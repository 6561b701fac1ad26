//! The show commands that do not run a show: `check` (validate shows and
//! everything they use, printing `file:line:col: error: ...`), `graph`
//! (the state graph for Graphviz or Mermaid) and `test` (a show's
//! scenarios).

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use skyshow::show::Show;

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Show files.
    #[arg(required = true)]
    pub shows: Vec<PathBuf>,
}

pub fn check(a: CheckArgs) -> anyhow::Result<i32> {
    let mut failed = false;
    for path in &a.shows {
        match Show::load(path) {
            Ok(s) => {
                if !s.warnings.is_empty() {
                    outln!("{}", s.warnings);
                }
                outln!(
                    "{}: ok: show `{}`, {} states, {} animations{}",
                    path.display(),
                    s.name,
                    s.states.len(),
                    s.clips.len(),
                    match s.warnings.0.len() {
                        0 => String::new(),
                        n => format!(", {n} warning{}", if n == 1 { "" } else { "s" }),
                    }
                )
            }
            Err(d) => {
                outln!("{d}");
                failed = true;
            }
        }
    }
    Ok(i32::from(failed))
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum GraphFormat {
    Dot,
    Mermaid,
    /// The graph as the rehearsal view draws it (laid out by Graphviz's
    /// dot, or by the built-in layout when dot is not usable), as a
    /// standalone SVG file.
    Svg,
}

#[derive(Debug, Args)]
pub struct GraphArgs {
    pub show: PathBuf,
    #[arg(long, default_value = "dot")]
    pub format: GraphFormat,
    /// With `--format svg`: these groups (comma-separated) drawn folded,
    /// each as one node, as the rehearsal view draws them.
    #[arg(long, value_delimiter = ',')]
    pub fold: Vec<String>,
}

pub fn graph(a: GraphArgs) -> anyhow::Result<i32> {
    match Show::load(&a.show) {
        Ok(s) => {
            let text = match a.format {
                GraphFormat::Dot => s.to_dot(),
                GraphFormat::Mermaid => s.to_mermaid(),
                GraphFormat::Svg => {
                    if let Some(g) = a.fold.iter().find(|g| !s.groups.contains_key(*g)) {
                        errln!(
                            "skyshow graph: --fold {g}: {} has no group `{g}`{}",
                            a.show.display(),
                            skyshow::diag::did_you_mean(g, s.groups.keys())
                        );
                        return Ok(2);
                    }
                    let graph = skyshow::show::layout::Graph::of(&s);
                    let layout = graph.folded(a.fold.iter().map(String::as_str)).layout();
                    if let Some(note) = &layout.note {
                        errln!("skyshow graph: {}: {note}", a.show.display());
                    }
                    layout.to_svg()
                }
            };
            out!("{text}");
            Ok(0)
        }
        Err(d) => {
            errln!("{d}");
            Ok(1)
        }
    }
}

#[derive(Debug, Args)]
pub struct TestArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

pub fn test(a: TestArgs) -> anyhow::Result<i32> {
    let mut failed = false;
    for path in &a.scenarios {
        match skyshow::lab::scenario::run(path) {
            Ok(o) if o.failures.is_empty() => {
                outln!("{}: ok: {} checks", path.display(), o.checks)
            }
            Ok(o) => {
                outln!("{}", o.failures);
                outln!(
                    "{}: FAILED: {} of {} checks",
                    path.display(),
                    o.failures.len(),
                    o.checks
                );
                failed = true;
            }
            Err(d) => {
                outln!("{d}");
                failed = true;
            }
        }
    }
    Ok(i32::from(failed))
}
