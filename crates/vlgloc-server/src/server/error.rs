//! API errors as RFC 9457 problem details (`application/problem+json`): `type`, `title`
//! and `status`, plus the `error` code and `detail` message every client reads, plus
//! members such as `current_version`.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde_json::json;

pub const PROBLEM_JSON: &str = "application/problem+json";

#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub error: &'static str,
    pub detail: String,
    /// Extra members merged into the body (e.g. `current_version` of a stale save).
    pub extra: Option<Box<serde_json::Map<String, serde_json::Value>>>,
    pub retry_after_s: Option<u32>,
}

impl ApiError {
    /// The problem-details body (RFC 9457) the error is answered with.
    pub fn problem(&self) -> serde_json::Value {
        let mut body = json!({
            "type": "about:blank",
            "title": self.status.canonical_reason().unwrap_or("Error"),
            "status": self.status.as_u16(),
            "error": self.error,
            "detail": self.detail,
        });
        if let Some(extra) = &self.extra {
            body.as_object_mut().unwrap().extend((**extra).clone());
        }
        body
    }

    pub fn new(status: StatusCode, error: &'static str, detail: impl Into<String>) -> ApiError {
        ApiError {
            status,
            error,
            detail: detail.into(),
            extra: None,
            retry_after_s: None,
        }
    }

    pub fn bad_request(detail: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::BAD_REQUEST, "bad_request", detail)
    }

    pub fn not_found(detail: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::NOT_FOUND, "not_found", detail)
    }

    pub fn internal(detail: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", detail)
    }

    pub fn invalid(detail: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_input", detail)
    }

    pub fn too_large(detail: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "too_large", detail)
    }

    /// 503 with `Retry-After`: the server is at one of its limits; try again shortly.
    pub fn busy(error: &'static str, detail: impl Into<String>, retry_after_s: u32) -> ApiError {
        let mut e = ApiError::new(StatusCode::SERVICE_UNAVAILABLE, error, detail);
        e.retry_after_s = Some(retry_after_s);
        e
    }

    pub fn with(mut self, key: &str, value: serde_json::Value) -> ApiError {
        self.extra.get_or_insert_default().insert(key.into(), value);
        self
    }
}

/// Library errors are the client's fault (bad input) unless they are I/O failures.
impl From<vlgloc_core::Error> for ApiError {
    fn from(e: vlgloc_core::Error) -> ApiError {
        match e {
            vlgloc_core::Error::Io { .. } => ApiError::internal(e.to_string()),
            vlgloc_core::Error::Format { .. } | vlgloc_core::Error::Invalid(_) => {
                ApiError::invalid(e.to_string())
            }
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = self.problem();
        let mut resp = (self.status, body.to_string()).into_response();
        let headers = resp.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if let Some(s) = self.retry_after_s {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        resp
    }
}
