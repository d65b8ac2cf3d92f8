//! Which recognizer, its settings (flags override the environment), and running it.

use super::choice::choice;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use vlgloc::map::MapDir;
use vlgloc::vlm::{self, BackendKind, CameraImage, RecognitionRequest, RecognizerConfig};

#[derive(Args, Debug, Clone)]
pub struct RecognizerArgs {
    /// Recognizer backend. Default: openai when OPENAI_API_KEY (or --vlm-key-env's variable)
    /// or a --vlm-url is set, else ocr.
    #[arg(long, value_parser = choice::<BackendKind>(), env = "VLGLOC_RECOGNIZER")]
    backend: Option<BackendKind>,
    /// Base URL of an OpenAI-compatible endpoint (default OpenAI's; Ollama:
    /// http://localhost:11434/v1, vLLM: http://localhost:8000/v1).
    #[arg(long, env = "VLGLOC_VLM_URL")]
    vlm_url: Option<String>,
    /// Vision-language model.
    #[arg(long, env = "VLGLOC_VLM_MODEL", default_value = vlm::DEFAULT_MODEL)]
    vlm_model: String,
    /// Environment variable holding the API key (never pass the key itself on the command line).
    #[arg(long, env = "VLGLOC_VLM_KEY_ENV", default_value = vlm::DEFAULT_KEY_ENV)]
    vlm_key_env: String,
    /// Timeout per request attempt, seconds.
    #[arg(long, default_value_t = 60.0)]
    vlm_timeout: f64,
    /// Time for the whole recognition (every camera, attempt and backoff), seconds.
    #[arg(long, default_value_t = 60.0)]
    vlm_deadline: f64,
    /// Retries on 429, 5xx, timeouts and connection errors (jittered exponential backoff,
    /// Retry-After honoured, within --vlm-deadline).
    #[arg(long, default_value_t = 3)]
    vlm_retries: u32,
    /// Requests in flight at once.
    #[arg(long, default_value_t = 3)]
    vlm_concurrency: usize,
    /// `detail` of the image parts.
    #[arg(long, value_parser = choice::<vlm::Detail>())]
    vlm_detail: Option<vlm::Detail>,
    /// Downscale images whose longer side exceeds this many pixels (re-encoded as JPEG).
    #[arg(long, value_name = "PIXELS")]
    vlm_max_side: Option<u32>,
    /// JPEG quality of re-encoded images.
    #[arg(long, default_value_t = 85)]
    vlm_jpeg_quality: u8,
    /// Ask for structured output (a JSON schema of the labels): auto falls back when the server rejects it.
    #[arg(long, value_parser = choice::<vlm::Structured>(), default_value = "auto")]
    vlm_structured: vlm::Structured,
    /// Also ask the model where in the image each label is (its horizontal extent); without
    /// this flag the prompt is the paper's, verbatim.
    #[arg(long)]
    vlm_extents: bool,
    /// Don't read or write the answer cache (also VLGLOC_NO_CACHE=1).
    #[arg(long, env = "VLGLOC_NO_CACHE", action = clap::ArgAction::SetTrue, value_parser = clap::builder::FalseyValueParser::new())]
    no_cache: bool,
    /// Answer cache directory (default $XDG_CACHE_HOME/vlgloc/vlm or ~/.cache/vlgloc/vlm).
    #[arg(long, env = "VLGLOC_CACHE_DIR")]
    cache_dir: Option<PathBuf>,
    /// Largest accepted image file, MiB.
    #[arg(long, default_value_t = 20.0)]
    max_image_mb: f64,
    /// The tesseract executable of the ocr backend.
    #[arg(long, env = "VLGLOC_TESSERACT", default_value = "tesseract")]
    tesseract: PathBuf,
}

impl RecognizerArgs {
    /// The configuration; `replay` is the recorded detections to replay, if any.
    pub fn config(&self, replay: Option<PathBuf>) -> Result<RecognizerConfig> {
        let mut c = RecognizerConfig::default();
        let mut openai = vlm::OpenAiConfig {
            model: self.vlm_model.clone(),
            timeout: std::time::Duration::try_from_secs_f64(self.vlm_timeout)
                .ok()
                .filter(|d| !d.is_zero())
                .context("--vlm-timeout must be a positive number of seconds")?,
            deadline: std::time::Duration::try_from_secs_f64(self.vlm_deadline)
                .ok()
                .filter(|d| !d.is_zero())
                .context("--vlm-deadline must be a positive number of seconds")?,
            retries: self.vlm_retries,
            max_concurrency: self.vlm_concurrency,
            detail: self.vlm_detail,
            max_side: self.vlm_max_side,
            jpeg_quality: self.vlm_jpeg_quality,
            structured: self.vlm_structured,
            extents: self.vlm_extents,
            ..Default::default()
        }
        .with_key_from_env(&self.vlm_key_env);
        if let Some(u) = &self.vlm_url {
            openai.base_url = u.clone();
        }
        c.backend = match self.backend {
            Some(b) => b,
            None if replay.is_some() => BackendKind::Replay,
            None if self.vlm_url.is_some() || openai.api_key.is_some() => BackendKind::Openai,
            None => BackendKind::Ocr,
        };
        c.openai = openai;
        c.ocr.tesseract = self.tesseract.clone();
        c.replay = replay;
        if !(self.max_image_mb.is_finite() && self.max_image_mb > 0.0) {
            bail!("--max-image-mb must be positive");
        }
        c.max_image_bytes = (self.max_image_mb * (1 << 20) as f64) as usize;
        c.cache_dir = if self.no_cache {
            None
        } else {
            self.cache_dir.clone().or(c.cache_dir)
        };
        Ok(c)
    }
}

/// Recognize the images of `paths` (rig order) against the map's labels; notes and
/// corrections go to stderr.
pub fn run_recognizer(
    config: &RecognizerConfig,
    map: &MapDir,
    paths: &[PathBuf],
    exclude: &[String],
) -> Result<vlm::Recognition> {
    let images = paths
        .iter()
        .map(|p| CameraImage::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let request = RecognitionRequest::for_map(&map.footprints, &map.rig, images, exclude)?;
    if config.backend != BackendKind::Replay {
        request.check_image_count()?;
    }
    let recognizer = config.build()?;
    let r = vlm::recognize_blocking(recognizer.as_ref(), &request)?;
    for c in &r.cameras {
        for n in &c.notes {
            eprintln!("note: {}: {n}", c.camera);
        }
        for m in &c.corrections {
            eprintln!(
                "note: {}: read {:?} as label {:?} ({:?}, distance {})",
                c.camera, m.given, m.label, m.how, m.distance
            );
        }
    }
    Ok(r)
}
