//! One VLG-Loc query end to end: resolve the observation, sample the seeded hypotheses,
//! score them, estimate, and build the heatmap.
//!
//! [`PreparedMap`] holds everything that depends only on the map *geometry* (visibility
//! table, likelihood field, sampling region); labels are looked up per query, so relabeling
//! a footprint reuses it.

use crate::geometry::{Aabb, Pose2};
use crate::likelihood::fusion::DEFAULT_LAMBDA;
use crate::likelihood::scan::{LikelihoodField, PreparedScan, ScanModelParams};
use crate::likelihood::vision::{DEFAULT_ALPHA, ObservationMasks};
use crate::map::{FootprintMap, LabelId, LabelTable, MapDir};
use crate::mcl::estimate::{Estimate, Estimator, estimate};
use crate::mcl::heatmap::Heatmap;
use crate::mcl::hypotheses::HypothesisSpace;
use crate::mcl::scoring::{
    HypothesisScores, Mode, consistency_scores, mean_score, scan_log_likelihoods,
};
use crate::observation::{Detections, ResolvedDetections, Scan};
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::{Scene, WallOcclusion};
use crate::visibility::table::{TableConfig, VisibilityTable};
use crate::visibility::{RigRays, Visibility, simulated_labels};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

pub const DEFAULT_HYPOTHESES: usize = 1_000_000;
pub const DEFAULT_HEATMAP_CELL_M: f64 = 0.1;

/// Options of the geometry preprocessing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepareOptions {
    pub table: TableConfig,
    /// Walls occlude the cameras (default off, as in the paper).
    pub walls: Option<WallOcclusion>,
    pub max_occ_dist_m: f64,
    /// Build the fast table (skip it when only exact visibility is wanted).
    pub build_table: bool,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        PrepareOptions {
            table: TableConfig::default(),
            walls: None,
            max_occ_dist_m: ScanModelParams::default().max_occ_dist_m,
            build_table: true,
        }
    }
}

/// A sampled hypothesis set with the (H, seed) it was drawn for.
struct SampledHypotheses {
    count: usize,
    seed: u64,
    poses: Arc<Vec<crate::geometry::Pose2f>>,
}

/// Geometry-dependent precomputation for one map.
pub struct PreparedMap {
    pub rays: RigRays,
    pub exact: Arc<ExactVisibility>,
    pub table: Option<VisibilityTable>,
    pub field: Option<LikelihoodField>,
    pub space: HypothesisSpace,
    /// Extent of the hypothesis region (heatmap bounds).
    pub bounds: Aabb,
    pub n_footprints: usize,
    pub prepare_ms: f64,
    /// The last sampled hypothesis set, (H, seed) → poses: reruns with another mode or label
    /// exclusion (ablations) skip resampling.
    last_hypotheses: std::sync::Mutex<Option<SampledHypotheses>>,
}

impl PreparedMap {
    pub fn new(map: &MapDir, options: &PrepareOptions) -> Result<PreparedMap> {
        let t0 = Instant::now();
        let scene = match (&options.walls, &map.occupancy) {
            (Some(w), Some(grid)) => Scene::with_walls(&map.footprints, grid, *w)?,
            (Some(_), None) => {
                return Err(Error::invalid(
                    "wall occlusion needs an occupancy grid (map.yaml)",
                ));
            }
            (None, _) => Scene::from_footprints(&map.footprints)?,
        };
        let exact = Arc::new(ExactVisibility::new(&scene));
        let space = HypothesisSpace::new(map.occupancy.as_ref(), &map.footprints)?;
        let bounds = match &map.occupancy {
            Some(g) => g.extent(),
            None => map.footprints.aabb(),
        };
        let rays = RigRays::from(&map.rig);
        let max_range = map
            .rig
            .cameras
            .iter()
            .map(|c| c.max_range_m)
            .fold(0.0, f64::max);
        let table = if options.build_table && !map.footprints.is_empty() {
            let in_region = |p: [f64; 2]| space.contains(p);
            Some(VisibilityTable::build(
                &scene,
                exact.clone(),
                bounds,
                &in_region,
                max_range,
                options.table,
            )?)
        } else {
            None
        };
        let field = map
            .occupancy
            .as_ref()
            .map(|g| LikelihoodField::new(g, options.max_occ_dist_m));
        Ok(PreparedMap {
            rays,
            exact,
            table,
            field,
            space,
            bounds,
            n_footprints: map.footprints.footprints.len(),
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
            last_hypotheses: Default::default(),
        })
    }

    /// The H hypotheses of `seed` (a pure function of both; the last set is kept).
    pub fn hypotheses(&self, count: usize, seed: u64) -> Arc<Vec<crate::geometry::Pose2f>> {
        let mut last = self.last_hypotheses.lock().unwrap();
        if let Some(h) = &*last
            && (h.count, h.seed) == (count, seed)
        {
            return h.poses.clone();
        }
        let poses = Arc::new(self.space.sample(count, seed));
        *last = Some(SampledHypotheses {
            count,
            seed,
            poses: poses.clone(),
        });
        poses
    }

    /// The fast table when built, else exact casting.
    pub fn visibility(&self, backend: VisibilityBackend) -> &dyn Visibility {
        match (backend, &self.table) {
            (VisibilityBackend::Fast, Some(t)) => t,
            _ => self.exact.as_ref(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum VisibilityBackend {
    /// The precomputed table (default).
    #[default]
    Fast,
    /// Exact ray casting against the polygons (reference; slower).
    Exact,
}

/// One localization request. Only the observation is required.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Query {
    pub detections: Option<Detections>,
    pub scan: Option<Scan>,
    /// Inferred when absent: fused with both observations, scan with a scan only, else vision.
    pub mode: Option<Mode>,
    pub hypotheses: usize,
    pub seed: u64,
    /// Labels removed from the observation (the paper's "without snack" ablation).
    pub exclude_labels: Vec<String>,
    /// `ties` for vision, `argmax` for scan and fused when absent.
    pub estimator: Option<Estimator>,
    pub alpha: f64,
    pub lambda: f64,
    pub scan_model: ScanModelParams,
    pub visibility: VisibilityBackend,
    /// Heatmap cell size; `None` for no heatmap.
    pub heatmap_cell_m: Option<f64>,
    /// Also keep [`Layers`]: every term's heatmap and the best hypotheses (for recordings).
    pub layers: bool,
}

impl Default for Query {
    fn default() -> Self {
        Query {
            detections: None,
            scan: None,
            mode: None,
            hypotheses: DEFAULT_HYPOTHESES,
            seed: 0,
            exclude_labels: vec![],
            estimator: None,
            alpha: DEFAULT_ALPHA,
            lambda: DEFAULT_LAMBDA,
            scan_model: ScanModelParams::default(),
            visibility: VisibilityBackend::Fast,
            heatmap_cell_m: Some(DEFAULT_HEATMAP_CELL_M),
            layers: false,
        }
    }
}

impl Query {
    pub fn resolved_mode(&self) -> Result<Mode> {
        match (self.mode, &self.detections, &self.scan) {
            (Some(m), _, _) => Ok(m),
            (None, Some(_), Some(_)) => Ok(Mode::Fused),
            (None, None, Some(_)) => Ok(Mode::Scan),
            (None, Some(_), None) => Ok(Mode::Vision),
            (None, None, None) => Err(Error::invalid(
                "nothing to localize with: give detections, a scan, or both",
            )),
        }
    }
}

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

/// How many of the best hypotheses [`Layers`] keeps.
pub const LAYER_PARTICLES: usize = 2000;
/// Heatmap cell of [`Layers`], metres: coarse enough to stay small in a recording.
pub const LAYER_HEATMAP_CELL_M: f64 = 0.1;

/// The evidence behind an estimate, for display: each likelihood term's heatmap and the best
/// hypotheses under the query's mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Layers {
    /// log p(Z|x), log p(Z_s|x) and the fused log-likelihood, whichever the mode computed,
    /// each maximised over θ.
    pub heatmaps: Vec<(Mode, Heatmap)>,
    /// At most [`LAYER_PARTICLES`] hypotheses with their log-likelihood, best first.
    pub top_hypotheses: Vec<(Pose2, f64)>,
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
    #[serde(skip)]
    pub heatmap: Option<Heatmap>,
    #[serde(skip)]
    pub layers: Option<Layers>,
    pub timings: Timings,
}

/// Resolve `--exclude-label` names, rejecting ones the map does not have.
pub fn excluded_label_ids(labels: &LabelTable, names: &[String]) -> Result<Vec<LabelId>> {
    names
        .iter()
        .map(|n| {
            labels.id(n.trim()).ok_or_else(|| {
                Error::invalid(format!(
                    "cannot exclude label {n:?}: the map has no such label (labels: {})",
                    labels.labels.join(", ")
                ))
            })
        })
        .collect()
}

pub fn localize(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    query: &Query,
) -> Result<Localization> {
    let t_total = Instant::now();
    let mode = query.resolved_mode()?;
    if query.hypotheses == 0 {
        return Err(Error::invalid("hypotheses must be at least 1"));
    }
    if let Some(c) = query.heatmap_cell_m {
        Heatmap::check_cell(c)?;
    }
    let labels = footprints.label_table();
    if labels.footprint_label.len() != prepared.n_footprints {
        return Err(Error::invalid(
            "the footprints changed shape since the map was prepared; prepare it again",
        ));
    }
    let excluded = excluded_label_ids(&labels, &query.exclude_labels)?;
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
    let t = Instant::now();
    let hypotheses = prepared.hypotheses(query.hypotheses, query.seed);
    timings.sample_ms = ms(t);

    let vis = prepared.visibility(query.visibility);
    let t = Instant::now();
    let (scores, mean) = if needs_vision {
        let masks = ObservationMasks::new(&resolved, &labels)?;
        let s = consistency_scores(vis, &prepared.rays, &masks, &hypotheses);
        let m = mean_score(&s);
        (Some(s), m)
    } else {
        (None, 0.0)
    };
    timings.vision_ms = ms(t);
    let t = Instant::now();
    let scan_ll = prepared_scan
        .as_ref()
        .map(|s| scan_log_likelihoods(s, &hypotheses));
    timings.scan_ms = ms(t);

    let t = Instant::now();
    let terms = HypothesisScores {
        scores: scores.as_deref(),
        mean_score: mean,
        alpha: query.alpha,
        scan: scan_ll.as_deref(),
        lambda: query.lambda,
    };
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
    let layers = query
        .layers
        .then(|| build_layers(&terms, mode, &hypotheses, &ll, prepared.bounds));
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
        heatmap,
        layers,
        estimate: est,
        timings,
    })
}

fn build_layers(
    terms: &HypothesisScores,
    mode: Mode,
    hypotheses: &[crate::geometry::Pose2f],
    ll: &[f64],
    bounds: Aabb,
) -> Layers {
    let cell = LAYER_HEATMAP_CELL_M;
    let heatmaps = [Mode::Vision, Mode::Scan, Mode::Fused]
        .into_par_iter()
        .filter(|m| match m {
            Mode::Vision => terms.scores.is_some(),
            Mode::Scan => terms.scan.is_some(),
            Mode::Fused => terms.scores.is_some() && terms.scan.is_some(),
        })
        .map(|m| {
            let heatmap = match (m, terms.scores) {
                _ if m == mode => Heatmap::max_over_theta(hypotheses, ll, bounds, cell),
                // log σ(α(S − μ_S)) is increasing in S: maximise S, then map the cells.
                (Mode::Vision, Some(scores)) if terms.alpha > 0.0 => {
                    let s: Vec<f64> = scores.iter().map(|&v| v as f64).collect();
                    let mut h = Heatmap::max_over_theta(hypotheses, &s, bounds, cell);
                    for v in h.values.iter_mut().filter(|v| v.is_finite()) {
                        *v = crate::likelihood::vision::vision_log_likelihood(
                            *v,
                            terms.mean_score,
                            terms.alpha,
                        );
                    }
                    h
                }
                _ => {
                    let term = terms.all(m, hypotheses.len());
                    Heatmap::max_over_theta(hypotheses, &term, bounds, cell)
                }
            };
            (m, heatmap)
        })
        .collect();
    // The best k: per chunk in parallel, then among the chunks' best.
    let best_first = |a: &usize, b: &usize| ll[*b].total_cmp(&ll[*a]);
    let k = LAYER_PARTICLES;
    let top_k = |mut v: Vec<usize>| {
        if v.len() > k {
            v.select_nth_unstable_by(k, best_first);
            v.truncate(k);
        }
        v
    };
    let chunk = (1 << 16).max(k);
    let candidates: Vec<usize> = (0..hypotheses.len().div_ceil(chunk))
        .into_par_iter()
        .flat_map_iter(|c| top_k((c * chunk..((c + 1) * chunk).min(hypotheses.len())).collect()))
        .collect();
    let mut order = top_k(candidates);
    order.sort_unstable_by(best_first);
    Layers {
        heatmaps,
        top_hypotheses: order
            .into_iter()
            .map(|i| (Pose2::from(hypotheses[i]), ll[i]))
            .collect(),
    }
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

/// One row of `vlgloc score`: the terms of the likelihood at a given pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseScore {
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
pub fn score_poses(
    footprints: &FootprintMap,
    prepared: &PreparedMap,
    detections: &Detections,
    scan: Option<&Scan>,
    poses: &[Pose2],
    query: &Query,
) -> Result<Vec<PoseScore>> {
    let labels = footprints.label_table();
    let excluded = excluded_label_ids(&labels, &query.exclude_labels)?;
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
        .map(|((pose, sim), s)| PoseScore {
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

/// A key that changes exactly when what [`PreparedMap`] depends on changes: footprint
/// geometry (not labels), the rig and the occupancy grid. Relabeling keeps the key.
pub fn geometry_key(map: &MapDir, options: &PrepareOptions) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for f in &map.footprints.footprints {
        for poly in &f.polygons {
            for ring in poly.rings() {
                ring.len().hash(&mut h);
                for p in ring {
                    p[0].to_bits().hash(&mut h);
                    p[1].to_bits().hash(&mut h);
                }
            }
        }
        0xF00Du16.hash(&mut h);
    }
    serde_json::to_string(&map.rig)
        .unwrap_or_default()
        .hash(&mut h);
    serde_json::to_string(options)
        .unwrap_or_default()
        .hash(&mut h);
    if let Some(g) = &map.occupancy {
        (g.width, g.height, g.resolution_m.to_bits()).hash(&mut h);
        g.origin.iter().for_each(|o| o.to_bits().hash(&mut h));
        g.cells.hash(&mut h);
    }
    h.finish()
}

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
        error_m: ground_truth.map(|g| est.distance_m(&g)),
        error_rad: ground_truth.map(|g| crate::geometry::wrap_angle(est.theta - g.theta).abs()),
    }
}
