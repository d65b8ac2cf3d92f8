//! The table on disk (the prepared-map cache): its grid, entries and candidate sets as
//! little-endian arrays. The segments and the exact fallback are not stored: they come from
//! the scene, which the reader is given. What is read is checked for every index the
//! lookups use, so a damaged file is an error, never a panic or an out-of-range read.

use super::lookup::{Candidates, NO_ROW, VisibilityTable};
use crate::error::{Error, Result};
use crate::files::binary::{BinReader, BinWriter};
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::Scene;
use std::io::{Read, Write};
use std::sync::Arc;

impl VisibilityTable {
    /// Write everything but the segments and the exact fallback.
    pub fn write_to<W: Write>(&self, w: &mut BinWriter<W>) -> std::io::Result<()> {
        for v in [self.origin[0], self.origin[1], self.cell_m, self.inv_cell] {
            w.u32(v.to_bits())?;
        }
        w.u64(self.cols as u64)?;
        w.u64(self.rows as u64)?;
        w.u32(self.bins)?;
        w.u32(self.half_bin_turns)?;
        w.u32(self.max_range_m.to_bits())?;
        w.u32(self.global_candidates as u32)?;
        w.u64(self.unsure_entries as u64)?;
        w.u32s(&self.row_of_cell)?;
        w.u16s(&self.entries)?;
        let flat: Vec<u16> = (self.candidates.iter())
            .flat_map(|c| c.segments.into_iter().chain(c.owners))
            .collect();
        w.u16s(&flat)?;
        w.u32s(&self.candidate_base)
    }

    /// The table [`Self::write_to`] wrote, for `scene` (whose segments it was built on) and
    /// its exact casting.
    pub fn read_from<R: Read>(
        r: &mut BinReader<R>,
        scene: &Scene,
        exact: Arc<ExactVisibility>,
    ) -> Result<VisibilityTable> {
        let mut f32s = [0f32; 4];
        for v in &mut f32s {
            *v = f32::from_bits(r.u32("table.origin")?);
        }
        let cols = r.count("table.cols", u32::MAX as usize)?;
        let rows = r.count("table.rows", u32::MAX as usize)?;
        let bins = r.u32("table.bins")?;
        let half_bin_turns = r.u32("table.half_bin_turns")?;
        let max_range_m = f32::from_bits(r.u32("table.max_range_m")?);
        let global_candidates = r.u32("table.global_candidates")? != 0;
        let unsure_entries = r.count("table.unsure_entries", usize::MAX)?;
        let row_of_cell = r.u32s("table.row_of_cell")?;
        let entries = r.u16s("table.entries")?;
        let flat = r.u16s("table.candidates")?;
        let candidate_base = r.u32s("table.candidate_base")?;
        let candidates = flat
            .chunks_exact(6)
            .map(|c| Candidates {
                segments: [c[0], c[1], c[2]],
                owners: [c[3], c[4], c[5]],
            })
            .collect();
        let table = VisibilityTable {
            origin: [f32s[0], f32s[1]],
            cell_m: f32s[2],
            inv_cell: f32s[3],
            cols,
            rows,
            bins,
            half_bin_turns,
            max_range_m,
            row_of_cell,
            entries,
            candidates,
            global_candidates,
            candidate_base,
            segments: scene
                .segments
                .iter()
                .map(super::build::packed_segment)
                .collect(),
            unsure_entries,
            exact,
        };
        table.check_shape(flat.len())?;
        Ok(table)
    }

    /// What the lookups index without checking: the cell grid, one row of `bins` entries
    /// and one candidate base per row.
    fn check_shape(&self, candidate_values: usize) -> Result<()> {
        let bad = |what: String| Err(Error::invalid(format!("stored visibility table: {what}")));
        if self.bins < 4 || self.cell_m.is_nan() || self.cell_m <= 0.0 {
            return bad(format!("{} bins of {} m", self.bins, self.cell_m));
        }
        if self.cols.checked_mul(self.rows) != Some(self.row_of_cell.len()) {
            return bad(format!(
                "{} cells for a {}×{} grid",
                self.row_of_cell.len(),
                self.cols,
                self.rows
            ));
        }
        let n_rows = self.candidate_base.len();
        if n_rows.checked_mul(self.bins as usize) != Some(self.entries.len()) {
            return bad(format!(
                "{} entries for {n_rows} rows of {} bins",
                self.entries.len(),
                self.bins
            ));
        }
        if !candidate_values.is_multiple_of(6) {
            return bad(format!(
                "{candidate_values} candidate values, not sets of 6"
            ));
        }
        if (self.row_of_cell.iter()).any(|&r| r != NO_ROW && r as usize >= n_rows) {
            return bad(format!("a cell names a row past the {n_rows} rows"));
        }
        Ok(())
    }
}

impl VisibilityTable {
    /// Whether `other` holds the same table, bit for bit (the exact fallback aside): what a
    /// table read from the cache must be to the one built.
    pub fn identical(&self, other: &VisibilityTable) -> bool {
        let bits = |t: &VisibilityTable| {
            [
                t.origin[0],
                t.origin[1],
                t.cell_m,
                t.inv_cell,
                t.max_range_m,
            ]
            .map(f32::to_bits)
        };
        bits(self) == bits(other)
            && (self.cols, self.rows, self.bins, self.half_bin_turns)
                == (other.cols, other.rows, other.bins, other.half_bin_turns)
            && (self.global_candidates, self.unsure_entries)
                == (other.global_candidates, other.unsure_entries)
            && self.row_of_cell == other.row_of_cell
            && self.entries == other.entries
            && self.candidates == other.candidates
            && self.candidate_base == other.candidate_base
            && (self.segments.iter().flatten().map(|v| v.to_bits())).eq(other
                .segments
                .iter()
                .flatten()
                .map(|v| v.to_bits()))
    }
}
