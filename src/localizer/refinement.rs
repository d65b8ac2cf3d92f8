//! The refinement step of a query: refine the global estimate and the best few other modes
//! on the continuous pose ([`crate::mcl::refine`]) with the vision term held at its value,
//! and keep the best.

use crate::geometry::{Pose2, Pose2f};
use crate::likelihood::Mode;
use crate::likelihood::fusion::fused_log_likelihood;
use crate::likelihood::scan::{ContinuousScan, LikelihoodField};
use crate::mcl::covariance::Covariance;
use crate::mcl::estimate::Estimate;
use crate::mcl::refine::{RefineParams, Refined, refine};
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
    /// Beams the refinement used.
    pub beams: usize,
}

/// What the refinement needs of the query.
pub(crate) struct RefineInputs<'a> {
    pub mode: Mode,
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

/// Refine `est` and the best members of the next strongest modes; the winner maximises the
/// query's objective with the refined scan term (vision: its value at the start).
pub(crate) fn refine_estimate(inputs: &RefineInputs, est: &Estimate) -> Option<Refinement> {
    if inputs.scan.beams() == 0 {
        return None;
    }
    let mut starts: Vec<Pose2> = vec![est.pose];
    for (k, m) in est.modes.iter().enumerate() {
        if starts.len() >= inputs.params.starts.max(1) {
            break;
        }
        if Some(k) == est.chosen_mode {
            continue;
        }
        if starts.iter().all(|s| s.distance_m(&m.best) > 1e-9) {
            starts.push(m.best);
        }
    }
    let refined: Vec<(Refined, f64)> = starts
        .iter()
        .map(|&start| {
            let s0 = inputs.score_at.map(|f| f(start.into()));
            let r = refine(inputs.field, inputs.scan, start, inputs.params, |p| match (
                inputs.score_at,
                s0,
            ) {
                (Some(f), Some(s0)) => f((*p).into()) >= s0,
                _ => true,
            });
            let objective = match (inputs.mode, s0) {
                (Mode::Fused, Some(s0)) => {
                    fused_log_likelihood((inputs.vision_of)(s0), r.log_likelihood, inputs.lambda)
                }
                _ => r.log_likelihood,
            };
            (r, objective)
        })
        .collect();
    let chosen = (0..refined.len())
        .max_by(|&a, &b| refined[a].1.total_cmp(&refined[b].1).then(b.cmp(&a)))
        .expect("at least the global estimate");
    // A weak prior keeps a direction the scan cannot see (a long corridor) at the
    // refinement's reach rather than infinite; the scan's own information dominates
    // wherever it constrains the pose.
    let reach = inputs.params.max_shift_m;
    let prior = Covariance::diagonal(reach * reach, reach * reach, 1.0);
    let winner = &refined[chosen].0;
    let covariance = winner
        .covariance_with_hold(inputs.field, inputs.scan, inputs.params, &prior)
        .unwrap_or(prior)
        .plus(&inputs.floor);
    Some(Refinement {
        pose: winner.pose,
        covariance,
        chosen,
        starts: refined.into_iter().map(|(r, _)| r).collect(),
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

/// The mode of the refined answer and whether it is ambiguous: the modes whose refinements
/// reached the winner's optimum count as one mode, with their shares summed.
pub(crate) fn answer_mode(est: &Estimate, r: &Refinement, all_tie: bool) -> AnswerMode {
    let mode_of_start = |k: usize| -> Option<usize> {
        if k == 0 {
            est.chosen_mode
        } else {
            est.modes.iter().position(|m| m.best == r.starts[k].start)
        }
    };
    let chosen = mode_of_start(r.chosen);
    let winner = r.starts[r.chosen].pose;
    let mut merged: Vec<usize> = (0..r.starts.len())
        .filter(|&k| {
            let p = r.starts[k].pose;
            p.distance_m(&winner) <= SAME_OPTIMUM_M
                && crate::geometry::wrap_angle(p.theta - winner.theta).abs() <= SAME_OPTIMUM_RAD
        })
        .filter_map(mode_of_start)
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
