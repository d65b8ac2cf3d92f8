//! Reading maps: the list, one map with its version, the occupancy image, the history.
//! Every body that carries a version is built from one read of the footprints file, so the
//! version always names exactly the content sent with it.

use super::AppState;
use super::error::ApiError;
use super::support::{ApiResult, checked_name, etag, load_map, map_dir, map_job};
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use std::sync::Arc;
use vlgloc_core::map::{MapDir, backdrop, check, geojson, ros, versions};
use vlgloc_core::observation::SampleFrame;

type Shared = Arc<AppState>;
pub(super) async fn list_maps(State(state): State<Shared>) -> ApiResult<axum::Json<Value>> {
    let dir = state.config.maps_dir.clone();
    let limits = state.config.limits.clone();
    let maps = map_job(&state, move || {
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .map_err(|e| ApiError::internal(format!("{}: {e}", dir.display())))?
            .filter_map(|e| e.ok())
            .filter(|e| e.path().is_dir())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| checked_name("map", n).is_ok())
            .collect();
        names.sort();
        Ok(names
            .iter()
            .map(|n| match MapDir::load_versioned(&dir.join(n), &limits) {
                Ok((m, version)) => json!({
                    "name": n,
                    "version": version,
                    "footprints": m.footprints.footprints.len(),
                    "labels": m.footprints.labels().len(),
                    "has_grid": m.occupancy.is_some(),
                }),
                Err(e) => json!({"name": n, "error": e.to_string()}),
            })
            .collect::<Vec<Value>>())
    })
    .await?;
    Ok(axum::Json(json!({ "maps": maps })))
}

pub(super) async fn get_map(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<Response> {
    let dir = map_dir(&state, &name)?;
    let limits = state.config.limits.clone();
    let (body, version) = map_job(&state, move || {
        let (map, version) = MapDir::load_versioned(&dir, &limits)?;
        let grid = map.occupancy.as_ref().map(|g| {
            let e = g.extent();
            json!({"width": g.width, "height": g.height, "resolution_m": g.resolution_m, "origin": g.origin, "extent": [e.min[0], e.min[1], e.max[0], e.max[1]]})
        });
        let warnings = check::check_map_within(&map, &limits).warnings;
        let body = json!({
            "name": name,
            "version": version,
            "footprints": geojson::footprints_to_geojson(&map.footprints),
            "rig": map.rig,
            "labels": map.footprints.label_counts().into_iter().map(|(l, n)| json!({"label": l, "count": n})).collect::<Vec<_>>(),
            "grid": grid,
            "frames": SampleFrame::ids(&map.dir),
            // A backdrop that cannot be read is reported, not fatal: the map still opens.
            "backdrop": match backdrop::load(&map.dir) {
                Ok(b) => json!(b),
                Err(e) => json!({"error": e.to_string()}),
            },
            "warnings": warnings,
        });
        Ok((body, version))
    })
    .await?;
    let mut resp = axum::Json(body).into_response();
    resp.headers_mut().insert(header::ETAG, etag(&version));
    Ok(resp)
}

pub(super) async fn occupancy_png(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<Response> {
    let (map, _) = load_map(&state, &name).await?;
    let grid = map
        .occupancy
        .ok_or_else(|| ApiError::not_found(format!("map {name:?} has no occupancy grid")))?;
    let png = map_job(&state, move || Ok(ros::occupancy_to_png_bytes(&grid))).await?;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        png,
    )
        .into_response())
}

pub(super) async fn history(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<Response> {
    let dir = map_dir(&state, &name)?;
    let limits = state.config.limits.clone();
    let (current, list) = map_job(&state, move || {
        let (_, current) = versions::current_within(&dir, &limits)?;
        Ok((current, versions::list(&dir)?))
    })
    .await?;
    Ok(axum::Json(json!({"current": current, "versions": list})).into_response())
}
