//! Reading maps: the list, one map with its version, the occupancy image, the history.
//! Every body that carries a version is built from one read of the footprints file, so the
//! version always names exactly the content sent with it.

use super::AppState;
use super::error::ApiError;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Arc;
use vlgloc_core::map::{MapDir, backdrop, check, geojson, ros, versions};
use vlgloc_core::observation::SampleFrame;

type Shared = Arc<AppState>;
pub(super) type ApiResult<T> = Result<T, ApiError>;

/// Map and frame names: letters, digits, `.`, `_`, `-`; never a path.
pub(super) fn checked_name<'a>(what: &str, name: &'a str) -> ApiResult<&'a str> {
    let ok = !name.is_empty()
        && name.len() <= 128
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(name)
    } else {
        let shown: String = name.chars().take(64).collect();
        Err(ApiError::bad_request(format!(
            "invalid {what} name {shown:?}: use letters, digits, '.', '_' and '-'"
        )))
    }
}

pub(super) fn map_dir(state: &AppState, name: &str) -> ApiResult<PathBuf> {
    let name = checked_name("map", name)?;
    let dir = state.config.maps_dir.join(name);
    if !dir.is_dir() {
        return Err(ApiError::not_found(format!("no map named {name:?}")));
    }
    Ok(dir)
}

/// Run map work (parsing, validation, checks, saves) off the async runtime, at most
/// `max_map_jobs` at once; waiting for a slot counts against the request's deadline.
pub(super) async fn map_job<T: Send + 'static>(
    state: &AppState,
    job: impl FnOnce() -> ApiResult<T> + Send + 'static,
) -> ApiResult<T> {
    let _slot = state
        .map_jobs
        .acquire()
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    tokio::task::spawn_blocking(job)
        .await
        .map_err(|e| ApiError::internal(format!("a map job failed: {e}")))?
}

/// Load a map and the version of exactly the footprints that were parsed.
pub(super) async fn load_map(state: &Shared, name: &str) -> ApiResult<(MapDir, String)> {
    let dir = map_dir(state, name)?;
    let limits = state.config.limits.clone();
    map_job(state, move || Ok(MapDir::load_versioned(&dir, &limits)?)).await
}

pub(super) fn etag(version: &str) -> HeaderValue {
    HeaderValue::from_str(&format!("\"{version}\"")).expect("hex version is a valid header")
}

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
