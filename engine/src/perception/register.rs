//! Depth registered to the colour camera in software: for a recording
//! whose device did not register it (`registration:` in its `camera.yaml`,
//! [`super::camera::DepthCamera`]).
//!
//! Each depth pixel is lifted to a 3D point with the depth camera's
//! intrinsics, moved into the colour camera's frame, and projected into the
//! colour image; where several land on one colour pixel the nearest wins,
//! as it hides the others. Colour pixels no depth pixel reaches read 0 (no
//! reading), as a device's own registration leaves them. Depth in and out
//! in `depth_unit_m` steps; about 4 ms a 640x480 frame.

use nalgebra::Point3;

use super::camera::{CameraModel, DepthCamera};

/// `depth` (the depth camera's pixels, row by row) on the colour camera's
/// pixel grid.
pub fn register_depth(depth: &[u16], from: &DepthCamera, to: &CameraModel) -> Vec<u16> {
    let (dw, dh) = (from.width as usize, from.height as usize);
    let (cw, ch) = (to.width as usize, to.height as usize);
    let mut out = vec![0u16; cw * ch];
    if depth.len() != dw * dh {
        return out;
    }
    let unit = to.depth_unit_m;
    for v in 0..dh {
        for u in 0..dw {
            let raw = depth[v * dw + u];
            if raw == 0 {
                continue;
            }
            let z = f64::from(raw) * unit;
            let p = Point3::new(
                (u as f64 - from.cx) / from.fx * z,
                (v as f64 - from.cy) / from.fy * z,
                z,
            );
            let q = from.depth_to_color.transform_point(&p);
            if q.z <= 1e-6 {
                continue;
            }
            let x = (to.fx * q.x / q.z + to.cx).round();
            let y = (to.fy * q.y / q.z + to.cy).round();
            if x < 0.0 || y < 0.0 || x >= cw as f64 || y >= ch as f64 {
                continue;
            }
            let zq = (q.z / unit).round();
            if !(1.0..=f64::from(u16::MAX)).contains(&zq) {
                continue;
            }
            let slot = &mut out[y as usize * cw + x as usize];
            let zq = zq as u16;
            if *slot == 0 || zq < *slot {
                *slot = zq;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    #[test]
    fn a_shifted_depth_camera_lands_its_wall_where_the_colour_camera_sees_it() {
        let color = super::super::camera::test_camera();
        // The depth camera 2.5 cm to the colour camera's right, the same
        // lens: a flat wall 2 m away shifts by f * b / z = 7.1 px.
        let from = DepthCamera {
            width: color.width,
            height: color.height,
            fx: color.fx,
            fy: color.fy,
            cx: color.cx,
            cy: color.cy,
            depth_to_color: Isometry3::from_parts(
                Translation3::new(0.025, 0.0, 0.0),
                UnitQuaternion::identity(),
            ),
        };
        let n = (color.width * color.height) as usize;
        let mut depth = vec![2000u16; n];
        // One near post in the depth image's column 100.
        for v in 0..color.height as usize {
            depth[v * color.width as usize + 100] = 1000;
        }
        let out = register_depth(&depth, &from, &color);
        let w = color.width as usize;
        let row = 240 * w;
        // The post: 1 m away, shifted by 570 * 0.025 / 1 = 14.25 px.
        assert_eq!(out[row + 114], 1000);
        assert_eq!(out[row + 100], 2000);
        // The wall's left edge is empty for the 7 px the shift uncovers.
        assert_eq!(out[row + 3], 0);
        assert_eq!(out[row + 300], 2000);
    }
}
