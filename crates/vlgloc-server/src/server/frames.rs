//! A map's sample frames: their observations and ground truth, and their files (camera
//! images), read off the async runtime.

use super::AppState;
use super::error::ApiError;
use super::support::{ApiResult, checked_name, map_dir, map_job};
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use std::sync::Arc;
use vlgloc_core::observation::SampleFrame;

type Shared = Arc<AppState>;

pub(super) async fn list_frames(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<axum::Json<Value>> {
    let dir = map_dir(&state, &name)?;
    let frames = map_job(&state, move || {
        SampleFrame::ids(&dir)
            .into_iter()
            .filter(|id| checked_name("frame", id).is_ok())
            .map(|id| frame_json(&SampleFrame::dir_of(&dir, &id)))
            .collect::<ApiResult<Vec<Value>>>()
    })
    .await?;
    Ok(axum::Json(json!({ "frames": frames })))
}

/// A frame's observation and ground truth, and the names of its other files (images).
fn frame_json(dir: &std::path::Path) -> ApiResult<Value> {
    let frame = SampleFrame::load(dir)?;
    let mut v = json!(frame);
    v["files"] = json!(frame.other_files());
    Ok(v)
}

pub(super) async fn get_frame(
    State(state): State<Shared>,
    Path((name, id)): Path<(String, String)>,
) -> ApiResult<axum::Json<Value>> {
    let dir = SampleFrame::dir_of(&map_dir(&state, &name)?, checked_name("frame", &id)?);
    if !dir.is_dir() {
        return Err(ApiError::not_found(format!(
            "map {name:?} has no frame {id:?}"
        )));
    }
    Ok(axum::Json(map_job(&state, move || frame_json(&dir)).await?))
}

pub(super) async fn get_frame_file(
    State(state): State<Shared>,
    Path((name, id, file)): Path<(String, String, String)>,
) -> ApiResult<Response> {
    let path = SampleFrame::dir_of(&map_dir(&state, &name)?, checked_name("frame", &id)?)
        .join(checked_name("file", &file)?);
    let max = state.config.limits.max_body_bytes;
    let mime = match path.extension().and_then(|e| e.to_str()) {
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("png") => "image/png",
        Some("json") => "application/json",
        _ => "application/octet-stream",
    };
    let bytes = map_job(&state, move || {
        if !path.is_file() {
            return Err(ApiError::not_found(format!(
                "frame {id:?} has no file {file:?}"
            )));
        }
        Ok(vlgloc_core::files::read_within(
            &path,
            max,
            "--max-body-bytes",
        )?)
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, mime)], bytes).into_response())
}
