//! Route handlers.

use super::AppState;
use super::error::ApiError;
use crate::Pose2;
use crate::answer::localize_and_explain;
use crate::geometry::Aabb;
use crate::likelihood::Mode;
use crate::localizer::{self, PrepareOptions, PreparedMap, Query, VisibilityBackend};
use crate::map::{MapDir, geojson, ros, versions};
use crate::mcl::estimate::Estimator;
use crate::observation::{Detections, SampleFrame, Scan};
use axum::Router;
use axum::extract::{DefaultBodyLimit, Multipart, Path, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post, put};
use base64::Engine;
use serde::Deserialize;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Arc;

type Shared = Arc<AppState>;
type ApiResult<T> = Result<T, ApiError>;

pub fn router(state: Shared) -> Router {
    let api = Router::new()
        .route("/api/maps", get(list_maps))
        .route("/api/maps/{name}", get(get_map))
        .route("/api/maps/{name}/occupancy.png", get(occupancy_png))
        .route("/api/maps/{name}/footprints", put(put_footprints))
        .route("/api/maps/{name}/history", get(history))
        .route("/api/maps/{name}/history/{version}/restore", post(restore))
        .route("/api/maps/{name}/frames", get(list_frames))
        .route("/api/maps/{name}/frames/{id}", get(get_frame))
        .route(
            "/api/maps/{name}/frames/{id}/files/{file}",
            get(get_frame_file),
        )
        .route("/api/maps/{name}/localize", post(localize))
        .route(
            "/api/{*rest}",
            axum::routing::any(|| async { ApiError::not_found("no such API route") }),
        )
        .layer(DefaultBodyLimit::max(state.config.max_body_bytes))
        .with_state(state.clone());
    // Everything outside /api is the editor (or a note on how to build it).
    match &state.config.web_dir {
        Some(dir) => api.fallback_service(
            tower_http::services::ServeDir::new(dir).append_index_html_on_directories(true),
        ),
        None => api
            .route("/", get(|| async { Html(NOT_BUILT) }))
            .fallback(|| async { ApiError::not_found("no such route") }),
    }
}

const NOT_BUILT: &str = "<!doctype html><title>vlgloc</title><h1>vlgloc</h1><p>The editor is not built. Run <code>bash run.sh</code> from the repository (it builds <code>web/dist</code> and starts this server). The JSON API is under <code>/api/maps</code>.</p>";

/// Map and frame names: letters, digits, `.`, `_`, `-`; never a path.
fn checked_name<'a>(what: &str, name: &'a str) -> ApiResult<&'a str> {
    let ok = !name.is_empty()
        && name.len() <= 128
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(name)
    } else {
        Err(ApiError::bad_request(format!(
            "invalid {what} name {name:?}: use letters, digits, '.', '_' and '-'"
        )))
    }
}

fn map_dir(state: &AppState, name: &str) -> ApiResult<PathBuf> {
    let name = checked_name("map", name)?;
    let dir = state.config.maps_dir.join(name);
    if !dir.is_dir() {
        return Err(ApiError::not_found(format!("no map named {name:?}")));
    }
    Ok(dir)
}

fn load_map(state: &AppState, name: &str) -> ApiResult<MapDir> {
    Ok(MapDir::load(&map_dir(state, name)?)?)
}

async fn list_maps(State(state): State<Shared>) -> ApiResult<axum::Json<Value>> {
    let dir = &state.config.maps_dir;
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| ApiError::internal(format!("{}: {e}", dir.display())))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| checked_name("map", n).is_ok())
        .collect();
    names.sort();
    let maps: Vec<Value> = names
        .iter()
        .map(|n| match MapDir::load(&dir.join(n)) {
            Ok(m) => json!({
                "name": n,
                "version": versions::current(&m.dir).map(|(_, v)| v).unwrap_or_default(),
                "footprints": m.footprints.footprints.len(),
                "labels": m.footprints.labels().len(),
                "has_grid": m.occupancy.is_some(),
            }),
            Err(e) => json!({"name": n, "error": e.to_string()}),
        })
        .collect();
    Ok(axum::Json(json!({ "maps": maps })))
}

async fn get_map(State(state): State<Shared>, Path(name): Path<String>) -> ApiResult<Response> {
    let map = load_map(&state, &name)?;
    let (_, version) = versions::current(&map.dir)?;
    let grid = map.occupancy.as_ref().map(|g| {
        let e = g.extent();
        json!({"width": g.width, "height": g.height, "resolution_m": g.resolution_m, "origin": g.origin, "extent": [e.min[0], e.min[1], e.max[0], e.max[1]]})
    });
    let warnings = crate::map::check::check_map(&map).warnings;
    let body = json!({
        "name": name,
        "version": version,
        "footprints": geojson::footprints_to_geojson(&map.footprints),
        "rig": map.rig,
        "labels": map.footprints.label_counts().into_iter().map(|(l, n)| json!({"label": l, "count": n})).collect::<Vec<_>>(),
        "grid": grid,
        "frames": SampleFrame::ids(&map.dir),
        "warnings": warnings,
    });
    let mut resp = axum::Json(body).into_response();
    resp.headers_mut().insert(header::ETAG, etag(&version));
    Ok(resp)
}

fn etag(version: &str) -> HeaderValue {
    HeaderValue::from_str(&format!("\"{version}\"")).expect("hex version is a valid header")
}

async fn occupancy_png(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<Response> {
    let map = load_map(&state, &name)?;
    let grid = map
        .occupancy
        .ok_or_else(|| ApiError::not_found(format!("map {name:?} has no occupancy grid")))?;
    let png = tokio::task::spawn_blocking(move || ros::occupancy_to_png_bytes(&grid))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        png,
    )
        .into_response())
}

/// Map changes need the edit token when one is configured.
fn authorize(state: &AppState, headers: &HeaderMap) -> ApiResult<()> {
    let Some(token) = &state.config.edit_token else {
        return Ok(());
    };
    let given = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim);
    if given == Some(token.as_str()) {
        Ok(())
    } else {
        Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "changing a map needs the edit token: Authorization: Bearer <token>",
        ))
    }
}

fn if_match(headers: &HeaderMap) -> Option<String> {
    headers
        .get(header::IF_MATCH)
        .and_then(|v| v.to_str().ok())
        .map(|v| {
            v.trim()
                .trim_start_matches("W/")
                .trim_matches('"')
                .to_string()
        })
}

async fn put_footprints(
    State(state): State<Shared>,
    Path(name): Path<String>,
    headers: HeaderMap,
    body: String,
) -> ApiResult<Response> {
    authorize(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let based_on = if_match(&headers).ok_or_else(|| {
        ApiError::new(StatusCode::PRECONDITION_REQUIRED, "precondition_required", "send If-Match: <version> (the ETag of GET /api/maps/{name}) so a stale save cannot overwrite someone else's")
    })?;
    let footprints = geojson::parse_footprints(&body, "footprints")?;
    let map = MapDir::load(&dir)?;
    let warnings = map
        .occupancy
        .as_ref()
        .map(|g| crate::map::check::validate_footprints_against_grid(&footprints, g))
        .unwrap_or_default();
    let lock = state.map_lock(&name);
    let _guard = lock.lock().await;
    save_response(
        versions::save(&dir, &footprints, &based_on)?,
        &based_on,
        warnings,
    )
}

/// 200 with the new version (also as ETag), or 409 naming the version the map is at now.
fn save_response(
    outcome: versions::SaveOutcome,
    based_on: &str,
    warnings: Vec<String>,
) -> ApiResult<Response> {
    match outcome {
        versions::SaveOutcome::Saved { version } => {
            let mut resp =
                axum::Json(json!({"version": version, "warnings": warnings})).into_response();
            resp.headers_mut().insert(header::ETAG, etag(&version));
            Ok(resp)
        }
        versions::SaveOutcome::Conflict { current } => Err(ApiError::new(
            StatusCode::CONFLICT,
            "conflict",
            format!(
                "the map was saved by someone else since version {based_on}; it is now at {current}"
            ),
        )
        .with("current_version", json!(current))),
    }
}

async fn history(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<axum::Json<Value>> {
    let dir = map_dir(&state, &name)?;
    let (_, current) = versions::current(&dir)?;
    Ok(axum::Json(
        json!({"current": current, "versions": versions::list(&dir)?}),
    ))
}

async fn restore(
    State(state): State<Shared>,
    Path((name, version)): Path<(String, String)>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    authorize(&state, &headers)?;
    let dir = map_dir(&state, &name)?;
    let lock = state.map_lock(&name);
    let _guard = lock.lock().await;
    let old = versions::load_version(&dir, &version)?.ok_or_else(|| {
        ApiError::not_found(format!("map {name:?} has no saved version {version:?}"))
    })?;
    let (_, current) = versions::current(&dir)?;
    let based_on = if_match(&headers).unwrap_or_else(|| current.clone());
    save_response(versions::save(&dir, &old, &based_on)?, &based_on, vec![])
}

async fn list_frames(
    State(state): State<Shared>,
    Path(name): Path<String>,
) -> ApiResult<axum::Json<Value>> {
    let dir = map_dir(&state, &name)?;
    let frames: Vec<Value> = SampleFrame::ids(&dir)
        .into_iter()
        .filter(|id| checked_name("frame", id).is_ok())
        .map(|id| frame_json(&SampleFrame::dir_of(&dir, &id)))
        .collect::<ApiResult<_>>()?;
    Ok(axum::Json(json!({ "frames": frames })))
}

/// A frame's observation and ground truth, and the names of its other files (images).
fn frame_json(dir: &std::path::Path) -> ApiResult<Value> {
    let frame = SampleFrame::load(dir)?;
    let mut v = json!(frame);
    v["files"] = json!(frame.other_files());
    Ok(v)
}

async fn get_frame(
    State(state): State<Shared>,
    Path((name, id)): Path<(String, String)>,
) -> ApiResult<axum::Json<Value>> {
    let dir = SampleFrame::dir_of(&map_dir(&state, &name)?, checked_name("frame", &id)?);
    if !dir.is_dir() {
        return Err(ApiError::not_found(format!(
            "map {name:?} has no frame {id:?}"
        )));
    }
    Ok(axum::Json(frame_json(&dir)?))
}

async fn get_frame_file(
    State(state): State<Shared>,
    Path((name, id, file)): Path<(String, String, String)>,
) -> ApiResult<Response> {
    let path = SampleFrame::dir_of(&map_dir(&state, &name)?, checked_name("frame", &id)?)
        .join(checked_name("file", &file)?);
    let bytes = std::fs::read(&path)
        .map_err(|_| ApiError::not_found(format!("frame {id:?} has no file {file:?}")))?;
    let mime = match path.extension().and_then(|e| e.to_str()) {
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("png") => "image/png",
        Some("json") => "application/json",
        _ => "application/octet-stream",
    };
    Ok(([(header::CONTENT_TYPE, mime)], bytes).into_response())
}

/// Body of `POST /api/maps/{name}/localize` (JSON), or the `options` part of a multipart
/// upload. Only an observation is required.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalizeRequest {
    pub detections: Option<Detections>,
    pub scan: Option<Scan>,
    pub mode: Option<Mode>,
    pub hypotheses: Option<usize>,
    pub seed: Option<u64>,
    #[serde(default)]
    pub exclude_labels: Vec<String>,
    /// [x, y, θ] of the true pose, when known: its rays and predicted labels are returned too.
    pub ground_truth: Option<[f64; 3]>,
    /// The map's sample frame the observation comes from, if any: a Rerun recording then
    /// shows that frame's camera images (`frames/<frame>/<camera>.jpg`) when none were uploaded.
    pub frame: Option<String>,
    pub estimator: Option<Estimator>,
    pub visibility: Option<VisibilityBackend>,
    pub heatmap_cell_m: Option<f64>,
    /// Recognizer for uploaded camera images: `ocr`, `openai` or `replay` (the uploaded
    /// `detections`). Default: the server's configured one (`VLGLOC_RECOGNIZER`, else openai
    /// when `OPENAI_API_KEY` or `VLGLOC_VLM_URL` is set, else ocr) when images arrive
    /// without detections.
    pub recognizer: Option<crate::vlm::BackendKind>,
}

async fn localize(
    State(state): State<Shared>,
    Path(name): Path<String>,
    request: Request,
) -> ApiResult<Response> {
    let is_multipart = request
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("multipart/form-data"));
    let (mut req, images): (LocalizeRequest, Vec<crate::vlm::CameraImage>) = if is_multipart {
        let multipart = Multipart::from_request(request, &state)
            .await
            .map_err(|e| ApiError::bad_request(e.to_string()))?;
        read_multipart(&state, multipart).await?
    } else {
        let bytes = axum::body::to_bytes(request.into_body(), state.config.max_body_bytes)
            .await
            .map_err(|e| {
                ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "too_large", e.to_string())
            })?;
        let req = serde_json::from_slice(&bytes)
            .map_err(|e| ApiError::bad_request(format!("localize request: {e}")))?;
        (req, vec![])
    };
    let hypotheses = req.hypotheses.unwrap_or(localizer::DEFAULT_HYPOTHESES);
    if hypotheses == 0 || hypotheses > state.config.max_hypotheses {
        return Err(ApiError::bad_request(format!(
            "hypotheses must be 1..={}, got {hypotheses}",
            state.config.max_hypotheses
        )));
    }
    let map = load_map(&state, &name)?;

    // Admission control: a bounded number of localizations in flight, the rest refused.
    let Ok(ticket) = state.queue.clone().try_acquire_owned() else {
        let mut e = ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "busy",
            "too many localizations are queued; retry shortly",
        );
        e.retry_after_s = Some(2);
        return Err(e);
    };
    // Recognition holds a queue ticket but not the worker: it waits on the network or on
    // Tesseract, not on the localization cores.
    // Kept for the Rerun recording, which shows what each camera saw.
    let image_bytes: Vec<Option<Vec<u8>>> = match (&state.recorder, &req.frame) {
        (None, _) => vec![],
        (Some(_), Some(frame)) if images.is_empty() => SampleFrame::load(&SampleFrame::dir_of(
            &map.dir,
            checked_name("frame", frame)?,
        ))?
        .camera_images(&map.rig),
        (Some(_), _) => images.iter().map(|i| Some(i.bytes.clone())).collect(),
    };
    let recognition = recognize_uploads(&map, &mut req, images).await?;
    let worker = state
        .worker
        .clone()
        .acquire_owned()
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    let state2 = state.clone();
    tokio::task::spawn_blocking(move || {
        let _held = (ticket, worker);
        run_localization(&state2, &name, map, req, recognition, image_bytes)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
}

use axum::extract::FromRequest;

/// Run the recognizer on uploaded images when they came without detections, or when a
/// recognizer was asked for; the request's detections become its answer.
async fn recognize_uploads(
    map: &MapDir,
    req: &mut LocalizeRequest,
    images: Vec<crate::vlm::CameraImage>,
) -> ApiResult<Option<crate::vlm::Recognition>> {
    use crate::vlm::{BackendKind, RecognitionRequest, RecognizerConfig, replay::ReplayRecognizer};
    if images.is_empty() && req.recognizer.is_none() {
        return Ok(None);
    }
    if req.detections.is_some() && req.recognizer.is_none() {
        // Recorded detections sent with the images: use them (as before).
        return Ok(None);
    }
    let mut config = RecognizerConfig::from_env().map_err(vlm_error)?;
    if let Some(b) = req.recognizer {
        config.backend = b;
    }
    let request =
        RecognitionRequest::for_map(&map.footprints, &map.rig, images, &req.exclude_labels)
            .map_err(vlm_error)?;
    let recognition = if config.backend == BackendKind::Replay {
        let detections = req.detections.clone().ok_or_else(|| {
            ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_input",
                "the replay recognizer replays the uploaded detections: send a `detections` part",
            )
        })?;
        let r = ReplayRecognizer {
            source: "detections".into(),
            detections,
            unmatched: vec![],
        };
        crate::vlm::Recognizer::recognize(&r, &request).await
    } else {
        if request.images.is_empty() {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_input",
                format!(
                    "the {} recognizer needs the camera images: send image0..image{} (rig order)",
                    config.backend.as_str(),
                    map.rig.cameras.len().saturating_sub(1)
                ),
            ));
        }
        let recognizer = config.build().map_err(vlm_error)?;
        recognizer.recognize(&request).await
    }
    .map_err(vlm_error)?;
    req.detections = Some(recognition.detections());
    Ok(Some(recognition))
}

fn vlm_error(e: crate::vlm::VlmError) -> ApiError {
    let status = StatusCode::from_u16(e.http_status()).unwrap_or(StatusCode::BAD_GATEWAY);
    ApiError::new(status, e.kind(), e.to_string())
}

async fn read_multipart(
    state: &AppState,
    mut mp: Multipart,
) -> ApiResult<(LocalizeRequest, Vec<crate::vlm::CameraImage>)> {
    let mut req = LocalizeRequest::default();
    let mut images: Vec<(Option<usize>, usize, crate::vlm::CameraImage)> = vec![];
    while let Some(field) = mp
        .next_field()
        .await
        .map_err(|e| ApiError::bad_request(e.to_string()))?
    {
        let name = field.name().unwrap_or_default().to_string();
        let bytes = field.bytes().await.map_err(|e| {
            ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "too_large", e.to_string())
        })?;
        let text = || {
            std::str::from_utf8(&bytes).map_err(|_| {
                ApiError::bad_request(format!("multipart field {name:?} must be UTF-8 JSON"))
            })
        };
        match name.as_str() {
            "options" => {
                let opts: LocalizeRequest = serde_json::from_str(text()?)
                    .map_err(|e| ApiError::bad_request(format!("options: {e}")))?;
                req = LocalizeRequest {
                    detections: req.detections.or(opts.detections),
                    scan: req.scan.or(opts.scan),
                    ..opts
                };
            }
            "detections" => {
                req.detections = Some(Detections::from_json_str(text()?, "detections")?)
            }
            "scan" => req.scan = Some(Scan::from_json_str(text()?, "scan")?),
            n if n.starts_with("image") => {
                let image = crate::vlm::CameraImage::new(n, bytes.to_vec());
                check_image(state, &image)?;
                // image0, image1, … in rig order (plain `image` parts keep upload order).
                let index = n["image".len()..].parse::<usize>().ok();
                let order = images.len();
                images.push((index, order, image));
            }
            other => {
                return Err(ApiError::bad_request(format!(
                    "unknown multipart field {other:?} (expected image0.., scan, detections, options)"
                )));
            }
        }
    }
    images.sort_by_key(|(index, order, _)| (index.unwrap_or(usize::MAX), *order));
    Ok((req, images.into_iter().map(|(_, _, img)| img).collect()))
}

/// The recognizers' image check (JPEG, PNG or WebP within the size limits), answered as
/// 415 or 413.
fn check_image(state: &AppState, image: &crate::vlm::CameraImage) -> ApiResult<()> {
    crate::vlm::images::check(
        image,
        &image.source,
        state.config.max_body_bytes,
        state.config.max_image_side,
    )
    .map(|_| ())
    .map_err(vlm_error)
}

/// The prepared geometry of a map, reused while its geometry is unchanged (relabels keep
/// it); the flag says whether it was reused.
fn prepared_for(state: &AppState, name: &str, map: &MapDir) -> ApiResult<(Arc<PreparedMap>, bool)> {
    let options = PrepareOptions::default();
    let key = localizer::geometry_key(map, &options);
    if let Some((k, p)) = state.prepared.lock().unwrap().get(name)
        && *k == key
    {
        return Ok((p.clone(), true));
    }
    let p = Arc::new(PreparedMap::new(map, &options)?);
    state
        .prepared
        .lock()
        .unwrap()
        .insert(name.to_string(), (key, p.clone()));
    Ok((p, false))
}

fn run_localization(
    state: &AppState,
    name: &str,
    map: MapDir,
    req: LocalizeRequest,
    recognition: Option<crate::vlm::Recognition>,
    images: Vec<Option<Vec<u8>>>,
) -> ApiResult<Response> {
    let (prepared, reused) = prepared_for(state, name, &map)?;
    let query = Query {
        detections: req.detections,
        scan: req.scan,
        mode: req.mode,
        hypotheses: req.hypotheses.unwrap_or(localizer::DEFAULT_HYPOTHESES),
        seed: req.seed.unwrap_or(0),
        exclude_labels: req.exclude_labels,
        estimator: req.estimator,
        visibility: req.visibility.unwrap_or_default(),
        heatmap_cell_m: Some(
            req.heatmap_cell_m
                .unwrap_or(localizer::DEFAULT_HEATMAP_CELL_M),
        ),
        layers: state.recorder.is_some(),
        ..Default::default()
    };
    let gt = req.ground_truth.map(|g| Pose2::new(g[0], g[1], g[2]));
    let answered = localize_and_explain(&map, &prepared, &query, gt, recognition.as_ref())?;
    let heatmap = answered.result.heatmap.as_ref().map(|h| {
        let Aabb { min, max } = h.extent();
        json!({
            "png": format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(h.to_png_bytes())),
            "extent": [min[0], min[1], max[0], max[1]],
            "cell_m": h.cell_m,
        })
    });
    let mut body = json!(answered.answer);
    let rerun = state.recorder.as_ref().map(|recorder| {
        let id = crate::viz::new_recording_id(&format!("localize-{name}"));
        let target = recorder.target_for(&id);
        let recognizer = recognition
            .as_ref()
            .map_or_else(|| "detections (uploaded)".to_string(), |r| r.describe());
        let recording_id = id.clone();
        // Off the async runtime, on one thread for the whole recording (timelines are
        // thread-local), and after the response: logging never delays the answer.
        std::thread::spawn(move || {
            if let Err(e) = answered.record(&target, &recording_id, &map, &query, images, recognizer) {
                tracing::warn!("recording {recording_id}: {e}");
            }
        });
        json!({
            "recording_id": id,
            "web_viewer": recorder.web_viewer_ports().map(|(grpc, web)| json!({"grpc_port": grpc, "web_port": web})),
        })
    });
    body["heatmap"] = json!(heatmap);
    body["preprocessing_reused"] = json!(reused);
    body["rerun"] = json!(rerun);
    Ok(axum::Json(body).into_response())
}
