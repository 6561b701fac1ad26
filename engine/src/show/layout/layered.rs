//! The hand-written layered layout, the fallback when Graphviz's `dot` is
//! not usable (`mod.rs` says when).
//!
//! Left to right: a node's column is its distance from the initial state
//! (nodes no path reaches come last), the nodes of a column are ordered by
//! a few barycentre sweeps so edges cross less, and each edge is one cubic
//! Bézier labelled at its middle. Edges going back or within a column bend
//! around; parallel edges fan out. Labels are not kept apart: they may
//! overlap, which is why dot is preferred.

use std::collections::VecDeque;

use super::{Drawn, EdgePath, Engine, Graph, Layout, NodeBox};

const COLUMN_PX: f64 = 190.0;
const ROW_PX: f64 = 70.0;
const MARGIN_PX: f64 = 40.0;
const BOX_H_PX: f64 = 32.0;
const CHAR_PX: f64 = 7.4;

/// `graph` laid out in columns from the initial state.
pub(super) fn layout(graph: &Graph) -> Layout {
    let drawn = graph.drawn_nodes();
    let drawn_edges = graph.drawn_edges(&drawn);
    let n = drawn.len();
    let mut out_edges: Vec<Vec<usize>> = vec![Vec::new(); n];
    for d in &drawn_edges {
        out_edges[d.tail].push(d.head);
    }
    let start = graph
        .states
        .iter()
        .position(|s| s.name == graph.initial)
        .and_then(|i| graph.node_of(&drawn, &graph.states[i].name));
    // Columns: breadth-first distance from the initial state.
    let mut column: Vec<Option<usize>> = vec![None; n];
    let mut seen_order = Vec::new();
    if let Some(start) = start {
        column[start] = Some(0);
        let mut queue = VecDeque::from([start]);
        while let Some(i) = queue.pop_front() {
            seen_order.push(i);
            for &j in &out_edges[i] {
                if column[j].is_none() {
                    column[j] = column[i].map(|c| c + 1);
                    queue.push_back(j);
                }
            }
        }
    }
    let last = column.iter().flatten().max().map_or(0, |c| c + 1);
    for (i, c) in column.iter_mut().enumerate() {
        if c.is_none() {
            *c = Some(last);
            seen_order.push(i);
        }
    }
    let column: Vec<usize> = column.into_iter().map(|c| c.unwrap_or(0)).collect();
    let columns = column.iter().max().map_or(1, |c| c + 1);
    let mut rows: Vec<Vec<usize>> = vec![Vec::new(); columns];
    for &i in &seen_order {
        rows[column[i]].push(i);
    }
    // Barycentre sweeps: each node moves toward its neighbours' rows.
    let neighbours: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            let mut nb: Vec<usize> = out_edges[i].clone();
            nb.extend((0..n).filter(|&k| out_edges[k].contains(&i)));
            nb.retain(|&k| k != i);
            nb
        })
        .collect();
    for _ in 0..6 {
        let place: Vec<f64> = {
            let mut p = vec![0.0; n];
            for r in &rows {
                for (k, &i) in r.iter().enumerate() {
                    p[i] = k as f64 - (r.len() as f64 - 1.0) / 2.0;
                }
            }
            p
        };
        for r in rows.iter_mut().skip(1) {
            let key = |i: usize| {
                let nb = &neighbours[i];
                if nb.is_empty() {
                    place[i]
                } else {
                    nb.iter().map(|&k| place[k]).sum::<f64>() / nb.len() as f64
                }
            };
            r.sort_by(|&a, &b| key(a).total_cmp(&key(b)));
        }
    }
    let tallest = rows.iter().map(Vec::len).max().unwrap_or(1);
    let height_px = 2.0 * MARGIN_PX + tallest as f64 * ROW_PX;
    let mut nodes: Vec<Option<NodeBox>> = vec![None; n];
    for (c, r) in rows.iter().enumerate() {
        let top = MARGIN_PX + (tallest - r.len()) as f64 * ROW_PX / 2.0;
        for (k, &i) in r.iter().enumerate() {
            let (name, text) = graph.node_text(&drawn[i]);
            let (group, folded) = match &drawn[i] {
                Drawn::State(s) => (graph.states[*s].group.clone(), None),
                Drawn::Folded(g) => (
                    graph.groups[*g].parent.clone(),
                    Some(graph.groups[*g].states.clone()),
                ),
            };
            nodes[i] = Some(NodeBox {
                name,
                group,
                folded,
                x_px: MARGIN_PX + COLUMN_PX / 2.0 + c as f64 * COLUMN_PX,
                y_px: top + ROW_PX / 2.0 + k as f64 * ROW_PX,
                w_px: (text.chars().count() as f64 * CHAR_PX + 24.0).min(COLUMN_PX - 30.0),
                h_px: BOX_H_PX,
            });
        }
    }
    // Every node has a column, so every slot is filled.
    let nodes: Vec<NodeBox> = nodes.into_iter().flatten().collect();
    let width_px = 2.0 * MARGIN_PX + columns as f64 * COLUMN_PX;
    let mut edges = Vec::new();
    let mut parallel = std::collections::BTreeMap::<(usize, usize), usize>::new();
    for d in &drawn_edges {
        let (Some(a), Some(b)) = (nodes.get(d.tail), nodes.get(d.head)) else {
            continue;
        };
        let e = &graph.edges[d.edge];
        let k = parallel.entry((d.tail, d.head)).or_default();
        let [p0, p1, p2, p3] = curve(a, b, *k, height_px);
        *k += 1;
        // The label sits at the curve's middle (t = 0.5).
        let mx = (p0.0 + 3.0 * p1.0 + 3.0 * p2.0 + p3.0) / 8.0;
        let my = (p0.1 + 3.0 * p1.1 + 3.0 * p2.1 + p3.1) / 8.0;
        edges.push(EdgePath {
            id: edges.len(),
            from: e.from.clone(),
            to: e.to.clone(),
            at: e.at.clone(),
            label: graph.edge_label(d, false),
            title: e.title.clone(),
            members: graph.edge_members(d),
            path_px: vec![p0, p1, p2, p3],
            label_px: (mx, my - 7.0),
        });
    }
    Layout {
        nodes,
        groups: Vec::new(),
        edges,
        initial: graph.initial.clone(),
        width_px,
        height_px,
        engine: Engine::Layered,
        note: None,
    }
}

/// The `k`-th edge from box `a` to box `b`.
fn curve(a: &NodeBox, b: &NodeBox, k: usize, height_px: f64) -> [(f64, f64); 4] {
    let fan = k as f64 * 14.0;
    if a.name == b.name {
        // A loop over the box's top.
        let (x, y) = (a.x_px, a.y_px - a.h_px / 2.0);
        return [
            (x - 12.0, y),
            (x - 30.0 - fan, y - 40.0 - fan),
            (x + 30.0 + fan, y - 40.0 - fan),
            (x + 12.0, y),
        ];
    }
    if b.x_px > a.x_px {
        let start = (a.x_px + a.w_px / 2.0, a.y_px + fan * 0.3);
        let end = (b.x_px - b.w_px / 2.0, b.y_px + fan * 0.3);
        let dx = (end.0 - start.0) / 2.0;
        return [
            start,
            (start.0 + dx, start.1 + fan),
            (end.0 - dx, end.1 + fan),
            end,
        ];
    }
    // Back or within a column: leave and arrive on the bottom (or the
    // top, in the upper half), bulging away from the boxes between.
    let below = (a.y_px + b.y_px) / 2.0 >= height_px / 2.0 - 1.0;
    let side = if below { 1.0 } else { -1.0 };
    let start = (a.x_px - 10.0, a.y_px + side * a.h_px / 2.0);
    let end = (b.x_px + 10.0, b.y_px + side * b.h_px / 2.0);
    let bulge = side * (45.0 + fan + (a.x_px - b.x_px).abs() * 0.12);
    [
        start,
        (start.0, start.1 + bulge),
        (end.0, end.1 + bulge),
        end,
    ]
}
