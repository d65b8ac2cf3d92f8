//! How often the fast visibility table and exact casting agree (`vlgloc check-map
//! --agreement`).

use super::PreparedMap;
use crate::geometry::Pose2;
use crate::likelihood::vision::ObservationMasks;
use crate::map::FootprintMap;
use crate::observation::{Detections, ResolvedDetections};
use crate::visibility::{Visibility, simulated_labels};
use crate::{Error, Result};
use serde::Serialize;

/// How often the fast table and exact casting agree, over random hypotheses.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Agreement {
    pub poses: usize,
    /// Per observation given: the fraction of poses where S(x), computed by the scoring path,
    /// is identical.
    pub identical_score: Vec<f64>,
    /// The strictest case: every camera reports every map label, so S counts every label
    /// every camera's rays hit.
    pub identical_score_all_labels: f64,
    /// Fraction of poses where every camera's simulated label set is identical.
    pub identical_label_sets: f64,
    /// Fraction of individual rays whose hit is identical.
    pub identical_rays: f64,
}

/// Agreement of the fast table with exact casting on `poses` random hypotheses of the map,
/// for each of `observations` (typically recorded frames' detections).
pub fn table_agreement(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    observations: &[Detections],
    poses: usize,
    seed: u64,
) -> Result<Agreement> {
    use crate::likelihood::vision::consistency_score;
    use rayon::prelude::*;
    let table = prepared.table.as_ref().ok_or_else(|| {
        Error::invalid(
            "the map has no visibility table (no footprints, or built with exact visibility)",
        )
    })?;
    let exact = prepared.exact.as_ref();
    let rays = &prepared.rays;
    let labels = footprints.label_table();
    let n_cameras = rays.cameras.len();
    let resolve = |d: &Detections| -> Result<ObservationMasks> {
        let r = ResolvedDetections::resolve(d, &labels, &[], n_cameras)?;
        ObservationMasks::new(&r, &labels)
    };
    let mut masks = observations
        .iter()
        .map(resolve)
        .collect::<Result<Vec<_>>>()?;
    let every_label = Detections {
        extents: vec![],
        cameras: vec![labels.labels.clone(); n_cameras],
    };
    masks.push(resolve(&every_label)?);
    let hypotheses = prepared.space.sample(poses, seed);
    let n_rays = rays.total_rays();
    let per_pose: Vec<(Vec<bool>, bool, usize)> = hypotheses
        .par_iter()
        .map_init(Vec::new, |scratch, h| {
            let same_score = masks
                .iter()
                .map(|m| {
                    consistency_score(table, rays, m, *h, scratch)
                        == consistency_score(exact, rays, m, *h, scratch)
                })
                .collect();
            let pose = Pose2::from(*h);
            let same_sets = simulated_labels(table, rays, &labels, pose)
                == simulated_labels(exact, rays, &labels, pose);
            let (mut a, mut b) = (vec![0; n_rays], vec![0; n_rays]);
            table.rig_hits(rays, *h, &mut a);
            exact.rig_hits(rays, *h, &mut b);
            (
                same_score,
                same_sets,
                a.iter().zip(&b).filter(|(x, y)| x == y).count(),
            )
        })
        .collect();
    let n = per_pose.len().max(1) as f64;
    let share = |k: usize| per_pose.iter().filter(|p| p.0[k]).count() as f64 / n;
    Ok(Agreement {
        poses: per_pose.len(),
        identical_score: (0..observations.len()).map(share).collect(),
        identical_score_all_labels: share(observations.len()),
        identical_label_sets: per_pose.iter().filter(|p| p.1).count() as f64 / n,
        identical_rays: per_pose.iter().map(|p| p.2).sum::<usize>() as f64
            / (n * n_rays.max(1) as f64),
    })
}
