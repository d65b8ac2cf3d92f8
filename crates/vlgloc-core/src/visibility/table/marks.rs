//! One query's marks packed for the table's hot loop (`PackedMarks`), and the counter of
//! marked labels over many poses that reads them (`TableCounter`).

use super::lookup::{UNSURE, VisibilityTable};
use crate::geometry::Pose2f;
use crate::visibility::{HitCode, MarkCounter, RigRays, Visibility};
use std::hint::select_unpredictable;

/// Codes a table entry can hold: every u16.
pub(super) const ENTRY_CODES: usize = 1 << 16;

/// One query's marks laid out for the table's hot loop: per camera, one u64 for every
/// possible entry, so a ray is a single lookup and OR, with no clamp and no branch. The low
/// 32 bits of a sure entry are its footprint's marks (walls and nothing have none); the high
/// 32 bits of an unsure entry are the marks its candidates could add (all of them when the
/// table cannot tell: per-block indices, or cast exactly). After a camera's rays, high bits
/// not among the low ones say an unsure ray might add a label, and only then are the unsure
/// rays resolved. 512 KiB per camera, of which scoring touches a few lines.
pub(super) struct PackedMarks {
    pub(super) per_camera: Vec<u64>,
}

impl PackedMarks {
    /// `None` when the hot loop does not apply: a camera off the robot's origin or with
    /// another range than the table's (the pose-by-pose path handles those), more than 32
    /// labels observed by one camera, or marks that are not one stride per camera.
    pub(super) fn new(
        table: &VisibilityTable,
        rays: &RigRays,
        marks: &[u64],
        stride: usize,
    ) -> Option<PackedMarks> {
        let applies = rays
            .cameras
            .iter()
            .all(|c| c.offset_m == [0.0, 0.0] && table.covers_range(c.max_range_m))
            && marks.iter().all(|&m| m <= u32::MAX as u64)
            && stride > 0
            && marks.len() == rays.cameras.len() * stride;
        if !applies {
            return None;
        }
        let mut per_camera = vec![0u64; rays.cameras.len() * ENTRY_CODES];
        for (packed, m) in per_camera
            .chunks_exact_mut(ENTRY_CODES)
            .zip(marks.chunks_exact(stride))
        {
            let (sure, unsure) = packed.split_at_mut(UNSURE as usize);
            for (p, &bits) in sure.iter_mut().zip(&m[..stride - 1]) {
                *p = bits;
            }
            unsure.fill(u64::MAX << 32);
            if table.global_candidates {
                for (p, c) in unsure.iter_mut().zip(&table.candidates) {
                    let could_add = c.owners.iter().fold(0, |acc, &o| acc | mark_of(m, o));
                    *p = could_add << 32;
                }
            }
        }
        Some(PackedMarks { per_camera })
    }
}

/// The table's [`MarkCounter`]: [`PackedMarks`] for poses in the table, the pose-by-pose path
/// for the rest. Exactly [`VisibilityTable::count_marked`] of each pose.
pub(super) struct TableCounter<'a> {
    pub(super) table: &'a VisibilityTable,
    pub(super) rays: &'a RigRays,
    pub(super) marks: &'a [u64],
    pub(super) stride: usize,
    pub(super) packed: PackedMarks,
}

impl MarkCounter for TableCounter<'_> {
    fn count_many(&self, poses: &[Pose2f], out: &mut [u16]) {
        let mut scratch = Vec::new();
        for (o, &pose) in out.iter_mut().zip(poses) {
            let n = match self.table.row([pose.x, pose.y]) {
                Some(row) => self.count_in_row(row, pose),
                None => {
                    self.table
                        .count_marked(self.rays, pose, self.marks, self.stride, &mut scratch)
                }
            };
            *o = n.min(u16::MAX as u32) as u16;
        }
    }
}

impl TableCounter<'_> {
    /// S for a pose in table row `row`: the hot path of vision scoring.
    #[inline]
    fn count_in_row(&self, row: usize, pose: Pose2f) -> u32 {
        let table = self.table;
        let entries = table.row_entries(row);
        let base = table.base_turns(pose.theta);
        let cameras = self.rays.cameras.iter();
        let packed = self.packed.per_camera.chunks_exact(ENTRY_CODES);
        let marks = self.marks.chunks_exact(self.stride);
        let mut total = 0;
        for ((cam, packed), m) in cameras.zip(packed).zip(marks) {
            let packed: &[u64; ENTRY_CODES] = packed.try_into().expect("ENTRY_CODES per camera");
            let mut bits = 0u64;
            for &yaw in &cam.yaw_turns {
                let bin = table.turns_bin(base.wrapping_add(yaw));
                debug_assert!(bin < entries.len());
                // SAFETY: turns_bin is ⌊turns·B/2³²⌋ < B = entries.len().
                bits |= packed[unsafe { *entries.get_unchecked(bin) } as usize];
            }
            let (mut seen, could_add) = (bits & u32::MAX as u64, bits >> 32);
            if could_add & !seen != 0 {
                seen = table.resolve_unsure_rays(cam, row, pose, base, m, seen);
            }
            total += seen.count_ones();
        }
        total
    }
}

/// The bits of hit code `code` in one camera's `marks`; every code past the footprints (wall,
/// nothing) maps to the last, empty entry. Rays hitting nothing are common and random, so
/// the clamp is branchless.
#[inline(always)]
pub(super) fn mark_of(marks: &[u64], code: HitCode) -> u64 {
    let (code, last) = (code as usize, marks.len() - 1);
    marks[select_unpredictable(code < last, code, last)]
}
