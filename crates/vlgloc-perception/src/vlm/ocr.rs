//! The offline recognizer: Tesseract reads the text in each camera image, and the words are
//! matched to the map's labels. Needs no network or API key, only Debian's `tesseract-ocr`
//! (`tesseract` on the PATH, or `VLGLOC_TESSERACT`), run as a subprocess per image.
//!
//! Tesseract reads flat, level text well and perspective text poorly, so each image is
//! first searched for sign plates: bright, unsaturated regions with dark strokes inside
//! (the signs of `vlgloc_sim::sim::render`, or printed labels). Each plate's top and bottom
//! edges are fitted with lines; since a vertical plate's columns stay vertical in a pinhole
//! image, resampling every column between the two lines to a fixed height removes the
//! keystone, and a horizontal resampling from the edges' convergence (assuming the rig's
//! 87° field of view) undoes most of the foreshortening. The rectified plates are stacked
//! into one image that Tesseract reads as a block of lines (`--psm 6`). When no plate is
//! found, the whole image is read as sparse text (`--psm 11`).
//!
//! Words are matched to labels as consecutive words (a label may wrap onto the next line),
//! each word exactly, as singular/plural, or within a small edit distance
//! ([`super::matching`]); the words left over are reported as unmatched. Tesseract's TSV
//! output gives each word's box ([`super::ocr_words`]), mapped back through the
//! rectification to the camera image, so every matched label also gets an extent: where
//! its sign's words are. A sign is part of its object, so the label may extend beyond it
//! (the extents are reported as partial: `unlocated`).

use super::cache::{AnswerCache, CacheKey, CachedAnswer};
use super::images;
use super::located::LocatedLabel;
use super::matching::{self, LabelMatcher, MatchKind, NameMatch};
use super::ocr_words::{Band, LocatedWord, WordSource, locate_words, parse_tsv, text_of};
use super::{
    BoxFuture, CameraRecognition, OcrConfig, Recognition, RecognitionRequest, Recognizer, VlmError,
    VlmResult,
};
use image::{GrayImage, Luma, RgbImage};
use std::io::Write;
use std::process::{Command, Stdio};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};
use vlgloc_core::observation::Extent;

/// Identifies the image preprocessing in cache keys; bump when it changes (v2: word boxes).
const PIPELINE: &str = "plates-v2-boxes";

pub struct OcrRecognizer {
    cfg: Arc<OcrConfig>,
    cache: Option<AnswerCache>,
    max_image_bytes: usize,
    max_image_side: u32,
    version: OnceLock<Result<String, String>>,
}

impl OcrRecognizer {
    pub fn new(
        cfg: OcrConfig,
        cache: Option<AnswerCache>,
        max_image_bytes: usize,
        max_image_side: u32,
    ) -> OcrRecognizer {
        OcrRecognizer {
            cfg: Arc::new(cfg),
            cache,
            max_image_bytes,
            max_image_side,
            version: OnceLock::new(),
        }
    }

    /// `tesseract 5.3.0`, or why Tesseract cannot run.
    pub fn tesseract_version(&self) -> Result<String, String> {
        self.version
            .get_or_init(|| tesseract_version(&self.cfg.tesseract))
            .clone()
    }

    async fn recognize_all(&self, req: &RecognitionRequest) -> VlmResult<Recognition> {
        let t0 = Instant::now();
        req.check_image_count()?;
        let mut checked = Vec::with_capacity(req.images.len());
        for (i, img) in req.images.iter().enumerate() {
            checked.push(images::check(
                img,
                &req.camera_name(i),
                self.max_image_bytes,
                self.max_image_side,
            )?);
        }
        let version = self.tesseract_version().map_err(|detail| VlmError::Ocr {
            camera: req.camera_name(0),
            detail,
        })?;
        let mut calls = vec![];
        for (i, (img, chk)) in req.images.iter().zip(checked).enumerate() {
            let camera = req.camera_name(i);
            let version = version.clone();
            calls.push(async move {
                let t = Instant::now();
                let sha = images::sha256_hex(&img.bytes);
                let settings =
                    serde_json::json!({"pipeline": PIPELINE, "language": self.cfg.language});
                let digest = CacheKey {
                    backend: "ocr",
                    endpoint: &version,
                    model: "tesseract",
                    prompt: "",
                    labels: &[],
                    image_sha256: &sha,
                    settings,
                }
                .digest();
                if let Some(hit) = self.cache.as_ref().and_then(|c| c.get(&digest)) {
                    let read = Read {
                        text: hit.raw,
                        words: hit.words,
                        notes: hit.notes,
                    };
                    return Ok((read, t.elapsed().as_secs_f64() * 1e3, true));
                }
                let cfg = self.cfg.clone();
                let bytes = img.bytes.clone();
                let source = img.source.clone();
                let cam = camera.clone();
                let read = tokio::task::spawn_blocking(move || {
                    let rgb = images::decode(&super::CameraImage::new(source, bytes), &cam, &chk)?;
                    read_image(&cfg, &rgb, &cam)
                })
                .await
                .map_err(|e| VlmError::Ocr {
                    camera: camera.clone(),
                    detail: format!("the OCR task failed: {e}"),
                })??;
                let latency_ms = t.elapsed().as_secs_f64() * 1e3;
                if let Some(c) = &self.cache {
                    c.put(
                        &digest,
                        &CachedAnswer {
                            raw: read.text.clone(),
                            usage: None,
                            latency_ms,
                            backend: "ocr".into(),
                            model: version.clone(),
                            notes: read.notes.clone(),
                            words: read.words.clone(),
                        },
                    );
                }
                Ok::<_, VlmError>((read, latency_ms, false))
            });
        }
        let results = futures_util::future::join_all(calls).await;
        let matcher = LabelMatcher::new(&req.labels, &req.excluded);
        let mut cameras = vec![];
        for (i, r) in results.into_iter().enumerate() {
            let (read, latency_ms, cached) = r?;
            let (m, extents) = if read.words.is_empty() {
                (match_text(&read.text, &matcher), vec![])
            } else {
                match_located_words(&read.words, &matcher)
            };
            // A sign is part of its object: the label may also be seen beside it.
            let mut unlocated: Vec<String> = extents.iter().map(|e| e.label.clone()).collect();
            unlocated.sort();
            unlocated.dedup();
            let notes = read.notes;
            cameras.push(CameraRecognition {
                camera: req.camera_name(i),
                labels: m.labels,
                unmatched: m.unmatched,
                excluded: m.excluded,
                corrections: m.corrections,
                extents,
                unlocated,
                raw: read.text,
                latency_ms,
                usage: None,
                cached,
                notes,
            });
        }
        Ok(Recognition {
            backend: "ocr".into(),
            model: Some(version),
            cameras,
            latency_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }
}

impl Recognizer for OcrRecognizer {
    fn backend(&self) -> &'static str {
        "ocr"
    }

    fn recognize<'a>(
        &'a self,
        request: &'a RecognitionRequest,
    ) -> BoxFuture<'a, VlmResult<Recognition>> {
        Box::pin(self.recognize_all(request))
    }
}

const NOT_FOUND_HINT: &str =
    "install Debian's tesseract-ocr (apt-get install tesseract-ocr) or set VLGLOC_TESSERACT";

/// The first line of `tesseract --version`.
pub fn tesseract_version(exe: &std::path::Path) -> Result<String, String> {
    let out = Command::new(exe)
        .arg("--version")
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run {}: {e}; {NOT_FOUND_HINT}", exe.display()))?;
    // Older versions print the version on stderr.
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    text.lines()
        .find(|l| l.to_lowercase().starts_with("tesseract"))
        .map(|l| l.trim().to_string())
        .ok_or_else(|| format!("{} --version printed no version", exe.display()))
}

/// Whether Tesseract can be run (for tests that need it).
pub fn tesseract_available() -> bool {
    tesseract_version(std::path::Path::new("tesseract")).is_ok()
}

/// Run Tesseract on a PNG given on stdin, with page segmentation mode `psm`; its text, or
/// with `tsv` its TSV output (a row per word with its box).
pub fn run_tesseract(
    cfg: &OcrConfig,
    png: &[u8],
    psm: u32,
    camera: &str,
    tsv: bool,
) -> VlmResult<String> {
    let err = |detail: String| VlmError::Ocr {
        camera: camera.to_string(),
        detail,
    };
    let psm = psm.to_string();
    let mut args = vec!["stdin", "stdout", "--psm", &psm, "-l", &cfg.language];
    if tsv {
        args.push("tsv");
    }
    let mut child = Command::new(&cfg.tesseract)
        .args(&args)
        .env("OMP_THREAD_LIMIT", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            err(format!(
                "cannot run {}: {e}; {NOT_FOUND_HINT}",
                cfg.tesseract.display()
            ))
        })?;
    let mut stdin = child.stdin.take().expect("piped");
    let png = png.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&png);
    });
    let stdout = child.stdout.take().expect("piped");
    let stderr = child.stderr.take().expect("piped");
    let read_out = std::thread::spawn(move || read_all(stdout));
    let read_err = std::thread::spawn(move || read_all(stderr));
    let deadline = Instant::now() + cfg.timeout;
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if Instant::now() >= deadline => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(err(format!(
                    "tesseract did not finish within {:.0} s",
                    cfg.timeout.as_secs_f64()
                )));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(err(format!("waiting for tesseract: {e}"))),
        }
    };
    let _ = writer.join();
    let out = read_out.join().unwrap_or_default();
    let errs = read_err.join().unwrap_or_default();
    if !status.success() {
        return Err(err(format!(
            "tesseract failed ({status}): {}",
            String::from_utf8_lossy(&errs).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&out).into_owned())
}

fn read_all(mut r: impl std::io::Read) -> Vec<u8> {
    let mut v = vec![];
    let _ = r.read_to_end(&mut v);
    v
}

/// What the OCR read in one image: its text, each word with its extent in the image (empty
/// when unknown, e.g. a cache entry of an older pipeline), and how it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct Read {
    pub text: String,
    pub words: Vec<LocatedWord>,
    pub notes: Vec<String>,
}

/// Read the text of one image: the rectified sign plates, else the whole image.
pub fn read_image(cfg: &OcrConfig, rgb: &RgbImage, camera: &str) -> VlmResult<Read> {
    let plates = find_plates(rgb);
    let mut notes = vec![];
    if !plates.is_empty() {
        let (mosaic, bands) = mosaic(&plates);
        // Debugging aid: VLGLOC_OCR_DEBUG_DIR=DIR writes what Tesseract is given.
        if let Some(dir) = std::env::var_os("VLGLOC_OCR_DEBUG_DIR") {
            let name: String = camera
                .chars()
                .map(|c| if c.is_alphanumeric() { c } else { '_' })
                .collect();
            let n = DEBUG_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let _ = mosaic.save(std::path::Path::new(&dir).join(format!("{n:04}-{name}.png")));
        }
        let words = parse_tsv(&run_tesseract(cfg, &png_bytes(&mosaic)?, 6, camera, true)?);
        notes.push(format!("read {} sign plate(s)", plates.len()));
        let source = WordSource::Mosaic {
            width: rgb.width(),
            bands: &bands,
        };
        return Ok(Read {
            text: text_of(&words).trim().to_string(),
            words: locate_words(&words, &source),
            notes,
        });
    }
    let gray = image::DynamicImage::ImageRgb8(rgb.clone()).to_luma8();
    let words = parse_tsv(&run_tesseract(cfg, &png_bytes(&gray)?, 11, camera, true)?);
    notes.push("no sign plate found; read the whole image".into());
    Ok(Read {
        text: text_of(&words).trim().to_string(),
        words: locate_words(&words, &WordSource::Image { width: rgb.width() }),
        notes,
    })
}

fn png_bytes(img: &GrayImage) -> VlmResult<Vec<u8>> {
    let mut out = std::io::Cursor::new(vec![]);
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| vlgloc_core::Error::invalid(format!("PNG encoding for OCR: {e}")))?;
    Ok(out.into_inner())
}

fn luma(p: &image::Rgb<u8>) -> f32 {
    0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32
}

/// Bright and unsaturated: a sign plate's background.
fn is_plate(p: &image::Rgb<u8>) -> bool {
    let (mx, mn) = (p.0.iter().max().unwrap(), p.0.iter().min().unwrap());
    luma(p) >= 226.0 && (*mx as i32 - *mn as i32) <= 32
}

static DEBUG_COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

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
        let mut cols: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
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
        let (x0, x1) = (*cols.keys().next().unwrap(), *cols.keys().last().unwrap());
        let y0 = cols.values().map(|c| c.0).min().unwrap();
        let y1 = cols.values().map(|c| c.1).max().unwrap();
        // Plates are wider than tall, and not the whole sky.
        if y1 - y0 < 6 || (y1 - y0) as f64 > 0.6 * h as f64 {
            continue;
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
            continue;
        }
        let (Some(top), Some(bot)) = (fit_line(&tops), fit_line(&bots)) else {
            continue;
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
            continue;
        }
        if let Some((img, source_x)) = rectify(rgb, x0 as f64 + 1.0, x1 as f64 - 1.0, top, bot) {
            plates.push(Plate {
                image: img,
                bbox: [x0 as u32, y0 as u32, x1 as u32, y1 as u32],
                source_x,
            });
        }
    }
    // Reading order: top to bottom, then left to right.
    plates.sort_by_key(|p| (p.bbox[1] / 40, p.bbox[0]));
    plates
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
fn mosaic(plates: &[Plate]) -> (GrayImage, Vec<Band>) {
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

/// The outcome of matching OCR text to labels (same shape as [`matching::Matched`]).
pub fn match_text(text: &str, matcher: &LabelMatcher) -> matching::Matched {
    // Words in reading order, with their line numbers.
    let mut words: Vec<(String, usize, Option<[f64; 2]>)> = vec![];
    for (line_no, line) in text.lines().enumerate() {
        for w in matching::fold(line).split_whitespace() {
            words.push((w.to_string(), line_no, None));
        }
    }
    match_words(&words, matcher).0
}

/// [`match_text`] on words with their extents in the image: also, per matched map label
/// (not excluded), the extent its words span, one per occurrence.
pub fn match_located_words(
    located: &[LocatedWord],
    matcher: &LabelMatcher,
) -> (matching::Matched, Vec<LocatedLabel>) {
    let mut words: Vec<(String, usize, Option<[f64; 2]>)> = vec![];
    for w in located {
        for t in matching::fold(&w.text).split_whitespace() {
            words.push((t.to_string(), w.line, Some(w.u)));
        }
    }
    match_words(&words, matcher)
}

/// Match words (folded text, line number, extent) to labels.
fn match_words(
    words: &[(String, usize, Option<[f64; 2]>)],
    matcher: &LabelMatcher,
) -> (matching::Matched, Vec<LocatedLabel>) {
    let mut used = vec![false; words.len()];
    let mut out = matching::Matched::default();
    let mut located = vec![];
    // Candidate labels, longest first (so `microwave oven` wins over a label `oven`).
    let mut cands: Vec<(usize, Vec<String>)> = (0..matcher.len())
        .map(|i| {
            (
                i,
                matching::fold(matcher.label(i))
                    .split_whitespace()
                    .map(str::to_string)
                    .collect(),
            )
        })
        .filter(|(_, t): &(usize, Vec<String>)| !t.is_empty())
        .collect();
    cands.sort_by_key(|(_, t)| std::cmp::Reverse(t.iter().map(String::len).sum::<usize>()));
    for (li, toks) in &cands {
        let label = matcher.label(*li);
        let fuzzy = !label.chars().any(|c| c.is_ascii_digit());
        let mut start = 0;
        while start < words.len() {
            // Either the label's words one per OCR word, or all of them run together.
            let (n, worst) = if let Some(worst) = match_run(words, &used, start, toks, fuzzy) {
                (toks.len(), worst)
            } else if toks.len() > 1
                && !used[start]
                && let Some(k) = word_match(&words[start].0, &toks.concat(), fuzzy)
            {
                (1, k)
            } else {
                start += 1;
                continue;
            };
            let given: Vec<&str> = words[start..start + n]
                .iter()
                .map(|w| w.0.as_str())
                .collect();
            for u in &mut used[start..start + n] {
                *u = true;
            }
            let span = words[start..start + n]
                .iter()
                .filter_map(|w| w.2)
                .reduce(|a, b| [a[0].min(b[0]), a[1].max(b[1])]);
            if let Some([u0, u1]) = span
                && !matcher.is_excluded(*li)
                && let Ok(extent) = Extent::new(u0, u1)
            {
                located.push(LocatedLabel {
                    label: label.to_string(),
                    extent,
                });
            }
            let target = if matcher.is_excluded(*li) {
                &mut out.excluded
            } else {
                &mut out.labels
            };
            target.push(label.to_string());
            if let Some((how, d)) = worst {
                let c = NameMatch {
                    given: given.join(" "),
                    label: label.to_string(),
                    how,
                    distance: d,
                };
                if !out.corrections.contains(&c) {
                    out.corrections.push(c);
                }
            }
            start += n;
        }
    }
    // Leftover words of three or more characters, grouped by line.
    let mut group: Vec<&str> = vec![];
    let mut group_line = usize::MAX;
    let flush = |g: &mut Vec<&str>, out: &mut matching::Matched| {
        if !g.is_empty() {
            let s = g.join(" ");
            if !out.unmatched.contains(&s) {
                out.unmatched.push(s);
            }
            g.clear();
        }
    };
    for (i, (w, line, _)) in words.iter().enumerate() {
        let keep = !used[i] && w.chars().filter(|c| c.is_alphanumeric()).count() >= 3;
        if !keep || *line != group_line {
            flush(&mut group, &mut out);
        }
        if keep {
            group.push(w);
            group_line = *line;
        }
    }
    flush(&mut group, &mut out);
    out.labels.sort();
    out.labels.dedup();
    out.excluded.sort();
    out.excluded.dedup();
    (out, located)
}

/// How `word` matches the label word `tok`: `Some(None)` exactly, `Some(Some(kind, d))`
/// fuzzily, `None` not at all.
type WordMatch = Option<(MatchKind, usize)>;

fn word_match(word: &str, tok: &str, fuzzy: bool) -> Option<WordMatch> {
    if word == tok {
        return Some(None);
    }
    if !fuzzy {
        return None;
    }
    if matching::singular(word) == matching::singular(tok) {
        return Some(Some((
            MatchKind::Plural,
            matching::edit_distance(word, tok),
        )));
    }
    let d = matching::edit_distance(word, tok);
    let budget = matching::near_miss_budget(tok.chars().count().min(word.chars().count()));
    (d <= budget).then_some(Some((MatchKind::NearMiss, d)))
}

/// Whether `toks` match the unused words from `start` on; the worst correction if fuzzy.
fn match_run(
    words: &[(String, usize, Option<[f64; 2]>)],
    used: &[bool],
    start: usize,
    toks: &[String],
    fuzzy: bool,
) -> Option<WordMatch> {
    if start + toks.len() > words.len() {
        return None;
    }
    if toks.len() > 1 && fuzzy && used[start..start + toks.len()].iter().all(|u| !u) {
        // A multi-word label may also match as a phrase within the whole label's budget
        // (`cur moodle` → `cup noodle`), each word still within distance 2.
        let phrase: Vec<&str> = words[start..start + toks.len()]
            .iter()
            .map(|w| w.0.as_str())
            .collect();
        let (p, l) = (phrase.join(" "), toks.join(" "));
        let d = matching::edit_distance(&p, &l);
        let each_close = phrase
            .iter()
            .zip(toks)
            .all(|(a, b)| matching::edit_distance(a, b) <= 2);
        if d > 0 && each_close && d <= matching::near_miss_budget(l.chars().count()) {
            return Some(Some((MatchKind::NearMiss, d)));
        }
    }
    let mut worst: WordMatch = None;
    for (k, tok) in toks.iter().enumerate() {
        if used[start + k] {
            return None;
        }
        if let Some((how, d)) = word_match(&words[start + k].0, tok, fuzzy)?
            && worst.is_none_or(|(_, wd)| d >= wd)
        {
            worst = Some((how, d));
        }
    }
    Some(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_matched_across_lines_and_near_misses() {
        let labels: Vec<String> = ["cup noodle", "snack", "microwave oven", "gum", "A7"]
            .map(String::from)
            .to_vec();
        let m = LabelMatcher::new(&labels, &["drink".to_string()]);
        let r = match_text(
            "CUP\nNOODLE\nSNACKS | DRINK\nMICROWAVE OVFN\nA7 A1\nxx Hello",
            &m,
        );
        assert_eq!(
            r.labels,
            vec!["A7", "cup noodle", "microwave oven", "snack"]
        );
        assert_eq!(r.excluded, vec!["drink"]);
        assert_eq!(r.unmatched, vec!["hello"]);
        assert!(
            r.corrections
                .iter()
                .any(|c| c.label == "microwave oven" && c.how == MatchKind::NearMiss)
        );
        let r = match_text("CUPNOODLE", &m);
        assert_eq!(r.labels, vec!["cup noodle"]);
    }
}
