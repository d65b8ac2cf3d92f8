//! Simulation: the bundled demo store, the benchmark supermarket, the evaluation worlds and
//! the sensors behind their frames.
//!
//! - [`demo_store`]: a generated, deterministic ~70 m² convenience store like the paper's
//!   retail environment — occupancy grid, labeled footprints, rig and sample frames — and the
//!   writer for `maps/demo-store/`.
//! - [`supermarket`]: a large synthetic store for the scaling benchmarks (the evaluation's
//!   supermarket is a world, [`world::supermarket`]).
//! - [`render`]: camera images of a world (walls, extruded footprints with label signs), for
//!   the demo frames and for testing the recognizers.
//! - [`sensors`]: the robot's sensors simulated on the map the localizer uses
//!   ([`sensors::on_map`]: LiDAR on the occupancy grid, labels from the footprints; the demo
//!   frames and tests) or on the true geometry of an evaluation world
//!   ([`sensors::true_geometry`]), and the recognizer's errors ([`sensors::recognizer`]).
//! - [`noise`]: the simulator's Gaussian noise.
//!
//! The evaluation simulator (`vlgloc sim`):
//! - [`world`]: the paper's environments as true worlds (the store's layout shared with the
//!   demo store) and the supermarket beyond them, imprecise footprint annotations, the occupancy grid rasterised from the
//!   true geometry;
//! - [`sensors::true_geometry`] and [`sensors::recognizer`]: what the robot perceives there;
//! - [`trajectory`]: a drive through the free space with odometry;
//! - `crate::dataset::from_sim`: all of it written as a dataset (`crate::dataset::format`).

pub mod demo_store;
pub mod noise;
pub mod render;
pub mod sensors;
pub mod supermarket;
pub mod trajectory;
pub mod world;
