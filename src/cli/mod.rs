//! The `vlgloc` commands, one file each, over the library; [`choice`] offers library enums
//! as flag values, [`model`], [`prepared_cache`] and [`recognizer`] hold the options several commands
//! share.

pub mod ablate;
pub mod advise;
pub mod check_map;
pub mod choice;
pub mod demo_store;
pub mod eval;
pub mod eval_all;
pub mod eval_tracking;
pub mod export_ros_map;
pub mod import;
pub mod import_plan;
pub mod localize;
pub mod logging;
pub mod model;
pub mod prepared_cache;
pub mod progress;
pub mod recognize;
pub mod recognizer;
pub mod ros2;
pub mod score;
pub mod serve;
pub mod session;
pub mod sim;
pub mod track;
