//! Importing a store plan: `POST /api/maps/{name}/plan` with the plan's CSV as the body
//! (`Content-Type: text/csv`) and the query `merge` and `dry_run` (`true` / `false`, or bare
//! for true). The library reads the plan, computes the changes and saves them
//! ([`vlgloc_core::map::plan`]); the answer is the [`PlanSummary`] that `vlgloc import plan
//! --json` prints, with the new version as `ETag`.
//!
//! The rules of every map change: the token (a plan that changes more than labels needs the
//! edit token: 403 `label_only` otherwise), `If-Match` (428 without, 412 when stale) unless
//! a dry run, where it is optional; the body within `max_map_bytes`, read after those
//! checks; the work off the async runtime and, unless a dry run, under the map's lock. A bad
//! row is 422 naming its line and column, and nothing is written.

use super::AppState;
use super::auth::authorize;
use super::error::ApiError;
use super::guards::{media_type, unsupported_media_type};
use super::preconditions::{if_match, required_if_match};
use super::saves::{label_only, stale};
use super::support::{ApiResult, etag, map_dir, map_job};
use axum::body::Body;
use axum::extract::{Path, RawQuery, State};
use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};
use std::sync::Arc;
use vlgloc_core::map::plan::{self, PlanOptions, PlanOutcome, PlanSummary};
use vlgloc_core::map::versions::BasedOn;

/// How errors name the body.
const LOCATION: &str = "plan.csv";

pub(super) async fn import(
    State(state): State<Arc<AppState>>,
    Path(name): Path<String>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> ApiResult<Response> {
    let options = options(query.as_deref())?;
    let role = authorize(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let based_on = if options.dry_run {
        if_match(&headers)?.unwrap_or(BasedOn::Any)
    } else {
        required_if_match(&headers, "importing a plan")?
    };
    let media = media_type(&headers);
    if media.as_deref() != Some("text/csv") {
        return Err(unsupported_media_type(media.as_deref(), "text/csv"));
    }
    let limits = state.config.limits.clone();
    let bytes = axum::body::to_bytes(body, limits.max_map_bytes)
        .await
        .map_err(|_| {
            ApiError::too_large(format!(
                "a plan may have at most {} bytes (--max-map-bytes)",
                limits.max_map_bytes
            ))
        })?;
    // A dry run writes nothing, so it needs no lock; an import holds it from reading the
    // footprints to writing them.
    let lock = state.map_lock(&name);
    let _guard = if options.dry_run {
        None
    } else {
        Some(lock.lock().await)
    };
    let stated = based_on.to_string();
    let policy = role.save_policy();
    let outcome = map_job(&state, move || {
        let plan = plan::parse_plan(&bytes, LOCATION, &limits)?;
        Ok(plan::import_plan(
            &dir, &plan, options, &based_on, &limits, policy,
        )?)
    })
    .await?;
    match outcome {
        PlanOutcome::Done(summary) => Ok(answer(&name, summary)),
        PlanOutcome::Conflict { current } => Err(stale(&stated, &current)),
        PlanOutcome::Refused { current, changes } => Err(label_only(&current, &changes)),
    }
}

fn answer(name: &str, summary: PlanSummary) -> Response {
    if summary.written {
        tracing::info!(
            "map {name:?}: plan of {} fixtures imported as version {}",
            summary.fixtures,
            summary.version.as_deref().unwrap_or("?")
        );
    }
    let version = summary.version.clone();
    let mut resp = axum::Json(summary).into_response();
    if let Some(v) = version {
        resp.headers_mut().insert(header::ETAG, etag(&v));
    }
    resp
}

/// `merge` and `dry_run` from the query; anything else is a 400.
fn options(query: Option<&str>) -> ApiResult<PlanOptions> {
    let mut options = PlanOptions::default();
    for pair in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, "true"));
        let flag = match value {
            "true" | "1" | "" => true,
            "false" | "0" => false,
            _ => {
                return Err(ApiError::bad_request(format!(
                    "query {key:?}: {:?} is not true or false",
                    value.chars().take(32).collect::<String>()
                )));
            }
        };
        match key {
            "merge" => options.merge = flag,
            "dry_run" => options.dry_run = flag,
            _ => {
                return Err(ApiError::bad_request(format!(
                    "unknown query parameter {:?}; this route takes merge and dry_run",
                    key.chars().take(32).collect::<String>()
                )));
            }
        }
    }
    Ok(options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_flags() {
        assert_eq!(options(None).unwrap(), PlanOptions::default());
        let o = options(Some("merge&dry_run=true")).unwrap();
        assert!(o.merge && o.dry_run);
        let o = options(Some("merge=0&dry_run=1")).unwrap();
        assert!(!o.merge && o.dry_run);
        assert_eq!(options(Some("merge=yes")).unwrap_err().status, 400);
        assert_eq!(options(Some("force=true")).unwrap_err().status, 400);
    }
}
