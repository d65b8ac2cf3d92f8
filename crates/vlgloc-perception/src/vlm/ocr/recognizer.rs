//! The OCR recognizer: each camera's image checked, read ([`super::read`]) or taken from the
//! answer cache, and its words matched to the map's labels ([`super::words`]).

use super::process::tesseract_version;
use super::read::{Read, read_image};
use super::words::{match_located_words, match_text};
use crate::vlm::cache::{AnswerCache, CacheKey, CachedAnswer};
use crate::vlm::images::{self, CheckedImage};
use crate::vlm::matching::LabelMatcher;
use crate::vlm::{
    BoxFuture, CameraImage, CameraRecognition, OcrConfig, Recognition, RecognitionRequest,
    Recognizer, VlmError, VlmResult,
};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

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
            calls.push(self.read_camera(img, chk, camera, version));
        }
        let results = futures_util::future::join_all(calls).await;
        let matcher = LabelMatcher::new(&req.labels, &req.excluded);
        let mut cameras = vec![];
        for (i, r) in results.into_iter().enumerate() {
            let (read, latency_ms, cached) = r?;
            cameras.push(camera_recognition(
                req.camera_name(i),
                read,
                latency_ms,
                cached,
                &matcher,
            ));
        }
        Ok(Recognition {
            backend: "ocr".into(),
            model: Some(version),
            cameras,
            latency_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// What Tesseract (`version`) reads in one camera's image (checked as `chk`), from the
    /// cache or read now; with the latency, milliseconds, and whether it was cached.
    async fn read_camera(
        &self,
        img: &CameraImage,
        chk: CheckedImage,
        camera: String,
        version: String,
    ) -> VlmResult<(Read, f64, bool)> {
        let t = Instant::now();
        let sha = images::sha256_hex(&img.bytes);
        let settings = serde_json::json!({"pipeline": PIPELINE, "language": self.cfg.language});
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
            let rgb = images::decode(&CameraImage::new(source, bytes), &cam, &chk)?;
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
        Ok((read, latency_ms, false))
    }
}

/// What a camera saw: the words `read` matched to the labels, and where.
fn camera_recognition(
    camera: String,
    read: Read,
    latency_ms: f64,
    cached: bool,
    matcher: &LabelMatcher,
) -> CameraRecognition {
    let (m, extents) = if read.words.is_empty() {
        (match_text(&read.text, matcher), vec![])
    } else {
        match_located_words(&read.words, matcher)
    };
    // A sign is part of its object: the label may also be seen beside it.
    let mut unlocated: Vec<String> = extents.iter().map(|e| e.label.clone()).collect();
    unlocated.sort();
    unlocated.dedup();
    let notes = read.notes;
    CameraRecognition {
        camera,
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
