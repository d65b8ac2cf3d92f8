//! The HTTP server behind the browser editor (axum on tokio): maps, versioned footprint
//! saves, and localization. It only moves data: every computation is a library call.
//!
//! Routes (all JSON unless noted; errors are `{"error", "detail"}`):
//!
//! | route | what |
//! |---|---|
//! | `GET /api/maps` | every map: name, version, footprint and label counts |
//! | `GET /api/maps/{name}` | footprints GeoJSON, rig, labels, grid extent, frames; `ETag` = version |
//! | `GET /api/maps/{name}/occupancy.png` | the occupancy grid as PNG (extent in the map JSON) |
//! | `PUT /api/maps/{name}/footprints` | save; needs `If-Match: <version>` (428 without, 409 when stale) |
//! | `GET /api/maps/{name}/history` | saved versions, oldest first |
//! | `POST /api/maps/{name}/history/{version}/restore` | make a saved version current (a new save) |
//! | `GET /api/maps/{name}/frames` and `/frames/{id}` | sample frames: detections, scan, ground truth |
//! | `GET /api/maps/{name}/frames/{id}/files/{file}` | a frame's file (camera images) |
//! | `POST /api/maps/{name}/localize` | JSON body or multipart upload; see [`api::LocalizeRequest`] |
//!
//! Bound to a non-loopback address, every request that changes a map needs the edit token
//! (`Authorization: Bearer <token>`); reading and localizing do not.

pub mod api;
pub mod error;

use crate::localizer::PreparedMap;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;

#[derive(Clone, Debug)]
pub struct ServerConfig {
    pub maps_dir: PathBuf,
    pub addr: SocketAddr,
    /// The built editor (`web/dist`); `None` serves a page explaining how to build it.
    pub web_dir: Option<PathBuf>,
    /// Required for map changes when set (always set when not on loopback).
    pub edit_token: Option<String>,
    /// Localizations running or waiting; beyond this the server answers 503.
    pub max_queue: usize,
    pub max_hypotheses: usize,
    /// Largest accepted request body.
    pub max_body_bytes: usize,
    /// Largest accepted image side, pixels.
    pub max_image_side: u32,
    /// Record every localization for Rerun (`--rerun`).
    pub rerun: Option<crate::viz::RerunTarget>,
    /// Ports of `--rerun web`.
    pub rerun_web: crate::viz::WebViewerOptions,
}

impl ServerConfig {
    pub fn new(maps_dir: PathBuf, addr: SocketAddr) -> ServerConfig {
        ServerConfig {
            maps_dir,
            addr,
            web_dir: None,
            edit_token: None,
            max_queue: 4,
            max_hypotheses: 2_000_000,
            max_body_bytes: 40 << 20,
            max_image_side: 4096,
            rerun: None,
            rerun_web: crate::viz::WebViewerOptions {
                bind_ip: addr.ip().to_string(),
                grpc_port: 9876,
                web_port: 9090,
                cors_origins: vec![],
            },
        }
    }
}

pub struct AppState {
    pub config: ServerConfig,
    /// One lock per map serialises its saves (check version, then write).
    map_locks: Mutex<HashMap<String, Arc<tokio::sync::Mutex<()>>>>,
    /// Prepared geometry per map, keyed by [`crate::localizer::geometry_key`].
    prepared: Mutex<HashMap<String, (u64, Arc<PreparedMap>)>>,
    /// Admission: permits for localizations running or waiting.
    queue: Arc<Semaphore>,
    /// One localization at a time: each one already uses every core.
    worker: Arc<Semaphore>,
    /// Where each localization's recording goes, when `--rerun` is on.
    pub recorder: Option<crate::viz::ServerRecorder>,
}

impl AppState {
    pub fn new(config: ServerConfig) -> AppState {
        AppState {
            queue: Arc::new(Semaphore::new(config.max_queue.max(1))),
            worker: Arc::new(Semaphore::new(1)),
            config,
            map_locks: Default::default(),
            prepared: Default::default(),
            recorder: None,
        }
    }

    /// Start the configured Rerun recorder (hosting the web viewer for `--rerun web`).
    pub fn with_recorder(mut self) -> anyhow::Result<AppState> {
        if let Some(target) = &self.config.rerun {
            self.recorder = Some(crate::viz::ServerRecorder::start(
                target,
                &self.config.rerun_web,
            )?);
        }
        Ok(self)
    }

    fn map_lock(&self, name: &str) -> Arc<tokio::sync::Mutex<()>> {
        self.map_locks
            .lock()
            .unwrap()
            .entry(name.to_string())
            .or_default()
            .clone()
    }
}

/// Bind and serve until Ctrl-C. Refuses a non-loopback address without an edit token.
pub async fn serve(config: ServerConfig) -> anyhow::Result<()> {
    if !config.addr.ip().is_loopback() && config.edit_token.is_none() {
        anyhow::bail!(
            "refusing to listen on {} without an edit token: pass --edit-token or set VLGLOC_EDIT_TOKEN (map changes will need it; reading will not)",
            config.addr
        );
    }
    let listener = tokio::net::TcpListener::bind(config.addr).await?;
    let local = listener.local_addr()?;
    eprintln!(
        "vlgloc editor on http://{local}/ (maps from {})",
        config.maps_dir.display()
    );
    if config.edit_token.is_some() {
        eprintln!(
            "map changes need the edit token (Authorization: Bearer …); reading and localizing do not"
        );
    } else {
        eprintln!("listening on loopback only: map changes need no token");
    }
    if config.web_dir.is_none() {
        eprintln!(
            "warning: the editor is not built (web/dist missing); run `bash run.sh` to build and serve it"
        );
    }
    let state = AppState::new(config).with_recorder()?;
    if let Some(r) = &state.recorder {
        match r.web_viewer_ports() {
            Some((grpc, web)) => eprintln!(
                "Rerun web viewer on http://{host}:{web}/?url=rerun%2Bhttp://{host}:{grpc}/proxy (each localization is its own recording)",
                host = state.config.rerun_web.bind_ip
            ),
            None => eprintln!("recording every localization to {:?}", state.config.rerun),
        }
    }
    let app = api::router(Arc::new(state));
    axum::serve(listener, app)
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await?;
    Ok(())
}
