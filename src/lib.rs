//! # vlgloc — VLG-Loc global localization on labeled footprint maps
//!
//! The method of Aoki et al., "VLG-Loc: Vision-Language Global Localization from Labeled
//! Footprint Maps", and the product around it. This crate gathers the workspace's crates
//! under one name (ARCHITECTURE.md, "Crates"), lowest layer first:
//!
//! - `vlgloc-core`: [`error`], [`geometry`], [`files`], [`limits`], [`rig`], [`map`],
//!   [`observation`], [`visibility`], [`likelihood`], [`mcl`], [`localizer`], [`answer`];
//! - `vlgloc-perception`: [`vlm`];
//! - `vlgloc-sim`: [`sim`], [`dataset`];
//! - `vlgloc-eval`: [`baselines`], [`advisor`], [`eval`];
//! - `vlgloc-server`: [`viz`], [`server`];
//! - `vlgloc-ros2`: [`ros2`], the live node.
//!
//! The `vlgloc` binary (`src/main.rs`, `src/cli/`) sits on top and only parses arguments and
//! prints.

pub use vlgloc_core::{
    Error, Pose2, Result, answer, error, files, geometry, likelihood, limits, localizer, map, mcl,
    observation, rig, visibility,
};
pub use vlgloc_eval::{advisor, baselines, eval};
pub use vlgloc_perception::vlm;
pub use vlgloc_ros2 as ros2;
pub use vlgloc_server::{server, viz};
pub use vlgloc_sim::{dataset, sim};
