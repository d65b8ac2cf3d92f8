//! Issue 12: nothing a request or a saved map can do takes the server down, and no
//! acknowledged edit is lost. One test (or more) per finding, against the router on a
//! loopback port; the tests that need the real binary are in `server_process.rs`.

mod common;

use serde_json::{Value, json};
use std::sync::Arc;
use std::time::{Duration, Instant};
use vlgloc::server::ServerConfig;

use common::server::{TestServer, frame_request, start};

async fn get_map(s: &TestServer) -> (Value, String) {
    let r = s
        .client
        .get(s.url("/api/maps/demo-store"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let etag = r.headers()["etag"].to_str().unwrap().to_string();
    (r.json().await.unwrap(), etag)
}

fn put_request(s: &TestServer, body: String, if_match: Option<&str>) -> reqwest::RequestBuilder {
    let mut req = s
        .client
        .put(s.url("/api/maps/demo-store/footprints"))
        .header("content-type", "application/geo+json")
        .body(body);
    if let Some(v) = if_match {
        req = req.header("If-Match", v);
    }
    req
}

fn square(id: &str, label: &str, x: f64, y: f64, side: f64) -> Value {
    json!({
        "type": "Feature",
        "properties": {"id": id, "label": label},
        "geometry": {"type": "Polygon", "coordinates": [[[x, y], [x + side, y], [x + side, y + side], [x, y + side], [x, y]]]},
    })
}

// ---------------------------------------------------------------------------------------
// 0. An acknowledged edit is never lost
// ---------------------------------------------------------------------------------------

/// Six editors, each in a loop: GET the map, add a footprint of its own, PUT it with the
/// ETag of that GET as If-Match, retrying from the GET when the save is refused as stale.
/// Every acknowledged edit must be in the final map.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn concurrent_editors_lose_no_acknowledged_edit() {
    const EDITORS: usize = 6;
    const EDITS_EACH: usize = 20;
    let s = Arc::new(start(|_| {}).await);
    let mut tasks = vec![];
    for editor in 0..EDITORS {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            let mut acknowledged = vec![];
            let mut refused = 0;
            while acknowledged.len() < EDITS_EACH {
                let (map, etag) = get_map(&s).await;
                let mut fc = map["footprints"].clone();
                let id = format!("editor-{editor}-edit-{}", acknowledged.len());
                let (x, y) = (
                    0.2 + 0.3 * acknowledged.len() as f64,
                    0.1 + 0.9 * editor as f64,
                );
                fc["features"]
                    .as_array_mut()
                    .unwrap()
                    .push(square(&id, "mark", x, y, 0.05));
                let r = put_request(&s, fc.to_string(), Some(&etag))
                    .send()
                    .await
                    .unwrap();
                match r.status().as_u16() {
                    200 => acknowledged.push(id),
                    409 | 412 => refused += 1,
                    other => panic!(
                        "editor {editor}: PUT answered {other}: {}",
                        r.text().await.unwrap()
                    ),
                }
            }
            (acknowledged, refused)
        }));
    }
    let mut acknowledged = vec![];
    let mut refused = 0;
    for t in tasks {
        let (a, r) = t.await.unwrap();
        acknowledged.extend(a);
        refused += r;
    }
    let (map, _) = get_map(&s).await;
    let ids: std::collections::HashSet<&str> = map["footprints"]["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["properties"]["id"].as_str().unwrap())
        .collect();
    let lost: Vec<&String> = acknowledged
        .iter()
        .filter(|id| !ids.contains(id.as_str()))
        .collect();
    eprintln!(
        "concurrent editors: {} edits acknowledged, {} kept, {refused} stale saves refused and retried",
        acknowledged.len(),
        acknowledged.len() - lost.len()
    );
    assert!(lost.is_empty(), "acknowledged edits lost: {lost:?}");
}

// ---------------------------------------------------------------------------------------
// 1. Request-sized allocations are bounded before allocating
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn heatmap_cells_are_bounded_before_allocating() {
    let s = start(|_| {}).await;
    for cell in [1e-9, 1e-6, 1e-3] {
        let mut req = frame_request("frame-02", 1000);
        req["heatmap_cell_m"] = json!(cell);
        let r = s.post_localize(&req).await;
        assert_eq!(r.status(), 422, "heatmap_cell_m {cell}");
        let v: Value = r.json().await.unwrap();
        let detail = v["detail"].as_str().unwrap();
        assert!(
            detail.contains("heatmap") && detail.contains("at most"),
            "{detail}"
        );
    }
    // A sensible cell size still works.
    let mut req = frame_request("frame-02", 1000);
    req["heatmap_cell_m"] = json!(0.05);
    assert_eq!(s.post_localize(&req).await.status(), 200);
}

#[tokio::test(flavor = "multi_thread")]
async fn beams_cameras_and_hypotheses_are_bounded() {
    let s = start(|_| {}).await;
    let mut req = frame_request("frame-02", 1000);
    req["scan"]["ranges"] = json!(vec![1.0; 30_000]);
    let r = s.post_localize(&req).await;
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    assert!(
        v["detail"].as_str().unwrap().contains("--max-scan-beams"),
        "{v}"
    );
    let mut req = frame_request("frame-02", 1000);
    req["detections"]["cameras"] = json!(vec![vec!["snack"]; 20]);
    let r = s.post_localize(&req).await;
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    assert!(
        v["detail"].as_str().unwrap().contains("--max-cameras"),
        "{v}"
    );
    let r = s.post_localize(&frame_request("frame-02", 2_000_001)).await;
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    assert!(
        v["detail"].as_str().unwrap().contains("--max-hypotheses"),
        "{v}"
    );
}

// ---------------------------------------------------------------------------------------
// 2. No quadratic work from one request
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn floods_of_names_are_refused_quickly() {
    let s = start(|_| {}).await;
    // Under the 4 MiB JSON cap; every name a label that is not excluded, so each one was
    // compared with every exclusion before (360,000 × 50,000 comparisons).
    let names: Vec<&str> = vec!["drink"; 120_000];
    let excluded: Vec<&str> = vec!["snack"; 50_000];
    let body = json!({
        "detections": {"cameras": [names, names, names]},
        "exclude_labels": excluded,
        "hypotheses": 1000,
    });
    let t = Instant::now();
    let r = tokio::time::timeout(Duration::from_secs(20), s.post_localize(&body))
        .await
        .expect("answered within 20 s");
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    assert!(v["detail"].as_str().unwrap().contains("at most"), "{v}");
    eprintln!("a 360,000-name request refused in {:?}", t.elapsed());
}

// ---------------------------------------------------------------------------------------
// 3. One saved map never takes down later reads
// ---------------------------------------------------------------------------------------

fn circle(id: &str, n: usize, radius: f64) -> Value {
    // Millimetres, so that 200,000 vertices stay under the 4 MiB body cap.
    let mm = |v: f64| (v * 1000.0).round() / 1000.0;
    let mut ring: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            [mm(5.0 + radius * a.cos()), mm(3.5 + radius * a.sin())]
        })
        .collect();
    ring.push(ring[0]);
    json!({
        "type": "Feature",
        "properties": {"id": id, "label": "round"},
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    })
}

#[tokio::test(flavor = "multi_thread")]
async fn a_200k_vertex_polygon_is_answered_quickly() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let mut fc = map["footprints"].clone();
    // 200,000 distinct vertices (3 mm apart on a 100 m circle), valid, under 4 MiB.
    fc["features"]
        .as_array_mut()
        .unwrap()
        .push(circle("huge", 200_000, 100.0));
    let t = Instant::now();
    let r = tokio::time::timeout(
        Duration::from_secs(20),
        put_request(&s, fc.to_string(), Some(&etag)).send(),
    )
    .await
    .expect("answered within 20 s")
    .unwrap();
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    let detail = v["detail"].as_str().unwrap();
    assert!(
        detail.contains("vertices") && detail.contains("at most"),
        "{detail}"
    );
    eprintln!("200,000-vertex polygon refused in {:?}", t.elapsed());
    // Reads still work and nothing changed.
    assert_eq!(get_map(&s).await.1, etag);
}

#[tokio::test(flavor = "multi_thread")]
async fn overlap_warnings_are_capped_and_summarised() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let mut fc = map["footprints"].clone();
    let features = fc["features"].as_array_mut().unwrap();
    for i in 0..2000 {
        features.push(square(&format!("pile-{i}"), "pile", 1.0, 1.0, 0.5));
    }
    let r = put_request(&s, fc.to_string(), Some(&etag))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "{}", r.text().await.unwrap());
    let t = Instant::now();
    let (map, _) = tokio::time::timeout(Duration::from_secs(20), get_map(&s))
        .await
        .expect("GET answered within 20 s");
    let warnings = map["warnings"].as_array().unwrap();
    assert!(warnings.len() <= 101, "{} warnings", warnings.len());
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("more")),
        "a summary of the rest: {warnings:?}"
    );
    eprintln!("GET of 2000 overlapping squares in {:?}", t.elapsed());
}

#[tokio::test(flavor = "multi_thread")]
async fn labels_have_a_length_limit() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let mut fc = map["footprints"].clone();
    fc["features"][0]["properties"]["label"] = json!("x".repeat(100_000));
    let r = put_request(&s, fc.to_string(), Some(&etag))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let v: Value = r.json().await.unwrap();
    let detail = v["detail"].as_str().unwrap();
    assert!(
        detail.contains("label") && detail.contains("at most 200"),
        "{detail}"
    );
    assert!(
        detail.len() < 1000,
        "the label itself is not echoed: {detail}"
    );
}

// ---------------------------------------------------------------------------------------
// 4. Browser attacks on a loopback server
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn foreign_hosts_are_refused_421() {
    let s = start(|_| {}).await;
    let r = s
        .client
        .get(s.url("/api/maps/demo-store"))
        .header("host", "rebound.attacker.example")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 421);
    // The bound address and localhost are fine.
    for host in [s.addr.to_string(), format!("localhost:{}", s.addr.port())] {
        let r = s
            .client
            .get(s.url("/api/maps"))
            .header("host", &host)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{host}");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn cross_origin_changes_are_refused_403() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let r = put_request(&s, map["footprints"].to_string(), Some(&etag))
        .header("origin", "https://attacker.example")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 403);
    let r = s
        .client
        .post(s.url("/api/maps/demo-store/localize"))
        .header("origin", "https://attacker.example")
        .json(&frame_request("frame-02", 1000))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 403);
    // The editor's own origin is fine.
    let r = s
        .client
        .post(s.url("/api/maps/demo-store/localize"))
        .header("origin", &s.base)
        .json(&frame_request("frame-02", 1000))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}

#[tokio::test(flavor = "multi_thread")]
async fn restore_needs_if_match() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let mut fc = map["footprints"].clone();
    fc["features"][0]["properties"]["label"] = json!("mint");
    assert_eq!(
        put_request(&s, fc.to_string(), Some(&etag))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
    let old = etag.trim_matches('"');
    let r = s
        .client
        .post(s.url(&format!("/api/maps/demo-store/history/{old}/restore")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 428);
    assert_eq!(
        get_map(&s).await.0["footprints"]["features"][0]["properties"]["label"],
        "mint"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn localize_needs_a_json_or_multipart_content_type() {
    let s = start(|_| {}).await;
    let r = s
        .client
        .post(s.url("/api/maps/demo-store/localize"))
        .header("content-type", "text/plain")
        .body(frame_request("frame-02", 1000).to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 415);
}

// ---------------------------------------------------------------------------------------
// 5. Admission before reading a large body
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn a_full_queue_refuses_before_reading_the_body() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let s = start(|c| c.limits.max_queue = 1).await;
    let slow = tokio::spawn(
        s.client
            .post(s.url("/api/maps/demo-store/localize"))
            .json(&frame_request("frame-02", 2_000_000))
            .send(),
    );
    tokio::time::sleep(Duration::from_millis(300)).await;
    // Announce 30 MB and send none of it: the answer must not wait for the body.
    let mut tcp = tokio::net::TcpStream::connect(s.addr).await.unwrap();
    let head = format!(
        "POST /api/maps/demo-store/localize HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nContent-Length: 30000000\r\n\r\n",
        s.addr
    );
    tcp.write_all(head.as_bytes()).await.unwrap();
    let mut buf = vec![0u8; 4096];
    let n = tokio::time::timeout(Duration::from_secs(5), tcp.read(&mut buf))
        .await
        .expect("an answer without the body")
        .unwrap();
    let text = String::from_utf8_lossy(&buf[..n]);
    assert!(text.starts_with("HTTP/1.1 503"), "{text}");
    assert!(text.to_lowercase().contains("retry-after"), "{text}");
    assert_eq!(slow.await.unwrap().unwrap().status(), 200);
}

// ---------------------------------------------------------------------------------------
// 6. Recognition has one deadline
// ---------------------------------------------------------------------------------------

/// An endpoint that accepts connections and never answers: with 60 s per attempt and 3
/// retries the recognition would take minutes; its deadline ends it.
#[tokio::test(flavor = "multi_thread")]
async fn recognition_ends_at_its_deadline() {
    use vlgloc::vlm::openai::OpenAiRecognizer;
    use vlgloc::vlm::{OpenAiConfig, RecognitionRequest, Recognizer};
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(async move {
        let mut held = vec![];
        while let Ok((socket, _)) = listener.accept().await {
            held.push(socket);
        }
    });
    let cfg = OpenAiConfig {
        base_url: format!("http://{addr}/v1"),
        model: "m".into(),
        timeout: Duration::from_secs(60),
        deadline: Duration::from_millis(800),
        retries: 3,
        ..Default::default()
    };
    let recognizer = OpenAiRecognizer::new(cfg, None, 1 << 20, 4096).unwrap();
    let png = {
        let img = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 10, 10]));
        vlgloc::files::image::encode_png(&img).unwrap()
    };
    let request = RecognitionRequest {
        cameras: vec!["front".into(), "left".into(), "right".into()],
        images: (0..3)
            .map(|i| vlgloc::vlm::CameraImage::new(format!("image{i}"), png.clone()))
            .collect(),
        labels: vec!["snack".into()],
        excluded: vec![],
    };
    let t = Instant::now();
    let e = recognizer.recognize(&request).await.unwrap_err();
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    assert_eq!(e.http_status(), 504, "{e}");
    assert!(
        e.to_string().contains("deadline") || e.to_string().contains("timeout"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------
// 7. The Rerun servers stay on loopback
// ---------------------------------------------------------------------------------------

#[test]
fn rerun_servers_stay_on_loopback_when_the_api_does_not() {
    let c = ServerConfig::new("maps".into(), "0.0.0.0:8080".parse().unwrap());
    assert_eq!(c.rerun_web.bind_ip, "127.0.0.1");
    let c = ServerConfig::new("maps".into(), "127.0.0.1:8080".parse().unwrap());
    assert_eq!(c.rerun_web.bind_ip, "127.0.0.1");
}

// ---------------------------------------------------------------------------------------
// 8. HTTP conventions
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn if_match_follows_rfc_9110() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let body = |label: &str| {
        let mut fc = map["footprints"].clone();
        fc["features"][0]["properties"]["label"] = json!(label);
        fc.to_string()
    };
    // A stale tag: 412 with the current version.
    let r = put_request(&s, body("a"), Some("\"0000000000000000\""))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 412);
    assert_eq!(
        r.headers()["content-type"].to_str().unwrap(),
        "application/problem+json"
    );
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"], "precondition_failed");
    assert_eq!(v["status"], 412);
    assert!(v["title"].is_string() && v["detail"].is_string(), "{v}");
    assert_eq!(v["current_version"], etag.trim_matches('"'));
    // A weak tag never matches (If-Match uses the strong comparison).
    let r = put_request(&s, body("b"), Some(&format!("W/{etag}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 412);
    // A list holding the current tag matches.
    let r = put_request(
        &s,
        body("c"),
        Some(&format!("\"1111111111111111\", {etag}")),
    )
    .send()
    .await
    .unwrap();
    assert_eq!(r.status(), 200);
    // `*` matches whatever is current.
    let r = put_request(&s, body("d"), Some("*")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    // Garbage is a 400.
    let r = put_request(&s, body("e"), Some("not a tag"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 400);
    // A stale restore is a 412 too.
    let h: Value = s.get_json("/api/maps/demo-store/history").await;
    let first = h["versions"][0]["version"].as_str().unwrap().to_string();
    let r = s
        .client
        .post(s.url(&format!("/api/maps/demo-store/history/{first}/restore")))
        .header("If-Match", "\"0000000000000000\"")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 412);
}

#[tokio::test(flavor = "multi_thread")]
async fn errors_are_problem_json_keeping_error_and_detail() {
    let s = start(|_| {}).await;
    let r = s.client.get(s.url("/api/maps/nope")).send().await.unwrap();
    assert_eq!(r.status(), 404);
    assert_eq!(
        r.headers()["content-type"].to_str().unwrap(),
        "application/problem+json"
    );
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"], "not_found");
    assert_eq!(v["status"], 404);
    assert_eq!(v["title"], "Not Found");
    assert!(v["detail"].as_str().unwrap().contains("nope"));
}

// ---------------------------------------------------------------------------------------
// 9. History: no-op saves, retention
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn a_no_op_save_adds_no_version() {
    let s = start(|_| {}).await;
    let (map, etag) = get_map(&s).await;
    let history = || async {
        s.client
            .get(s.url("/api/maps/demo-store/history"))
            .send()
            .await
            .unwrap()
            .json::<Value>()
            .await
            .unwrap()["versions"]
            .as_array()
            .unwrap()
            .len()
    };
    let before = history().await;
    let r = put_request(&s, map["footprints"].to_string(), Some(&etag))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["version"], etag.trim_matches('"'));
    assert_eq!(history().await, before);
    assert!(
        !s.map_dir().join(".history").exists()
            || std::fs::read_dir(s.map_dir().join(".history"))
                .unwrap()
                .count()
                == before
    );
}

// ---------------------------------------------------------------------------------------
// 10. Health
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread")]
async fn healthz_answers() {
    let s = start(|_| {}).await;
    let r = s.client.get(s.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["status"], "ok");
}

// ---------------------------------------------------------------------------------------
// 11. Secrets
// ---------------------------------------------------------------------------------------

#[test]
fn the_server_config_debug_hides_the_token() {
    let mut c = ServerConfig::new("maps".into(), "127.0.0.1:8080".parse().unwrap());
    c.edit_token = Some("hunter2-very-secret".into());
    let debug = format!("{c:?}");
    assert!(!debug.contains("hunter2"), "{debug}");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_token_must_match_exactly() {
    let s = start(|c| c.edit_token = Some("s3cret-token".into())).await;
    let (map, etag) = get_map(&s).await;
    for given in ["s3cret", "s3cret-token-and-more", "S3CRET-TOKEN", ""] {
        let r = put_request(&s, map["footprints"].to_string(), Some(&etag))
            .header("Authorization", format!("Bearer {given}"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 401, "{given:?}");
    }
    let r = put_request(&s, map["footprints"].to_string(), Some(&etag))
        .header("Authorization", "Bearer s3cret-token")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}

// ---------------------------------------------------------------------------------------
// Measurements (not run by default):
// cargo test --release --test hardening validation_timings -- --ignored --nocapture
// ---------------------------------------------------------------------------------------

#[test]
#[ignore]
fn validation_timings() {
    use vlgloc::map::{Footprint, FootprintMap, Polygon};
    let n = 200_000;
    let ring: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            [5.0 + a.cos(), 3.5 + a.sin()]
        })
        .collect();
    let t = Instant::now();
    vlgloc::map::ring::validate_ring(&ring).unwrap();
    eprintln!(
        "ring validity of a 200,000-vertex polygon: {:?}",
        t.elapsed()
    );
    let squares = FootprintMap::new(
        (0..20_000)
            .map(|i| {
                Footprint::new(
                    format!("s{i}"),
                    "pile",
                    Polygon::rectangle([1.0, 1.0], [1.5, 1.5]),
                )
            })
            .collect(),
    );
    let map = common::footprint_map(squares);
    let t = Instant::now();
    let report = vlgloc::map::check::check_map(&map);
    eprintln!(
        "check of 20,000 overlapping squares: {:?}, {} warnings listed, last: {}",
        t.elapsed(),
        report.warnings.len(),
        report.warnings.last().unwrap()
    );
}
