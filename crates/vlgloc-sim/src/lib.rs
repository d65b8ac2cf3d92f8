//! # vlgloc-sim — simulated worlds and evaluation datasets
//!
//! - [`sim`]: the paper-like worlds, the demo store, the supermarket, sensors simulated on
//!   the map or on the true geometry with a recognizer's errors, trajectories, rendered
//!   camera images.
//! - [`dataset`]: the evaluation dataset format and its sources — simulation, CARMEN logs,
//!   and ROS bags (feature `bags`, on by default: MCAP and SQLite storage).
//!
//! Built on `vlgloc-core` only; [`dataset`] uses [`sim`], never the reverse.

pub mod dataset;
pub mod sim;
