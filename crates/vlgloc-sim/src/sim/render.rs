//! Rendered camera images: what each camera of the rig would photograph in a world made of
//! an occupancy grid (walls) and labeled footprints (objects).
//!
//! Every footprint is extruded from its true polygon to a height that depends on what it is
//! ([`default_style`]: 1.6 m shelves, a 0.4 m microwave oven on a 0.9 m counter, 2.0 m doors
//! and refrigerators, a 1.0 m register counter; a footprint property `height_m` / `base_m`
//! overrides it). Walls are the occupied grid cells outside every footprint, 2.5 m high.
//! Each object face has its label's colour ([`label_color`]) and carries the label as sign
//! text: black capitals on a white plate at about camera height, repeated along long faces
//! and shrunk to fit narrow ones, so that OCR (Tesseract) and vision-language models can read
//! which objects a camera sees.
//!
//! The renderer is a ray caster with one ray per image column (as in the paper's camera
//! model, which casts K rays across the horizontal field of view): the column's ray is
//! intersected with every boundary segment, objects are drawn front to back with a per-column
//! occlusion row, and the floor (0.5 m tiles) and ceiling fill the rest. Columns are spaced as
//! in a pinhole camera (`atan((c_x − u) / f)`), with square pixels. Rendering is deterministic:
//! the same world, pose and configuration give the same pixels.
//!
//! The sign font is DejaVu Sans Bold (subset to ASCII, embedded; see `assets/fonts/`).

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::RgbImage;
use std::collections::HashMap;
use vlgloc_core::error::{Error, Result};
use vlgloc_core::geometry::Pose2;
use vlgloc_core::map::{Footprint, FootprintMap, MapDir, OccupancyGrid};
use vlgloc_core::rig::{Camera, Rig};
use vlgloc_core::visibility::HIT_WALL;
use vlgloc_core::visibility::scene::{Scene, Segment, WallOcclusion};

/// DejaVu Sans Bold, printable ASCII only (Bitstream Vera license, `assets/fonts/`).
pub const SIGN_FONT_TTF: &[u8] =
    include_bytes!("../../../../assets/fonts/DejaVuSans-Bold-ASCII.ttf");

/// Image and camera geometry of the renderer.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderConfig {
    pub width: u32,
    pub height: u32,
    /// Height of every camera above the floor.
    pub camera_height_m: f64,
    /// Height of the walls (and of the ceiling).
    pub wall_height_m: f64,
    /// Nothing farther than this is drawn.
    pub max_distance_m: f64,
    /// Supersampling factor per axis (1 = none); 2 gives smooth edges and sign text.
    pub supersample: u32,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            width: 640,
            height: 480,
            camera_height_m: 1.1,
            wall_height_m: 2.5,
            max_distance_m: 50.0,
            supersample: 2,
        }
    }
}

impl RenderConfig {
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::invalid(format!("render config: {what}")));
        if !(8..=8192).contains(&self.width) || !(8..=8192).contains(&self.height) {
            return bad(format!(
                "width and height must be 8..=8192 pixels, got {}×{}",
                self.width, self.height
            ));
        }
        if !(1..=4).contains(&self.supersample) {
            return bad(format!(
                "supersample must be 1..=4, got {}",
                self.supersample
            ));
        }
        if !(self.camera_height_m.is_finite()
            && self.camera_height_m > 0.0
            && self.wall_height_m.is_finite()
            && self.wall_height_m > self.camera_height_m)
        {
            return bad(format!(
                "need 0 < camera_height_m < wall_height_m, got {} and {}",
                self.camera_height_m, self.wall_height_m
            ));
        }
        if !(self.max_distance_m.is_finite() && self.max_distance_m > 0.0) {
            return bad(format!(
                "max_distance_m must be positive, got {}",
                self.max_distance_m
            ));
        }
        Ok(())
    }
}

/// How one footprint is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectStyle {
    pub color: [u8; 3],
    /// Top of the object above the floor.
    pub height_m: f64,
    /// Below this height the faces are a neutral cabinet (the counter under a microwave).
    pub base_m: f64,
    /// Vertical extents [z0, z1] of the rows of sign plates on the faces.
    pub sign_rows_m: Vec<[f64; 2]>,
}

/// Height of an object by what its label names (case-insensitive keywords), and the sign band.
/// Shelves and anything unknown are 1.6 m.
pub fn default_style(label: &str) -> ObjectStyle {
    let l = label.to_lowercase();
    let has = |words: &[&str]| words.iter().any(|w| l.contains(w));
    let (base_m, height_m) = if has(&["microwave"]) {
        (0.9, 1.3)
    } else if has(&[
        "door",
        "entrance",
        "exit",
        "gate",
        "drink",
        "fridge",
        "refrigerator",
        "freezer",
        "beverage",
    ]) {
        (0.0, 2.0)
    } else if has(&["register", "counter", "checkout", "cashier"]) {
        (0.0, 1.0)
    } else if has(&["case", "rice ball"]) {
        (0.0, 1.4)
    } else {
        (0.0, 1.6)
    };
    ObjectStyle {
        color: label_color(label),
        height_m,
        base_m,
        sign_rows_m: sign_rows(base_m, height_m),
    }
}

/// Height of a sign plate.
pub const SIGN_PLATE_M: f64 = 0.26;

/// The rows of sign plates of an object: centred at 0.5, 1.1 and 1.7 m where they fit on the
/// coloured part (like shelf-edge signs), else one row near the top.
fn sign_rows(base_m: f64, height_m: f64) -> Vec<[f64; 2]> {
    let ph = SIGN_PLATE_M;
    let rows: Vec<[f64; 2]> = [0.5, 1.1, 1.7]
        .into_iter()
        .filter(|z| z - ph / 2.0 >= base_m + 0.03 && z + ph / 2.0 <= height_m - 0.06)
        .map(|z| [z - ph / 2.0, z + ph / 2.0])
        .collect();
    if !rows.is_empty() {
        return rows;
    }
    let ph = ph.min((height_m - base_m - 0.08).max(0.02));
    let top = height_m - 0.05;
    vec![[top - ph, top]]
}

/// A label's colour: a hue from a hash of the lower-cased label (stable across maps and
/// relabels of other footprints), saturated and mid-bright so the white signs stand out.
pub fn label_color(label: &str) -> [u8; 3] {
    let mut h: u32 = 0x811c_9dc5;
    for b in label.trim().to_lowercase().bytes() {
        h ^= b as u32;
        h = h.wrapping_mul(0x0100_0193);
    }
    // Finalise so that similar strings spread over the hue circle.
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    let hue = (h % 360) as f64;
    let sat = 0.55 + 0.25 * ((h >> 9) % 100) as f64 / 100.0;
    let val = 0.62 + 0.2 * ((h >> 17) % 100) as f64 / 100.0;
    hsv_to_rgb(hue, sat, val)
}

/// Colour `i` of the world palette: hues a golden angle apart, alternating brightness.
pub fn palette_color(i: usize) -> [u8; 3] {
    let hue = (15.0 + i as f64 * 137.507_764) % 360.0;
    let val = if i.is_multiple_of(2) { 0.78 } else { 0.64 };
    hsv_to_rgb(hue, 0.68, val)
}

fn parse_hex_color(s: &str) -> Option<[u8; 3]> {
    let h = s.trim().strip_prefix('#')?;
    if h.len() != 6 || !h.is_ascii() {
        return None;
    }
    let p = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([p(0)?, p(2)?, p(4)?])
}

fn hsv_to_rgb(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let hp = h / 60.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let to = |f: f64| ((f + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [to(r), to(g), to(b)]
}

fn style_of(f: &Footprint) -> ObjectStyle {
    let mut s = default_style(&f.label);
    let num = |k: &str| f.properties.get(k).and_then(|v| v.as_f64());
    let (mut changed, mut base, mut height) = (false, s.base_m, s.height_m);
    if let Some(h) = num("height_m").filter(|h| h.is_finite() && *h > 0.0) {
        height = h;
        changed = true;
    }
    if let Some(b) = num("base_m").filter(|b| b.is_finite() && *b >= 0.0) {
        base = b;
        changed = true;
    }
    if changed {
        base = base.min(height * 0.9);
        s.base_m = base;
        s.height_m = height;
        s.sign_rows_m = sign_rows(base, height);
    }
    s
}

/// A sign's text rasterised once: coverage in [0, 1] with padding, and its mip levels.
struct SignBitmap {
    /// levels[0] is full resolution; each next level halves both sides.
    levels: Vec<Mask>,
    /// Width / height of the plate.
    aspect: f64,
}

struct Mask {
    w: usize,
    h: usize,
    a: Vec<f32>,
}

impl Mask {
    fn sample(&self, u: f64, v: f64) -> f32 {
        // Bilinear, clamped to the edge.
        let x = (u * self.w as f64 - 0.5).clamp(0.0, (self.w - 1) as f64);
        let y = (v * self.h as f64 - 0.5).clamp(0.0, (self.h - 1) as f64);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.w - 1), (y0 + 1).min(self.h - 1));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let at = |x: usize, y: usize| self.a[y * self.w + x];
        let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
        let bot = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
        top * (1.0 - fy) + bot * fy
    }

    fn halve(&self) -> Mask {
        let (w, h) = (self.w.div_ceil(2), self.h.div_ceil(2));
        let mut a = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut sum = 0.0;
                let mut n = 0.0;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (sx, sy) = (2 * x + dx, 2 * y + dy);
                    if sx < self.w && sy < self.h {
                        sum += self.a[sy * self.w + sx];
                        n += 1.0;
                    }
                }
                a[y * w + x] = sum / n;
            }
        }
        Mask { w, h, a }
    }
}

/// Cap height of the rasterised sign text, texels.
const SIGN_CAP_PX: f32 = 64.0;

fn rasterize_sign(font: &FontRef<'_>, lines: &[String]) -> SignBitmap {
    // DejaVu's cap height is 0.729 em.
    let scale = PxScale::from(SIGN_CAP_PX / 0.729);
    let sf = font.as_scaled(scale);
    let line_h = (SIGN_CAP_PX * 1.45).ceil();
    let pad = (SIGN_CAP_PX * 0.45).ceil();
    let widths: Vec<f32> = lines
        .iter()
        .map(|line| {
            let mut x = 0.0;
            let mut prev = None;
            for ch in line.chars() {
                let id = font.glyph_id(ch);
                if let Some(p) = prev {
                    x += sf.kern(p, id);
                }
                x += sf.h_advance(id);
                prev = Some(id);
            }
            x
        })
        .collect();
    let text_w = widths.iter().copied().fold(0.0, f32::max);
    let w = (text_w + 2.0 * pad).ceil() as usize;
    let h = (lines.len() as f32 * line_h - (line_h - SIGN_CAP_PX) + 2.0 * pad).ceil() as usize;
    let mut a = vec![0.0f32; w * h];
    for (k, line) in lines.iter().enumerate() {
        // Baseline: caps sit between baseline − cap and baseline.
        let baseline = pad + SIGN_CAP_PX + k as f32 * line_h;
        let mut x = pad + (text_w - widths[k]) / 2.0;
        let mut prev = None;
        for ch in line.chars() {
            let id = font.glyph_id(ch);
            if let Some(p) = prev {
                x += sf.kern(p, id);
            }
            let glyph = id.with_scale_and_position(scale, ab_glyph::point(x, baseline));
            x += sf.h_advance(id);
            prev = Some(id);
            if let Some(outline) = font.outline_glyph(glyph) {
                let b = outline.px_bounds();
                outline.draw(|gx, gy, c| {
                    let px = b.min.x as i64 + gx as i64;
                    let py = b.min.y as i64 + gy as i64;
                    if px >= 0 && py >= 0 && (px as usize) < w && (py as usize) < h {
                        let i = py as usize * w + px as usize;
                        a[i] = (a[i] + c).min(1.0);
                    }
                });
            }
        }
    }
    let mut levels = vec![Mask { w, h, a }];
    while levels.last().is_some_and(|m| m.w > 4 && m.h > 4) {
        let next = levels.last().unwrap().halve();
        levels.push(next);
    }
    SignBitmap {
        levels,
        aspect: w as f64 / h as f64,
    }
}

/// One sign plate on a face: along-face range [u0, u1] (metres from the segment start, which
/// is the viewer's left), heights [z0, z1], and which bitmap.
#[derive(Clone, Debug)]
struct Plate {
    u: [f64; 2],
    z: [f64; 2],
    sign: usize,
}

/// A boundary segment with what is needed to draw it.
struct Face {
    seg: Segment,
    len: f64,
    /// Brightness factor from the face orientation (fixed light from the south-west).
    shade: f32,
    plates: Vec<Plate>,
}

struct Object {
    style: ObjectStyle,
}

/// A world ready to be photographed: walls and extruded footprints with their signs.
pub struct World {
    faces: Vec<Face>,
    objects: Vec<Object>,
    signs: Vec<SignBitmap>,
    labels: Vec<String>,
}

/// Sign text layouts for a label: one line, or two lines split at the word boundary that
/// balances them best (for multi-word labels).
fn sign_layouts(label: &str) -> Vec<Vec<String>> {
    let text: String = label
        .trim()
        .to_uppercase()
        .chars()
        .map(|c| if c.is_ascii_graphic() { c } else { ' ' })
        .collect();
    let words: Vec<&str> = text.split_whitespace().collect();
    let mut out = vec![vec![words.join(" ")]];
    if words.len() >= 2 {
        let best = (1..words.len())
            .min_by_key(|&k| {
                let a = words[..k].join(" ").len() as i64;
                let b = words[k..].join(" ").len() as i64;
                (a - b).abs()
            })
            .unwrap();
        out.push(vec![words[..best].join(" "), words[best..].join(" ")]);
    }
    out
}

impl World {
    /// The world of a map directory: its footprints, and walls from its occupancy grid when
    /// it has one.
    pub fn from_map(map: &MapDir) -> Result<World> {
        World::new(&map.footprints, map.occupancy.as_ref())
    }

    /// Footprints extruded with [`default_style`] (or their `height_m` / `base_m`
    /// properties), and the grid's occupied cells outside every footprint as walls.
    #[expect(
        clippy::too_many_lines,
        reason = "not yet split into named steps; clippy.toml holds the limit"
    )]
    pub fn new(footprints: &FootprintMap, occupancy: Option<&OccupancyGrid>) -> Result<World> {
        let scene = match occupancy {
            Some(grid) => Scene::with_walls(footprints, grid, WallOcclusion { margin_m: 0.0 })?,
            None => Scene::from_footprints(footprints)?,
        };
        let font = FontRef::try_from_slice(SIGN_FONT_TTF)
            .map_err(|e| Error::invalid(format!("embedded sign font: {e}")))?;
        // Distinct labels get hues a golden angle apart (in sorted label order), so the
        // labels of one map are easy to tell apart; a `color` property "#rrggbb" overrides.
        let labels = footprints.labels();
        let objects: Vec<Object> = footprints
            .footprints
            .iter()
            .map(|f| {
                let mut style = style_of(f);
                let i = labels.binary_search(&f.label).unwrap_or(0);
                style.color = palette_color(i);
                if let Some(c) = f
                    .properties
                    .get("color")
                    .and_then(|v| v.as_str())
                    .and_then(parse_hex_color)
                {
                    style.color = c;
                }
                Object { style }
            })
            .collect();
        let mut signs: Vec<SignBitmap> = vec![];
        let mut sign_index: HashMap<Vec<String>, usize> = HashMap::new();
        let mut faces = Vec::with_capacity(scene.segments.len());
        for seg in scene.segments {
            let e = [seg.b[0] - seg.a[0], seg.b[1] - seg.a[1]];
            let len = e[0].hypot(e[1]);
            if len < 1e-9 {
                continue;
            }
            let dir = [e[0] / len, e[1] / len];
            // Outward normal is the right-hand side of a → b (the solid is on the left).
            let n = [dir[1], -dir[0]];
            let light = [-0.6f64, -0.8];
            let shade = (0.78 + 0.22 * (n[0] * light[0] + n[1] * light[1])) as f32;
            let mut plates = vec![];
            if seg.owner != HIT_WALL {
                let fp = &footprints.footprints[seg.owner as usize];
                let style = &objects[seg.owner as usize].style;
                // Pick the layout with the largest letters that fits the row and the face.
                let row_h = style
                    .sign_rows_m
                    .iter()
                    .map(|r| r[1] - r[0])
                    .fold(f64::INFINITY, f64::min);
                let mut best: Option<(f64, usize, f64)> = None; // (letter size, sign, plate h)
                for lines in sign_layouts(&fp.label) {
                    if lines.iter().all(|l| l.is_empty()) {
                        continue;
                    }
                    let n_lines = lines.len() as f64;
                    let idx = *sign_index.entry(lines.clone()).or_insert_with(|| {
                        signs.push(rasterize_sign(&font, &lines));
                        signs.len() - 1
                    });
                    let aspect = signs[idx].aspect;
                    let plate_h = row_h.min(0.94 * len / aspect);
                    let letter = plate_h / n_lines;
                    if best.is_none_or(|(l, _, _)| letter > l * 1.05) {
                        best = Some((letter, idx, plate_h));
                    }
                }
                if let Some((_, idx, plate_h)) = best {
                    let plate_w = plate_h * signs[idx].aspect;
                    let gap = (0.35 * plate_w).max(0.25);
                    let copies = (((len + gap) / (plate_w + gap)).floor() as usize).max(1);
                    let centres: Vec<f64> = (0..copies)
                        .map(|k| len * (k as f64 + 0.5) / copies as f64)
                        .collect();
                    for (r, row) in style.sign_rows_m.iter().enumerate() {
                        let zc = (row[0] + row[1]) / 2.0;
                        // Odd rows are staggered half a pitch, so that a view cut by the image
                        // edge or an occluder still shows one whole sign.
                        let row_centres: Vec<f64> = if r % 2 == 1 && copies >= 2 {
                            centres.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect()
                        } else {
                            centres.clone()
                        };
                        for c in row_centres {
                            plates.push(Plate {
                                u: [c - plate_w / 2.0, c + plate_w / 2.0],
                                z: [zc - plate_h / 2.0, zc + plate_h / 2.0],
                                sign: idx,
                            });
                        }
                    }
                }
            }
            faces.push(Face {
                seg,
                len,
                shade,
                plates,
            });
        }
        Ok(World {
            faces,
            objects,
            signs,
            labels: footprints
                .footprints
                .iter()
                .map(|f| f.label.clone())
                .collect(),
        })
    }

    /// The colour faces of `label` are drawn with (before shading), if a footprint has it.
    pub fn label_color(&self, label: &str) -> Option<[u8; 3]> {
        self.labels
            .iter()
            .position(|l| l == label)
            .map(|i| self.objects[i].style.color)
    }

    /// The style footprint `index` is drawn with.
    pub fn style(&self, index: usize) -> Option<&ObjectStyle> {
        self.objects.get(index).map(|o| &o.style)
    }

    /// Labels of the footprints, by footprint index.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The images of every camera of `rig` with the robot at `robot`, in rig order.
    pub fn render_rig(&self, robot: Pose2, rig: &Rig, cfg: &RenderConfig) -> Result<Vec<RgbImage>> {
        rig.cameras
            .iter()
            .map(|c| self.render_camera(robot, c, cfg))
            .collect()
    }

    /// The image of one rig camera with the robot at `robot`.
    pub fn render_camera(
        &self,
        robot: Pose2,
        camera: &Camera,
        cfg: &RenderConfig,
    ) -> Result<RgbImage> {
        let p = camera.position(&robot);
        let yaw = robot.theta + camera.yaw_deg.to_radians();
        self.render(
            Pose2::new(p[0], p[1], yaw),
            camera.hfov_deg.to_radians(),
            cfg,
        )
    }

    /// The image of a camera at map-frame `camera` (position and viewing direction) with
    /// horizontal field of view `hfov_rad`.
    pub fn render(&self, camera: Pose2, hfov_rad: f64, cfg: &RenderConfig) -> Result<RgbImage> {
        cfg.validate()?;
        if !camera.is_finite() {
            return Err(Error::invalid(format!(
                "render: camera pose {camera:?} is not finite"
            )));
        }
        if !(hfov_rad.is_finite() && hfov_rad > 0.0 && hfov_rad < std::f64::consts::PI * 0.99) {
            return Err(Error::invalid(format!(
                "render: hfov must be in (0°, 178°), got {:.1}°",
                hfov_rad.to_degrees()
            )));
        }
        let ss = cfg.supersample as usize;
        let (w, h) = (cfg.width as usize * ss, cfg.height as usize * ss);
        let mut buf = vec![[0f32; 3]; w * h];
        let f = (w as f64 / 2.0) / (hfov_rad / 2.0).tan();
        let mut hits: Vec<Hit> = Vec::with_capacity(64);
        let mut column = vec![[0f32; 3]; h];
        for col in 0..w {
            let delta = ((w as f64 / 2.0 - (col as f64 + 0.5)) / f).atan();
            self.render_column(camera, delta, f, cfg, h, &mut hits, &mut column);
            for (row, px) in column.iter().enumerate() {
                buf[row * w + col] = *px;
            }
        }
        // Box-filter the supersampled buffer down to the output size.
        let (ow, oh) = (cfg.width as usize, cfg.height as usize);
        let norm = 1.0 / (ss * ss) as f32;
        let mut img = RgbImage::new(cfg.width, cfg.height);
        for y in 0..oh {
            for x in 0..ow {
                let mut acc = [0f32; 3];
                for dy in 0..ss {
                    let row = &buf[(y * ss + dy) * w + x * ss..(y * ss + dy) * w + x * ss + ss];
                    for px in row {
                        for k in 0..3 {
                            acc[k] += px[k];
                        }
                    }
                }
                let to = |v: f32| (v * norm).round().clamp(0.0, 255.0) as u8;
                img.put_pixel(
                    x as u32,
                    y as u32,
                    image::Rgb([to(acc[0]), to(acc[1]), to(acc[2])]),
                );
            }
        }
        Ok(img)
    }

    #[allow(clippy::too_many_arguments)]
    #[expect(
        clippy::too_many_lines,
        reason = "not yet split into named steps; clippy.toml holds the limit"
    )]
    fn render_column(
        &self,
        camera: Pose2,
        delta: f64,
        f: f64,
        cfg: &RenderConfig,
        h: usize,
        hits: &mut Vec<Hit>,
        out: &mut [[f32; 3]],
    ) {
        let ang = camera.theta + delta;
        let d = [ang.cos(), ang.sin()];
        let o = [camera.x, camera.y];
        let cos_delta = delta.cos();
        let cy = h as f64 / 2.0;
        let cam_h = cfg.camera_height_m;

        // Background: ceiling above the horizon, tiled floor below.
        for (row, px) in out.iter_mut().enumerate() {
            let y = row as f64 + 0.5;
            *px = if y < cy {
                let t = ((cy - y) / cy) as f32;
                [236.0 - 14.0 * t, 236.0 - 12.0 * t, 230.0 - 10.0 * t]
            } else {
                let depth = f * cam_h / (y - cy);
                let dist = depth / cos_delta;
                let p = [o[0] + d[0] * dist, o[1] + d[1] * dist];
                let tile = ((p[0] / 0.5).floor() as i64 + (p[1] / 0.5).floor() as i64) & 1;
                let fade = (1.0 - (dist / 40.0).min(1.0)) as f32;
                let base = if tile == 0 { 196.0 } else { 178.0 };
                let v = base * (0.9 + 0.1 * fade);
                [v, v - 4.0, v - 10.0]
            };
        }

        hits.clear();
        for (i, face) in self.faces.iter().enumerate() {
            let s = &face.seg;
            let e = [s.b[0] - s.a[0], s.b[1] - s.a[1]];
            let denom = d[0] * e[1] - d[1] * e[0];
            if denom.abs() < 1e-12 {
                continue;
            }
            let ao = [s.a[0] - o[0], s.a[1] - o[1]];
            let t = (ao[0] * e[1] - ao[1] * e[0]) / denom;
            let u = (ao[0] * d[1] - ao[1] * d[0]) / denom;
            // Half-open along the segment so a ray through a shared vertex counts once.
            if t > 1e-9 && t < cfg.max_distance_m && (0.0..1.0).contains(&u) {
                hits.push(Hit {
                    t,
                    face: i,
                    u: u * face.len,
                    entering: denom < 0.0,
                });
            }
        }
        hits.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.entering.cmp(&b.entering)));

        // Rows ≥ ymax are covered by something nearer.
        let mut ymax = h as f64;
        let mut inside: Vec<(u16, f64)> = vec![];
        let row_of = |z: f64, depth: f64| cy - f * (z - cam_h) / depth;
        for hit in hits.iter() {
            let face = &self.faces[hit.face];
            let depth = hit.t * cos_delta;
            if face.seg.owner == HIT_WALL {
                if !hit.entering {
                    continue;
                }
                let y0 = row_of(cfg.wall_height_m, depth);
                let y1 = row_of(0.0, depth).min(ymax);
                let shade = face.shade * fog(hit.t);
                for_rows(y0, y1, h, |row, y| {
                    let z = cam_h - (y - cy) * depth / f;
                    let c = if z < 0.12 {
                        [150.0, 140.0, 128.0]
                    } else {
                        [222.0, 214.0, 196.0]
                    };
                    out[row] = scale(c, shade);
                });
                break;
            }
            let owner = face.seg.owner;
            let style = &self.objects[owner as usize].style;
            if hit.entering {
                if inside.iter().any(|(k, _)| *k == owner) {
                    continue;
                }
                inside.push((owner, hit.t));
                let y0 = row_of(style.height_m, depth);
                let y1 = row_of(0.0, depth).min(ymax);
                let shade = face.shade * fog(hit.t);
                let color = style.color.map(|c| c as f32);
                // Mip level: texels of the sign per screen pixel, vertically.
                for_rows(y0, y1, h, |row, y| {
                    let z = cam_h - (y - cy) * depth / f;
                    let c = if z < style.base_m {
                        [150.0, 150.0, 154.0]
                    } else if z > style.height_m - 0.05 {
                        scale(color, 0.8)
                    } else {
                        match face.plates.iter().find(|p| {
                            hit.u >= p.u[0] && hit.u < p.u[1] && z >= p.z[0] && z < p.z[1]
                        }) {
                            Some(p) => {
                                let sign = &self.signs[p.sign];
                                let plate_px = f * (p.z[1] - p.z[0]) / depth;
                                let texels = sign.levels[0].h as f64 / plate_px.max(1e-6);
                                let level = (texels.log2().floor().max(0.0) as usize)
                                    .min(sign.levels.len() - 1);
                                let su = (hit.u - p.u[0]) / (p.u[1] - p.u[0]);
                                let sv = (p.z[1] - z) / (p.z[1] - p.z[0]);
                                let a = sign.levels[level].sample(su, sv);
                                let white = [250.0, 250.0, 246.0];
                                let ink = [18.0, 18.0, 22.0];
                                // Signs are lit: keep the plates bright on every face.
                                let k = 1.0 / shade.max(0.05) * (0.9 + 0.1 * shade);
                                [
                                    (white[0] + (ink[0] - white[0]) * a) * k,
                                    (white[1] + (ink[1] - white[1]) * a) * k,
                                    (white[2] + (ink[2] - white[2]) * a) * k,
                                ]
                            }
                            None => color,
                        }
                    };
                    out[row] = scale(c, shade);
                });
                ymax = ymax.min(y0.max(0.0));
            } else if let Some(pos) = inside.iter().position(|(k, _)| *k == owner) {
                inside.swap_remove(pos);
                if style.height_m < cam_h {
                    // The top surface, seen from above, between the entry and exit depths.
                    let y0 = row_of(style.height_m, depth);
                    let y1 = ymax;
                    let top = scale(style.color.map(|c| c as f32), 1.12 * fog(hit.t));
                    for_rows(y0, y1, h, |row, _| out[row] = top);
                    ymax = ymax.min(y0.max(0.0));
                }
            }
            if ymax <= 0.0 {
                break;
            }
        }
    }
}

struct Hit {
    t: f64,
    face: usize,
    /// Metres along the face from its start.
    u: f64,
    entering: bool,
}

/// Slight darkening with distance.
fn fog(t: f64) -> f32 {
    (1.0 - 0.25 * (t / 20.0).min(1.0)) as f32
}

fn scale(c: [f32; 3], k: f32) -> [f32; 3] {
    [c[0] * k, c[1] * k, c[2] * k]
}

/// Call `draw(row, row centre)` for every row whose centre lies in [y0, y1).
fn for_rows(y0: f64, y1: f64, h: usize, mut draw: impl FnMut(usize, f64)) {
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        return;
    }
    let start = (y0 - 0.5).ceil().max(0.0) as usize;
    let end = ((y1 - 0.5).ceil().max(0.0) as usize).min(h);
    for row in start..end {
        draw(row, row as f64 + 0.5);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_layouts_split_multi_word_labels() {
        assert_eq!(sign_layouts("gum"), vec![vec!["GUM".to_string()]]);
        let l = sign_layouts("microwave oven");
        assert_eq!(l[1], vec!["MICROWAVE".to_string(), "OVEN".to_string()]);
    }

    #[test]
    fn colors_are_stable_and_distinct() {
        assert_eq!(label_color("snack"), label_color(" Snack "));
        let p: Vec<[u8; 3]> = (0..12).map(palette_color).collect();
        for i in 0..p.len() {
            for j in 0..i {
                assert_ne!(p[i], p[j]);
            }
        }
        assert_eq!(parse_hex_color("#ff8000"), Some([255, 128, 0]));
    }
}
