//! `vlgloc eval`: every method on every selected frame of a dataset, on the same seeded
//! hypotheses, scored with the paper's metrics.
//!
//! Per frame i (its index in `frames.jsonl`), the hypotheses are
//! `HypothesisSpace::sample(H, seed + i)`: MCL (the scan likelihood alone, argmax), VO (the
//! vision likelihood alone, the average of the tied maxima) and VS (fused, argmax) all score
//! exactly that set, as do VO-ext and VS-ext (the same with the detections' extents,
//! [`vlgloc_core::likelihood::extent`]; VO and VS ignore extents), through [`vlgloc_core::localizer::localize()`] as `vlgloc localize` would. CBGL
//! draws its `dl × area` positions from the same space with the same seed.
//!
//! The paper's methods use the paper's estimators and sampled answers whatever the
//! localizer's defaults. [`Method::ANSWERS`] are the localizer's default answers on the same
//! hypotheses (refined MCL and VS, the `rescore` vision estimator), each frame with its
//! covariance, so the evaluation also checks how often the truth lies inside the answer's
//! 3-σ ellipsoid.

use crate::baselines::cbgl::{Cbgl, CbglMap, CbglParams};
use crate::eval::drives::TrackReport;
use crate::eval::metrics::{Stats, success};
use crate::eval::table_cell::auto_table_cell_m;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;
use vlgloc_core::geometry::Pose2;
use vlgloc_core::likelihood::Objective;
use vlgloc_core::localizer::{
    self, ExcludeMode, PrepareOptions, PreparedMap, Query, TrackStep, TrackingOptions,
    VisibilityBackend, removed_footprints,
};
use vlgloc_core::map::MapDir;
use vlgloc_core::mcl::covariance::{Covariance, ELLIPSE_SIGMAS};
use vlgloc_core::mcl::estimate::Estimator;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;

/// The methods of the paper's table, and the localizer's default answers beside them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Scan likelihood alone on the hypotheses, argmax.
    Mcl,
    /// CBGL: CAER ranking of panoramic virtual scans, ICP refinement.
    Cbgl,
    /// VLG-Loc vision only.
    Vo,
    /// VLG-Loc vision + scan.
    Vs,
    /// MCL's argmax refined on the continuous pose (the localizer's scan-mode answer).
    MclRefined,
    /// Vision only with the `rescore` estimator (the localizer's vision-mode answer).
    VoRescore,
    /// VS's argmax refined on the continuous pose (the localizer's fused-mode answer).
    VsRefined,
    /// Tracking ([`crate::eval::drives`]) with the vision likelihood alone.
    TrackVo,
    /// Tracking with vision and scan fused.
    TrackVs,
    /// Tracking with the scan likelihood alone (AMCL on the likelihood field).
    TrackMcl,
    /// Tracking with the vision likelihood scoring each label's extent in the image too.
    TrackVoExt,
    /// Tracking with vision (extents too) and scan fused.
    TrackVsExt,
    /// VO with each label's extent in the image.
    VoExt,
    /// VS with each label's extent in the image.
    VsExt,
}

impl Method {
    /// The paper's methods (its table's rows).
    pub const ALL: [Method; 4] = [Method::Mcl, Method::Cbgl, Method::Vo, Method::Vs];
    /// The localizer's default answers, beyond the paper.
    pub const ANSWERS: [Method; 3] = [Method::MclRefined, Method::VoRescore, Method::VsRefined];
    /// VO and VS with extents, and the same without.
    pub const EXTENT: [Method; 4] = [Method::Vo, Method::VoExt, Method::Vs, Method::VsExt];
    /// Tracking over the drive, beyond the paper.
    pub const TRACKING: [Method; 5] = [
        Method::TrackVo,
        Method::TrackVoExt,
        Method::TrackVs,
        Method::TrackVsExt,
        Method::TrackMcl,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Method::Mcl => "MCL",
            Method::Cbgl => "CBGL",
            Method::Vo => "VLG-Loc (VO)",
            Method::Vs => "VLG-Loc (VS)",
            Method::MclRefined => "MCL refined",
            Method::VoRescore => "VLG-Loc (VO) rescore",
            Method::VsRefined => "VLG-Loc (VS) refined",
            Method::TrackVo => "tracking (VO)",
            Method::TrackVs => "tracking (VS)",
            Method::TrackMcl => "tracking (MCL)",
            Method::TrackVoExt => "tracking (VO-ext)",
            Method::TrackVsExt => "tracking (VS-ext)",
            Method::VoExt => "VLG-Loc (VO-ext)",
            Method::VsExt => "VLG-Loc (VS-ext)",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Mcl => "mcl",
            Method::Cbgl => "cbgl",
            Method::Vo => "vo",
            Method::Vs => "vs",
            Method::MclRefined => "mcl-refined",
            Method::VoRescore => "vo-rescore",
            Method::VsRefined => "vs-refined",
            Method::TrackVo => "track-vo",
            Method::TrackVs => "track-vs",
            Method::TrackMcl => "track-mcl",
            Method::TrackVoExt => "track-vo-ext",
            Method::TrackVsExt => "track-vs-ext",
            Method::VoExt => "vo-ext",
            Method::VsExt => "vs-ext",
        }
    }

    /// The paper's method an answer improves on (itself for the paper's methods; tracking
    /// counts as the single-shot method whose likelihood it weights by).
    pub fn paper_method(self) -> Method {
        match self {
            Method::MclRefined | Method::TrackMcl => Method::Mcl,
            Method::VoRescore | Method::TrackVo | Method::VoExt | Method::TrackVoExt => Method::Vo,
            Method::VsRefined | Method::TrackVs | Method::VsExt | Method::TrackVsExt => Method::Vs,
            m => m,
        }
    }

    pub fn needs_detections(self) -> bool {
        matches!(self.paper_method(), Method::Vo | Method::Vs)
    }

    pub fn needs_scan(self) -> bool {
        !matches!(self.paper_method(), Method::Vo)
    }

    /// The localizer's mode, estimator and refinement of this method (`None` for CBGL and
    /// tracking): the paper's estimators and sampled answers for its methods, the
    /// localizer's defaults for the answers.
    fn localizer_settings(self) -> Option<(Objective, Option<Estimator>, bool)> {
        match self {
            Method::Cbgl
            | Method::TrackVo
            | Method::TrackVs
            | Method::TrackMcl
            | Method::TrackVoExt
            | Method::TrackVsExt => None,
            Method::Mcl => Some((Objective::Scan, Some(Estimator::Argmax), false)),
            Method::Vo => Some((Objective::Vision, Some(Estimator::Ties), false)),
            Method::Vs => Some((Objective::Fused, Some(Estimator::Argmax), false)),
            Method::MclRefined => Some((Objective::Scan, None, true)),
            Method::VoRescore => Some((Objective::Vision, None, true)),
            Method::VsRefined => Some((Objective::Fused, None, true)),
            // The paper's estimators, on the score with extents.
            Method::VoExt => Some((Objective::Vision, Some(Estimator::Ties), false)),
            Method::VsExt => Some((Objective::Fused, Some(Estimator::Argmax), false)),
        }
    }

    /// The likelihood a tracking method weights its particles by (`None`: single-shot).
    pub fn tracking_objective(self) -> Option<Objective> {
        match self {
            Method::TrackVo | Method::TrackVoExt => Some(Objective::Vision),
            Method::TrackVs | Method::TrackVsExt => Some(Objective::Fused),
            Method::TrackMcl => Some(Objective::Scan),
            _ => None,
        }
    }

    /// Whether the method uses the detections' extents (the others ignore them).
    pub fn uses_extents(self) -> bool {
        matches!(
            self,
            Method::VoExt | Method::VsExt | Method::TrackVoExt | Method::TrackVsExt
        )
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSettings {
    pub hypotheses: usize,
    pub seed: u64,
    /// Evaluate this many frames, evenly spaced along the dataset (`None`: all).
    pub frames: Option<usize>,
    pub alpha: f64,
    pub lambda: f64,
    pub cbgl: CbglParams,
    /// Visibility table cell size (`None`: from the free area, see [`auto_table_cell_m`]).
    pub table_cell_m: Option<f64>,
    /// The extent likelihood's parameters (VO-ext, VS-ext).
    #[serde(default)]
    pub extent: vlgloc_core::likelihood::extent::ExtentParams,
    /// Fused tracking's λ and the estimate's mode-switch ratio (`None`: those of
    /// [`TrackingOptions`]; tracking does not use `lambda`, the global step's).
    #[serde(default)]
    pub tracking_lambda: Option<f64>,
    #[serde(default)]
    pub mode_switch_ratio: Option<f64>,
    /// Tracking's motion noise (`None`: the dataset's declared odometry noise, else nav2's
    /// defaults; [`crate::eval::drives::motion_noise_for`]).
    #[serde(default)]
    pub odometry_noise: Option<vlgloc_core::mcl::particle_filter::MotionNoise>,
    /// Global hypotheses a lost tracking filter scores to draw its injected ones from
    /// (`None`: [`vlgloc_core::mcl::particle_filter::RecoveryParams`]' default; 0: uniformly, as AMCL).
    #[serde(default)]
    pub recovery_proposals: Option<usize>,
    /// Tracking's vision likelihood (`None`: the mode's default,
    /// [`TrackingOptions::resolved_vision_likelihood`]).
    #[serde(default)]
    pub vision_likelihood: Option<vlgloc_core::localizer::VisionLikelihood>,
    /// The camera model's temperature in vision-only tracking (`None`:
    /// [`vlgloc_core::localizer::tracker::DETECTION_TEMPERATURE`]).
    #[serde(default)]
    pub detection_temperature: Option<f64>,
    /// Tracking starts around each run's first ground truth with nav2's initial covariance
    /// ([`vlgloc_core::localizer::tracker::START_SIGMA`]), not from the global hypotheses.
    #[serde(default)]
    pub tracking_from_truth: bool,
    /// How the refined methods search (`vs-refined`, `mcl-refined`): sampled by default, the
    /// search docs/results.md's tables measure; the paper's methods always sample.
    #[serde(default)]
    pub search: vlgloc_core::localizer::Search,
}

impl Default for EvalSettings {
    fn default() -> Self {
        EvalSettings {
            hypotheses: 200_000,
            seed: 0,
            frames: None,
            alpha: vlgloc_core::likelihood::vision::DEFAULT_ALPHA,
            lambda: vlgloc_core::likelihood::fusion::DEFAULT_LAMBDA,
            cbgl: CbglParams::default(),
            table_cell_m: None,
            extent: Default::default(),
            tracking_lambda: None,
            mode_switch_ratio: None,
            odometry_noise: None,
            recovery_proposals: None,
            vision_likelihood: None,
            detection_temperature: None,
            tracking_from_truth: false,
            search: Default::default(),
        }
    }
}

/// One method on one frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameResult {
    pub frame: String,
    pub index: usize,
    pub method: Method,
    pub estimate: Pose2,
    pub ground_truth: Pose2,
    pub e_trans: f64,
    pub e_rot: f64,
    /// Hypotheses tied at the maximum (vision: the tie set averaged; tracking: the particles).
    pub ties: usize,
    pub time_ms: f64,
    /// The answer's covariance over (x, y, θ) (every method but CBGL).
    pub covariance: Option<Covariance>,
    /// The truth's Mahalanobis distance from the estimate under `covariance` (infinite when
    /// the covariance is singular).
    pub mahalanobis: Option<f64>,
    /// The same under the covariance of the answer's mode alone (differs from
    /// `mahalanobis` only for ambiguous answers, whose covariance spans their modes).
    pub mode_mahalanobis: Option<f64>,
    /// Whether the answer said it may be the wrong one of several modes (every method but
    /// CBGL).
    pub ambiguous: Option<bool>,
}

impl FrameResult {
    /// Whether the truth lies inside the answer's 3-σ ellipsoid over (x, y, θ).
    pub fn inside_3_sigma(&self) -> Option<bool> {
        self.mahalanobis.map(|d| d <= ELLIPSE_SIGMAS)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodSummary {
    pub method: Method,
    pub e_trans: Stats,
    pub e_rot: Stats,
    /// Share of frames with e_trans ≤ 0.5 m and e_rot ≤ 0.2 rad.
    pub success_rate: f64,
    pub time_ms_mean: f64,
    /// Frames with a covariance, and how many of them have the truth inside the answer's
    /// 3-σ ellipsoid.
    pub with_covariance: usize,
    pub inside_3_sigma: usize,
    /// … inside the 3-σ ellipsoid of the answer's mode's covariance alone.
    pub inside_3_sigma_of_mode: usize,
    /// The same among the frames whose answer was not flagged ambiguous.
    pub unambiguous: usize,
    pub unambiguous_inside_3_sigma: usize,
}

impl MethodSummary {
    pub fn of(method: Method, frames: &[FrameResult]) -> MethodSummary {
        let mine: Vec<&FrameResult> = frames.iter().filter(|f| f.method == method).collect();
        let t: Vec<f64> = mine.iter().map(|f| f.e_trans).collect();
        let r: Vec<f64> = mine.iter().map(|f| f.e_rot).collect();
        let n = mine.len().max(1) as f64;
        MethodSummary {
            method,
            e_trans: Stats::of(&t),
            e_rot: Stats::of(&r),
            success_rate: mine.iter().filter(|f| success(f.e_trans, f.e_rot)).count() as f64 / n,
            time_ms_mean: mine.iter().map(|f| f.time_ms).sum::<f64>() / n,
            with_covariance: mine.iter().filter(|f| f.covariance.is_some()).count(),
            inside_3_sigma: mine
                .iter()
                .filter(|f| f.inside_3_sigma() == Some(true))
                .count(),
            inside_3_sigma_of_mode: mine
                .iter()
                .filter(|f| f.mode_mahalanobis.is_some_and(|d| d <= ELLIPSE_SIGMAS))
                .count(),
            unambiguous: mine
                .iter()
                .filter(|f| f.covariance.is_some() && f.ambiguous == Some(false))
                .count(),
            unambiguous_inside_3_sigma: mine
                .iter()
                .filter(|f| f.ambiguous == Some(false) && f.inside_3_sigma() == Some(true))
                .count(),
        }
    }

    /// Share of the frames with a covariance whose truth lies inside the 3-σ ellipsoid.
    pub fn calibration(&self) -> Option<f64> {
        (self.with_covariance > 0).then(|| self.inside_3_sigma as f64 / self.with_covariance as f64)
    }

    /// The paper's cell: `e_trans mean±std / e_rot mean±std`.
    pub fn paper_cell(&self) -> String {
        if self.e_trans.n == 0 {
            return "—".into();
        }
        format!("{} / {}", self.e_trans.paper(), self.e_rot.paper())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    pub dataset: String,
    pub title: String,
    pub settings: EvalSettings,
    pub exclude_labels: Vec<String>,
    /// How the excluded labels were excluded (omitted when `unlabel`, the default).
    #[serde(skip_serializing_if = "ExcludeMode::is_unlabel")]
    pub exclude_mode: ExcludeMode,
    pub frames_available: usize,
    pub frames_used: usize,
    pub free_area_m2: f64,
    pub table_cell_m: Option<f64>,
    pub prepare_ms: f64,
    pub methods: Vec<MethodSummary>,
    /// Methods requested but not run, with the reason.
    pub skipped: Vec<(Method, String)>,
    pub frames: Vec<FrameResult>,
    pub elapsed_ms: f64,
}

impl EvalReport {
    pub fn summary(&self, m: Method) -> Option<&MethodSummary> {
        self.methods.iter().find(|s| s.method == m)
    }
}

/// Indices of `n` frames evenly spaced over `total` (all when `n ≥ total`).
pub fn select_frames(total: usize, n: Option<usize>) -> Vec<usize> {
    match n {
        Some(n) if n < total => (0..n).map(|i| (2 * i + 1) * total / (2 * n)).collect(),
        _ => (0..total).collect(),
    }
}

/// The map of a dataset prepared once for any number of evaluations (label exclusions).
pub struct Evaluator<'a> {
    pub dataset: &'a Dataset,
    pub map: MapDir,
    pub settings: EvalSettings,
    prepared: Arc<PreparedMap>,
    options: PrepareOptions,
    cbgl: Option<Cbgl>,
    table_cell_m: Option<f64>,
    pub prepare_ms: f64,
}

impl<'a> Evaluator<'a> {
    /// Prepare the map for `methods` (the visibility table only when a vision method is
    /// asked for, CBGL's distance field and lines only for CBGL).
    pub fn new(
        dataset: &'a Dataset,
        settings: EvalSettings,
        methods: &[Method],
    ) -> Result<Evaluator<'a>> {
        let map = MapDir::load(&dataset.require_map()?)?;
        Self::with_map(dataset, map, settings, methods)
    }

    /// [`Self::new`] on `map` instead of the dataset's own (the same map edited, e.g. by an
    /// advisor suggestion).
    pub fn with_map(
        dataset: &'a Dataset,
        map: MapDir,
        settings: EvalSettings,
        methods: &[Method],
    ) -> Result<Evaluator<'a>> {
        let t0 = Instant::now();
        if settings.hypotheses == 0 {
            return Err(Error::invalid("eval: hypotheses must be at least 1"));
        }
        settings.cbgl.validate()?;
        dataset.require_ground_truth("eval")?;
        let vision = methods.iter().any(|m| m.needs_detections())
            && dataset.info.has_detections
            && !map.footprints.is_empty();
        let cell = settings
            .table_cell_m
            .unwrap_or_else(|| auto_table_cell_m(dataset.info.free_area_m2));
        let options = PrepareOptions {
            build_table: vision,
            table: vlgloc_core::visibility::table::TableConfig {
                cell_m: cell,
                ..Default::default()
            },
            ..Default::default()
        };
        let prepared = Arc::new(PreparedMap::new(&map, &options)?);
        let cbgl = if methods.contains(&Method::Cbgl) {
            match &map.occupancy {
                Some(grid) => Some(Cbgl::new(
                    CbglMap::new(grid, prepared.space.clone()),
                    settings.cbgl,
                )?),
                None => None,
            }
        } else {
            None
        };
        Ok(Evaluator {
            dataset,
            map,
            settings,
            prepared,
            options,
            cbgl,
            table_cell_m: vision.then_some(cell),
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The prepared map the vision methods run on.
    pub fn prepared(&self) -> &PreparedMap {
        &self.prepared
    }

    /// Why a method cannot run on this dataset, if it cannot.
    pub fn unavailable(&self, m: Method) -> Option<String> {
        if m.needs_detections() && !self.dataset.info.has_detections {
            return Some("the dataset has no camera detections".into());
        }
        if m.needs_detections() && self.map.footprints.is_empty() {
            return Some("the map has no footprints".into());
        }
        if m.needs_scan() && self.map.occupancy.is_none() {
            return Some("the map has no occupancy grid".into());
        }
        if m == Method::Cbgl && self.cbgl.is_none() {
            return Some("CBGL was not prepared".into());
        }
        None
    }

    /// The tracking options of the evaluation: `hypotheses` particles at the start and at
    /// most, the seed, α, tracking's λ and mode-switch ratio when set, the motion noise of
    /// [`Self::motion_noise`]; the rest [`TrackingOptions`]' defaults.
    pub fn tracking_options(&self, objective: Objective) -> TrackingOptions {
        let mut o = TrackingOptions {
            objective,
            seed: self.settings.seed,
            alpha: self.settings.alpha,
            ..Default::default()
        };
        o.filter.initial_particles = self.settings.hypotheses;
        o.filter.max_particles = self.settings.hypotheses;
        o.filter.min_particles = o.filter.min_particles.min(self.settings.hypotheses);
        o.lambda = self.settings.tracking_lambda.unwrap_or(o.lambda);
        o.mode_switch_ratio = self
            .settings
            .mode_switch_ratio
            .unwrap_or(o.mode_switch_ratio);
        o.filter.motion = self.motion_noise().0;
        if let Some(m) = self.settings.recovery_proposals {
            o.filter.recovery.proposals = m;
        }
        o.vision_likelihood = self.settings.vision_likelihood;
        o.detection_temperature = self
            .settings
            .detection_temperature
            .unwrap_or(o.detection_temperature);
        o
    }

    /// Tracking's motion noise on this dataset, and where it came from.
    pub fn motion_noise(
        &self,
    ) -> (
        vlgloc_core::mcl::particle_filter::MotionNoise,
        crate::eval::drives::MotionNoiseSource,
    ) {
        crate::eval::drives::motion_noise_for(self.settings.odometry_noise, self.dataset)
    }

    /// Track with `method` over `frames` in order (the dataset's, or a kidnapped drive).
    pub fn track(
        &self,
        method: Method,
        frames: &[vlgloc_sim::dataset::format::FrameRecord],
        exclude_labels: &[String],
        progress: &dyn Fn(usize, usize),
    ) -> Result<TrackReport> {
        self.track_on(
            self.prepared.clone(),
            method,
            frames,
            exclude_labels,
            progress,
        )
    }

    /// [`Self::track`] on a given preparation of the map (the map without the removed
    /// footprints, under `--exclude-mode remove`).
    fn track_on(
        &self,
        prepared: Arc<PreparedMap>,
        method: Method,
        frames: &[vlgloc_sim::dataset::format::FrameRecord],
        exclude_labels: &[String],
        progress: &dyn Fn(usize, usize),
    ) -> Result<TrackReport> {
        let objective = method
            .tracking_objective()
            .ok_or_else(|| Error::invalid(format!("{method} is not a tracking method")))?;
        let mut options = self.tracking_options(objective);
        options.exclude_labels = exclude_labels.to_vec();
        if self.settings.tracking_from_truth {
            let first = frames
                .first()
                .ok_or_else(|| Error::invalid("a tracking run from the truth needs a frame"))?;
            let truth = first.ground_truth.ok_or_else(|| {
                Error::invalid(format!(
                    "{}: frame {} has no ground truth to start tracking from",
                    self.dataset.dir.display(),
                    first.id
                ))
            })?;
            options.start = Some((
                truth,
                vlgloc_core::localizer::tracker::start_covariance(
                    vlgloc_core::localizer::tracker::START_SIGMA,
                ),
            ));
        }
        // track-vo and track-vs score label sets, as the paper; the -ext ones extents too.
        options.extent = vlgloc_core::likelihood::extent::ExtentParams {
            enabled: method.uses_extents(),
            ..self.settings.extent
        };
        let mut done = 0;
        crate::eval::drives::track_frames(
            &format!("{} ({method})", self.dataset.dir.display()),
            &self.map.footprints,
            prepared,
            options,
            frames,
            &mut |_, _| {
                done += 1;
                progress(done, frames.len())
            },
        )
    }

    /// Run `methods` on the selected frames, with `exclude_labels` removed from the
    /// detections. `progress(done, total)` is called after each frame.
    pub fn run(
        &self,
        methods: &[Method],
        exclude_labels: &[String],
        progress: &dyn Fn(usize, usize),
    ) -> Result<EvalReport> {
        self.run_with(
            methods,
            &RunOptions {
                exclude_labels: exclude_labels.to_vec(),
                ..Default::default()
            },
            progress,
        )
    }

    /// [`Self::run`] with an exclude mode (`remove` prepares the map without the excluded
    /// labels' footprints for this run) and, optionally, a localization log: one record per
    /// frame of the first vision method run (VO, else VS), with the map's prediction at the
    /// estimate and at the ground truth (the evidence of [`crate::advisor::evidence`]).
    pub fn run_with(
        &self,
        methods: &[Method],
        options: &RunOptions,
        progress: &dyn Fn(usize, usize),
    ) -> Result<EvalReport> {
        let t0 = Instant::now();
        let exclude_labels = options.exclude_labels.as_slice();
        let (run, skipped) = self.runnable(methods);
        // Unknown labels are an error before any work.
        let labels = self.map.footprints.label_table();
        labels.ids_to_exclude(exclude_labels)?;
        let without = self.prepared_without(exclude_labels, options.exclude_mode)?;
        let prepared = without.as_ref().unwrap_or(&self.prepared);
        let logged = logged_method(&run);
        let ds = self.dataset;
        let indices = select_frames(ds.frames.len(), self.settings.frames);
        // Tracking methods follow the drive through every frame up to the last selected
        // one and are scored at the selected frames.
        let tracked = self.track_to_last(&run, prepared, &indices, exclude_labels)?;
        let cx = RunContext {
            options,
            prepared,
            labels: &labels,
            logged,
            tracked: &tracked,
        };
        let mut results = vec![];
        for (done, &i) in indices.iter().enumerate() {
            self.score_frame(&cx, &run, i, &mut results)?;
            progress(done + 1, indices.len());
        }
        Ok(EvalReport {
            dataset: ds.name().to_string(),
            title: dataset_title(ds),
            settings: self.settings.clone(),
            exclude_labels: exclude_labels.to_vec(),
            exclude_mode: options.exclude_mode,
            frames_available: ds.frames.len(),
            frames_used: indices.len(),
            free_area_m2: ds.info.free_area_m2,
            table_cell_m: self.table_cell_m,
            prepare_ms: self.prepare_ms + without.as_ref().map_or(0.0, |p| p.prepare_ms),
            methods: run
                .iter()
                .map(|&m| MethodSummary::of(m, &results))
                .collect(),
            skipped,
            frames: results,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// `methods` without repeats, split into those that can run on this dataset and those
    /// that cannot (with the reason).
    fn runnable(&self, methods: &[Method]) -> (Vec<Method>, Vec<(Method, String)>) {
        let mut run: Vec<Method> = vec![];
        let mut skipped = vec![];
        for &m in methods {
            if run.contains(&m) {
                continue;
            }
            match self.unavailable(m) {
                Some(why) => skipped.push((m, why)),
                None => run.push(m),
            }
        }
        (run, skipped)
    }

    /// The map prepared without the footprints that `exclude_mode` removes with
    /// `exclude_labels` (`None` when it removes none).
    fn prepared_without(
        &self,
        exclude_labels: &[String],
        exclude_mode: ExcludeMode,
    ) -> Result<Option<Arc<PreparedMap>>> {
        let removed = removed_footprints(&self.map.footprints, exclude_labels, exclude_mode)?;
        let without = if removed.is_empty() {
            None
        } else {
            Some(Arc::new(PreparedMap::with_removed(
                &self.map,
                &self.options,
                &removed,
            )?))
        };
        Ok(without)
    }

    /// The tracking methods of `run` over the drive up to the last of `indices` (each
    /// scored at the selected frames).
    fn track_to_last(
        &self,
        run: &[Method],
        prepared: &Arc<PreparedMap>,
        indices: &[usize],
        exclude_labels: &[String],
    ) -> Result<BTreeMap<Method, TrackReport>> {
        let ds = self.dataset;
        let mut tracked: BTreeMap<Method, TrackReport> = BTreeMap::new();
        let upto = indices.last().map_or(0, |&i| i + 1);
        for &m in run.iter().filter(|m| m.tracking_objective().is_some()) {
            tracked.insert(
                m,
                self.track_on(
                    prepared.clone(),
                    m,
                    &ds.frames[..upto],
                    exclude_labels,
                    &|_, _| {},
                )?,
            );
        }
        Ok(tracked)
    }

    /// Every method of `run` on frame `i`, its results appended to `results`.
    fn score_frame(
        &self,
        cx: &RunContext,
        run: &[Method],
        i: usize,
        results: &mut Vec<FrameResult>,
    ) -> Result<()> {
        let ds = self.dataset;
        let f = &ds.frames[i];
        let truth = f.ground_truth.ok_or_else(|| {
            Error::invalid(format!(
                "{}: frame {}: no ground truth",
                ds.dir.display(),
                f.id
            ))
        })?;
        let seed = self.settings.seed.wrapping_add(i as u64);
        for &m in run {
            let t = Instant::now();
            let tracked_step = cx.tracked.get(&m).map(|r| &r.frames[i].step);
            let (estimate, ties, covariances, ambiguous) =
                self.estimate(cx, f, m, seed, truth, tracked_step)?;
            results.push(FrameResult {
                frame: f.id.clone(),
                index: i,
                method: m,
                estimate,
                ground_truth: truth,
                e_trans: estimate.translation_error_m(&truth),
                e_rot: estimate.rotation_error_rad(&truth),
                ties,
                time_ms: match tracked_step {
                    Some(step) => step.time_ms,
                    None => t.elapsed().as_secs_f64() * 1e3,
                },
                covariance: covariances.map(|c| c.0),
                mahalanobis: covariances.map(|c| c.0.mahalanobis2(&estimate, &truth).sqrt()),
                mode_mahalanobis: covariances.map(|c| c.1.mahalanobis2(&estimate, &truth).sqrt()),
                ambiguous,
            });
        }
        Ok(())
    }

    /// `m`'s answer on frame `f`: its tracked step there, CBGL's or the localizer's (logged
    /// when `m` is the logged method).
    fn estimate(
        &self,
        cx: &RunContext,
        f: &vlgloc_sim::dataset::format::FrameRecord,
        m: Method,
        seed: u64,
        truth: Pose2,
        tracked_step: Option<&TrackStep>,
    ) -> Result<Estimate> {
        let RunContext {
            options,
            prepared,
            labels,
            logged,
            ..
        } = *cx;
        let ds = self.dataset;
        let exclude_labels = options.exclude_labels.as_slice();
        let at = || format!("{}: frame {} ({})", ds.dir.display(), f.id, m);
        Ok(match m.localizer_settings() {
            None if tracked_step.is_some() => {
                let step = tracked_step.expect("checked");
                (
                    step.pose,
                    step.particles,
                    Some((step.covariance, step.covariance)),
                    Some(step.mode_count > 1),
                )
            }
            None => {
                let scan = f
                    .scan
                    .as_ref()
                    .ok_or_else(|| Error::invalid(format!("{}: no scan", at())))?;
                let r = self
                    .cbgl
                    .as_ref()
                    .expect("checked")
                    .localize(scan, seed)
                    .map_err(|e| Error::invalid(format!("{}: {e}", at())))?;
                (r.pose, 1, None, None)
            }
            Some((objective, estimator, refine)) => {
                let query = Query {
                    detections: if m.needs_detections() {
                        f.detections.clone()
                    } else {
                        None
                    },
                    scan: if m.needs_scan() { f.scan.clone() } else { None },
                    objective: Some(objective),
                    hypotheses: self.settings.hypotheses,
                    seed,
                    exclude_labels: exclude_labels.to_vec(),
                    exclude_mode: options.exclude_mode,
                    estimator,
                    refine,
                    alpha: self.settings.alpha,
                    lambda: self.settings.lambda,
                    visibility: VisibilityBackend::Fast,
                    search: self.settings.search,
                    heatmap_cell_m: None,
                    extent: vlgloc_core::likelihood::extent::ExtentParams {
                        enabled: m.uses_extents(),
                        ..self.settings.extent
                    },
                    ..Default::default()
                };
                let r = localizer::localize(&self.map.footprints, prepared, &query)
                    .map_err(|e| Error::invalid(format!("{}: {e}", at())))?;
                if let (Some(log), Some(true)) = (options.log, logged.map(|l| l == m)) {
                    log.append(&log_record(
                        ds,
                        f,
                        exclude_labels,
                        m,
                        prepared,
                        labels,
                        &r,
                        truth,
                    ))?;
                }
                (
                    r.pose(),
                    r.estimate.ties,
                    Some((r.covariance(), r.mode_covariance())),
                    Some(r.ambiguous()),
                )
            }
        })
    }
}

/// What every frame of one run shares.
struct RunContext<'r> {
    options: &'r RunOptions<'r>,
    /// The map the run localizes on (without the removed footprints, if any).
    prepared: &'r Arc<PreparedMap>,
    labels: &'r vlgloc_core::map::LabelTable,
    /// The method whose frames go to the localization log.
    logged: Option<Method>,
    /// The tracking methods' runs over the drive.
    tracked: &'r BTreeMap<Method, TrackReport>,
}

/// One method's answer on one frame: the pose, the hypotheses tied (tracking: the
/// particles), the covariances (the answer's and its mode's) and whether it was flagged
/// ambiguous.
type Estimate = (Pose2, usize, Option<(Covariance, Covariance)>, Option<bool>);

/// The vision method whose frames the localization log records: VO, else the first that
/// needs detections.
fn logged_method(run: &[Method]) -> Option<Method> {
    run.iter()
        .copied()
        .find(|m| *m == Method::Vo)
        .or_else(|| run.iter().copied().find(|m| m.needs_detections()))
}

/// How one evaluation run treats labels, and where it logs.
#[derive(Default)]
pub struct RunOptions<'a> {
    pub exclude_labels: Vec<String>,
    pub exclude_mode: ExcludeMode,
    pub log: Option<&'a crate::advisor::LocalizationLog>,
}

/// The log record of one frame's vision localization.
#[allow(clippy::too_many_arguments)]
fn log_record(
    ds: &Dataset,
    f: &vlgloc_sim::dataset::format::FrameRecord,
    exclude_labels: &[String],
    m: Method,
    prepared: &PreparedMap,
    labels: &vlgloc_core::map::LabelTable,
    r: &localizer::Localization,
    truth: Pose2,
) -> crate::advisor::LogRecord {
    let vis = prepared.visibility(VisibilityBackend::Fast);
    let at_truth = vlgloc_core::visibility::simulated_labels(vis, &prepared.rays, labels, truth);
    let names = |ids: &Vec<vlgloc_core::map::LabelId>| {
        ids.iter()
            .map(|&i| labels.name(i).to_string())
            .collect::<Vec<_>>()
    };
    let list = |v: &Vec<Vec<String>>, i: usize| v.get(i).cloned().unwrap_or_default();
    crate::advisor::LogRecord {
        t: f.t,
        source: format!("eval {}", m.name()),
        map: ds.name().to_string(),
        frame: Some(f.id.clone()),
        exclude_labels: exclude_labels.to_vec(),
        error_m: Some(r.pose().translation_error_m(&truth)),
        cameras: (0..prepared.rays.cameras.len())
            .map(|i| crate::advisor::log::CameraLog {
                recognized: list(&r.recognized, i),
                unmatched: list(&r.unmatched, i),
                excluded: list(&r.excluded, i),
                predicted_at_estimate: list(&r.simulated_at_estimate, i),
                predicted_at_ground_truth: at_truth.get(i).map(names),
            })
            .collect(),
    }
}

/// The column heading of a dataset: the paper's name for simulated worlds.
pub fn dataset_title(ds: &Dataset) -> String {
    match &ds.info.source {
        vlgloc_sim::dataset::format::Source::Sim { env, .. } => env.title().to_string(),
        vlgloc_sim::dataset::format::Source::Carmen { .. }
        | vlgloc_sim::dataset::format::Source::Rosbag { .. } => ds.info.name.clone(),
    }
}

/// Evaluate `methods` on `dataset` (prepare, then run).
pub fn evaluate(
    dataset: &Dataset,
    settings: &EvalSettings,
    methods: &[Method],
    exclude_labels: &[String],
    progress: &dyn Fn(usize, usize),
) -> Result<EvalReport> {
    Evaluator::new(dataset, settings.clone(), methods)?.run(methods, exclude_labels, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_spread_evenly() {
        assert_eq!(select_frames(10, Some(5)), vec![1, 3, 5, 7, 9]);
        assert_eq!(select_frames(3, Some(5)), vec![0, 1, 2]);
        assert_eq!(select_frames(200, Some(30)).len(), 30);
    }
}
