//! The show's memory (`vars:`, issue 31 item 1): kinds and ranges checked
//! at load with their places, the order of a tick's sets (leave, the
//! transition, enter), guards and scripts reading them, values that do not
//! fit refused and said once, vars across a reload, the view's explanation
//! and the take's transitions carrying them.

use skyshow::show::Show;
use skyshow::show::runtime::ShowRuntime;

use crate::util::Sandbox;

/// The catch show in a sandbox, with `vars` declared and `edits` made.
fn with_vars(vars: &str, edits: &[(&str, &str, &str)]) -> Sandbox {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "vars: {misses_in_row_count: 0}",
        &format!("vars:\n  misses_in_row_count: 0\n{vars}"),
    );
    for (rel, from, to) in edits {
        s.edit(rel, from, to);
    }
    s
}

/// Ticks `rt` `n` times at 30 Hz from tick `from`, the figure at rest.
fn run(rt: &mut ShowRuntime, from: u64, n: u64) {
    let figure = rt.show.figure.clone();
    let env = skyshow::envelope::Envelope::new(figure.clone(), &figure.rest_pose());
    let commanded = env.current();
    for k in from..from + n {
        let input = skyshow::runtime::TickInput {
            tick: k,
            t_ns: skyshow::clock::deadline_ns(k, 30),
            late_ns: 0,
            clock_start_ns: 0,
            new: &[],
            commanded: &commanded,
        };
        skyshow::runtime::Controller::tick(rt, &input);
    }
}

fn var(rt: &ShowRuntime, name: &str) -> String {
    rt.var_texts()
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no var `{name}`: {:?}", rt.var_texts()))
        .1
}

#[test]
fn vars_are_checked_like_parameters_at_their_place() {
    let s = with_vars("  misses: 0\n", &[]);
    let e = s.load_errors();
    let line = s.line_of("shows/catch.yaml", "  misses: 0");
    assert!(
        e.iter().any(|l| l.contains(&format!(
            "catch.yaml:{line}:3: error: var `misses` has no unit in its name"
        ))),
        "{e:?}"
    );
    let s = with_vars("  misses_count: 2.5\n  settle_s: 1\n", &[]);
    let e = s.load_errors();
    assert!(
        e.iter()
            .any(|l| l.contains("var `misses_count` is a count: a whole number, got 2.5")),
        "{e:?}"
    );
    assert!(
        e.iter()
            .any(|l| l.contains("`settle_s` is a parameter and a var")),
        "{e:?}"
    );
}

#[test]
fn a_set_that_can_be_seen_at_load_must_fit_its_var() {
    // A value out of the var's range, written out: refused at its key.
    let s = with_vars(
        "  misses_count: 0\n",
        &[(
            "shows/catch.yaml",
            "      - {event: animation_done, to: back}",
            "      - {event: animation_done, to: back, set: {misses_count: -1}}",
        )],
    );
    let e = s.load_errors();
    let line = s.line_of("shows/catch.yaml", "set: {misses_count: -1}");
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].contains(&format!("catch.yaml:{line}:"))
            && e[0].contains("set `misses_count` to `-1.0`: `misses_count` must be from 0 to 1000000, this gives -1"),
        "{e:?}"
    );
    // Another kind, even from an expression of vars: refused.
    let s = with_vars(
        "  misses_count: 0\n",
        &[(
            "shows/catch.yaml",
            "      - {event: animation_done, to: back}",
            "      - {event: animation_done, to: back, set: {misses_count: \"misses_count > 1\"}}",
        )],
    );
    let e = s.load_errors();
    assert!(
        e.iter()
            .any(|l| l.contains("`misses_count` is a number, and this gives bool")),
        "{e:?}"
    );
    // An unknown var, with a suggestion; an unknown name in the expression.
    let s = with_vars(
        "  misses_count: 0\n",
        &[(
            "shows/catch.yaml",
            "      - {event: animation_done, to: back}",
            "      - {event: animation_done, to: back, set: {mises_count: \"misses_cuont + 1\"}}",
        )],
    );
    let e = s.load_errors();
    assert!(e.iter().any(|l| l.ends_with("the show has no var `mises_count`; did you mean `misses_count`? (vars are declared under `vars:`)")), "{e:?}");
    // A var named in a guard, misspelled.
    let s = with_vars(
        "  misses_count: 0\n",
        &[(
            "shows/catch.yaml",
            "      - {event: animation_done, to: back}",
            "      - {event: animation_done, guard: \"misses_cuont < 3\", to: back}",
        )],
    );
    let e = s.load_errors();
    assert!(
        e.iter()
            .any(|l| l.ends_with("did you mean `misses_count`?")),
        "{e:?}"
    );
}

/// A show whose `wait` state leaves to `probe` at 0.1 s: `wait` sets on
/// leaving, the transition sets, `probe` sets on entering; each writes a
/// digit after the others, so the order is the number's digits.
fn ordered() -> Sandbox {
    with_vars(
        "  trace_count: 0\n  seen: false\n  mood: {choice: calm, of: [calm, cross]}\n",
        &[
            (
                "shows/catch.yaml",
                "  wait:\n    enter: on_wait\n",
                "  wait:\n    enter: on_wait\n    set_on_exit: {trace_count: \"trace_count * 10 + 1\"}\n",
            ),
            (
                "shows/catch.yaml",
                "      - {guard: \"has_catch() && time_to_catch_s() > 0.1\", to: catch}",
                "      - {after_s: 0.1, guard: \"trace_count == 0\", to: probe, set: {trace_count: \"trace_count * 10 + 2\", seen: true, mood: \"`cross`\"}}\n      - {guard: \"has_catch() && time_to_catch_s() > 0.1\", to: catch}",
            ),
            (
                "shows/catch.yaml",
                "  # The two misses differ",
                "  probe:\n    set_on_enter: {trace_count: \"trace_count * 10 + 3\"}\n    enter: on_probe\n    on:\n      - {guard: \"trace_count >= 124\", to: wait}\n      - {after_s: 5, to: wait}\n\n  # The two misses differ",
            ),
            (
                "shows/catch.rhai",
                "fn on_throw() {",
                "fn on_probe() {\n    log(`probe sees ${get_var(\"trace_count\")}`);\n}\nfn bump() {\n    set_var(\"trace_count\", get_var(\"trace_count\") + 1);\n}\nfn on_throw() {",
            ),
        ],
    )
}

#[test]
fn a_tick_sets_on_leaving_then_the_transition_then_on_entering() {
    let s = ordered();
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    let mut rt = ShowRuntime::new(show, 1);
    assert_eq!(var(&rt, "trace_count"), "0");
    assert_eq!(var(&rt, "mood"), "calm");
    run(&mut rt, 0, 6);
    assert_eq!(rt.state(), "probe", "{:?}", rt.messages);
    // 1 on leaving `wait`, 2 by the transition, 3 on entering `probe`:
    // each block saw the value the one before it gave.
    assert_eq!(var(&rt, "trace_count"), "123");
    assert_eq!(var(&rt, "seen"), "true");
    assert_eq!(var(&rt, "mood"), "cross");
    // Its `enter()` ran after the sets: the script read them.
    assert!(
        rt.messages
            .iter()
            .any(|m| m.text == "script: probe sees 123.0"),
        "{:?}",
        rt.messages
    );
    // The transition carries the values, for the take.
    let t = rt.last_transition.clone().unwrap();
    assert!(
        t.vars
            .contains(&("trace_count".to_string(), "123".to_string())),
        "{:?}",
        t.vars
    );
    let rec = skyshow::record::topics::TransitionRecord::from(&t);
    assert_eq!(rec.vars.get("trace_count").map(String::as_str), Some("123"));
}

#[test]
fn a_false_guard_says_which_vars_it_read() {
    let s = ordered();
    let show = Show::load(&s.show()).unwrap();
    let mut rt = ShowRuntime::new(show, 1);
    rt.explain = true;
    run(&mut rt, 0, 8);
    assert_eq!(rt.state(), "probe");
    let e = rt.explained.clone().expect("an explanation");
    let first = &e.transitions[0];
    match &first.status {
        skyshow::show::runtime::WhyNot::GuardFalse { reads } => {
            assert_eq!(reads, &vec![("trace_count".to_string(), "123".to_string())])
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_value_that_does_not_fit_keeps_the_old_one_and_is_said_once() {
    // `ball_x()` is NaN with no ball in sight: no fit for a number.
    let s = with_vars(
        "  reach_m: 1\n",
        &[(
            "shows/catch.yaml",
            "      - {guard: \"has_catch() && time_to_catch_s() > 0.1\", to: catch}",
            "      - {after_s: 0.1, to: empty_hand, set: {reach_m: \"ball_x()\"}}",
        )],
    );
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    let mut rt = ShowRuntime::new(show, 1);
    // Round and round: wait -> empty_hand -> wait, each time the set.
    run(&mut rt, 0, 120);
    assert_eq!(var(&rt, "reach_m"), "1");
    let said: Vec<&str> = rt
        .messages
        .iter()
        .map(|m| m.text.as_str())
        .filter(|t| t.contains("set `reach_m`"))
        .collect();
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].contains("warning: set `reach_m` to `ball_x()`: `reach_m` must be a finite number, this gives NaN; `reach_m` keeps 1"),
        "{said:?}"
    );
    assert!(rt.transitions >= 4, "the show went on");
}

#[test]
fn a_script_sets_a_var_and_an_unfit_value_is_refused() {
    let s = ordered();
    s.edit(
        "shows/catch.rhai",
        "fn on_probe() {",
        "fn on_probe() {\n    set_var(\"trace_count\", -5);\n    set_var(\"seen\", false);",
    );
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    let mut rt = ShowRuntime::new(show, 1);
    run(&mut rt, 0, 6);
    assert_eq!(var(&rt, "trace_count"), "123");
    assert_eq!(var(&rt, "seen"), "false");
    assert!(
        rt.messages.iter().any(|m| m.text.contains(
            "set_var(\"trace_count\", ...): `trace_count` must be from 0 to 1000000, this gives -5"
        )),
        "{:?}",
        rt.messages
    );
    // An unknown var, written out, fails the load at the call.
    s.edit(
        "shows/catch.rhai",
        "set_var(\"seen\", false)",
        "set_var(\"sen\", false)",
    );
    let e = s.load_errors();
    assert!(
        e.iter().any(|l| l.contains("catch.rhai:")
            && l.ends_with("did you mean `seen`? (vars are declared under `vars:`)")),
        "{e:?}"
    );
}

#[test]
fn a_reload_keeps_vars_by_name_and_says_which() {
    let s = ordered();
    let mut rt = ShowRuntime::new(Show::load(&s.show()).unwrap(), 1);
    run(&mut rt, 0, 6);
    assert_eq!(var(&rt, "trace_count"), "123");
    // A new initial value does not reset a running var; a var whose kind
    // changed restarts; a new one starts at its value; a removed one goes.
    s.edit(
        "shows/catch.yaml",
        "  trace_count: 0\n",
        "  trace_count: 7\n  fresh_m: 2\n",
    );
    s.edit(
        "shows/catch.yaml",
        "  seen: false\n",
        "  seen: {choice: no, of: [no, yes]}\n",
    );
    s.edit("shows/catch.yaml", "seen: true,", "seen: \"`yes`\",");
    s.edit(
        "shows/catch.yaml",
        "  mood: {choice: calm, of: [calm, cross]}\n",
        "",
    );
    s.edit("shows/catch.yaml", ", mood: \"`cross`\"", "");
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    rt.messages.clear();
    rt.swap(show, 1.0);
    assert_eq!(var(&rt, "trace_count"), "123");
    assert_eq!(var(&rt, "fresh_m"), "2");
    assert_eq!(var(&rt, "seen"), "no");
    assert!(rt.var_texts().iter().all(|(n, _)| n != "mood"));
    let line = &rt.messages[0].text;
    assert!(
        line.ends_with("; vars: kept misses_in_row_count, trace_count; new fresh_m; dropped mood; restarted at the initial value seen (kind, range or words changed)"),
        "{line}"
    );
}

/// The shipped catch show with a novice thrower (seed 1): the third miss
/// in a row plays the bigger reaction, and only the third.
#[test]
fn a_novice_sees_the_figure_dismayed_after_three_misses_in_a_row() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(crate::util::repo().join("shows/catch.yaml"))
        .args([
            "--fast",
            "--throws",
            "20",
            "--profile",
            "novice",
            "--seed",
            "1",
        ])
        .args(["--no-record", "--status-s", "0"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{text}");
    // The simulator's verdicts and the show's reactions, in order.
    let mut misses_in_row = 0;
    let mut dismayed = 0;
    for line in text.lines() {
        if line.contains("sim: throw") {
            if line.contains(" missed ") {
                misses_in_row += 1;
            } else if line.contains(" caught ") {
                misses_in_row = 0;
            }
        }
        if line.contains("missed -> dismayed") || line.contains("missed_behind -> dismayed") {
            assert_eq!(
                misses_in_row % 3,
                0,
                "dismayed after {misses_in_row} misses:\n{text}"
            );
            dismayed += 1;
        }
        if line.contains("missed -> apologise") || line.contains("missed -> encourage") {
            assert_ne!(
                misses_in_row % 3,
                0,
                "no dismay after {misses_in_row} misses:\n{text}"
            );
        }
    }
    assert!(dismayed >= 1, "no dismay in 20 novice throws:\n{text}");
}

/// The catch show with a var `greeted`, set on entering `throw` and read
/// by nothing.
fn greeted_but_never_read() -> Sandbox {
    with_vars(
        "  greeted: false\n",
        &[(
            "shows/catch.yaml",
            "    set_on_enter: {misses_in_row_count: 0}",
            "    set_on_enter: {misses_in_row_count: 0, greeted: true}",
        )],
    )
}

#[test]
fn a_var_nothing_reads_is_a_warning_at_its_declaration() {
    let s = greeted_but_never_read();
    let line = s.line_of("shows/catch.yaml", "  greeted: false");
    let warnings = |s: &Sandbox| {
        Show::load(&s.show())
            .unwrap_or_else(|d| panic!("{d}"))
            .warnings
            .to_string()
    };
    let w = warnings(&s);
    let said: Vec<&str> = w.lines().filter(|l| l.contains("var `")).collect();
    assert_eq!(said.len(), 1, "{w}");
    assert!(
        said[0].ends_with(&format!(
            "catch.yaml:{line}:3: warning: var `greeted` is never read (no guard, script or `set:` value reads it, so its value changes nothing): remove it, or read it"
        )),
        "{w}"
    );
    // The script setting it does not read it either.
    s.edit(
        "shows/catch.rhai",
        "fn on_wait() {",
        "fn on_wait() {\n    set_var(\"greeted\", false);",
    );
    assert!(warnings(&s).contains("var `greeted` is never read"));
    // A name one slip from it, where it could be read, is pointed at.
    s.edit(
        "shows/catch.rhai",
        "fn on_wait() {",
        "fn on_wait() {\n    if greetd { log(\"hello again\"); }",
    );
    let w = warnings(&s);
    assert!(
        w.contains("var `greeted` is never read")
            && w.contains(
                "; `greetd` is written where it could be read: did you mean `greeted` there?"
            ),
        "{w}"
    );
    // Read by a `set:` value, by the script or by a guard: no warning.
    for (rel, from, to) in [
        (
            "shows/catch.yaml",
            "greeted: true}",
            "greeted: \"!greeted\"}",
        ),
        (
            "shows/catch.rhai",
            "if greetd {",
            "if get_var(\"greeted\") {",
        ),
        (
            "shows/catch.yaml",
            "      - {event: animation_done, to: back}",
            "      - {event: animation_done, guard: \"greeted || true\", to: back}",
        ),
    ] {
        let s = greeted_but_never_read();
        if rel.ends_with(".rhai") {
            s.edit(
                rel,
                "fn on_wait() {",
                "fn on_wait() {\n    if get_var(\"greeted\") { log(\"hello again\"); }",
            );
        } else {
            s.edit(rel, from, to);
        }
        let w = warnings(&s);
        assert!(!w.contains("var `greeted`"), "{to}: {w}");
    }
}
