//! The one answer to a localization request: what `vlgloc localize --json` prints and what
//! `POST /api/maps/{name}/localize` returns (the server adds its own fields around it).
//!
//! [`localize_and_explain`] is the request-level step both front ends share: localize,
//! explain (rays and predictions at the estimate and at the ground truth), and assemble the
//! [`LocalizationAnswer`]; `vlgloc_server::viz::LocalizationRecord::of` sends the same result to Rerun.

pub mod ros;

use crate::geometry::Pose2;
use crate::likelihood::Objective;
use crate::localizer::Refinement;
use crate::localizer::{self, Explanation, Localization, PreparedMap, Query, Timings};
use crate::map::MapDir;
use crate::mcl::bounded::BoundedStats;
use crate::mcl::covariance::{Covariance, ELLIPSE_SIGMAS, Ellipse};
use crate::mcl::estimate::Estimate;
use crate::observation::{NameMatch, Recognition, TokenUsage};
use crate::visibility::RayTrace;
use ros::{PoseWithCovarianceStamped, RosTime};
use serde::Serialize;

/// A localization's answer.
#[derive(Clone, Debug, Serialize)]
pub struct LocalizationAnswer {
    /// The map's name (its directory name).
    pub map: String,
    /// Serialised as `mode`, the name users read (`--mode`, the answer's JSON).
    #[serde(rename = "mode")]
    pub objective: Objective,
    /// The answer, map frame: metres and radians — the refined pose when refined, else the
    /// global step's.
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// The global step's pose before refinement (the paper's answer; equal to `x, y, theta`
    /// when not refined).
    pub global: Pose2,
    /// Whether `x, y, theta` were refined on the continuous pose.
    pub refined: bool,
    /// Covariance of `x, y, theta`: row-major 3×3 over (x, y, θ) in m², m·rad, rad². The
    /// answer's mode's; when `ambiguous` (argmax and refined answers), plus the other modes'
    /// second moment about the answer weighted by their shares, so it spans the places the
    /// robot may be.
    pub covariance: Covariance,
    /// The answer's mode's covariance alone (equal to `covariance` unless `ambiguous`).
    pub mode_covariance: Covariance,
    /// The 3-σ ellipse of the x–y marginal of `covariance`.
    pub ellipse: Ellipse,
    /// `x, y, theta` and `covariance` as a `geometry_msgs/msg/PoseWithCovarianceStamped` in
    /// the `map` frame, for nav2's `/initialpose` (stamp zero: AMCL uses the latest
    /// transform).
    pub ros: PoseWithCovarianceStamped,
    /// The modes among the best hypotheses and, with `search: basins`, the basins over the
    /// whole map: strongest first, at most five and the chosen one after them when it is
    /// weaker; and how many there are in all.
    pub modes: Vec<ModeAnswer>,
    pub mode_count: usize,
    /// True when a mode other than the chosen one carries a sizeable share of the weight,
    /// or nothing distinguishes the hypotheses: the answer may be the wrong place.
    pub ambiguous: bool,
    /// Conditions to show the operator (e.g. no usable label).
    pub warnings: Vec<String>,
    /// The objective's maximum: S_max in vision mode (its estimator ties on S), else the
    /// maximum log-likelihood.
    pub score: f64,
    /// How the global estimate was chosen: estimator, ties at the maximum and their spread,
    /// modes, its covariance before refinement.
    pub estimate: Estimate,
    /// The refinement: every start refined and which won (scan and fused modes).
    pub refinement: Option<Refinement>,
    /// Fused mode: how many scan likelihoods were computed (absent with `exhaustive` and
    /// with `search: basins`, which computes them all).
    pub bounded: Option<BoundedStats>,
    /// The search that ran: `sampled` (the paper's, the default; always in vision mode and
    /// with `--no-refine`), `basins` or `branch-and-bound` (`--search`, scan and fused
    /// modes).
    pub search: localizer::Search,
    /// `branch-and-bound`: roots bounded, nodes expanded, lattice poses scored, the best M.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub branch_bound: Option<crate::mcl::branch_bound::BranchBoundStats>,
    pub hypotheses: usize,
    pub seed: u64,
    pub exclude_labels: Vec<String>,
    /// How they were excluded; omitted for `unlabel`, the default.
    #[serde(skip_serializing_if = "localizer::ExcludeMode::is_unlabel")]
    pub exclude_mode: localizer::ExcludeMode,
    /// Max and mean S over the hypotheses (vision and fused modes).
    pub max_score: Option<u32>,
    pub mean_score: Option<f64>,
    pub score_at_estimate: Option<u32>,
    pub score_at_ground_truth: Option<u32>,
    /// Per camera in rig order: what was recognized and what the map predicts.
    pub cameras: Vec<CameraAnswer>,
    /// Every ray at the estimate (and at the ground truth when known).
    pub rays: Rays,
    pub ground_truth: Option<Pose2>,
    pub error_m: Option<f64>,
    pub error_rad: Option<f64>,
    pub scan_beams_used: Option<usize>,
    pub timings: Timings,
    /// Time the map's geometry preprocessing took (possibly for an earlier request).
    pub prepare_ms: f64,
    /// The recognizer that produced the detections, when images were recognized.
    pub recognition: Option<RecognitionSummary>,
    /// Where in the image each label was seen and what that did, when the detections had
    /// extents and they were used: the reported extents with their bearings, S + E/D, and
    /// the extent rays at the estimate and the ground truth.
    pub extents: Option<localizer::extents::ExtentReport>,
}

/// One mode of a [`LocalizationAnswer`].
#[derive(Clone, Debug, Serialize)]
pub struct ModeAnswer {
    /// Its centre: the likelihood-weighted mean of its members.
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Its share of the weight of the best hypotheses, in [0, 1].
    pub share: f64,
    pub members: usize,
    /// Whether the answer lies in it.
    pub chosen: bool,
}

/// One camera of a [`LocalizationAnswer`].
#[derive(Clone, Debug, Serialize)]
pub struct CameraAnswer {
    pub name: String,
    /// L_i: the map labels it recognized.
    pub recognized: Vec<String>,
    /// Names it reported that are not map labels.
    pub unmatched: Vec<String>,
    /// Excluded labels it reported anyway.
    pub excluded: Vec<String>,
    /// L̄_i at the estimate.
    pub predicted_at_estimate: Vec<String>,
    /// L̄_i at the ground truth, when known.
    pub predicted_at_ground_truth: Option<Vec<String>>,
    /// What the recognizer answered for this camera, when images were recognized.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub recognizer: Option<CameraRecognizerAnswer>,
}

/// A recognizer's answer for one camera (never any credential).
#[derive(Clone, Debug, Serialize)]
pub struct CameraRecognizerAnswer {
    pub raw: String,
    pub latency_ms: f64,
    pub usage: Option<TokenUsage>,
    pub corrections: Vec<NameMatch>,
    pub cached: bool,
    pub notes: Vec<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Rays {
    pub estimate: Vec<RayTrace>,
    pub ground_truth: Option<Vec<RayTrace>>,
}

/// Which recognizer ran, how long it took and what it cost.
#[derive(Clone, Debug, Serialize)]
pub struct RecognitionSummary {
    pub backend: String,
    pub model: Option<String>,
    pub latency_ms: f64,
    pub usage: Option<TokenUsage>,
}

impl LocalizationAnswer {
    pub fn new(
        map: &MapDir,
        prepared: &PreparedMap,
        query: &Query,
        result: &Localization,
        why: &Explanation,
        recognition: Option<&Recognition>,
    ) -> LocalizationAnswer {
        let p = result.pose();
        let list = |v: &Vec<Vec<String>>, i: usize| v.get(i).cloned().unwrap_or_default();
        let cameras = map
            .rig
            .cameras
            .iter()
            .enumerate()
            .map(|(i, c)| CameraAnswer {
                name: c.name.clone(),
                recognized: list(&result.recognized, i),
                unmatched: list(&result.unmatched, i),
                excluded: list(&result.excluded, i),
                predicted_at_estimate: list(&result.simulated_at_estimate, i),
                predicted_at_ground_truth: why
                    .predicted_at_ground_truth
                    .as_ref()
                    .map(|g| list(g, i)),
                recognizer: recognition.and_then(|r| r.cameras.get(i)).map(|r| {
                    CameraRecognizerAnswer {
                        raw: r.raw.clone(),
                        latency_ms: r.latency_ms,
                        usage: r.usage,
                        corrections: r.corrections.clone(),
                        cached: r.cached,
                        notes: r.notes.clone(),
                    }
                }),
            })
            .collect();
        let covariance = result.covariance();
        let est = &result.estimate;
        LocalizationAnswer {
            map: map.name(),
            objective: result.objective,
            x: p.x,
            y: p.y,
            theta: p.theta,
            global: result.global_pose(),
            refined: result.refinement.is_some(),
            covariance,
            mode_covariance: result.mode_covariance(),
            ellipse: covariance.ellipse_xy(ELLIPSE_SIGMAS),
            ros: PoseWithCovarianceStamped::from_pose2(p, covariance.0, RosTime::ZERO),
            modes: est
                .modes
                .iter()
                .enumerate()
                .filter(|&(k, _)| {
                    k < crate::mcl::modes::REPORTED_MODES || result.chosen_mode() == Some(k)
                })
                .map(|(k, m)| ModeAnswer {
                    x: m.pose.x,
                    y: m.pose.y,
                    theta: m.pose.theta,
                    share: m.weight,
                    members: m.members,
                    chosen: result.chosen_mode() == Some(k),
                })
                .collect(),
            mode_count: est.mode_count,
            ambiguous: result.ambiguous(),
            warnings: result.warnings.clone(),
            score: objective_maximum(result),
            estimate: result.estimate.clone(),
            refinement: result.refinement.clone(),
            bounded: result.bounded.clone(),
            search: result.search,
            branch_bound: result.branch_bound.clone(),
            hypotheses: result.hypotheses,
            seed: result.seed,
            exclude_labels: query.exclude_labels.clone(),
            exclude_mode: query.exclude_mode,
            max_score: result.max_score,
            mean_score: result.mean_score,
            score_at_estimate: result.score_at_estimate,
            score_at_ground_truth: why.score_at_ground_truth,
            cameras,
            rays: Rays {
                estimate: why.rays_at_estimate.clone(),
                ground_truth: why.rays_at_ground_truth.clone(),
            },
            ground_truth: why.ground_truth,
            error_m: why.error_m,
            error_rad: why.error_rad,
            scan_beams_used: result.scan_beams_used,
            timings: result.timings.clone(),
            prepare_ms: prepared.prepare_ms,
            recognition: recognition.map(|r| RecognitionSummary {
                backend: r.backend.clone(),
                model: r.model.clone(),
                latency_ms: r.latency_ms,
                usage: r.total_usage(),
            }),
            extents: localizer::extents::report(result.extent.as_ref(), why.extents.as_ref()),
        }
    }
}

/// The objective's maximum: S_max for vision (its estimator ties on S), else the maximum
/// log-likelihood.
pub fn objective_maximum(r: &Localization) -> f64 {
    match (r.objective, r.max_score) {
        (Objective::Vision, Some(s)) => s as f64,
        _ => r.estimate.max_log_likelihood,
    }
}

/// A localization with its explanation and answer.
pub struct Answered {
    pub result: Localization,
    pub explanation: Explanation,
    pub answer: LocalizationAnswer,
}

/// Localize, explain and answer: the step `vlgloc localize` and the server share.
pub fn localize_and_explain(
    map: &MapDir,
    prepared: &PreparedMap,
    query: &Query,
    ground_truth: Option<Pose2>,
    recognition: Option<&Recognition>,
) -> crate::Result<Answered> {
    let result = localizer::localize(&map.footprints, prepared, query)?;
    let explanation = localizer::explain(&map.footprints, prepared, &result, ground_truth);
    let answer = LocalizationAnswer::new(map, prepared, query, &result, &explanation, recognition);
    Ok(Answered {
        result,
        explanation,
        answer,
    })
}
