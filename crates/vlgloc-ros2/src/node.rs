//! The node on the DDS wire (RustDDS through `ros2-client`, the RTPS that ROS 2's own
//! middlewares speak): topics `rt/…`, types `pkg::msg::dds_::Type_`, ROS's QoS profiles.
//!
//! One thread runs the node's spinner (the ROS graph); the caller's thread takes what the
//! subscriptions hold every [`POLL_MS`] ms, feeds [`LiveTracker`], publishes each step and
//! the diagnostics once a second, until `stop` is set. What waits is bounded twice over:
//! the subscriptions keep the last few samples (QoS history), and the tracker keeps one
//! waiting scan.
//!
//! Besides the topics, one service: AMCL's `reinitialize_global_localization`
//! (`std_srvs/srv/Empty`, [`Topics::reinitialize`]), answered once the filter has restarted
//! over the whole map. Its requests and replies go on `rq/…Request` and `rr/…Reply` in the
//! "enhanced" request/reply mapping of DDS-RPC, the one ROS 2's default middleware
//! (`rmw_fastrtps_cpp`) speaks.
//!
//! The environment ROS 2 nodes honour is honoured here ([`Network::from_env`]):
//! `ROS_DOMAIN_ID`, and `ROS_LOCALHOST_ONLY=1` or `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`,
//! which keep every packet, discovery included, on the loopback interface (RustDDS reads
//! neither, so they are given to its participant builder).

use crate::cameras::{Cameras, RecognitionStats, compressed_bytes, raw_to_jpeg};
use crate::convert::{
    covariance_of, footprint_markers, header, laser_scan_msg, occupancy_grid_msg, pose_msg,
    pose_with_covariance_msg, pose2_of,
};
use crate::live::{
    Input, LiveCounters, LiveStep, LiveTracker, Nav2Seeder, OdometrySource, relative,
};
use crate::msg::{
    CompressedImage, DiagnosticArray, DiagnosticStatus, Empty, EmptyResponse, EmptyService, Image,
    KeyValue, LaserScan, MarkerArray, Odometry, PoseArray, PoseWithCovarianceStamped, RosService,
    RosType, StringMsg, TfMessage, Time, Transform, TransformStamped, humble,
};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile, Server,
    ServiceMapping, ServiceTypeName,
    qos::{Durability, History, WhenFull},
};
use serde::{Serialize, de::DeserializeOwned};

/// A ROS 2 node (`ros2-client`'s), as [`start_node`] gives it, and its publishers,
/// subscriptions and service clients (for tests and tools).
pub use ros2_client::{Client as RosClient, Node as RosNode, Publisher, Subscription};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use vlgloc_core::map::{FootprintMap, OccupancyGrid};
use vlgloc_core::observation::Detections;

/// How often the subscriptions are read, ms (the most a message waits before the tracker
/// sees it).
pub const POLL_MS: u64 = 5;

/// Errors of the node, each naming the topic or setting.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("DDS: {0}")]
    Dds(String),
    #[error("topic {topic}: {why}")]
    Topic { topic: String, why: String },
    #[error("{0}")]
    Tracking(#[from] vlgloc_core::Error),
}

fn dds(e: impl std::fmt::Display) -> NodeError {
    NodeError::Dds(e.to_string())
}

/// Which network the node uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Network {
    pub domain_id: u16,
    /// Every packet on 127.0.0.1 only.
    pub localhost_only: bool,
}

impl Network {
    /// From ROS 2's environment: `ROS_DOMAIN_ID` (default 0), `ROS_LOCALHOST_ONLY=1` or
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`.
    pub fn from_env() -> Result<Network, NodeError> {
        let domain_id = match std::env::var("ROS_DOMAIN_ID") {
            Ok(s) if !s.trim().is_empty() => s
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| {
                    NodeError::Dds(format!("ROS_DOMAIN_ID={s:?}: expected a domain id 0–232"))
                })?,
            _ => 0,
        };
        let localhost_only = std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1")
            || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .is_ok_and(|v| v.trim().eq_ignore_ascii_case("LOCALHOST"));
        Ok(Network {
            domain_id,
            localhost_only,
        })
    }

    /// A ROS 2 context (one DDS participant) on this network.
    pub fn context(&self) -> Result<Context, NodeError> {
        let mut b = rustdds::DomainParticipantBuilder::new(self.domain_id);
        if self.localhost_only {
            b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let dp = b.build().map_err(dds)?;
        Context::from_domain_participant(dp).map_err(dds)
    }
}

/// The ROS 2 distribution whose message layouts the node speaks where distributions
/// differ: only `visualization_msgs/Marker` (the footprints), which Iron extended with
/// texture and mesh-file fields under the same type name. Everything else the node speaks
/// is alike from Humble to Jazzy and later.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RosDistro {
    /// Humble's layouts (Foxy's and Galactic's too): [`humble::Marker`].
    Humble,
    /// Iron's and later's (Jazzy, Kilted, Lyrical, Rolling): [`crate::msg::Marker`].
    #[default]
    Jazzy,
}

impl RosDistro {
    /// The layouts of the distribution `ROS_DISTRO` names (`humble`, `jazzy`, …), if known.
    pub fn from_ros_distro(name: &str) -> Option<RosDistro> {
        match name.trim().to_ascii_lowercase().as_str() {
            "foxy" | "galactic" | "humble" => Some(RosDistro::Humble),
            "iron" | "jazzy" | "kilted" | "lyrical" | "rolling" => Some(RosDistro::Jazzy),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RosDistro::Humble => "humble",
            RosDistro::Jazzy => "jazzy",
        }
    }
}

/// The topics and frames the node uses (defaults as nav2 names them).
#[derive(Clone, Debug, PartialEq)]
pub struct Topics {
    pub scan: String,
    pub odometry: String,
    /// `std_msgs/String` holding vlgloc's detections JSON (`{"cameras": [[…], …]}`).
    pub detections: Option<String>,
    pub initial_pose: String,
    pub pose: String,
    pub particles: String,
    pub map: String,
    /// The labeled footprints as a MarkerArray (transient local).
    pub footprints: String,
    pub diagnostics: String,
    /// AMCL's `reinitialize_global_localization`: the `std_srvs/srv/Empty` service of this
    /// name, and a `std_msgs/Empty` topic of the same name (for middlewares whose service
    /// mapping differs, e.g. `rmw_cyclonedds_cpp`'s).
    pub reinitialize: String,
    pub map_frame: String,
    /// The odometry frame: the child of the `map → odom` transform `--publish-tf` broadcasts.
    pub odom_frame: String,
    /// The robot's frame (the odometry's child with `--odom-tf`: [`OdometrySource::Tf`]
    /// holds the frames the tracker follows).
    pub base_frame: String,
    /// The message layouts of this distribution where they differ (the footprints' Marker).
    pub distro: RosDistro,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            scan: "/scan".into(),
            odometry: "/odom".into(),
            detections: None,
            initial_pose: "/initialpose".into(),
            pose: "/vlgloc/pose".into(),
            particles: "/vlgloc/particlecloud".into(),
            map: "/map".into(),
            footprints: "/vlgloc/footprints".into(),
            diagnostics: "/diagnostics".into(),
            reinitialize: "/vlgloc/reinitialize_global_localization".into(),
            map_frame: "map".into(),
            odom_frame: "odom".into(),
            base_frame: "base_link".into(),
            distro: RosDistro::default(),
        }
    }
}

/// What the node does besides publishing its pose.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeOptionsLive {
    pub network: Network,
    pub node_name: String,
    pub topics: Topics,
    /// Publish `/initialpose` when converged and not split ([`Nav2Seeder`]).
    pub seed_nav2: bool,
    /// Broadcast `map → odom` on `/tf`, as AMCL does.
    pub publish_tf: bool,
    /// Particles in each `PoseArray`.
    pub particles_published: usize,
    /// One image topic per camera, in rig order: `sensor_msgs/CompressedImage` when the name
    /// ends in `/compressed` (image_transport's convention), else `sensor_msgs/Image`.
    pub image_topics: Vec<String>,
}

/// How the run went, when it stops.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NodeReport {
    pub counters: LiveCounters,
    pub poses_published: usize,
    pub seeds_published: usize,
    /// Requests to the reinitialize service, each answered after the restart.
    pub reinitialize_calls: usize,
    pub messages_refused: usize,
    /// The cameras' recognition, when the node recognized images.
    pub recognition: Option<RecognitionStats>,
}

/// A topic name as ROS names it (`/a/b` → namespace `/a`, base `b`).
fn ros_name(topic: &str) -> Result<Name, NodeError> {
    let t = topic.trim();
    let (ns, base) = match t.rfind('/') {
        Some(0) => ("/", &t[1..]),
        Some(i) => (&t[..i], &t[i + 1..]),
        None => ("/", t),
    };
    Name::new(ns, base).map_err(|e| NodeError::Topic {
        topic: topic.into(),
        why: format!("not a ROS topic name: {e:?}"),
    })
}

/// Sensor data (REP 2003 / rclcpp's SensorDataQoS): best effort, volatile, the last few.
fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 5 })
}

/// Reliable, volatile, the last few (poses, `/initialpose`, commands).
fn reliable_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Reliable and transient local: late joiners (RViz, Foxglove, nav2) get the last one.
fn latched_qos() -> QosProfile {
    reliable_qos()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// tf2's listeners and broadcasters on `/tf` (`DynamicListenerQoS`): reliable, volatile,
/// the last 100.
fn tf_qos() -> QosProfile {
    reliable_qos().history(History::KeepLast { depth: 100 })
}

/// tf2's listener on `/tf_static` (`StaticListenerQoS`): reliable, transient local (every
/// static broadcaster's message, however late the node joins), the last 100.
fn tf_static_qos() -> QosProfile {
    tf_qos().durability(Durability::TransientLocal)
}

/// An error of creating `topic`'s DDS entities.
fn topic_error(topic: &str) -> impl Fn(ros2_client::CreateError) -> NodeError + '_ {
    move |e| NodeError::Topic {
        topic: topic.into(),
        why: e.to_string(),
    }
}

/// `topic` with `M`'s ROS type name and `qos`.
fn ros_topic<M: RosType>(
    node: &mut Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<rustdds::Topic, NodeError> {
    node.create_topic(
        &ros_name(topic)?,
        MessageTypeName::new(M::PACKAGE, M::NAME),
        qos,
    )
    .map_err(topic_error(topic))
}

fn publisher<M: RosType + Serialize>(
    node: &mut Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<Publisher<M>, NodeError> {
    let t = ros_topic::<M>(node, topic, qos)?;
    node.create_publisher::<M>(&t, None)
        .map_err(topic_error(topic))
}

fn subscription<M: RosType + DeserializeOwned + 'static>(
    node: &mut Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<Subscription<M>, NodeError> {
    let t = ros_topic::<M>(node, topic, qos)?;
    node.create_subscription::<M>(&t, None)
        .map_err(topic_error(topic))
}

/// The server of service `S` named `name`, with ROS's service QoS (reliable, volatile, the
/// last 10: `rmw_qos_profile_services_default`) and the enhanced request/reply mapping.
fn server<S: RosService>(
    node: &mut Node,
    name: &str,
) -> Result<Server<S::Request, S::Response>, NodeError> {
    node.create_server::<S::Request, S::Response>(
        ServiceMapping::Enhanced,
        &ros_name(name)?,
        &ServiceTypeName::new(S::PACKAGE, S::NAME),
        reliable_qos(),
        reliable_qos(),
    )
    .map_err(topic_error(name))
}

/// A node with its spinner running on a thread of its own (stopped when dropped).
pub fn start_node(network: &Network, name: &str) -> Result<Node, NodeError> {
    let ctx = network.context()?;
    let (ns, base) = match name.rfind('/') {
        Some(i) if i > 0 => (&name[..i], &name[i + 1..]),
        _ => ("/", name.trim_start_matches('/')),
    };
    let mut node = ctx
        .new_node(
            NodeName::new(ns, base)
                .map_err(|e| NodeError::Dds(format!("node name {name:?}: {e:?}")))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(dds)?;
    let spinner = node.spinner().map_err(dds)?;
    std::thread::Builder::new()
        .name("ros2-spin".into())
        .spawn(move || smol::block_on(spinner.spin()))
        .map_err(dds)?;
    Ok(node)
}

enum ImageSubscription {
    Compressed(Subscription<CompressedImage>),
    Raw(Subscription<Image>),
}

/// Where the odometry is heard.
enum OdometryInput {
    Topic(Subscription<Odometry>),
    /// `/tf` and `/tf_static` (boxed: the variants the same size).
    Tf {
        tf: Subscription<TfMessage>,
        fixed: Box<Subscription<TfMessage>>,
    },
}

struct Inputs {
    images: Vec<ImageSubscription>,
    scan: Subscription<LaserScan>,
    odometry: OdometryInput,
    detections: Option<Subscription<StringMsg>>,
    initial_pose: Subscription<PoseWithCovarianceStamped>,
    reinitialize: Subscription<Empty>,
    reinitialize_service: Server<crate::msg::EmptyRequest, EmptyResponse>,
}

/// The footprints' publisher, in the distribution's Marker layout.
enum FootprintsPublisher {
    Jazzy(Publisher<MarkerArray>),
    Humble(Publisher<humble::MarkerArray>),
}

impl FootprintsPublisher {
    fn open(node: &mut Node, topic: &str, distro: RosDistro) -> Result<Self, NodeError> {
        Ok(match distro {
            RosDistro::Jazzy => FootprintsPublisher::Jazzy(publisher(node, topic, &latched_qos())?),
            RosDistro::Humble => {
                FootprintsPublisher::Humble(publisher(node, topic, &latched_qos())?)
            }
        })
    }

    fn publish(&self, markers: MarkerArray) -> Result<(), NodeError> {
        match self {
            FootprintsPublisher::Jazzy(p) => p.publish(markers).map_err(dds),
            FootprintsPublisher::Humble(p) => p.publish(markers.into()).map_err(dds),
        }
    }
}

struct Outputs {
    pose: Publisher<PoseWithCovarianceStamped>,
    particles: Publisher<PoseArray>,
    diagnostics: Publisher<DiagnosticArray>,
    initial_pose: Option<Publisher<PoseWithCovarianceStamped>>,
    tf: Option<Publisher<TfMessage>>,
    /// Kept alive: transient local, for late joiners.
    _map: Option<Publisher<crate::msg::OccupancyGrid>>,
    _footprints: FootprintsPublisher,
}

/// Everything waiting on the subscriptions, as inputs (a message that does not parse is
/// counted and skipped).
fn drain(inputs: &Inputs, refused: &mut usize) -> Vec<Input> {
    let mut out = vec![];
    match &inputs.odometry {
        OdometryInput::Topic(s) => {
            while let Ok(Some((m, _))) = s.take() {
                out.push(Input::Odometry(Box::new(m)));
            }
        }
        OdometryInput::Tf { tf, fixed } => {
            // The fixed links first: a moving link heard with them reaches the base frame.
            while let Ok(Some((m, _))) = fixed.take() {
                out.push(Input::TfStatic(m));
            }
            while let Ok(Some((m, _))) = tf.take() {
                out.push(Input::Tf(m));
            }
        }
    }
    if let Some(d) = &inputs.detections {
        while let Ok(Some((m, _))) = d.take() {
            match detections_of(&m.data) {
                Some((t, d)) => out.push(Input::Detections(t, d)),
                None => *refused += 1,
            }
        }
    }
    while let Ok(Some((m, _))) = inputs.scan.take() {
        out.push(Input::Scan(m));
    }
    while let Ok(Some((m, _))) = inputs.initial_pose.take() {
        out.push(Input::InitialPose(
            pose2_of(&m.pose.pose),
            covariance_of(&m.pose.covariance),
        ));
    }
    while let Ok(Some(_)) = inputs.reinitialize.take() {
        out.push(Input::Reinitialize);
    }
    out
}

/// The newest image of each camera into `cameras` (a raw image that cannot be encoded is
/// counted as refused).
fn drain_images(inputs: &Inputs, cameras: &mut Cameras, now: f64, refused: &mut usize) {
    let max = cameras.max_image_bytes();
    for (i, sub) in inputs.images.iter().enumerate() {
        match sub {
            ImageSubscription::Compressed(s) => {
                while let Ok(Some((m, _))) = s.take() {
                    cameras.image(i, m.header.stamp, compressed_bytes(&m), now);
                }
            }
            ImageSubscription::Raw(s) => {
                while let Ok(Some((m, _))) = s.take() {
                    match raw_to_jpeg(&m, max) {
                        Ok(b) => cameras.image(i, m.header.stamp, b, now),
                        Err(_) => *refused += 1,
                    }
                }
            }
        }
    }
}

/// The detections topic's JSON: `{"stamp": {"sec": …, "nanosec": …}, "cameras": [[…]]}`
/// (the stamp of the images; vlgloc's detections format otherwise).
pub fn detections_json(stamp: Time, d: &Detections) -> String {
    let mut v = serde_json::to_value(d).unwrap_or_default();
    v["stamp"] = serde_json::json!({"sec": stamp.sec, "nanosec": stamp.nanosec});
    v.to_string()
}

fn detections_of(text: &str) -> Option<(Time, Detections)> {
    let mut v: serde_json::Value = serde_json::from_str(text).ok()?;
    let stamp = v.get("stamp").and_then(|s| {
        Some(Time {
            sec: s.get("sec")?.as_i64()? as i32,
            nanosec: s.get("nanosec")?.as_u64()? as u32,
        })
    })?;
    v.as_object_mut()?.remove("stamp");
    let d: Detections = serde_json::from_value(v).ok()?;
    Some((stamp, d))
}

/// The node's subscriptions and its service.
fn open_inputs(
    node: &mut Node,
    o: &NodeOptionsLive,
    odometry: &OdometrySource,
) -> Result<Inputs, NodeError> {
    let t = &o.topics;
    let newest = sensor_qos().history(History::KeepLast { depth: 1 });
    let mut images = vec![];
    for topic in &o.image_topics {
        images.push(if topic.trim_end_matches('/').ends_with("/compressed") {
            ImageSubscription::Compressed(subscription(node, topic, &newest)?)
        } else {
            ImageSubscription::Raw(subscription(node, topic, &newest)?)
        });
    }
    Ok(Inputs {
        images,
        scan: subscription(node, &t.scan, &sensor_qos())?,
        odometry: match odometry {
            OdometrySource::Topic => {
                OdometryInput::Topic(subscription(node, &t.odometry, &sensor_qos())?)
            }
            OdometrySource::Tf { .. } => OdometryInput::Tf {
                tf: subscription(node, "/tf", &tf_qos())?,
                fixed: Box::new(subscription(node, "/tf_static", &tf_static_qos())?),
            },
        },
        detections: match &t.detections {
            Some(d) => Some(subscription(node, d, &reliable_qos())?),
            None => None,
        },
        initial_pose: subscription(node, &t.initial_pose, &reliable_qos())?,
        reinitialize: subscription(node, &t.reinitialize, &reliable_qos())?,
        reinitialize_service: server::<EmptyService>(node, &t.reinitialize)?,
    })
}

/// The node's publishers, the map and the footprints published (latched).
fn open_outputs(
    node: &mut Node,
    o: &NodeOptionsLive,
    grid: Option<&OccupancyGrid>,
    footprints: &FootprintMap,
) -> Result<Outputs, NodeError> {
    let t = &o.topics;
    let map = match grid {
        Some(g) => {
            let p = publisher(node, &t.map, &latched_qos())?;
            let stamp = Time::from_seconds(now_epoch_s());
            p.publish(occupancy_grid_msg(g, stamp)).map_err(dds)?;
            Some(p)
        }
        None => None,
    };
    let markers = FootprintsPublisher::open(node, &t.footprints, t.distro)?;
    let stamp = Time::from_seconds(now_epoch_s());
    markers.publish(footprint_markers(footprints, stamp, &t.map_frame))?;
    Ok(Outputs {
        pose: publisher(node, &t.pose, &latched_qos())?,
        particles: publisher(node, &t.particles, &sensor_qos())?,
        diagnostics: publisher(node, &t.diagnostics, &reliable_qos())?,
        initial_pose: if o.seed_nav2 {
            Some(publisher(node, &t.initial_pose, &reliable_qos())?)
        } else {
            None
        },
        tf: if o.publish_tf {
            Some(publisher(node, "/tf", &tf_qos())?)
        } else {
            None
        },
        _map: map,
        _footprints: markers,
    })
}

/// Answer every request to the reinitialize service, each once the filter has restarted
/// over the whole map.
fn serve_reinitialize(
    inputs: &Inputs,
    tracker: &mut LiveTracker,
    now: f64,
    report: &mut NodeReport,
) -> Result<(), NodeError> {
    while let Ok(Some((id, _))) = inputs.reinitialize_service.receive_request() {
        tracker.hear(Input::Reinitialize, now)?;
        report.reinitialize_calls += 1;
        inputs
            .reinitialize_service
            .send_response(id, EmptyResponse::default())
            .map_err(dds)?;
    }
    Ok(())
}

fn now_epoch_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Run the node until `stop` is set; `on_step` sees every step after it is published.
/// `cameras`: the recognizer of `options.image_topics`' images (one per camera).
pub fn run(
    mut tracker: LiveTracker,
    options: &NodeOptionsLive,
    grid: Option<&OccupancyGrid>,
    mut cameras: Option<Cameras>,
    stop: Arc<AtomicBool>,
    on_step: &mut dyn FnMut(&LiveStep),
) -> Result<NodeReport, NodeError> {
    if let Some(c) = &cameras
        && c.camera_count() != options.image_topics.len()
    {
        return Err(NodeError::Topic {
            topic: options.image_topics.join(","),
            why: format!(
                "{} image topics for a rig of {} cameras: one topic per camera, in rig order",
                options.image_topics.len(),
                c.camera_count()
            ),
        });
    }
    let mut node = start_node(&options.network, &options.node_name)?;
    let inputs = open_inputs(&mut node, options, &tracker.options().odometry)?;
    let outputs = open_outputs(&mut node, options, grid, tracker.footprints())?;
    let clock = Instant::now();
    let mut report = NodeReport::default();
    let mut seeder = Nav2Seeder::default();
    let mut last_odometry = None;
    let mut last_diagnostics = f64::NEG_INFINITY;
    let mut last_step: Option<LiveStep> = None;
    while !stop.load(Ordering::Acquire) {
        let now = clock.elapsed().as_secs_f64();
        if let Some(c) = cameras.as_mut() {
            drain_images(&inputs, c, now, &mut report.messages_refused);
            if let Some((stamp, d)) = c.poll(now) {
                tracker.hear(Input::Detections(stamp, d), now)?;
            }
        }
        for input in drain(&inputs, &mut report.messages_refused) {
            if let Input::InitialPose(p, _) = &input {
                seeder.given(*p, last_odometry);
            }
            tracker.hear(input, now)?;
        }
        serve_reinitialize(&inputs, &mut tracker, now, &mut report)?;
        match tracker.poll(now)? {
            Some(step) => {
                last_odometry = step.odometry.or(last_odometry);
                publish_step(&tracker, &outputs, options, &step, &mut seeder, &mut report)?;
                on_step(&step);
                last_step = Some(step);
            }
            None => std::thread::sleep(Duration::from_millis(POLL_MS)),
        }
        if now - last_diagnostics >= 1.0 {
            last_diagnostics = now;
            let d = diagnostics(
                &tracker,
                last_step.as_ref(),
                cameras.as_ref(),
                &report,
                options,
                now,
            );
            outputs.diagnostics.publish(d).map_err(dds)?;
        }
    }
    report.counters = tracker.counters().clone();
    report.recognition = cameras.map(|c| c.stats().clone());
    Ok(report)
}

fn publish_step(
    tracker: &LiveTracker,
    out: &Outputs,
    o: &NodeOptionsLive,
    s: &LiveStep,
    seeder: &mut Nav2Seeder,
    report: &mut NodeReport,
) -> Result<(), NodeError> {
    let frame = &o.topics.map_frame;
    let pose = pose_with_covariance_msg(s.stamp, frame, &s.step.pose, &s.step.covariance);
    out.pose.publish(pose.clone()).map_err(dds)?;
    report.poses_published += 1;
    let poses = tracker
        .session()
        .particles_sample(o.particles_published)
        .into_iter()
        .map(|(p, _)| {
            pose_msg(&vlgloc_core::Pose2::new(
                p.x as f64,
                p.y as f64,
                p.theta as f64,
            ))
        })
        .collect();
    out.particles
        .publish(PoseArray {
            header: header(s.stamp, frame),
            poses,
        })
        .map_err(dds)?;
    if let Some(p) = &out.initial_pose
        && seeder.should_seed(&s.step, s.odometry)
    {
        p.publish(pose).map_err(dds)?;
        report.seeds_published += 1;
    }
    if let (Some(tf), Some(odom)) = (&out.tf, s.odometry) {
        // map → odom = map → base ∘ (odom → base)⁻¹.
        let map_odom = s
            .step
            .pose
            .compose(&relative(&odom, &vlgloc_core::Pose2::new(0.0, 0.0, 0.0)));
        let p = pose_msg(&map_odom);
        tf.publish(TfMessage {
            transforms: vec![TransformStamped {
                header: header(s.stamp, frame),
                child_frame_id: o.topics.odom_frame.clone(),
                transform: Transform {
                    translation: p.position,
                    rotation: p.orientation,
                },
            }],
        })
        .map_err(dds)?;
    }
    Ok(())
}

fn diagnostics(
    tracker: &LiveTracker,
    last: Option<&LiveStep>,
    cameras: Option<&Cameras>,
    report: &NodeReport,
    o: &NodeOptionsLive,
    now: f64,
) -> DiagnosticArray {
    let stale = tracker.stale(now);
    let c = tracker.counters();
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    let mut values = vec![
        kv("frames", c.frames.to_string()),
        kv("scans dropped", c.scans_dropped.to_string()),
        kv("duplicate scans", c.duplicates.to_string()),
        kv("scans back in time", c.back_in_time.to_string()),
        kv("detections dropped", c.detections_dropped.to_string()),
        kv("frames without odometry", c.without_odometry.to_string()),
        kv("messages refused", report.messages_refused.to_string()),
        kv("restarts", c.restarts.to_string()),
    ];
    if let OdometrySource::Tf {
        odom_frame,
        base_frame,
    } = &tracker.options().odometry
    {
        values.push(kv(
            &format!("tf from {odom_frame} not reaching {base_frame}"),
            c.tf_unresolved.to_string(),
        ));
    }
    if let Some(s) = last {
        values.extend([
            kv("converged", s.step.converged.to_string()),
            kv("split", s.step.split.to_string()),
            kv("steady frames", s.step.steady_frames.to_string()),
            kv("particles", s.step.particles.to_string()),
            kv("with detections", s.with_detections.to_string()),
            kv("step ms", format!("{:.1}", s.step.time_ms)),
        ]);
    }
    if let Some(c) = cameras {
        let r = c.stats();
        values.extend([
            kv("recognitions", r.recognitions.to_string()),
            kv("recognition failures", r.failures.to_string()),
            kv("images dropped", r.images_dropped.to_string()),
            kv(
                "last recognition s",
                r.last_latency_s.map_or("—".into(), |s| format!("{s:.2}")),
            ),
        ]);
        if let Some(e) = &r.last_error {
            values.push(kv("last recognition error", e.clone()));
        }
        for &i in &r.stale_cameras {
            values.push(kv(
                &format!("camera {i} stale"),
                "recognition waits for its image".into(),
            ));
        }
    }
    for (stream, silent) in &stale {
        values.push(kv(
            &format!("{} stale", stream.name()),
            silent.map_or("never heard".into(), |s| format!("silent for {s:.1} s")),
        ));
    }
    let (level, message) = match (last, stale.is_empty()) {
        (_, false) => (
            1,
            format!(
                "carrying on without: {}",
                stale
                    .iter()
                    .map(|(s, _)| s.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ),
        (Some(s), true) if s.step.converged => (0, "converged".to_string()),
        (Some(s), true) if s.step.split => (1, "split between places".to_string()),
        (Some(_), true) => (1, "not converged".to_string()),
        (None, true) => (1, "waiting for a scan".to_string()),
    };
    DiagnosticArray {
        header: header(Time::from_seconds(now_epoch_s()), &o.topics.map_frame),
        status: vec![DiagnosticStatus {
            level,
            name: format!("{}: localization", o.node_name),
            message,
            hardware_id: String::new(),
            values,
        }],
    }
}

/// For tests and tools: publish a drive's scan as the robot would.
pub fn laser_scan(s: &vlgloc_core::observation::Scan, stamp: Time) -> LaserScan {
    laser_scan_msg(s, stamp, "base_laser")
}

/// A publisher of `M` on `topic` with sensor QoS (scans, odometry) or reliable.
pub fn test_publisher<M: RosType + Serialize>(
    node: &mut Node,
    topic: &str,
    sensor: bool,
) -> Result<Publisher<M>, NodeError> {
    publisher(
        node,
        topic,
        &if sensor { sensor_qos() } else { reliable_qos() },
    )
}

/// A robot's TF broadcasters with tf2's QoS: `/tf` (reliable, volatile, the last 100) and
/// `/tf_static` (reliable, transient local, the last one: `StaticBroadcasterQoS`).
pub fn test_tf_publishers(
    node: &mut Node,
) -> Result<(Publisher<TfMessage>, Publisher<TfMessage>), NodeError> {
    Ok((
        publisher(node, "/tf", &tf_qos())?,
        publisher(node, "/tf_static", &latched_qos())?,
    ))
}

/// A client of service `S` named `name` (ROS's service QoS, the enhanced mapping).
pub fn test_client<S: RosService>(
    node: &mut Node,
    name: &str,
) -> Result<RosClient<S::Request, S::Response>, NodeError> {
    node.create_client::<S::Request, S::Response>(
        ServiceMapping::Enhanced,
        &ros_name(name)?,
        &ServiceTypeName::new(S::PACKAGE, S::NAME),
        reliable_qos(),
        reliable_qos(),
    )
    .map_err(topic_error(name))
}

/// A subscription to `M` on `topic`, reliable and transient local when `latched`.
pub fn test_subscription<M: RosType + DeserializeOwned + 'static>(
    node: &mut Node,
    topic: &str,
    latched: bool,
) -> Result<Subscription<M>, NodeError> {
    subscription(
        node,
        topic,
        &if latched {
            latched_qos()
        } else {
            reliable_qos()
        },
    )
}

/// Whether `client` has found its service within `timeout` (a reader of its requests and a
/// writer of replies matched; the node's spinner must run, as [`start_node`]'s does).
pub fn wait_for_service<Req, Resp>(
    node: &Node,
    client: &RosClient<Req, Resp>,
    timeout: Duration,
) -> bool
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + 'static,
{
    smol::block_on(smol::future::or(
        async {
            client.wait_for_service(node).await;
            true
        },
        async {
            smol::Timer::after(timeout).await;
            false
        },
    ))
}
