//! The camera rig: N cameras fixed on the robot, each casting K rays across its horizontal
//! field of view. The paper's rig is 3 cameras at yaw 0°, +120°, −120°, hfov 87°, 10 rays.

use crate::error::{Error, Result};
use crate::geometry::Pose2;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub name: String,
    /// φ_i, the camera's yaw in the robot frame, degrees counter-clockwise.
    pub yaw_deg: f64,
    /// h, horizontal field of view in degrees.
    #[serde(default = "default_hfov")]
    pub hfov_deg: f64,
    /// K, rays cast across the field of view.
    #[serde(default = "default_rays")]
    pub rays: usize,
    #[serde(default = "default_range")]
    pub max_range_m: f64,
    /// Camera position in the robot frame.
    #[serde(default)]
    pub offset_m: [f64; 2],
}

fn default_hfov() -> f64 {
    87.0
}
fn default_rays() -> usize {
    10
}
fn default_range() -> f64 {
    10.0
}

impl Camera {
    /// Yaw offsets of the K rays relative to the robot heading, radians:
    /// φ_i − h/2 + k·h/(K−1) (a single ray looks straight along φ_i).
    pub fn ray_yaws_rad(&self) -> Vec<f64> {
        let phi = self.yaw_deg.to_radians();
        let h = self.hfov_deg.to_radians();
        if self.rays == 1 {
            return vec![phi];
        }
        (0..self.rays)
            .map(|k| phi - h / 2.0 + k as f64 * h / (self.rays as f64 - 1.0))
            .collect()
    }

    /// Map-frame camera position for a robot pose.
    pub fn position(&self, robot: &Pose2) -> [f64; 2] {
        robot.transform_point(self.offset_m)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    pub cameras: Vec<Camera>,
}

impl Default for Rig {
    /// The paper's rig.
    fn default() -> Self {
        let cam = |name: &str, yaw_deg: f64| Camera {
            name: name.into(),
            yaw_deg,
            hfov_deg: default_hfov(),
            rays: default_rays(),
            max_range_m: default_range(),
            offset_m: [0.0, 0.0],
        };
        Rig {
            cameras: vec![cam("front", 0.0), cam("left", 120.0), cam("right", -120.0)],
        }
    }
}

impl Rig {
    pub fn from_json_str(text: &str, location: &str) -> Result<Rig> {
        let rig: Rig =
            serde_json::from_str(text).map_err(|e| Error::format(location, e.to_string()))?;
        rig.validate(location)?;
        Ok(rig)
    }

    /// Load within `limits`: the file within `max_map_bytes`, at most `max_cameras` cameras.
    pub fn load_within(path: &Path, limits: &crate::limits::Limits) -> Result<Rig> {
        let location = path.display().to_string();
        let text = crate::files::read_text_within(path, limits.max_map_bytes, "--max-map-bytes")?;
        let rig = Rig::from_json_str(&text, &location)?;
        if rig.cameras.len() > limits.max_cameras {
            return Err(Error::format(
                location,
                crate::limits::caps::too_many(
                    rig.cameras.len(),
                    "cameras",
                    limits.max_cameras,
                    "--max-cameras",
                ),
            ));
        }
        Ok(rig)
    }

    pub fn load(path: &Path) -> Result<Rig> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Rig::from_json_str(&text, &path.display().to_string())
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("rig serialises")
    }

    pub fn validate(&self, location: &str) -> Result<()> {
        if self.cameras.is_empty() {
            return Err(Error::format(location, "rig has no cameras"));
        }
        for (i, c) in self.cameras.iter().enumerate() {
            let at = |field: &str| format!("{location}: camera {i} ({:?}) field `{field}`", c.name);
            if !c.yaw_deg.is_finite() {
                return Err(Error::invalid(format!("{}: must be finite", at("yaw_deg"))));
            }
            if !(c.hfov_deg > 0.0 && c.hfov_deg < 360.0) {
                return Err(Error::invalid(format!(
                    "{}: must be in (0, 360), got {}",
                    at("hfov_deg"),
                    c.hfov_deg
                )));
            }
            if c.rays == 0 || c.rays > 1000 {
                return Err(Error::invalid(format!(
                    "{}: must be 1..=1000, got {}",
                    at("rays"),
                    c.rays
                )));
            }
            if !(c.max_range_m > 0.0 && c.max_range_m.is_finite()) {
                return Err(Error::invalid(format!(
                    "{}: must be positive, got {}",
                    at("max_range_m"),
                    c.max_range_m
                )));
            }
            if !c.offset_m.iter().all(|v| v.is_finite()) {
                return Err(Error::invalid(format!(
                    "{}: must be finite",
                    at("offset_m")
                )));
            }
        }
        Ok(())
    }

    pub fn total_rays(&self) -> usize {
        self.cameras.iter().map(|c| c.rays).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_yaws_span_the_field_of_view() {
        let rig = Rig::default();
        let y = rig.cameras[1].ray_yaws_rad();
        assert_eq!(y.len(), 10);
        assert!((y[0] - (120.0f64 - 43.5).to_radians()).abs() < 1e-12);
        assert!((y[9] - (120.0f64 + 43.5).to_radians()).abs() < 1e-12);
    }

    #[test]
    fn rig_file_errors_name_the_field() {
        let e = Rig::from_json_str(
            r#"{"cameras":[{"name":"f","yaw_deg":0,"hfov_deg":-3}]}"#,
            "rig.json",
        )
        .unwrap_err();
        assert!(e.to_string().contains("hfov_deg"), "{e}");
        let e = Rig::from_json_str(r#"{"cameras":[]}"#, "rig.json").unwrap_err();
        assert!(e.to_string().contains("no cameras"), "{e}");
    }
}
