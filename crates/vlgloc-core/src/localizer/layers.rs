//! [`Layers`]: the evidence behind an estimate for recordings: each likelihood term's
//! heatmap and the best hypotheses.

use crate::geometry::{Aabb, Pose2};
use crate::likelihood::Objective;
use crate::mcl::heatmap::Heatmap;
use crate::mcl::scoring::HypothesisScores;
use rayon::prelude::*;

/// How many of the best hypotheses [`Layers`] keeps.
pub const LAYER_PARTICLES: usize = 2000;
/// Heatmap cell of [`Layers`], metres: coarse enough to stay small in a recording.
pub const LAYER_HEATMAP_CELL_M: f64 = 0.1;

/// The evidence behind an estimate, for display: each likelihood term's heatmap and the best
/// hypotheses under the query's mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Layers {
    /// log p(Z|x), log p(Z_s|x) and the fused log-likelihood, whichever the mode computed,
    /// each maximised over θ.
    pub heatmaps: Vec<(Objective, Heatmap)>,
    /// At most [`LAYER_PARTICLES`] hypotheses with their log-likelihood, best first.
    pub top_hypotheses: Vec<(Pose2, f64)>,
}

pub(crate) fn build_layers(
    terms: &HypothesisScores,
    objective: Objective,
    hypotheses: &[crate::geometry::Pose2f],
    ll: &[f64],
    bounds: Aabb,
    max_cells: usize,
) -> Layers {
    // Coarser on maps so large that the usual cell would exceed the heatmap cap.
    let cell = LAYER_HEATMAP_CELL_M.max(Heatmap::smallest_cell(bounds, max_cells));
    let heatmaps = [Objective::Vision, Objective::Scan, Objective::Fused]
        .into_par_iter()
        .filter(|m| match m {
            Objective::Vision => terms.scores.is_some(),
            Objective::Scan => terms.scan.is_some(),
            Objective::Fused => terms.scores.is_some() && terms.scan.is_some(),
        })
        .map(|m| {
            let heatmap = match (m, terms.scores) {
                _ if m == objective => Heatmap::max_over_theta(hypotheses, ll, bounds, cell),
                // log σ(α(S − μ_S)) is increasing in S: maximise S, then map the cells.
                (Objective::Vision, Some(scores)) if terms.alpha > 0.0 => {
                    let s: Vec<f64> = scores.iter().map(|&v| v as f64).collect();
                    let mut h = Heatmap::max_over_theta(hypotheses, &s, bounds, cell);
                    for v in h.values.iter_mut().filter(|v| v.is_finite()) {
                        *v = crate::likelihood::vision::vision_log_likelihood(
                            *v,
                            terms.mean_score,
                            terms.alpha,
                        );
                    }
                    h
                }
                _ => {
                    let term = terms.all(m, hypotheses.len());
                    Heatmap::max_over_theta(hypotheses, &term, bounds, cell)
                }
            };
            (m, heatmap)
        })
        .collect();
    // The best k: per chunk in parallel, then among the chunks' best.
    let best_first = |a: &usize, b: &usize| ll[*b].total_cmp(&ll[*a]);
    let k = LAYER_PARTICLES;
    let top_k = |mut v: Vec<usize>| {
        if v.len() > k {
            v.select_nth_unstable_by(k, best_first);
            v.truncate(k);
        }
        v
    };
    let chunk = (1 << 16).max(k);
    let candidates: Vec<usize> = (0..hypotheses.len().div_ceil(chunk))
        .into_par_iter()
        .flat_map_iter(|c| top_k((c * chunk..((c + 1) * chunk).min(hypotheses.len())).collect()))
        .collect();
    let mut order = top_k(candidates);
    order.sort_unstable_by(best_first);
    Layers {
        heatmaps,
        top_hypotheses: order
            .into_iter()
            .map(|i| (Pose2::from(hypotheses[i]), ll[i]))
            .collect(),
    }
}
