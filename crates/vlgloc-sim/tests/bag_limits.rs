//! Lengths read from an MCAP file are bounded before anything is allocated: crafted zstd,
//! lz4 and uncompressed chunks whose header or inner records claim huge sizes, a summary
//! record claiming 2⁶⁴ bytes, a channel whose topic claims 4 GiB. Each is skipped as damage
//! (or, for the summary, read as no summary), the rest of the file is read, and no single
//! allocation exceeds a few times the file's size.

#![cfg(feature = "bags")]

mod common;

use common::*;
use std::path::Path;
use std::time::Duration;
use vlgloc_sim::dataset::rosbag::Bag;
use vlgloc_sim::dataset::rosbag::cdr::CdrWriter;

#[global_allocator]
static ALLOC: Tracking = Tracking;

const TB: u64 = 1 << 40;

/// A LaserScan of one range, stamped `sec`.
fn scan_cdr(sec: i32) -> Vec<u8> {
    let mut w = CdrWriter::new(true);
    w.i32(sec).u32(0).string("laser");
    for v in [-1.0f32, 1.0, 1.0, 0.0, 0.1, 0.1, 10.0] {
        w.f32(v);
    }
    w.u32(1).f32(2.5).u32(0);
    w.finish()
}

/// A message record whose length field claims `claimed` bytes, followed by a few bytes.
fn lying_message(claimed: u64) -> Vec<u8> {
    let mut r = message_record(1, 5, &scan_cdr(5));
    r[1..9].copy_from_slice(&claimed.to_le_bytes());
    r
}

/// The schema and channel of `/scan`, then `chunks`, then a good top-level scan message.
fn file_with(chunks: Vec<Vec<u8>>) -> Vec<u8> {
    let mut records = vec![
        schema_record(1, "sensor_msgs/msg/LaserScan"),
        channel_record(1, 1, "/scan"),
    ];
    records.extend(chunks);
    records.push(message_record(1, 9, &scan_cdr(9)));
    mcap_file(&records)
}

/// Open and read the file; (the damage reported, the log times read, the largest
/// allocation), within 20 s.
fn read(bytes: Vec<u8>) -> (Vec<String>, Vec<u64>, usize, usize) {
    let len = bytes.len();
    let (r, largest) = bounded(Duration::from_secs(20), move || {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("crafted.mcap");
        std::fs::write(&path, &bytes).unwrap();
        read_path(&path)
    });
    (r.0, r.1, largest, len)
}

fn read_path(path: &Path) -> (Vec<String>, Vec<u64>) {
    let bag = Bag::open(path).unwrap();
    let mut times = vec![];
    let report = bag
        .read(&|_| true, &mut |m| {
            times.push(m.log_time_ns);
            Ok(())
        })
        .unwrap();
    (report.damage, times)
}

/// Nothing allocated beyond a few times the file and the reader's 1 MiB buffer.
fn assert_small(largest: usize, file_len: usize) {
    assert!(
        largest <= 4 * file_len + (2 << 20),
        "an allocation of {largest} bytes for a file of {file_len}"
    );
}

#[test]
fn a_compressed_chunk_whose_record_claims_a_terabyte_is_skipped() {
    for codec in ["zstd", "lz4", ""] {
        let inner = lying_message(TB);
        let chunk = chunk_record(codec, inner.len() as u64, &compress(codec, &inner));
        let (damage, times, largest, len) = read(file_with(vec![chunk]));
        assert_eq!(damage.len(), 1, "{codec}: {damage:?}");
        assert!(
            damage[0].contains("damaged chunk") && damage[0].contains(&TB.to_string()),
            "{codec}: {damage:?}"
        );
        assert_eq!(times, [9], "{codec}: the message after the chunk is read");
        assert_small(largest, len);
    }
}

#[test]
fn a_chunk_record_claiming_2_pow_64_bytes_is_skipped() {
    for codec in ["zstd", "lz4", ""] {
        let inner = lying_message(u64::MAX);
        let chunk = chunk_record(codec, inner.len() as u64, &compress(codec, &inner));
        let (damage, times, largest, len) = read(file_with(vec![chunk]));
        assert_eq!(damage.len(), 1, "{codec}: {damage:?}");
        assert!(damage[0].contains("damaged chunk"), "{codec}: {damage:?}");
        assert_eq!(times, [9], "{codec}");
        assert_small(largest, len);
    }
}

#[test]
fn a_chunk_claiming_a_terabyte_uncompressed_is_skipped() {
    for codec in ["zstd", "lz4", ""] {
        let inner = message_record(1, 5, &scan_cdr(5));
        let chunk = chunk_record(codec, TB, &compress(codec, &inner));
        let (damage, times, largest, len) = read(file_with(vec![chunk]));
        assert_eq!(damage.len(), 1, "{codec}: {damage:?}");
        assert!(
            damage[0].contains("damaged chunk") && damage[0].contains(&TB.to_string()),
            "{codec}: {damage:?}"
        );
        assert_eq!(times, [9], "{codec}");
        assert_small(largest, len);
    }
}

#[test]
fn a_chunk_holding_more_than_it_declares_is_skipped() {
    // Two messages, the header declaring room for one: the extra data is not read.
    for codec in ["zstd", "lz4"] {
        let one = message_record(1, 5, &scan_cdr(5));
        let mut inner = one.clone();
        inner.extend(message_record(1, 6, &scan_cdr(6)));
        let chunk = chunk_record(codec, one.len() as u64 - 3, &compress(codec, &inner));
        let (damage, times, largest, len) = read(file_with(vec![chunk]));
        assert_eq!(damage.len(), 1, "{codec}: {damage:?}");
        assert_eq!(times, [9], "{codec}");
        assert_small(largest, len);
    }
}

#[test]
fn a_summary_record_claiming_2_pow_64_bytes_is_no_summary() {
    // Data section: schema, channel, one message; summary: one record claiming u64::MAX.
    let mut f = MAGIC.to_vec();
    f.extend(header_record());
    f.extend(schema_record(1, "sensor_msgs/msg/LaserScan"));
    f.extend(channel_record(1, 1, "/scan"));
    f.extend(message_record(1, 9, &scan_cdr(9)));
    f.extend(record(0x0F, &0u32.to_le_bytes()));
    let summary_start = f.len() as u64;
    let mut lying = schema_record(1, "sensor_msgs/msg/LaserScan");
    lying[1..9].copy_from_slice(&u64::MAX.to_le_bytes());
    f.extend(lying);
    let mut footer = summary_start.to_le_bytes().to_vec();
    footer.extend_from_slice(&0u64.to_le_bytes());
    footer.extend_from_slice(&0u32.to_le_bytes());
    f.extend(record(0x02, &footer));
    f.extend_from_slice(MAGIC);
    let (damage, times, largest, len) = read(f);
    assert!(damage.is_empty(), "{damage:?}");
    assert_eq!(times, [9]);
    assert_small(largest, len);
}

#[test]
fn a_channel_whose_topic_claims_4_gib_is_skipped() {
    let mut ch = channel_record(2, 1, "/other");
    // The topic's length field: after the opcode, the length and two u16 ids.
    ch[13..17].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    let (damage, times, largest, len) = read(file_with(vec![ch]));
    assert_eq!(damage.len(), 1, "{damage:?}");
    assert!(damage[0].contains("opcode 0x04"), "{damage:?}");
    assert_eq!(times, [9]);
    assert_small(largest, len);
}

#[test]
fn the_cap_is_the_callers() {
    // A 2,000-byte scan message, top-level and in a zstd chunk, under a 1,000-byte cap.
    let mut big = CdrWriter::new(true);
    big.i32(7).u32(0).string("laser");
    for v in [-1.0f32, 1.0, 0.005, 0.0, 0.1, 0.1, 10.0] {
        big.f32(v);
    }
    big.u32(480);
    for _ in 0..480 {
        big.f32(1.0);
    }
    big.u32(0);
    let big = message_record(1, 7, &big.finish());
    assert!(big.len() > 1000);
    let chunk = chunk_record("zstd", big.len() as u64, &compress("zstd", &big));
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("big.mcap");
    std::fs::write(&path, file_with(vec![big, chunk])).unwrap();
    let bag = Bag::open_within(&path, 1000).unwrap();
    let mut times = vec![];
    let report = bag
        .read(&|_| true, &mut |m| {
            times.push(m.log_time_ns);
            Ok(())
        })
        .unwrap();
    assert_eq!(times, [9]);
    assert_eq!(report.damage.len(), 2, "{:?}", report.damage);
    assert!(
        report.damage[0].contains("more than the 1000 bytes")
            && report.damage[0].contains("--max-import-bytes"),
        "{:?}",
        report.damage
    );
    assert!(
        report.damage[1].contains("damaged chunk") && report.damage[1].contains("1000 bytes"),
        "{:?}",
        report.damage
    );
    assert!(report.lost_uncounted);
    // The default cap reads both.
    let (_, times) = read_path(&path);
    assert_eq!(times, [7, 7, 9]);
}

#[test]
fn a_sqlite_message_over_the_cap_is_skipped_and_counted() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("big.db3");
    {
        let db = rusqlite::Connection::open(&path).unwrap();
        db.execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
             INSERT INTO topics VALUES (1, '/scan', 'sensor_msgs/msg/LaserScan', 'cdr', '');",
        )
        .unwrap();
        let mut big = scan_cdr(2);
        big.resize(5000, 0);
        db.execute(
            "INSERT INTO messages(topic_id, timestamp, data) VALUES (1, 1, ?1), (1, 2, ?2)",
            (scan_cdr(1), big),
        )
        .unwrap();
    }
    let bag = Bag::open_within(&path, 1000).unwrap();
    let mut times = vec![];
    let report = bag
        .read(&|_| true, &mut |m| {
            times.push(m.log_time_ns);
            Ok(())
        })
        .unwrap();
    assert_eq!(times, [1]);
    assert_eq!(report.lost.get("/scan"), Some(&1));
    assert!(
        report.damage.len() == 1
            && report.damage[0].contains("5000 bytes")
            && report.damage[0].contains("--max-import-bytes"),
        "{:?}",
        report.damage
    );
    // Under the default cap both are read.
    let bag = Bag::open(&path).unwrap();
    let report = bag.read(&|_| true, &mut |_| Ok(())).unwrap();
    assert_eq!((report.messages, report.damage.len()), (2, 0));
}
