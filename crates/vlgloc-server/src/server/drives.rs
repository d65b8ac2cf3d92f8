//! A map's recorded drives (`maps/<name>/drives/<drive>/`, datasets in the format of
//! [`vlgloc_sim::dataset::format`]): the list, and one drive's frames in order (time, odometry,
//! detections, scan, ground truth) for the editor to replay as a tracking session.

use super::AppState;
use super::error::ApiError;
use super::support::{ApiResult, checked_name, map_dir, map_job};
use axum::extract::{Path, State};
use serde_json::{Value, json};
use std::sync::Arc;
use vlgloc_sim::dataset::format::{DATASET_FILE, DRIVES_DIR, Dataset, FRAMES_FILE, map_drives};

type Shared = Arc<AppState>;

/// Load drive `dir`, its files within `--max-body-bytes`.
fn load_drive(dir: &std::path::Path, max_bytes: usize) -> ApiResult<Dataset> {
    for f in [DATASET_FILE, FRAMES_FILE] {
        let len = std::fs::metadata(dir.join(f)).map(|m| m.len()).unwrap_or(0);
        if len > max_bytes as u64 {
            return Err(ApiError::too_large(format!(
                "drive file {f} has {len} bytes; at most {max_bytes} are served (--max-body-bytes)"
            )));
        }
    }
    Ok(Dataset::load(dir)?)
}

/// Whether the drive's map (`dataset.json`'s `map`) is this map directory.
fn on_this_map(ds: &Dataset, map: &std::path::Path) -> bool {
    match (ds.map_dir().canonicalize(), map.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn summary(name: &str, ds: &Dataset, map: &std::path::Path) -> Value {
    let n = ds.frames.len();
    json!({
        "name": name,
        "title": ds.name(),
        "frames": n,
        "duration_s": ds.frames.last().map_or(0.0, |f| f.t) - ds.frames.first().map_or(0.0, |f| f.t),
        "has_odometry": n > 0 && ds.frames.iter().all(|f| f.odometry.is_some()),
        "has_ground_truth": n > 0 && ds.frames.iter().all(|f| f.ground_truth.is_some()),
        "has_detections": ds.info.has_detections,
        // What a session replaying the drive should model its motion with (null: nav2's
        // defaults).
        "odometry_noise": ds.odometry_noise(),
        "on_this_map": on_this_map(ds, map),
        "notes": ds.info.notes,
    })
}

pub(super) async fn list_drives(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<axum::Json<Value>> {
    let dir = map_dir(&state, &name)?;
    let max = state.config.limits.max_body_bytes;
    let drives = map_job(&state, move || {
        Ok(map_drives(&dir)
            .into_iter()
            .filter(|d| checked_name("drive", d).is_ok())
            .map(|d| match load_drive(&dir.join(DRIVES_DIR).join(&d), max) {
                Ok(ds) => summary(&d, &ds, &dir),
                Err(e) => json!({"name": d, "error": e.detail}),
            })
            .collect::<Vec<Value>>())
    })
    .await?;
    Ok(axum::Json(json!({ "drives": drives })))
}

pub(super) async fn get_drive(
    State(state): State<Shared>,
    Path((name, drive)): Path<(String, String)>,
) -> ApiResult<axum::Json<Value>> {
    let map = map_dir(&state, &name)?;
    let dir = map.join(DRIVES_DIR).join(checked_name("drive", &drive)?);
    if !dir.join(DATASET_FILE).is_file() {
        return Err(ApiError::not_found(format!(
            "map {name:?} has no drive {drive:?}"
        )));
    }
    let max = state.config.limits.max_body_bytes;
    let body = map_job(&state, move || {
        let ds = load_drive(&dir, max)?;
        let mut v = summary(&drive, &ds, &map);
        v["frames"] = ds
            .frames
            .iter()
            .map(|f| {
                json!({
                    "id": f.id,
                    "t": f.t,
                    "odometry": f.odometry,
                    "detections": f.detections,
                    "scan": f.scan,
                    "ground_truth": f.ground_truth,
                })
            })
            .collect();
        Ok(v)
    })
    .await?;
    Ok(axum::Json(body))
}
