//! The ROS 2 messages `vlgloc import rosbag` reads, decoded from CDR ([`super::cdr`]) by
//! their fixed layouts (the `.msg` definitions of ROS 2 Humble and later; these fields have
//! not changed since Dashing).

use super::cdr::{CdrReader, CdrResult};

pub const LASER_SCAN: &str = "sensor_msgs/msg/LaserScan";
pub const IMAGE: &str = "sensor_msgs/msg/Image";
pub const COMPRESSED_IMAGE: &str = "sensor_msgs/msg/CompressedImage";
pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
pub const POSE_WITH_COVARIANCE_STAMPED: &str = "geometry_msgs/msg/PoseWithCovarianceStamped";
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";

/// The message types that carry a pose over time (odometry or ground truth).
pub const POSE_TYPES: [&str; 3] = [ODOMETRY, POSE_STAMPED, POSE_WITH_COVARIANCE_STAMPED];
/// The message types a camera topic may have.
pub const IMAGE_TYPES: [&str; 2] = [IMAGE, COMPRESSED_IMAGE];

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch.
    pub fn nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    pub fn is_zero(&self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `geometry_msgs/Quaternion` as [x, y, z, w].
pub type Quaternion = [f64; 4];

/// `geometry_msgs/Pose`: position [x, y, z] and orientation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub position: [f64; 3],
    pub orientation: Quaternion,
}

/// `sensor_msgs/LaserScan`.
#[derive(Clone, Debug, PartialEq)]
pub struct LaserScan {
    pub header: Header,
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

/// `sensor_msgs/Image`.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Vec<u8>,
}

/// `sensor_msgs/CompressedImage`.
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

/// `nav_msgs/Odometry` (the twist is read and kept, though the import uses only the pose).
#[derive(Clone, Debug, PartialEq)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: Pose,
    pub pose_covariance: [f64; 36],
    pub linear: [f64; 3],
    pub angular: [f64; 3],
    pub twist_covariance: [f64; 36],
}

/// `geometry_msgs/PoseStamped`.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

/// `geometry_msgs/PoseWithCovarianceStamped`.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseWithCovarianceStamped {
    pub header: Header,
    pub pose: Pose,
    pub covariance: [f64; 36],
}

/// `geometry_msgs/TransformStamped`.
#[derive(Clone, Debug, PartialEq)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub translation: [f64; 3],
    pub rotation: Quaternion,
}

/// `tf2_msgs/TFMessage`.
#[derive(Clone, Debug, PartialEq)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

/// One decoded message of a type the import knows.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    LaserScan(LaserScan),
    Image(Image),
    CompressedImage(CompressedImage),
    /// Boxed, like the other covariance-carrying message: their 36-element covariances
    /// make them several times the size of the other variants.
    Odometry(Box<Odometry>),
    PoseStamped(PoseStamped),
    PoseWithCovarianceStamped(Box<PoseWithCovarianceStamped>),
    Tf(TfMessage),
}

impl Message {
    /// The types [`decode`] reads.
    pub const TYPES: [&str; 7] = [
        LASER_SCAN,
        IMAGE,
        COMPRESSED_IMAGE,
        ODOMETRY,
        POSE_STAMPED,
        POSE_WITH_COVARIANCE_STAMPED,
        TF_MESSAGE,
    ];

    pub fn is_known_type(type_name: &str) -> bool {
        Self::TYPES.contains(&normalize_type(type_name))
    }

    /// The message's header, for the types that have one.
    pub fn header(&self) -> Option<&Header> {
        match self {
            Message::LaserScan(m) => Some(&m.header),
            Message::Image(m) => Some(&m.header),
            Message::CompressedImage(m) => Some(&m.header),
            Message::Odometry(m) => Some(&m.header),
            Message::PoseStamped(m) => Some(&m.header),
            Message::PoseWithCovarianceStamped(m) => Some(&m.header),
            Message::Tf(_) => None,
        }
    }

    /// The pose of a pose-carrying message (odometry, pose stamped, with covariance).
    pub fn pose(&self) -> Option<(&Header, Pose)> {
        match self {
            Message::Odometry(m) => Some((&m.header, m.pose)),
            Message::PoseStamped(m) => Some((&m.header, m.pose)),
            Message::PoseWithCovarianceStamped(m) => Some((&m.header, m.pose)),
            _ => None,
        }
    }
}

/// `sensor_msgs/LaserScan` and `sensor_msgs/msg/LaserScan` name the same type (ROS 1-style
/// names appear in some tools' bags).
pub fn normalize_type(type_name: &str) -> &str {
    match type_name.split_once('/') {
        Some((pkg, rest)) if !rest.contains('/') => Message::TYPES
            .iter()
            .find(|t| t.strip_prefix(pkg).and_then(|r| r.strip_prefix("/msg/")) == Some(rest))
            .copied()
            .unwrap_or(type_name),
        _ => type_name,
    }
}

/// Decode a message of `type_name` from its CDR bytes; `None` for a type not listed in
/// [`Message::TYPES`].
pub fn decode(type_name: &str, data: &[u8]) -> Option<CdrResult<Message>> {
    let t = normalize_type(type_name);
    let decoder: fn(&mut CdrReader) -> CdrResult<Message> = match t {
        LASER_SCAN => |r| laser_scan(r).map(Message::LaserScan),
        IMAGE => |r| image(r).map(Message::Image),
        COMPRESSED_IMAGE => |r| compressed_image(r).map(Message::CompressedImage),
        ODOMETRY => |r| odometry(r).map(|o| Message::Odometry(Box::new(o))),
        POSE_STAMPED => |r| {
            Ok(Message::PoseStamped(PoseStamped {
                header: header(r)?,
                pose: pose(r)?,
            }))
        },
        POSE_WITH_COVARIANCE_STAMPED => |r| {
            Ok(Message::PoseWithCovarianceStamped(Box::new(
                PoseWithCovarianceStamped {
                    header: header(r)?,
                    pose: pose(r)?,
                    covariance: r.f64_array()?,
                },
            )))
        },
        TF_MESSAGE => |r| tf_message(r).map(Message::Tf),
        _ => return None,
    };
    Some(CdrReader::new(data).and_then(|mut r| decoder(&mut r)))
}

fn time(r: &mut CdrReader) -> CdrResult<Time> {
    Ok(Time {
        sec: r.i32()?,
        nanosec: r.u32()?,
    })
}

fn header(r: &mut CdrReader) -> CdrResult<Header> {
    Ok(Header {
        stamp: time(r)?,
        frame_id: r.string()?,
    })
}

fn pose(r: &mut CdrReader) -> CdrResult<Pose> {
    Ok(Pose {
        position: r.f64_array()?,
        orientation: r.f64_array()?,
    })
}

fn laser_scan(r: &mut CdrReader) -> CdrResult<LaserScan> {
    Ok(LaserScan {
        header: header(r)?,
        angle_min: r.f32()?,
        angle_max: r.f32()?,
        angle_increment: r.f32()?,
        time_increment: r.f32()?,
        scan_time: r.f32()?,
        range_min: r.f32()?,
        range_max: r.f32()?,
        ranges: r.f32_sequence()?,
        intensities: r.f32_sequence()?,
    })
}

fn image(r: &mut CdrReader) -> CdrResult<Image> {
    Ok(Image {
        header: header(r)?,
        height: r.u32()?,
        width: r.u32()?,
        encoding: r.string()?,
        is_bigendian: r.u8()?,
        step: r.u32()?,
        data: r.bytes()?.to_vec(),
    })
}

fn compressed_image(r: &mut CdrReader) -> CdrResult<CompressedImage> {
    Ok(CompressedImage {
        header: header(r)?,
        format: r.string()?,
        data: r.bytes()?.to_vec(),
    })
}

fn odometry(r: &mut CdrReader) -> CdrResult<Odometry> {
    Ok(Odometry {
        header: header(r)?,
        child_frame_id: r.string()?,
        pose: pose(r)?,
        pose_covariance: r.f64_array()?,
        linear: r.f64_array()?,
        angular: r.f64_array()?,
        twist_covariance: r.f64_array()?,
    })
}

fn tf_message(r: &mut CdrReader) -> CdrResult<TfMessage> {
    // Each TransformStamped is at least 8 (stamp) + 4 (frame) + 4 (child) + 56 bytes.
    let n = r.sequence_len(72)?;
    let transforms = (0..n)
        .map(|_| {
            Ok(TransformStamped {
                header: header(r)?,
                child_frame_id: r.string()?,
                translation: r.f64_array()?,
                rotation: r.f64_array()?,
            })
        })
        .collect::<CdrResult<_>>()?;
    Ok(TfMessage { transforms })
}

/// The heading of an orientation ([`vlgloc_core::geometry::quaternion_heading`]).
pub fn heading(q: &Quaternion) -> f64 {
    vlgloc_core::geometry::quaternion_heading(*q)
}

#[cfg(test)]
mod tests {
    use super::super::cdr::CdrWriter;
    use super::*;

    fn header_bytes(w: &mut CdrWriter, sec: i32, nsec: u32, frame: &str) {
        w.i32(sec).u32(nsec).string(frame);
    }

    #[test]
    fn a_laser_scan_by_hand_in_both_byte_orders() {
        for le in [true, false] {
            let mut w = CdrWriter::new(le);
            header_bytes(&mut w, 12, 500, "laser");
            for v in [-1.5f32, 1.5, 0.5, 0.0, 0.1, 0.2, 10.0] {
                w.f32(v);
            }
            w.u32(3).f32(1.0).f32(f32::INFINITY).f32(2.5);
            w.u32(0);
            let m = decode(LASER_SCAN, &w.finish()).unwrap().unwrap();
            let Message::LaserScan(s) = m else {
                panic!("{m:?}")
            };
            assert_eq!(
                s.header.stamp,
                Time {
                    sec: 12,
                    nanosec: 500
                }
            );
            assert_eq!(s.header.frame_id, "laser");
            assert_eq!(s.angle_min, -1.5);
            assert_eq!(s.range_max, 10.0);
            assert_eq!(s.ranges, vec![1.0, f32::INFINITY, 2.5]);
            assert!(s.intensities.is_empty());
        }
    }

    #[test]
    fn unknown_types_and_ros1_style_names() {
        assert!(decode("std_msgs/msg/String", &[0, 1, 0, 0]).is_none());
        assert_eq!(normalize_type("sensor_msgs/LaserScan"), LASER_SCAN);
        assert_eq!(normalize_type("nav_msgs/Odometry"), ODOMETRY);
        assert_eq!(normalize_type("foo/Bar"), "foo/Bar");
        assert!(Message::is_known_type("tf2_msgs/TFMessage"));
        assert!(!Message::is_known_type("std_msgs/msg/String"));
    }

    #[test]
    fn a_truncated_message_is_an_error_not_a_panic() {
        let mut w = CdrWriter::new(true);
        header_bytes(&mut w, 1, 2, "odom");
        w.string("base_link").f64(1.0);
        let data = w.finish();
        for cut in 0..data.len() {
            assert!(decode(ODOMETRY, &data[..cut]).unwrap().is_err());
        }
    }

    /// A PoseStamped as an XCDR2 writer whose nested types are appendable serialises it
    /// under the PLAIN_CDR2 encapsulation `00 07` of a final top-level type: a DHEADER (the
    /// byte count) before Header, Time, Pose, Point and Quaternion, 8-byte values aligned
    /// to 4.
    fn xcdr2_pose_stamped() -> Vec<u8> {
        let mut b = vec![0u8, 7, 0, 0];
        let u32s = |b: &mut Vec<u8>, v: &[u32]| {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        };
        // Header: DHEADER 20; Time: DHEADER 8, sec 1, nanosec 0; frame_id "map".
        u32s(&mut b, &[20, 8, 1, 0, 4]);
        b.extend_from_slice(b"map\0");
        // Pose: DHEADER 68; Point: DHEADER 24, x y z; Quaternion: DHEADER 32, x y z w.
        u32s(&mut b, &[68, 24]);
        for v in [1.0f64, 2.0, 3.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        u32s(&mut b, &[32]);
        for v in [0.0f64, 0.0, 0.0, 1.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    #[test]
    fn xcdr2_messages_are_refused_not_misread() {
        let data = xcdr2_pose_stamped();
        let e = decode(POSE_STAMPED, &data).unwrap().unwrap_err();
        assert!(
            e.detail.contains("XCDR2") && e.detail.contains("00 07"),
            "{e}"
        );
        // A TFMessage: XCDR2 puts a DHEADER before its sequence of structs.
        let mut tf = vec![0u8, 7, 0, 0];
        tf.extend_from_slice(&4u32.to_le_bytes());
        tf.extend_from_slice(&0u32.to_le_bytes());
        let e = decode(TF_MESSAGE, &tf).unwrap().unwrap_err();
        assert!(e.detail.contains("XCDR2"), "{e}");
    }

    #[test]
    fn heading_of_quaternions() {
        let yaw = 0.7f64;
        let q = [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()];
        assert!((heading(&q) - yaw).abs() < 1e-12);
        // Rolled upside down (180° about x) after the yaw: the x axis still points at yaw.
        let (s, c) = (yaw / 2.0).sin_cos();
        let q_roll_pi = [1.0, 0.0, 0.0, 0.0];
        let qy = [0.0, 0.0, s, c];
        let q = mul(qy, q_roll_pi);
        assert!((heading(&q) - yaw).abs() < 1e-12);
    }

    fn mul(a: Quaternion, b: Quaternion) -> Quaternion {
        let [ax, ay, az, aw] = a;
        let [bx, by, bz, bw] = b;
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    }
}
