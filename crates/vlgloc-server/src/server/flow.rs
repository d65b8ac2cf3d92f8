//! Admission and deadlines for every request: at most `max_in_flight` requests are handled
//! at once (the rest get 503 with `Retry-After` at once, not a queue), and each has until
//! `request_timeout` to answer, then 503. Dropping a request's future on its deadline drops
//! the [`vlgloc_core::limits::Cancel`] guards it holds, which stops its blocking work. The
//! CPU-heavy routes (localize, advise) also take a place in the bounded queue
//! ([`queue_ticket`]) before reading their body, and run on the one worker ([`on_worker`]);
//! only there may a tracking session's filter be locked ([`on_the_worker`]), so that no
//! async handler ever waits for a step.

use super::AppState;
use super::error::ApiError;
use axum::extract::{Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;
use std::time::Instant;

/// When the request being handled must have answered (a request extension).
#[derive(Clone, Copy, Debug)]
pub struct Deadline(pub Instant);

pub async fn admit(
    State(state): State<Arc<AppState>>,
    mut request: Request,
    next: Next,
) -> Response {
    let Ok(_permit) = state.in_flight.clone().try_acquire_owned() else {
        return ApiError::busy(
            "busy",
            format!(
                "the server is handling {} requests already (--max-in-flight); retry shortly",
                state.config.limits.max_in_flight
            ),
            1,
        )
        .into_response();
    };
    let timeout = state.config.limits.request_timeout;
    let deadline = Instant::now() + timeout;
    request.extensions_mut().insert(Deadline(deadline));
    match tokio::time::timeout_at(deadline.into(), next.run(request)).await {
        Ok(response) => response,
        Err(_) => ApiError::busy(
            "deadline_exceeded",
            format!(
                "the request did not finish within {} s (--request-timeout) and was stopped",
                timeout.as_secs_f64()
            ),
            2,
        )
        .into_response(),
    }
}

/// A place in the queue of CPU-heavy work (localizations and advice share it), or 503 with
/// `Retry-After` at once: taken before any of the body is read.
pub fn queue_ticket(state: &AppState) -> Result<tokio::sync::OwnedSemaphorePermit, ApiError> {
    state.queue.clone().try_acquire_owned().map_err(|_| {
        ApiError::busy(
            "busy",
            format!(
                "{} localizations or advice are running or queued (--max-queue); retry shortly",
                state.config.limits.max_queue
            ),
            2,
        )
    })
}

/// The cancellation of a request's blocking work: at its deadline (set by [`admit`]), or
/// when the guard of [`vlgloc_core::limits::Cancel::on_drop`] the handler holds is dropped because
/// the client went away.
pub fn request_cancel(state: &AppState, request: &Request) -> vlgloc_core::limits::Cancel {
    let deadline = request
        .extensions()
        .get::<Deadline>()
        .map(|d| d.0)
        .unwrap_or_else(|| Instant::now() + state.config.limits.request_timeout);
    vlgloc_core::limits::Cancel::new(Some(deadline))
}

thread_local! {
    /// Set while this thread runs the worker's job.
    static ON_WORKER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether this thread runs the worker's job ([`on_worker`]): the async runtime's threads
/// never do, and must never wait for what the worker holds.
pub fn on_the_worker() -> bool {
    ON_WORKER.with(std::cell::Cell::get)
}

/// Run `work` marked as the worker's job ([`on_the_worker`]), on this thread.
pub fn as_the_worker<T>(work: impl FnOnce() -> T) -> T {
    struct Unmark;
    impl Drop for Unmark {
        fn drop(&mut self) {
            ON_WORKER.with(|w| w.set(false));
        }
    }
    ON_WORKER.with(|w| w.set(true));
    let _unmark = Unmark;
    work()
}

/// Run `work` on the blocking pool once it holds the one localization worker (the cores),
/// keeping the queue `ticket` until it is done.
pub async fn on_worker<T: Send + 'static>(
    state: &AppState,
    ticket: tokio::sync::OwnedSemaphorePermit,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    let worker = state
        .worker
        .clone()
        .acquire_owned()
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    tokio::task::spawn_blocking(move || {
        let _held = (ticket, worker);
        as_the_worker(work)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))
}
