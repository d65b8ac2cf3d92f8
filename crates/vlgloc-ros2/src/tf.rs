//! Odometry out of TF, for robots that publish no `nav_msgs/Odometry` topic (`--odom-tf`):
//! the pose of the base frame in the odometry frame, `odom → base_link`, as `/tf` carries
//! it (`tf2_msgs/TFMessage`).
//!
//! What is followed, and what is not:
//!
//! - **One moving link.** A transform on `/tf` whose parent is the odometry frame. Its child
//!   is the base frame (the direct transform), or a frame linked to the base frame by fixed
//!   transforms on `/tf_static` (`odom → base_footprint` on `/tf`, `base_footprint →
//!   base_link` on `/tf_static`, as robot_state_publisher publishes a fixed joint). The
//!   fixed links are composed with the moving one, seen from above.
//! - **Not followed:** a chain with more than one moving link (odom → a → base, both on
//!   `/tf`), or fixed links sent on `/tf` rather than `/tf_static`. Such a transform from
//!   the odometry frame is counted as not reaching the base frame, and no odometry comes of
//!   it: give `--base-frame` the moving link's child instead.
//!
//! The pose of a direct transform is read as an Odometry message's pose is
//! ([`crate::convert::pose2_of`]), so the same motion over TF or over Odometry gives the
//! tracker the same samples, bit for bit.

use crate::convert::pose2_of;
use crate::msg::{Pose, TfMessage, Time};
use vlgloc_core::Pose2;
use vlgloc_sim::dataset::rosbag::messages;
use vlgloc_sim::dataset::rosbag::tf::{TfTree, frame_name, planar};

/// The odometry pose in TF: the odometry frame's moving link, and the fixed links to the
/// base frame heard on `/tf_static`.
#[derive(Clone, Debug)]
pub struct TfOdometry {
    odom_frame: String,
    base_frame: String,
    fixed: TfTree,
}

/// What one `/tf` message says of the odometry.
#[derive(Clone, Debug, PartialEq)]
pub enum TfOdometrySample {
    /// The base frame's pose in the odometry frame at the transform's stamp.
    Pose(Time, Pose2),
    /// A transform from the odometry frame to `child`, from which no fixed link heard on
    /// `/tf_static` leads to the base frame (yet: the fixed links may come later).
    NoPath { child: String },
    /// Nothing from the odometry frame.
    None,
}

impl TfOdometry {
    /// `odom_frame → base_frame` (TF frame ids; a leading `/` is ignored).
    pub fn new(odom_frame: &str, base_frame: &str) -> TfOdometry {
        TfOdometry {
            odom_frame: frame_name(odom_frame).to_string(),
            base_frame: frame_name(base_frame).to_string(),
            fixed: TfTree::default(),
        }
    }

    pub fn odom_frame(&self) -> &str {
        &self.odom_frame
    }

    pub fn base_frame(&self) -> &str {
        &self.base_frame
    }

    /// The fixed links of a `/tf_static` message (a later link of the same child replaces
    /// the earlier).
    pub fn add_static(&mut self, m: &TfMessage) {
        self.fixed.add(&bag_tf(m), false);
    }

    /// The odometry of a `/tf` message: its first transform from the odometry frame that
    /// reaches the base frame.
    pub fn sample(&self, m: &TfMessage) -> TfOdometrySample {
        let mut out = TfOdometrySample::None;
        for t in &m.transforms {
            if frame_name(&t.header.frame_id) != self.odom_frame {
                continue;
            }
            let child = frame_name(&t.child_frame_id);
            let moving = pose2_of(&Pose {
                position: t.transform.translation,
                orientation: t.transform.rotation,
            });
            if child == self.base_frame {
                return TfOdometrySample::Pose(t.header.stamp, moving);
            }
            match self.fixed.lookup(child, &self.base_frame) {
                Some(link) => {
                    let ([x, y, theta], _) = planar(&link);
                    // A link straight up (base_footprint → base_link) moves nothing seen from
                    // above: the moving link's pose unchanged, not recomputed.
                    let pose = if x == 0.0 && y == 0.0 && theta == 0.0 {
                        moving
                    } else {
                        moving.compose(&Pose2::new(x, y, theta))
                    };
                    return TfOdometrySample::Pose(t.header.stamp, pose);
                }
                None => {
                    out = TfOdometrySample::NoPath {
                        child: child.to_string(),
                    }
                }
            }
        }
        out
    }
}

/// A TF message as the bag import's TF tree reads it.
fn bag_tf(m: &TfMessage) -> messages::TfMessage {
    messages::TfMessage {
        transforms: m
            .transforms
            .iter()
            .map(|t| {
                let (p, q) = (t.transform.translation, t.transform.rotation);
                messages::TransformStamped {
                    header: messages::Header {
                        stamp: messages::Time {
                            sec: t.header.stamp.sec,
                            nanosec: t.header.stamp.nanosec,
                        },
                        frame_id: t.header.frame_id.clone(),
                    },
                    child_frame_id: t.child_frame_id.clone(),
                    translation: [p.x, p.y, p.z],
                    rotation: [q.x, q.y, q.z, q.w],
                }
            })
            .collect(),
    }
}

/// A TF message of one transform `parent → child` at `pose` (planar), `z` up.
pub fn transform_msg(parent: &str, child: &str, pose: &Pose2, z: f64, stamp: Time) -> TfMessage {
    let p = crate::convert::pose_msg(pose);
    TfMessage {
        transforms: vec![crate::msg::TransformStamped {
            header: crate::convert::header(stamp, parent),
            child_frame_id: child.to_string(),
            transform: crate::msg::Transform {
                translation: crate::msg::Point { z, ..p.position },
                rotation: p.orientation,
            },
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::{odometry_msg, odometry_of};

    fn t(s: f64) -> Time {
        Time::from_seconds(s)
    }

    #[test]
    fn the_direct_transform_is_the_odometry_messages_pose_bit_for_bit() {
        let tf = TfOdometry::new("odom", "/base_link");
        let p = Pose2::new(1.25, -0.5, 2.9);
        let m = transform_msg("/odom", "base_link", &p, 0.0, t(3.5));
        assert_eq!(
            tf.sample(&m),
            TfOdometrySample::Pose(t(3.5), odometry_of(&odometry_msg(&p, t(3.5))))
        );
        // Other transforms are not odometry.
        let other = transform_msg("map", "odom", &p, 0.0, t(3.5));
        assert_eq!(tf.sample(&other), TfOdometrySample::None);
    }

    #[test]
    fn a_moving_link_and_fixed_links_are_composed_and_a_missing_link_is_said() {
        let mut tf = TfOdometry::new("odom", "base_link");
        let moving = Pose2::new(2.0, 1.0, std::f64::consts::FRAC_PI_2);
        let m = transform_msg("odom", "base_footprint", &moving, 0.0, t(1.0));
        assert_eq!(
            tf.sample(&m),
            TfOdometrySample::NoPath {
                child: "base_footprint".into()
            }
        );
        // base_link straight above base_footprint: the moving link's pose, exactly.
        tf.add_static(&transform_msg(
            "base_footprint",
            "base_link",
            &Pose2::new(0.0, 0.0, 0.0),
            0.1,
            t(0.0),
        ));
        let as_sent = odometry_of(&odometry_msg(&moving, t(1.0)));
        assert_eq!(tf.sample(&m), TfOdometrySample::Pose(t(1.0), as_sent));
        // base_link 0.3 m ahead of base_footprint: 0.3 m along the heading.
        tf.add_static(&transform_msg(
            "base_footprint",
            "base_link",
            &Pose2::new(0.3, 0.0, 0.0),
            0.1,
            t(0.0),
        ));
        let TfOdometrySample::Pose(_, p) = tf.sample(&m) else {
            panic!("no pose")
        };
        assert!(
            (p.x - 2.0).abs() < 1e-12 && (p.y - 1.3).abs() < 1e-12,
            "{p:?}"
        );
        assert!((p.theta - moving.theta).abs() < 1e-12);
    }
}
