//! Fast visibility: a first-hit table precomputed per grid cell and angle bin.
//!
//! For every table cell whose centre can host a camera (the caller's region: free space
//! outside every footprint) and each of B equally spaced directions, the table stores which
//! boundary segment the ray from the cell centre crosses first within the max range. A query
//! at (p, a) reads the entry of p's cell at the bin nearest to a.
//!
//! **Where the approximation errs, and how it is contained.** An entry is exact for the ray
//! from the cell centre along the bin direction. A real query differs by up to half a cell
//! in position and half a bin in angle, which matters only for rays grazing a silhouette —
//! the corner where the first-hit footprint changes. At build time every entry whose owner
//! differs from its neighbours (bins k ± 1 in the same cell, bin k in the 4 adjacent cells)
//! is flagged *unsure*. Sure entries answer with one lookup. An unsure entry holds the index
//! of its *candidates* — the segments stored at bins k − 1, k, k + 1, deduplicated within
//! blocks of about a metre (one list for the whole map when it fits) — and is resolved
//! exactly for the actual ray against them: the nearest one the ray really crosses wins.
//! Scoring skips that resolution when none of the candidates' owners could add a label the
//! camera has not already matched, which changes no score. (Should a block have more distinct
//! candidate sets than an entry can index, the rest cast exactly.) The remaining disagreement
//! with exact casting comes from rays whose true first hit is none of those three segments
//! (thin features seen between samples, rays grazing along an edge); `vlgloc check-map
//! --agreement` measures it.
//!
//! **Scoring many poses** ([`Visibility::mark_counter`]) builds, once per query, a lookup from
//! every possible entry to the bits it adds (`PackedMarks`), so the hot loop is one table read,
//! one lookup and one OR per ray, with no branch; the unsure rays of a camera are resolved
//! only when their candidates could add a label, after its loop. It returns exactly what
//! [`VisibilityTable::count_marked`] returns for each pose.
//!
//! **Values per ray** ([`Visibility::ray_value_counter`], the extent score) take the same
//! read per ray and one lookup into that ray's row of values, alone or together with the
//! marks in one pass ([`Visibility::mark_value_counter`]); see [`super::table_values`].
//!
//! Positions outside the table (camera offsets into shelves, poses outside the region) and
//! cameras whose max range differs from the table's fall back to exact casting, so the table
//! never answers for a place it was not built for. Entries are segment ids whose owners are
//! footprint indices, so relabeling footprints never invalidates the table.

use super::exact::ExactVisibility;
use super::scene::{Scene, Segment};
use super::{
    CameraRays, EachPose, HIT_NONE, HitCode, MarkCounter, MarkValueCounter, RayValueCounter,
    RigRays, Visibility, angle_to_turns, turns_to_dir,
};
use crate::geometry::{Aabb, Pose2f};
use crate::{Error, Result};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::hint::select_unpredictable;
use std::sync::Arc;

const NO_ROW: u32 = u32::MAX;
/// Tiles used to cull segments during the build, metres.
const BUILD_TILE_M: f64 = 1.0;
/// Side of the blocks of cells that share one list of candidate sets, metres.
const CANDIDATE_BLOCK_M: f64 = 1.0;
/// High bit of an entry: the low 15 bits index [`Candidates`] to resolve exactly.
pub(super) const UNSURE: u16 = 0x8000;
/// Unsure entry whose candidate set did not get an index: cast exactly.
const CAST_EXACTLY: u16 = 0x7FFF;
/// Segment ids are u16 with one value kept for "no segment".
pub const MAX_TABLE_SEGMENTS: usize = u16::MAX as usize - 1;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableConfig {
    /// Edge of a table cell, metres. Coarsened automatically to stay within `max_bytes`.
    pub cell_m: f64,
    /// B, directions per full turn.
    pub angle_bins: u32,
    /// Upper bound on the memory of the build (entries plus the per-entry segment ids it
    /// sweeps into, 4 bytes per entry); the finished table keeps 2 bytes per entry.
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
    origin: [f32; 2],
    cell_m: f32,
    inv_cell: f32,
    cols: usize,
    rows: usize,
    bins: u32,
    /// Half a bin in turns (2⁻³²).
    half_bin_turns: u32,
    max_range_m: f32,
    /// cols×rows → row of `entries`, or [`NO_ROW`].
    row_of_cell: Vec<u32>,
    /// Per (row, bin): the hit code when sure, else [`UNSURE`] | index into `candidates`.
    entries: Vec<u16>,
    /// Distinct candidate sets of unsure entries, block after block.
    candidates: Vec<Candidates>,
    /// Whether there is a single block, so an unsure entry's low 15 bits index `candidates`.
    global_candidates: bool,
    /// Per row: where its block's candidate sets start in `candidates`.
    candidate_base: Vec<u32>,
    /// Per segment: start point and edge vector (b − a).
    segments: Vec<[f32; 4]>,
    unsure_entries: usize,
    exact: Arc<ExactVisibility>,
}

/// The segments an unsure entry is resolved against (ids, `segments.len()` for none) and
/// their owners ([`HIT_NONE`] for none), so scoring can tell which labels a ray could add.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Candidates {
    segments: [u16; 3],
    pub(super) owners: [HitCode; 3],
}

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
        let none = scene.segments.len() as u16;
        let bins = config.angle_bins.max(4);
        let mut cell_m = config.cell_m;
        let (cols, rows, centres) = loop {
            let cols = ((bounds.width() / cell_m).ceil() as usize).max(1);
            let rows = ((bounds.height() / cell_m).ceil() as usize).max(1);
            let centres: Vec<(usize, [f64; 2])> = (0..rows)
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
                .collect();
            // Peak of the build: segment ids and entries, u16 each, plus the cell index.
            let bytes = centres.len() * bins as usize * 4 + cols * rows * 4;
            if bytes <= config.max_bytes || cell_m > 1.0 {
                break (cols, rows, centres);
            }
            cell_m *= 1.1;
        };

        let mut row_of_cell = vec![NO_ROW; cols * rows];
        for (row, (cell, _)) in centres.iter().enumerate() {
            row_of_cell[*cell] = row as u32;
        }
        let dirs: Vec<[f64; 2]> = (0..bins)
            .map(|k| bin_angle(k, bins))
            .map(|a| [a.cos(), a.sin()])
            .collect();
        let nb = bins as usize;
        let mut entry_segments = vec![none; centres.len() * nb];
        let tiles = SegmentTiles::new(scene, bounds, max_range_m);
        entry_segments
            .par_chunks_mut(nb)
            .zip(centres.par_iter())
            .for_each_init(Vec::new, |best_t, (row, (_, c))| {
                sweep_cell(*c, tiles.candidates(*c), &dirs, max_range_m, best_t, row)
            });

        let mut owner: Vec<HitCode> = scene.segments.iter().map(|s| s.owner).collect();
        owner.push(HIT_NONE);
        // An entry is unsure when its owner differs from a neighbour's, in angle or in
        // position; its key is then the sorted ids of the segments at bins k − 1, k, k + 1.
        let neighbour_rows = |cell: usize| -> [Option<usize>; 4] {
            let (c, r) = (cell % cols, cell / cols);
            let at = |c: usize, r: usize| {
                Some(row_of_cell[r * cols + c])
                    .filter(|&x| x != NO_ROW)
                    .map(|x| x as usize)
            };
            [
                (c > 0).then(|| at(c - 1, r)).flatten(),
                (c + 1 < cols).then(|| at(c + 1, r)).flatten(),
                (r > 0).then(|| at(c, r - 1)).flatten(),
                (r + 1 < rows).then(|| at(c, r + 1)).flatten(),
            ]
        };
        let segment_ids = &entry_segments;
        let row_keys = |row: usize, cell: usize| {
            let own = &segment_ids[row * nb..(row + 1) * nb];
            let neighbours: Vec<&[u16]> = neighbour_rows(cell)
                .into_iter()
                .flatten()
                .map(|n| &segment_ids[n * nb..(n + 1) * nb])
                .collect();
            let owner = &owner;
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
        };
        // Candidate sets are deduplicated per block of cells, so an entry's 15-bit index
        // stays local however large the map.
        let side = ((CANDIDATE_BLOCK_M / cell_m).round() as usize).max(1);
        let block_cols = cols.div_ceil(side);
        let grid_block = |cell: usize| (cell / cols / side) * block_cols + (cell % cols) / side;
        let mut keys: Vec<(u32, u64)> = centres
            .par_iter()
            .enumerate()
            .flat_map_iter(|(row, (cell, _))| {
                let b = grid_block(*cell) as u32;
                let mut k: Vec<(u32, u64)> = row_keys(row, *cell)
                    .filter_map(|e| Some((b, e.ok()?)))
                    .collect();
                k.sort_unstable();
                k.dedup();
                k
            })
            .collect();
        keys.par_sort_unstable();
        keys.dedup();
        // When all blocks' sets fit one index space (small maps), they share a single list:
        // indices are then global, so scoring can precompute per query what each set could
        // add (`PackedMarks`).
        let global_candidates = keys.len() <= CAST_EXACTLY as usize;
        if global_candidates {
            keys.iter_mut().for_each(|k| k.0 = 0);
            keys.par_sort_unstable();
            keys.dedup();
        }
        let n_blocks = if global_candidates {
            1
        } else {
            block_cols * rows.div_ceil(side)
        };
        let block_of = |cell: usize| {
            if global_candidates {
                0
            } else {
                grid_block(cell)
            }
        };
        let mut block_start = vec![0usize; n_blocks + 1];
        keys.retain(|&(b, _)| {
            let n = &mut block_start[b as usize + 1];
            *n += 1;
            *n <= CAST_EXACTLY as usize
        });
        for b in 0..n_blocks {
            block_start[b + 1] = block_start[b] + block_start[b + 1].min(CAST_EXACTLY as usize);
        }
        // Filled in place: collecting would grow the largest allocation of the build.
        let mut entries = vec![0u16; centres.len() * nb];
        entries
            .par_chunks_mut(nb)
            .zip(centres.par_iter())
            .enumerate()
            .for_each(|(row, (out, (cell, _)))| {
                let b = block_of(*cell);
                let block = &keys[block_start[b]..block_start[b + 1]];
                for (o, e) in out.iter_mut().zip(row_keys(row, *cell)) {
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
        drop(entry_segments);
        let candidate_base = centres
            .iter()
            .map(|(cell, _)| block_start[block_of(*cell)] as u32)
            .collect();
        let candidates = keys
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
        let segments = scene
            .segments
            .iter()
            .map(|s| {
                [
                    s.a[0] as f32,
                    s.a[1] as f32,
                    (s.b[0] - s.a[0]) as f32,
                    (s.b[1] - s.a[1]) as f32,
                ]
            })
            .collect();
        Ok(VisibilityTable {
            origin: [bounds.min[0] as f32, bounds.min[1] as f32],
            cell_m: cell_m as f32,
            inv_cell: (1.0 / cell_m) as f32,
            cols,
            rows,
            bins,
            half_bin_turns: (2_147_483_648.0 / bins as f64).round() as u32,
            max_range_m: max_range_m as f32,
            row_of_cell,
            entries,
            candidates,
            global_candidates,
            candidate_base,
            segments,
            unsure_entries,
            exact,
        })
    }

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
        super::table_values::value_counter(self, rays, values, stride)
    }

    fn mark_value_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        marks: &'a [u64],
        marks_stride: usize,
        values: &'a [i8],
        values_stride: usize,
    ) -> Box<dyn MarkValueCounter + 'a> {
        super::table_values::mark_value_counter(
            self,
            rays,
            marks,
            marks_stride,
            values,
            values_stride,
        )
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
    fn resolve_unsure_rays(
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
struct TableCounter<'a> {
    table: &'a VisibilityTable,
    rays: &'a RigRays,
    marks: &'a [u64],
    stride: usize,
    packed: PackedMarks,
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

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::map::{Footprint, FootprintMap, Polygon};
    use crate::visibility::CameraRays;

    fn two_boxes() -> (Scene, Arc<ExactVisibility>) {
        let map = FootprintMap::new(vec![
            Footprint::new("a", "a", Polygon::rectangle([2.0, -1.0], [3.0, 1.0])),
            Footprint::new("b", "b", Polygon::rectangle([-4.0, -4.0], [4.0, -3.0])),
        ]);
        let scene = Scene::from_footprints(&map).unwrap();
        let exact = Arc::new(ExactVisibility::new(&scene));
        (scene, exact)
    }

    const BOUNDS: Aabb = Aabb {
        min: [-5.0, -5.0],
        max: [5.0, 5.0],
    };

    /// The table over the region above box b and left of box a.
    pub(in crate::visibility) fn table_left_of_a() -> (VisibilityTable, Arc<ExactVisibility>) {
        let (scene, exact) = two_boxes();
        let region = |p: [f64; 2]| p[1] > -3.0 && p[0] < 1.9;
        let config = TableConfig::default();
        let table =
            VisibilityTable::build(&scene, exact.clone(), BOUNDS, &region, 10.0, config).unwrap();
        (table, exact)
    }

    #[test]
    fn table_matches_exact_and_falls_back_outside() {
        let (scene, exact) = two_boxes();
        let region =
            |p: [f64; 2]| !(p[0] > 2.0 && p[0] < 3.0 && p[1] > -1.0 && p[1] < 1.0) && p[1] > -3.0;
        let table = VisibilityTable::build(
            &scene,
            exact.clone(),
            BOUNDS,
            &region,
            10.0,
            TableConfig::default(),
        )
        .unwrap();
        assert_eq!(table.first_hit([0.0, 0.0], 0.0, 10.0), 0);
        assert_eq!(
            table.first_hit([0.0, 0.0], -std::f32::consts::FRAC_PI_2, 10.0),
            1
        );
        assert_eq!(
            table.first_hit([0.0, 0.0], std::f32::consts::FRAC_PI_2, 10.0),
            HIT_NONE
        );
        assert_eq!(
            table.first_hit([2.5, 0.0], 0.0, 10.0),
            exact.first_hit([2.5, 0.0], 0.0, 10.0)
        );
        assert_eq!(
            table.first_hit([0.0, 0.0], 0.0, 1.0),
            HIT_NONE,
            "a different range falls back to exact casting"
        );
        assert!(
            table.unsure_fraction() > 0.0 && table.unsure_fraction() < 0.2,
            "{}",
            table.unsure_fraction()
        );
    }

    #[test]
    fn grazing_rays_at_a_corner_are_resolved_exactly() {
        let (table, exact) = table_left_of_a();
        // Rays from an off-centre position sweeping across the corner (2, 1) of box a.
        let origin = [0.013f32, 0.021];
        let corner = (1.0f32 - origin[1]).atan2(2.0 - origin[0]);
        for i in -200..=200 {
            let a = corner + i as f32 * 1e-4;
            assert_eq!(
                table.first_hit(origin, a, 10.0),
                exact.first_hit(origin, a, 10.0),
                "angle {a}"
            );
        }
    }

    #[test]
    fn packed_counter_equals_pose_by_pose_counts() {
        let (mut table, _) = table_left_of_a();
        let rig = crate::rig::Rig::default();
        let rays = RigRays::from(&rig);
        // Two footprints (codes 0, 1) and the empty entry; distinct bits per camera.
        let stride = 3;
        let marks = [1, 2, 0, 0, 1, 0, 3, 4, 0];
        // Poses inside and outside the table, headings all round.
        let poses: Vec<Pose2f> = (0..20_000)
            .map(|i| {
                let f = i as f32;
                Pose2f {
                    x: -6.0 + (f * 0.618_034).fract() * 9.0,
                    y: -4.0 + (f * 0.414_214).fract() * 9.5,
                    theta: -3.2 + (f * 0.732_051).fract() * 6.4,
                }
            })
            .collect();
        let mut scratch = Vec::new();
        let expected: Vec<u16> = poses
            .iter()
            .map(|&p| table.count_marked(&rays, p, &marks, stride, &mut scratch) as u16)
            .collect();
        assert!(expected.iter().any(|&s| s > 1), "the poses see something");
        for global in [true, false] {
            // With one block, per-row bases are 0, so clearing the flag only makes the
            // counter conservative (every unsure ray might add): the per-block path.
            table.global_candidates = global;
            assert!(PackedMarks::new(&table, &rays, &marks, stride).is_some());
            let mut out = vec![0; poses.len()];
            table
                .mark_counter(&rays, &marks, stride)
                .count_many(&poses, &mut out);
            assert_eq!(out, expected, "global candidates: {global}");
        }
        // More than 32 labels in one camera's marks: the pose-by-pose path answers.
        let wide = [1 << 40, 2, 0, 0, 1, 0, 3, 4, 0];
        assert!(PackedMarks::new(&table, &rays, &wide, stride).is_none());
    }

    #[test]
    fn rig_hits_agree_with_first_hit() {
        let (table, _) = table_left_of_a();
        let rays = RigRays {
            cameras: vec![
                CameraRays::new([0.0, 0.0], vec![-3.1, -1.0, 0.0], 10.0),
                CameraRays::new([0.0, 0.0], vec![1.5, 3.1], 10.0),
            ],
        };
        for theta in [-3.1f32, -1.0, 0.0, 0.7, 3.1, 7.0] {
            let pose = Pose2f {
                x: -1.0,
                y: 0.3,
                theta,
            };
            let mut out = vec![0; 5];
            table.rig_hits(&rays, pose, &mut out);
            let single: Vec<_> = [-3.1f32, -1.0, 0.0, 1.5, 3.1]
                .iter()
                .map(|y| table.first_hit([-1.0, 0.3], theta + y, 10.0))
                .collect();
            assert_eq!(out, single, "theta {theta}");
        }
    }
}
