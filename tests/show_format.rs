//! The show format's ways of saying a thing once (issue 16): groups of
//! states with shared transitions, yes/no and choice parameters, events
//! the schema lists, warnings for what is declared and never used, script
//! modules shared between shows, animation tracks for joint groups.

use skyshow::show::Show;

use crate::util::{Sandbox, repo};

fn load_err(s: &Sandbox) -> String {
    match Show::load(&s.show()) {
        Ok(_) => panic!("the edit should not load"),
        Err(d) => d.to_string(),
    }
}

fn line_of(s: &Sandbox, rel: &str, needle: &str) -> usize {
    std::fs::read_to_string(s.path(rel))
        .unwrap()
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{rel} has no `{needle}`"))
        + 1
}

#[test]
fn a_group_s_transitions_come_before_its_members_own_outermost_first() {
    let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
    // `missed` is in `missing`, which is in `ready`: ready's, missing's, then
    // its own (none).
    let missed = &show.states["missed"];
    let order: Vec<(Option<&str>, &str)> = missed
        .on
        .iter()
        .map(|t| (t.group.as_deref(), t.to[0].as_str()))
        .collect();
    assert_eq!(
        order,
        [
            (Some("ready"), "catch"),
            (Some("missing"), "dismayed"),
            (Some("missing"), "apologise"),
            (Some("missing"), "encourage")
        ]
    );
    // `to_throw`: holding's, after_the_catch's, then its own two.
    let to_throw: Vec<&str> = show.states["to_throw"]
        .on
        .iter()
        .map(|t| t.to[0].as_str())
        .collect();
    assert_eq!(to_throw, ["missed_behind", "missed", "missed", "throw"]);
    // A group's tags are its members'; a transition says where it is written.
    assert_eq!(show.states_tagged("miss"), ["missed", "missed_behind"]);
    let at = &missed.on[0].at;
    let text = std::fs::read_to_string(repo().join("shows/catch.yaml")).unwrap();
    let line: usize = at.split(':').nth(1).unwrap().parse().unwrap();
    assert!(
        text.lines()
            .nth(line - 1)
            .unwrap()
            .contains("ball_incoming"),
        "{at}"
    );
    // Drawn once, from the group.
    let dot = show.to_dot();
    assert_eq!(dot.matches("ltail=\"cluster_ready\"").count(), 1, "{dot}");
    assert!(dot.contains("subgraph \"cluster_missing\""));
}

#[test]
fn a_group_s_mistakes_are_located() {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "    states: [apologise, encourage, dismayed]",
        "    states: [apologise, encourage, dismayed, missed, nobody]",
    );
    let e = load_err(&s);
    let line = line_of(
        &s,
        "shows/catch.yaml",
        "[apologise, encourage, dismayed, missed",
    );
    assert!(
        e.contains(&format!("catch.yaml:{line}:"))
            && e.contains("state `missed` is in two groups, `missing` and `owning_it`"),
        "{e}"
    );
    assert!(
        e.contains("group `owning_it` names an unknown state `nobody`"),
        "{e}"
    );
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "    states: [settle, to_throw]",
        "    states: [settle, to_throw, holding]",
    );
    let e = load_err(&s);
    assert!(e.contains("is inside itself"), "{e}");
}

#[test]
fn flags_and_choices_are_constants_with_their_kinds_checked() {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "  miss_when_lost: true\n",
        "  miss_when_lost: true\n  style: {choice: lively, of: [calm, lively]}\n",
    );
    s.edit(
        "shows/catch.rhai",
        "fn on_wait() {",
        "fn on_wait() {\n    if style == \"lively\" && miss_when_lost { log(\"lively\"); }",
    );
    let show = Show::load(&s.show()).unwrap();
    assert_eq!(show.flags, [("miss_when_lost".to_string(), true)]);
    assert_eq!(show.choices, [("style".to_string(), "lively".to_string())]);
    let mut rt = skyshow::show::runtime::ShowRuntime::new(show, 1);
    assert!(
        rt.messages.iter().any(|m| m.text.contains("lively")),
        "{:?}",
        rt.messages
    );
    rt.messages.clear();

    for (from, to, want) in [
        (
            "  miss_when_lost: true\n",
            "  miss_when_lost_s: true\n",
            "parameter `miss_when_lost_s` is true or false but its name ends with the unit `_s`",
        ),
        (
            "  style: {choice: lively, of: [calm, lively]}\n",
            "  style: {choice: wild, of: [calm, lively]}\n",
            "parameter `style`: `wild` is not one of calm, lively",
        ),
        (
            "  miss_when_lost: true\n",
            "  miss_when_lost: maybe\n",
            "`maybe` is a word: a parameter is a number",
        ),
        (
            "      miss_when_lost: false\n",
            "      miss_when_lost: 0.0\n",
            "variant `paper`: parameter `miss_when_lost` is true or false in the show, and a number here",
        ),
    ] {
        let t = Sandbox::new();
        std::fs::write(t.show(), std::fs::read_to_string(s.show()).unwrap()).unwrap();
        std::fs::write(
            t.path("shows/catch.rhai"),
            std::fs::read_to_string(s.path("shows/catch.rhai")).unwrap(),
        )
        .unwrap();
        t.edit("shows/catch.yaml", from, to);
        let e = load_err(&t);
        let line = line_of(&t, "shows/catch.yaml", to.trim());
        assert!(
            e.contains(&format!("catch.yaml:{line}:")) && e.contains(want),
            "{to}: {e}"
        );
    }
}

#[test]
fn the_schema_lists_the_events_and_the_parameter_kinds() {
    let schema: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("docs/schema/show.schema.json")).unwrap(),
    )
    .unwrap();
    let event = &schema["$defs"]["TransitionFile"]["properties"]["event"];
    let names: Vec<&str> = event["enum"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let engine: Vec<&str> = skyshow::show::EVENTS.iter().map(|e| e.0).collect();
    assert_eq!(names, engine);
    let kinds = schema["$defs"]["ParamValue"]["anyOf"].as_array().unwrap();
    assert_eq!(kinds.len(), 3);
    assert!(schema["properties"]["groups"].is_object());
}

#[test]
fn check_warns_about_what_is_declared_and_never_used_where_it_is_declared() {
    let s = Sandbox::new();
    s.edit(
        "shows/catch.yaml",
        "  settle_s: 0.25\n",
        "  settle_s: 0.25\n  spare_s: 1.0\n",
    );
    s.edit(
        "shows/catch.yaml",
        "  shrug: ../animations/shrug.yaml\n",
        "  shrug: ../animations/shrug.yaml\n  spare_clip: ../animations/shrug.yaml\n",
    );
    s.edit(
        "shows/catch.rhai",
        "fn on_wait() {",
        "fn never_called() {\n    log(\"x\");\n}\n\nfn on_wait() {",
    );
    let show = Show::load(&s.show()).unwrap();
    let w = show.warnings.to_string();
    let p = line_of(&s, "shows/catch.yaml", "spare_s: 1.0");
    let a = line_of(&s, "shows/catch.yaml", "spare_clip:");
    let f = line_of(&s, "shows/catch.rhai", "fn never_called");
    for want in [
        format!("catch.yaml:{p}:3: warning: parameter `spare_s` is never used"),
        format!("catch.yaml:{a}:3: warning: animation `spare_clip` is never played"),
        format!("catch.rhai:{f}:1: warning: function `never_called()` is never called"),
    ] {
        assert!(w.contains(&want), "{want}\n{w}");
    }
    assert_eq!(show.warnings.0.len(), 3, "{w}");
    // The shipped shows use what they declare.
    for shipped in ["shows/catch.yaml", "shows/juggle.yaml"] {
        let show = Show::load(&repo().join(shipped)).unwrap();
        assert!(show.warnings.is_empty(), "{shipped}: {}", show.warnings);
    }
}

#[test]
fn a_shared_module_imported_in_a_function_is_checked_and_watched_at_load() {
    let show = Show::load(&repo().join("shows/catch.yaml")).unwrap();
    assert!(
        show.sources
            .iter()
            .any(|p| p.ends_with("shows/lib/catching.rhai")),
        "{:?}",
        show.sources
    );
    let juggle = Show::load(&repo().join("shows/juggle.yaml")).unwrap();
    assert!(
        juggle
            .sources
            .iter()
            .any(|p| p.ends_with("lib/catching.rhai"))
    );
    // A module that is missing is an error at the import, not at run time.
    let s = Sandbox::new();
    std::fs::remove_file(s.path("shows/lib/catching.rhai")).unwrap();
    let e = load_err(&s);
    let line = line_of(&s, "shows/catch.rhai", "import \"lib/catching\"");
    assert!(
        e.contains(&format!("catch.rhai:{line}:")) && e.contains("cannot import \"lib/catching\""),
        "{e}"
    );
}

#[test]
fn an_animation_track_can_name_a_joint_group_or_a_list_of_joints() {
    let figure = crate::util::sky();
    let clip = |tracks: &str| {
        skyshow::animation::Clip::from_str(
            "t",
            std::path::Path::new("t.yaml"),
            &format!("duration_s: 1.0\ntracks:\n{tracks}"),
            &figure,
        )
    };
    let keys = "[{t_s: 0.0, value_rad: 0.5}, {t_s: 1.0, value_rad: 1.0}]";
    let c = clip(&format!("  left_fingers: {keys}\n")).unwrap();
    let fingers: Vec<&str> = figure
        .joints
        .iter()
        .filter(|j| j.group == skyshow::figure::JointGroup::LeftFingers)
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(fingers.len(), 5);
    assert_eq!(c.tracks.len(), 5);
    let c = clip(&format!("  \"l_index, l_middle\": {keys}\n")).unwrap();
    assert_eq!(c.tracks.len(), 2);
    // One joint, two tracks; a name that is neither.
    let e = clip(&format!("  left_fingers: {keys}\n  l_index: {keys}\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("l_index has two tracks, `l_index` and `left_fingers`"),
        "{e}"
    );
    let e = clip(&format!("  \"l_index, l_nose\": {keys}\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("names `l_nose` in `l_index, l_nose`"), "{e}");
    // A value outside a member's limits is said for that joint.
    let e = clip("  left_fingers: [{t_s: 0.0, value_rad: 1.6}]\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("l_thumb = 1.6 rad is outside its limits"), "{e}");
}

#[test]
fn a_show_in_the_old_form_still_loads() {
    // The catch show as it was before groups and flags: yes/no as a
    // fraction, every transition written in its state.
    let s = Sandbox::new();
    std::fs::copy(repo().join("tests/old_shows/catch.yaml"), s.show()).unwrap();
    let show = Show::load(&s.show()).unwrap_or_else(|d| panic!("{d}"));
    assert!(show.groups.is_empty());
    assert_eq!(show.states["wait"].on.len(), 3);
    // The old form has the parameter it never used; check says so.
    assert!(
        show.warnings
            .to_string()
            .contains("parameter `catch_timeout_s` is never used"),
        "{}",
        show.warnings
    );
    // The same transitions as the new form, state by state, in the same
    // order (the new form writes the shared ones once).
    let new = Show::load(&repo().join("shows/catch.yaml")).unwrap();
    let targets = |s: &skyshow::show::State| -> Vec<(String, Vec<String>)> {
        s.on.iter()
            .map(|t| (format!("{:?}", t.trigger), t.to.clone()))
            .collect()
    };
    for (name, st) in &show.states {
        let (mut old, mut now) = (targets(st), targets(&new.states[name]));
        // The misses' first transition, to `dismayed` after three in a
        // row, is new (issue 31: vars), and so is `holding`'s
        // `ball_dropped`, which replaced `to_throw`'s `ball_below_plane`
        // (issue 31: the held ball); the rest is as it was.
        if ["missed", "missed_behind"].contains(&name.as_str()) {
            now.retain(|(_, to)| to != &["dismayed".to_string()]);
        }
        now.retain(|(trigger, _)| trigger != "Event(\"ball_dropped\")");
        if name == "to_throw" {
            // (Its groups' `ball_behind` and `ball_lost` came before its own
            // `ball_below_plane`, the one order the groups changed; with that
            // transition gone the order is the old one again.)
            old.retain(|(trigger, _)| trigger != "Event(\"ball_below_plane\")");
        }
        assert_eq!(old, now, "state `{name}`");
    }
}
