//! Scoring every hypothesis under the vision, scan or fused likelihood, in parallel.

use crate::geometry::Pose2f;
use crate::likelihood::Objective;
use crate::likelihood::fusion::fused_log_likelihood;
use crate::likelihood::scan::{PreparedScan, scan_log_likelihood};
use crate::likelihood::vision::{ObservationMasks, consistency_counter, vision_log_likelihood};
use crate::limits::Cancel;
use crate::visibility::{RigRays, Visibility};
use rayon::prelude::*;

const PAR_CHUNK: usize = 4096;

/// S(x) for every hypothesis.
pub fn consistency_scores<V: Visibility + ?Sized>(
    vis: &V,
    rays: &RigRays,
    masks: &ObservationMasks,
    hypotheses: &[Pose2f],
) -> Vec<u16> {
    consistency_scores_until(vis, rays, masks, hypotheses, &Cancel::never())
}

/// [`consistency_scores`], skipping the remaining chunks once `cancel` is cancelled (their
/// scores stay 0); the caller checks `cancel` before using the result.
pub fn consistency_scores_until<V: Visibility + ?Sized>(
    vis: &V,
    rays: &RigRays,
    masks: &ObservationMasks,
    hypotheses: &[Pose2f],
    cancel: &Cancel,
) -> Vec<u16> {
    let counter = consistency_counter(vis, rays, masks);
    let mut out = vec![0u16; hypotheses.len()];
    out.par_chunks_mut(PAR_CHUNK)
        .zip(hypotheses.par_chunks(PAR_CHUNK))
        .for_each(|(out, hyps)| {
            if !cancel.is_cancelled() {
                counter.count_many(hyps, out)
            }
        });
    out
}

/// μ_S, the mean score over the hypotheses of this query.
pub fn mean_score(scores: &[u16]) -> f64 {
    if scores.is_empty() {
        return 0.0;
    }
    scores.par_iter().map(|&s| s as u64).sum::<u64>() as f64 / scores.len() as f64
}

/// log σ(α(S − μ_S)) for every S from 0 to the largest of `scores`, indexed by S. It takes
/// one value per distinct S (a few dozen): tabulated once, it spares evaluating exp and log
/// for each of a million hypotheses or particles, with the same values.
pub fn vision_log_likelihood_by_score(scores: &[u16], mean_score: f64, alpha: f64) -> Vec<f64> {
    let max = scores.par_iter().copied().max().unwrap_or(0);
    (0..=max)
        .map(|v| vision_log_likelihood(v as f64, mean_score, alpha))
        .collect()
}

/// log p(Z_s|x) for every hypothesis.
pub fn scan_log_likelihoods(scan: &PreparedScan, hypotheses: &[Pose2f]) -> Vec<f32> {
    scan_log_likelihoods_until(scan, hypotheses, &Cancel::never())
}

/// [`scan_log_likelihoods`], cancelled like [`consistency_scores_until`].
pub fn scan_log_likelihoods_until(
    scan: &PreparedScan,
    hypotheses: &[Pose2f],
    cancel: &Cancel,
) -> Vec<f32> {
    let mut out = vec![0f32; hypotheses.len()];
    out.par_chunks_mut(PAR_CHUNK)
        .zip(hypotheses.par_chunks(PAR_CHUNK))
        .for_each(|(out, hyps)| {
            if cancel.is_cancelled() {
                return;
            }
            for (o, h) in out.iter_mut().zip(hyps) {
                *o = scan_log_likelihood(scan, *h);
            }
        });
    out
}

/// Per-hypothesis terms of one query, from which every mode's log-likelihood follows.
pub struct HypothesisScores<'a> {
    pub scores: Option<&'a [u16]>,
    pub mean_score: f64,
    pub alpha: f64,
    pub scan: Option<&'a [f32]>,
    pub lambda: f64,
}

impl HypothesisScores<'_> {
    /// log-likelihood of hypothesis `i` under `mode` (its inputs must be present).
    #[inline]
    pub fn log_likelihood(&self, objective: Objective, i: usize) -> f64 {
        self.combine(objective, i, |s| {
            vision_log_likelihood(s as f64, self.mean_score, self.alpha)
        })
    }

    /// Every hypothesis' log-likelihood under `mode`, exactly [`Self::log_likelihood`] of each.
    pub fn all(&self, objective: Objective, n: usize) -> Vec<f64> {
        let vision: Vec<f64> = match self.scores {
            Some(s) if objective != Objective::Scan => {
                vision_log_likelihood_by_score(s, self.mean_score, self.alpha)
            }
            _ => vec![],
        };
        (0..n)
            .into_par_iter()
            .map(|i| self.combine(objective, i, |s| vision[s as usize]))
            .collect()
    }

    #[inline]
    fn combine(&self, objective: Objective, i: usize, vision_of: impl Fn(u16) -> f64) -> f64 {
        let vision = || vision_of(self.scores.expect("vision scores")[i]);
        let scan = || self.scan.expect("scan likelihoods")[i] as f64;
        match objective {
            Objective::Vision => vision(),
            Objective::Scan => scan(),
            Objective::Fused => fused_log_likelihood(vision(), scan(), self.lambda),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tabulated_log_likelihoods_equal_direct_ones() {
        let scores: Vec<u16> = (0..1000).map(|i| (i * 7 % 23) as u16).collect();
        let scan: Vec<f32> = (0..1000).map(|i| -(i as f32) * 0.37).collect();
        let terms = HypothesisScores {
            scores: Some(&scores),
            mean_score: mean_score(&scores),
            alpha: 0.5,
            scan: Some(&scan),
            lambda: 1500.0,
        };
        for objective in [Objective::Vision, Objective::Scan, Objective::Fused] {
            let all = terms.all(objective, scores.len());
            for (i, v) in all.iter().enumerate() {
                assert_eq!(
                    v.to_bits(),
                    terms.log_likelihood(objective, i).to_bits(),
                    "{objective} {i}"
                );
            }
        }
    }
}
