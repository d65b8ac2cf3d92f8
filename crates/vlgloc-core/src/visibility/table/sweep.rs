//! The first-hit sweep of the build: per cell centre and angle bin, the id of the first
//! front-facing segment the ray crosses within range. Per cell, every nearby segment fills
//! the bins of its angular span where it is the nearest so far (ties keep the lower id).

use crate::geometry::Aabb;
use crate::visibility::scene::{Scene, Segment};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Tiles used to cull segments during the build, metres.
const BUILD_TILE_M: f64 = 1.0;

/// What the sweep of one cell needs: the bins' directions, the segments near each tile.
pub(super) struct Sweep<'a> {
    cos: Vec<f64>,
    sin: Vec<f64>,
    tiles: &'a SegmentTiles,
    max_range_m: f64,
    /// The id of "no segment": the scene's segment count.
    pub(super) none: u16,
}

impl<'a> Sweep<'a> {
    pub(super) fn new(
        segments: usize,
        tiles: &'a SegmentTiles,
        bins: u32,
        max_range_m: f64,
    ) -> Sweep<'a> {
        let (sin, cos) = (0..bins)
            .map(|k| bin_angle(k, bins))
            .map(|a| (a.sin(), a.cos()))
            .unzip();
        Sweep {
            cos,
            sin,
            tiles,
            max_range_m,
            none: segments as u16,
        }
    }

    /// Per centre, one row of bins into `out` (`bins` ids a centre).
    pub(super) fn rows(&self, centres: &[(usize, [f64; 2])], out: &mut [u16]) {
        let nb = self.cos.len();
        out.fill(self.none);
        out.par_chunks_mut(nb)
            .zip(centres.par_iter())
            .for_each_init(Vec::new, |best_t, (row, (_, c))| {
                self.cell(*c, best_t, row);
            });
    }

    /// Fill one row: for every front-facing segment within range, the bins inside its
    /// angular span get the segment's id where it is the nearest so far.
    fn cell(&self, c: [f64; 2], best_t: &mut Vec<f64>, row: &mut [u16]) {
        let bins = self.cos.len() as i64;
        let step = 2.0 * PI / bins as f64;
        best_t.clear();
        best_t.resize(bins as usize, self.max_range_m);
        for (id, s) in self.tiles.candidates(c) {
            if !s.faces(c) || beyond_range(s, c, self.max_range_m) {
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
            // Bins k0..=k1 modulo B, as contiguous pieces (no division per bin).
            let mut k = k0;
            while k <= k1 {
                let wrap = k.div_euclid(bins) * bins;
                let end = k1.min(wrap + bins - 1);
                let (lo, hi) = ((k - wrap) as usize, (end - wrap) as usize + 1);
                self.scan(lo..hi, e, num, *id, best_t, row);
                k = end + 1;
            }
        }
    }

    /// The bins `range` of one segment (edge `e`, `num` = (a − c) × e).
    #[inline]
    fn scan(
        &self,
        range: std::ops::Range<usize>,
        e: [f64; 2],
        num: f64,
        id: u16,
        best_t: &mut [f64],
        row: &mut [u16],
    ) {
        let dirs = self.cos[range.clone()].iter().zip(&self.sin[range.clone()]);
        let best = best_t[range.clone()].iter_mut().zip(&mut row[range]);
        for ((&dx, &dy), (b, r)) in dirs.zip(best) {
            let den = dx * e[1] - dy * e[0];
            if den == 0.0 {
                continue;
            }
            let t = num / den;
            if t >= 0.0 && t < *b {
                *b = t;
                *r = id;
            }
        }
    }
}

/// `s.distance_to(c) >= max_range_m`, with the square root (`hypot`) taken only when the
/// squared distance is within a billionth of the range's square.
#[inline]
fn beyond_range(s: &Segment, c: [f64; 2], max_range_m: f64) -> bool {
    let e = [s.b[0] - s.a[0], s.b[1] - s.a[1]];
    let len2 = e[0] * e[0] + e[1] * e[1];
    let t = if len2 > 0.0 {
        (((c[0] - s.a[0]) * e[0] + (c[1] - s.a[1]) * e[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (s.a[0] + t * e[0] - c[0], s.a[1] + t * e[1] - c[1]);
    let (d2, r2) = (dx * dx + dy * dy, max_range_m * max_range_m);
    if d2 < r2 * (1.0 - 1e-9) {
        false
    } else if d2 > r2 * (1.0 + 1e-9) {
        true
    } else {
        dx.hypot(dy) >= max_range_m
    }
}

/// Direction of bin k: −π + k·2π/B.
fn bin_angle(k: u32, bins: u32) -> f64 {
    -PI + k as f64 * 2.0 * PI / bins as f64
}

/// Segments (with their ids) bucketed by square tiles, each tile listing the segments
/// within max range of it.
pub(super) struct SegmentTiles {
    origin: [f64; 2],
    cols: usize,
    rows: usize,
    lists: Vec<Vec<(u16, Segment)>>,
}

impl SegmentTiles {
    pub(super) fn new(scene: &Scene, bounds: Aabb, max_range_m: f64) -> SegmentTiles {
        let cols = ((bounds.width() / BUILD_TILE_M).ceil() as usize).max(1);
        let rows = ((bounds.height() / BUILD_TILE_M).ceil() as usize).max(1);
        let reach = max_range_m + BUILD_TILE_M * std::f64::consts::FRAC_1_SQRT_2;
        let lists = (0..cols * rows)
            .into_par_iter()
            .map(|i| {
                let (c, r) = (i % cols, i / cols);
                let centre = [
                    bounds.min[0] + (c as f64 + 0.5) * BUILD_TILE_M,
                    bounds.min[1] + (r as f64 + 0.5) * BUILD_TILE_M,
                ];
                (scene.segments.iter().enumerate())
                    .filter(|(_, s)| !box_beyond(s, centre, reach) && s.distance_to(centre) < reach)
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

/// Whether the segment's bounding box is farther than `reach` from `p`, with a micrometre
/// to spare: then so is the segment, and its exact distance need not be computed.
fn box_beyond(s: &Segment, p: [f64; 2], reach: f64) -> bool {
    let gap = |lo: f64, hi: f64, v: f64| (lo - v).max(v - hi).max(0.0);
    let dx = gap(s.a[0].min(s.b[0]), s.a[0].max(s.b[0]), p[0]);
    let dy = gap(s.a[1].min(s.b[1]), s.a[1].max(s.b[1]), p[1]);
    let r = reach + 1e-6;
    dx * dx + dy * dy > r * r
}
