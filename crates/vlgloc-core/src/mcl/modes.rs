//! The modes of the likelihood among the best hypotheses.
//!
//! [`best_candidates`] picks the K best hypotheses by log-likelihood; ties are broken by a
//! fixed pseudo-random permutation of the hypothesis index, not by the index itself (the
//! hypotheses are ordered by grid cell, so the lowest indices are the lowest grid rows and a
//! tie set larger than K would otherwise be cut to one corner of the map).
//! [`cluster_modes`] groups them greedily in decreasing likelihood: each joins the first
//! mode whose seed is within 0.5 m and 0.5 rad, or seeds a new one. A mode's weight is the
//! sum of exp(log p − max) over its members, its share that weight over all candidates'.

use crate::geometry::{Pose2, Pose2f, wrap_angle};
use crate::mcl::covariance::Covariance;
use rayon::prelude::*;
use serde::Serialize;
use std::cmp::Ordering;

/// Candidates for the modes: the best hypotheses.
pub const CANDIDATES: usize = 2000;
pub const MODE_RADIUS_M: f64 = 0.5;
pub const MODE_RADIUS_RAD: f64 = 0.5;
/// Modes kept in an estimate's report.
pub const REPORTED_MODES: usize = 5;
/// An answer is ambiguous when the modes other than the chosen one carry at least this
/// share of the weight.
pub const AMBIGUOUS_SHARE: f64 = 0.2;

/// A mode of the likelihood among the best hypotheses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LikelihoodMode {
    /// The likelihood-weighted mean of its members (θ by circular mean).
    pub pose: Pose2,
    /// Share of the total weight of the candidates, in [0, 1].
    pub weight: f64,
    pub members: usize,
    /// Its best member.
    pub best: Pose2,
    /// The best member's log-likelihood.
    pub max_log_likelihood: f64,
    /// The weighted covariance of its members around `pose`.
    #[serde(skip)]
    pub covariance: Covariance,
    /// The hypothesis indices of its members, best first.
    #[serde(skip)]
    pub member_indices: Vec<usize>,
}

/// A fixed pseudo-random rank of hypothesis `i` (SplitMix64), the tie-break among equal
/// log-likelihoods.
#[inline]
pub fn tie_rank(i: usize) -> u64 {
    crate::mcl::hypotheses::splitmix64(i as u64)
}

/// Best first: higher log-likelihood, then lower [`tie_rank`], then lower index.
#[inline]
pub fn better(ll: &[f64], a: usize, b: usize) -> Ordering {
    ll[b]
        .total_cmp(&ll[a])
        .then_with(|| tie_rank(a).cmp(&tie_rank(b)))
        .then(a.cmp(&b))
}

/// The indices of the `k` best hypotheses by `ll`, best first (see [`better`]). Entries of
/// −∞ (not computed, see [`crate::mcl::bounded`]) are never candidates.
pub fn best_candidates(ll: &[f64], k: usize) -> Vec<usize> {
    let cmp = |a: &usize, b: &usize| better(ll, *a, *b);
    let top_k = |mut v: Vec<usize>| {
        if v.len() > k {
            v.select_nth_unstable_by(k, cmp);
            v.truncate(k);
        }
        v
    };
    let chunk = (1usize << 16).max(k);
    let candidates: Vec<usize> = (0..ll.len().div_ceil(chunk))
        .into_par_iter()
        .flat_map_iter(|c| {
            top_k(
                (c * chunk..((c + 1) * chunk).min(ll.len()))
                    .filter(|&i| ll[i] > f64::NEG_INFINITY)
                    .collect(),
            )
        })
        .collect();
    let mut order = top_k(candidates);
    order.sort_unstable_by(cmp);
    order
}

/// Whether `b` lies within a mode's radius of `a` (in position and heading).
pub fn within_mode_radius(a: &Pose2, b: &Pose2) -> bool {
    a.distance_m(b) <= MODE_RADIUS_M && wrap_angle(a.theta - b.theta).abs() <= MODE_RADIUS_RAD
}

/// Greedy clustering of `candidates` (best first) into modes, heaviest first. Weights are
/// exp(log p − `max`).
pub fn cluster_modes(
    hypotheses: &[Pose2f],
    log_likelihood: &[f64],
    candidates: &[usize],
    max: f64,
) -> Vec<LikelihoodMode> {
    let weighted = candidates
        .iter()
        .map(|&i| (i, (log_likelihood[i] - max).exp()));
    cluster_weighted(hypotheses, log_likelihood, weighted)
}

/// [`cluster_modes`] with given weights; `members` best first.
pub fn cluster_weighted(
    hypotheses: &[Pose2f],
    log_likelihood: &[f64],
    members: impl Iterator<Item = (usize, f64)>,
) -> Vec<LikelihoodMode> {
    let mut clusters: Vec<(Pose2, Vec<(usize, f64)>)> = vec![];
    // Seeds by grid cell of a mode's radius, so a member looks at the 3×3 cells around it
    // rather than at every mode; the first mode within reach (in creation order) is the one
    // a linear scan would find.
    let mut by_cell: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    let cell_of = |p: &Pose2| {
        (
            (p.x / MODE_RADIUS_M).floor() as i64,
            (p.y / MODE_RADIUS_M).floor() as i64,
        )
    };
    for (i, w) in members {
        let p: Pose2 = hypotheses[i].into();
        let (cx, cy) = cell_of(&p);
        let first = (-1..=1)
            .flat_map(|dx| (-1..=1).map(move |dy| (cx + dx, cy + dy)))
            .filter_map(|c| by_cell.get(&c))
            .flatten()
            .copied()
            .filter(|&k| within_mode_radius(&clusters[k].0, &p))
            .min();
        match first {
            Some(k) => clusters[k].1.push((i, w)),
            None => {
                by_cell.entry((cx, cy)).or_default().push(clusters.len());
                clusters.push((p, vec![(i, w)]));
            }
        }
    }
    let total: f64 = clusters
        .iter()
        .flat_map(|(_, m)| m.iter().map(|(_, w)| w))
        .sum();
    let mut modes: Vec<LikelihoodMode> = clusters
        .into_iter()
        .map(|(seed, members)| {
            let poses = || {
                members
                    .iter()
                    .map(|&(i, w)| (Pose2::from(hypotheses[i]), w))
            };
            let pose = crate::geometry::mean_pose(poses());
            let weight: f64 = members.iter().map(|(_, w)| w).sum();
            LikelihoodMode {
                pose,
                weight: if total > 0.0 { weight / total } else { 0.0 },
                members: members.len(),
                best: seed,
                max_log_likelihood: log_likelihood[members[0].0],
                covariance: Covariance::of_weighted(poses(), pose),
                member_indices: members.iter().map(|(i, _)| *i).collect(),
            }
        })
        .collect();
    modes.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    modes
}

/// Whether modes other than `chosen` carry a sizeable share of the weight.
pub fn is_ambiguous(modes: &[LikelihoodMode], chosen: usize) -> bool {
    let share = modes.get(chosen).map_or(0.0, |m| m.weight);
    1.0 - share >= AMBIGUOUS_SHARE
}

/// The mode a tracked estimate stays in: the one `tracked` (the previous estimate moved by
/// the odometry) lies in, unless another mode (`modes` heaviest first) outweighs it
/// `switch_ratio` times; else, or without `tracked`, the heaviest. Hysteresis, so that an
/// estimate over flat likelihoods does not jump between close modes from frame to frame.
pub fn tracked_mode(
    modes: &[LikelihoodMode],
    tracked: Option<&Pose2>,
    switch_ratio: f64,
) -> Option<usize> {
    let best = modes.first()?;
    let held = tracked.and_then(|t| modes.iter().position(|m| within_mode_radius(&m.pose, t)));
    Some(
        held.filter(|&i| modes[i].weight * switch_ratio >= best.weight)
            .unwrap_or(0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_tie_set_is_sampled_across_the_map_not_from_its_first_rows() {
        // 10,000 tied hypotheses ordered by y (as the sampler orders them by cell).
        let n = 10_000;
        let h: Vec<Pose2f> = (0..n)
            .map(|i| Pose2f {
                x: 0.0,
                y: i as f32 * 0.01,
                theta: 0.0,
            })
            .collect();
        let ll = vec![0.0; n];
        let c = best_candidates(&ll, CANDIDATES);
        assert_eq!(c.len(), CANDIDATES);
        let mean_y = c.iter().map(|&i| h[i].y as f64).sum::<f64>() / c.len() as f64;
        // Uniform over [0, 100): mean 50 ± a few; the first 2000 would give 10.
        assert!((mean_y - 50.0).abs() < 3.0, "mean y {mean_y}");
        let high = c.iter().filter(|&&i| i >= n / 2).count();
        assert!((800..1200).contains(&high), "{high}");
        // Deterministic, and best first with the highest values always in.
        let mut ll2 = ll.clone();
        ll2[9_999] = 1.0;
        let c2 = best_candidates(&ll2, CANDIDATES);
        assert_eq!(c2[0], 9_999);
        assert_eq!(best_candidates(&ll, CANDIDATES), c);
    }

    #[test]
    fn uncomputed_hypotheses_are_never_candidates() {
        let ll = vec![f64::NEG_INFINITY, -1.0, f64::NEG_INFINITY, -2.0];
        assert_eq!(best_candidates(&ll, 10), vec![1, 3]);
    }

    #[test]
    fn modes_carry_shares_and_covariances() {
        let mut h = vec![];
        let mut ll = vec![];
        for k in 0..30 {
            h.push(Pose2f {
                x: 1.0 + 0.01 * k as f32,
                y: 1.0,
                theta: 0.0,
            });
            ll.push(0.0);
        }
        for k in 0..10 {
            h.push(Pose2f {
                x: 5.0,
                y: 5.0 + 0.01 * k as f32,
                theta: 1.0,
            });
            ll.push(0.0);
        }
        let c = best_candidates(&ll, CANDIDATES);
        let modes = cluster_modes(&h, &ll, &c, 0.0);
        assert_eq!(modes.len(), 2);
        assert!((modes[0].weight - 0.75).abs() < 1e-12);
        assert_eq!(modes[0].members, 30);
        assert!(modes[0].covariance.0[0][0] > 0.0 && modes[0].covariance.0[1][1] < 1e-12);
        assert!(is_ambiguous(&modes, 0));
        let one = cluster_modes(
            &h,
            &ll,
            &c[..0]
                .iter()
                .chain(&c)
                .filter(|&&i| i < 30)
                .copied()
                .collect::<Vec<_>>(),
            0.0,
        );
        assert_eq!(one.len(), 1);
        assert!(!is_ambiguous(&one, 0));
    }

    #[test]
    fn a_tracked_mode_keeps_the_estimate_until_another_outweighs_it() {
        let mode = |x: f64, weight: f64| LikelihoodMode {
            pose: Pose2::new(x, 0.0, 0.0),
            weight,
            members: 1,
            best: Pose2::new(x, 0.0, 0.0),
            max_log_likelihood: 0.0,
            covariance: Covariance::ZERO,
            member_indices: vec![],
        };
        let modes = [mode(0.0, 0.6), mode(3.0, 0.3), mode(6.0, 0.1)];
        let near_second = Pose2::new(3.2, 0.1, 0.2);
        assert_eq!(tracked_mode(&modes, None, 10.0), Some(0));
        assert_eq!(tracked_mode(&modes, Some(&near_second), 10.0), Some(1));
        // 0.6 outweighs 0.3 more than 1.5 times: the heaviest takes over.
        assert_eq!(tracked_mode(&modes, Some(&near_second), 1.5), Some(0));
        // 1: always the heaviest.
        assert_eq!(
            tracked_mode(&modes, Some(&Pose2::new(6.0, 0.0, 0.0)), 1.0),
            Some(0)
        );
        // Tracked, but facing elsewhere (more than the mode radius in θ): not in that mode.
        assert_eq!(
            tracked_mode(&modes, Some(&Pose2::new(3.0, 0.0, 1.0)), 10.0),
            Some(0)
        );
        assert_eq!(tracked_mode(&[], Some(&near_second), 10.0), None);
    }

    #[test]
    fn the_cell_index_joins_each_member_to_the_mode_a_linear_scan_finds() {
        // Poses on a 6 m square, some near cell edges and the heading wrap.
        let h: Vec<Pose2f> = (0..3000u64)
            .map(|i| {
                let r = crate::mcl::hypotheses::splitmix64(i);
                let f = |k: u32| ((r >> k) & 0xffff) as f32 / 65536.0;
                Pose2f {
                    x: f(0) * 6.0 - 3.0,
                    y: f(16) * 6.0 - 3.0,
                    theta: f(32) * 6.4 - 3.2,
                }
            })
            .collect();
        let ll: Vec<f64> = (0..h.len()).map(|i| -(i as f64) * 1e-3).collect();
        let order: Vec<usize> = (0..h.len()).collect();
        let modes = cluster_modes(&h, &ll, &order, 0.0);
        // The linear scan: each member joins the first seed within reach.
        let mut seeds: Vec<(Pose2, Vec<usize>)> = vec![];
        for &i in &order {
            let p: Pose2 = h[i].into();
            match seeds.iter_mut().find(|(s, _)| within_mode_radius(s, &p)) {
                Some((_, m)) => m.push(i),
                None => seeds.push((p, vec![i])),
            }
        }
        let mut by_index: Vec<Vec<usize>> =
            modes.iter().map(|m| m.member_indices.clone()).collect();
        let mut linear: Vec<Vec<usize>> = seeds.into_iter().map(|(_, m)| m).collect();
        by_index.sort();
        linear.sort();
        assert!(linear.len() > 50, "{} modes", linear.len());
        assert_eq!(by_index, linear);
    }
}
