//! Extents in a query: when the detections say where in the image each label
//! is and [`Query::extent`] allows it, the vision score of every hypothesis becomes
//! T = D·S + E + C scored with slope α/D ([`super::vision_term`]); otherwise the query is
//! the paper's. Here: the extents' limits, what they did ([`ExtentOutcome`]) and the extent
//! rays at a pose for display ([`trace_extent_rays`]).

use super::{PreparedMap, Query};
use crate::geometry::{Pose2, Pose2f};
use crate::likelihood::extent::{
    ExtentObservation, ExtentParams, extent_score, ray_position, score_in_labels,
};
use crate::map::LabelTable;
use crate::observation::{Extent, ResolvedDetections};
use crate::visibility::RayHit;
use crate::{Error, Result};
use serde::Serialize;

/// One reported extent of a map label, by name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReportedExtent {
    pub label: String,
    pub extent: Extent,
    /// The robot-frame yaws of the extent's left and right edges, radians (the bearings the
    /// extent stands for).
    pub yaw_rad: [f64; 2],
    /// Every report of the label by this camera had an extent (so rays outside them that
    /// hit it count against a pose).
    pub complete: bool,
}

/// What the extents did in a localization.
#[derive(Clone, Debug, Serialize)]
pub struct ExtentOutcome {
    pub params: ExtentParams,
    /// M, extent rays per camera.
    pub rays_per_camera: Vec<usize>,
    /// Per camera, the map labels reported with extents.
    pub reported: Vec<Vec<ReportedExtent>>,
    /// Max and mean of S + E/D over the hypotheses (the vision score in labels).
    pub max_score: f64,
    pub mean_score: f64,
    /// E at the estimate (exact casting).
    pub extent_score_at_estimate: i32,
    #[serde(skip)]
    pub observation: ExtentObservation,
}

/// Refuse extents beyond the query's limits (`--max-extents` per detection list) and
/// unusable extent parameters, before anything is computed.
pub fn check_limits(query: &Query) -> Result<()> {
    query.extent.validate()?;
    if let Some(d) = &query.detections {
        for (i, e) in d.extents.iter().enumerate() {
            let n = e.iter().filter(|x| x.is_some()).count();
            query
                .limits
                .check_extents(&format!("detections.cameras[{i}]"), n)
                .map_err(Error::invalid)?;
        }
    }
    Ok(())
}

/// What the extents did, with E at the estimate.
pub fn outcome(
    obs: ExtentObservation,
    scores: &[u16],
    mean: f64,
    prepared: &PreparedMap,
    resolved: &ResolvedDetections,
    labels: &LabelTable,
    estimate: Pose2,
) -> ExtentOutcome {
    let max = scores.iter().copied().max().unwrap_or(0);
    let reported = resolved
        .extents
        .iter()
        .zip(&obs.rays.cameras)
        .map(|(cam, rays)| {
            let fov = crate::likelihood::extent::field_of_view(rays);
            cam.iter()
                .flat_map(|l| {
                    l.extents.iter().map(move |x| ReportedExtent {
                        label: labels.name(l.label).to_string(),
                        extent: *x,
                        yaw_rad: fov.map_or([0.0; 2], |(start, h)| {
                            [start + h * (1.0 - x.u0), start + h * (1.0 - x.u1)]
                                .map(crate::geometry::wrap_angle)
                        }),
                        complete: l.complete,
                    })
                })
                .collect()
        })
        .collect();
    ExtentOutcome {
        params: obs.params,
        rays_per_camera: obs.rays.cameras.iter().map(|c| c.yaws_rad.len()).collect(),
        reported,
        max_score: score_in_labels(max as f64, &obs),
        mean_score: score_in_labels(mean, &obs),
        extent_score_at_estimate: extent_score(
            prepared.exact.as_ref(),
            &obs,
            Pose2f::from(estimate),
            &mut Vec::new(),
        ),
        observation: obs,
    }
}

/// One extent ray at a pose, for display: where it went, what it hit, and whether that
/// agrees with the reported extents.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExtentRay {
    pub camera: usize,
    /// Its image position (0 = the left edge).
    pub u: f64,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub hit: RayHit,
    /// The label of the hit footprint, if any.
    pub label: Option<String>,
    /// The labels whose reported extent (shrunk by the tolerance) holds this ray: what the
    /// camera says this ray should hit.
    pub expected: Vec<String>,
    /// +1 agrees with the extents, −1 contradicts them, 0 says nothing.
    pub agreement: i8,
}

/// The extent rays at `pose` with exact casting, and E there (the sum of the agreements).
pub fn trace_extent_rays(
    prepared: &PreparedMap,
    outcome: &ExtentOutcome,
    labels: &LabelTable,
    pose: Pose2,
) -> (Vec<ExtentRay>, i32) {
    let obs = &outcome.observation;
    let traces = crate::visibility::trace_rays(&prepared.exact, &obs.rays, labels, pose);
    let mut first = vec![0; obs.rays.cameras.len()];
    for i in 1..first.len() {
        first[i] = first[i - 1] + obs.rays.cameras[i - 1].yaws_rad.len();
    }
    let mut total = 0;
    let rays = traces
        .into_iter()
        .enumerate()
        .map(|(r, t)| {
            let m = obs.rays.cameras[t.camera].yaws_rad.len();
            let u = ray_position(r - first[t.camera], m);
            let h = crate::likelihood::extent::field_of_view(&obs.rays.cameras[t.camera])
                .map_or(1.0, |(_, h)| h);
            let tolerance = obs.params.tolerance_deg.to_radians() / h;
            let expected = outcome
                .reported
                .get(t.camera)
                .map(|reported| {
                    let mut v: Vec<String> = reported
                        .iter()
                        .filter(|x| u >= x.extent.u0 + tolerance && u <= x.extent.u1 - tolerance)
                        .map(|x| x.label.clone())
                        .collect();
                    v.dedup();
                    v
                })
                .unwrap_or_default();
            let code = match t.hit {
                RayHit::Footprint(f) => f,
                RayHit::Wall => crate::visibility::HIT_WALL,
                RayHit::Nothing => crate::visibility::HIT_NONE,
            };
            let agreement = obs.value(r, code);
            total += agreement as i32;
            ExtentRay {
                camera: t.camera,
                u,
                from: t.from,
                to: t.to,
                hit: t.hit,
                label: t.label,
                expected,
                agreement,
            }
        })
        .collect();
    (rays, total)
}

/// The extent rays at the estimate and at the ground truth, for explanations.
#[derive(Clone, Debug, Serialize)]
pub struct ExtentExplanation {
    pub rays_at_estimate: Vec<ExtentRay>,
    pub rays_at_ground_truth: Option<Vec<ExtentRay>>,
    /// E at the ground truth (exact casting).
    pub extent_score_at_ground_truth: Option<i32>,
}

/// Everything about the extents of one localization, for its answer: what they did
/// ([`ExtentOutcome`]) and the extent rays at the estimate and the ground truth.
#[derive(Clone, Debug, Serialize)]
pub struct ExtentReport {
    #[serde(flatten)]
    pub outcome: ExtentOutcome,
    #[serde(flatten)]
    pub rays: ExtentExplanation,
}

/// The [`ExtentReport`] of a localization that used extents.
pub fn report(
    outcome: Option<&ExtentOutcome>,
    explanation: Option<&ExtentExplanation>,
) -> Option<ExtentReport> {
    Some(ExtentReport {
        outcome: outcome?.clone(),
        rays: explanation?.clone(),
    })
}

/// [`ExtentExplanation`] of a localization that used extents.
pub fn explain_extents(
    prepared: &PreparedMap,
    outcome: Option<&ExtentOutcome>,
    labels: &LabelTable,
    estimate: Pose2,
    ground_truth: Option<Pose2>,
) -> Option<ExtentExplanation> {
    let o = outcome?;
    let at_gt = ground_truth.map(|g| trace_extent_rays(prepared, o, labels, g));
    Some(ExtentExplanation {
        rays_at_estimate: trace_extent_rays(prepared, o, labels, estimate).0,
        extent_score_at_ground_truth: at_gt.as_ref().map(|x| x.1),
        rays_at_ground_truth: at_gt.map(|x| x.0),
    })
}
