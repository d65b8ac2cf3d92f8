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

/// The swept ids of the table rows `first..first + ids.len() / nb`, and their owners.
struct Window {
    first: usize,
    ids: Vec<u16>,
    owners: Vec<HitCode>,
}

impl Window {
    /// Move the window to rows `lo..hi` (never backwards): the rows it already holds are
    /// kept, the new ones swept.
    fn advance(&mut self, lo: usize, hi: usize, input: &EntryInput) {
        let nb = input.nb;
        let held_end = self.first + self.ids.len() / nb;
        let keep_from = lo.clamp(self.first, held_end);
        self.ids.drain(..(keep_from - self.first) * nb);
        self.owners.drain(..(keep_from - self.first) * nb);
        let from = if self.ids.is_empty() { lo } else { held_end };
        self.first = lo;
        let old = self.ids.len();
        self.ids.resize((hi - lo) * nb, input.sweep.none);
        input
            .sweep
            .rows(&input.cells.centres[from..hi], &mut self.ids[old..]);
        self.owners.resize(self.ids.len(), 0);
        (self.owners[old..].par_chunks_mut(nb))
            .zip(self.ids[old..].par_chunks(nb))
            .for_each(|(o, ids)| {
                o.iter_mut()
                    .zip(ids)
                    .for_each(|(o, &id)| *o = input.owner[id as usize])
            });
    }

    fn row(&self, row: usize, nb: usize) -> (&[u16], &[HitCode]) {
        let at = (row - self.first) * nb;
        (&self.ids[at..at + nb], &self.owners[at..at + nb])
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
        owners: vec![],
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
            .map_init(Vec::new, |differs, (i, out)| {
                let row = self.first_row + i;
                let cell = self.input.cells.centres[row].0;
                (
                    self.blocks.of(cell),
                    self.row_entries(row, cell, out, differs),
                )
            })
            .collect();
        // Each block's distinct keys: a hash set per block, then sorted.
        let mut members = vec![vec![]; blocks.len()];
        for (i, (b, _)) in row_keys.iter().enumerate() {
            members[b - blocks.start].push(i);
        }
        let lists: Vec<Vec<u64>> = (members.par_iter())
            .map(|rows| {
                let mut set = KeySet::default();
                for &i in rows {
                    row_keys[i].1.iter().for_each(|&k| set.insert(k));
                }
                set.into_sorted()
            })
            .collect();
        keys.push(lists, blocks);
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

    /// One row's entries into `out`: the owner where sure, [`UNSURE`] where unsure, whose
    /// keys (the sorted ids at bins k − 1, k, k + 1) are returned in bin order. `differs` is
    /// scratch.
    fn row_entries(
        &self,
        row: usize,
        cell: usize,
        out: &mut [u16],
        differs: &mut Vec<u8>,
    ) -> Vec<u64> {
        let nb = self.input.nb;
        let (ids, o) = self.window.row(row, nb);
        let before = |k: usize| if k == 0 { nb - 1 } else { k - 1 };
        let after = |k: usize| if k + 1 == nb { 0 } else { k + 1 };
        // Plain loops over aligned slices, which the compiler vectorises.
        differs.clear();
        differs.resize(nb, 0);
        differs[0] = u8::from(o[nb - 1] != o[0] || o[1] != o[0]);
        let inner = o[..nb - 2].iter().zip(&o[1..nb - 1]).zip(&o[2..]);
        for (d, ((a, m), b)) in differs[1..nb - 1].iter_mut().zip(inner) {
            *d = u8::from(a != m) | u8::from(b != m);
        }
        differs[nb - 1] = u8::from(o[nb - 2] != o[nb - 1] || o[0] != o[nb - 1]);
        for n in self.neighbour_rows(cell).into_iter().flatten() {
            let (_, other) = self.window.row(n, nb);
            for ((d, a), b) in differs.iter_mut().zip(other).zip(o) {
                *d |= u8::from(a != b);
            }
        }
        let mut keys = vec![];
        for (k, (out, &d)) in out.iter_mut().zip(differs.iter()).enumerate() {
            if d == 0 {
                *out = o[k];
                continue;
            }
            keys.push(triple_key(sorted3(ids[before(k)], ids[k], ids[after(k)])));
            *out = UNSURE;
        }
        keys
    }
}

impl BlockKeys {
    /// Add the sorted distinct keys of one band's `blocks`, each block's first
    /// [`CAST_EXACTLY`] kept.
    fn push(&mut self, lists: Vec<Vec<u64>>, blocks: std::ops::Range<usize>) {
        for (b, list) in blocks.zip(lists) {
            self.total += list.len();
            let kept = list.len().min(CAST_EXACTLY as usize);
            self.block_start[b + 1] = self.block_start[b] + kept;
            (self.keys).extend(list[..kept].iter().map(|&k| (b as u32, k)));
        }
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

/// A set of keys by open addressing (keys are below [`EMPTY_SLOT`]): deduplicating a
/// block's unsure entries, about ten times as many as its distinct sets, without sorting
/// them all.
#[derive(Default)]
struct KeySet {
    slots: Vec<u64>,
    len: usize,
}

/// No key: segment ids are below `u16::MAX`, so keys are below this.
const EMPTY_SLOT: u64 = u64::MAX;

impl KeySet {
    fn insert(&mut self, key: u64) {
        if 2 * (self.len + 1) > self.slots.len() {
            self.grow();
        }
        let mask = self.slots.len() - 1;
        let mut i = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask;
        loop {
            match self.slots[i] {
                EMPTY_SLOT => {
                    self.slots[i] = key;
                    self.len += 1;
                    return;
                }
                k if k == key => return,
                _ => i = (i + 1) & mask,
            }
        }
    }

    fn grow(&mut self) {
        let size = (self.slots.len() * 2).max(64);
        let old = std::mem::replace(&mut self.slots, vec![EMPTY_SLOT; size]);
        self.len = 0;
        old.into_iter()
            .filter(|&k| k != EMPTY_SLOT)
            .for_each(|k| self.insert(k));
    }

    fn into_sorted(self) -> Vec<u64> {
        let mut keys: Vec<u64> = self
            .slots
            .into_iter()
            .filter(|&k| k != EMPTY_SLOT)
            .collect();
        keys.sort_unstable();
        keys
    }
}

/// The three ids in ascending order, without a sort's branches.
#[inline]
fn sorted3(a: u16, b: u16, c: u16) -> [u16; 3] {
    let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
    let mid = (a as u32 + b as u32 + c as u32 - lo as u32 - hi as u32) as u16;
    [lo, mid, hi]
}

/// Sorted segment ids of a candidate set, packed for deduplication.
fn triple_key(t: [u16; 3]) -> u64 {
    (t[0] as u64) << 32 | (t[1] as u64) << 16 | t[2] as u64
}

pub(super) fn key_triple(key: u64) -> [u16; 3] {
    [(key >> 32) as u16, (key >> 16) as u16, key as u16]
}
