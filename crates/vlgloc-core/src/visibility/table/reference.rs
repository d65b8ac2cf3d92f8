//! The table's build as it was before the streaming build (`build.rs`), kept for the tests:
//! a table built by `build.rs` must equal, bit for bit, what this builds. It sweeps every
//! cell into one array of segment ids, then derives the entries from it in a second array.

use super::build::packed_segment;
use super::lookup::{
    CAST_EXACTLY, Candidates, MAX_TABLE_SEGMENTS, NO_ROW, TableConfig, UNSURE, VisibilityTable,
};
use crate::geometry::Aabb;
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::{Scene, Segment};
use crate::visibility::{HIT_NONE, HitCode};
use crate::{Error, Result};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::Arc;

/// Tiles used to cull segments during the build, metres.
const BUILD_TILE_M: f64 = 1.0;
/// Side of the blocks of cells that share one list of candidate sets, metres.
const CANDIDATE_BLOCK_M: f64 = 1.0;

impl VisibilityTable {
    /// The reference build: [`VisibilityTable::build`] the old way. over `bounds` for every cell whose centre satisfies `in_region`.
    ///
    /// Invariant required of the caller: `in_region(p)` implies `p` lies outside every solid
    /// of `scene` (footprints and walls); the build skips back-facing segments, which is exact
    /// only from outside.
    pub(super) fn build_reference(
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
        let entry_segments = sweep_cells(scene, bounds, &cells, bins, max_range_m);
        let mut owner: Vec<HitCode> = scene.segments.iter().map(|s| s.owner).collect();
        owner.push(HIT_NONE);
        let keys = EntryKeys {
            cells: &cells,
            segment_ids: &entry_segments,
            owner: &owner,
            nb: bins as usize,
        };
        let blocks = CandidateBlocks::of(&keys);
        let entries = blocks.fill_entries(&keys);
        drop(entry_segments);
        let candidate_base = cells
            .centres
            .iter()
            .map(|(cell, _)| blocks.block_start[blocks.block_of(*cell)] as u32)
            .collect();
        let candidates = blocks
            .keys
            .iter()
            .map(|&(_, key)| {
                let segments = key_triple(key);
                Candidates {
                    segments,
                    owners: segments.map(|id| owner[id as usize]),
                }
            })
            .collect();
        let unsure_entries = entries.par_iter().filter(|&&e| e & UNSURE != 0).count();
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
            entries,
            candidates,
            global_candidates: blocks.global,
            candidate_base,
            segments,
            unsure_entries,
            exact,
        })
    }
}

/// The table's cells: their size, the grid, and the centres inside the region (one row of
/// entries each).
struct TableCells {
    cell_m: f64,
    cols: usize,
    rows: usize,
    /// Per row: its cell (row-major index) and centre.
    centres: Vec<(usize, [f64; 2])>,
    /// cols×rows → row, or [`NO_ROW`].
    row_of_cell: Vec<u32>,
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
                let centres = region_centres(bounds, in_region, cell_m, cols, rows);
                // Peak of the build: segment ids and entries, u16 each, plus the cell index.
                let bytes = (centres.len() as f64) * f64::from(bins) * 4.0 + index_bytes;
                if bytes <= config.max_bytes as f64 {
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

/// The cells (row-major index, centre) of a `cols × rows` lattice of `cell_m` over
/// `bounds` whose centre is in the region.
fn region_centres(
    bounds: Aabb,
    in_region: &(dyn Fn([f64; 2]) -> bool + Sync),
    cell_m: f64,
    cols: usize,
    rows: usize,
) -> Vec<(usize, [f64; 2])> {
    (0..rows)
        .into_par_iter()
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

/// Per row and bin, the id of the first segment the ray from the cell centre crosses
/// (`scene.segments.len()` for none).
fn sweep_cells(
    scene: &Scene,
    bounds: Aabb,
    cells: &TableCells,
    bins: u32,
    max_range_m: f64,
) -> Vec<u16> {
    let none = scene.segments.len() as u16;
    let dirs: Vec<[f64; 2]> = (0..bins)
        .map(|k| bin_angle(k, bins))
        .map(|a| [a.cos(), a.sin()])
        .collect();
    let nb = bins as usize;
    let mut entry_segments = vec![none; cells.centres.len() * nb];
    let tiles = SegmentTiles::new(scene, bounds, max_range_m);
    entry_segments
        .par_chunks_mut(nb)
        .zip(cells.centres.par_iter())
        .for_each_init(Vec::new, |best_t, (row, (_, c))| {
            sweep_cell(*c, tiles.candidates(*c), &dirs, max_range_m, best_t, row)
        });
    entry_segments
}

/// What each swept entry becomes: its owner when sure, else the key of its candidate set.
struct EntryKeys<'a> {
    cells: &'a TableCells,
    segment_ids: &'a [u16],
    /// Per segment id its owner ([`HIT_NONE`] at the end, for none).
    owner: &'a [HitCode],
    nb: usize,
}

impl EntryKeys<'_> {
    /// The rows of the 4 adjacent cells, where the table has them.
    fn neighbour_rows(&self, cell: usize) -> [Option<usize>; 4] {
        let (cols, rows) = (self.cells.cols, self.cells.rows);
        let (c, r) = (cell % cols, cell / cols);
        let at = |c: usize, r: usize| {
            Some(self.cells.row_of_cell[r * cols + c])
                .filter(|&x| x != NO_ROW)
                .map(|x| x as usize)
        };
        [
            (c > 0).then(|| at(c - 1, r)).flatten(),
            (c + 1 < cols).then(|| at(c + 1, r)).flatten(),
            (r > 0).then(|| at(c, r - 1)).flatten(),
            (r + 1 < rows).then(|| at(c, r + 1)).flatten(),
        ]
    }

    /// Per bin of `row` (the row of `cell`): `Err(owner)` when sure, `Ok(key)` when unsure.
    /// An entry is unsure when its owner differs from a neighbour's, in angle or in
    /// position; its key is then the sorted ids of the segments at bins k − 1, k, k + 1.
    fn row_keys(&self, row: usize, cell: usize) -> impl Iterator<Item = Result<u64, HitCode>> + '_ {
        let nb = self.nb;
        let own = &self.segment_ids[row * nb..(row + 1) * nb];
        let neighbours: Vec<&[u16]> = self
            .neighbour_rows(cell)
            .into_iter()
            .flatten()
            .map(|n| &self.segment_ids[n * nb..(n + 1) * nb])
            .collect();
        let owner = self.owner;
        (0..nb).map(move |k| {
            let o = owner[own[k] as usize];
            let mut triple = [own[(k + nb - 1) % nb], own[k], own[(k + 1) % nb]];
            let differs = owner[triple[0] as usize] != o
                || owner[triple[2] as usize] != o
                || neighbours.iter().any(|n| owner[n[k] as usize] != o);
            if !differs {
                return Err(o);
            }
            triple.sort_unstable();
            Ok(triple_key(triple))
        })
    }
}

/// The distinct candidate sets of unsure entries, deduplicated per block of cells so an
/// entry's 15-bit index stays local however large the map — or in one list when all fit.
struct CandidateBlocks {
    /// (block, key), sorted; each block's at most [`CAST_EXACTLY`] sets.
    keys: Vec<(u32, u64)>,
    /// Per block: where its sets start in `keys` (one more at the end).
    block_start: Vec<usize>,
    /// A single block: indices are global, so scoring can precompute per query what each
    /// set could add (`PackedMarks`).
    global: bool,
    cols: usize,
    side: usize,
    block_cols: usize,
}

impl CandidateBlocks {
    fn of(keys: &EntryKeys) -> CandidateBlocks {
        let cells = keys.cells;
        let side = ((CANDIDATE_BLOCK_M / cells.cell_m).round() as usize).max(1);
        let mut blocks = CandidateBlocks {
            keys: vec![],
            block_start: vec![],
            global: false,
            cols: cells.cols,
            side,
            block_cols: cells.cols.div_ceil(side),
        };
        let mut all: Vec<(u32, u64)> = cells
            .centres
            .par_iter()
            .enumerate()
            .flat_map_iter(|(row, (cell, _))| {
                let b = blocks.grid_block(*cell) as u32;
                let mut k: Vec<(u32, u64)> = keys
                    .row_keys(row, *cell)
                    .filter_map(|e| Some((b, e.ok()?)))
                    .collect();
                k.sort_unstable();
                k.dedup();
                k
            })
            .collect();
        all.par_sort_unstable();
        all.dedup();
        blocks.global = all.len() <= CAST_EXACTLY as usize;
        if blocks.global {
            all.iter_mut().for_each(|k| k.0 = 0);
            all.par_sort_unstable();
            all.dedup();
        }
        let n_blocks = if blocks.global {
            1
        } else {
            blocks.block_cols * cells.rows.div_ceil(side)
        };
        let mut block_start = vec![0usize; n_blocks + 1];
        all.retain(|&(b, _)| {
            let n = &mut block_start[b as usize + 1];
            *n += 1;
            *n <= CAST_EXACTLY as usize
        });
        for b in 0..n_blocks {
            block_start[b + 1] = block_start[b] + block_start[b + 1].min(CAST_EXACTLY as usize);
        }
        blocks.keys = all;
        blocks.block_start = block_start;
        blocks
    }

    fn grid_block(&self, cell: usize) -> usize {
        (cell / self.cols / self.side) * self.block_cols + (cell % self.cols) / self.side
    }

    fn block_of(&self, cell: usize) -> usize {
        if self.global {
            0
        } else {
            self.grid_block(cell)
        }
    }

    /// The entries, row by row: the owner when sure, else [`UNSURE`] | the index of its
    /// candidate set in its block ([`CAST_EXACTLY`] when the block had no room for it).
    fn fill_entries(&self, keys: &EntryKeys) -> Vec<u16> {
        let nb = keys.nb;
        // Filled in place: collecting would grow the largest allocation of the build.
        let mut entries = vec![0u16; keys.cells.centres.len() * nb];
        entries
            .par_chunks_mut(nb)
            .zip(keys.cells.centres.par_iter())
            .enumerate()
            .for_each(|(row, (out, (cell, _)))| {
                let b = self.block_of(*cell);
                let block = &self.keys[self.block_start[b]..self.block_start[b + 1]];
                for (o, e) in out.iter_mut().zip(keys.row_keys(row, *cell)) {
                    *o = match e {
                        Err(owner) => owner,
                        Ok(key) => {
                            UNSURE
                                | block
                                    .binary_search_by_key(&key, |k| k.1)
                                    .map_or(CAST_EXACTLY, |i| i as u16)
                        }
                    };
                }
            });
        entries
    }
}

/// Sorted segment ids of a candidate set, packed for deduplication.
fn triple_key(t: [u16; 3]) -> u64 {
    (t[0] as u64) << 32 | (t[1] as u64) << 16 | t[2] as u64
}

fn key_triple(key: u64) -> [u16; 3] {
    [(key >> 32) as u16, (key >> 16) as u16, key as u16]
}

/// Direction of bin k: −π + k·2π/B.
fn bin_angle(k: u32, bins: u32) -> f64 {
    -PI + k as f64 * 2.0 * PI / bins as f64
}

/// Fill one row: for every front-facing segment within range, the bins inside its angular
/// span get the segment's id where it is the nearest so far.
fn sweep_cell(
    c: [f64; 2],
    candidates: &[(u16, Segment)],
    dirs: &[[f64; 2]],
    max_range_m: f64,
    best_t: &mut Vec<f64>,
    row: &mut [u16],
) {
    let bins = dirs.len();
    let step = 2.0 * PI / bins as f64;
    best_t.clear();
    best_t.resize(bins, max_range_m);
    for (id, s) in candidates {
        if !s.faces(c) || s.distance_to(c) >= max_range_m {
            continue;
        }
        let ra = [s.a[0] - c[0], s.a[1] - c[1]];
        let rb = [s.b[0] - c[0], s.b[1] - c[1]];
        let e = [s.b[0] - s.a[0], s.b[1] - s.a[1]];
        // Facing segments run clockwise as seen from c: the span is [angle(b), angle(a)].
        let start = rb[1].atan2(rb[0]);
        let mut span = ra[1].atan2(ra[0]) - start;
        if span < 0.0 {
            span += 2.0 * PI;
        }
        let k0 = ((start + PI) / step).ceil() as i64;
        let k1 = ((start + span + PI) / step).floor() as i64;
        let num = ra[0] * e[1] - ra[1] * e[0];
        for k in k0..=k1 {
            let kb = k.rem_euclid(bins as i64) as usize;
            let d = dirs[kb];
            let den = d[0] * e[1] - d[1] * e[0];
            if den == 0.0 {
                continue;
            }
            let t = num / den;
            if t >= 0.0 && t < best_t[kb] {
                best_t[kb] = t;
                row[kb] = *id;
            }
        }
    }
}

/// Segments (with their ids) bucketed by square tiles, each tile listing the segments
/// within max range of it.
struct SegmentTiles {
    origin: [f64; 2],
    cols: usize,
    rows: usize,
    lists: Vec<Vec<(u16, Segment)>>,
}

impl SegmentTiles {
    fn new(scene: &Scene, bounds: Aabb, max_range_m: f64) -> SegmentTiles {
        let cols = ((bounds.width() / BUILD_TILE_M).ceil() as usize).max(1);
        let rows = ((bounds.height() / BUILD_TILE_M).ceil() as usize).max(1);
        let lists = (0..cols * rows)
            .into_par_iter()
            .map(|i| {
                let (c, r) = (i % cols, i / cols);
                let centre = [
                    bounds.min[0] + (c as f64 + 0.5) * BUILD_TILE_M,
                    bounds.min[1] + (r as f64 + 0.5) * BUILD_TILE_M,
                ];
                let reach = max_range_m + BUILD_TILE_M * std::f64::consts::FRAC_1_SQRT_2;
                scene
                    .segments
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.distance_to(centre) < reach)
                    .map(|(id, s)| (id as u16, *s))
                    .collect()
            })
            .collect();
        SegmentTiles {
            origin: bounds.min,
            cols,
            rows,
            lists,
        }
    }

    fn candidates(&self, p: [f64; 2]) -> &[(u16, Segment)] {
        let c = (((p[0] - self.origin[0]) / BUILD_TILE_M) as usize).min(self.cols - 1);
        let r = (((p[1] - self.origin[1]) / BUILD_TILE_M) as usize).min(self.rows - 1);
        &self.lists[r * self.cols + c]
    }
}
