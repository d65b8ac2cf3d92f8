//! One VLG-Loc query end to end ([`localize`]): resolve the observation, sample the seeded
//! hypotheses, score them, estimate, and build the heatmap.

use super::layers::{Layers, build_layers};
use super::{PreparedMap, Query};
use crate::geometry::Pose2;
use crate::likelihood::Mode;
use crate::likelihood::scan::PreparedScan;
use crate::likelihood::vision::ObservationMasks;
use crate::map::{FootprintMap, LabelId};
use crate::mcl::estimate::{Estimate, Estimator, estimate};
use crate::mcl::heatmap::Heatmap;
use crate::mcl::scoring::{HypothesisScores, mean_score, scan_log_likelihoods_until};
use crate::observation::ResolvedDetections;
use crate::visibility::simulated_labels;
use crate::{Error, Result};
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    pub sample_ms: f64,
    pub vision_ms: f64,
    pub scan_ms: f64,
    pub estimate_ms: f64,
    pub heatmap_ms: f64,
    /// Building [`Layers`], when asked for.
    pub layers_ms: f64,
    pub total_ms: f64,
}

/// What a localization found, and why.
#[derive(Clone, Debug, Serialize)]
pub struct Localization {
    pub mode: Mode,
    pub estimate: Estimate,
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

pub fn localize(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    query: &Query,
) -> Result<Localization> {
    let t_total = Instant::now();
    let mode = query.resolved_mode()?;
    query.check_limits()?;
    super::extents::check_limits(query)?;
    if let Some(c) = query.heatmap_cell_m {
        Heatmap::dimensions(prepared.bounds, c, query.limits.max_heatmap_cells)?;
    }
    let cancel = &query.cancel;
    let labels = footprints.label_table();
    if labels.footprint_label.len() != prepared.n_footprints {
        return Err(Error::invalid(
            "the footprints changed shape since the map was prepared; prepare it again",
        ));
    }
    let excluded = labels.ids_to_exclude(&query.exclude_labels)?;
    let needs_vision = matches!(mode, Mode::Vision | Mode::Fused);
    let needs_scan = matches!(mode, Mode::Scan | Mode::Fused);

    let resolved = match &query.detections {
        Some(d) => ResolvedDetections::resolve(d, &labels, &excluded, prepared.rays.cameras.len())?,
        None if needs_vision => {
            return Err(Error::invalid(format!("{mode} mode needs detections")));
        }
        None => ResolvedDetections::default(),
    };
    if needs_vision && footprints.is_empty() {
        return Err(Error::invalid(format!(
            "{mode} mode needs footprints, and the map has none"
        )));
    }
    let prepared_scan = if needs_scan {
        let scan = query
            .scan
            .as_ref()
            .ok_or_else(|| Error::invalid(format!("{mode} mode needs a scan")))?;
        scan.validate("scan")?;
        let field = prepared.field.as_ref().ok_or_else(|| {
            Error::invalid(format!(
                "{mode} mode needs an occupancy grid (map.yaml) for the scan likelihood"
            ))
        })?;
        Some(PreparedScan::new(field, scan, &query.scan_model))
    } else {
        None
    };

    let mut timings = Timings::default();
    cancel.check("the localization")?;
    let t = Instant::now();
    let hypotheses = prepared.hypotheses(query.hypotheses, query.seed);
    timings.sample_ms = ms(t);

    let vis = prepared.visibility(query.visibility);
    let t = Instant::now();
    let mut extent = None;
    let (scores, mean) = if needs_vision {
        let masks = ObservationMasks::new(&resolved, &labels)?;
        // S; with extents also T = D·S + E + C, which replaces S below (localizer::extents).
        let (s, e) = super::extents::vision_scores(
            vis,
            prepared,
            &resolved,
            &labels,
            &masks,
            query,
            &hypotheses,
        )?;
        extent = e;
        cancel.check("the localization")?;
        let m = mean_score(&s);
        (Some(s), m)
    } else {
        (None, 0.0)
    };
    timings.vision_ms = ms(t);
    let t = Instant::now();
    let scan_ll = prepared_scan
        .as_ref()
        .map(|s| scan_log_likelihoods_until(s, &hypotheses, cancel));
    cancel.check("the localization")?;
    timings.scan_ms = ms(t);

    let t = Instant::now();
    let terms = HypothesisScores {
        scores: scores.as_deref(),
        mean_score: mean,
        alpha: query.alpha,
        scan: scan_ll.as_deref(),
        lambda: query.lambda,
    };
    let terms = super::extents::with_extents(terms, extent.as_ref());
    let ll = terms.all(mode, hypotheses.len());
    let estimator = query.estimator.unwrap_or(match mode {
        Mode::Vision => Estimator::Ties,
        Mode::Scan | Mode::Fused => Estimator::Argmax,
    });
    let est = estimate(&hypotheses, &ll, estimator).expect("at least one hypothesis");
    timings.estimate_ms = ms(t);

    let t = Instant::now();
    let heatmap = query
        .heatmap_cell_m
        .map(|c| Heatmap::max_over_theta(&hypotheses, &ll, prepared.bounds, c));
    timings.heatmap_ms = ms(t);

    let t = Instant::now();
    let layers = query.layers.then(|| {
        build_layers(
            &terms,
            mode,
            &hypotheses,
            &ll,
            prepared.bounds,
            query.limits.max_heatmap_cells,
        )
    });
    timings.layers_ms = ms(t);

    let names = |ids: &Vec<LabelId>| {
        ids.iter()
            .map(|&i| labels.name(i).to_string())
            .collect::<Vec<_>>()
    };
    let simulated = simulated_labels(vis, &prepared.rays, &labels, est.pose);
    let score_at_estimate = needs_vision.then(|| {
        crate::likelihood::vision::consistency_score_of_sets(&resolved.labels, &simulated)
    });
    timings.total_ms = ms(t_total);
    Ok(Localization {
        mode,
        hypotheses: hypotheses.len(),
        seed: query.seed,
        max_score: scores
            .as_ref()
            .map(|s| s.iter().copied().max().unwrap_or(0) as u32),
        mean_score: scores.as_ref().map(|_| mean),
        score_at_estimate,
        recognized: resolved.labels.iter().map(names).collect(),
        unmatched: resolved.unmatched.clone(),
        excluded: resolved.excluded.clone(),
        simulated_at_estimate: simulated.iter().map(names).collect(),
        scan_beams_used: prepared_scan.as_ref().map(|s| s.beams_used()),
        extent: extent.map(|e| super::extents::outcome(e, prepared, &resolved, &labels, est.pose)),
        heatmap,
        layers,
        estimate: est,
        timings,
    })
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Convenience: the estimate's pose.
impl Localization {
    pub fn pose(&self) -> Pose2 {
        self.estimate.pose
    }
}
