//! `vlgloc eval`: every method on every selected frame of a dataset, on the same seeded
//! hypotheses, scored with the paper's metrics.
//!
//! Per frame i (its index in `frames.jsonl`), the hypotheses are
//! `HypothesisSpace::sample(H, seed + i)`: MCL (the scan likelihood alone, argmax), VO (the
//! vision likelihood alone, the average of the tied maxima) and VS (fused, argmax) all score
//! exactly that set, as do VO-ext and VS-ext (the same with the detections' extents,
//! [`crate::likelihood::extent`]; VO and VS ignore extents), through [`crate::localizer::localize`] as `vlgloc localize` would. CBGL
//! draws its `dl × area` positions from the same space with the same seed.

use crate::baselines::cbgl::{Cbgl, CbglMap, CbglParams};
use crate::dataset::format::Dataset;
use crate::eval::metrics::{Stats, success};
use crate::geometry::Pose2;
use crate::likelihood::Mode;
use crate::localizer::{self, PrepareOptions, PreparedMap, Query, VisibilityBackend};
use crate::map::MapDir;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The methods of the paper's table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Scan likelihood alone on the hypotheses, argmax.
    Mcl,
    /// CBGL: CAER ranking of panoramic virtual scans, ICP refinement.
    Cbgl,
    /// VLG-Loc vision only.
    Vo,
    /// VLG-Loc vision + scan.
    Vs,
    /// VO with each label's extent in the image (issue 17).
    #[serde(rename = "vo-ext")]
    VoExt,
    /// VS with each label's extent in the image (issue 17).
    #[serde(rename = "vs-ext")]
    VsExt,
}

impl Method {
    /// The paper's methods.
    pub const ALL: [Method; 4] = [Method::Mcl, Method::Cbgl, Method::Vo, Method::Vs];
    /// VO and VS with extents, and the same without.
    pub const EXTENT: [Method; 4] = [Method::Vo, Method::VoExt, Method::Vs, Method::VsExt];

    pub fn title(self) -> &'static str {
        match self {
            Method::Mcl => "MCL",
            Method::Cbgl => "CBGL",
            Method::Vo => "VLG-Loc (VO)",
            Method::Vs => "VLG-Loc (VS)",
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
            Method::VoExt => "vo-ext",
            Method::VsExt => "vs-ext",
        }
    }

    pub fn needs_detections(self) -> bool {
        matches!(
            self,
            Method::Vo | Method::Vs | Method::VoExt | Method::VsExt
        )
    }

    pub fn needs_scan(self) -> bool {
        !matches!(self, Method::Vo | Method::VoExt)
    }

    /// Whether the method uses the detections' extents (the others ignore them).
    pub fn uses_extents(self) -> bool {
        matches!(self, Method::VoExt | Method::VsExt)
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
    pub extent: crate::likelihood::extent::ExtentParams,
}

impl Default for EvalSettings {
    fn default() -> Self {
        EvalSettings {
            hypotheses: 200_000,
            seed: 0,
            frames: None,
            alpha: crate::likelihood::vision::DEFAULT_ALPHA,
            lambda: crate::likelihood::fusion::DEFAULT_LAMBDA,
            cbgl: CbglParams::default(),
            table_cell_m: None,
            extent: Default::default(),
        }
    }
}

/// Table cell size for a free area: 2.5 cm up to about 60 m², then coarser so the table
/// stays near 100,000 cells (a 750 m² hall gets about 9 cm).
pub fn auto_table_cell_m(free_area_m2: f64) -> f64 {
    let c = (free_area_m2 / 1e5).sqrt().max(0.025);
    (c * 200.0).round() / 200.0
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
    /// Hypotheses tied at the maximum (vision: the tie set averaged).
    pub ties: usize,
    pub time_ms: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodSummary {
    pub method: Method,
    pub e_trans: Stats,
    pub e_rot: Stats,
    /// Share of frames with e_trans ≤ 0.5 m and e_rot ≤ 0.2 rad.
    pub success_rate: f64,
    pub time_ms_mean: f64,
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
        }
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
    prepared: PreparedMap,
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
        let t0 = Instant::now();
        if settings.hypotheses == 0 {
            return Err(Error::invalid("eval: hypotheses must be at least 1"));
        }
        settings.cbgl.validate()?;
        dataset.require_ground_truth("eval")?;
        let map = MapDir::load(&dataset.require_map()?)?;
        let vision = methods.iter().any(|m| m.needs_detections())
            && dataset.info.has_detections
            && !map.footprints.is_empty();
        let cell = settings
            .table_cell_m
            .unwrap_or_else(|| auto_table_cell_m(dataset.info.free_area_m2));
        let options = PrepareOptions {
            build_table: vision,
            table: crate::visibility::table::TableConfig {
                cell_m: cell,
                ..Default::default()
            },
            ..Default::default()
        };
        let prepared = PreparedMap::new(&map, &options)?;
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
            cbgl,
            table_cell_m: vision.then_some(cell),
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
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

    /// Run `methods` on the selected frames, with `exclude_labels` removed from the
    /// detections. `progress(done, total)` is called after each frame.
    pub fn run(
        &self,
        methods: &[Method],
        exclude_labels: &[String],
        progress: &dyn Fn(usize, usize),
    ) -> Result<EvalReport> {
        let t0 = Instant::now();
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
        // Unknown labels are an error before any work.
        self.map
            .footprints
            .label_table()
            .ids_to_exclude(exclude_labels)?;
        let ds = self.dataset;
        let indices = select_frames(ds.frames.len(), self.settings.frames);
        let mut results = vec![];
        for (done, &i) in indices.iter().enumerate() {
            let f = &ds.frames[i];
            let truth = f.ground_truth.ok_or_else(|| {
                Error::invalid(format!(
                    "{}: frame {}: no ground truth",
                    ds.dir.display(),
                    f.id
                ))
            })?;
            let seed = self.settings.seed.wrapping_add(i as u64);
            for &m in &run {
                let t = Instant::now();
                let at = || format!("{}: frame {} ({})", ds.dir.display(), f.id, m);
                let (estimate, ties) = match m {
                    Method::Cbgl => {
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
                        (r.pose, 1)
                    }
                    _ => {
                        let mode = match m {
                            Method::Mcl => Mode::Scan,
                            Method::Vo | Method::VoExt => Mode::Vision,
                            _ => Mode::Fused,
                        };
                        let query = Query {
                            detections: if m.needs_detections() {
                                f.detections.clone()
                            } else {
                                None
                            },
                            scan: if m.needs_scan() { f.scan.clone() } else { None },
                            mode: Some(mode),
                            hypotheses: self.settings.hypotheses,
                            seed,
                            exclude_labels: exclude_labels.to_vec(),
                            estimator: None,
                            alpha: self.settings.alpha,
                            lambda: self.settings.lambda,
                            visibility: VisibilityBackend::Fast,
                            heatmap_cell_m: None,
                            extent: crate::likelihood::extent::ExtentParams {
                                enabled: m.uses_extents(),
                                ..self.settings.extent
                            },
                            ..Default::default()
                        };
                        let r = localizer::localize(&self.map.footprints, &self.prepared, &query)
                            .map_err(|e| Error::invalid(format!("{}: {e}", at())))?;
                        (r.pose(), r.estimate.ties)
                    }
                };
                results.push(FrameResult {
                    frame: f.id.clone(),
                    index: i,
                    method: m,
                    estimate,
                    ground_truth: truth,
                    e_trans: estimate.translation_error_m(&truth),
                    e_rot: estimate.rotation_error_rad(&truth),
                    ties,
                    time_ms: t.elapsed().as_secs_f64() * 1e3,
                });
            }
            progress(done + 1, indices.len());
        }
        Ok(EvalReport {
            dataset: ds.name().to_string(),
            title: dataset_title(ds),
            settings: self.settings.clone(),
            exclude_labels: exclude_labels.to_vec(),
            frames_available: ds.frames.len(),
            frames_used: indices.len(),
            free_area_m2: ds.info.free_area_m2,
            table_cell_m: self.table_cell_m,
            prepare_ms: self.prepare_ms,
            methods: run
                .iter()
                .map(|&m| MethodSummary::of(m, &results))
                .collect(),
            skipped,
            frames: results,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }
}

/// The column heading of a dataset: the paper's name for simulated worlds.
pub fn dataset_title(ds: &Dataset) -> String {
    match &ds.info.source {
        crate::dataset::format::Source::Sim { env, .. } => env.title().to_string(),
        crate::dataset::format::Source::Carmen { .. }
        | crate::dataset::format::Source::Rosbag { .. } => ds.info.name.clone(),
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
        assert_eq!(auto_table_cell_m(50.0), 0.025);
        assert!((auto_table_cell_m(766.0) - 0.09).abs() < 1e-9);
    }
}
