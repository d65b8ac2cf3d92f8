//! `vlgloc import`: recorded data as an evaluation dataset; a store plan as a map's
//! footprints (`import plan`, in `import_plan.rs`).

use clap::Args;
use std::path::{Path, PathBuf};
use vlgloc::dataset::rosbag::{self, Bag, ImportSummary, RosbagParams};

/// `vlgloc import FORMAT …`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum ImportCommand {
    /// A corrected CARMEN log (`FLASER` lines; `.gz` is gunzipped) as a scan-only dataset:
    /// the map by mapping with the corrected poses, frames with those poses as ground truth.
    Carmen(CarmenArgs),
    /// A ROS 2 bag (rosbag2 directory, or a single .mcap or .db3 file): frames of scans,
    /// camera images, odometry and ground truth. Without --scan-topic / --image-topics it
    /// lists the bag's topics and suggests a command.
    Rosbag(RosbagArgs),
    /// A store plan from a planogram or CAD tool (CSV, one row per fixture) as the map's
    /// footprints: replaces them (or with --merge only the plan's fixtures'), saved as a new
    /// version; --dry-run lists what would change. A bad row is an error naming its line
    /// and column, and nothing is written. The format: docs/guide/files.md, "Store plans".
    Plan(super::import_plan::PlanArgs),
}

#[derive(Args, Debug, Clone)]
pub struct RosbagArgs {
    /// The bag: a rosbag2 directory (metadata.yaml + .mcap or .db3), or one .mcap / .db3 file.
    pub bag: PathBuf,
    /// Output dataset directory (new, empty, or an earlier import whose frames are replaced).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The sensor_msgs/msg/LaserScan topic; it paces the frames.
    #[arg(long)]
    pub scan_topic: Option<String>,
    /// One Image or CompressedImage topic per camera, in rig order, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub image_topics: Vec<String>,
    /// Odometry (nav_msgs/msg/Odometry, or a PoseStamped / PoseWithCovarianceStamped) in the odom frame.
    #[arg(long)]
    pub odom_topic: Option<String>,
    /// The true pose in the map frame (PoseStamped, PoseWithCovarianceStamped or Odometry).
    #[arg(long)]
    pub ground_truth_topic: Option<String>,
    /// Seconds between frames (0: every scan).
    #[arg(long, default_value_t = 1.0)]
    pub period: f64,
    /// The farthest an image or pose may be in time from its frame, seconds.
    #[arg(long, default_value_t = 0.1)]
    pub max_skew: f64,
    /// A vlgloc map directory to copy as the dataset's map/ (and whose rig.json names the cameras).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The robot's TF frame for the laser mounting (default: the odometry's child frame, else base_link).
    #[arg(long)]
    pub base_frame: Option<String>,
    /// The most bytes one MCAP record, decompressed chunk, message or decoded camera image
    /// may hold; larger records are skipped as damage, larger images refused.
    #[arg(long, default_value_t = vlgloc::limits::MAX_IMPORT_BYTES)]
    pub max_import_bytes: u64,
    /// Print the listing or the import summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug, Clone)]
pub struct CarmenArgs {
    /// The log (`*.log` or `*.log.gz`).
    pub log: PathBuf,
    /// Output dataset directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Laser field of view, degrees, centred straight ahead.
    #[arg(long, default_value_t = 180.0)]
    pub fov_deg: f64,
    /// Readings at or beyond this are no return, metres.
    #[arg(long, default_value_t = 40.0)]
    pub range_max: f64,
    /// Occupancy grid cell size, metres.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Keep every N-th scan as a frame (all scans build the map).
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// The most bytes the log may hold, and its text once gunzipped.
    #[arg(long, default_value_t = vlgloc::limits::MAX_IMPORT_BYTES)]
    pub max_import_bytes: u64,
}

pub fn run(cmd: &ImportCommand) -> anyhow::Result<()> {
    match cmd {
        ImportCommand::Rosbag(a) => rosbag(a),
        ImportCommand::Plan(a) => super::import_plan::run(a),
        ImportCommand::Carmen(a) => {
            let p = vlgloc::dataset::carmen::ImportParams {
                fov_deg: a.fov_deg,
                range_max_m: a.range_max,
                resolution_m: a.resolution,
                stride: a.stride,
                max_import_bytes: a.max_import_bytes,
                ..Default::default()
            };
            let s = vlgloc::dataset::carmen::import(&a.log, &a.out, &p)?;
            super::sim::write_overview(&a.out)?;
            println!(
                "{}: {} scans of {} beams → {} frames; map {} × {} cells ({:.0} m² free); wrote {}",
                a.log.display(),
                s.messages,
                s.beams,
                s.frames,
                s.width,
                s.height,
                s.free_area_m2,
                a.out.display()
            );
            if s.odometry_is_reference {
                eprintln!(
                    "warning: {}",
                    vlgloc::dataset::carmen::ODOMETRY_IS_REFERENCE
                );
            }
            Ok(())
        }
    }
}

/// `import rosbag`: without topics, the bag's listing; with them, the import.
fn rosbag(a: &RosbagArgs) -> anyhow::Result<()> {
    let bag = Bag::open_within(&a.bag, a.max_import_bytes)?;
    if a.scan_topic.is_none() && a.image_topics.is_empty() {
        return list_topics(a, &bag);
    }
    let Some(out) = &a.out else {
        anyhow::bail!("--out DIR is needed to import (without topics the bag's topics are listed)");
    };
    import_bag(a, &bag, out)
}

/// The bag's topics, aligned in columns, and a suggested import command.
fn list_topics(a: &RosbagArgs, bag: &Bag) -> anyhow::Result<()> {
    let out_hint = a
        .out
        .as_ref()
        .map(|o| o.display().to_string())
        .unwrap_or_else(|| "DIR".into());
    let o = rosbag::overview(bag, &out_hint)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&o)?);
        return Ok(());
    }
    println!(
        "{} ({}, {} file{}): {} topics",
        bag.path.display(),
        bag.storage.name(),
        bag.files.len(),
        if bag.files.len() == 1 { "" } else { "s" },
        o.topics.len()
    );
    let w = o
        .topics
        .iter()
        .map(|t| t.topic.name.len())
        .max()
        .unwrap_or(0);
    let tw = o
        .topics
        .iter()
        .map(|t| t.topic.type_name.len())
        .max()
        .unwrap_or(0);
    for t in &o.topics {
        println!(
            "  {:w$}  {:tw$}  {:>7}{}",
            t.topic.name,
            t.topic.type_name,
            t.topic.count,
            if t.decoded {
                ""
            } else {
                "  (not read by vlgloc)"
            },
        );
    }
    if let Some(cmd) = &o.suggestion {
        println!(
            "import with (check the topics; --map names a vlgloc map whose rig.json orders the cameras):\n  {cmd}"
        );
    }
    Ok(())
}

/// Import the bag as a dataset in `out`, with a progress bar, then say what it holds.
fn import_bag(a: &RosbagArgs, bag: &Bag, out: &Path) -> anyhow::Result<()> {
    let p = RosbagParams {
        scan_topic: a.scan_topic.clone(),
        image_topics: a.image_topics.clone(),
        odom_topic: a.odom_topic.clone(),
        ground_truth_topic: a.ground_truth_topic.clone(),
        period_s: a.period,
        max_skew_s: a.max_skew,
        map: a.map.clone(),
        base_frame: a.base_frame.clone(),
        ..Default::default()
    };
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>14} [{bar:30}] {pos}/{len} messages, {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix("import rosbag");
    let s = rosbag::import(bag, out, &p, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    if a.map.is_some() {
        super::sim::write_overview(out)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    print_import_summary(a, &s, out);
    Ok(())
}

/// The frames imported and what they carry; damage and a missing map on stderr / as a note.
fn print_import_summary(a: &RosbagArgs, s: &ImportSummary, out: &Path) {
    println!(
        "{} ({}): {} frames ({} with images, {} with odometry, {} with ground truth) from {} messages in {:.1} s; wrote {}",
        s.bag,
        s.storage,
        s.frames,
        s.frames_with_images,
        s.frames_with_odometry,
        s.frames_with_ground_truth,
        s.messages_read,
        s.elapsed_ms / 1e3,
        out.display()
    );
    for n in &s.notes {
        println!("  {n}");
    }
    if !s.lost.is_empty() {
        let per: Vec<String> = s.lost.iter().map(|(t, n)| format!("{t} {n}")).collect();
        eprintln!(
            "warning: {} messages lost to damage ({}); the rest was imported",
            s.lost.values().sum::<u64>(),
            per.join(", ")
        );
    }
    if a.map.is_none() {
        println!("  no map: localize and eval need one (re-import with --map MAPDIR)");
    }
}
