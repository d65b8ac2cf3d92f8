//! Recognizers: the OpenAI-compatible backend against a Chat Completions server started in
//! the test (127.0.0.1, port 0), the answer cache, the replay backend, the OCR backend on
//! rendered images, and the `recognize` command.
//!
//! OCR precision/recall on rendered frames (the numbers in docs/guide/recognizers.md):
//! `cargo test --release --test vlm ocr_precision_recall -- --nocapture`
//! (`VLGLOC_OCR_EVAL_POSES=100` for a larger sample).

mod common;

use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vlgloc::Pose2;
use vlgloc::sim::render::{RenderConfig, World};
use vlgloc::vlm::cache::AnswerCache;
use vlgloc::vlm::ocr::OcrRecognizer;
use vlgloc::vlm::openai::OpenAiRecognizer;
use vlgloc::vlm::{
    self, ApiKey, CameraImage, OcrConfig, OpenAiConfig, RecognitionRequest, Recognizer, VlmError,
};

const KEY: &str = "sk-test-SECRET-0123456789abcdefXYZ";

/// What the mock server answers, in order (then `Ok` with the default content).
#[derive(Clone, Debug)]
enum Reply {
    Content(String),
    Status(u16, Vec<(&'static str, String)>, String),
    Body(String),
    Delay(Duration, Box<Reply>),
}

/// `n` replies of `content`, each after `delay`.
fn delayed(n: usize, delay: Duration, content: &str) -> Vec<Reply> {
    (0..n)
        .map(|_| Reply::Delay(delay, Box::new(Reply::Content(content.into()))))
        .collect()
}

#[derive(Default)]
struct Mock {
    script: Mutex<VecDeque<Reply>>,
    default_content: Mutex<String>,
    bodies: Mutex<Vec<Value>>,
    auth: Mutex<Vec<Option<String>>>,
}

impl Mock {
    fn requests(&self) -> usize {
        self.bodies.lock().unwrap().len()
    }
    fn body(&self, i: usize) -> Value {
        self.bodies.lock().unwrap()[i].clone()
    }
}

fn completion(content: &str) -> Value {
    json!({
        "id": "chatcmpl-test",
        "object": "chat.completion",
        "model": "test-model",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 1000, "completion_tokens": 12, "total_tokens": 1012},
    })
}

fn respond(reply: Reply) -> std::pin::Pin<Box<dyn std::future::Future<Output = Response> + Send>> {
    Box::pin(async move {
        match reply {
            Reply::Content(c) => axum::Json(completion(&c)).into_response(),
            Reply::Body(b) => {
                (StatusCode::OK, [("content-type", "application/json")], b).into_response()
            }
            Reply::Status(code, headers, body) => {
                let mut r = (StatusCode::from_u16(code).unwrap(), body).into_response();
                for (k, v) in headers {
                    r.headers_mut().insert(k, v.parse().unwrap());
                }
                r
            }
            Reply::Delay(d, inner) => {
                tokio::time::sleep(d).await;
                respond(*inner).await
            }
        }
    })
}

async fn chat(State(mock): State<Arc<Mock>>, headers: HeaderMap, body: String) -> Response {
    let v: Value = serde_json::from_str(&body).unwrap_or(Value::Null);
    mock.bodies.lock().unwrap().push(v);
    let auth = headers
        .get("authorization")
        .and_then(|h| h.to_str().ok())
        .map(str::to_string);
    mock.auth.lock().unwrap().push(auth.clone());
    let next = mock.script.lock().unwrap().pop_front();
    let reply =
        next.unwrap_or_else(|| Reply::Content(mock.default_content.lock().unwrap().clone()));
    // A careless server that echoes the credential in its errors.
    let reply = match reply {
        Reply::Status(c, h, b) => {
            Reply::Status(c, h, b.replace("$AUTH", auth.as_deref().unwrap_or("")))
        }
        r => r,
    };
    respond(reply).await
}

/// Start the mock server; returns its base URL (`http://127.0.0.1:PORT/v1`).
async fn start(mock: Arc<Mock>) -> String {
    let app = axum::Router::new()
        .route("/v1/chat/completions", axum::routing::post(chat))
        .with_state(mock);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(async move {
        axum::serve(listener, app).await.unwrap();
    });
    format!("http://{addr}/v1")
}

fn mock(script: Vec<Reply>, default_content: &str) -> Arc<Mock> {
    let m = Mock::default();
    *m.script.lock().unwrap() = script.into();
    *m.default_content.lock().unwrap() = default_content.to_string();
    Arc::new(m)
}

fn config(url: &str) -> OpenAiConfig {
    OpenAiConfig {
        base_url: url.to_string(),
        model: "test-model".into(),
        api_key: ApiKey::new(KEY),
        key_env: "TEST_KEY_VAR".into(),
        timeout: Duration::from_secs(5),
        retries: 2,
        backoff: Duration::from_millis(1),
        max_backoff: Duration::from_millis(5),
        ..Default::default()
    }
}

fn recognizer(cfg: OpenAiConfig, cache: Option<AnswerCache>) -> OpenAiRecognizer {
    OpenAiRecognizer::new(cfg, cache, vlm::DEFAULT_MAX_IMAGE_BYTES, 8192).unwrap()
}

fn small_png(seed: u8) -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 12, |x, y| {
        image::Rgb([seed, x as u8 * 10, y as u8 * 10])
    });
    vlgloc::files::image::encode_png(&img).unwrap()
}

fn labels() -> Vec<String> {
    ["bread", "cup noodle", "drink", "snack"]
        .map(String::from)
        .to_vec()
}

fn request(n: usize) -> RecognitionRequest {
    let names = ["front", "left", "right"];
    RecognitionRequest {
        cameras: (0..n).map(|i| names[i % 3].to_string()).collect(),
        images: (0..n)
            .map(|i| CameraImage::new(format!("{}.png", names[i % 3]), small_png(i as u8)))
            .collect(),
        labels: labels(),
        excluded: vec![],
    }
}

#[tokio::test]
async fn a_request_per_camera_with_model_prompt_image_and_schema() {
    let m = mock(vec![], r#"{"objects": ["snack", "drink"]}"#);
    let url = start(m.clone()).await;
    let r = recognizer(config(&url), None)
        .recognize(&request(3))
        .await
        .unwrap();
    assert_eq!(m.requests(), 3, "one request per camera");
    for i in 0..3 {
        let b = m.body(i);
        assert_eq!(b["model"], "test-model");
        let content = b["messages"][0]["content"].as_array().unwrap();
        let text = content[0]["text"].as_str().unwrap();
        assert_eq!(
            text,
            "You are an image recognition assistant. From the list below, identify only the objects that are clearly visible in the image. Include partially visible objects. Do not include any object if you are not confident it is present. Object list: [\"bread\",\"cup noodle\",\"drink\",\"snack\"]"
        );
        let images: Vec<&Value> = content
            .iter()
            .filter(|p| p["type"] == "image_url")
            .collect();
        assert_eq!(images.len(), 1, "one image part");
        assert!(
            images[0]["image_url"]["url"]
                .as_str()
                .unwrap()
                .starts_with("data:image/png;base64,")
        );
        let schema = &b["response_format"]["json_schema"]["schema"];
        assert_eq!(b["response_format"]["type"], "json_schema");
        assert_eq!(
            schema["properties"]["objects"]["items"]["enum"],
            json!(labels())
        );
    }
    assert!(
        m.auth
            .lock()
            .unwrap()
            .iter()
            .all(|a| a.as_deref() == Some(&format!("Bearer {KEY}") as &str))
    );
    assert_eq!(r.backend, "openai");
    assert_eq!(r.model.as_deref(), Some("test-model"));
    for c in &r.cameras {
        assert_eq!(c.labels, vec!["drink", "snack"]);
        assert!(c.unmatched.is_empty());
        assert_eq!(c.usage.unwrap().total_tokens, 1012);
        assert!(c.latency_ms >= 0.0);
        assert!(!c.cached);
    }
    assert_eq!(r.total_usage().unwrap().total_tokens, 3036);
    let j = r.to_json();
    assert_eq!(j["cameras"][0], json!(["drink", "snack"]));
    assert_eq!(j["unmatched"], json!([[], [], []]));
    assert_eq!(j["raw"][1], r#"{"objects": ["snack", "drink"]}"#);
    assert!(!j.to_string().contains(KEY));
}

#[tokio::test]
async fn vlm_extents_add_one_instruction_a_schema_and_located_labels() {
    let answer = r#"{"objects": [{"label": "snack", "extent": [0.1, 0.35]}, {"label": "drink", "extent": [0.6, 0.9]}, {"label": "Drinks", "extent": [0.95, 0.2]}, {"label": "pillar", "extent": [0.0, 0.1]}]}"#;
    let m = mock(vec![], answer);
    let url = start(m.clone()).await;
    let cfg = OpenAiConfig {
        extents: true,
        ..config(&url)
    };
    let r = recognizer(cfg, None).recognize(&request(1)).await.unwrap();
    let b = m.body(0);
    let text = b["messages"][0]["content"][0]["text"].as_str().unwrap();
    assert_eq!(
        text,
        format!(
            "{} {}",
            vlm::prompt(&labels()),
            vlm::prompt::EXTENT_INSTRUCTION
        )
    );
    let items = &b["response_format"]["json_schema"]["schema"]["properties"]["objects"]["items"];
    assert_eq!(items["properties"]["label"]["enum"], json!(labels()));
    assert_eq!(items["required"], json!(["label", "extent"]));
    let c = &r.cameras[0];
    assert_eq!(c.labels, vec!["drink", "snack"]);
    assert_eq!(c.unmatched, vec!["pillar"]);
    let located: Vec<(&str, [f64; 2])> = c
        .extents
        .iter()
        .map(|e| (e.label.as_str(), [e.extent.u0, e.extent.u1]))
        .collect();
    assert_eq!(located, vec![("snack", [0.1, 0.35]), ("drink", [0.6, 0.9])]);
    // The reversed extent is dropped with a note naming the camera and the label; the
    // label it came with may be elsewhere too.
    assert_eq!(c.unlocated, vec!["drink"]);
    assert!(
        c.notes
            .iter()
            .any(|n| n.contains("front") && n.contains("drink") && n.contains("u0")),
        "{:?}",
        c.notes
    );
    let j = r.to_json();
    assert_eq!(
        j["cameras"][0],
        json!([{"label": "drink", "extent": [0.6, 0.9]}, "drink", {"label": "snack", "extent": [0.1, 0.35]}])
    );
    // What `vlgloc recognize` prints is a detections file the localizer reads back.
    let d = vlgloc::observation::Detections::from_json_str(&j.to_string(), "printed").unwrap();
    assert!(d.has_extents());

    // Without the flag the prompt is the paper's, verbatim, and extents in an answer (a
    // model may give them unasked) are kept all the same.
    let m = mock(vec![], answer);
    let url = start(m.clone()).await;
    let r = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap();
    assert_eq!(
        m.body(0)["messages"][0]["content"][0]["text"],
        vlm::prompt(&labels())
    );
    assert_eq!(r.cameras[0].extents.len(), 2);
}

#[test]
fn replay_keeps_recorded_extents() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("d.json");
    std::fs::write(
        &file,
        r#"{"cameras": [[{"label": "snack", "extent": [0.2, 0.4]}, "drink"], [], [{"label": "gum", "extent": [0.0, 1.0]}]]}"#,
    )
    .unwrap();
    let map = common::demo_store();
    let rec = vlm::replay::ReplayRecognizer::from_path(&file).unwrap();
    let req =
        RecognitionRequest::for_map(&map.footprints, &map.rig, vec![], &["gum".into()]).unwrap();
    let r = vlm::recognize_blocking(&rec, &req).unwrap();
    assert_eq!(r.cameras[0].labels, vec!["drink", "snack"]);
    assert_eq!(r.cameras[0].extents.len(), 1);
    assert!(r.cameras[2].extents.is_empty(), "gum is excluded");
    let d = r.detections();
    assert_eq!(d.cameras[0], vec!["drink", "snack"]);
    assert_eq!(
        d.extent(0, 1),
        Some(vlgloc::observation::Extent { u0: 0.2, u1: 0.4 })
    );
    // A file of plain names replays exactly as before.
    let plain =
        vlm::replay::ReplayRecognizer::from_path(&common::demo_store_dir().join("frames/frame-02"))
            .unwrap();
    let r = vlm::recognize_blocking(&plain, &req).unwrap();
    assert!(r.cameras.iter().all(|c| c.extents.is_empty()));
    assert!(!r.detections().has_extents());
}

#[tokio::test]
async fn a_429_with_retry_after_is_waited_out() {
    let m = mock(
        vec![Reply::Status(
            429,
            vec![("retry-after", "1".into())],
            r#"{"error": {"message": "slow down"}}"#.into(),
        )],
        r#"{"objects": ["bread"]}"#,
    );
    let url = start(m.clone()).await;
    let t = Instant::now();
    let r = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap();
    assert_eq!(m.requests(), 2);
    assert!(
        t.elapsed() >= Duration::from_millis(950),
        "waited {:?}",
        t.elapsed()
    );
    assert_eq!(r.cameras[0].labels, vec!["bread"]);
}

#[tokio::test]
async fn a_500_is_retried_and_persistent_errors_are_reported() {
    let m = mock(
        vec![Reply::Status(500, vec![], "boom".into())],
        r#"{"objects": []}"#,
    );
    let url = start(m.clone()).await;
    let r = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap();
    assert_eq!(m.requests(), 2);
    assert!(r.cameras[0].labels.is_empty());

    let m = mock(
        (0..5)
            .map(|_| Reply::Status(503, vec![], "overloaded".into()))
            .collect(),
        "{}",
    );
    let url = start(m.clone()).await;
    let e = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap_err();
    assert_eq!(m.requests(), 3, "first attempt + 2 retries");
    let msg = e.to_string();
    assert!(
        msg.contains("camera 0 (front)") && msg.contains("503") && msg.contains("overloaded"),
        "{msg}"
    );
    assert!(matches!(
        e,
        VlmError::Request {
            status: Some(503),
            ..
        }
    ));

    // Client errors other than 429 are not retried.
    let m = mock(
        vec![Reply::Status(404, vec![], "no such model".into())],
        "{}",
    );
    let url = start(m.clone()).await;
    let e = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap_err();
    assert_eq!(m.requests(), 1);
    assert!(e.to_string().contains("test-model"), "{e}");
}

#[tokio::test]
async fn a_server_that_never_answers_times_out() {
    let m = mock(delayed(3, Duration::from_secs(3), "{}"), "{}");
    let url = start(m.clone()).await;
    let cfg = OpenAiConfig {
        timeout: Duration::from_millis(300),
        retries: 1,
        ..config(&url)
    };
    let t = Instant::now();
    let e = recognizer(cfg, None)
        .recognize(&request(1))
        .await
        .unwrap_err();
    assert!(matches!(e, VlmError::Timeout { attempts: 2, .. }), "{e:?}");
    assert!(
        e.to_string().contains("timeout") && e.to_string().contains("camera 0"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(3));
    assert_eq!(vlm::VlmError::http_status(&e), 504);
}

#[tokio::test]
async fn malformed_responses_and_answers() {
    // Not Chat Completions JSON at all: a clear error.
    let m = mock(vec![Reply::Body("{\"choices\": [".into())], "{}");
    let url = start(m.clone()).await;
    let e = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap_err();
    assert!(matches!(e, VlmError::Response { .. }), "{e:?}");
    assert!(e.to_string().contains("not Chat Completions JSON"), "{e}");

    // Malformed JSON in the answer, free text, code fences: read robustly, and noted.
    for (content, want) in [
        (
            r#"{"objects": ["snack", "cup noodle""#,
            vec!["cup noodle", "snack"],
        ),
        ("I can see Snacks and a drink.", vec![]),
        ("Snacks, drink", vec!["drink", "snack"]),
        ("```json\n{\"objects\": [\"Bread\"]}\n```", vec!["bread"]),
    ] {
        let m = mock(vec![], content);
        let url = start(m.clone()).await;
        let r = recognizer(config(&url), None)
            .recognize(&request(1))
            .await
            .unwrap();
        let c = &r.cameras[0];
        if !want.is_empty() {
            assert_eq!(c.labels, want, "{content:?}");
        }
        assert!(
            !c.notes.is_empty(),
            "{content:?}: a note says how the answer was read"
        );
        assert_eq!(c.raw, content);
    }
}

#[tokio::test]
async fn names_that_are_not_labels_are_unmatched_and_near_misses_reported() {
    let m = mock(
        vec![],
        r#"{"objects": ["snack", "unicorn", "Cup Noodles", "brad"]}"#,
    );
    let url = start(m.clone()).await;
    let r = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap();
    let c = &r.cameras[0];
    assert_eq!(c.labels, vec!["cup noodle", "snack"]);
    assert_eq!(
        c.unmatched,
        vec!["unicorn", "brad"],
        "brad is 1 edit from bread but a 4-letter name is not corrected"
    );
    assert!(
        c.corrections
            .iter()
            .any(|m| m.given == "Cup Noodles" && m.label == "cup noodle")
    );
    let d = r.detections();
    assert_eq!(d.cameras[0], vec!["cup noodle", "snack", "unicorn", "brad"]);
}

#[tokio::test]
async fn an_empty_answer_is_no_objects() {
    let m = mock(vec![], "");
    let url = start(m.clone()).await;
    let r = recognizer(config(&url), None)
        .recognize(&request(2))
        .await
        .unwrap();
    for c in &r.cameras {
        assert!(c.labels.is_empty() && c.unmatched.is_empty());
        assert!(
            c.notes.iter().any(|n| n.contains("empty answer")),
            "{:?}",
            c.notes
        );
    }
}

#[tokio::test]
async fn a_rejected_schema_falls_back_to_free_text() {
    let m = mock(
        vec![Reply::Status(
            400,
            vec![],
            r#"{"error": {"message": "response_format json_schema is not supported"}}"#.into(),
        )],
        "snack",
    );
    let url = start(m.clone()).await;
    let r = recognizer(config(&url), None)
        .recognize(&request(1))
        .await
        .unwrap();
    assert_eq!(m.requests(), 2);
    assert!(m.body(0).get("response_format").is_some());
    assert!(m.body(1).get("response_format").is_none());
    assert_eq!(r.cameras[0].labels, vec!["snack"]);
}

/// Collects everything logged through `tracing`.
#[derive(Clone, Default)]
struct LogBuf(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for LogBuf {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test]
async fn the_api_key_never_appears_in_logs_or_errors() {
    let logs = LogBuf::default();
    let writer = logs.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_max_level(tracing::Level::TRACE)
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .finish();
    let _guard = tracing::subscriber::set_default(subscriber);
    // The server echoes the Authorization header in its error bodies.
    let m = mock(
        vec![
            Reply::Status(
                500,
                vec![],
                r#"{"error": {"message": "internal error for $AUTH"}}"#.into(),
            ),
            Reply::Status(
                401,
                vec![],
                r#"{"error": {"message": "Incorrect API key provided: $AUTH"}}"#.into(),
            ),
        ],
        "{}",
    );
    let url = start(m.clone()).await;
    let rec = recognizer(config(&url), None);
    let e = rec.recognize(&request(1)).await.unwrap_err();
    let msg = e.to_string();
    let debug = format!("{e:?}");
    let logged = String::from_utf8(logs.0.lock().unwrap().clone()).unwrap();
    assert_eq!(m.requests(), 2);
    assert!(msg.contains("401") && msg.contains("TEST_KEY_VAR"), "{msg}");
    assert!(
        logged.contains("retrying"),
        "the retry was logged: {logged}"
    );
    for text in [&msg, &debug, &logged] {
        assert!(!text.contains(KEY), "key leaked: {text}");
        assert!(
            !text.contains("SECRET-0123"),
            "part of the key leaked: {text}"
        );
    }
    let key = ApiKey::new(KEY).unwrap();
    assert!(!format!("{key:?}").contains("SECRET"));
}

#[tokio::test]
async fn bad_images_fail_before_any_request() {
    let m = mock(vec![], "{}");
    let url = start(m.clone()).await;
    let mut req = request(3);
    req.images[1] = CameraImage::new("left.jpg", b"this is not an image".to_vec());
    let e = recognizer(config(&url), None)
        .recognize(&req)
        .await
        .unwrap_err();
    assert!(matches!(e, VlmError::Image { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("camera 1 (left)")
            && msg.contains("left.jpg")
            && msg.contains("not a JPEG, PNG or WebP"),
        "{msg}"
    );
    assert_eq!(vlm::VlmError::http_status(&e), 415);

    let req = request(3);
    let size = req.images[2].bytes.len();
    let small_limit = OpenAiRecognizer::new(config(&url), None, size - 1, 8192).unwrap();
    let e = small_limit.recognize(&req).await.unwrap_err();
    assert!(matches!(e, VlmError::ImageTooLarge { .. }), "{e:?}");
    assert!(e.to_string().contains("exceeds the limit"), "{e}");
    let tiny_side = OpenAiRecognizer::new(config(&url), None, 1 << 20, 8).unwrap();
    let e = tiny_side.recognize(&req).await.unwrap_err();
    assert!(e.to_string().contains("16×12 pixels exceeds 8×8"), "{e}");

    let mut wrong_count = request(3);
    wrong_count.images.pop();
    let e = recognizer(config(&url), None)
        .recognize(&wrong_count)
        .await
        .unwrap_err();
    assert!(
        e.to_string().contains("2 image(s) given for a rig of 3"),
        "{e}"
    );
    assert_eq!(m.requests(), 0, "nothing was sent");
}

#[tokio::test]
async fn downscaled_images_are_sent_as_jpeg() {
    let m = mock(vec![], r#"{"objects": []}"#);
    let url = start(m.clone()).await;
    let cfg = OpenAiConfig {
        max_side: Some(8),
        detail: Some(vlm::Detail::Low),
        ..config(&url)
    };
    recognizer(cfg, None).recognize(&request(1)).await.unwrap();
    let part = &m.body(0)["messages"][0]["content"][1]["image_url"];
    assert!(
        part["url"]
            .as_str()
            .unwrap()
            .starts_with("data:image/jpeg;base64,")
    );
    assert_eq!(part["detail"], "low");
}

#[tokio::test]
async fn answers_are_cached_and_a_label_exclusion_changes_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let m = mock(vec![], r#"{"objects": ["snack"]}"#);
    let url = start(m.clone()).await;
    let cache = || Some(AnswerCache::new(dir.path().to_path_buf()));
    let r1 = recognizer(config(&url), cache())
        .recognize(&request(3))
        .await
        .unwrap();
    assert_eq!(m.requests(), 3);
    assert!(r1.cameras.iter().all(|c| !c.cached));
    // Second run: every answer from the cache, no request.
    let r2 = recognizer(config(&url), cache())
        .recognize(&request(3))
        .await
        .unwrap();
    assert_eq!(m.requests(), 3, "cache hit: no new request");
    assert!(r2.cameras.iter().all(|c| c.cached));
    assert_eq!(r2.cameras[0].labels, r1.cameras[0].labels);
    assert_eq!(r2.cameras[0].usage, r1.cameras[0].usage);
    // Excluding a label changes the prompt, hence the key.
    let mut req = request(3);
    req.labels.retain(|l| l != "snack");
    req.excluded = vec!["snack".into()];
    let r3 = recognizer(config(&url), cache())
        .recognize(&req)
        .await
        .unwrap();
    assert_eq!(m.requests(), 6);
    assert_eq!(
        r3.cameras[0].excluded,
        vec!["snack"],
        "the model still said snack: reported as excluded"
    );
    assert!(r3.cameras[0].labels.is_empty());
    // Another model is another key; no cache (--no-cache) always asks.
    let other = OpenAiConfig {
        model: "other-model".into(),
        ..config(&url)
    };
    recognizer(other, cache())
        .recognize(&request(3))
        .await
        .unwrap();
    assert_eq!(m.requests(), 9);
    recognizer(config(&url), None)
        .recognize(&request(3))
        .await
        .unwrap();
    assert_eq!(m.requests(), 12);
}

#[tokio::test]
async fn concurrency_is_bounded() {
    let m = mock(
        delayed(3, Duration::from_millis(300), "{\"objects\": []}"),
        "{}",
    );
    let url = start(m.clone()).await;
    let t = Instant::now();
    recognizer(config(&url), None)
        .recognize(&request(3))
        .await
        .unwrap();
    let parallel = t.elapsed();
    assert!(
        parallel < Duration::from_millis(850),
        "3 cameras concurrently: {parallel:?}"
    );
    let m = mock(
        delayed(3, Duration::from_millis(300), "{\"objects\": []}"),
        "{}",
    );
    let url = start(m.clone()).await;
    let t = Instant::now();
    let cfg = OpenAiConfig {
        max_concurrency: 1,
        ..config(&url)
    };
    recognizer(cfg, None).recognize(&request(3)).await.unwrap();
    assert!(
        t.elapsed() >= Duration::from_millis(880),
        "one at a time: {:?}",
        t.elapsed()
    );
}

#[test]
fn openai_without_a_key_is_a_configuration_error() {
    let e = OpenAiRecognizer::new(
        OpenAiConfig {
            api_key: None,
            ..Default::default()
        },
        None,
        1 << 20,
        4096,
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("OPENAI_API_KEY"), "{e}");
    // A local server needs none.
    OpenAiRecognizer::new(
        OpenAiConfig {
            base_url: "http://localhost:11434/v1".into(),
            api_key: None,
            ..Default::default()
        },
        None,
        1 << 20,
        4096,
    )
    .unwrap();
}

#[test]
fn replay_from_a_frame_and_exclusions() {
    let map = common::demo_store();
    let frame = common::demo_store_dir().join("frames/frame-02");
    let rec = vlm::replay::ReplayRecognizer::from_path(&frame).unwrap();
    let req =
        RecognitionRequest::for_map(&map.footprints, &map.rig, vec![], &["snack".into()]).unwrap();
    assert!(!req.labels.contains(&"snack".to_string()));
    let r = vlm::recognize_blocking(&rec, &req).unwrap();
    assert_eq!(r.backend, "replay");
    assert_eq!(r.cameras[0].labels, vec!["chocolate", "drink"]);
    assert_eq!(r.cameras[0].excluded, vec!["snack"]);
    let e = RecognitionRequest::for_map(&map.footprints, &map.rig, vec![], &["unicorn".into()])
        .unwrap_err();
    assert!(e.to_string().contains("unicorn"), "{e}");
}

fn tesseract_or_skip(test: &str) -> bool {
    if vlm::ocr::tesseract_available() {
        return true;
    }
    eprintln!(
        "SKIPPED {test}: tesseract is not installed (apt-get install tesseract-ocr; .ci/run installs it)"
    );
    false
}

#[test]
fn ocr_reads_the_signs_of_a_rendered_shelf() {
    if !tesseract_or_skip("ocr_reads_the_signs_of_a_rendered_shelf") {
        return;
    }
    let map = common::boxes(&[
        ("cup noodle", [2.0, -2.5], [2.4, 2.5]),
        ("microwave oven", [-1.6, -0.3], [-1.2, 0.3]),
        ("A7", [-1.0, 2.0], [1.0, 2.4]),
    ]);
    let world = World::new(&map, None).unwrap();
    let cfg = RenderConfig::default();
    let hfov = 87f64.to_radians();
    let shots = [
        (Pose2::new(0.0, 0.0, 0.0), "cup noodle"),
        (Pose2::new(0.0, 0.0, std::f64::consts::PI), "microwave oven"),
        (Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2), "A7"),
    ];
    let images = shots
        .iter()
        .map(|(pose, label)| {
            let img = world.render(*pose, hfov, &cfg).unwrap();
            CameraImage::new(
                format!("{label}.jpg"),
                vlgloc::files::image::encode_jpeg(&img, 80).unwrap(),
            )
        })
        .collect();
    let rig = vlgloc::rig::Rig::default();
    let req = RecognitionRequest::for_map(&map, &rig, images, &[]).unwrap();
    let ocr = OcrRecognizer::new(OcrConfig::default(), None, 1 << 24, 8192);
    let r = vlm::recognize_blocking(&ocr, &req).unwrap();
    assert_eq!(r.backend, "ocr");
    assert!(r.model.as_deref().unwrap().starts_with("tesseract"));
    // Each label's extent is where its sign is: inside the footprint's extent in the image
    // (from 640 rays per camera on the map), give or take two columns.
    let scene = vlgloc::visibility::scene::Scene::from_footprints(&map).unwrap();
    let vis = vlgloc::visibility::exact::ExactVisibility::new(&scene);
    let one_camera = vlgloc::rig::Rig {
        cameras: vec![rig.cameras[0].clone()],
    };
    let rays = vlgloc::visibility::RigRays::from(&one_camera);
    for (c, (pose, label)) in r.cameras.iter().zip(&shots) {
        assert_eq!(
            c.labels,
            vec![label.to_string()],
            "{}: raw {:?}",
            c.camera,
            c.raw
        );
        let truth = vlgloc::sim::sensors::on_map::simulate_detections_with_extents(
            &vis,
            &rays,
            &map.label_table(),
            *pose,
            640,
        )
        .unwrap();
        let want = (0..truth.cameras[0].len())
            .filter(|&j| truth.cameras[0][j] == *label)
            .filter_map(|j| truth.extent(0, j))
            .next()
            .unwrap();
        assert!(!c.extents.is_empty(), "{}: no extent", c.camera);
        for e in &c.extents {
            assert_eq!(e.label, *label);
            let slack = 2.0 / 640.0;
            assert!(
                e.extent.u0 >= want.u0 - slack && e.extent.u1 <= want.u1 + slack,
                "{}: {label} read at {:?}, the footprint spans {want:?}",
                c.camera,
                e.extent
            );
            eprintln!(
                "{label}: sign at {:?} within the footprint's {want:?}",
                e.extent
            );
        }
        assert_eq!(
            c.unlocated,
            vec![label.to_string()],
            "a sign is part of its object"
        );
    }
}

#[test]
fn ocr_answers_are_cached() {
    if !tesseract_or_skip("ocr_answers_are_cached") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let map = common::boxes(&[("snack", [2.0, -2.0], [2.4, 2.0])]);
    let world = World::new(&map, None).unwrap();
    let img = world
        .render(
            Pose2::new(0.0, 0.0, 0.0),
            87f64.to_radians(),
            &RenderConfig::default(),
        )
        .unwrap();
    let jpg = vlgloc::files::image::encode_jpeg(&img, 80).unwrap();
    let req = RecognitionRequest {
        cameras: vec!["front".into()],
        images: vec![CameraImage::new("front.jpg", jpg)],
        labels: vec!["snack".into()],
        excluded: vec![],
    };
    let ocr = || {
        OcrRecognizer::new(
            OcrConfig::default(),
            Some(AnswerCache::new(dir.path().into())),
            1 << 24,
            8192,
        )
    };
    let a = vlm::recognize_blocking(&ocr(), &req).unwrap();
    let b = vlm::recognize_blocking(&ocr(), &req).unwrap();
    assert!(!a.cameras[0].cached && b.cameras[0].cached);
    assert_eq!(a.cameras[0].labels, vec!["snack"]);
    assert_eq!(a.cameras[0].labels, b.cameras[0].labels);
}

/// Poses spread over the demo store's free floor (deterministic), the sample frames first.
fn eval_poses(n: usize) -> Vec<Pose2> {
    use rand::{RngExt, SeedableRng};
    let store = vlgloc::sim::demo_store::generate(&Default::default());
    let mut poses: Vec<Pose2> = store.frames.iter().map(|f| f.pose).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    while poses.len() < n {
        let p = Pose2::new(
            rng.random::<f64>() * 10.0,
            rng.random::<f64>() * 7.0,
            (rng.random::<f64>() - 0.5) * std::f64::consts::TAU,
        );
        let clear = |b: vlgloc::geometry::Aabb| {
            p.x < b.min[0] - 0.35
                || p.x > b.max[0] + 0.35
                || p.y < b.min[1] - 0.35
                || p.y > b.max[1] + 0.35
        };
        if (0.35..9.65).contains(&p.x)
            && (0.35..6.65).contains(&p.y)
            && store.footprints.footprints.iter().all(|f| clear(f.aabb()))
        {
            poses.push(p);
        }
    }
    poses.truncate(n);
    poses
}

/// OCR on rendered demo-store images against the simulator's ground-truth visibility
/// (the labels the rig's rays hit, `sim::sensors::on_map::simulate_detections`).
#[test]
#[expect(clippy::too_many_lines, reason = "one scenario, step by step")]
fn ocr_precision_recall_on_rendered_frames() {
    if !tesseract_or_skip("ocr_precision_recall_on_rendered_frames") {
        return;
    }
    let n: usize = std::env::var("VLGLOC_OCR_EVAL_POSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16);
    let store = vlgloc::sim::demo_store::generate(&Default::default());
    let world = World::new(&store.footprints, Some(&store.occupancy)).unwrap();
    let scene = vlgloc::visibility::scene::Scene::from_footprints(&store.footprints).unwrap();
    let vis = vlgloc::visibility::exact::ExactVisibility::new(&scene);
    let rays = vlgloc::visibility::RigRays::from(&store.rig);
    let table = store.footprints.label_table();
    // The image shows more than the rig's 10 rays per camera hit: also score against dense
    // visibility, one ray per image column.
    let mut dense_rig = store.rig.clone();
    for c in &mut dense_rig.cameras {
        c.rays = 640;
    }
    let dense_rays = vlgloc::visibility::RigRays::from(&dense_rig);
    let ocr = OcrRecognizer::new(OcrConfig::default(), None, 1 << 24, 8192);
    let cfg = RenderConfig::default();
    let (mut tp, mut fp, mut fneg, mut unmatched) = (0usize, 0usize, 0usize, 0usize);
    let (mut dtp, mut dfp, mut dfn) = (0usize, 0usize, 0usize);
    // Extents: how many of the located true labels have their sign's centre on a run of
    // the 640 rays that hit that label.
    let (mut located, mut located_ok) = (0usize, 0usize);
    let t = Instant::now();
    for (k, pose) in eval_poses(n).iter().enumerate() {
        let truth = vlgloc::sim::sensors::on_map::simulate_detections(&vis, &rays, &table, *pose);
        let dense =
            vlgloc::sim::sensors::on_map::simulate_detections(&vis, &dense_rays, &table, *pose);
        let images = world
            .render_rig(*pose, &store.rig, &cfg)
            .unwrap()
            .iter()
            .enumerate()
            .map(|(i, img)| {
                CameraImage::new(
                    format!("pose{k}-cam{i}.jpg"),
                    vlgloc::files::image::encode_jpeg(img, 80).unwrap(),
                )
            })
            .collect();
        let req = RecognitionRequest::for_map(&store.footprints, &store.rig, images, &[]).unwrap();
        let r = vlm::recognize_blocking(&ocr, &req).unwrap();
        let runs = vlgloc::sim::sensors::on_map::simulate_detections_with_extents(
            &vis, &rays, &table, *pose, 640,
        )
        .unwrap();
        for (i, c) in r.cameras.iter().enumerate() {
            for e in &c.extents {
                let spans: Vec<vlgloc::observation::Extent> = (0..runs.cameras[i].len())
                    .filter(|&j| runs.cameras[i][j] == e.label)
                    .filter_map(|j| runs.extent(i, j))
                    .collect();
                if spans.is_empty() {
                    continue;
                }
                located += 1;
                let c = e.extent.centre();
                if spans.iter().any(|s| c >= s.u0 - 0.01 && c <= s.u1 + 0.01) {
                    located_ok += 1;
                }
            }
        }
        for ((c, want), dense_want) in r.cameras.iter().zip(&truth.cameras).zip(&dense.cameras) {
            let hit = c.labels.iter().filter(|l| want.contains(l)).count();
            tp += hit;
            fp += c.labels.len() - hit;
            fneg += want.len() - hit;
            unmatched += c.unmatched.len();
            let hit = c.labels.iter().filter(|l| dense_want.contains(l)).count();
            dtp += hit;
            dfp += c.labels.len() - hit;
            dfn += dense_want.len() - hit;
        }
    }
    let precision = tp as f64 / (tp + fp).max(1) as f64;
    let recall = tp as f64 / (tp + fneg).max(1) as f64;
    println!(
        "OCR on {n} rendered demo-store poses × 3 cameras: precision {precision:.3} ({tp}/{}), recall {recall:.3} ({tp}/{}), {unmatched} unmatched word groups, {:.1} s",
        tp + fp,
        tp + fneg,
        t.elapsed().as_secs_f64()
    );
    let dense_precision = dtp as f64 / (dtp + dfp).max(1) as f64;
    let dense_recall = dtp as f64 / (dtp + dfn).max(1) as f64;
    println!(
        "  against dense visibility (640 rays per camera): precision {dense_precision:.3} ({dtp}/{}), recall {dense_recall:.3} ({dtp}/{})",
        dtp + dfp,
        dtp + dfn
    );
    let located_share = located_ok as f64 / located.max(1) as f64;
    println!(
        "  extents: {located_ok} of {located} located true labels have their sign's centre on that label in the image ({:.3})",
        located_share
    );
    assert!(
        located_share >= 0.9,
        "extents on their label: {located_share:.3}"
    );
    assert!(precision >= 0.85, "precision {precision:.3}");
    assert!(recall >= 0.5, "recall {recall:.3}");
    assert!(
        dense_precision >= 0.9,
        "precision against dense visibility {dense_precision:.3}"
    );
}

#[test]
fn the_recognize_command_replays_and_reads_images() {
    let bin = env!("CARGO_BIN_EXE_vlgloc");
    let map = common::demo_store_dir();
    let out = std::process::Command::new(bin)
        .args(["recognize", "--map"])
        .arg(&map)
        .arg("--frame")
        .arg(map.join("frames/frame-02"))
        .args(["--exclude-label", "drink"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["backend"], "replay");
    assert_eq!(v["cameras"][0], json!(["chocolate", "snack"]));
    assert_eq!(v["excluded"][0], json!(["drink"]));
    assert_eq!(v["cameras"].as_array().unwrap().len(), 3);

    // Not an image: a clear error naming the camera and file.
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("front.jpg");
    std::fs::write(&bad, "text").unwrap();
    let out = std::process::Command::new(bin)
        .args(["recognize", "--backend", "ocr", "--no-cache", "--map"])
        .arg(&map)
        .arg("--images")
        .args([&bad, &bad, &bad])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("camera 0 (front)") && err.contains("front.jpg"),
        "{err}"
    );

    // The bundled frames' rendered images, read by OCR, then localized.
    if !tesseract_or_skip("the_recognize_command_replays_and_reads_images (ocr part)") {
        return;
    }
    let frame = map.join("frames/frame-05");
    let images: Vec<_> = ["front", "left", "right"]
        .iter()
        .map(|c| frame.join(format!("{c}.jpg")))
        .collect();
    let out = std::process::Command::new(bin)
        .args([
            "localize",
            "--json",
            "--hypotheses",
            "200000",
            "--backend",
            "ocr",
            "--no-cache",
            "--map",
        ])
        .arg(&map)
        .arg("--frame")
        .arg(&frame)
        .arg("--images")
        .args(&images)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["recognition"]["backend"], "ocr");
    let seen: usize = v["cameras"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["recognized"].as_array().unwrap().len())
        .sum();
    assert!(
        seen >= 3,
        "OCR read labels from the frame's images: {}",
        v["cameras"]
    );
    assert!(v["error_m"].as_f64().is_some());
}

/// The server's multipart localize runs the recognizer on uploaded images.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn server_multipart_upload_runs_the_recognizer() {
    use vlgloc::server::{AppState, ServerConfig, api};
    let maps = common::demo_store_dir().parent().unwrap().to_path_buf();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let app = api::router(Arc::new(AppState::new(ServerConfig::new(maps, addr))));
    tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
    let url = format!("http://{addr}/api/maps/demo-store/localize");
    let frame = common::demo_store_dir().join("frames/frame-05");
    let form = |options: Value| {
        let mut f = reqwest::multipart::Form::new();
        for (i, cam) in ["front", "left", "right"].iter().enumerate() {
            let bytes = std::fs::read(frame.join(format!("{cam}.jpg"))).unwrap();
            f = f.part(
                format!("image{i}"),
                reqwest::multipart::Part::bytes(bytes).file_name(format!("{cam}.jpg")),
            );
        }
        f.text("options", options.to_string())
    };
    let client = reqwest::Client::new();

    // Replay of uploaded detections through the recognizer path.
    let detections = std::fs::read_to_string(frame.join("detections.json")).unwrap();
    let r = client
        .post(&url)
        .multipart(
            form(json!({"recognizer": "replay", "hypotheses": 20000}))
                .text("detections", detections),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["recognition"]["backend"], "replay");
    assert!(v["cameras"][0]["raw"].is_string() && v["cameras"][0]["latency_ms"].is_number());

    // openai without a key (and not a local server): a clear 503, nothing secret in it.
    if std::env::var_os("OPENAI_API_KEY").is_none() && std::env::var_os("VLGLOC_VLM_URL").is_none()
    {
        let r = client
            .post(&url)
            .multipart(form(json!({"recognizer": "openai", "hypotheses": 20000})))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 503);
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"], "recognizer_not_configured");
        assert!(
            v["detail"].as_str().unwrap().contains("OPENAI_API_KEY"),
            "{v}"
        );
    }

    if !tesseract_or_skip("server_multipart_upload_runs_the_recognizer (ocr part)") {
        return;
    }
    let r = client
        .post(&url)
        .multipart(form(
            json!({"recognizer": "ocr", "hypotheses": 20000, "ground_truth": [8.65, 3.0, 0.5]}),
        ))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["recognition"]["backend"], "ocr");
    let cams = v["cameras"].as_array().unwrap();
    assert_eq!(cams.len(), 3);
    let recognized: usize = cams
        .iter()
        .map(|c| c["recognized"].as_array().unwrap().len())
        .sum();
    assert!(recognized >= 3, "{v}");
    for c in cams {
        assert!(
            c["raw"].is_string() && c["latency_ms"].as_f64().unwrap() >= 0.0,
            "{c}"
        );
    }
}
