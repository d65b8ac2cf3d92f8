//! Issue 12 against the real binary (`vlgloc serve`, the release one under `cargo test
//! --release`): kill -9 in the middle of saves, a flood of localizations with the RSS it
//! costs, slow and idle connections, deadlines and clients that leave, the access log, and
//! what a client may learn from a failing recognizer.

mod common;

use common::server::frame_request;

use rand::{RngExt, SeedableRng};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    addr: String,
    log: Arc<Mutex<Vec<String>>>,
}

impl Server {
    fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn log_text(&self) -> String {
        self.log.lock().unwrap().join("\n")
    }

    fn kill9(&mut self) {
        // std's kill is SIGKILL on Unix.
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Start `vlgloc serve` on `maps` with `args`, and wait until `/healthz` answers.
fn spawn_server(maps: &Path, args: &[&str], env: &[(&str, &str)]) -> Server {
    let addr = format!("127.0.0.1:{}", free_port());
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vlgloc"));
    cmd.args(["serve", "--maps"])
        .arg(maps)
        .args(["--addr", &addr])
        .args(args)
        .env_remove("VLGLOC_EDIT_TOKEN")
        .env_remove("RUST_LOG")
        .env("VLGLOC_NO_CACHE", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().unwrap();
    let log = Arc::new(Mutex::new(vec![]));
    let stderr = child.stderr.take().unwrap();
    let sink = log.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(line);
        }
    });
    let server = Server { child, addr, log };
    let t = Instant::now();
    loop {
        if let Ok(mut s) = TcpStream::connect(&server.addr) {
            let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
            let req = format!(
                "GET /healthz HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\r\n",
                server.addr
            );
            let mut out = String::new();
            if s.write_all(req.as_bytes()).is_ok()
                && s.read_to_string(&mut out).is_ok()
                && out.starts_with("HTTP/1.1 200")
            {
                return server;
            }
        }
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "vlgloc serve did not come up: {}",
            server.log_text()
        );
        std::thread::sleep(Duration::from_millis(30));
    }
}

fn demo_copy() -> (tempfile::TempDir, PathBuf) {
    let maps = tempfile::tempdir().unwrap();
    let dir = maps.path().join("demo-store");
    common::copy_dir(&common::demo_store_dir(), &dir);
    (maps, dir)
}

fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .unwrap()
}

/// Peak resident set of a process, kB (Linux).
fn peak_rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

// ---------------------------------------------------------------------------------------
// Saving survives kill -9 (finding 0/9)
// ---------------------------------------------------------------------------------------

/// A client saves in a loop (GET → add a footprint → PUT with If-Match) while the server
/// is killed with SIGKILL at random moments; after every restart the map loads, holds
/// every acknowledged footprint, its version is the last acknowledged one (or the save
/// that was in flight), every acknowledged version is in the history, and no temporary
/// file is left.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[expect(clippy::too_many_lines, reason = "one scenario, step by step")]
async fn saves_survive_kill_minus_nine() {
    const KILLS: usize = 20;
    let (maps, dir) = demo_copy();
    // What a crash between writing a temporary file and renaming it leaves (pid 4194304 is
    // above Linux's pid_max): removed when the server starts.
    std::fs::create_dir_all(dir.join(".history")).unwrap();
    std::fs::write(dir.join(".footprints.geojson.tmp-4194304-0"), "{").unwrap();
    std::fs::write(dir.join(".history/.x.geojson.tmp-4194304-1"), "{").unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(12);
    let acked: Arc<Mutex<Vec<(String, String)>>> = Arc::default();
    let http = client();
    let mut saves_attempted = 0usize;
    for round in 0..=KILLS {
        // Every acknowledged version must stay listed, so retention must not prune any (more
        // saves than the default 200 can be acknowledged over the rounds).
        let mut server = spawn_server(maps.path(), &["--history-keep", "100000"], &[]);
        // Check what the previous rounds acknowledged.
        let r = http
            .get(server.url("/api/maps/demo-store"))
            .send()
            .await
            .unwrap();
        assert_eq!(
            r.status(),
            200,
            "round {round}: the map loads after kill -9"
        );
        let etag = r.headers()["etag"]
            .to_str()
            .unwrap()
            .trim_matches('"')
            .to_string();
        let map: Value = r.json().await.unwrap();
        let ids: std::collections::HashSet<String> = map["footprints"]["features"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["properties"]["id"].as_str().unwrap().to_string())
            .collect();
        {
            let history: Value = http
                .get(server.url("/api/maps/demo-store/history"))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            let acked = acked.lock().unwrap().clone();
            for (_, id) in acked.iter() {
                assert!(ids.contains(id), "round {round}: acknowledged {id} lost");
            }
            if let Some((last, _)) = acked.last() {
                // The current version is the last acknowledged save, or one made after it
                // that was in flight when the server died (it then holds an edit more).
                let crash_edits = ids.iter().filter(|i| i.starts_with("crash-")).count();
                assert!(
                    &etag == last || crash_edits > acked.len(),
                    "round {round}: at {etag}, last acknowledged {last}"
                );
            }
            let listed: Vec<&str> = history["versions"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v["version"].as_str().unwrap())
                .collect();
            for (v, _) in acked.iter() {
                assert!(
                    listed.contains(&v.as_str()),
                    "round {round}: version {v} not in the history"
                );
            }
        }
        let leftovers: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .chain(
                std::fs::read_dir(dir.join(".history"))
                    .into_iter()
                    .flatten(),
            )
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect();
        assert!(
            leftovers.is_empty(),
            "round {round}: temporary files left: {leftovers:?}"
        );
        if round == KILLS {
            break;
        }
        // Save in a loop until killed.
        let (base, http2, acked2) = (server.url(""), http.clone(), acked.clone());
        let saver = tokio::spawn(async move {
            let mut attempted = 0usize;
            for k in 0.. {
                let Ok(r) = http2
                    .get(format!("{base}/api/maps/demo-store"))
                    .send()
                    .await
                else {
                    return attempted;
                };
                let Some(etag) = r
                    .headers()
                    .get("etag")
                    .map(|e| e.to_str().unwrap().to_string())
                else {
                    return attempted;
                };
                let Ok(map) = r.json::<Value>().await else {
                    return attempted;
                };
                let mut fc = map["footprints"].clone();
                let id = format!("crash-{round}-{k}");
                let x = 0.2 + 0.02 * (k % 40) as f64;
                let y = 0.1 + 0.05 * round as f64;
                fc["features"].as_array_mut().unwrap().push(json!({
                    "type": "Feature",
                    "properties": {"id": id, "label": "mark"},
                    "geometry": {"type": "Polygon", "coordinates": [[[x, y], [x + 0.01, y], [x + 0.01, y + 0.01], [x, y + 0.01], [x, y]]]},
                }));
                attempted += 1;
                let Ok(r) = http2
                    .put(format!("{base}/api/maps/demo-store/footprints"))
                    .header("If-Match", &etag)
                    .header("content-type", "application/geo+json")
                    .body(fc.to_string())
                    .send()
                    .await
                else {
                    return attempted;
                };
                if r.status() != 200 {
                    return attempted;
                }
                let Ok(v) = r.json::<Value>().await else {
                    return attempted;
                };
                acked2
                    .lock()
                    .unwrap()
                    .push((v["version"].as_str().unwrap().to_string(), id));
            }
            attempted
        });
        tokio::time::sleep(Duration::from_millis(rng.random_range(30..400))).await;
        server.kill9();
        saves_attempted += saver.await.unwrap();
    }
    let acked = acked.lock().unwrap().len();
    eprintln!(
        "crash test: {KILLS} kill -9 at random moments, {saves_attempted} saves sent, {acked} acknowledged, all kept"
    );
    assert!(acked >= KILLS, "the loop saved something ({acked})");
}

// ---------------------------------------------------------------------------------------
// A flood of localizations (finding 5)
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_flood_of_localizations_gets_200_or_503_with_retry_after() {
    let (maps, _dir) = demo_copy();
    let server = spawn_server(maps.path(), &[], &[]);
    let http = client();
    let before = peak_rss_kb(server.pid()).unwrap_or(0);
    let body = frame_request("frame-02", 1_000_000);
    let t = Instant::now();
    let tasks: Vec<_> = (0..32)
        .map(|_| {
            let (http, url, body) = (
                http.clone(),
                server.url("/api/maps/demo-store/localize"),
                body.clone(),
            );
            tokio::spawn(async move {
                let r = http.post(url).json(&body).send().await.unwrap();
                let retry_after = r.headers().contains_key("retry-after");
                (r.status().as_u16(), retry_after)
            })
        })
        .collect();
    let mut ok = 0;
    let mut busy = 0;
    for t in tasks {
        match t.await.unwrap() {
            (200, _) => ok += 1,
            (503, true) => busy += 1,
            other => panic!("a flood answer other than 200 or 503 + Retry-After: {other:?}"),
        }
    }
    let peak = peak_rss_kb(server.pid()).unwrap_or(0);
    eprintln!(
        "flood: 32 concurrent localizations of 1,000,000 hypotheses: {ok} × 200, {busy} × 503 + Retry-After in {:.1} s; server peak RSS {:.0} MB (idle {:.0} MB)",
        t.elapsed().as_secs_f64(),
        peak as f64 / 1024.0,
        before as f64 / 1024.0
    );
    assert!(ok >= 1 && ok + busy == 32);
    assert!(peak < 2 * 1024 * 1024, "peak RSS {peak} kB");
    // Still serving.
    let r = http.get(server.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
}

// ---------------------------------------------------------------------------------------
// Transport limits (finding 5)
// ---------------------------------------------------------------------------------------

#[test]
fn slow_headers_are_cut_off_and_connections_are_capped() {
    let (maps, _dir) = demo_copy();
    let server = spawn_server(
        maps.path(),
        &["--header-timeout", "1", "--max-connections", "3"],
        &[],
    );
    // Slowloris: half a request head, then nothing. The server closes the connection.
    let mut slow = TcpStream::connect(&server.addr).unwrap();
    slow.write_all(b"GET /api/maps HTTP/1.1\r\nHost: ").unwrap();
    slow.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let t = Instant::now();
    let mut buf = [0u8; 512];
    let n = slow.read(&mut buf).unwrap_or(0);
    let text = String::from_utf8_lossy(&buf[..n]).to_string();
    assert!(
        n == 0 || text.starts_with("HTTP/1.1 408"),
        "closed or 408, got {text:?}"
    );
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());

    // Three idle connections take every slot; a fourth is answered 503 and closed.
    let idle: Vec<TcpStream> = (0..3)
        .map(|_| TcpStream::connect(&server.addr).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(200));
    let mut extra = TcpStream::connect(&server.addr).unwrap();
    extra
        .write_all(format!("GET /healthz HTTP/1.1\r\nHost: {}\r\n\r\n", server.addr).as_bytes())
        .unwrap();
    extra
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut out = String::new();
    let _ = extra.read_to_string(&mut out);
    assert!(out.starts_with("HTTP/1.1 503"), "{out}");
    assert!(out.contains("Retry-After"), "{out}");
    drop(idle);
    // The idle ones are closed by the header timeout anyway; the server recovers.
    std::thread::sleep(Duration::from_millis(1500));
    let mut again = TcpStream::connect(&server.addr).unwrap();
    again
        .write_all(
            format!(
                "GET /healthz HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\r\n",
                server.addr
            )
            .as_bytes(),
        )
        .unwrap();
    let mut out = String::new();
    again.read_to_string(&mut out).unwrap();
    assert!(out.starts_with("HTTP/1.1 200"), "{out}");
}

// ---------------------------------------------------------------------------------------
// Deadlines and clients that leave (findings 2 and 6)
// ---------------------------------------------------------------------------------------

fn slow_request() -> Value {
    let mut body = frame_request("frame-02", 2_000_000);
    body["visibility"] = json!("exact");
    body
}

/// Small localizations until one succeeds: the map's preprocessing (which no deadline
/// interrupts; it is kept for the next request) is done.
async fn until_prepared(http: &reqwest::Client, server: &Server) {
    let t = Instant::now();
    loop {
        let r = http
            .post(server.url("/api/maps/demo-store/localize"))
            .json(&frame_request("frame-02", 1000))
            .send()
            .await
            .unwrap();
        if r.status() == 200 {
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "{}",
            r.text().await.unwrap()
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_past_its_deadline_is_stopped_and_frees_the_worker() {
    let (maps, _dir) = demo_copy();
    let server = spawn_server(maps.path(), &["--request-timeout", "0.5"], &[]);
    let http = client();
    until_prepared(&http, &server).await;
    let t = Instant::now();
    let r = http
        .post(server.url("/api/maps/demo-store/localize"))
        .json(&slow_request())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 503);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"], "deadline_exceeded", "{v}");
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    // The stopped localization gave the worker back: a small one answers within its own
    // half second.
    let r = http
        .post(server.url("/api/maps/demo-store/localize"))
        .json(&frame_request("frame-02", 1000))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "{}", r.text().await.unwrap());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_leaves_frees_the_worker() {
    let (maps, _dir) = demo_copy();
    let server = spawn_server(maps.path(), &[], &[]);
    let http = client();
    until_prepared(&http, &server).await;
    let impatient = reqwest::Client::builder()
        .timeout(Duration::from_millis(300))
        .build()
        .unwrap();
    let gone = impatient
        .post(server.url("/api/maps/demo-store/localize"))
        .json(&slow_request())
        .send()
        .await;
    assert!(gone.is_err(), "the client gave up");
    let t = Instant::now();
    let r = http
        .post(server.url("/api/maps/demo-store/localize"))
        .json(&frame_request("frame-02", 1000))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(
        t.elapsed() < Duration::from_millis(1500),
        "the abandoned localization kept the worker: {:?}",
        t.elapsed()
    );
}

// ---------------------------------------------------------------------------------------
// Logs (finding 10) and secrets (finding 11)
// ---------------------------------------------------------------------------------------

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_request_is_logged_with_its_id_and_never_the_token() {
    let (maps, _dir) = demo_copy();
    const TOKEN: &str = "tok-SECRET-4711";
    let server = spawn_server(maps.path(), &[], &[("VLGLOC_EDIT_TOKEN", TOKEN)]);
    let http = client();
    let r = http
        .get(server.url("/api/maps/demo-store"))
        .header("x-request-id", "test-request-42")
        .header("authorization", format!("Bearer {TOKEN}"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["x-request-id"], "test-request-42");
    let etag = r.headers()["etag"].to_str().unwrap().to_string();
    let map: Value = r.json().await.unwrap();
    let r = http
        .put(server.url("/api/maps/demo-store/footprints?token=hidden-query"))
        .header("authorization", format!("Bearer {TOKEN}"))
        .header("if-match", etag)
        .header("content-type", "application/geo+json")
        .body(map["footprints"].to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(r.headers().contains_key("x-request-id"), "a generated id");
    std::thread::sleep(Duration::from_millis(300));
    let log = server.log_text();
    let line = log
        .lines()
        .find(|l| l.contains("test-request-42"))
        .unwrap_or_else(|| panic!("no access log line for the request: {log}"));
    for want in ["GET", "/api/maps/demo-store", "status=200", "latency_ms="] {
        assert!(line.contains(want), "{want} missing from {line:?}");
    }
    assert!(
        log.lines()
            .any(|l| l.contains("PUT") && l.contains("status=200")),
        "{log}"
    );
    assert!(!log.contains(TOKEN), "the token is in the log: {log}");
    assert!(
        !log.contains("hidden-query"),
        "the query is in the log: {log}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recognizer_errors_do_not_reveal_the_endpoint() {
    let (maps, _dir) = demo_copy();
    let server = spawn_server(
        maps.path(),
        &[],
        &[
            ("VLGLOC_VLM_URL", "http://127.0.0.1:9/internal-vlm-path/v1"),
            ("VLGLOC_RECOGNIZER", "openai"),
        ],
    );
    let frame = common::demo_store_dir().join("frames/frame-05");
    let mut form = reqwest::multipart::Form::new();
    for (i, cam) in ["front", "left", "right"].iter().enumerate() {
        let bytes = std::fs::read(frame.join(format!("{cam}.jpg"))).unwrap();
        form = form.part(
            format!("image{i}"),
            reqwest::multipart::Part::bytes(bytes).file_name(format!("{cam}.jpg")),
        );
    }
    form = form.text(
        "options",
        json!({"recognizer": "openai", "hypotheses": 1000}).to_string(),
    );
    let r = client()
        .post(server.url("/api/maps/demo-store/localize"))
        .multipart(form)
        .send()
        .await
        .unwrap();
    assert!(r.status().is_server_error(), "{}", r.status());
    let text = r.text().await.unwrap();
    assert!(!text.contains("127.0.0.1:9"), "{text}");
    assert!(!text.contains("internal-vlm-path"), "{text}");
    assert!(text.contains("recognizer"), "{text}");
}
