//! Point-to-line ICP of a 2-D laser scan against an occupancy grid.
//!
//! The map side is a set of *boundary points* — occupied cells with a free 4-neighbour,
//! moved half a cell towards the free side so they sit on the surface the laser sees — each
//! with the normal of the local line through its neighbours (PCA over a 5 × 5 window). A
//! brushfire pass gives every cell within `lookup_radius_m` its nearest boundary point, so a
//! correspondence is one lookup.
//!
//! Each iteration pairs every scan point p_i (in the map frame through the current pose) with
//! its nearest boundary point b_i and normal n_i, drops pairs farther apart than the
//! correspondence distance and the worst `1 − trim` share of the rest, and takes one
//! Gauss–Newton step on Σ (n_i · (T(p_i) − b_i))², the point-to-line error (Censi's PL-ICP
//! metric with the map as the reference). It stops when the step is below `epsilon` or after
//! `max_iterations`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use vlgloc_core::geometry::{Pose2, wrap_angle};
use vlgloc_core::map::OccupancyGrid;

const NONE: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpParams {
    pub max_iterations: usize,
    /// Pairs farther apart than this are not correspondences, metres.
    pub max_correspondence_m: f64,
    /// Share of the closest pairs kept in each iteration (trimmed ICP), in (0, 1].
    pub trim: f64,
    /// Convergence threshold on the step, metres and radians.
    pub epsilon: f64,
    /// Fewer inliers than this: give up (the pose stays where it was).
    pub min_inliers: usize,
}

impl Default for IcpParams {
    fn default() -> Self {
        IcpParams {
            max_iterations: 30,
            max_correspondence_m: 0.5,
            trim: 0.9,
            epsilon: 1e-4,
            min_inliers: 8,
        }
    }
}

/// The map as lines for point-to-line matching.
#[derive(Clone, Debug)]
pub struct MapLines {
    width: usize,
    height: usize,
    resolution_m: f64,
    origin: [f64; 3],
    /// Boundary points in the map frame.
    points: Vec<[f64; 2]>,
    /// Unit normals of the local line at each point.
    normals: Vec<[f64; 2]>,
    /// Per cell: index of the nearest boundary point within the lookup radius, or NONE.
    nearest: Vec<u32>,
}

impl MapLines {
    /// The boundary points of `grid` with their normals, and the nearest of them to every
    /// cell within `lookup_radius_m`.
    pub fn new(grid: &OccupancyGrid, lookup_radius_m: f64) -> MapLines {
        let boundary = Boundary::of(grid);
        let normals = boundary.normals(grid);
        let nearest = boundary.brushfire(grid, lookup_radius_m);
        MapLines {
            width: grid.width,
            height: grid.height,
            resolution_m: grid.resolution_m,
            origin: grid.origin,
            points: boundary.points,
            normals,
            nearest,
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest boundary point to `p` and its line normal, if one is within the radius.
    pub fn nearest(&self, p: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
        let (s, c) = self.origin[2].sin_cos();
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        let gx = (c * dx + s * dy) / self.resolution_m;
        let gy = (-s * dx + c * dy) / self.resolution_m;
        if !(gx >= 0.0 && gy >= 0.0 && gx < self.width as f64 && gy < self.height as f64) {
            return None;
        }
        let k = self.nearest[gy as usize * self.width + gx as usize];
        (k != NONE).then(|| (self.points[k as usize], self.normals[k as usize]))
    }
}

/// The grid's boundary points: occupied cells with a free 4-neighbour, moved half a cell
/// towards the free side.
struct Boundary {
    /// Grid width and height, cells.
    w: usize,
    h: usize,
    /// Per cell: index of its boundary point, or NONE.
    cell_point: Vec<u32>,
    /// Boundary points in the map frame.
    points: Vec<[f64; 2]>,
    /// Per point: its cell (column, row) and the sum of the unit steps to its free
    /// 4-neighbours.
    cells: Vec<(i64, i64, [f64; 2])>,
}

impl Boundary {
    fn of(grid: &OccupancyGrid) -> Boundary {
        let (w, h) = (grid.width, grid.height);
        let occupied =
            |c: i64, r: i64| grid.get(c, r).is_some_and(OccupancyGrid::is_occupied_value);
        let free = |c: i64, r: i64| grid.get(c, r).is_some_and(OccupancyGrid::is_free_value);
        let mut cell_point = vec![NONE; w * h];
        let mut points = vec![];
        let mut cells = vec![];
        for r in 0..h as i64 {
            for c in 0..w as i64 {
                if !occupied(c, r) {
                    continue;
                }
                let mut towards = [0.0f64; 2];
                for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                    if free(c + dc, r + dr) {
                        towards[0] += dc as f64;
                        towards[1] += dr as f64;
                    }
                }
                let any_free = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|(dc, dr)| free(c + dc, r + dr));
                if !any_free {
                    continue;
                }
                let n = towards[0].hypot(towards[1]);
                let shift = if n > 0.0 {
                    [0.5 * towards[0] / n, 0.5 * towards[1] / n]
                } else {
                    [0.0, 0.0]
                };
                let g = [c as f64 + 0.5 + shift[0], r as f64 + 0.5 + shift[1]];
                cell_point[r as usize * w + c as usize] = points.len() as u32;
                points.push(grid.grid_to_world(g));
                cells.push((c, r, towards));
            }
        }
        Boundary {
            w,
            h,
            cell_point,
            points,
            cells,
        }
    }

    /// Normals by PCA over the boundary points in a 5 × 5 window; a point alone in its
    /// window takes the direction of its free side.
    fn normals(&self, grid: &OccupancyGrid) -> Vec<[f64; 2]> {
        let (w, h) = (self.w, self.h);
        self.cells
            .iter()
            .map(|&(c, r, towards)| {
                let mut pts = vec![];
                for dr in -2..=2i64 {
                    for dc in -2..=2i64 {
                        let (cc, rr) = (c + dc, r + dr);
                        if cc < 0 || rr < 0 || cc >= w as i64 || rr >= h as i64 {
                            continue;
                        }
                        let k = self.cell_point[rr as usize * w + cc as usize];
                        if k != NONE {
                            pts.push(self.points[k as usize]);
                        }
                    }
                }
                line_normal(&pts).unwrap_or_else(|| {
                    let n = towards[0].hypot(towards[1]).max(1e-12);
                    let a = grid.origin[2];
                    let (s, co) = a.sin_cos();
                    let t = [towards[0] / n, towards[1] / n];
                    [co * t[0] - s * t[1], s * t[0] + co * t[1]]
                })
            })
            .collect()
    }

    /// Brushfire: per cell, the nearest boundary point within `lookup_radius_m`, or NONE.
    /// Waves spread from every point at once; where two meet in the same wave, the source
    /// closer to the cell centre wins.
    fn brushfire(&self, grid: &OccupancyGrid, lookup_radius_m: f64) -> Vec<u32> {
        let (w, h) = (self.w, self.h);
        let points = &self.points;
        let radius_cells = (lookup_radius_m / grid.resolution_m).ceil().max(1.0) as i64;
        let mut nearest = vec![NONE; w * h];
        let mut depth = vec![0u16; w * h];
        let mut queue = VecDeque::new();
        for (i, &k) in self.cell_point.iter().enumerate() {
            if k != NONE {
                nearest[i] = k;
                queue.push_back(i);
            }
        }
        while let Some(i) = queue.pop_front() {
            let (c, r) = ((i % w) as i64, (i / w) as i64);
            if depth[i] as i64 >= radius_cells {
                continue;
            }
            let src = points[nearest[i] as usize];
            for dr in -1..=1i64 {
                for dc in -1..=1i64 {
                    let (cc, rr) = (c + dc, r + dr);
                    if (dc == 0 && dr == 0) || cc < 0 || rr < 0 || cc >= w as i64 || rr >= h as i64
                    {
                        continue;
                    }
                    let j = rr as usize * w + cc as usize;
                    if nearest[j] == NONE {
                        nearest[j] = nearest[i];
                        depth[j] = depth[i] + 1;
                        queue.push_back(j);
                    } else if depth[j] == depth[i] + 1 {
                        let centre = grid.cell_center(cc as usize, rr as usize);
                        let cur = points[nearest[j] as usize];
                        let d_cur = (cur[0] - centre[0]).hypot(cur[1] - centre[1]);
                        let d_new = (src[0] - centre[0]).hypot(src[1] - centre[1]);
                        if d_new < d_cur {
                            nearest[j] = nearest[i];
                        }
                    }
                }
            }
        }
        nearest
    }
}

/// Unit normal of the least-squares line through `pts` (the eigenvector of the smaller
/// eigenvalue of their covariance), `None` for fewer than 2 points.
fn line_normal(pts: &[[f64; 2]]) -> Option<[f64; 2]> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let m = pts
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - m[0], p[1] - m[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Direction of the line: angle of the major axis.
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some([-phi.sin(), phi.cos()])
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IcpResult {
    pub pose: Pose2,
    pub iterations: usize,
    /// Inlier pairs in the last iteration.
    pub inliers: usize,
    /// RMS point-to-line error of the inliers in the last iteration, metres.
    pub rms_m: f64,
    pub converged: bool,
}

/// Refine `initial` (the pose of the sensor whose points `points` are, in its own frame) by
/// point-to-line ICP against `map`.
pub fn icp_point_to_line(
    map: &MapLines,
    points: &[[f64; 2]],
    initial: Pose2,
    params: &IcpParams,
) -> IcpResult {
    let mut pose = initial;
    let mut result = IcpResult {
        pose,
        iterations: 0,
        inliers: 0,
        rms_m: f64::INFINITY,
        converged: false,
    };
    let max_d2 = params.max_correspondence_m * params.max_correspondence_m;
    let mut pairs: Vec<(f64, [f64; 3], f64)> = Vec::with_capacity(points.len());
    for it in 0..params.max_iterations {
        let (s, c) = pose.theta.sin_cos();
        pairs.clear();
        for p in points {
            let q = [pose.x + c * p[0] - s * p[1], pose.y + s * p[0] + c * p[1]];
            let Some((b, n)) = map.nearest(q) else {
                continue;
            };
            let d2 = (q[0] - b[0]).powi(2) + (q[1] - b[1]).powi(2);
            if d2 > max_d2 {
                continue;
            }
            let e = n[0] * (q[0] - b[0]) + n[1] * (q[1] - b[1]);
            // ∂q/∂θ = R'(θ) p.
            let dq = [-s * p[0] - c * p[1], c * p[0] - s * p[1]];
            pairs.push((e, [n[0], n[1], n[0] * dq[0] + n[1] * dq[1]], d2));
        }
        if pairs.len() < params.min_inliers {
            result.iterations = it;
            result.inliers = pairs.len();
            return IcpResult { pose, ..result };
        }
        let keep = ((pairs.len() as f64 * params.trim.clamp(0.05, 1.0)).ceil() as usize)
            .clamp(params.min_inliers.min(pairs.len()), pairs.len());
        if keep < pairs.len() {
            pairs.select_nth_unstable_by(keep, |a, b| (a.0 * a.0).total_cmp(&(b.0 * b.0)));
            pairs.truncate(keep);
        }
        let mut jtj = Matrix3::<f64>::zeros();
        let mut jte = Vector3::<f64>::zeros();
        let mut sse = 0.0;
        for (e, j, _) in &pairs {
            let jv = Vector3::new(j[0], j[1], j[2]);
            jtj += jv * jv.transpose();
            jte += jv * *e;
            sse += e * e;
        }
        // A little damping keeps degenerate geometry (one long wall) from exploding.
        jtj += Matrix3::identity() * 1e-6;
        let Some(delta) = jtj.lu().solve(&(-jte)) else {
            result.iterations = it;
            return IcpResult { pose, ..result };
        };
        // Bound the step: ICP is a local method.
        let step_t = delta[0].hypot(delta[1]);
        let scale = if step_t > 0.5 { 0.5 / step_t } else { 1.0 };
        let dtheta = delta[2].clamp(-0.3, 0.3);
        pose = Pose2::new(
            pose.x + delta[0] * scale,
            pose.y + delta[1] * scale,
            wrap_angle(pose.theta + dtheta),
        );
        result.iterations = it + 1;
        result.inliers = pairs.len();
        result.rms_m = (sse / pairs.len() as f64).sqrt();
        if step_t * scale < params.epsilon && dtheta.abs() < params.epsilon {
            result.converged = true;
            break;
        }
    }
    IcpResult { pose, ..result }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_of_a_horizontal_line_is_vertical() {
        let n = line_normal(&[[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]]).unwrap();
        assert!(
            n[0].abs() < 1e-12 && (n[1].abs() - 1.0).abs() < 1e-12,
            "{n:?}"
        );
        let n = line_normal(&[[3.0, 0.0], [3.0, 1.0], [3.0, 2.0]]).unwrap();
        assert!(
            (n[0].abs() - 1.0).abs() < 1e-12 && n[1].abs() < 1e-12,
            "{n:?}"
        );
    }
}
