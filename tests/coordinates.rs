//! Issue 33, items 10 and 11: limits that hold on every path. A map's footprints fit in a
//! bounded box (`MAX_MAP_EXTENT_M`) and every position is within the ±`MAX_COORDINATE_M`
//! that f32 poses keep to 1 mm, at load (the CLI), at save (the server's PUT) and in every
//! request (a session's start, a localization's ground truth and scan, a frame's poses).

mod common;

use common::server::{TestServer, frame_request, start};
use serde_json::{Value, json};

fn square(id: &str, x: f64, y: f64, side: f64) -> Value {
    json!({
        "type": "Feature",
        "properties": {"id": id, "label": "shelf"},
        "geometry": {"type": "Polygon", "coordinates": [[[x, y], [x + side, y], [x + side, y + side], [x, y + side], [x, y]]]},
    })
}

/// The demo store's footprints with `extra` appended.
fn demo_footprints_with(extra: Value) -> Value {
    let text =
        std::fs::read_to_string(common::demo_store_dir().join("footprints.geojson")).unwrap();
    let mut fc: Value = serde_json::from_str(&text).unwrap();
    fc["features"].as_array_mut().unwrap().push(extra);
    fc
}

async fn put_footprints(s: &TestServer, fc: &Value) -> (u16, String) {
    let r = s
        .client
        .get(s.url("/api/maps/demo-store"))
        .send()
        .await
        .unwrap();
    let etag = r.headers()["etag"].to_str().unwrap().to_string();
    let r = s
        .client
        .put(s.url("/api/maps/demo-store/footprints"))
        .header("content-type", "application/geo+json")
        .header("If-Match", etag)
        .body(fc.to_string())
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    let v: Value = r.json().await.unwrap_or(Value::Null);
    (status, v["detail"].as_str().unwrap_or_default().to_string())
}

async fn post(s: &TestServer, path: &str, body: &Value) -> (u16, Value) {
    let r = s
        .client
        .post(s.url(&format!("/api/maps/demo-store{path}")))
        .json(body)
        .send()
        .await
        .unwrap();
    (r.status().as_u16(), r.json().await.unwrap_or(Value::Null))
}

fn detail(v: &Value) -> &str {
    v["detail"].as_str().unwrap_or_default()
}

/// The start of an answer, for a failed assertion's message (a frame's answer is long).
fn short(v: &Value) -> String {
    v.to_string().chars().take(300).collect()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_50_km_footprint_is_refused_at_save_naming_the_feature_and_the_bound() {
    let s = start(|_| {}).await;
    let (status, detail) = put_footprints(
        &s,
        &demo_footprints_with(square("huge", 0.0, 0.0, 50_000.0)),
    )
    .await;
    assert_eq!(status, 422, "{detail}");
    assert!(
        detail.contains(r#"(id "huge")"#) && detail.contains("±10000 m"),
        "{detail}"
    );
    // Within the coordinates but wider than a map may be: the box's cap is named.
    let (status, detail) = put_footprints(
        &s,
        &demo_footprints_with(square("wide", -4000.0, 0.0, 5000.0)),
    )
    .await;
    assert_eq!(status, 422, "{detail}");
    assert!(
        detail.contains(r#"(id "wide")"#)
            && detail.contains("2000 m")
            && detail.contains("MAX_MAP_EXTENT_M"),
        "{detail}"
    );
}

/// A copy of the demo store whose footprints hold a 50 km square.
fn demo_store_with_a_50_km_footprint() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    common::copy_dir(&common::demo_store_dir(), d.path());
    let fc = demo_footprints_with(square("huge", 0.0, 0.0, 50_000.0));
    std::fs::write(d.path().join("footprints.geojson"), fc.to_string()).unwrap();
    d
}

#[test]
fn a_50_km_footprint_is_refused_at_load_by_check_map_and_localize() {
    let d = demo_store_with_a_50_km_footprint();
    let map = d.path().to_str().unwrap().to_string();
    let frame = format!("{map}/frames/frame-02");
    for args in [
        vec!["check-map", map.as_str()],
        vec![
            "localize",
            "--map",
            &map,
            "--frame",
            &frame,
            "--hypotheses",
            "20000",
        ],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_vlgloc"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            stderr.contains(r#"(id "huge")"#) && stderr.contains("±10000 m"),
            "{args:?}: {stderr}"
        );
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn a_session_start_out_of_range_is_refused_naming_start_pose_y() {
    let s = start(|_| {}).await;
    for y in [1e30, 1e7] {
        let body = json!({"particles": 1000, "start": {"pose": {"x": 1.0, "y": y, "theta": 0.0}}});
        let (status, v) = post(&s, "/sessions", &body).await;
        assert_eq!(status, 422, "y = {y}: {}", short(&v));
        assert!(
            detail(&v).contains("`start.pose.y`") && detail(&v).contains("±10000 m"),
            "{v}"
        );
    }
    // A start on the map still opens a session.
    let body = json!({"particles": 1000, "start": {"pose": [5.4, 2.7, 0.0]}});
    let (status, v) = post(&s, "/sessions", &body).await;
    assert_eq!(status, 201, "on the map: {}", short(&v));
}

#[tokio::test(flavor = "multi_thread")]
async fn localize_request_poses_out_of_range_are_refused() {
    let s = start(|_| {}).await;
    let mut body = frame_request("frame-02", 2000);
    body["ground_truth"] = json!([1.0, 1e7, 0.0]);
    let (status, v) = post(&s, "/localize", &body).await;
    assert_eq!(status, 422, "{}", short(&v));
    assert!(detail(&v).contains("`ground_truth.y`"), "{v}");

    let mut body = frame_request("frame-02", 2000);
    body["scan"]["pose"] = json!([-2e4, 0.0, 0.0]);
    let (status, v) = post(&s, "/localize", &body).await;
    assert_eq!(status, 422, "{}", short(&v));
    assert!(detail(&v).contains("`pose.x`"), "{v}");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_frame_pose_out_of_range_is_refused() {
    let s = start(|_| {}).await;
    let (status, v) = post(&s, "/sessions", &json!({"particles": 1000})).await;
    assert_eq!(status, 201, "{}", short(&v));
    let id = v["id"].as_str().unwrap().to_string();
    let mut frame = frame_request("frame-02", 0);
    frame.as_object_mut().unwrap().remove("hypotheses");
    for (field, pose) in [
        ("ground_truth", json!([1.0, 1e7, 0.0])),
        ("odometry", json!({"x": 1e30, "y": 0.0, "theta": 0.0})),
    ] {
        let mut body = frame.clone();
        body[field] = pose;
        let (status, v) = post(&s, &format!("/sessions/{id}/frames"), &body).await;
        assert_eq!(status, 422, "{field}: {}", short(&v));
        assert!(detail(&v).contains(&format!("`{field}.")), "{v}");
    }
}
