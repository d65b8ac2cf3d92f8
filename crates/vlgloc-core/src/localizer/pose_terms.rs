//! `vlgloc score`: the likelihood terms at explicit poses.

use super::{PreparedMap, Query};
use crate::geometry::Pose2;
use crate::likelihood::scan::PreparedScan;
use crate::map::{FootprintMap, LabelId};
use crate::observation::{Detections, ResolvedDetections, Scan};
use crate::visibility::simulated_labels;
use crate::{Error, Result};
use serde::Serialize;

/// One row of `vlgloc score`: the terms of the likelihood at a given pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseTerms {
    pub pose: Pose2,
    /// S(x).
    pub score: u32,
    /// log σ(α(S − μ_S)), μ_S over the given poses.
    pub vision_log_likelihood: f64,
    pub scan_log_likelihood: Option<f64>,
    /// L̄_i(x) per camera.
    pub simulated: Vec<Vec<String>>,
}

/// Score explicit poses (the operator's "why does the true pose score low?"). μ_S is the mean
/// over these poses.
pub fn terms_at_poses(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    detections: &Detections,
    scan: Option<&Scan>,
    poses: &[Pose2],
    query: &Query,
) -> Result<Vec<PoseTerms>> {
    let labels = footprints.label_table();
    let excluded = labels.ids_to_exclude(&query.exclude_labels)?;
    let resolved =
        ResolvedDetections::resolve(detections, &labels, &excluded, prepared.rays.cameras.len())?;
    let vis = prepared.visibility(query.visibility);
    let prepared_scan = match scan {
        Some(s) => {
            let field = prepared.field.as_ref().ok_or_else(|| {
                Error::invalid("a scan was given but the map has no occupancy grid (map.yaml)")
            })?;
            Some(PreparedScan::new(field, s, &query.scan_model))
        }
        None => None,
    };
    let simulated: Vec<Vec<Vec<LabelId>>> = poses
        .iter()
        .map(|p| simulated_labels(vis, &prepared.rays, &labels, *p))
        .collect();
    let scores: Vec<u32> = simulated
        .iter()
        .map(|s| crate::likelihood::vision::consistency_score_of_sets(&resolved.labels, s))
        .collect();
    let mean = if scores.is_empty() {
        0.0
    } else {
        scores.iter().map(|&s| s as f64).sum::<f64>() / scores.len() as f64
    };
    Ok(poses
        .iter()
        .zip(simulated)
        .zip(scores)
        .map(|((pose, sim), s)| PoseTerms {
            pose: *pose,
            score: s,
            vision_log_likelihood: crate::likelihood::vision::vision_log_likelihood(
                s as f64,
                mean,
                query.alpha,
            ),
            scan_log_likelihood: prepared_scan
                .as_ref()
                .map(|ps| crate::likelihood::scan::scan_log_likelihood(ps, (*pose).into()) as f64),
            simulated: sim
                .iter()
                .map(|ids| ids.iter().map(|&i| labels.name(i).to_string()).collect())
                .collect(),
        })
        .collect())
}
