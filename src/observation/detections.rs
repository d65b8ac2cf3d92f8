//! The labels each camera's recognizer reported (L_i), as given and as resolved against the
//! map's labels.

use crate::error::{Error, Result};
use crate::map::LabelTable;
use crate::map::footprints::LabelId;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Detections file: `{"cameras": [["snack", "drink"], [], ["microwave oven"]]}`, one list per
/// camera in rig order. Other top-level members (e.g. `unmatched`, `latency_ms` written by a
/// recognizer) are accepted and ignored here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Detections {
    pub cameras: Vec<Vec<String>>,
}

impl Detections {
    pub fn from_json_str(text: &str, location: &str) -> Result<Detections> {
        let d: Detections =
            serde_json::from_str(text).map_err(|e| Error::format(location, e.to_string()))?;
        for (i, cam) in d.cameras.iter().enumerate() {
            if let Some(j) = cam.iter().position(|l| l.trim().is_empty()) {
                return Err(Error::format(
                    location,
                    format!("cameras[{i}][{j}] is an empty label"),
                ));
            }
        }
        Ok(d)
    }

    pub fn load(path: &Path) -> Result<Detections> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Detections::from_json_str(&text, &path.display().to_string())
    }
}

/// Detections resolved against a map's labels: L_i as label ids, plus the names that are not
/// map labels (kept and reported, never silently dropped) and those excluded on request.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ResolvedDetections {
    /// L_i per camera: distinct map label ids, sorted.
    pub labels: Vec<Vec<LabelId>>,
    /// Per camera, the reported names that are not labels of the map.
    pub unmatched: Vec<Vec<String>>,
    /// Per camera, the reported map labels dropped because they were excluded.
    pub excluded: Vec<Vec<String>>,
}

impl ResolvedDetections {
    /// Resolve names to label ids. Matching is exact after trimming surrounding whitespace
    /// (the recognizers do the fuzzy matching and report what they changed).
    pub fn resolve(
        det: &Detections,
        table: &LabelTable,
        excluded: &[LabelId],
        n_cameras: usize,
    ) -> Result<Self> {
        if det.cameras.len() != n_cameras {
            return Err(Error::invalid(format!(
                "detections list {} camera(s) but the rig has {n_cameras}; give one list per camera in rig order (an empty list when a camera saw nothing)",
                det.cameras.len()
            )));
        }
        // One flag per label: resolving is O(names · log labels), whatever the exclusions.
        let mut is_excluded = vec![false; table.labels.len()];
        for id in excluded {
            if let Some(flag) = is_excluded.get_mut(id.0 as usize) {
                *flag = true;
            }
        }
        let mut out = ResolvedDetections::default();
        for cam in &det.cameras {
            let (mut ids, mut unmatched, mut excl) = (vec![], vec![], vec![]);
            for name in cam {
                let name = name.trim();
                match table.id(name) {
                    Some(id) if is_excluded[id.0 as usize] => excl.push(name.to_string()),
                    Some(id) => ids.push(id),
                    None => unmatched.push(name.to_string()),
                }
            }
            ids.sort();
            ids.dedup();
            out.labels.push(ids);
            out.unmatched.push(unmatched);
            out.excluded.push(excl);
        }
        Ok(out)
    }

    pub fn total_unmatched(&self) -> usize {
        self.unmatched.iter().map(Vec::len).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_names_are_resolved_and_unmatched_kept() {
        let map = crate::map::FootprintMap::new(vec![crate::map::Footprint::new(
            "a",
            "snack",
            crate::map::Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
        )]);
        let t = map.label_table();
        let d = Detections {
            cameras: vec![
                vec!["snack".into(), " snack ".into(), "cup noodle".into()],
                vec![],
            ],
        };
        let r = ResolvedDetections::resolve(&d, &t, &[], 2).unwrap();
        assert_eq!(r.labels, vec![vec![LabelId(0)], vec![]]);
        assert_eq!(r.unmatched[0], vec!["cup noodle"]);
        let e = ResolvedDetections::resolve(&d, &t, &[], 3).unwrap_err();
        assert!(e.to_string().contains("rig has 3"), "{e}");
    }
}
