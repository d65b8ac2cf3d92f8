//! The 2-D occupancy grid (the SLAM map), in the convention of ROS `nav_msgs/OccupancyGrid`:
//! cell (col, row) with row 0 at the *bottom* (lowest y), values −1 unknown, 0 free,
//! 100 occupied (1..=99 in `scale` mode). The y-flip against image rows happens once, in
//! [`crate::map::ros`].

use crate::geometry::Aabb;

pub const UNKNOWN: i8 = -1;
pub const FREE: i8 = 0;
pub const OCCUPIED: i8 = 100;

#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    pub width: usize,
    pub height: usize,
    /// Cell edge length in metres.
    pub resolution_m: f64,
    /// Map-frame pose [x, y, yaw] of the lower-left corner of cell (0, 0).
    pub origin: [f64; 3],
    /// Row-major from the bottom row up: `cells[row * width + col]`.
    pub cells: Vec<i8>,
}

impl OccupancyGrid {
    pub fn new_filled(
        width: usize,
        height: usize,
        resolution_m: f64,
        origin: [f64; 3],
        value: i8,
    ) -> Self {
        OccupancyGrid {
            width,
            height,
            resolution_m,
            origin,
            cells: vec![value; width * height],
        }
    }

    /// A 4 m × 2 m free room at 0.1 m with a one-cell wall ring and an unknown cell in the
    /// middle: the grid the unit tests of ray marching and of the simulated sensors share
    /// (always compiled, hidden from the docs: a feature for it would be on in `cargo test`
    /// only, and would make `cargo build` rebuild every crate of the workspace; issue 36).
    #[doc(hidden)]
    pub fn test_room() -> OccupancyGrid {
        let mut g = OccupancyGrid::new_filled(40, 20, 0.1, [-1.0, -1.0, 0.0], FREE);
        for r in 0..20 {
            for c in 0..40 {
                if r == 0 || c == 0 || r == 19 || c == 39 {
                    let i = g.index(c, r);
                    g.cells[i] = OCCUPIED;
                }
            }
        }
        let i = g.index(20, 10);
        g.cells[i] = UNKNOWN;
        g
    }

    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.width + col
    }

    pub fn get(&self, col: i64, row: i64) -> Option<i8> {
        if col < 0 || row < 0 || col as usize >= self.width || row as usize >= self.height {
            return None;
        }
        Some(self.cells[self.index(col as usize, row as usize)])
    }

    pub fn is_free_value(v: i8) -> bool {
        v == FREE
    }

    /// Occupied in the sense of the scan model and of wall occlusion: any value ≥ 50
    /// (trinary maps only hold 100).
    pub fn is_occupied_value(v: i8) -> bool {
        v >= 50
    }

    /// Continuous grid coordinates (in cells, origin at the lower-left corner of cell (0,0))
    /// of a map-frame point.
    pub fn world_to_grid(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.origin[2].sin_cos();
        let dx = p[0] - self.origin[0];
        let dy = p[1] - self.origin[1];
        [
            (c * dx + s * dy) / self.resolution_m,
            (-s * dx + c * dy) / self.resolution_m,
        ]
    }

    /// The cell containing a map-frame point, if inside the grid.
    pub fn world_to_cell(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        let g = self.world_to_grid(p);
        let (col, row) = (g[0].floor(), g[1].floor());
        if col < 0.0 || row < 0.0 || col >= self.width as f64 || row >= self.height as f64 {
            return None;
        }
        Some((col as usize, row as usize))
    }

    /// Map-frame position of a point given in continuous grid coordinates.
    pub fn grid_to_world(&self, g: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.origin[2].sin_cos();
        let gx = g[0] * self.resolution_m;
        let gy = g[1] * self.resolution_m;
        [
            self.origin[0] + c * gx - s * gy,
            self.origin[1] + s * gx + c * gy,
        ]
    }

    pub fn cell_center(&self, col: usize, row: usize) -> [f64; 2] {
        self.grid_to_world([col as f64 + 0.5, row as f64 + 0.5])
    }

    /// Extent of the grid in the map frame (exact when yaw = 0).
    pub fn extent(&self) -> Aabb {
        let mut bb = Aabb::empty();
        for g in [
            [0.0, 0.0],
            [self.width as f64, 0.0],
            [0.0, self.height as f64],
            [self.width as f64, self.height as f64],
        ] {
            bb.include(self.grid_to_world(g));
        }
        bb
    }

    pub fn count(&self, pred: impl Fn(i8) -> bool) -> usize {
        self.cells.iter().filter(|&&v| pred(v)).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_cell_round_trip_with_yaw() {
        let g = OccupancyGrid::new_filled(10, 5, 0.5, [1.0, -2.0, 0.3], FREE);
        let c = g.cell_center(3, 4);
        assert_eq!(g.world_to_cell(c), Some((3, 4)));
        let back = g.world_to_grid(c);
        assert!((back[0] - 3.5).abs() < 1e-9 && (back[1] - 4.5).abs() < 1e-9);
        assert_eq!(g.world_to_cell([-100.0, 0.0]), None);
    }
}
