//! Counting the modes of a set of poses: the set is binned on a coarse grid of positions
//! ([`CoarseGrid`], 0.5 m), and a mode is an 8-connected component of occupied bins that holds
//! at least [`MIN_MODE_SHARE`] of the set.

use vlgloc_core::geometry::Aabb;

/// Side of a bin, metres.
pub const MODE_CELL_M: f64 = 0.5;
/// The smallest share of the poses a component must hold to count as a mode.
pub const MIN_MODE_SHARE: f64 = 0.05;

/// Bins of [`MODE_CELL_M`] over the map's bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseGrid {
    origin: [f64; 2],
    cols: usize,
    rows: usize,
}

impl CoarseGrid {
    pub fn new(bounds: Aabb) -> CoarseGrid {
        CoarseGrid {
            origin: bounds.min,
            cols: ((bounds.width() / MODE_CELL_M).ceil() as usize).max(1),
            rows: ((bounds.height() / MODE_CELL_M).ceil() as usize).max(1),
        }
    }

    pub fn cells(&self) -> usize {
        self.cols * self.rows
    }

    /// The bin of a position (clamped into the grid).
    pub fn cell_of(&self, x: f64, y: f64) -> u32 {
        let c = ((x - self.origin[0]) / MODE_CELL_M).floor().max(0.0) as usize;
        let r = ((y - self.origin[1]) / MODE_CELL_M).floor().max(0.0) as usize;
        (r.min(self.rows - 1) * self.cols + c.min(self.cols - 1)) as u32
    }
}

/// Reusable buffers of [`ModeCounter::count`].
pub struct ModeCounter {
    weight: Vec<u32>,
    touched: Vec<u32>,
    stack: Vec<u32>,
}

impl ModeCounter {
    pub fn new(grid: &CoarseGrid) -> ModeCounter {
        ModeCounter {
            weight: vec![0; grid.cells()],
            touched: vec![],
            stack: vec![],
        }
    }

    /// Add `count` poses in bin `cell`.
    pub fn add(&mut self, cell: u32, count: u32) {
        let w = &mut self.weight[cell as usize];
        if *w == 0 {
            self.touched.push(cell);
        }
        *w += count;
    }

    /// The number of modes of the poses added since the last count, then start over.
    pub fn count(&mut self, grid: &CoarseGrid) -> u32 {
        let total: u64 = self
            .touched
            .iter()
            .map(|&c| self.weight[c as usize] as u64)
            .sum();
        let min = (MIN_MODE_SHARE * total as f64).max(1.0);
        let mut modes = 0;
        for k in 0..self.touched.len() {
            let start = self.touched[k];
            if self.weight[start as usize] == 0 {
                continue;
            }
            // Flood fill, zeroing the component's bins as they are visited.
            let mut sum = 0u64;
            self.stack.push(start);
            sum += std::mem::take(&mut self.weight[start as usize]) as u64;
            while let Some(c) = self.stack.pop() {
                let (col, row) = ((c as usize) % grid.cols, (c as usize) / grid.cols);
                for dr in -1i64..=1 {
                    for dc in -1i64..=1 {
                        let (r2, c2) = (row as i64 + dr, col as i64 + dc);
                        if r2 < 0 || c2 < 0 || r2 >= grid.rows as i64 || c2 >= grid.cols as i64 {
                            continue;
                        }
                        let n = r2 as usize * grid.cols + c2 as usize;
                        if self.weight[n] > 0 {
                            sum += std::mem::take(&mut self.weight[n]) as u64;
                            self.stack.push(n as u32);
                        }
                    }
                }
            }
            if sum as f64 >= min {
                modes += 1;
            }
        }
        self.touched.clear();
        modes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_holding_enough_poses_are_modes() {
        let g = CoarseGrid::new(Aabb {
            min: [0.0, 0.0],
            max: [10.0, 10.0],
        });
        let mut m = ModeCounter::new(&g);
        // Two blobs far apart and a diagonal neighbour joining the first; one stray pose.
        m.add(g.cell_of(1.2, 1.2), 50);
        m.add(g.cell_of(1.7, 1.7), 50);
        m.add(g.cell_of(8.2, 8.2), 40);
        m.add(g.cell_of(5.2, 0.2), 1);
        assert_eq!(m.count(&g), 2);
        // Buffers start over.
        m.add(g.cell_of(3.0, 3.0), 1);
        assert_eq!(m.count(&g), 1);
        assert_eq!(m.count(&g), 0);
    }
}
