//! The router: every route, and the layers every request passes (outermost first): the
//! request id and the access log ([`super::trace`]), the Host and Origin checks
//! ([`super::guards`]), admission and the request deadline ([`super::flow`]), the body
//! limit.

use super::AppState;
use super::error::ApiError;
use super::{
    advise, auth, backdrops, drives, flow, frames, guards, localize, maps, plans, saves, sessions,
    trace,
};
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::response::Html;
use axum::routing::{get, post, put};
use serde_json::json;
use std::sync::Arc;

pub use super::localize::LocalizeRequest;

pub fn router(state: Arc<AppState>) -> Router {
    let api = Router::new()
        .route("/healthz", get(healthz))
        .route("/api/auth", get(auth::role))
        .route("/api/maps", get(maps::list_maps))
        .route("/api/maps/{name}", get(maps::get_map))
        .route("/api/maps/{name}/occupancy.png", get(maps::occupancy_png))
        .route("/api/maps/{name}/footprints", put(saves::put_footprints))
        .route(
            "/api/maps/{name}/backdrop",
            get(backdrops::get_image)
                .put(backdrops::put_image)
                .delete(backdrops::delete),
        )
        .route(
            "/api/maps/{name}/backdrop/alignment",
            put(backdrops::put_alignment),
        )
        .route("/api/maps/{name}/history", get(maps::history))
        .route(
            "/api/maps/{name}/history/{version}/restore",
            post(saves::restore),
        )
        .route("/api/maps/{name}/plan", post(plans::import))
        .route("/api/maps/{name}/frames", get(frames::list_frames))
        .route("/api/maps/{name}/frames/{id}", get(frames::get_frame))
        .route(
            "/api/maps/{name}/frames/{id}/files/{file}",
            get(frames::get_frame_file),
        )
        .route("/api/maps/{name}/localize", post(localize::localize))
        .route("/api/maps/{name}/advise", post(advise::advise))
        .route("/api/maps/{name}/drives", get(drives::list_drives))
        .route("/api/maps/{name}/drives/{drive}", get(drives::get_drive))
        .route("/api/maps/{name}/sessions", post(sessions::create))
        .route(
            "/api/maps/{name}/sessions/{id}",
            get(sessions::summary).delete(sessions::delete),
        )
        .route(
            "/api/maps/{name}/sessions/{id}/frames",
            post(sessions::frame),
        )
        .route(
            "/api/{*rest}",
            axum::routing::any(|| async { ApiError::not_found("no such API route") }),
        )
        .with_state(state.clone());
    // Everything outside /api is the editor (or a note on how to build it).
    let app = match &state.config.web_dir {
        Some(dir) => api.fallback_service(
            tower_http::services::ServeDir::new(dir).append_index_html_on_directories(true),
        ),
        None => api
            .route("/", get(|| async { Html(NOT_BUILT) }))
            .fallback(|| async { ApiError::not_found("no such route") }),
    };
    let app = app
        .layer(DefaultBodyLimit::max(state.config.limits.max_body_bytes))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            flow::admit,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guards::browser_guard,
        ));
    trace::observed(app)
}

/// `GET /healthz`: the server answers; how busy it is.
async fn healthz(
    axum::extract::State(state): axum::extract::State<Arc<AppState>>,
) -> axum::Json<serde_json::Value> {
    let l = &state.config.limits;
    let sessions = state.sessions.usage();
    let prepared = state.prepared.usage();
    axum::Json(json!({
        "status": "ok",
        "version": env!("CARGO_PKG_VERSION"),
        "localizations_queued": l.max_queue.saturating_sub(state.queue.available_permits()),
        "requests_in_flight": l.max_in_flight.saturating_sub(state.in_flight.available_permits()),
        "tracking_sessions": sessions.sessions,
        "tracking_particles_reserved": sessions.particles,
        "prepared_maps": prepared.maps,
        "prepared_bytes": prepared.bytes,
        "max_prepared_bytes": state.config.max_prepared_bytes,
    }))
}

const NOT_BUILT: &str = "<!doctype html><title>vlgloc</title><h1>vlgloc</h1><p>The editor is not built. Run <code>bash run.sh</code> from the repository (it builds <code>web/dist</code> and starts this server). The JSON API is under <code>/api/maps</code>.</p>";
