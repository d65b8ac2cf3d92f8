//! KLD-sampling (Fox 2003, as in AMCL's `pf_resample_limit`): the number of particles that
//! keeps the Kullback–Leibler distance between the particle approximation and the true
//! posterior below ε with probability 1 − δ, given the k histogram bins the particles
//! occupy:
//!
//! ```text
//! n = (k − 1)/(2ε) · (1 − 2/(9(k − 1)) + √(2/(9(k − 1)))·z_{1−δ})³
//! ```
//!
//! Bins are 0.5 m × 0.5 m × 10° (AMCL's histogram). Converged particles occupy few bins and
//! need few particles; a spread-out (lost) set occupies many and gets many, up to the cap.

use crate::geometry::Pose2f;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// The settings of the bound.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KldParams {
    /// ε, the KL distance bound (nav2 `pf_err`: 0.05).
    pub error: f64,
    /// z_{1−δ}, the upper standard normal quantile (2.326 for δ = 0.01; nav2's `pf_z`
    /// default of 0.99 passes the probability where the quantile belongs).
    pub z: f64,
    pub bin_m: f64,
    pub bin_rad: f64,
}

impl Default for KldParams {
    fn default() -> Self {
        KldParams {
            error: 0.05,
            z: 2.326,
            bin_m: 0.5,
            bin_rad: 10f64.to_radians(),
        }
    }
}

impl KldParams {
    /// The bound for `k` occupied bins (at least 1 particle).
    pub fn particles_for_bins(&self, k: usize) -> f64 {
        if k <= 1 {
            return 1.0;
        }
        let km1 = (k - 1) as f64;
        let a = 2.0 / (9.0 * km1);
        let b = 1.0 - a + a.sqrt() * self.z;
        km1 / (2.0 * self.error) * b * b * b
    }

    /// The histogram bin of a pose.
    fn bin(&self, p: &Pose2f) -> u64 {
        let ix = (p.x as f64 / self.bin_m).floor() as i64 & 0x1F_FFFF;
        let iy = (p.y as f64 / self.bin_m).floor() as i64 & 0x1F_FFFF;
        let it = (p.theta as f64 / self.bin_rad).floor() as i64 & 0x3FFF;
        ((ix as u64) << 35) | ((iy as u64) << 14) | it as u64
    }

    /// How many histogram bins the poses occupy.
    pub fn occupied_bins(&self, poses: &[Pose2f]) -> usize {
        let mut keys: Vec<u64> = poses.iter().map(|p| self.bin(p)).collect();
        keys.sort_unstable();
        keys.dedup();
        keys.len()
    }

    /// Add the bins the poses occupy to `bins` (a set grown draw by draw).
    pub fn add_bins(&self, bins: &mut HashSet<u64>, poses: &[Pose2f]) {
        bins.extend(poses.iter().map(|p| self.bin(p)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_matches_fox_and_grows_with_the_bins() {
        let k = KldParams::default();
        // k = 2: 1/(2·0.05)·(1 − 2/9 + √(2/9)·2.326)³.
        let want = 10.0 * (1.0 - 2.0 / 9.0 + (2.0f64 / 9.0).sqrt() * 2.326).powi(3);
        assert!((k.particles_for_bins(2) - want).abs() < 1e-9);
        assert!(k.particles_for_bins(1000) > k.particles_for_bins(100));
        // Roughly 10 particles per bin at ε = 0.05 for many bins.
        let per_bin = k.particles_for_bins(100_000) / 100_000.0;
        assert!((10.0..11.0).contains(&per_bin), "{per_bin}");
    }

    #[test]
    fn bins_count_distinct_cells_and_headings() {
        let k = KldParams::default();
        let p = |x: f32, y: f32, theta: f32| Pose2f { x, y, theta };
        let poses = [
            p(0.1, 0.1, 0.01),
            p(0.2, 0.4, 0.05),
            p(0.6, 0.1, 0.01),
            p(0.1, -0.1, 0.01),
            p(0.1, 0.1, -0.01),
        ];
        assert_eq!(k.occupied_bins(&poses), 4);
    }
}
