//! The JSON API against the real server on a loopback port.

mod common;

use common::server::frame_request_with_truth as frame_request;

use common::server::{TestServer, start};

async fn get_map(s: &TestServer) -> (serde_json::Value, String) {
    let r = s
        .client
        .get(s.url("/api/maps/demo-store"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let etag = r.headers()["etag"]
        .to_str()
        .unwrap()
        .trim_matches('"')
        .to_string();
    let v: serde_json::Value = r.json().await.unwrap();
    assert_eq!(v["version"], etag.as_str(), "the ETag is the version");
    (v, etag)
}

async fn put(
    s: &TestServer,
    body: &serde_json::Value,
    if_match: Option<&str>,
) -> reqwest::Response {
    let mut req = s
        .client
        .put(s.url("/api/maps/demo-store/footprints"))
        .header("content-type", "application/geo+json")
        .body(body.to_string());
    if let Some(v) = if_match {
        req = req.header("If-Match", format!("\"{v}\""));
    }
    req.send().await.unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn save_and_load_round_trip_preserves_unknown_properties() {
    let s = start(|_| {}).await;
    let (map, version) = get_map(&s).await;
    let mut fc = map["footprints"].clone();
    fc["features"][0]["properties"]["planogram"] =
        serde_json::json!({"shelf": 3, "facings": [1, 2]});
    fc["features"][0]["properties"]["label"] = serde_json::json!("mint");
    fc["features"][0]["bbox"] = serde_json::json!([0, 0, 1, 1]);
    let r = put(&s, &fc, Some(&version)).await;
    assert_eq!(r.status(), 200);
    let saved: serde_json::Value = r.json().await.unwrap();
    let (back, new_version) = get_map(&s).await;
    assert_eq!(saved["version"], new_version.as_str());
    assert_ne!(new_version, version);
    let f = &back["footprints"]["features"][0];
    assert_eq!(f["properties"]["planogram"]["facings"][1], 2);
    assert_eq!(f["properties"]["label"], "mint");
    assert_eq!(f["bbox"], serde_json::json!([0, 0, 1, 1]));
    // On disk too, and loadable by the library.
    let disk = vlgloc::map::MapDir::load(&s.map_dir()).unwrap();
    assert_eq!(disk.footprints.footprints[0].label, "mint");
    // History has both versions, and restoring the first brings "mint" back out.
    let h: serde_json::Value = s.get_json("/api/maps/demo-store/history").await;
    let versions: Vec<&str> = h["versions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["version"].as_str().unwrap())
        .collect();
    assert_eq!(versions, vec![version.as_str(), new_version.as_str()]);
    let r = s
        .client
        .post(s.url(&format!("/api/maps/demo-store/history/{version}/restore")))
        .header("If-Match", format!("\"{new_version}\""))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let (restored, _) = get_map(&s).await;
    assert_ne!(
        restored["footprints"]["features"][0]["properties"]["label"],
        "mint"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn stale_and_unconditional_saves_are_refused() {
    let s = start(|_| {}).await;
    let (map, version) = get_map(&s).await;
    let fc = map["footprints"].clone();
    let r = put(&s, &fc, None).await;
    assert_eq!(r.status(), 428);
    let r = put(&s, &fc, Some("0000000000000000")).await;
    assert_eq!(r.status(), 412);
    let body: serde_json::Value = r.json().await.unwrap();
    assert_eq!(body["error"], "precondition_failed");
    assert_eq!(body["current_version"], version.as_str());
    assert!(body["detail"].as_str().unwrap().contains("someone else"));
}

#[tokio::test(flavor = "multi_thread")]
async fn concurrent_saves_have_exactly_one_winner_and_lose_nothing() {
    let s = start(|_| {}).await;
    let (map, version) = get_map(&s).await;
    let edits: Vec<serde_json::Value> = (0..6)
        .map(|i| {
            let mut fc = map["footprints"].clone();
            fc["features"][0]["properties"]["label"] = serde_json::json!(format!("edit-{i}"));
            fc
        })
        .collect();
    // Six editors save at once, all based on the same version.
    let tasks: Vec<_> = edits
        .into_iter()
        .map(|fc| {
            let (client, url, version) = (
                s.client.clone(),
                s.url("/api/maps/demo-store/footprints"),
                version.clone(),
            );
            tokio::spawn(async move {
                client
                    .put(url)
                    .header("If-Match", version)
                    .header("content-type", "application/geo+json")
                    .body(fc.to_string())
                    .send()
                    .await
                    .unwrap()
                    .status()
                    .as_u16()
            })
        })
        .collect();
    let mut statuses = vec![];
    for t in tasks {
        statuses.push(t.await.unwrap());
    }
    assert_eq!(
        statuses.iter().filter(|&&c| c == 200).count(),
        1,
        "{statuses:?}"
    );
    assert_eq!(
        statuses.iter().filter(|&&c| c == 412).count(),
        5,
        "{statuses:?}"
    );
    // The winner's edit is what is stored, and it is in the history.
    let (now, current) = get_map(&s).await;
    let label = now["footprints"]["features"][0]["properties"]["label"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(label.starts_with("edit-"));
    let h: serde_json::Value = s.get_json("/api/maps/demo-store/history").await;
    assert!(
        h["versions"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v["version"] == current.as_str())
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn malformed_geojson_is_rejected_with_the_feature_named() {
    let s = start(|_| {}).await;
    let (_, version) = get_map(&s).await;
    let r = s
        .client
        .put(s.url("/api/maps/demo-store/footprints"))
        .header("If-Match", &version)
        .header("content-type", "application/geo+json")
        .body(r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"x","label":""},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1],[0,0]]]}}]}"#)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let body: serde_json::Value = r.json().await.unwrap();
    assert!(body["detail"].as_str().unwrap().contains("\"x\""), "{body}");
    let r = s
        .client
        .put(s.url("/api/maps/demo-store/footprints"))
        .header("If-Match", &version)
        .header("content-type", "application/geo+json")
        .body("{oops")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    // Nothing changed.
    assert_eq!(get_map(&s).await.1, version);
}

#[tokio::test(flavor = "multi_thread")]
async fn oversize_uploads_are_refused() {
    let s = start(|c| {
        c.limits.max_body_bytes = 64 * 1024;
        c.limits.max_json_bytes = 64 * 1024;
    })
    .await;
    let big = "x".repeat(200 * 1024);
    let r = s
        .client
        .post(s.url("/api/maps/demo-store/localize"))
        .header("content-type", "application/json")
        .body(big)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 413);
}

#[tokio::test(flavor = "multi_thread")]
async fn map_names_cannot_escape_the_maps_directory() {
    let s = start(|_| {}).await;
    for name in [
        "..%2F..%2Fetc",
        "%2Fetc%2Fpasswd",
        "..",
        ".history",
        "demo-store%2F..%2F..",
    ] {
        let r = s
            .client
            .get(s.url(&format!("/api/maps/{name}")))
            .send()
            .await
            .unwrap();
        assert!(
            matches!(r.status().as_u16(), 400 | 404),
            "{name}: {}",
            r.status()
        );
        let body: serde_json::Value = r.json().await.unwrap();
        assert!(body["error"].is_string());
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn edits_need_the_token_when_one_is_set() {
    let s = start(|c| c.edit_token = Some("s3cret".into())).await;
    let (map, version) = get_map(&s).await;
    let r = put(&s, &map["footprints"], Some(&version)).await;
    assert_eq!(r.status(), 401);
    let r = s
        .client
        .put(s.url("/api/maps/demo-store/footprints"))
        .header("If-Match", &version)
        .header("content-type", "application/geo+json")
        .header("Authorization", "Bearer s3cret")
        .body(map["footprints"].to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}

async fn localize_json(s: &TestServer, body: &serde_json::Value) -> serde_json::Value {
    s.post_localize(body).await.json().await.unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn localize_a_demo_frame() {
    let s = start(|_| {}).await;
    let r = s.post_localize(&frame_request("frame-03", 300_000)).await;
    assert_eq!(r.status(), 200);
    let v: serde_json::Value = r.json().await.unwrap();
    assert_eq!(v["mode"], "fused");
    assert!(v["error_m"].as_f64().unwrap() < 0.3, "{}", v["error_m"]);
    // The answer as nav2's /initialpose takes it: the pose and its covariance.
    assert_eq!(v["ros"]["header"]["frame_id"], "map");
    assert_eq!(v["ros"]["pose"]["pose"]["position"]["x"], v["x"]);
    assert_eq!(v["ros"]["pose"]["covariance"][0], v["covariance"][0][0]);
    assert_eq!(v["ros"]["pose"]["covariance"][35], v["covariance"][2][2]);
    assert_eq!(v["cameras"].as_array().unwrap().len(), 3);
    assert_eq!(v["rays"]["estimate"].as_array().unwrap().len(), 30);
    assert_eq!(v["rays"]["ground_truth"].as_array().unwrap().len(), 30);
    assert!(
        v["heatmap"]["png"]
            .as_str()
            .unwrap()
            .starts_with("data:image/png;base64,")
    );
    assert_eq!(
        v["cameras"][0]["recognized"],
        v["cameras"][0]["predicted_at_ground_truth"]
    );
    // An ablation: excluding a recognized label drops it from the observation.
    let mut req = frame_request("frame-03", 100_000);
    req["exclude_labels"] = serde_json::json!(["snack"]);
    let v: serde_json::Value = s
        .client
        .post(s.url("/api/maps/demo-store/localize"))
        .json(&req)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(v["cameras"].as_array().unwrap().iter().all(|c| {
        !c["recognized"]
            .as_array()
            .unwrap()
            .contains(&"snack".into())
    }));
    assert_eq!(v["preprocessing_reused"], true);
    // Relabeling a footprint keeps the preprocessing; moving one rebuilds it.
    let (map, version) = get_map(&s).await;
    let mut fc = map["footprints"].clone();
    fc["features"][0]["properties"]["label"] = serde_json::json!("mint");
    let version = put(&s, &fc, Some(&version))
        .await
        .json::<serde_json::Value>()
        .await
        .unwrap()["version"]
        .as_str()
        .unwrap()
        .to_string();
    let v = localize_json(&s, &frame_request("frame-03", 1000)).await;
    assert_eq!(
        v["preprocessing_reused"], true,
        "relabeling must not rebuild the table"
    );
    let ring = &mut fc["features"][0]["geometry"]["coordinates"][0];
    for p in ring.as_array_mut().unwrap() {
        p[0] = serde_json::json!(p[0].as_f64().unwrap() + 0.05);
    }
    assert_eq!(put(&s, &fc, Some(&version)).await.status(), 200);
    let v = localize_json(&s, &frame_request("frame-03", 1000)).await;
    assert_eq!(v["preprocessing_reused"], false);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_full_queue_answers_503_with_retry_after() {
    let s = start(|c| c.limits.max_queue = 1).await;
    let slow = s
        .client
        .post(s.url("/api/maps/demo-store/localize"))
        .json(&frame_request("frame-02", 2_000_000))
        .send();
    let slow = tokio::spawn(slow);
    // Give the first request time to take the only slot.
    tokio::time::sleep(std::time::Duration::from_millis(150)).await;
    let r = s.post_localize(&frame_request("frame-02", 1000)).await;
    assert_eq!(r.status(), 503);
    assert!(r.headers().contains_key("retry-after"));
    assert_eq!(slow.await.unwrap().unwrap().status(), 200);
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_localize_requests_are_explained() {
    let s = start(|_| {}).await;
    let r = s
        .post_localize(&serde_json::json!({"detections": {"cameras": [["snack"]]}}))
        .await;
    assert_eq!(r.status(), 422);
    let v: serde_json::Value = r.json().await.unwrap();
    assert!(v["detail"].as_str().unwrap().contains("rig has 3"), "{v}");
    let r = s.post_localize(&serde_json::json!({"hypotheses": 5})).await;
    assert_eq!(r.status(), 422);
    let r = s
        .client
        .post(s.url("/api/maps/nope/localize"))
        .json(&serde_json::json!({}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
}

#[tokio::test(flavor = "multi_thread")]
async fn localize_with_extents() {
    use vlgloc::localizer::{PrepareOptions, PreparedMap};
    let s = start(|_| {}).await;
    let map = common::demo_store();
    let prepared = PreparedMap::new(&map, &PrepareOptions::default()).unwrap();
    let mut req = frame_request("frame-02", 200_000);
    let truth = &req["ground_truth"];
    let pose = vlgloc::Pose2::new(
        truth[0].as_f64().unwrap(),
        truth[1].as_f64().unwrap(),
        truth[2].as_f64().unwrap(),
    );
    let located = vlgloc::sim::sensors::on_map::simulate_detections_with_extents(
        prepared.exact.as_ref(),
        &prepared.rays,
        &map.footprints.label_table(),
        pose,
        30,
    )
    .unwrap();
    req["mode"] = serde_json::json!("vision");
    req["detections"] = serde_json::to_value(&located).unwrap();
    assert!(req["detections"].to_string().contains("\"extent\""));
    let v = localize_json(&s, &req).await;
    let x = &v["extents"];
    assert!(x.is_object(), "{v}");
    assert_eq!(x["rays_per_camera"], serde_json::json!([10, 10, 10]));
    assert_eq!(x["rays_at_estimate"].as_array().unwrap().len(), 30);
    assert!(
        x["extent_score_at_ground_truth"].as_i64().unwrap() > 0,
        "{x}"
    );
    let first = &x["reported"][0][0];
    assert!(
        first["label"].is_string() && first["extent"].is_array() && first["yaw_rad"].is_array()
    );
    assert!(v["error_m"].as_f64().unwrap() < 0.5, "{}", v["error_m"]);

    // Switched off: the labels alone, exactly as without extents.
    req["extent"] = serde_json::json!({"enabled": false});
    let off = localize_json(&s, &req).await;
    assert!(off["extents"].is_null());
    let mut plain = req.clone();
    plain["detections"] = serde_json::to_value(located.without_extents()).unwrap();
    plain.as_object_mut().unwrap().remove("extent");
    let p = localize_json(&s, &plain).await;
    for k in ["x", "y", "theta", "score", "max_score", "mean_score"] {
        assert_eq!(off[k], p[k], "{k}");
    }

    // An invalid extent names the camera and the label.
    let r = s
        .post_localize(&serde_json::json!({"detections": {"cameras": [[], [{"label": "drink", "extent": [0.8, 0.3]}], []]}}))
        .await;
    assert_eq!(r.status(), 400);
    let v: serde_json::Value = r.json().await.unwrap();
    let detail = v["detail"].as_str().unwrap();
    assert!(
        detail.contains("camera 1") && detail.contains("drink"),
        "{detail}"
    );
    let r = s
        .post_localize(&serde_json::json!({"extent": {"tolerance_deg": -1}, "detections": {"cameras": [["snack"], [], []]}}))
        .await;
    assert_eq!(r.status(), 422);
}

#[tokio::test(flavor = "multi_thread")]
async fn serves_the_editor_and_json_404s_beside_it() {
    let web = tempfile::tempdir().unwrap();
    std::fs::write(
        web.path().join("index.html"),
        "<!doctype html><title>editor</title>",
    )
    .unwrap();
    let dir = web.path().to_path_buf();
    let s = start(move |c| c.web_dir = Some(dir)).await;
    let r = s.client.get(s.url("/")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert!(r.text().await.unwrap().contains("<title>editor</title>"));
    let r = s
        .client
        .get(s.url("/api/nothing/here"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
    assert_eq!(
        r.json::<serde_json::Value>().await.unwrap()["error"],
        "not_found"
    );
    // Without a built editor, / explains how to build it.
    let s = start(|_| {}).await;
    let r = s.client.get(s.url("/")).send().await.unwrap();
    assert!(r.text().await.unwrap().contains("run.sh"));
}

/// `--max-prepared-bytes`: past the budget the least recently used map is forgotten (and
/// prepared again when next asked for); `/healthz` counts what is kept.
#[tokio::test(flavor = "multi_thread")]
async fn prepared_maps_are_kept_within_their_byte_budget() {
    async fn reused(s: &TestServer, map: &str) -> bool {
        let r = s
            .client
            .post(s.url(&format!("/api/maps/{map}/localize")))
            .json(&frame_request("frame-03", 20_000))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        let v: serde_json::Value = r.json().await.unwrap();
        v["preprocessing_reused"].as_bool().unwrap()
    }
    for (budget, kept) in [
        (1, 1),
        (vlgloc::server::config::DEFAULT_MAX_PREPARED_BYTES, 2),
    ] {
        let s = start(|c| c.max_prepared_bytes = budget).await;
        common::copy_dir(&s.map_dir(), &s.maps.path().join("twin"));
        assert!(!reused(&s, "demo-store").await);
        assert!(reused(&s, "demo-store").await);
        assert!(!reused(&s, "twin").await);
        let h = s.get_json("/healthz").await;
        assert_eq!(h["prepared_maps"], kept, "{h}");
        assert!(h["prepared_bytes"].as_u64().unwrap() > 1_000_000, "{h}");
        assert_eq!(h["max_prepared_bytes"], budget);
        // Over the budget the demo store was forgotten and is prepared again.
        assert_eq!(reused(&s, "demo-store").await, kept == 2);
    }
}
