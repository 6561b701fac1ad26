//! The state graph's layout (issue 31, item 5): Graphviz's dot with a time
//! limit, the built-in layout when dot is missing, slow or broken (with a
//! note saying which), folded groups, and, in headless Chromium, no edge
//! label over another or over a state's box on the shipped shows and on a
//! generated 30-state show; plus the page's panels no browser had checked
//! (the vars, the catching plane, the red bar's excerpt lines).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::util::{Sandbox, repo};

/// A 30-state show in `sandbox`'s shows folder: four groups (one inside
/// another), and for every state a timed transition with a guard, an
/// event, a guard-only one and a few back edges, so the labels crowd.
pub fn thirty_state_show(sandbox: &Sandbox) -> PathBuf {
    let names: Vec<String> = (0..30)
        .map(|i| match i {
            0 => "wait".to_string(),
            _ => format!("step_{i:02}_of_the_show"),
        })
        .collect();
    let mut y = String::from(
        "show: thirty\nfigure: figures/sky.yaml\ncalibration: calibration.yaml\nperception: perception.yaml\nscript: thirty.rhai\ncolors: [red]\ninitial: wait\nfallback: wait\nparams:\n  pause_s: 0.4\n\ngroups:\n",
    );
    // Groups: outer (1..=10, with inner 4..=7 inside), side (11..=17),
    // late (20..=26).
    let list = |r: std::ops::RangeInclusive<usize>| {
        r.map(|i| names[i].clone()).collect::<Vec<_>>().join(", ")
    };
    y += &format!(
        "  outer:\n    states: [{}, {}, inner]\n    on:\n      - {{event: ball_lost, to: wait}}\n",
        list(1..=3),
        list(8..=10)
    );
    y += &format!(
        "  inner:\n    states: [{}]\n    on:\n      - {{event: ball_behind, guard: \"ball_x() < 0.5\", to: {}}}\n",
        list(4..=7),
        names[12]
    );
    y += &format!(
        "  side:\n    states: [{}]\n    on:\n      - {{event: ball_dropped, to: {}}}\n",
        list(11..=17),
        names[20]
    );
    y += &format!(
        "  late:\n    states: [{}]\n    on:\n      - {{after_s: 3.0, to: wait}}\n",
        list(20..=26)
    );
    y += "\nstates:\n";
    for (i, n) in names.iter().enumerate() {
        y += &format!("  {n}:\n    on:\n");
        y += &format!(
            "      - {{after_s: pause_s, guard: \"ball_x() < 0.{}\", to: {}}}\n",
            i % 9 + 1,
            names[(i + 1) % 30]
        );
        y += &format!(
            "      - {{event: ball_incoming, to: {}}}\n",
            names[(i * 7 + 3) % 30]
        );
        y += &format!(
            "      - {{guard: \"has_catch() && time_to_catch_s() > 0.{}\", to: {}}}\n",
            i % 7 + 1,
            names[(i * 11 + 5) % 30]
        );
        if i % 3 == 0 {
            y += &format!(
                "      - {{after_s: 0.25, guard: \"ball_seen()\", to: {}}}\n",
                names[(i + 29) % 30]
            );
        }
    }
    std::fs::write(
        sandbox.path("shows/thirty.rhai"),
        "// The 30-state show's script: its guards use the readers only.\n",
    )
    .unwrap();
    let path = sandbox.path("shows/thirty.yaml");
    std::fs::write(&path, y).unwrap();
    path
}

/// The shipped shows (the YAML files in shows/ with states), copied into
/// `sandbox`.
fn shipped_shows(sandbox: &Sandbox) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(repo().join("shows"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .filter(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .any(|l| l == "states:")
        })
        .map(|p| {
            sandbox.path(&format!(
                "shows/{}",
                p.file_name().unwrap().to_str().unwrap()
            ))
        })
        .collect();
    out.sort();
    out
}

/// `skyshow graph --format svg SHOW` with `dot` standing for the dot
/// program (unset: the one on the PATH): the drawing and what it said.
fn graph_svg(show: &Path, dot: Option<&Path>) -> (String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
    c.args(["graph", "--format", "svg"]).arg(show);
    if let Some(d) = dot {
        c.env(skyshow::show::layout::DOT_ENV, d);
    }
    let out = c.output().unwrap();
    assert!(out.status.success(), "{out:?}");
    (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// An executable shell script at `path`.
fn script(path: &Path, body: &str) -> PathBuf {
    std::fs::write(path, format!("#!/bin/sh\n{body}\n")).unwrap();
    let mut perm = std::fs::metadata(path).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(path, perm).unwrap();
    path.to_path_buf()
}

fn well_formed(svg: &str) -> bool {
    let mut c = Command::new("python3")
        .args([
            "-c",
            "import sys, xml.etree.ElementTree as E; E.fromstring(sys.stdin.read())",
        ])
        .stdin(Stdio::piped())
        .spawn()
        .unwrap();
    c.stdin.take().unwrap().write_all(svg.as_bytes()).unwrap();
    c.wait().unwrap().success()
}

#[test]
fn dot_lays_the_graph_out_and_a_missing_slow_or_broken_dot_falls_back_saying_why() {
    let sandbox = Sandbox::new();
    let show_path = thirty_state_show(&sandbox);
    let show = skyshow::show::Show::load(&show_path).unwrap();
    let graph = skyshow::show::layout::Graph::of(&show);
    let (svg, said) = graph_svg(&show_path, None);
    assert!(svg.contains("data-engine=\"dot\""), "{said}");
    assert!(said.is_empty(), "{said}");
    assert_eq!(svg.matches("<g class=\"state").count(), 30);
    assert_eq!(svg.matches("class=\"edge\"").count(), graph.edges.len());
    // The four groups are boxes of their own.
    assert_eq!(svg.matches("<g class=\"group\"").count(), 4);
    assert!(well_formed(&svg));
    assert!(!svg.contains("NaN") && !svg.contains("inf"));

    let dir = sandbox.path("fake-dot");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (dir.join("no-such-dot"), "is not installed"),
        (
            script(&dir.join("slow-dot"), "exec sleep 30"),
            "took longer than 2 s and was stopped",
        ),
        (
            script(
                &dir.join("failing-dot"),
                "echo 'syntax error in line 3' >&2; exit 1",
            ),
            "failed",
        ),
        (
            script(
                &dir.join("garbled-dot"),
                "cat >/dev/null; echo '{\"objects\": []}'",
            ),
            "answer could not be read",
        ),
    ];
    for (dot, why) in &cases {
        let (svg, said) = graph_svg(&show_path, Some(dot));
        assert!(svg.contains("data-engine=\"built-in\""), "{said}");
        // The note names the show and says why, on the terminal and in the
        // drawing the page shows.
        assert!(
            said.contains("thirty.yaml") && said.contains(why) && said.contains("built-in layout"),
            "{dot:?}: {said}"
        );
        assert!(svg.contains(why), "{dot:?}");
        assert_eq!(svg.matches("<g class=\"state").count(), 30);
        assert_eq!(svg.matches("class=\"edge\"").count(), graph.edges.len());
        assert!(well_formed(&svg));
    }
    let (_, said) = graph_svg(&show_path, Some(&cases[2].0));
    assert!(said.contains("syntax error in line 3"), "{said}");
}

#[test]
fn a_folded_group_is_drawn_as_one_node_with_the_edges_that_leave_it() {
    let sandbox = Sandbox::new();
    let show = skyshow::show::Show::load(&sandbox.show()).unwrap();
    let graph = skyshow::show::layout::Graph::of(&show);
    let open = graph.layout();
    assert_eq!(
        open.engine,
        skyshow::show::layout::Engine::Dot,
        "{:?}",
        open.note
    );
    let members = &show.groups["holding"].states;
    let folded = graph.folded(["holding"]).layout();
    assert_eq!(folded.engine, skyshow::show::layout::Engine::Dot);
    let node = folded
        .nodes
        .iter()
        .find(|n| n.name == "holding")
        .expect("a node for the folded group");
    assert_eq!(node.folded.as_ref(), Some(members));
    for m in members {
        assert!(!folded.nodes.iter().any(|n| &n.name == m), "{m} is drawn");
    }
    let inside =
        |e: &skyshow::show::layout::EdgePath| members.contains(&e.from) && members.contains(&e.to);
    let crossing =
        |e: &skyshow::show::layout::EdgePath| members.contains(&e.from) != members.contains(&e.to);
    // Every edge that enters or leaves the group is still drawn (to or
    // from the folded node), and the ones inside it are gone.
    assert!(open.edges.iter().any(inside));
    assert!(!folded.edges.iter().any(inside));
    let ends = |l: &skyshow::show::layout::Layout| {
        let mut v: Vec<(String, String, String)> = l
            .edges
            .iter()
            .filter(|e| crossing(e))
            .map(|e| (e.from.clone(), e.to.clone(), e.at.clone()))
            .collect();
        v.sort();
        v
    };
    assert_eq!(ends(&open), ends(&folded));
    assert!(!ends(&open).is_empty());
    // Each of those edges ends on the folded node's box.
    for e in folded.edges.iter().filter(|e| members.contains(&e.to)) {
        let tip = e.path_px.last().unwrap();
        assert!(
            (tip.0 - node.x_px).abs() <= node.w_px / 2.0 + 2.0
                && (tip.1 - node.y_px).abs() <= node.h_px / 2.0 + 2.0,
            "{e:?} does not end on {node:?}"
        );
    }
    let svg = folded.to_svg();
    assert!(svg.contains("id=\"group-holding\" data-group=\"holding\" data-states=\""));
    // `skyshow graph --fold` draws the same; a group it does not have is
    // refused with the closest name.
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .args(["graph", "--format", "svg", "--fold", "holding,ready"])
        .arg(sandbox.show())
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout)
            .matches("class=\"state folded\"")
            .count(),
        2
    );
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .args(["graph", "--format", "svg", "--fold", "holdng"])
        .arg(sandbox.show())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("catch.yaml has no group `holdng`; did you mean `holding`?"),
        "{said}"
    );
    // A group's transition names every state it leaves, for the page to
    // mark it waiting in each.
    let ready = open
        .edges
        .iter()
        .find(|e| e.to == "catch" && e.label.starts_with("ball_incoming"))
        .expect("ready's ball_incoming");
    assert_eq!(&ready.members, &show.groups["ready"].states);
    let members = show.groups["ready"].states.join(" ");
    assert!(
        open.to_svg()
            .contains(&format!("data-members=\"{members}\""))
    );
}

/// Runs tests/python/view_layout.py on `shows` (with `env` for skyshow):
/// one JSON object per show.
fn in_chromium(shows: &[PathBuf], panels: bool, env: &[(&str, &str)]) -> Vec<serde_json::Value> {
    let mut c = Command::new("python3");
    c.arg(repo().join("tests/python/view_layout.py"))
        .args(["--skyshow", env!("CARGO_BIN_EXE_skyshow")]);
    if panels {
        c.arg("--panels");
    }
    c.args(shows).envs(env.iter().copied());
    let out = c
        .output()
        .expect("python3 with websockets (.ci/test installs it)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), shows.len(), "{text}");
    for r in &rows {
        assert_eq!(r["loaded"], true, "{r}");
        assert_eq!(r["errors"], serde_json::json!([]), "{r}");
        assert_eq!(r["skyshow_panicked"], false, "{r}");
    }
    rows
}

#[test]
fn in_chromium_no_edge_label_overlaps_another_or_a_state_on_any_show_and_groups_fold() {
    let sandbox = Sandbox::new();
    let mut shows = shipped_shows(&sandbox);
    assert!(shows.len() >= 2, "{shows:?}");
    shows.push(thirty_state_show(&sandbox));
    for r in in_chromium(&shows, false, &[]) {
        assert_eq!(r["engine"], "dot", "{r}");
        assert!(r["note"].is_null(), "{r}");
        assert_eq!(r["labels"], r["edges"], "every edge has its label: {r}");
        assert_eq!(r["label_sizes_ok"], true, "{r}");
        assert_eq!(r["overlaps"], serde_json::json!([]), "{}: {r}", r["show"]);
        let groups = r["groups"].as_array().unwrap();
        let folds = r["folds"].as_array().unwrap();
        assert_eq!(folds.len(), groups.len(), "{r}");
        for f in folds {
            for key in [
                "clicked",
                "folded_shown",
                "members_hidden",
                "crossing_kept",
                "inside_gone",
                "others_kept",
                "opened_again",
            ] {
                assert_eq!(f[key], true, "{key}: {}: {f}", r["show"]);
            }
            assert_eq!(f["engine"], "dot", "{f}");
            assert_eq!(f["overlaps"], serde_json::json!([]), "{}: {f}", r["show"]);
        }
    }
}

#[test]
fn in_chromium_the_built_in_layout_piles_labels_up_which_the_check_sees() {
    // What the check above would say of the layout it replaced (the
    // built-in one, used when dot is missing): labels over labels. So the
    // check can fail, and the page says why dot was not used.
    let sandbox = Sandbox::new();
    let shows = [sandbox.show(), thirty_state_show(&sandbox)];
    let rows = in_chromium(
        &shows,
        false,
        &[(skyshow::show::layout::DOT_ENV, "/nonexistent/dot")],
    );
    for r in &rows {
        assert_eq!(r["engine"], "built-in", "{r}");
        assert!(
            r["graph_note"]
                .as_str()
                .unwrap()
                .contains("is not installed"),
            "{r}"
        );
        assert!(!r["overlaps"].as_array().unwrap().is_empty(), "{r}");
    }
    // The pile-up issue 31 saw: `after 0.25 s [..]` over another label on
    // settle's edges to missed.
    let catch = rows[0]["overlaps"].to_string();
    assert!(catch.contains("after 0.25 s [..]"), "{catch}");
}

#[test]
fn in_chromium_the_vars_the_catching_plane_and_the_red_bars_lines_show() {
    let sandbox = Sandbox::new();
    let r = in_chromium(&[sandbox.show()], true, &[]).remove(0);
    // The catch show's var with its value.
    let vars = r["vars"].as_array().unwrap();
    assert_eq!(vars.len(), 1, "{r}");
    assert_eq!(vars[0][0], "misses_in_row_count", "{r}");
    assert!(vars[0][1].as_str().unwrap().parse::<u32>().is_ok(), "{r}");
    // The plane: axes through the figure, ticks labelled, the 0.5 m bar,
    // each with ink on the canvas where app.js says it drew it, and the
    // hand target's coordinates in metres.
    let plane = &r["plane"];
    let drawn = &plane["drawn"];
    let labels: Vec<&str> = drawn["tick_labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert!(
        labels.contains(&"x 0.5") && labels.iter().any(|l| l.starts_with("y ")),
        "{plane}"
    );
    let bar = drawn["bar_px"].as_array().unwrap();
    let bar_px = bar[2].as_f64().unwrap() - bar[0].as_f64().unwrap();
    let scale = drawn["scale_px_per_m"].as_f64().unwrap();
    assert!((bar_px - 0.5 * scale).abs() < 1e-6, "{plane}");
    let ink = |key: &str| {
        let p: Vec<u64> = plane[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        // Drawn (not transparent) and grey-blue, not the region's green.
        p[3] > 0 && p[0] < 235 && p[2] >= p[1]
    };
    assert!(ink("axis_x_pixel") && ink("axis_y_pixel"), "{plane}");
    assert!(ink("bar_pixel"), "{plane}");
    assert!(
        r["hand_target_text"]
            .as_str()
            .is_some_and(|t| t.contains("hand target (")),
        "{r}"
    );
    // The red bar's code lines: each tall enough that an underscore's ink
    // (below the baseline, further than the font's own descent in DejaVu
    // Sans Mono) stays inside its line, and no line over the next. A line
    // box puts the text's ascent and descent in its middle: below the
    // baseline it has half the leading plus the descent.
    let e = &r["excerpt"];
    let (ascent, descent) = (
        e["font_ascent_px"].as_f64().unwrap(),
        e["font_descent_px"].as_f64().unwrap(),
    );
    let underscore = e["underscore_descent_px"].as_f64().unwrap();
    assert!(underscore > 0.0, "{e}");
    let lines = e["lines"].as_array().unwrap();
    assert!(lines.len() >= 3, "{e}");
    assert!(
        lines.iter().any(|l| l["text"]
            .as_str()
            .unwrap()
            .contains("wait_for_the_next_ball")),
        "{e}"
    );
    for l in lines {
        let h = l["height"].as_f64().unwrap();
        let below_px = (h - ascent - descent) / 2.0 + descent;
        assert!(
            below_px >= underscore,
            "{l}: {below_px} px below the baseline, an underscore needs {underscore}: {e}"
        );
    }
    for w in lines.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            b["top"].as_f64().unwrap()
                >= a["top"].as_f64().unwrap() + a["height"].as_f64().unwrap() - 0.01,
            "{e}"
        );
    }
    assert_eq!(e["pre_clipped"], false, "{e}");
    assert_eq!(r["cleared"], true, "{r}");
}

#[test]
fn a_reload_is_laid_out_off_the_loop_which_keeps_ticking_while_dot_runs() {
    // A dot that takes 1.5 s: the loop goes on ticking between the reload
    // and the hello with the new graph (the layout thread runs dot), where
    // it used to lay the graph out itself.
    let sandbox = Sandbox::new();
    let dir = sandbox.path("fake-dot");
    std::fs::create_dir_all(&dir).unwrap();
    let slow = script(&dir.join("slow-dot"), "sleep 1.5\nexec dot \"$@\"");
    let mut child = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("run")
        .arg(sandbox.show())
        .args([
            "--view",
            "127.0.0.1:0",
            "--no-record",
            "--status-s",
            "0",
            "--max-s",
            "120",
        ])
        .env(skyshow::show::layout::DOT_ENV, &slow)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let guard = KillOnDrop(&mut child);
    let mut out = std::io::BufReader::new(guard.0.stdout.take().unwrap());
    let port: u16 = loop {
        let mut line = String::new();
        assert!(std::io::BufRead::read_line(&mut out, &mut line).unwrap() > 0);
        if let Some(rest) = line.split("rehearsal view is at http://127.0.0.1:").nth(1) {
            break rest.trim().split('/').next().unwrap().parse().unwrap();
        }
    };
    std::thread::spawn(move || for _ in std::io::BufRead::lines(out) {});
    let (mut ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{port}/ws")).unwrap();
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
    }
    let hello = super::next(&mut ws, Duration::from_secs(20)).expect("a hello");
    assert_eq!(hello["info"]["graph_engine"], "dot", "{hello}");
    sandbox.edit("shows/catch.yaml", "settle_s: 0.25", "settle_s: 0.3");
    let reload = super::until(&mut ws, Duration::from_secs(30), |m| m["type"] == "reload")
        .expect("the reload");
    assert_eq!(reload["accepted"], true, "{reload}");
    let mut ticks = 0;
    let hello = super::until(&mut ws, Duration::from_secs(30), |m| {
        ticks += usize::from(m["type"] == "tick");
        m["type"] == "hello"
    })
    .expect("the hello with the new graph");
    assert_eq!(hello["info"]["version"], 1, "{hello}");
    assert_eq!(hello["info"]["graph_engine"], "dot");
    assert!(ticks > 0, "no tick while dot ran");
}

struct KillOnDrop<'a>(&'a mut std::process::Child);

impl Drop for KillOnDrop<'_> {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The figures of docs/BENCHMARKS.md ("The graph layout"): how long each
/// layout takes (the median of 20), printed, not asserted (the machine is
/// noisy). `cargo test --test integration -- --ignored --nocapture
/// view::graph::layout_times`.
#[test]
#[ignore]
fn layout_times() {
    let sandbox = Sandbox::new();
    let mut shows = shipped_shows(&sandbox);
    shows.push(thirty_state_show(&sandbox));
    let median_ms = |f: &dyn Fn() -> skyshow::show::layout::Layout| {
        let mut t: Vec<f64> = (0..20)
            .map(|_| {
                let start = std::time::Instant::now();
                std::hint::black_box(f());
                start.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    for p in &shows {
        let show = skyshow::show::Show::load(p).unwrap();
        let graph = skyshow::show::layout::Graph::of(&show);
        let dot = median_ms(&|| graph.layout());
        let layered = median_ms(&|| graph.layout_layered());
        let svg = median_ms(&|| {
            let l = graph.layout_layered();
            std::hint::black_box(l.to_svg());
            l
        }) - layered;
        println!(
            "{}: {} states, {} edges, {} groups: dot {dot:.1} ms, built-in {layered:.3} ms, svg {svg:.3} ms",
            p.file_name().unwrap().to_string_lossy(),
            graph.states.len(),
            graph.edges.len(),
            graph.groups.len()
        );
    }
}
