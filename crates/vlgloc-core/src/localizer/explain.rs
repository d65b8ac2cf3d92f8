//! Why the answer is what it is: rays and predicted labels at the estimate and at the
//! ground truth.

use super::{Localization, PreparedMap};
use crate::geometry::Pose2;
use crate::map::FootprintMap;
use crate::visibility::simulated_labels;
use serde::Serialize;

/// Why the answer is what it is: the rays at the estimate (and at the ground truth when
/// known), and what the map predicts there.
#[derive(Clone, Debug, Serialize)]
pub struct Explanation {
    pub rays_at_estimate: Vec<crate::visibility::RayTrace>,
    pub rays_at_ground_truth: Option<Vec<crate::visibility::RayTrace>>,
    /// L̄_i at the ground truth, per camera.
    pub predicted_at_ground_truth: Option<Vec<Vec<String>>>,
    /// S at the ground truth (vision and fused modes).
    pub score_at_ground_truth: Option<u32>,
    pub ground_truth: Option<Pose2>,
    pub error_m: Option<f64>,
    pub error_rad: Option<f64>,
    /// The extent rays at the estimate and the ground truth, when extents were used.
    pub extents: Option<super::extents::ExtentExplanation>,
}

pub fn explain(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    result: &Localization,
    ground_truth: Option<Pose2>,
) -> Explanation {
    let labels = footprints.label_table();
    let trace =
        |p: Pose2| crate::visibility::trace_rays(&prepared.exact, &prepared.rays, &labels, p);
    let predicted = ground_truth.map(|gt| {
        simulated_labels(prepared.exact.as_ref(), &prepared.rays, &labels, gt)
            .iter()
            .map(|ids| {
                ids.iter()
                    .map(|&i| labels.name(i).to_string())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    });
    let score_at_ground_truth = match (&predicted, result.max_score) {
        (Some(p), Some(_)) => Some(
            result
                .recognized
                .iter()
                .zip(p)
                .map(|(l, s)| l.iter().filter(|x| s.contains(x)).count() as u32)
                .sum(),
        ),
        _ => None,
    };
    let est = result.pose();
    Explanation {
        rays_at_estimate: trace(est),
        rays_at_ground_truth: ground_truth.map(trace),
        predicted_at_ground_truth: predicted,
        score_at_ground_truth,
        ground_truth,
        error_m: ground_truth.map(|g| est.translation_error_m(&g)),
        error_rad: ground_truth.map(|g| est.rotation_error_rad(&g)),
        extents: super::extents::explain_extents(
            prepared,
            result.extent.as_ref(),
            &labels,
            est,
            ground_truth,
        ),
    }
}
