//! What one localization request logs, and the clear error without the `rerun` feature.

#[cfg(not(feature = "rerun"))]
use super::{RerunTarget, VizError};
use vlgloc_core::answer::Answered;
use vlgloc_core::localizer::{Explanation, Localization, Query};
use vlgloc_core::map::MapDir;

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

impl<'a> LocalizationRecord<'a> {
    /// What to log of an answered localization: `images` are the camera images in rig
    /// order (recognized uploads, or a sample frame's), `recognizer` says where the
    /// detections came from when no recognizer ran.
    pub fn of(
        answered: &'a Answered,
        map: &'a MapDir,
        query: &'a Query,
        images: Vec<Option<Vec<u8>>>,
        recognizer: String,
    ) -> Self {
        LocalizationRecord {
            map,
            query,
            result: &answered.result,
            explanation: &answered.explanation,
            images,
            recognizer,
        }
    }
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
    _report: &vlgloc_eval::eval::run::EvalReport,
) -> Result<(), VizError> {
    Err(VizError::NotBuilt)
}
