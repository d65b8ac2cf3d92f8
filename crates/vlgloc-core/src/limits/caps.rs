//! [`Limits`]: every cap on what a request or a map directory can make the program allocate
//! or compute, in one place; and [`MAX_IMPORT_BYTES`], the importers' cap on one piece of a
//! file they read. The GeoJSON parser, the map loader, the localizer and the
//! server all read the same values, so a map that can be saved can also be loaded and
//! localized. The limits table of `docs/guide/server.md` lists each one with its default
//! and its `vlgloc serve` flag.

use serde::Serialize;
use std::time::Duration;

/// The largest number of footprints a map can hold: the visibility code of a ray is a
/// footprint index below two reserved codes (`visibility::MAX_FOOTPRINTS`).
pub const FEATURE_CAPACITY: usize = 0x7FFE;
/// The largest number of vertices (= boundary segments) of all footprints of a map: the
/// visibility table stores segment ids as u16 with one value reserved
/// (`visibility::table::MAX_TABLE_SEGMENTS`).
pub const VERTEX_CAPACITY: usize = u16::MAX as usize - 1;

/// Every position the program takes in — a footprint's vertex, an occupancy grid's corner,
/// a pose in a request or a file — is in map metres within ± this. Hypotheses and particles
/// hold poses as f32 (`Pose2f`), whose 24-bit significand spaces values 2⁻¹⁰ m ≈ 0.98 mm
/// apart between 8,192 and 16,384 m: within ±10 km a pose keeps 1 mm (rounding moves it
/// at most 0.5 mm), where at 10⁷ m the steps were 1 m.
pub const MAX_COORDINATE_M: f64 = 10_000.0;

/// The footprints' bounding box is at most this wide and this high. A store is well under
/// 1 km; the cap keeps the hypothesis space of a map without an occupancy grid (5 cm cells
/// over this box, coarsened to at most `mcl::hypotheses::MAX_SAMPLING_CELLS`) and its
/// visibility table within what their u32 cell indices and the memory can hold.
pub const MAX_MAP_EXTENT_M: f64 = 2_000.0;

/// Rays per camera that extent scoring may cast (`likelihood::extent::ExtentParams`); the
/// visibility table answers each with one lookup, so this bounds a query's cost per pose.
pub const MAX_EXTENT_RAYS: usize = 120;

/// The most bytes an importer holds for one piece of a file it reads (`vlgloc import
/// rosbag` and `vlgloc import carmen`, `--max-import-bytes`): an MCAP record, a chunk's
/// records decompressed, a bag's message, a camera image decoded, a CARMEN log gunzipped.
/// A length read from a file is checked against it, and against the file's size, before
/// anything is allocated for it; what exceeds it is skipped as damage (a record, a chunk, a
/// message of a bag) or refused (an image, a log). 512 MiB: more than any camera frame or
/// chunk a recorder writes (rosbag2 and the MCAP tools chunk at a few MiB).
pub const MAX_IMPORT_BYTES: u64 = 512 << 20;

/// The caps. `Limits::default()` is what the command line and the server use unless a
/// flag says otherwise; [`Limits::validate`] keeps them within what the engine can hold.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Limits {
    // --- a map directory -------------------------------------------------------------
    /// Bytes of a `footprints.geojson` (the file and the body of a save), and of the other
    /// JSON and YAML files of a map directory (`--max-map-bytes`).
    pub max_map_bytes: usize,
    /// Footprints (GeoJSON features) of one map (`--max-features`, ≤ [`FEATURE_CAPACITY`]).
    pub max_features: usize,
    /// Vertices of all footprints of one map together (`--max-vertices`,
    /// ≤ [`VERTEX_CAPACITY`]).
    pub max_vertices: usize,
    /// Characters of a label, a footprint id, a detected name or an excluded label
    /// (`--max-label-chars`): labels go into every recognizer prompt.
    pub max_label_chars: usize,
    /// Pixels of a map image (`--max-grid-cells`).
    pub max_grid_cells: usize,
    /// Cameras of a rig, detection lists and uploaded images (`--max-cameras`).
    pub max_cameras: usize,
    /// Warnings listed for one map; the rest are summarised in one line (`--max-warnings`).
    pub max_warnings: usize,
    // --- a request -------------------------------------------------------------------
    /// Bytes of a request body: a multipart localize upload with its images
    /// (`--max-body-bytes`).
    pub max_body_bytes: usize,
    /// Bytes of a JSON localize body, or of a JSON part of an upload (`--max-json-bytes`).
    pub max_json_bytes: usize,
    /// Names in one detection list, and labels to exclude (`--max-names`).
    pub max_names: usize,
    /// Extents (`{"label", "extent"}` entries) in one detection list (`--max-extents`).
    pub max_extents: usize,
    /// Pose hypotheses of one localization (`--max-hypotheses`).
    pub max_hypotheses: usize,
    /// Cells of a heatmap (`--max-heatmap-cells`).
    pub max_heatmap_cells: usize,
    /// Beams of a laser scan (`--max-scan-beams`).
    pub max_scan_beams: usize,
    /// Bytes of one uploaded camera image (`--max-image-bytes`).
    pub max_image_bytes: usize,
    /// Pixels along the longer side of an uploaded camera image (`--max-image-side`).
    pub max_image_side: u32,
    // --- the server ------------------------------------------------------------------
    /// Open connections; beyond this a new connection gets a 503 and is closed
    /// (`--max-connections`).
    pub max_connections: usize,
    /// Requests being handled at once; beyond this, 503 with Retry-After (`--max-in-flight`).
    pub max_in_flight: usize,
    /// Localizations running or waiting; beyond this, 503 with Retry-After (`--max-queue`).
    pub max_queue: usize,
    /// Map loads and saves (parsing, validation, checks) running at once; the others wait
    /// (`--max-map-jobs`).
    pub max_map_jobs: usize,
    /// Rerun recordings being written at once; further localizations are answered without
    /// one (`--max-recordings`).
    pub max_recordings: usize,
    /// Time a client has to send a request's headers, and to start the next request on a
    /// kept-alive connection (`--header-timeout`, seconds).
    pub header_timeout: Duration,
    /// Time one request may take, recognition included; then 503 (`--request-timeout`,
    /// seconds).
    pub request_timeout: Duration,
    /// Tracking sessions open at once; beyond, creating one answers 503 (`--max-sessions`).
    pub max_sessions: usize,
    /// Particles all open tracking sessions may hold together, their recovery proposals
    /// included (each reserves its most particles plus its proposals, about 80 bytes each
    /// while it steps); one session at most this; beyond, 503 (`--max-session-particles`).
    pub max_session_particles: usize,
    /// A tracking session that receives no frame for this long is closed
    /// (`--session-idle-timeout`, seconds).
    pub session_idle_timeout: Duration,
    // --- history ---------------------------------------------------------------------
    /// Saved versions kept per map besides the current one (`--history-keep`).
    pub history_keep: usize,
    /// Saved versions older than this are removed, never the current one
    /// (`--history-max-age-days`).
    pub history_max_age: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_map_bytes: 4 << 20,
            max_features: 10_000,
            max_vertices: VERTEX_CAPACITY,
            max_label_chars: 200,
            max_grid_cells: 25_000_000,
            max_cameras: 16,
            max_warnings: 100,
            max_body_bytes: 40 << 20,
            max_json_bytes: 4 << 20,
            max_names: 1000,
            max_extents: 64,
            max_hypotheses: 2_000_000,
            max_heatmap_cells: 4_000_000,
            max_scan_beams: 20_000,
            max_image_bytes: 20 << 20,
            max_image_side: 4096,
            max_connections: 256,
            max_in_flight: 64,
            max_queue: 4,
            max_map_jobs: 2,
            max_recordings: 2,
            header_timeout: Duration::from_secs(10),
            request_timeout: Duration::from_secs(60),
            max_sessions: 16,
            max_session_particles: 4_000_000,
            session_idle_timeout: Duration::from_secs(300),
            history_keep: 200,
            history_max_age: Duration::from_secs(365 * 24 * 3600),
        }
    }
}

impl Limits {
    /// The caps of the command line: the same, except the number of hypotheses, which is
    /// the user's to choose on their own machine (a localization needs about 40 bytes per
    /// hypothesis).
    pub fn command_line() -> Limits {
        Limits {
            max_hypotheses: usize::MAX,
            ..Limits::default()
        }
    }
}

/// One coordinate of a position within ±[`MAX_COORDINATE_M`]; `field` names it
/// (`start.pose.y`). Only finite values are judged: the callers say "not finite" their own
/// way (a tracking frame's odometry names its frame).
pub fn check_coordinate(field: &str, value: f64) -> Result<(), String> {
    if value.is_finite() && value.abs() > MAX_COORDINATE_M {
        // 1e30 as "1e30", not thirty-one digits.
        let shown = if value.abs() >= 1e6 {
            format!("{value:e}")
        } else {
            value.to_string()
        };
        return Err(format!(
            "field `{field}`: {shown} is out of range; positions are map metres within \
             ±{MAX_COORDINATE_M} m (MAX_COORDINATE_M: poses are f32, kept to 1 mm)"
        ));
    }
    Ok(())
}

/// The x and y of a pose named `field` (`field.x`, `field.y`), by [`check_coordinate`].
pub fn check_position(field: &str, x: f64, y: f64) -> Result<(), String> {
    check_coordinate(&format!("{field}.x"), x)?;
    check_coordinate(&format!("{field}.y"), y)
}

/// "12 features; at most 10 are allowed (--max-features)".
pub fn too_many(found: usize, what: &str, limit: usize, flag: &str) -> String {
    format!("{found} {what}; at most {limit} are allowed ({flag})")
}

impl Limits {
    /// Refuse settings the engine cannot honour (a feature cap above what the visibility
    /// table can index, a zero anywhere). Messages name the flag.
    pub fn validate(&self) -> Result<(), String> {
        let range = |flag: &str, v: usize, lo: usize, hi: usize| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!("{flag} must be {lo}..={hi}, got {v}"))
            }
        };
        range("--max-features", self.max_features, 1, FEATURE_CAPACITY)?;
        range("--max-vertices", self.max_vertices, 3, VERTEX_CAPACITY)?;
        for (flag, v) in [
            ("--max-map-bytes", self.max_map_bytes),
            ("--max-label-chars", self.max_label_chars),
            ("--max-grid-cells", self.max_grid_cells),
            ("--max-cameras", self.max_cameras),
            ("--max-warnings", self.max_warnings),
            ("--max-body-bytes", self.max_body_bytes),
            ("--max-json-bytes", self.max_json_bytes),
            ("--max-names", self.max_names),
            ("--max-extents", self.max_extents),
            ("--max-hypotheses", self.max_hypotheses),
            ("--max-heatmap-cells", self.max_heatmap_cells),
            ("--max-scan-beams", self.max_scan_beams),
            ("--max-image-bytes", self.max_image_bytes),
            ("--max-image-side", self.max_image_side as usize),
            ("--max-connections", self.max_connections),
            ("--max-in-flight", self.max_in_flight),
            ("--max-queue", self.max_queue),
            ("--max-map-jobs", self.max_map_jobs),
            ("--max-sessions", self.max_sessions),
            ("--max-session-particles", self.max_session_particles),
            ("--history-keep", self.history_keep),
        ] {
            range(flag, v, 1, usize::MAX)?;
        }
        for (flag, d) in [
            ("--header-timeout", self.header_timeout),
            ("--request-timeout", self.request_timeout),
            ("--session-idle-timeout", self.session_idle_timeout),
            ("--history-max-age-days", self.history_max_age),
        ] {
            if d.is_zero() {
                return Err(format!("{flag} must be positive"));
            }
        }
        if self.max_json_bytes > self.max_body_bytes {
            return Err(format!(
                "--max-json-bytes ({}) must not exceed --max-body-bytes ({})",
                self.max_json_bytes, self.max_body_bytes
            ));
        }
        Ok(())
    }

    /// A label, id or name within `--max-label-chars`; the error names `what` and never
    /// repeats the text itself.
    pub fn check_text(&self, what: &str, text: &str) -> Result<(), String> {
        let n = text.chars().count();
        if n > self.max_label_chars {
            return Err(format!(
                "{what} is {n} characters long; at most {} are allowed (--max-label-chars)",
                self.max_label_chars
            ));
        }
        Ok(())
    }

    /// A list of names (one camera's detections, the labels to exclude) within
    /// `--max-names`, each within `--max-label-chars`.
    pub fn check_names<S: AsRef<str>>(&self, what: &str, names: &[S]) -> Result<(), String> {
        if names.len() > self.max_names {
            return Err(format!(
                "{what}: {}",
                too_many(names.len(), "names", self.max_names, "--max-names")
            ));
        }
        for (i, n) in names.iter().enumerate() {
            self.check_text(&format!("{what}[{i}]"), n.as_ref())?;
        }
        Ok(())
    }
}

impl Limits {
    /// One detection list's extents within `--max-extents`.
    pub fn check_extents(&self, what: &str, extents: usize) -> Result<(), String> {
        if extents > self.max_extents {
            return Err(format!(
                "{what}: {}",
                too_many(extents, "extents", self.max_extents, "--max-extents")
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_settings_name_their_flag() {
        assert_eq!(Limits::default().validate(), Ok(()));
        let l = Limits {
            max_features: FEATURE_CAPACITY + 1,
            ..Limits::default()
        };
        assert!(l.validate().unwrap_err().contains("--max-features"));
        let l = Limits {
            max_queue: 0,
            ..Limits::default()
        };
        assert!(l.validate().unwrap_err().contains("--max-queue"));
    }

    #[test]
    fn text_and_name_checks() {
        let l = Limits::default();
        let e = l.check_text("label", &"x".repeat(201)).unwrap_err();
        assert_eq!(
            e,
            "label is 201 characters long; at most 200 are allowed (--max-label-chars)"
        );
        assert!(l.check_text("label", &"é".repeat(200)).is_ok());
        let e = l
            .check_names("exclude_labels", &vec!["a"; 1001])
            .unwrap_err();
        assert!(e.contains("1001 names; at most 1000"), "{e}");
    }
}
