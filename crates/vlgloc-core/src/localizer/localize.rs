//! One VLG-Loc query end to end ([`localize`]): resolve the observation, sample the seeded
//! hypotheses, score them, estimate, and build the heatmap.

use super::layers::{Layers, build_layers};
use super::refinement::{
    AnswerMode, RefineInputs, Refinement, answer_mode, refine_estimate, refined_optima,
};
use super::vision_term::VisionTerm;
use super::{PreparedMap, Query, Search};
use crate::geometry::{Pose2, Pose2f};
use crate::likelihood::Objective;
use crate::likelihood::scan::ContinuousScan;
use crate::likelihood::scan::{PreparedScan, scan_log_likelihood};
use crate::likelihood::vision::{consistency_score_of_sets, vision_log_likelihood};
use crate::map::{FootprintMap, LabelId, LabelTable};
use crate::mcl::basins::{BASINS, beam_temper, map_wide_basins, mass_scores};
use crate::mcl::bounded::{BoundedStats, bounded_fused_scan, fill_for_display};
use crate::mcl::branch_bound::{BranchBound, BranchBoundStats, VisionInputs};
use crate::mcl::covariance::Covariance;
use crate::mcl::estimate::{Estimate, EstimateOptions, Estimator, Rescored, estimate};
use crate::mcl::heatmap::Heatmap;
use crate::mcl::modes::CANDIDATES;
use crate::mcl::rescore::{rescore, rescore_candidates};
use crate::mcl::scoring::{HypothesisScores, mean_score, scan_log_likelihoods_until};
use crate::observation::ResolvedDetections;
use crate::visibility::{RigRays, simulated_labels};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    pub sample_ms: f64,
    pub vision_ms: f64,
    pub scan_ms: f64,
    pub estimate_ms: f64,
    pub heatmap_ms: f64,
    /// Finding the basins over the whole map (`search: basins`).
    pub basins_ms: f64,
    /// Refining the estimate on the continuous pose.
    pub refine_ms: f64,
    /// Building [`Layers`], when asked for.
    pub layers_ms: f64,
    pub total_ms: f64,
}

/// What a localization found, and why.
#[derive(Clone, Debug, Serialize)]
pub struct Localization {
    /// Serialised as `mode`, the name users read (`--mode`, the answer's JSON).
    #[serde(rename = "mode")]
    pub objective: Objective,
    /// The global step's estimate (the paper's answer), with its modes and covariance.
    pub estimate: Estimate,
    /// The refined answer (scan and fused modes unless refinement is off).
    pub refinement: Option<Refinement>,
    /// Fused mode without `exhaustive`: how many scan likelihoods were computed.
    pub bounded: Option<BoundedStats>,
    /// The search that ran ([`Search`]): `basins` or `branch-and-bound` only where it
    /// applies (scan and fused, refined), else `sampled`.
    pub search: Search,
    /// `branch-and-bound`: what the search over the lattice did.
    pub branch_bound: Option<BranchBoundStats>,
    /// Conditions the operator should know about (e.g. no usable label).
    pub warnings: Vec<String>,
    /// The mode the answer lies in (an index into `estimate.modes`): the global estimate's,
    /// or the one whose refinement won.
    pub chosen_mode: Option<usize>,
    /// The answer may be the wrong one of several modes: the modes other than the answer's
    /// carry a sizeable share of the weight (modes whose refinements meet count as one), or
    /// nothing tells the hypotheses apart.
    pub ambiguous: bool,
    /// The answer's covariance ([`Localization::covariance`]).
    pub covariance: Covariance,
    /// Its mode's alone ([`Localization::mode_covariance`]).
    pub mode_covariance: Covariance,
    pub hypotheses: usize,
    pub seed: u64,
    /// Max and mean S over the hypotheses (vision and fused modes).
    pub max_score: Option<u32>,
    pub mean_score: Option<f64>,
    /// S at the estimate.
    pub score_at_estimate: Option<u32>,
    /// Per camera: recognized map labels (L_i), names that are not map labels, excluded ones.
    pub recognized: Vec<Vec<String>>,
    pub unmatched: Vec<Vec<String>>,
    pub excluded: Vec<Vec<String>>,
    /// L̄_i at the estimate, per camera.
    pub simulated_at_estimate: Vec<Vec<String>>,
    pub scan_beams_used: Option<usize>,
    /// What the extents did, when the detections had extents and they were used.
    pub extent: Option<super::extents::ExtentOutcome>,
    #[serde(skip)]
    pub heatmap: Option<Heatmap>,
    #[serde(skip)]
    pub layers: Option<Layers>,
    pub timings: Timings,
}

/// One VLG-Loc query, in the stages of ARCHITECTURE.md's data flow: check the query
/// against the map, sample the hypotheses, score them, choose the estimate, refine it, draw
/// the heatmaps and layers, and answer.
pub fn localize(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    query: &Query,
) -> Result<Localization> {
    let t_total = Instant::now();
    let inputs = check_query(footprints, prepared, query)?;
    let mut timings = Timings::default();
    query.cancel.check("the localization")?;
    let t = Instant::now();
    let hypotheses = prepared.hypotheses(query.hypotheses, query.seed);
    timings.sample_ms = ms(t);
    let scores = score_hypotheses(prepared, query, &inputs, &hypotheses, &mut timings)?;
    let t = Instant::now();
    let terms = scores.terms(query);
    let ll = terms.all(inputs.objective, hypotheses.len());
    let chosen = choose_estimate(prepared, query, &inputs, &scores, &hypotheses, &ll)?;
    timings.estimate_ms = ms(t);
    let (mut estimate, sampling_floor) = chosen;
    let t = Instant::now();
    let search = searched_by(query, &inputs);
    let (competitors, branch_bound) = match search {
        Search::Basins => (
            add_basins(query, &inputs, &scores, &hypotheses, &mut estimate),
            None,
        ),
        Search::BranchAndBound => {
            let (added, stats) = add_lattice_basins(
                prepared,
                query,
                &inputs,
                &scores,
                &hypotheses,
                &mut estimate,
            );
            (added, Some(stats))
        }
        Search::Sampled => (0, None),
    };
    timings.basins_ms = ms(t);
    let t = Instant::now();
    let (estimate, refinement) = refine(prepared, query, &inputs, &scores, estimate, competitors);
    timings.refine_ms = ms(t);
    let t = Instant::now();
    let heatmap = query
        .heatmap_cell_m
        .map(|c| Heatmap::max_over_theta(&hypotheses, &ll, prepared.bounds, c));
    timings.heatmap_ms = ms(t);
    let t = Instant::now();
    let layers = query.layers.then(|| {
        let max_cells = query.limits.max_heatmap_cells;
        build_layers(
            &terms,
            inputs.objective,
            &hypotheses,
            &ll,
            prepared.bounds,
            max_cells,
        )
    });
    timings.layers_ms = ms(t);
    let stages = Stages {
        search,
        branch_bound,
        inputs,
        scores,
        estimate,
        refinement,
        sampling_floor,
        hypotheses: hypotheses.len(),
        heatmap,
        layers,
    };
    Ok(stages.answer(prepared, query, timings, t_total))
}

/// The query checked against the map: the objective, L_i as label ids, and the prepared
/// scan — everything the stages below read of the observation.
struct Inputs {
    objective: Objective,
    labels: LabelTable,
    excluded: Vec<LabelId>,
    resolved: ResolvedDetections,
    prepared_scan: Option<PreparedScan>,
    warnings: Vec<String>,
}

impl Inputs {
    fn needs_vision(&self) -> bool {
        matches!(self.objective, Objective::Vision | Objective::Fused)
    }
}

/// Refuse a query the map cannot answer (limits, a map prepared for other footprints or
/// another exclusion, a missing observation), and resolve what it observed.
fn check_query(footprints: &FootprintMap, prepared: &PreparedMap, query: &Query) -> Result<Inputs> {
    query.validate()?;
    let objective = query.resolved_objective()?;
    query.check_limits()?;
    super::extents::check_limits(query)?;
    if let Some(c) = query.heatmap_cell_m {
        Heatmap::dimensions(prepared.bounds, c, query.limits.max_heatmap_cells)?;
    }
    let labels = footprints.label_table();
    if labels.footprint_label.len() != prepared.n_footprints {
        return Err(Error::invalid(
            "the footprints changed shape since the map was prepared; prepare it again",
        ));
    }
    let excluded = labels.ids_to_exclude(&query.exclude_labels)?;
    let removed = super::removed_footprints(footprints, &query.exclude_labels, query.exclude_mode)?;
    if removed != prepared.removed {
        return Err(Error::invalid(format!(
            "exclude objective {}: the map was prepared with {} footprint(s) left out of the geometry, the query leaves out {}; prepare it for this exclusion (PreparedMap::with_removed)",
            query.exclude_mode,
            prepared.removed.len(),
            removed.len()
        )));
    }
    let needs_vision = matches!(objective, Objective::Vision | Objective::Fused);
    let resolved = match &query.detections {
        Some(d) => ResolvedDetections::resolve(d, &labels, &excluded, prepared.rays.cameras.len())?,
        None if needs_vision => {
            return Err(Error::invalid(format!(
                "{objective} objective needs detections"
            )));
        }
        None => ResolvedDetections::default(),
    };
    if needs_vision && footprints.is_empty() {
        return Err(Error::invalid(format!(
            "{objective} objective needs footprints, and the map has none"
        )));
    }
    let warnings = no_usable_label_warning(objective, &resolved)
        .into_iter()
        .collect();
    let prepared_scan = prepare_scan(prepared, query, objective)?;
    Ok(Inputs {
        objective,
        labels,
        excluded,
        resolved,
        prepared_scan,
        warnings,
    })
}

/// The warning of a vision query none of whose reports is a usable map label.
fn no_usable_label_warning(objective: Objective, resolved: &ResolvedDetections) -> Option<String> {
    let needs_vision = matches!(objective, Objective::Vision | Objective::Fused);
    if !needs_vision || !resolved.labels.iter().all(|l| l.is_empty()) {
        return None;
    }
    let unmatched = resolved.unmatched.iter().any(|u| !u.is_empty());
    Some(format!(
        "no usable label: {}, so every hypothesis has S = 0 and the vision term cannot tell them apart{}",
        if unmatched {
            "no camera reported a map label (only names that are not map labels)"
        } else if resolved.excluded.iter().any(|e| !e.is_empty()) {
            "every reported label is excluded"
        } else {
            "no camera reported anything"
        },
        if objective == Objective::Fused {
            "; the scan alone decides"
        } else {
            ""
        }
    ))
}

/// Z_s against the likelihood field (scan and fused modes).
fn prepare_scan(
    prepared: &PreparedMap,
    query: &Query,
    objective: Objective,
) -> Result<Option<PreparedScan>> {
    if !matches!(objective, Objective::Scan | Objective::Fused) {
        return Ok(None);
    }
    let scan = query
        .scan
        .as_ref()
        .ok_or_else(|| Error::invalid(format!("{objective} objective needs a scan")))?;
    scan.validate("scan")?;
    let field = prepared.field.as_ref().ok_or_else(|| {
        Error::invalid(format!(
            "{objective} objective needs an occupancy grid (map.yaml) for the scan likelihood"
        ))
    })?;
    Ok(Some(PreparedScan::new(field, scan, &query.scan_model)))
}

/// The search a query runs: basins where it applies (scan and fused objectives, refined,
/// asked for), else sampled.
fn searched_by(query: &Query, inputs: &Inputs) -> Search {
    let applies = query.refine
        && inputs.prepared_scan.is_some()
        && matches!(inputs.objective, Objective::Scan | Objective::Fused);
    if applies {
        query.search
    } else {
        Search::Sampled
    }
}

/// The basins over the whole map added to `est`'s modes as competitors of the answer
/// ([`crate::mcl::basins`]); how many were new.
fn add_basins(
    query: &Query,
    inputs: &Inputs,
    scores: &Scores,
    hypotheses: &[Pose2f],
    est: &mut Estimate,
) -> usize {
    let (Some(scan), Some(prepared_scan)) = (&scores.scan, &inputs.prepared_scan) else {
        return 0;
    };
    let (vision_scores, _, _) = scores.vision(query.alpha);
    let levels: Option<Vec<f64>> = vision_scores.map(|s| {
        let max = s.par_iter().copied().max().unwrap_or(0);
        (0..=max as u32)
            .map(|v| scores.vision_log_likelihood(query.alpha, v))
            .collect()
    });
    let vision = vision_scores.zip(levels.as_deref());
    let mass = mass_scores(vision, scan, beam_temper(prepared_scan.beams_used()));
    est.add_competitors(map_wide_basins(hypotheses, &mass, BASINS))
}

/// The basins branch and bound finds over the pose lattice, added to `est`'s modes as
/// competitors of the answer ([`crate::mcl::branch_bound`]); how many were new, and what
/// the search did.
fn add_lattice_basins(
    prepared: &PreparedMap,
    query: &Query,
    inputs: &Inputs,
    scores: &Scores,
    hypotheses: &[Pose2f],
    est: &mut Estimate,
) -> (usize, BranchBoundStats) {
    let Some(prepared_scan) = &inputs.prepared_scan else {
        return (0, BranchBoundStats::default());
    };
    let temper = beam_temper(prepared_scan.beams_used());
    let score_at = |p: Pose2f| -> u32 { scores.term.as_ref().map_or(0, |t| t.score_at(p)) };
    let vision_of = |s: u32| scores.vision_log_likelihood(query.alpha, s);
    let (vision_scores, _, _) = scores.vision(query.alpha);
    let vision = vision_scores.map(|scores| VisionInputs {
        scores,
        vision_of: &vision_of,
        score_at: &score_at,
    });
    let at_estimate: Pose2f = est.pose.into();
    let known_best = vision
        .as_ref()
        .map_or(0.0, |v| (v.vision_of)((v.score_at)(at_estimate)))
        + temper * scan_log_likelihood(prepared_scan, at_estimate) as f64;
    let pyramid = prepared.pyramid_for(prepared_scan);
    let search = BranchBound {
        scan: prepared_scan,
        pyramid: &pyramid,
        space: &prepared.space,
        hypotheses,
        vision,
        temper,
        lambda: (inputs.objective == Objective::Fused).then_some(query.lambda),
        known_best,
        cancel: &query.cancel,
    };
    let (basins, stats) = search.basins(BASINS);
    (est.add_competitors(basins), stats)
}

/// Every hypothesis scored: S (and with extents T), and the scan term.
struct Scores<'p> {
    /// The vision term (vision and fused modes): S, or T with extents.
    term: Option<VisionTerm<'p>>,
    /// S per hypothesis, and μ_S.
    label_scores: Option<Vec<u16>>,
    label_mean: f64,
    /// With extents: T and μ_T, which replace S and μ_S everywhere below.
    extent_scores: Option<Vec<u16>>,
    extent_mean: f64,
    /// log p(Z_s|x) per hypothesis (bounded fused: −∞ where not needed).
    scan: Option<Vec<f32>>,
    bounded: Option<BoundedStats>,
}

impl Scores<'_> {
    /// The vision term's scores, mean and slope: S, μ_S and α (the paper's), or with
    /// extents T, μ_T and α/D.
    fn vision(&self, alpha: f64) -> (Option<&[u16]>, f64, f64) {
        let alpha = self.term.as_ref().map_or(alpha, VisionTerm::alpha);
        match &self.extent_scores {
            Some(t) => (Some(t.as_slice()), self.extent_mean, alpha),
            None => (self.label_scores.as_deref(), self.label_mean, alpha),
        }
    }

    fn terms(&self, query: &Query) -> HypothesisScores<'_> {
        let (scores, mean_score, alpha) = self.vision(query.alpha);
        HypothesisScores {
            scores,
            mean_score,
            alpha,
            scan: self.scan.as_deref(),
            lambda: query.lambda,
        }
    }

    /// log σ(α(s − μ)) of the vision term at score `s`.
    fn vision_log_likelihood(&self, alpha: f64, s: u32) -> f64 {
        let (_, mean, alpha) = self.vision(alpha);
        vision_log_likelihood(s as f64, mean, alpha)
    }
}

fn score_hypotheses<'p>(
    prepared: &'p PreparedMap,
    query: &Query,
    inputs: &Inputs,
    hypotheses: &[Pose2f],
    timings: &mut Timings,
) -> Result<Scores<'p>> {
    let t = Instant::now();
    let term = if inputs.needs_vision() {
        Some(VisionTerm::new(
            prepared,
            query.visibility,
            &inputs.resolved,
            &inputs.labels,
            query.alpha,
            &query.extent,
        )?)
    } else {
        None
    };
    let mut scores = Scores {
        term,
        label_scores: None,
        label_mean: 0.0,
        extent_scores: None,
        extent_mean: 0.0,
        scan: None,
        bounded: None,
    };
    if let Some(term) = &scores.term {
        let (s, t) = term.label_and_scores_until(hypotheses, &query.cancel);
        query.cancel.check("the localization")?;
        scores.label_mean = mean_score(&s);
        scores.label_scores = Some(s);
        scores.extent_mean = t.as_deref().map_or(0.0, mean_score);
        scores.extent_scores = t;
    }
    timings.vision_ms = ms(t);
    let t = Instant::now();
    (scores.scan, scores.bounded) = scan_scores(query, inputs, &scores, hypotheses)?;
    query.cancel.check("the localization")?;
    timings.scan_ms = ms(t);
    Ok(scores)
}

/// log p(Z_s|x) per hypothesis: every one, or in bounded fused mode only those whose
/// vision level can still reach the best fused values (the rest −∞).
fn scan_scores(
    query: &Query,
    inputs: &Inputs,
    scores: &Scores,
    hypotheses: &[Pose2f],
) -> Result<(Option<Vec<f32>>, Option<BoundedStats>)> {
    let cancel = &query.cancel;
    let Some(scan) = &inputs.prepared_scan else {
        return Ok((None, None));
    };
    let (vision_scores, vision_mean, vision_alpha) = scores.vision(query.alpha);
    // The basins rank every hypothesis by its scan term, so they need all of them.
    let every = query.exhaustive || searched_by(query, inputs) == Search::Basins;
    let Some(vision_scores) =
        vision_scores.filter(|_| inputs.objective == Objective::Fused && !every)
    else {
        return Ok((
            Some(scan_log_likelihoods_until(scan, hypotheses, cancel)),
            None,
        ));
    };
    let max = vision_scores.par_iter().copied().max().unwrap_or(0);
    let vision: Vec<f64> = (0..=max)
        .map(|v| vision_log_likelihood(v as f64, vision_mean, vision_alpha))
        .collect();
    let (mut values, mut stats) = bounded_fused_scan(
        scan,
        hypotheses,
        vision_scores,
        &vision,
        query.lambda,
        CANDIDATES,
        cancel,
    );
    cancel.check("the localization")?;
    if query.heatmap_cell_m.is_some() || query.layers {
        stats.computed_for_display =
            fill_for_display(scan, hypotheses, &mut values, DISPLAY_STRIDE, cancel);
    }
    Ok((Some(values), Some(stats)))
}

/// The global estimate (the paper's answer) from the hypotheses' log-likelihoods `ll`, with
/// the sampling floor of its covariance.
fn choose_estimate(
    prepared: &PreparedMap,
    query: &Query,
    inputs: &Inputs,
    scores: &Scores,
    hypotheses: &[Pose2f],
    ll: &[f64],
) -> Result<(Estimate, Covariance)> {
    let objective = inputs.objective;
    let (vision_scores, _, _) = scores.vision(query.alpha);
    // Vision: the rescore stage scores label sets with more rays; with extents the paper's
    // tie average over T is the default, since rescoring sets would drop the extents.
    let estimator = query.estimator.unwrap_or(match objective {
        Objective::Vision if scores.extent_scores.is_some() => Estimator::Ties,
        Objective::Vision => Estimator::Rescore,
        Objective::Scan | Objective::Fused => Estimator::Argmax,
    });
    // Fused: the modes weigh candidates by the untempered p(Z|x)·p(Z_s|x).
    let untempered = |i: usize| {
        let v = vision_scores.map_or(0.0, |s| {
            scores.vision_log_likelihood(query.alpha, s[i] as u32)
        });
        v + scores.scan.as_ref().map_or(0.0, |s| s[i] as f64)
    };
    let rescored = match (estimator, vision_scores) {
        (Estimator::Rescore, Some(s)) => {
            Some(rescore_near_ties(prepared, query, inputs, s, hypotheses))
        }
        (Estimator::Rescore, None) => {
            return Err(Error::invalid(
                "the rescore estimator is a vision estimator: it needs detections",
            ));
        }
        _ => None,
    };
    let options = EstimateOptions {
        estimator,
        sampling_floor: Covariance::sampling_floor(
            prepared.space.area_m2(),
            hypotheses.len(),
            METRES_PER_RAD,
        ),
        mode_log_weight: (objective == Objective::Fused)
            .then_some(&untempered as &(dyn Fn(usize) -> f64 + Sync)),
        rescored: rescored.as_ref(),
    };
    let mut est = estimate(hypotheses, ll, &options).expect("at least one hypothesis");
    if objective == Objective::Vision && !inputs.warnings.is_empty() {
        est.ambiguous = true;
    }
    Ok((est, options.sampling_floor))
}

/// The rescore estimator's stage: the near-ties rescored with more exact rays per camera,
/// walls occluding, under the detection model.
fn rescore_near_ties(
    prepared: &PreparedMap,
    query: &Query,
    inputs: &Inputs,
    scores: &[u16],
    hypotheses: &[Pose2f],
) -> Rescored {
    let p = &query.rescore;
    let candidates = rescore_candidates(scores, p.levels, p.max_candidates);
    let mut rig = prepared.rig.clone();
    for c in &mut rig.cameras {
        c.rays = p.rays_per_camera.max(2);
    }
    let rays = RigRays::from(&rig);
    let vis = prepared.occluded.as_deref().unwrap_or(&prepared.exact);
    let poses: Vec<Pose2f> = candidates.iter().map(|&i| hypotheses[i]).collect();
    let log_likelihood = rescore(
        vis,
        &rays,
        &inputs.resolved.labels,
        &inputs.labels.footprint_labels_excluding(&inputs.excluded),
        &p.model,
        &poses,
    );
    Rescored {
        candidates,
        log_likelihood,
    }
}

/// Scan and fused modes: the estimate and the next modes' best members refined on the
/// continuous pose with the vision term held, and the modes re-weighed by their optima.
fn refine(
    prepared: &PreparedMap,
    query: &Query,
    inputs: &Inputs,
    scores: &Scores,
    mut est: Estimate,
    competitors: usize,
) -> (Estimate, Option<Refinement>) {
    let (Some(_), Some(scan), Some(field), true) = (
        &inputs.prepared_scan,
        &query.scan,
        &prepared.field,
        query.refine,
    ) else {
        return (est, None);
    };
    let continuous = ContinuousScan::new(scan, &query.scan_model, query.refine_params.max_beams);
    // The vision term held during refinement: S, or T with extents.
    let score_at = |p: Pose2f| -> u32 { scores.term.as_ref().expect("a vision term").score_at(p) };
    let vision_of = |s: u32| scores.vision_log_likelihood(query.alpha, s);
    let refine_inputs = RefineInputs {
        objective: inputs.objective,
        field,
        scan: &continuous,
        params: &query.refine_params,
        score_at: scores
            .term
            .as_ref()
            .map(|_| &score_at as &(dyn Fn(Pose2f) -> u32 + Sync)),
        vision_of: &vision_of,
        lambda: query.lambda,
        floor: Covariance::ZERO,
    };
    let refinement = refine_estimate(&refine_inputs, &est, competitors);
    if let Some(r) = &refinement {
        let optima = refined_optima(&est, r);
        est.reweigh_modes(&optima);
    }
    (est, refinement)
}

/// What the stages produced, before it becomes a [`Localization`].
struct Stages<'p> {
    search: Search,
    branch_bound: Option<BranchBoundStats>,
    inputs: Inputs,
    scores: Scores<'p>,
    estimate: Estimate,
    refinement: Option<Refinement>,
    sampling_floor: Covariance,
    hypotheses: usize,
    heatmap: Option<Heatmap>,
    layers: Option<Layers>,
}

impl Stages<'_> {
    /// The answer: the refined pose or the estimate, its mode, ambiguity and covariance,
    /// and what the map predicts there.
    fn answer(
        self,
        prepared: &PreparedMap,
        query: &Query,
        mut timings: Timings,
        t_total: Instant,
    ) -> Localization {
        let Stages {
            inputs,
            scores,
            estimate: est,
            refinement,
            ..
        } = self;
        let labels = &inputs.labels;
        let names = |ids: &Vec<LabelId>| {
            ids.iter()
                .map(|&i| labels.name(i).to_string())
                .collect::<Vec<_>>()
        };
        let answer = refinement.as_ref().map_or(est.pose, |r| r.pose);
        let answer_mode = match &refinement {
            Some(r) => answer_mode(&est, r, est.ties == self.hypotheses && self.hypotheses > 1),
            None => AnswerMode {
                chosen: est.chosen_mode,
                ambiguous: est.ambiguous,
                same_optimum: est.chosen_mode.into_iter().collect(),
            },
        };
        let mode_covariance = refinement.as_ref().map_or(est.covariance, |r| r.covariance);
        let covariance = answer_covariance(
            &est,
            &answer_mode,
            answer,
            mode_covariance,
            self.sampling_floor,
        );
        let vis = prepared.visibility(query.visibility);
        let simulated = simulated_labels(vis, &prepared.rays, labels, answer);
        let score_at_estimate = inputs
            .needs_vision()
            .then(|| consistency_score_of_sets(&inputs.resolved.labels, &simulated));
        timings.total_ms = ms(t_total);
        let resolved = &inputs.resolved;
        Localization {
            objective: inputs.objective,
            hypotheses: self.hypotheses,
            seed: query.seed,
            max_score: scores
                .label_scores
                .as_ref()
                .map(|s| s.iter().copied().max().unwrap_or(0) as u32),
            mean_score: scores.label_scores.as_ref().map(|_| scores.label_mean),
            score_at_estimate,
            recognized: resolved.labels.iter().map(names).collect(),
            unmatched: resolved.unmatched.clone(),
            excluded: resolved.excluded.clone(),
            simulated_at_estimate: simulated.iter().map(names).collect(),
            scan_beams_used: inputs.prepared_scan.as_ref().map(|s| s.beams_used()),
            extent: match (
                scores.term.and_then(VisionTerm::into_extent),
                &scores.extent_scores,
            ) {
                (Some(obs), Some(t)) => Some(super::extents::outcome(
                    obs,
                    t,
                    scores.extent_mean,
                    prepared,
                    resolved,
                    labels,
                    answer,
                )),
                _ => None,
            },
            heatmap: self.heatmap,
            layers: self.layers,
            estimate: est,
            refinement,
            bounded: scores.bounded,
            search: self.search,
            branch_bound: self.branch_bound,
            warnings: inputs.warnings,
            chosen_mode: answer_mode.chosen,
            ambiguous: answer_mode.ambiguous,
            covariance,
            mode_covariance,
            timings,
        }
    }
}

/// The answer's covariance: its mode's (`mode_covariance`) unless the answer is ambiguous
/// and answers one mode (`argmax`, `cluster`, refined); then its mode's plus the other
/// modes' second moment about the answer weighted by their shares,
/// Σ = Σ_own + Σ_k w_k (Σ_k + d_k d_kᵀ) over every other mode k (members' covariance
/// floored by the sampling resolution, d_k from the answer; [`Covariance::of_mixture`]).
/// That is the error's second moment under the modes with the answer's own counted in
/// full, so it is never tighter than its mode's. An answer in the wrong one of two twins is
/// then still honest about its error, and nav2's AMCL, initialised from it, spreads over
/// both. `ties` and `rescore` average over every candidate, and their covariance, the
/// candidates' about that average, spans the modes already.
fn answer_covariance(
    est: &Estimate,
    answer_mode: &AnswerMode,
    answer: Pose2,
    mode_covariance: Covariance,
    floor: Covariance,
) -> Covariance {
    let one_mode = matches!(est.estimator, Estimator::Argmax | Estimator::Cluster);
    if !answer_mode.ambiguous || answer_mode.chosen.is_none() || !one_mode {
        return mode_covariance;
    }
    // The reported modes are among every mode's moments, with the same centres.
    let own: Vec<_> = answer_mode
        .same_optimum
        .iter()
        .map(|&k| est.modes[k].pose)
        .collect();
    let others = || {
        est.mode_moments
            .iter()
            .filter(|(_, centre, _)| !own.contains(centre))
    };
    let share: f64 = others().map(|(w, _, _)| w).sum();
    let spread = Covariance::of_mixture(
        others().map(|&(w, centre, c)| (w, centre, c.plus(&floor))),
        answer,
    );
    mode_covariance.plus(&spread.scaled(share))
}

/// Heatmaps in bounded fused mode: the scan term of every this-many-th hypothesis is
/// computed for display (the estimate never needs them).
pub const DISPLAY_STRIDE: usize = 8;
/// The lever arm relating heading to position in the sampling floor: 1 rad ≈ 2 m
/// (a heading error of δθ moves what is seen 2 m away by 2·δθ).
pub const METRES_PER_RAD: f64 = 2.0;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Localization {
    /// The answer: the refined pose when refined, else the global estimate.
    pub fn pose(&self) -> Pose2 {
        self.refinement
            .as_ref()
            .map_or(self.estimate.pose, |r| r.pose)
    }

    /// The global step's pose (the paper's answer).
    pub fn global_pose(&self) -> Pose2 {
        self.estimate.pose
    }

    /// The answer's covariance over (x, y, θ): its mode's, or when the answer is ambiguous
    /// every mode's mixture about it.
    pub fn covariance(&self) -> Covariance {
        self.covariance
    }

    /// The covariance of the answer's mode alone: the refinement's, else the global
    /// estimate's.
    pub fn mode_covariance(&self) -> Covariance {
        self.mode_covariance
    }

    /// The mode the answer lies in (an index into `estimate.modes`): the global estimate's,
    /// or the mode whose refinement won.
    pub fn chosen_mode(&self) -> Option<usize> {
        self.chosen_mode
    }

    /// Whether the answer may be the wrong one of several modes.
    pub fn ambiguous(&self) -> bool {
        self.ambiguous
    }
}
