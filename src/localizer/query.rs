//! [`Query`]: one localization request, and its defaults.

use crate::likelihood::Mode;
use crate::likelihood::fusion::DEFAULT_LAMBDA;
use crate::likelihood::scan::ScanModelParams;
use crate::likelihood::vision::DEFAULT_ALPHA;
use crate::mcl::estimate::Estimator;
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
