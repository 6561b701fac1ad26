//! The graph laid out by Graphviz's `dot`: the [`Graph`] written as DOT
//! text (open groups as clusters, nodes and edges under ids of our own, so
//! no name from a show is ever a DOT identifier; every label a quoted,
//! escaped string), `dot -Tjson0` run as a child process, and its answer
//! (node positions and sizes, cluster boxes, edge splines and the places
//! dot chose for the edge labels, which it keeps apart from each other and
//! from the boxes) read back into a [`Layout`] in px, y pointing down.
//!
//! The child is bounded every way: it gets [`DOT_TIME_LIMIT`] (then it and
//! its process group are killed), at most [`OUTPUT_BYTES`] of its answer
//! are read, and nothing here waits on it without a deadline. The program
//! is `dot` on the `PATH`, or the one [`DOT_ENV`] names.

use std::ffi::OsString;
use std::io::{Read, Write};
use std::os::unix::process::CommandExt as _;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::svg::{LABEL_FONT_PX, STATE_FONT_PX};
use super::{Drawn, EdgePath, Engine, Graph, GroupBox, Layout, NodeBox};

/// How long dot may take before the built-in layout is used instead. A
/// 30-state show takes dot about 0.1 s (docs/BENCHMARKS.md).
pub const DOT_TIME_LIMIT: Duration = Duration::from_secs(2);

/// The environment variable naming the dot program to run instead of
/// `dot` on the `PATH` (for an installation elsewhere; the tests use it to
/// stand in a missing, slow or broken dot).
pub const DOT_ENV: &str = "SKYSHOW_DOT";

/// The most of dot's answer read (a 30-state show's is about 40 kB).
const OUTPUT_BYTES: u64 = 16 << 20;
/// The most of dot's complaints kept.
const STDERR_BYTES: u64 = 16 << 10;
/// dot measures text a little larger than the drawing writes it, so the
/// room it keeps fits a browser's font too.
const FONT_SLACK: f64 = 1.1;
/// Space around the drawing, px.
const MARGIN_PX: f64 = 12.0;
/// The distance between the lines of a label dot laid out (its font size,
/// with the slack, and dot's line spacing of 1.2), px.
const LINE_PX: f64 = LABEL_FONT_PX * FONT_SLACK * 1.2;

/// Why dot did not lay the graph out.
#[derive(Debug, thiserror::Error)]
pub enum DotError {
    #[error(
        "Graphviz's `{program}` is not installed (Debian's package `graphviz`; {DOT_ENV} names another program)"
    )]
    Missing { program: String },
    #[error("`{program}` could not be started: {source}")]
    Start {
        program: String,
        source: std::io::Error,
    },
    #[error("`{program}` took longer than {limit_s} s and was stopped")]
    TimedOut { program: String, limit_s: f64 },
    #[error("`{program}` failed ({status}): {stderr}")]
    Failed {
        program: String,
        status: String,
        stderr: String,
    },
    #[error("`{program}` answered more than {OUTPUT_BYTES} bytes")]
    TooLong { program: String },
    #[error("`{program}`'s answer could not be read: {why}")]
    Answer { program: String, why: String },
}

/// `graph` laid out by dot within `limit`.
pub(super) fn layout(graph: &Graph, limit: Duration) -> Result<Layout, DotError> {
    let program: OsString = std::env::var_os(DOT_ENV)
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "dot".into());
    let name = program.to_string_lossy().into_owned();
    let text = to_layout_dot(graph);
    let answer = run(&program, &name, &text, limit)?;
    let json: Value = serde_json::from_slice(&answer).map_err(|e| DotError::Answer {
        program: name.clone(),
        why: e.to_string(),
    })?;
    read_answer(graph, &json).map_err(|why| DotError::Answer { program: name, why })
}

/// Text for inside a DOT quoted string: quotes and backslashes escaped
/// (dot reads `\\` in a label as one backslash, and no other escape is
/// left for it to read), line breaks and control characters dropped.
pub(super) fn quoted(text: &str) -> String {
    format!("\"{}\"", crate::show::graph::dot_escape(text))
}

/// The group box a bundle leaves from: its edges' common one, if they all
/// are one group's transitions (else they leave from the node, and a
/// group's transition says `(all of GROUP)`).
fn bundle_box(bundle: &[usize], edges: &[super::DrawnEdge]) -> Option<usize> {
    let lead = edges.get(*bundle.first()?)?;
    let first = lead.from_group?;
    bundle
        .iter()
        .all(|&i| edges[i].from_group == Some(first) && edges[i].tail == lead.tail)
        .then_some(first)
}

/// The DOT text dot lays out: node `nI` is drawn node I, edge `eK` drawn
/// edge K, cluster `cluster_gJ` open group J.
pub(super) fn to_layout_dot(graph: &Graph) -> String {
    let nodes = graph.drawn_nodes();
    let edges = graph.drawn_edges(&nodes);
    let mut s = String::from("digraph skyshow {\n");
    s += "  graph [rankdir=LR, compound=true, nodesep=0.35, ranksep=0.55, pad=0.1, fontname=\"Helvetica\"];\n";
    s += &format!(
        "  node [shape=box, style=rounded, fontname=\"Helvetica\", fontsize={:.1}, height=0.45, margin=\"0.14,0.05\"];\n",
        STATE_FONT_PX * FONT_SLACK
    );
    s += &format!(
        "  edge [fontname=\"Helvetica\", fontsize={:.1}];\n",
        LABEL_FONT_PX * FONT_SLACK
    );
    // Each open group's cluster, its open groups and its nodes inside.
    let parent_of_node = |n: &Drawn| match n {
        Drawn::State(i) => graph.states[*i].group.clone(),
        Drawn::Folded(i) => graph.groups[*i].parent.clone(),
    };
    fn cluster(
        graph: &Graph,
        at: Option<&str>,
        nodes: &[Drawn],
        parent_of_node: &dyn Fn(&Drawn) -> Option<String>,
        depth: usize,
        s: &mut String,
    ) {
        let pad = "  ".repeat(depth + 1);
        for (k, n) in nodes.iter().enumerate() {
            if parent_of_node(n).as_deref() == at {
                let (_, text) = graph.node_text(n);
                s.push_str(&format!(
                    "{pad}n{k} [id=\"n{k}\", label={}];\n",
                    quoted(&text)
                ));
            }
        }
        if depth > graph.groups.len() {
            return;
        }
        for (j, g) in graph.groups.iter().enumerate() {
            if g.parent.as_deref() == at && graph.open(j) {
                s.push_str(&format!(
                    "{pad}subgraph cluster_g{j} {{\n{pad}  id=\"g{j}\"; label={}; fontsize={:.1}; style=\"rounded,dashed\";\n",
                    quoted(&format!("▾ {}", g.name)),
                    11.0 * FONT_SLACK
                ));
                cluster(graph, Some(&g.name), nodes, parent_of_node, depth + 1, s);
                s.push_str(&format!("{pad}}}\n"));
            }
        }
    }
    cluster(graph, None, &nodes, &parent_of_node, 0, &mut s);
    for (k, bundle) in bundles(&edges).iter().enumerate() {
        let d = &edges[bundle[0]];
        let from_box = bundle_box(bundle, &edges);
        let mut tail = match from_box {
            Some(g) => format!(", ltail=cluster_g{g}"),
            None => String::new(),
        };
        if bundle.iter().any(|&i| edges[i].tail != d.tail) {
            tail += ", dir=both";
        }
        // One line per edge of the bundle (`\n` centres each line).
        let lines: Vec<String> = bundle
            .iter()
            .map(|&i| {
                let q = quoted(&graph.edge_label(&edges[i], from_box.is_some()));
                q[1..q.len() - 1].to_string()
            })
            .collect();
        s += &format!(
            "  n{} -> n{} [id=\"e{k}\", label=\"{}\"{tail}];\n",
            d.tail,
            d.head,
            lines.join("\\n")
        );
    }
    s + "}\n"
}

/// The drawn edges (indexes) dot gets as one edge: those between the same
/// two nodes, either way, in order. dot 2.43 may route parallel or
/// opposite edges along one spline with their labels at one place; as one
/// edge (arrows at both ends if it goes both ways) with a label of one
/// line each, their labels are stacked apart.
fn bundles(edges: &[super::DrawnEdge]) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut at = std::collections::BTreeMap::<(usize, usize), usize>::new();
    for (i, d) in edges.iter().enumerate() {
        let key = (d.tail.min(d.head), d.tail.max(d.head));
        match at.get(&key) {
            Some(&b) => out[b].push(i),
            None => {
                at.insert(key, out.len());
                out.push(vec![i]);
            }
        }
    }
    out
}

/// Runs `program -Tjson0` on `input`, at most `limit`, and gives its
/// answer.
fn run(program: &OsString, name: &str, input: &str, limit: Duration) -> Result<Vec<u8>, DotError> {
    let deadline = Instant::now() + limit;
    let mut child = Command::new(program)
        .arg("-Tjson0")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        // Its own process group, so a stop reaches whatever it started.
        .process_group(0)
        .spawn()
        .map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => DotError::Missing {
                program: name.to_string(),
            },
            _ => DotError::Start {
                program: name.to_string(),
                source,
            },
        })?;
    let (tx, rx) = std::sync::mpsc::channel::<(bool, std::io::Result<Vec<u8>>)>();
    if let Some(mut stdin) = child.stdin.take() {
        let input = input.to_string();
        // Dropping the pipe at the end tells dot the graph is whole.
        std::thread::spawn(move || {
            let _ = stdin.write_all(input.as_bytes());
        });
    }
    for (is_out, pipe, cap) in [
        (
            true,
            child
                .stdout
                .take()
                .map(|p| Box::new(p) as Box<dyn Read + Send>),
            OUTPUT_BYTES,
        ),
        (
            false,
            child
                .stderr
                .take()
                .map(|p| Box::new(p) as Box<dyn Read + Send>),
            STDERR_BYTES,
        ),
    ] {
        let tx = tx.clone();
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let r = match pipe {
                Some(p) => p.take(cap + 1).read_to_end(&mut buf).map(|_| buf),
                None => Ok(buf),
            };
            let _ = tx.send((is_out, r));
        });
    }
    drop(tx);
    let stop = |child: &mut std::process::Child| {
        // SAFETY: kill(2) on the child's own process group (its id, which
        // has not been reaped yet, so it cannot have been reused).
        unsafe {
            libc::kill(-(child.id() as libc::pid_t), libc::SIGKILL);
        }
        let _ = child.kill();
        let _ = child.wait();
    };
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(2)),
            Ok(None) => {
                stop(&mut child);
                return Err(DotError::TimedOut {
                    program: name.to_string(),
                    limit_s: limit.as_secs_f64(),
                });
            }
            Err(source) => {
                stop(&mut child);
                return Err(DotError::Start {
                    program: name.to_string(),
                    source,
                });
            }
        }
    };
    // The pipes close as it exits (something it started and left running
    // could hold them: that gets what is left of the time, then a stop).
    let (mut out, mut err) = (None, None);
    while out.is_none() || err.is_none() {
        let left = deadline
            .saturating_duration_since(Instant::now())
            .max(Duration::from_millis(100));
        match rx.recv_timeout(left) {
            Ok((true, r)) => out = Some(r),
            Ok((false, r)) => err = Some(r),
            Err(_) => {
                stop(&mut child);
                return Err(DotError::TimedOut {
                    program: name.to_string(),
                    limit_s: limit.as_secs_f64(),
                });
            }
        }
    }
    let out = out.unwrap_or_else(|| Ok(Vec::new()));
    let err = err.and_then(Result::ok).unwrap_or_default();
    let out = match out {
        Ok(o) if o.len() as u64 > OUTPUT_BYTES => {
            return Err(DotError::TooLong {
                program: name.to_string(),
            });
        }
        Ok(o) => o,
        Err(source) => {
            return Err(DotError::Start {
                program: name.to_string(),
                source,
            });
        }
    };
    if !status.success() {
        let text = String::from_utf8_lossy(&err);
        return Err(DotError::Failed {
            program: name.to_string(),
            status: status.to_string(),
            stderr: text.trim().lines().take(3).collect::<Vec<_>>().join("; "),
        });
    }
    Ok(out)
}

/// `x,y` (points, y up).
fn point(text: &str) -> Option<(f64, f64)> {
    let (x, y) = text.trim().split_once(',')?;
    let p: (f64, f64) = (x.trim().parse().ok()?, y.trim().parse().ok()?);
    (p.0.is_finite() && p.1.is_finite()).then_some(p)
}

fn num(v: &Value, key: &str) -> Option<f64> {
    let n: f64 = v.get(key)?.as_str()?.trim().parse().ok()?;
    n.is_finite().then_some(n)
}

/// The id dot was given (`nI`, `eK`, `gJ`), as its number.
fn our_id(v: &Value, prefix: char) -> Option<usize> {
    v.get("id")?.as_str()?.strip_prefix(prefix)?.parse().ok()
}

/// dot's answer as a [`Layout`]: every drawn node and edge must be in it.
fn read_answer(graph: &Graph, json: &Value) -> Result<Layout, String> {
    let drawn = graph.drawn_nodes();
    let drawn_edges = graph.drawn_edges(&drawn);
    let mut nodes: Vec<Option<NodeBox>> = vec![None; drawn.len()];
    let mut groups = Vec::new();
    let objects = json
        .get("objects")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or_default();
    // Points are y up: flipped here, moved into the margin at the end.
    for o in objects {
        if let Some(j) = our_id(o, 'g') {
            let Some(g) = graph.groups.get(j) else {
                return Err(format!("a cluster g{j} it was not given"));
            };
            let bb: Vec<f64> = o
                .get("bb")
                .and_then(Value::as_str)
                .unwrap_or_default()
                .split(',')
                .filter_map(|v| v.trim().parse().ok())
                .collect();
            let [x0, y0, x1, y1] = bb[..] else {
                return Err(format!("cluster g{j} has no box"));
            };
            let lp = o
                .get("lp")
                .and_then(Value::as_str)
                .and_then(point)
                .unwrap_or(((x0 + x1) / 2.0, y1 - 8.0));
            groups.push(GroupBox {
                name: g.name.clone(),
                x_px: x0,
                y_px: -y1,
                w_px: x1 - x0,
                h_px: y1 - y0,
                label_px: (lp.0, -lp.1),
            });
        } else if let Some(k) = our_id(o, 'n') {
            let Some(n) = drawn.get(k) else {
                return Err(format!("a node n{k} it was not given"));
            };
            let (Some(pos), Some(w_in), Some(h_in)) = (
                o.get("pos").and_then(Value::as_str).and_then(point),
                num(o, "width"),
                num(o, "height"),
            ) else {
                return Err(format!("node n{k} has no place or size"));
            };
            let (name, _) = graph.node_text(n);
            let (group, folded) = match n {
                Drawn::State(s) => (graph.states[*s].group.clone(), None),
                Drawn::Folded(g) => (
                    graph.groups[*g].parent.clone(),
                    Some(graph.groups[*g].states.clone()),
                ),
            };
            nodes[k] = Some(NodeBox {
                name,
                group,
                folded,
                x_px: pos.0,
                y_px: -pos.1,
                w_px: w_in * 72.0,
                h_px: h_in * 72.0,
            });
        }
    }
    let nodes: Vec<NodeBox> = nodes
        .into_iter()
        .enumerate()
        .map(|(k, n)| n.ok_or_else(|| format!("node n{k} is missing")))
        .collect::<Result<_, _>>()?;
    let bundled = bundles(&drawn_edges);
    let mut edges: Vec<Option<EdgePath>> = vec![None; drawn_edges.len()];
    for e in json
        .get("edges")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or_default()
    {
        let Some(k) = our_id(e, 'e') else { continue };
        let Some(bundle) = bundled.get(k) else {
            return Err(format!("an edge e{k} it was not given"));
        };
        let spline = e
            .get("pos")
            .and_then(Value::as_str)
            .and_then(|p| p.split(';').next())
            .unwrap_or_default();
        let mut path = Vec::new();
        let (mut head_tip, mut tail_tip) = (None, None);
        for token in spline.split_whitespace() {
            if let Some(p) = token.strip_prefix("e,") {
                head_tip = point(p);
            } else if let Some(p) = token.strip_prefix("s,") {
                tail_tip = point(p);
            } else if let Some(p) = point(token) {
                path.push(p);
            }
        }
        if path.len() < 4 || (path.len() - 1) % 3 != 0 {
            return Err(format!("edge e{k} has no spline"));
        }
        // Each way along the spline, with a straight piece to the arrow's
        // tip at its end.
        let way = |mut pts: Vec<(f64, f64)>, tip: Option<(f64, f64)>| {
            if let (Some(tip), Some(&last)) = (tip, pts.last()) {
                pts.extend([last, tip, tip]);
            }
            pts.into_iter().map(|(x, y)| (x, -y)).collect::<Vec<_>>()
        };
        let forward_px = way(path.clone(), head_tip);
        let backward_px = way(path.into_iter().rev().collect(), tail_tip);
        let lead_tail = drawn_edges[bundle[0]].tail;
        let path_px = forward_px.clone();
        let centre_px = match e.get("lp").and_then(Value::as_str).and_then(point) {
            Some((x, y)) => (x, -y),
            None => path_px[path_px.len() / 2],
        };
        // The bundle's label is one line per edge, centred on lp.
        let n = bundle.len() as f64;
        let from_box = bundle_box(bundle, &drawn_edges).is_some();
        for (line, &i) in bundle.iter().enumerate() {
            let d = &drawn_edges[i];
            let g = &graph.edges[d.edge];
            edges[i] = Some(EdgePath {
                id: i,
                from: g.from.clone(),
                to: g.to.clone(),
                at: g.at.clone(),
                label: graph.edge_label(d, from_box),
                title: g.title.clone(),
                members: graph.edge_members(d),
                path_px: if d.tail == lead_tail {
                    forward_px.clone()
                } else {
                    backward_px.clone()
                },
                label_px: (
                    centre_px.0,
                    centre_px.1 + (line as f64 - (n - 1.0) / 2.0) * LINE_PX,
                ),
            });
        }
    }
    let edges: Vec<EdgePath> = edges
        .into_iter()
        .enumerate()
        .map(|(k, e)| e.ok_or_else(|| format!("edge e{k} is missing")))
        .collect::<Result<_, _>>()?;
    // Move everything (boxes, splines, labels with room for their text)
    // into the drawing, a margin from its top-left corner.
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut take = |x: f64, y: f64| {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    };
    for n in &nodes {
        take(n.x_px - n.w_px / 2.0, n.y_px - n.h_px / 2.0);
        take(n.x_px + n.w_px / 2.0, n.y_px + n.h_px / 2.0);
    }
    for g in &groups {
        take(g.x_px, g.y_px);
        take(g.x_px + g.w_px, g.y_px + g.h_px);
    }
    for e in &edges {
        for p in &e.path_px {
            take(p.0, p.1);
        }
        let half_px = e.label.chars().count() as f64 * LABEL_FONT_PX * 0.35;
        take(e.label_px.0 - half_px, e.label_px.1 - LABEL_FONT_PX);
        take(e.label_px.0 + half_px, e.label_px.1 + LABEL_FONT_PX);
    }
    if nodes.is_empty() {
        (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
    }
    let (dx, dy) = (MARGIN_PX - x0, MARGIN_PX - y0);
    let mut nodes = nodes;
    for n in &mut nodes {
        n.x_px += dx;
        n.y_px += dy;
    }
    for g in &mut groups {
        g.x_px += dx;
        g.y_px += dy;
        g.label_px = (g.label_px.0 + dx, g.label_px.1 + dy);
    }
    let mut edges = edges;
    for e in &mut edges {
        for p in &mut e.path_px {
            *p = (p.0 + dx, p.1 + dy);
        }
        e.label_px = (e.label_px.0 + dx, e.label_px.1 + dy);
    }
    // Outer groups first, so inner boxes are drawn over them.
    groups.sort_by(|a, b| (b.w_px * b.h_px).total_cmp(&(a.w_px * a.h_px)));
    Ok(Layout {
        nodes,
        groups,
        edges,
        initial: graph.initial.clone(),
        width_px: x1 - x0 + 2.0 * MARGIN_PX,
        height_px: y1 - y0 + 2.0 * MARGIN_PX,
        engine: Engine::Dot,
        note: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_is_a_quoted_escaped_string() {
        assert_eq!(quoted("a\"b\\c\nd"), "\"a\\\"b\\\\c d\"");
        assert_eq!(
            quoted("ball_x() < 0.9 -> {x}; // y"),
            "\"ball_x() < 0.9 -> {x}; // y\""
        );
    }

    #[test]
    fn a_spline_and_its_label_are_read_back_flipped() {
        let graph = Graph {
            initial: "a".into(),
            states: vec![
                super::super::GraphState {
                    name: "a".into(),
                    group: None,
                },
                super::super::GraphState {
                    name: "b".into(),
                    group: None,
                },
            ],
            edges: vec![super::super::GraphEdge {
                from: "a".into(),
                to: "b".into(),
                at: "x:1:1".into(),
                group: None,
                label: "go".into(),
                title: "go".into(),
            }],
            ..Default::default()
        };
        let json: Value = serde_json::from_str(
            r#"{"bb":"0,0,200,50","objects":[
                {"id":"n0","pos":"27,25","width":"0.75","height":"0.5"},
                {"id":"n1","pos":"170,25","width":"0.75","height":"0.5"}],
              "edges":[{"id":"e0","pos":"e,143,25 54,25 80,25 110,25 133,25","lp":"98,33"}]}"#,
        )
        .unwrap();
        let l = read_answer(&graph, &json).unwrap();
        assert_eq!(l.engine, Engine::Dot);
        assert_eq!(l.edges[0].path_px.len(), 7);
        // The label is above the line (y down), as dot put it.
        assert!(l.edges[0].label_px.1 < l.edges[0].path_px[0].1);
        assert!(l.nodes.iter().all(|n| n.x_px > 0.0 && n.y_px > 0.0));
        // An answer without a node it was given is refused.
        let json: Value = serde_json::from_str(r#"{"objects":[],"edges":[]}"#).unwrap();
        assert!(read_answer(&graph, &json).is_err());
    }
}
