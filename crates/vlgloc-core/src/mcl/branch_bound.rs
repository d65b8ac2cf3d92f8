//! Branch and bound over the pose lattice: a global search whose cost does not grow with
//! the floor as uniform sampling's does (`--search branch-and-bound`).
//!
//! Uniform hypotheses at a fixed count lie further apart as the floor grows, and a scan's
//! likelihood peak is a few centimetres wide: on an 8,400 m² store the truth's basin can
//! hold no hypothesis near its peak while a twin aisle's does. This search walks the lattice
//! of the grid's cells × [`ANGLES`] headings instead, as Cartographer's fast correlative scan
//! matcher walks its window (Hess et al., "Real-time loop closure in 2D LIDAR SLAM", ICRA
//! 2016, §V): a node is a square of 2^k × 2^k cells at one heading, and the scan's
//! log-likelihood at every pose in it is at most Σ_b P_k(cell of beam b), where P_k is the
//! log pz table max-pooled over 2^k × 2^k cells ([`Pyramid`]). Nodes are expanded depth first,
//! the better child first, and pruned once their bound falls more than [`MARGIN`] below the
//! best leaf found so far: every lattice pose within `MARGIN` of the best is reached, so
//! every basin that can compete is found wherever it lies, and the rest of the floor costs
//! one bound per root.
//!
//! The objective is the mass score M(x) = V(x) + τ·log p(Z_s|x) of [`super::basins`]
//! (τ = 30/n). Its vision term V = log p(Z|x) is bounded from the uniform hypotheses: per
//! root window and sector of headings, V at the best S of the hypotheses in it and its
//! neighbours, one score level up (S is constant over patches the hypotheses sample many
//! times; the extra level covers a patch they missed). This bound is the search's one
//! approximation; the scan's is exact on the lattice, and at a leaf S is computed exactly.
//!
//! Each root's best leaf, thinned to one per mode radius and strongest first, is a basin
//! the localizer refines as a competitor of the sampled answer, as `--search basins` does.

use super::covariance::Covariance;
use super::hypotheses::HypothesisSpace;
use super::modes::{LikelihoodMode, within_mode_radius};
use crate::geometry::{Pose2, Pose2f};
use crate::likelihood::scan::{PreparedScan, ScanGrid};
use crate::limits::Cancel;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// Roots are squares of 2^6 = 64 cells (3.2 m at 5 cm).
pub const ROOT_LEVEL: u32 = 6;
/// Headings of the lattice: 2° apart (the refinement polishes the heading; 1° found the same
/// answers on the held-out supermarket frames, in more time: docs/benchmarks.md).
pub const ANGLES: usize = 180;
/// Sectors of headings the vision bound is kept per.
pub const SECTORS: usize = 12;
/// Leaves this far (nats of M) below the best are kept as competing basins: a mode with
/// e^−6 of the best one's mass is below any share that makes an answer ambiguous, with room
/// for the lattice's offset from the refined optimum.
pub const MARGIN: f64 = 3.0;
/// Roots a worker takes from the queue at a time (in order of their bounds).
const ROOT_CHUNK: usize = 64;

/// What the search did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BranchBoundStats {
    /// Root nodes (window × heading) whose bound was computed.
    pub roots: usize,
    /// Inner nodes whose children were bounded.
    pub expanded: usize,
    /// Lattice poses scored exactly.
    pub leaves: usize,
    /// The best M found.
    pub best_mass_score: f64,
}

/// The vision term of a fused search.
pub struct VisionInputs<'a> {
    /// S of each hypothesis.
    pub scores: &'a [u16],
    /// log p(Z|x) at score S.
    pub vision_of: &'a (dyn Fn(u32) -> f64 + Sync),
    /// S at a pose, exactly.
    pub score_at: &'a (dyn Fn(Pose2f) -> u32 + Sync),
}

/// One search's inputs.
pub struct BranchBound<'a> {
    pub scan: &'a PreparedScan,
    /// `scan`'s log pz table max-pooled ([`Pyramid::new`]; the same for every scan of a
    /// map with one scan model, so the caller keeps it).
    pub pyramid: &'a Pyramid,
    /// Leaves outside it (in a wall, in a footprint) are not poses.
    pub space: &'a HypothesisSpace,
    /// The uniform hypotheses: where the floor is, and (fused) the vision bound.
    pub hypotheses: &'a [Pose2f],
    pub vision: Option<VisionInputs<'a>>,
    /// τ of M.
    pub temper: f64,
    /// λ of the fused objective F (None: the scan objective, F = log p(Z_s|x)).
    pub lambda: Option<f64>,
    /// M at a pose already found (the sampled answer): the first threshold is this minus
    /// [`MARGIN`].
    pub known_best: f64,
    pub cancel: &'a Cancel,
}

/// A lattice node: `level` 0 is one pose, level k covers 2^k × 2^k cells from (x, y).
#[derive(Clone, Copy, Debug)]
struct Node {
    x: i64,
    y: i64,
    angle: u16,
    level: u32,
    bound: f64,
}

/// A lattice pose scored: its M, and the query's own objective F (fused: V + (1/λ)·log
/// p(Z_s|x); scan: log p(Z_s|x)).
#[derive(Clone, Copy, Debug)]
struct Leaf {
    mass: f64,
    objective: f64,
    pose: Pose2,
}

impl BranchBound<'_> {
    /// The strongest basins (at most `basins`), strongest first, each at its best lattice
    /// pose; and what the search did. Stops between chunks of roots once cancelled (the
    /// caller checks).
    pub fn basins(&self, basins: usize) -> (Vec<LikelihoodMode>, BranchBoundStats) {
        let grid = self.scan.grid();
        let lattice = Lattice::new(&grid, self.pyramid);
        let bounds = VisionBound::new(self, &grid);
        let roots = self.roots(&lattice, &bounds);
        let best = SharedBest::new(self.known_best);
        let next = AtomicUsize::new(0);
        let stats = [(); 3].map(|_| AtomicUsize::new(0));
        let leaves: Vec<Leaf> = (0..rayon::current_num_threads().max(1))
            .into_par_iter()
            .flat_map_iter(|_| {
                let mut found = vec![];
                let mut walk = Walk {
                    search: self,
                    lattice: &lattice,
                    best: &best,
                    expanded: 0,
                    leaves: 0,
                };
                loop {
                    let start = next.fetch_add(ROOT_CHUNK, Ordering::Relaxed);
                    if start >= roots.len() || self.cancel.is_cancelled() {
                        break;
                    }
                    for &(root, vision) in &roots[start..(start + ROOT_CHUNK).min(roots.len())] {
                        found.extend(walk.root(root, vision));
                    }
                }
                stats[0].fetch_add(walk.expanded, Ordering::Relaxed);
                stats[1].fetch_add(walk.leaves, Ordering::Relaxed);
                found
            })
            .collect();
        let best_mass = best.get();
        let stats = BranchBoundStats {
            roots: roots.len(),
            expanded: stats[0].load(Ordering::Relaxed),
            leaves: stats[1].load(Ordering::Relaxed),
            best_mass_score: best_mass,
        };
        (thin(leaves, best_mass - MARGIN, basins, &grid), stats)
    }

    /// Every root (window × heading) over a window the hypotheses reach, best bound first,
    /// with its vision bound.
    fn roots(&self, lattice: &Lattice, bounds: &VisionBound) -> Vec<(Node, f64)> {
        let side = 1i64 << ROOT_LEVEL;
        let mut roots: Vec<(Node, f64)> = bounds
            .windows()
            .par_bridge()
            .flat_map_iter(|(wx, wy)| {
                (0..ANGLES).map(move |a| {
                    let vision = bounds.at(wx, wy, a);
                    let (x, y) = (wx as i64 * side, wy as i64 * side);
                    let scan = lattice.bound(ROOT_LEVEL, x, y, a);
                    let node = Node {
                        x,
                        y,
                        angle: a as u16,
                        level: ROOT_LEVEL,
                        bound: vision + self.temper * scan,
                    };
                    (node, vision)
                })
            })
            .collect();
        roots.par_sort_unstable_by(|a, b| {
            (b.0.bound.total_cmp(&a.0.bound))
                .then((a.0.x, a.0.y, a.0.angle).cmp(&(b.0.x, b.0.y, b.0.angle)))
        });
        roots
    }
}

/// One worker's depth-first walk.
struct Walk<'a, 'b> {
    search: &'a BranchBound<'b>,
    lattice: &'a Lattice<'a>,
    best: &'a SharedBest,
    expanded: usize,
    leaves: usize,
}

impl Walk<'_, '_> {
    /// The best lattice pose under `root` by the scan, if its bound reached the margin of the
    /// best so far, with its M and objective computed exactly. Within a root the vision
    /// bound is one value, so the scan alone orders the poses; S is computed once, for the
    /// winner (rather than at every pose the walk reaches).
    fn root(&mut self, root: Node, vision: f64) -> Option<Leaf> {
        let mut stack = vec![root];
        let mut winner: Option<(f64, Pose2)> = None;
        let temper = self.search.temper;
        while let Some(node) = stack.pop() {
            if node.bound < self.best.threshold() {
                continue;
            }
            self.expanded += 1;
            let h = 1i64 << (node.level - 1);
            let quarters =
                [(0, 0), (h, 0), (0, h), (h, h)].map(|(dx, dy)| (node.x + dx, node.y + dy));
            if node.level == 1 {
                for (x, y) in quarters {
                    let pose = self.lattice.pose(x, y, node.angle);
                    if !self.search.space.contains([pose.x, pose.y]) {
                        continue;
                    }
                    self.leaves += 1;
                    let scan = self.lattice.exact(x, y, node.angle as usize);
                    let beats = winner.is_none_or(|(best, _)| scan > best);
                    if beats && vision + temper * scan >= self.best.threshold() {
                        winner = Some((scan, pose));
                    }
                }
                continue;
            }
            let mut children: Vec<Node> = quarters
                .into_iter()
                .map(|(x, y)| {
                    let level = node.level - 1;
                    let scan = self.lattice.bound(level, x, y, node.angle as usize);
                    Node {
                        x,
                        y,
                        angle: node.angle,
                        level,
                        bound: vision + temper * scan,
                    }
                })
                .filter(|c| c.bound >= self.best.threshold())
                .collect();
            children.sort_by(|a, b| a.bound.total_cmp(&b.bound));
            stack.extend(children);
        }
        let (scan, pose) = winner?;
        let vision = self
            .search
            .vision
            .as_ref()
            .map_or(0.0, |v| (v.vision_of)((v.score_at)(pose.into())));
        let mass = vision + temper * scan;
        self.best.offer(mass);
        Some(Leaf {
            mass,
            objective: self.search.lambda.map_or(scan, |l| vision + scan / l),
            pose,
        })
    }
}

/// The basins among the leaves within `threshold` of M: the strongest by M (what the
/// answer's ambiguity is weighed by) and the best by the query's objective (what chooses
/// the answer), each thinned to one per mode radius, at most `basins` of each.
fn thin(
    mut leaves: Vec<Leaf>,
    threshold: f64,
    basins: usize,
    grid: &ScanGrid,
) -> Vec<LikelihoodMode> {
    leaves.retain(|l| l.mass >= threshold);
    let by_pose = |a: &Leaf, b: &Leaf| {
        (a.pose.x.total_cmp(&b.pose.x))
            .then(a.pose.y.total_cmp(&b.pose.y))
            .then(a.pose.theta.total_cmp(&b.pose.theta))
    };
    // The lattice's own spread: a cell and an angle step, uniform.
    let step = TAU / ANGLES as f64;
    let cell = grid.resolution_m;
    let covariance =
        Covariance::diagonal(cell * cell / 12.0, cell * cell / 12.0, step * step / 12.0);
    let mut kept: Vec<LikelihoodMode> = vec![];
    let keys: [fn(&Leaf) -> f64; 2] = [|l| l.mass, |l| l.objective];
    for key in keys {
        leaves.sort_by(|a, b| key(b).total_cmp(&key(a)).then(by_pose(a, b)));
        let before = kept.len();
        for leaf in &leaves {
            if kept.len() - before >= basins {
                break;
            }
            if kept.iter().any(|m| within_mode_radius(&m.best, &leaf.pose)) {
                continue;
            }
            kept.push(LikelihoodMode {
                pose: leaf.pose,
                weight: 0.0,
                members: 1,
                best: leaf.pose,
                max_log_likelihood: leaf.objective,
                covariance,
                member_indices: vec![],
            });
        }
    }
    kept
}

/// The best M found so far, shared by the workers (f64 in an order-preserving u64).
struct SharedBest(AtomicU64);

impl SharedBest {
    fn new(v: f64) -> SharedBest {
        SharedBest(AtomicU64::new(Self::key(v)))
    }

    fn key(v: f64) -> u64 {
        let bits = v.to_bits();
        if bits >> 63 == 0 {
            bits | (1 << 63)
        } else {
            !bits
        }
    }

    fn value(k: u64) -> f64 {
        f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
    }

    fn offer(&self, v: f64) {
        self.0.fetch_max(Self::key(v), Ordering::Relaxed);
    }

    fn get(&self) -> f64 {
        Self::value(self.0.load(Ordering::Relaxed))
    }

    fn threshold(&self) -> f64 {
        self.get() - MARGIN
    }
}

/// The scan on the lattice: each heading's beam offsets in cells, the exact log pz table
/// and its max-pooled levels.
struct Lattice<'a> {
    grid: ScanGrid<'a>,
    /// Per heading, per beam: the cell offset ⌊R(θ)·e⌋ from a pose at a cell's corner.
    offsets: Vec<[i32; 2]>,
    beams: usize,
    pyramid: &'a Pyramid,
}

impl<'a> Lattice<'a> {
    fn new(grid: &ScanGrid<'a>, pyramid: &'a Pyramid) -> Lattice<'a> {
        let beams = grid.endpoints_cells.len();
        let offsets = (0..ANGLES)
            .flat_map(|a| {
                let (s, c) = (a as f64 * TAU / ANGLES as f64).sin_cos();
                grid.endpoints_cells.iter().map(move |e| {
                    let (ex, ey) = (e[0] as f64, e[1] as f64);
                    [
                        (c * ex - s * ey).floor() as i32,
                        (s * ex + c * ey).floor() as i32,
                    ]
                })
            })
            .collect();
        Lattice {
            grid: *grid,
            offsets,
            beams,
            pyramid,
        }
    }

    fn offsets(&self, angle: usize) -> &[[i32; 2]] {
        &self.offsets[angle * self.beams..(angle + 1) * self.beams]
    }

    /// An upper bound of log p(Z_s|x) over a node of level ≥ 1.
    fn bound(&self, level: u32, x: i64, y: i64, angle: usize) -> f64 {
        let sum: u32 = (self.offsets(angle).iter())
            .map(|o| self.pyramid.at(level, x + o[0] as i64, y + o[1] as i64) as u32)
            .sum();
        self.pyramid.value(sum, self.beams)
    }

    /// log p(Z_s|x) at a lattice pose.
    fn exact(&self, x: i64, y: i64, angle: usize) -> f64 {
        let (w, h) = (self.grid.width as i64, self.grid.height as i64);
        (self.offsets(angle).iter())
            .map(|o| {
                let (cx, cy) = (x + o[0] as i64, y + o[1] as i64);
                if cx >= 0 && cy >= 0 && cx < w && cy < h {
                    self.grid.log_pz[(cy * w + cx) as usize] as f64
                } else {
                    self.grid.log_pz_off_map as f64
                }
            })
            .sum()
    }

    fn pose(&self, x: i64, y: i64, angle: u16) -> Pose2 {
        let theta = angle as f64 * TAU / ANGLES as f64;
        self.grid.pose_of(x as f64, y as f64, theta)
    }
}

/// The log pz table max-pooled over 2^k × 2^k cells for k = 1..=[`ROOT_LEVEL`], quantized
/// upwards to a byte (so a sum of bytes bounds a sum of log pz).
#[derive(Debug)]
pub struct Pyramid {
    /// Level k at index k − 1; each `stride × rows`, the grid shifted by `pad` cells so that
    /// windows starting left of or below the grid have a place.
    levels: Vec<Vec<u8>>,
    stride: i64,
    rows: i64,
    pad: i64,
    off_map: u8,
    lo: f64,
    step: f64,
}

impl Pyramid {
    pub fn new(grid: &ScanGrid) -> Pyramid {
        let (lo, hi) = (grid.log_pz.iter().chain([&grid.log_pz_off_map]))
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = (lo as f64, hi as f64);
        // 254 steps, so that rounding up by one more stays within a byte.
        let step = ((hi - lo) / 254.0).max(1e-12);
        let quantize = |v: f32| (((v as f64 - lo) / step).ceil() + 1.0).clamp(0.0, 255.0) as u8;
        let pad = 1i64 << ROOT_LEVEL;
        let (w, h) = (grid.width, grid.height);
        let stride = w + pad as usize;
        let rows = h + pad as usize;
        let off_map = quantize(grid.log_pz_off_map);
        let mut base = vec![off_map; stride * rows];
        base.par_chunks_mut(stride)
            .enumerate()
            .skip(pad as usize)
            .for_each(|(r, row)| {
                let src = &grid.log_pz[(r - pad as usize) * w..(r - pad as usize + 1) * w];
                for (d, &v) in row[pad as usize..].iter_mut().zip(src) {
                    *d = quantize(v);
                }
            });
        let mut levels: Vec<Vec<u8>> = vec![];
        let mut prev = base;
        for k in 1..=ROOT_LEVEL {
            let next = pool(&prev, stride, rows, 1 << (k - 1), off_map);
            levels.push(std::mem::replace(&mut prev, next));
        }
        levels.push(prev);
        // levels[0] is the quantized table itself; levels[k] pools 2^k cells.
        levels.remove(0);
        Pyramid {
            levels,
            stride: stride as i64,
            rows: rows as i64,
            pad,
            off_map,
            lo,
            step,
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.levels.iter().map(Vec::len).sum()
    }

    #[inline]
    fn at(&self, level: u32, x: i64, y: i64) -> u8 {
        let (px, py) = (x + self.pad, y + self.pad);
        if px < 0 || py < 0 || px >= self.stride || py >= self.rows {
            return self.off_map;
        }
        self.levels[level as usize - 1][(py * self.stride + px) as usize]
    }

    /// The log-likelihood a sum of `beams` bytes stands for (an upper bound).
    fn value(&self, sum: u32, beams: usize) -> f64 {
        beams as f64 * self.lo + self.step * sum as f64
    }
}

/// max over [x, x + 2h) × [y, y + 2h) from a table of maxima over [x, x + h) × [y, y + h).
fn pool(prev: &[u8], stride: usize, rows: usize, h: usize, off_map: u8) -> Vec<u8> {
    let mut across = vec![off_map; prev.len()];
    across
        .par_chunks_mut(stride)
        .zip(prev.par_chunks(stride))
        .for_each(|(out, row)| {
            for x in 0..stride {
                let right = row.get(x + h).copied().unwrap_or(off_map);
                out[x] = row[x].max(right);
            }
        });
    let mut out = vec![off_map; prev.len()];
    out.par_chunks_mut(stride).enumerate().for_each(|(y, row)| {
        let here = &across[y * stride..(y + 1) * stride];
        let above = (y + h < rows).then(|| &across[(y + h) * stride..(y + h + 1) * stride]);
        for x in 0..stride {
            row[x] = here[x].max(above.map_or(off_map, |a| a[x]));
        }
    });
    out
}

/// The vision term's bound per root window and sector of headings, from the hypotheses.
struct VisionBound<'a> {
    cols: usize,
    rows: usize,
    /// The best S per window × sector (−1: no hypothesis), spread over its neighbours.
    best_score: Vec<i32>,
    /// Windows holding any hypothesis (the floor).
    on_floor: Vec<bool>,
    vision_of: Option<&'a (dyn Fn(u32) -> f64 + Sync)>,
}

impl<'a> VisionBound<'a> {
    fn new(search: &BranchBound<'a>, grid: &ScanGrid) -> VisionBound<'a> {
        let side = (1usize << ROOT_LEVEL) as f64;
        let cols = grid.width.div_ceil(1 << ROOT_LEVEL);
        let rows = grid.height.div_ceil(1 << ROOT_LEVEL);
        let mut best = vec![-1i32; cols * rows * SECTORS];
        let mut on_floor = vec![false; cols * rows];
        for (i, h) in search.hypotheses.iter().enumerate() {
            let [gx, gy] = grid.grid_of(h.x as f64, h.y as f64);
            let (wx, wy) = ((gx / side).floor(), (gy / side).floor());
            if wx < 0.0 || wy < 0.0 || wx >= cols as f64 || wy >= rows as f64 {
                continue;
            }
            let w = wy as usize * cols + wx as usize;
            on_floor[w] = true;
            let sector = sector_of(h.theta as f64 - grid.origin_yaw);
            let s = search.vision.as_ref().map_or(0, |v| v.scores[i] as i32);
            let cell = &mut best[w * SECTORS + sector];
            *cell = (*cell).max(s);
        }
        VisionBound {
            cols,
            rows,
            best_score: spread(&best, cols, rows),
            on_floor,
            vision_of: search.vision.as_ref().map(|v| v.vision_of),
        }
    }

    fn windows(&self) -> impl Iterator<Item = (usize, usize)> + Send + '_ {
        (0..self.rows)
            .flat_map(move |wy| (0..self.cols).map(move |wx| (wx, wy)))
            .filter(|&(wx, wy)| self.on_floor[wy * self.cols + wx])
    }

    /// V's bound over window (wx, wy) at lattice heading `angle`.
    fn at(&self, wx: usize, wy: usize, angle: usize) -> f64 {
        let sector = angle * SECTORS / ANGLES;
        let s = self.best_score[(wy * self.cols + wx) * SECTORS + sector].max(0) as u32;
        self.vision_of.map_or(0.0, |v| v(s + 1))
    }
}

/// The sector of a grid heading.
fn sector_of(theta_grid: f64) -> usize {
    let t = theta_grid.rem_euclid(TAU);
    ((t / TAU * SECTORS as f64) as usize).min(SECTORS - 1)
}

/// Each window × sector's best over itself and its neighbours (±1 window, ±1 sector).
fn spread(best: &[i32], cols: usize, rows: usize) -> Vec<i32> {
    let mut out = vec![-1i32; best.len()];
    for wy in 0..rows {
        for wx in 0..cols {
            for s in 0..SECTORS {
                let mut m = -1;
                for ny in wy.saturating_sub(1)..=(wy + 1).min(rows - 1) {
                    for nx in wx.saturating_sub(1)..=(wx + 1).min(cols - 1) {
                        for ds in [SECTORS - 1, 0, 1] {
                            m = m.max(best[(ny * cols + nx) * SECTORS + (s + ds) % SECTORS]);
                        }
                    }
                }
                out[(wy * cols + wx) * SECTORS + s] = m;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::likelihood::scan::{LikelihoodField, ScanModelParams, scan_log_likelihood};
    use crate::map::occupancy::{FREE, OCCUPIED};
    use crate::map::{FootprintMap, OccupancyGrid};
    use crate::observation::Scan;

    /// A 12 m × 8 m hall at 5 cm with walls and a few boxes placed without symmetry.
    fn hall() -> OccupancyGrid {
        let (w, h) = (240, 160);
        let mut g = OccupancyGrid::new_filled(w, h, 0.05, [0.0, 0.0, 0.0], FREE);
        let mut fill = |c0: usize, r0: usize, c1: usize, r1: usize| {
            for r in r0..r1 {
                for c in c0..c1 {
                    let i = g.index(c, r);
                    g.cells[i] = OCCUPIED;
                }
            }
        };
        fill(0, 0, w, 2);
        fill(0, h - 2, w, h);
        fill(0, 0, 2, h);
        fill(w - 2, 0, w, h);
        fill(40, 30, 60, 70);
        fill(150, 100, 200, 110);
        fill(100, 20, 104, 60);
        g
    }

    /// The scan a robot at `pose` would take in `g`: 90 beams, marched at 1 cm.
    fn scan_at(g: &OccupancyGrid, pose: Pose2) -> Scan {
        let n = 90;
        let ranges = (0..n)
            .map(|i| {
                let a = pose.theta - std::f64::consts::PI + i as f64 * TAU / n as f64;
                (1..1000).map(|k| k as f64 * 0.01).find(|r| {
                    let (x, y) = (pose.x + r * a.cos(), pose.y + r * a.sin());
                    let (c, row) = ((x / 0.05) as usize, (y / 0.05) as usize);
                    c >= g.width || row >= g.height || g.cells[g.index(c, row)] == OCCUPIED
                })
            })
            .collect();
        Scan {
            angle_min: -std::f64::consts::PI,
            angle_increment: TAU / n as f64,
            range_min: 0.05,
            range_max: 10.0,
            ranges,
            pose: None,
        }
    }

    #[test]
    fn a_node_bounds_every_pose_in_it() {
        let g = hall();
        let field = LikelihoodField::new(&g, 2.0);
        let truth = Pose2::new(3.113, 5.207, 0.4);
        let scan = PreparedScan::new(&field, &scan_at(&g, truth), &ScanModelParams::default());
        let grid = scan.grid();
        let pyramid = Pyramid::new(&grid);
        let lattice = Lattice::new(&grid, &pyramid);
        let mut seed = 7u64;
        let (mut poses, mut agree) = (0, 0);
        for _ in 0..200 {
            seed = crate::mcl::hypotheses::splitmix64(seed);
            let level = 1 + (seed % 3) as u32;
            let side = 1i64 << level;
            let x = (seed >> 8) as i64 % 230 - 4;
            let y = (seed >> 24) as i64 % 150 - 4;
            let angle = (seed >> 40) as usize % ANGLES;
            let bound = lattice.bound(level, x, y, angle);
            for dy in 0..side {
                for dx in 0..side {
                    let exact = lattice.exact(x + dx, y + dy, angle);
                    assert!(
                        bound >= exact - 1e-9,
                        "level {level} at ({x}, {y}, {angle}): {bound} < {exact}"
                    );
                    let p = lattice.pose(x + dx, y + dy, angle as u16);
                    let direct = scan_log_likelihood(&scan, p.into()) as f64;
                    poses += 1;
                    // f32 sums of ~100 terms round by ~1e-5 relative.
                    agree += usize::from((exact - direct).abs() < 1e-4 * exact.abs().max(1.0));
                }
            }
        }
        // The lattice's value is the likelihood field's at that pose (a wrong origin, axis or
        // turn would break nearly every pose) but for a beam ending within f32's rounding of
        // a cell edge, where the two put it in neighbouring cells: ~9% of these poses have
        // one such beam, since a pose on the lattice and a wall on a cell edge line them up.
        assert!(agree * 100 >= poses * 80, "{agree} of {poses}");
    }

    #[test]
    fn finds_the_peak_that_no_hypothesis_came_near() {
        let g = hall();
        let field = LikelihoodField::new(&g, 2.0);
        let space = HypothesisSpace::new(Some(&g), &FootprintMap::default()).unwrap();
        let truth = Pose2::new(7.3, 2.6, 1.9);
        let scan = PreparedScan::new(&field, &scan_at(&g, truth), &ScanModelParams::default());
        // Hypotheses that show where the floor is, none within 1 m of the truth.
        let hypotheses: Vec<Pose2f> = space
            .sample(2000, 1)
            .into_iter()
            .filter(|h| Pose2::from(*h).distance_m(&truth) > 1.0)
            .collect();
        let known_best = hypotheses
            .iter()
            .map(|&h| scan_log_likelihood(&scan, h) as f64)
            .fold(f64::NEG_INFINITY, f64::max);
        let pyramid = Pyramid::new(&scan.grid());
        let search = BranchBound {
            scan: &scan,
            pyramid: &pyramid,
            space: &space,
            hypotheses: &hypotheses,
            vision: None,
            temper: 1.0,
            lambda: None,
            known_best,
            cancel: &Cancel::default(),
        };
        let (basins, stats) = search.basins(4);
        let best = basins.first().expect("a basin").best;
        assert!(best.distance_m(&truth) < 0.1, "{best:?} vs {truth:?}");
        assert!(crate::geometry::wrap_angle(best.theta - truth.theta).abs() <= TAU / ANGLES as f64);
        assert!(stats.best_mass_score > known_best);
        // The rest of the floor cost a bound per root, not a pose per cell.
        let cells = g.width * g.height * ANGLES;
        assert!(stats.leaves * 20 < cells, "{stats:?}");
    }

    #[test]
    fn the_shared_best_orders_as_the_values_do() {
        let b = SharedBest::new(-5.0);
        b.offer(-7.0);
        assert_eq!(b.get(), -5.0);
        b.offer(-1.5);
        assert_eq!(b.get(), -1.5);
        b.offer(2.0);
        assert_eq!(b.get(), 2.0);
        assert_eq!(b.threshold(), 2.0 - MARGIN);
    }
}
