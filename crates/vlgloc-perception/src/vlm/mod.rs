//! Recognizers: which map labels each camera sees, from one image per camera.
//!
//! The localizer only needs L_i, the labels camera i recognized; this module produces them
//! from camera images with a backend chosen by configuration ([`RecognizerConfig`]):
//!
//! - [`openai`]: any OpenAI-compatible Chat Completions endpoint (OpenAI's GPT-4.1 by
//!   default, as in the paper, or a local Ollama, vLLM, llama.cpp or LM Studio server), one
//!   request per camera, sent concurrently, with the paper's prompt ([`prompt()`]), structured
//!   output, retries and an on-disk answer cache ([`cache`]);
//! - [`ocr`]: offline, no network or key: Tesseract reads the text in the image (the sign
//!   plates of `vlgloc_sim::sim::render`, or any printed label) and words are matched to labels;
//! - [`replay`]: recorded detections (a detections JSON or a frame directory).
//!
//! Every backend returns a [`Recognition`]: per camera the visible map labels, the names
//! given that are not map labels (`unmatched`), excluded labels that were reported anyway,
//! how free-form names were matched to labels ([`matching`]), the raw answer, latency and
//! token usage where the backend reports it, and where in the image each label was seen
//! when the backend says so ([`located`]: `openai --vlm-extents`, the OCR's word boxes,
//! recorded extents). [`Recognition::detections`] turns it into the localizer's
//! [`Detections`](vlgloc_core::observation::Detections); the localizer never knows which backend ran.

pub mod cache;
pub mod config;
pub mod error;
pub mod images;
pub mod located;
pub mod matching;
pub mod ocr;
pub mod ocr_words;
pub mod openai;
pub mod parse;
pub mod prompt;
pub mod recognition;
pub mod replay;
pub mod request;

pub use located::{Located, LocatedLabel};
pub use matching::{MatchKind, NameMatch};

pub use config::{
    ApiKey, BackendKind, DEFAULT_BASE_URL, DEFAULT_KEY_ENV, DEFAULT_MAX_IMAGE_BYTES,
    DEFAULT_MAX_IMAGE_SIDE, DEFAULT_MODEL, Detail, OcrConfig, OpenAiConfig, RecognizerConfig,
    Structured,
};
pub use error::{VlmError, VlmResult};
pub use prompt::{PROMPT_TEMPLATE, prompt};
pub use recognition::{
    BoxFuture, CameraRecognition, Recognition, Recognizer, TokenUsage, recognize_blocking,
};
pub use request::{CameraImage, RecognitionRequest};
