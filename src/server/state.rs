//! The server's configuration and shared state: per-map save locks, prepared geometry,
//! the localization queue, the recorder.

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
    pub(super) map_locks: Mutex<HashMap<String, Arc<tokio::sync::Mutex<()>>>>,
    /// Prepared geometry per map, keyed by [`crate::localizer::geometry_key`].
    pub(super) prepared: Mutex<HashMap<String, (u64, Arc<PreparedMap>)>>,
    /// Admission: permits for localizations running or waiting.
    pub(super) queue: Arc<Semaphore>,
    /// One localization at a time: each one already uses every core.
    pub(super) worker: Arc<Semaphore>,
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

    pub(super) fn map_lock(&self, name: &str) -> Arc<tokio::sync::Mutex<()>> {
        self.map_locks
            .lock()
            .unwrap()
            .entry(name.to_string())
            .or_default()
            .clone()
    }
}
