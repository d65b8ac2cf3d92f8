//! Scoring every hypothesis under the extent likelihood, in parallel: T(x) = D·S(x) + E(x) + C
//! ([`crate::likelihood::extent`]), with S(x) in the same pass over the rays when the extent
//! rays are the rig's ([`vision_and_extent_scores_until`]), or from S(x) already computed
//! ([`fused_vision_scores_until`]).

use super::scoring::consistency_scores_until;
use crate::geometry::Pose2f;
use crate::likelihood::extent::{
    ExtentObservation, extent_counter, fused_score, vision_and_extent_counter,
};
use crate::likelihood::vision::ObservationMasks;
use crate::limits::Cancel;
use crate::visibility::{RigRays, Visibility};
use rayon::prelude::*;

const PAR_CHUNK: usize = 4096;

/// S(x) and T(x) for every hypothesis: in one pass over the rays when the extent rays are
/// `rays` (the rig's), else S(x) then E(x). S is exactly
/// [`super::scoring::consistency_scores`]'. Cancelled like
/// [`super::scoring::consistency_scores_until`].
pub fn vision_and_extent_scores_until<V: Visibility + ?Sized>(
    vis: &V,
    rays: &RigRays,
    masks: &ObservationMasks,
    obs: &ExtentObservation,
    hypotheses: &[Pose2f],
    cancel: &Cancel,
) -> (Vec<u16>, Vec<u16>) {
    if obs.rays != *rays {
        let s = consistency_scores_until(vis, rays, masks, hypotheses, cancel);
        let t = fused_vision_scores_until(vis, obs, hypotheses, &s, cancel);
        return (s, t);
    }
    let counter = vision_and_extent_counter(vis, rays, masks, obs);
    let mut s = vec![0u16; hypotheses.len()];
    let mut t = vec![0u16; hypotheses.len()];
    s.par_chunks_mut(PAR_CHUNK)
        .zip(t.par_chunks_mut(PAR_CHUNK))
        .zip(hypotheses.par_chunks(PAR_CHUNK))
        .for_each_init(Vec::new, |extent, ((s, t), hyps)| {
            if cancel.is_cancelled() {
                return;
            }
            extent.resize(hyps.len(), 0);
            counter.count_and_sum_many(hyps, s, extent);
            for ((t, &s), &e) in t.iter_mut().zip(s.iter()).zip(extent.iter()) {
                *t = fused_score(s, e, obs);
            }
        });
    (s, t)
}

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
