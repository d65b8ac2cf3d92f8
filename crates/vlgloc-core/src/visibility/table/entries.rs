//! The entries of the table, streamed band by band of cell rows: each band's cells are
//! swept (with the rows either side, which the unsure test reads), its entries written in
//! place into the finished table, and its blocks' candidate sets deduplicated. Only the
//! swept ids of a band and its two neighbouring rows are held, not a second array as large
//! as the table.
//!
//! An entry is unsure when its owner differs from a neighbour's, in angle (bins k ± 1) or
//! in position (the 4 adjacent cells); its candidate set is the sorted ids of the segments
//! at bins k − 1, k, k + 1, deduplicated per block of cells so an entry's 15-bit index stays
//! local however large the map — or in one list when all fit.

use super::build::TableCells;
use super::lookup::{CAST_EXACTLY, NO_ROW, UNSURE};
use super::sweep::Sweep;
use crate::visibility::HitCode;
use rayon::prelude::*;

/// Side of the blocks of cells that share one list of candidate sets, metres.
const CANDIDATE_BLOCK_M: f64 = 1.0;

pub(super) struct EntryInput<'a> {
    pub(super) cells: &'a TableCells,
    pub(super) sweep: &'a Sweep<'a>,
    /// Per segment id its owner ([`crate::visibility::HIT_NONE`] at the end, for none).
    pub(super) owner: &'a [HitCode],
    pub(super) nb: usize,
}

/// The entries and candidate sets of a table.
pub(super) struct Built {
    /// Per (row, bin): the owner when sure, else [`UNSURE`] | the index of its candidate set
    /// in its block ([`CAST_EXACTLY`] when the block had no room for it).
    pub(super) entries: Vec<u16>,
    /// (block, key), sorted; each block's at most [`CAST_EXACTLY`] sets.
    pub(super) keys: Vec<(u32, u64)>,
    pub(super) global: bool,
    /// Per row: where its block's sets start in `keys`.
    pub(super) candidate_base: Vec<u32>,
    pub(super) unsure: usize,
}

/// The block grid: `side` cells a side, `block_cols` blocks a row of blocks.
struct Blocks {
    cols: usize,
    side: usize,
    block_cols: usize,
}

impl Blocks {
    fn of(&self, cell: usize) -> usize {
        (cell / self.cols / self.side) * self.block_cols + (cell % self.cols) / self.side
    }
}

/// The swept ids of the table rows `first..first + ids.len() / nb`.
struct Window {
    first: usize,
    ids: Vec<u16>,
}

impl Window {
    /// Move the window to rows `lo..hi` (never backwards): the rows it already holds are
    /// kept, the new ones swept.
    fn advance(&mut self, lo: usize, hi: usize, input: &EntryInput) {
        let nb = input.nb;
        let held_end = self.first + self.ids.len() / nb;
        let keep_from = lo.clamp(self.first, held_end);
        self.ids.drain(..(keep_from - self.first) * nb);
        if keep_from == held_end {
            self.ids.clear();
        }
        let from = if self.ids.is_empty() { lo } else { held_end };
        self.first = lo;
        let old = self.ids.len();
        self.ids.resize((hi - lo) * nb, input.sweep.none);
        input
            .sweep
            .rows(&input.cells.centres[from..hi], &mut self.ids[old..]);
    }

    fn row(&self, row: usize, nb: usize) -> &[u16] {
        let at = (row - self.first) * nb;
        &self.ids[at..at + nb]
    }
}

/// The whole table's entries, band after band.
pub(super) fn stream(input: &EntryInput) -> Built {
    let (cells, nb) = (input.cells, input.nb);
    let side = ((CANDIDATE_BLOCK_M / cells.cell_m).round() as usize).max(1);
    let blocks = Blocks {
        cols: cells.cols,
        side,
        block_cols: cells.cols.div_ceil(side),
    };
    // Per grid row: its first table row (rows are in cell order).
    let mut row_start = vec![0usize; cells.rows + 1];
    for (cell, _) in &cells.centres {
        row_start[cell / cells.cols + 1] += 1;
    }
    for r in 0..cells.rows {
        row_start[r + 1] += row_start[r];
    }
    let n_blocks = blocks.block_cols * cells.rows.div_ceil(side);
    let mut keys = BlockKeys {
        keys: vec![],
        block_start: vec![0; n_blocks + 1],
        total: 0,
    };
    let mut entries = vec![0u16; cells.centres.len() * nb];
    let mut window = Window {
        first: 0,
        ids: vec![],
    };
    let mut unsure = 0;
    let mut rest: &mut [u16] = &mut entries;
    for r0 in (0..cells.rows).step_by(side) {
        let r1 = (r0 + side).min(cells.rows);
        let (lo, hi) = (
            row_start[r0.saturating_sub(1)],
            row_start[(r1 + 1).min(cells.rows)],
        );
        window.advance(lo, hi, input);
        let (band, tail) =
            std::mem::take(&mut rest).split_at_mut((row_start[r1] - row_start[r0]) * nb);
        rest = tail;
        let first_block = (r0 / side) * blocks.block_cols;
        let band_input = Band {
            input,
            blocks: &blocks,
            window: &window,
            first_row: row_start[r0],
        };
        unsure += band_input.fill(
            band,
            &mut keys,
            first_block..first_block + blocks.block_cols,
        );
    }
    keys.finish(entries, input, &blocks, unsure)
}

/// The candidate sets found so far, block after block.
struct BlockKeys {
    keys: Vec<(u32, u64)>,
    block_start: Vec<usize>,
    /// Distinct (block, key) pairs before the cap per block: one list when they all fit.
    total: usize,
}

/// One band of grid rows: its table rows from `first_row`, swept ids in `window`.
struct Band<'a> {
    input: &'a EntryInput<'a>,
    blocks: &'a Blocks,
    window: &'a Window,
    first_row: usize,
}

impl Band<'_> {
    /// Write the band's entries (`out`, its rows' bins), its blocks' candidate sets into
    /// `keys` (`blocks`: the band's block ids); returns its unsure entries.
    fn fill(&self, out: &mut [u16], keys: &mut BlockKeys, blocks: std::ops::Range<usize>) -> usize {
        let nb = self.input.nb;
        // Sure entries final, unsure ones marked: each row's candidate keys, in bin order.
        let row_keys: Vec<(usize, Vec<u64>)> = out
            .par_chunks_mut(nb)
            .enumerate()
            .map(|(i, out)| {
                let row = self.first_row + i;
                let cell = self.input.cells.centres[row].0;
                let mut unsure = vec![];
                for (o, e) in out.iter_mut().zip(self.row_keys(row, cell)) {
                    *o = match e {
                        Err(owner) => owner,
                        Ok(key) => {
                            unsure.push(key);
                            UNSURE
                        }
                    };
                }
                (self.blocks.of(cell), unsure)
            })
            .collect();
        let mut found: Vec<(u32, u64)> = (row_keys.iter())
            .flat_map(|(b, k)| k.iter().map(move |&k| (*b as u32, k)))
            .collect();
        found.par_sort_unstable();
        found.dedup();
        keys.push(found, blocks);
        let keys = &*keys;
        out.par_chunks_mut(nb)
            .zip(row_keys.par_iter())
            .for_each(|(out, (b, unsure))| {
                let block = &keys.keys[keys.block_start[*b]..keys.block_start[*b + 1]];
                let mut next = unsure.iter();
                for o in out.iter_mut().filter(|o| **o == UNSURE) {
                    let key = *next.next().expect("one key per unsure entry");
                    *o = UNSURE
                        | block
                            .binary_search_by_key(&key, |k| k.1)
                            .map_or(CAST_EXACTLY, |i| i as u16);
                }
            });
        row_keys.iter().map(|(_, k)| k.len()).sum()
    }

    /// The rows of the 4 adjacent cells, where the table has them.
    fn neighbour_rows(&self, cell: usize) -> [Option<usize>; 4] {
        let cells = self.input.cells;
        let (cols, rows) = (cells.cols, cells.rows);
        let (c, r) = (cell % cols, cell / cols);
        let at = |c: usize, r: usize| {
            Some(cells.row_of_cell[r * cols + c])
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
    fn row_keys(&self, row: usize, cell: usize) -> impl Iterator<Item = Result<u64, HitCode>> + '_ {
        let nb = self.input.nb;
        let own = self.window.row(row, nb);
        let neighbours: Vec<&[u16]> = (self.neighbour_rows(cell).into_iter().flatten())
            .map(|n| self.window.row(n, nb))
            .collect();
        let owner = self.input.owner;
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

impl BlockKeys {
    /// Add the sorted distinct (block, key) pairs of one band's `blocks`, each block's first
    /// [`CAST_EXACTLY`] kept.
    fn push(&mut self, mut found: Vec<(u32, u64)>, blocks: std::ops::Range<usize>) {
        self.total += found.len();
        let mut count = vec![0usize; blocks.len()];
        found.retain(|&(b, _)| {
            let n = &mut count[b as usize - blocks.start];
            *n += 1;
            *n <= CAST_EXACTLY as usize
        });
        for (i, b) in blocks.enumerate() {
            self.block_start[b + 1] = self.block_start[b] + count[i].min(CAST_EXACTLY as usize);
        }
        self.keys.extend(found);
    }

    /// The table's entries and sets: per-block as they are, or — when every set of every
    /// block fits in one list — renumbered into that list.
    fn finish(
        self,
        mut entries: Vec<u16>,
        input: &EntryInput,
        blocks: &Blocks,
        unsure: usize,
    ) -> Built {
        let nb = input.nb;
        let centres = &input.cells.centres;
        if self.total > CAST_EXACTLY as usize {
            let candidate_base = (centres.iter())
                .map(|(cell, _)| self.block_start[blocks.of(*cell)] as u32)
                .collect();
            return Built {
                entries,
                keys: self.keys,
                global: false,
                candidate_base,
                unsure,
            };
        }
        let mut global: Vec<u64> = self.keys.iter().map(|k| k.1).collect();
        global.sort_unstable();
        global.dedup();
        // No block was capped (all fit in one list), so every local index names a key.
        let renumber: Vec<u16> = (self.keys.iter())
            .map(|k| global.binary_search(&k.1).expect("a key of the list") as u16)
            .collect();
        entries
            .par_chunks_mut(nb)
            .zip(centres.par_iter())
            .for_each(|(out, (cell, _))| {
                let base = self.block_start[blocks.of(*cell)];
                for o in out.iter_mut().filter(|o| **o & UNSURE != 0) {
                    *o = UNSURE | renumber[base + (*o & !UNSURE) as usize];
                }
            });
        Built {
            entries,
            keys: global.into_iter().map(|k| (0, k)).collect(),
            global: true,
            candidate_base: vec![0; centres.len()],
            unsure,
        }
    }
}

/// Sorted segment ids of a candidate set, packed for deduplication.
fn triple_key(t: [u16; 3]) -> u64 {
    (t[0] as u64) << 32 | (t[1] as u64) << 16 | t[2] as u64
}

pub(super) fn key_triple(key: u64) -> [u16; 3] {
    [(key >> 32) as u16, (key >> 16) as u16, key as u16]
}
