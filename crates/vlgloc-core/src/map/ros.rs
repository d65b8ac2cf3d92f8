//! The ROS `map_server` format: a `map.yaml` naming an image (PGM or PNG) plus its metadata.
//! Pixels are converted to cell values like nav2's `map_io` (see `RosMapYaml::cell_value`
//! for the two deliberate differences), and this is the one place where image rows (top
//! first) and grid rows (bottom first) are flipped.

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::limits::MAX_COORDINATE_M;
use crate::map::occupancy::{FREE, OCCUPIED, UNKNOWN};
use crate::map::{MAP_YAML, OccupancyGrid};
use image::{DynamicImage, ImageEncoder, ImageReader};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// How image pixels become cell values (`mode:` in `map.yaml`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapMode {
    /// Occupied, free or unknown by the two thresholds.
    #[default]
    Trinary,
    /// Like trinary, but values between the thresholds become 1..=99.
    Scale,
    /// The gray value itself is the cell value (0..=100; anything else is unknown).
    Raw,
}

impl MapMode {
    pub fn as_str(self) -> &'static str {
        match self {
            MapMode::Trinary => "trinary",
            MapMode::Scale => "scale",
            MapMode::Raw => "raw",
        }
    }
}

/// The content of a ROS `map.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosMapYaml {
    /// Image file, relative to the yaml's directory or absolute.
    pub image: String,
    /// Cell edge length in metres.
    pub resolution: f64,
    /// Pose [x, y, yaw] of the lower-left corner of the image.
    pub origin: [f64; 3],
    /// When true, white is occupied and black is free.
    #[serde(deserialize_with = "deserialize_negate")]
    pub negate: bool,
    pub occupied_thresh: f64,
    pub free_thresh: f64,
    #[serde(default)]
    pub mode: MapMode,
}

const REQUIRED_KEYS: [&str; 6] = [
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
];

/// ROS writes `negate` as 0/1, YAML users write true/false; accept both.
fn deserialize_negate<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<bool, D::Error> {
    struct NegateVisitor;

    impl serde::de::Visitor<'_> for NegateVisitor {
        type Value = bool;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("0, 1, true or false")
        }

        fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<bool, E> {
            Ok(v)
        }

        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<bool, E> {
            match v {
                0 => Ok(false),
                1 => Ok(true),
                _ => Err(E::invalid_value(serde::de::Unexpected::Signed(v), &self)),
            }
        }

        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<bool, E> {
            match v {
                0 => Ok(false),
                1 => Ok(true),
                _ => Err(E::invalid_value(serde::de::Unexpected::Unsigned(v), &self)),
            }
        }
    }

    deserializer.deserialize_any(NegateVisitor)
}

impl RosMapYaml {
    /// Parse and validate the text of a `map.yaml`; `location` names the file in errors.
    pub fn from_yaml_str(text: &str, location: &str) -> Result<RosMapYaml> {
        // A first untyped pass so that a missing key is reported by name rather than by
        // serde's "missing field at line 1 column 1".
        let value: serde_yaml_ng::Value = serde_yaml_ng::from_str(text)
            .map_err(|e| Error::format(location, format!("not valid YAML: {e}")))?;
        let Some(mapping) = value.as_mapping() else {
            return Err(Error::format(
                location,
                format!(
                    "expected a mapping with the keys {}",
                    REQUIRED_KEYS.join(", ")
                ),
            ));
        };
        if let Some(key) = REQUIRED_KEYS.iter().find(|k| !mapping.contains_key(**k)) {
            return Err(Error::format(
                location,
                format!("missing required key `{key}`"),
            ));
        }
        // The typed pass reports type errors with the key and the line.
        let meta: RosMapYaml =
            serde_yaml_ng::from_str(text).map_err(|e| Error::format(location, e.to_string()))?;
        meta.validate(location)?;
        Ok(meta)
    }

    pub fn validate(&self, location: &str) -> Result<()> {
        let bad = |detail: String| Err(Error::format(location, detail));
        if self.image.trim().is_empty() {
            return bad("`image` is empty".into());
        }
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return bad(format!(
                "`resolution` must be a positive number of metres, got {}",
                self.resolution
            ));
        }
        if !self.origin.iter().all(|v| v.is_finite()) {
            return bad(format!("`origin` must be finite, got {:?}", self.origin));
        }
        if !(0.0..=1.0).contains(&self.free_thresh) {
            return bad(format!(
                "`free_thresh` must be in [0, 1], got {}",
                self.free_thresh
            ));
        }
        if !(0.0..=1.0).contains(&self.occupied_thresh) {
            return bad(format!(
                "`occupied_thresh` must be in [0, 1], got {}",
                self.occupied_thresh
            ));
        }
        if self.free_thresh >= self.occupied_thresh {
            return bad(format!(
                "`free_thresh` ({}) must be below `occupied_thresh` ({})",
                self.free_thresh, self.occupied_thresh
            ));
        }
        Ok(())
    }

    /// The image path, resolved against the directory holding the yaml.
    pub fn image_path(&self, yaml_path: &Path) -> PathBuf {
        let image = Path::new(&self.image);
        if image.is_absolute() {
            image.to_path_buf()
        } else {
            yaml_path.parent().unwrap_or(Path::new("")).join(image)
        }
    }

    /// The cell value of one pixel from the mean of its colour channels and the channel
    /// maximum (255 or 65535), kept apart so that occ = (max − mean) / max as in map_server.
    ///
    /// Unlike nav2, a fully transparent pixel is unknown in both trinary and scale mode (nav2
    /// averages alpha into the shade in trinary mode), and scale values are round(99·t) for
    /// t ∈ [0, 1] between the thresholds (nav2: 100·t), so they never collide with occupied.
    fn cell_value(&self, channel_mean: f64, channel_max: f64, transparent: bool) -> i8 {
        if self.mode == MapMode::Raw {
            // nav2 applies neither negate nor alpha in raw mode.
            let raw = (channel_mean / channel_max * 255.0).round();
            return if (0.0..=100.0).contains(&raw) {
                raw as i8
            } else {
                UNKNOWN
            };
        }
        if transparent {
            return UNKNOWN;
        }
        let occ = if self.negate {
            channel_mean / channel_max
        } else {
            (channel_max - channel_mean) / channel_max
        };
        if occ > self.occupied_thresh {
            OCCUPIED
        } else if occ < self.free_thresh {
            FREE
        } else if self.mode == MapMode::Scale {
            (99.0 * (occ - self.free_thresh) / (self.occupied_thresh - self.free_thresh)).round()
                as i8
        } else {
            UNKNOWN
        }
    }
}

/// Load a ROS map: the yaml, then its image converted to an occupancy grid.
pub fn load_ros_map(yaml_path: &Path) -> Result<(OccupancyGrid, RosMapYaml)> {
    let text = std::fs::read_to_string(yaml_path).map_err(|e| Error::io(yaml_path, e))?;
    let meta = RosMapYaml::from_yaml_str(&text, &yaml_path.display().to_string())?;
    let image_path = meta.image_path(yaml_path);
    let bytes = std::fs::read(&image_path).map_err(|e| {
        Error::format(
            yaml_path.display().to_string(),
            format!("`image` {}: {e}", image_path.display()),
        )
    })?;
    let image_location = image_path.display().to_string();
    let image = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::io(&image_path, e))?
        .decode()
        .map_err(|e| Error::format(&image_location, format!("cannot decode as PGM or PNG: {e}")))?;
    let grid = grid_from_image(&image, &meta, &image_location)?;
    Ok((grid, meta))
}

fn grid_from_image(
    image: &DynamicImage,
    meta: &RosMapYaml,
    location: &str,
) -> Result<OccupancyGrid> {
    let (width, height) = (image.width() as usize, image.height() as usize);
    if width == 0 || height == 0 {
        return Err(Error::format(
            location,
            format!("image is {width}×{height}, a map needs at least one pixel"),
        ));
    }
    check_grid_corners(meta, width, height, location)?;
    let color = image.color();
    let has_alpha = color.has_alpha();
    let bits_per_channel = color.bits_per_pixel() / u16::from(color.channel_count());
    // Gray images expand to R = G = B, so the channel mean is the gray value exactly.
    let pixel_values: Vec<i8> = if bits_per_channel <= 8 {
        image
            .to_rgba8()
            .pixels()
            .map(|p| {
                let mean = (u32::from(p[0]) + u32::from(p[1]) + u32::from(p[2])) as f64 / 3.0;
                meta.cell_value(mean, 255.0, has_alpha && p[3] == 0)
            })
            .collect()
    } else {
        image
            .to_rgba16()
            .pixels()
            .map(|p| {
                let mean = (u32::from(p[0]) + u32::from(p[1]) + u32::from(p[2])) as f64 / 3.0;
                meta.cell_value(mean, 65535.0, has_alpha && p[3] == 0)
            })
            .collect()
    };
    // The y-flip: image row 0 is the top of the picture, grid row 0 is the bottom (lowest y).
    let cells = pixel_values
        .chunks_exact(width)
        .rev()
        .flatten()
        .copied()
        .collect();
    Ok(OccupancyGrid {
        width,
        height,
        resolution_m: meta.resolution,
        origin: meta.origin,
        cells,
    })
}

/// The grid's four corners within ±[`MAX_COORDINATE_M`]: hypotheses and particles on it
/// are f32 poses, which hold 1 mm only that far.
fn check_grid_corners(
    meta: &RosMapYaml,
    width: usize,
    height: usize,
    location: &str,
) -> Result<()> {
    let (s, c) = meta.origin[2].sin_cos();
    let (w, h) = (
        width as f64 * meta.resolution,
        height as f64 * meta.resolution,
    );
    for [gx, gy] in [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]] {
        let p = [
            meta.origin[0] + c * gx - s * gy,
            meta.origin[1] + s * gx + c * gy,
        ];
        if !p
            .iter()
            .all(|v| (-MAX_COORDINATE_M..=MAX_COORDINATE_M).contains(v))
        {
            return Err(Error::format(
                location,
                format!(
                    "the {width}×{height} grid reaches ({}, {}) m; its `origin`, `resolution` and \
                     size must keep it within ±{MAX_COORDINATE_M} m (MAX_COORDINATE_M: poses \
                     are f32, kept to 1 mm)",
                    p[0], p[1]
                ),
            ));
        }
    }
    Ok(())
}

/// Gray levels map_server's saver uses for the three trinary values.
const FREE_GRAY: u8 = 254;
const OCCUPIED_GRAY: u8 = 0;
const UNKNOWN_GRAY: u8 = 205;
/// Thresholds written by [`save_ros_map`], as ROS 1's map_saver writes them. The free
/// threshold must stay below occ(205) = 50/255 = 0.19608: with the often-seen 0.25 the
/// unknown gray would load back as free.
const SAVED_OCCUPIED_THRESH: f64 = 0.65;
const SAVED_FREE_THRESH: f64 = 0.196;

fn is_trinary(grid: &OccupancyGrid) -> bool {
    grid.cells.iter().all(|&v| !(1..=99).contains(&v))
}

/// Image rows top first, as gray levels, from a per-cell colour function.
fn image_rows(grid: &OccupancyGrid, gray: impl Fn(i8) -> u8) -> Vec<u8> {
    let mut pixels = Vec::with_capacity(grid.width * grid.height);
    for row in (0..grid.height).rev() {
        pixels.extend(
            grid.cells[row * grid.width..(row + 1) * grid.width]
                .iter()
                .map(|&v| gray(v)),
        );
    }
    pixels
}

fn trinary_gray(v: i8) -> u8 {
    match v {
        FREE => FREE_GRAY,
        OCCUPIED => OCCUPIED_GRAY,
        _ => UNKNOWN_GRAY,
    }
}

/// Display colour: the trinary colours, with scale values 1..=99 shaded linearly from
/// free (254) to occupied (0).
fn display_gray(v: i8) -> u8 {
    match v {
        0..=100 => (f64::from(FREE_GRAY) * (100.0 - f64::from(v)) / 100.0).round() as u8,
        _ => UNKNOWN_GRAY,
    }
}

fn check_grid_shape(grid: &OccupancyGrid) -> Result<()> {
    if grid.width == 0 || grid.height == 0 {
        return Err(Error::invalid(format!(
            "occupancy grid is {}×{} cells, cannot save it",
            grid.width, grid.height
        )));
    }
    if grid.cells.len() != grid.width * grid.height {
        return Err(Error::invalid(format!(
            "occupancy grid has {} cells but is {}×{}",
            grid.cells.len(),
            grid.width,
            grid.height
        )));
    }
    Ok(())
}

/// Save `grid` as `<dir>/<stem>.pgm` (binary P5) and `<dir>/map.yaml`.
///
/// A grid holding only −1/0/100 is written in trinary mode with map_server's colours
/// (free 254, occupied 0, unknown 205). A grid with scale values 1..=99 is written in raw
/// mode (gray = cell value, unknown 205), the only PGM encoding ROS reads back losslessly:
/// trinary would turn them into unknown, and scale mode needs alpha for unknown cells.
pub fn save_ros_map(grid: &OccupancyGrid, dir: &Path, stem: &str) -> Result<()> {
    if stem.is_empty() || stem.contains(['/', '\\']) || stem == "." || stem == ".." {
        return Err(Error::invalid(format!(
            "map image stem {stem:?} must be a plain file name"
        )));
    }
    check_grid_shape(grid)?;
    let image_name = format!("{stem}.pgm");
    let meta = RosMapYaml {
        image: image_name.clone(),
        resolution: grid.resolution_m,
        origin: grid.origin,
        negate: false,
        occupied_thresh: SAVED_OCCUPIED_THRESH,
        free_thresh: SAVED_FREE_THRESH,
        mode: if is_trinary(grid) {
            MapMode::Trinary
        } else {
            MapMode::Raw
        },
    };
    let yaml_path = dir.join(MAP_YAML);
    meta.validate(&yaml_path.display().to_string())?;

    let pixels = match meta.mode {
        MapMode::Raw => image_rows(grid, |v| {
            if (0..=100).contains(&v) {
                v as u8
            } else {
                UNKNOWN_GRAY
            }
        }),
        _ => image_rows(grid, trinary_gray),
    };
    let mut pgm = format!("P5\n{} {}\n255\n", grid.width, grid.height).into_bytes();
    pgm.extend_from_slice(&pixels);
    // The image first, so a crash never leaves a yaml pointing at a missing image.
    write_atomic(&dir.join(&image_name), &pgm)?;
    write_atomic(&yaml_path, ros_yaml_text(&meta).as_bytes())
}

/// The yaml as map_server writes it (`negate` as 0/1). f64 `Display` is the shortest text
/// that parses back to the same value.
fn ros_yaml_text(meta: &RosMapYaml) -> String {
    let image =
        serde_yaml_ng::to_string(&meta.image).unwrap_or_else(|_| format!("{:?}\n", meta.image));
    let mut text = String::new();
    let _ = write!(text, "image: {image}");
    let _ = writeln!(text, "mode: {}", meta.mode.as_str());
    let _ = writeln!(text, "resolution: {}", meta.resolution);
    let _ = writeln!(
        text,
        "origin: [{}, {}, {}]",
        meta.origin[0], meta.origin[1], meta.origin[2]
    );
    let _ = writeln!(text, "negate: {}", u8::from(meta.negate));
    let _ = writeln!(text, "occupied_thresh: {}", meta.occupied_thresh);
    let _ = writeln!(text, "free_thresh: {}", meta.free_thresh);
    text
}

/// The grid as a grayscale PNG for display (top image row = highest y), in map_server's
/// colours; scale values are shaded between free and occupied.
pub fn occupancy_to_png_bytes(grid: &OccupancyGrid) -> Vec<u8> {
    // A malformed grid still yields an image (a 1×1 unknown pixel) rather than a panic.
    let (width, height, pixels) = match (u32::try_from(grid.width), u32::try_from(grid.height)) {
        (Ok(w), Ok(h)) if check_grid_shape(grid).is_ok() => (w, h, image_rows(grid, display_gray)),
        _ => (1, 1, vec![UNKNOWN_GRAY]),
    };
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&pixels, width, height, image::ExtendedColorType::L8)
        .expect("encoding a well-sized gray image into memory cannot fail");
    png
}

/// [`load_ros_map`] within `limits`: the yaml within `max_map_bytes`, the image within
/// `max_grid_cells` pixels, its size checked from the header before it is decoded.
pub fn load_ros_map_within(
    yaml_path: &Path,
    limits: &crate::limits::Limits,
) -> Result<(OccupancyGrid, RosMapYaml)> {
    let text = crate::files::read_text_within(yaml_path, limits.max_map_bytes, "--max-map-bytes")?;
    let meta = RosMapYaml::from_yaml_str(&text, &yaml_path.display().to_string())?;
    let image_path = meta.image_path(yaml_path);
    // 16-bit RGBA is the widest pixel the decoder produces.
    let max_file = limits
        .max_grid_cells
        .saturating_mul(8)
        .saturating_add(1 << 20);
    let bytes = crate::files::read_within(&image_path, max_file, "--max-grid-cells").map_err(
        |e| match e {
            Error::Io { source, .. } => Error::format(
                yaml_path.display().to_string(),
                format!("`image` {}: {source}", image_path.display()),
            ),
            other => other,
        },
    )?;
    let grid = grid_from_image_bytes(&bytes, &meta, &image_path.display().to_string(), limits)?;
    Ok((grid, meta))
}

/// Decode a map image (PGM or PNG) into a grid within `limits.max_grid_cells`.
pub fn grid_from_image_bytes(
    bytes: &[u8],
    meta: &RosMapYaml,
    location: &str,
    limits: &crate::limits::Limits,
) -> Result<OccupancyGrid> {
    let reader = || {
        ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| Error::format(location, format!("cannot read the image: {e}")))
    };
    let (w, h) = reader()?
        .into_dimensions()
        .map_err(|e| Error::format(location, format!("cannot decode as PGM or PNG: {e}")))?;
    let cells = u64::from(w) * u64::from(h);
    if cells > limits.max_grid_cells as u64 {
        return Err(Error::format(
            location,
            format!(
                "the image is {w}×{h} pixels; at most {} are allowed (--max-grid-cells)",
                limits.max_grid_cells
            ),
        ));
    }
    let mut decoder_limits = image::Limits::default();
    decoder_limits.max_alloc = Some(cells.saturating_mul(8).saturating_add(1 << 20));
    let mut reader = reader()?;
    reader.limits(decoder_limits);
    let image = reader
        .decode()
        .map_err(|e| Error::format(location, format!("cannot decode as PGM or PNG: {e}")))?;
    grid_from_image(&image, meta, location)
}

/// What [`export_for_map_server`] wrote.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapExport {
    pub yaml: PathBuf,
    pub image: PathBuf,
    /// Whether `map.yaml` was copied byte for byte (else its `image:` was rewritten to the
    /// copied image's file name).
    pub yaml_verbatim: bool,
    pub width: usize,
    pub height: usize,
    pub resolution_m: f64,
}

/// Copy a map directory's occupancy map (`map.yaml` and its image) into `out` for nav2's
/// `map_server`, unchanged: both files byte for byte when the yaml names its image by a
/// plain file name, else the image is copied beside the yaml and only `image:` changes.
/// The copy is loaded back and must give the same grid.
pub fn export_for_map_server(map_dir: &Path, out: &Path) -> Result<MapExport> {
    let yaml = map_dir.join(MAP_YAML);
    if !yaml.exists() {
        return Err(Error::invalid(format!(
            "{}: no {MAP_YAML}: the map has no occupancy grid, which nav2's map_server needs",
            map_dir.display()
        )));
    }
    let (grid, meta) = load_ros_map(&yaml)?;
    let image = meta.image_path(&yaml);
    let image_name = image
        .file_name()
        .ok_or_else(|| Error::format(yaml.display().to_string(), "`image` names no file"))?
        .to_os_string();
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same(map_dir, out) {
        return Err(Error::invalid(format!(
            "{}: --out is the map directory itself",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let image_bytes = std::fs::read(&image).map_err(|e| Error::io(&image, e))?;
    let out_image = out.join(&image_name);
    let out_yaml = out.join(MAP_YAML);
    write_atomic(&out_image, &image_bytes)?;
    let plain = Path::new(&meta.image).file_name() == Some(image_name.as_os_str())
        && Path::new(&meta.image).components().count() == 1;
    if plain {
        let text = std::fs::read(&yaml).map_err(|e| Error::io(&yaml, e))?;
        write_atomic(&out_yaml, &text)?;
    } else {
        let moved = RosMapYaml {
            image: image_name.to_string_lossy().into_owned(),
            ..meta
        };
        write_atomic(&out_yaml, ros_yaml_text(&moved).as_bytes())?;
    }
    let (back, _) = load_ros_map(&out_yaml)?;
    if back != grid {
        return Err(Error::invalid(format!(
            "{}: the exported map does not load back to the same grid",
            out_yaml.display()
        )));
    }
    Ok(MapExport {
        yaml: out_yaml,
        image: out_image,
        yaml_verbatim: plain,
        width: grid.width,
        height: grid.height,
        resolution_m: grid.resolution_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(mode: MapMode, negate: bool) -> RosMapYaml {
        RosMapYaml {
            image: "m.pgm".into(),
            resolution: 0.05,
            origin: [0.0; 3],
            negate,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode,
        }
    }

    #[test]
    fn trinary_thresholds_match_map_server() {
        let m = meta(MapMode::Trinary, false);
        assert_eq!(m.cell_value(254.0, 255.0, false), FREE);
        assert_eq!(m.cell_value(0.0, 255.0, false), OCCUPIED);
        assert_eq!(m.cell_value(205.0, 255.0, false), UNKNOWN);
        assert_eq!(m.cell_value(254.0, 255.0, true), UNKNOWN);
        let negated = meta(MapMode::Trinary, true);
        assert_eq!(negated.cell_value(254.0, 255.0, false), OCCUPIED);
        assert_eq!(negated.cell_value(0.0, 255.0, false), FREE);
    }

    #[test]
    fn scale_and_raw_values() {
        let m = meta(MapMode::Scale, false);
        // occ = 0.5 → 99 · (0.5 − 0.196) / (0.65 − 0.196) = 66.29
        assert_eq!(m.cell_value(127.5, 255.0, false), 66);
        let raw = meta(MapMode::Raw, false);
        assert_eq!(raw.cell_value(42.0, 255.0, true), 42);
        assert_eq!(raw.cell_value(101.0, 255.0, false), UNKNOWN);
    }

    #[test]
    fn yaml_errors_name_the_key() {
        let e = RosMapYaml::from_yaml_str("image: a.pgm\nresolution: 0.05\n", "m/map.yaml")
            .unwrap_err();
        assert_eq!(e.to_string(), "m/map.yaml: missing required key `origin`");
        let text = "image: a.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\noccupied_thresh: 0.65\nfree_thresh: 0.2\n";
        let e = RosMapYaml::from_yaml_str(text, "map.yaml").unwrap_err();
        assert!(
            e.to_string().contains("negate") && e.to_string().contains("0, 1, true or false"),
            "{e}"
        );
        let text = text
            .replace("negate: 2", "negate: true")
            .replace("0.2\n", "0.7\n");
        let e = RosMapYaml::from_yaml_str(&text, "map.yaml").unwrap_err();
        assert!(
            e.to_string().contains("`free_thresh` (0.7) must be below"),
            "{e}"
        );
    }

    #[test]
    fn a_grid_reaching_past_the_coordinate_bound_is_refused() {
        let mut png = Vec::new();
        image::GrayImage::from_pixel(4, 2, image::Luma([254]))
            .write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let grid = |origin: [f64; 3], resolution: f64| {
            let m = RosMapYaml {
                origin,
                resolution,
                ..meta(MapMode::Trinary, false)
            };
            grid_from_image_bytes(&png, &m, "map.png", &crate::limits::Limits::default())
        };
        assert!(grid([9996.0, -10000.0, 0.0], 1.0).is_ok());
        // The far corner at x = 10,003 m, at y = 10⁷ m, and a 4 × 2 image of 10 km cells.
        for (origin, resolution) in [
            ([9999.0, 0.0, 0.0], 1.0),
            ([0.0, 1e7, 0.0], 0.05),
            ([0.0, 0.0, 0.0], 10_000.0),
        ] {
            let e = grid(origin, resolution).unwrap_err().to_string();
            assert!(
                e.starts_with("map.png: ") && e.contains("±10000 m") && e.contains("`origin`"),
                "{origin:?}: {e}"
            );
        }
    }

    #[test]
    fn yaml_text_parses_back() {
        let mut m = meta(MapMode::Raw, false);
        m.origin = [-12.5, 0.1 + 0.2, 1e-7];
        m.image = "my map: v2.pgm".into();
        let back = RosMapYaml::from_yaml_str(&ros_yaml_text(&m), "map.yaml").unwrap();
        assert_eq!(back, m);
    }
}
