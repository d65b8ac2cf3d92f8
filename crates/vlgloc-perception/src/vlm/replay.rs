//! The replay recognizer: recorded detections, from a detections JSON (`{"cameras": [...]}`,
//! optionally with `unmatched`, as `vlgloc recognize` writes it) or a frame directory
//! holding `detections.json`. Names are matched to the request's labels like a model's
//! answer, so excluding a label works the same way; recorded extents are replayed with
//! their labels ([`super::located`]).

use super::located::locate;
use super::matching::LabelMatcher;
use super::{
    BoxFuture, CameraRecognition, Recognition, RecognitionRequest, Recognizer, VlmError, VlmResult,
};
use std::path::{Path, PathBuf};
use vlgloc_core::observation::Detections;

pub struct ReplayRecognizer {
    pub source: PathBuf,
    pub detections: Detections,
    /// Per camera, the recorded `unmatched` names, when the file has them.
    pub unmatched: Vec<Vec<String>>,
}

impl ReplayRecognizer {
    /// Load a detections file, or a frame directory's detections file.
    pub fn from_path(path: &Path) -> VlmResult<ReplayRecognizer> {
        let file = if path.is_dir() {
            path.join(vlgloc_core::observation::frame::DETECTIONS_FILE)
        } else {
            path.to_path_buf()
        };
        let text = std::fs::read_to_string(&file).map_err(|e| vlgloc_core::Error::io(&file, e))?;
        ReplayRecognizer::from_json_str(&text, &file)
    }

    pub fn from_json_str(text: &str, file: &Path) -> VlmResult<ReplayRecognizer> {
        let location = file.display().to_string();
        let detections = Detections::from_json_str(text, &location)?;
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| vlgloc_core::Error::format(&location, e.to_string()))?;
        let unmatched = match v.get("unmatched") {
            None | Some(serde_json::Value::Null) => vec![],
            Some(u) => serde_json::from_value::<Vec<Vec<String>>>(u.clone()).map_err(|e| {
                vlgloc_core::Error::format(
                    &location,
                    format!("field `unmatched` must be one list of names per camera: {e}"),
                )
            })?,
        };
        if !unmatched.is_empty() && unmatched.len() != detections.cameras.len() {
            return Err(vlgloc_core::Error::format(
                &location,
                format!(
                    "field `unmatched` has {} lists but `cameras` has {}",
                    unmatched.len(),
                    detections.cameras.len()
                ),
            )
            .into());
        }
        Ok(ReplayRecognizer {
            source: file.to_path_buf(),
            detections,
            unmatched,
        })
    }

    fn replay(&self, req: &RecognitionRequest) -> VlmResult<Recognition> {
        let n = self.detections.cameras.len();
        if n != req.cameras.len() {
            return Err(VlmError::Config(format!(
                "{}: {n} camera list(s) recorded but the rig has {} camera(s) ({})",
                self.source.display(),
                req.cameras.len(),
                req.cameras.join(", ")
            )));
        }
        if !req.images.is_empty() {
            req.check_image_count()?;
        }
        let matcher = LabelMatcher::new(&req.labels, &req.excluded);
        let cameras = self
            .detections
            .cameras
            .iter()
            .enumerate()
            .map(|(i, names)| {
                let mut all = names.clone();
                if let Some(u) = self.unmatched.get(i) {
                    all.extend(u.iter().cloned());
                }
                let m = matcher.match_all(&all);
                let camera = req.camera_name(i);
                let extents: Vec<Option<[f64; 2]>> = (0..names.len())
                    .map(|j| self.detections.extent(i, j).map(<[f64; 2]>::from))
                    .collect();
                let located = locate(&camera, names, &extents, &matcher);
                let raw = if extents.iter().any(Option::is_some) {
                    let mut one = Detections::new(vec![]);
                    for (j, name) in all.iter().enumerate() {
                        one.push(0, name.clone(), self.detections.extent(i, j));
                    }
                    serde_json::to_value(&one).expect("detections serialise")["cameras"][0]
                        .to_string()
                } else {
                    serde_json::to_string(&all).expect("strings serialise")
                };
                let mut notes = located.notes;
                notes.push(format!("replayed from {}", self.source.display()));
                CameraRecognition {
                    camera,
                    labels: m.labels,
                    unmatched: m.unmatched,
                    excluded: m.excluded,
                    corrections: m.corrections,
                    extents: located.extents,
                    unlocated: located.unlocated,
                    raw,
                    latency_ms: 0.0,
                    usage: None,
                    cached: false,
                    notes,
                }
            })
            .collect();
        Ok(Recognition {
            backend: "replay".into(),
            model: Some(self.source.display().to_string()),
            cameras,
            latency_ms: 0.0,
        })
    }
}

impl Recognizer for ReplayRecognizer {
    fn backend(&self) -> &'static str {
        "replay"
    }

    fn recognize<'a>(
        &'a self,
        request: &'a RecognitionRequest,
    ) -> BoxFuture<'a, VlmResult<Recognition>> {
        Box::pin(async move { self.replay(request) })
    }
}
