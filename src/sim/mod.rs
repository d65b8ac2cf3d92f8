//! Simulation: the bundled demo store and the sensor models behind its sample frames.
//!
//! - [`demo_store`]: a generated, deterministic ~70 m² convenience store like the paper's
//!   retail environment — occupancy grid, labeled footprints, rig and sample frames — and the
//!   writer for `maps/demo-store/`.
//! - [`sensors`]: a 2-D LiDAR cast on the occupancy grid and a perfect label recognizer
//!   (the simulated labels L̄_i(x)), used by the demo frames and by tests.
//!
//! - [`supermarket`]: a large synthetic store for the scaling benchmarks.
//! - [`render`]: camera images of a world (walls, extruded footprints with label signs), for
//!   the demo frames and for testing the recognizers.
//!
//! The evaluation simulator (`vlgloc sim`):
//! - [`worlds`]: the paper's environments as true worlds, imprecise footprint annotations,
//!   the occupancy grid rasterised from the true geometry;
//! - [`perception`]: LiDAR and camera visibility on the true geometry, the recognizer's
//!   confusions and false positives;
//! - [`trajectory`]: a drive through the free space with odometry;
//! - [`simulate`]: all of it written as a dataset (`crate::dataset::format`).

pub mod demo_store;
pub mod perception;
pub mod render;
pub mod sensors;
pub mod supermarket;
pub mod trajectory;
pub mod world;
