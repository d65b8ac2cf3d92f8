//! Sign plates: bright, unsaturated regions with dark strokes inside (the signs of
//! `vlgloc_sim::sim::render`, or printed labels). Each plate's top and bottom edges are
//! fitted with lines; since a vertical plate's columns stay vertical in a pinhole image,
//! resampling every column between the two lines to a fixed height removes the keystone,
//! and a horizontal resampling from the edges' convergence (assuming the rig's 87° field of
//! view) undoes most of the foreshortening. The rectified plates are stacked into one image
//! (`mosaic`).

use crate::vlm::ocr_words::Band;
use image::{GrayImage, Luma, RgbImage};
use std::collections::BTreeMap;

fn luma(p: &image::Rgb<u8>) -> f32 {
    0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32
}

/// Bright and unsaturated: a sign plate's background.
fn is_plate(p: &image::Rgb<u8>) -> bool {
    let (mx, mn) = (p.0.iter().max().unwrap(), p.0.iter().min().unwrap());
    luma(p) >= 226.0 && (*mx as i32 - *mn as i32) <= 32
}

/// Height of a rectified plate, pixels.
const PLATE_PX: f64 = 80.0;

/// Assumed horizontal field of view for the foreshortening correction.
const ASSUMED_HFOV_DEG: f64 = 87.0;

/// A rectified plate, grey.
pub struct Plate {
    pub image: GrayImage,
    /// Bounding box in the source image: x0, y0, x1, y1.
    pub bbox: [u32; 4],
    /// For each column of `image`, the source image column it was sampled at.
    pub source_x: Vec<f32>,
}

/// Least-squares line y = a + b·x through points, refitted once without outliers.
fn fit_line(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    let fit = |p: &[(f64, f64)]| -> Option<(f64, f64)> {
        let n = p.len() as f64;
        if p.len() < 2 {
            return None;
        }
        let (sx, sy) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + q.0, a.1 + q.1));
        let (mx, my) = (sx / n, sy / n);
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for q in p {
            sxx += (q.0 - mx) * (q.0 - mx);
            sxy += (q.0 - mx) * (q.1 - my);
        }
        if sxx <= 0.0 {
            return Some((my, 0.0));
        }
        let b = sxy / sxx;
        Some((my - b * mx, b))
    };
    let (a, b) = fit(pts)?;
    let kept: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|q| (q.1 - (a + b * q.0)).abs() <= 2.0)
        .collect();
    if kept.len() >= pts.len() / 2 {
        fit(&kept)
    } else {
        Some((a, b))
    }
}

/// Find and rectify the sign plates of an image.
pub fn find_plates(rgb: &RgbImage) -> Vec<Plate> {
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let mask: Vec<bool> = rgb.pixels().map(is_plate).collect();
    let mut label = vec![u32::MAX; w * h];
    let mut plates = vec![];
    let mut stack = vec![];
    let mut next = 0u32;
    for start in 0..w * h {
        if !mask[start] || label[start] != u32::MAX {
            continue;
        }
        // Flood fill (4-connected), tracking each column's top and bottom.
        let id = next;
        next += 1;
        label[start] = id;
        stack.push(start);
        let mut area = 0usize;
        let mut cols: BTreeMap<usize, (usize, usize)> = Default::default();
        while let Some(i) = stack.pop() {
            area += 1;
            let (x, y) = (i % w, i / w);
            let e = cols.entry(x).or_insert((y, y));
            e.0 = e.0.min(y);
            e.1 = e.1.max(y);
            let mut visit = |j: usize| {
                if mask[j] && label[j] == u32::MAX {
                    label[j] = id;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        if area < 120 || cols.len() < 12 {
            continue;
        }
        if let Some(p) = plate(rgb, &cols, h) {
            plates.push(p);
        }
    }
    // Reading order: top to bottom, then left to right.
    plates.sort_by_key(|p| (p.bbox[1] / 40, p.bbox[0]));
    plates
}

/// The plate of a bright region, given by each of its columns' top and bottom row (in an
/// image `h` rows high), rectified; `None` when the region is no plate.
fn plate(rgb: &RgbImage, cols: &BTreeMap<usize, (usize, usize)>, h: usize) -> Option<Plate> {
    let (x0, x1) = (*cols.keys().next().unwrap(), *cols.keys().last().unwrap());
    let y0 = cols.values().map(|c| c.0).min().unwrap();
    let y1 = cols.values().map(|c| c.1).max().unwrap();
    // Plates are wider than tall, and not the whole sky.
    if y1 - y0 < 6 || (y1 - y0) as f64 > 0.6 * h as f64 {
        return None;
    }
    // Trim the anti-aliased ends before fitting the edges.
    let inner: Vec<(usize, (usize, usize))> = cols
        .iter()
        .map(|(&x, &c)| (x, c))
        .filter(|(x, _)| *x > x0 + 1 && *x + 1 < x1)
        .collect();
    // Edges cut by the image border say nothing about the plate's edge lines.
    let tops: Vec<(f64, f64)> = inner
        .iter()
        .filter(|(_, c)| c.0 > 0)
        .map(|(x, c)| (*x as f64, c.0 as f64))
        .collect();
    let bots: Vec<(f64, f64)> = inner
        .iter()
        .filter(|(_, c)| c.1 + 1 < h)
        .map(|(x, c)| (*x as f64, c.1 as f64 + 1.0))
        .collect();
    if tops.len() < 8 || bots.len() < 8 {
        return None;
    }
    let (Some(top), Some(bot)) = (fit_line(&tops), fit_line(&bots)) else {
        return None;
    };
    // Ink: dark pixels inside the plate.
    let mut ink = 0usize;
    let mut inside = 0usize;
    for (x, c) in &inner {
        for y in c.0..=c.1 {
            inside += 1;
            if luma(rgb.get_pixel(*x as u32, y as u32)) < 140.0 {
                ink += 1;
            }
        }
    }
    if inside == 0 || (ink as f64) < 0.03 * inside as f64 {
        return None;
    }
    let (img, source_x) = rectify(rgb, x0 as f64 + 1.0, x1 as f64 - 1.0, top, bot)?;
    Some(Plate {
        image: img,
        bbox: [x0 as u32, y0 as u32, x1 as u32, y1 as u32],
        source_x,
    })
}

/// Resample the plate between columns x0..x1 and the edge lines to PLATE_PX rows, with the
/// horizontal scale that makes its letters keep their proportions; with, for each output
/// column, the source column it was sampled at.
fn rectify(
    rgb: &RgbImage,
    x0: f64,
    x1: f64,
    top: (f64, f64),
    bot: (f64, f64),
) -> Option<(GrayImage, Vec<f32>)> {
    if x1 <= x0 {
        return None;
    }
    let (w, h) = (rgb.width() as f64, rgb.height() as f64);
    let height_at = |x: f64| (bot.0 + bot.1 * x) - (top.0 + top.1 * x);
    let xm = (x0 + x1) / 2.0;
    let hm = height_at(xm);
    if hm < 4.0 {
        return None;
    }
    // Foreshortening from the edges' convergence. With h(x) the plate's height in column x
    // (affine in x) and g = dh/dx, the plate runs along (h − g·x, −g·f) in camera (lateral,
    // depth) coordinates, x measured from the image centre; a metre along it spans
    // ∝ 1/h(x)² columns, and the scale is |v| / h(x)² output columns per source column.
    let f = (w / 2.0) / (ASSUMED_HFOV_DEG.to_radians() / 2.0).tan();
    let g = bot.1 - top.1;
    let xc = xm - w / 2.0;
    let v_norm = ((hm - g * xc).powi(2) + (g * f).powi(2)).sqrt();
    let advance = |x: f64| {
        let hx = height_at(x).max(1.0);
        let corr = (v_norm / hx).clamp(0.5, 6.0);
        PLATE_PX / hx * corr
    };
    // Cumulative output position U(x) at source column boundaries.
    let n = (x1 - x0).ceil() as usize + 1;
    let mut u = Vec::with_capacity(n + 1);
    u.push(0.0);
    for k in 0..n {
        let x = x0 + k as f64 + 0.5;
        let last = *u.last().unwrap();
        u.push(last + advance(x));
    }
    let out_w = (*u.last().unwrap()).ceil() as usize;
    if !(4..=6000).contains(&out_w) {
        return None;
    }
    let out_h = PLATE_PX as usize;
    let mut img = GrayImage::from_pixel(out_w as u32, out_h as u32, Luma([255]));
    let sample = |x: f64, y: f64| -> f32 {
        let x = x.clamp(0.0, w - 1.0);
        let y = y.clamp(0.0, h - 1.0);
        let (xi, yi) = (x.floor() as u32, y.floor() as u32);
        let (xj, yj) = ((xi + 1).min(w as u32 - 1), (yi + 1).min(h as u32 - 1));
        let (fx, fy) = ((x - xi as f64) as f32, (y - yi as f64) as f32);
        let l = |a: u32, b: u32| luma(rgb.get_pixel(a, b));
        let t = l(xi, yi) * (1.0 - fx) + l(xj, yi) * fx;
        let b = l(xi, yj) * (1.0 - fx) + l(xj, yj) * fx;
        t * (1.0 - fy) + b * fy
    };
    let mut k = 0usize;
    let mut source_x = Vec::with_capacity(out_w);
    for j in 0..out_w {
        let uj = j as f64 + 0.5;
        while k + 1 < u.len() - 1 && u[k + 1] < uj {
            k += 1;
        }
        let span = (u[k + 1] - u[k]).max(1e-9);
        let x = x0 + k as f64 + (uj - u[k]) / span;
        source_x.push(x as f32);
        let (t, b) = (top.0 + top.1 * x, bot.0 + bot.1 * x);
        for i in 0..out_h {
            let v = (i as f64 + 0.5) / out_h as f64;
            let y = t + v * (b - t) - 0.5;
            let val = sample(x - 0.5, y);
            img.put_pixel(
                j as u32,
                i as u32,
                Luma([val.round().clamp(0.0, 255.0) as u8]),
            );
        }
    }
    Some((img, source_x))
}

/// Stack the plates into one white image, one per band; with where each band's columns
/// came from in the source image.
pub(super) fn mosaic(plates: &[Plate]) -> (GrayImage, Vec<Band>) {
    const PAD: u32 = 24;
    let w = plates.iter().map(|p| p.image.width()).max().unwrap_or(1) + 2 * PAD;
    let h = plates.iter().map(|p| p.image.height() + PAD).sum::<u32>() + PAD;
    let mut out = GrayImage::from_pixel(w, h, Luma([255]));
    let mut bands = Vec::with_capacity(plates.len());
    let mut y = PAD;
    for p in plates {
        image::imageops::overlay(&mut out, &p.image, PAD as i64, y as i64);
        // A word's box may reach into the padding around its plate.
        bands.push(Band {
            top: y.saturating_sub(PAD / 2),
            height: p.image.height() + PAD,
            left: PAD,
            source_x: p.source_x.clone(),
        });
        y += p.image.height() + PAD;
    }
    (out, bands)
}
