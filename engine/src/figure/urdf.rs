//! The figure as a URDF, for RViz and robot_state_publisher.
//!
//! `skyshow urdf` writes it from the figure file: the left arm's chain as
//! revolute joints (each link's offset and axis in its parent's frame, as
//! [`super::ArmChain`] walks them) ending in a fixed palm, and every other
//! joint of the figure as a revolute joint on the body (the neck's and the
//! eyes' where the head sits), so each name in the JointState that
//! `--output ros2` sends has its joint, with the figure's limits. The
//! visuals are plain shapes: spheres at the joints, a box for the palm.

use std::fmt::Write as _;

use super::Figure;

/// XML-safe text (names come from the figure file).
fn xml(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '<' => "&lt;".to_string(),
            '>' => "&gt;".to_string(),
            '&' => "&amp;".to_string(),
            '"' => "&quot;".to_string(),
            '\'' => "&apos;".to_string(),
            c if c.is_control() => " ".to_string(),
            c => c.to_string(),
        })
        .collect()
}

fn v3(v: &nalgebra::Vector3<f64>) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

/// The URDF of `figure`.
pub fn urdf(figure: &Figure) -> String {
    let mut s = String::new();
    let name = xml(&figure.name);
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<!-- Written by `skyshow urdf` from {}: do not edit, write it again. -->",
        xml(&figure.source.display().to_string())
    );
    let _ = writeln!(s, "<robot name=\"{name}\">");
    let _ = writeln!(s, "  <link name=\"world\"/>");
    let _ = writeln!(
        s,
        "  <link name=\"base_link\"><visual><origin xyz=\"0 0 {}\"/><geometry><cylinder radius=\"0.15\" length=\"{}\"/></geometry></visual></link>",
        figure.base_height_m / 2.0,
        figure.base_height_m.max(0.01)
    );
    let _ = writeln!(
        s,
        "  <joint name=\"world_to_base\" type=\"fixed\"><parent link=\"world\"/><child link=\"base_link\"/></joint>"
    );
    let joint = |s: &mut String,
                 id: usize,
                 parent: &str,
                 child: &str,
                 xyz: String,
                 axis: String| {
        let j = &figure.joints[id];
        let _ = writeln!(
            s,
            "  <link name=\"{child}\"><visual><geometry><sphere radius=\"0.03\"/></geometry></visual></link>"
        );
        let _ = writeln!(
            s,
            "  <joint name=\"{}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"{child}\"/><origin xyz=\"{xyz}\"/><axis xyz=\"{axis}\"/><limit lower=\"{}\" upper=\"{}\" velocity=\"{}\" effort=\"100\"/></joint>",
            xml(&j.name),
            j.min_rad,
            j.max_rad,
            j.max_velocity_rad_s
        );
    };
    // The left arm, root to palm.
    let arm = &figure.left_arm;
    let _ = writeln!(s, "  <link name=\"left_arm_root\"/>");
    let _ = writeln!(
        s,
        "  <joint name=\"left_arm_root\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"left_arm_root\"/><origin xyz=\"{}\"/></joint>",
        v3(&arm.root_m)
    );
    let mut parent = "left_arm_root".to_string();
    let mut in_arm = vec![false; figure.joints.len()];
    for (k, link) in arm.links.iter().enumerate() {
        let id = link.joint.0;
        in_arm[id] = true;
        let child = format!("left_arm_link_{k}");
        joint(
            &mut s,
            id,
            &parent,
            &child,
            v3(&link.offset_m),
            v3(&link.axis),
        );
        parent = child;
    }
    let palm = figure.hand.palm_size_m;
    let _ = writeln!(
        s,
        "  <link name=\"left_palm\"><visual><geometry><box size=\"{palm} {palm} 0.02\"/></geometry></visual></link>"
    );
    let _ = writeln!(
        s,
        "  <joint name=\"left_palm\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"left_palm\"/><origin xyz=\"{}\"/></joint>",
        v3(&arm.palm_m)
    );
    // Every other joint on the body (the head's where the head is).
    for (id, j) in figure.joints.iter().enumerate() {
        if in_arm[id] {
            continue;
        }
        let at = match j.group {
            super::JointGroup::Neck => figure.head.neck_m,
            super::JointGroup::Eyes | super::JointGroup::Face => figure.head.eyes_m,
            _ => nalgebra::Vector3::new(0.0, 0.0, figure.base_height_m),
        };
        let child = format!("{}_link", xml(&j.name));
        joint(&mut s, id, "base_link", &child, v3(&at), "0 0 1".into());
    }
    let _ = writeln!(s, "</robot>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_joint_is_in_the_urdf_once_with_its_limits() {
        let f = crate::figure::test_figure();
        let u = urdf(&f);
        for j in &f.joints {
            let tag = format!("<joint name=\"{}\" type=\"revolute\"", xml(&j.name));
            assert_eq!(u.matches(&tag).count(), 1, "{}", j.name);
        }
        assert!(u.contains(&format!("upper=\"{}\"", f.joints[0].max_rad)));
        assert!(u.starts_with("<?xml") && u.trim_end().ends_with("</robot>"));
        assert_eq!(xml("a<b&\"c\""), "a&lt;b&amp;&quot;c&quot;");
    }
}
