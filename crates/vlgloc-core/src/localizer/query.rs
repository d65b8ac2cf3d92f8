//! [`Query`]: one localization request, and its defaults.

use crate::likelihood::Objective;
use crate::likelihood::fusion::DEFAULT_LAMBDA;
use crate::likelihood::scan::ScanModelParams;
use crate::likelihood::vision::DEFAULT_ALPHA;
use crate::limits::{Cancel, Limits};
use crate::mcl::estimate::Estimator;
use crate::mcl::refine::RefineParams;
use crate::mcl::rescore::RescoreParams;
use crate::observation::{Detections, Scan};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

pub const DEFAULT_HYPOTHESES: usize = 1_000_000;
pub const DEFAULT_HEATMAP_CELL_M: f64 = 0.1;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum VisibilityBackend {
    /// The precomputed table (default).
    #[default]
    Fast,
    /// Exact ray casting against the polygons (reference; slower).
    Exact,
}

/// How the global step looks for the answer (scan and fused objectives, refined).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Search {
    /// The paper's: the argmax of the uniform hypotheses, refined from it and its next
    /// strongest modes; the ambiguity from the modes of its best hypotheses (default).
    #[default]
    Sampled,
    /// Sampled, then the basins over the whole map ([`crate::mcl::basins`]): every
    /// hypothesis's scan term, the strongest basins by mass score refined too, and the
    /// answer's ambiguity weighed against all of them. Not yet the default: on the demo
    /// store it calls some right answers ambiguous (docs/benchmarks.md).
    Basins,
    /// Sampled, then branch and bound over the lattice of grid cells × 2° headings
    /// ([`crate::mcl::branch_bound`]): the scan's bound exact per node, the vision's from
    /// the hypotheses; the strongest basins refined and weighed against the answer as with
    /// `basins`, found wherever they lie rather than where samples happened to land.
    #[serde(rename = "branch-and-bound")]
    BranchAndBound,
}

impl std::fmt::Display for Search {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Search::Sampled => "sampled",
            Search::Basins => "basins",
            Search::BranchAndBound => "branch-and-bound",
        })
    }
}

/// One localization request. Only the observation is required.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Query {
    pub detections: Option<Detections>,
    pub scan: Option<Scan>,
    /// Inferred when absent: fused with both observations, scan with a scan only, else vision.
    /// Serialised as `mode`, the name users read (`--mode`, the answer's JSON).
    #[serde(rename = "mode")]
    pub objective: Option<Objective>,
    pub hypotheses: usize,
    pub seed: u64,
    /// Labels removed from the observation (the paper's "without snack" ablation).
    pub exclude_labels: Vec<String>,
    /// Whether excluded labels' footprints stay as unlabeled solids (default) or leave the
    /// geometry; `remove` needs a map prepared without them ([`super::PreparedMap::with_removed`]).
    pub exclude_mode: super::ExcludeMode,
    /// `rescore` for vision, `argmax` for scan and fused when absent (`ties` is the paper's
    /// vision estimator).
    pub estimator: Option<Estimator>,
    pub alpha: f64,
    pub lambda: f64,
    pub scan_model: ScanModelParams,
    /// Where in the image each label is, when the detections say so: used unless
    /// `extent.enabled` is false; detections without extents score as in the paper.
    pub extent: crate::likelihood::extent::ExtentParams,
    pub visibility: VisibilityBackend,
    /// Heatmap cell size; `None` for no heatmap.
    pub heatmap_cell_m: Option<f64>,
    /// Also keep [`Layers`](super::layers::Layers): every term's heatmap and the best hypotheses (for recordings).
    pub layers: bool,
    /// Caps on what the query may cost (hypotheses, heatmap cells, names, beams), checked
    /// before anything is allocated; [`Limits::command_line`] unless a server sets its own.
    #[serde(skip)]
    pub limits: Limits,
    /// Stops the work between chunks once cancelled (a server request's deadline).
    #[serde(skip)]
    pub cancel: Cancel,
    /// Refine the global estimate on the continuous pose (scan and fused modes; ignored in
    /// vision mode, which has no scan). `false` gives the paper's sampled answer.
    pub refine: bool,
    pub refine_params: RefineParams,
    /// Settings of the `rescore` estimator.
    pub rescore: RescoreParams,
    /// Fused mode: compute the scan likelihood of every hypothesis, rather than only where
    /// it can change the answer (the estimate is the same; for checking and timing).
    pub exhaustive: bool,
    /// How the answer is searched for ([`Search`]); vision mode and unrefined queries
    /// always search as sampled.
    pub search: Search,
}

impl Default for Query {
    fn default() -> Self {
        Query {
            detections: None,
            scan: None,
            objective: None,
            hypotheses: DEFAULT_HYPOTHESES,
            seed: 0,
            exclude_labels: vec![],
            exclude_mode: Default::default(),
            estimator: None,
            alpha: DEFAULT_ALPHA,
            lambda: DEFAULT_LAMBDA,
            scan_model: ScanModelParams::default(),
            extent: Default::default(),
            visibility: VisibilityBackend::Fast,
            heatmap_cell_m: Some(DEFAULT_HEATMAP_CELL_M),
            layers: false,
            limits: Limits::command_line(),
            cancel: Cancel::never(),
            refine: true,
            refine_params: RefineParams::default(),
            rescore: RescoreParams::default(),
            exhaustive: false,
            search: Search::default(),
        }
    }
}

impl Query {
    /// Refuse a query beyond [`Query::limits`] before any of it is computed: hypotheses,
    /// names, exclusions and scan beams (the heatmap needs the map's bounds, see
    /// [`crate::mcl::heatmap::Heatmap::dimensions`]).
    pub fn check_limits(&self) -> Result<()> {
        let l = &self.limits;
        if self.hypotheses == 0 {
            return Err(Error::invalid("hypotheses must be at least 1"));
        }
        if self.hypotheses > l.max_hypotheses {
            return Err(Error::invalid(format!(
                "{} hypotheses; at most {} are allowed (--max-hypotheses)",
                self.hypotheses, l.max_hypotheses
            )));
        }
        l.check_names("exclude_labels", &self.exclude_labels)
            .map_err(Error::invalid)?;
        if let Some(d) = &self.detections {
            if d.cameras.len() > l.max_cameras {
                return Err(Error::invalid(format!(
                    "detections: {}",
                    crate::limits::caps::too_many(
                        d.cameras.len(),
                        "camera lists",
                        l.max_cameras,
                        "--max-cameras"
                    )
                )));
            }
            for (i, names) in d.cameras.iter().enumerate() {
                l.check_names(&format!("detections.cameras[{i}]"), names)
                    .map_err(Error::invalid)?;
            }
        }
        if let Some(s) = &self.scan
            && s.ranges.len() > l.max_scan_beams
        {
            return Err(Error::invalid(format!(
                "scan: {}",
                crate::limits::caps::too_many(
                    s.ranges.len(),
                    "beams",
                    l.max_scan_beams,
                    "--max-scan-beams"
                )
            )));
        }
        Ok(())
    }

    /// The numeric settings are usable: α and λ finite and positive (α = NaN would index
    /// the vision table out of bounds, λ = 0 would make every fused value −∞ or NaN).
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(format!(
                    "{name} must be a finite number greater than 0, got {v}"
                )))
            }
        };
        positive("alpha", self.alpha)?;
        positive("lambda", self.lambda)?;
        positive("sigma_hit_m", self.scan_model.sigma_hit_m)?;
        let r = &self.refine_params;
        let positive_finite = |v: f64| v.is_finite() && v > 0.0;
        if !positive_finite(r.tolerance) || !positive_finite(r.max_shift_m) {
            return Err(Error::invalid(
                "refine_params: tolerance and max_shift_m must be finite and greater than 0",
            ));
        }
        Ok(())
    }

    pub fn resolved_objective(&self) -> Result<Objective> {
        match (self.objective, &self.detections, &self.scan) {
            (Some(m), _, _) => Ok(m),
            (None, Some(_), Some(_)) => Ok(Objective::Fused),
            (None, None, Some(_)) => Ok(Objective::Scan),
            (None, Some(_), None) => Ok(Objective::Vision),
            (None, None, None) => Err(Error::invalid(
                "nothing to localize with: give detections, a scan, or both",
            )),
        }
    }
}
