//! Vision likelihood: the consistency score S(x) between what the VLM reported and what the
//! map predicts each camera sees, turned into a likelihood by a logistic function.

use crate::geometry::Pose2f;
use crate::map::{LabelId, LabelTable};
use crate::observation::ResolvedDetections;
use crate::visibility::{HitCode, MarkCounter, RigRays, Visibility};
use crate::{Error, Result};

/// α, the logistic slope of the vision likelihood (paper: 0.5).
pub const DEFAULT_ALPHA: f64 = 0.5;

/// Per-query lookup turning ray hits into label bitsets.
///
/// For camera i, `masks[i][f]` has bit j set when footprint f's label is the j-th label in L_i.
/// OR-ing the masks of a camera's rays gives L_i ∩ L̄_i(x) as a bitset, so |·| is a popcount.
/// Only observed labels get bits, hence the limit of 64 labels per camera, not per map.
#[derive(Clone, Debug)]
pub struct ObservationMasks {
    /// Camera-major: `masks[camera * (n_footprints + 1) + footprint]`.
    masks: Vec<u64>,
    n_footprints: usize,
}

pub const MAX_LABELS_PER_CAMERA: usize = 64;

impl ObservationMasks {
    pub fn new(observed: &ResolvedDetections, labels: &LabelTable) -> Result<ObservationMasks> {
        let n_footprints = labels.footprint_label.len();
        let masks: Vec<Vec<u64>> = observed
            .labels
            .iter()
            .enumerate()
            .map(|(cam, l_i)| {
                if l_i.len() > MAX_LABELS_PER_CAMERA {
                    return Err(Error::invalid(format!(
                        "camera {cam} reports {} distinct map labels; at most {MAX_LABELS_PER_CAMERA} are supported",
                        l_i.len()
                    )));
                }
                // One extra zero entry: every non-footprint hit code maps onto it.
                let mut m = vec![0u64; n_footprints + 1];
                for (f, label) in labels.footprint_label.iter().enumerate() {
                    if let Some(j) = l_i.iter().position(|l| l == label) {
                        m[f] = 1u64 << j;
                    }
                }
                Ok(m)
            })
            .collect::<Result<_>>()?;
        Ok(ObservationMasks {
            masks: masks.concat(),
            n_footprints,
        })
    }
}

impl ObservationMasks {
    /// The masks, camera-major, and their stride (footprints + 1), for counters that
    /// score S(x) together with another term ([`super::extent`]).
    pub fn marks(&self) -> (&[u64], usize) {
        (&self.masks, self.n_footprints + 1)
    }
}

/// S(x) = Σ_i |L_i ∩ L̄_i(x)|, the consistency score of pose x.
#[inline]
pub fn consistency_score<V: Visibility + ?Sized>(
    vis: &V,
    rays: &RigRays,
    masks: &ObservationMasks,
    pose: Pose2f,
    scratch: &mut Vec<HitCode>,
) -> u32 {
    vis.count_marked(rays, pose, &masks.masks, masks.n_footprints + 1, scratch)
}

/// S(x) for the many poses of one query: `count_many(poses, out)` gives exactly
/// [`consistency_score`] of each pose, through the implementation's fastest path.
pub fn consistency_counter<'a, V: Visibility + ?Sized>(
    vis: &'a V,
    rays: &'a RigRays,
    masks: &'a ObservationMasks,
) -> Box<dyn MarkCounter + 'a> {
    vis.mark_counter(rays, &masks.masks, masks.n_footprints + 1)
}

/// The same score from label sets, for reporting and tests: Σ_i |L_i ∩ L̄_i|.
pub fn consistency_score_of_sets(observed: &[Vec<LabelId>], simulated: &[Vec<LabelId>]) -> u32 {
    observed
        .iter()
        .zip(simulated)
        .map(|(l, s)| l.iter().filter(|x| s.contains(x)).count() as u32)
        .sum()
}

/// log p(Z|x) = log σ(α(S(x) − μ_S)), computed without overflow for large |α(S − μ)|.
#[inline]
pub fn vision_log_likelihood(score: f64, mean_score: f64, alpha: f64) -> f64 {
    log_sigmoid(alpha * (score - mean_score))
}

/// log σ(z) = −log(1 + e^(−z)), stable for every z.
#[inline]
pub fn log_sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        -(-z).exp().ln_1p()
    } else {
        z - z.exp().ln_1p()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sigmoid_is_stable_and_correct() {
        for z in [-50.0f64, -1.0, 0.0, 2.0, 700.0] {
            let direct = (1.0 / (1.0 + (-z).exp())).ln();
            assert!((log_sigmoid(z) - direct).abs() < 1e-12, "{z}");
        }
        assert!(log_sigmoid(-1000.0).is_finite());
        assert_eq!(vision_log_likelihood(3.0, 3.0, 0.5), (0.5f64).ln());
    }

    #[test]
    fn set_score_counts_each_camera() {
        let l = |v: &[u16]| v.iter().map(|&i| LabelId(i)).collect::<Vec<_>>();
        let observed = vec![l(&[0, 1]), l(&[]), l(&[2])];
        let simulated = vec![l(&[1, 3]), l(&[0]), l(&[2, 0])];
        assert_eq!(consistency_score_of_sets(&observed, &simulated), 2);
    }
}
