//! A [`Layout`] drawn as SVG: the groups' boxes first, then the edges
//! (each a path, an arrow and its label), then the states' boxes, every
//! element with the ids and `data-` attributes the rehearsal view reads
//! (`mod.rs` lists them). Every text from the show is escaped here.

use std::fmt::Write as _;

use super::Layout;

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

/// The font sizes the drawing uses, px (dot is asked to make room for a
/// little more: `dot.rs`).
pub(super) const STATE_FONT_PX: f64 = 12.0;
pub(super) const LABEL_FONT_PX: f64 = 10.0;

impl Layout {
    /// The drawing, with the ids the view highlights.
    pub fn to_svg(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"state-graph\" viewBox=\"0 0 {w:.0} {h:.0}\" width=\"{w:.0}\" height=\"{h:.0}\" font-family=\"sans-serif\" font-size=\"{STATE_FONT_PX}\" data-engine=\"{engine}\"{note}>",
            w = self.width_px,
            h = self.height_px,
            engine = self.engine.name(),
            note = match &self.note {
                Some(n) => format!(" data-note=\"{}\"", xml_escape(n)),
                None => String::new(),
            },
        );
        s.push_str(concat!(
            "<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\">",
            "<path d=\"M 0 0 L 10 5 L 0 10 z\" fill=\"context-stroke\"/></marker></defs>\n"
        ));
        for g in &self.groups {
            let _ = writeln!(
                s,
                "<g class=\"group\" id=\"group-{name}\" data-group=\"{name}\"><title>group {name}: click its name to fold it into one node</title>\
                 <rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"6\" fill=\"#f6f7ff\" fill-opacity=\"0.5\" stroke=\"#99b\" stroke-dasharray=\"5 3\"/>\
                 <text class=\"fold\" x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"central\" font-size=\"11\" fill=\"#559\">▾ {name}</text></g>",
                g.x_px,
                g.y_px,
                g.w_px,
                g.h_px,
                g.label_px.0,
                g.label_px.1,
                name = xml_escape(&g.name),
            );
        }
        for e in &self.edges {
            let mut d = String::new();
            if let Some((first, rest)) = e.path_px.split_first() {
                let _ = write!(d, "M {:.1} {:.1}", first.0, first.1);
                for piece in rest.chunks(3) {
                    match piece {
                        [a, b, c] => {
                            let _ = write!(
                                d,
                                " C {:.1} {:.1}, {:.1} {:.1}, {:.1} {:.1}",
                                a.0, a.1, b.0, b.1, c.0, c.1
                            );
                        }
                        _ => {
                            for p in piece {
                                let _ = write!(d, " L {:.1} {:.1}", p.0, p.1);
                            }
                        }
                    }
                }
            }
            let _ = writeln!(
                s,
                "<g class=\"edge\" id=\"edge-{id}\" data-from=\"{from}\" data-to=\"{to}\" data-at=\"{at}\"{members}><title>{title} ({at})</title>\
                 <path d=\"{d}\" fill=\"none\" stroke=\"#778\" stroke-width=\"1.4\" marker-end=\"url(#arrow)\"/>\
                 <text class=\"label\" x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"central\" font-size=\"{LABEL_FONT_PX}\" fill=\"#445\">{label}</text></g>",
                e.label_px.0,
                e.label_px.1,
                id = e.id,
                members = if e.members.is_empty() {
                    String::new()
                } else {
                    let m: Vec<String> = e.members.iter().map(|m| xml_escape(m)).collect();
                    format!(" data-members=\"{}\"", m.join(" "))
                },
                from = xml_escape(&e.from),
                to = xml_escape(&e.to),
                at = xml_escape(&e.at),
                title = xml_escape(&e.title),
                label = xml_escape(&e.label),
            );
        }
        for n in &self.nodes {
            let rect = format!(
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"9\"",
                n.x_px - n.w_px / 2.0,
                n.y_px - n.h_px / 2.0,
                n.w_px,
                n.h_px,
            );
            let group = match &n.group {
                Some(g) if self.groups.is_empty() => format!(
                    "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"9\" fill=\"#669\">{}</text>",
                    n.x_px,
                    n.y_px + n.h_px / 2.0 + 10.0,
                    xml_escape(g)
                ),
                _ => String::new(),
            };
            if let Some(states) = &n.folded {
                let names: Vec<String> = states.iter().map(|s| xml_escape(s)).collect();
                let _ = writeln!(
                    s,
                    "<g class=\"state folded\" id=\"group-{name}\" data-group=\"{name}\" data-states=\"{states}\"><title>group {name}, folded: {list}; click to open it</title>\
                     {rect} fill=\"#e8eaf8\" stroke=\"#559\" stroke-width=\"1.6\" stroke-dasharray=\"5 2\"/>\
                     <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"central\">▸ {name} ({count} states)</text>{group}</g>",
                    n.x_px,
                    n.y_px,
                    name = xml_escape(&n.name),
                    states = names.join(" "),
                    list = names.join(", "),
                    count = states.len(),
                );
                continue;
            }
            let initial = n.name == self.initial;
            let _ = writeln!(
                s,
                "<g class=\"state{extra}\" id=\"state-{name}\" data-state=\"{name}\">{rect} fill=\"#f4f6fb\" stroke=\"#334\" stroke-width=\"{sw}\"/>\
                 <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"central\">{name}</text>{group}</g>",
                n.x_px,
                n.y_px,
                extra = if initial { " initial" } else { "" },
                sw = if initial { 2.5 } else { 1.2 },
                name = xml_escape(&n.name),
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
