//! Uniform pose hypotheses over the free space that lies outside every footprint.
//!
//! Positions are drawn uniformly over the eligible cells (free in the occupancy grid, centre
//! outside every footprint; without a grid, the footprints' bounding box at 5 cm minus their
//! interiors), θ uniformly in [−π, π). The stream is a pure function of the seed: chunks
//! of fixed size each get their own ChaCha8 stream, so the result does not depend on the
//! number of threads. Hypotheses are returned ordered by cell, which keeps the lookups of
//! neighbouring hypotheses in the same cache lines; the order is part of the deterministic
//! output, shared by every method.

use crate::geometry::{Aabb, BoxBuckets, Pose2f};
use crate::map::{FootprintMap, OccupancyGrid};
use crate::{Error, Result};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

const CHUNK: usize = 1 << 16;
/// Sampling cell size when the map has no occupancy grid, unless the footprints' box needs
/// more than [`MAX_SAMPLING_CELLS`] of them.
const NO_GRID_CELL_M: f64 = 0.05;
/// The most cells a map without an occupancy grid is sampled on: as many as the largest
/// map image by default (`--max-grid-cells`), so such a map costs no more than one with a
/// grid. 5 cm cells reach it at 250 × 250 m; a larger box gets coarser cells (positions
/// stay uniform within each cell, and cells a footprint edge crosses are tested exactly).
pub const MAX_SAMPLING_CELLS: usize = 25_000_000;

/// The sampling region: eligible cells of an axis-aligned grid.
#[derive(Clone, Debug)]
pub struct HypothesisSpace {
    origin: [f64; 2],
    yaw: f64,
    cell_m: f64,
    cols: usize,
    rows: usize,
    /// Eligible cells as row-major indices, ascending (`cols × rows` fits in u32).
    cells: Vec<u32>,
    /// Per eligible cell: whether a footprint boundary may pass through it (then samples are
    /// tested exactly against the footprints).
    boundary: Vec<bool>,
    footprints: FootprintMap,
    /// What the lookups above are made fast by, derived from the fields above.
    index: SpaceIndex,
}

/// Derived from a region: the lattice's rotation, per lattice cell whether it is eligible
/// and a boundary cell (one byte where a binary search over the cells took 22 steps), and
/// the footprints bucketed by their boxes (a point is tested against the few whose box
/// may hold it, not against all of them).
#[derive(Clone, Debug, Default)]
struct SpaceIndex {
    sin_cos: (f64, f64),
    /// Per lattice cell: [`NOT_ELIGIBLE`], [`ELIGIBLE`] or [`ELIGIBLE_BOUNDARY`].
    code: Vec<u8>,
    footprints: BoxBuckets,
}

const NOT_ELIGIBLE: u8 = 0;
const ELIGIBLE: u8 = 1;
const ELIGIBLE_BOUNDARY: u8 = 2;

impl SpaceIndex {
    fn of(yaw: f64, lattice: usize, cells: &[u32], boundary: &[bool], fm: &FootprintMap) -> Self {
        let mut code = vec![NOT_ELIGIBLE; lattice];
        for (&c, &b) in cells.iter().zip(boundary) {
            code[c as usize] = if b { ELIGIBLE_BOUNDARY } else { ELIGIBLE };
        }
        let boxes: Vec<Aabb> = fm.footprints.iter().map(ring_box).collect();
        SpaceIndex {
            sin_cos: yaw.sin_cos(),
            code,
            footprints: BoxBuckets::new(&boxes),
        }
    }
}

/// The box of every ring of a footprint, holes included (the even-odd test counts them).
fn ring_box(f: &crate::map::Footprint) -> Aabb {
    (f.polygons.iter().flat_map(|p| p.rings()))
        .fold(Aabb::empty(), |b, r| b.union(&Aabb::of_points(r)))
}

impl HypothesisSpace {
    pub fn new(grid: Option<&OccupancyGrid>, footprints: &FootprintMap) -> Result<HypothesisSpace> {
        let (origin, yaw, cell_m, cols, rows) = match grid {
            Some(g) => (
                [g.origin[0], g.origin[1]],
                g.origin[2],
                g.resolution_m,
                g.width,
                g.height,
            ),
            None => footprint_lattice(footprints)?,
        };
        let n = cols
            .checked_mul(rows)
            .and_then(|n| u32::try_from(n).ok())
            .ok_or_else(|| {
                Error::invalid(format!(
                    "{cols} × {rows} sampling cells; hypotheses index at most {} (u32)",
                    u32::MAX
                ))
            })?;
        let free = |i: usize| grid.is_none_or(|g| OccupancyGrid::is_free_value(g.cells[i]));
        let space = HypothesisSpace {
            origin,
            yaw,
            cell_m,
            cols,
            rows,
            cells: vec![],
            boundary: vec![],
            footprints: footprints.clone(),
            index: SpaceIndex::default(),
        };
        let classified = space.classify(n, &free);
        if classified.is_empty() {
            return Err(Error::invalid(if grid.is_some() {
                "no free cell outside the footprints: the occupancy grid has no free space (value 0) left for hypotheses"
            } else {
                "no space outside the footprints: without an occupancy grid, hypotheses fill the footprints' bounding box minus their interiors, and nothing is left"
            }));
        }
        let (cells, boundary): (Vec<u32>, Vec<bool>) = classified.into_iter().unzip();
        let index = SpaceIndex::of(yaw, n as usize, &cells, &boundary, footprints);
        Ok(HypothesisSpace {
            cells,
            boundary,
            index,
            ..space
        })
    }

    /// The free cells of the `n` (row-major) whose centre is outside every footprint, each
    /// with whether a footprint's box, grown by half a cell diagonal, reaches its centre.
    /// Each row tests only the footprints whose grown box spans its centre line, so the
    /// work is the cells times the footprints per row, not times all of them.
    fn classify(&self, n: u32, free: &(dyn Fn(usize) -> bool + Sync)) -> Vec<(u32, bool)> {
        let half_diag = self.cell_m * std::f64::consts::FRAC_1_SQRT_2;
        let grown: Vec<Aabb> = (self.footprints.footprints.iter())
            .map(|f| {
                let b = f.aabb();
                Aabb {
                    min: [b.min[0] - half_diag, b.min[1] - half_diag],
                    max: [b.max[0] + half_diag, b.max[1] + half_diag],
                }
            })
            .collect();
        let spans = self.row_spans(&grown);
        let cols = self.cols as u32;
        (0..n / cols.max(1))
            .into_par_iter()
            .flat_map_iter(|row| {
                let line = (f64::from(row) + 0.5) * self.cell_m;
                let reach = spans.partition_point(|s| s.0 <= line);
                let near: Vec<usize> = (spans[..reach].iter())
                    .filter(|s| line <= s.1)
                    .map(|s| s.2)
                    .collect();
                let (grown, footprints) = (&grown, &self.footprints.footprints);
                (row * cols..(row + 1) * cols).filter_map(move |i| {
                    if !free(i as usize) {
                        return None;
                    }
                    let c = self.cell_center(i as usize);
                    let mut near_boundary = false;
                    for &k in &near {
                        if !grown[k].contains(c) {
                            continue;
                        }
                        if footprints[k].contains(c) {
                            return None;
                        }
                        near_boundary = true;
                    }
                    Some((i, near_boundary))
                })
            })
            .collect()
    }

    /// Per footprint, the lattice rows' centre-line coordinates (metres along the lattice's
    /// y axis) its grown box may reach, as (low, high, footprint), sorted by low. The box's
    /// corners are rotated into the lattice frame, so the span holds for rotated grids too;
    /// a micrometre of slack covers the rounding of that rotation.
    fn row_spans(&self, grown: &[Aabb]) -> Vec<(f64, f64, usize)> {
        const SLACK_M: f64 = 1e-6;
        let (s, c) = self.yaw.sin_cos();
        let mut spans: Vec<(f64, f64, usize)> = (grown.iter().enumerate())
            .map(|(k, b)| {
                let ys = [b.min, [b.max[0], b.min[1]], b.max, [b.min[0], b.max[1]]]
                    .map(|p| -s * (p[0] - self.origin[0]) + c * (p[1] - self.origin[1]));
                let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (lo - SLACK_M, hi + SLACK_M, k)
            })
            .collect();
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        spans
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
        self.cells.len() * 4
            + self.boundary.len()
            + vertices * 16
            + self.index.code.len()
            + self.index.footprints.memory_bytes()
    }

    /// Whether a map-frame position is in the sampling region (cell eligible, and outside
    /// every footprint).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self.lattice_cell_of(p).map(|i| self.index.code[i]) {
            Some(ELIGIBLE) => true,
            Some(ELIGIBLE_BOUNDARY) => !self.footprints_contain(p),
            _ => false,
        }
    }

    /// Whether `p` is inside a footprint: [`FootprintMap::contains`], testing only the
    /// footprints whose box may hold `p`.
    fn footprints_contain(&self, p: [f64; 2]) -> bool {
        let all = &self.footprints.footprints;
        (self.index.footprints.candidates(p).iter()).any(|&k| all[k as usize].contains(p))
    }

    /// Row-major index of the lattice cell containing `p`, if any.
    fn lattice_cell_of(&self, p: [f64; 2]) -> Option<usize> {
        let (s, c) = self.index.sin_cos;
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        let gx = (c * dx + s * dy) / self.cell_m;
        let gy = (-s * dx + c * dy) / self.cell_m;
        // `contains` is false for NaN, so a non-finite position is in no cell.
        if !((0.0..self.cols as f64).contains(&gx) && (0.0..self.rows as f64).contains(&gy)) {
            return None;
        }
        let i = gy as usize * self.cols + gx as usize;
        (i < self.index.code.len()).then_some(i)
    }

    /// Index into the eligible cells of the cell containing `p`, if it is eligible.
    #[cfg(test)]
    fn eligible_cell_of(&self, p: [f64; 2]) -> Option<usize> {
        let i = u32::try_from(self.lattice_cell_of(p)?).ok()?;
        self.cells.binary_search(&i).ok()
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
            while self.footprints_contain(p) {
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
            u32::try_from(k).expect("the eligible cells are indexed by u32 (checked in new)"),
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
        w.u64(self.rows as u64)?;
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
        let rows = r.count("space.rows", u32::MAX as usize)?;
        let cells = r.u32s("space.cells")?;
        let boundary: Vec<bool> = r.u8s("space.boundary")?.iter().map(|&b| b != 0).collect();
        let [x, y, yaw, cell_m] = frame[..] else {
            return Err(Error::invalid(
                "stored hypothesis space: frame is not 4 values",
            ));
        };
        let lattice = cols.checked_mul(rows).filter(|&n| n <= u32::MAX as usize);
        let in_lattice = |c: &u32| lattice.is_some_and(|n| (*c as usize) < n);
        if cells.is_empty()
            || !cells.iter().all(in_lattice)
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
        // In the lattice, checked above.
        let lattice = lattice.unwrap_or_default();
        let index = SpaceIndex::of(yaw, lattice, &cells, &boundary, footprints);
        Ok(HypothesisSpace {
            origin: [x, y],
            yaw,
            cell_m,
            cols,
            rows,
            cells,
            boundary,
            footprints: footprints.clone(),
            index,
        })
    }

    /// Whether `other` is the same region, bit for bit.
    pub fn identical(&self, other: &HypothesisSpace) -> bool {
        let bits =
            |s: &HypothesisSpace| [s.origin[0], s.origin[1], s.yaw, s.cell_m].map(f64::to_bits);
        bits(self) == bits(other)
            && (self.cols, self.rows, &self.cells, &self.boundary)
                == (other.cols, other.rows, &other.cells, &other.boundary)
    }
}

/// The lattice (origin, yaw, cell, cols, rows) over the footprints' bounding box: 5 cm
/// cells, or coarser ones when the box would need more than [`MAX_SAMPLING_CELLS`].
fn footprint_lattice(footprints: &FootprintMap) -> Result<([f64; 2], f64, f64, usize, usize)> {
    let bb = footprints.aabb();
    if bb.is_empty() {
        return Err(Error::invalid(
            "no occupancy grid and no footprints: nowhere to place hypotheses",
        ));
    }
    let (w, h) = (bb.width(), bb.height());
    if !(w.is_finite() && h.is_finite()) {
        return Err(Error::invalid(format!(
            "the footprints' bounding box is {w} × {h} m: not a place to sample hypotheses"
        )));
    }
    let max = MAX_SAMPLING_CELLS as f64;
    let side = |length: f64, cell: f64| (length / cell).ceil().max(1.0);
    // The cell whose square tiles the box's area in `max` cells; rounding each side up can
    // add a row and a column, which the loop takes off in 1% steps.
    let mut cell_m = NO_GRID_CELL_M.max((w * h / max).sqrt());
    while side(w, cell_m) * side(h, cell_m) > max {
        cell_m *= 1.01;
    }
    // Both sides are at most `max` here, so the conversions are exact.
    let (cols, rows) = (side(w, cell_m) as usize, side(h, cell_m) as usize);
    Ok((bb.min, 0.0, cell_m, cols, rows))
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
    fn positions_past_the_last_row_or_not_finite_are_in_no_cell() {
        // 4 × 4 free cells of 1 m. Row 2³⁰ makes the row-major index 2³², which `as u32`
        // wrapped onto cell 0; NaN passed every comparison and landed in cell 0 too.
        let g = OccupancyGrid::new_filled(4, 4, 1.0, [0.0, 0.0, 0.0], FREE);
        let s = HypothesisSpace::new(Some(&g), &FootprintMap::default()).unwrap();
        assert_eq!(s.eligible_cell_of([0.5, 0.5]), Some(0));
        let wraps = (1u64 << 30) as f64 + 0.5;
        for p in [
            [0.5, wraps],
            [0.5, 4.5],
            [f64::NAN, 0.5],
            [0.5, f64::NAN],
            [4.5, 0.5],
        ] {
            assert_eq!(s.eligible_cell_of(p), None, "{p:?}");
            assert!(!s.contains(p), "{p:?}");
        }
    }

    #[test]
    fn a_large_map_without_a_grid_is_sampled_on_boundedly_many_cells() {
        // 300 × 300 m at 5 cm would be 36 million cells.
        let fp = FootprintMap::new(vec![
            Footprint::new("a", "a", Polygon::rectangle([0.0, 0.0], [1.0, 1.0])),
            Footprint::new("b", "b", Polygon::rectangle([299.0, 299.0], [300.0, 300.0])),
        ]);
        let s = HypothesisSpace::new(None, &fp).unwrap();
        assert!(s.eligible_cells() <= 25_000_000, "{}", s.eligible_cells());
        assert!(
            (s.area_m2() - (300.0 * 300.0 - 2.0)).abs() < 300.0,
            "{}",
            s.area_m2()
        );
        assert!(s.contains([150.0, 150.0]) && !s.contains([0.5, 0.5]));
    }

    #[test]
    fn no_free_space_is_an_error() {
        let g = OccupancyGrid::new_filled(4, 4, 0.1, [0.0, 0.0, 0.0], OCCUPIED);
        let e = HypothesisSpace::new(Some(&g), &FootprintMap::default()).unwrap_err();
        assert!(e.to_string().contains("no free cell"), "{e}");
    }
}
