//! The behaviour engine: show validation with exact messages, scripts that
//! fail or run away, hot reload under three editors' save styles, and the
//! catch show end to end.

use std::time::Duration;

use skyshow::show::Show;
use skyshow::show::reload::Reloader;

use crate::util::{Sandbox, repo};

/// The diagnostics of loading the sandbox's show after `edit`.
fn errors_after(rel: &str, from: &str, to: &str) -> (String, Sandbox) {
    let s = Sandbox::new();
    s.edit(rel, from, to);
    let err = match Show::load(&s.show()) {
        Ok(_) => panic!("the edit `{to}` should not load"),
        Err(d) => d.to_string(),
    };
    (err, s)
}

fn line_of(s: &Sandbox, rel: &str, needle: &str) -> usize {
    std::fs::read_to_string(s.path(rel))
        .unwrap()
        .lines()
        .position(|l| l.contains(needle))
        .unwrap()
        + 1
}

#[test]
fn the_shipped_show_loads() {
    let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
    assert_eq!(show.initial, "wait");
    assert!(show.states.len() >= 8);
    assert!(
        show.to_dot()
            .contains("\"wait\" -> \"catch\" [label=\"ball_incoming\", ltail=\"cluster_ready\"]")
    );
    assert!(
        show.to_mermaid()
            .contains("settle --> missed: after 0.25 s [ball_below_plane()]")
    );
}

#[test]
fn a_transition_to_an_unknown_state() {
    let (e, s) = errors_after(
        "shows/catch.yaml",
        "{event: animation_done, to: throw}",
        "{event: animation_done, to: thorw}",
    );
    let line = line_of(&s, "shows/catch.yaml", "to: thorw");
    let file = s.show();
    assert!(e.contains(&format!("{}:{line}:", file.display())), "{e}");
    assert!(
        e.contains("error: transition to an unknown state `thorw`"),
        "{e}"
    );
    // The cause only: `throw` and `back` behind it are unreachable, but
    // that is its effect, not said while the cause stands.
    assert!(!e.contains("unreachable"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn an_unknown_event() {
    let (e, s) = errors_after(
        "shows/catch.yaml",
        "{event: ball_incoming, to: catch}",
        "{event: ball_coming, to: catch}",
    );
    let line = line_of(&s, "shows/catch.yaml", "ball_coming");
    assert!(e.contains(&format!("catch.yaml:{line}:")), "{e}");
    assert!(
        e.contains("unknown event `ball_coming` (known: ball_incoming, catch_time"),
        "{e}"
    );
}

#[test]
fn an_unknown_animation_and_an_unknown_joint() {
    let (e, _) = errors_after(
        "shows/catch.yaml",
        "play_one_of: [shrug, head_shake, look_down]",
        "play_one_of: [shrug, head_shake, look_dwn]",
    );
    assert!(
        e.contains("state `missed` plays an unknown animation `look_dwn` (not in `animations`)"),
        "{e}"
    );
    let (e, s) = errors_after("animations/shrug.yaml", "  r_shrug:", "  r_shrugg:");
    let line = line_of(&s, "animations/shrug.yaml", "r_shrugg");
    assert!(
        e.contains(&format!(
            "shrug.yaml:{line}:3: error: animation `shrug` moves an unknown joint `r_shrugg`"
        )),
        "{e}"
    );
}

#[test]
fn a_script_that_does_not_compile() {
    let (e, s) = errors_after(
        "shows/catch.rhai",
        "fn on_throw() {",
        "fn on_throw() { let x = ;",
    );
    let line = line_of(&s, "shows/catch.rhai", "let x = ;");
    assert!(e.contains(&format!("catch.rhai:{line}:")), "{e}");
    assert!(e.contains("error:"), "{e}");
    let (e, _) = errors_after("shows/catch.yaml", "enter: on_throw", "enter: on_thorw");
    assert!(e.contains("state `throw`: the script"), "{e}");
    assert!(e.contains("has no function `on_thorw()`"), "{e}");
}

#[test]
fn a_variant_changes_parameters_and_names_the_ones_it_does_not_know() {
    let catch = repo().join("shows/catch.yaml");
    let paper = Show::load_variant(&catch, Some("paper")).unwrap();
    let lead = |s: &Show| {
        s.params
            .iter()
            .find(|(n, _)| n == "finger_lead_s")
            .map(|p| p.1)
            .unwrap()
    };
    assert_eq!(lead(&paper), 0.0);
    assert!(lead(&Show::load(&catch).unwrap()) > 0.0);
    assert_eq!(paper.ik, skyshow::ik::IkKind::Linear);
    assert_eq!(paper.variant.as_deref(), Some("paper"));

    let err = match Show::load_variant(&catch, Some("nope")) {
        Err(d) => d.to_string(),
        Ok(_) => panic!("an unknown variant loads"),
    };
    assert!(err.contains("no variant `nope` (it has: paper)"), "{err}");

    let (e, s) = errors_after(
        "shows/catch.yaml",
        "      finger_lead_s: 0.0",
        "      finger_led_s: 0.0",
    );
    let line = line_of(&s, "shows/catch.yaml", "finger_led_s: 0.0");
    assert!(e.contains(&format!("catch.yaml:{line}:")), "{e}");
    assert!(
        e.contains("sets `finger_led_s`, which is not in the show's params"),
        "{e}"
    );
}

#[test]
fn parameters_need_units_and_sane_ranges() {
    let (e, s) = errors_after("shows/catch.yaml", "  settle_s: 0.25", "  settle: 0.25");
    let line = line_of(&s, "shows/catch.yaml", "  settle: 0.25");
    assert!(
        e.contains(&format!(
            "catch.yaml:{line}:3: error: parameter `settle` has no unit in its name"
        )),
        "{e}"
    );
    let (e, _) = errors_after("shows/catch.yaml", "  settle_s: 0.25", "  settle_s: -0.25");
    assert!(
        e.contains("parameter `settle_s` (_s) must be from 0 to 3600, got -0.25"),
        "{e}"
    );
}

#[test]
fn a_guard_that_does_not_parse_points_into_the_expression() {
    let (e, s) = errors_after(
        "shows/catch.yaml",
        "guard: \"ball_below_plane()\"",
        "guard: \"ball_below_plane(\"",
    );
    let line = line_of(&s, "shows/catch.yaml", "ball_below_plane(\"");
    assert!(e.contains(&format!("catch.yaml:{line}:")), "{e}");
    assert!(e.contains("guard `ball_below_plane(`"), "{e}");
}

#[test]
fn yaml_syntax_errors_have_positions() {
    let (e, _) = errors_after("shows/catch.yaml", "initial: wait", "initial: [wait");
    assert!(e.contains("catch.yaml:"), "{e}");
    assert!(e.contains("error:"), "{e}");
}

#[test]
fn the_check_command_prints_compiler_style_lines_and_exits_1() {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "{event: ball_incoming, to: catch}",
        "{event: ball_incoming, to: catsh}",
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("check")
        .arg(s.show())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8(out.stdout).unwrap();
    let first = text.lines().next().unwrap();
    assert!(
        first.starts_with(&format!("{}:", s.show().display())) && first.contains(": error: "),
        "{first}"
    );
    let ok = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("check")
        .arg(repo().join("shows/catch.yaml"))
        .output()
        .unwrap();
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
}

mod runtime {
    use super::*;
    use skyshow::lab::rig::{Sensing, run_in_sim};
    use skyshow::show::runtime::ShowRuntime;
    use skyshow::sim::WorldConfig;
    use skyshow::sim::thrower::Profile;

    fn run(show: Show, throws: usize, ticks: u64) -> ShowRuntime {
        let figure = show.figure.clone();
        let mut rt = ShowRuntime::new(show, 1);
        let mut config = WorldConfig::new(&figure, 2, Profile::Novice);
        config.max_throws = Some(throws);
        config.plane_z_m = rt.show.calibration.plane_z_m;
        let sensing = Sensing::camera(
            &repo().join("shows/perception.yaml"),
            crate::util::camera(),
            vec!["red".into()],
        )
        .unwrap();
        run_in_sim(
            &figure,
            config,
            sensing,
            &mut rt,
            ticks,
            None,
            skyshow::runtime::StopFlag::new(),
        )
        .unwrap();
        rt
    }

    #[test]
    fn the_catch_show_plays_the_papers_state_machine() {
        let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
        let rt = run(show, 3, 30 * 16);
        let text: Vec<String> = rt.messages.iter().map(|m| m.text.clone()).collect();
        for step in [
            "wait -> catch (ball_incoming)",
            "catch -> settle",
            "to_throw -> throw (animation_done)",
            "back -> wait (animation_done)",
        ] {
            assert!(
                text.iter().any(|t| t.contains(step)),
                "no `{step}` in {text:#?}"
            );
        }
        assert_eq!(rt.script_errors, 0);
    }

    /// The show, and the simulator's truth about the figure's throws.
    struct Logged {
        rt: ShowRuntime,
        log: skyshow::lab::report::ThrowLog,
        truth: skyshow::sim::driver::TruthQueue,
    }

    impl skyshow::runtime::Controller for Logged {
        fn tick(&mut self, input: &skyshow::runtime::TickInput) -> skyshow::runtime::TickOutput {
            for o in input.new {
                for t in self.truth.up_to(o.capture_ns) {
                    self.log.observe(&t.events, t.snapshot.t_ns as f64 * 1e-9);
                }
            }
            self.rt.tick(input)
        }
    }

    #[test]
    fn the_figure_throws_caught_balls_back_to_the_guest() {
        let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
        let figure = show.figure.clone();
        let mut config = WorldConfig::new(&figure, 2, Profile::Novice);
        config.max_throws = Some(3);
        config.plane_z_m = show.calibration.plane_z_m;
        let (tap, truth) = crossbeam::channel::unbounded();
        let mut c = Logged {
            log: skyshow::lab::report::ThrowLog::new(config.plane_z_m),
            rt: ShowRuntime::new(show, 1),
            truth: skyshow::sim::driver::TruthQueue::new(truth),
        };
        let sensing = Sensing::camera(
            &repo().join("shows/perception.yaml"),
            crate::util::camera(),
            vec!["red".into()],
        )
        .unwrap();
        skyshow::lab::rig::run_tapped(
            &figure,
            config,
            sensing,
            skyshow::lab::rig::SimRun {
                controller: &mut c,
                truth: Some(tap),
            },
            30 * 18,
            None,
            skyshow::runtime::StopFlag::new(),
        )
        .unwrap();
        let backs = &c.log.throw_backs;
        assert!(!backs.is_empty(), "the figure threw nothing back");
        assert!(
            backs.iter().any(|b| b.guest_caught),
            "the guest 2.5 m away caught none of {backs:?}"
        );
        for b in backs {
            let v = nalgebra::Vector3::from(b.release_mps);
            assert!(v.x > 2.0 && v.z > 0.5, "a throw forward and up: {v:?}");
            // Caught balls arrive at about the release speed (a 2.5 m lob).
            if let Some(speed) = b.caught_speed_mps {
                let release = v.norm();
                assert!(
                    b.guest_caught && (speed - release).abs() < 0.5 * release,
                    "caught at {speed} m/s after a release at {release} m/s"
                );
            }
            assert_eq!(b.guest_caught, b.caught_speed_mps.is_some());
        }
    }

    #[test]
    fn a_runaway_script_goes_to_the_fallback_and_the_loop_goes_on() {
        let s = Sandbox::new();
        s.edit(
            "shows/catch.rhai",
            "fn on_catch() {",
            "fn on_catch() { let n = 0; loop { n += 1; }",
        );
        let show = Show::load(&s.show()).unwrap();
        let rt = run(show, 2, 30 * 12);
        assert!(rt.script_errors >= 1);
        let line = line_of(&s, "shows/catch.rhai", "loop { n += 1; }");
        let msg = rt
            .messages
            .iter()
            .find(|m| m.text.contains("runaway"))
            .expect("a runaway message");
        assert!(
            msg.text.contains(&format!("catch.rhai:{line}:")),
            "{}",
            msg.text
        );
        assert!(
            msg.text.contains("going to the fallback state `wait`"),
            "{}",
            msg.text
        );
        // The loop kept running: the show is back waiting, ticks went on.
        assert_eq!(rt.state(), "wait");
    }

    #[test]
    fn a_runaway_is_located_at_its_loop_not_its_function() {
        let s = Sandbox::new();
        s.edit(
            "shows/catch.rhai",
            "fn on_catch() {",
            "fn on_catch() {\n    let n = 0;\n    let k = 1;\n    while k > 0 {\n        n += 1;\n    }",
        );
        let show = Show::load(&s.show()).unwrap();
        let rt = run(show, 2, 30 * 12);
        let line = line_of(&s, "shows/catch.rhai", "while k > 0 {");
        let msg = rt
            .messages
            .iter()
            .find(|m| m.text.contains("runaway"))
            .expect("a runaway message");
        assert!(
            msg.text.contains(&format!("catch.rhai:{line}:5:")),
            "line {line}: {}",
            msg.text
        );
    }

    #[test]
    fn a_script_error_is_reported_with_its_position() {
        let s = Sandbox::new();
        s.edit(
            "shows/catch.rhai",
            "fn on_catch() {",
            // Computed at run time (a literal one fails `check`).
            "fn on_catch() { gaze(if throws() >= 0 { \"sideways\" } else { \"ball\" });",
        );
        let show = Show::load(&s.show()).unwrap();
        let rt = run(show, 1, 30 * 8);
        let line = line_of(&s, "shows/catch.rhai", "sideways");
        let msg = rt
            .messages
            .iter()
            .find(|m| m.text.contains("sideways"))
            .expect("the error");
        assert!(
            msg.text.contains(&format!("catch.rhai:{line}:")),
            "{}",
            msg.text
        );
        assert!(
            msg.text
                .contains("expected \\\"user\\\", \\\"ball\\\" or \\\"none\\\"")
                || msg.text.contains("expected \"user\""),
            "{}",
            msg.text
        );
    }

    #[test]
    fn scripts_can_animate_joints_procedurally() {
        let s = Sandbox::new();
        s.edit(
            "shows/catch.rhai",
            "fn on_wait() {",
            "fn tick_wait() { set_joint(\"brows\", 0.2 * sin(now_s() * 3.0)); }\nfn on_wait() {",
        );
        s.edit(
            "shows/catch.yaml",
            "    enter: on_wait\n",
            "    enter: on_wait\n    tick: tick_wait\n",
        );
        let show = Show::load(&s.show()).unwrap();
        let figure = show.figure.clone();
        let brows = figure.joint_id("brows").unwrap();
        let mut rt = ShowRuntime::new(show, 1);
        let env = skyshow::envelope::Envelope::new(figure.clone(), &figure.rest_pose());
        let commanded = env.current();
        let mut values = Vec::new();
        for k in 0..10u64 {
            let input = skyshow::runtime::TickInput {
                tick: k,
                t_ns: k * 100_000_000,
                late_ns: 0,
                clock_start_ns: 0,
                new: &[],
                commanded: &commanded,
            };
            let out = skyshow::runtime::Controller::tick(&mut rt, &input);
            values.push(out.pose.get(brows));
        }
        for (k, v) in values.iter().enumerate() {
            assert!(
                (v - 0.2 * (k as f64 * 0.1 * 3.0).sin()).abs() < 1e-9,
                "tick {k}: {v} {:?}",
                rt.messages
            );
        }
        // An unknown joint written out fails `check`; computed, it is an
        // error with its position when it runs, not a crash.
        s.edit(
            "shows/catch.rhai",
            "set_joint(\"brows\"",
            "set_joint(\"browz\"",
        );
        let e = Show::load(&s.show())
            .err()
            .expect("check refuses it")
            .to_string();
        assert!(
            e.contains("set_joint(\"browz\", ...): the figure has no such joint"),
            "{e}"
        );
        s.edit(
            "shows/catch.rhai",
            "set_joint(\"browz\"",
            "set_joint(\"brow\" + if now_s() >= 0.0 { \"z\" } else { \"s\" }",
        );
        let mut rt = ShowRuntime::new(Show::load(&s.show()).unwrap(), 1);
        let input = skyshow::runtime::TickInput {
            tick: 0,
            t_ns: 0,
            late_ns: 0,
            clock_start_ns: 0,
            new: &[],
            commanded: &commanded,
        };
        skyshow::runtime::Controller::tick(&mut rt, &input);
        assert!(
            rt.messages.iter().any(|m| m
                .text
                .contains("set_joint(\"browz\", ...): the figure has no such joint")),
            "{:?}",
            rt.messages
        );
    }

    #[test]
    fn a_swap_keeps_the_state_by_name_or_falls_back() {
        let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
        let mut rt = ShowRuntime::new(show, 1);
        assert_eq!(rt.state(), "wait");
        rt.swap(Show::load(&repo().join("shows/catch.yaml")).unwrap(), 1.0);
        assert_eq!(rt.state(), "wait");
        let s = Sandbox::new();
        // A show whose states are renamed: `wait` is gone.
        for from in ["initial: wait", "fallback: wait"] {
            s.edit("shows/catch.yaml", from, &from.replace("wait", "idle"));
        }
        let text = std::fs::read_to_string(s.show())
            .unwrap()
            .replace("to: wait}", "to: idle}")
            .replace("[wait, ", "[idle, ")
            .replace("  wait:\n", "  idle:\n");
        std::fs::write(s.show(), text).unwrap();
        rt.swap(Show::load(&s.show()).unwrap(), 2.0);
        assert_eq!(rt.state(), "idle");
        assert!(rt.messages.iter().any(|m| {
            m.text
                .contains("state `wait` is gone, going to the fallback `idle`")
        }));
        // The move is the reload's, not the show's start.
        assert!(
            rt.messages
                .iter()
                .any(|m| m.text == "wait -> idle (reload)"),
            "{:?}",
            rt.messages
        );
    }

    #[test]
    fn reasons_name_the_guard_and_the_cue() {
        use skyshow::show::runtime::{LastTransition, reason_text};
        let t = |why: &str, guard: Option<&str>, cues: Vec<&'static str>| LastTransition {
            t_s: 1.0,
            from: "a".into(),
            to: "b".into(),
            why: why.into(),
            at: None,
            guard: guard.map(str::to_string),
            cues,
            to_tags: Vec::new(),
            vars: Vec::new(),
        };
        assert_eq!(
            reason_text(&t("guard", Some("ball_z() < 1.0"), vec![])),
            "guard `ball_z() < 1.0`"
        );
        assert_eq!(
            reason_text(&t("ball_incoming", Some("reachable()"), vec![])),
            "ball_incoming, guard `reachable()`"
        );
        // A cue the guard read decided the transition and is said...
        assert_eq!(
            reason_text(&t(
                "after 0.3 s",
                Some("miss_when_lost && ball_lost()"),
                vec!["ball_lost"]
            )),
            "after 0.3 s, guard `miss_when_lost && ball_lost()`; cue ball_lost"
        );
        // ...one set but read by nobody did not, and is not (issue 31).
        assert_eq!(
            reason_text(&t("after 0.3 s", None, vec!["ball_lost"])),
            "after 0.3 s"
        );
        assert_eq!(
            reason_text(&t(
                "animation_done",
                Some("ball_lost_ok()"),
                vec!["ball_lost", "ball_behind"]
            )),
            "animation_done, guard `ball_lost_ok()`"
        );
        // The cue that was the trigger is not said twice.
        assert_eq!(
            reason_text(&t("ball_below_plane", None, vec!["ball_below_plane"])),
            "ball_below_plane"
        );
    }
}

mod reload {
    use super::*;

    fn reloader(s: &Sandbox) -> Reloader {
        let show = Show::load(&s.show()).unwrap();
        let r = Reloader::watch(&show).unwrap();
        // Let the watcher settle before editing.
        std::thread::sleep(Duration::from_millis(150));
        r
    }

    fn settle_param(show: &Show) -> f64 {
        show.params.iter().find(|(n, _)| n == "settle_s").unwrap().1
    }

    fn expect_reload(r: &mut Reloader, value: f64) {
        let (latency, result) = r.wait(Duration::from_secs(5)).expect("a reload");
        let show = result.expect("the edit is valid");
        assert_eq!(settle_param(&show), value);
        assert!(latency < Duration::from_secs(2), "{latency:?}");
    }

    fn edited(s: &Sandbox, value: &str) -> String {
        std::fs::read_to_string(s.show()).unwrap().replacen(
            "  settle_s: 0.25",
            &format!("  settle_s: {value}"),
            1,
        )
    }

    #[test]
    fn write_then_rename() {
        let s = Sandbox::new();
        let mut r = reloader(&s);
        let tmp = s.path("shows/.catch.yaml.tmp");
        std::fs::write(&tmp, edited(&s, "0.3")).unwrap();
        std::fs::rename(&tmp, s.show()).unwrap();
        expect_reload(&mut r, 0.3);
    }

    #[test]
    fn vim_backup_and_rename() {
        let s = Sandbox::new();
        let mut r = reloader(&s);
        let text = edited(&s, "0.35");
        let backup = s.path("shows/catch.yaml~");
        std::fs::rename(s.show(), &backup).unwrap();
        std::fs::write(s.show(), text).unwrap();
        std::fs::remove_file(&backup).unwrap();
        expect_reload(&mut r, 0.35);
    }

    #[test]
    fn truncate_then_write_in_pieces() {
        use std::io::Write;
        let s = Sandbox::new();
        let mut r = reloader(&s);
        let text = edited(&s, "0.4");
        let (a, b) = text.split_at(text.len() / 2);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(s.show())
            .unwrap();
        f.flush().unwrap();
        std::thread::sleep(Duration::from_millis(5));
        f.write_all(a.as_bytes()).unwrap();
        f.flush().unwrap();
        std::thread::sleep(Duration::from_millis(5));
        f.write_all(b.as_bytes()).unwrap();
        drop(f);
        // The half-written file is not acted on: the first result is the
        // complete edit.
        expect_reload(&mut r, 0.4);
    }

    #[test]
    fn a_save_written_in_two_parts_with_a_pause_is_taken_whole() {
        use std::io::Write;
        let s = Sandbox::new();
        let mut r = reloader(&s);
        let text = edited(&s, "0.45");
        let (a, b) = text.split_at(text.len() / 2);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(s.show())
            .unwrap();
        f.write_all(a.as_bytes()).unwrap();
        f.flush().unwrap();
        // A slow writer: the half file sits there for 0.2 s.
        std::thread::sleep(Duration::from_millis(200));
        f.write_all(b.as_bytes()).unwrap();
        drop(f);
        // No refusal of the half file: the first result is the whole edit.
        expect_reload(&mut r, 0.45);
    }

    #[test]
    fn a_save_that_changes_nothing_is_not_a_second_reload() {
        let s = Sandbox::new();
        let mut r = reloader(&s);
        let text = edited(&s, "0.3");
        std::fs::write(s.show(), &text).unwrap();
        expect_reload(&mut r, 0.3);
        // vim saves again by writing a backup and renaming: same bytes.
        let backup = s.path("shows/catch.yaml~");
        std::fs::rename(s.show(), &backup).unwrap();
        std::fs::write(s.show(), &text).unwrap();
        std::fs::remove_file(&backup).unwrap();
        assert!(
            r.wait(Duration::from_millis(1500)).is_none(),
            "an unchanged save reloaded again"
        );
        // A real change after it still reloads.
        std::fs::write(s.show(), text.replace("settle_s: 0.3", "settle_s: 0.35")).unwrap();
        expect_reload(&mut r, 0.35);
    }

    #[test]
    fn a_broken_edit_is_refused_with_its_position() {
        let s = Sandbox::new();
        let mut r = reloader(&s);
        s.edit(
            "shows/catch.rhai",
            "fn on_throw() {",
            "fn on_throw() { let = 1;",
        );
        let (_, result) = r.wait(Duration::from_secs(5)).expect("a reload attempt");
        let err = match result {
            Ok(_) => panic!("a broken script should be refused"),
            Err(e) => e,
        };
        let line = line_of(&s, "shows/catch.rhai", "let = 1;");
        assert!(err.contains(&format!("catch.rhai:{line}:")), "{err}");
    }
}

mod scenarios {
    use super::*;

    #[test]
    fn the_shipped_scenarios_pass() {
        for name in ["catch_and_throw", "catch_miss", "misses_in_a_row"] {
            let o =
                skyshow::lab::scenario::run(&repo().join(format!("shows/scenarios/{name}.yaml")))
                    .unwrap();
            assert!(o.failures.is_empty(), "{name}: {}", o.failures);
            assert!(o.checks >= 5);
        }
    }

    #[test]
    fn a_failed_expectation_names_its_line_and_what_happened() {
        let s = Sandbox::new();
        std::fs::create_dir_all(s.path("shows/scenarios")).unwrap();
        for e in std::fs::read_dir(repo().join("shows/scenarios")).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, s.path("shows/scenarios").join(p.file_name().unwrap())).unwrap();
        }
        s.edit(
            "shows/scenarios/catch_miss.yaml",
            "{at_s: 1.9, expect: missed}",
            "{at_s: 1.9, expect: to_throw}",
        );
        let path = s.path("shows/scenarios/catch_miss.yaml");
        let o = skyshow::lab::scenario::run(&path).unwrap();
        let line = line_of(&s, "shows/scenarios/catch_miss.yaml", "expect: to_throw");
        let text = o.failures.to_string();
        assert!(
            text.starts_with(&format!("{}:{line}:", path.display())),
            "{text}"
        );
        assert!(text.contains("at 1.90 s the show should be in `to_throw` but is in `missed`; last transition settle -> missed"), "{text}");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .arg("test")
            .arg(&path)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stdout).contains("FAILED: 1 of 8 checks"));
    }
}

#[test]
fn an_unknown_ball_colour() {
    let (e, _) = errors_after("shows/catch.yaml", "colors: [red]", "colors: [rde]");
    assert!(
        e.contains("unknown ball colour `rde` (known: green, red, yellow)"),
        "{e}"
    );
}

#[test]
fn tags_are_identifiers_listed_once_at_most_sixteen() {
    let (e, s) = errors_after(
        "shows/catch.yaml",
        "    play: [look_behind]\n",
        "    play: [look_behind]\n    tags: [miss, 9lives, miss]\n",
    );
    let line = line_of(&s, "shows/catch.yaml", "tags: [miss, 9lives, miss]");
    let text = std::fs::read_to_string(s.show()).unwrap();
    let row = text.lines().nth(line - 1).unwrap();
    let bad_col = row.find("9lives").unwrap() + 1;
    let twice_col = row.rfind("miss").unwrap() + 1;
    assert!(
        e.contains(&format!(
            "catch.yaml:{line}:{bad_col}: error: tag `9lives`: use letters, digits and `_`"
        )),
        "{e}"
    );
    assert!(
        e.contains(&format!(
            "catch.yaml:{line}:{twice_col}: error: state `missed_behind` has the tag `miss` twice"
        )),
        "{e}"
    );

    let many: Vec<String> = (0..17).map(|k| format!("t{k}")).collect();
    let (e, s) = errors_after(
        "shows/catch.yaml",
        "    tags: [caught]",
        &format!("    tags: [{}]", many.join(", ")),
    );
    let line = line_of(&s, "shows/catch.yaml", "tags: [t0, t1");
    assert!(
        e.contains(&format!("catch.yaml:{line}:"))
            && e.contains("has 17 tags, more than the 16 allowed"),
        "{e}"
    );
    // A show designer's tags in a block list are located too.
    let (e, s) = errors_after(
        "shows/catch.yaml",
        "    tags: [caught]",
        "    tags:\n      - caught\n      - has space",
    );
    // (A block list's item is placed at its dash.)
    let line = line_of(&s, "shows/catch.yaml", "- has space");
    assert!(
        e.contains(&format!("catch.yaml:{line}:7: error: tag `has space`")),
        "{e}"
    );
}

#[test]
fn the_shipped_shows_tag_their_miss_and_caught_states() {
    let catch = Show::load(&repo().join("shows/catch.yaml")).unwrap();
    assert_eq!(catch.states_tagged("miss"), ["missed", "missed_behind"]);
    assert_eq!(catch.states_tagged("caught"), ["throw"]);
    let juggle = Show::load(&repo().join("shows/juggle.yaml")).unwrap();
    assert_eq!(juggle.states_tagged("miss"), ["lost"]);
    assert_eq!(juggle.states_tagged("caught"), ["throw"]);
    assert!(catch.states_tagged("nothing").is_empty());
}

#[test]
fn the_status_line_says_the_files_on_disk_are_broken_until_they_are_fixed() {
    let s = Sandbox::new();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .current_dir(s.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--status-s",
            "0.5",
            "--no-record",
        ])
        .args(["--throws", "3", "--interval-s", "3"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let good = std::fs::read_to_string(s.show()).unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    std::fs::write(s.show(), good.replace("initial: wait", "initial: [wait")).unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    std::fs::write(s.show(), &good).unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let status: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("status: state"))
        .collect();
    let broken = status
        .iter()
        .position(|l| l.contains("the files on disk are broken since"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        status[broken].contains("catch.yaml:")
            && status[broken].contains("the version loaded at 0.0 s runs"),
        "{}",
        status[broken]
    );
    // Once fixed, the status line no longer says so.
    assert!(
        status[broken..].iter().any(|l| !l.contains("broken")),
        "{text}"
    );
}

#[test]
fn paths_in_messages_are_normalised() {
    let s = Sandbox::new();
    s.edit("animations/shrug.yaml", "l_shrug", "l_shrugg");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .current_dir(s.path(""))
        .args(["check", "shows/catch.yaml"])
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!out.status.success(), "{text}");
    assert!(text.contains("animations/shrug.yaml:"), "{text}");
    assert!(!text.contains("/../"), "{text}");
}
