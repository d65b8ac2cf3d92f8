//! Changing maps: saving footprints and restoring a saved version. Both need the edit token
//! (when configured) and `If-Match`; a stale one is answered 412 with the current version.
//! With the label-only token, a save or restore that changes more than labels is answered
//! 403 `label_only`, listing what it would change.
//! The body is read only after those checks, within `max_map_bytes`, and parsed, validated
//! and written off the async runtime.

use super::AppState;
use super::auth::Role;
use super::auth::authorize;
use super::error::ApiError;
use super::guards::{is_json, media_type, unsupported_media_type};
use super::preconditions::required_if_match;
use super::support::{ApiResult, etag, map_dir, map_job};
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde_json::json;
use std::sync::Arc;
use vlgloc_core::map::versions::{self, BasedOn, SaveOutcome};
use vlgloc_core::map::{FootprintMap, MapDir, check, geojson};

type Shared = Arc<AppState>;

pub(super) async fn put_footprints(
    State(state): State<Shared>,
    Path(name): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    let role = authorize(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let based_on = required_if_match(&headers, "saving")?;
    let media = media_type(&headers);
    if !media.as_deref().is_some_and(is_json) {
        return Err(unsupported_media_type(
            media.as_deref(),
            "application/geo+json (or application/json)",
        ));
    }
    let limits = state.config.limits.clone();
    let bytes = axum::body::to_bytes(body, limits.max_map_bytes)
        .await
        .map_err(|_| {
            ApiError::too_large(format!(
                "a footprints file may have at most {} bytes (--max-map-bytes)",
                limits.max_map_bytes
            ))
        })?;
    let text = String::from_utf8(bytes.to_vec())
        .map_err(|_| ApiError::invalid("footprints: the body is not UTF-8 text"))?;
    let (check_dir, check_limits) = (dir.clone(), limits.clone());
    let (footprints, warnings) = map_job(&state, move || {
        let footprints = geojson::parse_footprints_with(&text, "footprints", &check_limits)?;
        let grid = MapDir::load_versioned(&check_dir, &check_limits)?
            .0
            .occupancy;
        let mut warnings = grid
            .as_ref()
            .map(|g| check::validate_footprints_against_grid(&footprints, g))
            .unwrap_or_default();
        check::cap_warnings(&mut warnings, check_limits.max_warnings);
        Ok((footprints, warnings))
    })
    .await?;
    save(&state, &name, dir, footprints, based_on, warnings, role).await
}

pub(super) async fn restore(
    State(state): State<Shared>,
    Path((name, version)): Path<(String, String)>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let role = authorize(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let based_on = required_if_match(&headers, "restoring a version")?;
    let limits = state.config.limits.clone();
    let (old_dir, wanted) = (dir.clone(), version.clone());
    let old = map_job(&state, move || {
        Ok(versions::load_version(&old_dir, &wanted, &limits)?)
    })
    .await?
    .ok_or_else(|| {
        let shown: String = version.chars().take(64).collect();
        ApiError::not_found(format!("map {name:?} has no saved version {shown:?}"))
    })?;
    save(&state, &name, dir, old, based_on, vec![], role).await
}

/// Save under the map's lock: 200 with the new version (also as ETag), 412 naming the
/// version the map is at now, or 403 when the label-only token changes more than labels.
async fn save(
    state: &Shared,
    name: &str,
    dir: std::path::PathBuf,
    footprints: FootprintMap,
    based_on: BasedOn,
    warnings: Vec<String>,
    role: Role,
) -> ApiResult<Response> {
    let lock = state.map_lock(name);
    let _guard = lock.lock().await;
    let limits = state.config.limits.clone();
    let stated = based_on.to_string();
    let policy = role.save_policy();
    let outcome = map_job(state, move || {
        Ok(versions::save_with_policy(
            &dir,
            &footprints,
            &based_on,
            &limits,
            policy,
        )?)
    })
    .await?;
    match outcome {
        SaveOutcome::Saved { version, unchanged } => {
            if !unchanged {
                tracing::info!("map {name:?} saved as version {version}");
            }
            let mut resp = axum::Json(
                json!({"version": version, "unchanged": unchanged, "warnings": warnings}),
            )
            .into_response();
            resp.headers_mut().insert(header::ETAG, etag(&version));
            Ok(resp)
        }
        SaveOutcome::Refused { current, changes } => Err(label_only(&current, &changes)),
        SaveOutcome::Conflict { current } => Err(stale(&stated, &current)),
    }
}

/// 403 `label_only`: the label-only token's change does more than relabel (`changes` says
/// what); nothing was saved.
pub(super) fn label_only(current: &str, changes: &[String]) -> ApiError {
    let shown: Vec<&String> = changes.iter().take(10).collect();
    let more = changes.len().saturating_sub(shown.len());
    let list = shown
        .iter()
        .map(|c| c.as_str())
        .collect::<Vec<_>>()
        .join("; ");
    ApiError::new(
        StatusCode::FORBIDDEN,
        "label_only",
        format!(
            "the label-only token may change labels only; this save also {list}{}. Nothing was saved: ask someone with the edit token, or undo those changes",
            if more > 0 { format!(" (and {more} more)") } else { String::new() }
        ),
    )
    .with("changes", json!(changes))
    .with("current_version", json!(current))
}

/// 412: the change was based on `stated`, the map is at `current`.
pub(super) fn stale(stated: &str, current: &str) -> ApiError {
    ApiError::new(
        StatusCode::PRECONDITION_FAILED,
        "precondition_failed",
        format!("the map was saved by someone else since version {stated}; it is now at {current}"),
    )
    .with("current_version", json!(current))
}
