//! `POST /api/maps/{name}/localize`: a JSON body or a multipart upload (camera images plus
//! detections, scan, options). In order: the content type (415), admission to the queue
//! (503 with Retry-After, before any of the body is read), the body within its limits
//! (413), the request's caps (422, before anything is computed), the map, recognition
//! within the request's deadline, then the localization on the one worker, cancelled when
//! the deadline passes or the client goes away.

use super::AppState;
use super::error::ApiError;
use super::flow::{on_worker, queue_ticket, request_cancel};
use super::guards::json_or_multipart;
use super::support::{ApiResult, checked_name, load_map, map_dir};
use crate::viz::{LocalizationRecord, record_localization};
use axum::extract::{FromRequest, Multipart, Path, Request, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use base64::Engine;
use serde::Deserialize;
use serde_json::json;
use std::sync::Arc;
use std::time::{Duration, Instant};
use vlgloc_core::Pose2;
use vlgloc_core::answer::localize_and_explain;
use vlgloc_core::geometry::Aabb;
use vlgloc_core::likelihood::Objective;
use vlgloc_core::limits::Cancel;
use vlgloc_core::limits::caps::check_position;
use vlgloc_core::localizer::{self, PrepareOptions, PreparedMap, Query, Search, VisibilityBackend};
use vlgloc_core::map::MapDir;
use vlgloc_core::mcl::estimate::Estimator;
use vlgloc_core::mcl::heatmap::Heatmap;
use vlgloc_core::observation::{Detections, SampleFrame, Scan};

type Shared = Arc<AppState>;

/// Body of `POST /api/maps/{name}/localize` (JSON), or the `options` part of a multipart
/// upload. Only an observation is required.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalizeRequest {
    pub detections: Option<Detections>,
    pub scan: Option<Scan>,
    pub mode: Option<Objective>,
    pub hypotheses: Option<usize>,
    pub seed: Option<u64>,
    #[serde(default)]
    pub exclude_labels: Vec<String>,
    /// `unlabel` (default: the excluded labels' footprints still block the cameras) or
    /// `remove` (they leave the geometry).
    #[serde(default)]
    pub exclude_mode: vlgloc_core::localizer::ExcludeMode,
    /// [x, y, θ] of the true pose, when known: its rays and predicted labels are returned too.
    /// x and y within ±`MAX_COORDINATE_M` (10 km), else 422 naming `ground_truth.x`/`.y`.
    pub ground_truth: Option<[f64; 3]>,
    /// The map's sample frame the observation comes from, if any: a Rerun recording then
    /// shows that frame's camera images (`frames/<frame>/<camera>.jpg`) when none were uploaded.
    pub frame: Option<String>,
    pub estimator: Option<Estimator>,
    /// Refine the answer on the continuous pose in scan and fused modes (default true).
    pub refine: Option<bool>,
    /// Fused mode: compute the scan likelihood of every hypothesis (default false).
    pub exhaustive: Option<bool>,
    /// `sampled` (the paper's, default), `basins` or `branch-and-bound`, as `vlgloc localize
    /// --search`.
    pub search: Option<Search>,
    pub visibility: Option<VisibilityBackend>,
    /// Heatmap cell, metres; at most `--max-heatmap-cells` cells over the map. Default
    /// 0.1 m, or coarser on maps too large for that.
    pub heatmap_cell_m: Option<f64>,
    /// Recognizer for uploaded camera images: `ocr`, `openai` or `replay` (the uploaded
    /// `detections`). Default: the server's configured one (`VLGLOC_RECOGNIZER`, else openai
    /// when `OPENAI_API_KEY` or `VLGLOC_VLM_URL` is set, else ocr) when images arrive
    /// without detections.
    pub recognizer: Option<vlgloc_perception::vlm::BackendKind>,
    /// The extent likelihood's parameters (`{"enabled", "tolerance_deg", "rays_per_camera",
    /// "rays_per_label"}`, each optional), used when the detections say where in the image
    /// each label is; `{"enabled": false}` scores the labels only, as in the paper.
    pub extent: Option<vlgloc_core::likelihood::extent::ExtentParams>,
    /// Ask the openai recognizer for each label's extent too (default: the server's
    /// `VLGLOC_VLM_EXTENTS`).
    pub vlm_extents: Option<bool>,
}

pub(super) async fn localize(
    State(state): State<Shared>,
    Path(name): Path<String>,
    request: Request,
) -> ApiResult<Response> {
    let is_multipart = json_or_multipart(request.headers())?;
    map_dir(&state, &name)?;

    // Admission control before any of the body is read: a bounded number of
    // localizations in flight, the rest refused at once.
    let ticket = queue_ticket(&state)?;
    // Dropping this future (deadline, client gone) cancels the work it started.
    let cancel = request_cancel(&state, &request);
    let cancel_on_drop = cancel.on_drop();

    let limits = &state.config.limits;
    let (mut req, images): (LocalizeRequest, Vec<vlgloc_perception::vlm::CameraImage>) =
        if is_multipart {
            let multipart = Multipart::from_request(request, &state)
                .await
                .map_err(|e| ApiError::bad_request(e.to_string()))?;
            read_multipart(&state, multipart).await?
        } else {
            let bytes = axum::body::to_bytes(request.into_body(), limits.max_json_bytes)
                .await
                .map_err(|_| {
                    ApiError::too_large(format!(
                        "a JSON localize request may have at most {} bytes (--max-json-bytes)",
                        limits.max_json_bytes
                    ))
                })?;
            let req = serde_json::from_slice(&bytes)
                .map_err(|e| ApiError::bad_request(format!("localize request: {e}")))?;
            (req, vec![])
        };
    // Every cap is checked before the map is loaded or anything allocated.
    query_for(&req, &state, &cancel).check_limits()?;
    if let Some(g) = &req.ground_truth {
        check_position("ground_truth", g[0], g[1]).map_err(ApiError::invalid)?;
    }
    if let Some(c) = req.heatmap_cell_m {
        Heatmap::check_cell(c)?;
    }
    let (map, _) = load_map(&state, &name).await?;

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
    // Recognition holds a queue ticket but not the worker: it waits on the network or on
    // Tesseract, not on the localization cores.
    let deadline = cancel
        .deadline()
        .unwrap_or_else(|| std::time::Instant::now() + state.config.limits.request_timeout);
    let recognition = recognize_uploads(&map, &mut req, images, deadline).await?;
    let (state2, cancel2) = (state.clone(), cancel.clone());
    let answered = on_worker(&state, ticket, move || {
        run_localization(&state2, &name, map, req, recognition, image_bytes, cancel2)
    })
    .await?;
    cancel_on_drop.disarm();
    match answered {
        Err(_) if cancel.is_cancelled() => Err(deadline_exceeded(&state)),
        other => other,
    }
}

fn deadline_exceeded(state: &AppState) -> ApiError {
    ApiError::busy(
        "deadline_exceeded",
        format!(
            "the localization did not finish within {} s (--request-timeout) and was stopped",
            state.config.limits.request_timeout.as_secs_f64()
        ),
        2,
    )
}

/// The query a request asks for, within the server's limits and cancelled by `cancel`.
/// The heatmap cell is resolved against the map later (see [`run_localization`]).
fn query_for(req: &LocalizeRequest, state: &AppState, cancel: &Cancel) -> Query {
    Query {
        detections: req.detections.clone(),
        scan: req.scan.clone(),
        objective: req.mode,
        hypotheses: req.hypotheses.unwrap_or(localizer::DEFAULT_HYPOTHESES),
        seed: req.seed.unwrap_or(0),
        exclude_labels: req.exclude_labels.clone(),
        exclude_mode: req.exclude_mode,
        estimator: req.estimator,
        visibility: req.visibility.unwrap_or_default(),
        heatmap_cell_m: req.heatmap_cell_m,
        extent: req.extent.unwrap_or_default(),
        layers: state.recorder.is_some(),
        refine: req.refine.unwrap_or(true),
        exhaustive: req.exhaustive.unwrap_or(false),
        search: req.search.unwrap_or_default(),
        limits: state.config.limits.clone(),
        cancel: cancel.clone(),
        ..Default::default()
    }
}

/// Run the recognizer on uploaded images when they came without detections, or when a
/// recognizer was asked for; the request's detections become its answer. Everything
/// happens before `deadline`.
pub(super) async fn recognize_uploads(
    map: &MapDir,
    req: &mut LocalizeRequest,
    images: Vec<vlgloc_perception::vlm::CameraImage>,
    deadline: Instant,
) -> ApiResult<Option<vlgloc_perception::vlm::Recognition>> {
    use vlgloc_perception::vlm::{
        BackendKind, RecognitionRequest, RecognizerConfig, replay::ReplayRecognizer,
    };
    if images.is_empty() && req.recognizer.is_none() {
        return Ok(None);
    }
    if req.detections.is_some() && req.recognizer.is_none() {
        // Recorded detections sent with the images: use them (as before).
        return Ok(None);
    }
    let mut config = RecognizerConfig::from_env().map_err(|e| vlm_error(e, None))?;
    if let Some(b) = req.recognizer {
        config.backend = b;
    }
    if let Some(e) = req.vlm_extents {
        config.openai.extents = e;
    }
    // The recognizer's own deadline ends a moment before the request's, so that its
    // timeout error (which says what happened) is what the client gets.
    let remaining = deadline.saturating_duration_since(Instant::now());
    let budget = remaining
        .saturating_sub(Duration::from_secs(1))
        .max(Duration::from_millis(100));
    config.openai.deadline = config.openai.deadline.min(budget);
    config.ocr.timeout = config.ocr.timeout.min(budget);
    let endpoint = Some(config.openai.clone());
    let request =
        RecognitionRequest::for_map(&map.footprints, &map.rig, images, &req.exclude_labels)
            .map_err(|e| vlm_error(e, endpoint.as_ref()))?;
    let recognition = if config.backend == BackendKind::Replay {
        let detections = req.detections.clone().ok_or_else(|| {
            ApiError::invalid(
                "the replay recognizer replays the uploaded detections: send a `detections` part",
            )
        })?;
        let r = ReplayRecognizer {
            source: "detections".into(),
            detections,
            unmatched: vec![],
        };
        vlgloc_perception::vlm::Recognizer::recognize(&r, &request).await
    } else {
        if request.images.is_empty() {
            return Err(ApiError::invalid(format!(
                "the {} recognizer needs the camera images: send image0..image{} (rig order)",
                config.backend.as_str(),
                map.rig.cameras.len().saturating_sub(1)
            )));
        }
        let recognizer = config
            .build()
            .map_err(|e| vlm_error(e, endpoint.as_ref()))?;
        recognizer.recognize(&request).await
    }
    .map_err(|e| vlm_error(e, endpoint.as_ref()))?;
    req.detections = Some(recognition.detections());
    Ok(Some(recognition))
}

/// A recognizer error for the client: its status and kind, and a message without the
/// endpoint's address (which may be an internal host) or any key.
fn vlm_error(
    e: vlgloc_perception::vlm::VlmError,
    endpoint: Option<&vlgloc_perception::vlm::OpenAiConfig>,
) -> ApiError {
    let status = StatusCode::from_u16(e.http_status()).unwrap_or(StatusCode::BAD_GATEWAY);
    let mut detail = e.to_string();
    if let Some(cfg) = endpoint {
        detail = cfg.redact_endpoint(&detail);
        if let Some(key) = &cfg.api_key {
            detail = key.redact(&detail);
        }
    }
    ApiError::new(status, e.kind(), detail)
}

async fn read_multipart(
    state: &AppState,
    mp: Multipart,
) -> ApiResult<(LocalizeRequest, Vec<vlgloc_perception::vlm::CameraImage>)> {
    let upload = read_upload(state, mp).await?;
    let mut req = match &upload.options {
        Some(text) => serde_json::from_str::<LocalizeRequest>(text)
            .map_err(|e| ApiError::bad_request(format!("options: {e}")))?,
        None => LocalizeRequest::default(),
    };
    req.detections = upload.detections.or(req.detections);
    req.scan = upload.scan.or(req.scan);
    Ok((req, upload.images))
}

/// The parts of a multipart upload: the `options` JSON (left to the route to parse), the
/// `detections` and `scan` parts, and the camera images in rig order.
pub(super) struct Upload {
    pub options: Option<String>,
    pub detections: Option<Detections>,
    pub scan: Option<Scan>,
    pub images: Vec<vlgloc_perception::vlm::CameraImage>,
}

/// Read a multipart upload (image0..imageN, detections, scan, options) within the limits:
/// the localize route's, and a tracking session's frames.
pub(super) async fn read_upload(state: &AppState, mut mp: Multipart) -> ApiResult<Upload> {
    let limits = &state.config.limits;
    let max_parts = limits.max_cameras + 3;
    let mut upload = Upload {
        options: None,
        detections: None,
        scan: None,
        images: vec![],
    };
    let mut images: Vec<(Option<usize>, usize, vlgloc_perception::vlm::CameraImage)> = vec![];
    let mut parts = 0;
    while let Some(mut field) = mp
        .next_field()
        .await
        .map_err(|e| ApiError::bad_request(e.to_string()))?
    {
        parts += 1;
        if parts > max_parts {
            return Err(ApiError::invalid(format!(
                "an upload may have at most {max_parts} parts: image0..image{} (--max-cameras), detections, scan, options",
                limits.max_cameras - 1
            )));
        }
        let name: String = field.name().unwrap_or_default().chars().take(64).collect();
        let is_image = name.starts_with("image");
        let max = if is_image {
            limits.max_image_bytes
        } else {
            limits.max_json_bytes
        };
        let mut bytes = Vec::new();
        while let Some(chunk) = field
            .chunk()
            .await
            .map_err(|e| ApiError::too_large(e.to_string()))?
        {
            if bytes.len() + chunk.len() > max {
                let flag = if is_image {
                    "--max-image-bytes"
                } else {
                    "--max-json-bytes"
                };
                return Err(ApiError::too_large(format!(
                    "multipart part {name:?} is larger than {max} bytes ({flag})"
                )));
            }
            bytes.extend_from_slice(&chunk);
        }
        let text = || {
            std::str::from_utf8(&bytes).map_err(|_| {
                ApiError::bad_request(format!("multipart part {name:?} must be UTF-8 JSON"))
            })
        };
        match name.as_str() {
            "options" => upload.options = Some(text()?.to_string()),
            "detections" => {
                upload.detections = Some(Detections::from_json_str(text()?, "detections")?)
            }
            "scan" => upload.scan = Some(Scan::from_json_str(text()?, "scan")?),
            n if is_image => {
                let image = vlgloc_perception::vlm::CameraImage::new(n, bytes);
                check_image(state, &image)?;
                // image0, image1, … in rig order (plain `image` parts keep upload order).
                let index = n["image".len()..].parse::<usize>().ok();
                let order = images.len();
                images.push((index, order, image));
            }
            other => {
                return Err(ApiError::bad_request(format!(
                    "unknown multipart part {other:?} (expected image0.., scan, detections, options)"
                )));
            }
        }
    }
    images.sort_by_key(|(index, order, _)| (index.unwrap_or(usize::MAX), *order));
    upload.images = images.into_iter().map(|(_, _, img)| img).collect();
    Ok(upload)
}

/// The recognizers' image check (JPEG, PNG or WebP within the size limits), answered as
/// 415 or 413.
fn check_image(state: &AppState, image: &vlgloc_perception::vlm::CameraImage) -> ApiResult<()> {
    vlgloc_perception::vlm::images::check(
        image,
        &image.source,
        state.config.limits.max_image_bytes,
        state.config.limits.max_image_side,
    )
    .map(|_| ())
    .map_err(|e| vlm_error(e, None))
}

/// The prepared geometry of a map, reused while its geometry is unchanged (relabels keep
/// it); the flag says whether it was reused. With footprints `removed` (exclude mode
/// `remove`) it is kept beside the full one, one such variant per map.
pub(super) fn prepared_for(
    state: &AppState,
    name: &str,
    map: &MapDir,
    removed: &[vlgloc_core::map::FootprintIndex],
) -> ApiResult<(Arc<PreparedMap>, bool)> {
    use std::hash::{Hash, Hasher};
    let options = PrepareOptions::default();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    localizer::geometry_key(map, &options).hash(&mut h);
    removed.hash(&mut h);
    let key = h.finish();
    let slot = if removed.is_empty() {
        name.to_string()
    } else {
        format!("{name}\u{0}remove")
    };
    if let Some(p) = state.prepared.get(&slot, key) {
        return Ok((p, true));
    }
    let p = prepared_from_disk_or_built(state, map, &options, removed)?;
    state.prepared.insert(&slot, key, p.clone());
    Ok((p, false))
}

/// A map missing from memory: read from the disk cache when it has it, else built and
/// written there on a thread of its own (the request does not wait for the write).
fn prepared_from_disk_or_built(
    state: &AppState,
    map: &MapDir,
    options: &PrepareOptions,
    removed: &[vlgloc_core::map::FootprintIndex],
) -> vlgloc_core::Result<Arc<PreparedMap>> {
    let Some(store) = &state.config.prepared_store else {
        return Ok(Arc::new(PreparedMap::with_removed(map, options, removed)?));
    };
    let (loaded, report) = store.load(map, options, removed);
    for w in &report.warnings {
        tracing::warn!("{w}");
    }
    if let Some(p) = loaded {
        tracing::info!(path = %report.path.display(), "prepared map read from the disk cache");
        return Ok(Arc::new(p));
    }
    let built = Arc::new(PreparedMap::with_removed(map, options, removed)?);
    let (store, path, written) = (store.clone(), report.path, built.clone());
    std::thread::spawn(move || {
        if let Err(e) = store.save(&path, &written) {
            tracing::warn!("the prepared map was not cached: {e}");
        }
    });
    Ok(built)
}

/// The localization log's record of an answer.
fn log_record(
    a: &vlgloc_core::answer::LocalizationAnswer,
    frame: Option<&str>,
) -> vlgloc_eval::advisor::LogRecord {
    vlgloc_eval::advisor::LogRecord {
        t: vlgloc_eval::advisor::log::now(),
        source: "server".into(),
        map: a.map.clone(),
        frame: frame.map(str::to_string),
        exclude_labels: a.exclude_labels.clone(),
        error_m: a.error_m,
        cameras: a
            .cameras
            .iter()
            .map(|c| vlgloc_eval::advisor::log::CameraLog {
                recognized: c.recognized.clone(),
                unmatched: c.unmatched.clone(),
                excluded: c.excluded.clone(),
                predicted_at_estimate: c.predicted_at_estimate.clone(),
                predicted_at_ground_truth: c.predicted_at_ground_truth.clone(),
            })
            .collect(),
    }
}

fn run_localization(
    state: &AppState,
    name: &str,
    map: MapDir,
    req: LocalizeRequest,
    recognition: Option<vlgloc_perception::vlm::Recognition>,
    images: Vec<Option<Vec<u8>>>,
    cancel: Cancel,
) -> ApiResult<Response> {
    let removed =
        localizer::removed_footprints(&map.footprints, &req.exclude_labels, req.exclude_mode)?;
    let (prepared, reused) = prepared_for(state, name, &map, &removed)?;
    cancel.check("the localization")?;
    let mut query = query_for(&req, state, &cancel);
    // The default cell, coarser on maps too large for it; a requested one is checked.
    query.heatmap_cell_m = Some(req.heatmap_cell_m.unwrap_or_else(|| {
        localizer::DEFAULT_HEATMAP_CELL_M.max(Heatmap::smallest_cell(
            prepared.bounds,
            state.config.limits.max_heatmap_cells,
        ))
    }));
    let gt = req.ground_truth.map(|g| Pose2::new(g[0], g[1], g[2]));
    let answered = localize_and_explain(&map, &prepared, &query, gt, recognition.as_ref())?;
    if state.config.log_localizations {
        // Opt-in evidence for the advisor's confusion model; a failed append is reported,
        // never an error of the localization.
        let record = log_record(&answered.answer, req.frame.as_deref());
        if let Err(e) = state.localization_log(name, &map.dir).append(&record) {
            tracing::warn!("localization log of {name}: {e}");
        }
    }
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
        // thread-local), and after the response: logging never delays the answer. At
        // most `max_recordings` at once; beyond, the run is not recorded.
        let recorded = state.recording_slots.spawn(&id, move || {
            let record = LocalizationRecord::of(&answered, &map, &query, images, recognizer);
            if let Err(e) = record_localization(&target, &recording_id, &record) {
                tracing::warn!("recording {recording_id}: {e}");
            }
        });
        if !recorded {
            tracing::warn!(
                "recording {id} skipped: {} recordings are being written (--max-recordings)",
                state.config.limits.max_recordings
            );
            return json!({
                "recording_id": null,
                "skipped": format!("not recorded: {} recordings were being written (--max-recordings)", state.config.limits.max_recordings),
            });
        }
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
