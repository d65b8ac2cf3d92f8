//! Recognizers: which map labels each camera sees, from one image per camera.
//!
//! The localizer only needs L_i, the labels camera i recognized; this module produces them
//! from camera images with a backend chosen by configuration ([`RecognizerConfig`]):
//!
//! - [`openai`]: any OpenAI-compatible Chat Completions endpoint (OpenAI's GPT-4.1 by
//!   default, as in the paper, or a local Ollama, vLLM, llama.cpp or LM Studio server), one
//!   request per camera, sent concurrently, with the paper's prompt ([`prompt`]), structured
//!   output, retries and an on-disk answer cache ([`cache`]);
//! - [`ocr`]: offline, no network or key: Tesseract reads the text in the image (the sign
//!   plates of [`crate::sim::render`], or any printed label) and words are matched to labels;
//! - [`replay`]: recorded detections (a detections JSON or a frame directory).
//!
//! Every backend returns a [`Recognition`]: per camera the visible map labels, the names
//! given that are not map labels (`unmatched`), excluded labels that were reported anyway,
//! how free-form names were matched to labels ([`matching`]), the raw answer, latency and
//! token usage where the backend reports it. [`Recognition::detections`] turns it into the
//! localizer's [`Detections`]; the localizer never knows which backend ran.

pub mod cache;
pub mod images;
pub mod matching;
pub mod ocr;
pub mod openai;
pub mod parse;
pub mod replay;

use crate::observation::Detections;
use serde::{Deserialize, Serialize};
use std::future::Future;
use std::path::PathBuf;
use std::pin::Pin;
use std::time::Duration;

pub use matching::{MatchKind, NameMatch};

/// The paper's prompt; `[OBJECT LIST]` is replaced by the labels.
pub const PROMPT_TEMPLATE: &str = "You are an image recognition assistant. From the list below, identify only the objects that are clearly visible in the image. Include partially visible objects. Do not include any object if you are not confident it is present. Object list: [OBJECT LIST]";

/// The prompt for a label list: [`PROMPT_TEMPLATE`] with the labels as a JSON array of
/// strings (unambiguous even when a label contains a comma).
pub fn prompt(labels: &[String]) -> String {
    let list = serde_json::to_string(labels).expect("strings serialise");
    PROMPT_TEMPLATE.replace("[OBJECT LIST]", &list)
}

/// Errors of the recognizers. Messages name the camera, file, field or setting involved,
/// and never contain an API key.
#[derive(Debug, thiserror::Error)]
pub enum VlmError {
    /// An input image is unusable (not an image, unsupported format, undecodable).
    #[error("{location}: {detail}")]
    Image { location: String, detail: String },
    /// An input image exceeds a size limit (bytes or pixels).
    #[error("{location}: {detail}")]
    ImageTooLarge { location: String, detail: String },
    /// A setting is missing or invalid (named as its flag or environment variable).
    #[error("{0}")]
    Config(String),
    /// The endpoint answered with an error status, or could not be reached.
    #[error("{camera}: {detail}")]
    Request {
        camera: String,
        status: Option<u16>,
        detail: String,
    },
    /// No answer within the timeout, on every attempt.
    #[error(
        "{camera}: no answer within {timeout_s} s on any of {attempts} attempt(s) (timeout; raise --vlm-timeout)"
    )]
    Timeout {
        camera: String,
        timeout_s: f64,
        attempts: u32,
    },
    /// The endpoint answered, but not with a usable Chat Completions response.
    #[error("{camera}: {detail}")]
    Response { camera: String, detail: String },
    /// Tesseract is missing or failed.
    #[error("{camera}: {detail}")]
    Ocr { camera: String, detail: String },
    #[error(transparent)]
    Lib(#[from] crate::Error),
}

impl VlmError {
    /// The HTTP status a server should answer with for this error.
    pub fn http_status(&self) -> u16 {
        match self {
            VlmError::Image { .. } => 415,
            VlmError::ImageTooLarge { .. } => 413,
            VlmError::Config(_) => 503,
            VlmError::Request { .. } | VlmError::Response { .. } => 502,
            VlmError::Timeout { .. } => 504,
            VlmError::Ocr { .. } => 503,
            VlmError::Lib(crate::Error::Io { .. }) => 500,
            VlmError::Lib(_) => 422,
        }
    }

    /// A short machine-readable kind (`not_an_image`, `image_too_large`, …).
    pub fn kind(&self) -> &'static str {
        match self {
            VlmError::Image { .. } => "not_an_image",
            VlmError::ImageTooLarge { .. } => "image_too_large",
            VlmError::Config(_) => "recognizer_not_configured",
            VlmError::Request { .. } => "recognizer_request_failed",
            VlmError::Timeout { .. } => "recognizer_timeout",
            VlmError::Response { .. } => "recognizer_bad_response",
            VlmError::Ocr { .. } => "ocr_failed",
            VlmError::Lib(_) => "invalid_input",
        }
    }
}

impl From<VlmError> for crate::Error {
    fn from(e: VlmError) -> crate::Error {
        match e {
            VlmError::Lib(e) => e,
            VlmError::Image { location, detail } | VlmError::ImageTooLarge { location, detail } => {
                crate::Error::Format { location, detail }
            }
            other => crate::Error::Invalid(other.to_string()),
        }
    }
}

pub type VlmResult<T> = std::result::Result<T, VlmError>;

/// A boxed future, so [`Recognizer`] stays object safe.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// One camera's image as uploaded or read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraImage {
    /// Where it came from, for messages: a path or a multipart field name.
    pub source: String,
    pub bytes: Vec<u8>,
}

impl CameraImage {
    pub fn new(source: impl Into<String>, bytes: Vec<u8>) -> CameraImage {
        CameraImage {
            source: source.into(),
            bytes,
        }
    }

    /// Read an image file (its content is checked later, before any request).
    pub fn load(path: &std::path::Path) -> VlmResult<CameraImage> {
        let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
        Ok(CameraImage::new(path.display().to_string(), bytes))
    }
}

/// What to recognize: one image per camera in rig order, and the candidate labels.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RecognitionRequest {
    /// Camera names in rig order (e.g. `front`, `left`, `right`).
    pub cameras: Vec<String>,
    /// One image per camera, in the same order (empty for the replay backend).
    pub images: Vec<CameraImage>,
    /// The map's labels with the excluded ones removed: what the model is asked about.
    pub labels: Vec<String>,
    /// Excluded map labels: if a backend reports one anyway it is listed as excluded.
    pub excluded: Vec<String>,
}

impl RecognitionRequest {
    /// `camera 0 (front)`, for messages.
    pub fn camera_name(&self, i: usize) -> String {
        match self.cameras.get(i) {
            Some(n) => format!("camera {i} ({n})"),
            None => format!("camera {i}"),
        }
    }

    /// A request for a map: its labels minus `exclude` (which must be map labels).
    pub fn for_map(
        footprints: &crate::map::FootprintMap,
        rig: &crate::rig::Rig,
        images: Vec<CameraImage>,
        exclude: &[String],
    ) -> VlmResult<RecognitionRequest> {
        let table = footprints.label_table();
        let excluded_ids = crate::localizer::excluded_label_ids(&table, exclude)?;
        let excluded: Vec<String> = excluded_ids
            .iter()
            .map(|&id| table.name(id).to_string())
            .collect();
        let labels = table
            .labels
            .iter()
            .filter(|l| !excluded.contains(l))
            .cloned()
            .collect();
        Ok(RecognitionRequest {
            cameras: rig.cameras.iter().map(|c| c.name.clone()).collect(),
            images,
            labels,
            excluded,
        })
    }

    /// Images must be one per camera.
    pub fn check_image_count(&self) -> VlmResult<()> {
        if self.images.len() != self.cameras.len() {
            return Err(VlmError::Config(format!(
                "{} image(s) given for a rig of {} camera(s) ({}); give one image per camera in rig order",
                self.images.len(),
                self.cameras.len(),
                self.cameras.join(", ")
            )));
        }
        Ok(())
    }
}

/// Token counts as reported by the endpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TokenUsage {
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
    pub total_tokens: u64,
}

impl std::ops::Add for TokenUsage {
    type Output = TokenUsage;
    fn add(self, o: TokenUsage) -> TokenUsage {
        TokenUsage {
            prompt_tokens: self.prompt_tokens + o.prompt_tokens,
            completion_tokens: self.completion_tokens + o.completion_tokens,
            total_tokens: self.total_tokens + o.total_tokens,
        }
    }
}

/// What one camera's recognizer reported.
#[derive(Clone, Debug, PartialEq, Serialize, Default)]
pub struct CameraRecognition {
    pub camera: String,
    /// Visible map labels (L_i), distinct, sorted.
    pub labels: Vec<String>,
    /// Names given that are not map labels.
    pub unmatched: Vec<String>,
    /// Excluded map labels that were reported anyway.
    pub excluded: Vec<String>,
    /// Names that were matched to a label other than by exact spelling.
    pub corrections: Vec<NameMatch>,
    /// The backend's answer as received (model text, OCR text, or the recorded list).
    pub raw: String,
    /// Time to get the answer (a cache hit reports the lookup time).
    pub latency_ms: f64,
    /// Token usage, where the backend reports it (the original call's on a cache hit).
    pub usage: Option<TokenUsage>,
    /// Whether the answer came from the cache.
    pub cached: bool,
    /// Anything worth knowing about how the answer was read (e.g. "the server ignored the
    /// JSON schema; parsed a comma-separated list").
    pub notes: Vec<String>,
}

/// The recognizer's result for all cameras, in rig order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recognition {
    /// `openai`, `ocr` or `replay`.
    pub backend: String,
    /// The model (openai), the Tesseract version (ocr), or the replayed file.
    pub model: Option<String>,
    pub cameras: Vec<CameraRecognition>,
    /// Wall time of the whole recognition (cameras run concurrently).
    pub latency_ms: f64,
}

impl Recognition {
    /// The backend and its model, for reports: `openai (gpt-4.1)`, `ocr (tesseract 5.3)`.
    pub fn describe(&self) -> String {
        match &self.model {
            Some(m) => format!("{} ({m})", self.backend),
            None => self.backend.clone(),
        }
    }

    /// The localizer's input: per camera the recognized labels, then the excluded and
    /// unmatched names (so the localizer reports them the same way as for a detections file).
    pub fn detections(&self) -> Detections {
        Detections {
            cameras: self
                .cameras
                .iter()
                .map(|c| {
                    let mut v = c.labels.clone();
                    v.extend(c.excluded.iter().cloned());
                    v.extend(c.unmatched.iter().cloned());
                    v
                })
                .collect(),
        }
    }

    /// Summed token usage, when any camera reported some.
    pub fn total_usage(&self) -> Option<TokenUsage> {
        self.cameras
            .iter()
            .filter_map(|c| c.usage)
            .reduce(|a, b| a + b)
    }

    /// The detections JSON with everything alongside, per camera in rig order:
    /// `{"cameras": [[labels]], "unmatched": [[…]], "excluded", "corrections", "raw",
    /// "latency_ms", "usage", "cached", "notes", "camera_names", "backend", "model",
    /// "total_latency_ms", "total_usage"}`. Readable by `--detections` (which uses
    /// `cameras`) and by the replay backend (which also reads `unmatched`).
    pub fn to_json(&self) -> serde_json::Value {
        let per = |f: &dyn Fn(&CameraRecognition) -> serde_json::Value| -> serde_json::Value {
            self.cameras.iter().map(f).collect::<Vec<_>>().into()
        };
        serde_json::json!({
            "cameras": per(&|c| serde_json::json!(c.labels)),
            "unmatched": per(&|c| serde_json::json!(c.unmatched)),
            "excluded": per(&|c| serde_json::json!(c.excluded)),
            "corrections": per(&|c| serde_json::json!(c.corrections)),
            "raw": per(&|c| serde_json::json!(c.raw)),
            "latency_ms": per(&|c| serde_json::json!(round3(c.latency_ms))),
            "usage": per(&|c| serde_json::json!(c.usage)),
            "cached": per(&|c| serde_json::json!(c.cached)),
            "notes": per(&|c| serde_json::json!(c.notes)),
            "camera_names": per(&|c| serde_json::json!(c.camera)),
            "backend": self.backend,
            "model": self.model,
            "total_latency_ms": round3(self.latency_ms),
            "total_usage": self.total_usage(),
        })
    }
}

fn round3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

/// A recognizer backend. The localizer sees only the [`Recognition`] it returns.
pub trait Recognizer: Send + Sync {
    /// `openai`, `ocr` or `replay`.
    fn backend(&self) -> &'static str;
    /// Recognize every camera of the request.
    fn recognize<'a>(
        &'a self,
        request: &'a RecognitionRequest,
    ) -> BoxFuture<'a, VlmResult<Recognition>>;
}

/// Run a recognizer to completion from synchronous code (not from inside a Tokio runtime;
/// use `.await` there, or call this from `spawn_blocking`).
pub fn recognize_blocking(
    r: &dyn Recognizer,
    request: &RecognitionRequest,
) -> VlmResult<Recognition> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| VlmError::Config(format!("cannot start the async runtime: {e}")))?;
    rt.block_on(r.recognize(request))
}

/// Which backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum, Default)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// An OpenAI-compatible Chat Completions endpoint (OpenAI, Ollama, vLLM, llama.cpp, LM Studio).
    #[default]
    Openai,
    /// Tesseract OCR, matched to labels (offline).
    Ocr,
    /// Recorded detections.
    Replay,
}

impl BackendKind {
    pub fn as_str(self) -> &'static str {
        match self {
            BackendKind::Openai => "openai",
            BackendKind::Ocr => "ocr",
            BackendKind::Replay => "replay",
        }
    }
}

impl std::str::FromStr for BackendKind {
    type Err = VlmError;
    fn from_str(s: &str) -> VlmResult<BackendKind> {
        match s.trim().to_lowercase().as_str() {
            "openai" | "vlm" => Ok(BackendKind::Openai),
            "ocr" | "tesseract" => Ok(BackendKind::Ocr),
            "replay" => Ok(BackendKind::Replay),
            other => Err(VlmError::Config(format!(
                "unknown recognizer {other:?}: use openai, ocr or replay"
            ))),
        }
    }
}

/// An API key. Its `Debug` and `Display` never show it.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    pub fn new(key: impl Into<String>) -> Option<ApiKey> {
        let k = key.into().trim().to_string();
        (!k.is_empty()).then_some(ApiKey(k))
    }

    pub fn expose(&self) -> &str {
        &self.0
    }

    /// `text` with every occurrence of the key, and of any 8 consecutive characters of it,
    /// replaced by `[redacted]` (servers sometimes echo part of a rejected key).
    pub fn redact(&self, text: &str) -> String {
        let mut out = text.replace(&self.0, "[redacted]");
        let chars: Vec<char> = self.0.chars().collect();
        const W: usize = 8;
        if chars.len() >= W {
            for start in 0..=chars.len() - W {
                let piece: String = chars[start..start + W].iter().collect();
                if out.contains(&piece) {
                    out = out.replace(&piece, "[redacted]");
                }
            }
        }
        out
    }
}

impl std::fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ApiKey([redacted])")
    }
}

/// `detail` of an image part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Detail {
    Low,
    High,
    Auto,
}

/// Whether to ask for structured output (`response_format` with a JSON schema).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum, Default)]
#[serde(rename_all = "lowercase")]
pub enum Structured {
    /// Ask for it; if the server rejects `response_format` (HTTP 400 naming it), ask again without.
    #[default]
    Auto,
    /// Always ask for it.
    On,
    /// Never ask; parse the free-form answer.
    Off,
}

pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";
pub const DEFAULT_MODEL: &str = "gpt-4.1";
pub const DEFAULT_KEY_ENV: &str = "OPENAI_API_KEY";
/// Largest accepted image file, bytes (OpenAI's per-image limit is 20 MB).
pub const DEFAULT_MAX_IMAGE_BYTES: usize = 20 << 20;
/// Largest accepted image side, pixels.
pub const DEFAULT_MAX_IMAGE_SIDE: u32 = 8192;

/// Settings of the OpenAI-compatible backend.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenAiConfig {
    /// Base URL, e.g. `https://api.openai.com/v1` or `http://localhost:11434/v1`;
    /// requests go to `{base_url}/chat/completions`.
    pub base_url: String,
    pub model: String,
    /// The key itself (read from `key_env`); `None` for a local server that needs none.
    pub api_key: Option<ApiKey>,
    /// The environment variable the key was read from (named in messages, never the key).
    pub key_env: String,
    /// Per attempt.
    pub timeout: Duration,
    /// Retries after the first attempt, on 429, 5xx, timeouts and connection errors.
    pub retries: u32,
    /// First backoff; doubles per retry, capped at `max_backoff`, unless the server sends
    /// `Retry-After` (seconds or an HTTP date) or `retry-after-ms`.
    pub backoff: Duration,
    pub max_backoff: Duration,
    /// Requests in flight at once.
    pub max_concurrency: usize,
    pub detail: Option<Detail>,
    /// Downscale images whose longer side exceeds this (re-encoded as JPEG).
    pub max_side: Option<u32>,
    /// JPEG quality when an image is re-encoded.
    pub jpeg_quality: u8,
    pub structured: Structured,
    /// `temperature` sent with the request (`None` to leave it to the server).
    pub temperature: Option<f64>,
    pub max_tokens: Option<u32>,
}

impl Default for OpenAiConfig {
    fn default() -> Self {
        OpenAiConfig {
            base_url: DEFAULT_BASE_URL.into(),
            model: DEFAULT_MODEL.into(),
            api_key: None,
            key_env: DEFAULT_KEY_ENV.into(),
            timeout: Duration::from_secs(60),
            retries: 3,
            backoff: Duration::from_millis(500),
            max_backoff: Duration::from_secs(30),
            max_concurrency: 3,
            detail: None,
            max_side: None,
            jpeg_quality: 85,
            structured: Structured::Auto,
            temperature: Some(0.0),
            max_tokens: Some(300),
        }
    }
}

impl OpenAiConfig {
    /// Read the key from the variable `key_env` (unset or empty: no key).
    pub fn with_key_from_env(mut self, key_env: &str) -> Self {
        self.key_env = key_env.to_string();
        self.api_key = std::env::var(key_env).ok().and_then(ApiKey::new);
        self
    }

    /// Whether `base_url` points at OpenAI itself (which needs a key).
    pub fn is_openai_cloud(&self) -> bool {
        self.base_url.contains("api.openai.com")
    }
}

/// Settings of the OCR backend.
#[derive(Clone, Debug, PartialEq)]
pub struct OcrConfig {
    /// The `tesseract` executable.
    pub tesseract: PathBuf,
    /// Per image.
    pub timeout: Duration,
    /// Tesseract's language (`eng`).
    pub language: String,
}

impl Default for OcrConfig {
    fn default() -> Self {
        OcrConfig {
            tesseract: PathBuf::from("tesseract"),
            timeout: Duration::from_secs(60),
            language: "eng".into(),
        }
    }
}

/// Which recognizer, with its settings. [`RecognizerConfig::from_env`] reads the environment
/// (`VLGLOC_RECOGNIZER`, `VLGLOC_VLM_URL`, `VLGLOC_VLM_MODEL`, `VLGLOC_VLM_KEY_ENV`,
/// `OPENAI_API_KEY` or the variable it names, `VLGLOC_CACHE_DIR`, `VLGLOC_NO_CACHE`,
/// `VLGLOC_TESSERACT`); the command line overrides each.
#[derive(Clone, Debug, PartialEq)]
pub struct RecognizerConfig {
    pub backend: BackendKind,
    pub openai: OpenAiConfig,
    pub ocr: OcrConfig,
    /// Replay source: a detections JSON file or a frame directory holding `detections.json`.
    pub replay: Option<PathBuf>,
    /// Answer cache directory; `None` disables the cache.
    pub cache_dir: Option<PathBuf>,
    pub max_image_bytes: usize,
    pub max_image_side: u32,
}

impl Default for RecognizerConfig {
    fn default() -> Self {
        RecognizerConfig {
            backend: BackendKind::default(),
            openai: OpenAiConfig::default(),
            ocr: OcrConfig::default(),
            replay: None,
            cache_dir: cache::default_dir(),
            max_image_bytes: DEFAULT_MAX_IMAGE_BYTES,
            max_image_side: DEFAULT_MAX_IMAGE_SIDE,
        }
    }
}

impl RecognizerConfig {
    /// Defaults overridden by the environment (see the type's docs).
    pub fn from_env() -> VlmResult<RecognizerConfig> {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
        let mut c = RecognizerConfig::default();
        if let Some(b) = var("VLGLOC_RECOGNIZER") {
            c.backend = b
                .parse()
                .map_err(|e: VlmError| VlmError::Config(format!("VLGLOC_RECOGNIZER: {e}")))?;
        } else if var("VLGLOC_VLM_URL").is_none() && var(DEFAULT_KEY_ENV).is_none() {
            // Nothing configured for a model server: the offline recognizer.
            c.backend = BackendKind::Ocr;
        }
        if let Some(u) = var("VLGLOC_VLM_URL") {
            c.openai.base_url = u;
        }
        if let Some(m) = var("VLGLOC_VLM_MODEL") {
            c.openai.model = m;
        }
        let key_env = var("VLGLOC_VLM_KEY_ENV").unwrap_or_else(|| DEFAULT_KEY_ENV.into());
        c.openai = c.openai.with_key_from_env(&key_env);
        if var("VLGLOC_NO_CACHE").is_some_and(|v| v != "0") {
            c.cache_dir = None;
        }
        if let Some(t) = var("VLGLOC_TESSERACT") {
            c.ocr.tesseract = PathBuf::from(t);
        }
        Ok(c)
    }

    /// Build the configured backend.
    pub fn build(&self) -> VlmResult<Box<dyn Recognizer>> {
        let cache = self.cache_dir.clone().map(cache::AnswerCache::new);
        Ok(match self.backend {
            BackendKind::Openai => Box::new(openai::OpenAiRecognizer::new(
                self.openai.clone(),
                cache,
                self.max_image_bytes,
                self.max_image_side,
            )?),
            BackendKind::Ocr => Box::new(ocr::OcrRecognizer::new(
                self.ocr.clone(),
                cache,
                self.max_image_bytes,
                self.max_image_side,
            )),
            BackendKind::Replay => {
                let source = self.replay.clone().ok_or_else(|| {
                    VlmError::Config(
                        "the replay recognizer needs recorded detections: --detections FILE or --frame DIR"
                            .into(),
                    )
                })?;
                Box::new(replay::ReplayRecognizer::from_path(&source)?)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prompt_is_the_papers_with_the_labels() {
        let p = prompt(&["snack".into(), "cup noodle".into()]);
        assert!(p.starts_with("You are an image recognition assistant. From the list below"));
        assert!(p.ends_with(r#"Object list: ["snack","cup noodle"]"#), "{p}");
    }

    #[test]
    fn keys_are_redacted() {
        let k = ApiKey::new("sk-test-0123456789abcdef").unwrap();
        assert_eq!(format!("{k:?}"), "ApiKey([redacted])");
        let r = k.redact("bad key sk-test-0123456789abcdef; hint sk-test-0123…cdef");
        assert!(!r.contains("0123456789"), "{r}");
        assert!(!r.contains("sk-test-0123456789abcdef"), "{r}");
    }
}
