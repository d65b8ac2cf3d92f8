//! The advisor's route, the opt-in localization log and the exclude mode, against the real
//! server on a loopback port.

mod common;

use serde_json::{Value, json};
use std::net::SocketAddr;
use std::sync::Arc;
use vlgloc::server::{AppState, ServerConfig, api};

struct TestServer {
    base: String,
    maps: tempfile::TempDir,
    client: reqwest::Client,
}

async fn start(configure: impl FnOnce(&mut ServerConfig)) -> TestServer {
    let maps = tempfile::tempdir().unwrap();
    common::copy_dir(&common::demo_store_dir(), &maps.path().join("demo-store"));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr: SocketAddr = listener.local_addr().unwrap();
    let mut config = ServerConfig::new(maps.path().to_path_buf(), addr);
    configure(&mut config);
    let app = api::router(Arc::new(AppState::new(config)));
    tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
    TestServer {
        base: format!("http://{addr}"),
        maps,
        client: reqwest::Client::new(),
    }
}

impl TestServer {
    async fn post(&self, route: &str, body: &Value) -> (u16, Value) {
        let r = self
            .client
            .post(format!("{}/api/maps/demo-store/{route}", self.base))
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }
}

/// Small and quick: a coarse grid and population.
fn quick(extra: Value) -> Value {
    let mut v = json!({
        "grid": {"step_m": 0.5, "headings": 8, "population": 50000},
        "samples": 8,
    });
    for (k, x) in extra.as_object().unwrap() {
        v[k] = x.clone();
    }
    v
}

fn frame_request(id: &str) -> Value {
    let dir = common::demo_store_dir().join("frames").join(id);
    let read = |f: &str| {
        serde_json::from_str::<Value>(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
    };
    let pose = read("pose.json");
    json!({
        "detections": read("detections.json"),
        "mode": "vision",
        "hypotheses": 50000,
        "ground_truth": [pose["x"], pose["y"], pose["theta"]],
        "frame": id,
    })
}

#[tokio::test(flavor = "multi_thread")]
async fn advice_on_the_saved_map_and_on_a_what_if_relabel() {
    let s = start(|_| {}).await;
    let (status, a) = s.post("advise", &quick(json!({}))).await;
    assert_eq!(status, 200, "{a}");
    assert_eq!(a["model"], "perfect detections");
    assert!(a["coverage"].as_f64().unwrap() > 0.0);
    assert!(
        a["layer"]["png"]
            .as_str()
            .unwrap()
            .starts_with("data:image/png;base64,")
    );
    assert_eq!(a["layer"]["extent"].as_array().unwrap().len(), 4);
    assert_eq!(a["legend"][0]["error_m"], 0.0);
    assert_eq!(a["signatures_reused"], false);
    assert_eq!(a["what_if"], false);
    assert!(!a["suggestions"].as_array().unwrap().is_empty());

    // The editor's unsaved document: the second `drink` fridge relabeled. Same geometry, so
    // the signatures are reused, and the prediction changes.
    let mut fc: Value = serde_json::from_str(
        &std::fs::read_to_string(s.maps.path().join("demo-store/footprints.geojson")).unwrap(),
    )
    .unwrap();
    let drink = fc["features"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .rfind(|f| f["properties"]["label"] == "drink")
        .unwrap();
    drink["properties"]["label"] = "beer".into();
    let (status, b) = s
        .post(
            "advise",
            &quick(json!({"footprints": fc, "suggestions": 0})),
        )
        .await;
    assert_eq!(status, 200, "{b}");
    assert_eq!(b["signatures_reused"], true);
    assert_eq!(b["what_if"], true);
    assert!(b["suggestions"].as_array().unwrap().is_empty());
    assert!(
        b["mean_expected_error_m"].as_f64().unwrap() < a["mean_expected_error_m"].as_f64().unwrap(),
        "a distinct label for one fridge helps: {} vs {}",
        b["mean_expected_error_m"],
        a["mean_expected_error_m"]
    );
    // The saved file is untouched.
    assert!(
        std::fs::read_to_string(s.maps.path().join("demo-store/footprints.geojson"))
            .unwrap()
            .contains("\"drink-fridge-2\"")
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn the_log_is_opt_in_and_feeds_the_confusion_model() {
    let off = start(|_| {}).await;
    let (status, _) = off.post("localize", &frame_request("frame-01")).await;
    assert_eq!(status, 200);
    let log = |s: &TestServer| s.maps.path().join("demo-store/localizations.jsonl");
    assert!(!log(&off).exists(), "no log without --log-localizations");
    let (status, e) = off
        .post("advise", &quick(json!({"confusion": "log"})))
        .await;
    assert_eq!(status, 422, "{e}");
    assert!(
        e["detail"].as_str().unwrap().contains("log-localizations"),
        "{e}"
    );

    let s = start(|c| c.log_localizations = true).await;
    for f in ["frame-01", "frame-02", "frame-03"] {
        let (status, v) = s.post("localize", &frame_request(f)).await;
        assert_eq!(status, 200, "{v}");
    }
    let text = std::fs::read_to_string(log(&s)).unwrap();
    let records: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 3);
    assert_eq!(records[0]["source"], "server");
    assert_eq!(records[0]["frame"], "frame-01");
    // frame-01's front camera reports snack while facing gum: logged with the truth.
    assert!(records[0]["cameras"][0]["predicted_at_ground_truth"].is_array());
    let (status, a) = s
        .post(
            "advise",
            &quick(json!({"confusion": "log", "suggestions": 0})),
        )
        .await;
    assert_eq!(status, 200, "{a}");
    assert!(
        a["model"]
            .as_str()
            .unwrap()
            .contains("3 logged localizations"),
        "{}",
        a["model"]
    );
    assert!(
        a["confusion"]["labels"]
            .as_object()
            .unwrap()
            .contains_key("gum")
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn exclude_mode_and_bad_advice_requests() {
    let s = start(|_| {}).await;
    let mut req = frame_request("frame-02");
    req["exclude_labels"] = json!(["snack"]);
    let (status, unlabel) = s.post("localize", &req).await;
    assert_eq!(status, 200);
    assert!(unlabel.get("exclude_mode").is_none());
    req["exclude_mode"] = "remove".into();
    let (status, remove) = s.post("localize", &req).await;
    assert_eq!(status, 200, "{remove}");
    assert_eq!(remove["exclude_mode"], "remove");
    req["exclude_mode"] = "erase".into();
    let (status, _) = s.post("localize", &req).await;
    assert_eq!(status, 400);

    let (status, e) = s.post("advise", &json!({"confusion": "bogus"})).await;
    assert_eq!(status, 422, "{e}");
    let (status, _) = s.post("advise", &json!({"unknown": 1})).await;
    assert_eq!(status, 400);
    let (status, e) = s
        .post(
            "advise",
            &quick(json!({"exclude_labels": ["no such label"]})),
        )
        .await;
    assert_eq!(status, 422, "{e}");
    let (status, e) = s
        .post(
            "advise",
            &quick(json!({"confusion": {"labels": {"gum": {"recall": 3}}}})),
        )
        .await;
    assert_eq!(status, 422, "{e}");
}
