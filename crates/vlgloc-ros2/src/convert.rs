//! ROS messages to and from vlgloc's types. Every conversion the node makes is here, so a
//! test can put a drive through the same ones and compare the node with `vlgloc track`.
//! Naming rule: `X_of(msg)` reads a vlgloc value out of a message, `X_msg(value)` writes
//! one.

use crate::msg::{
    ColorRgba, Header, LaserScan, Marker, MarkerArray, OccupancyGrid, Odometry, Point, Pose,
    PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Time,
};
use vlgloc_core::Pose2;
use vlgloc_core::answer::ros::{PoseWithCovarianceStamped as RosAnswer, RosTime};
use vlgloc_core::geometry::quaternion_heading;
use vlgloc_core::map::FootprintMap;
use vlgloc_core::map::OccupancyGrid as Grid;
use vlgloc_core::mcl::covariance::Covariance;
use vlgloc_core::observation::Scan;
use vlgloc_sim::dataset::rosbag::{import::to_scan, messages};

/// The yaw-only quaternion of heading `theta`.
pub fn yaw_quaternion(theta: f64) -> Quaternion {
    let (s, c) = (theta / 2.0).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

/// The planar pose of a ROS pose (its heading under any roll and pitch).
pub fn pose2_of(p: &Pose) -> Pose2 {
    let q = p.orientation;
    Pose2::new(
        p.position.x,
        p.position.y,
        quaternion_heading([q.x, q.y, q.z, q.w]),
    )
}

pub fn pose_msg(p: &Pose2) -> Pose {
    Pose {
        position: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: yaw_quaternion(p.theta),
    }
}

/// vlgloc's (x, y, θ) covariance in ROS's 6×6 layout (x, y, z, rot x, rot y, rot z): the
/// layout of the answer's `ros` field ([`vlgloc_core::answer::ros`]), which this reuses,
/// with z, roll and pitch zero.
pub fn covariance_msg(c: &Covariance) -> [[f64; 6]; 6] {
    let r = RosAnswer::from_pose2(Pose2::new(0.0, 0.0, 0.0), c.0, RosTime::ZERO);
    let mut m = [[0.0; 6]; 6];
    for (k, v) in r.pose.covariance.iter().enumerate() {
        m[k / 6][k % 6] = *v;
    }
    m
}

/// The (x, y, θ) block of a ROS 6×6 pose covariance.
pub fn covariance_of(m: &[[f64; 6]; 6]) -> Covariance {
    let mut r = RosAnswer::from_pose2(Pose2::new(0.0, 0.0, 0.0), [[0.0; 3]; 3], RosTime::ZERO);
    r.pose.covariance = m.iter().flatten().copied().collect();
    Covariance(r.to_pose2().1)
}

pub fn header(stamp: Time, frame_id: &str) -> Header {
    Header {
        stamp,
        frame_id: frame_id.to_string(),
    }
}

/// The estimate as `/vlgloc/pose` (or `/initialpose`) carries it.
pub fn pose_with_covariance_msg(
    stamp: Time,
    frame_id: &str,
    pose: &Pose2,
    covariance: &Covariance,
) -> PoseWithCovarianceStamped {
    PoseWithCovarianceStamped {
        header: header(stamp, frame_id),
        pose: PoseWithCovariance {
            pose: pose_msg(pose),
            covariance: covariance_msg(covariance),
        },
    }
}

/// The odometry pose of an Odometry message (any odometry frame: only increments count).
pub fn odometry_of(m: &Odometry) -> Pose2 {
    pose2_of(&m.pose.pose)
}

/// The scan of a LaserScan, mounted at `mount` on the robot: the conversion `vlgloc import
/// rosbag` makes (each float32 as its shortest decimal; non-finite ranges no return).
pub fn scan_of(m: &LaserScan, mount: Option<[f64; 3]>) -> Scan {
    let bag = messages::LaserScan {
        header: messages::Header::default(),
        angle_min: m.angle_min,
        angle_max: m.angle_max,
        angle_increment: m.angle_increment,
        time_increment: m.time_increment,
        scan_time: m.scan_time,
        range_min: m.range_min,
        range_max: m.range_max,
        ranges: m.ranges.clone(),
        intensities: vec![],
    };
    to_scan(&bag, mount, false)
}

/// A scan as a LaserScan in `frame_id` (no return as +∞, as REP 117 says).
pub fn laser_scan_msg(s: &Scan, stamp: Time, frame_id: &str) -> LaserScan {
    let n = s.ranges.len();
    LaserScan {
        header: header(stamp, frame_id),
        angle_min: s.angle_min as f32,
        angle_max: (s.angle_min + s.angle_increment * n.saturating_sub(1) as f64) as f32,
        angle_increment: s.angle_increment as f32,
        time_increment: 0.0,
        scan_time: 0.0,
        range_min: s.range_min as f32,
        range_max: s.range_max as f32,
        ranges: s
            .ranges
            .iter()
            .map(|r| r.map_or(f32::INFINITY, |r| r as f32))
            .collect(),
        intensities: vec![],
    }
}

/// An Odometry message at `pose` in `odom`, the robot frame `base_link`.
pub fn odometry_msg(pose: &Pose2, stamp: Time) -> Odometry {
    Odometry {
        header: header(stamp, "odom"),
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance {
            pose: pose_msg(pose),
            covariance: [[0.0; 6]; 6],
        },
        twist: Default::default(),
    }
}

/// The map's occupancy grid as `/map` carries it: vlgloc keeps the rows from the bottom up,
/// as ROS does, and the same −1 / 0–100 values.
pub fn occupancy_grid_msg(g: &Grid, stamp: Time) -> OccupancyGrid {
    OccupancyGrid {
        header: header(stamp, "map"),
        info: crate::msg::MapMetaData {
            map_load_time: stamp,
            resolution: g.resolution_m as f32,
            width: g.width as u32,
            height: g.height as u32,
            origin: pose_msg(&Pose2::new(g.origin[0], g.origin[1], g.origin[2])),
        },
        data: g.cells.clone(),
    }
}

const LINE_STRIP: i32 = 4;
const TEXT_VIEW_FACING: i32 = 9;

/// A label's colour: stable across runs, distinct between labels.
fn label_colour(label: &str) -> ColorRgba {
    let h = label
        .bytes()
        .fold(2166136261u32, |h, b| (h ^ b as u32).wrapping_mul(16777619));
    let channel = |k: u32| 0.35 + 0.6 * ((h >> k) & 0xff) as f32 / 255.0;
    ColorRgba {
        r: channel(0),
        g: channel(8),
        b: channel(16),
        a: 1.0,
    }
}

/// The labeled footprints as RViz and Foxglove draw them: each ring a closed line strip in
/// its label's colour (namespace `footprints`), each footprint's label as text at its first
/// ring's centre (namespace `labels`); ids are the footprints' indices.
pub fn footprint_markers(footprints: &FootprintMap, stamp: Time, frame_id: &str) -> MarkerArray {
    let mut markers = vec![];
    for (i, f) in footprints.footprints.iter().enumerate() {
        let colour = label_colour(&f.label);
        for (k, poly) in f.polygons.iter().enumerate() {
            let mut points: Vec<Point> = poly
                .exterior
                .iter()
                .map(|p| Point {
                    x: p[0],
                    y: p[1],
                    z: 0.0,
                })
                .collect();
            if let Some(&first) = points.first() {
                points.push(first);
            }
            markers.push(Marker {
                header: header(stamp, frame_id),
                ns: "footprints".into(),
                id: (i * 16 + k.min(15)) as i32,
                marker_type: LINE_STRIP,
                pose: pose_msg(&Pose2::new(0.0, 0.0, 0.0)),
                scale: Point {
                    x: 0.04,
                    y: 0.0,
                    z: 0.0,
                },
                color: colour,
                points,
                ..Default::default()
            });
        }
        let Some(ring) = f
            .polygons
            .first()
            .map(|p| &p.exterior)
            .filter(|r| !r.is_empty())
        else {
            continue;
        };
        let n = ring.len() as f64;
        let (cx, cy) = ring
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
        markers.push(Marker {
            header: header(stamp, frame_id),
            ns: "labels".into(),
            id: i as i32,
            marker_type: TEXT_VIEW_FACING,
            pose: pose_msg(&Pose2::new(cx, cy, 0.0)),
            scale: Point {
                x: 0.0,
                y: 0.0,
                z: 0.3,
            },
            color: colour,
            text: f.label.clone(),
            ..Default::default()
        });
    }
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_covariance_goes_to_ros_and_back_unchanged() {
        let c = Covariance([[0.1, 0.02, 0.003], [0.02, 0.2, 0.004], [0.003, 0.004, 0.05]]);
        let m = covariance_msg(&c);
        assert_eq!(m[0][5], 0.003);
        assert_eq!(m[5][5], 0.05);
        assert_eq!(covariance_of(&m), c);
    }

    #[test]
    fn a_stamp_keeps_its_nanoseconds() {
        let t = Time::from_seconds(12.3456789);
        assert_eq!(
            t,
            Time {
                sec: 12,
                nanosec: 345_678_900
            }
        );
        assert!((t.seconds() - 12.3456789).abs() < 1e-9);
    }

    #[test]
    fn a_scan_goes_out_and_comes_back_as_the_bag_import_reads_it() {
        let s = Scan {
            angle_min: -1.5,
            angle_increment: 0.25,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![Some(1.25), None, Some(0.1f32 as f64)],
            pose: None,
        };
        let back = scan_of(&laser_scan_msg(&s, Time::default(), "laser"), None);
        assert_eq!(back.ranges, vec![Some(1.25), None, Some(0.1)]);
        assert_eq!(back.angle_min, -1.5);
        let p = Pose2::new(1.0, -2.0, 3.0);
        let q = pose2_of(&pose_msg(&p));
        assert!((q.theta - 3.0).abs() < 1e-12 && q.x == 1.0 && q.y == -2.0);
    }
}
