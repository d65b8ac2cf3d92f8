//! The simulated 2-D LiDAR, whatever it is cast against: the scanner's settings and the beam
//! model (noise, dropouts, range limits, rounding).

use crate::sim::noise::standard_normal;
use rand::{Rng, RngExt};
use vlgloc_core::geometry::Pose2;
use vlgloc_core::observation::Scan;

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

/// The beams of a simulated scan around any geometry (on the grid:
/// [`super::on_map::simulate_scan`]; on the true geometry: [`super::true_geometry`]): `first_hit(map-frame angle)` is the
/// true range along a beam (`None`: nothing within range). Noise, dropout, rounding and the
/// order of random draws are the same whatever the geometry.
pub(super) fn scan_from_ranges(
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
