//! How each footprint is drawn: its height and cabinet base by what its label names, the rows
//! of its sign plates, and its colour (a world palette in sorted label order, a stable hash
//! of the label, or a `color` property).

use vlgloc_core::map::{Footprint, FootprintMap};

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

/// The style of every footprint of a map, by footprint index. Distinct labels get hues a
/// golden angle apart (in sorted label order), so the labels of one map are easy to tell
/// apart; a `color` property "#rrggbb" overrides.
pub(super) fn map_styles(footprints: &FootprintMap) -> Vec<ObjectStyle> {
    let labels = footprints.labels();
    footprints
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
            style
        })
        .collect()
}

/// [`default_style`], with the footprint's `height_m` / `base_m` properties when it has them.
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

#[cfg(test)]
mod tests {
    use super::*;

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
