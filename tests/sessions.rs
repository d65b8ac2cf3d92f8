//! Tracking sessions over the API (issue 14): a session follows the demo store's drive
//! (`maps/demo-store/drives/retail-walk`) to the truth; closed, expired and unknown
//! sessions answer 404 saying which; the caps answer 503; bad frames 422; the sample frames
//! (no odometry) are tracked with a warning; a map saved meanwhile is reported.

mod common;

use common::server::{TestServer, start, start_on_own_runtime};
use serde_json::{Value, json};
use std::time::Duration;

const MAP: &str = "/api/maps/demo-store";

async fn post(
    s: &TestServer,
    path: &str,
    body: &Value,
) -> (u16, Value, reqwest::header::HeaderMap) {
    let r = s
        .client
        .post(s.url(&format!("{MAP}{path}")))
        .json(body)
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    let headers = r.headers().clone();
    let text = r.text().await.unwrap();
    (
        status,
        serde_json::from_str(&text).unwrap_or(Value::Null),
        headers,
    )
}

async fn create(s: &TestServer, body: Value) -> String {
    let (status, v, _) = post(s, "/sessions", &body).await;
    assert_eq!(status, 201, "{v}");
    v["id"].as_str().unwrap().to_string()
}

async fn frame(s: &TestServer, id: &str, body: &Value) -> (u16, Value) {
    let (status, v, _) = post(s, &format!("/sessions/{id}/frames"), body).await;
    (status, v)
}

async fn get(s: &TestServer, path: &str) -> (u16, Value) {
    let r = s
        .client
        .get(s.url(&format!("{MAP}{path}")))
        .send()
        .await
        .unwrap();
    (r.status().as_u16(), r.json().await.unwrap_or(Value::Null))
}

async fn delete(s: &TestServer, id: &str) -> u16 {
    s.client
        .delete(s.url(&format!("{MAP}/sessions/{id}")))
        .send()
        .await
        .unwrap()
        .status()
        .as_u16()
}

/// The drive's frames as the server serves them.
async fn drive(s: &TestServer) -> Vec<Value> {
    let (status, list) = get(s, "/drives").await;
    assert_eq!(status, 200, "{list}");
    let d = &list["drives"][0];
    assert_eq!(d["name"], "retail-walk", "{list}");
    assert_eq!(d["has_odometry"], true);
    assert_eq!(
        d["on_this_map"], true,
        "the drive replays on the demo store"
    );
    let (status, v) = get(s, "/drives/retail-walk").await;
    assert_eq!(status, 200);
    let frames = v["frames"].as_array().unwrap().clone();
    assert_eq!(frames.len(), 40);
    frames
}

/// A drive frame as a frame request (with its ground truth).
fn as_request(f: &Value) -> Value {
    json!({
        "id": f["id"],
        "t": f["t"],
        "odometry": f["odometry"],
        "detections": f["detections"],
        "scan": f["scan"],
        "ground_truth": f["ground_truth"],
        "particles_max": 500,
    })
}

#[tokio::test(flavor = "multi_thread")]
async fn a_session_follows_the_drive_to_the_truth_and_is_gone_once_deleted() {
    let s = start(|_| {}).await;
    let frames = drive(&s).await;
    // The simulated drive declares its odometry noise (the simulator's σ's at 3 σ, in AMCL's α's);
    // the session models its motion with it, as the editor asks when it replays the drive.
    let (_, list) = get(&s, "/drives").await;
    let noise = list["drives"][0]["odometry_noise"].clone();
    let alpha = |k: &str| noise[k].as_f64().unwrap();
    assert!(
        (alpha("trans_from_trans") - 0.0081).abs() < 1e-12,
        "{noise}"
    );
    assert!((alpha("rot_from_trans") - 0.0009).abs() < 1e-12, "{noise}");
    let (status, created, _) = post(
        &s,
        "/sessions",
        &json!({"method": "vs", "particles": 30000, "seed": 1, "motion_noise": noise}),
    )
    .await;
    assert_eq!(status, 201, "{created}");
    assert_eq!(created["motion_noise"], noise);
    // A lost filter draws its global hypotheses from 100,000 scored by the frame.
    assert_eq!(created["recovery_proposals"], 100_000);
    // Fused tracking weighs the labels by the paper's score (the scan makes it precise).
    assert_eq!(created["vision_likelihood"], "score");
    assert_eq!(created["detection_temperature"], Value::Null);
    assert_eq!(created["method"], "vs");
    assert_eq!(created["particles"], 30000);
    assert!(created["expires_after_s"].as_f64().unwrap() > 0.0);
    let id = created["id"].as_str().unwrap().to_string();
    assert_eq!(id.len(), 32);

    let mut errors = vec![];
    for f in &frames[..20] {
        let (status, v) = frame(&s, &id, &as_request(f)).await;
        assert_eq!(status, 200, "{v}");
        errors.push(v["error_m"].as_f64().unwrap());
        let sample = v["particle_sample"].as_array().unwrap();
        assert!(
            !sample.is_empty() && sample.len() <= 500,
            "{}",
            sample.len()
        );
        assert_eq!(sample[0].as_array().unwrap().len(), 4);
        let c = v["covariance"].as_array().unwrap();
        assert_eq!(c.len(), 3);
        assert!(c[0][0].as_f64().unwrap() > 0.0);
        assert_eq!(v["ros"]["header"]["frame_id"], "map");
        assert_eq!(v["ros"]["pose"]["covariance"].as_array().unwrap().len(), 36);
        assert_eq!(v["ros"]["pose"]["pose"]["position"]["x"], v["x"]);
        assert_eq!(v["id"], f["id"]);
        assert_eq!(v["map_changed"], false);
        assert!(v["warnings"].as_array().unwrap().is_empty(), "{v}");
        assert_eq!(
            v["extents"], false,
            "the drive's detections carry no extents"
        );
        assert_eq!(v["vision_likelihood"], "score");
    }
    eprintln!("errors along the drive [m]: {errors:.3?}");
    let mut last: Vec<f64> = errors[10..].to_vec();
    last.sort_by(f64::total_cmp);
    assert!(
        last[5] <= 0.2,
        "median error of frames 11–20: {} m",
        last[5]
    );
    assert!(errors[19] <= 0.5, "final error {} m", errors[19]);

    let (status, summary) = get(&s, &format!("/sessions/{id}")).await;
    assert_eq!(status, 200);
    assert_eq!(summary["frames"], 20);
    assert_eq!(summary["last"]["id"], frames[19]["id"]);

    assert_eq!(delete(&s, &id).await, 204);
    let (status, v) = frame(&s, &id, &as_request(&frames[20])).await;
    assert_eq!(status, 404);
    assert_eq!(v["error"], "session_not_found");
    assert!(v["detail"].as_str().unwrap().contains("closed"), "{v}");
    assert_eq!(delete(&s, &id).await, 404);
    let (status, v) = frame(&s, "0123456789abcdef0123456789abcdef", &json!({})).await;
    assert_eq!(status, 404);
    assert!(
        v["detail"]
            .as_str()
            .unwrap()
            .contains("no tracking session"),
        "{v}"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn idle_sessions_expire() {
    let s = start(|c| c.limits.session_idle_timeout = Duration::from_millis(600)).await;
    let frames = drive(&s).await;
    let id = create(&s, json!({"particles": 2000})).await;
    let (status, v) = frame(&s, &id, &as_request(&frames[0])).await;
    assert_eq!(status, 200, "{v}");
    tokio::time::sleep(Duration::from_millis(900)).await;
    let (status, v) = frame(&s, &id, &as_request(&frames[1])).await;
    assert_eq!(status, 404, "{v}");
    assert_eq!(v["error"], "session_expired");
    assert!(v["detail"].as_str().unwrap().contains("expired"), "{v}");
    let (status, _) = get(&s, &format!("/sessions/{id}")).await;
    assert_eq!(status, 404);
}

#[tokio::test(flavor = "multi_thread")]
async fn sessions_beyond_the_caps_are_refused_with_503() {
    let s = start(|c| {
        c.limits.max_sessions = 2;
        c.limits.max_session_particles = 10_000;
    })
    .await;
    // No recovery proposals: each reserves its particles alone.
    let a = create(
        &s,
        json!({"particles": 3000, "method": "vo", "recovery_proposals": 0}),
    )
    .await;
    let _b = create(&s, json!({"particles": 3000, "recovery_proposals": 0})).await;
    let (status, v, headers) = post(&s, "/sessions", &json!({"particles": 1000})).await;
    assert_eq!(status, 503, "{v}");
    assert_eq!(v["error"], "too_many_sessions");
    assert!(
        v["detail"].as_str().unwrap().contains("--max-sessions"),
        "{v}"
    );
    assert!(headers.contains_key("retry-after"));
    assert_eq!(delete(&s, &a).await, 204);
    // A place again, but not for more particles than are left.
    let (status, v, _) = post(
        &s,
        "/sessions",
        &json!({"particles": 8000, "recovery_proposals": 0}),
    )
    .await;
    assert_eq!(status, 503, "{v}");
    assert!(
        v["detail"]
            .as_str()
            .unwrap()
            .contains("--max-session-particles"),
        "{v}"
    );
    create(&s, json!({"particles": 7000, "recovery_proposals": 0})).await;
    // More than one session may ever hold: 422, not 503.
    let (status, v, _) = post(&s, "/sessions", &json!({"particles": 20000})).await;
    assert_eq!(status, 422, "{v}");
    assert!(v["detail"].as_str().unwrap().contains("`particles`"), "{v}");
    let health: Value = s.get_json("/healthz").await;
    assert_eq!(health["tracking_sessions"], 2);
    assert_eq!(health["tracking_particles_reserved"], 10_000);
}

#[tokio::test(flavor = "multi_thread")]
#[expect(clippy::too_many_lines, reason = "one scenario, step by step")]
async fn bad_requests_and_frames_are_explained_and_the_session_survives_them() {
    let s = start(|_| {}).await;
    let frames = drive(&s).await;
    for (body, field) in [
        (json!({"method": "sv"}), "`method`"),
        (json!({"particles": 0}), "`particles`"),
        (json!({"particles": "many"}), "`particles`"),
        (
            json!({"particles": 5000, "min_particles": 6000}),
            "`min_particles`",
        ),
        (json!({"alpha": -1.0}), "alpha"),
        (json!({"motion_noise": {"alpha1": -0.1}}), "`motion_noise`"),
        (json!({"motion_noise": {"alpha5": 0.1}}), "`motion_noise`"),
        (json!({"motion_noise": "0.1,0.1,0.1,0.1"}), "`motion_noise`"),
        (json!({"extent": {"rays_per_label": 0}}), "`extent`"),
        (json!({"recovery_proposals": -1}), "`recovery_proposals`"),
        (
            json!({"recovery_proposals": 100_000_000_000u64}),
            "`recovery_proposals`",
        ),
        (json!({"extent": {"tolerance": 4}}), "`extent`"),
        (json!({"vision_likelihood": "sharp"}), "`vision_likelihood`"),
        (json!({"detection_temperature": 0}), "detection_temperature"),
        (
            json!({"detection_temperature": "hot"}),
            "`detection_temperature`",
        ),
        (
            json!({"exclude_labels": ["no such label"]}),
            "no such label",
        ),
        (
            json!({"start": {"pose": {"x": 1, "y": 1, "theta": 0}, "covariance": [1, 0, 0, 0, 1, 0, 0, 0]}}),
            "`start.covariance`",
        ),
        (
            json!({"start": {"pose": {"x": "NaN", "y": 1, "theta": 0}, "covariance": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}),
            "`start.pose`",
        ),
        (
            json!({"start": {"covariance": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}),
            "`pose`",
        ),
        (
            json!({"start": {"pose": {"x": 1, "y": 1, "theta": 0}, "sigma": 1}}),
            "`sigma`",
        ),
        (json!({"start": [1, 1, 0]}), "`start`"),
        (
            json!({"start": {"pose": {"x": 100, "y": 100, "theta": 0}}}),
            "free space",
        ),
        (json!({"particle": 1000}), "`particle`"),
    ] {
        let (status, v, _) = post(&s, "/sessions", &body).await;
        assert_eq!(status, 422, "{body}: {v}");
        let detail = v["detail"].as_str().unwrap();
        assert!(detail.contains(field), "{body}: {detail}");
    }
    // Vision alone echoes the camera model's temperature it was given.
    let (status, v, _) = post(
        &s,
        "/sessions",
        &json!({"method": "vo", "particles": 3000, "detection_temperature": 4.5}),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["vision_likelihood"], "detection");
    assert_eq!(v["detection_temperature"], 4.5);
    assert_eq!(delete(&s, v["id"].as_str().unwrap()).await, 204);
    // A start without a covariance gets nav2's initial one, and the 201 echoes the start;
    // a global start echoes null.
    let (status, v, _) = post(
        &s,
        "/sessions",
        &json!({"particles": 3000, "start": {"pose": {"x": 8.0, "y": 5.0, "theta": 0.5}}}),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    assert_eq!(
        v["start"]["pose"],
        json!({"x": 8.0, "y": 5.0, "theta": 0.5})
    );
    let a = (std::f64::consts::PI / 12.0).powi(2);
    assert_eq!(
        v["start"]["covariance"],
        json!([[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, a]])
    );
    assert_eq!(delete(&s, v["id"].as_str().unwrap()).await, 204);
    let (status, v, _) = post(&s, "/sessions", &json!({"particles": 3000})).await;
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["start"], Value::Null);
    assert_eq!(delete(&s, v["id"].as_str().unwrap()).await, 204);
    let id = create(
        &s,
        json!({"particles": 5000, "start": {"pose": frames[0]["ground_truth"], "covariance": [0.25, 0, 0, 0, 0.25, 0, 0, 0, 0.1]}}),
    )
    .await;
    let (status, v) = frame(&s, &id, &as_request(&frames[0])).await;
    assert_eq!(status, 200, "{v}");
    assert!(
        v["error_m"].as_f64().unwrap() < 0.5,
        "started near the truth: {v}"
    );

    // NaN (as "NaN" or null) odometry, time going back, unknown fields, bad shapes.
    let mut nan = as_request(&frames[1]);
    nan["odometry"]["x"] = json!("NaN");
    let (status, v) = frame(&s, &id, &nan).await;
    assert_eq!(status, 422, "{v}");
    let detail = v["detail"].as_str().unwrap();
    assert!(
        detail.contains("odometry") && detail.contains("not finite"),
        "{detail}"
    );
    let mut null = as_request(&frames[1]);
    null["odometry"]["theta"] = Value::Null;
    let (status, v) = frame(&s, &id, &null).await;
    assert_eq!(status, 422, "{v}");
    let mut back = as_request(&frames[1]);
    back["t"] = json!(frames[0]["t"].as_f64().unwrap() - 1.0);
    let (status, v) = frame(&s, &id, &back).await;
    assert_eq!(status, 422, "{v}");
    assert!(
        v["detail"].as_str().unwrap().contains("time goes back"),
        "{v}"
    );
    for (body, what) in [
        (json!({"odometry": {"x": 1, "y": 2}}), "missing `theta`"),
        (json!({"odometry": "here"}), "field `odometry`"),
        (json!({"t": "soon"}), "field `t`"),
        (json!({"scan": {"ranges": []}}), "field `scan`"),
        (json!({"particles_max": 1000000}), "`particles_max`"),
        (
            json!({"odometery": {"x": 0, "y": 0, "theta": 0}}),
            "`odometery`",
        ),
        (json!({"ground_truth": [1, 2]}), "field `ground_truth`"),
    ] {
        let (status, v) = frame(&s, &id, &body).await;
        assert_eq!(status, 422, "{body}: {v}");
        assert!(v["detail"].as_str().unwrap().contains(what), "{body}: {v}");
    }
    // The refused frames changed nothing: the next good frame is tracked.
    let (status, v) = frame(&s, &id, &as_request(&frames[1])).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["frame"], 1);
    assert!(v["warnings"].as_array().unwrap().is_empty(), "{v}");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_sample_frames_in_order_are_tracked_without_odometry_with_a_warning() {
    let s = start(|_| {}).await;
    let (status, v) = get(&s, "/frames").await;
    assert_eq!(status, 200);
    let frames = v["frames"].as_array().unwrap();
    assert!(frames.len() >= 5);
    let id = create(&s, json!({"particles": 20000})).await;
    for (i, f) in frames.iter().enumerate() {
        let body = json!({
            "id": f["id"],
            "t": i as f64,
            "detections": f["detections"],
            "scan": f["scan"],
            "ground_truth": f["pose"],
        });
        let (status, v) = frame(&s, &id, &body).await;
        assert_eq!(status, 200, "{v}");
        let warnings: Vec<&str> = v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w.as_str().unwrap())
            .collect();
        if i > 0 {
            assert!(
                warnings.iter().any(|w| w.contains("no odometry")),
                "frame {i}: {warnings:?}"
            );
        }
        assert!(v["error_m"].as_f64().is_some(), "{v}");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn a_map_saved_meanwhile_is_reported_and_the_session_keeps_its_map() {
    let s = start(|_| {}).await;
    let frames = drive(&s).await;
    let id = create(&s, json!({"particles": 3000})).await;
    let (status, v) = frame(&s, &id, &as_request(&frames[0])).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["map_changed"], false);
    let r = s.client.get(s.url(MAP)).send().await.unwrap();
    let version = r.headers()["etag"].to_str().unwrap().to_string();
    let mut map: Value = r.json().await.unwrap();
    map["footprints"]["features"][0]["properties"]["label"] = json!("mint");
    let r = s
        .client
        .put(s.url(&format!("{MAP}/footprints")))
        .header("content-type", "application/geo+json")
        .header("If-Match", version)
        .body(map["footprints"].to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let (status, v) = frame(&s, &id, &as_request(&frames[1])).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["map_changed"], true);
    assert!(
        v["warnings"].as_array().unwrap().iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("was saved since this session began")),
        "{v}"
    );
}

/// POST `body` to `path` as a slow client does: the headers at once, the body `delay` later.
/// The request's deadline runs from its headers, so the work after the body gets what is
/// left of it.
async fn post_slowly(s: &TestServer, path: &str, body: &Value, delay: Duration) -> (u16, Value) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let body = body.to_string();
    let mut stream = tokio::net::TcpStream::connect(s.addr).await.unwrap();
    let head = format!(
        "POST {MAP}{path} HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        s.addr,
        body.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    tokio::time::sleep(delay).await;
    stream.write_all(body.as_bytes()).await.unwrap();
    let mut out = vec![];
    stream.read_to_end(&mut out).await.unwrap();
    let text = String::from_utf8_lossy(&out);
    let status = text[9..12].parse().unwrap();
    let json = text.split_once("\r\n\r\n").map_or("", |(_, b)| b);
    (status, serde_json::from_str(json).unwrap_or(Value::Null))
}

/// Wait until no creation or frame is running or queued (the worker is idle).
async fn worker_idle(s: &TestServer) -> Value {
    for _ in 0..600 {
        let h: Value = s.get_json("/healthz").await;
        if h["localizations_queued"] == 0 {
            // The blocking work's output is dropped just after its ticket.
            tokio::time::sleep(Duration::from_millis(100)).await;
            return s.get_json("/healthz").await;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("the worker stayed busy");
}

/// Issue 33, item 2: a frame whose deadline passes while it steps is stopped and not
/// applied; retried (with its `seq`), it is applied once.
#[tokio::test(flavor = "multi_thread")]
async fn a_frame_stopped_at_its_deadline_is_not_applied_and_its_retry_applies_it_once() {
    const TIMEOUT: Duration = Duration::from_secs(8);
    const LEFT: Duration = Duration::from_millis(150);
    let s = start(|c| c.limits.request_timeout = TIMEOUT).await;
    let frames = drive(&s).await;
    // A small session first: it prepares the map within the deadline.
    let warm = create(&s, json!({"particles": 2000, "min_particles": 500})).await;
    assert_eq!(delete(&s, &warm).await, 204);
    // Vision alone weighs each particle by the camera model (about 5 µs each): a first
    // frame of 100,000 particles outlasts the 0.15 s left once its body has arrived, and
    // its retry, with the whole deadline, does not.
    let id = create(&s, json!({"method": "vo", "particles": 100_000, "seed": 4})).await;
    let path = format!("/sessions/{id}/frames");
    let first = as_request(&frames[0]);
    let (status, v) = post_slowly(&s, &path, &first, TIMEOUT - LEFT).await;
    assert_eq!(status, 503, "{v}");
    assert_eq!(v["error"], "deadline_exceeded", "{v}");
    worker_idle(&s).await;
    let (_, summary) = get(&s, &format!("/sessions/{id}")).await;
    assert_eq!(
        summary["frames"], 0,
        "the frame answered 503 was applied after all: {summary}"
    );
    let mut retry = first.clone();
    retry["seq"] = json!(0);
    let (status, v) = frame(&s, &id, &retry).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["frame"], 0);
    assert!(
        v["time_ms"].as_f64().unwrap() > LEFT.as_secs_f64() * 1e3,
        "the step must outlast what was left of the deadline for this test to mean anything: {} ms",
        v["time_ms"]
    );
    let (_, summary) = get(&s, &format!("/sessions/{id}")).await;
    assert_eq!(summary["frames"], 1, "{summary}");
}

/// Issue 33, item 2: a creation past its deadline leaves neither a session nobody has the
/// id of nor its reservation.
#[tokio::test(flavor = "multi_thread")]
async fn a_creation_past_its_deadline_leaves_no_session_and_no_reservation() {
    const TIMEOUT: Duration = Duration::from_secs(3);
    let s = start(|c| c.limits.request_timeout = TIMEOUT).await;
    // The map is not prepared yet: preparing it and drawing 10⁶ particles outlast the
    // 0.2 s left of the deadline once the body has arrived.
    let body = json!({"particles": 1_000_000});
    let (status, v) =
        post_slowly(&s, "/sessions", &body, TIMEOUT - Duration::from_millis(200)).await;
    assert_eq!(status, 503, "{v}");
    assert_eq!(v["error"], "deadline_exceeded", "{v}");
    let health = worker_idle(&s).await;
    assert_eq!(health["tracking_sessions"], 0, "{health}");
    assert_eq!(health["tracking_particles_reserved"], 0, "{health}");
}

/// Issue 33, item 2: with `seq`, a repeat of the last applied frame is answered with the
/// same answer and not applied again; any other `seq` but the next is a 409.
#[tokio::test(flavor = "multi_thread")]
async fn a_repeated_frame_is_answered_again_and_applied_once() {
    let s = start(|_| {}).await;
    let frames = drive(&s).await;
    let id = create(&s, json!({"particles": 3000, "seed": 2})).await;
    let path = format!("{MAP}/sessions/{id}/frames");
    let send = |body: Value| {
        let r = s.client.post(s.url(&path)).json(&body).send();
        async move {
            let r = r.await.unwrap();
            let (status, repeat) = (
                r.status().as_u16(),
                r.headers().get("x-frame-repeat").cloned(),
            );
            (status, repeat, r.text().await.unwrap())
        }
    };
    let with_seq = |k: usize| {
        let mut b = as_request(&frames[k]);
        b["seq"] = json!(k);
        b
    };
    let (status, repeat, a) = send(with_seq(0)).await;
    assert_eq!((status, repeat), (200, None), "{a}");
    let (status, repeat, b) = send(with_seq(0)).await;
    assert_eq!(status, 200, "{b}");
    assert_eq!(repeat.unwrap(), "true");
    assert_eq!(a, b, "a repeat is answered with the same answer");
    let (_, summary) = get(&s, &format!("/sessions/{id}")).await;
    assert_eq!(summary["frames"], 1, "{summary}");
    // The next frame, then frames out of order.
    let (status, _, c) = send(with_seq(1)).await;
    assert_eq!(status, 200, "{c}");
    for (body, what) in [
        (with_seq(0), "expects seq 2"),
        (with_seq(3), "expects seq 2"),
        (
            {
                let mut b = with_seq(2);
                b["seq"] = json!(1);
                b
            },
            "not a repeat",
        ),
    ] {
        let (status, _, v) = send(body).await;
        assert_eq!(status, 409, "{v}");
        let v: Value = serde_json::from_str(&v).unwrap();
        assert_eq!(v["error"], "frame_out_of_order", "{v}");
        assert_eq!(v["expected_seq"], 2, "{v}");
        assert!(v["detail"].as_str().unwrap().contains(what), "{v}");
    }
    let (status, _, v) = send(json!({"seq": -1})).await;
    assert_eq!(status, 422, "{v}");
    assert!(v.contains("`seq`"), "{v}");
    let (_, summary) = get(&s, &format!("/sessions/{id}")).await;
    assert_eq!(summary["frames"], 2, "{summary}");
    assert_eq!(summary["last"]["seq"], 1, "{summary}");
}

/// Issue 33, item 3: a long step holds its session on the worker; summaries of it and
/// `/healthz` still answer at once, even when there are more of them than runtime threads.
#[tokio::test(flavor = "multi_thread")]
async fn a_long_step_blocks_neither_summaries_nor_healthz() {
    let s = start_on_own_runtime(|_| {}, 2);
    let frames = drive(&s).await;
    let id = create(&s, json!({"method": "vo", "particles": 300_000, "seed": 5})).await;
    let step = {
        let (client, url, body) = (
            s.client.clone(),
            s.url(&format!("{MAP}/sessions/{id}/frames")),
            as_request(&frames[0]),
        );
        tokio::spawn(async move {
            let r = client.post(url).json(&body).send().await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        })
    };
    tokio::time::sleep(Duration::from_millis(300)).await;
    let t0 = std::time::Instant::now();
    let summaries: Vec<_> = (0..3)
        .map(|_| {
            let (client, url) = (s.client.clone(), s.url(&format!("{MAP}/sessions/{id}")));
            tokio::spawn(async move {
                let r = client.get(url).send().await.unwrap();
                (r.status().as_u16(), t0.elapsed())
            })
        })
        .collect();
    tokio::time::sleep(Duration::from_millis(50)).await;
    let t1 = std::time::Instant::now();
    let health: Value = s.get_json("/healthz").await;
    let health_took = t1.elapsed();
    assert_eq!(health["status"], "ok");
    for h in summaries {
        let (status, took) = h.await.unwrap();
        assert_eq!(status, 200);
        assert!(took < Duration::from_millis(500), "a summary took {took:?}");
    }
    assert!(
        health_took < Duration::from_millis(500),
        "/healthz took {health_took:?}"
    );
    let (status, v) = step.await.unwrap();
    assert_eq!(status, 200, "{v}");
    assert!(
        v["time_ms"].as_f64().unwrap() > 800.0,
        "the step must outlast the requests for this test to mean anything: {} ms",
        v["time_ms"]
    );
}

/// Issue 33, item 4: a session reserves its recovery proposals with its particles, and the
/// two together stay within the per-session cap.
#[tokio::test(flavor = "multi_thread")]
async fn recovery_proposals_are_reserved_with_the_particles() {
    let s = start(|c| c.limits.max_session_particles = 10_000).await;
    let a = create(&s, json!({"particles": 3000, "recovery_proposals": 4000})).await;
    let health: Value = s.get_json("/healthz").await;
    assert_eq!(health["tracking_particles_reserved"], 7000, "{health}");
    assert_eq!(delete(&s, &a).await, 204);
    // More than one session may hold: 422 naming the field.
    let (status, v, _) = post(
        &s,
        "/sessions",
        &json!({"particles": 6000, "recovery_proposals": 5000}),
    )
    .await;
    assert_eq!(status, 422, "{v}");
    let detail = v["detail"].as_str().unwrap();
    assert!(
        detail.contains("`recovery_proposals`") && detail.contains("0..=4000"),
        "{detail}"
    );
    // By default the proposals take what the particles leave, up to 100,000.
    let (status, v, _) = post(&s, "/sessions", &json!({"particles": 6000})).await;
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["recovery_proposals"], 4000, "{v}");
    let health: Value = s.get_json("/healthz").await;
    assert_eq!(health["tracking_particles_reserved"], 10_000, "{health}");
    let (status, v, _) = post(
        &s,
        "/sessions",
        &json!({"particles": 1, "min_particles": 1}),
    )
    .await;
    assert_eq!(status, 503, "{v}");
}

/// 50 frames: the drive's 40, then back over its last 10 with the time going on.
fn fifty_frames(frames: &[Value]) -> Vec<Value> {
    let small = |f: &Value| {
        let mut b = as_request(f);
        b["particles_max"] = json!(50);
        b
    };
    let mut out: Vec<Value> = frames.iter().map(small).collect();
    let t_end = frames[39]["t"].as_f64().unwrap();
    for (k, f) in frames[30..40].iter().rev().enumerate() {
        let mut b = small(f);
        b["t"] = json!(t_end + 0.5 * (k + 1) as f64);
        b["id"] = json!(format!("back-{k}"));
        out.push(b);
    }
    out
}

/// Send `frames` to session `id` in order, each with its `seq`, retrying a 503 (the queue
/// is full) until it is answered; the answers without what differs run to run.
async fn send_all(client: reqwest::Client, url: String, frames: Vec<Value>) -> (Vec<Value>, usize) {
    let mut answers = vec![];
    let mut retries = 0;
    for (seq, f) in frames.into_iter().enumerate() {
        let mut body = f;
        body["seq"] = json!(seq);
        loop {
            let r = client.post(&url).json(&body).send().await.unwrap();
            let status = r.status().as_u16();
            let mut v: Value = r.json().await.unwrap();
            match status {
                200 => {
                    let o = v.as_object_mut().unwrap();
                    o.remove("session");
                    o.remove("time_ms");
                    answers.push(v);
                    break;
                }
                503 => {
                    retries += 1;
                    tokio::time::sleep(Duration::from_millis(20)).await;
                }
                _ => panic!("frame {seq}: {status} {v}"),
            }
        }
    }
    (answers, retries)
}

/// Issue 33, item 6: eight sessions at once, 50 frames each, while other clients poll
/// their summaries and `/healthz`: `/healthz` answers within 100 ms at the 99th percentile
/// (the runtime is never blocked) and every session answers each frame exactly as the
/// same frames replayed alone do (the filter is seeded; retries of a full queue apply
/// nothing twice).
#[tokio::test(flavor = "multi_thread")]
async fn eight_sessions_at_once_answer_as_each_alone_and_healthz_stays_prompt() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let t_start = std::time::Instant::now();
    let s = start_on_own_runtime(|_| {}, 2);
    let frames = fifty_frames(&drive(&s).await);
    let (_, list) = get(&s, "/drives").await;
    let noise = list["drives"][0]["odometry_noise"].clone();
    let request = |k: usize| {
        json!({"particles": 2000, "min_particles": 500, "recovery_proposals": 2000,
               "seed": 100 + k, "motion_noise": noise})
    };
    let mut ids = vec![];
    for k in 0..8 {
        ids.push(create(&s, request(k)).await);
    }
    let done = Arc::new(AtomicBool::new(false));
    let summaries = {
        let (client, done) = (s.client.clone(), done.clone());
        let urls: Vec<String> = ids
            .iter()
            .map(|id| s.url(&format!("{MAP}/sessions/{id}")))
            .collect();
        tokio::spawn(async move {
            let mut n = 0usize;
            while !done.load(Ordering::Relaxed) {
                let r = client.get(&urls[n % urls.len()]).send().await.unwrap();
                assert_eq!(r.status(), 200);
                n += 1;
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            n
        })
    };
    let health = {
        let (client, done, url) = (s.client.clone(), done.clone(), s.url("/healthz"));
        tokio::spawn(async move {
            let mut took = vec![];
            while !done.load(Ordering::Relaxed) {
                let t0 = std::time::Instant::now();
                let r = client.get(&url).send().await.unwrap();
                assert_eq!(r.status(), 200);
                r.bytes().await.unwrap();
                took.push(t0.elapsed());
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
            took
        })
    };
    let runs: Vec<_> = ids
        .iter()
        .map(|id| {
            let url = s.url(&format!("{MAP}/sessions/{id}/frames"));
            tokio::spawn(send_all(s.client.clone(), url, frames.clone()))
        })
        .collect();
    let mut together = vec![];
    let mut retries = 0;
    for r in runs {
        let (answers, n) = r.await.unwrap();
        together.push(answers);
        retries += n;
    }
    let t_load = t_start.elapsed();
    done.store(true, Ordering::Relaxed);
    let polled = summaries.await.unwrap();
    let mut took = health.await.unwrap();
    took.sort();
    let p99 = took[(took.len() * 99).div_ceil(100) - 1];
    eprintln!(
        "8 sessions × 50 frames in {t_load:?} ({retries} retries of a full queue); {polled} summaries; /healthz ×{}: median {:?}, p99 {p99:?}, max {:?}",
        took.len(),
        took[took.len() / 2],
        took.last().unwrap()
    );
    assert!(took.len() >= 20, "only {} health checks", took.len());
    assert!(p99 < Duration::from_millis(100), "/healthz p99 {p99:?}");
    for id in &ids {
        let (_, summary) = get(&s, &format!("/sessions/{id}")).await;
        assert_eq!(summary["frames"], 50, "{summary}");
        assert_eq!(summary["last"]["seq"], 49, "{summary}");
    }
    // Each session alone, one after the other: the same answers, bit for bit.
    for (k, answers) in together.iter().enumerate() {
        let id = create(&s, request(k)).await;
        let url = s.url(&format!("{MAP}/sessions/{id}/frames"));
        let (alone, _) = send_all(s.client.clone(), url, frames.clone()).await;
        for (i, (a, b)) in answers.iter().zip(&alone).enumerate() {
            assert_eq!(a, b, "session {k}, frame {i}: together vs alone");
        }
        assert_eq!(delete(&s, &id).await, 204);
    }
    eprintln!("with the replay: {:?}", t_start.elapsed());
}
