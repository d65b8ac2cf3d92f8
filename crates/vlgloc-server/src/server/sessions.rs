//! Tracking sessions, one per robot: `POST /api/maps/{name}/sessions` opens one,
//! `POST …/sessions/{id}/frames` follows the robot through one more frame, `GET` summarises
//! it, `DELETE` closes it. The math is [`vlgloc_core::localizer::tracker`]'s; this file only
//! parses, checks the caps and moves data. The store and its bounds are
//! [`super::session_store`].
//!
//! - A session's body is a [`SessionRequest`], the type `vlgloc track` builds from its flags,
//!   converted into the tracker's options by the same library call; an unknown field, or
//!   one of the wrong kind, is a 422 that names it. The caps on particles and names are the
//!   server's ([`within_caps`]).
//! - Creating a session and every frame take a place in the queue of CPU-heavy work and run
//!   on the one worker ([`super::flow`]), as localizations do: 503 with Retry-After when the
//!   queue is full; 503 also when the store is at `--max-sessions` or
//!   `--max-session-particles` (a session reserves its particles and its recovery
//!   proposals). Both are stopped at the request's deadline, or when its client leaves, with
//!   nothing applied: a frame leaves the session as it was, a creation leaves no session
//!   (it is opened only in the poll that answers its client) and no reservation.
//! - A frame may carry `seq`, its index in the session: the next index is stepped; the last
//!   one, with the same `id` and `t`, is a repeat, answered with the answer it got and not
//!   stepped again (a client resends a frame whose answer it lost); any other is a 409
//!   `frame_out_of_order` with `expected_seq`. Without `seq` every frame is stepped.
//! - No handler waits for a step: the filter is locked only on the worker, and a summary
//!   reads a copy the step updates at its end.
//! - A frame carries detections, camera images (a multipart upload, recognized by the
//!   configured recognizer exactly as for `POST …/localize`) and/or a scan, with the
//!   robot's odometry pose and time. Without `t` the time is the seconds since the
//!   session was created. Odometry and time may arrive as numbers, `null` or the strings
//!   `"NaN"`, `"inf"`: the library refuses non-finite values and time going back with a
//!   422 that names the frame and field, and a frame without odometry is predicted with the
//!   library's inflated noise and a warning.
//! - A session keeps the map it was created on (footprints, rig, prepared geometry) for
//!   its whole life. When the map is saved meanwhile, frames are still answered on the
//!   session's map, with `map_changed: true` and a warning: open a new session to track on
//!   the new map.
//! - An unknown, deleted or expired session answers 404; `error` says which
//!   (`session_not_found`, `session_expired`).

use super::AppState;
use super::error::ApiError;
use super::flow::{on_worker, queue_ticket, request_cancel};
use super::guards::{is_json, json_or_multipart, media_type, unsupported_media_type};
use super::localize::{LocalizeRequest, prepared_for, read_upload, recognize_uploads};
use super::session_store::{
    Closed, Full, LastFrame, Lookup, Replay, Reservation, Session, Summary, Unavailable,
};
use super::support::{ApiResult, load_map, map_dir};
use axum::body::Bytes;
use axum::extract::{FromRequest, Multipart, Path, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde_json::{Map, Value, json};
use serde_path_to_error::Segment;
use std::sync::Arc;
use vlgloc_core::Pose2;
use vlgloc_core::answer::ros::{PoseWithCovarianceStamped, RosTime};
use vlgloc_core::likelihood::Objective;
use vlgloc_core::limits::{Cancel, Limits};
use vlgloc_core::localizer::session_request::DEFAULT_PARTICLES;
use vlgloc_core::localizer::{
    Query, SessionRequest, TrackFrame, TrackStep, TrackingOptions, TrackingSession,
    VisionLikelihood,
};
use vlgloc_core::mcl::covariance::ELLIPSE_SIGMAS;
use vlgloc_core::mcl::particle_filter::RecoveryParams;
use vlgloc_core::observation::{Detections, Scan};

type Shared = Arc<AppState>;

/// Particles returned with a frame unless `particles_max` says otherwise, and the most.
pub const DEFAULT_PARTICLES_RETURNED: usize = 2_000;
pub const MAX_PARTICLES_RETURNED: usize = 20_000;

/// A JSON object's members, each taken at most once; what is left over is unknown.
struct Fields(Map<String, Value>);

impl Fields {
    fn parse(bytes: &[u8], what: &str) -> ApiResult<Fields> {
        if bytes.iter().all(|b| b.is_ascii_whitespace()) {
            return Ok(Fields(Map::new()));
        }
        match serde_json::from_slice::<Value>(bytes) {
            Ok(Value::Object(m)) => Ok(Fields(m)),
            Ok(_) => Err(ApiError::bad_request(format!(
                "{what}: the body must be a JSON object"
            ))),
            Err(e) => Err(ApiError::bad_request(format!("{what}: {e}"))),
        }
    }

    /// Member `name` as a `T`, or 422 naming it.
    fn take<T: DeserializeOwned>(&mut self, name: &str) -> ApiResult<Option<T>> {
        match self.0.remove(name) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => serde_json::from_value(v)
                .map(Some)
                .map_err(|e| ApiError::invalid(format!("field `{name}`: {e}"))),
        }
    }

    fn take_raw(&mut self, name: &str) -> Option<Value> {
        self.0.remove(name).filter(|v| !v.is_null())
    }

    /// 422 naming the first member nobody took.
    fn finish(self, expected: &str) -> ApiResult<()> {
        match self.0.keys().next() {
            Some(k) => Err(ApiError::invalid(format!(
                "unknown field `{}` (expected {expected})",
                k.chars().take(64).collect::<String>()
            ))),
            None => Ok(()),
        }
    }
}

/// A number as sent: a JSON number, or `null` / `"NaN"` / `"inf"` (which the library then
/// refuses as not finite, saying where).
fn lenient_number(v: &Value, what: &str) -> ApiResult<f64> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .ok_or_else(|| ApiError::invalid(format!("{what}: {n} is not a number"))),
        Value::Null => Ok(f64::NAN),
        Value::String(s) => s.trim().parse::<f64>().map_err(|_| {
            ApiError::invalid(format!(
                "{what}: expected a number, got the string {:?}",
                s.chars().take(32).collect::<String>()
            ))
        }),
        other => Err(ApiError::invalid(format!(
            "{what}: expected a number, got {}",
            kind(other)
        ))),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// `{x, y, theta}` or `[x, y, theta]`, each number lenient.
fn lenient_pose(v: &Value, what: &str) -> ApiResult<Pose2> {
    let parts: Vec<(String, &Value)> = match v {
        Value::Object(m) => {
            if let Some(k) = m
                .keys()
                .find(|k| !matches!(k.as_str(), "x" | "y" | "theta"))
            {
                return Err(ApiError::invalid(format!(
                    "{what}: unknown member `{}` (expected x, y, theta)",
                    k.chars().take(32).collect::<String>()
                )));
            }
            let mut out = vec![];
            for k in ["x", "y", "theta"] {
                let v = m
                    .get(k)
                    .ok_or_else(|| ApiError::invalid(format!("{what}: missing `{k}`")))?;
                out.push((format!("{what}.{k}"), v));
            }
            out
        }
        Value::Array(a) if a.len() == 3 => a
            .iter()
            .enumerate()
            .map(|(i, v)| (format!("{what}[{i}]"), v))
            .collect(),
        other => {
            return Err(ApiError::invalid(format!(
                "{what}: expected {{\"x\", \"y\", \"theta\"}} or [x, y, theta], got {}",
                kind(other)
            )));
        }
    };
    let n: Vec<f64> = parts
        .iter()
        .map(|(w, v)| lenient_number(v, w))
        .collect::<ApiResult<_>>()?;
    Ok(Pose2::new(n[0], n[1], n[2]))
}

fn finite_pose(v: &Value, what: &str) -> ApiResult<Pose2> {
    let p = lenient_pose(v, what)?;
    if !p.is_finite() {
        return Err(ApiError::invalid(format!(
            "{what}: ({}, {}, {}) is not finite",
            p.x, p.y, p.theta
        )));
    }
    Ok(p)
}

/// The request's body within `--max-json-bytes`.
async fn json_body(state: &AppState, request: Request, what: &str) -> ApiResult<Vec<u8>> {
    let max = state.config.limits.max_json_bytes;
    axum::body::to_bytes(request.into_body(), max)
        .await
        .map(|b| b.to_vec())
        .map_err(|_| {
            ApiError::too_large(format!(
                "a JSON {what} may have at most {max} bytes (--max-json-bytes)"
            ))
        })
}

/// `POST /api/maps/{name}/sessions`: the body as a [`SessionRequest`], within the server's
/// caps, converted into the tracker's options on the map's terms (the library's
/// [`SessionRequest::tracking_options`], as `vlgloc track`'s), the particles and recovery
/// proposals reserved, the session built on the worker and stopped at the request's
/// deadline.
pub(super) async fn create(
    State(state): State<Shared>,
    Path(name): Path<String>,
    request: Request,
) -> ApiResult<Response> {
    let media = media_type(request.headers());
    if media.is_some() && !media.as_deref().is_some_and(is_json) {
        return Err(unsupported_media_type(media.as_deref(), "application/json"));
    }
    map_dir(&state, &name)?;
    let ticket = queue_ticket(&state)?;
    // Dropping this future (deadline, client gone) stops the creation it started.
    let cancel = request_cancel(&state, &request);
    let cancel_on_drop = cancel.on_drop();
    let mut req = session_request(&json_body(&state, request, "session request").await?)?;
    within_caps(&mut req, &state.config.limits)?;
    let (map, version) = load_map(&state, &name).await?;
    let options = req.tracking_options(map.occupancy.is_some())?;
    let reservation = reserve(&state, options.filter.most_poses())?;
    let (state2, name2, options2, cancel2) =
        (state.clone(), name.clone(), options.clone(), cancel.clone());
    let built = on_worker(&state, ticket, move || -> ApiResult<_> {
        let (prepared, _) = prepared_for(&state2, &name2, &map, &[])?;
        let method = options2.objective.method_name();
        let tracking = TrackingSession::new(&map.footprints, prepared, options2, &cancel2)?;
        Ok((
            reservation,
            Session::new(tracking, Arc::new(map), version, method),
        ))
    })
    .await?;
    cancel_on_drop.disarm();
    let (reservation, session) = match built {
        Err(_) if cancel.is_cancelled() => return Err(deadline_exceeded(&state, "creation")),
        other => other?,
    };
    // Opened here, in the poll that answers, not on the worker: a creation whose client is
    // gone (its deadline passed, it disconnected) is dropped with its reservation, and no
    // session stays open that nobody has the id of.
    let id = state.sessions.insert(reservation, &name, session);
    let body = created(&state, &name, &id, &options);
    Ok((StatusCode::CREATED, axum::Json(body)).into_response())
}

/// 503: the request's deadline passed (or its client left) and its work was stopped, with
/// nothing applied.
fn deadline_exceeded(state: &AppState, what: &str) -> ApiError {
    ApiError::busy(
        "deadline_exceeded",
        format!(
            "the tracking session's {what} did not finish within {} s (--request-timeout) and was stopped; nothing was applied",
            state.config.limits.request_timeout.as_secs_f64()
        ),
        2,
    )
}

/// A session request's body as a [`SessionRequest`]: 400 unless it is a JSON object (an
/// empty body is `{}`); 422 naming the field that is unknown or not what it should be.
pub fn session_request(bytes: &[u8]) -> ApiResult<SessionRequest> {
    let Fields(members) = Fields::parse(bytes, "session request")?;
    serde_path_to_error::deserialize(Value::Object(members))
        .map_err(|e| ApiError::invalid(naming_the_field(&e)))
}

/// serde's message, after the field it is about: `field `particles`: invalid type: …`. An
/// unknown field is named in the message itself, after the object it was found in
/// (`field `start`: unknown field `sigma`, expected `pose` or `covariance``).
fn naming_the_field(e: &serde_path_to_error::Error<serde_json::Error>) -> String {
    let message = e.inner().to_string();
    let mut segments: Vec<&Segment> = e.path().iter().collect();
    if message.starts_with("unknown field") {
        segments.pop();
    }
    let mut at = String::new();
    for s in segments {
        if !at.is_empty() && !matches!(s, Segment::Seq { .. }) {
            at.push('.');
        }
        at.push_str(&s.to_string());
    }
    let detail = if at.is_empty() {
        message
    } else {
        format!("field `{at}`: {message}")
    };
    // The message echoes what was sent; an unknown name may be long.
    const MAX_CHARS: usize = 512;
    if detail.chars().count() > MAX_CHARS {
        detail.chars().take(MAX_CHARS).chain(['…']).collect()
    } else {
        detail
    }
}

/// The server's caps on a request, and its defaults within them: `particles` and
/// `recovery_proposals` together at most `--max-session-particles` and `--max-hypotheses`
/// (a lost filter scores its proposals beside its particles), each the library's default
/// when it fits, else what is left; the excluded labels within `--max-names` and
/// `--max-label-chars`.
pub fn within_caps(req: &mut SessionRequest, limits: &Limits) -> ApiResult<()> {
    let per_session = limits.max_session_particles.min(limits.max_hypotheses);
    let particles = *req
        .particles
        .get_or_insert(DEFAULT_PARTICLES.min(per_session));
    if particles == 0 || particles > per_session {
        return Err(ApiError::invalid(format!(
            "field `particles`: {particles}; it must be 1..={per_session} (--max-session-particles, --max-hypotheses)"
        )));
    }
    let room = per_session - particles;
    let proposals = *req
        .recovery_proposals
        .get_or_insert(RecoveryParams::default().proposals.min(room));
    if proposals > room {
        return Err(ApiError::invalid(format!(
            "field `recovery_proposals`: {proposals}; with {particles} particles it must be 0..={room}: a session's particles and recovery proposals together at most {per_session} (--max-session-particles, --max-hypotheses)"
        )));
    }
    if let Some(labels) = &req.exclude_labels {
        limits
            .check_names("field `exclude_labels`", labels)
            .map_err(ApiError::invalid)?;
    }
    Ok(())
}

/// A place in the store for a session of `particles` poses (particles and recovery
/// proposals), or 503 saying which bound is full.
fn reserve(state: &AppState, particles: usize) -> ApiResult<Reservation> {
    state.sessions.reserve(particles).map_err(|full| {
        let retry = state.sessions.idle_timeout().as_secs().clamp(1, 60) as u32;
        let detail = match full {
            Full::Count { max } => format!(
                "{max} tracking sessions are open (--max-sessions); close one (DELETE …/sessions/{{id}}) or wait for one to expire"
            ),
            Full::Particles { max, reserved } => format!(
                "the open tracking sessions hold {reserved} of {max} particles and recovery proposals (--max-session-particles); {particles} more do not fit: ask for fewer particles or proposals, close a session or wait for one to expire"
            ),
        };
        ApiError::busy("too_many_sessions", detail, retry)
    })
}

/// The 201's body: the session's id and what it was opened with, defaults resolved.
fn created(state: &AppState, name: &str, id: &str, o: &TrackingOptions) -> Value {
    // What weighs the detections (null for the scan alone).
    let vision_likelihood =
        (o.objective != Objective::Scan).then(|| o.resolved_vision_likelihood());
    // The camera model's temperature, when it weighs the detections.
    let detection_temperature =
        (vision_likelihood == Some(VisionLikelihood::Detection)).then_some(o.detection_temperature);
    json!({
        "id": id,
        "map": name,
        "method": o.objective.method_name(),
        "particles": o.filter.max_particles,
        "min_particles": o.filter.min_particles,
        "motion_noise": o.filter.motion,
        "recovery_proposals": o.filter.recovery.proposals,
        "vision_likelihood": vision_likelihood,
        "detection_temperature": detection_temperature,
        "start": o.start.map(|(pose, covariance)| json!({"pose": pose, "covariance": covariance})),
        "expires_after_s": state.sessions.idle_timeout().as_secs_f64(),
    })
}

/// The open session `id` of map `name`, or 404 saying why not.
fn open_session(state: &AppState, name: &str, id: &str) -> ApiResult<Arc<Session>> {
    let shown: String = id.chars().take(64).collect();
    match state.sessions.get(name, id) {
        Lookup::Open(s) => Ok(s),
        Lookup::Closed(Closed::Expired) => Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "session_expired",
            format!(
                "tracking session {shown:?} expired: it received no frame for {} s (--session-idle-timeout); create a new one",
                state.sessions.idle_timeout().as_secs_f64()
            ),
        )),
        Lookup::Closed(Closed::Deleted) => Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "session_not_found",
            format!("tracking session {shown:?} was closed; create a new one"),
        )),
        Lookup::Unknown => Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "session_not_found",
            format!("map {name:?} has no tracking session {shown:?}"),
        )),
    }
}

/// One frame as the request gave it.
struct FrameRequest {
    /// The frame's index in the session, to recognise a repeat (see [`repeat_of`]).
    seq: Option<u64>,
    id: Option<String>,
    t: Option<f64>,
    odometry: Option<Pose2>,
    detections: Option<Detections>,
    scan: Option<Scan>,
    ground_truth: Option<Pose2>,
    particles_max: usize,
    recognizer: Option<vlgloc_perception::vlm::BackendKind>,
}

fn frame_request(
    mut f: Fields,
    upload: Option<(Option<Detections>, Option<Scan>)>,
) -> ApiResult<FrameRequest> {
    let seq: Option<u64> = f.take("seq")?;
    let id: Option<String> = f.take("id")?;
    if let Some(id) = &id
        && (id.is_empty() || id.chars().count() > 128)
    {
        return Err(ApiError::invalid("field `id`: 1 to 128 characters"));
    }
    let t = f
        .take_raw("t")
        .map(|v| lenient_number(&v, "field `t`"))
        .transpose()?;
    let odometry = f
        .take_raw("odometry")
        .map(|v| lenient_pose(&v, "field `odometry`"))
        .transpose()?;
    let json_text = |v: Value| serde_json::to_string(&v).unwrap_or_default();
    let detections = f
        .take_raw("detections")
        .map(|v| Detections::from_json_str(&json_text(v), "field `detections`"))
        .transpose()?;
    let scan = f
        .take_raw("scan")
        .map(|v| Scan::from_json_str(&json_text(v), "field `scan`"))
        .transpose()?;
    let ground_truth = f
        .take_raw("ground_truth")
        .map(|v| finite_pose(&v, "field `ground_truth`"))
        .transpose()?;
    // Issue 33: positions f32 poses keep to 1 mm (non-finite odometry is the library's).
    for (field, pose) in [("odometry", &odometry), ("ground_truth", &ground_truth)] {
        if let Some(p) = pose {
            vlgloc_core::limits::caps::check_position(field, p.x, p.y)
                .map_err(ApiError::invalid)?;
        }
    }
    let particles_max: Option<usize> = f.take("particles_max")?;
    let particles_max = particles_max.unwrap_or(DEFAULT_PARTICLES_RETURNED);
    if particles_max > MAX_PARTICLES_RETURNED {
        return Err(ApiError::invalid(format!(
            "field `particles_max`: {particles_max}; at most {MAX_PARTICLES_RETURNED}"
        )));
    }
    let recognizer = f.take("recognizer")?;
    f.finish("seq, id, t, odometry, detections, scan, ground_truth, particles_max, recognizer")?;
    let (detections, scan) = match upload {
        Some((d, s)) => (d.or(detections), s.or(scan)),
        None => (detections, scan),
    };
    Ok(FrameRequest {
        seq,
        id,
        t,
        odometry,
        detections,
        scan,
        ground_truth,
        particles_max,
        recognizer,
    })
}

/// `POST /api/maps/{name}/sessions/{id}/frames`: a JSON frame, or a multipart upload of
/// camera images (`image0..`) with the frame's JSON in an `options` part. The step runs on
/// the worker and is stopped, with nothing applied, when the request's deadline passes or
/// its client leaves; with `seq`, a repeat of the last frame is answered again, not applied
/// again ([`repeat_of`]).
pub(super) async fn frame(
    State(state): State<Shared>,
    Path((name, id)): Path<(String, String)>,
    request: Request,
) -> ApiResult<Response> {
    let is_multipart = json_or_multipart(request.headers())?;
    map_dir(&state, &name)?;
    let session = open_session(&state, &name, &id)?;
    let ticket = queue_ticket(&state)?;
    // Dropping this future (deadline, client gone) stops the step it started.
    let cancel = request_cancel(&state, &request);
    let cancel_on_drop = cancel.on_drop();
    let req = read_frame(&state, request, is_multipart, &session, &cancel).await?;
    let (state2, id2, cancel2) = (state.clone(), id.clone(), cancel.clone());
    let answered = on_worker(&state, ticket, move || {
        step(&state2, &name, &id2, &session, req, &cancel2)
    })
    .await?;
    cancel_on_drop.disarm();
    let (body, repeat) = match answered {
        Err(_) if cancel.is_cancelled() => return Err(deadline_exceeded(&state, "frame")),
        other => other?,
    };
    state.sessions.touch(&id);
    let mut response = (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        )],
        body,
    )
        .into_response();
    if repeat {
        response
            .headers_mut()
            .insert("x-frame-repeat", HeaderValue::from_static("true"));
    }
    Ok(response)
}

/// The frame as the request gives it, within the localize route's caps on detections and
/// scans, its camera images recognized by the configured recognizer (on the session's map,
/// which never needs the filter's lock).
async fn read_frame(
    state: &AppState,
    request: Request,
    is_multipart: bool,
    session: &Session,
    cancel: &Cancel,
) -> ApiResult<FrameRequest> {
    let (mut req, images) = if is_multipart {
        let multipart = Multipart::from_request(request, state)
            .await
            .map_err(|e| ApiError::bad_request(e.to_string()))?;
        let upload = read_upload(state, multipart).await?;
        let f = Fields::parse(
            upload.options.as_deref().unwrap_or("").as_bytes(),
            "options",
        )?;
        (
            frame_request(f, Some((upload.detections, upload.scan)))?,
            upload.images,
        )
    } else {
        let f = Fields::parse(&json_body(state, request, "frame").await?, "frame")?;
        (frame_request(f, None)?, vec![])
    };
    Query {
        detections: req.detections.clone(),
        scan: req.scan.clone(),
        hypotheses: 1,
        limits: state.config.limits.clone(),
        ..Default::default()
    }
    .check_limits()?;
    if !images.is_empty() || req.recognizer.is_some() {
        let mut lr = LocalizeRequest {
            detections: req.detections.take(),
            recognizer: req.recognizer,
            exclude_labels: session.options.exclude_labels.clone(),
            ..Default::default()
        };
        let deadline = cancel
            .deadline()
            .unwrap_or_else(|| std::time::Instant::now() + state.config.limits.request_timeout);
        recognize_uploads(&session.map, &mut lr, images, deadline).await?;
        req.detections = lr.detections;
    }
    Ok(req)
}

/// The filter could not be locked: poisoned by a step that panicked (the session is
/// closed), or asked for off the worker (a bug).
fn unavailable(state: &AppState, id: &str, why: Unavailable) -> ApiError {
    match why {
        Unavailable::Poisoned => {
            state.sessions.discard(id);
            ApiError::internal(
                "the tracking session failed on an earlier frame and was closed; create a new one",
            )
        }
        Unavailable::OffWorker => {
            ApiError::internal("a tracking session's filter was asked for off the worker")
        }
    }
}

/// A frame's `seq` against the session's: its next frame (`None`: step it), or a repeat of
/// the last one sent with a `seq` — the same `seq`, `id` and `t` — answered with the answer
/// it got; anything else is a 409 saying which `seq` the session expects.
fn repeat_of(replay: Option<&Replay>, next: usize, req: &FrameRequest) -> ApiResult<Option<Bytes>> {
    let Some(seq) = req.seq else {
        return Ok(None);
    };
    if seq == next as u64 {
        return Ok(None);
    }
    let conflict = |detail: String| {
        ApiError::new(StatusCode::CONFLICT, "frame_out_of_order", detail)
            .with("expected_seq", json!(next))
    };
    match replay {
        Some(r) if r.seq == seq => {
            if r.id == req.id && r.t.map(f64::to_bits) == req.t.map(f64::to_bits) {
                Ok(Some(r.body.clone()))
            } else {
                Err(conflict(format!(
                    "field `seq`: {seq} is the last frame's, but this frame is not a repeat of it (its `id` or `t` differ); this session expects seq {next}"
                )))
            }
        }
        _ => Err(conflict(format!(
            "field `seq`: {seq}; this session expects seq {next} (its next frame){}",
            match &replay {
                Some(r) => format!(", or {} again (a repeat of its last)", r.seq),
                None => String::new(),
            }
        ))),
    }
}

/// One frame on the worker: a repeat answered again, else the step (stopped by `cancel`
/// with nothing applied), its answer kept for a repeat and the summary updated. The answer
/// as sent, and whether it is a repeat.
fn step(
    state: &AppState,
    name: &str,
    id: &str,
    session: &Session,
    req: FrameRequest,
    cancel: &Cancel,
) -> ApiResult<(Bytes, bool)> {
    let mut tracked = session.tracked().map_err(|e| unavailable(state, id, e))?;
    let index = tracked.tracking.frames();
    if let Some(body) = repeat_of(tracked.replay.as_ref(), index, &req)? {
        return Ok((body, true));
    }
    let frame_id = req.id.clone().unwrap_or_else(|| format!("{index}"));
    let t = req
        .t
        .unwrap_or_else(|| session.created.elapsed().as_secs_f64());
    let frame = TrackFrame {
        id: &frame_id,
        t,
        odometry: req.odometry,
        detections: req.detections.as_ref(),
        scan: req.scan.as_ref(),
    };
    let step = tracked.tracking.step(&frame, cancel)?;
    // Applied: from here on the frame is answered whatever happens to its request.
    let body = answer(
        state,
        name,
        id,
        session,
        &tracked.tracking,
        &step,
        index,
        &req,
    );
    let body = Bytes::from(body.to_string());
    tracked.replay = req.seq.map(|seq| Replay {
        seq,
        id: req.id.clone(),
        t: req.t,
        body: body.clone(),
    });
    session.set_summary(Summary {
        frames: tracked.tracking.frames(),
        particles: tracked.tracking.filter().len(),
        last: Some(LastFrame {
            id: step.id.clone(),
            t: step.t,
            seq: req.seq,
            pose: step.pose,
            converged: step.converged,
        }),
    });
    Ok((body, false))
}

/// The answer to frame `index`, as applied.
#[expect(clippy::too_many_arguments, reason = "the parts of one answer")]
fn answer(
    state: &AppState,
    name: &str,
    id: &str,
    session: &Session,
    tracking: &TrackingSession,
    step: &TrackStep,
    index: usize,
    req: &FrameRequest,
) -> Value {
    let mut warnings = step.warnings.clone();
    // The map saved since the session began? (Its footprints file's version, read now.)
    let current = map_dir(state, name)
        .ok()
        .and_then(|d| vlgloc_core::map::versions::current_within(&d, &state.config.limits).ok())
        .map(|(_, v)| v);
    let map_changed = current.as_ref().is_some_and(|v| *v != session.map_version);
    if map_changed {
        warnings.push(format!(
            "map {name:?} was saved since this session began (version {} → {}); the session keeps tracking on the map it was created on — open a new session to use the new one",
            session.map_version,
            current.as_deref().unwrap_or("?")
        ));
    }
    let sample: Vec<[f32; 4]> = tracking
        .particles_sample(req.particles_max)
        .into_iter()
        .map(|(p, w)| [p.x, p.y, p.theta, w as f32])
        .collect();
    let p = step.pose;
    let mut body = json!({
        "session": id,
        "frame": index,
        "seq": req.seq,
        "id": step.id,
        "t": step.t,
        "x": p.x,
        "y": p.y,
        "theta": p.theta,
        "covariance": step.covariance,
        "ellipse": step.covariance.ellipse_xy(ELLIPSE_SIGMAS),
        "refined": step.refined,
        "extents": step.extents,
        "vision_likelihood": step.vision_likelihood,
        "converged": step.converged,
        "steady_frames": step.steady_frames,
        "split": step.split,
        "particles": step.particles,
        "particles_next": step.particles_next,
        "mode_count": step.mode_count,
        "share": step.share,
        "share_near": step.share_near,
        "effective_size": step.effective_size,
        "resampled": step.resampled,
        "injected": step.injected,
        "proposals": step.proposals,
        "warnings": warnings,
        "time_ms": step.time_ms,
        "ros": PoseWithCovarianceStamped::from_pose2(p, step.covariance.0, RosTime::ZERO),
        "method": session.method,
        "map_version": session.map_version,
        "map_changed": map_changed,
        "particle_sample": sample,
    });
    if let Some(g) = req.ground_truth {
        body["ground_truth"] = json!(g);
        body["error_m"] = json!(p.translation_error_m(&g));
        body["error_rad"] = json!(p.rotation_error_rad(&g));
    }
    body
}

/// `GET /api/maps/{name}/sessions/{id}`: what the session is and where it thought the robot
/// was after its last frame; never waits for a step that is running.
pub(super) async fn summary(
    State(state): State<Shared>,
    Path((name, id)): Path<(String, String)>,
) -> ApiResult<axum::Json<Value>> {
    map_dir(&state, &name)?;
    let session = open_session(&state, &name, &id)?;
    let s = session.summary();
    let o = &session.options;
    Ok(axum::Json(json!({
        "id": id,
        "map": name,
        "method": session.method,
        "map_version": session.map_version,
        "frames": s.frames,
        "particles": s.particles,
        "max_particles": o.filter.max_particles,
        "min_particles": o.filter.min_particles,
        "recovery_proposals": o.filter.recovery.proposals,
        "seed": o.seed,
        "exclude_labels": o.exclude_labels,
        "age_s": session.created.elapsed().as_secs_f64(),
        "expires_in_s": state.sessions.expires_in(&id).map(|d| d.as_secs_f64()),
        "last": s.last.as_ref().map(|l| json!({"id": l.id, "t": l.t, "seq": l.seq, "x": l.pose.x, "y": l.pose.y, "theta": l.pose.theta, "converged": l.converged})),
    })))
}

/// `DELETE /api/maps/{name}/sessions/{id}`: 204, or 404 when it is not open.
pub(super) async fn delete(
    State(state): State<Shared>,
    Path((name, id)): Path<(String, String)>,
) -> ApiResult<StatusCode> {
    map_dir(&state, &name)?;
    if state.sessions.remove(&name, &id) {
        Ok(StatusCode::NO_CONTENT)
    } else {
        open_session(&state, &name, &id).map(|_| StatusCode::NO_CONTENT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_request_names_the_field_it_refuses() {
        for (body, status, detail) in [
            (
                r#"{"particles": 1000, "particle": 1000}"#,
                422,
                "unknown field `particle`, expected one of `method`, `particles`",
            ),
            (
                r#"{"start": {"pose": [0, 0, 0], "sigma": 1}}"#,
                422,
                "field `start`: unknown field `sigma`",
            ),
            (
                r#"{"extent": {"tolerance": 4}}"#,
                422,
                "field `extent`: unknown field `tolerance`",
            ),
            (
                r#"{"particles": "many"}"#,
                422,
                "field `particles`: invalid type: string",
            ),
            (
                r#"{"exclude_labels": ["milk", 3]}"#,
                422,
                "field `exclude_labels[1]`: invalid type",
            ),
            (
                r#"{"start": {"pose": {"x": 1, "y": "soon", "theta": 0}}}"#,
                422,
                "field `start.pose.y`",
            ),
            (
                r#"{"method": "sv"}"#,
                422,
                r#"field `method`: "sv"; expected "vo""#,
            ),
            ("[1]", 400, "the body must be a JSON object"),
            ("{", 400, "session request: EOF"),
        ] {
            let e = session_request(body.as_bytes()).unwrap_err();
            assert_eq!(e.status.as_u16(), status, "{body}: {}", e.detail);
            assert!(e.detail.contains(detail), "{body}: {}", e.detail);
        }
        // Empty, and null members, are the defaults.
        for body in ["", " \n", r#"{"method": null, "start": null}"#] {
            assert_eq!(
                session_request(body.as_bytes()).unwrap(),
                SessionRequest::default()
            );
        }
    }

    #[test]
    fn the_caps_are_the_servers_and_fill_in_the_defaults() {
        let limits = Limits {
            max_session_particles: 50_000,
            ..Limits::default()
        };
        let mut req = SessionRequest::default();
        within_caps(&mut req, &limits).unwrap();
        assert_eq!(req.particles, Some(50_000));
        // The particles leave no room for proposals: the injected hypotheses are drawn
        // uniformly (AMCL's).
        assert_eq!(req.recovery_proposals, Some(0));
        let mut req = SessionRequest {
            particles: Some(20_000),
            ..Default::default()
        };
        within_caps(&mut req, &limits).unwrap();
        assert_eq!(req.recovery_proposals, Some(30_000));
        for (mut req, field) in [
            (
                SessionRequest {
                    particles: Some(50_001),
                    ..Default::default()
                },
                "field `particles`: 50001; it must be 1..=50000",
            ),
            (
                SessionRequest {
                    particles: Some(0),
                    ..Default::default()
                },
                "field `particles`: 0",
            ),
            (
                SessionRequest {
                    recovery_proposals: Some(50_001),
                    ..Default::default()
                },
                "field `recovery_proposals`",
            ),
            (
                SessionRequest {
                    particles: Some(20_000),
                    recovery_proposals: Some(30_001),
                    ..Default::default()
                },
                "field `recovery_proposals`: 30001; with 20000 particles it must be 0..=30000",
            ),
        ] {
            let e = within_caps(&mut req, &limits).unwrap_err();
            assert!(e.detail.contains(field), "{}", e.detail);
        }
    }
}
