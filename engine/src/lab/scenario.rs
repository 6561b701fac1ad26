//! Behaviour tests a show designer can write without the figure.
//!
//! A scenario file (YAML) names a show and lists timed steps: inject a throw
//! (its predicted catch time and point), raise an engine event, or expect
//! the show to be in a state. [`run`] plays the show through the engine's
//! one loop (`runtime::drive`) on a simulated clock, with those inputs
//! instead of a camera (the poses still go through the safety envelope, to
//! no output) and reports each failed expectation at its line in the
//! scenario file.
//!
//! ```yaml
//! show: ../catch.yaml
//! steps:
//!   - {at_s: 0.5, expect: wait}
//!   - {at_s: 1.0, throw: {catch_in_s: 0.5, x_m: 0.45, y_m: 0.28}}
//!   - {at_s: 1.1, expect: catch}
//!   - {at_s: 1.7, event: ball_below_plane}
//!   - {at_s: 2.0, expect: missed}
//! ```

use std::path::Path;
use std::sync::Arc;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::diag::{Diagnostic, Diagnostics, YamlLocator};
use crate::runtime::{Controller, TickInput};
use crate::yaml_path;

use crate::show::Show;
use crate::show::runtime::ShowRuntime;

/// A scenario's size caps: steps, and the latest a step may be (an hour
/// of show time takes about a second to run).
pub const MAX_STEPS: usize = 10_000;
pub const MAX_AT_S: f64 = 3600.0;

/// A scenario file.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// The show, relative to the scenario.
    pub show: String,
    #[serde(default = "one")]
    pub seed: u64,
    pub steps: Vec<Step>,
}

fn one() -> u64 {
    1
}

/// A predicted throw.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ThrowStep {
    /// Seconds from the step to the predicted catch.
    pub catch_in_s: f64,
    pub x_m: f64,
    pub y_m: f64,
}

/// One timed step: exactly one of `throw`, `event`, `expect`.
#[derive(Debug, Clone, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Step {
    pub at_s: f64,
    pub throw: Option<ThrowStep>,
    pub event: Option<String>,
    /// The state the show must be in at `at_s`.
    pub expect: Option<String>,
}

/// How a scenario went.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub checks: usize,
    pub failures: Diagnostics,
}

/// Loads and runs the scenario at `path`.
pub fn run(path: &Path) -> Result<Outcome, Diagnostics> {
    let text = crate::diag::read_text(path, crate::diag::caps::YAML_BYTES).map_err(|e| {
        Diagnostics(vec![Diagnostic::file_error(
            path,
            format!("cannot read scenario: {e}"),
        )])
    })?;
    let file: ScenarioFile = crate::diag::parse_yaml(path, &text)?;
    let loc = YamlLocator::new(path, &text);
    let mut c = crate::diag::Checks::new(&loc);
    c.count(yaml_path!["steps"], file.steps.len(), MAX_STEPS, "steps");
    for (i, s) in file.steps.iter().enumerate().take(MAX_STEPS) {
        c.range(yaml_path!["steps", i, "at_s"], s.at_s, 0.0, MAX_AT_S, "s");
        if let Some(th) = s.throw {
            c.positive(
                yaml_path!["steps", i, "throw", "catch_in_s"],
                th.catch_in_s,
                10.0,
                "s",
            );
            c.range(
                yaml_path!["steps", i, "throw", "x_m"],
                th.x_m,
                -5.0,
                5.0,
                "m",
            );
            c.range(
                yaml_path!["steps", i, "throw", "y_m"],
                th.y_m,
                -5.0,
                5.0,
                "m",
            );
        }
    }
    if !c.diags.is_empty() {
        return Err(c.diags);
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let show_path = dir.join(&file.show);
    if !show_path.is_file() {
        // A show that is not there is the scenario's mistake, at its key.
        c.diags.push(c.loc.error(
            yaml_path!["show"],
            format!(
                "the show {} is not a file (`show:` is read from the scenario's folder)",
                crate::diag::quote_path(&show_path)
            ),
        ));
        return Err(c.diags);
    }
    let show = Show::load(&show_path)?;
    let mut d = Diagnostics::default();
    let mut last = -1.0;
    for (i, s) in file.steps.iter().enumerate() {
        let n = usize::from(s.throw.is_some())
            + usize::from(s.event.is_some())
            + usize::from(s.expect.is_some());
        if n != 1 {
            d.push(loc.error(
                yaml_path!["steps", i],
                "a step has exactly one of `throw`, `event`, `expect`",
            ));
        }
        if !(s.at_s >= last && s.at_s.is_finite()) {
            d.push(loc.error(
                yaml_path!["steps", i, "at_s"],
                format!("steps must be in time order (at_s {})", s.at_s),
            ));
        }
        last = s.at_s;
        if let Some(st) = &s.expect
            && !show.states.contains_key(st)
        {
            d.push(loc.error(
                yaml_path!["steps", i, "expect"],
                format!("the show has no state `{st}`"),
            ));
        }
    }
    if !d.is_empty() {
        return Err(d);
    }
    let figure = show.figure.clone();
    let rate = figure.control_rate_hz.round().max(1.0) as u64;
    let end_s = file.steps.last().map_or(0.0, |s| s.at_s);
    let mut play = Playback {
        rt: ShowRuntime::new(show, file.seed),
        steps: &file.steps,
        loc: &loc,
        next: 0,
        end_s,
        finished: false,
        checks: 0,
        failures: Diagnostics::default(),
    };
    // The loop every run goes through, on a simulated clock, with no
    // camera and the setpoints discarded after the envelope.
    let report = crate::runtime::drive(
        &mut crate::runtime::NoSensors,
        Arc::new(crate::clock::SimClock::new()),
        &figure,
        &mut play,
        &mut crate::output::Discard,
        crate::runtime::StopFlag::new(),
        crate::runtime::LoopConfig {
            // Every step's tick and one more, then the show is done.
            max_ticks: Some((end_s * rate as f64).ceil() as u64 + 2),
            ..crate::runtime::LoopConfig::default()
        },
    );
    let mut failures = play.failures;
    match report {
        Ok(r) => {
            if let Some(e) = r.estop.filter(|e| {
                !matches!(
                    e.reason,
                    crate::runtime::StopReason::Finished | crate::runtime::StopReason::OutOfTicks
                )
            }) {
                failures.push(loc.error(yaml_path!["show"], format!("the run stopped: {e}")));
            }
        }
        Err(e) => failures.push(loc.error(yaml_path!["show"], format!("the run failed: {e}"))),
    }
    Ok(Outcome {
        checks: play.checks,
        failures,
    })
}

/// The show, fed the scenario's steps instead of a camera.
struct Playback<'a> {
    rt: ShowRuntime,
    steps: &'a [Step],
    loc: &'a YamlLocator<'a>,
    next: usize,
    end_s: f64,
    finished: bool,
    checks: usize,
    failures: Diagnostics,
}

impl Playback<'_> {
    /// The steps due by `t_s`, in order: they act before the tick.
    fn steps_due(&mut self, t_s: f64) {
        let rt = &mut self.rt;
        while self.next < self.steps.len() && self.steps[self.next].at_s <= t_s + 1e-9 {
            let s = &self.steps[self.next];
            if let Some(th) = s.throw {
                rt.inject_throw(s.at_s + th.catch_in_s, th.x_m, th.y_m);
            }
            if let Some(e) = &s.event
                && let Err(msg) = rt.inject_event(e)
            {
                self.failures
                    .push(self.loc.error(yaml_path!["steps", self.next, "event"], msg));
            }
            if let Some(want) = &s.expect {
                self.checks += 1;
                if rt.state() != want {
                    let last = rt
                        .last_transition
                        .as_ref()
                        .map(|t| {
                            format!(
                                "; last transition {} -> {} ({}) at {:.2} s",
                                t.from, t.to, t.why, t.t_s
                            )
                        })
                        .unwrap_or_default();
                    self.failures.push(self.loc.error(
                        yaml_path!["steps", self.next, "expect"],
                        format!(
                            "at {:.2} s the show should be in `{want}` but is in `{}`{last}",
                            s.at_s,
                            rt.state()
                        ),
                    ));
                }
            }
            self.next += 1;
        }
    }
}

impl Controller for Playback<'_> {
    fn tick(&mut self, input: &TickInput) -> crate::runtime::TickOutput {
        let t_s = input.t_ns as f64 * 1e-9;
        self.steps_due(t_s);
        if t_s > self.end_s + 1e-9 {
            // Past the last step: hold still while the loop ends the run.
            self.finished = true;
            return input.commanded.pose().clone().into();
        }
        let errors_before = self.rt.script_errors;
        let out = self.rt.tick(input);
        // A script that fails fails the scenario, with the script's place.
        if self.rt.script_errors > errors_before {
            for m in self
                .rt
                .messages
                .iter()
                .filter(|m| m.text.contains(": error: "))
            {
                self.failures.push(self.loc.error(
                    yaml_path!["show"],
                    format!("at {:.2} s the show's script failed: {}", t_s, m.text),
                ));
            }
        }
        self.rt.messages.clear();
        out
    }

    fn done(&self) -> bool {
        self.finished
    }
}
