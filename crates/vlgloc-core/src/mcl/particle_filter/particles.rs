//! The particle set: poses and normalised weights, the effective sample size, and the
//! weighted statistics the filter reports.
//!
//! Sums over particles run in fixed chunks added in order, so every number is the same
//! whatever the thread count.

use crate::geometry::{Pose2, Pose2f, wrap_angle_near};
use crate::mcl::covariance::Covariance;
use rayon::prelude::*;

/// Chunk of the ordered parallel sums.
const SUM_CHUNK: usize = 1 << 14;

/// Σ f(i) over `0..n`, in fixed chunks summed in order (deterministic for any thread count).
pub fn ordered_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    ordered_sums(n, |i| [f(i)])[0]
}

/// [`ordered_sum`] of `N` sums in one pass.
pub fn ordered_sums<const N: usize>(n: usize, f: impl Fn(usize) -> [f64; N] + Sync) -> [f64; N] {
    let add = |mut a: [f64; N], b: [f64; N]| {
        for (a, b) in a.iter_mut().zip(b) {
            *a += b;
        }
        a
    };
    let partial: Vec<[f64; N]> = (0..n.div_ceil(SUM_CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * SUM_CHUNK..((c + 1) * SUM_CHUNK).min(n))
                .map(&f)
                .fold([0.0; N], add)
        })
        .collect();
    partial.into_iter().fold([0.0; N], add)
}

/// Poses and their weights (summing to 1).
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSet {
    poses: Vec<Pose2f>,
    weights: Vec<f64>,
}

impl ParticleSet {
    /// Equally weighted particles; `poses` must not be empty.
    pub fn uniform(poses: Vec<Pose2f>) -> ParticleSet {
        let w = 1.0 / poses.len().max(1) as f64;
        let weights = vec![w; poses.len()];
        ParticleSet { poses, weights }
    }

    /// Particles with their weights (one per pose, summing to 1).
    pub(super) fn weighted(poses: Vec<Pose2f>, weights: Vec<f64>) -> ParticleSet {
        debug_assert_eq!(poses.len(), weights.len());
        ParticleSet { poses, weights }
    }

    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    pub fn poses(&self) -> &[Pose2f] {
        &self.poses
    }

    pub fn poses_mut(&mut self) -> &mut [Pose2f] {
        &mut self.poses
    }

    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Multiply every weight by exp(`log_likelihood`) and renormalise. Returns the log of
    /// the mean likelihood under the current weights, log Σ w_i·p_i (the input of the
    /// recovery's averages); −∞ when every likelihood is 0, and then the weights are left as
    /// they were. `log_likelihood` must have one finite-or-−∞ entry per particle (checked by
    /// the caller).
    pub fn reweight(&mut self, log_likelihood: &[f64]) -> f64 {
        assert_eq!(
            log_likelihood.len(),
            self.poses.len(),
            "one value per particle"
        );
        let max = log_likelihood
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        if max == f64::NEG_INFINITY {
            return f64::NEG_INFINITY;
        }
        let mut new: Vec<f64> = self
            .weights
            .par_iter()
            .zip(log_likelihood.par_iter())
            .map(|(w, ll)| w * (ll - max).exp())
            .collect();
        let total = ordered_sum(new.len(), |i| new[i]);
        if total.is_nan() || total <= 0.0 {
            return f64::NEG_INFINITY;
        }
        new.par_iter_mut().for_each(|w| *w /= total);
        self.weights = new;
        max + total.ln()
    }

    /// log of the mean likelihood of the first `k` particles under their weights,
    /// Σ_{i<k} w_i·p_i / Σ_{i<k} w_i (−∞ when they weigh nothing or explain nothing).
    pub fn log_mean_likelihood_of_first(&self, k: usize, log_likelihood: &[f64]) -> f64 {
        let k = k.min(self.len()).min(log_likelihood.len());
        let max = log_likelihood[..k]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        if max == f64::NEG_INFINITY {
            return f64::NEG_INFINITY;
        }
        let [weighted, total] = ordered_sums(k, |i| {
            let w = self.weights[i];
            [w * (log_likelihood[i] - max).exp(), w]
        });
        if weighted > 0.0 && total > 0.0 {
            max + (weighted / total).ln()
        } else {
            f64::NEG_INFINITY
        }
    }

    /// The effective sample size 1 / Σ w².
    pub fn effective_size(&self) -> f64 {
        let s = ordered_sum(self.weights.len(), |i| self.weights[i] * self.weights[i]);
        if s > 0.0 { 1.0 / s } else { 0.0 }
    }

    /// The weighted mean pose (θ by circular mean).
    pub fn mean(&self) -> Pose2 {
        let x = ordered_sum(self.len(), |i| self.weights[i] * self.poses[i].x as f64);
        let y = ordered_sum(self.len(), |i| self.weights[i] * self.poses[i].y as f64);
        let s = ordered_sum(self.len(), |i| {
            self.weights[i] * (self.poses[i].theta as f64).sin()
        });
        let c = ordered_sum(self.len(), |i| {
            self.weights[i] * (self.poses[i].theta as f64).cos()
        });
        Pose2::new(x, y, s.atan2(c))
    }

    /// Particle `i`'s offset from `centre` (θ wrapped) when it lies within `radius_m` and
    /// `radius_rad` of it.
    #[inline]
    fn offset_near(
        &self,
        i: usize,
        centre: &Pose2,
        radius_m: f64,
        radius_rad: f64,
    ) -> Option<[f64; 3]> {
        let p = self.poses[i];
        let (dx, dy) = (p.x as f64 - centre.x, p.y as f64 - centre.y);
        let dth = wrap_angle_near(p.theta as f64 - centre.theta);
        (dx * dx + dy * dy <= radius_m * radius_m && dth.abs() <= radius_rad)
            .then_some([dx, dy, dth])
    }

    /// The share of the weight within `radius_m` and `radius_rad` of `centre`.
    pub fn share_near(&self, centre: &Pose2, radius_m: f64, radius_rad: f64) -> f64 {
        ordered_sum(self.len(), |i| {
            self.offset_near(i, centre, radius_m, radius_rad)
                .map_or(0.0, |_| self.weights[i])
        })
    }

    /// The heaviest particle within `radius_m` and `radius_rad` of `centre` (the first of
    /// equals), or `None` when none is.
    pub fn best_near(&self, centre: &Pose2, radius_m: f64, radius_rad: f64) -> Option<Pose2> {
        (0..self.len())
            .into_par_iter()
            .filter(|&i| self.offset_near(i, centre, radius_m, radius_rad).is_some())
            .max_by(|&a, &b| self.weights[a].total_cmp(&self.weights[b]).then(b.cmp(&a)))
            .map(|i| Pose2::from(self.poses[i]))
    }

    /// The weighted mean of the particles within `radius_m` and `radius_rad` of `centre`
    /// (θ by the mean of the wrapped offsets), or `centre` when none is.
    pub fn mean_near(&self, centre: &Pose2, radius_m: f64, radius_rad: f64) -> Pose2 {
        let [w, x, y, t] = ordered_sums(self.len(), |i| {
            match self.offset_near(i, centre, radius_m, radius_rad) {
                Some([x, y, t]) => {
                    let w = self.weights[i];
                    [w, w * x, w * y, w * t]
                }
                None => [0.0; 4],
            }
        });
        if w <= 0.0 {
            return *centre;
        }
        Pose2::new(
            centre.x + x / w,
            centre.y + y / w,
            wrap_angle_near(centre.theta + t / w),
        )
    }

    /// The weighted covariance about `centre` of the particles within `radius_m` and
    /// `radius_rad` of it (the chosen mode's spread), zero when none is.
    pub fn covariance_near(&self, centre: &Pose2, radius_m: f64, radius_rad: f64) -> Covariance {
        let [w, xx, xy, xt, yy, yt, tt] = ordered_sums(self.len(), |i| {
            match self.offset_near(i, centre, radius_m, radius_rad) {
                Some([x, y, t]) => {
                    let w = self.weights[i];
                    [
                        w,
                        w * x * x,
                        w * x * y,
                        w * x * t,
                        w * y * y,
                        w * y * t,
                        w * t * t,
                    ]
                }
                None => [0.0; 7],
            }
        });
        if w <= 0.0 {
            return Covariance::ZERO;
        }
        Covariance([[xx, xy, xt], [xy, yy, yt], [xt, yt, tt]].map(|row| row.map(|v| v / w)))
    }

    /// Every `len / k`-th particle (at most `k`, in order), for display.
    pub fn subsample(&self, k: usize) -> Vec<(Pose2f, f64)> {
        if k == 0 || self.is_empty() {
            return vec![];
        }
        let step = self.len().div_ceil(k).max(1);
        (0..self.len())
            .step_by(step)
            .map(|i| (self.poses[i], self.weights[i]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f32) -> Pose2f {
        Pose2f {
            x,
            y: 0.0,
            theta: 0.0,
        }
    }

    #[test]
    fn the_mean_likelihood_of_the_first_particles_ignores_the_rest() {
        let s = ParticleSet::uniform(vec![p(0.0), p(1.0), p(2.0), p(3.0)]);
        let ll = [(0.8f64).ln(), (0.4f64).ln(), f64::NEG_INFINITY, 0.0];
        // (0.8 + 0.4 + 0) / 3 over the first three; the fourth does not count.
        let m = s.log_mean_likelihood_of_first(3, &ll);
        assert!((m - (0.4f64).ln()).abs() < 1e-12, "{m}");
        assert_eq!(
            s.log_mean_likelihood_of_first(1, &[f64::NEG_INFINITY; 4]),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn reweighting_normalises_and_reports_the_mean_likelihood() {
        let mut s = ParticleSet::uniform(vec![p(0.0), p(1.0), p(2.0), p(3.0)]);
        assert!((s.effective_size() - 4.0).abs() < 1e-12);
        let ll = [0.0, (0.5f64).ln(), f64::NEG_INFINITY, (0.5f64).ln()];
        let log_mean = s.reweight(&ll);
        // Mean likelihood (1 + 0.5 + 0 + 0.5) / 4 = 0.5.
        assert!((log_mean - (0.5f64).ln()).abs() < 1e-12, "{log_mean}");
        let w = s.weights();
        assert!((w[0] - 0.5).abs() < 1e-12 && w[2] == 0.0 && (w[3] - 0.25).abs() < 1e-12);
        assert!((s.effective_size() - 1.0 / (0.25 + 0.0625 * 2.0)).abs() < 1e-9);
        assert!((s.mean().x - (0.0 * 0.5 + 1.0 * 0.25 + 3.0 * 0.25)).abs() < 1e-9);
        assert!((s.share_near(&Pose2::new(0.0, 0.0, 0.0), 1.5, 0.1) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn the_covariance_near_a_pose_is_the_weighted_one_of_the_particles_near_it() {
        // Particles around (1, 2, π) on both sides of the ±π cut, and far ones it must skip.
        let poses: Vec<Pose2f> = (0..50_000)
            .map(|i| {
                let f = i as f32;
                let far = i % 7 == 0;
                Pose2f {
                    x: 1.0 + (f * 0.618_034).fract() - 0.5 + if far { 5.0 } else { 0.0 },
                    y: 2.0 + (f * 0.414_214).fract() * 0.6 - 0.3,
                    theta: crate::geometry::wrap_angle(
                        std::f64::consts::PI + (f as f64 * 0.732_051).fract() * 0.8 - 0.4,
                    ) as f32,
                }
            })
            .collect();
        let mut s = ParticleSet::uniform(poses.clone());
        let ll: Vec<f64> = (0..poses.len()).map(|i| -((i % 13) as f64) * 0.1).collect();
        s.reweight(&ll);
        let centre = Pose2::new(1.0, 2.0, std::f64::consts::PI);
        let near = |p: &Pose2f| {
            let p = Pose2::from(*p);
            p.distance_m(&centre) <= 1.0
                && crate::geometry::wrap_angle(p.theta - centre.theta).abs() <= 1.0
        };
        let want = Covariance::of_weighted(
            poses
                .iter()
                .zip(s.weights())
                .filter(|(p, _)| near(p))
                .map(|(p, &w)| (Pose2::from(*p), w)),
            centre,
        );
        let got = s.covariance_near(&centre, 1.0, 1.0);
        for (r, (g, w)) in got.0.iter().zip(want.0.iter()).enumerate() {
            for c in 0..3 {
                assert!(
                    (g[c] - w[c]).abs() < 1e-12,
                    "[{r}][{c}]: {} vs {}",
                    g[c],
                    w[c]
                );
            }
        }
        assert!(
            got.0[2][2] > 0.01 && got.0[2][2] < 0.1,
            "θ spread across the cut"
        );
        assert_eq!(
            ParticleSet::uniform(poses).covariance_near(&Pose2::new(50.0, 0.0, 0.0), 1.0, 1.0),
            Covariance::ZERO
        );
    }

    #[test]
    fn the_mean_near_a_pose_is_the_weighted_mean_of_the_particles_near_it() {
        // Near (0, 0, π): two on either side of the ±π cut and one 0.4 m off, weighted
        // 1 : 1 : 2; one 3 m away that must not count.
        let q = |x: f32, theta: f64| Pose2f {
            x,
            y: 0.0,
            theta: crate::geometry::wrap_angle(theta) as f32,
        };
        let pi = std::f64::consts::PI;
        let mut s = ParticleSet::uniform(vec![
            q(0.0, pi - 0.1),
            q(0.0, pi + 0.1),
            q(0.4, pi + 0.2),
            q(3.0, pi),
        ]);
        s.reweight(&[0.0, 0.0, (2.0f64).ln(), (8.0f64).ln()]);
        let m = s.mean_near(&Pose2::new(0.0, 0.0, pi), 1.0, 1.0);
        assert!((m.x - 0.2).abs() < 1e-6, "{m:?}");
        assert!(m.y.abs() < 1e-12);
        // θ offsets −0.1, +0.1, +0.2 weighed 1, 1, 2: +0.1 past π, wrapped.
        assert!(
            (crate::geometry::wrap_angle(m.theta - (pi + 0.1))).abs() < 1e-6,
            "{m:?}"
        );
        // Nothing near: the centre itself.
        let far = Pose2::new(50.0, 0.0, 0.0);
        assert_eq!(s.mean_near(&far, 1.0, 1.0), far);
    }

    #[test]
    fn all_zero_likelihoods_leave_the_weights() {
        let mut s = ParticleSet::uniform(vec![p(0.0), p(1.0)]);
        let before = s.clone();
        assert_eq!(s.reweight(&[f64::NEG_INFINITY; 2]), f64::NEG_INFINITY);
        assert_eq!(s, before);
    }

    #[test]
    fn ordered_sums_do_not_depend_on_the_thread_count() {
        let v: Vec<f64> = (0..100_000).map(|i| (i as f64 * 0.37).sin()).collect();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| ordered_sum(v.len(), |i| v[i]));
        let many = rayon::ThreadPoolBuilder::new()
            .num_threads(7)
            .build()
            .unwrap()
            .install(|| ordered_sum(v.len(), |i| v[i]));
        assert_eq!(one.to_bits(), many.to_bits());
    }
}
