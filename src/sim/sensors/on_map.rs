//! Sensors simulated on the map itself, as the localizer models them: the LiDAR cast on
//! the occupancy grid, and a perfect recognizer that reports the simulated labels L̄_i(x)
//! of the footprints. The demo store's sample frames and the tests use them; the evaluation
//! worlds use [`super::true_geometry`] instead.

use super::lidar::{LidarConfig, scan_from_ranges};
use crate::geometry::Pose2;
use crate::map::grid::cast_grid_ray;
use crate::map::{LabelTable, OccupancyGrid};
use crate::observation::{Detections, Scan};
use crate::visibility::{RigRays, Visibility, simulated_labels};
use rand::Rng;

/// Simulate one scan of a laser at the robot's centre (`pose: None` in the scan) at `pose`.
///
/// Beam `i` looks at robot-frame angle `−fov/2 + i·fov/beams` (for 360°: −π, …, π − 1°).
/// Each beam is cast on the grid with [`cast_grid_ray`], gets additive Gaussian noise, and
/// is `None` ("no return") when it drops out, hits nothing within range, or its noisy range
/// falls outside `[range_min, range_max)`. Every beam draws the same number of random
/// values, so a seed always gives the same noise per beam. Ranges are rounded to 0.1 mm.
pub fn simulate_scan(
    grid: &OccupancyGrid,
    pose: Pose2,
    cfg: &LidarConfig,
    rng: &mut impl Rng,
) -> Scan {
    scan_from_ranges(pose, cfg, rng, |angle| {
        cast_grid_ray(grid, [pose.x, pose.y], angle, cfg.range_max_m)
    })
}

/// A perfect recognizer: per camera, the names of the labels its rays hit from `pose`
/// (L̄_i(x), distinct and sorted by label), in rig order.
pub fn simulate_detections(
    vis: &dyn Visibility,
    rays: &RigRays,
    labels: &LabelTable,
    pose: Pose2,
) -> Detections {
    Detections {
        extents: vec![],
        cameras: simulated_labels(vis, rays, labels, pose)
            .into_iter()
            .map(|ids| {
                ids.into_iter()
                    .map(|id| labels.name(id).to_string())
                    .collect()
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::{FREE, OCCUPIED, UNKNOWN};
    use rand::SeedableRng;

    /// 4 m × 2 m free room at 0.1 m with a one-cell wall ring, an unknown cell in the middle.
    fn room() -> OccupancyGrid {
        let mut g = OccupancyGrid::new_filled(40, 20, 0.1, [-1.0, -1.0, 0.0], FREE);
        for r in 0..20 {
            for c in 0..40 {
                if r == 0 || c == 0 || r == 19 || c == 39 {
                    let i = g.index(c, r);
                    g.cells[i] = OCCUPIED;
                }
            }
        }
        let i = g.index(20, 10);
        g.cells[i] = UNKNOWN;
        g
    }

    #[test]
    fn scan_fields_follow_laser_scan_conventions() {
        let g = room();
        let cfg = LidarConfig::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let s = simulate_scan(
            &g,
            Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            &cfg,
            &mut rng,
        );
        s.validate("sim").unwrap();
        assert_eq!(s.ranges.len(), 360);
        assert!((s.angle_min + std::f64::consts::PI).abs() < 1e-12);
        assert!((s.angle_increment - 1f64.to_radians()).abs() < 1e-12);
        assert_eq!(s.pose, None);
        // Beam 180 looks along the heading (+y): the north wall is 0.9 m away.
        let r = s.ranges[180].unwrap();
        assert!((r - 0.9).abs() < 0.05, "{r}");
        let mut rng2 = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        assert_eq!(
            s,
            simulate_scan(
                &g,
                Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
                &cfg,
                &mut rng2
            )
        );
    }
}
