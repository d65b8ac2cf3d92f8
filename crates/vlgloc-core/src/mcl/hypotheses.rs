//! Uniform pose hypotheses over the free space that lies outside every footprint.
//!
//! Positions are drawn uniformly over the eligible cells (free in the occupancy grid, centre
//! outside every footprint; without a grid, the footprints' bounding box at 5 cm minus their
//! interiors), θ uniformly in [−π, π). The stream is a pure function of the seed: chunks
//! of fixed size each get their own ChaCha8 stream, so the result does not depend on the
//! number of threads. Hypotheses are returned ordered by cell, which keeps the lookups of
//! neighbouring hypotheses in the same cache lines; the order is part of the deterministic
//! output, shared by every method.

use crate::geometry::{Aabb, Pose2f};
use crate::map::{FootprintMap, OccupancyGrid};
use crate::{Error, Result};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

const CHUNK: usize = 1 << 16;
/// Sampling cell size when the map has no occupancy grid.
const NO_GRID_CELL_M: f64 = 0.05;

/// The sampling region: eligible cells of an axis-aligned grid.
#[derive(Clone, Debug)]
pub struct HypothesisSpace {
    origin: [f64; 2],
    yaw: f64,
    cell_m: f64,
    cols: usize,
    /// Eligible cells as row-major indices, ascending.
    cells: Vec<u32>,
    /// Per eligible cell: whether a footprint boundary may pass through it (then samples are
    /// tested exactly against the footprints).
    boundary: Vec<bool>,
    footprints: FootprintMap,
}

impl HypothesisSpace {
    pub fn new(grid: Option<&OccupancyGrid>, footprints: &FootprintMap) -> Result<HypothesisSpace> {
        let (origin, yaw, cell_m, cols, rows, free): (
            _,
            _,
            _,
            _,
            _,
            Box<dyn Fn(usize) -> bool + Sync>,
        ) = match grid {
            Some(g) => (
                [g.origin[0], g.origin[1]],
                g.origin[2],
                g.resolution_m,
                g.width,
                g.height,
                Box::new(move |i| OccupancyGrid::is_free_value(g.cells[i])),
            ),
            None => {
                let bb = footprints.aabb();
                if bb.is_empty() {
                    return Err(Error::invalid(
                        "no occupancy grid and no footprints: nowhere to place hypotheses",
                    ));
                }
                let cols = (bb.width() / NO_GRID_CELL_M).ceil().max(1.0) as usize;
                let rows = (bb.height() / NO_GRID_CELL_M).ceil().max(1.0) as usize;
                (bb.min, 0.0, NO_GRID_CELL_M, cols, rows, Box::new(|_| true))
            }
        };
        let boxes: Vec<Aabb> = footprints.footprints.iter().map(|f| f.aabb()).collect();
        let half_diag = cell_m * std::f64::consts::FRAC_1_SQRT_2;
        let space = HypothesisSpace {
            origin,
            yaw,
            cell_m,
            cols,
            cells: vec![],
            boundary: vec![],
            footprints: footprints.clone(),
        };
        let classified: Vec<(u32, bool)> = (0..cols * rows)
            .into_par_iter()
            .filter(|&i| free(i))
            .filter_map(|i| {
                let c = space.cell_center(i);
                let mut near_boundary = false;
                for (f, bb) in footprints.footprints.iter().zip(&boxes) {
                    let inflated = bb.min[0] - half_diag <= c[0]
                        && c[0] <= bb.max[0] + half_diag
                        && bb.min[1] - half_diag <= c[1]
                        && c[1] <= bb.max[1] + half_diag;
                    if !inflated {
                        continue;
                    }
                    if f.contains(c) {
                        return None;
                    }
                    near_boundary = true;
                }
                Some((i as u32, near_boundary))
            })
            .collect();
        if classified.is_empty() {
            return Err(Error::invalid(if grid.is_some() {
                "no free cell outside the footprints: the occupancy grid has no free space (value 0) left for hypotheses"
            } else {
                "no space outside the footprints: without an occupancy grid, hypotheses fill the footprints' bounding box minus their interiors, and nothing is left"
            }));
        }
        let (cells, boundary) = classified.into_iter().unzip();
        Ok(HypothesisSpace {
            cells,
            boundary,
            ..space
        })
    }

    fn cell_center(&self, i: usize) -> [f64; 2] {
        self.cell_point(i, 0.5, 0.5)
    }

    fn cell_point(&self, i: usize, u: f64, v: f64) -> [f64; 2] {
        let (col, row) = (i % self.cols, i / self.cols);
        let gx = (col as f64 + u) * self.cell_m;
        let gy = (row as f64 + v) * self.cell_m;
        let (s, c) = self.yaw.sin_cos();
        [
            self.origin[0] + c * gx - s * gy,
            self.origin[1] + s * gx + c * gy,
        ]
    }

    pub fn eligible_cells(&self) -> usize {
        self.cells.len()
    }

    pub fn area_m2(&self) -> f64 {
        self.cells.len() as f64 * self.cell_m * self.cell_m
    }

    /// Heap bytes, approximately: the eligible cells, their boundary flags and the
    /// footprints' vertices.
    pub fn memory_bytes(&self) -> usize {
        let vertices: usize = (self.footprints.footprints.iter())
            .flat_map(|f| &f.polygons)
            .map(|p| p.exterior.len() + p.holes.iter().map(Vec::len).sum::<usize>())
            .sum();
        self.cells.len() * 4 + self.boundary.len() + vertices * 16
    }

    /// Whether a map-frame position is in the sampling region (cell eligible, and outside
    /// every footprint).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self.eligible_cell_of(p) {
            Some(k) => !self.boundary[k] || !self.footprints.contains(p),
            None => false,
        }
    }

    /// Index into the eligible cells of the cell containing `p`, if it is eligible.
    fn eligible_cell_of(&self, p: [f64; 2]) -> Option<usize> {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        let gx = (c * dx + s * dy) / self.cell_m;
        let gy = (-s * dx + c * dy) / self.cell_m;
        if gx < 0.0 || gy < 0.0 || gx >= self.cols as f64 {
            return None;
        }
        let i = gy as usize * self.cols + gx as usize;
        self.cells.binary_search(&(i as u32)).ok()
    }

    /// H hypotheses from `seed`, ordered by cell (and in draw order within a cell).
    pub fn sample(&self, count: usize, seed: u64) -> Vec<Pose2f> {
        let drawn: Vec<(u32, Pose2f)> = (0..count.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|chunk| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(chunk as u64);
                let n = CHUNK.min(count - chunk * CHUNK);
                (0..n).map(move |_| self.draw(&mut rng)).collect::<Vec<_>>()
            })
            .collect();
        // A stable counting sort by eligible cell: linear, where a comparison sort of a
        // million draws took most of the sampling time.
        let mut start = vec![0usize; self.cells.len() + 1];
        for &(k, _) in &drawn {
            start[k as usize + 1] += 1;
        }
        for k in 0..self.cells.len() {
            start[k + 1] += start[k];
        }
        let mut sorted = vec![Pose2f::default(); drawn.len()];
        for (k, p) in drawn {
            sorted[start[k as usize]] = p;
            start[k as usize] += 1;
        }
        sorted
    }

    /// One hypothesis and the index of its eligible cell.
    fn draw(&self, rng: &mut impl Rng) -> (u32, Pose2f) {
        let k = rng.random_range(0..self.cells.len());
        let cell = self.cells[k] as usize;
        let mut p = self.cell_point(cell, rng.random(), rng.random());
        if self.boundary[k] {
            // Rejection inside the cell keeps the density uniform over its free part; the
            // centre is outside every footprint, so it is a safe last resort.
            let mut tries = 0;
            while self.footprints.contains(p) {
                tries += 1;
                p = if tries < 32 {
                    self.cell_point(cell, rng.random(), rng.random())
                } else {
                    self.cell_center(cell)
                };
                if tries >= 32 {
                    break;
                }
            }
        }
        let theta = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        (
            k as u32,
            Pose2f {
                x: p[0] as f32,
                y: p[1] as f32,
                theta: theta as f32,
            },
        )
    }
}

impl HypothesisSpace {
    /// Write the region (the prepared-map cache); the footprints are the map's, not stored.
    pub fn write_to<W: std::io::Write>(
        &self,
        w: &mut crate::files::binary::BinWriter<W>,
    ) -> std::io::Result<()> {
        w.f64s(&[self.origin[0], self.origin[1], self.yaw, self.cell_m])?;
        w.u64(self.cols as u64)?;
        w.u32s(&self.cells)?;
        let flags: Vec<u8> = self.boundary.iter().map(|&b| b as u8).collect();
        w.u8s(&flags)
    }

    /// The region [`Self::write_to`] wrote, over `footprints`; checked for what sampling
    /// indexes (one flag per cell, at least one cell, cells ascending).
    pub fn read_from<R: std::io::Read>(
        r: &mut crate::files::binary::BinReader<R>,
        footprints: &FootprintMap,
    ) -> Result<HypothesisSpace> {
        let frame = r.f64s("space.frame")?;
        let cols = r.count("space.cols", u32::MAX as usize)?;
        let cells = r.u32s("space.cells")?;
        let boundary: Vec<bool> = r.u8s("space.boundary")?.iter().map(|&b| b != 0).collect();
        let [x, y, yaw, cell_m] = frame[..] else {
            return Err(Error::invalid(
                "stored hypothesis space: frame is not 4 values",
            ));
        };
        if cells.is_empty()
            || boundary.len() != cells.len()
            || !cells.is_sorted()
            || cell_m.is_nan()
            || cell_m <= 0.0
        {
            return Err(Error::invalid(format!(
                "stored hypothesis space: {} cells, {} flags, cell {cell_m} m",
                cells.len(),
                boundary.len()
            )));
        }
        Ok(HypothesisSpace {
            origin: [x, y],
            yaw,
            cell_m,
            cols,
            cells,
            boundary,
            footprints: footprints.clone(),
        })
    }

    /// Whether `other` is the same region, bit for bit.
    pub fn identical(&self, other: &HypothesisSpace) -> bool {
        let bits =
            |s: &HypothesisSpace| [s.origin[0], s.origin[1], s.yaw, s.cell_m].map(f64::to_bits);
        bits(self) == bits(other)
            && (self.cols, &self.cells, &self.boundary)
                == (other.cols, &other.cells, &other.boundary)
    }
}

/// SplitMix64's increment (the golden ratio's 64-bit fraction).
pub const SPLITMIX64_INCREMENT: u64 = 0x9E37_79B9_7F4A_7C15;

/// One SplitMix64 step of state `z` (Steele, Lea & Flood 2014): a fixed pseudo-random
/// 64-bit value of `z`, for seeds and tie-breaks that must not depend on a generator's state.
#[inline]
pub fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(SPLITMIX64_INCREMENT);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::{FREE, OCCUPIED};
    use crate::map::{Footprint, Polygon};

    fn space() -> HypothesisSpace {
        let mut g = OccupancyGrid::new_filled(40, 20, 0.1, [-1.0, -1.0, 0.0], FREE);
        for c in 0..40 {
            let i = g.index(c, 0);
            g.cells[i] = OCCUPIED;
        }
        let fp = FootprintMap::new(vec![Footprint::new(
            "s",
            "snack",
            Polygon::rectangle([0.0, 0.0], [1.0, 0.5]),
        )]);
        HypothesisSpace::new(Some(&g), &fp).unwrap()
    }

    #[test]
    fn samples_are_deterministic_and_outside_footprints() {
        let s = space();
        let a = s.sample(100_000, 7);
        let b = s.sample(100_000, 7);
        assert_eq!(a, b);
        assert_ne!(a, s.sample(100_000, 8));
        for p in &a {
            assert!(
                !(p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 0.5),
                "{p:?} inside the footprint"
            );
            assert!(p.y >= -0.9, "{p:?} in the occupied bottom row");
            assert!((-std::f32::consts::PI..std::f32::consts::PI).contains(&p.theta));
        }
    }

    #[test]
    fn samples_come_in_cell_order() {
        let s = space();
        let cells: Vec<usize> = s
            .sample(50_000, 3)
            .iter()
            .map(|p| s.eligible_cell_of([p.x as f64, p.y as f64]).unwrap())
            .collect();
        // Positions are f32: one could in principle round across a cell edge; with this seed
        // none does, so the order is checked exactly.
        let inversions = cells.windows(2).filter(|w| w[1] < w[0]).count();
        assert_eq!(inversions, 0);
        assert!(cells.windows(2).filter(|w| w[1] > w[0]).count() > 100);
    }

    #[test]
    fn no_free_space_is_an_error() {
        let g = OccupancyGrid::new_filled(4, 4, 0.1, [0.0, 0.0, 0.0], OCCUPIED);
        let e = HypothesisSpace::new(Some(&g), &FootprintMap::default()).unwrap_err();
        assert!(e.to_string().contains("no free cell"), "{e}");
    }
}
