//! What to recognize: one image per camera in rig order, and the candidate labels.

use super::{VlmError, VlmResult};

/// One camera's image as uploaded or read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraImage {
    /// Where it came from, for messages: a path or a multipart field name.
    pub source: String,
    pub bytes: Vec<u8>,
}

impl CameraImage {
    pub fn new(source: impl Into<String>, bytes: Vec<u8>) -> CameraImage {
        CameraImage {
            source: source.into(),
            bytes,
        }
    }

    /// Read an image file (its content is checked later, before any request).
    pub fn load(path: &std::path::Path) -> VlmResult<CameraImage> {
        let bytes = std::fs::read(path).map_err(|e| vlgloc_core::Error::io(path, e))?;
        Ok(CameraImage::new(path.display().to_string(), bytes))
    }
}

/// What to recognize: one image per camera in rig order, and the candidate labels.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RecognitionRequest {
    /// Camera names in rig order (e.g. `front`, `left`, `right`).
    pub cameras: Vec<String>,
    /// One image per camera, in the same order (empty for the replay backend).
    pub images: Vec<CameraImage>,
    /// The map's labels with the excluded ones removed: what the model is asked about.
    pub labels: Vec<String>,
    /// Excluded map labels: if a backend reports one anyway it is listed as excluded.
    pub excluded: Vec<String>,
}

impl RecognitionRequest {
    /// `camera 0 (front)`, for messages.
    pub fn camera_name(&self, i: usize) -> String {
        match self.cameras.get(i) {
            Some(n) => format!("camera {i} ({n})"),
            None => format!("camera {i}"),
        }
    }

    /// A request for a map: its labels minus `exclude` (which must be map labels).
    pub fn for_map(
        footprints: &vlgloc_core::map::FootprintMap,
        rig: &vlgloc_core::rig::Rig,
        images: Vec<CameraImage>,
        exclude: &[String],
    ) -> VlmResult<RecognitionRequest> {
        let table = footprints.label_table();
        let excluded_ids = table.ids_to_exclude(exclude)?;
        let excluded: Vec<String> = excluded_ids
            .iter()
            .map(|&id| table.name(id).to_string())
            .collect();
        let skip: std::collections::HashSet<&str> = excluded.iter().map(String::as_str).collect();
        let labels = table
            .labels
            .iter()
            .filter(|l| !skip.contains(l.as_str()))
            .cloned()
            .collect();
        Ok(RecognitionRequest {
            cameras: rig.cameras.iter().map(|c| c.name.clone()).collect(),
            images,
            labels,
            excluded,
        })
    }

    /// Images must be one per camera.
    pub fn check_image_count(&self) -> VlmResult<()> {
        if self.images.len() != self.cameras.len() {
            return Err(VlmError::Config(format!(
                "{} image(s) given for a rig of {} camera(s) ({}); give one image per camera in rig order",
                self.images.len(),
                self.cameras.len(),
                self.cameras.join(", ")
            )));
        }
        Ok(())
    }
}
