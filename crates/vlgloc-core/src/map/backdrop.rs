//! A floor-plan backdrop: an image (PNG or JPEG) that the editor shows under the footprints
//! to trace them, stored in the map directory beside — never inside — the GeoJSON:
//! `backdrop.png` or `backdrop.jpg` and `backdrop.json` (its size, the point pairs it was
//! aligned by, the fitted image → map transform and the display opacity).
//!
//! Alignment: pairs of (image pixel, map point). Two pairs fit a similarity (rotation,
//! uniform scale, translation, and the flip from the image's y-down rows to the map's
//! y-up metres); three or more fit a general affine transform by least squares (a plan
//! scanned slightly skewed, or with different x and y scales). Without pairs the image is
//! fitted into the occupancy grid's extent.

use crate::error::{Error, Result};
use crate::files::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const BACKDROP_JSON: &str = "backdrop.json";
/// The image's file name by format; a map has at most one.
pub const BACKDROP_IMAGES: [(&str, &str); 2] = [
    ("backdrop.png", "image/png"),
    ("backdrop.jpg", "image/jpeg"),
];

/// Map point = [a b c; d e f] · (u, v, 1) for an image pixel (u, v): u right, v down, in
/// pixels from the image's top-left corner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Affine(pub [f64; 6]);

impl Affine {
    pub fn apply(&self, [u, v]: [f64; 2]) -> [f64; 2] {
        let [a, b, c, d, e, f] = self.0;
        [a * u + b * v + c, d * u + e * v + f]
    }

    /// Image pixels per map metre are finite and the transform is invertible.
    fn check(self) -> Result<Affine> {
        let [a, b, _, d, e, _] = self.0;
        let det = a * e - b * d;
        if self.0.iter().all(|x| x.is_finite()) && det.abs() > 1e-18 {
            Ok(self)
        } else {
            Err(Error::invalid(
                "backdrop alignment: the point pairs do not define a usable transform (points too close together or on one line)",
            ))
        }
    }
}

/// One alignment pair: a pixel of the image and the map point (metres) it shows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointPair {
    pub image: [f64; 2],
    pub map: [f64; 2],
}

/// `backdrop.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Backdrop {
    /// File name of the image in the map directory.
    pub image: String,
    pub width: u32,
    pub height: u32,
    /// The pairs `transform` was fitted to (empty: fitted into the grid's extent).
    #[serde(default)]
    pub pairs: Vec<PointPair>,
    pub transform: Affine,
    /// 0 (invisible) … 1 (opaque), as the editor shows it.
    #[serde(default = "default_opacity")]
    pub opacity: f64,
}

fn default_opacity() -> f64 {
    0.5
}

/// Fit the image → map transform to 2 pairs (similarity) or 3 and more (affine, least
/// squares). Errors name what is wrong with the pairs.
pub fn fit(pairs: &[PointPair]) -> Result<Affine> {
    if pairs.len() < 2 {
        return Err(Error::invalid(format!(
            "backdrop alignment needs 2 or 3 point pairs, got {}",
            pairs.len()
        )));
    }
    if pairs.len() > 16 {
        return Err(Error::invalid("backdrop alignment: at most 16 point pairs"));
    }
    for p in pairs {
        if !p.image.iter().chain(&p.map).all(|x| x.is_finite()) {
            return Err(Error::invalid(
                "backdrop alignment: coordinates must be numbers",
            ));
        }
    }
    if pairs.len() == 2 {
        return similarity(pairs[0], pairs[1]);
    }
    affine_least_squares(pairs)
}

/// The similarity taking image (u, −v) to map (x, y): z ↦ α·z + β in complex numbers.
fn similarity(p: PointPair, q: PointPair) -> Result<Affine> {
    let (z0, z1) = ([p.image[0], -p.image[1]], [q.image[0], -q.image[1]]);
    let dz = [z1[0] - z0[0], z1[1] - z0[1]];
    let dw = [q.map[0] - p.map[0], q.map[1] - p.map[1]];
    let n = dz[0] * dz[0] + dz[1] * dz[1];
    if n < 1e-12 || dw[0].hypot(dw[1]) < 1e-12 {
        return Err(Error::invalid(
            "backdrop alignment: the two points of a pair set must be apart, on the image and on the map",
        ));
    }
    // α = dw / dz
    let ar = (dw[0] * dz[0] + dw[1] * dz[1]) / n;
    let ai = (dw[1] * dz[0] - dw[0] * dz[1]) / n;
    // β = w0 − α·z0
    let br = p.map[0] - (ar * z0[0] - ai * z0[1]);
    let bi = p.map[1] - (ar * z0[1] + ai * z0[0]);
    // x = ar·u − ai·(−v) + br = ar·u + ai·v + br;  y = ai·u + ar·(−v) + bi.
    Affine([ar, ai, br, ai, -ar, bi]).check()
}

/// Least squares for x = a u + b v + c and y = d u + e v + f (normal equations, 3 × 3).
fn affine_least_squares(pairs: &[PointPair]) -> Result<Affine> {
    let mut m = [[0.0f64; 3]; 3];
    let mut rx = [0.0f64; 3];
    let mut ry = [0.0f64; 3];
    // Centre the image points for conditioning.
    let n = pairs.len() as f64;
    let cu = pairs.iter().map(|p| p.image[0]).sum::<f64>() / n;
    let cv = pairs.iter().map(|p| p.image[1]).sum::<f64>() / n;
    for p in pairs {
        let row = [p.image[0] - cu, p.image[1] - cv, 1.0];
        for ((mi, ri), (rxi, ryi)) in m.iter_mut().zip(row).zip(rx.iter_mut().zip(ry.iter_mut())) {
            for (mij, rj) in mi.iter_mut().zip(row) {
                *mij += ri * rj;
            }
            *rxi += ri * p.map[0];
            *ryi += ri * p.map[1];
        }
    }
    let inv = invert3(m).ok_or_else(|| {
        Error::invalid(
            "backdrop alignment: the image points lie on one line; pick three points that span the plan",
        )
    })?;
    let solve = |r: [f64; 3]| -> [f64; 3] {
        [0, 1, 2].map(|i| inv[i][0] * r[0] + inv[i][1] * r[1] + inv[i][2] * r[2])
    };
    let [a, b, c0] = solve(rx);
    let [d, e, f0] = solve(ry);
    // Undo the centring: x = a (u − cu) + b (v − cv) + c0.
    Affine([a, b, c0 - a * cu - b * cv, d, e, f0 - d * cu - e * cv]).check()
}

/// The inverse of the normal equations' matrix, `None` when it is (numerically) singular:
/// the control points are collinear.
fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let a = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let scale = a.amax().max(1.0);
    if a.determinant().abs() <= 1e-12 * scale.powi(3) {
        return None;
    }
    let inv = a.try_inverse()?;
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| inv[(i, j)])
    }))
}

/// The transform that fits a `width` × `height` image into `extent` = [minx, miny, maxx,
/// maxy] (centred, aspect kept): the starting point before alignment.
pub fn fit_into(width: u32, height: u32, extent: [f64; 4]) -> Affine {
    let (w, h) = (width.max(1) as f64, height.max(1) as f64);
    let s = ((extent[2] - extent[0]) / w).min((extent[3] - extent[1]) / h);
    let s = if s.is_finite() && s > 0.0 { s } else { 0.01 };
    let cx = (extent[0] + extent[2]) / 2.0;
    let cy = (extent[1] + extent[3]) / 2.0;
    Affine([s, 0.0, cx - s * w / 2.0, 0.0, -s, cy + s * h / 2.0])
}

/// Check an uploaded image (PNG or JPEG, within `max_pixels`): its file name and size.
pub fn inspect_image(bytes: &[u8], max_pixels: usize) -> Result<(&'static str, u32, u32)> {
    let format = image::guess_format(bytes)
        .map_err(|_| Error::invalid("backdrop: not a PNG or JPEG image"))?;
    let name = match format {
        image::ImageFormat::Png => BACKDROP_IMAGES[0].0,
        image::ImageFormat::Jpeg => BACKDROP_IMAGES[1].0,
        other => {
            return Err(Error::invalid(format!(
                "backdrop: {other:?} images are not supported; use PNG or JPEG (a PDF page: export it as PNG first)"
            )));
        }
    };
    let reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| Error::invalid(format!("backdrop: the image cannot be read: {e}")))?;
    if (w as usize).saturating_mul(h as usize) > max_pixels {
        return Err(Error::invalid(format!(
            "backdrop: {w} × {h} pixels is more than {max_pixels} (--max-grid-cells); scale the plan down"
        )));
    }
    // Decode once: a truncated or corrupt file is refused now, not in every browser later.
    image::load_from_memory_with_format(bytes, format)
        .map_err(|e| Error::invalid(format!("backdrop: the image cannot be decoded: {e}")))?;
    Ok((name, w, h))
}

/// The backdrop of a map directory, if it has one.
pub fn load(dir: &Path) -> Result<Option<Backdrop>> {
    let path = dir.join(BACKDROP_JSON);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let b: Backdrop = serde_json::from_str(&text)
        .map_err(|e| Error::format(path.display().to_string(), e.to_string()))?;
    if !BACKDROP_IMAGES.iter().any(|(n, _)| *n == b.image) {
        return Err(Error::format(
            path.display().to_string(),
            format!("image {:?} is not a backdrop file name", b.image),
        ));
    }
    Ok(Some(b))
}

/// The image file of a backdrop and its media type.
pub fn image_path(dir: &Path, b: &Backdrop) -> (PathBuf, &'static str) {
    let media = BACKDROP_IMAGES
        .iter()
        .find(|(n, _)| *n == b.image)
        .map_or("application/octet-stream", |(_, m)| m);
    (dir.join(&b.image), media)
}

/// Store a new image (replacing any other) with `transform` and no pairs yet.
pub fn store_image(
    dir: &Path,
    bytes: &[u8],
    max_pixels: usize,
    extent: [f64; 4],
) -> Result<Backdrop> {
    let (name, width, height) = inspect_image(bytes, max_pixels)?;
    write_atomic(&dir.join(name), bytes)?;
    for (other, _) in BACKDROP_IMAGES {
        if other != name {
            let p = dir.join(other);
            if p.exists() {
                std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            }
        }
    }
    let b = Backdrop {
        image: name.to_string(),
        width,
        height,
        pairs: vec![],
        transform: fit_into(width, height, extent),
        opacity: default_opacity(),
    };
    save(dir, &b)?;
    Ok(b)
}

/// Align the stored backdrop by `pairs` (and set its opacity).
pub fn align(dir: &Path, pairs: Vec<PointPair>, opacity: Option<f64>) -> Result<Backdrop> {
    let mut b = load(dir)?.ok_or_else(|| Error::invalid("this map has no backdrop to align"))?;
    b.transform = fit(&pairs)?;
    b.pairs = pairs;
    if let Some(o) = opacity {
        if !(0.0..=1.0).contains(&o) {
            return Err(Error::invalid("backdrop opacity must be between 0 and 1"));
        }
        b.opacity = o;
    }
    save(dir, &b)?;
    Ok(b)
}

/// Remove the backdrop (image and settings); false when there was none.
pub fn remove(dir: &Path) -> Result<bool> {
    let mut removed = false;
    for name in std::iter::once(BACKDROP_JSON).chain(BACKDROP_IMAGES.iter().map(|(n, _)| *n)) {
        let p = dir.join(name);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            removed = true;
        }
    }
    Ok(removed)
}

fn save(dir: &Path, b: &Backdrop) -> Result<()> {
    let text = serde_json::to_string_pretty(b).expect("a backdrop serialises") + "\n";
    write_atomic(&dir.join(BACKDROP_JSON), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(image: [f64; 2], map: [f64; 2]) -> PointPair {
        PointPair { image, map }
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
    }

    #[test]
    fn two_pairs_fit_a_similarity_with_the_row_flip() {
        // 100 px per metre, image top-left at map (1, 8), rotated by 0.
        let t = fit(&[pair([0.0, 0.0], [1.0, 8.0]), pair([200.0, 0.0], [3.0, 8.0])]).unwrap();
        assert!(
            close(t.apply([100.0, 100.0]), [2.0, 7.0]),
            "{:?}",
            t.apply([100.0, 100.0])
        );
        // Rotated by 90°: the image's +u runs along the map's +y.
        let t = fit(&[pair([0.0, 0.0], [0.0, 0.0]), pair([10.0, 0.0], [0.0, 1.0])]).unwrap();
        assert!(
            close(t.apply([0.0, 10.0]), [1.0, 0.0]),
            "{:?}",
            t.apply([0.0, 10.0])
        );
    }

    #[test]
    fn three_pairs_fit_an_affine_exactly() {
        let truth = Affine([0.02, 0.003, 1.5, -0.001, -0.025, 9.0]);
        let pts = [[10.0, 20.0], [400.0, 30.0], [50.0, 300.0]];
        let pairs: Vec<PointPair> = pts.iter().map(|&p| pair(p, truth.apply(p))).collect();
        let t = fit(&pairs).unwrap();
        for p in [[0.0, 0.0], [640.0, 480.0], [123.0, 456.0]] {
            assert!(close(t.apply(p), truth.apply(p)), "{p:?}");
        }
    }

    #[test]
    fn degenerate_pairs_are_refused_with_a_reason() {
        let same = fit(&[pair([5.0, 5.0], [1.0, 1.0]), pair([5.0, 5.0], [2.0, 2.0])]);
        assert!(same.unwrap_err().to_string().contains("apart"));
        let line = fit(&[
            pair([0.0, 0.0], [0.0, 0.0]),
            pair([1.0, 1.0], [1.0, 0.0]),
            pair([2.0, 2.0], [2.0, 1.0]),
        ]);
        assert!(line.unwrap_err().to_string().contains("one line"));
        assert!(
            fit(&[pair([0.0, 0.0], [0.0, 0.0])])
                .unwrap_err()
                .to_string()
                .contains("2 or 3")
        );
    }

    #[test]
    fn fit_into_centres_and_keeps_the_aspect() {
        let t = fit_into(200, 100, [0.0, 0.0, 10.0, 10.0]);
        assert!(close(t.apply([0.0, 0.0]), [0.0, 7.5]));
        assert!(close(t.apply([200.0, 100.0]), [10.0, 2.5]));
    }
}
