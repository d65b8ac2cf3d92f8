//! Rays through the occupancy grid, two ways:
//!
//! - [`cast_grid_ray`]: exact cell traversal (Amanatides–Woo), the simulated LiDAR on the
//!   grid (`sim::sensors::on_map`);
//! - [`DistanceField::march`]: sphere tracing on the distance field, within half a cell,
//!   CBGL's virtual scans (`baselines::cbgl`).
//!
//! Both stop at the first occupied cell (value ≥ 50) and let unknown cells pass.

use crate::map::OccupancyGrid;
use crate::map::grid::squared_distance_transform;

/// Distance from `origin` along the map-frame direction `angle_rad` to the first grid cell
/// that is occupied (value ≥ 50), or `None` when the ray leaves the grid or travels
/// `max_range_m` without one. Unknown cells let the ray pass. The traversal is exact: every
/// cell the ray crosses is visited (Amanatides–Woo), and the distance is to the boundary
/// where the ray enters the occupied cell (0 when `origin` is inside one).
pub fn cast_grid_ray(
    grid: &OccupancyGrid,
    origin: [f64; 2],
    angle_rad: f64,
    max_range_m: f64,
) -> Option<f64> {
    if grid.width == 0
        || grid.height == 0
        || grid.resolution_m.is_nan()
        || grid.resolution_m <= 0.0
        || !origin.iter().all(|v| v.is_finite())
    {
        return None;
    }
    // Work in continuous grid coordinates, where cells are unit squares.
    let g = grid.world_to_grid(origin);
    let a = angle_rad - grid.origin[2];
    let d = [a.cos(), a.sin()];
    let size = [grid.width as f64, grid.height as f64];
    let max_t = max_range_m / grid.resolution_m;

    // Clip the ray to the grid rectangle (slab method).
    let (mut t_enter, mut t_exit) = (0.0f64, max_t);
    for k in 0..2 {
        if d[k] == 0.0 {
            if g[k] < 0.0 || g[k] >= size[k] {
                return None;
            }
        } else {
            let t1 = (0.0 - g[k]) / d[k];
            let t2 = (size[k] - g[k]) / d[k];
            t_enter = t_enter.max(t1.min(t2));
            t_exit = t_exit.min(t1.max(t2));
        }
    }
    if t_enter > t_exit {
        return None;
    }

    let limits = [grid.width as i64, grid.height as i64];
    let mut cell = [0i64; 2];
    let mut step = [0i64; 2];
    let mut t_next = [f64::INFINITY; 2];
    let mut t_delta = [f64::INFINITY; 2];
    for k in 0..2 {
        let p = g[k] + d[k] * t_enter;
        cell[k] = (p.floor() as i64).clamp(0, limits[k] - 1);
        if d[k] > 0.0 {
            step[k] = 1;
            t_next[k] = (cell[k] as f64 + 1.0 - g[k]) / d[k];
            t_delta[k] = 1.0 / d[k];
        } else if d[k] < 0.0 {
            step[k] = -1;
            t_next[k] = (cell[k] as f64 - g[k]) / d[k];
            t_delta[k] = -1.0 / d[k];
        }
    }

    let mut t = t_enter;
    loop {
        match grid.get(cell[0], cell[1]) {
            None => return None,
            Some(v) if OccupancyGrid::is_occupied_value(v) => return Some(t * grid.resolution_m),
            Some(_) => {}
        }
        let k = if t_next[0] < t_next[1] { 0 } else { 1 };
        t = t_next[k];
        if t > t_exit {
            return None;
        }
        cell[k] += step[k];
        t_next[k] += t_delta[k];
    }
}

/// Euclidean distance from every cell centre to the nearest occupied cell centre, for ray
/// marching (uncapped, unlike the scan likelihood field).
#[derive(Clone, Debug)]
pub struct DistanceField {
    width: usize,
    height: usize,
    resolution_m: f64,
    origin: [f64; 3],
    /// Distance in cells; +∞ when the grid has no occupied cell.
    dist_cells: Vec<f32>,
    occupied: Vec<bool>,
}

impl DistanceField {
    pub fn new(grid: &OccupancyGrid) -> DistanceField {
        let occupied: Vec<bool> = grid
            .cells
            .iter()
            .map(|&v| OccupancyGrid::is_occupied_value(v))
            .collect();
        let d2 = squared_distance_transform(grid.width, grid.height, |i| occupied[i]);
        DistanceField {
            width: grid.width,
            height: grid.height,
            resolution_m: grid.resolution_m,
            origin: grid.origin,
            dist_cells: d2.iter().map(|d| d.sqrt()).collect(),
            occupied,
        }
    }

    /// Range from `origin` along map-frame yaw `angle_rad` to the first occupied cell, by
    /// sphere tracing on the distance field; `None` when the ray leaves the grid or exceeds
    /// `max_range_m`. The error is at most half a cell (the final step is half a cell).
    #[inline]
    pub fn march(&self, origin: [f64; 2], angle_rad: f64, max_range_m: f64) -> Option<f64> {
        let (s0, c0) = self.origin[2].sin_cos();
        let (dx, dy) = (origin[0] - self.origin[0], origin[1] - self.origin[1]);
        let inv = 1.0 / self.resolution_m;
        let gx = ((c0 * dx + s0 * dy) * inv) as f32;
        let gy = ((-s0 * dx + c0 * dy) * inv) as f32;
        let (s, c) = (angle_rad - self.origin[2]).sin_cos();
        let (s, c) = (s as f32, c as f32);
        let max_t = (max_range_m * inv) as f32;
        let (w, h) = (self.width as f32, self.height as f32);
        let mut t = 0.0f32;
        loop {
            let x = gx + c * t;
            let y = gy + s * t;
            if !(x >= 0.0 && y >= 0.0 && x < w && y < h) {
                return None;
            }
            let i = y as usize * self.width + x as usize;
            if self.occupied[i] {
                return Some(t as f64 * self.resolution_m);
            }
            // Centre-to-centre distance minus √2 bounds the free distance from any point of
            // this cell to any point of an occupied cell.
            t += (self.dist_cells[i] - std::f32::consts::SQRT_2).max(0.5);
            if t > max_t {
                return None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::FREE;

    #[test]
    fn grid_ray_stops_at_the_first_occupied_cell_boundary() {
        let g = OccupancyGrid::test_room();
        // From (0, 0) the east wall cell (col 39) starts at x = -1 + 3.9 = 2.9.
        let r = cast_grid_ray(&g, [0.0, 0.0], 0.0, 10.0).unwrap();
        assert!((r - 2.9).abs() < 1e-9, "{r}");
        // West wall cell (col 0) ends at x = -0.9; the unknown cell at (1.0, 0.0) is passed.
        let r = cast_grid_ray(&g, [2.5, 0.05], std::f64::consts::PI, 10.0).unwrap();
        assert!((r - 3.4).abs() < 1e-9, "{r}");
        // Diagonal: hits the north wall (row 19 starts at y = 0.9) at 0.9·√2.
        let r = cast_grid_ray(&g, [0.0, 0.0], std::f64::consts::FRAC_PI_4, 10.0).unwrap();
        assert!((r - 0.9 * 2f64.sqrt()).abs() < 1e-9, "{r}");
        assert_eq!(
            cast_grid_ray(&g, [0.0, 0.0], 0.0, 2.0),
            None,
            "out of range"
        );
        assert_eq!(
            cast_grid_ray(&g, [-0.95, 0.0], 0.0, 2.0),
            Some(0.0),
            "inside a wall"
        );
    }

    #[test]
    fn grid_ray_entering_from_outside_and_leaving() {
        let g = OccupancyGrid::test_room();
        let r = cast_grid_ray(&g, [-3.0, 0.05], 0.0, 10.0).unwrap();
        assert!((r - 2.0).abs() < 1e-9, "{r}");
        let mut open = g.clone();
        open.cells.iter_mut().for_each(|v| *v = FREE);
        assert_eq!(cast_grid_ray(&open, [0.0, 0.0], 0.3, 100.0), None);
        assert_eq!(
            cast_grid_ray(&g, [-3.0, 0.05], std::f64::consts::PI, 10.0),
            None
        );
    }
}
