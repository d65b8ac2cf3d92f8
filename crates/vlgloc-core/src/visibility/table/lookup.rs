//! The table itself — cells, bins, entries, candidate sets — and the lookup of one ray:
//! the entry of the ray's cell at the nearest bin, resolved exactly against its candidates
//! when unsure, exact casting where the table was not built.

use super::marks::{PackedMarks, TableCounter, mark_of};
use super::values;
use crate::geometry::Pose2f;
use crate::visibility::exact::ExactVisibility;
use crate::visibility::{
    CameraRays, EachPose, HIT_NONE, HitCode, MarkCounter, MarkValueCounter, RayValueCounter,
    RigRays, Visibility, angle_to_turns, turns_to_dir,
};
use std::f64::consts::PI;
use std::hint::select_unpredictable;
use std::sync::Arc;

pub(super) const NO_ROW: u32 = u32::MAX;
/// High bit of an entry: the low 15 bits index [`Candidates`] to resolve exactly.
pub(super) const UNSURE: u16 = 0x8000;
/// Unsure entry whose candidate set did not get an index: cast exactly.
pub(super) const CAST_EXACTLY: u16 = 0x7FFF;
/// Segment ids are u16 with one value kept for "no segment".
pub const MAX_TABLE_SEGMENTS: usize = u16::MAX as usize - 1;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableConfig {
    /// Edge of a table cell, metres. Coarsened automatically to stay within `max_bytes`.
    pub cell_m: f64,
    /// B, directions per full turn.
    pub angle_bins: u32,
    /// The memory budget the cell size is chosen by: 4 bytes per entry plus the cell index.
    /// (The build once held the swept segment ids beside the entries; it now sweeps a band
    /// of rows at a time and peaks at about the finished table's 2 bytes per entry, but
    /// sizes the cells as before, so every table stays the same.)
    pub max_bytes: usize,
}

impl Default for TableConfig {
    fn default() -> Self {
        TableConfig {
            cell_m: 0.025,
            angle_bins: 720,
            max_bytes: 5 << 28,
        }
    }
}

pub struct VisibilityTable {
    pub(super) origin: [f32; 2],
    pub(super) cell_m: f32,
    pub(super) inv_cell: f32,
    pub(super) cols: usize,
    pub(super) rows: usize,
    pub(super) bins: u32,
    /// Half a bin in turns (2⁻³²).
    pub(super) half_bin_turns: u32,
    pub(super) max_range_m: f32,
    /// cols×rows → row of `entries`, or [`NO_ROW`].
    pub(super) row_of_cell: Vec<u32>,
    /// Per (row, bin): the hit code when sure, else [`UNSURE`] | index into `candidates`.
    pub(super) entries: Vec<u16>,
    /// Distinct candidate sets of unsure entries, block after block.
    pub(super) candidates: Vec<Candidates>,
    /// Whether there is a single block, so an unsure entry's low 15 bits index `candidates`.
    pub(super) global_candidates: bool,
    /// Per row: where its block's candidate sets start in `candidates`.
    pub(super) candidate_base: Vec<u32>,
    /// Per segment: start point and edge vector (b − a).
    pub(super) segments: Vec<[f32; 4]>,
    pub(super) unsure_entries: usize,
    pub(super) exact: Arc<ExactVisibility>,
}

/// The segments an unsure entry is resolved against (ids, `segments.len()` for none) and
/// their owners ([`HIT_NONE`] for none), so scoring can tell which labels a ray could add.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Candidates {
    pub(super) segments: [u16; 3],
    pub(super) owners: [HitCode; 3],
}

impl VisibilityTable {
    pub fn cell_m(&self) -> f64 {
        self.cell_m as f64
    }

    pub fn angle_bins(&self) -> u32 {
        self.bins
    }

    pub fn filled_cells(&self) -> usize {
        self.entries.len() / self.bins as usize
    }

    /// Fraction of entries resolved exactly at query time.
    pub fn unsure_fraction(&self) -> f64 {
        self.unsure_entries as f64 / self.entries.len().max(1) as f64
    }

    pub fn memory_bytes(&self) -> usize {
        self.entries.len() * 2
            + self.row_of_cell.len() * 4
            + self.candidates.len() * std::mem::size_of::<Candidates>()
            + self.candidate_base.len() * 4
            + self.segments.len() * 16
    }

    /// Distinct candidate sets of unsure entries, and how many unsure entries found no
    /// index and cast exactly.
    pub fn candidate_sets(&self) -> (usize, usize) {
        let cast = self
            .entries
            .iter()
            .filter(|&&e| e == UNSURE | CAST_EXACTLY)
            .count();
        (self.candidates.len(), cast)
    }

    pub fn max_range_m(&self) -> f64 {
        self.max_range_m as f64
    }

    /// Row of the cell containing `p`, if the table covers it.
    #[inline]
    pub(super) fn row(&self, p: [f32; 2]) -> Option<usize> {
        let cx = (p[0] - self.origin[0]) * self.inv_cell;
        let cy = (p[1] - self.origin[1]) * self.inv_cell;
        // Truncation is floor for the non-negative values that pass this test.
        if !(cx >= 0.0 && cy >= 0.0 && (cx as usize) < self.cols && (cy as usize) < self.rows) {
            return None;
        }
        let r = self.row_of_cell[cy as usize * self.cols + cx as usize];
        if r == NO_ROW {
            return None;
        }
        Some(r as usize)
    }

    /// The entries of one row, bin by bin.
    #[inline]
    pub(super) fn row_entries(&self, row: usize) -> &[u16] {
        let nb = self.bins as usize;
        &self.entries[row * nb..(row + 1) * nb]
    }

    /// The candidate set of unsure entry `e` in `row`, or `None` when it casts exactly.
    #[inline]
    pub(super) fn candidates_of(&self, row: usize, e: u16) -> Option<&Candidates> {
        let local = e & !UNSURE;
        if local == CAST_EXACTLY {
            return None;
        }
        self.candidates
            .get(self.candidate_base[row] as usize + local as usize)
    }

    /// The candidate set of local unsure index `local` when candidates are indexed across
    /// the whole table (one block), as [`PackedMarks`] lays them out; `None` when they are
    /// per block or the entry casts exactly.
    pub(super) fn global_candidate(&self, local: usize) -> Option<&Candidates> {
        if !self.global_candidates || local == CAST_EXACTLY as usize {
            return None;
        }
        self.candidates.get(local)
    }

    /// Position of heading `angle_rad` in the bin circle, in turns (2⁻³²) and shifted by half
    /// a bin, so that adding a ray's yaw in turns and [`Self::turns_bin`] give the nearest bin.
    #[inline]
    pub(super) fn base_turns(&self, angle_rad: f32) -> u32 {
        // Bin 0 is at −π.
        angle_to_turns(angle_rad as f64 + PI).wrapping_add(self.half_bin_turns)
    }

    /// Unit direction of a shifted position from [`Self::base_turns`].
    #[inline]
    pub(super) fn turns_dir(&self, turns: u32) -> [f32; 2] {
        turns_to_dir(turns.wrapping_sub(self.half_bin_turns) ^ (1 << 31))
    }

    /// The bin containing `turns` (a shifted position from [`Self::base_turns`]): ⌊turns·B/2³²⌋,
    /// always below B.
    #[inline]
    pub(super) fn turns_bin(&self, turns: u32) -> usize {
        ((turns as u64 * self.bins as u64) >> 32) as usize
    }

    /// Exact answer for an unsure entry `e` and the actual ray (`dir` its unit direction):
    /// the nearest of its candidate segments that the ray crosses within range.
    #[cold]
    pub(super) fn resolve(
        &self,
        row: usize,
        e: u16,
        origin: [f32; 2],
        angle_rad: f32,
        dir: [f32; 2],
    ) -> HitCode {
        let Some(cand) = self.candidates_of(row, e) else {
            return self.exact.first_hit(origin, angle_rad, self.max_range_m);
        };
        let (c, s) = (dir[0], dir[1]);
        let mut best = (self.max_range_m, HIT_NONE);
        for (&id, &owner) in cand.segments.iter().zip(&cand.owners) {
            let Some(seg) = self.segments.get(id as usize) else {
                continue;
            };
            let (wx, wy) = (seg[0] - origin[0], seg[1] - origin[1]);
            let den = c * seg[3] - s * seg[2];
            if den == 0.0 {
                continue;
            }
            let t = (wx * seg[3] - wy * seg[2]) / den;
            let u = (wx * s - wy * c) / den;
            if (0.0..=1.0).contains(&u) && t >= 0.0 && t < best.0 {
                best = (t, owner);
            }
        }
        best.1
    }

    /// Labels (as `marks` bits) an unsure entry could contribute, whatever it resolves to.
    #[inline]
    pub(super) fn possible_marks(&self, row: usize, e: u16, marks: &[u64]) -> u64 {
        match self.candidates_of(row, e) {
            Some(c) => c.owners.iter().fold(0, |acc, &o| acc | mark_of(marks, o)),
            None => u64::MAX,
        }
    }

    /// Test hook: with one block, clearing the flag makes the counters conservative (every
    /// unsure ray might add a mark), the per-block path.
    #[cfg(test)]
    pub(super) fn set_global_candidates(&mut self, global: bool) {
        self.global_candidates = global;
    }

    pub(super) fn covers_range(&self, max_range_m: f32) -> bool {
        (max_range_m - self.max_range_m).abs() <= 1e-6 * self.max_range_m
    }
}

impl Visibility for VisibilityTable {
    fn first_hit(&self, origin: [f32; 2], angle_rad: f32, max_range_m: f32) -> HitCode {
        match self.row(origin) {
            Some(row) if self.covers_range(max_range_m) => {
                let e = self.row_entries(row)[self.turns_bin(self.base_turns(angle_rad))];
                if e & UNSURE == 0 {
                    e
                } else {
                    let (s, c) = angle_rad.sin_cos();
                    self.resolve(row, e, origin, angle_rad, [c, s])
                }
            }
            _ => self.exact.first_hit(origin, angle_rad, max_range_m),
        }
    }

    fn mark_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        marks: &'a [u64],
        stride: usize,
    ) -> Box<dyn MarkCounter + 'a> {
        match PackedMarks::new(self, rays, marks, stride) {
            Some(packed) => Box::new(TableCounter {
                table: self,
                rays,
                marks,
                stride,
                packed,
            }),
            _ => Box::new(EachPose {
                vis: self,
                rays,
                marks,
                stride,
            }),
        }
    }

    fn ray_value_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        values: &'a [i8],
        stride: usize,
    ) -> Box<dyn RayValueCounter + 'a> {
        values::value_counter(self, rays, values, stride)
    }

    fn mark_value_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        marks: &'a [u64],
        marks_stride: usize,
        values: &'a [i8],
        values_stride: usize,
    ) -> Box<dyn MarkValueCounter + 'a> {
        values::mark_value_counter(self, rays, marks, marks_stride, values, values_stride)
    }

    fn rig_hits(&self, rays: &RigRays, pose: Pose2f, out: &mut [HitCode]) {
        let base = self.base_turns(pose.theta);
        let mut k = 0;
        for cam in &rays.cameras {
            let n = cam.yaws_rad.len();
            self.camera_hits(cam, pose, base, &mut out[k..k + n]);
            k += n;
        }
    }

    fn count_marked(
        &self,
        rays: &RigRays,
        pose: Pose2f,
        marks: &[u64],
        stride: usize,
        _scratch: &mut Vec<HitCode>,
    ) -> u32 {
        let base = self.base_turns(pose.theta);
        // Cameras without offsets share the robot's position, hence its row.
        let mut last: Option<([f32; 2], Option<usize>)> = None;
        let mut total = 0;
        for (i, cam) in rays.cameras.iter().enumerate() {
            let m = &marks[i * stride..(i + 1) * stride];
            let origin = cam.origin(pose);
            let row = match last {
                Some((o, row)) if o == origin => row,
                _ => {
                    let row = self.row(origin);
                    last = Some((origin, row));
                    row
                }
            };
            let mut seen = 0u64;
            match row {
                Some(row) if self.covers_range(cam.max_range_m) => {
                    let entries = self.row_entries(row);
                    for (j, &yaw) in cam.yaw_turns.iter().enumerate() {
                        let e = entries[self.turns_bin(base.wrapping_add(yaw))];
                        if e & UNSURE == 0 {
                            // mark_of, spelt out: this form measured ~8 % faster here.
                            let code = e as usize;
                            seen |= m[select_unpredictable(code < stride, code, stride - 1)];
                        } else if self.possible_marks(row, e, m) & !seen != 0 {
                            let turns = base.wrapping_add(yaw);
                            let angle = pose.theta + cam.yaws_rad[j];
                            let dir = self.turns_dir(turns);
                            seen |= mark_of(m, self.resolve(row, e, origin, angle, dir));
                        }
                    }
                }
                _ => {
                    for yaw in &cam.yaws_rad {
                        let code = self
                            .exact
                            .first_hit(origin, pose.theta + yaw, cam.max_range_m);
                        seen |= mark_of(m, code);
                    }
                }
            }
            total += seen.count_ones();
        }
        total
    }
}

impl VisibilityTable {
    /// `seen` plus the marks of one camera's unsure rays, resolved in ray order and skipped
    /// when no candidate could add an unseen mark.
    #[cold]
    #[inline(never)]
    pub(super) fn resolve_unsure_rays(
        &self,
        cam: &CameraRays,
        row: usize,
        pose: Pose2f,
        base: u32,
        m: &[u64],
        mut seen: u64,
    ) -> u64 {
        let entries = self.row_entries(row);
        for (j, &yaw) in cam.yaw_turns.iter().enumerate() {
            let turns = base.wrapping_add(yaw);
            let e = entries[self.turns_bin(turns)];
            if e & UNSURE != 0 && self.possible_marks(row, e, m) & !seen != 0 {
                let angle = pose.theta + cam.yaws_rad[j];
                let hit = self.resolve(row, e, [pose.x, pose.y], angle, self.turns_dir(turns));
                seen |= mark_of(m, hit);
            }
        }
        seen
    }

    /// The rays of one camera, ray by ray: one table lookup each, exact resolution for unsure
    /// entries, exact casting where the table does not apply.
    #[inline]
    fn camera_hits(&self, cam: &CameraRays, pose: Pose2f, base: u32, out: &mut [HitCode]) {
        let origin = cam.origin(pose);
        let row = match self.row(origin) {
            Some(row) if self.covers_range(cam.max_range_m) => row,
            _ => {
                for (o, yaw) in out.iter_mut().zip(&cam.yaws_rad) {
                    *o = self
                        .exact
                        .first_hit(origin, pose.theta + yaw, cam.max_range_m);
                }
                return;
            }
        };
        let entries = self.row_entries(row);
        for ((o, yaw), &yaw_turns) in out.iter_mut().zip(&cam.yaws_rad).zip(&cam.yaw_turns) {
            let turns = base.wrapping_add(yaw_turns);
            let e = entries[self.turns_bin(turns)];
            *o = if e & UNSURE == 0 {
                e
            } else {
                self.resolve(row, e, origin, pose.theta + yaw, self.turns_dir(turns))
            };
        }
    }
}
