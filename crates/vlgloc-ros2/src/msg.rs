//! The ROS 2 messages the node speaks, as serde structs whose field order is the wire
//! layout (CDR, as `rmw` encodes them): each is the `.msg` definition of ROS 2 Humble and
//! later, field for field. Naming rule: a struct is named as its ROS type without the
//! package (`LaserScan` is `sensor_msgs/msg/LaserScan`), and [`RosType`] gives the package.
//!
//! Fixed-size arrays longer than serde's 32 (`float64[36]` of a covariance) are written as
//! nested arrays of the same element count, which CDR lays out identically (no length).

use serde::{Deserialize, Serialize};

/// The ROS package and type name of a message (`MessageTypeName::new(PACKAGE, NAME)`).
pub trait RosType {
    const PACKAGE: &'static str;
    const NAME: &'static str;
}

macro_rules! ros_type {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl RosType for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Seconds (the tracker's clock).
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// The stamp of `t` seconds (rounded to the nanosecond; negative times clamp to 0).
    pub fn from_seconds(t: f64) -> Time {
        let ns = (t.max(0.0) * 1e9).round() as i64;
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `std_msgs/String`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}
ros_type!(StringMsg, "std_msgs", "String");

/// `std_msgs/Empty` (its IDL holds one placeholder byte).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Empty {
    pub structure_needs_at_least_one_member: u8,
}
ros_type!(Empty, "std_msgs", "Empty");

/// A ROS service type (`ServiceTypeName::new(PACKAGE, NAME)`: DDS types
/// `pkg::srv::dds_::Name_Request_` and `pkg::srv::dds_::Name_Response_`).
pub trait RosService {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    type Request: ros2_client::Message + Clone + Default + 'static;
    type Response: ros2_client::Message + Clone + Default + 'static;
}

/// `std_srvs/srv/Empty`'s request (its IDL holds one placeholder byte, as `std_msgs/Empty`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EmptyRequest {
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for EmptyRequest {}

/// `std_srvs/srv/Empty`'s response.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EmptyResponse {
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for EmptyResponse {}

/// `std_srvs/srv/Empty` (AMCL's `reinitialize_global_localization`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EmptyService;

impl RosService for EmptyService {
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "Empty";
    type Request = EmptyRequest;
    type Response = EmptyResponse;
}

/// `geometry_msgs/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/Vector3`.
pub type Vector3 = Point;

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/PoseWithCovariance`: the covariance row-major over (x, y, z, rot x, rot y,
/// rot z).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: [[f64; 6]; 6],
}

/// `geometry_msgs/PoseWithCovarianceStamped` (`/initialpose`, `/vlgloc/pose`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    pub header: Header,
    pub pose: PoseWithCovariance,
}
ros_type!(
    PoseWithCovarianceStamped,
    "geometry_msgs",
    "PoseWithCovarianceStamped"
);

/// `geometry_msgs/PoseArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseArray {
    pub header: Header,
    pub poses: Vec<Pose>,
}
ros_type!(PoseArray, "geometry_msgs", "PoseArray");

/// `geometry_msgs/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: [[f64; 6]; 6],
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage` (`/tf`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}
ros_type!(TfMessage, "tf2_msgs", "TFMessage");

/// `nav_msgs/Odometry`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}
ros_type!(Odometry, "nav_msgs", "Odometry");

/// `nav_msgs/MapMetaData`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MapMetaData {
    pub map_load_time: Time,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin: Pose,
}

/// `nav_msgs/OccupancyGrid` (`/map`): row-major from the origin, −1 unknown, 0–100.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    pub header: Header,
    pub info: MapMetaData,
    pub data: Vec<i8>,
}
ros_type!(OccupancyGrid, "nav_msgs", "OccupancyGrid");

/// `sensor_msgs/LaserScan`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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
ros_type!(LaserScan, "sensor_msgs", "LaserScan");

/// `diagnostic_msgs/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus`: `level` 0 OK, 1 WARN, 2 ERROR, 3 STALE.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

/// `diagnostic_msgs/DiagnosticArray` (`/diagnostics`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_type!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

/// `sensor_msgs/CompressedImage` (`format` e.g. `jpeg`, `png`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}
ros_type!(CompressedImage, "sensor_msgs", "CompressedImage");

/// `sensor_msgs/Image`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Vec<u8>,
}
ros_type!(Image, "sensor_msgs", "Image");

/// `builtin_interfaces/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

/// `std_msgs/ColorRGBA`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

/// `visualization_msgs/UVCoordinate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    pub u: f32,
    pub v: f32,
}

/// `visualization_msgs/MeshFile`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    pub filename: String,
    pub data: Vec<u8>,
}

/// `visualization_msgs/Marker` as ROS 2 Iron and later define it (Jazzy, the distribution
/// `ros2-client` is built for). Humble's lacks the texture and mesh-file fields:
/// [`humble::Marker`]. Both have the same DDS type name, so which one a subscriber reads is
/// the distribution it runs (`--ros-distro`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    /// 4 LINE_STRIP, 9 TEXT_VIEW_FACING, …
    pub marker_type: i32,
    /// 0 ADD, 2 DELETE, 3 DELETEALL.
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRgba,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRgba>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UvCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

/// `visualization_msgs/MarkerArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}
ros_type!(MarkerArray, "visualization_msgs", "MarkerArray");

/// The messages whose layout in ROS 2 Humble (and Foxy, Galactic) differs from Iron's and
/// later's, under the same ROS (and DDS) type names.
pub mod humble {
    use super::{ColorRgba, Duration, Header, Point, Pose, RosType, Vector3};
    use serde::{Deserialize, Serialize};

    /// `visualization_msgs/Marker` as Humble defines it: Jazzy's [`super::Marker`] without
    /// `texture_resource`, `texture` and `uv_coordinates` (after `colors`) and `mesh_file`
    /// (after `mesh_resource`).
    #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
    pub struct Marker {
        pub header: Header,
        pub ns: String,
        pub id: i32,
        /// 4 LINE_STRIP, 9 TEXT_VIEW_FACING, …
        pub marker_type: i32,
        /// 0 ADD, 2 DELETE, 3 DELETEALL.
        pub action: i32,
        pub pose: Pose,
        pub scale: Vector3,
        pub color: ColorRgba,
        pub lifetime: Duration,
        pub frame_locked: bool,
        pub points: Vec<Point>,
        pub colors: Vec<ColorRgba>,
        pub text: String,
        pub mesh_resource: String,
        pub mesh_use_embedded_materials: bool,
    }

    /// Jazzy's marker in Humble's layout: the fields Humble has, the others dropped.
    impl From<super::Marker> for Marker {
        fn from(m: super::Marker) -> Marker {
            Marker {
                header: m.header,
                ns: m.ns,
                id: m.id,
                marker_type: m.marker_type,
                action: m.action,
                pose: m.pose,
                scale: m.scale,
                color: m.color,
                lifetime: m.lifetime,
                frame_locked: m.frame_locked,
                points: m.points,
                colors: m.colors,
                text: m.text,
                mesh_resource: m.mesh_resource,
                mesh_use_embedded_materials: m.mesh_use_embedded_materials,
            }
        }
    }

    /// `visualization_msgs/MarkerArray` of Humble's markers.
    #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
    pub struct MarkerArray {
        pub markers: Vec<Marker>,
    }
    ros_type!(MarkerArray, "visualization_msgs", "MarkerArray");

    impl From<super::MarkerArray> for MarkerArray {
        fn from(a: super::MarkerArray) -> MarkerArray {
            MarkerArray {
                markers: a.markers.into_iter().map(Marker::from).collect(),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustdds::no_key::SerializerAdapter;

    /// The CDR a DDS writer of `rmw` puts on the wire (little endian, no encapsulation
    /// header), by the serializer the node's publishers use.
    fn cdr<T: Serialize>(v: &T) -> Vec<u8> {
        rustdds::CDRSerializerAdapter::<T>::to_bytes(v)
            .unwrap()
            .to_vec()
    }

    /// CDR written by hand (XCDR1, as ROS 2 writes it): each primitive aligned to its size
    /// from the start of the payload, a string as its length with the NUL, its bytes and
    /// the NUL, a sequence as its length and its elements.
    #[derive(Default)]
    struct Cdr(Vec<u8>);

    impl Cdr {
        fn align(&mut self, n: usize) {
            while !self.0.len().is_multiple_of(n) {
                self.0.push(0);
            }
        }
        fn u8(&mut self, v: u8) {
            self.0.push(v);
        }
        fn u32(&mut self, v: u32) {
            self.align(4);
            self.0.extend(v.to_le_bytes());
        }
        fn i32(&mut self, v: i32) {
            self.align(4);
            self.0.extend(v.to_le_bytes());
        }
        fn f32(&mut self, v: f32) {
            self.align(4);
            self.0.extend(v.to_le_bytes());
        }
        fn f64(&mut self, v: f64) {
            self.align(8);
            self.0.extend(v.to_le_bytes());
        }
        fn string(&mut self, s: &str) {
            self.u32(s.len() as u32 + 1);
            self.0.extend(s.as_bytes());
            self.0.push(0);
        }
        fn header(&mut self, sec: i32, nanosec: u32, frame_id: &str) {
            self.i32(sec);
            self.u32(nanosec);
            self.string(frame_id);
        }
        fn f64s(&mut self, v: &[f64]) {
            for x in v {
                self.f64(*x);
            }
        }
        fn rgba(&mut self, c: [f32; 4]) {
            for x in c {
                self.f32(x);
            }
        }
    }

    /// A small marker: a two-point line strip with one colour per point.
    fn marker() -> Marker {
        let colour = ColorRgba {
            r: 0.5,
            g: 0.25,
            b: 1.0,
            a: 1.0,
        };
        Marker {
            header: Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: "map".into(),
            },
            ns: "labels".into(),
            id: 3,
            marker_type: 4,
            action: 0,
            pose: Pose {
                position: Point {
                    x: 1.0,
                    y: 2.0,
                    z: 0.0,
                },
                orientation: Quaternion::default(),
            },
            scale: Point {
                x: 0.04,
                y: 0.0,
                z: 0.0,
            },
            color: colour,
            lifetime: Duration { sec: 0, nanosec: 0 },
            frame_locked: true,
            points: vec![
                Point {
                    x: 0.5,
                    y: -1.0,
                    z: 0.0,
                },
                Point {
                    x: 3.0,
                    y: 4.0,
                    z: 0.0,
                },
            ],
            colors: vec![colour, colour],
            text: "drink".into(),
            mesh_resource: "".into(),
            mesh_use_embedded_materials: false,
            ..Default::default()
        }
    }

    /// The marker's CDR field by field in the `.msg`'s order: Humble's
    /// (visualization_msgs 4.2, ROS 2 Humble), or with the fields Iron added (Jazzy's).
    fn marker_by_hand(w: &mut Cdr, jazzy: bool) {
        w.header(7, 9, "map");
        w.string("labels");
        w.i32(3); // id
        w.i32(4); // type
        w.i32(0); // action
        w.f64s(&[1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0]); // pose
        w.f64s(&[0.04, 0.0, 0.0]); // scale
        let colour = [0.5, 0.25, 1.0, 1.0];
        w.rgba(colour);
        w.i32(0); // lifetime
        w.u32(0);
        w.u8(1); // frame_locked
        w.u32(2); // points
        w.f64s(&[0.5, -1.0, 0.0, 3.0, 4.0, 0.0]);
        w.u32(2); // colors
        w.rgba(colour);
        w.rgba(colour);
        if jazzy {
            w.string(""); // texture_resource
            w.header(0, 0, ""); // texture: sensor_msgs/CompressedImage
            w.string(""); // texture.format
            w.u32(0); // texture.data
            w.u32(0); // uv_coordinates
        }
        w.string("drink"); // text
        w.string(""); // mesh_resource
        if jazzy {
            w.string(""); // mesh_file.filename
            w.u32(0); // mesh_file.data
        }
        w.u8(0); // mesh_use_embedded_materials
    }

    fn by_hand(write: impl FnOnce(&mut Cdr)) -> Vec<u8> {
        let mut w = Cdr::default();
        write(&mut w);
        w.0
    }

    #[test]
    fn a_humble_marker_is_the_bytes_humble_writes_and_jazzys_has_irons_fields() {
        let jazzy = marker();
        let humble = humble::Marker::from(jazzy.clone());
        assert_eq!(cdr(&humble), by_hand(|w| marker_by_hand(w, false)));
        assert_eq!(cdr(&jazzy), by_hand(|w| marker_by_hand(w, true)));
        assert!(cdr(&humble).len() < cdr(&jazzy).len());
        // The array: its length, then the markers (aligned from the array's start).
        let array = humble::MarkerArray::from(MarkerArray {
            markers: vec![jazzy.clone(), jazzy],
        });
        let want = by_hand(|w| {
            w.u32(2);
            marker_by_hand(w, false);
            marker_by_hand(w, false);
        });
        assert_eq!(cdr(&array), want);
        // Under the same type name.
        assert_eq!(
            (humble::MarkerArray::PACKAGE, humble::MarkerArray::NAME),
            (MarkerArray::PACKAGE, MarkerArray::NAME)
        );
    }

    #[test]
    fn the_empty_service_is_std_srvs_empty() {
        assert_eq!(cdr(&EmptyRequest::default()), vec![0]);
        assert_eq!(cdr(&EmptyResponse::default()), vec![0]);
        assert_eq!(
            (EmptyService::PACKAGE, EmptyService::NAME),
            ("std_srvs", "Empty")
        );
    }
}
