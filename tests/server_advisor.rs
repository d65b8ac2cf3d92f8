//! The advisor's route, the opt-in localization log and the exclude mode, against the real
//! server on a loopback port.

mod common;

use common::server::{TestServer, start};
use serde_json::{Value, json};

/// POST a JSON body to one of the demo store's routes: the status and the JSON answer.
async fn post(s: &TestServer, route: &str, body: &Value) -> (u16, Value) {
    let r = s
        .client
        .post(s.url(&format!("/api/maps/demo-store/{route}")))
        .json(body)
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    (status, r.json().await.unwrap_or(Value::Null))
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

/// A vision-only request from a sample frame, with its ground truth (so the log records
/// what the map predicts there).
fn frame_request(id: &str) -> Value {
    let mut v = common::server::frame_request_with_truth(id, 50000);
    v["scan"] = Value::Null;
    v["mode"] = json!("vision");
    v["frame"] = json!(id);
    v
}

#[tokio::test(flavor = "multi_thread")]
async fn advice_on_the_saved_map_and_on_a_what_if_relabel() {
    let s = start(|_| {}).await;
    let (status, a) = post(&s, "advise", &quick(json!({}))).await;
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
    let (status, b) = post(
        &s,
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
    let (status, _) = post(&off, "localize", &frame_request("frame-01")).await;
    assert_eq!(status, 200);
    let log = |s: &TestServer| s.maps.path().join("demo-store/localizations.jsonl");
    assert!(!log(&off).exists(), "no log without --log-localizations");
    let (status, e) = post(&off, "advise", &quick(json!({"confusion": "log"}))).await;
    assert_eq!(status, 422, "{e}");
    assert!(
        e["detail"].as_str().unwrap().contains("log-localizations"),
        "{e}"
    );

    let s = start(|c| c.log_localizations = true).await;
    for f in ["frame-01", "frame-02", "frame-03"] {
        let (status, v) = post(&s, "localize", &frame_request(f)).await;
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
    let (status, a) = post(
        &s,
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
    let (status, unlabel) = post(&s, "localize", &req).await;
    assert_eq!(status, 200);
    assert!(unlabel.get("exclude_mode").is_none());
    req["exclude_mode"] = "remove".into();
    let (status, remove) = post(&s, "localize", &req).await;
    assert_eq!(status, 200, "{remove}");
    assert_eq!(remove["exclude_mode"], "remove");
    req["exclude_mode"] = "erase".into();
    let (status, _) = post(&s, "localize", &req).await;
    assert_eq!(status, 400);

    let (status, e) = post(&s, "advise", &json!({"confusion": "bogus"})).await;
    assert_eq!(status, 422, "{e}");
    let (status, _) = post(&s, "advise", &json!({"unknown": 1})).await;
    assert_eq!(status, 400);
    // A grid a request may not ask for: refused before it is allocated.
    let (status, e) = post(
        &s,
        "advise",
        &json!({"grid": {"step_m": 0.01, "headings": 360}, "suggestions": 0}),
    )
    .await;
    assert_eq!(status, 422, "{e}");
    assert!(e["detail"].as_str().unwrap().contains("poses"), "{e}");
    let (status, e) = post(
        &s,
        "advise",
        &quick(json!({"exclude_labels": ["no such label"]})),
    )
    .await;
    assert_eq!(status, 422, "{e}");
    let (status, e) = post(
        &s,
        "advise",
        &quick(json!({"confusion": {"labels": {"gum": {"recall": 3}}}})),
    )
    .await;
    assert_eq!(status, 422, "{e}");
}

/// The lines of a streamed advice.
async fn stream_lines(s: &TestServer, body: &Value) -> (String, Vec<Value>) {
    let r = s
        .client
        .post(s.url("/api/maps/demo-store/advise"))
        .json(body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let media = r.headers()["content-type"].to_str().unwrap().to_string();
    let text = r.text().await.unwrap();
    let lines = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    (media, lines)
}

#[tokio::test(flavor = "multi_thread")]
async fn a_streamed_advice_paints_the_layer_band_by_band_and_answers_as_the_plain_one() {
    let s = start(|_| {}).await;
    let (status, plain) = post(&s, "advise", &quick(json!({"suggestions": 3}))).await;
    assert_eq!(status, 200, "{plain}");
    let (media, lines) =
        stream_lines(&s, &quick(json!({"suggestions": 3, "progress": true}))).await;
    assert_eq!(media, "application/x-ndjson");
    assert_eq!(lines[0]["progress"]["stage"], "signatures", "{}", lines[0]);
    let layers: Vec<&Value> = lines
        .iter()
        .filter(|l| l["progress"]["stage"] == "layer")
        .collect();
    let bands = vlgloc::advisor::LAYER_BANDS;
    assert_eq!(layers.len(), bands);
    for (k, l) in layers.iter().enumerate() {
        assert_eq!(l["progress"]["done"], k + 1);
        assert_eq!(l["progress"]["of"], bands);
        assert!(
            l["progress"]["layer"]["png"]
                .as_str()
                .unwrap()
                .starts_with("data:image/png;base64,")
        );
    }
    // A partial layer has fewer painted pixels than the whole: its PNG differs.
    assert_ne!(
        layers[0]["progress"]["layer"]["png"],
        layers[bands - 1]["progress"]["layer"]["png"]
    );
    let candidates = lines
        .iter()
        .filter(|l| l["progress"]["stage"] == "suggestions")
        .count();
    assert_eq!(
        candidates as u64,
        plain["stats"]["candidates"].as_u64().unwrap()
    );
    let last = lines.last().unwrap();
    let answer = &last["answer"];
    for k in [
        "coverage",
        "mean_expected_error_m",
        "suggestions",
        "grid",
        "layer",
    ] {
        assert_eq!(answer[k], plain[k], "{k}");
    }
    assert_eq!(
        layers[bands - 1]["progress"]["layer"],
        answer["layer"],
        "the last band's layer is the answer's"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn a_streamed_advice_dropped_by_its_reader_frees_the_worker() {
    let s = start(|_| {}).await;
    let mut r = s
        .client
        .post(s.url("/api/maps/demo-store/advise"))
        .json(&quick(
            json!({"suggestions": 50, "progress": true, "samples": 64}),
        ))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let first = r.chunk().await.unwrap().unwrap();
    assert!(String::from_utf8_lossy(&first).contains("progress"));
    drop(r);
    // The next request gets the worker and answers.
    let (status, a) = post(&s, "advise", &quick(json!({"suggestions": 0}))).await;
    assert_eq!(status, 200, "{a}");
}
