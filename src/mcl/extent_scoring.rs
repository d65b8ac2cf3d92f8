//! Scoring every hypothesis under the extent likelihood, in parallel: T(x) = D·S(x) + E(x) + C
//! ([`crate::likelihood::extent`]) from the paper's S(x) already computed.

use crate::geometry::Pose2f;
use crate::likelihood::extent::{ExtentObservation, extent_counter, fused_score};
use crate::limits::Cancel;
use crate::visibility::Visibility;
use rayon::prelude::*;

const PAR_CHUNK: usize = 4096;

/// T(x) for every hypothesis, given S(x) (`scores`, one per hypothesis). Remaining chunks are
/// skipped once `cancel` is cancelled (their values stay 0); the caller checks `cancel`
/// before using the result.
pub fn fused_vision_scores_until<V: Visibility + ?Sized>(
    vis: &V,
    obs: &ExtentObservation,
    hypotheses: &[Pose2f],
    scores: &[u16],
    cancel: &Cancel,
) -> Vec<u16> {
    let counter = extent_counter(vis, obs);
    let mut out = vec![0u16; hypotheses.len()];
    out.par_chunks_mut(PAR_CHUNK)
        .zip(hypotheses.par_chunks(PAR_CHUNK))
        .zip(scores.par_chunks(PAR_CHUNK))
        .for_each_init(Vec::new, |extent, ((out, hyps), s)| {
            if cancel.is_cancelled() {
                return;
            }
            extent.resize(hyps.len(), 0);
            counter.sum_many(hyps, extent);
            for ((o, &s), &e) in out.iter_mut().zip(s).zip(extent.iter()) {
                *o = fused_score(s, e, obs);
            }
        });
    out
}

/// [`fused_vision_scores_until`] without cancellation.
pub fn fused_vision_scores<V: Visibility + ?Sized>(
    vis: &V,
    obs: &ExtentObservation,
    hypotheses: &[Pose2f],
    scores: &[u16],
) -> Vec<u16> {
    fused_vision_scores_until(vis, obs, hypotheses, scores, &Cancel::never())
}
