//! Building the table: the cells of the region (coarsened to the memory budget), then band
//! by band of cell rows the sweep of every cell's bins against the nearby front-facing
//! segments (`sweep.rs`) and the entries derived from it (`entries.rs`), written in place
//! into the finished table.

use super::entries::{self, EntryInput};
use super::lookup::{Candidates, MAX_TABLE_SEGMENTS, NO_ROW, TableConfig, VisibilityTable};
use super::sweep::{SegmentTiles, Sweep};
use crate::geometry::Aabb;
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::{Scene, Segment};
use crate::visibility::{HIT_NONE, HitCode};
use crate::{Error, Result};
use rayon::prelude::*;
use std::sync::Arc;

impl VisibilityTable {
    /// Build the table over `bounds` for every cell whose centre satisfies `in_region`.
    ///
    /// Invariant required of the caller: `in_region(p)` implies `p` lies outside every solid
    /// of `scene` (footprints and walls); the build skips back-facing segments, which is exact
    /// only from outside.
    pub fn build(
        scene: &Scene,
        exact: Arc<ExactVisibility>,
        bounds: Aabb,
        in_region: &(dyn Fn([f64; 2]) -> bool + Sync),
        max_range_m: f64,
        config: TableConfig,
    ) -> Result<VisibilityTable> {
        if scene.segments.len() > MAX_TABLE_SEGMENTS {
            return Err(Error::invalid(format!(
                "the scene has {} boundary segments; the visibility table holds at most {MAX_TABLE_SEGMENTS} (use exact visibility)",
                scene.segments.len()
            )));
        }
        let bins = config.angle_bins.max(4);
        let cells = TableCells::within_budget(bounds, in_region, bins, config)?;
        let tiles = SegmentTiles::new(scene, bounds, max_range_m);
        let sweep = Sweep::new(scene.segments.len(), &tiles, bins, max_range_m);
        let mut owner: Vec<HitCode> = scene.segments.iter().map(|s| s.owner).collect();
        owner.push(HIT_NONE);
        let built = entries::stream(&EntryInput {
            cells: &cells,
            sweep: &sweep,
            owner: &owner,
            nb: bins as usize,
        });
        let candidates = (built.keys.iter())
            .map(|&(_, key)| {
                let segments = entries::key_triple(key);
                Candidates {
                    segments,
                    owners: segments.map(|id| owner[id as usize]),
                }
            })
            .collect();
        let segments = scene.segments.iter().map(packed_segment).collect();
        Ok(VisibilityTable {
            origin: [bounds.min[0] as f32, bounds.min[1] as f32],
            cell_m: cells.cell_m as f32,
            inv_cell: (1.0 / cells.cell_m) as f32,
            cols: cells.cols,
            rows: cells.rows,
            bins,
            half_bin_turns: (2_147_483_648.0 / bins as f64).round() as u32,
            max_range_m: max_range_m as f32,
            row_of_cell: cells.row_of_cell,
            entries: built.entries,
            candidates,
            global_candidates: built.global,
            candidate_base: built.candidate_base,
            segments,
            unsure_entries: built.unsure,
            exact,
        })
    }
}

/// A segment as the table resolves against it: start point and edge vector, f32.
pub(super) fn packed_segment(s: &Segment) -> [f32; 4] {
    [
        s.a[0] as f32,
        s.a[1] as f32,
        (s.b[0] - s.a[0]) as f32,
        (s.b[1] - s.a[1]) as f32,
    ]
}

/// The table's cells: their size, the grid, and the centres inside the region (one row of
/// entries each).
pub(super) struct TableCells {
    pub(super) cell_m: f64,
    pub(super) cols: usize,
    pub(super) rows: usize,
    /// Per row: its cell (row-major index) and centre.
    pub(super) centres: Vec<(usize, [f64; 2])>,
    /// cols×rows → row, or [`NO_ROW`].
    pub(super) row_of_cell: Vec<u32>,
}

/// Table cells are coarsened no further than this: beyond, the table is refused (the
/// query can cast exactly) rather than built past its memory budget.
const MAX_TABLE_CELL_M: f64 = 1.0;

impl TableCells {
    /// The cells at `config.cell_m`, coarsened by 10% steps until the build fits
    /// `config.max_bytes`; an error when it does not fit even with cells past
    /// [`MAX_TABLE_CELL_M`].
    fn within_budget(
        bounds: Aabb,
        in_region: &(dyn Fn([f64; 2]) -> bool + Sync),
        bins: u32,
        config: TableConfig,
    ) -> Result<TableCells> {
        let mut cell_m = config.cell_m;
        let (cols, rows, centres) = loop {
            let side = |length: f64| (length / cell_m).ceil().max(1.0);
            let (cols_f, rows_f) = (side(bounds.width()), side(bounds.height()));
            // The cell index alone (4 bytes a cell) is checked before any centre is listed.
            let index_bytes = cols_f * rows_f * 4.0;
            if index_bytes <= config.max_bytes as f64 {
                let (cols, rows) = (cols_f as usize, rows_f as usize);
                // The budget as the build was first sized: segment ids and entries, u16
                // each, plus the cell index. (The build now holds the ids of a few rows
                // only; the cell size is still chosen so, which keeps every table as it was.)
                let fits = |n: usize| {
                    (n as f64) * f64::from(bins) * 4.0 + index_bytes <= config.max_bytes as f64
                };
                let lattice = Lattice {
                    bounds,
                    cell_m,
                    cols,
                    rows,
                };
                if let Some(centres) = lattice.centres_while(in_region, fits) {
                    break (cols, rows, centres);
                }
            }
            if cell_m > MAX_TABLE_CELL_M {
                return Err(Error::invalid(format!(
                    "the visibility table over {:.0} × {:.0} m does not fit in {} bytes \
                     (max_bytes) even with {cell_m:.2} m cells; localize with exact visibility",
                    bounds.width(),
                    bounds.height(),
                    config.max_bytes
                )));
            }
            cell_m *= 1.1;
        };
        let mut row_of_cell = vec![NO_ROW; cols * rows];
        for (row, (cell, _)) in centres.iter().enumerate() {
            // Fewer rows than `max_bytes / 4`, and NO_ROW stays free.
            row_of_cell[*cell] = u32::try_from(row)
                .ok()
                .filter(|&r| r != NO_ROW)
                .ok_or_else(|| Error::invalid("the visibility table has too many cells"))?;
        }
        Ok(TableCells {
            cell_m,
            cols,
            rows,
            centres,
            row_of_cell,
        })
    }
}

/// A `cols × rows` lattice of `cell_m` cells over `bounds`.
struct Lattice {
    bounds: Aabb,
    cell_m: f64,
    cols: usize,
    rows: usize,
}

/// Lattice cells listed per batch before the count is checked against the budget.
const CENTRES_BATCH: usize = 1 << 16;

impl Lattice {
    /// The cells (row-major index, centre) whose centre is in the region, or `None` as soon
    /// as their count no longer `fits`: a lattice too fine for the budget is given up after
    /// about as many cells as the budget holds, not after all of them.
    fn centres_while(
        &self,
        in_region: &(dyn Fn([f64; 2]) -> bool + Sync),
        fits: impl Fn(usize) -> bool,
    ) -> Option<Vec<(usize, [f64; 2])>> {
        let batch_rows = (CENTRES_BATCH / self.cols).max(1);
        let mut out = vec![];
        for r0 in (0..self.rows).step_by(batch_rows) {
            out.extend(self.centres_in(in_region, r0..(r0 + batch_rows).min(self.rows)));
            if !fits(out.len()) {
                return None;
            }
        }
        fits(out.len()).then_some(out)
    }

    /// The cells of rows `rows` whose centre is in the region, row-major.
    fn centres_in(
        &self,
        in_region: &(dyn Fn([f64; 2]) -> bool + Sync),
        rows: std::ops::Range<usize>,
    ) -> Vec<(usize, [f64; 2])> {
        let (bounds, cell_m, cols) = (self.bounds, self.cell_m, self.cols);
        rows.into_par_iter()
            .flat_map_iter(|r| {
                (0..cols).filter_map(move |c| {
                    let p = [
                        bounds.min[0] + (c as f64 + 0.5) * cell_m,
                        bounds.min[1] + (r as f64 + 0.5) * cell_m,
                    ];
                    in_region(p).then_some((r * cols + c, p))
                })
            })
            .collect()
    }
}
