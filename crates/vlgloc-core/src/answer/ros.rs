//! The answer as ROS wants it: a `geometry_msgs/msg/PoseWithCovarianceStamped`-shaped object
//! that nav2's AMCL takes on `/initialpose`. Field names and nesting follow the message, so
//! the JSON is what `ros2 topic pub /initialpose geometry_msgs/msg/PoseWithCovarianceStamped
//! "$(…)"` accepts in YAML form, and a bridge can publish it field for field.

use crate::geometry::Pose2;
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RosTime {
    pub sec: i32,
    pub nanosec: u32,
}

impl RosTime {
    /// Zero: AMCL then uses the latest transform rather than one at a given time.
    pub const ZERO: RosTime = RosTime { sec: 0, nanosec: 0 };

    pub fn from_nanos(ns: i64) -> RosTime {
        RosTime {
            sec: ns.div_euclid(1_000_000_000) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }

    pub fn now() -> RosTime {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        RosTime {
            sec: d.as_secs() as i32,
            nanosec: d.subsec_nanos(),
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosHeader {
    pub stamp: RosTime,
    pub frame_id: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosPoint {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosQuaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosPose {
    pub position: RosPoint,
    pub orientation: RosQuaternion,
}

/// `geometry_msgs/msg/PoseWithCovariance`: the covariance is 6 × 6, row-major, over
/// (x, y, z, rotation about x, about y, about z).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosPoseWithCovariance {
    pub pose: RosPose,
    pub covariance: Vec<f64>,
}

/// `geometry_msgs/msg/PoseWithCovarianceStamped`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    pub header: RosHeader,
    pub pose: RosPoseWithCovariance,
}

/// Where (x, y, θ) sit among the six axes of a ROS covariance.
const AXES: [usize; 3] = [0, 1, 5];

impl PoseWithCovarianceStamped {
    /// A planar pose in the `map` frame with its 3 × 3 covariance over (x, y, θ) (m², m·rad,
    /// rad²), placed in the x, y and yaw slots of the 6 × 6; z, roll and pitch get zero.
    pub fn from_pose2(pose: Pose2, covariance: [[f64; 3]; 3], stamp: RosTime) -> Self {
        let mut cov = vec![0.0; 36];
        for (i, &a) in AXES.iter().enumerate() {
            for (j, &b) in AXES.iter().enumerate() {
                cov[a * 6 + b] = covariance[i][j];
            }
        }
        let (s, c) = (pose.theta / 2.0).sin_cos();
        PoseWithCovarianceStamped {
            header: RosHeader {
                stamp,
                frame_id: "map".into(),
            },
            pose: RosPoseWithCovariance {
                pose: RosPose {
                    position: RosPoint {
                        x: pose.x,
                        y: pose.y,
                        z: 0.0,
                    },
                    orientation: RosQuaternion {
                        x: 0.0,
                        y: 0.0,
                        z: s,
                        w: c,
                    },
                },
                covariance: cov,
            },
        }
    }

    /// The planar pose back (yaw of the quaternion) and the 3 × 3 from its slots.
    pub fn to_pose2(&self) -> (Pose2, [[f64; 3]; 3]) {
        let p = &self.pose.pose;
        let q = p.orientation;
        let yaw = crate::geometry::quaternion_heading([q.x, q.y, q.z, q.w]);
        let mut c = [[0.0; 3]; 3];
        for (i, &a) in AXES.iter().enumerate() {
            for (j, &b) in AXES.iter().enumerate() {
                c[i][j] = self.pose.covariance.get(a * 6 + b).copied().unwrap_or(0.0);
            }
        }
        (Pose2::new(p.position.x, p.position.y, yaw), c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_by_three_lands_in_the_x_y_yaw_slots() {
        let cov = [
            [0.04, 0.01, 0.002],
            [0.01, 0.09, 0.003],
            [0.002, 0.003, 0.25],
        ];
        let m = PoseWithCovarianceStamped::from_pose2(
            Pose2::new(5.5, 2.75, std::f64::consts::FRAC_PI_2),
            cov,
            RosTime::from_nanos(1_700_000_000_250_000_000),
        );
        let c = &m.pose.covariance;
        assert_eq!(c.len(), 36);
        assert_eq!((c[0], c[1], c[5]), (0.04, 0.01, 0.002));
        assert_eq!((c[6], c[7], c[11]), (0.01, 0.09, 0.003));
        assert_eq!((c[30], c[31], c[35]), (0.002, 0.003, 0.25));
        let nonzero: Vec<usize> = (0..36).filter(|&i| c[i] != 0.0).collect();
        assert_eq!(nonzero, [0, 1, 5, 6, 7, 11, 30, 31, 35]);
        let q = m.pose.pose.orientation;
        assert!((q.z - 0.5f64.sqrt()).abs() < 1e-15 && (q.w - 0.5f64.sqrt()).abs() < 1e-15);
        assert_eq!((q.x, q.y), (0.0, 0.0));
        assert_eq!(m.header.frame_id, "map");
        assert_eq!(
            m.header.stamp,
            RosTime {
                sec: 1_700_000_000,
                nanosec: 250_000_000
            }
        );
        let (p, back) = m.to_pose2();
        assert!((p.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(back, cov);
    }

    #[test]
    fn json_has_the_message_fields() {
        let m = PoseWithCovarianceStamped::from_pose2(
            Pose2::new(1.0, 2.0, 0.0),
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            RosTime::ZERO,
        );
        let v = serde_json::to_value(&m).unwrap();
        assert_eq!(v["header"]["frame_id"], "map");
        assert_eq!(v["header"]["stamp"]["sec"], 0);
        assert_eq!(v["header"]["stamp"]["nanosec"], 0);
        assert_eq!(v["pose"]["pose"]["position"]["x"], 1.0);
        assert_eq!(v["pose"]["pose"]["orientation"]["w"], 1.0);
        assert_eq!(v["pose"]["covariance"].as_array().unwrap().len(), 36);
        let back: PoseWithCovarianceStamped = serde_json::from_value(v).unwrap();
        assert_eq!(back, m);
        assert_eq!(
            RosTime::from_nanos(-1),
            RosTime {
                sec: -1,
                nanosec: 999_999_999
            }
        );
    }
}
