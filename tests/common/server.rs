//! The router on a loopback port over a temporary copy of the demo store, for the API tests.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use vlgloc::server::{AppState, ServerConfig, api};

pub struct TestServer {
    pub base: String,
    pub addr: SocketAddr,
    pub maps: tempfile::TempDir,
    pub client: reqwest::Client,
}

impl TestServer {
    /// The server listening on `addr` over `maps`, with a client whose timeout is long
    /// enough for a million-hypothesis localization on a busy machine.
    fn at(addr: SocketAddr, maps: tempfile::TempDir) -> TestServer {
        TestServer {
            base: format!("http://{addr}"),
            addr,
            maps,
            client: reqwest::Client::builder()
                .timeout(Duration::from_secs(60))
                .build()
                .unwrap(),
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn map_dir(&self) -> PathBuf {
        self.maps.path().join("demo-store")
    }
}

/// Serves `maps/demo-store` (copied) with the default configuration changed by `configure`.
pub async fn start(configure: impl FnOnce(&mut ServerConfig)) -> TestServer {
    let maps = tempfile::tempdir().unwrap();
    super::copy_dir(&super::demo_store_dir(), &maps.path().join("demo-store"));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr: SocketAddr = listener.local_addr().unwrap();
    let mut config = ServerConfig::new(maps.path().to_path_buf(), addr);
    configure(&mut config);
    let app = api::router(Arc::new(AppState::new(config)));
    tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
    TestServer::at(addr, maps)
}

/// [`start`] on a runtime of its own with `threads` worker threads, as `vlgloc serve` runs
/// (one per core): a handler that blocks one of them shows in the other requests' latency,
/// and the test's own client keeps running meanwhile. The runtime lives until the test
/// process ends.
pub fn start_on_own_runtime(
    configure: impl FnOnce(&mut ServerConfig) + Send + 'static,
    threads: usize,
) -> TestServer {
    let maps = tempfile::tempdir().unwrap();
    super::copy_dir(&super::demo_store_dir(), &maps.path().join("demo-store"));
    let root = maps.path().to_path_buf();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(threads)
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async move {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            let addr: SocketAddr = listener.local_addr().unwrap();
            let mut config = ServerConfig::new(root, addr);
            configure(&mut config);
            let app = api::router(Arc::new(AppState::new(config)));
            tx.send(addr).unwrap();
            axum::serve(listener, app).await.unwrap();
        });
    });
    let addr = rx.recv().unwrap();
    TestServer::at(addr, maps)
}

impl TestServer {
    /// GET `path` and parse the JSON answer.
    pub async fn get_json(&self, path: &str) -> serde_json::Value {
        self.client
            .get(self.url(path))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap()
    }

    /// `POST /api/maps/demo-store/localize` with a JSON body.
    pub async fn post_localize(&self, body: &serde_json::Value) -> reqwest::Response {
        self.client
            .post(self.url("/api/maps/demo-store/localize"))
            .json(body)
            .send()
            .await
            .unwrap()
    }
}

/// A localize request body from a demo-store sample frame: its detections and its scan.
pub fn frame_request(id: &str, hypotheses: usize) -> serde_json::Value {
    let dir = super::demo_store_dir().join("frames").join(id);
    let read = |f: &str| {
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(dir.join(f)).unwrap())
            .unwrap()
    };
    serde_json::json!({
        "detections": read("detections.json"),
        "scan": read("scan.json"),
        "hypotheses": hypotheses,
    })
}

/// [`frame_request`] with the frame's ground truth (`pose.json`), so the answer says its error.
pub fn frame_request_with_truth(id: &str, hypotheses: usize) -> serde_json::Value {
    let pose: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            super::demo_store_dir()
                .join("frames")
                .join(id)
                .join("pose.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let mut body = frame_request(id, hypotheses);
    body["ground_truth"] = serde_json::json!([pose["x"], pose["y"], pose["theta"]]);
    body
}
