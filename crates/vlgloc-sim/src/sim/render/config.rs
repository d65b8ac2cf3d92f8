//! The renderer's image and camera geometry.

use vlgloc_core::error::{Error, Result};

/// Image and camera geometry of the renderer.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderConfig {
    pub width: u32,
    pub height: u32,
    /// Height of every camera above the floor.
    pub camera_height_m: f64,
    /// Height of the walls (and of the ceiling).
    pub wall_height_m: f64,
    /// Nothing farther than this is drawn.
    pub max_distance_m: f64,
    /// Supersampling factor per axis (1 = none); 2 gives smooth edges and sign text.
    pub supersample: u32,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            width: 640,
            height: 480,
            camera_height_m: 1.1,
            wall_height_m: 2.5,
            max_distance_m: 50.0,
            supersample: 2,
        }
    }
}

impl RenderConfig {
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::invalid(format!("render config: {what}")));
        if !(8..=8192).contains(&self.width) || !(8..=8192).contains(&self.height) {
            return bad(format!(
                "width and height must be 8..=8192 pixels, got {}×{}",
                self.width, self.height
            ));
        }
        if !(1..=4).contains(&self.supersample) {
            return bad(format!(
                "supersample must be 1..=4, got {}",
                self.supersample
            ));
        }
        if !(self.camera_height_m.is_finite()
            && self.camera_height_m > 0.0
            && self.wall_height_m.is_finite()
            && self.wall_height_m > self.camera_height_m)
        {
            return bad(format!(
                "need 0 < camera_height_m < wall_height_m, got {} and {}",
                self.camera_height_m, self.wall_height_m
            ));
        }
        if !(self.max_distance_m.is_finite() && self.max_distance_m > 0.0) {
            return bad(format!(
                "max_distance_m must be positive, got {}",
                self.max_distance_m
            ));
        }
        Ok(())
    }
}
