//! What the robot observed: the labels each camera's recognizer reported (L_i), and a 2-D
//! laser scan in the fields of `sensor_msgs/LaserScan`.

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
        let mut out = ResolvedDetections::default();
        for cam in &det.cameras {
            let (mut ids, mut unmatched, mut excl) = (vec![], vec![], vec![]);
            for name in cam {
                let name = name.trim();
                match table.id(name) {
                    Some(id) if excluded.contains(&id) => excl.push(name.to_string()),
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

/// A 2-D laser scan (`sensor_msgs/LaserScan` fields). `ranges` entries that are null or
/// outside [range_min, range_max] mean "no return".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    pub angle_min: f64,
    pub angle_increment: f64,
    pub range_min: f64,
    pub range_max: f64,
    pub ranges: Vec<Option<f64>>,
    /// Pose [x, y, yaw] of the laser in the robot frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<[f64; 3]>,
}

impl Scan {
    pub fn from_json_str(text: &str, location: &str) -> Result<Scan> {
        let s: Scan =
            serde_json::from_str(text).map_err(|e| Error::format(location, e.to_string()))?;
        s.validate(location)?;
        Ok(s)
    }

    pub fn load(path: &Path) -> Result<Scan> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Scan::from_json_str(&text, &path.display().to_string())
    }

    pub fn validate(&self, location: &str) -> Result<()> {
        let field =
            |f: &str, what: &str| Err(Error::format(location, format!("field `{f}` {what}")));
        if self.ranges.is_empty() {
            return field("ranges", "is empty: a scan needs at least one beam");
        }
        if !self.angle_min.is_finite() {
            return field("angle_min", "must be finite");
        }
        if !(self.angle_increment.is_finite() && self.angle_increment != 0.0) {
            return field("angle_increment", "must be finite and non-zero");
        }
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return field("range_min", "must be finite and ≥ 0");
        }
        if !(self.range_max.is_finite() && self.range_max > self.range_min) {
            return field("range_max", "must be finite and greater than range_min");
        }
        if let Some(p) = self.pose
            && !p.iter().all(|v| v.is_finite())
        {
            return field("pose", "must be finite");
        }
        Ok(())
    }

    /// Whether beam `i` returned: a finite range inside [range_min, range_max).
    /// Readings at range_max are "no return" (as in nav2's likelihood field).
    pub fn is_valid_range(&self, r: Option<f64>) -> bool {
        matches!(r, Some(r) if r.is_finite() && r >= self.range_min && r < self.range_max)
    }

    pub fn beam_angle(&self, i: usize) -> f64 {
        self.angle_min + i as f64 * self.angle_increment
    }

    pub fn laser_pose(&self) -> crate::geometry::Pose2 {
        let p = self.pose.unwrap_or([0.0; 3]);
        crate::geometry::Pose2::new(p[0], p[1], p[2])
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("scan serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_ranges_is_a_clear_error() {
        let e = Scan::from_json_str(
            r#"{"angle_min":0,"angle_increment":0.1,"range_min":0.1,"range_max":10,"ranges":[]}"#,
            "scan.json",
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("scan.json") && e.to_string().contains("ranges"),
            "{e}"
        );
    }

    #[test]
    fn null_ranges_are_no_return() {
        let s = Scan::from_json_str(
            r#"{"angle_min":0,"angle_increment":0.1,"range_min":0.1,"range_max":10,"ranges":[1.0,null,10.0,0.05]}"#,
            "scan.json",
        )
        .unwrap();
        let valid: Vec<bool> = s.ranges.iter().map(|r| s.is_valid_range(*r)).collect();
        assert_eq!(valid, vec![true, false, false, false]);
    }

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
