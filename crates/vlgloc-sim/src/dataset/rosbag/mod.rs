//! ROS 2 bags as datasets (`vlgloc import rosbag`): rosbag2 directories and single `.mcap`
//! or `.db3` files ([`bag`]; MCAP records framed, bounded and decompressed by [`records`]),
//! the CDR wire format ([`cdr`]) and the messages read from it
//! ([`messages`]: LaserScan, Image, CompressedImage, Odometry, PoseStamped,
//! PoseWithCovarianceStamped, TFMessage), the TF tree for the laser's mounting ([`tf`]),
//! which topic plays which part ([`topics`]) and the import itself ([`import`](mod@import)).

pub mod bag;
pub mod cdr;
pub mod import;
pub mod messages;
pub mod records;
pub mod tf;
pub mod topics;

pub use bag::{Bag, Storage, TopicInfo};
pub use import::{ImportSummary, RosbagParams, import};
pub use topics::{Overview, overview};
