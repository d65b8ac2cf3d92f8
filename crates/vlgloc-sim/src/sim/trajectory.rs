//! A robot trajectory through the free space of a simulated world, with odometry.
//!
//! The robot drives between random goals in the largest connected region where it has
//! `clearance_m` to every occupied cell and stands outside every annotated footprint.
//! Paths are shortest paths on the grid weighted to keep to the middle of aisles; the robot
//! follows them with a pure-pursuit controller (turning on the spot when the heading error is
//! large) at up to `speed_mps`. A frame is taken every `frame_interval_s` (uniform in the
//! range). Odometry integrates the true motion increments with multiplicative translation
//! and rotation noise, so it drifts like a wheel encoder's.

use crate::sim::noise::standard_normal;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use vlgloc_core::geometry::{Pose2, wrap_angle};
use vlgloc_core::map::grid::squared_distance_transform;
use vlgloc_core::map::{FootprintMap, OccupancyGrid};
use vlgloc_core::mcl::particle_filter::MotionNoise;
use vlgloc_core::{Error, Result};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryParams {
    pub clearance_m: f64,
    pub speed_mps: f64,
    pub turn_rate_rps: f64,
    /// Time between frames, uniform in [min, max] seconds.
    pub frame_interval_s: [f64; 2],
    /// Odometry noise: σ of the relative translation error and of the rotation error per
    /// radian turned, and σ of the rotation drift per metre driven.
    pub odom_trans_sigma: f64,
    pub odom_rot_sigma: f64,
    pub odom_rot_per_m_sigma: f64,
}

impl Default for TrajectoryParams {
    fn default() -> Self {
        TrajectoryParams {
            clearance_m: 0.4,
            speed_mps: 0.6,
            turn_rate_rps: 1.0,
            frame_interval_s: [1.0, 2.0],
            odom_trans_sigma: 0.03,
            odom_rot_sigma: 0.03,
            odom_rot_per_m_sigma: 0.01,
        }
    }
}

/// How many of the simulator's odometry σ's the declared motion model covers
/// ([`TrajectoryParams::odometry_noise`]).
pub const ODOMETRY_NOISE_SIGMAS: f64 = 3.0;

impl TrajectoryParams {
    /// AMCL's α's for this drive's odometry: the simulator's noise parameters at
    /// [`ODOMETRY_NOISE_SIGMAS`] σ, taken per frame increment — α1 = (3 σ_rot)²,
    /// α2 = (3 σ_rot/m)², α3 = (3 σ_trans)², α4 = 0 (the simulated translation error does not
    /// grow with turning). A generous model, as one sets a robot's AMCL α's above its measured
    /// noise: the simulator draws these errors every 0.1 s step, so over a frame's 10–20 steps
    /// they partly cancel, and a frame's increment errs by about a quarter of σ (a median 0.7%
    /// of its translation); the declaration covers that at about 10 σ. The parameters'
    /// variances themselves (about 4 σ per frame) converged no better and recovered from
    /// fewer kidnaps (docs/results.md, discussion of tracking).
    pub fn odometry_noise(&self) -> MotionNoise {
        let k = ODOMETRY_NOISE_SIGMAS;
        MotionNoise::from_alphas([
            (k * self.odom_rot_sigma).powi(2),
            (k * self.odom_rot_per_m_sigma).powi(2),
            (k * self.odom_trans_sigma).powi(2),
            0.0,
        ])
    }

    pub fn validate(&self) -> Result<()> {
        let [a, b] = self.frame_interval_s;
        let ok = self.clearance_m >= 0.0
            && self.speed_mps > 0.0
            && self.turn_rate_rps > 0.0
            && a > 0.0
            && b >= a
            && self.odom_trans_sigma >= 0.0
            && self.odom_rot_sigma >= 0.0
            && self.odom_rot_per_m_sigma >= 0.0;
        ok.then_some(())
            .ok_or_else(|| Error::invalid(format!("trajectory parameters out of range: {self:?}")))
    }
}

/// One frame's timing and poses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryFrame {
    pub t_s: f64,
    pub pose: Pose2,
    pub odom: Pose2,
}

const DT: f64 = 0.1;

/// Where the robot may drive: cell indices of the largest connected component.
struct Drivable {
    grid_w: usize,
    grid_h: usize,
    ok: Vec<bool>,
    /// Cost multiplier per cell (higher near obstacles).
    cost: Vec<f32>,
    cells: Vec<usize>,
}

fn drivable(grid: &OccupancyGrid, footprints: &FootprintMap, clearance_m: f64) -> Drivable {
    let (w, h) = (grid.width, grid.height);
    let d2 = squared_distance_transform(w, h, |i| {
        // Unknown counts as an obstacle too: the robot stays on the mapped floor.
        !OccupancyGrid::is_free_value(grid.cells[i])
    });
    let boxes: Vec<_> = footprints.footprints.iter().map(|f| f.aabb()).collect();
    let margin = 0.15;
    let ok0: Vec<bool> = (0..w * h)
        .map(|i| {
            let clear = (d2[i] as f64).sqrt() * grid.resolution_m;
            if !(OccupancyGrid::is_free_value(grid.cells[i]) && clear >= clearance_m) {
                return false;
            }
            let c = grid.cell_center(i % w, i / w);
            !footprints.footprints.iter().zip(&boxes).any(|(f, bb)| {
                c[0] >= bb.min[0] - margin
                    && c[0] <= bb.max[0] + margin
                    && c[1] >= bb.min[1] - margin
                    && c[1] <= bb.max[1] + margin
                    && (f.contains(c)
                        || [[margin, 0.0], [-margin, 0.0], [0.0, margin], [0.0, -margin]]
                            .iter()
                            .any(|o| f.contains([c[0] + o[0], c[1] + o[1]])))
            })
        })
        .collect();
    // Largest 4-connected component.
    let mut comp = vec![u32::MAX; w * h];
    let mut best: (usize, u32) = (0, u32::MAX);
    let mut next = 0u32;
    for s in 0..w * h {
        if !ok0[s] || comp[s] != u32::MAX {
            continue;
        }
        let mut stack = vec![s];
        comp[s] = next;
        let mut size = 0;
        while let Some(i) = stack.pop() {
            size += 1;
            let (c, r) = (i % w, i / w);
            let mut push = |j: usize| {
                if ok0[j] && comp[j] == u32::MAX {
                    comp[j] = next;
                    stack.push(j);
                }
            };
            if c > 0 {
                push(i - 1);
            }
            if c + 1 < w {
                push(i + 1);
            }
            if r > 0 {
                push(i - w);
            }
            if r + 1 < h {
                push(i + w);
            }
        }
        if size > best.0 {
            best = (size, next);
        }
        next += 1;
    }
    let ok: Vec<bool> = comp.iter().map(|&c| c == best.1 && c != u32::MAX).collect();
    let cost = d2
        .iter()
        .map(|&d| {
            let clear = (d as f64).sqrt() * grid.resolution_m;
            (1.0 + 1.5 / (clear.max(0.05) + 0.3)) as f32
        })
        .collect();
    let cells = (0..w * h).filter(|&i| ok[i]).collect();
    Drivable {
        grid_w: w,
        grid_h: h,
        ok,
        cost,
        cells,
    }
}

/// Shortest path (8-connected, clearance-weighted) from cell `a` to cell `b`.
fn shortest_path(d: &Drivable, a: usize, b: usize) -> Option<Vec<usize>> {
    let (w, h) = (d.grid_w, d.grid_h);
    let mut dist = vec![f32::INFINITY; w * h];
    let mut prev = vec![usize::MAX; w * h];
    let mut heap = BinaryHeap::new();
    dist[a] = 0.0;
    heap.push(Reverse((0u64, a)));
    let key = |v: f32| (v * 1e4) as u64;
    while let Some(Reverse((k, i))) = heap.pop() {
        if i == b {
            break;
        }
        if k > key(dist[i]) {
            continue; // stale entry
        }
        let (c, r) = ((i % w) as i64, (i / w) as i64);
        for (dc, dr, len) in [
            (1, 0, 1.0f32),
            (-1, 0, 1.0),
            (0, 1, 1.0),
            (0, -1, 1.0),
            (1, 1, std::f32::consts::SQRT_2),
            (1, -1, std::f32::consts::SQRT_2),
            (-1, 1, std::f32::consts::SQRT_2),
            (-1, -1, std::f32::consts::SQRT_2),
        ] {
            let (cc, rr) = (c + dc, r + dr);
            if cc < 0 || rr < 0 || cc >= w as i64 || rr >= h as i64 {
                continue;
            }
            let j = rr as usize * w + cc as usize;
            if !d.ok[j] {
                continue;
            }
            let nd = dist[i] + len * d.cost[j];
            if nd < dist[j] {
                dist[j] = nd;
                prev[j] = i;
                heap.push(Reverse((key(nd), j)));
            }
        }
    }
    if !dist[b].is_finite() {
        return None;
    }
    let mut path = vec![b];
    let mut i = b;
    while i != a {
        i = prev[i];
        path.push(i);
    }
    path.reverse();
    Some(path)
}

/// Generate `frames` frames of a trajectory on `grid` (the true occupancy), keeping out of
/// `footprints`.
pub fn generate(
    grid: &OccupancyGrid,
    footprints: &FootprintMap,
    params: &TrajectoryParams,
    frames: usize,
    rng: &mut impl Rng,
) -> Result<Vec<TrajectoryFrame>> {
    params.validate()?;
    let d = drivable(grid, footprints, params.clearance_m);
    if d.cells.len() < 10 {
        return Err(Error::invalid(format!(
            "no room to drive: fewer than 10 cells have {} m clearance",
            params.clearance_m
        )));
    }
    let centre = |i: usize| grid.cell_center(i % d.grid_w, i / d.grid_w);
    let mut cur = d.cells[rng.random_range(0..d.cells.len())];
    let p0 = centre(cur);
    let mut pose = Pose2::new(
        p0[0],
        p0[1],
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    );
    let mut odom = Pose2::new(0.0, 0.0, 0.0);
    let [i0, i1] = params.frame_interval_s;
    let mut t = 0.0;
    let mut next_frame = 0.0;
    let mut out = Vec::with_capacity(frames);
    let mut stuck_goals = 0;
    while out.len() < frames {
        // A new goal at least 3 m away when possible.
        let goal = {
            let mut g = d.cells[rng.random_range(0..d.cells.len())];
            for _ in 0..20 {
                let (a, b) = (centre(g), centre(cur));
                if (a[0] - b[0]).hypot(a[1] - b[1]) >= 3.0 {
                    break;
                }
                g = d.cells[rng.random_range(0..d.cells.len())];
            }
            g
        };
        let Some(path) = shortest_path(&d, cur, goal) else {
            stuck_goals += 1;
            if stuck_goals > 100 {
                return Err(Error::invalid("trajectory: no reachable goal"));
            }
            continue;
        };
        let pts: Vec<[f64; 2]> = path.iter().map(|&i| centre(i)).collect();
        let mut k = 0;
        let lookahead = 0.5;
        let mut steps = 0;
        while k < pts.len() && out.len() < frames {
            // Advance the target along the path to the lookahead distance.
            while k + 1 < pts.len() && (pts[k][0] - pose.x).hypot(pts[k][1] - pose.y) < lookahead {
                k += 1;
            }
            let target = pts[k];
            let dist = (target[0] - pose.x).hypot(target[1] - pose.y);
            if k + 1 == pts.len() && dist < 0.1 {
                break;
            }
            let err = wrap_angle((target[1] - pose.y).atan2(target[0] - pose.x) - pose.theta);
            let omega = (2.0 * err).clamp(-params.turn_rate_rps, params.turn_rate_rps);
            let v = if err.abs() > 0.6 {
                0.0
            } else {
                params.speed_mps * err.cos().powi(2) * (dist / 0.3).min(1.0)
            };
            let (ds, dth) = (v * DT, omega * DT);
            // True motion (arc approximated by moving along the mid heading).
            let mid = pose.theta + dth / 2.0;
            pose = Pose2::new(
                pose.x + ds * mid.cos(),
                pose.y + ds * mid.sin(),
                wrap_angle(pose.theta + dth),
            );
            // Odometry: the same increment, noisy.
            let ds_o = ds * (1.0 + params.odom_trans_sigma * standard_normal(rng));
            let dth_o = dth * (1.0 + params.odom_rot_sigma * standard_normal(rng))
                + ds * params.odom_rot_per_m_sigma * standard_normal(rng);
            let mid_o = odom.theta + dth_o / 2.0;
            odom = Pose2::new(
                odom.x + ds_o * mid_o.cos(),
                odom.y + ds_o * mid_o.sin(),
                wrap_angle(odom.theta + dth_o),
            );
            t += DT;
            if t >= next_frame {
                out.push(TrajectoryFrame {
                    t_s: (t * 1e3).round() / 1e3,
                    pose,
                    odom,
                });
                next_frame = t + rng.random_range(i0..=i1);
            }
            steps += 1;
            if steps > 100_000 {
                break;
            }
        }
        // Continue from the cell nearest to where the robot stopped.
        cur = grid
            .world_to_cell([pose.x, pose.y])
            .map(|(c, r)| r * d.grid_w + c)
            .filter(|&i| d.ok[i])
            .unwrap_or(*path.last().expect("non-empty path"));
    }
    Ok(out)
}
