//! [`advise`]: the advisor's one answer ([`Advice`]) — the map's coverage and mean expected
//! error under the confusion model (or perfect detections), every grid pose's values, the
//! ranked suggestions — what `vlgloc advise --json` prints and the server's advise route
//! returns.

use super::confusion::ConfusionModel;
use super::edits::LabelState;
use super::grid::GridOptions;
use super::localizability::{COVERED_M, LAYER_BANDS, Localizability, Summary};
use super::render::{LEGEND, LegendStop};
use super::signatures::FootprintSignatures;
use super::suggest::{Suggestion, assess_in_bands, suggest};
use serde::{Deserialize, Serialize};
use std::time::Instant;
use vlgloc_core::limits::Cancel;
use vlgloc_core::map::FootprintMap;
use vlgloc_core::{Error, Result};

/// Draws per pose of a confusion model, by default.
pub const DEFAULT_SAMPLES: usize = 32;
/// Suggestions returned, by default.
pub const DEFAULT_SUGGESTIONS: usize = 10;

/// How to advise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdviseOptions {
    pub grid: GridOptions,
    /// Draws of the confusion model per pose.
    pub samples: usize,
    /// Labels dropped from recognition (unlabel mode).
    pub exclude_labels: Vec<String>,
    /// Suggestions returned (0: the localizability only).
    pub suggestions: usize,
}

impl Default for AdviseOptions {
    fn default() -> Self {
        AdviseOptions {
            grid: GridOptions::default(),
            samples: DEFAULT_SAMPLES,
            exclude_labels: vec![],
            suggestions: DEFAULT_SUGGESTIONS,
        }
    }
}

/// The per-pose values of the grid, as rows of [`GridValues::columns`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridValues {
    pub step_m: f64,
    pub headings: usize,
    /// Lower-left corner of the lattice and its size in cells (the layer image's extent).
    pub origin: [f64; 2],
    pub cols: usize,
    pub rows: usize,
    pub columns: [&'static str; 9],
    pub values: Vec<[f64; 9]>,
}

impl GridValues {
    fn of(sigs: &FootprintSignatures, l: &Localizability) -> GridValues {
        let g = &sigs.grid;
        let r3 = |v: f64| (v * 1000.0).round() / 1000.0;
        GridValues {
            step_m: g.step_m,
            headings: g.headings.len(),
            origin: g.origin,
            cols: g.cols,
            rows: g.rows,
            columns: [
                "x",
                "y",
                "theta",
                "expected_error_m",
                "expected_error_rad",
                "within",
                "perfect_error_m",
                "spread_m",
                "modes",
            ],
            values: (0..g.len())
                .map(|k| {
                    let p = g.pose(k);
                    let v = &l.values[k];
                    [
                        r3(p.x as f64),
                        r3(p.y as f64),
                        r3(p.theta as f64),
                        r3(v.expected_error_m as f64),
                        r3(v.expected_error_rad as f64),
                        r3(v.within as f64),
                        r3(v.perfect_error_m as f64),
                        r3(v.spread_m as f64),
                        v.modes as f64,
                    ]
                })
                .collect(),
        }
    }
}

/// Work done, for the curious.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AdviceStats {
    pub population: usize,
    pub signatures: usize,
    pub grid_poses: usize,
    pub probes: usize,
    pub label_groups: usize,
    pub label_signatures: usize,
    pub samples: usize,
    pub distinct_draws: usize,
    pub candidates: usize,
    /// Building the signatures (once per map geometry; 0 when reused).
    pub signatures_ms: f64,
    pub assess_ms: f64,
    pub suggest_ms: f64,
}

/// The advisor's answer.
#[derive(Clone, Debug, Serialize)]
pub struct Advice {
    /// Where the prediction comes from: the confusion model's source, or perfect detections.
    pub model: String,
    /// Share of grid poses whose expected error is at most `covered_m`.
    pub coverage: f64,
    pub mean_expected_error_m: f64,
    pub mean_expected_error_rad: f64,
    pub covered_m: f64,
    /// The grid's summary (also with perfect detections, and the share of multimodal poses).
    pub summary: Summary,
    /// At the probes (a dataset's ground truths), when given.
    pub probes: Option<Summary>,
    pub exclude_labels: Vec<String>,
    pub exclude_mode: &'static str,
    pub suggestions: Vec<Suggestion>,
    /// How suggestions were searched.
    pub search: &'static str,
    pub legend: [LegendStop; 4],
    pub grid: GridValues,
    /// The confusion model used, when one was, and what it says per label.
    pub confusion: Option<ConfusionModel>,
    pub labels: Vec<super::diagnosis::LabelReport>,
    pub stats: AdviceStats,
    #[serde(skip)]
    pub localizability: Localizability,
}

pub const SEARCH: &str = "every single-edit candidate evaluated on the map as it is and ranked by gain per edited footprint (under a confusion model, edits whose effect rests on a new label's recognition after those the evidence covers); greedy across edits (apply the top suggestion, then advise again)";

/// How far an advice is, as [`advise_with_progress`] reports it.
#[derive(Clone, Copy, Debug)]
pub enum AdviceProgress<'a> {
    /// `done` of `of` bands of the layer computed; `values` with
    /// [`super::localizability::PoseValue::UNKNOWN`] where not yet.
    Layer {
        done: usize,
        of: usize,
        values: &'a [super::localizability::PoseValue],
    },
    /// Candidate edit `done` (from 0) of `of` being evaluated.
    Suggestions { done: usize, of: usize },
}

/// Advise on `map` (whose geometry `sigs` was built for) under `model` (`None`: perfect
/// detections). Cancelled between bands of the layer and between suggestion candidates.
pub fn advise(
    map: &FootprintMap,
    sigs: &FootprintSignatures,
    model: Option<&ConfusionModel>,
    options: &AdviseOptions,
    cancel: &Cancel,
) -> Result<Advice> {
    advise_with_progress(map, sigs, model, options, cancel, &mut |_| {})
}

/// [`advise`], saying how far it is as it goes.
pub fn advise_with_progress(
    map: &FootprintMap,
    sigs: &FootprintSignatures,
    model: Option<&ConfusionModel>,
    options: &AdviseOptions,
    cancel: &Cancel,
    progress: &mut dyn FnMut(AdviceProgress<'_>),
) -> Result<Advice> {
    if map.footprints.len() != sigs.n_footprints {
        return Err(Error::invalid(
            "the footprints changed shape since the advisor's signatures were built; build them again",
        ));
    }
    if let Some(m) = model {
        m.validate()?;
    }
    let model = model.filter(|m| !m.is_perfect());
    let state = LabelState::of_map(map, &options.exclude_labels)?;
    let t = Instant::now();
    let mut on_band = |done, values: &[_]| {
        progress(AdviceProgress::Layer {
            done,
            of: LAYER_BANDS,
            values,
        })
    };
    let l = assess_in_bands(sigs, &state, model, options.samples, cancel, &mut on_band)?;
    let assess_ms = t.elapsed().as_secs_f64() * 1e3;
    cancel.check("the advice")?;
    let t = Instant::now();
    let found = if options.suggestions > 0 {
        Some(suggest(
            map,
            sigs,
            &state,
            model,
            &l,
            options.samples,
            options.suggestions,
            cancel,
            &mut |done, of| progress(AdviceProgress::Suggestions { done, of }),
        )?)
    } else {
        None
    };
    cancel.check("the advice")?;
    let suggest_ms = t.elapsed().as_secs_f64() * 1e3;
    Ok(Advice {
        model: model.map_or_else(|| "perfect detections".to_string(), |m| m.source.clone()),
        coverage: l.grid.coverage,
        mean_expected_error_m: l.grid.mean_expected_error_m,
        mean_expected_error_rad: l.grid.mean_expected_error_rad,
        covered_m: COVERED_M,
        summary: l.grid,
        probes: l.probes,
        exclude_labels: state.excluded.clone(),
        exclude_mode: "unlabel",
        search: SEARCH,
        legend: LEGEND,
        grid: GridValues::of(sigs, &l),
        confusion: model.cloned(),
        labels: model.map_or_else(Vec::new, |m| super::diagnosis::diagnose(map, m)),
        stats: AdviceStats {
            population: sigs.population,
            signatures: sigs.len(),
            grid_poses: sigs.grid.len(),
            probes: sigs.probes.len(),
            label_groups: l.groups,
            label_signatures: l.queries,
            samples: l.samples,
            distinct_draws: l.draws,
            candidates: found.as_ref().map_or(0, |f| f.evaluated),
            signatures_ms: sigs.build_ms,
            assess_ms,
            suggest_ms,
        },
        suggestions: found.map(|f| f.suggestions).unwrap_or_default(),
        localizability: l,
    })
}
