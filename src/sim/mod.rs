//! Simulation: the bundled demo store and the sensor models behind its sample frames.
//!
//! - [`demo_store`]: a generated, deterministic ~70 m² convenience store like the paper's
//!   retail environment — occupancy grid, labeled footprints, rig and sample frames — and the
//!   writer for `maps/demo-store/`.
//! - [`sensors`]: a 2-D LiDAR cast on the occupancy grid and a perfect label recognizer
//!   (the simulated labels L̄_i(x)), used by the demo frames and by tests.
//!
//! - [`supermarket`]: a large synthetic store for the scaling benchmarks.
//!
//! The richer simulator (imprecise footprint annotations, recognizer confusion models,
//! trajectories) is future work tracked in a separate issue.

pub mod demo_store;
pub mod sensors;
pub mod supermarket;
