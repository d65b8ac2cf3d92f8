//! `POST /api/maps/{name}/advise`: the map advisor ([`vlgloc_eval::advisor::advise()`]) on the saved
//! map or on the editor's unsaved footprints (what-if), with the localizability layer as a
//! PNG. Admitted, queued and cancelled like a localization (it uses every core too); the
//! advisor's signatures are kept per map while its geometry is unchanged, so a relabel
//! recomputes without casting a ray.
//!
//! With `"progress": true` the answer is a stream of JSON lines (`application/x-ndjson`)
//! while it is computed: `{"progress": {"stage": "signatures"}}` when the signatures are
//! built, `{"progress": {"stage": "layer", "done": k, "of": n, "layer": {png, extent}}}`
//! after each band of the layer (the part known so far, the rest transparent),
//! `{"progress": {"stage": "suggestions", "done": k, "of": n}}` before each candidate
//! edit, then one `{"answer": …}` (the body the plain request answers) or `{"error": …}`
//! (its problem details). A client that goes away stops the advice at the next band or
//! candidate.

use super::AppState;
use super::error::ApiError;
use super::flow::{on_worker, queue_ticket, request_cancel};
use super::guards::{is_json, media_type, unsupported_media_type};
use super::localize::prepared_for;
use super::support::{ApiResult, load_map, map_dir};
use axum::extract::{Path, Request, State};
use axum::response::{IntoResponse, Response};
use base64::Engine;
use serde::Deserialize;
use serde_json::json;
use std::sync::Arc;
use vlgloc_core::limits::Cancel;
use vlgloc_core::localizer::{VisibilityBackend, geometry_key};
use vlgloc_core::map::{MapDir, geojson};
use vlgloc_eval::advisor::{
    self, AdviceProgress, AdviseOptions, ConfusionModel, FootprintSignatures, GridOptions,
};

type Shared = Arc<AppState>;

/// Where the confusion model comes from.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum ConfusionChoice {
    /// `"perfect"` (the default) or `"log"`: measured from the map's localization log.
    Named(String),
    /// A confusion model (the confusion file's JSON).
    Model(Box<ConfusionModel>),
}

/// Body of `POST /api/maps/{name}/advise`; everything is optional.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdviseRequest {
    /// Footprints to assess instead of the saved ones (a GeoJSON FeatureCollection: the
    /// editor's unsaved document).
    pub footprints: Option<serde_json::Value>,
    pub confusion: Option<ConfusionChoice>,
    /// Labels dropped from recognition (unlabel mode).
    pub exclude_labels: Vec<String>,
    /// Suggestions returned (default 10; 0: the layer and the coverage only).
    pub suggestions: Option<usize>,
    pub samples: Option<usize>,
    pub grid: Option<GridOptions>,
    /// Stream the progress as JSON lines (see the module).
    pub progress: bool,
}

pub(super) async fn advise(
    State(state): State<Shared>,
    Path(name): Path<String>,
    request: Request,
) -> ApiResult<Response> {
    let media = media_type(request.headers());
    if !media.as_deref().is_some_and(is_json) {
        return Err(unsupported_media_type(media.as_deref(), "application/json"));
    }
    map_dir(&state, &name)?;
    let ticket = queue_ticket(&state)?;
    let cancel = request_cancel(&state, &request);
    let cancel_on_drop = cancel.on_drop();
    let limits = state.config.limits.clone();
    // A what-if document is a footprints file plus a little.
    let max = limits.max_map_bytes + limits.max_json_bytes;
    let bytes = axum::body::to_bytes(request.into_body(), max)
        .await
        .map_err(|_| {
            ApiError::too_large(format!(
                "an advise request may have at most {max} bytes (--max-map-bytes + --max-json-bytes)"
            ))
        })?;
    let req: AdviseRequest = serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::bad_request(format!("advise request: {e}")))?;
    limits
        .check_names("exclude_labels", &req.exclude_labels)
        .map_err(ApiError::invalid)?;
    let (mut map, version) = load_map(&state, &name).await?;
    if let Some(fc) = &req.footprints {
        map.footprints = geojson::parse_footprints_with(&fc.to_string(), "footprints", &limits)?;
    }
    if req.progress {
        // The stream's reader going away cancels it instead (see `stream_advice`).
        cancel_on_drop.disarm();
        return Ok(stream_advice(
            state, name, map, version, req, ticket, cancel,
        ));
    }
    let (state2, cancel2) = (state.clone(), cancel.clone());
    let answered = on_worker(&state, ticket, move || {
        advice_body(&state2, &name, map, version, req, &cancel2, &mut |_| {})
    })
    .await?;
    cancel_on_drop.disarm();
    answered
        .map_err(|e| stopped_or(e, &state, &cancel))
        .map(|body| axum::Json(body).into_response())
}

/// A stopped advice's error: past its deadline, a 503 that says so.
fn stopped_or(e: ApiError, state: &AppState, cancel: &Cancel) -> ApiError {
    if !cancel.is_cancelled() {
        return e;
    }
    ApiError::busy(
        "deadline_exceeded",
        format!(
            "the advice did not finish within {} s (--request-timeout) and was stopped; ask for fewer suggestions",
            state.config.limits.request_timeout.as_secs_f64()
        ),
        2,
    )
}

/// The advice as a stream of JSON lines (see the module). The work runs on the worker as a
/// plain request's does; each line waits for the reader (a few lines are buffered), and a
/// line that finds the reader gone cancels the advice.
fn stream_advice(
    state: Shared,
    name: String,
    map: MapDir,
    version: String,
    req: AdviseRequest,
    ticket: tokio::sync::OwnedSemaphorePermit,
    cancel: Cancel,
) -> Response {
    let (tx, rx) = tokio::sync::mpsc::channel::<String>(4);
    tokio::spawn(async move {
        let (state2, cancel2, lines) = (state.clone(), cancel.clone(), tx.clone());
        let answered = on_worker(&state, ticket, move || {
            let mut send = |line: serde_json::Value| {
                if lines.blocking_send(format!("{line}\n")).is_err() {
                    cancel2.cancel();
                }
            };
            advice_body(&state2, &name, map, version, req, &cancel2, &mut send)
        })
        .await;
        let last = match answered.and_then(|a| a) {
            Ok(body) => json!({ "answer": body }),
            Err(e) => json!({ "error": stopped_or(e, &state, &cancel).problem() }),
        };
        let _ = tx.send(format!("{last}\n")).await;
    });
    let lines = futures_util::stream::unfold(rx, |mut rx| async move {
        let line = rx.recv().await?;
        Some((Ok::<_, std::convert::Infallible>(line), rx))
    });
    (
        [(axum::http::header::CONTENT_TYPE, "application/x-ndjson")],
        axum::body::Body::from_stream(lines),
    )
        .into_response()
}

/// The localizability layer of `values` as the answer's `layer` member.
fn layer_json(
    grid: &advisor::PoseGrid,
    values: &[advisor::PoseValue],
) -> ApiResult<serde_json::Value> {
    let png = advisor::render::to_png(grid, values)?;
    let e = advisor::render::extent(grid);
    Ok(json!({
        "png": format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(png)),
        "extent": [e.min[0], e.min[1], e.max[0], e.max[1]],
    }))
}

/// The advice's answer body; `progress` hears each line of the stream (see the module).
fn advice_body(
    state: &AppState,
    name: &str,
    map: MapDir,
    version: String,
    req: AdviseRequest,
    cancel: &Cancel,
    progress: &mut dyn FnMut(serde_json::Value),
) -> ApiResult<serde_json::Value> {
    let (prepared, _) = prepared_for(state, name, &map, &[])?;
    cancel.check("the advice")?;
    let grid = req.grid.clone().unwrap_or_default();
    progress(json!({"progress": {"stage": "signatures"}}));
    let (sigs, reused) = signatures_for(state, name, &map, &prepared, &grid)?;
    cancel.check("the advice")?;
    let labels = map.footprints.labels();
    let model = match &req.confusion {
        None => None,
        Some(ConfusionChoice::Named(n)) if n == "perfect" => None,
        Some(ConfusionChoice::Named(n)) if n == "log" => {
            let log = advisor::log::read_log(&map.dir.join(advisor::log::LOG_FILE))?;
            Some(advisor::evidence::from_records(&log.records, &labels))
        }
        Some(ConfusionChoice::Named(n)) => {
            return Err(ApiError::invalid(format!(
                "confusion {n:?}: give \"perfect\", \"log\" or a confusion model object"
            )));
        }
        Some(ConfusionChoice::Model(m)) => Some((**m).clone()),
    };
    let options = AdviseOptions {
        grid,
        samples: req
            .samples
            .unwrap_or(advisor::advise::DEFAULT_SAMPLES)
            .clamp(1, 256),
        exclude_labels: req.exclude_labels.clone(),
        suggestions: req
            .suggestions
            .unwrap_or(advisor::advise::DEFAULT_SUGGESTIONS)
            .min(50),
    };
    let mut on_progress = |p: AdviceProgress<'_>| {
        let line = match p {
            AdviceProgress::Layer { done, of, values } => json!({"progress": {
                "stage": "layer", "done": done, "of": of,
                "layer": layer_json(&sigs.grid, values).unwrap_or_default(),
            }}),
            AdviceProgress::Suggestions { done, of } => {
                json!({"progress": {"stage": "suggestions", "done": done, "of": of}})
            }
        };
        progress(line);
    };
    let advice = advisor::advise_with_progress(
        &map.footprints,
        &sigs,
        model.as_ref(),
        &options,
        cancel,
        &mut on_progress,
    )?;
    let mut body = json!(advice);
    body["layer"] = layer_json(&sigs.grid, &advice.localizability.values)?;
    body["signatures_reused"] = json!(reused);
    body["version"] = json!(version);
    body["what_if"] = json!(req.footprints.is_some());
    Ok(body)
}

/// The advisor's signatures of a map, reused while its geometry and grid are unchanged.
fn signatures_for(
    state: &AppState,
    name: &str,
    map: &MapDir,
    prepared: &vlgloc_core::localizer::PreparedMap,
    grid: &GridOptions,
) -> ApiResult<(Arc<FootprintSignatures>, bool)> {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    geometry_key(map, &Default::default()).hash(&mut h);
    serde_json::to_string(grid).unwrap_or_default().hash(&mut h);
    let key = h.finish();
    if let Some((k, s)) = state.advisor.lock().unwrap().get(name)
        && *k == key
    {
        return Ok((s.clone(), true));
    }
    let s = Arc::new(FootprintSignatures::build(
        prepared,
        prepared.visibility(VisibilityBackend::Fast),
        grid,
        &[],
    )?);
    state
        .advisor
        .lock()
        .unwrap()
        .insert(name.to_string(), (key, s.clone()));
    Ok((s, false))
}
