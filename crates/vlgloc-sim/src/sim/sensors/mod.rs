//! The robot's sensors, simulated two ways:
//!
//! - [`on_map`]: on the map the localizer uses — the LiDAR cast on the occupancy grid, the
//!   cameras' labels from the footprints (a perfect recognizer); the demo store's sample
//!   frames and tests;
//! - [`true_geometry`]: on the true geometry of an evaluation world — the LiDAR cast on the
//!   true solids, dense camera visibility with occlusion, range and size limits, people in
//!   the way;
//!
//! and what both share or add:
//! - [`lidar`]: the scanner's settings and beam model (noise, dropouts, range limits);
//! - [`recognizer`]: the recognizer's confusions and false positives.

pub mod lidar;
pub mod on_map;
pub mod recognizer;
pub mod true_geometry;
