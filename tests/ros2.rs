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
use vlgloc::eval::drives::{TrackReport, prepare_for_tracking, track_frames};
use vlgloc::geometry::Pose2;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{PreparedMap, TrackingOptions};
use vlgloc::map::MapDir;
use vlgloc::mcl::particle_filter::FilterParams;
use vlgloc::ros2::convert::{laser_scan_msg, odometry_msg, odometry_of, scan_of};
use vlgloc::ros2::live::{LiveOptions, LiveStep, LiveTracker, OdometrySource};
use vlgloc::ros2::msg::{
    LaserScan, OccupancyGrid, Odometry, PoseWithCovarianceStamped, StringMsg, TfMessage, Time,
};
use vlgloc::ros2::node::{
    Network, NodeOptionsLive, NodeReport, Publisher, Subscription, Topics, detections_json,
    start_node, test_client, test_publisher, test_subscription, test_tf_publishers,
    wait_for_service,
};
use vlgloc::ros2::tf::transform_msg;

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

/// What `vlgloc track` gives for `frames` of the demo drive under `options`: the poses the
/// node must give from the same data and seed.
fn expected_track(
    map: &MapDir,
    prepared: &Arc<PreparedMap>,
    options: &TrackingOptions,
    frames: &[FrameRecord],
) -> TrackReport {
    track_frames(
        "demo drive",
        &map.footprints,
        prepared.clone(),
        options.clone(),
        &as_received(frames),
        &mut |_, _| {},
    )
    .unwrap()
}

/// A domain id no other test of this run uses (and, for runs whose process ids differ
/// modulo 16, no test of another run).
fn network(offset: u16) -> Network {
    assert!(offset < 8);
    Network {
        domain_id: 100 + (std::process::id() % 16) as u16 * 8 + offset,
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

/// How the robot sends its odometry.
#[derive(Clone, Copy, Debug, PartialEq)]
enum OdometryWire {
    /// `nav_msgs/Odometry` on `/odom`.
    Topic,
    /// TF only: `odom → base_footprint` on `/tf` each frame, and `base_footprint →
    /// base_link` (0.1 m straight up) once on `/tf_static`, as robot_state_publisher does.
    Tf,
}

/// The robot's odometry publishers.
enum OdometryOut {
    Topic(Publisher<Odometry>),
    /// `/tf`, and `/tf_static` kept alive (transient local: the node gets it however late).
    Tf {
        tf: Publisher<TfMessage>,
        _fixed: Box<Publisher<TfMessage>>,
    },
}

impl OdometryOut {
    fn open(robot: &mut vlgloc::ros2::node::RosNode, wire: OdometryWire) -> OdometryOut {
        match wire {
            OdometryWire::Topic => {
                OdometryOut::Topic(test_publisher::<Odometry>(robot, "/odom", false).unwrap())
            }
            OdometryWire::Tf => {
                let (tf, fixed) = test_tf_publishers(robot).unwrap();
                let up = Pose2::new(0.0, 0.0, 0.0);
                fixed
                    .publish(transform_msg(
                        "base_footprint",
                        "base_link",
                        &up,
                        0.1,
                        Time::default(),
                    ))
                    .unwrap();
                OdometryOut::Tf {
                    tf,
                    _fixed: Box::new(fixed),
                }
            }
        }
    }

    fn publish(&self, pose: &Pose2, stamp: Time) {
        match self {
            OdometryOut::Topic(p) => p.publish(odometry_msg(pose, stamp)).unwrap(),
            OdometryOut::Tf { tf, .. } => tf
                .publish(transform_msg("odom", "base_footprint", pose, 0.0, stamp))
                .unwrap(),
        }
    }
}

/// The robot in the test: its publishers, and what it hears of the node.
struct Robot {
    scan: Publisher<LaserScan>,
    odometry: OdometryOut,
    detections: Publisher<StringMsg>,
    poses: Subscription<PoseWithCovarianceStamped>,
    seeds: Subscription<PoseWithCovarianceStamped>,
    seeds_heard: usize,
}

impl Robot {
    fn new(node: &mut vlgloc::ros2::node::RosNode, odometry: OdometryWire) -> Robot {
        Robot {
            scan: test_publisher::<LaserScan>(node, "/scan", false).unwrap(),
            odometry: OdometryOut::open(node, odometry),
            detections: test_publisher::<StringMsg>(node, "/vlgloc/detections", false).unwrap(),
            poses: test_subscription::<PoseWithCovarianceStamped>(node, "/vlgloc/pose", false)
                .unwrap(),
            seeds: test_subscription::<PoseWithCovarianceStamped>(node, "/initialpose", false)
                .unwrap(),
            seeds_heard: 0,
        }
    }

    fn hear_seeds(&mut self) {
        while let Ok(Some(_)) = self.seeds.take() {
            self.seeds_heard += 1;
        }
    }

    /// Play `frames` one at a time: each frame's odometry, detections and scan, sent again
    /// until its pose comes back. Before discovery has matched the node's subscriptions a
    /// message is lost, and a repeat changes nothing (the same stamp is a duplicate, the
    /// same odometry sample the same pose). The poses.
    fn play_in_lockstep(&mut self, frames: &[FrameRecord]) -> Vec<PoseWithCovarianceStamped> {
        let mut received: Vec<PoseWithCovarianceStamped> = vec![];
        for f in frames {
            let stamp = Time::from_seconds(f.t);
            let t0 = Instant::now();
            'frame: loop {
                assert!(
                    t0.elapsed() < Duration::from_secs(60),
                    "no pose for frame {} within 60 s",
                    f.id
                );
                self.odometry.publish(&f.odometry.unwrap(), stamp);
                self.detections
                    .publish(StringMsg {
                        data: detections_json(stamp, f.detections.as_ref().unwrap()),
                    })
                    .unwrap();
                self.scan
                    .publish(laser_scan_msg(f.scan.as_ref().unwrap(), stamp, "laser"))
                    .unwrap();
                let wait = Instant::now();
                while wait.elapsed() < Duration::from_millis(500) {
                    self.hear_seeds();
                    if let Ok(Some((m, _))) = self.poses.take() {
                        assert_eq!(m.header.stamp, stamp, "a pose for another frame");
                        assert_eq!(m.header.frame_id, "map");
                        received.push(m);
                        break 'frame;
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
            }
        }
        received
    }

    /// The seeds heard, waiting up to 5 s for the first.
    fn wait_for_seeds(&mut self) -> usize {
        let t0 = Instant::now();
        while self.seeds_heard == 0 && t0.elapsed() < Duration::from_secs(5) {
            self.hear_seeds();
            std::thread::sleep(Duration::from_millis(10));
        }
        self.seeds_heard
    }
}

/// Every footprint's label, in the map's order: the text markers the node must publish.
fn footprint_labels(map: &MapDir) -> Vec<&str> {
    (map.footprints.footprints.iter())
        .map(|f| f.label.as_str())
        .collect()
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
    let expected = expected_track(&map, &prepared, &tracking_options(), &ds.frames);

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
    let mut player = Robot::new(&mut robot, OdometryWire::Topic);
    let received = player.play_in_lockstep(&ds.frames);
    let seeds_heard = player.wait_for_seeds();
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
    assert_eq!(texts, footprint_labels(&map));
    assert!(
        markers
            .markers
            .iter()
            .filter(|m| m.ns == "footprints")
            .all(|m| m.header.frame_id == "map" && m.points.first() == m.points.last())
    );
    assert_eq!(received.len(), FRAMES);
    assert_eq!(report.counters.frames, FRAMES);
    assert_poses_are(&received, &expected);
    // The drive converges within its first frames, so nav2 was seeded exactly once.
    assert!(expected.frames.iter().any(|f| f.step.converged));
    assert_eq!(report.seeds_published, 1);
    assert_eq!(seeds_heard, 1, "/initialpose heard on the wire");
}

/// The node's poses are `vlgloc track`'s, pose for pose (1e-9 m and rad), covariance too.
fn assert_poses_are(
    received: &[PoseWithCovarianceStamped],
    expected: &vlgloc::eval::drives::TrackReport,
) {
    assert_eq!(received.len(), expected.frames.len());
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
}

/// The fused node of the wire tests on `net`, on its own thread, each step sent to the
/// returned channel.
fn spawn_node(
    tracker: LiveTracker,
    options: NodeOptionsLive,
    grid: Option<vlgloc::map::OccupancyGrid>,
) -> (
    Arc<AtomicBool>,
    std::thread::JoinHandle<Result<NodeReport, vlgloc::ros2::node::NodeError>>,
    std::sync::mpsc::Receiver<LiveStep>,
) {
    let stop = Arc::new(AtomicBool::new(false));
    let (steps_tx, steps) = std::sync::mpsc::channel();
    let node = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            vlgloc::ros2::node::run(tracker, &options, grid.as_ref(), None, stop, &mut |s| {
                let _ = steps_tx.send(s.clone());
            })
        })
    };
    (stop, node, steps)
}

/// The wire tests' live options: each scan waits for the odometry and detections of its
/// stamp, which the robot sends just before it.
fn lockstep_live(odometry: OdometrySource) -> LiveOptions {
    LiveOptions {
        detections_topic: true,
        odometry_wait_s: 10.0,
        detections_wait_s: 10.0,
        odometry,
        ..LiveOptions::default()
    }
}

/// A robot that publishes no Odometry: the same drive with its odometry on TF only
/// (`odom → base_footprint` on `/tf`, `base_footprint → base_link` on `/tf_static`) gives
/// the poses the Odometry topic gives, which are `vlgloc track`'s (same data, same seed).
#[test]
fn odometry_from_tf_gives_the_poses_the_odometry_topic_gives() {
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let expected = expected_track(&map, &prepared, &tracking_options(), &ds.frames);
    let live = lockstep_live(OdometrySource::Tf {
        odom_frame: "odom".into(),
        base_frame: "base_link".into(),
    });
    let tracker =
        LiveTracker::new(map.footprints.clone(), prepared, tracking_options(), live).unwrap();
    let net = network(4);
    let options = NodeOptionsLive {
        topics: Topics {
            detections: Some("/vlgloc/detections".into()),
            ..Topics::default()
        },
        ..plain_node(net, "vlgloc_tf", vec![])
    };
    let (stop, node, _steps) = spawn_node(tracker, options, None);
    let mut robot = start_node(&net, "robot_tf").unwrap();
    let received = Robot::new(&mut robot, OdometryWire::Tf).play_in_lockstep(&ds.frames);
    stop.store(true, Ordering::Release);
    let report = node.join().unwrap().unwrap();
    assert_eq!(report.counters.frames, FRAMES);
    assert_eq!(report.counters.without_odometry, 0);
    assert_poses_are(&received, &expected);
}

/// Call `/vlgloc/reinitialize_global_localization` until a reply comes; the requests sent.
/// A reply lost to discovery still under way is asked for again: each request is answered
/// after a restart of its own.
fn call_reinitialize(robot: &mut vlgloc::ros2::node::RosNode) -> usize {
    use vlgloc::ros2::msg::{EmptyRequest, EmptyService};
    let client =
        test_client::<EmptyService>(robot, "/vlgloc/reinitialize_global_localization").unwrap();
    assert!(
        wait_for_service(robot, &client, Duration::from_secs(20)),
        "the service was not discovered"
    );
    let (mut requests, t0) = (0, Instant::now());
    loop {
        assert!(t0.elapsed() < Duration::from_secs(30), "no reply");
        let id = client.send_request(EmptyRequest::default()).unwrap();
        requests += 1;
        let wait = Instant::now();
        while wait.elapsed() < Duration::from_secs(2) {
            if let Ok(Some((got, _))) = client.receive_response()
                && got == id
            {
                return requests;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// AMCL's `reinitialize_global_localization` (`std_srvs/srv/Empty`) called by a client on
/// the wire, once the filter has converged: the reply comes after the filter has restarted
/// over the whole map, so the next pose is a global localization from that frame alone —
/// `vlgloc track` started at that frame, same seed, pose for pose — and `/diagnostics`
/// shows the restart.
#[test]
fn the_reinitialize_service_restarts_the_filter_over_the_whole_map_then_answers() {
    use vlgloc::ros2::msg::DiagnosticArray;
    const K: usize = 12;
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let fresh = track_frames(
        "demo drive from frame K",
        &map.footprints,
        prepared.clone(),
        tracking_options(),
        &as_received(&ds.frames[K..K + 1]),
        &mut |_, _| {},
    )
    .unwrap();
    let tracker = LiveTracker::new(
        map.footprints.clone(),
        prepared,
        tracking_options(),
        lockstep_live(OdometrySource::Topic),
    )
    .unwrap();
    let net = network(5);
    let options = NodeOptionsLive {
        topics: Topics {
            detections: Some("/vlgloc/detections".into()),
            ..Topics::default()
        },
        ..plain_node(net, "vlgloc_reinit", vec![])
    };
    let (stop, node, steps) = spawn_node(tracker, options, None);
    let next_step = || steps.recv_timeout(Duration::from_secs(30)).unwrap();
    let mut robot = start_node(&net, "robot_reinit").unwrap();
    let diagnostics =
        test_subscription::<DiagnosticArray>(&mut robot, "/diagnostics", false).unwrap();
    let mut player = Robot::new(&mut robot, OdometryWire::Topic);
    player.play_in_lockstep(&ds.frames[..K]);
    let mut before = next_step();
    for _ in 1..K {
        before = next_step();
    }
    assert!(
        before.step.converged && before.step.steady_frames > 3,
        "converged before the call: {:?}",
        before.step
    );

    let requests = call_reinitialize(&mut robot);
    let after = player.play_in_lockstep(&ds.frames[K..K + 1]);
    assert_poses_are(&after, &fresh);
    let next = next_step();
    assert_eq!(next.stamp, Time::from_seconds(ds.frames[K].t));
    assert_eq!(next.step.steady_frames, 1);
    assert!(!next.step.converged);
    // The operator's view: /diagnostics says so.
    let value = |d: &DiagnosticArray, key: &str| {
        d.status[0]
            .values
            .iter()
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.clone())
    };
    let t0 = Instant::now();
    let shown = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "no diagnostics of frame K"
        );
        if let Ok(Some((d, _))) = diagnostics.take()
            && value(&d, "frames") == Some((K + 1).to_string())
        {
            break d;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    stop.store(true, Ordering::Release);
    let report = node.join().unwrap().unwrap();
    assert!(report.reinitialize_calls >= 1 && report.reinitialize_calls <= requests);
    assert_eq!(report.counters.restarts, report.reinitialize_calls);
    assert_eq!(
        value(&shown, "restarts"),
        Some(report.reinitialize_calls.to_string())
    );
    assert_eq!(value(&shown, "steady frames").as_deref(), Some("1"));
    assert_eq!(value(&shown, "converged").as_deref(), Some("false"));
    assert_eq!(shown.status[0].level, 1, "{}", shown.status[0].message);
}

/// `--ros-distro humble`: a subscriber with Humble's Marker (no texture or mesh-file fields)
/// reads the footprints the node publishes, every label and closed ring.
#[test]
fn a_humble_subscriber_reads_the_footprints_in_humbles_marker_layout() {
    use vlgloc::ros2::msg::humble;
    use vlgloc::ros2::node::RosDistro;
    let ds = demo_drive();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Scan).unwrap();
    let options = TrackingOptions {
        objective: Objective::Scan,
        ..tracking_options()
    };
    let tracker = LiveTracker::new(
        map.footprints.clone(),
        prepared,
        options,
        LiveOptions::default(),
    )
    .unwrap();
    let net = network(6);
    let node_options = NodeOptionsLive {
        topics: Topics {
            distro: RosDistro::Humble,
            ..Topics::default()
        },
        ..plain_node(net, "vlgloc_humble", vec![])
    };
    let (stop, node, _) = spawn_node(tracker, node_options, None);
    let mut robot = start_node(&net, "robot_humble").unwrap();
    let markers: humble::MarkerArray = latched(&mut robot, "/vlgloc/footprints");
    stop.store(true, Ordering::Release);
    node.join().unwrap().unwrap();
    let texts: Vec<&str> = markers
        .markers
        .iter()
        .filter(|m| m.ns == "labels")
        .map(|m| m.text.as_str())
        .collect();
    assert_eq!(texts, footprint_labels(&map));
    let rings: Vec<&humble::Marker> = markers
        .markers
        .iter()
        .filter(|m| m.ns == "footprints")
        .collect();
    assert!(!rings.is_empty());
    assert!(rings.iter().all(|m| m.header.frame_id == "map"
        && m.points.len() >= 4
        && m.points.first() == m.points.last()
        && m.color.a == 1.0));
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
        .args([
            "--method",
            "mcl",
            "--particles",
            "5000",
            "--ros-distro",
            "humble",
        ])
        .arg("--prepared-cache")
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
        log().contains(&format!(
            "on domain {} (localhost only) as ROS 2 humble",
            net.domain_id
        )),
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
    let expected = expected_track(&map, &prepared, &options, &ds.frames[..N]);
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
