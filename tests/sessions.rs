//! Tracking sessions over the API (issue 14): a session follows the demo store's drive
//! (`maps/demo-store/drives/retail-walk`) to the truth; closed, expired and unknown
//! sessions answer 404 saying which; the caps answer 503; bad frames 422; the sample frames
//! (no odometry) are tracked with a warning; a map saved meanwhile is reported.

mod common;

use common::server::{TestServer, start};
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
    let a = create(&s, json!({"particles": 3000, "method": "vo"})).await;
    let _b = create(&s, json!({"particles": 3000})).await;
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
    let (status, v, _) = post(&s, "/sessions", &json!({"particles": 8000})).await;
    assert_eq!(status, 503, "{v}");
    assert!(
        v["detail"]
            .as_str()
            .unwrap()
            .contains("--max-session-particles"),
        "{v}"
    );
    create(&s, json!({"particles": 7000})).await;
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
