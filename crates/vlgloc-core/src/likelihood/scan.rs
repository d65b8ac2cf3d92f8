//! Scan likelihood p(Z_s|x): the likelihood-field model as in nav2 AMCL's
//! `LikelihoodFieldModelProb` without its beam-skipping extension.
//!
//! The distance from every cell to the nearest occupied cell is precomputed once per map and
//! capped at `max_occ_dist_m`. For each of `max_beams` evenly chosen beams with a valid range,
//! the beam end point is put in the map frame (laser pose composed on x), and
//! pz = z_hit·exp(−d²/(2σ_hit²)) + z_rand/range_max, d the distance at the end point (the
//! capped distance when it falls off the map); log p(Z_s|x) = Σ log pz.

use crate::geometry::{Pose2, Pose2f};
use crate::map::OccupancyGrid;
use crate::map::grid::squared_distance_transform;
use crate::observation::Scan;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanModelParams {
    pub z_hit: f64,
    pub z_rand: f64,
    pub sigma_hit_m: f64,
    /// Distances are capped here (nav2 `laser_likelihood_max_dist`).
    pub max_occ_dist_m: f64,
    pub max_beams: usize,
}

impl Default for ScanModelParams {
    fn default() -> Self {
        ScanModelParams {
            z_hit: 0.5,
            z_rand: 0.5,
            sigma_hit_m: 0.2,
            max_occ_dist_m: 2.0,
            max_beams: 60,
        }
    }
}

/// Distance to the nearest occupied cell for every grid cell, in metres, capped.
#[derive(Clone, Debug)]
pub struct LikelihoodField {
    width: usize,
    height: usize,
    resolution_m: f64,
    origin: [f64; 3],
    max_occ_dist_m: f64,
    distance_m: Vec<f32>,
}

impl LikelihoodField {
    pub fn new(grid: &OccupancyGrid, max_occ_dist_m: f64) -> LikelihoodField {
        let d2 = squared_distance_transform(grid.width, grid.height, |i| {
            OccupancyGrid::is_occupied_value(grid.cells[i])
        });
        let distance_m = d2
            .iter()
            .map(|&d| ((d as f64).sqrt() * grid.resolution_m).min(max_occ_dist_m) as f32)
            .collect();
        LikelihoodField {
            width: grid.width,
            height: grid.height,
            resolution_m: grid.resolution_m,
            origin: grid.origin,
            max_occ_dist_m,
            distance_m,
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.distance_m.len() * std::mem::size_of::<f32>()
    }

    pub fn max_occ_dist_m(&self) -> f64 {
        self.max_occ_dist_m
    }

    /// Capped distance at a map-frame point (the cap off the map).
    pub fn distance_at(&self, p: [f64; 2]) -> f64 {
        let (s, c) = self.origin[2].sin_cos();
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        let gx = (c * dx + s * dy) / self.resolution_m;
        let gy = (-s * dx + c * dy) / self.resolution_m;
        if gx < 0.0 || gy < 0.0 || gx >= self.width as f64 || gy >= self.height as f64 {
            return self.max_occ_dist_m;
        }
        self.distance_m[gy as usize * self.width + gx as usize] as f64
    }

    pub fn distances_m(&self) -> &[f32] {
        &self.distance_m
    }

    /// The distance at a map-frame point, bilinearly interpolated between cell centres, and
    /// its gradient (per metre, map frame). Off the map, and where the cells around the point
    /// leave the grid, the cap with a zero gradient.
    pub fn distance_bilinear(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let (s, c) = self.origin[2].sin_cos();
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        // Grid coordinates relative to cell centres.
        let gx = (c * dx + s * dy) / self.resolution_m - 0.5;
        let gy = (-s * dx + c * dy) / self.resolution_m - 0.5;
        let (fx, fy) = (gx.floor(), gy.floor());
        if !(fx >= 0.0
            && fy >= 0.0
            && fx + 1.0 < self.width as f64
            && fy + 1.0 < self.height as f64)
        {
            return (self.max_occ_dist_m, [0.0, 0.0]);
        }
        let (ix, iy) = (fx as usize, fy as usize);
        let (tx, ty) = (gx - fx, gy - fy);
        let at = |x: usize, y: usize| self.distance_m[y * self.width + x] as f64;
        let (d00, d10, d01, d11) = (
            at(ix, iy),
            at(ix + 1, iy),
            at(ix, iy + 1),
            at(ix + 1, iy + 1),
        );
        let d = d00 * (1.0 - tx) * (1.0 - ty)
            + d10 * tx * (1.0 - ty)
            + d01 * (1.0 - tx) * ty
            + d11 * tx * ty;
        // ∂d/∂(grid x, grid y), then per metre and rotated back into the map frame.
        let ddgx = ((d10 - d00) * (1.0 - ty) + (d11 - d01) * ty) / self.resolution_m;
        let ddgy = ((d01 - d00) * (1.0 - tx) + (d11 - d10) * tx) / self.resolution_m;
        (d, [c * ddgx - s * ddgy, s * ddgx + c * ddgy])
    }
}

/// The continuous likelihood-field model of one scan for local refinement: the chosen beams'
/// end points in the robot frame (metres) and the pz parameters. Unlike [`PreparedScan`]
/// (a cell lookup per beam), it interpolates the distance bilinearly, so the likelihood and
/// its derivatives are continuous in the pose.
#[derive(Clone, Debug)]
pub struct ContinuousScan {
    pub endpoints_m: Vec<[f64; 2]>,
    z_hit: f64,
    z_rand_over_range: f64,
    sigma_hit_m: f64,
}

/// log p(Z_s|x) of a [`ContinuousScan`] with its gradient and the Gauss–Newton information.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanDerivatives {
    pub log_likelihood: f64,
    /// ∂ log p / ∂(x, y, θ).
    pub gradient: [f64; 3],
    /// Σ_b w_b/σ² J_bᵀJ_b, w_b = z_hit·g_b/pz_b the beam's inlier responsibility and J_b the
    /// distance's derivative: the Gauss–Newton approximation of −∇² log p.
    pub information: [[f64; 3]; 3],
}

impl ContinuousScan {
    /// Up to `max_beams` evenly chosen valid beams of `scan`.
    pub fn new(scan: &Scan, params: &ScanModelParams, max_beams: usize) -> ContinuousScan {
        let laser = scan.laser_pose();
        let endpoints_m = chosen_beams(scan.ranges.len(), max_beams)
            .filter(|&i| scan.is_valid_range(scan.ranges[i]))
            .map(|i| {
                let r = scan.ranges[i].expect("valid range");
                let a = scan.beam_angle(i);
                laser.transform_point([r * a.cos(), r * a.sin()])
            })
            .collect();
        ContinuousScan {
            endpoints_m,
            z_hit: params.z_hit,
            z_rand_over_range: params.z_rand / scan.range_max,
            sigma_hit_m: params.sigma_hit_m,
        }
    }

    pub fn beams(&self) -> usize {
        self.endpoints_m.len()
    }

    /// log p(Z_s|x) with bilinear distances.
    pub fn log_likelihood(&self, field: &LikelihoodField, pose: &Pose2) -> f64 {
        let (s, c) = pose.theta.sin_cos();
        let k = 1.0 / (2.0 * self.sigma_hit_m * self.sigma_hit_m);
        self.endpoints_m
            .iter()
            .map(|e| {
                let p = [pose.x + c * e[0] - s * e[1], pose.y + s * e[0] + c * e[1]];
                let (d, _) = field.distance_bilinear(p);
                (self.z_hit * (-d * d * k).exp() + self.z_rand_over_range).ln()
            })
            .sum()
    }

    /// log p(Z_s|x), its gradient and the Gauss–Newton information at `pose`.
    pub fn derivatives(&self, field: &LikelihoodField, pose: &Pose2) -> ScanDerivatives {
        let (s, c) = pose.theta.sin_cos();
        let var = self.sigma_hit_m * self.sigma_hit_m;
        let mut out = ScanDerivatives {
            log_likelihood: 0.0,
            gradient: [0.0; 3],
            information: [[0.0; 3]; 3],
        };
        for e in &self.endpoints_m {
            let p = [pose.x + c * e[0] - s * e[1], pose.y + s * e[0] + c * e[1]];
            let (d, g) = field.distance_bilinear(p);
            let hit = self.z_hit * (-d * d / (2.0 * var)).exp();
            let pz = hit + self.z_rand_over_range;
            out.log_likelihood += pz.ln();
            // ∂p/∂θ = R'(θ)·e.
            let dp_dt = [-s * e[0] - c * e[1], c * e[0] - s * e[1]];
            let j = [g[0], g[1], g[0] * dp_dt[0] + g[1] * dp_dt[1]];
            let w = hit / pz;
            // ∂ log pz/∂d = −w·d/σ².
            for a in 0..3 {
                out.gradient[a] -= w * d / var * j[a];
                for b in 0..3 {
                    out.information[a][b] += w / var * j[a] * j[b];
                }
            }
        }
        out
    }
}

/// A scan prepared against a field for fast evaluation at many poses: the chosen beams'
/// end points in the robot frame (scaled to grid cells), and log pz per grid cell.
#[derive(Clone, Debug)]
pub struct PreparedScan {
    /// Beam end points in the robot frame, in grid cells.
    endpoints_cells: Vec<[f32; 2]>,
    /// Shared by the scans of a session prepared with [`PreparedScan::for_next_scan`].
    log_pz: std::sync::Arc<[f32]>,
    log_pz_off_map: f32,
    width: usize,
    height: usize,
    inv_resolution: f32,
    origin: [f32; 2],
    origin_yaw: f32,
    /// What `log_pz` was computed for: the model and the scan's `range_max`.
    table_for: (ScanModelParams, f64),
}

impl PreparedScan {
    pub fn new(field: &LikelihoodField, scan: &Scan, params: &ScanModelParams) -> PreparedScan {
        let pz_of = |d: f64| {
            params.z_hit * (-d * d / (2.0 * params.sigma_hit_m * params.sigma_hit_m)).exp()
                + params.z_rand / scan.range_max
        };
        let log_pz = field
            .distance_m
            .iter()
            .map(|&d| pz_of(d as f64).ln() as f32)
            .collect::<Vec<f32>>()
            .into();
        PreparedScan {
            endpoints_cells: Self::endpoints(field, scan, params),
            log_pz,
            log_pz_off_map: pz_of(field.max_occ_dist_m).ln() as f32,
            width: field.width,
            height: field.height,
            inv_resolution: (1.0 / field.resolution_m) as f32,
            origin: [field.origin[0] as f32, field.origin[1] as f32],
            origin_yaw: field.origin[2] as f32,
            table_for: (*params, scan.range_max),
        }
    }

    /// `scan` prepared against the same `field`, reusing this one's log pz table when the
    /// model and `range_max` are the same (a tracking session's frames): only the beam end
    /// points are computed. Exactly [`PreparedScan::new`]'s result either way.
    pub fn for_next_scan(
        &self,
        field: &LikelihoodField,
        scan: &Scan,
        params: &ScanModelParams,
    ) -> PreparedScan {
        if self.table_for != (*params, scan.range_max)
            || self.width != field.width
            || self.height != field.height
        {
            return PreparedScan::new(field, scan, params);
        }
        PreparedScan {
            endpoints_cells: Self::endpoints(field, scan, params),
            log_pz: self.log_pz.clone(),
            table_for: self.table_for,
            ..*self
        }
    }

    fn endpoints(field: &LikelihoodField, scan: &Scan, params: &ScanModelParams) -> Vec<[f32; 2]> {
        let laser = scan.laser_pose();
        let inv_res = 1.0 / field.resolution_m;
        chosen_beams(scan.ranges.len(), params.max_beams)
            .filter(|&i| scan.is_valid_range(scan.ranges[i]))
            .map(|i| {
                let r = scan.ranges[i].expect("valid range");
                let a = scan.beam_angle(i);
                let p = laser.transform_point([r * a.cos(), r * a.sin()]);
                [(p[0] * inv_res) as f32, (p[1] * inv_res) as f32]
            })
            .collect()
    }

    /// The scan in the grid's own terms, for searches that walk the grid's cells
    /// ([`crate::mcl::branch_bound`]).
    pub fn grid(&self) -> ScanGrid<'_> {
        ScanGrid {
            log_pz: &self.log_pz[..self.width * self.height],
            log_pz_off_map: self.log_pz_off_map,
            width: self.width,
            height: self.height,
            endpoints_cells: &self.endpoints_cells,
            origin: [self.origin[0] as f64, self.origin[1] as f64],
            origin_yaw: self.origin_yaw as f64,
            resolution_m: 1.0 / self.inv_resolution as f64,
        }
    }

    /// What the log pz table depends on besides the field: the model and `range_max`
    /// (scans with the same key share tables derived from it).
    pub fn table_key(&self) -> (ScanModelParams, f64) {
        self.table_for
    }

    /// Number of beams that enter the likelihood.
    pub fn beams_used(&self) -> usize {
        self.endpoints_cells.len()
    }

    /// Bounds on [`scan_log_likelihood`] over every pose: each beam's log pz lies between the
    /// smallest and the largest value of the table (the off-map value included), so the sum
    /// lies within the beam count times those, widened by a margin covering the f32
    /// summation's rounding. `(lower, upper)`.
    pub fn log_likelihood_bounds(&self) -> (f64, f64) {
        let (lo, hi) = self
            .log_pz
            .iter()
            .chain(std::iter::once(&self.log_pz_off_map))
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let n = self.endpoints_cells.len() as f64;
        if n == 0.0 {
            return (0.0, 0.0);
        }
        let (lo, hi) = (n * lo as f64, n * hi as f64);
        // n additions of f32 values of magnitude ≤ |lo| each round by at most n·ε·|partial
        // sum|; 4·n²·ε·max|v| bounds it with room to spare.
        let margin = 4.0 * n * n * f32::EPSILON as f64 * lo.abs().max(hi.abs()) / n + 1e-6;
        (lo - margin, hi + margin)
    }
}

/// A [`PreparedScan`] as grid cells: log pz per cell (row-major, `width × height`), the
/// value off the map, and the beams' end points in the robot frame in cells. A robot at grid
/// coordinates (gx, gy) (cells from the grid's origin along its axes) turned by θ − yaw
/// puts beam e in the cell ⌊(gx, gy) + R(θ − yaw)·e⌋.
#[derive(Clone, Copy, Debug)]
pub struct ScanGrid<'a> {
    pub log_pz: &'a [f32],
    pub log_pz_off_map: f32,
    pub width: usize,
    pub height: usize,
    pub endpoints_cells: &'a [[f32; 2]],
    pub origin: [f64; 2],
    pub origin_yaw: f64,
    pub resolution_m: f64,
}

impl ScanGrid<'_> {
    /// The map-frame pose of grid coordinates (gx, gy) and grid heading `theta_grid`.
    pub fn pose_of(&self, gx: f64, gy: f64, theta_grid: f64) -> Pose2 {
        let (s, c) = self.origin_yaw.sin_cos();
        let (dx, dy) = (gx * self.resolution_m, gy * self.resolution_m);
        Pose2 {
            x: self.origin[0] + c * dx - s * dy,
            y: self.origin[1] + s * dx + c * dy,
            theta: crate::geometry::wrap_angle(theta_grid + self.origin_yaw),
        }
    }

    /// The grid coordinates of a map-frame position.
    pub fn grid_of(&self, x: f64, y: f64) -> [f64; 2] {
        let (s, c) = self.origin_yaw.sin_cos();
        let (dx, dy) = (x - self.origin[0], y - self.origin[1]);
        [
            (c * dx + s * dy) / self.resolution_m,
            (-s * dx + c * dy) / self.resolution_m,
        ]
    }
}

/// Indices of the beams the model uses: evenly spaced, as nav2 picks them
/// (step = (n − 1)/(max_beams − 1), integer division).
pub fn chosen_beams(n: usize, max_beams: usize) -> impl Iterator<Item = usize> {
    let step = if max_beams > 1 {
        ((n.saturating_sub(1)) / (max_beams - 1)).max(1)
    } else {
        n.max(1)
    };
    (0..n).step_by(step).take(max_beams.max(1))
}

/// log p(Z_s|x) = Σ_beams log pz for robot pose x.
#[inline]
pub fn scan_log_likelihood(scan: &PreparedScan, pose: Pose2f) -> f32 {
    // Everything in grid-cell units: the pose's position in the grid, rotated by θ − yaw_grid.
    let (sy, cy) = scan.origin_yaw.sin_cos();
    let (dx, dy) = (pose.x - scan.origin[0], pose.y - scan.origin[1]);
    let gx0 = (cy * dx + sy * dy) * scan.inv_resolution;
    let gy0 = (-sy * dx + cy * dy) * scan.inv_resolution;
    let (s, c) = (pose.theta - scan.origin_yaw).sin_cos();
    let (w, h) = (scan.width as f32, scan.height as f32);
    let log_pz = &scan.log_pz[..scan.width * scan.height];
    let mut log_p = 0.0f32;
    for e in &scan.endpoints_cells {
        let gx = gx0 + c * e[0] - s * e[1];
        let gy = gy0 + s * e[0] + c * e[1];
        log_p += if gx >= 0.0 && gy >= 0.0 && gx < w && gy < h {
            // SAFETY: 0 ≤ gx < width and 0 ≤ gy < height, so both truncate to in-range
            // integers (as `as` would) and the cell index is below width·height.
            unsafe {
                let (ix, iy) = (gx.to_int_unchecked::<u32>(), gy.to_int_unchecked::<u32>());
                *log_pz.get_unchecked(iy as usize * scan.width + ix as usize)
            }
        } else {
            scan.log_pz_off_map
        };
    }
    log_p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::{FREE, OCCUPIED};

    #[test]
    fn beam_hitting_a_wall_beats_one_in_free_space() {
        // A wall along x = 2 m in a 4 m × 4 m grid at 5 cm.
        let mut g = OccupancyGrid::new_filled(80, 80, 0.05, [0.0, 0.0, 0.0], FREE);
        for r in 0..80 {
            let i = g.index(40, r);
            g.cells[i] = OCCUPIED;
        }
        let field = LikelihoodField::new(&g, 2.0);
        let scan = Scan {
            angle_min: 0.0,
            angle_increment: 0.1,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![Some(1.0)],
            pose: None,
        };
        let prepared = PreparedScan::new(&field, &scan, &ScanModelParams::default());
        let at_wall = scan_log_likelihood(
            &prepared,
            Pose2f {
                x: 1.025,
                y: 2.0,
                theta: 0.0,
            },
        );
        let away = scan_log_likelihood(
            &prepared,
            Pose2f {
                x: 0.5,
                y: 2.0,
                theta: 0.0,
            },
        );
        let pz_hit = (0.5 + 0.5 / 10.0f64).ln() as f32;
        assert!((at_wall - pz_hit).abs() < 1e-5, "{at_wall} vs {pz_hit}");
        assert!(away < at_wall);
        // Off the map: the capped distance.
        let off = scan_log_likelihood(
            &prepared,
            Pose2f {
                x: -5.0,
                y: 2.0,
                theta: 0.0,
            },
        );
        let capped = (0.5 * (-4.0f64 / 0.08).exp() + 0.05).ln() as f32;
        assert!((off - capped).abs() < 1e-5);
    }

    #[test]
    fn chosen_beams_are_evenly_spread() {
        assert_eq!(chosen_beams(361, 60).count(), 60);
        assert_eq!(chosen_beams(361, 60).last(), Some(354));
        assert_eq!(
            chosen_beams(10, 60).collect::<Vec<_>>(),
            (0..10).collect::<Vec<_>>()
        );
    }
}
