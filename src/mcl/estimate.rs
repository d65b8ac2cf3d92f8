//! Estimators over scored hypotheses.
//!
//! - `ties` (the paper's vision-only estimate): the average of all hypotheses tied at the
//!   maximum, positions averaged and θ by circular mean;
//! - `argmax` (the paper's scan-only and fused estimate): the best hypothesis;
//! - `cluster`: the likelihood-weighted mean of the dominant mode among the best hypotheses.
//!
//! Every estimate reports how many hypotheses tie at the maximum and how spread they are,
//! so a multimodal answer is visible rather than averaged away silently.

use crate::geometry::{Pose2, Pose2f, circular_mean, mean_resultant_length, wrap_angle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    Ties,
    Argmax,
    Cluster,
}

impl std::fmt::Display for Estimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Estimator::Ties => "ties",
            Estimator::Argmax => "argmax",
            Estimator::Cluster => "cluster",
        })
    }
}

/// A mode of the likelihood among the best hypotheses (see [`cluster_modes`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LikelihoodMode {
    pub pose: Pose2,
    /// Share of the total weight of the candidates, in [0, 1].
    pub weight: f64,
    pub members: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate {
    pub pose: Pose2,
    pub estimator: Estimator,
    /// The maximum log-likelihood over the hypotheses.
    pub max_log_likelihood: f64,
    /// Hypotheses whose log-likelihood equals the maximum.
    pub ties: usize,
    /// RMS distance of the tied positions from their mean, metres.
    pub tie_spread_m: f64,
    /// Circular standard deviation of the tied headings, radians (√(−2 ln R̄)).
    pub tie_spread_rad: f64,
    /// The strongest modes among the best hypotheses, strongest first.
    pub modes: Vec<LikelihoodMode>,
}

/// Candidates for clustering: the best hypotheses.
const CLUSTER_CANDIDATES: usize = 2000;
const CLUSTER_RADIUS_M: f64 = 0.5;
const CLUSTER_RADIUS_RAD: f64 = 0.5;
const REPORTED_MODES: usize = 5;

pub fn estimate(
    hypotheses: &[Pose2f],
    log_likelihood: &[f64],
    estimator: Estimator,
) -> Option<Estimate> {
    if hypotheses.is_empty() {
        return None;
    }
    let (best, max) = log_likelihood
        .par_iter()
        .enumerate()
        .map(|(i, &v)| (i, v))
        .reduce(
            || (usize::MAX, f64::NEG_INFINITY),
            |a, b| {
                if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) {
                    b
                } else {
                    a
                }
            },
        );
    let tied: Vec<usize> = log_likelihood
        .par_iter()
        .enumerate()
        .filter(|(_, v)| **v == max)
        .map(|(i, _)| i)
        .collect();
    let tied_poses: Vec<Pose2> = tied.iter().map(|&i| hypotheses[i].into()).collect();
    let tie_mean = mean_pose(tied_poses.iter().map(|p| (*p, 1.0)));
    let tie_spread_m = (tied_poses
        .iter()
        .map(|p| p.distance_m(&tie_mean).powi(2))
        .sum::<f64>()
        / tied_poses.len() as f64)
        .sqrt();
    let r = mean_resultant_length(tied_poses.iter().map(|p| p.theta));
    let tie_spread_rad = if r > 0.0 {
        (-2.0 * r.ln()).max(0.0).sqrt()
    } else {
        f64::INFINITY
    };
    let modes = cluster_modes(hypotheses, log_likelihood, max);
    let pose = match estimator {
        Estimator::Ties => tie_mean,
        Estimator::Argmax => hypotheses[best].into(),
        Estimator::Cluster => modes
            .first()
            .map(|m| m.pose)
            .unwrap_or_else(|| hypotheses[best].into()),
    };
    Some(Estimate {
        pose,
        estimator,
        max_log_likelihood: max,
        ties: tied.len(),
        tie_spread_m,
        tie_spread_rad,
        modes: modes.into_iter().take(REPORTED_MODES).collect(),
    })
}

/// Weighted mean pose: positions averaged, θ by circular mean (0 when undefined).
pub fn mean_pose(poses: impl Iterator<Item = (Pose2, f64)> + Clone) -> Pose2 {
    let (mut x, mut y, mut w) = (0.0, 0.0, 0.0);
    for (p, wi) in poses.clone() {
        x += wi * p.x;
        y += wi * p.y;
        w += wi;
    }
    let theta = circular_mean(poses.map(|(p, wi)| (p.theta, wi))).unwrap_or(0.0);
    Pose2::new(x / w, y / w, theta)
}

/// Greedy clustering of the best hypotheses: in decreasing likelihood order, each joins the
/// first cluster whose seed is within 0.5 m and 0.5 rad, or seeds a new one. Weights are
/// exp(log p − max), so the result is the dominant mode's likelihood-weighted mean.
pub fn cluster_modes(
    hypotheses: &[Pose2f],
    log_likelihood: &[f64],
    max: f64,
) -> Vec<LikelihoodMode> {
    let mut order: Vec<usize> = (0..hypotheses.len()).collect();
    let k = CLUSTER_CANDIDATES.min(order.len());
    if k < order.len() {
        order.select_nth_unstable_by(k, |&a, &b| {
            log_likelihood[b]
                .total_cmp(&log_likelihood[a])
                .then(a.cmp(&b))
        });
        order.truncate(k);
    }
    order.sort_by(|&a, &b| {
        log_likelihood[b]
            .total_cmp(&log_likelihood[a])
            .then(a.cmp(&b))
    });
    let mut clusters: Vec<(Pose2, Vec<(Pose2, f64)>)> = vec![];
    for &i in &order {
        let p: Pose2 = hypotheses[i].into();
        let w = (log_likelihood[i] - max).exp();
        match clusters.iter_mut().find(|(seed, _)| {
            seed.distance_m(&p) <= CLUSTER_RADIUS_M
                && wrap_angle(seed.theta - p.theta).abs() <= CLUSTER_RADIUS_RAD
        }) {
            Some((_, members)) => members.push((p, w)),
            None => clusters.push((p, vec![(p, w)])),
        }
    }
    let total: f64 = clusters
        .iter()
        .flat_map(|(_, m)| m.iter().map(|(_, w)| w))
        .sum();
    let mut modes: Vec<LikelihoodMode> = clusters
        .into_iter()
        .map(|(_, members)| LikelihoodMode {
            pose: mean_pose(members.iter().copied()),
            weight: members.iter().map(|(_, w)| w).sum::<f64>() / total,
            members: members.len(),
        })
        .collect();
    modes.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    modes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f32, y: f32, theta: f32) -> Pose2f {
        Pose2f { x, y, theta }
    }

    #[test]
    fn ties_average_positions_and_headings() {
        let h = vec![p(0.0, 0.0, 3.1), p(2.0, 0.0, -3.1), p(9.0, 9.0, 0.0)];
        let ll = vec![1.0, 1.0, 0.5];
        let e = estimate(&h, &ll, Estimator::Ties).unwrap();
        assert_eq!(e.ties, 2);
        assert!((e.pose.x - 1.0).abs() < 1e-6 && e.pose.y.abs() < 1e-6);
        assert!(
            wrap_angle(e.pose.theta - std::f64::consts::PI).abs() < 1e-3,
            "{}",
            e.pose.theta
        );
        assert!((e.tie_spread_m - 1.0).abs() < 1e-6);
        let a = estimate(&h, &ll, Estimator::Argmax).unwrap();
        assert_eq!(a.pose, h[0].into());
    }

    #[test]
    fn cluster_picks_the_heavier_mode() {
        // A single best hypothesis far away, and a denser slightly lower mode.
        let mut h = vec![p(10.0, 10.0, 0.0)];
        let mut ll = vec![0.0];
        for k in 0..20 {
            h.push(p(1.0 + 0.01 * k as f32, 1.0, 0.1));
            ll.push(-0.1);
        }
        let e = estimate(&h, &ll, Estimator::Cluster).unwrap();
        assert!((e.pose.x - 1.095).abs() < 1e-3, "{:?}", e.pose);
        assert_eq!(e.modes.len(), 2);
        assert_eq!(e.modes[0].members, 20);
    }
}
