//! ROS 2 bags written by the independent Python `rosbags` library
//! (`tests/fixtures/rosbag/make_bags.py`): every message decodes to exactly what the script
//! wrote (`expected.json`), both storages and a single `.mcap` file open, imports give
//! datasets that `eval` and `localize --frame` open, damage is skipped and counted, and
//! wrong input gets a clear error.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use vlgloc::dataset::format::Dataset;
use vlgloc::dataset::rosbag::messages::{self, Message};
use vlgloc::dataset::rosbag::{Bag, RosbagParams, import, overview};
use vlgloc::observation::SampleFrame;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rosbag")
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn expected() -> Value {
    let text = std::fs::read_to_string(fixtures().join("expected.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A float field as the script wrote it (`"nan"`, `"inf"`, `"-inf"` for the non-finite).
fn num(v: &Value) -> f64 {
    match v {
        Value::String(s) if s == "nan" => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        _ => v.as_f64().unwrap_or_else(|| panic!("not a number: {v}")),
    }
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

fn assert_f32s(got: &[f32], want: &Value, what: &str) {
    let want = want.as_array().unwrap();
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(same(*g as f64, num(w)), "{what}[{i}]: {g} vs {w}");
    }
}

fn assert_f64s(got: &[f64], want: &Value, what: &str) {
    let want = want.as_array().unwrap();
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(*g, num(w), "{what}[{i}]");
    }
}

fn assert_header(h: &messages::Header, want: &Value, what: &str) {
    assert_eq!(
        h.stamp.sec as i64,
        want["stamp"][0].as_i64().unwrap(),
        "{what}"
    );
    assert_eq!(
        h.stamp.nanosec as i64,
        want["stamp"][1].as_i64().unwrap(),
        "{what}"
    );
    assert_eq!(h.frame_id, want["frame_id"].as_str().unwrap(), "{what}");
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Every message of `bag_name` against expected.json.
#[expect(clippy::too_many_lines, reason = "one scenario, step by step")]
fn check_every_message(bag: &Bag, exp: &Value) {
    // Topics, types and counts.
    let topics = exp["topics"].as_object().unwrap();
    assert_eq!(bag.topics.len(), topics.len());
    for (name, t) in topics {
        let got = bag.topic(name).unwrap_or_else(|| panic!("topic {name}"));
        assert_eq!(got.type_name, t["type"].as_str().unwrap());
        assert_eq!(got.count, t["count"].as_u64().unwrap(), "{name}");
        assert_eq!(got.serialization, "cdr");
    }
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    let report = bag
        .read(&|_| true, &mut |m| {
            let i = seen.entry(m.topic.to_string()).or_default();
            let want = &exp["messages"][m.topic][*i];
            *i += 1;
            let what = format!("{} #{}", m.topic, *i - 1);
            assert_eq!(
                m.log_time_ns,
                want["log_time_ns"].as_u64().unwrap(),
                "{what}"
            );
            let le = vlgloc::dataset::rosbag::cdr::CdrReader::new(m.data)
                .unwrap()
                .is_little_endian();
            assert_eq!(le, !want["big_endian"].as_bool().unwrap(), "{what}");
            let Some(decoded) = messages::decode(m.type_name, m.data) else {
                // std_msgs/String: not a type vlgloc decodes; read its one string by hand.
                assert_eq!(m.type_name, "std_msgs/msg/String");
                let mut r = vlgloc::dataset::rosbag::cdr::CdrReader::new(m.data).unwrap();
                assert_eq!(r.string().unwrap(), want["data"].as_str().unwrap());
                return Ok(());
            };
            match decoded.unwrap_or_else(|e| panic!("{what}: {e}")) {
                Message::LaserScan(s) => {
                    assert_header(&s.header, want, &what);
                    for (got, key) in [
                        (s.angle_min, "angle_min"),
                        (s.angle_max, "angle_max"),
                        (s.angle_increment, "angle_increment"),
                        (s.time_increment, "time_increment"),
                        (s.scan_time, "scan_time"),
                        (s.range_min, "range_min"),
                        (s.range_max, "range_max"),
                    ] {
                        assert_eq!(got as f64, num(&want[key]), "{what} {key}");
                    }
                    assert_f32s(&s.ranges, &want["ranges"], &what);
                    assert_f32s(&s.intensities, &want["intensities"], &what);
                }
                Message::Image(im) => {
                    assert_header(&im.header, want, &what);
                    assert_eq!(im.height as u64, want["height"].as_u64().unwrap());
                    assert_eq!(im.width as u64, want["width"].as_u64().unwrap());
                    assert_eq!(im.encoding, want["encoding"].as_str().unwrap());
                    assert_eq!(
                        im.is_bigendian as u64,
                        want["is_bigendian"].as_u64().unwrap()
                    );
                    assert_eq!(im.step as u64, want["step"].as_u64().unwrap());
                    assert_eq!(hex(&im.data), want["data"].as_str().unwrap(), "{what}");
                }
                Message::CompressedImage(im) => {
                    assert_header(&im.header, want, &what);
                    assert_eq!(im.format, want["format"].as_str().unwrap());
                    assert_eq!(hex(&im.data), want["data"].as_str().unwrap(), "{what}");
                }
                Message::Odometry(o) => {
                    assert_header(&o.header, want, &what);
                    assert_eq!(o.child_frame_id, want["child_frame_id"].as_str().unwrap());
                    assert_f64s(&o.pose.position, &want["position"], &what);
                    assert_f64s(&o.pose.orientation, &want["orientation"], &what);
                    assert_f64s(&o.pose_covariance, &want["pose_covariance"], &what);
                    assert_f64s(&o.linear, &want["linear"], &what);
                    assert_f64s(&o.angular, &want["angular"], &what);
                    assert_f64s(&o.twist_covariance, &want["twist_covariance"], &what);
                }
                Message::PoseStamped(p) => {
                    assert_header(&p.header, want, &what);
                    assert_f64s(&p.pose.position, &want["position"], &what);
                    assert_f64s(&p.pose.orientation, &want["orientation"], &what);
                }
                Message::PoseWithCovarianceStamped(p) => {
                    assert_header(&p.header, want, &what);
                    assert_f64s(&p.pose.position, &want["position"], &what);
                    assert_f64s(&p.pose.orientation, &want["orientation"], &what);
                    assert_f64s(&p.covariance, &want["covariance"], &what);
                }
                Message::Tf(tf) => {
                    let ws = want["transforms"].as_array().unwrap();
                    assert_eq!(tf.transforms.len(), ws.len(), "{what}");
                    for (t, w) in tf.transforms.iter().zip(ws) {
                        assert_header(&t.header, w, &what);
                        assert_eq!(t.child_frame_id, w["child_frame_id"].as_str().unwrap());
                        assert_f64s(&t.translation, &w["translation"], &what);
                        assert_f64s(&t.rotation, &w["rotation"], &what);
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    assert!(report.damage.is_empty(), "{:?}", report.damage);
    for (name, t) in topics {
        assert_eq!(
            seen.get(name).copied().unwrap_or(0) as u64,
            t["count"].as_u64().unwrap()
        );
    }
}

#[test]
fn every_message_of_the_mcap_bag_decodes_as_written() {
    let exp = expected();
    let bag = Bag::open(&fixtures().join("robot-mcap")).unwrap();
    assert_eq!(bag.storage, vlgloc::dataset::rosbag::Storage::Mcap);
    check_every_message(&bag, &exp["robot-mcap"]);
}

#[test]
fn every_message_of_the_sqlite_bag_decodes_as_written() {
    let exp = expected();
    let bag = Bag::open(&fixtures().join("robot-sqlite")).unwrap();
    assert_eq!(bag.storage, vlgloc::dataset::rosbag::Storage::Sqlite3);
    check_every_message(&bag, &exp["robot-sqlite"]);
}

#[test]
fn single_files_open_like_their_directories() {
    let exp = expected();
    let mcap = Bag::open(&fixtures().join("robot-mcap/robot-mcap.mcap")).unwrap();
    assert_eq!(mcap.files.len(), 1);
    check_every_message(&mcap, &exp["robot-mcap"]);
    // A .db3 on its own (copied, so no metadata.yaml is near it).
    let tmp = tempfile::tempdir().unwrap();
    let db = tmp.path().join("alone.db3");
    std::fs::copy(fixtures().join("robot-sqlite/robot-sqlite.db3"), &db).unwrap();
    let sqlite = Bag::open(&db).unwrap();
    check_every_message(&sqlite, &exp["robot-sqlite"]);
    // Reading left nothing beside the bag (no journal, no WAL).
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1);
    // metadata.yaml itself names its directory.
    let via_yaml = Bag::open(&fixtures().join("robot-mcap/metadata.yaml")).unwrap();
    assert_eq!(via_yaml.topics, mcap.topics);
}

fn robot_params(exp: &Value) -> RosbagParams {
    RosbagParams {
        scan_topic: Some("/scan".into()),
        image_topics: exp["image_topics"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap().to_string())
            .collect(),
        odom_topic: Some("/odom".into()),
        ground_truth_topic: Some(exp["ground_truth_topic"].as_str().unwrap().into()),
        period_s: 0.4,
        ..Default::default()
    }
}

/// The frames of an import of a robot bag against what the script wrote.
fn check_robot_import(ds: &Dataset, exp: &Value) {
    // 11 scans 0.2 s apart, a frame every 0.4 s: scans 0, 2, …, 10.
    assert_eq!(ds.frames.len(), 6);
    let scans = exp["messages"]["/scan"].as_array().unwrap();
    let odom = exp["messages"]["/odom"].as_array().unwrap();
    let gt = exp["messages"][exp["ground_truth_topic"].as_str().unwrap()]
        .as_array()
        .unwrap();
    let mount = exp["laser_pose_in_base_link"].as_array().unwrap();
    let flipped = exp["laser_upside_down"].as_bool().unwrap();
    for (k, f) in ds.frames.iter().enumerate() {
        assert_eq!(f.id, format!("{k:06}"));
        assert!((f.t - 0.4 * k as f64).abs() < 1e-9, "{}", f.t);
        // The scan: non-finite ranges are no return, the rest as written.
        let want = &scans[2 * k];
        let s = f.scan.as_ref().unwrap();
        let sign = if flipped { -1.0 } else { 1.0 };
        // float32 fields: the same float32 (written as its shortest decimal).
        let to32 = |v: f64| v as f32;
        assert_eq!(to32(s.angle_min), to32(sign * num(&want["angle_min"])));
        assert_eq!(
            to32(s.angle_increment),
            to32(sign * num(&want["angle_increment"]))
        );
        assert_eq!(to32(s.range_min), to32(num(&want["range_min"])));
        assert_eq!(to32(s.range_max), to32(num(&want["range_max"])));
        for (got, w) in s.ranges.iter().zip(want["ranges"].as_array().unwrap()) {
            let w = num(w);
            assert_eq!(got.map(to32), w.is_finite().then_some(to32(w)));
        }
        let pose = s.pose.unwrap();
        for i in 0..3 {
            assert!(
                (pose[i] - num(&mount[i])).abs() < 1e-12,
                "{pose:?} vs {mount:?}"
            );
        }
        // Odometry and ground truth: samples every 0.1 s, so frame k is sample 4k exactly.
        let o = f.odometry.unwrap();
        let wo = &odom[4 * k];
        assert_eq!(o.x, num(&wo["position"][0]));
        assert_eq!(o.y, num(&wo["position"][1]));
        let yaw = |q: &Value| messages::heading(&[num(&q[0]), num(&q[1]), num(&q[2]), num(&q[3])]);
        assert_eq!(o.theta, yaw(&wo["orientation"]));
        let g = f.ground_truth.unwrap();
        let wg = &gt[4 * k];
        assert_eq!(g.x, num(&wg["position"][0]));
        assert_eq!(g.y, num(&wg["position"][1]));
        assert_eq!(g.theta, yaw(&wg["orientation"]));
        // Ground truth = map_odom ∘ odometry, as the script drove.
        let mo = exp["map_odom"].as_array().unwrap();
        let map_odom = vlgloc::Pose2::new(num(&mo[0]), num(&mo[1]), num(&mo[2]));
        let composed = map_odom.compose(&o);
        assert!(composed.distance_m(&g) < 1e-9 && (composed.theta - g.theta).abs() < 1e-9);
        // Images: one per camera, the one 20 ms after the scan.
        let images = f.images.as_ref().unwrap();
        assert_eq!(images.len(), 3);
        for (c, path) in images.iter().enumerate() {
            let bytes = std::fs::read(ds.dir.join(path)).unwrap();
            let topic = exp["image_topics"][c].as_str().unwrap();
            let w = &exp["messages"][topic][2 * k];
            let img = image::load_from_memory(&bytes).unwrap();
            assert_eq!(
                img.width() as u64,
                w["width"].as_u64().unwrap_or(4 + c as u64)
            );
            assert_eq!(img.height(), 3);
            if w["format"] == "jpeg" {
                assert_eq!(
                    hex(&bytes),
                    w["data"].as_str().unwrap(),
                    "JPEG passes unchanged"
                );
            }
            assert_eq!(
                w["stamp"][1].as_i64().unwrap() % 1_000_000_000 / 1_000_000 % 100,
                20
            );
        }
        // The sample frame: what `localize --frame` reads.
        let sf = SampleFrame::load(&ds.map_dir().join("frames").join(&f.id)).unwrap();
        assert_eq!(sf.scan.as_ref(), Some(s));
        assert_eq!(sf.ground_truth, Some(g));
        assert_eq!(sf.other_files(), ["front.jpg", "left.jpg", "right.jpg"]);
    }
}

#[test]
fn an_mcap_bag_becomes_a_dataset_that_eval_opens() {
    let exp = expected();
    let exp = &exp["robot-mcap"];
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let bag = Bag::open(&fixtures().join("robot-mcap")).unwrap();
    let mut p = robot_params(exp);
    p.map = Some(repo().join("maps/demo-store"));
    let progress = std::sync::Mutex::new(vec![]);
    let s = import(&bag, &out, &p, &|d, t| {
        progress.lock().unwrap().push((d, t))
    })
    .unwrap();
    assert_eq!(
        (s.frames, s.frames_with_images, s.frames_with_ground_truth),
        (6, 6, 6)
    );
    assert!(!s.laser_upside_down);
    assert!(s.lost.is_empty() && s.undecodable.is_empty(), "{s:?}");
    let last = *progress.lock().unwrap().last().unwrap();
    assert_eq!(last.0, last.1);
    let ds = Dataset::load(&out).unwrap();
    check_robot_import(&ds, exp);
    // The map is the demo store's, copied without its sample frames.
    assert_eq!(
        std::fs::read(out.join("map/map.yaml")).unwrap(),
        std::fs::read(repo().join("maps/demo-store/map.yaml")).unwrap()
    );
    assert!(!out.join("map/frames/frame-01").exists());
    assert_eq!(ds.info.rig.as_ref().unwrap().cameras.len(), 3);
    assert!(matches!(
        ds.info.source,
        vlgloc::dataset::format::Source::Rosbag { .. }
    ));
    // eval opens it (the poses are not in the store; only that it runs is asserted).
    let settings = vlgloc::eval::run::EvalSettings {
        hypotheses: 500,
        frames: Some(2),
        ..Default::default()
    };
    let r = vlgloc::eval::run::evaluate(
        &ds,
        &settings,
        &[vlgloc::eval::run::Method::Mcl],
        &[],
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(r.frames.len(), 2);
    // Importing again replaces the frames.
    p.period_s = 1.0;
    let s = import(&bag, &out, &p, &|_, _| {}).unwrap();
    assert_eq!(s.frames, 3);
    let frames: Vec<String> = std::fs::read_dir(out.join("map/frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(frames.len(), 3);
}

#[test]
fn a_sqlite_bag_with_an_upside_down_laser_and_big_endian_odometry() {
    let exp = expected();
    let exp = &exp["robot-sqlite"];
    assert!(exp["laser_upside_down"].as_bool().unwrap());
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let bag = Bag::open(&fixtures().join("robot-sqlite")).unwrap();
    let s = import(&bag, &out, &robot_params(exp), &|_, _| {}).unwrap();
    assert!(s.laser_upside_down);
    assert!(
        s.notes.iter().any(|n| n.contains("upside down")),
        "{:?}",
        s.notes
    );
    let ds = Dataset::load(&out).unwrap();
    check_robot_import(&ds, exp);
    // Without --map the dataset says it has none.
    let e = ds.require_map().unwrap_err().to_string();
    assert!(e.contains("has no map") && e.contains("--map"), "{e}");
    let e = vlgloc::eval::run::evaluate(
        &ds,
        &Default::default(),
        &[vlgloc::eval::run::Method::Mcl],
        &[],
        &|_, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("has no map"), "{e}");
}

#[test]
fn without_ground_truth_frames_say_so_and_eval_refuses() {
    let exp = expected();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let bag = Bag::open(&fixtures().join("robot-mcap")).unwrap();
    let mut p = robot_params(&exp["robot-mcap"]);
    p.ground_truth_topic = None;
    p.image_topics.clear();
    p.map = Some(repo().join("maps/demo-store"));
    let s = import(&bag, &out, &p, &|_, _| {}).unwrap();
    assert_eq!(
        (s.frames, s.frames_with_ground_truth, s.frames_with_images),
        (6, 0, 0)
    );
    let text = std::fs::read_to_string(out.join("frames.jsonl")).unwrap();
    assert!(text.lines().all(|l| l.contains("\"ground_truth\":null")));
    let ds = Dataset::load(&out).unwrap();
    assert!(
        ds.frames
            .iter()
            .all(|f| f.ground_truth.is_none() && f.odometry.is_some())
    );
    let e = vlgloc::eval::run::evaluate(
        &ds,
        &Default::default(),
        &[vlgloc::eval::run::Method::Mcl],
        &[],
        &|_, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("6 of 6 frames have no ground truth"), "{e}");
    // Its frames still open for localization, without pose.json.
    let sf = SampleFrame::load(&out.join("map/frames/000000")).unwrap();
    assert!(sf.scan.is_some() && sf.ground_truth.is_none());
}

#[test]
fn a_damaged_chunk_is_skipped_and_its_messages_counted() {
    let exp = expected();
    let exp = &exp["corrupt-mcap"];
    let bag = Bag::open(&fixtures().join("corrupt-mcap")).unwrap();
    let report = bag.read(&|_| true, &mut |_| Ok(())).unwrap();
    assert_eq!(report.damage.len(), 1, "{:?}", report.damage);
    assert!(
        report.damage[0].contains("damaged chunk"),
        "{:?}",
        report.damage
    );
    for (topic, n) in exp["lost"].as_object().unwrap() {
        assert_eq!(report.lost.get(topic).copied(), n.as_u64(), "{topic}");
    }
    assert!(!report.lost_uncounted);
    assert_eq!(report.messages, 16);
    // The import goes on with the other chunks and reports the loss.
    let tmp = tempfile::tempdir().unwrap();
    let p = RosbagParams {
        scan_topic: Some("/scan".into()),
        odom_topic: Some("/odom".into()),
        period_s: 0.0,
        ..Default::default()
    };
    let s = import(&bag, &tmp.path().join("ds"), &p, &|_, _| {}).unwrap();
    assert_eq!(s.frames, 8);
    assert_eq!(s.lost.get("/scan"), Some(&4));
    assert!(
        s.notes.iter().any(|n| n.contains("8 messages lost")),
        "{:?}",
        s.notes
    );
    // The surviving scans are those of chunks 1 and 3, as written.
    let ds = Dataset::load(&tmp.path().join("ds")).unwrap();
    let scans = exp["messages"]["/scan"].as_array().unwrap();
    for (f, k) in ds.frames.iter().zip([0, 1, 2, 3, 8, 9, 10, 11]) {
        let want = scans[k]["ranges"][1].as_f64().unwrap() as f32;
        assert_eq!(
            f.scan.as_ref().unwrap().ranges[1].map(|v| v as f32),
            Some(want)
        );
    }
}

#[test]
fn wrong_topics_get_clear_errors() {
    let bag = Bag::open(&fixtures().join("robot-mcap")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let run = |p: RosbagParams| import(&bag, &out, &p, &|_, _| {}).unwrap_err().to_string();
    let scan = |t: &str| RosbagParams {
        scan_topic: Some(t.into()),
        ..Default::default()
    };
    let e = run(scan("/chatter"));
    assert!(
        e.contains("std_msgs/msg/String")
            && e.contains("does not decode")
            && e.contains("LaserScan"),
        "{e}"
    );
    let e = run(scan("/odom"));
    assert!(e.contains("must be sensor_msgs/msg/LaserScan"), "{e}");
    let e = run(scan("/nope"));
    assert!(e.contains("no such topic") && e.contains("/scan"), "{e}");
    let e = run(RosbagParams {
        image_topics: vec!["/cam/front/image_raw".into()],
        ..Default::default()
    });
    assert!(e.contains("1 topics for a rig of 3 cameras"), "{e}");
    let e = run(RosbagParams::default());
    assert!(e.contains("--scan-topic"), "{e}");
    // Nothing was written on a refused import.
    assert!(!out.exists());
    // Not a bag at all.
    let e = Bag::open(&repo().join("maps/demo-store"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a rosbag2 directory"), "{e}");
    let e = Bag::open(&repo().join("Cargo.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a bag"), "{e}");
}

#[test]
fn a_bag_without_a_usable_topic_says_so() {
    // An MCAP with one std_msgs/String channel, written with the mcap crate.
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("chatter.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&path).unwrap(),
        ))
        .unwrap();
        let schema = w
            .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
            .unwrap();
        let ch = w
            .add_channel(schema, "/chatter", "cdr", &Default::default())
            .unwrap();
        let data = [0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0];
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            },
            &data,
        )
        .unwrap();
        w.finish().unwrap();
    }
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.topics.len(), 1);
    assert_eq!(bag.topics[0].count, 1);
    let e = overview(&bag, "DIR").unwrap_err().to_string();
    assert!(
        e.contains("no usable topic") && e.contains("/chatter (std_msgs/msg/String, 1)"),
        "{e}"
    );
}

#[test]
fn the_listing_suggests_a_command() {
    let bag = Bag::open(&fixtures().join("robot-mcap")).unwrap();
    let o = overview(&bag, "out").unwrap();
    assert!(
        o.topics
            .iter()
            .any(|t| t.topic.name == "/chatter" && !t.decoded)
    );
    let cmd = o.suggestion.unwrap();
    for part in [
        "--out out",
        "--scan-topic /scan",
        "--image-topics /cam/front/image_raw,/cam/left/compressed,/cam/right/compressed",
        "--odom-topic /odom",
        "--ground-truth-topic /ground_truth",
    ] {
        assert!(cmd.contains(part), "{part}: {cmd}");
    }
}

/// The demo-store bag's topics, imported onto the demo store.
fn demo_store_params() -> RosbagParams {
    RosbagParams {
        scan_topic: Some("/scan".into()),
        image_topics: ["front", "left", "right"]
            .iter()
            .map(|c| format!("/camera/{c}/image/compressed"))
            .collect(),
        odom_topic: Some("/odom".into()),
        ground_truth_topic: Some("/ground_truth".into()),
        map: Some(repo().join("maps/demo-store")),
        ..Default::default()
    }
}

/// The demo-store bag imported into a fresh temporary `ds` folder: (the folder's guard, the
/// dataset's path, the import's frame count).
fn import_demo_store_bag() -> (tempfile::TempDir, PathBuf, usize) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let bag = Bag::open(&fixtures().join("demo-store")).unwrap();
    let s = import(&bag, &out, &demo_store_params(), &|_, _| {}).unwrap();
    (tmp, out, s.frames)
}

#[test]
fn the_demo_store_bag_gives_back_its_sample_frames() {
    let (_tmp, out, frames) = import_demo_store_bag();
    assert_eq!(frames, 3);
    let ds = Dataset::load(&out).unwrap();
    for (f, n) in ds.frames.iter().zip([3, 4, 5]) {
        let src = repo().join(format!("maps/demo-store/frames/frame-0{n}"));
        let orig = SampleFrame::load(&src).unwrap();
        let g = f.ground_truth.unwrap();
        let og = orig.ground_truth.unwrap();
        assert!(
            g.distance_m(&og) == 0.0 && (g.theta - og.theta).abs() < 1e-15,
            "{g:?} {og:?}"
        );
        let (a, b) = (f.scan.as_ref().unwrap(), orig.scan.as_ref().unwrap());
        assert_eq!(a.ranges.len(), b.ranges.len());
        for (x, y) in a.ranges.iter().zip(&b.ranges) {
            // The script wrote float32: the value back is the float32 nearest scan.json's.
            assert_eq!(x.map(|v| v as f32), y.map(|v| v as f32));
        }
        for cam in ["front", "left", "right"] {
            assert_eq!(
                std::fs::read(out.join(format!("map/frames/{}/{cam}.jpg", f.id))).unwrap(),
                std::fs::read(src.join(format!("{cam}.jpg"))).unwrap()
            );
        }
    }
}

#[test]
fn export_ros_map_copies_the_map_unchanged() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("nav2");
    let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["export-ros-map", "--map"])
        .arg(repo().join("maps/demo-store"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["map.yaml", "map.pgm"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(repo().join("maps/demo-store").join(f)).unwrap(),
            "{f}"
        );
    }
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
    // A map without an occupancy grid cannot be exported.
    let fp_only = tmp.path().join("fp");
    std::fs::create_dir(&fp_only).unwrap();
    std::fs::copy(
        repo().join("maps/demo-store/footprints.geojson"),
        fp_only.join("footprints.geojson"),
    )
    .unwrap();
    let e = vlgloc::map::ros::export_for_map_server(&fp_only, &tmp.path().join("x"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no map.yaml") && e.contains("map_server"), "{e}");
}

#[test]
fn the_command_lists_a_bag_and_refuses_a_missing_out() {
    let bag = fixtures().join("robot-sqlite");
    let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["import", "rosbag"])
        .arg(&bag)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("sqlite3, 1 file): 9 topics"), "{stdout}");
    assert!(stdout.contains("/amcl_pose"), "{stdout}");
    assert!(stdout.contains("(not read by vlgloc)"), "{stdout}");
    assert!(stdout.contains("vlgloc import rosbag"), "{stdout}");
    let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["import", "rosbag"])
        .arg(&bag)
        .args(["--scan-topic", "/scan"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out DIR"));
}

#[test]
fn max_import_bytes_caps_what_the_command_reads() {
    // The SQLite bag's scans are ~200 bytes: under a 100-byte cap each is skipped and
    // counted, and no frame is left.
    let tmp = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["import", "rosbag"])
        .arg(fixtures().join("robot-sqlite"))
        .arg("--out")
        .arg(tmp.path().join("ds"))
        .args(["--scan-topic", "/scan", "--max-import-bytes", "100"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains("no frame") && stderr.contains("lost to damage"),
        "{stderr}"
    );
}

#[test]
fn vlgloc_track_follows_an_imported_bag_with_its_odometry() {
    let (_tmp, out, _) = import_demo_store_bag();
    let run = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["track", "--dataset"])
        .arg(&out)
        .args(["--method", "mcl", "--particles", "20000", "--json"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let lines: Vec<Value> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let ids: Vec<&str> = lines.iter().map(|l| l["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["000000", "000001", "000002"]);
    for l in &lines {
        // Odometry came from the bag: no frame is predicted as an unknown drive.
        let warnings = l["warnings"].as_array().unwrap();
        assert!(
            !warnings
                .iter()
                .any(|w| w.as_str().unwrap().contains("odometry")),
            "{l}"
        );
        assert!(l["error_m"].as_f64().unwrap().is_finite(), "{l}");
        let c = l["covariance"].as_array().unwrap();
        assert_eq!(c.len(), 3);
        assert!(c[0][0].as_f64().unwrap() >= 0.0);
    }
    // The particle count adapts after the global start.
    assert_eq!(lines[0]["particles"], 20000);

    // With the bag's camera images read by OCR, vision and scan together find the robot.
    if !vlgloc::vlm::ocr::tesseract_available() {
        eprintln!("skipped the OCR part: tesseract is not installed");
        return;
    }
    let run = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["track", "--dataset"])
        .arg(&out)
        // The command of docs/guide/bags.md (10⁶ particles at the start).
        .args(["--method", "vs", "--json"])
        .args(["--recognize", "--backend", "ocr", "--no-cache"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("recognized 3 frames"), "{stderr}");
    let errors: Vec<f64> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<Value>(l).unwrap()["error_m"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert_eq!(errors.len(), 3);
    // Found at the first frame and followed through the bag's 3 m and 6.6 m jumps (seeds 0–7
    // alike, docs/guide/bags.md).
    assert!(errors.iter().all(|&e| e < 0.2), "{errors:?}");
}
