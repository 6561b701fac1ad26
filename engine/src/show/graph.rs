//! The graph export: a loaded show's state graph as Graphviz dot or as a
//! Mermaid state diagram (`skyshow graph`), one edge per transition target,
//! labelled with its trigger and guard. Text from the show file is escaped
//! for each language.

use super::{Show, Transition};

impl Show {
    /// The state graph in Graphviz's dot language. State names are plain
    /// identifiers (checked at load); every quoted string is escaped.
    pub fn to_dot(&self) -> String {
        let mut s = format!(
            "digraph \"{}\" {{\n  rankdir=LR;\n  compound=true;\n  node [shape=box, style=rounded];\n",
            dot_escape(&self.name)
        );
        s += &format!("  \"{}\" [penwidth=2];\n", dot_escape(&self.initial));
        for g in self.top_groups() {
            s += &self.nested(g, 1, &DOT_CLUSTER);
        }
        for st in self.states.values() {
            for t in &st.on {
                // A group's transition is drawn once, from the group.
                let from_group = match &t.group {
                    Some(g) if self.groups[g].states.first() != Some(&st.name) => continue,
                    Some(g) => format!(", ltail=\"cluster_{}\"", dot_escape(g)),
                    None => String::new(),
                };
                for to in &t.to {
                    s += &format!(
                        "  \"{}\" -> \"{}\" [label=\"{}\"{from_group}];\n",
                        dot_escape(&st.name),
                        dot_escape(to),
                        dot_escape(&label(t))
                    );
                }
            }
        }
        s + "}\n"
    }

    /// The state graph as a Mermaid diagram.
    pub fn to_mermaid(&self) -> String {
        let mut s = format!("stateDiagram-v2\n  [*] --> {}\n", self.initial);
        for g in self.top_groups() {
            s += &self.nested(g, 1, &MERMAID_COMPOSITE);
        }
        for st in self.states.values() {
            for t in &st.on {
                // A group's transition is drawn once, from the group.
                let from = match &t.group {
                    Some(g) if self.groups[g].states.first() != Some(&st.name) => continue,
                    Some(g) => g.as_str(),
                    None => st.name.as_str(),
                };
                for to in &t.to {
                    s += &format!("  {from} --> {}: {}\n", to, mermaid_label(&label(t)));
                }
            }
        }
        s
    }
}

impl Show {
    /// The groups no other group contains.
    fn top_groups(&self) -> Vec<&str> {
        self.groups
            .keys()
            .filter(|g| !self.groups.values().any(|o| o.members.contains(g)))
            .map(String::as_str)
            .collect()
    }

    /// Group `g` in a language's nesting (`n`), its groups inside.
    fn nested(&self, g: &str, depth: usize, n: &Nesting) -> String {
        let pad = "  ".repeat(depth);
        let mut s = (n.open)(&pad, g);
        for m in self
            .groups
            .get(g)
            .map(|g| g.members.as_slice())
            .unwrap_or_default()
        {
            if self.groups.contains_key(m) && depth < 16 {
                s += &self.nested(m, depth + 1, n);
            } else {
                s += &(n.state)(&pad, m);
            }
        }
        s + pad.as_str() + "}\n"
    }
}

/// How a language writes a group: its opening and a member state, each
/// given the indentation and the name (the closing is `}`).
struct Nesting {
    open: fn(&str, &str) -> String,
    state: fn(&str, &str) -> String,
}

const DOT_CLUSTER: Nesting = Nesting {
    open: |pad, g| {
        let g = dot_escape(g);
        format!("{pad}subgraph \"cluster_{g}\" {{\n{pad}  label=\"{g}\";\n{pad}  style=dashed;\n")
    },
    state: |pad, m| format!("{pad}  \"{}\";\n", dot_escape(m)),
};

const MERMAID_COMPOSITE: Nesting = Nesting {
    open: |pad, g| format!("{pad}state {g} {{\n"),
    state: |pad, m| format!("{pad}  {m}\n"),
};

/// Text for inside a dot string: quotes and backslashes escaped, line
/// breaks and control characters dropped.
pub(in crate::show) fn dot_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '"' | '\\' => {
                out.push('\\');
                out.push(c);
            }
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A Mermaid transition label: one line, the characters Mermaid reads as
/// syntax (`:`, `;`, `#`, `{}`, `<>`, quotes) written as its entity codes,
/// so the drawing still says `ball_x() < 0.9`.
fn mermaid_label(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '#' => out.push_str("#35;"),
            ':' => out.push_str("#58;"),
            ';' => out.push_str("#59;"),
            '<' => out.push_str("#lt;"),
            '>' => out.push_str("#gt;"),
            '"' => out.push_str("#quot;"),
            '{' => out.push_str("#123;"),
            '}' => out.push_str("#125;"),
            '`' => out.push_str("#96;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A transition's label: its trigger, guard, and whether it picks a
/// target at random.
pub(super) fn label(t: &Transition) -> String {
    let mut l = t.trigger.text("catch");
    if let Some((g, _)) = &t.guard {
        l += &format!(" [{g}]");
    }
    if t.to.len() > 1 {
        l += " (random)";
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mermaid_labels_keep_their_comparisons() {
        // Before: `<`, `>` and quotes were dropped ("ball_x()   0.9").
        assert_eq!(
            mermaid_label("ball_x() < 0.9 && state() == \"settle\": x"),
            "ball_x() #lt; 0.9 && state() == #quot;settle#quot;#58; x"
        );
        assert_eq!(dot_escape("a\"b\\c\nd"), "a\\\"b\\\\c d");
    }
}
