//! `vlgloc import rosbag`: a bag's scans, camera images, odometry and ground truth as a
//! dataset (see [`crate::dataset::format`]).
//!
//! **Frames.** The scan topic paces the frames (the first camera when there is no scan):
//! from its first message on, one frame every `period_s` seconds, at the scan nearest to
//! each tick (`period_s` 0: every scan). A frame's time is that scan's header stamp (the
//! log time when the stamp is zero); `t` counts from the first frame.
//!
//! **What a frame holds.** The scan as [`Scan`] (NaN and ±inf ranges become no return;
//! ranges outside [range_min, range_max] stay and count as no return downstream; float32
//! fields as their shortest decimal, see [`f32_value`]), with the
//! laser's mounting in the robot frame from TF as `pose`. Per camera, the image nearest in
//! time within `max_skew_s`, written as `map/frames/<id>/<camera>.jpg`: JPEG
//! `CompressedImage`s byte for byte, PNG and raw `Image`s (rgb8, bgr8, mono8) encoded as JPEG
//! at `jpeg_quality`. A frame gets `images` only when every camera has one. `odometry`: the
//! robot's pose in the odometry frame (`nav_msgs/Odometry` pose of `child_frame_id` in
//! `header.frame_id`, as `vlgloc sim` writes it: only its increments between frames mean
//! anything), and `ground_truth` the pose on the ground-truth topic (map frame), both
//! linearly interpolated between the two samples around the frame time when they are at most
//! 2 × `max_skew_s` apart, else the nearest sample within `max_skew_s`, else none.
//!
//! **TF.** The laser mounting is `T_base_laser` for base = `base_frame` (default: the
//! odometry's `child_frame_id`, else `base_link`) and laser = the scan's `header.frame_id`,
//! looked up in `/tf_static` (latest transform per frame), else in `/tf` (first transform
//! per frame), projected on the ground plane: [x, y, heading]. A laser mounted upside down
//! (its z axis pointing down) sees the world mirrored; its beam angles are negated.
//!
//! **Sample frames.** Each frame is also a sample frame of the dataset's map
//! (`map/frames/<id>/` with `scan.json`, `pose.json` when the ground truth is known, and
//! the images), so `vlgloc localize --frame` and the editor's frame list open it.

use super::bag::{Bag, RawMessage, ReadReport, TopicInfo};
use super::messages::{self, CompressedImage, Image, LaserScan, Message, heading};
use super::tf::{TfTree, planar};
use super::topics::{self, Role};
use crate::dataset::format::{self, DatasetInfo, FORMAT, FrameRecord, LidarSettings, MAP_DIR};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;
use vlgloc_core::geometry::{Pose2, wrap_angle};
use vlgloc_core::map::MapDir;
use vlgloc_core::observation::Scan;
use vlgloc_core::observation::frame::{FRAMES_DIR, POSE_FILE, SCAN_FILE, camera_image_file};
use vlgloc_core::rig::Rig;
use vlgloc_core::{Error, Result};

/// How a bag becomes a dataset.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RosbagParams {
    pub scan_topic: Option<String>,
    /// One per camera, in rig order.
    pub image_topics: Vec<String>,
    pub odom_topic: Option<String>,
    pub ground_truth_topic: Option<String>,
    /// Seconds between frames; 0: every scan.
    pub period_s: f64,
    /// The farthest in time an image or pose sample may be from its frame, seconds.
    pub max_skew_s: f64,
    /// A vlgloc map directory to copy as the dataset's `map/`.
    pub map: Option<PathBuf>,
    /// The robot's TF frame (default: the odometry's child frame, else `base_link`).
    pub base_frame: Option<String>,
    pub jpeg_quality: u8,
}

impl Default for RosbagParams {
    fn default() -> Self {
        RosbagParams {
            scan_topic: None,
            image_topics: vec![],
            odom_topic: None,
            ground_truth_topic: None,
            period_s: 1.0,
            max_skew_s: 0.1,
            map: None,
            base_frame: None,
            jpeg_quality: 90,
        }
    }
}

impl RosbagParams {
    pub fn validate(&self) -> Result<()> {
        if !(self.period_s.is_finite() && self.period_s >= 0.0) {
            return Err(Error::invalid(format!(
                "--period must be ≥ 0 seconds, got {}",
                self.period_s
            )));
        }
        if !(self.max_skew_s.is_finite() && self.max_skew_s >= 0.0) {
            return Err(Error::invalid(format!(
                "--max-skew must be ≥ 0 seconds, got {}",
                self.max_skew_s
            )));
        }
        if self.scan_topic.is_none() && self.image_topics.is_empty() {
            return Err(Error::invalid(
                "a frame needs a scan or camera images: give --scan-topic and/or --image-topics",
            ));
        }
        Ok(())
    }
}

/// What an import did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImportSummary {
    pub bag: String,
    pub storage: String,
    pub frames: usize,
    pub frames_with_images: usize,
    pub frames_with_odometry: usize,
    pub frames_with_ground_truth: usize,
    /// Messages read over both passes.
    pub messages_read: u64,
    /// Messages that could not be decoded, per topic.
    pub undecodable: BTreeMap<String, u64>,
    /// Messages lost to damaged chunks, per topic.
    pub lost: BTreeMap<String, u64>,
    pub damage: Vec<String>,
    /// Laser mounting [x, y, heading] in the robot frame, when TF had it.
    pub laser_pose: Option<[f64; 3]>,
    pub laser_upside_down: bool,
    pub notes: Vec<String>,
    pub elapsed_ms: f64,
}

/// A time-stamped sample.
#[derive(Clone, Debug)]
pub struct Stamped<T> {
    /// The stamp, nanoseconds.
    pub ns: i64,
    pub value: T,
}

/// A message's time: its header stamp, else its log time (saturated at `i64::MAX`).
fn stamp_ns(header: &messages::Header, log_time_ns: u64) -> i64 {
    if header.stamp.is_zero() {
        i64::try_from(log_time_ns).unwrap_or(i64::MAX)
    } else {
        header.stamp.nanos()
    }
}

/// `b − a` without overflow (stamps of different clocks may be far apart).
fn gap(a: i64, b: i64) -> i128 {
    b as i128 - a as i128
}

/// Seconds as whole nanoseconds, saturated at `i64::MAX` (the parameters are checked to
/// be finite and ≥ 0).
fn seconds_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

/// What the first pass keeps.
#[derive(Default)]
struct Collected {
    scans: Vec<Stamped<LaserScan>>,
    /// Per camera: (stamp, ordinal of the message on its topic).
    images: Vec<Vec<Stamped<u64>>>,
    odometry: Vec<Stamped<Pose2>>,
    odom_child_frame: Option<String>,
    ground_truth: Vec<Stamped<Pose2>>,
    ground_truth_frame: Option<String>,
    tf_static: TfTree,
    tf_dynamic: TfTree,
    undecodable: BTreeMap<String, u64>,
    first_error: Option<String>,
}

impl Collected {
    fn bad(&mut self, topic: &str, detail: String) {
        *self.undecodable.entry(topic.to_string()).or_default() += 1;
        self.first_error.get_or_insert(format!("{topic}: {detail}"));
    }

    /// Every sample in time order.
    fn sort_by_time(&mut self) {
        for v in [&mut self.odometry, &mut self.ground_truth] {
            v.sort_by_key(|s| s.ns);
        }
        self.scans.sort_by_key(|s| s.ns);
        for v in &mut self.images {
            v.sort_by_key(|s| s.ns);
        }
    }
}

fn pose2(p: &messages::Pose) -> Pose2 {
    Pose2::new(p.position[0], p.position[1], heading(&p.orientation))
}

/// The pose at `t`: interpolated between the samples around it when they are close
/// enough, else the nearest within `max_skew` (`samples` sorted by stamp). The live node
/// (`vlgloc-ros2`) pairs odometry with scans by this too.
pub fn pose_at(samples: &[Stamped<Pose2>], t: i64, max_skew: i64) -> Option<Pose2> {
    let i = samples.partition_point(|s| s.ns < t);
    if let Some(s) = samples.get(i)
        && s.ns == t
    {
        return Some(s.value);
    }
    if i > 0 && i < samples.len() {
        let (a, b) = (&samples[i - 1], &samples[i]);
        if gap(a.ns, b.ns) <= 2 * max_skew as i128 {
            let w = gap(a.ns, t) as f64 / gap(a.ns, b.ns) as f64;
            let (pa, pb) = (a.value, b.value);
            return Some(Pose2::new(
                pa.x + w * (pb.x - pa.x),
                pa.y + w * (pb.y - pa.y),
                wrap_angle(pa.theta + w * wrap_angle(pb.theta - pa.theta)),
            ));
        }
    }
    nearest(samples, t, max_skew).map(|k| samples[k].value)
}

/// The index of the sample nearest to `t` (the earlier on a tie), within `max_skew`.
fn nearest<T>(samples: &[Stamped<T>], t: i64, max_skew: i64) -> Option<usize> {
    let i = samples.partition_point(|s| s.ns < t);
    let before = i.checked_sub(1);
    let best = match (before, samples.get(i)) {
        (Some(b), Some(a)) => {
            if gap(samples[b].ns, t) <= gap(t, a.ns) {
                b
            } else {
                i
            }
        }
        (Some(b), None) => b,
        (None, Some(_)) => i,
        (None, None) => return None,
    };
    (samples[best].ns.abs_diff(t) <= max_skew.unsigned_abs()).then_some(best)
}

/// The anchors of the frames: indices into `stamps` (sorted), one per `period` tick from
/// the first stamp to half a period past the last: the stamp nearest to the tick (the
/// earlier on a tie), each once. Ticks that would pick the anchor just taken are jumped
/// over, so the work is one step per anchor however far apart the stamps are (a clock
/// that jumps from simulated to wall-clock time spans 10⁹ periods of a second); the
/// arithmetic is in i128, so stamps anywhere in i64 neither overflow nor wrap.
fn frame_anchors(stamps: &[i64], period_ns: i64) -> Vec<usize> {
    if stamps.is_empty() {
        return vec![];
    }
    if period_ns <= 0 {
        return (0..stamps.len()).collect();
    }
    let (first, last) = (stamps[0] as i128, stamps[stamps.len() - 1] as i128);
    let period = period_ns as i128;
    let end = last + period / 2;
    let mut out: Vec<usize> = vec![];
    let mut k: i128 = 0;
    loop {
        let tick = first + k * period;
        if tick > end {
            break;
        }
        let i = stamps.partition_point(|&s| (s as i128) < tick);
        let j = match (i.checked_sub(1), stamps.get(i)) {
            (Some(b), Some(&a)) if tick - stamps[b] as i128 <= a as i128 - tick => b,
            (Some(b), None) => b,
            _ => i,
        };
        if out.last() != Some(&j) {
            out.push(j);
        }
        let Some(&next) = stamps.get(j + 1) else {
            break;
        };
        // The first tick past the midpoint of stamps j and j + 1 is the first that can pick
        // a later stamp; the ticks before it pick j again.
        let twice_mid = stamps[j] as i128 + next as i128;
        let past_mid = (twice_mid - 2 * first).div_euclid(2 * period) + 1;
        k = (k + 1).max(past_mid);
    }
    out
}

/// A float32 as the shortest decimal that reads back as the same float32 (0.1f32 becomes
/// 0.1, not 0.10000000149011612): no information is lost and the JSON stays readable.
pub fn f32_value(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(v as f64)
}

/// The scan of a LaserScan message, mounted at `mount` (mirrored when upside down).
pub fn to_scan(m: &LaserScan, mount: Option<[f64; 3]>, upside_down: bool) -> Scan {
    let sign = if upside_down { -1.0 } else { 1.0 };
    Scan {
        angle_min: sign * f32_value(m.angle_min),
        angle_increment: sign * f32_value(m.angle_increment),
        range_min: f32_value(m.range_min),
        range_max: f32_value(m.range_max),
        ranges: m
            .ranges
            .iter()
            .map(|&r| r.is_finite().then(|| f32_value(r)))
            .collect(),
        pose: mount,
    }
}

/// A camera image as JPEG bytes: JPEG passes through unchanged; another image is decoded
/// within `max_bytes` (the decoder's allocations, and the RGB image).
pub fn image_to_jpeg(
    msg: &Message,
    quality: u8,
    max_bytes: u64,
) -> std::result::Result<Vec<u8>, String> {
    match msg {
        Message::CompressedImage(CompressedImage { format, data, .. }) => {
            if data.starts_with(&[0xff, 0xd8]) {
                return Ok(data.clone());
            }
            let undecodable = |e: String| {
                format!("a CompressedImage (format {format:?}) that does not decode: {e}")
            };
            let mut reader = image::ImageReader::new(std::io::Cursor::new(data))
                .with_guessed_format()
                .map_err(|e| undecodable(e.to_string()))?;
            let mut limits = image::Limits::default();
            limits.max_alloc = Some(max_bytes);
            reader.limits(limits);
            let img = reader.decode().map_err(|e| {
                undecodable(format!(
                    "{e} (at most {max_bytes} bytes decoded, --max-import-bytes)"
                ))
            })?;
            let (w, h) = (img.width() as u64, img.height() as u64);
            if w.saturating_mul(h).saturating_mul(3) > max_bytes {
                return Err(format!(
                    "a CompressedImage of {w} × {h} pixels: more than the {max_bytes} bytes an image may take (--max-import-bytes)"
                ));
            }
            vlgloc_core::files::image::encode_jpeg(&img.to_rgb8(), quality)
                .map_err(|e| e.to_string())
        }
        Message::Image(im) => {
            let (w, h) = (im.width as u64, im.height as u64);
            if w.saturating_mul(h).saturating_mul(3) > max_bytes {
                return Err(format!(
                    "an Image of {w} × {h} pixels: more than the {max_bytes} bytes an image may take as RGB (--max-import-bytes)"
                ));
            }
            let rgb = raw_to_rgb(im)?;
            vlgloc_core::files::image::encode_jpeg(&rgb, quality).map_err(|e| e.to_string())
        }
        _ => Err("not an image message".into()),
    }
}

/// A raw `sensor_msgs/Image` (rgb8, bgr8, mono8) as RGB.
pub fn raw_to_rgb(im: &Image) -> std::result::Result<image::RgbImage, String> {
    let channels = match im.encoding.as_str() {
        "rgb8" | "bgr8" => 3usize,
        "mono8" | "8UC1" => 1,
        other => {
            return Err(format!(
                "image encoding {other:?} is not supported (rgb8, bgr8, mono8)"
            ));
        }
    };
    let (w, h) = (im.width as usize, im.height as usize);
    if w == 0 || h == 0 {
        return Err(format!("an empty image ({w} × {h})"));
    }
    let step = im.step as usize;
    if step < w * channels || im.data.len() < step * (h - 1) + w * channels {
        return Err(format!(
            "image data of {} bytes is too short for {w} × {h} {} with step {step}",
            im.data.len(),
            im.encoding
        ));
    }
    let mut rgb = image::RgbImage::new(im.width, im.height);
    for y in 0..h {
        let row = &im.data[y * step..y * step + w * channels];
        for x in 0..w {
            let px = match (channels, im.encoding.as_str()) {
                (1, _) => [row[x]; 3],
                (_, "bgr8") => [row[3 * x + 2], row[3 * x + 1], row[3 * x]],
                _ => [row[3 * x], row[3 * x + 1], row[3 * x + 2]],
            };
            rgb.put_pixel(x as u32, y as u32, image::Rgb(px));
        }
    }
    Ok(rgb)
}

fn write_plain(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

fn decode_header(data: &[u8]) -> std::result::Result<messages::Header, String> {
    let mut r = super::cdr::CdrReader::new(data).map_err(|e| e.to_string())?;
    let sec = r.i32().map_err(|e| e.to_string())?;
    let nanosec = r.u32().map_err(|e| e.to_string())?;
    let frame_id = r.string().map_err(|e| e.to_string())?;
    Ok(messages::Header {
        stamp: messages::Time { sec, nanosec },
        frame_id,
    })
}

/// Prepare the output directory: a new or empty directory, or an earlier dataset whose
/// frames are replaced.
fn prepare_out(out: &Path) -> Result<()> {
    if out.exists() {
        let mut entries = std::fs::read_dir(out).map_err(|e| Error::io(out, e))?;
        let empty = entries.next().is_none();
        if !empty && !out.join(format::DATASET_FILE).exists() {
            return Err(Error::invalid(format!(
                "{}: exists and is not a dataset (no {}); give a new or empty directory",
                out.display(),
                format::DATASET_FILE
            )));
        }
        let frames = out.join(MAP_DIR).join(FRAMES_DIR);
        if frames.exists() {
            std::fs::remove_dir_all(&frames).map_err(|e| Error::io(&frames, e))?;
        }
    }
    std::fs::create_dir_all(out.join(MAP_DIR)).map_err(|e| Error::io(out, e))
}

/// Copy a map directory's files (not its `frames/` or `.history/`) into `dst`.
fn copy_map(src: &Path, dst: &Path) -> Result<MapDir> {
    let map = MapDir::load(src)?;
    for e in std::fs::read_dir(src).map_err(|e| Error::io(src, e))? {
        let e = e.map_err(|e| Error::io(src, e))?;
        let p = e.path();
        if p.is_file() {
            let to = dst.join(e.file_name());
            std::fs::copy(&p, &to).map_err(|e| Error::io(&to, e))?;
        }
    }
    Ok(map)
}

/// What the phases of an import share: the bag, the parameters, the topics (checked), the
/// map and the rig.
struct Run<'a> {
    bag: &'a Bag,
    p: &'a RosbagParams,
    /// The bag's path, for messages.
    at: String,
    scan_topic: Option<&'a TopicInfo>,
    /// One per camera, in rig order.
    image_topics: Vec<&'a TopicInfo>,
    odom_topic: Option<&'a TopicInfo>,
    gt_topic: Option<&'a TopicInfo>,
    /// Image topic → camera.
    camera_of: HashMap<&'a str, usize>,
    map: Option<MapDir>,
    rig: Rig,
}

/// Messages read over both passes, reported to `progress(done, total)`.
struct Progress<'p> {
    done: u64,
    total: u64,
    progress: &'p dyn Fn(u64, u64),
}

impl Progress<'_> {
    /// One more message read; reported every `every` messages.
    fn tick(&mut self, every: u64) {
        self.done += 1;
        if self.done.is_multiple_of(every) {
            (self.progress)(self.done, self.total);
        }
    }

    fn finish(&self) {
        (self.progress)(self.total, self.total);
    }
}

/// The frames of an import.
struct Framed {
    frames: Vec<FrameRecord>,
    /// Per camera: image ordinal → the frames that use it.
    wanted_images: Vec<HashMap<u64, Vec<usize>>>,
    /// The first frame's stamp, nanoseconds.
    t0: i64,
}

/// Import `bag` into the dataset directory `out`. `progress(done, total)` counts messages
/// read over both passes (the second reads the image topics again for the chosen images).
pub fn import(
    bag: &Bag,
    out: &Path,
    p: &RosbagParams,
    progress: &dyn Fn(u64, u64),
) -> Result<ImportSummary> {
    let t_start = Instant::now();
    p.validate()?;
    let run = Run::open(bag, p)?;
    prepare_out(out)?;
    let map_dir = out.join(MAP_DIR);
    if let Some(src) = &p.map {
        copy_map(src, &map_dir)?;
    }

    // Pass 1: everything but the image data.
    let (c, report1, mut progress) = run.read_pass1(progress)?;

    // The laser's mounting.
    let mut notes = vec![];
    let (mount, upside_down) = laser_mount(&c, p, &mut notes);
    if let Some(f) = &c.ground_truth_frame
        && f != "map"
        && !f.is_empty()
    {
        notes.push(format!(
            "the ground-truth topic is in frame {f:?}; it is used as the map frame"
        ));
    }

    // The frames.
    let framed = run.frames(&c, &report1, mount, upside_down, &mut notes)?;

    // The sample frames (scan and ground truth), then pass 2: the chosen images.
    let frames_dir = map_dir.join(FRAMES_DIR);
    write_sample_frames(&frames_dir, &framed.frames)?;
    let report2 = run.read_images(&framed, &frames_dir, &mut progress)?;
    progress.finish();

    // dataset.json and frames.jsonl.
    let lidar = lidar_settings(&framed.frames, &mut notes);
    let lost = lost_once(&report1, &report2);
    loss_notes(&c, &report1, &lost, &mut notes);
    let summary_notes = notes.clone();
    let info = run.dataset_info(&framed, lidar, notes);
    format::write(out, &info, &framed.frames)?;
    let mut undecodable = c.undecodable.clone();
    undecodable.retain(|_, n| *n > 0);
    let frames = &framed.frames;
    Ok(ImportSummary {
        bag: run.at,
        storage: bag.storage.name().into(),
        frames: frames.len(),
        frames_with_images: frames.iter().filter(|f| f.images.is_some()).count(),
        frames_with_odometry: frames.iter().filter(|f| f.odometry.is_some()).count(),
        frames_with_ground_truth: frames.iter().filter(|f| f.ground_truth.is_some()).count(),
        messages_read: report1.messages + report2.messages,
        undecodable,
        lost,
        damage: report1.damage,
        laser_pose: mount,
        laser_upside_down: upside_down,
        notes: summary_notes,
        elapsed_ms: t_start.elapsed().as_secs_f64() * 1e3,
    })
}

impl<'a> Run<'a> {
    /// The topics, the map and the rig of an import, checked before any work.
    fn open(bag: &'a Bag, p: &'a RosbagParams) -> Result<Run<'a>> {
        let at = bag.path.display().to_string();
        // Topics, checked before any work.
        let scan_topic = p
            .scan_topic
            .as_deref()
            .map(|t| topics::check(bag, t, Role::Scan))
            .transpose()?;
        let image_topics = p
            .image_topics
            .iter()
            .map(|t| topics::check(bag, t, Role::Image))
            .collect::<Result<Vec<_>>>()?;
        for (i, t) in p.image_topics.iter().enumerate() {
            if p.image_topics[..i].contains(t) {
                return Err(Error::invalid(format!(
                    "--image-topics names {t} twice: one topic per camera"
                )));
            }
        }
        let odom_topic = p
            .odom_topic
            .as_deref()
            .map(|t| topics::check(bag, t, Role::Odometry))
            .transpose()?;
        let gt_topic = p
            .ground_truth_topic
            .as_deref()
            .map(|t| topics::check(bag, t, Role::GroundTruth))
            .transpose()?;
        // The map and the rig.
        let map = match &p.map {
            Some(m) => Some(MapDir::load(m)?),
            None => None,
        };
        let rig = map.as_ref().map(|m| m.rig.clone()).unwrap_or_default();
        if !image_topics.is_empty() && image_topics.len() != rig.cameras.len() {
            let names: Vec<&str> = rig.cameras.iter().map(|c| c.name.as_str()).collect();
            return Err(Error::invalid(format!(
                "--image-topics gives {} topics for a rig of {} cameras ({}): one topic per camera, in rig order{}",
                image_topics.len(),
                rig.cameras.len(),
                names.join(", "),
                if map.is_some() {
                    " (the rig is the map's rig.json)"
                } else {
                    " (the default rig; a --map with a rig.json sets another)"
                }
            )));
        }
        let camera_of: HashMap<&str, usize> = image_topics
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.as_str(), i))
            .collect();
        Ok(Run {
            bag,
            p,
            at,
            scan_topic,
            image_topics,
            odom_topic,
            gt_topic,
            camera_of,
            map,
            rig,
        })
    }

    /// Pass 1: everything but the image data, sorted by time; with the progress so far
    /// (its total counts both passes).
    fn read_pass1<'p>(
        &self,
        progress: &'p dyn Fn(u64, u64),
    ) -> Result<(Collected, ReadReport, Progress<'p>)> {
        let Run {
            bag,
            scan_topic,
            image_topics,
            odom_topic,
            gt_topic,
            camera_of,
            ..
        } = self;
        let tf_topics = ["/tf_static", "/tf"];
        let wanted1 = |topic: &str| {
            scan_topic.is_some_and(|t| t.name == topic)
                || camera_of.contains_key(topic)
                || odom_topic.is_some_and(|t| t.name == topic)
                || gt_topic.is_some_and(|t| t.name == topic)
                || tf_topics.contains(&topic)
        };
        let pass1_total: u64 = bag
            .topics
            .iter()
            .filter(|t| wanted1(&t.name))
            .map(|t| t.count)
            .sum();
        let pass2_total: u64 = image_topics.iter().map(|t| t.count).sum();
        let total = pass1_total + pass2_total;
        let mut c = Collected {
            images: vec![vec![]; image_topics.len()],
            ..Default::default()
        };
        let mut ordinals: HashMap<String, u64> = HashMap::new();
        let mut progress = Progress {
            done: 0,
            total,
            progress,
        };
        let report1 = bag.read(&wanted1, &mut |m: RawMessage| {
            progress.tick(256);
            let ordinal = {
                let o = ordinals.entry(m.topic.to_string()).or_default();
                *o += 1;
                *o - 1
            };
            collect(&mut c, m, ordinal, self)
        })?;
        c.sort_by_time();
        Ok((c, report1, progress))
    }

    /// The frames: one per anchor whose scan is usable, with the images, odometry and ground
    /// truth of its time.
    fn frames(
        &self,
        c: &Collected,
        report1: &ReadReport,
        mount: Option<[f64; 3]>,
        upside_down: bool,
        notes: &mut Vec<String>,
    ) -> Result<Framed> {
        let Run {
            p,
            at,
            scan_topic,
            image_topics,
            rig,
            ..
        } = self;
        let max_skew = seconds_to_ns(p.max_skew_s);
        let (anchor_stamps, anchors) = self.anchors(c, report1)?;
        let t0 = anchor_stamps[anchors[0]];
        let mut frames: Vec<FrameRecord> = vec![];
        // Per camera: image ordinal → the frames that use it.
        let mut wanted_images: Vec<HashMap<u64, Vec<usize>>> =
            vec![HashMap::new(); image_topics.len()];
        let mut missing_images = vec![0usize; image_topics.len()];
        let mut bad_scans = 0usize;
        let mut first_bad_scan = None;
        for &a in &anchors {
            let t = anchor_stamps[a];
            let id = format!("{:06}", frames.len());
            let scan = if scan_topic.is_some() {
                let s = to_scan(&c.scans[a].value, mount, upside_down);
                if let Err(e) = s.validate(&format!("{at}: scan at {t} ns")) {
                    bad_scans += 1;
                    first_bad_scan.get_or_insert(e.to_string());
                    continue;
                }
                Some(s)
            } else {
                None
            };
            let chosen = nearest_images(c, t, max_skew, &mut missing_images);
            let all_images = !chosen.is_empty() && chosen.iter().all(Option::is_some);
            let index = frames.len();
            if all_images {
                for (cam, k) in chosen.iter().enumerate() {
                    wanted_images[cam]
                        .entry(k.expect("all present"))
                        .or_default()
                        .push(index);
                }
            }
            frames.push(FrameRecord {
                id: id.clone(),
                t: gap(t0, t) as f64 / 1e9,
                ground_truth: pose_at(&c.ground_truth, t, max_skew),
                odometry: pose_at(&c.odometry, t, max_skew),
                scan,
                detections: None,
                visible: None,
                images: all_images.then(|| frame_images(rig, &id)),
            });
        }
        if frames.is_empty() {
            return Err(Error::invalid(format!(
                "{at}: no frame: all {bad_scans} scans at the frame times are unusable (first: {})",
                first_bad_scan.unwrap_or_default()
            )));
        }
        if bad_scans > 0 {
            notes.push(format!(
                "{bad_scans} frames dropped for an unusable scan (first: {})",
                first_bad_scan.unwrap_or_default()
            ));
        }
        for (cam, n) in missing_images.iter().enumerate() {
            if *n > 0 {
                notes.push(format!(
                    "{n} frames without images: camera {} ({}) had no image within {} s",
                    rig.cameras[cam].name, image_topics[cam].name, p.max_skew_s
                ));
            }
        }
        Ok(Framed {
            frames,
            wanted_images,
            t0,
        })
    }

    /// The stamps of the topic that paces the frames (the scans, else the first camera's
    /// images) and the indices of the frames' anchors among them.
    fn anchors(&self, c: &Collected, report1: &ReadReport) -> Result<(Vec<i64>, Vec<usize>)> {
        let Run {
            p, at, scan_topic, ..
        } = self;
        let period_ns = seconds_to_ns(p.period_s);
        let anchor_stamps: Vec<i64> = if scan_topic.is_some() {
            c.scans.iter().map(|s| s.ns).collect()
        } else {
            c.images[0].iter().map(|s| s.ns).collect()
        };
        let anchors = frame_anchors(&anchor_stamps, period_ns);
        if anchors.is_empty() {
            let lost = report1.lost_total();
            return Err(Error::invalid(format!(
                "{at}: no frame: the {} topic yielded no readable message{}",
                if scan_topic.is_some() {
                    "scan"
                } else {
                    "first camera's"
                },
                if lost > 0 || !c.undecodable.is_empty() {
                    format!(
                        " ({lost} lost to damage, {} undecodable{})",
                        c.undecodable.values().sum::<u64>(),
                        c.first_error
                            .as_ref()
                            .map(|e| format!("; first: {e}"))
                            .unwrap_or_default()
                    )
                } else {
                    String::new()
                }
            )));
        }
        Ok((anchor_stamps, anchors))
    }

    /// Pass 2: the chosen images, written into their frames' directories.
    fn read_images(
        &self,
        framed: &Framed,
        frames_dir: &Path,
        progress: &mut Progress,
    ) -> Result<ReadReport> {
        let Run {
            bag,
            p,
            at,
            image_topics,
            camera_of,
            rig,
            ..
        } = self;
        let Framed {
            frames,
            wanted_images,
            ..
        } = framed;
        let mut report2 = ReadReport::default();
        if !image_topics.is_empty() {
            let mut ordinals: HashMap<usize, u64> = HashMap::new();
            let mut failure: Option<Error> = None;
            let wanted2 = |topic: &str| camera_of.contains_key(topic);
            report2 = bag.read(&wanted2, &mut |m: RawMessage| {
                progress.tick(64);
                let cam = camera_of[m.topic];
                let ordinal = {
                    let o = ordinals.entry(cam).or_default();
                    *o += 1;
                    *o - 1
                };
                let Some(users) = wanted_images[cam].get(&ordinal) else {
                    return Ok(());
                };
                let jpeg = messages::decode(m.type_name, m.data)
                    .ok_or_else(|| format!("has type {}, not an image type", m.type_name))
                    .and_then(|d| d.map_err(|e| e.to_string()))
                    .and_then(|msg| image_to_jpeg(&msg, p.jpeg_quality, bag.max_import_bytes))
                    .map_err(|e| {
                        Error::format(format!("{at}: {} message {ordinal}", m.topic), e)
                    })?;
                for &f in users {
                    let path = frames_dir
                        .join(&frames[f].id)
                        .join(camera_image_file(&rig.cameras[cam].name));
                    if let Err(e) = write_plain(&path, &jpeg) {
                        failure.get_or_insert(e);
                    }
                }
                Ok(())
            })?;
            if let Some(e) = failure {
                return Err(e);
            }
        }
        Ok(report2)
    }

    /// `dataset.json`: where the frames came from, the lidar, the map, and the notes after
    /// one on the import itself.
    fn dataset_info(
        &self,
        framed: &Framed,
        lidar: LidarSettings,
        notes: Vec<String>,
    ) -> DatasetInfo {
        let Run {
            bag,
            p,
            at,
            scan_topic,
            image_topics,
            map,
            rig,
            ..
        } = self;
        let frames = &framed.frames;
        let mut info_notes = vec![format!(
            "imported from the ROS 2 bag {} ({}): {} frames, one every {} s at the {} stamps{}",
            at,
            bag.storage.name(),
            frames.len(),
            p.period_s,
            if scan_topic.is_some() {
                "scan"
            } else {
                "first camera's"
            },
            if map.is_some() {
                String::new()
            } else {
                "; no map: give --map MAPDIR (or put a map into map/) for the commands that need one"
                    .into()
            }
        )];
        info_notes.extend(notes);
        DatasetInfo {
            format: FORMAT.into(),
            name: dataset_name(&bag.path),
            source: format::Source::Rosbag {
                bag: at.clone(),
                storage: bag.storage.name().into(),
                start_stamp_ns: framed.t0,
                scan_topic: p.scan_topic.clone(),
                image_topics: p.image_topics.clone(),
                odom_topic: p.odom_topic.clone(),
                ground_truth_topic: p.ground_truth_topic.clone(),
            },
            seed: None,
            map: MAP_DIR.into(),
            rig: (!image_topics.is_empty()).then(|| rig.clone()),
            lidar,
            recognition: None,
            perception: None,
            annotation: None,
            trajectory: None,
            odometry_noise: None,
            truth: None,
            frames: frames.len(),
            has_detections: false,
            free_area_m2: map
                .as_ref()
                .and_then(|m| m.occupancy.as_ref())
                .map(format::free_area_m2)
                .unwrap_or(0.0),
            notes: info_notes,
        }
    }
}

/// Keep what pass 1 needs of the message `m`, the `ordinal`th of its topic: an image's
/// stamp, a scan, a pose sample, a TF message. An XCDR2 message refuses the import (a
/// message that does not decode is counted and skipped).
fn collect(c: &mut Collected, m: RawMessage, ordinal: u64, run: &Run) -> Result<()> {
    let Run {
        at,
        scan_topic,
        odom_topic,
        gt_topic,
        camera_of,
        ..
    } = run;
    if let Some(why) = super::cdr::xcdr2_refusal(m.data) {
        return Err(Error::format(
            format!("{at}: topic {} message {ordinal}", m.topic),
            why,
        ));
    }
    if let Some(&cam) = camera_of.get(m.topic) {
        match decode_header(m.data) {
            Ok(h) => c.images[cam].push(Stamped {
                ns: stamp_ns(&h, m.log_time_ns),
                value: ordinal,
            }),
            Err(e) => c.bad(m.topic, e),
        }
        return Ok(());
    }
    let msg = match messages::decode(m.type_name, m.data) {
        None => return Ok(()), // e.g. an unexpected type on /tf
        Some(Err(e)) => {
            c.bad(m.topic, e.to_string());
            return Ok(());
        }
        Some(Ok(msg)) => msg,
    };
    let is = |t: Option<&TopicInfo>| t.is_some_and(|t| t.name == m.topic);
    match &msg {
        Message::Tf(tf) if m.topic == "/tf_static" => c.tf_static.add(tf, false),
        Message::Tf(tf) if m.topic == "/tf" => c.tf_dynamic.add(tf, true),
        Message::LaserScan(s) if is(*scan_topic) => c.scans.push(Stamped {
            ns: stamp_ns(&s.header, m.log_time_ns),
            value: s.clone(),
        }),
        _ => {
            if let Some((h, pose)) = msg.pose() {
                let sample = Stamped {
                    ns: stamp_ns(h, m.log_time_ns),
                    value: pose2(&pose),
                };
                if is(*odom_topic) {
                    if c.odom_child_frame.is_none()
                        && let Message::Odometry(o) = &msg
                    {
                        c.odom_child_frame = Some(o.child_frame_id.clone());
                    }
                    c.odometry.push(sample.clone());
                }
                if is(*gt_topic) {
                    c.ground_truth_frame.get_or_insert(h.frame_id.clone());
                    c.ground_truth.push(sample);
                }
            }
        }
    }
    Ok(())
}

/// The laser's mounting in the robot frame from TF, and whether it is upside down; a note
/// says where it was found, or that it was not.
fn laser_mount(
    c: &Collected,
    p: &RosbagParams,
    notes: &mut Vec<String>,
) -> (Option<[f64; 3]>, bool) {
    let base_frame = p
        .base_frame
        .clone()
        .or_else(|| c.odom_child_frame.clone().filter(|f| !f.is_empty()))
        .unwrap_or_else(|| "base_link".to_string());
    let laser_frame = c.scans.first().map(|s| s.value.header.frame_id.clone());
    let mut mount = None;
    let mut upside_down = false;
    if let Some(laser) = &laser_frame {
        let found = c
            .tf_static
            .lookup(&base_frame, laser)
            .map(|t| (t, "/tf_static"))
            .or_else(|| {
                let mut all = c.tf_static.clone();
                all.merge_missing(&c.tf_dynamic);
                all.lookup(&base_frame, laser).map(|t| (t, "/tf"))
            });
        match found {
            Some((t, from)) => {
                let (pose, flipped) = planar(&t);
                mount = Some(pose);
                upside_down = flipped;
                notes.push(format!(
                    "laser frame {laser:?} mounted at x {:.3} m, y {:.3} m, heading {:.4} rad in {base_frame:?} (from {from}){}",
                    pose[0],
                    pose[1],
                    pose[2],
                    if flipped {
                        "; upside down: beam angles negated"
                    } else {
                        ""
                    }
                ));
            }
            None => notes.push(format!(
                "no TF from {base_frame:?} to the laser frame {laser:?} (frames in TF: {}): scans are taken as mounted at the robot's origin",
                {
                    let mut f = c.tf_static.frames();
                    f.extend(c.tf_dynamic.frames());
                    f.sort();
                    f.dedup();
                    if f.is_empty() {
                        "none".to_string()
                    } else {
                        f.join(", ")
                    }
                }
            )),
        }
    }
    (mount, upside_down)
}

/// Per camera, the ordinal of its image nearest in time to `t` within `max_skew`; a camera
/// without one counts in `missing_images`.
fn nearest_images(
    c: &Collected,
    t: i64,
    max_skew: i64,
    missing_images: &mut [usize],
) -> Vec<Option<u64>> {
    c.images
        .iter()
        .enumerate()
        .map(|(cam, imgs)| {
            let k = nearest(imgs, t, max_skew).map(|k| imgs[k].value);
            if k.is_none() {
                missing_images[cam] += 1;
            }
            k
        })
        .collect()
}

/// The images of the frame `id`, one per camera of the rig, as paths in the dataset.
fn frame_images(rig: &Rig, id: &str) -> Vec<String> {
    rig.cameras
        .iter()
        .map(|cam| {
            format!(
                "{MAP_DIR}/{FRAMES_DIR}/{id}/{}",
                camera_image_file(&cam.name)
            )
        })
        .collect()
}

/// The sample frames' scans and ground truth. Written plainly, not atomically (as are the
/// images of pass 2): nobody reads a dataset being imported, and fsyncing thousands of small
/// files made the import several times slower; dataset.json and frames.jsonl, which make the
/// directory a dataset, are written last and atomically.
fn write_sample_frames(frames_dir: &Path, frames: &[FrameRecord]) -> Result<()> {
    for f in frames {
        let dir = frames_dir.join(&f.id);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        if let Some(scan) = &f.scan {
            let mut text = scan.to_json_pretty();
            text.push('\n');
            write_plain(&dir.join(SCAN_FILE), text.as_bytes())?;
        }
        if let Some(g) = &f.ground_truth {
            let mut text = serde_json::to_string_pretty(g).expect("a pose serialises");
            text.push('\n');
            write_plain(&dir.join(POSE_FILE), text.as_bytes())?;
        }
    }
    Ok(())
}

/// The dataset's lidar: the first scan's, else a placeholder (and a note saying so).
fn lidar_settings(frames: &[FrameRecord], notes: &mut Vec<String>) -> LidarSettings {
    let first_scan = frames.iter().find_map(|f| f.scan.as_ref());
    match first_scan {
        Some(s) => LidarSettings {
            beams: s.ranges.len(),
            fov_deg: (s.angle_increment.abs() * s.ranges.len() as f64)
                .to_degrees()
                .min(360.0),
            range_min_m: s.range_min,
            range_max_m: s.range_max,
            noise_sigma_m: 0.0,
            dropout_prob: 0.0,
        },
        None => {
            notes.push(
                "no scan topic: `lidar` is a placeholder (1 beam, 360°, 0–1 m) and frames carry no scan"
                    .into(),
            );
            LidarSettings {
                beams: 1,
                fov_deg: 360.0,
                range_min_m: 0.0,
                range_max_m: 1.0,
                noise_sigma_m: 0.0,
                dropout_prob: 0.0,
            }
        }
    }
}

/// The messages lost to damage, per topic, over both passes.
fn lost_once(report1: &ReadReport, report2: &ReadReport) -> BTreeMap<String, u64> {
    let mut lost = report1.lost.clone();
    for (t, n) in &report2.lost {
        // Pass 2 re-reads the same damage: count each loss once.
        let e = lost.entry(t.clone()).or_default();
        *e = (*e).max(*n);
    }
    lost
}

/// Notes on the damage met and the messages that could not be decoded.
fn loss_notes(
    c: &Collected,
    report1: &ReadReport,
    lost: &BTreeMap<String, u64>,
    notes: &mut Vec<String>,
) {
    let lost_total: u64 = lost.values().sum();
    if !report1.damage.is_empty() {
        notes.push(format!(
            "damaged bag: {} messages lost{} ({})",
            lost_total,
            if report1.lost_uncounted {
                " and more not counted"
            } else {
                ""
            },
            report1.damage.join("; ")
        ));
    }
    if !c.undecodable.is_empty() {
        notes.push(format!(
            "{} messages could not be decoded and were skipped (first: {})",
            c.undecodable.values().sum::<u64>(),
            c.first_error.clone().unwrap_or_default()
        ));
    }
}

/// The dataset's name: the bag's file name without `.mcap` or `.db3`.
fn dataset_name(bag: &Path) -> String {
    bag.file_name()
        .map(|n| {
            let n = n.to_string_lossy();
            n.trim_end_matches(".mcap")
                .trim_end_matches(".db3")
                .to_string()
        })
        .unwrap_or_else(|| "rosbag".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(ns: i64, x: f64, th: f64) -> Stamped<Pose2> {
        Stamped {
            ns,
            value: Pose2::new(x, 0.0, th),
        }
    }

    #[test]
    fn poses_interpolate_only_across_short_gaps() {
        let v = vec![s(0, 0.0, 3.0), s(100, 1.0, -3.0), s(1000, 5.0, 0.0)];
        assert_eq!(pose_at(&v, 100, 60).unwrap().x, 1.0);
        let mid = pose_at(&v, 50, 60).unwrap();
        assert!((mid.x - 0.5).abs() < 1e-12);
        // The short way round through ±π.
        assert!((mid.theta.abs() - std::f64::consts::PI).abs() < 0.3);
        // A 900 ns gap: the nearest within 60 ns, else nothing.
        assert_eq!(pose_at(&v, 150, 60).unwrap().x, 1.0);
        assert!(pose_at(&v, 500, 60).is_none());
        assert!(pose_at(&v, 2000, 60).is_none());
        assert!(pose_at(&[], 0, 60).is_none());
    }

    #[test]
    fn anchors_follow_the_period() {
        let stamps: Vec<i64> = (0..11).map(|k| k * 200).collect();
        assert_eq!(frame_anchors(&stamps, 400), vec![0, 2, 4, 6, 8, 10]);
        assert_eq!(frame_anchors(&stamps, 0).len(), 11);
        // A period shorter than the spacing never repeats a scan.
        assert_eq!(frame_anchors(&stamps, 50).len(), 11);
        assert!(frame_anchors(&[], 400).is_empty());
    }

    /// `f(arg)` on a thread of its own, failing when it takes more than two seconds.
    fn within_2s<A: Send + 'static, T: Send + 'static>(arg: A, f: fn(A) -> T) -> T {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(f(arg));
        });
        rx.recv_timeout(std::time::Duration::from_secs(2))
            .expect("finished within 2 s, without panicking")
    }

    #[test]
    fn anchors_of_mixed_clocks_take_no_time() {
        // A scan stamped in simulated time (1 s) and one in wall-clock time (2023): one
        // anchor each, not 1.7 × 10⁹ ticks walked between them.
        let stamps = vec![1_000_000_000, 1_700_000_000_000_000_000];
        let got = within_2s(stamps, |s| frame_anchors(&s, 1_000_000_000));
        assert_eq!(got, [0, 1]);
        // The whole range of i64 at 1 ns.
        let got = within_2s(vec![i64::MIN, 0, i64::MAX], |s| frame_anchors(&s, 1));
        assert_eq!(got, [0, 1, 2]);
        // A period of i64::MAX from 0 to i64::MAX: the last tick is past i64.
        let got = within_2s(vec![0, i64::MAX], |s| frame_anchors(&s, i64::MAX));
        assert_eq!(got, [0, 1]);
        let stamps: Vec<i64> = vec![0, 90, 100, 110, 5_000, 5_049, 5_051, 10_000];
        assert_eq!(frame_anchors(&stamps, 100), [0, 2, 3, 4, 6, 7]);
        assert_eq!(frame_anchors(&stamps, 10), [0, 1, 2, 3, 4, 5, 6, 7]);
    }

    /// The anchors by walking every tick (the definition; slow across long gaps).
    fn anchors_tick_by_tick(stamps: &[i64], period_ns: i64) -> Vec<usize> {
        let (first, last) = (stamps[0], stamps[stamps.len() - 1]);
        let mut out: Vec<usize> = vec![];
        let mut tick = first;
        while tick <= last + period_ns / 2 {
            let i = stamps.partition_point(|&s| s < tick);
            let j = match (i.checked_sub(1), stamps.get(i)) {
                (Some(b), Some(&a)) if tick - stamps[b] <= a - tick => b,
                (Some(b), None) => b,
                _ => i,
            };
            if out.last() != Some(&j) {
                out.push(j);
            }
            tick += period_ns;
        }
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(500))]
        #[test]
        fn jumping_over_ticks_picks_what_walking_them_picks(
            mut stamps in proptest::collection::vec(-3_000i64..3_000, 1..12),
            period in 1i64..400,
        ) {
            stamps.sort();
            proptest::prop_assert_eq!(
                frame_anchors(&stamps, period),
                anchors_tick_by_tick(&stamps, period)
            );
        }
    }

    #[test]
    fn stamps_and_skews_at_the_ends_of_i64_do_not_overflow() {
        // A log time past i64::MAX saturates instead of wrapping negative.
        assert_eq!(stamp_ns(&Default::default(), u64::MAX), i64::MAX);
        // Samples 2⁶⁴ ns apart, --max-skew beyond i64: interpolated halfway.
        let v = vec![s(i64::MIN + 1, 0.0, 0.0), s(i64::MAX, 2.0, 0.0)];
        let mid = within_2s(v, |v| pose_at(&v, 0, i64::MAX)).unwrap();
        assert!((mid.x - 1.0).abs() < 1e-9, "{mid:?}");
        // Nearest within a skew of i64::MAX, either side.
        let v = vec![s(i64::MIN, 0.0, 0.0), s(i64::MIN + 10, 1.0, 0.0)];
        assert_eq!(nearest(&v, i64::MAX, i64::MAX), None);
        assert_eq!(nearest(&v, i64::MIN + 9, 3), Some(1));
        let v = vec![s(i64::MAX, 3.0, 0.0)];
        assert_eq!(nearest(&v, i64::MIN, i64::MAX), None);
        assert_eq!(nearest(&v, -1, i64::MAX), None);
        assert_eq!(nearest(&v, 0, i64::MAX), Some(0));
    }

    #[test]
    fn float32_fields_keep_their_value_and_lose_the_noise() {
        for v in [0.1f32, 5.3023, -std::f32::consts::PI, 1e-7, 12.0, f32::MAX] {
            assert_eq!(f32_value(v) as f32, v);
        }
        assert_eq!(f32_value(0.1), 0.1);
    }

    #[test]
    fn images_are_decoded_within_the_cap() {
        // A 100 × 100 grey PNG: 10,000 bytes decoded, 30,000 as RGB.
        let mut png = vec![];
        image::GrayImage::new(100, 100)
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let msg = Message::CompressedImage(CompressedImage {
            header: Default::default(),
            format: "png".into(),
            data: png,
        });
        assert!(image_to_jpeg(&msg, 90, 1 << 20).is_ok());
        for cap in [5_000, 20_000] {
            let e = image_to_jpeg(&msg, 90, cap).unwrap_err();
            assert!(e.contains("--max-import-bytes"), "{cap}: {e}");
        }
        let raw = Message::Image(Image {
            header: Default::default(),
            height: 100,
            width: 100,
            encoding: "mono8".into(),
            is_bigendian: 0,
            step: 100,
            data: vec![0; 10_000],
        });
        assert!(image_to_jpeg(&raw, 90, 1 << 20).is_ok());
        let e = image_to_jpeg(&raw, 90, 20_000).unwrap_err();
        assert!(
            e.contains("100 × 100") && e.contains("--max-import-bytes"),
            "{e}"
        );
    }

    #[test]
    fn raw_images_by_encoding() {
        let im = |enc: &str, data: Vec<u8>, step| Image {
            header: Default::default(),
            height: 1,
            width: 2,
            encoding: enc.into(),
            is_bigendian: 0,
            step,
            data,
        };
        let rgb = raw_to_rgb(&im("bgr8", vec![1, 2, 3, 4, 5, 6], 6)).unwrap();
        assert_eq!(rgb.get_pixel(0, 0).0, [3, 2, 1]);
        let mono = raw_to_rgb(&im("mono8", vec![9, 8, 0, 0], 4)).unwrap();
        assert_eq!(mono.get_pixel(1, 0).0, [8, 8, 8]);
        assert!(
            raw_to_rgb(&im("rgb8", vec![1, 2], 6))
                .unwrap_err()
                .contains("too short")
        );
        assert!(
            raw_to_rgb(&im("16UC1", vec![0; 4], 4))
                .unwrap_err()
                .contains("not supported")
        );
    }
}
