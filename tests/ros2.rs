//! The live ROS 2 node (issue 35) end to end on the DDS wire: a publisher in this process
//! plays the demo drive (`maps/demo-store/drives/retail-walk`) as a robot would — odometry,
//! detections, then the scan, each stamped with the frame's time — and the node's
//! `/vlgloc/pose` messages are collected and compared with `vlgloc track` on the same data.
//!
//! Every participant here is given the loopback interface only (`ROS_LOCALHOST_ONLY=1`'s
//! meaning; RustDDS sends nothing elsewhere then, discovery included) and a domain id of its
//! own, so runs in parallel do not hear each other.
//!
//! Same data means the data as it crossed the wire: a LaserScan carries float32 ranges and an
//! orientation is a quaternion, so the expected run is `vlgloc track` on the frames put
//! through the node's own conversions ([`vlgloc::ros2::convert`]); then the poses must agree
//! exactly (the same seed draws the same particles).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use vlgloc::dataset::format::{Dataset, FrameRecord};
use vlgloc::eval::drives::{prepare_for_tracking, track_frames};
use vlgloc::likelihood::Objective;
use vlgloc::localizer::TrackingOptions;
use vlgloc::mcl::particle_filter::FilterParams;
use vlgloc::ros2::convert::{laser_scan_msg, odometry_msg, odometry_of, scan_of};
use vlgloc::ros2::live::{LiveOptions, LiveTracker};
use vlgloc::ros2::msg::{
    LaserScan, OccupancyGrid, Odometry, PoseWithCovarianceStamped, StringMsg, Time,
};
use vlgloc::ros2::node::{
    Network, NodeOptionsLive, Topics, detections_json, start_node, test_publisher,
    test_subscription,
};

const FRAMES: usize = 25;

fn demo_drive() -> Dataset {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store/drives/retail-walk");
    let mut ds = Dataset::load(&dir).unwrap();
    ds.frames.truncate(FRAMES);
    ds
}

fn tracking_options() -> TrackingOptions {
    TrackingOptions {
        objective: Objective::Fused,
        seed: 3,
        filter: FilterParams {
            initial_particles: 20_000,
            max_particles: 20_000,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// A domain id no other test of this run uses.
fn network(offset: u16) -> Network {
    Network {
        domain_id: 100 + (std::process::id() % 50) as u16 * 2 + offset,
        localhost_only: true,
    }
}

/// The frames as the node reads them back off the wire.
fn as_received(frames: &[FrameRecord]) -> Vec<FrameRecord> {
    frames
        .iter()
        .map(|f| {
            let stamp = Time::from_seconds(f.t);
            FrameRecord {
                t: stamp.seconds(),
                odometry: f.odometry.map(|o| odometry_of(&odometry_msg(&o, stamp))),
                scan: f
                    .scan
                    .as_ref()
                    .map(|s| scan_of(&laser_scan_msg(s, stamp, "laser"), None)),
                ..f.clone()
            }
        })
        .collect()
}

/// Play `frames` as the robot, one at a time: each frame's odometry, detections and scan,
/// sent again until its pose comes back. Before discovery has matched the node's
/// subscriptions a message is lost, and a repeat changes nothing (the same stamp is a
/// duplicate, the same odometry sample the same pose). The poses, and the seeds heard.
fn play_in_lockstep(
    robot: &mut vlgloc::ros2::node::RosNode,
    frames: &[FrameRecord],
) -> (Vec<PoseWithCovarianceStamped>, usize) {
    let scan_pub = test_publisher::<LaserScan>(robot, "/scan", false).unwrap();
    let odom_pub = test_publisher::<Odometry>(robot, "/odom", false).unwrap();
    let det_pub = test_publisher::<StringMsg>(robot, "/vlgloc/detections", false).unwrap();
    let poses =
        test_subscription::<PoseWithCovarianceStamped>(robot, "/vlgloc/pose", false).unwrap();
    let seeds =
        test_subscription::<PoseWithCovarianceStamped>(robot, "/initialpose", false).unwrap();

    let mut received: Vec<PoseWithCovarianceStamped> = vec![];
    let mut seeds_heard = 0;
    for f in frames {
        let stamp = Time::from_seconds(f.t);
        let t0 = Instant::now();
        'frame: loop {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "no pose for frame {} within 60 s",
                f.id
            );
            odom_pub
                .publish(odometry_msg(&f.odometry.unwrap(), stamp))
                .unwrap();
            det_pub
                .publish(StringMsg {
                    data: detections_json(stamp, f.detections.as_ref().unwrap()),
                })
                .unwrap();
            scan_pub
                .publish(laser_scan_msg(f.scan.as_ref().unwrap(), stamp, "laser"))
                .unwrap();
            let wait = Instant::now();
            while wait.elapsed() < Duration::from_millis(500) {
                while let Ok(Some(_)) = seeds.take() {
                    seeds_heard += 1;
                }
                if let Ok(Some((m, _))) = poses.take() {
                    assert_eq!(m.header.stamp, stamp, "a pose for another frame");
                    assert_eq!(m.header.frame_id, "map");
                    received.push(m);
                    break 'frame;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
    let t0 = Instant::now();
    while seeds_heard == 0 && t0.elapsed() < Duration::from_secs(5) {
        while let Ok(Some(_)) = seeds.take() {
            seeds_heard += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    (received, seeds_heard)
}

/// The first message on a latched (transient local) topic, for a subscriber joining late.
fn latched<M: vlgloc::ros2::msg::RosType + serde::de::DeserializeOwned + 'static>(
    robot: &mut vlgloc::ros2::node::RosNode,
    topic: &str,
) -> M {
    let sub = test_subscription::<M>(robot, topic, true).unwrap();
    let t0 = Instant::now();
    loop {
        if let Ok(Some((m, _))) = sub.take() {
            return m;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "nothing on {topic}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn the_node_on_the_wire_gives_the_poses_vlgloc_track_gives() {
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let expected = track_frames(
        "demo drive",
        &map.footprints,
        prepared.clone(),
        tracking_options(),
        &as_received(&ds.frames),
        &mut |_, _| {},
    )
    .unwrap();

    let net = network(0);
    let live = LiveOptions {
        detections_topic: true,
        // The scan waits for the odometry and detections of its stamp, which this
        // publisher sends just before it.
        odometry_wait_s: 10.0,
        detections_wait_s: 10.0,
        ..LiveOptions::default()
    };
    let tracker =
        LiveTracker::new(map.footprints.clone(), prepared, tracking_options(), live).unwrap();
    let options = NodeOptionsLive {
        network: net,
        node_name: "vlgloc_test".into(),
        topics: Topics {
            detections: Some("/vlgloc/detections".into()),
            ..Topics::default()
        },
        seed_nav2: true,
        publish_tf: false,
        particles_published: 50,
        image_topics: vec![],
    };
    let stop = Arc::new(AtomicBool::new(false));
    let grid = map.occupancy.clone();
    let node_thread = {
        let stop = stop.clone();
        let options = options.clone();
        std::thread::spawn(move || {
            vlgloc::ros2::node::run(tracker, &options, grid.as_ref(), None, stop, &mut |_| {})
        })
    };

    let mut robot = start_node(&net, "robot").unwrap();
    let (received, seeds_heard) = play_in_lockstep(&mut robot, &ds.frames);
    // The map is latched: a subscriber joining now still gets it.
    let map_msg: OccupancyGrid = latched(&mut robot, "/map");
    let markers: vlgloc::ros2::msg::MarkerArray = latched(&mut robot, "/vlgloc/footprints");
    stop.store(true, Ordering::Release);
    let report = node_thread.join().unwrap().unwrap();

    let g = map.occupancy.as_ref().unwrap();
    assert_eq!(
        (map_msg.info.width, map_msg.info.height),
        (g.width as u32, g.height as u32)
    );
    assert_eq!(map_msg.data.len(), g.cells.len());
    // Every footprint as a closed ring and its label, in the map frame.
    let texts: Vec<&str> = markers
        .markers
        .iter()
        .filter(|m| m.ns == "labels")
        .map(|m| m.text.as_str())
        .collect();
    let labels: Vec<&str> = map
        .footprints
        .footprints
        .iter()
        .map(|f| f.label.as_str())
        .collect();
    assert_eq!(texts, labels);
    assert!(
        markers
            .markers
            .iter()
            .filter(|m| m.ns == "footprints")
            .all(|m| m.header.frame_id == "map" && m.points.first() == m.points.last())
    );
    assert_eq!(received.len(), FRAMES);
    assert_eq!(report.counters.frames, FRAMES);
    for (m, e) in received.iter().zip(&expected.frames) {
        let got = vlgloc::ros2::convert::pose2_of(&m.pose.pose);
        let want = e.step.pose;
        assert!(
            got.distance_m(&want) < 1e-9 && got.rotation_error_rad(&want) < 1e-9,
            "frame {}: the node said {got:?}, vlgloc track {want:?}",
            e.step.id
        );
        let cov = vlgloc::ros2::convert::covariance_of(&m.pose.covariance);
        assert!((cov.0[0][0] - e.step.covariance.0[0][0]).abs() < 1e-12);
    }
    // The drive converges within its first frames, so nav2 was seeded exactly once.
    assert!(expected.frames.iter().any(|f| f.step.converged));
    assert_eq!(report.seeds_published, 1);
    assert_eq!(seeds_heard, 1, "/initialpose heard on the wire");
}

/// The pairing without the wire: the streams of a robot that misbehaves.
#[test]
fn duplicates_late_scans_bursts_and_a_dead_camera_are_handled_not_queued() {
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let live = LiveOptions {
        detections_topic: true,
        stale_after_s: 2.0,
        ..LiveOptions::default()
    };
    let mut t =
        LiveTracker::new(map.footprints.clone(), prepared, tracking_options(), live).unwrap();
    use vlgloc::ros2::live::{Input, Stream};
    let f = &ds.frames;
    let stamp = |i: usize| Time::from_seconds(f[i].t);
    let hear_frame = |t: &mut LiveTracker, i: usize, now: f64, detections: bool| {
        t.hear(
            Input::Odometry(Box::new(odometry_msg(&f[i].odometry.unwrap(), stamp(i)))),
            now,
        )
        .unwrap();
        if detections {
            t.hear(
                Input::Detections(stamp(i), f[i].detections.clone().unwrap()),
                now,
            )
            .unwrap();
        }
        t.hear(
            Input::Scan(laser_scan_msg(
                f[i].scan.as_ref().unwrap(),
                stamp(i),
                "laser",
            )),
            now,
        )
        .unwrap();
    };
    hear_frame(&mut t, 0, 0.0, true);
    let s0 = t
        .poll(0.0)
        .unwrap()
        .expect("frame 0 is ready: its odometry came first");
    assert!(s0.with_detections);
    // The same scan again: a duplicate, not a second step.
    hear_frame(&mut t, 0, 0.1, false);
    assert!(t.poll(0.1).unwrap().is_none());
    assert_eq!(t.counters().duplicates, 1);
    // A burst: frames 1 and 2 arrive before the tracker gets to them; the older is dropped.
    hear_frame(&mut t, 1, 0.2, true);
    hear_frame(&mut t, 2, 0.2, true);
    let s2 = t.poll(0.2).unwrap().unwrap();
    assert_eq!(s2.stamp, stamp(2));
    assert_eq!(t.counters().scans_dropped, 1);
    assert_eq!(t.counters().detections_dropped, 1);
    // Frame 1's scan late: stepped with no time passing, and said so.
    t.hear(
        Input::Scan(laser_scan_msg(
            f[1].scan.as_ref().unwrap(),
            stamp(1),
            "laser",
        )),
        0.3,
    )
    .unwrap();
    let late = t.poll(0.3).unwrap().unwrap();
    assert_eq!(t.counters().back_in_time, 1);
    assert!(
        late.step
            .warnings
            .iter()
            .any(|w| w.contains("before the previous frame"))
    );
    // The cameras die: the scans go on without detections, and the diagnostics say so.
    for (k, i) in (3..8).enumerate() {
        let now = 1.0 + k as f64;
        hear_frame(&mut t, i, now, false);
        let s = t.poll(now).unwrap().unwrap();
        assert!(!s.with_detections);
    }
    let stale = t.stale(5.0);
    assert_eq!(stale.len(), 1);
    assert_eq!(stale[0].0, Stream::Detections);
    assert!(stale[0].1.unwrap() > 4.0);
    // RViz's 2D Pose Estimate restarts the filter around its pose.
    let g = f[8].ground_truth.unwrap();
    t.hear(
        Input::InitialPose(
            g,
            vlgloc::localizer::tracker::start_covariance([0.3, 0.3, 0.2]),
        ),
        6.0,
    )
    .unwrap();
    assert_eq!(t.counters().restarts, 1);
    hear_frame(&mut t, 8, 6.0, true);
    let s = t.poll(6.0).unwrap().unwrap();
    assert!(
        s.step.pose.distance_m(&g) < 0.5,
        "{:?} against {g:?}",
        s.step.pose
    );
}

#[test]
fn nav2_is_seeded_once_converged_and_again_only_after_a_kidnap() {
    use vlgloc::geometry::Pose2;
    use vlgloc::ros2::live::Nav2Seeder;
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let report = track_frames(
        "demo drive",
        &map.footprints,
        prepared,
        tracking_options(),
        &ds.frames,
        &mut |_, _| {},
    )
    .unwrap();
    let step = |pose: Pose2, converged: bool| {
        let mut s = report.frames[0].step.clone();
        s.pose = pose;
        s.converged = converged;
        s
    };
    let mut seeder = Nav2Seeder::default();
    let odom = |x: f64| Some(Pose2::new(x, 0.0, 0.0));
    assert!(!seeder.should_seed(&step(Pose2::new(1.0, 1.0, 0.0), false), odom(0.0)));
    assert!(seeder.should_seed(&step(Pose2::new(1.0, 1.0, 0.0), true), odom(0.0)));
    // Moved 2 m as the odometry says: nav2 follows it already.
    assert!(!seeder.should_seed(&step(Pose2::new(3.0, 1.0, 0.0), true), odom(2.0)));
    // Not converged (split, lost): never.
    assert!(!seeder.should_seed(&step(Pose2::new(9.0, 9.0, 0.0), false), odom(2.0)));
    // Converged 6 m from where the odometry carried the seed: a kidnapped robot found.
    assert!(seeder.should_seed(&step(Pose2::new(9.0, 1.0, 0.0), true), odom(2.0)));
    assert!(!seeder.should_seed(&step(Pose2::new(9.5, 1.0, 0.0), true), odom(2.5)));
}

/// The entities a recording holds.
#[cfg(feature = "rerun")]
fn rrd_entities(path: &std::path::Path) -> std::collections::BTreeSet<String> {
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = std::collections::BTreeSet::new();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        if let LogMsg::ArrowMsg(_, arrow) = &msg.unwrap() {
            out.insert(
                Chunk::from_arrow_msg(arrow)
                    .unwrap()
                    .entity_path()
                    .to_string(),
            );
        }
    }
    out
}

/// `vlgloc ros2` as a robot runs it: ROS 2's environment read, a pose for a scan, a clean
/// stop on SIGTERM with its summary, and the run streamed to a Rerun recording.
#[cfg(unix)]
#[test]
fn the_command_localizes_a_scan_and_stops_cleanly_on_sigterm() {
    use std::process::{Command, Stdio};
    let net = network(1);
    let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store");
    let cache = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["ros2", "--map"])
        .arg(&demo)
        .args(["--method", "mcl", "--particles", "5000", "--prepared-cache"])
        .arg(cache.path())
        .arg("--rerun")
        .arg(format!("save:{}", cache.path().join("live.rrd").display()))
        .env("ROS_DOMAIN_ID", net.domain_id.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .stderr(Stdio::from(
            std::fs::File::create(cache.path().join("stderr")).unwrap(),
        ))
        .spawn()
        .unwrap();
    let log = || std::fs::read_to_string(cache.path().join("stderr")).unwrap_or_default();
    let t0 = Instant::now();
    while !log().contains("vlgloc ros2: node") {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the node did not start: {}",
            log()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        log().contains(&format!("on domain {} (localhost only)", net.domain_id)),
        "{}",
        log()
    );
    let ds = demo_drive();
    let f = &ds.frames[0];
    let stamp = Time::from_seconds(f.t);
    let mut robot = start_node(&net, "robot_cli").unwrap();
    let scan_pub = test_publisher::<LaserScan>(&mut robot, "/scan", false).unwrap();
    let odom_pub = test_publisher::<Odometry>(&mut robot, "/odom", false).unwrap();
    let poses =
        test_subscription::<PoseWithCovarianceStamped>(&mut robot, "/vlgloc/pose", true).unwrap();
    let t0 = Instant::now();
    let pose = 'sent: loop {
        if t0.elapsed() > Duration::from_secs(60) {
            child.kill().ok();
            panic!("no pose from the command: {}", log());
        }
        odom_pub
            .publish(odometry_msg(&f.odometry.unwrap(), stamp))
            .unwrap();
        scan_pub
            .publish(laser_scan_msg(f.scan.as_ref().unwrap(), stamp, "laser"))
            .unwrap();
        let wait = Instant::now();
        while wait.elapsed() < Duration::from_millis(500) {
            if let Ok(Some((m, _))) = poses.take() {
                break 'sent m;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    assert_eq!(pose.header.stamp, stamp);
    // SAFETY: signalling the child this test spawned.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "{status}: {}", log());
    assert!(log().contains("stopped: 1 frames, 1 poses"), "{}", log());
    // The run was streamed to Rerun as it happened: the map and the frame's estimate.
    #[cfg(feature = "rerun")]
    {
        let entities = rrd_entities(&cache.path().join("live.rrd"));
        assert!(entities.contains("/tracking/estimate"), "{entities:?}");
        assert!(entities.contains("/map/footprints"), "{entities:?}");
    }
}

/// A node on the default topics that neither seeds nav2 nor broadcasts TF.
fn plain_node(network: Network, name: &str, image_topics: Vec<String>) -> NodeOptionsLive {
    NodeOptionsLive {
        network,
        node_name: name.into(),
        topics: Topics::default(),
        seed_nav2: false,
        publish_tf: false,
        particles_published: 10,
        image_topics,
    }
}

/// Cyclone DDS's configuration for the test: the loopback interface only, no multicast,
/// discovery by unicast to 127.0.0.1's well-known participant ports (as RustDDS's
/// localhost-only discovery does).
const CYCLONE_LOOPBACK: &str = r#"<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"#;

/// Interop with an independent DDS that ROS 2 uses as middleware: a robot on Eclipse Cyclone
/// DDS (Python `cyclonedds`, `tests/fixtures/ros2_cyclone_robot.py`) publishes the demo
/// drive's scans and odometry with ROS 2's type names and topics, and reads the node's
/// `/vlgloc/pose`. The poses must be `vlgloc track`'s on the same data (scan alone).
#[test]
fn a_robot_on_cyclone_dds_gets_the_poses_vlgloc_track_gives() {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let have = std::process::Command::new(&python)
        .args(["-c", "import cyclonedds.domain"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        eprintln!(
            "skipped: {python} cannot import cyclonedds (pip install cyclonedds==11.0.1; .ci/run installs it)"
        );
        return;
    }
    const N: usize = 12;
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Scan).unwrap();
    let options = TrackingOptions {
        objective: Objective::Scan,
        ..tracking_options()
    };
    let expected = track_frames(
        "demo drive",
        &map.footprints,
        prepared.clone(),
        options.clone(),
        &as_received(&ds.frames[..N]),
        &mut |_, _| {},
    )
    .unwrap();
    let live = LiveOptions {
        odometry_wait_s: 10.0,
        ..LiveOptions::default()
    };
    let tracker = LiveTracker::new(map.footprints.clone(), prepared, options, live).unwrap();
    let net = network(2);
    let node_options = plain_node(net, "vlgloc_cyclone", vec![]);
    let stop = Arc::new(AtomicBool::new(false));
    let node = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            vlgloc::ros2::node::run(tracker, &node_options, None, None, stop, &mut |_| {})
        })
    };
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/ros2_cyclone_robot.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(&ds.dir)
        .arg(N.to_string())
        .arg(net.domain_id.to_string())
        .env("CYCLONEDDS_URI", CYCLONE_LOOPBACK)
        .output()
        .unwrap();
    stop.store(true, Ordering::Release);
    let report = node.join().unwrap().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the Cyclone robot: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let poses: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(poses.len(), N);
    assert_eq!(report.counters.frames, N);
    for (p, e) in poses.iter().zip(&expected.frames) {
        assert_eq!(p["frame_id"], "map");
        let want = e.step.pose;
        let theta = 2.0 * p["qz"].as_f64().unwrap().atan2(p["qw"].as_f64().unwrap());
        let got =
            vlgloc::geometry::Pose2::new(p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap(), theta);
        assert!(
            got.distance_m(&want) < 1e-9 && got.rotation_error_rad(&want) < 1e-9,
            "frame {}: Cyclone heard {got:?}, vlgloc track gives {want:?}",
            e.step.id
        );
    }
}

/// The camera images of `frame` (rig order), the OCR recognizer, the map's request without
/// images, and what the recognizer says of those images outside the node.
fn ocr_of(
    map: &vlgloc::map::MapDir,
    frame: &std::path::Path,
) -> (
    Vec<Vec<u8>>,
    Arc<dyn vlgloc::vlm::Recognizer>,
    vlgloc::vlm::RecognitionRequest,
    vlgloc::observation::Detections,
) {
    use vlgloc::vlm::{BackendKind, CameraImage, RecognitionRequest, RecognizerConfig};
    let jpegs: Vec<Vec<u8>> = map
        .rig
        .cameras
        .iter()
        .map(|c| std::fs::read(frame.join(format!("{}.jpg", c.name))).unwrap())
        .collect();
    let config = RecognizerConfig {
        backend: BackendKind::Ocr,
        cache_dir: None,
        ..Default::default()
    };
    let recognizer: Arc<dyn vlgloc::vlm::Recognizer> = Arc::from(config.build().unwrap());
    let template = RecognitionRequest::for_map(&map.footprints, &map.rig, vec![], &[]).unwrap();
    let mut outside = template.clone();
    outside.images = jpegs
        .iter()
        .zip(&template.cameras)
        .map(|(b, n)| CameraImage::new(n.clone(), b.clone()))
        .collect();
    let expected = vlgloc::vlm::recognize_blocking(recognizer.as_ref(), &outside)
        .unwrap()
        .detections();

    (jpegs, recognizer, template, expected)
}

/// The node recognizes the cameras itself: the demo frame's three JPEGs on CompressedImage
/// topics, recognized by the OCR backend (Debian's tesseract; skipped without it) once per
/// period however many images come, and the frame after the recognition is weighed with
/// exactly what the same recognizer says of those images outside the node.
#[test]
fn camera_images_are_recognized_in_the_node_at_most_once_a_period() {
    use vlgloc::ros2::cameras::Cameras;
    use vlgloc::ros2::msg::CompressedImage;
    if std::process::Command::new("tesseract")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("skipped: no tesseract (apt-get install tesseract-ocr tesseract-ocr-eng)");
        return;
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let map = vlgloc::map::MapDir::load(&root.join("maps/demo-store")).unwrap();
    let frame = root.join("maps/demo-store/frames/frame-01");
    let (jpegs, recognizer, template, expected) = ocr_of(&map, &frame);
    let prepared = Arc::new(
        vlgloc::localizer::PreparedMap::new(&map, &vlgloc::localizer::PrepareOptions::default())
            .unwrap(),
    );
    let live = LiveOptions {
        detections_topic: true,
        ..LiveOptions::default()
    };
    let tracker =
        LiveTracker::new(map.footprints.clone(), prepared, tracking_options(), live).unwrap();
    let cameras = Cameras::new(recognizer, template, 1000.0, 60.0, 20 << 20);
    let topics: Vec<String> = map
        .rig
        .cameras
        .iter()
        .map(|c| format!("/cameras/{}/image/compressed", c.name))
        .collect();
    let net = network(3);
    let options = plain_node(net, "vlgloc_cameras", topics.clone());
    let stop = Arc::new(AtomicBool::new(false));
    let (steps_tx, steps) = std::sync::mpsc::channel();
    let node = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            vlgloc::ros2::node::run(tracker, &options, None, Some(cameras), stop, &mut |s| {
                let _ = steps_tx.send(s.clone());
            })
        })
    };
    let mut robot = start_node(&net, "robot_cameras").unwrap();
    let image_pubs: Vec<_> = topics
        .iter()
        .map(|t| test_publisher::<CompressedImage>(&mut robot, t, false).unwrap())
        .collect();
    let scan_pub = test_publisher::<LaserScan>(&mut robot, "/scan", false).unwrap();
    let scan = vlgloc::observation::Scan::load(&frame.join("scan.json")).unwrap();
    let t0 = Instant::now();
    let mut k = 0;
    let send = |k: usize| {
        let stamp = Time::from_seconds(1.0 + 0.1 * k as f64);
        for (p, b) in image_pubs.iter().zip(&jpegs) {
            p.publish(CompressedImage {
                header: vlgloc::ros2::convert::header(stamp, "camera"),
                format: "jpeg".into(),
                data: b.clone(),
            })
            .unwrap();
        }
        scan_pub
            .publish(laser_scan_msg(&scan, stamp, "laser"))
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
    };
    let weighed = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(90),
            "no frame weighed with the recognition"
        );
        send(k);
        k += 1;
        if let Some(s) = steps
            .try_iter()
            .find(|s: &vlgloc::ros2::live::LiveStep| s.with_detections)
        {
            break s;
        }
    };
    // More images after the recognition: within the period none is recognized, and each
    // replaces the one before it.
    for k in k..k + 3 {
        send(k);
    }
    stop.store(true, Ordering::Release);
    let report = node.join().unwrap().unwrap();
    assert_eq!(weighed.detections.as_ref(), Some(&expected));
    let r = report.recognition.unwrap();
    assert_eq!(r.recognitions, 1, "{r:?}");
    assert_eq!(r.failures, 0, "{r:?}");
    assert!(
        r.images_dropped > 0,
        "images kept coming and only the newest was kept: {r:?}"
    );
}
