//! Plots for the evaluation, drawn twice from one list of primitives: as SVG text (by hand)
//! and as PNG (rasterised here with the `image` crate and a built-in 5 × 7 bitmap font, so
//! no system fonts are needed; lowercase is drawn in capitals).
//!
//! - [`cdf`]: the empirical CDF of an error per method;
//! - [`grouped_bars`]: mean ± std per method and environment, like the paper's table;
//! - [`map_figure`]: an occupancy grid with footprints and a trajectory.

use crate::map::{FootprintMap, OccupancyGrid};
use crate::{Error, Result};
use image::{Rgba, RgbaImage};
use std::fmt::Write as _;
use std::path::Path;

pub type Rgb = [u8; 3];

/// Colours of the methods, in the order MCL, CBGL, VO, VS, then others.
pub const PALETTE: [Rgb; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
];

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Anchor {
    Start,
    Middle,
    End,
}

#[derive(Clone, Debug, PartialEq)]
enum Prim {
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<(Rgb, f64)>,
        stroke: Option<(Rgb, f64)>,
    },
    Line {
        pts: Vec<[f64; 2]>,
        colour: Rgb,
        width: f64,
    },
    Polygon {
        pts: Vec<[f64; 2]>,
        fill: (Rgb, f64),
        stroke: Option<(Rgb, f64)>,
    },
    Circle {
        c: [f64; 2],
        r: f64,
        fill: Rgb,
    },
    Text {
        at: [f64; 2],
        text: String,
        size: f64,
        colour: Rgb,
        anchor: Anchor,
    },
    /// A raster image (grayscale), placed at `at` with size `size` in figure units.
    Gray {
        at: [f64; 2],
        size: [f64; 2],
        width: usize,
        height: usize,
        /// Top row first.
        pixels: Vec<u8>,
    },
}

/// A figure in pixel coordinates (y down), `width × height`.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub width: f64,
    pub height: f64,
    prims: Vec<Prim>,
}

impl Figure {
    pub fn new(width: f64, height: f64) -> Figure {
        let mut f = Figure {
            width,
            height,
            prims: vec![],
        };
        f.rect(0.0, 0.0, width, height, Some(([255, 255, 255], 1.0)), None);
        f
    }

    pub fn rect(
        &mut self,
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<(Rgb, f64)>,
        stroke: Option<(Rgb, f64)>,
    ) {
        self.prims.push(Prim::Rect {
            x,
            y,
            w,
            h,
            fill,
            stroke,
        });
    }

    pub fn line(&mut self, pts: Vec<[f64; 2]>, colour: Rgb, width: f64) {
        self.prims.push(Prim::Line { pts, colour, width });
    }

    pub fn polygon(&mut self, pts: Vec<[f64; 2]>, fill: (Rgb, f64), stroke: Option<(Rgb, f64)>) {
        self.prims.push(Prim::Polygon { pts, fill, stroke });
    }

    pub fn circle(&mut self, c: [f64; 2], r: f64, fill: Rgb) {
        self.prims.push(Prim::Circle { c, r, fill });
    }

    pub fn text(&mut self, at: [f64; 2], text: impl Into<String>, size: f64, anchor: Anchor) {
        self.prims.push(Prim::Text {
            at,
            text: text.into(),
            size,
            colour: [0, 0, 0],
            anchor,
        });
    }

    pub fn to_svg(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#,
            w = self.width,
            h = self.height
        );
        let rgb = |c: Rgb| format!("rgb({},{},{})", c[0], c[1], c[2]);
        for p in &self.prims {
            match p {
                Prim::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    let fill = fill.map_or("none".to_string(), |(c, a)| {
                        format!("{}\" fill-opacity=\"{a}", rgb(c))
                    });
                    let stroke = stroke.map_or(String::new(), |(c, w)| {
                        format!(r#" stroke="{}" stroke-width="{w}""#, rgb(c))
                    });
                    let _ = writeln!(
                        s,
                        r#"<rect x="{x:.2}" y="{y:.2}" width="{w:.2}" height="{h:.2}" fill="{fill}"{stroke}/>"#
                    );
                }
                Prim::Line { pts, colour, width } => {
                    let d: Vec<String> = pts
                        .iter()
                        .map(|p| format!("{:.2},{:.2}", p[0], p[1]))
                        .collect();
                    let _ = writeln!(
                        s,
                        r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{width}" stroke-linejoin="round"/>"#,
                        d.join(" "),
                        rgb(*colour)
                    );
                }
                Prim::Polygon { pts, fill, stroke } => {
                    let d: Vec<String> = pts
                        .iter()
                        .map(|p| format!("{:.2},{:.2}", p[0], p[1]))
                        .collect();
                    let stroke = stroke.map_or(String::new(), |(c, w)| {
                        format!(r#" stroke="{}" stroke-width="{w}""#, rgb(c))
                    });
                    let _ = writeln!(
                        s,
                        r#"<polygon points="{}" fill="{}" fill-opacity="{}"{stroke}/>"#,
                        d.join(" "),
                        rgb(fill.0),
                        fill.1
                    );
                }
                Prim::Circle { c, r, fill } => {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="{r}" fill="{}"/>"#,
                        c[0],
                        c[1],
                        rgb(*fill)
                    );
                }
                Prim::Text {
                    at,
                    text,
                    size,
                    colour,
                    anchor,
                } => {
                    let a = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let _ = writeln!(
                        s,
                        r#"<text x="{:.2}" y="{:.2}" font-size="{size}" text-anchor="{a}" fill="{}">{}</text>"#,
                        at[0],
                        at[1],
                        rgb(*colour),
                        xml_escape(text)
                    );
                }
                Prim::Gray {
                    at,
                    size,
                    width,
                    height,
                    pixels,
                } => {
                    let img =
                        image::GrayImage::from_raw(*width as u32, *height as u32, pixels.clone())
                            .expect("pixel count matches");
                    let mut png = std::io::Cursor::new(Vec::new());
                    img.write_to(&mut png, image::ImageFormat::Png)
                        .expect("PNG encodes to memory");
                    use base64::Engine;
                    let b64 = base64::engine::general_purpose::STANDARD.encode(png.into_inner());
                    let _ = writeln!(
                        s,
                        r#"<image x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" preserveAspectRatio="none" style="image-rendering:pixelated" href="data:image/png;base64,{b64}"/>"#,
                        at[0], at[1], size[0], size[1]
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }

    pub fn to_png(&self) -> RgbaImage {
        let mut img = RgbaImage::from_pixel(
            self.width.ceil() as u32,
            self.height.ceil() as u32,
            Rgba([255, 255, 255, 255]),
        );
        for p in &self.prims {
            match p {
                Prim::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    if let Some((c, a)) = fill {
                        fill_rect(&mut img, *x, *y, *w, *h, *c, *a);
                    }
                    if let Some((c, width)) = stroke {
                        let pts =
                            vec![[*x, *y], [x + w, *y], [x + w, y + h], [*x, y + h], [*x, *y]];
                        stroke_polyline(&mut img, &pts, *c, *width);
                    }
                }
                Prim::Line { pts, colour, width } => {
                    stroke_polyline(&mut img, pts, *colour, *width)
                }
                Prim::Polygon { pts, fill, stroke } => {
                    fill_polygon(&mut img, pts, fill.0, fill.1);
                    if let Some((c, w)) = stroke {
                        let mut closed = pts.clone();
                        if let Some(first) = pts.first() {
                            closed.push(*first);
                        }
                        stroke_polyline(&mut img, &closed, *c, *w);
                    }
                }
                Prim::Circle { c, r, fill } => disc(&mut img, c[0], c[1], *r, *fill, 1.0),
                Prim::Text {
                    at,
                    text,
                    size,
                    colour,
                    anchor,
                } => draw_text(&mut img, *at, text, *size, *colour, *anchor),
                Prim::Gray {
                    at,
                    size,
                    width,
                    height,
                    pixels,
                } => {
                    let (x0, y0) = (at[0].round() as i64, at[1].round() as i64);
                    let (w, h) = (size[0].round() as i64, size[1].round() as i64);
                    for py in 0..h {
                        for px in 0..w {
                            let sx = ((px as f64 + 0.5) / w as f64 * *width as f64) as usize;
                            let sy = ((py as f64 + 0.5) / h as f64 * *height as f64) as usize;
                            let v = pixels[sy.min(height - 1) * width + sx.min(width - 1)];
                            put(&mut img, x0 + px, y0 + py, [v, v, v], 1.0);
                        }
                    }
                }
            }
        }
        img
    }

    /// Write `<stem>.svg` and `<stem>.png`.
    pub fn write(&self, stem: &Path) -> Result<()> {
        crate::files::write_atomic(&stem.with_extension("svg"), self.to_svg().as_bytes())?;
        let mut png = std::io::Cursor::new(Vec::new());
        self.to_png()
            .write_to(&mut png, image::ImageFormat::Png)
            .map_err(|e| Error::invalid(format!("encoding {}: {e}", stem.display())))?;
        crate::files::write_atomic(&stem.with_extension("png"), &png.into_inner())
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn put(img: &mut RgbaImage, x: i64, y: i64, c: Rgb, a: f64) {
    if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (v, &ck) in p.0.iter_mut().zip(&c) {
        *v = (*v as f64 * (1.0 - a) + ck as f64 * a).round() as u8;
    }
}

fn fill_rect(img: &mut RgbaImage, x: f64, y: f64, w: f64, h: f64, c: Rgb, a: f64) {
    let (x0, y0) = (x.round() as i64, y.round() as i64);
    let (x1, y1) = ((x + w).round() as i64, (y + h).round() as i64);
    for py in y0..y1 {
        for px in x0..x1 {
            put(img, px, py, c, a);
        }
    }
}

fn disc(img: &mut RgbaImage, cx: f64, cy: f64, r: f64, c: Rgb, a: f64) {
    let r = r.max(0.5);
    for py in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
        for px in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
            let d = ((px as f64 + 0.5 - cx).powi(2) + (py as f64 + 0.5 - cy).powi(2)).sqrt();
            if d <= r {
                put(img, px, py, c, a);
            }
        }
    }
}

fn stroke_polyline(img: &mut RgbaImage, pts: &[[f64; 2]], c: Rgb, width: f64) {
    let r = (width / 2.0).max(0.5);
    let mut mask = std::collections::HashSet::new();
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = (len * 2.0).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            for py in (y - r).floor() as i64..=(y + r).ceil() as i64 {
                for px in (x - r).floor() as i64..=(x + r).ceil() as i64 {
                    if ((px as f64 + 0.5 - x).powi(2) + (py as f64 + 0.5 - y).powi(2)).sqrt() <= r {
                        mask.insert((px, py));
                    }
                }
            }
        }
    }
    for (x, y) in mask {
        put(img, x, y, c, 1.0);
    }
}

/// Even-odd scanline fill.
fn fill_polygon(img: &mut RgbaImage, pts: &[[f64; 2]], c: Rgb, a: f64) {
    if pts.len() < 3 {
        return;
    }
    let y_min = pts
        .iter()
        .map(|p| p[1])
        .fold(f64::INFINITY, f64::min)
        .floor() as i64;
    let y_max = pts
        .iter()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil() as i64;
    for py in y_min..=y_max {
        let y = py as f64 + 0.5;
        let mut xs = vec![];
        for i in 0..pts.len() {
            let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
            if (p[1] > y) != (q[1] > y) {
                xs.push(p[0] + (y - p[1]) * (q[0] - p[0]) / (q[1] - p[1]));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks(2) {
            if let [x0, x1] = pair {
                for px in x0.round() as i64..x1.round() as i64 {
                    put(img, px, py, c, a);
                }
            }
        }
    }
}

/// 5 × 7 glyphs, one byte per row (bit 4 = leftmost column).
fn glyph(ch: char) -> [u8; 7] {
    match ch.to_ascii_uppercase() {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x11, 0x1F, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        ' ' => [0; 7],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        '-' | '−' => [0, 0, 0, 0x1F, 0, 0, 0],
        '+' => [0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0],
        '/' => [0, 0x01, 0x02, 0x04, 0x08, 0x10, 0],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '[' => [0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E],
        ']' => [0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        '=' => [0, 0, 0x1F, 0, 0x1F, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 0x1F],
        '<' => [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02],
        '>' => [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08],
        '|' => [0x04; 7],
        '\'' => [0x04, 0x04, 0x08, 0, 0, 0, 0],
        '±' => [0x04, 0x04, 0x1F, 0x04, 0x04, 0, 0x1F],
        '°' => [0x0C, 0x12, 0x12, 0x0C, 0, 0, 0],
        '×' => [0, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0],
        '²' => [0x0C, 0x02, 0x04, 0x08, 0x0E, 0, 0],
        'Θ' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x0E],
        '#' => [0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A],
        '&' => [0x0C, 0x12, 0x14, 0x08, 0x15, 0x12, 0x0D],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0, 0x04],
    }
}

/// Bitmap text: `size` is the cap height in pixels (rounded to a multiple of 7 rows).
fn draw_text(img: &mut RgbaImage, at: [f64; 2], text: &str, size: f64, c: Rgb, anchor: Anchor) {
    let scale = (size / 9.0).round().max(1.0) as i64;
    let advance = 6 * scale;
    let width = text.chars().count() as i64 * advance - scale;
    let x0 = match anchor {
        Anchor::Start => at[0].round() as i64,
        Anchor::Middle => at[0].round() as i64 - width / 2,
        Anchor::End => at[0].round() as i64 - width,
    };
    // `at` is the baseline, as in SVG.
    let y0 = at[1].round() as i64 - 7 * scale;
    for (k, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(
                                img,
                                x0 + k as i64 * advance + col * scale + dx,
                                y0 + row as i64 * scale + dy,
                                c,
                                1.0,
                            );
                        }
                    }
                }
            }
        }
    }
}

/// "Nice" tick step for a span.
fn tick_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

/// Plot area geometry shared by the charts.
struct Axes {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    x_max: f64,
    y_max: f64,
}

impl Axes {
    fn px(&self, x: f64, y: f64) -> [f64; 2] {
        [
            self.left + x / self.x_max * self.width,
            self.top + self.height - y / self.y_max * self.height,
        ]
    }
}

fn frame_axes(f: &mut Figure, a: &Axes, title: &str, x_label: &str, y_label: &str, x_ticks: bool) {
    f.text([f.width / 2.0, 24.0], title, 16.0, Anchor::Middle);
    let ys = tick_step(a.y_max, 5);
    let mut y = 0.0;
    while y <= a.y_max + 1e-9 {
        let p = a.px(0.0, y);
        f.line(vec![p, [a.left + a.width, p[1]]], [225, 225, 225], 1.0);
        f.text(
            [a.left - 6.0, p[1] + 4.0],
            fmt_tick(y, ys),
            11.0,
            Anchor::End,
        );
        y += ys;
    }
    if x_ticks {
        let xs = tick_step(a.x_max, 6);
        let mut x = 0.0;
        while x <= a.x_max + 1e-9 {
            let p = a.px(x, 0.0);
            f.line(vec![p, [p[0], p[1] + 4.0]], [0, 0, 0], 1.0);
            f.text([p[0], p[1] + 18.0], fmt_tick(x, xs), 11.0, Anchor::Middle);
            x += xs;
        }
    }
    f.rect(
        a.left,
        a.top,
        a.width,
        a.height,
        None,
        Some(([0, 0, 0], 1.0)),
    );
    f.text(
        [a.left + a.width / 2.0, a.top + a.height + 40.0],
        x_label,
        12.0,
        Anchor::Middle,
    );
    f.text([8.0, a.top - 10.0], y_label, 12.0, Anchor::Start);
}

fn legend(f: &mut Figure, x: f64, y: f64, names: &[String]) {
    for (k, n) in names.iter().enumerate() {
        let yy = y + 18.0 * k as f64;
        f.rect(
            x,
            yy - 10.0,
            14.0,
            10.0,
            Some((PALETTE[k % PALETTE.len()], 1.0)),
            None,
        );
        f.text([x + 20.0, yy], n.clone(), 12.0, Anchor::Start);
    }
}

/// Empirical CDF of `values` per series, x from 0 to `x_max` (values beyond are off the
/// right edge, so the curve ends below 1).
pub fn cdf(title: &str, x_label: &str, series: &[(String, Vec<f64>)], x_max: f64) -> Figure {
    let mut f = Figure::new(720.0, 440.0);
    let a = Axes {
        left: 60.0,
        top: 50.0,
        width: 480.0,
        height: 320.0,
        x_max: x_max.max(1e-9),
        y_max: 1.0,
    };
    frame_axes(&mut f, &a, title, x_label, "fraction of frames", true);
    for (k, (_, v)) in series.iter().enumerate() {
        let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        s.sort_by(f64::total_cmp);
        let n = v.len().max(1) as f64;
        let mut pts = vec![a.px(0.0, 0.0)];
        let within: Vec<f64> = s.iter().copied().filter(|x| *x <= x_max).collect();
        for (i, &x) in within.iter().enumerate() {
            pts.push(a.px(x, i as f64 / n));
            pts.push(a.px(x, (i + 1) as f64 / n));
        }
        let last = within.len() as f64 / n;
        pts.push(a.px(x_max, last));
        f.line(pts, PALETTE[k % PALETTE.len()], 2.0);
    }
    let names: Vec<String> = series.iter().map(|s| s.0.clone()).collect();
    legend(&mut f, 560.0, 70.0, &names);
    f
}

/// Mean ± std bars: one group per entry of `groups`, one bar per series in each group.
/// `values[s][g]` is `(mean, std)` of series `s` in group `g` (NaN: no bar).
pub fn grouped_bars(
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[String],
    values: &[Vec<(f64, f64)>],
) -> Figure {
    let width =
        (120.0 + groups.len() as f64 * (series.len() as f64 * 22.0 + 30.0)).max(560.0) + 140.0;
    let mut f = Figure::new(width, 440.0);
    let y_max = values
        .iter()
        .flatten()
        .filter(|(m, _)| m.is_finite())
        .map(|(m, s)| m + if s.is_finite() { *s } else { 0.0 })
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.05;
    let a = Axes {
        left: 60.0,
        top: 50.0,
        width: width - 220.0,
        height: 320.0,
        x_max: groups.len().max(1) as f64,
        y_max,
    };
    frame_axes(&mut f, &a, title, "", y_label, false);
    let group_w = a.width / groups.len().max(1) as f64;
    let bar_w = (group_w - 20.0) / series.len().max(1) as f64;
    for (g, name) in groups.iter().enumerate() {
        let x0 = a.left + g as f64 * group_w + 10.0;
        for (s, vals) in values.iter().enumerate() {
            let Some(&(m, sd)) = vals.get(g) else {
                continue;
            };
            if !m.is_finite() {
                continue;
            }
            let top = a.px(0.0, m)[1];
            let x = x0 + s as f64 * bar_w;
            f.rect(
                x + 1.0,
                top,
                bar_w - 2.0,
                a.top + a.height - top,
                Some((PALETTE[s % PALETTE.len()], 1.0)),
                None,
            );
            if sd.is_finite() && sd > 0.0 {
                let cx = x + bar_w / 2.0;
                let (y0, y1) = (a.px(0.0, (m - sd).max(0.0))[1], a.px(0.0, m + sd)[1]);
                f.line(vec![[cx, y0], [cx, y1]], [0, 0, 0], 1.0);
                f.line(vec![[cx - 3.0, y1], [cx + 3.0, y1]], [0, 0, 0], 1.0);
            }
        }
        f.text(
            [x0 + (group_w - 20.0) / 2.0, a.top + a.height + 18.0],
            name.clone(),
            11.0,
            Anchor::Middle,
        );
    }
    legend(&mut f, width - 140.0, 70.0, series);
    f
}

/// The occupancy grid (free white, occupied black, unknown gray) with footprints (filled,
/// labeled) and a trajectory.
pub fn map_figure(
    title: &str,
    grid: &OccupancyGrid,
    footprints: &FootprintMap,
    trajectory: &[[f64; 2]],
    label_footprints: bool,
) -> Figure {
    let ext = grid.extent();
    let scale = (640.0 / ext.width()).min(520.0 / ext.height());
    let (w, h) = (ext.width() * scale, ext.height() * scale);
    let fig_w = (w + 40.0).max(title.chars().count() as f64 * 12.0 + 40.0);
    let mut f = Figure::new(fig_w, h + 70.0);
    f.text([f.width / 2.0, 24.0], title, 16.0, Anchor::Middle);
    let (x0, y0) = ((fig_w - w) / 2.0, 45.0);
    let to_px = |p: [f64; 2]| {
        [
            x0 + (p[0] - ext.min[0]) * scale,
            y0 + (ext.max[1] - p[1]) * scale,
        ]
    };
    let mut pixels = Vec::with_capacity(grid.width * grid.height);
    for row in (0..grid.height).rev() {
        for col in 0..grid.width {
            let v = grid.cells[grid.index(col, row)];
            pixels.push(if OccupancyGrid::is_occupied_value(v) {
                40
            } else if OccupancyGrid::is_free_value(v) {
                255
            } else {
                205
            });
        }
    }
    f.prims.push(Prim::Gray {
        at: [x0, y0],
        size: [w, h],
        width: grid.width,
        height: grid.height,
        pixels,
    });
    let labels = footprints.labels();
    for fp in &footprints.footprints {
        let k = labels.binary_search(&fp.label).unwrap_or(0);
        let colour = PALETTE[k % PALETTE.len()];
        for poly in &fp.polygons {
            let pts: Vec<[f64; 2]> = poly.exterior.iter().map(|p| to_px(*p)).collect();
            f.polygon(pts, (colour, 0.45), Some((colour, 1.0)));
        }
        if label_footprints {
            let bb = fp.aabb();
            let c = to_px([(bb.min[0] + bb.max[0]) / 2.0, (bb.min[1] + bb.max[1]) / 2.0]);
            f.text([c[0], c[1] + 4.0], fp.label.clone(), 9.0, Anchor::Middle);
        }
    }
    if trajectory.len() > 1 {
        f.line(
            trajectory.iter().map(|p| to_px(*p)).collect(),
            [214, 39, 40],
            1.5,
        );
    }
    f.text(
        [x0, h + y0 + 18.0],
        format!(
            "{:.1} m × {:.1} m, {} cm cells",
            ext.width(),
            ext.height(),
            (grid.resolution_m * 100.0).round()
        ),
        11.0,
        Anchor::Start,
    );
    f
}

/// A dataset's overview: its map, footprints (labelled for simulated worlds) and the
/// trajectory of its frames' ground truth.
pub fn dataset_overview(ds: &crate::dataset::format::Dataset) -> crate::Result<Figure> {
    use crate::dataset::format::Source;
    let map = crate::map::MapDir::load(&ds.require_map()?)?;
    let grid = map.occupancy.as_ref().ok_or_else(|| {
        crate::Error::invalid(format!(
            "{}: the dataset's map has no occupancy grid",
            ds.dir.display()
        ))
    })?;
    let path: Vec<[f64; 2]> = ds
        .frames
        .iter()
        .filter_map(|f| f.ground_truth.map(|g| [g.x, g.y]))
        .collect();
    let (title, labelled) = match &ds.info.source {
        Source::Sim { env, .. } => (
            format!("{} ({env}): map, footprints, trajectory", env.title()),
            true,
        ),
        Source::Carmen { .. } => (
            format!("{}: map by mapping with known poses, trajectory", ds.name()),
            false,
        ),
        Source::Rosbag { .. } => (
            format!("{}: map, footprints, ground-truth trajectory", ds.name()),
            true,
        ),
    };
    Ok(map_figure(&title, grid, &map.footprints, &path, labelled))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_and_png_agree_on_size() {
        let f = cdf(
            "t",
            "x",
            &[("a".into(), vec![0.1, 0.5, 2.0]), ("b".into(), vec![1.0])],
            1.0,
        );
        let svg = f.to_svg();
        assert!(svg.starts_with("<svg") && svg.contains("polyline"));
        let png = f.to_png();
        assert_eq!((png.width(), png.height()), (720, 440));
        // The legend's first swatch is the first palette colour.
        assert_eq!(&png.get_pixel(565, 65).0[..3], &PALETTE[0]);
    }

    #[test]
    fn ticks_are_round() {
        assert_eq!(tick_step(10.0, 5), 2.0);
        assert_eq!(tick_step(0.9, 5), 0.2);
        assert_eq!(fmt_tick(0.4, 0.2), "0.4");
    }
}
