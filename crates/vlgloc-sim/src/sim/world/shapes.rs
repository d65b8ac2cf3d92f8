//! Rings of the simulated worlds' solids (counter-clockwise, open): rectangles, rotated
//! rectangles, regular polygons for round things, L shapes, and outer walls.

use std::f64::consts::TAU;
use vlgloc_core::geometry::Aabb;

/// Counter-clockwise rectangle ring.
pub fn rect(min: [f64; 2], max: [f64; 2]) -> Vec<[f64; 2]> {
    vec![min, [max[0], min[1]], max, [min[0], max[1]]]
}

/// A rectangle of size `w × d` centred at `c`, rotated by `yaw`.
pub fn oriented_rect(c: [f64; 2], w: f64, d: f64, yaw: f64) -> Vec<[f64; 2]> {
    let (s, co) = yaw.sin_cos();
    [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]
        .iter()
        .map(|u| {
            let (x, y) = (u[0] * w, u[1] * d);
            [c[0] + co * x - s * y, c[1] + s * x + co * y]
        })
        .collect()
}

/// A regular n-gon approximating a circle of radius `r`.
pub fn round(c: [f64; 2], r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = TAU * k as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}

/// An L-shaped ring (a corner sofa): `w × d` with a `leg × d2` leg at its +x end, rotated.
pub(super) fn l_shape(c: [f64; 2], w: f64, d: f64, leg: f64, yaw: f64) -> Vec<[f64; 2]> {
    let (s, co) = yaw.sin_cos();
    let pts = [
        [-w / 2.0, -d / 2.0],
        [w / 2.0, -d / 2.0],
        [w / 2.0, d / 2.0 + leg],
        [w / 2.0 - d, d / 2.0 + leg],
        [w / 2.0 - d, d / 2.0],
        [-w / 2.0, d / 2.0],
    ];
    pts.iter()
        .map(|p| [c[0] + co * p[0] - s * p[1], c[1] + s * p[0] + co * p[1]])
        .collect()
}

/// Outer walls of `thickness` around the floor rectangle, as four rectangles.
pub(super) fn outer_walls(floor: Aabb, t: f64) -> Vec<Vec<[f64; 2]>> {
    let (x0, y0, x1, y1) = (floor.min[0], floor.min[1], floor.max[0], floor.max[1]);
    vec![
        rect([x0 - t, y0 - t], [x1 + t, y0]),
        rect([x0 - t, y1], [x1 + t, y1 + t]),
        rect([x0 - t, y0], [x0, y1]),
        rect([x1, y0], [x1 + t, y1]),
    ]
}
