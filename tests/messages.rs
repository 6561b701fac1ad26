//! The messages a show designer reads when a show does not load: one cause
//! said once, "did you mean" for a name close to a known one (of every
//! kind of name), errors in line order, and "unreachable" only when nothing
//! else is wrong (issue 31, item 4).

use skyshow::show::Show;

use crate::util::Sandbox;

/// The error lines of loading the sandbox's show after each edit.
fn errors_after(edits: &[(&str, &str, &str)]) -> (Vec<String>, Sandbox) {
    let s = Sandbox::new();
    for (rel, from, to) in edits {
        s.edit(rel, from, to);
    }
    let err = match Show::load(&s.show()) {
        Ok(_) => panic!("the edits {edits:?} should not load"),
        Err(d) => d.to_string(),
    };
    (err.lines().map(str::to_string).collect(), s)
}

#[test]
fn a_misspelled_target_is_one_error_with_a_suggestion_and_no_unreachable_states() {
    // The rehearsal's own typo: `to_throw` and the states behind it become
    // unreachable, but only the cause is said.
    let (e, s) = errors_after(&[(
        "shows/catch.yaml",
        "{after_s: settle_s, to: to_throw}",
        "{after_s: settle_s, to: to_thorw}",
    )]);
    let line = s.line_of("shows/catch.yaml", "to: to_thorw");
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].contains(&format!("catch.yaml:{line}:"))
            && e[0].ends_with(
                "error: transition to an unknown state `to_thorw`; did you mean `to_throw`?"
            ),
        "{e:?}"
    );
}

#[test]
fn every_kind_of_name_gets_a_suggestion() {
    // (edit, the suggestion it must bring)
    let cases: &[(&str, &str, &str, &str)] = &[
        // a state, in `to:`
        (
            "shows/catch.yaml",
            "{event: animation_done, to: back}",
            "{event: animation_done, to: bakc}",
            "did you mean `back`?",
        ),
        // a state, in a group's members
        (
            "shows/catch.yaml",
            "states: [settle, to_throw]",
            "states: [setle, to_throw]",
            "did you mean `settle`?",
        ),
        // an event
        (
            "shows/catch.yaml",
            "{event: ball_incoming, to: catch}",
            "{event: ball_incomming, to: catch}",
            "did you mean `ball_incoming`?",
        ),
        // an animation a state plays
        (
            "shows/catch.yaml",
            "play: [look_behind]",
            "play: [look_behnid]",
            "did you mean `look_behind`?",
        ),
        // an animation a script plays
        (
            "shows/catch.rhai",
            "fn on_throw() {",
            "fn on_throw() {\n    play(\"shurg\");",
            "did you mean `shrug`?",
        ),
        // a parameter named as a number
        (
            "shows/catch.yaml",
            "{after_s: settle_s, to: to_throw}",
            "{after_s: setle_s, to: to_throw}",
            "did you mean `settle_s`?",
        ),
        // a parameter named in a guard
        (
            "shows/catch.yaml",
            "guard: \"miss_when_lost\", to: missed}",
            "guard: \"miss_when_lots\", to: missed}",
            "did you mean `miss_when_lost`?",
        ),
        // a reader called in a guard
        (
            "shows/catch.yaml",
            "guard: \"ball_below_plane()\", to: missed}",
            "guard: \"ball_below_plan()\", to: missed}",
            "did you mean `ball_below_plane`?",
        ),
        // a script function a state names
        (
            "shows/catch.yaml",
            "enter: on_throw",
            "enter: on_thorw",
            "did you mean `on_throw`?",
        ),
        // a joint an animation moves
        (
            "animations/shrug.yaml",
            "  r_shrug:",
            "  r_shrugg:",
            "did you mean `r_shrug`?",
        ),
    ];
    for (rel, from, to, wanted) in cases {
        let (e, _) = errors_after(&[(rel, from, to)]);
        assert!(
            e.iter().any(|l| l.ends_with(wanted)),
            "`{to}` should bring `{wanted}`: {e:?}"
        );
        assert!(
            !e.iter().any(|l| l.contains("unreachable")),
            "`{to}`: {e:?}"
        );
    }
    // A name close to nothing gets no guess.
    let (e, _) = errors_after(&[(
        "shows/catch.yaml",
        "{event: animation_done, to: back}",
        "{event: animation_done, to: somersault}",
    )]);
    assert!(
        e.iter()
            .any(|l| l.ends_with("transition to an unknown state `somersault`")),
        "{e:?}"
    );
}

#[test]
fn errors_come_in_line_order() {
    // `back` sorts before `wait` by name but is written after it.
    let (e, s) = errors_after(&[
        (
            "shows/catch.yaml",
            "      - {event: animation_done, to: wait}\n\n  # The two misses",
            "      - {event: animation_done, to: wiat}\n\n  # The two misses",
        ),
        (
            "shows/catch.yaml",
            "    enter: on_wait",
            "    enter: on_wiat",
        ),
    ]);
    let first = s.line_of("shows/catch.yaml", "enter: on_wiat");
    let second = s.line_of("shows/catch.yaml", "to: wiat}");
    assert!(first < second);
    assert_eq!(e.len(), 2, "{e:?}");
    assert!(e[0].contains(&format!("catch.yaml:{first}:")), "{e:?}");
    assert!(e[1].contains(&format!("catch.yaml:{second}:")), "{e:?}");
}

#[test]
fn an_unreachable_state_is_said_when_it_is_the_only_problem() {
    let (e, s) = errors_after(&[(
        "shows/catch.yaml",
        "      - {event: animation_done, to: back}",
        "      - {event: animation_done, to: wait}",
    )]);
    let line = s.line_of("shows/catch.yaml", "  back:");
    assert_eq!(
        e,
        vec![format!(
            "{}:{line}:3: error: state `back` is unreachable: no transition leads to it",
            s.show().display()
        )]
    );
}

#[test]
fn a_reload_names_the_files_that_changed_and_the_version() {
    use skyshow::show::reload::Reloader;
    use skyshow::show::runtime::ShowRuntime;
    use std::time::Duration;
    let s = Sandbox::new();
    let show = Show::load(&s.show()).unwrap();
    let mut r = Reloader::watch(&show).unwrap();
    let mut rt = ShowRuntime::new(show, 1);
    std::thread::sleep(Duration::from_millis(150));
    let mut reload = |rel: &str, from: &str, to: &str, rt: &mut ShowRuntime| {
        s.edit(rel, from, to);
        let (_, result) = r.wait(Duration::from_secs(10)).expect("a reload");
        rt.messages.clear();
        rt.swap(*result.expect("the edit loads"), 1.0);
        rt.messages
            .iter()
            .find(|m| m.text.starts_with("show reloaded"))
            .map(|m| m.text.clone())
            .unwrap_or_else(|| panic!("{:?}", rt.messages))
    };
    let said = reload(
        "shows/catch.yaml",
        "settle_s: 0.25",
        "settle_s: 0.3",
        &mut rt,
    );
    let yaml = s.show().display().to_string();
    assert_eq!(
        said,
        format!(
            "show reloaded (version 1: {yaml} changed); staying in `wait`; vars: kept misses_in_row_count"
        )
    );
    let said = reload(
        "shows/catch.rhai",
        "fn on_throw() {",
        "fn on_throw() {\n    let unused = 1;",
        &mut rt,
    );
    assert!(said.starts_with("show reloaded (version 2: "), "{said}");
    assert!(said.contains("catch.rhai changed"), "{said}");
    assert!(!said.contains("catch.yaml"), "{said}");
    assert_eq!(rt.version, 2);
}
