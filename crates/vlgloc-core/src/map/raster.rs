//! Solids rasterised into an occupancy grid: the one rasteriser behind every generated map
//! (the demo store, the simulated worlds, the benchmark supermarket).
//!
//! A generated grid is built in three steps:
//! 1. [`GridCover::around`]: an unrotated grid covering a box plus a margin, all one value
//!    (the CARMEN importer sizes its grid the same way);
//! 2. [`mark_free`]: cells whose centre is on the floor become free;
//! 3. [`fill`]: every solid makes the cells it covers occupied, by the [`Coverage`] rule its
//!    map was made with.
//!
//! The rules differ in how a cell on a solid's boundary is decided, and each map keeps its
//! own so that its grid stays what it was: the demo store lets a rectangle that merely
//! touches a cell edge leave the cell free, the supermarket fills whole index ranges, and
//! the simulated worlds sample points in each cell (any polygon, as a SLAM map would see it).

use crate::geometry::Aabb;
use crate::map::OccupancyGrid;
use crate::map::footprints::ring_contains;
use crate::map::occupancy::{FREE, OCCUPIED};

/// The extent of an unrotated grid: lower-left corner, cells and cell size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridCover {
    pub origin: [f64; 2],
    pub width: usize,
    pub height: usize,
    pub resolution_m: f64,
}

impl GridCover {
    /// The grid covering `bb` plus `margin_m` on every side, at `resolution_m`. Each side
    /// has ⌈span / resolution − `slack_cells`⌉ cells: a positive slack keeps a quotient that
    /// lands a hair above a whole number (2.1 / 0.3 = 7.000000000000001) from adding a cell.
    pub fn around(bb: &Aabb, margin_m: f64, resolution_m: f64, slack_cells: f64) -> GridCover {
        let cells =
            |span: f64| ((span + 2.0 * margin_m) / resolution_m - slack_cells).ceil() as usize;
        GridCover {
            origin: [bb.min[0] - margin_m, bb.min[1] - margin_m],
            width: cells(bb.width()),
            height: cells(bb.height()),
            resolution_m,
        }
    }

    /// The grid with every cell `value`.
    pub fn filled(&self, value: i8) -> OccupancyGrid {
        OccupancyGrid::new_filled(
            self.width,
            self.height,
            self.resolution_m,
            [self.origin[0], self.origin[1], 0.0],
            value,
        )
    }
}

/// Make every cell whose centre is `on_floor` free.
pub fn mark_free(grid: &mut OccupancyGrid, on_floor: impl Fn([f64; 2]) -> bool) {
    for row in 0..grid.height {
        for col in 0..grid.width {
            if on_floor(grid.cell_center(col, row)) {
                let i = grid.index(col, row);
                grid.cells[i] = FREE;
            }
        }
    }
}

/// Which cells a solid covers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coverage {
    /// The cell's square overlaps the solid's bounding box by more than `tolerance_m` on
    /// both axes, so a box that only touches a cell edge leaves the cell alone. For
    /// axis-aligned rectangles (the demo store).
    BoxOverlap { tolerance_m: f64 },
    /// The cells from ⌊min⌋ to ⌈max⌉ − 1 of the bounding box in grid coordinates: any
    /// overlap, a box edge on a cell edge decided by the rounding of the quotient. For
    /// axis-aligned rectangles (the supermarket).
    BoxSpan,
    /// Any of `per_axis` × `per_axis` evenly spaced sample points of the cell lies in the
    /// solid, or a vertex of the solid lies in the cell. For any simple polygon (the
    /// simulated worlds).
    Samples { per_axis: usize },
}

/// Make the cells covered by the solid `ring` (a simple polygon, open) occupied. The grid
/// must be unrotated (origin yaw 0), as every generated grid is.
pub fn fill(grid: &mut OccupancyGrid, ring: &[[f64; 2]], coverage: Coverage) {
    debug_assert_eq!(grid.origin[2], 0.0, "rasterising into a rotated grid");
    if grid.width == 0 || grid.height == 0 {
        return;
    }
    let bb = Aabb::of_points(ring);
    let res = grid.resolution_m;
    match coverage {
        Coverage::BoxOverlap { tolerance_m } => {
            // Cells outside this range are at least a cell away from the box.
            let (lo, hi) = (grid.world_to_grid(bb.min), grid.world_to_grid(bb.max));
            let cols = index_range(lo[0].floor() - 1.0, hi[0].ceil() + 1.0, grid.width);
            let rows = index_range(lo[1].floor() - 1.0, hi[1].ceil() + 1.0, grid.height);
            for row in rows {
                for col in cols.clone() {
                    let lo = grid.grid_to_world([col as f64, row as f64]);
                    let hi = [lo[0] + res, lo[1] + res];
                    if lo[0] < bb.max[0] - tolerance_m
                        && hi[0] > bb.min[0] + tolerance_m
                        && lo[1] < bb.max[1] - tolerance_m
                        && hi[1] > bb.min[1] + tolerance_m
                    {
                        let i = grid.index(col, row);
                        grid.cells[i] = OCCUPIED;
                    }
                }
            }
        }
        Coverage::BoxSpan => {
            let (lo, hi) = (grid.world_to_grid(bb.min), grid.world_to_grid(bb.max));
            let (c0, r0) = (
                lo[0].floor().max(0.0) as usize,
                lo[1].floor().max(0.0) as usize,
            );
            let c1 = (hi[0].ceil() as usize).min(grid.width);
            let r1 = (hi[1].ceil() as usize).min(grid.height);
            for row in r0..r1 {
                for col in c0..c1 {
                    let i = grid.index(col, row);
                    grid.cells[i] = OCCUPIED;
                }
            }
        }
        Coverage::Samples { per_axis } => {
            let (Some(lo), Some(hi)) = (cell_clamped(grid, bb.min), cell_clamped(grid, bb.max))
            else {
                return;
            };
            for row in lo.1..=hi.1 {
                for col in lo.0..=hi.0 {
                    let base = grid.grid_to_world([col as f64, row as f64]);
                    let hit = (0..per_axis * per_axis).any(|k| {
                        let (u, v) = ((k % per_axis) as f64 + 0.5, (k / per_axis) as f64 + 0.5);
                        let p = [
                            base[0] + u * res / per_axis as f64,
                            base[1] + v * res / per_axis as f64,
                        ];
                        ring_contains(ring, p)
                    });
                    if hit {
                        let i = grid.index(col, row);
                        grid.cells[i] = OCCUPIED;
                    }
                }
            }
            for p in ring {
                if let Some((c, r)) = grid.world_to_cell(*p) {
                    let i = grid.index(c, r);
                    grid.cells[i] = OCCUPIED;
                }
            }
        }
    }
}

/// Whole indices in [`from`, `to`] that lie in `0..len`.
fn index_range(from: f64, to: f64, len: usize) -> std::ops::Range<usize> {
    if !(from.is_finite() && to.is_finite()) || to < 0.0 {
        return 0..0;
    }
    let start = (from.max(0.0) as usize).min(len);
    let end = ((to as usize).saturating_add(1)).min(len);
    start..end.max(start)
}

/// The cell of `p`, clamped into the grid; `None` for a non-finite point.
fn cell_clamped(grid: &OccupancyGrid, p: [f64; 2]) -> Option<(usize, usize)> {
    let g = grid.world_to_grid(p);
    if !(g[0].is_finite() && g[1].is_finite()) {
        return None;
    }
    Some((
        (g[0].floor().max(0.0) as usize).min(grid.width - 1),
        (g[1].floor().max(0.0) as usize).min(grid.height - 1),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::UNKNOWN;

    fn rect(min: [f64; 2], max: [f64; 2]) -> Vec<[f64; 2]> {
        vec![min, [max[0], min[1]], max, [min[0], max[1]]]
    }

    fn occupied(g: &OccupancyGrid) -> Vec<(usize, usize)> {
        (0..g.height)
            .flat_map(|r| (0..g.width).map(move |c| (c, r)))
            .filter(|&(c, r)| g.cells[g.index(c, r)] == OCCUPIED)
            .collect()
    }

    #[test]
    fn cover_adds_the_margin_and_slack_rounds_down() {
        let bb = Aabb {
            min: [0.0, 0.0],
            max: [10.0, 7.0],
        };
        let c = GridCover::around(&bb, 0.65, 0.05, 1e-6);
        assert_eq!((c.width, c.height), (226, 166));
        assert_eq!(c.origin, [-0.65, -0.65]);
        let g = c.filled(UNKNOWN);
        assert_eq!(g.cells.len(), 226 * 166);
    }

    #[test]
    fn a_cell_aligned_box_by_each_rule() {
        // 1 m cells; the box [1, 2] × [1, 2] exactly covers cell (1, 1).
        let cover = GridCover::around(
            &Aabb {
                min: [0.0, 0.0],
                max: [4.0, 4.0],
            },
            0.0,
            1.0,
            0.0,
        );
        let solid = rect([1.0, 1.0], [2.0, 2.0]);
        let mut g = cover.filled(FREE);
        fill(&mut g, &solid, Coverage::BoxOverlap { tolerance_m: 1e-9 });
        assert_eq!(occupied(&g), [(1, 1)]);
        let mut g = cover.filled(FREE);
        fill(&mut g, &solid, Coverage::BoxSpan);
        assert_eq!(occupied(&g), [(1, 1)]);
        // Samples also mark the cells holding a vertex: (2, 1), (1, 2), (2, 2).
        let mut g = cover.filled(FREE);
        fill(&mut g, &solid, Coverage::Samples { per_axis: 4 });
        assert_eq!(occupied(&g), [(1, 1), (2, 1), (1, 2), (2, 2)]);
    }

    #[test]
    fn samples_follow_a_triangle_and_floor_marks_centres() {
        let cover = GridCover::around(
            &Aabb {
                min: [0.0, 0.0],
                max: [4.0, 4.0],
            },
            0.0,
            1.0,
            0.0,
        );
        let mut g = cover.filled(UNKNOWN);
        mark_free(&mut g, |c| c[0] < 3.0);
        assert_eq!(g.count(OccupancyGrid::is_free_value), 12);
        fill(
            &mut g,
            &[[0.1, 0.1], [3.9, 0.1], [0.1, 3.9]],
            Coverage::Samples { per_axis: 4 },
        );
        // The cells wholly above the hypotenuse stay as they were.
        assert_eq!(g.cells[g.index(3, 3)], UNKNOWN);
        assert_eq!(g.cells[g.index(2, 3)], FREE);
        assert_eq!(g.cells[g.index(0, 0)], OCCUPIED);
        assert_eq!(g.cells[g.index(3, 0)], OCCUPIED);
    }
}
