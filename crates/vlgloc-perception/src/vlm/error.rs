//! Errors of the recognizers.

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
    /// The whole recognition (every camera, attempt and backoff) ran out of time.
    #[error(
        "{camera}: no answer within the recognition deadline of {deadline_s} s (--vlm-deadline, or the server's --request-timeout)"
    )]
    Deadline { camera: String, deadline_s: f64 },
    /// The endpoint answered, but not with a usable Chat Completions response.
    #[error("{camera}: {detail}")]
    Response { camera: String, detail: String },
    /// Tesseract is missing or failed.
    #[error("{camera}: {detail}")]
    Ocr { camera: String, detail: String },
    #[error(transparent)]
    Lib(#[from] vlgloc_core::Error),
}

impl VlmError {
    /// The HTTP status a server should answer with for this error.
    pub fn http_status(&self) -> u16 {
        match self {
            VlmError::Image { .. } => 415,
            VlmError::ImageTooLarge { .. } => 413,
            VlmError::Config(_) => 503,
            VlmError::Request { .. } | VlmError::Response { .. } => 502,
            VlmError::Timeout { .. } | VlmError::Deadline { .. } => 504,
            VlmError::Ocr { .. } => 503,
            VlmError::Lib(vlgloc_core::Error::Io { .. }) => 500,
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
            VlmError::Timeout { .. } | VlmError::Deadline { .. } => "recognizer_timeout",
            VlmError::Response { .. } => "recognizer_bad_response",
            VlmError::Ocr { .. } => "ocr_failed",
            VlmError::Lib(_) => "invalid_input",
        }
    }
}

impl From<VlmError> for vlgloc_core::Error {
    fn from(e: VlmError) -> vlgloc_core::Error {
        match e {
            VlmError::Lib(e) => e,
            VlmError::Image { location, detail } | VlmError::ImageTooLarge { location, detail } => {
                vlgloc_core::Error::Format { location, detail }
            }
            other => vlgloc_core::Error::Invalid(other.to_string()),
        }
    }
}

pub type VlmResult<T> = std::result::Result<T, VlmError>;
