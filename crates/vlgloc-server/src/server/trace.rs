//! Observability: every request gets an `x-request-id` (kept when the client sent one,
//! echoed in the response) and one access-log line (tower-http's `TraceLayer`) with the
//! method, the path (never the query), the status, the latency and the request id.
//! `Authorization` is marked sensitive and no header is ever logged, so neither the edit
//! token nor an API key can reach the log. A panic in a handler is answered as a 500
//! problem, not a dropped connection.

use super::error::ApiError;
use axum::Router;
use axum::http::{HeaderName, Request, Response, header};
use axum::response::IntoResponse;
use std::time::Duration;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::sensitive_headers::SetSensitiveRequestHeadersLayer;
use tower_http::trace::TraceLayer;
use tracing::Span;

pub const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// `router` with request ids, the access log, sensitive headers and panic recovery.
pub fn observed(router: Router) -> Router {
    let trace = TraceLayer::new_for_http()
        .make_span_with(|request: &Request<_>| {
            let id = request
                .headers()
                .get(&REQUEST_ID)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("-");
            tracing::info_span!(
                "request",
                method = %request.method(),
                path = %request.uri().path(),
                request_id = %id,
            )
        })
        .on_request(())
        .on_response(|response: &Response<_>, latency: Duration, _span: &Span| {
            tracing::info!(
                target: "vlgloc::access",
                status = response.status().as_u16(),
                latency_ms = format!("{:.1}", latency.as_secs_f64() * 1e3),
                "answered"
            );
        })
        .on_failure(());
    // Layers run outside in: the id first, so the span and the response carry it.
    router
        .layer(CatchPanicLayer::custom(|_panic| {
            tracing::error!("a request handler panicked");
            ApiError::internal("the server failed on this request (a bug); it keeps running")
                .into_response()
        }))
        .layer(trace)
        .layer(SetSensitiveRequestHeadersLayer::new([
            header::AUTHORIZATION,
        ]))
        .layer(PropagateRequestIdLayer::new(REQUEST_ID))
        .layer(SetRequestIdLayer::new(REQUEST_ID, MakeRequestUuid))
}
