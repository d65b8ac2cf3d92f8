//! The evaluation dataset on disk, written by `vlgloc sim`, `vlgloc import carmen` and
//! `vlgloc import rosbag` and read by `vlgloc eval`:
//!
//! ```text
//! DIR/dataset.json    what the data is: source, map, rig, sensor and perception settings, seed
//! DIR/frames.jsonl    one frame per line: id, time, ground truth, odometry, scan, detections
//! DIR/map/            a normal map directory (map.yaml + map.pgm, footprints.geojson, rig.json)
//! DIR/truth/          simulated worlds only: the true world, kept apart from the map
//! ```
//!
//! A frame line: `{"id": "000012", "t": 18.2, "ground_truth": {"x", "y", "theta"} | null,
//! "odometry": {…} | null, "scan": {LaserScan fields} | null, "detections": {"cameras": […]}
//! | null, "visible": [[true labels per camera before recognizer errors]] (simulation only),
//! "images": ["images/000012-front.png", …] | null}`. Paths are relative to DIR.
//!
//! `ground_truth` is null only in recordings without one (a robot's bag imported without
//! `--ground-truth-topic`): `vlgloc eval` refuses such a dataset
//! ([`Dataset::require_ground_truth`]), localizing its frames needs none. `odometry` is the
//! robot's pose in its odometry frame (only the increments between frames mean anything).

use crate::sim::sensors::lidar::LidarConfig;
use crate::sim::sensors::recognizer::PerceptionModel;
use crate::sim::sensors::true_geometry::RecognitionModel;
use crate::sim::trajectory::TrajectoryParams;
use crate::sim::world::{AnnotationNoise, Env};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use vlgloc_core::geometry::Pose2;
use vlgloc_core::mcl::particle_filter::MotionNoise;
use vlgloc_core::observation::{Detections, Scan};
use vlgloc_core::rig::Rig;
use vlgloc_core::{Error, Result};

pub const DATASET_FILE: &str = "dataset.json";
pub const FRAMES_FILE: &str = "frames.jsonl";
pub const MAP_DIR: &str = "map";
pub const TRUTH_DIR: &str = "truth";
pub const FORMAT: &str = "vlgloc-dataset/1";
/// A map's recorded drives: datasets in `maps/<name>/drives/<drive>/` whose `map` is the map
/// directory (`../..`), replayed by the editor as tracking sessions.
pub const DRIVES_DIR: &str = "drives";

/// The drives of the map in `map_dir` (sub-directories of [`DRIVES_DIR`] with a
/// [`DATASET_FILE`]), sorted.
pub fn map_drives(map_dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(map_dir.join(DRIVES_DIR))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join(DATASET_FILE).is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The LiDAR settings as stored (the fields of [`LidarConfig`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarSettings {
    pub beams: usize,
    pub fov_deg: f64,
    pub range_min_m: f64,
    pub range_max_m: f64,
    pub noise_sigma_m: f64,
    pub dropout_prob: f64,
}

impl From<&LidarConfig> for LidarSettings {
    fn from(c: &LidarConfig) -> Self {
        LidarSettings {
            beams: c.beams,
            fov_deg: c.fov_rad.to_degrees(),
            range_min_m: c.range_min_m,
            range_max_m: c.range_max_m,
            noise_sigma_m: c.noise_sigma_m,
            dropout_prob: c.dropout_prob,
        }
    }
}

impl From<&LidarSettings> for LidarConfig {
    fn from(s: &LidarSettings) -> Self {
        LidarConfig {
            beams: s.beams,
            fov_rad: s.fov_deg.to_radians(),
            range_min_m: s.range_min_m,
            range_max_m: s.range_max_m,
            noise_sigma_m: s.noise_sigma_m,
            dropout_prob: s.dropout_prob,
        }
    }
}

impl LidarSettings {
    pub fn validate(&self) -> Result<()> {
        let ok = (1..=100_000).contains(&self.beams)
            && self.fov_deg > 0.0
            && self.fov_deg <= 360.0
            && self.range_min_m >= 0.0
            && self.range_max_m > self.range_min_m
            && self.range_max_m.is_finite()
            && self.noise_sigma_m >= 0.0
            && (0.0..=1.0).contains(&self.dropout_prob);
        ok.then_some(())
            .ok_or_else(|| Error::invalid(format!("lidar settings out of range: {self:?}")))
    }
}

/// Where the data came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Source {
    /// `vlgloc sim`.
    Sim { env: Env, layout_seed: u64 },
    /// `vlgloc import carmen`: a corrected CARMEN log.
    Carmen { log: String, fov_deg: f64 },
    /// `vlgloc import rosbag`: a ROS 2 bag.
    Rosbag {
        bag: String,
        /// `mcap` or `sqlite3`.
        storage: String,
        /// The header stamp of the first frame (t = 0), nanoseconds since the epoch.
        start_stamp_ns: i64,
        scan_topic: Option<String>,
        image_topics: Vec<String>,
        odom_topic: Option<String>,
        ground_truth_topic: Option<String>,
    },
}

/// `dataset.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetInfo {
    pub format: String,
    pub name: String,
    pub source: Source,
    pub seed: Option<u64>,
    /// The map directory, relative to the dataset.
    pub map: String,
    /// The camera rig (also in the map's `rig.json`); `None` without cameras.
    pub rig: Option<Rig>,
    pub lidar: LidarSettings,
    #[serde(default)]
    pub recognition: Option<RecognitionModel>,
    #[serde(default)]
    pub perception: Option<PerceptionModel>,
    #[serde(default)]
    pub annotation: Option<AnnotationNoise>,
    #[serde(default)]
    pub trajectory: Option<TrajectoryParams>,
    /// AMCL's α's for this recording's odometry (what `vlgloc track` models its motion
    /// with); `None`: those of the simulated `trajectory` when there is one
    /// ([`Dataset::odometry_noise`]), else nav2's defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry_noise: Option<MotionNoise>,
    /// The true world (`truth/world.json`), for simulated data.
    #[serde(default)]
    pub truth: Option<String>,
    pub frames: usize,
    /// Whether frames carry camera detections (the vision methods need them).
    pub has_detections: bool,
    /// Free area of the map's occupancy grid, m².
    pub free_area_m2: f64,
    #[serde(default)]
    pub notes: Vec<String>,
}

/// One line of `frames.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    pub id: String,
    /// Time since the start, seconds.
    pub t: f64,
    /// The true pose (map frame); `None` when the recording has none.
    pub ground_truth: Option<Pose2>,
    #[serde(default)]
    pub odometry: Option<Pose2>,
    #[serde(default)]
    pub scan: Option<Scan>,
    #[serde(default)]
    pub detections: Option<Detections>,
    /// The labels truly recognizable per camera, before the recognizer's errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visible: Option<Vec<Vec<String>>>,
    /// Camera images, relative to the dataset directory, in rig order.
    #[serde(default)]
    pub images: Option<Vec<String>>,
}

/// A dataset in memory.
#[derive(Clone, Debug)]
pub struct Dataset {
    pub dir: PathBuf,
    pub info: DatasetInfo,
    pub frames: Vec<FrameRecord>,
}

impl Dataset {
    /// The odometry noise this dataset declares: `odometry_noise`, else its simulated
    /// trajectory's ([`TrajectoryParams::odometry_noise`]); `None` when it declares none.
    pub fn odometry_noise(&self) -> Option<MotionNoise> {
        self.info.odometry_noise.or_else(|| {
            self.info
                .trajectory
                .as_ref()
                .map(TrajectoryParams::odometry_noise)
        })
    }

    pub fn load(dir: &Path) -> Result<Dataset> {
        let info_path = dir.join(DATASET_FILE);
        if !info_path.exists() {
            return Err(Error::invalid(format!(
                "{}: not a dataset directory (no {DATASET_FILE}; make one with `vlgloc sim` or `vlgloc import carmen|rosbag`)",
                dir.display()
            )));
        }
        let text = std::fs::read_to_string(&info_path).map_err(|e| Error::io(&info_path, e))?;
        let info: DatasetInfo = serde_json::from_str(&text)
            .map_err(|e| Error::format(info_path.display().to_string(), e.to_string()))?;
        if info.format != FORMAT {
            return Err(Error::format(
                info_path.display().to_string(),
                format!("field `format` is {:?}, expected {FORMAT:?}", info.format),
            ));
        }
        if let Some(n) = &info.odometry_noise {
            n.validate().map_err(|e| {
                Error::format(
                    info_path.display().to_string(),
                    format!("field `odometry_noise`: {e}"),
                )
            })?;
        }
        info.lidar.validate().map_err(|e| {
            Error::format(
                info_path.display().to_string(),
                format!("field `lidar`: {e}"),
            )
        })?;
        let frames = load_frames(&dir.join(FRAMES_FILE))?;
        Ok(Dataset {
            dir: dir.to_path_buf(),
            info,
            frames,
        })
    }

    pub fn map_dir(&self) -> PathBuf {
        self.dir.join(&self.info.map)
    }

    /// The map directory, or an error saying the dataset has none (a bag imported without
    /// `--map`).
    pub fn require_map(&self) -> Result<PathBuf> {
        let dir = self.map_dir();
        let has_map = dir.join(vlgloc_core::map::MAP_YAML).exists()
            || dir.join(vlgloc_core::map::FOOTPRINTS_FILE).exists();
        if has_map {
            Ok(dir)
        } else {
            Err(Error::invalid(format!(
                "{}: the dataset has no map ({} holds neither {} nor {}); re-import with --map MAPDIR, or copy a map there",
                self.dir.display(),
                dir.display(),
                vlgloc_core::map::MAP_YAML,
                vlgloc_core::map::FOOTPRINTS_FILE
            )))
        }
    }

    /// An error naming the frames without ground truth, for `what` (e.g. `eval`) that
    /// measures errors against it.
    pub fn require_ground_truth(&self, what: &str) -> Result<()> {
        let missing: Vec<&str> = self
            .frames
            .iter()
            .filter(|f| f.ground_truth.is_none())
            .map(|f| f.id.as_str())
            .collect();
        if missing.is_empty() {
            return Ok(());
        }
        Err(Error::invalid(format!(
            "{}: {} of {} frames have no ground truth (first: {}); {what} measures errors against it — import the bag with --ground-truth-topic, or localize single frames with `vlgloc localize --frame`",
            self.dir.display(),
            missing.len(),
            self.frames.len(),
            missing[0]
        )))
    }

    pub fn name(&self) -> &str {
        &self.info.name
    }
}

/// Read `frames.jsonl`; errors name the line.
pub fn load_frames(path: &Path) -> Result<Vec<FrameRecord>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut out = vec![];
    for (i, line) in std::io::BufReader::new(f).lines().enumerate() {
        let line = line.map_err(|e| Error::io(path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        let at = || format!("{}: line {}", path.display(), i + 1);
        let rec: FrameRecord =
            serde_json::from_str(&line).map_err(|e| Error::format(at(), e.to_string()))?;
        if rec.ground_truth.is_some_and(|g| !g.is_finite()) {
            return Err(Error::format(at(), "field `ground_truth` must be finite"));
        }
        if let Some(s) = &rec.scan {
            s.validate(&format!("{}: field `scan`", at()))?;
        }
        out.push(rec);
    }
    Ok(out)
}

/// Write `dataset.json` and `frames.jsonl` into `dir` (atomically each).
pub fn write(dir: &Path, info: &DatasetInfo, frames: &[FrameRecord]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut buf = Vec::new();
    for f in frames {
        serde_json::to_writer(&mut buf, f).expect("frames serialise");
        buf.write_all(b"\n").expect("write to memory");
    }
    vlgloc_core::files::write_atomic(&dir.join(FRAMES_FILE), &buf)?;
    let mut text = serde_json::to_string_pretty(info).expect("dataset info serialises");
    text.push('\n');
    vlgloc_core::files::write_atomic(&dir.join(DATASET_FILE), text.as_bytes())
}

/// Free area of a grid, m².
pub fn free_area_m2(grid: &vlgloc_core::map::OccupancyGrid) -> f64 {
    grid.count(vlgloc_core::map::OccupancyGrid::is_free_value) as f64 * grid.resolution_m.powi(2)
}
