//! Sign plates: a label's text laid out on one or two lines, rasterised once per layout in
//! the embedded font (with mip levels for distant plates), and the plates placed along each
//! object face.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use std::collections::HashMap;
use vlgloc_core::error::{Error, Result};

/// DejaVu Sans Bold, printable ASCII only (Bitstream Vera license, `assets/fonts/`).
pub const SIGN_FONT_TTF: &[u8] =
    include_bytes!("../../../../../assets/fonts/DejaVuSans-Bold-ASCII.ttf");

/// One sign plate on a face: along-face range [u0, u1] (metres from the segment start, which
/// is the viewer's left), heights [z0, z1], and which bitmap.
#[derive(Clone, Debug)]
pub(super) struct Plate {
    pub(super) u: [f64; 2],
    pub(super) z: [f64; 2],
    pub(super) sign: usize,
}

/// A sign's text rasterised once: coverage in [0, 1] with padding, and its mip levels.
pub(super) struct SignBitmap {
    /// levels[0] is full resolution; each next level halves both sides.
    levels: Vec<Mask>,
    /// Width / height of the plate.
    aspect: f64,
}

impl SignBitmap {
    /// Ink coverage at plate coordinates (`su` from the left, `sv` from the top, both in
    /// [0, 1]) of a plate `plate_px` screen pixels high: sampled from the mip level with about
    /// one texel per screen pixel vertically.
    pub(super) fn coverage(&self, su: f64, sv: f64, plate_px: f64) -> f32 {
        let texels = self.levels[0].h as f64 / plate_px.max(1e-6);
        let level = (texels.log2().floor().max(0.0) as usize).min(self.levels.len() - 1);
        self.levels[level].sample(su, sv)
    }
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

/// The signs of a world as its faces are built: each distinct layout rasterised once, in
/// the order the faces first need them.
pub(super) struct Signs {
    font: FontRef<'static>,
    bitmaps: Vec<SignBitmap>,
    index: HashMap<Vec<String>, usize>,
}

impl Signs {
    pub(super) fn new() -> Result<Signs> {
        let font = FontRef::try_from_slice(SIGN_FONT_TTF)
            .map_err(|e| Error::invalid(format!("embedded sign font: {e}")))?;
        Ok(Signs {
            font,
            bitmaps: vec![],
            index: HashMap::new(),
        })
    }

    /// The plates of a face `len` metres long of an object labeled `label` whose rows of
    /// plates are `sign_rows_m`.
    pub(super) fn plates(&mut self, label: &str, sign_rows_m: &[[f64; 2]], len: f64) -> Vec<Plate> {
        let row_h = sign_rows_m
            .iter()
            .map(|r| r[1] - r[0])
            .fold(f64::INFINITY, f64::min);
        match self.best_layout(label, row_h, len) {
            Some((sign, plate_h)) => {
                let plate_w = plate_h * self.bitmaps[sign].aspect;
                place_plates(sign_rows_m, len, sign, plate_w, plate_h)
            }
            None => vec![],
        }
    }

    /// The layout of `label` with the largest letters that fits a row `row_h` high and a face
    /// `len` long: its sign and the plate height.
    fn best_layout(&mut self, label: &str, row_h: f64, len: f64) -> Option<(usize, f64)> {
        let mut best: Option<(f64, usize, f64)> = None; // (letter size, sign, plate h)
        for lines in sign_layouts(label) {
            if lines.iter().all(|l| l.is_empty()) {
                continue;
            }
            let n_lines = lines.len() as f64;
            let idx = *self.index.entry(lines.clone()).or_insert_with(|| {
                self.bitmaps.push(rasterize_sign(&self.font, &lines));
                self.bitmaps.len() - 1
            });
            let aspect = self.bitmaps[idx].aspect;
            let plate_h = row_h.min(0.94 * len / aspect);
            let letter = plate_h / n_lines;
            if best.is_none_or(|(l, _, _)| letter > l * 1.05) {
                best = Some((letter, idx, plate_h));
            }
        }
        best.map(|(_, idx, plate_h)| (idx, plate_h))
    }

    /// The rasterised signs, indexed by [`Plate::sign`].
    pub(super) fn into_bitmaps(self) -> Vec<SignBitmap> {
        self.bitmaps
    }
}

/// Copies of sign `sign` (plates `plate_w` × `plate_h`) spread evenly along a face `len`
/// long, in every row of `sign_rows_m`.
fn place_plates(
    sign_rows_m: &[[f64; 2]],
    len: f64,
    sign: usize,
    plate_w: f64,
    plate_h: f64,
) -> Vec<Plate> {
    let gap = (0.35 * plate_w).max(0.25);
    let copies = (((len + gap) / (plate_w + gap)).floor() as usize).max(1);
    let centres: Vec<f64> = (0..copies)
        .map(|k| len * (k as f64 + 0.5) / copies as f64)
        .collect();
    let mut plates = vec![];
    for (r, row) in sign_rows_m.iter().enumerate() {
        let zc = (row[0] + row[1]) / 2.0;
        // Odd rows are staggered half a pitch, so that a view cut by the image edge or an
        // occluder still shows one whole sign.
        let row_centres: Vec<f64> = if r % 2 == 1 && copies >= 2 {
            centres.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect()
        } else {
            centres.clone()
        };
        for c in row_centres {
            plates.push(Plate {
                u: [c - plate_w / 2.0, c + plate_w / 2.0],
                z: [zc - plate_h / 2.0, zc + plate_h / 2.0],
                sign,
            });
        }
    }
    plates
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
}
