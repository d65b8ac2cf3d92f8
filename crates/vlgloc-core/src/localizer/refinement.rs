//! The refinement step of a query: refine the global estimate and the best few other modes
//! on the continuous pose ([`crate::mcl::refine`]) with the vision term held at its value,
//! and keep the best.

use crate::geometry::{Pose2, Pose2f};
use crate::likelihood::Objective;
use crate::likelihood::fusion::fused_log_likelihood;
use crate::likelihood::scan::{ContinuousScan, LikelihoodField};
use crate::mcl::basins::beam_temper;
use crate::mcl::covariance::Covariance;
use crate::mcl::estimate::{Estimate, RefinedOptimum};
use crate::mcl::refine::{RefineParams, Refined, refine};
use rayon::prelude::*;
use serde::Serialize;

/// The refined answer of a query.
#[derive(Clone, Debug, Serialize)]
pub struct Refinement {
    /// The refined pose (the answer).
    pub pose: Pose2,
    /// Its covariance: the inverse of the scan's information at the refined pose (with a
    /// weak prior at the refinement's reach), plus the inputs' floor, plus b·bᵀ when the
    /// vision term held the refinement back (b: the way on to the scan's own optimum).
    pub covariance: Covariance,
    /// Which start won (an index into `starts`; 0 is the global estimate).
    pub chosen: usize,
    /// Every start refined: the global estimate first, then the best member of each of the
    /// next strongest modes.
    pub starts: Vec<Refined>,
    /// Each start's log mass by Laplace's approximation, ℓ* + ½ ln det Σ* (ℓ*: the query's
    /// log-likelihood at the refined pose, log p_v + τ·log p_s when fused, the scan counted
    /// over [`INDEPENDENT_BEAMS`](crate::mcl::basins::INDEPENDENT_BEAMS) beams, τ = 30/n; Σ*: the inverse of the tempered
    /// information τ·H plus the weak prior's, [`Refined::laplace_log_mass`]): what the
    /// modes' shares become
    /// ([`crate::mcl::estimate::Estimate::reweigh_modes`]).
    pub log_masses: Vec<f64>,
    /// Beams the refinement used.
    pub beams: usize,
}

/// What the refinement needs of the query.
pub(crate) struct RefineInputs<'a> {
    pub objective: Objective,
    pub field: &'a LikelihoodField,
    pub scan: &'a ContinuousScan,
    pub params: &'a RefineParams,
    /// S at a pose (vision and fused modes), and log σ(α(S − μ_S)).
    pub score_at: Option<&'a (dyn Fn(Pose2f) -> u32 + Sync)>,
    pub vision_of: &'a (dyn Fn(u32) -> f64 + Sync),
    pub lambda: f64,
    /// Added to the refined covariance (what the model cannot know about itself).
    pub floor: Covariance,
}

/// Refine `est` and the best members of the next strongest modes, and of every one of the
/// last `competitors` modes (the basins a search added after the sampled ones); the winner
/// maximises the query's objective with the refined scan term (vision: its value at the
/// start).
pub(crate) fn refine_estimate(
    inputs: &RefineInputs,
    est: &Estimate,
    competitors: usize,
) -> Option<Refinement> {
    if inputs.scan.beams() == 0 {
        return None;
    }
    let sampled = est.modes.len().saturating_sub(competitors);
    let mut starts: Vec<Pose2> = vec![est.pose];
    for (k, m) in est.modes.iter().enumerate() {
        if k < sampled && starts.len() >= inputs.params.starts.max(1) {
            continue;
        }
        if Some(k) == est.chosen_mode {
            continue;
        }
        if starts.iter().all(|s| s.distance_m(&m.best) > 1e-9) {
            starts.push(m.best);
        }
    }
    // A weak prior keeps a direction the scan cannot see (a long corridor) at the
    // refinement's reach rather than infinite; the scan's own information dominates
    // wherever it constrains the pose.
    let reach = inputs.params.max_shift_m;
    let prior = Covariance::diagonal(reach * reach, reach * reach, 1.0);
    let beam_temper = beam_temper(inputs.scan.beams());
    let refined: Vec<(Refined, f64, f64)> = starts
        .par_iter()
        .map(|&start| {
            let s0 = inputs.score_at.map(|f| f(start.into()));
            let r = refine(inputs.field, inputs.scan, start, inputs.params, |p| match (
                inputs.score_at,
                s0,
            ) {
                (Some(f), Some(s0)) => f((*p).into()) >= s0,
                _ => true,
            });
            let vision = match (inputs.objective, s0) {
                (Objective::Fused, Some(s0)) => Some((inputs.vision_of)(s0)),
                _ => None,
            };
            let objective = vision.map_or(r.log_likelihood, |v| {
                fused_log_likelihood(v, r.log_likelihood, inputs.lambda)
            });
            let log_mass = vision.unwrap_or(0.0) + r.laplace_log_mass(&prior, beam_temper);
            (r, objective, log_mass)
        })
        .collect();
    let chosen = (0..refined.len())
        .max_by(|&a, &b| refined[a].1.total_cmp(&refined[b].1).then(b.cmp(&a)))
        .expect("at least the global estimate");
    let winner = &refined[chosen].0;
    let covariance = winner
        .covariance_with_hold(inputs.field, inputs.scan, inputs.params, &prior)
        .unwrap_or(prior)
        .plus(&inputs.floor);
    Some(Refinement {
        pose: winner.pose,
        covariance,
        chosen,
        log_masses: refined.iter().map(|(_, _, m)| *m).collect(),
        starts: refined.into_iter().map(|(r, _, _)| r).collect(),
        beams: inputs.scan.beams(),
    })
}

/// Refined poses this close are the same optimum (their modes are one).
const SAME_OPTIMUM_M: f64 = 0.1;
const SAME_OPTIMUM_RAD: f64 = 0.05;

/// The mode a refined answer lies in.
pub(crate) struct AnswerMode {
    /// An index into the estimate's modes.
    pub chosen: Option<usize>,
    pub ambiguous: bool,
    /// The modes whose refinements reached the winner's optimum (the chosen one among them).
    pub same_optimum: Vec<usize>,
}

/// The reported mode start `k` of `r` began in: the global estimate's for start 0, else the
/// mode whose best member it is.
fn mode_of_start(est: &Estimate, r: &Refinement, k: usize) -> Option<usize> {
    if k == 0 {
        est.chosen_mode
    } else {
        est.modes.iter().position(|m| m.best == r.starts[k].start)
    }
}

/// Whether starts `a` and `b` of `r` refined to the same optimum.
fn same_optimum(r: &Refinement, a: usize, b: usize) -> bool {
    let (p, q) = (r.starts[a].pose, r.starts[b].pose);
    p.distance_m(&q) <= SAME_OPTIMUM_M
        && crate::geometry::wrap_angle(p.theta - q.theta).abs() <= SAME_OPTIMUM_RAD
}

/// The distinct optima the starts of `r` reached, each with the modes that reached it and
/// the largest of their log masses: what [`Estimate::reweigh_modes`] weighs the modes by.
pub(crate) fn refined_optima(est: &Estimate, r: &Refinement) -> Vec<RefinedOptimum> {
    let mut optima: Vec<(usize, RefinedOptimum)> = vec![];
    for k in 0..r.starts.len() {
        let Some(mode) = mode_of_start(est, r, k) else {
            continue;
        };
        match optima
            .iter_mut()
            .find(|(first, _)| same_optimum(r, *first, k))
        {
            Some((_, o)) => {
                if !o.modes.contains(&mode) {
                    o.modes.push(mode);
                }
                o.log_mass = o.log_mass.max(r.log_masses[k]);
            }
            None => optima.push((
                k,
                RefinedOptimum {
                    modes: vec![mode],
                    log_mass: r.log_masses[k],
                },
            )),
        }
    }
    optima.into_iter().map(|(_, o)| o).collect()
}

/// The mode of the refined answer and whether it is ambiguous: the modes whose refinements
/// reached the winner's optimum count as one mode, with their shares summed.
pub(crate) fn answer_mode(est: &Estimate, r: &Refinement, all_tie: bool) -> AnswerMode {
    let chosen = mode_of_start(est, r, r.chosen);
    let mut merged: Vec<usize> = (0..r.starts.len())
        .filter(|&k| same_optimum(r, k, r.chosen))
        .filter_map(|k| mode_of_start(est, r, k))
        .collect();
    merged.sort_unstable();
    merged.dedup();
    let share: f64 = merged.iter().map(|&k| est.modes[k].weight).sum();
    let ambiguous = if est.chosen_mode.is_none() {
        est.ambiguous
    } else {
        all_tie || 1.0 - share >= crate::mcl::modes::AMBIGUOUS_SHARE
    };
    AnswerMode {
        chosen,
        ambiguous,
        same_optimum: merged,
    }
}
