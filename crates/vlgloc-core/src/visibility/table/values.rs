//! The visibility table's value counters: a value per ray and hit (the extent score,
//! [`crate::likelihood::extent`]) for many poses, alone ([`value_counter`]) or in the same
//! pass as the label marks of the consistency score ([`mark_value_counter`]), which then
//! read each ray's table entry once for both.
//!
//! Per ray the hot loop reads the entry and looks its value up in the ray's row of values
//! (walls, nothing and unsure entries land on the row's last, zero entry). A camera's unsure
//! rays are resolved after its loop, each once, and only when that can change something: its
//! candidates could add an unseen mark, or one of them carries a value. In the one-pass
//! counter both questions come from the packed marks' single lookup per ray: bit 63 of an
//! unsure entry says one of its candidates carries a value on some ray of the camera
//! ([`pack_value_bits`]), so a camera whose unsure rays can change neither is not revisited.
//! Both counters return exactly the pose-by-pose [`Visibility::count_marked`] and
//! [`Visibility::sum_ray_values`].

use super::lookup::{UNSURE, VisibilityTable};
use super::marks::{ENTRY_CODES, PackedMarks, mark_of};
use crate::geometry::Pose2f;
use crate::visibility::{
    CameraRays, EachPose, EachPoseValues, HitCode, MarkValueCounter, RayValueCounter, RigRays,
    TwoPasses, Visibility,
};
use std::hint::select_unpredictable;

/// Whether the table's hot path applies to `rays` with `values` (one row of `stride` per
/// ray): rays from the robot's centre, at the table's range.
fn applies(table: &VisibilityTable, rays: &RigRays, values: &[i8], stride: usize) -> bool {
    rays.cameras
        .iter()
        .all(|c| c.offset_m == [0.0, 0.0] && table.covers_range(c.max_range_m))
        && stride > 0
        && values.len() == rays.total_rays() * stride
}

/// The table's [`RayValueCounter`], or the pose-by-pose one where the table does not apply.
pub(super) fn value_counter<'a>(
    table: &'a VisibilityTable,
    rays: &'a RigRays,
    values: &'a [i8],
    stride: usize,
) -> Box<dyn RayValueCounter + 'a> {
    if applies(table, rays, values, stride) {
        Box::new(TableValueCounter {
            table,
            rays,
            values,
            stride,
        })
    } else {
        Box::new(EachPoseValues {
            vis: table,
            rays,
            values,
            stride,
        })
    }
}

/// The table's one-pass [`MarkValueCounter`], or two passes where it does not apply.
pub(super) fn mark_value_counter<'a>(
    table: &'a VisibilityTable,
    rays: &'a RigRays,
    marks: &'a [u64],
    marks_stride: usize,
    values: &'a [i8],
    values_stride: usize,
) -> Box<dyn MarkValueCounter + 'a> {
    // Bit 63 of the packed marks is the value bit, so the one pass needs bit 31 free.
    let packed = PackedMarks::new(table, rays, marks, marks_stride)
        .filter(|_| applies(table, rays, values, values_stride))
        .filter(|_| marks.iter().all(|&m| m & VALUE_BIT_IN_MARKS == 0))
        .map(|packed| pack_value_bits(table, rays, packed, values, values_stride));
    match packed {
        Some(packed) => Box::new(TableMarkValueCounter {
            table,
            rays,
            marks,
            marks_stride,
            packed,
            values,
            values_stride,
        }),
        None => Box::new(TwoPasses {
            marks: Box::new(EachPose {
                vis: table,
                rays,
                marks,
                stride: marks_stride,
            }),
            values: value_counter(table, rays, values, values_stride),
        }),
    }
}

/// Bit of [`PackedMarks`]' unsure entries (in their "could add" half) set when a candidate
/// carries a value on some ray of the camera, or when the table cannot name the candidates.
const VALUE_BIT: u64 = 1 << 63;
/// The mark bit that [`VALUE_BIT`] takes over: the one pass applies when no camera uses it
/// (31 observed labels per camera at most).
const VALUE_BIT_IN_MARKS: u64 = VALUE_BIT >> 32;

/// `packed` with [`VALUE_BIT`] on every unsure entry whose resolution could add a value:
/// one of its candidates has a non-zero value on one of the camera's rays. Unsure entries
/// the table holds no candidates for already have every could-add bit set.
fn pack_value_bits(
    table: &VisibilityTable,
    rays: &RigRays,
    mut packed: PackedMarks,
    values: &[i8],
    stride: usize,
) -> PackedMarks {
    let mut first = 0;
    for (cam, per_entry) in rays
        .cameras
        .iter()
        .zip(packed.per_camera.chunks_exact_mut(ENTRY_CODES))
    {
        let n = cam.yaw_turns.len();
        let rows = &values[first * stride..(first + n) * stride];
        first += n;
        let carries_value = |code: HitCode| {
            rows.chunks_exact(stride)
                .any(|row_values| value_of(row_values, code as usize) != 0)
        };
        for (local, p) in per_entry[UNSURE as usize..].iter_mut().enumerate() {
            let relevant = match table.global_candidate(local) {
                Some(c) => c.owners.iter().any(|&o| carries_value(o)),
                None => true,
            };
            if relevant {
                *p |= VALUE_BIT;
            }
        }
    }
    packed
}

/// The value of hit `code` in one ray's row of values; every code past the footprints
/// (walls, nothing, unsure entries) reads the last, zero entry.
#[inline]
fn value_of(row_values: &[i8], code: usize) -> i32 {
    let last = row_values.len() - 1;
    row_values[select_unpredictable(code < last, code, last)] as i32
}

/// One camera's unsure rays, each resolved once when that can change the result: it could
/// add a mark not in `seen` (with `marks`: the camera's marks, else marks are not counted),
/// or one of its candidates carries a value. Returns the marks seen and the values added.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn resolve_unsure(
    table: &VisibilityTable,
    cam: &CameraRays,
    row: usize,
    pose: Pose2f,
    base: u32,
    marks: Option<&[u64]>,
    mut seen: u64,
    values: &[i8],
    stride: usize,
) -> (u64, i32) {
    let entries = table.row_entries(row);
    let mut sum = 0;
    for (j, (row_values, &yaw)) in values.chunks_exact(stride).zip(&cam.yaw_turns).enumerate() {
        let turns = base.wrapping_add(yaw);
        let e = entries[table.turns_bin(turns)];
        if e & UNSURE == 0 {
            continue;
        }
        let needs_marks = marks.is_some_and(|m| table.possible_marks(row, e, m) & !seen != 0);
        let needs_value = match table.candidates_of(row, e) {
            Some(c) => c
                .owners
                .iter()
                .any(|&o| value_of(row_values, o as usize) != 0),
            None => true,
        };
        if !(needs_marks || needs_value) {
            continue;
        }
        let angle = pose.theta + cam.yaws_rad[j];
        let hit: HitCode = table.resolve(row, e, [pose.x, pose.y], angle, table.turns_dir(turns));
        if needs_marks && let Some(m) = marks {
            seen |= mark_of(m, hit);
        }
        sum += value_of(row_values, hit as usize);
    }
    (seen, sum)
}

/// The table's [`RayValueCounter`]: for poses in the table, one entry read and one value
/// lookup per ray, unsure rays resolved after the camera's loop when their candidates carry
/// a value.
struct TableValueCounter<'a> {
    table: &'a VisibilityTable,
    rays: &'a RigRays,
    values: &'a [i8],
    stride: usize,
}

impl RayValueCounter for TableValueCounter<'_> {
    fn sum_many(&self, poses: &[Pose2f], out: &mut [i32]) {
        let mut scratch = Vec::new();
        for (o, &pose) in out.iter_mut().zip(poses) {
            *o = match self.table.row([pose.x, pose.y]) {
                Some(row) => self.sum_in_row(row, pose),
                None => self.table.sum_ray_values(
                    self.rays,
                    pose,
                    self.values,
                    self.stride,
                    &mut scratch,
                ),
            };
        }
    }
}

impl TableValueCounter<'_> {
    #[inline]
    fn sum_in_row(&self, row: usize, pose: Pose2f) -> i32 {
        let table = self.table;
        let entries = table.row_entries(row);
        let base = table.base_turns(pose.theta);
        let stride = self.stride;
        let mut total = 0i32;
        let mut first = 0;
        for cam in &self.rays.cameras {
            let n = cam.yaw_turns.len();
            let values = &self.values[first * stride..(first + n) * stride];
            let mut unsure = 0u16;
            for (row_values, &yaw) in values.chunks_exact(stride).zip(&cam.yaw_turns) {
                let e = entries[table.turns_bin(base.wrapping_add(yaw))];
                unsure |= e & UNSURE;
                total += value_of(row_values, e as usize);
            }
            if unsure != 0 {
                total += resolve_unsure(table, cam, row, pose, base, None, 0, values, stride).1;
            }
            first += n;
        }
        total
    }
}

/// The table's one-pass [`MarkValueCounter`]: per ray one entry read, one packed-marks
/// lookup (as [`super::MarkCounter`]'s hot loop) and one value lookup.
struct TableMarkValueCounter<'a> {
    table: &'a VisibilityTable,
    rays: &'a RigRays,
    marks: &'a [u64],
    marks_stride: usize,
    packed: PackedMarks,
    values: &'a [i8],
    values_stride: usize,
}

impl MarkValueCounter for TableMarkValueCounter<'_> {
    fn count_and_sum_many(&self, poses: &[Pose2f], counts: &mut [u16], sums: &mut [i32]) {
        let mut scratch = Vec::new();
        for ((c, s), &pose) in counts.iter_mut().zip(sums.iter_mut()).zip(poses) {
            let (n, v) = match self.table.row([pose.x, pose.y]) {
                Some(row) => self.in_row(row, pose),
                None => (
                    self.table.count_marked(
                        self.rays,
                        pose,
                        self.marks,
                        self.marks_stride,
                        &mut scratch,
                    ),
                    self.table.sum_ray_values(
                        self.rays,
                        pose,
                        self.values,
                        self.values_stride,
                        &mut scratch,
                    ),
                ),
            };
            *c = n.min(u16::MAX as u32) as u16;
            *s = v;
        }
    }
}

impl TableMarkValueCounter<'_> {
    /// S and E for a pose in table row `row`.
    #[inline]
    fn in_row(&self, row: usize, pose: Pose2f) -> (u32, i32) {
        let table = self.table;
        let entries = table.row_entries(row);
        let base = table.base_turns(pose.theta);
        let stride = self.values_stride;
        let packed = self.packed.per_camera.chunks_exact(ENTRY_CODES);
        let marks = self.marks.chunks_exact(self.marks_stride);
        let (mut count, mut total) = (0u32, 0i32);
        let mut first = 0;
        for ((cam, packed), m) in self.rays.cameras.iter().zip(packed).zip(marks) {
            let packed: &[u64; ENTRY_CODES] = packed.try_into().expect("ENTRY_CODES per camera");
            let n = cam.yaw_turns.len();
            let values = &self.values[first * stride..(first + n) * stride];
            first += n;
            let (mut bits, mut sum) = (0u64, 0i32);
            for (row_values, &yaw) in values.chunks_exact(stride).zip(&cam.yaw_turns) {
                let bin = table.turns_bin(base.wrapping_add(yaw));
                debug_assert!(bin < entries.len());
                // SAFETY: turns_bin is ⌊turns·B/2³²⌋ < B = entries.len().
                let e = unsafe { *entries.get_unchecked(bin) };
                bits |= packed[e as usize];
                sum += value_of(row_values, e as usize);
            }
            let mut seen = bits & u32::MAX as u64;
            let could_add = (bits >> 32) & !VALUE_BIT_IN_MARKS;
            if could_add & !seen != 0 || bits & VALUE_BIT != 0 {
                let (s, v) =
                    resolve_unsure(table, cam, row, pose, base, Some(m), seen, values, stride);
                seen = s;
                sum += v;
            }
            count += seen.count_ones();
            total += sum;
        }
        (count, total)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::table_left_of_a;
    use super::*;

    /// Poses inside and outside the table, headings all round.
    fn poses() -> Vec<Pose2f> {
        (0..20_000)
            .map(|i| {
                let f = i as f32;
                Pose2f {
                    x: -6.0 + (f * 0.618_034).fract() * 9.0,
                    y: -4.0 + (f * 0.414_214).fract() * 9.5,
                    theta: -3.2 + (f * 0.732_051).fract() * 6.4,
                }
            })
            .collect()
    }

    #[test]
    fn counters_equal_pose_by_pose_counts_and_sums() {
        let (mut table, _) = table_left_of_a();
        let rig = crate::rig::Rig {
            cameras: crate::rig::Rig::default()
                .cameras
                .into_iter()
                .map(|c| crate::rig::Camera { rays: 23, ..c })
                .collect(),
        };
        let rays = RigRays::from(&rig);
        // Two footprints (codes 0, 1) and the zero entry; signed values varying by ray;
        // distinct mark bits per camera.
        let stride = 3;
        let values: Vec<i8> = (0..rays.total_rays())
            .flat_map(|r| [(r % 3) as i8 - 1, 1 - (r % 2) as i8 * 2, 0])
            .collect();
        let marks = [1, 2, 0, 0, 1, 0, 3, 4, 0];
        let poses = poses();
        let mut scratch = Vec::new();
        let sums: Vec<i32> = poses
            .iter()
            .map(|&p| table.sum_ray_values(&rays, p, &values, stride, &mut scratch))
            .collect();
        let counts: Vec<u16> = poses
            .iter()
            .map(|&p| table.count_marked(&rays, p, &marks, stride, &mut scratch) as u16)
            .collect();
        assert!(sums.iter().any(|&s| s > 2) && sums.iter().any(|&s| s < -2));
        assert!(counts.iter().any(|&s| s > 1));
        for global in [true, false] {
            table.set_global_candidates(global);
            let mut out = vec![0; poses.len()];
            table
                .ray_value_counter(&rays, &values, stride)
                .sum_many(&poses, &mut out);
            assert_eq!(out, sums, "values alone, global candidates: {global}");
            let (mut c, mut v) = (vec![0; poses.len()], vec![0; poses.len()]);
            table
                .mark_value_counter(&rays, &marks, stride, &values, stride)
                .count_and_sum_many(&poses, &mut c, &mut v);
            assert_eq!(c, counts, "marks in one pass, global candidates: {global}");
            assert_eq!(v, sums, "values in one pass, global candidates: {global}");
        }
    }
}
