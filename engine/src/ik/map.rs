//! Error maps over the catching plane (the paper's Fig. 6) and their PNG.
//!
//! A reference grid over the plane; for each point, whether the model's
//! joints stay inside their limits and how far from the commanded point the
//! camera saw the ball. The feasible region is where the hand reaches
//! without a joint limit and the error is below the size of the hand
//! (5 cm, paper II-E-1); next to it, points reached within the limits but
//! with a larger error (the paper's cyan region).

use nalgebra::Vector3;
use opencv::core::{Mat, Point, Rect, Scalar, Vector};
use opencv::imgcodecs;
use opencv::imgproc;
use serde::Serialize;

/// Errors below this are "on target": the hand's size (paper II-E-1).
pub const FEASIBLE_ERROR_M: f64 = 0.05;

/// A rectangular grid over a horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Grid {
    pub x0_m: f64,
    pub y0_m: f64,
    pub nx: usize,
    pub ny: usize,
    pub cell_m: f64,
    pub z_m: f64,
}

impl Grid {
    /// The grid covering `[x0, x1] x [y0, y1]` at `cell_m`, on `z_m`.
    pub fn covering(x: (f64, f64), y: (f64, f64), cell_m: f64, z_m: f64) -> Grid {
        Grid {
            x0_m: x.0,
            y0_m: y.0,
            nx: ((x.1 - x.0) / cell_m).floor() as usize + 1,
            ny: ((y.1 - y.0) / cell_m).floor() as usize + 1,
            cell_m,
            z_m,
        }
    }

    /// The points, row by row in a serpentine (neighbours follow each other).
    pub fn points(&self) -> Vec<(usize, usize, Vector3<f64>)> {
        let mut out = Vec::with_capacity(self.nx * self.ny);
        for j in 0..self.ny {
            for k in 0..self.nx {
                let i = if j % 2 == 0 { k } else { self.nx - 1 - k };
                out.push((
                    i,
                    j,
                    Vector3::new(
                        self.x0_m + i as f64 * self.cell_m,
                        self.y0_m + j as f64 * self.cell_m,
                        self.z_m,
                    ),
                ));
            }
        }
        out
    }
}

/// What happened at one grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub within_limits: bool,
    /// Distance from the target to where the camera saw the ball.
    pub error_m: Option<f64>,
}

impl Cell {
    pub fn feasible(&self) -> bool {
        self.within_limits && self.error_m.is_some_and(|e| e < FEASIBLE_ERROR_M)
    }
}

/// A model's error map.
#[derive(Debug, Clone)]
pub struct ErrorMap {
    pub grid: Grid,
    /// `nx * ny`, index `j * nx + i`.
    pub cells: Vec<Cell>,
}

/// The map's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MapSummary {
    pub feasible_area_m2: f64,
    pub mean_error_feasible_m: f64,
    /// Reached within the joint limits but 5 cm or more off.
    pub inaccurate_area_m2: f64,
    pub mean_error_inaccurate_m: f64,
    pub points: usize,
}

impl ErrorMap {
    pub fn new(grid: Grid) -> ErrorMap {
        ErrorMap {
            cells: vec![
                Cell {
                    within_limits: false,
                    error_m: None
                };
                grid.nx * grid.ny
            ],
            grid,
        }
    }

    pub fn set(&mut self, i: usize, j: usize, cell: Cell) {
        self.cells[j * self.grid.nx + i] = cell;
    }

    pub fn cell(&self, i: usize, j: usize) -> Cell {
        self.cells[j * self.grid.nx + i]
    }

    pub fn summary(&self) -> MapSummary {
        self.summary_within(|_, _| true)
    }

    /// The figures over the cells where `inside(i, j)`.
    pub fn summary_within(&self, inside: impl Fn(usize, usize) -> bool) -> MapSummary {
        let area = self.grid.cell_m * self.grid.cell_m;
        let (mut nf, mut ef, mut ni, mut ei) = (0usize, 0.0, 0usize, 0.0);
        for j in 0..self.grid.ny {
            for i in 0..self.grid.nx {
                if !inside(i, j) {
                    continue;
                }
                let c = self.cell(i, j);
                match (c.within_limits, c.error_m) {
                    (true, Some(e)) if e < FEASIBLE_ERROR_M => {
                        nf += 1;
                        ef += e;
                    }
                    (true, Some(e)) => {
                        ni += 1;
                        ei += e;
                    }
                    _ => {}
                }
            }
        }
        MapSummary {
            feasible_area_m2: nf as f64 * area,
            mean_error_feasible_m: if nf > 0 { ef / nf as f64 } else { f64::NAN },
            inaccurate_area_m2: ni as f64 * area,
            mean_error_inaccurate_m: if ni > 0 { ei / ni as f64 } else { f64::NAN },
            points: self.cells.len(),
        }
    }
}

/// Colour (BGR) for an error: green on target, through yellow at 5 cm, to
/// red at 15 cm and beyond.
fn error_color(e: f64) -> Scalar {
    let t = (e / 0.15).clamp(0.0, 1.0);
    let (r, g) = if t < 1.0 / 3.0 {
        (t * 3.0 * 255.0, 200.0)
    } else {
        (255.0, 200.0 * (1.0 - (t - 1.0 / 3.0) * 1.5))
    };
    Scalar::new(40.0, g, r, 0.0)
}

/// Draws maps side by side, top-down (x up the image, y to the left, as a
/// figure at the origin facing its guest sees it), with a legend, the
/// feasible region outlined and the default hand position marked.
pub fn write_png(
    path: &std::path::Path,
    maps: &[(&str, &ErrorMap)],
    default_hand: Option<Vector3<f64>>,
) -> opencv::Result<()> {
    let px = 12;
    let Some((_, first)) = maps.first() else {
        return Ok(());
    };
    let g = first.grid;
    let (w_map, h_map) = (g.ny as i32 * px, g.nx as i32 * px);
    let margin = 40;
    let legend_h = 70;
    let width = maps.len() as i32 * (w_map + margin) + margin;
    let height = h_map + 2 * margin + legend_h;
    let mut img =
        Mat::new_rows_cols_with_default(height, width, opencv::core::CV_8UC3, Scalar::all(255.0))?;
    for (m, (title, map)) in maps.iter().enumerate() {
        let ox = margin + m as i32 * (w_map + margin);
        let oy = margin;
        // Image column from y (left = +y), row from x (up = +x).
        let at = |i: usize, j: usize| {
            Point::new(
                ox + (g.ny - 1 - j) as i32 * px,
                oy + (g.nx - 1 - i) as i32 * px,
            )
        };
        for j in 0..g.ny {
            for i in 0..g.nx {
                let c = map.cell(i, j);
                let color = match (c.within_limits, c.error_m) {
                    (false, _) => Scalar::new(200.0, 150.0, 110.0, 0.0),
                    (true, None) => Scalar::all(170.0),
                    (true, Some(e)) => error_color(e),
                };
                let p = at(i, j);
                imgproc::rectangle(
                    &mut img,
                    Rect::new(p.x, p.y, px, px),
                    color,
                    -1,
                    imgproc::LINE_8,
                    0,
                )?;
            }
        }
        // Outline the feasible region: edges between feasible and not.
        for j in 0..g.ny {
            for i in 0..g.nx {
                if !map.cell(i, j).feasible() {
                    continue;
                }
                let p = at(i, j);
                let inside = |ii: i64, jj: i64| {
                    ii >= 0
                        && jj >= 0
                        && ii < g.nx as i64
                        && jj < g.ny as i64
                        && map.cell(ii as usize, jj as usize).feasible()
                };
                // i grows up the image and j to the left.
                let corner = |di: f64, dj: f64| {
                    Point::new(
                        p.x + ((1.0 - dj) * px as f64) as i32,
                        p.y + ((1.0 - di) * px as f64) as i32,
                    )
                };
                outline_cell(&mut img, i as i64, j as i64, inside, corner)?;
            }
        }
        if let Some(h) = default_hand {
            let i = (h.x - g.x0_m) / g.cell_m;
            let j = (h.y - g.y0_m) / g.cell_m;
            let c = Point::new(
                ox + ((g.ny - 1) as f64 - j) as i32 * px + px / 2,
                oy + ((g.nx - 1) as f64 - i) as i32 * px + px / 2,
            );
            star(&mut img, c)?;
        }
        let s = map.summary();
        let text = format!(
            "{title}: feasible {:.3} m2, mean {:.1} cm",
            s.feasible_area_m2,
            s.mean_error_feasible_m * 100.0
        );
        label(&mut img, &text, ox, oy - 12, 0.45)?;
    }
    // Legend: the error scale and the other colours.
    let ly = height - legend_h + 10;
    for k in 0..150 {
        let e = k as f64 / 1000.0;
        imgproc::rectangle(
            &mut img,
            Rect::new(margin + k * 2, ly, 2, 14),
            error_color(e),
            -1,
            imgproc::LINE_8,
            0,
        )?;
    }
    let small = |img: &mut Mat, s: &str, x: i32, y: i32| label(img, s, x, y, 0.4);
    small(&mut img, "0", margin, ly + 28)?;
    small(&mut img, "5 cm", margin + 90, ly + 28)?;
    small(&mut img, "15+ cm error", margin + 260, ly + 28)?;
    imgproc::rectangle(
        &mut img,
        Rect::new(margin + 380, ly, 14, 14),
        Scalar::new(200.0, 150.0, 110.0, 0.0),
        -1,
        imgproc::LINE_8,
        0,
    )?;
    small(&mut img, "joint limit", margin + 398, ly + 12)?;
    imgproc::rectangle(
        &mut img,
        Rect::new(margin + 490, ly, 14, 14),
        Scalar::all(170.0),
        -1,
        imgproc::LINE_8,
        0,
    )?;
    small(&mut img, "not seen", margin + 508, ly + 12)?;
    small(
        &mut img,
        &format!(
            "top view of the plane z = {:.2} m; up: +x (toward the guest), left: +y; black line: feasible region; star: default hand",
            g.z_m
        ),
        margin,
        ly + 48,
    )?;
    imgcodecs::imwrite(path, &img, &Vector::new())?;
    Ok(())
}

/// A feasible region read back from a calibration's evaluation
/// (`linear_feasible_map` / `local_feasible_map`).
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub x0_m: f64,
    pub y0_m: f64,
    pub cell_m: f64,
    pub rows: Vec<Vec<bool>>,
}

impl Region {
    pub fn from_json(v: &serde_json::Value) -> Option<Region> {
        Some(Region {
            x0_m: v.get("x0_m")?.as_f64()?,
            y0_m: v.get("y0_m")?.as_f64()?,
            cell_m: v.get("cell_m")?.as_f64()?,
            rows: v
                .get("rows")?
                .as_array()?
                .iter()
                .map(|r| r.as_str().map(|s| s.chars().map(|c| c == '1').collect()))
                .collect::<Option<Vec<_>>>()?,
        })
    }

    /// True if (x, y) falls in a feasible cell.
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        let i = ((x_m - self.x0_m) / self.cell_m).round();
        let j = ((y_m - self.y0_m) / self.cell_m).round();
        if i < 0.0 || j < 0.0 {
            return false;
        }
        self.rows
            .get(j as usize)
            .and_then(|r| r.get(i as usize))
            .copied()
            .unwrap_or(false)
    }

    /// The centres of the region's cells, (x, y) in metres.
    pub fn cell_centres_m(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        for (j, row) in self.rows.iter().enumerate() {
            for (i, &inside) in row.iter().enumerate() {
                if inside {
                    out.push([
                        self.x0_m + i as f64 * self.cell_m,
                        self.y0_m + j as f64 * self.cell_m,
                    ]);
                }
            }
        }
        out
    }

    pub fn area_m2(&self) -> f64 {
        self.rows.iter().flatten().filter(|&&c| c).count() as f64 * self.cell_m * self.cell_m
    }

    /// The region the hand covers when the body may also turn by up to
    /// `max_rad` either way about the vertical axis through the origin (the
    /// torso twist): every point that some turn in 0.025 rad steps brings
    /// into this region.
    pub fn turned(&self, max_rad: f64) -> Region {
        let ny = self.rows.len();
        let nx = self.rows.first().map_or(0, Vec::len);
        let far_m = [
            (self.x0_m, self.y0_m),
            (
                self.x0_m + nx as f64 * self.cell_m,
                self.y0_m + ny as f64 * self.cell_m,
            ),
        ]
        .iter()
        .map(|(x, y)| x.hypot(*y))
        .fold(0.0, f64::max);
        let pad =
            (far_m * max_rad.abs().min(std::f64::consts::PI) / self.cell_m).ceil() as usize + 1;
        let (x0_m, y0_m) = (
            self.x0_m - pad as f64 * self.cell_m,
            self.y0_m - pad as f64 * self.cell_m,
        );
        let steps = (max_rad.abs() / 0.025).floor() as i64;
        let rows = (0..ny + 2 * pad)
            .map(|j| {
                (0..nx + 2 * pad)
                    .map(|i| {
                        let (x, y) = (x0_m + i as f64 * self.cell_m, y0_m + j as f64 * self.cell_m);
                        (-steps..=steps).any(|k| {
                            let (s, c) = (-(k as f64) * 0.025).sin_cos();
                            self.contains(c * x - s * y, s * x + c * y)
                        })
                    })
                    .collect()
            })
            .collect();
        Region {
            x0_m,
            y0_m,
            cell_m: self.cell_m,
            rows,
        }
    }
}

/// The catching performance over the plane (the paper's Fig. 7): the
/// success rate of throws binned by where they crossed the plane, the
/// feasible region outlined, the default hand position starred.
pub fn write_rate_png(
    path: &std::path::Path,
    title: &str,
    region: &Region,
    throws: &[(f64, f64, bool)],
    default_hand: Option<(f64, f64)>,
) -> opencv::Result<()> {
    let bin = 0.05;
    let px = 24;
    let ny = region.rows.len();
    let nx = region.rows.first().map_or(0, Vec::len);
    let (w_m, h_m) = (ny as f64 * region.cell_m, nx as f64 * region.cell_m);
    let (bx, by) = ((h_m / bin).ceil() as usize, (w_m / bin).ceil() as usize);
    let (mut n, mut ok) = (vec![0u32; bx * by], vec![0u32; bx * by]);
    for &(x, y, caught) in throws {
        let i = ((x - region.x0_m) / bin).floor();
        let j = ((y - region.y0_m) / bin).floor();
        if i < 0.0 || j < 0.0 || i as usize >= bx || j as usize >= by {
            continue;
        }
        let k = j as usize * bx + i as usize;
        n[k] += 1;
        ok[k] += u32::from(caught);
    }
    let margin = 40;
    let (w, h) = (
        by as i32 * px + 2 * margin,
        bx as i32 * px + 2 * margin + 50,
    );
    let mut img = Mat::new_rows_cols_with_default(h, w, opencv::core::CV_8UC3, Scalar::all(255.0))?;
    let at = |i: f64, j: f64| {
        Point::new(
            margin + ((by as f64 - j) * px as f64) as i32,
            margin + ((bx as f64 - i) * px as f64) as i32,
        )
    };
    for j in 0..by {
        for i in 0..bx {
            let k = j * bx + i;
            if n[k] == 0 {
                continue;
            }
            let rate = f64::from(ok[k]) / f64::from(n[k]);
            let color = Scalar::new(40.0, 60.0 + 160.0 * rate, 230.0 * (1.0 - rate) + 20.0, 0.0);
            let p = at(i as f64 + 1.0, j as f64 + 1.0);
            imgproc::rectangle(
                &mut img,
                Rect::new(p.x, p.y, px, px),
                color,
                -1,
                imgproc::LINE_8,
                0,
            )?;
        }
    }
    // The feasible region's outline, from its cells.
    let scale = region.cell_m / bin;
    for (j, row) in region.rows.iter().enumerate() {
        for (i, &f) in row.iter().enumerate() {
            if !f {
                continue;
            }
            let inside = |ii: i64, jj: i64| {
                ii >= 0
                    && jj >= 0
                    && region
                        .rows
                        .get(jj as usize)
                        .and_then(|r| r.get(ii as usize))
                        .copied()
                        .unwrap_or(false)
            };
            let (fi, fj) = (i as f64 * scale, j as f64 * scale);
            let corner = |di: f64, dj: f64| at(fi + di * scale, fj + dj * scale);
            outline_cell(&mut img, i as i64, j as i64, inside, corner)?;
        }
    }
    if let Some((x, y)) = default_hand {
        let p = at((x - region.x0_m) / bin, (y - region.y0_m) / bin);
        star(&mut img, p)?;
    }
    let text = |img: &mut Mat, s: &str, y: i32| label(img, s, margin, y, 0.45);
    text(&mut img, title, 24)?;
    text(&mut img, "5 cm bins: red 0% to green 100% caught", h - 34)?;
    text(
        &mut img,
        "black: feasible region; star: default hand; up +x, left +y",
        h - 14,
    )?;
    imgcodecs::imwrite(path, &img, &Vector::new())?;
    Ok(())
}

/// Black text at (`x_px`, `y_px`), the baseline's left end, `scale` times
/// OpenCV's simplex font.
/// Draws the sides of cell (`i`, `j`) that border a cell outside the region
/// (`inside` says which cells are in it); `corner(di, dj)` is where the point
/// `di` along i and `dj` along j of the cell (0 to 1) is drawn.
fn outline_cell(
    img: &mut Mat,
    i: i64,
    j: i64,
    inside: impl Fn(i64, i64) -> bool,
    corner: impl Fn(f64, f64) -> Point,
) -> opencv::Result<()> {
    // The neighbour across each side, and the side's two ends.
    let sides = [
        ((1, 0), (1.0, 0.0), (1.0, 1.0)),
        ((-1, 0), (0.0, 0.0), (0.0, 1.0)),
        ((0, 1), (0.0, 1.0), (1.0, 1.0)),
        ((0, -1), (0.0, 0.0), (1.0, 0.0)),
    ];
    for ((di, dj), a, b) in sides {
        if !inside(i + di, j + dj) {
            imgproc::line(
                img,
                corner(a.0, a.1),
                corner(b.0, b.1),
                Scalar::all(0.0),
                2,
                imgproc::LINE_8,
                0,
            )?;
        }
    }
    Ok(())
}

/// The default hand's marker.
fn star(img: &mut Mat, at: Point) -> opencv::Result<()> {
    imgproc::draw_marker(
        img,
        at,
        Scalar::all(0.0),
        imgproc::MARKER_STAR,
        18,
        2,
        imgproc::LINE_8,
    )
}

fn label(img: &mut Mat, s: &str, x_px: i32, y_px: i32, scale: f64) -> opencv::Result<()> {
    imgproc::put_text(
        img,
        s,
        Point::new(x_px, y_px),
        imgproc::FONT_HERSHEY_SIMPLEX,
        scale,
        Scalar::all(0.0),
        1,
        imgproc::LINE_AA,
        false,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 cm square region around (0.5, 0), on a 2.5 cm grid.
    fn square() -> Region {
        Region {
            x0_m: 0.45,
            y0_m: -0.05,
            cell_m: 0.025,
            rows: vec![vec![true; 5]; 5],
        }
    }

    #[test]
    fn a_region_turned_by_nothing_is_itself_and_a_turn_sweeps_it_sideways() {
        let r = square();
        let same = r.turned(0.0);
        assert!((same.area_m2() - r.area_m2()).abs() < 1e-12);
        let swept = r.turned(0.3);
        // A point 0.3 rad round from the square's centre is covered, the
        // centre still is, and one 0.5 rad round is not.
        let at = |a: f64| (0.5 * a.cos(), 0.5 * a.sin());
        for (a, inside) in [(0.0, true), (0.3, true), (-0.3, true), (0.5, false)] {
            let (x, y) = at(a);
            assert_eq!(swept.contains(x, y), inside, "at {a} rad");
        }
        assert!(swept.area_m2() > 2.0 * r.area_m2());
    }
}
