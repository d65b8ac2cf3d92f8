//! Scan likelihood p(Z_s|x): the likelihood-field model as in nav2 AMCL's
//! `LikelihoodFieldModelProb` without its beam-skipping extension.
//!
//! The distance from every cell to the nearest occupied cell is precomputed once per map and
//! capped at `max_occ_dist_m`. For each of `max_beams` evenly chosen beams with a valid range,
//! the beam end point is put in the map frame (laser pose composed on x), and
//! pz = z_hit·exp(−d²/(2σ_hit²)) + z_rand/range_max, d the distance at the end point (the
//! capped distance when it falls off the map); log p(Z_s|x) = Σ log pz.

use crate::geometry::Pose2f;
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
}

/// A scan prepared against a field for fast evaluation at many poses: the chosen beams'
/// end points in the robot frame (scaled to grid cells), and log pz per grid cell.
#[derive(Clone, Debug)]
pub struct PreparedScan {
    /// Beam end points in the robot frame, in grid cells.
    endpoints_cells: Vec<[f32; 2]>,
    log_pz: Vec<f32>,
    log_pz_off_map: f32,
    width: usize,
    height: usize,
    inv_resolution: f32,
    origin: [f32; 2],
    origin_yaw: f32,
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
            .collect();
        let laser = scan.laser_pose();
        let inv_res = 1.0 / field.resolution_m;
        let endpoints_cells = chosen_beams(scan.ranges.len(), params.max_beams)
            .filter(|&i| scan.is_valid_range(scan.ranges[i]))
            .map(|i| {
                let r = scan.ranges[i].expect("valid range");
                let a = scan.beam_angle(i);
                let p = laser.transform_point([r * a.cos(), r * a.sin()]);
                [(p[0] * inv_res) as f32, (p[1] * inv_res) as f32]
            })
            .collect();
        PreparedScan {
            endpoints_cells,
            log_pz,
            log_pz_off_map: pz_of(field.max_occ_dist_m).ln() as f32,
            width: field.width,
            height: field.height,
            inv_resolution: inv_res as f32,
            origin: [field.origin[0] as f32, field.origin[1] as f32],
            origin_yaw: field.origin[2] as f32,
        }
    }

    /// Number of beams that enter the likelihood.
    pub fn beams_used(&self) -> usize {
        self.endpoints_cells.len()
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
    let mut log_p = 0.0f32;
    for e in &scan.endpoints_cells {
        let gx = gx0 + c * e[0] - s * e[1];
        let gy = gy0 + s * e[0] + c * e[1];
        log_p += if gx >= 0.0 && gy >= 0.0 && gx < w && gy < h {
            scan.log_pz[gy as usize * scan.width + gx as usize]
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
