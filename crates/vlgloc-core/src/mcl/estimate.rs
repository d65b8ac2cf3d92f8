//! Estimators over scored hypotheses.
//!
//! - `ties` (the paper's vision-only estimate): the average of all hypotheses tied at the
//!   maximum, positions averaged and θ by circular mean;
//! - `argmax` (the paper's scan-only and fused estimate): the best hypothesis;
//! - `cluster`: the likelihood-weighted mean of the dominant mode among the best hypotheses;
//! - `rescore` (vision): the near-ties rescored under a detection model that also counts
//!   what the cameras did not report, with more rays and walls occluding
//!   ([`crate::mcl::rescore`]); their weighted mean.
//!
//! Every estimate reports how many hypotheses tie at the maximum and how spread they are,
//! so a multimodal answer is visible rather than averaged away silently.

use crate::geometry::{Pose2, Pose2f, mean_pose, mean_resultant_length};
use crate::mcl::covariance::Covariance;
use crate::mcl::modes::{
    CANDIDATES, LikelihoodMode, REPORTED_MODES, best_candidates, cluster_modes, cluster_weighted,
    is_ambiguous, tie_rank,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    Ties,
    Argmax,
    Cluster,
    Rescore,
}

impl std::fmt::Display for Estimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Estimator::Ties => "ties",
            Estimator::Argmax => "argmax",
            Estimator::Cluster => "cluster",
            Estimator::Rescore => "rescore",
        })
    }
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
    /// The strongest modes among the best hypotheses, strongest first (at most
    /// [`REPORTED_MODES`], and the chosen one after them when it is weaker).
    pub modes: Vec<LikelihoodMode>,
    /// How many modes the best hypotheses form.
    pub mode_count: usize,
    /// Every mode's share, centre and covariance (reported or not), heaviest first: what
    /// an ambiguous answer's covariance spans.
    #[serde(skip)]
    pub mode_moments: Vec<(f64, Pose2, Covariance)>,
    /// The mode the estimate lies in (an index into `modes`); `None` for `ties`, which
    /// averages every tied hypothesis whatever its mode.
    pub chosen_mode: Option<usize>,
    /// Covariance of the estimate over (x, y, θ): the chosen mode's hypotheses weighted by
    /// likelihood (for `ties`, the tied hypotheses around their mean), floored by the
    /// sampling resolution.
    pub covariance: Covariance,
    /// Modes other than the chosen one carry a sizeable share of the weight
    /// ([`crate::mcl::modes::AMBIGUOUS_SHARE`]), or every hypothesis ties.
    pub ambiguous: bool,
}

/// What [`estimate`] needs besides the hypotheses and their log-likelihoods.
#[derive(Clone, Copy)]
pub struct EstimateOptions<'a> {
    pub estimator: Estimator,
    /// The covariance a sampled answer cannot beat ([`Covariance::sampling_floor`]).
    pub sampling_floor: Covariance,
    /// The log-weight of candidate hypothesis i in the modes, when it is not its
    /// log-likelihood: the fused objective tempers the scan by 1/λ, which balances the two
    /// terms for the argmax but makes every candidate weigh about the same; the modes'
    /// shares and covariances use the untempered product p(Z|x)·p(Z_s|x) instead.
    pub mode_log_weight: Option<&'a (dyn Fn(usize) -> f64 + Sync)>,
    /// For [`Estimator::Rescore`]: the rescored candidates (else it averages the ties).
    pub rescored: Option<&'a Rescored>,
}

/// Candidates rescored by [`crate::mcl::rescore`]: hypothesis indices and their log L.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rescored {
    pub candidates: Vec<usize>,
    pub log_likelihood: Vec<f64>,
}

impl EstimateOptions<'_> {
    pub fn new(estimator: Estimator) -> EstimateOptions<'static> {
        EstimateOptions {
            estimator,
            sampling_floor: Covariance::ZERO,
            mode_log_weight: None,
            rescored: None,
        }
    }
}

pub fn estimate(
    hypotheses: &[Pose2f],
    log_likelihood: &[f64],
    options: &EstimateOptions,
) -> Option<Estimate> {
    if hypotheses.is_empty() {
        return None;
    }
    let estimator = options.estimator;
    let Ties {
        best,
        max,
        tied,
        tied_poses,
        tie_mean,
        tie_spread_m,
        tie_spread_rad,
    } = ties(log_likelihood, hypotheses);
    let rescored = options
        .rescored
        .filter(|r| estimator == Estimator::Rescore && !r.candidates.is_empty());
    let modes = estimate_modes(hypotheses, log_likelihood, max, rescored, options);
    let best_pose: Pose2 = hypotheses[best].into();
    let (pose, chosen_mode, covariance) = match estimator {
        Estimator::Rescore if rescored.is_some() => {
            let r = rescored.expect("checked");
            let top = r
                .log_likelihood
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let weighted = || {
                r.candidates
                    .iter()
                    .zip(&r.log_likelihood)
                    .map(|(&i, &l)| (Pose2::from(hypotheses[i]), (l - top).exp()))
            };
            let pose = mean_pose(weighted());
            let k = nearest_mode(&modes, &pose);
            (pose, k, Covariance::of_weighted(weighted(), pose))
        }
        Estimator::Ties | Estimator::Rescore => (
            tie_mean,
            None,
            Covariance::of_weighted(tied_poses.iter().map(|p| (*p, 1.0)), tie_mean),
        ),
        Estimator::Argmax => {
            let k = mode_of(&modes, best, &best_pose);
            (
                best_pose,
                k,
                k.map_or(Covariance::ZERO, |k| modes[k].covariance),
            )
        }
        Estimator::Cluster => match modes.first() {
            Some(m) => (m.pose, Some(0), m.covariance),
            None => (best_pose, None, Covariance::ZERO),
        },
    };
    let all_tie = tied.len() == hypotheses.len() && hypotheses.len() > 1;
    let ambiguous = all_tie
        || match chosen_mode {
            Some(k) => is_ambiguous(&modes, k),
            // Averaging the ties: ambiguous when they fall into more than one mode.
            None => is_ambiguous(&modes, 0),
        };
    // Report the strongest modes, and the chosen one even when it is weaker.
    let mode_count = modes.len();
    let mode_moments = modes
        .iter()
        .map(|m| (m.weight, m.pose, m.covariance))
        .collect();
    let mut reported: Vec<LikelihoodMode> = vec![];
    let mut chosen_reported = None;
    for (k, m) in modes.into_iter().enumerate() {
        if k < REPORTED_MODES || Some(k) == chosen_mode {
            if Some(k) == chosen_mode {
                chosen_reported = Some(reported.len());
            }
            reported.push(m);
        }
    }
    Some(Estimate {
        pose,
        estimator,
        max_log_likelihood: max,
        ties: tied.len(),
        tie_spread_m,
        tie_spread_rad,
        mode_count,
        mode_moments,
        chosen_mode: chosen_reported,
        covariance: covariance.plus(&options.sampling_floor),
        ambiguous,
        modes: reported,
    })
}

/// The best hypothesis, the maximum log-likelihood, and the hypotheses tied at it with their
/// mean and spread.
struct Ties {
    best: usize,
    max: f64,
    tied: Vec<usize>,
    tied_poses: Vec<Pose2>,
    tie_mean: Pose2,
    tie_spread_m: f64,
    tie_spread_rad: f64,
}

fn ties(log_likelihood: &[f64], hypotheses: &[Pose2f]) -> Ties {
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
    Ties {
        best,
        max,
        tied,
        tied_poses,
        tie_mean,
        tie_spread_m,
        tie_spread_rad,
    }
}

/// The modes among the best candidates: of the rescored ones with their weights, of the
/// best hypotheses by their log-likelihood, or by `options.mode_log_weight` when given.
fn estimate_modes(
    hypotheses: &[Pose2f],
    log_likelihood: &[f64],
    max: f64,
    rescored: Option<&Rescored>,
    options: &EstimateOptions,
) -> Vec<LikelihoodMode> {
    let candidates = best_candidates(log_likelihood, CANDIDATES);
    match (rescored, options.mode_log_weight) {
        (Some(r), _) => {
            // The modes of the rescored candidates, with their weights.
            let mut order: Vec<usize> = (0..r.candidates.len()).collect();
            let by = |a: &usize, b: &usize| {
                r.log_likelihood[*b]
                    .total_cmp(&r.log_likelihood[*a])
                    .then_with(|| tie_rank(r.candidates[*a]).cmp(&tie_rank(r.candidates[*b])))
            };
            order.sort_unstable_by(by);
            order.truncate(CANDIDATES);
            let top = order.first().map_or(0.0, |&k| r.log_likelihood[k]);
            cluster_weighted(
                hypotheses,
                log_likelihood,
                order
                    .iter()
                    .map(|&k| (r.candidates[k], (r.log_likelihood[k] - top).exp())),
            )
        }
        (None, None) => cluster_modes(hypotheses, log_likelihood, &candidates, max),
        (None, Some(w)) => {
            let logw: Vec<f64> = candidates.iter().map(|&i| w(i)).collect();
            let top = logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            cluster_weighted(
                hypotheses,
                log_likelihood,
                candidates
                    .iter()
                    .zip(&logw)
                    .map(|(&i, &lw)| (i, (lw - top).exp())),
            )
        }
    }
}

/// An optimum that refinement reached on the continuous pose: the reported modes whose
/// refinements reached it, and its log mass (see [`Estimate::reweigh_modes`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RefinedOptimum {
    /// Indices into [`Estimate::modes`].
    pub modes: Vec<usize>,
    /// The log of the likelihood's mass about the optimum, e.g. by Laplace's approximation
    /// ℓ* + ½ ln det Σ* (ℓ*: the log-likelihood at the refined pose, Σ*: the inverse of its
    /// information). Only differences between optima matter.
    pub log_mass: f64,
}

impl Estimate {
    /// Add `basins` (modes found elsewhere, [`crate::mcl::basins`]) as competitors of the
    /// answer: each one farther than a mode's radius from every mode joins the modes with
    /// no share of its own (its share comes from its refined optimum's mass,
    /// [`Estimate::reweigh_modes`]). Returns how many joined.
    pub fn add_competitors(&mut self, basins: Vec<LikelihoodMode>) -> usize {
        let mut added = 0;
        for mut b in basins {
            let known = self.modes.iter().any(|m| {
                crate::mcl::modes::within_mode_radius(&m.pose, &b.best)
                    || crate::mcl::modes::within_mode_radius(&m.best, &b.best)
            });
            if known {
                continue;
            }
            b.weight = 0.0;
            self.mode_moments.push((0.0, b.pose, b.covariance));
            self.modes.push(b);
            self.mode_count += 1;
            added += 1;
        }
        added
    }

    /// Re-weigh the modes that refinement polished by the masses of the optima they reached.
    ///
    /// A mode's sampled share sums the likelihood of the hypotheses that happened to fall in
    /// it; when the likelihood is far narrower than the sampling spacing (a scan: a few
    /// centimetres, against ~0.1 m between hypotheses), that sum says more about how close
    /// its best sample came to the peak than about the peak. Two twins of a symmetric hall
    /// that refine to the same log-likelihood can carry 97% and 3% of the sampled weight.
    /// The refined optima's Laplace masses replace it: the share the refined modes hold
    /// together is kept and split among their optima in proportion to their masses (within an
    /// optimum, in proportion to the sampled shares); the other modes keep theirs. The
    /// reported modes are then heaviest first again, `chosen_mode` following its mode.
    pub fn reweigh_modes(&mut self, optima: &[RefinedOptimum]) {
        let moment_of = |m: &LikelihoodMode| {
            self.mode_moments
                .iter()
                .position(|(_, centre, _)| *centre == m.pose)
        };
        let groups: Vec<(Vec<(usize, usize)>, f64)> = optima
            .iter()
            .map(|o| {
                let members = o
                    .modes
                    .iter()
                    .filter_map(|&k| Some((k, moment_of(self.modes.get(k)?)?)))
                    .collect();
                (members, o.log_mass)
            })
            .filter(|(members, lm): &(Vec<_>, f64)| !members.is_empty() && lm.is_finite())
            .collect();
        if groups.len() < 2 {
            return;
        }
        let share_of = |members: &[(usize, usize)]| -> f64 {
            members.iter().map(|&(_, j)| self.mode_moments[j].0).sum()
        };
        let held: f64 = groups.iter().map(|(m, _)| share_of(m)).sum();
        let top = groups
            .iter()
            .map(|(_, lm)| *lm)
            .fold(f64::NEG_INFINITY, f64::max);
        let total_mass: f64 = groups.iter().map(|(_, lm)| (lm - top).exp()).sum();
        let mut new_share: Vec<(usize, usize, f64)> = vec![];
        for (members, lm) in &groups {
            let group_share = held * (lm - top).exp() / total_mass;
            let sampled = share_of(members);
            for &(k, j) in members {
                let part = if sampled > 0.0 {
                    self.mode_moments[j].0 / sampled
                } else {
                    1.0 / members.len() as f64
                };
                new_share.push((k, j, group_share * part));
            }
        }
        for (k, j, w) in new_share {
            self.mode_moments[j].0 = w;
            self.modes[k].weight = w;
        }
        let chosen = self.chosen_mode.map(|k| self.modes[k].pose);
        self.modes.sort_by(|a, b| b.weight.total_cmp(&a.weight));
        self.mode_moments.sort_by(|a, b| b.0.total_cmp(&a.0));
        self.chosen_mode = chosen.and_then(|c| self.modes.iter().position(|m| m.pose == c));
    }
}

/// The mode holding hypothesis `i` (else the mode nearest `pose`).
fn mode_of(modes: &[LikelihoodMode], i: usize, pose: &Pose2) -> Option<usize> {
    modes
        .iter()
        .position(|m| m.member_indices.contains(&i))
        .or_else(|| nearest_mode(modes, pose))
}

/// The mode whose centre is nearest `pose`.
fn nearest_mode(modes: &[LikelihoodMode], pose: &Pose2) -> Option<usize> {
    (0..modes.len()).min_by(|&a, &b| {
        modes[a]
            .pose
            .distance_m(pose)
            .total_cmp(&modes[b].pose.distance_m(pose))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::wrap_angle;
    use crate::mcl::modes::is_ambiguous;

    fn p(x: f32, y: f32, theta: f32) -> Pose2f {
        Pose2f { x, y, theta }
    }

    #[test]
    fn ties_average_positions_and_headings() {
        let h = vec![p(0.0, 0.0, 3.1), p(2.0, 0.0, -3.1), p(9.0, 9.0, 0.0)];
        let ll = vec![1.0, 1.0, 0.5];
        let e = estimate(&h, &ll, &EstimateOptions::new(Estimator::Ties)).unwrap();
        assert_eq!(e.ties, 2);
        assert!((e.pose.x - 1.0).abs() < 1e-6 && e.pose.y.abs() < 1e-6);
        assert!(
            wrap_angle(e.pose.theta - std::f64::consts::PI).abs() < 1e-3,
            "{}",
            e.pose.theta
        );
        assert!((e.tie_spread_m - 1.0).abs() < 1e-6);
        let a = estimate(&h, &ll, &EstimateOptions::new(Estimator::Argmax)).unwrap();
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
        let e = estimate(&h, &ll, &EstimateOptions::new(Estimator::Cluster)).unwrap();
        assert!((e.pose.x - 1.095).abs() < 1e-3, "{:?}", e.pose);
        assert_eq!(e.modes.len(), 2);
        assert_eq!(e.modes[0].members, 20);
    }

    #[test]
    fn refined_optima_re_weigh_the_modes_they_polished() {
        // Three modes: the sampled weights favour the first (0.90) over its twin (0.06); a
        // third (0.04) was not refined.
        let mut h = vec![];
        let mut ll = vec![];
        for (x, theta, l, n) in [(1.0, 0.0, 0.0, 9), (5.0, 3.0, -2.0, 5), (9.0, 1.0, -2.5, 5)] {
            for k in 0..n {
                h.push(p(x + 0.01 * k as f32, 1.0, theta));
                ll.push(l);
            }
        }
        let mut e = estimate(&h, &ll, &EstimateOptions::new(Estimator::Argmax)).unwrap();
        assert_eq!(e.modes.len(), 3);
        let sampled: Vec<f64> = e.modes.iter().map(|m| m.weight).collect();
        assert!(sampled[0] > 0.85 && sampled[1] < 0.1, "{sampled:?}");
        let (first, twin, third) = (e.modes[0].pose, e.modes[1].pose, e.modes[2].pose);
        assert_eq!(e.chosen_mode, Some(0));
        // Refined, the twin's optimum is e times the first's.
        e.reweigh_modes(&[
            RefinedOptimum {
                modes: vec![0],
                log_mass: -10.0,
            },
            RefinedOptimum {
                modes: vec![1],
                log_mass: -9.0,
            },
        ]);
        let held = sampled[0] + sampled[1];
        let share = |pose: Pose2| e.modes.iter().find(|m| m.pose == pose).unwrap().weight;
        let e1 = std::f64::consts::E;
        assert!((share(twin) - held * e1 / (1.0 + e1)).abs() < 1e-12);
        assert!((share(first) - held / (1.0 + e1)).abs() < 1e-12);
        assert_eq!(share(third), sampled[2]);
        // Heaviest first again, the chosen mode followed, the moments agree.
        assert_eq!(e.modes[0].pose, twin);
        assert_eq!(e.chosen_mode.map(|k| e.modes[k].pose), Some(first));
        assert!(e.mode_moments.windows(2).all(|w| w[0].0 >= w[1].0));
        let total: f64 = e.mode_moments.iter().map(|m| m.0).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!(is_ambiguous(&e.modes, e.chosen_mode.unwrap()));
        // One optimum alone, or a non-finite mass, changes nothing.
        let before = e.clone();
        e.reweigh_modes(&[RefinedOptimum {
            modes: vec![0, 1],
            log_mass: 0.0,
        }]);
        e.reweigh_modes(&[
            RefinedOptimum {
                modes: vec![0],
                log_mass: f64::NAN,
            },
            RefinedOptimum {
                modes: vec![1],
                log_mass: 0.0,
            },
        ]);
        assert_eq!(e, before);
    }
}
