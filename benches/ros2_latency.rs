//! `vlgloc ros2`'s latency on the DDS wire: scan in → pose out (issue 35). A simulated drive
//! through the demo store's layout (`sim --env retail`) is played as a robot would at 10 Hz
//! scans, with odometry before each scan and detections at 1 Hz (every tenth scan), to the
//! node running in this process on the loopback interface; each `/vlgloc/pose` is matched
//! to its scan by stamp. Prints p50 / p99 / max over the frames after the first ten (the
//! global start), and how many scans the node dropped because a step was still running.
//!
//! `cargo bench --bench ros2_latency` (not criterion: the quantity is a distribution of a
//! live stream's latencies, not one call's time).

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use vlgloc::dataset::format::Dataset;
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::eval::drives::prepare_for_tracking;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::TrackingOptions;
use vlgloc::mcl::particle_filter::FilterParams;
use vlgloc::ros2::convert::{laser_scan_msg, odometry_msg};
use vlgloc::ros2::live::{LiveOptions, LiveTracker};
use vlgloc::ros2::msg::{LaserScan, Odometry, PoseWithCovarianceStamped, StringMsg, Time};
use vlgloc::ros2::node::{
    Network, NodeOptionsLive, Topics, detections_json, start_node, test_publisher,
    test_subscription,
};
use vlgloc::sim::world::Env;

const FRAMES: usize = 300;
const SCAN_PERIOD: Duration = Duration::from_millis(100);
const PARTICLES: usize = 50_000;

/// The drive, and the node on it running on its own thread.
fn start() -> (
    tempfile::TempDir,
    Dataset,
    Network,
    Arc<AtomicBool>,
    std::thread::JoinHandle<Result<vlgloc::ros2::node::NodeReport, vlgloc::ros2::node::NodeError>>,
) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("retail");
    simulate(&SimParams::new(Env::Retail, 0, FRAMES), &dir, None).unwrap();
    let ds = Dataset::load(&dir).unwrap();
    let (map, prepared) = prepare_for_tracking(&ds, Objective::Fused).unwrap();
    let tracking = TrackingOptions {
        objective: Objective::Fused,
        filter: FilterParams {
            initial_particles: PARTICLES,
            max_particles: PARTICLES,
            ..Default::default()
        },
        ..Default::default()
    };
    let live = LiveOptions {
        detections_topic: true,
        ..LiveOptions::default()
    };
    let tracker = LiveTracker::new(map.footprints.clone(), prepared, tracking, live).unwrap();
    let net = Network {
        domain_id: 200 + (std::process::id() % 30) as u16,
        localhost_only: true,
    };
    let options = NodeOptionsLive {
        network: net,
        node_name: "vlgloc_bench".into(),
        topics: Topics {
            detections: Some("/vlgloc/detections".into()),
            ..Topics::default()
        },
        seed_nav2: false,
        publish_tf: false,
        particles_published: 500,
        image_topics: vec![],
    };
    let stop = Arc::new(AtomicBool::new(false));
    let node = {
        let (stop, options) = (stop.clone(), options.clone());
        std::thread::spawn(move || {
            vlgloc::ros2::node::run(tracker, &options, None, None, stop, &mut |_| {})
        })
    };
    (tmp, ds, net, stop, node)
}

/// Play the drive at 10 Hz; the latency of each pose received, by frame index.
fn play(ds: &Dataset, net: &Network) -> Vec<(usize, f64)> {
    let mut robot = start_node(net, "robot").unwrap();
    let scan_pub = test_publisher::<LaserScan>(&mut robot, "/scan", true).unwrap();
    let odom_pub = test_publisher::<Odometry>(&mut robot, "/odom", true).unwrap();
    let det_pub = test_publisher::<StringMsg>(&mut robot, "/vlgloc/detections", false).unwrap();
    let poses =
        test_subscription::<PoseWithCovarianceStamped>(&mut robot, "/vlgloc/pose", false).unwrap();
    // Discovery first: a few seconds of nothing, so the first scans are not lost to it.
    std::thread::sleep(Duration::from_secs(3));

    let mut sent: HashMap<Time, Instant> = HashMap::new();
    let mut latency_ms: Vec<(usize, f64)> = vec![];
    let start = Instant::now();
    let mut index_of: HashMap<Time, usize> = HashMap::new();
    let drain = |sent: &HashMap<Time, Instant>,
                 index_of: &HashMap<Time, usize>,
                 latency_ms: &mut Vec<(usize, f64)>| {
        while let Ok(Some((m, _))) = poses.take() {
            if let Some(t) = sent.get(&m.header.stamp) {
                latency_ms.push((index_of[&m.header.stamp], t.elapsed().as_secs_f64() * 1e3));
            }
        }
    };
    for (i, f) in ds.frames.iter().enumerate() {
        let due = start + SCAN_PERIOD * i as u32;
        while Instant::now() < due {
            drain(&sent, &index_of, &mut latency_ms);
            std::thread::sleep(Duration::from_millis(1));
        }
        // The drive's own clock is ~1 s a frame; the stamps say 10 Hz, as the robot would.
        let stamp = Time::from_seconds(1.0 + 0.1 * i as f64);
        odom_pub
            .publish(odometry_msg(&f.odometry.unwrap(), stamp))
            .unwrap();
        if i % 10 == 0 {
            det_pub
                .publish(StringMsg {
                    data: detections_json(stamp, f.detections.as_ref().unwrap()),
                })
                .unwrap();
        }
        index_of.insert(stamp, i);
        sent.insert(stamp, Instant::now());
        scan_pub
            .publish(laser_scan_msg(f.scan.as_ref().unwrap(), stamp, "laser"))
            .unwrap();
    }
    let end = Instant::now() + Duration::from_secs(3);
    while Instant::now() < end {
        drain(&sent, &index_of, &mut latency_ms);
        std::thread::sleep(Duration::from_millis(2));
    }
    latency_ms
}

fn main() {
    let (_tmp, ds, net, stop, node) = start();
    let latency_ms = play(&ds, &net);
    stop.store(true, Ordering::Release);
    let report = node.join().unwrap().unwrap();
    let mut after: Vec<f64> = latency_ms
        .iter()
        .filter(|(i, _)| *i >= 10)
        .map(|(_, l)| *l)
        .collect();
    after.sort_by(f64::total_cmp);
    let q = |p: f64| after[((after.len() - 1) as f64 * p).round() as usize];
    println!(
        "ros2 latency, scan in → pose out: {} scans at 10 Hz, detections at 1 Hz, {PARTICLES} particles (vs), demo store layout",
        FRAMES
    );
    println!(
        "  poses {} ({} after the first 10 frames); p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        latency_ms.len(),
        after.len(),
        q(0.5),
        q(0.99),
        after.last().copied().unwrap_or(f64::NAN)
    );
    for (what, with) in [("with detections", true), ("scan only", false)] {
        let mut v: Vec<f64> = latency_ms
            .iter()
            .filter(|(i, _)| *i >= 10 && (i % 10 == 0) == with)
            .map(|(_, l)| *l)
            .collect();
        v.sort_by(f64::total_cmp);
        if let (Some(mid), Some(max)) = (v.get(v.len() / 2), v.last()) {
            println!(
                "  {what}: {} poses, p50 {mid:.1} ms, max {max:.1} ms",
                v.len()
            );
        }
    }
    println!(
        "  node: {} frames stepped, {} scans dropped behind a running step, {} without odometry",
        report.counters.frames, report.counters.scans_dropped, report.counters.without_odometry
    );
}
