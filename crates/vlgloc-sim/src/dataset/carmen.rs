//! Corrected CARMEN laser logs (e.g. the Radish `intel.log`, `csail.log`) as evaluation
//! datasets: `vlgloc import carmen LOG[.gz] --out DIR`.
//!
//! A log holds one message per line; `#` lines are comments. Only `FLASER` lines are used:
//! `FLASER n r_1 … r_n x y θ odom_x odom_y odom_θ ipc_timestamp hostname logger_timestamp`,
//! where in a *corrected* log `x y θ` is the corrected laser pose (the ground truth) and
//! `odom_*` the odometry. In the Radish corrected logs `odom_*` equals `x y θ` in every line
//! (the raw odometry was replaced too); the import says so in a note and in its summary,
//! since tracking on such a log has error-free odometry. Other messages (`ODOM`, `PARAM`,
//! `NEFF`, …) are skipped: their stamps are not those of the scans (CSAIL's are rounded to
//! 10⁴ s, Intel's include zeros), so they cannot be matched to the scans.
//!
//! The beams carry no angles. They span `fov_deg` (180° unless told otherwise) centred
//! straight ahead, evenly spaced from −fov/2: an even count is spaced fov/n (180 beams: 1°,
//! −90° … +89°), an odd count fov/(n − 1) (361 beams: 0.5°, −90° … +90°). Readings at or
//! beyond `range_max_m` (the logs' maxima such as 81.91 mean "no return") are no return.
//!
//! The occupancy map is built by mapping with known poses: every valid beam lowers the
//! log-odds of the cells it crosses and raises that of its end cell; cells end up occupied
//! above +`occupied_log_odds`, free below −`free_log_odds`, unknown otherwise. This is not a
//! rasterisation of shapes (`map::raster`): only the grid's extent is found the same way
//! ([`GridCover`]), and beams are traced with [`bresenham`] lines.

use crate::dataset::format::{
    self, DatasetInfo, FORMAT, FrameRecord, LidarSettings, MAP_DIR, Source,
};
use std::io::Read;
use std::path::Path;
use vlgloc_core::error::{Error, Result};
use vlgloc_core::geometry::Pose2;
use vlgloc_core::limits::{Limits, MAX_IMPORT_BYTES};
use vlgloc_core::map::grid::bresenham;
use vlgloc_core::map::occupancy::{FREE, OCCUPIED, UNKNOWN};
use vlgloc_core::map::raster::GridCover;
use vlgloc_core::map::{FOOTPRINTS_FILE, FootprintMap, OccupancyGrid, geojson, ros};
use vlgloc_core::observation::Scan;

/// One `FLASER` message.
#[derive(Clone, Debug, PartialEq)]
pub struct LaserMessage {
    /// 1-based line number in the log.
    pub line: usize,
    pub ranges: Vec<f64>,
    /// Corrected laser pose.
    pub pose: Pose2,
    pub odometry: Pose2,
    pub timestamp: f64,
}

/// Parse the `FLASER` messages of a log. Errors name the line and the field.
pub fn parse_log(text: &str, location: &str) -> Result<Vec<LaserMessage>> {
    let mut out = vec![];
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split_whitespace();
        if fields.next() != Some("FLASER") {
            continue;
        }
        out.push(parse_flaser(fields.collect(), i + 1, location)?);
    }
    Ok(out)
}

fn parse_flaser(f: Vec<&str>, line: usize, location: &str) -> Result<LaserMessage> {
    let at = |what: String| Error::format(format!("{location}: line {line}"), what);
    let num = |k: usize, name: &str| -> Result<f64> {
        let s = f
            .get(k)
            .ok_or_else(|| at(format!("FLASER: missing field `{name}` (field {})", k + 2)))?;
        let v: f64 = s
            .parse()
            .map_err(|_| at(format!("FLASER: field `{name}` is not a number: {s:?}")))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(at(format!(
                "FLASER: field `{name}` must be finite, got {s:?}"
            )))
        }
    };
    let n_text = f
        .first()
        .ok_or_else(|| at("FLASER: missing the beam count".into()))?;
    let n: usize = n_text.parse().map_err(|_| {
        at(format!(
            "FLASER: the beam count is not a whole number: {n_text:?}"
        ))
    })?;
    if n == 0 || n > 100_000 {
        return Err(at(format!(
            "FLASER: beam count must be 1..=100000, got {n}"
        )));
    }
    if f.len() < 1 + n + 6 {
        return Err(at(format!(
            "FLASER: {n} beams need at least {} fields after the count (ranges, x y θ, odom x y θ), found {}",
            n + 6,
            f.len() - 1
        )));
    }
    let mut ranges = Vec::with_capacity(n);
    for k in 0..n {
        let r = num(1 + k, &format!("range {}", k + 1))?;
        if r < 0.0 {
            return Err(at(format!("FLASER: range {} is negative: {r}", k + 1)));
        }
        ranges.push(r);
    }
    let b = 1 + n;
    let pose = Pose2::new(num(b, "x")?, num(b + 1, "y")?, num(b + 2, "theta")?);
    let odometry = Pose2::new(
        num(b + 3, "odom_x")?,
        num(b + 4, "odom_y")?,
        num(b + 5, "odom_theta")?,
    );
    let timestamp = f
        .get(b + 6)
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .unwrap_or(0.0);
    Ok(LaserMessage {
        line,
        ranges,
        pose,
        odometry,
        timestamp,
    })
}

/// Read a log file, gunzipping `*.gz`, of at most [`MAX_IMPORT_BYTES`].
pub fn read_log(path: &Path) -> Result<Vec<LaserMessage>> {
    read_log_within(path, MAX_IMPORT_BYTES)
}

/// Read a log file, gunzipping `*.gz`: the file and its text at most `max_bytes` each.
pub fn read_log_within(path: &Path, max_bytes: u64) -> Result<Vec<LaserMessage>> {
    let at = path.display().to_string();
    let too_long = |what: &str| {
        Error::format(
            at.clone(),
            format!("{what} more than {max_bytes} bytes (--max-import-bytes)"),
        )
    };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut bytes = vec![];
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_long("the log is"));
    }
    if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut text = vec![];
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .take(max_bytes.saturating_add(1))
            .read_to_end(&mut text)
            .map_err(|e| Error::format(at.clone(), format!("gzip: {e}")))?;
        if text.len() as u64 > max_bytes {
            return Err(too_long("the log gunzips to"));
        }
        bytes = text;
    }
    let text = String::from_utf8(bytes)
        .map_err(|e| Error::format(at.clone(), format!("not UTF-8 text: {e}")))?;
    parse_log(&text, &at)
}

/// How a log becomes a dataset.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImportParams {
    pub fov_deg: f64,
    /// Readings at or beyond this are no return (and not used for mapping).
    pub range_max_m: f64,
    /// Readings below this are no return.
    pub range_min_m: f64,
    pub resolution_m: f64,
    pub free_log_odds: f64,
    pub occupied_log_odds: f64,
    /// Use every `stride`-th scan as a frame (all scans build the map).
    pub stride: usize,
    /// The most bytes the log may hold, and its text once gunzipped.
    #[serde(default = "default_max_import_bytes")]
    pub max_import_bytes: u64,
}

fn default_max_import_bytes() -> u64 {
    MAX_IMPORT_BYTES
}

impl Default for ImportParams {
    fn default() -> Self {
        ImportParams {
            fov_deg: 180.0,
            range_max_m: 40.0,
            range_min_m: 0.05,
            resolution_m: 0.05,
            free_log_odds: 0.8,
            occupied_log_odds: 0.8,
            stride: 1,
            max_import_bytes: MAX_IMPORT_BYTES,
        }
    }
}

impl ImportParams {
    pub fn validate(&self) -> Result<()> {
        let ok = self.fov_deg > 0.0
            && self.fov_deg <= 360.0
            && self.range_max_m > self.range_min_m
            && self.range_min_m >= 0.0
            && self.range_max_m.is_finite()
            && (0.01..=1.0).contains(&self.resolution_m)
            && self.free_log_odds > 0.0
            && self.occupied_log_odds > 0.0
            && self.stride >= 1
            && self.max_import_bytes >= 1;
        ok.then_some(()).ok_or_else(|| {
            Error::invalid(format!("carmen import parameters out of range: {self:?}"))
        })
    }

    /// The beam geometry of an `n`-beam scan: (angle_min, angle_increment).
    pub fn beam_angles(&self, n: usize) -> (f64, f64) {
        let fov = self.fov_deg.to_radians();
        let inc = if n % 2 == 1 && n > 1 {
            fov / (n - 1) as f64
        } else {
            fov / n as f64
        };
        (-fov / 2.0, inc)
    }
}

/// The scan of a message in `sensor_msgs/LaserScan` fields (laser frame = the pose given).
pub fn to_scan(m: &LaserMessage, p: &ImportParams) -> Scan {
    let (angle_min, angle_increment) = p.beam_angles(m.ranges.len());
    Scan {
        angle_min,
        angle_increment,
        range_min: p.range_min_m,
        range_max: p.range_max_m,
        ranges: m
            .ranges
            .iter()
            .map(|&r| (r >= p.range_min_m && r < p.range_max_m).then_some(r))
            .collect(),
        pose: None,
    }
}

/// Occupancy grid by mapping with known poses, of at most the cells the map loader accepts
/// (`Limits::max_grid_cells`).
pub fn build_map(messages: &[LaserMessage], p: &ImportParams) -> Result<OccupancyGrid> {
    if messages.is_empty() {
        return Err(Error::invalid("the log has no FLASER message"));
    }
    // Bounds: every pose and every valid end point, plus a margin.
    let mut bb = vlgloc_core::geometry::Aabb::empty();
    let ends = |m: &LaserMessage| {
        let (a0, inc) = p.beam_angles(m.ranges.len());
        let pose = m.pose;
        m.ranges
            .iter()
            .enumerate()
            .filter(|(_, r)| **r >= p.range_min_m && **r < p.range_max_m)
            .map(move |(i, r)| {
                pose.transform_point({
                    let a = a0 + i as f64 * inc;
                    [r * a.cos(), r * a.sin()]
                })
            })
            .collect::<Vec<_>>()
    };
    for m in messages {
        bb.include([m.pose.x, m.pose.y]);
        for e in ends(m) {
            bb.include(e);
        }
    }
    let res = p.resolution_m;
    let cover = GridCover::around(&bb, 1.0, res, 0.0);
    let (width, height) = (cover.width, cover.height);
    // The map loader's cap: a map the import writes can be loaded.
    let max_cells = Limits::command_line().max_grid_cells;
    if width.saturating_mul(height) > max_cells {
        return Err(Error::invalid(format!(
            "the log spans {:.0} m × {:.0} m: too large a map at {res} m (more than the {max_cells} cells a map may hold)",
            bb.width(),
            bb.height()
        )));
    }
    let mut grid = cover.filled(UNKNOWN);
    let mut log_odds = vec![0f32; width * height];
    let cell = |q: [f64; 2]| -> Option<(i64, i64)> {
        let g = grid.world_to_grid(q);
        Some((g[0].floor() as i64, g[1].floor() as i64))
    };
    for m in messages {
        let Some(start) = cell([m.pose.x, m.pose.y]) else {
            continue;
        };
        for e in ends(m) {
            let Some(end) = cell(e) else { continue };
            bresenham(start, end, |c, r, last| {
                if c < 0 || r < 0 || c >= width as i64 || r >= height as i64 {
                    return;
                }
                let i = r as usize * width + c as usize;
                if last {
                    log_odds[i] += 0.9;
                } else {
                    log_odds[i] -= 0.4;
                }
                log_odds[i] = log_odds[i].clamp(-6.0, 6.0);
            });
        }
    }
    for (v, l) in grid.cells.iter_mut().zip(&log_odds) {
        *v = if *l as f64 >= p.occupied_log_odds {
            OCCUPIED
        } else if *l as f64 <= -p.free_log_odds {
            FREE
        } else {
            UNKNOWN
        };
    }
    Ok(grid)
}

/// The note of a log whose odometry fields are its corrected poses.
pub const ODOMETRY_IS_REFERENCE: &str = "the log's odom_x odom_y odom_theta equal its corrected pose in every FLASER line: the frames' odometry is the reference trajectory's, without error (tracking on it does not test odometry drift)";

/// What an import produced.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImportSummary {
    pub messages: usize,
    pub frames: usize,
    pub beams: usize,
    /// Every scan's `odom_*` equals its corrected pose (as in the Radish corrected logs):
    /// the dataset's odometry is then the reference trajectory's, without error.
    pub odometry_is_reference: bool,
    pub width: usize,
    pub height: usize,
    pub free_area_m2: f64,
}

/// Import `log` into the dataset directory `out` (map under `out/map/`, no footprints).
pub fn import(log: &Path, out: &Path, p: &ImportParams) -> Result<ImportSummary> {
    p.validate()?;
    let (messages, beams) = read_scans(log, p)?;
    let grid = build_map(&messages, p)
        .map_err(|e| Error::format(log.display().to_string(), e.to_string()))?;
    let name = dataset_name(log);
    write_map(&grid, &out.join(MAP_DIR), &name)?;
    let frames = frame_records(&messages, p);
    let free_area_m2 = format::free_area_m2(&grid);
    let (a0, inc) = p.beam_angles(beams);
    let odometry_is_reference = odometry_is_reference(&messages);
    let mut notes = vec![format!(
        "imported from {}: {} FLASER scans of {beams} beams (angle_min {:.4} rad, increment {:.6} rad), ground truth = corrected laser poses; map by mapping with known poses at {} m; readings ≥ {} m are no return",
        log.display(),
        messages.len(),
        a0,
        inc,
        p.resolution_m,
        p.range_max_m
    )];
    if odometry_is_reference {
        notes.push(ODOMETRY_IS_REFERENCE.into());
    }
    let info = DatasetInfo {
        format: FORMAT.into(),
        name: name.clone(),
        source: Source::Carmen {
            log: log.display().to_string(),
            fov_deg: p.fov_deg,
        },
        seed: None,
        map: MAP_DIR.into(),
        rig: None,
        lidar: LidarSettings {
            beams,
            fov_deg: p.fov_deg,
            range_min_m: p.range_min_m,
            range_max_m: p.range_max_m,
            noise_sigma_m: 0.0,
            dropout_prob: 0.0,
        },
        recognition: None,
        perception: None,
        annotation: None,
        trajectory: None,
        odometry_noise: None,
        truth: None,
        frames: frames.len(),
        has_detections: false,
        free_area_m2,
        notes,
    };
    format::write(out, &info, &frames)?;
    Ok(ImportSummary {
        messages: messages.len(),
        frames: frames.len(),
        beams,
        odometry_is_reference,
        width: grid.width,
        height: grid.height,
        free_area_m2,
    })
}

/// The `FLASER` messages of `log` and their beam count: at least one message, all with the
/// same count.
fn read_scans(log: &Path, p: &ImportParams) -> Result<(Vec<LaserMessage>, usize)> {
    let messages = read_log_within(log, p.max_import_bytes)?;
    if messages.is_empty() {
        return Err(Error::format(
            log.display().to_string(),
            "no FLASER message in the log",
        ));
    }
    let beams = messages[0].ranges.len();
    if let Some(m) = messages.iter().find(|m| m.ranges.len() != beams) {
        return Err(Error::format(
            format!("{}: line {}", log.display(), m.line),
            format!(
                "FLASER with {} beams where the log's first scan has {beams}",
                m.ranges.len()
            ),
        ));
    }
    Ok((messages, beams))
}

/// The dataset's name: the log's file name without `.gz` and `.log`.
fn dataset_name(log: &Path) -> String {
    log.file_name()
        .map(|n| {
            n.to_string_lossy()
                .trim_end_matches(".gz")
                .trim_end_matches(".log")
                .to_string()
        })
        .unwrap_or_else(|| "carmen".into())
}

/// Write the map directory: the occupancy grid as a ROS map and an empty footprint map
/// named `name`.
fn write_map(grid: &OccupancyGrid, map_dir: &Path, name: &str) -> Result<()> {
    std::fs::create_dir_all(map_dir).map_err(|e| Error::io(map_dir, e))?;
    ros::save_ros_map(grid, map_dir, "map")?;
    let mut fp = FootprintMap::default();
    fp.extra.insert("name".into(), name.into());
    geojson::save_footprints(&fp, &map_dir.join(FOOTPRINTS_FILE))
}

/// Every `stride`-th message as a frame, with its corrected pose as the ground truth.
fn frame_records(messages: &[LaserMessage], p: &ImportParams) -> Vec<FrameRecord> {
    let t0 = messages[0].timestamp;
    messages
        .iter()
        .enumerate()
        .filter(|(i, _)| i % p.stride == 0)
        .map(|(i, m)| FrameRecord {
            id: format!("{i:06}"),
            t: ((m.timestamp - t0) * 1e3).round() / 1e3,
            ground_truth: Some(m.pose),
            odometry: Some(m.odometry),
            scan: Some(to_scan(m, p)),
            detections: None,
            visible: None,
            images: None,
        })
        .collect()
}

/// Whether every message's odometry equals its corrected pose.
fn odometry_is_reference(messages: &[LaserMessage]) -> bool {
    messages.iter().all(|m| {
        (m.odometry.x - m.pose.x).abs() < 1e-9
            && (m.odometry.y - m.pose.y).abs() < 1e-9
            && (m.odometry.theta - m.pose.theta).abs() < 1e-9
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gzipped_log_is_capped_on_its_text() {
        // 100 lines that gzip to a few hundred bytes and gunzip to 3,500.
        let text = "FLASER 1 1.0 0 0 0 0 0 0 1.0 h 1.0\n".repeat(100);
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        std::io::Write::write_all(&mut enc, text.as_bytes()).unwrap();
        let packed = enc.finish().unwrap();
        assert!(packed.len() < 500);
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("capped.log.gz");
        std::fs::write(&log, packed).unwrap();
        assert_eq!(read_log_within(&log, 1 << 20).unwrap().len(), 100);
        let e = read_log_within(&log, 1000).unwrap_err().to_string();
        assert!(e.contains("gunzips to more than 1000 bytes"), "{e}");
    }

    #[test]
    fn beam_angles_follow_the_log_conventions() {
        let p = ImportParams::default();
        let (a0, inc) = p.beam_angles(180);
        assert!((a0 + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((inc - 1f64.to_radians()).abs() < 1e-12);
        let (_, inc) = p.beam_angles(361);
        assert!((inc - 0.5f64.to_radians()).abs() < 1e-12);
    }
}
