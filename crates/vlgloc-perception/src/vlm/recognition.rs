//! The [`Recognizer`] trait every backend implements; what it reports, [`Recognition`], is an
//! observation (`vlgloc_core::observation::recognition`).

use super::{RecognitionRequest, VlmError, VlmResult};
use std::future::Future;
use std::pin::Pin;
pub use vlgloc_core::observation::recognition::{CameraRecognition, Recognition, TokenUsage};

/// A boxed future, so [`Recognizer`] stays object safe.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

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
