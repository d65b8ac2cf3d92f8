//! Sensor simulation: a 2-D LiDAR cast on the occupancy grid, and a perfect label
//! recognizer that reports the simulated labels L̄_i(x) of each camera.

use crate::geometry::Pose2;
use crate::map::{LabelTable, OccupancyGrid};
use crate::observation::{Detections, Scan};
use crate::visibility::{RigRays, Visibility, simulated_labels};
use rand::{Rng, RngExt};

/// A planar laser scanner, in the fields of `sensor_msgs/LaserScan`.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarConfig {
    /// Number of beams, spread evenly over `fov_rad`.
    pub beams: usize,
    /// Angular span of the scan, centred on the robot heading (2π = all around).
    pub fov_rad: f64,
    /// Returns closer than this are "no return".
    pub range_min_m: f64,
    /// Returns at or beyond this are "no return".
    pub range_max_m: f64,
    /// Standard deviation of the additive Gaussian range noise.
    pub noise_sigma_m: f64,
    /// Probability that a beam returns nothing regardless of what it hits.
    pub dropout_prob: f64,
}

impl Default for LidarConfig {
    fn default() -> Self {
        LidarConfig {
            beams: 360,
            fov_rad: std::f64::consts::TAU,
            range_min_m: 0.1,
            range_max_m: 12.0,
            noise_sigma_m: 0.01,
            dropout_prob: 0.01,
        }
    }
}

impl LidarConfig {
    /// The same scanner without noise or dropouts (for tests and ground truth).
    pub fn noiseless(&self) -> LidarConfig {
        LidarConfig {
            noise_sigma_m: 0.0,
            dropout_prob: 0.0,
            ..self.clone()
        }
    }
}

/// Distance from `origin` along the map-frame direction `angle_rad` to the first grid cell
/// that is occupied (value ≥ 50), or `None` when the ray leaves the grid or travels
/// `max_range_m` without one. Unknown cells let the ray pass. The traversal is exact: every
/// cell the ray crosses is visited (Amanatides–Woo), and the distance is to the boundary
/// where the ray enters the occupied cell (0 when `origin` is inside one).
pub fn cast_grid_ray(
    grid: &OccupancyGrid,
    origin: [f64; 2],
    angle_rad: f64,
    max_range_m: f64,
) -> Option<f64> {
    if grid.width == 0
        || grid.height == 0
        || grid.resolution_m.is_nan()
        || grid.resolution_m <= 0.0
        || !origin.iter().all(|v| v.is_finite())
    {
        return None;
    }
    // Work in continuous grid coordinates, where cells are unit squares.
    let g = grid.world_to_grid(origin);
    let a = angle_rad - grid.origin[2];
    let d = [a.cos(), a.sin()];
    let size = [grid.width as f64, grid.height as f64];
    let max_t = max_range_m / grid.resolution_m;

    // Clip the ray to the grid rectangle (slab method).
    let (mut t_enter, mut t_exit) = (0.0f64, max_t);
    for k in 0..2 {
        if d[k] == 0.0 {
            if g[k] < 0.0 || g[k] >= size[k] {
                return None;
            }
        } else {
            let t1 = (0.0 - g[k]) / d[k];
            let t2 = (size[k] - g[k]) / d[k];
            t_enter = t_enter.max(t1.min(t2));
            t_exit = t_exit.min(t1.max(t2));
        }
    }
    if t_enter > t_exit {
        return None;
    }

    let limits = [grid.width as i64, grid.height as i64];
    let mut cell = [0i64; 2];
    let mut step = [0i64; 2];
    let mut t_next = [f64::INFINITY; 2];
    let mut t_delta = [f64::INFINITY; 2];
    for k in 0..2 {
        let p = g[k] + d[k] * t_enter;
        cell[k] = (p.floor() as i64).clamp(0, limits[k] - 1);
        if d[k] > 0.0 {
            step[k] = 1;
            t_next[k] = (cell[k] as f64 + 1.0 - g[k]) / d[k];
            t_delta[k] = 1.0 / d[k];
        } else if d[k] < 0.0 {
            step[k] = -1;
            t_next[k] = (cell[k] as f64 - g[k]) / d[k];
            t_delta[k] = -1.0 / d[k];
        }
    }

    let mut t = t_enter;
    loop {
        match grid.get(cell[0], cell[1]) {
            None => return None,
            Some(v) if OccupancyGrid::is_occupied_value(v) => return Some(t * grid.resolution_m),
            Some(_) => {}
        }
        let k = if t_next[0] < t_next[1] { 0 } else { 1 };
        t = t_next[k];
        if t > t_exit {
            return None;
        }
        cell[k] += step[k];
        t_next[k] += t_delta[k];
    }
}

/// A standard normal sample (Box–Muller), the simulator's one source of Gaussian noise.
pub(crate) fn standard_normal(rng: &mut (impl Rng + ?Sized)) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]: ln never sees 0
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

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

/// The beams of [`simulate_scan`] around any geometry: `first_hit(map-frame angle)` is the
/// true range along a beam (`None`: nothing within range). Noise, dropout, rounding and the
/// order of random draws are the same whatever the geometry.
pub(crate) fn scan_from_ranges(
    pose: Pose2,
    cfg: &LidarConfig,
    rng: &mut impl Rng,
    mut first_hit: impl FnMut(f64) -> Option<f64>,
) -> Scan {
    let angle_min = -cfg.fov_rad / 2.0;
    let angle_increment = cfg.fov_rad / cfg.beams.max(1) as f64;
    let ranges = (0..cfg.beams)
        .map(|i| {
            let dropped = rng.random::<f64>() < cfg.dropout_prob;
            let noise = cfg.noise_sigma_m * standard_normal(rng);
            let hit = first_hit(pose.theta + angle_min + i as f64 * angle_increment)?;
            let r = ((hit + noise) * 1e4).round() / 1e4;
            (!dropped && r >= cfg.range_min_m && r < cfg.range_max_m).then_some(r)
        })
        .collect();
    Scan {
        angle_min,
        angle_increment,
        range_min: cfg.range_min_m,
        range_max: cfg.range_max_m,
        ranges,
        pose: None,
    }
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
    fn grid_ray_stops_at_the_first_occupied_cell_boundary() {
        let g = room();
        // From (0, 0) the east wall cell (col 39) starts at x = -1 + 3.9 = 2.9.
        let r = cast_grid_ray(&g, [0.0, 0.0], 0.0, 10.0).unwrap();
        assert!((r - 2.9).abs() < 1e-9, "{r}");
        // West wall cell (col 0) ends at x = -0.9; the unknown cell at (1.0, 0.0) is passed.
        let r = cast_grid_ray(&g, [2.5, 0.05], std::f64::consts::PI, 10.0).unwrap();
        assert!((r - 3.4).abs() < 1e-9, "{r}");
        // Diagonal: hits the north wall (row 19 starts at y = 0.9) at 0.9·√2.
        let r = cast_grid_ray(&g, [0.0, 0.0], std::f64::consts::FRAC_PI_4, 10.0).unwrap();
        assert!((r - 0.9 * 2f64.sqrt()).abs() < 1e-9, "{r}");
        assert_eq!(
            cast_grid_ray(&g, [0.0, 0.0], 0.0, 2.0),
            None,
            "out of range"
        );
        assert_eq!(
            cast_grid_ray(&g, [-0.95, 0.0], 0.0, 2.0),
            Some(0.0),
            "inside a wall"
        );
    }

    #[test]
    fn grid_ray_entering_from_outside_and_leaving() {
        let g = room();
        let r = cast_grid_ray(&g, [-3.0, 0.05], 0.0, 10.0).unwrap();
        assert!((r - 2.0).abs() < 1e-9, "{r}");
        let mut open = g.clone();
        open.cells.iter_mut().for_each(|v| *v = FREE);
        assert_eq!(cast_grid_ray(&open, [0.0, 0.0], 0.3, 100.0), None);
        assert_eq!(
            cast_grid_ray(&g, [-3.0, 0.05], std::f64::consts::PI, 10.0),
            None
        );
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
