//! Which recognizer, with its settings, and building it ([`RecognizerConfig::build`]).

use super::{Recognizer, VlmError, VlmResult, cache, ocr, openai, replay};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Duration;

/// Which backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Detail {
    Low,
    High,
    Auto,
}

/// Whether to ask for structured output (`response_format` with a JSON schema).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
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
    /// For the whole recognition: every camera, attempt and backoff (`--vlm-deadline`).
    pub deadline: Duration,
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
    /// Also ask for each label's horizontal extent in the image (`--vlm-extents`): the
    /// paper's prompt followed by [`super::prompt::EXTENT_INSTRUCTION`]. Off: the paper's
    /// prompt verbatim.
    pub extents: bool,
}

impl Default for OpenAiConfig {
    fn default() -> Self {
        OpenAiConfig {
            base_url: DEFAULT_BASE_URL.into(),
            model: DEFAULT_MODEL.into(),
            api_key: None,
            key_env: DEFAULT_KEY_ENV.into(),
            timeout: Duration::from_secs(60),
            deadline: Duration::from_secs(60),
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
            extents: false,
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

    /// `text` with the endpoint's address (the URL, its host and port) replaced by "the
    /// recognizer endpoint": messages for clients must not reveal internal hosts.
    pub fn redact_endpoint(&self, text: &str) -> String {
        let base = self.base_url.trim().trim_end_matches('/');
        let mut out = text.replace(
            &format!("{base}/chat/completions"),
            "the recognizer endpoint",
        );
        out = out.replace(base, "the recognizer endpoint");
        let authority = base
            .split_once("://")
            .map_or(base, |(_, rest)| rest)
            .split('/')
            .next()
            .unwrap_or("");
        let host = authority.rsplit_once(':').map_or(authority, |(h, _)| h);
        for part in [authority, host] {
            if part.len() >= 3 {
                out = out.replace(part, "the recognizer endpoint");
            }
        }
        out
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
        // Ask the model for each label's extent too (`--vlm-extents`).
        c.openai.extents = var("VLGLOC_VLM_EXTENTS").is_some_and(|v| v != "0");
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
    fn endpoints_are_redacted() {
        let c = OpenAiConfig {
            base_url: "http://10.1.2.3:8000/v1/".into(),
            ..Default::default()
        };
        let r = c.redact_endpoint(
            "cannot reach http://10.1.2.3:8000/v1/chat/completions: connect to 10.1.2.3:8000 failed (host 10.1.2.3)",
        );
        assert!(!r.contains("10.1.2.3"), "{r}");
        assert!(r.contains("the recognizer endpoint"), "{r}");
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
