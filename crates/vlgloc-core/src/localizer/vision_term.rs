//! The vision term of one observation, chosen once and used by the global query
//! ([`super::localize()`]), the tracker ([`super::tracker`]) and, through the query, the
//! advisor: the paper's S(x) = Σ_i |L_i ∩ L̄_i(x)| with slope α, or, when the detections carry
//! extents the options allow, T(x) = D·S + E + C with slope α/D
//! ([`crate::likelihood::extent`]). Its mean μ is the caller's: over every hypothesis in a
//! query, over a reference sample in a tracking session.

use super::PreparedMap;
use super::query::VisibilityBackend;
use crate::Result;
use crate::geometry::Pose2f;
use crate::likelihood::extent::{
    ExtentObservation, ExtentParams, extent_score, fused_alpha, fused_score,
};
use crate::likelihood::vision::{ObservationMasks, consistency_score, vision_log_likelihood};
use crate::limits::Cancel;
use crate::map::LabelTable;
use crate::mcl::extent_scoring::vision_and_extent_scores_until;
use crate::mcl::scoring::consistency_scores_until;
use crate::observation::ResolvedDetections;
use crate::visibility::{RigRays, Visibility};
use rayon::prelude::*;

/// p(Z_v|x) up to its mean: what is scored (S or T) and the sigmoid's slope.
pub struct VisionTerm<'a> {
    vis: &'a dyn Visibility,
    rays: &'a RigRays,
    masks: ObservationMasks,
    extent: Option<ExtentObservation>,
    /// α for S; α/D for T.
    alpha: f64,
}

impl<'a> VisionTerm<'a> {
    /// The term of `resolved` on `prepared`: refuses what no pose could be scored with (a
    /// camera reporting more map labels than the masks hold, extents on a one-ray camera,
    /// T beyond its 16 bits), before anything is computed.
    pub fn new(
        prepared: &'a PreparedMap,
        backend: VisibilityBackend,
        resolved: &ResolvedDetections,
        labels: &LabelTable,
        alpha: f64,
        extent: &ExtentParams,
    ) -> Result<VisionTerm<'a>> {
        let masks = ObservationMasks::new(resolved, labels)?;
        let extent = ExtentObservation::new(resolved, labels, &prepared.rays, extent)?;
        if let Some(obs) = &extent {
            // S is at most the number of labels reported.
            obs.check_range(resolved.labels.iter().map(Vec::len).sum::<usize>() as u32)?;
        }
        Ok(VisionTerm {
            vis: prepared.visibility(backend),
            rays: &prepared.rays,
            alpha: extent.as_ref().map_or(alpha, |obs| fused_alpha(alpha, obs)),
            masks,
            extent,
        })
    }

    /// The sigmoid's slope: α, or α/D with extents.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The extents in use, if any (then the score is T).
    pub fn extent(&self) -> Option<&ExtentObservation> {
        self.extent.as_ref()
    }

    /// The extents in use, given up (for [`super::extents::outcome`]).
    pub fn into_extent(self) -> Option<ExtentObservation> {
        self.extent
    }

    /// S per pose and, with extents, T (`None`: S is the score). With extents, S and E are
    /// scored in one pass over the rays where they share them. Stops early when `cancel`
    /// fires (the values are then incomplete; the caller checks it).
    pub fn label_and_scores_until(
        &self,
        poses: &[Pose2f],
        cancel: &Cancel,
    ) -> (Vec<u16>, Option<Vec<u16>>) {
        match &self.extent {
            None => (
                consistency_scores_until(self.vis, self.rays, &self.masks, poses, cancel),
                None,
            ),
            Some(obs) => {
                let (s, t) = vision_and_extent_scores_until(
                    self.vis,
                    self.rays,
                    &self.masks,
                    obs,
                    poses,
                    cancel,
                );
                (s, Some(t))
            }
        }
    }

    /// The score per pose: S, or T with extents.
    pub fn scores(&self, poses: &[Pose2f]) -> Vec<u16> {
        let (s, t) = self.label_and_scores_until(poses, &Cancel::never());
        t.unwrap_or(s)
    }

    /// The score at one pose (what the refinement holds fixed): S, or T with extents.
    pub fn score_at(&self, pose: Pose2f) -> u32 {
        let s = consistency_score(self.vis, self.rays, &self.masks, pose, &mut Vec::new());
        match &self.extent {
            None => s,
            Some(obs) => {
                let e = extent_score(self.vis, obs, pose, &mut Vec::new());
                fused_score(s.min(u16::MAX as u32) as u16, e, obs) as u32
            }
        }
    }

    /// E + C = T − D·S per pose (zeros without extents).
    pub fn extent_scores(&self, poses: &[Pose2f]) -> Vec<f64> {
        let Some(obs) = &self.extent else {
            return vec![0.0; poses.len()];
        };
        let (s, t) = self.label_and_scores_until(poses, &Cancel::never());
        let t = t.expect("extents give T");
        let d = obs.rays_per_label as f64;
        s.par_iter()
            .zip(t.par_iter())
            .map(|(&s, &t)| t as f64 - d * s as f64)
            .collect()
    }

    /// log σ(α(s − μ)) at score `s`.
    pub fn log_likelihood(&self, score: u32, mean: f64) -> f64 {
        vision_log_likelihood(score as f64, mean, self.alpha)
    }
}
