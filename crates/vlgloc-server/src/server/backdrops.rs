//! The floor-plan backdrop of a map (`map::backdrop`): upload the image, align it by point
//! pairs, fetch it, remove it. Changing it needs the edit token (the label-only token may
//! not: the plan is what shelves are traced against). It is not versioned with the
//! footprints: the last upload or alignment wins.

use super::AppState;
use super::auth::{Role, authorize};
use super::error::ApiError;
use super::guards::{is_json, media_type, unsupported_media_type};
use super::support::{ApiResult, map_dir, map_job};
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::json;
use std::sync::Arc;
use vlgloc_core::map::MapDir;
use vlgloc_core::map::backdrop::{self, PointPair};

type Shared = Arc<AppState>;

fn edit_only(state: &AppState, headers: &HeaderMap) -> ApiResult<()> {
    match authorize(state, headers)? {
        Role::Edit => Ok(()),
        Role::LabelOnly => Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "label_only",
            "the label-only token may change labels only; the floor-plan backdrop needs the edit token",
        )),
    }
}

/// `GET /api/maps/{name}/backdrop`: the image.
pub(super) async fn get_image(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<Response> {
    let dir = map_dir(&state, &name)?;
    let limits = state.config.limits.clone();
    let (bytes, media) = map_job(&state, move || {
        let b =
            backdrop::load(&dir)?.ok_or_else(|| ApiError::not_found("this map has no backdrop"))?;
        let (path, media) = backdrop::image_path(&dir, &b);
        let bytes =
            vlgloc_core::files::read_within(&path, limits.max_image_bytes, "--max-image-bytes")?;
        Ok((bytes, media))
    })
    .await?;
    Ok((
        [
            (header::CONTENT_TYPE, media),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        bytes,
    )
        .into_response())
}

/// `PUT /api/maps/{name}/backdrop`: a PNG or JPEG body becomes the backdrop, fitted into
/// the occupancy grid's extent until it is aligned.
pub(super) async fn put_image(
    State(state): State<Shared>,
    Path(name): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    edit_only(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let media = media_type(&headers);
    if !matches!(media.as_deref(), Some("image/png" | "image/jpeg")) {
        return Err(unsupported_media_type(
            media.as_deref(),
            "image/png or image/jpeg",
        ));
    }
    let limits = state.config.limits.clone();
    let bytes = axum::body::to_bytes(body, limits.max_image_bytes)
        .await
        .map_err(|_| {
            ApiError::too_large(format!(
                "a backdrop image may have at most {} bytes (--max-image-bytes)",
                limits.max_image_bytes
            ))
        })?;
    let lock = state.map_lock(&name);
    let _guard = lock.lock().await;
    let b = map_job(&state, move || {
        let extent = match MapDir::load_versioned(&dir, &limits)?.0.occupancy {
            Some(g) => {
                let e = g.extent();
                [e.min[0], e.min[1], e.max[0], e.max[1]]
            }
            None => [0.0, 0.0, 10.0, 10.0],
        };
        Ok(backdrop::store_image(
            &dir,
            &bytes,
            limits.max_grid_cells,
            extent,
        )?)
    })
    .await?;
    tracing::info!(
        "map {name:?}: backdrop {} ({} × {})",
        b.image,
        b.width,
        b.height
    );
    Ok(axum::Json(json!({ "backdrop": b })).into_response())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Alignment {
    pairs: Vec<PointPair>,
    #[serde(default)]
    opacity: Option<f64>,
}

/// `PUT /api/maps/{name}/backdrop/alignment`: `{"pairs": [{"image": [u, v], "map": [x, y]},
/// …], "opacity": 0.5}` — 2 pairs fit a similarity, 3 or more an affine transform.
pub(super) async fn put_alignment(
    State(state): State<Shared>,
    Path(name): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    edit_only(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let media = media_type(&headers);
    if !media.as_deref().is_some_and(is_json) {
        return Err(unsupported_media_type(media.as_deref(), "application/json"));
    }
    let limits = state.config.limits.clone();
    let bytes = axum::body::to_bytes(body, limits.max_json_bytes)
        .await
        .map_err(|_| ApiError::too_large("an alignment is a small JSON object"))?;
    let alignment: Alignment =
        serde_json::from_slice(&bytes).map_err(|e| ApiError::invalid(format!("alignment: {e}")))?;
    let lock = state.map_lock(&name);
    let _guard = lock.lock().await;
    let b = map_job(&state, move || {
        Ok(backdrop::align(&dir, alignment.pairs, alignment.opacity)?)
    })
    .await?;
    Ok(axum::Json(json!({ "backdrop": b })).into_response())
}

/// `DELETE /api/maps/{name}/backdrop`.
pub(super) async fn delete(
    State(state): State<Shared>,
    Path(name): Path<String>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    edit_only(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let lock = state.map_lock(&name);
    let _guard = lock.lock().await;
    let removed = map_job(&state, move || Ok(backdrop::remove(&dir)?)).await?;
    if !removed {
        return Err(ApiError::not_found("this map has no backdrop"));
    }
    Ok(StatusCode::NO_CONTENT.into_response())
}
