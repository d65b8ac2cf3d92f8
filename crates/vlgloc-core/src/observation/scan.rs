//! A 2-D laser scan Z_s in the fields of `sensor_msgs/LaserScan`.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
        if let Some(p) = self.pose {
            crate::limits::caps::check_position("pose", p[0], p[1])
                .map_err(|e| Error::format(location, e))?;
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
    fn a_laser_pose_out_of_range_is_refused() {
        let scan = |pose: &str| {
            Scan::from_json_str(
                &format!(
                    r#"{{"angle_min":0,"angle_increment":0.1,"range_min":0.1,"range_max":10,"ranges":[1.0],"pose":{pose}}}"#
                ),
                "scan.json",
            )
        };
        assert!(scan("[0.2, 0, 0]").is_ok());
        let e = scan("[0.2, 1e7, 0]").unwrap_err().to_string();
        assert!(
            e.starts_with("scan.json: field `pose.y`: ") && e.contains("±10000 m"),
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
}
