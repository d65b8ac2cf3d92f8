//! Bags the import refuses with an error naming what is wrong, instead of a panic, a wrong
//! value or a hang: a topic with channels of two types, a channel id defined twice
//! differently, XCDR2 messages; and scans of two clocks, which import at once.

#![cfg(feature = "bags")]

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::time::Duration;
use vlgloc_sim::dataset::rosbag::cdr::CdrWriter;
use vlgloc_sim::dataset::rosbag::{Bag, RosbagParams, import};

#[global_allocator]
static ALLOC: Tracking = Tracking;

/// A LaserScan of three ranges stamped `sec`, `nanosec`, as classic CDR.
fn scan_cdr(sec: i32, nanosec: u32) -> Vec<u8> {
    let mut w = CdrWriter::new(true);
    w.i32(sec).u32(nanosec).string("laser");
    for v in [-1.0f32, 1.0, 1.0, 0.0, 0.1, 0.1, 10.0] {
        w.f32(v);
    }
    w.u32(3).f32(2.5).f32(2.5).f32(2.5).u32(0);
    w.finish()
}

/// A CompressedImage (a JPEG's first bytes) stamped `sec`, `nanosec`.
fn image_cdr(sec: i32, nanosec: u32) -> Vec<u8> {
    let mut w = CdrWriter::new(true);
    w.i32(sec).u32(nanosec).string("cam").string("jpeg");
    w.bytes(&[0xff, 0xd8, 0xff, 0xd9]);
    w.finish()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Open and import `path` (scan topic `/scan`, `cameras` image topics), on a thread of its
/// own within 20 s: the error's text, or the frame count.
fn import_within(
    path: PathBuf,
    cameras: Vec<String>,
    period_s: f64,
) -> std::result::Result<usize, String> {
    let (r, _) = bounded(Duration::from_secs(20), move || {
        let out = path.parent().unwrap().join("ds");
        let p = RosbagParams {
            scan_topic: Some("/scan".into()),
            image_topics: cameras,
            period_s,
            ..Default::default()
        };
        Bag::open(&path)
            .and_then(|bag| import(&bag, &out, &p, &|_, _| {}))
            .map(|s| s.frames)
            .map_err(|e| e.to_string())
    });
    r
}

#[test]
fn a_topic_with_channels_of_two_types_is_refused() {
    // /cam/front carries CompressedImage on channel 2 and std_msgs/String on channel 3. Read
    // as a header, the string (9 bytes: "hell", then an empty string's length and NUL) is
    // stamped 10.819043176 s (its length with the NUL, then "hell"), as the scan is: it is
    // the image the frame picks for the front camera.
    let (sec, nanosec) = (10, u32::from_le_bytes(*b"hell"));
    let mut records = vec![
        schema_record(1, "sensor_msgs/msg/LaserScan"),
        schema_record(2, "sensor_msgs/msg/CompressedImage"),
        schema_record(3, "std_msgs/msg/String"),
        channel_record(1, 1, "/scan"),
        channel_record(2, 2, "/cam/front"),
        channel_record(3, 3, "/cam/front"),
        channel_record(4, 2, "/cam/left"),
        channel_record(5, 2, "/cam/right"),
    ];
    records.push(message_record(2, 1, &image_cdr(1, 0)));
    for ch in [4, 5] {
        records.push(message_record(ch, 1, &image_cdr(sec, nanosec)));
    }
    let mut text = vec![0, 1, 0, 0, 10, 0, 0, 0];
    text.extend_from_slice(b"hell\x01\0\0\0\0\0");
    records.push(message_record(3, 1, &text));
    records.push(message_record(1, 1, &scan_cdr(sec, nanosec)));
    let tmp = tempfile::tempdir().unwrap();
    let path = write(tmp.path(), "two-types.mcap", &mcap_file(&records));
    let cams = ["front", "left", "right"]
        .map(|c| format!("/cam/{c}"))
        .to_vec();
    let e = import_within(path, cams, 1.0).unwrap_err();
    assert!(
        e.contains("/cam/front")
            && e.contains("sensor_msgs/msg/CompressedImage")
            && e.contains("std_msgs/msg/String"),
        "{e}"
    );
}

#[test]
fn a_sqlite_topic_with_two_types_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("two-types.db3");
    {
        let db = rusqlite::Connection::open(&path).unwrap();
        db.execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
             INSERT INTO topics VALUES (1, '/scan', 'sensor_msgs/msg/LaserScan', 'cdr', ''), (2, '/scan', 'nav_msgs/msg/Odometry', 'cdr', '');",
        )
        .unwrap();
        db.execute(
            "INSERT INTO messages(topic_id, timestamp, data) VALUES (1, 1, ?1), (2, 2, ?1)",
            [scan_cdr(1, 0)],
        )
        .unwrap();
    }
    let e = import_within(path, vec![], 1.0).unwrap_err();
    assert!(
        e.contains("/scan")
            && e.contains("sensor_msgs/msg/LaserScan")
            && e.contains("nav_msgs/msg/Odometry"),
        "{e}"
    );
}

#[test]
fn a_channel_defined_twice_differently_is_refused() {
    // Channel 1 is /scan, then again (in a chunk) /scan2: its messages would change topic.
    let inner = [
        channel_record(1, 1, "/scan2"),
        message_record(1, 2, &scan_cdr(2, 0)),
    ]
    .concat();
    let records = vec![
        schema_record(1, "sensor_msgs/msg/LaserScan"),
        channel_record(1, 1, "/scan"),
        message_record(1, 1, &scan_cdr(1, 0)),
        chunk_record("zstd", inner.len() as u64, &compress("zstd", &inner)),
    ];
    let tmp = tempfile::tempdir().unwrap();
    let path = write(tmp.path(), "twice.mcap", &mcap_file(&records));
    let e = import_within(path, vec![], 1.0).unwrap_err();
    assert!(
        e.contains("channel 1") && e.contains("/scan2") && e.contains("twice.mcap"),
        "{e}"
    );
}

#[test]
fn an_xcdr2_topic_refuses_the_import() {
    // The scans as PLAIN_CDR2 little-endian (00 07): classic CDR's bytes under another id.
    let mut records = vec![
        schema_record(1, "sensor_msgs/msg/LaserScan"),
        channel_record(1, 1, "/scan"),
    ];
    for k in 0..3 {
        let mut data = scan_cdr(k, 0);
        data[1] = 7;
        records.push(message_record(1, k as u64, &data));
    }
    let tmp = tempfile::tempdir().unwrap();
    let path = write(tmp.path(), "xcdr2.mcap", &mcap_file(&records));
    let e = import_within(path, vec![], 0.0).unwrap_err();
    assert!(
        e.contains("/scan") && e.contains("XCDR2") && e.contains("00 07"),
        "{e}"
    );
}

#[test]
fn scans_of_two_clocks_import_at_once() {
    // One scan at the start of the i32 seconds, one at their end, a frame every millisecond:
    // 4 × 10¹² ticks between them, two frames.
    let records = vec![
        schema_record(1, "sensor_msgs/msg/LaserScan"),
        channel_record(1, 1, "/scan"),
        message_record(1, 1, &scan_cdr(i32::MIN, 0)),
        message_record(1, 2, &scan_cdr(i32::MAX, 999_999_999)),
    ];
    let tmp = tempfile::tempdir().unwrap();
    let path = write(tmp.path(), "clocks.mcap", &mcap_file(&records));
    assert_eq!(import_within(path, vec![], 0.001), Ok(2));
}
