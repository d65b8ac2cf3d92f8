//! Evaluation datasets on disk: the format ([`format`](mod@format): `dataset.json`, `frames.jsonl`,
//! `map/`, `truth/`), datasets from simulation ([`from_sim`], `vlgloc sim`), from
//! corrected CARMEN laser logs ([`carmen`], `vlgloc import carmen`) and from ROS 2 bags
//! ([`rosbag`], `vlgloc import rosbag`).

pub mod carmen;
pub mod format;
pub mod from_sim;
#[cfg(feature = "bags")]
pub mod rosbag;
