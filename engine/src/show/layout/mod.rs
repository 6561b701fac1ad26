//! The state graph laid out and drawn as SVG (`skyshow graph --format svg`
//! and the rehearsal view, which highlights the running state on the same
//! drawing).
//!
//! Input: a [`Graph`], the plain data of what is drawn (states, groups,
//! one edge per transition target), taken from a loaded [`Show`] in a few
//! microseconds so the loop can hand it to another thread. Some groups may
//! be folded ([`Graph::folded`]): a folded group is drawn as one node, the
//! edges into and out of its states end on it, the edges inside it go.
//!
//! Output: a [`Layout`] in px, drawn by `svg.rs`. Two engines fill it:
//! Graphviz's `dot` (`dot.rs`: DOT text out, `dot -Tjson0` run as a child
//! process with a hard time limit, positions, splines and edge-label
//! places read back), and, when `dot` is not usable (not installed, too
//! slow, failed), the hand-written layered layout (`layered.rs`), with a
//! note saying why. Either way the drawing carries the same ids:
//! `state-NAME` and `data-state` for a state, `edge-N` with `data-at`,
//! `data-from` and `data-to` (the transition's own ends, also when a fold
//! moves where the edge is drawn; `data-members`, for a group's
//! transition, the states it leaves) for an edge, `group-NAME` and
//! `data-group` for a group's box or its folded node.

mod dot;
mod layered;
mod svg;

use std::collections::BTreeSet;
use std::time::Duration;

pub use dot::{DOT_ENV, DOT_TIME_LIMIT, DotError};
pub use svg::xml_escape;

use super::{Show, Transition};

/// A state's box, or a folded group's node.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeBox {
    /// The state's name (a folded group's: the group's).
    pub name: String,
    /// The group it is in directly, written under the box by the layered
    /// layout (dot draws the group's box around it instead).
    pub group: Option<String>,
    /// For a folded group's node: the states inside it, in the order
    /// written.
    pub folded: Option<Vec<String>>,
    /// The box's centre and size, px.
    pub x_px: f64,
    pub y_px: f64,
    pub w_px: f64,
    pub h_px: f64,
}

/// An open group's box (dot only: the layered layout has no boxes).
#[derive(Debug, Clone, PartialEq)]
pub struct GroupBox {
    pub name: String,
    /// Top-left corner and size, px.
    pub x_px: f64,
    pub y_px: f64,
    pub w_px: f64,
    pub h_px: f64,
    /// Where its name is written (centre), px.
    pub label_px: (f64, f64),
}

/// One edge: a transition to one of its targets.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgePath {
    pub id: usize,
    /// The transition's own ends (states), whatever node it is drawn from.
    pub from: String,
    pub to: String,
    /// Where the transition is written (`file:line:col`).
    pub at: String,
    /// The trigger, short (`ball_incoming`, `after 2 s`, `when`).
    pub label: String,
    /// The trigger with its guard, whole.
    pub title: String,
    /// For a group's transition: every state it leaves (the group's), so
    /// the view marks it waiting in each of them.
    pub members: Vec<String>,
    /// A chain of cubic Béziers: start, then three points per piece, px.
    /// The last point is the arrow's tip.
    pub path_px: Vec<(f64, f64)>,
    /// The label's centre, px.
    pub label_px: (f64, f64),
}

/// Which engine laid the drawing out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    Dot,
    Layered,
}

impl Engine {
    pub fn name(self) -> &'static str {
        match self {
            Engine::Dot => "dot",
            Engine::Layered => "built-in",
        }
    }
}

/// A laid-out state graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub nodes: Vec<NodeBox>,
    pub groups: Vec<GroupBox>,
    pub edges: Vec<EdgePath>,
    pub initial: String,
    pub width_px: f64,
    pub height_px: f64,
    pub engine: Engine,
    /// Why the built-in layout drew it (dot missing, too slow, failed).
    pub note: Option<String>,
}

/// A state as drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphState {
    pub name: String,
    /// The group it is in directly.
    pub group: Option<String>,
}

/// A group as drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphGroup {
    pub name: String,
    /// The group it is in directly.
    pub parent: Option<String>,
    /// Every state in it, its groups' too, in the order written.
    pub states: Vec<String>,
}

/// An edge as drawn: a transition to one of its targets (a group's
/// transition once, from the group).
#[derive(Debug, Clone, PartialEq)]
pub struct GraphEdge {
    pub from: String,
    pub to: String,
    pub at: String,
    /// The group whose transition it is, if any.
    pub group: Option<String>,
    pub label: String,
    pub title: String,
}

/// What the drawing shows: the show's states, groups and edges, with the
/// groups the page has folded. Plain data (no scripts), cheap to clone
/// and to send to another thread.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Graph {
    pub initial: String,
    /// In name order.
    pub states: Vec<GraphState>,
    /// In name order.
    pub groups: Vec<GraphGroup>,
    pub edges: Vec<GraphEdge>,
    /// The groups drawn as one node.
    pub folded: BTreeSet<String>,
}

/// A node of the drawing once the folds are applied.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Drawn {
    State(usize),
    Folded(usize),
}

/// An edge of the drawing once the folds are applied: its graph edge and
/// the nodes (indexes into [`Graph::drawn_nodes`]) it is drawn between.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DrawnEdge {
    pub edge: usize,
    pub tail: usize,
    pub head: usize,
    /// A group's transition drawn from its (open) group's box.
    pub from_group: Option<usize>,
}

/// Labels longer than this are cut (the whole text is the edge's title).
const LABEL_CHARS: usize = 26;

impl Graph {
    /// The drawing's data of `show`, every group open.
    pub fn of(show: &Show) -> Graph {
        let parent_of = |g: &str| {
            show.groups
                .iter()
                .find(|(_, o)| o.members.iter().any(|m| m == g))
                .map(|(n, _)| n.clone())
        };
        let mut edges = Vec::new();
        for st in show.states.values() {
            for t in &st.on {
                // A group's transition is drawn once, from its first member.
                if let Some(g) = &t.group
                    && show.groups.get(g).and_then(|m| m.states.first()) != Some(&st.name)
                {
                    continue;
                }
                for to in &t.to {
                    if !show.states.contains_key(to) {
                        continue;
                    }
                    edges.push(GraphEdge {
                        from: st.name.clone(),
                        to: to.clone(),
                        at: t.at.clone(),
                        group: t.group.clone(),
                        label: short_label(t),
                        title: super::graph::label(t),
                    });
                }
            }
        }
        Graph {
            initial: show.initial.clone(),
            states: show
                .states
                .values()
                .map(|s| GraphState {
                    name: s.name.clone(),
                    group: s.group.clone(),
                })
                .collect(),
            groups: show
                .groups
                .iter()
                .map(|(name, g)| GraphGroup {
                    name: name.clone(),
                    parent: parent_of(name),
                    states: g.states.clone(),
                })
                .collect(),
            edges,
            folded: BTreeSet::new(),
        }
    }

    /// The same graph with these groups folded (names that are not groups
    /// are left out).
    pub fn folded<'a>(&self, groups: impl IntoIterator<Item = &'a str>) -> Graph {
        let mut g = self.clone();
        g.folded = groups
            .into_iter()
            .filter(|n| self.groups.iter().any(|g| g.name == *n))
            .map(str::to_string)
            .collect();
        g
    }

    fn group_index(&self, name: &str) -> Option<usize> {
        self.groups.iter().position(|g| g.name == name)
    }

    /// The outermost folded group that holds state `name`, if any.
    fn folded_into(&self, name: &str) -> Option<usize> {
        let start = self
            .states
            .iter()
            .find(|s| s.name == name)
            .and_then(|s| s.group.clone());
        self.outermost_folded(start)
    }

    /// The outermost folded group among `group` and the groups around it.
    fn outermost_folded(&self, group: Option<String>) -> Option<usize> {
        let mut here = group;
        let mut outermost = None;
        // Groups nest at most as deep as there are groups.
        for _ in 0..=self.groups.len() {
            let Some(g) = here else { break };
            let Some(i) = self.group_index(&g) else { break };
            if self.folded.contains(&g) {
                outermost = Some(i);
            }
            here = self.groups[i].parent.clone();
        }
        outermost
    }

    /// Whether group `i` is drawn open (neither it nor a group around it
    /// is folded).
    pub(crate) fn open(&self, i: usize) -> bool {
        self.outermost_folded(Some(self.groups[i].name.clone()))
            .is_none()
    }

    /// The nodes of the drawing: the states outside every folded group,
    /// in name order, then the outermost folded groups.
    pub(crate) fn drawn_nodes(&self) -> Vec<Drawn> {
        let mut out: Vec<Drawn> = (0..self.states.len())
            .filter(|&i| self.folded_into(&self.states[i].name).is_none())
            .map(Drawn::State)
            .collect();
        for (i, g) in self.groups.iter().enumerate() {
            if self.outermost_folded(Some(g.name.clone())) == Some(i) {
                out.push(Drawn::Folded(i));
            }
        }
        out
    }

    /// The node a state is drawn in.
    fn node_of(&self, nodes: &[Drawn], state: &str) -> Option<usize> {
        let want = match self.folded_into(state) {
            Some(g) => Drawn::Folded(g),
            None => Drawn::State(self.states.iter().position(|s| s.name == state)?),
        };
        nodes.iter().position(|n| *n == want)
    }

    /// The edges of the drawing: the edges inside a folded group go.
    pub(crate) fn drawn_edges(&self, nodes: &[Drawn]) -> Vec<DrawnEdge> {
        let mut out = Vec::new();
        for (k, e) in self.edges.iter().enumerate() {
            let (Some(tail), Some(head)) =
                (self.node_of(nodes, &e.from), self.node_of(nodes, &e.to))
            else {
                continue;
            };
            if tail == head && matches!(nodes[tail], Drawn::Folded(_)) {
                continue;
            }
            let from_group = e
                .group
                .as_deref()
                .and_then(|g| self.group_index(g))
                .filter(|&g| self.open(g));
            out.push(DrawnEdge {
                edge: k,
                tail,
                head,
                from_group,
            });
        }
        out
    }

    /// A drawn node's name and the text in its box.
    pub(crate) fn node_text(&self, n: &Drawn) -> (String, String) {
        match n {
            Drawn::State(i) => (self.states[*i].name.clone(), self.states[*i].name.clone()),
            Drawn::Folded(i) => {
                let g = &self.groups[*i];
                (
                    g.name.clone(),
                    format!("▸ {} ({} states)", g.name, g.states.len()),
                )
            }
        }
    }

    /// An edge's label as drawn: a group's transition drawn from a member
    /// (the layered layout, or a folded group around it) says so.
    /// The states a group's transition leaves (none for a state's own).
    pub(crate) fn edge_members(&self, d: &DrawnEdge) -> Vec<String> {
        self.edges[d.edge]
            .group
            .as_deref()
            .and_then(|g| self.group_index(g))
            .map(|g| self.groups[g].states.clone())
            .unwrap_or_default()
    }

    pub(crate) fn edge_label(&self, d: &DrawnEdge, boxes: bool) -> String {
        let e = &self.edges[d.edge];
        match &e.group {
            Some(g) if !(boxes && d.from_group.is_some()) => {
                format!("{} (all of {g})", e.label)
            }
            _ => e.label.clone(),
        }
    }

    /// The graph laid out: by dot if it can (within [`DOT_TIME_LIMIT`]),
    /// else by the layered layout with a note saying why.
    pub fn layout(&self) -> Layout {
        self.layout_within(DOT_TIME_LIMIT)
    }

    /// As [`Graph::layout`], giving dot at most `limit`.
    pub fn layout_within(&self, limit: Duration) -> Layout {
        match dot::layout(self, limit) {
            Ok(l) => l,
            Err(e) => {
                let mut l = layered::layout(self);
                l.note = Some(format!(
                    "laid out by skyshow's built-in layout, whose edge labels may overlap: {e}"
                ));
                l
            }
        }
    }

    /// The graph laid out by the built-in layered layout only.
    pub fn layout_layered(&self) -> Layout {
        layered::layout(self)
    }
}

impl Show {
    /// The state graph laid out (dot, or the built-in layout).
    pub fn layout(&self) -> Layout {
        Graph::of(self).layout()
    }

    /// The state graph as a standalone SVG drawing.
    pub fn to_svg(&self) -> String {
        self.layout().to_svg()
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn graph() -> Graph {
        let st = |n: &str, g: Option<&str>| GraphState {
            name: n.into(),
            group: g.map(Into::into),
        };
        let e = |f: &str, t: &str, g: Option<&str>| GraphEdge {
            from: f.into(),
            to: t.into(),
            at: format!("x.yaml:{f}{t}"),
            group: g.map(Into::into),
            label: "go".into(),
            title: "go".into(),
        };
        Graph {
            initial: "a".into(),
            states: vec![
                st("a", None),
                st("b", Some("inner")),
                st("c", Some("outer")),
            ],
            groups: vec![
                GraphGroup {
                    name: "inner".into(),
                    parent: Some("outer".into()),
                    states: vec!["b".into()],
                },
                GraphGroup {
                    name: "outer".into(),
                    parent: None,
                    states: vec!["b".into(), "c".into()],
                },
            ],
            edges: vec![
                e("a", "b", None),
                e("b", "c", None),
                e("c", "a", None),
                e("b", "a", Some("outer")),
            ],
            folded: BTreeSet::new(),
        }
    }

    #[test]
    fn a_folded_group_is_one_node_and_keeps_the_edges_that_leave_it() {
        let g = graph().folded(["outer", "nothing"]);
        assert_eq!(g.folded.len(), 1);
        let nodes = g.drawn_nodes();
        assert_eq!(nodes, vec![Drawn::State(0), Drawn::Folded(1)]);
        let edges = g.drawn_edges(&nodes);
        // b -> c is inside the fold; the others end on the folded node.
        let kept: Vec<usize> = edges.iter().map(|d| d.edge).collect();
        assert_eq!(kept, vec![0, 2, 3]);
        assert!(edges.iter().all(|d| d.tail != d.head));
        assert_eq!(g.edge_label(&edges[2], true), "go (all of outer)");
        // An inner fold inside an open group.
        let g = graph().folded(["inner"]);
        let nodes = g.drawn_nodes();
        assert_eq!(
            nodes,
            vec![Drawn::State(0), Drawn::State(2), Drawn::Folded(0)]
        );
        assert!(g.open(1) && !g.open(0));
    }

    #[test]
    fn both_engines_draw_every_node_and_edge() {
        let g = graph();
        let l = g.layout_layered();
        assert_eq!((l.nodes.len(), l.edges.len()), (3, 4));
        assert_eq!(l.engine, Engine::Layered);
        let f = g.folded(["outer"]).layout_layered();
        assert_eq!((f.nodes.len(), f.edges.len()), (2, 3));
        assert_eq!(
            f.nodes[1].folded.as_deref(),
            Some(&["b".into(), "c".into()][..])
        );
    }
}
