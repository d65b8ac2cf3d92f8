//! `vlgloc ros2`: the tracking session as a live ROS 2 node (`vlgloc_ros2`): the robot's
//! scans, odometry and detections in; its pose, particles, map and diagnostics out.

use super::session::SessionArgs;
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use vlgloc::likelihood::Objective;
use vlgloc::localizer::PrepareOptions;
use vlgloc::map::MapDir;
use vlgloc::ros2::live::{LiveOptions, LiveTracker, OdometrySource};
use vlgloc::ros2::node::{Network, NodeOptionsLive, RosDistro, Topics};

#[derive(Args, Debug, Clone)]
pub struct Ros2Args {
    /// The map directory (footprints, rig.json, map.yaml).
    #[arg(long)]
    pub map: PathBuf,
    /// The sensor_msgs/msg/LaserScan topic; it paces the updates.
    #[arg(long, default_value = "/scan")]
    pub scan_topic: String,
    /// Odometry (nav_msgs/msg/Odometry) in the odom frame.
    #[arg(long, default_value = "/odom")]
    pub odom_topic: String,
    /// Take the odometry from TF instead of --odom-topic, for robots that publish no
    /// Odometry: the pose of --base-frame in --odom-frame, from /tf (tf2_msgs/msg/TFMessage).
    /// Either the direct transform odom → base_link on /tf, or one moving transform from
    /// the odometry frame on /tf followed by fixed ones on /tf_static (odom → base_footprint
    /// on /tf, base_footprint → base_link on /tf_static); a chain of several moving
    /// transforms is not followed.
    #[arg(long, conflicts_with = "odom_topic")]
    pub odom_tf: bool,
    /// The odometry frame: TF's parent frame with --odom-tf, and the child of the map →
    /// odom transform --publish-tf broadcasts.
    #[arg(long, default_value = "odom")]
    pub odom_frame: String,
    /// The robot's frame whose pose in --odom-frame is the odometry, with --odom-tf.
    #[arg(long, default_value = "base_link", requires = "odom_tf")]
    pub base_frame: String,
    /// The ROS 2 distribution of the robot's graph, for the one message whose layout
    /// differs between distributions under the same type name: the footprints'
    /// visualization_msgs/msg/Marker (Iron added fields). Default: the one ROS_DISTRO names,
    /// as a sourced ROS environment sets it, else jazzy (also when ROS_DISTRO names none
    /// of them, with a warning).
    #[arg(long, value_parser = super::choice::choice::<RosDistro>())]
    pub ros_distro: Option<RosDistro>,
    /// A std_msgs/msg/String topic carrying each recognition as vlgloc's detections JSON
    /// with the images' stamp: `{"stamp": {"sec": S, "nanosec": N}, "cameras": [[…], …]}`,
    /// one list of labels per camera in rig order. Without it the node tracks on the scan
    /// alone (`--method mcl`).
    #[arg(long)]
    pub detections_topic: Option<String>,
    /// One camera image topic per camera, in rig order, comma-separated:
    /// sensor_msgs/msg/CompressedImage when the name ends in `/compressed`, else
    /// sensor_msgs/msg/Image. The images are recognized with the recognizer below at most
    /// every --recognize-period seconds.
    #[arg(long, value_delimiter = ',', conflicts_with = "detections_topic")]
    pub image_topics: Vec<String>,
    /// The fewest seconds between two recognitions of the cameras' images (a paid VLM is
    /// not called at camera rate); one runs at a time, never queued.
    #[arg(long, default_value_t = 5.0)]
    pub recognize_period: f64,
    #[command(flatten)]
    pub recognizer: super::recognizer::RecognizerArgs,
    /// Where the estimate goes (geometry_msgs/msg/PoseWithCovarianceStamped, frame `map`,
    /// stamped with the scan's time).
    #[arg(long, default_value = "/vlgloc/pose")]
    pub pose_topic: String,
    /// The node's name on the ROS graph.
    #[arg(long, default_value = "vlgloc")]
    pub node_name: String,
    /// Publish one /initialpose for nav2's AMCL when the filter has converged (never while
    /// split between places), and again when it converges away from where the last one was
    /// carried by the odometry (a kidnapped robot found).
    #[arg(long)]
    pub seed_nav2: bool,
    /// Broadcast map → odom on /tf, as AMCL does (for robots without AMCL).
    #[arg(long)]
    pub publish_tf: bool,
    /// The laser's pose on the robot, `X,Y,YAW` (metres, radians; default: at its origin).
    #[arg(long, value_name = "X,Y,YAW", value_delimiter = ',', num_args = 3)]
    pub laser_mount: Option<Vec<f64>>,
    /// The farthest odometry or detections may be in time from their scan, seconds.
    #[arg(long, default_value_t = LiveOptions::default().max_skew_s)]
    pub max_skew: f64,
    /// How long a scan waits for the detections of its stamp, seconds (0: it does not; for
    /// detections slower than the scans, the newest go with the next scan).
    #[arg(long, default_value_t = LiveOptions::default().detections_wait_s)]
    pub detections_wait: f64,
    /// A topic silent this long is reported stale in the diagnostics, seconds.
    #[arg(long, default_value_t = LiveOptions::default().stale_after_s)]
    pub stale_after: f64,
    /// Particles in each /vlgloc/particlecloud PoseArray.
    #[arg(long, default_value_t = 500)]
    pub particles_published: usize,
    /// Stream the run to the Rerun viewer as it happens (the `frame` timeline: particles,
    /// estimate and its trail, ellipse): connect[:URL] or save:FILE.rrd.
    #[arg(long, value_name = "TARGET")]
    pub rerun: Option<vlgloc::viz::RerunTarget>,
    #[command(flatten)]
    pub session: SessionArgs,
    #[command(flatten)]
    pub prepared_cache: super::prepared_cache::PreparedCacheArgs,
}

/// The node's live options from the flags.
fn live_options(args: &Ros2Args) -> anyhow::Result<LiveOptions> {
    let laser_mount = match &args.laser_mount {
        Some(v) if v.iter().all(|x| x.is_finite()) => Some([v[0], v[1], v[2]]),
        Some(v) => anyhow::bail!("--laser-mount {v:?}: expected three finite numbers X,Y,YAW"),
        None => None,
    };
    for (flag, v) in [
        ("--max-skew", args.max_skew),
        ("--detections-wait", args.detections_wait),
        ("--stale-after", args.stale_after),
    ] {
        anyhow::ensure!(
            v.is_finite() && v >= 0.0,
            "{flag} {v}: expected seconds ≥ 0"
        );
    }
    Ok(LiveOptions {
        max_skew_s: args.max_skew,
        detections_wait_s: args.detections_wait,
        stale_after_s: args.stale_after,
        laser_mount,
        detections_topic: args.detections_topic.is_some() || !args.image_topics.is_empty(),
        odometry: if args.odom_tf {
            OdometrySource::Tf {
                odom_frame: args.odom_frame.clone(),
                base_frame: args.base_frame.clone(),
            }
        } else {
            OdometrySource::Topic
        },
        ..LiveOptions::default()
    })
}

/// `--ros-distro`, else the distribution `ROS_DISTRO` names, else Jazzy's layouts.
fn ros_distro(args: &Ros2Args) -> RosDistro {
    if let Some(d) = args.ros_distro {
        return d;
    }
    match std::env::var("ROS_DISTRO") {
        Ok(name) if !name.trim().is_empty() => RosDistro::from_ros_distro(&name).unwrap_or_else(|| {
            eprintln!(
                "warning: ROS_DISTRO={name:?} is no ROS 2 distribution vlgloc knows: the footprints go in jazzy's Marker layout (give --ros-distro humble|jazzy)"
            );
            RosDistro::Jazzy
        }),
        _ => RosDistro::default(),
    }
}

/// The node's topics and options from the flags and ROS 2's environment.
fn node_options(args: &Ros2Args) -> anyhow::Result<NodeOptionsLive> {
    Ok(NodeOptionsLive {
        network: Network::from_env()?,
        node_name: args.node_name.clone(),
        topics: Topics {
            scan: args.scan_topic.clone(),
            odometry: args.odom_topic.clone(),
            detections: args.detections_topic.clone(),
            pose: args.pose_topic.clone(),
            odom_frame: args.odom_frame.clone(),
            base_frame: args.base_frame.clone(),
            distro: ros_distro(args),
            ..Topics::default()
        },
        seed_nav2: args.seed_nav2,
        publish_tf: args.publish_tf,
        particles_published: args.particles_published,
        image_topics: args.image_topics.clone(),
    })
}

/// The tracker on the prepared map, with the session these flags ask for.
fn tracker(args: &Ros2Args, map: &MapDir) -> anyhow::Result<LiveTracker> {
    let objective = args.session.method;
    let options = PrepareOptions {
        build_table: objective != Objective::Scan && !map.footprints.is_empty(),
        ..Default::default()
    };
    let prepared = Arc::new(args.prepared_cache.prepare(map, &options, &[])?.0);
    let noise = args.session.odom_alpha.unwrap_or_default();
    let tracking = args
        .session
        .request(noise, None)
        .tracking_options(map.occupancy.is_some())?;
    Ok(LiveTracker::new(
        map.footprints.clone(),
        prepared,
        tracking,
        live_options(args)?,
    )?)
}

fn check(args: &Ros2Args) -> anyhow::Result<()> {
    let objective = args.session.method;
    if objective != Objective::Scan
        && args.detections_topic.is_none()
        && args.image_topics.is_empty()
    {
        anyhow::bail!(
            "--method {objective} needs the cameras' labels: give --image-topics or --detections-topic, or track on the scan alone with --method mcl"
        );
    }
    anyhow::ensure!(
        args.recognize_period.is_finite() && args.recognize_period >= 0.0,
        "--recognize-period {}: expected seconds ≥ 0",
        args.recognize_period
    );
    Ok(())
}

fn describe(node: &NodeOptionsLive, args: &Ros2Args) -> String {
    let odometry = if args.odom_tf {
        format!(
            "/tf ({} → {})",
            node.topics.odom_frame, node.topics.base_frame
        )
    } else {
        node.topics.odometry.clone()
    };
    format!(
        "vlgloc ros2: node {} on domain {}{} as ROS 2 {}; {} tracking on {}; scans from {}, odometry from {}{}; pose to {}",
        node.node_name,
        node.network.domain_id,
        if node.network.localhost_only {
            " (localhost only)"
        } else {
            ""
        },
        node.topics.distro.name(),
        args.session.method,
        args.map.display(),
        node.topics.scan,
        odometry,
        node.topics
            .detections
            .as_ref()
            .map_or(String::new(), |d| format!(", detections from {d}")),
        node.topics.pose,
    )
}

pub fn run(args: &Ros2Args) -> anyhow::Result<()> {
    check(args)?;
    let map = MapDir::load(&args.map)?;
    let tracker = tracker(args, &map)?;
    let cameras = cameras(args, &map)?;
    let node = node_options(args)?;
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_signals(stop.clone())?;
    eprintln!("{}", describe(&node, args));
    let mut recording = live_recording(args, &map)?;
    let mut index = 0;
    let report = vlgloc::ros2::node::run(
        tracker,
        &node,
        map.occupancy.as_ref(),
        cameras,
        stop,
        &mut |s| {
            for w in &s.step.warnings {
                eprintln!("warning: {w}");
            }
            if let Some(r) = recording.as_mut() {
                let frame = vlgloc::eval::drives::TrackedFrame {
                    index,
                    step: s.step.clone(),
                    ground_truth: None,
                    e_trans: None,
                    e_rot: None,
                    particles: s.particles.clone(),
                };
                if let Err(e) = r.log(&frame) {
                    eprintln!("warning: Rerun: {e}; the run is no longer recorded");
                    recording = None;
                }
            }
            index += 1;
        },
    )?;
    if let Some(r) = &recording {
        r.flush().map_err(|e| anyhow::anyhow!("Rerun: {e}"))?;
    }
    eprintln!(
        "stopped: {} frames, {} poses and {} nav2 seeds published; {} scans dropped, {} duplicates, {} messages refused; {} restarts ({} reinitialize calls)",
        report.counters.frames,
        report.poses_published,
        report.seeds_published,
        report.counters.scans_dropped,
        report.counters.duplicates,
        report.messages_refused,
        report.counters.restarts,
        report.reinitialize_calls
    );
    Ok(())
}

/// The run's Rerun recording, when `--rerun` asks for one.
fn live_recording(
    args: &Ros2Args,
    map: &MapDir,
) -> anyhow::Result<Option<vlgloc::viz::LiveTrackingRecording>> {
    let Some(target) = &args.rerun else {
        return Ok(None);
    };
    let id = vlgloc::viz::new_recording_id("ros2");
    let what = format!("ros2 {}", args.session.method);
    let r = vlgloc::viz::LiveTrackingRecording::open(target, &id, map, &what)
        .map_err(|e| anyhow::anyhow!("--rerun: {e}"))?;
    eprintln!("recording {id} for Rerun");
    Ok(Some(r))
}

/// The cameras' recognizer, when images come (`--image-topics`).
fn cameras(
    args: &Ros2Args,
    map: &MapDir,
) -> anyhow::Result<Option<vlgloc::ros2::cameras::Cameras>> {
    if args.image_topics.is_empty() {
        return Ok(None);
    }
    anyhow::ensure!(
        args.image_topics.len() == map.rig.cameras.len(),
        "--image-topics gives {} topics for a rig of {} cameras ({}): one topic per camera, in rig order",
        args.image_topics.len(),
        map.rig.cameras.len(),
        map.rig
            .cameras
            .iter()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let config = args.recognizer.config(None)?;
    let recognizer: Arc<dyn vlgloc::vlm::Recognizer> = Arc::from(config.build()?);
    let template = vlgloc::vlm::RecognitionRequest::for_map(
        &map.footprints,
        &map.rig,
        vec![],
        &args.session.exclude_labels,
    )?;
    eprintln!(
        "recognizing the cameras' images with {:?}, at most every {} s",
        config.backend, args.recognize_period
    );
    Ok(Some(vlgloc::ros2::cameras::Cameras::new(
        recognizer,
        template,
        args.recognize_period,
        args.stale_after,
        config.max_image_bytes as u64,
    )))
}

/// SIGINT and SIGTERM set `stop`; the node then finishes its step and returns.
fn stop_on_signals(stop: Arc<AtomicBool>) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("the signal handler's runtime")?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            rt.block_on(async {
                #[cfg(unix)]
                {
                    use tokio::signal::unix::{SignalKind, signal};
                    let (Ok(mut int), Ok(mut term)) = (
                        signal(SignalKind::interrupt()),
                        signal(SignalKind::terminate()),
                    ) else {
                        return;
                    };
                    tokio::select! {
                        _ = int.recv() => {},
                        _ = term.recv() => {},
                    }
                }
                #[cfg(not(unix))]
                let _ = tokio::signal::ctrl_c().await;
            });
            stop.store(true, Ordering::Release);
        })
        .context("the signal handler's thread")?;
    Ok(())
}
