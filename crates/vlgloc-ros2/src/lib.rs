//! # vlgloc-ros2 — vlgloc as a live ROS 2 node
//!
//! `vlgloc ros2` in pure Rust: no ROS installation, the RTPS wire ROS 2's own middlewares
//! speak (RustDDS through `ros2-client`). Layers, lowest first:
//!
//! - [`msg`]: the ROS messages as serde structs in wire order;
//! - [`convert`]: every conversion between them and vlgloc's types;
//! - [`tf`]: the odometry out of TF (`odom → base_link`), for robots without an Odometry
//!   topic;
//! - [`live`]: the robot's streams paired into the frames of a tracking session (the one
//!   `vlgloc track` and the server step), and when to seed nav2 — no DDS;
//! - [`cameras`]: camera images to detections through a recognizer, at most once a period;
//! - [`node`]: the topics, QoS and loop on the DDS wire.

pub mod cameras;
pub mod convert;
pub mod live;
pub mod msg;
pub mod node;
pub mod tf;
