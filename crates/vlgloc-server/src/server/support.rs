//! What every handler uses: the result type, checked names, a map's directory, map work
//! off the async runtime, loading a map with the version of exactly what was parsed, and
//! the ETag of a version.

use super::AppState;
use super::error::ApiError;
use axum::http::HeaderValue;
use std::path::PathBuf;
use std::sync::Arc;
use vlgloc_core::map::MapDir;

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
