//! The ray caster: per image column, what the camera sees — the ceiling and tiled floor
//! behind everything, then the faces the column's ray crosses, front to back, until a wall or
//! nearer objects cover the column.

use super::config::RenderConfig;
use super::scene::{Face, World};
use super::sign::Plate;
use super::style::ObjectStyle;
use image::RgbImage;
use vlgloc_core::error::{Error, Result};
use vlgloc_core::geometry::Pose2;
use vlgloc_core::rig::{Camera, Rig};
use vlgloc_core::visibility::HIT_WALL;

impl World {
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
            let ray = ColumnRay::new(camera, delta, f, h, cfg.camera_height_m);
            self.render_column(&ray, cfg, &mut hits, &mut column);
            for (row, px) in column.iter().enumerate() {
                buf[row * w + col] = *px;
            }
        }
        Ok(box_filter(&buf, w, cfg))
    }

    /// Paint one column (`out`, one pixel per row): the background, then what the ray hits.
    fn render_column(
        &self,
        ray: &ColumnRay,
        cfg: &RenderConfig,
        hits: &mut Vec<Hit>,
        out: &mut [[f32; 3]],
    ) {
        paint_background(ray, out);
        self.cast(ray, cfg.max_distance_m, hits);
        self.paint_hits(ray, cfg, hits, out);
    }

    /// Every face the ray crosses within `max_distance_m`, nearest first (at equal distance,
    /// a face the ray leaves before one it enters).
    fn cast(&self, ray: &ColumnRay, max_distance_m: f64, hits: &mut Vec<Hit>) {
        let (o, d) = (ray.o, ray.d);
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
            if t > 1e-9 && t < max_distance_m && (0.0..1.0).contains(&u) {
                hits.push(Hit {
                    t,
                    face: i,
                    u: u * face.len,
                    entering: denom < 0.0,
                });
            }
        }
        hits.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.entering.cmp(&b.entering)));
    }

    /// Paint the hits front to back: an object's faces where the ray enters it, its top
    /// where it leaves one lower than the camera, and the first wall the ray enters ends the
    /// column.
    fn paint_hits(&self, ray: &ColumnRay, cfg: &RenderConfig, hits: &[Hit], out: &mut [[f32; 3]]) {
        // Rows ≥ ymax are covered by something nearer.
        let mut ymax = ray.h as f64;
        let mut inside: Vec<(u16, f64)> = vec![];
        for hit in hits {
            let face = &self.faces[hit.face];
            if face.seg.owner == HIT_WALL {
                if !hit.entering {
                    continue;
                }
                paint_wall(ray, cfg.wall_height_m, face, hit, ymax, out);
                break;
            }
            let owner = face.seg.owner;
            let style = &self.objects[owner as usize].style;
            if hit.entering {
                if inside.iter().any(|(k, _)| *k == owner) {
                    continue;
                }
                inside.push((owner, hit.t));
                let y0 = self.paint_face(ray, style, face, hit, ymax, out);
                ymax = ymax.min(y0.max(0.0));
            } else if let Some(pos) = inside.iter().position(|(k, _)| *k == owner) {
                inside.swap_remove(pos);
                if style.height_m < ray.cam_h {
                    let y0 = paint_top(ray, style, hit, ymax, out);
                    ymax = ymax.min(y0.max(0.0));
                }
            }
            if ymax <= 0.0 {
                break;
            }
        }
    }

    /// Paint the face of an object the ray enters at `hit`, above row `ymax`: the cabinet
    /// below its base, a darker band at its top, its sign plates, else its colour. Returns
    /// the row of its top edge.
    fn paint_face(
        &self,
        ray: &ColumnRay,
        style: &ObjectStyle,
        face: &Face,
        hit: &Hit,
        ymax: f64,
        out: &mut [[f32; 3]],
    ) -> f64 {
        let depth = hit.t * ray.cos_delta;
        let y0 = ray.row_of(style.height_m, depth);
        let y1 = ray.row_of(0.0, depth).min(ymax);
        let shade = face.shade * fog(hit.t);
        let color = style.color.map(|c| c as f32);
        for_rows(y0, y1, ray.h, |row, y| {
            let z = ray.z_at(y, depth);
            let c = if z < style.base_m {
                CABINET
            } else if z > style.height_m - 0.05 {
                scale(color, 0.8)
            } else {
                match face
                    .plates
                    .iter()
                    .find(|p| hit.u >= p.u[0] && hit.u < p.u[1] && z >= p.z[0] && z < p.z[1])
                {
                    Some(p) => {
                        let plate_px = ray.f * (p.z[1] - p.z[0]) / depth;
                        self.plate_texel(p, hit.u, z, plate_px, shade)
                    }
                    None => color,
                }
            };
            out[row] = scale(c, shade);
        });
        y0
    }

    /// The colour of plate `p` at along-face `u` and height `z` when it is `plate_px` pixels
    /// high on a face shaded `shade`: black ink on white, lit so that the plates stay bright
    /// on every face.
    fn plate_texel(&self, p: &Plate, u: f64, z: f64, plate_px: f64, shade: f32) -> [f32; 3] {
        let su = (u - p.u[0]) / (p.u[1] - p.u[0]);
        let sv = (p.z[1] - z) / (p.z[1] - p.z[0]);
        let a = self.signs[p.sign].coverage(su, sv, plate_px);
        let k = 1.0 / shade.max(0.05) * (0.9 + 0.1 * shade);
        [
            (PLATE_WHITE[0] + (PLATE_INK[0] - PLATE_WHITE[0]) * a) * k,
            (PLATE_WHITE[1] + (PLATE_INK[1] - PLATE_WHITE[1]) * a) * k,
            (PLATE_WHITE[2] + (PLATE_INK[2] - PLATE_WHITE[2]) * a) * k,
        ]
    }
}

/// Neutral cabinet under an object's base (the counter under a microwave).
const CABINET: [f32; 3] = [150.0, 150.0, 154.0];
/// Wall paint, and the skirting board along the floor.
const WALL: [f32; 3] = [222.0, 214.0, 196.0];
const SKIRTING: [f32; 3] = [150.0, 140.0, 128.0];
/// Sign plates: white, with near-black ink.
const PLATE_WHITE: [f32; 3] = [250.0, 250.0, 246.0];
const PLATE_INK: [f32; 3] = [18.0, 18.0, 22.0];

/// The ray of one image column and how heights along it project to rows.
struct ColumnRay {
    /// The camera position and the ray's direction.
    o: [f64; 2],
    d: [f64; 2],
    /// Cosine of the angle between the ray and the optical axis: depth = distance × this.
    cos_delta: f64,
    /// Focal length, pixels.
    f: f64,
    /// Image height and the horizon row, pixels.
    h: usize,
    cy: f64,
    /// Camera height above the floor.
    cam_h: f64,
}

impl ColumnRay {
    /// The ray `delta` radians left of the optical axis of `camera`.
    fn new(camera: Pose2, delta: f64, f: f64, h: usize, cam_h: f64) -> ColumnRay {
        let ang = camera.theta + delta;
        ColumnRay {
            o: [camera.x, camera.y],
            d: [ang.cos(), ang.sin()],
            cos_delta: delta.cos(),
            f,
            h,
            cy: h as f64 / 2.0,
            cam_h,
        }
    }

    /// The row (fractional) where height `z` at `depth` appears.
    fn row_of(&self, z: f64, depth: f64) -> f64 {
        self.cy - self.f * (z - self.cam_h) / depth
    }

    /// The height at `depth` seen at row centre `y`.
    fn z_at(&self, y: f64, depth: f64) -> f64 {
        self.cam_h - (y - self.cy) * depth / self.f
    }
}

/// Ceiling above the horizon, tiled floor (0.5 m tiles, fading with distance) below.
fn paint_background(ray: &ColumnRay, out: &mut [[f32; 3]]) {
    let (o, d, cy) = (ray.o, ray.d, ray.cy);
    for (row, px) in out.iter_mut().enumerate() {
        let y = row as f64 + 0.5;
        *px = if y < cy {
            let t = ((cy - y) / cy) as f32;
            [236.0 - 14.0 * t, 236.0 - 12.0 * t, 230.0 - 10.0 * t]
        } else {
            let depth = ray.f * ray.cam_h / (y - cy);
            let dist = depth / ray.cos_delta;
            let p = [o[0] + d[0] * dist, o[1] + d[1] * dist];
            let tile = ((p[0] / 0.5).floor() as i64 + (p[1] / 0.5).floor() as i64) & 1;
            let fade = (1.0 - (dist / 40.0).min(1.0)) as f32;
            let base = if tile == 0 { 196.0 } else { 178.0 };
            let v = base * (0.9 + 0.1 * fade);
            [v, v - 4.0, v - 10.0]
        };
    }
}

/// Paint the wall the ray enters at `hit`, `wall_height_m` high, above row `ymax`.
fn paint_wall(
    ray: &ColumnRay,
    wall_height_m: f64,
    face: &Face,
    hit: &Hit,
    ymax: f64,
    out: &mut [[f32; 3]],
) {
    let depth = hit.t * ray.cos_delta;
    let y0 = ray.row_of(wall_height_m, depth);
    let y1 = ray.row_of(0.0, depth).min(ymax);
    let shade = face.shade * fog(hit.t);
    for_rows(y0, y1, ray.h, |row, y| {
        let z = ray.z_at(y, depth);
        let c = if z < 0.12 { SKIRTING } else { WALL };
        out[row] = scale(c, shade);
    });
}

/// Paint the top surface of an object lower than the camera, seen from above between the
/// depths where the ray enters and leaves it (`hit`), above row `ymax`. Returns the row of
/// its far edge.
fn paint_top(
    ray: &ColumnRay,
    style: &ObjectStyle,
    hit: &Hit,
    ymax: f64,
    out: &mut [[f32; 3]],
) -> f64 {
    let depth = hit.t * ray.cos_delta;
    let y0 = ray.row_of(style.height_m, depth);
    let y1 = ymax;
    let top = scale(style.color.map(|c| c as f32), 1.12 * fog(hit.t));
    for_rows(y0, y1, ray.h, |row, _| out[row] = top);
    y0
}

/// Box-filter the supersampled buffer (`w` pixels wide) down to the output size.
fn box_filter(buf: &[[f32; 3]], w: usize, cfg: &RenderConfig) -> RgbImage {
    let ss = cfg.supersample as usize;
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
    img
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
