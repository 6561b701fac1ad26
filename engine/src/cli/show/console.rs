//! The console: the show's runtime as the loop's controller, printing
//! every transition, script line, error and reload as it happens and a
//! status line every few seconds, feeding the recorder and the view, and
//! saying when frames are unusable or only balls of other colours are in
//! view. Built by [`super::run_show`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use skyshow::lab::report::{HandOutcome, ThrowLog};
use skyshow::runtime::{Controller, TickInput, TickOutput};
use skyshow::show::reload::Reloader;
use skyshow::show::runtime::ShowRuntime;

/// The show plus the console: messages, status, reloads, the sim's truth.
pub(super) struct Console {
    pub(super) rt: ShowRuntime,
    pub(super) reloader: Option<Reloader>,
    pub(super) log: ThrowLog,
    /// The simulator's truth, for its verdict on each throw (a real camera
    /// has none).
    pub(super) truth: Option<skyshow::sim::driver::TruthQueue>,
    pub(super) caught: usize,
    pub(super) missed: usize,
    pub(super) done_throws: usize,
    pub(super) max_throws: Option<usize>,
    pub(super) status_s: f64,
    pub(super) next_status_s: f64,
    /// Set by a recorded take once its last frame is out.
    pub(super) source_finished: Option<Arc<AtomicBool>>,
    /// When the take was seen to end.
    pub(super) source_ended_s: Option<f64>,
    pub(super) now_s: f64,
    /// Frames the camera or the ball pipeline could not use, and when the
    /// last was reported (at most one line per [`FRAME_ERROR_EVERY_S`]).
    pub(super) frame_errors: u64,
    pub(super) frame_error_said_s: Option<f64>,
    /// Where the lines go, without ever holding up a tick.
    pub(super) term: crate::cli::console::Terminal,
    /// The take being recorded (and served live), if any.
    pub(super) recorder: Option<skyshow::record::Recorder>,
    /// Each simulated throw's number and whether it was caught.
    pub(super) verdicts: Vec<(usize, bool)>,
    /// When the running version of the show's files was loaded (0: at the
    /// start).
    pub(super) running_since_s: f64,
    /// Set while the files on disk do not load: since when, and the first
    /// line of what is wrong (the status line repeats it until fixed).
    pub(super) disk_broken: Option<(f64, String)>,
    /// The rehearsal view, if served.
    pub(super) view: Option<skyshow::view::View>,
    /// Which ball colours were seen when, for "no ball of the colours
    /// looked for".
    pub(super) colors_seen: ColorsSeen,
    /// Counts the accepted reloads.
    pub(super) version: u64,
    /// The show's telemetry over ROS 2, when the run uses ROS 2.
    pub(super) telemetry: Option<skyshow::ros2::telemetry::Telemetry>,
    /// Lines a ROS 2 source's thread found (its clock, its outages).
    pub(super) source_notes: Option<skyshow::camera::ros2::Notes>,
    /// Our UNIX time at the loop's time 0 (the telemetry's stamps; 0 until
    /// the first tick).
    pub(super) unix_at_zero_ns: u64,
}

/// The least time between two lines about unusable frames.
pub(super) const FRAME_ERROR_EVERY_S: f64 = 5.0;

/// How long a run goes on after a recorded take's last frame (its last
/// balls reach the show, the show reacts).
pub(super) const AFTER_TAKE_S: f64 = 1.0;

impl Console {
    pub(super) fn print(&mut self) {
        if let Some(p) = self.recorder.as_mut().and_then(|r| r.take_problem()) {
            self.term.line(format!("skyshow: warning: {p}"));
        }
        for m in std::mem::take(&mut self.rt.messages) {
            if let Some(r) = &self.recorder {
                r.log((m.t_s.max(0.0) * 1e9) as u64, &m.text);
            }
            if let Some(v) = &self.view {
                v.log(m.t_s, &m.text);
            }
            self.term.line(format!(
                "[{:8.2} s] {}",
                m.t_s,
                skyshow::diag::printable_lines(&m.text)
            ));
        }
    }
}

/// How long no ball of the colours looked for may go by, with balls of
/// other colours in view, before the console says so (and then at most
/// every [`WRONG_COLORS_EVERY_S`]).
pub(super) const WRONG_COLORS_AFTER_S: f64 = 5.0;
pub(super) const WRONG_COLORS_EVERY_S: f64 = 30.0;

/// When a ball of the colours looked for was last seen, when balls of
/// other colours were (and which), and when the console said so.
#[derive(Default)]
pub(super) struct ColorsSeen {
    pub(super) active_s: f64,
    pub(super) other: Option<(f64, Vec<String>)>,
    pub(super) said_s: Option<f64>,
}

impl Console {
    /// Says so when balls are in view but none of the colours the show
    /// looks for (a show written for another partner, a wrong `colors:`).
    pub(super) fn watch_colors(&mut self, input: &TickInput, now_s: f64) {
        let ColorsSeen {
            active_s,
            other,
            said_s,
        } = &mut self.colors_seen;
        for o in input.new {
            if !o.balls.is_empty() {
                *active_s = now_s;
            }
            if !o.other_colors.is_empty() {
                *other = Some((now_s, o.other_colors.clone()));
            }
        }
        let Some((other_s, others)) = other.as_ref() else {
            return;
        };
        if now_s - *active_s < WRONG_COLORS_AFTER_S
            || now_s - other_s > 2.0
            || said_s.is_some_and(|t| now_s - t < WRONG_COLORS_EVERY_S)
        {
            return;
        }
        *said_s = Some(now_s);
        let looking = self.rt.colors().join(", ");
        let text = format!(
            "perception: no {looking} ball seen for {:.0} s, but {} balls are in view: the show looks for {looking} (its `colors:`, or `color()` in its script); is it written for this partner?",
            now_s - *active_s,
            others.join(" and ")
        );
        self.rt
            .messages
            .push(skyshow::show::runtime::ShowMessage { t_s: now_s, text });
    }
}

impl Controller for Console {
    fn tick(&mut self, input: &TickInput) -> TickOutput {
        let now_s = input.t_ns as f64 * 1e-9;
        if let Some(r) = &mut self.reloader {
            for event in r.poll() {
                if let Some(rec) = &self.recorder {
                    match &event {
                        Ok(show) => rec.reload(input.t_ns, true, "show reloaded", &show.sources),
                        Err(text) => rec.reload(input.t_ns, false, text, &[]),
                    }
                }
                match &event {
                    Ok(_) => {
                        self.running_since_s = now_s;
                        self.disk_broken = None;
                        // The version the swap below brings (the page and
                        // the console's reload line show the same number).
                        self.version = self.rt.version + 1;
                    }
                    Err(text) => {
                        let first = text.lines().next().unwrap_or_default().to_string();
                        let since = self.disk_broken.as_ref().map_or(now_s, |b| b.0);
                        self.disk_broken = Some((since, first));
                    }
                }
                if let Some(v) = &self.view {
                    let disk = match (&event, &self.disk_broken) {
                        (Err(text), Some((since, _))) => Some(skyshow::view::DiskProblem {
                            broken_since_s: *since,
                            text: text.clone(),
                            diagnostics: Vec::new(),
                        }),
                        _ => None,
                    };
                    // Unlaid: the view's layout thread runs dot, not this
                    // one (the loop's).
                    let info = event
                        .as_ref()
                        .ok()
                        .map(|show| skyshow::view::ShowInfo::unlaid(show, self.version, now_s));
                    v.reload(
                        skyshow::view::ReloadMsg {
                            t_s: now_s,
                            accepted: event.is_ok(),
                            version: self.version,
                            running_since_s: self.running_since_s,
                            disk,
                        },
                        info,
                    );
                }
                match event {
                    Ok(show) => self.rt.swap(*show, now_s),
                    Err(text) => self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                        t_s: now_s,
                        text: format!(
                            "reload refused, the last good version keeps running:\n{text}"
                        ),
                    }),
                }
            }
        }
        self.now_s = now_s;
        self.watch_colors(input, now_s);
        for o in input.new {
            let Some(e) = &o.frame_error else { continue };
            self.frame_errors += 1;
            if self
                .frame_error_said_s
                .is_none_or(|t| now_s - t >= FRAME_ERROR_EVERY_S)
            {
                self.frame_error_said_s = Some(now_s);
                self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                    t_s: now_s,
                    text: format!(
                        "camera: the frame of {:.2} s is unusable, the show goes on without it: {e} ({} unusable so far)",
                        o.capture_ns as f64 * 1e-9,
                        self.frame_errors
                    ),
                });
            }
        }
        if let Some(truth) = &mut self.truth {
            for o in input.new {
                for t in truth.up_to(o.capture_ns + input.clock_start_ns) {
                    self.log.observe(&t.events, t.snapshot.t_ns as f64 * 1e-9);
                    if let Some(rec) = &self.recorder {
                        let t_ns = t.capture_ns.saturating_sub(input.clock_start_ns);
                        rec.truth(t_ns, t.to_json(t_ns));
                    }
                }
            }
        }
        if self.source_ended_s.is_none()
            && self
                .source_finished
                .as_ref()
                .is_some_and(|f| f.load(Ordering::Relaxed))
        {
            self.source_ended_s = Some(now_s);
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: "the recording has ended".to_string(),
            });
        }
        // The figure's throws back are not reported here.
        self.log.throw_backs.clear();
        for r in self.log.take_done() {
            self.done_throws += 1;
            self.verdicts.push((r.throw, r.hand == HandOutcome::Held));
            let verdict = if r.hand == HandOutcome::Held {
                self.caught += 1;
                "caught"
            } else {
                self.missed += 1;
                "missed"
            };
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: format!("sim: throw {} {verdict} ({:?})", r.throw, r.hand),
            });
        }
        let out = self.rt.tick(input);
        let history = std::mem::take(&mut self.rt.history);
        if let Some(rec) = &mut self.recorder {
            for t in &history {
                rec.transition(input.t_ns, t);
            }
            rec.tick(input, &self.rt.view(), &out.pose);
        }
        if let Some(v) = &mut self.view {
            for t in &history {
                v.transition(t);
            }
            v.tick(
                input,
                &self.rt.view(),
                &out.pose,
                self.rt.explained.take(),
                self.rt.var_texts(),
            );
        }
        if let Some(tm) = &mut self.telemetry {
            if self.unix_at_zero_ns == 0 {
                // The loop's time 0 on our clock, from its first tick.
                self.unix_at_zero_ns =
                    skyshow::ros2::stamps::unix_now_ns().saturating_sub(input.t_ns);
            }
            publish_telemetry(
                tm,
                self.unix_at_zero_ns,
                input.t_ns,
                &history,
                self.rt.view(),
            );
        }
        if let Some(notes) = &self.source_notes {
            let lines = std::mem::take(&mut *notes.lock().unwrap_or_else(|e| e.into_inner()));
            for text in lines {
                self.rt
                    .messages
                    .push(skyshow::show::runtime::ShowMessage { t_s: now_s, text });
            }
        }
        if self.status_s > 0.0 && now_s >= self.next_status_s {
            self.next_status_s = now_s + self.status_s;
            let last = self
                .rt
                .last_transition
                .as_ref()
                .map(|t| format!("{} -> {} ({}) at {:.1} s", t.from, t.to, t.why, t.t_s))
                .unwrap_or_default();
            let files = match &self.disk_broken {
                Some((since, first)) => format!(
                    "; the files on disk are broken since {since:.1} s ({first}), the version loaded at {:.1} s runs",
                    self.running_since_s
                ),
                None => String::new(),
            };
            self.rt.messages.push(skyshow::show::runtime::ShowMessage {
                t_s: now_s,
                text: format!(
                    "status: state {}, last {last}; throws {}, caught {}, missed {}, script errors {}{files}",
                    self.rt.state(),
                    self.done_throws,
                    self.caught,
                    self.missed,
                    self.rt.script_errors
                ),
            });
        }
        self.print();
        out
    }

    fn done(&self) -> bool {
        self.max_throws.is_some_and(|n| self.done_throws >= n)
            || self
                .source_ended_s
                .is_some_and(|t| self.now_s - t >= AFTER_TAKE_S)
    }
}

/// One tick of the show's telemetry, and its transitions, to ROS 2.
fn publish_telemetry(
    tm: &mut skyshow::ros2::telemetry::Telemetry,
    unix_at_zero_ns: u64,
    t_ns: u64,
    history: &[skyshow::show::runtime::LastTransition],
    view: skyshow::show::runtime::ShowView,
) {
    let unix_ns = unix_at_zero_ns.saturating_add(t_ns);
    for t in history {
        tm.transition(
            unix_ns,
            format!("{} -> {} ({}) at {:.2} s", t.from, t.to, t.why, t.t_s),
        );
    }
    let catch = view.catch.and_then(|c| {
        (c.t_catch_s.is_finite() && c.t_catch_s >= 0.0).then(|| {
            (
                unix_at_zero_ns.saturating_add((c.t_catch_s * 1e9) as u64),
                nalgebra::Vector3::new(c.x_m, c.y_m, view.plane_z_m),
            )
        })
    });
    tm.tick(skyshow::ros2::telemetry::Sample::Tick {
        unix_ns,
        ball_m: view.ball_m,
        catch,
        hand_target_m: view.hand_target_m,
        state: view.state,
    });
}
