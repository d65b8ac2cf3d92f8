//! What one localization request logs, and the clear error without the `rerun` feature.

#[cfg(not(feature = "rerun"))]
use super::{RerunTarget, VizError};
use crate::localizer::{Explanation, Localization, Query};
use crate::map::MapDir;

/// Everything one localization request logs.
pub struct LocalizationRecord<'a> {
    pub map: &'a MapDir,
    pub query: &'a Query,
    pub result: &'a Localization,
    pub explanation: &'a Explanation,
    /// Per camera, the image bytes (JPEG/PNG/WebP), if any.
    pub images: Vec<Option<Vec<u8>>>,
    /// Where the detections came from (`detections file`, `ocr`, `openai gpt-4.1`, …).
    pub recognizer: String,
}

/// Without the `rerun` feature: a clear error.
#[cfg(not(feature = "rerun"))]
pub fn record_localization(
    _target: &RerunTarget,
    _recording_id: &str,
    _record: &LocalizationRecord,
) -> Result<(), VizError> {
    Err(VizError::NotBuilt)
}

/// Without the `rerun` feature: a clear error.
#[cfg(not(feature = "rerun"))]
pub fn record_eval(
    _target: &RerunTarget,
    _recording_id: &str,
    _map: &MapDir,
    _report: &crate::eval::run::EvalReport,
) -> Result<(), VizError> {
    Err(VizError::NotBuilt)
}
