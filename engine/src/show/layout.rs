//! The state graph laid out and drawn as SVG (`skyshow graph --format svg`
//! and the rehearsal view, which highlights the running state on the same
//! drawing).
//!
//! The layout is layered, left to right: a state's column is its distance
//! from the initial state (states no path reaches come last), the states of
//! a column are ordered by a few barycentre sweeps so edges cross less, and
//! each transition target is one curved edge labelled with its trigger.
//! Edges going back or within a column bend around; parallel edges fan
//! out. Every element carries an id the view can find: `state-NAME` for a
//! state, `edge-N` for an edge, with the transition's place in the show
//! (`data-at`, `file:line:col`) and its ends.

use std::collections::{BTreeMap, VecDeque};
use std::fmt::Write as _;

use super::{Show, Transition};

/// A state's box.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeBox {
    pub name: String,
    /// The group it is in, written under the box.
    pub group: Option<String>,
    /// The box's centre, px.
    pub x_px: f64,
    pub y_px: f64,
    pub w_px: f64,
    pub h_px: f64,
}

/// One edge: a transition to one of its targets.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgePath {
    pub id: usize,
    pub from: String,
    pub to: String,
    /// Where the transition is written (`file:line:col`).
    pub at: String,
    /// The trigger, short (`ball_incoming`, `after 2 s`, `when`).
    pub label: String,
    /// The trigger with its guard, whole.
    pub title: String,
    /// Start, two control points, end (a cubic Bézier), px.
    pub curve_px: [(f64, f64); 4],
}

/// A laid-out state graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub nodes: Vec<NodeBox>,
    pub edges: Vec<EdgePath>,
    pub initial: String,
    pub width_px: f64,
    pub height_px: f64,
}

const COLUMN_PX: f64 = 190.0;
const ROW_PX: f64 = 70.0;
const MARGIN_PX: f64 = 40.0;
const BOX_H_PX: f64 = 32.0;
const CHAR_PX: f64 = 7.4;
/// Labels longer than this are cut (the whole text is the edge's title).
const LABEL_CHARS: usize = 26;

impl Show {
    /// The state graph laid out in columns from the initial state.
    pub fn layout(&self) -> Layout {
        let names: Vec<&str> = self.states.keys().map(String::as_str).collect();
        let index: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (*n, i)).collect();
        let mut out_edges: Vec<Vec<usize>> = vec![Vec::new(); names.len()];
        for (i, st) in self.states.values().enumerate() {
            for t in &st.on {
                for to in &t.to {
                    if let Some(&j) = index.get(to.as_str()) {
                        out_edges[i].push(j);
                    }
                }
            }
        }
        // Columns: breadth-first distance from the initial state.
        let mut column: Vec<Option<usize>> = vec![None; names.len()];
        let mut seen_order = Vec::new();
        if let Some(&start) = index.get(self.initial.as_str()) {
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
        // Barycentre sweeps: each state moves toward its neighbours' rows.
        let neighbours: Vec<Vec<usize>> = (0..names.len())
            .map(|i| {
                let mut n: Vec<usize> = out_edges[i].clone();
                n.extend((0..names.len()).filter(|&k| out_edges[k].contains(&i)));
                n.retain(|&k| k != i);
                n
            })
            .collect();
        for _ in 0..6 {
            let place: Vec<f64> = {
                let mut p = vec![0.0; names.len()];
                for r in &rows {
                    for (k, &i) in r.iter().enumerate() {
                        p[i] = k as f64 - (r.len() as f64 - 1.0) / 2.0;
                    }
                }
                p
            };
            for r in rows.iter_mut().skip(1) {
                let key = |i: usize| {
                    let n = &neighbours[i];
                    if n.is_empty() {
                        place[i]
                    } else {
                        n.iter().map(|&k| place[k]).sum::<f64>() / n.len() as f64
                    }
                };
                r.sort_by(|&a, &b| key(a).total_cmp(&key(b)));
            }
        }
        let tallest = rows.iter().map(Vec::len).max().unwrap_or(1);
        let height_px = 2.0 * MARGIN_PX + tallest as f64 * ROW_PX;
        let mut nodes: Vec<Option<NodeBox>> = vec![None; names.len()];
        for (c, r) in rows.iter().enumerate() {
            let top = MARGIN_PX + (tallest - r.len()) as f64 * ROW_PX / 2.0;
            for (k, &i) in r.iter().enumerate() {
                nodes[i] = Some(NodeBox {
                    name: names[i].to_string(),
                    group: self.states.get(names[i]).and_then(|s| s.group.clone()),
                    x_px: MARGIN_PX + COLUMN_PX / 2.0 + c as f64 * COLUMN_PX,
                    y_px: top + ROW_PX / 2.0 + k as f64 * ROW_PX,
                    w_px: (names[i].chars().count() as f64 * CHAR_PX + 24.0).min(COLUMN_PX - 30.0),
                    h_px: BOX_H_PX,
                });
            }
        }
        let nodes: Vec<NodeBox> = nodes.into_iter().flatten().collect();
        let width_px = 2.0 * MARGIN_PX + columns as f64 * COLUMN_PX;
        let mut edges = Vec::new();
        let mut parallel: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for (i, st) in self.states.values().enumerate() {
            for t in &st.on {
                // A group's transition is drawn once, from its first member.
                if let Some(g) = &t.group
                    && self.groups.get(g).and_then(|m| m.states.first()) != Some(&st.name)
                {
                    continue;
                }
                for to in &t.to {
                    let Some(&j) = index.get(to.as_str()) else {
                        continue;
                    };
                    let k = parallel.entry((i, j)).or_default();
                    let curve_px = curve(&nodes[i], &nodes[j], *k, height_px);
                    *k += 1;
                    edges.push(EdgePath {
                        id: edges.len(),
                        from: st.name.clone(),
                        to: to.clone(),
                        at: t.at.clone(),
                        label: match &t.group {
                            Some(g) => format!("{} (all of {g})", short_label(t)),
                            None => short_label(t),
                        },
                        title: super::graph::label(t),
                        curve_px,
                    });
                }
            }
        }
        Layout {
            nodes,
            edges,
            initial: self.initial.clone(),
            width_px,
            height_px,
        }
    }

    /// The state graph as a standalone SVG drawing.
    pub fn to_svg(&self) -> String {
        self.layout().to_svg()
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

/// The trigger without its guard, for along the edge.
fn short_label(t: &Transition) -> String {
    let mut l = t.trigger.text("catch");
    if t.guard.is_some() {
        l.push_str(" [..]");
    }
    if l.chars().count() > LABEL_CHARS {
        l = l.chars().take(LABEL_CHARS - 1).collect::<String>() + "…";
    }
    l
}

/// Text for inside an SVG element or attribute.
pub fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

impl Layout {
    /// The drawing, with the ids the view highlights.
    pub fn to_svg(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"state-graph\" viewBox=\"0 0 {w:.0} {h:.0}\" width=\"{w:.0}\" height=\"{h:.0}\" font-family=\"sans-serif\" font-size=\"12\">",
            w = self.width_px,
            h = self.height_px
        );
        s.push_str(concat!(
            "<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\">",
            "<path d=\"M 0 0 L 10 5 L 0 10 z\" fill=\"context-stroke\"/></marker></defs>\n"
        ));
        for e in &self.edges {
            let [p0, p1, p2, p3] = e.curve_px;
            // The label sits at the curve's middle (t = 0.5).
            let mx = (p0.0 + 3.0 * p1.0 + 3.0 * p2.0 + p3.0) / 8.0;
            let my = (p0.1 + 3.0 * p1.1 + 3.0 * p2.1 + p3.1) / 8.0;
            let _ = writeln!(
                s,
                "<g class=\"edge\" id=\"edge-{id}\" data-from=\"{from}\" data-to=\"{to}\" data-at=\"{at}\"><title>{title} ({at})</title>\
                 <path d=\"M {:.1} {:.1} C {:.1} {:.1}, {:.1} {:.1}, {:.1} {:.1}\" fill=\"none\" stroke=\"#778\" stroke-width=\"1.4\" marker-end=\"url(#arrow)\"/>\
                 <text x=\"{mx:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"10\" fill=\"#445\">{label}</text></g>",
                p0.0,
                p0.1,
                p1.0,
                p1.1,
                p2.0,
                p2.1,
                p3.0,
                p3.1,
                my - 3.0,
                id = e.id,
                from = xml_escape(&e.from),
                to = xml_escape(&e.to),
                at = xml_escape(&e.at),
                title = xml_escape(&e.title),
                label = xml_escape(&e.label),
            );
        }
        for n in &self.nodes {
            let initial = n.name == self.initial;
            let _ = writeln!(
                s,
                "<g class=\"state{extra}\" id=\"state-{name}\" data-state=\"{name}\"><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"9\" fill=\"#f4f6fb\" stroke=\"#334\" stroke-width=\"{sw}\"/>\
                 <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"central\">{name}</text>{group}</g>",
                n.x_px - n.w_px / 2.0,
                n.y_px - n.h_px / 2.0,
                n.w_px,
                n.h_px,
                n.x_px,
                n.y_px,
                extra = if initial { " initial" } else { "" },
                sw = if initial { 2.5 } else { 1.2 },
                name = xml_escape(&n.name),
                group = match &n.group {
                    Some(g) => format!(
                        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"9\" fill=\"#669\">{}</text>",
                        n.x_px,
                        n.y_px + n.h_px / 2.0 + 10.0,
                        xml_escape(g)
                    ),
                    None => String::new(),
                },
            );
        }
        s + "</svg>\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_from_the_show_cannot_break_the_drawing() {
        assert_eq!(
            xml_escape("ball_x() < 0.9 && \"a\"\n"),
            "ball_x() &lt; 0.9 &amp;&amp; &quot;a&quot; "
        );
    }
}
